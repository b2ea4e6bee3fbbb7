"""The kernels make_solver builds for a module-level @njit(cache=True) fun are
cached on disk under a key of fun's identity (integrate/_closure_cache.py):
a new process loads them, and a change in fun's file is a miss.  solve_ivp's
generic kernel is cached once for every fun: a new fun loads it."""

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from numba import njit
from numba.core.caching import NullCache

import _problems as P
from granflow_fast.integrate import make_solver
from granflow_fast.integrate._closure_cache import ClosureCache

#: fresh processes that compile the integrator, and solvers compiled here: the slow lane
pytestmark = pytest.mark.slow

USER_MODULE = """
import math
import numpy as np
from numba import njit


@njit(cache=True)
def rhs(t, y, R):
    ca = math.cos(y[2])
    sa = math.sin(y[2])
    return np.array([y[1] * ca, -y[1] * sa, R - ca])


@njit(cache=True)
def ev(t, y, R):
    return y[2] - ALPHA_STOP


ALPHA_STOP = {alpha!r}
ev.terminal = True
"""

CHILD = """
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from granflow_fast.integrate import make_solver
import userfun
S = make_solver(userfun.rhs, (userfun.ev,))
ws = S.workspace(3, 1, 4)
status, t, nfev, n_steps = S.integrate(
    0.0, 50.0, np.array([0.0, 1.0, 0.0]), (1.09,), 1e-9, np.full(3, 1e-12),
    0.0, np.inf, 100000, np.zeros(1), np.ones(1, np.int64), 8, ws)
kernel = S.integrate
print(json.dumps(dict(
    t_event=[float(ws.t_ev[0, 0])], y_event=[ws.y_ev[0, 0].tolist()],
    hits=sum(kernel.stats.cache_hits.values()),
    misses=sum(kernel.stats.cache_misses.values()))))
"""


