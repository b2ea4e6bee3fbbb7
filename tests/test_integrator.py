"""The compiled Dormand–Prince integrator against exact solutions and scipy."""

import numpy as np
import pytest
from numba import njit
from numba.core.runtime import _nrt_python
from scipy.integrate import RK45
from scipy.integrate import solve_ivp as scipy_solve_ivp
from scipy.linalg import expm

import _problems as P
from granflow_fast.integrate import make_solver, solve_ivp
from granflow_fast.integrate import _dense, _workspace, ivp

EPS = np.finfo(float).eps
M_LINEAR = np.array([[-0.5, 2.0], [-3.0, -0.5]])   # decaying spiral


def linear_exact(t, y0):
    # expm(M t) y0 by eigen-decomposition, vectorised over t; checked against
    # scipy.linalg.expm in test_linear_exact_solution.
    lam, V = np.linalg.eig(M_LINEAR)
    c = np.linalg.solve(V, y0)
    t = np.atleast_1d(t)
    return (V @ (c[:, None] * np.exp(np.outer(lam, t)))).real


def test_linear_exact_solution():
    y0 = np.array([1.0, 1.0])
    for t in (-1.0, 0.0, 0.7, 3.0):
        np.testing.assert_allclose(linear_exact(t, y0)[:, 0],
                                   expm(M_LINEAR * t) @ y0, rtol=0, atol=1e-13)


# name: (fun, y0, args, exact(t), t_end)
ANALYTIC = {
    "gauss": (P.gauss, np.array([1.0, -2.0]), (),
              lambda t: P.gauss_exact(t, np.array([1.0, -2.0])), 3.0),
    "oscillator": (P.oscillator, np.array([1.0, 0.0]), (2.0,),
                   lambda t: P.oscillator_exact(t, 2.0), 4.0),
    "linear": (P.linear, np.array([1.0, 1.0]), (M_LINEAR,),
               lambda t: linear_exact(t, np.array([1.0, 1.0])), 3.0),
    # Forward only up to 0.9 of the blow-up time t = 1.
    "riccati": (P.riccati, np.array([1.0]), (),
                lambda t: (1.0 / (1.0 - np.asarray(t)))[None], 0.9),
}


def scaled_error(y, y_true, rtol, atol):
    # scipy's test_ivp.compute_error: RMS over components of the error in
    # units of the tolerance, at each point.
    e = (y - y_true) / (atol + rtol * np.abs(y_true))
    return np.sqrt(np.mean(e ** 2, axis=0))


@pytest.mark.parametrize("rtol", [1e-3, 1e-6, 1e-8, 1e-10])
@pytest.mark.parametrize("backward", [False, True])
@pytest.mark.parametrize("name", list(ANALYTIC))
def test_analytic_solutions(name, backward, rtol):
    fun, y0, args, exact, t_end = ANALYTIC[name]
    if backward:
        t_end = -1.0 if name == "linear" else -t_end   # linear grows backward
    atol = rtol
    res = solve_ivp(fun, (0.0, t_end), y0, args=args, rtol=rtol, atol=atol)
    assert res.success and res.code == 0
    assert res.t[-1] == t_end
    assert np.all(scaled_error(res.y, exact(res.t), rtol, atol) < 5)


def test_riccati_backward_long():
    # y = 1 / (1 - t) decays backward: error relative to |y| stays bounded.
    res = solve_ivp(P.riccati, (0.0, -50.0), [1.0], rtol=1e-8, atol=1e-12)
    y_true = 1.0 / (1.0 - res.t)
    assert np.all(scaled_error(res.y, y_true[None], 1e-8, 1e-12) < 5)


def _fixed_step_error(h, t_end=2.0):
    # Constant steps from the adaptive kernel: a tolerance that accepts every
    # step (atol huge) and max_step = first_step = h.
    solver = ivp._solver_for(P.oscillator, ())
    ws = _workspace.allocate(2, 0, 0)
    y0 = np.array([1.0, 0.0])
    out = solver.integrate_dense(0.0, t_end, y0, (1.0,), 1.0,
                                 np.full(2, 1e30), h, h, 10 ** 6, np.zeros(0),
                                 np.zeros(0, np.int64), 1, ws)
    ts = out[4]
    steps = np.diff(ts)
    assert np.allclose(steps[:-1], h, rtol=1e-12, atol=0)
    return np.max(np.abs(ws.y - P.oscillator_exact(t_end, 1.0)))


