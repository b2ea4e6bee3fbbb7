"""Rough wall (Sect. 4.2.2): the scipy reference and the quadrature ground truth.

Three computations of the matching zone exist: the compiled fast path
(``granflow_fast.physics.matching``), its scipy reference (``granflow_fast.reference.matching``,
same algorithm on solve_ivp/brentq) and ``tests/quad_matching.py``, which traces no line
as an ODE (tangency points by root finding and quadrature of the first integral, Eqs.
26–27) and marches on a fixed mesh with Richardson extrapolation.  Here:

* quad_matching: its lines against the 30-digit ``highprec_lines.tangency`` and
  ``highprec``'s Bagnold line, and its self-convergence (``n_sub`` = 2 vs 4);
* the reference against quad_matching (lines, and the four scalars at rtol = 1e-7);
* the paper's statements on the solution (end of Sect. 4.2.2, Fig. 10), on the quadrature
  solution and on the package's own (``solve_channel``).

Results are memoised at module level (and in quad_matching), so each (θ, setting) is
computed once per session; total ~60–90 s, dominated by the two marches per slope.
"""

import math

import highprec as hp
import highprec_lines as hpl
import mpmath as mp
import numpy as np
import pytest
import quad_matching as qm

from granflow_fast import api
from granflow_fast.reference import bagnold as rb
from granflow_fast.reference import matching as rm
from granflow_fast.reference.laws import Generic, Jop, Linear

THETAS = [22.6, 28.0]
SCALARS = ["h_max", "v_max", "q", "w_wall_surface"]
#: Outer tolerance of the reference runs.
RTOL_REF = 1e-7
#: Reference vs quadrature at RTOL_REF (observed: ~4e-9 at 22.6°, ~1e-8 at 28°).
TOL_REF_VS_QUAD = 1e-6
#: quad_matching's target accuracy.
TOL_QUAD = 1e-8
LAW = Jop()

#: quadrature marches (minutes): the slow lane
pytestmark = pytest.mark.slow

_REF = {}


def ref(theta_deg):
    if theta_deg not in _REF:
        _REF[theta_deg] = rm.solve_rough(theta_deg, rtol=RTOL_REF)
    return _REF[theta_deg]


def tan_deg(theta_deg):
    return math.tan(math.radians(theta_deg))


def _mp_tangency(theta_deg, delta, v):
    """``(ξ_t, η_t)`` of the line β = β*(v) - δ at 40 digits (``highprec_lines``).

    B is formed in mpmath from the float δ and v, with the float tan θ, so that the
    line is the same one to far below double precision (c0 ∝ δ is small).
    """
    with mp.workdps(40):
        t = mp.mpf(tan_deg(theta_deg))
        vm = mp.mpf(v)
        H = 1 / vm**2
        law = hp.MpJop()
        mu_H = law.mu(H)
        B_star = H**2 * (t - mu_H) / (-2 * hp.J(H, law))
        X_t, Y_t = hpl.tangency(H, t, B_star - mp.mpf(delta) / vm, law, dps=40)
        return float(X_t / H), float(Y_t / H)


# (v, δ): just below the Bagnold zone (η_t -> 0), ordinary, close to β_max, deep (H = 1e8)
LINES = [
    (1 / math.sqrt(65.76456233894375), 1e-2),
    (1 / math.sqrt(65.76456233894375), 1e-8),
    (1 / math.sqrt(300.0), 0.03),
    (1e-4, 0.1),
]


# ------------------------------------------------------------ quad_matching itself

@pytest.mark.parametrize("v, delta", LINES)
def test_quad_line_vs_mpmath(v, delta):
    xi, eta, _ = qm.xi_t(22.6, delta, v)
    xi_mp, eta_mp = _mp_tangency(22.6, delta, v)
    assert xi == pytest.approx(xi_mp, rel=1e-13)
    assert eta == pytest.approx(eta_mp, rel=1e-12)


@pytest.mark.parametrize("theta", THETAS)
def test_quad_bagnold_line_vs_highprec(theta):
    # δ = 0 at v*: the line that reaches the free surface, X_s/H* and A_s/H*² of highprec
    ns = hp.noslip(theta)
    v_star = float(1 / mp.sqrt(ns["H_star"]))
    xi, eta, area = qm.xi_t(theta, 0.0, v_star)
    assert eta == 0.0
    assert xi == pytest.approx(float(ns["X_s"] / ns["H_star"]), rel=1e-13)
    assert area == pytest.approx(float(ns["A_s"] / ns["H_star"] ** 2), rel=1e-13)


def test_quad_line_limit_v_zero():
    # the line at H = ∞ (v = 0) is the limit of the lines at v -> 0: continuous, O(v)
    xi0, eta0, a0 = qm.xi_t(22.6, 0.1, 0.0)
    xi1, eta1, a1 = qm.xi_t(22.6, 0.1, 1e-9)
    assert np.isfinite([xi0, eta0, a0]).all()
    assert abs(xi1 - xi0) < 1e-7 * xi0 and abs(eta1 - eta0) < 1e-7 * eta0


