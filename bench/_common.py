"""Shared helpers of the benchmark scripts: timing, machine description, tables.

Timing protocol (docs/STYLE.md, "Benchmarks"): one warm-up call, then
``REPEATS`` repeats, each a loop of ``n_inner`` calls long enough to last at
least ``MIN_REPEAT_SECONDS``; the time per call of a repeat is its duration
divided by ``n_inner``.  We report the minimum (the least-disturbed estimate
on a shared machine) and the median over the repeats.  Methods compared with
each other are timed with their repeats interleaved (:func:`timeit_group`).
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent
RESULTS = BENCH_DIR / "results"
RESULTS.mkdir(exist_ok=True)

#: Repeats per measurement (min and median are taken over these).
REPEATS = 5
#: Each repeat loops until it lasts at least this long.
MIN_REPEAT_SECONDS = 0.2
#: ... unless a single call is slower than this, then one call per repeat and
#: fewer repeats are fine (keeps the scripts under ~3 minutes).
SLOW_CALL_SECONDS = 0.5
SLOW_REPEATS = 3


def _calibrate(fn, min_repeat):
    """Warm-up, then the inner-loop count for one repeat of >= min_repeat seconds."""
    perf = time.perf_counter
    fn()  # warm-up (also compiles a jitted fn on its first call)
    # calibrate the inner loop by doubling (the warm-up may include compilation)
    n = 1
    while True:
        t1 = perf()
        for _ in range(n):
            fn()
        elapsed = perf() - t1
        if elapsed >= 0.1 * min_repeat or n >= 1 << 24:
            break
        n *= 2
    single = elapsed / n
    return max(1, int(math.ceil(min_repeat / max(single, 1e-9)))), single


def timeit_group(fns, repeats=REPEATS, min_repeat=MIN_REPEAT_SECONDS):
    """Time several zero-argument functions with their repeats interleaved.

    Repeat r of every function runs before repeat r + 1 of any, so that a change of
    the machine's load during the measurement affects all of them alike and their
    ratios stay meaningful.  Returns a list of ``(t_min, t_median, n_inner, n_repeats)``
    per call [s], one per function.
    """
    perf = time.perf_counter
    cal = [_calibrate(fn, min_repeat) for fn in fns]
    reps = [min(repeats, SLOW_REPEATS) if single > SLOW_CALL_SECONDS else repeats
            for _, single in cal]
    per_call = [[] for _ in fns]
    for r in range(max(reps)):
        for i, fn in enumerate(fns):
            if r >= reps[i]:
                continue
            n_inner = cal[i][0]
            s = perf()
            for _ in range(n_inner):
                fn()
            per_call[i].append((perf() - s) / n_inner)
    return [(min(p), statistics.median(p), cal[i][0], reps[i])
            for i, p in enumerate(per_call)]


def timeit(fn, repeats=REPEATS, min_repeat=MIN_REPEAT_SECONDS):
    """Time ``fn()``: returns ``(t_min, t_median, n_inner, n_repeats)`` per call [s]."""
    return timeit_group([fn], repeats, min_repeat)[0]


def cpu_model():
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info():
    """A dict describing the machine and the software versions."""
    import numba
    import numpy
    import scipy

    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    try:
        load = open("/proc/loadavg").read().split()[:3]
    except OSError:
        load = ["?"] * 3
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "src"],
                               capture_output=True, text=True).stdout.strip()
        if dirty:
            commit += " (src has uncommitted changes)"
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {
        "cpu": cpu_model(),
        "cores": f"{os.cpu_count()} logical, {affinity} usable",
        "load_avg": " ".join(load),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
        "commit": commit,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def machine_md(info=None):
    info = info or machine_info()
    return (f"Machine: {info['cpu']}, {info['cores']} cores, load average {info['load_avg']} at "
            f"start; Python {info['python']}, numba {info['numba']}, numpy {info['numpy']}, "
            f"scipy {info['scipy']}; {info['platform']}; git {info['commit']}; {info['date']}.")


def md_table(header, rows):
    """A Markdown table from a header list and rows of already formatted cells."""
    out = ["| " + " | ".join(header) + " |",
           "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def fmt_time(t):
    """Seconds as a human string with a unit."""
    if not math.isfinite(t):
        return "nan"
    if t < 1e-6:
        return f"{t * 1e9:.0f} ns"
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def fmt_err(e):
    if e == 0:
        return "0"
    if not math.isfinite(e):
        return str(e)
    return f"{e:.1e}"


def fmt_ratio(r):
    if r is None or not math.isfinite(r):
        return "–"
    if r >= 100:
        return f"{r:.0f}×"
    if r >= 10:
        return f"{r:.1f}×"
    return f"{r:.2f}×"


def interp_loglog(x_query, xs, ys):
    """Interpolate ``log y`` linearly in ``log x`` at ``x_query``.

    ``xs`` need not be sorted or monotone (a work-precision curve may wiggle):
    the points are sorted by x and duplicates of x averaged.  Outside the range
    of ``xs`` we extrapolate linearly from the two end points and flag it:
    returns ``(y, extrapolated)``.  Zeros and non-finite values are dropped.
    """
    pts = sorted((math.log(x), math.log(y)) for x, y in zip(xs, ys)
                 if x > 0 and y > 0 and math.isfinite(x) and math.isfinite(y))
    if len(pts) < 2 or not (x_query > 0 and math.isfinite(x_query)):
        return math.nan, True
    lx = math.log(x_query)
    if lx <= pts[0][0]:
        (x0, y0), (x1, y1) = pts[0], pts[1]
        extrap = lx < pts[0][0]
    elif lx >= pts[-1][0]:
        (x0, y0), (x1, y1) = pts[-2], pts[-1]
        extrap = lx > pts[-1][0]
    else:
        k = next(i for i in range(1, len(pts)) if pts[i][0] >= lx)
        (x0, y0), (x1, y1) = pts[k - 1], pts[k]
        extrap = False
    if x1 == x0:
        return math.exp(0.5 * (y0 + y1)), extrap
    return math.exp(y0 + (y1 - y0) * (lx - x0) / (x1 - x0)), extrap


def print_flush(*a):
    print(*a, flush=True)
    sys.stdout.flush()


def numba_types(values):
    """The numba types of ``values`` (as solve_ivp keys its kernels by them)."""
    from numba import typeof
    return [typeof(v) for v in values]
