"""The 2D μ(I) reference solve of the cross-section (granflow_fast.reference.pde).

Independent answers: a manufactured solution of the regularised operator (its source by
complex-step differentiation of the flux, written here from Eq. 31), the 1D layer on a rough
base (the corrected Eq. 34, ``api.thin_layer_profile``), scipy quadrature of μ(I) for the
energy density, finite differences of the energy for its gradient, and invariants (a
Coulomb wall with ``μ_w >= μ2`` is a no-slip wall; the flow does not feel the domain's depth).
Small channels (a = 20 d) and coarse meshes keep the file short; docs/model-accuracy.md has the
full-size convergence study.
"""

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

pytest.importorskip("skfem")

from granflow_fast import JopLaw, LinearLaw, api, cli  # noqa: E402
from granflow_fast.reference import pde  # noqa: E402

THETA = 25.0
A_SMALL = 0.01  # half-width 20 d
MESH = (16, 16)
EPS = 1e-3


@pytest.fixture(scope="module")
def rough():
    return pde.solve_pde(THETA, half_width=A_SMALL, mesh=MESH, eps=EPS)


# ----------------------------------------------------------------------------- pieces


@pytest.mark.parametrize("law", [JopLaw(), JopLaw(mu_s=0.2, mu_2=0.5, I0=0.1), LinearLaw(b=0.7)])
def test_energy_density_is_the_integral_of_mu(law):
    """M(I) = ∫_0^I μ (the energy density y b M(s/b)), against scipy quadrature of mu_of_I."""
    for I in (1e-6, 0.03, 0.5, 7.0, 300.0):
        ref, _ = quad(lambda x: float(law.mu_of_I(x)), 0.0, I, epsabs=0, epsrel=1e-13,
                      limit=200)
        assert pde._mu_antiderivative(I, law.params) == pytest.approx(ref, rel=1e-11)


def _small_problem(no_slip=False, mu_w=0.64, n=6):
    law = JopLaw()
    return pde._Problem(20.0, 12.0, n, n, math.tan(math.radians(THETA)),
                        math.cos(math.radians(THETA)), law.params, mu_w, no_slip)


@pytest.mark.parametrize("no_slip", [False, True])
def test_gradient_is_the_derivative_of_the_energy(no_slip):
    """The residual (flux and wall terms) is dJ/dw: central differences of J."""
    prob = _small_problem(no_slip)
    rng = np.random.default_rng(1)
    X = prob.basis.doflocs
    w = (1.0 - X[1] / 12.0) * (2.0 + np.cos(X[0] / 7.0)) + 0.1 * rng.standard_normal(prob.n_dofs)
    w[prob.fixed] = 0.0
    d = rng.standard_normal(prob.n_dofs)
    d[prob.fixed] = 0.0
    eps = 0.05
    R, K = prob.linearise(w, eps)
    h = 1e-5
    fd = (prob.energy(w + h * d, eps) - prob.energy(w - h * d, eps)) / (2 * h)
    assert R @ d == pytest.approx(fd, rel=1e-7)
    # and the Hessian is the derivative of the residual
    R2, _ = prob.linearise(w + h * d, eps)
    R1, _ = prob.linearise(w - h * d, eps)
    fdH = (R2 - R1) / (2 * h)
    free = prob.free
    np.testing.assert_allclose((K @ d)[free], fdH[free], rtol=1e-5,
                               atol=1e-6 * np.max(np.abs(fdH)))


def test_picard_step_decreases_the_energy():
    """The Picard (Kačanov) step, the fallback of the damped Newton method, decreases J
    at full step from any state (it minimises a quadratic majorant)."""
    prob = _small_problem()
    rng = np.random.default_rng(2)
    eps = 1e-3
    for _ in range(3):
        w = 3.0 * rng.random(prob.n_dofs)
        w[prob.fixed] = 0.0
        R, Kp = prob.linearise(w, eps, picard=True)
        d = prob.step(R, Kp)
        assert prob.energy(w + d, eps) < prob.energy(w, eps)


# ----------------------------------------------------------------------------- manufactured


