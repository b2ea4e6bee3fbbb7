"""The rough-wall solve (issue 13): the default call, its scipy reference, the old engine.

One run measures, on the nine slopes of ``tests/data/rough_quadrature.json`` (tanθ - μs =
1e-4 ... μ2 - tanθ = 1e-4, 22.6° among them):

* ``default``: ``gf.solve_channel(θ)`` as a user calls it (rough wall, profiles on, the
  default rtol ``api.DEFAULT_RTOL_ROUGH``); also ``profiles=False`` and the compiled kernel
  alone (``physics.matching.builtin_solve_rough(..., dense=True)``, what the default call
  runs, without the Bagnold no-slip solve and the result object), both labelled;
* ``reference``: ``reference.matching.solve_rough(θ)``, the same algorithm on scipy
  (``solve_ivp`` RK45 with Python right-hand sides), at the same settings (default rtol,
  profiles on), ``REF_REPEATS`` repeats, and the ratio reference / default;
* ``old``: the engine before issue 13 (git a252b23, checked out at ``--old``), imported in a
  subprocess (``bench/_rough_old_child.py``) in the same run, slope by slope right after the
  new engine and the reference: its default call and ``rtol = OLD_RTOL_FINE`` (its rtol
  giving about 1e-8);
* errors: the largest relative error of h_max, v_max, q and w_wall_surface against the
  stored quadrature values (``tests/quad_matching.py``, good to <= 1e-9), and the check
  ``rel_accuracy >= error``;
* a work-precision diagram (rtol 1e-5 ... 1e-10, the default call's form) at 22.6° and at
  μ2 - tanθ = 1e-4, new and old (and the reference at 22.6°);
* the breakdown of the default call: outer steps (accepted / rejected), shootings, traces per
  shooting, RHS evaluations per trace, fallbacks, time per RHS evaluation;
* the targets of issue 13 (<= 5 ms at 22.6°, <= 10 ms at every slope, error <= 1e-8);
* robustness: ``gf.sweep`` over ``SWEEP_N`` slopes spanning the range at the defaults
  (failures, time), and ``solve_channel(θ, profiles=False)`` at the same slopes (the
  fallbacks, which the sweep table does not carry, and a bit-for-bit check of the rows).

Times: min and median over interleaved repeats (``_common.timeit_group``); ``uptime`` at the
start and the end.  Run: ``PYTHONPATH=src python bench/bench_rough.py [--old DIR] [--quick]``.
Writes ``bench/results/rough.md``, ``rough.json`` and ``rough_work_precision.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common as C

TABLE_PATH = C.ROOT / "tests" / "data" / "rough_quadrature.json"
MAIN_THETA = 22.6
WP_RTOLS = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
REF_WP_RTOLS = [1e-5, 1e-6, 1e-7]
REF_REPEATS = 2
#: The old engine's rtol for about 1e-8 (its error at rtol 1e-9, measured: 4e-11 ... 3e-8).
OLD_RTOL_FINE = 1e-9
OLD_DIR = os.environ.get("GRANFLOW_OLD_CHECKOUT", "/work/old_a252b23")
SCALARS = ("h_max", "v_max", "q", "w_wall_surface")
TARGET_MAIN = 5e-3
TARGET_ALL = 10e-3
TARGET_ERR = 1e-8
SWEEP_N = 1000
SWEEP_EDGE = 1e-4
N_TRACE_LOOP = 200
N_RHS_LOOP = 200_000


def load_table():
    t = json.loads(TABLE_PATH.read_text())
    return {e["theta_deg"]: e for e in t["slopes"]}


def max_rel_err(get, ref):
    """Largest relative error of the SCALARS (``get(name)``) against the table entry."""
    worst = 0.0
    for k in SCALARS:
        x = float(get(k))
        worst = max(worst, abs(x / ref[k] - 1.0) if math.isfinite(x) else math.inf)
    return worst


def uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "?"


def time_once(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts), out


# ------------------------------------------------------------------ the new engine

def kernel_call(theta, rtol=None):
    """The compiled kernel as solve_channel calls it (dense output on)."""
    from granflow_fast import api
    from granflow_fast.physics import matching as mz
    from granflow_fast.rheology import JopLaw

    rtol = api.DEFAULT_RTOL_ROUGH if rtol is None else rtol
    t = math.tan(math.radians(theta))
    p = JopLaw().params
    return lambda: mz.builtin_solve_rough(t, p, rtol, rtol * mz.INNER_RTOL_FACTOR, True,
                                          mz.DEFAULT_CFG)


def breakdown(theta, t_call):
    """Work of the default call at θ (kernel counters), with the time per RHS evaluation."""
    from granflow_fast.physics import matching as mz

    st, sc, cn, steps, prof = kernel_call(theta)()
    n_shoot, n_tr, nfev = int(cn[mz.C_SHOOT]), int(cn[mz.C_TRACE]), int(cn[mz.C_NFEV])
    return {"theta": theta, "status": int(st),
            "steps_a": int(steps[mz.K_STEPS_A]), "steps_b": int(steps[mz.K_STEPS_B]),
            "rejected_a": int(steps[mz.K_REJ_A]), "rejected_b": int(steps[mz.K_REJ_B]),
            "switches": int(steps[mz.K_SWITCHES]), "shootings": n_shoot, "traces": n_tr,
            "nfev": nfev, "fallbacks": int(cn[mz.C_FALLBACK]),
            "single": int(cn[mz.C_SINGLE]), "t_call": t_call, "t_per_nfev": t_call / nfev}


def measure_floor(theta):
    """Where the time of one trace goes at θ: the right-hand sides alone, in njit loops.

    A line of the matching zone (δ = 0.15, v = 0.75 v*, tangent in phase 2) is traced
    ``N_TRACE_LOOP`` times in an njit loop with preallocated workspaces (the cost of a
    trace as the shooting pays it), and each phase's right-hand side is evaluated
    ``N_RHS_LOOP`` times in an njit loop over that line's range (its input depending on
    the previous output, so nothing is hoisted).  The difference per evaluation is the
    integrator's own cost (step, error norm, controller, event sampling, dense output).
    """
    import numpy as np
    from numba import njit

    from granflow_fast.physics import characteristics as ch
    from granflow_fast.physics import tangency as tg
    from granflow_fast.rheology import JopLaw

    T = tg.BUILTIN
    rhs1, rhs2, trace, workspaces = T.rhs1, T.rhs2, T.trace, T.workspaces
    K = ch.BUILTIN
    p = JopLaw().params
    t = math.tan(math.radians(theta))
    H, _ = ch.builtin_H_star(t, p)
    v = 0.75 / math.sqrt(H)
    delta = 0.15
    rtol = 5e-9 * 0.1

    @njit
    def loop_trace(n, tw, out):
        for _ in range(n):
            out[tg.NFEV] = 0.0
            trace(t, delta, v, p, rtol, math.inf, tw, out)
        return out[tg.NFEV]

    @njit
    def loop_rhs(n, lo, hi, phase, args):
        y = np.zeros(tg.N_STATE)
        dydt = np.zeros(tg.N_STATE)
        y[0] = 0.3
        acc = 0.0
        for i in range(n):
            x = lo + (hi - lo) * ((i % 997) + 0.5) / 997.0 + 1e-300 * acc
            if phase == 1:
                rhs1(x, y, dydt, *args)
            else:
                rhs2(x, y, dydt, *args)
            acc += dydt[0]
        return acc

    out = np.zeros(tg.N_OUT)
    tw = workspaces()
    loop_trace(1, tw, out)
    nfev = int(out[tg.NFEV])
    eta_t = float(out[tg.ETA])
    Ir = p[3]
    I_H = Ir * v
    bs = K.beta_star(v, t, p)
    jn_h = K.Jn_I(I_H, p)
    # the trace's arguments of its right-hand sides (the last one μ_w = inf: the rough wall)
    args = (t, bs - delta, v, 2.0 * jn_h * delta, K.mu_I(I_H, p), p, K.dbeta_star(v, t, p),
            2.0 * jn_h, 2.0 * Ir * K.dJn_I(I_H, p) * delta, K.dmu_I(I_H, p), math.inf)
    ranges = {1: (0.0, tg.W_SWITCH), 2: (1.001 * math.sqrt(eta_t), math.sqrt(tg.ETA_SWITCH))}
    for ph, (lo, hi) in ranges.items():
        loop_rhs(10, lo, hi, ph, args)
    (t_tr, t_tr_med, _, _), = C.timeit_group([lambda: loop_trace(N_TRACE_LOOP, tw, out)])
    times = C.timeit_group([lambda ph=ph, r=r: loop_rhs(N_RHS_LOOP, r[0], r[1], ph, args)
                            for ph, r in ranges.items()])
    t_trace = t_tr / N_TRACE_LOOP
    return {"theta": theta, "delta": delta, "v_over_vstar": 0.75, "rtol_in": rtol,
            "nfev_trace": nfev, "t_trace": t_trace, "t_trace_per_nfev": t_trace / nfev,
            "t_rhs1": times[0][0] / N_RHS_LOOP, "t_rhs2": times[1][0] / N_RHS_LOOP}


def measure_default(thetas, table, ref_repeats):
    import granflow_fast as gf
    from granflow_fast.reference import matching as rm

    rows = []
    for th in thetas:
        fns = [lambda: gf.solve_channel(th), lambda: gf.solve_channel(th, profiles=False),
               kernel_call(th)]
        times = C.timeit_group(fns)
        r = gf.solve_channel(th)
        rn = gf.solve_channel(th, profiles=False)
        t_ref, t_ref_med, rr = time_once(lambda: rm.solve_rough(th), ref_repeats)
        row = {"theta": th, "t_default": times[0][0], "t_default_median": times[0][1],
               "t_noprof": times[1][0], "t_noprof_median": times[1][1],
               "t_kernel": times[2][0], "t_kernel_median": times[2][1],
               "t_ref": t_ref, "t_ref_median": t_ref_med, "ref_repeats": ref_repeats,
               "status": r.status, "rtol": r.rtol, "rel_accuracy": r.rel_accuracy,
               "err": max_rel_err(lambda k: getattr(r, k), table[th]),
               "err_noprof": max_rel_err(lambda k: getattr(rn, k), table[th]),
               "err_per_scalar": {k: getattr(r, k) / table[th][k] - 1.0 for k in SCALARS},
               "ref_status": rr.status,
               "ref_err": max_rel_err(lambda k: rr[k], table[th]),
               "ref_vs_new": max(abs(getattr(r, k) / rr[k] - 1.0) for k in SCALARS),
               "ref_work": {k: int(rr[k]) for k in (
                   "nfev", "n_traces", "n_shootings", "n_fallbacks", "n_steps_a", "n_steps_b",
                   "n_rejected_a", "n_rejected_b", "n_switches")},
               "nfev": r.nfev, "n_traces": r.n_traces, "n_shootings": r.n_shootings,
               "n_fallbacks": r.n_fallbacks}
        row["breakdown"] = breakdown(th, row["t_default"])
        rows.append(row)
        C.print_flush(f"{th:.6g}: default {C.fmt_time(row['t_default'])}, no profiles "
                      f"{C.fmt_time(row['t_noprof'])}, kernel {C.fmt_time(row['t_kernel'])}, "
                      f"reference {C.fmt_time(t_ref)}, err {row['err']:.1e}")
    return rows


def measure_wp(wp_thetas, table, ref_repeats):
    import granflow_fast as gf
    from granflow_fast.reference import matching as rm

    pts = []
    for th in wp_thetas:
        for rtol in WP_RTOLS:
            (tmin, tmed, _, _), = C.timeit_group([lambda: gf.solve_channel(th, rtol=rtol)])
            r = gf.solve_channel(th, rtol=rtol)
            pts.append({"method": "new", "theta": th, "rtol": rtol, "t_min": tmin,
                        "t_median": tmed, "status": r.status,
                        "err": max_rel_err(lambda k: getattr(r, k), table[th]),
                        "rel_accuracy": r.rel_accuracy, "nfev": r.nfev})
        if th != MAIN_THETA:
            continue
        for rtol in REF_WP_RTOLS:
            tmin, tmed, rr = time_once(lambda: rm.solve_rough(th, rtol=rtol), ref_repeats)
            pts.append({"method": "reference", "theta": th, "rtol": rtol, "t_min": tmin,
                        "t_median": tmed, "status": rr.status,
                        "err": max_rel_err(lambda k: rr[k], table[th]), "nfev": int(rr.nfev)})
        C.print_flush(f"work-precision {th:.6g} done")
    return pts


# ------------------------------------------------------------------ the old engine

def measure_old(old_dir, thetas, wp_thetas, table):
    """The old engine in a subprocess (its own package path and numba cache)."""
    src = Path(old_dir) / "src"
    if not (src / "granflow_fast" / "__init__.py").exists():
        C.print_flush(f"old engine not found at {old_dir}: skipped")
        return None
    cache = Path(tempfile.gettempdir()) / f"granflow-bench-old-{Path(old_dir).name}"
    cache.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), str(C.BENCH_DIR)]),
               NUMBA_CACHE_DIR=str(cache))
    with tempfile.TemporaryDirectory() as tmp:
        cfg, out = Path(tmp) / "in.json", Path(tmp) / "out.json"
        cfg.write_text(json.dumps({"thetas": thetas, "rtol_fine": OLD_RTOL_FINE,
                                   "wp_thetas": wp_thetas, "wp_rtols": WP_RTOLS}))
        p = subprocess.run([sys.executable, str(C.BENCH_DIR / "_rough_old_child.py"),
                            str(cfg), str(out)], env=env, cwd=str(C.ROOT))
        if p.returncode != 0:
            C.print_flush(f"old engine child failed (exit {p.returncode})")
            return None
        res = json.loads(out.read_text())
    for rec in res["default"] + res["wp"]:
        rec["err"] = (max_rel_err(lambda k: rec[k], table[rec["theta"]])
                      if rec["status"] == "ok" else math.inf)
    return res


def _add_old(acc, res):
    if acc is None or res is None:
        return None
    acc["default"] += res["default"]
    acc["wp"] += res["wp"]
    acc["package"] = res["package"]
    return acc


# ------------------------------------------------------------------ robustness

def measure_sweep(n):
    import numpy as np

    import granflow_fast as gf

    tans = np.linspace(0.38 + SWEEP_EDGE, 0.64 - SWEEP_EDGE, n)
    thetas = np.degrees(np.arctan(tans))
    gf.sweep(thetas[:4], wall="rough", threads=2, progress=False)  # compile / load
    t = time.perf_counter()
    res = gf.sweep(thetas, wall="rough", threads=2, progress=False)
    t_sweep = time.perf_counter() - t
    status = np.asarray(res["status"])
    fail = np.flatnonzero(status != 0)
    t = time.perf_counter()
    singles = [gf.solve_channel(float(th), profiles=False) for th in thetas]
    t_loop = time.perf_counter() - t
    fallbacks = np.array([r.n_fallbacks for r in singles])
    same = all(getattr(r, k) == res[k][i] for i, r in enumerate(singles)
               for k in ("h_max", "v_max", "q", "w_wall_surface", "nfev"))
    out = {"n": n, "tan_first": float(tans[0]), "tan_last": float(tans[-1]),
           "t_sweep_2_threads": t_sweep, "t_loop_1_thread": t_loop,
           "failures": int(fail.size), "failed_thetas": [float(x) for x in thetas[fail]],
           "kernel_status_of_failures": [int(x) for x in np.asarray(res["kernel_status"])[fail]],
           "loop_failures": sum(r.status != "ok" for r in singles),
           "n_fallbacks_total": int(fallbacks.sum()),
           "points_with_fallback": int((fallbacks > 0).sum()),
           "max_fallbacks_per_point": int(fallbacks.max()),
           "bit_identical_to_solve_channel": bool(same),
           "nfev_total": int(np.sum(res["nfev"])), "traces_total": int(np.sum(res["n_traces"]))}
    C.print_flush(f"sweep: {out['failures']} failures, {t_sweep:.1f} s, "
                  f"{out['n_fallbacks_total']} fallbacks")
    return out


# ------------------------------------------------------------------ report

def _ok(b):
    return "met" if b else "**missed**"


def report(info, up0, up1, rows, wp, old, sweep, floor, wall_time):
    table_default = []
    for r in rows:
        table_default.append([
            f"{r['theta']:.6g}", C.fmt_time(r["t_default"]), C.fmt_time(r["t_default_median"]),
            C.fmt_time(r["t_noprof"]), C.fmt_time(r["t_kernel"]), C.fmt_time(r["t_ref"]),
            C.fmt_ratio(r["t_ref"] / r["t_default"]), C.fmt_err(r["err"]),
            C.fmt_err(r["ref_err"]), C.fmt_err(r["ref_vs_new"]),
            f"{r['rel_accuracy']:.0e}", "yes" if r["rel_accuracy"] >= r["err"] else "**no**"])
    old_rows = []
    if old:
        by = {(d["theta"], d["call"]): d for d in old["default"]}
        for r in rows:
            d0, d1, d2 = (by[(r["theta"], c)] for c in ("default", "default, profiles=False",
                                                        "rtol_fine"))
            old_rows.append([
                f"{r['theta']:.6g}", f"{d0['rtol']:.0e}", C.fmt_time(d0["t_min"]),
                C.fmt_err(d0["err"]), C.fmt_time(d1["t_min"]), C.fmt_time(d2["t_min"]),
                C.fmt_err(d2["err"]), C.fmt_time(r["t_default"]), C.fmt_err(r["err"]),
                C.fmt_ratio(d0["t_min"] / r["t_default"]),
                C.fmt_ratio(d2["t_min"] / r["t_default"])])
    bd = []
    for r in rows:
        b = r["breakdown"]
        bd.append([f"{b['theta']:.6g}", f"{b['steps_a']} + {b['steps_b']}",
                   f"{b['rejected_a']} + {b['rejected_b']}", b["switches"], b["shootings"],
                   b["traces"], f"{b['traces'] / b['shootings']:.2f}",
                   f"{b['single'] / b['shootings']:.0%}", b["nfev"],
                   f"{b['nfev'] / b['traces']:.0f}", b["fallbacks"],
                   C.fmt_time(b["t_per_nfev"])])
    main = next(r for r in rows if r["theta"] == MAIN_THETA)
    rw = main["ref_work"]
    ref_bd = [
        ["outer steps accepted (A + B)", f"{main['breakdown']['steps_a']} + "
         f"{main['breakdown']['steps_b']}", f"{rw['n_steps_a']} + {rw['n_steps_b']}"],
        ["rejected (A + B)", f"{main['breakdown']['rejected_a']} + "
         f"{main['breakdown']['rejected_b']}", f"{rw['n_rejected_a']} + {rw['n_rejected_b']}"],
        ["shootings", main["n_shootings"], rw["n_shootings"]],
        ["traces", main["n_traces"], rw["n_traces"]],
        ["RHS evaluations (traces)", main["nfev"], rw["nfev"]],
        ["fallbacks", main["n_fallbacks"], rw["n_fallbacks"]],
        ["time of the call", C.fmt_time(main["t_default"]), C.fmt_time(main["t_ref"])],
        ["time per RHS evaluation (all work / nfev)", C.fmt_time(main["t_default"] / main["nfev"]),
         C.fmt_time(main["t_ref"] / rw["nfev"])],
    ]
    fl = []
    if floor:
        t_rhs = 0.5 * (floor["t_rhs1"] + floor["t_rhs2"])
        n_main = main["nfev"]
        fl = [
            ["one trace in an njit loop (δ = 0.15, v = 0.75 v*, rtol_in "
             f"{floor['rtol_in']:g})", f"{C.fmt_time(floor['t_trace'])}, "
             f"{floor['nfev_trace']} RHS evals, {C.fmt_time(floor['t_trace_per_nfev'])} per eval"],
            ["right-hand side alone, phase 1 (w) / phase 2 (u)",
             f"{C.fmt_time(floor['t_rhs1'])} / {C.fmt_time(floor['t_rhs2'])}"],
            ["integrator's own cost per RHS eval (trace per eval − RHS)",
             C.fmt_time(floor["t_trace_per_nfev"] - t_rhs)],
            [f"default call at {MAIN_THETA}°, per RHS eval of its traces",
             f"{C.fmt_time(main['t_default'] / n_main)} ({n_main} evals)"],
            [f"its {n_main} evals at the njit-loop trace cost (trace floor)",
             f"{C.fmt_time(n_main * floor['t_trace_per_nfev'])} "
             f"({n_main * floor['t_trace_per_nfev'] / main['t_default']:.0%} of the call)"],
            [f"its {n_main} evals at the RHS cost alone (RHS floor)",
             C.fmt_time(n_main * t_rhs)],
            [f"RHS evals that fit in {C.fmt_time(TARGET_MAIN)} at the njit-loop trace cost",
             f"{TARGET_MAIN / floor['t_trace_per_nfev']:.0f}"],
        ]
    worst_t = max(r["t_default"] for r in rows)
    worst_t_th = max(rows, key=lambda r: r["t_default"])["theta"]
    worst_e = max(r["err"] for r in rows)
    worst_e_th = max(rows, key=lambda r: r["err"])["theta"]
    targets = [
        ["default call ≤ 5 ms at 22.6°", C.fmt_time(main["t_default"]),
         _ok(main["t_default"] <= TARGET_MAIN)],
        ["default call ≤ 10 ms at every slope", f"worst {C.fmt_time(worst_t)} at "
         f"{worst_t_th:.6g}°", _ok(worst_t <= TARGET_ALL)],
        ["error ≤ 1e-8 at every slope (defaults)", f"worst {worst_e:.1e} at {worst_e_th:.6g}°",
         _ok(worst_e <= TARGET_ERR)],
        ["rel_accuracy ≥ measured error at every slope", "",
         _ok(all(r["rel_accuracy"] >= r["err"] for r in rows))],
        ["profiles=True ≤ 1.2 × profiles=False", "worst "
         f"{max(r['t_default'] / r['t_noprof'] for r in rows):.2f}×",
         _ok(all(r["t_default"] <= 1.2 * r["t_noprof"] for r in rows))],
    ]
    if sweep:
        targets.append([f"sweep of {sweep['n']} slopes: no failure", f"{sweep['failures']} "
                        f"failures", _ok(sweep["failures"] == 0)])
    wp_rows = []
    for pt in sorted(wp, key=lambda d: (d["theta"], d["method"], -d["rtol"])):
        wp_rows.append([f"{pt['theta']:.6g}", pt["method"], f"{pt['rtol']:.0e}",
                        C.fmt_err(pt["err"]), C.fmt_time(pt["t_min"]), pt["nfev"]])
    for pt in (old["wp"] if old else []):
        wp_rows.append([f"{pt['theta']:.6g}", "old (a252b23)", f"{pt['rtol']:.0e}",
                        C.fmt_err(pt["err"]), C.fmt_time(pt["t_min"]), pt["nfev"]])
    md = ["## Rough wall: the default solve, its scipy reference, the old engine "
          "(`bench/bench_rough.py`)", "",
          C.machine_md(info), "", f"`uptime` at the start: `{up0}`; at the end: `{up1}`; "
          f"wall time of the script {wall_time:.0f} s.", "",
          "Error = largest relative error of h_max, v_max, q, w_wall_surface against the "
          "stored quadrature values (`tests/data/rough_quadrature.json`, <= 1e-9). Times are "
          "minima over interleaved repeats (5 × ≥ 0.2 s); the reference: min of "
          f"{REF_REPEATS} calls.", "",
          "### The default call `gf.solve_channel(θ)` (profiles on, rtol "
          f"{rows[0]['rtol']:g}) and its scipy reference", "",
          C.md_table(["θ°", "default t_min", "t_median", "profiles=False", "kernel alone",
                      "reference (scipy)", "reference ÷ default", "error", "reference error",
                      "default vs reference", "rel_accuracy", "rel_accuracy ≥ error"],
                     table_default), "",
          "`profiles=False` and `kernel alone` (`builtin_solve_rough`, dense output on, "
          "without the Bagnold no-slip solve and the result object) are labelled variants; "
          "the reference is the same algorithm on `scipy.integrate.solve_ivp` (RK45, Python "
          "right-hand sides) at the same settings.", ""]
    if old:
        md += ["### Old engine (a252b23, before issue 13): same run, own process, each slope "
               "right after the new engine", "",
               C.md_table(["θ°", "old default rtol", "old default", "old error",
                           "old, profiles=False", f"old, rtol {OLD_RTOL_FINE:g}",
                           f"old error at {OLD_RTOL_FINE:g}", "new default", "new error",
                           "old default ÷ new", f"old {OLD_RTOL_FINE:g} ÷ new"], old_rows), ""]
    md += ["### Breakdown of the default call (compiled kernel counters)", "",
           C.md_table(["θ°", "outer steps A + B", "rejected A + B", "switches", "shootings",
                       "traces", "traces / shooting", "one-trace shootings", "RHS evals",
                       "RHS / trace", "fallbacks", "time / RHS eval"], bd), "",
           f"Same call at {MAIN_THETA}°, compiled engine and scipy reference:", "",
           C.md_table(["what", "compiled", "reference"], ref_bd), ""]
    if fl:
        md += [f"Where the time goes at {MAIN_THETA}° (`measure_floor`):", "",
               C.md_table(["what", "measured"], fl), ""]
    md += ["### Targets of issue 13", "", C.md_table(["target", "measured", ""], targets), ""]
    if sweep:
        md += [f"### Robustness: `gf.sweep` over {sweep['n']} slopes at the defaults", "",
               C.md_table(["what", "value"], [
                   ["slopes", f"tanθ = {sweep['tan_first']:.6g} … {sweep['tan_last']:.6g} "
                    f"(μs + {SWEEP_EDGE:g} … μ2 − {SWEEP_EDGE:g}), evenly in tanθ"],
                   ["failures (sweep status ≠ ok)", sweep["failures"]],
                   ["failures, solve_channel loop", sweep["loop_failures"]],
                   ["time, sweep, 2 threads", f"{sweep['t_sweep_2_threads']:.1f} s "
                    f"({C.fmt_time(sweep['t_sweep_2_threads'] / sweep['n'])} per slope)"],
                   ["time, solve_channel(θ, profiles=False) loop, 1 thread",
                    f"{sweep['t_loop_1_thread']:.1f} s"],
                   ["fallbacks in total (from the loop)", f"{sweep['n_fallbacks_total']} "
                    f"at {sweep['points_with_fallback']} slopes (at most "
                    f"{sweep['max_fallbacks_per_point']} per slope)"],
                   ["sweep rows bit-identical to solve_channel", sweep[
                       "bit_identical_to_solve_channel"]],
               ]), ""]
    md += ["### Work-precision (the default call's form, `solve_channel(θ, rtol=r)`)", "",
           C.md_table(["θ°", "method", "rtol", "error", "t_min", "nfev"], wp_rows), "",
           "![work-precision](rough_work_precision.png)", ""]
    return "\n".join(md)


def plot(rows, wp, old, wp_thetas):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(wp_thetas), figsize=(5.2 * len(wp_thetas), 4.4))
    axes = list(axes) if len(wp_thetas) > 1 else [axes]
    for ax, th in zip(axes, wp_thetas):
        for method, style, pts in (
                ("new", "o-", [d for d in wp if d["method"] == "new"]),
                ("old (a252b23)", "s--", old["wp"] if old else []),
                ("reference (scipy)", "^-", [d for d in wp if d["method"] == "reference"])):
            pts = sorted((d["t_min"], max(d["err"], 1e-13)) for d in pts if d["theta"] == th)
            if pts:
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], style, label=method)
        d = next(r for r in rows if r["theta"] == th)
        ax.loglog([d["t_default"]], [max(d["err"], 1e-13)], "k*", ms=12, label="new default")
        ax.axhline(TARGET_ERR, color="grey", lw=0.8, ls=":")
        ax.axvline(TARGET_MAIN if th == MAIN_THETA else TARGET_ALL, color="grey", lw=0.8,
                   ls=":")
        ax.set_xlabel("time per solve [s]")
        ax.set_ylabel("max rel. error (h_max, v_max, q, w_wall)")
        ax.set_title(f"rough wall, θ = {th:.6g}°")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(C.RESULTS / "rough_work_precision.png", dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default=OLD_DIR, help="checkout of the old engine (a252b23)")
    ap.add_argument("--quick", action="store_true", help="3 slopes, 50 sweep points")
    opts = ap.parse_args()
    t_start = time.perf_counter()
    up0 = uptime()
    info = C.machine_info()
    table = load_table()
    thetas = sorted(table)
    wp_thetas = [MAIN_THETA, max(thetas)]
    n_sweep = SWEEP_N
    if opts.quick:
        thetas = [thetas[0], MAIN_THETA, thetas[-1]]
        n_sweep = 50
    # new, reference and old interleaved slope by slope, so that a change of the machine's
    # load between them shows in every column alike
    rows, wp, old = [], [], {"default": [], "wp": []}
    for th in thetas:
        rows += measure_default([th], table, REF_REPEATS)
        old = _add_old(old, measure_old(opts.old, [th], [], table))
    for th in wp_thetas:
        wp += measure_wp([th], table, REF_REPEATS)
        old = _add_old(old, measure_old(opts.old, [], [th], table))
    sweep = measure_sweep(n_sweep)
    floor = measure_floor(MAIN_THETA)
    up1 = uptime()
    wall = time.perf_counter() - t_start
    md = report(info, up0, up1, rows, wp, old, sweep, floor, wall)
    (C.RESULTS / "rough.md").write_text(md)
    (C.RESULTS / "rough.json").write_text(json.dumps(
        {"machine": info, "uptime_start": up0, "uptime_end": up1, "wall_time": wall,
         "default": rows, "work_precision": wp, "old": old, "sweep": sweep, "floor": floor},
        indent=1))
    plot(rows, wp, old, wp_thetas)
    C.print_flush(md)


if __name__ == "__main__":
    main()
