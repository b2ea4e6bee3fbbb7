"""Compiled kernels of the μ(I) characteristic method (de Ryck et al., Sect. 4.1).

Everything here is dimensionless and works on plain floats and arrays.  The
kernels are built by :func:`make_kernels` from compiled law functions of the
inertial number (see :mod:`granflow_fast.rheology`), because numba cannot cache
a kernel that receives a function as an argument.  The built-in laws share one
instance, :data:`BUILTIN`, whose entry points are wrapped in module-level cached
functions at the bottom of this file.

Variables
---------
An iso-velocity line starts on the axis at ``(X, Y) = (0, H)`` with ``α = 0``.
Lengths are divided by ``H`` (``ξ = X/H = x/h``, ``η = Y/H = y/h``), and the
line is labelled by

* ``v = 1/sqrt(H) = e^ψ`` (Eqs. 29–30), so that the axis inertial number is
  ``I_H = I_ref v`` and the local one ``I = I_ref v / sqrt(η)``;
* ``β = B v`` instead of ``B`` (Eq. 21).

In these variables Eqs. 22–24 read

.. math::

    dξ/ds = μ η \\cos α,\\quad dη/ds = -μ η \\sin α,\\quad
    dα/ds = \\tan θ - μ \\cos α - β I_{ref} \\sqrt{η}\\, μ'(I) + \\tfrac12 I μ'(I) \\cos α,

and the first integral (Eq. 26) ``F/H = c0 + η tan θ + 2 β η^{3/2} Jn(I)`` with
``c0 = F(0)/H = μ(I_H) - tan θ - 2 β Jn(I_H)``.  Everything stays finite in the
deep limit ``H -> ∞`` (``v -> 0``, ``B -> -∞`` at fixed β) that ends the matching
zone (Sect. 4.2.2); with ``B`` and ``H`` the terms would cancel.

The trace has two phases (see ``docs/stability.md``):

1. Eqs. 22–24 in the parameter ``s`` from the axis until ``α = π/2`` (wall
   tangency) or ``η = eta_switch``.  Near the start the first integral is
   singular (``dY/ds = 0``) but Eqs. 22–24 are regular.
2. Below ``η = eta_switch``, the first integral replaces the α-equation, with
   ``u = sqrt(η)`` as the independent variable:
   ``dξ/du = -2u f / sqrt(g² - f²)``, ``f = F/(Hη)``... (see ``rhs2``).  Integrating
   Eq. 24 forward instead amplifies an error δ in the first integral like
   ``δ / Y`` and turns the line back at ``Y ~ δ / μ(0)``; the first integral has
   no such instability and reaches the surface exactly.

A line that reaches the free surface has ``β = β*`` and ``c0 = 0`` exactly, which
removes the cancellation between the terms of Eq. 26 as printed.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .._numerics.roots import CONVERGED, make_brentq
from ..integrate import make_solver
from ..rheology import (builtin_d2mu_I, builtin_dJn_I, builtin_dmu_I, builtin_I_ref,
                        builtin_Jn_dJn_I, builtin_Jn_I, builtin_law_all, builtin_mu_I,
                        builtin_mu_surface)

HALF_PI = 0.5 * math.pi

#: Phase-1 / phase-2 switch depth, as a fraction of the start depth H.
ETA_SWITCH = 0.5
#: Event sub-sampling per step (events here are monotone along the trace).
N_SUB = 2
#: Step limit of one trace.
MAX_STEPS = 100_000
#: Bound of the phase-1 parameter s (the events stop the trace long before).
S_MAX = 1e12
#: Absolute tolerance of the traces relative to rtol (states are O(1) after scaling by H).
ATOL_FACTOR = 1e-3
#: ... and of ζ = 1 - η and α in phase 1, which must be resolved relative to themselves,
#: floored because the rounding noise of Eq. 24 near the start is ~1e-17 per unit s.
ATOL_SMALL = 1e-10
ATOL_FLOOR = 1e-16

# Trace outcomes ("kind")
REACHED_SURFACE = 0
TANGENT_PHASE1 = 1
TANGENT_PHASE2 = 2

# Kernel status codes
OK = 0
NO_STEADY_FLOW = 1
ROOT_FAILED = -10
TRACE_FAILED = -11
#: β >= β_max: dα/ds <= 0 at the start, the line bends down (Eq. 25)
DOES_NOT_RISE = -12

N1 = 5  # phase-1 state: xi, zeta = 1 - eta, alpha, ell, area
N2 = 3  # phase-2 state: xi, ell, area

#: Preallocated arrays of one trace: the two integrator workspaces and their inputs.
TraceWork = namedtuple("TraceWork", "ws1 ws2 y0_1 atol_1 dir_1 term_1 y0_2 atol_2 dir_2 term_2")

Kernels = namedtuple(
    "Kernels",
    "mu_I dmu_I d2mu_I Jn_I dJn_I Jn_dJn_I law_all mu_surface I_ref beta_star dbeta_star beta_max B_star B_max "
    "I_eq v_star H_star f_over_eta rhs_char trace_line trace_line_dense solve_noslip phase1 "
    "phase2 workspaces",
)


def make_kernels(mu_I, dmu_I, d2mu_I, Jn_I, dJn_I, Jn_dJn_I, law_all, mu_surface, I_ref):
    """Build the compiled kernels for one family of laws.

    Parameters
    ----------
    mu_I, dmu_I, d2mu_I, Jn_I, dJn_I : njit functions ``(I, p) -> float``
        ``μ(I)``, ``dμ/dI``, ``d²μ/dI²``, ``Jn = J(Y)/Y^{3/2}`` at ``Y = (I_ref/I)²`` and
        ``dJn/dI``.  The second derivatives serve only the sensitivities of the
        rough-wall shooting (:mod:`.tangency`).
    Jn_dJn_I : njit function ``(I, p) -> (float, float)``
        ``(Jn, dJn/dI)`` together (the built-in laws share their logarithm).
    law_all : njit function ``(I, p) -> (μ, μ', μ'', Jn, Jn')``
        All five together (the built-in laws share their divisions).
    mu_surface : njit function ``(p) -> float``
        ``μ(I -> ∞)``, possibly ``inf``.
    I_ref : njit function ``(p) -> float``
        The scaling constant of Sect. 4.1.
    """

    # ----------------------------------------------------------------- scalars
    @njit(cache=False, error_model="numpy")
    def beta_star(v, tan_theta, p):
        """β* = v B*: the line from depth ``H = 1/v²`` reaches the surface (corrected Eq. 28)."""
        I_H = I_ref(p) * v
        return (mu_I(I_H, p) - tan_theta) / (2.0 * Jn_I(I_H, p))

    @njit(cache=False, error_model="numpy")
    def dbeta_star(v, tan_theta, p):
        """``dβ*/dv = I_ref (μ'(I_H) - 2 β* Jn'(I_H)) / (2 Jn(I_H))``, ``I_H = I_ref v``."""
        Ir = I_ref(p)
        I_H = Ir * v
        Jn = Jn_I(I_H, p)
        bs = (mu_I(I_H, p) - tan_theta) / (2.0 * Jn)
        return Ir * (dmu_I(I_H, p) - 2.0 * bs * dJn_I(I_H, p)) / (2.0 * Jn)

    @njit(cache=False, error_model="numpy")
    def beta_max(v, tan_theta, p):
        """β_max = v B_max: ``dα/ds > 0`` at the start iff β < β_max (corrected Eq. 25)."""
        Ir = I_ref(p)
        I_H = Ir * v
        d = dmu_I(I_H, p)
        return (tan_theta - mu_I(I_H, p) + 0.5 * I_H * d) / (Ir * d)

    @njit(cache=False, error_model="numpy")
    def B_star(H, tan_theta, p):
        """``B*(H) = H² (tan θ - μ(H)) / ∫_0^H Y I μ'(I) dY`` (Eq. 28 with the factor I)."""
        v = 1.0 / math.sqrt(H)
        return beta_star(v, tan_theta, p) / v

    @njit(cache=False, error_model="numpy")
    def B_max(H, tan_theta, p):
        """``B_max(H) = 1/2 + (tan θ - μ) / (I μ'(I))`` at ``I = I_ref/sqrt(H)`` (Eq. 25 with I)."""
        I = I_ref(p) / math.sqrt(H)
        return 0.5 + (tan_theta - mu_I(I, p)) / (I * dmu_I(I, p))

    @njit(cache=False, error_model="numpy")
    def _mu_minus(I, args):
        return mu_I(I, args[1]) - args[0]

    brent_mu = make_brentq(_mu_minus)

    @njit(cache=False, error_model="numpy")
    def I_eq(tan_theta, p):
        """``I_e`` with ``μ(I_e) = tan θ`` (Eq. 34).  Returns (I_e, status)."""
        if not (mu_I(0.0, p) < tan_theta < mu_surface(p)):
            return math.nan, NO_STEADY_FLOW
        hi = I_ref(p)
        k = 0
        while mu_I(hi, p) <= tan_theta:
            hi *= 4.0
            k += 1
            if k > 600:
                return math.nan, NO_STEADY_FLOW
        I, st, _ = brent_mu(0.0, hi, (tan_theta, p), 0.0, 4e-16)
        if st != CONVERGED:
            return math.nan, ROOT_FAILED
        return I, OK

    @njit(cache=False, error_model="numpy")
    def _fixed_point(I, args):
        # β*(v) = v/2  <=>  μ(I_H) - tanθ - Jn(I_H) I_H / I_ref = 0
        p = args[1]
        return mu_I(I, p) - args[0] - Jn_I(I, p) * I / I_ref(p)

    brent_fp = make_brentq(_fixed_point)

    @njit(cache=False, error_model="numpy")
    def v_star(tan_theta, p):
        """The fixed point of Eq. 30 as ``v* = e^{ψ*} = 1/sqrt(H*)``.  Returns (v*, status).

        The axis inertial number ``I_H = I_ref v*`` lies in ``(0, I_e)``: ``μ(I_H) < tan θ``
        since J < 0.
        """
        I_e, st = I_eq(tan_theta, p)
        if st != OK:
            return math.nan, st
        I, st, _ = brent_fp(0.0, I_e, (tan_theta, p), 0.0, 4e-16)
        if st != CONVERGED:
            return math.nan, ROOT_FAILED
        return I / I_ref(p), OK

    @njit(cache=False, error_model="numpy")
    def H_star(tan_theta, p):
        """``H*`` with ``B*(H*) = 1/2``.  Returns (H*, status)."""
        v, st = v_star(tan_theta, p)
        if st != OK:
            return math.nan, st
        return 1.0 / (v * v), OK

    # ---------------------------------------------------------- phase 1 (Eqs 22–24)
    @njit(cache=False, error_model="numpy")
    def rhs1(s, y, dydt, tan_theta, beta, v, c0, eta_switch, p):
        # state (ξ, ζ = 1 - η, α, ℓ, area): ζ rather than η keeps the small depth change near
        # the start to full relative precision (matters when β -> β_max, where the line runs
        # nearly horizontally for a long way)
        eta = 1.0 - y[1]
        se = math.sqrt(eta)
        Ir = I_ref(p)
        I = Ir * v / se
        m = mu_I(I, p)
        d = dmu_I(I, p)
        ca = math.cos(y[2])
        sa = math.sin(y[2])
        dydt[0] = ca * m * eta                                               # Eq. 22 / H
        dydt[1] = sa * m * eta                                               # -Eq. 23 / H
        dydt[2] = tan_theta - m * ca - beta * Ir * se * d + 0.5 * I * d * ca  # Eq. 24
        dydt[3] = m * eta                                                    # arc length / H
        dydt[4] = y[0] * sa * m * eta                                        # ∫ ξ dη

    @njit(cache=False, error_model="numpy")
    def ev_tangent(s, y, tan_theta, beta, v, c0, eta_switch, p):
        return y[2] - HALF_PI

    @njit(cache=False, error_model="numpy")
    def ev_switch(s, y, tan_theta, beta, v, c0, eta_switch, p):
        return (1.0 - y[1]) - eta_switch

    phase1 = make_solver(rhs1, events=(ev_tangent, ev_switch), inplace=True)

    # ------------------------------------------------- phase 2 (Eqs 26–27, u = √η)
    @njit(cache=False, error_model="numpy")
    def f_over_eta(eta, tan_theta, beta, v, c0, p):
        """``F / (H η)`` from Eq. 26 in the cancellation-free form (η > 0)."""
        se = math.sqrt(eta)
        I = I_ref(p) * v / se
        return c0 / eta + tan_theta + 2.0 * beta * se * Jn_I(I, p)

    @njit(cache=False, error_model="numpy")
    def rhs2(u, y, dydt, tan_theta, beta, v, c0, eta_switch, p):
        if u == 0.0:
            # every derivative carries a factor u; f/G has a finite limit
            dydt[0] = 0.0
            dydt[1] = 0.0
            dydt[2] = 0.0
            return
        eta = u * u
        fe = f_over_eta(eta, tan_theta, beta, v, c0, p)
        ge = mu_I(I_ref(p) * v / u, p)
        Ge = math.sqrt((ge - fe) * (ge + fe))
        dydt[0] = -2.0 * u * fe / Ge
        dydt[1] = -2.0 * u * ge / Ge
        dydt[2] = -2.0 * u * y[0]

    @njit(cache=False, error_model="numpy")
    def ev_f(u, y, tan_theta, beta, v, c0, eta_switch, p):
        if u == 0.0:
            return c0
        return u * u * f_over_eta(u * u, tan_theta, beta, v, c0, p)

    phase2 = make_solver(rhs2, events=(ev_f,), inplace=True)

    @njit(cache=False, error_model="numpy")
    def workspaces():
        return TraceWork(phase1.workspace(N1, 2, 1), phase2.workspace(N2, 1, 1),
                         np.zeros(N1), np.zeros(N1), np.array([1.0, -1.0]),
                         np.array([1, 1], dtype=np.int64),
                         np.zeros(N2), np.zeros(N2), np.zeros(1), np.zeros(1, dtype=np.int64))

    @njit(cache=False, error_model="numpy")
    def _prepare_phase1(rtol, tw):
        tw.y0_1[:] = 0.0
        tw.atol_1[:] = rtol * ATOL_FACTOR
        tw.atol_1[1] = max(rtol * ATOL_SMALL, ATOL_FLOOR)
        tw.atol_1[2] = max(rtol * ATOL_SMALL, ATOL_FLOOR)

    @njit(cache=False, error_model="numpy")
    def _prepare_phase2(y1, c0, rtol, tw):
        """Phase-2 start from the phase-1 end state; returns u at the switch."""
        y20 = tw.y0_2
        y20[0] = y1[0]
        y20[1] = y1[3]
        y20[2] = y1[4]
        tw.atol_2[:] = rtol * ATOL_FACTOR
        tw.term_2[0] = 1 if c0 != 0.0 else 0
        return math.sqrt(1.0 - y1[1])

    @njit(cache=False, error_model="numpy")
    def trace_line(tan_theta, beta, v, c0, p, rtol, eta_switch, tw):
        """Trace one iso-velocity line from the axis.

        Parameters are ``β = B v``, ``v = 1/sqrt(H)`` and ``c0 = F(0)/H`` (0 exactly for a
        line that reaches the surface, ``β = β*``).

        Returns ``(status, kind, xi, eta, ell, area, nfev)`` where ``xi = x/h`` and
        ``eta = y/h`` at the end (the surface or the wall-tangency point), ``ell`` the
        arc length / h and ``area = ∫ ξ dη`` from the end up to the start depth.
        ``kind`` is REACHED_SURFACE, TANGENT_PHASE1 or TANGENT_PHASE2.
        """
        if not beta < beta_max(v, tan_theta, p):
            return DOES_NOT_RISE, -1, math.nan, math.nan, math.nan, math.nan, 0
        _prepare_phase1(rtol, tw)
        args = (tan_theta, beta, v, c0, eta_switch, p)
        st, s_end, nfev1, _ = phase1.integrate(
            0.0, S_MAX, tw.y0_1, args, rtol, tw.atol_1, 0.0, math.inf, MAX_STEPS,
            tw.dir_1, tw.term_1, N_SUB, tw.ws1)
        if st != 1:
            return TRACE_FAILED, -1, math.nan, math.nan, math.nan, math.nan, nfev1
        y1 = tw.ws1.y
        if tw.ws1.info_i[4] == 0:  # INFO_EVENT: the tangency event stopped phase 1
            return OK, TANGENT_PHASE1, y1[0], 1.0 - y1[1], y1[3], y1[4], nfev1
        u_sw = _prepare_phase2(y1, c0, rtol, tw)
        st2, u_end, nfev2, _ = phase2.integrate(
            u_sw, 0.0, tw.y0_2, args, rtol, tw.atol_2, 0.0, math.inf, MAX_STEPS,
            tw.dir_2, tw.term_2, N_SUB, tw.ws2)
        y2 = tw.ws2.y
        if st2 == 0:
            return OK, REACHED_SURFACE, y2[0], 0.0, y2[1], y2[2], nfev1 + nfev2
        if st2 == 1:
            return OK, TANGENT_PHASE2, y2[0], u_end * u_end, y2[1], y2[2], nfev1 + nfev2
        return TRACE_FAILED, -1, math.nan, math.nan, math.nan, math.nan, nfev1 + nfev2

    @njit(cache=False, error_model="numpy")
    def trace_line_dense(tan_theta, beta, v, c0, p, rtol, eta_switch, tw):
        """As :func:`trace_line`, keeping both phases' trajectories (for plots).

        Returns ``(status, kind, ts1, ys1, Qs1, us2, ys2, Qs2)``: phase 1 in ``s`` with
        state ``(ξ, ζ, α, ℓ, area)``, phase 2 in ``u = sqrt(η)`` with ``(ξ, ℓ, area)``
        (empty when phase 1 ended at a tangency).
        """
        e1 = np.empty(0)
        e2 = np.empty((0, N2))
        e3 = np.empty((0, N2, 4))
        if not beta < beta_max(v, tan_theta, p):
            return DOES_NOT_RISE, -1, e1, np.empty((0, N1)), np.empty((0, N1, 4)), e1, e2, e3
        _prepare_phase1(rtol, tw)
        args = (tan_theta, beta, v, c0, eta_switch, p)
        st, s_end, nfev1, _, ts1, ys1, Qs1 = phase1.integrate_dense(
            0.0, S_MAX, tw.y0_1, args, rtol, tw.atol_1, 0.0, math.inf, MAX_STEPS,
            tw.dir_1, tw.term_1, N_SUB, tw.ws1)
        if st != 1:
            return TRACE_FAILED, -1, ts1, ys1, Qs1, e1, e2, e3
        if tw.ws1.info_i[4] == 0:
            return OK, TANGENT_PHASE1, ts1, ys1, Qs1, e1, e2, e3
        u_sw = _prepare_phase2(tw.ws1.y, c0, rtol, tw)
        st2, u_end, nfev2, _, us2, ys2, Qs2 = phase2.integrate_dense(
            u_sw, 0.0, tw.y0_2, args, rtol, tw.atol_2, 0.0, math.inf, MAX_STEPS,
            tw.dir_2, tw.term_2, N_SUB, tw.ws2)
        if st2 == 0:
            return OK, REACHED_SURFACE, ts1, ys1, Qs1, us2, ys2, Qs2
        if st2 == 1:
            return OK, TANGENT_PHASE2, ts1, ys1, Qs1, us2, ys2, Qs2
        return TRACE_FAILED, -1, ts1, ys1, Qs1, us2, ys2, Qs2

    # inline: its one compiled caller is builtin_solve_noslip; a separate function would be
    # finalised on its own and re-optimised whole inside that caller (bench_compile)
    @njit(cache=False, error_model="numpy", inline="always")
    def solve_noslip(tan_theta, p, rtol, tw):
        """The no-slip Bagnold zone (Sect. 4.2.1) in scaled variables.

        Returns ``(status, H*, B_max(H*), xi_s, ell, area, nfev)``: the fixed point, the
        Bagnold line's surface abscissa ``X_s / H* = a / h_B``, its half arc length / h and
        the area ``∫ ξ dη`` under it.
        """
        v, st = v_star(tan_theta, p)
        if st != OK:
            return st, math.nan, math.nan, math.nan, math.nan, math.nan, 0
        H = 1.0 / (v * v)
        Bm = beta_max(v, tan_theta, p) / v
        # B = 1/2 = B*(H*) to rounding, so F(0) = 0: c0 = 0 exactly
        st, kind, xi, eta, ell, area, nfev = trace_line(tan_theta, 0.5 * v, v, 0.0, p, rtol,
                                                        ETA_SWITCH, tw)
        if st != OK or kind != REACHED_SURFACE:
            return TRACE_FAILED, H, Bm, math.nan, math.nan, math.nan, nfev
        return OK, H, Bm, xi, ell, area, nfev

    return Kernels(mu_I, dmu_I, d2mu_I, Jn_I, dJn_I, Jn_dJn_I, law_all, mu_surface, I_ref, beta_star, dbeta_star,
                   beta_max, B_star, B_max, I_eq, v_star, H_star, f_over_eta, rhs1, trace_line,
                   trace_line_dense, solve_noslip, phase1, phase2, workspaces)


