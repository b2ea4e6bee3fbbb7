"""granflow_fast: steady granular channel flows by the characteristic method.

de Ryck, Ansart & Dodds, "Granular flows down inclined channels with a
strain-rate dependent friction coefficient. Part I: Non-cohesive materials".

Main entry points: :func:`solve_channel` (Sect. 4), :func:`solve_for_flux` (the slope
for a given flux), :func:`solve_deadzone`
(Sect. 3), :func:`phase_diagram` (Eq. 30), and the compiled integrator
:func:`solve_ivp`.
"""

__version__ = "0.1.0"

# First, before anything is compiled: see _symbol_ids.
from . import _symbol_ids  # noqa: F401

from .api import (bagnold_line, characteristic_curve, flow_net, inertial_number_equilibrium,
                  lambda_eq14, phase_diagram, solve_channel, solve_deadzone, thin_layer_profile,
                  velocity_field)
from .inverse import solve_for_flux
from .rheology import CustomLaw, JopLaw, LinearLaw
from .sweep import load_sweep, sweep  # the function shadows the module name

from .integrate import solve_ivp

__all__ = [
    "solve_channel", "solve_for_flux", "solve_deadzone", "phase_diagram", "bagnold_line", "flow_net",
    "velocity_field", "thin_layer_profile", "inertial_number_equilibrium", "lambda_eq14",
    "characteristic_curve", "JopLaw", "LinearLaw", "CustomLaw", "solve_ivp", "sweep",
    "load_sweep",
]
