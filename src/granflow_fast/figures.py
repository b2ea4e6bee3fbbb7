"""Figs. 2–11 of de Ryck, Ansart & Dodds from the package, one file each, with captions.

:func:`make_all` computes the data of every figure through the API, draws it with
:mod:`granflow_fast.plotting`, writes ``index.md`` (one caption line per figure) and returns
the data it plotted, so that a test can check the physics without reading images.

Scalings.  Lengths are scaled by the half-width a, velocities by ``sqrt(g a)`` and the flux
per unit channel width ``q = Q / W`` (``W = 2a``, ``Q`` the volume flux in m³/s; this is the
package's ``ChannelResult.q``, Eq. 38) by ``a sqrt(g a)``:

.. math::  q^* = \\frac{Q}{W a \\sqrt{g a}}, \\qquad V^* = \\frac{V_{max}}{\\sqrt{g a}},
           \\qquad h / a.

The paper does not print its scaling of Figs. 7–9.  The width is the natural length of the
model: ``h_Bagnold / a`` and ``h_max / a`` depend on the slope only, and Figs. 10–11 already use
``w / sqrt(g a)``.  Jop et al. scale with the grain size instead; Figs. 7–8 carry that scaling
on their top axis, ``Q / (W d sqrt(g d)) = q* (a/d)^{3/2}``.  Their experimental points are not
bundled with the package.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from . import api, plotting
from ._validate import check_number
from .rheology import JopLaw

#: Slope of Figs. 4, 6, 10 and of the velocity field (the paper's θ = 22.6°).
THETA_PAPER = 22.6
#: ``R = tan θ / μ`` of the two characteristics of Fig. 2; Fig. 3 is the dead zone of the second.
R_FIG2 = (0.96, 1.09)
#: Slopes of the rough-wall sweep (Figs. 7–9), full and quick mode (about 60 ms per slope).
N_ROUGH, N_ROUGH_QUICK = 48, 10
#: Slopes of the no-slip sweep (Figs. 5, 7–9), full and quick mode (under 1 ms per slope).
N_NOSLIP, N_NOSLIP_QUICK = 241, 41
#: Ends of the no-slip sweep: ``(tan θ - μs) / (μ2 - μs)`` from 1e-6 to 1 - 1e-6.  h_Bagnold goes
#: to 0 like the square root of the distance to either end, so it is 1e-3 of its scale there.
NOSLIP_END_GAP = 1e-6
#: Ends of the rough-wall sweep, in tan θ.  Closer than about 3e-4 to μs the rough-wall solver
#: returns "no iso-line from this depth can be tangent to the wall" at its default tolerance.
ROUGH_END_GAP = 1e-3
#: Fig. 11: slopes as fractions of the way from μs to μ2, then the paper's last three profiles
#: at 0.991, 0.994 and 0.997 μ2.
FIG11_FRACTIONS = (0.05, 0.2, 0.4, 0.6, 0.8)
FIG11_MU2_FRACTIONS = (0.991, 0.994, 0.997)
#: Coulomb walls of the side-wall figures, and their slopes (full mode; quick: N_ROUGH_QUICK).
COULOMB_MU_W = (0.2, 0.3, 0.4, 0.5)
N_COULOMB = 32
#: Grid of the velocity field, full and quick mode.
FIELD_GRID, FIELD_GRID_QUICK = (201, 121), (81, 51)
#: Pixels of the high-resolution (θ, ψ) phase map and of the matching-ODE direction field
#: (granflow_fast.phasemap), full and quick mode.
PHASEMAP_RES, PHASEMAP_RES_QUICK = 512, 64
MATCHING_RES, MATCHING_RES_QUICK = 48, 16

JOP_NOT_BUNDLED = "Jop et al.'s experimental points (Ref. 6) are not bundled"


def slopes(lo, hi, n):
    """``n`` values of tan θ from ``lo`` to ``hi``, clustered at both ends (Chebyshev points).

    Every quantity of Figs. 5 and 7–9 varies fastest near μs and μ2.
    """
    s = np.linspace(0.0, 1.0, n)
    return lo + (hi - lo) * 0.5 * (1.0 - np.cos(np.pi * s))


def _theta(tan_theta):
    return math.degrees(math.atan(tan_theta))


def sweep(tans, wall, *, half_width=0.05, diameter=0.5e-3, g=9.81, law=None, mu_w=None):
    """Solve the channel at each slope; arrays of the scaled quantities of Figs. 5, 7–9.

    Returns
    -------
    dict
        ``tan_theta``, ``q_star`` = q / (a sqrt(g a)), ``v_star`` = V_max / sqrt(g a),
        ``h_over_a`` (h_Bagnold/a no-slip, h_max/a rough), ``h_bagnold_over_a``,
        ``q_paper_star`` (Eq. 39, no-slip only, else NaN), ``rtol`` used at each slope, and
        ``failed``: the ``(tan θ, message)`` of slopes left out.
    """
    a, scale = half_width, math.sqrt(g * half_width)
    keys = ("tan_theta", "q_star", "v_star", "h_over_a", "h_bagnold_over_a", "q_paper_star",
            "rtol")
    out = {k: [] for k in keys}
    failed = []
    for t in tans:
        kw = dict(half_width=a, diameter=diameter, g=g, law=law, wall=wall, profiles=False)
        if wall == "coulomb":
            kw["mu_w"] = mu_w
        r = api.solve_channel(_theta(t), **kw)
        if not r.success:
            failed.append((float(t), r.message))
            continue
        out["tan_theta"].append(r.tan_theta)
        out["q_star"].append(r.q / (a * scale))
        out["v_star"].append(r.v_max / scale)
        out["h_over_a"].append(r.h_bagnold_over_a if wall == "no-slip" else r.h_max_over_a)
        out["h_bagnold_over_a"].append(r.h_bagnold_over_a)
        out["q_paper_star"].append(r.q_paper / (a * scale) if wall == "no-slip" else math.nan)
        out["rtol"].append(r.rtol)
    out = {k: np.array(v, dtype=float) for k, v in out.items()}
    out["failed"] = failed
    out["wall"] = wall
    return out


class _Context:
    """What the figures share: parameters, the output directory, and data computed once."""

    def __init__(self, out_dir, quick, theta_deg, half_width, diameter, g, law):
        self.out_dir = out_dir
        self.quick = quick
        self.theta = theta_deg
        self.a = half_width
        self.d = diameter
        self.g = g
        self.law = law
        self.mu_s, self.mu_2 = law.tan_range
        self.geom = dict(half_width=half_width, diameter=diameter, g=g, law=law)
        self._cache = {}

    def cached(self, key, fn):
        if key not in self._cache:
            self._cache[key] = fn()
        return self._cache[key]

    def path(self, name):
        return os.path.join(self.out_dir, name)

    @property
    def law_text(self):
        if isinstance(self.law, JopLaw):
            return (f"Jop law μs = {self.law.mu_s:g}, μ2 = {self.law.mu_2:g}, "
                    f"I0 = {self.law.I0:g}")
        return repr(self.law)

    @property
    def geom_text(self):
        return f"a = {self.a:g} m, d = {self.d * 1e3:g} mm, g = {self.g:g} m/s²"

    # shared data -------------------------------------------------------------------

    def noslip(self):
        def run():
            n = N_NOSLIP_QUICK if self.quick else N_NOSLIP
            span = self.mu_2 - self.mu_s
            tans = slopes(self.mu_s + NOSLIP_END_GAP * span, self.mu_2 - NOSLIP_END_GAP * span, n)
            return sweep(tans, "no-slip", **self.geom)
        return self.cached("noslip", run)

    def rough(self):
        def run():
            n = N_ROUGH_QUICK if self.quick else N_ROUGH
            tans = slopes(self.mu_s + ROUGH_END_GAP, self.mu_2 - ROUGH_END_GAP, n)
            return sweep(tans, "rough", **self.geom)
        return self.cached("rough", run)

    def field(self):
        nx, ny = FIELD_GRID_QUICK if self.quick else FIELD_GRID
        return self.cached("field", lambda: api.velocity_field(
            self.theta, half_width=self.a, diameter=self.d, g=self.g, law=self.law, nx=nx,
            ny=ny, n_lines=20 if self.quick else 40))

    @property
    def grain_factor(self):
        """``Q / (W d sqrt(g d)) = q* (a/d)^{3/2}``: Jop et al.'s grain scaling of the flux."""
        return (self.a / self.d) ** 1.5


