"""Command-line front end: ``granflow deadzone | solve | phase | sweep | figures | pde | compile``.

Every command prints a readable summary, or one JSON object with ``--json``.
Invalid input exits with status 2 and a one-line message on stderr; nothing is
written before the input has been validated.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def _finite_float(text):
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return x


def _positive_float(text):
    x = _finite_float(text)
    if x <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0: {text!r}")
    return x


def _positive_int(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return n


def _fail(message):
    sys.stderr.write(f"granflow: error: {message}\n")
    return 2


def _emit(result, as_json, lines, accuracy=None):
    if as_json:
        d = result.to_dict()
        if accuracy is not None:
            d["rel_accuracy"] = accuracy  # claimed relative accuracy of the scalars
        print(json.dumps(d, allow_nan=False))
    else:
        print("\n".join(lines))


def _fmt(x, spec=".10g"):
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _digits(accuracy):
    """Significant digits worth printing for a claimed relative accuracy."""
    return max(3, min(15, int(math.floor(-math.log10(accuracy))) + 1))


#: Claimed relative accuracy per unit rtol, printed with the values and as ``rel_accuracy``
#: in the JSON.  Tested against the independent references: dead zone and no-slip in
#: tests/test_printed_accuracy.py (the CLI's own output, at the default rtol and three
#: others); the rough wall's is api.ROUGH_ACCURACY_PER_RTOL (tests/test_matching_vs_quadrature.py,
#: the defaults and two other tolerances).
ACCURACY_PER_RTOL = {"deadzone": 50.0, "no-slip": 100.0}


# ------------------------------------------------------------------ deadzone


def _cmd_deadzone(ns):
    from . import api

    if ns.R is not None and (ns.theta is not None or ns.mu is not None):
        return _fail("give --R, or --theta and --mu, not both")
    if ns.R is None and (ns.theta is None or ns.mu is None):
        if ns.theta is None and ns.mu is None:
            ns.R = 1.09  # the paper's Fig. 3
        else:
            return _fail("--theta and --mu go together")
    try:
        if ns.R is not None:
            r = api.solve_deadzone(ns.R, rtol=ns.rtol)
        else:
            r = api.solve_deadzone(theta_deg=ns.theta, mu=ns.mu, rtol=ns.rtol)
    except ValueError as exc:
        return _fail(str(exc))
    acc = ACCURACY_PER_RTOL["deadzone"] * r.rtol
    spec = f".{_digits(acc)}g"
    lines = [f"constant friction dead zone (de Ryck et al., Sect. 3), R = tan(theta)/mu = {r.R:.10g}",
             f"status: {r.status}"]
    if r.success:
        lines += [
            f"Lambda (traced, Eqs 10-11)        = {_fmt(r.Lambda, spec)}",
            f"Lambda (Eq. 14)                   = {_fmt(r.Lambda_eq14, spec)}",
            f"wall tangency depth / a           = {_fmt(r.wall_tangency_depth_over_a, spec)}"
            "   (= Lambda (1 - 1/R); the paper prints 1 - 1/R)",
            f"tangency point (X_t, Y_t) = x/h, y/h = ({_fmt(r.X_t, spec)}, {_fmt(r.Y_t, spec)})",
            f"rtol = {r.rtol:g}, nfev = {r.nfev}; values shown to their accuracy, ~{acc:.0e} relative",
        ]
    else:
        lines.append(r.message)
    if ns.plot:
        from . import plotting

        try:
            plotting.plot_deadzone(r, ns.plot)
        except OSError as exc:
            return _fail(f"cannot write {ns.plot}: {exc}")
        lines.append(f"plot written to {ns.plot}")
    _emit(r, ns.json, lines, acc)
    return 0


# ------------------------------------------------------------------ solve


def _law_from_ns(ns):
    from .rheology import JopLaw

    return JopLaw(
        mu_s=0.38 if ns.mu_s is None else ns.mu_s,
        mu_2=0.64 if ns.mu_2 is None else ns.mu_2,
        I0=0.28 if ns.i0 is None else ns.i0,
    )


def _write_profiles(r, path):
    """CSV of the velocity profiles: the axis w(0, h) and, past the no-slip wall, the wall
    w(a, y), both against the depth; the free surface w(x, 0) against x."""
    import csv

    rows = [("axis", "depth", r.profile_h, r.profile_w), ("wall", "depth", r.wall_y, r.wall_w),
            ("surface", "x", r.surface_x, r.surface_w)]
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["location", "coordinate", "value_m", "w_m_per_s"])
        for where, coord, xs, ws in rows:
            if xs is None:
                continue
            for x, w in zip(xs, ws):
                out.writerow([where, coord, repr(float(x)), repr(float(w))])


def _cmd_solve(ns):
    from . import api

    if ns.flux is not None and ns.theta is not None:
        return _fail("give --theta or --flux, not both")
    if ns.plot and ns.wall == "coulomb":
        # velocity_field draws the rough wall's lines (tangent to the wall)
        return _fail("--plot draws the rough wall's velocity field or the no-slip flow net; "
                     "it has no Coulomb-wall version yet")
    try:
        law = _law_from_ns(ns)
        kw = dict(half_width=ns.half_width, diameter=ns.diameter, g=ns.g, law=law,
                  wall=ns.wall, mu_w=ns.mu_w, rtol=ns.rtol, solid_fraction=ns.solid_fraction,
                  layer_depth=ns.layer_depth)
        if ns.flux is not None:
            from .inverse import solve_for_flux

            r = solve_for_flux(ns.flux, **kw)
        else:
            r = api.solve_channel(22.6 if ns.theta is None else ns.theta, **kw)
    except ValueError as exc:
        return _fail(str(exc))
    if ns.profiles and r.success:
        try:
            _write_profiles(r, ns.profiles)
        except OSError as exc:
            return _fail(f"cannot write {ns.profiles}: {exc}")
    if ns.plot and r.success:
        from . import plotting

        try:
            if r.wall == "no-slip":
                plotting.plot_flow_net(api.flow_net(r.theta_deg, law=law), ns.plot, r.theta_deg)
            else:
                plotting.plot_field(api.velocity_field(
                    r.theta_deg, half_width=ns.half_width, diameter=ns.diameter, g=ns.g,
                    law=law, rtol=ns.rtol), ns.plot)
        except OSError as exc:
            return _fail(f"cannot write {ns.plot}: {exc}")
    per_rtol = (ACCURACY_PER_RTOL["no-slip"] if r.wall == "no-slip"
                else api.ROUGH_ACCURACY_PER_RTOL)
    acc = per_rtol * r.rtol
    spec = f".{_digits(acc)}g"
    wall = r.wall if r.wall != "coulomb" else f"coulomb (mu_w = {r.mu_w:g})"
    lines = [f"granular channel flow, theta = {r.theta_deg:.10g} deg, wall = {wall}, "
             f"law = {law!r}", f"status: {r.status}"]
    if r.success:
        lines += [
            f"H* (B* = 1/2, Eq. 28)          = {_fmt(r.H_star, spec)}",
            f"psi* = -ln(H*)/2 (Eq. 30)      = {_fmt(r.psi_star, spec)}",
            f"B_max(H*) (Eq. 25)             = {_fmt(r.B_max_at_H_star, spec)}",
            f"h_Bagnold                      = {_fmt(r.h_bagnold, spec)} m   (h_Bagnold/a = {_fmt(r.h_bagnold_over_a, spec)})",
            f"L_theta (App. B)               = {_fmt(r.L_theta, spec)}",
            f"surface slope dY/dX (Eq. 33)   = {_fmt(r.surface_slope, spec)}",
            f"V_max (axis, surface)          = {_fmt(r.v_max, spec)} m/s" + ("   (Eq. 37)" if r.wall == "no-slip" else ""),
            f"q (exact integral of w)        = {_fmt(r.q, spec)} m^2/s per unit width 2a",
            f"q_paper (Eq. 39, no-slip)      = {_fmt(r.q_paper, spec)} m^2/s",
            f"Q = 2a q (total volume flux)   = {_fmt(r.Q, spec)} m^3/s",
            f"a = {r.half_width:g} m, d = {r.diameter:g} m, g = {r.g:g} m/s^2, rtol = {r.rtol:g}; "
            f"values shown to their accuracy, ~{acc:.0e} relative",
        ]
        if r.solid_fraction != 1.0:
            lines.insert(-1, f"velocities and fluxes include sqrt(phi), phi = {r.solid_fraction:g}")
        if r.wall != "no-slip":
            lines[-1:-1] = [
                f"h_max (end of the flow on the axis) = {_fmt(r.h_max, spec)} m   (h_max/a = {_fmt(r.h_max_over_a, spec)})",
                f"w_wall_surface (wall slip at y = 0) = {_fmt(r.w_wall_surface, spec)} m/s",
                f"Lambda a, dead zone for mu = mu_s    = {_fmt(r.Lambda_mu_s * r.half_width, spec)} m (Eq. 14)",
            ]
    else:
        lines.append(r.message)
    if ns.json:
        d = r.to_dict()
        d["rel_accuracy"] = acc
        if r.wall != "no-slip":
            # h_wall inherits the error of h_max, amplified (results.ChannelResult)
            d["rel_accuracy_h_wall"] = 2.0 * acc
        print(json.dumps(d, allow_nan=False))
        return 0
    _emit(r, False, lines, acc)
    return 0


# ------------------------------------------------------------------ ranges


#: Option values that start with a minus sign and a digit are values, not options (argparse
#: only accepts plain negative numbers, not ranges like -3:2).
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")
#: Largest number of values one range option may expand to.
MAX_RANGE_VALUES = 10_000_000


def _range_number(text, whole):
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"not a number: {text!r} in {whole!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"must be finite: {text!r} in {whole!r}")
    return x


def _decimals(*texts):
    """Decimal places of plain decimal numbers (None if one has an exponent)."""
    places = 0
    for t in texts:
        t = t.strip().lower()
        if "e" in t or "n" in t:
            return None
        places = max(places, len(t.split(".")[1]) if "." in t else 0)
    return places


def parse_values(text):
    """Values of ``A:B:STEP`` (both ends included), a single value, or a comma list of those.

    ``A + k STEP`` for ``k = 0, 1, ...`` up to ``B``; a last point within 1e-9 steps of B is
    B exactly, and B is appended when STEP does not divide ``B - A`` (robust to the
    floating-point error of e.g. ``21:32:0.1``, 111 values ending at 32).
    """
    import numpy as np

    out = []
    for item in text.split(","):
        item = item.strip()
        parts = item.split(":")
        if len(parts) == 1:
            out.append(_range_number(parts[0], text))
            continue
        if len(parts) != 3:
            raise ValueError(f"a range is A:B:STEP, got {item!r}")
        a, b, step = (_range_number(x, text) for x in parts)
        if not step > 0.0:
            raise ValueError(f"STEP must be > 0 in {item!r}")
        if a > b:
            raise ValueError(f"A must be <= B in {item!r}")
        n = (b - a) / step
        if n > MAX_RANGE_VALUES:
            raise ValueError(f"{item!r} has more than {MAX_RANGE_VALUES} values")
        k = int(math.floor(n + 1e-9))
        vals = a + step * np.arange(k + 1)
        places = _decimals(parts[0], parts[2])
        if places is not None:  # 21:32:0.1 gives 21.3, not 21.300000000000001
            vals = np.round(vals, places)
        if abs(b - vals[-1]) <= 1e-9 * step:
            vals[-1] = b
        else:
            vals = np.append(vals, b)
        out.extend(float(v) for v in vals)
    if len(out) > MAX_RANGE_VALUES:
        raise ValueError(f"more than {MAX_RANGE_VALUES} values")
    return out


def parse_interval(text):
    """``A:B`` with finite ``A < B``."""
    parts = text.split(":")
    if len(parts) != 2:
        raise ValueError(f"a range is A:B, got {text!r}")
    a, b = (_range_number(x, text) for x in parts)
    if not a < b:
        raise ValueError(f"A must be < B in {text!r}")
    return a, b


def parse_res(text):
    """``N`` or ``NxM`` pixels."""
    parts = text.lower().split("x")
    if len(parts) not in (1, 2):
        raise ValueError(f"--res is N or NxM, got {text!r}")
    try:
        ns = [int(x) for x in parts]
    except ValueError:
        raise ValueError(f"--res is N or NxM with integers, got {text!r}") from None
    if not all(1 <= n <= 16384 for n in ns):
        raise ValueError(f"--res must be between 1 and 16384, got {text!r}")
    return (ns[0], ns[0]) if len(ns) == 1 else tuple(ns)


def _check_writable(path, what):
    """Fail before any computation if ``path`` cannot be created."""
    import os

    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise ValueError(f"cannot write {what} {path}: no directory {d}")
    if os.path.isdir(path):
        raise ValueError(f"cannot write {what} {path}: it is a directory")


# ------------------------------------------------------------------ sweep


def _cmd_sweep(ns):
    import importlib

    sw = importlib.import_module("granflow_fast.sweep")  # the module (the package's .sweep is the function)
    try:
        axes = {name: parse_values(getattr(ns, attr)) if getattr(ns, attr) is not None else dflt
                for name, attr, dflt in (("theta_deg", "theta", None), ("mu_s", "mu_s", 0.38),
                                         ("mu_2", "mu_2", 0.64), ("I0", "i0", 0.28))}
        mu_w = None if ns.mu_w is None else parse_values(ns.mu_w)
    except ValueError as exc:
        return _fail(str(exc))
    try:
        r = sw.sweep(axes["theta_deg"], mu_s=axes["mu_s"], mu_2=axes["mu_2"], I0=axes["I0"],
                     wall=ns.wall, mu_w=mu_w, half_width=ns.half_width, diameter=ns.diameter, g=ns.g,
                     rtol=ns.rtol, out=ns.out, resume=ns.resume, threads=ns.threads,
                     chunk_size=ns.chunk_size, progress=not ns.no_progress and not ns.json)
    except (ValueError, FileExistsError, RuntimeError) as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"cannot write {ns.out}: {exc}")
    counts = r.status_counts()
    if ns.json:
        print(json.dumps({"out": ns.out, "shape": list(r.shape), "n_points": r.n_points,
                          "n_done": r.n_done, "n_computed": r.n_computed, "status": counts,
                          "complete": r.complete}))
    else:
        print(f"sweep of {r.n_points} points (theta x mu_s x mu_2 x I0 x wall = "
              f"{' x '.join(str(n) for n in r.shape)}), {r.n_computed} computed now")
        print("status: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        print(f"written to {ns.out} (read it with granflow_fast.load_sweep)")
    return 0


# ------------------------------------------------------------------ phase


def _cmd_phase(ns):
    from . import api

    map_mode = any(x is not None for x in (ns.theta_range, ns.psi_range, ns.res, ns.out,
                                           ns.z_range, ns.mu_w)) or ns.matching
    map_mode = map_mode or ns.wall != "rough"
    if map_mode:
        return _cmd_phase_map(ns)
    try:
        law = _law_from_ns(ns)
        d = api.phase_diagram(22.6 if ns.theta is None else ns.theta, law=law)
    except ValueError as exc:
        return _fail(str(exc))
    out = {"theta_deg": d["theta_deg"], "psi_star": d["psi_star"],
           "psi_cross": None if math.isnan(d["psi_cross"]) else d["psi_cross"],
           "H_star": math.exp(-2 * d["psi_star"])}
    if ns.plot:
        from . import plotting

        try:
            plotting.plot_phase(d, ns.plot)
        except OSError as exc:
            return _fail(f"cannot write {ns.plot}: {exc}")
    if ns.json:
        print(json.dumps(out, allow_nan=False))
    else:
        print(f"psi phase diagram (Eq. 30), theta = {d['theta_deg']:g} deg, law = {law!r}")
        print(f"fixed point psi* = {_fmt(d['psi_star'])} (H* = {_fmt(out['H_star'])})")
        print(f"B* = B_max at psi = {_fmt(d['psi_cross'])}; no solution for psi below it")
        if ns.plot:
            print(f"plot written to {ns.plot}")
    return 0


def _cmd_phase_map(ns):
    """``--theta-range/--psi-range/--res``: the (θ, ψ) map; ``--matching``: the field at θ."""
    import numpy as np

    from . import phasemap as pm

    try:
        if ns.matching:
            if ns.theta_range is not None:
                raise ValueError("--matching is at one slope: give --theta, not --theta-range")
            if ns.theta is None:
                raise ValueError("--matching needs --theta")
        elif ns.wall != "rough" or ns.mu_w is not None:
            raise ValueError("--wall and --mu-w go with --matching")
        elif ns.theta is not None:
            raise ValueError("give --theta (Fig. 4) or --theta-range (the map), not both")
        elif ns.z_range is not None:
            raise ValueError("--z-range goes with --matching")
        tr = parse_interval(ns.theta_range) if ns.theta_range else None
        pr = parse_interval(ns.psi_range) if ns.psi_range else None
        zr = parse_interval(ns.z_range) if ns.z_range else None
        if ns.res:
            res = parse_res(ns.res)
        else:
            res = pm.DEFAULT_FIELD_RES if ns.matching else pm.DEFAULT_RES
        for path, what in ((ns.out, "the map"), (ns.plot, "the plot")):
            if path:
                _check_writable(path, what)
        law = _law_from_ns(ns)
        if ns.matching:
            m = pm.matching_field(ns.theta, zr, pr, res, law=law, wall=ns.wall,
                                  mu_w=ns.mu_w,
                                  rtol=ns.rtol if ns.rtol else pm.DEFAULT_SHOOT_RTOL,
                                  threads=ns.threads)
        else:
            m = pm.phase_map(tr, pr, res, law=law, trace=not ns.no_trace,
                             trace_rtol=ns.rtol if ns.rtol else pm.DEFAULT_TRACE_RTOL,
                             threads=ns.threads)
    except ValueError as exc:
        return _fail(str(exc))
    try:
        if ns.out:
            pm.save_map(m, ns.out)
        if ns.plot:
            (pm.plot_matching_field if ns.matching else pm.plot_phase_map)(m, ns.plot)
    except OSError as exc:
        return _fail(f"cannot write: {exc}")
    n_pix = int(m["dpsi_dlnh"].size)
    summary = {"kind": m["kind"], "pixels": n_pix, "seconds": m["seconds"],
               "pixels_per_second": n_pix / m["seconds"] if m["seconds"] > 0 else None,
               "threads": m["threads"], "out": ns.out, "plot": ns.plot}
    if m["kind"] == "theta_psi":
        codes, counts = np.unique(m["code"], return_counts=True)
        summary["pixels_by_code"] = {pm.PIXEL[int(c)]: int(n) for c, n in zip(codes, counts)}
        summary["theta_range"] = [float(m["theta_deg"][0]), float(m["theta_deg"][-1])]
        summary["psi_range"] = [float(m["psi"][0]), float(m["psi"][-1])]
    else:
        codes, counts = np.unique(m["code"], return_counts=True)
        summary["pixels_by_code"] = {pm.FIELD[int(c)]: int(n) for c, n in zip(codes, counts)}
        summary["no_tangency_pixels"] = summary["pixels_by_code"].get("no_tangency", 0)
        summary["shoot_failed_pixels"] = summary["pixels_by_code"].get("shoot_failed", 0)
        summary["theta_deg"] = m["theta_deg"]
        summary["wall"] = m["wall"]
        summary["mu_w"] = m["mu_w"] if m["wall"] == "coulomb" else None
    if ns.json:
        print(json.dumps(summary))
    else:
        if m["kind"] == "theta_psi":
            print(f"(theta, psi) phase map (Eq. 30): {m['theta_deg'].size} x {m['psi'].size} "
                  f"pixels in {m['seconds']:.2f} s ({summary['pixels_per_second']:.0f} px/s, "
                  f"{m['threads']} threads, trace rtol {m['trace_rtol']:g})")
            print("pixels: " + ", ".join(f"{k} {v}" for k, v in summary["pixels_by_code"].items()))
        else:
            wall = f", coulomb wall mu_w = {m['mu_w']:g}" if m["wall"] == "coulomb" else ""
            print(f"matching ODE direction field at theta = {m['theta_deg']:g} deg{wall}: "
                  f"{m['z'].size} x {m['psi'].size} shootings in {m['seconds']:.2f} s; "
                  f"{summary['no_tangency_pixels']} without wall tangency, "
                  f"{summary['shoot_failed_pixels']} failed shootings")
        for path, what in ((ns.out, "map"), (ns.plot, "plot")):
            if path:
                print(f"{what} written to {path}")
    return 0


# ------------------------------------------------------------------ figures


def _cmd_figures(ns):
    """Figs. 2-11 of the paper and the velocity field into ns.out, with index.md."""
    import time

    from . import figures

    t0 = time.perf_counter()
    try:
        entries = figures.make_all(ns.out, quick=ns.quick,
                                   progress=lambda line: print(line, flush=True))
    except ValueError as exc:
        return _fail(str(exc))
    except OSError as exc:  # a figure could not be written after the directory was made
        return _fail(f"cannot write the figures to {ns.out}: {exc}")
    print(f"{len(entries)} figures and index.md written to {ns.out} "
          f"in {time.perf_counter() - t0:.1f} s")
    return 0


# ------------------------------------------------------------------ compile


def _cmd_compile(ns):
    """Compile and cache every kernel group (or those named), one line per group."""
    from . import compilation

    unknown = [g for g in ns.groups if g not in compilation.GROUPS]
    if unknown:
        return _fail(f"unknown kernel group {unknown[0]!r}; one of {', '.join(compilation.GROUPS)}")
    times = compilation.compile_groups(ns.groups or None, progress=not ns.no_progress)
    width = max(len(g) for g in times)
    for g, t in times.items():
        print(f"{g:<{width}}  {t:8.1f} s   {compilation.GROUPS[g][0]}")
    print(f"{'total':<{width}}  {sum(times.values()):8.1f} s   cached in {compilation._cache_dir()}")
    return 0


def _kernel_groups(ns):
    """The kernel groups (compilation.GROUPS) a command needs, for the compile notice."""
    if ns.command == "solve":
        # every wall solves the Bagnold zone with the no-slip engine first
        return ("no-slip",) if ns.wall == "no-slip" else ("no-slip", "rough")
    if ns.command == "phase":
        return ("maps",) if (ns.matching or ns.theta_range or ns.psi_range or ns.res
                             or ns.out) else ("phase",)
    if ns.command == "figures":
        return ("deadzone", "phase", "no-slip", "rough", "maps")
    if ns.command == "sweep":
        return ("no-slip", "rough", "sweep")  # the sweep loop calls both engines
    if ns.command == "pde":  # --plot also draws the construction
        return ("pde", "no-slip", "rough") if ns.plot else ("pde",)
    return (ns.command,)


# ------------------------------------------------------------------ pde


def _cmd_pde(ns):
    """``granflow pde``: the 2D μ(I) reference solve, optionally plotted against the
    construction."""
    from .reference import pde

    mesh = ns.mesh
    if re.fullmatch(r"\d+x\d+", mesh):
        mesh = tuple(int(v) for v in mesh.split("x"))
    try:
        law = _law_from_ns(ns)
        r = pde.solve_pde(ns.theta, half_width=ns.half_width, diameter=ns.diameter, g=ns.g,
                          law=law, wall=ns.wall, mu_w=ns.mu_w, mesh=mesh, eps=ns.eps,
                          depth=ns.depth)
    except (ValueError, ImportError) as exc:
        return _fail(str(exc))
    if ns.plot and r.success:
        from . import api, plotting

        kw = dict(half_width=ns.half_width, diameter=ns.diameter, g=ns.g, law=law)
        c = api.solve_channel(ns.theta, wall=ns.wall, mu_w=ns.mu_w, **kw)
        field = api.velocity_field(ns.theta, **kw) if ns.wall == "rough" else None
        try:
            plotting.plot_pde_comparison(r, c if c.success else None, ns.plot, field=field)
        except OSError as exc:
            return _fail(f"cannot write {ns.plot}: {exc}")
    wall = r.wall if r.wall != "coulomb" else f"coulomb (mu_w = {r.mu_w:g})"
    lines = [f"2D mu(I) reference solve, theta = {r.theta_deg:.6g} deg, wall = {wall}, "
             f"law = {law!r}", f"status: {r.status}" + ("" if r.success else f" ({r.message})")]
    if r.success:
        lines += [f"mesh {r.mesh[0]}x{r.mesh[1]} P2 ({r.n_dofs} dofs), eps = {r.eps:g}, "
                  f"depth D = {r.depth:.6g} m",
                  f"h_max (axis)          = {r.h_max:.6g} m",
                  f"V_max (axis, surface) = {r.V_max:.6g} m/s",
                  f"q (per unit width)    = {r.q:.6g} m^2/s   (Q = {r.Q:.6g} m^3/s)",
                  f"w at the wall, surface = {r.w_wall_surface:.6g} m/s",
                  f"h_wall                = {r.h_wall:.6g} m",
                  f"work: {r.n_continuation} eps stages, {r.n_newton} Newton steps, "
                  f"{r.n_picard} Picard steps, {r.timing.get('total', 0.0):.1f} s"]
    _emit(r, ns.json, lines)
    return 0 if r.status in ("ok", "no_steady_flow") else 1


def _add_pde_parser(sub):
    e = sub.add_parser("pde", help="2D mu(I) reference solve of the cross-section (scikit-fem)")
    e.add_argument("--theta", type=_finite_float, default=22.6, help="slope in degrees (22.6)")
    e.add_argument("--wall", choices=["rough", "coulomb"], default="rough",
                   help="rough (no slip, default) or coulomb (friction --mu-w)")
    e.add_argument("--mu-w", type=_finite_float, default=None,
                   help="friction coefficient of a Coulomb wall (with --wall coulomb)")
    e.add_argument("--mesh", default="medium",
                   help="coarse, medium (default), fine, or NXxNY elements")
    e.add_argument("--eps", type=_positive_float, default=1e-4,
                   help="final regularisation of |grad w| [sqrt(g/d)] (default 1e-4)")
    e.add_argument("--depth", type=_positive_float, default=None,
                   help="domain depth D [m] (default: 2.5 x the constant-friction dead zone)")
    _add_channel_args(e)
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.add_argument("--plot", metavar="FILE",
                   help="PDE vs construction: iso-velocity lines, surface and axis profiles")
    e.set_defaults(func=_cmd_pde)


# ------------------------------------------------------------------ parser


def _add_geometry_args(p):
    """The channel's half-width, the grain diameter and gravity (SI units)."""
    p.add_argument("--half-width", type=_finite_float, default=0.05, help="a [m] (default 0.05)")
    p.add_argument("--diameter", type=_finite_float, default=0.5e-3, help="d [m] (default 0.5e-3)")
    p.add_argument("--g", type=_finite_float, default=9.81, help="gravity [m/s^2]")


