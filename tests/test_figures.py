"""granflow figures: every figure of the paper is drawn, and the data behind it shows what the
paper says it shows (de Ryck, Ansart & Dodds, Figs. 2-11).

``make_all`` runs once for the module in quick mode; the tests read the data it returns.
"""

import math
import os
import subprocess
import sys

import highprec as hp
import numpy as np
import pytest

from granflow_fast import api, cli, figures

PAPER_FIGS = ["fig02", "fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
              "fig11"]
#: A 6.5 x 4.5 in, 130 dpi PNG with empty labelled axes is ~13 kB; every figure here is > 40 kB.
MIN_PNG_BYTES = 20_000
MU_S, MU_2 = 0.38, 0.64

#: make_all runs every figure (minutes): the slow lane
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    return out, figures.make_all(out, quick=True)


@pytest.fixture(scope="module")
def data(made):
    return {k: e["data"] for k, e in made[1].items()}


def test_every_figure_is_written_and_non_trivial(made):
    out, entries = made
    expected = PAPER_FIGS + ["field", "coulomb_depth", "surface_velocity", "side_wall_scaling"]
    if figures._phasemap_module() is not None:
        expected += ["phasemap", "matching_field"]
    assert list(entries) == expected
    for key, e in entries.items():
        assert os.path.dirname(e["path"]) == str(out)
        with open(e["path"], "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n", key
        assert os.path.getsize(e["path"]) > MIN_PNG_BYTES, key


def test_index_has_one_caption_line_per_figure(made):
    out, entries = made
    lines = (out / "index.md").read_text(encoding="utf-8").splitlines()
    captions = [ln for ln in lines if ln.startswith("- `")]
    assert len(captions) == len(entries)
    for e, line in zip(entries.values(), captions):
        assert line.startswith(f"- `{e['file']}` — ")
        assert "\n" not in e["caption"] and e["caption"] in line
    for n, key in enumerate(PAPER_FIGS, start=2):
        assert f"Paper Fig. {n}:" in entries[key]["caption"]
    # the flux scaling is stated, and that the experimental points are not bundled
    text = "\n".join(lines)
    assert "a √(g a)" in text and "Q/(W d √(g d))" in text
    for key in ("fig07", "fig08", "fig09"):
        assert "not bundled" in entries[key]["caption"]


def test_fig02_subcritical_line_goes_down_cycloid_reaches_the_wall(data):
    d = data["fig02"]
    (R_lo, R_hi), (lo, hi) = d["R"], d["curves"]
    assert R_lo < 1 < R_hi
    # R = 0.96: the depth Y = y/h grows all along (the line bends downwards, Sect. 3)
    assert np.all(np.diff(lo[:, 1]) > 0) and lo[-1, 1] > 1.1
    # R = 1.09: rises to the tangency point Y_t = 1 - 1/R at X_t = 1/Λ (Eq. 14)
    assert np.all(np.diff(hi[:, 1]) < 0)
    assert hi[-1, 1] == pytest.approx(1 - 1 / R_hi, rel=1e-6)
    assert hi[-1, 0] == pytest.approx(1 / api.lambda_eq14(R_hi), rel=1e-6)
    assert hi[-1, 2] == pytest.approx(math.pi / 2, rel=1e-6)


def test_fig03_dead_zone_depth_is_eq14(data):
    d = data["fig03"]
    assert d["R"] == 1.09
    assert d["Lambda"] == pytest.approx(0.2862985955094855, rel=1e-8)
    assert d["Lambda"] == pytest.approx(d["Lambda_eq14"], rel=1e-8)
    assert d["wall_tangency_depth_over_a"] == pytest.approx(d["Lambda"] * (1 - 1 / 1.09), rel=1e-8)
    assert d["x"][-1] == pytest.approx(1.0, rel=1e-8)  # the line touches the wall x = a
    assert d["y"][0] == pytest.approx(d["Lambda"], rel=1e-12)


def test_fig04_fixed_point_and_no_solution_left_of_the_cross(data):
    d = data["fig04"]
    assert d["theta_deg"] == 22.6
    assert d["psi_cross"] < d["psi_star"]
    assert np.interp(d["psi_star"], d["psi"], d["dpsi_dlnh"]) == pytest.approx(0.0, abs=1e-3)
    ns = d["no_solution"]
    assert np.all(d["psi"][ns] < d["psi_cross"]) and np.all(d["psi"][~ns] > d["psi_cross"])


def test_fig05_bagnold_depth_vanishes_at_both_ends_like_a_square_root(data):
    d = data["fig05"]
    t, h = d["tan_theta"], d["h_bagnold_over_a"]
    assert not d["failed"] and np.all(h > 0)
    assert t[0] > MU_S and t[-1] < MU_2 and t[0] - MU_S < 1e-5 and MU_2 - t[-1] < 1e-5
    i = int(np.argmax(h))
    assert 0 < i < t.size - 1
    assert h[0] < 0.1 * h[i] and h[-1] < 0.1 * h[i]
    assert np.all(np.diff(h[: i + 1]) > 0) and np.all(np.diff(h[i:]) < 0)
    # h^2 proportional to the distance to the end, for the first and last two points
    for j, k, end in ((0, 1, MU_S), (-1, -2, MU_2)):
        ratio = (h[j] ** 2 / abs(t[j] - end)) / (h[k] ** 2 / abs(t[k] - end))
        assert ratio == pytest.approx(1.0, abs=0.02)


def test_fig06_zones_nest_as_in_the_paper(data):
    d = data["fig06"]
    hb, lam, hmax = d["h_bagnold_over_a"], d["Lambda_mu_s"], d["h_max_over_a"]
    xb, yb = d["boundary"]
    assert yb[0] == pytest.approx(hb, rel=1e-12) and xb[-1] == pytest.approx(1.0, rel=1e-9)
    assert yb[-1] == pytest.approx(0.0, abs=1e-9)  # meets the free surface at the wall
    # Bagnold zone < constant-friction dead zone depth Λa < end of the matching zone h_max
    # (Sect. 4.2.2: "h_max is greater than ... Λa")
    assert hb < lam < hmax
    hx, hy = d["hmax_line"]
    assert hy[0] == pytest.approx(hmax, rel=1e-6) and hx[0] == 0.0
    assert hx.max() == pytest.approx(1.0, abs=1e-3)  # tangent to the wall
    assert len(d["iso"]) > 2 and len(d["xi"]) > 2


def test_fig07_flux_grows_with_slope_rough_wall_no_slip_turns_back(data):
    ns, ro = data["fig07"]["no_slip"], data["fig07"]["rough"]
    assert not ro["failed"] and ro["tan_theta"].size == figures.N_ROUGH_QUICK
    assert np.all(np.diff(ro["tan_theta"]) > 0)
    assert np.all(np.diff(ro["q_star"]) > 0)
    # no-slip: the flux grows with the slope up to a maximum, then falls towards μ2 (the
    # Bagnold zone thins to nothing while V_max diverges); q ~ (μ2 - tanθ)^(1/4) at the end
    q = ns["q_star"]
    i = int(np.argmax(q))
    assert ns["tan_theta"][i] > 0.55
    assert np.all(np.diff(q[: i + 1]) > 0) and np.all(np.diff(q[i:]) < 0)
    # the rough wall carries more than the no-slip wall at every slope
    assert np.all(ro["q_star"] > np.interp(ro["tan_theta"], ns["tan_theta"], q))
    # Eq. 39 (strip approximation) is below the exact flux (docs/paper-notes.md §6): the ratio
    # q / q_paper, against the 30-digit one at three slopes (the ends of the sweep, within
    # 1e-6 of μs and μ2, cost the quadrature minutes), to the claimed no-slip 1e-8
    r = q / ns["q_paper_star"]
    assert np.all(r > 1.0)
    n = q.size
    for k in sorted({n // 4, i, 3 * n // 4}):
        theta = math.degrees(math.atan(ns["tan_theta"][k]))
        assert r[k] == pytest.approx(float(hp.noslip(theta)["q_ratio"]), rel=1e-8)


def test_fig07_flux_scaling(data):
    # the curves are q* = q / (a sqrt(g a)) and V* = V_max / sqrt(g a) of solve_channel at the
    # sweep's slopes and tolerances: equal to the last bit at three of its nodes (between
    # the nodes the curve is a drawing)
    d = data["fig07"]
    assert d["grain_factor"] == pytest.approx(100 ** 1.5)
    a, g = 0.05, 9.81
    tans = figures.slopes(MU_S + figures.ROUGH_END_GAP, MU_2 - figures.ROUGH_END_GAP,
                          figures.N_ROUGH_QUICK)
    ro = d["rough"]
    assert not ro["failed"] and ro["tan_theta"].size == tans.size
    for k in (0, tans.size // 2, tans.size - 1):
        theta = math.degrees(math.atan(tans[k]))
        r = api.solve_channel(theta, rtol=ro["rtol"][k], profiles=False)
        assert ro["tan_theta"][k] == r.tan_theta
        assert ro["q_star"][k] == r.q / (a * math.sqrt(g * a))
        assert ro["v_star"][k] == r.v_max / math.sqrt(g * a)


def test_fig08_vmax_grows_with_slope(data):
    ns, ro = data["fig08"]["no_slip"], data["fig08"]["rough"]
    assert np.all(np.diff(ro["v_star"]) > 0)
    assert np.all(np.diff(ns["v_star"]) > 0)  # even where the no-slip flux falls
    assert ns["v_star"][-1] > 10 * ns["v_star"][np.argmax(ns["q_star"])]


def test_fig09_rough_depth_above_no_slip_everywhere(data):
    ns, ro = data["fig09"]["no_slip"], data["fig09"]["rough"]
    # at the same slope
    assert np.all(ro["h_over_a"] > np.interp(ro["tan_theta"], ns["tan_theta"], ns["h_over_a"]))
    assert np.all(ro["h_over_a"] > ro["h_bagnold_over_a"])
    # at the same flux, where both exist (the rough curve is monotonic in log q)
    q = ns["q_star"]
    inside = (q > ro["q_star"][0]) & (q < ro["q_star"][-1])
    assert inside.sum() > 10
    h_rough = np.interp(np.log(q[inside]), np.log(ro["q_star"]), ro["h_over_a"])
    assert np.all(h_rough > ns["h_over_a"][inside])
    assert np.all(np.diff(ro["h_over_a"]) > 0)


def test_fig10_circle_on_the_axis_profile(data):
    d = data["fig10"]
    w_c, h_c = d["circle"]
    assert np.interp(h_c, d["h_over_a"], d["w_star"]) == pytest.approx(w_c, rel=1e-6)
    assert d["wall_y_over_a"][0] == 0.0 and d["wall_w_star"][0] == pytest.approx(w_c, rel=1e-12)
    assert np.all(np.diff(d["w_star"]) < 0) and d["w_star"][-1] == 0.0
    assert d["h_over_a"][-1] == pytest.approx(d["h_max_over_a"], rel=1e-12)


def test_fig11_slopes_and_surface_velocity_near_mu2(data):
    d = data["fig11"]
    t = d["tan_theta"]
    assert t[0] > MU_S and np.all(np.diff(t) > 0)
    assert t[-3:] == pytest.approx([0.991 * MU_2, 0.994 * MU_2, 0.997 * MU_2], rel=1e-12)
    v, ww = d["v_max_star"], d["w_wall_surface_star"]
    assert np.all(np.diff(v) > 0)
    # "the surface velocity increases more rapidly than the velocities in the bulk": from
    # 0.991 to 0.997 μ2, V_max grows by ~50 %, w(0, y = a/2) by ~6 %
    (h1, w1), (h3, w3) = d["profiles"][-3], d["profiles"][-1]
    bulk = np.interp(0.5, h3, w3) / np.interp(0.5, h1, w1)
    assert v[-1] / v[-3] > 1.3 and 1.0 < bulk < 1.1
    assert (v[-1] - ww[-1]) / (v[-3] - ww[-3]) > 1.0
    for (h, w), hb in zip(d["profiles"], d["h_bagnold_over_a"]):
        assert 0 < hb < h[-1]


def test_field_has_three_zones(data):
    d = data["field"]
    zone, w = d["zone"], d["w"]
    assert set(np.unique(zone)) == {0, 1, 2}
    assert np.all(w[zone == 2] == 0.0) and np.all(w[zone < 2] >= 0.0)
    assert w[0, 0] == pytest.approx(w.max(), rel=1e-9)  # fastest on the axis at the surface


@pytest.mark.skipif(figures._phasemap_module() is None, reason="granflow_fast.phasemap absent")
def test_phasemap_no_solution_below_the_fixed_point(data):
    m = data["phasemap"]
    for j in range(m["theta_deg"].size):
        ns = m["no_solution"][j]
        if np.any(ns):
            assert m["psi"][ns].max() < m["psi_star"][j]


def test_cli_figures_quick(tmp_path, capsys):
    out = tmp_path / "figs"
    assert cli.main(["figures", "--out", str(out), "--quick"]) == 0
    assert (out / "index.md").exists()
    assert "written to" in capsys.readouterr().out


@pytest.mark.parametrize("command", [
    [sys.executable, "-m", "granflow_fast.cli", "figures", "--out"],
    [sys.executable, os.path.join(os.path.dirname(__file__), "..", "scripts", "make_figures.py"),
     "--out"],
])
def test_bad_out_dir_exits_2_with_one_line(tmp_path, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    env = dict(os.environ)
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [src, env.get("PYTHONPATH")]))
    p = subprocess.run([*command, str(blocker / "sub")], capture_output=True, text=True,
                       timeout=120, env=env)
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot create the output directory" in lines[0]


def test_coulomb_figures(data):
    # h_max/a: a smoother wall holds a deeper zone at every slope both sweeps solved
    d = data["coulomb_depth"]
    ro = d["rough"]
    for m in figures.COULOMB_MU_W:
        w = d[f"mu_w={m:g}"]
        common, i, j = np.intersect1d(w["tan_theta"], ro["tan_theta"], return_indices=True)
        assert common.size >= 5
        assert np.all(w["h_over_a"][i] > ro["h_over_a"][j] * (1 - 1e-9))
    # the surface velocity falls from V_max on the axis to the wall's slip (0 for no-slip)
    for label, (x, w) in data["surface_velocity"].items():
        assert x[0] == 0.0 and x[-1] == 1.0 and np.all(np.diff(w) < 0), label
    assert data["surface_velocity"]["no-slip wall"][1][-1] == 0.0
    # side-wall scaling: a line fits, its intercept near mu_s, slopes ordered with mu_w
    fits = data["side_wall_scaling"]["fits"]
    slopes = [fits[m]["slope"] for m in figures.COULOMB_MU_W]
    assert all(np.isfinite(slopes)) and all(a < b for a, b in zip(slopes, slopes[1:]))
    for m in figures.COULOMB_MU_W:
        assert abs(fits[m]["intercept"] - MU_S) < 0.05
