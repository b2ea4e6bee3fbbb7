"""Events: sampling each accepted step, locating the roots, recording them.

After every accepted step each event function is evaluated at ``n_sub + 1``
equally spaced points of the step, on the dense output (the end points reuse
the values of the neighbouring steps, so no extra ``fun`` calls are made).
Each sub-interval whose end values change sign, and that passes the
direction filter, holds a root, located on the dense output by Brent's
method [1]_ to ``|dt| <= 4 eps max(|t|, |h|)``.  Roots are processed in time
order across all events.

What can be missed, and only this (each statement is tested in
``tests/test_events.py``):

* an even number of roots in one sub-interval (closer together than
  ``h / n_sub``): the end values have one sign, nothing is reported;
* of an odd number of roots in one sub-interval, only one is reported;
* a root where the event function touches 0 without changing sign
  (tangential), unless a sample falls exactly on it.

Every step is sampled: there is no screen that could skip a step.  (A screen
from fewer samples can clear a step in which the ``n_sub + 1`` samples would
find a sign change: three samples cannot bound the quartic along the dense
output, let alone an arbitrary event function of it.)

The reported root is the end of the final bracket on the far side of the
crossing, so the event function has its new sign (or is 0) there, and a
solve restarted from a terminal event does not find the same event again.
A sample that is exactly 0 is the crossing (counted once, in the
sub-interval it ends), and a sub-interval that starts at an exact 0 holds no
crossing: an event function that is 0 at ``t0`` is not reported at ``t0``,
and one that touches 0 exactly at a sample and turns back is reported once.

References
----------
.. [1] R. P. Brent, "Algorithms for Minimization without Derivatives",
       Prentice-Hall, 1973, Ch. 4.
"""

import numpy as np
from numba import njit

from .._numerics.roots import brent_step
from ._dense import dense_coefficients, dense_eval, dense_eval_at
from ._workspace import copy_state

# Event roots are located to |dt| <= ROOT_TOL_EPS * eps * max(|t|, |h|), a few
# ulps, like scipy's brentq(xtol=4*EPS, rtol=4*EPS).
ROOT_TOL_EPS = 4.0
EPS = float(np.finfo(np.float64).eps)
# Brent's method needs ~10 evaluations here, never more than a few times the
# ~50 of bisection; the cap only stops a pathological (e.g. NaN-valued) event
# function, and the current bracket end is then returned.
ROOT_MAX_ITER = 200


@njit(cache=True)
def is_crossing(g_a, g_b, direction):
    """Does an event with values ``g_a, g_b`` at the ends of a sub-interval
    cross in it, counting only the ``direction`` asked for?

    A sub-interval that starts at an exact zero (or NaN) holds no new
    crossing: the zero was counted in the sub-interval it ended; one that
    ends at an exact zero does.
    """
    if not (g_a < 0.0 or g_a > 0.0) or g_b != g_b:
        return False
    if g_b != 0.0 and (g_a > 0.0) == (g_b > 0.0):
        return False
    rising = g_a < 0.0
    if (direction > 0 and not rising) or (direction < 0 and rising):
        return False
    return True


