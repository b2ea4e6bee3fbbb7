"""The "failed" results of the no-slip solve: forced, with their message, and without numbers.

``results.py``: a numerical failure is a result with ``status == "failed"``, a message that
says which step failed, and NaN scalars (no partial numbers).  Each branch is reached here by
forcing its failure:

* the root finder for H* (ROOT_FAILED): a Jop law with I0 = 1e308, where the bracket of
  ``μ(I_e) = tan θ`` overflows (``I0 + I = inf``);
* the trace of the Bagnold line (TRACE_FAILED): a Jop law with μ2 - μs = 1e-15, whose trace
  fails after ~1300 evaluations, and one with I0 = 1e-300, where ``I μ'(I)`` underflows to
  ``B_max(H*) = 1/2 = B``, so that the line cannot rise (the trace returns at once);
* the invariant "arc length >= chord": a correct trace satisfies it identically (the arc
  length integrates ``|d(ξ, η)|``), so only a faulty kernel reaches it; a stand-in kernel
  returns an arc length shorter than the chord.

The same inputs go through ``sweep`` (whose rows must then equal ``solve_channel``'s) and the
CLI.
"""

import importlib
import json
import math

import numpy as np
import pytest
from numba import njit

import granflow_fast as gf
from granflow_fast import api, cli
from granflow_fast.physics import characteristics as ch
from granflow_fast.physics import sweep as ks
from granflow_fast.physics._native import CALLEE_RAISED, NativeFunction

sw = importlib.import_module("granflow_fast.sweep")

THETA = 22.6
#: μ2 - μs = 1e-15 and tan θ half-way: H* exists, the trace fails.
NARROW = dict(mu_s=0.38, mu_2=0.38 + 1e-15)
THETA_NARROW = math.degrees(math.atan(0.38 + 5e-16))

ROOT_MESSAGE = "the root finder for H* (B* = 1/2) did not converge"
TRACE_MESSAGE = "the trace of the Bagnold iso-velocity line failed"

#: (θ, law parameters, kernel status, message)
FAILURES = [
    pytest.param(THETA, dict(I0=1e308), ch.ROOT_FAILED, ROOT_MESSAGE, id="root-I0-overflow"),
    pytest.param(THETA_NARROW, NARROW, ch.TRACE_FAILED, TRACE_MESSAGE, id="trace-narrow-law"),
    pytest.param(THETA, dict(I0=1e-300), ch.TRACE_FAILED, TRACE_MESSAGE,
                 id="trace-B_max-underflow"),
]

#: Scalars that a solve computes (the inputs θ, tan θ, a, d, g, rtol are echoed).
SOLVED = ("H_star", "psi_star", "B_max_at_H_star", "h_bagnold", "h_bagnold_over_a",
          "L_theta", "surface_slope", "v_max", "q", "q_paper", "h_max", "h_max_over_a",
          "w_wall_surface", "Lambda_mu_s", "Q", "h_wall")


def assert_no_numbers(r):
    assert not r.success
    for name in SOLVED:
        assert math.isnan(getattr(r, name)), name
    for name in ("profile_h", "profile_w", "profile_psi", "wall_y", "wall_w"):
        assert getattr(r, name) is None, name


@pytest.mark.parametrize("theta, law_kw, kernel_status, message", FAILURES)
def test_kernel_status_is_the_failure(theta, law_kw, kernel_status, message):
    # the kernel itself fails where we say it does (and not later in the API)
    law = gf.JopLaw(**law_kw)
    out = ch.builtin_solve_noslip(math.tan(math.radians(theta)), law.params, 1e-10)
    assert out[0] == kernel_status


@pytest.mark.parametrize("wall", ["no-slip", "rough"])
@pytest.mark.parametrize("theta, law_kw, kernel_status, message", FAILURES)
def test_solve_channel_failed_status(theta, law_kw, kernel_status, message, wall):
    r = api.solve_channel(theta, law=gf.JopLaw(**law_kw), wall=wall)
    assert r.status == "failed" and r.message == message
    assert_no_numbers(r)
    assert r.theta_deg == theta and r.wall == wall


