"""The rough-wall matching zone (de Ryck et al., Sect. 4.2.2), by scipy.

The scipy reference of the algorithm of :mod:`granflow_fast.physics.matching`: the same
nested shooting, written on :func:`scipy.integrate.solve_ivp` and
:func:`scipy.optimize.brentq`, for validation and timing.

Variables
---------
A line starts on the axis at ``(X, Y) = (0, H)``; lengths are divided by H
(``ξ = X/H = x/h``, ``η = Y/H = y/h``) and it is labelled by ``v = e^ψ = 1/sqrt(H)``
(Eqs. 29–30) and ``β = B v`` (B of Eq. 21).  The axis inertial number is ``I_H = I0 v``,
the local one ``I = I0 v/sqrt(η)``, and Eqs. 22–24 read

.. math::

    \\frac{dξ}{ds} = μη\\cos α, \\quad \\frac{dη}{ds} = -μη\\sin α, \\quad
    \\frac{dα}{ds} = \\tanθ - μ\\cos α - β I_0\\sqrtη\\,μ'(I) + \\tfrac12 Iμ'(I)\\cos α,

with the first integral (Eq. 26) ``F/H = c0 + η tanθ + 2β η^{3/2} Jn(I)``,
``Jn(I) = J(Y)/Y^{3/2} = -I0 ∫_0^1 s² μ'(I/s) ds`` and ``c0 = F(0)/H``.  With
``β = β*(v) - δ``, where ``β* = (μ(I_H) - tanθ)/(2 Jn(I_H))`` makes the line reach the
surface (Eq. 28 corrected), ``c0 = 2 Jn(I_H) δ`` without cancellation.  Nothing diverges
when ``H -> ∞`` (``v -> 0``, ``B -> -∞`` at finite β), the end of the matching zone.

One line (two-phase trace, as in :mod:`.bagnold`)
------------------------------------------------
1. Eqs. 22–24 in s with :func:`solve_ivp` from ``(ξ, ζ = 1 - η, α) = (0, 0, 0)`` until
   ``α = π/2`` (tangent to the wall: the end) or ``η = 1/2``.  ``ζ`` rather than η keeps
   the slow start near ``β_max`` to relative precision.
2. Below ``η = 1/2``, the first integral in ``u = sqrt(η)``:
   ``dξ/du = -2u φ/sqrt(g² - φ²)`` with ``φ = F/(Hη)``, ``g = μ(I)``, until the terminal
   event ``F = 0`` (``α = π/2``) or ``u = 0`` (the free surface, ``δ = 0`` only).

Both phases also accumulate the arc length and ``∫ ξ dη``, so that the scaled half area
between the surface, the axis, the line and the wall above the tangency point is
``𝒜 = ∫_{η_t}^1 ξ dη + ξ_t η_t``.

Wall tangency (inner shooting)
------------------------------
For ``(z, v)``, ``z = ln(h/a)``: find δ with ``ξ_t(δ, v) = a/h = e^{-z}``
(``X|_{α=π/2} = aH/h``, Sect. 4.2.2) by :func:`scipy.optimize.brentq` on
``ln ξ_t(δ) + z``, which decreases with δ from ``ln ξ_s(v) + z`` at ``δ = 0`` (or ``+∞``
at ``δ = β* - β_max`` when ``β_max < β*``: the line leaves the axis horizontally).  The
bracket grows from the previous root.

Outer march (Eq. 30 for v)
--------------------------
``dv/dz = β - v/2`` with :func:`solve_ivp` from the Bagnold fixed point
``(z_B, v*)`` (``z_B = ln(h_B/a) = -ln ξ_s``), with the terminal event ``v = 0``: ``h_max``
(``ψ -> -∞``) is a regular crossing in v (trial stages past it use ``v = 0``).  Two more
components give the velocity and the flux (``C0 = I0 sqrt(g cosθ)/d``):

* ``W' = e^{3z/2} v``: ``w(0, h) = C0 a^{3/2} (W(z_max) - W(z))`` (Eq. 29, ``w(0, h_max) = 0``),
  so ``w_wall_surface = w(0, h_B) = C0 a^{3/2} W(z_max)`` and
  ``V_max = w_wall_surface + (2/3) C0 v* h_B^{3/2}`` (Bagnold zone, Eq. 37);
* ``Q' = e^{7z/2} 𝒜 v``: ``q = C0 a^{5/2} ((2/7) 𝒜_B v* e^{7z_B/2} + Q(z_max))``, the
  flux per unit width ``(1/2a) ∫ w dA = (1/a) ∫ A_half |dw/dh| dh``.

Limitations: Jop, linear and generic laws with ``dμ/dI > 0``; the generic law's
``Jn`` is a :func:`scipy.integrate.quad` per call (slow).  Agreement with the
independent quadrature computation ``tests/quad_matching.py`` at ``rtol = 1e-7`` is
~1e-7 relative on the four scalars (``tests/test_matching_reference.py``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate
from scipy.integrate import solve_ivp
from scipy.optimize import OptimizeResult, brentq

from . import bagnold
from .laws import Jop, Linear, _jop_G

__all__ = ["MESSAGES", "Jn", "beta_star", "beta_max", "trace_line", "tangency", "solve_rough"]

#: Status table (values are the messages).
MESSAGES = {
    "ok": "The matching zone ends at h_max (v = e^psi = 0).",
    "no_steady_flow": "tan(theta) is outside (mu_s, mu_2): the fixed point H* does not exist.",
    "no_tangency": "No line from the axis is tangent to the wall at this depth.",
    "failed": "An integration of the matching zone failed.",
}

#: Inner tolerances (line traces) relative to the outer rtol: the outer right-hand side
#: must be smooth to well below the outer tolerance.
INNER_RTOL_FACTOR = 1e-2
#: Phase 1 / phase 2 switch depth η = y/h.
ETA_SWITCH = 0.5
#: atol of ξ, ℓ, area relative to rtol (all O(1) after scaling by H).
ATOL_FACTOR = 1e-3
#: atol of ζ = 1 - η and α relative to rtol (resolved relative to themselves near the
#: start), floored above the rounding noise of Eq. 24.
ATOL_SMALL = 1e-10
ATOL_FLOOR = 1e-16
#: Bound of s in phase 1 (the events stop the trace long before).
S_MAX = 1e8
#: Shooting: brentq tolerance on δ, relative to the inner rtol times v*.
DELTA_XTOL_FACTOR = 1e-1
#: Shooting: half-width of the first bracket, relative to δ - δ_min.
BRACKET_FRACTION = 1e-3
#: Largest misfit ``ln ξ_s(v) + z < 0`` at δ = 0 still taken as tangency at the surface
#: (in units of the inner rtol).
SURFACE_SLACK = 10.0
#: Outer march: largest ln(h_max/h_B) considered.
Z_SPAN = 12.0
#: Default solve_ivp method (inner and outer).
METHOD = "DOP853"

HALF_PI = 0.5 * math.pi


# ------------------------------------------------------------------ laws in I

class _ScalarLaw:
    """``μ(I)``, ``μ'(I)``, ``Jn(I)`` of a reference law as float functions (speed)."""

    def __init__(self, law):
        self.law = law
        self.I0 = float(law.I0)
        if isinstance(law, Jop):
            ms, dm, I0 = law.mu_s, law.dmu, law.I0
            self.mu = lambda I: ms + dm * I / (I0 + I) if math.isfinite(I) else ms + dm
            self.dmu = lambda I: dm * I0 / ((I0 + I) * (I0 + I))
            self.Jn = lambda I: _jop_Jn(I, law)
        elif isinstance(law, Linear):
            ms, b, I0 = law.mu_s, law.b, law.I0
            self.mu = lambda I: ms + b * I
            self.dmu = lambda I: b
            self.Jn = lambda I: -b * I0 / 3.0
        else:
            self.mu = lambda I: float(law.mu_of_I(I))
            self.dmu = lambda I: float(law.dmu_dI(I))
            self.Jn = lambda I: Jn(I, law)