# ----------------------------------------------------------------------------- figures


def _fig02(ctx):
    lo_R, hi_R = R_FIG2
    hi = api.characteristic_curve(hi_R)
    lo = api.characteristic_curve(lo_R, x_stop=float(hi[-1, 0]))
    name = "fig02_characteristics.png"
    plotting.plot_characteristics([(lo_R, lo), (hi_R, hi)], ctx.path(name))
    return name, (
        f"Paper Fig. 2: constant-friction characteristics (Eqs. 10–13) from (0, h), in x/h and "
        f"y/h, for R = tanθ/μ = {lo_R:g} (dashed: bends down, no steady flow) and {hi_R:g} "
        f"(solid: cycloid tangent to the wall at X = {hi[-1, 0]:.4f}, Y = {hi[-1, 1]:.4f})."
    ), {"R": R_FIG2, "curves": [lo, hi]}


def _fig03(ctx):
    R = R_FIG2[1]
    r = api.solve_deadzone(R)
    curve = api.characteristic_curve(R)
    name = "fig03_deadzone.png"
    plotting.plot_deadzone_section(r, curve, ctx.path(name))
    return name, (
        f"Paper Fig. 3: constant-friction dead zone in the cross-section (x/a, y/a) for "
        f"R = {R:g}: Λ = {r.Lambda:.5f} (Eq. 14: {r.Lambda_eq14:.5f}); the wall above the dead "
        f"zone, y < Λa(1 − 1/R) = {r.wall_tangency_depth_over_a:.5f} a, in red "
        "(the printed a(1 − 1/R) is corrected, docs/paper-notes.md §1)."
    ), {"R": R, "Lambda": r.Lambda, "Lambda_eq14": r.Lambda_eq14,
        "wall_tangency_depth_over_a": r.wall_tangency_depth_over_a,
        "x": r.Lambda * curve[:, 0], "y": r.Lambda * curve[:, 1]}


