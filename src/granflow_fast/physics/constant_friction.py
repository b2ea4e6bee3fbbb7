"""Constant friction: the Jenike dead zone (de Ryck et al., Sect. 3, Eqs. 9–14).

With ``X = x/h`` and ``Y = y/h`` the iso-velocity line from the axis point
``(0, 1)`` obeys (Eqs. 10–11)

.. math::  dX/ds = Y cos α,\\quad dY/ds = -Y sin α,\\quad dα/ds = R - cos α,

with ``R = tan θ / μ``.  For ``R > 1`` it is the cycloid of Eqs. 12–13 and meets
a wall tangentially (``α = π/2``) at ``X_t = 1/Λ`` (Eq. 14), ``Y_t = 1 - 1/R``.
For ``R <= 1`` it bends downwards and never becomes tangent: no steady flow.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..integrate import make_solver

HALF_PI = 0.5 * math.pi

OK = 0
NO_STEADY_FLOW = 1
TRACE_FAILED = -11

#: Events are monotone (α increases): one sub-interval per step is enough.
N_SUB = 1
MAX_STEPS = 1_000_000
ATOL_FACTOR = 1e-3


@njit(cache=True)
def rhs(s, y, dydt, R, x_stop):
    """Eqs. 10–11 in place: ``y = (X, Y, α)``."""
    ca = math.cos(y[2])
    sa = math.sin(y[2])
    dydt[0] = y[1] * ca
    dydt[1] = -y[1] * sa
    dydt[2] = R - ca


@njit(cache=True)
def ev_tangent(s, y, R, x_stop):
    """Wall tangency α = π/2."""
    return y[2] - HALF_PI


@njit(cache=True)
def ev_x_stop(s, y, R, x_stop):
    """Stop a plotted line that never turns up (R <= 1) at X = x_stop."""
    return y[0] - x_stop


SOLVER = make_solver(rhs, events=(ev_tangent, ev_x_stop), inplace=True)
_integrate = SOLVER.integrate
_integrate_dense = SOLVER.integrate_dense
_workspace = SOLVER.workspace


@njit(cache=True)
def s_bound(R):
    """A rigorous upper bound of the parameter at tangency for R > 1.

    ``dα/ds = R - cos α >= R - 1``, so α reaches π/2 before ``s = (π/2)/(R - 1)``.
    """
    return 2.0 * HALF_PI / (R - 1.0) + 10.0


@njit(cache=True)
def _inputs(R, x_stop, rtol):
    y0 = np.array([0.0, 1.0, 0.0])
    atol = np.full(3, rtol * ATOL_FACTOR)
    direction = np.array([1.0, 1.0])
    terminal = np.array([1, 1], dtype=np.int64)
    return y0, atol, direction, terminal


@njit(cache=True)
def trace_deadzone(R, rtol):
    """Trace the limiting characteristic of Eqs. 10–11 from ``(0, 1)`` to ``α = π/2``.

    Returns ``(status, X_t, Y_t, s_t, nfev)``; ``NO_STEADY_FLOW`` for ``R <= 1``.
    """
    if not (R > 1.0):
        return NO_STEADY_FLOW, math.nan, math.nan, math.nan, 0
    ws = _workspace(3, 2, 1)
    y0, atol, direction, terminal = _inputs(R, math.inf, rtol)
    st, s_end, nfev, _ = _integrate(0.0, s_bound(R), y0, (R, math.inf), rtol, atol, 0.0,
                                    math.inf, MAX_STEPS, direction, terminal, N_SUB, ws)
    if st != 1 or ws.info_i[4] != 0:
        return TRACE_FAILED, math.nan, math.nan, math.nan, nfev
    return OK, ws.y[0], ws.y[1], s_end, nfev


@njit(cache=True)
def trace_dense(R, x_stop, rtol):
    """The characteristic from ``(0, 1)`` as a dense trajectory, for plots (Fig. 2).

    Stops at wall tangency (R > 1) or at ``X = x_stop``.  Returns
    ``(status, ts, ys, Qs)`` as ``integrate_dense`` does.
    """
    ws = _workspace(3, 2, 1)
    y0, atol, direction, terminal = _inputs(R, x_stop, rtol)
    s_max = s_bound(R) if R > 1.0 else 1e6
    st, s_end, nfev, _, ts, ys, Qs = _integrate_dense(
        0.0, s_max, y0, (R, x_stop), rtol, atol, 0.0, math.inf, MAX_STEPS, direction,
        terminal, N_SUB, ws)
    return st, ts, ys, Qs
