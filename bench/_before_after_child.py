"""Child of bench_before_after.py: the hot paths of one source tree.

Run as ``python bench/_before_after_child.py SRC`` with SRC the ``src`` folder of
the tree to measure (put first on ``sys.path``).  Uses only interfaces that every
version of the package since issue 2 has (``make_solver(..., inplace=True)``,
``S.integrate``, ``S.workspace``, the physics ``builtin_*`` kernels), so that the
same script times the code before and after a change.  Prints one JSON line:
``{name: [t_min, t_median, per]}`` where ``per`` is the count the time is divided
by (accepted steps for the integrator rows, 1 otherwise), and the counts.
"""

import json
import math
import sys
from pathlib import Path

sys.path.insert(0, sys.argv[1])
sys.path.insert(1, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import _common as C  # noqa: E402
import _problems as P  # noqa: E402
from _njit import make_solve_loop, njit_unit  # noqa: E402

#: Each timed call lasts about this long (a loop of many solves).
CALL_SECONDS = 0.02


def integrator_units():
    from granflow_fast.integrate import make_solver
    none_d, none_t = np.zeros(0), np.zeros(0, dtype=np.int64)
    setups = [
        ("cf, event, n_sub 1", P.cf_rhs_inplace, (P.cf_event,), P.CF_Y0, (P.CF_R,),
         P.CF_S_MAX, 1, 1e-10),
        ("cf, event, n_sub 2", P.cf_rhs_inplace, (P.cf_event,), P.CF_Y0, (P.CF_R,),
         P.CF_S_MAX, 2, 1e-10),
        ("cf, event, n_sub 8", P.cf_rhs_inplace, (P.cf_event,), P.CF_Y0, (P.CF_R,),
         P.CF_S_MAX, 8, 1e-10),
        ("cf, no event", P.cf_rhs_inplace, (), P.CF_Y0, (P.CF_R,), P.cf_s_t(), 1, 1e-10),
        ("arenstorf", P.arenstorf_rhs_inplace, (), P.AR_Y0, (P.AR_MU,), P.AR_T, 1, 1e-8),
        ("pendulum", P.pendulum_rhs_inplace, (), P.PEND_Y0, (), P.PEND_T, 1, 1e-6),
    ]
    units = {}
    for name, rhs, events, y0, args, t_bound, n_sub, rtol in setups:
        S = make_solver(rhs, events=events, inplace=True)
        y0 = np.array(y0)
        n = y0.shape[0]
        ws = S.workspace(n, len(events), 1)
        loop = make_solve_loop(S.integrate)
        atol = np.full(n, 1e-3 * rtol)
        direction = np.array([1.0]) if events else none_d
        terminal = np.array([1], dtype=np.int64) if events else none_t
        steps, _, _ = loop(1, t_bound, y0, args, rtol, atol, direction, terminal, n_sub, ws)
        call, nrep = njit_unit(loop, t_bound, y0, args, rtol, atol, direction, terminal,
                               n_sub, ws, seconds=CALL_SECONDS)
        units[f"make_solver integrate per step: {name}, rtol {rtol:.0e}"] = (call, nrep * steps)
    return units


def physics_units():
    from granflow_fast.physics import characteristics as ch
    from granflow_fast.rheology import JopLaw
    p = JopLaw().params
    tan_t = math.tan(math.radians(22.6))
    H = float(ch.builtin_H_star(tan_t, p)[0])
    units = {}
    for rtol in (1e-8, 1e-12):
        units[f"builtin_solve_noslip, 22.6°, rtol {rtol:.0e}"] = (
            lambda rtol=rtol: ch.builtin_solve_noslip(tan_t, p, rtol), 1)
        units[f"builtin_trace_line, 22.6°, H*, rtol {rtol:.0e}"] = (
            lambda rtol=rtol: ch.builtin_trace_line(tan_t, 0.5, H, 0.0, p, rtol, 0.5), 1)
    # The rough-wall kernel as solve_channel(22.6) calls it (the main job), in trees that
    # have the engine with its settings array (issue 13 on).
    from granflow_fast import api
    from granflow_fast.physics import matching as mz
    if hasattr(mz, "DEFAULT_CFG") and hasattr(api, "DEFAULT_RTOL_ROUGH"):
        rtol = api.DEFAULT_RTOL_ROUGH
        units[f"builtin_solve_rough, 22.6°, default rtol {rtol:.0e}, profiles"] = (
            lambda: mz.builtin_solve_rough(tan_t, p, rtol, rtol * mz.INNER_RTOL_FACTOR,
                                           True, mz.DEFAULT_CFG), 1)
    return units


def main():
    units = {}
    units.update(physics_units())
    units.update(integrator_units())
    names = list(units)
    timings = C.timeit_group([units[k][0] for k in names], min_repeat=0.1)
    out = {k: [t[0] / units[k][1], t[1] / units[k][1]] for k, t in zip(names, timings)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
