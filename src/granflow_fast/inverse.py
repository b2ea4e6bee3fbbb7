"""The inverse solve: the slope that carries a given total flux.

An experiment sets the flux and the channel; the slope follows.  :func:`solve_for_flux` finds
``θ`` with ``Q(θ) = Q`` by Brent's method (:func:`scipy.optimize.brentq`, safeguarded
bracketing) on the forward solve :func:`granflow_fast.api.solve_channel`, and returns the
forward result at that slope.
"""

from __future__ import annotations

import math


from . import api
from . import results as res
from ._validate import check_number

#: The slopes searched: ``tan θ`` from ``μs + EDGE (μ2 - μs)`` to ``μ2 - EDGE (μ2 - μs)``,
#: the range over which the forward solve is tested (``1e-4`` from either end for the Jop
#: law of the paper).
EDGE = 1e-4 / 0.26
#: Tolerance on ``tan θ`` of the root (absolute).  ``ln Q`` rises by O(10-1000) per unit
#: ``tan θ``, so the forward solve's relative error (~1e-8) moves the root by less than this.
XTOL_TAN = 1e-13


class _Stop(Exception):
    """A forward solve that did not succeed: its result ends the search."""

    def __init__(self, result):
        super().__init__(result.message)
        self.result = result


def solve_for_flux(Q, *, law=None, wall="rough", mu_w=None, rtol=None, profiles=True,
                   **channel):
    """The steady flow whose total volume flux ``Q = 2a q`` is given.

    Parameters
    ----------
    Q : float
        Total volume flux [m³/s], > 0.
    law, wall, mu_w, rtol, profiles
        As for :func:`~granflow_fast.api.solve_channel`.
    **channel
        ``half_width``, ``diameter``, ``g``, ``solid_fraction``, ``layer_depth`` as for
        :func:`~granflow_fast.api.solve_channel`.

    Returns
    -------
    ChannelResult
        ``solve_channel(θ, ...)`` at the root ``θ`` (the same numbers as the forward solve
        there).  ``status == "no_steady_flow"`` (``theta_deg`` NaN) when no slope of the
        solved range ``tan θ ∈ (μs, μ2)``, ``EDGE`` from either end, carries ``Q``; a
        forward solve that fails or finds no steady flow during the search is returned as
        it is.

    Notes
    -----
    For the rough and Coulomb walls ``Q(θ)`` increases with the slope (tests/test_inverse.py
    checks it on a grid): it vanishes as ``tan θ -> μs`` and grows without bound as
    ``tan θ -> μ2``.  The no-slip flux rises to a maximum and falls towards μ2 (Fig. 7), so
    a Q below the maximum is carried by two slopes: the search is then on the rising branch,
    up to the maximum found by :func:`scipy.optimize.minimize_scalar`, and returns the gentler
    slope.  The root is bracketed by
    the ends of the range and found by Brent's method on ``ln Q(θ) - ln Q`` in ``tan θ``, to
    ``XTOL_TAN``; the search runs without profiles, the final solve with ``profiles``.
    """
    Q = check_number("Q", Q, positive=True)
    law = api._resolve_law(law)
    lo, hi = law.tan_range
    span = (hi - lo) if math.isfinite(hi) else 1.0
    t_lo, t_hi = lo + EDGE * span, (hi - EDGE * span) if math.isfinite(hi) else 10.0
    kw = dict(law=law, wall=wall, mu_w=mu_w, rtol=rtol, **channel)
    # the forward solve validates everything else; a bad input raises here, before any search
    first = api.solve_channel(math.degrees(math.atan(t_lo)), profiles=False, **kw)

    memo = {t_lo: first}  # brentq evaluates the bracket's ends again

    def residual(t):
        r = memo.get(t)
        if r is None:
            r = memo[t] = api.solve_channel(math.degrees(math.atan(t)), profiles=False, **kw)
        if r.status not in (res.OK, res.REACHES_BOTTOM):
            raise _Stop(r)
        return math.log(r.Q / Q)

    try:
        f_lo = residual(t_lo)
        if f_lo > 0.0:
            return _no_slope(first, Q, f"the flux at the gentlest slope is {Q * math.exp(f_lo):.6g}")
        if wall == "no-slip":
            # the no-slip flux peaks and falls towards μ2 (Fig. 7): the rising branch
            t_hi = _peak(residual, t_lo, t_hi)
        t_hi = _bracket(residual, t_lo, t_hi)
        if t_hi is None:
            return _no_slope(first, Q, "it exceeds the flux at the steepest slope solved")
        from scipy.optimize import brentq  # here: scipy.optimize costs ~1 s of import

        t = brentq(residual, t_lo, t_hi, xtol=XTOL_TAN, rtol=4.0 * 2.0**-52)
    except _Stop as stop:
        return stop.result
    return api.solve_channel(math.degrees(math.atan(t)), profiles=profiles, **kw)


def _peak(residual, t_lo, t_hi):
    """The slope of the largest flux (the no-slip Q(θ) has one maximum below μ2)."""
    from scipy.optimize import minimize_scalar

    res_ = minimize_scalar(lambda t: -residual(t), bounds=(t_lo, t_hi), method="bounded",
                           options={"xatol": 1e-10})
    return float(res_.x)


def _bracket(residual, t_lo, t_hi):
    """An upper end ``t <= t_hi`` with ``residual(t) >= 0``, or None.

    Where the forward solve at ``t_hi`` finds no steady flow (a weak Coulomb wall: no finite
    depth at steep slopes), bisect towards the steepest slope that has one.
    """
    t_ok = t_lo
    t = t_hi
    for _ in range(60):
        try:
            if residual(t) >= 0.0:
                return t
            t_ok = t
            if t == t_hi:
                return None
        except _Stop as stop:
            if stop.result.status != res.NO_STEADY_FLOW:
                raise
            t_hi = t
        if t_hi - t_ok <= XTOL_TAN:
            return None
        t = 0.5 * (t_ok + t_hi)
    return None


def _no_slope(r, Q, why):
    nan = math.nan
    return res.ChannelResult(
        status=res.NO_STEADY_FLOW,
        message=(f"no slope in the solved range (tan(theta) within {EDGE:.3g} (mu_2 - mu_s) "
                 f"of mu_s and mu_2) carries Q = {Q:.6g} m^3/s: {why}"),
        wall=r.wall, theta_deg=nan, tan_theta=nan, H_star=nan, psi_star=nan,
        B_max_at_H_star=nan, h_bagnold=nan, h_bagnold_over_a=nan, L_theta=nan,
        surface_slope=nan, v_max=nan, q=nan, q_paper=nan, half_width=r.half_width,
        diameter=r.diameter, g=r.g, rtol=r.rtol, nfev=0, mu_w=r.mu_w,
        solid_fraction=r.solid_fraction, law=r.law)
