"""Phase maps: pixel-wise against api.phase_diagram and the scalar kernels; matching field
against single shootings and the rough-wall solution; files, plots and the CLI."""

import json
import math
import os

import numpy as np
import pytest

import granflow_fast as gf
from granflow_fast import cli
from granflow_fast import phasemap as pm
from granflow_fast.physics import characteristics as ch
from granflow_fast.physics import matching as mz
from granflow_fast.physics import phasemap as kp

P = gf.JopLaw().params


@pytest.fixture(scope="module")
def pmap():
    """A 32 x 32 map over the default ranges (compiles the kernel once)."""
    return pm.phase_map(res=32)


@pytest.fixture(scope="module")
def field():
    return pm.matching_field(22.6, res=(12, 10))


def test_default_ranges(pmap):
    lo, hi = math.degrees(math.atan(0.38)), math.degrees(math.atan(0.64))
    th = pmap["theta_deg"]
    assert lo < th[0] < th[-1] < hi  # the open interval, as pixel centres
    assert np.allclose(np.diff(th), (hi - lo) / 32)
    ps = pmap["psi_star"]
    assert np.all(np.isfinite(ps)) and np.all(np.diff(ps) > 0)  # ψ* rises with θ
    inside = (ps > pmap["psi"][0]) & (ps < pmap["psi"][-1])
    assert inside.mean() > 0.7  # the ψ range is around the fixed-point curve


def test_rows_equal_api_phase_diagram(pmap):
    for i, th in enumerate(pmap["theta_deg"]):
        d = gf.phase_diagram(th, psi=pmap["psi"])
        assert np.array_equal(pmap["B_star"][i], d["B_star"])
        assert np.array_equal(pmap["B_max"][i], d["B_max"])
        assert np.array_equal(pmap["dpsi_dlnh"][i], d["dpsi_dlnh"])
        assert np.array_equal(pmap["no_solution"][i], d["no_solution"])
        assert pmap["psi_star"][i] == d["psi_star"]
    # the paper's Fig. 4: no solution below the fixed point only, and not right under it
    ns = pmap["no_solution"]
    assert ns.any() and (~ns).any()
    below = pmap["psi"][None, :] < pmap["psi_star"][:, None]
    assert not np.any(ns & ~below)


def test_traces_equal_scalar_kernel(pmap):
    t = np.tan(np.radians(pmap["theta_deg"]))
    code = pmap["code"]
    assert set(np.unique(code)) <= {pm.kp.REACHED, pm.kp.NO_SOLUTION}
    for i in range(t.size):
        for j, psi in enumerate(pmap["psi"]):
            H = math.exp(-2.0 * psi)
            bs = pmap["B_star"][i, j]
            if code[i, j] == pm.kp.NO_SOLUTION:
                assert not bs < pmap["B_max"][i, j] and math.isnan(pmap["xi_s"][i, j])
                continue
            st, kind, xi, eta, ell, area, nfev = ch.builtin_trace_line(
                t[i], bs, H, 0.0, P, pmap["trace_rtol"], ch.ETA_SWITCH)
            assert (st, kind) == (ch.OK, ch.REACHED_SURFACE)
            assert pmap["xi_s"][i, j] == xi and pmap["nfev"][i, j] == nfev


def test_xi_s_accuracy_and_the_bagnold_line():
    # the pixel at ψ* is the Bagnold line: ξ_s = a / h_Bagnold (Sect. 4.2.1)
    for th in (21.5, 25.0, 31.0):
        ps = pm.psi_star(th)
        m = pm.phase_map(theta_deg=[th], psi=[ps, ps + 0.7])
        r = gf.solve_channel(th, wall="no-slip")
        assert m["xi_s"][0, 0] == pytest.approx(1.0 / r.h_bagnold_over_a, rel=1e-5)
        fine = pm.phase_map(theta_deg=[th], psi=[ps, ps + 0.7], trace_rtol=1e-10)
        assert np.allclose(m["xi_s"], fine["xi_s"], rtol=1e-5, atol=0)


def test_deterministic_threads(pmap):
    one = pm.phase_map(res=32, threads=1)
    for k in ("dpsi_dlnh", "B_star", "B_max", "xi_s", "code", "nfev", "psi_star"):
        assert np.array_equal(one[k], pmap[k], equal_nan=True), k


