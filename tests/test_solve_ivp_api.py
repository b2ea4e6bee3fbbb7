"""solve_ivp's interface: validation, failure statuses, result object."""

import warnings

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp as scipy_solve_ivp

import _problems as P
from granflow_fast.integrate import MESSAGES, OdeResult, solve_ivp
from granflow_fast.integrate import _status, ivp


def gauss(**kwargs):
    kwargs.setdefault("y0", [1.0, 2.0])
    return solve_ivp(P.gauss, kwargs.pop("t_span", (0.0, 1.0)),
                     kwargs.pop("y0"), **kwargs)


# --- failures return promptly with a status ---------------------------------

def test_nan_rhs_stops_with_non_finite():
    # NaN beyond t = 0.5: the steps approach 0.5, then the status says why
    # they stopped -- at no more cost than scipy's RK45, which rejects its way
    # to the same point (the time: bench/bench_failures.py).
    res = solve_ivp(P.nan_beyond, (0.0, 1.0), [1.0], args=(0.5,))
    ref = scipy_solve_ivp(P.nan_beyond.py_func, (0.0, 1.0), [1.0], args=(0.5,))
    assert ref.status == -1 and res.nfev <= ref.nfev
    assert res.code == _status.NON_FINITE == -3
    assert res.status == -1 and not res.success
    assert "non-finite" in res.message and res.message == MESSAGES[-3]
    assert res.t[-1] <= 0.5 and np.all(np.isfinite(res.y))
    np.testing.assert_allclose(res.y[0, -1], np.exp(-res.t[-1]), rtol=1e-3)


def test_nan_at_t0():
    res = solve_ivp(P.nan_beyond, (0.0, 1.0), [1.0], args=(-1.0,))
    assert res.code == -3 and res.nfev == 1 and list(res.t) == [0.0]


def test_max_steps():
    res = gauss(t_span=(0.0, 10.0), rtol=1e-10, max_steps=5)
    assert res.code == _status.MAX_STEPS_REACHED == -2 and res.status == -1
    assert len(res.t) == 6 and res.n_steps == 5 and res.t[-1] < 10.0
    assert "max_steps" in res.message


def test_step_underflow_past_blow_up():
    # y' = y**2, y(0) = 1 blows up at t = 1.
    res = solve_ivp(P.riccati, (0.0, 2.0), [1.0])
    assert res.code == _status.STEP_UNDERFLOW == -1 and res.status == -1
    assert res.message == MESSAGES[-1] == (
        "Required step size is less than spacing between numbers.")
    assert 0.999 < res.t[-1] < 1.0
    ref = scipy_solve_ivp(lambda t, y: y * y, (0.0, 2.0), [1.0])
    assert ref.status == -1
    assert ref.t[-1] == pytest.approx(res.t[-1], rel=1e-9)


def test_t0_equals_t1():
    res = gauss(t_span=(2.0, 2.0), dense_output=True, events=P.two_roots)
    assert res.code == 0 and res.success and res.nfev == 0
    np.testing.assert_array_equal(res.t, [2.0])
    np.testing.assert_array_equal(res.y, [[1.0], [2.0]])
    np.testing.assert_array_equal(res.sol(2.0), [1.0, 2.0])
    assert [t.size for t in res.t_events] == [0]


# --- result object -----------------------------------------------------------

def test_result_fields():
    res = gauss(t_span=(0.0, 2.0), rtol=1e-6)
    assert isinstance(res, OdeResult) and isinstance(res, dict)
    assert res.t is res["t"]
    assert res.y.shape == (2, res.t.size)
    assert res.sol is None and res.t_events is None and res.y_events is None
    assert res.njev == 0 and res.nlu == 0 and res.status == 0
    assert res.message == MESSAGES[0] and res.success is True
    assert set(res) >= {"t", "y", "sol", "t_events", "y_events", "nfev",
                        "njev", "nlu", "status", "message", "success",
                        "code"}
    assert "nfev" in repr(res)
    with pytest.raises(AttributeError):
        res.no_such_field


def test_events_list_given_but_empty():
    res = gauss(events=[])
    assert res.t_events == [] and res.y_events == []


def test_scalar_and_array_atol_agree_and_args_pass_through():
    a = solve_ivp(P.oscillator, (0.0, 3.0), [1.0, 0.0], args=(3.0,),
                  atol=1e-7)
    b = solve_ivp(P.oscillator, (0.0, 3.0), np.array([1.0, 0.0]),
                  args=[3.0], atol=np.array([1e-7, 1e-7]))
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_allclose(a.y[0, -1], np.cos(9.0), atol=1e-2)


def test_first_step_and_max_step():
    res = gauss(t_span=(0.0, 1.0), first_step=1e-3, max_step=0.05)
    assert res.t[1] == 1e-3
    assert np.all(np.diff(res.t) <= 0.05 * (1 + 1e-12))   # t rounding


def test_rtol_floor_warns_like_scipy():
    with pytest.warns(UserWarning, match="rtol"):
        res = gauss(rtol=1e-20, atol=1e-20)
    floor = gauss(rtol=100 * np.finfo(float).eps, atol=1e-20)
    np.testing.assert_array_equal(res.y, floor.y)


def test_kernel_is_memoised():
    # the same compiled kernel serves the next call (its cost: bench/bench_failures.py)
    gauss()
    key = [k for k in ivp._KERNELS if k[0] is P.gauss and k[1] == () and not k[2]]
    assert len(key) == 1
    found = ivp._KERNELS[key[0]]
    gauss(t_span=(0.0, 2.0), y0=[3.0, 4.0])
    assert ivp._KERNELS[key[0]] is found


# --- bad input -----------------------------------------------------------------

@njit
def does_not_compile(t, y):
    return y + "one"


