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
