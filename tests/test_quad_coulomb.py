"""The Coulomb-wall quadrature reference (``quad_matching.rough(..., mu_w)``) against
independent facts.

``tests/data/coulomb_quadrature.json`` (``tests/make_coulomb_reference.py``) is the truth
for the Coulomb engine (issue 14).  Here it is checked, cheaply (no march is run):

* single lines: the end point, depth and area of quad_matching's lines against a direct
  integration of Eqs. 22–24 (``solve_ivp``, DOP853, rtol 1e-13) with the wall condition
  ``μ cos α = sqrt(max(μ² - μ_w², 0))`` as a terminal event, to 1e-10;
* the rough-wall limit: with μ_w >= μ2 the lines are those of the rough wall, and the
  stored μ_w = 0.7 entry equals the stored rough entry (``rough_quadrature.json``);
* ξ_end decreases strictly with δ, also for δ < 0 (the shooting relies on it);
* the start regime switches at μ_c = sqrt(μ2² - tan²θ) (Eq. 33), with the depth η_c
  just below it given by its asymptote, and the stored regimes, δ_B and the start line;
* the table: self-convergence bounds <= 1e-9, h_max decreasing in μ_w with the rough
  wall as the limit, the kink where a march's wall end turns tangent, and the side-wall
  limit ``h_max -> W (tanθ - μs)/μ_w`` as μ_w -> 0.
"""

import json
import math
import os

import numpy as np
import pytest
import quad_matching as qm
from scipy.integrate import solve_ivp

MU_S, MU_2 = 0.38, 0.64
DMU = MU_2 - MU_S
SCALARS = ["h_max", "v_max", "q", "w_wall_surface", "h_wall"]
_DATA = os.path.join(os.path.dirname(__file__), "data")
with open(os.path.join(_DATA, "coulomb_quadrature.json")) as _fh:
    TABLE = json.load(_fh)
with open(os.path.join(_DATA, "rough_quadrature.json")) as _fh:
    ROUGH = {e["theta_deg"]: e for e in json.load(_fh)["slopes"]}
#: (the table's "failed" entries, where the construction has no start, are checked in
#: test_coulomb_vs_quadrature.py)
ENTRIES = {(e["theta_deg"], e["mu_w"]): e for e in TABLE["entries"] if e["status"] == "ok"}
THETAS = sorted({th for th, _ in ENTRIES})
#: Tolerance of the ODE lines against the quadrature lines.
TOL_LINE = 1e-10
#: Step limit (in the arc-length parameter) of the ODE lines next to the regime bound.
MAX_STEP_NEAR = 1e-2


def _tan(theta):
    return math.tan(math.radians(theta))


def _v_star(theta):
    return next(e["v_star"] for (th, _), e in ENTRIES.items() if th == theta)