def _fig04(ctx):
    d = api.phase_diagram(ctx.theta, law=ctx.law)
    name = "fig04_phase.png"
    plotting.plot_phase(d, ctx.path(name))
    return name, (
        f"Paper Fig. 4: ψ phase diagram dψ/d ln h = B* − 1/2 against ψ (Eq. 30) at "
        f"θ = {ctx.theta:g}°, {ctx.law_text}: fixed point ψ* = {d['psi_star']:.5f}; no solution "
        f"(B* > B_max, shaded) left of the cross at ψ = {d['psi_cross']:.5f}."
    ), d


def _fig05(ctx):
    ns = ctx.noslip()
    r = api.solve_channel(ctx.theta, wall="no-slip", **ctx.geom)
    name = "fig05_bagnold_depth.png"
    plotting.plot_bagnold_depth(ns["tan_theta"], ns["h_over_a"], ctx.path(name),
                                mu_s=ctx.mu_s, mu_2=ctx.mu_2,
                                mark=(r.tan_theta, r.h_bagnold_over_a, f"θ = {ctx.theta:g}°"))
    i = int(np.argmax(ns["h_over_a"]))
    return name, (
        f"Paper Fig. 5: depth of the Bagnold zone h_Bagnold/a against tanθ over "
        f"μs < tanθ < μ2 ({ns['tan_theta'].size} slopes, {ctx.law_text}); maximum "
        f"{ns['h_over_a'][i]:.4f} at tanθ = {ns['tan_theta'][i]:.4f}; it goes to 0 like the "
        "square root of the distance to either end."
    ), {"tan_theta": ns["tan_theta"], "h_bagnold_over_a": ns["h_over_a"],
        "mu_s": ctx.mu_s, "mu_2": ctx.mu_2, "failed": ns["failed"]}


