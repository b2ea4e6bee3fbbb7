"""Ground truth for the matching zone (de Ryck et al., Sect. 4.2.2), without ODE lines.

An independent computation of ``h_max``, ``V_max``, the flux ``q``, the wall velocity
at the free surface ``w_wall_surface`` and the flowing depth at the wall ``h_wall``,
accurate to ~1e-10 relative (measured by self-convergence, see :func:`rough`), for the
rough wall and for a Coulomb wall of friction μ_w (``mu_w``; section "Coulomb wall"
below), used as the truth for the tests of the fast path and of the scipy reference.
Jop law (Eq. 31) only.  Tests only.

How it is obtained
------------------
*Variables.*  A line starts on the axis at ``(X, Y) = (0, H)``; lengths are divided by H
(``ξ = X/H``, ``η = Y/H``) and the line is labelled by ``v = e^ψ = 1/sqrt(H)`` and
``β = B v`` (``B`` of Eq. 21), which stay finite when ``H -> ∞`` at the end of the flow.
For the Jop law ``sqrt(Y) = sqrt(η)/v``, so ``I0`` drops out of the scaled problem, and with

.. math::

    P(a, b; v) = \\int_a^b \\frac{\\tau^4}{(v + \\tau)^2}\\,d\\tau \\qquad
    \\big(\\text{so } J(Y)/H^{3/2} = -\\Delta\\mu\\, P(0, \\sqrt\\eta; v)\\big)

the first integral of Eqs. 22–24 (Eq. 26, and Eq. 27) reads

.. math::

    f = \\frac{F}{H} = c_0 + \\eta\\tan\\theta - 2\\beta\\Delta\\mu P(0, \\sqrt\\eta; v),
    \\quad g = \\frac{\\mu Y}{H}
        = \\eta\\Big(\\mu_s + \\frac{\\Delta\\mu\\, v}{\\sqrt\\eta + v}\\Big),
    \\quad \\Big(\\frac{d\\eta}{ds}\\Big)^2 = g^2 - f^2 ,

with ``c0 = F(0)/H = -2 Δμ P(0, 1; v) δ`` and ``β = β*(v) - δ``, where
``β*(v) = (tanθ - μ_H) / (2 Δμ P(0, 1; v))`` makes the line reach the surface (Eq. 28
corrected) and ``μ_H = μs + Δμ v/(1 + v)``.  ``δ > 0`` is the unknown of the shooting.

*One line, no ODE.*  ``f`` increases with η: ``df/dη = tanθ - βΔμ η^{3/2}/(v+√η)²``
``>= tanθ - βΔμ/(1+v)² > 0`` for every ``β < β_max`` (the line rises), since
``μ_H > Δμ v/(2(1+v)²)`` (checked anyway), so the tangency depth ``η_t``
(``α = π/2``: ``f = 0``) is the unique root of ``f`` in ``(0, 1)``, found by
:func:`scipy.optimize.brentq` to 4 ulp.  Then

.. math::

    \\xi_t = \\int_{\\eta_t}^1 \\Phi\\,d\\eta, \\qquad
    \\mathcal A = \\int_{\\eta_t}^1 \\eta\\,\\Phi\\,d\\eta
             \\;\\Big(= \\int_{\\eta_t}^1 \\xi\\,d\\eta + \\xi_t\\eta_t\\Big), \\qquad
    \\Phi = \\frac{f}{\\sqrt{(g - f)(g + f)}},

by composite Gauss–Legendre rules (:data:`N_GL` nodes per panel), split at
``η_m = (1 + η_t)/2``:

* ``[η_t, η_m]``: panels growing geometrically (ratio :data:`PANEL_RATIO`) away from
  ``η_t``, the first ``η_t/2`` long: when ``η_t -> 0`` (lines tangent just below the
  surface) ``Φ`` has a boundary layer of width ``η_t`` (the branch point of
  ``sqrt(g + f)`` lies ``~0.6 η_t`` below ``η_t``), and the graded panels keep every panel
  a few of its lengths away from it, so the rule converges geometrically.
* ``[η_m, 1]`` in ``w = sqrt(1 - η)``: the integrand ``2wΦ`` is analytic at ``w = 0``;
  ``(g - f)/w² -> κ = Δμ (β_max - β)/(1 + v)²`` (``β_max``: Eq. 25 corrected), and when κ
  is small the panels are graded towards ``w = 0`` on the scale ``sqrt(κ/c)`` of the
  complex zeros of ``g - f``.

``g - f`` is formed without cancellation: below ``η = 1/4`` as
``η(μ - tanθ) - c0 + 2βΔμ P(0, √η)``, above as
``w²(tanθ - μ_H) + η(μ - μ_H) - 2βΔμ P(√η, 1)`` with ``μ - μ_H ∝ 1 - √η`` in closed
form and ``P(√η, 1)`` by a 20-node rule on the short interval, so it keeps its
relative precision as ``w -> 0``.  ``P(0, b; v) = v³ G(b/v)`` uses the series of G for
``b/v <= 1/2``, a 20-node rule for ``1/2 < b/v <= 2`` and the closed form in ``r = v/b``
above (``b³/3`` at ``v = 0``).  A line along which ``g - f`` reaches 0 before ``f`` does
turns back and has no tangency: the nodes are checked.

*Wall tangency (shooting).*  For given ``(z, v)``, ``z = ln(h/a)``, the line must touch the
wall ``x = a``: ``ξ_t(δ, v) = a/h = e^{-z}``.  ``ln ξ_t`` decreases with δ, from
``ln ξ_s(v)`` (``δ = 0``, the line reaches the surface) or ``+∞`` (at
``δ = β* - β_max`` when ``β_max < β*``: the line leaves the axis horizontally); the root
is bracketed from the previous one and found by :func:`scipy.optimize.brentq`
(``xtol = 1e-17`` absolute: δ enters ``dv/dz`` additively).

*Outer march (Eq. 30 for v).*  ``dv/dz = β - v/2`` from the Bagnold fixed point
``(z_B, v*)`` (``z_B = ln(h_B/a)``, from :mod:`highprec` at 30 digits), together with
``W' = e^{3z/2} v`` and ``Q' = e^{7z/2} 𝒜 v``, by the classical 4th-order Runge–Kutta
method on a *fixed* mesh, in two parts:

A. in ``z`` from ``z_B``.  The start is not smooth (``ξ_t - ξ_s ~ -δ ln(1/δ)``, so
   ``v* - v ~ (z - z_B)²/ln(1/(z - z_B))``): the first mesh interval is cut
   quadratically, and the mesh is fine there;
B. in ``v`` down to ``v = 0`` exactly: ``dz/dv = 1/(β - v/2)`` etc.  The end of the flow
   ``h_max`` (``ψ -> -∞``) is the end of the interval, not an event; part A hands over
   once ``v = 0`` is at most :data:`SWITCH_STEPS` pilot steps ahead, where
   ``β - v/2 < 0`` is bounded away from 0.  (Near μ2 the solution first falls onto the
   slow curve ``β = v/2`` and creeps along it: v is then a bad variable, z a good one.)

The mesh comes from a pilot march (RK4 with step doubling, :data:`PILOT_TOL` per step on
``v/v*`` in A and on z in B), then is held fixed: every pilot step is cut into m and 2m
equal RK4 steps (``m =`` ``n_sub``), and the scalars are Richardson-extrapolated,
``S = (16 S_2m - S_m)/15``; ``err`` is ``|S - S_2m|``, a bound rather than an estimate
(the extrapolated values move ~50x less between ``n_sub = 2`` and 4 than ``err`` says).

*Physical scalars* (``C0 = I0 sqrt(g cosθ)/d``; Eq. 29, ``dw/dh = -C0 sqrt(h) v``,
``w(0, h_max) = 0``): ``w_wall_surface = w(0, h_B) = C0 a^{3/2} W(z_max)``,
``V_max = w_wall_surface + (2/3) C0 v* h_B^{3/2}`` (Bagnold zone, Eq. 37), and
``q = (1/a) ∫ A_half C0 sqrt(h) v dh = C0 a^{5/2} ((2/7) 𝒜_B v* e^{7 z_B/2} + Q(z_max))``
with ``𝒜_B = A_s/H*²`` the Bagnold line's scaled area.

Coulomb wall (finite μ_w)
-------------------------
*End condition.*  The wall's stresses are ``τ_w = μP sin α_w`` and ``σ_w = μP`` with
``τ_w = min(μ_w, μ) σ_w`` (Sect. 4.2.2), so ``sin α_w = min(μ_w/μ, 1)``, μ the local
μ(I) at the wall point.  Along a line ``F = dX/ds = μY cos α`` (Eq. 22), i.e.
``f/η = μ cos α``, so the line meets the wall where

.. math::

    E(\\eta) = \\frac{f}{\\eta} - S(\\eta) = 0, \\qquad
    S = \\mu\\cos\\alpha_w = \\sqrt{\\max(\\mu^2 - \\mu_w^2, 0)} ,

and its end is the first root of E below the axis (``E(1) = μ_H - S(1) > 0``): ``η_end``.
The roots are those of ``f - ηS`` (no division by η), found by sampling it (geometric
below η = 1e-2, uniform in √η above; :data:`SCAN_LOW`, :data:`SCAN_HIGH`, its δ-free
parts shared by the lines of one shooting), bracketing the highest sign change and
brentq to 4 ulp; a sampled local minimum above it is minimised (bounded Brent) to catch
two roots between samples.  Where ``μ <= μ_w`` (``η >= η*(v)``, ``√η* = v (Δμ/(μ_w - μs)
- 1)`` for ``μs < μ_w < μ2``) S = 0 and the end is the tangency f = 0 of the rough wall;
``μ_w >= μ2`` is the rough wall exactly (μ < μ2 on every line), and takes the rough code
path unchanged (bit-identical results, tested).  Then ``ξ_end = ∫_{η_end}^1 Φ dη`` and
``𝒜`` as before; at a Coulomb end ``f/η = S < μ``, so ``g - f > 0`` and Φ is regular
there (no boundary layer), except that a zero of ``g ± f`` may lie just below it (μ_w ->
0: α_w -> 0): the first lower panel is half the smaller of η_end and the distances to
those zeros extrapolated linearly.  Lines against Eqs. 22–24 integrated by ``solve_ivp``
(DOP853, rtol 1e-13, the wall condition as an event): ~1e-13 relative
(``tests/test_quad_coulomb.py``).

*Monotone in δ, also for δ < 0.*  ``f(η; δ) - f(η; 0) = -2Δμ δ (P(0,1) - P(0,√η))``
decreases with δ at every η < 1, so do ``Φ = f/sqrt(g² - f²)`` (increasing in f on
``0 < f < g``) and E.  For ``δ1 < δ2`` where line 1 has an end: ``E2 < E1``, so
``E2(η_end,1) < 0 < E2(1)`` and line 2 ends higher, ``η_end,2 > η_end,1``, with
``g - f2 > g - f1 > 0`` above it; hence ``ξ_end,2 < ξ_end,1``.  The lines with an end
form an interval of δ, on which ``ln ξ_end`` decreases strictly; below it the line has no
end (``ξ_end = inf``): either it turns back (``g - f`` reaches 0, ξ_end -> ∞
continuously) or the first pair of roots of E merges and the line reaches the surface
(ξ_end jumps to ∞).  The shooting therefore brackets over ``δ > β* - β_max`` (δ < 0
allowed), bisects the inf edge first, and refuses a root at a jump
(:data:`JUMP_TOL`); none was met in the table.

*Start regimes.*  On the Bagnold line (δ = 0, v*) ``f/η -> tanθ`` and ``μ -> μ2`` at the
surface, so ``E(0+) = tanθ - sqrt(μ2² - μ_w²)``; Eq. 33 says the same: the line reaches
the corner at ``cos α_s = tanθ/μ2``, and the wall needs ``α_s <= α_w``.

(a) ``μ_w >= μ_c(θ) = sqrt(μ2² - tan²θ)`` and E has no root in (0, 1) (checked by the
    scan, and by Eqs. 22–24 down to η = 1e-9): the Bagnold line ends at the corner, δ = 0
    at ``(z_B, v*)`` and the start is the rough wall's (singular, graded first interval).
    Near it ``η_end ≈ -c0/(tanθ - S0) ∝ δ``, and ``ξ_end - ξ_s ~ -δ ln(1/δ)`` as before.
(b) ``μ_w < μ_c``: ``E(0+) < 0``, the Bagnold line meets the wall condition at
    ``η_c > 0`` first, ``ξ_end(0, v*) = ξ(η_c) < ξ_s``, so (monotonicity) the root at z_B
    has ``δ_B < 0``: ``dv/dz = -δ_B > 0`` at the start (v first rises above v*: by 1e-6
    at 22.6°, μ_w = 0.3, by 9 % at μ_w = 0.02), the lines there are regular, the start
    is regular, and the first interval is not graded (grading it changed the scalars by
    < 3e-14 at 21°, μ_w = 0.5, δ_B = -4.8e-11).  Just below μ_c, with ``u = √η/v``,
    ``μ = μ2 - Δμ u/(1 + u)``, ``S ≈ S0 - μ2Δμ u/S0`` (``S0 = sqrt(μ2² - μ_w²)``) and
    ``f/η = tanθ + O(η^{3/2})``, so ``√η_c ≈ v* S0 (S0 - tanθ)/(μ2 Δμ)`` (tested).

μ_c = 0.512, 0.486, 0.356 at θ = 21°, 22.6°, 28°.  In regime (b) the two lines from
``(0, h_B)`` (the Bagnold line to the corner, and the δ_B line to the wall at depth
``y_B = h_B η_B``) bound a region that no line of another velocity enters: the
construction gives it the uniform velocity ``w(0, h_B)``, and the wall slides at
``w_wall_surface`` from the corner down to ``y_B``.

*Kink.*  For ``μs < μ_w < μ2`` the end at h_B is a Coulomb one (near the surface,
μ -> μ2 > μ_w) and the last one (v = 0: μ ≡ μs < μ_w, S ≡ 0) a tangency.  Across
``σ = η_t - η*(v) = 0`` (η_t: root of f) the end depth is continuous but not smooth
(tangent side ``η_end = η_t``; Coulomb side ``η* - η_end ∝ (η* - η_t)²`` since
``S ∝ sqrt(η* - η)``), so the march's right-hand side has a kink there.  The pilot
locates it (brentq on the step length, :data:`SWITCH_XTOL`) and makes it a mesh node
(22.6°, μ_w = 0.5: without the node, ``n_sub`` 4 vs 8 differ by 7e-10 on q, with it by
7e-11).  For ``μ_w <= μs``, S > 0 everywhere: no kink; the last line ends where
``f/η = sqrt(μs² - μ_w²)``.

*Scalars.*  As for the rough wall, plus ``h_wall = h_max η_end(v = 0)`` (the depth where
the last line meets the wall), Richardson-extrapolated like the others.

*μ_w -> 0.*  h_max stays finite for every μ_w tried (down to 0.02) and grows like
``W (tanθ - μs)/μ_w`` (W = 2a): the force balance of a deep flowing slab whose weight
beyond the base friction μs is held by the two walls, ``2a h (tanθ - μs) = μ_w h²``,
i.e. the side-wall law ``tanθ = μs + μ_w h/W`` of channel experiments (Taberlet et al.
2003, Jop et al. 2005).  At 22.6°, ``h_max μ_w / (W (tanθ - μs))`` = 1.16, 1.036, 1.002
at μ_w = 0.1, 0.05, 0.02 (``tests/data/coulomb_quadrature.json``).

Why it is independent
---------------------
No iso-velocity line is integrated as an ODE (neither Eqs. 22–24 nor the Y-parametrised
first integral): each line is a root of ``f`` (of ``f - ηS`` for a Coulomb wall) and two
fixed-rule quadratures, written
from the formulas above, not from :mod:`granflow_fast`, which is not imported.  The
Bagnold part comes from :mod:`highprec` (mpmath).  The outer march is RK4 on a fixed
mesh with Richardson extrapolation, and a change of independent variable to reach
``v = 0``, not an adaptive embedded pair with event location (the fast path and the
scipy reference integrate ``dv/dz`` with a terminal event ``v = 0`` and a clamped ``v``).
The shared parts are the equations themselves (Eqs. 26–27, 29, 30 with the corrections
of ``docs/paper-notes.md``).  Cross-checks: 40-digit lines (``highprec_lines``) agree to
1e-15, and the fast path converges to these scalars as its rtol decreases (to ~3e-10
at rtol = 1e-9).

Cost
----
With the defaults (``n_sub = 4``, ``PILOT_TOL = 1e-7``) at θ = 22.6°: a pilot of ~27
steps, then 27·(4 + 8) RK4 steps, ~1850 shootings of ~6.5 lines, ~0.6–1 ms per line
(numpy): about 10 s on one core, ~20 s on a loaded machine.  θ = 28°: ~35 % more.
Near μ2 it grows (32.6°: ~60 s): the slow curve needs ~50 pilot steps.  Results are
memoised per arguments, and the pilot mesh and each m-run per slope, so that
``rough(θ, n_sub=2)`` after ``rough(θ)`` only adds the m = 2 run.  A Coulomb wall costs
~1.5x the rough wall at the same settings (22.6°, defaults, min of 2 interleaved runs,
load ~4 on 2 cores: rough 18.0 s, μ_w = 0.5 26.1 s, μ_w = 0.3 27.3 s; 1.7, 2.3 and
2.7 ms per line: the scan of E and its root); an entry of
``tests/data/coulomb_quadrature.json`` (``n_sub = 8``, ``pilot_tol = 1e-8`` and the two
convergence runs) took 2.5–7 min (two entries at a time, load 5–7; its ``seconds``).

Measured accuracy (self-convergence, extrapolated values with ``n_sub = 2`` vs 4, and
4 vs 8): θ = 22.6°: ~1e-9 and ~5e-11 relative on the four scalars; θ = 28°: ~1e-9 and
< 1e-10.  One line (ξ_t, η_t) agrees with the 30-digit ``highprec_lines.tangency`` to
~1e-15.

Coulomb wall, ``tests/data/coulomb_quadrature.json`` (``n_sub = 8``, ``pilot_tol = 1e-8``;
"bound": the largest ``err/value`` over the five scalars; "dev": the largest relative
deviation of the runs at ``pilot_tol = 1e-7`` with ``n_sub = 4`` and 8; s: seconds;
10 digits here, all in the file)::

    θ     μ_w   reg δ_B        η_c       h_max [m]      q [m²/s]        h_wall [m]     bound   dev     s
    21.0  0.5   b  -4.84e-11  1.91e-07  0.007547893358 1.422519384e-05 0.0001667285143 2.8e-11 5.9e-11 258
    21.0  0.3   b  -9.82e-08  0.000261  0.007557789657 1.42667325e-05  0.0004224139132 2.9e-11 5.9e-11 230
    21.0  0.2   b  -1.06e-06  0.00198   0.007619003312 1.451784358e-05 0.001023623138 2.9e-11 6.1e-11 224
    22.6  0.5   a  0          0         0.02460995364  0.002676694469  0.004158140704 1.6e-11 6.9e-11 282
    22.6  0.3   b  -0.000147  0.0139    0.02539090351  0.00289992769   0.00894830111  1.5e-11 6.9e-11 164
    22.6  0.2   b  -0.00106   0.0748    0.02834991444  0.003779262399  0.01646616627  1.8e-11 7.7e-11 152
    28.0  0.5   a  0          0         0.05749196913  0.1169853664    0.02481853163  2.8e-11 8.1e-10 307
    28.0  0.3   b  -0.00197   0.0199    0.06656342882  0.1767225399    0.0452711412   5.7e-11 1.5e-11 282
    28.0  0.2   b  -0.0268    0.191     0.08686071463  0.3404450584    0.07337858223  7.5e-11 2.0e-11 368
    22.6  0.7   a  0          0         0.02460988932  0.002676626239  0.004158115901 1.6e-11 6.2e-11 192
    22.6  0.1   b  -0.00725   0.359     0.04196958041  0.009978866376  0.03559756266  1.8e-11 7.7e-11 306
    22.6  0.05  b  -0.0176    0.714     0.07511709573  0.04291732487   0.07185617002  1.4e-11 1.0e-10 415
    22.6  0.02  b  -0.0282    0.94      0.181662896    0.3954134183    0.1803489848   1.5e-11 1.1e-10 411

(v_max and w_wall_surface are in the file.)  The 8.1e-10 at 28°, μ_w = 0.5 is the
``n_sub = 4`` run's (q; n_sub = 8 at pilot 1e-7 is within 2.9e-11): the defaults are
good to ~1e-9, as for the rough wall at 28°.  μ_w = 0.7 equals the rough entry to the
last digit.
"""

