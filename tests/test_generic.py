"""The two compiled paths of solve_ivp (integrate/_generic.py: the kernel
compiled once, calling fun by address; integrate/_solver.py: kernels compiled
around fun), the in-place calling convention, and errors raised by fun or an
event, which must never come back as a success."""

import math
import re

import numpy as np
import pytest
from numba import njit
from numba.core import datamodel, types
from numba.core.runtime import _nrt_python

import _problems as P
from granflow_fast.integrate import _borrow, _generic, ivp, make_solver
from granflow_fast.integrate import solve_ivp


def test_the_first_class_path_works_with_this_numba():
    # If a numba upgrade changes what _generic relies on, solve_ivp falls
    # back to make_solver (correct, but seconds per new fun): fail loudly.
    assert _generic.AVAILABLE


def test_borrowed_views_set_every_field_of_numba_arrays():
    # _borrow.borrow sets the array structure's fields by name.
    model = datamodel.default_manager.lookup(types.float64[::1])
    assert set(model._fields) == set(_borrow.ARRAY_FIELDS)


@njit(cache=True)
def osc_inplace(t, y, dydt, omega):
    dydt[0] = y[1]
    dydt[1] = -omega * omega * y[0]


def test_inplace_and_returning_funs_give_the_same_solution():
    # The same arithmetic in both conventions and on both paths: identical
    # results, bit for bit; and the exact solution to the tolerance.
    kw = dict(args=(1.0,), rtol=1e-9, atol=1e-12, events=P.osc_position,
              dense_output=True)
    a = solve_ivp(osc_inplace, (0.0, 10.0), [1.0, 0.0], inplace=True, **kw)
    b = solve_ivp(P.oscillator, (0.0, 10.0), [1.0, 0.0], **kw)
    for field in ("t", "y"):
        np.testing.assert_array_equal(a[field], b[field])
    np.testing.assert_array_equal(a.t_events[0], b.t_events[0])
    assert a.nfev == b.nfev
    np.testing.assert_allclose(a.y[:, -1], P.oscillator_exact(10.0, 1.0),
                               atol=1e-8)
    np.testing.assert_allclose(a.t_events[0], np.pi * (np.arange(3) + 0.5),
                               atol=1e-8)


def test_generic_and_specialised_kernels_agree():
    # The generic kernel (solve_ivp) and make_solver's (from Python) run the
    # same driver: identical steps.
    res = solve_ivp(osc_inplace, (0.0, 10.0), [1.0, 0.0], args=(2.0,),
                    rtol=1e-8, atol=1e-10, inplace=True)
    S = make_solver(osc_inplace, (), inplace=True)
    ws = S.workspace(2, 0, 1)
    status, t, nfev, n_steps, ts, ys, Qs = S.integrate_dense(
        0.0, 10.0, np.array([1.0, 0.0]), (2.0,), 1e-8, np.full(2, 1e-10),
        0.0, np.inf, 100000, np.zeros(0), np.zeros(0, np.int64), 8, ws)
    np.testing.assert_array_equal(res.t, ts)
    np.testing.assert_array_equal(res.y, ys.T)
    assert res.nfev == nfev and res.n_steps == n_steps


def test_solve_ivp_uses_the_generic_kernel_for_a_plain_fun():
    solve_ivp(osc_inplace, (0.0, 1.0), [1.0, 0.0], args=(1.0,), inplace=True)
    key = (osc_inplace, (), True, (types.float64,))
    kernel, addrs = ivp._KERNELS[key]
    assert kernel is _generic.flat_inplace and addrs.shape == (1, 2)


@njit(cache=True)
def returns_a_tuple(t, y):
    return (-y[0], -2.0 * y[1])


@njit(cache=True)
def event_returns_a_bool(t, y):
    return y[0] > 0.5


