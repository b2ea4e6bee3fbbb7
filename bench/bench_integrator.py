"""The compiled Dormand–Prince 5(4) integrator against scipy and peers (issues 2, 15).

1. Work-precision through the Python API: ``granflow_fast.integrate.solve_ivp``
   (fun and events are ``@numba.njit`` functions, scipy's signature, and with
   ``inplace=True``) against ``scipy.integrate.solve_ivp`` with ``method="RK45"`` and
   ``"DOP853"``; scipy is given the ``.py_func`` of the same njit functions, i.e. the
   plain-Python/numpy source (``np.array([...])`` of ``math`` scalars), the way a scipy
   user writes it, and (``scipy-RK45-list``) a Python function returning a list, its
   fastest form.
   Problems (``bench/_problems.py``):

   (a) the constant-friction characteristic (de Ryck et al. Eqs. 10–11) to the
       terminal event α = π/2; error ``|X_t - exact| / exact`` with the exact
       ``X_t = 1/Λ`` of Eq. 14;
   (b) the Arenstorf orbit (Hairer–Nørsett–Wanner I, Sect. II.0) over one period;
       error ``||y(T) - y0||_2``.

   ``rtol = 1e-3 … 1e-12``, ``atol = 1e-3 rtol`` for every method.  Speed-ups are
   against scipy RK45 measured in the same run, at the same rtol and at equal
   error (scipy RK45's log-time vs log-error curve interpolated at our error).
   Targets: ≥ 100× at equal error (defaults); ``inplace=True`` ≥ 200× against
   ``scipy-RK45-list`` at equal error at rtol 1e-10 on (a).

2. From njit code, without the Python API: ``make_solver(rhs_inplace, events=...,
   inplace=True)`` and ``S.integrate`` called in an njit loop of many solves, and
   solve_ivp's generic kernel (fun by address) in the same loop; time per accepted
   step against 6 evaluations of the same RHS in an njit loop whose input depends on
   the previous output (nothing can be hoisted or eliminated).  Target: step cost
   ≤ 1.3 × (6 RHS) for n ≤ 4.

3. Peers, on the Arenstorf orbit at rtol 1e-8, atol 1e-11: CyRK 0.20's C++ RK45
   (``nbsolve2_ivp``, a numba ``cfunc`` right-hand side) and numbalsoda's ``dop853``,
   from an njit loop and from Python, if installed (optional: ``pip install CyRK
   numbalsoda``; numbalsoda needs ``apt-get install gfortran``).  Target: the njit step
   ≥ 1.3× faster than CyRK's at the same steps.

Compile and start-up times (fresh processes) are in ``bench/bench_startup.py``, kept
apart so that each script runs in under ~3 minutes.

Run: ``PYTHONPATH=src python bench/bench_integrator.py``.  Writes
``bench/results/integrator.md``, ``integrator.json`` and
``integrator_work_precision.png``.
"""

from __future__ import annotations

import json

import numpy as np
import scipy.integrate
from numba import njit

import _common as C
import _floor as F
import _problems as P
from _njit import make_solve_loop, njit_unit

RTOLS = [10.0 ** -k for k in range(3, 13)]
#: atol = ATOL_FACTOR * rtol for every method and component.
ATOL_FACTOR = 1e-3
METHODS = ("granflow", "granflow-inplace", "scipy-RK45", "scipy-RK45-list",
           "scipy-DOP853")
#: The granflow variants: solve_ivp's defaults (scipy's signature for fun), and
#: ``inplace=True`` (fun writes dy/dt into its third argument).
GRANFLOW_METHODS = ("granflow", "granflow-inplace")
#: Target of solve_ivp(..., inplace=True) against scipy RK45 given a Python fun that
#: returns a list (its fastest form), at equal error, at TARGET_INPLACE_RTOL on (a).
TARGET_INPLACE_SPEEDUP = 200.0
TARGET_INPLACE_RTOL = 1e-10
PROBLEMS = ("constant-friction", "arenstorf")
#: Target speed-up at equal error over scipy RK45 (Python API).
TARGET_SPEEDUP = 100.0
#: Target of the njit step: time per accepted step / (6 RHS evaluations), n <= 4.
TARGET_STEP_RATIO = 1.3
#: Target: the njit step at least this much faster than CyRK's C++ RK45 per step.
TARGET_CYRK_RATIO = 1.3
#: rtols of the njit step-cost measurement.
STEP_RTOLS = (1e-6, 1e-9, 1e-12)
#: Each njit measurement runs this long per repeat ...
NJIT_REPEAT_SECONDS = 0.2
#: ... in calls of an njit loop lasting about this long.
NJIT_CALL_SECONDS = 0.01
#: Event sub-intervals per step in the njit loop (1 = scipy's sign test at step ends).
N_SUB = 1


# ----------------------------------------------------------------------------- part 1

