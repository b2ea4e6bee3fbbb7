"""Regenerate ``tests/data/coulomb_quadrature.json``: the Coulomb-wall scalars (finite wall
friction μ_w, de Ryck et al. Sect. 4.2.2) by the independent quadrature computation
(:func:`quad_matching.rough` with ``mu_w``).

Entries: θ = 21°, 22.6°, 28° × μ_w = 0.5, 0.3 (< μs), 0.2; μ_w = 0.7 > μ2 at 22.6° (the
rough wall: it must reproduce ``rough_quadrature.json``); and μ_w = 0.1, 0.05, 0.02 at
22.6°, towards the side-wall limit ``h_max -> W (tanθ - μs)/μ_w`` (quad_matching's
docstring, "Coulomb wall"); ``NEAR_MU_S`` and ``NEAR_BOUNDARY`` (below).  An entry where
the construction has no solution is stored with ``status`` "failed", its message and no
numbers.

Each entry is computed at ``n_sub = 8``, ``pilot_tol = 1e-8`` (its ``err``: the
Richardson bound ``|S - S_16|``, absolute, in the scalar's unit) and again at
``(n_sub, pilot_tol) = (4, 1e-7)`` (quad_matching's defaults) and ``(8, 1e-7)``
(``convergence``: those runs' scalars, and ``max_rel_dev``, their largest relative
deviation from the entry): the self-convergence evidence for the 1e-9 claim.  Also stored:
the start regime ("a": the Bagnold line ends at the surface corner, δ_B = 0; "b": it
meets the wall condition at depth η_c first, δ_B < 0), ``mu_w_critical`` =
sqrt(μ2² - tan²θ) (Eq. 33: regime (a) iff μ_w >= it), δ_B, η_c, ``y_B = h_B η_B`` (the
depth at which the first matching line meets the wall), the depth of the kink where the
wall end changes from α_w < π/2 to the tangency (μs < μ_w < μ2), and the wall-clock time.

Run: ``python tests/make_coulomb_reference.py [--jobs N] [--only THETA,MU_W ...]``
(about 2-5 min per entry on one core of a loaded machine; ``--only`` recomputes the
named entries and keeps the others).
"""

import argparse
import json
import math
import multiprocessing
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import quad_matching as qm  # noqa: E402

PATH = os.path.join(HERE, "data", "coulomb_quadrature.json")
MU_S, MU_2, I0 = 0.38, 0.64, 0.28
HALF_WIDTH, DIAMETER, G = 0.05, 0.5e-3, 9.81
#: Next to μs (tan θ = 0.3889, 0.4877): the Bagnold line meets the wall condition within
#: η ~ 1e-7 of the surface (δ_B ~ -1e-10), where the lines with δ < 0 have a narrow window
#: E < 0 that the event sampling of a long step misses.
NEAR_MU_S = [(21.25, 0.5), (21.25, 0.4), (26.0, 0.4)]
#: Just inside start regime (b) (μ_w a little below sqrt(μ2² - tan²θ)): a start where the
#: root δ_B lies next to the edge where the lines stop ending on the wall, and two slopes
#: where no line from h_B ends on the wall where it holds (status "failed": no start).
NEAR_BOUNDARY = [(26.155, 0.4), (31.04, 0.2), (26.159, 0.4), (29.234, 0.3)]
ENTRIES = ([(th, mw) for th in (21.0, 22.6, 28.0) for mw in (0.5, 0.3, 0.2)]
           + [(22.6, 0.7)] + [(22.6, mw) for mw in (0.1, 0.05, 0.02)]
           + NEAR_MU_S + NEAR_BOUNDARY)
#: The table's settings (as rough_quadrature.json) and the convergence runs.
N_SUB, PILOT_TOL = 8, 1e-8
CHECKS = [(4, 1e-7), (8, 1e-7)]
SCALARS = ("h_max", "v_max", "q", "w_wall_surface", "h_wall")


