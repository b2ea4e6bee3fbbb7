"""Calling compiled functions by address, through numba's first-class functions.

numba's first-class function type (``numba.types.FunctionType``, documented
under "First-class function types") is a structure of three addresses; a call
through it goes to ``jit_addr``, the function in numba's own calling
convention, so an exception raised in the callee comes back as an error
status that the caller propagates (or catches in a ``try``), as for a direct
call.  (Through the C wrapper, ``c_addr``, an exception is printed and a
zero-filled result returned: the error hides.)

A ``FunctionType`` argument unboxed from a jitted function costs ~185 us per
call (numba looks the addresses up in Python, measured), so the kernels of
this package take the addresses as integers and build the value with
:func:`function_value`.  Used by :mod:`granflow_fast.integrate._generic`
(``fun`` and the events of ``solve_ivp``) and
:mod:`granflow_fast.physics._native` (the physics kernels called from the
parallel sweeps).

What depends on numba's internals, checked at import (:data:`AVAILABLE`;
``tests/test_generic.py`` fails if it is False): the member names
``c_addr``, ``py_addr`` and ``jit_addr`` of ``FunctionType``'s data model,
set by name, and ``_get_wrapper_address`` / ``_get_jit_address`` of
``numba.experimental.function_type``, the functions numba's own unboxing
calls to get them.  The numba range these were checked with is pinned in
``pyproject.toml``.
"""

from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

try:
    from numba.core.datamodel import default_manager as _dmm
    from numba.experimental.function_type import (_get_jit_address,
                                                  _get_wrapper_address)
except ImportError:   # pragma: no cover - numba changed
    _get_jit_address = _get_wrapper_address = _dmm = None


def _model_ok():
    if _dmm is None:
        return False
    try:
        model = _dmm.lookup(types.FunctionType(types.float64(types.float64)))
        return {"c_addr", "py_addr", "jit_addr"} <= set(model._fields)
    except Exception:   # pragma: no cover - numba changed
        return False


#: Whether the installed numba has what this module relies on.
AVAILABLE = _model_ok()


def function_value(context, builder, ftype, c_addr, jit_addr):
    """LLVM code: the ``FunctionType`` value ``ftype`` of two int64
    addresses (``c_addr`` may be 0: calls go through ``jit_addr``)."""
    vp = context.get_value_type(types.voidptr)
    fn = cgutils.create_struct_proxy(ftype)(context, builder)
    fn.c_addr = builder.inttoptr(c_addr, vp)
    fn.py_addr = vp(None)
    fn.jit_addr = builder.inttoptr(jit_addr, vp)
    return fn._getvalue()


def addresses_intrinsic(make_signature):
    """An intrinsic ``f(c_addr, jit_addr, args)`` returning the
    ``FunctionType`` of signature ``make_signature(types of args)``."""

    @intrinsic
    def function(typingctx, c_addr, jit_addr, args):
        ftype = types.FunctionType(make_signature(tuple(args.types)))

        def codegen(context, builder, signature, llargs):
            return function_value(context, builder, ftype, llargs[0],
                                  llargs[1])

        return ftype(c_addr, jit_addr, args), codegen

    return function


def jit_address_intrinsic(argtypes, restype):
    """An intrinsic ``f(jit_addr, args)`` returning the ``FunctionType`` of
    signature ``restype(*argtypes)``; ``args`` must have exactly those types
    (a TypingError otherwise)."""
    argtypes = tuple(argtypes)
    ftype = types.FunctionType(restype(*argtypes))

    @intrinsic
    def function(typingctx, jit_addr, args):
        if not isinstance(jit_addr, types.Integer):
            raise TypingError("the address must be an integer")
        if (not isinstance(args, types.BaseTuple)
                or tuple(args.types) != argtypes):
            raise TypingError(f"native call: arguments {args} do not match "
                              f"{argtypes}")

        def codegen(context, builder, signature, llargs):
            zero = context.get_constant(types.int64, 0)
            return function_value(context, builder, ftype, zero, llargs[0])

        return ftype(jit_addr, args), codegen

    return function


def addresses_of(dispatcher, signature):
    """``(c_addr, jit_addr)`` of ``dispatcher`` compiled for ``signature``
    (compiled, or loaded from numba's cache, as needed; a declared return
    type is cast to, or refused).  Raises what numba raises."""
    return (_get_wrapper_address(dispatcher, signature),
            _get_jit_address(dispatcher, signature))
