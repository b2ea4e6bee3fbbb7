"""Compiled phase maps: the (θ, ψ) map of Eq. 30 with one trace per pixel, and the
(ln h/a, ψ) direction field of the matching ODE (Sect. 4.2.2) with one shooting per pixel.

Every pixel is independent (own workspaces), so the maps do not depend on the thread
count; threads take the next row from a shared atomic counter.

Pixel codes of the (θ, ψ) map (``PIXEL`` in :mod:`granflow_fast.phasemap`):

* ``REACHED`` (0): ``B* < B_max``; the B* line was traced and reached the surface at
  ``ξ_s = X_s/H``;
* ``NO_SOLUTION`` (1): ``B* >= B_max`` (corrected Eqs. 25, 28): the line bends down,
  no characteristic from this depth reaches the surface; not traced, ``ξ_s`` NaN;
* ``TRACE_FAILED`` (2): the trace failed (step limit); ``ξ_s`` NaN;
* ``TANGENT`` (3): the trace ended tangent to a vertical instead of at the surface
  (should not happen for a B* line, whose first integral vanishes at the surface);
* ``NOT_FINITE`` (4): B* or B_max is not finite at this (θ, ψ);
* ``NOT_TRACED`` (5): the map was asked for without traces.

Pixel codes of the matching field (``FIELD`` in :mod:`granflow_fast.phasemap`):
``FIELD_OK`` (0), ``FIELD_NO_TANGENCY`` (1): no iso-line from this depth is tangent to
the wall, ``FIELD_SHOOT_FAILED`` (2): the shooting did not converge (dψ/d ln h and δ are
NaN for both).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types

from . import characteristics as ch
from . import matching as mz
from ._native import NativeFunction, fetch_add

REACHED = 0
NO_SOLUTION = 1
TRACE_FAILED = 2
TANGENT = 3
NOT_FINITE = 4
NOT_TRACED = 5

FIELD_OK = 0
FIELD_NO_TANGENCY = 1
FIELD_SHOOT_FAILED = 2

_arr = types.float64[::1]
#: builtin_trace_line(tan θ, B, H, c0, p, rtol, eta_switch) -> (status, kind, ξ, η, ℓ, area, nfev)
TRACE_LINE = NativeFunction(
    ch.builtin_trace_line, (types.float64,) * 4 + (_arr, types.float64, types.float64),
    types.Tuple((types.int64, types.int64) + (types.float64,) * 4 + (types.int64,)))
#: builtin_H_star(tan θ, p) -> (H*, status)
H_STAR = NativeFunction(ch.builtin_H_star, (types.float64, _arr),
                        types.Tuple((types.float64, types.int64)))
#: builtin_shoot_many(tan θ, p, rtol, μ_w, vs, zs, delta_out, eta_out, status_out) -> None
SHOOT_MANY = NativeFunction(mz.builtin_shoot_many,
                            (types.float64, _arr, types.float64, types.float64, _arr, _arr,
                             _arr, _arr, types.int64[::1]),
                            types.none)
_call_trace = TRACE_LINE.call
_call_H_star = H_STAR.call
_call_shoot_many = SHOOT_MANY.call
_B_star = ch.builtin_B_star
_B_max = ch.builtin_B_max
_beta_star = ch.builtin_beta_star


@njit(cache=True, error_model="numpy")
def theta_psi_row(addr_trace, addr_H_star, tan_theta, psi, p, rtol, trace, dpsi, B_star,
                  B_max, xi_s, code, nfev):
    """One row (fixed θ) of the (θ, ψ) map; returns ψ*(θ) = -ln(H*)/2 (Eq. 30)."""
    for j in range(psi.shape[0]):
        H = math.exp(-2.0 * psi[j])
        bs = _B_star(H, tan_theta, p)
        bm = _B_max(H, tan_theta, p)
        B_star[j] = bs
        B_max[j] = bm
        dpsi[j] = bs - 0.5
        xi_s[j] = math.nan
        nfev[j] = 0
        if not (math.isfinite(bs) and math.isfinite(bm)):
            code[j] = NOT_FINITE
        elif not bs < bm:
            code[j] = NO_SOLUTION
        elif not trace:
            code[j] = NOT_TRACED
        else:
            # B = B*(H): F(0) = 0, so c0 = 0 exactly (Eq. 26)
            st, kind, xi, eta, ell, area, nf = _call_trace(
                addr_trace, (tan_theta, bs, H, 0.0, p, rtol, ch.ETA_SWITCH))
            nfev[j] = nf
            if st == ch.OK and kind == ch.REACHED_SURFACE:
                xi_s[j] = xi
                code[j] = REACHED
            elif st == ch.OK:
                code[j] = TANGENT
            elif st == ch.DOES_NOT_RISE:
                code[j] = NO_SOLUTION
            else:
                code[j] = TRACE_FAILED
    H_s, st = _call_H_star(addr_H_star, (tan_theta, p))
    return -0.5 * math.log(H_s) if st == ch.OK else math.nan


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def theta_psi_map(addr_trace, addr_H_star, tan_theta, psi, p, rtol, trace, dpsi, B_star,
                  B_max, xi_s, code, nfev, psi_star, nt):
    """The (θ, ψ) map: row ``i`` is ``tan_theta[i]``, column ``j`` is ``psi[j]``.

    Outputs (Python-allocated, shape (n_theta, n_psi)): ``dpsi`` = B* - 1/2 (Eq. 30),
    ``B_star``, ``B_max``, ``xi_s`` (where the B* line reaches the surface, X_s/H),
    ``code`` (pixel codes), ``nfev``; and ``psi_star`` (n_theta,).  ``nt`` lanes.
    """
    n = tan_theta.shape[0]
    counter = np.zeros(1, dtype=np.int64)
    for lane in prange(nt):
        while True:
            i = fetch_add(counter, 0, 1)
            if i >= n:
                break
            psi_star[i] = theta_psi_row(addr_trace, addr_H_star, tan_theta[i], psi, p, rtol,
                                        trace, dpsi[i], B_star[i], B_max[i], xi_s[i], code[i],
                                        nfev[i])


@njit(cache=True, error_model="numpy")
def matching_pixel(addr_shoot, tan_theta, p, rtol, mu_w, v, z, vs, zs, ds, es, ss):
    """dψ/d ln h = β/v - 1/2 of the matching ODE at (z = ln h/a, v = e^ψ), δ, and the code.

    One independent shooting (no previous root) for the wall of friction ``mu_w`` (inf:
    the rough wall's tangency).  The code is
    ``FIELD_OK``, ``FIELD_NO_TANGENCY`` (no iso-line from this depth is tangent to the
    wall at x = a) or ``FIELD_SHOOT_FAILED``; dψ/d ln h and δ are NaN unless ``FIELD_OK``.
    """
    vs[0] = v
    zs[0] = z
    ds[0] = math.nan
    ss[0] = mz.SHOOT_FAILED
    _call_shoot_many(addr_shoot, (tan_theta, p, rtol, mu_w, vs, zs, ds, es, ss))
    if ss[0] == mz.NO_TANGENCY:
        return math.nan, math.nan, FIELD_NO_TANGENCY
    delta = ds[0]
    dpsi = (_beta_star(v, tan_theta, p) - delta) / v - 0.5
    if ss[0] != ch.OK or not math.isfinite(dpsi):
        return math.nan, math.nan, FIELD_SHOOT_FAILED
    return dpsi, delta, FIELD_OK


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def matching_field(addr_shoot, tan_theta, p, rtol, mu_w, z, psi, dpsi, delta, code, nt):
    """Direction field of ``dψ/d ln h = β(ψ, h)/v - 1/2`` on rows ``z[i]`` × columns ``psi[j]``,
    with the pixel codes of :func:`matching_pixel`."""
    n = z.shape[0]
    counter = np.zeros(1, dtype=np.int64)
    for lane in prange(nt):
        vs = np.empty(1)
        zs = np.empty(1)
        ds = np.empty(1)
        es = np.empty(1)
        ss = np.empty(1, dtype=np.int64)
        while True:
            i = fetch_add(counter, 0, 1)
            if i >= n:
                break
            for j in range(psi.shape[0]):
                dpsi[i, j], delta[i, j], code[i, j] = matching_pixel(
                    addr_shoot, tan_theta, p, rtol, mu_w, math.exp(psi[j]), z[i], vs, zs, ds,
                    es, ss)
