"""The 2D μ(I) reference solve (granflow_fast.reference.pde): convergence, model accuracy, speed.

    PYTHONPATH=src python bench/bench_pde.py --convergence   # 22.6 deg, 3 meshes x 3 eps
    PYTHONPATH=src python bench/bench_pde.py --table         # docs/model-accuracy.md's table
    PYTHONPATH=src python bench/bench_pde.py --speed         # one default solve, breakdown
    PYTHONPATH=src python bench/bench_pde.py                 # all three

Writes bench/results/pde_convergence.{md,json}, pde.{md,json} (the model-accuracy table:
PDE/construction for h_max, V_max, q, the wall velocity at the surface and h_wall, with the
PDE's error bars) and pde_speed.{md,json}.  Needs scikit-fem (``pip install ".[pde]"``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np

from _common import RESULTS, machine_info, machine_md, md_table, print_flush

import granflow_fast as gf
from granflow_fast.reference import pde

#: Slopes of the model-accuracy table, from next to atan(μs) = 20.8 deg to next to
#: atan(μ2) = 32.6 deg (the Coulomb wall μ_w = 0.3 has no construction start near 29.2 deg,
#: docs/paper-notes.md §10).
SLOPES = (21.5, 22.6, 24.0, 26.0, 28.0, 30.5, 32.0)
WALLS = (("rough", None), ("coulomb", 0.3))
#: Meshes of the table's error bars (ratio 1.5) and of the convergence study (ratio 2).
TABLE_MESHES = ((16, 16), (24, 24), (36, 36))
CONV_MESHES = ("coarse", "medium", "fine")
EPS = 1e-4
CONSTRUCTION = {"h_max": "h_max", "V_max": "v_max", "q": "q",
                "w_wall_surface": "w_wall_surface", "h_wall": "h_wall"}


def _study(theta, wall, mu_w, meshes):
    kw = {} if wall == "rough" else {"mu_w": mu_w}
    return pde.convergence_study(theta, meshes=meshes, eps=EPS, wall=wall, **kw)


def _jsonable(c):
    out = {k: c[k] for k in ("meshes", "eps", "n_dofs", "status")}
    out["timing"] = [{k: float(v) for k, v in t.items()} for t in c["timing"]]
    for k in ("best", "error", "rel_error", "eps_error", "mesh_error", "order_mesh"):
        out[k] = {n: float(v) for n, v in c[k].items()}
    out["values"] = {n: np.asarray(v).tolist() for n, v in c["values"].items()}
    out["extrapolated"] = {n: np.asarray(v).tolist() for n, v in c["extrapolated"].items()}
    out["n_newton"] = [int(r.n_newton) for r in c["results"]]
    return out


def convergence():
    info = machine_info()
    lines = ["# The 2D μ(I) reference solve: convergence (bench/bench_pde.py --convergence)", "",
             machine_md(info), ""]
    data = {}
    for wall, mu_w in WALLS:
        t0 = time.perf_counter()
        c = _study(22.6, wall, mu_w, CONV_MESHES)
        wall_s = wall if wall == "rough" else f"coulomb mu_w = {mu_w}"
        times = ", ".join(f"{t['total']:.0f} s" for t in c["timing"])
        print_flush(f"convergence {wall_s}: {time.perf_counter() - t0:.0f} s")
        data[wall_s] = _jsonable(c)
        lines += [f"## θ = 22.6°, {wall_s} (a = 5 cm, d = 0.5 mm, Jop law)", "",
                  f"Meshes {', '.join(c['meshes'])} (P2, dofs {c['n_dofs']}); ε = "
                  f"{', '.join(f'{e:g}' for e in c['eps'])} [sqrt(g/d)]; Newton steps "
                  f"{data[wall_s]['n_newton']}; time per mesh "
                  f"{times}.", ""]
        rows = []
        for k in pde.SCALARS:
            v = np.asarray(c["values"][k])
            for i, m in enumerate(c["meshes"]):
                rows.append([k, m] + [f"{x:.7g}" for x in v[i]]
                            + [f"{c['extrapolated'][k][i]:.7g}"])
        lines += [md_table(["output", "mesh"] + [f"ε = {e:g}" for e in c["eps"]]
                           + ["ε -> 0"], rows), ""]
        rows = [[k, f"{c['best'][k]:.7g}", f"{c['eps_error'][k]:.2g}", f"{c['mesh_error'][k]:.2g}",
                 f"{c['order_mesh'][k]:.2f}", f"{c['rel_error'][k]:.2g}"] for k in pde.SCALARS]
        lines += [md_table(["output (SI)", "best (finest, ε -> 0)", "ε error", "mesh error",
                            "mesh order", "relative error bar"], rows), ""]
    (RESULTS / "pde_convergence.md").write_text("\n".join(lines))
    (RESULTS / "pde_convergence.json").write_text(json.dumps({"machine": info, **data},
                                                             indent=1))


def table():
    info = machine_info()
    rows, data = [], []
    for wall, mu_w in WALLS:
        for theta in SLOPES:
            t0 = time.perf_counter()
            kw = {} if wall == "rough" else {"mu_w": mu_w}
            con = gf.solve_channel(theta, wall=wall, **kw)
            c = _study(theta, wall, mu_w, TABLE_MESHES)
            wall_s = "rough" if wall == "rough" else f"coulomb {mu_w:g}"
            entry = {"theta": theta, "wall": wall_s, "construction_status": con.status,
                     "pde": _jsonable(c)}
            row = [f"{theta:g}", wall_s]
            for k in pde.SCALARS:
                ref = getattr(con, CONSTRUCTION[k])
                best, err = c["best"].get(k, math.nan), c["error"].get(k, math.nan)
                ratio = best / ref if con.success and ref else math.nan
                entry[k] = {"pde": best, "pde_error": err, "construction": ref,
                            "ratio": ratio, "ratio_error": abs(err / ref) if ref else math.nan}
                row.append(f"{ratio:.3f} ± {abs(err / ref):.3f}" if math.isfinite(ratio)
                           else "—")
            rows.append(row)
            data.append(entry)
            print_flush(f"{theta:5.1f} {wall_s:12s} {'  '.join(row[2:])}  "
                        f"({time.perf_counter() - t0:.0f} s)")
    header = ["θ [deg]", "wall", "h_max", "V_max", "q", "w at the wall (surface)", "h_wall"]
    md = ["# PDE / construction (bench/bench_pde.py --table)", "", machine_md(info), "",
          "Jop law (μs = 0.38, μ2 = 0.64, I0 = 0.28), a = 5 cm, d = 0.5 mm.  Each cell: the 2D "
          f"μ(I) solve (finest of the meshes {', '.join(f'{a}x{b}' for a, b in TABLE_MESHES)}, "
          f"extrapolated to ε -> 0 from ε = {4 * EPS:g}, {2 * EPS:g}, {EPS:g}) over the "
          "construction (`solve_channel`, accurate to 1e-8), ± the PDE's error bar "
          "(ε error + mesh error) over the construction's value.", "",
          md_table(header, rows), ""]
    (RESULTS / "pde.md").write_text("\n".join(md))
    (RESULTS / "pde.json").write_text(json.dumps({"machine": info, "rows": data}, indent=1))


def speed(repeats=3):
    info = machine_info()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = pde.solve_pde(22.6)
        runs.append((time.perf_counter() - t0, r))
    best_t, r = min(runs, key=lambda x: x[0])
    med = statistics.median(t for t, _ in runs)
    t = r.timing
    other = t["total"] - t["assembly"] - t["solve"] - t["setup"]
    # accuracy of this default solve against the convergence study's best values, if present
    acc = {}
    conv = RESULTS / "pde_convergence.json"
    if conv.exists():
        best = json.loads(conv.read_text())["rough"]["best"]
        acc = {k: abs(getattr(r, k) / best[k] - 1.0) for k in pde.SCALARS}
    rows = [["wall clock (min over repeats)", f"{best_t:.1f} s"],
            ["wall clock (median)", f"{med:.1f} s"],
            ["mesh, dofs", f"{r.mesh[0]}x{r.mesh[1]}, {r.n_dofs}"],
            ["ε stages (continuation)", f"{r.n_continuation}"],
            ["Newton steps / Picard fallbacks", f"{r.n_newton} / {r.n_picard}"],
            ["setup (mesh, bases)", f"{t['setup']:.2f} s"],
            ["assembly (residual, Hessian, wall terms)", f"{t['assembly']:.1f} s"],
            ["sparse LU solves", f"{t['solve']:.1f} s"],
            ["rest (energy in the line search, outputs)", f"{other:.1f} s"]]
    rows += [[f"relative error of {k} (against best)", f"{v:.1e}"] for k, v in acc.items()]
    md = ["# One PDE solve at the defaults (bench/bench_pde.py --speed)", "", machine_md(info), "",
          "`solve_pde(22.6)` (rough wall, mesh medium, ε -> 0 from 4e-4, 2e-4, 1e-4), "
          f"{repeats} repeats.  Accuracy against the finest-mesh values of "
          "pde_convergence.md.", "", md_table(["", ""], rows), ""]
    (RESULTS / "pde_speed.md").write_text("\n".join(md))
    (RESULTS / "pde_speed.json").write_text(json.dumps(
        {"machine": info, "min_s": best_t, "median_s": med, "timing": t,
         "n_newton": r.n_newton, "n_picard": r.n_picard, "n_continuation": r.n_continuation,
         "n_dofs": int(r.n_dofs), "rel_error_vs_best": acc}, indent=1))
    print_flush("\n".join(f"{a}: {b}" for a, b in rows))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--speed", action="store_true")
    ns = ap.parse_args(argv)
    every = not (ns.convergence or ns.table or ns.speed)
    if ns.convergence or every:
        convergence()
    if ns.table or every:
        table()
    if ns.speed or every:
        speed()
    return 0


if __name__ == "__main__":
    sys.exit(main())