def _halved_arc(real):
    def kernel(tan_theta, p, rtol):
        st, H, Bm, xi_s, ell, area, nfev = real(tan_theta, p, rtol)
        assert st == ch.OK
        return st, H, Bm, xi_s, 0.5 * ell, area, nfev
    return kernel


@pytest.mark.parametrize("wall", ["no-slip", "rough"])
def test_solve_channel_arc_shorter_than_chord(monkeypatch, wall):
    monkeypatch.setattr(api.ch, "builtin_solve_noslip", _halved_arc(ch.builtin_solve_noslip))
    r = api.solve_channel(THETA, wall=wall)
    assert r.status == "failed"
    assert r.message.startswith("invariant violated: arc ") and " < chord " in r.message
    assert_no_numbers(r)


@njit(cache=True)
def _arc_shorter_than_chord(tan_theta, p, rtol):
    # the sweep's loop calls its kernel by address: a constant stand-in (calling the real
    # kernel from here would link and re-optimise all of it, a long compile); the arc
    # length 5 is shorter than the chord hypot(10, 1) from (0, 1) to (10, 0)
    return np.int64(0), 65.0, 0.6, 10.0, 5.0, 1.0, np.int64(100)


def _sweep_failed_rows(r):
    assert np.all(r["status"] == sw.STATUS_CODES["failed"])
    for c in sw.FLOAT_COLUMNS:
        if c != "tan_theta":  # an input
            assert np.all(np.isnan(r[c])), c
    return [sw.KERNEL_MESSAGES[int(k)] for k in r["kernel_status"]]


@pytest.mark.parametrize("theta, law_kw, kernel_status, message", FAILURES)
def test_sweep_failed_rows(theta, law_kw, kernel_status, message):
    law = gf.JopLaw(**law_kw)
    r = gf.sweep(theta, mu_s=law.mu_s, mu_2=law.mu_2, I0=law.I0, wall="both", progress=False)
    assert _sweep_failed_rows(r) == [message, message]
    assert np.all(r["kernel_status"] == kernel_status)


def test_sweep_arc_shorter_than_chord(monkeypatch):
    stand_in = NativeFunction(_arc_shorter_than_chord, ks.SOLVE_NOSLIP.argtypes,
                              ks.SOLVE_NOSLIP.restype)
    monkeypatch.setattr(ks, "SOLVE_NOSLIP", stand_in)
    r = gf.sweep([THETA, 25.0], wall="both", progress=False)
    assert _sweep_failed_rows(r) == [sw.KERNEL_MESSAGES[ks.INVARIANT_VIOLATED]] * 4
    assert np.all(r["kernel_status"] == ks.INVARIANT_VIOLATED)


@njit(cache=True)
def _raising_rough(tan_theta, p, rtol, rtol_in, dense, cfg):
    # a stand-in for the rough-wall kernel that raises (numba supports raise): called by
    # address, its exception must become a failed row, not a zero-filled success
    if tan_theta > 0.0:
        raise ValueError("rough kernel failed")
    e = np.empty(0, dtype=np.int64)
    return np.int64(0), np.empty(0), e, e, np.empty((0, 0))


def test_sweep_row_of_a_raising_kernel_is_failed(monkeypatch):
    stand_in = NativeFunction(_raising_rough, ks.SOLVE_ROUGH.argtypes, ks.SOLVE_ROUGH.restype)
    monkeypatch.setattr(ks, "SOLVE_ROUGH", stand_in)
    r = gf.sweep([THETA, 25.0], wall="rough", progress=False)
    assert _sweep_failed_rows(r) == [sw.KERNEL_MESSAGES[CALLEE_RAISED]] * 2
    assert np.all(r["kernel_status"] == CALLEE_RAISED)


@pytest.mark.parametrize("wall", ["no-slip", "rough"])
def test_cli_prints_the_failure_without_numbers(capsys, wall):
    assert cli.main(["solve", "--wall", wall, "--i0", "1e308", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "failed" and d["message"] == ROOT_MESSAGE
    for name in SOLVED:
        assert d[name] is None, name
    assert cli.main(["solve", "--wall", wall, "--i0", "1e308"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[1:] == ["status: failed", ROOT_MESSAGE]  # no value lines