def _jop_Jn(I, law):
    """``J(Y)/Y^{3/2} = -Δμ G(u)/u³`` at ``u = I0/I`` (finite for I in [0, ∞])."""
    if I == 0.0:
        return -law.dmu / 3.0
    if math.isinf(I):
        return 0.0
    u = law.I0 / I
    if u <= 2.0:
        return -law.dmu * float(_jop_G(np.array([u]))[0]) / u**3
    r = 1.0 / u
    return -law.dmu * (1.0 / 3.0 - r + 3.0 * r * r + r**3 / (1.0 + r)
                       - 4.0 * r**3 * math.log1p(u))


def Jn(I, law):
    """``Jn(I) = J(Y)/Y^{3/2}`` at ``Y = (I0/I)²``, ``= -I0 ∫_0^1 s² μ'(I/s) ds``.

    Closed forms for :class:`~.laws.Jop` and :class:`~.laws.Linear`; otherwise
    :func:`scipy.integrate.quad` (``-I0 μ'(0)/3`` at ``I = 0``).
    """
    I = float(I)
    if isinstance(law, Jop):
        return _jop_Jn(I, law)
    if isinstance(law, Linear):
        return -law.b * law.I0 / 3.0
    if I == 0.0:
        return -law.I0 * float(law.dmu_dI(0.0)) / 3.0
    val, _ = integrate.quad(lambda s: s * s * float(law.dmu_dI(I / s)), 0.0, 1.0,
                            epsabs=0.0, epsrel=1e-13, limit=200)
    return -law.I0 * val


