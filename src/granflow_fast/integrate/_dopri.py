"""Compiled Dormand–Prince 5(4) integrator with dense output and event location.

The kernels reproduce scipy's ``RK45`` step by step (same tableau, error norm,
step-size controller and initial-step heuristic; see ``scipy/integrate/_ivp/
rk.py`` and ``common.py``), but run entirely in numba ``nopython`` mode, write
into a preallocated workspace, and locate events more reliably than scipy.

Why a factory.  With numba 0.68 a ``cache=True`` function that receives a
jitted function as an *argument* never hits the cache (the dispatcher type is
keyed on object identity), and passing a global jitted function on as an
argument makes the caller uncachable ("dynamic globals").  A jitted function
that calls ``fun`` as a *free variable* has neither problem.  So
:func:`make_solver` builds the kernels as closures over ``fun`` and the event
functions, and a module-level ``@njit(cache=True)`` caller of those closures
is cached as a whole.  numba's own cache key for a closure hashes the
pickled dispatchers it closes over, which differ between processes, so the
closures are not given ``cache=True`` (``CACHE_CLOSURES``); instead the entry
points called from Python get a cache keyed on the identity of ``fun`` and
the events, when those are module-level ``@njit(cache=True)`` functions
(:mod:`._closure_cache`).  Otherwise they are compiled in each process.

numba does not track dependencies across modules: a cached caller keeps the
integrator it was compiled with until its own file changes or its cache is
cleared.

Compile-time notes (measured with numba 0.68, they shaped the code): each
jitted function re-optimises, when it is finalised, all the code it links in,
so a deep call tree is compiled several times over.  The small closures,
and the driver ``run`` into its two entry points, are therefore inlined at
the numba-IR level (``inline="always"``), which deep-copies the callee's IR
per call site: cheap for small functions, and done once for the driver.  Slice
assignment (``a[:] = b``) pulls in numba's string formatting for its error
message and costs seconds; element loops are used instead.

References
----------
.. [1] E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
       Equations I: Nonstiff Problems", 2nd ed., Sect. II.4 (step-size
       control, starting step size) and II.6 (dense output).
.. [2] L. W. Shampine, "Some Practical Runge-Kutta Formulas", Math. Comp. 46
       (173), 135-150, 1986.
.. [3] R. P. Brent, "Algorithms for Minimization without Derivatives",
       Prentice-Hall, 1973, Ch. 4.
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from . import _closure_cache
from .._numerics.roots import brent_step
from .tableau import A, B, C, E, P, ERROR_ESTIMATOR_ORDER

# Step-size controller, exactly scipy's RK45 (scipy/integrate/_ivp/rk.py).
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

EPS = float(np.finfo(np.float64).eps)

# Event roots are located to |dt| <= ROOT_TOL_EPS * eps * max(|t|, |h|), a few
# ulps, like scipy's brentq(xtol=4*EPS, rtol=4*EPS).
ROOT_TOL_EPS = 4.0
# Brent's method needs ~10 evaluations here, never more than a few times the
# ~50 of bisection; the cap only stops a pathological (e.g. NaN-valued) event
# function, and the current bracket end is then returned.
ROOT_MAX_ITER = 200
# A trial step whose stages contain NaN/inf is retried with MIN_FACTOR times
# the step (scipy does the same implicitly, since NaN < 1 is false), so a step
# too large for an exp() or a sqrt() recovers.  After this many consecutive
# non-finite trials (step cut by 0.2**10 ~ 1e-7) the derivative itself is
# taken to be non-finite and the integration stops with NON_FINITE.
NONFINITE_MAX_RETRIES = 10
# numba's own cache for the closures built by make_solver.  Off on purpose:
# its key hashes the pickled dispatchers they close over, which differ in every
# process, so an entry is never found again, and with cache=True every process
# that compiles them (e.g. each solve_ivp session) writes ~1 MB of new, dead
# cache files (measured).  A module-level @njit(cache=True) caller of the
# closures is cached and reloaded in a new process either way (measured), and
# the entry points get a cache with a stable key (_closure_cache).
CACHE_CLOSURES = False
# First allocation of the trajectory in integrate_dense, in steps; it grows by
# doubling.
DENSE_INITIAL_CAPACITY = 64
# Event screening (``screen=True``): a step is sampled at its n_sub + 1 points
# only if the event values at its start, midpoint and end do not rule out a
# crossing, i.e. unless all three have one strict sign and the smallest |g|
# exceeds SCREEN_MARGIN times their spread (max - min, plus the second
# difference |g0 - 2 g_mid + g1|).  A g that is quadratic along the step
# stays within spread/16 of the smallest sample (worst case: vertex at a
# quarter of the step), so margin 1 refines 16 times earlier than such a g
# could reach 0; it is a heuristic for g with more structure in one step,
# as sub-sampling itself is.
SCREEN_MARGIN = 1.0

# Raised (ValueError) by the kernels when fun(t, y, *args) (inplace=False)
# returns a result whose length is not len(y).
RHS_SHAPE_ERROR = "fun returned an array whose length differs from len(y0)"

# Status codes; the messages are in ivp.MESSAGES.
SUCCESS = 0              # reached t_bound
TERMINATED = 1           # a terminal event occurred
STEP_UNDERFLOW = -1      # step size below 10 spacings of t
MAX_STEPS_REACHED = -2   # max_steps accepted steps without reaching t_bound
NON_FINITE = -3          # NaN or inf in the derivative or the state
EVENT_OVERFLOW = -4      # more occurrences of an event than ev_capacity

# Slots of ws.info_f and ws.info_i.
INFO_T = 0          # info_f: final t
INFO_H_NEXT = 1     # info_f: |h| proposed for a next step
INFO_H_LAST = 2     # info_f: signed h of the last accepted step
INFO_T_OLD = 3      # info_f: t at the start of the last accepted step
INFO_STATUS = 0     # info_i: status code
INFO_NFEV = 1       # info_i: number of fun evaluations
INFO_NSTEPS = 2     # info_i: number of accepted steps
INFO_NREJECT = 3    # info_i: number of rejected trial steps
INFO_EVENT = 4      # info_i: index of the terminal event that stopped, or -1

_N_STAGES_FSAL = A.shape[0] + 1
# Weights of the stages in the dense output at the midpoint of a step:
# y(t_old + h/2) = y_old + h * K.T @ P_MID (P @ [1/2, 1/4, 1/8, 1/16]).
P_MID = P @ (0.5 ** np.arange(1, 5))

Workspace = namedtuple("Workspace", [
    "K",         # (7, n) stages; row 6 is f(t + h, y_new) (FSAL)
    "y",         # (n,) current state; the final state on return
    "y_new",     # (n,) trial state
    "f",         # (n,) f(t, y)
    "f_new",     # (n,) f(t + h, y_new)
    "scratch",   # (n,) argument of the stage evaluations
    "error",     # (n,) error estimate h * K.T @ E of the last trial step
    "y_dense",   # (n,) dense-output evaluations for the events
    "Q",         # (n, 4) dense-output coefficients of the last step
    "g_left",    # (n_events,) event values, left end of a sub-interval
    "g_right",   # (n_events,) event values, right end
    "g_mid",     # (n_events,) event values at the midpoint (screening)
    "cand_t",    # (n_events,) roots found in one sub-interval, time-ordered
    "cand_e",    # (n_events,) int64, the events they belong to
    "ev_count",  # (n_events,) int64 occurrences of each event
    "t_ev",      # (n_events, ev_capacity) times of the occurrences
    "y_ev",      # (n_events, ev_capacity, n) states at those times
    "info_f",    # (4,) float64 scalar outputs, see INFO_*
    "info_i",    # (5,) int64 scalar outputs, see INFO_*
])

Solver = namedtuple("Solver", ["workspace", "integrate", "integrate_dense",
                               "dense_eval", "integrate_flat"])


# ---------------------------------------------------------------------------
# Kernels that do not depend on fun (cached normally).

@njit(cache=True)
def dense_eval(t, t_old, h, y_old, Q, out):
    """Evaluate Shampine's interpolant of one step.

    .. math::

        y(t_{old} + \\sigma h) = y_{old} + h \\sum_{j=0}^{3} Q_{:, j}\\,
        \\sigma^{j+1}, \\qquad \\sigma = (t - t_{old}) / h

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
    x = (t - t_old) / h
    for i in range(y_old.shape[0]):
        # Horner form of scipy's h * Q @ [x, x**2, x**3, x**4].
        poly = Q[i, 0] + x * (Q[i, 1] + x * (Q[i, 2] + x * Q[i, 3]))
        out[i] = y_old[i] + h * (x * poly)


