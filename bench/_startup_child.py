"""Child process of bench_integrator.py: start-up and first-call times.

Run with NUMBA_CACHE_DIR set by the parent (empty for the cold run, the same
directory again for the warm run).  Prints one JSON line with the times [s],
each measured from the start of this script (before importing numpy/numba):

* ``import``: ``from granflow_fast.integrate import ...`` done;
* ``api_first``: the first ``solve_ivp`` result of problem (a) (constant friction,
  with its terminal event), then ``api_second`` for problem (b) (Arenstorf,
  another fun: how much is shared);
* ``kernel_first``: ``make_solver(rhs_inplace, events=(ev,), inplace=True)``,
  workspace and the first ``S.integrate`` result of problem (a) from Python;
* ``api_warm`` / ``kernel_warm``: the same calls once more (already compiled);

With ``--physics``: instead, ``physics_first`` is the first result of
``granflow_fast.api.solve_channel(22.6, wall="no-slip")`` (import included: the
start-up a user of the physics API sees) and ``physics_warm`` the same call again.
"""

import time

T0 = time.perf_counter()

import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))


def since():
    return time.perf_counter() - T0


def main():
    out = {}
    import numpy as np

    from granflow_fast import integrate

    import _problems as P

    out["import"] = since()
    solve_ivp = getattr(integrate, "solve_ivp", None)
    if solve_ivp is not None:
        sol = solve_ivp(P.cf_rhs, (0.0, P.CF_S_MAX), np.array(P.CF_Y0), args=(P.CF_R,),
                        events=P.cf_event, rtol=1e-8, atol=1e-11)
        out["api_first"] = since()
        out["api_first_X_t"] = float(sol.y_events[0][0][0])
        sol = solve_ivp(P.arenstorf_rhs, (0.0, P.AR_T), np.array(P.AR_Y0), args=(P.AR_MU,),
                        rtol=1e-8, atol=1e-11)
        out["api_second"] = since()
        t = time.perf_counter()
        solve_ivp(P.cf_rhs, (0.0, P.CF_S_MAX), np.array(P.CF_Y0), args=(P.CF_R,),
                  events=P.cf_event, rtol=1e-8, atol=1e-11)
        out["api_warm"] = time.perf_counter() - t
    t_k = since()
    S = integrate.make_solver(P.cf_rhs_inplace, events=(P.cf_event,), inplace=True)
    ws = S.workspace(3, 1, 1)
    y0 = np.array(P.CF_Y0)
    atol = np.full(3, 1e-11)
    direction = np.array([1.0])
    terminal = np.array([1], dtype=np.int64)

    def run():
        return S.integrate(0.0, P.CF_S_MAX, y0, (P.CF_R,), 1e-8, atol, 0.0, np.inf, 100000,
                           direction, terminal, 1, ws)

    run()
    out["kernel_first"] = since()
    out["kernel_first_from_its_start"] = out["kernel_first"] - t_k
    t = time.perf_counter()
    run()
    out["kernel_warm"] = time.perf_counter() - t
    # Entry points loaded from numba's cache (integrate/_closure_cache.py)
    # rather than compiled, in this process.
    hits = 0
    kernels = [S.integrate]
    generic = getattr(integrate, "_generic", None)
    if generic is not None:
        kernels += [generic.flat_inplace]
    for solver in getattr(integrate.ivp, "_SOLVERS", {}).values():
        kernels += [solver.integrate_flat, solver.integrate]
    for kernel in kernels:
        hits += sum(kernel.stats.cache_hits.values())
    out["closure_cache_hits"] = hits
    print(json.dumps(out))


def physics(out):
    t_p = since()
    from granflow_fast.api import solve_channel

    r = solve_channel(22.6, wall="no-slip")
    out["physics_first"] = since()
    out["physics_first_from_its_start"] = out["physics_first"] - t_p
    out["physics_H_star"] = r.H_star
    t = time.perf_counter()
    solve_channel(22.6, wall="no-slip")
    out["physics_warm"] = time.perf_counter() - t


NEW_FUN_MODULE = """
import numpy as np
from numba import njit


@njit
def fun(t, y, k):
    return np.array([y[1], -k * y[0]])


@njit
def fun_inplace(t, y, dydt, k):
    dydt[0] = y[1]
    dydt[1] = -k * y[0]


def fun_python(t, y, k):
    return [y[1], -k * y[0]]
"""


def new_fun(out, directory, name, how):
    """The first result for a function no process has compiled: ``how`` is
    granflow (solve_ivp), granflow-inplace, scipy, cyrk (CyRK's numba RK45,
    nbsolve_ivp) or numbalsoda (its dop853 on a cfunc)."""
    path = Path(directory) / f"{name}.py"
    path.write_text(NEW_FUN_MODULE)
    sys.path.insert(0, directory)
    import importlib

    import numpy as np
    mod = importlib.import_module(name)
    y0 = np.array([1.0, 0.0])
    span = (0.0, 10.0)
    if how.startswith("granflow"):
        from granflow_fast.integrate import solve_ivp
        inplace = how == "granflow-inplace"
        sol = solve_ivp(mod.fun_inplace if inplace else mod.fun, span, y0, args=(2.0,),
                        rtol=1e-8, atol=1e-10, inplace=inplace)
        y_end = sol.y[:, -1]
    elif how == "scipy":
        import scipy.integrate
        sol = scipy.integrate.solve_ivp(mod.fun_python, span, y0, args=(2.0,), rtol=1e-8,
                                        atol=1e-10)
        y_end = sol.y[:, -1]
    elif how == "cyrk":
        from CyRK import nbsolve_ivp
        sol = nbsolve_ivp(mod.fun, span, y0, args=(2.0,), rtol=1e-8, atol=1e-10)
        y_end = sol.y[:, -1]
    elif how == "numbalsoda":
        from numba import cfunc
        import numbalsoda

        @cfunc(numbalsoda.lsoda_sig)
        def rhs(t, y, dy, p):
            dy[0] = y[1]
            dy[1] = -p[0] * y[0]

        usol, ok = numbalsoda.dop853(rhs.address, y0, np.array(span),
                                     data=np.array([2.0]), rtol=1e-8, atol=1e-10)
        y_end = usol[-1]
    else:
        raise ValueError(how)
    out["first_result"] = since()
    k = 2.0 ** 0.5
    out["error"] = float(abs(y_end[0] - np.cos(k * 10.0)))


if __name__ == "__main__":
    if "--new-fun" in sys.argv:
        i = sys.argv.index("--new-fun")
        res = {}
        new_fun(res, *sys.argv[i + 1:i + 4])
        print(json.dumps(res))
    elif "--physics" in sys.argv:
        res = {}
        physics(res)
        print(json.dumps(res))
    else:
        main()
