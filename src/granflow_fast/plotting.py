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
    curves = [(R_below, api.characteristic_curve(R_below, x_stop=3.0))]
    if result.success:
        curves.append((result.R, api.characteristic_curve(result.R)))
        _draw_deadzone_section(ax3, result, curves[-1][1])
    else:
        ax3.text(0.5, 0.5, result.message, ha="center", va="center", wrap=True,
                 transform=ax3.transAxes)
        ax3.set_title(f"Fig. 3: dead zone, R = {result.R:g}")
    _draw_characteristics(ax2, curves)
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
    """Fig. 6 with the flow net: Bagnold iso-lines, ξ-lines (Eq. 19), the dead zone (μ = μs).

    :func:`plot_zones` without the end of the matching zone.
    """
    plot_zones(net, path, theta_deg)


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


# ------------------------------------------------- one paper figure per file (figures.py)


def plot_characteristics(curves, path):
    """Fig. 2 on its own: constant-friction characteristics from ``(0, 1)`` (Eqs. 10–13).

    Parameters
    ----------
    curves : sequence of (float, ndarray, shape (m, 3))
        ``(R, points)`` with ``points`` the ``(X, Y, α)`` of :func:`api.characteristic_curve`
        in units of the line's axis depth h.  ``R < 1`` is drawn dashed (the line bends
        down: no steady flow), ``R > 1`` solid with a dot at the wall tangency.
    """
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    _draw_characteristics(ax, curves)
    _save(fig, path)


def _draw_characteristics(ax, curves):
    for R, pts in curves:
        if R < 1.0:
            ax.plot(pts[:, 0], pts[:, 1], "k--", label=f"R = {R:g}: bends down, no steady flow")
        else:
            ax.plot(pts[:, 0], pts[:, 1], "k-", label=f"R = {R:g}: cycloid, tangent to the wall")
            ax.plot([pts[-1, 0]], [pts[-1, 1]], "ko", ms=4)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("X = x / h")
    ax.set_ylabel("Y = y / h (depth)")
    ax.invert_yaxis()
    ax.set_title("Fig. 2: characteristics, constant friction, R = tanθ / μ")
    ax.legend(loc="center left", fontsize=8)


def plot_deadzone_section(result, curve, path):
    """Fig. 3 on its own: the constant-friction dead zone in the channel cross-section.

    ``result`` is a :class:`DeadZoneResult` (``R > 1``), ``curve`` the ``(X, Y, α)`` points of
    its limiting characteristic (:func:`api.characteristic_curve`), in units of h = Λ a.
    """
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    _draw_deadzone_section(ax, result, curve)
    _save(fig, path)


def _draw_deadzone_section(ax, result, curve):
    lam = result.Lambda
    x = lam * curve[:, 0]
    y = lam * curve[:, 1]
    xs = np.concatenate([-x[::-1], x])
    ys = np.concatenate([y[::-1], y])
    depth = 1.6 * lam
    ax.fill_between(xs, ys, depth, color="0.8", label="dead zone (w = 0)")
    ax.plot(xs, ys, "k-", lw=1.2, label=f"characteristic tangent to the walls, depth Λa, Λ = {lam:.4f}")
    yt = result.wall_tangency_depth_over_a
    for side in (-1, 1):
        ax.plot([side, side], [0, depth], "k-", lw=2.5)
        ax.plot([side, side], [0, yt], color="tab:red", lw=3)
    ax.plot([], [], color="tab:red", lw=3,
            label=f"wall above the dead zone, y < Λa(1 − 1/R) = {yt:.4f} a")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylim(depth, -0.05 * depth)
    ax.set_xlim(-1.1, 1.1)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"Fig. 3: dead zone, constant friction, R = {result.R:g}")
    ax.legend(loc="lower center", fontsize=8)


def plot_bagnold_depth(tan_theta, h_over_a, path, *, mu_s, mu_2, mark=None):
    """Fig. 5: depth of the Bagnold zone ``h_Bagnold / a`` against the slope ``tan θ``.

    ``mark`` is an optional ``(tan θ, h/a, label)`` point drawn as a circle.
    """
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(tan_theta, h_over_a, "k-", label="no-slip Bagnold zone (Sect. 4.2.1)")
    top = np.nanmax(h_over_a)
    for mu, name, ha in ((mu_s, "μs", "left"), (mu_2, "μ2", "right")):
        ax.axvline(mu, color="0.5", ls=":", lw=1)
        ax.text(mu, 1.06 * top, f" {name} = {mu:g} ", ha=ha, va="bottom", fontsize=8)
    if mark is not None:
        ax.plot([mark[0]], [mark[1]], "ko", mfc="none", label=mark[2])
    ax.set_xlabel("tan θ")
    ax.set_ylabel("h_Bagnold / a")
    ax.set_ylim(0.0, 1.15 * top)
    ax.set_title("Fig. 5: depth of the Bagnold-flowing zone")
    ax.legend(loc="lower center", fontsize=8)
    _save(fig, path)


