"""Friction laws μ(I) and the integrals of them that the characteristic method needs.

The method of de Ryck et al. (Sect. 4.1) rescales lengths so that the inertial
number depends on the reduced depth only, ``I = I_ref / sqrt(Y)``.  The kernels use
three functions of ``I`` (all finite from ``I = 0``, deep, to ``I -> ∞``, the surface):

* ``mu_I(I)``     the friction coefficient (Eq. 31 for the Jop law);
* ``dmu_I(I)``    ``dμ/dI``;
* ``Jn_I(I)``     ``J(Y) / Y^{3/2}`` at ``Y = (I_ref / I)²``, where
  ``J(Y) = ∫_0^Y Ŷ² dμ/dŶ dŶ`` is the integral of Eq. 26 and Eq. 28.
  ``Jn = -I_ref ∫_0^1 t² μ'(I/t) dt`` is bounded: ``-I_ref μ'(0)/3`` at ``I = 0``.

Working with I rather than Y keeps the deep limit ``Y -> ∞`` (``H -> ∞`` at the
bottom of the matching zone, Sect. 4.2.2) finite.  Functions of ``Y`` (``mu``,
``Ymu_Y = Y dμ/dY = -I μ'(I)/2``, ``J``) are kept for the tests and the reference.

Built-in laws are *data*: a float64 array ``p`` whose first entry is a kind code,
so that one compiled specialisation of every kernel serves all built-in laws and
a whole parameter sweep.  A user law is supplied as two compiled functions
``mu(I, params)`` and ``dmu_dI(I, params)``; ``J`` then comes from a compiled
adaptive Gauss–Kronrod quadrature (see :class:`CustomLaw`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

from ._validate import check_number

KIND_JOP = 0.0
KIND_LINEAR = 1.0

#: Below this value of u = sqrt(Y) the Jop integral is not taken from its closed form,
#: which loses ~5 eps / u**4 to cancellation (1e-13 relative at u = 0.6, 3e-15 at u = 1).
JOP_SERIES_U = 1.0
#: There ``Gn/u²`` and ``u² Gn'/u³`` are Chebyshev expansions on two pieces, ``[0, 1/2]``
#: and ``[1/2, 1]``, each in its own ``x in [-1, 1]``.  Both functions are analytic for
#: ``|u| < 1`` (power series ``Σ (-1)^n (n+1) u^n / (n+5)`` and
#: ``Σ (-1)^n (n+1)(n+2) u^n / (n+5)``) and at ``u = 1``; the nearest singularity,
#: ``u = -1``, is 5 and 7 half-lengths from the pieces, so the coefficients fall like
#: ``9.9^-k`` and ``13.9^-k``: ``JOP_CHEB_DEG + 1`` terms per piece, both sums in one
#: Clenshaw recurrence.
JOP_CHEB_DEG = 17


def _jop_cheb_samples(u, derivative):
    """``Gn/u²`` or ``u² Gn'/u³`` at ``u`` (numpy; only builds the coefficients): the power
    series for ``u <= 1/2`` (0.5^90 < 1e-27), otherwise a 40-node Gauss rule for G, accurate
    to rounding since the integrand's pole at ``t = -1`` is far from ``[0, u]``."""
    u = np.asarray(u, dtype=float)
    if np.all(u <= 0.5):
        n = np.arange(90, dtype=float)
        c = (-1.0) ** n * (n + 1.0) / (n + 5.0) * ((n + 2.0) if derivative else 1.0)
        out = np.zeros_like(u)
        for cn in c[::-1]:
            out = out * u + cn
        return out
    t, wt = np.polynomial.legendre.leggauss(40)
    tau = 0.5 * (t[None, :] + 1.0) * u[:, None]
    G = 0.5 * u * np.sum(wt * tau**4 / (1.0 + tau) ** 2, axis=1)
    Gn = G / u**3
    if not derivative:
        return Gn / u**2
    # u² Gn' = u³/(1+u)² - 3 u Gn
    return (u**3 / (1.0 + u) ** 2 - 3.0 * u * Gn) / u**3


def _jop_cheb(derivative):
    return np.array([np.polynomial.chebyshev.chebinterpolate(
        lambda x, k=k: _jop_cheb_samples((x + 2 * k + 1) / 4.0, derivative), JOP_CHEB_DEG)
        for k in range(2)])


JOP_CHEB_G = _jop_cheb(False)
JOP_CHEB_DG = _jop_cheb(True)


