"""Keeping LLVM's loop vectorizer off the short loops of the integrator.

The integrator's loops run over the n components of the state, n = 2 .. 10 for the
problems it is built for.  LLVM's loop vectorizer, on by default in numba, turns such a
loop into a vector loop, a scalar remainder and run-time checks that the arrays do not
overlap (numba cannot tell it that they do not), and this code, executed for a handful of
iterations, made an Arenstorf step (n = 4) about 25% slower than with the vectorizer off
(``NUMBA_LOOP_VECTORIZE=0``, measured; that switch is global to the process, so it is
not used here).

:func:`scalar_loop` is an ``@intrinsic`` (numba's documented extension API) that emits an
empty inline-assembly statement: no instruction at run time, declared to touch no memory,
so it does not constrain the optimiser otherwise, but LLVM does not vectorize a loop that
contains inline assembly.  Call it first in the body of a loop that must stay scalar.
"""

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def scalar_loop(typingctx):
    """Keep the loop this is called in from being vectorized (see the module docstring)."""

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [])
        asm = ir.InlineAsm(fnty, "", "", side_effect=True)
        call = builder.call(asm, [])
        call.attributes.add("nounwind")
        return context.get_dummy_value()

    return types.none(), codegen
