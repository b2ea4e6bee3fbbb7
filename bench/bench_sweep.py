"""A parameter sweep: the compiled parallel sweep against the scipy reference (issue 6 §2).

Methods, on the same grid and in the same run:

* ``sweep, 1 thread`` and ``sweep, 2 threads``: ``granflow_fast.sweep(θ, wall=..., progress=False)``
  in memory (no output directory), numba prange over the points;
* ``reference``: a Python loop of ``reference.solve_noslip(θ, rtol=...)`` /
  ``reference.matching.solve_rough(θ, rtol=...)`` (scipy ``solve_ivp``; the same algorithms),
  timed on a subset of the grid and scaled to the grid size (the rough-wall reference costs
  ~5-40 s a point).

Grids: no-slip, 200 slopes over (atan μs, atan μ2) at rtol 1e-10; rough wall, 20 slopes at the
default rtol (``api.DEFAULT_RTOL_ROUGH``).  The robustness run of the rough wall (1000 slopes)
is in ``bench_rough.py``.  Times are the minimum of repeats after a warm-up (the sweep kernels are
compiled by the warm-up).

Run: ``PYTHONPATH=src python bench/bench_sweep.py``.  Writes ``bench/results/sweep.md``.
"""

from __future__ import annotations

import json
import math
import time

import _common as C

NOSLIP_N = 200
ROUGH_N = 20
REF_SUBSET = {"no-slip": 20, "rough": 2}


def _grid(n):
    import numpy as np

    lo, hi = math.degrees(math.atan(0.38)), math.degrees(math.atan(0.64))
    return np.linspace(lo, hi, n + 2)[1:-1]


def main():
    import numpy as np

    import granflow_fast as gf
    from granflow_fast.reference import matching as refm
    from granflow_fast.reference import solve_noslip

    info = C.machine_info()
    rows, data = [], []
    for wall, n, rtol in (("no-slip", NOSLIP_N, 1e-10),
                          ("rough", ROUGH_N, gf.api.DEFAULT_RTOL_ROUGH)):
        thetas = _grid(n)
        fns = [lambda th=thetas, k=k: gf.sweep(th, wall=wall, rtol=rtol, threads=k, progress=False)
               for k in (1, 2)]
        times = C.timeit_group(fns, repeats=3, min_repeat=0.05)
        res = gf.sweep(thetas, wall=wall, rtol=rtol, threads=2, progress=False)
        n_ok = int(np.sum(np.asarray(res["status"]) == 0))
        # the scipy reference on an evenly spread subset, scaled to the grid
        sub = thetas[:: max(1, n // REF_SUBSET[wall])][: REF_SUBSET[wall]]
        t0 = time.perf_counter()
        for th in sub:
            if wall == "no-slip":
                solve_noslip(float(th), rtol=rtol)
            else:
                refm.solve_rough(float(th), rtol=rtol)
        t_ref = (time.perf_counter() - t0) / len(sub) * n
        for label, (tmin, tmed, _, _) in zip(("sweep, 1 thread", "sweep, 2 threads"), times):
            rows.append([wall, n, label, C.fmt_time(tmin), C.fmt_time(tmin / n),
                         C.fmt_ratio(t_ref / tmin)])
            data.append({"wall": wall, "n": n, "method": label, "t_min": tmin, "t_median": tmed})
        rows.append([wall, n, f"reference (scipy, {len(sub)} points × {n // len(sub)})",
                     C.fmt_time(t_ref), C.fmt_time(t_ref / n), "1.00×"])
        data.append({"wall": wall, "n": n, "method": "reference", "t": t_ref, "ok": n_ok})
        speed = times[0][0] / times[1][0]
        rows.append([wall, n, "parallel speed-up 1 → 2 threads", f"{speed:.2f}×", "", ""])
        C.print_flush(rows[-4:])
    md = ["## Sweeps (`bench/bench_sweep.py`)", "",
          "Whole-grid wall time (min of 3 repeats after a warm-up); the scipy reference is timed on "
          "a subset and scaled to the grid.", "", C.machine_md(info), "",
          C.md_table(["wall", "points", "method", "time", "per point", "reference ÷ this"], rows),
          ""]
    (C.RESULTS / "sweep.md").write_text("\n".join(md))
    (C.RESULTS / "sweep.json").write_text(json.dumps({"machine": info, "rows": data}, indent=1))
    C.print_flush("\n".join(md))


if __name__ == "__main__":
    main()
