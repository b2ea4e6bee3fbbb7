"""Parameter sweeps: equal to solve_channel, deterministic, resumable after kill -9, on Dask, CLI."""

import importlib
import json
import math
import os
import signal
import subprocess
import sys
import time

import numba
import numpy as np
import pytest

import granflow_fast as gf
from granflow_fast import cli

sw = importlib.import_module("granflow_fast.sweep")  # the module (gf.sweep is the function)

# slopes across the whole range (tan: 0.364 ... 0.65), with both ends outside (μs, μ2), and
# one within api.NEAR_MU2 of μ2 (where solve_channel's default rough-wall rtol is tighter)
THETAS = [20.0, 21.0, 22.6, 25.0, 28.0, 31.0, 32.4, math.degrees(math.atan(0.6395)), 33.0]


@pytest.fixture(scope="module")
def both():
    """A small grid over both walls (compiles the sweep kernel once)."""
    return gf.sweep(THETAS, wall="both", progress=False)


def _equal(a, b):
    """Bit-identical columns (NaNs in the same places)."""
    return all(np.array_equal(a[c], b[c], equal_nan=True) for c in sw.COLUMNS)


def test_columns_and_grid_order(both):
    assert set(both) == set(sw.COLUMNS)
    assert both.shape == (len(THETAS), 1, 1, 1, 2)
    assert both.n_points == both.n_done == 2 * len(THETAS)
    assert both.complete
    assert np.array_equal(both["theta_deg"], np.repeat(THETAS, 2))
    assert np.array_equal(both["wall"], np.tile([0, 1], len(THETAS)))  # wall varies fastest
    assert np.array_equal(both.grid("theta_deg")[:, 0, 0, 0, 1], THETAS)
    for c in sw.FLOAT_COLUMNS:
        assert both[c].dtype == np.float64
    for c in ("status", "nfev", "wall"):
        assert both[c].dtype == np.int64


@pytest.mark.parametrize("wall", ["rough", "no-slip"])
def test_rows_equal_solve_channel_bit_for_bit(both, wall):
    code = sw.WALLS.index(wall)
    for k in np.nonzero(both["wall"] == code)[0]:
        r = gf.solve_channel(float(both["theta_deg"][k]), wall=wall, profiles=False)
        d = r.to_dict()
        assert sw.STATUS[int(both["status"][k])] == r.status
        for c in sw.FLOAT_COLUMNS:
            want = getattr(r, c)
            got = both[c][k]
            assert (got == want) or (math.isnan(got) and math.isnan(want)), (c, got, want)
        for c in ("nfev", "n_outer_steps", "n_shootings"):
            assert both[c][k] == d[c], c
    ok = (both["wall"] == code) & (both["status"] == 0)
    assert np.count_nonzero(ok) == 7  # the seven slopes inside (atan 0.38, atan 0.64)


def test_law_parameters_equal_solve_channel():
    r = gf.sweep(26.0, mu_s=[0.3, 0.35], mu_2=0.7, I0=[0.2, 0.5], wall="both", progress=False)
    assert r.shape == (1, 2, 1, 2, 2)
    for k in range(r.n_points):
        law = gf.JopLaw(mu_s=r["mu_s"][k], mu_2=r["mu_2"][k], I0=r["I0"][k])
        ref = gf.solve_channel(26.0, law=law, wall=sw.WALLS[r["wall"][k]], profiles=False)
        assert ref.status == "ok"
        for c in ("H_star", "h_bagnold", "v_max", "q", "q_paper", "h_max", "w_wall_surface"):
            want, got = getattr(ref, c), r[c][k]
            assert got == want or (math.isnan(got) and math.isnan(want)), c


def test_deterministic_for_any_thread_count_and_chunking(both):
    one = gf.sweep(THETAS, wall="both", threads=1, chunk_size=3, progress=False)
    two = gf.sweep(THETAS, wall="both", threads=2, chunk_size=5, progress=False)
    assert _equal(one, both) and _equal(two, both)


def test_thread_count_is_restored():
    before = numba.get_num_threads()
    gf.sweep(25.0, wall="no-slip", threads=1, progress=False)
    assert numba.get_num_threads() == before


def test_every_point_gets_a_status():
    r = gf.sweep([10.0, 25.0], mu_s=[0.38, 0.7], mu_2=0.64, wall="no-slip", progress=False)
    names = [sw.STATUS[int(s)] for s in r["status"]]
    # (10°, μs .38): below μs; (10°, .7 > μ2): invalid; (25°, .38): ok; (25°, .7): invalid
    assert names == ["no_steady_flow", "invalid", "ok", "invalid"]
    assert r.status_counts() == {"invalid": 2, "no_steady_flow": 1, "ok": 1}
    assert np.isnan(r["v_max"][[0, 1, 3]]).all() and np.isfinite(r["v_max"][2])
    assert set(sw.STATUS.values()) >= {"ok", "no_steady_flow", "failed", "invalid", "pending"}


