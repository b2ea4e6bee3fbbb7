"""How long ``solve_ivp`` takes to fail, and a memoised call (moved here from the tests).

The tests guard these by counts (``nfev``, the solver object being reused); the times are
measured here, each beside scipy's ``solve_ivp`` (RK45) on the same problem in the same run,
repeats interleaved (``_common.timeit_group``):

* ``non-finite RHS``: ``y' = -y``, NaN for ``t > 0.5``, on ``[0, 1]`` (``tests/_problems.py``
  ``nan_beyond``): the steps close in on 0.5 until the status says why they stopped;
* ``step underflow``: ``y' = y²``, ``y(0) = 1``, on ``[0, 2]`` (blow-up at ``t = 1``);
* ``max_steps = 5``: ``y' = -t y`` on ``[0, 10]`` at rtol 1e-10 (ours only: scipy has no
  step limit);
* ``memoised call``: the second and later calls of ``y' = -t y`` on ``[0, 1]`` (the solver,
  its workspace and the validated settings are reused, docs/guide.md).

Run: ``PYTHONPATH=src python bench/bench_failures.py``.  Writes
``bench/results/failures.md`` and ``failures.json``.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from scipy.integrate import solve_ivp as scipy_solve_ivp

import _common as C

sys.path.insert(0, str(C.ROOT / "tests"))

import _problems as P  # noqa: E402

from granflow_fast.integrate import solve_ivp  # noqa: E402


def cases():
    """(name, ours, scipy or None, the status both must return)."""
    nan_py = P.nan_beyond.py_func
    return [
        ("non-finite RHS",
         lambda: solve_ivp(P.nan_beyond, (0.0, 1.0), [1.0], args=(0.5,)),
         lambda: scipy_solve_ivp(nan_py, (0.0, 1.0), [1.0], args=(0.5,)), -1),
        ("step underflow",
         lambda: solve_ivp(P.riccati, (0.0, 2.0), [1.0]),
         lambda: scipy_solve_ivp(P.riccati.py_func, (0.0, 2.0), [1.0]), -1),
        ("max_steps = 5",
         lambda: solve_ivp(P.gauss, (0.0, 10.0), [1.0, 2.0], rtol=1e-10, max_steps=5),
         None, -1),
        ("memoised call",
         lambda: solve_ivp(P.gauss, (0.0, 1.0), [1.0, 2.0]),
         lambda: scipy_solve_ivp(P.gauss.py_func, (0.0, 1.0), [1.0, 2.0]), 0),
    ]


def main():
    info = C.machine_info()
    rows, raw = [], {}
    for name, ours, ref, status in cases():
        fns = [ours] + ([ref] if ref is not None else [])
        results = [fn() for fn in fns]  # warm-up (compiles ours), and the statuses
        for res in results:
            if res.status != status:
                raise RuntimeError(f"{name}: status {res.status}, expected {status}")
        times = C.timeit_group(fns)
        t_ours = times[0][0]
        t_ref = times[1][0] if ref is not None else float("nan")
        nfev = [res.nfev for res in results]
        rows.append([name, C.fmt_time(t_ours), C.fmt_time(times[0][1]),
                     C.fmt_time(t_ref) if ref is not None else "–",
                     C.fmt_ratio(t_ref / t_ours) if ref is not None else "–",
                     " / ".join(str(n) for n in nfev)])
        raw[name] = {"ours_min": t_ours, "ours_median": times[0][1],
                     "scipy_min": t_ref, "scipy_median": times[1][1] if ref else None,
                     "nfev": nfev, "status": status}
        C.print_flush(f"{name}: ours {C.fmt_time(t_ours)}, scipy {C.fmt_time(t_ref)}")
    md = "\n\n".join([
        "# `solve_ivp`: failing fast, and a memoised call",
        C.machine_md(info),
        "Time per call, minimum (and median) over interleaved repeats; scipy RK45 on the "
        "same problem with the plain-Python `fun` (its `.py_func`).  nfev: ours / scipy's.",
        C.md_table(["case", "ours (min)", "ours (median)", "scipy RK45 (min)",
                    "scipy / ours", "nfev"], rows),
    ]) + "\n"
    (C.RESULTS / "failures.md").write_text(md, encoding="utf-8")
    (C.RESULTS / "failures.json").write_text(json.dumps({"machine": info, "cases": raw},
                                                        indent=1), encoding="utf-8")
    print(md)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