from __future__ import annotations

import math

import highprec
import numpy as np
from scipy.optimize import brentq, minimize_scalar
from scipy.special import roots_legendre

__all__ = ["rough", "xi_t", "line_state"]

#: Gauss–Legendre nodes per quadrature panel.
N_GL = 20
#: Growth ratio of the graded panels.
PANEL_RATIO = 4.0
#: Nodes of the rules for P(a, b; v) (far from the pole at τ = -v: exact to rounding).
N_P = 20
#: The outer mesh: pilot (adaptive RK4, step doubling) tolerance, on v/v* in part A and
#: on z in part B, per step.
PILOT_TOL = 1e-7
#: ... its first step in z, largest step growth and step limit.
PILOT_H0 = 1e-3
PILOT_GROW = 2.0
PILOT_MAX_STEPS = 2000
#: Each pilot step is cut into N_SUB (coarse run) and 2 N_SUB (fine run) RK4 steps.
N_SUB = 4
#: Part A (in z) ends at the first pilot node with v <= V_SWITCH v* from which v = 0 is
#: less than SWITCH_STEPS pilot steps ahead (at the current slope dv/dz).
V_SWITCH = 0.6
SWITCH_STEPS = 2.0
#: The kink σ = 0 of a Coulomb march is located to this fraction of the pilot step.
SWITCH_XTOL = 1e-12
#: Largest ln(h_max/h_B) considered.
Z_SPAN = 12.0
#: Below this η_t the lower panels stop grading (a line that reaches the surface has
#: η_t = 0; its integrand is a + b sqrt(η) there, integrated to ~ETA_FLOOR^1.5).
ETA_FLOOR = 1e-14
#: Shooting: half-width of the first bracket, relative to δ - δ_min.
BRACKET_FRACTION = 1e-3
#: Samples of the end function E (Coulomb wall): geometric in (1e-24, 1e-2), uniform in
#: √η on [0.1, 1].
SCAN_LOW = 100
SCAN_HIGH = 181
#: brentq tolerances: η_t relative, δ absolute.
ETA_RTOL = 4.0 * np.finfo(float).eps
DELTA_XTOL = 1e-17
#: A Coulomb root with ``|ln ξ_end - ln(a/h)|`` above this is a jump of ξ_end, not a root.
JUMP_TOL = 1e-9

