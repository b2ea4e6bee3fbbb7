"""Validation of :func:`solve_ivp`'s settings, as scipy validates them.

Everything but ``t_span``, ``y0``, ``t_eval`` and ``args`` is validated once
into a :class:`Prepared`, which ``solve_ivp`` reuses while a later call's
settings compare equal (see :func:`settings_key`).  Bad values raise
``ValueError`` (``TypeError`` for ``fun`` and the events, as scipy).
"""

import math
import numbers

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

EPS = float(np.finfo(np.float64).eps)
#: scipy's validate_tol: smaller rtol values are raised to this, with a
#: warning.
RTOL_FLOOR = 100 * EPS
_INF = math.inf


class Prepared:
    """The validated settings of a call, other than ``t_span``, ``y0``,
    ``t_eval`` and ``args``.

    ``key`` holds the arguments they were made from, as passed (``None``:
    not to be reused); see :func:`settings_key`.  ``rtol_value`` /
    ``atol_value`` are floats, or NaN when ``rtol_arr`` / ``atol_arr`` holds
    an array (checked against ``len(y0)`` on every call).  ``pool_n`` is
    ``(n, pool)`` for the last ``len(y0)`` seen with these settings, and
    ``entry`` is ``(types, kernel, addrs)``: the kernel (a compiled entry
    point or a dispatcher) chosen for ``args`` whose element types are
    ``types``, and the addresses of ``fun`` and the events it takes (None
    for a kernel compiled around ``fun``); both are replaced as one tuple,
    so a concurrent reader sees either the old or the new one.
    """

    __slots__ = ("key", "fun", "inplace", "rtol_value", "rtol_arr", "warn",
                 "atol_value", "atol_arr", "first", "max_step", "max_steps",
                 "n_sub", "dense", "events", "n_events", "has_events",
                 "direction", "terminal", "pool_n", "entry")


def settings_key(fun, rtol, atol, events, first_step, max_step, max_steps,
                 n_sub, dense_output, method, inplace):
    """The key under which a :class:`Prepared` is reused, or None.

    Built only when ``rtol`` and ``atol`` are floats and ``events`` is
    ``None`` or one njit function (compared by identity, its ``direction``
    and ``terminal`` included); for the values that validation accepts
    (numbers, bools, ``None``, strings), equal arguments give equal
    validated settings, except that ``True == 1``: the types of the two
    counts are in the key too, so ``max_steps=True`` is still refused.  An
    argument whose ``==`` does not give a bool makes the comparison a miss.
    """
    if (type(rtol) is float and type(atol) is float
            and (events is None or type(events) is CPUDispatcher)):
        return (fun, rtol, atol, events, getattr(events, "direction", 0),
                getattr(events, "terminal", None), first_step, max_step,
                max_steps, type(max_steps), n_sub, type(n_sub), dense_output,
                method, inplace, type(inplace))
    return None


@njit(cache=True)
def _all_nonnegative_finite(x):
    for i in range(x.shape[0]):
        if not 0.0 <= x[i] < math.inf:   # also False for NaN
            return False
    return True


def as_float(value, name):
    """``float(value)``, or ValueError naming the argument."""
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


def _as_tol(tol, name):
    # (value, None) for a scalar, (nan, 1-D array) otherwise; the caller
    # checks the values, and the shape against len(y0).
    try:
        arr = np.asarray(tol, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a number or an array of shape "
                         "(n,)") from exc
    if arr.ndim == 0:
        return float(arr), None
    if arr.ndim != 1:
        raise ValueError(f"`{name}` has wrong shape {arr.shape}: expected a "
                         "scalar or shape (n,)")
    return math.nan, np.ascontiguousarray(arr)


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


def event_settings(event):
    """``(direction, terminal count)`` of one event, read as scipy reads
    them."""
    value = getattr(event, "direction", 0)
    return (value if type(value) is float else as_float(value, "direction"),
            _terminal_count(getattr(event, "terminal", None)))


def validate_events(events):
    """``(events, direction, terminal)``: a tuple of njit functions and two
    lists (the caller copies them into its workspace).  One njit function,
    the common case, skips the loop."""
    if type(events) is CPUDispatcher:
        direction, count = event_settings(events)
        return (events,), [direction], [count]
    events = (events,) if callable(events) else tuple(events)
    direction = []
    terminal = []
    for i, event in enumerate(events):
        if not isinstance(event, CPUDispatcher):
            raise TypeError(
                "each event must be a numba.njit function "
                f"ev(t, y, *args) -> float; event {i} is {event!r}")
        d, count = event_settings(event)
        direction.append(d)
        terminal.append(count)
    return events, direction, terminal


