"""The hot paths before and after a change, measured in one run (issue 15).

Runs ``bench/_before_after_child.py`` alternately on two source trees, the
baseline (``--baseline``, e.g. a clone of the commit before the change) and this
one, ``--rounds`` times each, each child in a fresh process after one warm-up
process per tree (compilation, cache loading).  Every row is the minimum over the
children of each child's t_min (interleaved repeats inside a child; the
alternation of the children spreads a change of the machine's load over both
trees).  Rows: the physics kernels ``builtin_solve_noslip`` and
``builtin_trace_line`` (θ = 22.6°), ``builtin_solve_rough`` as
``solve_channel(22.6)`` calls it (in trees that have it), and the time per accepted step of
``make_solver(..., inplace=True).integrate`` in an njit loop of many solves
(constant friction with its event at n_sub = 1, 2 — the physics traces' — and 8,
and without it; Arenstorf; the pendulum).

Run: ``PYTHONPATH=src python bench/bench_before_after.py --baseline /tmp/base/src``.
Writes ``bench/results/before_after.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import _common as C

CHILD = C.BENCH_DIR / "_before_after_child.py"


def run_child(src):
    out = subprocess.run([sys.executable, str(CHILD), str(src)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="src folder of the baseline tree")
    ap.add_argument("--baseline-label", default="before")
    ap.add_argument("--rounds", type=int, default=3)
    opts = ap.parse_args()
    trees = {opts.baseline_label: opts.baseline, "after": str(C.ROOT / "src")}
    info = C.machine_info()
    for src in trees.values():      # warm-up: compile or load the caches
        run_child(src)
    results = {label: [] for label in trees}
    for r in range(opts.rounds):
        for label, src in trees.items():
            results[label].append(run_child(src))
            C.print_flush(f"round {r + 1}: {label} done")
    names = list(results["after"][0])
    best = {label: {k: min(res[k][0] for res in runs) for k in names}
            for label, runs in results.items()}
    med = {label: {k: sorted(res[k][1] for res in runs)[len(runs) // 2] for k in names}
           for label, runs in results.items()}
    info_end = C.machine_info()
    before = opts.baseline_label
    rows = [[k, C.fmt_time(best[before][k]), C.fmt_time(med[before][k]),
             C.fmt_time(best["after"][k]), C.fmt_time(med["after"][k]),
             f"{best['after'][k] / best[before][k]:.2f}"] for k in names]
    md = ["## Before and after (`bench/bench_before_after.py`)", "",
          C.machine_md(info), f"Load average at the end: {info_end['load_avg']}.", "",
          f"Baseline: `{opts.baseline}`.  {opts.rounds} fresh child processes per tree, "
          "alternating; t_min = least over the children of each child's minimum over "
          "interleaved repeats; t_median = the median child's median.  Integrator rows are "
          "per accepted step.", "",
          C.md_table(["what", f"{before} t_min", f"{before} t_median", "after t_min",
                      "after t_median", "after / before (t_min)"], rows), ""]
    (C.RESULTS / "before_after.md").write_text("\n".join(md))
    (C.RESULTS / "before_after.json").write_text(json.dumps(
        {"machine": info, "machine_end": info_end, "baseline": opts.baseline,
         "best": best, "median": med}, indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
