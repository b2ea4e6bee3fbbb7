"""Rough wall: the matching zone by nested shooting (Sect. 4.2.2), hard cases and invariants.

The end-to-end scalars are checked against the independent quadrature computation in
``tests/quad_matching.py`` by ``test_matching_vs_quadrature.py``; here each ingredient is
checked on its own against the 30-digit quadrature of single lines (``highprec_lines``).
"""

import math

import highprec as hp
import highprec_lines as hpl
import mpmath as mp
import numpy as np
import pytest

from granflow_fast import api
from granflow_fast.physics import characteristics as ch
from granflow_fast.physics import matching as mz
from granflow_fast.rheology import JopLaw, builtin_Jn_I

LAW = JopLaw()
P = LAW.params
T22 = math.tan(math.radians(22.6))
_REF = {}


def _tangency_ref(H, B):
    key = (H, B)
    if key not in _REF:
        _REF[key] = tuple(float(x) for x in hpl.tangency(H, T22, B, hp.MpJop()))
    return _REF[key]


def _xi_t(delta, v, rtol):
    st, xi, eta, area, nfev = mz.builtin_xi_t(delta, v, T22, P, rtol)
    return st, (xi, eta, area, nfev)


@pytest.mark.slow  # mpmath line tangencies
@pytest.mark.parametrize("delta", [1e-2, 1e-4, 1e-6, 1e-8])
@pytest.mark.parametrize("rtol", [1e-6, 1e-9, 1e-12])
def test_just_below_the_bagnold_zone(delta, rtol):
    # h just above h_B: β -> β*, the tangency point rises to the free surface (η_t ∝ δ)
    H = 65.76456233894375  # ~H*
    v = 1 / math.sqrt(H)
    bs = ch.builtin_beta_star(v, T22, P)
    st, out = _xi_t(delta, v, rtol)
    assert st == ch.OK
    X_t, Y_t = _tangency_ref(H, (bs - delta) / v)
    assert out[0] * H == pytest.approx(X_t, rel=30 * rtol + 1e-12)
    # Y_t -> 0 like δ: relative accuracy of the small η_t is limited by the absolute accuracy
    # of the trace (atol = 1e-3 rtol in units of H)
    assert abs(out[1] * H - Y_t) <= 30 * rtol * H * 1e-3 + 30 * rtol * Y_t + 1e-12 * H


def test_tangency_depth_vanishes_linearly_at_the_surface():
    H = 65.76456233894375
    v = 1 / math.sqrt(H)
    etas = [_xi_t(d, v, 1e-12)[1][1] for d in (1e-4, 1e-5)]
    assert etas[0] / etas[1] == pytest.approx(10.0, rel=2e-3)


@pytest.mark.slow  # mpmath line tangencies
@pytest.mark.parametrize("H", [1e4, 1e8, 1e12])
def test_deep_lines_are_finite_in_beta_v(H):
    # h -> h_max: H -> ∞ and B -> -∞ with β = B/sqrt(H) finite.  In (β, v) the trace is the
    # same computation for any H, and the limit v = 0 exists; compare with the 30-digit
    # quadrature in (B, H), where the terms of Eq. 26 cancel to ~12 digits at H = 1e12.
    v = 1 / math.sqrt(H)
    beta = -0.05
    bs = ch.builtin_beta_star(v, T22, P)
    st, out = _xi_t(bs - beta, v, 1e-11)
    assert st == ch.OK
    X_t, Y_t = _tangency_ref(H, beta / v)
    assert out[0] * H == pytest.approx(X_t, rel=1e-8)
    assert out[1] * H == pytest.approx(Y_t, rel=1e-8)


def test_limit_line_at_v_zero():
    # the line at v = 0 (H = ∞) is the limit of the lines at v -> 0
    beta = -0.05
    res = []
    for v in (0.0, 1e-6, 1e-4):
        bs = ch.builtin_beta_star(v, T22, P)
        st, out = _xi_t(bs - beta, v, 1e-11)
        assert st == ch.OK
        res.append(out[0])
    assert res[1] == pytest.approx(res[0], rel=1e-5)
    assert abs(res[2] - res[0]) > abs(res[1] - res[0])


@pytest.mark.parametrize("delta", [1e-12, 1e-14])
def test_c0_is_cancellation_free(delta):
    # Just below the Bagnold zone the tangency depth is the root of F/H = c0 + η tanθ +
    # 2βη^{3/2}Jn(I) (the phase-2 event, located on u = sqrt(η) to a few ulps), so it is as
    # accurate as c0 = F(0)/H.  xi_t forms c0 = 2 Jn(I_H) δ; the printed form
    # μ(I_H) - tanθ - 2βJn(I_H) cancels its O(0.1) terms down to δ and carries an error
    # ~eps/δ relative.  Compare the kernel's η_t with the 40-digit root of Eq. 26 for the
    # line β = β*(v) - δ, with β* formed in mpmath.
    H = 65.76456233894375
    v = 1 / math.sqrt(H)
    st, out = _xi_t(delta, v, 1e-10)
    assert st == ch.OK
    with mp.workdps(40):
        law = hp.MpJop()
        Hm = 1 / mp.mpf(v) ** 2
        t = mp.mpf(T22)
        B = hp.B_star(Hm, t, law) - mp.mpf(delta) / mp.mpf(v)
        Y_t = mp.findroot(lambda Y: hpl._F(Y, Hm, t, B, law), (mp.mpf(0), 100 * delta * Hm),
                          solver="anderson")
        eta_ref = float(Y_t / Hm)
    assert 0 < eta_ref < 10 * delta  # the tangency is at the free surface
    # measured: within 1.3e-10 for δ = 1e-10 ... 1e-15
    assert out[1] == pytest.approx(eta_ref, rel=1e-9)
    # the printed form of c0, in double precision, is off by far more (measured 7e-6 at
    # δ = 1e-12, 2e-4 at 1e-14)
    bs = ch.builtin_beta_star(v, T22, P)
    Jn = builtin_Jn_I(0.28 * v, P)
    direct = float(LAW.mu_of_I(0.28 * v)) - T22 - 2 * (bs - delta) * Jn
    assert abs(direct / (2 * Jn * delta) - 1) > 1e-7


