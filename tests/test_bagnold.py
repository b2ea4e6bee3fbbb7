"""The no-slip Bagnold zone (Sect. 4.2.1, App. B) against an independent 30-digit computation.

``highprec`` evaluates the same quantities by mpmath quadrature of the Y-integrals of the first
integral (Eqs. 26–27) with a bracketing root finder: no ODE, no closed form of J.
"""

import math

import highprec as hp
import highprec_lines as hpl
import mpmath as mp
import numpy as np
import pytest
from numba import njit

from granflow_fast import api
from granflow_fast.physics import characteristics as ch
from granflow_fast.rheology import CustomLaw, JopLaw, LinearLaw, builtin_J

SCALARS = ["H_star", "psi_star", "B_max_at_H_star", "h_bagnold", "L_theta", "surface_slope",
           "v_max", "q", "q_paper"]
# θ = 20.85° is the paper's tanθ -> μs case (X ~ 1e7); 32.6° has μ2 - tanθ = 5e-4 (H* ~ 5e-6)
THETAS = [20.85, 21.0, 22.6, 25.0, 28.0, 31.0, 32.5, 32.6]


EPS = np.finfo(float).eps


def rel_err(x, ref):
    return abs(x - float(ref)) / abs(float(ref))


@pytest.mark.parametrize("theta", THETAS)
def test_default_settings_within_1e8_of_high_precision(theta):
    r = api.solve_channel(theta, wall="no-slip")
    ref = hp.noslip(theta)
    assert r.status == "ok"
    for name in SCALARS:
        assert rel_err(getattr(r, name), ref[name]) < 1e-8, name
    assert rel_err(r.h_bagnold_over_a, ref["h_over_a"]) < 1e-8


@pytest.mark.parametrize("theta", [20.85, 22.6, 32.6])
@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8, 1e-10, 1e-12])
def test_error_scales_with_rtol(theta, rtol):
    # the free-surface approach is where a naive forward trace fails; here the error must
    # stay a modest multiple of rtol at every tolerance
    r = api.solve_channel(theta, wall="no-slip", rtol=rtol)
    ref = hp.noslip(theta)
    assert r.status == "ok"
    for name in ("h_bagnold", "L_theta", "q", "v_max"):
        assert rel_err(getattr(r, name), ref[name]) < 100 * rtol + 1e-13, name
    # H* comes from a root finder, independent of rtol
    assert rel_err(r.H_star, ref["H_star"]) < 1e-12


def test_near_mu_s_large_X():
    # tanθ -> μs+: H* -> ∞; the paper: X reaches order 1e7 at θ = 20.85°
    r = api.solve_channel(20.85, wall="no-slip")
    X_s = r.H_star / r.h_bagnold_over_a
    assert 1e6 < X_s < 1e8
    assert r.H_star > 1e5


def test_near_mu_2_small_H():
    # tanθ -> μ2-: H* -> 0 with cancellation in the printed Eq. 26 form.  The input tanθ
    # itself is only known to eps*μ2 absolutely, so the condition number of H* in tanθ,
    # ~ 2 μ2 / (μ2 - tanθ), limits any method; we use θ with μ2 - tanθ ≈ 1e-6.
    theta = math.degrees(math.atan(0.64 - 1e-6))
    r = api.solve_channel(theta, wall="no-slip")
    ref = hp.noslip(theta)
    assert r.status == "ok"
    assert r.H_star < 1e-10
    cond = 2 * 0.64 / (0.64 - r.tan_theta)
    for name in ("H_star", "h_bagnold", "L_theta", "v_max", "q"):
        assert rel_err(getattr(r, name), ref[name]) < 1e-8 + 10 * cond * 2.2e-16, name


@pytest.mark.parametrize("theta", [15.0, 20.8, 32.62, 33.0, 60.0])
def test_outside_range_is_no_steady_flow(theta):
    r = api.solve_channel(theta, wall="no-slip")
    assert r.status == "no_steady_flow"
    assert math.isnan(r.H_star)