def test_manufactured_solution_converges_at_order_3():
    """``w = cos(πx/2A)(1 - (y/D)²)`` solves the regularised operator with the source
    ``f = -∇·(μ(I_ε) y ∇w/s_ε)`` (complex-step derivatives of the flux); P2 elements converge
    at order 3 in L2 (theory: k + 1 = 3), measured on three meshes."""
    law = JopLaw()
    A, D, eps, c = 4.0, 3.0, 0.1, math.cos(math.radians(THETA))

    def mu(I):  # Eq. 31, written independently of the package
        return law.mu_s + (law.mu_2 - law.mu_s) * I / (law.I0 + I)

    k = math.pi / (2 * A)

    def w_ex(x, y):
        return np.cos(k * x) * (1 - (y / D) ** 2)

    def flux(x, y):
        gx = -k * np.sin(k * x) * (1 - (y / D) ** 2)
        gy = -2 * y / D**2 * np.cos(k * x)
        s = np.sqrt(gx * gx + gy * gy + eps * eps)
        m = mu(s / np.sqrt(c * y)) * y / s
        return m * gx, m * gy

    def source(x, y):
        h = 1e-30
        return -(flux(x + 1j * h, y)[0].imag + flux(x, y + 1j * h)[1].imag) / h

    errs = []
    for n in (4, 8, 16):
        prob = pde._Problem(A, D, n, n, 1.0, c, law.params, 0.0, True, source=source)
        w, ok, _ = prob.newton(np.zeros(prob.n_dofs), eps)
        assert ok
        u = np.asarray(prob.basis.interpolate(w))
        X = np.asarray(prob.basis.global_coordinates())
        errs.append(math.sqrt(np.sum((u - w_ex(X[0], X[1])) ** 2 * prob.dx)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.8), orders
    assert errs[-1] < 1e-4


# ----------------------------------------------------------------------------- physics


def test_wide_channel_is_the_1d_layer():
    """A channel 40 times wider than deep on a rough base (w = 0 at y = D): on the axis,
    the 1D μ(I) layer of the corrected Eq. 34 (``thin_layer_profile``)."""
    D = 0.005
    r = pde.solve_pde(THETA, half_width=40 * D, depth=D, mesh=(8, 16), eps=EPS)
    assert r.success, r.message
    ref = api.thin_layer_profile(THETA, D, y=r.profile_h)
    V = ref["w"][0]
    assert r.V_max == pytest.approx(V, rel=2e-3)
    assert np.max(np.abs(r.profile_w - ref["w"])) < 3e-3 * V
    # the whole layer flows: |τ|/P > μs down to the base
    assert r.h_max == pytest.approx(D, rel=1e-9)


@pytest.mark.slow
def test_coulomb_wall_above_mu2_is_no_slip(rough):
    """μ_w >= μ2 = μ(I -> ∞) is the no-slip wall: the strong condition w = 0, the relaxed one
    (wall friction μ2, the default) and a Coulomb wall of friction 2 give the same flow."""
    strong = pde.solve_pde(THETA, half_width=A_SMALL, mesh=MESH, eps=EPS, no_slip="strong")
    coulomb = pde.solve_pde(THETA, half_width=A_SMALL, mesh=MESH, eps=EPS, wall="coulomb",
                            mu_w=2.0)
    for r in (strong, coulomb):
        assert r.success
        # the discrete shear layer at the wall, one row of cells thick, costs a little more
        # than the relaxed wall's μ2 P |w|: a few 1e-3 on this coarse mesh
        for k in ("V_max", "q", "h_max"):
            assert getattr(r, k) == pytest.approx(getattr(rough, k), rel=6e-3), k
    assert strong.w_wall_surface == 0.0
    assert coulomb.w_wall_surface < 1e-3 * rough.V_max


@pytest.mark.slow
def test_flowing_depth_independent_of_the_domain_depth(rough):
    """A deeper domain (the same mesh above, more rows below) leaves the flow unchanged: the
    bottom lies in the static heap."""
    deep = pde.solve_pde(THETA, half_width=A_SMALL, mesh=MESH, eps=EPS, depth=1.5 * rough.depth)
    assert deep.success
    assert deep.n_dofs > rough.n_dofs
    for k in ("V_max", "q", "w_wall_surface"):
        assert getattr(deep, k) == pytest.approx(getattr(rough, k), rel=1e-3), k
    # the depths converge in ε like ε^(1/2): their extrapolation is the less accurate
    assert deep.h_max == pytest.approx(rough.h_max, rel=5e-3)
    assert deep.h_wall == pytest.approx(rough.h_wall, rel=3e-2)
    assert rough.h_max < 0.8 * rough.depth
    # at finite ε the static heap creeps, more in a deeper domain: only the limit agrees
    assert deep.eps_values["q"][-1] > rough.eps_values["q"][-1] * (1 + 1e-2)


@pytest.mark.slow
def test_weak_coulomb_wall_slides_more(rough):
    """μ_w < μs: the wall slides at every depth of the flowing zone, faster than the rough
    wall's, and the flow is deeper and faster (as in the construction, docs/paper-notes.md §10)."""
    c = pde.solve_pde(THETA, half_width=A_SMALL, mesh=MESH, eps=EPS, wall="coulomb", mu_w=0.3)
    assert c.success
    assert c.w_wall_surface > rough.w_wall_surface
    assert c.V_max > rough.V_max and c.q > rough.q and c.h_max > rough.h_max
    # the wall slides deeper down than the rough wall (which holds below a thin layer)
    assert c.h_wall > 2 * rough.h_wall > 0


# ----------------------------------------------------------------------------- API


def test_result_and_status(rough):
    assert rough.status == "ok" and rough.success
    assert rough.n_newton > 0 and rough.n_continuation >= 3
    assert rough.Q == pytest.approx(2 * A_SMALL * rough.q)
    assert rough.surface_w[0] == pytest.approx(rough.eps_values["V_max"][-1])
    d = rough.to_dict()
    json.dumps(d, allow_nan=False)
    assert set(pde.SCALARS) <= set(d)


def test_no_steady_flow_is_a_result():
    r = pde.solve_pde(15.0, half_width=A_SMALL, mesh=(4, 4))
    assert r.status == "no_steady_flow" and not r.success
    assert math.isnan(r.V_max)


def test_newton_failure_is_a_status(monkeypatch):
    monkeypatch.setattr(pde, "NEWTON_MAXITER", 1)
    r = pde.solve_pde(THETA, half_width=A_SMALL, mesh=(4, 4), eps=1e-2)
    assert r.status == "failed"
    assert "did not converge" in r.message
    assert math.isnan(r.V_max) and math.isnan(r.q)


@pytest.mark.parametrize("kw", [
    dict(theta_deg=95.0), dict(theta_deg=float("nan")), dict(half_width=-1.0),
    dict(wall="glass"), dict(wall="coulomb"), dict(wall="coulomb", mu_w=-0.1),
    dict(mu_w=0.3), dict(mesh="huge"), dict(mesh=(1, 4)), dict(eps=1.0), dict(eps=0.0),
    dict(depth=-0.01), dict(no_slip="maybe"), dict(law="jop"),
])
def test_bad_input_raises_value_error(kw):
    args = dict(theta_deg=THETA, half_width=A_SMALL, mesh=(4, 4))
    args.update(kw)
    theta = args.pop("theta_deg")
    with pytest.raises((ValueError, TypeError)):
        pde.solve_pde(theta, **args)


# ----------------------------------------------------------------------------- CLI


def test_cli_pde_json(capsys):
    code = cli.main(["pde", "--theta", "25", "--half-width", "0.01", "--mesh", "6x6",
                     "--eps", "1e-2", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["mesh"] == [6, 6]
    assert d["V_max"] > 0 and d["q"] > 0 and 0 < d["h_max"] < d["depth"]


@pytest.mark.parametrize("argv", [
    ["pde", "--wall", "coulomb"], ["pde", "--mesh", "big"], ["pde", "--theta", "abc"],
    ["pde", "--eps", "-1"], ["pde", "--mu-w", "0.3"],
])
def test_cli_pde_bad_input_exits_2(argv, capsys):
    with pytest.raises(SystemExit) as e:
        raise SystemExit(cli.main(argv))
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_plot_pde_comparison(rough, tmp_path):
    """The comparison figure draws from a PDE result alone (no construction given)."""
    from granflow_fast import plotting

    out = tmp_path / "pde.png"
    plotting.plot_pde_comparison(rough, None, out)
    assert out.stat().st_size > 10_000


def test_cli_pde_without_scikit_fem_exits_2(monkeypatch, capsys):
    """Without scikit-fem (not a dependency of the main path): exit 2 and one line naming
    the extra to install."""
    import sys

    monkeypatch.setitem(sys.modules, "skfem", None)
    assert cli.main(["pde", "--mesh", "4x4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "granflow_fast[pde]" in err


@pytest.mark.parametrize("p", [0.5, 1.0, 2.0])
def test_eps_extrapolation_recovers_the_limit_of_a_power_law(p):
    # f(ε) = f0 + c ε^p at ε = 4, 2, 1 (units of the last ε): the observed order is p and
    # the order-p extrapolation is f0 exactly; the bar covers the distance to f0
    from granflow_fast.reference import pde

    f0, c = 0.3, 0.07
    vals = [f0 + c * e**p for e in (4.0, 2.0, 1.0)]
    x, bar = pde._extrapolate_eps(*vals)
    assert x == pytest.approx(f0, rel=1e-12)
    assert bar >= 0.0
    # Richardson over meshes, ratio 2, the same sequence: the limit and the error of f3
    x, bar, order = pde._richardson(vals, 2.0)
    assert order == pytest.approx(p, rel=1e-12)
    assert x == pytest.approx(f0, rel=1e-12)
    assert bar == pytest.approx(abs(vals[-1] - f0), rel=1e-12)


def test_extrapolation_is_refused_outside_the_asymptotic_range():
    # differences that grow or change sign: no extrapolation, the last value with the
    # larger difference as its bar
    from granflow_fast.reference import pde

    for vals in ([1.0, 1.1, 1.3], [1.0, 1.1, 1.05]):
        x, bar = pde._extrapolate_eps(*vals)
        assert x == vals[-1] and bar == pytest.approx(max(0.1, abs(vals[2] - vals[1])))
        x, bar, order = pde._richardson(vals, 2.0)
        assert x == vals[-1] and bar == pytest.approx(max(0.1, abs(vals[2] - vals[1])))
