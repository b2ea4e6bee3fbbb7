"""Work-precision of the whole no-slip solution for one θ (issue 3 §9).

Methods, all at the same ``rtol`` and in the same run:

* ``kernel``: ``physics.characteristics.builtin_solve_noslip(tan θ, law.params, rtol)``,
  the compiled kernel alone (H* root + two-phase trace); the SI scalars are formed
  from its output outside the timed region, with the formulas of ``api.solve_channel``;
* ``api``: ``api.solve_channel(θ, wall="no-slip", rtol=rtol)``, the fast path
  through the Python API (validation, result object, 201-point profile);
* ``reference``: ``reference.solve_noslip(θ, rtol=rtol)``, the same algorithm on
  scipy (``solve_ivp`` with its default ``method="DOP853"``, ``brentq``);
* ``reference-RK45``: the same with ``method="RK45"``, the Runge–Kutta pair the
  compiled integrator implements (shown for a like-for-like order).

Error: the largest relative error of ``H_star``, ``h_bagnold``, ``v_max`` and ``q``
against the 30-digit mpmath computation ``tests/highprec.py`` (``noslip(θ)``).

Target (issue 3): the whole no-slip solution for one θ to 1e-10 relative in at most
1 ms warm, for the kernel and the API.

Run: ``PYTHONPATH=src python bench/bench_noslip.py``.  Writes
``bench/results/noslip.md``, ``noslip.json`` and ``noslip_work_precision.png``.
"""

from __future__ import annotations

import json
import math
import sys
import time

import _common as C

sys.path.insert(0, str(C.ROOT / "tests"))

THETAS = (22.6, 20.85, 32.5)
MAIN_THETA = 22.6
RTOLS = [10.0 ** -k for k in range(4, 13)]
SCALARS = ("H_star", "h_bagnold", "v_max", "q")
#: Target of issue 3 §9.
TARGET_ERR = 1e-10
TARGET_TIME = 1e-3
#: rtol of the profile line (the API default)
PROFILE_RTOL = 1e-10
# the API's defaults, used to form the SI scalars from the kernel output
HALF_WIDTH, DIAMETER, G = 0.05, 0.5e-3, 9.81
#: Each timing repeat lasts at least this long (shorter than the default 0.2 s: 108
#: timings must fit in ~3 minutes; the calls are 15 µs - 30 ms, so >= 3 calls a repeat).
MIN_REPEAT = 0.1

METHODS = ("kernel", "api", "reference", "reference-RK45")


def scalars_from_kernel(theta_deg, out, law):
    """SI scalars from ``builtin_solve_noslip``'s tuple, as ``api.solve_channel`` forms them."""
    st, H, Bm, xi_s, ell, area, nfev = out
    if st != 0:
        return {k: math.nan for k in SCALARS}
    h_b = HALF_WIDTH / xi_s
    Cc = law.I_ref / DIAMETER * math.sqrt(G * math.cos(math.radians(theta_deg)) / H)
    L = ell / xi_s
    q_paper = Cc * L * h_b**2.5 / 7.0
    return {"H_star": H, "h_bagnold": h_b, "v_max": 2.0 / 3.0 * Cc * h_b**1.5,
            "q": q_paper * 2.0 * area / (xi_s * L)}


def max_rel_err(vals, ref):
    worst, which = 0.0, ""
    for k in SCALARS:
        r = ref[k]
        e = abs(float((vals[k] - r) / r)) if math.isfinite(vals[k]) else math.inf
        if e > worst or which == "":
            worst, which = e, k
    return worst, which