BUILTIN = make_kernels(builtin_mu_I, builtin_dmu_I, builtin_d2mu_I, builtin_Jn_I,
                       builtin_dJn_I, builtin_Jn_dJn_I, builtin_law_all, builtin_mu_surface,
                       builtin_I_ref)

_B_star = BUILTIN.B_star
_B_max = BUILTIN.B_max
_H_star = BUILTIN.H_star
_trace_line = BUILTIN.trace_line
_solve_noslip = BUILTIN.solve_noslip
_trace_line_dense = BUILTIN.trace_line_dense
_workspaces = BUILTIN.workspaces


# Module-level cached entry points for the built-in laws -------------------------
# (The (B, H) forms convert to (β, v) = (B/sqrt(H), 1/sqrt(H)); c0 = F(0)/H is the same.)

@njit(cache=True, error_model="numpy")
def builtin_B_star(H, tan_theta, p):
    return _B_star(H, tan_theta, p)


@njit(cache=True, error_model="numpy")
def builtin_B_max(H, tan_theta, p):
    return _B_max(H, tan_theta, p)


@njit(cache=True, error_model="numpy")
def builtin_H_star(tan_theta, p):
    return _H_star(tan_theta, p)


@njit(cache=True, error_model="numpy")
def builtin_trace_line(tan_theta, B, H, c0, p, rtol, eta_switch):
    v = 1.0 / math.sqrt(H)
    return _trace_line(tan_theta, B * v, v, c0, p, rtol, eta_switch, _workspaces())


