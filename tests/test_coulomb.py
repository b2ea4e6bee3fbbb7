"""Coulomb side walls (Sect. 4.2.2, docs/paper-notes.md §10) and what an experiment measures.

A wall of friction μ_w: the iso-velocity lines arrive at ``α_w = arcsin(min(μ_w/μ, 1))``.
Checked here against facts that do not come from the Coulomb code path:

* μ_w >= μ2 > μ(I) everywhere: the wall condition is the rough wall's, so every number is
  the rough solve's (the rough wall is tested against the quadrature reference);
* h_max decreases as μ_w grows at fixed θ, towards the rough wall;
* a frictionless wall: ``no_steady_flow``, with a message, never a failure; as μ_w -> 0
  the depth follows the side-wall scaling μ_w h_max/W -> tanθ - μs;
* Q = 2a q; the surface velocity is the closed form of the Bagnold zone and meets the axis
  profile and the wall slip at its ends; h_wall is where the last line meets the wall;
* the solid fraction φ: velocities and fluxes scale by sqrt(φ) exactly, depths do not, and
  that is the Jop law with I0 -> sqrt(φ) I0 (paper-notes §11);
* a finite layer shallower than the flow: status ``reaches_bottom``;
* bad input: ValueError (the CLI's exit status 2 is in test_cli.py).

The comparison with the independent quadrature reference at 3 slopes x 3 walls is
tests/test_coulomb_vs_quadrature.py.
"""

import math

import numpy as np
import pytest

import granflow_fast as gf
from granflow_fast import api

THETA = 22.6
SCALARS = ("h_max", "v_max", "q", "w_wall_surface", "h_wall", "Q")


@pytest.fixture(scope="module")
def rough():
    return api.solve_channel(THETA)


@pytest.fixture(scope="module")
def walls():
    return {mu_w: api.solve_channel(THETA, wall="coulomb", mu_w=mu_w)
            for mu_w in (0.2, 0.3, 0.4, 0.5)}


def test_strong_wall_is_the_rough_wall(rough):
    # μ_w = 0.7 > μ2 = 0.64 > μ(I): α_w = π/2 on every line, the rough wall's condition
    r = api.solve_channel(THETA, wall="coulomb", mu_w=0.7)
    assert r.status == "ok", r.message
    for name in SCALARS + ("h_bagnold", "n_traces"):
        assert getattr(r, name) == pytest.approx(getattr(rough, name), rel=1e-13, abs=0), name
    assert r.mu_w == 0.7 and math.isnan(rough.mu_w)


def test_h_max_decreases_with_wall_friction(walls, rough):
    mus = sorted(walls)
    for m in mus:
        assert walls[m].status == "ok", (m, walls[m].message)
    h = [walls[m].h_max for m in mus] + [rough.h_max]
    assert all(a > b for a, b in zip(h, h[1:])), h
    # and the wall slips more when it is smoother
    w = [walls[m].w_wall_surface for m in mus] + [rough.w_wall_surface]
    assert all(a > b for a, b in zip(w, w[1:])), w


def test_switch_of_the_wall_ends_costs_little_more_than_the_rough_wall(walls, rough):
    # A cost guard (counts, not times): with μs < μ_w < μ2 the march locates the switch of
    # the lines' wall ends to the tangency (an event linear on both sides of it), reruns a
    # step to it and corrects the profile rows before it from shootings (paper-notes §10).
    # Measured at 22.6°: 1.24x (0.5) and 1.16x (0.4) the rough wall's traces, 1.21x and
    # 1.01x its evaluations; with the event μ(I(η_t)) - μ_w, quadratic on one side of the
    # switch, and every step end shot again: 1.59x and 1.50x the traces.
    for m in (0.4, 0.5):
        assert walls[m].n_traces <= 1.3 * rough.n_traces, m
        assert walls[m].nfev <= 1.3 * rough.nfev, m


def test_bagnold_zone_does_not_depend_on_the_wall(walls, rough):
    for r in walls.values():
        assert r.h_bagnold == rough.h_bagnold and r.H_star == rough.H_star


def test_frictionless_wall_has_no_finite_depth():
    r = api.solve_channel(THETA, wall="coulomb", mu_w=0.0)
    assert r.status == "no_steady_flow"
    assert "finite" in r.message and "depth" in r.message
    assert math.isnan(r.h_max) and math.isnan(r.q)


