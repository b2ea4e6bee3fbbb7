"""Property tests of the integrator (hypothesis): random problems against independent answers.

* Random linear systems ``y' = M y`` against the matrix exponential (scipy.linalg.expm), at
  the end point and on the dense output, forward and backward.
* Random event functions ``g = w·y - c`` on random linear flows, against brute-force dense
  sampling of ``g`` along the solution's dense output (sign changes on a fine grid, refined
  by brentq), with a random ``direction``.

The ``ci`` profile (tests/conftest.py) derandomizes the examples, so a run is reproducible;
``--hypothesis-profile=explore`` draws fresh ones.
"""

import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from numba import njit
from scipy.linalg import expm
from scipy.optimize import brentq

import _problems as P
from granflow_fast.integrate import solve_ivp

#: Global error bound, in units of (atol + rtol max|y|) times the largest amplification
#: max_s ||expm(M s)||_inf of an error made along the way.  Measured: at most 0.27 at the
#: end point and 0.62 on the dense output over 3000 random systems (n <= 4, |M_ij| <= 1,
#: |T| <= 3, rtol 1e-3 ... 1e-11).
GLOBAL_ERROR_FACTOR = 5.0

unit = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@st.composite
def linear_systems(draw):
    n = draw(st.integers(1, 4))
    M = np.array(draw(st.lists(unit, min_size=n * n, max_size=n * n))).reshape(n, n)
    y0 = np.array(draw(st.lists(unit, min_size=n, max_size=n)))
    assume(np.abs(y0).max() > 1e-3)
    T = draw(st.floats(0.1, 3.0)) * draw(st.sampled_from([1.0, -1.0]))
    rtol = 10.0 ** -draw(st.integers(3, 11))
    return M, y0, T, rtol


@given(linear_systems())
def test_random_linear_systems_against_expm(problem):
    M, y0, T, rtol = problem
    atol = 1e-3 * rtol
    res = solve_ivp(P.linear, (0.0, T), y0, args=(M,), rtol=rtol, atol=atol,
                    dense_output=True)
    assert res.success and res.t[-1] == T
    ts = np.linspace(0.0, T, 65)
    # expm(M t_k) = E^k with E = expm(M T/64): one expm, rounding ~64 eps ||.|| (far below
    # the tolerances); a stack of 65 expm calls costs seconds per example
    step = expm(M * (T / 64))
    flows = [np.eye(M.shape[0])]
    for _ in range(64):
        flows.append(step @ flows[-1])
    flows = np.array(flows)
    exact = flows @ y0                                    # (65, n)
    amplification = np.abs(flows).sum(axis=2).max()      # max_s ||expm(M s)||_inf
    bound = GLOBAL_ERROR_FACTOR * (atol + rtol * np.abs(exact).max()) * amplification
    assert np.abs(res.y[:, -1] - exact[-1]).max() <= bound
    assert np.abs(res.sol(ts).T - exact).max() <= bound
    # the dense output reproduces the steps' end points to a few ulps of the numbers it
    # adds, |y_old| + |h| sum|Q| (test_integrator.test_dense_output); the Q themselves carry
    # the rounding of the stage sums, which can exceed sum|Q|: measured up to 17.8 eps
    # times that size over 4000 random systems with zero entries
    sol = res.sol
    size = np.abs(sol.ys[:-1]) + np.abs(np.diff(res.t))[:, None] * np.abs(sol.Qs).sum(axis=2)
    assert np.all(np.abs(sol(res.t[1:]).T - res.y[:, 1:].T) <= 32 * np.finfo(float).eps * size)


@njit(cache=True)
def flow(t, y, M, w):
    """y' = M y (2 x 2)."""
    return np.array([M[0, 0] * y[0] + M[0, 1] * y[1], M[1, 0] * y[0] + M[1, 1] * y[1]])


@njit(cache=True)
def level(t, y, M, w):
    """g = w0 y0 + w1 y1 - w2."""
    return w[0] * y[0] + w[1] * y[1] - w[2]


#: Points of the brute-force sampling of g.
N_SAMPLE = 20_001


def sampled_roots(g, t0, t1, direction):
    """Sign changes of ``g`` on a fine grid from t0 to t1 (in that order), refined."""
    ts = np.linspace(t0, t1, N_SAMPLE)
    gs = g(ts)
    roots = []
    for i in np.nonzero(np.sign(gs[:-1]) * np.sign(gs[1:]) < 0)[0]:
        rising = gs[i] < 0.0
        if direction == 0 or (direction > 0) == rising:
            a, b = sorted((ts[i], ts[i + 1]))
            roots.append(brentq(g, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps))
    return np.array(roots), ts, gs


@given(st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
       st.lists(unit, min_size=2, max_size=2), st.lists(unit, min_size=2, max_size=2),
       st.floats(-0.5, 0.5), st.floats(1.0, 10.0), st.sampled_from([1.0, -1.0]),
       st.sampled_from([-1, 0, 1]))
def test_random_event_functions_against_dense_sampling(m, y0, w, c, T, sign, direction):
    M = np.array(m).reshape(2, 2)
    T = sign * min(T, 8.0 / max(np.abs(M).sum(axis=1).max(), 1e-3))  # growth <= e^8
    y0, wv = np.array(y0), np.array([w[0], w[1], c])
    assume(np.abs(y0).max() > 0.1 and np.abs(wv[:2]).max() > 0.1)
    level.direction = direction
    try:
        res = solve_ivp(flow, (0.0, T), y0, args=(M, wv), rtol=1e-8, atol=1e-10,
                        events=level, dense_output=True)
    finally:
        del level.direction
    assert res.success

    def g(t):
        y = res.sol(t)
        return wv[0] * y[0] + wv[1] * y[1] - wv[2]

    want, ts, gs = sampled_roots(g, 0.0, T, direction)
    # well-posed cases only: transversal roots (no extremum of g within 1e-6 of 0, where
    # a near-touch is a root pair or none depending on rounding), and roots farther apart
    # than a sub-interval of the steps (the documented limit: roots within one of the
    # n_sub = 8 sub-intervals of a step may be missed) and than the sampling grid
    scale = np.abs(gs).max()
    interior = (np.diff(np.sign(np.diff(gs))) != 0)
    assume(not np.any(np.abs(gs[1:-1][interior]) < 1e-6 * scale))
    assume(abs(gs[0]) > 1e-6 * scale)
    all_roots, _, _ = sampled_roots(g, 0.0, T, 0)
    if all_roots.size > 1:
        gap = np.abs(np.diff(all_roots)).min()
        assume(gap > 2 * np.abs(np.diff(res.t)).max() / 8 and gap > 8 * abs(T) / N_SAMPLE)
    got = res.t_events[0]
    assert got.size == want.size, (got, want)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * abs(T))
    # the recorded states are on the level set
    ye = res.y_events[0]
    if got.size:
        resid = ye @ wv[:2] - wv[2]
        assert np.abs(resid).max() <= 1e-12 * max(scale, abs(c), 1.0)
        np.testing.assert_allclose(ye, res.sol(got).T, rtol=0, atol=1e-14 * np.abs(ye).max())


def test_hypothesis_finds_events_at_all():
    # guard against the property test rejecting everything: a fixed oscillatory case
    M = np.array([[0.0, 1.0], [-1.0, 0.0]])
    res = solve_ivp(flow, (0.0, 10.0), np.array([1.0, 0.0]), args=(M, np.array([1.0, 0.0, 0.0])),
                    rtol=1e-10, atol=1e-12, events=level)
    np.testing.assert_allclose(res.t_events[0], math.pi * (np.arange(3) + 0.5), atol=1e-8)
