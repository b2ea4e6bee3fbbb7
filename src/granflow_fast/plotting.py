"""Matplotlib figures.  Uses the API layer only (and its trajectory helpers)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import api  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_deadzone(result, path, R_below=0.96):
    """Figs. 2 and 3: characteristics for ``R_below`` (< 1) and ``result.R``; the dead zone.

    Left panel (Fig. 2): iso-velocity lines from ``(0, 1)`` in units of their axis depth
    ``h``, depth downwards.  Right panel (Fig. 3): the channel cross-section in units of
    the half-width a, the limiting characteristic at depth ``Λ a`` and the dead zone below it.
    """
    fig, (ax2, ax3) = plt.subplots(1, 2, figsize=(11, 4.5))
    lo = api.characteristic_curve(R_below, x_stop=3.0)
    ax2.plot(lo[:, 0], lo[:, 1], "k--", label=f"R = {R_below:g} (no steady flow)")
    if result.success:
        hi = api.characteristic_curve(result.R)
        ax2.plot(hi[:, 0], hi[:, 1], "k-", label=f"R = {result.R:g}")
        ax2.plot([hi[-1, 0]], [hi[-1, 1]], "ko", ms=4)
    ax2.set_xlabel("X = x / h")
    ax2.set_ylabel("Y = y / h (depth)")
    ax2.invert_yaxis()
    ax2.set_title("Fig. 2: characteristics, constant friction")
    ax2.legend(loc="lower left")

    ax3.set_title(f"Fig. 3: dead zone, R = {result.R:g}")
    if result.success:
        lam = result.Lambda
        x = lam * hi[:, 0]
        y = lam * hi[:, 1]
        xs = np.concatenate([-x[::-1], x])
        ys = np.concatenate([y[::-1], y])
        depth = max(1.6 * lam, 0.1)
        ax3.fill_between(xs, ys, depth, color="0.8", label="dead zone")
        ax3.plot(xs, ys, "k-", lw=1.2)
        yt = result.wall_tangency_depth_over_a
        for side in (-1, 1):
            ax3.plot([side, side], [0, depth], "k-", lw=2.5)
            ax3.plot([side, side], [0, yt], color="tab:red", lw=3)
        ax3.plot([], [], color="tab:red", lw=3,
                 label=f"wall above the dead zone: y < Λa(1-1/R) = {yt:.4g} a")
        ax3.axhline(0.0, color="k", lw=0.8)
        ax3.set_ylim(depth, -0.05 * depth)
        ax3.set_xlim(-1.1, 1.1)
        ax3.legend(loc="lower center", fontsize=8)
        ax3.text(0, lam, f"  Λ = {lam:.5g}", va="bottom")
    else:
        ax3.text(0.5, 0.5, result.message, ha="center", va="center", wrap=True,
                 transform=ax3.transAxes)
    ax3.set_xlabel("x / a")
    ax3.set_ylabel("y / a (depth)")
    _save(fig, path)


def plot_phase(diagram, path):
    """Fig. 4: ``dψ/d ln h`` against ψ, with the fixed point and the no-solution region."""
    psi = diagram["psi"]
    dpsi = diagram["dpsi_dlnh"]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ns = diagram["no_solution"]
    ax.plot(psi[~ns], dpsi[~ns], "k-", label="dψ/d ln h = B* − 1/2 (Eq. 30)")
    ax.plot(psi[ns], dpsi[ns], "k:", label="B* > B_max: no line reaches the surface")
    if np.any(ns):
        ax.axvspan(psi[ns].min(), psi[ns].max(), color="0.9")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.plot([diagram["psi_star"]], [0.0], "ko", label=f"fixed point ψ* = {diagram['psi_star']:.4f}")
    if math.isfinite(diagram["psi_cross"]):
        pc = diagram["psi_cross"]
        yc = np.interp(pc, psi, dpsi)
        ax.plot([pc], [yc], "kx", ms=10, mew=2, label=f"B* = B_max at ψ = {pc:.4f}")
    ax.set_xlabel("ψ = −ln(H)/2")
    ax.set_ylabel("dψ / d ln h")
    ax.set_title(f"Fig. 4: ψ phase diagram, θ = {diagram['theta_deg']:g}°")
    lim = np.nanmax(np.abs(dpsi[~ns])) if np.any(~ns) else 1.0
    ax.set_ylim(-1.2 * lim, 1.2 * lim)
    ax.legend(fontsize=8)
    _save(fig, path)


def plot_flow_net(net, path, theta_deg):
    """Fig. 6 with the flow net: Bagnold iso-lines, ξ-lines (Eq. 19), the dead zone (μ = μs)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for x, y in net["iso"]:
        for sgn in (1, -1):
            ax.plot(sgn * x, y, color="tab:blue", lw=0.8)
    for x, y in net["xi"]:
        for sgn in (1, -1):
            ax.plot(sgn * x, y, color="tab:orange", lw=0.8)
    xb, yb = net["boundary"]
    for sgn in (1, -1):
        ax.plot(sgn * xb, yb, "k-", lw=1.8)
    ax.plot([], [], color="tab:blue", lw=0.8, label="iso-velocity lines (Bagnold zone)")
    ax.plot([], [], color="tab:orange", lw=0.8, label="ξ-lines (Eq. 19)")
    ax.plot([], [], "k-", lw=1.8, label=f"Bagnold zone, h_B/a = {net['h_bagnold_over_a']:.4f}")
    depth = 1.15 * net["h_bagnold_over_a"]
    dz = net["deadzone"]
    if dz is not None:
        for sgn in (1, -1):
            ax.plot(sgn * dz["x"], dz["y"], "k--", lw=1.2)
        ax.plot([], [], "k--", label=f"dead zone, constant μ = μs (Λ = {dz['Lambda']:.4f})")
        depth = max(depth, 1.15 * dz["Lambda"])
    for side in (-1, 1):
        ax.plot([side, side], [0, depth], "k-", lw=2.5)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(depth, -0.02 * depth)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"Fig. 6: flowing and non-flowing zones, θ = {theta_deg:g}°")
    ax.legend(fontsize=8, loc="lower center")
    _save(fig, path)