@njit(cache=True, error_model="numpy")
def _jop_cheb_eval(u):
    """``(Gn/u², u² Gn'/u³)`` for ``0 <= u < 1`` (two Clenshaw sums in one loop)."""
    k = 0 if u < 0.5 else 1
    x = 4.0 * u - (2 * k + 1)
    cg = JOP_CHEB_G[k]
    cd = JOP_CHEB_DG[k]
    b1 = 0.0
    b2 = 0.0
    d1 = 0.0
    d2 = 0.0
    x2 = 2.0 * x
    for j in range(JOP_CHEB_DEG, 0, -1):
        b1, b2 = x2 * b1 - b2 + cg[j], b1
        d1, d2 = x2 * d1 - d2 + cd[j], d1
    return x * b1 - b2 + cg[0], x * d1 - d2 + cd[0]


@njit(cache=True, error_model="numpy")
def jop_Gn(u):
    """``G(u) / u³`` with ``G(u) = ∫_0^u t⁴ / (1 + t)² dt``, without cancellation or overflow.

    Closed form ``1/3 - r + 3r² + r²/(1+u) - 4 r³ log(1+u)`` (``r = 1/u``) for
    ``u >= JOP_SERIES_U`` (``1/3`` at ``u = inf``); below, ``u² Σ (-1)^n (n+1) u^n / (n+5)``
    (as a Chebyshev expansion, ``JOP_CHEB_G``).
    """
    if u >= JOP_SERIES_U:
        if math.isinf(u):
            return 1.0 / 3.0
        r = 1.0 / u
        return 1.0 / 3.0 - r + 3.0 * r * r + r * r / (1.0 + u) - 4.0 * r * r * r * math.log1p(u)
    return u * u * _jop_cheb_eval(u)[0]


@njit(cache=True, error_model="numpy")
def jop_u2_dGn(u):
    """``u² dGn/du`` (see :func:`jop_Gn`), without cancellation: 1 at ``u = inf``.

    For ``u >= JOP_SERIES_U`` the derivative of the closed form in ``r = 1/u``
    (``u² dGn/du = -dGn/dr``): ``1 - 6r - (3r² + 2r³)/(1+r)² + 12 r² log(1+u) - 4r²/(1+r)``;
    below, ``u³ Σ (-1)^n (n+1)(n+2) u^n / (n+5)`` (Chebyshev, ``JOP_CHEB_DG``).
    """
    if u >= JOP_SERIES_U:
        if math.isinf(u):
            return 1.0
        r = 1.0 / u
        r2 = r * r
        return (1.0 - 6.0 * r - (3.0 * r2 + 2.0 * r2 * r) / ((1.0 + r) * (1.0 + r))
                + 12.0 * r2 * math.log1p(u) - 4.0 * r2 / (1.0 + r))
    return u * u * u * _jop_cheb_eval(u)[1]


@njit(cache=True, error_model="numpy")
def jop_Gn_u2_dGn(u):
    """``(jop_Gn(u), jop_u2_dGn(u))`` together (one logarithm or one pair of expansions)."""
    if u >= JOP_SERIES_U:
        if math.isinf(u):
            return 1.0 / 3.0, 1.0
        r = 1.0 / u
        r2 = r * r
        L = math.log1p(u)
        Gn = 1.0 / 3.0 - r + 3.0 * r2 + r2 / (1.0 + u) - 4.0 * r2 * r * L
        dG = (1.0 - 6.0 * r - (3.0 * r2 + 2.0 * r2 * r) / ((1.0 + r) * (1.0 + r))
              + 12.0 * r2 * L - 4.0 * r2 / (1.0 + r))
        return Gn, dG
    g, dg = _jop_cheb_eval(u)
    u2 = u * u
    return u2 * g, u2 * u * dg


@njit(cache=True, error_model="numpy")
def jop_G(u):
    """``G(u) = ∫_0^u t⁴ / (1 + t)² dt`` (see :func:`jop_Gn`)."""
    return u * u * u * jop_Gn(u)


@njit(cache=True, error_model="numpy")
def builtin_I_ref(p):
    """The scaling constant ``I_o`` of Sect. 4.1 (``I0`` for the Jop law)."""
    return p[3]


@njit(cache=True, error_model="numpy")
def builtin_mu_I(I, p):
    """μ(I) of a built-in law."""
    if p[0] == KIND_JOP:
        return p[1] + (p[2] - p[1]) * I / (p[3] + I)
    return p[1] + p[2] * I


@njit(cache=True, error_model="numpy")
def builtin_dmu_I(I, p):
    """dμ/dI of a built-in law."""
    if p[0] == KIND_JOP:
        return (p[2] - p[1]) * p[3] / ((p[3] + I) * (p[3] + I))
    return p[2]


