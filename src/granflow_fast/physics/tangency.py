r"""The wall-tangency trace of one iso-velocity line with its sensitivities (Sect. 4.2.2).

The rough-wall shooting (:mod:`.matching`) labels a line by ``v = e^ψ = 1/sqrt(H)`` and
``δ = β*(v) - β`` (``β = B v``, Eqs. 21 and 28) and needs, besides the tangency point
``(ξ_t, η_t)`` and the area ``A`` between the surface, the wall and the line, the
derivatives of the residual ``G = ln ξ_t`` with respect to δ (Newton's method) and to v
(the implicit-function predictor along the march).  They come from the variational
equations of the line, integrated by the same integrator in the same steps as the line
(the sensitivity components are left out of the error norm, so the steps are those of
the line alone), not from finite differences.

The line.  With ``f = F/H`` (Eq. 26, lengths over H) and ``g = μ(I) η`` (``|dX/ds|``
over H, Eq. 27), ``f/g = cos α`` and the line is the quadrature

.. math::

    \frac{dξ}{dη} = -\frac{f}{\sqrt{g^2 - f^2}}, \qquad
    f = c_0 + η \tan θ + 2β η^{3/2} Jn(I), \qquad I = I_{ref} v/\sqrt{η},

with ``c0 = 2 Jn(I_H) δ`` (``I_H = I_ref v``; the cancellation-free form of Eq. 26, see
:mod:`.characteristics`).  It is integrated in two phases:

1. from the axis in ``w = sqrt(1 - η)`` down to ``η = ETA_SWITCH``:
   ``dξ/dw = 2f / sqrt(D (g + f))`` with ``D = (g - f)/w²``, analytic at ``w = 0``
   (``D(0) = I_ref μ'(I_H) (β_max - β)``, Eq. 25).  Below ``W_GAUSS``, D is formed from
   Gauss rules on the short intervals ``[I_H, I]`` and ``[η, 1]``,
   ``g - f = w² (tanθ - μ_H) + η (μ(I) - μ_H) - I_ref β ∫_η^1 sqrt(t) μ'(I_H/sqrt(t)) dt``,
   since the subtraction ``g - f`` loses ``eps/w²``;
2. from there in ``u = sqrt(η)``: ``dξ/du = -2u f_η / sqrt(μ² - f_η²)``, ``f_η = f/η``.

In ``w`` the start of the line, where it leaves the axis horizontally, is a regular end
of a quadrature: Eqs. 22–24 in the parameter s (:mod:`.characteristics`) need about three
times as many steps there.  The tangency (``α = π/2``) is the event ``f = 0`` in either
phase; a line with ``δ = 0`` (``c0 = 0``) reaches the surface instead.  ``A = ∫ ξ dη``
rides along.

Sensitivities, for ``p = δ, v``:

.. math::

    \frac{d}{dw}\frac{\partial ξ}{\partial p}
        = \frac{2 f_p}{\sqrt{Q}} - \frac{f}{Q^{3/2}}\big(D_p (g + f) + D (g_p + f_p)\big),
    \qquad Q = D (g + f),

and likewise in u; ``∂A/∂δ`` is a quadrature of the same kind.  At the tangency
``dξ/dt = 0``, so ``∂ξ_t/∂p`` is the sensitivity itself; ``η_t`` and the area move with
the event, ``∂t_e/∂p = -f_p / (df/dt)``.  The parameters enter through
``β = β*(v) - δ`` (``∂β/∂δ = -1``, ``∂β/∂v = β*'(v)``) and ``c0`` (``∂c0/∂δ = 2 Jn(I_H)``,
``∂c0/∂v = 2 I_ref Jn'(I_H) δ``).  ``test_rough_engine.py`` checks every derivative against
a central difference of the trace.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..integrate import make_solver
from . import characteristics as ch

#: State of both phases: ξ, A, ∂δ ξ, ∂δ A, ∂v ξ; the first two under error control.
N_STATE = 5
N_CONTROLLED = 2
#: atol of ξ and A relative to rtol (lengths are in units of the axis depth h, and both are
#: O(1) at the end of a line).
ATOL_FACTOR = 1.0
#: An error norm over n components of which k are controlled is sqrt(k/n) times the norm
#: over those k; the tolerances are scaled by this factor to undo it, so the steps are
#: those of a trace of the line alone.
NORM = math.sqrt(N_CONTROLLED / N_STATE)
#: Left out of the error norm.
ATOL_OFF = 1e300
#: Phase 1 (in w = sqrt(1 - η)) ends at this depth η, phase 2 (in u = sqrt(η)) starts there.
ETA_SWITCH = 0.5
W_SWITCH = math.sqrt(1.0 - ETA_SWITCH)
#: Below this w, D = (g - f)/w² is formed from Gauss rules rather than by subtraction: the
#: subtraction loses eps (g + f)/(D w²) relatively, 3.6e-15/D at this w.
W_GAUSS = 0.15
#: Gauss–Legendre nodes on [0, 1] for those rules: the integrands are analytic on
#: t = 1 - w² σ in [1 - W_GAUSS², 1], ~90 half-lengths from their branch point at t = 0
#: (error ~1e-14 with 3 nodes).
N_GAUSS = 3
_gx, _gw = np.polynomial.legendre.leggauss(N_GAUSS)
GAUSS_X = 0.5 * (_gx + 1.0)
GAUSS_W = 0.5 * _gw
#: A line with δ < 0 (c0 > 0) at a Coulomb wall: its end E(u) = 0 in phase 2 is found by a
#: scan of E (an explicit function of u) at END_SCAN_PER_DECADE points per decade of u from
#: the switch down, before the line is integrated (see ``_first_end``); at most
#: END_SCAN_MAX points (40 decades).
END_SCAN_PER_DECADE = 16
END_SCAN_RATIO = 10.0 ** (-1.0 / END_SCAN_PER_DECADE)
END_SCAN_MAX = 40 * END_SCAN_PER_DECADE
#: Iterations of the bisection of that end, and of the golden-section minimisation of a dip.
END_BISECT_MAX = 200
END_DIP_ITER = 60

# Slots of the output array of trace_tangency.
XI = 0          # ξ_t = x_t/h
ETA = 1         # η_t = y_t/h
AREA = 2        # A = (∫ ξ dη over the line) + ξ_t η_t: half area / h² above the line
G_DELTA = 3     # ∂ ln ξ_t / ∂δ
G_V = 4         # ∂ ln ξ_t / ∂v
ETA_DELTA = 5   # ∂η_t/∂δ
ETA_V = 6       # ∂η_t/∂v
AREA_DELTA = 7  # ∂A/∂δ
NFEV = 8        # right-hand-side evaluations, accumulated
KIND = 9        # ch.REACHED_SURFACE, ch.TANGENT_PHASE1 or ch.TANGENT_PHASE2
N_OUT = 10

TangencyWork = namedtuple("TangencyWork", "ws1 ws2 y0 atol direction terminal dydt")

Tangency = namedtuple("Tangency", "rhs1 rhs2 phase1 phase2 workspaces trace")


def make_tangency(K):
    """Build the sensitivity trace on a :func:`characteristics.make_kernels` set ``K``."""
    mu_I = K.mu_I
    dmu_I = K.dmu_I
    d2mu_I = K.d2mu_I
    Jn_I = K.Jn_I
    dJn_I = K.dJn_I
    law_all = K.law_all
    I_ref = K.I_ref
    beta_star = K.beta_star
    dbeta_star = K.dbeta_star
    beta_max = K.beta_max

    @njit(cache=False, error_model="numpy", inline="always")
    def _D_gauss(w, eta, se, I_H, tan_theta, beta, p, Ir, mu_H, dmu_H, db_dv):
        # D = (g - f)/w² and its derivatives from Gauss rules on the short intervals,
        # without the cancellation of g - f = O(w²) (module docstring)
        c = 1.0 / (se * (1.0 + se))
        dI = I_H * w * w * c  # I - I_H
        M1 = 0.0
        K1 = 0.0
        M2 = 0.0
        K2 = 0.0
        for j in range(N_GAUSS):
            sg = GAUSS_X[j]
            x = I_H + dI * sg
            M1 += GAUSS_W[j] * dmu_I(x, p)
            K1 += GAUSS_W[j] * d2mu_I(x, p) * x
            st = math.sqrt(1.0 - w * w * sg)
            xt = I_H / st
            M2 += GAUSS_W[j] * st * dmu_I(xt, p)
            K2 += GAUSS_W[j] * d2mu_I(xt, p)
        D = (tan_theta - mu_H) + eta * c * I_H * M1 - beta * Ir * M2
        D_d = Ir * M2
        # ∂(I_H M1)/∂I_H = M1 + ∫ μ''(x) x dσ  (x = I_H (1 + ε σ))
        D_v = Ir * (-dmu_H + eta * c * (M1 + K1) - db_dv * M2 - beta * Ir * K2)
        f_d = -Ir * w * w * M2
        return D, D_d, D_v, f_d

    @njit(cache=False, error_model="numpy")
    def rhs1(w, y, dydt, tan_theta, beta, v, c0, mu_H, p, db_dv, dc0_dd, dc0_dv, dmu_H, mu_w):
        # The first integral (Eqs. 26-27) in w = sqrt(1 - η) from the axis, and its
        # sensitivities: dξ/dw = 2f/sqrt(D (g + f)), dA/dw = 2 w ξ.  (Divisions are few and
        # shared: they dominate the cost of this right-hand side.)
        Ir = I_ref(p)
        I_H = Ir * v
        w2 = w * w
        eta = 1.0 - w2
        se = math.sqrt(eta)
        I = I_H / se
        m, d, d2, Jn, dJ = law_all(I, p)
        e32 = eta * se
        f = c0 + eta * tan_theta + 2.0 * beta * e32 * Jn
        g = eta * m
        f_v = dc0_dv + 2.0 * e32 * Jn * db_dv + 2.0 * beta * eta * Ir * dJ
        g_v = d * Ir * se
        if w < W_GAUSS:
            D, D_d, D_v, f_d = _D_gauss(w, eta, se, I_H, tan_theta, beta, p, Ir, mu_H, dmu_H,
                                        db_dv)
        else:
            iw2 = 1.0 / w2
            f_d = dc0_dd - 2.0 * e32 * Jn
            D = (g - f) * iw2
            D_d = -f_d * iw2
            D_v = (g_v - f_v) * iw2
        gf = g + f
        Qd = D * gf
        isq = 1.0 / math.sqrt(Qd)
        inv3 = f * isq * isq * isq
        dydt[0] = 2.0 * f * isq
        dydt[1] = 2.0 * w * y[0]
        dydt[2] = 2.0 * f_d * isq - inv3 * (D_d * gf + D * f_d)
        dydt[3] = 2.0 * w * y[2]
        dydt[4] = 2.0 * f_v * isq - inv3 * (D_v * gf + D * (g_v + f_v))

    @njit(cache=False, error_model="numpy", inline="always")
    def _wall_angle(mu, mu_w):
        # S = sqrt(μ² - μ_w²)₊ = μ cos α_w, α_w = arcsin(min(μ_w/μ, 1)) (Sect. 4.2.2)
        s2 = mu * mu - mu_w * mu_w
        return math.sqrt(s2) if s2 > 0.0 else 0.0

    @njit(cache=False, error_model="numpy", inline="always")
    def _end_parts(u, c0, tan_theta, beta, v, p):
        # f/η and μ(I) on the line (β, c0) at depth η = u² (Eqs. 26-27)
        I = I_ref(p) * v / u
        fe = c0 / (u * u) + tan_theta + 2.0 * beta * u * Jn_I(I, p)
        return fe, mu_I(I, p)

    @njit(cache=False, error_model="numpy")
    def _end_value(u, args):
        # E(u) = f/η - μ cos α_w, the end condition in phase 2 (u > 0)
        c0, tan_theta, beta, v, p, mu_w = args
        fe, m = _end_parts(u, c0, tan_theta, beta, v, p)
        return fe - _wall_angle(m, mu_w)

    @njit(cache=False, error_model="numpy")
    def _bisect_end(lo, hi, args):
        # E(lo) <= 0 < E(hi), lo < hi: bisection to the sign change (no secant step can
        # leave the bracket for the window's far edge)
        for _ in range(END_BISECT_MAX):
            mid = 0.5 * (lo + hi)
            if not lo < mid < hi:
                break
            if _end_value(mid, args) <= 0.0:
                lo = mid
            else:
                hi = mid
        return hi

    @njit(cache=False, error_model="numpy")
    def _dip_min(a, b, args):
        # golden-section minimum of E on [a, b] (a dip of the scan): (u, E(u))
        g = 0.3819660112501051
        x1 = a + g * (b - a)
        x2 = b - g * (b - a)
        f1 = _end_value(x1, args)
        f2 = _end_value(x2, args)
        for _ in range(END_DIP_ITER):
            if f1 <= 0.0 or f2 <= 0.0:
                break
            if f1 < f2:
                b = x2
                x2 = x1
                f2 = f1
                x1 = a + g * (b - a)
                f1 = _end_value(x1, args)
            else:
                a = x1
                x1 = x2
                f1 = f2
                x2 = b - g * (b - a)
                f2 = _end_value(x2, args)
        return (x1, f1) if f1 < f2 else (x2, f2)

    @njit(cache=False, error_model="numpy")
    def _first_end(u_top, c0, tan_theta, beta, v, p, mu_w):
        """The end of a line with ``c0 > 0`` (δ < 0) at a Coulomb wall in phase 2: the
        first ``u < u_top`` where ``E(u) = f/η - μ cos α_w = 0``, or 0.0 if the line turns
        back (``f/η = μ``, ``cos α = 1``) before any.

        With ``c0 > 0``, E has a window E < 0 between two roots (``c0/η`` and μ(I) both
        grow towards the surface, on the scales ``η ~ c0`` and ``I ~ I0``), which the
        event sampling of a long step near the surface steps over; E depends on u alone,
        so it is scanned here, ``END_SCAN_PER_DECADE`` points per decade of u, and each
        dip of the samples (all positive) is minimised (golden section) in case the
        window lies between two samples.  The first sign change is then bisected.  A
        window shallower than the minimisation's resolution (a nearly tangential pair
        of roots) is missed: the line then counts as turning back.  The scan ends where
        the line turns back: ``E > f/η - μ >= 0`` there and below (``f/η -> inf`` at the
        surface).
        """
        args = (c0, tan_theta, beta, v, p, mu_w)
        u_2 = u_top            # two samples back
        u_1 = u_top            # the last sample
        e_2 = math.inf
        e_1 = _end_value(u_top, args)
        for _ in range(END_SCAN_MAX):
            u = u_1 * END_SCAN_RATIO
            fe, m = _end_parts(u, c0, tan_theta, beta, v, p)
            e = fe - _wall_angle(m, mu_w)
            if e <= 0.0:
                return _bisect_end(u, u_1, args)
            if e_1 < e_2 and e_1 <= e:
                # a dip at u_1: E may go below 0 between u and u_2
                u_m, e_m = _dip_min(u, u_2, args)
                if e_m <= 0.0:
                    return _bisect_end(u_m, u_2, args)
            if fe >= m:
                return 0.0
            u_2 = u_1
            e_2 = e_1
            u_1 = u
            e_1 = e
        return 0.0

    @njit(cache=False, error_model="numpy")
    def ev_end1(w, y, tan_theta, beta, v, c0, mu_H, p, db_dv, dc0_dd, dc0_dv, dmu_H, mu_w):
        # the end of the line at the wall, cos α = cos α_w: f/η - μ cos α_w (f/η = μ cos α);
        # the tangency f = 0 for a rough wall (μ_w = inf)
        eta = 1.0 - w * w
        se = math.sqrt(eta)
        I = I_ref(p) * v / se
        fe = c0 / eta + tan_theta + 2.0 * beta * se * Jn_I(I, p)
        if math.isinf(mu_w):
            return fe
        return fe - _wall_angle(mu_I(I, p), mu_w)

    phase1 = make_solver(rhs1, events=(ev_end1,), inplace=True)

    @njit(cache=False, error_model="numpy")
    def rhs2(u, y, dydt, tan_theta, beta, v, c0, mu_H, p, db_dv, dc0_dd, dc0_dv, dmu_H, mu_w):
        # dξ/du = -2u f/G, dA/du = -2u ξ and their sensitivities (module docstring)
        if u == 0.0:
            for i in range(N_STATE):
                dydt[i] = 0.0
            return
        Ir = I_ref(p)
        iu = 1.0 / u
        iu2 = iu * iu
        I = Ir * v * iu
        ge, d, d2, Jn, dJ = law_all(I, p)
        fe = c0 * iu2 + tan_theta + 2.0 * beta * u * Jn
        iG = 1.0 / math.sqrt((ge - fe) * (ge + fe))
        dydt[0] = -2.0 * u * fe * iG
        dydt[1] = -2.0 * u * y[0]
        common = -2.0 * u * ge * iG * iG * iG
        fe_d = dc0_dd * iu2 - 2.0 * u * Jn
        dydt[2] = common * ge * fe_d
        dydt[3] = -2.0 * u * y[2]
        fe_v = dc0_dv * iu2 + 2.0 * u * Jn * db_dv + 2.0 * beta * Ir * dJ
        dydt[4] = common * (ge * fe_v - fe * d * Ir * iu)

    @njit(cache=False, error_model="numpy")
    def ev_end2(u, y, tan_theta, beta, v, c0, mu_H, p, db_dv, dc0_dd, dc0_dv, dmu_H, mu_w):
        # as ev_end1, in u = sqrt(η); at the surface (u = 0) its limit
        if u == 0.0:
            if c0 != 0.0:
                return -math.inf if c0 < 0.0 else math.inf
            if math.isinf(mu_w):
                return tan_theta
            return tan_theta - _wall_angle(K.mu_surface(p), mu_w)
        fe, m = _end_parts(u, c0, tan_theta, beta, v, p)
        if math.isinf(mu_w):
            return fe
        return fe - _wall_angle(m, mu_w)

    phase2 = make_solver(rhs2, events=(ev_end2,), inplace=True)

    @njit(cache=False, error_model="numpy")
    def workspaces():
        atol = np.full(N_STATE, ATOL_OFF)
        return TangencyWork(phase1.workspace(N_STATE, 1, 1), phase2.workspace(N_STATE, 1, 1),
                            np.zeros(N_STATE), atol, np.zeros(1),
                            np.ones(1, dtype=np.int64), np.zeros(N_STATE))

    @njit(cache=False, error_model="numpy", inline="always")
    def _finish(out, xi, eta, area, xi_d, xi_v, eta_d, eta_v, area_d, kind):
        out[XI] = xi
        out[ETA] = eta
        out[AREA] = area + xi * eta
        out[G_DELTA] = xi_d / xi
        out[G_V] = xi_v / xi
        out[ETA_DELTA] = eta_d
        out[ETA_V] = eta_v
        out[AREA_DELTA] = area_d + xi_d * eta + xi * eta_d
        out[KIND] = kind

    @njit(cache=False, error_model="numpy", inline="always")
    def _end_shift(eta, I_v, I, beta, tan_theta, p, Ir, mu_w, dc0_dd, dc0_dv, db_dv):
        # At the end E = f/η - μ cos α_w = 0: (∂E/∂δ, ∂E/∂v, ∂E/∂η) at fixed parameters, with
        # I_v = ∂I/∂v (f = c0 + η tanθ + 2β η^{3/2} Jn(I), I ∝ η^{-1/2})
        m, d, d2, Jn, dJ = law_all(I, p)
        se = math.sqrt(eta)
        e32 = eta * se
        f_d = dc0_dd - 2.0 * e32 * Jn
        f_v = dc0_dv + 2.0 * e32 * Jn * db_dv + 2.0 * beta * eta * Ir * dJ
        f_eta = tan_theta + 2.0 * beta * se * (1.5 * Jn - 0.5 * I * dJ)
        S = 0.0 if math.isinf(mu_w) else _wall_angle(m, mu_w)
        S_v = 0.0
        S_eta = 0.0
        if S > 0.0:
            S_v = m * d * I_v / S
            S_eta = -m * d * 0.5 * I / (eta * S)
        return f_d / eta, f_v / eta - S_v, (f_eta - S) / eta - S_eta

    @njit(cache=False, error_model="numpy")
    def trace(tan_theta, delta, v, p, rtol, mu_w, tw, out):
        """Trace the line ``(δ, v)`` to the wall, with the sensitivities.

        The line ends where it meets a wall of friction ``mu_w`` (Sect. 4.2.2): where
        ``α = α_w = arcsin(min(μ_w/μ(I), 1))``, the tangency ``α = π/2`` for a rough wall
        (``mu_w = inf``) or wherever ``μ(I) <= μ_w``.

        Writes the ``out`` slots (``XI`` ... ``KIND``; ``NFEV`` is accumulated) and returns
        a status: ``ch.OK``, ``ch.DOES_NOT_RISE`` (``β >= β_max``, Eq. 25, or a line with
        δ < 0 that turns back before a Coulomb wall holds it, see ``_first_end``) or
        ``ch.TRACE_FAILED``.  A line with ``δ = 0`` reaches the free surface
        (``KIND = REACHED_SURFACE``, ``η_t = 0``); there ``∂ξ_t/∂δ`` is ``-inf``
        (``ξ_s - ξ_t ~ δ ln(1/δ)``) and the other sensitivities are not formed (NaN).
        """
        bs = beta_star(v, tan_theta, p)
        beta = bs - delta
        if not beta < beta_max(v, tan_theta, p):
            return ch.DOES_NOT_RISE
        Ir = I_ref(p)
        I_H = Ir * v
        Jn_H = Jn_I(I_H, p)
        c0 = 2.0 * Jn_H * delta
        args = (tan_theta, beta, v, c0, mu_I(I_H, p), p, dbeta_star(v, tan_theta, p),
                2.0 * Jn_H, 2.0 * Ir * dJn_I(I_H, p) * delta, dmu_I(I_H, p), mu_w)
        for i in range(N_CONTROLLED):
            tw.atol[i] = rtol * ATOL_FACTOR * NORM
        for i in range(N_STATE):
            tw.y0[i] = 0.0
        tw.terminal[0] = 1
        st, w_end, nfev, _ = phase1.integrate(
            0.0, W_SWITCH, tw.y0, args, rtol * NORM, tw.atol, 0.0, math.inf,
            ch.MAX_STEPS, tw.direction, tw.terminal, ch.N_SUB, tw.ws1)
        out[NFEV] += nfev
        y = tw.ws1.y
        if st == 1:
            # the end in phase 1: the event moves by dw = -E_p / (dE/dw), dE/dw = -2w ∂E/∂η
            w = w_end
            eta = 1.0 - w * w
            se = math.sqrt(eta)
            E_d, E_v, E_eta = _end_shift(eta, Ir / se, I_H / se, beta, tan_theta, p, Ir, mu_w,
                                         args[7], args[8], args[6])
            w_d = E_d / (2.0 * w * E_eta)
            w_v = E_v / (2.0 * w * E_eta)
            d1 = tw.dydt
            rhs1(w, y, d1, *args)
            out[NFEV] += 1
            _finish(out, y[0], eta, y[1], y[2] + d1[0] * w_d, y[4] + d1[0] * w_v,
                    -2.0 * w * w_d, -2.0 * w * w_v, y[3] + d1[1] * w_d, ch.TANGENT_PHASE1)
            return ch.OK
        if st != 0:
            return ch.TRACE_FAILED
        # phase 2 from η = ETA_SWITCH (a fixed end: no event to move), to the surface or,
        # for δ < 0 at a Coulomb wall, to the end the scan of E finds
        u_stop = 0.0
        if c0 > 0.0 and not math.isinf(mu_w):
            u_stop = _first_end(math.sqrt(ETA_SWITCH), c0, tan_theta, beta, v, p, mu_w)
            if u_stop == 0.0:
                return ch.DOES_NOT_RISE  # it turns back before the wall holds it
        for i in range(N_STATE):
            tw.y0[i] = y[i]
        tw.terminal[0] = 1
        st2, u_end, nfev2, _ = phase2.integrate(
            math.sqrt(ETA_SWITCH), u_stop, tw.y0, args, rtol * NORM, tw.atol, 0.0, math.inf,
            ch.MAX_STEPS, tw.direction, tw.terminal, ch.N_SUB, tw.ws2)
        out[NFEV] += nfev2
        y = tw.ws2.y
        if st2 == 0 and u_stop > 0.0:
            st2 = 1  # the end the scan found
        if st2 == 0:
            nan = math.nan
            _finish(out, y[0], 0.0, y[1], -math.inf, nan, nan, nan, nan, ch.REACHED_SURFACE)
            out[G_DELTA] = -math.inf
            return ch.OK
        if st2 != 1:
            return ch.TRACE_FAILED
        # the end in phase 2: the event moves by du = -E_p / (dE/du), dE/du = 2u ∂E/∂η
        u = u_end
        E_d, E_v, E_eta = _end_shift(u * u, Ir / u, Ir * v / u, beta, tan_theta, p, Ir, mu_w,
                                     args[7], args[8], args[6])
        u_d = -E_d / (2.0 * u * E_eta)
        u_v = -E_v / (2.0 * u * E_eta)
        d2 = tw.dydt
        rhs2(u, y, d2, *args)
        out[NFEV] += 1
        _finish(out, y[0], u * u, y[1], y[2] + d2[0] * u_d, y[4] + d2[0] * u_v,
                2.0 * u * u_d, 2.0 * u * u_v, y[3] + d2[1] * u_d, ch.TANGENT_PHASE2)
        return ch.OK

    return Tangency(rhs1, rhs2, phase1, phase2, workspaces, trace)


BUILTIN = make_tangency(ch.BUILTIN)
_trace = BUILTIN.trace
_workspaces = BUILTIN.workspaces


@njit(cache=True, error_model="numpy")
def builtin_trace_tangency(tan_theta, delta, v, p, rtol, out, mu_w=math.inf):
    """:func:`make_tangency`'s ``trace`` for the built-in laws (allocates its workspaces)."""
    return _trace(tan_theta, delta, v, p, rtol, mu_w, _workspaces(), out)