def plot_zones(net, path, theta_deg, *, hmax_line=None):
    """Fig. 6: flowing and non-flowing zones, with the flow net of the Bagnold zone.

    As :func:`plot_flow_net` (iso-lines, ξ-lines, Bagnold boundary solid, constant-friction
    dead zone for μ = μs dashed), plus the end of the rough-wall matching zone dotted:
    ``hmax_line`` is the ``(x, y)`` of the iso-line from ``(0, h_max)`` in units of a.
    """
    fig, ax = plt.subplots(figsize=(8, 5))
    for x, y in net["iso"]:
        for sgn in (1, -1):
            ax.plot(sgn * x, y, color="tab:blue", lw=0.7)
    for x, y in net["xi"]:
        for sgn in (1, -1):
            ax.plot(sgn * x, y, color="tab:orange", lw=0.7)
    xb, yb = net["boundary"]
    for sgn in (1, -1):
        ax.plot(sgn * xb, yb, "k-", lw=1.8)
    ax.plot([], [], color="tab:blue", lw=0.7, label="iso-velocity lines (Bagnold zone)")
    ax.plot([], [], color="tab:orange", lw=0.7, label="ξ-lines (Eq. 19)")
    ax.plot([], [], "k-", lw=1.8,
            label=f"end of the Bagnold zone, h_Bagnold/a = {net['h_bagnold_over_a']:.4f}")
    depth = net["h_bagnold_over_a"]
    dz = net["deadzone"]
    if dz is not None:
        for sgn in (1, -1):
            ax.plot(sgn * dz["x"], dz["y"], "k--", lw=1.2)
        ax.plot([], [], "k--", label=f"dead zone for constant μ = μs, Λ = {dz['Lambda']:.4f}")
        depth = max(depth, dz["Lambda"])
    if hmax_line is not None:
        hx, hy = hmax_line
        for sgn in (1, -1):
            ax.plot(sgn * hx, hy, "k:", lw=1.5)
        ax.plot([], [], "k:", lw=1.5,
                label=f"end of the matching zone (rough wall), h_max/a = {hy[0]:.4f}")
        depth = max(depth, float(np.max(hy)))
    depth *= 1.12
    for side in (-1, 1):
        ax.plot([side, side], [0, depth], "k-", lw=2.5)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(depth, -0.02 * depth)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"Fig. 6: flowing and non-flowing zones, θ = {theta_deg:g}°")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
              frameon=False)
    _save(fig, path)


def plot_sweep(curves, path, *, xlabel, ylabel, title, xlog=True, ylog=False,
               top_axis=None, note=None, xlim=None, legend_loc="best"):
    """A quantity against another over a sweep of slopes (Figs. 7–9).

    Parameters
    ----------
    curves : sequence of dict
        ``x``, ``y`` (arrays), ``style`` (matplotlib format string) and ``label``; optional
        ``lw``, ``color``.
    top_axis : (float, str), optional
        ``(factor, label)``: a secondary x axis showing ``factor * x`` (another scaling).
    note : str, optional
        Small text in the lower right corner (e.g. that experimental data are not bundled).
    xlim : (float, float), optional
    """
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for c in curves:
        extra = {"color": c["color"]} if "color" in c else {}
        ax.plot(c["x"], c["y"], c.get("style", "k-"), lw=c.get("lw", 1.5), label=c["label"],
                **extra)
    if xlog:
        ax.set_xscale("log")
    if ylog:
        ax.set_yscale("log")
    if xlim is not None:
        ax.set_xlim(*xlim)
        # the y range of what is visible (curves may run far outside xlim)
        ys = np.concatenate([np.asarray(c["y"], float)[(np.asarray(c["x"]) >= xlim[0])
                                                       & (np.asarray(c["x"]) <= xlim[1])]
                             for c in curves])
        ys = ys[np.isfinite(ys) & ((ys > 0) if ylog else True)]
        if ys.size:
            lo, hi = ys.min(), ys.max()
            if ylog:
                ax.set_ylim(lo / 2.0, hi * 2.0)
            else:
                pad = 0.05 * (hi - lo)
                ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if top_axis is not None:
        k, label = top_axis
        sec = ax.secondary_xaxis("top", functions=(lambda x: x * k, lambda x: x / k))
        sec.set_xlabel(label, fontsize=8)
        sec.tick_params(labelsize=8)
    ax.set_title(title, fontsize=11)
    ax.legend(fontsize=8, loc=legend_loc)
    if note:
        ax.text(0.99, 0.01, note, transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                color="0.35")
    _save(fig, path)