def test_L_theta_range_and_h_bagnold_limits():
    # App. B: 1 <= L_θ <= 1.025; Fig. 5: h_B -> 0 as tanθ -> μ2 (Eq. 33)
    thetas = np.degrees(np.arctan(np.linspace(0.3805, 0.6399, 40)))
    L = np.array([api.solve_channel(t, wall="no-slip").L_theta for t in thetas])
    hb = np.array([api.solve_channel(t, wall="no-slip").h_bagnold_over_a for t in thetas])
    assert np.all(L >= 1.0) and np.all(L <= 1.025)
    assert hb.max() > 0.15
    # both ends: h_B/a -> 0 like sqrt(distance to the end of the range)
    for end, sign in ((0.64, -1.0), (0.38, 1.0)):
        hb_e = [api.solve_channel(math.degrees(math.atan(end + sign * e)), wall="no-slip").h_bagnold_over_a
                for e in (1e-4, 1e-6)]
        assert hb_e[1] / hb_e[0] == pytest.approx(0.1, rel=2e-3)


def test_B_star_line_reaches_surface_with_zero_dX_ds():
    # Any H with B*(H) < B_max(H), not only H*: with B = B*(H) the line of Eqs. 22-24 ends on Y = 0
    law = JopLaw()
    mp_law = hp.MpJop()
    t = math.tan(math.radians(22.6))
    for H in (10.0, 65.0, 120.0):
        B = ch.builtin_B_star(H, t, law.params)
        st, kind, xi, eta, ell, area, nfev = ch.builtin_trace_line(t, B, H, 0.0, law.params, 1e-10, 0.5)
        assert st == ch.OK and kind == ch.REACHED_SURFACE and eta == 0.0
        # dX/ds = F -> 0 at the surface: F/(H η) = tanθ + 2B J(Y)/(H Y) (Eq. 26, c0 = 0) with
        # J(Y) ~ -Δμ Y^{5/2}/5 as Y -> 0, so F/(Hη) - tanθ ~ -(2BΔμ/5) sqrt(H) η^{3/2}: F = O(η)
        for eta_small in (1e-6, 1e-9):
            v = 1 / math.sqrt(H)
            fe = ch.builtin_f_over_eta(eta_small, t, B * v, v, 0.0, law.params)
            with mp.workdps(30):
                Y = mp.mpf(eta_small) * H
                dev = 2 * mp.mpf(B) * hp.J(Y, mp_law) / (H * Y)  # 30 digits, by quadrature
            assert fe - t == pytest.approx(float(dev), rel=1e-9, abs=4 * EPS * t)
            lead = -2 * B * 0.26 / 5 * math.sqrt(H) * eta_small**1.5
            assert float(dev) == pytest.approx(lead, rel=3 * math.sqrt(eta_small * H))


def test_B_above_B_max_does_not_rise():
    # right of the no-solution boundary of Fig. 4: the line from (0, H) bends down (status, no hang)
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    H = 300.0
    B = ch.builtin_B_star(H, t, law.params)
    assert B > ch.builtin_B_max(H, t, law.params)
    st, *_ = ch.builtin_trace_line(t, B, H, 0.0, law.params, 1e-10, 0.5)
    assert st == ch.DOES_NOT_RISE


def _ulps(x, k):
    """x moved by k ulps (k < 0: down)."""
    for _ in range(abs(k)):
        x = np.nextafter(x, math.copysign(math.inf, k))
    return x


@pytest.mark.parametrize("H", [5.0, 65.0, 1000.0, 1e6])  # B_max > B* below the cross of Fig. 4
@pytest.mark.parametrize("k", [0, 1, 4])
def test_B_at_and_just_above_B_max_does_not_rise(H, k):
    # Eq. 24 at the start: dα/ds = 0 at B = B_max, and then α = 0, η = 1 for ever (the
    # right-hand side does not depend on ξ): the line runs along its start depth and never
    # rises; above B_max it bends down.  Both are a status, at once (no integration).
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    Bm = ch.builtin_B_max(H, t, law.params)
    B = _ulps(Bm, k)
    c0 = -2.0 * builtin_J(H, law.params) / H**2 * (B - ch.builtin_B_star(H, t, law.params))
    st, kind, *vals, nfev = ch.builtin_trace_line(t, B, H, c0, law.params, 1e-10, 0.5)
    assert st == ch.DOES_NOT_RISE and kind == -1
    assert all(math.isnan(x) for x in vals) and nfev == 0


