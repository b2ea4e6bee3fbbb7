"""numba's on-disk cache for the kernels that :func:`make_solver` builds.

The kernels are closures over the user's ``fun`` and events.  numba's own
cache key for a closure hashes the pickled objects it closes over; a pickled
dispatcher carries a random per-process id, so that key never matches in a
later process, and ``cache=True`` on the closures would only write dead files.
Here the key is built from what the compiled code depends on instead:

* the closure's own bytecode (as numba's key), and the signature and target
  (as numba's key);
* for ``fun`` and each event: the file, modification time, size and qualified
  name of its source, a digest of its bytecode and constants, and its numba
  options;
* the calling convention (``inplace``) and the order of the events;
* the modification time and size of the integrator's own modules (the
  closures link code from all of them; numba would watch only the file the
  closure is defined in).

This is the rule numba applies to a ``cache=True`` function, extended to the
functions the closure calls, so caching is used only when ``fun`` and every
event are ``@njit(cache=True)`` themselves (the user has opted in to numba's
caching, with its known limit: a change in a function that ``fun`` calls from
another file is not seen) and are plain module-level functions.  Otherwise
the kernels are compiled in every process, as before.
"""

import hashlib
import os

from numba.core.caching import FunctionCache

from .._numerics import roots
from . import tableau

# Source files whose code the closures link in (see _dependency_stamps).
_OWN_MODULES = (tableau.__file__, roots.__file__)


class ClosureCache(FunctionCache):
    """A numba ``FunctionCache`` whose index key replaces the hash of the
    pickled closure variables by ``stable_key``."""

    def __init__(self, py_func, stable_key):
        super().__init__(py_func)
        self._stable_key = stable_key

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        return (sig, codegen.magic_tuple(), (code, self._stable_key))


def _code_digest(code, h):
    # Bytecode, names and constants; nested code objects (comprehensions,
    # inner functions) recursively.  Set constants are sorted: their
    # iteration order changes with string hash randomisation.
    h.update(code.co_code)
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars,
                   code.co_argcount, code.co_kwonlyargcount)).encode())
    for const in code.co_consts:
        if hasattr(const, "co_code"):
            _code_digest(const, h)
        elif isinstance(const, frozenset):
            h.update(repr(sorted(map(repr, const))).encode())
        else:
            h.update(repr(const).encode())


def _file_stamp(path):
    st = os.stat(path)
    return f"{path}:{st.st_mtime_ns}:{st.st_size}"


def _function_key(disp):
    # The identity of one user function, or None if it must not be cached.
    if not isinstance(getattr(disp, "_cache", None), FunctionCache):
        return None   # not @njit(cache=True)
    py_func = disp.py_func
    if py_func.__closure__ is not None:
        return None   # its cells could change without its file changing
    code = py_func.__code__
    try:
        stamp = _file_stamp(code.co_filename)
    except OSError:
        return None   # no source file (interactive, exec)
    h = hashlib.sha256()
    h.update(f"{stamp}\0{py_func.__module__}\0{py_func.__qualname__}\0"
             f"{sorted(disp.targetoptions.items())!r}".encode())
    _code_digest(code, h)
    return h.hexdigest()


def solver_key(fun, events, inplace, own_file):
    """The cache key of the kernels for ``(fun, events, inplace)``, or None.

    Parameters
    ----------
    fun : CPUDispatcher
    events : tuple of CPUDispatcher
    inplace : bool
    own_file : str
        The file that defines the closures (its stamp is in the key too).

    Returns
    -------
    str or None
        None unless ``fun`` and every event are module-level
        ``@njit(cache=True)`` functions with a source file.
    """
    parts = [f"inplace={bool(inplace)}"]
    for disp in (fun,) + tuple(events):
        key = _function_key(disp)
        if key is None:
            return None
        parts.append(key)
    try:
        parts += [_file_stamp(path) for path in (own_file,) + _OWN_MODULES]
    except OSError:
        return None
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def enable(dispatchers, key):
    """Give each dispatcher a :class:`ClosureCache` with ``key``.

    Returns False (and leaves them uncached) if numba finds no writable
    cache location.
    """
    try:
        caches = [ClosureCache(d.py_func, key) for d in dispatchers]
    except RuntimeError:   # numba: "no locator available for file"
        return False
    for d, cache in zip(dispatchers, caches):
        d._cache = cache
    return True
