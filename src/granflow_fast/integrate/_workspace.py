"""The integrator's workspace: every array a solve needs, allocated once.

A :data:`Workspace` is allocated by ``Solver.workspace(n, n_events,
ev_capacity)`` (nineteen arrays in a namedtuple) or laid over two flat
buffers by :func:`flat_views` (one float64 and one int64 array, which cost far
less to pass from Python: numba unboxes each argument array on every call,
~0.1 us each, ~2.5 us for the namedtuple, measured).  The kernels only read
and write it; nothing is allocated per step.

The driver works on :func:`borrowed` views of it (see ``_borrow.py``).
"""

from collections import namedtuple

import numpy as np
from numba import njit

from .._numerics.loops import scalar_loop
from ._borrow import borrow

from ._tolerance import tol_fits
from .tableau import N_STAGES

#: Rows of ``Workspace.K``: the six stages and the derivative at the new
#: point (first same as last).
N_STAGES_FSAL = N_STAGES + 1

# Slots of ws.info_f and ws.info_i.
INFO_T = 0          # info_f: final t
INFO_H_NEXT = 1     # info_f: |h| proposed for a next step
INFO_H_LAST = 2     # info_f: signed h of the last accepted step
INFO_T_OLD = 3      # info_f: t at the start of the last accepted step
INFO_STATUS = 0     # info_i: status code
INFO_NFEV = 1       # info_i: number of fun evaluations
INFO_NSTEPS = 2     # info_i: number of accepted steps
INFO_NREJECT = 3    # info_i: number of rejected trial steps
INFO_EVENT = 4      # info_i: index of the terminal event that stopped, or -1
N_INFO_F = 4
N_INFO_I = 5

Workspace = namedtuple("Workspace", [
    "K",         # (7, n) stages; row 0 is f(t, y), row 6 f(t + h, y_new)
    "y",         # (n,) current state; the final state on return
    "y_new",     # (n,) trial state
    "scratch",   # (n,) argument of the stage evaluations
    "y_dense",   # (n,) dense-output evaluations for the events
    "Q",         # (n, 4) dense-output coefficients of the last step
    "g_left",    # (n_events,) event values, left end of a sub-interval
    "g_right",   # (n_events,) event values, right end
    "cand_t",    # (n_events,) roots found in one sub-interval, time-ordered
    "cand_e",    # (n_events,) int64, the events they belong to
    "ev_count",  # (n_events,) int64 occurrences of each event
    "t_ev",      # (n_events, ev_capacity) times of the occurrences
    "y_ev",      # (n_events, ev_capacity, n) states at those times
    "info_f",    # (4,) float64 scalar outputs, see INFO_*
    "info_i",    # (5,) int64 scalar outputs, see INFO_*
])


@njit(cache=True)
def copy_state(src, dst):
    """``dst[:] = src`` for arrays of shape (n,), as a scalar loop (slice
    assignment would pull numba's error formatting into the kernels)."""
    for i in range(src.shape[0]):
        scalar_loop()
        dst[i] = src[i]


@njit(inline="always")
def borrowed(ws):
    """The :data:`Workspace` ``ws`` as borrowed views (see :func:`borrow`)."""
    return Workspace(borrow(ws.K), borrow(ws.y), borrow(ws.y_new),
                     borrow(ws.scratch), borrow(ws.y_dense), borrow(ws.Q),
                     borrow(ws.g_left), borrow(ws.g_right), borrow(ws.cand_t),
                     borrow(ws.cand_e), borrow(ws.ev_count), borrow(ws.t_ev),
                     borrow(ws.y_ev), borrow(ws.info_f), borrow(ws.info_i))


@njit(cache=True)
def allocate(n, n_events, ev_capacity):
    """A zero-filled :data:`Workspace` (event records NaN)."""
    return Workspace(
        np.zeros((N_STAGES_FSAL, n)),
        np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros((n, 4)),
        np.zeros(n_events), np.zeros(n_events), np.zeros(n_events),
        np.zeros(n_events, dtype=np.int64),
        np.zeros(n_events, dtype=np.int64),
        np.full((n_events, ev_capacity), np.nan),
        np.full((n_events, ev_capacity, n), np.nan),
        np.zeros(N_INFO_F), np.zeros(N_INFO_I, dtype=np.int64),
    )


@njit(cache=True)
def flat_sizes(n, n_events, ev_capacity):
    """Lengths ``(n_float, n_int)`` of the two buffers of a flat workspace.

    See :func:`flat_views`.
    """
    n_float = ((N_STAGES_FSAL + 4 + 2 + 4) * n + 4 * n_events
               + n_events * ev_capacity * (n + 1) + N_INFO_F)
    n_int = 3 * n_events + N_INFO_I
    return n_float, n_int