def test_convergence_order_is_five():
    hs = np.array([0.2, 0.1, 0.05, 0.025])
    errors = np.array([_fixed_step_error(h) for h in hs])
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert abs(slope - 5) < 0.5, slope


# --- agreement with scipy -------------------------------------------------

def _seq_dot(M, v):
    # M @ v summed left to right over v's index, as the kernels do (scipy
    # lets BLAS choose the order).
    out = np.zeros(M.shape[0])
    for j in range(M.shape[1]):
        out = out + M[:, j] * v[j]
    return out


def _seq_norm(x):
    return np.sqrt(sum(float(v) * float(v) for v in x)) / x.size ** 0.5


def _seq_rk_step(fun, t, y, f, h, A, B, C, K):
    # scipy.integrate._ivp.rk.rk_step with _seq_dot for np.dot.
    K[0] = f
    for s, (a, c) in enumerate(zip(A[1:], C[1:]), start=1):
        dy = _seq_dot(K[:s].T, a[:s]) * h
        K[s] = fun(t + c * h, y + dy)
    y_new = y + h * _seq_dot(K[:-1].T, B)
    f_new = fun(t + h, y_new)
    K[-1] = f_new
    return y_new, f_new


class SequentialRK45(RK45):
    """scipy's RK45 with every dot product and norm summed in a fixed order.

    The error estimate h * K.T @ E is a difference of nearly equal numbers,
    so the summation order BLAS happens to use changes it in the ~8th digit at
    tight tolerances, and through h ~ err**-0.2 the whole step sequence.  With
    the order fixed, scipy's algorithm and the kernels agree to the last bit.
    """

    def _estimate_error(self, K, h):
        return _seq_dot(K.T, self.E) * h


@pytest.fixture
def sequential_scipy(monkeypatch):
    import scipy.integrate._ivp.common as common
    import scipy.integrate._ivp.rk as rk
    monkeypatch.setattr(rk, "rk_step", _seq_rk_step)
    monkeypatch.setattr(rk, "norm", _seq_norm)
    monkeypatch.setattr(common, "norm", _seq_norm)
    return SequentialRK45


def _scipy_steps(cls, fun, t0, y0, t_bound, args, n_max, **options):
    solver = cls(lambda t, y: fun(t, y, *args), t0, y0, t_bound, **options)
    ts, ys, nfevs = [t0], [np.array(y0, dtype=float)], [solver.nfev]
    while solver.status == "running" and len(ts) <= n_max:
        solver.step()
        ts.append(solver.t)
        ys.append(solver.y.copy())
        nfevs.append(solver.nfev)
    return np.array(ts), np.array(ys), np.array(nfevs)


def _our_steps(fun, t0, y0, t_bound, args, n_steps, rtol, atol, max_step):
    solver = ivp._solver_for(fun, ())
    y0 = np.asarray(y0, dtype=float)
    ws = _workspace.allocate(y0.size, 0, 0)
    status, t, nfev, n, ts, ys, Qs = solver.integrate_dense(
        t0, t_bound, y0, args, rtol, np.full(y0.size, atol), 0.0, max_step,
        n_steps, np.zeros(0), np.zeros(0, np.int64), 1, ws)
    return ts, ys, nfev


STEP_CASES = [
    # fun, y0, t_bound, args, rtol, max_step
    (P.gauss, [1.0, -2.0], 5.0, (), 1e-6, np.inf),
    (P.oscillator, [1.0, 0.0], 10.0, (2.0,), 1e-6, 0.3),     # max_step binds
    (P.oscillator, [1.0, 0.0], -10.0, (2.0,), 1e-9, np.inf),  # backward
    (P.arenstorf, P.ARENSTORF_Y0, P.ARENSTORF_T, (), 1e-3, np.inf),  # rejects
    (P.arenstorf, P.ARENSTORF_Y0, -P.ARENSTORF_T, (), 1e-7, np.inf),
]


