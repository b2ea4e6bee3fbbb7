"""High-resolution phase diagrams (de Ryck et al., Eq. 30, Fig. 4; Sect. 4.2.2).

* :func:`phase_map`: the (θ, ψ) map of ``dψ/d ln h = B*(H) - 1/2`` at ``H = e^{-2ψ}``,
  with the no-solution region ``B* > B_max`` (corrected Eqs. 25, 28), the fixed-point
  curve ``ψ*(θ) = -ln(H*)/2`` and, per pixel, one trace of the B* characteristic giving
  where it reaches the surface, ``ξ_s = X_s/H``.
* :func:`matching_field`: at fixed θ, the (ln h/a, ψ) direction field of the rough-wall
  matching ODE ``dψ/d ln h = β/v - 1/2`` (``v = e^ψ``; β from one wall-tangency shooting
  per pixel), with the solution of :func:`~granflow_fast.solve_channel` drawn over it.

Both run in the compiled, parallel kernels of :mod:`granflow_fast.physics.phasemap`
(numbers independent of the thread count).  :func:`save_map` / :func:`load_map` write
and read ``.npz`` files; :func:`plot_phase_map` and :func:`plot_matching_field` draw them.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from . import api
from ._parallel import numba_threads
from ._validate import check_number, check_rtol
from .physics import characteristics as ch
from .physics import phasemap as kp
from .rheology import CustomLaw

#: Pixel code -> name (the ``code`` array of a (θ, ψ) map).
PIXEL = {kp.REACHED: "reached_surface", kp.NO_SOLUTION: "no_solution",
         kp.TRACE_FAILED: "trace_failed", kp.TANGENT: "tangent", kp.NOT_FINITE: "not_finite",
         kp.NOT_TRACED: "not_traced"}
#: Pixel codes of :func:`matching_field` (``code``).
FIELD = {kp.FIELD_OK: "ok", kp.FIELD_NO_TANGENCY: "no_tangency",
         kp.FIELD_SHOOT_FAILED: "shoot_failed"}

#: Tolerance of the per-pixel B* traces.  ξ_s is then within ~1e-6 relative of a trace at
#: 1e-10 (tests/test_phasemap.py), and 1024 x 1024 pixels take ~4 s on two cores
#: (bench/results/phasemap.md).
DEFAULT_TRACE_RTOL = 1e-6
#: Tolerance of the per-pixel wall-tangency shootings of the matching field (the rough-wall
#: solve uses 1e-9 for its inner shootings at its default tolerance).
DEFAULT_SHOOT_RTOL = 1e-8
#: Default resolutions.
DEFAULT_RES = 256
DEFAULT_FIELD_RES = 48
#: Default ψ range of the (θ, ψ) map: ψ* at these fractions of the θ range, widened by
#: PSI_MARGIN (ψ* runs from -inf at tanθ = μs to +inf at tanθ = μ2).
PSI_FRACTIONS = (0.1, 0.9)
PSI_MARGIN = 1.0


def _law(law):
    law = api._resolve_law(law)
    if isinstance(law, CustomLaw):
        raise ValueError("phase maps use the compiled built-in laws (JopLaw, LinearLaw)")
    return law


def _threads(threads):
    from .sweep import _threads as t

    return t(threads)


def pixel_centres(lo, hi, n):
    """``n`` pixel centres covering ``[lo, hi]`` (the ends themselves are excluded)."""
    return lo + (np.arange(n) + 0.5) * ((hi - lo) / n)


def _res(res):
    if isinstance(res, (tuple, list)):
        if len(res) != 2:
            raise ValueError("res must be an integer or a pair (n_theta, n_psi)")
        n1, n2 = res
    else:
        n1 = n2 = res
    out = []
    for n in (n1, n2):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 16384:
            raise ValueError(f"res must be between 1 and 16384, got {n!r}")
        out.append(int(n))
    return tuple(out)


def _range(name, r, lo=None, hi=None):
    if r is None:
        return None
    try:
        a, b = r
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high)") from None
    a = check_number(name, a, lo=lo, hi=hi)
    b = check_number(name, b, lo=lo, hi=hi)
    if not a < b:
        raise ValueError(f"{name} must have low < high, got ({a!r}, {b!r})")
    return a, b


def _values(name, x, lo=None, hi=None):
    a = np.ascontiguousarray(np.atleast_1d(np.asarray(x, dtype=float)))
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array")
    for v in a:
        check_number(name, v, lo=lo, hi=hi)
    return a


def default_theta_range(law=None):
    """The open slope range of steady flow, ``(atan μs, atan μ2)`` in degrees."""
    lo, hi = _law(law).tan_range
    top = math.degrees(math.atan(hi)) if math.isfinite(hi) else 89.0
    return math.degrees(math.atan(lo)), top


def psi_star(theta_deg, law=None):
    """The fixed point ψ*(θ) = -ln(H*)/2 (Eqs. 28, 30); NaN outside the law's range."""
    law = _law(law)
    t = math.tan(math.radians(theta_deg))
    H, st = ch.builtin_H_star(t, law.params)
    return -0.5 * math.log(H) if st == ch.OK else math.nan