def test_weak_wall_limit_is_the_side_wall_scaling():
    # μ_w -> 0: the wall carries the whole excess of the driving force over μs,
    # μ_w h_max/W -> tanθ - μs (paper-notes §10): the Taberlet et al. scaling, exactly
    t = math.tan(math.radians(THETA))
    errs = []
    for mu_w in (1e-2, 1e-3, 1e-4):
        r = api.solve_channel(THETA, wall="coulomb", mu_w=mu_w, profiles=False)
        assert r.status == "ok", r.message
        errs.append(abs(mu_w * r.h_max / (2.0 * r.half_width) / (t - 0.38) - 1.0))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 2e-4, errs


def test_experiment_outputs(rough):
    r = rough
    a = r.half_width
    assert r.Q == 2.0 * a * r.q
    # the surface velocity: the axis value at x = 0, the wall slip at x = a
    assert r.surface_x[0] == 0.0 and r.surface_x[-1] == a
    assert r.surface_w[0] == pytest.approx(r.v_max, rel=1e-14)
    assert r.surface_w[-1] == pytest.approx(r.w_wall_surface, rel=1e-14)
    assert np.all(np.diff(r.surface_w) < 0)
    # self-similarity of the Bagnold zone: the line from axis depth h reaches the surface at
    # x = a h/h_B, so w(x, 0) equals the axis profile at h = x h_B/a (Eq. 37)
    hs = r.surface_x * r.h_bagnold / a
    inside = r.profile_h <= r.h_bagnold
    w_axis = np.interp(hs, r.profile_h[inside], r.profile_w[inside])
    assert np.allclose(r.surface_w, w_axis, rtol=2e-3)
    # h_wall: the depth where the last line (w = 0) meets the wall, between 0 and h_max
    # (wall_y is integrated along the march; the kernel's invariant holds it to 1e-5; the
    # Coulomb walls' profiles row by row: test_coulomb_vs_quadrature.py)
    assert r.h_wall == pytest.approx(r.wall_y[-1], rel=1e-5)
    assert 0.0 < r.h_wall < r.h_max
    ns = api.solve_channel(THETA, wall="no-slip")
    assert ns.h_wall == 0.0 and ns.Q == 2.0 * a * ns.q
    assert ns.surface_w[0] == pytest.approx(ns.v_max, rel=1e-14) and ns.surface_w[-1] == 0.0


@pytest.mark.parametrize("wall", ["no-slip", "rough"])
def test_solid_fraction_scales_velocities_by_its_root(wall, rough):
    base = rough if wall == "rough" else api.solve_channel(THETA, wall=wall)
    phi = 0.6
    r = api.solve_channel(THETA, wall=wall, solid_fraction=phi)
    k = math.sqrt(phi)
    for name in ("v_max", "q", "q_paper", "Q", "w_wall_surface"):
        x = getattr(base, name)
        if not math.isnan(x):
            assert getattr(r, name) == pytest.approx(k * x, rel=1e-13), name
    for name in ("h_bagnold", "h_max", "h_wall", "H_star"):
        x = getattr(base, name)
        if not math.isnan(x):
            assert getattr(r, name) == x, name
    assert r.solid_fraction == phi
    # the derivation (paper-notes §11): a Jop law fitted with the grain density is, in the
    # model's variable, the Jop law with I0 -> sqrt(φ) I0 -- a different kernel input
    other = api.solve_channel(THETA, wall=wall, law=gf.JopLaw(I0=0.28 * k))
    for name in ("v_max", "q", "w_wall_surface", "h_max", "h_bagnold"):
        x = getattr(other, name)
        if not math.isnan(x):
            assert getattr(r, name) == pytest.approx(x, rel=1e-9), name


def test_layer_shallower_than_the_flow(rough):
    deep = api.solve_channel(THETA, layer_depth=2.0 * rough.h_max)
    assert deep.status == "ok" and deep.h_max == rough.h_max
    r = api.solve_channel(THETA, layer_depth=0.5 * rough.h_max)
    assert r.status == "reaches_bottom" and not r.success
    assert "bottom" in r.message and "deep heap" in r.message
    assert r.h_max == rough.h_max  # the deep-heap numbers, for reference
    ns = api.solve_channel(THETA, wall="no-slip", layer_depth=0.5 * rough.h_bagnold)
    assert ns.status == "reaches_bottom"


@pytest.mark.parametrize("kw, match", [
    (dict(wall="coulomb"), "needs mu_w"),
    (dict(wall="rough", mu_w=0.3), "coulomb"),
    (dict(wall="no-slip", mu_w=0.3), "coulomb"),
    (dict(wall="coulomb", mu_w=-0.1), "mu_w"),
    (dict(wall="coulomb", mu_w=math.inf), "mu_w"),
    (dict(wall="coulomb", mu_w="x"), "mu_w"),
    (dict(wall="glass"), "wall"),
    (dict(solid_fraction=0.0), "solid_fraction"),
    (dict(solid_fraction=1.5), "solid_fraction"),
    (dict(layer_depth=-1.0), "layer_depth"),
])
def test_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        api.solve_channel(THETA, **kw)