def _ode_end(theta, B, v, mu_w, eta_stop=0.0, max_step=math.inf):
    """Eqs. 22–24 in ``ξ = X/H``, ``η = Y/H`` from the axis ``(0, 1)`` with α = 0, until
    ``μ cos α = sqrt(max(μ² - μ_w², 0))`` (the wall condition, Sect. 4.2.2).

    Returns ``(ξ, η, ∫ η dξ)`` at the event, or None if the line reaches ``η_stop`` (or
    turns back) first.
    """
    t = _tan(theta)

    def mu(eta):
        return MU_S + DMU * v / (math.sqrt(eta) + v)

    def fun(s, y):
        xi, eta, alpha, _ = y
        m, sq = mu(eta), math.sqrt(eta)
        m_eta = -DMU * v / (2.0 * sq * (sq + v) ** 2)  # dμ/dη
        dxi = math.cos(alpha) * m * eta
        dalpha = t - m * math.cos(alpha) + eta * m_eta * (2.0 * B * eta - math.cos(alpha))
        return [dxi, -math.sin(alpha) * m * eta, dalpha, eta * dxi]

    def wall(s, y):
        m = mu(y[1])
        return m * math.cos(y[2]) - math.sqrt(max((m - mu_w) * (m + mu_w), 0.0))

    def surface(s, y):
        return y[1] - eta_stop

    wall.terminal = surface.terminal = True
    wall.direction = surface.direction = -1
    sol = solve_ivp(fun, (0.0, 1e4), [0.0, 1.0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                    atol=1e-16, events=[wall, surface], max_step=max_step)
    assert sol.status == 1, sol.message
    if sol.t_events[0].size == 0:
        return None
    xi, eta, _, area = sol.y_events[0][0]
    return xi, eta, area


def _B(theta, delta, v):
    """The parameter B of the line (δ, v) of quad_matching (``β = B v = β*(v) - δ``)."""
    return (qm._Law(theta, MU_S, MU_2, 0.28).beta_star(v) - delta) / v


# (θ, δ, v, μ_w): Coulomb ends below μs (the regime-(b) start line at 22.6°, deeper
# lines), a Coulomb and a tangent end for μs < μ_w < μ2, the rough wall, and small μ_w
# (a nearly horizontal end) near B_max and at δ < 0.
LINES = [
    (22.6, -1.474e-4, 0.12331162839479756, 0.3),
    (22.6, 1e-2, 0.1233, 0.3),
    (22.6, 1e-2, 0.1233, 0.5),
    (22.6, 0.1, 0.01, 0.5),
    (21.0, 1e-3, 0.011, 0.2),
    (28.0, -0.1367, 1.0, 0.1),
    (22.6, -0.0329, 0.12, 0.02),
    (22.6, 1e-2, 0.1233, 0.7),
]


@pytest.mark.parametrize("theta, delta, v, mu_w", LINES)
def test_line_end_vs_ode(theta, delta, v, mu_w):
    xi, eta, area = qm.xi_t(theta, delta, v, mu_w=mu_w)
    ode = _ode_end(theta, _B(theta, delta, v), v, mu_w)
    assert ode is not None and math.isfinite(xi)
    assert xi == pytest.approx(ode[0], rel=TOL_LINE)
    assert eta == pytest.approx(ode[1], rel=TOL_LINE)
    assert area == pytest.approx(ode[2], rel=TOL_LINE)


def test_line_kinds_are_covered():
    # the LINES above include both kinds of wall end for μs < μ_w < μ2 (η* is the depth
    # below which μ <= μ_w, S = 0): a Coulomb end above it, a tangency below it
    law = qm._Law(22.6, MU_S, MU_2, 0.28, mu_w=0.5)
    ends = {}
    for theta, delta, v, mu_w in LINES:
        if (theta, mu_w) == (22.6, 0.5):
            eta = qm.xi_t(theta, delta, v, mu_w=mu_w)[1]
            ends[eta < law.eta_switch(v)] = eta
    assert set(ends) == {True, False}


@pytest.mark.parametrize("v, delta", [(0.12331162839479756, 1e-2), (0.12331162839479756, 1e-8),
                                      (1 / math.sqrt(300.0), 0.03), (1e-4, 0.1), (0.0, 0.1)])
def test_lines_with_mu_w_above_mu2_are_rough(v, delta):
    # μ <= μ2 on every line, so S ≡ 0 and the end is the tangency: the rough wall's line
    rough = qm.xi_t(22.6, delta, v)
    for mu_w in (MU_2, 0.7, 1e6):
        assert qm.xi_t(22.6, delta, v, mu_w=mu_w) == rough


def test_table_mu_w_above_mu2_equals_rough_table():
    e, r = ENTRIES[(22.6, 0.7)], ROUGH[22.6]
    assert e["regime"] == "a" and e["delta_B"] == 0.0 and e["kink_h"] == []
    for name in ["h_max", "v_max", "q", "w_wall_surface", "h_bagnold"]:
        assert e[name] == pytest.approx(r[name], rel=1e-13), name


def test_xi_end_decreases_with_delta():
    # f(η; δ) - f(η; 0) = -2Δμ δ (P(0,1) - P(0,√η)): f, Φ and E decrease with δ at every
    # depth, so the end rises and ξ_end falls.  The lines that end on the wall form an
    # interval of δ, which starts at 0 at v* in regime (a) (below, E > 0: the line
    # reaches the surface) and below 0 in regime (b)
    theta, v = 22.6, _v_star(22.6)
    for mu_w, first_end in ((0.5, 0.0), (0.3, -1e-4), (0.02, -0.0374)):
        law = qm._Law(theta, MU_S, MU_2, 0.28, mu_w=mu_w)
        d_min = law.beta_star(v) - law.beta_max(v)
        deltas = d_min + (0.05 - d_min) * np.linspace(0.0, 1.0, 41)[1:] ** 2
        xi = np.array([qm.line_state(law, d, v)[0] for d in deltas])
        k = np.argmax(np.isfinite(xi))
        assert np.isfinite(xi[k:]).all() and np.all(np.diff(xi[k:]) < 0.0)
        assert math.isfinite(qm.line_state(law, first_end, v)[0])
        if mu_w == 0.5:
            assert qm.line_state(law, -1e-12, v)[0] == math.inf


@pytest.mark.parametrize("theta", THETAS)
def test_regime_switch_at_eq33(theta):
    # the Bagnold line (δ = 0, v*) reaches the surface with cos α_s = tanθ/μ2 (Eq. 33)
    # while E(0+) = tanθ - sqrt(μ2² - μ_w²): it ends at the corner iff μ_w >= μ_c
    t, v = _tan(theta), _v_star(theta)
    mu_c = math.sqrt(MU_2**2 - t * t)
    xi_s = math.exp(-next(e["z_B"] for (th, _), e in ENTRIES.items() if th == theta))
    for mu_w in (mu_c * (1 + 1e-6), mu_c * 1.02):
        xi, eta, _ = qm.xi_t(theta, 0.0, v, mu_w=mu_w)
        assert eta == 0.0 and xi == pytest.approx(xi_s, rel=1e-13)
        # Eqs. 22–24: no wall event down to η = 1e-9 (E has no interior root)
        assert _ode_end(theta, 0.5, v, mu_w, eta_stop=1e-9) is None
    # below μ_c: the end is at depth η_c > 0, the same by the ODE
    xi, eta, area = qm.xi_t(theta, 0.0, v, mu_w=mu_c * 0.98)
    ode = _ode_end(theta, 0.5, v, mu_c * 0.98)
    assert 0.0 < eta and eta == pytest.approx(ode[1], rel=TOL_LINE)
    assert xi == pytest.approx(ode[0], rel=TOL_LINE) and xi < xi_s


@pytest.mark.parametrize("theta", THETAS)
def test_eta_c_asymptote(theta):
    # μ = μ2 - Δμ u/(1+u), u = √η/v, so S ≈ S0 - μ2 Δμ u/S0 and f/η = tanθ + O(η^{3/2}):
    # E ≈ (tanθ - S0) + μ2 Δμ u/S0, and u_c = S0 (S0 - tanθ)/(μ2 Δμ) as μ_w -> μ_c-
    t, v = _tan(theta), _v_star(theta)
    mu_c = math.sqrt(MU_2**2 - t * t)
    rel = []
    for eps in (1e-3, 1e-4):
        mu_w = mu_c * (1.0 - eps)
        s0 = math.sqrt(MU_2**2 - mu_w**2)
        pred = (v * s0 * (s0 - t) / (MU_2 * DMU)) ** 2
        rel.append(abs(qm.xi_t(theta, 0.0, v, mu_w=mu_w)[1] / pred - 1.0))
    # the error is O(u_c) ∝ eps: ten times smaller for eps ten times smaller
    assert rel[1] < 2e-3 and rel[1] < 0.2 * rel[0]


def _near_bound(key):
    # the ODE check of these start lines runs with limited steps (MAX_STEP_NEAR): 2-14 s each
    return ENTRIES[key]["mu_w_critical"] - key[1] < 0.02


@pytest.mark.parametrize("key", [pytest.param(k, marks=pytest.mark.slow) if _near_bound(k)
                                 else k for k in sorted(ENTRIES)])
def test_stored_start(key):
    e = ENTRIES[key]
    theta, mu_w = key
    assert e["status"] == "ok"
    assert e["regime"] == ("a" if mu_w >= e["mu_w_critical"] else "b")
    assert e["mu_w_critical"] == pytest.approx(math.sqrt(MU_2**2 - _tan(theta) ** 2), 1e-15)
    v, xi_s = e["v_star"], math.exp(-e["z_B"])
    if e["regime"] == "a":
        assert e["delta_B"] == 0.0 and e["eta_c"] == 0.0 and e["y_B"] == 0.0
        return
    # (b): δ_B < 0 (ξ_end decreases with δ and ξ_end(0) = ξ(η_c) < ξ_s); the line
    # (δ_B, v*) of Eqs. 22–24 ends on the wall x = a (ξ = ξ_s from highprec), at y_B
    assert e["delta_B"] < 0.0 and e["eta_c"] > 0.0
    B = (qm._Law(theta, MU_S, MU_2, 0.28).beta_star(v) - e["delta_B"]) / v
    # next to the regime bound the window E < 0 of this line is narrow (Δη ~ 1e-5): scipy
    # samples events at step ends only, so the ODE's steps are limited there
    xi, eta, _ = _ode_end(theta, B, v, mu_w,
                          max_step=MAX_STEP_NEAR if _near_bound(key) else math.inf)
    assert xi == pytest.approx(xi_s, rel=TOL_LINE)
    assert eta * e["h_bagnold"] == pytest.approx(e["y_B"], rel=1e-9)
    assert e["y_B"] / e["h_bagnold"] < e["eta_c"]  # the flatter line ends higher


def test_table_covers_the_brief():
    for theta in (21.0, 22.6, 28.0):
        mus = {mw for th, mw in ENTRIES if th == theta}
        assert {0.5, 0.3, 0.2} <= mus and min(mus) < MU_S
    assert TABLE["n_sub"] == 8 and TABLE["pilot_tol"] == 1e-8


@pytest.mark.parametrize("key", sorted(ENTRIES))
def test_self_convergence_bounds(key):
    # the entry's Richardson bound (n_sub 8 vs 16, pilot 1e-8), and the runs at pilot
    # 1e-7 with n_sub 4 and 8 (a different mesh): all within 1e-9 relative
    e = ENTRIES[key]
    assert len(e["convergence"]) == 2
    for name in SCALARS:
        assert e["err"][name] <= 1e-9 * abs(e[name]), name
        for run in e["convergence"].values():
            assert abs(run[name] / e[name] - 1.0) <= 1e-9, name


@pytest.mark.parametrize("theta", [th for th in THETAS if th in ROUGH])
def test_h_max_decreases_with_mu_w_to_the_rough_limit(theta):
    rough = ROUGH[theta]
    rows = sorted((mw, e) for (th, mw), e in ENTRIES.items() if th == theta and mw < MU_2)
    h = np.array([e["h_max"] for _, e in rows] + [rough["h_max"]])
    q = np.array([e["q"] for _, e in rows] + [rough["q"]])
    h_wall = np.array([e["h_wall"] for _, e in rows])
    # more wall friction holds more of the layer; the rough wall (μ_w >= μ2) is the limit
    assert np.all(np.diff(h) < 0.0) and np.all(np.diff(q) < 0.0)
    assert np.all(np.diff(h_wall) < 0.0)
    for _, e in rows:
        assert e["h_bagnold"] == pytest.approx(rough["h_bagnold"], rel=1e-13)
        assert 0.0 < e["h_wall"] < e["h_max"]


@pytest.mark.parametrize("key", sorted(ENTRIES))
def test_kink_where_the_end_turns_tangent(key):
    # μs < μ_w < μ2: at h_B the end is near the surface (μ -> μ2 > μ_w, S > 0); at v = 0,
    # μ ≡ μs < μ_w (S ≡ 0: tangency): the march crosses the kink once.  μ_w <= μs: S > 0
    # everywhere, no kink; μ_w >= μ2: rough, no kink
    e = ENTRIES[key]
    mu_w = key[1]
    if MU_S < mu_w < MU_2:
        assert len(e["kink_h"]) == 1
        assert e["h_bagnold"] < e["kink_h"][0] < e["h_max"]
    else:
        assert e["kink_h"] == []


def test_side_wall_limit():
    # μ_w -> 0: a deep narrow flowing zone whose weight beyond the base friction μs is
    # held by the walls, 2a h (tanθ - μs) = 2 ∫_0^h μ_w y dy, i.e. tanθ = μs + μ_w h/W
    # (Taberlet et al. 2003, Jop et al. 2005)
    theta = 22.6
    t, W = _tan(theta), 2.0 * TABLE["half_width"]
    small = sorted((mw, e) for (th, mw), e in ENTRIES.items() if th == theta and mw <= 0.1)
    assert len(small) >= 3
    ratio = [e["h_max"] * mw / (W * (t - MU_S)) for mw, e in small]
    dev = np.abs(np.array(ratio) - 1.0)
    assert np.all(np.diff(dev) > 0.0)  # closer as μ_w decreases
    assert dev[0] < 5e-3
    # and the last line meets the wall close to its axis depth
    assert small[0][1]["h_wall"] / small[0][1]["h_max"] > 0.99
