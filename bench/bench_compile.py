"""Compile time of the CLI commands from an empty numba cache (issue 16).

For each command a fresh child process (``bench/_compile_child.py``) runs
``granflow_fast.cli.main`` with ``NUMBA_CACHE_DIR`` set to a new, empty
directory (cold), then a second child with the same directory (warm).  The
child records numba's ``"numba:compile"`` events (the documented event API,
``numba.core.event``): one start/end pair per compiled specialisation, nested
when compiling a function types (and so compiles) the functions it calls.
Per function we report the number of specialisations compiled, the inclusive
time (its own compile and that of its callees) and the self time (inclusive
minus the callees' inclusive times).  The whole child's wall time (from
before ``import numpy`` to the printed result) is the time a user waits.

Usage::

    python bench/bench_compile.py                # all commands, writes bench/results/compile.{md,json}
    python bench/bench_compile.py --only no-slip # one command (label), no files written
    python bench/bench_compile.py --tag after    # results/compile_after.{md,json}

One command at a time (they are CPU-bound); the warm speed of the rough-wall
kernel, ``solve_channel(22.6)`` (min over repeats), is measured in the warm
child of ``solve`` (``--time-warm``).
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

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, fmt_time, machine_info, machine_md, md_table  # noqa: E402

CHILD = Path(__file__).resolve().parent / "_compile_child.py"

#: (label, argv of ``granflow``); ``figures`` writes into a temporary directory.
COMMANDS = [
    ("solve", ["solve"]),
    ("no-slip", ["solve", "--wall", "no-slip"]),
    ("coulomb", ["solve", "--wall", "coulomb", "--mu-w", "0.3"]),
    ("figures", ["figures", "--quick", "--out", "{tmp}/fig"]),
]
#: Functions listed per command (the rest is summed in one row).
TOP_FUNCTIONS = 25


def run_child(argv, cache_dir, tmp, time_warm=False):
    """One child process; returns its JSON record (plus the parent-side wall time)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    env.pop("GRANFLOW_NO_COMPILE_NOTICE", None)
    out = Path(tmp) / "child.json"
    cmd = [sys.executable, str(CHILD), str(out)]
    if time_warm:
        cmd.append("--time-warm")
    cmd += ["--"] + [a.format(tmp=tmp) for a in argv]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{argv}: exit {proc.returncode}\n{proc.stderr[-3000:]}")
    rec = json.loads(out.read_text())
    rec["wall_parent"] = wall
    rec["stderr"] = proc.stderr
    return rec


def load():
    try:
        return open("/proc/loadavg").read().split()[:3]
    except OSError:
        return ["?"] * 3


def measure(label, argv):
    with tempfile.TemporaryDirectory(prefix="gf-compile-") as tmp:
        cache = Path(tmp) / "numba-cache"
        cache.mkdir()
        load_before = load()
        cold = run_child(argv, cache, tmp)
        warm = run_child(argv, cache, tmp, time_warm=(label == "solve"))
        n_files = sum(1 for _ in cache.rglob("*") if _.is_file())
    return {"label": label, "argv": argv, "load_before": load_before,
            "load_after": load(), "cold": cold, "warm": warm, "cache_files": n_files}


def summary_rows(results):
    rows = []
    for r in results:
        c, w = r["cold"], r["warm"]
        n_spec = sum(f["n_compiled"] for f in c["functions"])
        warm_kernel = (fmt_time(w["warm_kernel_min"]) if w.get("warm_kernel_min") else "–")
        llvm = f"{c['llvm_total']:.1f} s" if "llvm_total" in c else "–"
        rows.append([f"`granflow {' '.join(r['argv']).replace('{tmp}/', '')}`",
                     f"{c['wall']:.1f} s", f"{c['compile_total']:.1f} s", llvm,
                     str(n_spec), f"{w['wall']:.2f} s", str(w["n_compile_events"]),
                     warm_kernel, " ".join(r["load_before"])])
    return rows


def function_rows(rec):
    funcs = sorted(rec["functions"], key=lambda f: -f["self"])
    rows = []
    for f in funcs[:TOP_FUNCTIONS]:
        rows.append([f"`{f['name']}`", str(f.get("instances", "?")), str(f["n_compiled"]),
                     f"{f['self']:.2f} s", f"{f['llvm_self']:.2f} s" if "llvm_self" in f else "–",
                     f"{f['inclusive']:.2f} s", str(f["max_depth_seen"])])
    rest = funcs[TOP_FUNCTIONS:]
    if rest:
        rows.append([f"({len(rest)} others)", "", str(sum(f["n_compiled"] for f in rest)),
                     f"{sum(f['self'] for f in rest):.2f} s",
                     f"{sum(f.get('llvm_self', 0.0) for f in rest):.2f} s", "", ""])
    return rows