def test_a_tuple_result_and_a_bool_event_work():
    # fun may return any sequence numba can index (here a tuple), through
    # its adapter; an event's result is cast to float64.
    res = solve_ivp(returns_a_tuple, (0.0, 1.0), [1.0, 1.0], rtol=1e-10,
                    atol=1e-12)
    np.testing.assert_allclose(res.y[:, -1], [math.exp(-1), math.exp(-2)],
                               rtol=1e-9)
    kernel, addrs = ivp._KERNELS[(returns_a_tuple, (), False, ())]
    assert kernel is _generic.flat_inplace and addrs is not None
    # An event returning a bool is cast to a float (1, then 0): the first
    # sample with y <= 1/2 is the crossing (y = 1/2 at t = sqrt(2 ln 2)).
    res = solve_ivp(P.gauss, (0.0, 2.0), [1.0], events=event_returns_a_bool)
    assert res.t_events[0].size == 1 and res.y_events[0][0, 0] <= 0.5
    assert abs(res.t_events[0][0] - math.sqrt(2 * math.log(2))) < 0.1


def test_without_the_first_class_path_make_solver_gives_the_same(
        monkeypatch):
    # The fallback (numba's internals changed: AVAILABLE False) compiles the
    # integrator around fun instead: same steps, same answer.
    kw = dict(args=(1.0,), rtol=1e-8, atol=1e-10, events=P.osc_position)
    ref = solve_ivp(P.oscillator, (0.0, 7.0), [1.0, 0.0], **kw)
    monkeypatch.setattr(_generic, "AVAILABLE", False)
    monkeypatch.setattr(ivp, "_KERNELS", {})
    monkeypatch.setattr(ivp, "_LAST", None)
    res = solve_ivp(P.oscillator, (0.0, 7.0), [1.0, 0.0], **kw)
    kernel, addrs = ivp._KERNELS[(P.oscillator, (P.osc_position,), False,
                                  (types.float64,))]
    assert addrs is None
    np.testing.assert_array_equal(res.t, ref.t)
    np.testing.assert_array_equal(res.y, ref.y)
    np.testing.assert_array_equal(res.t_events[0], ref.t_events[0])


# --- errors raised by fun or an event propagate ------------------------------

@njit(cache=True)
def raises_at(t, y, t_raise):
    if t > t_raise:
        raise ValueError("fun gave up at this t")
    return -y


@njit(cache=True)
def raises_inplace(t, y, dydt, t_raise):
    if t > t_raise:
        raise RuntimeError("inplace fun gave up")
    dydt[0] = -y[0]


@njit(cache=True)
def event_raises(t, y, t_raise):
    if t > t_raise:
        raise ZeroDivisionError("event gave up")
    return y[0] - 0.1


@pytest.mark.parametrize("t_raise", [-1.0, 0.5])   # at once, mid-solve
def test_an_exception_in_fun_propagates(t_raise):
    with pytest.raises(ValueError, match="fun gave up at this t"):
        solve_ivp(raises_at, (0.0, 1.0), [1.0], args=(t_raise,))
    with pytest.raises(RuntimeError, match="inplace fun gave up"):
        solve_ivp(raises_inplace, (0.0, 1.0), [1.0], args=(t_raise,),
                  inplace=True)
    # The pooled workspace is fine afterwards.
    res = solve_ivp(raises_at, (0.0, 1.0), [1.0], args=(2.0,), rtol=1e-10,
                    atol=1e-12)
    assert res.success and res.y[0, -1] == pytest.approx(math.exp(-1.0))


@njit(cache=True)
def decay_arg(t, y, unused):
    return -y


@pytest.mark.parametrize("t_raise", [-1.0, 0.5])   # at t0, mid-solve
def test_an_exception_in_an_event_propagates(t_raise):
    with pytest.raises(ZeroDivisionError, match="event gave up"):
        solve_ivp(decay_arg, (0.0, 1.0), [1.0], args=(t_raise,),
                  events=event_raises)


