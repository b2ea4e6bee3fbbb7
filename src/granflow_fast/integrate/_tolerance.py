"""``rtol`` as a float or an array of shape (n,), resolved when compiling.

scipy's ``rtol`` may be an array; the physics kernels pass a float.  These
two overloads (numba's documented ``@overload``) let one kernel source take
either, at no cost at run time: the branch is chosen from the type.
"""

from numba import types
from numba.extending import overload

from ._borrow import borrow


def tol_at(tol, i):
    """``tol[i]``, or ``tol`` itself for a scalar (usable in njit code)."""
    raise NotImplementedError("tol_at is for compiled code")


def borrow_tol(tol):
    """``tol`` itself for a scalar, a borrowed view of an array (njit
    code; see ``_workspace.borrow``)."""
    raise NotImplementedError("borrow_tol is for compiled code")


def tol_fits(tol, n):
    """Whether ``tol`` is a scalar or has length ``n`` (njit code)."""
    raise NotImplementedError("tol_fits is for compiled code")


@overload(tol_at, inline="always")
def _tol_at(tol, i):
    if isinstance(tol, (types.Float, types.Integer)):
        return lambda tol, i: tol
    return lambda tol, i: tol[i]


@overload(tol_fits, inline="always")
def _tol_fits(tol, n):
    if isinstance(tol, (types.Float, types.Integer)):
        return lambda tol, n: True
    return lambda tol, n: tol.ndim == 1 and tol.shape[0] == n


@overload(borrow_tol, inline="always")
def _borrow_tol(tol):
    if isinstance(tol, (types.Float, types.Integer)):
        return lambda tol: tol
    return lambda tol: borrow(tol)