@pytest.mark.parametrize("case", range(len(STEP_CASES)))
def test_step_by_step_identical_to_scipy_algorithm(case, sequential_scipy):
    fun, y0, t_bound, args, rtol, max_step = STEP_CASES[case]
    atol = rtol * 1e-3
    n = 60
    ts_ref, ys_ref, nfev_ref = _scipy_steps(
        sequential_scipy, fun, 0.0, y0, t_bound, args, n, rtol=rtol,
        atol=atol, max_step=max_step)
    n = len(ts_ref) - 1
    ts, ys, _ = _our_steps(fun, 0.0, y0, t_bound, args, n, rtol, atol,
                           max_step)
    assert len(ts) == len(ts_ref)
    np.testing.assert_allclose(ts, ts_ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.diff(ts), np.diff(ts_ref), rtol=1e-12,
                               atol=0)
    np.testing.assert_allclose(ys, ys_ref, rtol=1e-12,
                               atol=1e-12 * np.abs(ys_ref).max())
    # Same trial steps, rejected ones included: nfev after every prefix.
    for k in (1, n // 2, n):
        assert _our_steps(fun, 0.0, y0, t_bound, args, k, rtol, atol,
                          max_step)[2] == nfev_ref[k]
    if case == 3:
        assert nfev_ref[n] > 2 + 6 * n + 60   # many rejected steps covered


@pytest.mark.parametrize("case", range(len(STEP_CASES)))
def test_step_by_step_close_to_stock_scipy(case):
    # Unmodified scipy: BLAS summation order shifts h in the digits that the
    # error estimate's cancellation amplifies (see SequentialRK45); at
    # rtol = 1e-3 that stays below 1e-12, at tight tolerances it reaches
    # ~1e-6 within a few steps.  The accept/reject pattern is the same.
    fun, y0, t_bound, args, rtol, max_step = STEP_CASES[case]
    loose = rtol >= 1e-3
    atol = rtol * 1e-3
    ts_ref, ys_ref, nfev_ref = _scipy_steps(
        RK45, fun, 0.0, y0, t_bound, args, 40, rtol=rtol, atol=atol,
        max_step=max_step)
    n = len(ts_ref) - 1
    ts, ys, nfev = _our_steps(fun, 0.0, y0, t_bound, args, n, rtol, atol,
                              max_step)
    assert nfev == nfev_ref[n]
    t_tol, y_tol = (1e-12, 1e-10) if loose else (1e-5, 1e-5)
    np.testing.assert_allclose(ts, ts_ref, rtol=t_tol, atol=0)
    np.testing.assert_allclose(ys, ys_ref, rtol=0,
                               atol=y_tol * np.abs(ys_ref).max())


def test_cost_guard_nfev():
    # A regression in the controller or the initial step shows up here as a
    # changed count: scipy 1.17 needs 368 evaluations.
    kwargs = dict(rtol=1e-6, atol=1e-9)
    ours = solve_ivp(P.oscillator, (0.0, 10.0), [1.0, 0.0], args=(1.0,),
                     **kwargs)
    ref = scipy_solve_ivp(lambda t, y: P.oscillator(t, y, 1.0), (0.0, 10.0),
                          [1.0, 0.0], **kwargs)
    assert ours.nfev == ref.nfev == 368
    assert len(ours.t) == len(ref.t) == 53
    assert ours.njev == 0 and ours.nlu == 0


# --- dense output ---------------------------------------------------------

@pytest.mark.parametrize("rtol", [1e-3, 1e-6, 1e-10])
@pytest.mark.parametrize("name", ["gauss", "oscillator", "linear"])
def test_dense_output(name, rtol):
    fun, y0, args, exact, t_end = ANALYTIC[name]
    for span in [(0.0, t_end), (0.0, -1.0)]:
        res = solve_ivp(fun, span, y0, args=args, rtol=rtol, atol=rtol,
                        dense_output=True)
        sol = res.sol
        # Nodes: the interpolant at sigma = 1 reproduces the step to a few
        # ulps of the numbers it adds, |y_old| + |h| sum|Q|.
        h = np.diff(res.t)
        size = np.abs(sol.ys[:-1]) + np.abs(h)[:, None] * np.abs(
            sol.Qs).sum(axis=2)
        at_nodes = sol(res.t[1:]).T
        assert np.all(np.abs(at_nodes - res.y[:, 1:].T) <= 16 * EPS * size)
        assert np.array_equal(sol(res.t[0]), res.y[:, 0])
        # Between nodes: 4th-order interpolant, checked against the exact
        # solution (a looser factor than the 5th-order nodes) ...
        t_fine = np.linspace(*span, 401)
        y_true = exact(t_fine)
        assert np.all(scaled_error(sol(t_fine), y_true, rtol, rtol) < 15)
        # ... and against scipy's own dense output, which uses the same Q.
        ref = scipy_solve_ivp(lambda t, y: fun(t, y, *args), span, y0,
                              rtol=rtol, atol=rtol, dense_output=True)
        if len(ref.t) == len(res.t):
            assert np.max(np.abs(ref.sol(t_fine) - sol(t_fine))) <= (
                1e-9 * np.abs(y_true).max())
        # Scalar and vector calls agree.
        np.testing.assert_array_equal(sol(t_fine[7]), sol(t_fine)[:, 7])


def test_dense_eval_kernel_matches_solution():
    res = solve_ivp(P.gauss, (0.0, 2.0), [1.0, 3.0], rtol=1e-6,
                    dense_output=True)
    sol = res.sol
    out = np.empty(2)
    i = len(res.t) // 2
    t = 0.3 * res.t[i] + 0.7 * res.t[i + 1]
    _dense.dense_eval(t, res.t[i], res.t[i + 1] - res.t[i], sol.ys[i],
                      sol.Qs[i], out)
    np.testing.assert_allclose(out, sol(t), rtol=1e-15)


# --- the kernels called from jitted code ------------------------------------

CHAR = make_solver(P.char_rhs_inplace, inplace=True)
char_integrate = CHAR.integrate


@njit(cache=True)
def _many_solves(R_values, y0, s_end, rtol, atol, ws, y_out, nfev_out):
    direction = np.zeros(0)
    terminal = np.zeros(0, dtype=np.int64)
    for k in range(R_values.shape[0]):
        status, s, nfev, n_steps = char_integrate(
            0.0, s_end, y0, (R_values[k],), rtol, atol, 0.0, np.inf, 100000,
            direction, terminal, 1, ws)
        for i in range(y0.shape[0]):
            y_out[k, i] = ws.y[i]
        nfev_out[k] = nfev if status == 0 else -1


def test_thousand_solves_in_njit_match_the_api():
    R_values = np.linspace(0.5, 1.5, 1000)
    y0 = np.array([0.0, 1.0, 0.3])
    atol = np.full(3, 1e-10)
    ws = CHAR.workspace(3, 0, 0)
    y_out = np.empty((1000, 3))
    nfev_out = np.empty(1000, dtype=np.int64)
    _nrt_python.memsys_enable_stats()
    allocations = []
    for count in (10, 1000):
        before = _nrt_python.memsys_get_stats_alloc()
        _many_solves(R_values[:count], y0, 5.0, 1e-8, atol, ws, y_out,
                     nfev_out)
        allocations.append(_nrt_python.memsys_get_stats_alloc() - before)
    _nrt_python.memsys_disable_stats()
    # Whatever the call itself allocates (boxing, the two empty arrays), the
    # solves allocate nothing: 1000 solves cost as many allocations as 10.
    assert allocations[0] == allocations[1]
    assert np.all(nfev_out > 0)
    for k in (0, 417, 999):
        res = solve_ivp(P.char_rhs, (0.0, 5.0), y0, args=(R_values[k],),
                        rtol=1e-8, atol=1e-10)
        # Same arithmetic, in place or not: identical results.
        np.testing.assert_array_equal(res.y[:, -1], y_out[k])
        assert res.nfev == nfev_out[k]
