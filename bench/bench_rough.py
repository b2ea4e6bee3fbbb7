"""Work-precision of the whole rough-wall solution for one θ (issue 4 §6).

Methods, at the same ``rtol`` (the outer tolerance; lines are traced at rtol/100) and in the
same run:

* ``kernel``: ``physics.matching.builtin_solve_rough(tan θ, law.params, rtol, False)``, the
  nested compiled shooting alone (Bagnold fixed point, inner wall-tangency shootings, outer
  march to h_max); the SI scalars are formed outside the timed region as in ``api``;
* ``api``: ``api.solve_channel(θ, rtol=rtol, profiles=False)``, through the Python API
  (it also solves the no-slip Bagnold zone for the Bagnold scalars);
* ``reference``: ``reference.matching.solve_rough(θ, rtol=rtol)``, the same algorithm on scipy
  (``solve_ivp`` traces, ``brentq`` shooting, ``solve_ivp`` march).

Error: the largest relative error of ``h_max``, ``v_max``, ``q`` and ``w_wall_surface`` against
the independent quadrature computation ``tests/quad_matching.py`` (no ODE for the lines).

Breakdown at the default tolerance: outer steps, shootings (outer right-hand-side calls),
traces per shooting and the share of the time spent in the line traces (number of traces
× the measured time of one trace).

Target (issue 4): at most 50 ms warm on one core at the default accuracy.

Run: ``PYTHONPATH=src python bench/bench_rough.py``.  Writes ``bench/results/rough.md``,
``rough.json`` and ``rough_work_precision.png``.
"""

from __future__ import annotations

import json
import math
import sys

import _common as C

sys.path.insert(0, str(C.ROOT / "tests"))

THETAS = (22.6, 28.0, 32.0)
MAIN_THETA = 22.6
RTOLS = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
REF_RTOLS = [1e-5, 1e-6, 1e-7]
SCALARS = ("h_max", "v_max", "q", "w_wall_surface")
TARGET_TIME = 50e-3
HALF_WIDTH, DIAMETER, G = 0.05, 0.5e-3, 9.81
MIN_REPEAT = 0.2


def scalars_from_kernel(theta_deg, out, law):
    """SI scalars from ``builtin_solve_rough``'s tuple, as ``api._solve_rough`` forms them."""
    st, v0, z_B, xi_s, a_B, z_max, W_max, Q_max = out[:8]
    if st != 0:
        return {k: math.nan for k in SCALARS}
    a = HALF_WIDTH
    C0 = law.I_ref / DIAMETER * math.sqrt(G * math.cos(math.radians(theta_deg)))
    h_b = a * math.exp(z_B)
    w_wall = C0 * a**1.5 * W_max
    return {"h_max": a * math.exp(z_max), "w_wall_surface": w_wall,
            "v_max": w_wall + C0 * v0 * 2.0 / 3.0 * h_b**1.5,
            "q": C0 * a**2.5 * (2.0 / 7.0 * a_B * v0 * math.exp(3.5 * z_B) + Q_max)}


def max_rel_err(vals, ref):
    worst = 0.0
    for k in SCALARS:
        e = abs(vals[k] / ref[k] - 1.0) if math.isfinite(vals[k]) else math.inf
        worst = max(worst, e)
    return worst


