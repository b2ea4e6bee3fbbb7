"""scipy-compatible ``solve_ivp`` on the compiled Dormand–Prince kernels.

Validation, the result object and the dense-output callable live here, in
Python; the integration itself is one call of ``integrate_flat`` from
:func:`granflow_fast.integrate.make_solver`.

The fixed cost of a call matters (a short solve is a few microseconds of
compiled work), so the Python side avoids numpy calls on tiny arrays:
scalars are checked in Python by type and range, arrays in the kernel or in
small cached ``@njit`` helpers, workspaces (two flat buffers each, cheap to
pass to numba) are reused from a pool (see ``_POOLS``), the kernel is called
through its compiled entry point when the types of ``args`` allow it (see
``_remember_entry``), it returns the whole result in one array that is sliced
here, and ``fun`` and the events are called on their own only to explain a
failure (``_diagnose``).
"""

import math
import numbers
import re
import warnings

import numpy as np
from numba import njit, typeof
from numba.core.errors import NumbaError
from numba.core.registry import CPUDispatcher

from . import _dopri
from ._dopri import (EVENT_OVERFLOW, MAX_STEPS_REACHED, NON_FINITE,
                     STEP_UNDERFLOW, SUCCESS, TERMINATED, make_solver)

EPS = float(np.finfo(np.float64).eps)
# scipy's validate_tol: smaller rtol values are raised to this, with a warning.
RTOL_FLOOR = 100 * EPS
# Initial number of occurrences recorded per event.  If an event occurs more
# often, the (deterministic) integration is repeated with the exact capacity
# the first run counted, so the user never sees EVENT_OVERFLOW.
EVENT_CAPACITY = 64

#: Message for each status code (``OdeResult.code``).
MESSAGES = {
    SUCCESS: "The solver successfully reached the end of the integration "
             "interval.",
    TERMINATED: "A termination event occurred.",
    STEP_UNDERFLOW: "Required step size is less than spacing between "
                    "numbers.",
    MAX_STEPS_REACHED: "The maximum number of steps (max_steps) was taken "
                       "before the end of the integration interval.",
    NON_FINITE: "The derivative or the state became non-finite (NaN or "
                "inf).",
    EVENT_OVERFLOW: "An event occurred more often than the event record "
                    "capacity; counts are complete, records are not.",
}

# make_solver per (fun, events): repeated calls reuse the compiled kernels.
_SOLVERS = {}
# Per (fun, events, n, EVENT_CAPACITY): the solver and a free list of _Slots.
# Allocating a workspace from Python costs ~10 us (two buffers and their 19
# views built in numba and boxed), more than the rest of a short solve, so
# the workspaces are reused.  A call pops a slot and puts it back when it has
# copied its results out; a call made meanwhile (from a callback, or another
# thread) finds the list empty and allocates its own, so nested or concurrent
# calls never share one.  The list holds at most as many slots as there were
# calls in progress at once.
_POOLS = {}
_FLOAT64 = np.dtype(np.float64)
_NDARRAY = np.ndarray
_INF = math.inf
_STRIDES_1D = (8,)
Y0_NOT_FINITE = "`y0` must be finite (no NaN or inf)"
_ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*m")


class OdeResult(dict):
    """Result of :func:`solve_ivp`: a dict with attribute access, as scipy's.

    Attributes
    ----------
    t : ndarray, shape (n_points,)
        Accepted step points; after a terminal event the last point is the
        event.
    y : ndarray, shape (n, n_points)
        States at ``t``.
    sol : OdeSolution or None
        Continuous solution, if ``dense_output=True``.
    t_events : list of ndarray or None
        For each event, the times of its occurrences.
    y_events : list of ndarray or None
        For each event, the states there, shape (n_occurrences, n).
    nfev, njev, nlu : int
        Evaluations of ``fun``; Jacobian evaluations and LU decompositions
        (always 0).
    n_steps : int
        Accepted steps.
    status : int
        scipy's code: 0 reached the end, 1 terminal event, -1 failure.
    code : int
        The detailed status, a key of :data:`MESSAGES`.
    message : str
    success : bool
        ``status >= 0``.
    """

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    __setattr__ = dict.__setitem__
    __delattr__ = dict.__delitem__

    def __dir__(self):
        return list(self.keys())

    def __repr__(self):
        width = max(map(len, self)) + 1 if self else 0
        return "\n".join(f"{k.rjust(width)}: {v!r}" for k, v in self.items())


