"""Coulomb walls end to end: the compiled engine against the independent quadrature reference.

``tests/quad_matching.py`` with the Coulomb end condition (paper-notes §10) traces no line as
an ODE; its values at 3 slopes x 3 walls (one below μs), and μ_w > μ2, are stored in
``tests/data/coulomb_quadrature.json`` (``tests/make_coulomb_reference.py``).  Issue 14: the
rough-wall engine's accuracy target applies: at the defaults h_max, v_max, q and
w_wall_surface are within ``rel_accuracy`` (1e-8), h_wall within twice that.
"""

import json
import math
import os

import pytest

from granflow_fast import api

SCALARS = ["h_max", "v_max", "q", "w_wall_surface", "h_wall"]
HWALL_FACTOR = 2.0
with open(os.path.join(os.path.dirname(__file__), "data", "coulomb_quadrature.json")) as _fh:
    TABLE = json.load(_fh)
ENTRIES = [e for e in TABLE["entries"] if e.get("status", "ok") == "ok"]
#: Entries where the reference finds no line from h_B that ends on the wall where the wall
#: holds it (just inside start regime (b), paper-notes §10).
NO_START = [e for e in TABLE["entries"] if e.get("status") == "failed"]


def _param(e):
    return pytest.param(e, id=f"{e['theta_deg']:g}-{e['mu_w']:g}")


def test_the_table_covers_the_claim():
    slopes = {e["theta_deg"] for e in ENTRIES}
    walls = {e["mu_w"] for e in ENTRIES}
    assert len(slopes) >= 3 and len(walls) >= 3
    assert min(walls) < TABLE["law"]["mu_s"]
    for e in ENTRIES:
        for name in SCALARS:
            assert e["err"][name] <= 1e-9 * abs(e[name]), (e["theta_deg"], e["mu_w"], name)


@pytest.mark.parametrize("entry", [_param(e) for e in ENTRIES])
def test_default_settings_within_rel_accuracy(entry):
    r = api.solve_channel(entry["theta_deg"], wall="coulomb", mu_w=entry["mu_w"])
    assert r.status == "ok", r.message
    assert r.rel_accuracy <= 1e-8
    for name in SCALARS:
        # h_wall: twice rel_accuracy (results.ChannelResult; it inherits the error of h_max,
        # amplified by d ln η_t/dz of the last line: 1.2e-8 at 22.6° with the rough wall)
        acc = r.rel_accuracy * (HWALL_FACTOR if name == "h_wall" else 1.0)
        allowed = acc * abs(entry[name]) + entry["err"][name]
        assert abs(getattr(r, name) - entry[name]) <= allowed, (name, getattr(r, name),
                                                                 entry[name])


def test_the_table_has_starts_and_no_starts_next_to_the_regime_boundary():
    near = [e for e in TABLE["entries"] if 0.0 < e["mu_w_critical"] - e["mu_w"] < 0.02]
    assert any(e["status"] == "ok" for e in near) and len(NO_START) >= 2
    for e in NO_START:
        assert "no line ends" in e["message"] and 0.0 < e["mu_w_critical"] - e["mu_w"] < 0.02


@pytest.mark.parametrize("entry", [_param(e) for e in NO_START])
def test_no_start_where_the_reference_has_none(entry):
    # the engine and the reference agree that the construction has no start: a result with
    # a status and a message, no numbers
    r = api.solve_channel(entry["theta_deg"], wall="coulomb", mu_w=entry["mu_w"])
    assert r.status == "failed" and "has no start" in r.message, r.message
    assert math.isnan(r.h_max) and math.isnan(r.q)


@pytest.mark.parametrize("entry", [_param(e) for e in ENTRIES])
def test_switch_point_of_the_wall_ends_matches_the_reference(entry):
    # μs < μ_w < μ2: along the march the lines' wall ends switch from α_w < π/2 to the
    # tangency (μ(I) = μ_w at the end, paper-notes §10); the engine locates it as an event
    # of the march, the reference cuts its pilot march there (brentq on σ = η_t - η*, its
    # `kink_h`).  Measured agreement 1e-10 ... 1.1e-7 relative in h.
    import numpy as np
    from granflow_fast.physics import matching as mz

    law = TABLE["law"]
    p = np.array([0.0, law["mu_s"], law["mu_2"], law["I0"]])
    cfg = mz.DEFAULT_CFG.copy()
    cfg[mz.G_MU_W] = entry["mu_w"]
    rtol = api.DEFAULT_RTOL_ROUGH
    st, sc, *_ = mz.builtin_solve_rough(math.tan(math.radians(entry["theta_deg"])), p, rtol,
                                        rtol * mz.INNER_RTOL_FACTOR, False, cfg)
    assert st == 0
    z_w = sc[mz.S_Z_WALL]
    if entry["kink_h"]:
        assert TABLE["law"]["mu_s"] < entry["mu_w"] < TABLE["law"]["mu_2"]
        h_w = TABLE["half_width"] * math.exp(z_w)
        assert h_w == pytest.approx(entry["kink_h"][0], rel=5e-7)
    else:
        assert math.isnan(z_w)


@pytest.mark.parametrize("theta, mu_w", [(22.6, 0.5), (21.25, 0.4), (26.0, 0.4), (22.6, 0.3),
                                         (21.0, 0.3)])
def test_wall_profile_matches_the_reference(theta, mu_w):
    # The wall-depth profile y_t(h) (wall_y) where the lines' wall ends switch to the
    # tangency along the march (start regime (a), regime (b), and the switch in part B),
    # against the independent quadrature shooting (tests/quad_matching.py) of the line
    # from each profile row's (h, v): before the switch the rows' own shootings, after it
    # Y_w integrated from the switch's root.  Measured: 1e-8 ... 5e-7 relative, 7e-6 on
    # the first rows of regime (a), where y_t ~ 1e-6 h_wall.  And two walls below μs (no
    # switch: Y_w integrated all along): within 7.4e-7 h_wall.
    import sys

    import numpy as np

    sys.path.insert(0, os.path.dirname(__file__))
    import quad_matching as qm

    r = api.solve_channel(theta, wall="coulomb", mu_w=mu_w)
    assert r.status == "ok", r.message
    law = TABLE["law"]
    shooter = qm._Shooter(qm._Law(theta, law["mu_s"], law["mu_2"], law["I0"], qm.N_GL, mu_w),
                          math.nan, math.nan, math.nan, exact_start=False)
    n_m = r.profile_h.size - api.N_PROFILE_BAGNOLD  # the Bagnold zone's points come first
    h, y, psi = r.profile_h[-n_m:], r.wall_y[-n_m:], r.profile_psi[-n_m:]
    rows = [i for i in range(1, n_m) if h[i] < 0.99 * r.h_max]
    assert len(rows) > 100
    y_ref = np.array([h[i] * shooter(math.exp(psi[i]), math.log(h[i] / r.half_width))[1]
                      for i in rows])
    np.testing.assert_allclose(y[rows], y_ref, rtol=2e-6, atol=1e-6 * r.h_wall)