def test_an_exception_through_make_solver_propagates():
    S = make_solver(raises_inplace, (event_raises,), inplace=True)
    ws = S.workspace(1, 1, 1)
    with pytest.raises(RuntimeError, match="inplace fun gave up"):
        S.integrate(0.0, 1.0, np.ones(1), (0.5,), 1e-6, np.full(1, 1e-9),
                    0.0, np.inf, 1000, np.zeros(1), np.zeros(1, np.int64), 8,
                    ws)


def test_the_generic_path_frees_what_fun_allocates():
    # fun's result (a new array per call) goes through a first-class call:
    # every allocation is freed (numba's own counters).
    solve_ivp(P.oscillator, (0.0, 5.0), [1.0, 0.0], args=(1.0,))
    _nrt_python.memsys_enable_stats()
    try:
        a0 = _nrt_python.memsys_get_stats_alloc()
        f0 = _nrt_python.memsys_get_stats_free()
        res = None
        for _ in range(20):
            res = solve_ivp(P.oscillator, (0.0, 5.0), [1.0, 0.0],
                            args=(1.0,))
        del res
        allocs = _nrt_python.memsys_get_stats_alloc() - a0
        frees = _nrt_python.memsys_get_stats_free() - f0
    finally:
        _nrt_python.memsys_disable_stats()
    assert allocs > 20 * 50   # fun's results, ~one per evaluation
    assert allocs - frees <= 5   # what the last result still holds


# --- the compiled step loop has no reference counting left --------------------

def _blocks_in_loops(ir):
    # Label -> whether the block lies on a cycle of the control-flow graph of
    # the first function defined in ir (LLVM textual IR).
    body = ir[ir.index("define"):]
    body = body[:body.index("\n}\n")]
    blocks, label, succ = {}, "entry", {}
    for line in body.splitlines()[1:]:
        m = re.match(r"^([\w.$-]+):", line)
        if m:
            label = m.group(1)
            continue
        blocks.setdefault(label, []).append(line)
        if re.search(r"\b(br|switch)\b", line):
            succ.setdefault(label, set()).update(
                re.findall(r"label %([\w.$-]+)", line))
    in_loop = {}
    for start in blocks:
        seen, stack = set(), list(succ.get(start, ()))
        while stack:
            b = stack.pop()
            if b in seen:
                continue
            seen.add(b)
            stack.extend(succ.get(b, ()))
        in_loop[start] = start in seen
    return blocks, in_loop


@pytest.mark.slow  # 22 s warm: it compiles a fresh kernel to read its LLVM IR (not cacheable)
def test_no_reference_counting_and_no_vector_code_in_the_step_loop():
    # The helpers the driver inlines take borrowed views (_borrow.py): no
    # NRT_incref/decref may remain in a block that lies on a cycle (the step
    # loop and the loops inside it).  And the loops over the components stay
    # scalar (_numerics/loops.py): no vector instruction in the kernel.
    @njit
    def pendulum(t, y, dydt):
        dydt[0] = y[1]
        dydt[1] = -math.sin(y[0])

    @njit
    def angle(t, y):
        return y[0]

    S = make_solver(pendulum, (angle,), inplace=True)
    ws = S.workspace(2, 1, 1)
    S.integrate(0.0, 10.0, np.array([1.0, 0.0]), (), 1e-6, np.full(2, 1e-9),
                0.0, np.inf, 100000, np.zeros(1), np.zeros(1, np.int64), 2,
                ws)
    ir = next(iter(S.integrate.inspect_llvm().values()))
    blocks, in_loop = _blocks_in_loops(ir)
    assert sum(in_loop.values()) > 10   # the loops were found
    offending = [b for b, lines in blocks.items() if in_loop[b] and any(
        re.search(r"call void @NRT_(incref|decref)", ln) for ln in lines)]
    assert offending == []
    vector = [b for b, lines in blocks.items() if any(
        re.search(r"<\d+ x double>", ln) for ln in lines)]
    assert vector == []
