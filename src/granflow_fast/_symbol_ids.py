"""Random ids for numba's compiled functions, so that code cached by different
processes never shares a symbol name.

numba names each compiled function by module, qualified name, argument types
and an id, ``uid``, which a per-process counter hands out
(``numba.core.bytecode.FunctionIdentity._unique_ids``).  The closures that
``make_solver`` and the physics factories build share their qualified names
(``make_solver.<locals>.integrate_flat``, ...), so two processes that compile
different closures in the same order give them the same symbol names.  A
process that loads both from the cache finds two definitions of one name and
resolves it to one of them: it runs one closure's code for the other, or, as
measured here, the second kernel's boxing finds no environment and fails
(numba issue 10486).  Drawing the ids at random makes two ids equal with
probability 2**-62 per pair.

Importing :mod:`granflow_fast` installs the random ids, before anything is
compiled; it changes the ids of every function numba compiles afterwards in
the process, and nothing else (numba's cache keys do not contain them).

This relies on numba's internals (``FunctionIdentity._unique_ids``, and the
id in the mangled name), so :func:`verify` checks at import that it took
effect: the next function identity numba makes has the id just drawn here,
and the mangled name carries it.  If not (a numba upgrade changed them),
importing :mod:`granflow_fast` raises ImportError instead of risking wrong
code from the cache; numba's range is pinned in ``pyproject.toml``.
"""

import secrets

from numba.core import funcdesc
from numba.core.bytecode import FunctionIdentity


class RandomIds:
    """Iterator of random 62-bit positive ids, in place of numba's counter."""

    last = None

    def __iter__(self):
        return self

    def __next__(self):
        self.last = secrets.randbits(62) + 1
        return self.last


def install():
    """Make numba draw function ids from :class:`RandomIds` (idempotent)."""
    if not isinstance(FunctionIdentity._unique_ids, RandomIds):
        FunctionIdentity._unique_ids = RandomIds()


def _probe():
    return None


def verify():
    """Raise ImportError unless numba's next function id comes from
    :class:`RandomIds` and reaches the mangled symbol name."""
    ids = FunctionIdentity._unique_ids
    ident = FunctionIdentity.from_function(_probe)
    ok = (isinstance(ids, RandomIds) and ident.unique_id == ids.last
          and ident.unique_name.endswith(f"${ids.last}")
          and f"v{ids.last}" in funcdesc.default_mangler(
              "granflow_fast._symbol_ids._probe", (), uid=ident.unique_id))
    if not ok:
        raise ImportError(
            "granflow_fast._symbol_ids: numba's function ids are not the random "
            "ones installed here (numba's internals changed?), so kernels cached "
            "by different processes could share symbol names; use the numba "
            "version pinned in pyproject.toml")


install()
verify()
