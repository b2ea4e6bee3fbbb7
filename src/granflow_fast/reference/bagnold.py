"""The Bagnold zone with no slip at the walls (de Ryck et al., Sect. 4.2.1), by scipy.

Reduced variables (Sect. 4.1): ``X = x/λ``, ``Y = y/λ``, ``H = h/λ``, with the
inertial number ``I = I0/sqrt(Y)`` and the law seen as ``μ(Y)``
(:mod:`granflow_fast.reference.laws`).  The iso-velocity line from the axis point
``(0, H)`` obeys Eqs. 22–24,

.. math::

    \\frac{dX}{ds} = \\cos\\alpha\\,\\mu Y, \\qquad
    \\frac{dY}{ds} = -\\sin\\alpha\\,\\mu Y, \\qquad
    \\frac{d\\alpha}{ds} = \\tan\\theta - \\mu\\cos\\alpha
        + \\mu_Y Y\\Big(2B\\frac{Y}{H} - \\cos\\alpha\\Big),

from ``(X, Y, α) = (0, H, 0)``, and has the first integral (Eqs. 26–27)

.. math::

    \\frac{dX}{ds} = F(Y) = (Y - H)\\tan\\theta + \\frac{2B}{H}\\big(J(Y) - J(H)\\big)
        + \\mu(H) H, \\qquad \\Big(\\frac{dY}{ds}\\Big)^2 = \\mu^2Y^2 - F^2,

with ``J(Y) = ∫_0^Y Ŷ² μ_Y dŶ``.  The line reaches the free surface when
``B = B*(H) = H² (tan θ - μ(H)) / D(H)``, ``D = -2 J(H)`` (Eq. 28; the printed
equation lacks the factor I in its denominator), and it leaves the axis
upwards when ``B < B_max(H) = 1/2 + (tan θ - μ(H)) / (I dμ/dI)|_{I0/sqrt(H)}``
(Eq. 25, same correction).  The fixed point of the ψ phase diagram (Eq. 30),
``B*(H*) = 1/2``, gives the Bagnold profile (Eq. 32); for ``B = B*`` the first
integral simplifies to ``F(Y) = Y tan θ + J(Y)/H`` (no cancellation).

Two-phase trace
---------------
Integrating Eqs. 22–24 in s to the surface is unstable: an error δ in the first
integral makes the line turn back at ``Y ~ δ/μ(0)``.  So

1. Eqs. 22–24 are integrated with :func:`scipy.integrate.solve_ivp` from the axis
   until ``Y = H/2`` (or ``α = π/2``), where the 1/sqrt singularity of the
   Y-parametrised line at ``Y = H`` is far behind;
2. the rest is the quadrature ``X(Y) = X_1 + ∫_Y^{Y_1} F / sqrt(μ²Ŷ² - F²) dŶ``,
   written in ``u = sqrt(Y/H)`` (smooth integrand down to ``u = 0``) and again
   integrated by solve_ivp, together with the arc length and the area.

Everything is normalised by H inside (``x = X/H``, ``y = Y/H``), so the
tolerances mean the same thing for ``H* ~ 1e6`` (tan θ → μs) and ``H* → 0``
(tan θ → μ2).  ``sqrt(μ²Y² - F²)`` is computed as ``sqrt(E (E + 2F))`` with
``E = μY - F = Y (μ - tan θ) - J/H``, a sum of the terms that do not cancel.

Physical scalars (SI), Eqs. 32, 33, 37, 39 and App. B: with the half-width a,
``h_B = a H*/X_s``, ``C = (I0/d) sqrt(g cos θ / H*)``,
``V_max = (2/3) C h_B^{3/2}``, ``q_paper = (1/7) C L_θ h_B^{5/2}`` (Eq. 39) and
the exact flux ``q = q_paper · 2 A_s/(X_s H* L_θ)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import OptimizeResult

from .laws import Jop

__all__ = [
    "MESSAGES",
    "B_star",
    "B_max",
    "H_star",
    "surface_slope",
    "bagnold_line",
    "line_points",
    "solve_noslip",
    "flux_2d",
]

#: Status table (values are the messages).
MESSAGES = {
    "ok": "The Bagnold line reaches the free surface.",
    "no_steady_flow": "tan(theta) is outside (mu_s, mu_2): the fixed point H* does not exist.",
    "failed": "The integration of the Bagnold line failed.",
}

#: Phase 1 stops at Y = PHASE1_Y_END * H (unless alpha reaches pi/2 first).
PHASE1_Y_END = 0.5
#: Upper bound of the arc parameter in phase 1; the event ends the run long before.
PHASE1_S_MAX = 1e6
#: Default atol = ATOL_FACTOR * rtol (all states are O(1) or larger after
#: normalisation by H, and x, alpha, ell, area start from 0).
ATOL_FACTOR = 1e-4
#: Below this u = sqrt(Y/H) the phase-2 derivatives (all O(u)) are set to 0.
U_TINY = 1e-100
#: Largest relative misfit of the first integral at the end of phase 1 accepted
#: as "ok", in units of rtol.
FIRST_INTEGRAL_TOL = 1e3
#: brentq tolerances for H*.
H_STAR_RTOL = 4.0 * np.finfo(float).eps
H_STAR_XTOL = 1e-300


def _tan(theta):
    return math.tan(theta)


def B_star(H, theta, law):
    """Value of B for which the line from (0, H) reaches the surface, Eq. 28 (corrected).

    .. math::

        B^*(H) = \\frac{H^2(\\tan\\theta - \\mu(H))}{D(H)}, \\qquad
        D(H) = -2J(H) = \\int_0^H Y I \\frac{d\\mu}{dI} dY.

    Parameters
    ----------
    H : float or array_like
        Reduced depth of the start point on the axis.
    theta : float
        Inclination [rad].
    law : FrictionLaw

    Returns
    -------
    float or ndarray
    """
    t = _tan(theta)
    H = np.asarray(H, dtype=float)
    out = -(H**2) * law.excess(H, t) / law.D(H)
    return float(out) if np.ndim(out) == 0 else out


def B_max(H, theta, law):
    """Largest B for which the line leaves the axis upwards, Eq. 25 (corrected).

    From Eq. 24 at ``α = 0``, ``Y = H``: ``dα/ds = tan θ - μ(H) + H μ_Y (2B - 1) > 0``,

    .. math::

        B_{max}(H) = \\frac12 + \\frac{\\tan\\theta - \\mu(H)}{-2H\\mu_Y(H)}
                   = \\frac12 + \\frac{\\tan\\theta - \\mu(H)}{I\\, d\\mu/dI}\\Big|_{I = I_0/\\sqrt H}.

    Parameters
    ----------
    H : float or array_like
    theta : float
        Inclination [rad].
    law : FrictionLaw
    """
    t = _tan(theta)
    H = np.asarray(H, dtype=float)
    out = 0.5 + law.excess(H, t) / (2.0 * law.Ymu_Y(H))
    return float(out) if np.ndim(out) == 0 else out


def H_star(theta, law, rtol=H_STAR_RTOL, xtol=H_STAR_XTOL):
    """Fixed point of the ψ phase diagram (Eq. 30): ``B*(H*) = 1/2``.

    Solves ``2H²(tan θ - μ(H)) = D(H)`` with :func:`scipy.optimize.brentq` on
    ``[H_c, H_hi]``, where ``μ(H_c) = tan θ`` (so ``B*(H_c) = 0``) and ``H_hi`` is
    found by doubling until ``B* > 1/2``.

    Parameters
    ----------
    theta : float
        Inclination [rad].
    law : FrictionLaw
    rtol, xtol : float
        brentq tolerances (on H).

    Returns
    -------
    float
        H*, or nan when ``tan θ`` is outside ``(mu_s, mu_2)``.
    """
    t = _tan(theta)
    if not law.admits_steady_flow(t):
        return math.nan

    def f(H):
        # (B*(H) - 1/2) * 2 D/H²: same sign, O(1) magnitude.
        return -2.0 * law.excess(H, t) - law.D(H) / (H * H)

    lo = law.H_c(t)
    hi = 2.0 * lo if lo > 0.0 else 1.0
    while f(hi) <= 0.0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e300:  # pragma: no cover - cannot happen inside (mu_s, mu_2)
            return math.nan
    if lo == 0.0:
        lo = hi * 1e-300
    return optimize.brentq(f, lo, hi, xtol=xtol, rtol=rtol, maxiter=500)


def surface_slope(theta, law):
    """Slope of the Bagnold line at the free surface, Eq. 33.

    .. math::

        \\frac{dY}{dX}\\Big|_{Y=0} = -\\sqrt{(\\mu(0)/\\tan\\theta)^2 - 1},

    computed as ``-sqrt((μ0 - t)(μ0 + t))/t``; ``-inf`` when ``μ(0) = ∞``.
    """
    t = _tan(theta)
    mu0 = float(law.mu(0.0))
    if math.isinf(mu0):
        return -math.inf
    return -math.sqrt((mu0 - t) * (mu0 + t)) / t


def _rhs_phase1(s, z, H, t, B, law):
    """Eqs. 22–24 normalised by H, plus arc length and area; z = (x, y, α, ℓ/H, A/H²)."""
    x, y, a, _, _ = z
    Y = H * y
    m = law.mu(Y)
    ymy = law.Ymu_Y(Y)
    ca, sa = math.cos(a), math.sin(a)
    dx = ca * m * y
    return [
        dx,
        -sa * m * y,
        t - m * ca + ymy * (2.0 * B * y - ca),
        m * y,
        y * dx,
    ]


def _phi_eps(u, H, t, law, B=0.5):
    """``φ = F/Y`` and ``ε = (μY - F)/Y`` at ``Y = H u²`` on the line with
    ``B = B*(H)``, where the first integral is ``F = Y t + (2B/H) J(Y)``."""
    Y = H * u * u
    j = -2.0 * B * law.J(Y) / (H * Y)  # -2B J/(HY), >= 0 for B >= 0
    return t - j, law.excess(Y, t) + j


class _FirstIntegralBroken(ArithmeticError):
    """``μ²Y² - F² < 0`` on phase 2: the line does not follow the first
    integral it assumes (B differs from B*(H))."""


def _rhs_phase2(u, w, H, t, law, B):
    """``d(x, ℓ/H, A/H²)/du`` along the line, ``y = u²``, from the first integral."""
    if u < U_TINY:
        return [0.0, 0.0, 0.0]
    phi, eps = _phi_eps(u, H, t, law, B)
    square = eps * (eps + 2.0 * phi)
    if not square >= 0.0:
        raise _FirstIntegralBroken(u)
    root = math.sqrt(square)
    m = law.mu(H * u * u)
    dx = -2.0 * u * phi / root
    return [dx, -2.0 * u * m / root, u * u * dx]


def bagnold_line(theta, law, rtol=1e-10, atol=None, method="DOP853", H=None, B=0.5):
    """Trace the Bagnold iso-velocity line (B = 1/2, H = H*) to the free surface.

    Two phases (module docstring): Eqs. 22–24 in s down to ``Y = H/2``, then the
    first integral (Eqs. 26–27) in ``u = sqrt(Y/H)`` from there to ``Y = 0``.

    Parameters
    ----------
    theta : float
        Inclination [rad].
    law : FrictionLaw
    rtol : float
        Relative tolerance of both solve_ivp runs.
    atol : float, optional
        Absolute tolerance on the H-normalised states; default ``ATOL_FACTOR*rtol``.
    method : str
        solve_ivp method, "DOP853" (default) or "RK45".
    H : float, optional
        Start depth; default :func:`H_star`.
    B : float
        B of Eq. 24; 1/2 for the Bagnold line.  Phase 2 uses the first
        integral of the line that reaches the surface, ``B = B*(H)`` (Eq. 28);
        for another B the result is ``status="failed"``, detected at the
        phase join before phase 2 runs.

    Returns
    -------
    OptimizeResult
        ``H_star``, ``X_s`` (where the line meets the surface), ``ell_s`` (arc
        length of the half line), ``A_s`` (area between the surface, the axis and
        the line), ``L_theta = ell_s/X_s`` (App. B), ``area_ratio =
        2 A_s/(X_s H L_theta) = q/q_paper``, ``surface_slope`` (Eq. 33),
        ``nfev`` (both phases), ``nfev_phase1``, ``nfev_phase2``, ``s_1``, ``y_1``
        and ``alpha_1`` (end of phase 1, ``y = Y/H``), ``first_integral_residual``
        (``|cos α μ Y - F| / (μY)`` there), ``trajectory`` (dict of arrays ``X``,
        ``Y``, ``alpha``, ``ell`` and ``phase`` at the solver steps), ``sol_phase1``
        (s → (x, y, α, ℓ/H, A/H²)), ``sol_phase2`` (u → (x, ℓ/H, A/H²)),
        ``status``, ``message``, ``success``.
    """
    t = _tan(theta)
    if H is None:
        H = H_star(theta, law)
    out = OptimizeResult(theta=theta, tan_theta=t, H_star=H, law=law, rtol=rtol, method=method)
    if not (law.admits_steady_flow(t) and H > 0.0):
        out.update(status="no_steady_flow", message=MESSAGES["no_steady_flow"], success=False)
        return out
    if atol is None:
        atol = ATOL_FACTOR * rtol

    def reached(s, z, *args):
        return z[1] - PHASE1_Y_END

    reached.terminal = True
    reached.direction = -1.0

    def vertical(s, z, *args):
        return z[2] - 0.5 * math.pi

    vertical.terminal = True
    vertical.direction = 1.0

    s1 = solve_ivp(
        _rhs_phase1,
        (0.0, PHASE1_S_MAX),
        [0.0, 1.0, 0.0, 0.0, 0.0],
        method=method,
        rtol=rtol,
        atol=atol,
        events=[reached, vertical],
        args=(H, t, B, law),
        dense_output=True,
    )
    ends = [te for te in s1.t_events if te.size]
    if s1.status != 1 or not ends:
        out.update(status="failed", message=MESSAGES["failed"] + " (phase 1: " + s1.message + ")",
                   success=False, nfev=s1.nfev)
        return out
    x1, y1, a1, l1, ar1 = s1.y[:, -1]
    u1 = math.sqrt(y1)
    phi1, eps1 = _phi_eps(u1, H, t, law, B)
    m1 = law.mu(H * y1)
    # Phase 1 (Eqs. 22-24) against phase 2's first integral at the join: they
    # agree to the integration error only if B = B*(H).
    residual = abs(math.cos(a1) * m1 - phi1) / m1
    if not residual <= FIRST_INTEGRAL_TOL * max(rtol, 1e-14):
        out.update(status="failed", success=False, nfev=s1.nfev,
                   first_integral_residual=residual,
                   message=MESSAGES["failed"]
                   + f" (first-integral misfit {residual:.3g} at the phase join;"
                   f" B = {B!r}, B*(H) = {B_star(H, theta, law)!r})")
        return out

    try:
        s2 = solve_ivp(
            _rhs_phase2,
            (u1, 0.0),
            [x1, l1, ar1],
            method=method,
            rtol=rtol,
            atol=atol,
            args=(H, t, law, B),
            dense_output=True,
        )
    except _FirstIntegralBroken as exc:
        out.update(status="failed", success=False, nfev=s1.nfev,
                   first_integral_residual=residual,
                   message=MESSAGES["failed"]
                   + f" (phase 2: mu^2 Y^2 < F^2 at u = {exc.args[0]:.6g})")
        return out
    if s2.status != 0:
        out.update(status="failed", message=MESSAGES["failed"] + " (phase 2: " + s2.message + ")",
                   success=False, nfev=s1.nfev + s2.nfev)
        return out
    xs, ls, As = s2.y[:, -1]

    # Trajectory at the solver steps (phase 2 without the repeated start point).
    u = s2.t[1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        phi, eps = _phi_eps(u, H, t, law, B)
        alpha2 = np.arctan2(np.sqrt(eps * (eps + 2.0 * phi)), phi)
    alpha2[u == 0.0] = math.atan(-surface_slope(theta, law))
    trajectory = {
        "X": H * np.concatenate([s1.y[0], s2.y[0, 1:]]),
        "Y": H * np.concatenate([s1.y[1], u * u]),
        "alpha": np.concatenate([s1.y[2], alpha2]),
        "ell": H * np.concatenate([s1.y[3], s2.y[1, 1:]]),
        "phase": np.concatenate([np.ones(s1.t.size, int), np.full(u.size, 2)]),
    }
    L = ls / xs
    out.update(
        X_s=H * xs,
        ell_s=H * ls,
        A_s=H * H * As,
        L_theta=L,
        area_ratio=2.0 * As / (xs * L),
        surface_slope=surface_slope(theta, law),
        nfev=s1.nfev + s2.nfev,
        nfev_phase1=s1.nfev,
        nfev_phase2=s2.nfev,
        s_1=float(s1.t[-1]),
        y_1=float(y1),
        alpha_1=float(a1),
        first_integral_residual=residual,
        trajectory=trajectory,
        sol_phase1=s1.sol,
        sol_phase2=s2.sol,
        status="ok",
        message=MESSAGES["ok"],
        success=True,
    )
    return out


def line_points(line, n=2000):
    """Sample the traced line densely from its continuous solutions.

    Parameters
    ----------
    line : OptimizeResult
        From :func:`bagnold_line`.
    n : int
        Points per phase.

    Returns
    -------
    X, Y : ndarray, shape (2n - 1,)
        Reduced coordinates from the axis ``(0, H*)`` to the surface ``(X_s, 0)``.
    """
    H = line.H_star
    s = np.linspace(0.0, line.s_1, n)
    z1 = line.sol_phase1(s)
    u1 = math.sqrt(line.y_1)
    u = np.linspace(u1, 0.0, n)[1:]
    z2 = line.sol_phase2(u)
    X = H * np.concatenate([z1[0], z2[0]])
    Y = H * np.concatenate([z1[1], u * u])
    return X, Y


def solve_noslip(theta_deg, half_width=0.05, diameter=0.5e-3, g=9.81, law=None, rtol=1e-10,
                 method="DOP853"):
    """Bagnold zone with no slip at the walls: H*, h_Bagnold, V_max and the flux.

    Parameters
    ----------
    theta_deg : float
        Inclination [degrees].
    half_width : float
        Channel half-width a [m].
    diameter : float
        Grain diameter d [m].
    g : float
        Gravity [m/s²].
    law : FrictionLaw, optional
        Default :class:`~granflow_fast.reference.laws.Jop` (Eq. 31, I0 = 0.28).
    rtol : float
        Tolerance of the line trace (:func:`bagnold_line`).
    method : str
        solve_ivp method.

    Returns
    -------
    OptimizeResult
        ``theta_deg``, ``tan_theta``, ``H_star``, ``psi_star = -log(H*)/2``
        (Eq. 30), ``B_max_at_H_star`` (Eq. 25; > 1/2 for an admissible fixed
        point), ``X_s``, ``ell_s``, ``A_s``, ``h_bagnold = a H*/X_s`` [m],
        ``L_theta`` (App. B), ``surface_slope`` (Eq. 33), ``C = (I0/d)
        sqrt(g cos θ/H*)`` [1/(m^1/2 s)], ``v_max = (2/3) C h_B^{3/2}`` [m/s]
        (Eq. 37 at h = 0), ``q_paper = (1/7) C L_θ h_B^{5/2}`` [m²/s] (Eq. 39),
        ``q`` [m²/s] (exact flux per unit width 2a, App. B corrected),
        ``q_ratio = q/q_paper``, ``nfev``, ``line`` (the :func:`bagnold_line`
        result), ``status`` ("ok", "no_steady_flow" or "failed"), ``message``,
        ``success``.  Numbers are nan unless status is "ok".

    Notes
    -----
    The flux follows from the self-similarity of the iso-lines: the line through
    ``(0, h)`` is the Bagnold line scaled by ``h/H*``, so the area it encloses is
    ``A(h) = 2 A_s (h/H*)²`` and

    .. math::

        q = \\frac{1}{2a}\\int_0^{h_B} w(0, h)\\frac{dA}{dh}dh
          = \\frac{2 A_s}{a H^{*2}}\\,\\frac{C}{7}\\, h_B^{7/2}
          = q_{paper}\\,\\frac{2A_s}{X_s H^* L_\\theta}.

    Eq. 38 instead weights ``w(0, h)`` by the length ``L_θ W h/h_B`` of the line
    times ``dh``, i.e. it takes the strip between neighbouring lines as ``dh`` thick.
    """
    if law is None:
        law = Jop()
    theta = math.radians(theta_deg)
    t = math.tan(theta)
    a = float(half_width)
    nan = math.nan
    out = OptimizeResult(
        theta_deg=theta_deg, tan_theta=t, half_width=a, diameter=diameter, g=g, law=law,
        H_star=nan, psi_star=nan, B_max_at_H_star=nan, X_s=nan, ell_s=nan, A_s=nan,
        h_bagnold=nan, L_theta=nan, surface_slope=nan, C=nan, v_max=nan, q=nan,
        q_paper=nan, q_ratio=nan, nfev=0, line=None,
    )
    if not law.admits_steady_flow(t):
        out.update(status="no_steady_flow", message=MESSAGES["no_steady_flow"], success=False)
        return out
    H = H_star(theta, law)
    line = bagnold_line(theta, law, rtol=rtol, method=method, H=H)
    out.update(H_star=H, psi_star=-0.5 * math.log(H), B_max_at_H_star=B_max(H, theta, law),
               line=line, nfev=line.get("nfev", 0))
    if line.status != "ok":
        out.update(status=line.status, message=line.message, success=False)
        return out
    Xs, ell, As, L = line.X_s, line.ell_s, line.A_s, line.L_theta
    h_B = a * H / Xs
    C = law.I0 / diameter * math.sqrt(g * math.cos(theta) / H)
    q_paper = C * L * h_B**2.5 / 7.0
    q = 2.0 * As / (a * H * H) * C * h_B**3.5 / 7.0
    out.update(
        X_s=Xs, ell_s=ell, A_s=As, h_bagnold=h_B, L_theta=L,
        surface_slope=line.surface_slope, C=C, v_max=2.0 / 3.0 * C * h_B**1.5,
        q=q, q_paper=q_paper, q_ratio=q / q_paper,
        status="ok", message=MESSAGES["ok"], success=True,
    )
    return out


def flux_2d(res, n=4000, epsrel=1e-9):
    """Flux by direct 2-D quadrature of w(x, y) over the half cross-section.

    An independent check of the self-similar formula for ``q`` in
    :func:`solve_noslip`.  A point (x, y) lies on the iso-line through ``(0, h)``,
    the Bagnold line scaled by ``h/H*``; along the ray from the origin through
    (x, y) that gives ``h = r / ρ(β)``, with ``ρ(β)`` the polar radius of the
    Bagnold line in units of H* (a cubic spline of the sampled line).  Then
    ``w = (2/3) C (h_B^{3/2} - h^{3/2})`` (Eq. 37) and

    .. math::

        q = \\frac{1}{2a}\\, 2\\int_0^a \\int_0^{y_B(x)} w(x, y)\\, dy\\, dx

    by :func:`scipy.integrate.dblquad`, with ``y_B`` the line through ``(0, h_B)``.

    Parameters
    ----------
    res : OptimizeResult
        From :func:`solve_noslip` with status "ok".
    n : int
        Sample points per phase for the splines.
    epsrel : float
        dblquad relative tolerance.

    Returns
    -------
    float
        q [m²/s].  Agrees with :func:`solve_noslip` to ~1e-11 relative at
        ``rtol = 1e-10`` (the splines of 2n - 1 points are the limit).
    """
    line = res.line
    H = res.H_star
    X, Y = line_points(line, n)
    x, y = X / H, Y / H  # the line in units of H*: from (0, 1) to (x_s, 0)
    if np.any(np.diff(x) <= 0.0):
        raise ValueError("line is not a graph y(x)")
    eta = CubicSpline(x, y)
    beta = np.arctan2(y, x)
    if np.any(np.diff(beta) >= 0.0):
        raise ValueError("line is not star-shaped about the origin")
    rho = CubicSpline(beta[::-1], np.hypot(x, y)[::-1])
    a, h_B, C = res.half_width, res.h_bagnold, res.C
    xs = x[-1]

    def w(yy, xx):
        r = math.hypot(xx, yy)
        if r == 0.0:
            return 2.0 / 3.0 * C * h_B**1.5
        h = r / float(rho(math.atan2(yy, xx)))
        return 2.0 / 3.0 * C * (h_B**1.5 - min(h, h_B) ** 1.5)

    def top(xx):
        return h_B * float(eta(min(xx / h_B, xs)))

    val, _ = integrate.dblquad(w, 0.0, a, 0.0, top, epsabs=0.0, epsrel=epsrel)
    return val / a
