"""The rough-wall engine (issue 13): the traces with sensitivities, the Newton shooting and its
derivatives, the end of the march, the first step, the work counters and the profiles.

The end-to-end scalars against the independent quadrature computation are in
``test_matching_vs_quadrature.py``; here each part is checked on its own, against
``quad_matching`` (quadrature lines, no ODE) or central differences of the traces.
"""

import math

import numpy as np
import pytest
import quad_matching as qm

from granflow_fast import api
from granflow_fast.physics import characteristics as ch
from granflow_fast.physics import matching as mz
from granflow_fast.physics import tangency as tg
from granflow_fast.rheology import JopLaw

P = JopLaw().params


def _tan(theta):
    return math.tan(math.radians(theta))


def _v_star(theta):
    H, st = ch.builtin_H_star(_tan(theta), P)
    assert st == ch.OK
    return 1.0 / math.sqrt(H)


# Lines (θ, δ, v/v*): tangent just below the surface (δ small, phase 2), in mid-zone, deep
# lines near the end of the flow (v -> 0), a line tangent in phase 1 (η_t > 1/2) near μ2, and
# the limit line v = 0.
LINES = [(22.6, 1e-3, 0.9), (22.6, 0.15, 0.75), (22.6, 0.05, 0.5), (22.6, 0.42, 0.003),
         (32.0, 2.338, 0.002), (28.0, 0.6, 0.0)]


def _trace(theta, delta, v, rtol):
    out = np.zeros(tg.N_OUT)
    st = tg.builtin_trace_tangency(_tan(theta), delta, v, P, rtol, out)
    return st, out


@pytest.mark.parametrize("theta, delta, frac", LINES)
@pytest.mark.parametrize("rtol", [1e-8, 1e-11])
def test_trace_against_quadrature(theta, delta, frac, rtol):
    # ξ_t, η_t and the area of one line against graded Gauss quadrature of the first integral
    v = frac * _v_star(theta)
    st, out = _trace(theta, delta, v, rtol)
    assert st == ch.OK
    xi, eta, area = qm.xi_t(theta, delta, v)
    assert out[tg.XI] == pytest.approx(xi, rel=50 * rtol)
    # η_t is the root of the closed-form first integral: exact to rounding
    assert out[tg.ETA] == pytest.approx(eta, rel=1e-12, abs=1e-15)
    assert out[tg.AREA] == pytest.approx(area, rel=50 * rtol)


def test_phase1_tangency_is_reached():
    # the line of LINES[4] is tangent above η = 1/2, in phase 1 (w = sqrt(1 - η))
    theta, delta, frac = LINES[4]
    st, out = _trace(theta, delta, frac * _v_star(theta), 1e-10)
    assert st == ch.OK and out[tg.KIND] == ch.TANGENT_PHASE1 and out[tg.ETA] > 0.5


def _fd(theta, delta, v, which, slot, rel_step=1e-5, rtol=1e-13):
    h = rel_step * (delta if which == "delta" else max(v, 1e-3))
    vals = []
    for sgn in (1, -1):
        d, vv = (delta + sgn * h, v) if which == "delta" else (delta, v + sgn * h)
        st, out = _trace(theta, d, vv, rtol)
        assert st == ch.OK
        vals.append(math.log(out[tg.XI]) if slot == "G" else out[slot])
    return (vals[0] - vals[1]) / (2 * h)


@pytest.mark.parametrize("theta, delta, frac", [L for L in LINES if L[2] > 0])
def test_sensitivities_against_central_differences(theta, delta, frac):
    # the Newton derivative ∂r/∂δ of the residual r = ln ξ_t + z, the implicit-function
    # derivative ∂r/∂v, and ∂η_t, ∂A (first-order corrections of an accepted root)
    v = frac * _v_star(theta)
    st, out = _trace(theta, delta, v, 1e-12)
    assert st == ch.OK
    # central differences: truncation ~1e-10, trace noise ~1e-13/1e-5 relative
    assert out[tg.G_DELTA] == pytest.approx(_fd(theta, delta, v, "delta", "G"), rel=1e-6)
    assert out[tg.G_V] == pytest.approx(_fd(theta, delta, v, "v", "G"), rel=1e-6, abs=1e-7)
    assert out[tg.ETA_DELTA] == pytest.approx(_fd(theta, delta, v, "delta", tg.ETA), rel=1e-6)
    assert out[tg.ETA_V] == pytest.approx(_fd(theta, delta, v, "v", tg.ETA), rel=1e-6,
                                          abs=1e-9)
    assert out[tg.AREA_DELTA] == pytest.approx(_fd(theta, delta, v, "delta", tg.AREA),
                                               rel=1e-6)


