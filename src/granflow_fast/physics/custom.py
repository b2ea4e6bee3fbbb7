"""Kernels for a user-supplied law ``mu(I, params)``, ``dmu_dI(I, params)``.

The law gives μ(I) and dμ/dI directly; ``Jn(I) = J(Y)/Y^{3/2} = -I_ref ∫_0^1 t² μ'(I/t) dt``
(see :mod:`granflow_fast.rheology`) comes from compiled adaptive Gauss–Kronrod
quadrature.  Then :func:`make_kernels` builds the kernel set.  Compiled on first
use in each process (numba cannot cache code that calls a function supplied at run time).
"""

from numba import njit

from ..rheology import make_quadrature
from .characteristics import make_kernels

#: Quadrature tolerances of Jn; well below the trace tolerances.
J_RTOL = 1e-14
J_ATOL = 1e-300


def make_custom_kernels(law):
    """Kernel set for a :class:`~granflow_fast.rheology.CustomLaw`."""
    mu = law.mu
    dmu_dI = law.dmu_dI
    I_ref_value = law.I_ref
    mu_inf = law.tan_range[1]

    @njit(cache=False, error_model="numpy")
    def mu_I(I, p):
        return mu(I, p)

    @njit(cache=False, error_model="numpy")
    def dmu_I(I, p):
        return dmu_dI(I, p)

    @njit(cache=False, error_model="numpy")
    def _integrand(t, args):
        # t² μ'(I/t); μ'(I/t) stays bounded as t -> 0 (I/t -> ∞)
        if t == 0.0:
            return 0.0
        return t * t * dmu_dI(args[0] / t, args[1])

    quad = make_quadrature(_integrand)

    @njit(cache=False, error_model="numpy")
    def Jn_I(I, p):
        val, err, st = quad(0.0, 1.0, (I, p), J_RTOL, J_ATOL)
        return -I_ref_value * val

    @njit(cache=False, error_model="numpy")
    def mu_surface(p):
        return mu_inf

    @njit(cache=False, error_model="numpy")
    def I_ref(p):
        return I_ref_value

    return make_kernels(mu_I, dmu_I, Jn_I, mu_surface, I_ref)