def make_call(problem, method, rtol, solve_ivp_fast):
    """A zero-argument function doing one solve, and ``extract(sol) -> (nfev, error)``."""
    atol = ATOL_FACTOR * rtol
    if problem == "constant-friction":
        y0 = np.array(P.CF_Y0)
        exact = P.cf_exact(P.CF_R)
        span = (0.0, P.CF_S_MAX)
        args = (P.CF_R,)

        def extract(sol):
            assert sol.status == 1, (method, rtol, sol.status, sol.message)
            X_t = sol.y_events[0][0][0]
            return int(sol.nfev), abs(X_t - exact) / exact
        if method in GRANFLOW_METHODS:
            inplace = method == "granflow-inplace"
            fun = P.cf_rhs_inplace if inplace else P.cf_rhs

            def call():
                return solve_ivp_fast(fun, span, y0, args=args, events=P.cf_event,
                                      rtol=rtol, atol=atol, inplace=inplace)
        else:
            m = method.split("-")[1]
            fun, ev = P.cf_rhs.py_func, P.cf_event.py_func
            if method.endswith("-list"):
                fun, ev = P.cf_rhs_list, P.cf_event_py

            def call():
                return scipy.integrate.solve_ivp(fun, span, y0, method=m, args=args,
                                                 events=ev, rtol=rtol, atol=atol)
    else:
        y0 = np.array(P.AR_Y0)
        span = (0.0, P.AR_T)
        args = (P.AR_MU,)

        def extract(sol):
            assert sol.status == 0, (method, rtol, sol.status, sol.message)
            return int(sol.nfev), float(np.linalg.norm(sol.y[:, -1] - y0))
        if method in GRANFLOW_METHODS:
            inplace = method == "granflow-inplace"
            fun = P.arenstorf_rhs_inplace if inplace else P.arenstorf_rhs

            def call():
                return solve_ivp_fast(fun, span, y0, args=args, rtol=rtol, atol=atol,
                                      inplace=inplace)
        else:
            m = method.split("-")[1]
            fun = (P.arenstorf_rhs_list if method.endswith("-list")
                   else P.arenstorf_rhs.py_func)

            def call():
                return scipy.integrate.solve_ivp(fun, span, y0, method=m, args=args,
                                                 rtol=rtol, atol=atol)
    return call, extract


def part_api(solve_ivp_fast):
    rows = []
    for problem in PROBLEMS:
        methods = METHODS
        for rtol in RTOLS:
            calls, results = [], []
            for method in methods:
                call, extract = make_call(problem, method, rtol, solve_ivp_fast)
                calls.append(call)
                results.append(extract(call()))
            timings = C.timeit_group(calls)
            for method, (nfev, err), (t_min, t_med, n_in, n_rep) in zip(methods, results,
                                                                          timings):
                rows.append(dict(problem=problem, rtol=rtol, method=method, nfev=nfev, err=err,
                                 t_min=t_min, t_median=t_med, n_inner=n_in, repeats=n_rep))
                C.print_flush(f"  {problem:17s} {rtol:7.0e} {method:14s} nfev={nfev:6d} "
                              f"err={err:.2e} t_min={C.fmt_time(t_min)} "
                              f"t_med={C.fmt_time(t_med)} ({n_rep}x{n_in})")
    # speed-ups against scipy RK45 (fun with numpy, as the njit source; and returning a
    # list, its fastest form)
    for r in rows:
        for ref, suffix in (("scipy-RK45", ""), ("scipy-RK45-list", "_list")):
            rk = [x for x in rows if x["problem"] == r["problem"] and x["method"] == ref]
            same = next(x for x in rk if x["rtol"] == r["rtol"])
            r["speedup_same_rtol" + suffix] = same["t_min"] / r["t_min"]
            t_eq, extrap = C.interp_loglog(r["err"], [x["err"] for x in rk],
                                           [x["t_min"] for x in rk])
            r["speedup_equal_err" + suffix] = t_eq / r["t_min"]
            r["equal_err_extrapolated" + suffix] = extrap
    return rows


# ----------------------------------------------------------------------------- part 2

def make_rhs_loop(rhs):
    @njit
    def rhs_chain(nrep, t, y0, args):
        # The input of each evaluation depends on the previous output (as the stages of
        # a Runge-Kutta step do): no evaluation can be hoisted, skipped or overlapped.
        n = y0.shape[0]
        y = y0.copy()
        dydt = np.zeros(n)
        acc = 0.0
        for _ in range(nrep):
            for j in range(n):
                y[j] = y0[j] + 1e-3 * dydt[j]
            rhs(t, y, dydt, *args)
            for j in range(n):
                acc += dydt[j]
        return acc

    @njit
    def rhs_indep(nrep, t, y0, args):
        # Input varied by the loop counter only: evaluations are independent, so the CPU
        # may overlap them (a lower bound on the RHS cost).
        n = y0.shape[0]
        y = y0.copy()
        dydt = np.zeros(n)
        acc = 0.0
        for i in range(nrep):
            y[0] = y0[0] + 1e-12 * i
            rhs(t + 1e-12 * i, y, dydt, *args)
            for j in range(n):
                acc += dydt[j]
        return acc
    return rhs_chain, rhs_indep


def _njit_unit(fn, *args):
    return njit_unit(fn, *args, seconds=NJIT_CALL_SECONDS)


def _generic_integrate(rhs, events):
    """solve_ivp's kernel (compiled once, fun by address) as an ``integrate`` that takes
    ``(addrs, args)``, and the addresses of ``rhs`` and ``events`` for float args."""
    from numba import typeof
    from granflow_fast.integrate import _generic
    return _generic._INPLACE.integrate, (lambda args: _generic.addresses(
        rhs, events, tuple(typeof(a) for a in args), True))