def test_surface_line_has_infinite_newton_derivative():
    # δ = 0: the line reaches the surface; ξ_s - ξ_t ~ δ ln(1/δ), so ∂ ln ξ_t/∂δ = -inf there
    v = _v_star(22.6)
    st, out = _trace(22.6, 0.0, v, 1e-10)
    assert st == ch.OK and out[tg.KIND] == ch.REACHED_SURFACE and out[tg.ETA] == 0.0
    assert out[tg.G_DELTA] == -math.inf
    slopes = [(math.log(_trace(22.6, d, v, 1e-12)[1][tg.XI]) - math.log(out[tg.XI])) / d
              for d in (1e-4, 1e-6)]
    assert slopes[1] < slopes[0] < 0  # the difference quotient grows like ln(1/δ)


def test_beta_max_line_does_not_rise():
    v = 0.8 * _v_star(22.6)
    t = _tan(22.6)
    d_max = ch.builtin_beta_star(v, t, P) - ch.BUILTIN.beta_max(v, t, P)
    st, _ = _trace(22.6, d_max, v, 1e-10)  # β = β_max exactly
    assert st == ch.DOES_NOT_RISE


@pytest.mark.parametrize("theta", [22.6, 32.0])
def test_shooting_solves_the_residual(theta):
    # shoot_many's roots: a trace at the returned δ, much tighter, meets the wall
    t = _tan(theta)
    r = api.solve_channel(theta, rtol=1e-8)
    i = np.linspace(5, r.profile_h.size - 5, 6).astype(int)
    h, psi = r.profile_h[i], r.profile_psi[i]
    keep = h > r.h_bagnold * 1.01
    h, v = h[keep], np.exp(psi[keep])
    z = np.log(h / r.half_width)
    delta, eta = np.empty_like(z), np.empty_like(z)
    status = np.empty(z.size, np.int64)
    rtol_in = 1e-9
    mz.builtin_shoot_many(t, P, rtol_in, math.inf, v, z, delta, eta, status)
    assert np.all(status == ch.OK)
    for dl, vv, zz, et in zip(delta, v, z, eta):
        st, out = _trace(theta, dl, vv, 1e-12)
        assert abs(math.log(out[tg.XI]) + zz) < 10 * rtol_in
        assert et == pytest.approx(out[tg.ETA], rel=1e-6)


def _kernel(theta, rtol=api.DEFAULT_RTOL_ROUGH, dense=True, cfg=None):
    cfg = mz.DEFAULT_CFG.copy() if cfg is None else cfg
    return mz.builtin_solve_rough(_tan(theta), P, rtol, rtol * mz.INNER_RTOL_FACTOR, dense,
                                  cfg)


# tanθ - μs = 1e-3, mid-range, μ2 - tanθ = 1e-3
END_SLOPES = [math.degrees(math.atan(0.381)), 25.0, math.degrees(math.atan(0.639))]


@pytest.mark.parametrize("theta", END_SLOPES)
def test_end_of_the_march_is_regular(theta):
    # h_max is the end of part B's interval (s = sqrt(v) = 0 exactly), not an event or a clamp:
    # the last row is v = 0, and the steps do not collapse towards it
    st, sc, cn, steps, prof = _kernel(theta)
    assert st == ch.OK
    assert prof[-1, mz.P_V] == 0.0
    assert prof[-1, mz.P_Z] == sc[mz.S_ZMAX]
    s = np.sqrt(prof[::mz.PROFILE_SUB, mz.P_V])
    part_b = s[s <= math.sqrt(sc[mz.S_VSW]) * (1 + 1e-12)]
    ds = -np.diff(part_b)
    assert ds.size == steps[mz.K_STEPS_B]
    # the final step may be cut to land on s = 0; the one before it is a full step
    assert ds[-2] >= 0.5 * np.median(ds)
    assert np.all(ds > 0)


def test_first_step_at_the_fixed_point():
    # dv/dz = 0 at the fixed point: the first step comes from the curvature, probed once
    # (scipy's heuristic gave 1.6e-5 here); it is accepted and the steps grow from it
    st, sc, cn, steps, prof = _kernel(22.6)
    z = prof[::mz.PROFILE_SUB, mz.P_Z] - sc[mz.S_ZB]
    dz = np.diff(z)
    assert dz[0] > 1e-4
    assert 1.5 < dz[1] / dz[0] < 10.0
    assert steps[mz.K_REJ_A] == 0


