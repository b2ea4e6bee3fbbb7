"""The behaviours scipy's own RK45 tests check (scipy/integrate/_ivp/tests/
test_ivp.py), on granflow_fast.integrate.solve_ivp.

Each test says which behaviour it checks.  The problems are scipy's test
problems written as njit functions; the answers are their exact solutions,
or scipy itself run on the same problem.
"""

import math
import warnings

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp as scipy_solve_ivp

from granflow_fast.integrate import solve_ivp

Y0 = np.array([1 / 3, 2 / 9])


@njit(cache=True)
def rational(t, y):
    """scipy's fun_rational; exact solution rational_exact."""
    return np.array([y[1] / t,
                     y[1] * (y[0] + 2 * y[1] - 1) / (t * (y[0] - 1))])


def rational_exact(t):
    t = np.asarray(t, dtype=float)
    return np.array([t / (t + 10), 10 * t / (t + 10) ** 2])


@njit(cache=True)
def crosses_rational_1(t, y):
    return y[0] - y[1] ** 0.7


@njit(cache=True)
def crosses_rational_2(t, y):
    return y[1] ** 0.6 - y[0]


@njit(cache=True)
def clock_7_4(t, y):
    return t - 7.4


def scaled_error(y, y_true, rtol, atol):
    """scipy's compute_error: the RMS over components of the error relative
    to atol + rtol |y_true|, per point."""
    e = (y - y_true) / (atol + rtol * np.abs(y_true))
    return np.linalg.norm(e, axis=0) / np.sqrt(e.shape[0])


EVENTS_12 = (crosses_rational_1, crosses_rational_2)


@pytest.mark.parametrize("t_span, y0", [((5.0, 8.0), Y0),
                                        ((8.0, 5.0), rational_exact(8.0))])
def test_events_in_both_directions_with_every_direction_filter(attrs, t_span,
                                                               y0):
    # Behaviour: events forward and backward, direction 0, +1 and -1; the
    # residual at a root is ~0, and an event without occurrences has
    # y_events of shape (0,), as in scipy.
    forward = t_span[1] > t_span[0]
    res = solve_ivp(rational, t_span, y0, events=EVENTS_12)
    assert res.status == 0
    assert [t.size for t in res.t_events] == [1, 1]
    assert 5.3 < res.t_events[0][0] < 5.7 and 7.3 < res.t_events[1][0] < 7.7
    assert [y.shape for y in res.y_events] == [(1, 2), (1, 2)]
    for ev, t, y in zip(EVENTS_12, res.t_events, res.y_events):
        assert abs(ev(t[0], y[0])) < 1e-12
    # Forward, event 1 rises through 0 and event 2 falls; backward in t,
    # the other way round.
    for d in (1, -1):
        attrs(crosses_rational_1, direction=d)
        attrs(crosses_rational_2, direction=d)
        res = solve_ivp(rational, t_span, y0, events=EVENTS_12)
        first_counts = (d == 1) == forward
        expected = [1, 0] if first_counts else [0, 1]
        assert [t.size for t in res.t_events] == expected
        assert [y.shape for y in res.y_events] == [
            (1, 2) if k else (0,) for k in expected]


def test_terminal_event_stops_and_the_interpolant_stays_accurate():
    # Behaviour: a terminal event (t = 7.4) ends the solve with status 1; the
    # dense output up to it is accurate, and y_events is the solution there.
    res = solve_ivp(rational, (5.0, 8.0), Y0,
                    events=(crosses_rational_1, crosses_rational_2,
                            _terminal(clock_7_4)), dense_output=True)
    assert res.status == 1 and res.message == "A termination event occurred."
    assert [t.size for t in res.t_events] == [1, 0, 1]
    assert res.t_events[2][0] == pytest.approx(7.4, abs=1e-12)
    assert res.t[-1] == res.t_events[2][0]
    tc = np.linspace(res.t[0], res.t[-1])
    assert np.all(scaled_error(res.sol(tc), rational_exact(tc), 1e-3, 1e-6)
                  < 5)
    np.testing.assert_allclose(res.y_events[2][0],
                               rational_exact(res.t_events[2][0]),
                               rtol=1e-3, atol=1e-6)


def _terminal(event, count=True):
    event.terminal = count
    return event


@njit(cache=True)
def harmonic(t, y):
    return np.array([y[1], -y[0]])


@njit(cache=True)
def position(t, y):
    return y[0]


