"""The integrator compiled once, calling any ``fun`` as a first-class function.

:func:`make_solver` compiles the whole integrator around each ``fun`` (about
10 s with a cold cache).  ``solve_ivp`` instead calls a ``fun`` it has not
seen through this module: the kernels here are compiled (and cached on disk)
once per calling convention and per types of ``args``, and take ``fun`` and
the events as the addresses of their compiled code, in an int64 array, called
through numba's first-class function type (see
:mod:`granflow_fast._numerics.first_class`, which also says what depends on
numba's internals).  A new ``fun`` then costs only its own compilation, and
an exception it raises propagates to ``solve_ivp``'s caller.

If the installed numba lacks what this path needs (``AVAILABLE`` False), or a
``fun`` does not compile to the signature here, ``solve_ivp`` falls back to
:func:`make_solver` (slower start, same results).
"""

import numpy as np
from numba import njit, types

from .._numerics import first_class
from . import _closure_cache
from ._driver import build_kernels
from ._solver import RHS_SHAPE_ERROR

#: Type of ``y`` and ``dydt`` as the kernels pass them.
STATE = types.Array(types.float64, 1, "C")


def rhs_signature(arg_types, inplace):
    """The numba signature a ``fun`` is compiled for and called with."""
    if inplace:
        return types.none(types.float64, STATE, STATE, *arg_types)
    return STATE(types.float64, STATE, *arg_types)


def event_signature(arg_types):
    """The numba signature of an event function."""
    return types.float64(types.float64, STATE, *arg_types)


#: Whether this path works with the installed numba.
AVAILABLE = first_class.AVAILABLE

_inplace_fun = first_class.addresses_intrinsic(
    lambda a: rhs_signature(a, True))
_returning_fun = first_class.addresses_intrinsic(
    lambda a: rhs_signature(a, False))
_event_fun = first_class.addresses_intrinsic(event_signature)

# args of the kernels here: (addrs, user_args), addrs an int64 array of shape
# (1 + n_events, 2): row 0 fun's (c_addr, jit_addr), row 1 + e event e's.


@njit(inline="always")
def _rhs_inplace(t, y, out, args):
    addrs, user_args = args
    fun = _inplace_fun(addrs[0, 0], addrs[0, 1], user_args)
    fun(t, y, out, *user_args)


@njit(inline="always")
def _rhs_returning(t, y, out, args):
    addrs, user_args = args
    fun = _returning_fun(addrs[0, 0], addrs[0, 1], user_args)
    value = fun(t, y, *user_args)
    if value.shape[0] != out.shape[0]:
        raise ValueError(RHS_SHAPE_ERROR)
    for i in range(out.shape[0]):
        out[i] = value[i]


@njit(inline="always")
def _count_events(args):
    return args[0].shape[0] - 1


@njit(inline="always")
def _eval_one(e, t, y, args):
    addrs, user_args = args
    ev = _event_fun(addrs[1 + e, 0], addrs[1 + e, 1], user_args)
    return ev(t, y, *user_args)


@njit(inline="always")
def _eval_all(t, y, args, out, k):
    for e in range(_count_events(args)):
        out[e] = _eval_one(e, t, y, args)

_INPLACE = build_kernels(_rhs_inplace, _eval_all, _eval_one, _count_events)
_RETURNING = build_kernels(_rhs_returning, _eval_all, _eval_one,
                           _count_events)
_flat_inplace = _INPLACE.integrate_flat
_flat_returning = _RETURNING.integrate_flat


@njit
def flat_inplace(t0, t_bound, y0, args, first_step, max_step, max_steps,
                 n_sub, dense, fbuf, ibuf, ev_capacity):
    """``integrate_flat`` (see :func:`make_solver`) for an in-place ``fun``
    given by address: ``args = (addrs, user_args)``."""
    return _flat_inplace(t0, t_bound, y0, args, first_step, max_step,
                         max_steps, n_sub, dense, fbuf, ibuf, ev_capacity)


@njit
def flat_returning(t0, t_bound, y0, args, first_step, max_step, max_steps,
                   n_sub, dense, fbuf, ibuf, ev_capacity):
    """As :func:`flat_inplace`, for a ``fun`` with scipy's signature."""
    return _flat_returning(t0, t_bound, y0, args, first_step, max_step,
                           max_steps, n_sub, dense, fbuf, ibuf, ev_capacity)


# numba's cache for these two would be invalidated by edits of this file only;
# the key of _closure_cache has the stamps of every file of the integrator.
_KEY = _closure_cache.own_key("generic", __file__)
if _KEY is not None:
    _closure_cache.enable((flat_inplace, flat_returning), _KEY)


def addresses(fun, events, arg_types, inplace):
    """The ``addrs`` array for ``fun`` and ``events`` at these argument types.

    Compiles ``fun`` and each event for the signature the kernels call them
    with (or loads them from numba's cache).  Returns None if this path
    cannot be used: numba's internals are not the expected ones, or a
    function does not compile to that signature (e.g. ``fun`` returns a
    tuple, an event returns an array); the caller then uses
    :func:`make_solver`, which accepts those.  The compiled code lives as
    long as the dispatchers: the caller keeps them.
    """
    if not AVAILABLE:
        return None
    sigs = [rhs_signature(arg_types, inplace)]
    sigs += [event_signature(arg_types)] * len(events)
    addrs = np.zeros((1 + len(events), 2), dtype=np.int64)
    try:
        for row, (disp, sig) in enumerate(zip((fun,) + tuple(events), sigs)):
            c_addr, jit_addr = first_class.addresses_of(disp, sig)
            if not (c_addr > 0 and jit_addr > 0):
                return None
            addrs[row] = c_addr, jit_addr
    except Exception:   # a typing error, or numba's internals changed
        return None
    return addrs
