r"""The rough-wall matching zone (de Ryck et al., Sect. 4.2.2), by scipy.

The scipy reference of the algorithm of :mod:`granflow_fast.physics.matching` and
:mod:`granflow_fast.physics.tangency`, step for step, in plain Python on
:func:`scipy.integrate.solve_ivp` (``RK45``, Python right-hand sides, terminal events),
for validation and timing.  No numba: the laws, the lines, the shooting and the march are
written again here, and share with the compiled engine only the values of the settings
(``tests/test_matching_reference.py`` checks that they are the same).

Variables
---------
A line starts on the axis at depth ``H`` (lengths over H: ``ξ = x/h``, ``η = y/h``) and is
labelled by ``v = e^ψ = 1/sqrt(H)`` (Eqs. 29–30) and ``δ = β*(v) - β``, ``β = B v`` (B of
Eq. 21), with ``β* = (μ(I_H) - tanθ)/(2 Jn(I_H))`` (Eq. 28 corrected), ``I_H = I0 v``,
``Jn(I) = J(Y)/Y^{3/2} = -I0 ∫_0^1 s² μ'(I/s) ds``.

One line: a quadrature of the first integral, with sensitivities
-------------------------------------------------------------------
With ``f = F/H = c0 + η tanθ + 2β η^{3/2} Jn(I)`` (Eq. 26, ``c0 = 2 Jn(I_H) δ``),
``g = μ(I) η`` (Eq. 27), ``I = I0 v/sqrt(η)``, the line is ``dξ/dη = -f/sqrt(g² - f²)``,
integrated by :func:`solve_ivp` in two phases:

1. from the axis in ``w = sqrt(1 - η)`` to ``η = 1/2``: ``dξ/dw = 2f/sqrt(D (g + f))``,
   ``D = (g - f)/w²`` (analytic at ``w = 0``), formed below ``w = W_GAUSS`` from
   3-point Gauss rules on the short intervals ``[I_H, I]`` and ``[η, 1]``,
   ``g - f = w² (tanθ - μ_H) + η (μ(I) - μ_H) - I0 β ∫_η^1 sqrt(t) μ'(I_H/sqrt(t)) dt``,
   since the subtraction loses ``eps/w²``;
2. from there in ``u = sqrt(η)``: ``dξ/du = -2u f_η/sqrt(μ² - f_η²)``, ``f_η = f/η``.

The wall tangency ``α = π/2`` is the terminal event ``f = 0`` of either phase; the line
with ``δ = 0`` reaches the surface.  The state is ``(ξ, A, ∂ξ/∂δ, ∂A/∂δ, ∂ξ/∂v)``
(``A = ∫ ξ dη``): the variational equations ride along, outside the error control (atol
``1e300``, tolerances scaled by ``sqrt(5/2)`` so that the RMS norm over five components is
the norm over the two controlled ones and the steps are those of the line alone).  At the
tangency, ``η_t`` and the area move with the event: ``∂t_e/∂p = -f_p/(df/dt)``.  The
output is ``ξ_t``, ``η_t``, the half area ``𝒜 = A + ξ_t η_t`` above the line and the
derivatives ``∂ln ξ_t/∂δ``, ``∂ln ξ_t/∂v``, ``∂η_t/∂δ``, ``∂η_t/∂v``, ``∂𝒜/∂δ``.

Wall tangency (shooting)
------------------------
For ``(z, v)``, ``z = ln(h/a)``, solve ``r(δ) = ln ξ_t(δ, v) + z = 0`` by Newton's method
with ``∂r/∂δ`` from the variational equations, from a quadratic predictor of δ(z, v) at
the last root (gradient from the implicit-function theorem, Hessian by symmetric rank-one
updates), accepted when the error left after one more Newton correction,
``|r''| r²/(2 r'²)``, is below ``ACCEPT`` times the trace tolerance; that correction is
applied to δ and, to first order, to ``η_t`` and ``𝒜``.  Fallback (counted): Illinois
regula falsi on a bracket grown from what Newton left.

Outer march (Eq. 30 for v)
--------------------------
From the Bagnold fixed point ``(z_B, v*)``, ``z_B = -ln ξ_s``:

* part A, :func:`solve_ivp` in z on ``(ψ = ln v, W, Q, Y_w)``: ``dψ/dz = (β - v/2)/v``,
  ``W' = e^{3z/2} v``, ``Q' = e^{7z/2} 𝒜 v``, ``Y_w' = d(e^z η_t)/dz`` (implicit-function
  theorem, outside the error control), with the terminal event ``v = v_sw``, restarted
  from the last full step before the event with a smaller ``v_sw`` until the end is
  within ``SWITCH_REACH`` in z;
* part B, :func:`solve_ivp` in ``s = sqrt(v)`` from ``sqrt(v_sw)`` to 0 exactly, on
  ``(z, W, Q, Y_w)``: ``dz/ds = 2s/(β - v/2)``.  ``h_max`` is the end of the interval.

Then ``w(0, h) = C0 a^{3/2} (W(z_max) - W(z))`` (Eq. 29, ``C0 = I0 sqrt(g cos θ)/d``),
``w_wall_surface = C0 a^{3/2} W(z_max)``, ``V_max = w_wall_surface + (2/3) C0 v* h_B^{3/2}``
(Eq. 37), ``q = C0 a^{5/2} ((2/7) 𝒜_B v* e^{7 z_B/2} + Q(z_max))``.  Before returning,
the wall depth of the last line from the march (``Y_w``) and from its shooting must agree
(the compiled engine's invariant).

Limitations: the rough wall only (the Coulomb wall's end condition is not in the
reference); the :class:`~.laws.Jop` and :class:`~.laws.Linear` laws (closed forms of
``Jn`` and ``dJn/dI``); Python right-hand sides make a solve take seconds.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import OptimizeResult

from . import bagnold
from .laws import _GL_W, _GL_X, JOP_GL_UMAX, Jop, Linear

__all__ = ["MESSAGES", "DEFAULT_RTOL", "Jn", "dJn", "beta_star", "dbeta_star", "beta_max",
           "trace_tangency", "solve_rough"]

#: Status table (values are the messages).
MESSAGES = {
    "ok": "The matching zone ends at h_max (v = e^psi = 0).",
    "no_steady_flow": "tan(theta) is outside (mu_s, mu_2): the fixed point H* does not exist.",
    "no_tangency": "No line from the axis is tangent to the wall at this depth.",
    "shoot_failed": "The wall-tangency shooting failed to bracket or converge.",
    "trace_failed": "The trace of an iso-velocity line failed.",
    "outer_failed": "The march in depth did not reach the end of the flow (v -> 0).",
    "wall_depth_mismatch": ("Invariant violated: the wall depth of the last line differs "
                            "between the march and its shooting."),
}

# The settings of the compiled engine (physics.matching, physics.tangency), same values.
#: Default outer tolerance (api.DEFAULT_RTOL_ROUGH) and the traces' relative to it.
DEFAULT_RTOL = 5e-9
INNER_RTOL_FACTOR = 0.1
#: Line traces: atol of ξ and A relative to rtol; phase switch; Gauss rules below W_GAUSS.
ATOL_FACTOR = 1.0
ATOL_OFF = 1e300
N_STATE = 5
N_CONTROLLED = 2
NORM = math.sqrt(N_CONTROLLED / N_STATE)
ETA_SWITCH = 0.5
W_SWITCH = math.sqrt(1.0 - ETA_SWITCH)
W_GAUSS = 0.15
N_GAUSS = 3
_gx, _gw = np.polynomial.legendre.leggauss(N_GAUSS)
GAUSS_X = [float(x) for x in 0.5 * (_gx + 1.0)]
GAUSS_W = [float(x) for x in 0.5 * _gw]
#: Newton shooting: iteration limit, acceptance, curvature safety; fallback limits.
NEWTON_MAX = 8
ACCEPT = 0.1
CURVATURE_SAFETY = 4.0
SR1_MIN_STEP = 1e-6
GROW = 2.0
MAX_BRACKET = 200
MAX_SHOOT_ITER = 100
START_SLACK = 100.0
#: Outer march: span in z, step limit, switch to part B, tolerances, first step.
Z_SPAN = 12.0
OUTER_MAX_STEPS = 10_000
SWITCH_REACH = 0.5
SWITCH_FIRST = 0.5
SWITCH_SHRINK = 0.25
MAX_SWITCHES = 200
ATOL_Z = 0.1
ATOL_PSI = 1.0
ATOL_WQ = 1e-2
FIRST_STEP_PROBE = 1e-3
FIRST_STEP_FACTOR = 1.0
PROFILE_SUB = 4
WALL_DEPTH_CHECK = 1e-5
#: solve_ivp method of every integration (the pair the compiled integrator implements).
METHOD = "RK45"

# trace kinds
REACHED_SURFACE = "surface"
TANGENT_PHASE1 = "tangent, phase 1"
TANGENT_PHASE2 = "tangent, phase 2"


class _Failure(Exception):
    """A failed shooting or trace inside the march; ``status`` is a MESSAGES key."""

    def __init__(self, status, detail=""):
        super().__init__(detail)
        self.status = status


# ------------------------------------------------------------------ laws in I

def _jop_G_scalar(u):
    """``∫_0^u t⁴/(1+t)² dt`` for ``0 < u <= JOP_GL_UMAX`` by the 20-node rule of
    :mod:`.laws` (no cancellation; the closed form cancels down to ``u⁵/5``)."""
    s = 0.0
    for x, w in zip(_GL_X_LIST, _GL_W_LIST):
        t = u * x
        q = t / (1.0 + t)
        s += w * t * t * q * q
    return u * s


_GL_X_LIST = [float(x) for x in _GL_X]
_GL_W_LIST = [float(x) for x in _GL_W]


def _jop_Jn_dJn(I, dmu, I0):
    """``(Jn, dJn/dI)`` of the Jop law: ``Jn = -Δμ G(u)/u³``, ``u = I0/I``.

    ``dJn/dI = (Δμ/I0) (u³/(1+u)² - 3G/u²)`` for ``u <= JOP_GL_UMAX``; above, the closed
    form of G in ``r = I/I0`` and its r-derivative (limits ``-Δμ/3`` and ``Δμ/I0`` at
    ``I = 0``).
    """
    if I == 0.0:
        return -dmu / 3.0, dmu / I0
    if math.isinf(I):
        return 0.0, 0.0
    u = I0 / I
    if u <= JOP_GL_UMAX:
        G = _jop_G_scalar(u)
        u2 = u * u
        return -dmu * G / (u2 * u), dmu / I0 * (u2 * u / ((1.0 + u) * (1.0 + u)) - 3.0 * G / u2)
    r = I / I0
    r2 = r * r
    r3 = r2 * r
    L = math.log1p(u)
    q = 1.0 / (1.0 + r)
    Gn = 1.0 / 3.0 - r + 3.0 * r2 + r3 * q - 4.0 * r3 * L
    dGn = -1.0 + 6.0 * r + (2.0 * r3 + 3.0 * r2) * q * q - 12.0 * r2 * L + 4.0 * r2 * q
    return -dmu * Gn, -dmu / I0 * dGn


class _Law:
    """``μ, μ', μ'', Jn, Jn'`` of a reference law as float functions of I."""

    def __init__(self, law):
        self.law = law
        self.I0 = float(law.I0)
        if isinstance(law, Jop):
            ms, dm, I0 = law.mu_s, law.dmu, law.I0

            def mu(I):
                return ms + dm * I / (I0 + I) if math.isfinite(I) else ms + dm

            def dmu(I):
                return dm * I0 / ((I0 + I) * (I0 + I))

            def d2mu(I):
                s = 1.0 / (I0 + I)
                return -2.0 * dm * I0 * s * s * s

            def jn(I):
                return _jop_Jn_dJn(I, dm, I0)

        elif isinstance(law, Linear):
            ms, b, I0 = law.mu_s, law.b, law.I0
            c = -b * I0 / 3.0

            def mu(I):
                return ms + b * I

            def dmu(I):
                return b

            def d2mu(I):
                return 0.0

            def jn(I):
                return c, 0.0

        else:
            raise ValueError("the rough-wall reference needs the Jop or Linear law "
                             f"(closed forms of Jn and dJn/dI), got {law!r}")
        self.mu, self.dmu, self.d2mu, self.jn = mu, dmu, d2mu, jn

    def all(self, I):
        """``(μ, μ', μ'', Jn, Jn')`` at I."""
        Jn_, dJ = self.jn(I)
        return self.mu(I), self.dmu(I), self.d2mu(I), Jn_, dJ


def _as_law(law):
    return law if isinstance(law, _Law) else _Law(law)


def Jn(I, law):
    """``Jn(I) = J(Y)/Y^{3/2}`` at ``Y = (I0/I)²`` (``-I0 ∫_0^1 s² μ'(I/s) ds``)."""
    return _as_law(law).jn(float(I))[0]


def dJn(I, law):
    """``dJn/dI = -I0 ∫_0^1 s μ''(I/s) ds``."""
    return _as_law(law).jn(float(I))[1]


def beta_star(v, tan_theta, law):
    """``β* = B* v`` (Eq. 28 corrected): the line from ``H = 1/v²`` reaches the surface."""
    sl = _as_law(law)
    I_H = sl.I0 * v
    return (sl.mu(I_H) - tan_theta) / (2.0 * sl.jn(I_H)[0])


def dbeta_star(v, tan_theta, law):
    """``dβ*/dv = I0 (μ'(I_H) - 2 β* Jn'(I_H)) / (2 Jn(I_H))``."""
    sl = _as_law(law)
    I_H = sl.I0 * v
    jn, djn = sl.jn(I_H)
    bs = (sl.mu(I_H) - tan_theta) / (2.0 * jn)
    return sl.I0 * (sl.dmu(I_H) - 2.0 * bs * djn) / (2.0 * jn)


def beta_max(v, tan_theta, law):
    """``β_max = B_max v`` (Eq. 25 corrected): the line rises from the axis iff β < β_max."""
    sl = _as_law(law)
    I_H = sl.I0 * v
    d = sl.dmu(I_H)
    return (tan_theta - sl.mu(I_H) + 0.5 * I_H * d) / (sl.I0 * d)


# ------------------------------------------------------------------ one line

def _inv_sqrt(x):
    # 1/sqrt(x); NaN outside the line's domain (a trial stage past the tangency), which
    # makes solve_ivp reject the step and shrink it
    return 1.0 / math.sqrt(x) if x > 0.0 else math.nan


def _D_gauss(w, eta, se, I_H, t, beta, sl, Ir, mu_H, dmu_H, db_dv):
    # D = (g - f)/w² and its derivatives from Gauss rules on [I_H, I] and [η, 1]
    c = 1.0 / (se * (1.0 + se))
    dI = I_H * w * w * c
    M1 = K1 = M2 = K2 = 0.0
    for sg, wg in zip(GAUSS_X, GAUSS_W):
        x = I_H + dI * sg
        M1 += wg * sl.dmu(x)
        K1 += wg * sl.d2mu(x) * x
        st = math.sqrt(1.0 - w * w * sg)
        xt = I_H / st
        M2 += wg * st * sl.dmu(xt)
        K2 += wg * sl.d2mu(xt)
    D = (t - mu_H) + eta * c * I_H * M1 - beta * Ir * M2
    D_d = Ir * M2
    D_v = Ir * (-dmu_H + eta * c * (M1 + K1) - db_dv * M2 - beta * Ir * K2)
    f_d = -Ir * w * w * M2
    return D, D_d, D_v, f_d


def _rhs1(w, y, P):
    # phase 1 in w = sqrt(1 - η): dξ/dw = 2f/sqrt(D (g + f)), dA/dw = 2wξ, sensitivities
    t, beta, v, c0, mu_H, sl, db_dv, dc0_dd, dc0_dv, dmu_H = P
    Ir = sl.I0
    I_H = Ir * v
    w2 = w * w
    eta = 1.0 - w2
    se = math.sqrt(eta)
    m, d, _, jn, dj = sl.all(I_H / se)
    e32 = eta * se
    f = c0 + eta * t + 2.0 * beta * e32 * jn
    g = eta * m
    f_v = dc0_dv + 2.0 * e32 * jn * db_dv + 2.0 * beta * eta * Ir * dj
    g_v = d * Ir * se
    if w < W_GAUSS:
        D, D_d, D_v, f_d = _D_gauss(w, eta, se, I_H, t, beta, sl, Ir, mu_H, dmu_H, db_dv)
    else:
        f_d = dc0_dd - 2.0 * e32 * jn
        D = (g - f) / w2
        D_d = -f_d / w2
        D_v = (g_v - f_v) / w2
    gf = g + f
    Q = D * gf
    isq = _inv_sqrt(Q)
    inv3 = f * isq ** 3
    return [2.0 * f * isq, 2.0 * w * y[0],
            2.0 * f_d * isq - inv3 * (D_d * gf + D * f_d), 2.0 * w * y[2],
            2.0 * f_v * isq - inv3 * (D_v * gf + D * (g_v + f_v))]


def _f1(w, y, P):
    # F/H: 0 at the tangency
    t, beta, v, c0, _, sl = P[:6]
    eta = 1.0 - w * w
    se = math.sqrt(eta)
    return c0 + eta * t + 2.0 * beta * eta * se * sl.jn(sl.I0 * v / se)[0]


def _rhs2(u, y, P):
    # phase 2 in u = sqrt(η): dξ/du = -2u f_η/sqrt(μ² - f_η²), dA/du = -2uξ, sensitivities
    if u == 0.0:
        return [0.0] * N_STATE
    t, beta, v, c0, _, sl, db_dv, dc0_dd, dc0_dv, _ = P
    Ir = sl.I0
    iu2 = 1.0 / (u * u)
    ge, d, _, jn, dj = sl.all(Ir * v / u)
    fe = c0 * iu2 + t + 2.0 * beta * u * jn
    iG = _inv_sqrt((ge - fe) * (ge + fe))
    common = -2.0 * u * ge * iG ** 3
    fe_d = dc0_dd * iu2 - 2.0 * u * jn
    fe_v = dc0_dv * iu2 + 2.0 * u * jn * db_dv + 2.0 * beta * Ir * dj
    return [-2.0 * u * fe * iG, -2.0 * u * y[0], common * ge * fe_d, -2.0 * u * y[2],
            common * (ge * fe_v - fe * d * Ir / u)]


def _f2(u, y, P):
    # F/H = u² f_η: 0 at the tangency
    if u == 0.0:
        return P[3]
    t, beta, v, c0, _, sl = P[:6]
    return c0 + u * u * t + 2.0 * beta * u ** 3 * sl.jn(sl.I0 * v / u)[0]


_f1.terminal = True
_f2.terminal = True


def _tolerances(rtol):
    atol = [rtol * ATOL_FACTOR * NORM] * N_CONTROLLED + [ATOL_OFF] * (N_STATE - N_CONTROLLED)
    return rtol * NORM, atol


def _line(tan_theta, delta, v, sl, rtol):
    """Trace the line ``(δ, v)``: ``(status, out)`` with ``out`` a dict (see
    :func:`trace_tangency`); status "ok", "does_not_rise" or "trace_failed"."""
    t = tan_theta
    bs = beta_star(v, t, sl)
    beta = bs - delta
    if not beta < beta_max(v, t, sl):
        return "does_not_rise", {"nfev": 0}
    Ir = sl.I0
    I_H = Ir * v
    jn_H, djn_H = sl.jn(I_H)
    c0 = 2.0 * jn_H * delta
    P = (t, beta, v, c0, sl.mu(I_H), sl, dbeta_star(v, t, sl), 2.0 * jn_H,
         2.0 * Ir * djn_H * delta, sl.dmu(I_H))
    rt, atol = _tolerances(rtol)
    s1 = solve_ivp(_rhs1, (0.0, W_SWITCH), [0.0] * N_STATE, method=METHOD, rtol=rt,
                   atol=atol, events=_f1, args=(P,))
    nfev = s1.nfev
    if s1.status == 1 and s1.t_events[0].size:
        # tangency in phase 1: the event f = 0 moves by -f_p/f_w
        w = float(s1.t_events[0][0])
        y = s1.y_events[0][0]
        eta = 1.0 - w * w
        se = math.sqrt(eta)
        I = I_H / se
        jn, dj = sl.jn(I)
        f_w = -2.0 * w * _df_deta(eta, I, beta, t, sl)
        f_d = P[7] - 2.0 * eta * se * jn
        f_v = P[8] + 2.0 * eta * se * jn * P[6] + 2.0 * beta * eta * Ir * dj
        dy = _rhs1(w, y, P)
        nfev += 1
        return "ok", _finish(y, dy, eta, -f_d / f_w, -f_v / f_w, -2.0 * w, TANGENT_PHASE1, nfev)
    if s1.status != 0:
        return "trace_failed", {"nfev": nfev}
    s2 = solve_ivp(_rhs2, (math.sqrt(ETA_SWITCH), 0.0), s1.y[:, -1], method=METHOD, rtol=rt,
                   atol=atol, events=_f2 if c0 != 0.0 else None, args=(P,))
    nfev += s2.nfev
    if s2.status == 0 and c0 == 0.0:
        y = s2.y[:, -1]
        nan = math.nan
        return "ok", {"xi": y[0], "eta": 0.0, "area": y[1], "G_delta": -math.inf, "G_v": nan,
                      "eta_delta": nan, "eta_v": nan, "area_delta": nan,
                      "kind": REACHED_SURFACE, "nfev": nfev}
    if not (s2.status == 1 and s2.t_events[0].size):
        return "trace_failed", {"nfev": nfev}
    # tangency in phase 2: the event u² f_η = 0 moves by -f_p/f_u
    u = float(s2.t_events[0][0])
    y = s2.y_events[0][0]
    I = Ir * v / u
    jn, dj = sl.jn(I)
    fe_u = -2.0 * c0 / u ** 3 + 2.0 * beta * (jn - I * dj)
    fe_d = P[7] / (u * u) - 2.0 * u * jn
    fe_v = P[8] / (u * u) + 2.0 * u * jn * P[6] + 2.0 * beta * Ir * dj
    dy = _rhs2(u, y, P)
    nfev += 1
    return "ok", _finish(y, dy, u * u, -fe_d / fe_u, -fe_v / fe_u, 2.0 * u, TANGENT_PHASE2, nfev)


def _df_deta(eta, I, beta, t, sl):
    # ∂f/∂η at fixed parameters (I ∝ η^{-1/2})
    jn, dj = sl.jn(I)
    return t + 2.0 * beta * math.sqrt(eta) * (1.5 * jn - 0.5 * I * dj)


def _finish(y, dy, eta, t_d, t_v, deta_dt, kind, nfev):
    # the outputs at the tangency, the end t_e moving by t_d, t_v (∂t_e/∂δ, ∂t_e/∂v)
    xi = y[0]
    xi_d = y[2] + dy[0] * t_d
    eta_d = deta_dt * t_d
    return {"xi": xi, "eta": eta, "area": y[1] + xi * eta, "G_delta": xi_d / xi,
            "G_v": (y[4] + dy[0] * t_v) / xi, "eta_delta": eta_d, "eta_v": deta_dt * t_v,
            "area_delta": y[3] + dy[1] * t_d + xi_d * eta + xi * eta_d, "kind": kind,
            "nfev": nfev}


def trace_tangency(delta, v, tan_theta, law, rtol=1e-10):
    """Trace the line ``β = β*(v) - δ`` to its wall tangency, with its sensitivities.

    Parameters
    ----------
    delta, v : float
        ``δ = β*(v) - β >= 0`` and ``v = 1/sqrt(H)``.
    tan_theta : float
    law : Jop or Linear
    rtol : float
        Tolerance of the traces (the line alone; the sensitivities ride along).

    Returns
    -------
    OptimizeResult
        ``xi``, ``eta`` (``ξ_t = x_t/h``, ``η_t = y_t/h``), ``area`` (``𝒜``, half area
        above the line over h²), ``G_delta`` and ``G_v`` (``∂ln ξ_t/∂δ``, ``∂/∂v``),
        ``eta_delta``, ``eta_v``, ``area_delta``, ``kind`` ("surface",
        "tangent, phase 1", "tangent, phase 2"), ``nfev``, ``status`` ("ok",
        "does_not_rise", "trace_failed") and ``success``.  The line with ``δ = 0`` reaches
        the surface (``η_t = 0``, ``G_delta = -inf``, the other derivatives NaN).
    """
    st, out = _line(float(tan_theta), float(delta), float(v), _as_law(law), rtol)
    return OptimizeResult(status=st, success=st == "ok", **out)


# ------------------------------------------------------------------ shooting

class _Shooter:
    """δ(v, z) with ``ln ξ_t(δ, v) + z = 0``: Newton with a predictor, Illinois fallback.

    Keeps the predictor (last root, its gradient, the Hessian estimate, the remembered
    curvature) and counts shootings, traces, their RHS evaluations and fallbacks.
    """

    def __init__(self, tan_theta, sl, rtol):
        self.t, self.sl, self.rtol = tan_theta, sl, rtol
        # predictor: z, v, δ, gradient (gz, gv), Hessian (h11, h12, h22), roots, curvature
        self.model = dict(z=0.0, v=0.0, d=0.0, gz=0.0, gv=0.0, h11=0.0, h12=0.0, h22=0.0,
                          n=0, c2=0.0)
        self.res = None
        self.n_shoot = self.n_traces = self.nfev = self.n_fallbacks = self.n_single = 0

    def trace(self, d, v):
        st, out = _line(self.t, d, v, self.sl, self.rtol)
        self.n_traces += 1
        self.nfev += out["nfev"]
        return st, out

    # -- predictor
    def remember(self, z, v, delta, res):
        m = self.model
        gd = res["G_delta"]
        if math.isinf(gd) or not gd < 0.0:
            gz = gv = 0.0
        else:
            gz = -1.0 / gd
            gv = -res["G_v"] / gd
        if m["n"] > 0 and math.isfinite(gd):
            s1, s2 = z - m["z"], v - m["v"]
            y1, y2 = gz - m["gz"], gv - m["gv"]
            r1 = y1 - (m["h11"] * s1 + m["h12"] * s2)
            r2 = y2 - (m["h12"] * s1 + m["h22"] * s2)
            den = r1 * s1 + r2 * s2
            s_norm = math.hypot(s1, s2)
            if (s_norm > SR1_MIN_STEP * (1.0 + abs(z) + abs(v))
                    and abs(den) > 1e-8 * math.hypot(r1, r2) * s_norm):
                m["h11"] += r1 * r1 / den
                m["h12"] += r1 * r2 / den
                m["h22"] += r2 * r2 / den
        m.update(z=z, v=v, d=delta, gz=gz, gv=gv)
        m["n"] += 1

    def predict(self, z, v):
        m = self.model
        s1, s2 = z - m["z"], v - m["v"]
        return (m["d"] + m["gz"] * s1 + m["gv"] * s2
                + 0.5 * (m["h11"] * s1 * s1 + 2.0 * m["h12"] * s1 * s2 + m["h22"] * s2 * s2))

    # -- roots
    def settle(self, delta, step, out):
        self.res = {"delta": delta + step, "area": out["area"] + out["area_delta"] * step,
                    "eta": out["eta"] + out["eta_delta"] * step, "G_delta": out["G_delta"],
                    "G_v": out["G_v"], "eta_delta": out["eta_delta"], "eta_v": out["eta_v"]}

    def settle_surface(self, out):
        self.res = {"delta": 0.0, "area": out["area"], "eta": 0.0, "G_delta": -math.inf,
                    "G_v": 0.0, "eta_delta": 0.0, "eta_v": 0.0}

    def __call__(self, v, z):
        """Shoot at ``(v, z)``: returns the root record (δ, 𝒜, η_t and derivatives) or
        raises :class:`_Failure` ("no_tangency", "shoot_failed")."""
        self.n_shoot += 1
        m = self.model
        if m["n"] > 0 and z == m["z"] and v == m["v"]:
            return self.res
        t, sl, rtol = self.t, self.sl, self.rtol
        d_min = max(0.0, beta_star(v, t, sl) - beta_max(v, t, sl))
        lo, hi = d_min, math.inf
        r_lo = r_hi = math.nan
        d = self.predict(z, v) if m["n"] > 0 else 0.0
        if not d > lo:
            d = lo + 0.5 * (m["d"] - lo) if m["d"] > lo else lo
        c2 = CURVATURE_SAFETY * m["c2"] if m["c2"] > 0.0 else math.inf
        d_prev = gd_prev = math.nan
        for it in range(NEWTON_MAX):
            st, out = self.trace(d, v)
            if st != "ok":
                if hi < math.inf and d < hi:
                    # a line that does not reach the wall (δ too small): towards hi
                    lo = d
                    d = 0.5 * (d + hi)
                    continue
                break
            r = math.log(out["xi"]) + z
            if d == 0.0 and out["kind"] == REACHED_SURFACE:
                # the surface line (∂r/∂δ = -∞): the root is 0, or above it
                lo = 0.0
                if r <= 0.0:
                    if r > -START_SLACK * rtol:
                        self.settle_surface(out)
                        self.remember(z, v, 0.0, self.res)
                        self.n_single += it == 0
                        return self.res
                    raise _Failure("no_tangency", f"v={v!r}, z={z!r}")
                r_lo = r
                d = m["d"] if m["d"] > 0.0 else 1e-6
                continue
            gd = out["G_delta"]
            if r > 0.0:
                lo, r_lo = d, r
            else:
                hi, r_hi = d, r
            if not (gd < 0.0 and math.isfinite(gd)):
                break
            step = -r / gd
            if d_prev == d_prev and d != d_prev:
                c2 = abs((gd - gd_prev) / (d - d_prev)) / (gd * gd)
            if 0.5 * c2 * r * r <= ACCEPT * rtol:
                self.settle(d, step, out)
                if c2 < math.inf and it > 0:
                    m["c2"] = c2
                self.remember(z, v, self.res["delta"], self.res)
                self.n_single += it == 0
                return self.res
            d_prev, gd_prev = d, gd
            d_new = d + step
            if not (lo < d_new < hi):
                d_new = 0.5 * (lo + hi) if hi < math.inf else lo + 2.0 * (d - lo) + 1e-300
            d = d_new
        self.n_fallbacks += 1
        return self.bracket(v, z, d_min, lo, r_lo, hi, r_hi)

    def bracket(self, v, z, d_min, lo, r_lo, hi, r_hi):
        # Illinois regula falsi on r(δ) (decreasing), from what Newton left
        rtol = self.rtol
        if not r_lo == r_lo:
            bs = beta_star(v, self.t, self.sl)
            eps = 0.0 if d_min == 0.0 else 1e-12 * max(1.0, abs(bs))
            st, out = self.trace(d_min + eps, v)
            k = 0
            while st != "ok" and k < 30:
                eps = 10.0 * eps if eps > 0.0 else 1e-12 * max(1.0, abs(bs))
                st, out = self.trace(d_min + eps, v)
                k += 1
            if st != "ok":
                raise _Failure("shoot_failed", f"lower end, v={v!r}, z={z!r}")
            lo = d_min + eps
            r_lo = math.log(out["xi"]) + z
            if r_lo <= 0.0:
                if lo == 0.0 and r_lo > -START_SLACK * rtol:
                    self.settle_surface(out)
                    self.remember(z, v, 0.0, self.res)
                    return self.res
                raise _Failure("no_tangency", f"v={v!r}, z={z!r}")
        if not r_hi == r_hi:
            step = max(self.model["d"] - lo, 1e-6 * (1.0 + abs(lo)))
            k = 0
            while True:
                hi = lo + step
                st, out = self.trace(hi, v)
                if st == "ok":
                    r_hi = math.log(out["xi"]) + z
                    if r_hi < 0.0:
                        break
                    lo, r_lo = hi, r_hi
                step *= GROW
                k += 1
                if k > MAX_BRACKET:
                    raise _Failure("shoot_failed", f"no bracket, v={v!r}, z={z!r}")
        side = 0
        for _ in range(MAX_SHOOT_ITER):
            d = (lo * r_hi - hi * r_lo) / (r_hi - r_lo)
            if not (lo < d < hi):
                d = 0.5 * (lo + hi)
            st, out = self.trace(d, v)
            if st != "ok":
                raise _Failure("shoot_failed", f"trace in the bracket, v={v!r}, z={z!r}")
            r = math.log(out["xi"]) + z
            gd = out["G_delta"]
            step = -r / gd if gd < 0.0 and math.isfinite(gd) else 0.0
            if abs(r) <= ACCEPT * rtol or hi - lo <= 4e-16 * hi:
                self.settle(d, step, out)
                self.remember(z, v, self.res["delta"], self.res)
                return self.res
            if r > 0.0:
                lo, r_lo = d, r
                if side == 1:
                    r_hi *= 0.5
                side = 1
            else:
                hi, r_hi = d, r
                if side == -1:
                    r_lo *= 0.5
                side = -1
        raise _Failure("shoot_failed", f"no convergence, v={v!r}, z={z!r}")


# ------------------------------------------------------------------ the march

def _wall_rate(z, k, res):
    # d(e^z η_t)/dz along the march: δ' = -(1 + ∂ln ξ_t/∂v v')/(∂ln ξ_t/∂δ)
    gd = res["G_delta"]
    if math.isinf(gd):
        return 0.0
    dd = -(1.0 + res["G_v"] * k) / gd
    return math.exp(z) * (res["eta"] + res["eta_delta"] * dd + res["eta_v"] * k)


def _rhs_a(z, y, shoot):
    # part A in z: (ψ = ln v, W, Q, Y_w), Eq. 30 as dψ/dz = β/v - 1/2
    v = math.exp(y[0])
    res = shoot(v, z)
    k = beta_star(v, shoot.t, shoot.sl) - res["delta"] - 0.5 * v
    e = math.exp(1.5 * z)
    return [k / v, e * v, e * math.exp(2.0 * z) * res["area"] * v, _wall_rate(z, k, res)]


def _rhs_b(s, y, shoot):
    # part B in s = sqrt(v): (z, W, Q, Y_w), dz/ds = 2s/(β - v/2)
    v = s * s
    z = y[0]
    res = shoot(v, z)
    k = beta_star(v, shoot.t, shoot.sl) - res["delta"] - 0.5 * v
    if not k < 0.0:
        raise _Failure("outer_failed", f"dv/dz = {k!r} >= 0 at v = {v!r}")
    e = math.exp(1.5 * z)
    c = 2.0 * s / k
    return [c, e * v * c, e * math.exp(2.0 * z) * res["area"] * v * c,
            _wall_rate(z, k, res) * c]


def _first_step(z_B, v0, shoot, rtol):
    # v* - v ~ c x²/ln(1/x) at the fixed point: probe the slope at x = FIRST_STEP_PROBE and
    # take the step whose quadratic part is rtol v*
    x = FIRST_STEP_PROBE
    try:
        res = shoot(v0, z_B + x)
    except _Failure:
        return x
    k = abs(beta_star(v0, shoot.t, shoot.sl) - res["delta"] - 0.5 * v0)
    if not k > 0.0:
        return x
    return FIRST_STEP_FACTOR * math.sqrt(2.0 * rtol * v0 * x / k)


def _steps(sol):
    # accepted and rejected steps of a solve_ivp RK45 run given first_step: one evaluation
    # at t0, six per trial step
    n_acc = sol.t.size - 1
    return n_acc, (sol.nfev - 1) // 6 - n_acc


def _dense_rows(so, j_end, in_z):
    # PROFILE_SUB samples per step of the run so up to its node j_end, as (z, v, W, Y_w):
    # the nodes themselves, and dense output between them (as the compiled engine's)
    ts, ys = [], []
    for i in range(j_end):
        h = so.t[i + 1] - so.t[i]
        ts.append(so.t[i])
        ys.append(so.y[:, i])
        for j in range(1, PROFILE_SUB):
            t = so.t[i] + h * j / PROFILE_SUB
            ts.append(t)
            ys.append(so.sol(t))
    ts.append(so.t[j_end])
    ys.append(so.y[:, j_end])
    t, y = np.array(ts), np.array(ys)
    if in_z:
        return np.column_stack([t, np.exp(y[:, 0]), y[:, 1], y[:, 3]])
    return np.column_stack([y[:, 0], t * t, y[:, 1], y[:, 3]])


def solve_rough(theta_deg, half_width=0.05, diameter=0.5e-3, g=9.81, law=None,
                rtol=DEFAULT_RTOL, rtol_in=None, profiles=True):
    """Rough wall (Sect. 4.2.2): the matching zone by Newton shooting inside a march, scipy.

    Parameters
    ----------
    theta_deg : float
        Inclination [degrees].
    half_width, diameter, g : float
        Channel half-width a [m], grain diameter d [m], gravity [m/s²].
    law : Jop or Linear, optional
        Default :class:`~.laws.Jop` (Eq. 31, μs = 0.38, μ2 = 0.64, I0 = 0.28).
    rtol : float
        Tolerance of the march (default ``DEFAULT_RTOL``, the package's default).
    rtol_in : float, optional
        Tolerance of the line traces; default ``INNER_RTOL_FACTOR * rtol``.
    profiles : bool
        Also return the profile samples (``PROFILE_SUB`` dense samples per step).

    Returns
    -------
    OptimizeResult
        ``h_max`` [m], ``v_max`` [m/s] (``w(0, 0)``), ``q`` [m²/s] (flux per unit width
        2a), ``w_wall_surface`` [m/s], ``h_bagnold`` [m], ``v_star``, ``z_B``, ``z_max``,
        ``v_sw``; the work: ``nfev`` (RHS evaluations of all traces), ``n_traces``,
        ``n_shootings``, ``n_fallbacks``, ``n_single`` (shootings settled by one trace),
        ``n_steps_a``, ``n_steps_b``, ``n_rejected_a``, ``n_rejected_b``, ``n_switches``;
        with ``profiles``, ``profile`` (rows ``(z, v, W, Y_w)`` from h_B to h_max, as the
        compiled engine's); ``status`` (a :data:`MESSAGES` key), ``message``, ``success``.
        Numbers are NaN unless status is "ok".
    """
    law = Jop() if law is None else law
    sl = _Law(law)
    theta = math.radians(theta_deg)
    t = math.tan(theta)
    a = float(half_width)
    rtol_in = INNER_RTOL_FACTOR * rtol if rtol_in is None else rtol_in
    nan = math.nan
    out = OptimizeResult(theta_deg=theta_deg, tan_theta=t, rtol=rtol, rtol_in=rtol_in,
                         h_max=nan, v_max=nan, q=nan, w_wall_surface=nan, h_bagnold=nan,
                         nfev=0, n_traces=0, n_shootings=0, n_fallbacks=0, n_single=0,
                         n_steps_a=0, n_steps_b=0, n_rejected_a=0, n_rejected_b=0,
                         n_switches=0)
    if not law.admits_steady_flow(t):
        out.update(status="no_steady_flow", message=MESSAGES["no_steady_flow"], success=False)
        return out
    v0 = 1.0 / math.sqrt(bagnold.H_star(theta, law))
    shoot = _Shooter(t, sl, rtol_in)
    msg = None
    try:
        st = _march(out, shoot, v0, rtol, profiles)
    except _Failure as e:
        st = e.status
        msg = MESSAGES[st] + (f" ({e})" if str(e) else "")
    out.update(nfev=shoot.nfev, n_traces=shoot.n_traces, n_shootings=shoot.n_shoot,
               n_fallbacks=shoot.n_fallbacks, n_single=shoot.n_single, v_star=v0,
               status=st, success=st == "ok", message=msg or MESSAGES[st])
    if st != "ok":
        return out
    C0 = sl.I0 * math.sqrt(g * math.cos(theta)) / diameter
    h_B = a * math.exp(out.z_B)
    w_wall = C0 * a**1.5 * out.W_max
    out.update(h_bagnold=h_B, h_max=a * math.exp(out.z_max), w_wall_surface=w_wall,
               v_max=w_wall + 2.0 / 3.0 * C0 * v0 * h_B**1.5,
               q=C0 * a**2.5 * (2.0 / 7.0 * out.area_B * v0 * math.exp(3.5 * out.z_B)
                                + out.Q_max))
    return out


def _march(out, shoot, v0, rtol, profiles):
    """Parts A and B of the march (module docstring); fills ``out``, returns a status."""
    t, sl = shoot.t, shoot.sl
    st, bl = shoot.trace(0.0, v0)
    if st != "ok" or bl["kind"] != REACHED_SURFACE:
        raise _Failure("trace_failed", "the Bagnold line")
    z_B = -math.log(bl["xi"])
    out.update(z_B=z_B, xi_s=bl["xi"], area_B=bl["area"])
    shoot.settle_surface(bl)
    shoot.remember(z_B, v0, 0.0, shoot.res)
    w_scale = v0 * math.exp(1.5 * z_B)
    q_scale = w_scale * bl["area"] * math.exp(2.0 * z_B)
    atol = [rtol * ATOL_PSI, rtol * ATOL_WQ * w_scale, rtol * ATOL_WQ * q_scale, ATOL_OFF]
    # the probe of the first step must not move the predictor off the start point
    model, res = dict(shoot.model), shoot.res
    h = _first_step(z_B, v0, shoot, rtol)
    shoot.model, shoot.res = model, res
    psi_sw = math.log(SWITCH_FIRST * v0)
    y = [math.log(v0), 0.0, 0.0, 0.0]
    z = z_B
    rows = []
    while True:
        def switch(z_, y_, shoot_, psi_sw=psi_sw):
            return y_[0] - psi_sw

        switch.terminal, switch.direction = True, -1.0
        sa = solve_ivp(_rhs_a, (z, z_B + Z_SPAN), y, method=METHOD, rtol=rtol, atol=atol,
                       first_step=h, events=switch, dense_output=True, args=(shoot,))
        n_acc, n_rej = _steps(sa)
        out.n_steps_a += n_acc
        out.n_rejected_a += n_rej
        if sa.status != 1:
            raise _Failure("outer_failed", "part A: " + sa.message)
        # restart from the last full step before the event (an exact step of the method)
        j = sa.t.size - 2 if sa.t.size > 2 else sa.t.size - 1
        if profiles:
            rows.append(_dense_rows(sa, j, True)[:-1])
        y = list(sa.y[:, j])
        z = float(sa.t[j])
        last = sa.sol.interpolants[-1]
        h = abs(last.t - last.t_old)
        v = math.exp(y[0])
        r = shoot(v, z)
        k = beta_star(v, t, sl) - r["delta"] - 0.5 * v
        if k < 0.0 and v <= SWITCH_REACH * abs(k):
            break
        out.n_switches += 1
        if out.n_switches > MAX_SWITCHES:
            raise _Failure("outer_failed", "too many switches")
        v_next = SWITCH_SHRINK * v
        if k < 0.0:
            v_next = max(v_next, 0.5 * SWITCH_REACH * abs(k))
        psi_sw = math.log(v_next)
    out.v_sw = v
    s_sw = math.sqrt(v)
    atol_b = [rtol * ATOL_Z, atol[1], atol[2], ATOL_OFF]
    sb = solve_ivp(_rhs_b, (s_sw, 0.0), [z, y[1], y[2], y[3]], method=METHOD, rtol=rtol,
                   atol=atol_b, first_step=h * abs(k) / (2.0 * s_sw), dense_output=profiles,
                   args=(shoot,))
    n_acc, n_rej = _steps(sb)
    out.n_steps_b += n_acc
    out.n_rejected_b += n_rej
    if sb.status != 0:
        raise _Failure("outer_failed", "part B: " + sb.message)
    z_max, W_max, Q_max, Y_end = sb.y[:, -1]
    out.update(z_max=float(z_max), W_max=float(W_max), Q_max=float(Q_max),
               eta_end=shoot.res["eta"], Y_w_end=float(Y_end))
    if profiles:
        rows.append(_dense_rows(sb, sb.t.size - 1, False))
        out.profile = np.concatenate(rows)
    y_end = math.exp(z_max) * shoot.res["eta"]
    if not abs(Y_end - y_end) <= (WALL_DEPTH_CHECK + 10.0 * rtol) * y_end:
        raise _Failure("wall_depth_mismatch", f"{Y_end!r} vs {y_end!r}")
    return "ok"
