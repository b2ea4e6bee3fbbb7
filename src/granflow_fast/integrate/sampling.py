"""Sampling a stored Dormand–Prince trajectory (for plots and tables).

A trajectory from ``integrate_dense`` is ``ts (m+1,)``, ``ys (m+1, n)`` and the
dense-output coefficients ``Qs (m, n, 4)``; segment i is Shampine's quartic,
evaluated by the integrator's one interpolant
(:func:`granflow_fast.integrate._dense.eval_segments`).
"""

import numpy as np

from ._dense import eval_segments

_NO_T = np.empty(0)


def sample_trajectory(ts, ys, Qs, per_step=8):
    """Points of the trajectory, ``per_step`` per step (the nodes included).

    Returns ``(t, y)`` with shapes ``(m*per_step + 1,)`` and ``(m*per_step + 1, n)``.
    """
    ts = np.ascontiguousarray(ts, dtype=float)
    ys = np.ascontiguousarray(ys, dtype=float)
    Qs = np.ascontiguousarray(Qs, dtype=float)
    m = Qs.shape[0]
    if m == 0:
        return ts[:1].copy(), ys[:1].copy()
    sigma = np.arange(per_step) / per_step                        # (k,)
    h = np.diff(ts)                                               # (m,)
    t = ts[:-1, None] + h[:, None] * sigma[None, :]
    seg = np.repeat(np.arange(m), per_step)
    y = np.empty((m * per_step + 1, ys.shape[1]))
    eval_segments(ts, ys, Qs, seg, _NO_T, np.tile(sigma, m), y[:-1])
    y[-1] = ys[-1]
    return np.concatenate([t.ravel(), ts[-1:]]), y