@njit(cache=True, error_model="numpy")
def builtin_d2mu_I(I, p):
    """d²μ/dI² of a built-in law."""
    if p[0] == KIND_JOP:
        s = p[3] + I
        return -2.0 * (p[2] - p[1]) * p[3] / (s * s * s)
    return 0.0


@njit(cache=True, error_model="numpy")
def builtin_dJn_I(I, p):
    """``dJn/dI`` of a built-in law, in closed form (finite at ``I = 0``: ``-I_ref μ''(0)/2``)."""
    if p[0] == KIND_JOP:
        u = math.inf if I == 0.0 else p[3] / I
        return (p[2] - p[1]) * jop_u2_dGn(u) / p[3]
    return 0.0


@njit(cache=True, error_model="numpy")
def builtin_Jn_dJn_I(I, p):
    """``(Jn(I), dJn/dI)`` of a built-in law together."""
    if p[0] == KIND_JOP:
        u = math.inf if I == 0.0 else p[3] / I
        Gn, dG = jop_Gn_u2_dGn(u)
        return -(p[2] - p[1]) * Gn, (p[2] - p[1]) * dG / p[3]
    return -p[2] * p[3] / 3.0, 0.0


@njit(cache=True, error_model="numpy")
def builtin_law_all(I, p):
    """``(μ, μ', μ'', Jn, Jn')`` at I for a built-in law, sharing the divisions (three and
    a logarithm for the Jop law: this is the inner loop of the rough-wall traces)."""
    if p[0] == KIND_JOP:
        a = p[3]
        dm = p[2] - p[1]
        s = 1.0 / (a + I)
        mu = p[1] + dm * I * s
        d1 = dm * a * s * s
        d2 = -2.0 * d1 * s
        if I == 0.0:
            return mu, d1, d2, -dm / 3.0, dm / a
        r = I / a
        if r <= 1.0:
            # u = a/I >= 1: the closed form in r = 1/u, with 1/(1+r) = a s and
            # log(1+u) = -log(I s)
            q = a * s
            L = -math.log(I * s)
            r2 = r * r
            r3 = r2 * r
            Gn = 1.0 / 3.0 - r + 3.0 * r2 + r3 * q - 4.0 * r3 * L
            dG = 1.0 - 6.0 * r - (3.0 * r2 + 2.0 * r3) * q * q + 12.0 * r2 * L - 4.0 * r2 * q
        else:
            u = a / I
            g, dg = _jop_cheb_eval(u)
            u2 = u * u
            Gn = u2 * g
            dG = u2 * u * dg
        return mu, d1, d2, -dm * Gn, dm * dG / a
    return p[1] + p[2] * I, p[2], 0.0, -p[2] * p[3] / 3.0, 0.0


@njit(cache=True, error_model="numpy")
def builtin_Jn_I(I, p):
    """``J(Y) / Y^{3/2}`` at ``Y = (I_ref/I)²``, in closed form."""
    if p[0] == KIND_JOP:
        u = math.inf if I == 0.0 else p[3] / I
        return -(p[2] - p[1]) * jop_Gn(u)
    return -p[2] * p[3] / 3.0


@njit(cache=True, error_model="numpy")
def builtin_mu_surface(p):
    """μ at the free surface, ``I -> ∞``: μ2 for Jop, +inf for linear."""
    if p[0] == KIND_JOP:
        return p[2]
    return math.inf


@njit(cache=True, error_model="numpy")
def builtin_mu(Y, p):
    """μ(Y) = μ(I_ref / sqrt(Y)) (Eq. 31 for the Jop law)."""
    return builtin_mu_I(p[3] / math.sqrt(Y), p)


@njit(cache=True, error_model="numpy")
def builtin_Ymu_Y(Y, p):
    """``Y dμ/dY = -(I dμ/dI) / 2``."""
    I = p[3] / math.sqrt(Y)
    return -0.5 * I * builtin_dmu_I(I, p)


@njit(cache=True, error_model="numpy")
def builtin_J(Y, p):
    """``J(Y) = ∫_0^Y Ŷ² dμ/dŶ dŶ`` (Eq. 26)."""
    return Y * math.sqrt(Y) * builtin_Jn_I(p[3] / math.sqrt(Y), p)


# ---------------------------------------------------------------------------
# Compiled adaptive Gauss–Kronrod (7, 15) quadrature, for laws without a closed
# form of J.  Fixed-size interval stack: no allocation inside the loop.
# ---------------------------------------------------------------------------

