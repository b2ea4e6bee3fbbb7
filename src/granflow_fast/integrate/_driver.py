"""The driver: the loop of accepted steps, events and the trajectory.

:func:`build_kernels` turns a right-hand side and event evaluators into the
kernels of a :data:`Solver`; :func:`granflow_fast.integrate.make_solver`
(one ``fun``, compiled into the kernels) and
:mod:`granflow_fast.integrate._generic` (any ``fun``, called through a
first-class function) both build theirs here.  The parts live in their own
files: the step in ``_step.py``, its control in ``_control.py``, the dense
output in ``_dense.py``, the events in ``_events.py``, the workspace in
``_workspace.py``.  They are inlined into :func:`run` at the numba-IR level
(``inline="always"``), so that the compiled loop is one function, and they
take borrowed views of the workspace (``_borrow.py``), which have no
reference counts to change at every call.

Compile-time notes (numba 0.68, measured): each jitted function
re-optimises, when it is finalised, all the code it links in, so a deep
call tree is compiled several times over; the small closures are inlined at
the IR level, and slice assignment (``a[:] = b``, which pulls in numba's
string formatting for its error message) is avoided.
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .._numerics.loops import scalar_loop
from . import _workspace as W
from ._borrow import borrow
from ._control import advance, initial_step_first, initial_step_second
from ._dense import dense_coefficients, dense_eval, truncate_segment
from ._events import make_event_kernels
from ._tolerance import borrow_tol
from ._status import (EVENT_OVERFLOW, MAX_STEPS_REACHED, NON_FINITE,
                      SUCCESS, TERMINATED)

# First allocation of the trajectory in integrate_dense, in steps; it grows by
# doubling.
DENSE_INITIAL_CAPACITY = 64

Solver = namedtuple("Solver", ["workspace", "integrate", "integrate_dense",
                               "dense_eval", "integrate_flat"])


@njit(cache=True)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _grow(ts, ys, Qs, store_q):
    # Doubling keeps the copying amortised O(1) per step.  Qs (m, n, 4) is
    # grown only if store_q (else it is a placeholder, returned as is).
    cap = 2 * (ts.shape[0] - 1)
    n = ys.shape[1]
    ts2 = np.empty(cap + 1)
    ys2 = np.empty((cap + 1, n))
    for i in range(ts.shape[0]):
        ts2[i] = ts[i]
        for j in range(n):
            ys2[i, j] = ys[i, j]
    if not store_q:
        return ts2, ys2, Qs
    Qs2 = np.empty((cap, n, 4))
    for i in range(Qs.shape[0]):
        for j in range(n):
            for k in range(4):
                Qs2[i, j, k] = Qs[i, j, k]
    return ts2, ys2, Qs2


@njit(inline="always")
def _put(ts, ys, Qs, m, t_new, y_new, Q, store_q):
    # Store the point m + 1, (t_new, y_new), and, if store_q, the segment Q
    # that ends there (borrowed views of the trajectory with room for it).
    ts[m + 1] = t_new
    for i in range(y_new.shape[0]):
        ys[m + 1, i] = y_new[i]
    if store_q:
        for i in range(y_new.shape[0]):
            for k in range(4):
                Qs[m, i, k] = Q[i, k]


@njit(cache=True)
def _pack(t0, t_bound, status, t_final, ts, ys, Qs, m, dense, y_final,
          ev_count, t_ev, y_ev, event):
    # integrate_flat's output: one new array holding, in this order, t (m+1),
    # y (m+1, n) row by row, the event records of all events one event after
    # the other, times (total,) then states (total, n), and, if dense, the
    # dense-output coefficients (m, n, 4).  Also checks what the driver
    # promises (t0 first, t_final last, t strictly monotone, the last state
    # is y_final, t_final is t_bound on SUCCESS and the last record of the
    # stopping event on TERMINATED).  Returns (ok, total, out).
    n = ys.shape[1]
    m1 = m + 1
    n_events, capacity = t_ev.shape
    total = 0
    for e in range(n_events):
        total += min(ev_count[e], capacity)
    size = m1 * (n + 1) + total * (n + 1)
    if dense:
        size += 4 * m * n
    out = np.empty(size)
    sgn = 1.0 if t_bound > t0 else -1.0
    ok = ts[0] == t0 and ts[m] == t_final
    for i in range(m1):
        out[i] = ts[i]
        if i < m and not sgn * (ts[i + 1] - ts[i]) > 0.0:
            ok = False
    o = m1
    for i in range(m1):
        for j in range(n):
            out[o] = ys[i, j]
            o += 1
    for j in range(n):
        if not ys[m, j] == y_final[j]:   # NaN fails
            ok = False
    o_y = o + total
    for e in range(n_events):
        for i in range(min(ev_count[e], capacity)):
            out[o] = t_ev[e, i]
            o += 1
            for j in range(n):
                out[o_y] = y_ev[e, i, j]
                o_y += 1
    if dense:
        for i in range(m):
            for j in range(n):
                for k in range(4):
                    out[o_y] = Qs[i, j, k]
                    o_y += 1
    if status == SUCCESS:
        ok = ok and t_final == t_bound
    elif status == TERMINATED:
        e = event
        ok = ok and 0 <= e < n_events
        if ok:
            count = min(ev_count[e], capacity)
            ok = count > 0 and t_ev[e, count - 1] == t_final
    return ok, total, out


def build_kernels(rhs, eval_all, eval_one, count_events):
    """The kernels of a :data:`Solver` around one right-hand side.

    Parameters
    ----------
    rhs : njit function ``rhs(t, y, out, args)``
        Writes dy/dt into ``out``.
    eval_all, eval_one, count_events : njit functions
        The event evaluators, see
        :func:`granflow_fast.integrate._events.make_event_kernels`.

    Returns
    -------
    Solver
        The kernels documented in :func:`granflow_fast.integrate.make_solver`.
    """
    _, _, sample_step = make_event_kernels(eval_all, eval_one, count_events)

    @njit
    def workspace(n, n_events, ev_capacity):
        if n < 1 or ev_capacity < 0:
            raise ValueError("need n >= 1 and ev_capacity >= 0")
        # int(): an integer constant at the call site would be typed Literal[int] and
        # give one compiled allocate per value (bench/bench_compile.py)
        return W.allocate(int(n), int(n_events), int(ev_capacity))

    @njit(inline="always")
    def start(t0, t_bound, y0, args, rtol, atol, first_step, max_step, ws):
        # Set-up: ws.y = y0, ws.K[0] = f(t0, y0), the initial |h| and the
        # initial event values.  Returns (code, h_abs, nfev), code 0 to go on.
        y = ws.y
        f = ws.K[0]
        W.copy_state(y0, y)
        counts = ws.ev_count   # bound first: see _workspace.finish
        for k in range(counts.shape[0]):
            counts[k] = 0
        if t0 == t_bound:
            return SUCCESS, 0.0, 0
        rhs(t0, y, f, args)
        nfev = 1
        if not (_all_finite(y) and _all_finite(f)):
            return NON_FINITE, 0.0, nfev
        if first_step > 0:
            h_abs = first_step
        else:
            sgn = 1.0 if t_bound > t0 else -1.0
            interval_length = abs(t_bound - t0)
            h0, d1 = initial_step_first(y, f, rtol, atol, interval_length)
            ys = ws.scratch
            f1 = ws.K[1]
            dt = h0 * sgn
            for i in range(y.shape[0]):
                scalar_loop()
                ys[i] = y[i] + dt * f[i]
            rhs(t0 + dt, ys, f1, args)
            nfev += 1
            h_abs = initial_step_second(y, f, f1, rtol, atol, h0, d1,
                                        interval_length, max_step)
        if count_events(args) > 0:
            eval_all(t0, y, args, ws.g_left, 0)
        return 0, h_abs, nfev

    @njit(inline="always")
    def run(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, ws, traj, store,
            store_q):
        # The loop of accepted steps of integrate, integrate_dense and
        # integrate_flat.  traj = (ts, ys, Qs, m) is the trajectory, grown by
        # doubling and extended after each step if store (integrate passes
        # placeholders and store False); Qs is written only if store_q.
        # Returns (status, t, nfev, n_steps, traj).
        W.check_inputs(y0, rtol, atol, direction, terminal, int(n_sub),
                       int(count_events(args)), ws)
        # Views without reference counts (see _borrow.py): the helpers below
        # take them as arguments at no cost.
        ws = W.borrowed(ws)
        rtol = borrow_tol(rtol)
        atol = borrow(atol)
        direction = borrow(direction)
        terminal = borrow(terminal)
        K = ws.K
        k0, k1, k2, k3, k4, k5, k6 = K[0], K[1], K[2], K[3], K[4], K[5], K[6]
        y = ws.y
        y_new = ws.y_new
        ys = ws.scratch
        yd = ws.y_dense
        Q = ws.Q
        info_f = ws.info_f
        # The trajectory: owned arrays (replaced when they grow) and borrowed
        # views of them for the writes of every step.
        ts, ys_out, Qs, m = traj
        b_ts, b_ys, b_Qs = borrow(ts), borrow(ys_out), borrow(Qs)
        t = float(t0)
        info_f[W.INFO_H_LAST] = 0.0
        info_f[W.INFO_T_OLD] = t
        code, h_abs, nfev = start(t, t_bound, y0, args, rtol, atol,
                                  first_step, max_step, ws)
        if code != 0 or t == t_bound:
            W.finish(ws, code, t, nfev, 0, 0, h_abs, -1)
            return code, t, nfev, 0, (ts, ys_out, Qs, m)
        sgn = 1.0 if t_bound > t else -1.0
        n_steps = 0
        n_rejected = 0
        event = -1
        overflow = False
        status = SUCCESS
        while True:
            if n_steps >= max_steps:
                status = MAX_STEPS_REACHED
                break
            code, t_new, h, h_abs, n_trials, n_rej = advance(
                rhs, t, t_bound, sgn, h_abs, max_step, y, args, rtol, atol,
                k0, k1, k2, k3, k4, k5, k6, ys, y_new)
            nfev += 6 * n_trials
            n_rejected += n_rej
            if code != 0:
                status = code
                break
            n_steps += 1
            info_f[W.INFO_H_LAST] = h
            info_f[W.INFO_T_OLD] = t
            stopped, t_stop, event, ovf, have_q = sample_step(
                t, t_new, h, y, y_new, K, Q, args, direction, terminal,
                n_sub, ws)
            overflow = overflow or ovf
            if store:
                if m == b_ts.shape[0] - 1:
                    ts, ys_out, Qs = _grow(ts, ys_out, Qs, store_q)
                    b_ts, b_ys, b_Qs = borrow(ts), borrow(ys_out), borrow(Qs)
                if store_q and not have_q:
                    dense_coefficients(K, Q)
                if stopped:
                    if store_q:
                        truncate_segment(t, h, t_stop, Q, Q)
                    _put(b_ts, b_ys, b_Qs, m, t_stop, yd, Q, store_q)
                else:
                    _put(b_ts, b_ys, b_Qs, m, t_new, y_new, Q, store_q)
                m += 1
            if stopped:
                W.copy_state(yd, y)
                t = t_stop
                status = TERMINATED
                break
            for i in range(y.shape[0]):
                scalar_loop()
                y[i] = y_new[i]
                k0[i] = k6[i]
            t = t_new
            if sgn * (t - t_bound) >= 0:
                break
        if overflow and status >= 0:
            status = EVENT_OVERFLOW
        W.finish(ws, status, t, nfev, n_steps, n_rejected, h_abs, event)
        return status, t, nfev, n_steps, (ts, ys_out, Qs, m)

    @njit
    def integrate(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
                  max_steps, direction, terminal, n_sub, ws):
        # ws.info_f, ws.K and ws.y_ev stand in for the trajectory arrays
        # (same types), which store=False never touches: nothing allocated.
        status, t, nfev, n_steps, _ = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, ws,
            (ws.info_f, ws.K, ws.y_ev, 0), False, False)
        return status, t, nfev, n_steps

    @njit(inline="always")
    def new_trajectory(t0, y0, store_q):
        cap = DENSE_INITIAL_CAPACITY
        n = y0.shape[0]
        ts = np.empty(cap + 1)
        ys = np.empty((cap + 1, n))
        ts[0] = t0
        for i in range(n):
            ys[0, i] = y0[i]
        Qs = np.empty((cap if store_q else 0, n, 4))
        return ts, ys, Qs, 0

    @njit
    def integrate_dense(t0, t_bound, y0, args, rtol, atol, first_step,
                        max_step, max_steps, direction, terminal, n_sub, ws):
        traj = new_trajectory(float(t0), y0, True)
        status, t, nfev, n_steps, traj = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, ws, traj, True, True)
        ts, ys, Qs, m = traj
        return status, t, nfev, n_steps, ts[:m + 1], ys[:m + 1], Qs[:m]

    @njit
    def integrate_flat(t0, t_bound, y0, args, first_step, max_step,
                       max_steps, n_sub, dense, fbuf, ibuf, ev_capacity):
        n = y0.shape[0]
        if not _all_finite(y0):
            # Before fun sees it; the only NON_FINITE with nfev == 0.
            return NON_FINITE, t0, 0, 0, 0, 0, True, np.empty(0)
        ws, rtol, atol, direction, terminal = W.flat_views(
            fbuf, ibuf, n, count_events(args), ev_capacity)
        traj = new_trajectory(t0, y0, dense)
        status, t, nfev, n_steps, traj = run(
            t0, t_bound, y0, args, rtol, atol, first_step, max_step,
            max_steps, direction, terminal, n_sub, ws, traj, True, dense)
        ts, ys, Qs, m = traj
        ok, total, out = _pack(t0, t_bound, status, t, ts, ys, Qs, m, dense,
                               ws.y, ws.ev_count, ws.t_ev, ws.y_ev,
                               ws.info_i[W.INFO_EVENT])
        return status, t, nfev, n_steps, m, total, ok, out

    return Solver(workspace, integrate, integrate_dense, dense_eval,
                  integrate_flat)
