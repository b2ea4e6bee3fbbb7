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

The files are named per user function (and events), and an edit replaces
their entry rather than adding one, as numba does for a ``cache=True``
function whose file changes.

This is the rule numba applies to a ``cache=True`` function, extended to the
functions the closure calls, so caching is used only when ``fun`` and every
event are ``@njit(cache=True)`` themselves (the user has opted in to numba's
caching, with its known limit: a change in a function that ``fun`` calls from
another file is not seen) and are plain module-level functions.  Otherwise
the kernels are compiled in every process.
"""

import hashlib
import os

from numba.core.caching import FunctionCache, IndexDataCacheFile

from .._numerics import loops, roots
from . import (_control, _dense, _driver, _events, _status, _step, _tolerance,
               _workspace, tableau)

# Source files whose code the closures link in (their stamps are in the key).
_OWN_MODULES = tuple(m.__file__ for m in (
    _control, _dense, _driver, _events, _status, _step, _tolerance,
    _workspace, tableau, loops, roots))


class ClosureCache(FunctionCache):
    """A numba ``FunctionCache`` for one closure of one solver.

    Its files are named after ``name`` (the identity of the user functions:
    module, qualified name, calling convention), and ``stamp`` (their file
    stamps and bytecode, and the integrator's own files) plays the part of
    numba's source-file stamp: when it changes, the index is stale and is
    rewritten, so an edited function reuses its files instead of adding new
    ones.  The index key has the closure's bytecode, the signature, the
    target and ``stamp``.
    """

    def __init__(self, py_func, name, stamp):
        super().__init__(py_func)
        self._stamp = stamp
        base = f"{self._impl.filename_base}.{name}"
        self._cache_file = IndexDataCacheFile(
            cache_path=self._cache_path, filename_base=base,
            source_stamp=stamp)

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        return (sig, codegen.magic_tuple(), (code, self._stamp))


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
    # (identity, stamp) of one user function, or None if it must not be
    # cached.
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
    identity = f"{code.co_filename}\0{py_func.__module__}\0{py_func.__qualname__}"
    h = hashlib.sha256()
    h.update(f"{stamp}\0{sorted(disp.targetoptions.items())!r}".encode())
    _code_digest(code, h)
    return identity, h.hexdigest()


def solver_key(fun, events, inplace, own_file):
    """The cache name and stamp of the kernels for ``(fun, events, inplace)``.

    Parameters
    ----------
    fun : CPUDispatcher
    events : tuple of CPUDispatcher
    inplace : bool
    own_file : str
        The file that defines the closures (its stamp is in the key too).

    Returns
    -------
    (str, str) or None
        ``(name, stamp)``, hex digests; None unless ``fun`` and every event
        are module-level ``@njit(cache=True)`` functions with a source file.
    """
    identities = [f"inplace={bool(inplace)}"]
    stamps = []
    for disp in (fun,) + tuple(events):
        key = _function_key(disp)
        if key is None:
            return None
        identities.append(key[0])
        stamps.append(key[1])
    try:
        stamps += [_file_stamp(path) for path in (own_file,) + _OWN_MODULES]
    except OSError:
        return None
    name = hashlib.sha256("\0".join(identities).encode()).hexdigest()[:20]
    stamp = hashlib.sha256("\0".join(identities + stamps).encode()).hexdigest()
    return name, stamp


def own_key(name, own_file):
    """The cache name and stamp of kernels that depend only on the
    integrator's own files (``_generic``'s): like :func:`solver_key`, with
    ``name`` for the user functions.  numba's own cache would watch only
    ``own_file``, not the driver it links in."""
    try:
        stamps = [_file_stamp(path) for path in (own_file,) + _OWN_MODULES]
    except OSError:
        return None
    stamp = hashlib.sha256("\0".join([name] + stamps).encode()).hexdigest()
    return hashlib.sha256(name.encode()).hexdigest()[:20], stamp


def enable(dispatchers, key):
    """Give each dispatcher a :class:`ClosureCache` for ``key``, the
    ``(name, stamp)`` of :func:`solver_key`.

    Returns False (and leaves them uncached) if the caches cannot be made:
    numba finds no writable cache location, or its caching internals are not
    the ones this module was written for.  Caching only saves time, so that
    is never an error.
    """
    name, stamp = key
    try:
        caches = [ClosureCache(d.py_func, name, stamp) for d in dispatchers]
    except Exception:   # e.g. RuntimeError "no locator available for file"
        return False
    for d, cache in zip(dispatchers, caches):
        d._cache = cache
    return True
