"""Event location: roots, direction, terminal counts, ordering, close roots."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp as scipy_solve_ivp

import _problems as P
from granflow_fast.integrate import solve_ivp
from granflow_fast.integrate import _status, _workspace, ivp

EPS = np.finfo(float).eps
OSC_EVENTS = (P.osc_position, P.osc_velocity, P.osc_clock)


def osc(events, t_end=7.0, rtol=1e-8, **kwargs):
    return solve_ivp(P.oscillator, (0.0, t_end), [1.0, 0.0], args=(1.0,),
                     rtol=rtol, atol=rtol, events=events, **kwargs)


def test_roots_residual_and_accuracy():
    rtol = 1e-8
    res = osc(P.osc_position, t_end=10.0, rtol=rtol, dense_output=True)
    expected = np.pi / 2 + np.pi * np.arange(3)   # zeros of cos t in [0, 10]
    t_ev, y_ev = res.t_events[0], res.y_events[0]
    assert t_ev.shape == (3,) and y_ev.shape == (3, 2)
    # Located on the dense output to a few ulps in t: the event function is
    # then ~ |x'| * 4 eps * t there.
    assert np.all(np.abs(y_ev[:, 0]) <= 8 * EPS * np.abs(t_ev))
    # The root of the numerical solution is within the solution's error of
    # the exact one.
    np.testing.assert_allclose(t_ev, expected, rtol=0, atol=10 * rtol)
    # The state recorded is the dense output there.
    np.testing.assert_allclose(y_ev, res.sol(t_ev).T, rtol=0, atol=1e-15)
    assert res.status == 0 and res.code == 0


def test_matches_scipy_when_roots_are_far_apart():
    res = osc(P.osc_position, t_end=10.0, rtol=1e-6)
    ref = scipy_solve_ivp(lambda t, y: P.oscillator(t, y, 1.0), (0.0, 10.0),
                          [1.0, 0.0], rtol=1e-6, atol=1e-6,
                          events=lambda t, y: y[0])
    np.testing.assert_allclose(res.t_events[0], ref.t_events[0], rtol=1e-9)
    np.testing.assert_allclose(res.y_events[0], ref.y_events[0], atol=1e-9)
    assert res.nfev == ref.nfev   # events cost no extra RHS evaluations


@pytest.mark.parametrize("direction, expected", [
    (-1, np.pi * np.array([0.5, 2.5])),     # cos t decreasing through 0
    (1, np.pi * np.array([1.5, 3.5])),      # increasing
    (0, np.pi * np.array([0.5, 1.5, 2.5, 3.5])),
])
def test_direction(attrs, direction, expected):
    attrs(P.osc_position, direction=direction)
    res = osc(P.osc_position, t_end=12.0)
    np.testing.assert_allclose(res.t_events[0], expected, atol=1e-7)


@pytest.mark.parametrize("terminal, k", [(True, 1), (1, 1), (3, 3)])
def test_terminal_count(attrs, terminal, k):
    attrs(P.osc_position, terminal=terminal)
    res = osc(P.osc_position, t_end=20.0, dense_output=True)
    t_ev = res.t_events[0]
    assert res.status == 1 and res.code == 1 and res.success
    assert res.message == ivp.MESSAGES[1]
    assert len(t_ev) == k
    np.testing.assert_allclose(t_ev[-1], np.pi * (k - 0.5), atol=1e-7)
    # The integration ends at the event, with the state there (scipy).
    assert res.t[-1] == t_ev[-1]
    np.testing.assert_array_equal(res.y[:, -1], res.y_events[0][-1])
    # The last dense segment is truncated at the event and still accurate.
    np.testing.assert_allclose(res.sol(t_ev[-1]), res.y[:, -1], atol=1e-14)
    t_mid = 0.5 * (res.t[-2] + res.t[-1])
    np.testing.assert_allclose(res.sol(t_mid), P.oscillator_exact(t_mid, 1.0),
                               atol=1e-7)


def test_terminal_direction_combined(attrs):
    # Stop at the 2nd *increasing* zero: 3.5 pi.
    attrs(P.osc_position, terminal=2, direction=1)
    res = osc(P.osc_position, t_end=30.0)
    np.testing.assert_allclose(res.t_events[0], np.pi * np.array([1.5, 3.5]),
                               atol=1e-7)
    assert res.status == 1 and res.t[-1] == res.t_events[0][-1]


def test_restart_from_terminal_event_does_not_refire(attrs):
    attrs(P.osc_position, terminal=True)
    first = osc(P.osc_position, t_end=10.0)
    t1, y1 = first.t[-1], first.y[:, -1]
    # The root is reported on the far side of the crossing: the event
    # function already has its new sign (or is 0) there.
    assert y1[0] <= 0
    again = solve_ivp(P.oscillator, (t1, 10.0), y1, args=(1.0,), rtol=1e-8,
                      atol=1e-8, events=P.osc_position)
    np.testing.assert_allclose(again.t_events[0], 1.5 * np.pi, atol=1e-7)


def test_several_events_in_time_order():
    res = osc(OSC_EVENTS, t_end=7.0)
    pos, vel, clock = res.t_events
    np.testing.assert_allclose(pos, np.pi * np.array([0.5, 1.5]), atol=1e-7)
    # x' = -sin t is 0 at t0 = 0: not an event there (see the next test).
    np.testing.assert_allclose(vel, np.pi * np.array([1.0, 2.0]), atol=1e-7)
    np.testing.assert_allclose(clock, [1.6], atol=1e-12)
    assert [y.shape for y in res.y_events] == [(2, 2), (2, 2), (1, 2)]


@pytest.mark.parametrize("n_sub", [1, 8])
def test_terminal_event_stops_before_later_roots_in_the_same_step(attrs,
                                                                  n_sub):
    # One step [0, 2] (first_step = 2, loose tolerance) holds the zero of x
    # at pi/2 = 1.5708 and t = 1.6; with n_sub = 1 even one sub-interval.
    attrs(P.osc_clock, terminal=True)
    res = solve_ivp(P.oscillator, (0.0, 2.0), [1.0, 0.0], args=(1.0,),
                    rtol=0.5, atol=0.5, first_step=2.0, max_step=2.0,
                    events=OSC_EVENTS, n_sub=n_sub)
    assert res.n_steps == 1
    np.testing.assert_allclose(res.t_events[0], [np.pi / 2], atol=2e-2)
    np.testing.assert_allclose(res.t_events[2], [1.6], atol=1e-14)
    assert res.t[-1] == res.t_events[2][0] and res.status == 1
    # Now the earlier root is terminal: the later one is not recorded.
    attrs(P.osc_clock, terminal=False)
    attrs(P.osc_position, terminal=True)
    res = solve_ivp(P.oscillator, (0.0, 2.0), [1.0, 0.0], args=(1.0,),
                    rtol=0.5, atol=0.5, first_step=2.0, max_step=2.0,
                    events=OSC_EVENTS, n_sub=n_sub)
    assert len(res.t_events[0]) == 1 and len(res.t_events[2]) == 0
    assert res.t[-1] == res.t_events[0][0]


def test_event_zero_at_t0_is_not_reported():
    res = osc(OSC_EVENTS, t_end=4.0)
    np.testing.assert_allclose(res.t_events[1], [np.pi], atol=1e-7)
    # scipy 1.17 does report it (its sign test g0 <= 0 <= g1 admits g0 == 0):
    # a deliberate difference, so that a solve restarted at an event does
    # not stop at once.
    ref = scipy_solve_ivp(lambda t, y: P.oscillator(t, y, 1.0), (0.0, 4.0),
                          [1.0, 0.0], rtol=1e-8, atol=1e-8,
                          events=lambda t, y: y[1])
    assert ref.t_events[0][0] == 0.0


def one_step_of_ten(events, n_sub=8):
    # y' = 1 is integrated exactly, so with first_step = 10 the whole
    # interval [0, 10] is a single step.
    return solve_ivp(P.constant, (0.0, 10.0), [0.0], first_step=10.0,
                     events=events, n_sub=n_sub)


def test_two_roots_in_one_step_are_found():
    res = one_step_of_ten((P.two_roots, P.hits_sample))
    assert res.n_steps == 1 and list(res.t) == [0.0, 10.0]
    np.testing.assert_allclose(res.t_events[0], [4.9, 5.1], rtol=0,
                               atol=4 * EPS * 10)
    np.testing.assert_allclose(res.y_events[0][:, 0], [4.9, 5.1], atol=1e-13)
    # scipy compares g only at the ends of the step, g(0) > 0 and g(10) > 0,
    # and misses both (scipy issue 9228).
    ref = scipy_solve_ivp(lambda t, y: np.ones(1), (0.0, 10.0), np.zeros(1),
                          first_step=10.0, events=lambda t, y: P.two_roots(
                              t, y))
    assert len(ref.t) == 2 and ref.t_events[0].size == 0


def test_roots_within_one_sub_interval_are_missed():
    # The documented limit: n_sub = 1 is scipy's end-point test.
    res = one_step_of_ten((P.two_roots, P.hits_sample), n_sub=1)
    assert res.t_events[0].size == 0
    np.testing.assert_allclose(res.t_events[1], [5.0])


@pytest.mark.parametrize("n_sub", [2, 8])
def test_exact_zero_at_a_sample_counts_once(n_sub):
    # t = 5 is a sample point (0 + (k/n_sub)*10 == 5.0 exactly): the zero
    # ends one sub-interval and starts the next; it is counted once.
    res = one_step_of_ten((P.two_roots, P.hits_sample), n_sub=n_sub)
    np.testing.assert_array_equal(res.t_events[1], [5.0])
    np.testing.assert_array_equal(res.y_events[1].shape, (1, 1))


def test_backward_events(attrs):
    attrs(P.osc_position, terminal=2)
    res = solve_ivp(P.oscillator, (0.0, -10.0), [1.0, 0.0], args=(1.0,),
                    rtol=1e-8, atol=1e-8, events=[P.osc_position])
    np.testing.assert_allclose(res.t_events[0], -np.pi * np.array([0.5, 1.5]),
                               atol=1e-7)
    assert res.status == 1 and res.t[-1] == res.t_events[0][-1]


def test_record_capacity_overflow_in_the_kernel():
    # 7 zeros of cos t in [0, 21]; room for 2 records.
    solver = ivp._solver_for(P.oscillator, (P.osc_position,))
    ws = _workspace.allocate(2, 1, 2)
    y0 = np.array([1.0, 0.0])
    status, t, nfev, n_steps, ts, ys, Qs = solver.integrate_dense(
        0.0, 21.0, y0, (1.0,), 1e-8, np.full(2, 1e-8), 0.0, np.inf, 10 ** 5,
        np.zeros(1), np.zeros(1, np.int64), 8, ws)
    assert status == _status.EVENT_OVERFLOW == -4
    assert t == 21.0                        # integration went on to the end
    assert ws.ev_count[0] == 7              # all occurrences counted
    np.testing.assert_allclose(ws.t_ev[0], np.pi * np.array([0.5, 1.5]),
                               atol=1e-7)


def test_record_capacity_overflow_is_hidden_by_the_api(monkeypatch):
    monkeypatch.setattr(ivp, "EVENT_CAPACITY", 2)
    res = osc(P.osc_position, t_end=21.0)
    assert res.code == 0
    np.testing.assert_allclose(res.t_events[0],
                               np.pi * (np.arange(7) + 0.5), atol=1e-7)


def test_record_capacity_overflow_with_several_events(monkeypatch):
    # The rerun with room for every occurrence, and the split of the
    # kernel's one record array into per-event arrays.
    monkeypatch.setattr(ivp, "EVENT_CAPACITY", 2)
    res = osc(OSC_EVENTS, t_end=21.0)
    assert res.code == 0
    pos, vel, clock = res.t_events
    np.testing.assert_allclose(pos, np.pi * (np.arange(7) + 0.5), atol=1e-7)
    np.testing.assert_allclose(vel, np.pi * np.arange(1, 7), atol=1e-7)
    np.testing.assert_allclose(clock, [1.6], atol=1e-12)
    for t, y in zip(res.t_events, res.y_events):
        assert y.shape == (t.size, 2)
    np.testing.assert_allclose(res.y_events[0][:, 0], 0.0, atol=1e-7)
    np.testing.assert_allclose(res.y_events[1][:, 1], 0.0, atol=1e-7)


# Every step is sampled at n_sub + 1 points (there is no screen that could skip
# one): the two cases of issue 15 that a midpoint screen lost, and the
# documented limits, each tested.

@njit(cache=True)
def cubic(t, y):
    """y' = 3t^2 - 3t + 1/2 from 0: y = t (t - 1/2) (t - 1), exactly
    integrated (a cubic), so one step [0, 1] carries it."""
    return np.array([3.0 * t * t - 3.0 * t + 0.5])


@njit(cache=True)
def cubic_event(t, y):
    """y + 0.01: roots of t^3 - 3t^2/2 + t/2 + 0.01 in (0, 1)."""
    return y[0] + 0.01


@njit(cache=True)
def cos_event(t, y):
    """cos(4 pi y) - 1/2: with y = t, roots at t = k/2 +- 1/12."""
    return math.cos(4.0 * math.pi * y[0]) - 0.5


def test_two_roots_of_a_cubic_in_one_step_are_found():
    # Issue 15, case 1: the default finds both (a midpoint screen did not).
    res = solve_ivp(cubic, (0.0, 1.0), [0.0], first_step=1.0, max_step=1.0,
                    events=cubic_event)
    assert res.n_steps == 1
    roots = np.sort(np.roots([1.0, -1.5, 0.5, 0.01]).real)[1:]   # numpy
    np.testing.assert_allclose(res.t_events[0], roots, rtol=0, atol=1e-12)


def test_twenty_roots_in_five_unit_steps_are_found():
    # Issue 15, case 2: four roots per unit step, all found.
    res = solve_ivp(P.constant, (0.0, 5.0), [0.0], first_step=1.0,
                    max_step=1.0, events=cos_event)
    assert res.n_steps == 5
    k = np.arange(10)
    expected = np.sort(np.concatenate([k / 2 + 1 / 12, k / 2 + 5 / 12]))
    np.testing.assert_allclose(res.t_events[0], expected, rtol=0, atol=1e-12)


@njit(cache=True)
def constant_p(t, y, c):
    """y' = 1 (args: the event's coefficients)."""
    return np.ones(1)


@njit(cache=True)
def poly_event(t, y, c):
    """sum_k c[k] y^k (Horner)."""
    acc = 0.0
    for k in range(c.shape[0] - 1, -1, -1):
        acc = acc * y[0] + c[k]
    return acc


@pytest.mark.parametrize("seed", range(6))
def test_reports_one_root_per_sign_change_of_the_samples(seed):
    # The default finds every root that sampling each step at n_sub + 1
    # points finds, and no other: for y = t (integrated exactly) and a
    # random polynomial event, the samples g(t0 + j h / n_sub) are known
    # independently, and each sub-interval with a sign change must hold
    # exactly one reported root, the others none.
    rng = np.random.default_rng(seed)
    c = rng.normal(size=6) * np.array([0.05, 1.0, -3.0, 3.0, -1.0, 0.1])
    h, n_steps, n_sub = 1.0, 4, 8
    res = solve_ivp(constant_p, (0.0, h * n_steps), [0.0], args=(c,),
                    first_step=h, max_step=h, events=poly_event)
    assert res.n_steps == n_steps
    grid = np.arange(n_steps * n_sub + 1) * (h / n_sub)
    g = np.polynomial.polynomial.polyval(grid, c)
    change = (g[:-1] < 0) != (g[1:] < 0)
    found = res.t_events[0]
    in_sub = np.searchsorted(grid, found, side="left") - 1
    assert np.array_equal(np.flatnonzero(change), in_sub), (change, found)
    # ... and each is a root of g.
    np.testing.assert_allclose(np.polynomial.polynomial.polyval(found, c),
                               0.0, atol=1e-10)


@njit(cache=True)
def three_roots(t, y):
    """Roots at 4.6, 4.7 and 4.8, all in the sub-interval [3.75, 5.0] of a
    step [0, 10] with n_sub = 8."""
    return (t - 4.6) * (t - 4.7) * (t - 4.8)


@njit(cache=True)
def touches_zero(t, y):
    """-(t - 3)^2: touches 0 at t = 3 without changing sign."""
    return -(t - 3.0) ** 2


def test_what_can_be_missed():
    # The three limits the docstrings state, on one step [0, 10] with
    # n_sub = 8 (sub-intervals of 1.25):
    # an even number of roots in a sub-interval: none reported;
    res = one_step_of_ten((two_roots_early,))
    assert res.t_events[0].size == 0
    # an odd number: one reported (4.6, 4.7, 4.8 all in [3.75, 5.0]);
    res = one_step_of_ten((three_roots,))
    assert res.t_events[0].size == 1
    assert abs(three_roots.py_func(res.t_events[0][0], None)) < 1e-12
    # a tangential root: missed, unless a sample falls on it (3.75 is a
    # sample, 3.0 is not).
    res = one_step_of_ten((touches_zero,))
    assert res.t_events[0].size == 0


@njit(cache=True)
def two_roots_early(t, y):
    """Roots at 1.4 and 1.6, both in the sub-interval [1.25, 2.5] of a step
    [0, 10] with n_sub = 8."""
    return (t - 1.4) * (t - 1.6)


@njit(cache=True)
def touches_at_sample(t, y):
    """-(t - 3.75)^2: touches 0 at the sample point 3.75 = 3 * 10/8."""
    return -(t - 3.75) ** 2


def test_tangential_root_on_a_sample_is_reported_once():
    res = one_step_of_ten((touches_at_sample,))
    np.testing.assert_array_equal(res.t_events[0], [3.75])


# Edge cases: opposite directions in one step, a root at t_end, NaN events, backward steps.

@njit(cache=True)
def ends(t, y):
    """Zero at t = 0 and t = 10: the ends of the span, in either direction."""
    return t * (t - 10.0)


@njit(cache=True)
def nan_mid(t, y):
    """NaN on (3, 4) (an event undefined in mid-solve); roots at 2 and 6, and a sign change
    (the root 3.5) hidden inside the NaN gap."""
    if 3.0 < t < 4.0:
        return math.nan
    return (t - 2.0) * (t - 3.5) * (t - 6.0)


EDGE_EVENTS = (P.two_roots, ends, nan_mid)


def edge(t_span=(0.0, 10.0), one_step=True, **kwargs):
    # y' = 1: with first_step = the span, the whole span is one step
    h = abs(t_span[1] - t_span[0])
    kw = dict(first_step=h) if one_step else dict(max_step=0.3)
    return solve_ivp(P.constant, t_span, [0.0], events=EDGE_EVENTS, **kw, **kwargs)


def scipy_edge(t_span, event, max_step=np.inf):
    ev = lambda t, y: event(t, y)  # noqa: E731
    for name in ("terminal", "direction"):
        if hasattr(event, name):
            setattr(ev, name, getattr(event, name))
    return scipy_solve_ivp(lambda t, y: np.ones(1), t_span, np.zeros(1), events=ev,
                           max_step=max_step, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("direction, root", [(1, 5.1), (-1, 4.9)])
def test_opposite_directions_in_one_step_under_a_filter(attrs, direction, root):
    # (t - 4.9)(t - 5.1) falls through 0 at 4.9 and rises at 5.1, both inside the one step
    attrs(P.two_roots, direction=direction)
    res = edge()
    assert res.n_steps == 1
    np.testing.assert_allclose(res.t_events[0], [root], rtol=0, atol=4 * EPS * 10)
    np.testing.assert_allclose(res.y_events[0][:, 0], [root], atol=1e-13)
    # terminal: the root of the other direction, earlier in the step, does not stop it
    attrs(P.two_roots, terminal=True)
    res = edge()
    assert res.status == 1 and res.t[-1] == res.t_events[0][-1]
    np.testing.assert_allclose(res.t[-1], root, rtol=0, atol=4 * EPS * 10)


@pytest.mark.parametrize("t_span", [(0.0, 10.0), (10.0, 0.0)], ids=["forward", "backward"])
@pytest.mark.parametrize("one_step", [True, False])
@pytest.mark.parametrize("terminal", [False, True])
def test_root_exactly_at_t_end(attrs, t_span, one_step, terminal):
    # the zero at t0 is not an event (test_event_zero_at_t0_is_not_reported), the one at
    # t_end is: once, at t_end exactly, as scipy reports it (with status 1 if terminal)
    attrs(ends, terminal=terminal)
    res = edge(t_span, one_step)
    t_end = t_span[1]
    np.testing.assert_array_equal(res.t_events[1], [t_end])
    np.testing.assert_allclose(res.y_events[1][:, 0], [t_end - t_span[0]], atol=1e-13)
    assert res.t[-1] == t_end and res.success
    # scipy also reports the zero at t0 (and would stop there if terminal): its event is the
    # root at t_end alone
    at_end = lambda t, y: t - t_end  # noqa: E731
    at_end.terminal = terminal
    ref = scipy_edge(t_span, at_end)
    np.testing.assert_array_equal(ref.t_events[0], [t_end])
    assert res.status == ref.status == (1 if terminal else 0)


@pytest.mark.parametrize("t_span", [(0.0, 10.0), (10.0, 0.0)], ids=["forward", "backward"])
@pytest.mark.parametrize("one_step", [True, False])
def test_event_nan_in_mid_solve(t_span, one_step):
    # the roots where the event is defined are found, to the last bits; none is reported
    # where it is NaN (the sign change hidden in the gap cannot be located); the solve
    # itself is not affected
    res = edge(t_span, one_step)
    want = [2.0, 6.0] if t_span[1] > t_span[0] else [6.0, 2.0]
    np.testing.assert_allclose(res.t_events[2], want, rtol=0, atol=8 * EPS * 10)
    assert res.status == 0 and res.t[-1] == t_span[1]
    np.testing.assert_allclose(res.y[0], res.t - t_span[0], atol=1e-13)
    # scipy (many steps): the same roots
    ref = scipy_edge(t_span, nan_mid, max_step=0.3)
    np.testing.assert_allclose(res.t_events[2], ref.t_events[0], atol=1e-9)


@pytest.mark.parametrize("direction, roots", [(0, [5.1, 4.9]), (1, [4.9]), (-1, [5.1])])
def test_several_roots_in_one_backward_step(attrs, direction, roots):
    # backward from 10 to 0 in one step: the roots in the order they are met (decreasing
    # t); direction is the sign change in the direction of integration, as in scipy
    # (falling at 5.1, rising at 4.9 when t decreases)
    attrs(P.two_roots, direction=direction)
    res = edge((10.0, 0.0))
    assert res.n_steps == 1
    np.testing.assert_allclose(res.t_events[0], roots, rtol=0, atol=4 * EPS * 10)
    np.testing.assert_allclose(res.y_events[0][:, 0], np.array(roots) - 10.0, atol=1e-13)
    ref = scipy_edge((10.0, 0.0), P.two_roots, max_step=0.3)
    np.testing.assert_allclose(ref.t_events[0], roots, atol=1e-9)
    attrs(P.two_roots, terminal=True)
    res = edge((10.0, 0.0))
    assert res.status == 1 and len(res.t_events[0]) == 1
    np.testing.assert_allclose(res.t[-1], roots[0], rtol=0, atol=4 * EPS * 10)
