"""Step-size control: scipy's RK45 controller, initial step and step loop.

Exactly scipy's ``RK45`` (``scipy/integrate/_ivp/rk.py``, ``common.py``):
the same safety factor and limits, the same initial-step heuristic, the same
underflow test.  :func:`advance` is the loop of trial steps that ends with an
accepted one (``RungeKutta._step_impl``).

References
----------
.. [1] E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
       Equations I", 2nd ed., Sect. II.4 (automatic step-size control,
       starting step size).
"""

import math

import numpy as np
from numba import njit

from .._numerics.loops import scalar_loop
from ._status import NON_FINITE, STEP_UNDERFLOW
from ._step import trial_step
from ._tolerance import tol_at
from .tableau import ERROR_ESTIMATOR_ORDER

SAFETY = 0.9          # multiply the asymptotically optimal step by this
MIN_FACTOR = 0.2      # largest decrease of the step in one rejection
MAX_FACTOR = 10.0     # largest increase of the step after one acceptance
ERROR_EXPONENT = -1.0 / (ERROR_ESTIMATOR_ORDER + 1)
# Initial-step heuristic (scipy's select_initial_step, HNW I Sect. II.4).
INITIAL_STEP_EXPONENT = 1.0 / (ERROR_ESTIMATOR_ORDER + 1)
# scipy's underflow test: |h| must not fall below 10 spacings of t.
MIN_STEP_SPACINGS = 10.0
# 10 spacings of t never exceed MIN_STEP_BOUND*|t| + MIN_STEP_FLOOR (a spacing
# is at most eps*|t|, or 2**-1074 near 0), so above that bound the exact
# min_step (np.nextafter, 5% of a step) need not be computed.
MIN_STEP_BOUND = 2.0 * MIN_STEP_SPACINGS * 2.0 ** -52
MIN_STEP_FLOOR = 2.0 * MIN_STEP_SPACINGS * 2.0 ** -1074
# A trial step whose stages contain NaN/inf is retried with MIN_FACTOR times
# the step (scipy does the same implicitly, since NaN < 1 is false), so a step
# too large for an exp() or a sqrt() recovers.  After this many consecutive
# non-finite trials (step cut by 0.2**10 ~ 1e-7) the derivative itself is
# taken to be non-finite and the integration stops with NON_FINITE.
NONFINITE_MAX_RETRIES = 10


@njit(cache=True)
def controller(err, h_abs, step_rejected):
    """scipy's decision on a trial step with a finite error norm ``err``.

    Returns ``(accepted, next |h|)``: accept if ``err < 1`` and grow the step
    by ``min(MAX_FACTOR, SAFETY err^(-1/5))`` (not at all right after a
    rejection), else shrink it by ``max(MIN_FACTOR, SAFETY err^(-1/5))``.
    """
    if err < 1.0:
        if err == 0.0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
        if step_rejected:
            factor = min(1.0, factor)
        return True, h_abs * factor
    return False, h_abs * max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)


@njit(cache=True)
def min_step_at(t, sgn):
    """scipy's smallest step at ``t``: 10 spacings of t in the direction."""
    return MIN_STEP_SPACINGS * abs(np.nextafter(t, sgn * np.inf) - t)


@njit(cache=True)
def initial_step_first(y0, f0, rtol, atol, interval_length):
    """First half of scipy's ``select_initial_step`` (scipy 1.17): returns
    ``(h0, d1)``, ``h0`` the explicit-Euler probe step.  Python's ``min``
    semantics (which keep the first argument for NaN) are spelled out."""
    s0 = 0.0
    s1 = 0.0
    for i in range(y0.shape[0]):
        scalar_loop()
        scale = atol[i] + abs(y0[i]) * tol_at(rtol, i)
        s0 += (y0[i] / scale) ** 2
        s1 += (f0[i] / scale) ** 2
    root_n = math.sqrt(y0.shape[0])
    d0 = math.sqrt(s0) / root_n
    d1 = math.sqrt(s1) / root_n
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    if interval_length < h0:
        h0 = interval_length
    return h0, d1


