"""Disorder ensembles: reproducible, resumable, from one core to a Dask cluster.

Design
------
* A realisation is a pure function of ``(task parameters, seed)``; sample
  ``k`` of an ensemble with master seed ``S`` uses
  ``SeedSequence(S, spawn_key=(k,))`` (:func:`isostat.observables.sample_seed`),
  so any sample can be recomputed alone.
* Samples are grouped in fixed **blocks** of consecutive indices.  A block is
  the unit of work, of checkpointing and of scheduling.
* Reductions are **exact**: per-sample scalars are kept by sample index and
  histograms are integer counts, so merging in any order, on any number of
  workers, after any number of interruptions, gives bit-identical results.
  (No per-sample *fields* — displacement arrays — are ever kept.)
* Executors: ``"auto"`` (the default: this process or a local process pool,
  whichever the work estimate favours), ``"serial"`` (this process),
  ``"processes"`` (always the local pool, one worker per core) and ``"dask"``
  (a ``distributed`` cluster: an existing scheduler address, or a
  ``LocalCluster``).  Dask is an optional
  extra (``pip install isostat[dask]``).
* Parallelism is **across samples**: every worker runs the serial kernels
  (one numba thread; see "Parallel strategy" in :mod:`isostat._kernels`).
  A pool is only worth its start-up (:data:`POOL_START_SECONDS`: spawning
  interpreters that import NumPy, numba and isostat) when the work is larger:
  ``"auto"`` estimates the work first — from the task's
  ``estimated_sample_seconds()`` where it has one, otherwise by timing the
  first block here — and runs small work in this process.  A
  :class:`WorkerPool` is started on first use and can be shared by many
  ensembles (``with WorkerPool(): ...`` makes it the default of every
  :func:`run_ensemble` inside), so a command with many points starts at
  most one pool.
* One engine per command: ``with engine(executor, workers, scheduler):``
  makes every default-executor :func:`run_ensemble` inside run on one local
  pool, one Dask ``LocalCluster`` or one scheduler connection (``isostat
  reproduce --workers N --dask`` wraps all figures in it), so library code and
  figures never pass executor arguments.
* Tasks follow :class:`EnsembleTask`; :func:`check_task` says what a task
  lacks before any work starts.
* Checkpoint/resume: with ``resume_dir`` every finished block is written
  atomically to ``resume_dir/blocks/``; re-running the same command skips
  them.  A manifest guards against resuming with different parameters.

Running on a SLURM/PBS cluster (``dask-jobqueue``)::

    from dask_jobqueue import SLURMCluster           # or PBSCluster
    cluster = SLURMCluster(cores=1, processes=1, memory="4GB", walltime="02:00:00")
    cluster.scale(jobs=64)
    print(cluster.scheduler_address)                  # pass as --scheduler ADDRESS
    # isostat susceptibility --width 2000 --height 2000 --samples 10000 \\
    #     --scheduler tcp://10.0.0.1:8786 --resume run-2000

A lost worker's blocks are recomputed by Dask (``retries``); results are
stored by block index, so nothing is lost or counted twice.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from isostat._validate import check_int, check_real
from isostat.solvers import check_solver, plan

__all__ = [
    "SusceptibilityTask", "DistributionTask", "EnsembleResult", "run_ensemble",
    "default_block_size", "Executor", "WorkerPool", "POOL_START_SECONDS",
    "EnsembleTask", "check_task", "Engine", "engine", "active_engine",
]

Executor = Literal["auto", "serial", "processes", "dask"]
EXECUTORS: tuple[str, ...] = ("auto", "serial", "processes", "dask")
MANIFEST = "manifest.json"


# ---------------------------------------------------------------------------
# The task protocol.


@runtime_checkable
class EnsembleTask(Protocol):
    """What :func:`run_ensemble` needs of a task (one sampled observable).

    A task is a frozen dataclass (picklable: it travels to pool and Dask
    workers) in the module of its physics, with

    * ``name`` — a short stable string (recorded in checkpoints);
    * ``per_sample`` — tuple of field names kept *per sample* (scalars or
      fixed-shape arrays), concatenated in sample order by the merge;
    * ``summed`` — tuple of field names *added* across samples (integer counts
      or other exact reductions only: the merge must not depend on order);
    * ``params() -> dict`` — every parameter that changes a sample, JSON-able
      (checkpoints are matched on it);
    * ``sample(seed) -> dict`` — one realisation from a
      :class:`numpy.random.SeedSequence` (turned into a generator with
      ``np.random.default_rng(seed)``), returning at least every
      ``per_sample`` and ``summed`` field (and optionally ``"solver"``).

    Optionally ``estimated_sample_seconds() -> float`` (decides pool versus
    this process without timing a first block).  :func:`check_task` verifies
    all of this before any work starts.
    """

    name: str
    per_sample: tuple
    summed: tuple

    def params(self) -> dict: ...

    def sample(self, seed) -> dict: ...


#: Field names the merge uses itself (a task must not use them).
_RESERVED_FIELDS = ("index", "solvers")


def check_task(task) -> None:
    """``ValueError`` naming everything ``task`` lacks of :class:`EnsembleTask` (else None).

    Checked without computing a sample: ``name`` is a non-empty string,
    ``per_sample`` and ``summed`` are tuples of distinct field names (not
    overlapping, not the merge's own ``index``/``solvers``), ``params`` and
    ``sample`` are callable and ``params()`` returns a JSON-able dict.
    """
    what = type(task).__name__
    problems = []
    name = getattr(task, "name", None)
    if not isinstance(name, str) or not name:
        problems.append("a 'name' (non-empty str)" if name is None else
                        f"'name' must be a non-empty str, got {name!r}")
    fields = {}
    for attr in ("per_sample", "summed"):
        value = getattr(task, attr, None)
        if value is None:
            problems.append(f"a '{attr}' tuple of field names")
        elif not isinstance(value, tuple) or not all(isinstance(v, str) and v for v in value):
            problems.append(f"'{attr}' must be a tuple of field names (str), got {value!r}")
        else:
            fields[attr] = value
            if len(set(value)) != len(value):
                problems.append(f"'{attr}' names a field twice: {value!r}")
            bad = sorted(set(value) & set(_RESERVED_FIELDS))
            if bad:
                problems.append(f"'{attr}' uses the merge's reserved field name(s) {bad}")
    if len(fields) == 2:
        both = sorted(set(fields["per_sample"]) & set(fields["summed"]))
        if both:
            problems.append(f"field(s) {both} are both per-sample and summed")
        if not fields["per_sample"] and not fields["summed"]:
            problems.append("at least one per-sample or summed field")
    for meth in ("params", "sample"):
        if not callable(getattr(task, meth, None)):
            problems.append(f"a '{meth}()' method")
    if callable(getattr(task, "params", None)):
        try:
            params = task.params()
            if not isinstance(params, dict):
                raise TypeError(f"returned {type(params).__name__}, not a dict")
            json.dumps(params)
        except Exception as exc:  # a task whose params() fails cannot be checkpointed
            problems.append(f"'params()' must return a JSON-able dict ({exc})")
    if problems:
        raise ValueError(f"task {what} is not an EnsembleTask: it needs "
                         + "; ".join(problems) + " (see isostat.ensemble.EnsembleTask)")


# ---------------------------------------------------------------------------
# Tasks: what one sample computes, and how samples combine.


@dataclass(frozen=True)
class SusceptibilityTask:
    """``D_y``, ``D`` of the default boundary shift, per sample (model §5).

    Per-sample fields: ``log10_Dy``, ``log10_D``, ``residual``, ``trusted``.
    """

    width: int
    height: int
    ov: float = 0.0
    p_sym: float = 0.5
    solver: str = "auto"
    name: str = field(default="susceptibility", init=False)

    per_sample = ("log10_Dy", "log10_D", "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        check_solver(self.solver)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "ov": self.ov, "p_sym": self.p_sym,
                "solver": self.solver}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (decides pool versus in-process)."""
        return _estimated_lattice_seconds(self.width, self.height, self.ov, self.solver)

    def sample(self, seed) -> dict:
        from isostat.observables import susceptibility_sample

        s = susceptibility_sample(self.width, self.height, ov=self.ov, p_sym=self.p_sym,
                                  seed=seed, solver=self.solver)
        return {"log10_Dy": s.log10_Dy, "log10_D": s.log10_D, "residual": s.residual,
                "trusted": s.trusted, "solver": s.solver}


@dataclass(frozen=True)
class DistributionTask:
    """Histograms of ``δy`` over the influence cone at chosen heights (``P_h(δy)``).

    Summed fields: integer ``zero``, ``positive``, ``negative``, ``cone_sites``
    counts; per-sample fields: ``log10_cutoff`` (``log10 max |δy|`` of each
    chosen row, the sample's ``δ_M(h)``), ``log10_Dy`` and ``zero_fraction``
    (fraction of the row's cone sites with ``δy == 0``, per sample and height).
    With ``sample_histograms=True`` each sample's own counts are kept as well
    (``sample_positive``, ``sample_negative``, ``sample_cone_sites``), for errors
    bootstrapped over realisations.
    """

    width: int
    height: int
    heights: tuple
    p_sym: float = 0.5
    hist_log10_min: float = -20.0
    hist_log10_max: float | None = None
    bins_per_decade: int = 4
    ov: float = 0.0
    solver: str = "auto"
    sample_histograms: bool = False
    name: str = field(default="distribution", init=False)

    def __post_init__(self) -> None:
        check_solver(self.solver)

    summed = ("zero", "positive", "negative", "cone_sites")

    @property
    def per_sample(self) -> tuple:
        """Per-sample fields; with ``sample_histograms`` also each sample's own
        ``sample_positive`` / ``sample_negative`` counts (heights, nbins + 2) and
        ``sample_cone_sites`` (heights,), so that errors can be bootstrapped over
        realisations (the sites of one realisation are correlated)."""
        base = ("log10_cutoff", "log10_Dy", "zero_fraction", "trusted")
        if self.sample_histograms:
            base += ("sample_positive", "sample_negative", "sample_cone_sites")
        return base

    def params(self) -> dict:
        p = {"width": self.width, "height": self.height, "heights": list(self.heights),
             "p_sym": self.p_sym, "hist_log10_min": self.hist_log10_min,
             "hist_log10_max": self.hist_log10_max, "bins_per_decade": self.bins_per_decade,
             "ov": self.ov, "solver": self.solver}
        if self.sample_histograms:    # only then: older manifests stay valid
            p["sample_histograms"] = True
        return p

    def _with_sample_histograms(self, row: dict) -> dict:
        if self.sample_histograms:
            row["sample_positive"] = np.asarray(row["positive"], dtype=np.int32)
            row["sample_negative"] = np.asarray(row["negative"], dtype=np.int32)
            row["sample_cone_sites"] = np.asarray(row["cone_sites"], dtype=np.int64)
        return row

    def edges(self) -> np.ndarray:
        from isostat.isostatic import histogram_edges

        top = self.hist_log10_max if self.hist_log10_max is not None else max(40.0, 0.03 * self.height)
        return histogram_edges(self.hist_log10_min, top, self.bins_per_decade)

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (decides pool versus in-process)."""
        return _estimated_lattice_seconds(self.width, self.height, self.ov, self.solver)

    def sample(self, seed) -> dict:
        if plan(self.solver, isostatic=self.ov == 0.0).engine != "exact":
            return self._sample_elastic(seed)
        from isostat.isostatic import stream_realisation

        s = stream_realisation(self.width, self.height, p_sym=self.p_sym, seed=seed,
                               hist_heights=self.heights, hist_log10_min=self.hist_log10_min,
                               hist_log10_max=self.hist_log10_max,
                               bins_per_decade=self.bins_per_decade)
        hist = s.histograms
        return self._with_sample_histograms(
            {"zero": hist.zero, "positive": hist.positive, "negative": hist.negative,
             "cone_sites": hist.cone_sites, "log10_cutoff": s.row_log10_max_dy[hist.rows],
             "log10_Dy": s.log10_Dy, "zero_fraction": hist.zero / hist.cone_sites,
             "trusted": True})

    def _sample_elastic(self, seed) -> dict:
        """O_v > 0: full field from the elastic solver, histogrammed like the stream kernel."""
        from isostat.lattice_solve import lattice_response
        from isostat.network import generate_network
        from isostat.observables import histogram_field

        net = generate_network(self.width, self.height, ov=self.ov, p_sym=self.p_sym, seed=seed)
        resp = lattice_response(net, solver=self.solver)
        h = histogram_field(resp.dy, self.width // 2, 1, self.heights, self.edges())
        dy2 = float(np.sum(resp.dy[2:] ** 2))
        return self._with_sample_histograms(
            {**h, "log10_Dy": math.log10(dy2) if dy2 > 0 else -math.inf,
             "zero_fraction": h["zero"] / h["cone_sites"], "trusted": bool(resp.trusted),
             "solver": resp.method})


def _estimated_lattice_seconds(width: int, height: int, ov: float, solver: str) -> float:
    """Seconds per realisation of a W x H lattice network on one core (order of magnitude).

    Exact streaming engine: about 5e7 sites/s (generation + propagation);
    sparse elastic solve: about 1e-5 s per site, growing like N**0.3 (direct
    factorisation fill-in).  Only used to choose in-process versus a pool, so a
    factor of two either way changes nothing that matters.
    """
    sites = float(width) * float(height)
    if ov == 0 and solver in ("auto", "exact"):
        return 2e-8 * sites + 1e-4
    return 1e-5 * sites * (max(sites, 1e4) / 1e4) ** 0.3 + 1e-3


# ---------------------------------------------------------------------------
# Blocks and exact reduction.


def _run_block(task, seed: int, start: int, stop: int, threads: int | None = None) -> dict:
    """Compute samples ``start … stop-1`` in order; return the block's reduction state."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    from isostat.observables import sample_seed

    # Each sample is a one-sample state; the block is their exact merge.
    return _merge(task, [_sample_state(task, k, task.sample(sample_seed(seed, k)))
                         for k in range(start, stop)])


def _sample_state(task, index: int, row: dict) -> dict:
    state: dict[str, Any] = {"index": np.array([index], dtype=np.int64)}
    for key in task.per_sample:
        state[key] = np.array([row[key]])
    for key in task.summed:
        state[key] = np.asarray(row[key])
    state["solvers"] = np.array(str(row.get("solver", "")))
    return state


def _merge(task, states: list[dict]) -> dict:
    """Exact merge: per-sample arrays concatenated in index order, counts added."""
    states = sorted(states, key=lambda s: int(s["index"][0]))
    out: dict[str, Any] = {"index": np.concatenate([s["index"] for s in states])}
    for key in task.per_sample:
        out[key] = np.concatenate([s[key] for s in states])
    for key in task.summed:
        total = np.array(states[0][key], copy=True)
        for s in states[1:]:
            total = total + s[key]
        out[key] = total
    solvers = set()
    for s in states:
        solvers |= set(str(s["solvers"]).split(",")) - {""}
    out["solvers"] = np.array(",".join(sorted(solvers)))
    return out


def default_block_size(samples: int) -> int:
    """Block size from the sample count only (never from the worker count).

    About 64 blocks per run, at most 32 samples a block: small enough that an
    interruption loses little and the load balances over many workers.
    """
    return max(1, min(32, math.ceil(samples / 64)))


@dataclass(frozen=True)
class EnsembleResult:
    """Merged reduction of a finished ensemble.

    Attributes
    ----------
    task : SusceptibilityTask or DistributionTask
    samples, seed : int
    data : dict of ndarray
        ``index`` (samples,), the task's per-sample fields (samples, …) and
        summed fields.
    seconds : float
        Wall time of this invocation (blocks computed now only).
    computed_blocks, resumed_blocks : int
    executor : str
    provenance : dict
    checkpoint_notes : tuple of str
        One line per stored block or manifest that was rejected and recomputed.
    """

    task: Any
    samples: int
    seed: int
    data: dict
    seconds: float
    computed_blocks: int
    resumed_blocks: int
    executor: str
    provenance: dict
    checkpoint_notes: tuple = ()

    def save(self, path: str | os.PathLike) -> None:
        """Write ``path.npz`` (arrays) and ``path.json`` (parameters, provenance)."""
        import io as _io

        from isostat.io import atomic_write_bytes

        path = Path(path)
        buf = _io.BytesIO()
        np.savez_compressed(buf, **{k: np.asarray(v) for k, v in self.data.items()})
        atomic_write_bytes(path.with_suffix(".npz"), buf.getvalue())
        meta = {"format": "isostat.ensemble/1", "task": self.task.name,
                "params": self.task.params(), "samples": self.samples, "seed": self.seed,
                "seconds": self.seconds, "executor": self.executor, **self.provenance}
        atomic_write_bytes(path.with_suffix(".json"), json.dumps(meta, indent=1).encode())


# ---------------------------------------------------------------------------
# Checkpoints that cannot lie.
#
# A resume directory holds ``manifest.json`` (task, parameters, master seed,
# package version), ``lock`` (held with ``flock`` for the whole run: one run
# per directory) and ``blocks/block_<start>-<stop>.npz``.  Every block carries
# its own record (task, parameters, seed, sample range, version) and a SHA-256
# of its arrays, and is verified on load.  Blocks are reused *by their sample
# indices*, not by position in a block layout, so a run with more samples
# reuses every stored block inside ``range(samples)`` and computes only the
# missing indices; the exact merge makes that bit-identical to a fresh run.
# A block that fails any check is reported by file name, moved to
# ``rejected/`` and its samples are recomputed: it is never merged.

VersionPolicy = Literal["recompute", "refuse"]
BLOCK_FORMAT = "isostat.block/2"
_BLOCK_NAME = re.compile(r"^block_(\d{10})-(\d{10})\.npz$")


class CheckpointWarning(UserWarning):
    """A stored block or manifest was rejected (and its samples recomputed)."""


def _manifest(task, samples: int, seed: int, block_size: int) -> dict:
    from isostat import __version__

    # ``samples`` and ``block_size`` are recorded for the reader but not compared:
    # blocks are reused by their sample indices, so either may change on resume.
    return {"format": "isostat.ensemble-run/2", "task": task.name,
            "params": _jsonable(task.params()), "seed": seed, "samples": samples,
            "block_size": block_size, "isostat_version": __version__}


def _jsonable(obj):
    return json.loads(json.dumps(obj))


def _block_path(root: Path, start: int, stop: int) -> Path:
    return root / "blocks" / f"block_{start:010d}-{stop:010d}.npz"


def _checksum(state: dict) -> str:
    """SHA-256 over every array (name, dtype, shape, bytes) in name order."""
    import hashlib

    h = hashlib.sha256()
    for key in sorted(state):
        a = np.ascontiguousarray(state[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _block_record(task, seed: int, state: dict) -> dict:
    from isostat import __version__

    index = state["index"]
    return {"format": BLOCK_FORMAT, "task": task.name, "params": _jsonable(task.params()),
            "seed": seed, "start": int(index[0]), "stop": int(index[-1]) + 1,
            "isostat_version": __version__, "sha256": _checksum(state)}


def _save_block(root: Path, state: dict, task=None, seed: int | None = None) -> None:
    import io as _io

    from isostat.io import atomic_write_bytes

    record = _block_record(task, seed, state)
    buf = _io.BytesIO()
    np.savez(buf, **state, _record=np.array(json.dumps(record)))
    atomic_write_bytes(_block_path(root, record["start"], record["stop"]), buf.getvalue())


def _load_block(path: Path, task=None, seed: int | None = None) -> dict:
    """Read and verify one block; ``ValueError`` saying what is wrong with it.

    Checked: readable ``.npz`` without pickles, the record's format, task,
    parameters, seed and package version against this run, the SHA-256 of the
    arrays, the sample indices (consecutive, matching the record and the file
    name) and that every per-sample field has one entry per index.
    """
    from isostat import __version__

    try:
        with np.load(path, allow_pickle=False) as data:
            state = {k: data[k].copy() for k in data.files}
    except Exception as exc:  # zip, npy header, truncation: all mean "unreadable"
        what = "not an .npz archive" if "pickle" in str(exc) else f"{type(exc).__name__}: {exc}"
        raise ValueError(f"unreadable ({what})") from None
    try:
        record = json.loads(str(state.pop("_record")))
    except (KeyError, ValueError):
        raise ValueError("no block record (not written by this version of isostat)") from None
    if not isinstance(record, dict) or record.get("format") != BLOCK_FORMAT:
        raise ValueError(f"unknown block format {record.get('format')!r}"
                         if isinstance(record, dict) else "malformed block record")
    if task is not None:
        if record.get("task") != task.name or record.get("params") != _jsonable(task.params()):
            raise ValueError(f"foreign block: task {record.get('task')!r} with parameters "
                             f"{record.get('params')}")
        if record.get("seed") != seed:
            raise ValueError(f"foreign block: master seed {record.get('seed')}, this run {seed}")
    if record.get("isostat_version") != __version__:
        raise ValueError(f"written by isostat {record.get('isostat_version')}, this is "
                         f"{__version__}")
    if record.get("sha256") != _checksum(state):
        raise ValueError("checksum mismatch (corrupt or edited)")
    index = state.get("index")
    start, stop = record.get("start"), record.get("stop")
    if (index is None or index.ndim != 1 or not isinstance(start, int)
            or not isinstance(stop, int) or stop <= start
            or not np.array_equal(index, np.arange(start, stop))):
        raise ValueError("sample indices are not the recorded consecutive range")
    m = _BLOCK_NAME.match(path.name)
    if m is None or (int(m.group(1)), int(m.group(2))) != (start, stop):
        raise ValueError(f"holds samples {start}..{stop - 1}, not the ones its name says "
                         f"(a copied or renamed block)")
    if task is not None:
        for key in task.per_sample:
            if key not in state or len(state[key]) != stop - start:
                raise ValueError(f"field {key!r} missing or of the wrong length")
        for key in task.summed:
            if key not in state:
                raise ValueError(f"field {key!r} missing")
    return state


class _ResumeLock:
    """An exclusive ``flock`` on ``root/lock``, held for one run.

    The file records the holder (pid, host, command, start time) so that a
    second run can say who owns the directory.  Where ``fcntl`` is missing
    (Windows) the directory is not locked.
    """

    def __init__(self, root: Path) -> None:
        self.path = root / "lock"
        self._fh = None

    def acquire(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return
        import platform
        import sys

        fh = open(self.path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise ValueError(f"resume directory {self.path.parent} is in use by another run "
                             f"({holder}); wait for it or use another directory") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {platform.node()}, command {' '.join(sys.argv)!r}, "
                 f"since {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}")
        fh.flush()
        self._fh = fh

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()           # closing the file releases the flock
            self._fh = None


def _reject(root: Path, path: Path, reason: str, notes: list) -> None:
    """Move a bad file to ``root/rejected/`` and report it."""
    dest = root / "rejected"
    dest.mkdir(exist_ok=True)
    try:
        os.replace(path, dest / path.name)
    except OSError:
        pass
    msg = f"{path}: {reason}; moved to rejected/, its samples are recomputed"
    notes.append(msg)
    warnings.warn(msg, CheckpointWarning, stacklevel=3)


def _open_resume_dir(resume_dir, manifest: dict, *, force: bool = False,
                     on_version_change: VersionPolicy = "recompute",
                     notes: list | None = None) -> Path:
    """Check (or write) the manifest of ``resume_dir``; the caller holds the lock.

    ``force`` discards every stored block.  A manifest from another package
    version either discards the blocks (``"recompute"``) or raises
    (``"refuse"``).  Different task, parameters or seed always raise.
    """
    from isostat.io import atomic_write_bytes

    notes = [] if notes is None else notes
    root = Path(resume_dir)
    blocks = root / "blocks"
    mpath = root / MANIFEST
    discard = force
    if mpath.exists() and not force:
        try:
            old = json.loads(mpath.read_text())
            if not isinstance(old, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"{mpath}: invalid manifest ({exc}); remove it or the directory, "
                             f"or run with --force to start afresh") from None
        keys = ("task", "params", "seed")
        if any(old.get(k) != manifest[k] for k in keys):
            raise ValueError(f"resume directory {root} holds a run with different parameters "
                             f"({old.get('task')} {old.get('params')}, seed={old.get('seed')}); "
                             f"use another directory, or --force to overwrite it")
        # An older checkpoint format is another version's too (its blocks carry no record).
        if old.get("isostat_version") != manifest["isostat_version"] or \
                old.get("format") != manifest["format"]:
            if on_version_change == "refuse":
                raise ValueError(f"resume directory {root} was written by isostat "
                                 f"{old.get('isostat_version')}, this is "
                                 f"{manifest['isostat_version']}; its blocks would be "
                                 f"recomputed (--on-version-change recompute) or use --force")
            msg = (f"{mpath}: written by isostat {old.get('isostat_version')} (format "
                   f"{old.get('format')}), this is {manifest['isostat_version']} (format "
                   f"{manifest['format']}): every stored block is recomputed")
            notes.append(msg)
            warnings.warn(msg, CheckpointWarning, stacklevel=3)
            discard = True
    if discard and blocks.is_dir():
        for p in blocks.iterdir():
            if _BLOCK_NAME.match(p.name) or p.name.startswith("block_"):
                p.unlink()
    blocks.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(mpath, json.dumps(manifest, indent=1).encode())
    return root


def _stored_blocks(root: Path, task, seed: int, samples: int, notes: list) -> dict[int, dict]:
    """Every verified block lying inside ``range(samples)``, keyed by start; no overlaps."""
    found = []
    for path in sorted((root / "blocks").iterdir()):
        if not path.name.startswith("block_"):
            continue                      # e.g. our own temporary files
        try:
            state = _load_block(path, task, seed)
        except ValueError as exc:
            _reject(root, path, str(exc), notes)
            continue
        found.append((int(state["index"][0]), int(state["index"][-1]) + 1, path, state))
    accepted: dict[int, dict] = {}
    covered_to = 0
    # Longest first at equal start; a block overlapping an accepted one is a duplicate.
    for start, stop, path, state in sorted(found, key=lambda b: (b[0], -b[1])):
        if stop > samples:
            continue                      # beyond this run: kept for a larger one
        if start < covered_to:
            _reject(root, path, f"duplicates samples {start}..{stop - 1} of another block", notes)
            continue
        accepted[start] = state
        covered_to = stop
    return accepted


def _missing_blocks(samples: int, block_size: int, stored: dict[int, dict]) -> list:
    """Blocks of at most ``block_size`` covering the indices no stored block holds."""
    spans = sorted((s, int(st["index"][-1]) + 1) for s, st in stored.items())
    out, pos = [], 0
    for start, stop in spans + [(samples, samples)]:
        out += [(s, min(start, s + block_size)) for s in range(pos, start, block_size)]
        pos = max(pos, stop)
    return out


def run_ensemble(task, samples: int, seed: int = 0, *, executor: Executor = "auto",
                 workers: int | None = None, scheduler: str | None = None,
                 resume_dir: str | os.PathLike | None = None, block_size: int | None = None,
                 progress: bool = False, dask_retries: int = 3,
                 pool: WorkerPool | None = None, force: bool = False,
                 on_version_change: VersionPolicy = "recompute",
                 scheduler_timeout: float = 10.0) -> EnsembleResult:
    """Run ``samples`` realisations of ``task`` and merge them exactly.

    Parameters
    ----------
    task : EnsembleTask
        Checked by :func:`check_task` before any work.
    samples : int
        Number of disorder realisations (>= 1).
    seed : int
        Master seed (>= 0).
    executor : {"auto", "serial", "processes", "dask"}
        Inside ``with engine(...)`` the default ``"auto"`` (with no explicit
        ``workers``, ``scheduler`` or ``pool``) means the engine's executor:
        that is how ``isostat reproduce --workers N --dask`` reaches every
        figure's ensembles.  Otherwise ``"auto"`` runs on ``workers`` local
        processes (default: all cores) when the estimated work is worth
        starting a pool, in this process otherwise; ``"processes"`` always
        uses the pool; ``"dask"`` connects to ``scheduler`` (an address) or
        starts a ``LocalCluster`` with ``workers`` single-threaded workers.
    resume_dir : path, optional
        Checkpoint directory, locked for the run: finished blocks are verified
        and skipped on a re-run (also with a larger ``samples``: only the new
        indices are computed); a block that fails verification is reported
        (:class:`CheckpointWarning`, and in ``EnsembleResult.checkpoint_notes``)
        and recomputed.
    force : bool
        Discard every stored block of ``resume_dir`` and recompute.
    on_version_change : {"recompute", "refuse"}
        What to do with blocks written by another isostat version.
    scheduler_timeout : float
        Seconds to wait for the Dask scheduler at ``scheduler``.
    block_size : int, optional
        Samples per block (default :func:`default_block_size`).
    progress : bool or callable
        ``True``: progress bar (rate, ETA) on stderr.  A callable
        ``progress(done, total)`` is called after every finished block, once
        the block is checkpointed (an exception it raises stops the run; the
        finished blocks stay in ``resume_dir``).
    pool : WorkerPool, optional
        Local pool to use with ``"auto"`` and ``"processes"`` (default: the innermost
        ``with WorkerPool()`` block, or a pool of this call's own, started
        only if the work is worth it).

    Returns
    -------
    EnsembleResult
        Identical (bit for bit) for any executor, worker count and resumption.
    """
    samples = check_int("samples", samples, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be 'auto', 'serial', 'processes' or 'dask', "
                         f"got {executor!r}")
    if workers is not None:
        workers = check_int("workers", workers, minimum=1)
    if not (isinstance(progress, bool) or callable(progress)):
        raise ValueError(f"progress must be a bool or a callable(done, total), got {progress!r}")
    check_task(task)
    client = None
    eng = active_engine()
    if eng is not None and len(_ACTIVE_POOLS) > eng._pools_below:
        eng = None                   # an inner ``with WorkerPool()`` block wins
    if eng is not None and pool is None and workers is None and scheduler is None:
        # The innermost ``with engine(...)`` decides where default-executor work runs.
        if executor == "auto":
            executor = eng.executor
            if executor == "dask":
                client = eng.client()
            else:
                pool = eng.pool
        elif executor == "dask" and eng.executor == "dask":
            client = eng.client()
        elif executor == "processes" and eng.pool is not None:
            pool = eng.pool
    block_size = default_block_size(samples) if block_size is None else check_int(
        "block_size", block_size, minimum=1)
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ValueError("executor 'dask' needs the optional dependency: "
                             "pip install 'isostat[dask]'") from None
    scheduler_timeout = check_real("scheduler_timeout", scheduler_timeout, 0.0,
                                   strict_minimum=True)
    if on_version_change not in ("recompute", "refuse"):
        raise ValueError(f"on_version_change must be 'recompute' or 'refuse', "
                         f"got {on_version_change!r}")
    if resume_dir is not None and str(resume_dir) == "":
        raise ValueError("resume_dir must be a directory path, got an empty string")
    lock = None
    try:
        if resume_dir is not None:
            from isostat.io import check_output_dir

            root = check_output_dir(resume_dir, "resume")
            root.mkdir(parents=True, exist_ok=True)
            lock = _ResumeLock(root)
            lock.acquire()
        return _run_locked(task, samples, seed, executor, workers, scheduler,
                           None if lock is None else root, block_size, progress, dask_retries,
                           pool, force, on_version_change, scheduler_timeout, client)
    finally:
        if lock is not None:
            lock.release()


def _run_locked(task, samples, seed, executor, workers, scheduler, root, block_size, progress,
                dask_retries, pool, force, on_version_change,
                scheduler_timeout, client=None) -> EnsembleResult:
    from isostat._progress import Progress
    from isostat.io import provenance

    notes: list[str] = []
    states: dict[int, dict] = {}
    if root is not None:
        _open_resume_dir(root, _manifest(task, samples, seed, block_size), force=force,
                         on_version_change=on_version_change, notes=notes)
        states = _stored_blocks(root, task, seed, samples, notes)
    pending = _missing_blocks(samples, block_size, states)
    resumed = len(states)
    t0 = time.perf_counter()
    callback = progress if callable(progress) else None
    with Progress(samples, "samples", enabled=progress is True) as bar:
        bar.update(sum(len(s["index"]) for s in states.values()))

        def finished(state):
            start = int(state["index"][0])
            if start in states:           # a duplicate (e.g. a retried Dask task): ignore
                return
            states[start] = state
            if root is not None:
                _save_block(root, state, task, seed)
            bar.update(len(state["index"]))
            if callback is not None:      # after the checkpoint: a raising callback loses nothing
                callback(bar.done, samples)

        if executor == "dask":
            _run_dask(task, seed, pending, workers, scheduler, finished, dask_retries,
                      scheduler_timeout, client=client)
        elif executor == "serial" or workers == 1:
            for start, stop in pending:
                finished(_run_block(task, seed, start, stop))
        else:
            active = pool if pool is not None else _ACTIVE_POOLS[-1] if _ACTIVE_POOLS else None
            if active is not None and workers is not None and workers != active.workers:
                active = None        # an explicit worker count other than the shared pool's
            own = active is None
            if own:
                active = WorkerPool(workers)
            try:
                if executor == "auto":
                    _run_adaptive(task, seed, pending, active, finished)
                elif len(pending) == 1:
                    finished(_run_block(task, seed, *pending[0]))
                else:
                    _run_on_pool(task, seed, pending, active, finished)
            finally:
                if own:
                    active.close()
    seconds = time.perf_counter() - t0
    data = _merge(task, list(states.values()))
    # The merged set must be exactly range(samples), each index once (never a silent mix).
    if not np.array_equal(data["index"], np.arange(samples)):
        raise RuntimeError(f"internal error: merged sample indices are not 0..{samples - 1} "
                           f"exactly once ({len(data['index'])} indices)")
    result = EnsembleResult(task, samples, seed, data, seconds, len(pending), resumed,
                            executor, provenance(), tuple(notes))
    if root is not None:
        result.save(root / "result")
    return result


def _worker_init() -> None:
    # One process per core: numba's own threads would only oversubscribe the cores.
    os.environ["NUMBA_NUM_THREADS"] = "1"
    _die_with_parent()


#: Seconds between two looks of the portable parent watch.
PARENT_POLL_SECONDS = 0.25


def _die_with_parent() -> None:
    """Make this (worker) process exit as soon as its parent is gone, however it ended.

    A SIGKILLed or SIGTERMed parent runs no clean-up, so its pool workers would
    live on, holding memory and the parent's stdout (a pipeline reading it
    would wait forever).  Two guards: on Linux ``prctl(PR_SET_PDEATHSIG,
    SIGKILL)``, immediate even inside a compiled kernel that holds the GIL;
    everywhere a daemon thread that polls ``os.getppid()`` (a re-parented
    orphan sees another parent pid).  PDEATHSIG fires when the *thread* that
    started the worker ends, so pools must be created from a long-lived
    thread (the main thread here).
    """
    import threading

    parent = os.getppid()
    if parent <= 1:                       # already orphaned before we got here
        os._exit(1)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent:            # the parent died while we armed the guard
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="isostat-parent-watch", daemon=True).start()


#: Wall time to start the local pool: spawn interpreters that import NumPy, numba
#: and isostat and load the cached kernels (0.8-1.1 s measured on the 2-core
#: development machine, more while it is busy).
POOL_START_SECONDS = 1.5
#: Per-run cost of shipping blocks to a started pool and collecting them.
POOL_DISPATCH_SECONDS = 0.05

#: Pools made the default by ``with WorkerPool():`` (innermost last).
_ACTIVE_POOLS: list = []


class WorkerPool:
    """A local process pool, started on first use and shared by many ensembles.

    Workers are spawned interpreters (numba's thread pool is not fork-safe),
    each running the serial kernels with one numba thread.  Used as a context
    manager it becomes the default pool of every :func:`run_ensemble` inside,
    so a command that computes many points (a figure, a sweep) starts at most
    one pool; it is shut down on exit.

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: all cores).

    Examples
    --------
    >>> with WorkerPool(workers=2) as pool:      # doctest: +SKIP
    ...     for H in (50, 100):
    ...         run_ensemble(SusceptibilityTask(H, H), 64, seed=1)
    """

    def __init__(self, workers: int | None = None):
        self.workers = (check_int("workers", workers, minimum=1) if workers is not None
                        else os.cpu_count() or 1)
        self._executor = None

    @property
    def started(self) -> bool:
        return self._executor is not None

    def executor(self):
        """The ``concurrent.futures`` executor, started now if it is not yet."""
        if self._executor is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self._executor = ProcessPoolExecutor(max_workers=self.workers,
                                                 mp_context=mp.get_context("spawn"),
                                                 initializer=_worker_init)
        return self._executor

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def __enter__(self) -> WorkerPool:
        _ACTIVE_POOLS.append(self)
        return self

    def __exit__(self, *exc) -> None:
        _ACTIVE_POOLS.remove(self)
        self.close()


#: Engines made the default by ``with engine(...):`` (innermost last).
_ACTIVE_ENGINES: list = []


class Engine:
    """Where every default-executor :func:`run_ensemble` inside ``with engine(...)`` runs.

    Made by :func:`engine`; one per command (e.g. a whole ``isostat
    reproduce``), so a local pool, a ``LocalCluster`` or a scheduler
    connection is set up at most once for all the ensembles of all figures.

    Attributes
    ----------
    executor : {"auto", "serial", "processes", "dask"}
    workers : int or None
    scheduler : str or None
    pool : WorkerPool or None
        The shared local pool (executors ``"auto"`` and ``"processes"``),
        started on first use; ``"auto"`` keeps its cost estimate (small work
        stays in this process).
    """

    def __init__(self, executor: Executor = "auto", workers: int | None = None,
                 scheduler: str | None = None, scheduler_timeout: float = 10.0):
        if executor not in EXECUTORS:
            raise ValueError(f"executor must be 'auto', 'serial', 'processes' or 'dask', "
                             f"got {executor!r}")
        if workers is not None:
            workers = check_int("workers", workers, minimum=1)
        if scheduler is not None:
            if not isinstance(scheduler, str) or not scheduler.strip():
                raise ValueError(f"scheduler must be an address such as tcp://HOST:8786, "
                                 f"got {scheduler!r}")
            if executor == "auto":
                executor = "dask"
            elif executor != "dask":
                raise ValueError(f"a scheduler address needs executor 'dask', got "
                                 f"executor {executor!r}")
        if executor == "dask":
            try:
                import distributed  # noqa: F401
            except ImportError:
                raise ValueError("executor 'dask' needs the optional dependency: "
                                 "pip install 'isostat[dask]'") from None
        self.executor = executor
        self.workers = workers
        self.scheduler = scheduler
        self.scheduler_timeout = check_real("scheduler_timeout", scheduler_timeout, 0.0,
                                            strict_minimum=True)
        self.pool = WorkerPool(workers) if executor in ("auto", "processes") else None
        self._client = None
        self._cluster = None
        self._pools_below = 0        # len(_ACTIVE_POOLS) once entered (inner pools win)

    def client(self):
        """The Dask client: a ``LocalCluster`` started, or the scheduler connected, once."""
        if self.executor != "dask":
            raise ValueError(f"engine executor is {self.executor!r}, not 'dask'")
        if self._client is None:
            self._client, self._cluster = _dask_client(self.workers, self.scheduler,
                                                       self.scheduler_timeout)
        return self._client

    @property
    def started(self) -> bool:
        """Whether a pool, cluster or connection exists now."""
        return self._client is not None or (self.pool is not None and self.pool.started)

    def describe(self) -> str:
        if self.executor == "dask":
            return (f"dask scheduler {self.scheduler}" if self.scheduler else
                    f"dask LocalCluster ({self.workers or os.cpu_count() or 1} workers)")
        if self.executor == "serial":
            return "this process"
        n = self.pool.workers
        return (f"local pool of {n} worker{'s' * (n != 1)}"
                + (" when the work is worth it" if self.executor == "auto" else ""))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def active_engine() -> Engine | None:
    """The innermost engine of ``with engine(...)``, or None."""
    return _ACTIVE_ENGINES[-1] if _ACTIVE_ENGINES else None


@contextmanager
def engine(executor: Executor = "auto", workers: int | None = None,
           scheduler: str | None = None, *, scheduler_timeout: float = 10.0):
    """Run every default-executor :func:`run_ensemble` inside on one engine.

    ``isostat reproduce --workers N [--dask | --scheduler ADDR]`` wraps all its
    figures in one ``with engine(...)``, so no figure passes executor arguments.

    Parameters
    ----------
    executor : {"auto", "serial", "processes", "dask"}
        ``"auto"``: a local pool of ``workers`` processes (default: all cores),
        used when the work estimate says it pays (small ensembles stay in this
        process); ``"processes"``: always that pool; ``"serial"``: this
        process; ``"dask"``: a ``LocalCluster`` of ``workers`` single-threaded
        workers started once on first use, or the scheduler at ``scheduler``
        (connected once, now, so a wrong address fails before any work).
    workers : int, optional
    scheduler : str, optional
        A Dask scheduler address (implies ``executor="dask"``).
    scheduler_timeout : float

    Yields
    ------
    Engine

    Examples
    --------
    >>> with engine(workers=2):                    # doctest: +SKIP
    ...     run_ensemble(SusceptibilityTask(50, 50), 64, seed=1)
    """
    eng = Engine(executor, workers, scheduler, scheduler_timeout)
    try:
        if eng.scheduler is not None:
            eng.client()
        _ACTIVE_ENGINES.append(eng)
        if eng.pool is not None:
            _ACTIVE_POOLS.append(eng.pool)
        eng._pools_below = len(_ACTIVE_POOLS)
        try:
            yield eng
        finally:
            _ACTIVE_ENGINES.remove(eng)
            if eng.pool is not None:
                _ACTIVE_POOLS.remove(eng.pool)
    finally:
        eng.close()


def _pool_pays(seconds_per_sample: float, samples_left: int, pool: WorkerPool) -> bool:
    """Whether ``samples_left`` samples finish sooner on ``pool`` than in this process."""
    if pool.workers <= 1 or samples_left <= 1:
        return False
    here = seconds_per_sample * samples_left
    start = 0.0 if pool.started else POOL_START_SECONDS
    return start + POOL_DISPATCH_SECONDS + here / min(pool.workers, samples_left) < here


def _run_adaptive(task, seed, pending, pool: WorkerPool, finished) -> None:
    """Run ``pending`` blocks here or on ``pool``, whichever the work estimate favours.

    The estimate is the task's ``estimated_sample_seconds()`` if it has one;
    otherwise the first block is run here and timed.  Where a block runs never
    changes the result (the merge is exact).
    """
    pending = list(pending)
    estimate = getattr(task, "estimated_sample_seconds", None)
    if estimate is not None:
        per_sample = float(estimate())
    elif pending:
        start, stop = pending.pop(0)
        t0 = time.perf_counter()
        finished(_run_block(task, seed, start, stop))
        per_sample = (time.perf_counter() - t0) / (stop - start)
    n_left = sum(stop - start for start, stop in pending)
    if not pending or not _pool_pays(per_sample, n_left, pool):
        for start, stop in pending:
            finished(_run_block(task, seed, start, stop))
        return
    _run_on_pool(task, seed, pending, pool, finished)


def _run_on_pool(task, seed, pending, pool: WorkerPool, finished) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    executor = pool.executor()
    futures = {executor.submit(_run_block, task, seed, start, stop, 1) for start, stop in pending}
    try:
        while futures:
            done, futures = wait(futures, return_when=FIRST_COMPLETED)
            for fut in done:
                finished(fut.result())
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _connect_dask(scheduler: str, timeout: float):
    """A ``Client`` of the scheduler at ``scheduler``, or ``ConnectionError`` in one line.

    A refused port, an unreachable host and a service that accepts the
    connection but never speaks the Dask protocol all end after ``timeout``
    seconds (the handshake is bounded by the same timeout).
    """
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    import dask
    from distributed import Client
    from distributed.comm import connect

    async def probe() -> None:
        # distributed bounds the TCP connect but not the handshake read that follows:
        # a silent service would hang Client() for ever, so the whole exchange is bounded.
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout)
        await comm.close()

    _refused_fast(scheduler, timeout)
    try:
        with ThreadPoolExecutor(1) as ex:       # a fresh event loop, even inside a running one
            ex.submit(asyncio.run, probe()).result()
        with dask.config.set({"distributed.comm.timeouts.connect": f"{timeout}s"}):
            return Client(scheduler, timeout=timeout)
    except Exception as exc:  # refused, unreachable, silent or not speaking the protocol
        what = " ".join(str(exc).split()) or type(exc).__name__
        raise ConnectionError(f"no Dask scheduler answered at {scheduler!r} within {timeout:g} s "
                              f"(refused, unreachable or not a Dask scheduler: {what}); "
                              f"check --scheduler, or raise --scheduler-timeout") from None


def _refused_fast(scheduler: str, timeout: float) -> None:
    """A refused TCP port fails at once (distributed would retry it until the timeout)."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    if url.scheme != "tcp":
        return
    try:
        host, port = url.hostname, url.port
    except ValueError:
        raise ConnectionError(f"not a scheduler address: {scheduler!r} (expected "
                              f"tcp://HOST:PORT)") from None
    if not host or port is None:
        raise ConnectionError(f"not a scheduler address: {scheduler!r} (expected tcp://HOST:PORT)")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        raise ConnectionError(f"no Dask scheduler at {scheduler!r}: connection refused; check "
                              f"--scheduler") from None
    except OSError:
        return          # unreachable, DNS, timeout: distributed reports it within the timeout


def _run_dask(task, seed, pending, workers, scheduler, finished, retries,
              timeout: float = 10.0, client=None) -> None:
    if client is not None:           # an engine's client: shared, closed by the engine
        _submit_dask(client, task, seed, pending, finished, retries)
        return
    client, cluster = _dask_client(workers, scheduler, timeout)
    try:
        _submit_dask(client, task, seed, pending, finished, retries)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dask_client(workers, scheduler, timeout):
    """``(client, cluster)``: a new ``LocalCluster`` (scheduler None) or a connection."""
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None,
                               env={"NUMBA_NUM_THREADS": "1"})
        client = Client(cluster)
    else:
        client = _connect_dask(scheduler, timeout)
    return client, cluster


def _submit_dask(client, task, seed, pending, finished, retries) -> None:
    from distributed import as_completed

    futures = [client.submit(_run_block, task, seed, start, stop, 1, pure=False,
                             retries=retries, key=f"isostat-block-{seed}-{start}-{stop}-"
                                                  f"{os.getpid()}-{time.time_ns()}")
               for start, stop in pending]
    try:
        for fut in as_completed(futures):
            finished(fut.result())
    except BaseException:
        for fut in futures:          # a shared client outlives this ensemble: free its work
            fut.cancel()
        raise
