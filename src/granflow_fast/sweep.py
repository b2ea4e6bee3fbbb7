"""Parameter sweeps: solve_channel scalars over a grid, in parallel, resumable, on Dask.

:func:`sweep` runs the compiled kernel :func:`granflow_fast.physics.sweep.solve_points`
over the Cartesian product θ × μs × μ2 × I0 × wall, chunk by chunk.  With ``out=`` each
finished chunk is written to disk atomically, so that a sweep killed at any moment
(``kill -9``) resumes with ``resume=True`` where it stopped, and the output can be read
with :func:`load_sweep` while the sweep runs.

File format (a directory)
-------------------------
``manifest.json``
    ``format`` (``"granflow_fast.sweep"``), ``version``, ``axes`` (the five axes, in grid
    order; ``wall`` as names), ``shape``, ``n_points``, ``chunk_size``, ``n_chunks``,
    ``settings`` (``half_width``, ``diameter``, ``g``, ``rtol_rough``, ``rtol_noslip``),
    ``columns``, ``status_codes``, ``done`` (sorted chunk numbers), ``n_done_points``,
    ``complete``, ``runs`` (one entry per start or resume).  Rewritten atomically
    (temporary file, fsync, ``os.replace``) after every chunk.
``chunks/chunk_NNNNNN.npy``
    Chunk ``k``: points ``k*chunk_size`` to ``min((k+1)*chunk_size, n_points)`` of the grid
    in C order (``wall`` varies fastest, then ``I0``, ``mu_2``, ``mu_s``, ``theta_deg``), as
    a structured array of the output columns.  Written to a temporary name, fsynced and
    renamed, so a chunk file is complete or absent; the chunk files, not the manifest,
    decide what is done (a kill between the rename and the manifest update loses nothing).
``lock``
    Held (``flock``) by the running sweep; a second writer is refused.

Status codes are :data:`STATUS`; why a point "failed" is in its ``kernel_status``
column (:data:`KERNEL_MESSAGES`).
"""

from __future__ import annotations

import datetime
import json
import math
import os
import re
import socket
import sys
import uuid

import numba
import numpy as np

from . import api
from ._parallel import numba_threads
from ._validate import check_number
from .physics import matching as mz
from .physics import sweep as ks
from .physics._native import CALLEE_RAISED

#: Status code -> name of a sweep row.
STATUS = {0: "ok", 1: "no_steady_flow", 2: "failed", 3: "invalid", -1: "pending"}
#: Name -> status code.
STATUS_CODES = {v: k for k, v in STATUS.items()}
PENDING = -1

#: Kernel codes in the ``kernel_status`` column (0: ok).
KERNEL_MESSAGES = {
    0: "ok",
    1: "no steady flow: tan(theta) outside (mu_s, mu_2), or no fixed point B*(H) = 1/2",
    mz.NO_FINITE_DEPTH: ("no finite flowing depth (mu_w = 0), or one deeper than the march's "
                         "span e^Z_SPAN h_Bagnold (a very weak Coulomb wall)"),
    **api.KERNEL_MESSAGES,
    ks.INVARIANT_VIOLATED: "invariant violated: Bagnold line shorter than its chord",
    CALLEE_RAISED: "the compiled kernel raised an exception (see physics/_native.py)",
}

#: Wall names, in the order of their codes in the ``wall`` column (physics.sweep.W_*).
WALLS = ("rough", "no-slip", "coulomb")
INPUT_COLUMNS = ("theta_deg", "mu_s", "mu_2", "I0", "wall", "mu_w")
FLOAT_COLUMNS = ks.FLOAT_COLUMNS
INT_COLUMNS = ks.INT_COLUMNS
#: Every column of a sweep table, in order.
COLUMNS = INPUT_COLUMNS + FLOAT_COLUMNS + INT_COLUMNS

FORMAT = "granflow_fast.sweep"
#: 2: the n_traces column; settings without the near-μ2 tolerance.  3: Coulomb walls (the
#: mu_w column and wall axis entries), the Q and h_wall columns.
VERSION = 3
MANIFEST = "manifest.json"
CHUNK_DIR = "chunks"
LOCK = "lock"
_CHUNK_RE = re.compile(r"^chunk_(\d{6,})\.npy$")