def beta_star(v, tan_theta, law):
    """``β* = B* v`` (Eq. 28 corrected): the line from ``H = 1/v²`` reaches the surface."""
    sl = law if isinstance(law, _ScalarLaw) else _ScalarLaw(law)
    I_H = sl.I0 * v
    return (sl.mu(I_H) - tan_theta) / (2.0 * sl.Jn(I_H))


def beta_max(v, tan_theta, law):
    """``β_max = B_max v`` (Eq. 25 corrected): ``dα/ds > 0`` at the start iff ``β < β_max``."""
    sl = law if isinstance(law, _ScalarLaw) else _ScalarLaw(law)
    I_H = sl.I0 * v
    d = sl.dmu(I_H)
    return (tan_theta - sl.mu(I_H) + 0.5 * I_H * d) / (sl.I0 * d)


# ------------------------------------------------------------------ one line

def _rhs1(s, y, t, beta, v, sl):
    xi, zeta, a = y[0], y[1], y[2]
    eta = 1.0 - zeta
    se = math.sqrt(eta)
    I = sl.I0 * v / se
    m = sl.mu(I)
    d = sl.dmu(I)
    ca, sa = math.cos(a), math.sin(a)
    me = m * eta
    return [ca * me,                                                    # Eq. 22 / H
            sa * me,                                                    # -Eq. 23 / H
            t - m * ca - beta * sl.I0 * se * d + 0.5 * I * d * ca,      # Eq. 24
            me,                                                         # arc length / H
            xi * sa * me]                                               # ∫ ξ dη


def _f(u, t, beta, v, c0, sl):
    """``F/H`` (Eq. 26) at ``η = u²``."""
    if u == 0.0:
        return c0
    return c0 + u * u * t + 2.0 * beta * u**3 * sl.Jn(sl.I0 * v / u)


def _rhs2(u, y, t, beta, v, c0, sl):
    if u == 0.0:
        return [0.0, 0.0, 0.0]
    I = sl.I0 * v / u
    fe = c0 / (u * u) + t + 2.0 * beta * u * sl.Jn(I)   # F/(Hη)
    ge = sl.mu(I)                                       # μY/(Hη)
    G = math.sqrt(max((ge - fe) * (ge + fe), 1e-300))   # > 0 before the event F = 0
    return [-2.0 * u * fe / G, -2.0 * u * ge / G, -2.0 * u * y[0]]


