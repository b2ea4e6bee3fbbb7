"""Result objects of the physics API: one per job, with a status and a message.

Status strings are the public vocabulary (also printed by the CLI as JSON):

``"ok"``               the solution was computed to the requested tolerance;
``"no_steady_flow"``   the paper's physics admits no steady flow for these inputs
                       (a result, not an error);
``"failed"``           a numerical failure (the message says which); the scalars are NaN;
``"reaches_bottom"``   the flowing zone is deeper than the given layer depth D: the
                       deep-heap construction does not apply (its numbers are kept, for
                       reference).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

OK = "ok"
NO_STEADY_FLOW = "no_steady_flow"
FAILED = "failed"
REACHES_BOTTOM = "reaches_bottom"


def _scalar_dict(obj, exclude=()):
    out = {}
    for f in dataclasses.fields(obj):
        if f.name in exclude or not f.repr:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray):
            continue
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None if math.isnan(v) else ("inf" if v > 0 else "-inf")
        out[f.name] = v
    return out


@dataclass(frozen=True)
class DeadZoneResult:
    """Constant-friction dead zone (Sect. 3).

    Attributes
    ----------
    status, message : str
    R : float
        ``tan θ / μ``.
    Lambda : float
        Depth of the characteristic tangent to the walls over the half-width (Eq. 14), traced.
    Lambda_eq14 : float
        Eq. 14 evaluated in closed form, for comparison.
    X_t, Y_t : float
        Tangency point in units of the line's axis depth h (``Y_t = 1 - 1/R``).
    wall_tangency_depth_over_a : float
        Depth of the tangency point over a: ``Λ (1 - 1/R)`` (see docs/paper-notes.md §1).
    s_t : float
        Parameter of Eqs. 10–11 at tangency.
    nfev : int
    rtol : float
    theta_deg, mu : float or None
        The slope and friction when given instead of R.
    """

    status: str
    message: str
    R: float
    Lambda: float
    Lambda_eq14: float
    X_t: float
    Y_t: float
    wall_tangency_depth_over_a: float
    s_t: float
    nfev: int
    rtol: float
    theta_deg: float | None = None
    mu: float | None = None

    @property
    def success(self):
        return self.status == OK

    def to_dict(self):
        return _scalar_dict(self)


@dataclass(frozen=True)
class ChannelResult:
    """Steady flow in a channel of half-width a (Sect. 4.2).

    Lengths in m, velocities in m/s, fluxes ``q`` and ``q_paper`` in m²/s per unit channel
    width 2a.  ``H_star``, ``psi_star``, ``B_max_at_H_star``, ``L_theta`` and ``surface_slope``
    are dimensionless.

    For ``wall="no-slip"``, ``v_max`` and ``q`` are those of the Bagnold zone with w = 0 on
    its boundary (App. B).  For ``wall="rough"`` they include the matching zone and the wall
    slip (Sect. 4.2.2), and ``h_max`` (depth of the flow on the axis), ``w_wall_surface``
    (sliding velocity at the top of the wall) and ``Lambda_mu_s`` (the constant-friction dead
    zone depth over a for μ = μs, Eq. 14) are set; ``q_paper`` stays the no-slip Eq. 39.
    ``Q = 2a q`` is the total volume flux [m³/s]; ``h_wall`` [m] the depth at which the
    flowing zone meets the wall (0 for no-slip: only at the surface corner), from the last
    line's shooting (within ``2 rel_accuracy``: it inherits the error of h_max, amplified by
    ``d ln η_t/dz``; ``wall_y`` is integrated along the march and agrees with it to ~1e-7;
    for a Coulomb wall with μs < μ_w < μ2 its rows before the switch to tangent line ends
    come from shootings, paper-notes §10);
    ``surface_x``/``surface_w`` the surface velocity ``w(x, 0)`` for ``0 <= x <= a``.
    ``solid_fraction`` φ: velocities and fluxes carry the factor ``sqrt(φ)`` (see
    ``solve_channel``).
    Profiles: ``profile_h``/``profile_w`` on the axis with ``profile_psi`` = ψ(h) (Eq. 29;
    -inf at h_max), ``wall_y``/``wall_w`` on the wall.

    ``rel_accuracy`` (rough wall): the relative accuracy of h_max, v_max, q and
    w_wall_surface that the tests prove at this rtol (``api.ROUGH_ACCURACY_PER_RTOL`` rtol).

    Work (rough wall): ``nfev`` counts every right-hand-side evaluation of every line
    trace (profiles included), ``n_traces`` the line traces, ``n_shootings`` the
    wall-tangency shootings (one per stage of the march), ``n_fallbacks`` the shootings that
    needed the bracketing fallback after Newton's method, and ``n_outer_steps`` the march's
    accepted steps.
    """

    status: str
    message: str
    wall: str
    theta_deg: float
    tan_theta: float
    H_star: float
    psi_star: float
    B_max_at_H_star: float
    h_bagnold: float
    h_bagnold_over_a: float
    L_theta: float
    surface_slope: float
    v_max: float
    q: float
    q_paper: float
    half_width: float
    diameter: float
    g: float
    rtol: float
    nfev: int
    h_max: float = math.nan
    mu_w: float = math.nan
    Q: float = math.nan
    h_wall: float = math.nan
    solid_fraction: float = 1.0
    h_max_over_a: float = math.nan
    w_wall_surface: float = math.nan
    Lambda_mu_s: float = math.nan
    n_outer_steps: int = 0
    n_shootings: int = 0
    n_traces: int = 0
    n_fallbacks: int = 0
    rel_accuracy: float = math.nan
    law: object = field(repr=False, default=None)
    profile_h: np.ndarray = field(repr=False, default=None)
    profile_w: np.ndarray = field(repr=False, default=None)
    profile_psi: np.ndarray = field(repr=False, default=None)
    wall_y: np.ndarray = field(repr=False, default=None)
    wall_w: np.ndarray = field(repr=False, default=None)
    surface_x: np.ndarray = field(repr=False, default=None)
    surface_w: np.ndarray = field(repr=False, default=None)

    @property
    def success(self):
        return self.status == OK

    def to_dict(self):
        d = _scalar_dict(self, exclude=("law",))
        d["law"] = repr(self.law)
        return d


@dataclass(frozen=True)
class PDEResult:
    """The 2D μ(I) reference solve of the cross-section (``reference.pde.solve_pde``).

    SI units as :class:`ChannelResult`: ``V_max`` the surface velocity on the axis, ``q``
    the flux per unit channel width 2a (``Q = 2a q``), ``h_max`` the depth of the flowing
    zone on the axis (where ``|τ|/P`` falls through μs), ``h_wall`` the depth of the layer
    that slides along the wall (where the wall velocity falls through ``10 ε``; 0 for the
    strong no-slip wall; in the construction the flowing zone meets the wall, and the wall
    slides, down to the same depth: in the PDE the two differ, docs/model-accuracy.md),
    ``w_wall_surface`` the velocity at the top of the wall.  These five are extrapolated to
    ε -> 0; ``eps_values`` holds them at ``(4ε, 2ε, ε)``, ``eps_error`` the extrapolation's error
    estimate (absolute, SI; the mesh's is not included).  Profiles: ``surface_x``/
    ``surface_w`` (``w(x, 0)``), ``profile_h``/``profile_w`` (axis), ``wall_y``/``wall_w``
    and ``wall_shear_over_P`` (``|τ_xz|/P`` on the wall: the wall term's traction
    ``μ_w |w|/sqrt(w² + ε²)``, or the bulk's ``μ |∂w/∂x|/s`` for the strong no-slip wall), ``axis_stress_ratio`` (``|τ|/P``
    on the axis).  Work: ``n_newton`` Newton steps, ``n_picard`` Picard fallbacks,
    ``n_continuation`` ε stages, ``timing`` [s] (setup, assembly, solve, total).
    ``field_x``/``field_y``/``field_w``: ``w`` on a regular grid (``field_w[j, i]`` at
    ``(field_x[i], field_y[j])``).
    """

    status: str
    message: str
    theta_deg: float
    wall: str
    mu_w: float
    strong_no_slip: bool
    half_width: float
    diameter: float
    g: float
    depth: float
    eps: float
    mesh: tuple
    V_max: float
    q: float
    h_max: float
    h_wall: float
    w_wall_surface: float
    Q: float = math.nan
    n_dofs: int = 0
    n_newton: int = 0
    n_picard: int = 0
    n_continuation: int = 0
    timing: dict = field(repr=False, default_factory=dict)
    eps_values: dict = field(repr=False, default_factory=dict)
    eps_error: dict = field(repr=False, default_factory=dict)
    law: object = field(repr=False, default=None)
    surface_x: np.ndarray = field(repr=False, default=None)
    surface_w: np.ndarray = field(repr=False, default=None)
    profile_h: np.ndarray = field(repr=False, default=None)
    profile_w: np.ndarray = field(repr=False, default=None)
    wall_y: np.ndarray = field(repr=False, default=None)
    wall_w: np.ndarray = field(repr=False, default=None)
    wall_shear_over_P: np.ndarray = field(repr=False, default=None)
    axis_stress_ratio: np.ndarray = field(repr=False, default=None)
    field_x: np.ndarray = field(repr=False, default=None)
    field_y: np.ndarray = field(repr=False, default=None)
    field_w: np.ndarray = field(repr=False, default=None)

    @property
    def success(self):
        return self.status == OK

    def to_dict(self):
        d = _scalar_dict(self, exclude=("law", "timing", "eps_values", "eps_error"))
        d["mesh"] = [int(v) for v in self.mesh]
        d["n_dofs"] = int(self.n_dofs)
        d["law"] = repr(self.law)
        d["timing"] = {n: float(v) for n, v in self.timing.items()}
        d["eps_error"] = {n: float(v) for n, v in self.eps_error.items()}
        d["eps_values"] = {n: [float(x) for x in v] for n, v in self.eps_values.items()}
        return d