_CACHE: dict = {}
_CONTEXTS: dict = {}


class _StageFailed(ArithmeticError):
    """A right-hand side of the march is undefined there (no tangency, v <= 0, ...)."""


def _gl(n):
    x, w = roots_legendre(n)
    return 0.5 * (x + 1.0), 0.5 * w


class _Law:
    """Jop law (Eq. 31) in the scaled variables, with the slope."""

    def __init__(self, theta_deg, mu_s, mu_2, I0, n_gl=N_GL, mu_w=math.inf):
        self.t = math.tan(math.radians(theta_deg))
        self.mu_s = float(mu_s)
        self.dmu = float(mu_2) - float(mu_s)
        self.I0 = float(I0)
        self.mu_w = float(mu_w)
        # μ < μ2 everywhere: a wall with μ_w >= μ2 is the rough wall (S ≡ 0)
        self.coulomb = self.mu_w < float(mu_2)
        self.xp, self.wp = _gl(N_P)
        self.xp_list, self.wp_list = self.xp.tolist(), self.wp.tolist()
        self.xq, self.wq = _gl(n_gl)

    # P(0, b; v) = ∫_0^b τ⁴/(v+τ)² dτ = v³ G(b/v), b array >= 0, v >= 0
    def P0(self, b, v):
        b = np.asarray(b, dtype=float)
        out = np.empty_like(b)
        if v == 0.0:
            return b**3 / 3.0
        u = b / v
        lo = u <= 0.5
        mid = (u > 0.5) & (u <= 2.0)
        hi = u > 2.0
        if lo.any():
            ul = u[lo]
            # G(u) = u⁵ Σ (-1)^n (n+1) u^n/(n+5); 0.5^60 < 1e-18
            s = np.zeros_like(ul)
            for n in range(60, -1, -1):
                s = s * (-ul) + (n + 1.0) / (n + 5.0)
            out[lo] = v**3 * ul**5 * s
        if mid.any():
            bm = b[mid]
            tau = bm[:, None] * self.xp
            out[mid] = bm * np.sum(self.wp * tau**4 / (v + tau) ** 2, axis=1)
        if hi.any():
            bh = b[hi]
            r = v / bh
            out[hi] = bh**3 * (1.0 / 3.0 - r + 3.0 * r * r + r**3 / (1.0 + r)
                               - 4.0 * r**3 * np.log((1.0 + r) / r))
        return out

    def P0_scalar(self, b, v):
        """:meth:`P0` for one float b (the η_t root finding calls it many times)."""
        if v == 0.0:
            return b**3 / 3.0
        u = b / v
        if u <= 0.5:
            acc = 0.0
            for n in range(60, -1, -1):
                acc = acc * (-u) + (n + 1.0) / (n + 5.0)
            return v**3 * u**5 * acc
        if u <= 2.0:
            return b * sum(wj * (b * xj) ** 4 / (v + b * xj) ** 2
                           for xj, wj in zip(self.xp_list, self.wp_list))
        r = v / b
        return b**3 * (1.0 / 3.0 - r + 3.0 * r * r + r**3 / (1.0 + r)
                       - 4.0 * r**3 * math.log((1.0 + r) / r))

    def P1(self, s, length, v):
        """``P(s, 1; v)`` for ``s >= 1/2``, given ``length = 1 - s`` (accurately)."""
        tau = s[:, None] + length[:, None] * self.xp
        return length * np.sum(self.wp * tau**4 / (v + tau) ** 2, axis=1)

    def mu_H(self, v):
        return self.mu_s + self.dmu * v / (1.0 + v)

    def beta_star(self, v):
        """Eq. 28 (corrected) as β* = B* v."""
        return (self.t - self.mu_H(v)) / (2.0 * self.dmu * self.P0_scalar(1.0, v))

    def beta_max(self, v):
        """Eq. 25 (corrected) as β_max = B_max v."""
        return (self.t - self.mu_H(v)) * (1.0 + v) ** 2 / self.dmu + 0.5 * v

    def S(self, eta, v):
        """``μ cos α_w = sqrt(max(μ² - μ_w², 0))`` at depths η (array), Sect. 4.2.2."""
        mu = self.mu_s + self.dmu * v / (np.sqrt(eta) + v)
        return np.sqrt(np.maximum((mu - self.mu_w) * (mu + self.mu_w), 0.0))

    def S_scalar(self, eta, v):
        mu = self.mu_s + self.dmu * v / (math.sqrt(eta) + v)
        return math.sqrt(max((mu - self.mu_w) * (mu + self.mu_w), 0.0))

    def scan_parts(self, v):
        """``P(0, √η; v)`` and ``S(η, v)`` on :data:`_SCAN` (for the last v asked: the lines
        of one shooting share v, and the end function is linear in δ given these)."""
        if getattr(self, "_scan_v", None) != v:
            self._scan_v = v
            self._scan = self.P0(np.sqrt(_SCAN), v), self.S(_SCAN, v)
        return self._scan

    def eta_switch(self, v):
        """η* with ``μ(η*) = μ_w`` (``S = 0`` below it, ``S > 0`` above); ``inf`` if
        ``μ > μ_w`` everywhere (μ_w <= μs), 0 at v = 0 if μ_w > μs."""
        if self.mu_w <= self.mu_s:
            return math.inf
        return (v * (self.dmu / (self.mu_w - self.mu_s) - 1.0)) ** 2


