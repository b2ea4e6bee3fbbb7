"""The integrator compiled once, calling any ``fun`` as a first-class function.

:func:`make_solver` compiles the whole integrator around each ``fun`` (about
10 s with a cold cache).  ``solve_ivp`` instead calls a ``fun`` it has not
seen through this module: the kernel here is compiled (and cached on disk)
once per types of ``args``, for both calling conventions, and takes ``fun``
(in a small adapter, see :func:`addresses`) and the events as the addresses
of their compiled code, in an int64 array, called through numba's
first-class function type (see
:mod:`granflow_fast._numerics.first_class`, which also says what depends on
numba's internals).  A new ``fun`` then costs only its own compilation, and
an exception it raises propagates to ``solve_ivp``'s caller.

If the installed numba lacks what this path needs (``AVAILABLE`` False), or a
function does not compile to the signature here, ``solve_ivp`` falls back to
:func:`make_solver` (slower start, same results).
"""

import numpy as np
from numba import njit, types

from .._numerics import first_class
from . import _closure_cache, _solver
from ._driver import build_kernels
from ._solver import rhs_caller

#: Type of ``y`` and ``dydt`` as the kernels pass them.
STATE = types.Array(types.float64, 1, "C")


def rhs_signature(arg_types):
    """The numba signature of the adapter around ``fun`` that the kernel
    calls: ``adapter(t, y, dydt, args)``, ``args`` the tuple of ``fun``'s
    extra arguments."""
    return types.none(types.float64, STATE, STATE,
                      types.BaseTuple.from_types(tuple(arg_types)))


def event_signature(arg_types):
    """The numba signature of an event function."""
    return types.float64(types.float64, STATE, *arg_types)


#: Whether this path works with the installed numba.
AVAILABLE = first_class.AVAILABLE

_rhs_fun = first_class.addresses_intrinsic(
    lambda a: types.none(types.float64, STATE, STATE,
                         types.BaseTuple.from_types(a)))
_event_fun = first_class.addresses_intrinsic(event_signature)

# args of the kernels here: (addrs, user_args), addrs an int64 array of shape
# (1 + n_events, 2): row 0 fun's (c_addr, jit_addr), row 1 + e event e's.


@njit(inline="always")
def _rhs(t, y, out, args):
    addrs, user_args = args
    fun = _rhs_fun(addrs[0, 0], addrs[0, 1], user_args)
    fun(t, y, out, user_args)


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


_INPLACE = build_kernels(_rhs, _eval_all, _eval_one, _count_events)
_flat_inplace = _INPLACE.integrate_flat


@njit
def flat_inplace(t0, t_bound, y0, args, first_step, max_step, max_steps,
                 n_sub, dense, fbuf, ibuf, ev_capacity):
    """``integrate_flat`` (see :func:`make_solver`) for an in-place ``fun``
    given by address: ``args = (addrs, user_args)``."""
    return _flat_inplace(t0, t_bound, y0, args, first_step, max_step,
                         max_steps, n_sub, dense, fbuf, ibuf, ev_capacity)


# numba's cache for it would be invalidated by edits of this file only; the
# key of _closure_cache has the stamps of every file of the integrator.
_KEY = _closure_cache.own_key("generic", __file__)
if _KEY is not None:
    _closure_cache.enable((flat_inplace,), _KEY)

# fun is called through a small adapter compiled around it, which takes fun's
# extra arguments as one tuple (so that one kernel serves both conventions,
# and a fun with *args, too) and writes dy/dt in place: an array returned
# through a first-class call cost ~27 ns more per evaluation than the same
# fun called directly, and in the adapter numba compiles fun in.
_ADAPTERS = {}


def _adapter(fun, inplace):
    adapter = _ADAPTERS.get((fun, inplace))
    if adapter is None:
        adapter = _ADAPTERS[fun, inplace] = rhs_caller(fun, inplace,
                                                         inline="never")
        # (its code is rhs_caller's: _solver.py's stamp is in the key)
        key = _closure_cache.solver_key(fun, (), inplace, _solver.__file__)
        if key is not None:   # cached on disk with fun (cache=True funs)
            _closure_cache.enable((adapter,), key)
    return adapter


def addresses(fun, events, arg_types, inplace):
    """The ``addrs`` array for ``fun`` and ``events`` at these argument types.

    Compiles ``fun`` (in its adapter) and each event
    for the signature the kernel calls them with (or loads them from numba's
    cache).  Returns None if this path cannot be used: numba's internals are
    not the expected ones, or a function does not compile to that signature;
    the caller then uses :func:`make_solver`.  The compiled code lives as
    long as the dispatchers: the caller keeps them (the adapters are kept
    here).
    """
    if not AVAILABLE:
        return None
    sigs = [rhs_signature(arg_types)]
    sigs += [event_signature(arg_types)] * len(events)
    addrs = np.zeros((1 + len(events), 2), dtype=np.int64)
    try:
        fun = _adapter(fun, inplace)
        for row, (disp, sig) in enumerate(zip((fun,) + tuple(events), sigs)):
            c_addr, jit_addr = first_class.addresses_of(disp, sig)
            if not (c_addr > 0 and jit_addr > 0):
                return None
            addrs[row] = c_addr, jit_addr
    except Exception:   # a typing error, or numba's internals changed
        return None
    return addrs
