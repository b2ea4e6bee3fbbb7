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
