"""One Dormand–Prince 5(4) trial step and its error norm.

The formulas of ``tableau.py`` written out stage by stage, with the
coefficients as named constants (numba folds module-level floats into the
code), so that the compiled step is a straight sequence of loops over the n
components.  The sums keep the order of scipy's ``rk_step`` (stage by stage,
``j = 0 .. s-1``), which keeps the results bit for bit those of the loops
over the tableau that this replaces.

The stage arrays ``k0 .. k6`` are the rows of ``Workspace.K``, bound once
before the step loop: a view made inside the loop would have its reference
count changed with atomic instructions at every step.

References
----------
.. [1] E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
       Equations I", 2nd ed., Sect. II.4 (embedded pairs, error estimate).
"""

import math

from numba import njit

from .._numerics.loops import scalar_loop
from ._tolerance import tol_at
from .tableau import A, B, C, E

# Nodes and stage coefficients (A[s, j], j < s), 5th-order weights B and
# error weights E = [B, 0] - B_hat; B[1] = E[1] = 0 are kept in the sums so
# that a non-finite stage 1 still makes y_new and the error NaN, as in scipy.
C1, C2, C3, C4, C5 = (float(c) for c in C[1:])
A10 = float(A[1, 0])
A20, A21 = (float(a) for a in A[2, :2])
A30, A31, A32 = (float(a) for a in A[3, :3])
A40, A41, A42, A43 = (float(a) for a in A[4, :4])
A50, A51, A52, A53, A54 = (float(a) for a in A[5, :5])
B0, B1, B2, B3, B4, B5 = (float(b) for b in B)
E0, E1, E2, E3, E4, E5, E6 = (float(e) for e in E)


@njit(inline="always")
def trial_step(rhs, t, h, y, args, rtol, atol, k0, k1, k2, k3, k4, k5, k6,
               ys, y_new):
    """Advance ``(t, y)`` by ``h`` and return the error norm.

    .. math::

        y_{new} = y + h \\sum_{s=0}^{5} b_s k_s, \\qquad
        \\mathrm{err} = \\Bigl(\\frac1n \\sum_i \\Bigl(
        \\frac{h \\sum_{s=0}^{6} e_s k_{s,i}}{atol_i + rtol_i
        \\max(|y_i|, |y_{new,i}|)}\\Bigr)^2\\Bigr)^{1/2}

    Parameters
    ----------
    rhs : njit function ``rhs(t, y, out, args)``
    t, h : float
        Start and signed length of the step.
    y : ndarray, shape (n,)
    args : tuple
    rtol : float or ndarray, shape (n,)
    atol : ndarray, shape (n,)
    k0 : ndarray, shape (n,)
        ``f(t, y)`` on entry.
    k1, ..., k6 : ndarray, shape (n,)
        Receive the stages; ``k6 = f(t + h, y_new)`` (first same as last).
    ys : ndarray, shape (n,)
        Scratch: the argument of the stage evaluations.
    y_new : ndarray, shape (n,)
        Receives the 5th-order solution at ``t + h``.

    Returns
    -------
    float
        The RMS norm of the error estimate relative to ``atol + rtol *
        max(|y|, |y_new|)``; NaN if ``y_new`` or ``k6`` is not finite.
    """
    n = y.shape[0]
    for i in range(n):
        scalar_loop()
        ys[i] = y[i] + (k0[i] * A10) * h
    rhs(t + C1 * h, ys, k1, args)
    for i in range(n):
        scalar_loop()
        ys[i] = y[i] + (k0[i] * A20 + k1[i] * A21) * h
    rhs(t + C2 * h, ys, k2, args)
    for i in range(n):
        scalar_loop()
        ys[i] = y[i] + (k0[i] * A30 + k1[i] * A31 + k2[i] * A32) * h
    rhs(t + C3 * h, ys, k3, args)
    for i in range(n):
        scalar_loop()
        ys[i] = y[i] + (k0[i] * A40 + k1[i] * A41 + k2[i] * A42
                        + k3[i] * A43) * h
    rhs(t + C4 * h, ys, k4, args)
    for i in range(n):
        scalar_loop()
        ys[i] = y[i] + (k0[i] * A50 + k1[i] * A51 + k2[i] * A52
                        + k3[i] * A53 + k4[i] * A54) * h
    rhs(t + C5 * h, ys, k5, args)
    for i in range(n):
        scalar_loop()
        y_new[i] = y[i] + h * (k0[i] * B0 + k1[i] * B1 + k2[i] * B2
                               + k3[i] * B3 + k4[i] * B4 + k5[i] * B5)
    rhs(t + h, y_new, k6, args)
    acc = 0.0
    finite = True
    for i in range(n):
        err_i = (k0[i] * E0 + k1[i] * E1 + k2[i] * E2 + k3[i] * E3 + k4[i] * E4
             + k5[i] * E5 + k6[i] * E6) * h
        scale = atol[i] + max(abs(y[i]), abs(y_new[i])) * tol_at(rtol, i)
        acc += (err_i / scale) ** 2
        finite = finite and math.isfinite(y_new[i]) and math.isfinite(k6[i])
    if not finite:
        return math.nan
    return math.sqrt(acc) / math.sqrt(n)
