"""scipy-compatible ``solve_ivp`` on the compiled Dormand–Prince kernels.

Validation, the result object and the dense-output callable live here, in
Python; the integration itself is one call of ``integrate_dense`` from
:func:`granflow_fast.integrate.make_solver`.
"""

import math
import numbers
import warnings

import numpy as np
from numba.core.errors import NumbaError, TypingError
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


def _as_float(value, name):
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a real number, got {value!r}"
                         ) from exc
    return out


def _validate_events(events):
    # scipy's prepare_events: terminal is False/None/0 (not terminal), True
    # (stop at the first occurrence) or a positive integer count.
    if events is None:
        return (), np.zeros(0), np.zeros(0, dtype=np.int64)
    if callable(events):
        events = (events,)
    events = tuple(events)
    direction = np.zeros(len(events))
    terminal = np.zeros(len(events), dtype=np.int64)
    for i, event in enumerate(events):
        if not isinstance(event, CPUDispatcher):
            raise TypeError(
                "each event must be a numba.njit function "
                f"ev(t, y, *args) -> float; event {i} is {event!r}")
        term = getattr(event, "terminal", None)
        try:
            count = int(term) if term is not None else 0
            valid = term is None or (count == term and count >= 0)
        except (TypeError, ValueError):
            valid = False
        if not valid:
            raise ValueError("The `terminal` attribute of each event must be "
                             "a boolean or positive integer.")
        terminal[i] = count
        direction[i] = _as_float(getattr(event, "direction", 0), "direction")
    return events, direction, terminal


def _compile_error(what, exc):
    first = str(exc).strip().splitlines()
    detail = first[0] if first else type(exc).__name__
    return TypeError(
        f"{what} could not be compiled by numba for these arguments "
        f"(t: float, y: float64 array of shape (n,), *args): {detail}")


