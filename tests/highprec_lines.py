"""30-digit quantities of single iso-velocity lines with a general B (tests only).

Complements :mod:`highprec` (which covers the Bagnold line B = B*): the wall-tangency
point of the line from ``(0, H)`` for any ``B < B*(H)``, by quadrature of the first
integral (Eqs. 26–27) and a bracketing root finder — no ODE.  Also the *printed* forms of
Eqs. 25 and 28, to show that they disagree with Eqs. 22–24 (docs/paper-notes.md §2–3).
"""

import mpmath as mp

import highprec as hp

mpf = mp.mpf


def _F(Y, H, t, B, law):
    """Eq. 26: dX/ds on the line from (0, H)."""
    return (Y - H) * t + 2 * B / H * (hp.J(Y, law) - hp.J(H, law)) + law.mu(H) * H


def tangency(H, t, B, law, dps=30):
    """``(X_t, Y_t)`` where the line from ``(0, H)`` with parameter B has ``dX/ds = 0`` (α = π/2).

    ``Y_t`` is the root of Eq. 26 in ``(0, H)``; ``X_t = ∫_{Y_t}^H F / sqrt(μ²Y² - F²) dY``
    (Eq. 27), split geometrically towards ``Y = H``, where the integrand is singular (like
    ``1/sqrt(H - Y)``, or nearly ``1/(H - Y)`` when B is close to B_max).
    """
    with mp.workdps(dps):
        H, t, B = mpf(H), mpf(t), mpf(B)
        F = lambda Y: _F(Y, H, t, B, law)  # noqa: E731
        if F(mpf(0)) >= 0:
            raise ValueError("B >= B*: the line reaches the surface, no tangency")
        # F > 0 near H (F(H) = μH), F(0) < 0: bracket the last sign change from above
        lo, hi = mpf(0), H
        Y_t = mp.findroot(F, (lo, hi), solver="anderson")
        # Y = H - v²: the integrand 2vF/sqrt(μ²Y² - F²) is bounded at v = 0; near B_max it
        # varies on the scale v ~ sqrt(B_max - B), hence the geometric split points
        v_max = mp.sqrt(H - Y_t)

        def g(v):
            # the integrand is smooth and bounded at v = 0; nodes closer than 1e-12 v_max
            # (which round Y to H at 30 digits) take the value at 1e-12 v_max
            v = max(v, v_max * mpf(10) ** -12)
            Y = H - v * v
            FY = F(Y)
            return 2 * v * FY / mp.sqrt((law.mu(Y) * Y) ** 2 - FY**2)

        pts = [mpf(0)] + [v_max * mpf(10) ** (-k) for k in range(8, 0, -1)] + [v_max]
        X_t = mp.quad(g, pts)
        return X_t, Y_t


def B_star_printed(H, t, law):
    """Eq. 28 as printed: ``H² (tanθ - μ(H)) / ∫_0^H Y (dμ/dI) dY`` (Jop law, I = I0/√Y)."""
    with mp.workdps(hp.DPS):
        H, t = mpf(H), mpf(t)
        # dμ/dI = -2 Y μ_Y / I with I = I0 / √Y
        integrand = lambda Y: Y * (-2 * Y * law.dmu_dY(Y) / (law.I0 / mp.sqrt(Y)))  # noqa: E731
        return H**2 * (t - law.mu(H)) / mp.quad(integrand, [0, H])


def B_max_printed(H, t, law):
    """Eq. 25 as printed: ``1/2 + (tanθ - μ(H)) / (dμ/dI)|_{I = I0/√H}`` (Jop law)."""
    with mp.workdps(hp.DPS):
        H, t = mpf(H), mpf(t)
        dmu_dI = -2 * H * law.dmu_dY(H) / (law.I0 / mp.sqrt(H))
        return mpf(1) / 2 + (t - law.mu(H)) / dmu_dI
