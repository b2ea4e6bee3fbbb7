"""Friction laws: values, derivatives and the Eq. 26 integral against independent quadrature."""

import math

import mpmath as mp
import numpy as np
import pytest
from numba import njit
from scipy.integrate import quad

from granflow_fast import rheology as rh


def jop_params(mu_s=0.38, mu_2=0.64, I0=0.28):
    return rh.JopLaw(mu_s, mu_2, I0).params


@pytest.mark.parametrize("Y", [1e-12, 1e-6, 0.01, 0.2499, 0.25, 0.2501, 1.0, 30.0, 1e4, 1e8])
def test_jop_J_matches_quadrature(Y):
    # J(Y) = ∫_0^Y Ŷ² dμ/dŶ dŶ with dμ/dY = -Δμ / (2 √Y (√Y + 1)²) (derivative of Eq. 31)
    p = jop_params()
    # 30-digit quadrature after Ŷ = Y τ², which makes the integrand smooth and O(1):
    # Ŷ² μ_Y dŶ = -Δμ u⁵ τ⁴/(1 + u τ)² dτ with u = √Y
    mp.mp.dps = 30
    dmu_mp = mp.mpf(p[2]) - mp.mpf(p[1])
    u = mp.sqrt(mp.mpf(Y))
    ref = -dmu_mp * u**5 * mp.quad(lambda tau: tau**4 / (1 + u * tau) ** 2, [0, 1])
    assert rh.builtin_J(Y, p) == pytest.approx(float(ref), rel=2e-13, abs=0)


def test_jop_G_series_and_closed_form_agree_at_switch():
    u = rh.JOP_SERIES_U
    below = rh.jop_G(np.nextafter(u, 0.0))
    above = rh.jop_G(u)
    assert below == pytest.approx(above, rel=1e-13)


def test_jop_G_small_u_leading_term():
    # G(u) = u⁵/5 - u⁶/3 + ...
    u = 1e-5
    assert rh.jop_G(u) == pytest.approx(u**5 / 5 - u**6 / 3, rel=1e-12)


@pytest.mark.parametrize("Y", [1e-4, 0.3, 2.0, 500.0])
@pytest.mark.parametrize("law", [rh.JopLaw(), rh.LinearLaw(0.3, 0.7, 0.5)])
def test_Ymu_Y_is_Y_times_derivative(law, Y):
    p = law.params
    h = 1e-6 * Y
    fd = (rh.builtin_mu(Y + h, p) - rh.builtin_mu(Y - h, p)) / (2 * h)
    assert rh.builtin_Ymu_Y(Y, p) == pytest.approx(Y * fd, rel=1e-7)


@pytest.mark.parametrize("law", [rh.JopLaw(), rh.JopLaw(0.2, 0.9, 1.5), rh.LinearLaw(0.3, 0.7, 0.5)])
def test_mu_of_Y_is_mu_of_I(law):
    # μ(Y) = μ(I = I_ref / √Y), Sect. 4.1
    for Y in (1e-3, 0.5, 7.0, 1e5):
        assert rh.builtin_mu(Y, law.params) == pytest.approx(float(law.mu_of_I(law.I_ref / math.sqrt(Y))), rel=1e-14)


def test_linear_J_closed_form():
    law = rh.LinearLaw(0.3, 0.7, 0.5)
    Y = 3.7
    ref, _ = quad(lambda y: y * rh.builtin_Ymu_Y(y, law.params), 0, Y, epsrel=1e-13, limit=200)
    assert rh.builtin_J(Y, law.params) == pytest.approx(ref, rel=1e-10)


def test_surface_friction():
    assert rh.builtin_mu_surface(rh.JopLaw(0.3, 0.5).params) == 0.5
    assert math.isinf(rh.builtin_mu_surface(rh.LinearLaw().params))


@njit
def _poly(x, p):
    return x**4 / (1.0 + x) ** 2


def test_gauss_kronrod_quadrature():
    quad_gk = rh.make_quadrature(_poly)
    val, err, st = quad_gk(0.0, 3.0, np.zeros(1), 1e-14, 0.0)
    # exact: G(3) of the Jop closed form
    assert st == 0
    assert val == pytest.approx(rh.jop_G(3.0), rel=1e-13)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mu_s=0.5, mu_2=0.4), "mu_2 must be > mu_s"),
        (dict(mu_s=0.5, mu_2=0.5), "mu_2 must be > mu_s"),
        (dict(mu_s=float("nan")), "finite"),
        (dict(I0=-1.0), "I0 must be > 0"),
        (dict(mu_2="abc"), "must be a number"),
    ],
)
def test_jop_law_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rh.JopLaw(**kwargs)


def test_linear_law_rejects_bad_parameters():
    with pytest.raises(ValueError, match="b must be > 0"):
        rh.LinearLaw(b=0.0)
