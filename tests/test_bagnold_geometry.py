"""Bagnold-zone geometry: free-surface approach, Eq. 33, the ξ-family, the phase diagram, Eq. 34."""

import math

import highprec as hp
import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import quad

from granflow_fast import api
from granflow_fast.physics import characteristics as ch
from granflow_fast.rheology import JopLaw, builtin_mu

T22 = math.tan(math.radians(22.6))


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
    eq33 = -math.sqrt((0.64 / t) ** 2 - 1)
    assert s0 == pytest.approx(eq33, rel=2e-3)
    assert api.solve_channel(theta, wall="no-slip").surface_slope == pytest.approx(eq33, rel=1e-14)


@pytest.mark.parametrize("theta", [20.85, 21.0, 22.6, 28.0, 32.6])
def test_surface_slope_from_the_first_integral(theta):
    # cos α = F / (μ Y) from Eq. 26-27 with B = B*(H*), evaluated just below the surface
    p = JopLaw().params
    t = math.tan(math.radians(theta))
    H, _ = ch.builtin_H_star(t, p)
    Y = 1e-20  # μ(Y) = μ2 - Δμ sqrt(Y) + ...: 1e-10 from the limit
    v = 1 / math.sqrt(H)
    c = ch.builtin_f_over_eta(Y / H, t, 0.5 * v, v, 0.0, p) / builtin_mu(Y, p)
    assert -math.sqrt(1 - c * c) / c == pytest.approx(-math.sqrt((0.64 / t) ** 2 - 1), rel=1e-5)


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
        # iso-line tangent is (cos α, -sin α): the ξ step must be perpendicular to it
        cosang = (dx * np.cos(alpha) - dy * np.sin(alpha)) / np.hypot(dx, dy)
        assert np.max(np.abs(cosang)) < 2e-2
        # each ξ-line ends on the Bagnold boundary or the wall
        r_end = math.hypot(x[-1], y[-1])
        phi_end = math.atan2(y[-1], x[-1])
        r_b = net["h_bagnold_over_a"] * np.interp(phi_end, phi_tab[order], np.hypot(line["x"], line["y"])[order])
        assert abs(r_end - r_b) < 1e-6 or abs(x[-1] - 1.0) < 1e-9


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


def test_thin_layer_printed_formula_fails_dimensional_scaling():
    # w is a velocity: scaling all lengths by λ scales w by λ^{3/2} (Bagnold).  The printed form
    # with its extra factor y scales like λ^{5/2}.
    def printed(y, D, I_e=0.1, c=1.0):
        return 2 * I_e * c * y / 3 * (D**1.5 - y**1.5)

    lam = 4.0
    ours = api.thin_layer_profile(25.0, 0.01, y=[0.003])["w"][0]
    ours_scaled = api.thin_layer_profile(25.0, 0.04, y=[0.012])["w"][0]
    assert ours_scaled / ours == pytest.approx(lam**1.5, rel=1e-12)
    assert printed(0.012, 0.04) / printed(0.003, 0.01) == pytest.approx(lam**2.5, rel=1e-12)


def test_thin_layer_outside_range():
    assert api.thin_layer_profile(15.0, 0.01)["status"] == "no_steady_flow"
    with pytest.raises(ValueError, match="depth"):
        api.thin_layer_profile(25.0, -1.0)