_GK_X = np.array([
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.000000000000000000000000000000000,
])
_GK_WK = np.array([
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714,
])
_GK_WG = np.array([
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327,
])
GK_MAX_INTERVALS = 200


def make_quadrature(integrand):
    """Build an njit adaptive Gauss–Kronrod 7-15 integrator of ``integrand(x, p)``.

    Returns ``quad(a, b, p, rtol, atol) -> (value, error_estimate, status)``;
    status 0 converged, 1 the interval budget ``GK_MAX_INTERVALS`` ran out
    (the best estimate is still returned).
    """
    xk = _GK_X
    wk = _GK_WK
    wg = _GK_WG
    cap = GK_MAX_INTERVALS

    @njit(cache=False, error_model="numpy")
    def _gk15(a, b, p):
        c = 0.5 * (a + b)
        r = 0.5 * (b - a)
        fc = integrand(c, p)
        res_k = fc * wk[7]
        res_g = fc * wg[3]
        for j in range(7):
            dx = r * xk[j]
            f1 = integrand(c - dx, p)
            f2 = integrand(c + dx, p)
            res_k += wk[j] * (f1 + f2)
            if j % 2 == 1:
                res_g += wg[j // 2] * (f1 + f2)
        return res_k * r, abs((res_k - res_g) * r)

    @njit(cache=False, error_model="numpy")
    def quad(a, b, p, rtol, atol):
        lo = np.empty(cap)
        hi = np.empty(cap)
        val = np.empty(cap)
        err = np.empty(cap)
        v, e = _gk15(a, b, p)
        lo[0] = a
        hi[0] = b
        val[0] = v
        err[0] = e
        m = 1
        total = v
        total_err = e
        while total_err > max(atol, rtol * abs(total)):
            if m >= cap:
                return total, total_err, 1
            # bisect the interval with the largest error
            k = 0
            for i in range(1, m):
                if err[i] > err[k]:
                    k = i
            mid = 0.5 * (lo[k] + hi[k])
            v1, e1 = _gk15(lo[k], mid, p)
            v2, e2 = _gk15(mid, hi[k], p)
            lo[m] = mid
            hi[m] = hi[k]
            val[m] = v2
            err[m] = e2
            hi[k] = mid
            val[k] = v1
            err[k] = e1
            m += 1
            total = 0.0
            total_err = 0.0
            for i in range(m):
                total += val[i]
                total_err += err[i]
        return total, total_err, 0

    return quad


# ---------------------------------------------------------------------------
# Python layer: law objects (validation, defaults, parameter arrays)
# ---------------------------------------------------------------------------


class Law:
    """Base class of friction laws μ(I).

    Attributes
    ----------
    params : ndarray
        The compiled parameter array passed to the kernels.
    I_ref : float
        The constant ``I_o`` of the paper's scaling ``λ = φ² d² / (I_o² g cos θ)``
        (Sect. 4.1), so that ``I = I_ref / sqrt(Y)``.
    tan_range : (float, float)
        Open interval of ``tan θ`` in which a steady flow exists:
        ``(μ(I = 0), μ(I -> ∞))``.
    """

    params: np.ndarray
    I_ref: float
    tan_range: tuple
    kernels = None  # set by physics for custom laws

    def mu_of_I(self, I):
        raise NotImplementedError

    def __repr__(self):
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self._fields().items())})"

    def _fields(self):
        return {}


class JopLaw(Law):
    """Jop, Forterre & Pouliquen law ``μ(I) = μs + (μ2 - μs) / (I0 / I + 1)`` (Eq. 31).

    Parameters
    ----------
    mu_s, mu_2 : float
        Static and limiting friction coefficients, ``0 <= mu_s < mu_2``.
        Defaults 0.38 and 0.64 (the paper's values).
    I0 : float
        Inertial number scale, default 0.28.
    """

    def __init__(self, mu_s=0.38, mu_2=0.64, I0=0.28):
        self.mu_s = check_number("mu_s", mu_s, nonneg=True)
        self.mu_2 = check_number("mu_2", mu_2, positive=True)
        self.I0 = check_number("I0", I0, positive=True)
        if self.mu_2 <= self.mu_s:
            raise ValueError(f"mu_2 must be > mu_s, got mu_s={self.mu_s!r}, mu_2={self.mu_2!r}")
        self.params = np.array([KIND_JOP, self.mu_s, self.mu_2, self.I0])
        self.I_ref = self.I0
        self.tan_range = (self.mu_s, self.mu_2)

    def mu_of_I(self, I):
        I = np.asarray(I, dtype=float)
        return self.mu_s + (self.mu_2 - self.mu_s) * I / (self.I0 + I)

    def _fields(self):
        return {"mu_s": self.mu_s, "mu_2": self.mu_2, "I0": self.I0}