def main():
    import highprec
    import mpmath as mp

    from granflow_fast import reference
    from granflow_fast.api import solve_channel
    from granflow_fast.physics import characteristics as ch
    from granflow_fast.reference.laws import Jop
    from granflow_fast.rheology import JopLaw

    info = C.machine_info()
    C.print_flush(C.machine_md(info))
    law = JopLaw()
    p = law.params
    ref_law = Jop()

    # compile / load from cache once, outside every timing
    t0 = time.perf_counter()
    ch.builtin_solve_noslip(math.tan(math.radians(22.6)), p, 1e-8)
    ch.builtin_H_star(math.tan(math.radians(22.6)), p)
    ch.builtin_trace_line(math.tan(math.radians(22.6)), 0.5, 65.0, 0.0, p, 1e-8, 0.5)
    solve_channel(22.6, wall="no-slip", rtol=1e-8)
    t_first = time.perf_counter() - t0
    C.print_flush(f"first calls (compile or cache load): {t_first:.2f} s")

    rows = []
    for theta in THETAS:
        t = time.perf_counter()
        hp = highprec.noslip(theta)
        ref = {k: hp[k] for k in SCALARS}
        C.print_flush(f"theta={theta}: highprec in {time.perf_counter() - t:.2f} s "
                      f"(H* = {mp.nstr(ref['H_star'], 17)})")
        tan_t = math.tan(math.radians(theta))
        for rtol in RTOLS:
            calls, outs = [], []
            for method in METHODS:
                if method == "kernel":
                    def fn(tan_t=tan_t, rtol=rtol):
                        return ch.builtin_solve_noslip(tan_t, p, rtol)
                    out = fn()
                    vals = scalars_from_kernel(theta, out, law)
                    nfev, status = int(out[6]), ("ok" if out[0] == 0 else f"st={out[0]}")
                    # the kernel scalars must be the API's (same formulas)
                    api = solve_channel(theta, wall="no-slip", rtol=rtol)
                    for k in SCALARS:
                        a = getattr(api, k)
                        assert abs(vals[k] - a) <= 1e-14 * abs(a), (k, vals[k], a)
                elif method == "api":
                    def fn(theta=theta, rtol=rtol):
                        return solve_channel(theta, wall="no-slip", rtol=rtol)
                    out = fn()
                    vals = {k: getattr(out, k) for k in SCALARS}
                    nfev, status = out.nfev, out.status
                else:
                    m = "DOP853" if method == "reference" else "RK45"

                    def fn(theta=theta, rtol=rtol, m=m):
                        return reference.solve_noslip(theta, rtol=rtol, method=m)
                    out = fn()
                    vals = {k: out[k] for k in SCALARS}
                    nfev, status = int(out.nfev), out.status
                calls.append(fn)
                outs.append((nfev, status, *max_rel_err(vals, ref)))
            timings = C.timeit_group(calls, min_repeat=MIN_REPEAT)
            for method, (nfev, status, err, which), (t_min, t_med, n_in, n_rep) in zip(
                    METHODS, outs, timings):
                rows.append(dict(theta=theta, rtol=rtol, method=method, nfev=nfev,
                                 status=status, err=err, worst=which, t_min=t_min,
                                 t_median=t_med, n_inner=n_in, repeats=n_rep))
                C.print_flush(f"  {theta:6.2f} {rtol:7.0e} {method:15s} nfev={nfev:5d} "
                              f"err={err:.2e} ({which}) t_min={C.fmt_time(t_min)} "
                              f"t_med={C.fmt_time(t_med)}")

    # profile: where the time of one kernel solve goes
    prof = []
    for theta in THETAS:
        tan_t = math.tan(math.radians(theta))
        H, st = ch.builtin_H_star(tan_t, p)
        th_rad = math.radians(theta)
        parts = {
            "builtin_H_star": lambda: ch.builtin_H_star(tan_t, p),
            "builtin_trace_line": lambda: ch.builtin_trace_line(tan_t, 0.5, H, 0.0, p,
                                                                PROFILE_RTOL, 0.5),
            "builtin_solve_noslip": lambda: ch.builtin_solve_noslip(tan_t, p, PROFILE_RTOL),
            "api.solve_channel": lambda: solve_channel(theta, wall="no-slip",
                                                       rtol=PROFILE_RTOL),
            "reference.H_star": lambda: reference.H_star(th_rad, ref_law),
            "reference.bagnold_line": lambda: reference.bagnold_line(
                th_rad, ref_law, rtol=PROFILE_RTOL, H=H),
        }
        res = {name: t[:2] for name, t in zip(
            parts, C.timeit_group(list(parts.values()), min_repeat=MIN_REPEAT))}
        nfev_trace = int(ch.builtin_trace_line(tan_t, 0.5, H, 0.0, p, PROFILE_RTOL, 0.5)[6])
        prof.append(dict(theta=theta, nfev_trace=nfev_trace,
                         **{k: v[0] for k, v in res.items()},
                         **{k + "_median": v[1] for k, v in res.items()}))
        C.print_flush(f"profile {theta}: " + ", ".join(
            f"{k} {C.fmt_time(v[0])}" for k, v in res.items()))

    md = report(rows, prof, info, t_first)
    (C.RESULTS / "noslip.md").write_text(md)
    (C.RESULTS / "noslip.json").write_text(json.dumps(
        dict(machine=info, rows=rows, profile=prof), indent=1))
    plot(rows)
    C.print_flush(md)


def _ref_time_at_error(rows, theta, err, method="reference"):
    pts = [(r["err"], r["t_min"]) for r in rows
           if r["theta"] == theta and r["method"] == method]
    return C.interp_loglog(err, [e for e, _ in pts], [t for _, t in pts])


