"""The scipy reference (granflow_fast.reference) against mpmath ground truth (highprec).

The mpmath values are memoised in highprec (module-level dicts), so each slope is
computed once per session.
"""

import math

import mpmath as mp
import numpy as np
import pytest
from highprec import MpJop, MpLinear
from highprec import B_star as mp_B_star
from highprec import H_star as mp_H_star
from highprec import J as mp_J
from highprec import Lambda as mp_Lambda
from highprec import bagnold_integrals, noslip

from granflow_fast.reference import (
    B_max,
    B_star,
    Generic,
    H_star,
    Jop,
    Lambda_exact,
    Linear,
    X_t_exact,
    Y_t_exact,
    bagnold_line,
    cycloid,
    flux_2d,
    s_t_exact,
    solve_noslip,
    surface_slope,
    trace_constant_friction,
)

THETAS = [21.0, 22.6, 25.0, 28.0, 31.0, 32.5]
RTOL_VS_MP = 1e-8
FIELDS = [
    "H_star",
    "psi_star",
    "B_max_at_H_star",
    "X_s",
    "ell_s",
    "A_s",
    "h_bagnold",
    "L_theta",
    "surface_slope",
    "v_max",
    "q",
    "q_paper",
    "q_ratio",
]

_REF = {}


def ref(theta_deg, **kw):
    key = (theta_deg, tuple(sorted(kw.items())))
    if key not in _REF:
        _REF[key] = solve_noslip(theta_deg, **kw)
    return _REF[key]


def rel(a, b):
    return abs(float(a) / float(b) - 1.0)


# ---------------------------------------------------------------------------
# Friction laws
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("Y", [1e-10, 1e-4, 0.3, 3.99, 4.01, 100.0, 1e6, 1e11])
def test_jop_J_against_mpmath_quadrature(Y):
    # Reference: Gauss–Legendre / closed form; mpmath: cumulative mp.quad.
    assert rel(Jop().J(Y), mp_J(Y, MpJop())) < 1e-14


@pytest.mark.parametrize("Y", [1e-6, 0.5, 30.0, 1e5])
def test_generic_law_reproduces_jop(Y):
    jop = Jop()
    gen = Generic(jop.mu_of_I, jop.dmu_dI, I_ref=jop.I0)
    assert gen.mu_s == jop.mu_s and gen.mu_2 == jop.mu_2
    assert rel(gen.mu(Y), jop.mu(Y)) < 1e-15
    assert rel(gen.dmu_dY(Y), jop.dmu_dY(Y)) < 1e-14
    assert rel(gen.J(Y), jop.J(Y)) < 1e-12


def test_linear_law_J_closed_form():
    lin = Linear(mu_s=0.3, b=0.7, I_ref=1.3)
    gen = Generic(lambda I: 0.3 + 0.7 * I, lambda I: 0.7 + 0 * I, I_ref=1.3)
    Y = np.array([1e-3, 1.0, 50.0])
    assert np.allclose(gen.J(Y), lin.J(Y), rtol=1e-12, atol=0)
    assert np.all(lin.J(Y) < 0)


# ---------------------------------------------------------------------------
# The fixed point H*
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("theta_deg", [21.0, 30.0, 45.0, 70.0])
@pytest.mark.parametrize("b, I_ref", [(1.0, 1.0), (0.4, 0.28)])
def test_linear_H_star_closed_form(theta_deg, b, I_ref):
    # sqrt(H*) = 4 b I_ref / (3 (tan θ - μs)): B*(H) of Eq. 28 = 1/2 in closed form.
    law = Linear(mu_s=0.38, b=b, I_ref=I_ref)
    theta = math.radians(theta_deg)
    exact = law.H_star_exact(math.tan(theta))
    assert rel(H_star(theta, law), exact) < 4e-15
    assert abs(B_star(exact, theta, law) - 0.5) < 1e-14
    mp_law = MpLinear(b=str(b), I_ref=str(I_ref))
    with mp.workdps(30):
        t = mp.tan(mp.radians(theta_deg))
        H_mp = mp_H_star(t, mp_law)
        exact_mp = (4 * mp_law.b * mp_law.I0 / (3 * (t - mp_law.mu_s))) ** 2
        assert abs(H_mp / exact_mp - 1) < mp.mpf(10) ** -25