@njit(cache=True)
def _dense_coefficients(K, Q):
    # Q = K.T @ P without a temporary.
    for i in range(K.shape[1]):
        for k in range(4):
            acc = 0.0
            for j in range(_N_STAGES_FSAL):
                acc += K[j, i] * P[j, k]
            Q[i, k] = acc


@njit(cache=True)
def _dense_midpoint(K, y_old, h, out):
    # dense_eval at t_old + h/2 straight from the stages (7 n products
    # instead of the 28 n of Q): out = y_old + h * K.T @ P_MID.
    for i in range(y_old.shape[0]):
        acc = 0.0
        for j in range(_N_STAGES_FSAL):
            acc += K[j, i] * P_MID[j]
        out[i] = y_old[i] + h * acc


@njit(cache=True)
def _screen_clear(g0, gm, g1):
    # True if the event values at the start, midpoint and end of a step rule
    # out a crossing in it (see SCREEN_MARGIN); False for NaN, a zero or a
    # sign change among them.
    if not (g0 == g0 and gm == gm and g1 == g1):
        return False
    lo = min(g0, min(gm, g1))
    hi = max(g0, max(gm, g1))
    if lo > 0.0:
        nearest = lo
    elif hi < 0.0:
        nearest = -hi
    else:
        return False
    spread = (hi - lo) + abs(g0 - 2.0 * gm + g1)
    return nearest > SCREEN_MARGIN * spread


@njit(cache=True)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _copy(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True)
def _min_step(t, sgn):
    # scipy: 10 * |nextafter(t, direction * inf) - t|.
    return MIN_STEP_SPACINGS * abs(np.nextafter(t, sgn * np.inf) - t)


@njit(cache=True)
def _controller(err, h_abs, step_rejected):
    # scipy's decision on a trial step with a finite error norm
    # (RungeKutta._step_impl): returns (accepted, next |h|).
    if err < 1.0:
        if err == 0.0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
        if step_rejected:
            # No growth right after a rejection.
            factor = min(1.0, factor)
        return True, h_abs * factor
    return False, h_abs * max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)


@njit(cache=True)
def _initial_step_first(y0, f0, rtol, atol, interval_length):
    # First half of scipy's select_initial_step (scipy 1.17, common.py):
    # returns (h0, d1).  Python's min() semantics are spelled out.
    s0 = 0.0
    s1 = 0.0
    for i in range(y0.shape[0]):
        scale = atol[i] + abs(y0[i]) * rtol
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
def _initial_step_second(y0, f0, f1, rtol, atol, h0, d1, interval_length,
                         max_step):
    # Second half, given f1 = f(t0 + h0*direction, y0 + h0*direction*f0).
    # Python's min()/max() semantics are spelled out (they differ from
    # numba's only for NaN, where Python keeps the first argument).
    s2 = 0.0
    for i in range(y0.shape[0]):
        scale = atol[i] + abs(y0[i]) * rtol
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