def default_psi_range(theta_range, law=None):
    """ψ* at 10 % and 90 % of the θ range, widened by 1 on each side."""
    lo, hi = theta_range
    ps = [psi_star(lo + f * (hi - lo), law) for f in PSI_FRACTIONS]
    ps = [p for p in ps if math.isfinite(p)]
    if not ps:
        return -4.0, 4.0
    return min(ps) - PSI_MARGIN, max(ps) + PSI_MARGIN


def phase_map(theta_range=None, psi_range=None, res=DEFAULT_RES, *, theta_deg=None, psi=None,
              law=None, trace=True, trace_rtol=DEFAULT_TRACE_RTOL, threads=None):
    """The (θ, ψ) phase map of Eq. 30 with one B*-line trace per pixel.

    Parameters
    ----------
    theta_range : (float, float), optional
        Slopes [deg]; default the open range ``(atan μs, atan μ2)``.  The map's columns are
        the ``n_theta`` pixel centres of this range.
    psi_range : (float, float), optional
        ψ range; default :func:`default_psi_range` (around the ψ* curve).
    res : int or (int, int)
        Pixels ``n_theta`` × ``n_psi``.
    theta_deg, psi : array_like, optional
        Explicit axes instead of ranges.
    law : JopLaw or LinearLaw, optional
    trace : bool
        Trace the B* line of each pixel (``xi_s``); without, only B*, B_max and ψ*.
    trace_rtol : float
        Tolerance of the traces (default 1e-6).
    threads : int, optional
        Threads (default NUMBA_NUM_THREADS); restored afterwards.

    Returns
    -------
    dict
        ``theta_deg`` (n_theta,), ``psi`` (n_psi,), arrays of shape (n_theta, n_psi):
        ``dpsi_dlnh`` = B* - 1/2, ``B_star``, ``B_max``, ``no_solution`` (B* >= B_max),
        ``xi_s`` = X_s/H (NaN where not traced), ``code`` (:data:`PIXEL`), ``nfev``; and
        ``psi_star`` (n_theta,), the fixed-point curve; ``law_params``, ``trace_rtol``,
        ``threads``, ``seconds`` (wall time of the kernel), ``kind`` = "theta_psi".
    """
    law = _law(law)
    n_t, n_p = _res(res)
    if theta_deg is None:
        tr = _range("theta_range", theta_range, lo=0.0, hi=90.0) or default_theta_range(law)
        theta_deg = pixel_centres(tr[0], tr[1], n_t)
    else:
        if theta_range is not None:
            raise ValueError("give theta_range or theta_deg, not both")
        theta_deg = _values("theta_deg", theta_deg, lo=0.0, hi=90.0)
        tr = (float(theta_deg.min()), float(theta_deg.max()))
    if psi is None:
        pr = _range("psi_range", psi_range) or default_psi_range(tr, law)
        psi = pixel_centres(pr[0], pr[1], n_p)
    else:
        if psi_range is not None:
            raise ValueError("give psi_range or psi, not both")
        psi = _values("psi", psi)
    trace_rtol = check_rtol(trace_rtol, lo=1e-12, hi=1e-3)
    threads = _threads(threads)
    tans = np.tan(np.radians(theta_deg))
    shape = (theta_deg.size, psi.size)
    out = {k: np.empty(shape) for k in ("dpsi_dlnh", "B_star", "B_max", "xi_s")}
    code = np.empty(shape, dtype=np.int64)
    nfev = np.empty(shape, dtype=np.int64)
    ps = np.empty(theta_deg.size)
    a_tr = kp.TRACE_LINE.address()
    a_h = kp.H_STAR.address()
    p = np.ascontiguousarray(law.params, dtype=float)
    with numba_threads(threads):
        t0 = time.perf_counter()
        kp.theta_psi_map(a_tr, a_h, tans, psi, p, trace_rtol, bool(trace), out["dpsi_dlnh"],
                         out["B_star"], out["B_max"], out["xi_s"], code, nfev, ps, threads)
        seconds = time.perf_counter() - t0
    return {"kind": "theta_psi", "theta_deg": theta_deg, "psi": psi, **out,
            "no_solution": ~(out["B_star"] < out["B_max"]) & np.isfinite(out["B_star"])
            & np.isfinite(out["B_max"]),
            "code": code.astype(np.int8), "nfev": nfev, "psi_star": ps,
            "law_params": p.copy(), "law": repr(law), "trace_rtol": trace_rtol,
            "traced": bool(trace), "threads": threads, "seconds": seconds}