def solve_ivp(fun, t_span, y0, method="RK45", *, args=(), rtol=1e-3,
              atol=1e-6, events=None, dense_output=False, first_step=None,
              max_step=np.inf, max_steps=100_000, n_sub=8):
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
        Event functions are sampled at ``n_sub + 1`` points of each step.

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
        Invalid ``t_span``, ``y0``, tolerances, steps or event attributes.

    Notes
    -----
    Events are sampled at ``n_sub + 1`` points of every step on the dense
    output, so two roots within one step are both found unless they are
    closer than about ``h / n_sub`` (scipy compares only the step ends and
    misses both).  An event function that is exactly 0 at ``t0`` is not
    reported there.  See :func:`granflow_fast.integrate.make_solver`.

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
    if method != "RK45":
        raise ValueError(f"`method` must be 'RK45' (the only method "
                         f"implemented), got {method!r}")
    if not isinstance(fun, CPUDispatcher):
        raise TypeError("fun must be a numba.njit function fun(t, y, *args) "
                        f"returning dy/dt; got {type(fun).__name__}")

    try:
        t_pair = tuple(t_span)
    except TypeError as exc:
        raise ValueError("`t_span` must be a pair (t0, t1)") from exc
    if len(t_pair) != 2:
        raise ValueError(f"`t_span` must be a pair (t0, t1), got {t_span!r}")
    t0 = _as_float(t_pair[0], "t_span[0]")
    t1 = _as_float(t_pair[1], "t_span[1]")
    if not (math.isfinite(t0) and math.isfinite(t1)):
        raise ValueError(f"`t_span` must be finite, got {t_span!r}")

    y0 = np.asarray(y0)
    if np.iscomplexobj(y0):
        raise ValueError("`y0` must be real: complex states are not "
                         "supported")
    if y0.ndim != 1:
        raise ValueError(f"`y0` must be 1-D, got shape {y0.shape}")
    if y0.size == 0:
        raise ValueError("`y0` must have at least one component")
    try:
        y0 = np.ascontiguousarray(y0, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("`y0` must be an array of real numbers") from exc
    if not np.all(np.isfinite(y0)):
        raise ValueError("`y0` must be finite (no NaN or inf)")
    n = y0.size

    rtol = _as_float(rtol, "rtol")
    if not (math.isfinite(rtol) and rtol > 0):
        raise ValueError(f"`rtol` must be positive and finite, got {rtol}")
    if rtol < RTOL_FLOOR:
        warnings.warn("At least one element of `rtol` is too small. "
                      f"Setting `rtol = np.maximum(rtol, {RTOL_FLOOR})`.",
                      stacklevel=2)
        rtol = RTOL_FLOOR
    try:
        atol_arr = np.asarray(atol, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError("`atol` must be a number or an array of shape "
                         "(n,)") from exc
    if atol_arr.ndim == 0:
        atol_arr = np.full(n, float(atol_arr))
    elif atol_arr.shape != (n,):
        raise ValueError(f"`atol` has wrong shape {atol_arr.shape}: expected "
                         f"a scalar or shape ({n},)")
    if not (np.all(np.isfinite(atol_arr)) and np.all(atol_arr > 0)):
        raise ValueError("`atol` must be positive and finite")
    atol_arr = np.ascontiguousarray(atol_arr)

    if first_step is None:
        first = 0.0
    else:
        first = _as_float(first_step, "first_step")
        if not (first > 0 and math.isfinite(first)):
            raise ValueError("`first_step` must be positive.")
        if first > abs(t1 - t0):
            raise ValueError("`first_step` exceeds bounds.")
    max_step = _as_float(max_step, "max_step")
    if not max_step > 0:   # also rejects NaN
        raise ValueError("`max_step` must be positive.")
    if (isinstance(max_steps, bool) or not isinstance(max_steps,
                                                      numbers.Integral)
            or max_steps < 1):
        raise ValueError(f"`max_steps` must be an integer >= 1, got "
                         f"{max_steps!r}")
    if (isinstance(n_sub, bool) or not isinstance(n_sub, numbers.Integral)
            or n_sub < 1):
        raise ValueError(f"`n_sub` must be an integer >= 1, got {n_sub!r}")
    try:
        args = tuple(args)
    except TypeError as exc:
        raise TypeError("Supplied 'args' cannot be unpacked. Please supply "
                        f"`args` as a tuple (e.g. `args=({args},)`)") from exc

    has_events = events is not None
    events, direction, terminal = _validate_events(events)

    if t0 == t1:
        return _result(np.array([t0]), y0[None, :], np.zeros((0, n, 4)),
                       [np.zeros(0) for _ in events],
                       [np.zeros((0, n)) for _ in events], has_events,
                       dense_output, 0, 0, SUCCESS)

    # Compile fun (and the events) on their own first: an error then names
    # the culprit, and the result's shape can be checked.
    # (numba raises TypingError, or a plain TypeError for a wrong number of
    # arguments.)
    try:
        value = fun(t0, y0.copy(), *args)
    except (NumbaError, TypeError) as exc:
        raise _compile_error("fun", exc) from exc
    if np.shape(value) != (n,):
        raise ValueError(f"fun must return an array of shape ({n},) like y0; "
                         f"it returned shape {np.shape(value)}")
    for i, event in enumerate(events):
        try:
            g = event(t0, y0.copy(), *args)
        except (NumbaError, TypeError) as exc:
            raise _compile_error(f"event {i}", exc) from exc
        if np.ndim(g) != 0 or np.iscomplexobj(g):
            raise ValueError(f"event {i} must return a real scalar, got "
                             f"{g!r}")

    solver = _solver_for(fun, events)
    capacity = EVENT_CAPACITY
    while True:
        ws = _dopri._allocate_workspace(n, len(events), capacity)
        try:
            code, t_final, nfev, n_steps, ts, ys, Qs = solver.integrate_dense(
                t0, t1, y0, args, rtol, atol_arr, first, max_step,
                int(max_steps), direction, terminal, int(n_sub), ws)
        except TypingError as exc:
            raise _compile_error("fun or an event", exc) from exc
        if code != EVENT_OVERFLOW:
            break
        capacity = int(ws.ev_count.max())

    counts = np.minimum(ws.ev_count, capacity)
    t_events = [ws.t_ev[e, :counts[e]].copy() for e in range(len(events))]
    y_events = [ws.y_ev[e, :counts[e]].copy() for e in range(len(events))]
    _check_invariants(code, t0, t1, t_final, ts, ys, ws, t_events)
    return _result(ts.copy(), ys.copy(), Qs.copy(), t_events, y_events,
                   has_events, dense_output, nfev, n_steps, code)


def _check_invariants(code, t0, t1, t_final, ts, ys, ws, t_events):
    # What the kernel promises; a failure here is a bug in the kernel.
    d = np.diff(ts) * np.sign(t1 - t0)
    ok = ts[0] == t0 and ts[-1] == t_final and np.all(d > 0)
    ok = ok and np.array_equal(ys[-1], ws.y)
    if code == SUCCESS:
        ok = ok and t_final == t1
    elif code == TERMINATED:
        e = ws.info_i[_dopri.INFO_EVENT]
        ok = ok and e >= 0 and t_events[e].size > 0 \
            and t_events[e][-1] == t_final
    if not ok:
        raise RuntimeError("granflow_fast.integrate: internal error, the "
                           "kernel returned an inconsistent trajectory")


def _result(ts, ys, Qs, t_events, y_events, has_events, dense_output, nfev,
            n_steps, code):
    return OdeResult(
        t=ts, y=np.ascontiguousarray(ys.T),
        sol=OdeSolution(ts, ys, Qs) if dense_output else None,
        t_events=t_events if has_events else None,
        y_events=y_events if has_events else None,
        nfev=int(nfev), njev=0, nlu=0,
        status=int(code) if code >= 0 else -1,
        message=MESSAGES[code], success=bool(code >= 0),
        code=int(code), n_steps=int(n_steps))
