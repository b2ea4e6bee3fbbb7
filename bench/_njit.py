"""njit loops shared by the benchmarks: many solves in one compiled call, and a timed unit
of such calls (the Python call's overhead is then negligible)."""

import time

import numpy as np
from numba import njit


def make_solve_loop(integrate):
    """``solve_loop(nrep, t_bound, y0, args, rtol, atol, direction, terminal, n_sub, ws)``:
    ``nrep`` solves by a :func:`make_solver` ``integrate`` kernel from t = 0; returns
    (accepted steps, nfev, a checksum), summed over the solves."""
    @njit
    def solve_loop(nrep, t_bound, y0, args, rtol, atol, direction, terminal, n_sub, ws):
        steps = 0
        nfev = 0
        acc = 0.0
        for _ in range(nrep):
            st, t, nf, ns = integrate(0.0, t_bound, y0, args, rtol, atol, 0.0, np.inf,
                                      10_000_000, direction, terminal, n_sub, ws)
            steps += ns
            nfev += nf
            acc += ws.y[0] + st
        return steps, nfev, acc
    return solve_loop


def njit_unit(fn, *args, seconds=0.01):
    """A zero-argument call of ``fn(nrep, *args)`` lasting about ``seconds``, and nrep."""
    fn(1, *args)
    nrep = 1
    while True:
        t = time.perf_counter()
        fn(nrep, *args)
        el = time.perf_counter() - t
        if el > 0.2 * seconds:
            break
        nrep *= 4
    nrep = max(1, int(nrep * seconds / el))
    return (lambda: fn(nrep, *args)), nrep