@pytest.mark.parametrize("theta_deg", THETAS)
def test_B_star_is_half_and_below_B_max(theta_deg):
    theta = math.radians(theta_deg)
    law = Jop()
    H = H_star(theta, law)
    assert abs(B_star(H, theta, law) - 0.5) < 1e-13
    # Eq. 25: the fixed point is admissible only if its line leaves the axis upwards.
    assert B_max(H, theta, law) > 0.5
    with mp.workdps(30):
        t = mp.tan(mp.radians(theta_deg))
        assert abs(mp_B_star(noslip(theta_deg)["H_star"], t, MpJop()) - mp.mpf(1) / 2) < 1e-25


def test_H_star_brackets():
    law = Jop()
    for theta_deg in [20.85, 25.0, 32.5]:
        t = math.tan(math.radians(theta_deg))
        H = H_star(math.radians(theta_deg), law)
        assert law.H_c(t) < H
        assert abs(law.excess(law.H_c(t), t)) < 1e-14


# ---------------------------------------------------------------------------
# The no-slip Bagnold zone against mpmath
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("theta_deg", THETAS)
def test_noslip_against_mpmath(theta_deg):
    r = ref(theta_deg)
    m = noslip(theta_deg)
    assert r.status == "ok" and r.success
    assert m["err"] < 1e-20  # mpmath's own quadrature error estimate
    bad = {k: rel(r[k], m[k]) for k in FIELDS if rel(r[k], m[k]) > RTOL_VS_MP}
    assert not bad, bad
    assert rel(r.h_bagnold / r.half_width, m["h_over_a"]) < RTOL_VS_MP


def test_linear_law_line_against_mpmath():
    theta_deg = 30.0
    law = Linear(mu_s=0.38, b=0.5, I_ref=1.0)
    line = bagnold_line(math.radians(theta_deg), law, rtol=1e-11)
    assert line.status == "ok"
    assert line.surface_slope == -math.inf  # μ(0) = ∞: the line meets the surface vertically
    with mp.workdps(30):
        t = mp.tan(mp.radians(theta_deg))
        m = bagnold_integrals(t, MpLinear(b="0.5"))
    for k in ["H_star", "X_s", "ell_s", "A_s"]:
        assert rel(line[k], m[k]) < RTOL_VS_MP, k


def test_reduced_scale_I_ref_does_not_change_the_physics():
    # λ of Sect. 4.1 contains an arbitrary I_o: a generic law written with
    # I_ref = 2 I0 has H* four times larger but the same h_B, V_max and q.
    jop = Jop()
    gen = Generic(lambda I: jop.mu_of_I(I), jop.dmu_dI, I_ref=2 * jop.I0)
    a = ref(25.0)
    b = solve_noslip(25.0, law=gen)
    assert rel(b.H_star, 4 * a.H_star) < 1e-12
    for k in ["h_bagnold", "v_max", "q", "q_paper", "L_theta"]:
        assert rel(b[k], a[k]) < 1e-8, k


def test_rk45_agrees_with_dop853():
    a = ref(22.6)
    b = solve_noslip(22.6, method="RK45", rtol=1e-11)
    for k in ["h_bagnold", "L_theta", "q"]:
        assert rel(b[k], a[k]) < 1e-8, k


@pytest.mark.parametrize("factor", [0.5, 0.9, 1.1, 2.0])
def test_line_from_any_H_with_B_star_against_mpmath(factor):
    # Phase 2's first integral F = Y tan θ + 2B J(Y)/H holds on every line with
    # B = B*(H), not only at H* (it used B = 1/2 and failed, or raised a
    # math domain error at 2 H*).
    theta = math.radians(22.6)
    law = Jop()
    H = factor * H_star(theta, law)
    line = bagnold_line(theta, law, rtol=1e-11, H=H, B=B_star(H, theta, law))
    assert line.status == "ok" and line.success, line.message
    assert line.first_integral_residual < 1e-9
    with mp.workdps(30):
        m = bagnold_integrals(mp.tan(mp.radians(22.6)), MpJop(), H=mp.mpf(H))
    assert m["err"] < 1e-20
    for k in ["X_s", "ell_s", "A_s"]:
        assert rel(line[k], m[k]) < RTOL_VS_MP, k


