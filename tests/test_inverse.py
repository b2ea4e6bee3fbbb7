"""The inverse solve: the slope for a given total flux (``solve_for_flux``).

It must recover θ to 1e-9 from the Q of a forward solve, near both ends of the range and for
the rough, Coulomb and no-slip walls; a Q that no slope of the range carries is a
``no_steady_flow`` result.  The forward solve's Q increases with θ for the rough and Coulomb
walls (checked on a grid: the search relies on it); the no-slip Q has one maximum, and the
inverse takes the rising branch.
"""

import math

import numpy as np
import pytest

import granflow_fast as gf
from granflow_fast import api

MU_S, MU_2 = 0.38, 0.64


def _theta(t):
    return math.degrees(math.atan(t))


@pytest.mark.parametrize("wall, kw", [("rough", {}), ("coulomb", {"mu_w": 0.3})])
def test_flux_increases_with_slope(wall, kw):
    ts = MU_S + (MU_2 - MU_S) * np.array([0.01, 0.05, 0.3, 0.6, 0.9, 0.995])
    Q = [api.solve_channel(_theta(t), wall=wall, profiles=False, **kw).Q for t in ts]
    assert all(np.isfinite(Q)) and all(a < b for a, b in zip(Q, Q[1:])), Q


def test_noslip_flux_has_one_maximum():
    # Fig. 7: the no-slip flux peaks and falls towards μ2; the inverse takes the rising branch
    ts = MU_S + (MU_2 - MU_S) * np.linspace(0.02, 0.995, 40)
    Q = np.array([api.solve_channel(_theta(t), wall="no-slip").Q for t in ts])
    d = np.sign(np.diff(Q))
    assert d[0] > 0 and d[-1] < 0 and np.count_nonzero(np.diff(d)) == 1


@pytest.mark.parametrize("theta, wall, kw", [
    (_theta(MU_S + 1e-3), "rough", {}),
    (22.6, "rough", {}),
    (_theta(MU_2 - 1e-3), "rough", {}),
    (22.6, "no-slip", {}),
    (_theta(MU_S + 1e-3), "no-slip", {}),
    (27.0, "coulomb", {"mu_w": 0.3}),
])
def test_recovers_theta_from_the_forward_flux(theta, wall, kw):
    fwd = api.solve_channel(theta, wall=wall, half_width=0.04, **kw)
    r = gf.solve_for_flux(fwd.Q, wall=wall, half_width=0.04, **kw)
    assert r.status == "ok", r.message
    assert abs(r.theta_deg - theta) <= 1e-9 * theta
    assert r.Q == pytest.approx(fwd.Q, rel=10 * (r.rel_accuracy if wall != "no-slip" else 1e-9))
    # the result is the forward solve at that slope
    again = api.solve_channel(r.theta_deg, wall=wall, half_width=0.04, **kw)
    assert again.h_max == r.h_max or (math.isnan(again.h_max) and math.isnan(r.h_max))
    assert again.q == r.q and r.profile_h is not None


@pytest.mark.parametrize("Q, side", [(1e-30, "gentlest"), (1e3, "steepest")])
def test_a_flux_no_slope_carries(Q, side):
    r = gf.solve_for_flux(Q)
    assert r.status == "no_steady_flow" and side in r.message
    assert math.isnan(r.theta_deg) and math.isnan(r.q)


@pytest.mark.parametrize("Q", [0.0, -1.0, math.nan, "a"])
def test_bad_flux(Q):
    with pytest.raises(ValueError, match="Q"):
        gf.solve_for_flux(Q)


def test_bad_forward_input_raises_before_the_search():
    with pytest.raises(ValueError, match="mu_w"):
        gf.solve_for_flux(1e-3, wall="coulomb")