def _add_jop_law_args(p):
    """The Jop law's parameters (Eq. 31); unset ones take the defaults of JopLaw."""
    p.add_argument("--mu-s", type=_finite_float, default=None, help="Jop law mu_s (0.38)")
    p.add_argument("--mu-2", type=_finite_float, default=None, help="Jop law mu_2 (0.64)")
    p.add_argument("--i0", type=_finite_float, default=None, help="Jop law I0 (0.28)")


def _add_channel_args(p):
    _add_geometry_args(p)
    _add_jop_law_args(p)


def build_parser():
    p = _Parser(prog="granflow", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser("deadzone", help="constant-friction dead zone (Sect. 3)")
    d.add_argument("--R", type=_positive_float, default=None, help="tan(theta)/mu (default 1.09)")
    d.add_argument("--theta", type=_finite_float, default=None, help="slope in degrees")
    d.add_argument("--mu", type=_positive_float, default=None, help="friction coefficient")
    d.add_argument("--rtol", type=_positive_float, default=1e-10)
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.add_argument("--plot", metavar="FILE", help="draw Figs 2-3 into FILE")
    d.set_defaults(func=_cmd_deadzone)

    s = sub.add_parser("solve", help="steady channel flow (Sect. 4)")
    s.add_argument("--theta", type=_finite_float, default=None,
                   help="slope in degrees (default 22.6)")
    s.add_argument("--wall", choices=["rough", "no-slip", "coulomb"], default="rough",
                   help="rough: wall slip and matching zone (default); no-slip: Bagnold zone "
                        "only; coulomb: a wall of friction --mu-w")
    s.add_argument("--mu-w", type=_finite_float, default=None,
                   help="friction coefficient of a Coulomb wall (with --wall coulomb)")
    s.add_argument("--flux", type=_finite_float, default=None, metavar="Q",
                   help="find the slope that carries the total flux Q [m^3/s] (instead of --theta)")
    s.add_argument("--solid-fraction", type=_finite_float, default=1.0, metavar="PHI",
                   help="phi, if the law's I0 refers to the grain density (default 1)")
    s.add_argument("--layer-depth", type=_finite_float, default=None, metavar="D",
                   help="depth of granular material [m]: flags a flow that reaches the bottom")
    _add_channel_args(s)
    s.add_argument("--rtol", type=_positive_float, default=None,
                   help="tolerance (default 1e-10 no-slip, 5e-9 rough and coulomb)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--profiles", metavar="FILE.csv",
                   help="write the axis, wall and surface velocity profiles as CSV")
    s.add_argument("--plot", metavar="FILE",
                   help="draw the velocity field (rough) or the flow net (no-slip, Fig. 6) into "
                        "FILE (not for --wall coulomb)")
    s.set_defaults(func=_cmd_solve)

    f = sub.add_parser("phase", help="psi phase diagram (Eq. 30, Fig. 4), (theta, psi) maps, "
                                     "matching direction field")
    f.add_argument("--theta", type=_finite_float, default=None,
                   help="slope in degrees: Fig. 4 (default 22.6), or the slope of --matching")
    _add_jop_law_args(f)
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.add_argument("--plot", metavar="FILE", help="draw Fig. 4, the map or the field into FILE")
    f.add_argument("--theta-range", metavar="A:B", default=None,
                   help="(theta, psi) map over slopes A..B deg (default (atan mu_s, atan mu_2))")
    f.add_argument("--psi-range", metavar="C:D", default=None,
                   help="psi range of the map or field (default around psi*)")
    f.add_argument("--res", metavar="N|NxM", default=None,
                   help="pixels (default 256 for the map, 48 for --matching)")
    f.add_argument("--out", metavar="FILE.npz", default=None, help="write the map as .npz")
    f.add_argument("--matching", action="store_true",
                   help="the (ln h/a, psi) direction field of the matching ODE at --theta")
    f.add_argument("--z-range", metavar="A:B", default=None,
                   help="ln(h/a) range of --matching (default around the solution)")
    f.add_argument("--wall", choices=["rough", "coulomb"], default="rough",
                   help="the side wall of --matching (coulomb: friction --mu-w)")
    f.add_argument("--mu-w", type=_finite_float, default=None,
                   help="Coulomb wall friction of --matching (with --wall coulomb)")
    f.add_argument("--rtol", type=_positive_float, default=None,
                   help="trace tolerance of the map (1e-6) or shooting tolerance (1e-8)")
    f.add_argument("--no-trace", action="store_true",
                   help="map without the per-pixel traces (B*, B_max and psi* only)")
    f.add_argument("--threads", type=_positive_int, default=None,
                   help="threads (default NUMBA_NUM_THREADS)")
    f.set_defaults(func=_cmd_phase)
    f._negative_number_matcher = _NEGATIVE_VALUE  # --psi-range -3:2

    w = sub.add_parser("sweep", help="solve_channel over a grid of slopes, laws and walls")
    w.add_argument("--theta", required=True, metavar="A:B:STEP",
                   help="slopes in degrees: A:B:STEP (both ends included), a value, or a comma list")
    w.add_argument("--mu-s", default=None, metavar="VALUES", help="Jop law mu_s (0.38); ranges too")
    w.add_argument("--mu-2", default=None, metavar="VALUES", help="Jop law mu_2 (0.64); ranges too")
    w.add_argument("--i0", default=None, metavar="VALUES", help="Jop law I0 (0.28); ranges too")
    w.add_argument("--wall", choices=["rough", "no-slip", "coulomb", "both"], default="rough",
                   help="the wall axis (both: rough and no-slip)")
    w.add_argument("--mu-w", metavar="A:B:STEP|LIST", default=None,
                   help="Coulomb wall friction values (the mu_w axis, with --wall coulomb)")
    _add_geometry_args(w)
    w.add_argument("--rtol", type=_positive_float, default=None,
                   help="tolerance (default 5e-9 rough and coulomb, 1e-10 no-slip)")
    w.add_argument("--out", required=True, metavar="DIR", help="output directory (chunked, resumable)")
    w.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    w.add_argument("--threads", type=_positive_int, default=None,
                   help="threads (default NUMBA_NUM_THREADS)")
    w.add_argument("--chunk-size", type=_positive_int, default=None,
                   help="points per chunk (default: about 2 s of work)")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.add_argument("--json", action="store_true", help="print one JSON object")
    w.set_defaults(func=_cmd_sweep)
    w._negative_number_matcher = _NEGATIVE_VALUE

    g = sub.add_parser("figures", help="regenerate Figs 2-11 of the paper into a directory")
    g.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    g.add_argument("--quick", action="store_true", help="coarse sweeps (for tests)")
    g.set_defaults(func=_cmd_figures)

    from .compilation import GROUPS  # no numba import before a command runs

    c = sub.add_parser("compile", help="compile and cache every kernel (for images, clusters, CI)")
    c.add_argument("groups", nargs="*", metavar="GROUP",
                   help=f"kernel groups (default all): {', '.join(GROUPS)}")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=_cmd_compile)
    _add_pde_parser(sub)
    return p


def main(argv=None):
    ns = build_parser().parse_args(argv)
    if ns.command == "compile":
        return ns.func(ns)
    from .compilation import compile_notice

    with compile_notice(_kernel_groups(ns)):
        return ns.func(ns)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
