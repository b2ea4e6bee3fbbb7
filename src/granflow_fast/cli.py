"""Command-line front end: ``granflow deadzone | solve | phase``.

Every command prints a readable summary, or one JSON object with ``--json``.
Invalid input exits with status 2 and a one-line message on stderr; nothing is
written before the input has been validated.
"""

from __future__ import annotations

import argparse
import json
import math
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


def _fail(message):
    sys.stderr.write(f"granflow: error: {message}\n")
    return 2


def _emit(result, as_json, lines):
    if as_json:
        print(json.dumps(result.to_dict(), allow_nan=False))
    else:
        print("\n".join(lines))


def _fmt(x, spec=".10g"):
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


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
    lines = [f"constant friction dead zone (de Ryck et al., Sect. 3), R = tan(theta)/mu = {r.R:.10g}",
             f"status: {r.status}"]
    if r.success:
        lines += [
            f"Lambda (traced, Eqs 10-11)        = {_fmt(r.Lambda)}",
            f"Lambda (Eq. 14)                   = {_fmt(r.Lambda_eq14)}",
            f"wall tangency depth / a           = {_fmt(r.wall_tangency_depth_over_a)}"
            "   (= Lambda (1 - 1/R); the paper prints 1 - 1/R)",
            f"tangency point (X_t, Y_t) = x/h, y/h = ({_fmt(r.X_t)}, {_fmt(r.Y_t)})",
            f"rtol = {r.rtol:g}, nfev = {r.nfev}",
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
    _emit(r, ns.json, lines)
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
    """CSV with the axis profile w(0, h) and, for a rough wall, the wall profile w(a, y)."""
    import csv

    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["location", "depth_m", "w_m_per_s"])
        for h, w in zip(r.profile_h, r.profile_w):
            out.writerow(["axis", repr(float(h)), repr(float(w))])
        if r.wall_y is not None:
            for y, w in zip(r.wall_y, r.wall_w):
                out.writerow(["wall", repr(float(y)), repr(float(w))])


def _cmd_solve(ns):
    from . import api

    try:
        law = _law_from_ns(ns)
        r = api.solve_channel(ns.theta, half_width=ns.half_width, diameter=ns.diameter, g=ns.g,
                              law=law, wall=ns.wall, rtol=ns.rtol)
    except ValueError as exc:
        return _fail(str(exc))
    except NotImplementedError as exc:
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
                plotting.plot_flow_net(api.flow_net(ns.theta, law=law), ns.plot, ns.theta)
            else:
                plotting.plot_field(api.velocity_field(
                    ns.theta, half_width=ns.half_width, diameter=ns.diameter, g=ns.g, law=law,
                    rtol=ns.rtol), ns.plot)
        except OSError as exc:
            return _fail(f"cannot write {ns.plot}: {exc}")
    lines = [f"granular channel flow, theta = {r.theta_deg:g} deg, wall = {r.wall}, law = {law!r}",
             f"status: {r.status}"]
    if r.success:
        lines += [
            f"H* (B* = 1/2, Eq. 28)          = {_fmt(r.H_star)}",
            f"psi* = -ln(H*)/2 (Eq. 30)      = {_fmt(r.psi_star)}",
            f"B_max(H*) (Eq. 25)             = {_fmt(r.B_max_at_H_star)}",
            f"h_Bagnold                      = {_fmt(r.h_bagnold)} m   (h_Bagnold/a = {_fmt(r.h_bagnold_over_a)})",
            f"L_theta (App. B)               = {_fmt(r.L_theta)}",
            f"surface slope dY/dX (Eq. 33)   = {_fmt(r.surface_slope)}",
            f"V_max (axis, surface)          = {_fmt(r.v_max)} m/s" + ("   (Eq. 37)" if r.wall == "no-slip" else ""),
            f"q (exact integral of w)        = {_fmt(r.q)} m^2/s per unit width 2a",
            f"q_paper (Eq. 39, no-slip)      = {_fmt(r.q_paper)} m^2/s",
            f"a = {r.half_width:g} m, d = {r.diameter:g} m, g = {r.g:g} m/s^2, rtol = {r.rtol:g}",
        ]
        if r.wall == "rough":
            lines[-1:-1] = [
                f"h_max (end of the flow on the axis) = {_fmt(r.h_max)} m   (h_max/a = {_fmt(r.h_max_over_a)})",
                f"w_wall_surface (wall slip at y = 0) = {_fmt(r.w_wall_surface)} m/s",
                f"Lambda a, dead zone for mu = mu_s    = {_fmt(r.Lambda_mu_s * r.half_width)} m (Eq. 14)",
            ]
    else:
        lines.append(r.message)
    _emit(r, ns.json, lines)
    return 0


# ------------------------------------------------------------------ phase


def _cmd_phase(ns):
    from . import api

    try:
        law = _law_from_ns(ns)
        d = api.phase_diagram(ns.theta, law=law)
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


# ------------------------------------------------------------------ parser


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
    s.add_argument("--theta", type=_finite_float, default=22.6, help="slope in degrees (default 22.6)")
    s.add_argument("--wall", choices=["rough", "no-slip"], default="rough",
                   help="rough: wall slip and matching zone (default); no-slip: Bagnold zone only")
    s.add_argument("--half-width", type=_finite_float, default=0.05, help="a [m] (default 0.05)")
    s.add_argument("--diameter", type=_finite_float, default=0.5e-3, help="d [m] (default 0.5e-3)")
    s.add_argument("--g", type=_finite_float, default=9.81, help="gravity [m/s^2]")
    s.add_argument("--mu-s", type=_finite_float, default=None, help="Jop law mu_s (0.38)")
    s.add_argument("--mu-2", type=_finite_float, default=None, help="Jop law mu_2 (0.64)")
    s.add_argument("--i0", type=_finite_float, default=None, help="Jop law I0 (0.28)")
    s.add_argument("--rtol", type=_positive_float, default=None,
                   help="tolerance (default 1e-10 no-slip, 1e-7 rough)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--profiles", metavar="FILE.csv",
                   help="write the axis and wall velocity profiles as CSV")
    s.add_argument("--plot", metavar="FILE",
                   help="draw the velocity field (rough) or the flow net (no-slip, Fig. 6) into FILE")
    s.set_defaults(func=_cmd_solve)

    f = sub.add_parser("phase", help="psi phase diagram (Eq. 30, Fig. 4)")
    f.add_argument("--theta", type=_finite_float, default=22.6, help="slope in degrees (default 22.6)")
    f.add_argument("--mu-s", type=_finite_float, default=None, help="Jop law mu_s (0.38)")
    f.add_argument("--mu-2", type=_finite_float, default=None, help="Jop law mu_2 (0.64)")
    f.add_argument("--i0", type=_finite_float, default=None, help="Jop law I0 (0.28)")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.add_argument("--plot", metavar="FILE", help="draw Fig. 4 into FILE")
    f.set_defaults(func=_cmd_phase)

    g = sub.add_parser("figures", help="regenerate Figs 2-11 of the paper into a directory")
    g.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    g.add_argument("--quick", action="store_true", help="coarse sweeps (for tests)")
    g.set_defaults(func=_cmd_figures)
    return p


def main(argv=None):
    ns = build_parser().parse_args(argv)
    return ns.func(ns)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