@pytest.mark.parametrize("factor", [0.9, 2.0, 10.0])
def test_B_other_than_B_star_is_a_failed_status(factor):
    theta = math.radians(22.6)
    law = Jop()
    H = factor * H_star(theta, law)
    line = bagnold_line(theta, law, rtol=1e-10, H=H, B=0.5)
    assert line.status == "failed" and not line.success
    assert "B*(H)" in line.message
    assert line.first_integral_residual > 1e-4


def test_cost_guard():
    line = bagnold_line(math.radians(22.6), Jop(), rtol=1e-10)
    assert line.nfev < 600  # 289 when written
    assert line.first_integral_residual < 1e-10


def test_surface_slope_of_the_traced_line():
    # Eq. 33 against the secants of the dense output next to the surface.  A secant
    # converges like sqrt(Y) ∝ u (μ(Y) = μ2 - Δμ sqrt(Y) + ...): 2.7e-4 off at
    # u = 1e-4 sqrt(y_1), 22.6°.  A cubic in u through six secants at u = (1..6) 1e-3
    # sqrt(y_1), evaluated at u = 0, removes the O(u) ... O(u³) terms; what is left is the
    # line's own error over the short chord X_s - X ~ Y: measured 2.0e-6 at 22.6°, 3.9e-9
    # at 28°, 2.8e-9 at 32.5° (the same within 20 % with u ten times smaller).
    for theta_deg, bound in [(22.6, 1e-5), (28.0, 2e-8), (32.5, 2e-8)]:
        r = ref(theta_deg)
        line = r.line
        target = surface_slope(math.radians(theta_deg), Jop())
        us = math.sqrt(line.y_1) * 1e-3 * np.arange(1.0, 7.0)
        secants = []
        for u in us:
            x, _, _ = line.sol_phase2(u)
            secants.append(-r.H_star * u * u / (r.X_s - r.H_star * x))
        assert rel(secants[0], target) < 1e-2
        assert rel(np.polyfit(us, secants, 3)[-1], target) < bound


@pytest.mark.parametrize("theta_deg", [22.6, 28.0, 32.5])
def test_q_ratio_against_2d_quadrature(theta_deg):
    # q from the self-similar iso-lines, q = q_paper * 2 A_s / (X_s H* L_θ),
    # against a direct dblquad of w(x, y) over the half cross-section.
    # Measured at rtol 1e-10: the dblquad within 1e-10 of the 30-digit q, the reference's own
    # q within 9e-11; the bound is the reference's claimed RTOL_VS_MP plus flux_2d's 1e-9.
    r = ref(theta_deg)
    m = noslip(theta_deg)
    assert rel(flux_2d(r), m["q"]) < RTOL_VS_MP + 1e-9
    assert rel(r.q, m["q"]) < RTOL_VS_MP
    # Eq. 39 (with Eq. 38) underestimates the flux: q / q_paper = 1.42 ... 1.45, 30 digits
    assert rel(r.q_ratio, m["q_ratio"]) < RTOL_VS_MP
    assert rel(r.q / r.q_paper, m["q_ratio"]) < RTOL_VS_MP