def trace_line(beta, v, c0, tan_theta, law, rtol=1e-9, method=METHOD):
    """Trace the line ``(β, v)`` from the axis to the wall tangency or the free surface.

    Parameters
    ----------
    beta, v : float
        ``β = B v`` and ``v = 1/sqrt(H)``.
    c0 : float
        ``F(0)/H``; 0 for the line that reaches the surface (``β = β*``).
    tan_theta : float
    law : FrictionLaw or _ScalarLaw
    rtol : float
        solve_ivp tolerance of both phases.
    method : str

    Returns
    -------
    OptimizeResult
        ``kind`` ("tangent" or "surface"), ``xi`` and ``eta`` at the end (``x/h``, ``y/h``),
        ``ell`` (arc length / h), ``area`` (``𝒜``, see the module docstring), ``phase`` of
        the end, ``nfev``, ``status`` ("ok", "no_tangency": the line does not rise or
        turns back, "failed"), ``success``.
    """
    sl = law if isinstance(law, _ScalarLaw) else _ScalarLaw(law)
    t = tan_theta
    out = OptimizeResult(beta=beta, v=v, c0=c0, nfev=0)
    if not beta < beta_max(v, t, sl):
        out.update(status="no_tangency", success=False, kind=None)
        return out
    atol_big = ATOL_FACTOR * rtol
    atol_small = max(ATOL_SMALL * rtol, ATOL_FLOOR)
    atol1 = [atol_big, atol_small, atol_small, atol_big, atol_big]

    def tangent(s, y, *args):
        return y[2] - HALF_PI

    tangent.terminal, tangent.direction = True, 1.0

    def switch(s, y, *args):
        return (1.0 - y[1]) - ETA_SWITCH

    switch.terminal, switch.direction = True, -1.0

    def turns_back(s, y, *args):
        return y[2]

    turns_back.terminal, turns_back.direction = True, -1.0

    s1 = solve_ivp(_rhs1, (0.0, S_MAX), [0.0, 0.0, 0.0, 0.0, 0.0], method=method, rtol=rtol,
                   atol=atol1, events=[tangent, switch, turns_back], args=(t, beta, v, sl))
    out.nfev = s1.nfev
    if s1.status != 1:
        out.update(status="failed", success=False, kind=None,
                   message="phase 1: " + s1.message)
        return out
    if s1.t_events[2].size:
        out.update(status="no_tangency", success=False, kind=None)
        return out
    if s1.t_events[0].size:
        xi, zeta, _, ell, area = s1.y_events[0][0]
        eta = 1.0 - zeta
        out.update(kind="tangent", phase=1, xi=xi, eta=eta, ell=ell, area=area + xi * eta,
                   status="ok", success=True)
        return out
    xi1, zeta1, _, ell1, area1 = s1.y[:, -1]
    u1 = math.sqrt(1.0 - zeta1)

    def wall(u, y, *args):
        return _f(u, t, beta, v, c0, sl)

    wall.terminal, wall.direction = True, -1.0  # F falls through 0 as u decreases
    s2 = solve_ivp(_rhs2, (u1, 0.0), [xi1, ell1, area1], method=method, rtol=rtol,
                   atol=atol_big, events=[wall] if c0 != 0.0 else None,
                   args=(t, beta, v, c0, sl))
    out.nfev += s2.nfev
    if s2.status == 1 and s2.t_events[0].size:
        u = s2.t_events[0][0]
        xi, ell, area = s2.y_events[0][0]
        eta = u * u
        out.update(kind="tangent", phase=2, xi=xi, eta=eta, ell=ell, area=area + xi * eta,
                   status="ok", success=True)
        return out
    if s2.status == 0 and c0 == 0.0:
        xi, ell, area = s2.y[:, -1]
        out.update(kind="surface", phase=2, xi=xi, eta=0.0, ell=ell, area=area,
                   status="ok", success=True)
        return out
    out.update(status="failed", success=False, kind=None, message="phase 2: " + s2.message)
    return out


def tangency(delta, v, tan_theta, law, rtol=1e-9, method=METHOD):
    """The line ``β = β*(v) - δ`` (``c0 = 2 Jn(I0 v) δ``): see :func:`trace_line`."""
    sl = law if isinstance(law, _ScalarLaw) else _ScalarLaw(law)
    beta = beta_star(v, tan_theta, sl) - delta
    c0 = 2.0 * sl.Jn(sl.I0 * v) * delta
    return trace_line(beta, v, c0, tan_theta, sl, rtol, method)


# ------------------------------------------------------------------ shooting

class _NoTangency(Exception):
    pass


class _TraceFailed(Exception):
    pass


