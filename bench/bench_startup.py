"""Start-up: numba compile time (cold cache) and cache-warm start-up (issue 2 §6).

Separate from bench_integrator.py so that each script stays under ~3 minutes.
Runs ``bench/_startup_child.py`` in fresh processes:

* integrator: ``solve_ivp`` on problem (a), then (b), then ``make_solver`` +
  ``S.integrate`` from Python, with an empty ``NUMBA_CACHE_DIR`` ("cold": every
  cached function is compiled and written) and then again in a second process
  with the same cache dir ("warm": what a user sees from the second run on);
* physics: ``api.solve_channel(22.6, wall="no-slip")`` in the same two settings
  (its own cache dir).

All times count from the start of the child script (before ``import numpy``).
The cache files written by the warm run (new index/data files) are listed: a
warm run that writes files had cache misses, i.e. recompiled.

Run: ``PYTHONPATH=src python bench/bench_startup.py``.  Writes
``bench/results/startup.md`` and ``startup.json``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import _common as C

CHILD = str(C.BENCH_DIR / "_startup_child.py")
#: Fresh processes in a row on one cache dir: compile, then twice warm (a cache that
#: keeps growing from one warm run to the next is recompiling something every time).
MODES = ("cold", "warm", "warm 2")
#: What "no new cache file in a warm run" means for each part.
NO_NEW_FILES = {
    "integrator": ". The benchmark problems are module-level `@njit(cache=True)` functions, "
                  "so the `make_solver` entry points behind `solve_ivp` and `S.integrate` are "
                  "cached under a key of those functions' identity "
                  "(`src/granflow_fast/integrate/_closure_cache.py`): see the row of entry points "
                  "loaded from the cache.",
    "physics": " (the physics kernels call the closures from module-level `cache=True` "
               "functions, which are cached together with them).",
}


def _files(d):
    return {os.path.relpath(os.path.join(r, f), d) for r, _, fs in os.walk(d) for f in fs}


def run_pair(extra_args):
    out = {}
    with tempfile.TemporaryDirectory(prefix="numba_cache_bench_") as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        before = set()
        for label in MODES:
            t = time.perf_counter()
            p = subprocess.run([sys.executable, CHILD, *extra_args], env=env,
                               capture_output=True, text=True, cwd=str(C.ROOT))
            wall = time.perf_counter() - t
            if p.returncode != 0:
                out[label] = {"error": p.stderr[-3000:]}
                C.print_flush(f"  {extra_args} {label}: FAILED\n{p.stderr[-3000:]}")
                continue
            res = json.loads(p.stdout.strip().splitlines()[-1])
            res["process_wall"] = wall
            now = _files(d)
            res["cache_files"] = len(now)
            res["new_cache_files"] = sorted(now - before)
            before = now
            out[label] = res
            C.print_flush(f"  {extra_args or 'integrator'} {label}: "
                          + ", ".join(f"{k}={v:.3g}" for k, v in res.items()
                                      if isinstance(v, float)))
    return out


def report(integ, phys, info):
    out = ["## Start-up (`bench/bench_startup.py`)", "", C.machine_md(info), "",
           "Fresh processes (`bench/_startup_child.py`); times from the start of the child "
           "script, before `import numpy`. cold = empty `NUMBA_CACHE_DIR` (everything is "
           "compiled and cached); warm = a second, then a third fresh process with the same cache "
           "dir.", ""]

    def table(res, keys):
        tab = []
        for k, label in keys:
            cells = []
            for mode in MODES:
                v = res.get(mode, {}).get(k)
                if v is None:
                    cells.append("–")
                elif isinstance(v, int):
                    cells.append(str(v))
                else:
                    cells.append(C.fmt_time(v))
            tab.append([label] + cells)
        return C.md_table(["", "cold cache (compile)", "warm cache", "warm cache, 3rd process"],
                          tab)

    out += ["### Integrator", "",
            table(integ, [("import", "`import granflow_fast.integrate` done"),
                          ("api_first", "first `solve_ivp` result, problem (a) (with event)"),
                          ("api_second", "then first `solve_ivp` result, problem (b)"),
                          ("api_warm", "`solve_ivp` (a) again, same process"),
                          ("kernel_first_from_its_start",
                           "`make_solver` + first `S.integrate` (a) from Python (after the "
                           "above)"),
                          ("kernel_warm", "`S.integrate` (a) again"),
                          ("closure_cache_hits",
                           "integrator entry points loaded from numba's cache (of 3)"),
                          ("process_wall", "whole child process (wall)"),
                          ("cache_files", "files in the cache dir after the run")]), ""]
    out += ["### Physics API (`solve_channel(22.6, wall='no-slip')`)", "",
            table(phys, [("physics_first", "import + first result"),
                         ("physics_warm", "second call, same process"),
                         ("process_wall", "whole child process (wall)"),
                         ("cache_files", "files in the cache dir after the run")]), ""]
    for name, res in (("integrator", integ), ("physics", phys)):
        w = res.get("warm 2", {})
        if "new_cache_files" in w:
            new = w["new_cache_files"]
            funcs = sorted({os.path.basename(f).split("-")[0] for f in new})
            out += [f"Cache files written by the **third** {name} process (second warm one): "
                    f"{len(new)}"
                    + (" (cache misses: new entries for " + ", ".join(f"`{f}`" for f in funcs)
                       + "; these were compiled again although the cache was warm)."
                       if new else NO_NEW_FILES[name]), ""]
        for mode in MODES:
            if "error" in res.get(mode, {}):
                out += [f"{name} {mode} run failed:", "```", res[mode]["error"], "```", ""]
    return "\n".join(out)


def main():
    info = C.machine_info()
    C.print_flush(C.machine_md(info))
    integ = run_pair([])
    phys = run_pair(["--physics"])
    md = report(integ, phys, info)
    (C.RESULTS / "startup.md").write_text(md)
    (C.RESULTS / "startup.json").write_text(json.dumps(
        dict(machine=info, integrator=integ, physics=phys), indent=1))
    C.print_flush(md)


if __name__ == "__main__":
    main()
