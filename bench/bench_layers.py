"""Where a short ``solve_ivp`` goes, layer by layer, against the 100× budget (issue 2 §6).

On the constant-friction characteristic (problem (a) of ``bench_integrator.py``) at the
loose tolerances (rtol 1e-3 … 1e-7) where ``solve_ivp`` is less than 100× faster than
scipy's RK45, this times, with interleaved repeats:

- scipy RK45 (``.py_func`` of the same fun and event): the budget for 100× is 1/100 of it;
- ``solve_ivp`` as shipped;
- its kernel ``integrate_flat`` from Python through the compiled entry point that
  ``solve_ivp`` uses (unboxing the 14 arguments, the kernel, boxing its result) and in an
  njit loop (the kernel alone);
- two copies of ``solve_ivp`` made from its source text in which the kernel call is
  replaced by a stub returning a fresh copy of that call's result (so the Python layer
  is timed alone): one complete, one that returns right after the kernel call (its
  checks, settings cache and workspace pool, without building scipy's result);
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

import inspect
import json

import numpy as np
import scipy.integrate

import _common as C
import _problems as P
from bench_integrator import make_flat_loop

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
ATOL_FACTOR = 1e-3
#: Text of solve_ivp's kernel call and of the first statement after the pool's
#: ``finally`` (the start of building the result).
KERNEL_CALL = "(kernel or solver.integrate_flat)("
RESULT_START = "    if not ok:\n"
STUB_NAME = "_BENCH_STUB"

COLUMNS = ("scipy RK45", "solve_ivp", "kernel from Python", "kernel in an njit loop",
           "solve_ivp copy, stub kernel", "same, without building the result", "stub",
           "kernel in an njit loop, n_sub = 1", "kernel without events, to s_t")


def _copies_with_stub(ivp, stub):
    """Two copies of ``ivp.solve_ivp`` whose kernel call is ``stub(...)``: complete, and
    returning the kernel's output array before the result is built."""
    src = inspect.getsource(ivp.solve_ivp)
    if src.count(KERNEL_CALL) != 1 or src.count(RESULT_START) != 1:
        raise RuntimeError("solve_ivp's source no longer has the statements this script "
                           "edits; update KERNEL_CALL / RESULT_START")
    with_stub = src.replace(KERNEL_CALL, STUB_NAME + "(")
    cut = with_stub.index(RESULT_START)
    truncated = with_stub[:cut] + "    return out\n"
    copies = []
    for text in (with_stub, truncated):
        namespace = dict(vars(ivp))
        namespace[STUB_NAME] = stub
        exec(compile(text, f"<bench copy of {ivp.__name__}.solve_ivp>", "exec"), namespace)
        copies.append(namespace["solve_ivp"])
    return copies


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
    entry_types, entry = prep.entry
    if entry is None:
        raise RuntimeError("solve_ivp kept no compiled entry point for these args")
    solver, free = prep.pool_n[1]
    slot = free[-1]
    cap = ivp.EVENT_CAPACITY
    kernel_args = (0.0, P.CF_S_MAX, y0, args, prep.rtol, prep.first, prep.max_step,
                   prep.max_steps, prep.n_sub, prep.screen, prep.dense, slot.fbuf,
                   slot.ibuf, cap)
    head = entry(*kernel_args)
    scalars, out = head[:7], head[7]

    def stub(*_):
        return scalars + (out.copy(),)

    full_copy, truncated_copy = _copies_with_stub(ivp, stub)
    r_copy = ours(full_copy)
    if not (np.array_equal(r_copy.t, res.t) and np.array_equal(r_copy.y, res.y)
            and r_copy.t_events[0].tolist() == res.t_events[0].tolist()):
        raise RuntimeError("the stub copy of solve_ivp does not reproduce its result")
    # bench_integrator's njit loop fixes first_step, max_step and max_steps at
    # solve_ivp's defaults, which these calls use.
    if (prep.first, prep.max_step, prep.max_steps, prep.dense) != (
            0.0, np.inf, 100_000, False):
        raise RuntimeError("solve_ivp's defaults changed; update the njit loop")
    loop = make_flat_loop(solver.integrate_flat)
    loop_args = (P.CF_S_MAX, y0, args, prep.rtol, prep.n_sub, prep.screen, slot.fbuf,
                 slot.ibuf, cap)
    loop(1, *loop_args)
    # The event's share of the kernel: the same kernel sampling each step's event
    # values at its ends only (n_sub = 1, as scipy), and a kernel built without events
    # run to the exact tangency s_t (the same steps up to the last).
    nsub1_args = loop_args[:4] + (1,) + loop_args[5:]
    no_event = ivp._solver_for(P.cf_rhs, ())
    slot0 = ivp._Slot(len(y0), 0, cap)
    slot0.set_atol(atol, None)
    loop0 = make_flat_loop(no_event.integrate_flat)
    loop0_args = (P.cf_s_t(P.CF_R),) + loop_args[1:6] + (slot0.fbuf, slot0.ibuf, cap)
    loop0(1, *loop0_args)
    n_loop = 1000
    sci_fun, sci_ev = P.cf_rhs.py_func, P.cf_event.py_func
    calls = {
        "scipy RK45": lambda: scipy.integrate.solve_ivp(
            sci_fun, span, y0, method="RK45", args=args, events=sci_ev, rtol=rtol,
            atol=atol),
        "solve_ivp": ours,
        "kernel from Python": lambda: entry(*kernel_args),
        "kernel in an njit loop": lambda: loop(n_loop, *loop_args),
        "solve_ivp copy, stub kernel": lambda: ours(full_copy),
        "same, without building the result": lambda: ours(truncated_copy),
        "stub": stub,
        "kernel in an njit loop, n_sub = 1": lambda: loop(n_loop, *nsub1_args),
        "kernel without events, to s_t": lambda: loop0(n_loop, *loop0_args),
    }
    timings = C.timeit_group(list(calls.values()))
    row = dict(rtol=rtol, nfev=int(res.nfev), n_steps=int(res.n_steps))
    for name, (t_min, t_med, _, _) in zip(calls, timings):
        f = 1.0 / n_loop if name.startswith(("kernel in an njit", "kernel without")) \
            else 1.0
        row[name] = t_min * f
        row[name + " (median)"] = t_med * f
    row["budget"] = row["scipy RK45"] / 100.0
    row["python layer"] = row["solve_ivp copy, stub kernel"] - row["stub"]
    row["result building"] = (row["solve_ivp copy, stub kernel"]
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
           "brackets). The two `solve_ivp` copies are made from its source with the "
           "kernel call replaced by a stub that returns a fresh copy of the kernel's "
           "result (checked to give the same result as `solve_ivp`): Python layer = "
           "stub copy − stub; result building (the `OdeResult` dict and its arrays) = "
           "stub copy − the copy that returns before building it; boxing = kernel from "
           "Python − kernel in an njit loop; the event's share of the kernel = kernel "
           "in an njit loop − a kernel built without events, run to the exact tangency "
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
