"""Every accuracy the CLI prints, against the independent references.

``granflow deadzone`` and ``granflow solve --wall no-slip`` print their values "to their
accuracy, ~acc relative", with ``acc = ACCURACY_PER_RTOL[...] * rtol`` (``cli.py``), and put
``rel_accuracy = acc`` in their JSON.  Here, at the default tolerance and at three others:

* each JSON value is within ``rel_accuracy`` of the reference (mpmath: Eq. 14 and the cycloid
  of Eqs. 12-13 for the dead zone, ``highprec.noslip`` for the Bagnold zone);
* each printed value is within ``acc`` plus the rounding to the digits shown, and every line
  that shows a value is one that this test knows (a new printed value needs a test here).

``granflow solve`` (rough wall) prints ``acc = api.ROUGH_ACCURACY_PER_RTOL * rtol``: its
matching-zone values against the stored quadrature computation
(``tests/data/rough_quadrature.json``, see test_matching_vs_quadrature.py), the Bagnold ones
against ``highprec.noslip``.
"""

import json
import math
import os
import re

import highprec as hp
import mpmath as mp
import pytest

from granflow_fast import api, cli

NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"

#: (line pattern, fields) of ``granflow deadzone``
DEADZONE_LINES = [
    (r"^Lambda \(traced, Eqs 10-11\)\s+= " + NUM, ["Lambda"]),
    (r"^Lambda \(Eq\. 14\)\s+= " + NUM, ["Lambda_eq14"]),
    (r"^wall tangency depth / a\s+= " + NUM, ["wall_tangency_depth_over_a"]),
    (r"^tangency point \(X_t, Y_t\) = x/h, y/h = \(" + NUM + ", " + NUM + r"\)$",
     ["X_t", "Y_t"]),
]
#: (line pattern, fields) of ``granflow solve --wall no-slip``
NOSLIP_LINES = [
    (r"^H\* \(B\* = 1/2, Eq\. 28\)\s+= " + NUM + "$", ["H_star"]),
    (r"^psi\* = -ln\(H\*\)/2 \(Eq\. 30\)\s+= " + NUM + "$", ["psi_star"]),
    (r"^B_max\(H\*\) \(Eq\. 25\)\s+= " + NUM + "$", ["B_max_at_H_star"]),
    (r"^h_Bagnold\s+= " + NUM + r" m   \(h_Bagnold/a = " + NUM + r"\)$",
     ["h_bagnold", "h_bagnold_over_a"]),
    (r"^L_theta \(App\. B\)\s+= " + NUM + "$", ["L_theta"]),
    (r"^surface slope dY/dX \(Eq\. 33\)\s+= " + NUM + "$", ["surface_slope"]),
    (r"^V_max \(axis, surface\)\s+= " + NUM + r" m/s   \(Eq\. 37\)$", ["v_max"]),
    (r"^q \(exact integral of w\)\s+= " + NUM + " m", ["q"]),
    (r"^q_paper \(Eq\. 39, no-slip\)\s+= " + NUM + " m", ["q_paper"]),
    (r"^Q = 2a q \(total volume flux\)\s+= " + NUM + " m", ["Q"]),
]
CLAIM = re.compile(r"values shown to their accuracy, ~" + NUM + " relative$")


def deadzone_reference(R):
    """Eq. 14 and the tangency point of the cycloid (Eqs. 12-13), 30 digits."""
    with mp.workdps(30):
        R = mp.mpf(R)
        k = mp.sqrt(R * R - 1)
        s_t = mp.acos(-1 / R) / k
        X_t = (1 + s_t) / (1 + R)
        Lam = hp.Lambda(R)
        return {"Lambda": Lam, "Lambda_eq14": Lam, "X_t": X_t, "Y_t": 1 - 1 / R, "s_t": s_t,
                "wall_tangency_depth_over_a": Lam * (1 - 1 / R)}


def noslip_reference(theta):
    ref = dict(hp.noslip(theta))
    ref["h_bagnold_over_a"] = ref["h_over_a"]
    ref["Q"] = 2.0 * 0.05 * ref["q"]  # the total flux through the channel 2a wide
    return ref


def run(capsys, argv):
    assert cli.main(argv) == 0
    return capsys.readouterr().out


