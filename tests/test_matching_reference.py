"""Rough wall (Sect. 4.2.2): the scipy reference, the quadrature ground truth, the paper's claims.

Three computations of the matching zone exist: the compiled engine
(``granflow_fast.physics.matching``), its scipy reference (``granflow_fast.reference.matching``:
the same algorithm, Newton shooting on lines traced with their sensitivities, on
``solve_ivp`` RK45 with Python right-hand sides) and ``tests/quad_matching.py``, which
traces no line as an ODE (tangency points by root finding and quadrature of the first
integral, Eqs. 26–27) and marches on a fixed mesh with Richardson extrapolation; its values
at nine slopes are stored in ``tests/data/rough_quadrature.json``.  Here:

* quad_matching: its lines against the 40-digit ``highprec_lines.tangency`` and
  ``highprec``'s Bagnold line, its self-convergence (``n_sub`` = 2 vs 4);
* the reference: its laws against quadratures of their definitions, its lines against
  quad_matching, its sensitivities against central differences, its traces against the
  compiled ones step for step (the same RK45, the same steps), its solution against the
  stored table at two slopes (mid-range and ``μ2 - tanθ = 1e-4``) at rtol 1e-6;
* the compiled engine against the reference at the same rtol (scalars and work);
* the paper's statements on the solution (end of Sect. 4.2.2, Fig. 10), on the stored table,
  the reference and the package (``solve_channel``).

The reference runs cost ~10 s (rtol 1e-6, Python right-hand sides) and are computed once
per session; the quadrature marches are those of ``test_matching_vs_quadrature.py``
(memoised in quad_matching).
"""

import json
import math
import os

import highprec as hp
import highprec_lines as hpl
import mpmath as mp
import numpy as np
import pytest
import quad_matching as qm
from scipy import integrate

from granflow_fast import api
from granflow_fast.physics import matching as mz
from granflow_fast.physics import tangency as tg
from granflow_fast.reference import bagnold as rb
from granflow_fast.reference import matching as rm
from granflow_fast.reference.laws import Generic, Jop, Linear
from granflow_fast.rheology import JopLaw

SCALARS = ["h_max", "v_max", "q", "w_wall_surface"]
with open(os.path.join(os.path.dirname(__file__), "data", "rough_quadrature.json")) as _fh:
    TABLE = json.load(_fh)
TABLE_REF = {e["theta_deg"]: e for e in TABLE["slopes"]}
#: The reference runs: mid-range and the upper end of the range (μ2 - tanθ = 1e-4, the
#: hardest slope: several switches of the march, the most traces).
REF_THETAS = [22.6, max(TABLE_REF)]
#: Tolerance of the reference runs (loose: the reference is slow).
RTOL_REF = 1e-6
#: Accuracy of the algorithm per unit rtol (the package's claim, api.rel_accuracy).
ACCURACY = api.ROUGH_ACCURACY_PER_RTOL * RTOL_REF
#: quad_matching's target accuracy.
TOL_QUAD = 1e-8
LAW = Jop()
P = JopLaw().params

_REF = {}
_PKG = {}


def ref(theta_deg):
    if theta_deg not in _REF:
        _REF[theta_deg] = rm.solve_rough(theta_deg, rtol=RTOL_REF)
    return _REF[theta_deg]


def package(theta_deg, **kw):
    key = (theta_deg, tuple(sorted(kw.items())))
    if key not in _PKG:
        _PKG[key] = api.solve_channel(theta_deg, **kw)
        assert _PKG[key].status == "ok", _PKG[key].message
    return _PKG[key]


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

@pytest.mark.slow
@pytest.mark.parametrize("v, delta", LINES)
def test_quad_line_vs_mpmath(v, delta):
    xi, eta, _ = qm.xi_t(22.6, delta, v)
    xi_mp, eta_mp = _mp_tangency(22.6, delta, v)
    assert xi == pytest.approx(xi_mp, rel=1e-13)
    assert eta == pytest.approx(eta_mp, rel=1e-12)


@pytest.mark.parametrize("theta", [22.6, 28.0])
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