class _Line:
    """The line (δ, v): ``f``, ``g``, ``g - f`` at depths η (arrays)."""

    def __init__(self, law, delta, v):
        self.law = law
        self.v = v
        self.delta = delta
        P01 = law.P0_scalar(1.0, v)
        self.beta = law.beta_star(v) - delta
        self.c0 = -2.0 * law.dmu * P01 * delta
        self.mu_H = law.mu_H(v)

    def f(self, eta):
        L = self.law
        return self.c0 + eta * L.t - 2.0 * self.beta * L.dmu * L.P0(np.sqrt(eta), self.v)

    def f_scalar(self, eta):
        L = self.law
        return (self.c0 + eta * L.t
                - 2.0 * self.beta * L.dmu * L.P0_scalar(math.sqrt(eta), self.v))

    def parts_eta(self, eta):
        """``(f, g, g - f)`` at η (array, any range; ``g - f`` by the lower or upper form)."""
        L, v, b = self.law, self.v, self.beta
        sq = np.sqrt(eta)
        mu = L.mu_s + L.dmu * v / (sq + v)
        P0 = L.P0(sq, v)
        f = self.c0 + eta * L.t - 2.0 * b * L.dmu * P0
        g = mu * eta
        D = eta * (mu - L.t) - self.c0 + 2.0 * b * L.dmu * P0
        up = eta >= 0.25
        if up.any():
            w2 = 1.0 - eta[up]
            D[up] = w2 * self._Dw2(eta[up], sq[up], w2)
        return f, g, D

    def _Dw2(self, eta, sq, w2):
        """``(g - f)/w²``, ``w² = 1 - η``, cancellation-free (η >= 1/4)."""
        L, v, b = self.law, self.v, self.beta
        length = w2 / (1.0 + sq)  # 1 - sqrt(η)
        P1 = L.P1(sq, length, v)
        return ((L.t - self.mu_H)
                + eta * L.dmu * v / ((1.0 + sq) * (sq + v) * (1.0 + v))
                - 2.0 * b * L.dmu * P1 / w2)

    def parts_w(self, w):
        """``(f, g, (g - f)/w²)`` at η = 1 - w² (array, w <= sqrt(3)/2)."""
        L, v, b = self.law, self.v, self.beta
        w2 = w * w
        eta = 1.0 - w2
        sq = np.sqrt(eta)
        mu = L.mu_s + L.dmu * v / (sq + v)
        f = self.c0 + eta * L.t - 2.0 * b * L.dmu * L.P0(sq, v)
        return f, mu * eta, self._Dw2(eta, sq, w2)

    def kappa(self):
        """``lim (g - f)/w²`` at the start: ``Δμ (β_max - β)/(1 + v)²``."""
        L, v = self.law, self.v
        return L.dmu * (L.beta_max(v) - self.beta) / (1.0 + v) ** 2

    def end(self, eta):
        """``η E(η) = f - η S`` (array): the line ends at the wall at its first root below
        η = 1 (where ``f/η = μ cos α = μ cos α_w``)."""
        return self.f(eta) - eta * self.law.S(eta, self.v)

    def end_scalar(self, eta):
        return self.f_scalar(eta) - eta * self.law.S_scalar(eta, self.v)

    def slopes(self, eta):
        """``d(g - f)/dη`` and ``d(g + f)/dη`` at one η > 0."""
        L, v, sq = self.law, self.v, math.sqrt(eta)
        dg = L.mu_s + L.dmu * v / (sq + v) - 0.5 * L.dmu * v * sq / (sq + v) ** 2
        df = L.t - self.beta * L.dmu * eta * sq / (v + sq) ** 2
        return dg - df, dg + df


