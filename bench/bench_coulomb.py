"""A Coulomb-wall solve against a rough one at the same slope (issue 14: at most 1.2x).

What a user calls, with the default options: ``solve_channel(θ)`` (rough) against
``solve_channel(θ, wall="coulomb", mu_w=μ_w)``, profiles on, repeats interleaved
(``_common.timeit_group``), at three slopes and μ_w in {0.5, 0.4, 0.3, 0.2} (0.5 and 0.4 lie between μs and μ2: the
lines' wall ends switch to the tangency along the march; 0.3 and 0.2 are below μs).  The work (line traces, nfev) is
reported beside the times: the ratio of the times follows the ratio of the traces.

Also the inverse solve ``solve_for_flux(Q)`` at the Q of a forward rough solve (its number of
forward solves and its time).

Run: ``PYTHONPATH=src python bench/bench_coulomb.py [--repeats N]`` (default
``_common.REPEATS``; the calls take 13-30 ms, so the minima of 5 repeats move by about 10 %
between runs, and a ratio near 1.2 needs more).  Writes ``bench/results/coulomb.md`` and
``coulomb.json``.
"""

from __future__ import annotations

import argparse
import json

import _common as C

import granflow_fast as gf  # noqa: E402

THETAS = (21.0, 22.6, 28.0)
MU_W = (0.5, 0.4, 0.3, 0.2)
TARGET = 1.2


def main(repeats=C.REPEATS):
    info = C.machine_info()
    rows, raw = [], []
    for theta in THETAS:
        fns = [lambda: gf.solve_channel(theta)]
        fns += [lambda m=m: gf.solve_channel(theta, wall="coulomb", mu_w=m) for m in MU_W]
        results = [fn() for fn in fns]
        times = C.timeit_group(fns, repeats=repeats)
        t_rough = times[0][0]
        for (label, r), t in zip([("rough", results[0])]
                                 + [(f"coulomb {m:g}", x) for m, x in zip(MU_W, results[1:])],
                                 times):
            ratio = t[0] / t_rough
            rows.append([f"{theta:g}", label, r.status, f"{r.h_max_over_a:.6g}",
                         C.fmt_time(t[0]), C.fmt_time(t[1]), C.fmt_ratio(ratio), r.n_traces,
                         r.nfev, "–" if label == "rough" else
                         ("met" if ratio <= TARGET else "missed")])
            raw.append({"theta_deg": theta, "wall": label, "status": r.status,
                        "h_max_over_a": r.h_max_over_a, "t_min": t[0], "t_median": t[1],
                        "ratio_to_rough": ratio, "n_traces": r.n_traces, "nfev": r.nfev})
            C.print_flush(f"{theta} {label}: {C.fmt_time(t[0])} ({ratio:.2f}x rough)")
    inv_rows = []
    for theta in (21.0, 28.0):
        Q = gf.solve_channel(theta).Q
        calls = []
        orig = gf.api.solve_channel

        def counted(*a, **k):
            calls.append(1)
            return orig(*a, **k)

        gf.api.solve_channel = counted
        try:
            r = gf.solve_for_flux(Q)
        finally:
            gf.api.solve_channel = orig
        t = C.timeit(lambda: gf.solve_for_flux(Q), repeats=3)
        inv_rows.append([f"{theta:g}", f"{Q:.6g}", f"{r.theta_deg:.12g}",
                         f"{abs(r.theta_deg - theta) / theta:.1e}", len(calls),
                         C.fmt_time(t[0])])
        raw.append({"inverse_theta_deg": theta, "Q": Q, "found": r.theta_deg,
                    "forward_solves": len(calls), "t_min": t[0]})
    md = "\n\n".join([
        "# Coulomb side walls against the rough wall (`bench/bench_coulomb.py`)",
        C.machine_md(info),
        f"Default calls (profiles on, default rtol), minimum and median over {repeats} "
        f"interleaved repeats.  Target (issue 14): a Coulomb solve at most {TARGET}x a rough one at the "
        "same slope.",
        C.md_table(["θ°", "wall", "status", "h_max/a", "t_min", "t_median", "÷ rough",
                    "traces", "nfev", "target"], rows),
        "Inverse solve `solve_for_flux(Q)` (rough wall) at the Q of a forward solve: the "
        "slope found, its relative error, the forward solves it made and its time.",
        C.md_table(["θ°", "Q [m³/s]", "θ found", "rel. error", "forward solves", "t_min"],
                   inv_rows),
    ]) + "\n"
    (C.RESULTS / "coulomb.md").write_text(md, encoding="utf-8")
    (C.RESULTS / "coulomb.json").write_text(json.dumps({"machine": info, "rows": raw},
                                                       indent=1), encoding="utf-8")
    print(md)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=C.REPEATS)
    main(ap.parse_args().repeats)