@njit(cache=True)
def _allocate_workspace(n, n_events, ev_capacity):
    return Workspace(
        np.zeros((_N_STAGES_FSAL, n)),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n),
        np.zeros((n, 4)),
        np.zeros(n_events), np.zeros(n_events), np.zeros(n_events),
        np.zeros(n_events),
        np.zeros(n_events, dtype=np.int64),
        np.zeros(n_events, dtype=np.int64),
        np.full((n_events, ev_capacity), np.nan),
        np.full((n_events, ev_capacity, n), np.nan),
        np.zeros(4), np.zeros(5, dtype=np.int64),
    )


@njit(cache=True)
def flat_sizes(n, n_events, ev_capacity):
    """Lengths ``(n_float, n_int)`` of the two buffers of a flat workspace.

    See :func:`flat_views`.
    """
    n_float = ((_N_STAGES_FSAL + 7 + 4 + 1) * n + 5 * n_events
               + n_events * ev_capacity * (n + 1) + 4)
    n_int = 3 * n_events + 5
    return n_float, n_int


@njit(cache=True)
def flat_views(fbuf, ibuf, n, n_events, ev_capacity):
    """A :data:`Workspace` and the event settings as views of two buffers.

    One float64 and one int64 array cost far less to pass from Python than
    the 19 arrays of a ``Workspace`` (numba unboxes each argument array on
    every call: ~0.1 us each, ~2.5 us for the namedtuple, measured).

    Parameters
    ----------
    fbuf : ndarray, shape (n_float,), float64
    ibuf : ndarray, shape (n_int,), int64
        Of the lengths :func:`flat_sizes` gives.
    n, n_events, ev_capacity : int

    Returns
    -------
    ws : Workspace
    atol : ndarray, shape (n,)
    direction : ndarray, shape (n_events,)
    terminal : ndarray, shape (n_events,), int64
        Views of ``fbuf`` and ``ibuf``, in the argument layout of
        ``integrate``.
    """
    n_float, n_int = flat_sizes(n, n_events, ev_capacity)
    if fbuf.shape[0] != n_float or ibuf.shape[0] != n_int:
        raise ValueError("flat workspace buffers have the wrong length")
    o = 0
    K = fbuf[o:o + _N_STAGES_FSAL * n].reshape((_N_STAGES_FSAL, n))
    o += _N_STAGES_FSAL * n
    y = fbuf[o:o + n]
    y_new = fbuf[o + n:o + 2 * n]
    f = fbuf[o + 2 * n:o + 3 * n]
    f_new = fbuf[o + 3 * n:o + 4 * n]
    scratch = fbuf[o + 4 * n:o + 5 * n]
    error = fbuf[o + 5 * n:o + 6 * n]
    y_dense = fbuf[o + 6 * n:o + 7 * n]
    atol = fbuf[o + 7 * n:o + 8 * n]
    o += 8 * n
    Q = fbuf[o:o + 4 * n].reshape((n, 4))
    o += 4 * n
    ne = n_events
    g_left = fbuf[o:o + ne]
    g_right = fbuf[o + ne:o + 2 * ne]
    g_mid = fbuf[o + 2 * ne:o + 3 * ne]
    cand_t = fbuf[o + 3 * ne:o + 4 * ne]
    direction = fbuf[o + 4 * ne:o + 5 * ne]
    o += 5 * ne
    t_ev = fbuf[o:o + ne * ev_capacity].reshape((ne, ev_capacity))
    o += ne * ev_capacity
    y_ev = fbuf[o:o + ne * ev_capacity * n].reshape((ne, ev_capacity, n))
    o += ne * ev_capacity * n
    info_f = fbuf[o:o + 4]
    cand_e = ibuf[0:ne]
    ev_count = ibuf[ne:2 * ne]
    terminal = ibuf[2 * ne:3 * ne]
    info_i = ibuf[3 * ne:3 * ne + 5]
    ws = Workspace(K, y, y_new, f, f_new, scratch, error, y_dense, Q, g_left,
                   g_right, g_mid, cand_t, cand_e, ev_count, t_ev, y_ev,
                   info_f, info_i)
    return ws, atol, direction, terminal


@njit(cache=True)
def _pack(t0, t_bound, status, t_final, ts, ys, Qs, m, dense, y_final,
          ev_count, t_ev, y_ev, event):
    # integrate_flat's output: one new array holding, in this order, t (m+1),
    # y (m+1, n) row by row, the event records of all events one event after
    # the other, times (total,) then states (total, n), and, if dense, the
    # dense-output coefficients (m, n, 4).  Also checks what the driver
    # promises (t0 first, t_final last, t strictly monotone, the last state
    # is y_final, t_final is t_bound on SUCCESS and the last record of the
    # stopping event on TERMINATED).  Returns (ok, total, out).
    n = ys.shape[1]
    m1 = m + 1
    n_events, capacity = t_ev.shape
    total = 0
    for e in range(n_events):
        total += min(ev_count[e], capacity)
    size = m1 * (n + 1) + total * (n + 1)
    if dense:
        size += 4 * m * n
    out = np.empty(size)
    sgn = 1.0 if t_bound > t0 else -1.0
    ok = ts[0] == t0 and ts[m] == t_final
    for i in range(m1):
        out[i] = ts[i]
        if i < m and not sgn * (ts[i + 1] - ts[i]) > 0.0:
            ok = False
    o = m1
    for i in range(m1):
        for j in range(n):
            out[o] = ys[i, j]
            o += 1
    for j in range(n):
        if not ys[m, j] == y_final[j]:   # NaN fails
            ok = False
    o_y = o + total
    for e in range(n_events):
        for i in range(min(ev_count[e], capacity)):
            out[o] = t_ev[e, i]
            o += 1
            for j in range(n):
                out[o_y] = y_ev[e, i, j]
                o_y += 1
    if dense:
        for i in range(m):
            for j in range(n):
                for k in range(4):
                    out[o_y] = Qs[i, j, k]
                    o_y += 1
    if status == SUCCESS:
        ok = ok and t_final == t_bound
    elif status == TERMINATED:
        e = event
        ok = ok and 0 <= e < n_events
        if ok:
            count = min(ev_count[e], capacity)
            ok = count > 0 and t_ev[e, count - 1] == t_final
    return ok, total, out