def _graded(length, first, ratio):
    """Breakpoints 0 < first < first·ratio < ... < length (the last panel absorbs the rest)."""
    pts = [0.0]
    x = min(first, length)
    while x < length:
        pts.append(x)
        x *= ratio
    if length - pts[-1] < 0.5 * (pts[-1] - pts[-2] if len(pts) > 1 else length):
        if len(pts) > 1:
            pts.pop()
    pts.append(length)
    return np.array(pts)


def _nodes(pts, x, w):
    a, b = pts[:-1, None], pts[1:, None]
    return (a + (b - a) * x).ravel(), ((b - a) * w).ravel()


def _scan_grid():
    """Depths at which the end function is sampled: geometric below 1e-2, uniform in √η
    above (finer than any feature of E seen at the table's lines, see ``_coulomb_end``)."""
    low = np.geomspace(1e-24, 1e-2, SCAN_LOW, endpoint=False)
    high = np.linspace(0.1, 1.0, SCAN_HIGH) ** 2
    return np.concatenate([low, high])


_SCAN = _scan_grid()


def _coulomb_end(ln):
    """The first root of ``f - η S`` below η = 1 (module docstring), or None.

    The end function is sampled on :data:`_SCAN` from η = 1 down; the root is bracketed
    by the first sign change, or by a sampled local minimum whose bounded minimisation
    goes below 0 (two roots between samples).  ``f(0) = c0``: with δ > 0 there is always
    a root, with δ = 0 the line may reach the surface (returns 0), with δ < 0 it may
    have none (None).
    """
    law, eta = ln.law, _SCAN
    P0, S = law.scan_parts(ln.v)
    F = ln.c0 + eta * law.t - 2.0 * ln.beta * law.dmu * P0 - eta * S  # ln.end(eta)
    # F(1) = μ_H - S(1) > 0; the lowest k with F > 0 on eta[k:]
    nonpos = np.flatnonzero(F <= 0.0)
    k = nonpos[-1] + 1 if nonpos.size else 0
    # F > 0 on eta[k:]; a dip between samples above eta[k]: the highest one first
    # (a dip deeper than rounding: the plateau F ≈ c0 at η -> 0 is not one)
    noise = 64.0 * np.finfo(float).eps * np.abs(F)
    minima = np.flatnonzero((F[1:-1] < F[:-2] - noise[:-2]) & (F[1:-1] <= F[2:])) + 1
    for j in minima[::-1]:
        if j > k:
            res = minimize_scalar(ln.end_scalar, bounds=(eta[j - 1], eta[j + 1]),
                                  method="bounded", options={"xatol": 1e-14 * eta[j]})
            if res.fun < 0.0:
                hi = eta[j] if res.x < eta[j] else eta[j + 1]
                return brentq(ln.end_scalar, res.x, hi, xtol=1e-300, rtol=ETA_RTOL,
                              maxiter=200)
    if k > 0:
        lo = eta[k - 1]
    elif ln.c0 < 0.0:
        lo = 0.0
    elif ln.c0 == 0.0:
        return 0.0
    else:
        return None
    return brentq(ln.end_scalar, lo, eta[k], xtol=1e-300, rtol=ETA_RTOL, maxiter=200)


