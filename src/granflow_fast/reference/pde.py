"""The 2D μ(I) reference solve of the channel's cross-section (finite elements, scikit-fem).

This is a *reference*, not the main path: it solves the same rheology as the characteristic
construction of de Ryck et al. (Sect. 4) without its assumptions, to measure how far the
construction is from the exact steady, fully developed μ(I) flow (docs/model-accuracy.md).
It is slow (seconds to a minute per solve) and needs scikit-fem (``pip install ".[pde]"``).

The problem (half cross-section ``0 <= x <= a``, depth ``0 <= y <= D`` below the flat free
surface, ``w(x, y)`` the down-slope velocity; lithostatic ``P = ρ g cos θ y``, Sect. 2):

.. math::

    \\nabla\\cdot\\Big(\\mu(I) P \\frac{\\nabla w}{|\\nabla w|}\\Big) + ρ g \\sin θ = 0,
    \\qquad I = \\frac{d |\\nabla w|}{\\sqrt{P/ρ}},

with symmetry at ``x = 0``, a stress-free surface ``y = 0`` (both natural), ``w = 0`` on the
bottom ``y = D`` (deep in the static heap) and, on the wall ``x = a``, either a Coulomb friction
``τ_w = μ_w P`` where it slides, or no slip.  In units of ``d`` and ``sqrt(g d)`` the solution
minimises the convex energy

.. math::

    J(w) = \\int Φ_ε(|\\nabla w|, y)\\,dA - \\tan θ \\int w\\,dA
           + \\int_{wall} μ_w\\, y\\, \\sqrt{w^2 + ε^2}\\,dl,
    \\qquad Φ(s, y) = \\int_0^s μ\\Big(\\frac{s'}{\\sqrt{y\\cos θ}}\\Big) y\\,ds'
           = y\\sqrt{y \\cos θ}\\, M\\Big(\\frac{s}{\\sqrt{y\\cos θ}}\\Big),

``M(I) = ∫_0^I μ``, ``Φ_ε(s) = Φ(sqrt(s² + ε²))`` (convex: ``Φ`` is convex and increasing in
``s``, as ``μ`` increases).  At the surface ``P -> 0`` and ``I -> ∞``, but ``μ -> μ(∞)`` (``μ2``
for the Jop law, Eq. 31) keeps ``Φ ≈ μ2 y s`` finite and the stress ``μ P`` bounded: the
energy is well defined up to ``y = 0`` (the quadrature points lie inside the elements).

The rough wall (``wall="rough"``, the construction's no-slip limit) is solved as its
*relaxation*: the energy grows linearly in ``|∇w|`` with slope ``μ(∞) y`` at large shear rate,
so a no-slip wall can be undercut by a shear layer of vanishing thickness that costs
``μ(∞) P |w|`` per unit wall length: the no-slip problem's minimiser is that of a Coulomb wall
with ``μ_w = μ(∞)`` (Temam & Strang's relaxation of linear-growth functionals).  A wall with
``μ_w >= μ(∞)`` therefore behaves like no slip, and the solver's strong no-slip option
(``wall="no-slip"``: ``w = 0`` on the wall) converges to the same flow, with the shear layer
spread over the first row of elements (tests/test_pde.py).  The issue's "slip in a layer a few
grains thick under the surface, where the wall shear reaches μ2 P" is this layer.

Numerics: P2 triangles on a tensor mesh graded towards the wall and the free surface;
damped Newton on ``J`` (sparse LU of the Hessian, backtracking line search on ``J``) with a
Picard (Kačanov) fallback, the lagged-coefficient step, which never increases ``J`` because
``Φ(sqrt(t))`` is concave in ``t``; continuation in ε from ``EPS_START`` down to ``eps``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse.linalg as spla
from numba import njit

from .. import results as res
from .._validate import check_number
from ..rheology import KIND_JOP, JopLaw, LinearLaw, builtin_dmu_I, builtin_mu_I

#: First ε of the continuation (units of sqrt(g/d)); each stage divides it by EPS_FACTOR.
#: A longer continuation (from 0.3) costs three times the Newton steps for the same answer:
#: the damped Newton method converges from w = 0 at any ε, so the continuation only needs to
#: supply the stages 4ε, 2ε, ε of the extrapolation and a start that is not too far.
EPS_START = 3e-3
EPS_FACTOR = 3.0
#: The largest ε accepted.
EPS_MAX = 0.3
#: Newton: stop when the step is below NEWTON_TOL (1 + max|w|) in the max norm (the stages
#: whose outputs are kept; the continuation's other stages stop at NEWTON_TOL_PATH).
NEWTON_TOL = 1e-8
NEWTON_TOL_PATH = 1e-5
#: Range of the observed order of the ε-error taken by the extrapolation.
EPS_ORDER_MIN = 0.25
EPS_ORDER_MAX = 2.0
NEWTON_MAXITER = 60
#: Armijo constant and the smallest step of the backtracking line search.
ARMIJO = 1e-4
MIN_STEP = 1.0 / 64.0
#: Mesh presets: (elements across, elements in depth, grading exponents towards the wall and
#: the surface).  Graded nodes ``x = a (1 - g(1 - t))``, ``y = D g(t)``,
#: ``g(t) = GRADING_LINEAR t + (1 - GRADING_LINEAR) t^beta``: the first cells at the wall and
#: the surface are GRADING_LINEAR times the mean size (the slip layer under the surface at the
#: wall is a few grains thick).
MESHES = {"coarse": (24, 24), "medium": (48, 48), "fine": (96, 96)}
GRADING_WALL = 2.0
GRADING_SURFACE = 2.0
GRADING_LINEAR = 0.1
#: Default domain depth over the constant-friction dead-zone depth Λ(tan θ/μs) a (Eq. 14), and
#: its floor in grains.
DEPTH_FACTOR = 2.5
DEPTH_MIN = 20.0
#: The wall slides where its velocity exceeds SLIDE_FACTOR ε (its traction is then within
#: 0.5 % of μ_w P; where it holds, the regularised wall creeps at w ~ ε): h_wall, the depth of
#: the sliding layer, is where the wall velocity falls through that level.
SLIDE_FACTOR = 10.0
#: Points of the returned profiles.
N_PROFILE = 401
MESSAGES = {
    "ok": "ok",
    "newton": "Newton's method (with the Picard fallback) did not converge at eps = {eps:.3g}",
}


# ----------------------------------------------------------------------------- pointwise law


@njit(cache=True, error_model="numpy")
def _mu_antiderivative(I, p):
    """``M(I) = ∫_0^I μ(I') dI'`` of a built-in law (Jop, Eq. 31; linear)."""
    if p[0] == KIND_JOP:
        return p[2] * I - (p[2] - p[1]) * p[3] * math.log1p(I / p[3])
    return p[1] * I + 0.5 * p[2] * I * I


@njit(cache=True, error_model="numpy")
def pointwise(gx, gy, y, eps, cos_theta, p, k, kxx, kxy, kyy, phi):
    """Coefficients of the regularised flux at the quadrature points (flat arrays).

    With ``s = sqrt(|g|² + ε²)``, ``b = sqrt(y cos θ)``, ``I = s/b``, ``m = μ(I) y``: the flux
    is ``k g`` with ``k = m/s`` (also the Picard coefficient), its Jacobian
    ``k Id + (m_s - k) g gᵀ/s²`` with ``m_s = y μ'(I)/b`` (symmetric positive definite:
    ``m_s >= 0``), and the energy density ``phi = y b M(I)``.
    """
    e2 = eps * eps
    for i in range(gx.size):
        s2 = gx[i] * gx[i] + gy[i] * gy[i] + e2
        s = math.sqrt(s2)
        b = math.sqrt(y[i] * cos_theta)
        I = s / b
        m = builtin_mu_I(I, p) * y[i]
        m_s = y[i] * builtin_dmu_I(I, p) / b
        kk = m / s
        c = (m_s - kk) / s2
        k[i] = kk
        kxx[i] = kk + c * gx[i] * gx[i]
        kxy[i] = c * gx[i] * gy[i]
        kyy[i] = kk + c * gy[i] * gy[i]
        phi[i] = y[i] * b * _mu_antiderivative(I, p)


# ----------------------------------------------------------------------------- forms


def _forms():
    from skfem import BilinearForm, LinearForm

    @BilinearForm
    def hess(u, v, w):
        gu, gv = u.grad, v.grad
        return (w.kxx * gu[0] * gv[0] + w.kxy * (gu[0] * gv[1] + gu[1] * gv[0])
                + w.kyy * gu[1] * gv[1])

    @LinearForm
    def resid(v, w):
        return w.fx * v.grad[0] + w.fy * v.grad[1]

    @LinearForm
    def load(v, w):
        return v

    @BilinearForm
    def mass(u, v, w):
        return w.c * u * v

    @LinearForm
    def wall_resid(v, w):
        return w.c * v

    return hess, resid, load, mass, wall_resid


# ----------------------------------------------------------------------------- mesh


def _grading(t, beta):
    """The node map ``GRADING_LINEAR t + (1 - GRADING_LINEAR) t^beta`` of [0, 1]."""
    return GRADING_LINEAR * t + (1.0 - GRADING_LINEAR) * t**beta


def graded_nodes(n, beta):
    """``n + 1`` nodes on [0, 1], first spacing ``GRADING_LINEAR/n`` (fine at 0)."""
    return _grading(np.linspace(0.0, 1.0, n + 1), beta)


def build_mesh(A, D, n_x, n_y, L=None):
    """Tensor P2 mesh of ``[0, A] x [0, D]`` graded towards the wall ``x = A`` and ``y = 0``.

    In depth the nodes are ``L g(j/n_y)``, ``g = graded_nodes``'s map, continued past ``L``
    with the same law until ``D`` (default ``L = D``): a deeper domain adds rows at the
    bottom and leaves the upper ones as they are (the geometry test relies on it).
    """
    from skfem import MeshTri

    xs = A * (1.0 - graded_nodes(n_x, GRADING_WALL)[::-1])
    L = D if L is None else L
    j = np.arange(0, 4 * n_y * max(1.0, D / L) + 2)
    t = j / n_y
    ys = L * _grading(t, GRADING_SURFACE)
    ys = ys[ys < D * (1.0 - 1e-9)]
    if ys.size > 2 and D - ys[-1] < 0.3 * (ys[-1] - ys[-2]):
        ys = ys[:-1]
    return MeshTri.init_tensor(xs, np.append(ys, D))


# ----------------------------------------------------------------------------- the discrete problem


class _Problem:
    """Assembled pieces of one mesh: bases, quadrature data, Dirichlet dofs, the wall."""

    def __init__(self, A, D, n_x, n_y, tan_theta, cos_theta, p, mu_w, no_slip, source=None,
                 L=None):
        """``source(x, y)``: a body force in place of the constant ``tan θ`` (tests);
        ``L``: the depth over which the mesh has ``n_y`` rows (default ``D``)."""
        from skfem import Basis, ElementTriP2, FacetBasis, LinearForm, asm

        self.A, self.D = A, D
        self.tan_theta, self.cos_theta, self.p, self.mu_w = tan_theta, cos_theta, p, mu_w
        self.mesh = build_mesh(A, D, n_x, n_y, L)
        self.basis = Basis(self.mesh, ElementTriP2(), intorder=4)
        self.forms = _forms()
        self.asm = asm
        self.y_qp = np.ascontiguousarray(np.asarray(self.basis.global_coordinates())[1]).ravel()
        self.dx = self.basis.dx
        if source is None:
            self.f_load = asm(self.forms[2], self.basis)
        else:
            self.f_load = asm(LinearForm(lambda v, w: source(w.x[0], w.x[1]) * v), self.basis)
            self.tan_theta = 1.0
        on_wall = lambda x: np.isclose(x[0], A)  # noqa: E731
        fixed = [self.basis.get_dofs(lambda x: np.isclose(x[1], D)).all()]
        if no_slip:
            fixed.append(self.basis.get_dofs(on_wall).all())
        self.fixed = np.unique(np.concatenate(fixed))
        self.free = np.setdiff1d(np.arange(self.basis.N), self.fixed)
        self.wall = None
        if not no_slip and mu_w > 0.0:
            self.wall = FacetBasis(self.mesh, ElementTriP2(), intorder=6,
                                   facets=self.mesh.facets_satisfying(on_wall))
            self.y_w = np.asarray(self.wall.global_coordinates())[1]
        n = self.y_qp.size
        self._buf = [np.empty(n) for _ in range(5)]
        self.timing = {"assembly": 0.0, "solve": 0.0}
        self.n_newton = 0
        self.n_picard = 0

    @property
    def n_dofs(self):
        return self.basis.N

    # --- pointwise data
    def _local(self, w, eps):
        u = self.basis.interpolate(w)
        g = u.grad
        k, kxx, kxy, kyy, phi = self._buf
        pointwise(np.ascontiguousarray(g[0]).ravel(), np.ascontiguousarray(g[1]).ravel(),
                  self.y_qp, eps, self.cos_theta, self.p, k, kxx, kxy, kyy, phi)
        shp = g[0].shape
        return u, g, shp

    def _wall_local(self, w, eps):
        ww = np.asarray(self.wall.interpolate(w))
        r = np.sqrt(ww * ww + eps * eps)
        return ww, r

    def energy(self, w, eps):
        """``J(w)`` of the regularised problem (per ρ g cos θ d² ... in the reduced units)."""
        u, g, shp = self._local(w, eps)
        phi = self._buf[4].reshape(shp)
        J = float(np.sum(phi * self.dx)) - self.tan_theta * float(self.f_load @ w)
        if self.wall is not None:
            _, r = self._wall_local(w, eps)
            J += self.mu_w * float(np.sum(self.y_w * r * self.wall.dx))
        return J

    def linearise(self, w, eps, picard=False):
        """Gradient of J and its Hessian (Newton) or the lagged-coefficient matrix (Picard)."""
        t0 = time.perf_counter()
        hess, resid, _, mass, wall_resid = self.forms
        u, g, shp = self._local(w, eps)
        k, kxx, kxy, kyy, _ = (b.reshape(shp) for b in self._buf)
        R = self.asm(resid, self.basis, fx=k * g[0], fy=k * g[1]) - self.tan_theta * self.f_load
        if picard:
            K = self.asm(hess, self.basis, kxx=k, kxy=np.zeros_like(k), kyy=k)
        else:
            K = self.asm(hess, self.basis, kxx=kxx, kxy=kxy, kyy=kyy)
        if self.wall is not None:
            ww, r = self._wall_local(w, eps)
            c = self.mu_w * self.y_w
            R = R + self.asm(wall_resid, self.wall, c=c * ww / r)
            cw = c / r if picard else c * eps * eps / r**3
            K = K + self.asm(mass, self.wall, c=cw)
        self.timing["assembly"] += time.perf_counter() - t0
        return R, K

    def step(self, R, K):
        t0 = time.perf_counter()
        I = self.free
        d = np.zeros_like(R)
        d[I] = spla.splu(K[I][:, I].tocsc(), permc_spec="MMD_AT_PLUS_A").solve(-R[I])
        self.timing["solve"] += time.perf_counter() - t0
        return d

    def newton(self, w, eps, tol=NEWTON_TOL):
        """Minimise J at this ε from ``w``; returns ``(w, converged, iterations)``."""
        J = self.energy(w, eps)
        for it in range(1, NEWTON_MAXITER + 1):
            R, K = self.linearise(w, eps)
            d = self.step(R, K)
            w_new, J_new, ok = self._line_search(w, J, d, R, eps)
            self.n_newton += 1
            if not ok:
                # Picard (Kačanov) step: the minimiser of the quadratic majorant of J
                R, Kp = self.linearise(w, eps, picard=True)
                d = self.step(R, Kp)
                w_new, J_new, ok = self._line_search(w, J, d, R, eps)
                self.n_picard += 1
                if not ok:
                    return w, False, it
            w, J = w_new, J_new
            if np.max(np.abs(d)) <= tol * (1.0 + np.max(np.abs(w))):
                return w, True, it
        return w, False, NEWTON_MAXITER

    def _line_search(self, w, J, d, R, eps):
        slope = float(R @ d)
        if not slope < 0.0:
            # no descent direction (or already converged to round-off)
            small = np.max(np.abs(d)) <= NEWTON_TOL * (1.0 + np.max(np.abs(w)))
            return w, J, bool(small)
        alpha = 1.0
        while alpha >= MIN_STEP:
            w_t = w + alpha * d
            J_t = self.energy(w_t, eps)
            if J_t <= J + ARMIJO * alpha * slope:
                return w_t, J_t, True
            alpha *= 0.5
        # round-off floor: the energy cannot resolve the decrease of a tiny step
        if np.max(np.abs(d)) <= 1e3 * NEWTON_TOL * (1.0 + np.max(np.abs(w))):
            return w + d, J, True
        return w, J, False

    # --- outputs
    def outputs(self, w, eps):
        """Scalars and profiles (reduced units) of the solution ``w``."""
        A, D = self.A, self.D
        mu_s = float(builtin_mu_I(0.0, self.p))
        u = self.basis.interpolate(w)
        area_int = float(np.sum(np.asarray(u) * self.dx))
        xs = np.linspace(0.0, A, N_PROFILE)
        ys = D * graded_nodes(N_PROFILE - 1, GRADING_SURFACE)
        surf = self._values(w, np.vstack([xs, np.zeros_like(xs)]))
        axis_pts = np.vstack([np.zeros_like(ys), ys])
        wall_pts = np.vstack([np.full_like(ys, A), ys])
        axis_w = self._values(w, axis_pts)
        wall_w = self._values(w, wall_pts)
        axis_ratio, _ = self._stress_ratio(w, axis_pts, eps)
        wall_ratio, wall_shear = self._stress_ratio(w, wall_pts, eps)
        if self.wall is not None:
            # the traction of the (regularised) wall term itself, exact for the discrete
            # problem; the bulk gradient's normal component is only its weak counterpart
            wall_shear = self.mu_w * np.abs(wall_w) / np.sqrt(wall_w * wall_w + eps * eps)
        return {
            "V_max": float(surf[0]), "q": area_int / A,
            "h_max": _last_crossing(ys, axis_ratio, mu_s),
            "h_wall": _last_crossing(ys, wall_w, SLIDE_FACTOR * eps),
            "w_wall_surface": float(surf[-1]),
            "surface_x": xs, "surface_w": surf, "profile_h": ys, "profile_w": axis_w,
            "wall_y": ys, "wall_w": wall_w, "wall_shear_over_P": wall_shear,
            "axis_stress_ratio": axis_ratio, **self._grid(w),
        }

    def _grid(self, w, nx=101, ny=81):
        """``w`` on a regular grid of the half cross-section (for plots)."""
        x = np.linspace(0.0, self.A, nx)
        y = np.linspace(0.0, self.D, ny)
        X, Y = np.meshgrid(x, y)
        W = self._values(w, np.vstack([X.ravel(), Y.ravel()])).reshape(ny, nx)
        return {"field_x": x, "field_y": y, "field_w": W}

    def _values(self, w, pts):
        return self._probe(pts, "values") @ w

    def _probe(self, pts, kind):
        """The probe matrices of a point set, built once (the element search is the cost)."""
        key = (kind, pts.shape, pts.tobytes())
        cache = self.__dict__.setdefault("_probes", {})
        if key not in cache:
            cache[key] = (self.basis.probes(pts).tocsr() if kind == "values"
                          else _grad_probes(self.basis, pts))
        return cache[key]

    def _stress_ratio(self, w, pts, eps):
        """``|τ|/P`` and the wall shear ``|τ_xz|/P`` at points (from the element holding each)."""
        gx, gy = self._probe(pts, "grad")
        gx, gy = gx @ w, gy @ w
        n = gx.size
        k, kxx, kxy, kyy, phi = (np.empty(n) for _ in range(5))
        y = np.maximum(pts[1], 1e-300)
        pointwise(gx, gy, y, eps, self.cos_theta, self.p, k, kxx, kxy, kyy, phi)
        s = np.sqrt(gx * gx + gy * gy + eps * eps)
        mu = k * s / y
        return mu * np.hypot(gx, gy) / s, mu * np.abs(gx) / s


def _grad_probes(basis, pts):
    """Sparse matrices giving ``∂w/∂x`` and ``∂w/∂y`` at points (cf. ``basis.probes``)."""
    from scipy.sparse import coo_matrix

    # keep points strictly inside the domain so that the element finder always succeeds
    cells = basis.mesh.element_finder(mapping=basis.mapping)(*pts)
    loc = basis.mapping.invF(pts[:, :, np.newaxis], tind=cells)
    grads = np.array([basis.elem.gbasis(basis.mapping, loc, k, tind=cells)[0].grad
                      for k in range(basis.Nbfun)])  # (Nbfun, 2, npts, 1)
    n = pts.shape[1]
    rows = np.tile(np.arange(n), basis.Nbfun)
    cols = basis.element_dofs[:, cells].ravel()
    out = []
    for c in range(2):
        out.append(coo_matrix((grads[:, c, :, 0].ravel(), (rows, cols)),
                              shape=(n, basis.N)).tocsr())
    return out


def _last_crossing(ys, ratio, level):
    """The deepest depth where ``ratio`` falls through ``level`` (linear interpolation)."""
    above = np.nonzero(ratio >= level)[0]
    if above.size == 0:
        return 0.0
    i = above[-1]
    if i + 1 >= ys.size:
        return float(ys[-1])
    r0, r1 = ratio[i], ratio[i + 1]
    return float(ys[i] + (ys[i + 1] - ys[i]) * (r0 - level) / (r0 - r1))


# ----------------------------------------------------------------------------- API


#: The scalar outputs, in the order of the convergence tables.
SCALARS = ("h_max", "V_max", "q", "w_wall_surface", "h_wall")
_WALLS = ("rough", "coulomb")
_NO_SLIP = ("relaxed", "strong")


def _eps_schedule(eps):
    """``max(EPS_START, eps)``, divided by EPS_FACTOR down to ``eps`` (the last stage)."""
    out = [max(EPS_START, eps)]
    while out[-1] / EPS_FACTOR > eps * (1.0 + 1e-9):
        out.append(out[-1] / EPS_FACTOR)
    if out[-1] > eps * (1.0 + 1e-9):
        out.append(eps)
    return out


def _mesh_size(mesh):
    if isinstance(mesh, str):
        if mesh not in MESHES:
            raise ValueError(f"mesh must be one of {tuple(MESHES)} or (n_x, n_y), got {mesh!r}")
        return MESHES[mesh]
    try:
        n_x, n_y = (int(v) for v in mesh)
    except (TypeError, ValueError):
        raise ValueError(f"mesh must be one of {tuple(MESHES)} or (n_x, n_y), got {mesh!r}") \
            from None
    if n_x < 2 or n_y < 2:
        raise ValueError(f"mesh needs at least 2 x 2 elements, got {mesh!r}")
    return n_x, n_y


def default_depth(theta_deg, law, half_width, wall="rough", mu_w=math.inf):
    """Default domain depth [m]: ``DEPTH_FACTOR`` times the constant-friction dead-zone depth
    ``Λ(tan θ/μs) a`` (Eq. 14); the construction's ``h_max`` is 1.6–1.7 times it at every
    slope (docs/paper-notes.md §9).  A weak Coulomb wall carries the excess of the driving
    force over the heap's friction, ``tan θ - μs ≈ μ_w h/(2a)`` (§10): at least
    ``DEPTH_FACTOR`` times that depth."""
    from ..api import lambda_eq14

    t = math.tan(math.radians(theta_deg))
    mu_s = float(law.tan_range[0])
    D = DEPTH_FACTOR * lambda_eq14(t / mu_s) * half_width
    if wall == "coulomb" and mu_w > 0.0:
        D = max(D, DEPTH_FACTOR * (t - mu_s) * 2.0 * half_width / mu_w)
    return D


def _setup(theta_deg, half_width, diameter, g, law, wall, mu_w, mesh, eps, depth, no_slip):
    """Validated, reduced inputs of :func:`solve_pde`."""
    from ..api import _resolve_law

    theta_deg = check_number("theta_deg", theta_deg, lo=0.0, hi=90.0)
    a = check_number("half_width", half_width, positive=True)
    d = check_number("diameter", diameter, positive=True)
    g = check_number("g", g, positive=True)
    eps = check_number("eps", eps, positive=True)
    if eps > EPS_MAX:
        raise ValueError(f"eps must be <= {EPS_MAX}, got {eps!r}")
    law = _resolve_law(law)
    if not isinstance(law, (JopLaw, LinearLaw)):
        raise ValueError("the PDE reference supports the built-in laws (JopLaw, LinearLaw)")
    if wall not in _WALLS:
        raise ValueError(f"wall must be one of {_WALLS}, got {wall!r}")
    if no_slip not in _NO_SLIP:
        raise ValueError(f"no_slip must be one of {_NO_SLIP}, got {no_slip!r}")
    if wall == "coulomb":
        if mu_w is None:
            raise ValueError("wall='coulomb' needs mu_w, the wall's friction coefficient")
        mu_w = check_number("mu_w", mu_w, nonneg=True)
    elif mu_w is not None:
        raise ValueError("mu_w is the friction of a Coulomb wall: give wall='coulomb'")
    else:
        mu_w = float(law.tan_range[1])  # the relaxed no-slip wall: μ(I -> ∞)
    strong = wall == "rough" and (no_slip == "strong" or not math.isfinite(mu_w))
    n_x, n_y = _mesh_size(mesh)
    tan_theta = math.tan(math.radians(theta_deg))
    lo, hi = law.tan_range
    mesh_depth = default_depth(theta_deg, law, a, wall, mu_w) if lo < tan_theta < hi else a
    mesh_depth = max(mesh_depth, DEPTH_MIN * d)
    depth = mesh_depth if depth is None else check_number("depth", depth, positive=True)
    mesh_depth = min(mesh_depth, depth)  # n_y rows over the default depth, or the domain
    return dict(theta_deg=theta_deg, a=a, d=d, g=g, law=law, wall=wall, mu_w=mu_w,
                strong=strong, n_x=n_x, n_y=n_y, eps=eps, depth=depth, tan_theta=tan_theta,
                mesh_depth=mesh_depth)


def _run(s, record=None, schedule=None):
    """Continuation in ε on one mesh (default schedule ``_eps_schedule(s["eps"])``);
    ``record(eps, problem, w)`` after every stage."""
    t0 = time.perf_counter()
    prob = _Problem(s["a"] / s["d"], s["depth"] / s["d"], s["n_x"], s["n_y"], s["tan_theta"],
                    math.cos(math.radians(s["theta_deg"])), s["law"].params,
                    s["mu_w"], s["strong"], L=s["mesh_depth"] / s["d"])
    t_setup = time.perf_counter() - t0
    w = np.zeros(prob.n_dofs)
    stages = []
    ok = True
    eps = None
    schedule = schedule or _eps_schedule(s["eps"])
    for i, eps in enumerate(schedule):
        tol = NEWTON_TOL if i >= len(schedule) - 3 else NEWTON_TOL_PATH
        w, ok, n_it = prob.newton(w, eps, tol)
        stages.append((eps, n_it))
        if not ok:
            break
        if record is not None:
            record(eps, prob, w)
    timing = dict(prob.timing, setup=t_setup, total=time.perf_counter() - t0)
    return prob, w, ok, eps, stages, timing


def solve_pde(theta_deg, *, half_width=0.05, diameter=0.5e-3, g=9.81, law=None, wall="rough",
              mu_w=None, mesh="medium", eps=1e-4, depth=None, no_slip="relaxed"):
    """Steady fully developed μ(I) flow in the channel's cross-section (2D reference solve).

    A reference for the characteristic construction (:func:`granflow_fast.solve_channel`),
    not the main path; see the module docstring for the problem and the method.

    Parameters
    ----------
    theta_deg : float
        Slope [deg].
    half_width, diameter, g : float
        Channel half-width a [m], grain diameter d [m], gravity [m/s²] (as ``solve_channel``).
    law : JopLaw or LinearLaw, optional
        Default the Jop law (Eq. 31) with the paper's parameters.
    wall : {"rough", "coulomb"}
        ``"rough"``: the no-slip wall (the construction's rough wall, Sect. 4.2.2);
        ``"coulomb"``: a Coulomb wall of friction ``mu_w`` (sliding where ``τ_w = μ_w P``).
    mu_w : float, optional
        Friction coefficient of the Coulomb wall, ``>= 0``.
    mesh : {"coarse", "medium", "fine"} or (int, int)
        Elements across the half-width and in depth (P2 triangles, two per cell).
    eps : float
        Final regularisation ε of ``|∇w|`` [units of ``sqrt(g/d)``], ``<= EPS_MAX``.
    depth : float, optional
        Domain depth D [m] (``w = 0`` on ``y = D``); default ``DEPTH_FACTOR`` times the
        constant-friction dead-zone depth (Eq. 14 with μs), at least ``DEPTH_MIN`` grains.
    no_slip : {"relaxed", "strong"}
        How the rough wall is imposed: as its relaxation, a wall friction ``μ(I -> ∞) P``
        (default; exact for the limit, see the module docstring), or strongly, ``w = 0``.

    Returns
    -------
    PDEResult
        ``status`` "ok", "no_steady_flow" (``tan θ`` outside the law's range) or "failed"
        (Newton's method did not converge; the scalars are NaN).  The scalars are
        extrapolated to ε -> 0 from the continuation's last stages ``4ε, 2ε, ε`` (their error
        is linear in ε: ``f = 2 f(ε) - f(2ε)``); ``eps_error`` is the change of that
        extrapolation from the pair ``(4ε, 2ε)`` to ``(2ε, ε)``, ``eps_values`` the values at
        ``(4ε, 2ε, ε)``.
        The mesh error is not included: see :func:`convergence_study`.
    """
    s = _setup(theta_deg, half_width, diameter, g, law, wall, mu_w, mesh, eps, depth, no_slip)
    _require_skfem()
    lo, hi = s["law"].tan_range
    if not lo < s["tan_theta"] < hi:
        return _result(s, res.NO_STEADY_FLOW,
                       f"tan(theta) = {s['tan_theta']:.6g} is outside ({lo:.6g}, {hi:.6g}): "
                       "no steady flow", None, None, [], {})
    e = s["eps"]
    sched = _eps_schedule(4.0 * e)[:-1] + [4.0 * e, 2.0 * e, e]
    tail = {}

    def record(eps, prob, w):
        if eps <= 4.0 * e * (1.0 + 1e-9):
            tail[eps] = _to_si(s, prob.outputs(w, eps))

    prob, w, ok, eps_last, stages, timing = _run(s, record, sched)
    if not ok:
        return _result(s, res.FAILED, MESSAGES["newton"].format(eps=eps_last), prob, None,
                       stages, timing)
    return _result(s, res.OK, "ok", prob, [tail[k] for k in sorted(tail, reverse=True)],
                   stages, timing)


def _require_skfem():
    try:
        import skfem  # noqa: F401
    except ImportError as exc:
        raise ImportError("the PDE reference needs scikit-fem: "
                          "pip install 'granflow_fast[pde]'") from exc


def _to_si(s, out):
    """Reduced outputs (units d, sqrt(g d)) to SI."""
    d, v = s["d"], math.sqrt(s["g"] * s["d"])
    conv = {"V_max": v, "q": d * v, "h_max": d, "h_wall": d, "w_wall_surface": v,
            "surface_x": d, "surface_w": v, "profile_h": d, "profile_w": v, "wall_y": d,
            "wall_w": v, "wall_shear_over_P": 1.0, "axis_stress_ratio": 1.0, "field_x": d,
            "field_y": d, "field_w": v}
    return {k: out[k] * conv[k] for k in conv}


def _extrapolate_eps(f1, f2, f3):
    """Richardson extrapolation to ε -> 0 of values at ``4ε, 2ε, ε``, and its error bar.

    The order ``p`` is observed (``2^p = (f2 - f1)/(f3 - f2)``, taken in
    ``[EPS_ORDER_MIN, EPS_ORDER_MAX]``): ``V_max`` and ``q`` converge like ε, the depths
    defined by the stress ratio like about ε^(1/2).  The error bar is the larger of the change
    of the linear (``p = 1``) extrapolation between the pairs ``(4ε, 2ε)`` and ``(2ε, ε)`` and
    the difference between the order-``p`` and the linear extrapolation.  Where the
    differences do not shrink, no extrapolation: ``f3``, with the larger difference as bar.
    """
    e1, e2 = f2 - f1, f3 - f2
    x23, x12 = 2.0 * f3 - f2, 2.0 * f2 - f1
    if e2 == 0.0:
        return f3, abs(x23 - x12)
    if e1 * e2 <= 0.0 or abs(e2) >= abs(e1):
        return f3, max(abs(e1), abs(e2))
    p = min(max(math.log2(e1 / e2), EPS_ORDER_MIN), EPS_ORDER_MAX)
    xp = f3 + e2 / (2.0**p - 1.0)
    return xp, max(abs(x23 - x12), abs(xp - x23))


def _result(s, status, message, prob, tail, stages, timing):
    nan = math.nan
    kw = dict(status=status, message=message, theta_deg=s["theta_deg"], wall=s["wall"],
              mu_w=s["mu_w"], strong_no_slip=s["strong"], half_width=s["a"],
              diameter=s["d"], g=s["g"], depth=s["depth"], eps=s["eps"],
              mesh=(s["n_x"], s["n_y"]), n_dofs=0 if prob is None else prob.n_dofs,
              n_newton=0 if prob is None else prob.n_newton,
              n_picard=0 if prob is None else prob.n_picard,
              n_continuation=len(stages), timing=dict(timing), law=s["law"])
    if tail is None:
        return res.PDEResult(V_max=nan, q=nan, h_max=nan, h_wall=nan, w_wall_surface=nan, **kw)
    si = dict(tail[-1])
    vals, err = {}, {}
    for k in SCALARS:
        vals[k] = tuple(float(o[k]) for o in tail)
        si[k], err[k] = _extrapolate_eps(*vals[k])
    return res.PDEResult(Q=2.0 * s["a"] * si["q"], eps_values=vals, eps_error=err, **si, **kw)


# ----------------------------------------------------------------------------- convergence


def _richardson(values, ratio):
    """Error estimate of the last of three values at parameters in geometric ratio ``ratio``.

    Returns ``(extrapolated, error_bar, order)``: with ``e1 = f2 - f1``, ``e2 = f3 - f2``, the
    observed order ``p = log(e1/e2)/log(ratio)`` (taken in [0.5, 4]) and the remaining error
    of ``f3``, ``e2 / (ratio^p - 1)``.  Where the differences do not decrease (no asymptotic
    range yet), the error bar is the larger of them, with no extrapolation.
    """
    f1, f2, f3 = values
    e1, e2 = f2 - f1, f3 - f2
    if e2 == 0.0:
        return f3, abs(e1) * 0.0, math.inf
    if e1 == 0.0 or e1 * e2 < 0.0 or abs(e2) >= abs(e1):
        return f3, max(abs(e1), abs(e2)), math.nan
    p = min(max(math.log(abs(e1 / e2)) / math.log(ratio), 0.5), 4.0)
    err = e2 / (ratio**p - 1.0)
    return f3 + err, abs(err), p


def convergence_study(theta_deg, *, meshes=("coarse", "medium", "fine"), eps=1e-4, **kwargs):
    """Each output on ``len(meshes) >= 3`` meshes × the regularisations ``4ε, 2ε, ε``.

    One :func:`solve_pde` per mesh (its continuation passes through the three ε).  Per
    output: the value extrapolated to ε -> 0 on the finest mesh, with the error bar
    ``eps_error + mesh_error``: ``eps_error`` that of :func:`solve_pde` (finest mesh),
    ``mesh_error`` the Richardson estimate of the finest mesh's remaining error from the
    values of the last three meshes at the smallest ε (observed order; see
    :func:`_richardson`).

    Returns
    -------
    dict
        ``values[output]`` (shape ``(n_meshes, 3)``, SI, at ``4ε, 2ε, ε``),
        ``extrapolated[output]`` (shape ``(n_meshes,)``, ε -> 0 per mesh), ``best``, ``error``,
        ``rel_error``, ``eps_error``, ``mesh_error``, ``order_mesh``, ``meshes``, ``eps``,
        ``n_dofs``, ``timing`` (per mesh), ``results`` and ``status``.
    """
    if len(meshes) < 3:
        raise ValueError("the convergence study needs at least 3 meshes")
    sizes = [_mesh_size(m) for m in meshes]
    results = [solve_pde(theta_deg, mesh=m, eps=eps, **kwargs) for m in meshes]
    status = res.OK if all(r.success for r in results) else res.FAILED
    out = {"meshes": [f"{nx}x{ny}" for nx, ny in sizes], "eps": [4.0 * eps, 2.0 * eps, eps],
           "n_dofs": [int(r.n_dofs) for r in results], "timing": [r.timing for r in results],
           "status": status, "results": results, "values": {}, "extrapolated": {},
           "best": {}, "error": {}, "rel_error": {}, "eps_error": {}, "mesh_error": {},
           "order_mesh": {}}
    if status != res.OK:
        return out
    ratio_h = sizes[-1][0] / sizes[-2][0]
    for k in SCALARS:
        ext = np.array([getattr(r, k) for r in results])
        # the mesh error at fixed ε (the extrapolation in ε adds its own noise per mesh)
        _, e_h, p_h = _richardson(np.array([r.eps_values[k][-1] for r in results])[-3:],
                                  ratio_h)
        best = float(ext[-1])
        e_eps = results[-1].eps_error[k]
        out["values"][k] = np.array([r.eps_values[k] for r in results])
        out["extrapolated"][k] = ext
        out["best"][k] = best
        out["eps_error"][k], out["mesh_error"][k], out["order_mesh"][k] = e_eps, e_h, p_h
        out["error"][k] = e_eps + e_h
        out["rel_error"][k] = (e_eps + e_h) / abs(best) if best else math.inf
    return out