class OdeSolution:
    """Piecewise Shampine interpolant of a solution, scipy-style.

    Segment ``i`` covers ``ts[i] .. ts[i+1]`` with coefficients ``Qs[i]``:
    ``y(ts[i] + x h) = ys[i] + h * sum_j Qs[i][:, j] x**(j+1)``,
    ``h = ts[i+1] - ts[i]``.  At a breakpoint the segment with the lower index
    is used, and outside ``[t_min, t_max]`` the nearest segment is
    extrapolated, as in ``scipy.integrate.OdeSolution``.

    Parameters
    ----------
    ts : ndarray, shape (m + 1,)
    ys : ndarray, shape (m + 1, n)
    Qs : ndarray, shape (m, n, 4)
    """

    def __init__(self, ts, ys, Qs):
        self.ts = np.asarray(ts, dtype=float)
        self.ys = np.asarray(ys, dtype=float)
        self.Qs = np.asarray(Qs, dtype=float)
        self.n_segments = self.Qs.shape[0]
        self.ascending = self.ts[-1] >= self.ts[0]
        self.t_min = min(self.ts[0], self.ts[-1])
        self.t_max = max(self.ts[0], self.ts[-1])

    def __call__(self, t):
        """Evaluate the solution.

        Parameters
        ----------
        t : float or array_like, shape (k,)

        Returns
        -------
        y : ndarray, shape (n,) or (n, k)
        """
        t = np.asarray(t, dtype=float)
        scalar = t.ndim == 0
        tt = np.atleast_1d(t)
        if tt.ndim != 1:
            raise ValueError("t must be a scalar or 1-D")
        if self.n_segments == 0:
            y = np.repeat(self.ys[0][:, None], tt.size, axis=1)
            return y[:, 0] if scalar else y
        last = self.n_segments - 1
        if self.ascending:
            seg = np.searchsorted(self.ts, tt, side="left") - 1
            seg = np.clip(seg, 0, last)
        else:
            seg = np.searchsorted(self.ts[::-1], tt, side="right") - 1
            seg = last - np.clip(seg, 0, last)
        t_old = self.ts[seg]
        h = self.ts[seg + 1] - t_old
        x = ((tt - t_old) / h)[:, None]
        Q = self.Qs[seg]
        poly = Q[:, :, 0] + x * (Q[:, :, 1] + x * (Q[:, :, 2]
                                                   + x * Q[:, :, 3]))
        y = (self.ys[seg] + h[:, None] * (x * poly)).T
        return y[:, 0] if scalar else y


def _solver_for(fun, events):
    key = (fun, events)
    solver = _SOLVERS.get(key)
    if solver is None:
        solver = make_solver(fun, events, inplace=False)
        _SOLVERS[key] = solver
    return solver


class _Slot:
    """A flat workspace (two buffers) and views of its settings, owned by one
    call at a time.  ``prep`` is the :class:`_Prepared` whose ``atol``,
    ``direction`` and ``terminal`` the buffers hold (the caller writes them
    only when it has another one)."""

    __slots__ = ("fbuf", "ibuf", "atol", "direction", "terminal", "ev_count",
                 "prep")

    def __init__(self, n, n_events, capacity):
        n_float, n_int = _dopri.flat_sizes(n, n_events, capacity)
        self.fbuf = np.zeros(n_float)
        self.ibuf = np.zeros(n_int, dtype=np.int64)
        ws, self.atol, self.direction, self.terminal = _dopri.flat_views(
            self.fbuf, self.ibuf, n, n_events, capacity)
        self.ev_count = ws.ev_count
        self.prep = None

    def set_atol(self, value, array):
        """Fill ``atol`` with the float ``value``, or copy ``array``."""
        if array is not None:
            self.atol[:] = array
        else:
            self.atol.fill(value)

    def set_events(self, direction, terminal):
        """Copy the lists ``direction`` and ``terminal`` in."""
        for e in range(len(direction)):
            self.direction[e] = direction[e]
            self.terminal[e] = terminal[e]