def test_L_theta_range_over_slopes():
    # App. B: "L_θ ranges between 1 and 1.025 for slopes between μs and μ2".
    law = Jop()
    t = np.concatenate(
        [
            law.mu_s + np.geomspace(1e-6, 1e-2, 5),
            np.linspace(0.40, 0.62, 12),
            law.mu_2 - np.geomspace(1e-2, 1e-6, 5),
        ]
    )
    L = np.array([ref(math.degrees(math.atan(tt))).L_theta for tt in t])
    assert np.all(L >= 1.0)
    assert np.all(L <= 1.025)
    # Found: max L_θ ≈ 1.0205 near tan θ ≈ 0.485 (θ ≈ 25.9°); L_θ -> 1 at both ends.
    assert 1.02 < L.max() < 1.021
    assert L[0] - 1 < 1e-5 and L[-1] - 1 < 1e-5


def test_h_bagnold_vanishes_at_both_ends_of_the_slope_range():
    # Fig. 5 / Sect. 4.2.1: h_B -> 0 as tan θ -> μ2; it also does as tan θ -> μs.
    law = Jop()
    for tt in [law.mu_s + 1e-6, law.mu_2 - 1e-6]:
        r = ref(math.degrees(math.atan(tt)))
        assert r.h_bagnold / r.half_width < 1e-3


@pytest.mark.parametrize("theta_deg", [10.0, 20.5, 32.7, 45.0])
def test_no_steady_flow_outside_the_slope_range(theta_deg):
    r = solve_noslip(theta_deg)
    assert r.status == "no_steady_flow" and not r.success
    assert math.isnan(r.H_star) and math.isnan(r.q) and math.isnan(r.h_bagnold)
    assert math.isnan(H_star(math.radians(theta_deg), Jop()))


def test_no_steady_flow_linear_law_below_mu_s():
    r = solve_noslip(20.0, law=Linear())
    assert r.status == "no_steady_flow"
    assert solve_noslip(60.0, law=Linear()).status == "ok"


# ---------------------------------------------------------------------------
# Constant friction (Sect. 3)
# ---------------------------------------------------------------------------

R_VALUES = [1 + 1e-4, 1.01, 1.09, 2.0, 50.0]


@pytest.mark.parametrize("R", R_VALUES)
def test_Lambda_trace_vs_eq14_vs_mpmath(R):
    exact = Lambda_exact(R)
    assert rel(exact, mp_Lambda(R)) < 1e-14
    r = trace_constant_friction(R, rtol=1e-11, atol=1e-14)
    assert r.status == "ok"
    assert rel(r.Lambda, exact) < 1e-9
    assert rel(r.Y_t, Y_t_exact(R)) < 1e-9
    assert rel(r.X_t, X_t_exact(R)) < 1e-9
    assert rel(r.s_t, s_t_exact(R)) < 1e-9
    assert abs(r.alpha_t - math.pi / 2) < 1e-12
    assert rel(r.wall_depth_over_a, exact * (1 - 1 / R)) < 1e-9
    assert r.first_integral_residual < 1e-8


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
@pytest.mark.parametrize("R", R_VALUES)
def test_constant_friction_trajectory_is_the_cycloid(R, method):
    # Eqs. 12–13, error scaled by the tolerances.
    rtol, atol = 1e-10, 1e-12
    r = trace_constant_friction(R, rtol=rtol, atol=atol, method=method)
    for num, exact in zip(r.y, cycloid(r.t, R)):
        assert np.max(np.abs(num - exact) / (atol + rtol * np.abs(exact))) < 10


def test_Lambda_limit_R_to_one():
    # Λ ~ 2 sqrt(2 (R - 1)) / π as R -> 1+.
    for eps in [1e-8, 1e-12]:
        assert rel(Lambda_exact(1 + eps), 2 * math.sqrt(2 * eps) / math.pi) < 1e-3
        assert rel(Lambda_exact(1 + eps), mp_Lambda(1 + eps)) < 1e-12


@pytest.mark.parametrize("R", [0.5, 0.96, 1.0])
def test_constant_friction_no_steady_flow(R):
    r = trace_constant_friction(R)
    assert r.status == "no_steady_flow" and not r.success
    assert math.isnan(r.Lambda) and math.isnan(Lambda_exact(R))
    assert math.isnan(mp_Lambda(R))
    # The line never rises (Fig. 2, dashed).
    assert np.all(np.diff(r.y[1]) >= -1e-12)