def make_event_kernels(eval_all, eval_one, count_events):
    """The event kernels for one set of event evaluators.

    Parameters
    ----------
    eval_all : njit function ``eval_all(t, y, args, out, 0)``
        Fills ``out[:n_events]`` with the event values.
    eval_one : njit function ``eval_one(e, t, y, args) -> float``
    count_events : njit function ``count_events(args) -> int``

    Returns
    -------
    locate_root, handle_crossings, sample_step : njit functions
        See their comments; the driver calls ``sample_step`` after every
        accepted step.
    """

    @njit
    def locate_root(e, t_a, t_b, g_a, g_b, t_old, h, args, y_old, Q, yd):
        # Brent's method on g(t) = ev_e(t, y_dense(t)) in [t_a, t_b], where
        # g_a * g_b < 0.  Returns the end of the final bracket on the far
        # side of the crossing (the sign of g_b, or an exact zero).  A fixed
        # absolute tolerance: xtol = 2 tol, rtol = 0.
        xtol = ROOT_TOL_EPS * EPS * max(abs(t_a), abs(t_b), abs(h))
        a, fa = t_a, g_a
        b, fb = t_b, g_b
        c, fc = t_a, g_a
        d = b - a
        e_prev = d
        for _ in range(ROOT_MAX_ITER):
            a, fa, b, fb, c, fc, d, e_prev, _tol, done = brent_step(
                a, fa, b, fb, c, fc, d, e_prev, xtol, 0.0)
            if done:
                break
            dense_eval(b, t_old, h, y_old, Q, yd)
            fb = eval_one(e, b, yd, args)
            if fb != fb:
                break
        if fb == 0.0 or (fb > 0.0) == (g_b > 0.0):
            return b
        return c

    @njit
    def handle_crossings(t_l, t_r, t_old, t_new, h, args, direction,
                         terminal, y_old, y_new, Q, ws):
        # Locate and record, in time order, the events that cross in the
        # sub-interval [t_l, t_r] of the accepted step from (t_old, y_old)
        # to (t_new, y_new), Q its dense output; ws.g_left, ws.g_right are
        # the event values at t_l, t_r.  Returns (stopped, t_stop, event,
        # overflow); when stopped, ws.y_dense holds the state at t_stop.
        g_l = ws.g_left
        g_r = ws.g_right
        cand_t = ws.cand_t
        cand_e = ws.cand_e
        counts = ws.ev_count
        t_ev = ws.t_ev
        y_ev = ws.y_ev
        yd = ws.y_dense
        capacity = t_ev.shape[1]
        n = y_old.shape[0]
        sgn = 1.0 if h > 0 else -1.0
        n_found = 0
        for e in range(count_events(args)):
            if not is_crossing(g_l[e], g_r[e], direction[e]):
                continue
            if g_r[e] == 0.0:
                root = t_r
            else:
                root = locate_root(e, t_l, t_r, g_l[e], g_r[e], t_old, h,
                                   args, y_old, Q, yd)
            # Insert into the time-ordered candidates (ties keep the event
            # order).
            k = n_found
            while k > 0 and sgn * cand_t[k - 1] > sgn * root:
                cand_t[k] = cand_t[k - 1]
                cand_e[k] = cand_e[k - 1]
                k -= 1
            cand_t[k] = root
            cand_e[k] = e
            n_found += 1
        overflow = False
        for k in range(n_found):
            e = cand_e[k]
            root = cand_t[k]
            if root == t_new:
                copy_state(y_new, yd)
            else:
                dense_eval(root, t_old, h, y_old, Q, yd)
            count = counts[e]
            if count < capacity:
                t_ev[e, count] = root
                for i in range(n):
                    y_ev[e, count, i] = yd[i]
            else:
                overflow = True
            count += 1
            counts[e] = count
            if terminal[e] > 0 and count >= terminal[e]:
                return True, root, e, overflow
        return False, t_new, -1, overflow

    @njit(inline="always")
    def sample_step(t, t_new, h, y, y_new, K, Q, args, direction, terminal,
                    n_sub, ws):
        # Sample the events at n_sub + 1 points of the accepted step from
        # (t, y) to (t_new, y_new) (ws.g_left holds their values at t) and
        # hand each sub-interval in which some event crosses to
        # handle_crossings.  Q is computed from the stages K only if needed.
        # Returns (stopped, t_stop, event, overflow, have_q); on return
        # ws.g_left holds the values at t_stop.
        n_ev = count_events(args)
        g_l = ws.g_left
        g_r = ws.g_right
        yd = ws.y_dense
        have_q = False
        stopped = False
        t_stop = t_new
        event = -1
        overflow = False
        if n_ev == 0:
            return stopped, t_stop, event, overflow, have_q
        t_l = t
        for j in range(1, n_sub + 1):
            if j == n_sub:
                t_r = t_new
                eval_all(t_r, y_new, args, g_r, 0)
            else:
                if not have_q:
                    dense_coefficients(K, Q)
                    have_q = True
                sigma = j / n_sub
                t_r = t + sigma * h
                # At sigma itself, not (t_r - t)/h: one division less.
                dense_eval_at(sigma, h, y, Q, yd)
                eval_all(t_r, yd, args, g_r, 0)
            crossing = False
            for k in range(n_ev):
                if is_crossing(g_l[k], g_r[k], direction[k]):
                    crossing = True
            if crossing:
                if not have_q:
                    dense_coefficients(K, Q)
                    have_q = True
                stopped, t_stop, event, ovf = handle_crossings(
                    t_l, t_r, t, t_new, h, args, direction, terminal, y,
                    y_new, Q, ws)
                overflow = overflow or ovf
                if stopped:
                    break
            for k in range(n_ev):
                g_l[k] = g_r[k]
            t_l = t_r
        return stopped, t_stop, event, overflow, have_q

    return locate_root, handle_crossings, sample_step