def matching_field(theta_deg, z_range=None, psi_range=None, res=DEFAULT_FIELD_RES, *, z=None,
                   psi=None, law=None, wall="rough", mu_w=None, rtol=DEFAULT_SHOOT_RTOL,
                   threads=None, solution=True):
    """Direction field of the matching ODE at fixed θ (Sect. 4.2.2), rough or Coulomb wall.

    .. math::  \\frac{dψ}{d\\ln h} = \\frac{β(ψ, h)}{v} - \\frac12,\\qquad v = e^ψ,

    with β = β*(v) - δ from one shooting per pixel (the iso-line from the axis depth h that
    is tangent to the wall at x = a, or for a Coulomb wall meets it at α_w =
    arcsin(min(μ_w/μ, 1)); docs/paper-notes.md §10), at ``z = ln(h/a)``.

    Parameters
    ----------
    theta_deg : float
    z_range, psi_range : (float, float), optional
        ``ln(h/a)`` and ψ ranges; default around the rough-wall solution (from the Bagnold
        depth z_B - 0.6 to z_max + 0.3, and ψ* - 3 to ψ* + 1).
    res : int or (int, int)
        Pixels ``n_z`` × ``n_psi`` (pixel centres of the ranges).
    z, psi : array_like, optional
        Explicit axes.
    wall : {"rough", "coulomb"}
        The side wall; ``"coulomb"`` needs ``mu_w`` (as :func:`~granflow_fast.solve_channel`).
    mu_w : float, optional
        The Coulomb wall's friction coefficient.
    rtol : float
        Tolerance of the shootings (default 1e-8).
    solution : bool
        Also solve the channel (``solve_channel`` with this wall) for the solution curve.

    Returns
    -------
    dict
        ``z`` (n_z,), ``psi`` (n_psi,), ``dpsi_dlnh`` and ``delta`` (n_z, n_psi; NaN where
        no iso-line from that depth is tangent to the wall, or the shooting failed),
        ``code`` (n_z, n_psi, int8, :data:`FIELD`: which of the two, 0 where finite),
        ``psi_star``, and with ``solution``: ``solution_z``, ``solution_psi`` (the axis
        profile ψ(ln h/a)), ``z_bagnold``, ``z_max``; ``kind`` = "matching", ``wall``,
        ``mu_w`` (inf for the rough wall).
    """
    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    if wall not in ("rough", "coulomb"):
        raise ValueError(f"the matching field is for wall='rough' or 'coulomb', got {wall!r}")
    mu_w_k = api._wall_friction(wall, mu_w)
    law = _law(law)
    n_z, n_p = _res(res)
    rtol = check_rtol(rtol, lo=1e-12, hi=1e-3)
    threads = _threads(threads)
    ps = psi_star(theta_deg, law)
    sol = None
    if solution or z is None or psi is None:
        r = api.solve_channel(theta_deg, law=law, wall=wall, mu_w=mu_w, profiles=True)
        if not r.success:
            raise ValueError(f"no {wall}-wall solution at theta = {theta_deg:g} deg: {r.message}")
        sol = r
    if z is None:
        zr = _range("z_range", z_range) or (math.log(sol.h_bagnold_over_a) - 0.6,
                                             math.log(sol.h_max_over_a) + 0.3)
        z = pixel_centres(zr[0], zr[1], n_z)
    else:
        z = _values("z", z)
    if psi is None:
        pr = _range("psi_range", psi_range) or (ps - 3.0, ps + 1.0)
        psi = pixel_centres(pr[0], pr[1], n_p)
    else:
        psi = _values("psi", psi)
    t = math.tan(math.radians(theta_deg))
    dpsi = np.empty((z.size, psi.size))
    delta = np.empty_like(dpsi)
    code = np.empty(dpsi.shape, dtype=np.int64)
    a_s = kp.SHOOT_MANY.address()
    p = np.ascontiguousarray(law.params, dtype=float)
    with numba_threads(threads):
        t0 = time.perf_counter()
        kp.matching_field(a_s, t, p, rtol, mu_w_k, z, psi, dpsi, delta, code, threads)
        seconds = time.perf_counter() - t0
    res_ = {"kind": "matching", "theta_deg": theta_deg, "wall": wall, "mu_w": mu_w_k,
            "z": z, "psi": psi, "dpsi_dlnh": dpsi,
            "delta": delta, "code": code.astype(np.int8), "psi_star": ps, "law_params": p.copy(), "law": repr(law),
            "rtol": rtol, "threads": threads, "seconds": seconds}
    if solution:
        h = sol.profile_h / sol.half_width
        keep = (h > 0) & np.isfinite(sol.profile_psi)
        res_.update(solution_z=np.log(h[keep]), solution_psi=sol.profile_psi[keep],
                    z_bagnold=math.log(sol.h_bagnold_over_a), z_max=math.log(sol.h_max_over_a))
    return res_