def plot_field_zones(field, path):
    """The rough-wall velocity field with its three zones and iso-velocity lines.

    ``field`` is the dict of :func:`api.velocity_field`.  Colours: ``w / sqrt(g a)`` in the
    flowing zones, with the iso-velocity lines (contours of w) drawn across the Bagnold and
    matching zones; the dead zone (w = 0) grey; the Bagnold boundary solid and the end of the
    matching zone (the line from ``(0, h_max)``) dashed.
    """
    from matplotlib.ticker import MaxNLocator

    x, y, w, zone = field["x"], field["y"], field["w"], field["zone"]
    r = field["result"]
    a = r.half_width
    s = math.sqrt(r.g * a)
    xx = np.concatenate([-x[::-1], x[1:]]) / a
    yy = y / a
    ww = np.concatenate([w[:, ::-1], w[:, 1:]], axis=1) / s
    zz = np.concatenate([zone[:, ::-1], zone[:, 1:]], axis=1)
    dead = zz == 2
    fig, ax = plt.subplots(figsize=(8, 5))
    levels = MaxNLocator(14).tick_values(0.0, float(np.nanmax(ww)))
    flowing = np.ma.masked_where(dead, ww)
    cs = ax.contourf(xx, yy, flowing, levels=levels, cmap="viridis")
    ax.contour(xx, yy, flowing, levels=levels[1:-1], colors="w", linewidths=0.4, alpha=0.7)
    ax.contourf(xx, yy, dead.astype(float), levels=[0.5, 1.5], colors=["0.82"])
    fig.colorbar(cs, ax=ax, label="w / √(g a)")
    (bx, by), (mx, my) = field["bagnold_line"], field["hmax_line"]
    for sgn in (1, -1):
        ax.plot(sgn * bx / a, by / a, "w-", lw=1.6)
        ax.plot(sgn * mx / a, my / a, "k--", lw=1.4)
    ax.plot([], [], "-", color="0.3", lw=1.6,
            label=f"end of the Bagnold zone, h_Bagnold/a = {r.h_bagnold_over_a:.4f}")
    ax.plot([], [], "k--", lw=1.4,
            label=f"end of the matching zone (wall slip), h_max/a = {r.h_max_over_a:.4f}")
    ax.plot([], [], "w-", lw=0.6, label="iso-velocity lines")
    ax.text(0.0, 0.5 * r.h_bagnold_over_a, "Bagnold zone", ha="center", va="center",
            fontsize=8, color="k")
    ax.text(0.0, 0.5 * (r.h_bagnold_over_a + r.h_max_over_a), "matching zone", ha="center",
            va="center", fontsize=8, color="w")
    for sgn in (1, -1):
        ax.text(sgn * 0.82, 0.85 * yy[-1], "dead zone\nw = 0", ha="center", va="center",
                fontsize=8, color="0.2")
    for side in (-1, 1):
        ax.plot([side, side], [0, yy[-1]], "k-", lw=2.5)
    ax.set_xlim(-1.03, 1.03)
    ax.set_ylim(yy[-1], 0)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"velocity field and its three zones, rough wall, θ = {r.theta_deg:g}°")
    leg = ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                    frameon=False)
    for h in leg.legend_handles if hasattr(leg, "legend_handles") else leg.legendHandles:
        if h.get_color() == "w":
            h.set_color("0.5")
    _save(fig, path)


def plot_pde_comparison(pde, construction, path, field=None):
    """The 2D μ(I) solve (``reference.pde``) against the construction (``solve_channel``).

    Three panels: iso-velocity lines over the half cross-section (the PDE solid; the
    construction's dashed, from ``api.velocity_field``, when ``field`` is given), the surface
    velocity ``w(x, 0)`` across the channel, and the axis profile ``w(0, y)``.
    """
    a = pde.half_width
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.2))
    ax = axs[0]
    vmax = pde.V_max
    levels = np.linspace(0.0, vmax, 11)[1:-1]
    ax.contour(pde.field_x / a, pde.field_y / a, pde.field_w, levels=levels, colors="C0",
               linewidths=1.0)
    ax.plot([], [], "C0-", label="PDE")
    if field is not None:
        ax.contour(field["x"] / a, field["y"] / a, field["w"], levels=levels, colors="C3",
                   linestyles="dashed", linewidths=1.0)
        ax.plot([], [], "C3--", label="construction")
    ax.set_ylim(max(pde.field_y[-1], pde.h_max * 1.2) / a, 0)
    ax.set_xlim(0, 1)
    ax.set_xlabel("x / a")
    ax.set_ylabel("y / a (depth)")
    ax.set_title(f"iso-velocity lines, θ = {pde.theta_deg:g}°, {pde.wall} wall")
    ax.legend(fontsize=8)
    ax = axs[1]
    ax.plot(pde.surface_x / a, pde.surface_w, "C0-", label="PDE")
    if construction is not None and construction.surface_x is not None:
        ax.plot(construction.surface_x / a, construction.surface_w, "C3--",
                label="construction")
    ax.set_xlabel("x / a")
    ax.set_ylabel("w(x, 0) [m/s]")
    ax.set_title("surface velocity")
    ax.legend(fontsize=8)
    ax = axs[2]
    ax.plot(pde.profile_w, pde.profile_h / a, "C0-", label="PDE")
    if construction is not None and construction.profile_h is not None:
        ax.plot(construction.profile_w, construction.profile_h / a, "C3--",
                label="construction")
    ax.set_ylim(max(pde.h_max * 1.3, 1e-12) / a, 0)
    ax.set_xlabel("w(0, y) [m/s]")
    ax.set_ylabel("y / a (depth)")
    ax.set_title("axis profile")
    ax.legend(fontsize=8)
    _save(fig, path)