def test_B_one_ulp_below_B_max_rises_far_out():
    # left of the cross (B_max < B*), one ulp below B_max the line still rises, after the
    # longest horizontal run: X_t ~ c log(1/δ) (test_B_close_to_B_max) exceeds the one at
    # δ = 1e-8, and the step size does not collapse near the saddle
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    H = 1000.0
    Bm = ch.builtin_B_max(H, t, law.params)
    Bs = ch.builtin_B_star(H, t, law.params)
    D = -2.0 * builtin_J(H, law.params)
    xs = []
    for B in (_ulps(Bm, -1), Bm - 1e-8):
        st, kind, xi, eta, ell, area, nfev = ch.builtin_trace_line(
            t, B, H, D / H**2 * (B - Bs), law.params, 1e-10, 0.5)
        assert st == ch.OK and kind in (ch.TANGENT_PHASE1, ch.TANGENT_PHASE2)
        assert nfev < 20_000
        xs.append(xi)
    # log(1e-8 / 1 ulp) ~ 18: some 18 c/H = 70 further out, c ~ 4e3
    assert 40 < xs[0] - xs[1] < 110


def test_printed_B_star_does_not_reach_surface():
    # docs/paper-notes.md §3: the printed Eq. 28 (no factor I) gives a different B; the line then
    # meets a wall tangentially below the surface (F(0) < 0) instead of reaching it
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    H = 65.0
    B_ours = ch.builtin_B_star(H, t, law.params)
    B_printed = hpl.B_star_printed(H, t, hp.MpJop())
    assert abs(float(B_printed) - B_ours) > 0.1
    D = -2.0 * builtin_J(H, law.params)
    c0 = D / H**2 * (float(B_printed) - B_ours)
    assert c0 < 0  # F(0) < 0
    st, kind, xi, eta, *_ = ch.builtin_trace_line(t, float(B_printed), H, c0, law.params,
                                                  1e-10, 0.5)
    assert st == ch.OK and kind in (ch.TANGENT_PHASE1, ch.TANGENT_PHASE2)
    # the tangency point, against the 30-digit quadrature of Eqs. 26-27 for this B
    X_t, Y_t = (float(x) for x in hpl.tangency(H, t, float(B_printed), hp.MpJop()))
    assert 0 < Y_t < H
    assert xi * H == pytest.approx(X_t, rel=100 * 1e-10)
    assert eta * H == pytest.approx(Y_t, rel=100 * 1e-10)


def test_dalpha_ds_vanishes_at_B_max():
    # Eq. 24 at the start (Y = H, α = 0): zero exactly when B = B_max (our Eq. 25), and of the
    # sign of B_max - B otherwise.  The printed Eq. 25 (no factor I) does not make it vanish.
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    rhs = ch.BUILTIN.rhs_char
    y = np.array([0.0, 0.0, 0.0, 0.0, 0.0])  # (ξ, ζ = 1 - η, α, ℓ, area) at the start
    dy = np.zeros(5)
    for H in (5.0, 65.0, 1000.0):
        Bm = ch.builtin_B_max(H, t, law.params)
        v = 1 / math.sqrt(H)  # the kernels take β = B v and v = 1/sqrt(H)
        rhs(0.0, y, dy, t, Bm * v, v, 0.0, 0.5, law.params)
        assert abs(dy[2]) < 1e-14
        rhs(0.0, y, dy, t, (Bm - 1e-3) * v, v, 0.0, 0.5, law.params)
        assert dy[2] > 0
        rhs(0.0, y, dy, t, (Bm + 1e-3) * v, v, 0.0, 0.5, law.params)
        assert dy[2] < 0
        B_printed = float(hpl.B_max_printed(H, t, hp.MpJop()))
        rhs(0.0, y, dy, t, B_printed * v, v, 0.0, 0.5, law.params)
        assert abs(dy[2]) > 1e-3