# ----------------------------------------------------------------------- files


def save_map(m, path):
    """Write a map (either kind) to ``path`` as ``.npz``, atomically (temporary file, rename)."""
    path = os.fspath(path)
    tmp = f"{path}.{os.getpid()}.tmp"
    arrays = {k: np.asarray(v) for k, v in m.items()}
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def load_map(path):
    """Read a map written by :func:`save_map` (0-d arrays become Python scalars)."""
    with np.load(os.fspath(path), allow_pickle=False) as z:
        return {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}


# ----------------------------------------------------------------------- plots


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _diverging_norm(values):
    from matplotlib.colors import TwoSlopeNorm

    v = values[np.isfinite(values)]
    if v.size == 0:
        return None
    lo = float(np.percentile(v, 1))
    hi = float(np.percentile(v, 99))
    lo = min(lo, -1e-3)
    hi = max(hi, 1e-3)
    return TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)


def _hatch(ax, x, y, mask, label):
    if np.any(mask):
        ax.contourf(x, y, mask.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["////"], zorder=3)
        ax.contour(x, y, mask.astype(float), levels=[0.5], colors="k", linewidths=0.8,
                   zorder=3)
        from matplotlib.patches import Patch

        return Patch(facecolor="0.85", edgecolor="k", hatch="////", label=label)
    return None


