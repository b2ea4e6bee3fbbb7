"""granflow_fast: steady granular channel flows by the characteristic method.

de Ryck, Ansart & Dodds, "Granular flows down inclined channels with a
strain-rate dependent friction coefficient. Part I: Non-cohesive materials".
"""

__version__ = "0.1.0"