NJIT_SETUPS = {
    "constant-friction": dict(rhs=P.cf_rhs_inplace, events=(P.cf_event,),
                              y0=np.array(P.CF_Y0), args=(P.CF_R,), t_bound=P.CF_S_MAX,
                              direction=np.array([1.0]),
                              terminal=np.array([1], dtype=np.int64),
                              # a mid-trajectory state for the RHS loop
                              y_rhs=np.array([1.0, 0.5, 1.0])),
    # the same trace without the event, to the exact tangency s_t: the event's share
    "constant-friction, no event": dict(
        rhs=P.cf_rhs_inplace, events=(), y0=np.array(P.CF_Y0), args=(P.CF_R,),
        t_bound=P.cf_s_t(P.CF_R), direction=np.zeros(0),
        terminal=np.zeros(0, dtype=np.int64), y_rhs=np.array([1.0, 0.5, 1.0])),
    "arenstorf": dict(rhs=P.arenstorf_rhs_inplace, events=(), y0=np.array(P.AR_Y0),
                      args=(P.AR_MU,), t_bound=P.AR_T, direction=np.zeros(0),
                      terminal=np.zeros(0, dtype=np.int64), y_rhs=np.array(P.AR_Y0),
                      floor=(F.arenstorf_floor, P.AR_MU, 1e-4)),
    "pendulum": dict(rhs=P.pendulum_rhs_inplace, events=(), y0=np.array(P.PEND_Y0),
                     args=(), t_bound=P.PEND_T, direction=np.zeros(0),
                     terminal=np.zeros(0, dtype=np.int64), y_rhs=np.array([0.5, 0.3]),
                     floor=(F.pendulum_floor, 0.0, 1e-3)),
}


def _floor_unit(s, rtol):
    """The scalar floor (``_floor.py``) of a setup at rtol: (unit, nrep), steps; or None."""
    if "floor" not in s:
        return None, None
    fn, p, h0 = s["floor"]
    y0 = tuple(float(v) for v in s["y0"])
    steps, _ = fn(1, s["t_bound"], y0, p, rtol, ATOL_FACTOR * rtol, h0)
    return _njit_unit(fn, s["t_bound"], y0, p, rtol, ATOL_FACTOR * rtol, h0), steps


def part_njit():
    """Per accepted step: make_solver's kernel (fun compiled in) and solve_ivp's generic
    kernel (fun called by address), against 6 RHS evaluations, timed together."""
    from granflow_fast.integrate import make_solver

    rows = []
    for name, s in NJIT_SETUPS.items():
        S = make_solver(s["rhs"], events=s["events"], inplace=True)
        n = s["y0"].shape[0]
        ws = S.workspace(n, len(s["events"]), 1)
        loop = make_solve_loop(S.integrate)
        g_integrate, g_addrs = _generic_integrate(s["rhs"], s["events"])
        g_loop = make_solve_loop(g_integrate)
        g_args = (g_addrs(s["args"]), s["args"])
        chain, indep = make_rhs_loop(s["rhs"])
        units = [_njit_unit(chain, 0.0, s["y_rhs"], s["args"]),
                 _njit_unit(indep, 0.0, s["y_rhs"], s["args"])]
        counts = []
        floors = []
        for rtol in STEP_RTOLS:
            atol = np.full(n, ATOL_FACTOR * rtol)
            steps, nfev, _ = loop(1, s["t_bound"], s["y0"], s["args"], rtol, atol,
                                  s["direction"], s["terminal"], N_SUB, ws)
            g_steps, g_nfev, _ = g_loop(1, s["t_bound"], s["y0"], g_args, rtol, atol,
                                        s["direction"], s["terminal"], N_SUB, ws)
            assert (g_steps, g_nfev) == (steps, nfev), name
            counts.append((int(steps), int(nfev)))
            units.append(_njit_unit(loop, s["t_bound"], s["y0"], s["args"], rtol, atol,
                                    s["direction"], s["terminal"], N_SUB, ws))
            units.append(_njit_unit(g_loop, s["t_bound"], s["y0"], g_args, rtol, atol,
                                    s["direction"], s["terminal"], N_SUB, ws))
            floors.append(_floor_unit(s, rtol))
        floor_at = [len(units) + k for k in range(len(floors))]
        units += [f[0] for f in floors if f[0] is not None]
        timings = C.timeit_group([u for u, _ in units], min_repeat=NJIT_REPEAT_SECONDS)
        per = [(t[0] / nrep, t[1] / nrep) for t, (_, nrep) in zip(timings, units)]
        (rc_min, rc_med), (ri_min, ri_med) = per[0], per[1]
        for k, (rtol, (steps, nfev)) in enumerate(zip(STEP_RTOLS, counts)):
            (t_min, t_med), (g_min, g_med) = per[2 + 2 * k], per[3 + 2 * k]
            step_min, step_med = t_min / steps, t_med / steps
            floor_step = (per[floor_at[k]][0] / floors[k][1]
                          if floors[k][0] is not None else None)
            rows.append(dict(problem=name, n=n, rtol=rtol, n_steps=steps, nfev=nfev,
                             t_solve_min=t_min, t_solve_median=t_med,
                             step_min=step_min, step_median=step_med,
                             generic_step_min=g_min / steps,
                             generic_step_median=g_med / steps,
                             rhs_chain_min=rc_min, rhs_chain_median=rc_med,
                             rhs_indep_min=ri_min, rhs_indep_median=ri_med,
                             floor_step=floor_step, floor_steps=floors[k][1],
                             ratio=step_min / (6 * rc_min),
                             generic_ratio=g_min / steps / (6 * rc_min),
                             ratio_indep=step_min / (6 * ri_min),
                             ratio_per_trial=(6 * t_min / (nfev - 2)) / (6 * rc_min)))
            C.print_flush(f"  njit {name:17s} rtol={rtol:.0e} steps={steps} nfev={nfev} "
                          f"step={C.fmt_time(step_min)} generic={C.fmt_time(g_min / steps)} "
                          f"rhs={C.fmt_time(rc_min)} ratio={step_min / (6 * rc_min):.2f}")
    return rows


