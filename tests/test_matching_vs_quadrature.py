"""Rough wall end to end: the compiled engine against the independent quadrature computation.

``tests/quad_matching.py`` traces no line as an ODE: tangency points by root finding and
graded Gauss-Legendre quadrature of the first integral (Eqs. 26-27), the march on a fixed
mesh with Richardson extrapolation.  Its values at nine slopes, from tanθ - μs = 1e-4 to
μ2 - tanθ = 1e-4, are stored in ``tests/data/rough_quadrature.json`` (written by
``tests/make_rough_reference.py``, ~25 min); ``test_stored_reference_is_reproduced``
recomputes one of them.

Issue 13: at the defaults h_max, v_max, q and w_wall_surface are within ``rel_accuracy``
(1e-8 at the default rtol) at every slope of the range, and so at two other tolerances.
"""

import json
import math
import os

import numpy as np
import pytest
import quad_matching as qm

from granflow_fast import api

SCALARS = ["h_max", "v_max", "q", "w_wall_surface"]
with open(os.path.join(os.path.dirname(__file__), "data", "rough_quadrature.json")) as _fh:
    TABLE = json.load(_fh)
REF = {e["theta_deg"]: e for e in TABLE["slopes"]}
THETAS = sorted(REF)


def _check(r, ref, accuracy):
    assert r.status == "ok", r.message
    for name in SCALARS:
        # the reference's own error bound is absolute, in the scalar's unit
        allowed = accuracy * abs(ref[name]) + ref["err"][name]
        assert abs(getattr(r, name) - ref[name]) <= allowed, (name, getattr(r, name), ref[name])


def test_the_table_spans_the_range():
    t = np.tan(np.radians(THETAS))
    assert len(THETAS) >= 8
    assert t[0] - 0.38 == pytest.approx(1e-4, rel=1e-9)
    assert 0.64 - t[-1] == pytest.approx(1e-4, rel=1e-6)
    # the stored bounds leave room for the claim
    for e in TABLE["slopes"]:
        for name in SCALARS:
            assert e["err"][name] <= 1e-9 * abs(e[name]), (e["theta_deg"], name)


@pytest.mark.parametrize("theta", THETAS)
def test_default_settings_within_rel_accuracy(theta):
    r = api.solve_channel(theta)
    assert r.rel_accuracy <= 1e-8
    _check(r, REF[theta], r.rel_accuracy)
    assert r.h_bagnold == pytest.approx(REF[theta]["h_bagnold"], rel=1e-9)


@pytest.mark.parametrize("rtol", [1e-6, 1e-7])
@pytest.mark.parametrize("theta", [THETAS[1], 22.6, THETAS[-2]])
def test_rel_accuracy_holds_at_other_tolerances(rtol, theta):
    r = api.solve_channel(theta, rtol=rtol, profiles=False)
    assert r.rel_accuracy == api.ROUGH_ACCURACY_PER_RTOL * rtol
    _check(r, REF[theta], r.rel_accuracy)


@pytest.mark.slow
def test_stored_reference_is_reproduced():
    # the table is what quad_matching computes (22.6°, the table's settings)
    ref = qm.rough(22.6, n_sub=TABLE["n_sub"], pilot_tol=TABLE["pilot_tol"])
    for name in SCALARS + ["h_bagnold"]:
        assert float(ref[name]) == pytest.approx(REF[22.6][name], rel=1e-13)


@pytest.mark.slow
def test_axis_profile_matches_quadrature_march():
    # ψ(h) of the fast march against the quadrature march, on the quadrature's depths
    ref = qm.rough(22.6)
    r = api.solve_channel(22.6)
    h_ref = np.asarray(ref["h"], dtype=float)
    w_ref = np.asarray(ref["w_axis"], dtype=float)
    y_ref = np.asarray(ref["y_wall"], dtype=float)
    inside = (h_ref > r.h_bagnold) & (h_ref < 0.99 * r.h_max)
    # cubic interpolation between the profile's samples (4 per march step)
    from scipy.interpolate import CubicSpline

    n_b = r.profile_h.size - r.wall_y.size  # the Bagnold zone's points come first
    w_fast = CubicSpline(r.profile_h, r.profile_w)(h_ref[inside])
    np.testing.assert_allclose(w_fast, w_ref[inside], rtol=1e-7, atol=1e-7 * r.v_max)
    y_fast = CubicSpline(r.profile_h[n_b:], r.wall_y)(h_ref[inside])
    np.testing.assert_allclose(y_fast, y_ref[inside], rtol=1e-5, atol=1e-9)
    assert math.isfinite(r.profile_psi[-2]) and r.profile_psi[-1] == -math.inf