def test_quad_self_convergence():
    fine = qm.rough(22.6)
    coarse = qm.rough(22.6, n_sub=qm.N_SUB // 2)
    for k in SCALARS:
        assert abs(coarse[k] / fine[k] - 1) < TOL_QUAD, k
        # the bound |S_R - S_2m| is below the target
        assert fine["err"][k] < TOL_QUAD * abs(fine[k]), k
    # (h_bagnold is highprec's in both runs: test_quad_bagnold_line_vs_highprec)


@pytest.mark.parametrize("theta", THETAS)
def test_quad_error_bound(theta):
    r = qm.rough(theta)
    for k in SCALARS:
        assert r["err"][k] < TOL_QUAD * abs(r[k]), k


# ------------------------------------------------------------ the reference

@pytest.mark.parametrize("v, delta", LINES + [(0.0, 0.1), (1 / math.sqrt(300.0), 5.0)])
def test_reference_line_vs_quad(v, delta):
    # the two-phase solve_ivp trace against the quadrature (the last line is tangent in
    # phase 1, η_t > 1/2; (0, 0.1) is the line at H = ∞)
    r = rm.tangency(delta, v, tan_deg(22.6), LAW, rtol=1e-11)
    xi, eta, area = qm.xi_t(22.6, delta, v)
    assert r.status == "ok" and r.kind == "tangent"
    assert r.xi == pytest.approx(xi, rel=1e-9)
    assert r.eta == pytest.approx(eta, rel=1e-9)
    assert r.area == pytest.approx(area, rel=1e-9)
    if eta > rm.ETA_SWITCH:
        assert r.phase == 1


def test_reference_bagnold_line_reaches_surface():
    t = tan_deg(22.6)
    H = rb.H_star(math.radians(22.6), LAW)
    v = 1 / math.sqrt(H)
    r = rm.trace_line(0.5 * v, v, 0.0, t, LAW, rtol=1e-11)
    ns = hp.noslip(22.6)
    assert r.kind == "surface" and r.eta == 0.0
    assert r.xi == pytest.approx(float(ns["X_s"] / ns["H_star"]), rel=1e-9)
    assert r.area == pytest.approx(float(ns["A_s"] / ns["H_star"] ** 2), rel=1e-9)


@pytest.mark.parametrize("H", [10.0, 65.76, 1e4, 1e10])
@pytest.mark.parametrize("law", [Jop(), Linear(b=0.5)], ids=["jop", "linear"])
def test_reference_beta_star_beta_max_are_B_over_sqrt_H(H, law):
    # β* = v B*(H), β_max = v B_max(H) (Eqs. 28, 25 corrected) with bagnold.py's forms
    theta = math.radians(25.0)
    t = math.tan(theta)
    v = 1 / math.sqrt(H)
    assert rm.beta_star(v, t, law) == pytest.approx(v * rb.B_star(H, theta, law), rel=1e-12)
    assert rm.beta_max(v, t, law) == pytest.approx(v * rb.B_max(H, theta, law), rel=1e-12)


def test_reference_Jn_generic_matches_closed_form():
    jop = Jop()
    gen = Generic(jop.mu_of_I, jop.dmu_dI, I_ref=jop.I0, mu_s=jop.mu_s, mu_2=jop.mu_2)
    for I in [0.0, 1e-3, 0.1, 0.28, 3.0, 1e3]:
        assert rm.Jn(I, gen) == pytest.approx(rm.Jn(I, jop), rel=1e-11, abs=1e-300)
    # limits: J(Y)/Y^{3/2} -> -Δμ/3 deep (I -> 0), -> 0 at the surface (I -> ∞)
    assert rm.Jn(0.0, jop) == pytest.approx(-jop.dmu / 3.0, rel=1e-15)
    assert abs(rm.Jn(1e8, jop)) < 1e-15


@pytest.mark.parametrize("theta", THETAS)
def test_reference_vs_quad(theta):
    r, q = ref(theta), qm.rough(theta)
    assert r.status == "ok", r.message
    for k in SCALARS:
        assert r[k] == pytest.approx(q[k], rel=TOL_REF_VS_QUAD), k
    assert r.h_bagnold == pytest.approx(q["h_bagnold"], rel=1e-8)


def test_reference_cost_guard():
    # ~450 outer evaluations (DOP853, ~38 steps) and ~7.5 lines per shooting at 22.6°
    r = ref(22.6)
    assert r.nfev_outer < 700
    assert r.n_shootings == r.nfev_outer
    assert r.n_lines < 10 * r.n_shootings


@pytest.mark.parametrize("theta", [20.0, 33.0])
def test_reference_outside_range(theta):
    r = rm.solve_rough(theta)
    assert r.status == "no_steady_flow" and not r.success
    assert math.isnan(r.h_max)


# ------------------------------------------------------------ the solution
# The paper's statements, on the quadrature solution and on the package's (solve_channel at
# its defaults, which test_matching_vs_quadrature.py holds to the quadrature).

_PKG = {}


def package(theta_deg):
    if theta_deg not in _PKG:
        _PKG[theta_deg] = api.solve_channel(theta_deg)
        assert _PKG[theta_deg].status == "ok"
    return _PKG[theta_deg]


@pytest.mark.parametrize("theta", THETAS)
def test_h_max_exceeds_constant_friction_dead_zone(theta):
    # end of Sect. 4.2.2: "the depth of the flow h_max is greater than the depth of the
    # flow zone obtained in the constant friction case Λa" (Eq. 14, R = tan θ/μs)
    q, r = qm.rough(theta), package(theta)
    a = 0.05
    Lam = float(hp.Lambda(mp.mpf(tan_deg(theta)) / mp.mpf("0.38")))
    for s in (q, r.to_dict()):
        assert s["h_max"] > Lam * a
        assert s["h_max"] > s["h_bagnold"]


@pytest.mark.parametrize("theta", THETAS)
def test_psi_decreases_to_minus_infinity(theta):
    # dψ/d ln h = B - 1/2 < 0 below h_B (B < B* ... ), ψ = ψ* at h_B, -∞ at h_max
    q = qm.rough(theta)
    v = q["v"]
    assert v[0] == q["v_star"] and v[-1] == 0.0
    assert np.all(np.diff(v) < 0.0)
    assert q["psi"][-1] == -np.inf and q["psi"][0] == pytest.approx(-0.5 * math.log(q["H_star"]))
    # B = 1/2 at h_B: the slope dv/dz starts from 0 (the first mesh steps are tiny)
    z = np.log(q["h"] / 0.05)
    slope = np.diff(v) / np.diff(z)
    assert abs(slope[0]) < 0.01 * abs(slope).max()
    r = ref(theta)
    assert np.all(np.diff(r.psi) < 0.0) and r.psi[-1] == -np.inf
    # the package: ψ = ψ* over the Bagnold zone (Eq. 32), then down to -∞ at h_max
    p = package(theta)
    h, psi = p.profile_h, p.profile_psi
    bag = h < p.h_bagnold
    assert np.all(psi[bag] == psi[0])
    assert psi[0] == pytest.approx(-0.5 * math.log(q["H_star"]), rel=1e-12)
    assert np.all(np.diff(psi[~bag]) < 0.0) and psi[-1] == -np.inf and h[-1] == p.h_max


@pytest.mark.parametrize("theta", THETAS)
def test_fig10_wall_slip_profile(theta):
    # Fig. 10: the wall slip velocity decreases with depth, from w(±a, 0) = w(0, h_B) at the
    # surface (the circle) to 0 at the tangency depth of the line from (0, h_max)
    q, p = qm.rough(theta), package(theta)
    y, w = q["y_wall"], q["w_axis"]
    # (w is the fine run; w_wall_surface is extrapolated)
    assert y[0] == 0.0 and w[0] == pytest.approx(q["w_wall_surface"], rel=TOL_QUAD)
    assert np.all(np.diff(y) > 0.0) and np.all(np.diff(w) < 0.0)
    assert w[-1] == 0.0
    assert 0.0 < y[-1] < q["h_max"]
    y, w = p.wall_y, p.wall_w
    assert y[0] == 0.0 and w[0] == pytest.approx(p.w_wall_surface, rel=1e-12)
    assert np.all(np.diff(y) > 0.0) and np.all(np.diff(w) < 0.0) and w[-1] == 0.0
    assert 0.0 < y[-1] < p.h_max
    # centre-line velocity above h_B: the wall slip plus the Bagnold profile (Eq. 37), with
    # C and h_B of the 30-digit no-slip computation; within the claimed 1e-6 of V_max
    ns = hp.noslip(theta)
    bag = p.profile_h < p.h_bagnold
    with mp.workdps(30):
        w37 = [float(2 * ns["C"] / 3 * (ns["h_bagnold"] ** mp.mpf(1.5) - mp.mpf(x) ** mp.mpf(1.5)))
               for x in p.profile_h[bag]]
    assert bag.sum() > 10
    assert np.max(np.abs(p.profile_w[bag] - p.w_wall_surface - w37)) < 1e-6 * p.v_max


@pytest.mark.parametrize("theta", THETAS)
def test_slip_adds_flux(theta):
    # with slip, the Bagnold zone moves faster and the matching zone flows too
    ns = hp.noslip(theta)
    for s in (qm.rough(theta), package(theta).to_dict()):
        assert s["q"] > float(ns["q"])
        assert s["v_max"] > float(ns["v_max"])