# ----------------------------------------------------------------------------- peers

#: The peers' problem (issue 15): the Arenstorf orbit over one period.
PEER_RTOL = 1e-8
PEER_ATOL = 1e-11


def _peer_calls():
    """Zero-argument calls of one Arenstorf solve each, from njit loops (per solve) and
    from Python, with (steps, error) of each; CyRK and numbalsoda if installed."""
    from numba import cfunc, types
    from granflow_fast.integrate import make_solver, solve_ivp

    y0 = np.array(P.AR_Y0)
    args = (P.AR_MU,)
    T = P.AR_T
    calls = {}
    S = make_solver(P.arenstorf_rhs_inplace, inplace=True)
    ws = S.workspace(4, 0, 1)
    atol = np.full(4, PEER_ATOL)
    none_d, none_t = np.zeros(0), np.zeros(0, dtype=np.int64)
    loop = make_solve_loop(S.integrate)
    steps, _, _ = loop(1, T, y0, args, PEER_RTOL, atol, none_d, none_t, 1, ws)
    err = float(np.linalg.norm(ws.y - y0))
    calls["granflow make_solver(inplace=True).integrate, njit loop"] = (
        _njit_unit(loop, T, y0, args, PEER_RTOL, atol, none_d, none_t, 1, ws), steps, err)
    g_integrate, g_addrs = _generic_integrate(P.arenstorf_rhs_inplace, ())
    g_loop = make_solve_loop(g_integrate)
    g_args = (g_addrs(args), args)
    g_loop(1, T, y0, g_args, PEER_RTOL, atol, none_d, none_t, 1, ws)
    calls["granflow generic kernel (fun by address), njit loop"] = (
        _njit_unit(g_loop, T, y0, g_args, PEER_RTOL, atol, none_d, none_t, 1, ws), steps,
        float(np.linalg.norm(ws.y - y0)))
    y0_t = tuple(float(v) for v in y0)
    f_steps, f_y = F.arenstorf_floor(1, T, y0_t, P.AR_MU, PEER_RTOL, PEER_ATOL, 1e-4)
    f_err = float(np.linalg.norm(np.array(f_y) - y0))
    calls["floor: scalar DP5 hand-written for this RHS (bench/_floor.py), njit loop"] = (
        _njit_unit(F.arenstorf_floor, T, y0_t, P.AR_MU, PEER_RTOL, PEER_ATOL, 1e-4),
        f_steps, f_err)
    res = solve_ivp(P.arenstorf_rhs_inplace, (0.0, T), y0, args=args, rtol=PEER_RTOL,
                    atol=PEER_ATOL, inplace=True)
    calls["granflow solve_ivp(inplace=True), Python"] = (
        (lambda: solve_ivp(P.arenstorf_rhs_inplace, (0.0, T), y0, args=args,
                           rtol=PEER_RTOL, atol=PEER_ATOL, inplace=True), 1),
        res.n_steps, float(np.linalg.norm(res.y[:, -1] - y0)))
    ref = scipy.integrate.solve_ivp(P.arenstorf_rhs_list, (0.0, T), y0, args=args,
                                    rtol=PEER_RTOL, atol=PEER_ATOL)
    calls["scipy RK45 (fun returns a list), Python"] = (
        (lambda: scipy.integrate.solve_ivp(P.arenstorf_rhs_list, (0.0, T), y0, args=args,
                                           rtol=PEER_RTOL, atol=PEER_ATOL), 1),
        len(ref.t) - 1, float(np.linalg.norm(ref.y[:, -1] - y0)))
    try:
        import CyRK
    except ImportError:
        CyRK = None
    if CyRK is not None:
        sig = types.void(types.CPointer(types.float64), types.float64,
                         types.CPointer(types.float64), types.CPointer(types.float64))

        @cfunc(sig)
        def ar_cyrk(dy, t, y, p):
            dy[0], dy[1], dy[2], dy[3] = P.arenstorf_f(y[0], y[1], y[2], y[3], p[0])

        nbsolve2_ivp = CyRK.nbsolve2_ivp
        addr = ar_cyrk.address
        p = np.array([P.AR_MU])

        @njit
        def cyrk_loop(nrep, y0, p):
            steps = 0
            acc = 0.0
            for _ in range(nrep):
                sol = nbsolve2_ivp(addr, (0.0, T), y0, "RK45", None, False, p, PEER_RTOL,
                                   PEER_ATOL)
                steps += sol.steps_taken
                y = sol.y
                acc += y[0, y.shape[1] - 1]
                sol.free()
            return steps, acc

        sol = CyRK.nbsolve2_ivp(addr, (0.0, T), y0, "RK45", None, False, p, PEER_RTOL,
                                PEER_ATOL)
        cy_steps, cy_err = int(sol.steps_taken), float(np.linalg.norm(sol.y[:, -1] - y0))
        sol.free()
        calls["CyRK 0.20 nbsolve2_ivp RK45 (C++, cfunc RHS), njit loop"] = (
            _njit_unit(lambda nrep, y0, p: cyrk_loop(nrep, y0, p), y0, p), cy_steps, cy_err)

        def cyrk_py():
            s = CyRK.nbsolve2_ivp(addr, (0.0, T), y0, "RK45", None, False, p, PEER_RTOL,
                                  PEER_ATOL)
            s.free()
        calls["CyRK 0.20 nbsolve2_ivp RK45, Python"] = ((cyrk_py, 1), cy_steps, cy_err)
    try:
        import numbalsoda
    except ImportError:
        numbalsoda = None
    if numbalsoda is not None:
        @cfunc(numbalsoda.lsoda_sig)
        def ar_lsoda(t, y, dy, p):
            dy[0], dy[1], dy[2], dy[3] = P.arenstorf_f(y[0], y[1], y[2], y[3], p[0])

        dop853 = numbalsoda.dop853
        faddr = ar_lsoda.address
        t_eval = np.array([0.0, T])
        p = np.array([P.AR_MU])

        @njit
        def dop_loop(nrep, y0, p):
            acc = 0.0
            for _ in range(nrep):
                usol, ok = dop853(faddr, y0, t_eval, data=p, rtol=PEER_RTOL,
                                  atol=PEER_ATOL)
                acc += usol[1, 0]
            return 0, acc

        usol, ok = numbalsoda.dop853(faddr, y0, t_eval, data=p, rtol=PEER_RTOL,
                                     atol=PEER_ATOL)
        d_err = float(np.linalg.norm(usol[-1] - y0))
        calls["numbalsoda 0.3 dop853 (DOP853, not RK45), njit loop"] = (
            _njit_unit(lambda nrep, y0, p: dop_loop(nrep, y0, p), y0, p), None, d_err)
        calls["numbalsoda 0.3 dop853, Python"] = (
            (lambda: numbalsoda.dop853(faddr, y0, t_eval, data=p, rtol=PEER_RTOL,
                                       atol=PEER_ATOL), 1), None, d_err)
    return calls


