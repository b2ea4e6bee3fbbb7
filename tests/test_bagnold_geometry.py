"""Bagnold-zone geometry: free-surface approach, Eq. 33, the ξ-family, the phase diagram, Eq. 34."""

import math

import highprec as hp
import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import quad

from granflow_fast import api
from granflow_fast.physics import characteristics as ch
from granflow_fast.rheology import JopLaw, builtin_Jn_I, builtin_mu

T22 = math.tan(math.radians(22.6))
EPS = np.finfo(float).eps


@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_naive_forward_trace_turns_back(rtol):
    # Integrating Eqs. 22-24 in s nearly to the surface (switch at η = 1e-9) amplifies the error
    # in the first integral like 1/Y: the line turns to α = π/2 below the surface ("tangency"),
    # which is garbage for the Bagnold line.  The two-phase trace reaches the surface.
    p = JopLaw().params
    H, _ = ch.builtin_H_star(T22, p)
    naive = ch.builtin_trace_line(T22, 0.5, H, 0.0, p, rtol, 1e-9)
    assert naive[0] == ch.OK and naive[1] != ch.REACHED_SURFACE
    good = ch.builtin_trace_line(T22, 0.5, H, 0.0, p, rtol, ch.ETA_SWITCH)
    assert good[1] == ch.REACHED_SURFACE
    ref = float(hp.noslip(22.6)["X_s"] / hp.noslip(22.6)["H_star"])
    assert abs(good[2] / ref - 1) < 10 * rtol


@pytest.mark.parametrize("theta", [25.0, 28.0, 32.0])
def test_surface_slope_from_the_traced_line(theta):
    # Eq. 33: dY/dX at Y = 0 is -sqrt((μ2/tanθ)² - 1).  Measured from the trace: secant slopes
    # of the last phase-2 nodes, extrapolated to the surface (they converge like u = sqrt(η)).
    # Only where H* = O(1): μ(Y) changes on Y ~ 1, i.e. η ~ 1/H*, below the last nodes otherwise.
    line = api.bagnold_line(theta, rtol=1e-12)
    x, y = line["x"], line["y"]
    u = np.sqrt(y[-6:-1])
    s = (y[-6:-1] - y[-1]) / (x[-6:-1] - x[-1])
    s0 = np.polyval(np.polyfit(u, s, 2), 0.0)
    t = math.tan(math.radians(theta))
    # the 30-digit limit of -sqrt(μ²Y² - F²)/F at Y -> 0 on the Bagnold line (highprec)
    ref = float(hp.surface_slope(hp._tan_deg(theta), hp.MpJop(), hp.noslip(theta)["H_star"]))
    # the extrapolation from nodes at u = sqrt(η) ~ 1e-2 leaves an O(u³) remainder
    assert s0 == pytest.approx(ref, rel=2e-3)
    assert ref == pytest.approx(-math.sqrt((0.64 / t) ** 2 - 1), rel=1e-14)  # Eq. 33
    assert api.solve_channel(theta, wall="no-slip").surface_slope == pytest.approx(ref, rel=1e-14)


@pytest.mark.parametrize("theta", [21.0, 22.6, 28.0, 32.6])
@pytest.mark.parametrize("delta", [0.0, 1e-3])
def test_first_integral_kernel_against_quadrature(theta, delta):
    # the kernel's F/(Hη) (Eq. 26 in the cancellation-free form c0/η + tanθ + 2βη^{1/2}Jn)
    # against F/Y = c0 H/Y + tanθ + 2B J(Y)/(H Y) with J by 30-digit quadrature, on the
    # Bagnold line (δ = 0, c0 = 0) and on a line just below it (β = β* - δ, c0 = 2 Jn δ),
    # at depths where each term matters; and the slope dY/dX = -sqrt(μ²Y² - F²)/F there
    p = JopLaw().params
    law = hp.MpJop()
    t = math.tan(math.radians(theta))
    H, _ = ch.builtin_H_star(t, p)
    v = 1 / math.sqrt(H)
    beta = ch.builtin_beta_star(v, t, p) - delta
    c0 = 2 * builtin_Jn_I(0.28 * v, p) * delta
    for eta in (1e-8, 1e-4, 1e-2, 0.3):
        fe = ch.builtin_f_over_eta(eta, t, beta, v, c0, p)
        with mp.workdps(30):
            Y = mp.mpf(eta) * H
            B = mp.mpf(beta) / mp.mpf(v)
            F = mp.mpf(c0) * H + Y * t + 2 * B * hp.J(Y, law) / H
            ref = F / Y
            slope = -mp.sqrt(abs((law.mu(Y) * Y) ** 2 - F**2)) / F
        # rounding: |c0|/η and the terms of Eq. 26 are O(1)
        scale = abs(c0) / eta + t
        assert abs(fe - float(ref)) < 8 * EPS * scale, eta
        mu = builtin_mu(eta * H, p)
        if abs(fe) < mu:  # on the line (above the tangency depth when δ > 0)
            assert -math.sqrt((mu - fe) * (mu + fe)) / fe == pytest.approx(float(slope),
                                                                             rel=1e-12)


