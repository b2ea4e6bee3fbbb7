"""physics/_native.py: kernels called by address from compiled (parallel) loops.
An exception in the callee, or an address of 0, gives a failed result, never a
zero-filled success."""

import numpy as np
import pytest
from numba import njit, prange, types

from granflow_fast.physics._native import CALLEE_RAISED, NativeFunction

_arr = types.float64[::1]


@njit(cache=True)
def kernel(x, p):
    """(status, value, count): raises for x > 5 (numba supports raise)."""
    if x > 5.0:
        raise ValueError("kernel failed")
    return np.int64(0), x * p[0], np.int64(7)


@njit(cache=True)
def kernel_with_arrays(x):
    if x > 5.0:
        raise ValueError("kernel failed")
    return np.int64(0), np.full(3, x), np.ones((2, 2))


KERNEL = NativeFunction(kernel, (types.float64, _arr),
                        types.Tuple((types.int64, types.float64, types.int64)))
ARRAYS = NativeFunction(kernel_with_arrays, (types.float64,),
                        types.Tuple((types.int64, _arr, types.float64[:, ::1])))
_call = KERNEL.call
_call_arrays = ARRAYS.call


@njit(cache=True)
def serial(addr, xs, p, st, val, cnt):
    for i in range(xs.shape[0]):
        st[i], val[i], cnt[i] = _call(addr, (xs[i], p))


@njit(cache=True, parallel=True)
def parallel(addr, xs, p, st, val, cnt):
    for i in prange(xs.shape[0]):
        st[i], val[i], cnt[i] = _call(addr, (xs[i], p))


@njit(cache=True)
def with_arrays(addr, x):
    st, a, b = _call_arrays(addr, (x,))
    return st, a.size, b.shape[0], b.shape[1], a.sum()


@pytest.mark.parametrize("loop", [serial, parallel])
def test_a_raising_callee_gives_a_failed_result(loop):
    xs = np.arange(10.0)
    st = np.full(10, 99, dtype=np.int64)
    val = np.zeros(10)
    cnt = np.zeros(10, dtype=np.int64)
    loop(KERNEL.address(), xs, np.array([2.0]), st, val, cnt)
    ok = xs <= 5.0
    # Where the callee returned: its result.
    np.testing.assert_array_equal(st[ok], 0)
    np.testing.assert_array_equal(val[ok], 2.0 * xs[ok])
    np.testing.assert_array_equal(cnt[ok], 7)
    # Where it raised: every integer CALLEE_RAISED, every float NaN (the
    # C-wrapper call this replaced returned (0, 0.0, 0) here).
    assert np.all(st[~ok] == CALLEE_RAISED) and np.all(cnt[~ok] == CALLEE_RAISED)
    assert np.all(np.isnan(val[~ok]))


def test_a_zero_address_gives_a_failed_result():
    st = np.zeros(2, dtype=np.int64)
    val = np.zeros(2)
    cnt = np.zeros(2, dtype=np.int64)
    serial(0, np.array([1.0, 2.0]), np.array([2.0]), st, val, cnt)
    assert np.all(st == CALLEE_RAISED) and np.all(np.isnan(val))


def test_a_failed_result_has_empty_arrays():
    assert with_arrays(ARRAYS.address(), 2.0) == (0, 3, 2, 2, 6.0)
    assert with_arrays(ARRAYS.address(), 9.0) == (CALLEE_RAISED, 0, 0, 0, 0.0)


def test_the_address_is_checked_against_the_declared_signature():
    wrong = NativeFunction(kernel, (types.float64, _arr),
                           types.Tuple((types.int64, types.float64)))
    with pytest.raises(RuntimeError, match="now returns"):
        wrong.address()
    assert KERNEL.address() > 0


def test_the_arguments_are_checked_when_compiling():
    @njit
    def wrong_args(addr):
        return _call(addr, (1.0, 2.0))   # p must be an array

    with pytest.raises(Exception, match="do not match"):
        wrong_args(KERNEL.address())
