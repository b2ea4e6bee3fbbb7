"""``make_solver``: the integrator compiled around one right-hand side.

The kernels are closures over ``fun`` and the event functions, so numba
compiles ``fun`` into them (it can inline it into the step).  This is the
path of the physics kernels, which call the closures from module-level
``@njit(cache=True)`` functions that numba caches as a whole.  (For
``solve_ivp`` with a new ``fun`` there is also the first-class path of
:mod:`._generic`, compiled once for every ``fun``.)

Why closures.  With numba 0.68 a ``cache=True`` function that receives a
jitted function as an *argument* never hits the cache (the dispatcher type is
keyed on object identity), and passing a global jitted function on as an
argument makes the caller uncachable ("dynamic globals").  A jitted function
that calls ``fun`` as a *free variable* has neither problem.  numba's own
cache key for a closure hashes the pickled dispatchers it closes over, which
differ between processes, so the closures are not given ``cache=True``;
instead the entry points called from Python get a cache keyed on the identity
of ``fun`` and the events, when those are module-level ``@njit(cache=True)``
functions (:mod:`._closure_cache`).  Otherwise they are compiled in each
process.  numba does not track dependencies across modules: a cached caller
keeps the integrator it was compiled with until its own file changes or its
cache is cleared.
"""

import math

from numba import njit

from . import _closure_cache
from ._driver import build_kernels

# Raised (ValueError) by the kernels when fun(t, y, *args) (inplace=False)
# returns a result whose length is not len(y).
RHS_SHAPE_ERROR = "fun returned an array whose length differs from len(y0)"


@njit(cache=True)
def _no_more_events_all(t, y, args, out, k):
    return None


@njit(cache=True)
def _no_more_events_one(e, t, y, args):
    return math.nan


def _link_event(ev, rest_all, rest_one):
    # A closure per event, each calling the next one as a free variable,
    # evaluates any number of events without exec (exec'd source has no
    # file, so numba could not cache it) and without passing functions as
    # arguments (which would defeat the cache).

    @njit(inline="always")
    def eval_all(t, y, args, out, k):
        out[k] = ev(t, y, *args)
        rest_all(t, y, args, out, k + 1)

    @njit(inline="always")
    def eval_one(e, t, y, args):
        if e == 0:
            return float(ev(t, y, *args))
        return rest_one(e - 1, t, y, args)

    return eval_all, eval_one


def event_evaluators(events):
    """``eval_all(t, y, args, out, 0)`` (fills ``out[:n_events]``) and
    ``eval_one(e, t, y, args)`` (event ``e``) for a tuple of njit events."""
    eval_all, eval_one = _no_more_events_all, _no_more_events_one
    for ev in reversed(events):
        eval_all, eval_one = _link_event(ev, eval_all, eval_one)
    return eval_all, eval_one


def rhs_caller(fun, inplace, inline="always"):
    """``rhs(t, y, out, args)`` that writes ``fun``'s dy/dt into ``out``;
    ``inline`` is numba's option (``"never"``: a function of its own, whose
    address the generic kernel calls)."""
    if inplace:
        @njit(inline=inline)
        def rhs(t, y, out, args):
            fun(t, y, out, *args)
    else:
        @njit(inline=inline)
        def rhs(t, y, out, args):
            value = fun(t, y, *args)
            # numba does no bounds checking: a result of the wrong length
            # would be read out of bounds.  One comparison per evaluation;
            # solve_ivp turns this into its message with the shapes.
            if len(value) != out.shape[0]:
                raise ValueError(RHS_SHAPE_ERROR)
            for i in range(out.shape[0]):
                out[i] = value[i]
    return rhs


