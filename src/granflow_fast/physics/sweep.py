"""Compiled sweep over (θ, μs, μ2, I0, wall, μ_w) points: the solve_channel scalars per point.

Each point is independent (its own workspaces, no shared state), so the numbers do not
depend on the thread count, the chunking or the order in which the threads take the
points.  Threads take the next point from a shared atomic counter (a rough-wall point
near tan θ -> μ2 costs many times one in the middle of the range).

The SI conversion repeats, operation for operation, the one in
:func:`granflow_fast.api.solve_channel` and ``api._solve_rough`` (same formulas, same
evaluation order, same libm calls), so that a sweep row equals the scalars of
``solve_channel(..., profiles=False)`` bit for bit; ``tests/test_sweep.py`` checks it.

Status codes (``STATUS``) and the kernel codes behind "failed" (``KERNEL_MESSAGES``) are
tables in :mod:`granflow_fast.sweep`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types

from ..rheology import builtin_mu_surface
from . import characteristics as ch
from . import matching as mz
from ._native import CALLEE_RAISED, NativeFunction, fetch_add
from .scalars import noslip_scalars, rough_scalars

# Status of a point (the public table is granflow_fast.sweep.STATUS)
ST_OK = 0
ST_NO_STEADY_FLOW = 1
ST_FAILED = 2
ST_INVALID = 3
#: kernel code of the no-slip invariant "arc length >= chord" (api.solve_channel)
INVARIANT_VIOLATED = -30

#: Float columns written by the kernel, in this order.
FLOAT_COLUMNS = ("tan_theta", "H_star", "psi_star", "B_max_at_H_star", "h_bagnold",
                 "h_bagnold_over_a", "L_theta", "surface_slope", "v_max", "q", "q_paper",
                 "h_max", "h_max_over_a", "w_wall_surface", "Lambda_mu_s", "Q", "h_wall")
#: Integer columns written by the kernel, in this order.
INT_COLUMNS = ("status", "kernel_status", "nfev", "n_outer_steps", "n_shootings", "n_traces")
NF = len(FLOAT_COLUMNS)
NI = len(INT_COLUMNS)
(F_TAN, F_H, F_PSI, F_BM, F_HB, F_HBA, F_L, F_SLOPE, F_VMAX, F_Q, F_QP, F_HMAX, F_HMAXA,
 F_WW, F_LAM, F_QTOT, F_HWALL) = range(NF)
#: Wall codes of the ``wall`` input column.
W_ROUGH = 0
W_NOSLIP = 1
W_COULOMB = 2
I_STATUS, I_KSTATUS, I_NFEV, I_NOUTER, I_NSHOOT, I_NTRACE = range(NI)

_arr = types.float64[::1]
#: builtin_solve_noslip(tan θ, p, rtol) -> (status, H*, B_max, ξ_s, ℓ, area, nfev)
SOLVE_NOSLIP = NativeFunction(
    ch.builtin_solve_noslip, (types.float64, _arr, types.float64),
    types.Tuple((types.int64,) + (types.float64,) * 5 + (types.int64,)))
#: builtin_solve_rough(tan θ, p, rtol, rtol_in, dense, cfg) -> (status, scalars, counters,
#: steps, profile)
_iarr = types.int64[::1]
SOLVE_ROUGH = NativeFunction(
    mz.builtin_solve_rough,
    (types.float64, _arr, types.float64, types.float64, types.boolean, _arr),
    types.Tuple((types.int64, _arr, _iarr, _iarr, types.float64[:, ::1])))
_call_noslip = SOLVE_NOSLIP.call
_call_rough = SOLVE_ROUGH.call


@njit(cache=True, error_model="numpy")
def lambda_eq14(R):
    """Eq. 14, as :func:`granflow_fast.api.lambda_eq14` (NaN for R <= 1)."""
    if not R > 1.0:
        return math.nan
    k = math.sqrt((R - 1.0) * (R + 1.0))
    return (1.0 + R) / (1.0 + math.acos(-1.0 / R) / k)


@njit(cache=True, error_model="numpy")
def solve_point(addr_noslip, addr_rough, theta_deg, mu_s, mu_2, I0, wall, mu_w, a, d, g,
                rtol, cfg, fo, io):
    """One point: writes the row ``fo`` (NF floats) and ``io`` (NI ints).

    ``wall`` is a wall code (``W_ROUGH``, ``W_NOSLIP``, ``W_COULOMB`` with friction
    ``mu_w``).  ``rtol`` is the tolerance of the point's wall type (the rough-wall march's
    tolerance, whose traces run at ``matching.INNER_RTOL_FACTOR`` times it, or the no-slip
    one), and ``cfg`` the rough-wall settings (``matching.DEFAULT_CFG``), as
    ``solve_channel`` uses them.
    """
    rough = wall != W_NOSLIP
    nan = math.nan
    for k in range(NF):
        fo[k] = nan
    for k in range(NI):
        io[k] = 0
    tan_theta = math.tan(math.radians(theta_deg))
    fo[F_TAN] = tan_theta
    if not mu_2 > mu_s:
        io[I_STATUS] = ST_INVALID
        return
    if not mu_s < tan_theta < mu_2:
        io[I_STATUS] = ST_NO_STEADY_FLOW
        io[I_KSTATUS] = ch.NO_STEADY_FLOW
        return
    if wall == W_COULOMB and mu_w == 0.0:
        # a frictionless wall holds no shear: no finite depth (as api.solve_channel)
        io[I_STATUS] = ST_NO_STEADY_FLOW
        io[I_KSTATUS] = mz.NO_FINITE_DEPTH
        return
    p = np.empty(4)
    p[0] = 0.0  # KIND_JOP
    p[1] = mu_s
    p[2] = mu_2
    p[3] = I0
    rtol_ns = rtol * 1e-2 if rough else rtol
    st, H, Bm, xi_s, ell, area, nfev = _call_noslip(addr_noslip, (tan_theta, p, rtol_ns))
    io[I_NFEV] = nfev
    if st != ch.OK:  # no partial numbers: the float columns stay NaN
        io[I_STATUS] = ST_NO_STEADY_FLOW if st == ch.NO_STEADY_FLOW else ST_FAILED
        io[I_KSTATUS] = st
        return
    chord = math.hypot(xi_s, 1.0)
    if not ell >= chord * (1.0 - 1e3 * rtol_ns):
        io[I_STATUS] = ST_FAILED
        io[I_KSTATUS] = INVARIANT_VIOLATED
        return
    h_b, hb_over_a, L_theta, v_max, q, q_paper = noslip_scalars(
        theta_deg, H, xi_s, ell, area, I0, a, d, g)
    mu0 = builtin_mu_surface(p)
    if math.isfinite(mu0):
        slope = -math.sqrt((mu0 / tan_theta) ** 2 - 1.0)
    else:
        slope = -math.inf
    fo[F_H] = H
    fo[F_PSI] = -0.5 * math.log(H)
    fo[F_BM] = Bm
    fo[F_HB] = h_b
    fo[F_HBA] = hb_over_a
    fo[F_L] = L_theta
    fo[F_SLOPE] = slope
    fo[F_QP] = q_paper
    if not rough:
        fo[F_VMAX] = v_max
        fo[F_Q] = q
        fo[F_QTOT] = 2.0 * a * q
        fo[F_HWALL] = 0.0
        io[I_STATUS] = ST_OK
        return
    if wall == W_COULOMB:
        cfg = cfg.copy()
        cfg[mz.G_MU_W] = mu_w
    st, sc, cn, steps, prof = _call_rough(
        addr_rough, (tan_theta, p, rtol, rtol * mz.INNER_RTOL_FACTOR, False, cfg))
    if st != CALLEE_RAISED:  # (if the callee raised, its arrays are empty: see _native)
        io[I_NOUTER] = steps[mz.K_STEPS_A] + steps[mz.K_STEPS_B]
        io[I_NFEV] = cn[mz.C_NFEV]
        io[I_NSHOOT] = cn[mz.C_SHOOT]
        io[I_NTRACE] = cn[mz.C_TRACE]
    if st != ch.OK:
        # no partial numbers: the Bagnold columns go back to NaN (as api.solve_channel)
        for k in range(1, NF):
            fo[k] = nan
        io[I_STATUS] = ST_FAILED
        io[I_KSTATUS] = st
        return
    v0 = sc[mz.S_VSTAR]
    z_B = sc[mz.S_ZB]
    a_B = sc[mz.S_AB]
    z_max = sc[mz.S_ZMAX]
    W_max = sc[mz.S_WMAX]
    Q_max = sc[mz.S_QMAX]
    h_b, h_max, w_wall, v_max, q = rough_scalars(theta_deg, v0, z_B, a_B, z_max, W_max,
                                                 Q_max, I0, a, d, g)
    fo[F_VMAX] = v_max
    fo[F_Q] = q
    fo[F_HMAX] = h_max
    fo[F_HMAXA] = h_max / a
    fo[F_WW] = w_wall
    fo[F_QTOT] = 2.0 * a * q
    fo[F_HWALL] = a * math.exp(z_max) * sc[mz.S_ETA_END]
    R = tan_theta / mu_s if mu_s > 0 else math.inf
    fo[F_LAM] = lambda_eq14(R)
    io[I_STATUS] = ST_OK


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def solve_points(addr_noslip, addr_rough, theta_deg, mu_s, mu_2, I0, wall, mu_w, a, d, g,
                 rtol_rough, rtol_noslip, cfg, fout, iout, nt):
    """Solve every point ``k`` of the 1-D input arrays into rows ``fout[k]``, ``iout[k]``.

    ``wall[k]`` is a wall code (``W_ROUGH``, ``W_NOSLIP``, ``W_COULOMB``), ``mu_w[k]`` the
    Coulomb wall's friction (ignored for the others).  ``nt`` worker lanes (the thread count:
    ``numba.get_num_threads()`` inside the kernel would embed an address and defeat the
    cache) share a work counter.
    """
    n = theta_deg.shape[0]
    counter = np.zeros(1, dtype=np.int64)
    for lane in prange(nt):
        while True:
            k = fetch_add(counter, 0, 1)
            if k >= n:
                break
            w = wall[k]
            solve_point(addr_noslip, addr_rough, theta_deg[k], mu_s[k], mu_2[k], I0[k], w,
                        mu_w[k], a, d, g, rtol_noslip if w == W_NOSLIP else rtol_rough, cfg,
                        fout[k], iout[k])