@pytest.mark.parametrize("count", [3, 4])
def test_terminal_count(attrs, count):
    # Behaviour: terminal = k stops at the k-th occurrence.
    attrs(position, terminal=count)
    res = solve_ivp(harmonic, (0.0, 100.0), [1.0, 0.0], events=position)
    assert len(res.t_events[0]) == count == len(res.y_events[0])
    np.testing.assert_allclose(res.y_events[0][:, 0], 0.0, atol=1e-14)
    np.testing.assert_allclose(res.t_events[0],
                               (np.arange(count) + 0.5) * np.pi, atol=1e-2)


@pytest.mark.parametrize("bad", [-1, 3.5])
def test_terminal_none_is_zero_and_bad_counts_raise(attrs, bad):
    # Behaviour: terminal None and 0 are "not terminal"; -1 and 3.5 raise.
    args = (harmonic, (0.0, 100.0), [1.0, 0.0])
    attrs(position, terminal=None)
    res = solve_ivp(*args, events=position)
    attrs(position, terminal=0)
    ref = solve_ivp(*args, events=position)
    np.testing.assert_array_equal(res.t_events[0], ref.t_events[0])
    assert res.t_events[0].size == 32   # zeros of cos t in [0, 100]
    attrs(position, terminal=bad)
    with pytest.raises(ValueError, match="The `terminal` attribute"):
        solve_ivp(*args, events=position)


@pytest.mark.parametrize("t_span", [(5.0, 9.0), (5.0, 1.0)])
def test_max_step(t_span):
    # Behaviour: max_step bounds every step, the ends are t_span, the
    # solution and its interpolant are accurate, sol(t) reproduces y.
    rtol, atol = 1e-3, 1e-6
    res = solve_ivp(rational, t_span, Y0, rtol=rtol, atol=atol, max_step=0.5,
                    dense_output=True)
    assert res.t[0] == t_span[0] and res.t[-1] == t_span[1]
    assert np.all(np.abs(np.diff(res.t)) <= 0.5 + 1e-15)
    assert res.t_events is None and res.success and res.status == 0
    assert np.all(scaled_error(res.y, rational_exact(res.t), rtol, atol) < 5)
    tc = np.linspace(*t_span)
    assert np.all(scaled_error(res.sol(tc), rational_exact(tc), rtol, atol)
                  < 5)
    np.testing.assert_allclose(res.sol(res.t), res.y, rtol=1e-15, atol=1e-15)
    with pytest.raises(ValueError, match="max_step"):
        solve_ivp(rational, t_span, Y0, max_step=-1.0)


def test_a_tiny_max_step_underflows():
    # Behaviour: max_step = 1e-20 gives "step size is less than spacing".
    res = solve_ivp(rational, (5.0, 9.0), Y0, max_step=1e-20, max_steps=10)
    assert not res.success and "step size is less" in res.message
    assert res.n_steps == 1   # the first step succeeds, the second fails


@pytest.mark.parametrize("t_span", [(5.0, 9.0), (5.0, 1.0)])
def test_first_step(t_span):
    # Behaviour: first_step is the first step; a negative one, or one longer
    # than the interval, raises.
    res = solve_ivp(rational, t_span, Y0, rtol=1e-3, atol=1e-6,
                    max_step=0.5, dense_output=True, first_step=0.1)
    assert res.t[0] == t_span[0] and res.t[-1] == t_span[1]
    assert abs(res.t[1] - 5.0) == pytest.approx(0.1, rel=1e-14)
    assert np.all(scaled_error(res.y, rational_exact(res.t), 1e-3, 1e-6) < 5)
    for bad in (-1.0, 5.0):
        with pytest.raises(ValueError, match="first_step"):
            solve_ivp(rational, t_span, Y0, first_step=bad)