#: Automatic chunk size: about this many seconds of work per chunk ...
CHUNK_SECONDS = 2.0
#: ... from these rough per-point costs on one core [s] (rough wall, no-slip).
COST_ROUGH = 0.03
COST_NOSLIP = 2e-4
MIN_CHUNK = 8
MAX_CHUNK = 1 << 16

_ROW_DTYPE = np.dtype([(c, "f8") for c in FLOAT_COLUMNS] + [(c, "i8") for c in INT_COLUMNS])


class SweepResult(dict):
    """A sweep table: a dict column -> 1-D array over the grid points, in grid order.

    Attributes
    ----------
    axes : dict
        ``theta_deg``, ``mu_s``, ``mu_2``, ``I0`` (float arrays) and ``wall`` (names).
    shape : tuple
        Grid shape (n_theta, n_mu_s, n_mu_2, n_I0, n_wall); :meth:`grid` reshapes a column.
    settings : dict
        ``half_width``, ``diameter``, ``g``, ``rtol_rough``, ``rtol_noslip``.
    n_points, n_done : int
        Points in the grid, and points computed so far (``status != -1``).
    complete : bool
    path : str or None
        The output directory.
    n_computed : int
        Points computed by the call that returned this table (0 for :func:`load_sweep`).
    computed_chunks : list of int
        Chunks computed by that call.
    """

    axes: dict
    shape: tuple
    settings: dict
    chunk_size: int
    path: str | None = None
    n_computed: int = 0
    computed_chunks: list

    @property
    def n_points(self):
        return int(np.prod(self.shape))

    @property
    def n_done(self):
        return int(np.count_nonzero(self["status"] != PENDING))

    @property
    def complete(self):
        return self.n_done == self.n_points

    def grid(self, column):
        """A column as an array of the grid's shape."""
        return self[column].reshape(self.shape)

    def status_counts(self):
        """Number of points per status name."""
        codes, counts = np.unique(self["status"], return_counts=True)
        return {STATUS.get(int(c), str(int(c))): int(n) for c, n in zip(codes, counts)}

    def __repr__(self):
        return (f"SweepResult(shape={self.shape}, n_done={self.n_done}/{self.n_points}, "
                f"status={self.status_counts()}, path={self.path!r})")


# ----------------------------------------------------------------------- inputs


def _axis(name, values, *, lo=None, hi=None, positive=False, nonneg=False):
    try:
        a = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers") from None
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a scalar or a non-empty 1-D array")
    for x in a:
        check_number(name, x, lo=lo, hi=hi, positive=positive, nonneg=nonneg)
    return np.ascontiguousarray(a)


def _wall_axis(wall, mu_w):
    """The wall axis: ``(names, mu_w)``, one entry per Coulomb friction value.

    ``"coulomb"`` in ``wall`` stands for one entry per value of ``mu_w`` (the μ_w axis);
    the other walls have ``mu_w`` NaN.
    """
    if isinstance(wall, str):
        wall = ["rough", "no-slip"] if wall == "both" else [wall]
    names = list(wall)
    if not names:
        raise ValueError("wall must not be empty")
    for w in names:
        if w not in WALLS:
            raise ValueError("wall must be 'rough', 'no-slip', 'coulomb', 'both' or a list of "
                             f"them, got {w!r}")
    if "coulomb" not in names:
        if mu_w is not None:
            raise ValueError("mu_w is the friction of a Coulomb wall: put 'coulomb' in wall")
        return names, [math.nan] * len(names)
    if mu_w is None:
        raise ValueError("wall 'coulomb' needs mu_w (a value or an array: the mu_w axis)")
    values = [float(x) for x in _axis("mu_w", mu_w, nonneg=True)]
    out_names, out_mu = [], []
    for w in names:
        for m in (values if w == "coulomb" else [math.nan]):
            out_names.append(w)
            out_mu.append(m)
    return out_names, out_mu


def _rtols(rtol, walls):
    """Tolerances as solve_channel(rtol=...) uses them: ``{"rtol_rough", "rtol_noslip"}``."""
    if rtol is None:
        return {"rtol_rough": api.DEFAULT_RTOL_ROUGH, "rtol_noslip": api.DEFAULT_RTOL}
    from ._validate import check_rtol

    if "rough" in walls or "coulomb" in walls:
        check_rtol(rtol, lo=1e-11, hi=1e-3)
    if "no-slip" in walls:
        check_rtol(rtol, lo=1e-13, hi=1e-3)
    return {"rtol_rough": float(rtol), "rtol_noslip": float(rtol)}


