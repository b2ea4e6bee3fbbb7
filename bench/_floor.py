"""A floor for the cost of one Dormand–Prince 5(4) step: the step hand-written for one
right-hand side, the state in scalars (registers), with scipy's controller.

No workspace, no arrays, no events, no dense output, no checks: what any RK45 with
scipy's step control must at least compute per accepted step (six RHS evaluations, the
stage combinations, the error norm and one power).  ``bench_integrator.py`` times it
beside the real kernels, on the pendulum (n = 2) and the Arenstorf orbit (n = 4), so that
a missed per-step target can be read against what is reachable on this machine.

The right-hand side is an ``inline="always"`` function ``f(t, y, p)`` of a tuple state
returning a tuple; the states are tuples of n floats, combined component by component.
"""

import math

from numba import njit

# The tableau's coefficients as the compiled step names them (0-based stages).
from granflow_fast.integrate._step import (
    A10, A20, A21, A30, A31, A32, A40, A41, A42, A43, A50, A51, A52, A53, A54,
    B0, B1, B2, B3, B4, B5, C1, C2, C3, C4, C5, E0, E1, E2, E3, E4, E5, E6)

from _problems import arenstorf_f


def make_floor(f, comb, n):
    """``floor(nrep, t_end, y0, p, rtol, atol, h0) -> (steps, y_end)``: ``nrep``
    solves of ``y' = f(t, y, p)`` from 0 to ``t_end`` starting with step ``h0``;
    ``comb(y, h, ks, cs)`` is ``y + h sum_s cs[s] ks[s]`` for states of length ``n``."""
    idx = tuple(range(n))

    @njit
    def floor(nrep, t_end, y0, p, rtol, atol, h0):
        steps = 0
        y = y0
        for _ in range(nrep):
            t = 0.0
            y = y0
            k1 = f(t, y, p)
            h = h0
            rejected = False
            while t < t_end:
                if t + h > t_end:
                    h = t_end - t
                k2 = f(t + C1 * h, comb(y, h, (k1,), (A10,)), p)
                k3 = f(t + C2 * h, comb(y, h, (k1, k2), (A20, A21)), p)
                k4 = f(t + C3 * h, comb(y, h, (k1, k2, k3), (A30, A31, A32)), p)
                k5 = f(t + C4 * h, comb(y, h, (k1, k2, k3, k4), (A40, A41, A42, A43)),
                       p)
                k6 = f(t + h, comb(y, h, (k1, k2, k3, k4, k5), (A50, A51, A52, A53, A54)),
                       p)
                y_new = comb(y, h, (k1, k2, k3, k4, k5, k6), (B0, B1, B2, B3, B4, B5))
                k7 = f(t + h, y_new, p)
                err = _norm(y, y_new, h, (k1, k2, k3, k4, k5, k6, k7), rtol, atol, idx)
                if err < 1.0:
                    factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.2)
                    if rejected:
                        factor = min(1.0, factor)
                    t += h
                    y = y_new
                    k1 = k7
                    h *= factor
                    rejected = False
                    steps += 1
                else:
                    h *= max(0.2, 0.9 * err ** -0.2)
                    rejected = True
        return steps, y

    return floor


@njit(inline="always")
def _dot(ks, cs, i):
    acc = ks[0][i] * cs[0]
    for s in range(1, len(ks)):
        acc += ks[s][i] * cs[s]
    return acc


@njit(inline="always")
def comb2(y, h, ks, cs):
    return (y[0] + h * _dot(ks, cs, 0), y[1] + h * _dot(ks, cs, 1))


@njit(inline="always")
def comb4(y, h, ks, cs):
    return (y[0] + h * _dot(ks, cs, 0), y[1] + h * _dot(ks, cs, 1),
            y[2] + h * _dot(ks, cs, 2), y[3] + h * _dot(ks, cs, 3))


@njit(inline="always")
def _norm(y, y_new, h, ks, rtol, atol, idx):
    acc = 0.0
    for i in idx:
        e = h * _dot(ks, (E0, E1, E2, E3, E4, E5, E6), i)
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        acc += (e / scale) ** 2
    return math.sqrt(acc / len(idx))


@njit(inline="always")
def pendulum(t, y, p):
    """The pendulum of ``_problems.pendulum_rhs`` on a tuple state."""
    return (y[1], -math.sin(y[0]))


@njit(inline="always")
def arenstorf(t, y, mu):
    """The Arenstorf orbit of ``_problems.arenstorf_rhs`` on a tuple state."""
    return arenstorf_f(y[0], y[1], y[2], y[3], mu)


pendulum_floor = make_floor(pendulum, comb2, 2)
arenstorf_floor = make_floor(arenstorf, comb4, 4)