def test_sweep_mu_w_axis_equals_solve_channel():
    import importlib

    sw = importlib.import_module("granflow_fast.sweep")
    thetas = [22.6, 28.0]
    r = gf.sweep(thetas, wall=["rough", "coulomb"], mu_w=[0.3, 0.5], progress=False)
    assert r.shape == (2, 1, 1, 1, 3)
    assert list(r.axes["wall"]) == ["rough", "coulomb", "coulomb"]
    assert np.isnan(r.axes["mu_w"][0]) and list(r.axes["mu_w"][1:]) == [0.3, 0.5]
    for k in range(r.n_points):
        wall = sw.WALLS[r["wall"][k]]
        kw = {"mu_w": float(r["mu_w"][k])} if wall == "coulomb" else {}
        ref = api.solve_channel(float(r["theta_deg"][k]), wall=wall, profiles=False, **kw)
        assert r["status"][k] == sw.STATUS_CODES[ref.status]
        for c in sw.FLOAT_COLUMNS:
            assert np.array_equal(r[c][k], getattr(ref, c), equal_nan=True), (k, c)


def test_sweep_weak_wall_row_is_no_steady_flow():
    import importlib

    sw = importlib.import_module("granflow_fast.sweep")
    r = gf.sweep(22.6, wall="coulomb", mu_w=[0.0, 0.01], progress=False)
    assert list(r["status"]) == [sw.STATUS_CODES["no_steady_flow"], sw.STATUS_CODES["ok"]]
    assert np.isnan(r["h_max"][0]) and r["h_max"][1] > 0


#: Points that failed before the end scan of δ < 0 lines (tangency._first_end): next to μs
#: (the window E < 0 of those lines, η ~ 1e-7, stepped over) and next to the start-regime
#: boundary (a Newton step accepted across the edge where the lines stop ending on the wall).
FORMERLY_FAILING = [(31.04, 0.2), (20.833, 0.3), (21.0, 0.5), (29.0195, 0.3),
                    (math.degrees(math.atan(0.381)), 0.5), (math.degrees(math.atan(0.381)), 0.4)]


@pytest.mark.parametrize("theta, mu_w", FORMERLY_FAILING)
def test_solves_next_to_mu_s_and_to_the_regime_boundary(theta, mu_w):
    r = api.solve_channel(theta, wall="coulomb", mu_w=mu_w, profiles=False)
    assert r.status == "ok", r.message
    # h_max > the rough wall's (a smoother wall holds a deeper zone), the wall slips
    ro = api.solve_channel(theta, profiles=False)
    assert r.h_max > ro.h_max and 0.0 < r.w_wall_surface < r.v_max


def test_sweep_reports_no_start_with_its_kernel_code():
    import importlib

    sw = importlib.import_module("granflow_fast.sweep")
    r = gf.sweep([26.159, 26.155], wall="coulomb", mu_w=0.4, progress=False)
    assert list(r["kernel_status"]) == [-24, 0]
    assert list(r["status"]) == [sw.STATUS_CODES["failed"], sw.STATUS_CODES["ok"]]
    assert "has no start" in sw.KERNEL_MESSAGES[-24]


@pytest.mark.parametrize("theta", [21.0, 24.0, 27.5, 31.0, 32.5])
@pytest.mark.parametrize("rel", [-0.1, -1e-4, 1e-4, 0.1])
def test_traced_bagnold_line_obeys_the_corner_criterion(theta, rel):
    # The engine decides the start regime by the closed form of paper-notes §10: the wall
    # holds the Bagnold line (δ = 0 from h_B) up to the corner iff μ_w >= sqrt(μ2² - tan²θ).
    # The traced line with the wall's end condition must agree on both sides of the bound:
    # it reaches the surface (regime (a)) or ends on the wall below it (regime (b)).
    from granflow_fast.physics import characteristics as ch
    from granflow_fast.physics import tangency as tg
    from granflow_fast.rheology import JopLaw

    law = JopLaw()
    t = math.tan(math.radians(theta))
    mu_w = math.sqrt(law.mu_2 ** 2 - t * t) * (1.0 + rel)
    v0, st = ch.BUILTIN.v_star(t, law.params)
    assert st == ch.OK
    out = np.zeros(tg.N_OUT)
    st = tg.builtin_trace_tangency(t, 0.0, v0, law.params, 1e-9, out, mu_w)
    reaches = st == ch.OK and out[tg.KIND] == ch.REACHED_SURFACE
    assert reaches == (rel > 0), (st, out[tg.KIND])