@pytest.mark.parametrize("t_span, t_eval", [
    ((5.0, 9.0), np.linspace(5.0, 9.0, 10)),
    ((5.0, 1.0), np.linspace(5.0, 1.0, 10)),
    ((5.0, 9.0), [5, 5.01, 7, 8, 8.01, 9]),
    ((5.0, 1.0), [5, 4.99, 3, 1.5, 1.1, 1.01, 1]),
    ((5.0, 9.0), [5.01, 7, 8, 8.01]),
    ((5.0, 1.0), [4.99, 3, 1.5, 1.1, 1.01]),
])
def test_t_eval(t_span, t_eval):
    # Behaviour: t_eval forward and backward: t is t_eval, y is accurate, and
    # it equals the dense output at those points (scipy evaluates them
    # on the dense output of their step).
    rtol, atol = 1e-3, 1e-6
    res = solve_ivp(rational, t_span, Y0, rtol=rtol, atol=atol, t_eval=t_eval)
    np.testing.assert_array_equal(res.t, t_eval)
    assert res.t_events is None and res.success and res.status == 0
    assert res.sol is None
    assert np.all(scaled_error(res.y, rational_exact(res.t), rtol, atol) < 5)
    dense = solve_ivp(rational, t_span, Y0, rtol=rtol, atol=atol,
                      dense_output=True)
    np.testing.assert_allclose(res.y, dense.sol(res.t), rtol=1e-15,
                               atol=1e-15)
    # ... and agrees with scipy on the same problem and points.
    ref = scipy_solve_ivp(rational.py_func, t_span, Y0, rtol=rtol,
                          atol=atol, t_eval=t_eval)
    np.testing.assert_allclose(res.y, ref.y, rtol=1e-9, atol=1e-12)


def test_t_eval_with_dense_output():
    # Behaviour: dense_output does not change t and y at t_eval.
    t_eval = np.linspace(5.0, 9.0, 10)
    res = solve_ivp(rational, (5.0, 9.0), Y0, t_eval=t_eval)
    res_d = solve_ivp(rational, (5.0, 9.0), Y0, t_eval=t_eval,
                      dense_output=True)
    np.testing.assert_array_equal(res.t, res_d.t)
    np.testing.assert_array_equal(res.y, res_d.y)
    assert res_d.sol is not None and res_d.t_events is None
    np.testing.assert_allclose(res_d.sol(t_eval), res_d.y, rtol=1e-15)


@pytest.mark.parametrize("t_eval, match", [
    ([4.0, 6.0], "not within"),
    ([6.0, 10.0], "not within"),
    ([6.0, 5.5], "properly sorted"),
    ([[6.0, 7.0]], "1-dimensional"),
])
def test_bad_t_eval_raises(t_eval, match):
    # Behaviour: t_eval outside t_span, unsorted or 2-D is a ValueError.
    with pytest.raises(ValueError, match=match):
        solve_ivp(rational, (5.0, 9.0), Y0, t_eval=t_eval)


@njit(cache=True)
def clock_7(t, y):
    return t - 7.0


def test_terminal_event_before_the_first_t_eval_point(attrs):
    # Behaviour: a terminal event before every point of t_eval: t and y are
    # empty, the event is reported.
    attrs(clock_7, terminal=True)
    res = solve_ivp(rational, (5.0, 9.0), Y0, t_eval=np.linspace(7.5, 9, 16),
                    events=clock_7)
    assert res.success and res.status == 1
    assert res.message == "A termination event occurred."
    assert res.t.shape == (0,) and res.y.shape == (2, 0)
    assert res.t_events[0].size == 1 and res.t_events[0][0] == 7.0


def test_t_eval_stops_at_a_terminal_event(attrs):
    # Behaviour: points of t_eval after a terminal event are not reported.
    attrs(clock_7, terminal=True)
    t_eval = np.linspace(5.0, 9.0, 17)
    res = solve_ivp(rational, (5.0, 9.0), Y0, t_eval=t_eval, events=clock_7,
                    rtol=1e-8, atol=1e-10)
    np.testing.assert_array_equal(res.t, t_eval[t_eval <= 7.0])
    np.testing.assert_allclose(res.y, rational_exact(res.t), rtol=1e-7)


def test_zero_length_interval():
    # Behaviour: t0 == t1 returns y0 at t0, and a dense output that is y0
    # everywhere.
    res = solve_ivp(harmonic, (4.0, 4.0), [2.0, 3.0], dense_output=True)
    assert res.success and res.nfev == 0
    np.testing.assert_array_equal(res.sol(4.0), [2.0, 3.0])
    np.testing.assert_array_equal(res.sol([4.0, 5.0, 6.0]),
                                  [[2, 2, 2], [3, 3, 3]])
    res = solve_ivp(harmonic, (0.0, 0.0), np.array([1.0, 0.0]))
    assert res.success and res.y[0, -1] == 1.0


@njit(cache=True)
def zero(t, y):
    return np.zeros_like(y)


def test_zero_right_hand_side():
    # Behaviour: y' = 0 keeps y exactly.
    res = solve_ivp(zero, (0.0, 10.0), np.ones(3))
    assert res.success and res.status == 0
    np.testing.assert_array_equal(res.y, 1.0)