def test_map_without_traces(pmap):
    m = pm.phase_map(res=32, trace=False)
    assert np.array_equal(m["dpsi_dlnh"], pmap["dpsi_dlnh"])
    assert np.all(np.isnan(m["xi_s"]))
    assert set(np.unique(m["code"])) == {pm.kp.NO_SOLUTION, pm.kp.NOT_TRACED}


@pytest.mark.parametrize("kwargs", [
    {"theta_range": (32.0, 21.0)}, {"theta_range": (21.0, 95.0)}, {"psi_range": (1.0, 1.0)},
    {"psi_range": (math.nan, 1.0)}, {"res": 0}, {"res": (4, 4, 4)}, {"trace_rtol": 1.0},
    {"threads": 0}, {"theta_deg": [22.0], "theta_range": (21.0, 30.0)},
])
def test_bad_map_input(kwargs):
    with pytest.raises(ValueError):
        pm.phase_map(**kwargs)


def test_custom_law_refused():
    from numba import njit

    @njit
    def mu(I, p):
        return 0.38 + 0.26 * I / (0.28 + I)

    @njit
    def dmu(I, p):
        return 0.26 * 0.28 / (0.28 + I) ** 2

    law = gf.CustomLaw(mu, dmu, params=(), I_ref=0.28, mu_inf=0.64)
    with pytest.raises(ValueError, match="built-in"):
        pm.phase_map(res=2, law=law)


# ------------------------------------------------------------------ matching field


def test_field_pixels_equal_single_shootings(field):
    t = math.tan(math.radians(22.6))
    assert field["dpsi_dlnh"].shape == (12, 10)
    finite = np.isfinite(field["dpsi_dlnh"])
    assert finite.any() and (~finite).any()
    for i, z in enumerate(field["z"]):
        for j, psi in enumerate(field["psi"]):
            v = math.exp(psi)
            d = np.full(1, np.nan)
            e = np.empty(1)
            st = np.empty(1, dtype=np.int64)
            mz.builtin_shoot_many(t, P, field["rtol"], math.inf, np.array([v]), np.array([z]),
                                  d, e, st)
            want_code = {ch.OK: 0, mz.NO_TANGENCY: 1, mz.SHOOT_FAILED: 2}[st[0]]
            assert field["code"][i, j] == want_code
            if math.isnan(d[0]):
                assert st[0] != ch.OK
                assert math.isnan(field["dpsi_dlnh"][i, j])
                continue
            assert field["delta"][i, j] == d[0]
            want = (ch.builtin_beta_star(v, t, P) - d[0]) / v - 0.5
            assert field["dpsi_dlnh"][i, j] == want


def _assert_field_along_solution(f, n, **wall):
    # at up to n points of the solution ψ(ln h/a) inside the matching zone, dψ/d ln h of a
    # single shooting equals the solution's slope, from a quartic through 7 samples (8 per
    # march step; central differences would leave 1.5e-4 of truncation): measured within
    # 8e-7 of the field, the march's own tolerance amplified by the differentiation
    z, psi = f["solution_z"], f["solution_psi"]
    idx = np.nonzero((z > f["z_bagnold"] + 0.2) & (z < f["z_max"] - 0.2))[0][::6][:n]
    assert len(idx) >= 3
    for k in idx:
        near = slice(k - 3, k + 4)
        slope = np.polyfit(z[near] - z[k], psi[near], 4)[-2]
        m = pm.matching_field(22.6, z=[z[k]], psi=[psi[k]], solution=False, rtol=1e-10,
                              **wall)
        assert m["dpsi_dlnh"][0, 0] == pytest.approx(slope, rel=1e-5)


def test_field_is_tangent_to_the_rough_wall_solution(field):
    """Along ψ(ln h/a) of solve_channel, dψ/d ln h equals the field (the matching ODE)."""
    _assert_field_along_solution(field, 6)
    zb = field["z_bagnold"]
    # the matching starts from the fixed point: dψ/d ln h -> 0 as h -> h_B+ at ψ = ψ*,
    # while above h_B (the Bagnold zone) the lines reach the surface: no wall tangency
    near = pm.matching_field(22.6, z=[zb + 1e-4, zb + 1e-3], psi=[field["psi_star"]],
                             solution=False)["dpsi_dlnh"][:, 0]
    assert -1e-3 < near[0] < 0.0 and near[1] == pytest.approx(10 * near[0], rel=0.05)
    m = pm.matching_field(22.6, z=[zb - 0.3], psi=[field["psi_star"]], solution=False)
    assert np.isnan(m["dpsi_dlnh"][0, 0])
    assert pm.FIELD[m["code"][0, 0]] == "no_tangency"


