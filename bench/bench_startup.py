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
    "integrator": ". `solve_ivp`'s kernel is compiled once for every fun and cached "
                  "(`src/granflow_fast/integrate/_generic.py`); `make_solver`'s entry points "
                  "(`S.integrate`) are cached under a key of the benchmark functions' identity, "
                  "module-level `@njit(cache=True)` functions "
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


#: The first result for a new fun (issue 15): solve_ivp in both conventions and the
#: peers, each in a fresh process; "cold" = empty cache dir, "kernel cached" = a cache
#: dir into which another process has solved with another new fun of the same args
#: types (granflow only: what a user's second new function sees).
NEW_FUN_HOWS = ("granflow", "granflow-inplace", "scipy", "cyrk", "numbalsoda")
#: Target: first result of a new fun within this many seconds of the process start.
TARGET_NEW_FUN = 3.0


def _child_new_fun(how, cache_dir, work_dir, name):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, CHILD, "--new-fun", work_dir, name, how], env=env,
                       capture_output=True, text=True, cwd=str(C.ROOT))
    wall = time.perf_counter() - t
    if p.returncode != 0:
        return {"error": p.stderr[-2000:]}
    res = json.loads(p.stdout.strip().splitlines()[-1])
    res["process_wall"] = wall
    return res


def run_new_fun():
    out = {}
    for how in NEW_FUN_HOWS:
        if how in ("cyrk", "numbalsoda"):
            try:
                __import__({"cyrk": "CyRK", "numbalsoda": "numbalsoda"}[how])
            except ImportError:
                out[how] = {"error": "not installed"}
                continue
        with tempfile.TemporaryDirectory(prefix="numba_cache_new_fun_") as d, \
                tempfile.TemporaryDirectory(prefix="new_fun_") as w:
            res = {"cold": _child_new_fun(how, d, w, "newfun_a")}
            if how.startswith("granflow"):
                # The kernel is now cached (by the first process); a fun never seen.
                res["kernel cached"] = _child_new_fun(how, d, w, "newfun_b")
                res["kernel cached, 3rd"] = _child_new_fun(how, d, w, "newfun_c")
            out[how] = res
        C.print_flush(f"  new fun {how}: " + ", ".join(
            f"{k} {v.get('first_result', float('nan')):.2f} s" for k, v in res.items()
            if isinstance(v, dict)))
    return out


def report_new_fun(res):
    out = ["### First result for a new `fun` (issue 15)", "",
           "A fresh process solves the harmonic oscillator (rtol 1e-8) with a function "
           "written to a new module just before (plain `@njit`, as a user writes it; compiled "
           "in that process), timed from the start of the child script to the first result. "
           "cold = empty `NUMBA_CACHE_DIR`; kernel cached = the same cache dir after a process "
           "that solved with another new function of the same `args` types (solve_ivp's "
           "integrator is compiled once for every `fun`: this is what every further new "
           "`fun` costs). Peers: scipy (Python fun returning a list), CyRK 0.20's numba RK45 "
           "(`nbsolve_ivp`, compiled per fun), numbalsoda 0.3's dop853 (a `cfunc` "
           f"right-hand side). Target: ≤ {TARGET_NEW_FUN:.0f} s for a new fun.", ""]
    tab = []
    for how, r in res.items():
        for mode in ("cold", "kernel cached", "kernel cached, 3rd"):
            if mode not in r:
                continue
            v = r[mode]
            if isinstance(v.get("error"), str):  # a failed run (a solve reports its numerical error as a float)
                tab.append([how, mode, v["error"][-200:].replace("\n", " "), "", ""])
                continue
            t = v["first_result"]
            tab.append([how, mode, C.fmt_time(t), C.fmt_time(v["process_wall"]),
                        ("PASS" if t <= TARGET_NEW_FUN else "FAIL")
                        if how.startswith("granflow") else ""])
    out += [C.md_table(["method", "cache", "first result (from process start)",
                        "whole process (wall)", f"≤ {TARGET_NEW_FUN:.0f} s"], tab), ""]
    return out


def report(integ, phys, info, new_fun=None):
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
                           "integrator entry points loaded from numba's cache"),
                          ("process_wall", "whole child process (wall)"),
                          ("cache_files", "files in the cache dir after the run")]), ""]
    out += ["### Physics API (`solve_channel(22.6, wall='no-slip')`)", "",
            table(phys, [("physics_first", "import + first result"),
                         ("physics_warm", "second call, same process"),
                         ("process_wall", "whole child process (wall)"),
                         ("cache_files", "files in the cache dir after the run")]), ""]
    if new_fun:
        out += report_new_fun(new_fun)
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
            if isinstance(res.get(mode, {}).get("error"), str):
                out += [f"{name} {mode} run failed:", "```", res[mode]["error"], "```", ""]
    return "\n".join(out)


def main():
    info = C.machine_info()
    C.print_flush(C.machine_md(info))
    integ = run_pair([])
    phys = run_pair(["--physics"])
    new_fun = run_new_fun()
    md = report(integ, phys, info, new_fun)
    (C.RESULTS / "startup.md").write_text(md)
    (C.RESULTS / "startup.json").write_text(json.dumps(
        dict(machine=info, integrator=integ, physics=phys, new_fun=new_fun), indent=1))
    C.print_flush(md)


if __name__ == "__main__":
    main()
