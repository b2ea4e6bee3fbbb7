"""scipy-compatible ``solve_ivp`` on the compiled Dormand–Prince kernels.

Validation lives in ``_options.py``, the result objects in ``_solution.py``;
the integration itself is one call of a compiled ``integrate_flat``:

* for a ``fun`` (and events) that compile to the signature the kernels call,
  the kernel of :mod:`._generic`, compiled once for every ``fun`` (per
  calling convention and types of ``args``) and cached on disk, which calls
  ``fun`` by address: a new ``fun`` costs only its own compilation;
* otherwise (numba's internals are not the expected ones, or an event
  does not compile to a float result) the kernels that :func:`make_solver`
  compiles around ``fun``.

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

import re
import warnings

import numpy as np
from numba import typeof
from numba.core.errors import NumbaError

from . import _generic
from . import _options as O
from . import _workspace as W
from ._solution import OdeResult, OdeSolution, segments
from ._dense import eval_segments
from ._solver import RHS_SHAPE_ERROR, make_solver
from ._status import EVENT_OVERFLOW, MESSAGES, NON_FINITE, SUCCESS

RTOL_FLOOR = O.RTOL_FLOOR
# Initial number of occurrences recorded per event.  If an event occurs more
# often, the (deterministic) integration is repeated with the exact capacity
# the first run counted, so the user never sees EVENT_OVERFLOW.
EVENT_CAPACITY = 64
#: scipy's message for a non-finite y0.
Y0_NOT_FINITE = "All components of the initial state `y0` must be finite."

# make_solver per (fun, events, inplace): the kernels compiled around fun,
# for the funs the generic kernels cannot call.
_SOLVERS = {}
# (fun, events, inplace, numba types of args) -> (kernel dispatcher, addrs):
# the kernel chosen for them, with addrs the addresses of fun and the events
# (generic kernel) or None (make_solver's).
_KERNELS = {}
# Per (fun, events, n, EVENT_CAPACITY): a free list of _Slots.  Allocating a
# workspace from Python costs ~10 us (two buffers and their 19 views built in
# numba and boxed), more than the rest of a short solve, so the workspaces
# are reused.  A call pops a slot and puts it back when it has copied its
# results out; a call made meanwhile (from a callback, or another thread)
# finds the list empty and allocates its own, so nested or concurrent calls
# never share one.  The list holds at most as many slots as there were calls
# in progress at once.
_POOLS = {}
_FLOAT64 = np.dtype(np.float64)
_NDARRAY = np.ndarray
_STRIDES_1D = (8,)
_ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*m")
_NO_SIGMA = np.empty(0)


def _solver_for(fun, events, inplace=False):
    key = (fun, events, inplace)
    solver = _SOLVERS.get(key)
    if solver is None:
        solver = make_solver(fun, events, inplace=inplace)
        _SOLVERS[key] = solver
    return solver


class _Slot:
    """A flat workspace (two buffers) and views of its settings, owned by one
    call at a time.  ``prep`` is the :class:`_options.Prepared` whose
    tolerances and event settings the buffers hold (the caller writes them
    only when it has another one)."""

    __slots__ = ("fbuf", "ibuf", "rtol", "atol", "direction", "terminal",
                 "ev_count", "prep")

    def __init__(self, n, n_events, capacity):
        n_float, n_int = W.flat_sizes(n, n_events, capacity)
        self.fbuf = np.zeros(n_float)
        self.ibuf = np.zeros(n_int, dtype=np.int64)
        ws, self.rtol, self.atol, self.direction, self.terminal = (
            W.flat_views(self.fbuf, self.ibuf, n, n_events, capacity))
        self.ev_count = ws.ev_count
        self.prep = None

    def set_settings(self, prep):
        """Copy the tolerances and event settings of ``prep`` in."""
        for tol, value, arr in ((self.rtol, prep.rtol_value, prep.rtol_arr),
                                (self.atol, prep.atol_value, prep.atol_arr)):
            if arr is not None:
                tol[:] = arr
            else:
                tol.fill(value)
        for e in range(len(prep.direction)):
            self.direction[e] = prep.direction[e]
            self.terminal[e] = prep.terminal[e]
        self.prep = prep


def _compile_error(what, exc):
    # numba highlights nested errors with ANSI codes; _diagnose re-raises
    # the one from the kernel's compilation (numba caches failed compiles).
    first = _ANSI_ESCAPE.sub("", str(exc)).strip().splitlines()
    detail = first[0] if first else type(exc).__name__
    return TypeError(
        f"{what} could not be compiled by numba for these arguments "
        f"(t: float, y: float64 array of shape (n,), *args): {detail}")


def solve_ivp(fun, t_span, y0, method="RK45", t_eval=None,
              dense_output=False, events=None, vectorized=False, args=None,
              *, rtol=1e-3, atol=1e-6, first_step=None, max_step=np.inf,
              max_steps=100_000, n_sub=8, inplace=False):
    """Solve an initial value problem with a compiled Dormand–Prince 5(4).

    A drop-in subset of ``scipy.integrate.solve_ivp(method="RK45")`` for
    ``@njit`` right-hand sides: same step sequence, dense output and result
    fields, no Python call per step, and events located on a finer grid.

    .. math::

        \\frac{dy}{dt} = f(t, y), \\qquad y(t_0) = y_0

    Parameters
    ----------
    fun : numba.core.registry.CPUDispatcher
        ``@njit`` function ``fun(t, y, *args)`` returning dy/dt, shape (n,);
        with ``inplace=True``, ``fun(t, y, dydt, *args)`` writing dy/dt into
        ``dydt`` (as numba ODE libraries do; no allocation per call).
    t_span : 2-sequence of float
        ``(t0, t1)``; ``t1 < t0`` integrates backward.  ``t1`` may be
        ``±inf``: then a terminal event (or ``max_steps``) ends the solve.
    y0 : array_like, shape (n,)
        Real, finite initial state.
    method : {"RK45"}, optional
        Only scipy's default method is implemented.
    t_eval : array_like, optional
        Times at which to store the solution, sorted in the direction of
        integration and within ``t_span``; default: the accepted steps.
        Evaluated on the dense output, as scipy does.
    dense_output : bool, optional
        Return a continuous solution ``sol``.
    events : njit function or sequence of them, optional
        ``ev(t, y, *args) -> float``; zeros are located.  The attributes
        ``terminal`` (bool, or a positive count k: stop at the k-th
        occurrence) and ``direction`` (0, or the sign of the slope at the
        crossings that count) are read as scipy reads them.
    vectorized : False, optional
        scipy's option; only ``False`` is supported.
    args : tuple, optional
        Extra arguments of ``fun`` and of the events; not a tuple: unpacked,
        and scipy's TypeError if it cannot be.
    rtol : float or array_like, shape (n,), optional
        Relative tolerance(s), >= 0; values below ``100 * eps`` are raised
        to it with a warning, as scipy does.
    atol : float or array_like, shape (n,), optional
        Absolute tolerance(s), >= 0 (0 is allowed, as in scipy: then the
        error of a component is relative to it alone).
    first_step : float, optional
        Initial step size; default: chosen as scipy chooses it.
    max_step : float, optional
        Largest step size.
    max_steps : int, optional
        Give up (``code == -2``) after this many accepted steps.
    n_sub : int, optional
        Event functions are sampled at ``n_sub + 1`` points of every step.
    inplace : bool, optional
        The calling convention of ``fun`` (see ``fun``).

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
        for these arguments; ``args`` cannot be unpacked.
    ValueError
        Invalid ``t_span``, ``y0``, ``t_eval``, tolerances, steps or event
        attributes; ``fun`` returns an array whose shape is not ``(n,)``.
    Exception
        Whatever ``fun`` or an event raises (numba supports ``raise`` in
        njit code) propagates, with its message: a solve in which ``fun``
        raised never returns a result.

    Notes
    -----
    Every accepted step is sampled at ``n_sub + 1`` points on the dense
    output, so two roots within one step are both found unless they are
    closer together than the sampling (scipy compares only the step ends
    and misses both).  What can still be missed: an even number of roots
    within one sub-interval of length ``h / n_sub`` (none is reported) or an
    odd number (one is reported), and a root where the event touches 0
    without changing sign (tangential), unless a sample falls on it.  An
    event function that is exactly 0 at ``t0`` is not reported there.  See
    :mod:`granflow_fast.integrate._events`.

    The first call for a given ``fun`` compiles ``fun`` (inside a small
    adapter that writes its result into the kernel's array, for either
    convention) and the events for ``(t: float64, y: float64[::1], *args)``
    (events returning a float).  The integrator itself is compiled once for
    every ``fun``, per numba types of ``args``, and cached on disk, so a new
    ``fun`` costs only its own compilation.  If that kernel cannot be used
    (numba's internals are not the expected ones, or an event does not
    compile to a float result), kernels are compiled around ``fun``
    (:func:`granflow_fast.integrate.make_solver`, seconds; cached on disk if
    ``fun`` and every event are module-level ``@njit(cache=True)``
    functions).  Later calls reuse the kernels and a workspace per
    ``(fun, events, len(y0))``.  A call made while another is running (from
    ``fun`` or an event through ``numba.objmode``, or from another thread)
    gets a workspace of its own.  The validated settings of the last call are
    kept and reused by a call whose settings compare equal, if ``rtol`` and
    ``atol`` are floats and ``events`` is ``None`` or one njit function; the
    events' ``terminal`` and ``direction`` are read on every call.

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
    # The settings that a loop of calls usually keeps are validated once and
    # reused while they compare equal to the last call's (see
    # _options.settings_key); t_span, y0, t_eval and args are checked on
    # every call, on a fast path for the common types.  (The Python side is
    # half of a short solve: every test here costs 30-100 ns.)
    global _LAST
    key = O.settings_key(fun, rtol, atol, events, first_step, max_step,
                         max_steps, n_sub, dense_output, method, inplace)
    prep = _LAST
    if key is not None:
        try:
            hit = key == prep.key
        except Exception:   # an argument whose == is not a bool
            hit = False
        if not hit:
            prep = _LAST = O.prepare(fun, method, rtol, atol, events,
                                     first_step, max_step, max_steps, n_sub,
                                     dense_output, inplace, key)
    else:
        prep = O.prepare(fun, method, rtol, atol, events, first_step,
                         max_step, max_steps, n_sub, dense_output, inplace,
                         None)
    if prep.warn:
        warnings.warn("At least one element of `rtol` is too small. "
                      f"Setting `rtol = np.maximum(rtol, {RTOL_FLOOR})`.",
                      stacklevel=2)
    if vectorized is not False:
        raise ValueError("`vectorized` is not supported (only False)")

    if type(t_span) is tuple and len(t_span) == 2:
        t0, t1 = t_span
        if type(t0) is not float or type(t1) is not float:
            t0, t1 = O.as_span(t_span)
    else:
        t0, t1 = O.as_span(t_span)
    O.check_span(t0, t1, t_span)
    if prep.first > abs(t1 - t0):
        raise ValueError("`first_step` exceeds bounds.")
    # What np.ascontiguousarray(y0, dtype=float64) would return unchanged.
    # Finiteness is checked by the kernel (before fun is called).
    # (Strides (8,): 1-D and contiguous.)
    if not (type(y0) is _NDARRAY and y0.dtype is _FLOAT64
            and y0.strides == _STRIDES_1D and len(y0)):
        y0 = O.as_state(y0)
    n = len(y0)
    for name, arr in (("rtol", prep.rtol_arr), ("atol", prep.atol_arr)):
        if arr is not None and arr.shape != (n,):
            raise ValueError(f"`{name}` has wrong shape {arr.shape}: "
                             f"expected a scalar or shape ({n},)")
    if type(args) is not tuple:
        args = O.as_args(args)
    dense = prep.dense
    if t_eval is not None:
        t_eval = O.as_t_eval(t_eval, t0, t1)
    if t0 == t1:
        return _no_integration(prep, t0, y0, t_eval)
    code, t_final, nfev, n_steps, m, total, counts, capacity, out = _run(
        prep, t0, t1, y0, args, dense or t_eval is not None)
    if nfev == 0 and code == NON_FINITE:
        raise ValueError(Y0_NOT_FINITE)
    return _result(prep, code, nfev, n_steps, m, total, counts, capacity, n,
                   out, t_eval)


