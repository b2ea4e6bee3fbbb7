"""Where a short ``solve_ivp`` goes, layer by layer, against the 100× budget (issue 2 §6).

On the constant-friction characteristic (problem (a) of ``bench_integrator.py``) at the
loose tolerances (rtol 1e-3 … 1e-7) where ``solve_ivp`` is less than 100× faster than
scipy's RK45, this times, with interleaved repeats:

- scipy RK45 (``.py_func`` of the same fun and event): the budget for 100× is 1/100 of it;
- ``solve_ivp`` as shipped;
- its kernel ``integrate_flat`` from Python through the compiled entry point that
  ``solve_ivp`` uses (unboxing the 14 arguments, the kernel, boxing its result) and in an
  njit loop (the kernel alone);
- ``solve_ivp`` with its kernel call (``ivp._run``) replaced by a stub returning a
  fresh copy of that call's result (so the Python layer is timed alone): complete, and
  with the building of scipy's result (``ivp._result``) replaced too (its checks,
  settings cache and workspace pool only);
- the stub alone;
- the event's share of the kernel: the kernel with n_sub = 1 (event values at the step
  ends only) and a kernel built without events, run to the exact tangency s_t.

Python layer = stub copy − stub; building the result (the ``OdeResult`` dict and its
arrays, views of the kernel's one output array) = complete copy − truncated copy.  The
floor of this design, kept compatible with scipy's result, is kernel from Python + result
building: if it exceeds the budget, no leaner argument checking can reach 100×.

Run: ``PYTHONPATH=src python bench/bench_layers.py`` (~1.5 minutes); writes
``bench/results/layers.md`` and ``layers.json``.
"""

from __future__ import annotations

import json

import numpy as np
import scipy.integrate

import _common as C
import _problems as P
from bench_integrator import make_flat_loop

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
ATOL_FACTOR = 1e-3

COLUMNS = ("scipy RK45", "solve_ivp", "kernel from Python", "kernel in an njit loop",
           "solve_ivp, stub kernel", "same, without building the result", "stub",
           "kernel in an njit loop, n_sub = 1", "kernel without events, to s_t")


class _Stubbed:
    """``solve_ivp`` with ``ivp._run`` (the kernel call) replaced by ``stub`` and, if
    ``no_result``, ``ivp._result`` (building scipy's result) by a function returning
    the kernel's output array; the real functions are put back after each call."""

    def __init__(self, ivp, stub, no_result):
        self.ivp, self.stub, self.no_result = ivp, stub, no_result

    def __call__(self, *a, **k):
        ivp = self.ivp
        run, result = ivp._run, ivp._result
        ivp._run = self.stub
        if self.no_result:
            ivp._result = lambda *r: r[-2]
        try:
            return ivp.solve_ivp(*a, **k)
        finally:
            ivp._run, ivp._result = run, result