@njit(cache=True, error_model="numpy")
def builtin_trace_line_dense(tan_theta, B, H, c0, p, rtol, eta_switch):
    v = 1.0 / math.sqrt(H)
    return _trace_line_dense(tan_theta, B * v, v, c0, p, rtol, eta_switch, _workspaces())


@njit(cache=True, error_model="numpy")
def builtin_solve_noslip(tan_theta, p, rtol):
    return _solve_noslip(tan_theta, p, rtol, _workspaces())


@njit(cache=True, error_model="numpy")
def builtin_phase_curve(tan_theta, p, psi, B_star_out, B_max_out):
    """B*(H) and B_max(H) at ``H = exp(-2 ψ)`` for each ψ (Eq. 30, Fig. 4)."""
    for i in range(psi.shape[0]):
        H = math.exp(-2.0 * psi[i])
        B_star_out[i] = _B_star(H, tan_theta, p)
        B_max_out[i] = _B_max(H, tan_theta, p)


@njit(cache=True, error_model="numpy")
def builtin_trace_line_dense_bv(tan_theta, beta, v, c0, p, rtol, eta_switch):
    """:func:`trace_line_dense` in the (β, v) variables, for the built-in laws."""
    return _trace_line_dense(tan_theta, beta, v, c0, p, rtol, eta_switch, _workspaces())


_f_over_eta = BUILTIN.f_over_eta


@njit(cache=True, error_model="numpy")
def builtin_f_over_eta(eta, tan_theta, beta, v, c0, p):
    """``F/(Hη)`` of Eq. 26 (cancellation-free form) for the built-in laws."""
    return _f_over_eta(eta, tan_theta, beta, v, c0, p)


_beta_star = BUILTIN.beta_star


@njit(cache=True, error_model="numpy")
def builtin_beta_star(v, tan_theta, p):
    """β* = v B*(1/v²) for the built-in laws."""
    return _beta_star(v, tan_theta, p)
