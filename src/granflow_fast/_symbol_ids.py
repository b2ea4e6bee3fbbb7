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
"""

import secrets

from numba.core.bytecode import FunctionIdentity


class RandomIds:
    """Iterator of random 62-bit positive ids, in place of numba's counter."""

    def __iter__(self):
        return self

    def __next__(self):
        return secrets.randbits(62) + 1


def install():
    """Make numba draw function ids from :class:`RandomIds` (idempotent)."""
    if not isinstance(FunctionIdentity._unique_ids, RandomIds):
        FunctionIdentity._unique_ids = RandomIds()


install()