def make_solver(fun, events=(), inplace=False):
    """Build compiled Dormand–Prince 5(4) kernels for one right-hand side.

    Parameters
    ----------
    fun : numba.core.registry.CPUDispatcher
        Right-hand side, an ``@njit`` function.  With ``inplace=True`` it is
        called as ``fun(t, y, dydt, *args)`` and writes :math:`dy/dt` into
        ``dydt`` (no allocation).  With ``inplace=False`` it has scipy's
        signature ``fun(t, y, *args)`` and returns :math:`dy/dt`, shape (n,);
        a result of another length raises ``ValueError(RHS_SHAPE_ERROR)``.
    events : tuple of numba.core.registry.CPUDispatcher, optional
        Event functions ``ev(t, y, *args) -> float``.  Their ``terminal`` and
        ``direction`` attributes are *not* read here: they are arguments of
        ``integrate``, so that one compiled solver serves all settings.
    inplace : bool, optional
        Which calling convention ``fun`` follows.

    Returns
    -------
    Solver
        Namedtuple of ``@njit`` functions.  Called from Python, they are
        compiled per process, or loaded from numba's cache if ``fun`` and
        every event are module-level ``@njit(cache=True)`` functions (see
        :mod:`granflow_fast.integrate._closure_cache`); a module-level
        ``@njit(cache=True)`` function that calls them is cached with them.

        ``workspace(n, n_events, ev_capacity) -> Workspace``
            Allocate all arrays once; reuse them for any number of solves.
        ``integrate(t0, t_bound, y0, args, rtol, atol, first_step, max_step,
        max_steps, direction, terminal, n_sub, ws) -> (status, t, nfev,
        n_steps)``
            Integrate from ``t0`` to ``t_bound`` (either direction), storing
            no trajectory and allocating nothing.  The final state is left in
            ``ws.y``; after a terminal event it is the state *at* the event,
            from the dense output (as scipy).
        ``integrate_dense(same arguments) -> (status, t, nfev, n_steps, ts,
        ys, Qs)``
            As ``integrate``, and also returns the accepted steps ``ts``
            (m+1,), ``ys`` (m+1, n) and the dense-output coefficients ``Qs``
            (m, n, 4) of the m steps; segment ``i`` is evaluated by
            ``dense_eval(t, ts[i], ts[i+1] - ts[i], ys[i], Qs[i], out)``.
            After a terminal event the last point is the event, and the last
            segment is truncated there.  The arrays grow by doubling.
        ``dense_eval(t, t_old, h, y_old, Q, out)``
            Shampine's interpolant, :func:`granflow_fast.integrate._dense.
            dense_eval`.
        ``integrate_flat(t0, t_bound, y0, args, first_step, max_step,
        max_steps, n_sub, dense, fbuf, ibuf, ev_capacity) -> (status, t,
        nfev, n_steps, m, total, ok, out)``
            The entry point of :func:`granflow_fast.integrate.solve_ivp`:
            the workspace, ``rtol``, ``atol``, ``direction`` and ``terminal``
            are views of two buffers (``_workspace.flat_sizes``,
            ``flat_views``), which cost ~0.3 us to pass from Python against
            ~2.5 us for a ``Workspace``.  The trajectory, the event records
            and, if ``dense``, the dense-output coefficients come back in one
            new array ``out`` (layout in ``_driver._pack``), and ``ok`` is
            the kernel's check of its own trajectory.  A non-finite ``y0``
            returns ``NON_FINITE`` with ``nfev == 0`` before ``fun`` is
            called.

    Notes
    -----
    Arguments of ``integrate``:

    t0, t_bound : float
        Start and end; ``t_bound < t0`` integrates backward; ``t_bound`` may
        be infinite (then only a terminal event or ``max_steps`` ends it).
    y0 : ndarray, shape (n,)
    args : tuple
        Passed on as ``fun(t, y, *args)`` and ``ev(t, y, *args)``.
    rtol : float or ndarray, shape (n,)
        Relative tolerance.  No floor is applied here; scipy's 100*eps floor
        is applied by :func:`granflow_fast.integrate.solve_ivp`.
    atol : ndarray, shape (n,)
        Absolute tolerances, >= 0 (0 is allowed, as in scipy).
    first_step : float
        Initial |h|; ``<= 0`` selects it as scipy's ``select_initial_step``
        does (one extra evaluation of ``fun``).
    max_step : float
        Largest |h|; may be ``inf``.
    max_steps : int
        Stop with ``MAX_STEPS_REACHED`` after this many accepted steps.
    direction : ndarray, shape (n_events,), float64
        0: any crossing counts; +1: only increasing; -1: only decreasing
        (scipy's semantics).
    terminal : ndarray, shape (n_events,), int64
        0: not terminal; k >= 1: stop at the k-th occurrence (counted after
        the direction filter).
    n_sub : int
        Event functions are sampled at ``n_sub + 1`` equally spaced points of
        each accepted step, on the dense output (see
        :mod:`granflow_fast.integrate._events`, which also says what can
        be missed).
    ws : Workspace
        From ``workspace(len(y0), len(events), ev_capacity)``.

    Outputs besides the return values: ``ws.y`` (final state),
    ``ws.ev_count[e]`` (occurrences of event ``e``, counted even beyond the
    capacity), ``ws.t_ev[e, :k]`` and ``ws.y_ev[e, :k]`` with
    ``k = min(ev_count[e], ev_capacity)``, ``ws.info_f`` and ``ws.info_i``
    (see the ``INFO_*`` slots of ``_workspace``; ``info_i[INFO_EVENT]`` is
    the index of the terminal event that stopped the integration, or -1).

    Status codes (``_status``): ``SUCCESS`` 0, ``TERMINATED`` 1,
    ``STEP_UNDERFLOW`` -1, ``MAX_STEPS_REACHED`` -2, ``NON_FINITE`` -3,
    ``EVENT_OVERFLOW`` -4.  ``EVENT_OVERFLOW`` replaces 0 or 1 at the end of
    an otherwise successful integration in which some event occurred more
    than ``ev_capacity`` times: the integration is complete and the counts
    are right, only records are missing (``info_i[INFO_EVENT]`` still tells
    whether a terminal event stopped it).  ``NON_FINITE`` is reported when
    ``f(t0, y0)`` is not finite, when 11 consecutive trial steps, each 5
    times shorter, all produced NaN or inf, or when the step underflows
    right after such a trial (e.g. a RHS that is NaN beyond some t, which the
    steps approach geometrically).  Inconsistent shapes of ``ws``, ``rtol``,
    ``atol``, ``direction`` or ``terminal`` raise ``ValueError``; an
    exception raised by ``fun`` or an event propagates to the caller.

    Unlike scipy, which compares signs only at the two ends of a step and so
    misses two roots in one step (scipy issue 9228), two roots in one step
    are found when they fall in different sub-intervals.
    """
    events = tuple(events)
    n_ev = len(events)
    eval_all, eval_one = event_evaluators(events)

    @njit(inline="always")
    def count_events(args):
        return n_ev

    solver = build_kernels(rhs_caller(fun, inplace), eval_all, eval_one,
                           count_events)
    workspace = solver.workspace

    @njit
    def checked_workspace(n, n_events, ev_capacity):
        if n_events != n_ev:
            raise ValueError("n_events differs from the number of event "
                             "functions given to make_solver")
        return workspace(n, n_events, ev_capacity)

    solver = solver._replace(workspace=checked_workspace)
    # The entry points called from Python are cached on disk when fun and the
    # events are module-level @njit(cache=True) functions (_closure_cache).
    key = _closure_cache.solver_key(fun, events, inplace, __file__)
    if key is not None:
        _closure_cache.enable((solver.workspace, solver.integrate,
                               solver.integrate_dense, solver.integrate_flat),
                              key)
    return solver