def part_peers():
    calls = _peer_calls()
    names = list(calls)
    timings = C.timeit_group([calls[k][0][0] for k in names], min_repeat=NJIT_REPEAT_SECONDS)
    rows = []
    for k, t in zip(names, timings):
        (_, nrep), steps, err = calls[k]
        t_solve = t[0] / nrep
        rows.append(dict(method=k, t_solve_min=t_solve, t_solve_median=t[1] / nrep,
                         steps=steps, step=t_solve / steps if steps else None, err=err))
        C.print_flush(f"  peer {k}: {C.fmt_time(t_solve)} steps={steps} err={err:.1e}")
    return rows


# ----------------------------------------------------------------------------- part 1b

#: rtols of the breakdown of one solve_ivp call.
BREAKDOWN_RTOLS = (1e-3, 1e-6, 1e-12)
#: solve_ivp's default event sampling.
API_N_SUB = 8


def make_flat_loop(integrate_flat):
    @njit
    def flat_loop(nrep, t_bound, y0, args, n_sub, fbuf, ibuf, capacity):
        steps = 0
        acc = 0.0
        for _ in range(nrep):
            st, t, nf, ns, m, total, ok, out = integrate_flat(
                0.0, t_bound, y0, args, 0.0, np.inf, 100_000, n_sub, False, fbuf, ibuf,
                capacity)
            steps += ns
            acc += out[0] + st
        return steps, acc
    return flat_loop


def make_fun_loop(fun):
    @njit
    def fun_loop(nrep, t, y0, args):
        # scipy's signature, chained as the stages of a step are: each call allocates
        # its result, as in solve_ivp.
        n = y0.shape[0]
        y = y0.copy()
        acc = 0.0
        for _ in range(nrep):
            dydt = fun(t, y, *args)
            for j in range(n):
                y[j] = y0[j] + 1e-3 * dydt[j]
                acc += dydt[j]
        return acc
    return fun_loop


def part_breakdown(solve_ivp_fast):
    """Where the time of one ``solve_ivp`` call goes: the same solve through the layers."""
    from granflow_fast.integrate import ivp

    rows = []
    for problem in PROBLEMS:
        if problem == "constant-friction":
            fun, events, y0, args, t_bound = (P.cf_rhs, (P.cf_event,), np.array(P.CF_Y0),
                                              (P.CF_R,), P.CF_S_MAX)
        else:
            fun, events, y0, args, t_bound = (P.arenstorf_rhs, (), np.array(P.AR_Y0),
                                              (P.AR_MU,), P.AR_T)
        # the kernel solve_ivp itself chose (its generic kernel, fun by address; private
        # helpers) and a workspace of the kind solve_ivp pools
        solve_ivp_fast(fun, (0.0, t_bound), y0, args=args,
                       events=events[0] if events else None)
        kernel, addrs = next(v for k, v in ivp._KERNELS.items()
                             if k[0] is fun and k[1] == events)
        kargs = args if addrs is None else (addrs, args)
        n = y0.shape[0]
        cap = ivp.EVENT_CAPACITY
        slot = ivp._Slot(n, len(events), cap)
        loop = make_flat_loop(kernel)
        fun_loop = make_fun_loop(fun)
        ev = events[0] if events else None
        for rtol in BREAKDOWN_RTOLS:
            atol = ATOL_FACTOR * rtol
            slot.rtol.fill(rtol)
            slot.atol.fill(atol)
            if events:
                slot.direction[0], slot.terminal[0] = 1.0, 1
            nfev = solve_ivp_fast(fun, (0.0, t_bound), y0, args=args, events=ev, rtol=rtol,
                                  atol=atol).nfev
            calls = {
                "solve_ivp": lambda: solve_ivp_fast(fun, (0.0, t_bound), y0, args=args,
                                                    events=ev, rtol=rtol, atol=atol),
                "solve_ivp, span 1e-9 (fixed cost)": lambda: solve_ivp_fast(
                    fun, (0.0, 1e-9), y0, args=args, events=ev, rtol=rtol, atol=atol),
                "S.integrate_flat from Python": lambda: kernel(
                    0.0, t_bound, y0, kargs, 0.0, np.inf, 100_000, API_N_SUB, False,
                    slot.fbuf, slot.ibuf, cap),
                "S.integrate_flat in an njit loop": lambda: loop(
                    1000, t_bound, y0, kargs, API_N_SUB, slot.fbuf, slot.ibuf, cap),
                "nfev × fun in an njit loop": lambda: fun_loop(100_000, 0.0, y0, args),
            }
            # per-call times: the loops above run 1000 solves / 100000 evaluations
            per_call = {"S.integrate_flat in an njit loop": 1e-3,
                        "nfev × fun in an njit loop": nfev * 1e-5}
            timings = C.timeit_group(list(calls.values()))
            row = dict(problem=problem, rtol=rtol, nfev=nfev)
            for name, (t_min, t_med, _, _) in zip(calls, timings):
                f = per_call.get(name, 1.0)
                row[name] = t_min * f
                row[name + " (median)"] = t_med * f
            rows.append(row)
            C.print_flush(f"  breakdown {problem} {rtol:.0e}: " + ", ".join(
                f"{k} {C.fmt_time(row[k])}" for k in calls))
    return rows