def line_state(law, delta, v, ratio=PANEL_RATIO):
    """End of the line (δ, v) at the wall: ``(ξ_end, η_end, 𝒜)``; ``ξ_end = inf`` if it has
    none.

    ``𝒜 = ∫_{η_end}^1 η Φ dη`` is the area between the surface, the axis, the line and the
    wall above its end point, divided by h².  For the rough wall (``law.mu_w >= μ2``) the
    end is the tangency ``f = 0``.
    """
    ln = _Line(law, delta, v)
    if not ln.beta < law.beta_max(v):
        return math.inf, math.nan, math.nan
    if not ln.beta * law.dmu < law.t * (1.0 + v) ** 2:  # f monotone (module docstring)
        raise ArithmeticError("beta too large: f(eta) may not be monotone")
    if law.coulomb:
        eta_t = _coulomb_end(ln)
        if eta_t is None:
            return math.inf, math.nan, math.nan
        first = 0.5 * max(eta_t, ETA_FLOOR)
        if eta_t > 0.0:
            # g ± f may vanish just below a Coulomb end (α_w -> 0): grade on that scale
            f, g, D = ln.parts_eta(np.array([eta_t]))
            dD, dS = ln.slopes(eta_t)
            for val, slope in ((D[0], dD), (g[0] + f[0], dS)):
                if slope > 0.0:
                    first = max(min(first, 0.5 * val / slope), ETA_FLOOR)
    elif delta == 0.0:
        eta_t, first = 0.0, 0.5 * ETA_FLOOR
    elif delta < 0.0:  # f >= c0 > 0: the line reaches the surface (not used by rough())
        return math.inf, math.nan, math.nan
    else:
        eta_t = brentq(ln.f_scalar, 0.0, 1.0, xtol=1e-300, rtol=ETA_RTOL, maxiter=200)
        first = 0.5 * max(eta_t, ETA_FLOOR)
    eta_m = 0.5 * (1.0 + eta_t)
    # lower piece in η
    pts = eta_t + _graded(eta_m - eta_t, first, ratio)
    eta, wts = _nodes(pts, law.xq, law.wq)
    f, g, D = ln.parts_eta(eta)
    if np.any(D <= 0.0):
        return math.inf, math.nan, math.nan
    phi = f / np.sqrt(D * (g + f))
    xi = np.dot(wts, phi)
    area = np.dot(wts, eta * phi)
    # upper piece in w = sqrt(1 - η)
    w_m = math.sqrt(0.5 * (1.0 - eta_t))
    kappa = ln.kappa()
    _, _, Dw_m = ln.parts_w(np.array([w_m]))
    c = abs(Dw_m[0] - kappa) / (w_m * w_m)
    scale = math.sqrt(kappa / c) if c > 0.0 else math.inf
    pts = _graded(w_m, 0.5 * scale, ratio) if scale < 2.0 * w_m else np.array([0.0, w_m])
    w, wts = _nodes(pts, law.xq, law.wq)
    f, g, Dw = ln.parts_w(w)
    if np.any(Dw <= 0.0):
        return math.inf, math.nan, math.nan
    phi2 = 2.0 * f / np.sqrt(Dw * (g + f))  # 2wΦ
    xi += np.dot(wts, phi2)
    area += np.dot(wts, (1.0 - w * w) * phi2)
    return xi, eta_t, area


def xi_t(theta_deg, delta, v, mu_s=0.38, mu_2=0.64, I0=0.28, mu_w=math.inf):
    """End point ``(ξ_end, η_end, 𝒜)`` of one line, for tests (see :func:`line_state`)."""
    return line_state(_Law(theta_deg, mu_s, mu_2, I0, mu_w=mu_w), delta, v)


class _Shooter:
    """δ(v, z) with ``ξ_end(δ, v) = e^{-z}``, bracketed from the previous root.

    ``exact_start``: at ``(z_B, v*)`` the root is δ = 0 (the Bagnold line, which ends at the
    surface corner: rough wall, and start regime (a) of a Coulomb wall).
    """

    def __init__(self, law, v_star, z_B, area_B, exact_start=True):
        self.law = law
        self.v_star = v_star
        self.z_B = z_B
        self.area_B = area_B
        self.exact_start = exact_start
        self.guess = 0.0
        self.n_lines = 0
        self.n_shoot = 0

    def __call__(self, v, z):
        """Returns ``(β, η_end, 𝒜)``."""
        law = self.law
        self.n_shoot += 1
        if self.exact_start and z == self.z_B and v == self.v_star:
            return 0.5 * v, 0.0, self.area_B
        target = -z
        cache = {}

        def G(d):
            out = cache.get(d)
            if out is None:
                self.n_lines += 1
                out = cache[d] = line_state(law, d, v)
            return math.log(out[0]) - target

        d = self._coulomb(G, v, z) if law.coulomb else self._rough(G, v, z)
        self.guess = d
        xi, eta_t, area = cache[d] if d in cache else line_state(law, d, v)
        return law.beta_star(v) - d, eta_t, area

    def _bracket(self, G, v, z, d_min):
        """``lo < hi`` with ``G(lo) > 0 >= G(hi)``: a narrow bracket around the previous
        root (the previous call is a nearby RK4 stage), widened geometrically on the side
        that fails; ``lo`` approaches d_min."""
        d0 = max(self.guess, d_min + 1e-12)
        half = max(BRACKET_FRACTION * (d0 - d_min), 1e-14)
        lo, hi = max(d0 - half, 0.5 * (d0 + d_min)), d0 + half
        while G(hi) > 0.0:
            lo, hi, half = hi, hi + 4.0 * half, 4.0 * half
        while not G(lo) > 0.0:
            hi, lo = lo, d_min + 0.25 * (lo - d_min)
            if lo - d_min < 1e-300:
                if d_min == 0.0 and G(0.0) >= 0.0:  # the rough wall at δ = 0
                    return 0.0, hi
                raise _StageFailed(f"no line ends on the wall at v={v!r}, z={z!r}")
        return lo, hi

    def _rough(self, G, v, z):
        law = self.law
        lo, hi = self._bracket(G, v, z, max(0.0, law.beta_star(v) - law.beta_max(v)))
        return brentq(G, lo, hi, xtol=DELTA_XTOL, rtol=4.0 * np.finfo(float).eps, maxiter=200)

    def _coulomb(self, G, v, z):
        """As :meth:`_rough`, with δ < 0 allowed (down to ``β* - β_max``).

        ``G = ln ξ_end - ln(a/h)`` decreases strictly with δ where the line has an end
        (module docstring), and is ``+inf`` below the δ where the end disappears
        (the roots of E merge, or the line turns back): that edge is found by bisection
        first, and a root at a jump is refused.
        """
        law = self.law
        lo, hi = self._bracket(G, v, z, law.beta_star(v) - law.beta_max(v))
        while math.isinf(G(lo)):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                raise _StageFailed(f"no line ends at the wall at v={v!r}, z={z!r}")
            if G(mid) > 0.0:
                lo = mid
            else:
                hi = mid
        d = brentq(G, lo, hi, xtol=DELTA_XTOL, rtol=4.0 * np.finfo(float).eps, maxiter=200)
        if not abs(G(d)) < JUMP_TOL:
            raise _StageFailed(f"xi_end jumps across the wall at v={v!r}, z={z!r}")
        return d


def _rk4_step(fun, x, y, h):
    k1 = fun(x, y)
    k2 = fun(x + 0.5 * h, y + 0.5 * h * k1)
    k3 = fun(x + 0.5 * h, y + 0.5 * h * k2)
    k4 = fun(x + h, y + h * k3)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _rk4(fun, y, xs):
    """Classical RK4 on the nodes xs (fixed steps); returns ys, shape (len(xs), n)."""
    ys = [np.array(y, dtype=float)]
    for x0, x1 in zip(xs[:-1], xs[1:]):
        ys.append(_rk4_step(fun, x0, ys[-1], x1 - x0))
    return np.array(ys)