_TANGENCY_REF = {}


def _hp_tangency(H, t, B):
    key = (H, t, B)
    if key not in _TANGENCY_REF:
        _TANGENCY_REF[key] = tuple(float(v) for v in hpl.tangency(H, t, B, hp.MpJop()))
    return _TANGENCY_REF[key]


@pytest.mark.slow  # mpmath line tangencies
@pytest.mark.parametrize("delta", [1e-2, 1e-4, 1e-6, 1e-8])
@pytest.mark.parametrize("rtol", [1e-6, 1e-8, 1e-10, 1e-12])
def test_B_close_to_B_max(delta, rtol):
    # Where B_max < B* (left of the cross in Fig. 4) a line with B = B_max - δ runs nearly
    # horizontally for a long way before it turns up to the wall tangency, and X_t grows like
    # c log(1/δ).  Compare with the 30-digit quadrature of Eqs. 26-27 (highprec_lines).
    # The double-precision input B = B_max - δ carries an error ~eps |B|, which moves X_t by
    # c eps |B| / δ: that conditioning term is part of the bound (docs/stability.md).
    law = JopLaw()
    t = math.tan(math.radians(22.6))
    H = 1000.0
    Bm = ch.builtin_B_max(H, t, law.params)
    Bs = ch.builtin_B_star(H, t, law.params)
    assert Bm < Bs
    B = Bm - delta
    D = -2.0 * builtin_J(H, law.params)
    c0 = D / H**2 * (B - Bs)
    st, kind, xi, eta, ell, area, nfev = ch.builtin_trace_line(t, B, H, c0, law.params, rtol, 0.5)
    assert st == ch.OK and kind in (ch.TANGENT_PHASE1, ch.TANGENT_PHASE2)
    X_t, Y_t = _hp_tangency(H, t, B)
    X_10, _ = _hp_tangency(H, t, Bm - 10 * delta)
    c = (X_t - X_10) / math.log(10.0)
    assert 4e3 < c < 6e3  # X_t ~ c log(1/δ)
    cond = c * 4 * 2.2e-16 * abs(B) / delta / X_t
    assert abs(xi * H / X_t - 1) < 100 * rtol + 10 * cond
    assert abs(eta * H / Y_t - 1) < 100 * rtol + 10 * cond
    assert nfev < 20_000  # cost guard: no step-size collapse near the saddle


def test_linear_law_closed_form_H_star():
    # μ = μs + b I: B*(H) = 1/2 gives sqrt(H*) = 4 b I_ref / (3 (tanθ - μs))
    law = LinearLaw(0.38, 0.5, 0.7)
    theta = 25.0
    r = api.solve_channel(theta, wall="no-slip", law=law)
    t = math.tan(math.radians(theta))
    assert r.status == "ok"
    assert r.H_star == pytest.approx((4 * 0.5 * 0.7 / (3 * (t - 0.38))) ** 2, rel=1e-12)
    ref = hp.noslip(theta, law=hp.MpLinear("0.38", "0.5", "0.7"))
    for name in ("h_bagnold", "L_theta", "q", "v_max"):
        assert rel_err(getattr(r, name), ref[name]) < 1e-8, name
    assert r.surface_slope == -math.inf


