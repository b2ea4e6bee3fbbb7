"""The wall-slip matching zone by nested shooting (de Ryck et al., Sect. 4.2.2).

Below the Bagnold zone, iso-velocity lines start on the axis at depth ``h > h_B``
and arrive tangent to a rough wall: ``α = π/2`` at ``x = a``, i.e. ``X = aH/h``.

Inner shooting (per depth): for given ``v = e^ψ = 1/sqrt(H)`` and ``z = ln(h/a)`` find
``β = B v`` such that the line's tangency abscissa is ``ξ_t = x_t/h = a/h = e^{-z}``.
The unknown is ``δ = β*(v) - β > 0`` (``δ -> 0`` as the tangency point rises to
the surface), so that ``c0 = F(0)/H = 2 Jn(I_H) δ`` (< 0) is free of cancellation.

Outer integration (Eq. 30 written for v): ``dv/dz = β(v, z) - v/2`` from the Bagnold
fixed point ``(z_B, v*)``.  With ``v`` rather than ψ the end of the flow is regular:
``ψ -> -∞`` at a finite depth is ``v -> 0`` with a finite slope (``B -> -∞`` while
``β = B v`` stays finite), so ``h_max`` is the root of an event, not the result of
cutting the march at a large ``H``.  Two more components accumulate the velocity and
the flux (lengths in units of a, ``C0 = I_ref sqrt(g cos θ)/d`` factored out):

* ``W(z) = ∫_{z_B}^z e^{3z'/2} v dz'``, so ``w(0, h) = C0 a^{3/2} (W(z_max) - W(z))``
  from ``dw/dh = φ(h) = -C0 sqrt(h) v`` (Eq. 29) and ``w(0, h_max) = 0``;
* ``Q(z) = ∫_{z_B}^z e^{7z'/2} A(z') v dz'``, with ``A = A_half/h²`` the scaled area
  between the surface, the wall and the line, so that the flux per unit width is
  ``q = (1/a) ∫ A_half |φ| dh`` (integration by parts of ``(1/2a) ∫ w dA``).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..integrate import make_solver
from . import characteristics as ch

#: Tolerance of the line traces relative to the outer tolerance (the outer
#: right-hand side must be smooth to well below the outer tolerance).
INNER_RTOL_FACTOR = 1e-3
#: Shooting: bracket growth and iteration limit.
GROW = 2.0
MAX_BRACKET = 200
MAX_SHOOT_ITER = 100
#: A shooting whose best line (δ = 0, reaching the surface) falls short of the wall by less
#: than this many trace tolerances (in ln ξ) is the start of the matching zone.
START_SLACK = 100.0
#: Secant steps tried from the previous root before falling back to bracketing.
SECANT_ITER = 6
#: Outer march: largest ln(h_max / h_B) considered.
Z_SPAN = 12.0
OUTER_MAX_STEPS = 10_000

SHOOT_FAILED = -20
NO_TANGENCY = -21
OUTER_FAILED = -22

Matching = namedtuple("Matching", "xi_t shoot shoot_many outer_rhs outer solve_rough")


def make_matching(K):
    """Build the matching-zone kernels on a :func:`characteristics.make_kernels` set."""
    beta_star = K.beta_star
    beta_max = K.beta_max
    trace_line = K.trace_line
    Jn_I = K.Jn_I
    I_ref = K.I_ref

    @njit(cache=False, error_model="numpy")
    def xi_t(delta, v, tan_theta, p, rtol, tw, out):
        """Tangency abscissa ``ξ_t = x_t/h`` of the line with ``β = β*(v) - δ``.

        ``out`` receives ``(ξ_t, η_t, area, nfev)``; returns a status.  ``δ = 0`` is the
        line that reaches the surface (its end is the limit of the tangency point).
        """
        bs = beta_star(v, tan_theta, p)
        beta = bs - delta
        c0 = 2.0 * Jn_I(I_ref(p) * v, p) * delta  # = μ(I_H) - tanθ - 2βJn(I_H), β = β* - δ
        st, kind, xi, eta, ell, area, nfev = trace_line(tan_theta, beta, v, c0, p, rtol,
                                                        ch.ETA_SWITCH, tw)
        out[3] += nfev
        if st != ch.OK:
            return st
        out[0] = xi
        out[1] = eta
        out[2] = area
        return ch.OK

    @njit(cache=False, error_model="numpy")
    def shoot(v, z, tan_theta, p, rtol, tw, guess, out):
        """Solve ``ξ_t(δ) = e^{-z}`` for δ.

        First secant steps from the previous root and slope (``guess = [δ, dg/dδ]``, updated),
        which converge in two or three traces along the march; if they leave the domain or
        stall, the bracketing solver :func:`shoot_bracket`.  ``out`` receives
        ``(ξ_t, η_t, area, nfev)`` at the root.  Returns ``(status, δ)``.
        """
        if guess[0] > 0.0 and guess[1] < 0.0:
            target = -z
            d_min = max(0.0, beta_star(v, tan_theta, p) - beta_max(v, tan_theta, p))
            d0 = guess[0]
            if d0 > d_min:
                st = xi_t(d0, v, tan_theta, p, rtol, tw, out)
                if st == ch.OK:
                    g0 = math.log(out[0]) - target
                    slope = guess[1]
                    for _ in range(SECANT_ITER):
                        if abs(g0) <= 0.1 * rtol:
                            guess[0] = d0
                            return ch.OK, d0
                        d1 = d0 - g0 / slope
                        if not d1 > d_min:
                            break
                        st = xi_t(d1, v, tan_theta, p, rtol, tw, out)
                        if st != ch.OK:
                            break
                        g1 = math.log(out[0]) - target
                        if g1 != g0:
                            new_slope = (g1 - g0) / (d1 - d0)
                            if new_slope < 0.0:
                                slope = new_slope
                        d0 = d1
                        g0 = g1
                    if abs(g0) <= 0.1 * rtol:
                        guess[0] = d0
                        guess[1] = slope
                        return ch.OK, d0
        return shoot_bracket(v, z, tan_theta, p, rtol, tw, guess, out)

    @njit(cache=False, error_model="numpy")
    def shoot_bracket(v, z, tan_theta, p, rtol, tw, guess, out):
        """Solve ``ξ_t(δ) = e^{-z}`` for δ by bracketing and Illinois regula falsi in ln ξ_t.

        ``guess`` holds the previous δ (the bracket grows from it) and receives the new
        root and the slope of the last bracket.
        """
        target = -z  # ln(a/h)
        bs = beta_star(v, tan_theta, p)
        bm = beta_max(v, tan_theta, p)
        d_min = max(0.0, bs - bm)  # β must stay below β_max
        # lower end: δ = d_min, or just above it when β_max < β* (ξ_t large there, g > 0;
        # a line too close to β_max may exhaust the step limit: back off tenfold)
        d_lo = d_min
        eps = 0.0 if d_min == 0.0 else 1e-12 * max(1.0, abs(bs))
        st = xi_t(d_lo + eps, v, tan_theta, p, rtol, tw, out)
        k = 0
        while st != ch.OK and k < 30:
            eps = 10.0 * eps if eps > 0.0 else 1e-12 * max(1.0, abs(bs))
            st = xi_t(d_lo + eps, v, tan_theta, p, rtol, tw, out)
            k += 1
        d_lo += eps
        if st != ch.OK:
            return SHOOT_FAILED, math.nan
        g_lo = math.log(out[0]) - target
        if g_lo <= 0.0:
            if d_lo == 0.0 and g_lo > -START_SLACK * rtol:
                # the start of the matching zone (tangency at the surface), to within the
                # trace tolerance: the line from this depth that reaches the surface ends at
                # the wall.  Near μ2 the march creeps along this boundary (β ≈ β* ≈ v/2), where
                # the traces' rtol-level noise can put a trial stage just outside it.
                return ch.OK, 0.0
            return NO_TANGENCY, math.nan
        # upper end: grow from the guess until ξ_t < target (g < 0)
        step = max(guess[0] - d_lo, 1e-6 * (1.0 + abs(bs)))
        d_hi = d_lo + step
        k = 0
        while True:
            st = xi_t(d_hi, v, tan_theta, p, rtol, tw, out)
            if st == ch.OK:
                g_hi = math.log(out[0]) - target
                if g_hi < 0.0:
                    break
                d_lo = d_hi
                g_lo = g_hi
            step *= GROW
            d_hi = d_lo + step
            k += 1
            if k > MAX_BRACKET:
                return SHOOT_FAILED, math.nan
        # Illinois regula falsi on g(δ) = ln ξ_t(δ) - ln(a/h), decreasing in δ
        side = 0
        d = d_hi
        for _ in range(MAX_SHOOT_ITER):
            d = (d_lo * g_hi - d_hi * g_lo) / (g_hi - g_lo)
            if not (d_lo < d < d_hi):
                d = 0.5 * (d_lo + d_hi)
            st = xi_t(d, v, tan_theta, p, rtol, tw, out)
            if st != ch.OK:
                return SHOOT_FAILED, math.nan
            g = math.log(out[0]) - target
            if abs(g) <= 0.1 * rtol or d_hi - d_lo <= 4e-16 * d_hi:
                guess[0] = d
                guess[1] = (g_hi - g_lo) / (d_hi - d_lo) if side != 0 else -1.0
                return ch.OK, d
            if g > 0.0:
                d_lo = d
                g_lo = g
                if side == 1:
                    g_hi *= 0.5
                side = 1
            else:
                d_hi = d
                g_hi = g
                if side == -1:
                    g_lo *= 0.5
                side = -1
        return SHOOT_FAILED, math.nan

    @njit(cache=False, error_model="numpy")
    def outer_rhs(z, y, dydt, tan_theta, p, rtol_in, tw, guess, out, counters):
        # state (v, W, Q); v is clamped at 0 for trial stages past h_max
        v = max(y[0], 0.0)
        if v == 0.0:
            v = 0.0
        out[3] = 0.0
        st, delta = shoot(v, z, tan_theta, p, rtol_in, tw, guess, out)
        counters[0] += out[3]
        counters[1] += 1
        if st != ch.OK:
            dydt[0] = math.nan
            dydt[1] = math.nan
            dydt[2] = math.nan
            counters[2] = st
            return
        beta = beta_star(v, tan_theta, p) - delta
        if delta == 0.0:
            # tangency at the surface: the Bagnold line of this v
            out[1] = 0.0
        A = out[2] + out[0] * out[1]  # ∫ ξ dη + ξ_t η_t: half area / h² (surface, wall, line)
        dydt[0] = beta - 0.5 * y[0]
        dydt[1] = math.exp(1.5 * z) * v
        dydt[2] = math.exp(3.5 * z) * A * v

    @njit(cache=False, error_model="numpy")
    def ev_vanish(z, y, tan_theta, p, rtol_in, tw, guess, out, counters):
        return y[0]

    outer = make_solver(outer_rhs, events=(ev_vanish,), inplace=True)

    @njit(cache=False, error_model="numpy")
    def solve_rough(tan_theta, p, rtol, dense):
        """The rough-wall solution in scaled variables.

        Returns ``(status, v*, z_B, xi_s, a_B, z_max, W_max, Q_max, n_outer, nfev, n_shoot,
        zs, ys, Qs)``: the Bagnold fixed point, ``z_B = ln(h_B/a)``, the Bagnold line's
        ``ξ_s`` and area, ``z_max = ln(h_max/a)``, the accumulated integrals at ``h_max``,
        work counters, and the outer trajectory with its dense-output coefficients (only
        when ``dense``).
        """
        tw = K.workspaces()
        empty_z = np.empty(0)
        empty_y = np.empty((0, 3))
        empty_q = np.empty((0, 3, 4))
        v0, st = K.v_star(tan_theta, p)
        if st != ch.OK:
            return (st, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                    0, 0, 0, empty_z, empty_y, empty_q)
        rtol_in = rtol * INNER_RTOL_FACTOR
        # β*(v*) rather than v*/2 (equal to rounding): the first shooting then traces the very
        # same line and finds δ = 0 exactly
        st, kind, xi_s, eta, ell, a_B, nfev0 = trace_line(tan_theta, beta_star(v0, tan_theta, p),
                                                          v0, 0.0, p,
                                                          rtol_in, ch.ETA_SWITCH, tw)
        if st != ch.OK or kind != ch.REACHED_SURFACE:
            return (ch.TRACE_FAILED, v0, math.nan, math.nan, math.nan, math.nan, math.nan,
                    math.nan, 0, nfev0, 0, empty_z, empty_y, empty_q)
        z_B = -math.log(xi_s)
        y0 = np.array([v0, 0.0, 0.0])
        atol = np.array([rtol * 1e-3 * v0, rtol * 1e-6, rtol * 1e-6])
        direction = np.array([-1.0])
        terminal = np.array([1], dtype=np.int64)
        ws = outer.workspace(3, 1, 1)
        guess = np.array([0.0, 0.0])
        out = np.zeros(4)
        counters = np.zeros(3)
        args = (tan_theta, p, rtol_in, tw, guess, out, counters)
        if dense:
            so, z_end, nf, n_outer, zs, ys, Qs = outer.integrate_dense(
                z_B, z_B + Z_SPAN, y0, args, rtol, atol, 0.0, math.inf, OUTER_MAX_STEPS,
                direction, terminal, 1, ws)
        else:
            so, z_end, nf, n_outer = outer.integrate(
                z_B, z_B + Z_SPAN, y0, args, rtol, atol, 0.0, math.inf, OUTER_MAX_STEPS,
                direction, terminal, 1, ws)
            zs = empty_z
            ys = empty_y
            Qs = empty_q
        nfev = nfev0 + int(counters[0])
        if so != 1:
            st = OUTER_FAILED if counters[2] == 0 else int(counters[2])
            return (st, v0, z_B, xi_s, a_B, math.nan, math.nan, math.nan, n_outer, nfev,
                    int(counters[1]), zs, ys, Qs)
        return (ch.OK, v0, z_B, xi_s, a_B, z_end, ws.y[1], ws.y[2], n_outer, nfev,
                int(counters[1]), zs, ys, Qs)

    @njit(cache=False, error_model="numpy")
    def shoot_many(tan_theta, p, rtol, vs, zs, delta_out, eta_out, status_out):
        """Shoot at each ``(v, z)``: δ and the tangency depth ``η_t = y_t/h`` (for profiles).

        ``status_out[i]`` is ``ch.OK``, ``NO_TANGENCY`` (no iso-line from this depth is
        tangent to the wall) or ``SHOOT_FAILED``; δ and η_t are NaN unless ``ch.OK``.
        """
        tw = K.workspaces()
        guess = np.array([0.0, 0.0])
        out = np.zeros(4)
        for i in range(vs.shape[0]):
            st, d = shoot(max(vs[i], 0.0), zs[i], tan_theta, p, rtol, tw, guess, out)
            status_out[i] = st
            delta_out[i] = d if st == ch.OK else math.nan
            eta_out[i] = (out[1] if d > 0.0 else 0.0) if st == ch.OK else math.nan

    return Matching(xi_t, shoot, shoot_many, outer_rhs, outer, solve_rough)


BUILTIN = make_matching(ch.BUILTIN)
_solve_rough = BUILTIN.solve_rough


@njit(cache=True, error_model="numpy")
def builtin_solve_rough(tan_theta, p, rtol, dense):
    return _solve_rough(tan_theta, p, rtol, dense)


_shoot_many = BUILTIN.shoot_many


@njit(cache=True, error_model="numpy")
def builtin_shoot_many(tan_theta, p, rtol, vs, zs, delta_out, eta_out, status_out):
    _shoot_many(tan_theta, p, rtol, vs, zs, delta_out, eta_out, status_out)


_xi_t = BUILTIN.xi_t
_workspaces = ch.BUILTIN.workspaces


@njit(cache=True, error_model="numpy")
def builtin_xi_t(delta, v, tan_theta, p, rtol):
    """Tangency point of the line with β = β*(v) - δ: ``(status, ξ_t, η_t, area, nfev)``."""
    tw = _workspaces()
    out = np.zeros(4)
    st = _xi_t(delta, v, tan_theta, p, rtol, tw, out)
    return st, out[0], out[1], out[2], out[3]
