"""Kernels for a user-supplied law ``mu(I, params)``, ``dmu_dI(I, params)``.

The law gives μ(I) and dμ/dI directly; ``Jn(I) = J(Y)/Y^{3/2} = -I_ref ∫_0^1 t² μ'(I/t) dt``
(see :mod:`granflow_fast.rheology`) comes from compiled adaptive Gauss–Kronrod
quadrature, and so does ``dJn/dI = -I_ref ∫_0^1 t μ''(I/t) dt`` when the law gives
``d2mu_dI2`` (the rough-wall shooting needs both second derivatives; without them they are
NaN and :func:`granflow_fast.api.solve_channel` refuses the rough wall).  Then
:func:`make_kernels` builds the kernel set.  Compiled on first
use in each process (numba cannot cache code that calls a function supplied at run time).
"""

import math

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
    d2mu_dI2 = law.d2mu_dI2
    has_d2 = d2mu_dI2 is not None
    if not has_d2:
        d2mu_dI2 = _no_second_derivative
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
    def d2mu_I(I, p):
        return d2mu_dI2(I, p)

    @njit(cache=False, error_model="numpy")
    def _d_integrand(t, args):
        # t μ''(I/t); μ'' decays at least like I^-2 for a law bounded as I -> ∞
        if t == 0.0:
            return 0.0
        return t * d2mu_dI2(args[0] / t, args[1])

    dquad = make_quadrature(_d_integrand)

    @njit(cache=False, error_model="numpy")
    def dJn_I(I, p):
        if not has_d2:
            return math.nan
        val, err, st = dquad(0.0, 1.0, (I, p), J_RTOL, J_ATOL)
        return -I_ref_value * val

    @njit(cache=False, error_model="numpy")
    def mu_surface(p):
        return mu_inf

    @njit(cache=False, error_model="numpy")
    def I_ref(p):
        return I_ref_value

    @njit(cache=False, error_model="numpy")
    def Jn_dJn_I(I, p):
        return Jn_I(I, p), dJn_I(I, p)

    @njit(cache=False, error_model="numpy")
    def law_all(I, p):
        return mu_I(I, p), dmu_I(I, p), d2mu_I(I, p), Jn_I(I, p), dJn_I(I, p)

    return make_kernels(mu_I, dmu_I, d2mu_I, Jn_I, dJn_I, Jn_dJn_I, law_all, mu_surface,
                        I_ref)


@njit(cache=True, error_model="numpy")
def _no_second_derivative(I, p):
    return math.nan