def plot_phase_map(m, path):
    """Draw a (θ, ψ) map: dψ/d ln h and ξ_s, the no-solution region hatched, ψ*(θ)."""
    plt = _mpl()
    th, psi = m["theta_deg"], m["psi"]
    traced = bool(m.get("traced", True)) and np.any(np.isfinite(m["xi_s"]))
    ncol = 2 if traced else 1
    fig, axes = plt.subplots(1, ncol, figsize=(6.2 * ncol, 4.8), squeeze=False)
    nosol = m["no_solution"].T
    panels = [("dpsi_dlnh", "dψ/d ln h = B* − 1/2 (Eq. 30) [–]", "RdBu_r")]
    if traced:
        panels.append(("xi_s", "ξ_s = X_s/H, surface end of the B* line [–]", "viridis"))
    for ax, (key, label, cmap) in zip(axes[0], panels):
        data = np.ma.masked_invalid(np.where(nosol, np.nan, m[key].T))
        if key == "dpsi_dlnh":
            im = ax.pcolormesh(th, psi, data, cmap=cmap, norm=_diverging_norm(m[key][~m["no_solution"]]),
                               shading="nearest", rasterized=True)
        else:
            from matplotlib.colors import LogNorm

            v = data.compressed()
            norm = LogNorm(vmin=max(v.min(), 1e-6), vmax=v.max()) if v.size and v.max() > 0 else None
            im = ax.pcolormesh(th, psi, data, cmap=cmap, norm=norm, shading="nearest",
                               rasterized=True)
        fig.colorbar(im, ax=ax, label=label)
        handles = []
        h = _hatch(ax, th, psi, nosol, "no solution: B* > B_max (Eqs. 25, 28)")
        if h is not None:
            handles.append(h)
        line, = ax.plot(th, m["psi_star"], "k-", lw=1.6, label="fixed point ψ*(θ) = −ln(H*)/2")
        handles.append(line)
        ax.set_xlim(th[0], th[-1])
        ax.set_ylim(psi[0], psi[-1])
        ax.set_xlabel("slope θ [°]")
        ax.set_ylabel("ψ = −ln(H)/2 [–]")
        ax.legend(handles=handles, fontsize=7, loc="upper left")
    axes[0][0].set_title(f"ψ phase map, {th.size}×{psi.size} pixels")
    if traced:
        axes[0][1].set_title(f"B* characteristics, traced at rtol = {m['trace_rtol']:g}")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_matching_field(f, path):
    """Draw the matching ODE's direction field at fixed θ, with the rough-wall solution."""
    plt = _mpl()
    z, psi, d = f["z"], f["psi"], f["dpsi_dlnh"]
    fig, ax = plt.subplots(figsize=(7.2, 5.0))
    data = np.ma.masked_invalid(d.T)
    im = ax.pcolormesh(z, psi, data, cmap="RdBu_r", norm=_diverging_norm(d), shading="nearest",
                       rasterized=True)
    fig.colorbar(im, ax=ax, label="dψ/d ln h = β/v − 1/2 [–]")
    # unit arrows along (1, dψ/dz) in axis-scaled co-ordinates
    step = max(1, max(z.size, psi.size) // 24)
    Z, P = np.meshgrid(z[::step], psi[::step], indexing="ij")
    D = d[::step, ::step]
    sx = (z[-1] - z[0]) or 1.0
    sy = (psi[-1] - psi[0]) or 1.0
    u = np.ones_like(D) / sx
    w = D / sy
    nrm = np.hypot(u, w)
    frac = 0.7 / max(Z.shape)  # arrow length as a fraction of the axes
    ax.quiver(Z, P, u / nrm * sx * frac, w / nrm * sy * frac, angles="xy", scale_units="xy",
              scale=1.0, color="k", alpha=0.6, width=0.002, headwidth=3, pivot="mid")
    handles = []
    # files written before the codes existed have none: NaN then means either
    code = f.get("code")
    no_tangency = ~np.isfinite(d) if code is None else code == kp.FIELD_NO_TANGENCY
    h = _hatch(ax, z, psi, no_tangency.T, "no wall tangency" if code is not None
               else "no wall tangency (or shooting failed)")
    if h is not None:
        handles.append(h)
    if code is not None and np.any(code == kp.FIELD_SHOOT_FAILED):
        iz, ip = np.nonzero(code == kp.FIELD_SHOOT_FAILED)
        handles.append(ax.scatter(z[iz], psi[ip], marker="x", color="m", s=14, zorder=4,
                                  label=f"shooting failed ({iz.size} pixels)"))
    handles.append(ax.axhline(f["psi_star"], color="0.3", ls=":", lw=1.2,
                              label=f"Bagnold fixed point ψ* = {f['psi_star']:.4f}"))
    if "solution_z" in f:
        line, = ax.plot(f["solution_z"], f["solution_psi"], "k-", lw=2.0,
                        label="rough-wall solution ψ(ln h/a) (solve_channel)")
        handles.append(line)
        handles.append(ax.axvline(f["z_max"], color="k", ls="--", lw=1.0,
                                  label=f"h_max: ln(h_max/a) = {f['z_max']:.4f}"))
    ax.set_xlim(z[0], z[-1])
    ax.set_ylim(psi[0], psi[-1])
    ax.set_xlabel("ln(h/a) [–] (h: depth on the axis, a: half-width)")
    ax.set_ylabel("ψ = ln v [–]")
    wall = f.get("wall", "rough")
    wall = f", Coulomb wall μ_w = {f['mu_w']:g}" if wall == "coulomb" else ""
    ax.set_title(f"matching ODE direction field, θ = {f['theta_deg']:g}°{wall}, "
                 f"{z.size}×{psi.size} shootings")
    ax.legend(handles=handles, fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