def plot_profiles(result, path):
    """Fig. 10: velocity on the axis (x = 0) and sliding velocity on the wall (x = ±a).

    Depth scaled by a, velocity by sqrt(g a); the circle marks the start of the matching
    zone, where the axis velocity equals the wall velocity at the surface.
    """
    a = result.half_width
    scale = math.sqrt(result.g * a)
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(result.profile_w / scale, result.profile_h / a, "k-", label="axis, x = 0")
    if result.wall_y is not None:
        ax.plot(result.wall_w / scale, result.wall_y / a, "k--", label="wall, x = ±a")
        ax.plot([result.w_wall_surface / scale], [result.h_bagnold / a], "ko", mfc="none",
                ms=8, label="start of the matching: w = w(±a, 0)")
    ax.set_ylim(1.05 * result.profile_h.max() / a, 0)
    ax.set_xlabel("w / sqrt(g a)")
    ax.set_ylabel("depth / a")
    ax.set_title(f"Fig. 10: profiles, θ = {result.theta_deg:g}°")
    ax.legend(fontsize=8, loc="lower right")
    _save(fig, path)


def plot_profile_family(results, path):
    """Fig. 11: axis profiles for several slopes; circles at the Bagnold-zone limit."""
    fig, ax = plt.subplots(figsize=(6.5, 5))
    for r in results:
        a = r.half_width
        scale = math.sqrt(r.g * a)
        line, = ax.plot(r.profile_w / scale, r.profile_h / a,
                        label=f"tanθ = {r.tan_theta:.4f} ({r.tan_theta / r.law.tan_range[1]:.3f} μ2)")
        wb = np.interp(r.h_bagnold, r.profile_h, r.profile_w)
        ax.plot([wb / scale], [r.h_bagnold / a], "o", mfc="none", color=line.get_color())
    ax.invert_yaxis()
    ax.set_xlabel("w(0, y) / sqrt(g a)")
    ax.set_ylabel("depth / a")
    ax.set_title("Fig. 11: axis velocity profiles from μs to μ2")
    ax.legend(fontsize=7)
    _save(fig, path)


def plot_field(field, path):
    """The velocity field w(x, y) over the cross-section with the three zones."""
    x, y, w = field["x"], field["y"], field["w"]
    r = field["result"]
    a = r.half_width
    xx = np.concatenate([-x[::-1], x[1:]]) / a
    ww = np.concatenate([w[:, ::-1], w[:, 1:]], axis=1)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    levels = np.linspace(0.0, np.nanmax(ww), 21)
    cs = ax.contourf(xx, y / a, ww, levels=levels, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="w [m/s]")
    for (lx, ly), style, label in ((field["bagnold_line"], "w-", "Bagnold zone"),
                                   (field["hmax_line"], "w--", "end of the matching zone")):
        ax.plot(lx / a, ly / a, style, lw=1.2, label=label)
        ax.plot(-lx / a, ly / a, style, lw=1.2)
    ax.set_ylim(y[-1] / a, 0)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"velocity field, rough wall, θ = {r.theta_deg:g}° (dead zone: w = 0)")
    ax.legend(fontsize=8, loc="lower center")
    _save(fig, path)
