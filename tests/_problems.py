"""Test problems shared by the integrator tests, with their exact solutions.

Every distinct (fun, events) pair costs a few seconds of numba compilation per
test process, so the test files reuse these few functions.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True)
def gauss(t, y):
    """y' = -t y, so y = y0 exp(-t**2 / 2)."""
    return -t * y


def gauss_exact(t, y0):
    return np.multiply.outer(y0, np.exp(-np.asarray(t) ** 2 / 2))


@njit(cache=True)
def oscillator(t, y, omega):
    """Harmonic oscillator x'' = -omega**2 x as y = (x, x')."""
    return np.array([y[1], -omega * omega * y[0]])


def oscillator_exact(t, omega):
    # From y0 = (1, 0): x = cos(omega t), x' = -omega sin(omega t).
    t = np.asarray(t)
    return np.array([np.cos(omega * t), -omega * np.sin(omega * t)])


@njit(cache=True)
def linear(t, y, M):
    """y' = M y, so y = expm(M t) y0."""
    n = y.shape[0]
    out = np.zeros(n)
    for i in range(n):
        for j in range(n):
            out[i] += M[i, j] * y[j]
    return out


@njit(cache=True)
def riccati(t, y):
    """y' = y**2, so y = y0 / (1 - y0 t): blows up at t = 1/y0."""
    return y * y


@njit(cache=True)
def arenstorf(t, y):
    """Restricted three-body problem (Hairer, Nørsett & Wanner I, Sect. II.0,
    Eq. 0.1); periodic from ARENSTORF_Y0 with period ARENSTORF_T."""
    mu = 0.012277471
    mp = 1 - mu
    d1 = ((y[0] + mu) ** 2 + y[1] ** 2) ** 1.5
    d2 = ((y[0] - mp) ** 2 + y[1] ** 2) ** 1.5
    return np.array([
        y[2], y[3],
        y[0] + 2 * y[3] - mp * (y[0] + mu) / d1 - mu * (y[0] - mp) / d2,
        y[1] - 2 * y[2] - mp * y[1] / d1 - mu * y[1] / d2])


ARENSTORF_Y0 = np.array([0.994, 0.0, 0.0, -2.00158510637908252240537862224])
ARENSTORF_T = 17.0652165601579625588917206249


@njit(cache=True)
def nan_beyond(t, y, t_nan):
    """y' = -y, but NaN for t > t_nan (a RHS that leaves its domain)."""
    if t > t_nan:
        return np.full(y.shape[0], np.nan)
    return -y


@njit(cache=True)
def constant(t, y):
    """y' = 1: every step is exact, so steps grow by MAX_FACTOR."""
    return np.ones(y.shape[0])


# Events of the oscillator (they take the same args as the RHS).

@njit(cache=True)
def osc_position(t, y, omega):
    """x = 0: at t = (k + 1/2) pi / omega; decreasing for even k."""
    return y[0]


@njit(cache=True)
def osc_velocity(t, y, omega):
    """x' = 0: at t = k pi / omega, including t0 = 0."""
    return y[1]


@njit(cache=True)
def osc_clock(t, y, omega):
    """t = 1.6, a little after the first zero of x at pi/2."""
    return t - 1.6


# Events of y' = 1.

@njit(cache=True)
def two_roots(t, y):
    """Roots at 4.9 and 5.1: in one step of length 10, a sign change of
    neither end (scipy issue 9228)."""
    return (t - 4.9) * (t - 5.1)


@njit(cache=True)
def hits_sample(t, y):
    """Root at t = 5, exactly a sample point of a step [0, 10] with
    n_sub = 8 (0 + (4/8)*10 == 5.0 in floating point)."""
    return t - 5.0


@njit(cache=True)
def char_rhs_inplace(s, y, dyds, R):
    """Constant-friction characteristic system, in place:
    x' = y cos a, y' = -y sin a, a' = R - cos a."""
    a = y[2]
    dyds[0] = y[1] * math.cos(a)
    dyds[1] = -y[1] * math.sin(a)
    dyds[2] = R - math.cos(a)


@njit(cache=True)
def char_rhs(s, y, R):
    """The same system with scipy's signature."""
    a = y[2]
    return np.array([y[1] * math.cos(a), -y[1] * math.sin(a),
                     R - math.cos(a)])
