"""Child process of bench_compile.py: one CLI command, with numba's compile events.

``python bench/_compile_child.py OUT.json [--time-warm] -- <granflow argv>``

Runs ``granflow_fast.cli.main(argv)`` (stdout discarded, stderr kept) with a
listener on ``"numba:compile"`` and writes to OUT.json: the wall time from the
start of this script, the outermost compile time, and per compiled function
(qualified name) the number of specialisations compiled, their inclusive and
self times.  ``--time-warm``: afterwards, the min over repeats of
``solve_channel(22.6)`` (default rough wall) in the same process.
"""

import time

T0 = time.perf_counter()

import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

from numba.core import event  # noqa: E402


class LLVMTimer(event.Listener):
    """Time inside numba's LLVM lock (optimisation and code generation), per compile."""

    def __init__(self, recorder):
        self.recorder = recorder
        self.t0 = None
        self.depth = 0  # the lock is re-entrant: time the outermost hold only

    def on_start(self, ev):
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1

    def on_end(self, ev):
        self.depth -= 1
        stack = self.recorder.stack
        if self.depth == 0 and stack:
            stack[-1][4] += time.perf_counter() - self.t0


class CompileRecorder(event.Listener):
    """Nested timing of the ``numba:compile`` events, per dispatcher."""

    def __init__(self):
        self.stack = []  # [name, t_start, children_time, id, llvm_time]
        self.funcs = {}
        self.total = 0.0
        self.llvm_total = 0.0
        self.n_events = 0

    def on_start(self, ev):
        disp = ev.data["dispatcher"]
        name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"
        self.stack.append([name, time.perf_counter(), 0.0, id(disp), 0.0])

    def on_end(self, ev):
        name, t0, children, ident, llvm = self.stack.pop()
        dt = time.perf_counter() - t0
        depth = len(self.stack)
        f = self.funcs.setdefault(name, {"name": name, "n_compiled": 0, "inclusive": 0.0,
                                         "self": 0.0, "llvm_self": 0.0, "max_depth_seen": 0,
                                         "ids": []})
        f["llvm_self"] += llvm
        self.llvm_total += llvm
        f["n_compiled"] += 1
        if ident not in f["ids"]:
            f["ids"].append(ident)
        f["instances"] = len(f["ids"])
        f["self"] += dt - children
        f["max_depth_seen"] = max(f["max_depth_seen"], depth)
        if self.stack:
            self.stack[-1][2] += dt
        else:
            f["inclusive"] += dt
            self.total += dt
        if depth:  # inclusive of nested compiles: only count the outermost occurrence
            f["inclusive"] += dt if not any(s[0] == name for s in self.stack) else 0.0
        self.n_events += 1


def main():
    out_path = sys.argv[1]
    time_warm = "--time-warm" in sys.argv
    argv = sys.argv[sys.argv.index("--") + 1:]
    rec = CompileRecorder()
    event.register("numba:compile", rec)
    event.register("numba:llvm_lock", LLVMTimer(rec))
    from granflow_fast import cli

    with contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(argv)
    wall = time.perf_counter() - T0
    out = {"argv": argv, "status": status, "wall": wall, "compile_total": rec.total,
           "llvm_total": rec.llvm_total,
           "n_compile_events": rec.n_events, "functions": [{k: v for k, v in f.items() if k != "ids"}
                         for f in rec.funcs.values()]}
    if time_warm:
        from granflow_fast import api

        api.solve_channel(22.6)
        ts = []
        for _ in range(7):
            t = time.perf_counter()
            api.solve_channel(22.6)
            ts.append(time.perf_counter() - t)
        out["warm_kernel_min"] = min(ts)
    with open(out_path, "w") as fh:
        json.dump(out, fh)
    return status


if __name__ == "__main__":
    sys.exit(main())