def _fig06(ctx):
    net = api.flow_net(ctx.theta, law=ctx.law)
    f = ctx.field()
    hx, hy = f["hmax_line"]
    hmax_line = (hx / ctx.a, hy / ctx.a)
    name = "fig06_zones.png"
    plotting.plot_zones(net, ctx.path(name), ctx.theta, hmax_line=hmax_line)
    r = f["result"]
    dz = net["deadzone"]
    return name, (
        f"Paper Fig. 6: flowing and non-flowing zones at θ = {ctx.theta:g}° in x/a, y/a: Bagnold "
        f"zone (solid, h_Bagnold/a = {net['h_bagnold_over_a']:.4f}) with its iso-velocity lines "
        f"and ξ-lines (flow net, Eq. 19), constant-friction dead zone for μ = μs (dashed, "
        f"Λ = {dz['Lambda']:.4f}) and the end of the rough-wall matching zone (dotted, "
        f"h_max/a = {r.h_max_over_a:.4f})."
    ), {"h_bagnold_over_a": net["h_bagnold_over_a"], "boundary": net["boundary"],
        "deadzone": dz, "Lambda_mu_s": dz["Lambda"], "hmax_line": hmax_line,
        "h_max_over_a": r.h_max_over_a, "iso": net["iso"], "xi": net["xi"]}


_Q_LABEL = r"$q^* = Q\,/\,(W a \sqrt{g a})$   (Q/W: flux per unit width, W = 2a)"
_SWEEP_NOTE = JOP_NOT_BUNDLED


def _sweep_text(ctx):
    ns, ro = ctx.noslip(), ctx.rough()
    text = (f"{ns['tan_theta'].size} no-slip and {ro['tan_theta'].size} rough-wall slopes, "
            f"{ctx.law_text}, {ctx.geom_text}")
    if ro["failed"]:
        text += f"; {len(ro['failed'])} rough-wall slope(s) failed and are left out"
    return text


def _top_axis(ctx):
    return (ctx.grain_factor,
            rf"$Q\,/\,(W d \sqrt{{g d}}) = q^* (a/d)^{{3/2}}$,  a/d = {ctx.a / ctx.d:g}")


def _fig07(ctx):
    ns, ro = ctx.noslip(), ctx.rough()
    name = "fig07_slope_vs_flux.png"
    curves = [
        dict(x=ns["q_star"], y=ns["tan_theta"], style="k--", label="no-slip wall (exact flux)"),
        dict(x=ns["q_paper_star"], y=ns["tan_theta"], style=":", color="0.5", lw=1.0,
             label="no-slip, Eq. 39 (strip approximation)"),
        dict(x=ro["q_star"], y=ro["tan_theta"], style="k-", label="rough wall (slip, Sect. 4.2.2)"),
    ]
    plotting.plot_sweep(curves, ctx.path(name), xlabel=_Q_LABEL, ylabel="tan θ",
                        title="Fig. 7: slope against scaled flux", top_axis=_top_axis(ctx),
                        note=_SWEEP_NOTE, xlim=_flux_xlim(ro), legend_loc="center left")
    i = int(np.argmax(ns["q_star"]))
    return name, (
        f"Paper Fig. 7: slope tanθ against the scaled flux q* = Q/(W a √(g a)) (top axis: "
        f"Q/(W d √(g d))); dashed no-slip (exact flux; dotted: the paper's Eq. 39), solid rough "
        f"wall; the no-slip flux peaks at q* = {ns['q_star'][i]:.3g} (tanθ = "
        f"{ns['tan_theta'][i]:.4f}) and falls towards μ2. {_sweep_text(ctx)}. "
        f"{JOP_NOT_BUNDLED}."
    ), {"no_slip": ns, "rough": ro, "grain_factor": ctx.grain_factor}


def _flux_xlim(ro):
    q = ro["q_star"]
    return (q.min() / 3.0, q.max() * 3.0) if q.size else None


def _fig08(ctx):
    ns, ro = ctx.noslip(), ctx.rough()
    name = "fig08_vmax_vs_flux.png"
    curves = [
        dict(x=ns["q_star"], y=ns["v_star"], style="k--", label="no-slip wall"),
        dict(x=ro["q_star"], y=ro["v_star"], style="k-", label="rough wall (slip, Sect. 4.2.2)"),
    ]
    plotting.plot_sweep(curves, ctx.path(name), xlabel=_Q_LABEL, ylabel=r"$V_{max} / \sqrt{g a}$",
                        ylog=True, title="Fig. 8: scaled maximum velocity against scaled flux",
                        top_axis=_top_axis(ctx), note=_SWEEP_NOTE, xlim=_flux_xlim(ro),
                        legend_loc="upper left")
    return name, (
        "Paper Fig. 8: surface velocity on the axis V_max/√(g a) against q*, dashed no-slip "
        "(diverges as tanθ → μ2 while its flux falls), solid rough wall. "
        f"{_sweep_text(ctx)}. {JOP_NOT_BUNDLED}."
    ), {"no_slip": ns, "rough": ro}


