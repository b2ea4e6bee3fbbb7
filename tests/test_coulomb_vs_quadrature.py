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