def _adaptive(fun, x0, y0, x_end, h0, tol, stop=None, switch=None, crossings=None):
    """RK4 with step doubling (error ``|y_{h/2,h/2} - y_h|/15`` on component 0 <= tol).

    Only the *nodes* are used (as the mesh of the accurate runs); a step whose stages
    fail (:class:`_StageFailed`) is halved.  ``switch(x, y)``: a function whose sign
    change marks a kink of ``fun``; the step that crosses it is cut at the crossing
    (brentq on the step length), so that the kink is a node (appended to ``crossings``).
    Returns the accepted nodes and the last state.
    """
    xs = [x0]
    x, y, h = x0, np.array(y0, dtype=float), h0
    sign = 1.0 if x_end > x0 else -1.0
    s_prev = switch(x, y) if switch is not None else 0.0

    def doubled(x, y, h):
        y_half = _rk4_step(fun, x, y, 0.5 * h)
        return y_half, _rk4_step(fun, x + 0.5 * h, y_half, 0.5 * h)

    for _ in range(PILOT_MAX_STEPS):
        h = sign * min(abs(h), abs(x_end - x))
        try:
            y_full = _rk4_step(fun, x, y, h)
            y_half, y_two = doubled(x, y, h)
            err = abs(y_two[0] - y_full[0]) / 15.0 / tol
        except _StageFailed:
            err = math.inf
        if err <= 1.0:
            x_new = x_end if abs(x_end - x - h) <= 1e-14 * abs(h) else x + h
            if switch is not None:
                s_new = switch(x_new, y_two)
                if s_new * s_prev < 0.0:
                    def crossing(hh, x=x, y=y):
                        return switch(x + hh, doubled(x, y, hh)[1])

                    ends = sorted((0.0, x_new - x))
                    h_c = brentq(crossing, *ends, xtol=SWITCH_XTOL * abs(h))
                    x_new, y_two, s_new = x + h_c, doubled(x, y, h_c)[1], 0.0
                    crossings.append((x_new, y_two[0]))
                s_prev = s_new if s_new != 0.0 else -s_prev
            x = x_new
            y = y_two
            xs.append(x)
            if x == x_end or (stop is not None and stop(x, y, h)):
                return np.array(xs), y
        h *= min(PILOT_GROW, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else PILOT_GROW
    raise ArithmeticError("pilot march: too many steps")


def _rhs_z(shoot, eta_t=None):
    """Part A: ``d(v, W, Q)/dz``."""

    def rhs(z, y):
        v = y[0]
        if not v > 0.0:
            raise _StageFailed
        beta, et, area = shoot(v, z)
        if eta_t is not None:
            eta_t[(z, v)] = et
        return np.array([beta - 0.5 * v, math.exp(1.5 * z) * v, math.exp(3.5 * z) * area * v])

    return rhs


def _rhs_v(shoot, eta_t=None):
    """Part B: ``d(z, W, Q)/dv`` (``dz/dv = 1/(β - v/2)``)."""

    def rhs(v, y):
        z = y[0]
        beta, et, area = shoot(v, z)
        if eta_t is not None:
            eta_t[(z, v)] = et
        r = beta - 0.5 * v
        if not r < 0.0:
            raise _StageFailed
        return np.array([1.0, math.exp(1.5 * z) * v, math.exp(3.5 * z) * area * v]) / r

    return rhs


def _sigma(shoot):
    """``σ(v, z) = η_t - η*(v)``: < 0 where the line (δ(v, z), v) ends at α_w < π/2
    (``S > 0`` at its end), >= 0 where it ends tangent in ``μ <= μ_w`` (η_t: root of f,
    0 if δ <= 0).  Continuous; the march's right-hand side has a kink at σ = 0."""
    law = shoot.law

    def sigma(v, z):
        beta = shoot(v, z)[0]
        ln = _Line(law, law.beta_star(v) - beta, v)
        eta_t = 0.0
        if ln.c0 < 0.0:
            eta_t = brentq(ln.f_scalar, 0.0, 1.0, xtol=1e-300, rtol=ETA_RTOL, maxiter=200)
        return eta_t - law.eta_switch(v)

    return sigma


def _pilot(shoot, z_B, v_star, tol, crossings=None):
    """The mesh: adaptive RK4 nodes of part A (in z) and of part B (in v, as fractions of
    v_1); with ``μs < μ_w < μ2`` the kink σ = 0 (:func:`_sigma`) is a node, and its
    ``(z, v)`` is appended to ``crossings``."""
    crossings = [] if crossings is None else crossings
    shoot.guess = 0.0
    rhs = _rhs_z(shoot)
    law = shoot.law
    sw_a = sw_b = None
    if law.coulomb and law.mu_w > law.mu_s:
        sigma = _sigma(shoot)
        sw_a = lambda z, y: sigma(y[0], z)  # noqa: E731
        sw_b = lambda v, y: sigma(v, y[0])  # noqa: E731

    def near_end(z, y, h):
        # v = 0 is less than SWITCH_STEPS steps ahead (and the start is behind)
        return y[0] <= V_SWITCH * v_star and y[0] <= -SWITCH_STEPS * abs(h) * rhs(z, y)[0]

    zs, ya = _adaptive(rhs, z_B, [v_star, 0.0, 0.0], z_B + Z_SPAN, PILOT_H0, tol * v_star,
                       stop=near_end, switch=sw_a, crossings=(part_a := []))
    crossings.extend(part_a)
    if not near_end(zs[-1], ya, zs[-1] - zs[-2]):
        raise ArithmeticError("pilot march did not approach v = 0")
    v1 = ya[0]
    vs, _ = _adaptive(_rhs_v(shoot), v1, [zs[-1], ya[1], ya[2]], 0.0, -PILOT_H0 * v1,
                      tol, switch=sw_b, crossings=(part_b := []))
    crossings.extend((z, v) for v, z in part_b)
    return zs, vs / v1


def _subdivide(nodes, m, grade_first=False):
    """Each interval of ``nodes`` cut into m equal steps (the first quadratically graded)."""
    out = [nodes[:1]]
    for k, (a, b) in enumerate(zip(nodes[:-1], nodes[1:])):
        frac = np.arange(1, m + 1) / m
        if grade_first and k == 0:
            frac = frac**2
        out.append(a + (b - a) * frac)
    out = np.concatenate(out)
    out[-1] = nodes[-1]
    return out


def _march(shoot, mesh, m):
    """Parts A (z) and B (v) on the pilot mesh cut m-fold; returns z, v, W, Q, eta_t.

    The first interval is graded quadratically where the start is singular (δ = 0 at
    z_B: the rough wall and regime (a)), not where it is regular (regime (b))."""
    z_nodes, sig_nodes = mesh
    eta_t = {}
    shoot.guess = 0.0
    zs = _subdivide(z_nodes, m, grade_first=shoot.exact_start)
    ya = _rk4(_rhs_z(shoot, eta_t), [shoot.v_star, 0.0, 0.0], zs)
    v1 = ya[-1, 0]
    vs = v1 * _subdivide(sig_nodes, m)
    vs[-1] = 0.0
    yb = _rk4(_rhs_v(shoot, eta_t), [zs[-1], ya[-1, 1], ya[-1, 2]], vs)
    z = np.concatenate([zs, yb[1:, 0]])
    v = np.concatenate([ya[:, 0], vs[1:]])
    W = np.concatenate([ya[:, 1], yb[1:, 1]])
    Q = np.concatenate([ya[:, 2], yb[1:, 2]])
    # the last node (v = 0) is no RK4 stage: its line separately
    eta_t[(z[-1], 0.0)] = shoot(0.0, z[-1])[1]
    et = np.array([eta_t[(zz, vv)] for zz, vv in zip(z, v)])
    return z, v, W, Q, et


class _Context:
    """Per slope and law: the Bagnold fixed point (highprec), the shooter, the pilot mesh
    and the marches already done (keyed by the subdivision m)."""

    def __init__(self, theta_deg, diameter, g, mu_s, mu_2, I0, n_gl, pilot_tol,
                 mu_w=math.inf):
        self.law = law = _Law(theta_deg, mu_s, mu_2, I0, n_gl, mu_w)
        if not mu_s < law.t < mu_2:
            raise ValueError("need mu_s < tan(theta) < mu_2")
        # the scaled Bagnold line does not depend on a, d, g
        ns = highprec.noslip(theta_deg, 0.05, diameter, g,
                             highprec.MpJop(str(mu_s), str(mu_2), str(I0)))
        self.H = float(ns["H_star"])
        self.xi_s = float(ns["X_s"] / ns["H_star"])
        self.area_B = float(ns["A_s"] / ns["H_star"] ** 2)
        self.v_star = 1.0 / math.sqrt(self.H)
        self.z_B = -math.log(self.xi_s)
        # start regime: (a) the Bagnold line ends at the surface corner (E > 0 on (0, 1)),
        # (b) it meets E = 0 at eta_c > 0 first, and the start has δ_B < 0
        self.eta_c = line_state(law, 0.0, self.v_star)[1] if law.coulomb else 0.0
        self.regime = "a" if self.eta_c == 0.0 else "b"
        self.shoot = _Shooter(law, self.v_star, self.z_B, self.area_B,
                              exact_start=self.regime == "a")
        self.delta_B, self.eta_B = 0.0, 0.0
        if self.regime == "b":
            beta_B, self.eta_B, _ = self.shoot(self.v_star, self.z_B)
            self.delta_B = law.beta_star(self.v_star) - beta_B
        self.crossings = []
        self.mesh = _pilot(self.shoot, self.z_B, self.v_star, pilot_tol, self.crossings)
        self.runs = {}

    def run(self, m):
        if m not in self.runs:
            self.runs[m] = _march(self.shoot, self.mesh, m)
        return self.runs[m]


def rough(theta_deg, half_width=0.05, diameter=0.5e-3, g=9.81, mu_s=0.38, mu_2=0.64, I0=0.28,
          n_sub=N_SUB, n_gl=N_GL, pilot_tol=None, mu_w=math.inf):
    """The matching zone (Sect. 4.2.2) by quadrature lines and a fixed-mesh march: rough
    wall (``mu_w >= mu_2``, the default ``inf``) or Coulomb wall of friction ``mu_w``.

    Parameters
    ----------
    theta_deg : float
        Slope [degrees], ``μs < tan θ < μ2``.
    half_width, diameter, g : float
        a [m], d [m], gravity [m/s²].
    mu_s, mu_2, I0 : float
        Jop law (Eq. 31).
    n_sub : int
        RK4 steps per pilot step in the coarse run (the fine run has twice as many).
    n_gl : int
        Gauss–Legendre nodes per quadrature panel.
    pilot_tol : float, optional
        Tolerance of the pilot march that makes the mesh; default :data:`PILOT_TOL`.
    mu_w : float
        Wall friction (``τ_w = min(μ_w, μ) σ_w``); ``>= mu_2`` is the rough wall, computed
        by the rough code path unchanged.

    Returns
    -------
    dict
        Scalars (Richardson-extrapolated): ``h_max`` [m], ``v_max`` [m/s], ``q`` [m²/s]
        (per unit width 2a), ``w_wall_surface`` [m/s], and ``h_bagnold`` [m] (from
        :mod:`highprec`); ``err`` (dict: ``|extrapolated - fine|`` per scalar);
        ``H_star``, ``v_star``, ``z_B``, ``z_1`` (end of part A), ``n_mesh`` (pilot steps
        of parts A and B); the fine march at its nodes: ``h`` [m],
        ``psi = ln v`` (``-inf`` at ``h_max``), ``v``, ``w_axis = w(0, h)`` [m/s],
        ``eta_t`` (depth / h of the line's end at the wall: the tangency for the rough
        wall; 0 at h_B in regime (a)) and ``y_wall = h η_t`` [m] (so the wall slip
        velocity at depth ``y_wall`` is ``w_axis``, Fig. 10); ``h_wall`` [m] (scalar:
        ``h_max η_t(v = 0)``); ``n_lines``, ``n_shootings`` (cumulated over the runs of
        this slope); ``mu_w``, the start ``regime`` ("a" or "b", module docstring),
        ``delta_B`` (δ at ``(z_B, v*)``, 0 in regime (a)), ``eta_c`` (where the Bagnold
        line meets E = 0; 0 in regime (a)) and ``eta_B`` (end depth / h_B of the first
        matching line).  Memoised per arguments.

    Raises
    ------
    ArithmeticError
        If the pilot march fails (a stage without a line that ends on the wall, no
        approach to v = 0 within :data:`Z_SPAN`): not met in the table's range.
    """
    pilot_tol = PILOT_TOL if pilot_tol is None else float(pilot_tol)
    base = (float(theta_deg), float(half_width), float(diameter), float(g), float(mu_s),
            float(mu_2), float(I0), int(n_gl), pilot_tol, float(mu_w))
    key = base + (int(n_sub),)
    if key in _CACHE:
        return _CACHE[key]
    a = float(half_width)
    ctx = _CONTEXTS.get(base)
    if ctx is None:
        ctx = _CONTEXTS[base] = _Context(theta_deg, diameter, g, mu_s, mu_2, I0, n_gl,
                                         pilot_tol, mu_w)
    law, shoot, mesh = ctx.law, ctx.shoot, ctx.mesh
    v_star, z_B, area_B, xi_s, H = ctx.v_star, ctx.z_B, ctx.area_B, ctx.xi_s, ctx.H
    runs = [ctx.run(m) for m in (n_sub, 2 * n_sub)]

    C0 = law.I0 * math.sqrt(g * math.cos(math.radians(theta_deg))) / diameter
    h_B = a / xi_s

    def scalars(run):
        z, v, W, Q, et = run
        z_max, W_max, Q_max = z[-1], W[-1], Q[-1]
        w_wall = C0 * a**1.5 * W_max
        return {
            "h_max": a * math.exp(z_max),
            "h_wall": a * math.exp(z_max) * et[-1],
            "w_wall_surface": w_wall,
            "v_max": w_wall + 2.0 / 3.0 * C0 * v_star * h_B**1.5,
            "q": C0 * a**2.5 * (2.0 / 7.0 * area_B * v_star * math.exp(3.5 * z_B) + Q_max),
        }

    s1, s2 = scalars(runs[0]), scalars(runs[1])
    out = {k: s2[k] + (s2[k] - s1[k]) / 15.0 for k in s2}
    err = {k: abs(out[k] - s2[k]) for k in s2}
    z, v, W, Q, et = runs[1]
    h = a * np.exp(z)
    with np.errstate(divide="ignore"):
        psi = np.log(v)
    w_axis = C0 * a**1.5 * (W[-1] - W)
    out.update(
        h_bagnold=h_B, err=err, H_star=H, v_star=v_star, z_B=z_B, z_1=mesh[0][-1],
        n_mesh=(len(mesh[0]) - 1, len(mesh[1]) - 1),
        h=h, psi=psi, v=v, w_axis=w_axis, eta_t=et, y_wall=h * et,
        n_lines=shoot.n_lines, n_shootings=shoot.n_shoot, theta_deg=theta_deg,
        mu_w=float(mu_w), regime=ctx.regime, delta_B=ctx.delta_B, eta_c=ctx.eta_c,
        eta_B=ctx.eta_B,
    )
    _CACHE[key] = out
    return out
