"""Compiled Dormand–Prince 5(4) integrator with a scipy-compatible front end.

:func:`make_solver` builds ``@njit`` kernels for one right-hand side, to be
called from other jitted code (no allocation per solve); :func:`solve_ivp` is
a scipy-compatible Python wrapper.  Where things are:

* ``tableau.py``: the Butcher tableau (data);
* ``_step.py``: one trial step and its error norm;
* ``_control.py``: the step-size controller, initial step and step loop;
* ``_dense.py``: the dense output (Shampine's interpolant);
* ``_events.py``: event sampling, root location and recording;
* ``_workspace.py``: the preallocated arrays; ``_status.py``: status codes;
* ``_driver.py``: the loop that ties them together;
* ``_solver.py``: :func:`make_solver`, the kernels compiled around one
  ``fun``; ``_generic.py``: the kernels compiled once, calling any ``fun``
  by address; ``_closure_cache.py``: the on-disk cache of the former;
* ``ivp.py``, ``_options.py``, ``_solution.py``: :func:`solve_ivp`, its
  validation and its result objects; ``sampling.py``: plotting samples.
"""

from ._solver import make_solver
from ._solution import OdeResult, OdeSolution
from ._status import MESSAGES
from .ivp import solve_ivp

__all__ = ["solve_ivp", "make_solver", "OdeResult", "OdeSolution",
           "MESSAGES"]