@pytest.mark.slow
def test_quad_self_convergence():
    # (the n_sub = 4 march is the one test_matching_vs_quadrature uses: computed once)
    fine = qm.rough(22.6)
    coarse = qm.rough(22.6, n_sub=qm.N_SUB // 2)
    for k in SCALARS:
        assert abs(coarse[k] / fine[k] - 1) < TOL_QUAD, k
        # the bound |S_R - S_2m| is below the target
        assert fine["err"][k] < TOL_QUAD * abs(fine[k]), k


# ------------------------------------------------------------ the reference: laws and lines

def _quad(fun):
    val, _ = integrate.quad(fun, 0.0, 1.0, epsabs=0.0, epsrel=1e-13, limit=200)
    return val


@pytest.mark.parametrize("I", [0.0, 1e-6, 0.05, 0.139, 0.141, 0.28, 3.0, 1e4])
def test_reference_jop_law_vs_definitions(I):
    # μ, μ' from laws.Jop, μ'' by central difference of μ', and
    # Jn = -I0 ∫_0^1 s² μ'(I/s) ds, dJn/dI = -I0 ∫_0^1 s μ''(I/s) ds by quad
    # (the closed forms switch at u = I0/I = 2, I = 0.14)
    m, d1, d2, jn, djn = rm._Law(LAW).all(I)
    a, dm = LAW.I0, LAW.dmu
    assert m == pytest.approx(LAW.mu_of_I(I), rel=1e-15)
    assert d1 == pytest.approx(LAW.dmu_dI(I), rel=1e-15)
    h = 1e-5 * (a + I)
    assert d2 == pytest.approx((LAW.dmu_dI(I + h) - LAW.dmu_dI(I - h)) / (2 * h), rel=1e-8)
    jn_q = -a * _quad(lambda s: s * s * dm * a / (a + I / s) ** 2 if s > 0 else 0.0)
    djn_q = -a * _quad(lambda s: s * -2 * dm * a / (a + I / s) ** 3 if s > 0 else 0.0)
    assert jn == pytest.approx(jn_q, rel=1e-12)
    assert djn == pytest.approx(djn_q, rel=1e-11)
    assert rm.Jn(I, LAW) == jn and rm.dJn(I, LAW) == djn


def test_reference_law_limits_and_linear():
    # Jn -> -Δμ/3 deep (I -> 0) and -> 0 at the surface (I -> ∞); linear law: constants
    assert rm.Jn(0.0, LAW) == pytest.approx(-LAW.dmu / 3.0, rel=1e-15)
    assert abs(rm.Jn(1e8, LAW)) < 1e-15
    lin = Linear(b=0.5)
    assert rm._Law(lin).all(0.3) == (0.38 + 0.15, 0.5, 0.0, -0.5 / 3.0, 0.0)
    with pytest.raises(ValueError, match="Jop or Linear"):
        rm._Law(Generic(LAW.mu_of_I, LAW.dmu_dI, I_ref=LAW.I0, mu_s=0.38, mu_2=0.64))


@pytest.mark.parametrize("H", [10.0, 65.76, 1e4, 1e10])
@pytest.mark.parametrize("law", [Jop(), Linear(b=0.5)], ids=["jop", "linear"])
def test_reference_beta_star_beta_max_are_B_over_sqrt_H(H, law):
    # β* = v B*(H), β_max = v B_max(H) (Eqs. 28, 25 corrected) with bagnold.py's forms, and
    # dβ*/dv against a central difference
    theta = math.radians(25.0)
    t = math.tan(theta)
    v = 1 / math.sqrt(H)
    assert rm.beta_star(v, t, law) == pytest.approx(v * rb.B_star(H, theta, law), rel=1e-12)
    assert rm.beta_max(v, t, law) == pytest.approx(v * rb.B_max(H, theta, law), rel=1e-12)
    h = 1e-4 * max(v, 1e-2)
    fd = (rm.beta_star(v + h, t, law) - rm.beta_star(v - h, t, law)) / (2 * h)
    assert rm.dbeta_star(v, t, law) == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize("v, delta", LINES + [(0.0, 0.1), (1 / math.sqrt(300.0), 5.0)])
def test_reference_line_vs_quad(v, delta):
    # the w/u quadrature in solve_ivp against graded Gauss quadrature (the last line is
    # tangent in phase 1, η_t > 1/2; (0, 0.1) is the line at H = ∞)
    r = rm.trace_tangency(delta, v, tan_deg(22.6), LAW, rtol=1e-11)
    xi, eta, area = qm.xi_t(22.6, delta, v)
    assert r.status == "ok" and r.kind.startswith("tangent")
    assert r.xi == pytest.approx(xi, rel=1e-9)
    assert r.eta == pytest.approx(eta, rel=1e-12, abs=1e-15)
    assert r.area == pytest.approx(area, rel=1e-9)
    assert (r.kind == rm.TANGENT_PHASE1) == (eta > rm.ETA_SWITCH)


def test_reference_bagnold_line_reaches_surface():
    H = rb.H_star(math.radians(22.6), LAW)
    r = rm.trace_tangency(0.0, 1 / math.sqrt(H), tan_deg(22.6), LAW, rtol=1e-11)
    ns = hp.noslip(22.6)
    assert r.kind == rm.REACHED_SURFACE and r.eta == 0.0 and r.G_delta == -math.inf
    assert r.xi == pytest.approx(float(ns["X_s"] / ns["H_star"]), rel=1e-9)
    assert r.area == pytest.approx(float(ns["A_s"] / ns["H_star"] ** 2), rel=1e-9)


def _fd(delta, v, which, key, rel_step=1e-5, rtol=1e-12):
    h = rel_step * (delta if which == "delta" else v)
    vals = []
    for sgn in (1, -1):
        d, vv = (delta + sgn * h, v) if which == "delta" else (delta, v + sgn * h)
        r = rm.trace_tangency(d, vv, tan_deg(22.6), LAW, rtol=rtol)
        assert r.status == "ok"
        vals.append(math.log(r.xi) if key == "G" else r[key])
    return (vals[0] - vals[1]) / (2 * h)


@pytest.mark.parametrize("v, delta", [LINES[2], (1 / math.sqrt(300.0), 5.0)],
                         ids=["phase 2", "phase 1"])
def test_reference_sensitivities_vs_central_differences(v, delta):
    # the variational equations (Newton's ∂r/∂δ, the predictor's ∂r/∂v, and the first-order
    # corrections ∂η_t, ∂𝒜) against central differences of the trace
    r = rm.trace_tangency(delta, v, tan_deg(22.6), LAW, rtol=1e-12)
    assert r.G_delta == pytest.approx(_fd(delta, v, "delta", "G"), rel=1e-6)
    assert r.G_v == pytest.approx(_fd(delta, v, "v", "G"), rel=1e-6, abs=1e-7)
    assert r.eta_delta == pytest.approx(_fd(delta, v, "delta", "eta"), rel=1e-6)
    assert r.eta_v == pytest.approx(_fd(delta, v, "v", "eta"), rel=1e-6, abs=1e-9)
    assert r.area_delta == pytest.approx(_fd(delta, v, "delta", "area"), rel=1e-6)


@pytest.mark.parametrize("v, delta", LINES + [(1 / math.sqrt(300.0), 5.0), (0.0, 0.1)])
@pytest.mark.parametrize("rtol", [1e-7, 1e-10])
def test_reference_trace_is_the_compiled_trace(v, delta, rtol):
    # the same RK45 pair and controller (the compiled integrator reproduces scipy's), the
    # same equations and tolerances: the same steps (nfev), and the same numbers to rounding
    t = tan_deg(22.6)
    r = rm.trace_tangency(delta, v, t, LAW, rtol=rtol)
    out = np.zeros(tg.N_OUT)
    assert tg.builtin_trace_tangency(t, delta, v, P, rtol, out) == 0
    assert r.nfev == out[tg.NFEV]
    for key, slot in [("xi", tg.XI), ("eta", tg.ETA), ("area", tg.AREA)]:
        assert r[key] == pytest.approx(out[slot], rel=1e-12, abs=1e-15), key
    for key, slot in [("G_delta", tg.G_DELTA), ("G_v", tg.G_V), ("eta_delta", tg.ETA_DELTA),
                      ("eta_v", tg.ETA_V), ("area_delta", tg.AREA_DELTA)]:
        # (∂ξ_t/∂δ is singular at δ -> 0: ξ_s - ξ_t ~ δ ln(1/δ))
        assert r[key] == pytest.approx(out[slot], rel=1e-6 if delta < 1e-6 else 1e-10,
                                       abs=1e-13), key


def test_reference_settings_are_the_engines():
    # the same algorithm: the reference restates the compiled engine's settings
    names = ["INNER_RTOL_FACTOR", "NEWTON_MAX", "ACCEPT", "CURVATURE_SAFETY", "SR1_MIN_STEP",
             "GROW", "MAX_BRACKET", "MAX_SHOOT_ITER", "START_SLACK", "Z_SPAN", "OUTER_MAX_STEPS",
             "SWITCH_REACH", "SWITCH_FIRST", "SWITCH_SHRINK", "MAX_SWITCHES", "ATOL_Z",
             "ATOL_PSI", "ATOL_WQ", "FIRST_STEP_PROBE", "FIRST_STEP_FACTOR", "PROFILE_SUB",
             "WALL_DEPTH_CHECK"]
    for n in names:
        assert getattr(rm, n) == getattr(mz, n), n
    for n in ["ATOL_FACTOR", "ATOL_OFF", "N_STATE", "N_CONTROLLED", "ETA_SWITCH", "W_GAUSS",
              "N_GAUSS"]:
        assert getattr(rm, n) == getattr(tg, n), n
    assert rm.DEFAULT_RTOL == api.DEFAULT_RTOL_ROUGH
    np.testing.assert_array_equal(rm.GAUSS_X, tg.GAUSS_X)


# ------------------------------------------------------------ the reference: the solution

@pytest.mark.slow
@pytest.mark.parametrize("theta", REF_THETAS)
def test_reference_vs_stored_quadrature(theta):
    r, q = ref(theta), TABLE_REF[theta]
    assert r.status == "ok", r.message
    for k in SCALARS:
        assert abs(r[k] - q[k]) <= ACCURACY * abs(q[k]) + q["err"][k], k
    # (h_B = a/ξ_s from one trace at rtol_in: observed 2e-8, 3e-8)
    assert r.h_bagnold == pytest.approx(q["h_bagnold"], rel=ACCURACY)


@pytest.mark.slow
@pytest.mark.parametrize("theta", REF_THETAS)
def test_engine_vs_reference(theta):
    # the compiled engine and its reference at the same rtol: the same scalars to within
    # the claimed accuracy (observed 1e-9 ... 2e-7 at rtol 1e-6), the same work
    r = ref(theta)
    p = package(theta, rtol=RTOL_REF)
    for k in SCALARS:
        assert getattr(p, k) == pytest.approx(r[k], rel=ACCURACY), k
    assert p.n_shootings == pytest.approx(r.n_shootings, rel=0.1)
    assert p.n_traces == pytest.approx(r.n_traces, rel=0.1)
    assert p.nfev == pytest.approx(r.nfev, rel=0.1)
    assert abs(p.n_outer_steps - (r.n_steps_a + r.n_steps_b)) <= 3
    assert p.n_fallbacks <= 2 and r.n_fallbacks <= 2
    # the invariant both check: the wall depth of the last line, march vs shooting
    assert r.Y_w_end == pytest.approx(math.exp(r.z_max) * r.eta_end,
                                      rel=rm.WALL_DEPTH_CHECK + 10 * RTOL_REF)


@pytest.mark.slow
def test_reference_cost_guard():
    # at 22.6°, rtol 1e-6 (observed: 18 outer steps, 138 shootings, 150 traces, 120 RHS
    # evaluations per trace, no fallback)
    r = ref(22.6)
    assert r.n_steps_a + r.n_steps_b < 30
    assert r.n_traces < 1.3 * r.n_shootings
    assert r.nfev < 200 * r.n_traces
    assert r.n_fallbacks <= 1


@pytest.mark.parametrize("theta", [20.0, 33.0])
def test_reference_outside_range(theta):
    r = rm.solve_rough(theta)
    assert r.status == "no_steady_flow" and not r.success
    assert math.isnan(r.h_max)


# ------------------------------------------------------------ the solution
# The paper's statements, on the stored quadrature table, the reference and the package
# (solve_channel at its defaults, which test_matching_vs_quadrature.py holds to the table).

@pytest.mark.parametrize("theta", sorted(TABLE_REF))
def test_h_max_exceeds_constant_friction_dead_zone(theta):
    # end of Sect. 4.2.2: "the depth of the flow h_max is greater than the depth of the
    # flow zone obtained in the constant friction case Λa" (Eq. 14, R = tan θ/μs)
    q = TABLE_REF[theta]
    a = TABLE["half_width"]
    Lam = float(hp.Lambda(mp.mpf(tan_deg(theta)) / mp.mpf("0.38")))
    assert q["h_max"] > Lam * a
    assert q["h_max"] > q["h_bagnold"]
    if theta in REF_THETAS:
        r = package(theta)
        assert r.h_max > Lam * a and r.h_max > r.h_bagnold


@pytest.mark.slow
@pytest.mark.parametrize("theta", REF_THETAS)
def test_psi_decreases_to_minus_infinity(theta):
    # dψ/d ln h = B - 1/2 < 0 below h_B, ψ = ψ* at h_B, -∞ at h_max; on the reference's
    # march and the package's profile
    r = ref(theta)
    z, v = r.profile[:, 0], r.profile[:, 1]
    assert z[0] == r.z_B and z[-1] == r.z_max and v[-1] == 0.0
    assert v[0] == pytest.approx(r.v_star, rel=1e-15)
    assert np.all(np.diff(z) > 0.0) and np.all(np.diff(v) < 0.0)
    # B = 1/2 at h_B: the slope dv/dz starts from 0
    slope = np.diff(v) / np.diff(z)
    assert abs(slope[0]) < 0.01 * abs(slope).max()
    p = package(theta)
    h, psi = p.profile_h, p.profile_psi
    bag = h < p.h_bagnold
    assert np.all(psi[bag] == psi[0])
    assert psi[0] == pytest.approx(math.log(r.v_star), rel=1e-12)
    assert np.all(np.diff(psi[~bag]) < 0.0) and psi[-1] == -np.inf
    # (the profile's last depth and h_max are two exponentials of z_max: 1 ulp apart at
    # μ2 - tanθ = 1e-4)
    assert h[-1] == pytest.approx(p.h_max, rel=1e-15)


@pytest.mark.slow
def test_psi_decreases_on_the_quadrature_march():
    q = qm.rough(22.6)
    v = q["v"]
    assert v[0] == q["v_star"] and v[-1] == 0.0
    assert np.all(np.diff(v) < 0.0)
    assert q["psi"][-1] == -np.inf and q["psi"][0] == pytest.approx(-0.5 * math.log(q["H_star"]))
    z = np.log(q["h"] / 0.05)
    slope = np.diff(v) / np.diff(z)
    assert abs(slope[0]) < 0.01 * abs(slope).max()
    # Fig. 10 on the quadrature march (w is the fine run; w_wall_surface is extrapolated)
    y, w = q["y_wall"], q["w_axis"]
    assert y[0] == 0.0 and w[0] == pytest.approx(q["w_wall_surface"], rel=TOL_QUAD)
    assert np.all(np.diff(y) > 0.0) and np.all(np.diff(w) < 0.0)
    assert w[-1] == 0.0
    assert 0.0 < y[-1] < q["h_max"]


@pytest.mark.slow
@pytest.mark.parametrize("theta", REF_THETAS)
def test_fig10_wall_slip_profile(theta):
    # Fig. 10: the wall slip velocity decreases with depth, from w(±a, 0) = w(0, h_B) at the
    # surface (the circle) to 0 at the tangency depth of the line from (0, h_max)
    r = ref(theta)
    W, Y = r.profile[:, 2], r.profile[:, 3]
    assert W[0] == 0.0 and Y[0] == 0.0 and W[-1] == r.W_max
    assert np.all(np.diff(W) > 0.0) and np.all(np.diff(Y) > 0.0)
    assert 0.0 < Y[-1] < math.exp(r.z_max)
    p = package(theta)
    y, w = p.wall_y, p.wall_w
    assert y[0] == 0.0 and w[0] == pytest.approx(p.w_wall_surface, rel=1e-12)
    assert np.all(np.diff(y) > 0.0) and np.all(np.diff(w) < 0.0) and w[-1] == 0.0
    assert 0.0 < y[-1] < p.h_max
    # the wall depth of the last line, package vs reference
    assert y[-1] == pytest.approx(p.half_width * Y[-1], rel=1e-4)
    # centre-line velocity above h_B: the wall slip plus the Bagnold profile (Eq. 37), with
    # C and h_B of the 30-digit no-slip computation; within the claimed accuracy of V_max
    ns = hp.noslip(theta)
    bag = p.profile_h < p.h_bagnold
    with mp.workdps(30):
        w37 = [float(2 * ns["C"] / 3 * (ns["h_bagnold"] ** mp.mpf(1.5) - mp.mpf(x) ** mp.mpf(1.5)))
               for x in p.profile_h[bag]]
    assert bag.sum() > 10
    assert np.max(np.abs(p.profile_w[bag] - p.w_wall_surface - w37)) < p.rel_accuracy * p.v_max


@pytest.mark.parametrize("theta", sorted(TABLE_REF))
def test_slip_adds_flux(theta):
    # with slip, the Bagnold zone moves faster and the matching zone flows too (the no-slip
    # solution: test_bagnold.py holds it to the 30-digit computation)
    ns = api.solve_channel(theta, wall="no-slip")
    q = TABLE_REF[theta]
    assert q["q"] > ns.q
    assert q["v_max"] > ns.v_max