def measure(rtol):
    from granflow_fast.integrate import ivp, solve_ivp

    y0 = np.array(P.CF_Y0)
    args = (P.CF_R,)
    span = (0.0, P.CF_S_MAX)
    atol = ATOL_FACTOR * rtol

    def ours(fn=solve_ivp):
        return fn(P.cf_rhs, span, y0, args=args, events=P.cf_event, rtol=rtol, atol=atol)

    res = ours()
    ours()   # the second call goes through the compiled entry point
    prep = ivp._LAST
    entry_types, entry, addrs = prep.entry
    if entry is None:
        raise RuntimeError("solve_ivp kept no compiled entry point for these args")
    slot = prep.pool_n[1][-1]
    cap = ivp.EVENT_CAPACITY
    kargs = args if addrs is None else (addrs, args)
    kernel_args = (0.0, P.CF_S_MAX, y0, kargs, prep.first, prep.max_step,
                   prep.max_steps, prep.n_sub, prep.dense, slot.fbuf, slot.ibuf, cap)
    recorded = ivp._run(prep, 0.0, P.CF_S_MAX, y0, args, prep.dense)

    def stub(*_):
        return recorded[:-1] + (recorded[-1].copy(),)

    full_copy = _Stubbed(ivp, stub, False)
    truncated_copy = _Stubbed(ivp, stub, True)
    r_copy = ours(full_copy)
    if not (np.array_equal(r_copy.t, res.t) and np.array_equal(r_copy.y, res.y)
            and r_copy.t_events[0].tolist() == res.t_events[0].tolist()):
        raise RuntimeError("solve_ivp with the stub kernel does not reproduce its result")
    # bench_integrator's njit loop fixes first_step, max_step and max_steps at
    # solve_ivp's defaults, which these calls use.
    if (prep.first, prep.max_step, prep.max_steps, prep.dense) != (
            0.0, np.inf, 100_000, False):
        raise RuntimeError("solve_ivp's defaults changed; update the njit loop")
    kernel = ivp._KERNELS[(P.cf_rhs, (P.cf_event,), False,
                           tuple(C.numba_types(args)))][0]
    loop = make_flat_loop(kernel)
    loop_args = (P.CF_S_MAX, y0, kargs, prep.n_sub, slot.fbuf, slot.ibuf, cap)
    loop(1, *loop_args)
    # The event's share of the kernel: the same kernel sampling each step's event
    # values at its ends only (n_sub = 1, as scipy), and the kernel without events
    # run to the exact tangency s_t (the same steps up to the last).
    nsub1_args = loop_args[:3] + (1,) + loop_args[4:]
    solve_ivp(P.cf_rhs, (0.0, P.cf_s_t(P.CF_R)), y0, args=args, rtol=rtol, atol=atol)
    prep0 = ivp._LAST
    slot0 = prep0.pool_n[1][-1]
    addrs0 = prep0.entry[2]
    loop0_args = (P.cf_s_t(P.CF_R), y0, args if addrs0 is None else (addrs0, args),
                  prep.n_sub, slot0.fbuf, slot0.ibuf, cap)
    loop(1, *loop0_args)
    n_loop = 1000
    sci_fun, sci_ev = P.cf_rhs.py_func, P.cf_event.py_func
    calls = {
        "scipy RK45": lambda: scipy.integrate.solve_ivp(
            sci_fun, span, y0, method="RK45", args=args, events=sci_ev, rtol=rtol,
            atol=atol),
        "solve_ivp": ours,
        "kernel from Python": lambda: entry(*kernel_args),
        "kernel in an njit loop": lambda: loop(n_loop, *loop_args),
        "solve_ivp, stub kernel": lambda: ours(full_copy),
        "same, without building the result": lambda: ours(truncated_copy),
        "stub": stub,
        "kernel in an njit loop, n_sub = 1": lambda: loop(n_loop, *nsub1_args),
        "kernel without events, to s_t": lambda: loop(n_loop, *loop0_args),
    }
    timings = C.timeit_group(list(calls.values()))
    row = dict(rtol=rtol, nfev=int(res.nfev), n_steps=int(res.n_steps))
    for name, (t_min, t_med, _, _) in zip(calls, timings):
        f = 1.0 / n_loop if name.startswith(("kernel in an njit", "kernel without")) \
            else 1.0
        row[name] = t_min * f
        row[name + " (median)"] = t_med * f
    row["budget"] = row["scipy RK45"] / 100.0
    row["python layer"] = row["solve_ivp, stub kernel"] - row["stub"]
    row["result building"] = (row["solve_ivp, stub kernel"]
                              - row["same, without building the result"])
    row["boxing"] = row["kernel from Python"] - row["kernel in an njit loop"]
    row["floor"] = row["kernel from Python"] + row["result building"]
    row["event"] = row["kernel in an njit loop"] - row["kernel without events, to s_t"]
    row["event sampling"] = (row["kernel in an njit loop"]
                             - row["kernel in an njit loop, n_sub = 1"])
    C.print_flush(f"  rtol {rtol:.0e}: " + ", ".join(
        f"{k} {C.fmt_time(row[k])}" for k in (*COLUMNS, "budget", "floor")))
    return row


def report(rows, info):
    out = ["## Layers of a short `solve_ivp` (`bench/bench_layers.py`)", "",
           C.machine_md(info), "",
           "Constant-friction characteristic (problem (a) of `bench_integrator.py`, "
           "terminal event at α = π/2), atol = 1e-3·rtol, solve_ivp's defaults. All "
           "columns of one rtol timed with interleaved repeats; t_min (median in "
           "brackets). The stubbed `solve_ivp` calls have the kernel call (`ivp._run`) "
           "replaced by a stub that returns a fresh copy of its result (checked to give "
           "the same result as `solve_ivp`): Python layer = stubbed − stub; result "
           "building (the `OdeResult` dict and its arrays) = stubbed − stubbed without "
           "building it (`ivp._result` stubbed too); boxing = kernel from "
           "Python − kernel in an njit loop; the event's share of the kernel = kernel "
           "in an njit loop − the kernel without events, run to the exact tangency "
           "s_t (the same steps up to the last); of it, n_sub = 8 vs 1 = kernel − the same "
           "kernel with n_sub = 1 (event values at the step ends only; negative where the "
           "finer bracket shortens the root search more than sampling costs). Budget = scipy "
           "RK45 / 100 (the time that "
           "100× at this rtol allows: both take the same steps); floor = kernel from "
           "Python + result building.", ""]
    tab = []
    for r in rows:
        tab.append([f"{r['rtol']:.0e}", str(r["nfev"]),
                    *[f"{C.fmt_time(r[k])} ({C.fmt_time(r[k + ' (median)'])})"
                      for k in COLUMNS[:4]],
                    C.fmt_time(r["event"]), C.fmt_time(r["event sampling"]),
                    C.fmt_time(r["boxing"]), C.fmt_time(r["python layer"]),
                    C.fmt_time(r["result building"]), C.fmt_time(r["budget"]),
                    C.fmt_time(r["floor"]),
                    "floor > budget" if r["floor"] > r["budget"] else "floor ≤ budget"])
    out += [C.md_table(["rtol", "nfev", *COLUMNS[:4], "of it: event",
                        "of that: n_sub = 8 vs 1", "boxing", "Python layer",
                        "of it: result building", "budget (scipy/100)", "floor",
                        "verdict"], tab), ""]
    return "\n".join(out) + "\n"


def main():
    info = C.machine_info()
    C.print_flush(C.machine_md(info))
    rows = [measure(rtol) for rtol in RTOLS]
    md = report(rows, info)
    (C.RESULTS / "layers.md").write_text(md)
    (C.RESULTS / "layers.json").write_text(json.dumps(dict(machine=info, rows=rows),
                                                      indent=1))
    C.print_flush(md)


if __name__ == "__main__":
    main()