class _Shooter:
    """δ(v, z) with ``ξ_t(δ, v) = e^{-z}``; counts lines and their RHS evaluations."""

    def __init__(self, tan_theta, sl, rtol, method, z_B, v_star, area_B):
        self.t, self.sl, self.rtol, self.method = tan_theta, sl, rtol, method
        self.z_B, self.v_star, self.area_B = z_B, v_star, area_B
        self.xtol = DELTA_XTOL_FACTOR * rtol * v_star
        self.guess = 0.0
        self.last = self.prev = None  # (z, δ) of the last two roots
        self.n_lines = 0
        self.nfev = 0
        self.n_shoot = 0

    def line(self, delta, v):
        r = tangency(delta, v, self.t, self.sl, self.rtol, self.method)
        self.n_lines += 1
        self.nfev += r.nfev
        if r.status == "failed":
            raise _TraceFailed(r.get("message", ""))
        return r

    def __call__(self, v, z):
        """Returns ``(β, η_t, 𝒜)`` of the line tangent to the wall at depth ``h = a e^z``."""
        self.n_shoot += 1
        t, sl = self.t, self.sl
        if z == self.z_B and v == self.v_star:
            return 0.5 * v, 0.0, self.area_B
        bs = beta_star(v, t, sl)
        d_min = max(0.0, bs - beta_max(v, t, sl))
        lines = {}

        def G(d):
            r = lines.get(d)
            if r is None:
                r = lines[d] = self.line(d, v)
            return math.log(r.xi) + z if r.status == "ok" else math.inf

        # bracket around a prediction from the last two roots (linear in z), widening
        # geometrically on the side that fails
        d_pred = self.guess
        if self.last is not None and self.prev is not None and self.last[0] != self.prev[0]:
            (z1, d1), (z0, d0_) = self.last, self.prev
            d_pred = d1 + (d1 - d0_) * (z - z1) / (z1 - z0)
        d_pred = max(d_pred, d_min + 1e-9)
        half = max(BRACKET_FRACTION * (d_pred - d_min), 10.0 * self.xtol)
        if self.last is not None:
            half = max(half, abs(d_pred - self.last[1]))
        lo = max(d_pred - half, 0.5 * (d_pred + d_min) if d_min > 0.0 else 0.5 * d_pred)
        hi = d_pred + half
        while G(hi) > 0.0:
            lo, hi, half = hi, hi + 2.0 * half, 2.0 * half
        while not G(lo) > 0.0:
            hi, lo = lo, d_min + 0.25 * (lo - d_min)
            if lo - d_min < 1e-3 * self.xtol:
                g0 = G(d_min) if d_min == 0.0 else math.inf
                if d_min == 0.0 and g0 > -SURFACE_SLACK * self.rtol:
                    # tangency at the free surface (h at h_B within the tolerance)
                    self.guess = 0.0
                    return bs, 0.0, lines[0.0].area
                raise _NoTangency(f"v={v!r}, z={z!r}")
        d = brentq(G, lo, hi, xtol=self.xtol, rtol=max(1e-2 * self.rtol, 4.0 * np.finfo(float).eps))
        r = lines.get(d) or self.line(d, v)
        self.guess = d
        self.prev, self.last = self.last, (z, d)
        return bs - d, r.eta, r.area


# ------------------------------------------------------------------ the march