@njit(cache=True)
def initial_step_second(y0, f0, f1, rtol, atol, h0, d1, interval_length,
                        max_step):
    """Second half, given ``f1 = f(t0 + h0 direction, y0 + h0 direction
    f0)``: the initial ``|h|``, ``min(100 h0, (0.01/max(d1, d2))^(1/5))``
    bounded by the interval and ``max_step``."""
    s2 = 0.0
    for i in range(y0.shape[0]):
        scalar_loop()
        scale = atol[i] + abs(y0[i]) * tol_at(rtol, i)
        s2 += ((f1[i] - f0[i]) / scale) ** 2
    d2 = math.sqrt(s2) / math.sqrt(y0.shape[0]) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = 1e-6
        if h0 * 1e-3 > h1:
            h1 = h0 * 1e-3
    else:
        d12 = d1
        if d2 > d12:
            d12 = d2
        h1 = (0.01 / d12) ** INITIAL_STEP_EXPONENT
    h = 100 * h0
    if h1 < h:
        h = h1
    if interval_length < h:
        h = interval_length
    if max_step < h:
        h = max_step
    return h


@njit(inline="always")
def advance(rhs, t, t_bound, sgn, h_abs, max_step, y, args, rtol, atol, k0,
            k1, k2, k3, k4, k5, k6, ys, y_new):
    """Trial steps from ``(t, y)`` until one is accepted.

    scipy's ``RungeKutta._step_impl``: the step is clipped to ``max_step``,
    raised to the underflow limit, shortened to end on ``t_bound``, and
    shrunk after each rejection; a trial with NaN or inf is retried with
    ``MIN_FACTOR`` times the step (see ``NONFINITE_MAX_RETRIES``).

    Returns
    -------
    code : int
        0 (accepted), ``STEP_UNDERFLOW`` or ``NON_FINITE``.
    t_new, h : float
        End and signed length of the accepted step (``t``, 0 on failure);
        ``y_new`` and ``k0 .. k6`` hold its state and stages.
    h_abs : float
        The next ``|h|`` proposed by the controller.
    n_trials, n_rejected : int
    """
    min_step_bound = MIN_STEP_BOUND * abs(t) + MIN_STEP_FLOOR
    min_step = math.nan   # computed when |h| comes near it
    if h_abs > max_step:
        h_abs = max_step
    elif h_abs < min_step_bound:
        min_step = min_step_at(t, sgn)
        if h_abs < min_step:
            h_abs = min_step
    step_rejected = False
    n_nonfinite = 0
    n_trials = 0
    code = 0
    t_new = t
    h = 0.0
    while True:
        if h_abs < min_step_bound:
            if min_step != min_step:
                min_step = min_step_at(t, sgn)
            if h_abs < min_step:
                # Cut down to nothing by NaN/inf rather than by the error
                # norm: say so.
                code = STEP_UNDERFLOW if n_nonfinite == 0 else NON_FINITE
                return code, t, 0.0, h_abs, n_trials, n_trials
        h = h_abs * sgn
        t_new = t + h
        if sgn * (t_new - t_bound) > 0:
            t_new = t_bound
        h = t_new - t
        h_abs = abs(h)
        error = trial_step(rhs, t, h, y, args, rtol, atol, k0, k1, k2, k3,
                           k4, k5, k6, ys, y_new)
        n_trials += 1
        if error == error:
            accepted, h_abs = controller(error, h_abs, step_rejected)
            if accepted:
                break
            n_nonfinite = 0
        else:
            n_nonfinite += 1
            if n_nonfinite > NONFINITE_MAX_RETRIES:
                code = NON_FINITE
                break
            h_abs *= MIN_FACTOR
        step_rejected = True
    return code, t_new, h, h_abs, n_trials, n_trials - 1
