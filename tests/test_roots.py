"""The compiled Brent root finder (``_numerics.roots``), shared by the event
location of the integrator and the physics shootings, against scipy's brentq."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.optimize import brentq as scipy_brentq

from granflow_fast._numerics import roots


@njit(cache=True)
def cubic(x, args):
    return x ** 3 - args[0] * x - args[1]


@njit(cache=True)
def cos_minus(x, args):
    return math.cos(x) - args[0] * x


@njit(cache=True)
def nan_right(x, args):
    return math.nan if x > args[0] else -1.0


BRENT_CUBIC = roots.make_brentq(cubic)
BRENT_COS = roots.make_brentq(cos_minus)
BRENT_NAN = roots.make_brentq(nan_right)


@pytest.mark.parametrize("xtol, rtol", [(1e-12, 4 * np.finfo(float).eps),
                                        (1e-6, 1e-10), (0.0, 1e-14)])
def test_roots_agree_with_scipy(xtol, rtol):
    for brent, f, args, a, b in [(BRENT_CUBIC, cubic, (2.0, 5.0), 2.0, 3.0),
                                 (BRENT_COS, cos_minus, (1.0,), 0.0, 1.0),
                                 (BRENT_COS, cos_minus, (3.0,), 0.0, 2.0)]:
        root, status, n_eval = brent(a, b, np.array(args), xtol, rtol)
        ref = scipy_brentq(lambda x: f.py_func(x, args), a, b, xtol=max(xtol, 1e-300),
                           rtol=rtol)
        assert status == roots.CONVERGED
        # both are within their tolerance of the true root
        tol = 2 * (xtol + rtol * abs(ref)) + 8 * np.finfo(float).eps * abs(ref)
        assert abs(root - ref) <= tol
        assert n_eval < 60


def test_known_root_to_a_few_ulps():
    root, status, _ = BRENT_CUBIC(2.0, 3.0, np.array([2.0, 5.0]), 0.0, 0.0)
    assert status == roots.CONVERGED
    assert abs(root - 2.0945514815423265) <= 4 * np.spacing(2.0945514815423265)


def test_statuses():
    args = np.array([2.0, 5.0])
    assert BRENT_CUBIC(3.0, 4.0, args, 1e-12, 0.0)[1] == roots.SIGN_ERROR
    root, status, n_eval = BRENT_CUBIC(2.0945514815423265 - 1.0, 3.0, args, 0.0, 0.0)
    assert status == roots.CONVERGED
    # a zero at an end of the bracket is returned at once
    root, status, n_eval = BRENT_CUBIC(-1.0, 1.0, np.array([0.0, 0.0]), 1e-12, 0.0)
    assert status == roots.CONVERGED and n_eval <= 60 and abs(root) < 1e-12
    assert BRENT_NAN(0.0, 1.0, np.array([0.5]), 1e-12, 0.0)[1] == roots.NOT_FINITE


def test_one_step_keeps_a_bracket():
    # brent_step's contract: the new (b, c) bracket the root, and it is done
    # only once |c - b| <= 2 tol.
    f = cubic.py_func
    args = (2.0, 5.0)
    a, b = 2.0, 3.0
    fa, fb = f(a, args), f(b, args)
    c, fc, d, e = a, fa, b - a, b - a
    for _ in range(100):
        a, fa, b, fb, c, fc, d, e, tol, done = roots.brent_step(
            a, fa, b, fb, c, fc, d, e, 1e-13, 0.0)
        if done:
            assert abs(c - b) <= 2 * tol or fb == 0.0
            break
        fb = f(b, args)
        assert (fb > 0) != (fc > 0) or fb == 0 or (fb > 0) != (fa > 0)
    assert done
    assert abs(b - 2.0945514815423265) < 1e-12
