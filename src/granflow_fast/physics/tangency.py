"""The wall-tangency trace of one iso-velocity line with its sensitivities (Sect. 4.2.2).

The rough-wall shooting (:mod:`.matching`) labels a line by ``v = e^ψ = 1/sqrt(H)`` and
``δ = β*(v) - β`` (``β = B v``, Eqs. 21 and 28) and needs, besides the tangency point
``(ξ_t, η_t)`` and the area ``A`` between the surface, the wall and the line, the
derivatives of the residual ``G = ln ξ_t`` with respect to δ (Newton's method) and to v
(the implicit-function predictor along the march).  They come from the variational
equations of the line, traced by the same integrator in the same steps as the line
itself (the sensitivity components are left out of the error norm, so the steps are
those of the line), not from finite differences.

Phase 1 (Eqs. 22–24 in ``s``; state ``ξ, ζ = 1 - η, α, A``) carries
``S = ∂(ξ, ζ, α, A)/∂δ`` and ``∂(ξ, ζ, α)/∂v`` with ``dS/ds = J S + ∂f/∂p``, where the
Jacobian ``J`` of Eq. 24 contains ``μ''(I)``; see :func:`make_tangency` for the entries.
Phase 2 (the first integral, Eqs. 26–27, in ``u = sqrt(η)``) is a quadrature, and so are
its sensitivities:

.. math::

    \\frac{d}{du}\\frac{\\partial ξ}{\\partial p} = -\\frac{2u\\,g}{G^3}
        \\Big(g \\frac{\\partial f}{\\partial p} - f \\frac{\\partial g}{\\partial p}\\Big),
    \\qquad G = \\sqrt{g^2 - f^2},

with ``f = F/(Hη)`` and ``g = μ(I)``.  At a tangency ``dξ/ds = 0`` (phase 1, ``α = π/2``)
or ``f = 0`` (phase 2), so ``∂ξ_t/∂p`` is the sensitivity itself; ``η_t`` and the area
move with the event: ``∂t_e/∂p = -(∂g_e/∂p) / (dg_e/dt)`` for the event function
``g_e``.  The switch between the phases, at the fixed depth ``η = ETA_SWITCH``, is
handled the same way.

Parameters enter through ``β = β*(v) - δ`` (``∂β/∂δ = -1``, ``∂β/∂v = β*'(v)``) and
``c0 = F(0)/H = 2 Jn(I_H) δ``, ``I_H = I_ref v`` (``∂c0/∂δ = 2 Jn(I_H)``,
``∂c0/∂v = 2 I_ref Jn'(I_H) δ``).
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
#: subtraction loses eps (g + f)/(D w²) relatively, 1.3e-15/D at this w.
W_GAUSS = 0.25
#: Gauss–Legendre nodes on [0, 1] for those rules: the integrands are analytic on
#: t = 1 - w² σ in [1 - W_GAUSS², 1], far from their branch point at t = 0 (error below
#: 1e-14 with 4 nodes).
N_GAUSS = 4
_gx, _gw = np.polynomial.legendre.leggauss(N_GAUSS)
GAUSS_X = 0.5 * (_gx + 1.0)
GAUSS_W = 0.5 * _gw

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
    Jn_dJn_I = K.Jn_dJn_I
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
    def rhs1(w, y, dydt, tan_theta, beta, v, c0, eta_switch, p, db_dv, dc0_dd, dc0_dv):
        # The first integral (Eqs. 26-27) in w = sqrt(1 - η) from the axis, and its
        # sensitivities: dξ/dw = 2f/sqrt(D (g + f)), dA/dw = 2 w ξ
        Ir = I_ref(p)
        I_H = Ir * v
        w2 = w * w
        eta = 1.0 - w2
        se = math.sqrt(eta)
        I = I_H / se
        Jn, dJ = Jn_dJn_I(I, p)
        m = mu_I(I, p)
        d = dmu_I(I, p)
        e32 = eta * se
        f = c0 + eta * tan_theta + 2.0 * beta * e32 * Jn
        g = eta * m
        f_v = dc0_dv + 2.0 * e32 * Jn * db_dv + 2.0 * beta * eta * Ir * dJ
        g_v = eta * d * Ir / se
        if w < W_GAUSS:
            D, D_d, D_v, f_d = _D_gauss(w, eta, se, I_H, tan_theta, beta, p, Ir,
                                        mu_I(I_H, p), dmu_I(I_H, p), db_dv)
        else:
            f_d = dc0_dd - 2.0 * e32 * Jn
            D = (g - f) / w2
            D_d = -f_d / w2
            D_v = (g_v - f_v) / w2
        gf = g + f
        Qd = D * gf
        sq = math.sqrt(Qd)
        inv3 = f / (Qd * sq)
        dydt[0] = 2.0 * f / sq
        dydt[1] = 2.0 * w * y[0]
        dydt[2] = 2.0 * f_d / sq - inv3 * (D_d * gf + D * f_d)
        dydt[3] = 2.0 * w * y[2]
        dydt[4] = 2.0 * f_v / sq - inv3 * (D_v * gf + D * (g_v + f_v))

    @njit(cache=False, error_model="numpy")
    def ev_f1(w, y, tan_theta, beta, v, c0, eta_switch, p, db_dv, dc0_dd, dc0_dv):
        # F/H: 0 at the tangency (α = π/2)
        eta = 1.0 - w * w
        se = math.sqrt(eta)
        return c0 + eta * tan_theta + 2.0 * beta * eta * se * Jn_I(I_ref(p) * v / se, p)

    phase1 = make_solver(rhs1, events=(ev_f1,), inplace=True)

    @njit(cache=False, error_model="numpy", inline="always")
    def _fe(u, tan_theta, beta, c0, Jn):
        # f = F/(Hη) (Eq. 26, cancellation-free form) at η = u²
        return c0 / (u * u) + tan_theta + 2.0 * beta * u * Jn

    @njit(cache=False, error_model="numpy")
    def rhs2(u, y, dydt, tan_theta, beta, v, c0, eta_switch, p, db_dv, dc0_dd, dc0_dv):
        # dξ/du = -2u f/G, dA/du = -2u ξ and their sensitivities (module docstring)
        if u == 0.0:
            for i in range(N_STATE):
                dydt[i] = 0.0
            return
        Ir = I_ref(p)
        I = Ir * v / u
        Jn, dJ = Jn_dJn_I(I, p)
        fe = _fe(u, tan_theta, beta, c0, Jn)
        ge = mu_I(I, p)
        G2 = (ge - fe) * (ge + fe)
        G = math.sqrt(G2)
        dydt[0] = -2.0 * u * fe / G
        dydt[1] = -2.0 * u * y[0]
        common = -2.0 * u * ge / (G2 * G)
        fe_d = dc0_dd / (u * u) - 2.0 * u * Jn
        dydt[2] = common * ge * fe_d
        dydt[3] = -2.0 * u * y[2]
        fe_v = dc0_dv / (u * u) + 2.0 * u * Jn * db_dv + 2.0 * beta * Ir * dJ
        ge_v = dmu_I(I, p) * Ir / u
        dydt[4] = common * (ge * fe_v - fe * ge_v)

    @njit(cache=False, error_model="numpy")
    def ev_f(u, y, tan_theta, beta, v, c0, eta_switch, p, db_dv, dc0_dd, dc0_dv):
        # F/H = u² f: 0 at the tangency (α = π/2)
        if u == 0.0:
            return c0
        return c0 + u * u * tan_theta + 2.0 * beta * u * u * u * Jn_I(I_ref(p) * v / u, p)

    phase2 = make_solver(rhs2, events=(ev_f,), inplace=True)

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
    def _df_deta(eta, I, beta, tan_theta, p):
        # ∂f/∂η at fixed parameters, f = c0 + η tanθ + 2β η^{3/2} Jn(I), I ∝ η^{-1/2}
        se = math.sqrt(eta)
        return tan_theta + 2.0 * beta * se * (1.5 * Jn_I(I, p) - 0.5 * I * dJn_I(I, p))

    @njit(cache=False, error_model="numpy")
    def trace(tan_theta, delta, v, p, rtol, tw, out):
        """Trace the line ``(δ, v)`` to its wall tangency, with the sensitivities.

        Writes the ``out`` slots (``XI`` ... ``KIND``; ``NFEV`` is accumulated) and returns
        a status: ``ch.OK``, ``ch.DOES_NOT_RISE`` (``β >= β_max``, Eq. 25) or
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
        args = (tan_theta, beta, v, c0, ETA_SWITCH, p, dbeta_star(v, tan_theta, p),
                2.0 * Jn_H, 2.0 * Ir * dJn_I(I_H, p) * delta)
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
            # tangency in phase 1: the event f = 0 moves by -(∂f/∂p)/(∂f/∂w) (f = 0 there)
            w = w_end
            eta = 1.0 - w * w
            se = math.sqrt(eta)
            I = I_H / se
            f_w = -2.0 * w * _df_deta(eta, I, beta, tan_theta, p)
            f_d = args[7] - 2.0 * eta * se * Jn_I(I, p)
            f_v = (args[8] + 2.0 * eta * se * Jn_I(I, p) * args[6]
                   + 2.0 * beta * eta * Ir * dJn_I(I, p))
            w_d = -f_d / f_w
            w_v = -f_v / f_w
            d1 = tw.dydt
            rhs1(w, y, d1, *args)
            out[NFEV] += 1
            _finish(out, y[0], eta, y[1], y[2] + d1[0] * w_d, y[4] + d1[0] * w_v,
                    -2.0 * w * w_d, -2.0 * w * w_v, y[3] + d1[1] * w_d, ch.TANGENT_PHASE1)
            return ch.OK
        if st != 0:
            return ch.TRACE_FAILED
        # phase 2 from η = ETA_SWITCH (a fixed end: no event to move)
        for i in range(N_STATE):
            tw.y0[i] = y[i]
        tw.terminal[0] = 1 if c0 != 0.0 else 0
        st2, u_end, nfev2, _ = phase2.integrate(
            math.sqrt(ETA_SWITCH), 0.0, tw.y0, args, rtol * NORM, tw.atol, 0.0, math.inf,
            ch.MAX_STEPS, tw.direction, tw.terminal, ch.N_SUB, tw.ws2)
        out[NFEV] += nfev2
        y = tw.ws2.y
        if st2 == 0:
            nan = math.nan
            _finish(out, y[0], 0.0, y[1], -math.inf, nan, nan, nan, nan, ch.REACHED_SURFACE)
            out[G_DELTA] = -math.inf
            return ch.OK
        if st2 != 1:
            return ch.TRACE_FAILED
        # tangency in phase 2: the event u² f = 0 moves by -(∂f/∂p) / (∂f/∂u) (f = 0 there)
        u = u_end
        I = Ir * v / u
        Jn = Jn_I(I, p)
        dJ = dJn_I(I, p)
        fe_u = -2.0 * c0 / (u * u * u) + 2.0 * beta * (Jn - I * dJ)
        fe_d = args[7] / (u * u) - 2.0 * u * Jn
        fe_v = args[8] / (u * u) + 2.0 * u * Jn * args[6] + 2.0 * beta * Ir * dJ
        u_d = -fe_d / fe_u
        u_v = -fe_v / fe_u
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
def builtin_trace_tangency(tan_theta, delta, v, p, rtol, out):
    """:func:`make_tangency`'s ``trace`` for the built-in laws (allocates its workspaces)."""
    return _trace(tan_theta, delta, v, p, rtol, _workspaces(), out)
