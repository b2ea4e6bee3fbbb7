"""Session set-up of the test suite.

* ``tests/`` goes on ``sys.path`` so that test modules can ``from highprec import ...``.
* numba's cache goes to a directory of its own, keyed on a hash of the package's sources.
  A cached kernel embeds the code of the functions it calls from other modules, but numba
  invalidates it only when the kernel's own file changes (docs/stability.md §8), so a cache
  next to the sources can run kernels compiled from older sources.  Here every source edit
  gives a new, empty directory (the first run after it compiles everything, minutes), and an
  unchanged tree reuses its directory (a warm run).  ``NUMBA_CACHE_DIR`` is set before
  numba reads it, and is inherited by the subprocesses the tests start (CLI, kill -9).
  The directory is ``.test-cache/numba-<key>`` in the checkout (``GRANFLOW_TEST_CACHE_ROOT``
  overrides the root); the least recently used keys beyond ``KEEP_KEYS`` are deleted.
* ``highprec.noslip`` (the 30-digit Bagnold zone, seconds per slope) keeps its results in the
  same root, in a file keyed on highprec.py's source and the mpmath version.
* a run of the whole suite compiles the package's kernel groups in a background process
  while the tests that need none run first (tests/warm_up.py); pytest-xdist's ``-n auto``
  (pyproject.toml) spreads the tests over the cores.
* the ``slow`` marker: ``python -m pytest -m "not slow"`` is the fast lane (docs/guide.md).
* the ``attrs`` fixture: sets ``terminal`` / ``direction`` on a shared event function for
  one test (test_events.py, test_solve_ivp_scipy.py).
* hypothesis profiles: ``ci`` (the default: derandomized, so that a run is reproducible, 50
  examples) and ``explore`` (``--hypothesis-profile=explore``: random, 500 examples).
"""

import hashlib
import importlib.metadata
import importlib.util
import os
import shutil
import sys
import time
from pathlib import Path

import pytest

_HERE = Path(__file__).resolve().parent
if str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))

import warm_up  # noqa: E402 (tests/ on sys.path first)

#: Cache directories (source versions) kept besides the current one.
KEEP_KEYS = 3
#: Modules of the slow lane that are not marked in their own file.
SLOW_MODULES = set()


def _package_dir():
    """The directory of the ``granflow_fast`` that the tests import (not imported here)."""
    spec = importlib.util.find_spec("granflow_fast")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("granflow_fast is not importable: pip install -e '.[test]'")
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def sources_key(pkg):
    """Hash of every ``.py`` file of the package (names and contents) and the toolchain."""
    h = hashlib.sha256()
    for path in sorted(pkg.rglob("*.py")):
        h.update(path.relative_to(pkg).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    h.update(f"{sys.version}|numba {importlib.metadata.version('numba')}|"
             f"numpy {importlib.metadata.version('numpy')}".encode())
    return h.hexdigest()[:20]


def _prune(root, current):
    """Delete the cache directories of older sources (least recently used first)."""
    others = [p for p in root.iterdir()
              if p.is_dir() and p.name.startswith("numba-") and p != current]
    others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    for old in others[KEEP_KEYS:]:
        shutil.rmtree(old, ignore_errors=True)


def _fresh_numba_cache():
    pkg = _package_dir()
    root = Path(os.environ.get("GRANFLOW_TEST_CACHE_ROOT", _HERE.parent / ".test-cache"))
    cache = root / f"numba-{sources_key(pkg)}"
    cache.mkdir(parents=True, exist_ok=True)
    now = time.time()
    os.utime(cache, (now, now))  # last use, for _prune
    _prune(root, cache)
    os.environ["NUMBA_CACHE_DIR"] = str(cache)
    if "numba" in sys.modules:  # a plugin imported numba before us: make it re-read
        from numba.core import config

        config.reload_config()
    os.environ.setdefault("GRANFLOW_TEST_REFERENCE_CACHE", str(root))  # tests/highprec.py
    return cache


NUMBA_CACHE = _fresh_numba_cache()


def _hypothesis_profiles():
    from hypothesis import settings

    settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                              max_examples=50)
    settings.register_profile("explore", deadline=None, max_examples=500)
    return settings


_HYPOTHESIS = _hypothesis_profiles()


def pytest_configure(config):
    if not config.getoption("--hypothesis-profile", default=None):
        _HYPOTHESIS.load_profile("ci")


def pytest_report_header(config):
    return f"numba cache: {NUMBA_CACHE}"


_WARM_UP = None


def pytest_sessionstart(session):
    # before pytest-xdist starts its workers (its hook is trylast), so that they inherit
    # warm_up.ENV_DIR
    global _WARM_UP
    config = session.config
    if (hasattr(config, "workerinput") or os.environ.get("GRANFLOW_TEST_WARM_UP") == "0"
            or config.args_source != pytest.Config.ArgsSource.TESTPATHS
            or config.option.collectonly):
        return
    _WARM_UP = warm_up.WarmUp()


def pytest_sessionfinish(session):
    if _WARM_UP is not None:
        _WARM_UP.stop()


def pytest_terminal_summary(terminalreporter):
    if _WARM_UP is not None:
        terminalreporter.write_line(f"kernels compiled in the background: {_WARM_UP.summary()}")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    # before the test's fixtures (a module-scoped one may run an engine): wait until the
    # kernel group the test's module needs is compiled (tests/warm_up.py)
    warm_up.wait_for(warm_up.group_of(item.path.name))


@pytest.fixture
def attrs(monkeypatch):
    """``attrs(event, terminal=..., direction=...)`` sets the attributes that solve_ivp reads
    on a shared (module-level) event function, for one test."""
    def set_attrs(event, **kwargs):
        for name, value in kwargs.items():
            monkeypatch.setattr(event, name, value, raising=False)
    return set_attrs


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
    # the modules that need no package kernel first, then by the kernel group they wait for
    # (a stable sort: the order within a module stays)
    items.sort(key=lambda item: warm_up.rank(item.path.name))