@njit(cache=True)
def _all_positive_finite(x):
    for i in range(x.shape[0]):
        if not 0.0 < x[i] < math.inf:   # also False for NaN
            return False
    return True


def _as_float(value, name):
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a real number, got {value!r}"
                         ) from exc
    return out


def _as_count(value, name):
    # An integer that is not a bool (the general path of max_steps, n_sub).
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"`{name}` must be an integer >= 1, got {value!r}")
    return int(value)


def _as_span(t_span):
    # The general path of t_span: any pair of real numbers.
    try:
        t_pair = tuple(t_span)
    except TypeError as exc:
        raise ValueError("`t_span` must be a pair (t0, t1)") from exc
    if len(t_pair) != 2:
        raise ValueError(f"`t_span` must be a pair (t0, t1), got {t_span!r}")
    return (_as_float(t_pair[0], "t_span[0]"),
            _as_float(t_pair[1], "t_span[1]"))


def _as_atol(atol):
    # The general path of atol: (value, None) for a scalar, (nan, 1-D array)
    # otherwise; the caller checks the values, and the shape against len(y0).
    try:
        atol_arr = np.asarray(atol, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("`atol` must be a number or an array of shape "
                         "(n,)") from exc
    if atol_arr.ndim == 0:
        return float(atol_arr), None
    if atol_arr.ndim != 1:
        raise ValueError(f"`atol` has wrong shape {atol_arr.shape}: "
                         "expected a scalar or shape (n,)")
    return math.nan, np.ascontiguousarray(atol_arr)


def _terminal_count(term):
    # scipy's prepare_events: terminal is False/None/0 (not terminal), True
    # (stop at the first occurrence) or a positive integer count.
    if term is None or term is False:
        return 0
    if term is True:
        return 1
    try:
        count = int(term)
        valid = count == term and count >= 0
    except (TypeError, ValueError):
        valid = False
    if not valid:
        raise ValueError("The `terminal` attribute of each event must be a "
                         "boolean or positive integer.")
    return count


def _event_settings(event):
    # (direction, terminal count) of one event, read as scipy reads them.
    value = getattr(event, "direction", 0)
    return (value if type(value) is float else _as_float(value, "direction"),
            _terminal_count(getattr(event, "terminal", None)))


def _validate_events(events):
    # Returns (events, direction, terminal), the last two as lists (the
    # caller copies them into its slot's arrays).  One njit function, the
    # common case, skips the loop.
    if type(events) is CPUDispatcher:
        direction, count = _event_settings(events)
        return (events,), [direction], [count]
    events = (events,) if callable(events) else tuple(events)
    direction = []
    terminal = []
    for i, event in enumerate(events):
        if not isinstance(event, CPUDispatcher):
            raise TypeError(
                "each event must be a numba.njit function "
                f"ev(t, y, *args) -> float; event {i} is {event!r}")
        d, count = _event_settings(event)
        direction.append(d)
        terminal.append(count)
    return events, direction, terminal


def _compile_error(what, exc):
    # numba highlights nested errors with ANSI codes; _diagnose re-raises
    # the one from the kernel's compilation (numba caches failed compiles).
    first = _ANSI_ESCAPE.sub("", str(exc)).strip().splitlines()
    detail = first[0] if first else type(exc).__name__
    return TypeError(
        f"{what} could not be compiled by numba for these arguments "
        f"(t: float, y: float64 array of shape (n,), *args): {detail}")


def solve_ivp(fun, t_span, y0, method="RK45", *, args=(), rtol=1e-3,
              atol=1e-6, events=None, dense_output=False, first_step=None,
              max_step=np.inf, max_steps=100_000, n_sub=8,
              screen_events=True):
    """Solve an initial value problem with a compiled Dormand–Prince 5(4).

    A drop-in subset of ``scipy.integrate.solve_ivp(method="RK45")`` for
    ``@njit`` right-hand sides: same step sequence, dense output and result
    fields, no Python call per step, and events located on a finer grid.

    .. math::

        \\frac{dy}{dt} = f(t, y), \\qquad y(t_0) = y_0

    Parameters
    ----------
    fun : numba.core.registry.CPUDispatcher
        ``@njit`` function ``fun(t, y, *args)`` returning dy/dt, shape (n,).
    t_span : 2-sequence of float
        ``(t0, t1)``; ``t1 < t0`` integrates backward.
    y0 : array_like, shape (n,)
        Real, finite initial state.
    method : {"RK45"}, optional
        Only scipy's default method is implemented.
    args : tuple, optional
        Extra arguments of ``fun`` and of the events.
    rtol : float, optional
        Relative tolerance, > 0; values below ``100 * eps`` are raised to it
        with a warning, as scipy does.
    atol : float or array_like, shape (n,), optional
        Absolute tolerance(s), > 0.
    events : njit function or sequence of them, optional
        ``ev(t, y, *args) -> float``; zeros are located.  The attributes
        ``terminal`` (bool, or a positive count k: stop at the k-th
        occurrence) and ``direction`` (0, or the sign of the slope at the
        crossings that count) are read as scipy reads them.
    dense_output : bool, optional
        Return a continuous solution ``sol``.
    first_step : float, optional
        Initial step size; default: chosen as scipy chooses it.
    max_step : float, optional
        Largest step size.
    max_steps : int, optional
        Give up (``code == -2``) after this many accepted steps.
    n_sub : int, optional
        Event functions are sampled at ``n_sub + 1`` points of each step
        (of the steps that the screen does not clear, see Notes).
    screen_events : bool, optional
        Evaluate the events at the midpoint of each step first, and at the
        ``n_sub + 1`` points only if the values at the start, midpoint and
        end do not rule out a crossing.  ``False`` samples every step.

    Returns
    -------
    OdeResult
        Fields as scipy's (``t, y, sol, t_events, y_events, nfev, njev,
        nlu, status, message, success``) and ``code`` (the detailed status,
        see :data:`MESSAGES`) and ``n_steps``.

    Raises
    ------
    TypeError
        ``fun`` or an event is not an ``@njit`` function, or does not compile
        for these arguments.
    ValueError
        Invalid ``t_span``, ``y0``, tolerances, steps or event attributes;
        ``fun`` returns an array whose shape is not ``(n,)``.

    Notes
    -----
    Events are sampled at ``n_sub + 1`` points of a step on the dense
    output, so two roots within one step are both found unless they are
    closer than about ``h / n_sub`` (scipy compares only the step ends and
    misses both).  With ``screen_events`` (the default) a step is first
    screened: each event is evaluated at the midpoint (the end value is
    needed anyway), and the step is sampled at all ``n_sub + 1`` points only
    if, for some event, the three values include a zero, a sign change or
    NaN, or the smallest ``|g|`` is not larger than their spread (max - min
    plus ``|g0 - 2 g_mid + g1|``).  An event that is quadratic along a step
    comes no closer to 0 than its smallest sample minus 1/16 of that
    spread, so the screen clears only steps far from any root; it costs one
    event evaluation per step instead of ``n_sub - 1``.  An event function
    that is exactly 0 at ``t0`` is not reported there.  See
    :func:`granflow_fast.integrate.make_solver`.

    The first call for a given ``fun`` and events compiles the kernels (a
    few seconds); if ``fun`` and every event are module-level
    ``@njit(cache=True)`` functions, the compiled kernels are also cached on
    disk, and a later process loads them instead (see
    :mod:`granflow_fast.integrate._closure_cache`).  Later calls reuse them,
    and a workspace per
    ``(fun, events, len(y0))``.  A call made while another is running (from
    ``fun`` or an event through ``numba.objmode``, or from another thread)
    gets a workspace of its own.  The validated settings (all arguments but
    ``t_span``, ``y0`` and ``args``) of the last call are kept and reused by
    a call whose settings compare equal, if ``rtol`` and ``atol`` are floats
    and ``events`` is ``None`` or one njit function; the events'
    ``terminal`` and ``direction`` are read on every call.

    The step sequence is scipy's: same initial step, error norm and step
    controller.  Differences from scipy are at the level of floating-point
    summation order (scipy's sums go through BLAS), which the error estimate,
    a difference of nearly equal numbers, amplifies at tight tolerances.

    Examples
    --------
    >>> import numpy as np
    >>> from numba import njit
    >>> @njit
    ... def decay(t, y, k):
    ...     return -k * y
    >>> res = solve_ivp(decay, (0.0, 1.0), np.array([1.0]), args=(2.0,),
    ...                 rtol=1e-8, atol=1e-10)
    >>> bool(abs(res.y[0, -1] - np.exp(-2.0)) < 1e-7)
    True
    """
    # The settings that a loop of calls usually keeps (everything but t_span,
    # y0 and args) are validated once and reused while they compare equal to
    # the last call's (see _Prepared); t_span, y0 and args are checked on
    # every call, on a fast path for the common types.  (The Python side is
    # half of a short solve: every test here costs 30-100 ns.)
    global _LAST
    if (type(rtol) is float and type(atol) is float
            and (events is None or type(events) is CPUDispatcher)):
        key = (fun, rtol, atol, events, getattr(events, "direction", 0),
               getattr(events, "terminal", None), first_step, max_step,
               max_steps, type(max_steps), n_sub, type(n_sub), screen_events,
               dense_output, method)
        prep = _LAST
        try:
            hit = key == prep.key
        except Exception:   # an argument whose == is not a bool
            hit = False
        if not hit:
            prep = _LAST = _prepare(fun, method, rtol, atol, events,
                                    first_step, max_step, max_steps, n_sub,
                                    screen_events, dense_output, key)
    else:
        prep = _prepare(fun, method, rtol, atol, events, first_step,
                        max_step, max_steps, n_sub, screen_events,
                        dense_output, None)
    if prep.warn:
        warnings.warn("At least one element of `rtol` is too small. "
                      f"Setting `rtol = np.maximum(rtol, {RTOL_FLOOR})`.",
                      stacklevel=2)

    if type(t_span) is tuple and len(t_span) == 2:
        t0, t1 = t_span
        if type(t0) is not float or type(t1) is not float:
            t0, t1 = _as_span(t_span)
    else:
        t0, t1 = _as_span(t_span)
    if not (-_INF < t0 < _INF and -_INF < t1 < _INF):
        raise ValueError(f"`t_span` must be finite, got {t_span!r}")
    if prep.first > abs(t1 - t0):
        raise ValueError("`first_step` exceeds bounds.")

    # What np.ascontiguousarray(y0, dtype=float64) would return unchanged.
    # Finiteness is checked by the kernel (before fun is called).
    # (Strides (8,): 1-D and contiguous.)
    if not (type(y0) is _NDARRAY and y0.dtype is _FLOAT64
            and y0.strides == _STRIDES_1D and len(y0)):
        y0 = _as_state(y0)
    n = len(y0)
    atol_arr = prep.atol_arr
    if atol_arr is not None and atol_arr.shape != (n,):
        raise ValueError(f"`atol` has wrong shape {atol_arr.shape}: "
                         f"expected a scalar or shape ({n},)")
    if type(args) is not tuple:
        try:
            args = tuple(args)
        except TypeError as exc:
            raise TypeError("Supplied 'args' cannot be unpacked. Please "
                            "supply `args` as a tuple (e.g. "
                            f"`args=({args},)`)") from exc

    events = prep.events
    n_events = prep.n_events
    dense = prep.dense
    if t0 == t1:
        if not _dopri._all_finite(y0):
            raise ValueError(Y0_NOT_FINITE)
        t = np.array([t0])
        y = y0[:, None].copy()
        sol = OdeSolution(t.copy(), y.T.copy(), np.zeros((0, n, 4))) \
            if dense else None
        return _result(t, y, sol, [np.zeros(0) for _ in events],
                       [np.zeros((0, n)) for _ in events], prep.has_events,
                       0, 0, SUCCESS)

    capacity = EVENT_CAPACITY
    pool_n = prep.pool_n   # (n, pool) of the last n seen with these settings
    if pool_n[0] == n:
        pool = pool_n[1]
    else:
        key = (fun, events, n, capacity)
        pool = _POOLS.get(key)
        if pool is None:
            pool = _POOLS[key] = (_solver_for(fun, events), [])
        prep.pool_n = (n, pool)
    solver, free = pool
    slot = free.pop() if free else _Slot(n, n_events, capacity)
    try:
        if slot.prep is not prep:
            slot.set_atol(prep.atol_value, atol_arr)
            slot.set_events(prep.direction, prep.terminal)
            slot.prep = prep
        run = slot
        # The compiled entry point for these argument types, if the last
        # call with these settings had args of the same (value-free) types;
        # else the dispatcher, which types every argument (~0.07 us each).
        args_types = (type(args[0]),) if len(args) == 1 else tuple(
            map(type, args))
        entry_types, kernel = prep.entry   # one tuple: read atomically
        if args_types != entry_types or (int in args_types
                                         and not _ints_fit(args)):
            kernel = None
        while True:
            try:
                code, t_final, nfev, n_steps, m, total, ok, out = (
                    (kernel or solver.integrate_flat)(
                        t0, t1, y0, args, prep.rtol, prep.first,
                        prep.max_step, prep.max_steps, prep.n_sub,
                        prep.screen, dense, run.fbuf, run.ibuf, capacity))
            except (NumbaError, TypeError, ValueError) as exc:
                _diagnose(exc, fun, events, t0, y0, args)
                raise
            if kernel is None and prep.key is not None:
                _remember_entry(prep, solver.integrate_flat, args_types, (
                    t0, t1, y0, args, prep.rtol, prep.first, prep.max_step,
                    prep.max_steps, prep.n_sub, prep.screen, dense,
                    run.fbuf, run.ibuf, capacity))
                entry_types, kernel = prep.entry
                if args_types != entry_types:
                    kernel = None
            if code != EVENT_OVERFLOW:
                break
            # Rerun (deterministic) with room for every occurrence; this
            # workspace is not pooled, to keep only small ones alive.
            capacity = int(run.ev_count.max())
            run = _Slot(n, n_events, capacity)
            run.set_atol(prep.atol_value, atol_arr)
            run.set_events(prep.direction, prep.terminal)
        counts = run.ev_count.tolist() if n_events > 1 else None
    finally:
        free.append(slot)
    if not ok:
        raise RuntimeError("granflow_fast.integrate: internal error, the "
                           "kernel returned an inconsistent trajectory")
    if nfev == 0 and code == NON_FINITE:
        raise ValueError(Y0_NOT_FINITE)
    # out = [t (m+1) | y (m+1, n) | event times (total) | event states
    # (total, n) | dense coefficients (m, n, 4)], see _dopri._pack.  y is
    # returned as scipy returns it, the transpose of a C-ordered (m+1, n).
    m1 = m + 1
    o = m1 * (n + 1)
    t = out[:m1]
    y = out[m1:o].reshape(m1, n).T
    if n_events == 1:
        t_events = [out[o:o + total]]
        y_events = [out[o + total:o + total * (n + 1)].reshape(total, n)]
    elif n_events:
        # Event e's records are rows start:stop of both blocks.
        t_events, y_events, start = [], [], 0
        states = out[o + total:o + total * (n + 1)].reshape(total, n)
        for count in counts:
            stop = start + min(count, capacity)
            t_events.append(out[o + start:o + stop])
            y_events.append(states[start:stop])
            start = stop
    elif prep.has_events:
        t_events, y_events = [], []
    else:
        t_events = y_events = None
    if dense:
        # Copies for the interpolant, independent of t and y.
        Qs = out[o + total * (n + 1):].reshape(m, n, 4)
        sol = OdeSolution(t.copy(), y.T.copy(), Qs.copy())
    else:
        sol = None
    # _result, written out (a call costs ~0.1 us of a ~10 us solve).
    return OdeResult(t=t, y=y, sol=sol, t_events=t_events, y_events=y_events,
                     nfev=nfev, njev=0, nlu=0,
                     status=code if code >= 0 else -1,
                     message=MESSAGES[code], success=code >= 0, code=code,
                     n_steps=n_steps)


class _Prepared:
    """The validated settings of a call, other than ``t_span``, ``y0`` and
    ``args``.

    ``key`` holds the arguments they were made from, as passed (``None``:
    not to be reused).  :func:`solve_ivp` keeps the last one and reuses it
    while the next call's arguments compare equal to ``key``.  It is built
    only when ``rtol`` and ``atol`` are floats and ``events`` is ``None`` or
    one njit function (compared by identity, its ``direction`` and
    ``terminal`` included); for the values that validation accepts
    (numbers, bools, ``None``, strings), equal arguments give equal
    validated settings, except that ``True == 1``: the types of the two
    counts are in the key too, so ``max_steps=True`` is still refused.  An
    argument whose ``==`` does not give a bool makes the comparison a miss.
    ``pool_n`` is ``(n, pool)`` for the last ``len(y0)`` seen with these
    settings, replaced as one tuple.  ``entry`` is ``(types, entry_point)``:
    the compiled entry point of ``integrate_flat`` that the dispatcher chose
    for ``args`` whose element types are ``types`` (see
    :func:`_remember_entry`), also replaced as one tuple.
    """

    __slots__ = ("key", "rtol", "warn", "atol_value", "atol_arr", "first",
                 "max_step", "max_steps", "n_sub", "screen", "dense",
                 "events", "n_events", "has_events", "direction", "terminal",
                 "pool_n", "entry")


# The last _Prepared with a key (None at first: `key == None.key` raises, a
# miss).
_LAST = None


def _prepare(fun, method, rtol, atol, events, first_step, max_step,
             max_steps, n_sub, screen_events, dense_output, key):
    # Validates the settings; raises as solve_ivp documents.
    if method != "RK45":
        raise ValueError(f"`method` must be 'RK45' (the only method "
                         f"implemented), got {method!r}")
    if type(fun) is not CPUDispatcher and not isinstance(fun, CPUDispatcher):
        raise TypeError("fun must be a numba.njit function fun(t, y, *args) "
                        f"returning dy/dt; got {type(fun).__name__}")
    prep = _Prepared()
    prep.key = key
    if type(rtol) is not float:
        rtol = _as_float(rtol, "rtol")
    if not 0.0 < rtol < _INF:   # NaN fails
        raise ValueError(f"`rtol` must be positive and finite, got {rtol}")
    prep.warn = rtol < RTOL_FLOOR
    prep.rtol = RTOL_FLOOR if prep.warn else rtol
    # A scalar atol is kept as a float (a slot's array is filled with it);
    # an array atol is copied in, once checked (its shape, against len(y0),
    # on every call).
    if type(atol) is float:
        atol_value, atol_arr = atol, None
    else:
        atol_value, atol_arr = _as_atol(atol)
    if not (0.0 < atol_value < _INF if atol_arr is None
            else _all_positive_finite(atol_arr)):   # NaN fails both
        raise ValueError("`atol` must be positive and finite")
    prep.atol_value, prep.atol_arr = atol_value, atol_arr

    if first_step is None:
        prep.first = 0.0
    else:
        first = _as_float(first_step, "first_step")
        if not (first > 0 and math.isfinite(first)):
            raise ValueError("`first_step` must be positive.")
        prep.first = first
    if type(max_step) is not float:
        max_step = _as_float(max_step, "max_step")
    if not max_step > 0:   # also rejects NaN
        raise ValueError("`max_step` must be positive.")
    prep.max_step = max_step
    if type(max_steps) is not int:
        max_steps = _as_count(max_steps, "max_steps")
    if max_steps < 1:
        raise ValueError(f"`max_steps` must be an integer >= 1, got "
                         f"{max_steps!r}")
    prep.max_steps = max_steps
    if type(n_sub) is not int:
        n_sub = _as_count(n_sub, "n_sub")
    if n_sub < 1:
        raise ValueError(f"`n_sub` must be an integer >= 1, got {n_sub!r}")
    prep.n_sub = n_sub
    prep.screen = bool(screen_events)
    prep.dense = bool(dense_output)

    prep.has_events = events is not None
    if prep.has_events:
        prep.events, prep.direction, prep.terminal = _validate_events(events)
    else:
        prep.events, prep.direction, prep.terminal = (), [], []
    prep.n_events = len(prep.events)
    prep.pool_n = (0, None)
    prep.entry = (None, None)
    return prep


# Types of `args` elements whose numba type does not depend on the value
# (a Python int is int64 or uint64 by value: see _ints_fit).
_VALUE_FREE_TYPES = frozenset((float, bool, int, complex, np.float64,
                               np.float32, np.int64, np.int32, np.int16,
                               np.int8, np.uint64, np.uint32, np.uint16,
                               np.uint8, np.bool_, np.complex128))
_INT64_MIN = -2 ** 63
_INT64_END = 2 ** 63


def _ints_fit(args):
    # Every Python int of args is an int64 (numba types larger ones uint64).
    for a in args:
        if type(a) is int and not _INT64_MIN <= a < _INT64_END:
            return False
    return True


def _remember_entry(prep, dispatcher, args_types, call_args):
    # After a dispatcher call, keep the compiled entry point it used, for
    # calls whose args have the same types: skipping the dispatcher's typing
    # saves ~0.3 us of a ~8 us short solve (measured).  Only when the numba
    # type of every argument follows from the Python types that solve_ivp
    # checks on its fast path (t0, t1 float; y0 a C-contiguous float64 1-D
    # array, which the kernel only reads, so its writeable and aligned flags
    # do not matter; the rest are settings of prep and our own buffers).
    if not (all(t in _VALUE_FREE_TYPES for t in args_types)
            and _ints_fit(call_args[3])
            and type(call_args[0]) is float and type(call_args[1]) is float):
        return
    y0 = call_args[2]
    if not (type(y0) is _NDARRAY and y0.dtype is _FLOAT64
            and y0.strides == _STRIDES_1D):
        return
    try:
        sig = tuple(typeof(a) for a in call_args)
        compiled = dispatcher.overloads.get(sig)
    except Exception:   # numba internals changed: keep the dispatcher
        return
    entry = getattr(compiled, "entry_point", None)
    if entry is not None:
        prep.entry = (args_types, entry)


def _as_state(y0):
    # The general path for y0: any array_like, checked and converted.
    y0 = np.asarray(y0)
    if np.iscomplexobj(y0):
        raise ValueError("`y0` must be real: complex states are not "
                         "supported")
    if y0.ndim != 1:
        raise ValueError(f"`y0` must be 1-D, got shape {y0.shape}")
    if y0.size == 0:
        raise ValueError("`y0` must have at least one component")
    try:
        return np.ascontiguousarray(y0, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("`y0` must be an array of real numbers") from exc


def _diagnose(exc, fun, events, t0, y0, args):
    # The kernel raised exc.  fun and the events are not probed before every
    # call (that cost ~2 us per call): here, after a failure, each is called
    # on its own at (t0, y0), as the first thing a solve does, so that the
    # error names the culprit and the shapes.  Raises that error, or returns
    # (the caller re-raises exc) if exc is the user's own exception or fun
    # went wrong only later in the solve.
    # (numba raises TypingError, or a plain TypeError for a wrong number of
    # arguments.)
    shape_error = isinstance(exc, ValueError)
    if shape_error and str(exc) != _dopri.RHS_SHAPE_ERROR:
        return
    n = y0.size
    try:
        value = fun(t0, y0.copy(), *args)
    except (NumbaError, TypeError) as exc2:
        raise _compile_error("fun", exc2) from exc2
    if np.shape(value) != (n,):
        raise ValueError(f"fun must return an array of shape ({n},) like y0; "
                         f"it returned shape {np.shape(value)}") from exc
    if shape_error:
        return
    for i, event in enumerate(events):
        try:
            g = event(t0, y0.copy(), *args)
        except (NumbaError, TypeError) as exc2:
            raise _compile_error(f"event {i}", exc2) from exc2
        if np.ndim(g) != 0 or np.iscomplexobj(g):
            raise ValueError(f"event {i} must return a real scalar, got "
                             f"{g!r}") from exc
    if isinstance(exc, NumbaError):
        raise _compile_error("fun or an event", exc) from exc


def _result(t, y, sol, t_events, y_events, has_events, nfev, n_steps, code):
    return OdeResult(
        t=t, y=y, sol=sol,
        t_events=t_events if has_events else None,
        y_events=y_events if has_events else None,
        nfev=int(nfev), njev=0, nlu=0,
        status=int(code) if code >= 0 else -1,
        message=MESSAGES[code], success=bool(code >= 0),
        code=int(code), n_steps=int(n_steps))