def _tolerances(prep, rtol, atol):
    if type(rtol) is float:
        rtol_value, rtol_arr = rtol, None
    else:
        rtol_value, rtol_arr = _as_tol(rtol, "rtol")
    if rtol_arr is None:
        if not 0.0 <= rtol_value < _INF:   # NaN fails
            raise ValueError(f"`rtol` must be positive and finite, got "
                             f"{rtol_value}")
        prep.warn = rtol_value < RTOL_FLOOR
        rtol_value = max(rtol_value, RTOL_FLOOR)
    else:
        if not _all_nonnegative_finite(rtol_arr):
            raise ValueError("`rtol` must be positive and finite")
        prep.warn = bool(np.any(rtol_arr < RTOL_FLOOR))
        rtol_arr = np.maximum(rtol_arr, RTOL_FLOOR)
    prep.rtol_value, prep.rtol_arr = rtol_value, rtol_arr
    # atol >= 0, as scipy's validate_tol ("`atol` must be positive.").
    if type(atol) is float:
        atol_value, atol_arr = atol, None
    else:
        atol_value, atol_arr = _as_tol(atol, "atol")
    if not (0.0 <= atol_value < _INF if atol_arr is None
            else _all_nonnegative_finite(atol_arr)):   # NaN fails both
        raise ValueError("`atol` must be positive.")
    prep.atol_value, prep.atol_arr = atol_value, atol_arr


def prepare(fun, method, rtol, atol, events, first_step, max_step,
            max_steps, n_sub, dense_output, inplace, key):
    """Validate the settings; returns a :class:`Prepared` (raises as
    :func:`solve_ivp` documents)."""
    if method != "RK45":
        raise ValueError(f"`method` must be 'RK45' (the only method "
                         f"implemented), got {method!r}")
    if type(fun) is not CPUDispatcher and not isinstance(fun, CPUDispatcher):
        form = "fun(t, y, dydt, *args)" if inplace else (
            "fun(t, y, *args) returning dy/dt")
        raise TypeError(f"fun must be a numba.njit function {form}; got "
                        f"{type(fun).__name__}")
    prep = Prepared()
    prep.key = key
    prep.fun = fun
    if type(inplace) is not bool:
        raise ValueError(f"`inplace` must be a bool, got {inplace!r}")
    prep.inplace = inplace
    _tolerances(prep, rtol, atol)
    if first_step is None:
        prep.first = 0.0
    else:
        first = as_float(first_step, "first_step")
        if not (first > 0 and math.isfinite(first)):
            raise ValueError("`first_step` must be positive.")
        prep.first = first
    if type(max_step) is not float:
        max_step = as_float(max_step, "max_step")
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
    prep.dense = bool(dense_output)
    prep.has_events = events is not None
    if prep.has_events:
        prep.events, prep.direction, prep.terminal = validate_events(events)
    else:
        prep.events, prep.direction, prep.terminal = (), [], []
    prep.n_events = len(prep.events)
    prep.pool_n = (0, None)
    prep.entry = (None, None, None)
    return prep


def as_span(t_span):
    """The general path of ``t_span``: any pair of real numbers, ``t0``
    finite, ``t1`` possibly infinite (then a terminal event or
    ``max_steps`` ends the solve, as in scipy)."""
    try:
        t_pair = tuple(t_span)
    except TypeError as exc:
        raise ValueError("`t_span` must be a pair (t0, t1)") from exc
    if len(t_pair) != 2:
        raise ValueError(f"`t_span` must be a pair (t0, t1), got {t_span!r}")
    return (as_float(t_pair[0], "t_span[0]"),
            as_float(t_pair[1], "t_span[1]"))


def check_span(t0, t1, t_span):
    """ValueError unless ``t0`` is finite and ``t1`` is not NaN."""
    if not (-_INF < t0 < _INF and t1 == t1):
        raise ValueError(f"`t_span` must have a finite start and a non-NaN "
                         f"end, got {t_span!r}")


def as_state(y0):
    """The general path for ``y0``: any array_like, checked and converted."""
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


def as_args(args):
    """scipy's treatment of ``args``: None is no arguments; anything else
    must unpack, else scipy's TypeError."""
    if args is None:
        return ()
    try:
        return tuple(args)
    except TypeError as exc:
        raise TypeError("Supplied 'args' cannot be unpacked. Please supply "
                        f"`args` as a tuple (e.g. `args=({args},)`)") from exc


def as_t_eval(t_eval, t0, t1):
    """scipy's checks of ``t_eval``; returns a float64 1-D array."""
    t_eval = np.asarray(t_eval, dtype=np.float64)
    if t_eval.ndim != 1:
        raise ValueError("`t_eval` must be 1-dimensional.")
    if np.any(t_eval < min(t0, t1)) or np.any(t_eval > max(t0, t1)):
        raise ValueError("Values in `t_eval` are not within `t_span`.")
    d = np.diff(t_eval)
    if t1 > t0 and np.any(d <= 0) or t1 < t0 and np.any(d >= 0):
        raise ValueError("Values in `t_eval` are not properly sorted.")
    return t_eval
