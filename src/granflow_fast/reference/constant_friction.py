"""Constant friction (de Ryck et al., Sect. 3): the dead-zone line, by scipy.

With a constant friction coefficient μ and ``R = tan θ / μ``, the iso-velocity
line from the axis point ``(0, h)`` obeys, in ``X = x/h``, ``Y = y/h``
(Eqs. 10–11),

.. math::

    \\frac{dX}{ds} = Y\\cos\\alpha, \\qquad \\frac{dY}{ds} = -Y\\sin\\alpha, \\qquad
    \\frac{d\\alpha}{ds} = R - \\cos\\alpha, \\qquad (X, Y, \\alpha)(0) = (0, 1, 0).

For ``R > 1`` it is the cycloid of Eqs. 12–13, ``k = sqrt(R² - 1)``,

.. math::

    X = \\frac{s + (R/k)\\sin ks}{1 + R}, \\qquad Y = \\frac{R + \\cos ks}{1 + R},

which turns vertical (``α = π/2``) at ``ks = arccos(-1/R)``, where
``X_t = (1 + arccos(-1/R)/k)/(1 + R)`` and ``Y_t = 1 - 1/R``; the line touches
the walls ``x = ±a`` there when ``h = Λ a`` with ``Λ = 1/X_t`` (Eq. 14).  The
depth of the contact point, scaled by ``a``, is ``Λ Y_t = Λ (1 - 1/R)``; the
paper prints ``a (1 - 1/R)`` for it (end of Sect. 3), which drops the factor Λ.

Along the line ``dX/ds = R Y + 1 - R`` (Eq. 35 with h = 1): the solver checks
this first integral before it returns.

For ``R <= 1`` the line bends downwards and never turns vertical: there is no
steady flow (``w = 0`` everywhere).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import OptimizeResult

__all__ = [
    "MESSAGES",
    "Lambda_exact",
    "X_t_exact",
    "Y_t_exact",
    "s_t_exact",
    "cycloid",
    "trace_constant_friction",
]

#: Status table (values are the messages).
MESSAGES = {
    "ok": "The line turned vertical (alpha = pi/2): dead-zone depth found.",
    "no_steady_flow": "R <= 1: the line bends downwards and never turns vertical; no steady flow.",
    "failed": "The integration failed before alpha reached pi/2.",
}

#: Arc-parameter span used to show the downward line when R <= 1.
S_MAX_NO_FLOW = 50.0
#: Depth (in units of h) at which the downward line (R <= 1) is stopped.
Y_DEEP = 10.0


def _k(R):
    """``k = sqrt(R² - 1)`` as ``sqrt((R-1)(R+1))``: exact as R -> 1+."""
    R = np.asarray(R, dtype=float)
    return np.sqrt((R - 1.0) * (R + 1.0))


def s_t_exact(R):
    """Arc parameter where α = π/2: ``s_t = arccos(-1/R)/k`` (Eqs. 12–13)."""
    R = np.asarray(R, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(R > 1.0, np.arccos(-1.0 / R) / _k(R), np.nan)
    return float(out) if out.ndim == 0 else out


def X_t_exact(R):
    """``X`` where α = π/2: ``(1 + arccos(-1/R)/k)/(1 + R)`` (Eq. 12); nan for R <= 1."""
    R = np.asarray(R, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(R > 1.0, (1.0 + np.arccos(-1.0 / R) / _k(R)) / (1.0 + R), np.nan)
    return float(out) if out.ndim == 0 else out


def Y_t_exact(R):
    """``Y`` where α = π/2: ``1 - 1/R`` (Eq. 13); nan for R <= 1."""
    R = np.asarray(R, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(R > 1.0, (R - 1.0) / R, np.nan)
    return float(out) if out.ndim == 0 else out


def Lambda_exact(R):
    """Dead-zone depth over the half-width, Eq. 14.

    .. math::

        \\Lambda = \\frac{1 + R}{1 + \\arccos(-1/R)/k}
                 = \\frac{(1 + R)\\, k}{k + \\arccos(-1/R)}, \\qquad k = \\sqrt{(R-1)(R+1)}.

    The second form is used: it has no ``inf/inf`` as ``R -> 1+``, where
    ``Λ ~ 2 sqrt(2 (R - 1)) / π -> 0``.

    Parameters
    ----------
    R : float or array_like
        ``tan θ / μ``.

    Returns
    -------
    float or ndarray
        Λ, nan where ``R <= 1`` (no steady flow).
    """
    R = np.asarray(R, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = _k(R)
        out = np.where(R > 1.0, (1.0 + R) * k / (k + np.arccos(-1.0 / R)), np.nan)
    return float(out) if out.ndim == 0 else out


def cycloid(s, R):
    """The analytic line of Eqs. 12–13 at arc parameter ``s`` (R > 1).

    Returns
    -------
    X, Y, alpha : ndarray
        ``alpha`` from ``tan α = -(dY/ds)/(dX/ds)`` with ``dX/ds = (1 + R cos ks)/(1+R)``
        and ``dY/ds = -k sin ks/(1+R)``.
    """
    s = np.asarray(s, dtype=float)
    k = float(_k(R))
    ks = k * s
    X = (s + R * np.sin(ks) / k) / (1.0 + R)
    Y = (R + np.cos(ks)) / (1.0 + R)
    alpha = np.arctan2(k * np.sin(ks), 1.0 + R * np.cos(ks))
    return X, Y, alpha


def _rhs(s, z, R):
    """Eqs. 10–11; state ``z = (X, Y, α)``."""
    X, Y, a = z
    return [Y * math.cos(a), -Y * math.sin(a), R - math.cos(a)]


def trace_constant_friction(R, rtol=1e-10, atol=1e-12, method="RK45", dense_output=True):
    """Integrate the constant-friction line (Eqs. 10–11) with scipy until α = π/2.

    Parameters
    ----------
    R : float
        ``tan θ / μ``.
    rtol, atol : float
        Tolerances passed to :func:`scipy.integrate.solve_ivp`.  ``atol`` matters
        as ``R -> 1+``, where ``Y_t = 1 - 1/R`` is small.
    method : str
        solve_ivp method ("RK45", "DOP853", ...).
    dense_output : bool
        Keep the continuous solution in ``sol``.

    Returns
    -------
    OptimizeResult
        A dict with attribute access: ``Lambda`` (= 1/X_t, Eq. 14), ``X_t``,
        ``Y_t``, ``s_t``, ``alpha_t``, ``wall_depth_over_a`` (= Λ Y_t),
        ``nfev``, ``t`` (s), ``y`` (shape (3, n): X, Y, α), ``sol``,
        ``first_integral_residual`` (max over the steps of
        ``|Y cos α - (R Y + 1 - R)|``, Eq. 35), ``status`` (a key of
        :data:`MESSAGES`), ``message`` and ``success``.

    Notes
    -----
    For ``R <= 1`` the line is integrated over ``s <= S_MAX_NO_FLOW`` (or until
    ``Y = Y_DEEP``) to show it descending; ``status = "no_steady_flow"`` and the
    dead-zone scalars are nan.
    """
    R = float(R)
    no_flow = not R > 1.0

    def turned(s, z, R):
        return z[2] - 0.5 * math.pi

    turned.terminal = True
    turned.direction = 1.0

    def deep(s, z, R):
        return z[1] - Y_DEEP

    deep.terminal = True
    deep.direction = 1.0

    if no_flow:
        s_end = S_MAX_NO_FLOW
    else:
        # The event ends the run; the span only has to exceed s_t.
        s_end = 2.0 * float(s_t_exact(R)) + 10.0
    sol = solve_ivp(
        _rhs,
        (0.0, s_end),
        [0.0, 1.0, 0.0],
        method=method,
        rtol=rtol,
        atol=atol,
        events=[turned, deep],
        args=(R,),
        dense_output=dense_output,
    )
    X, Y, a = sol.y
    residual = float(np.max(np.abs(Y * np.cos(a) - (R * Y + 1.0 - R))))
    out = OptimizeResult(
        R=R,
        nfev=sol.nfev,
        t=sol.t,
        y=sol.y,
        sol=sol.sol,
        first_integral_residual=residual,
        Lambda=math.nan,
        X_t=math.nan,
        Y_t=math.nan,
        s_t=math.nan,
        alpha_t=math.nan,
        wall_depth_over_a=math.nan,
    )
    if no_flow:
        status = "no_steady_flow"
    elif sol.t_events[0].size == 1:
        status = "ok"
        X_t, Y_t, alpha_t = sol.y_events[0][0]
        out.update(
            X_t=float(X_t),
            Y_t=float(Y_t),
            s_t=float(sol.t_events[0][0]),
            alpha_t=float(alpha_t),
            Lambda=1.0 / float(X_t),
            wall_depth_over_a=float(Y_t) / float(X_t),
        )
    else:
        status = "failed"
    out.update(status=status, message=MESSAGES[status], success=status == "ok")
    return out