def main():
    import numpy as np
    import quad_matching

    from granflow_fast import api
    from granflow_fast.physics import matching as mz
    from granflow_fast.rheology import JopLaw

    try:
        from granflow_fast.reference import matching as refm
    except ImportError:
        refm = None
    law = JopLaw()
    p = law.params
    info = C.machine_info()
    rows, data = [], []
    for theta in THETAS:
        t = math.tan(math.radians(theta))
        ref = {k: float(v) for k, v in quad_matching.rough(theta).items() if k in SCALARS}
        for rtol in RTOLS:
            out = mz.builtin_solve_rough(t, p, rtol, False)
            vals = scalars_from_kernel(theta, out, law)
            err_k = max_rel_err(vals, ref)
            fns = [lambda: mz.builtin_solve_rough(t, p, rtol, False),
                   lambda: api.solve_channel(theta, rtol=rtol, profiles=False)]
            names = ["kernel", "api"]
            use_ref = refm is not None and rtol in REF_RTOLS and theta == MAIN_THETA
            if use_ref:
                fns.append(lambda: refm.solve_rough(theta, rtol=rtol))
                names.append("reference")
            times = C.timeit_group(fns, min_repeat=MIN_REPEAT)
            r_api = api.solve_channel(theta, rtol=rtol, profiles=False)
            errs = [err_k, max_rel_err({k: getattr(r_api, k) for k in SCALARS}, ref)]
            if use_ref:
                rr = refm.solve_rough(theta, rtol=rtol)
                errs.append(max_rel_err({k: float(rr[k]) for k in SCALARS}, ref))
            t_kernel = times[0][0]
            for name, (tmin, tmed, _, _), err in zip(names, times, errs):
                rows.append([f"{theta:g}", f"{rtol:.0e}", name, C.fmt_err(err), C.fmt_time(tmin),
                             C.fmt_time(tmed), C.fmt_ratio(tmin / t_kernel)])
                data.append({"theta": theta, "rtol": rtol, "method": name, "err": err,
                             "t_min": tmin, "t_median": tmed, "n_outer": int(out[8]),
                             "nfev": int(out[9]), "n_shoot": int(out[10])})
            C.print_flush(rows[-1])
    # breakdown at the default tolerance, main θ
    t = math.tan(math.radians(MAIN_THETA))
    rtol = api.DEFAULT_RTOL_ROUGH
    out = mz.builtin_solve_rough(t, p, rtol, False)
    n_outer, nfev, n_shoot = int(out[8]), int(out[9]), int(out[10])
    (t_tot, _, _, _), = C.timeit_group([lambda: mz.builtin_solve_rough(t, p, rtol, False)])
    # one representative trace: a line of the matching zone halfway down
    v_mid = 0.5 * out[1]
    z_mid = 0.5 * (out[2] + out[5])
    delta = np.empty(1)
    eta = np.empty(1)
    mz.builtin_shoot_many(t, p, rtol * mz.INNER_RTOL_FACTOR, np.array([v_mid]), np.array([z_mid]),
                          delta, eta, np.empty(1, np.int64))
    st, xi, et, area, nfev_trace = mz.builtin_xi_t(float(delta[0]), v_mid, t, p,
                                                   rtol * mz.INNER_RTOL_FACTOR)
    (t_trace, _, _, _), = C.timeit_group(
        [lambda: mz.builtin_xi_t(float(delta[0]), v_mid, t, p, rtol * mz.INNER_RTOL_FACTOR)])
    n_traces = nfev / max(nfev_trace, 1)
    breakdown = [
        ["outer steps (accepted)", f"{n_outer}"],
        ["shootings (outer RHS calls)", f"{n_shoot} ({n_shoot / max(n_outer, 1):.1f} per step)"],
        ["line traces (≈ nfev / nfev per trace)", f"{n_traces:.0f} ({n_traces / n_shoot:.1f} per shooting)"],
        ["RHS evaluations, all traces", f"{nfev}"],
        ["time of one trace (mid matching zone)", C.fmt_time(t_trace) + f" ({int(nfev_trace)} RHS)"],
        ["total time", C.fmt_time(t_tot)],
        ["total time / RHS evaluations (all trace work: step, events, shooting)",
         C.fmt_time(t_tot / nfev)],
        ["target ≤ 50 ms", "pass" if t_tot <= TARGET_TIME else "FAIL"],
    ]
    md = ["## Rough wall: whole solution for one θ (`bench/bench_rough.py`)", "",
          "Error = largest relative error of h_max, v_max, q, w_wall_surface against the "
          "independent quadrature computation (`tests/quad_matching.py`). Times per solve "
          "(min and median of repeats). Ratio = time / kernel time at the same rtol.", "",
          C.machine_md(info), "",
          C.md_table(["θ°", "rtol", "method", "max rel err", "t_min", "t_median", "÷ kernel"], rows),
          "", f"### Breakdown at the default rtol = {rtol:g}, θ = {MAIN_THETA}°", "",
          C.md_table(["what", "value"], breakdown), ""]
    (C.RESULTS / "rough.md").write_text("\n".join(md))
    (C.RESULTS / "rough.json").write_text(json.dumps({"machine": info, "rows": data}, indent=1))
    _plot(data)
    C.print_flush("\n".join(md))


def _plot(data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for method, style in (("kernel", "o-"), ("api", "s--"), ("reference", "^-")):
        pts = sorted((d["t_min"], d["err"]) for d in data
                     if d["method"] == method and d["theta"] == MAIN_THETA)
        if pts:
            ax.loglog([p[0] for p in pts], [max(p[1], 1e-16) for p in pts], style, label=method)
    ax.set_xlabel("time per solve [s]")
    ax.set_ylabel("max relative error (h_max, v_max, q, w_wall)")
    ax.set_title(f"rough wall, θ = {MAIN_THETA}°")
    ax.legend()
    fig.tight_layout()
    fig.savefig(C.RESULTS / "rough_work_precision.png", dpi=120)


if __name__ == "__main__":
    main()
