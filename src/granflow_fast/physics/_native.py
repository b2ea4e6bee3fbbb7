"""Calling the cached built-in kernels from other compiled loops without re-compiling them.

Why this exists (numba 0.68, measured on this package): a jitted function that calls
another dispatcher *links* the callee's code and re-optimises all of it when it is
finalised.  A ``prange`` loop over ``physics.matching.builtin_solve_rough`` therefore
took 150 s to compile, although the callee itself was already cached; the loops of
:mod:`granflow_fast.physics.sweep` and :mod:`granflow_fast.physics.phasemap` would
each pay that again, on every fresh install.

Instead, the loops receive the address of the callee's C wrapper (the function numba
builds for every compiled signature, and that its first-class function types call) as
an ``int64`` argument and call it through :func:`make_caller`.  The address is a run-time
argument, so the loops stay cacheable, and they compile in about a second.

Safety: the caller is compiled against an explicit, declared signature (``argtypes``,
``restype``).  :meth:`NativeFunction.address` checks, in every process and before every
use, that the callee's compiled signature is still exactly that one; a kernel whose
return tuple changed raises ``RuntimeError`` instead of being called with the wrong ABI.
Ownership follows numba's conventions: arguments are borrowed, the returned tuple (with
any arrays in it) is a new reference that the caller releases.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic


def make_caller(argtypes, restype):
    """An intrinsic ``call(address, args)`` for C wrappers of signature ``restype(*argtypes)``.

    Parameters
    ----------
    argtypes : tuple of numba types
    restype : numba type

    Returns
    -------
    intrinsic
        To be used in jitted code as ``call(addr, (a0, a1, ...))`` with ``addr`` an int64
        from :meth:`NativeFunction.address`; the argument tuple must have exactly the
        declared types.
    """
    argtypes = tuple(argtypes)

    @intrinsic
    def call(typingctx, addr, args):
        if not isinstance(addr, types.Integer):
            raise TypingError("the address must be an integer")
        if not isinstance(args, types.BaseTuple) or tuple(args.types) != argtypes:
            raise TypingError(f"native call: arguments {args} do not match {argtypes}")
        sig = restype(addr, args)

        def codegen(context, builder, signature, llargs):
            ll_ret = context.get_value_type(restype)
            ll_args = [context.get_value_type(t) for t in argtypes]
            fnty = ir.FunctionType(ll_ret, ll_args)
            fnptr = builder.inttoptr(llargs[0], fnty.as_pointer())
            vals = cgutils.unpack_tuple(builder, llargs[1], len(argtypes))
            return builder.call(fnptr, vals)

        return sig, codegen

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
        """The C-wrapper address (compiles or loads the callee on first use)."""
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
            self._addr = int(cres.library.get_pointer_to_function(
                cres.fndesc.llvm_cfunc_wrapper_name))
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
