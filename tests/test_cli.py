"""The granflow command line: JSON output, readable output, exit status 2 on bad input."""

import json
import subprocess
import sys

import pytest

from granflow_fast import cli


def run(*argv):
    """Run the CLI in a subprocess, as a user would (python -m keeps it on this interpreter)."""
    p = subprocess.run([sys.executable, "-m", "granflow_fast.cli", *argv],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_deadzone_json():
    code, out, err = run("deadzone", "--R", "1.09", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["status"] == "ok"
    assert d["R"] == 1.09
    assert d["Lambda"] == pytest.approx(0.2862985955094855, rel=1e-8)
    assert d["wall_tangency_depth_over_a"] == pytest.approx(0.2862985955094855 * (1 - 1 / 1.09), rel=1e-8)


def test_deadzone_no_steady_flow_is_a_result(capsys):
    assert cli.main(["deadzone", "--R", "0.96", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "no_steady_flow"
    assert d["Lambda"] is None


def test_deadzone_theta_mu_readable(capsys):
    assert cli.main(["deadzone", "--theta", "25", "--mu", "0.4"]) == 0
    out = capsys.readouterr().out
    assert "Lambda" in out and "status: ok" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["deadzone", "--R", "nan"],
        ["deadzone", "--R", "-1"],
        ["deadzone", "--R", "abc"],
        ["deadzone", "--theta", "25"],
        ["deadzone", "--R", "1.1", "--theta", "25", "--mu", "0.4"],
        ["deadzone", "--theta", "100", "--mu", "0.4"],
        ["solve", "--theta", "nan"],
        ["solve", "--theta", "22.6", "--half-width", "-0.05"],
        ["solve", "--theta", "22.6", "--diameter", "0"],
        ["solve", "--theta", "22.6", "--mu-s", "0.7", "--mu-2", "0.6"],
        ["solve", "--theta", "twenty"],
        ["solve", "--theta", "22.6", "--rtol", "1"],
        ["solve", "--wall", "coulomb"],
        ["solve", "--wall", "coulomb", "--mu-w", "-0.3"],
        ["solve", "--wall", "coulomb", "--mu-w", "inf"],
        ["solve", "--wall", "coulomb", "--mu-w", "0.3", "--plot", "/tmp/never_written.png"],
        ["solve", "--mu-w", "0.3"],
        ["solve", "--flux", "0"],
        ["solve", "--flux", "1e-3", "--theta", "22.6"],
        ["solve", "--solid-fraction", "1.5"],
        ["solve", "--layer-depth", "-1"],
        ["sweep", "--theta", "22", "--wall", "coulomb", "--out", "/nonexistent/x"],
        ["sweep", "--theta", "22", "--mu-w", "0.3", "--out", "/nonexistent/x"],
        ["nosuchcommand"],
    ],
)
def test_bad_input_exit_2_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        code = cli.main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0]


def test_solve_noslip_json(capsys):
    assert cli.main(["solve", "--theta", "22.6", "--wall", "no-slip", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("status", "theta_deg", "tan_theta", "H_star", "psi_star", "B_max_at_H_star",
                "h_bagnold", "L_theta", "surface_slope", "v_max", "q", "q_paper"):
        assert key in d
    assert d["status"] == "ok"


def test_solve_outside_range_is_a_status(capsys):
    assert cli.main(["solve", "--theta", "15", "--wall", "no-slip", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "no_steady_flow"


@pytest.mark.slow  # a subprocess that imports matplotlib and draws
def test_deadzone_plot(tmp_path):
    f = tmp_path / "dz.png"
    code, out, err = run("deadzone", "--R", "1.09", "--plot", str(f))
    assert code == 0, err
    assert f.stat().st_size > 10_000


def test_solve_coulomb_json_and_profiles(capsys, tmp_path):
    import csv

    f = tmp_path / "p.csv"
    assert cli.main(["solve", "--theta", "22.6", "--wall", "coulomb", "--mu-w", "0.3", "--json",
                     "--profiles", str(f)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["wall"] == "coulomb" and d["mu_w"] == 0.3
    assert d["Q"] == pytest.approx(2 * 0.05 * d["q"], rel=1e-15)
    assert 0 < d["h_wall"] < d["h_max"]
    rows = list(csv.reader(open(f)))
    assert rows[0] == ["location", "coordinate", "value_m", "w_m_per_s"]
    where = {r[0] for r in rows[1:]}
    assert where == {"axis", "wall", "surface"}
    surface = [r for r in rows[1:] if r[0] == "surface"]
    assert float(surface[0][2]) == 0.0 and float(surface[0][3]) == pytest.approx(d["v_max"])


def test_solve_flux_readable(capsys):
    assert cli.main(["solve", "--theta", "24", "--wall", "no-slip", "--json"]) == 0
    Q = json.loads(capsys.readouterr().out)["Q"]
    assert cli.main(["solve", "--flux", repr(Q), "--wall", "no-slip"]) == 0
    out = capsys.readouterr().out
    assert "theta = 24 deg" in out and "status: ok" in out