@pytest.mark.parametrize("theta", [20.85, 22.6, 28.0, 32.6])
def test_h_max_deeper_than_constant_friction_dead_zone(theta):
    # Sect. 4.2.2, last remark: h_max > Λ a with Λ of Eq. 14 at R = tanθ/μs
    r = api.solve_channel(theta, profiles=False)
    assert r.status == "ok"
    assert r.h_max_over_a > r.Lambda_mu_s
    assert r.h_max > r.h_bagnold


@pytest.mark.parametrize("theta", [22.6, 31.0])
def test_rtol_convergence_of_h_max(theta):
    # the march is regular at h_max (event v = 0): h_max converges with rtol, no plateau
    vals = {rt: api.solve_channel(theta, rtol=rt, profiles=False) for rt in (1e-5, 1e-7, 1e-9)}
    best = vals[1e-9]
    for rt in (1e-5, 1e-7):
        for name in ("h_max", "v_max", "q", "w_wall_surface"):
            assert abs(getattr(vals[rt], name) / getattr(best, name) - 1) < 30 * rt, (rt, name)


def test_profiles_are_consistent():
    r = api.solve_channel(22.6)
    h, w = r.profile_h, r.profile_w
    assert h[0] == 0.0 and w[0] == pytest.approx(r.v_max, rel=1e-14)
    assert h[-1] == pytest.approx(r.h_max, rel=1e-14) and w[-1] == 0.0
    assert np.all(np.diff(h) > 0) and np.all(np.diff(w) < 0)
    # continuous at h_B, where the wall sliding velocity at the surface is reached
    assert np.interp(r.h_bagnold, h, w) == pytest.approx(r.w_wall_surface, rel=1e-6)
    # wall profile (Fig. 10): from w_wall_surface at y = 0 down to 0 at the h_max line's tangency
    y, ww = r.wall_y, r.wall_w
    assert y[0] == 0.0 and ww[0] == pytest.approx(r.w_wall_surface, rel=1e-12)
    assert np.all(np.diff(y) > 0) and ww[-1] == 0.0
    assert y[-1] < r.h_max


def test_axis_profile_obeys_eq29():
    # dw/dh = φ(h) = -C0 sqrt(h) e^ψ and in the Bagnold zone e^ψ = 1/sqrt(H*) (Eq. 32), with
    # H* of the 30-digit computation.  The divided difference of the profile over [h-, h+]
    # is then exactly -C0 e^ψ (2/3)(h+^{3/2} - h-^{3/2})/(h+ - h-) (no O(Δh²) truncation):
    # what remains is rounding, ~eps |w| / |Δw| ~ 1e-14, and H* (1e-15), so 1e-10.
    r = api.solve_channel(25.0)
    C0 = 0.28 / r.diameter * math.sqrt(r.g * math.cos(math.radians(25.0)))
    v_star = float(1 / mp.sqrt(hp.noslip(25.0)["H_star"]))
    h, w = r.profile_h, r.profile_w
    inside = np.nonzero((h > 0.1 * r.h_bagnold) & (h < 0.9 * r.h_bagnold))[0]
    assert inside.size > 20
    for k in inside:
        hm, hp_ = h[k - 1], h[k + 1]
        dw = (w[k + 1] - w[k - 1]) / (hp_ - hm)
        want = -C0 * v_star * 2 / 3 * (hp_**1.5 - hm**1.5) / (hp_ - hm)
        assert dw == pytest.approx(want, rel=1e-10)


@pytest.mark.parametrize("theta", [15.0, 33.0])
def test_rough_outside_range(theta):
    r = api.solve_channel(theta)
    assert r.status == "no_steady_flow"


def test_fig11_slopes_near_mu2():
    # Fig. 11: slopes 0.991, 0.994, 0.997 μ2: the surface velocity grows faster than the bulk
    vs, ws = [], []
    for f in (0.991, 0.994, 0.997):
        r = api.solve_channel(math.degrees(math.atan(f * 0.64)), profiles=False)
        assert r.status == "ok"
        vs.append(r.v_max)
        ws.append(r.w_wall_surface)
    assert vs[0] < vs[1] < vs[2]
    assert (vs[2] - ws[2]) / (vs[0] - ws[0]) > 1.0