@pytest.mark.parametrize("theta", [20.85, 22.6, 32.6])
def test_surface_slope_is_the_limit_of_the_first_integral(theta):
    # Eq. 33 against the 30-digit limit Y -> 0 of -sqrt(μ²Y² - F²)/F on the Bagnold line
    ns = hp.noslip(theta)
    ref = float(hp.surface_slope(ns["tan_theta"], hp.MpJop(), ns["H_star"]))
    r = api.solve_channel(theta, wall="no-slip")
    assert r.surface_slope == pytest.approx(ref, rel=1e-13)


def test_gamma_ratio_along_bagnold_line():
    # Sect. 4.1 assumes |γ̇| = |φ(h)| along each iso-line.  For the self-similar family the
    # actual ratio is 1/(r·n): 1 on the axis, 1/(X_s/H* sin α_s) at the surface.
    line = api.bagnold_line(22.6)
    g = line["gamma_ratio"]
    assert g[0] == pytest.approx(1.0, abs=1e-12)
    alpha_s = math.acos(T22 / 0.64)
    xi_s = line["x"][-1]
    assert g[-1] == pytest.approx(1.0 / (xi_s * math.sin(alpha_s)), rel=1e-8)
    assert g[-1] < 0.2  # the assumption is off by a factor > 5 at the surface end


def test_xi_lines_are_orthogonal_to_iso_lines():
    net = api.flow_net(22.6, n_iso=6, n_xi=5)
    line = api.bagnold_line(22.6)
    phi_tab = np.arctan2(line["y"], line["x"])
    order = np.argsort(phi_tab)
    for x, y in net["xi"][1:]:
        assert y[0] == 0.0 and y[-1] > 0.0
        dx, dy = np.diff(x), np.diff(y)
        mid_phi = np.arctan2(0.5 * (y[1:] + y[:-1]), 0.5 * (x[1:] + x[:-1]))
        alpha = np.interp(mid_phi, phi_tab[order], line["alpha"][order])
        # iso-line tangent is (cos α, -sin α): the ξ step must be perpendicular to it.  The
        # flow net draws its ξ-lines at rtol 1e-6 (steps <= 0.02 a) from a piecewise-linear
        # α(φ) table: measured max 6e-3 (first step from the surface, where α(φ) has a
        # square-root end) and 1.7e-3 elsewhere; at rtol 1e-10 the same lines are
        # orthogonal to 4e-4 (test_xi_line_kernel_orthogonal_at_tight_rtol)
        cosang = (dx * np.cos(alpha) - dy * np.sin(alpha)) / np.hypot(dx, dy)
        assert np.max(np.abs(cosang)) < 1e-2
        assert np.max(np.abs(cosang[1:])) < 3e-3
        # each ξ-line ends on the Bagnold boundary or the wall
        r_end = math.hypot(x[-1], y[-1])
        phi_end = math.atan2(y[-1], x[-1])
        r_b = net["h_bagnold_over_a"] * np.interp(phi_end, phi_tab[order], np.hypot(line["x"], line["y"])[order])
        assert abs(r_end - r_b) < 1e-6 or abs(x[-1] - 1.0) < 1e-9