@njit(cache=True)
def sys3(t, w, omega, k, zfinal):
    """scipy's test_args system: a linear oscillator (x, y) and a logistic
    z."""
    return np.array([-omega * w[1], omega * w[0], k * w[2] * (1 - w[2])])


@njit(cache=True)
def sys3_x0(t, w, omega, k, zfinal):
    return w[0]


@njit(cache=True)
def sys3_y0(t, w, omega, k, zfinal):
    return w[1]


@njit(cache=True)
def sys3_zfinal(t, w, omega, k, zfinal):
    return w[2] - zfinal


def test_args_reach_fun_and_every_event(attrs):
    # Behaviour: args are passed to fun and to the events, with the events'
    # direction and terminal attributes.
    attrs(sys3_x0, direction=-1)
    attrs(sys3_y0, direction=1)
    attrs(sys3_zfinal, terminal=True)
    omega, k, tfinal, zfinal = 2.0, 4.0, 5.0, 0.99
    z0 = math.exp(-k * tfinal) / ((1 - zfinal) / zfinal
                                  + math.exp(-k * tfinal))
    sol = solve_ivp(sys3, (0.0, 2 * tfinal), [0.0, -1.0, z0],
                    events=[sys3_x0, sys3_y0, sys3_zfinal], dense_output=True,
                    args=(omega, k, zfinal), rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(sol.t_events[0], [0.5 * np.pi, 1.5 * np.pi],
                               rtol=1e-9)
    np.testing.assert_allclose(sol.t_events[1], [0.25 * np.pi, 1.25 * np.pi],
                               rtol=1e-9)
    np.testing.assert_allclose(sol.t_events[2], [tfinal], rtol=1e-9)
    t = np.linspace(0.0, sol.t_events[2][0], 250)
    w = sol.sol(t)
    exact = np.array([np.sin(omega * t), -np.cos(omega * t),
                      1 / (((1 - z0) / z0) * np.exp(-k * t) + 1)])
    assert np.all(scaled_error(w, exact, 1e-10, 1e-13) < 50)
    np.testing.assert_allclose(sol.sol(sol.t_events[2])[2], [zfinal],
                               rtol=1e-10)


@njit(cache=True)
def scaled(t, y, a):
    return a * y


def test_args_single_value_none_and_list():
    # Behaviour: args that cannot be unpacked get scipy's TypeError; a
    # tuple, a list and None work.
    with pytest.raises(TypeError, match="Supplied 'args' cannot be unpacked"):
        solve_ivp(scaled, (0.0, 0.1), [1.0], args=-1.0)
    for args in ((-1.0,), [-1.0]):
        sol = solve_ivp(scaled, (0.0, 0.1), [1.0], args=args, rtol=1e-10,
                        atol=1e-12)
        assert sol.y[0, -1] == pytest.approx(math.exp(-0.1), rel=1e-9)
    sol = solve_ivp(zero, (0.0, 0.1), [1.0], args=None)
    assert sol.success


@pytest.mark.parametrize("fill", [np.nan, np.inf])
def test_non_finite_initial_state(fill):
    # Behaviour: a NaN or inf in y0 raises scipy's ValueError.
    msg = "All components of the initial state `y0` must be finite."
    with pytest.raises(ValueError, match=msg):
        solve_ivp(zero, (0.0, 10.0), np.full(3, fill))


@njit(cache=True)
def raises_beyond(t, y, t_max):
    """2y, but raises if evaluated beyond t_max (numba supports raise)."""
    if t > t_max:
        raise ValueError("Function was evaluated outside interval")
    return 2.0 * y


def test_t_bound_respected_small_interval():
    # Behaviour: fun is never evaluated beyond t_bound (scipy gh-17341): it
    # raises there, which would propagate.
    res = solve_ivp(raises_beyond, (0.0, 1e-4), np.array([1.0]), args=(1e-4,))
    assert res.success


@njit(cache=True)
def radial(t, p):
    """scipy gh-8848's system, which raises outside t in [-17, 2]."""
    if t < -17 or t > 2:
        raise ValueError("Function was evaluated outside interval")
    r = math.exp(t)
    V = -11 / r + 10 * r / (0.05 + r ** 2)
    return np.array([r * p[1], -2.0 * r * ((-0.2 - V) * p[0] + p[1] / r)])


def test_t_bound_respected_larger_interval():
    # Behaviour: as above, with max_step on a longer interval (scipy
    # gh-8848).
    res = solve_ivp(radial, (-17.0, 2.0), np.array([1.0, -11.0]),
                    max_step=0.03, atol=1e-8, rtol=1e-5)
    assert res.success


@njit(cache=True)
def linear_drift(t, y):
    """Constant rates; raises if evaluated beyond t = 205 (scipy gh-9198)."""
    if t > 205:
        raise ValueError("Called outside interval")
    return np.array([1.73307544e-02, 6.49376470e-06, 0.0, 0.0])


def test_t_bound_respected_with_max_step_the_interval():
    # Behaviour: max_step = t1 - t0 and dense output do not step past t1.
    res = solve_ivp(linear_drift, (100.0, 200.0),
                    np.array([134.08298555, 138.82348612, 100.0, 0.0]),
                    dense_output=True, max_step=100.0)
    assert res.success


@njit(cache=True)
def growth(t, y):
    return np.array([y[0], y[1]])


def test_array_rtol():
    # Behaviour: rtol may be an array (scipy gh-15482), without a warning
    # unless an element is below 100 eps; a tighter rtol is more accurate.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve_ivp(growth, (0.0, 1.0), [1.0, 1.0], rtol=[1e-1, 1e-1])
    err1 = np.linalg.norm(sol.y[:, -1] - math.e)
    with pytest.warns(UserWarning, match="At least one element"):
        sol = solve_ivp(growth, (0.0, 1.0), [1.0, 1.0], rtol=[1e-1, 1e-16])
    err2 = np.linalg.norm(sol.y[:, -1] - math.e)
    assert err2 < err1
    # ... and per component, as scipy: its steps, up to the summation order
    # of the error estimate, which its cancellation amplifies (see
    # test_integrator.test_step_by_step_close_to_stock_scipy).
    for rtol in ([1e-3, 1e-8], [1e-8, 1e-3]):
        res = solve_ivp(growth, (0.0, 1.0), [1.0, 1.0], rtol=rtol)
        ref = scipy_solve_ivp(growth.py_func, (0.0, 1.0), [1.0, 1.0],
                              rtol=rtol)
        assert res.nfev == ref.nfev
        np.testing.assert_allclose(res.t, ref.t, rtol=1e-6)
    with pytest.raises(ValueError, match="rtol.*shape"):
        solve_ivp(growth, (0.0, 1.0), [1.0, 1.0], rtol=[1e-3, 1e-3, 1e-3])


@njit(cache=True)
def decay(t, y):
    return -y


def test_atol_zero_as_in_scipy():
    # Behaviour: atol = 0 is allowed (a purely relative error control) and
    # gives scipy's steps.
    res = solve_ivp(decay, (0.0, 5.0), [1.0, 2.0], rtol=1e-6, atol=0.0)
    ref = scipy_solve_ivp(decay.py_func, (0.0, 5.0), [1.0, 2.0], rtol=1e-6,
                          atol=0.0)
    assert res.success and res.nfev == ref.nfev
    np.testing.assert_allclose(res.t, ref.t, rtol=1e-6)   # summation order
    np.testing.assert_allclose(res.y[:, -1], [math.exp(-5), 2 * math.exp(-5)],
                               rtol=1e-5)
    with pytest.raises(ValueError, match="atol"):
        solve_ivp(decay, (0.0, 5.0), [1.0, 2.0], atol=-1e-6)


@njit(cache=True)
def half_of_one(t, y):
    return y[0] - 0.5


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_infinite_t_span_with_a_terminal_event(attrs, sign):
    # Behaviour: t_span = (0, +-inf) runs until the terminal event, here
    # y = exp(-|t|) = 1/2 at |t| = ln 2.
    attrs(half_of_one, terminal=True)

    @njit
    def fun(t, y):
        return -sign * y

    res = solve_ivp(fun, (0.0, sign * np.inf), [1.0], events=half_of_one,
                    rtol=1e-10, atol=1e-12)
    assert res.status == 1
    assert res.t_events[0][0] == pytest.approx(sign * math.log(2.0),
                                               rel=1e-9)
    def event(t, y):
        return y[0] - 0.5
    event.terminal = True
    ref = scipy_solve_ivp(fun.py_func, (0.0, sign * np.inf), [1.0],
                          events=event, rtol=1e-10, atol=1e-12)
    assert ref.status == 1 and res.nfev == ref.nfev
    # Without a terminal event, max_steps ends it with a status.
    attrs(half_of_one, terminal=False)
    res = solve_ivp(fun, (0.0, sign * np.inf), [1.0], max_steps=50)
    assert res.code == -2 and not res.success