@pytest.mark.parametrize("theta", [22.6, 28.0, 32.5])
def test_flux_exact_vs_paper(theta):
    # q, the integral of w over the Bagnold zone (docs/paper-notes.md §6), against two
    # independent computations: a direct 2-D quadrature of w(x, y) over the cross-section
    # (flux_2d: dblquad on the scipy reference's line, ~1e-10 from the 30-digit q), and the
    # 30-digit ratio q / q_paper = 2 A_s / (X_s H* L_θ) of highprec (1.4527425424 at 22.6°:
    # Eq. 39 underestimates the flux by some 30 %)
    from granflow_fast.reference import bagnold as refb

    r = api.solve_channel(theta, wall="no-slip")
    ref = hp.noslip(theta)
    assert r.q == pytest.approx(refb.flux_2d(refb.solve_noslip(theta)), rel=1e-8 + 1e-9)
    assert r.q / r.q_paper == pytest.approx(float(ref["q_ratio"]), rel=1e-8)


@pytest.mark.parametrize("theta", [21.0, 25.0, 32.6])
def test_profile_is_eq37(theta):
    # w(0, h) = (2/3) C (h_B^{3/2} - h^{3/2}) at every point of the axis profile (Eq. 37),
    # with C and h_B of the 30-digit computation.  Bound: the claimed 1e-8 of V_max, plus
    # the slope |dw/dh| <= (3/2) V_max / h_B times the claimed 1e-8 h_B of the depths
    r = api.solve_channel(theta, wall="no-slip")
    ref = hp.noslip(theta)
    h = r.profile_h
    assert h[0] == 0.0 and h.size == api.N_PROFILE and np.all(np.diff(h) > 0)
    assert rel_err(h[-1], ref["h_bagnold"]) < 1e-8
    with mp.workdps(30):
        w_ref = [float(2 * ref["C"] / 3 * (ref["h_bagnold"] ** mp.mpf(1.5) - mp.mpf(x) ** mp.mpf(1.5)))
                 for x in h]
    v_max = float(ref["v_max"])
    assert np.max(np.abs(r.profile_w - w_ref)) < 2.5e-8 * v_max
    assert r.profile_w[-1] == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(theta_deg=float("nan")), "theta_deg"),
        (dict(theta_deg=22.6, half_width=-1.0), "half_width"),
        (dict(theta_deg=22.6, diameter=0.0), "diameter"),
        (dict(theta_deg=22.6, g=float("inf")), "g"),
        (dict(theta_deg=22.6, rtol=1.0), "rtol"),
        (dict(theta_deg=22.6, wall="slippery"), "wall"),
    ],
)
def test_bad_input(kwargs, match):
    kwargs.setdefault("wall", "no-slip")
    with pytest.raises(ValueError, match=match):
        api.solve_channel(**kwargs)


def test_bad_law_parameters():
    with pytest.raises(ValueError, match="mu_2 must be > mu_s"):
        api.solve_channel(22.6, wall="no-slip", law=JopLaw(0.5, 0.5))


@njit
def _jop_mu(I, p):
    return p[0] + (p[1] - p[0]) * I / (p[2] + I)


@njit
def _jop_dmu(I, p):
    return (p[1] - p[0]) * p[2] / (p[2] + I) ** 2


@pytest.mark.slow  # a custom law's kernels compile in every process (~40 s)
def test_custom_law_generic_path_matches_builtin():
    # the same Jop law through the generic path (user functions, Jn by Gauss-Kronrod quadrature)
    custom = CustomLaw(_jop_mu, _jop_dmu, params=(0.38, 0.64, 0.28), I_ref=0.28, mu_inf=0.64)
    assert custom.tan_range == (0.38, 0.64)
    for theta in (21.0, 25.0, 32.0):
        a = api.solve_channel(theta, wall="no-slip", law=custom)
        b = api.solve_channel(theta, wall="no-slip")
        assert a.status == "ok"
        for name in ("H_star", "h_bagnold", "L_theta", "v_max", "q", "B_max_at_H_star"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-10), name


def test_custom_law_rejects_bad_functions():
    with pytest.raises(TypeError, match="njit"):
        CustomLaw(lambda I, p: 0.4, _jop_dmu)
    with pytest.raises(ValueError, match="dmu_dI > 0"):
        CustomLaw(_jop_mu, _jop_dmu, params=(0.64, 0.38, 0.28))
