"""Rough wall end to end: the compiled fast path against the independent quadrature computation.

``tests/quad_matching.py`` traces no line as an ODE: tangency points by root finding and
graded Gauss-Legendre quadrature of the first integral (Eqs. 26-27), the march on a fixed
mesh with Richardson extrapolation (self-convergent to ~5e-11, see test_matching_reference.py).
Issue 4 §5: at default settings h_max, v_max, q and w_wall_surface are within 1e-6 relative.
"""

import math

import numpy as np
import pytest
import quad_matching as qm

from granflow_fast import api

SCALARS = ["h_max", "v_max", "q", "w_wall_surface", "h_bagnold"]
# tanθ - μs = 1e-4 (H* ~ 1e7), gentle, the paper's 22.6°, steep, and near μ2
# (μ2 - tanθ = 5e-4 and 1e-4, where the default tightens rtol: api.NEAR_MU2)
THETAS = [math.degrees(math.atan(0.3801)), 21.0, 22.6, 28.0, 32.6, math.degrees(math.atan(0.6399))]


@pytest.mark.parametrize("theta", THETAS)
def test_default_settings_within_1e6_of_quadrature(theta):
    ref = qm.rough(theta)
    r = api.solve_channel(theta)
    assert r.status == "ok"
    for name in SCALARS:
        assert getattr(r, name) == pytest.approx(float(ref[name]), rel=1e-6), name


@pytest.mark.parametrize("rtol", [1e-5, 1e-6, 1e-8, 1e-9])
def test_error_follows_rtol(rtol):
    # away from the default too: the error is a modest multiple of rtol (no plateau from
    # cutting the march at a large H: h_max is the event v = 0)
    ref = qm.rough(22.6)
    r = api.solve_channel(22.6, rtol=rtol, profiles=False)
    for name in SCALARS[:4]:
        assert abs(getattr(r, name) / float(ref[name]) - 1) < 30 * rtol + 1e-10, name


def test_axis_profile_matches_quadrature_march():
    # ψ(h) of the fast march against the quadrature march, on the quadrature's depths
    ref = qm.rough(22.6)
    r = api.solve_channel(22.6, rtol=1e-9)
    h_ref = np.asarray(ref["h"], dtype=float)
    w_ref = np.asarray(ref["w_axis"], dtype=float)
    inside = (h_ref > r.h_bagnold) & (h_ref < 0.99 * r.h_max)
    w_fast = np.interp(h_ref[inside], r.profile_h, r.profile_w)
    # linear interpolation between the profile's samples (8 per march step) costs ~5e-6 V_max
    np.testing.assert_allclose(w_fast, w_ref[inside], rtol=1e-6, atol=2e-5 * r.v_max)