# The last Prepared with a key (None at first: `key == None.key` raises, a
# miss).
_LAST = None


def _run(prep, t0, t1, y0, args, dense):
    # One kernel call (two if an event overflowed its records).  Returns
    # (code, t_final, nfev, n_steps, m, total, counts, capacity, out).
    n = len(y0)
    n_events = prep.n_events
    capacity = EVENT_CAPACITY
    pool_n = prep.pool_n   # (n, pool) of the last n seen with these settings
    if pool_n[0] == n:
        free = pool_n[1]
    else:
        key = (prep.fun, prep.events, n, capacity)
        free = _POOLS.get(key)
        if free is None:
            free = _POOLS[key] = []
        prep.pool_n = (n, free)
    slot = free.pop() if free else _Slot(n, n_events, capacity)
    try:
        if slot.prep is not prep:
            slot.set_settings(prep)
        run = slot
        # The kernel for these argument types: the compiled entry point if
        # the last call with these settings had args of the same
        # (value-free) types, else chosen by _kernel_for and called through
        # its dispatcher, which types every argument (~0.07 us each).
        args_types = (type(args[0]),) if len(args) == 1 else tuple(
            map(type, args))
        entry_types, kernel, addrs = prep.entry   # one tuple: read atomically
        if args_types != entry_types or (int in args_types
                                         and not _ints_fit(args)):
            kernel, addrs = _kernel_for(prep, t0, y0, args)
            entry = None
        else:
            entry = kernel
        kargs = args if addrs is None else (addrs, args)
        while True:
            call = (t0, t1, y0, kargs, prep.first, prep.max_step,
                    prep.max_steps, prep.n_sub, dense, run.fbuf, run.ibuf,
                    capacity)
            try:
                code, t_final, nfev, n_steps, m, total, ok, out = kernel(
                    *call)
            except (NumbaError, TypeError, ValueError) as exc:
                _diagnose(exc, prep, t0, y0, args)
                raise
            if entry is None and prep.key is not None:
                _remember_entry(prep, kernel, addrs, args_types, call)
            if code != EVENT_OVERFLOW:
                break
            # Rerun (deterministic) with room for every occurrence; this
            # workspace is not pooled, to keep only small ones alive.
            capacity = int(run.ev_count.max())
            run = _Slot(n, n_events, capacity)
            run.set_settings(prep)
        counts = run.ev_count.tolist() if n_events > 1 else None
    finally:
        free.append(slot)
    if not ok:
        raise RuntimeError("granflow_fast.integrate: internal error, the "
                           "kernel returned an inconsistent trajectory")
    return code, t_final, nfev, n_steps, m, total, counts, capacity, out