@njit(cache=True)
def _check_inputs(y0, atol, direction, terminal, n_sub, n_events, K, y, Q,
                  ev_count, t_ev, y_ev):
    # Shapes the kernels rely on (numba does no bounds checking).
    n = y0.shape[0]
    if n < 1:
        raise ValueError("y0 must have at least one component")
    if (K.shape[1] != n or y.shape[0] != n or Q.shape[0] != n
            or y_ev.shape[2] != n):
        raise ValueError("workspace was allocated for another len(y0)")
    if atol.shape[0] != n:
        raise ValueError("atol must have shape (n,)")
    if ev_count.shape[0] != n_events or t_ev.shape[0] != n_events:
        raise ValueError("workspace was allocated for another number of "
                         "events")
    if direction.shape[0] != n_events or terminal.shape[0] != n_events:
        raise ValueError("direction and terminal must have shape "
                         "(n_events,)")
    if n_sub < 1:
        raise ValueError("n_sub must be >= 1")


@njit(cache=True)
def _grow(ts, ys, Qs, store_q):
    # Doubling keeps the copying amortised O(1) per step.  Qs (m, n, 4) is
    # grown only if store_q (else it is a placeholder, returned as is).
    cap = 2 * (ts.shape[0] - 1)
    n = ys.shape[1]
    ts2 = np.empty(cap + 1)
    ys2 = np.empty((cap + 1, n))
    for i in range(ts.shape[0]):
        ts2[i] = ts[i]
        for j in range(n):
            ys2[i, j] = ys[i, j]
    if not store_q:
        return ts2, ys2, Qs
    Qs2 = np.empty((cap, n, 4))
    for i in range(Qs.shape[0]):
        for j in range(n):
            for k in range(4):
                Qs2[i, j, k] = Qs[i, j, k]
    return ts2, ys2, Qs2


@njit(cache=True)
def _store_truncated_segment(t_old, h, t_stop, Q, Qs_row):
    # The last segment ends at the terminal event, t_stop, not at t_old + h.
    # With r = (t_stop - t_old) / h, rescale it to be self-contained for the
    # step h' = r*h:  h * Q_k * sigma**(k+1) = h' * (Q_k * r**k) *
    # sigma'**(k+1), where sigma' = (t - t_old) / h'.
    r = (t_stop - t_old) / h
    for i in range(Q.shape[0]):
        scale = 1.0
        for k in range(4):
            Qs_row[i, k] = Q[i, k] * scale
            scale *= r


@njit(cache=True)
def _finish(info_f, info_i, status, t, nfev, n_steps, n_rejected, h_abs,
            event):
    info_f[INFO_T] = t
    info_f[INFO_H_NEXT] = h_abs
    info_i[INFO_STATUS] = status
    info_i[INFO_NFEV] = nfev
    info_i[INFO_NSTEPS] = n_steps
    info_i[INFO_NREJECT] = n_rejected
    info_i[INFO_EVENT] = event


@njit(cache=True)
def _is_crossing(g_a, g_b, direction):
    # Does an event with values g_a, g_b at the ends of a sub-interval cross
    # in it, counting only the direction asked for?  A sub-interval that
    # starts at an exact zero (or NaN) holds no new crossing: the zero was
    # counted in the sub-interval it ended; one that ends at an exact zero
    # does.
    if not (g_a < 0.0 or g_a > 0.0) or g_b != g_b:
        return False
    if g_b != 0.0 and (g_a > 0.0) == (g_b > 0.0):
        return False
    rising = g_a < 0.0
    if (direction > 0 and not rising) or (direction < 0 and rising):
        return False
    return True


# ---------------------------------------------------------------------------
# Event-function chains.  A closure per event, each calling the next one as a
# free variable, evaluates any number of events without exec (exec'd source
# has no file, so numba could not cache it) and without passing functions as
# arguments (which would defeat the cache, see the module docstring).

@njit(cache=True)
def _no_more_events_all(t, y, args, out, k):
    return None


@njit(cache=True)
def _no_more_events_one(e, t, y, args):
    return math.nan


def _link_event(ev, rest_all, rest_one):

    @njit(cache=CACHE_CLOSURES, inline="always")
    def eval_all(t, y, args, out, k):
        out[k] = ev(t, y, *args)
        rest_all(t, y, args, out, k + 1)

    @njit(cache=CACHE_CLOSURES, inline="always")
    def eval_one(e, t, y, args):
        if e == 0:
            return float(ev(t, y, *args))
        return rest_one(e - 1, t, y, args)

    return eval_all, eval_one


def _make_event_evaluators(events):
    # eval_all(t, y, args, out, 0) fills out[:n_events];
    # eval_one(e, t, y, args) returns event e.
    eval_all, eval_one = _no_more_events_all, _no_more_events_one
    for ev in reversed(events):
        eval_all, eval_one = _link_event(ev, eval_all, eval_one)
    return eval_all, eval_one


# ---------------------------------------------------------------------------

