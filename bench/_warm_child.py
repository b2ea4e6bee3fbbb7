"""Child of ``bench_compile.py --warm-against``: warm kernel times of one source tree.

``python bench/_warm_child.py`` with ``PYTHONPATH`` at the tree's ``src`` and its own warm
``NUMBA_CACHE_DIR``; prints one JSON line: min and median over repeats of
``solve_channel(22.6)`` (rough wall, default options) and of ``wall="no-slip"``, after one
warm-up call each (which loads the cached kernels), and the package's path.
"""

import json
import statistics
import time

import granflow_fast
from granflow_fast import api

REPEATS = 15


def _time(fn):
    fn()
    ts = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


if __name__ == "__main__":
    out = {"package": granflow_fast.__file__,
           "rough": _time(lambda: api.solve_channel(22.6)),
           "no-slip": _time(lambda: api.solve_channel(22.6, wall="no-slip"))}
    print(json.dumps(out))
