"""The start-up floor of any numba program on this machine (issues 15 §7 and 16).

Fresh processes, timed from outside (wall clock of the whole process), each repeated
``--repeats`` times, min and median reported:

* ``python -c pass``: the interpreter alone;
* ``import numba``;
* one module-level ``@njit(cache=True)`` one-line function called once, its cache warm
  (written by a first process): what any package built on numba's disk cache pays before
  its first compiled result, whatever it computes.  numba initialises its typing and target
  registries on the first dispatcher use, also when it only loads from the cache (numba
  0.68: ``BaseContext.refresh``, which imports, among others, ``scipy.linalg`` for its BLAS
  bindings);
* the same function with an empty ``NUMBA_CACHE_DIR`` (compiled in the process);
* ``granflow solve`` (warm cache: this checkout's kernels already cached), the command the
  issue-16 target (≤ 1.0 s warm) is about, and ``granflow solve --wall no-slip``.

Run: ``python bench/bench_numba_floor.py``.  Writes ``bench/results/numba_floor.md`` and
``.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common as C

TINY = """from numba import njit


@njit(cache=True)
def f(x):
    return 2.0 * x
"""


def wall(cmd, env=None, cwd=None):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    opts = ap.parse_args()
    info = C.machine_info()
    py = sys.executable
    granflow = str(Path(py).with_name("granflow"))
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "tiny.py").write_text(TINY)
        warm_env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        subprocess.run([py, "-c", "import tiny; tiny.f(1.0)"], check=True, cwd=tmp,
                       env=warm_env)
        subprocess.run([granflow, "solve"], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        subprocess.run([granflow, "solve", "--wall", "no-slip"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cases = [
            ("python -c pass", lambda: wall([py, "-c", "pass"])),
            ("import numba", lambda: wall([py, "-c", "import numba"])),
            ("one cached @njit function, warm cache, first call",
             lambda: wall([py, "-c", "import tiny; tiny.f(1.0)"], warm_env, tmp)),
            ("the same, empty NUMBA_CACHE_DIR (compiled)",
             lambda: wall([py, "-c", "import tiny; tiny.f(1.0)"],
                          dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(dir=tmp)), tmp)),
            ("granflow solve, warm cache", lambda: wall([granflow, "solve"])),
            ("granflow solve --wall no-slip, warm cache",
             lambda: wall([granflow, "solve", "--wall", "no-slip"])),
        ]
        for _ in range(opts.repeats):      # interleaved repeats
            for label, run in cases:
                rows.setdefault(label, []).append(run())
                C.print_flush(f"{label}: {rows[label][-1]:.2f} s")
    info_end = C.machine_info()
    table = [[label, f"{min(ts):.2f} s", f"{sorted(ts)[len(ts) // 2]:.2f} s"]
             for label, ts in rows.items()]
    md = ["## The start-up floor of a numba program (`bench/bench_numba_floor.py`)", "",
          C.machine_md(info), "",
          f"Load average at the end: {info_end['load_avg']}.", "",
          f"Wall clock of whole fresh processes, {opts.repeats} interleaved repeats.", "",
          C.md_table(["process", "min", "median"], table), "",
          "A process that calls one cached one-line `@njit` function pays the interpreter, "
          "`import numba` and numba's first-use initialisation of its registries: that is "
          "the floor under any warm-cache target for a command built on numba.", ""]
    out = C.RESULTS / "numba_floor.md"
    out.write_text("\n".join(md))
    (C.RESULTS / "numba_floor.json").write_text(json.dumps(
        {"machine": info, "machine_end": info_end, "repeats": opts.repeats, "times": rows},
        indent=1))
    print("\n".join(md))


if __name__ == "__main__":
    main()