@pytest.mark.parametrize("mu_w", [0.3, 0.5])
def test_coulomb_field_is_tangent_to_its_solution(mu_w):
    """As the rough-wall test, for a Coulomb wall in start regime (b) (0.3 < sqrt(μ2² -
    tan²θ) = 0.486 at 22.6°: lines with δ < 0 from the start) and in regime (a) (0.5)."""
    f = pm.matching_field(22.6, res=(4, 4), wall="coulomb", mu_w=mu_w)
    assert f["wall"] == "coulomb" and f["mu_w"] == mu_w
    _assert_field_along_solution(f, 4, wall="coulomb", mu_w=mu_w)
    zmax = f["z_max"]
    # the Coulomb depth differs from the rough wall's (a smoother wall, a deeper zone)
    assert zmax > math.log(gf.solve_channel(22.6, profiles=False).h_max_over_a)


def test_coulomb_field_at_mu_2_is_the_rough_field(field):
    # μ_w >= μ2 = μ(I -> ∞): every line ends tangent, the same shootings bit for bit
    c = pm.matching_field(22.6, res=(12, 10), wall="coulomb", mu_w=0.7, solution=False)
    assert np.array_equal(c["dpsi_dlnh"], field["dpsi_dlnh"], equal_nan=True)
    assert np.array_equal(c["code"], field["code"])


