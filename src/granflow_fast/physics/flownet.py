"""The ξ-family (Eq. 19): orthogonal trajectories through the self-similar Bagnold iso-lines.

In the Bagnold zone every iso-velocity line is a scaled copy of the unit line from
``(0, 1)`` (lengths in units of the line's axis depth h, Sect. 4.2.1), so the angle α of
the iso-line through a point depends only on its polar angle φ = atan2(y, x).  A ξ-line
obeys ``dx/dξ = sin α``, ``dy/dξ = cos α`` (Eq. 19), with α(φ) interpolated from a table
of the traced unit line (piecewise linear: the ξ-lines are for drawing the flow net).
"""

import math

import numpy as np
from numba import njit

from ..integrate import make_solver

MAX_STEPS = 20_000
N_SUB = 1


@njit(cache=True)
def rhs(t, y, dydt, phi_tab, alpha_tab, r_tab, h_b):
    """Eq. 19 in place; lengths in units of the half-width a."""
    phi = math.atan2(y[1], y[0])
    a = np.interp(phi, phi_tab, alpha_tab)
    dydt[0] = math.sin(a)
    dydt[1] = math.cos(a)


@njit(cache=True)
def ev_boundary(t, y, phi_tab, alpha_tab, r_tab, h_b):
    """Zero on the Bagnold line through (0, h_b)."""
    phi = math.atan2(y[1], y[0])
    return math.hypot(y[0], y[1]) - h_b * np.interp(phi, phi_tab, r_tab)


@njit(cache=True)
def ev_wall(t, y, phi_tab, alpha_tab, r_tab, h_b):
    """Zero on the wall x = a."""
    return y[0] - 1.0


SOLVER = make_solver(rhs, events=(ev_boundary, ev_wall), inplace=True)
_integrate_dense = SOLVER.integrate_dense
_workspace = SOLVER.workspace


@njit(cache=True)
def trace_xi_line(x0, y0, phi_tab, alpha_tab, r_tab, h_b, rtol, xi_max):
    """ξ-line from ``(x0, y0)`` (units of a) until the Bagnold boundary or the wall.

    Returns ``(status, ys)`` with the step points ``ys`` of shape (m, 2).
    """
    ws = _workspace(2, 2, 1)
    y_start = np.array([x0, y0])
    atol = np.full(2, rtol * 1e-3)
    direction = np.zeros(2)
    terminal = np.array([1, 1], dtype=np.int64)
    st, t_end, nfev, n_steps, ts, ys, Qs = _integrate_dense(
        0.0, xi_max, y_start, (phi_tab, alpha_tab, r_tab, h_b), rtol, atol, 0.0, 0.02,
        MAX_STEPS, direction, terminal, N_SUB, ws)
    return st, ys