def _fig09(ctx):
    ns, ro = ctx.noslip(), ctx.rough()
    name = "fig09_depth_vs_flux.png"
    curves = [
        dict(x=ns["q_star"], y=ns["h_over_a"], style="k--", label="no-slip wall: h_Bagnold / a"),
        dict(x=ro["q_star"], y=ro["h_over_a"], style="k-", label="rough wall: h_max / a"),
    ]
    plotting.plot_sweep(curves, ctx.path(name), xlabel=_Q_LABEL,
                        ylabel="maximum depth of the flowing zone / a",
                        title="Fig. 9: scaled depth of the flowing zone against scaled flux",
                        note=_SWEEP_NOTE, xlim=_flux_xlim(ro), legend_loc="upper left")
    return name, (
        "Paper Fig. 9: maximum depth of the flowing zone on the axis against q*: dashed "
        "no-slip h_Bagnold/a, solid rough wall h_max/a. "
        f"{_sweep_text(ctx)}. {JOP_NOT_BUNDLED}."
    ), {"no_slip": ns, "rough": ro}


def _fig10(ctx):
    r = ctx.field()["result"]
    name = "fig10_profiles.png"
    plotting.plot_profiles(r, ctx.path(name))
    s = math.sqrt(ctx.g * ctx.a)
    return name, (
        f"Paper Fig. 10: rough-wall velocity profiles w/√(g a) against depth/a at "
        f"θ = {ctx.theta:g}°, on the axis x = 0 (solid) and the wall sliding velocity at x = ±a "
        f"(dashed); the circle is the start of the matching, w = w(±a, 0) = "
        f"{r.w_wall_surface / s:.4f} √(g a) at h_Bagnold/a = {r.h_bagnold_over_a:.4f}. "
        f"{ctx.law_text}, {ctx.geom_text}."
    ), {"h_over_a": r.profile_h / ctx.a, "w_star": r.profile_w / s,
        "wall_y_over_a": r.wall_y / ctx.a, "wall_w_star": r.wall_w / s,
        "circle": (r.w_wall_surface / s, r.h_bagnold_over_a), "h_max_over_a": r.h_max_over_a}


def _fig11(ctx):
    fr = FIG11_FRACTIONS[1::2] if ctx.quick else FIG11_FRACTIONS
    tans = [ctx.mu_s + f * (ctx.mu_2 - ctx.mu_s) for f in fr]
    tans += [f * ctx.mu_2 for f in FIG11_MU2_FRACTIONS]
    results = []
    for t in tans:
        r = api.solve_channel(_theta(t), **ctx.geom)
        if not r.success:
            raise RuntimeError(f"Fig. 11: rough wall failed at tan(theta) = {t:.6g}: {r.message}")
        results.append(r)
    name = "fig11_profile_family.png"
    plotting.plot_profile_family(results, ctx.path(name))
    s = math.sqrt(ctx.g * ctx.a)
    return name, (
        "Paper Fig. 11: rough-wall axis profiles w(0, y)/√(g a) against depth/a for tanθ = "
        + ", ".join(f"{t:.4f}" for t in tans)
        + f" (from μs to close to μ2; the last three are {', '.join(map(str, FIG11_MU2_FRACTIONS))}"
        f" μ2); circles at the limit of the Bagnold zone. {ctx.law_text}, {ctx.geom_text}."
    ), {"tan_theta": np.array(tans), "v_max_star": np.array([r.v_max / s for r in results]),
        "w_wall_surface_star": np.array([r.w_wall_surface / s for r in results]),
        "h_bagnold_over_a": np.array([r.h_bagnold_over_a for r in results]),
        "profiles": [(r.profile_h / ctx.a, r.profile_w / s) for r in results]}


