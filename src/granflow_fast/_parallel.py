"""Launching numba ``parallel=True`` kernels with a chosen thread count.

Shared by the sweep and the phase-map front ends, which call their kernels from
any Python thread (a dask worker, a user's thread pool).
"""

import contextlib
import threading

import numba

# numba's default "workqueue" threading layer must not be entered by two Python
# threads at once; omp and tbb may be.
_LAUNCH_LOCK = threading.Lock()


@contextlib.contextmanager
def numba_threads(n):
    """Run the body with ``n`` numba threads, then restore the previous count.

    Launches are serialised across Python threads unless the threading layer is
    known to be safe for concurrent use (omp, tbb); before the first parallel
    launch the layer is not known yet, and the lock is taken.

    Parameters
    ----------
    n : int
        Thread count, 1 <= n <= ``numba.config.NUMBA_NUM_THREADS``.
    """
    try:
        layer_safe = numba.threading_layer() in ("omp", "tbb")
    except ValueError:  # no parallel launch yet
        layer_safe = False
    with contextlib.nullcontext() if layer_safe else _LAUNCH_LOCK:
        old = numba.get_num_threads()
        numba.set_num_threads(n)
        try:
            yield
        finally:
            numba.set_num_threads(old)
