"""Child of ``bench_rough.py``: times an other checkout's ``solve_channel`` (the old engine).

Run by ``bench_rough.py`` as ``python bench/_rough_old_child.py IN.json OUT.json`` with
``PYTHONPATH=<old checkout>/src:bench`` and a ``NUMBA_CACHE_DIR`` of its own, so that the old
package is imported in a process of its own, in the same run as the new one.  ``IN.json``:
``{"thetas": [...], "rtol_fine": float, "wp_thetas": [...], "wp_rtols": [...]}``.  For each
θ it times, with interleaved repeats (``_common.timeit_group``), the old default call
``solve_channel(θ)`` (profiles on), the same with ``profiles=False``, and
``solve_channel(θ, rtol=rtol_fine)``; then ``solve_channel(θ, rtol=r)`` for the
work-precision diagram.  ``OUT.json`` gets the times, the scalars and the work counters;
the parent computes the errors.
"""

from __future__ import annotations

import json
import sys

import _common as C

SCALARS = ("h_max", "v_max", "q", "w_wall_surface", "h_bagnold")


def _record(r):
    d = {k: float(getattr(r, k)) for k in SCALARS}
    d.update(status=r.status, rtol=float(r.rtol), nfev=int(r.nfev),
             n_shootings=int(getattr(r, "n_shootings", -1)),
             n_outer_steps=int(getattr(r, "n_outer_steps", -1)))
    return d


def main():
    import granflow_fast as gf

    cfg = json.loads(open(sys.argv[1]).read())
    out = {"package": gf.__file__, "machine": C.machine_info(), "default": [], "wp": []}
    for th in cfg["thetas"]:
        fns = [lambda: gf.solve_channel(th), lambda: gf.solve_channel(th, profiles=False),
               lambda: gf.solve_channel(th, rtol=cfg["rtol_fine"])]
        times = C.timeit_group(fns)
        rows = [_record(gf.solve_channel(th)), _record(gf.solve_channel(th, profiles=False)),
                _record(gf.solve_channel(th, rtol=cfg["rtol_fine"]))]
        for name, (tmin, tmed, n_in, n_rep), rec in zip(
                ("default", "default, profiles=False", "rtol_fine"), times, rows):
            out["default"].append(dict(rec, theta=th, call=name, t_min=tmin, t_median=tmed,
                                       n_inner=n_in, repeats=n_rep))
        C.print_flush(f"old {th}: " + ", ".join(C.fmt_time(t[0]) for t in times))
    for th in cfg["wp_thetas"]:
        for rtol in cfg["wp_rtols"]:
            (tmin, tmed, _, n_rep), = C.timeit_group([lambda: gf.solve_channel(th, rtol=rtol)])
            out["wp"].append(dict(_record(gf.solve_channel(th, rtol=rtol)), theta=th,
                                  t_min=tmin, t_median=tmed, repeats=n_rep))
            C.print_flush(f"old wp {th} {rtol:g}: {C.fmt_time(tmin)}")
    with open(sys.argv[2], "w") as fh:
        json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
