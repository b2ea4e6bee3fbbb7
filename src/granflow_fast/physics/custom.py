"""Kernels for a user-supplied law ``mu(I, params)``, ``dmu_dI(I, params)``.

The law is turned into the three functions of the reduced depth that the
characteristic kernels need (see :mod:`granflow_fast.rheology`), with ``J`` from
compiled adaptive Gauss–Kronrod quadrature; then :func:`make_kernels` builds the
kernel set.  Compiled on first use in each process (not cacheable).
"""

import math

from numba import njit

from ..rheology import make_quadrature
from .characteristics import make_kernels

#: Quadrature tolerances of J(Y); well below the trace tolerances.
J_RTOL = 1e-14
J_ATOL = 1e-300


def make_custom_kernels(law):
    """Kernel set for a :class:`~granflow_fast.rheology.CustomLaw`."""
    mu_I = law.mu
    dmu_dI = law.dmu_dI
    I_ref = law.I_ref
    mu_inf = law.tan_range[1]

    @njit(cache=False)
    def mu(Y, p):
        return mu_I(I_ref / math.sqrt(Y), p)

    @njit(cache=False)
    def Ymu_Y(Y, p):
        I = I_ref / math.sqrt(Y)
        return -0.5 * I * dmu_dI(I, p)

    @njit(cache=False)
    def _integrand(u, p):
        # J(Y) = ∫_0^√Y 2u³ (Y μ_Y)(u²) du, with I = I_ref / u
        if u == 0.0:
            return 0.0
        I = I_ref / u
        return -u * u * u * I * dmu_dI(I, p)

    quad = make_quadrature(_integrand)

    @njit(cache=False)
    def J(Y, p):
        val, err, st = quad(0.0, math.sqrt(Y), p, J_RTOL, J_ATOL)
        return val

    @njit(cache=False)
    def mu_surface(p):
        return mu_inf

    return make_kernels(mu, Ymu_Y, J, mu_surface)