def rel(x, ref):
    return abs(float(x) - float(ref)) / abs(float(ref))


def check_json(d, ref, fields):
    acc = d["rel_accuracy"]
    assert d["status"] == "ok"
    for name in fields:
        assert rel(d[name], ref[name]) <= acc, (name, d[name], float(ref[name]), acc)
    return acc


def check_text(out, ref, rules, acc):
    """Every value line is one of ``rules``; each value within acc + its printed rounding."""
    lines = out.splitlines()
    claims = [CLAIM.search(ln) for ln in lines]
    claims = [m for m in claims if m]
    assert len(claims) == 1 and float(claims[0].group(1)) == pytest.approx(acc, rel=0.5)
    digits = cli._digits(acc)
    rounding = 0.5 * 10.0 ** (1 - digits)  # relative, worst case (leading digit 1)
    seen = set()
    for ln in lines:
        if " = " not in ln or ln.startswith(("a = ", "granular", "constant friction", "rtol = ")):
            continue
        for pattern, names in rules:
            m = re.match(pattern, ln)
            if m:
                break
        else:
            pytest.fail(f"a printed value without an accuracy test: {ln!r}")
        for name, text in zip(names, m.groups()):
            assert len(text.lstrip("-").replace(".", "").split("e")[0].lstrip("0")) <= digits
            assert rel(text, ref[name]) <= acc + rounding, (name, text, float(ref[name]))
            seen.add(name)
    assert seen == {n for _, names in rules for n in names}


RTOLS = [None, 1e-4, 1e-7, 1e-12]  # None: the default


@pytest.mark.parametrize("rtol", RTOLS, ids=lambda r: "default" if r is None else f"{r:g}")
@pytest.mark.parametrize("R", [None, 1 + 1e-4, 2.0, 50.0], ids=lambda r: "default" if r is None else f"{r:g}")
def test_deadzone_printed_accuracy(capsys, R, rtol):
    argv = ["deadzone"] + ([] if R is None else ["--R", repr(R)])
    argv += [] if rtol is None else ["--rtol", repr(rtol)]
    d = json.loads(run(capsys, argv + ["--json"]))
    ref = deadzone_reference(d["R"])
    assert d["rtol"] == (1e-10 if rtol is None else rtol)
    assert d["rel_accuracy"] == cli.ACCURACY_PER_RTOL["deadzone"] * d["rtol"]
    acc = check_json(d, ref, ["Lambda", "Lambda_eq14", "X_t", "Y_t", "s_t",
                              "wall_tangency_depth_over_a"])
    check_text(run(capsys, argv), ref, DEADZONE_LINES, acc)


NOSLIP_FIELDS = ["H_star", "psi_star", "B_max_at_H_star", "h_bagnold", "h_bagnold_over_a",
                 "L_theta", "surface_slope", "v_max", "q", "q_paper"]


@pytest.mark.parametrize("rtol", RTOLS, ids=lambda r: "default" if r is None else f"{r:g}")
@pytest.mark.parametrize("theta", [None, 20.85, 25.0, 32.6],
                         ids=lambda t: "default" if t is None else f"{t:g}")
def test_noslip_printed_accuracy(capsys, theta, rtol):
    argv = ["solve", "--wall", "no-slip"] + ([] if theta is None else ["--theta", repr(theta)])
    argv += [] if rtol is None else ["--rtol", repr(rtol)]
    d = json.loads(run(capsys, argv + ["--json"]))
    ref = noslip_reference(d["theta_deg"])
    assert d["rtol"] == (1e-10 if rtol is None else rtol)
    assert d["rel_accuracy"] == cli.ACCURACY_PER_RTOL["no-slip"] * d["rtol"]
    acc = check_json(d, ref, NOSLIP_FIELDS)
    check_text(run(capsys, argv), ref, NOSLIP_LINES, acc)