def write(results, tag):
    info = machine_info()
    stem = "compile" if not tag else f"compile_{tag}"
    lines = [f"## Compile time from an empty numba cache (`bench/bench_compile.py`{', ' + tag if tag else ''})",
             "", machine_md(info), "",
             "Each command: a fresh process with an empty `NUMBA_CACHE_DIR` (cold), then a second one "
             "with the same directory (warm).  wall = the whole process, from before `import numpy` "
             "to the printed result.  compile = sum over the outermost `numba:compile` events "
             "(numba's event API).  specialisations = compiled (function, signature) pairs, "
             "closures included.  Load = 1-minute load average before the cold run (2 cores).", "",
             md_table(["command", "cold wall", "cold compile", "of which LLVM", "specialisations compiled",
                       "warm wall", "compiles in the warm run", "warm `solve_channel(22.6)` (min)",
                       "load"], summary_rows(results)), ""]
    for r in results:
        lines += [f"### `granflow {' '.join(r['argv']).replace('{tmp}/', '')}`: per function (cold)",
                  "",
                  "closures = distinct function objects of that name (a factory builds one per "
                  "kernel set); specialisations = compiled signatures, all closures together; "
                  "self = inclusive minus the callees compiled inside it; of which LLVM = time "
                  "in numba's `numba:llvm_lock` events (LLVM optimisation of the function's "
                  "module, with every callee linked into it, and code generation); depth = deepest "
                  "nesting seen, 0 = called from Python.", "",
                  md_table(["function", "closures", "specialisations", "self", "of which LLVM", "inclusive", "depth"],
                           function_rows(r["cold"])), ""]
    (RESULTS / f"{stem}.md").write_text("\n".join(lines))
    for r in results:
        r["cold"].pop("stderr", None)
    (RESULTS / f"{stem}.json").write_text(json.dumps({"machine": info, "results": results},
                                                     indent=1, default=str))
    print("\n".join(lines))


def warm_against(peer_src, peer_cache, own_cache=None, rounds=3):
    """Warm kernel times of this tree and of ``peer_src`` (another checkout's ``src``),
    in alternating child processes, each with its own warm cache (``granflow compile``
    first warms this tree's, in ``own_cache`` or a temporary directory; ``peer_cache``
    must be warm already)."""
    child = Path(__file__).resolve().parent / "_warm_child.py"
    own_src = Path(__file__).resolve().parent.parent / "src"
    rows = {"this tree": [], "peer": []}
    with tempfile.TemporaryDirectory(prefix="gf-warm-") as tmp:
        own_cache = str(own_cache or tmp)
        subprocess.run([sys.executable, "-m", "granflow_fast.cli", "compile", "--no-progress",
                        "no-slip", "rough"], check=True, capture_output=True,
                       env=dict(os.environ, NUMBA_CACHE_DIR=own_cache, PYTHONPATH=str(own_src)))
        for _ in range(rounds):
            for name, src, cache in (("this tree", own_src, own_cache),
                                     ("peer", peer_src, peer_cache)):
                env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(src))
                p = subprocess.run([sys.executable, str(child)], env=env, check=True,
                                   capture_output=True, text=True)
                rows[name].append(json.loads(p.stdout))
    return rows


def write_warm(rows, peer_label):
    info = machine_info()
    table = []
    for name, recs in rows.items():
        label = "this tree" if name == "this tree" else peer_label
        table.append([label] + [f"{fmt_time(min(r[k][0] for r in recs))} / "
                                f"{fmt_time(min(r[k][1] for r in recs))}"
                                for k in ("rough", "no-slip")])
    lines = ["## Warm kernel speed, this tree against a peer (`bench/bench_compile.py --warm-against`)",
             "", machine_md(info), "",
             "Alternating child processes (`bench/_warm_child.py`), each with its own warm numba "
             "cache; per cell the min over the processes of the min / median over 15 repeats "
             "(after one warm-up call) of `solve_channel(22.6)` with default options.", "",
             md_table(["tree", "rough wall (default)", "no-slip"], table), ""]
    (RESULTS / "compile_warm.md").write_text("\n".join(lines))
    (RESULTS / "compile_warm.json").write_text(json.dumps({"machine": info, "peer": peer_label,
                                                          "rows": rows}, indent=1))
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm-against", nargs=3, metavar=("SRC", "CACHE", "LABEL"),
                    help="only compare warm kernel speed with another checkout's src, run "
                         "with its warm NUMBA_CACHE_DIR CACHE; LABEL names it in the table")
    ap.add_argument("--own-cache", default=None,
                    help="with --warm-against: this tree's NUMBA_CACHE_DIR (default: a new one)")
    ap.add_argument("--only", action="append", help="labels to run (no files written)")
    ap.add_argument("--tag", default="", help="suffix of the result files")
    ns = ap.parse_args()
    if ns.warm_against:
        src, cache, label = ns.warm_against
        write_warm(warm_against(Path(src), Path(cache), ns.own_cache), label)
        return
    results = []
    for label, argv in COMMANDS:
        if ns.only and label not in ns.only:
            continue
        r = measure(label, argv)
        c = r["cold"]
        print(f"{label}: cold {c['wall']:.1f} s (compile {c['compile_total']:.1f} s), "
              f"warm {r['warm']['wall']:.2f} s, load {' '.join(r['load_before'])}", flush=True)
        results.append(r)
    if ns.only and not ns.tag:
        for r in results:
            print(md_table(["function", "closures", "specialisations", "self", "of which LLVM", "inclusive", "depth"],
                           function_rows(r["cold"])))
        return
    write(results, ns.tag)


if __name__ == "__main__":
    main()
