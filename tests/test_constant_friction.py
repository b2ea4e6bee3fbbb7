"""Constant friction (Sect. 3): the traced characteristic against the cycloid Eqs. 12–13 and Eq. 14."""

import math

import mpmath as mp
import numpy as np
import pytest

from granflow_fast import api
from granflow_fast.physics import constant_friction as cf

R_VALUES = [1 + 1e-4, 1 + 1e-3, 1.01, 1.09, 1.5, 2.0, 5.0, 50.0]


def lambda_mp(R):
    """Eq. 14 in 40-digit arithmetic (an independent evaluation of the closed form)."""
    with mp.workdps(40):
        R = mp.mpf(R)
        k = mp.sqrt(R * R - 1)
        return float((1 + R) / (1 + mp.acos(-1 / R) / k))


@pytest.mark.parametrize("R", R_VALUES)
@pytest.mark.parametrize("rtol", [1e-4, 1e-7, 1e-10, 1e-12])
def test_lambda_against_eq14(R, rtol):
    r = api.solve_deadzone(R, rtol=rtol)
    assert r.status == "ok"
    exact = lambda_mp(R)
    # global error of the trace is a modest multiple of rtol
    assert abs(r.Lambda - exact) <= 50 * rtol * exact
    assert r.Lambda_eq14 == pytest.approx(exact, rel=1e-13)


@pytest.mark.parametrize("R", R_VALUES)
def test_tangency_point_is_the_cycloid_point(R):
    # Eqs. 12-13 at ks = arccos(-1/R): X_t = (1 + arccos(-1/R)/k)/(1+R), Y_t = 1 - 1/R
    r = api.solve_deadzone(R, rtol=1e-12)
    k = math.sqrt((R - 1) * (R + 1))
    assert r.X_t == pytest.approx((1 + math.acos(-1 / R) / k) / (1 + R), rel=1e-9)
    assert r.Y_t == pytest.approx(1 - 1 / R, rel=1e-8, abs=1e-12)
    assert r.s_t == pytest.approx(math.acos(-1 / R) / k, rel=1e-9)


@pytest.mark.parametrize("R", [1.09, 2.0])
def test_trajectory_matches_cycloid_everywhere(R):
    st, ts, ys, Qs = cf.trace_dense(R, math.inf, 1e-11)
    assert st == 1
    k = math.sqrt((R - 1) * (R + 1))
    X = (ts + R / k * np.sin(k * ts)) / (1 + R)
    Y = (R + np.cos(k * ts)) / (1 + R)
    np.testing.assert_allclose(ys[:, 0], X, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(ys[:, 1], Y, rtol=1e-9, atol=1e-11)
    # invariant of Eq. 35: dX/ds = R Y + 1 - R, i.e. Y cos(alpha) = R Y + 1 - R
    np.testing.assert_allclose(ys[:, 1] * np.cos(ys[:, 2]), R * ys[:, 1] + 1 - R, atol=1e-9)


def test_near_one_hard_case():
    # R -> 1+: k -> 0, the line runs ~pi/k before it turns; arccos(-1/R) = pi - k + O(k^3),
    # so Lambda -> (1 + R) k / pi
    R = 1 + 1e-4
    r = api.solve_deadzone(R)
    k = math.sqrt((R - 1) * (R + 1))
    assert r.Lambda == pytest.approx(lambda_mp(R), rel=1e-8)
    assert r.Lambda == pytest.approx((1 + R) * k / math.pi, rel=1e-4)
    assert r.s_t > 200


def test_wall_tangency_depth():
    # docs/paper-notes.md §1: the wall is clear of the dead zone down to Λ a (1 - 1/R), not a (1 - 1/R)
    for R in (1.09, 1.3, 3.0):
        r = api.solve_deadzone(R)
        assert r.wall_tangency_depth_over_a == pytest.approx(lambda_mp(R) * (1 - 1 / R), rel=1e-8)
        assert abs(r.wall_tangency_depth_over_a - (1 - 1 / R)) > 1e-2 * (1 - 1 / R)


@pytest.mark.parametrize("R", [0.5, 0.96, 1.0])
def test_no_steady_flow(R):
    r = api.solve_deadzone(R)
    assert r.status == "no_steady_flow"
    assert not r.success
    assert math.isnan(r.Lambda)


def test_r_below_one_bends_down():
    # R = 0.96 (Fig. 2 dashed): alpha decreases, the line goes down and never turns up
    st, ts, ys, Qs = cf.trace_dense(0.96, 3.0, 1e-9)
    assert st == 1
    assert ys[-1, 0] == pytest.approx(3.0)
    assert np.all(np.diff(ys[:, 1]) >= 0)
    assert np.all(ys[1:, 2] < 0)


def test_theta_and_mu_form():
    r = api.solve_deadzone(theta_deg=30.0, mu=0.5)
    assert r.R == pytest.approx(math.tan(math.radians(30.0)) / 0.5)
    assert r.Lambda == pytest.approx(lambda_mp(r.R), rel=1e-8)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(R=float("nan")), "finite"),
        (dict(R=-1.0), "> 0"),
        (dict(R="x"), "number"),
        (dict(theta_deg=30.0), "both"),
        (dict(R=1.1, theta_deg=30.0, mu=0.5), "not both"),
        (dict(theta_deg=95.0, mu=0.5), "theta_deg"),
        (dict(theta_deg=30.0, mu=-0.5), "mu"),
        (dict(R=1.1, rtol=0.0), "rtol"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        api.solve_deadzone(**kwargs)
