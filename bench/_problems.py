"""Test problems of bench_integrator.py, as ``@njit(cache=True)`` functions.

Each right-hand side exists in scipy's signature ``fun(t, y, *args) -> ndarray``
(for ``granflow_fast.integrate.solve_ivp``; scipy gets its ``.py_func``, the same
source run by the Python interpreter) and in the in-place form
``fun(t, y, dydt, *args)`` (for ``make_solver(..., inplace=True)`` from njit code).

(a) Constant-friction characteristic, de Ryck et al. Eqs. 10-11:
    ``X' = Y cos α, Y' = -Y sin α, α' = R - cos α`` from ``(0, 1, 0)``, terminal
    event ``α = π/2``.  Exact: ``X_t = (1 + arccos(-1/R)/k)/(1 + R)``,
    ``k = sqrt(R² - 1)`` (Eq. 14, ``Λ = 1/X_t``).
(b) Arenstorf orbit, Hairer, Nørsett & Wanner I, Sect. II.0, Eq. (0.1): the
    restricted three-body problem, periodic with period ``T``.
"""

import math

import numpy as np
from numba import njit

HALF_PI = 0.5 * math.pi

# (a) ----------------------------------------------------------------------
CF_R = 1.09
CF_Y0 = (0.0, 1.0, 0.0)
#: Integration bound in s; the event stops the trace at s_t ~ 6.3.
CF_S_MAX = 50.0


def cf_exact(R=CF_R):
    """X at wall tangency, Eq. 14: ``X_t = 1/Λ``."""
    k = math.sqrt((R - 1.0) * (R + 1.0))
    return (1.0 + math.acos(-1.0 / R) / k) / (1.0 + R)


def cf_s_t(R=CF_R):
    """Arc parameter of the tangency point, ``s_t = arccos(-1/R)/k`` (Eq. 13 with α = π/2)."""
    k = math.sqrt((R - 1.0) * (R + 1.0))
    return math.acos(-1.0 / R) / k


@njit(cache=True)
def cf_rhs(t, y, R):
    ca = math.cos(y[2])
    sa = math.sin(y[2])
    return np.array([y[1] * ca, -y[1] * sa, R - ca])


@njit(cache=True)
def cf_rhs_inplace(t, y, dydt, R):
    ca = math.cos(y[2])
    sa = math.sin(y[2])
    dydt[0] = y[1] * ca
    dydt[1] = -y[1] * sa
    dydt[2] = R - ca


@njit(cache=True)
def cf_event(t, y, R):
    return y[2] - HALF_PI


cf_event.terminal = True
cf_event.direction = 1.0
cf_event.py_func.terminal = True
cf_event.py_func.direction = 1.0

# (b) ----------------------------------------------------------------------
AR_MU = 0.012277471
AR_Y0 = (0.994, 0.0, 0.0, -2.00158510637908252240537862224)
AR_T = 17.0652165601579625588917206249


@njit(cache=True)
def arenstorf_rhs(t, y, mu):
    mu1 = 1.0 - mu
    a = y[0] + mu
    b = y[0] - mu1
    r1 = a * a + y[1] * y[1]
    r2 = b * b + y[1] * y[1]
    d1 = r1 * math.sqrt(r1)
    d2 = r2 * math.sqrt(r2)
    return np.array([
        y[2],
        y[3],
        y[0] + 2.0 * y[3] - mu1 * a / d1 - mu * b / d2,
        y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - mu * y[1] / d2,
    ])


@njit(inline="always")
def arenstorf_f(y0, y1, y2, y3, mu):
    """The formulas of arenstorf_rhs on the four components, for the compiled forms
    (in place, the cfuncs of the peers, the scalar floor of ``_floor.py``)."""
    mu1 = 1.0 - mu
    a = y0 + mu
    b = y0 - mu1
    r1 = a * a + y1 * y1
    r2 = b * b + y1 * y1
    d1 = r1 * math.sqrt(r1)
    d2 = r2 * math.sqrt(r2)
    return (y2, y3, y0 + 2.0 * y3 - mu1 * a / d1 - mu * b / d2,
            y1 - 2.0 * y2 - mu1 * y1 / d1 - mu * y1 / d2)


@njit(cache=True)
def arenstorf_rhs_inplace(t, y, dydt, mu):
    dydt[0], dydt[1], dydt[2], dydt[3] = arenstorf_f(y[0], y[1], y[2], y[3], mu)

# (c) ----------------------------------------------------------------------
# Pendulum, y = (angle, angular velocity): the 2-D problem of the per-step cost
# (issue 15), from rest at 1 rad over 10 time units.
PEND_Y0 = (1.0, 0.0)
PEND_T = 10.0


@njit(cache=True)
def pendulum_rhs(t, y):
    return np.array([y[1], -math.sin(y[0])])


@njit(cache=True)
def pendulum_rhs_inplace(t, y, dydt):
    dydt[0] = y[1]
    dydt[1] = -math.sin(y[0])


# scipy's fastest form of the same right-hand sides: plain Python returning a list
# (scipy wraps fun in np.asarray; no numpy temporaries inside).

def cf_rhs_list(t, y, R):
    ca = math.cos(y[2])
    return [y[1] * ca, -y[1] * math.sin(y[2]), R - ca]


def cf_event_py(t, y, R):
    return y[2] - HALF_PI


cf_event_py.terminal = True
cf_event_py.direction = 1.0


def arenstorf_rhs_list(t, y, mu):
    mu1 = 1.0 - mu
    a = y[0] + mu
    b = y[0] - mu1
    r1 = a * a + y[1] * y[1]
    r2 = b * b + y[1] * y[1]
    d1 = r1 * math.sqrt(r1)
    d2 = r2 * math.sqrt(r2)
    return [y[2], y[3], y[0] + 2.0 * y[3] - mu1 * a / d1 - mu * b / d2,
            y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - mu * y[1] / d2]