def _child(script, args, env, timeout=900):
    # Run a child script; its last stdout line is a JSON dict.
    out = subprocess.run([sys.executable, str(script), *args], env=env,
                         capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _run_child(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    return _child(tmp_path / "child.py", [str(tmp_path)], env, timeout=600)


def _write_module(tmp_path, alpha):
    (tmp_path / "userfun.py").write_text(USER_MODULE.format(alpha=alpha))
    # A distinct modification time even on a coarse-grained file system.
    stamp = 1_700_000_000 + int(alpha * 1e6)
    os.utime(tmp_path / "userfun.py", (stamp, stamp))


def test_a_new_process_loads_the_kernel_and_an_edit_is_a_miss(tmp_path):
    (tmp_path / "child.py").write_text(textwrap.dedent(CHILD))
    _write_module(tmp_path, 0.5 * math.pi)
    first = _run_child(tmp_path)
    assert first["misses"] == 1 and first["hits"] == 0
    second = _run_child(tmp_path)
    assert second["hits"] == 1 and second["misses"] == 0
    assert second["t_event"] == first["t_event"]   # bit for bit
    assert second["y_event"] == first["y_event"]
    # The event stops at alpha = pi/2, at s_t = arccos(-1/R)/k.
    R = 1.09
    k = math.sqrt(R * R - 1.0)
    assert math.isclose(first["t_event"][0], math.acos(-1.0 / R) / k,
                        rel_tol=1e-7)
    # Another stopping angle in the same file: a miss, and its answer.
    _write_module(tmp_path, 0.25 * math.pi)
    third = _run_child(tmp_path)
    assert third["misses"] == 1 and third["hits"] == 0
    # ... whose entry replaced the old one: one index, one data file.
    files = sorted(p.name for p in (tmp_path / "numba_cache").rglob("*")
                   if "locals.integrate-" in p.name)
    assert len(files) == 2 and files[0].endswith(".1.nbc"), files
    assert files[1].endswith(".nbi")
    assert math.isclose(third["y_event"][0][2], 0.25 * math.pi,
                        rel_tol=1e-12)
    # Integrating alpha' = R - cos(alpha) (Eqs. 10-11) from alpha = 0:
    # tan(alpha/2) = k/(R + 1) tan(k s/2).
    s = 2.0 / k * math.atan((R + 1.0) / k * math.tan(0.125 * math.pi))
    assert math.isclose(third["t_event"][0], s, rel_tol=1e-7)


@njit
def _uncached(t, y):
    return -y


def _closure_fun(c):
    @njit(cache=True)
    def inner(t, y):
        return -c * y   # c is a cell: it could change with no file change
    return inner


def test_only_module_level_cached_functions_get_a_cache():
    cached = make_solver(P.oscillator, (P.osc_position,))
    for kernel in (cached.integrate_flat, cached.integrate,
                   cached.integrate_dense, cached.workspace):
        assert isinstance(kernel._cache, ClosureCache)
    for fun, events in ((_uncached, ()), (P.oscillator, (_uncached,)),
                        (_closure_fun(2.0), ())):
        solver = make_solver(fun, events)
        assert isinstance(solver.integrate_flat._cache, NullCache)
    # and an uncached solver still works
    res = make_solver(_uncached)
    ws = res.workspace(1, 0, 0)
    status, t, nfev, n_steps = res.integrate(
        0.0, 1.0, np.array([1.0]), (), 1e-8, np.full(1, 1e-10), 0.0,
        np.inf, 10_000, np.zeros(0), np.zeros(0, np.int64), 1, ws)
    assert status == 0 and abs(ws.y[0] - math.exp(-1.0)) < 1e-7


# Two user functions with the same signature, each compiled and cached in a
# process of its own, then both loaded in a third.  numba names a compiled
# function by module, qualified name, argument types and a per-process counter
# (the "uid"), so the kernels built around f and g in two fresh processes got
# the same symbol names although their code differs; a process that loaded
# both could run one kernel's code for the other or fail (numba issue 10486;
# measured here: "NRT_adapt_ndarray_to_python: 'descr' is NULL").  The module-
# level callers of make_solver's closures (the physics kernels) had the same
# exposure; the ids themselves are tested below.
TWO_FUNS_MODULE = """
import numpy as np
from numba import njit


@njit(cache=True)
def f(t, y, k):
    return np.array([-k * y[0]])


@njit(cache=True)
def g(t, y, k):
    return np.array([k * y[0]])


@njit(cache=True)
def h(t, y, k):
    return np.array([-2.0 * k * y[0]])


@njit(cache=True)
def g_event(t, y, k):   # g's kernel differs from f's in its constants too
    return y[0] - 2.0
"""

TWO_FUNS_CHILD = """
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from granflow_fast.integrate import make_solver
import twofuns
out = {}
for name in sys.argv[2].split(","):
    fun = getattr(twofuns, name)
    events = (twofuns.g_event,) if name == "g" else ()
    S = make_solver(fun, events)
    ws = S.workspace(1, len(events), 4)
    S.integrate(0.0, 1.0, np.array([1.0]), (0.7,), 1e-10, np.full(1, 1e-12),
                0.0, np.inf, 100000, np.zeros(len(events)),
                np.zeros(len(events), np.int64), 8, ws)
    out[name] = ws.y[0]
    if events:
        out["g_event"] = ws.t_ev[0, :ws.ev_count[0]].tolist()
    kernel = S.integrate
    out["symbol_" + name] = [c.fndesc.mangled_name
                             for c in kernel.overloads.values()]
    out["hits_" + name] = sum(kernel.stats.cache_hits.values())
print(json.dumps(out))
"""


def test_kernels_cached_by_different_processes_load_together(tmp_path):
    (tmp_path / "twofuns.py").write_text(TWO_FUNS_MODULE)
    (tmp_path / "child2.py").write_text(TWO_FUNS_CHILD)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))

    def child(names):
        return _child(tmp_path / "child2.py", [str(tmp_path), names], env)

    # The first process compiles and caches numba's and the integrator's
    # module-level functions; then each kernel is compiled in a process that
    # finds those cached, as any user's second process does.
    child("h")
    child("f")   # compiles and caches the kernels around f ...
    child("g")   # ... and, in a fresh process, those around g
    both = child("f,g")   # loads both
    assert math.isclose(both["f"], math.exp(-0.7), rel_tol=1e-8), both
    assert math.isclose(both["g"], math.exp(0.7), rel_tol=1e-8), both
    assert len(both["g_event"]) == 1, both   # y = 2 at t = ln 2 / 0.7
    assert math.isclose(both["g_event"][0], math.log(2.0) / 0.7,
                        rel_tol=1e-8), both
    # Both were loaded from the cache (not compiled again in this process),
    # and, the cause itself, their symbols differ.
    assert both["hits_f"] == 1 and both["hits_g"] == 1, both
    assert set(both["symbol_f"]).isdisjoint(both["symbol_g"]), both


