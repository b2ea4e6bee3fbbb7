"""Calling the cached built-in kernels from other compiled loops without re-compiling them.

Why this exists (numba 0.68, measured on this package): a jitted function that calls
another dispatcher *links* the callee's code and re-optimises all of it when it is
finalised.  A ``prange`` loop over ``physics.matching.builtin_solve_rough`` therefore
took 150 s to compile, although the callee itself was already cached; the loops of
:mod:`granflow_fast.physics.sweep` and :mod:`granflow_fast.physics.phasemap` would
each pay that again, on every fresh install.

Instead, the loops receive the address of the callee's compiled code as an ``int64``
argument and call it through :func:`make_caller`.  The address is a run-time argument,
so the loops stay cacheable, and they compile in about a second.

No error hides.  The call goes through numba's first-class function type, to the
callee in numba's own calling convention (:mod:`granflow_fast._numerics.first_class`),
inside a ``try``: if the callee raises, or the address is 0, the call returns the
*failed result* of its declared type instead, every integer of it
:data:`CALLEE_RAISED`, every float NaN, every array empty (and None for None), so that
the caller's status check fails.  (numba does not propagate an exception out of a
``prange`` loop: it would be lost, measured; through the C wrapper, which this module
called before, it came back as a zero-filled result with status OK.)

Safety: the caller is compiled against an explicit, declared signature (``argtypes``,
``restype``).  :meth:`NativeFunction.address` checks, in every process and before every
use, that the callee's compiled signature is still exactly that one; a kernel whose
return tuple changed raises ``RuntimeError`` instead of being called with the wrong ABI.
Ownership follows numba's conventions: arguments are borrowed, the returned tuple (with
any arrays in it) is a new reference that the caller releases.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

from .._numerics import first_class

#: Every integer of the failed result of a native call whose callee raised (or whose
#: address was 0): the callers read it as a kernel status, which is then not OK.
CALLEE_RAISED = -40


def _failed_builder(restype):
    # An njit function returning the failed result of type restype.
    if isinstance(restype, types.BaseTuple):
        rest = _empty_tuple
        for t in reversed(restype.types):
            rest = _prepend(_failed_builder(t), rest)
        return rest
    if isinstance(restype, types.Integer):
        return _integer_failed
    if isinstance(restype, types.Float):
        return _float_failed
    if isinstance(restype, types.Boolean):
        return _false
    if isinstance(restype, types.NoneType):
        return _none
    if isinstance(restype, types.Array) and restype.layout == "C":
        return _empty_array(restype.ndim, np.dtype(str(restype.dtype)))
    raise TypeError(f"native call: no failed result for {restype}")


@njit(inline="always")
def _empty_tuple():
    return ()


@njit(inline="always")
def _integer_failed():
    return CALLEE_RAISED


@njit(inline="always")
def _float_failed():
    return math.nan


@njit(inline="always")
def _false():
    return False


@njit(inline="always")
def _none():
    return None


def _prepend(first, rest):
    @njit(inline="always")
    def failed():
        return (first(),) + rest()
    return failed


def _empty_array(ndim, dtype):
    shape = (0,) * ndim

    @njit(inline="always")
    def failed():
        return np.empty(shape, dtype)
    return failed


def make_caller(argtypes, restype):
    """``call(address, args)`` for kernels of signature ``restype(*argtypes)``.

    Parameters
    ----------
    argtypes : tuple of numba types
    restype : numba type

    Returns
    -------
    njit function
        To be used in jitted code as ``call(addr, (a0, a1, ...))`` with ``addr`` an int64
        from :meth:`NativeFunction.address`; the argument tuple must have exactly the
        declared types.  Returns the callee's result, or the failed result (see the
        module docstring) if the callee raised or ``addr`` is 0.
    """
    function_at = first_class.jit_address_intrinsic(argtypes, restype)
    failed = _failed_builder(restype)

    @njit
    def call(addr, args):
        if addr == 0:
            return failed()
        callee = function_at(addr, args)
        try:
            return callee(*args)
        except Exception:   # noqa: BLE001 - the failed result says so
            return failed()

    return call


class NativeFunction:
    """A cached dispatcher at one declared signature, callable by address from jitted loops.

    Parameters
    ----------
    dispatcher : numba Dispatcher
    argtypes : tuple of numba types
    restype : numba type
        The declared return type; checked against the compiled one.
    """

    def __init__(self, dispatcher, argtypes, restype):
        self.dispatcher = dispatcher
        self.argtypes = tuple(argtypes)
        self.restype = restype
        self.call = make_caller(self.argtypes, restype)
        self._addr = None

    def address(self):
        """The callee's address in numba's calling convention (compiles or loads the
        callee on first use); checked: the compiled signature is the declared one and
        the address is not 0."""
        if self._addr is None:
            d = self.dispatcher
            d.compile(self.argtypes)
            cres = d.overloads[self.argtypes]
            got = cres.signature.return_type
            if got != self.restype:
                raise RuntimeError(
                    f"{d.__qualname__} now returns {got}, but the compiled loops that call it "
                    f"were built for {self.restype}: update the declaration in "
                    "granflow_fast.physics (the callers must be rebuilt)")
            _, addr = first_class.addresses_of(d, self.restype(*self.argtypes))
            if not addr > 0:
                raise RuntimeError(f"{d.__qualname__}: no compiled code at its address")
            self._addr = int(addr)
        return self._addr


@intrinsic
def fetch_add(typingctx, arr, idx, val):
    """Atomic ``old = arr[idx]; arr[idx] += val; return old`` on an int64 array.

    Used as a shared work counter, so that threads take the next point when they are free
    (dynamic scheduling: the cost of a point varies a hundredfold across a sweep).
    """
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        raise TypingError("fetch_add needs an int64 array")
    sig = types.int64(arr, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")

    return sig, codegen
