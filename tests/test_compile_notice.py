"""The compile notice and ``granflow compile`` (issue 16).

The subprocess tests give each CLI process its own, empty ``NUMBA_CACHE_DIR`` (under
``tmp_path``), so they compile from scratch: they are slow (the no-slip kernels, the
cheapest group, take 20-60 s to compile on 2 cores) and marked so.  The in-process tests
compile a two-line function only.
"""

import json
import os
import subprocess
import sys

import pytest
from numba import njit

from granflow_fast import compilation

NOTICE = "granflow: compiling the numba kernels"


def _cli(argv, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    return subprocess.run([sys.executable, "-m", "granflow_fast.cli", *argv], env=env,
                          capture_output=True, text=True, timeout=1800)


def _notices(stderr):
    return [line for line in stderr.splitlines() if line.startswith(NOTICE)]


@pytest.mark.slow
def test_cold_noslip_prints_one_notice_then_warm_prints_nothing(tmp_path):
    cache = tmp_path / "numba-cache"
    cold = _cli(["solve", "--wall", "no-slip", "--json"], cache)
    assert cold.returncode == 0, cold.stderr
    assert len(_notices(cold.stderr)) == 1, cold.stderr
    assert "no-slip" in _notices(cold.stderr)[0]
    d = json.loads(cold.stdout)  # stdout is one JSON object and nothing else
    assert cold.stdout.strip().count("\n") == 0
    assert d["status"] == "ok" and d["wall"] == "no-slip"
    assert any(cache.rglob("*.nbc")), "the kernels were not written to the cache"

    warm = _cli(["solve", "--wall", "no-slip", "--json"], cache)
    assert warm.returncode == 0, warm.stderr
    assert warm.stderr == ""  # nothing extra on a warm run
    assert json.loads(warm.stdout) == d  # the cached kernels give the same result


@pytest.mark.slow
def test_compile_command_leaves_nothing_to_compile(tmp_path):
    # the dead-zone group, the cheapest to compile (one solver); the others work alike
    cache = tmp_path / "numba-cache"
    c = _cli(["compile", "--no-progress", "deadzone"], cache)
    assert c.returncode == 0, c.stderr
    assert c.stdout.splitlines()[0].split()[0] == "deadzone"
    assert c.stdout.splitlines()[-1].startswith("total")
    assert not _notices(c.stderr)  # compile says what it does with its own bar, not the notice
    after = _cli(["deadzone", "--json"], cache)
    assert after.returncode == 0, after.stderr
    assert after.stderr == "", after.stderr
    assert json.loads(after.stdout)["status"] == "ok"


def test_compile_command_rejects_unknown_group(tmp_path):
    c = _cli(["compile", "no-such-group"], tmp_path / "numba-cache")
    assert c.returncode == 2
    assert c.stderr.count("\n") == 1 and "no-such-group" in c.stderr


def test_notice_is_printed_once_and_only_when_numba_compiles(capsys):
    @njit
    def f(x):
        return 2 * x

    @njit
    def g(x):
        return f(x) + 1

    with compilation.compile_notice(["no-slip"]) as listener:
        assert g(1.0) == 3.0  # compiles g, and f inside it: one notice
        assert g(2.0) == 5.0  # compiled already: nothing more
    err = capsys.readouterr().err
    assert listener.shown
    assert _notices(err) == [compilation.notice_line(["no-slip"])]
    assert err.count("\n") == 1

    with compilation.compile_notice(["no-slip"]) as listener:
        g(3.0)
    assert not listener.shown and capsys.readouterr().err == ""

    g(1)  # a new specialisation, outside the block: no listener left behind
    assert capsys.readouterr().err == ""


def test_notice_names_the_groups_and_an_estimate():
    line = compilation.notice_line(["rough"])
    assert "rough" in line and "about" in line and "cached" in line
    assert "\n" not in line


def test_compile_groups_rejects_unknown_group():
    with pytest.raises(ValueError, match="unknown kernel group"):
        compilation.compile_groups(["nope"], progress=False)