def report(rows, prof, info, t_first):
    out = ["## No-slip solution for one θ (`bench/bench_noslip.py`)", "",
           C.machine_md(info), "",
           "Error = max relative error of H*, h_bagnold, v_max, q against `tests/highprec.py` "
           "(30 digits). Times per solve (the methods of one row group timed with interleaved "
           "repeats), min and median over "
           f"{C.REPEATS} repeats of ≥ {MIN_REPEAT} s each after a warm-up. "
           "`kernel` = `builtin_solve_noslip` (compiled, no SI conversion); `api` = "
           "`solve_channel(θ, wall='no-slip')`; `reference` = `reference.solve_noslip` "
           "(scipy, DOP853); `reference-RK45` = the same with `method='RK45'`. "
           "\"ref/this\" = reference (DOP853) t_min / this t_min at the same rtol; "
           "\"ref/this @ err\" = reference time interpolated (log-log) at this method's error "
           "(`*` = extrapolated beyond the reference's error range).",
           f"First calls in this process (numba compile or cache load): {t_first:.2f} s.", ""]
    for theta in THETAS:
        out += [f"### θ = {theta}°", ""]
        table = []
        for r in rows:
            if r["theta"] != theta:
                continue
            ref_same = next(x for x in rows if x["theta"] == theta and x["rtol"] == r["rtol"]
                            and x["method"] == "reference")
            ratio = ref_same["t_min"] / r["t_min"]
            t_eq, extrap = _ref_time_at_error(rows, theta, r["err"])
            ratio_eq = t_eq / r["t_min"]
            table.append([f"{r['rtol']:.0e}", r["method"], r["nfev"], C.fmt_err(r["err"]),
                          r["worst"], C.fmt_time(r["t_min"]), C.fmt_time(r["t_median"]),
                          C.fmt_ratio(ratio),
                          C.fmt_ratio(ratio_eq) + ("*" if extrap else "")])
        out += [C.md_table(["rtol", "method", "nfev", "max rel err", "worst", "t_min",
                            "t_median", "ref/this", "ref/this @ err"], table), ""]

    # target
    out += ["### Target: error ≤ 1e-10 in ≤ 1 ms warm (kernel and API)", ""]
    trows = []
    for theta in THETAS:
        for method in METHODS:
            ok = [r for r in rows if r["theta"] == theta and r["method"] == method
                  and r["err"] <= TARGET_ERR]
            if not ok:
                trows.append([f"{theta}°", method, "never", "–", "–", "–", "–"])
                continue
            best = min(ok, key=lambda r: r["t_min"])
            loosest = max(ok, key=lambda r: r["rtol"])
            pf = ("PASS" if best["t_min"] <= TARGET_TIME else "FAIL") if method in (
                "kernel", "api") else "(reference)"
            trows.append([f"{theta}°", method, f"{loosest['rtol']:.0e}",
                          C.fmt_err(best["err"]) + f" @ {best['rtol']:.0e}",
                          C.fmt_time(best["t_min"]), C.fmt_time(best["t_median"]), pf])
    out += [C.md_table(["θ", "method", "loosest rtol with err ≤ 1e-10", "fastest such: err",
                        "t_min", "t_median", "≤ 1 ms"], trows), ""]
    dflt = [r for r in rows if r["rtol"] == 1e-10 and r["method"] in ("kernel", "api")]
    out += ["At the API default rtol = 1e-10: " + "; ".join(
        f"{r['theta']}° {r['method']} err {C.fmt_err(r['err'])}, {C.fmt_time(r['t_min'])}"
        for r in dflt) + ".", ""]

    # profile
    out += [f"### Where the time goes (rtol = {PROFILE_RTOL:.0e}, t_min, median in brackets)", ""]
    names = ["builtin_H_star", "builtin_trace_line", "builtin_solve_noslip",
             "api.solve_channel", "reference.H_star", "reference.bagnold_line"]
    prow = []
    for pr in prof:
        frac = pr["builtin_H_star"] / pr["builtin_solve_noslip"]
        prow.append([f"{pr['theta']}°"] + [
            f"{C.fmt_time(pr[n])} ({C.fmt_time(pr[n + '_median'])})" for n in names]
            + [f"{100 * frac:.0f} %", pr["nfev_trace"]])
    out += [C.md_table(["θ", "H* root (kernel)", "trace (kernel)", "solve_noslip (kernel)",
                        "solve_channel (API)", "H* (scipy brentq)", "trace (scipy DOP853)",
                        "H* share of kernel", "trace nfev"], prow), ""]
    return "\n".join(out)


def plot(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"kernel": "o-", "api": "s-", "reference": "^--", "reference-RK45": "v:"}
    fig, axes = plt.subplots(1, len(THETAS), figsize=(5 * len(THETAS), 4.3), squeeze=False)
    for ax, theta in zip(axes[0], THETAS):
        for method in METHODS:
            pts = [(r["t_min"], r["err"]) for r in rows
                   if r["theta"] == theta and r["method"] == method]
            ax.loglog([t for t, _ in pts], [max(e, 1e-17) for _, e in pts], styles[method],
                      label=method, ms=4)
        ax.axhline(TARGET_ERR, color="grey", lw=0.6)
        ax.axvline(TARGET_TIME, color="grey", lw=0.6)
        ax.set_title(f"no-slip solution, θ = {theta}°")
        ax.set_xlabel("time per solve [s] (min of repeats)")
        ax.set_ylabel("max rel. error (H*, h_B, v_max, q)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(C.RESULTS / "noslip_work_precision.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
