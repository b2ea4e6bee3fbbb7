"""Borrowed array views: the workspace without reference counting.

numba counts the references of every array variable, with
an atomic instruction per change, and an array passed to an inlined helper
is a new variable: its count goes up and down at every call.  LLVM removes
such pairs only in simple control flow (measured: a helper with two RHS
calls and three loops keeps them), and for the ~15 arrays of a step they
cost about as much as the six RHS evaluations.  So the driver works on
``_workspace.borrowed`` views of the workspace: the same data, with no reference
count (a null meminfo, for which numba's incref and decref do nothing and
LLVM removes them).  A borrowed view is valid while its owner lives: the
kernels make them from their arguments at entry and never return or store
them.  This is :func:`borrow`, an ``@intrinsic`` (numba's documented
extension API) that sets the fields of numba's array structure
(``meminfo``, ``parent``, ``data``, ``shape``, ``strides``, ``itemsize``,
``nitems``, the data model of ``numba.core.datamodel.models.ArrayModel``);
``tests/test_integrator.py`` checks that they are still those fields and
that the compiled step loop has no reference counting left.
"""

from numba import types
from numba.extending import intrinsic

#: The fields of numba's array structure that :func:`borrow` sets.
ARRAY_FIELDS = ("meminfo", "parent", "nitems", "itemsize", "data", "shape",
                "strides")


@intrinsic
def borrow(typingctx, arr):
    """A view of the array ``arr`` without a reference count (see the module
    docstring); valid while ``arr``'s owner lives."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = context.make_array(arr)(context, builder, args[0])
        dst = context.make_array(arr)(context, builder)
        for name in ("data", "shape", "strides", "itemsize", "nitems"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = context.get_constant_null(
            types.MemInfoPointer(arr.dtype))
        dst.parent = context.get_constant_null(types.pyobject)
        return dst._getvalue()

    return arr(arr), codegen