def make_solver(fun, events=(), inplace=False):
    """Build compiled Dormand–Prince 5(4) kernels for one right-hand side.

    Parameters
    ----------
    fun : numba.core.registry.CPUDispatcher
        Right-hand side, an ``@njit`` function.  With ``inplace=True`` it is
        called as ``fun(t, y, dydt, *args)`` and writes :math:`dy/dt` into
        ``dydt`` (no allocation).  With ``inplace=False`` it has scipy's
        signature ``fun(t, y, *args)`` and returns :math:`dy/dt`, shape (n,);
        a result of another length raises ``ValueError(RHS_SHAPE_ERROR)``.
    events : tuple of numba.core.registry.CPUDispatcher, optional
        Event functions ``ev(t, y, *args) -> float``.  Their ``terminal`` and
        ``direction`` attributes are *not* read here: they are arguments of
        ``integrate``, so that one compiled solver serves all settings.
    inplace : bool, optional
        Which calling convention ``fun`` follows.

    Returns
    -------
    Solver
        Namedtuple of ``@njit`` functions.  Called from Python, they are
        compiled per process, or loaded from numba's cache if ``fun`` and
        every event are module-level ``@njit(cache=True)`` functions (see
        :mod:`granflow_fast.integrate._closure_cache`); a module-level
        ``@njit(cache=True)`` function that calls them is cached with them.

        ``workspace(n, n_events, ev_capacity) -> Workspace``
            Allocate all arrays once; reuse them for any number of solves.
        ``integrate(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
        max_steps, direction, terminal, n_sub, ws) -> (status, t, nfev,
        n_steps)``
            Integrate from ``t0`` to ``t_bound`` (either direction), storing
            no trajectory and allocating nothing.  The final state is left in
            ``ws.y``; after a terminal event it is the state *at* the event,
            from the dense output (as scipy).
        ``integrate_dense(same arguments) -> (status, t, nfev, n_steps, ts,
        ys, Qs)``
            As ``integrate``, and also returns the accepted steps ``ts``
            (m+1,), ``ys`` (m+1, n) and the dense-output coefficients ``Qs``
            (m, n, 4) of the m steps; segment ``i`` is evaluated by
            ``dense_eval(t, ts[i], ts[i+1] - ts[i], ys[i], Qs[i], out)``.
            After a terminal event the last point is the event, and the last
            segment is truncated there.  The arrays grow by doubling.
        ``dense_eval(t, t_old, h, y_old, Q, out)``
            Shampine's interpolant, the module-level :func:`dense_eval`.
        ``integrate_flat(t0, t_bound, y0, args, rtol, first_step, max_step,
        max_steps, n_sub, screen, dense, fbuf, ibuf, ev_capacity) ->
        (status, t, nfev, n_steps, m, total, ok, out)``
            The entry point of :func:`granflow_fast.integrate.solve_ivp`:
            the workspace, ``atol``, ``direction`` and ``terminal`` are views
            of two buffers (:func:`flat_sizes`, :func:`flat_views`), which
            cost ~0.3 us to pass from Python against ~2.5 us for a
            ``Workspace``.  ``screen`` switches on the event screen (see
            Events); the trajectory, the event records and, if ``dense``,
            the dense-output coefficients come back in one new array
            ``out`` (layout in ``_pack``), and ``ok`` is the kernel's check
            of its own trajectory.  A non-finite ``y0`` returns
            ``NON_FINITE`` with ``nfev == 0`` before ``fun`` is called.

    Notes
    -----
    Arguments of ``integrate``:

    t0, t_bound : float
        Start and end; ``t_bound < t0`` integrates backward.
    y0 : ndarray, shape (n,)
    args : tuple
        Passed on as ``fun(t, y, *args)`` and ``ev(t, y, *args)``.
    rtol : float
        Relative tolerance.  No floor is applied here; scipy's 100*eps floor
        is applied by :func:`granflow_fast.integrate.solve_ivp`.
    atol : ndarray, shape (n,)
        Absolute tolerances, > 0.
    first_step : float
        Initial |h|; ``<= 0`` selects it as scipy's ``select_initial_step``
        does (one extra evaluation of ``fun``).
    max_step : float
        Largest |h|; may be ``inf``.
    max_steps : int
        Stop with ``MAX_STEPS_REACHED`` after this many accepted steps.
    direction : ndarray, shape (n_events,), float64
        0: any crossing counts; +1: only increasing; -1: only decreasing
        (scipy's semantics).
    terminal : ndarray, shape (n_events,), int64
        0: not terminal; k >= 1: stop at the k-th occurrence (counted after
        the direction filter).
    n_sub : int
        Event functions are sampled at ``n_sub + 1`` equally spaced points of
        each accepted step, on the dense output (see Events).
    ws : Workspace
        From ``workspace(len(y0), len(events), ev_capacity)``.

    Outputs besides the return values: ``ws.y`` (final state),
    ``ws.ev_count[e]`` (occurrences of event ``e``, counted even beyond the
    capacity), ``ws.t_ev[e, :k]`` and ``ws.y_ev[e, :k]`` with
    ``k = min(ev_count[e], ev_capacity)``, ``ws.info_f`` and ``ws.info_i``
    (see the ``INFO_*`` slots; ``info_i[INFO_EVENT]`` is the index of the
    terminal event that stopped the integration, or -1).

    Status codes: ``SUCCESS`` 0, ``TERMINATED`` 1, ``STEP_UNDERFLOW`` -1,
    ``MAX_STEPS_REACHED`` -2, ``NON_FINITE`` -3, ``EVENT_OVERFLOW`` -4.
    ``EVENT_OVERFLOW`` replaces 0 or 1 at the end of an otherwise successful
    integration in which some event occurred more than ``ev_capacity``
    times: the integration is complete and the counts are right, only
    records are missing (``info_i[INFO_EVENT]`` still tells whether a
    terminal event stopped it).  ``NON_FINITE`` is reported when ``f(t0,
    y0)`` is not finite, when 11 consecutive trial steps, each 5 times
    shorter, all produced NaN or inf, or when the step underflows right after
    such a trial (e.g. a RHS that is NaN beyond some t, which the steps
    approach geometrically).  Inconsistent shapes of ``ws``,
    ``atol``, ``direction`` or ``terminal`` raise ``ValueError``.

    Events
    ------
    After each accepted step every event function is sampled at ``n_sub + 1``
    equally spaced points of the step, on the dense output (the end points
    reuse the values of the neighbouring steps, so no extra ``fun`` calls are
    made).  Each sub-interval whose end values change sign, and that passes
    the direction filter, holds one root, located on the dense output by
    Brent's method [3]_ to ``|dt| <= 4 eps max(|t|, |h|)``.  Roots are
    processed in time order across all events.  The reported root is the end
    of the final bracket on the far side of the crossing, so the event
    function has its new sign (or is 0) there, and a solve restarted from a
    terminal event does not find the same event again.  A sample that is
    exactly 0 is the crossing (counted once, in the sub-interval it ends),
    and a sub-interval that starts at an exact 0 holds no crossing: an event
    function that is 0 at ``t0`` is not reported at ``t0``, and one that
    touches 0 exactly at a sample and turns back is reported once.

    With ``screen`` (``integrate_flat`` only), each event is first
    evaluated at the midpoint of the step (on the dense output, straight from
    the stages) and at its end; the step is sampled at the ``n_sub + 1``
    points only if, for some event, the values at the start, midpoint and
    end include a zero, a sign change or NaN, or their smallest ``|g|``
    does not exceed ``SCREEN_MARGIN`` times their spread.  Roots are always
    located in the sampled sub-intervals, so a step that is sampled gives
    the same roots with or without the screen.

    Unlike scipy, which compares signs only at the two ends of a step and so
    misses two roots in one step (scipy issue 9228), two roots in one step
    are found when they fall in different sub-intervals.  Roots closer
    together than ``h / n_sub`` can still be missed: an even number of roots
    within one sub-interval is invisible, and of an odd number only one is
    reported.
    """
    events = tuple(events)
    n_ev = len(events)
    eval_all, eval_one = _make_event_evaluators(events)

    if inplace:
        @njit(cache=CACHE_CLOSURES, inline="always")
        def rhs(t, y, out, args):
            fun(t, y, out, *args)
    else:
        @njit(cache=CACHE_CLOSURES, inline="always")
        def rhs(t, y, out, args):
            value = fun(t, y, *args)
            # numba does no bounds checking: a result of the wrong length
            # would be read out of bounds.  One comparison per evaluation;
            # solve_ivp turns this into its message with the shapes.
            if len(value) != out.shape[0]:
                raise ValueError(RHS_SHAPE_ERROR)
            for i in range(out.shape[0]):
                out[i] = value[i]

    @njit(cache=CACHE_CLOSURES)
    def workspace(n, n_events, ev_capacity):
        if n_events != n_ev:
            raise ValueError("n_events differs from the number of event "
                             "functions given to make_solver")
        if n < 1 or ev_capacity < 0:
            raise ValueError("need n >= 1 and ev_capacity >= 0")
        # int(): an integer constant at the call site would be typed Literal[int] and
        # give one compiled _allocate_workspace per value (bench/bench_compile.py)
        return _allocate_workspace(int(n), int(n_events), int(ev_capacity))

    @njit(cache=CACHE_CLOSURES)
    def start(t0, t_bound, y0, args, rtol, atol, first_step, max_step, y, f,
              ys, f_new, g_left, counts):
        # Set-up: y, f = f(t0, y0), the initial |h| and the initial event
        # values.  Returns (code, h_abs, nfev), code 0 to go on.
        _copy(y0, y)
        for e in range(n_ev):
            counts[e] = 0
        if t0 == t_bound:
            return SUCCESS, 0.0, 0
        rhs(t0, y, f, args)
        nfev = 1
        if not (_all_finite(y) and _all_finite(f)):
            return NON_FINITE, 0.0, nfev
        sgn = 1.0 if t_bound > t0 else -1.0
        if first_step > 0:
            h_abs = first_step
        else:
            interval_length = abs(t_bound - t0)
            h0, d1 = _initial_step_first(y, f, rtol, atol, interval_length)
            dt = h0 * sgn
            for i in range(y.shape[0]):
                ys[i] = y[i] + dt * f[i]
            rhs(t0 + dt, ys, f_new, args)
            nfev += 1
            h_abs = _initial_step_second(y, f, f_new, rtol, atol, h0, d1,
                                         interval_length, max_step)
        if n_ev > 0:
            eval_all(t0, y, args, g_left, 0)
        return 0, h_abs, nfev

    @njit(cache=CACHE_CLOSURES)
    def locate_root(e, t_a, t_b, g_a, g_b, t_old, h, args, y_old, Q, yd):
        # Brent's method on g(t) = ev_e(t, y_dense(t)) in [t_a, t_b], where
        # g_a * g_b < 0.  Returns the end of the final bracket on the far side
        # of the crossing (the sign of g_b, or an exact zero).
        # A fixed absolute tolerance: xtol = 2 tol, rtol = 0.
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

    @njit(cache=CACHE_CLOSURES)
    def handle_crossings(t_l, t_r, t_old, t_new, h, args, direction,
                         terminal, y_old, y_new, yd, Q, g_l, g_r, cand_t,
                         cand_e, counts, t_ev, y_ev):
        # Locate and record, in time order, the events that cross in the
        # sub-interval [t_l, t_r] of the accepted step from (t_old, y_old) to
        # (t_new, y_new), Q its dense output; g_l, g_r are the event values
        # at t_l, t_r.  Called only when some event crosses there.  Returns
        # (stopped, t_stop, event, overflow); when stopped, yd holds the
        # state at t_stop.
        capacity = t_ev.shape[1]
        n = y_old.shape[0]
        sgn = 1.0 if h > 0 else -1.0
        n_found = 0
        for e in range(n_ev):
            g_a = g_l[e]
            g_b = g_r[e]
            if not _is_crossing(g_a, g_b, direction[e]):
                continue
            if g_b == 0.0:
                root = t_r
            else:
                root = locate_root(e, t_l, t_r, g_a, g_b, t_old, h, args,
                                   y_old, Q, yd)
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
                _copy(y_new, yd)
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

    @njit(cache=CACHE_CLOSURES, inline="always")
    def run(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, screen, ws, store,
            store_q, ts, ys_out, Qs):
        # The driver of integrate (store=False), integrate_dense and
        # integrate_flat (store=True: ts, ys_out and, if store_q, Qs are the
        # trajectory, grown by doubling; without store_q, Qs is a placeholder
        # and is not written).  screen: events are screened at the midpoint
        # first (see SCREEN_MARGIN).  Returns (status, t, nfev, n_steps, ts,
        # ys_out, Qs, m).
        #
        # The step and its controller are written out here rather than
        # called: an array passed to, or sliced in, a jitted function with
        # loops has its reference count changed with atomic instructions on
        # entry and exit, and for the ~10 arrays of a step that cost about as
        # much as the six RHS evaluations (measured).  Arrays bound once,
        # before the loop, cost nothing per step.  Likewise the RHS writes
        # each stage into f_new, which is copied into K, rather than into a
        # row view K[s].
        K = ws.K
        y = ws.y
        y_new = ws.y_new
        f = ws.f
        f_new = ws.f_new
        ys = ws.scratch
        err = ws.error
        yd = ws.y_dense
        Q = ws.Q
        g_l = ws.g_left
        g_r = ws.g_right
        g_m = ws.g_mid
        info_f = ws.info_f
        _check_inputs(y0, atol, direction, terminal, int(n_sub), int(n_ev), K, y, Q,
                      ws.ev_count, ws.t_ev, ws.y_ev)
        n = y0.shape[0]
        t = float(t0)
        m = 0
        if store:
            ts[0] = t
            for i in range(n):
                ys_out[0, i] = y0[i]
        info_f[INFO_H_LAST] = 0.0
        info_f[INFO_T_OLD] = t
        code, h_abs, nfev = start(t, t_bound, y0, args, rtol, atol,
                                  first_step, max_step, y, f, ys, f_new,
                                  g_l, ws.ev_count)
        if code != 0 or t == t_bound:
            _finish(info_f, ws.info_i, code, t, nfev, 0, 0, h_abs, -1)
            return code, t, nfev, 0, ts, ys_out, Qs, m
        sgn = 1.0 if t_bound > t else -1.0
        n_steps = 0
        n_rejected = 0
        event = -1
        overflow = False
        status = SUCCESS
        while True:
            if n_steps >= max_steps:
                status = MAX_STEPS_REACHED
                break

            # One accepted step: scipy's RungeKutta._step_impl and rk_step.
            min_step_bound = MIN_STEP_BOUND * abs(t) + MIN_STEP_FLOOR
            min_step = math.nan   # computed when |h| comes near it
            if h_abs > max_step:
                h_abs = max_step
            elif h_abs < min_step_bound:
                min_step = _min_step(t, sgn)
                if h_abs < min_step:
                    h_abs = min_step
            step_rejected = False
            n_nonfinite = 0
            while True:
                if h_abs < min_step_bound:
                    if min_step != min_step:
                        min_step = _min_step(t, sgn)
                    if h_abs < min_step:
                        # Cut down to nothing by NaN/inf rather than by the
                        # error norm: say so.
                        code = STEP_UNDERFLOW if n_nonfinite == 0 else (
                            NON_FINITE)
                        break
                h = h_abs * sgn
                t_new = t + h
                if sgn * (t_new - t_bound) > 0:
                    t_new = t_bound
                h = t_new - t
                h_abs = abs(h)
                # Stage s = 1..5 at y + (K[:s].T @ A[s, :s]) * h, then
                # y_new = y + h * (K[:6].T @ B) and f_new = f(t + h, y_new).
                for i in range(n):
                    K[0, i] = f[i]
                for s in range(1, 6):
                    for i in range(n):
                        acc = 0.0
                        for j in range(s):
                            acc += K[j, i] * A[s, j]
                        ys[i] = y[i] + acc * h
                    rhs(t + C[s] * h, ys, f_new, args)
                    for i in range(n):
                        K[s, i] = f_new[i]
                for i in range(n):
                    acc = 0.0
                    for j in range(6):
                        acc += K[j, i] * B[j]
                    y_new[i] = y[i] + h * acc
                rhs(t + h, y_new, f_new, args)
                nfev += 6
                # Error h * K.T @ E, RMS norm relative to atol + rtol *
                # max(|y|, |y_new|); a NaN or inf makes the norm NaN.
                acc_norm = 0.0
                for i in range(n):
                    K[6, i] = f_new[i]
                    e = 0.0
                    for j in range(_N_STAGES_FSAL):
                        e += K[j, i] * E[j]
                    e *= h
                    err[i] = e
                    scale = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
                    acc_norm += (e / scale) ** 2
                    if not (math.isfinite(y_new[i])
                            and math.isfinite(f_new[i])):
                        acc_norm = math.nan
                error = math.sqrt(acc_norm) / math.sqrt(n)
                if error == error:
                    accepted, h_abs = _controller(error, h_abs,
                                                  step_rejected)
                    if accepted:
                        code = 0
                        break
                    n_nonfinite = 0
                else:
                    n_nonfinite += 1
                    if n_nonfinite > NONFINITE_MAX_RETRIES:
                        code = NON_FINITE
                        break
                    h_abs *= MIN_FACTOR
                step_rejected = True
                n_rejected += 1
            if code != 0:
                status = code
                break
            n_steps += 1
            info_f[INFO_H_LAST] = h
            info_f[INFO_T_OLD] = t

            if store and m == ts.shape[0] - 1:
                ts, ys_out, Qs = _grow(ts, ys_out, Qs, store_q)
            # Events: sample them at n_sub + 1 points of the step (the ends
            # reuse the neighbouring steps' values) and hand a sub-interval
            # to handle_crossings only if some event crosses in it.  With
            # screen, only the midpoint and the end are evaluated first, and
            # the n_sub + 1 points only if those values do not rule out a
            # crossing.  Q is computed only when needed.
            have_q = False
            stopped = False
            t_stop = t_new
            sample = n_ev > 0
            if sample and screen:
                _dense_midpoint(K, y, h, yd)
                eval_all(t + 0.5 * h, yd, args, g_m, 0)
                eval_all(t_new, y_new, args, g_r, 0)
                sample = False
                for e in range(n_ev):
                    if not _screen_clear(g_l[e], g_m[e], g_r[e]):
                        sample = True
                if not sample:
                    for e in range(n_ev):
                        g_l[e] = g_r[e]
            if sample:
                t_l = t
                for j in range(1, n_sub + 1):
                    if j == n_sub:
                        t_r = t_new
                        eval_all(t_r, y_new, args, g_r, 0)
                    else:
                        if not have_q:
                            _dense_coefficients(K, Q)
                            have_q = True
                        t_r = t + (j / n_sub) * h
                        dense_eval(t_r, t, h, y, Q, yd)
                        eval_all(t_r, yd, args, g_r, 0)
                    crossing = False
                    for e in range(n_ev):
                        if _is_crossing(g_l[e], g_r[e], direction[e]):
                            crossing = True
                    if crossing:
                        if not have_q:
                            _dense_coefficients(K, Q)
                            have_q = True
                        stopped, t_stop, event, ovf = handle_crossings(
                            t_l, t_r, t, t_new, h, args, direction, terminal,
                            y, y_new, yd, Q, g_l, g_r, ws.cand_t, ws.cand_e,
                            ws.ev_count, ws.t_ev, ws.y_ev)
                        overflow = overflow or ovf
                        if stopped:
                            break
                    for e in range(n_ev):
                        g_l[e] = g_r[e]
                    t_l = t_r
            if store_q and not have_q:
                _dense_coefficients(K, Q)
            if stopped:
                if store:
                    if store_q:
                        _store_truncated_segment(t, h, t_stop, Q, Qs[m])
                    ts[m + 1] = t_stop
                    for i in range(n):
                        ys_out[m + 1, i] = yd[i]
                    m += 1
                for i in range(n):
                    y[i] = yd[i]
                t = t_stop
                status = TERMINATED
                break
            if store:
                ts[m + 1] = t_new
                for i in range(n):
                    ys_out[m + 1, i] = y_new[i]
                if store_q:
                    for i in range(n):
                        for k in range(4):
                            Qs[m, i, k] = Q[i, k]
                m += 1
            for i in range(n):
                y[i] = y_new[i]
                f[i] = f_new[i]
            t = t_new
            if sgn * (t - t_bound) >= 0:
                status = SUCCESS
                break
        if overflow and status >= 0:
            status = EVENT_OVERFLOW
        _finish(info_f, ws.info_i, status, t, nfev, n_steps, n_rejected,
                h_abs, event)
        return status, t, nfev, n_steps, ts, ys_out, Qs, m

    @njit(cache=CACHE_CLOSURES)
    def integrate(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
                  max_steps, direction, terminal, n_sub, ws):
        # ws.info_f, ws.K and ws.y_ev stand in for the unused trajectory
        # arrays (same types), so integrate allocates nothing.
        status, t, nfev, n_steps, _, _, _, _ = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, False, ws, False, False,
            ws.info_f, ws.K, ws.y_ev)
        return status, t, nfev, n_steps

    @njit(cache=CACHE_CLOSURES)
    def integrate_dense(t0, t_bound, y0, args, rtol, atol, first_step,
                        max_step, max_steps, direction, terminal, n_sub, ws):
        n = y0.shape[0]
        cap = DENSE_INITIAL_CAPACITY
        status, t, nfev, n_steps, ts, ys, Qs, m = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, False, ws, True, True,
            np.empty(cap + 1), np.empty((cap + 1, n)), np.empty((cap, n, 4)))
        return status, t, nfev, n_steps, ts[:m + 1], ys[:m + 1], Qs[:m]

    @njit(cache=CACHE_CLOSURES)
    def integrate_flat(t0, t_bound, y0, args, rtol, first_step, max_step,
                       max_steps, n_sub, screen, dense, fbuf, ibuf,
                       ev_capacity):
        n = y0.shape[0]
        if not _all_finite(y0):
            # Before fun sees it; the only NON_FINITE with nfev == 0.
            return NON_FINITE, t0, 0, 0, 0, 0, True, np.empty(0)
        ws, atol, direction, terminal = flat_views(fbuf, ibuf, n, n_ev,
                                                   ev_capacity)
        cap = DENSE_INITIAL_CAPACITY
        if dense:
            Qs0 = np.empty((cap, n, 4))
        else:
            Qs0 = ws.y_ev   # placeholder of the same type, not written
        status, t, nfev, n_steps, ts, ys, Qs, m = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, screen, ws, True, dense,
            np.empty(cap + 1), np.empty((cap + 1, n)), Qs0)
        ok, total, out = _pack(t0, t_bound, status, t, ts, ys, Qs, m, dense,
                               ws.y, ws.ev_count, ws.t_ev, ws.y_ev,
                               ws.info_i[INFO_EVENT])
        return status, t, nfev, n_steps, m, total, ok, out

    # The entry points called from Python are cached on disk when fun and the
    # events are module-level @njit(cache=True) functions (_closure_cache).
    key = _closure_cache.solver_key(fun, events, inplace, __file__)
    if key is not None:
        _closure_cache.enable((workspace, integrate, integrate_dense,
                               integrate_flat), key)
    return Solver(workspace, integrate, integrate_dense, dense_eval,
                  integrate_flat)