@pytest.mark.parametrize("theta", [22.6, 32.0])
def test_profiles_from_the_march(theta):
    # profiles cost no shooting: the same scalars bit for bit, the same work
    a = api.solve_channel(theta, profiles=False)
    b = api.solve_channel(theta)
    for name in ("h_max", "v_max", "q", "w_wall_surface"):
        assert getattr(a, name) == getattr(b, name)
    assert (a.n_traces, a.nfev, a.n_shootings) == (b.n_traces, b.nfev, b.n_shootings)
    # the axis profile: w = 0 at h_max, V_max at the surface, decreasing with depth
    assert b.profile_w[-1] == 0.0 and b.profile_h[-1] == b.h_max
    assert b.profile_w[0] == pytest.approx(b.v_max, rel=1e-12)
    assert np.all(np.diff(b.profile_w) <= 0) and np.all(np.diff(b.profile_h) > 0)
    # the wall profile (from the march's dense output) against direct shootings
    t = _tan(theta)
    nb = api.N_PROFILE_BAGNOLD  # profile_h starts with the Bagnold zone's points
    i = np.arange(nb, b.profile_h.size - 2, 7)
    z = np.log(b.profile_h[i] / b.half_width)
    v = np.exp(b.profile_psi[i])
    delta, eta = np.empty_like(z), np.empty_like(z)
    st = np.empty(z.size, np.int64)
    mz.builtin_shoot_many(t, P, 1e-11, math.inf, v, z, delta, eta, st)
    j = i - nb
    # (the march carries y_t/a outside its error control; near h_B, where y_t -> 0 like δ,
    # its error is absolute, 2e-10 m here)
    np.testing.assert_allclose(b.wall_y[j], b.profile_h[i] * eta, rtol=1e-5,
                               atol=1e-6 * b.wall_y.max())


def test_work_is_counted_and_bounded():
    # a cost guard: about one trace per shooting, and no more than this many evaluations
    # (measured: 269 traces, 60k evaluations at the default rtol)
    r = api.solve_channel(22.6)
    assert r.n_shootings <= r.n_traces <= 1.3 * r.n_shootings
    assert r.nfev < 80_000
    assert r.n_fallbacks <= 3
    assert r.n_outer_steps < 50


def test_newton_without_iterations_falls_back_to_bracketing(monkeypatch):
    # no Newton iteration allowed: every shooting brackets, and the answer is the same
    cfg = mz.DEFAULT_CFG.copy()
    cfg[mz.G_NEWTON_MAX] = 0
    monkeypatch.setattr(mz, "DEFAULT_CFG", cfg)
    r = api.solve_channel(22.6, rtol=1e-7, profiles=False)
    monkeypatch.undo()
    ref = api.solve_channel(22.6, rtol=1e-7, profiles=False)
    assert r.status == "ok"
    assert r.n_fallbacks >= r.n_shootings - 10  # (a few shootings repeat the last root)
    assert r.h_max == pytest.approx(ref.h_max, rel=2 * r.rel_accuracy)


def test_outer_failure_is_a_status_with_no_numbers(monkeypatch):
    # a march cut to three steps cannot reach h_max: status "failed", NaN scalars
    cfg = mz.DEFAULT_CFG.copy()
    cfg[mz.G_OUTER_MAX_STEPS] = 3
    monkeypatch.setattr(mz, "DEFAULT_CFG", cfg)
    r = api.solve_channel(22.6)
    assert r.status == "failed"
    assert "did not reach the end of the flow" in r.message
    for name in ("h_max", "v_max", "q", "w_wall_surface", "h_bagnold", "H_star", "q_paper"):
        assert math.isnan(getattr(r, name))
    assert r.profile_h is None


@pytest.mark.slow  # the CustomLaw compiles its own (uncacheable) kernels: ~100 s
def test_custom_law_without_second_derivative_is_refused():
    from numba import njit

    from granflow_fast.rheology import CustomLaw

    @njit
    def mu(I, p):
        return 0.38 + 0.26 * I / (0.28 + I)

    @njit
    def dmu(I, p):
        return 0.26 * 0.28 / (0.28 + I) ** 2

    law = CustomLaw(mu, dmu, I_ref=0.28, mu_inf=0.64)
    with pytest.raises(ValueError, match="d2mu_dI2"):
        api.solve_channel(22.6, law=law)
