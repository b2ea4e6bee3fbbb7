"""The rough-wall velocity field w(x, y) (api.velocity_field) against the march's profiles.

The field interpolates iso-velocity lines traced one by one (each shot to the wall on its
own); the axis profile and the surface velocity come from the march in depth and the
Bagnold zone's closed form.  Both are independent computations of the same w: the field
must reproduce them to the interpolation error between the traced lines (n_lines = 40:
measured 2.4e-4 and 5.4e-4 of v_max at 22.6 deg).
"""

import numpy as np
import pytest

from granflow_fast import api


@pytest.mark.parametrize("theta", [22.6, 28.0])
def test_field_matches_the_axis_profile_and_the_surface_velocity(theta):
    f = api.velocity_field(theta)
    r, w, x, y, zone = f["result"], f["w"], f["x"], f["y"], f["zone"]
    assert w.shape == (y.size, x.size) == zone.shape
    assert np.all(np.isfinite(w))
    assert w.min() >= 0.0 and w.max() <= r.v_max * (1 + 1e-12)
    assert np.all(w[zone == 2] == 0.0)  # the dead zone
    on_axis = y <= r.h_max
    axis = np.interp(y[on_axis], r.profile_h, r.profile_w)
    assert np.max(np.abs(w[on_axis, 0] - axis)) < 2e-3 * r.v_max
    surface = np.interp(x, r.surface_x, r.surface_w)
    assert np.max(np.abs(w[0] - surface)) < 2e-3 * r.v_max


def test_zones_are_ordered_down_the_axis():
    f = api.velocity_field(22.6)
    r, y, zone = f["result"], f["y"], f["zone"][:, 0]
    assert np.all(np.diff(zone) >= 0)  # Bagnold, then matching, then dead, going down
    assert np.all(zone[y < 0.99 * r.h_bagnold] == 0)
    assert np.all(zone[y > 1.01 * r.h_max] == 2)