#: the rough wall's extra lines
ROUGH_LINES = [(p, n) for p, n in NOSLIP_LINES if n != ["v_max"]] + [
    (r"^V_max \(axis, surface\)\s+= " + NUM + r" m/s$", ["v_max"]),
    (r"^h_max \(end of the flow on the axis\) = " + NUM + r" m   \(h_max/a = " + NUM + r"\)$",
     ["h_max", "h_max_over_a"]),
    (r"^w_wall_surface \(wall slip at y = 0\) = " + NUM + " m/s$", ["w_wall_surface"]),
    (r"^Lambda a, dead zone for mu = mu_s\s+= " + NUM + r" m \(Eq\. 14\)$", ["Lambda_a"]),
]
with open(os.path.join(os.path.dirname(__file__), "data", "rough_quadrature.json")) as _fh:
    _ROUGH = {e["theta_deg"]: e for e in json.load(_fh)["slopes"]}
_ROUGH_THETAS = sorted(_ROUGH)


@pytest.mark.parametrize("rtol", [None, 1e-6, 1e-7],
                         ids=lambda r: "default" if r is None else f"{r:g}")
@pytest.mark.parametrize("theta", [None, _ROUGH_THETAS[0], _ROUGH_THETAS[-1]],
                         ids=lambda t: "default" if t is None else f"{t:.4f}")
def test_rough_printed_accuracy(capsys, theta, rtol):
    argv = ["solve"] + ([] if theta is None else ["--theta", repr(theta)])
    argv += [] if rtol is None else ["--rtol", repr(rtol)]
    d = json.loads(run(capsys, argv + ["--json"]))
    th = d["theta_deg"]
    assert d["rtol"] == (api.DEFAULT_RTOL_ROUGH if rtol is None else rtol)
    assert d["rel_accuracy"] == api.ROUGH_ACCURACY_PER_RTOL * d["rtol"]
    ref = noslip_reference(th)
    q = _ROUGH[th]
    # the quadrature's own bound (absolute) is below 1e-9 relative: add it
    for name in ("h_max", "v_max", "q", "w_wall_surface"):
        ref[name] = q[name]
    ref["Q"] = 2.0 * 0.05 * q["q"]
    ref["h_max_over_a"] = q["h_max"] / 0.05
    R = math.tan(math.radians(th)) / 0.38
    ref["Lambda_a"] = hp.Lambda(R) * 0.05
    acc = check_json(d, ref, NOSLIP_FIELDS[:-3] + ["q_paper", "h_max", "h_max_over_a",
                                                   "w_wall_surface", "v_max", "q"])
    assert acc <= 1e-8 or rtol is not None
    check_text(run(capsys, argv), ref, ROUGH_LINES, acc)


with open(os.path.join(os.path.dirname(__file__), "data", "coulomb_quadrature.json")) as _fh:
    _COULOMB = {(e["theta_deg"], e["mu_w"]): e for e in json.load(_fh)["entries"]}


@pytest.mark.parametrize("rtol", [None, 1e-6, 1e-7],
                         ids=lambda r: "default" if r is None else f"{r:g}")
@pytest.mark.parametrize("theta, mu_w", [(22.6, 0.3), (28.0, 0.2)])
def test_coulomb_printed_accuracy(capsys, theta, mu_w, rtol):
    argv = ["solve", "--theta", repr(theta), "--wall", "coulomb", "--mu-w", repr(mu_w)]
    argv += [] if rtol is None else ["--rtol", repr(rtol)]
    d = json.loads(run(capsys, argv + ["--json"]))
    assert d["rel_accuracy"] == api.ROUGH_ACCURACY_PER_RTOL * d["rtol"]
    assert d["rel_accuracy_h_wall"] == 2.0 * d["rel_accuracy"]
    e = _COULOMB[(theta, mu_w)]
    ref = noslip_reference(theta)
    for name in ("h_max", "v_max", "q", "w_wall_surface"):
        ref[name] = e[name]
    ref["Q"] = 2.0 * 0.05 * e["q"]
    ref["h_max_over_a"] = e["h_max"] / 0.05
    ref["Lambda_a"] = hp.Lambda(math.tan(math.radians(theta)) / 0.38) * 0.05
    acc = check_json(d, ref, NOSLIP_FIELDS[:-3] + ["q_paper", "h_max", "h_max_over_a",
                                                   "w_wall_surface", "v_max", "q", "Q"])
    assert rel(d["h_wall"], e["h_wall"]) <= d["rel_accuracy_h_wall"] + e["err"]["h_wall"]
    check_text(run(capsys, argv), ref, ROUGH_LINES, acc)