def _run(theta, mu_w, n_sub, pilot_tol):
    return qm.rough(theta, half_width=HALF_WIDTH, diameter=DIAMETER, g=G, mu_s=MU_S,
                    mu_2=MU_2, I0=I0, n_sub=n_sub, pilot_tol=pilot_tol, mu_w=mu_w)


def entry(case):
    theta, mu_w = case
    t0 = time.time()
    out = {"theta_deg": theta, "mu_w": mu_w,
           "mu_w_critical": math.sqrt(MU_2**2 - math.tan(math.radians(theta)) ** 2)}
    try:
        r = _run(theta, mu_w, N_SUB, PILOT_TOL)
        checks = {f"n_sub={m},pilot_tol={p:g}": _run(theta, mu_w, m, p) for m, p in CHECKS}
    except ArithmeticError as exc:  # no line meets the wall, the march does not end...
        out.update(status="failed", message=str(exc), seconds=round(time.time() - t0, 1))
        return out
    out["status"] = "ok"
    out.update({k: float(r[k]) for k in SCALARS + ("h_bagnold",)})
    out["err"] = {k: float(r["err"][k]) for k in SCALARS}
    out["convergence"] = {name: {k: float(c[k]) for k in SCALARS} for name, c in checks.items()}
    out["max_rel_dev"] = {k: max(abs(c[k] / r[k] - 1.0) for c in checks.values())
                          for k in SCALARS}
    ctx = qm._CONTEXTS[(float(theta), HALF_WIDTH, DIAMETER, G, MU_S, MU_2, I0, qm.N_GL,
                        PILOT_TOL, float(mu_w))]
    h_B = float(r["h_bagnold"])
    out.update(
        regime=r["regime"], delta_B=float(r["delta_B"]), eta_c=float(r["eta_c"]),
        y_B=h_B * float(r["eta_B"]),
        kink_h=[HALF_WIDTH * math.exp(z) for z, _ in ctx.crossings],
        H_star=float(r["H_star"]), v_star=float(r["v_star"]), z_B=float(r["z_B"]),
        n_mesh=list(r["n_mesh"]), n_lines=int(r["n_lines"]),
        seconds=round(time.time() - t0, 1),
    )
    return out


def _load():
    with open(PATH) as fh:
        return json.load(fh)


def _write(done, args, load_start, t0):
    table = {"generator": "tests/make_coulomb_reference.py", "n_sub": N_SUB,
             "pilot_tol": PILOT_TOL, "law": {"mu_s": MU_S, "mu_2": MU_2, "I0": I0},
             "half_width": HALF_WIDTH, "diameter": DIAMETER, "g": G,
             "machine": {"cpus": os.cpu_count(), "jobs": args.jobs,
                         "load_start": load_start, "load_now": os.getloadavg()[0],
                         "wall_seconds": round(time.time() - t0, 1)},
             "entries": [done[c] for c in ENTRIES if c in done]}
    with open(PATH + ".tmp", "w") as fh:
        json.dump(table, fh, indent=1)
    os.replace(PATH + ".tmp", PATH)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1, help="processes (entries in parallel)")
    ap.add_argument("--only", nargs="*", default=None, metavar="THETA,MU_W")
    args = ap.parse_args(argv)
    cases, done = ENTRIES, {}
    if args.only:
        cases = [tuple(float(x) for x in s.split(",")) for s in args.only]
        done = {(e["theta_deg"], e["mu_w"]): e for e in _load()["entries"]}
    load_start, t0 = os.getloadavg()[0], time.time()
    # the table is rewritten after every entry (a long run may be cut short)
    if args.jobs > 1:
        with multiprocessing.Pool(args.jobs) as pool:
            for e in pool.imap_unordered(entry, cases, chunksize=1):
                done[(e["theta_deg"], e["mu_w"])] = e
                _write(done, args, load_start, t0)
    else:
        for c in cases:
            e = entry(c)
            done[(e["theta_deg"], e["mu_w"])] = e
            _write(done, args, load_start, t0)


if __name__ == "__main__":
    main()