def _field(ctx):
    f = ctx.field()
    name = "field_velocity.png"
    plotting.plot_field_zones(f, ctx.path(name))
    r = f["result"]
    ny, nx = f["w"].shape
    return name, (
        f"Velocity field w(x, y)/√(g a) of the rough-wall solution at θ = {ctx.theta:g}° "
        f"({nx}×{ny} grid, interpolated between traced iso-lines) with its iso-velocity lines "
        f"and three zones: Bagnold zone above the solid line (h_Bagnold/a = "
        f"{r.h_bagnold_over_a:.4f}), matching zone (wall slip) down to the dashed line "
        f"(h_max/a = {r.h_max_over_a:.4f}), dead zone (w = 0, grey); no paper figure "
        f"(Sects. 4.2.1–4.2.2). "
        f"{ctx.law_text}, {ctx.geom_text}."
    ), {"x": f["x"], "y": f["y"], "w": f["w"], "zone": f["zone"]}


def _phasemap_module():
    """:mod:`granflow_fast.phasemap` (high-resolution phase maps), or None if absent."""
    try:
        from . import phasemap
    except ImportError:
        return None
    return phasemap


def _phasemap(ctx):
    pm = _phasemap_module()
    res = PHASEMAP_RES_QUICK if ctx.quick else PHASEMAP_RES
    m = pm.phase_map(res=res, law=ctx.law)
    name = "phasemap_theta_psi.png"
    pm.plot_phase_map(m, ctx.path(name))
    th = m["theta_deg"]
    return name, (
        f"High-resolution ψ phase map (Eq. 30; paper Fig. 4 extended to every slope): "
        f"dψ/d ln h = B* − 1/2 over θ = {th[0]:.3f}–{th[-1]:.3f}° and ψ = "
        f"{m['psi'][0]:.3f}–{m['psi'][-1]:.3f} ({th.size}×{m['psi'].size} pixels), the "
        f"no-solution region B* > B_max hatched, the fixed-point curve ψ*(θ), and where each "
        f"B* line reaches the surface. {ctx.law_text}."
    ), m


def _matching_map(ctx):
    pm = _phasemap_module()
    res = MATCHING_RES_QUICK if ctx.quick else MATCHING_RES
    f = pm.matching_field(ctx.theta, res=res, law=ctx.law)
    name = "phasemap_matching.png"
    pm.plot_matching_field(f, ctx.path(name))
    return name, (
        f"Direction field of the rough-wall matching ODE dψ/d ln h = β/v − 1/2 at "
        f"θ = {ctx.theta:g}° over (ln h/a, ψ) ({f['z'].size}×{f['psi'].size} wall-tangency "
        f"shootings) with the solution ψ(ln h/a) of solve_channel to h_max (Sect. 4.2.2; no "
        f"paper figure). {ctx.law_text}."
    ), f


def _walls(ctx):
    """Coulomb-wall sweeps for ``COULOMB_MU_W`` (the rough wall is ``ctx.rough()``)."""
    def run():
        n = N_ROUGH_QUICK if ctx.quick else N_COULOMB
        tans = slopes(ctx.mu_s + ROUGH_END_GAP, ctx.mu_2 - ROUGH_END_GAP, n)
        return {m: sweep(tans, "coulomb", mu_w=m, **ctx.geom) for m in COULOMB_MU_W}
    return ctx.cached("coulomb", run)


def _wall_curves(ctx, x, y):
    walls, ro = _walls(ctx), ctx.rough()
    curves = [dict(x=walls[m][x], y=walls[m][y], style=st, label=f"Coulomb wall, μ_w = {m:g}")
              for m, st in zip(COULOMB_MU_W, ("-", "--", "-.", ":"))]
    curves.append(dict(x=ro[x], y=ro[y], style="k-", lw=2.2, label="rough wall"))
    return curves


def _missing(ctx):
    n = sum(len(w["failed"]) for w in _walls(ctx).values())
    return f"; {n} slope(s) without a finite depth or failed are left out" if n else ""