# ----------------------------------------------------------------------------- report

BREAKDOWN_COLUMNS = ("solve_ivp", "solve_ivp, span 1e-9 (fixed cost)",
                     "S.integrate_flat from Python", "S.integrate_flat in an njit loop",
                     "nfev × fun in an njit loop")


def _floor_cells(r):
    if r.get("floor_step") is None:
        return "–"
    return (f"{C.fmt_time(r['floor_step'])}, {r['floor_step'] / (6 * r['rhs_chain_min']):.2f}; "
            f"{r['step_min'] / r['floor_step']:.2f}")


def report(api_rows, njit_rows, info, api_note, breakdown=(), peers=()):
    out = ["## Integrator (`bench/bench_integrator.py`)", "", C.machine_md(info), ""]
    if api_rows:
        out += [
            "### Python API: `granflow_fast.integrate.solve_ivp` vs `scipy.integrate.solve_ivp`",
            "",
            "granflow = `solve_ivp` with its defaults (fun in scipy's signature, returning "
            "an array; every step's events sampled at n_sub + 1 = 9 points); "
            "granflow-inplace = `solve_ivp(..., inplace=True)` with fun(t, y, dydt, *args) "
            "writing dy/dt; scipy tests the sign at the step ends only. granflow gets `@njit` "
            "fun/events; scipy-RK45 and scipy-DOP853 get their `.py_func` (the same source as "
            "plain Python/numpy), scipy-RK45-list a Python fun returning a list (scipy's "
            "fastest form of the same right-hand side). atol = 1e-3·rtol. Times per solve, "
            "the methods of one rtol timed with interleaved repeats: min and median over "
            f"{C.REPEATS} repeats (3 when one solve takes > {C.SLOW_CALL_SECONDS} s) of ≥ "
            f"{C.MIN_REPEAT_SECONDS} s each after a warm-up. Speed-ups are scipy RK45's t_min "
            "over this t_min (against scipy-RK45 and against scipy-RK45-list), at the same "
            "rtol and at equal error (RK45's log t vs log err "
            "interpolated at this error; `*` = extrapolated outside RK45's error range). "
            "(a) error = |X_t − exact|/exact, exact from Eq. 14; (b) error = ‖y(T) − y0‖₂.",
            ""]
        for problem in PROBLEMS:
            out += [f"#### ({'a' if problem == PROBLEMS[0] else 'b'}) {problem}", ""]
            tab = []
            for r in api_rows:
                if r["problem"] != problem:
                    continue
                tab.append([problem, f"{r['rtol']:.0e}", r["method"], r["nfev"],
                            C.fmt_err(r["err"]), C.fmt_time(r["t_min"]),
                            C.fmt_time(r["t_median"]), C.fmt_ratio(r["speedup_same_rtol"]),
                            C.fmt_ratio(r["speedup_equal_err"])
                            + ("*" if r["equal_err_extrapolated"] else ""),
                            C.fmt_ratio(r["speedup_equal_err_list"])
                            + ("*" if r["equal_err_extrapolated_list"] else "")])
            out += [C.md_table(["problem", "rtol", "method", "nfev", "error", "t_min",
                                "t_median", "speed-up vs RK45 (same rtol)",
                                "speed-up vs RK45 (equal error)",
                                "speed-up vs RK45-list (equal error)"], tab), ""]
        # target summary
        out += [f"#### Target: ≥ {TARGET_SPEEDUP:.0f}× faster than scipy RK45 at equal error "
                "(Python API)", ""]
        tab = []
        for problem in PROBLEMS:
            for gm in GRANFLOW_METHODS:
                g = [r for r in api_rows if r["problem"] == problem and r["method"] == gm]
                if not g:
                    continue
                inside = [r for r in g if not r["equal_err_extrapolated"]]
                sp = [r["speedup_equal_err"] for r in inside]
                npass = sum(s >= TARGET_SPEEDUP for s in sp)
                sp_same = [r["speedup_same_rtol"] for r in g]
                tab.append([problem, gm, f"{min(sp):.0f}× – {max(sp):.0f}×" if sp else "–",
                            f"{npass}/{len(sp)}",
                            f"{min(sp_same):.0f}× – {max(sp_same):.0f}×",
                            "PASS" if sp and npass == len(sp) else "FAIL"])
        out += [C.md_table(["problem", "method", "equal-error speed-up (range over rtols, interpolated "
                            "points only)", "rtols ≥ 100×", "same-rtol speed-up range",
                            "target"], tab), ""]
        r = next((x for x in api_rows if x["problem"] == "constant-friction"
                  and x["method"] == "granflow-inplace"
                  and x["rtol"] == TARGET_INPLACE_RTOL), None)
        if r is not None:
            sp = r["speedup_equal_err_list"]
            out += [f"#### Target: `solve_ivp(..., inplace=True)` ≥ "
                    f"{TARGET_INPLACE_SPEEDUP:.0f}× faster than scipy RK45 (fun returning a "
                    f"list) at equal error, rtol {TARGET_INPLACE_RTOL:.0e}, constant friction",
                    "", f"{C.fmt_ratio(sp)}{'*' if r['equal_err_extrapolated_list'] else ''}"
                    f" ({C.fmt_time(r['t_min'])} per solve): "
                    f"{'PASS' if sp >= TARGET_INPLACE_SPEEDUP else 'FAIL'}.", ""]
        # nfev agreement with scipy RK45 (same controller)
        same = []
        for problem in PROBLEMS:
            for rtol in RTOLS:
                a = next(r for r in api_rows if r["problem"] == problem and r["rtol"] == rtol
                         and r["method"] == "granflow")
                b = next(r for r in api_rows if r["problem"] == problem and r["rtol"] == rtol
                         and r["method"] == "scipy-RK45")
                same.append((problem, rtol, a["nfev"], b["nfev"]))
        diff = [s for s in same if s[2] != s[3]]
        out += ["nfev equal to scipy RK45's (same tableau and controller) in "
                f"{len(same) - len(diff)}/{len(same)} cases"
                + ("." if not diff else "; differs in: " + ", ".join(
                    f"{p} rtol {r:.0e} ({a} vs {b})" for p, r, a, b in diff) + "."), ""]
        if breakdown:
            out += ["#### Where the time of one `solve_ivp` call goes", "",
                    "The same solve through the layers, timed together (interleaved "
                    "repeats, t_min; median in brackets): the full `solve_ivp`; "
                    "`solve_ivp` over a span of 1e-9 (one step: the fixed cost of a call); "
                    "the compiled `integrate_flat` that `solve_ivp` calls (its generic kernel, "
                    "fun by address), from Python with "
                    "a pooled workspace (numba's dispatch, the kernel and boxing its result) "
                    "and per solve in an njit loop of 1000 solves (the kernel alone); and "
                    "nfev evaluations of `fun` alone (scipy's signature: each allocates its "
                    "result), chained, in an njit loop: a floor for any solver that calls "
                    f"`fun` nfev times. Defaults throughout (n_sub = {API_N_SUB}).", ""]
            tab = []
            for r in breakdown:
                rk = next(x["t_min"] for x in api_rows if x["problem"] == r["problem"]
                          and x["rtol"] == r["rtol"] and x["method"] == "scipy-RK45")
                tab.append([r["problem"], f"{r['rtol']:.0e}"]
                           + [f"{C.fmt_time(r[k])} ({C.fmt_time(r[k + ' (median)'])})"
                              for k in BREAKDOWN_COLUMNS]
                           + [C.fmt_ratio(rk / r["solve_ivp"]),
                              C.fmt_ratio(rk / r["S.integrate_flat in an njit loop"])])
            out += [C.md_table(["problem", "rtol", *BREAKDOWN_COLUMNS,
                                "scipy RK45 / solve_ivp", "scipy RK45 / kernel in njit loop"],
                                tab), "",
                    "(scipy RK45's t_min is from the work-precision table above, measured "
                    "a little earlier in the same run.)", ""]
    else:
        out += [f"### Python API: not measured ({api_note})", ""]

    if njit_rows:
        out += ["### From njit code: cost of one step vs 6 RHS evaluations", "",
                "`S = make_solver(rhs_inplace, events=..., inplace=True)`; `S.integrate` "
                f"called in an njit loop of many solves (n_sub = {N_SUB}); beside it "
                "solve_ivp's generic kernel (compiled once for every fun, which it calls by "
                "address through numba's first-class function type) in the same loop: the "
                "same steps (checked). Timed with their RHS loops with interleaved repeats; "
                "time per accepted step = loop time / accepted steps (includes rejected "
                "trials, the initial-step heuristic, event handling and per-solve set-up). "
                "RHS cost from an njit loop whose input depends on the previous output "
                "(\"chained\"); \"independent\" varies the input by the loop counter (the "
                "CPU can overlap evaluations). "
                f"Target: step / (6 RHS chained) ≤ {TARGET_STEP_RATIO} for n ≤ 4 (every "
                "problem here).", ""]
        tab = []
        for r in njit_rows:
            tab.append([r["problem"], r["n"], f"{r['rtol']:.0e}", r["n_steps"], r["nfev"],
                        C.fmt_time(r["t_solve_min"]),
                        f"{C.fmt_time(r['step_min'])} ({C.fmt_time(r['step_median'])})",
                        f"{C.fmt_time(r['generic_step_min'])} "
                        f"({C.fmt_time(r['generic_step_median'])})",
                        f"{C.fmt_time(r['rhs_chain_min'])} ({C.fmt_time(r['rhs_chain_median'])})",
                        C.fmt_time(r["rhs_indep_min"]),
                        f"{r['ratio']:.2f}", f"{r['generic_ratio']:.2f}",
                        f"{r['ratio_per_trial']:.2f}", f"{r['ratio_indep']:.2f}",
                        _floor_cells(r),
                        "PASS" if r["ratio"] <= TARGET_STEP_RATIO else "FAIL"])
        out += [C.md_table(["problem", "n", "rtol", "steps", "nfev", "t per solve",
                            "t per step min (median)", "generic kernel, t per step",
                            "RHS chained min (median)", "RHS independent min",
                            "step/(6 RHS chained)", "generic step/(6 RHS chained)",
                            "trial step/(6 RHS chained)", "step/(6 RHS indep.)",
                            "floor: scalar DP5 per step, /(6 RHS chained); step/floor",
                            f"≤ {TARGET_STEP_RATIO}"], tab), "",
                "\"trial step\" divides by all trial steps, (nfev − 2)/6, rejected ones "
                "included (the 2 are the initial evaluation and the initial-step heuristic). "
                "The floor (`bench/_floor.py`) is the same pair and controller written for "
                "one right-hand side with the state in scalars (registers): no arrays, "
                "workspace, events or checks; what any RK45 with scipy's control computes "
                "per step, timed in the same run (its own step count). "
                "The target column judges step/(6 RHS chained).", ""]
    if peers:
        out += [f"### Peers: the Arenstorf orbit, rtol {PEER_RTOL:.0e}, atol {PEER_ATOL:.0e}",
                "", "One period per solve, timed with interleaved repeats (t_min, median in "
                "brackets); error ‖y(T) − y0‖₂.  CyRK's and numbalsoda's right-hand sides "
                "are numba `cfunc`s of the same formulas; their solvers are called from an "
                "njit loop as their documentation shows, and from Python.  numbalsoda has no "
                "RK45: its dop853 (8th order) is timed at the same tolerances, so compare it "
                "at equal error, not per step.", ""]
        base = next(r for r in peers if r["method"].startswith("granflow make_solver"))
        tab = []
        for r in peers:
            tab.append([r["method"], C.fmt_time(r["t_solve_min"]) + " ("
                        + C.fmt_time(r["t_solve_median"]) + ")",
                        r["steps"] if r["steps"] is not None else "–",
                        C.fmt_time(r["step"]) if r["step"] else "–", C.fmt_err(r["err"]),
                        C.fmt_ratio(r["t_solve_min"] / base["t_solve_min"])])
        out += [C.md_table(["method", "t per solve", "accepted steps", "t per step",
                            "error", "t / make_solver's t"], tab), ""]
        cy = next((r for r in peers if r["method"].startswith("CyRK")
                   and "njit" in r["method"]), None)
        if cy is not None:
            ratio = cy["step"] / base["step"]
            out += [f"Target: the njit step ≥ {TARGET_CYRK_RATIO}× faster than CyRK's C++ "
                    f"RK45 per step: {ratio:.2f}× ({C.fmt_time(base['step'])} vs "
                    f"{C.fmt_time(cy['step'])}; {base['steps']} vs {cy['steps']} steps): "
                    f"{'PASS' if ratio >= TARGET_CYRK_RATIO else 'FAIL'}.", ""]
            fl = next((r for r in peers if r["method"].startswith("floor")), None)
            if fl is not None:
                need = cy["step"] / TARGET_CYRK_RATIO
                out += [f"Against the floor ({C.fmt_time(fl['step'])} per step): "
                        f"make_solver's step is {base['step'] / fl['step']:.2f}× it, "
                        f"CyRK's {cy['step'] / fl['step']:.2f}×; the target asks for "
                        f"{C.fmt_time(need)} per step, {need / fl['step']:.2f}× the floor.",
                        ""]
        else:
            out += ["CyRK is not installed (`pip install CyRK`): no CyRK rows.", ""]

    out += ["Compile and start-up times: `bench/bench_startup.py` (`results/startup.md`).", ""]
    return "\n".join(out)


