"""The result objects of :func:`granflow_fast.integrate.solve_ivp`, as scipy's.

``OdeSolution`` evaluates the stored dense output with the integrator's one
interpolant (:func:`granflow_fast.integrate._dense.eval_segments`).
"""

import numpy as np

from ._dense import eval_segments

_NO_SIGMA = np.empty(0)


class OdeResult(dict):
    """Result of :func:`solve_ivp`: a dict with attribute access, as scipy's.

    Attributes
    ----------
    t : ndarray, shape (n_points,)
        Accepted step points (after a terminal event the last point is the
        event), or the points of ``t_eval`` that were reached.
    y : ndarray, shape (n, n_points)
        States at ``t``.
    sol : OdeSolution or None
        Continuous solution, if ``dense_output=True``.
    t_events : list of ndarray or None
        For each event, the times of its occurrences.
    y_events : list of ndarray or None
        For each event, the states there, shape (n_occurrences, n), or
        shape (0,) if there are none (as scipy).
    nfev, njev, nlu : int
        Evaluations of ``fun``; Jacobian evaluations and LU decompositions
        (always 0).
    n_steps : int
        Accepted steps.
    status : int
        scipy's code: 0 reached the end, 1 terminal event, -1 failure.
    code : int
        The detailed status, a key of :data:`MESSAGES`.
    message : str
    success : bool
        ``status >= 0``.
    """

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    __setattr__ = dict.__setitem__
    __delattr__ = dict.__delitem__

    def __dir__(self):
        return list(self.keys())

    def __repr__(self):
        width = max(map(len, self)) + 1 if self else 0
        return "\n".join(f"{k.rjust(width)}: {v!r}" for k, v in self.items())


def segments(ts, t):
    """The segment of each point of ``t`` (1-D) in the breakpoints ``ts``.

    At a breakpoint the segment with the lower index is used, and outside
    ``[min(ts), max(ts)]`` the nearest segment, as in
    ``scipy.integrate.OdeSolution``; ``ts`` is ascending or descending.
    """
    last = ts.shape[0] - 2
    if ts[-1] >= ts[0]:
        seg = np.searchsorted(ts, t, side="left") - 1
        return np.clip(seg, 0, last)
    seg = np.searchsorted(ts[::-1], t, side="right") - 1
    return last - np.clip(seg, 0, last)


class OdeSolution:
    """Piecewise Shampine interpolant of a solution, scipy-style.

    Segment ``i`` covers ``ts[i] .. ts[i+1]`` with coefficients ``Qs[i]``:
    ``y(ts[i] + x h) = ys[i] + h * sum_j Qs[i][:, j] x**(j+1)``,
    ``h = ts[i+1] - ts[i]``.  At a breakpoint the segment with the lower index
    is used, and outside ``[t_min, t_max]`` the nearest segment is
    extrapolated, as in ``scipy.integrate.OdeSolution``.

    Parameters
    ----------
    ts : ndarray, shape (m + 1,)
    ys : ndarray, shape (m + 1, n)
    Qs : ndarray, shape (m, n, 4)
    """

    def __init__(self, ts, ys, Qs):
        self.ts = np.ascontiguousarray(ts, dtype=float)
        self.ys = np.ascontiguousarray(ys, dtype=float)
        self.Qs = np.ascontiguousarray(Qs, dtype=float)
        self.n_segments = self.Qs.shape[0]
        self.ascending = self.ts[-1] >= self.ts[0]
        self.t_min = min(self.ts[0], self.ts[-1])
        self.t_max = max(self.ts[0], self.ts[-1])

    def __call__(self, t):
        """Evaluate the solution.

        Parameters
        ----------
        t : float or array_like, shape (k,)

        Returns
        -------
        y : ndarray, shape (n,) or (n, k)
        """
        t = np.asarray(t, dtype=float)
        scalar = t.ndim == 0
        tt = np.ascontiguousarray(np.atleast_1d(t))
        if tt.ndim != 1:
            raise ValueError("t must be a scalar or 1-D")
        if self.n_segments == 0:
            y = np.repeat(self.ys[0][:, None], tt.size, axis=1)
            return y[:, 0] if scalar else y
        out = np.empty((tt.size, self.ys.shape[1]))
        eval_segments(self.ts, self.ys, self.Qs, segments(self.ts, tt), tt,
                      _NO_SIGMA, out)
        return out[0] if scalar else out.T