def _threads(threads):
    top = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        return numba.get_num_threads()
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise ValueError(f"threads must be an integer, got {threads!r}")
    if not 1 <= threads <= top:
        raise ValueError(f"threads must be between 1 and NUMBA_NUM_THREADS = {top}, got {threads}")
    return int(threads)


def _auto_chunk(walls, threads, n_points):
    cost = np.mean([COST_NOSLIP if w == "no-slip" else COST_ROUGH for w in walls])
    cs = int(CHUNK_SECONDS * threads / cost)
    return int(min(max(cs, MIN_CHUNK * threads), MAX_CHUNK, n_points))


class _Spec:
    """The validated grid and settings of a sweep (what a resume must match)."""

    def __init__(self, axes, walls, mu_w, settings, chunk_size):
        self.axes = axes
        self.walls = walls
        self.mu_w = np.array(mu_w, dtype=float)
        self.settings = settings
        self.shape = tuple(len(axes[c]) for c in INPUT_COLUMNS[:4]) + (len(walls),)
        self.n_points = int(np.prod(self.shape))
        self.chunk_size = int(chunk_size)
        self.n_chunks = -(-self.n_points // self.chunk_size)
        self.wall_codes = np.array([WALLS.index(w) for w in walls], dtype=np.int64)

    def identity(self):
        return {"axes": {**{c: [float(x) for x in self.axes[c]] for c in INPUT_COLUMNS[:4]},
                         "wall": list(self.walls),
                         "mu_w": [None if math.isnan(m) else float(m) for m in self.mu_w]},
                "shape": list(self.shape), "settings": dict(self.settings)}

    @classmethod
    def from_manifest(cls, m):
        axes = {c: np.array(m["axes"][c], dtype=float) for c in INPUT_COLUMNS[:4]}
        mu_w = [math.nan if x is None else x for x in m["axes"]["mu_w"]]
        return cls(axes, list(m["axes"]["wall"]), mu_w, dict(m["settings"]), m["chunk_size"])

    def rows(self, k):
        start = k * self.chunk_size
        return start, min(start + self.chunk_size, self.n_points)

    def inputs(self, start, stop):
        """The input columns of grid points ``start:stop``."""
        sub = np.unravel_index(np.arange(start, stop), self.shape)
        cols = {c: np.ascontiguousarray(self.axes[c][sub[i]]) for i, c in
                enumerate(INPUT_COLUMNS[:4])}
        cols["wall"] = np.ascontiguousarray(self.wall_codes[sub[4]])
        cols["mu_w"] = np.ascontiguousarray(self.mu_w[sub[4]])
        return cols

    def payload(self):
        """What a Dask task needs (plain data)."""
        return {"axes": self.axes, "walls": self.walls, "mu_w": list(self.mu_w),
                "settings": self.settings, "chunk_size": self.chunk_size}


# ----------------------------------------------------------------------- compute


def _compute_rows(spec, start, stop, threads):
    """Rows ``start:stop`` as a structured array (compiled, parallel over ``threads``)."""
    cols = spec.inputs(start, stop)
    n = stop - start
    fo = np.empty((n, ks.NF))
    io = np.empty((n, ks.NI), dtype=np.int64)
    s = spec.settings
    a_ns = ks.SOLVE_NOSLIP.address()
    a_r = ks.SOLVE_ROUGH.address()
    with numba_threads(threads):
        ks.solve_points(a_ns, a_r, cols["theta_deg"], cols["mu_s"], cols["mu_2"],
                        cols["I0"], cols["wall"], cols["mu_w"], s["half_width"],
                        s["diameter"], s["g"],
                        s["rtol_rough"], s["rtol_noslip"], mz.DEFAULT_CFG, fo, io, threads)
    rows = np.empty(n, dtype=_ROW_DTYPE)
    for j, c in enumerate(FLOAT_COLUMNS):
        rows[c] = fo[:, j]
    for j, c in enumerate(INT_COLUMNS):
        rows[c] = io[:, j]
    return rows


def _dask_chunk(payload, k, threads):
    """A Dask task: chunk ``k`` of the sweep described by ``payload``."""
    spec = _Spec(payload["axes"], payload["walls"], payload["mu_w"], payload["settings"],
                 payload["chunk_size"])
    start, stop = spec.rows(k)
    return k, _compute_rows(spec, start, stop, threads)


# ----------------------------------------------------------------------- storage


def _now():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _fsync_dir(path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _atomic_write(path, write):
    """Write ``path`` through ``write(fileobj)`` to a temporary name, fsync, rename."""
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as fh:
        write(fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(os.path.dirname(os.path.abspath(path)))


def _chunk_path(root, k):
    return os.path.join(root, CHUNK_DIR, f"chunk_{k:06d}.npy")


def _read_chunk(root, k, spec):
    """The rows of chunk ``k``, or None if the file is absent or not a valid chunk."""
    try:
        rows = np.load(_chunk_path(root, k), allow_pickle=False)
    except (OSError, ValueError):
        return None
    start, stop = spec.rows(k)
    if rows.dtype != _ROW_DTYPE or rows.shape != (stop - start,):
        return None
    return rows


def _chunks_on_disk(root, spec):
    """``{chunk: rows}`` of every chunk with a complete, valid file."""
    done = {}
    try:
        names = os.listdir(os.path.join(root, CHUNK_DIR))
    except FileNotFoundError:
        return done
    for name in names:
        m = _CHUNK_RE.match(name)
        if m and int(m.group(1)) < spec.n_chunks:
            k = int(m.group(1))
            rows = _read_chunk(root, k, spec)
            if rows is not None:
                done[k] = rows
    return dict(sorted(done.items()))


def _read_manifest(root):
    path = os.path.join(root, MANIFEST)
    with open(path, encoding="utf-8") as fh:
        m = json.load(fh)
    if m.get("format") != FORMAT:
        raise ValueError(f"{root} is not a granflow_fast sweep (manifest format {m.get('format')!r})")
    if m.get("version") != VERSION:
        raise ValueError(f"{root}: sweep format version {m.get('version')!r} is not supported")
    return m


class _Store:
    """The output directory of a running sweep (the only writer: holds the lock)."""

    def __init__(self, root, spec, resume, threads, dask):
        self.root = root
        self.spec = spec
        self._lock_fh = None
        exists = os.path.exists(os.path.join(root, MANIFEST))
        if exists and not resume:
            raise FileExistsError(f"{root} already holds a sweep: pass resume=True (--resume) "
                                  "to continue it, or choose another output")
        if os.path.exists(root) and not os.path.isdir(root):
            raise FileExistsError(f"{root} exists and is not a sweep directory")
        if exists:
            m = _read_manifest(root)
            old = _Spec.from_manifest(m)
            if old.identity() != spec.identity():
                raise ValueError(f"{root} holds a different sweep (grid or settings differ); "
                                 "resume needs the same arguments")
            self.manifest = m
        os.makedirs(os.path.join(root, CHUNK_DIR), exist_ok=True)
        self._lock()
        if not exists:
            self.manifest = {
                "format": FORMAT, "version": VERSION, **spec.identity(),
                "n_points": spec.n_points, "chunk_size": spec.chunk_size,
                "n_chunks": spec.n_chunks, "columns": list(COLUMNS),
                "status_codes": {str(k): v for k, v in STATUS.items()},
                "created": _now(), "runs": [], "done": [], "n_done_points": 0,
                "complete": False}
        self._clean_tmp()
        self.done = set(_chunks_on_disk(root, spec))
        self.manifest["runs"].append({"started": _now(), "pid": os.getpid(),
                                      "host": socket.gethostname(), "threads": threads,
                                      "dask": bool(dask), "chunks_done_before": len(self.done)})
        self._write_manifest()

    def _lock(self):
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return
        fh = open(os.path.join(self.root, LOCK), "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise RuntimeError(f"another sweep is writing to {self.root}") from None
        self._lock_fh = fh

    def _clean_tmp(self):
        # temporary files of a killed writer (we hold the lock: nobody else writes)
        for d in (self.root, os.path.join(self.root, CHUNK_DIR)):
            for name in os.listdir(d):
                if name.endswith(".tmp"):
                    try:
                        os.remove(os.path.join(d, name))
                    except OSError:
                        pass

    def _write_manifest(self):
        m = self.manifest
        m["done"] = sorted(self.done)
        m["n_done_points"] = int(sum(self.spec.rows(k)[1] - self.spec.rows(k)[0]
                                     for k in self.done))
        m["complete"] = len(self.done) == self.spec.n_chunks
        m["updated"] = _now()
        data = json.dumps(m, indent=1, allow_nan=False).encode()
        _atomic_write(os.path.join(self.root, MANIFEST), lambda fh: fh.write(data))

    def write_chunk(self, k, rows):
        _atomic_write(_chunk_path(self.root, k), lambda fh: np.save(fh, rows))
        self.done.add(k)
        self._write_manifest()

    def close(self):
        if self._lock_fh is not None:
            self._lock_fh.close()
            self._lock_fh = None


class _MemoryStore:
    def __init__(self, spec):
        self.spec = spec
        self.done = set()
        self.chunks = {}

    def write_chunk(self, k, rows):
        self.chunks[k] = rows
        self.done.add(k)

    def close(self):
        pass


def _assemble(spec, chunks, path=None):
    """A :class:`SweepResult` from ``{chunk: rows}`` (missing chunks: pending rows)."""
    res = SweepResult(spec.inputs(0, spec.n_points))
    for c in FLOAT_COLUMNS:
        res[c] = np.full(spec.n_points, np.nan)
    for c in INT_COLUMNS:
        res[c] = np.zeros(spec.n_points, dtype=np.int64)
    res["status"][:] = PENDING
    for k, rows in chunks.items():
        start, stop = spec.rows(k)
        for c in FLOAT_COLUMNS + INT_COLUMNS:
            res[c][start:stop] = rows[c]
    res.axes = {**{c: spec.axes[c].copy() for c in INPUT_COLUMNS[:4]},
                "wall": np.array(spec.walls), "mu_w": spec.mu_w.copy()}
    res.shape = spec.shape
    res.settings = dict(spec.settings)
    res.chunk_size = spec.chunk_size
    res.path = path
    res.n_computed = 0
    res.computed_chunks = []
    return res


def load_sweep(path):
    """Read a sweep directory (also while the sweep is running).

    Parameters
    ----------
    path : str or os.PathLike
        The directory given as ``sweep(out=...)`` (or its ``manifest.json``).

    Returns
    -------
    SweepResult
        Column -> 1-D numpy array over all grid points (:data:`COLUMNS`): the input columns
        everywhere; for points not computed yet ``status == -1`` ("pending"), NaN floats and
        zero counts.
    """
    root = os.fspath(path)
    if os.path.basename(root) == MANIFEST:
        root = os.path.dirname(root) or "."
    if not os.path.isfile(os.path.join(root, MANIFEST)):
        raise FileNotFoundError(f"no sweep at {root} (no {MANIFEST})")
    spec = _Spec.from_manifest(_read_manifest(root))
    return _assemble(spec, _chunks_on_disk(root, spec), path=root)


# ----------------------------------------------------------------------- driver


def sweep(theta_deg, *, mu_s=0.38, mu_2=0.64, I0=0.28, wall="rough", mu_w=None,
          half_width=0.05, diameter=0.5e-3, g=9.81, rtol=None, out=None, resume=False,
          threads=None, chunk_size=None, progress=True, client=None):
    """solve_channel scalars over the grid θ × μs × μ2 × I0 × wall (Jop law, Eq. 31).

    Parameters
    ----------
    theta_deg, mu_s, mu_2, I0 : float or array_like
        The axes of the grid (each a scalar or a 1-D array).  Every point gets a row: a
        combination with ``mu_2 <= mu_s`` has status "invalid", a slope outside
        ``(μs, μ2)`` "no_steady_flow", a numerical failure "failed" (never an exception).
    wall : {"rough", "no-slip", "coulomb", "both"} or sequence of them
        The wall axis; ``"coulomb"`` contributes one entry per value of ``mu_w``.
    mu_w : float or array_like, optional
        The Coulomb walls' friction (the μ_w axis); needed with ``"coulomb"`` only.
    half_width, diameter, g : float
        a [m], d [m], gravity [m/s²], as for :func:`~granflow_fast.solve_channel`.
    rtol : float, optional
        As ``solve_channel(rtol=...)``; default as there: 1e-10 no-slip, 5e-9 for the rough
        and Coulomb walls.
    out : path, optional
        Output directory, written chunk by chunk (see the module docstring).  Without it
        the table is only returned.
    resume : bool
        Continue the sweep in ``out`` (same arguments): finished chunks are kept, not
        recomputed.  Without it an existing ``out`` is an error.
    threads : int, optional
        Threads of the compiled loop (default ``numba.get_num_threads()``, i.e.
        NUMBA_NUM_THREADS); restored afterwards.  With ``client``: threads per task
        (default 1).
    chunk_size : int, optional
        Points per chunk (the unit of writing, progress and Dask tasks).  Default: about
        2 s of work; on resume, the stored one.
    progress : bool
        A tqdm progress bar with ETA on stderr.
    client : dask.distributed.Client, optional
        Run each chunk as a task on this cluster (``pip install granflow_fast[distributed]``);
        the results are written by this process and are the same numbers as a local run.

    Returns
    -------
    SweepResult
        Column -> numpy array (:data:`COLUMNS`): ``theta_deg``, ``mu_s``, ``mu_2``, ``I0``,
        ``wall`` (0 rough, 1 no-slip, 2 coulomb), ``mu_w`` (NaN but for Coulomb walls),
        ``status`` (:data:`STATUS`), ``kernel_status``, and
        the solve_channel scalars (``H_star``, ``psi_star``, ``B_max_at_H_star``,
        ``h_bagnold``, ``L_theta``, ``surface_slope``, ``v_max``, ``q``, ``q_paper``,
        ``h_max``, ``w_wall_surface``, ``nfev``, ...), equal bit for bit to those of
        ``solve_channel(..., profiles=False)``, whatever the thread count or chunking.
    """
    axes = {
        "theta_deg": _axis("theta_deg", theta_deg, lo=0.0, hi=90.0),
        "mu_s": _axis("mu_s", mu_s, nonneg=True),
        "mu_2": _axis("mu_2", mu_2, positive=True),
        "I0": _axis("I0", I0, positive=True),
    }
    walls, mu_w_axis = _wall_axis(wall, mu_w)
    settings = {"half_width": check_number("half_width", half_width, positive=True),
                "diameter": check_number("diameter", diameter, positive=True),
                "g": check_number("g", g, positive=True), **_rtols(rtol, walls)}
    if client is not None and threads is None:
        threads = 1
    threads = _threads(threads)
    n_points = int(np.prod([a.size for a in axes.values()])) * len(walls)
    if chunk_size is not None:
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) \
                or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    root = None if out is None else os.fspath(out)
    if resume and root is None:
        raise ValueError("resume=True needs out= (the directory of the sweep to continue)")
    stored_cs = None
    if root is not None and resume and os.path.isfile(os.path.join(root, MANIFEST)):
        stored_cs = int(_read_manifest(root)["chunk_size"])
        if chunk_size is not None and int(chunk_size) != stored_cs:
            raise ValueError(f"{root} was written with chunk_size={stored_cs}, not {chunk_size}")
    cs = stored_cs or (int(chunk_size) if chunk_size is not None
                       else _auto_chunk(walls, threads, n_points))
    spec = _Spec(axes, walls, mu_w_axis, settings, cs)
    # everything is validated: only now touch the disk
    store = (_MemoryStore(spec) if root is None
             else _Store(root, spec, resume, threads, client is not None))
    computed = []
    try:
        pending = [k for k in range(spec.n_chunks) if k not in store.done]
        done_points = spec.n_points - sum(spec.rows(k)[1] - spec.rows(k)[0] for k in pending)
        bar = _progress(progress, spec.n_points, done_points)
        try:
            if client is None:
                for k in pending:
                    start, stop = spec.rows(k)
                    rows = _compute_rows(spec, start, stop, threads)
                    store.write_chunk(k, rows)
                    computed.append(k)
                    bar.update(stop - start)
            else:
                from dask.distributed import as_completed

                run = uuid.uuid4().hex  # task keys unique to this run
                futures = [client.submit(_dask_chunk, spec.payload(), k, threads, pure=False,
                                         key=f"granflow-sweep-{run}-chunk-{k}")
                           for k in pending]
                for fut in as_completed(futures):
                    k, rows = fut.result()
                    store.write_chunk(k, rows)
                    computed.append(k)
                    start, stop = spec.rows(k)
                    bar.update(stop - start)
        finally:
            bar.close()
    finally:
        store.close()
    if root is None:
        res = _assemble(spec, store.chunks)
    else:
        res = load_sweep(root)
    res.n_computed = int(sum(spec.rows(k)[1] - spec.rows(k)[0] for k in computed))
    res.computed_chunks = sorted(computed)
    return res


def _progress(enabled, total, initial):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="pt", desc="sweep", disable=not enabled,
                file=sys.stderr, smoothing=0.1, mininterval=0.5, dynamic_ncols=True)
