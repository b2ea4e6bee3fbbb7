"""The wall-slip matching zone: Newton shooting inside a march in depth (Sect. 4.2.2).

Below the Bagnold zone, iso-velocity lines start on the axis at depth ``h > h_B`` and
arrive tangent to a rough wall: ``α = π/2`` at ``x = a``, i.e. ``ξ_t = x_t/h = a/h``.

Inner shooting (per depth).  For given ``v = e^ψ = 1/sqrt(H)`` and ``z = ln(h/a)`` find
``δ = β*(v) - β > 0`` (``β = B v``) with the residual

.. math::  r(δ) = \\ln ξ_t(δ, v) + z = 0 .

``r`` decreases with δ, from ``ln ξ_s(v) + z`` at ``δ = 0`` (the line that reaches the
surface) to ``-∞``.  :func:`make_matching`'s ``shoot`` runs a safeguarded Newton
iteration on it with ``∂r/∂δ`` from the variational equations of the line
(:mod:`.tangency`), from a predictor: the quadratic model of δ(z, v) at the last root,
whose gradient is the implicit-function theorem's ``∇δ = -(1, ∂ln ξ_t/∂v) / (∂ln ξ_t/∂δ)``
and whose Hessian is built by symmetric rank-one updates from the gradients of successive
roots.  The iteration stops when the error left after one more Newton correction,
``|r''| r² / (2 r'²)``, is below the traces' own accuracy; that correction is applied to
δ and, to first order, to the tangency depth and the area, without another trace.  A
bracketing Illinois iteration is the fallback (counted).

Outer march (Eq. 30 written for v).  From the Bagnold fixed point ``(z_B, v*)``:

* part A, in z: ``dψ/dz = (β - v/2)/v`` (Eq. 30, ``ψ = ln v``) with
  ``β = β*(v) - δ(v, z)``, until a terminal event ``v = v_sw`` where the end of the flow is
  close at the current slope;
* part B, in ``s = sqrt(v)`` from ``sqrt(v_sw)`` down to 0 exactly:
  ``dz/ds = 2s/(β - v/2)``.  ``h_max`` (``ψ -> -∞``) is the end of the interval, a regular
  point: no trial stage goes past it.  (In v itself the march would have a ``v³ ln v``
  term, from ``Jn`` at small I, and lose smoothness at the end.)

Both carry ``W(z) = ∫ e^{3z'/2} v dz'`` and ``Q(z) = ∫ e^{7z'/2} A v dz'`` (lengths in
units of a, ``C0 = I_ref sqrt(g cos θ)/d`` factored out), so that
``w(0, h) = C0 a^{3/2} (W(z_max) - W(z))`` (Eq. 29, ``w(0, h_max) = 0``) and
``q = (1/a) ∫ A_half |φ| dh``, and the wall depth of the line ``Y_w = e^z η_t = y_t/a``
(left out of the error norm; its derivative follows from the implicit-function theorem).
The profiles are the march's accepted steps and their dense output.

A Coulomb wall with ``μs < μ_w < μ(I -> ∞)``: along the march the lines' wall ends switch
from ``α_w < π/2`` to the tangency, where ``μ(I) = μ_w`` at the end; ``Y_w`` has a kink
there, after a square-root-like rise (docs/paper-notes.md §10).  The switch is a terminal
event of the march (part A or B; the event function, ``μ(I) - μ_w`` at the tangency the
line would reach past its end, is linear on both sides of the switch, see
``_wall_end_mu``), the march is rerun from the last step before it to just past it (no step
straddles it) and ``Y_w`` restarts from that line's own ``η_t``; the profile rows before it
take their wall depths from shootings (at the step ends the march's own, see
``_at_switch``).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..integrate import make_solver
from . import characteristics as ch
from . import tangency as tg

#: Tolerance of the line traces relative to the outer tolerance.
INNER_RTOL_FACTOR = 0.1
#: Newton: iterations before the fallback, and the acceptance: the error left after the
#: final correction must be below ACCEPT times the trace tolerance.
NEWTON_MAX = 8
ACCEPT = 0.1
#: Safety factor on the curvature remembered from earlier shootings.
CURVATURE_SAFETY = 4.0
#: The predictor's SR1 update is skipped over steps in (z, v) shorter than this, relative
#: (see _remember).
SR1_MIN_STEP = 1e-6
#: Fallback bracketing: growth of the bracket and iteration limits.
GROW = 2.0
MAX_BRACKET = 200
MAX_SHOOT_ITER = 100
#: The line that reaches the surface (δ = 0) falls short of the wall by less than this many
#: trace tolerances (in ln ξ): the start of the matching zone.
START_SLACK = 100.0
#: Outer march: largest ln(h_max / h_B) considered, and step limit of each part.
Z_SPAN = 12.0
OUTER_MAX_STEPS = 10_000
#: Part A ends at v = v_sw once v = 0 is within SWITCH_REACH (in z) at the current slope;
#: the first v_sw is SWITCH_FIRST v*, later ones at most SWITCH_SHRINK times the last.
SWITCH_REACH = 0.5
SWITCH_FIRST = 0.5
SWITCH_SHRINK = 0.25
MAX_SWITCHES = 200
#: The march is restarted this far (in z, or relatively in s) past the switch point of the
#: lines' wall ends, so that the restart's root is surely a tangent one: at the switch
#: point itself the root may fall on either side, and dY_w/dz jumps there.  (Y_w is reset
#: from the restart's root, and ψ, W, Q are C¹ across the switch.)
SWITCH_PAST = 1e-6
#: atol of z (part B) relative to rtol: the relative error of h_max.
ATOL_Z = 0.1
#: atol of ψ = ln v (part A) relative to rtol (relative accuracy of v), and of W and Q
#: relative to rtol times their natural scales v* e^{3 z_B/2} and v* A_B e^{7 z_B/2}.
ATOL_PSI = 1.0
ATOL_WQ = 1e-2
#: First step of part A at the fixed point, where dv/dz = 0: v* - v ~ x²/ln(1/x)
#: (x = z - z_B), see :func:`make_matching`.
FIRST_STEP_PROBE = 1e-3
FIRST_STEP_FACTOR = 1.0
#: Dense samples per accepted step in the profiles (plus the step's end).
PROFILE_SUB = 4
#: Profile rows before a Coulomb wall's switch point: a step's inner rows are blended from
#: its ends' shot wall depths where the correction changes by at most this many rtol Y_w
#: over the step, and shot themselves otherwise (see _at_switch).
WALL_BLEND = 100.0

# Slots of the settings array ``cfg`` of solve_rough (DEFAULT_CFG holds the constants above;
# tests and benchmarks may change them, e.g. to force a failure).
G_ACCEPT = 0
G_CURVATURE = 1
G_REACH = 2
G_FIRST = 3
G_SHRINK = 4
G_ATOL_Z = 5
G_ATOL_PSI = 6
G_ATOL_WQ = 7
G_FIRST_STEP = 8
G_NEWTON_MAX = 9
G_OUTER_MAX_STEPS = 10
G_MU_W = 11          # the wall's friction μ_w (Sect. 4.2.2); inf: the rough wall
N_CFG = 12

#: The march reaches ln(h/h_B) = Z_SPAN with v > 0: the flowing zone is deeper than the span
#: of the march (a very weak Coulomb wall: h_max/W ~ (tan θ - μs)/μ_w, paper-notes §10).
NO_FINITE_DEPTH = 2
SHOOT_FAILED = -20
NO_TANGENCY = -21
OUTER_FAILED = -22
#: The invariant checked before returning: the wall depth of the last line, from the march
#: (Y_w, integrated from its implicit-function derivative outside the error control; for a
#: Coulomb wall whose lines' ends switch to the tangency, from the switch point on) and
#: from its shooting, agree to WALL_DEPTH_CHECK + 10 rtol relatively (measured 1e-7 ...
#: 2e-3 for rtol 1e-10 ... 1e-3; 3e-9 ... 5.5e-7 on the Coulomb table at the defaults).
WALL_DEPTH_MISMATCH = -23
WALL_DEPTH_CHECK = 1e-5
#: A weak Coulomb wall (start regime (b)) where no line from h_B ends on the wall where the
#: wall holds it: the construction has no start (docs/paper-notes.md §10).
NO_START = -24

# Slots of the shooting result `res`.
R_DELTA = 0
R_AREA = 1
R_ETA = 2
R_GD = 3
R_GV = 4
R_ETA_D = 5
R_ETA_V = 6
N_RES = 7
# Slots of the predictor `model`: the last root (z, v, δ), its gradient, the Hessian
# estimate, the number of roots so far and the curvature |r''|/r'² remembered.
M_Z = 0
M_V = 1
M_D = 2
M_GZ = 3
M_GV = 4
M_H11 = 5
M_H12 = 6
M_H22 = 7
M_N = 8
M_C2 = 9
M_NEG = 10      # 1: lines with δ < 0 may meet the wall (a weak Coulomb wall's start)
N_MODEL = 11
# Slots of the counters.
C_SHOOT = 0     # shootings (outer right-hand-side calls)
C_TRACE = 1     # line traces
C_NFEV = 2      # right-hand-side evaluations of the traces
C_FALLBACK = 3  # shootings that needed the bracketing fallback
C_STATUS = 4    # status of the last failed shooting
C_SINGLE = 5    # shootings settled by one trace
C_ENDS = 6      # rows of the march's wall-end log (see _log_end), not a cost
N_COUNTERS = 7
# Columns of the profile samples: z = ln(h/a), v, W, Y_w = y_t/a.
P_Z = 0
P_V = 1
P_W = 2
P_YW = 3
N_PROFILE_COLS = 4
# Slots of the scalar outputs of solve_rough.
S_VSTAR = 0
S_ZB = 1
S_XIS = 2
S_AB = 3
S_ZMAX = 4
S_WMAX = 5
S_QMAX = 6
S_VSW = 7
S_ETA_END = 8   # η_t of the last line (v = 0), from its shooting
S_YW_END = 9    # Y_w = y_t/a there, from the march (its derivative, integrated)
S_DELTA_B = 10  # δ of the line from h_B that meets the wall (0 but for weak Coulomb walls)
S_Z_WALL = 11   # z where the lines' wall ends switch from α_w < π/2 to tangent (NaN: none)
N_SCALARS = 12
# Slots of the march's stop settings ``stops`` (an argument of the right-hand sides and
# events): ψ_sw = ln v_sw of part A's terminal event, and 1.0 while the wall-switch event
# (μ(I) = μ_w at the lines' wall ends, :func:`make_matching`'s ``ev_wall``) is armed.
STOP_PSI = 0
STOP_WALL = 1
N_STOPS = 2
# Columns of the march's log of its shootings before a Coulomb wall's switch point
# (``ends``, END_LOG rows at most): z, v and the root (the ``res`` slots from E_RES on).
E_Z = 0
E_V = 1
E_RES = 2
N_END_COLS = E_RES + N_RES
END_LOG = 2048
# Events of part A.
EV_PSI = 0
EV_WALL = 1
# Slots of the integer outputs of solve_rough (besides the counters).
K_STEPS_A = 0
K_STEPS_B = 1
K_REJ_A = 2
K_REJ_B = 3
K_SWITCHES = 4
N_STEPS_INFO = 5

DEFAULT_CFG = np.array([ACCEPT, CURVATURE_SAFETY, SWITCH_REACH, SWITCH_FIRST, SWITCH_SHRINK,
                        ATOL_Z, ATOL_PSI, ATOL_WQ, FIRST_STEP_FACTOR, NEWTON_MAX,
                        OUTER_MAX_STEPS, math.inf], dtype=np.float64)

Matching = namedtuple("Matching", "xi_t shoot shoot_many rhs_a rhs_b part_a part_b "
                                  "solve_rough workspaces")


def make_matching(K, T=None):
    """Build the matching-zone kernels on a :func:`characteristics.make_kernels` set ``K``
    and its :func:`tangency.make_tangency` set ``T`` (built here if not given)."""
    if T is None:
        T = tg.make_tangency(K)
    beta_star = K.beta_star
    beta_max = K.beta_max
    trace = T.trace

    @njit(cache=False, error_model="numpy")
    def workspaces():
        return (T.workspaces(), np.zeros(tg.N_OUT), np.zeros(N_RES), np.zeros(N_MODEL),
                np.zeros(N_COUNTERS, dtype=np.int64))

    @njit(cache=False, error_model="numpy")
    def xi_t(delta, v, tan_theta, p, rtol, tw, out):
        """Trace the line ``β = β*(v) - δ`` to a rough wall (``out``: :mod:`.tangency`
        slots); a status."""
        return trace(tan_theta, delta, v, p, rtol, math.inf, tw, out)

    @njit(cache=False, error_model="numpy", inline="always")
    def _residual(z, out):
        return math.log(out[tg.XI]) + z

    @njit(cache=False, error_model="numpy")
    def _remember(z, v, delta, res, model):
        # the new root with its implicit-function gradient; SR1 update of the Hessian
        gd = res[R_GD]
        if math.isinf(gd) or not gd < 0.0:
            gz = 0.0
            gv = 0.0
        else:
            gz = -1.0 / gd
            gv = -res[R_GV] / gd
        if model[M_N] > 0.0 and math.isfinite(gd):
            s1 = z - model[M_Z]
            s2 = v - model[M_V]
            y1 = gz - model[M_GZ]
            y2 = gv - model[M_GV]
            r1 = y1 - (model[M_H11] * s1 + model[M_H12] * s2)
            r2 = y2 - (model[M_H12] * s1 + model[M_H22] * s2)
            den = r1 * s1 + r2 * s2
            # skipped over a step too short for the gradients' difference to be more than
            # the traces' noise (e.g. v_sw and sqrt(v_sw)² at the part A -> B switch, one
            # ulp apart): it would put noise/ulp into the Hessian
            s_norm = math.hypot(s1, s2)
            if (s_norm > SR1_MIN_STEP * (1.0 + abs(z) + abs(v))
                    and abs(den) > 1e-8 * math.hypot(r1, r2) * s_norm):
                model[M_H11] += r1 * r1 / den
                model[M_H12] += r1 * r2 / den
                model[M_H22] += r2 * r2 / den
        model[M_Z] = z
        model[M_V] = v
        model[M_D] = delta
        model[M_GZ] = gz
        model[M_GV] = gv
        model[M_N] += 1.0

    @njit(cache=False, error_model="numpy", inline="always")
    def _predict(z, v, model):
        s1 = z - model[M_Z]
        s2 = v - model[M_V]
        return (model[M_D] + model[M_GZ] * s1 + model[M_GV] * s2
                + 0.5 * (model[M_H11] * s1 * s1 + 2.0 * model[M_H12] * s1 * s2
                         + model[M_H22] * s2 * s2))

    @njit(cache=False, error_model="numpy", inline="always")
    def _settle(delta, step, out, res):
        # the root δ + step, with the first-order correction of what the trace gave at δ
        res[R_DELTA] = delta + step
        res[R_AREA] = out[tg.AREA] + out[tg.AREA_DELTA] * step
        res[R_ETA] = out[tg.ETA] + out[tg.ETA_DELTA] * step
        res[R_GD] = out[tg.G_DELTA]
        res[R_GV] = out[tg.G_V]
        res[R_ETA_D] = out[tg.ETA_DELTA]
        res[R_ETA_V] = out[tg.ETA_V]
        # a root whose line gave no usable end (NaN) is not a root
        return math.isfinite(res[R_AREA]) and math.isfinite(res[R_ETA])

    @njit(cache=False, error_model="numpy", inline="always")
    def _settle_surface(out, res):
        # δ = 0: the line that reaches the surface ends at the wall's surface point
        res[R_DELTA] = 0.0
        res[R_AREA] = out[tg.AREA]
        res[R_ETA] = 0.0
        res[R_GD] = -math.inf
        res[R_GV] = 0.0
        res[R_ETA_D] = 0.0
        res[R_ETA_V] = 0.0

    @njit(cache=False, error_model="numpy")
    def _trace_counted(delta, v, tan_theta, p, rtol, tw, out, counters, cfg):
        out[tg.NFEV] = 0.0
        st = trace(tan_theta, delta, v, p, rtol, cfg[G_MU_W], tw, out)
        counters[C_TRACE] += 1
        counters[C_NFEV] += int(out[tg.NFEV])
        return st

    @njit(cache=False, error_model="numpy")
    def shoot(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg):
        """Solve ``r(δ) = ln ξ_t(δ, v) + z = 0`` (module docstring); ``res`` gets the root.

        Returns a status: ``ch.OK``, ``NO_TANGENCY`` (no line from this depth is tangent
        to the wall) or ``SHOOT_FAILED``.
        """
        counters[C_SHOOT] += 1
        if model[M_N] > 0.0 and z == model[M_Z] and v == model[M_V]:
            return ch.OK  # the last root: res still holds it
        # β < β_max (Eq. 25), and δ >= 0: a line with β > β* turns back before it can be
        # tangent -- but at the start of a weak Coulomb wall's zone (model[M_NEG]) such a
        # line meets the wall at α_w < π/2 before it turns back (docs/paper-notes.md §10)
        d_min = beta_star(v, tan_theta, p) - beta_max(v, tan_theta, p)
        if model[M_NEG] == 0.0:
            d_min = max(0.0, d_min)
        lo = d_min
        hi = math.inf
        r_lo = math.nan
        r_hi = math.nan
        d = _predict(z, v, model) if model[M_N] > 0.0 else 0.0
        if not d > lo:
            d = lo + 0.5 * (model[M_D] - lo) if model[M_D] > lo else lo
        c2 = cfg[G_CURVATURE] * model[M_C2] if model[M_C2] > 0.0 else math.inf
        d_prev = math.nan
        gd_prev = math.nan
        for it in range(int(cfg[G_NEWTON_MAX])):
            st = _trace_counted(d, v, tan_theta, p, rtol, tw, out, counters, cfg)
            if st != ch.OK:
                if hi < math.inf and d < hi:
                    # a line that turns back before the wall (δ too small): towards hi
                    lo = d
                    d = 0.5 * (d + hi)
                    continue
                break
            r = _residual(z, out)
            if d == 0.0 and out[tg.KIND] == ch.REACHED_SURFACE:
                # the surface line (∂r/∂δ = -∞): the root is 0, or above it
                lo = 0.0
                if r <= 0.0:
                    if r > -START_SLACK * rtol:
                        _settle_surface(out, res)
                        _remember(z, v, 0.0, res, model)
                        if it == 0:
                            counters[C_SINGLE] += 1
                        return ch.OK
                    return NO_TANGENCY
                r_lo = r
                d = model[M_D] if model[M_D] > 0.0 else 1e-6
                continue
            gd = out[tg.G_DELTA]
            if r > 0.0:
                lo = d
                r_lo = r
            else:
                hi = d
                r_hi = r
            if not (gd < 0.0 and math.isfinite(gd)):
                break
            step = -r / gd
            if d_prev == d_prev and d != d_prev:
                c2 = abs((gd - gd_prev) / (d - d_prev)) / (gd * gd)
            # (with δ < 0 allowed, a root below d at δ < 0 must be bracketed by a line with
            # r > 0: r(δ) ends below, at the δ_c < 0 where the lines stop ending on the
            # wall, and the curvature c2 does not see that edge; lines with δ >= 0 always
            # end on the wall)
            if (0.5 * c2 * r * r <= cfg[G_ACCEPT] * rtol
                    and (model[M_NEG] == 0.0 or step >= 0.0 or d + step >= 0.0
                         or r_lo == r_lo)):
                if not _settle(d, step, out, res):
                    break
                if c2 < math.inf and it > 0:
                    model[M_C2] = c2
                _remember(z, v, res[R_DELTA], res, model)
                if it == 0:
                    counters[C_SINGLE] += 1
                return ch.OK
            d_prev = d
            gd_prev = gd
            d_new = d + step
            if not (lo < d_new < hi):
                d_new = 0.5 * (lo + hi) if hi < math.inf else lo + 2.0 * (d - lo) + 1e-300
            d = d_new
        counters[C_FALLBACK] += 1
        return _shoot_bracket(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg,
                              d_min, lo, r_lo, hi, r_hi)

    @njit(cache=False, error_model="numpy")
    def _shoot_bracket(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg, d_min,
                       lo, r_lo, hi, r_hi):
        # Illinois regula falsi on r(δ) (decreasing), from what Newton left
        if not r_lo == r_lo and model[M_NEG] != 0.0 and not r_hi == r_hi:
            # neither side known: a line with δ >= 0 (c0 <= 0) always ends at the wall
            st = _trace_counted(0.0, v, tan_theta, p, rtol, tw, out, counters, cfg)
            if st != ch.OK:
                counters[C_STATUS] = SHOOT_FAILED
                return SHOOT_FAILED
            r = _residual(z, out)
            if r > 0.0:
                lo = 0.0
                r_lo = r
            else:
                hi = 0.0
                r_hi = r
        if not r_lo == r_lo and model[M_NEG] != 0.0 and r_hi == r_hi:
            # a weak Coulomb wall's start: the lines below some δ_c turn back before the
            # wall holds them, and r rises like a square root towards δ_c; bisect between
            # lo (d_min, or a line that turns back) and hi (r < 0) for a line with r > 0
            for _ in range(MAX_SHOOT_ITER):
                d = 0.5 * (lo + hi)
                if not lo < d < hi:
                    break
                st = _trace_counted(d, v, tan_theta, p, rtol, tw, out, counters, cfg)
                if st != ch.OK:
                    lo = d
                    continue
                r = _residual(z, out)
                if r > 0.0:
                    lo = d
                    r_lo = r
                    break
                hi = d
                r_hi = r
            if not r_lo == r_lo:
                return NO_TANGENCY  # r < 0 up to δ_c: no line from here meets the wall
        if not r_lo == r_lo:
            # lower end: δ = d_min, or just above it when β_max < β* (ξ_t large there; a
            # line too close to β_max may exhaust the step limit: back off tenfold)
            bs = beta_star(v, tan_theta, p)
            eps = 0.0 if d_min == 0.0 else 1e-12 * max(1.0, abs(bs))
            st = _trace_counted(d_min + eps, v, tan_theta, p, rtol, tw, out, counters, cfg)
            k = 0
            while st != ch.OK and k < 30:
                eps = 10.0 * eps if eps > 0.0 else 1e-12 * max(1.0, abs(bs))
                st = _trace_counted(d_min + eps, v, tan_theta, p, rtol, tw, out, counters, cfg)
                k += 1
            if st != ch.OK:
                counters[C_STATUS] = SHOOT_FAILED
                return SHOOT_FAILED
            lo = d_min + eps
            r_lo = _residual(z, out)
            if r_lo <= 0.0:
                if lo == 0.0 and r_lo > -START_SLACK * rtol:
                    _settle_surface(out, res)
                    _remember(z, v, 0.0, res, model)
                    return ch.OK
                return NO_TANGENCY
        if not r_hi == r_hi:
            step = max(model[M_D] - lo, 1e-6 * (1.0 + abs(lo)))
            k = 0
            while True:
                hi = lo + step
                st = _trace_counted(hi, v, tan_theta, p, rtol, tw, out, counters, cfg)
                if st == ch.OK:
                    r_hi = _residual(z, out)
                    if r_hi < 0.0:
                        break
                    lo = hi
                    r_lo = r_hi
                step *= GROW
                k += 1
                if k > MAX_BRACKET:
                    counters[C_STATUS] = SHOOT_FAILED
                    return SHOOT_FAILED
        side = 0
        for _ in range(MAX_SHOOT_ITER):
            d = (lo * r_hi - hi * r_lo) / (r_hi - r_lo)
            if not (lo < d < hi):
                d = 0.5 * (lo + hi)
            st = _trace_counted(d, v, tan_theta, p, rtol, tw, out, counters, cfg)
            if st != ch.OK:
                counters[C_STATUS] = SHOOT_FAILED
                return SHOOT_FAILED
            r = _residual(z, out)
            gd = out[tg.G_DELTA]
            step = -r / gd if gd < 0.0 and math.isfinite(gd) else 0.0
            collapsed = hi - lo <= 4e-16 * abs(hi)
            if collapsed and abs(r) > START_SLACK * rtol:
                # the bracket closed on a jump of r, not a root (a weak Coulomb wall:
                # the end of the lines vanishes there, paper-notes §10)
                counters[C_STATUS] = NO_TANGENCY
                return NO_TANGENCY
            if abs(r) <= cfg[G_ACCEPT] * rtol or collapsed:
                if not _settle(d, step, out, res):
                    counters[C_STATUS] = SHOOT_FAILED
                    return SHOOT_FAILED
                _remember(z, v, res[R_DELTA], res, model)
                return ch.OK
            if r > 0.0:
                lo = d
                r_lo = r
                if side == 1:
                    r_hi *= 0.5
                side = 1
            else:
                hi = d
                r_hi = r
                if side == -1:
                    r_lo *= 0.5
                side = -1
        counters[C_STATUS] = SHOOT_FAILED
        return SHOOT_FAILED

    @njit(cache=False, error_model="numpy", inline="always")
    def _wall_rate(z, k, res):
        # d(e^z η_t)/dz along the march: δ' = -(1 + ∂ln ξ_t/∂v v')/(∂ln ξ_t/∂δ)
        gd = res[R_GD]
        if math.isinf(gd):
            return 0.0
        dd = -(1.0 + res[R_GV] * k) / gd
        return math.exp(z) * (res[R_ETA] + res[R_ETA_D] * dd + res[R_ETA_V] * k)

    @njit(cache=False, error_model="numpy", inline="always")
    def _log_end(z, v, res, ends, counters):
        # the root of the march's shooting at (z, v), for _at_switch
        n = counters[C_ENDS]
        if n < ends.shape[0]:
            ends[n, E_Z] = z
            ends[n, E_V] = v
            for i in range(N_RES):
                ends[n, E_RES + i] = res[i]
            counters[C_ENDS] = n + 1

    @njit(cache=False, error_model="numpy")
    def rhs_a(z, y, dydt, tan_theta, p, rtol, tw, out, res, model, counters, cfg, stops, ends):
        # part A: state (ψ = ln v, W, Q, Y_w) in z (Eq. 30: dψ/d ln h = B - 1/2 = β/v - 1/2).
        # In ψ rather than v the decay of v over several decades near μ2 is nearly linear.
        v = math.exp(y[0])
        st = shoot(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg)
        if st != ch.OK:
            counters[C_STATUS] = st
            for i in range(4):
                dydt[i] = math.nan
            return
        k = beta_star(v, tan_theta, p) - res[R_DELTA] - 0.5 * v
        if stops[STOP_WALL] != 0.0:
            _log_end(z, v, res, ends, counters)
        e = math.exp(1.5 * z)
        dydt[0] = k / v
        dydt[1] = e * v
        dydt[2] = e * math.exp(2.0 * z) * res[R_AREA] * v
        dydt[3] = _wall_rate(z, k, res)

    @njit(cache=False, error_model="numpy")
    def ev_switch(z, y, tan_theta, p, rtol, tw, out, res, model, counters, cfg, stops, ends):
        return y[0] - stops[STOP_PSI]

    @njit(cache=False, error_model="numpy", inline="always")
    def _tangency_beyond(v, delta, eta, S, tan_theta, p):
        # The tangency η0 (f = 0) the line (v, δ) would reach past its end η_t at a Coulomb
        # wall, where f/η = S = μ cos α_w > 0: from f/η ≈ a (η - η0), a = ∂(f/η)/∂η at η_t
        # (f/η = c0/η + tanθ + 2β √η Jn(I), I = I_ref v/√η, Eq. 26), η0 ≈ η_t - S/a, to
        # O((η_t - η0)²).  NaN where a <= 0 (no tangency ahead to extrapolate to).
        I_ref = K.I_ref(p)
        c0 = 2.0 * K.Jn_I(I_ref * v, p) * delta
        beta = beta_star(v, tan_theta, p) - delta
        se = math.sqrt(eta)
        I = I_ref * v / se
        jn, djn = K.Jn_dJn_I(I, p)
        a = -c0 / (eta * eta) + beta / se * (jn - I * djn)
        return eta - S / a if a > 0.0 else math.nan

    @njit(cache=False, error_model="numpy", inline="always")
    def _wall_end_mu(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg):
        # The switch point's event function: μ(I) - μ_w at the tangency η0 of the line
        # (v, z), > 0 where it ends at α_w < π/2, <= 0 where it ends tangent (η0 = η_t);
        # NaN if the shooting fails.  Where it ends at α_w < π/2 (η0 < η_t < η*, μ(I(η*)) =
        # μ_w), η0 is extrapolated from the end (_tangency_beyond): μ(I(η_t)) - μ_w itself
        # falls like ε² = (η0 - η*)² there (paper-notes §10), so that Brent's method
        # converged only linearly (20-100 more shootings a switch); μ(I(η0)) - μ_w is linear in
        # ε on both sides, with the same sign as μ(I(η_t)) - μ_w: the same root
        if not (model[M_N] > 0.0 and z == model[M_Z] and v == model[M_V]):
            # (at a step's end the last stage's root is reused: no shooting)
            st = shoot(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg)
            if st != ch.OK:
                return math.nan
        eta = res[R_ETA]
        mu_w = cfg[G_MU_W]
        mu_top = K.mu_surface(p)
        # the surface line: I -> inf at its end, μ -> μ(I -> ∞) > μ_w (1.0 for an unbounded μ)
        top = mu_top - mu_w if mu_top < math.inf else 1.0
        if not eta > 0.0:
            return top
        I_ref = K.I_ref(p)
        mu_t = K.mu_I(I_ref * v / math.sqrt(eta), p)
        if not mu_t > mu_w:
            return mu_t - mu_w
        eta0 = _tangency_beyond(v, res[R_DELTA], eta,
                                math.sqrt(mu_t * mu_t - mu_w * mu_w), tan_theta, p)
        if not eta0 == eta0:
            return mu_t - mu_w
        if not eta0 > 0.0:
            return top  # the tangency would lie above the surface: I -> inf
        return K.mu_I(I_ref * v / math.sqrt(eta0), p) - mu_w

    @njit(cache=False, error_model="numpy")
    def ev_wall(z, y, tan_theta, p, rtol, tw, out, res, model, counters, cfg, stops, ends):
        # the switch point of the lines' wall ends (μ(I) = μ_w there), if armed
        if stops[STOP_WALL] == 0.0:
            return 1.0
        return _wall_end_mu(math.exp(y[0]), z, tan_theta, p, rtol, tw, out, res, model,
                            counters, cfg)

    part_a = make_solver(rhs_a, events=(ev_switch, ev_wall), inplace=True)

    @njit(cache=False, error_model="numpy")
    def rhs_b(s, y, dydt, tan_theta, p, rtol, tw, out, res, model, counters, cfg, stops, ends):
        # part B: state (z, W, Q, Y_w) in s = sqrt(v), down to s = 0.  The right-hand side
        # of the march has a v³ ln v term (from Jn at small I, rheology.jop_Gn): smooth in s
        v = s * s
        z = y[0]
        st = shoot(v, z, tan_theta, p, rtol, tw, out, res, model, counters, cfg)
        k = beta_star(v, tan_theta, p) - res[R_DELTA] - 0.5 * v if st == ch.OK else math.nan
        if not k < 0.0:
            counters[C_STATUS] = st if st != ch.OK else OUTER_FAILED
            for i in range(4):
                dydt[i] = math.nan
            return
        if stops[STOP_WALL] != 0.0:
            _log_end(z, v, res, ends, counters)
        e = math.exp(1.5 * z)
        c = 2.0 * s / k  # dz/ds
        dydt[0] = c
        dydt[1] = e * v * c
        dydt[2] = e * math.exp(2.0 * z) * res[R_AREA] * v * c
        dydt[3] = _wall_rate(z, k, res) * c

    @njit(cache=False, error_model="numpy")
    def ev_wall_b(s, y, tan_theta, p, rtol, tw, out, res, model, counters, cfg, stops, ends):
        # ev_wall in part B (s = sqrt(v), z = y[0])
        if stops[STOP_WALL] == 0.0:
            return 1.0
        return _wall_end_mu(s * s, y[0], tan_theta, p, rtol, tw, out, res, model, counters,
                            cfg)

    part_b = make_solver(rhs_b, events=(ev_wall_b,), inplace=True)

    @njit(cache=False, error_model="numpy")
    def _append(prof, m, ts, ys, Qs, in_z, tmp):
        # PROFILE_SUB dense samples per accepted step (and the last end), as (z, v, W, Y_w)
        if prof.shape[0] < m + PROFILE_SUB * (ts.shape[0] - 1) + 1:
            bigger = np.empty((2 * prof.shape[0] + PROFILE_SUB * ts.shape[0] + 1,
                               N_PROFILE_COLS))
            bigger[:m] = prof[:m]
            prof = bigger
        for i in range(ts.shape[0] - 1):
            h = ts[i + 1] - ts[i]
            for j in range(PROFILE_SUB):
                t = ts[i] + h * j / PROFILE_SUB
                part_a.dense_eval(t, ts[i], h, ys[i], Qs[i], tmp)
                _row(prof, m, t, tmp, in_z)
                m += 1
        _row(prof, m, ts[-1], ys[-1], in_z)
        return prof, m + 1

    @njit(cache=False, error_model="numpy", inline="always")
    def _row(prof, m, t, y, in_z):
        if in_z:
            prof[m, P_Z] = t
            prof[m, P_V] = math.exp(y[0])
        else:
            prof[m, P_Z] = y[0]
            prof[m, P_V] = t * t
        prof[m, P_W] = y[1]
        prof[m, P_YW] = y[3]

    @njit(cache=False, error_model="numpy", inline="always")
    def _row_depth(prof, i, tan_theta, p, rtol, tw, out, res, model, counters, cfg):
        # the wall depth of profile row i from its own shooting (NaN if it fails)
        st = shoot(prof[i, P_V], prof[i, P_Z], tan_theta, p, rtol, tw, out, res, model,
                   counters, cfg)
        return math.exp(prof[i, P_Z]) * res[R_ETA] if st == ch.OK else math.nan

    @njit(cache=False, error_model="numpy", inline="always")
    def _logged_row(prof, i, ends, counters):
        # the log's row of the march's own shooting at profile row i (a step end: the last
        # stage of a Dormand-Prince step is its end), -1 if not in the log
        for k in range(counters[C_ENDS] - 1, -1, -1):
            if ends[k, E_Z] == prof[i, P_Z] and ends[k, E_V] == prof[i, P_V]:
                return k
        return -1

    @njit(cache=False, error_model="numpy")
    def _at_switch(z, prof, m, dense, tan_theta, p, rtol, tw, out, res, model, counters, cfg,
                   ends):
        # At the switch point of the lines' wall ends (``res``: its root, row m of the
        # profile).  Before it, on the lines that end at α_w < π/2, η_t(z) rises like a
        # square root towards the switch (paper-notes §10), which the march's steps (chosen
        # for ψ, W, Q) do not resolve: Y_w integrated there is off by up to ~1e-2.  So the
        # profile rows before it are corrected from shootings, backwards step by step
        # (PROFILE_SUB rows a step; each shooting starts from its neighbour's predictor,
        # and the predictor is restored after): each step end takes the march's own
        # shooting there (from the log ``ends``, see _log_end; shot if absent), which
        # also seeds the predictor of the step's inner rows if they are shot; where the
        # correction (shot - integrated) changes by at most WALL_BLEND rtol Y_w over the
        # step, the step's inner rows take the linear blend of its ends' corrections,
        # otherwise their own shootings.  The march goes on from the switch point's own
        # Y_w = e^z η_t: returned (NaN if a shooting failed; the invariant then fails).
        y_sw = math.exp(z) * res[R_ETA]
        if not dense or m < 1:
            return y_sw
        model_0 = model.copy()
        res_0 = res.copy()
        tol = WALL_BLEND * rtol / INNER_RTOL_FACTOR * abs(y_sw)
        c_hi = y_sw - prof[m, P_YW]
        prof[m, P_YW] = y_sw
        i_hi = m
        k_hi = -1  # the switch point's root is the predictor's already
        while i_hi > 0:
            # row 0 is exact: the start's line (0 at h_B in start regime (a))
            i_lo = max(i_hi - PROFILE_SUB, 0)
            c_lo = 0.0
            k_lo = -1
            if i_lo > 0:
                k_lo = _logged_row(prof, i_lo, ends, counters)
                if k_lo >= 0:
                    y_lo = math.exp(prof[i_lo, P_Z]) * ends[k_lo, E_RES + R_ETA]
                else:
                    y_lo = _row_depth(prof, i_lo, tan_theta, p, rtol, tw, out, res, model,
                                      counters, cfg)
                c_lo = y_lo - prof[i_lo, P_YW]
                prof[i_lo, P_YW] = y_lo
            if abs(c_hi - c_lo) <= tol:
                for i in range(i_lo + 1, i_hi):
                    w = (i - i_lo) / (i_hi - i_lo)
                    prof[i, P_YW] += c_lo + w * (c_hi - c_lo)
            else:
                if k_hi >= 0:
                    # the predictor from the march's root at the step's end
                    for i in range(N_RES):
                        res[i] = ends[k_hi, E_RES + i]
                    _remember(prof[i_hi, P_Z], prof[i_hi, P_V], res[R_DELTA], res, model)
                for i in range(i_hi - 1, i_lo, -1):
                    prof[i, P_YW] = _row_depth(prof, i, tan_theta, p, rtol, tw, out, res,
                                               model, counters, cfg)
            if not (c_lo == c_lo):
                y_sw = math.nan
                break
            i_hi = i_lo
            k_hi = k_lo
            c_hi = c_lo
        for i in range(N_MODEL):
            model[i] = model_0[i]
        for i in range(N_RES):
            res[i] = res_0[i]
        return y_sw

    @njit(cache=False, error_model="numpy", inline="always")
    def start_regime_b(tan_theta, p, mu_w):
        """Whether a wall of friction ``mu_w`` fails to hold the Bagnold line (δ = 0 from
        h_B) at the surface corner, ``μ_w < sqrt(μ(I -> ∞)² - tan²θ)`` (paper-notes §10):
        then the matching zone starts on a line with δ_B < 0 (start regime (b)).

        The closed form is ``E(0) < 0`` at the corner; along the rest of the Bagnold line
        ``E > 0`` (checked against the traced line at 520 (θ, μ_w) pairs down to 1e-6 of
        the bound, ``test_coulomb_wall.py``).
        """
        mu_top = K.mu_surface(p)
        return mu_w * mu_w < mu_top * mu_top - tan_theta * tan_theta

    @njit(cache=False, error_model="numpy")
    def _first_step(z_B, v0, tan_theta, p, rtol, rtol_in, tw, out, res, model, counters, cfg):
        # The solution leaves the fixed point as v* - v ~ c x²/ln(1/x): probe the slope at
        # x = FIRST_STEP_PROBE and take the step whose quadratic part is rtol v*.
        x = FIRST_STEP_PROBE
        st = shoot(v0, z_B + x, tan_theta, p, rtol_in, tw, out, res, model, counters, cfg)
        if st != ch.OK:
            return x
        k = abs(beta_star(v0, tan_theta, p) - res[R_DELTA] - 0.5 * v0)
        if not k > 0.0:
            return x
        # v' ≈ -2c x/ln(1/x): c = k ln(1/x)/(2x); c h²/ln(1/h) = rtol v* (with ln(1/h) ≈ ln(1/x))
        return cfg[G_FIRST_STEP] * math.sqrt(2.0 * rtol * v0 * x / k)

    # inline: its one compiled caller is builtin_solve_rough; a separate function would be
    # finalised on its own and re-optimised whole inside that caller (bench_compile)
    @njit(cache=False, error_model="numpy", inline="always")
    def solve_rough(tan_theta, p, rtol, rtol_in, dense, cfg):
        """The rough-wall solution in scaled variables.

        ``rtol`` is the tolerance of the march, ``rtol_in`` that of the line traces (the
        API uses ``INNER_RTOL_FACTOR rtol``); ``cfg`` the settings (``DEFAULT_CFG``).

        Returns ``(status, scalars, counters, steps, profile)``: ``scalars`` (``S_*``
        slots: v*, z_B = ln(h_B/a), the Bagnold line's ξ_s and area, z_max = ln(h_max/a),
        W and Q at h_max, the switch v_sw), ``counters`` (``C_*``), ``steps`` (``K_*``:
        accepted and rejected steps of parts A and B, switches) and, if ``dense``, the
        profile samples (rows ``(z, v, W, Y_w)`` from h_B down to h_max).
        """
        tw, out, res, model, counters = workspaces()
        if cfg[G_MU_W] >= K.mu_surface(p):
            # μ_w >= μ(I -> ∞) > μ(I): every line ends tangent, the rough wall's condition
            cfg = cfg.copy()
            cfg[G_MU_W] = math.inf
        scalars = np.full(N_SCALARS, math.nan)
        steps = np.zeros(N_STEPS_INFO, dtype=np.int64)
        prof = np.empty((64 if dense else 0, N_PROFILE_COLS))
        m = 0
        v0, st = K.v_star(tan_theta, p)
        if st != ch.OK:
            return st, scalars, counters, steps, prof[:0]
        scalars[S_VSTAR] = v0
        # the Bagnold line (δ = 0) from the fixed point, to the surface: z_B (its line reaches
        # the surface at the wall) and the start of the march
        out[tg.NFEV] = 0.0
        st = trace(tan_theta, 0.0, v0, p, rtol_in, math.inf, tw, out)
        counters[C_TRACE] += 1
        counters[C_NFEV] += int(out[tg.NFEV])
        if st != ch.OK or out[tg.KIND] != ch.REACHED_SURFACE:
            return ch.TRACE_FAILED, scalars, counters, steps, prof[:0]
        z_B = -math.log(out[tg.XI])
        scalars[S_ZB] = z_B
        scalars[S_XIS] = out[tg.XI]
        scalars[S_AB] = out[tg.AREA]
        scalars[S_DELTA_B] = 0.0
        a_B = out[tg.AREA]
        _settle_surface(out, res)
        _remember(z_B, v0, 0.0, res, model)
        y = np.array([math.log(v0), 0.0, 0.0, 0.0])
        if not math.isinf(cfg[G_MU_W]):
            # a Coulomb wall: the line from h_B that meets it is the Bagnold line only if the
            # wall holds that line all the way to the corner (paper-notes §10); otherwise
            # shoot for the line from h_B that meets the wall below the surface (δ_B < 0)
            if start_regime_b(tan_theta, p, cfg[G_MU_W]):
                model[M_N] = 0.0
                model[M_NEG] = 1.0
                st = shoot(v0, z_B, tan_theta, p, rtol_in, tw, out, res, model, counters, cfg)
                if st == NO_TANGENCY:
                    return NO_START, scalars, counters, steps, prof[:0]
                if st != ch.OK:
                    return st, scalars, counters, steps, prof[:0]
                y[3] = math.exp(z_B) * res[R_ETA]
            scalars[S_DELTA_B] = res[R_DELTA]
        w_scale = v0 * math.exp(1.5 * z_B)
        q_scale = w_scale * a_B * math.exp(2.0 * z_B)
        # Y_w rides along outside the error control.  For a Coulomb wall with
        # μs < μ_w < μ(I -> ∞) the lines' wall ends switch along the march from α_w < π/2
        # to the tangency (μ(I) = μ_w at the end), where dY_w/dz jumps (paper-notes §10):
        # that point is located as an event and made a step end, so that no step straddles
        # the kink
        switches = not math.isinf(cfg[G_MU_W]) and cfg[G_MU_W] > K.mu_I(0.0, p)
        atol = np.array([rtol * cfg[G_ATOL_PSI], rtol * cfg[G_ATOL_WQ] * w_scale,
                         rtol * cfg[G_ATOL_WQ] * q_scale, tg.ATOL_OFF])
        direction = np.array([-1.0, -1.0])
        terminal = np.array([1, 1], dtype=np.int64)
        stops = np.array([math.log(cfg[G_FIRST] * v0), 1.0 if switches else 0.0])
        max_steps = int(cfg[G_OUTER_MAX_STEPS])
        ws_a = part_a.workspace(4, 2, 1)
        ws_b = part_b.workspace(4, 1, 1)
        ends = np.empty((END_LOG if switches else 0, N_END_COLS))
        args = (tan_theta, p, rtol_in, tw, out, res, model, counters, cfg, stops, ends)
        tmp = np.empty(4)
        # the probe of the first step must not move the predictor off the start point
        model_0 = model.copy()
        res_0 = res.copy()
        h = _first_step(z_B, v0, tan_theta, p, rtol, rtol_in, tw, out, res, model, counters,
                        cfg)
        for i in range(N_MODEL):
            model[i] = model_0[i]
        for i in range(N_RES):
            res[i] = res_0[i]
        z = z_B
        z_span = z_B + Z_SPAN
        z_stop = z_span
        # part A, restarted at each v_sw until the end is within reach.  Each restart (and
        # part B) starts from the last full step before the event, an exact step of the
        # method: the dense output at the event itself is one order less accurate.  At the
        # wall switch the march is restarted from there and run to the switch point exactly.
        while True:
            sa, z_end, nf, ns, zs, ys, Qs = part_a.integrate_dense(
                z, z_stop, y, args, rtol, atol, h, math.inf, max_steps,
                direction, terminal, 1, ws_a)
            at_wall = sa == 1 and ws_a.info_i[4] == EV_WALL
            if at_wall:
                j = zs.shape[0] - 2
            else:
                j = zs.shape[0] - 2 if sa == 1 and zs.shape[0] > 2 else zs.shape[0] - 1
            if dense:
                prof, m = _append(prof, m, zs[:j + 1], ys[:j + 1], Qs[:j], True, tmp)
                m -= 1  # the restart point is the next part's first row
            steps[K_STEPS_A] += ns
            steps[K_REJ_A] += ws_a.info_i[3]
            for i in range(4):
                y[i] = ys[j, i]
            z = zs[j]
            if at_wall:
                # again from the last step before the switch, to the switch point
                scalars[S_Z_WALL] = z_end
                stops[STOP_WALL] = 0.0
                z_stop = z_end + SWITCH_PAST
                h = abs(ws_a.info_f[2])
                continue
            h = ws_a.info_f[1]
            if sa == 0 and z_stop < z_span:
                # at the switch point (res: its root): on into the tangent lines
                z_stop = z_span
                y[3] = _at_switch(z, prof, m, dense, tan_theta, p, rtol_in, tw, out, res,
                                  model, counters, cfg, ends)
                continue
            if sa == 0:
                # ln(h/h_B) = Z_SPAN reached with v > 0: no finite h_max (a weak wall)
                return NO_FINITE_DEPTH, scalars, counters, steps, prof[:m]
            if sa != 1:
                st = OUTER_FAILED if counters[C_STATUS] == 0 else counters[C_STATUS]
                return st, scalars, counters, steps, prof[:m]
            v = math.exp(y[0])
            st = shoot(v, z, tan_theta, p, rtol_in, tw, out, res, model, counters, cfg)
            if st != ch.OK:
                return st, scalars, counters, steps, prof[:m]
            k = beta_star(v, tan_theta, p) - res[R_DELTA] - 0.5 * v
            if k < 0.0 and v <= cfg[G_REACH] * abs(k):
                break
            steps[K_SWITCHES] += 1
            if steps[K_SWITCHES] > MAX_SWITCHES:
                return OUTER_FAILED, scalars, counters, steps, prof[:m]
            v_next = cfg[G_SHRINK] * v
            if k < 0.0:
                v_next = max(v_next, 0.5 * cfg[G_REACH] * abs(k))
            stops[STOP_PSI] = math.log(v_next)
        scalars[S_VSW] = v
        # part B, in s = sqrt(v) from sqrt(v_sw) to 0 (with the wall switch as in part A)
        yb = np.array([z, y[1], y[2], y[3]])
        atol_b = np.array([rtol * cfg[G_ATOL_Z], atol[1], atol[2], tg.ATOL_OFF])
        s_sw = math.sqrt(v)
        hb = h * abs(k) / (2.0 * s_sw)
        s_stop = 0.0
        # always the dense driver: a second compiled driver for dense=False (part_b.integrate)
        # would add a copy of the whole shooting code to compile (bench/results/compile.md),
        # for no measurable gain: the trajectory costs a few hundred rows, a step many traces
        while True:
            sb, s_end, nf, ns, ss, ys, Qs = part_b.integrate_dense(
                s_sw, s_stop, yb, args, rtol, atol_b, hb, math.inf, max_steps,
                direction[:1], terminal[:1], 1, ws_b)
            at_wall = sb == 1
            j = ss.shape[0] - 2 if at_wall else ss.shape[0] - 1
            more = at_wall or (sb == 0 and s_stop > 0.0)
            if dense:
                prof, m = _append(prof, m, ss[:j + 1], ys[:j + 1], Qs[:j], False, tmp)
                if more:
                    m -= 1
            steps[K_STEPS_B] += ns
            steps[K_REJ_B] += ws_b.info_i[3]
            if not more:
                break
            for i in range(4):
                yb[i] = ys[j, i]
            s_sw = ss[j]
            if at_wall:
                scalars[S_Z_WALL] = ys[-1, 0]
                stops[STOP_WALL] = 0.0
                s_stop = s_end * (1.0 - SWITCH_PAST)
                hb = abs(ws_b.info_f[2])
            else:
                s_stop = 0.0
                yb[3] = _at_switch(yb[0], prof, m, dense, tan_theta, p, rtol_in, tw, out,
                                   res, model, counters, cfg, ends)
                hb = ws_b.info_f[1]
        if sb != 0:
            st = OUTER_FAILED if counters[C_STATUS] == 0 else counters[C_STATUS]
            return st, scalars, counters, steps, prof[:m]
        scalars[S_ZMAX] = ws_b.y[0]
        scalars[S_WMAX] = ws_b.y[1]
        scalars[S_QMAX] = ws_b.y[2]
        scalars[S_ETA_END] = res[R_ETA]
        scalars[S_YW_END] = ws_b.y[3]
        y_end = math.exp(ws_b.y[0]) * res[R_ETA]
        if not abs(ws_b.y[3] - y_end) <= (WALL_DEPTH_CHECK + 10.0 * rtol) * y_end:
            return WALL_DEPTH_MISMATCH, scalars, counters, steps, prof[:m]
        return ch.OK, scalars, counters, steps, prof[:m]

    @njit(cache=False, error_model="numpy")
    def shoot_many(tan_theta, p, rtol, mu_w, vs, zs, delta_out, eta_out, status_out):
        """Shoot at each ``(v, z)``: δ and the end depth ``η_t = y_t/h`` of the line that
        meets a wall of friction ``mu_w`` (inf: the rough wall's tangency).

        ``status_out[i]`` is ``ch.OK``, ``NO_TANGENCY`` (no iso-line from this depth ends
        on the wall) or ``SHOOT_FAILED``; δ and η_t are NaN unless ``ch.OK``.  Consecutive
        points share the predictor.  For a wall in start regime (b)
        (``μ_w < sqrt(μ(I -> ∞)² - tan²θ)``, docs/paper-notes.md §10) lines with δ < 0
        are allowed, as in :func:`solve_rough`'s march.
        """
        tw, out, res, model, counters = workspaces()
        cfg = DEFAULT_CFG.copy()
        if mu_w < K.mu_surface(p):
            cfg[G_MU_W] = mu_w
            if start_regime_b(tan_theta, p, mu_w):
                model[M_NEG] = 1.0
        for i in range(vs.shape[0]):
            st = shoot(max(vs[i], 0.0), zs[i], tan_theta, p, rtol, tw, out, res, model,
                       counters, cfg)
            status_out[i] = st
            delta_out[i] = res[R_DELTA] if st == ch.OK else math.nan
            eta_out[i] = res[R_ETA] if st == ch.OK else math.nan

    return Matching(xi_t, shoot, shoot_many, rhs_a, rhs_b, part_a, part_b, solve_rough,
                    workspaces)


BUILTIN = make_matching(ch.BUILTIN, tg.BUILTIN)
_solve_rough = BUILTIN.solve_rough


@njit(cache=True, error_model="numpy")
def builtin_solve_rough(tan_theta, p, rtol, rtol_in, dense, cfg):
    return _solve_rough(tan_theta, p, rtol, rtol_in, dense, cfg)


_shoot_many = BUILTIN.shoot_many


@njit(cache=True, error_model="numpy")
def builtin_shoot_many(tan_theta, p, rtol, mu_w, vs, zs, delta_out, eta_out, status_out):
    _shoot_many(tan_theta, p, rtol, mu_w, vs, zs, delta_out, eta_out, status_out)


_xi_t = BUILTIN.xi_t
_tangency_workspaces = tg.BUILTIN.workspaces


@njit(cache=True, error_model="numpy")
def builtin_xi_t(delta, v, tan_theta, p, rtol):
    """Tangency point of the line with β = β*(v) - δ: ``(status, ξ_t, η_t, area, nfev)``,
    ``area = ∫ ξ dη`` along the line (without the rectangle ξ_t η_t)."""
    out = np.zeros(tg.N_OUT)
    st = _xi_t(delta, v, tan_theta, p, rtol, _tangency_workspaces(), out)
    if st != ch.OK:
        return st, math.nan, math.nan, math.nan, out[tg.NFEV]
    return st, out[tg.XI], out[tg.ETA], out[tg.AREA] - out[tg.XI] * out[tg.ETA], out[tg.NFEV]
