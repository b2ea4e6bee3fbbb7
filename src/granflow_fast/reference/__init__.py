"""Scipy/numpy reference implementation (no numba), for validation and timing.

The slow, independent counterpart of the compiled path: the same physics of
de Ryck, Ansart & Dodds, written directly on :func:`scipy.integrate.solve_ivp`,
:func:`scipy.integrate.quad` and :func:`scipy.optimize.brentq`.

* :mod:`.laws`: friction laws μ(I) seen as μ(Y) (Jop, Eq. 31; linear; generic).
* :mod:`.constant_friction`: the dead-zone line of Sect. 3 (Eqs. 10–14).
* :mod:`.bagnold`: B* (Eq. 28), B_max (Eq. 25), H* (Eq. 30), the Bagnold line
  and the no-slip scalars (Sect. 4.2.1, App. B).
"""

from .bagnold import (
    B_max,
    B_star,
    H_star,
    bagnold_line,
    flux_2d,
    line_points,
    solve_noslip,
    surface_slope,
)
from .constant_friction import (
    Lambda_exact,
    X_t_exact,
    Y_t_exact,
    cycloid,
    s_t_exact,
    trace_constant_friction,
)
from .laws import FrictionLaw, Generic, Jop, Linear

__all__ = [
    "FrictionLaw",
    "Jop",
    "Linear",
    "Generic",
    "Lambda_exact",
    "X_t_exact",
    "Y_t_exact",
    "s_t_exact",
    "cycloid",
    "trace_constant_friction",
    "B_star",
    "B_max",
    "H_star",
    "surface_slope",
    "bagnold_line",
    "line_points",
    "solve_noslip",
    "flux_2d",
]