def test_xi_line_kernel_orthogonal_at_tight_rtol():
    # the kernel of the flow net at rtol 1e-10 (the drawing uses 1e-6): what is left is the
    # piecewise-linear α(φ) of the table between the chords' end points (measured 3.3e-4)
    from granflow_fast.physics import flownet

    line = api.bagnold_line(22.6)
    x1, y1 = line["x"], line["y"]
    phi = np.arctan2(y1, x1)
    o = np.argsort(phi)
    tabs = [np.ascontiguousarray(a[o]) for a in (phi, line["alpha"], np.hypot(x1, y1))]
    for x0 in (0.2, 0.5, 0.8):
        st, ys = flownet.trace_xi_line(x0, 0.0, *tabs, 1.0 / x1[-1], 1e-10, 10.0)
        assert st == 1
        x, y = ys[:, 0], ys[:, 1]
        dx, dy = np.diff(x), np.diff(y)
        alpha = np.interp(np.arctan2(0.5 * (y[1:] + y[:-1]), 0.5 * (x[1:] + x[:-1])),
                          tabs[0], tabs[1])
        cosang = (dx * np.cos(alpha) - dy * np.sin(alpha)) / np.hypot(dx, dy)
        assert np.max(np.abs(cosang)) < 1e-3


def test_phase_diagram_fixed_point_and_cross():
    d = api.phase_diagram(22.6)
    assert d["psi_star"] == pytest.approx(float(-mp.log(hp.noslip(22.6)["H_star"]) / 2), rel=1e-13)
    left = d["psi"] < d["psi_star"]
    assert np.all(d["dpsi_dlnh"][left] > 0) and np.all(d["dpsi_dlnh"][~left][1:] < 0)
    # the no-solution region is everything left of the cross, which is left of the fixed point
    assert d["psi_cross"] < d["psi_star"]
    assert np.array_equal(d["no_solution"], d["psi"] < d["psi_cross"])
    # cross against 30 digits
    law = hp.MpJop()
    t = mp.tan(mp.radians(mp.mpf(22.6)))
    with mp.workdps(30):
        g = lambda psi: hp.B_star(mp.exp(-2 * psi), t, law) - hp.B_max(mp.exp(-2 * psi), t, law)  # noqa: E731
        ref = mp.findroot(g, (mp.mpf(-2.6), mp.mpf(-2.3)), solver="anderson")
    assert d["psi_cross"] == pytest.approx(float(ref), rel=1e-10)


def test_phase_diagram_bad_input():
    with pytest.raises(ValueError, match="no steady flow"):
        api.phase_diagram(15.0)
    with pytest.raises(ValueError, match="psi"):
        api.phase_diagram(22.6, psi=[0.0, float("nan")])


@pytest.mark.parametrize("theta", [21.0, 25.0, 32.0])
def test_thin_layer_eq34_corrected(theta):
    # Eq. 34 on an infinitely wide rough base: integrate |dw/dy| = I_e sqrt(g cosθ y)/d from the
    # base (w(D) = 0) and compare with the corrected closed form (paper-notes §4)
    D, d, g = 0.01, 0.5e-3, 9.81
    prof = api.thin_layer_profile(theta, D, diameter=d, g=g)
    I_e = prof["I_e"]
    assert float(JopLaw().mu_of_I(I_e)) == pytest.approx(math.tan(math.radians(theta)), rel=1e-14)
    c = I_e * math.sqrt(g * math.cos(math.radians(theta))) / d
    for y, w in zip(prof["y"][::40], prof["w"][::40]):
        ref, _ = quad(lambda s: c * math.sqrt(s), y, D, epsabs=0, epsrel=1e-13)
        assert w == pytest.approx(ref, rel=1e-12, abs=1e-18)


@pytest.mark.parametrize("lam", [0.25, 4.0])
def test_thin_layer_dimensional_scaling(lam):
    # w is a velocity: scaling the depths by λ at fixed d and g scales w by λ^{3/2}
    # (Bagnold), and scaling the grain size by λ scales it by 1/λ.  (The printed Eq. 34, with
    # its extra factor y, would scale like λ^{5/2}: docs/paper-notes.md §4.)
    y = np.linspace(0.0, 0.01, 7)
    ours = api.thin_layer_profile(25.0, 0.01, y=y)["w"]
    deeper = api.thin_layer_profile(25.0, 0.01 * lam, y=lam * y)["w"]
    coarser = api.thin_layer_profile(25.0, 0.01, y=y, diameter=0.5e-3 * lam)["w"]
    np.testing.assert_allclose(deeper, lam**1.5 * ours, rtol=1e-13, atol=0)
    np.testing.assert_allclose(coarser, ours / lam, rtol=1e-13, atol=0)


def test_thin_layer_outside_range():
    assert api.thin_layer_profile(15.0, 0.01)["status"] == "no_steady_flow"
    with pytest.raises(ValueError, match="depth"):
        api.thin_layer_profile(25.0, -1.0)