class LinearLaw(Law):
    """Linear law ``μ(I) = μs + b I`` (no upper bound: any ``tan θ > μs`` flows).

    Parameters
    ----------
    mu_s : float
        Static friction, ``>= 0``.
    b : float
        Slope, ``> 0``.
    I_ref : float
        Scaling constant ``I_o`` of Sect. 4.1 (arbitrary; results do not depend on it).
    """

    def __init__(self, mu_s=0.38, b=1.0, I_ref=1.0):
        self.mu_s = check_number("mu_s", mu_s, nonneg=True)
        self.b = check_number("b", b, positive=True)
        self.I_ref = check_number("I_ref", I_ref, positive=True)
        self.params = np.array([KIND_LINEAR, self.mu_s, self.b, self.I_ref])
        self.tan_range = (self.mu_s, math.inf)

    def mu_of_I(self, I):
        return self.mu_s + self.b * np.asarray(I, dtype=float)

    def _fields(self):
        return {"mu_s": self.mu_s, "b": self.b, "I_ref": self.I_ref}


class CustomLaw(Law):
    """A user-supplied monotone law, given as compiled functions.

    Parameters
    ----------
    mu : numba.njit function ``mu(I, params) -> float``
    dmu_dI : numba.njit function ``dmu_dI(I, params) -> float``, ``> 0``
    params : array_like of float
        Parameters passed to both functions.
    I_ref : float
        Scaling constant ``I_o`` (Sect. 4.1).
    mu_inf : float, optional
        ``μ(I -> ∞)``; by default ``mu(1e300, params)``.  May be ``inf``.
    d2mu_dI2 : numba.njit function ``d2mu_dI2(I, params) -> float``, optional
        ``d²μ/dI²``.  Needed for the rough wall: the wall-tangency shooting uses the
        sensitivities of the iso-velocity lines (variational equations), whose Jacobian
        contains it.

    Notes
    -----
    ``J(Y)`` is evaluated by compiled adaptive Gauss–Kronrod quadrature of
    ``-∫_0^sqrt(Y) u³ I μ'(I) du`` with ``I = I_ref / u``.  The kernels for a custom
    law are compiled on first use in each process (numba cannot cache code that
    calls a function object supplied at run time).
    """

    def __init__(self, mu, dmu_dI, params=(), I_ref=1.0, mu_inf=None, d2mu_dI2=None):
        funcs = (mu, dmu_dI) + (() if d2mu_dI2 is None else (d2mu_dI2,))
        if not all(isinstance(f, numba.core.registry.CPUDispatcher) for f in funcs):
            raise TypeError("mu, dmu_dI and d2mu_dI2 must be numba.njit functions f(I, params)")
        self.mu = mu
        self.dmu_dI = dmu_dI
        self.d2mu_dI2 = d2mu_dI2
        self.params = np.ascontiguousarray(params, dtype=float).ravel()
        if not np.all(np.isfinite(self.params)):
            raise ValueError("params must be finite")
        self.I_ref = check_number("I_ref", I_ref, positive=True)
        try:
            mu0 = float(mu(0.0, self.params))
            d1 = float(dmu_dI(1.0, self.params))
            mu_big = float(mu(1e300, self.params)) if mu_inf is None else float(mu_inf)
            if d2mu_dI2 is not None:
                float(d2mu_dI2(1.0, self.params))
        except Exception as exc:  # numba typing errors and the like
            raise TypeError(f"the law functions cannot be called as f(I, params): {exc}") from exc
        if not math.isfinite(mu0) or not d1 > 0.0:
            raise ValueError("a custom law must have a finite mu(0) and dmu_dI > 0")
        if not mu_big > mu0:
            raise ValueError("a custom law must be increasing: mu(inf) > mu(0)")
        self.tan_range = (mu0, mu_big)

    def mu_of_I(self, I):
        return np.vectorize(lambda x: self.mu(float(x), self.params))(I)


def law_from_options(mu_s=None, mu_2=None, I0=None):
    """The Jop law with the paper's defaults for any option left as None."""
    kw = {}
    if mu_s is not None:
        kw["mu_s"] = mu_s
    if mu_2 is not None:
        kw["mu_2"] = mu_2
    if I0 is not None:
        kw["I0"] = I0
    return JopLaw(**kw)
