"""Physics API: SI units, defaults, validation and result objects.

The compiled kernels (``granflow_fast.physics``) work in the paper's dimensionless
variables; this layer converts, validates and checks invariants before returning.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import results as res
from ._validate import check_number, check_rtol
from .physics import characteristics as ch
from .integrate.sampling import sample_trajectory
from .physics import constant_friction as cf
from .physics.scalars import noslip_scalars, rough_scalars
from .rheology import CustomLaw, JopLaw, Law

#: Default relative tolerance of the physics solves: every scalar is then within
#: 1e-8 relative of the high-precision computation (tests/test_bagnold.py).
DEFAULT_RTOL = 1e-10
#: Default tolerance of the rough-wall march (its line traces run at
#: physics.matching.INNER_RTOL_FACTOR times it).  One default at every slope: h_max, v_max, q
#: and w_wall_surface are then within ROUGH_ACCURACY_PER_RTOL * rtol relative of the
#: independent quadrature computation (tests/test_matching_vs_quadrature.py).
DEFAULT_RTOL_ROUGH = 5e-9
#: The relative accuracy of the rough-wall scalars per unit rtol, measured at the default and
#: at two other tolerances against the independent reference (tests/test_rough_engine.py).
ROUGH_ACCURACY_PER_RTOL = 2.0
#: Points of the returned centre-line profile.
N_PROFILE = 201
#: Points of a rough or Coulomb result's axis profile in the Bagnold zone (0 <= h < h_B),
#: before the march's own samples.
N_PROFILE_BAGNOLD = 40

_WALLS = ("rough", "no-slip", "coulomb")


# ----------------------------------------------------------------------------- Sect. 3


def lambda_eq14(R):
    """Eq. 14: ``Λ = (1 + R) / (1 + arccos(-1/R) / k)``, ``k = sqrt(R² - 1)``.

    ``k`` is formed as ``sqrt((R - 1)(R + 1))`` so that ``R -> 1+`` keeps full precision.
    Returns NaN for ``R <= 1``.
    """
    R = float(R)
    if not R > 1.0:
        return math.nan
    k = math.sqrt((R - 1.0) * (R + 1.0))
    return (1.0 + R) / (1.0 + math.acos(-1.0 / R) / k)


def solve_deadzone(R=None, *, theta_deg=None, mu=None, rtol=DEFAULT_RTOL):
    """Constant-friction dead zone by tracing Eqs. 10–11 (Sect. 3).

    Give either ``R = tan θ / μ`` or both ``theta_deg`` and ``mu``.

    Returns
    -------
    DeadZoneResult
        ``status == "no_steady_flow"`` for ``R <= 1`` (the line bends down and meets the
        wall without becoming tangent).
    """
    rtol = check_rtol(rtol)
    if R is None:
        if theta_deg is None or mu is None:
            raise ValueError("give R, or both theta_deg and mu")
        theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
        mu = check_number("mu", mu, positive=True)
        R = math.tan(math.radians(theta_deg)) / mu
    else:
        if theta_deg is not None or mu is not None:
            raise ValueError("give R, or theta_deg and mu, not both")
        R = check_number("R", R, positive=True)
    st, X_t, Y_t, s_t, nfev = cf.trace_deadzone(R, rtol)
    nan = math.nan
    if st == cf.NO_STEADY_FLOW:
        return res.DeadZoneResult(
            res.NO_STEADY_FLOW,
            f"R = {R:.6g} <= 1: the iso-velocity line bends downwards and never meets the wall "
            "tangentially; no steady flow (Sect. 3)",
            R, nan, nan, nan, nan, nan, nan, int(nfev), rtol, theta_deg, mu)
    if st != cf.OK:
        return res.DeadZoneResult(
            res.FAILED, f"the trace of Eqs. 10-11 failed (kernel status {st})",
            R, nan, lambda_eq14(R), nan, nan, nan, nan, int(nfev), rtol, theta_deg, mu)
    Lam = 1.0 / X_t
    # invariant: the tangency point is where Eq. 35 gives dX/ds = 0, i.e. Y_t = 1 - 1/R
    if not abs(Y_t - (1.0 - 1.0 / R)) <= 1e3 * rtol * max(1.0, abs(Y_t)) + 1e-13:
        return res.DeadZoneResult(
            res.FAILED, f"invariant violated: Y_t = {Y_t!r} but 1 - 1/R = {1 - 1 / R!r}",
            R, nan, lambda_eq14(R), X_t, Y_t, nan, s_t, int(nfev), rtol, theta_deg, mu)
    return res.DeadZoneResult(
        res.OK, "ok", R, Lam, lambda_eq14(R), X_t, Y_t, Lam * Y_t, s_t, int(nfev), rtol,
        theta_deg, mu)


def characteristic_curve(R, *, x_stop=math.inf, rtol=1e-9):
    """Points ``(X, Y, α)`` of the constant-friction characteristic from ``(0, 1)`` (Eqs. 10–11).

    Stops at wall tangency (``R > 1``) or at ``X = x_stop``.  Returns an array of shape
    (m, 3) at the integrator's step points (for plots).
    """
    R = check_number("R", R, positive=True)
    if not R > 1.0 and not math.isfinite(x_stop):
        raise ValueError("for R <= 1 the line never becomes tangent: give a finite x_stop")
    st, ts, ys, Qs = cf.trace_dense(R, float(x_stop), check_rtol(rtol))
    if st != 1:
        raise RuntimeError(f"characteristic trace failed with integrator status {st}")
    return np.array(ys)


# ---------------------------------------------------------------------- Sect. 4


def _kernels_for(law):
    """The compiled kernel set of a law (built once per custom law)."""
    if isinstance(law, CustomLaw):
        if law.kernels is None:
            from .physics.custom import make_custom_kernels

            law.kernels = make_custom_kernels(law)
        return law.kernels, False
    return ch.BUILTIN, True


def _resolve_law(law):
    if law is None:
        return JopLaw()
    if not isinstance(law, Law):
        raise TypeError("law must be a granflow_fast.rheology.Law (JopLaw, LinearLaw, CustomLaw)")
    return law


def _wall_friction(wall, mu_w):
    """μ_w as the kernels take it: a finite value >= 0 for "coulomb", inf for "rough"."""
    if wall not in _WALLS:
        raise ValueError(f"wall must be one of {_WALLS}, got {wall!r}")
    if wall != "coulomb":
        if mu_w is not None:
            raise ValueError(f"mu_w is the friction of a Coulomb wall: give wall='coulomb' "
                             f"(got wall={wall!r})")
        return math.inf
    if mu_w is None:
        raise ValueError("wall='coulomb' needs mu_w, the wall's friction coefficient")
    return check_number("mu_w", mu_w, nonneg=True)


def solve_channel(theta_deg, *, half_width=0.05, diameter=0.5e-3, g=9.81, law=None,
                  wall="rough", mu_w=None, rtol=None, profiles=True, solid_fraction=1.0,
                  layer_depth=None):
    """Steady flow down a channel of half-width ``a`` (de Ryck et al., Sect. 4.2).

    Parameters
    ----------
    theta_deg : float
        Slope of the incline in degrees.
    half_width : float
        Channel half-width a [m] (the channel is 2a wide).
    diameter : float
        Grain diameter d [m].
    g : float
        Gravity [m/s²].
    law : Law, optional
        Friction law; default the Jop law of Eq. 31 with μs = 0.38, μ2 = 0.64, I0 = 0.28.
    wall : {"rough", "no-slip", "coulomb"}
        ``"no-slip"``: the Bagnold zone only, with a no-slip wall (Sect. 4.2.1, App. B).
        ``"rough"``: with the wall-slip matching zone (Sect. 4.2.2): the iso-velocity lines
        arrive tangent to the wall.  ``"coulomb"``: a wall of friction ``mu_w``,
        ``τ_w = min(μ_w, μ) σ_w``: the lines arrive at ``α_w = arcsin(min(μ_w/μ(I), 1))``
        (Sect. 4.2.2; docs/paper-notes.md §10).
    mu_w : float, optional
        The Coulomb wall's friction coefficient (``wall="coulomb"`` only), ``>= 0``.  With
        ``mu_w >= μ(I -> ∞)`` the wall is rough.
    rtol : float, optional
        Relative tolerance.  No-slip: of the traces and root finders (default 1e-10).
        Rough: of the march in depth; the line traces run at ``rtol/10`` (default 5e-9, at
        every slope: the scalars are then within 1e-8).
    profiles : bool
        Also return the velocity profiles on the axis and on the wall (rough wall: from the
        march's accepted steps and their dense output, no extra shootings), and the surface
        velocity across the channel, ``surface_x``/``surface_w`` (closed form).
    solid_fraction : float
        φ in ``(0, 1]``.  The model's inertial number uses the bulk density ``ρ = φ ρ_p``
        (``P = ρ g cos θ y``).  If the law's ``I0`` was fitted with the grain density ``ρ_p``
        (as in Jop et al. 2005), give φ: velocities and fluxes scale by ``sqrt(φ)``, depths
        do not (docs/paper-notes.md §11).  Default 1: ``I0`` refers to the bulk density.
    layer_depth : float, optional
        Depth D [m] of granular material in the channel.  The construction assumes a heap
        deep enough that the flowing zone ends inside it; where ``D <= h_max`` (or, for the
        no-slip wall, ``D <= h_bagnold``) the result has status ``"reaches_bottom"``, its
        numbers are those of the deep heap, and the message says so.

    Returns
    -------
    ChannelResult
        With ``status == "no_steady_flow"`` when ``tan θ`` is outside the law's range
        ``(μ(I=0), μ(I->∞))``.

    Notes
    -----
    No-slip scalars: the fixed point ``H*`` (``B*(H*) = 1/2``, corrected Eq. 28),
    ``psi_star = -ln(H*)/2`` (Eq. 30), ``h_bagnold = a H*/X_s`` where ``X_s`` is where the
    Bagnold line meets the surface, ``L_theta`` (App. B), ``surface_slope`` (Eq. 33),
    ``v_max`` (Eq. 37 at h = 0), ``q_paper`` (Eq. 39) and ``q``, the exact integral of
    ``w(x, y)`` over the Bagnold zone (docs/paper-notes.md §6).
    """
    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    a = check_number("half_width", half_width, positive=True)
    d = check_number("diameter", diameter, positive=True)
    g = check_number("g", g, positive=True)
    phi = check_number("solid_fraction", solid_fraction, positive=True)
    if phi > 1.0:
        raise ValueError(f"solid_fraction must be <= 1, got {phi!r}")
    if layer_depth is not None:
        layer_depth = check_number("layer_depth", layer_depth, positive=True)
    law = _resolve_law(law)
    mu_w = _wall_friction(wall, mu_w)
    if wall != "no-slip":
        _check_matching_law(law)
    if rtol is None:
        rtol = DEFAULT_RTOL if wall == "no-slip" else DEFAULT_RTOL_ROUGH
    rtol = check_rtol(rtol, lo=1e-13 if wall == "no-slip" else 1e-11, hi=1e-3)
    tan_theta = math.tan(math.radians(theta_deg))
    K, builtin = _kernels_for(law)
    p = law.params
    nan = math.nan
    common = dict(wall=wall, theta_deg=theta_deg, tan_theta=tan_theta, half_width=a,
                  diameter=d, g=g, rtol=rtol, law=law, solid_fraction=phi,
                  mu_w=mu_w if wall == "coulomb" else math.nan)
    g_I = g * phi  # the velocity scale sqrt(P/ρ_p) with P = φ ρ_p g cos θ y
    lo, hi = law.tan_range
    if not lo < tan_theta < hi:
        return res.ChannelResult(
            status=res.NO_STEADY_FLOW,
            message=(f"tan(theta) = {tan_theta:.6g} is outside ({lo:.6g}, {hi:.6g}): "
                     "no steady flow (Sect. 4.2)"),
            H_star=nan, psi_star=nan, B_max_at_H_star=nan, h_bagnold=nan, h_bagnold_over_a=nan,
            L_theta=nan, surface_slope=nan, v_max=nan, q=nan, q_paper=nan, nfev=0, **common)
    if mu_w == 0.0:
        return res.ChannelResult(
            status=res.NO_STEADY_FLOW,
            message=("a frictionless wall (mu_w = 0) holds no shear: the iso-velocity lines "
                     "meet it as they meet the axis, and the flowing zone has no finite depth"),
            H_star=nan, psi_star=nan, B_max_at_H_star=nan, h_bagnold=nan, h_bagnold_over_a=nan,
            L_theta=nan, surface_slope=nan, v_max=nan, q=nan, q_paper=nan, nfev=0, **common)
    # the rough-wall march traces its lines at rtol/100; so does its Bagnold part
    rtol_ns = rtol if wall == "no-slip" else rtol * 1e-2
    if builtin:
        out = ch.builtin_solve_noslip(tan_theta, p, rtol_ns)
    else:
        out = K.solve_noslip(tan_theta, p, rtol_ns, K.workspaces())
    st, H, Bm, xi_s, ell, area, nfev = out
    if st != ch.OK:
        status = res.NO_STEADY_FLOW if st == ch.NO_STEADY_FLOW else res.FAILED
        msg = ("no fixed point B*(H) = 1/2 exists: no steady flow" if st == ch.NO_STEADY_FLOW
               else KERNEL_MESSAGES.get(st, f"kernel status {st}"))
        return res.ChannelResult(
            status=status, message=msg, H_star=nan, psi_star=nan, B_max_at_H_star=nan,
            h_bagnold=nan, h_bagnold_over_a=nan, L_theta=nan, surface_slope=nan, v_max=nan,
            q=nan, q_paper=nan, nfev=int(nfev), **common)
    L_theta = ell / xi_s
    # invariant: the half line is longer than its chord from (0, H) to (X_s, 0)
    chord = math.hypot(xi_s, 1.0)
    if not ell >= chord * (1.0 - 1e3 * rtol_ns):
        return res.ChannelResult(
            status=res.FAILED, message=f"invariant violated: arc {ell!r} < chord {chord!r}",
            H_star=nan, psi_star=nan, B_max_at_H_star=nan, h_bagnold=nan, h_bagnold_over_a=nan,
            L_theta=nan, surface_slope=nan, v_max=nan, q=nan, q_paper=nan, nfev=int(nfev),
            **common)
    h_b, hb_over_a, L_theta, v_max, q, q_paper = noslip_scalars(
        theta_deg, H, xi_s, ell, area, law.I_ref, a, d, g_I)
    mu0 = float(K.mu_surface(p))
    slope = -math.sqrt((mu0 / tan_theta) ** 2 - 1.0) if math.isfinite(mu0) else -math.inf
    bagnold = dict(H_star=H, psi_star=-0.5 * math.log(H), B_max_at_H_star=Bm, h_bagnold=h_b,
                   h_bagnold_over_a=hb_over_a, L_theta=L_theta, surface_slope=slope,
                   q_paper=q_paper)
    if wall != "no-slip":
        r = _solve_rough(law, K, builtin, tan_theta, a, d, g_I, mu_w, rtol, profiles, common,
                         bagnold)
    else:
        extra = {}
        if profiles:
            C = law.I_ref / d * math.sqrt(g_I * math.cos(math.radians(theta_deg)) / H)
            hs = np.linspace(0.0, h_b, N_PROFILE)
            extra = dict(profile_h=hs, profile_w=2.0 / 3.0 * C * (h_b**1.5 - hs**1.5),
                         **_surface_velocity(a, h_b, 0.0, v_max))
        # the no-slip Bagnold zone meets the wall only at the surface corner: h_wall = 0
        r = res.ChannelResult(status=res.OK, message="ok", v_max=v_max, q=q, Q=2.0 * a * q,
                              h_wall=0.0, nfev=int(nfev), **extra, **bagnold, **common)
    return _check_layer(r, layer_depth)


def _surface_velocity(a, h_b, w_wall, v_max):
    """``w(x, 0)`` across the channel, ``0 <= x <= a`` (Sect. 4.2.1).

    The free surface is crossed only by Bagnold lines: the line from axis depth
    ``h <= h_B`` reaches it at ``x = a h/h_B`` (self-similarity), so that
    ``w(x, 0) = w_wall + (v_max - w_wall) (1 - (x/a)^{3/2})`` (Eq. 37).
    """
    x = np.linspace(0.0, a, N_PROFILE)
    return {"surface_x": x, "surface_w": w_wall + (v_max - w_wall) * (1.0 - (x / a) ** 1.5)}


def _check_layer(r, layer_depth):
    """Status ``"reaches_bottom"`` where the flowing zone is deeper than the layer."""
    if layer_depth is None or not r.success:
        return r
    depth = r.h_bagnold if r.wall == "no-slip" else r.h_max
    if layer_depth > depth:
        return r
    return dataclasses.replace(
        r, status=res.REACHES_BOTTOM,
        message=(f"the flowing zone (depth {depth:.6g} m on the axis) reaches the bottom of "
                 f"the layer (D = {layer_depth:.6g} m): the construction assumes a deep heap "
                 "(Sect. 4.2); the numbers are those of a deep heap"))


def _steady_slope(theta_deg, law):
    """Validate a slope that must admit a steady flow; ``(θ, law, kernels, builtin, tan θ)``."""
    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    law = _resolve_law(law)
    K, builtin = _kernels_for(law)
    t = math.tan(math.radians(theta_deg))
    lo, hi = law.tan_range
    if not lo < t < hi:
        raise ValueError(f"no steady flow at theta = {theta_deg:g} deg: tan(theta) outside "
                         f"({lo:.6g}, {hi:.6g}), no fixed point")
    return theta_deg, law, K, builtin, t


def phase_diagram(theta_deg, psi=None, *, law=None):
    """The ψ phase diagram of Eq. 30 (Fig. 4): ``dψ/d ln h = B*(H) - 1/2`` at ``H = e^{-2ψ}``.

    Parameters
    ----------
    theta_deg : float
    psi : array_like, optional
        Values of ψ; default 801 points on ``ψ* ± 2.5``.
    law : Law, optional

    Returns
    -------
    dict
        ``psi``, ``H``, ``dpsi_dlnh``, ``B_star``, ``B_max``, ``no_solution`` (``B* > B_max``:
        the line cannot rise to the surface), ``psi_star`` (the fixed point) and
        ``psi_cross`` (where ``B* = B_max``; NaN if it is not bracketed by ``psi``).
    """
    theta_deg, law, K, builtin, t = _steady_slope(theta_deg, law)
    p = law.params
    H_s, st = ch.builtin_H_star(t, p) if builtin else K.H_star(t, p)
    if st != ch.OK:
        raise RuntimeError(f"H* root finding failed (status {st})")
    psi_star = -0.5 * math.log(H_s)
    if psi is None:
        psi = np.linspace(psi_star - 2.5, psi_star + 2.5, 801)
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.ndim != 1 or not np.all(np.isfinite(psi)):
        raise ValueError("psi must be a 1-D array of finite numbers")
    bs = np.empty_like(psi)
    bm = np.empty_like(psi)
    if builtin:
        ch.builtin_phase_curve(t, p, psi, bs, bm)
    else:
        for i, v in enumerate(psi):
            bs[i] = K.B_star(math.exp(-2 * v), t, p)
            bm[i] = K.B_max(math.exp(-2 * v), t, p)
    diff = bs - bm
    psi_cross = math.nan
    idx = np.nonzero(np.diff(np.sign(diff)) != 0)[0]
    if idx.size:
        from scipy.optimize import brentq

        f_bs, f_bm = (ch.builtin_B_star, ch.builtin_B_max) if builtin else (K.B_star, K.B_max)

        def g(v):
            H = math.exp(-2 * v)
            return f_bs(H, t, p) - f_bm(H, t, p)

        psi_cross = brentq(g, psi[idx[0]], psi[idx[0] + 1], xtol=1e-14, rtol=1e-14)
    return {"psi": psi, "H": np.exp(-2 * psi), "dpsi_dlnh": bs - 0.5, "B_star": bs,
            "B_max": bm, "no_solution": bs > bm, "psi_star": psi_star, "psi_cross": psi_cross,
            "theta_deg": theta_deg}


def inertial_number_equilibrium(theta_deg, *, law=None):
    """``I_e`` with ``μ(I_e) = tan θ`` (Eq. 34), or NaN outside the law's range."""
    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    law = _resolve_law(law)
    t = math.tan(math.radians(theta_deg))
    lo, hi = law.tan_range
    if not lo < t < hi:
        return math.nan
    if isinstance(law, JopLaw):
        return law.I0 * (t - law.mu_s) / (law.mu_2 - t)
    from scipy.optimize import brentq

    f = lambda I: float(law.mu_of_I(I)) - t  # noqa: E731
    I_hi = 1.0
    while f(I_hi) < 0.0:
        I_hi *= 4.0
    return brentq(f, 0.0, I_hi, xtol=1e-300, rtol=4 * np.finfo(float).eps)


def thin_layer_profile(theta_deg, depth, *, y=None, diameter=0.5e-3, g=9.81, law=None):
    """Velocity of a uniform layer of depth D on an infinitely wide rough base (Eq. 34).

    .. math::  w(y) = \\frac{2 I_e \\sqrt{g \\cos θ}}{3 d} (D^{3/2} - y^{3/2}),
               \\quad μ(I_e) = \\tan θ

    (the printed Eq. 34 has an extra factor y, which makes w an area per time;
    docs/paper-notes.md §4).

    Returns
    -------
    dict
        ``y`` [m], ``w`` [m/s], ``I_e``, ``status`` ("ok" or "no_steady_flow").
    """
    D = check_number("depth", depth, positive=True)
    d = check_number("diameter", diameter, positive=True)
    g = check_number("g", g, positive=True)
    I_e = inertial_number_equilibrium(theta_deg, law=law)
    ys = np.linspace(0.0, D, N_PROFILE) if y is None else np.asarray(y, dtype=float)
    if ys.ndim != 1 or not np.all(np.isfinite(ys)) or np.any(ys < 0) or np.any(ys > D):
        raise ValueError("y must be a 1-D array of depths in [0, depth]")
    if not math.isfinite(I_e):
        return {"y": ys, "w": np.full_like(ys, np.nan), "I_e": I_e, "status": res.NO_STEADY_FLOW}
    c = 2.0 * I_e * math.sqrt(g * math.cos(math.radians(theta_deg))) / (3.0 * d)
    return {"y": ys, "w": c * (D**1.5 - ys**1.5), "I_e": I_e, "status": res.OK}


#: Kernel status -> the message of a "failed" result; one table for ``solve_channel`` and
#: ``sweep`` (-10 and -11 arise in the Bagnold part, which both walls share).
KERNEL_MESSAGES = {
    -10: "the root finder for H* (B* = 1/2) did not converge",
    -11: "the trace of the Bagnold iso-velocity line failed",
    -20: "the wall-tangency shooting failed to bracket or converge",
    -21: "no iso-line from this depth can be tangent to the wall",
    -22: "the march in depth did not reach the end of the flow (v -> 0)",
    -23: ("invariant violated: the wall depth of the last line differs between the march and "
          "its shooting"),
    -24: ("no iso-line from h_Bagnold ends on the Coulomb wall where the wall can hold it: "
          "the construction has no start here (a wall just weaker than mu_w = "
          "sqrt(mu_2^2 - tan^2 theta); docs/paper-notes.md section 10)"),
}


def _check_matching_law(law):
    """The wall-tangency shooting needs ``d2mu_dI2`` (the lines' sensitivities): refused
    before anything is compiled."""
    if getattr(law, "d2mu_dI2", True) is None:
        raise ValueError("the rough wall with a CustomLaw needs d2mu_dI2 (the "
                         "wall-tangency shooting uses the lines' sensitivities)")


def _rough_kernel(law, K, builtin):
    from .physics import matching as mz

    if builtin:
        return mz.builtin_solve_rough
    if getattr(law, "matching", None) is None:  # (d2mu_dI2 checked in solve_channel)
        law.matching = mz.make_matching(K)
    return law.matching.solve_rough


def _solve_rough(law, K, builtin, tan_theta, a, d, g, mu_w, rtol, profiles, common, bagnold):
    """Rough or Coulomb wall (Sect. 4.2.2): the matching zone by nested shooting; see
    physics.matching."""
    from .physics import matching as mz

    p = law.params
    solve = _rough_kernel(law, K, builtin)
    cfg = mz.DEFAULT_CFG
    if math.isfinite(mu_w):
        cfg = cfg.copy()
        cfg[mz.G_MU_W] = mu_w
    st, sc, cn, steps, prof = solve(tan_theta, p, rtol, rtol * mz.INNER_RTOL_FACTOR, profiles,
                                    cfg)
    work = dict(nfev=int(cn[mz.C_NFEV]),
                n_outer_steps=int(steps[mz.K_STEPS_A] + steps[mz.K_STEPS_B]),
                n_shootings=int(cn[mz.C_SHOOT]), n_traces=int(cn[mz.C_TRACE]),
                n_fallbacks=int(cn[mz.C_FALLBACK]))
    nan = math.nan
    if st == mz.NO_FINITE_DEPTH:
        # h_max/W ~ (tan θ - μs)/μ_w for a weak wall (paper-notes §10): beyond the march's span
        return res.ChannelResult(
            status=res.FAILED, v_max=nan, q=nan, **work, **{k: nan for k in bagnold}, **common,
            message=(f"the flowing zone is deeper than e^{mz.Z_SPAN:g} h_Bagnold, the span of "
                     f"the march in depth (a wall this weak, mu_w = {mu_w:g}, holds a layer "
                     "h_max/W ~ (tan(theta) - mu_s)/mu_w deep)"))
    if st != ch.OK:
        # no partial numbers: the Bagnold scalars of a failed rough solve are NaN too
        msg = KERNEL_MESSAGES.get(st, f"kernel status {st}")
        return res.ChannelResult(status=res.FAILED, message=msg, v_max=nan, q=nan, **work,
                                 **{k: nan for k in bagnold}, **common)
    h_b, h_max, w_wall, v_max, q = rough_scalars(
        common["theta_deg"], sc[mz.S_VSTAR], sc[mz.S_ZB], sc[mz.S_AB], sc[mz.S_ZMAX],
        sc[mz.S_WMAX], sc[mz.S_QMAX], law.I_ref, a, d, g)
    R = tan_theta / law.tan_range[0] if law.tan_range[0] > 0 else math.inf
    extra = _rough_profiles(law, common, sc, prof, a, d, g, h_b, w_wall) if profiles else {}
    if profiles:
        extra.update(_surface_velocity(a, h_b, w_wall, v_max))
    return res.ChannelResult(
        status=res.OK, message="ok", v_max=v_max, q=q, Q=2.0 * a * q, h_max=h_max,
        h_max_over_a=h_max / a, h_wall=a * math.exp(sc[mz.S_ZMAX]) * sc[mz.S_ETA_END], w_wall_surface=w_wall,
        Lambda_mu_s=lambda_eq14(R), rel_accuracy=ROUGH_ACCURACY_PER_RTOL * rtol, **work,
        **extra, **bagnold, **common)


def _rough_profiles(law, common, sc, prof, a, d, g, h_b, w_wall):
    """Axis and wall profiles from the march's samples (Eq. 29; Fig. 10)."""
    from .physics import matching as mz

    C0 = law.I_ref / d * math.sqrt(g * math.cos(math.radians(common["theta_deg"])))
    v0 = sc[mz.S_VSTAR]
    h_m = a * np.exp(prof[:, mz.P_Z])
    w_m = C0 * a**1.5 * (sc[mz.S_WMAX] - prof[:, mz.P_W])
    v_m = prof[:, mz.P_V].copy()
    v_m[-1] = 0.0  # h_max: the end of the march is v = 0 exactly
    w_m[-1] = 0.0
    hs_b = np.linspace(0.0, h_b, N_PROFILE_BAGNOLD + 1)[:-1]
    with np.errstate(divide="ignore"):
        psi = np.log(np.concatenate([np.full(hs_b.size, v0), v_m]))
    wall_y = a * prof[:, mz.P_YW]
    wall_w = w_m
    if wall_y[0] > 0.0:
        # a weak Coulomb wall: the line from h_B meets the wall below the surface, and the
        # wall above it slides with that line's velocity (paper-notes §10)
        wall_y = np.concatenate([[0.0], wall_y])
        wall_w = np.concatenate([[w_m[0]], w_m])
    return {
        "profile_h": np.concatenate([hs_b, h_m]),
        "profile_w": np.concatenate([w_wall + C0 * v0 * 2.0 / 3.0 * (h_b**1.5 - hs_b**1.5), w_m]),
        "profile_psi": psi,
        "wall_y": wall_y,
        "wall_w": wall_w,
    }


# -------------------------------------------------------------- lines and flow net


def bagnold_line(theta_deg, *, law=None, rtol=1e-9, per_step=8):
    """The Bagnold iso-velocity line from ``(0, 1)``, in units of its own axis depth h.

    Every Bagnold iso-line is a scaled copy of it (Sect. 4.2.1); the one from
    ``(0, h_Bagnold)`` meets the free surface at the wall.

    Returns
    -------
    dict
        ``x``, ``y`` (arrays, units of h, y downwards), ``alpha`` (the local angle of Eq. 8),
        ``gamma_ratio`` = ``|γ̇| / |φ(h)|`` along the line for the constructed self-similar
        field, ``1 / (x sin α + y cos α)`` — the paper assumes it is 1 (Sect. 4.1) —,
        and ``H_star``, sampled ``per_step`` points per integrator step (dense output).
    """
    theta_deg, law, K, builtin, t = _steady_slope(theta_deg, law)
    p = law.params
    rtol = check_rtol(rtol)
    if builtin:
        H, st = ch.builtin_H_star(t, p)
        out = ch.builtin_trace_line_dense(t, 0.5, H, 0.0, p, rtol, ch.ETA_SWITCH)
    else:
        H, st = K.H_star(t, p)
        v = 1.0 / math.sqrt(H)
        out = K.trace_line_dense(t, 0.5 * v, v, 0.0, p, rtol, ch.ETA_SWITCH, K.workspaces())
    st2, kind, ts1, ys1, Qs1, us2, ys2, Qs2 = out
    if st != ch.OK or st2 != ch.OK or kind != ch.REACHED_SURFACE:
        raise RuntimeError(f"Bagnold line trace failed (status {st}, {st2})")
    _, ys1 = sample_trajectory(ts1, ys1, Qs1, per_step)
    us2, ys2 = sample_trajectory(us2, ys2, Qs2, per_step)
    eta2 = us2**2
    v = 1.0 / math.sqrt(H)
    I_ref = law.I_ref
    f_over_eta = ch.builtin_f_over_eta if builtin else K.f_over_eta
    cos2 = np.array([f_over_eta(e, t, 0.5 * v, v, 0.0, p) / K.mu_I(I_ref * v / math.sqrt(e), p)
                     if e > 0 else t / float(K.mu_surface(p)) for e in eta2])
    x = np.concatenate([ys1[:, 0], ys2[1:, 0]])
    y = np.concatenate([1.0 - ys1[:, 1], eta2[1:]])
    alpha = np.concatenate([ys1[:, 2], np.arccos(np.clip(cos2[1:], -1.0, 1.0))])
    gamma_ratio = 1.0 / (x * np.sin(alpha) + y * np.cos(alpha))
    return {"x": x, "y": y, "alpha": alpha, "gamma_ratio": gamma_ratio, "H_star": H}


def flow_net(theta_deg, *, law=None, n_iso=8, n_xi=9, rtol=1e-9):
    """Iso-velocity lines and ξ-lines (Eq. 19) of the no-slip Bagnold zone, in units of a.

    Returns a dict with ``iso`` (list of (x, y) arrays), ``xi`` (list of (x, y) arrays, from
    the surface down to the Bagnold boundary or the wall), ``boundary`` (the Bagnold line
    through the wall's surface point), ``h_bagnold_over_a``, and the constant-friction dead
    zone boundary ``deadzone`` for μ = μs (``None`` when tanθ <= μs) with its ``Lambda``.
    """
    from .physics import flownet

    line = bagnold_line(theta_deg, law=law, rtol=rtol)
    law = _resolve_law(law)
    x1, y1, a1 = line["x"], line["y"], line["alpha"]
    hb = 1.0 / x1[-1]  # h_B / a: the line from (0, h_B) ends at x = a
    iso = [(hb * k / n_iso * x1, hb * k / n_iso * y1) for k in range(1, n_iso + 1)]
    phi = np.arctan2(y1, x1)
    order = np.argsort(phi)
    phi_tab = np.ascontiguousarray(phi[order])
    alpha_tab = np.ascontiguousarray(a1[order])
    r_tab = np.ascontiguousarray(np.hypot(x1, y1)[order])
    xi_lines = [(np.zeros(2), np.array([0.0, hb]))]
    for x0 in np.linspace(0.0, 1.0, n_xi + 1)[1:-1]:
        st, ys = flownet.trace_xi_line(float(x0), 0.0, phi_tab, alpha_tab, r_tab, hb, 1e-6, 10.0)
        xi_lines.append((ys[:, 0], ys[:, 1]))
    dz = None
    mu_s = law.tan_range[0]
    t = math.tan(math.radians(theta_deg))
    if t > mu_s:
        R = t / mu_s
        curve = characteristic_curve(R)
        lam = lambda_eq14(R)
        dz = {"x": lam * curve[:, 0], "y": lam * curve[:, 1], "Lambda": lam, "R": R}
    return {"iso": iso, "xi": xi_lines, "boundary": (hb * x1, hb * y1),
            "h_bagnold_over_a": hb, "deadzone": dz}


def _line_points(t, beta, v, c0, law, K, builtin, rtol, per_step=4):
    """(ξ, η) points of one traced iso-line (units of its axis depth h)."""
    p = law.params
    if builtin:
        out = ch.builtin_trace_line_dense_bv(t, beta, v, c0, p, rtol, ch.ETA_SWITCH)
    else:
        out = K.trace_line_dense(t, beta, v, c0, p, rtol, ch.ETA_SWITCH, K.workspaces())
    st, kind, ts1, ys1, Qs1, us2, ys2, Qs2 = out
    if st != ch.OK:
        raise RuntimeError(f"iso-line trace failed (status {st})")
    _, y1 = sample_trajectory(ts1, ys1, Qs1, per_step)
    xi = y1[:, 0]
    eta = 1.0 - y1[:, 1]
    if us2.size:
        u2, y2 = sample_trajectory(us2, ys2, Qs2, per_step)
        xi = np.concatenate([xi, y2[1:, 0]])
        eta = np.concatenate([eta, u2[1:] ** 2])
    return xi, eta


def velocity_field(theta_deg, *, half_width=0.05, diameter=0.5e-3, g=9.81, law=None,
                   nx=101, ny=81, n_lines=40, rtol=None):
    """The rough-wall velocity field w(x, y) on a grid (the three zones of Sect. 4.2).

    Iso-velocity lines are traced at ``n_lines`` depths of the matching zone (and the
    self-similar Bagnold lines above), then ``w`` is interpolated linearly between them, on
    their Delaunay triangulation (``matplotlib.tri``; points outside its hull take the
    nearest traced value).  Below the line from ``(0, h_max)`` (the dead zone) ``w = 0``.

    Returns
    -------
    dict
        ``x`` (nx,), ``y`` (ny,) [m] over the half channel ``0 <= x <= a``,
        ``0 <= y <= 1.1 h_max``; ``w`` (ny, nx) [m/s]; ``zone`` (ny, nx) int: 0 Bagnold,
        1 matching, 2 dead; the boundaries ``bagnold_line`` and ``hmax_line`` as (x, y) arrays
        [m]; and the :class:`ChannelResult` ``result``.
    """
    from matplotlib.tri import LinearTriInterpolator, Triangulation
    from scipy.interpolate import griddata

    from .physics import matching as mz

    r = solve_channel(theta_deg, half_width=half_width, diameter=diameter, g=g, law=law,
                      wall="rough", rtol=rtol, profiles=True)
    if not r.success:
        raise ValueError(f"no field: {r.message}")
    law = r.law
    K, builtin = _kernels_for(law)
    t = r.tan_theta
    a = r.half_width
    p = law.params
    rtol_in = r.rtol * mz.INNER_RTOL_FACTOR
    pts, vals = [], []
    # Bagnold zone: copies of the unit line, w from the axis profile
    unit = bagnold_line(theta_deg, law=law, rtol=max(rtol_in, 1e-12))
    h_ax, w_ax = r.profile_h, r.profile_w
    for h in np.linspace(0.0, r.h_bagnold, 16)[1:]:
        w = np.interp(h, h_ax, w_ax)
        pts.append(np.column_stack([h * unit["x"], h * unit["y"]]))
        vals.append(np.full(unit["x"].size, w))
    bag = (r.h_bagnold * unit["x"], r.h_bagnold * unit["y"])
    # matching zone: shoot at depths between h_B and h_max, trace each line
    zs = np.log(np.linspace(r.h_bagnold, r.h_max, n_lines + 1)[1:] / a)
    hs = a * np.exp(zs)
    # v = e^ψ on the axis, interpolated in the march's dense samples
    vs = np.interp(hs, h_ax, np.exp(r.profile_psi))
    vs[-1] = 0.0
    delta = np.empty_like(zs)
    eta_t = np.empty_like(zs)
    shoot_many = mz.builtin_shoot_many if builtin else law.matching.shoot_many
    shoot_many(t, p, rtol_in, math.inf, vs, np.ascontiguousarray(zs), delta, eta_t,
               np.empty(zs.size, np.int64))
    hmax_line = None
    for h, v, d in zip(hs, vs, delta):
        if not math.isfinite(d):
            continue
        beta = float(ch.builtin_beta_star(v, t, p) if builtin else K.beta_star(v, t, p)) - d
        c0 = 2.0 * float(K.Jn_I(law.I_ref * v, p)) * d
        xi, eta = _line_points(t, beta, v, c0, law, K, builtin, rtol_in)
        w = np.interp(h, h_ax, w_ax)
        pts.append(np.column_stack([h * xi, h * eta]))
        vals.append(np.full(xi.size, w))
        hmax_line = (h * xi, h * eta)
    pts.append(np.array([[0.0, 0.0]]))
    vals.append(np.array([r.v_max]))
    P_all = np.concatenate(pts)
    V_all = np.concatenate(vals)
    x = np.linspace(0.0, a, nx)
    y = np.linspace(0.0, 1.1 * r.h_max, ny)
    X, Y = np.meshgrid(x, y)
    # not griddata(method="linear"): its barycentric transforms go through LAPACK one
    # triangle at a time, which OpenBLAS threads at a cost of 0.1 s quiet but 55 s on a
    # loaded 2-core machine (measured, ~18 000 points); matplotlib's interpolator forms the
    # same planes without BLAS (the same values here to 3e-17)
    tri = Triangulation(P_all[:, 0], P_all[:, 1])
    W = np.ma.filled(LinearTriInterpolator(tri, V_all)(X, Y), np.nan)
    # zones from the boundary lines (depth of the line at each x; beyond its end: the wall)
    def depth_of(line, xq):
        lx, ly = line
        order = np.argsort(lx)
        return np.interp(xq, lx[order], ly[order], right=ly[order][-1])

    y_bag = depth_of(bag, x)
    y_max = depth_of(hmax_line, x)
    zone = np.where(Y <= y_bag[None, :], 0, np.where(Y <= y_max[None, :], 1, 2))
    gaps = np.isnan(W) & (zone < 2)  # outside the convex hull of the traced points
    if np.any(gaps):
        W[gaps] = griddata(P_all, V_all, (X[gaps], Y[gaps]), method="nearest")
    W = np.where(zone == 2, 0.0, W)
    return {"x": x, "y": y, "w": W, "zone": zone, "bagnold_line": bag, "hmax_line": hmax_line,
            "result": r}