FACTORY_CHILD = """
import json
import numpy as np
from numba import njit
import granflow_fast


def make(c):
    @njit
    def closure(x):
        return c * x
    return closure


closure = make(2.0)
assert closure(1.5) == 3.0
print(json.dumps([cres.fndesc.mangled_name
                  for cres in closure.overloads.values()]))
"""


def test_identical_processes_give_a_closure_distinct_symbols(tmp_path):
    # Two fresh processes doing the same compiles in the same order: numba's
    # counter would give the closure the same name in both (_symbol_ids).
    (tmp_path / "factory.py").write_text(FACTORY_CHILD)
    names = []
    for _ in range(2):
        out = subprocess.run([sys.executable, str(tmp_path / "factory.py")],
                             capture_output=True, text=True, timeout=300,
                             check=True)
        names.append(json.loads(out.stdout.strip().splitlines()[-1]))
    assert len(names[0]) == 1 and len(names[1]) == 1
    assert names[0] != names[1]


GENERIC_CHILD = """
import importlib, json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from granflow_fast.integrate import _generic, solve_ivp
mod = importlib.import_module(sys.argv[2])
res = solve_ivp(mod.fun, (0.0, 1.0), np.array([1.0]), args=(0.7,),
                rtol=1e-10, atol=1e-12)
kernel = _generic.flat_inplace
print(json.dumps(dict(y=res.y[0, -1],
                      hits=sum(kernel.stats.cache_hits.values()),
                      misses=sum(kernel.stats.cache_misses.values()))))
"""


def test_a_new_fun_loads_the_generic_kernel_from_the_cache(tmp_path):
    # Issue 15: the integrator is compiled once, for every fun (per args
    # types); a fun never seen before costs only its own compilation.  The
    # children use this process's cache (the suite's), where the kernel may
    # already be.
    (tmp_path / "child3.py").write_text(GENERIC_CHILD)
    (tmp_path / "fa.py").write_text(
        "from numba import njit\n\n\n@njit\ndef fun(t, y, k):\n"
        "    return -k * y\n")
    (tmp_path / "fb.py").write_text(
        "import numpy as np\nfrom numba import njit\n\n\n@njit\n"
        "def fun(t, y, k):\n    return np.array([k * y[0]])\n")
    env = dict(os.environ)

    def child(module):
        return _child(tmp_path / "child3.py", [str(tmp_path), module], env)

    first = child("fa")
    second = child("fb")
    assert math.isclose(first["y"], math.exp(-0.7), rel_tol=1e-8)
    assert math.isclose(second["y"], math.exp(0.7), rel_tol=1e-8)
    # The first process compiled and cached the kernel (unless an earlier
    # run had), the second, with a new fun, loaded it.
    assert first["hits"] + first["misses"] == 1
    assert second["hits"] == 1 and second["misses"] == 0


def test_symbol_ids_are_verified_at_import(monkeypatch):
    # _symbol_ids checks that numba really draws its random ids (an internal
    # of numba); with numba's own counter back in place, the check fails.
    import itertools

    from numba.core.bytecode import FunctionIdentity

    from granflow_fast import _symbol_ids
    _symbol_ids.verify()   # in effect now
    monkeypatch.setattr(FunctionIdentity, "_unique_ids", itertools.count(1))
    with pytest.raises(ImportError, match="random"):
        _symbol_ids.verify()