def solve_rough(theta_deg, half_width=0.05, diameter=0.5e-3, g=9.81, law=None, rtol=1e-7,
                method=METHOD):
    """Rough wall (Sect. 4.2.2): the matching zone by nested shooting, with scipy.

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
        Default :class:`~.laws.Jop` (Eq. 31, μs = 0.38, μ2 = 0.64, I0 = 0.28).
    rtol : float
        Relative tolerance of the outer march; the line traces and the shooting run at
        ``INNER_RTOL_FACTOR * rtol``.
    method : str
        solve_ivp method of both levels.

    Returns
    -------
    OptimizeResult
        ``h_max`` [m], ``v_max`` [m/s] (``w(0, 0)``), ``q`` [m²/s] (flux per unit width 2a),
        ``w_wall_surface`` [m/s] (``w(0, h_B)``, the wall slip velocity at the free
        surface), ``h_bagnold`` [m], ``H_star``, ``v_star`` (``1/sqrt(H*)``), ``z_B``;
        the outer march at its steps: ``z`` (``ln(h/a)``), ``h``, ``psi`` (``ln v``),
        ``w_axis`` (``w(0, h)``), and ``sol`` (dense output z -> (v, W, Q));
        ``nfev`` (right-hand-side evaluations of all line traces), ``nfev_outer``
        (outer evaluations, one shooting each), ``n_shootings`` (shootings, including
        the final profile-free ones), ``n_lines``, ``status``, ``message``, ``success``.
        Numbers are nan unless status is "ok".
    """
    if law is None:
        law = Jop()
    sl = _ScalarLaw(law)
    theta = math.radians(theta_deg)
    t = math.tan(theta)
    a = float(half_width)
    nan = math.nan
    out = OptimizeResult(theta_deg=theta_deg, tan_theta=t, half_width=a, diameter=diameter,
                         g=g, law=law, rtol=rtol, method=method, h_max=nan, v_max=nan, q=nan,
                         w_wall_surface=nan, h_bagnold=nan, nfev=0, nfev_outer=0,
                         n_shootings=0, n_lines=0)
    if not law.admits_steady_flow(t):
        out.update(status="no_steady_flow", message=MESSAGES["no_steady_flow"], success=False)
        return out
    rtol_in = INNER_RTOL_FACTOR * rtol
    H = bagnold.H_star(theta, law)
    v_star = 1.0 / math.sqrt(H)
    # the Bagnold line with this module's tracer, so that δ -> 0 at z -> z_B is consistent
    bl = trace_line(0.5 * v_star, v_star, 0.0, t, sl, rtol_in, method)
    if bl.status != "ok" or bl.kind != "surface":
        out.update(status="failed", message=MESSAGES["failed"] + " (Bagnold line)",
                   success=False, nfev=bl.nfev)
        return out
    xi_s, area_B = bl.xi, bl.area
    z_B = -math.log(xi_s)
    shoot = _Shooter(t, sl, rtol_in, method, z_B, v_star, area_B)
    shoot.nfev = bl.nfev

    def rhs(z, y):
        v = max(y[0], 0.0)  # trial stages past h_max
        beta, _, area = shoot(v, z)
        return [beta - 0.5 * y[0], math.exp(1.5 * z) * v, math.exp(3.5 * z) * area * v]

    def vanish(z, y):
        return y[0]

    vanish.terminal, vanish.direction = True, -1.0
    atol = [rtol * 1e-3 * v_star, rtol * 1e-6, rtol * 1e-6]
    status = "ok"
    try:
        so = solve_ivp(rhs, (z_B, z_B + Z_SPAN), [v_star, 0.0, 0.0], method=method, rtol=rtol,
                       atol=atol, events=vanish, dense_output=True)
    except _NoTangency as e:
        status, msg = "no_tangency", MESSAGES["no_tangency"] + f" ({e})"
    except _TraceFailed as e:
        status, msg = "failed", MESSAGES["failed"] + f" (line trace: {e})"
    out.update(nfev=shoot.nfev, n_shootings=shoot.n_shoot, n_lines=shoot.n_lines,
               H_star=H, v_star=v_star, z_B=z_B, xi_s=xi_s, area_B=area_B)
    if status == "ok" and (so.status != 1 or not so.t_events[0].size):
        status, msg = "failed", MESSAGES["failed"] + " (outer march: " + so.message + ")"
    if status != "ok":
        out.update(status=status, message=msg, success=False)
        return out
    z_max = float(so.t_events[0][0])
    _, W_max, Q_max = so.y_events[0][0]
    C0 = sl.I0 * math.sqrt(g * math.cos(theta)) / diameter
    h_B = a * math.exp(z_B)
    w_wall = C0 * a**1.5 * W_max
    z = so.t
    with np.errstate(divide="ignore", invalid="ignore"):
        psi = np.log(np.maximum(so.y[0], 0.0))
    psi[-1] = -math.inf  # the last point is the event v = 0
    out.update(
        h_max=a * math.exp(z_max), h_bagnold=h_B, w_wall_surface=w_wall,
        v_max=w_wall + 2.0 / 3.0 * C0 * v_star * h_B**1.5,
        q=C0 * a**2.5 * (2.0 / 7.0 * area_B * v_star * math.exp(3.5 * z_B) + Q_max),
        z=z, h=a * np.exp(z), psi=psi, w_axis=C0 * a**1.5 * (W_max - so.y[1]), sol=so.sol,
        nfev_outer=so.nfev, status="ok", message=MESSAGES["ok"], success=True,
    )
    return out
