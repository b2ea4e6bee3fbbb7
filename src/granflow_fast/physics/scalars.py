"""SI scalars of a solution from the kernels' scaled outputs (App. B, Eqs. 37–39; Sect. 4.2.2).

One implementation, compiled, shared by the Python API (:mod:`granflow_fast.api`) and the
compiled sweep loop (:mod:`granflow_fast.physics.sweep`), so that a sweep row and
``solve_channel`` agree bit for bit.  Lengths in m, velocities in m/s, fluxes in m²/s per
unit channel width 2a.
"""

import math

from numba import njit


@njit(cache=True, error_model="numpy")
def noslip_scalars(theta_deg, H, xi_s, ell, area, I_ref, a, d, g):
    """No-slip Bagnold zone from ``builtin_solve_noslip``'s ``(H*, ξ_s, ℓ, area)``.

    Returns ``(h_B, h_B/a, L_θ, v_max, q, q_paper)``: ``h_B = a/ξ_s``, ``L_θ = ℓ/ξ_s``,
    ``C = (I_ref/d) sqrt(g cos θ / H*)``, ``v_max = 2/3 C h_B^{3/2}`` (Eq. 37),
    ``q_paper = C L_θ h_B^{5/2}/7`` (Eq. 39) and the exact ``q = q_paper 2 area/(ξ_s L_θ)``
    (docs/paper-notes.md §6).
    """
    hb_over_a = 1.0 / xi_s
    h_b = a * hb_over_a
    L_theta = ell / xi_s
    C = I_ref / d * math.sqrt(g * math.cos(math.radians(theta_deg)) / H)
    q_paper = C * L_theta * h_b**2.5 / 7.0
    v_max = 2.0 / 3.0 * C * h_b**1.5
    q = q_paper * 2.0 * area / (xi_s * L_theta)
    return h_b, hb_over_a, L_theta, v_max, q, q_paper


@njit(cache=True, error_model="numpy")
def rough_scalars(theta_deg, v0, z_B, a_B, z_max, W_max, Q_max, I_ref, a, d, g):
    """Rough wall from ``builtin_solve_rough``'s outputs (see :mod:`physics.matching`).

    Returns ``(h_B, h_max, w_wall_surface, v_max, q)`` with ``C0 = I_ref sqrt(g cos θ)/d``:
    ``w_wall = C0 a^{3/2} W_max``, ``v_max = w_wall + 2/3 C0 v* h_B^{3/2}`` and
    ``q = C0 a^{5/2} (2/7 a_B v* e^{7 z_B/2} + Q_max)``.
    """
    C0 = I_ref / d * math.sqrt(g * math.cos(math.radians(theta_deg)))
    h_b = a * math.exp(z_B)
    h_max = a * math.exp(z_max)
    w_wall = C0 * a**1.5 * W_max
    v_max = w_wall + C0 * v0 * 2.0 / 3.0 * h_b**1.5
    q = C0 * a**2.5 * (2.0 / 7.0 * a_B * v0 * math.exp(3.5 * z_B) + Q_max)
    return h_b, h_max, w_wall, v_max, q