@pytest.mark.parametrize("kwargs", [
    {"theta_deg": math.nan}, {"theta_deg": [22.0, 95.0]}, {"theta_deg": []},
    {"theta_deg": "abc"}, {"theta_deg": 25.0, "mu_s": -0.1}, {"theta_deg": 25.0, "I0": 0.0},
    {"theta_deg": 25.0, "wall": "smooth"}, {"theta_deg": 25.0, "threads": 0},
    {"theta_deg": 25.0, "threads": 10_000}, {"theta_deg": 25.0, "chunk_size": 0},
    {"theta_deg": 25.0, "rtol": 1.0}, {"theta_deg": 25.0, "half_width": -1.0},
])
def test_bad_input_raises_before_writing(kwargs, tmp_path):
    out = tmp_path / "s"
    with pytest.raises(ValueError):
        gf.sweep(**kwargs, out=out, progress=False)
    assert not out.exists()


def test_resume_needs_out():
    with pytest.raises(ValueError, match="out="):
        gf.sweep(25.0, resume=True, progress=False)


def test_progress_bar(capsys):
    gf.sweep([22.0, 23.0], wall="no-slip", progress=True)
    err = capsys.readouterr().err
    assert "sweep" in err and "2/2" in err and "pt/s" in err


# --------------------------------------------------------------------- files, resume


def test_out_load_and_resume_in_process(tmp_path, both):
    out = tmp_path / "s"
    r = gf.sweep(THETAS, wall="both", out=out, chunk_size=3, progress=False)
    assert r.n_computed == r.n_points and r.computed_chunks == list(range(6))  # 18 points
    assert _equal(r, both) and _equal(gf.load_sweep(out), both)
    assert _equal(gf.load_sweep(out / "manifest.json"), both)
    m = json.loads((out / "manifest.json").read_text())
    assert m["complete"] and m["done"] == list(range(6)) and m["n_done_points"] == 18
    with pytest.raises(FileExistsError):
        gf.sweep(THETAS, wall="both", out=out, progress=False)
    with pytest.raises(ValueError, match="different sweep"):
        gf.sweep(THETAS[:-1], wall="both", out=out, resume=True, progress=False)
    with pytest.raises(ValueError, match="chunk_size"):
        gf.sweep(THETAS, wall="both", out=out, resume=True, chunk_size=4, progress=False)
    again = gf.sweep(THETAS, wall="both", out=out, resume=True, progress=False)
    assert again.n_computed == 0 and _equal(again, both)
    # lose two chunks: exactly those are recomputed; a chunk file the manifest does not list
    # yet (killed between the rename and the manifest update) is kept
    (out / "chunks" / "chunk_000001.npy").unlink()
    (out / "chunks" / "chunk_000004.npy").unlink()
    m["done"] = [0, 2, 3]
    (out / "manifest.json").write_text(json.dumps(m))
    (out / "chunks" / "chunk_000003.npy.123.tmp").write_bytes(b"half a chunk")
    partial = gf.load_sweep(out)
    assert partial.n_done == 18 - 6
    assert np.all(partial["status"][3:6] == sw.PENDING) and np.isnan(partial["v_max"][3:6]).all()
    assert partial["theta_deg"][4] == both["theta_deg"][4]  # inputs are there for every point
    resumed = gf.sweep(THETAS, wall="both", out=out, resume=True, progress=False)
    assert resumed.computed_chunks == [1, 4] and resumed.n_computed == 6
    assert _equal(resumed, both)
    assert not any(n.endswith(".tmp") for n in os.listdir(out / "chunks"))


def test_a_second_writer_is_refused(tmp_path):
    out = tmp_path / "s"
    gf.sweep(25.0, wall="no-slip", out=out, progress=False)
    store = sw._Store(os.fspath(out), sw._Spec.from_manifest(sw._read_manifest(out)), True, 1,
                      False)
    try:
        with pytest.raises(RuntimeError, match="another sweep"):
            gf.sweep(25.0, wall="no-slip", out=out, resume=True, progress=False)
    finally:
        store.close()


KILL_THETAS = np.linspace(21.5, 31.5, 64).tolist()  # rough wall: ~30 ms a point, 16 chunks


