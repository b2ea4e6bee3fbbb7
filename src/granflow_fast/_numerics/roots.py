"""Compiled bracketing root finder (Brent's method), specialised per function.

Follows Brent, *Algorithms for Minimization without Derivatives* (1973), ch. 4:
inverse quadratic interpolation with bisection safeguards.  The function is bound
at build time (numba cannot cache a kernel that receives a function argument);
its extra parameters travel in ``args`` so one specialisation serves a sweep.
"""

import math

from numba import njit

#: Status codes of :func:`make_brentq` solvers.
CONVERGED = 0
SIGN_ERROR = -1
MAX_ITER = -2
NOT_FINITE = -3

BRENT_MAX_ITER = 200


@njit(cache=True)
def brent_step(a, fa, b, fb, c, fc, d, e, xtol, rtol):
    """One iteration of Brent's zero finder, without the evaluation.

    ``b`` and ``c`` bracket the root, ``b`` is the best estimate and ``a``
    the previous ``b``; ``d`` and ``e`` are the last two steps.  The
    tolerance ``tol = 2 rtol |b| + xtol / 2`` is taken at the best estimate
    after the bracket is updated.

    Returns
    -------
    a, fa, b, fb, c, fc, d, e : float
        The new state, with the next point to evaluate in ``b``.
    tol : float
    done : bool
        ``|c - b| <= 2 tol`` or ``fb == 0``: ``b`` is the root (and was not
        moved).
    """
    if (fb > 0.0) == (fc > 0.0):
        c, fc = a, fa
        d = b - a
        e = d
    if abs(fc) < abs(fb):
        a, fa = b, fb
        b, fb = c, fc
        c, fc = a, fa
    tol = 2.0 * rtol * abs(b) + 0.5 * xtol
    m = 0.5 * (c - b)
    if abs(m) <= tol or fb == 0.0:
        return a, fa, b, fb, c, fc, d, e, tol, True
    if abs(e) >= tol and abs(fa) > abs(fb):
        # Secant (a == c) or inverse quadratic interpolation.
        s = fb / fa
        if a == c:
            p = 2.0 * m * s
            q = 1.0 - s
        else:
            qa = fa / fc
            r = fb / fc
            p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0))
            q = (qa - 1.0) * (r - 1.0) * (s - 1.0)
        if p > 0.0:
            q = -q
        else:
            p = -p
        # Accept the interpolation only if it stays well inside the bracket
        # and shrinks faster than bisection would.
        if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
            e = d
            d = p / q
        else:
            d = m
            e = m
    else:
        d = m
        e = m
    a, fa = b, fb
    if abs(d) > tol:
        b += d
    elif m > 0.0:
        b += tol
    else:
        b -= tol
    return a, fa, b, fb, c, fc, d, e, tol, False


def make_brentq(f):
    """Return an njit ``brentq(a, b, args, xtol, rtol) -> (root, status, n_eval)``.

    ``f(x, args) -> float`` must be an njit function; ``[a, b]`` must bracket a
    sign change.  Converges when the bracket is below ``xtol + rtol*|x|``
    (``rtol`` is floored at 4 eps).
    """

    @njit(cache=False, error_model="numpy")
    def brentq(a, b, args, xtol, rtol):
        rtol = max(rtol, 4.0 * 2.220446049250313e-16)
        fa = f(a, args)
        fb = f(b, args)
        n_eval = 2
        if not (math.isfinite(fa) and math.isfinite(fb)):
            return math.nan, NOT_FINITE, n_eval
        if fa == 0.0:
            return a, CONVERGED, n_eval
        if fb == 0.0:
            return b, CONVERGED, n_eval
        if (fa > 0.0) == (fb > 0.0):
            return math.nan, SIGN_ERROR, n_eval
        c = a
        fc = fa
        d = b - a
        e = d
        for _ in range(BRENT_MAX_ITER):
            a, fa, b, fb, c, fc, d, e, _tol, done = brent_step(
                a, fa, b, fb, c, fc, d, e, xtol, rtol)
            if done:
                return b, CONVERGED, n_eval
            fb = f(b, args)
            n_eval += 1
            if not math.isfinite(fb):
                return b, NOT_FINITE, n_eval
        return b, MAX_ITER, n_eval

    return brentq