def _coulomb_depth(ctx):
    name = "coulomb_depth.png"
    plotting.plot_sweep(_wall_curves(ctx, "tan_theta", "h_over_a"), ctx.path(name),
                        xlabel="tan θ", ylabel="h_max / a", xlog=False, ylog=True,
                        title="Depth of the flowing zone on the axis, Coulomb side walls",
                        legend_loc="upper left")
    walls = _walls(ctx)
    return name, (
        "h_max/a against tanθ for Coulomb side walls μ_w = "
        + ", ".join(f"{m:g}" for m in COULOMB_MU_W)
        + " and the rough wall (the limit μ_w ≥ μ2): a smoother wall holds a deeper flowing "
        f"zone (Sect. 4.2.2, docs/paper-notes.md §10; no paper figure). {ctx.law_text}"
        f"{_missing(ctx)}."
    ), {"rough": ctx.rough(), **{f"mu_w={m:g}": walls[m] for m in COULOMB_MU_W}}


def _surface_profiles(ctx):
    name = "surface_velocity.png"
    results = [("rough wall", api.solve_channel(ctx.theta, **ctx.geom))]
    results += [(f"μ_w = {m:g}", api.solve_channel(ctx.theta, wall="coulomb", mu_w=m,
                                                   **ctx.geom)) for m in COULOMB_MU_W]
    results.append(("no-slip wall", api.solve_channel(ctx.theta, wall="no-slip", **ctx.geom)))
    ok = [(lab, r) for lab, r in results if r.success]
    s = math.sqrt(ctx.g * ctx.a)
    curves = [dict(x=r.surface_x / ctx.a, y=r.surface_w / s, style=st, label=lab)
              for (lab, r), st in zip(ok, ("k-", "-", "--", "-.", ":", "k--"))]
    plotting.plot_sweep(curves, ctx.path(name), xlabel="x / a", ylabel=r"$w(x, 0) / \sqrt{g a}$",
                        xlog=False, title=f"Surface velocity across the channel, θ = {ctx.theta:g}°",
                        legend_loc="lower left")
    return name, (
        f"Surface velocity w(x, 0)/√(g a) across the channel at θ = {ctx.theta:g}° for the rough, "
        "Coulomb and no-slip walls: the closed form of the Bagnold zone, w = w_wall + "
        "(V_max − w_wall)(1 − (x/a)^{3/2}) (the line from axis depth h reaches the surface at "
        f"x = a h/h_B); the wall slips at x = a except for the no-slip wall. {ctx.law_text}, "
        f"{ctx.geom_text}."
    ), {lab: (r.surface_x / ctx.a, r.surface_w / s) for lab, r in ok}


def _side_wall_scaling(ctx):
    name = "side_wall_scaling.png"
    walls = _walls(ctx)
    curves, fits = [], {}
    for m, st in zip(COULOMB_MU_W, ("-", "--", "-.", ":")):
        w = walls[m]
        x = w["h_over_a"] / 2.0  # h_max / W, W = 2a
        curves.append(dict(x=x, y=w["tan_theta"], style=st, label=f"μ_w = {m:g}"))
        fits[m] = _line_fit(x, w["tan_theta"], ctx.mu_s)
    plotting.plot_sweep(curves, ctx.path(name), xlabel="h_max / W", ylabel="tan θ", xlog=False,
                        title="Side-wall scaling: tan θ against h_max / W",
                        legend_loc="lower right")
    text = "; ".join(f"μ_w = {m:g}: slope {f['slope']:.3g} (μ_w/slope {m / f['slope']:.3g}), "
                     f"intercept {f['intercept']:.4f}, largest deviation {f['max_dev']:.2g}"
                     for m, f in fits.items())
    return name, (
        "tanθ against h_max/W (W = 2a) for Coulomb side walls, the scaling channel experiments "
        "report (Taberlet et al. 2003, Jop et al. 2005: tanθ ≈ μs + μ_w h/W).  Least-squares "
        "lines over the slopes with h_max/W <= 1: " + text + ".  The model's curves are not "
        f"straight lines: they rise from μs at h_max → 0 and bend up towards μ2. {ctx.law_text}"
        f"{_missing(ctx)}."
    ), {"fits": fits, **{f"mu_w={m:g}": walls[m] for m in COULOMB_MU_W}}


