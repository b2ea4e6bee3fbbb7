"""solve_ivp's reused workspaces: results stay valid, nested calls are safe,
and a call with warm settings allocates no workspace."""

import numpy as np
import pytest
from numba import njit, objmode

import _problems as P
from granflow_fast.integrate import ivp, solve_ivp


def osc(**kwargs):
    return solve_ivp(P.oscillator, kwargs.pop("t_span", (0.0, 10.0)),
                     [1.0, 0.0], args=(1.0,), events=P.osc_position,
                     **kwargs)


def test_results_are_not_overwritten_by_later_calls():
    first = osc(rtol=1e-6)
    kept = [first.t.copy(), first.y.copy(), first.t_events[0].copy(),
            first.y_events[0].copy()]
    for rtol in (1e-3, 1e-9):   # same workspace, other trajectories
        osc(rtol=rtol, t_span=(0.0, 7.0))
    for now, before in zip([first.t, first.y, first.t_events[0],
                            first.y_events[0]], kept):
        np.testing.assert_array_equal(now, before)


def test_warm_call_allocates_no_workspace(monkeypatch):
    # The cost guard of the pool: after a first call, calls with the same
    # (fun, events, n) reuse its workspace.
    osc()
    calls = []

    class Spy(ivp._Slot):
        __slots__ = ()

        def __init__(self, *a):
            calls.append(a)
            super().__init__(*a)

    monkeypatch.setattr(ivp, "_Slot", Spy)
    for rtol in (1e-3, 1e-6, 1e-3):
        osc(rtol=rtol, atol=np.full(2, 1e-8) if rtol == 1e-6 else 1e-6)
    assert calls == []
    key = (P.oscillator, (P.osc_position,), 2, ivp.EVENT_CAPACITY)
    assert len(ivp._POOLS[key]) == 1
    # The spy sees a workspace that is new: another len(y0).
    solve_ivp(P.gauss, (0.0, 1.0), np.ones(7))
    assert calls == [(7, 0, ivp.EVENT_CAPACITY)]


_inner_calls = []


def _inner_solve(k):
    # Called from inside the outer solve's fun: same (fun, events, n) as the
    # outer call, whose workspace is in use.
    res = solve_ivp(decay_nested, (0.0, 0.5), np.array([1.0]), args=(k, 0),
                    events=half, rtol=1e-6)
    _inner_calls.append(res.t_events[0].size)
    return res.y[0, -1]


# cache=True: the solver built around them is cached too (warm runs skip its compilation)
@njit(cache=True)
def decay_nested(t, y, k, depth):
    inner = 0.0
    if depth > 0:
        with objmode(inner="float64"):
            inner = _inner_solve(k)
    return -k * y + 0.0 * inner


@njit(cache=True)
def half(t, y, k, depth):
    return y[0] - 0.5


def test_nested_call_does_not_corrupt_the_outer_one():
    plain = solve_ivp(decay_nested, (0.0, 2.0), np.array([1.0]),
                      args=(2.0, 0), events=half, rtol=1e-6)
    nested = solve_ivp(decay_nested, (0.0, 2.0), np.array([1.0]),
                       args=(2.0, 1), events=half, rtol=1e-6)
    assert len(_inner_calls) == nested.nfev and set(_inner_calls) == {1}
    assert nested.nfev == plain.nfev
    for field in ("t", "y"):
        np.testing.assert_array_equal(nested[field], plain[field])
    np.testing.assert_array_equal(nested.t_events[0], plain.t_events[0])
    np.testing.assert_array_equal(nested.y_events[0], plain.y_events[0])


@njit(cache=True)
def grows(t, y):
    if t > 0.5:
        return np.zeros(y.shape[0] + 1)
    return -y


def test_wrong_length_later_in_the_solve_raises():
    # Right at t0, wrong later: caught in the kernel (numba does no bounds
    # checking), not read out of bounds.
    with pytest.raises(ValueError, match="length differs from len"):
        solve_ivp(grows, (0.0, 1.0), np.array([1.0, 2.0]))


def test_empty_event_list_gives_two_lists():
    res = solve_ivp(P.gauss, (0.0, 1.0), [1.0, 2.0], events=[])
    assert res.t_events == [] and res.y_events == []
    assert res.t_events is not res.y_events


def test_flat_workspace_views_and_lengths():
    # The layout of solve_ivp's two buffers: the views do not overlap (each
    # filled with its own value survives the others), and buffers of the
    # wrong length are refused.
    from granflow_fast.integrate import _workspace
    n, n_ev, cap = 3, 2, 4
    n_float, n_int = _workspace.flat_sizes(n, n_ev, cap)
    fbuf, ibuf = np.zeros(n_float), np.zeros(n_int, dtype=np.int64)
    ws, rtol, atol, direction, terminal = _workspace.flat_views(
        fbuf, ibuf, n, n_ev, cap)
    floats = [a for a in ws if a.dtype == np.float64] + [rtol, atol,
                                                          direction]
    ints = [a for a in ws if a.dtype == np.int64] + [terminal]
    assert sum(a.size for a in floats) == n_float
    assert sum(a.size for a in ints) == n_int
    for k, a in enumerate(floats):
        a.fill(k + 1)
    for k, a in enumerate(ints):
        a.fill(k + 1)
    for k, a in enumerate(floats):
        assert np.all(a == k + 1)
    for k, a in enumerate(ints):
        assert np.all(a == k + 1)
    assert np.all(fbuf > 0) and np.all(ibuf > 0)
    with pytest.raises(ValueError, match="wrong length"):
        _workspace.flat_views(fbuf[:-1], ibuf, n, n_ev, cap)
