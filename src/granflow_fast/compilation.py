"""When numba compiles: the one-line notice, and the warm-up of every kernel group.

The kernels are ``@njit(cache=True)``: the first process that needs one compiles
it (minutes for the rough wall on a 2-core machine, bench/results/compile.md) and
writes it to numba's cache (``NUMBA_CACHE_DIR``, or ``__pycache__`` next to the
sources); later processes load it in well under a second.  A numba or package
upgrade invalidates the cache, and the next run compiles again.

* :func:`compile_notice` prints ONE line on stderr when numba actually starts a
  compilation, so a user knows why the first run is slow.  It listens to
  numba's documented event API (``numba.core.event``, kind ``"numba:compile"``),
  which numba triggers only on a cache miss: a warm run prints nothing.
* :func:`compile_groups` (``granflow compile``) runs each kernel group once on
  a small problem, which compiles and caches it, with a progress bar.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time

#: Kernel groups of :func:`compile_groups`: name -> (what it serves, cold compile time [s]
#: on 2 cores at load ~2, with the groups before it compiled; bench/results/compile*.md;
#: rough: `granflow solve` from an empty cache took 387 s in all at 124428d, quiet).
GROUPS = {
    "no-slip": ("solve --wall no-slip, the flow net; the Bagnold zone of every wall", 60.0),
    "rough": ("solve (rough and Coulomb walls), --flux, the velocity field", 320.0),
    "deadzone": ("deadzone, characteristic curves (Sect. 3)", 15.0),
    "phase": ("phase, phase diagrams (Fig. 4)", 20.0),
    "maps": ("phase --theta-range / --matching maps", 30.0),
    "sweep": ("sweep (the parallel loop over both engines)", 15.0),
    "pde": ("pde, the 2D reference solve's pointwise kernels (the solve needs scikit-fem)", 10.0),
}


def _approx(seconds):
    if seconds < 90:
        return f"about {max(10, round(seconds, -1)):.0f} s"
    return f"about {round(seconds / 60):.0f} min"


def _cache_dir():
    from numba.core import config

    return config.CACHE_DIR or "__pycache__ next to the package sources"


def notice_line(groups):
    """The notice for a command that needs the kernel groups ``groups``."""
    estimate = sum(GROUPS[g][1] for g in groups)
    return (f"granflow: compiling the numba kernels for {', '.join(groups)} (first run, or the "
            f"cache was invalidated): {_approx(estimate)} on 2 cores; cached afterwards in "
            f"{_cache_dir()} (`granflow compile` does all at once)")


def _notice_listener(groups, stream):
    """A ``numba:compile`` listener that writes :func:`notice_line` once, at the first start."""
    from numba.core import event

    class Notice(event.Listener):
        shown = False

        def on_start(self, ev):
            if not self.shown:
                self.shown = True
                print(notice_line(groups), file=stream, flush=True)

        def on_end(self, ev):
            pass

    return Notice()


@contextlib.contextmanager
def compile_notice(groups, stream=None):
    """Within the block, the first compilation numba starts prints :func:`notice_line`.

    Parameters
    ----------
    groups : sequence of str
        Keys of :data:`GROUPS` that the command needs (for the text and the estimate).
    stream : file, optional
        Default ``sys.stderr`` (stdout stays clean for ``--json``).

    Yields
    ------
    listener
        Its ``shown`` is True once the notice has been printed.
    """
    from numba.core import event

    listener = _notice_listener(tuple(groups), stream or sys.stderr)
    with event.install_listener("numba:compile", listener):
        yield listener


# ------------------------------------------------------------------ warm-up


def _run_group(name, tmp):
    """One small problem per kernel group, through the public API (what the commands call)."""
    from . import api

    if name == "no-slip":
        api.solve_channel(22.6, wall="no-slip")
        api.flow_net(22.6)
    elif name == "rough":  # the Coulomb wall runs the same kernels
        api.solve_channel(22.6)
        api.solve_channel(22.6, wall="coulomb", mu_w=0.3)
        api.velocity_field(22.6, nx=5, ny=5, n_lines=3)  # the same kernels, little work
    elif name == "deadzone":
        api.solve_deadzone(1.09)  # the CLI default
        api.characteristic_curve(1.09)
    elif name == "phase":
        api.phase_diagram(22.6)
    elif name == "maps":
        from . import phasemap

        phasemap.phase_map(res=2, threads=1)
        phasemap.matching_field(22.6, res=2, threads=1)
    elif name == "sweep":
        from .sweep import sweep

        sweep(22.6, wall="both", out=os.path.join(tmp, "sweep"), progress=False, threads=1)
    elif name == "pde":
        import numpy as np

        from .reference import pde
        from .rheology import JopLaw

        one = np.ones(1)
        pde.pointwise(one, one, one, 1e-3, 0.9, JopLaw().params, *(np.empty(1) for _ in range(5)))
    else:
        raise ValueError(f"unknown kernel group {name!r}; one of {', '.join(GROUPS)}")


def compile_groups(groups=None, progress=True):
    """Compile (or load from the cache) every kernel of ``groups``; seconds per group.

    Parameters
    ----------
    groups : sequence of str, optional
        Keys of :data:`GROUPS`; default all of them.
    progress : bool
        A tqdm progress bar on stderr.

    Returns
    -------
    dict
        ``{group: seconds}`` in the order run.  A group already in numba's cache
        takes well under a second.
    """
    from tqdm import tqdm

    groups = list(GROUPS if groups is None else groups)
    for g in groups:
        if g not in GROUPS:
            raise ValueError(f"unknown kernel group {g!r}; one of {', '.join(GROUPS)}")
    times = {}
    with tempfile.TemporaryDirectory(prefix="granflow-compile-") as tmp:
        bar = tqdm(groups, disable=not progress, unit="group", file=sys.stderr)
        for g in bar:
            bar.set_description(f"compiling {g} (~{_approx(GROUPS[g][1])[6:]})")
            t0 = time.perf_counter()
            _run_group(g, tmp)
            times[g] = time.perf_counter() - t0
    return times
