"""Compiled Dormand–Prince 5(4) integrator with a scipy-compatible front end.

:func:`make_solver` builds ``@njit(cache=True)`` kernels for one right-hand
side, to be called from other jitted code (no allocation per solve);
:func:`solve_ivp` is a scipy-compatible Python wrapper around them.
"""

from ._dopri import make_solver
from .ivp import MESSAGES, OdeResult, OdeSolution, solve_ivp

__all__ = ["solve_ivp", "make_solver", "OdeResult", "OdeSolution",
           "MESSAGES"]
