"""Vectorised sampling of a stored Dormand–Prince trajectory (for plots and tables).

A trajectory from ``integrate_dense`` is ``ts (m+1,)``, ``ys (m+1, n)`` and the
dense-output coefficients ``Qs (m, n, 4)``; segment i is Shampine's quartic
``y(ts[i] + σ h) = ys[i] + h Σ_j Qs[i, :, j] σ^(j+1)``, ``h = ts[i+1] - ts[i]``.
"""

import numpy as np


def sample_trajectory(ts, ys, Qs, per_step=8):
    """Points of the trajectory, ``per_step`` per step (the nodes included).

    Returns ``(t, y)`` with shapes ``(m*per_step + 1,)`` and ``(m*per_step + 1, n)``.
    """
    ts = np.asarray(ts, dtype=float)
    ys = np.asarray(ys, dtype=float)
    Qs = np.asarray(Qs, dtype=float)
    m = Qs.shape[0]
    if m == 0:
        return ts[:1].copy(), ys[:1].copy()
    sigma = np.arange(per_step) / per_step                        # (k,)
    powers = sigma[:, None] ** np.arange(1, 5)[None, :]           # (k, 4)
    h = np.diff(ts)                                               # (m,)
    # y[i, k, :] = ys[i] + h_i * Σ_j Qs[i, :, j] σ_k^(j+1)
    y = ys[:-1, None, :] + h[:, None, None] * np.einsum("inj,kj->ikn", Qs, powers)
    t = ts[:-1, None] + h[:, None] * sigma[None, :]
    return (np.concatenate([t.ravel(), ts[-1:]]),
            np.concatenate([y.reshape(-1, ys.shape[1]), ys[-1:]]))