def _line_fit(x, y, mu_s):
    """Least-squares line ``y = intercept + slope x`` over ``x <= 1``, and its worst misfit."""
    keep = np.isfinite(x) & (x <= 1.0)
    if np.count_nonzero(keep) < 3:
        return {"slope": math.nan, "intercept": math.nan, "max_dev": math.nan, "n": 0}
    slope, intercept = np.polyfit(x[keep], y[keep], 1)
    dev = np.max(np.abs(intercept + slope * x[keep] - y[keep]))
    return {"slope": float(slope), "intercept": float(intercept), "max_dev": float(dev),
            "n": int(np.count_nonzero(keep)), "mu_s": mu_s}


FIGURES = (
    ("fig02", _fig02), ("fig03", _fig03), ("fig04", _fig04), ("fig05", _fig05),
    ("fig06", _fig06), ("fig07", _fig07), ("fig08", _fig08), ("fig09", _fig09),
    ("fig10", _fig10), ("fig11", _fig11), ("field", _field),
    ("coulomb_depth", _coulomb_depth), ("surface_velocity", _surface_profiles),
    ("side_wall_scaling", _side_wall_scaling),
)
#: Drawn when :mod:`granflow_fast.phasemap` is importable.
PHASEMAP_FIGURES = (("phasemap", _phasemap), ("matching_field", _matching_map))


def _prepare_out_dir(out_dir):
    out_dir = os.fspath(out_dir)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the output directory {out_dir!r}: "
                         f"{exc.strerror or exc}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise ValueError(f"the output directory {out_dir!r} is not writable")
    return out_dir


def make_all(out_dir, quick=False, *, theta_deg=THETA_PAPER, half_width=0.05, diameter=0.5e-3,
             g=9.81, law=None, progress=None):
    """Draw Figs. 2–11 of the paper and the velocity field into ``out_dir``, with ``index.md``.

    Parameters
    ----------
    out_dir : str or path
        Created if missing.  A path that cannot be a directory raises ``ValueError`` before
        anything is computed.
    quick : bool
        Fewer slopes in the sweeps (10 rough-wall, 41 no-slip instead of 48 and 241), fewer
        Fig. 11 profiles and a coarser field grid: for tests.
    theta_deg, half_width, diameter, g, law
        As in :func:`granflow_fast.api.solve_channel`; defaults are the paper's θ = 22.6° and
        a = 0.05 m, d = 0.5 mm, g = 9.81 m/s², the Jop law μs = 0.38, μ2 = 0.64, I0 = 0.28.
    progress : callable, optional
        Called with one line of text after each figure.

    Returns
    -------
    dict
        One entry per figure (keys ``"fig02"`` … ``"fig11"``, ``"field"``, and
        ``"phasemap"``, ``"matching_field"`` when :mod:`granflow_fast.phasemap` is
        available), each a dict with
        ``path``, ``caption`` (the line of index.md), ``seconds`` and ``data``: the arrays
        and numbers that were plotted.
    """
    out_dir = _prepare_out_dir(out_dir)
    law = api._resolve_law(law)
    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    ctx = _Context(out_dir, bool(quick), theta_deg, half_width, diameter, g, law)
    entries = {}
    todo = FIGURES + (PHASEMAP_FIGURES if _phasemap_module() is not None else ())
    for key, fn in todo:
        t0 = time.perf_counter()
        name, caption, data = fn(ctx)
        dt = time.perf_counter() - t0
        entries[key] = {"path": ctx.path(name), "file": name, "caption": caption,
                        "seconds": dt, "data": data}
        if progress is not None:
            progress(f"{name}  ({dt:.1f} s)")
    _write_index(ctx, entries)
    return entries


def _write_index(ctx, entries):
    lines = [
        "# Figures of de Ryck, Ansart & Dodds (Part I), regenerated by granflow_fast",
        "",
        f"Parameters: {ctx.law_text}; {ctx.geom_text}"
        + ("; quick mode (coarse sweeps)" if ctx.quick else "") + ".  Scalings: lengths by the "
        "half-width a, velocities by √(g a), the flux per unit width Q/W (W = 2a) by a √(g a) "
        "(q*); Jop et al.'s grain scaling is Q/(W d √(g d)) = q* (a/d)^{3/2}.",
        "",
    ]
    for e in entries.values():
        lines.append(f"- `{e['file']}` — {e['caption']}")
    with open(os.path.join(ctx.out_dir, "index.md"), "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
