"""The package's kernels compiled in a background process while the first tests run.

Most of a cold run of the suite is numba compiling: the package's kernel groups
(``granflow_fast.compilation.GROUPS``, about 7 min on one core of this 2-core machine, the
rough-wall engine 5-6 min of it) and the test modules' own functions.  Without this, the
first test that needs an engine compiles it, and with ``pytest -n 2`` both workers may
compile the same engine at once (measured: 412 s and 375 s side by side, one
compilation wasted).

Instead, for a run of the whole suite, the controller starts one process that runs
``compile_groups`` group by group (:data:`ORDER`), writing a marker file per group, and the
tests are ordered so that those which need no package kernel come first
(:data:`WAITS_FOR`).  Before a test that needs a group, :func:`wait_for` blocks until the
group's marker exists (or the process has died, or :data:`TIMEOUT` has passed): the test
then loads the kernels from numba's cache instead of compiling them.

This only moves compilations, it changes no result: a group that fails to compile in the
background is compiled (and fails) again in the test that needs it, and is reported in
the summary.  ``GRANFLOW_TEST_WARM_UP=0`` turns it off; a run of selected test files or
directories (paths on the command line) does not start it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Kernel groups in the order the background process compiles them (the cheap groups that
#: tests of the Bagnold zone need first, then the rough-wall engine and what calls it).
ORDER = ("no-slip", "deadzone", "phase", "rough", "maps", "sweep", "pde")

#: The group each test module waits for (the last it needs in :data:`ORDER`); None: it needs
#: no package kernel (the integrator's own tests, which compile their own functions).
#: A module not listed waits for every group.
WAITS_FOR = {
    "test_closure_cache.py": None,
    "test_compile_notice.py": None,  # its subprocesses use caches of their own
    "test_events.py": None,
    "test_generic.py": None,
    "test_integrator.py": None,
    "test_native.py": None,
    "test_properties.py": None,
    "test_quad_coulomb.py": None,
    "test_rheology.py": None,
    "test_roots.py": None,
    "test_solve_ivp_api.py": None,
    "test_solve_ivp_pool.py": None,
    "test_solve_ivp_scipy.py": None,
    "test_solve_ivp_settings.py": None,
    "test_tableau.py": None,
    "test_bagnold.py": "no-slip",
    "test_reference.py": "no-slip",
    "test_constant_friction.py": "deadzone",
    "test_bagnold_geometry.py": "phase",
    "test_coulomb.py": "rough",
    "test_coulomb_vs_quadrature.py": "rough",
    "test_failure_paths.py": "rough",
    "test_inverse.py": "rough",
    "test_matching.py": "rough",
    "test_matching_reference.py": "rough",
    "test_matching_vs_quadrature.py": "rough",
    "test_printed_accuracy.py": "rough",
    "test_rough_engine.py": "rough",
}

#: Environment variable with the directory of the markers (set by :func:`start`, inherited
#: by pytest-xdist's workers).
ENV_DIR = "GRANFLOW_TEST_WARM_UP_DIR"
#: The longest a test waits for its group [s]; then it compiles what it needs itself.
TIMEOUT = 1800.0

_SCRIPT = """
import sys, time, traceback
from pathlib import Path
out = Path(sys.argv[1])
from granflow_fast.compilation import compile_groups
for g in sys.argv[2:]:
    t0 = time.perf_counter()
    try:
        compile_groups([g], progress=False)
        text = f"ok {time.perf_counter() - t0:.1f}"
    except Exception as exc:
        traceback.print_exc()
        text = f"failed {time.perf_counter() - t0:.1f} {type(exc).__name__}: {exc}"
    tmp = out / (g + ".tmp")
    tmp.write_text(text)
    tmp.replace(out / g)
"""


def group_of(path_name):
    """The group a test module waits for (None: none); see :data:`WAITS_FOR`."""
    return WAITS_FOR.get(path_name, ORDER[-1])


def rank(path_name):
    """Sort key of a test module: those that wait for nothing first, then by group."""
    g = group_of(path_name)
    return -1 if g is None else ORDER.index(g)


class WarmUp:
    """The background process of one session (controller side)."""

    def __init__(self):
        self.dir = Path(tempfile.mkdtemp(prefix="granflow-warm-up-"))
        self.log = open(self.dir / "log.txt", "w")
        self.proc = subprocess.Popen([sys.executable, "-c", _SCRIPT, str(self.dir), *ORDER],
                                     stdout=self.log, stderr=subprocess.STDOUT)
        (self.dir / "pid").write_text(str(self.proc.pid))
        os.environ[ENV_DIR] = str(self.dir)

    def stop(self):
        """Ends the process if it still runs (an interrupted session)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=30)
        self.log.close()

    def summary(self):
        """One line: per group its marker's text (``ok`` and the seconds), or that it did
        not finish.  The markers' directory is removed if every group is ok, else kept
        for its log."""
        texts = {g: (self.dir / g).read_text() if (self.dir / g).exists() else "not finished"
                 for g in ORDER}
        line = "; ".join(f"{g}: {t}" for g, t in texts.items())
        if all(t.startswith("ok") for t in texts.values()):
            shutil.rmtree(self.dir, ignore_errors=True)
            return line
        return line + f" (log: {self.dir / 'log.txt'})"


def _alive(pid):
    # a child that has exited stays a zombie until the controller reaps it, and a zombie
    # answers kill(pid, 0): read its state where /proc has it
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        return state != "Z"
    except FileNotFoundError:
        return False
    except (OSError, IndexError):
        pass
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def wait_for(group):
    """Block until ``group`` is compiled in the background (no-op without a warm-up)."""
    d = os.environ.get(ENV_DIR)
    if group is None or not d:
        return
    marker = Path(d) / group
    pid = int((Path(d) / "pid").read_text())
    deadline = time.monotonic() + TIMEOUT
    while not marker.exists() and time.monotonic() < deadline:
        if not _alive(pid):
            return
        time.sleep(0.5)