def plot(api_rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"granflow": "o-", "granflow-inplace": "x-", "scipy-RK45": "s--",
              "scipy-RK45-list": "d--", "scipy-DOP853": "^:"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, problem in zip(axes, PROBLEMS):
        for method in METHODS:
            pts = [(r["t_min"], r["err"]) for r in api_rows
                   if r["problem"] == problem and r["method"] == method]
            ax.loglog([t for t, _ in pts], [max(e, 1e-17) for _, e in pts], styles[method],
                      label=method, ms=4)
        ax.set_title({"constant-friction": "(a) constant friction, X_t (Eq. 14)",
                      "arenstorf": "(b) Arenstorf orbit, ‖y(T) − y0‖"}[problem])
        ax.set_xlabel("time per solve_ivp call [s] (min of repeats)")
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(C.RESULTS / "integrator_work_precision.png", dpi=120)
    plt.close(fig)


def main():
    info = C.machine_info()
    C.print_flush(C.machine_md(info))
    from granflow_fast import integrate
    solve_ivp_fast = getattr(integrate, "solve_ivp", None)
    api_note = "" if solve_ivp_fast else "granflow_fast.integrate.solve_ivp is not importable"
    api_rows = part_api(solve_ivp_fast) if solve_ivp_fast else []
    breakdown = part_breakdown(solve_ivp_fast) if solve_ivp_fast else []
    njit_rows = part_njit()
    peers = part_peers()
    md = report(api_rows, njit_rows, info, api_note, breakdown, peers)
    (C.RESULTS / "integrator.md").write_text(md)
    (C.RESULTS / "integrator.json").write_text(json.dumps(
        dict(machine=info, api=api_rows, breakdown=breakdown, njit=njit_rows,
             peers=peers), indent=1))
    if api_rows:
        plot(api_rows)
    C.print_flush(md)


if __name__ == "__main__":
    main()
