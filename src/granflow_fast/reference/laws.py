"""Friction laws μ(I) for the scipy reference, as functions of the reduced depth Y.

de Ryck et al. (Sect. 4.1) scale lengths by
``λ = φ²(h) d² / (I_o² g cos θ)``, so that the inertial number depends on the
reduced depth only, ``I = I_o / sqrt(Y)``, and a law ``μ(I)`` is used as
``μ(Y) = μ(I_o / sqrt(Y))``.  The characteristic method needs, besides μ(Y),

.. math::

    \\mu_Y = \\frac{d\\mu}{dY} = -\\frac{I}{2Y}\\frac{d\\mu}{dI}, \\qquad
    J(Y) = \\int_0^Y \\hat Y^2 \\mu_Y(\\hat Y)\\, d\\hat Y \\le 0,

(``J`` is the integral of Eq. 26; ``D(H) = -2 J(H) = ∫_0^H Y I dμ/dI dY`` is the
denominator of Eq. 28, corrected).  In the variable ``u = sqrt(Y)``

.. math::

    J(Y) = -\\int_0^{\\sqrt Y} u^3\\, I \\frac{d\\mu}{dI}\\Big|_{I = I_o/u} du,

whose integrand is smooth at ``u = 0`` for the laws used here; the generic law
integrates it with :func:`scipy.integrate.quad`.

This module is plain numpy/scipy (no numba): it is the slow, independent
implementation against which the compiled :mod:`granflow_fast.rheology` is checked.
All functions of ``Y`` accept scalars or arrays and return float64 values.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize
from scipy.special import roots_legendre

__all__ = ["FrictionLaw", "Jop", "Linear", "Generic"]

#: Gauss–Legendre nodes used for the Jop integral where the closed form cancels.
#: On ``[0, u]`` with ``u <= JOP_GL_UMAX`` the integrand ``t⁴/(1+t)²`` has its
#: pole at ``t = -1``, outside the Bernstein ellipse of parameter
#: ``ρ >= 2 + sqrt(3)``; the error of an n-node rule is ``O(ρ^-2n) < 1e-22``.
JOP_GL_NODES = 20
#: Above this ``u = sqrt(Y)`` the closed form of the Jop integral is used; there
#: it loses at most ~6 eps relative (its largest term is ~6x the result at u=2).
JOP_GL_UMAX = 2.0
#: Relative tolerance of the scipy.integrate.quad evaluation of J (generic law).
GENERIC_QUAD_EPSREL = 1e-13
#: Subinterval limit of that quadrature.
GENERIC_QUAD_LIMIT = 200

_GL_X, _GL_W = roots_legendre(JOP_GL_NODES)
# Map the rule to [0, 1].
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def _jop_G(u):
    """``G(u) = ∫_0^u t⁴/(1+t)² dt`` to full double precision, for u >= 0.

    With ``v = 1 + t`` the integrand is ``v² - 4v + 6 - 4/v + 1/v²``, whence the
    closed form ``u³/3 - u² + 3u + u/(1+u) - 4 log(1+u)``.  Its terms cancel down
    to ``G ~ u⁵/5`` at small u, so for ``u <= JOP_GL_UMAX`` a fixed
    Gauss–Legendre rule is used instead (see :data:`JOP_GL_NODES`).
    """
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    small = u <= JOP_GL_UMAX
    us = u[small]
    t = us[..., None] * _GL_X
    out[small] = us * np.sum(_GL_W * t**4 / (1.0 + t) ** 2, axis=-1)
    ul = u[~small]
    out[~small] = ul**3 / 3.0 - ul**2 + 3.0 * ul + ul / (1.0 + ul) - 4.0 * np.log1p(ul)
    return out


def _as_float(x, like):
    """Return a Python float for scalar input, else the array."""
    return float(x) if np.ndim(like) == 0 else x


class FrictionLaw:
    """Base class: a friction law ``μ(I)`` seen through ``I = I0 / sqrt(Y)``.

    Subclasses implement :meth:`mu_of_I`, :meth:`dmu_dI` and may override the
    functions of ``Y`` with closed forms.

    Attributes
    ----------
    I0 : float
        The constant ``I_o`` of the scaling of Sect. 4.1 (``I = I0/sqrt(Y)``); it
        enters the physical velocity scale ``C = (I0/d) sqrt(g cos θ / H*)``
        (Eq. 37).
    mu_s : float
        ``μ(I → 0) = μ(Y → ∞)``, the lowest slope ``tan θ`` with a flow.
    mu_2 : float
        ``μ(I → ∞) = μ(Y = 0)``, the largest slope with a Bagnold zone; may be inf.
    """

    name = "law"
    I0 = 1.0
    mu_s = 0.0
    mu_2 = math.inf

    # -- the law in I -------------------------------------------------------
    def mu_of_I(self, I):
        """Friction coefficient μ(I)."""
        raise NotImplementedError

    def dmu_dI(self, I):
        """Derivative dμ/dI."""
        raise NotImplementedError

    # -- the law in Y -------------------------------------------------------
    def mu(self, Y):
        """μ(Y) = μ(I0 / sqrt(Y)) (Sect. 4.1)."""
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            I = self.I0 / np.sqrt(Y)
        return _as_float(self.mu_of_I(I), Y)

    def dmu_dY(self, Y):
        """μ_Y = dμ/dY = -(I/(2Y)) dμ/dI."""
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            I = self.I0 / np.sqrt(Y)
            return _as_float(-0.5 * I * self.dmu_dI(I) / Y, Y)

    def Ymu_Y(self, Y):
        """``Y μ_Y = -(I dμ/dI)/2``, finite where μ_Y alone may not be (Y → 0)."""
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            I = self.I0 / np.sqrt(Y)
        return _as_float(-0.5 * I * self.dmu_dI(I), Y)

    def excess(self, Y, tan_theta):
        """``μ(Y) - tan θ``; overridden where a cancellation-free form exists."""
        return self.mu(Y) - tan_theta

    def J(self, Y):
        """``J(Y) = ∫_0^Y Ŷ² μ_Y dŶ`` (Eq. 26) by :func:`scipy.integrate.quad` in u=√Y."""

        def integrand(u):
            I = self.I0 / u
            return -(u**3) * I * self.dmu_dI(I)

        def one(y):
            if y == 0.0:
                return 0.0
            val, _ = integrate.quad(
                integrand,
                0.0,
                math.sqrt(y),
                epsabs=0.0,
                epsrel=GENERIC_QUAD_EPSREL,
                limit=GENERIC_QUAD_LIMIT,
            )
            return val

        Y = np.asarray(Y, dtype=float)
        out = np.vectorize(one, otypes=[float])(Y)
        return _as_float(out, Y)

    def D(self, H):
        """``D(H) = -2 J(H) = ∫_0^H Y I dμ/dI dY > 0``, denominator of Eq. 28 (corrected)."""
        return -2.0 * self.J(H)

    # -- slope range --------------------------------------------------------
    def admits_steady_flow(self, tan_theta):
        """Whether the fixed point H* of Eq. 30 exists: ``mu_s < tan θ < mu_2``."""
        return bool(self.mu_s < tan_theta < self.mu_2)

    def H_c(self, tan_theta):
        """Depth where ``μ(H_c) = tan θ``: H* > H_c (B* < 0 below it, Eq. 28).

        Generic version: :func:`scipy.optimize.brentq` in ``log Y`` (μ decreases
        with Y when dμ/dI > 0).
        """
        f = lambda z: self.mu(math.exp(z)) - tan_theta  # noqa: E731
        lo, hi = -10.0, 10.0
        while f(lo) < 0.0:
            lo *= 2.0
        while f(hi) > 0.0:
            hi *= 2.0
        return math.exp(optimize.brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps))

    def __repr__(self):
        return f"{type(self).__name__}({self._params()})"

    def _params(self):
        return ""


class Jop(FrictionLaw):
    """Jop et al. law, Eq. 31: ``μ(Y) = μs + Δμ / (sqrt(Y) + 1)``, ``Δμ = μ2 - μs``.

    In terms of I it is ``μ(I) = μs + Δμ / (I0/I + 1)``, and

    .. math::

        \\mu_Y = -\\frac{\\Delta\\mu}{2\\sqrt Y(\\sqrt Y + 1)^2}, \\qquad
        J(Y) = -\\Delta\\mu \\int_0^{\\sqrt Y} \\frac{u^4}{(1+u)^2} du .

    Parameters
    ----------
    mu_s, mu_2 : float
        Static and limiting friction coefficients (0.38 and 0.64 in Sect. 4.2).
    I0 : float
        Inertial number scale (0.28 in Sect. 4.2.1).
    """

    name = "jop"

    def __init__(self, mu_s=0.38, mu_2=0.64, I0=0.28):
        if not mu_2 > mu_s:
            raise ValueError("need mu_2 > mu_s")
        self.mu_s = float(mu_s)
        self.mu_2 = float(mu_2)
        self.I0 = float(I0)
        self.dmu = self.mu_2 - self.mu_s

    def _params(self):
        return f"mu_s={self.mu_s}, mu_2={self.mu_2}, I0={self.I0}"

    def mu_of_I(self, I):
        I = np.asarray(I, dtype=float)
        with np.errstate(divide="ignore"):
            return _as_float(self.mu_s + self.dmu / (self.I0 / I + 1.0), I)

    def dmu_dI(self, I):
        I = np.asarray(I, dtype=float)
        return _as_float(self.dmu * self.I0 / (self.I0 + I) ** 2, I)

    def mu(self, Y):
        Y = np.asarray(Y, dtype=float)
        return _as_float(self.mu_s + self.dmu / (np.sqrt(Y) + 1.0), Y)

    def dmu_dY(self, Y):
        Y = np.asarray(Y, dtype=float)
        r = np.sqrt(Y)
        with np.errstate(divide="ignore"):
            return _as_float(-0.5 * self.dmu / (r * (r + 1.0) ** 2), Y)

    def Ymu_Y(self, Y):
        Y = np.asarray(Y, dtype=float)
        r = np.sqrt(Y)
        return _as_float(-0.5 * self.dmu * r / (r + 1.0) ** 2, Y)

    def excess(self, Y, tan_theta):
        # Δμ/(√Y+1) - (tanθ - μs): one subtraction of two positive numbers, the
        # intrinsic one; μ(Y) - tanθ would round μ(Y) first.
        Y = np.asarray(Y, dtype=float)
        return _as_float(self.dmu / (np.sqrt(Y) + 1.0) - (tan_theta - self.mu_s), Y)

    def J(self, Y):
        Y = np.asarray(Y, dtype=float)
        return _as_float(-self.dmu * _jop_G(np.sqrt(Y)), Y)

    def H_c(self, tan_theta):
        """``sqrt(H_c) = Δμ/(tan θ - μs) - 1`` (positive for μs < tan θ < μ2)."""
        r = self.dmu / (tan_theta - self.mu_s) - 1.0
        return r * r if r > 0.0 else 0.0


class Linear(FrictionLaw):
    """Linear law ``μ(I) = μs + b I``, i.e. ``μ(Y) = μs + b I_ref / sqrt(Y)``.

    .. math::

        \\mu_Y = -\\frac{b I_{ref}}{2 Y^{3/2}}, \\qquad
        J(Y) = -\\frac{b I_{ref}}{3} Y^{3/2}, \\qquad \\mu(0) = \\infty .

    The fixed point of Eq. 30 has the closed form
    ``sqrt(H*) = 4 b I_ref / (3 (tan θ - μs))``.

    Parameters
    ----------
    mu_s, b : float
        Static friction and slope of the law.
    I_ref : float
        The arbitrary constant ``I_o`` of the scaling of Sect. 4.1 (physical
        results do not depend on it).
    """

    name = "linear"

    def __init__(self, mu_s=0.38, b=1.0, I_ref=1.0):
        if not b > 0:
            raise ValueError("need b > 0")
        self.mu_s = float(mu_s)
        self.b = float(b)
        self.I0 = float(I_ref)
        self.mu_2 = math.inf

    @property
    def I_ref(self):
        return self.I0

    def _params(self):
        return f"mu_s={self.mu_s}, b={self.b}, I_ref={self.I0}"

    def mu_of_I(self, I):
        I = np.asarray(I, dtype=float)
        return _as_float(self.mu_s + self.b * I, I)

    def dmu_dI(self, I):
        I = np.asarray(I, dtype=float)
        return _as_float(np.full_like(I, self.b), I)

    def mu(self, Y):
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            return _as_float(self.mu_s + self.b * self.I0 / np.sqrt(Y), Y)

    def dmu_dY(self, Y):
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            return _as_float(-0.5 * self.b * self.I0 / Y**1.5, Y)

    def Ymu_Y(self, Y):
        Y = np.asarray(Y, dtype=float)
        with np.errstate(divide="ignore"):
            return _as_float(-0.5 * self.b * self.I0 / np.sqrt(Y), Y)

    def J(self, Y):
        Y = np.asarray(Y, dtype=float)
        return _as_float(-self.b * self.I0 * Y**1.5 / 3.0, Y)

    def H_c(self, tan_theta):
        """``sqrt(H_c) = b I_ref / (tan θ - μs)``."""
        r = self.b * self.I0 / (tan_theta - self.mu_s)
        return r * r

    def H_star_exact(self, tan_theta):
        """Closed-form fixed point ``sqrt(H*) = 4 b I_ref / (3 (tan θ - μs))``."""
        r = 4.0 * self.b * self.I0 / (3.0 * (tan_theta - self.mu_s))
        return r * r


class Generic(FrictionLaw):
    """Any law given by Python callables ``μ(I)`` and ``dμ/dI``.

    ``μ(Y) = mu(I_ref / sqrt(Y))``, ``μ_Y = -(I/(2Y)) dmu_dI(I)``, and ``J`` by
    :func:`scipy.integrate.quad` in ``u = sqrt(Y)`` (see the module docstring).

    Parameters
    ----------
    mu, dmu_dI : callable
        ``mu(I)`` and its derivative, vectorised over numpy arrays; dμ/dI > 0.
    I_ref : float
        The constant ``I_o`` of the scaling (and of the velocity scale, Eq. 37).
    mu_s, mu_2 : float, optional
        ``μ(I → 0)`` and ``μ(I → ∞)``; default ``mu(0.0)`` and ``mu(inf)``.
    name : str, optional
    """

    def __init__(self, mu, dmu_dI, I_ref=1.0, mu_s=None, mu_2=None, name="generic"):
        self._mu = mu
        self._dmu_dI = dmu_dI
        self.I0 = float(I_ref)
        self.name = name
        with np.errstate(all="ignore"):
            self.mu_s = float(mu(0.0)) if mu_s is None else float(mu_s)
            self.mu_2 = float(mu(np.inf)) if mu_2 is None else float(mu_2)
        if math.isnan(self.mu_2):
            raise ValueError("mu(inf) is nan: pass mu_2 explicitly")

    def _params(self):
        return f"name={self.name!r}, I_ref={self.I0}, mu_s={self.mu_s}, mu_2={self.mu_2}"

    def mu_of_I(self, I):
        I = np.asarray(I, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return _as_float(np.asarray(self._mu(I), dtype=float), I)

    def dmu_dI(self, I):
        I = np.asarray(I, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return _as_float(np.asarray(self._dmu_dI(I), dtype=float), I)
