"""Throughput and parallel speed-up of the phase maps (issue 5 §3).

(a) The (θ, ψ) map of Eq. 30 at 1024 × 1024 pixels (minimum of 3 repeats) (default ranges: θ over the open
    interval (atan μs, atan μ2), ψ around the ψ* curve), one B*-line trace per pixel where
    B* < B_max, trace rtol 1e-6 (``phasemap.DEFAULT_TRACE_RTOL``), with 1 and 2 threads.
    Target: <= 60 s on 2 cores, speed-up >= 1.8.
(b) The same at 256 × 256, min of 3 repeats, 1 and 2 threads interleaved (less exposed to
    the load of a shared machine than one long run).
(c) The matching-field direction field at θ = 22.6°, 64 × 64 shootings, 1 and 2 threads.

Times are the compiled kernel's wall time (``m["seconds"]``), after a warm-up call.  The
machine is shared: the load average before and after each run is recorded.

    PYTHONPATH=src python bench/bench_phasemap.py [--res 1024] [--quick]

Writes bench/results/phasemap.md and bench/results/phasemap.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numba
import numpy as np

from granflow_fast import phasemap as pm

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")


def _machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = "?"
    import scipy

    return {"cpu": cpu, "cores": os.cpu_count(), "load_start": os.getloadavg(),
            "python": platform.python_version(), "numba": numba.__version__,
            "numpy": np.__version__, "scipy": scipy.__version__, "commit": commit,
            "threading_layer": None}


def _map_run(res, threads):
    la0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    c0 = time.process_time()
    m = pm.phase_map(res=res, threads=threads)
    cpu = time.process_time() - c0
    wall = time.perf_counter() - t0
    n = m["dpsi_dlnh"].size
    traced = int(np.count_nonzero(m["code"] == pm.kp.REACHED))
    return {"res": res, "threads": threads, "seconds": m["seconds"], "wall": wall, "cpu": cpu,
            "pixels": n, "traced": traced, "pixels_per_s": n / m["seconds"],
            "traces_per_s": traced / m["seconds"],
            "mean_nfev": float(m["nfev"][m["code"] == pm.kp.REACHED].mean()),
            "load1_before": la0, "load1_after": os.getloadavg()[0],
            "other_codes": {pm.PIXEL[int(c)]: int(k) for c, k in
                            zip(*np.unique(m["code"], return_counts=True))}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=1024)
    ap.add_argument("--quick", action="store_true", help="256 x 256 for (a), fewer repeats")
    args = ap.parse_args(argv)
    res = 256 if args.quick else args.res
    top = numba.config.NUMBA_NUM_THREADS
    thread_counts = sorted({1, min(2, top)})
    info = _machine()
    pm.phase_map(res=16)  # warm-up: compile or load the kernels
    pm.matching_field(22.6, res=4, solution=False)
    info["threading_layer"] = numba.threading_layer()

    reps = 1 if args.quick else 3
    runs = {t: [] for t in thread_counts}
    for _ in range(reps):  # 1 and 2 threads interleaved: a change of load hits both
        for t in thread_counts:
            runs[t].append(_map_run(res, t))
    big = [min(runs[t], key=lambda r: r["seconds"]) for t in thread_counts]
    small = {t: [] for t in thread_counts}
    for _ in range(1 if args.quick else 3):
        for t in thread_counts:
            small[t].append(_map_run(256, t))
    small_best = {t: min(rs, key=lambda r: r["seconds"]) for t, rs in small.items()}
    field = {}
    for t in thread_counts:
        best = None
        for _ in range(1 if args.quick else 2):
            f = pm.matching_field(22.6, res=64, threads=t)
            if best is None or f["seconds"] < best:
                best = f["seconds"]
        field[t] = {"threads": t, "seconds": best, "shootings": 64 * 64,
                    "shootings_per_s": 64 * 64 / best}
    # the scipy reference of one pixel's work: the same B* trace with solve_ivp (two phases)
    import math
    import time as _time

    from granflow_fast.reference import bagnold as rb
    from granflow_fast.reference.laws import Jop

    law = Jop()
    ref_pixels = []
    for th_deg in (21.5, 24.0, 27.0, 30.0):
        th = math.radians(th_deg)
        H_s = rb.H_star(th, law)
        for f in (0.5, 1.0, 2.0):
            ref_pixels.append((th, H_s * f))
    n_ok = 0
    t_ref = 0.0
    for th, H in ref_pixels:
        B = rb.B_star(H, th, law)
        if B < rb.B_max(H, th, law):
            t0 = _time.perf_counter()
            try:
                rb.bagnold_line(th, law, rtol=pm.DEFAULT_TRACE_RTOL, H=H, B=B)
            except ValueError:  # the reference's phase 2 can step outside its domain here
                continue
            t_ref += _time.perf_counter() - t0
            n_ok += 1
    ref_trace = t_ref / max(n_ok, 1)
    info["load_end"] = os.getloadavg()

    def speedup(rows):
        if len(thread_counts) < 2:
            return None
        return rows[thread_counts[0]]["seconds"] / rows[thread_counts[-1]]["seconds"]

    big_by_t = {r["threads"]: r for r in big}
    out = {"machine": info, "trace_rtol": pm.DEFAULT_TRACE_RTOL, "map": big,
           "map_all_repeats": [r for t in thread_counts for r in runs[t]],
           "map_256_min_of_repeats": list(small_best.values()), "matching_field": list(field.values()),
           "speedup": {"map": speedup(big_by_t), "map_256": speedup(small_best),
                       "matching_field": speedup(field)}}
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "phasemap.json"), "w") as fh:
        json.dump(out, fh, indent=1)

    m = info
    lines = [
        "# Phase maps: throughput and parallel speed-up (issue 5 §3)",
        "",
        f"Machine: {m['cpu']}, {m['cores']} logical cores, load average at the start "
        f"{m['load_start'][0]:.2f} / {m['load_start'][1]:.2f} / {m['load_start'][2]:.2f}, "
        f"at the end {m['load_end'][0]:.2f}; Python {m['python']}, numba {m['numba']} "
        f"(threading layer {m['threading_layer']}), numpy {m['numpy']}, scipy {m['scipy']}; "
        f"commit {m['commit']}.",
        "",
        f"`PYTHONPATH=src python bench/bench_phasemap.py{' --quick' if args.quick else ''}`. "
        "Time = the compiled kernel's wall time after a warm-up call.",
        "",
        f"## (θ, ψ) map, {res} × {res} pixels, one B* trace per pixel (trace rtol "
        f"{pm.DEFAULT_TRACE_RTOL:g}), minimum of {reps} repeats",
        "",
        "Default ranges: θ over (atan μs, atan μ2) (pixel centres), ψ from ψ*(θ at 10 %) − 1 "
        "to ψ*(θ at 90 %) + 1.  Pixels with B* ≥ B_max (no solution) are flagged, not traced.",
        "",
        "| threads | time [s] | CPU time [s] | pixels/s | traced pixels | traces/s | "
        "mean nfev per trace | load (1 min) before → after |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in big:
        others = ", ".join(f"{x['seconds']:.2f}" for x in runs[r["threads"]])
        lines.append(f"| {r['threads']} | {r['seconds']:.2f} (all: {others}) | {r['cpu']:.2f} | "
                     f"{r['pixels_per_s']:,.0f} | "
                     f"{r['traced']:,} ({r['traced'] / r['pixels']:.1%}) | "
                     f"{r['traces_per_s']:,.0f} | {r['mean_nfev']:.0f} | "
                     f"{r['load1_before']:.2f} → {r['load1_after']:.2f} |")
    s = out["speedup"]
    if s["map"] is not None:
        b1, b2 = big_by_t[thread_counts[0]], big_by_t[thread_counts[-1]]
        lines += ["", f"Speed-up 1 → {thread_counts[-1]} threads: **{s['map']:.2f}×**; "
                  f"CPU time {b1['cpu']:.2f} s → {b2['cpu']:.2f} s (the work does not grow "
                  "with the threads when these are close), CPU/wall with "
                  f"{thread_counts[-1]} threads {b2['cpu'] / b2['wall']:.2f} (2.0 = both cores "
                  "all the time)."]
    one = big_by_t[thread_counts[0]]
    lines += ["", f"scipy reference, same trace (`reference.bagnold.bagnold_line`, rtol "
              f"{pm.DEFAULT_TRACE_RTOL:g}, {n_ok} pixels): {ref_trace * 1e3:.2f} ms per traced pixel, "
              f"i.e. {1 / ref_trace:,.0f} traces/s against {one['traces_per_s']:,.0f} on 1 thread "
              f"here: **{one['traces_per_s'] * ref_trace:,.0f}×**; the 1024² map would take "
              f"{one['traced'] * ref_trace / 3600:.1f} h with it."]
    lines += ["", "## (θ, ψ) map, 256 × 256, minimum of repeats (1 and 2 threads interleaved)", "",
              "| threads | time [s] | CPU time [s] | pixels/s | load before |",
              "|---|---|---|---|---|"]
    for r in small_best.values():
        lines.append(f"| {r['threads']} | {r['seconds']:.3f} | {r['cpu']:.3f} | "
                     f"{r['pixels_per_s']:,.0f} | {r['load1_before']:.2f} |")
    if s["map_256"] is not None:
        lines += ["", f"Speed-up: **{s['map_256']:.2f}×**"]
    lines += ["", "## Matching-ODE direction field, θ = 22.6°, 64 × 64 wall-tangency shootings "
              f"(rtol {pm.DEFAULT_SHOOT_RTOL:g})", "",
              "| threads | time [s] | shootings/s |", "|---|---|---|"]
    for r in field.values():
        lines.append(f"| {r['threads']} | {r['seconds']:.3f} | {r['shootings_per_s']:,.0f} |")
    if s["matching_field"] is not None:
        lines += ["", f"Speed-up: **{s['matching_field']:.2f}×**"]
    lines += ["", "The machine is shared with other jobs; a load average above the core count "
              "during a run lowers the measured speed-up (both threads are not always on a "
              "core).", ""]
    with open(os.path.join(RESULTS, "phasemap.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