@njit(cache=True)  # and so the solver around it: warm runs skip its compilation
def wrong_shape(t, y):
    return np.zeros(y.shape[0] + 1)


@njit
def event_without_args(t, y):
    return y[0]


def python_function(t, y):
    return -y


@pytest.mark.parametrize("kwargs, match", [
    (dict(y0=[1.0, np.nan]), "finite"),
    (dict(y0=[1.0, np.inf]), "finite"),
    (dict(y0=[[1.0, 2.0]]), "1-D"),
    (dict(y0=1.0), "1-D"),
    (dict(y0=[]), "at least one"),
    (dict(y0=[1j, 2.0]), "real"),
    (dict(y0=["a", "b"]), "real"),
    (dict(rtol=-1e-3), "rtol"),
    (dict(rtol=np.nan), "rtol"),
    (dict(rtol=np.inf), "rtol"),
    (dict(atol=-1e-6), "atol"),
    (dict(atol=[1e-6, -1e-6]), "atol"),
    (dict(atol=np.nan), "atol"),
    (dict(atol=[1e-6, 1e-6, 1e-6]), "atol.*shape"),
    (dict(atol=[[1e-6, 1e-6]]), "atol.*shape"),
    (dict(t_span=(0.0,)), "t_span"),
    (dict(t_span=(0.0, 1.0, 2.0)), "t_span"),
    (dict(t_span=(np.inf, 1.0)), "t_span"),
    (dict(t_span=(0.0, np.nan)), "t_span"),
    (dict(t_span=(np.nan, 1.0)), "t_span"),
    (dict(t_span=("a", 1.0)), "t_span"),
    (dict(t_span=5.0), "t_span"),
    (dict(max_steps=0), "max_steps"),
    (dict(max_steps=2.5), "max_steps"),
    (dict(n_sub=0), "n_sub"),
    (dict(first_step=0.0), "first_step"),
    (dict(first_step=2.0), "first_step"),
    (dict(max_step=0.0), "max_step"),
    (dict(max_step=np.nan), "max_step"),
    (dict(method="RK23"), "method"),
])
def test_bad_input_raises_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gauss(**kwargs)


@njit(cache=True)
def counting_decay(t, y, calls):
    calls[0] += 1
    return -y


@pytest.mark.parametrize("y0", [np.array([1.0, np.nan]), np.array([np.inf]),
                                [1.0, -np.inf]])
@pytest.mark.parametrize("t_end", [1.0, 0.0])
def test_non_finite_y0_raises_before_fun_is_called(y0, t_end):
    # The kernel checks y0 before its first call of fun (a fun may index
    # with int(y[i]), and numba does no bounds checking).
    calls = np.zeros(1, dtype=np.int64)
    with pytest.raises(ValueError, match="`y0` must be finite"):
        solve_ivp(counting_decay, (0.0, t_end), y0, args=(calls,))
    assert calls[0] == 0
    # ... and the pooled workspace is fine for the next call.
    res = solve_ivp(counting_decay, (0.0, 1.0), np.ones(np.size(y0)),
                    args=(calls,), rtol=1e-8, atol=1e-10)
    assert res.success and calls[0] == res.nfev
    np.testing.assert_allclose(res.y[:, -1], np.exp(-1.0), rtol=1e-7)


def test_fun_must_be_njit():
    with pytest.raises(TypeError, match="numba.njit"):
        solve_ivp(python_function, (0.0, 1.0), [1.0])


@pytest.mark.slow  # a failed compilation of the solver costs ~10 s in every process
def test_fun_that_does_not_compile():
    with pytest.raises(TypeError, match="fun could not be compiled"):
        solve_ivp(does_not_compile, (0.0, 1.0), [1.0])


def test_fun_with_wrong_output_shape():
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        solve_ivp(wrong_shape, (0.0, 1.0), [1.0, 2.0])


@pytest.mark.slow  # a failed compilation of the solver costs ~10 s in every process
def test_bad_events():
    with pytest.raises(TypeError, match="event"):
        gauss(events=[lambda t, y: y[0]])
    with pytest.raises(TypeError, match="event 0 could not be compiled"):
        solve_ivp(P.oscillator, (0.0, 1.0), [1.0, 0.0], args=(1.0,),
                  events=event_without_args)


@pytest.mark.parametrize("terminal", [1.5, -1, "yes"])
def test_bad_terminal_attribute(monkeypatch, terminal):
    monkeypatch.setattr(P.two_roots, "terminal", terminal, raising=False)
    with pytest.raises(ValueError, match="terminal"):
        gauss(events=P.two_roots)


def test_args_not_a_sequence():
    with pytest.raises(TypeError, match="args"):
        solve_ivp(P.oscillator, (0.0, 1.0), [1.0, 0.0], args=2.0)


def test_kernel_checks_workspace_shapes():
    solver = ivp._solver_for(P.gauss, ())
    with pytest.raises(ValueError, match="n_events"):
        solver.workspace(2, 1, 4)
    ws = solver.workspace(3, 0, 4)
    with pytest.raises(ValueError, match="workspace"):
        solver.integrate_dense(0.0, 1.0, np.ones(2), (), 1e-3,
                               np.full(2, 1e-6), 0.0, np.inf, 100,
                               np.zeros(0), np.zeros(0, np.int64), 1, ws)
    ws = solver.workspace(2, 0, 4)
    with pytest.raises(ValueError, match="atol"):
        solver.integrate_dense(0.0, 1.0, np.ones(2), (), 1e-3,
                               np.full(3, 1e-6), 0.0, np.inf, 100,
                               np.zeros(0), np.zeros(0, np.int64), 1, ws)


def test_no_warnings_in_a_normal_solve():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gauss(rtol=1e-6)