@pytest.mark.slow
def test_kill9_mid_run_then_resume(tmp_path):
    out = tmp_path / "killed"
    gf.sweep(KILL_THETAS[:1], out=tmp_path / "warm", progress=False)  # kernels in the cache
    pkg_parent = os.path.dirname(os.path.dirname(gf.__file__))
    code = ("import sys; sys.path.insert(0, %r)\n"
            "from granflow_fast import sweep\n"
            "sweep(%r, wall='rough', out=%r, threads=1, chunk_size=4, progress=False)\n"
            % (pkg_parent, KILL_THETAS, os.fspath(out)))
    # stderr to a file, not a pipe: a pipe can fill up (and block the child) or block the
    # reader while the child runs
    err_file = tmp_path / "child_stderr.txt"
    with open(err_file, "wb") as err:
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                                stderr=err)
    manifest = out / "manifest.json"
    deadline = time.monotonic() + 240
    seen = None
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                seen = json.loads(manifest.read_text())
            except (FileNotFoundError, ValueError):
                seen = None
            if seen and len(seen["done"]) >= 1:
                live = gf.load_sweep(out)  # readable while the sweep runs
                break
            time.sleep(0.01)
        else:
            pytest.fail("the sweep did not write a chunk: "
                        + err_file.read_text(errors="replace")[-2000:])
        proc.send_signal(signal.SIGKILL)  # (Popen knows whether the pid is still its child)
    finally:  # in every case (a failure above too): no child left running, none unreaped
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert live.n_done >= 4 and not live.complete
    before = {n: os.stat(out / "chunks" / n) for n in os.listdir(out / "chunks")
              if n.endswith(".npy")}
    done_before = sorted(int(n[6:12]) for n in before)
    assert 1 <= len(done_before) < 16  # killed mid-run
    resumed = gf.sweep(KILL_THETAS, wall="rough", out=out, resume=True, threads=2,
                       progress=False)
    # nothing computed twice: exactly the missing chunks and their points
    assert resumed.computed_chunks == sorted(set(range(16)) - set(done_before))
    assert resumed.n_computed == 64 - 4 * len(done_before)
    for n, st in before.items():  # the chunks written before the kill were not rewritten
        now = os.stat(out / "chunks" / n)
        assert (now.st_ino, now.st_mtime_ns) == (st.st_ino, st.st_mtime_ns)
    m = json.loads(manifest.read_text())
    assert m["complete"] and len(m["runs"]) == 2
    assert m["runs"][1]["chunks_done_before"] == len(done_before)
    # nothing lost: equal to an uninterrupted run
    assert _equal(resumed, gf.sweep(KILL_THETAS, wall="rough", progress=False))


# --------------------------------------------------------------------- Dask


@pytest.mark.slow
def test_dask_local_cluster_equals_local_run(tmp_path, both):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        r = gf.sweep(THETAS, wall="both", chunk_size=3, client=client, progress=False)
        assert _equal(r, both) and r.computed_chunks == list(range(6))
        out = tmp_path / "dask"
        gf.sweep(THETAS, wall="both", chunk_size=3, client=client, out=out, progress=False)
    assert _equal(gf.load_sweep(out), both)


# --------------------------------------------------------------------- CLI


def test_range_parser_includes_both_ends():
    v = cli.parse_values("21:32:0.1")
    assert len(v) == 111 and v[0] == 21.0 and v[-1] == 32.0 and v[13] == 22.3
    assert cli.parse_values("0:1:0.3") == [0.0, 0.3, 0.6, 0.9, 1.0]  # B appended
    assert cli.parse_values("25") == [25.0]
    assert cli.parse_values("25:25:1") == [25.0]
    assert cli.parse_values("21,22:23:0.5") == [21.0, 22.0, 22.5, 23.0]
    assert cli.parse_values("1e-3:3e-3:1e-3") == pytest.approx([1e-3, 2e-3, 3e-3], rel=1e-12)


def test_cli_sweep_writes_and_resumes(tmp_path, capsys):
    out = os.fspath(tmp_path / "c")
    assert cli.main(["sweep", "--theta", "22:26:2", "--wall", "both", "--mu-2", "0.6,0.64",
                     "--out", out, "--no-progress"]) == 0
    assert "status: ok 12" in capsys.readouterr().out
    r = gf.load_sweep(out)
    assert r.shape == (3, 1, 2, 1, 2) and r.complete
    assert cli.main(["sweep", "--theta", "22:26:2", "--wall", "both", "--mu-2", "0.6,0.64",
                     "--out", out, "--resume", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_computed"] == 0 and d["complete"] and d["status"] == {"ok": 12}
    assert cli.main(["sweep", "--theta", "22:26:2", "--out", out]) == 2  # exists, no --resume


@pytest.mark.parametrize("theta", ["32:21:0.1", "21:32:0", "21:32:-0.1", "nan:32:1", "21:nan:1",
                                   "21:32:inf", "a:b:c", "21:32", "21:32:0.1:1", ""])
def test_cli_sweep_bad_range_exit_2_nothing_written(theta, tmp_path, capsys):
    out = tmp_path / "bad"
    assert cli.main(["sweep", "--theta", theta, "--out", os.fspath(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("granflow: error:") and err.count("\n") == 1
    assert not out.exists()


def test_cli_sweep_bad_law_range_and_threads(tmp_path, capsys):
    out = tmp_path / "bad"
    assert cli.main(["sweep", "--theta", "25", "--mu-s", "0.3:0.2:0.05", "--out",
                     os.fspath(out)]) == 2
    assert cli.main(["sweep", "--theta", "25", "--threads", "100000", "--out",
                     os.fspath(out)]) == 2
    assert not out.exists()