def test_cli_coulomb_field(tmp_path, capsys):
    f_out = tmp_path / "c.npz"
    assert cli.main(["phase", "--matching", "--theta", "22.6", "--res", "4", "--wall",
                     "coulomb", "--mu-w", "0.3", "--out", os.fspath(f_out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["wall"] == "coulomb" and summary["mu_w"] == 0.3
    f = pm.load_map(f_out)
    assert f["wall"] == "coulomb" and f["mu_w"] == 0.3 and f["dpsi_dlnh"].shape == (4, 4)
    png = tmp_path / "c.png"
    pm.plot_matching_field(f, png)
    assert png.stat().st_size > 0


def test_no_tangency_is_nan():
    # shallow (h << h_B) and fast (ψ > ψ*): the line reaches the surface before the wall
    ps = pm.psi_star(22.6)
    m = pm.matching_field(22.6, z=[-2.6], psi=[ps + 0.6], solution=False)
    assert np.isnan(m["dpsi_dlnh"]).all() and np.isnan(m["delta"]).all()
    assert (m["code"] == 1).all() and pm.FIELD[1] == "no_tangency"


def test_field_codes_match_the_values(field):
    # code 0 exactly where the field is finite; the default field holds both kinds
    assert field["code"].dtype == np.int8
    np.testing.assert_array_equal(field["code"] == 0, np.isfinite(field["dpsi_dlnh"]))
    np.testing.assert_array_equal(field["code"] == 0, np.isfinite(field["delta"]))
    assert set(np.unique(field["code"])) <= set(pm.FIELD)


def test_field_threads(field):
    one = pm.matching_field(22.6, res=(12, 10), threads=1, solution=False)
    assert np.array_equal(one["dpsi_dlnh"], field["dpsi_dlnh"], equal_nan=True)


# ------------------------------------------------------------------ files, plots, CLI


def test_save_load_and_plots(pmap, field, tmp_path):
    for m, plot in ((pmap, pm.plot_phase_map), (field, pm.plot_matching_field)):
        path = tmp_path / f"{m['kind']}.npz"
        pm.save_map(m, path)
        back = pm.load_map(path)
        assert set(back) == set(m)
        for k, v in m.items():
            if isinstance(v, np.ndarray):
                assert np.array_equal(back[k], v, equal_nan=True), k
            else:
                assert back[k] == v, k
        png = tmp_path / f"{m['kind']}.png"
        plot(back, png)
        assert png.stat().st_size > 10_000
        assert not [n for n in os.listdir(tmp_path) if n.endswith(".tmp")]


def test_cli_phase_map(tmp_path, capsys):
    out, png = tmp_path / "m.npz", tmp_path / "m.png"
    assert cli.main(["phase", "--theta-range", "21:32", "--psi-range", "-3:2", "--res", "16x8",
                     "--out", os.fspath(out), "--plot", os.fspath(png)]) == 0
    assert "16 x 8 pixels" in capsys.readouterr().out
    m = pm.load_map(out)
    assert m["dpsi_dlnh"].shape == (16, 8) and png.stat().st_size > 0
    assert m["theta_deg"][0] == 21.0 + 11.0 / 32 and m["psi"][-1] == 2.0 - 5.0 / 16
    f_out = tmp_path / "f.npz"
    capsys.readouterr()
    assert cli.main(["phase", "--matching", "--theta", "22.6", "--res", "6", "--out",
                     os.fspath(f_out), "--json"]) == 0
    f = pm.load_map(f_out)
    assert f["kind"] == "matching"
    summary = json.loads(capsys.readouterr().out)
    codes, counts = np.unique(f["code"], return_counts=True)
    assert summary["pixels_by_code"] == {pm.FIELD[int(c)]: int(n)
                                         for c, n in zip(codes, counts)}
    assert summary["no_tangency_pixels"] == int(np.count_nonzero(f["code"] == 1)) > 0
    assert summary["shoot_failed_pixels"] == 0


def test_cli_fig4_still_works(tmp_path, capsys):
    png = tmp_path / "fig4.png"
    assert cli.main(["phase", "--theta", "22.6", "--plot", os.fspath(png)]) == 0
    assert "fixed point psi*" in capsys.readouterr().out and png.stat().st_size > 0


@pytest.mark.parametrize("argv", [
    ["--theta-range", "32:21"], ["--theta-range", "21:21"], ["--theta-range", "a:b"],
    ["--theta-range", "21:nan"], ["--psi-range", "-3"], ["--psi-range", "1:-1"],
    ["--res", "0"], ["--res", "ten"], ["--theta", "22", "--theta-range", "21:30"],
    ["--matching"], ["--res", "4", "--out", "/nonexistent/dir/m.npz"],
    ["--matching", "--theta", "22.6", "--wall", "coulomb"],
    ["--matching", "--theta", "22.6", "--mu-w", "0.3"],
    ["--matching", "--theta", "22.6", "--wall", "coulomb", "--mu-w", "-0.1"],
    ["--wall", "coulomb", "--mu-w", "0.3"],
])
def test_cli_phase_bad_input_exit_2(argv, tmp_path, capsys):
    out = tmp_path / "x.npz"
    extra = [] if "--out" in argv else ["--out", os.fspath(out)]
    assert cli.main(["phase", *argv, *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("granflow") and err.count("\n") == 1
    assert not out.exists()


def test_a_failed_shooting_is_not_reported_as_no_tangency():
    # A shooting that cannot run (non-finite v or z, which the Python layer refuses)
    # ends SHOOT_FAILED; the pixel says so instead of passing for "no tangency".
    t = math.tan(math.radians(22.6))
    addr = kp.SHOOT_MANY.address()
    for v, z, want in ((math.nan, -2.0, kp.FIELD_SHOOT_FAILED),
                       (0.1, math.nan, kp.FIELD_SHOOT_FAILED),
                       (0.1, -50.0, kp.FIELD_NO_TANGENCY)):
        dpsi, delta, code = kp.matching_pixel(addr, t, P, 1e-8, math.inf, v, z,
                                              np.empty(1), np.empty(1), np.empty(1),
                                              np.empty(1),
                                              np.empty(1, dtype=np.int64))
        assert code == want and math.isnan(dpsi) and math.isnan(delta)


def test_plot_marks_failed_shootings(field, tmp_path):
    f = dict(field)
    f["code"] = field["code"].copy()
    f["dpsi_dlnh"] = field["dpsi_dlnh"].copy()
    f["code"][3, 4] = kp.FIELD_SHOOT_FAILED
    f["dpsi_dlnh"][3, 4] = np.nan
    path = tmp_path / "field.png"
    pm.plot_matching_field(f, path)
    assert path.stat().st_size > 10_000
    old = {k: v for k, v in field.items() if k != "code"}   # a file from before the codes
    pm.plot_matching_field(old, tmp_path / "old.png")
    assert (tmp_path / "old.png").stat().st_size > 10_000
