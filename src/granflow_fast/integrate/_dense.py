"""Dense output: Shampine's quartic interpolant of a Dormand–Prince step.

The one implementation of the interpolant.  The kernels evaluate it with
:func:`dense_eval` (event location, the state at a terminal event);
``OdeSolution.__call__`` and ``sampling.sample_trajectory`` evaluate stored
trajectories with :func:`eval_segments`, which calls the same
:func:`dense_eval_at` point by point.

.. math::

    y(t_{old} + \\sigma h) = y_{old} + h\\,\\sigma \\bigl(Q_{:,0} + \\sigma
    (Q_{:,1} + \\sigma (Q_{:,2} + \\sigma Q_{:,3}))\\bigr), \\qquad
    Q = K^T P

with ``K`` the seven stages of the step and ``P`` the matrix of
``tableau.py``.

References
----------
.. [1] L. W. Shampine, "Some Practical Runge-Kutta Formulas", Math. Comp. 46
       (173), 135-150, 1986.
.. [2] E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
       Equations I", 2nd ed., Sect. II.6.
"""

from numba import njit

from .._numerics.loops import scalar_loop
from .tableau import P

# The entries of P that are not structurally zero, as named constants (numba
# folds module-level floats into the code).  Row 1 of P is zero (stage 1 is
# not in the interpolant) and so is column 0 below row 0: Q[:, 0] = K[0].
# Dropping these terms is exact for an accepted step, whose stages are all
# finite (a non-finite stage makes the error norm NaN: rejected).
P01, P02, P03 = (float(p) for p in P[0, 1:])
P21, P22, P23 = (float(p) for p in P[2, 1:])
P31, P32, P33 = (float(p) for p in P[3, 1:])
P41, P42, P43 = (float(p) for p in P[4, 1:])
P51, P52, P53 = (float(p) for p in P[5, 1:])
P61, P62, P63 = (float(p) for p in P[6, 1:])


@njit(cache=True)
def dense_coefficients(K, Q):
    """``Q = K.T @ P`` (shape (n, 4)) from the stages ``K`` (7, n) of an
    accepted step, without a temporary.  The sums are written out (a loop
    over the tableau took ~4x as long, measured), in the order j = 0 .. 6."""
    for i in range(K.shape[1]):
        scalar_loop()
        k0 = K[0, i]
        k2 = K[2, i]
        k3 = K[3, i]
        k4 = K[4, i]
        k5 = K[5, i]
        k6 = K[6, i]
        Q[i, 0] = k0
        Q[i, 1] = (k0 * P01 + k2 * P21 + k3 * P31 + k4 * P41 + k5 * P51
                   + k6 * P61)
        Q[i, 2] = (k0 * P02 + k2 * P22 + k3 * P32 + k4 * P42 + k5 * P52
                   + k6 * P62)
        Q[i, 3] = (k0 * P03 + k2 * P23 + k3 * P33 + k4 * P43 + k5 * P53
                   + k6 * P63)


@njit(inline="always")
def dense_eval_at(x, h, y_old, Q, out):
    """The interpolant at ``sigma = x`` of a step of length ``h`` from
    ``y_old`` with coefficients ``Q``, into ``out`` (shape (n,))."""
    for i in range(y_old.shape[0]):
        scalar_loop()
        poly = Q[i, 0] + x * (Q[i, 1] + x * (Q[i, 2] + x * Q[i, 3]))
        out[i] = y_old[i] + h * (x * poly)


@njit(cache=True)
def dense_eval(t, t_old, h, y_old, Q, out):
    """Evaluate Shampine's interpolant of one step at ``t``.

    Parameters
    ----------
    t : float
        Where to evaluate; meant for ``t`` between ``t_old`` and
        ``t_old + h``.
    t_old, h : float
        Start and signed length of the step.
    y_old : ndarray, shape (n,)
        State at ``t_old``.
    Q : ndarray, shape (n, 4)
        Coefficients ``K.T @ P`` of the step.
    out : ndarray, shape (n,)
        Receives the state at ``t``.
    """
    dense_eval_at((t - t_old) / h, h, y_old, Q, out)


@njit(cache=True)
def eval_segments(ts, ys, Qs, seg, t, sigma, out):
    """Evaluate a stored trajectory at many points.

    Parameters
    ----------
    ts : ndarray, shape (m + 1,)
    ys : ndarray, shape (m + 1, n)
    Qs : ndarray, shape (m, n, 4)
        Segment ``i`` is the step from ``ts[i]`` to ``ts[i + 1]``.
    seg : ndarray, shape (k,), int64
        The segment of each point.
    t : ndarray, shape (k,)
        The points, used when ``sigma`` is empty: ``sigma = (t - ts[seg]) /
        h``.
    sigma : ndarray, shape (k,) or (0,)
        The points as fractions of their steps, if known exactly.
    out : ndarray, shape (k, n)
        Receives the states.
    """
    for p in range(seg.shape[0]):
        i = seg[p]
        h = ts[i + 1] - ts[i]
        x = sigma[p] if sigma.shape[0] else (t[p] - ts[i]) / h
        dense_eval_at(x, h, ys[i], Qs[i], out[p])


@njit(cache=True)
def truncate_segment(t_old, h, t_stop, Q, Qs_row):
    """Coefficients of the step ``t_old .. t_stop`` as a step of its own.

    The last segment ends at a terminal event, ``t_stop``, not at ``t_old +
    h``.  With ``r = (t_stop - t_old) / h``: ``h Q_k sigma^(k+1) = h' (Q_k
    r^k) sigma'^(k+1)``, ``h' = r h`` and ``sigma' = (t - t_old) / h'``.
    """
    r = (t_stop - t_old) / h
    for i in range(Q.shape[0]):
        scale = 1.0
        for k in range(4):
            Qs_row[i, k] = Q[i, k] * scale
            scale *= r