def _kernel_for(prep, t0, y0, args):
    # (kernel dispatcher, addrs) for these args: the generic kernel if fun
    # and the events compile to its signature, else make_solver's.
    fun, events, inplace = prep.fun, prep.events, prep.inplace
    try:
        arg_types = tuple(typeof(a) for a in args)
    except (ValueError, TypeError) as exc:   # numba cannot type an argument
        raise TypeError(f"an element of args has no numba type: {exc}"
                        ) from exc
    key = (fun, events, inplace, arg_types)
    found = _KERNELS.get(key)
    if found is None:
        addrs = _generic.addresses(fun, events, arg_types, inplace)
        if addrs is not None:
            kernel = _generic.flat_inplace
        else:
            kernel = _solver_for(fun, events, inplace).integrate_flat
        found = _KERNELS[key] = (kernel, addrs)
    return found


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


def _remember_entry(prep, dispatcher, addrs, args_types, call_args):
    # After a dispatcher call, keep the compiled entry point it used, for
    # calls whose args have the same types: skipping the dispatcher's typing
    # saves ~0.3 us of a ~8 us short solve (measured).  Only when the numba
    # type of every argument follows from the Python types that solve_ivp
    # checks on its fast path (t0, t1 float; y0 a C-contiguous float64 1-D
    # array, which the kernel only reads, so its writeable and aligned flags
    # do not matter; the rest are settings of prep and our own buffers;
    # addrs, for the generic kernel, is ours and fixed per args types).
    user_args = call_args[3] if addrs is None else call_args[3][1]
    if not (all(t in _VALUE_FREE_TYPES for t in args_types)
            and _ints_fit(user_args)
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
        prep.entry = (args_types, entry, addrs)


def _no_integration(prep, t0, y0, t_eval):
    # t0 == t1: scipy returns y0 at t0 (and at the t_eval points, all t0).
    if not np.all(np.isfinite(y0)):
        raise ValueError(Y0_NOT_FINITE)
    n = len(y0)
    t = np.array([t0]) if t_eval is None else t_eval.copy()
    y = np.repeat(y0[:, None], len(t), axis=1)
    sol = OdeSolution(np.array([t0]), y0[None, :].copy(),
                      np.zeros((0, n, 4))) if prep.dense else None
    empty = [np.zeros(0) for _ in prep.events]
    return _make_result(t, y, sol, empty, [np.zeros(0) for _ in prep.events],
                        prep.has_events, 0, 0, SUCCESS)


def _result(prep, code, nfev, n_steps, m, total, counts, capacity, n, out,
            t_eval):
    # Slice the kernel's one output array into scipy's result.
    # out = [t (m+1) | y (m+1, n) | event times (total) | event states
    # (total, n) | dense coefficients (m, n, 4)], see _driver._pack.  y is
    # returned as scipy returns it, the transpose of a C-ordered (m+1, n).
    m1 = m + 1
    o = m1 * (n + 1)
    t = out[:m1]
    y = out[m1:o].reshape(m1, n).T
    n_events = prep.n_events
    if n_events == 1:
        t_events = [out[o:o + total]]
        y_events = [out[o + total:o + total * (n + 1)].reshape(total, n)
                    if total else np.zeros(0)]
    elif n_events:
        # Event e's records are rows start:stop of both blocks.
        t_events, y_events, start = [], [], 0
        states = out[o + total:o + total * (n + 1)].reshape(total, n)
        for count in counts:
            stop = start + min(count, capacity)
            t_events.append(out[o + start:o + stop])
            y_events.append(states[start:stop] if stop > start
                            else np.zeros(0))
            start = stop
    elif prep.has_events:
        t_events, y_events = [], []
    else:
        t_events = y_events = None
    sol = None
    if prep.dense or t_eval is not None:
        # Copies for the interpolant, independent of t and y.
        Qs = out[o + total * (n + 1):].reshape(m, n, 4)
        ts, ys = t.copy(), y.T.copy()
        if prep.dense:
            sol = OdeSolution(ts, ys, Qs.copy())
        if t_eval is not None:
            t, y = _at_t_eval(ts, ys, Qs, t_eval)
    # _make_result, written out (a call costs ~0.1 us of a ~10 us solve).
    return OdeResult(t=t, y=y, sol=sol, t_events=t_events, y_events=y_events,
                     nfev=nfev, njev=0, nlu=0,
                     status=code if code >= 0 else -1,
                     message=MESSAGES[code], success=code >= 0, code=code,
                     n_steps=n_steps)


def _at_t_eval(ts, ys, Qs, t_eval):
    # The points of t_eval up to where the solve ended, on the dense output
    # of the step each lies in (at a step end, the step that ends there), as
    # scipy evaluates them.
    t_end = ts[-1]
    if ts[-1] >= ts[0]:
        keep = t_eval[:np.searchsorted(t_eval, t_end, side="right")]
    else:
        keep = t_eval[:len(t_eval) - np.searchsorted(t_eval[::-1], t_end,
                                                     side="left")]
    keep = np.ascontiguousarray(keep)
    y = np.empty((len(keep), ys.shape[1]))
    if len(ts) > 1 and len(keep):
        eval_segments(ts, ys, Qs, segments(ts, keep), keep, _NO_SIGMA, y)
    elif len(keep):
        y[:] = ys[0]
    return keep, y.T


def _diagnose(exc, prep, t0, y0, args):
    # The kernel raised exc.  fun and the events are not probed before every
    # call (that cost ~2 us per call): here, after a failure, each is called
    # on its own at (t0, y0), as the first thing a solve does, so that the
    # error names the culprit and the shapes.  Raises that error, or returns
    # (the caller re-raises exc) if exc is the user's own exception or fun
    # went wrong only later in the solve.
    # (numba raises TypingError, or a plain TypeError for a wrong number of
    # arguments.)
    shape_error = isinstance(exc, ValueError)
    if shape_error and str(exc) != RHS_SHAPE_ERROR:
        return
    n = y0.size
    fun = prep.fun
    try:
        if prep.inplace:
            value = np.zeros(n)
            fun(t0, y0.copy(), value, *args)
        else:
            value = fun(t0, y0.copy(), *args)
    except (NumbaError, TypeError) as exc2:
        raise _compile_error("fun", exc2) from exc2
    if np.shape(value) != (n,):
        raise ValueError(f"fun must return an array of shape ({n},) like y0; "
                         f"it returned shape {np.shape(value)}") from exc
    if shape_error:
        return
    for i, event in enumerate(prep.events):
        try:
            g = event(t0, y0.copy(), *args)
        except (NumbaError, TypeError) as exc2:
            raise _compile_error(f"event {i}", exc2) from exc2
        if np.ndim(g) != 0 or np.iscomplexobj(g):
            raise ValueError(f"event {i} must return a real scalar, got "
                             f"{g!r}") from exc
    if isinstance(exc, NumbaError):
        raise _compile_error("fun or an event", exc) from exc


def _make_result(t, y, sol, t_events, y_events, has_events, nfev, n_steps,
                 code):
    return OdeResult(
        t=t, y=y, sol=sol,
        t_events=t_events if has_events else None,
        y_events=y_events if has_events else None,
        nfev=int(nfev), njev=0, nlu=0,
        status=int(code) if code >= 0 else -1,
        message=MESSAGES[code], success=bool(code >= 0),
        code=int(code), n_steps=int(n_steps))
