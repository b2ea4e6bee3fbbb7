"""Regenerate ``tests/data/rough_quadrature.json``: the rough-wall scalars by the independent
quadrature computation (:mod:`quad_matching`), at the slopes of ``test_matching_vs_quadrature``.

Run: ``python tests/make_rough_reference.py`` (about 25 min on one core; near μ2 a slope
takes ~6 min).  Each entry keeps quad_matching's error bound ``err`` (absolute, in the
scalar's unit: ``|extrapolated - fine|``); the tests allow for it.  A slow test recomputes
one entry and checks the stored table against it.
"""

import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import quad_matching as qm  # noqa: E402

PATH = os.path.join(HERE, "data", "rough_quadrature.json")
MU_S, MU_2 = 0.38, 0.64
#: tanθ - μs = 1e-4 and 1e-3, the range in between, the paper's 22.6°, and μ2 - tanθ = 1e-3
#: and 1e-4.
SLOPES = [math.degrees(math.atan(MU_S + 1e-4)), math.degrees(math.atan(MU_S + 1e-3)), 21.0,
          22.6, 25.0, 28.0, 32.0, math.degrees(math.atan(MU_2 - 1e-3)),
          math.degrees(math.atan(MU_2 - 1e-4))]
#: Finer than quad_matching's defaults (n_sub 4, pilot 1e-7): bounds ~1e-9 relative near μ2.
N_SUB = 8
PILOT_TOL = 1e-8
SCALARS = ("h_max", "v_max", "q", "w_wall_surface", "h_bagnold")


def entry(theta):
    t0 = time.time()
    r = qm.rough(theta, n_sub=N_SUB, pilot_tol=PILOT_TOL)
    out = {k: float(r[k]) for k in SCALARS}
    out["err"] = {k: float(v) for k, v in r["err"].items()}
    out["theta_deg"] = theta
    out["seconds"] = round(time.time() - t0, 1)
    return out


def main():
    table = {"generator": "tests/make_rough_reference.py", "n_sub": N_SUB,
             "pilot_tol": PILOT_TOL, "law": {"mu_s": MU_S, "mu_2": MU_2, "I0": 0.28},
             "half_width": 0.05, "diameter": 0.5e-3, "g": 9.81,
             "slopes": [entry(th) for th in SLOPES]}
    with open(PATH, "w") as fh:
        json.dump(table, fh, indent=1)


if __name__ == "__main__":
    main()