@njit(cache=True)
def flat_views(fbuf, ibuf, n, n_events, ev_capacity):
    """A :data:`Workspace` and the solve's settings as views of two buffers.

    Parameters
    ----------
    fbuf : ndarray, shape (n_float,), float64
    ibuf : ndarray, shape (n_int,), int64
        Of the lengths :func:`flat_sizes` gives.
    n, n_events, ev_capacity : int

    Returns
    -------
    ws : Workspace
    rtol, atol : ndarray, shape (n,)
    direction : ndarray, shape (n_events,)
    terminal : ndarray, shape (n_events,), int64
        Views of ``fbuf`` and ``ibuf``, in the argument layout of
        ``integrate``.
    """
    n_float, n_int = flat_sizes(n, n_events, ev_capacity)
    if fbuf.shape[0] != n_float or ibuf.shape[0] != n_int:
        raise ValueError("flat workspace buffers have the wrong length")
    o = 0
    K = fbuf[o:o + N_STAGES_FSAL * n].reshape((N_STAGES_FSAL, n))
    o += N_STAGES_FSAL * n
    y = fbuf[o:o + n]
    y_new = fbuf[o + n:o + 2 * n]
    scratch = fbuf[o + 2 * n:o + 3 * n]
    y_dense = fbuf[o + 3 * n:o + 4 * n]
    rtol = fbuf[o + 4 * n:o + 5 * n]
    atol = fbuf[o + 5 * n:o + 6 * n]
    o += 6 * n
    Q = fbuf[o:o + 4 * n].reshape((n, 4))
    o += 4 * n
    ne = n_events
    g_left = fbuf[o:o + ne]
    g_right = fbuf[o + ne:o + 2 * ne]
    cand_t = fbuf[o + 2 * ne:o + 3 * ne]
    direction = fbuf[o + 3 * ne:o + 4 * ne]
    o += 4 * ne
    t_ev = fbuf[o:o + ne * ev_capacity].reshape((ne, ev_capacity))
    o += ne * ev_capacity
    y_ev = fbuf[o:o + ne * ev_capacity * n].reshape((ne, ev_capacity, n))
    o += ne * ev_capacity * n
    info_f = fbuf[o:o + N_INFO_F]
    cand_e = ibuf[0:ne]
    ev_count = ibuf[ne:2 * ne]
    terminal = ibuf[2 * ne:3 * ne]
    info_i = ibuf[3 * ne:3 * ne + N_INFO_I]
    ws = Workspace(K, y, y_new, scratch, y_dense, Q, g_left, g_right, cand_t,
                   cand_e, ev_count, t_ev, y_ev, info_f, info_i)
    return ws, rtol, atol, direction, terminal


@njit(cache=True)
def check_inputs(y0, rtol, atol, direction, terminal, n_sub, n_events, ws):
    """Raise ValueError unless the shapes the kernels rely on agree (numba
    does no bounds checking)."""
    n = y0.shape[0]
    if n < 1:
        raise ValueError("y0 must have at least one component")
    if (ws.K.shape[1] != n or ws.y.shape[0] != n or ws.Q.shape[0] != n
            or ws.y_ev.shape[2] != n):
        raise ValueError("workspace was allocated for another len(y0)")
    if atol.shape[0] != n:
        raise ValueError("atol must have shape (n,)")
    if not tol_fits(rtol, n):
        raise ValueError("rtol must be a float or have shape (n,)")
    if ws.ev_count.shape[0] != n_events or ws.t_ev.shape[0] != n_events:
        raise ValueError("workspace was allocated for another number of "
                         "events")
    if direction.shape[0] != n_events or terminal.shape[0] != n_events:
        raise ValueError("direction and terminal must have shape "
                         "(n_events,)")
    if n_sub < 1:
        raise ValueError("n_sub must be >= 1")


@njit(cache=True)
def finish(ws, status, t, nfev, n_steps, n_rejected, h_abs, event):
    """Write the scalar outputs into ``ws.info_f`` and ``ws.info_i``."""
    # (Arrays of the namedtuple are bound to a name before they are written:
    # numba 0.68 can drop a store written as ws.field[i] = value, measured;
    # numba issue 7135 is the same in parallel code.)
    info_f = ws.info_f
    info_i = ws.info_i
    info_f[INFO_T] = t
    info_f[INFO_H_NEXT] = h_abs
    info_i[INFO_STATUS] = status
    info_i[INFO_NFEV] = nfev
    info_i[INFO_NSTEPS] = n_steps
    info_i[INFO_NREJECT] = n_rejected
    info_i[INFO_EVENT] = event
