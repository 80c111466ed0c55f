"""Disorder ensembles: reproducible, resumable, from one core to a Dask cluster.

Design
------
* A realisation is a pure function of ``(task parameters, seed)``; sample
  ``k`` of an ensemble with master seed ``S`` uses
  ``SeedSequence(S, spawn_key=(k,))`` (:func:`isostat._random.sample_seed`),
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
  (one numba thread; see "Parallel strategy" in :mod:`isostat.lattice._kernels`).
  A pool is only worth its start-up (:data:`isostat.ensemble.executors.POOL_START_SECONDS`: spawning
  interpreters that import NumPy, numba and isostat) when the work is larger:
  ``"auto"`` estimates the work first — from the task's
  ``estimated_sample_seconds()`` where it has one, otherwise by timing the
  first block here — and runs small work in this process.  A
  :class:`WorkerPool` is started on first use and can be shared by many
  ensembles (``run_ensemble(..., pool=pool)``), so a command with many points
  starts at most one pool.
* Settings travel in one frozen, validated :class:`EnsembleOptions`.  One
  rule says which apply: an explicit ``options`` argument is used as given;
  without one, the innermost ``with engine(...)`` block's options (and its
  shared pool / Dask client) apply; without either, ``EnsembleOptions()``.
  ``resume_dir`` is not a setting but a per-call argument: where *this*
  ensemble's checkpoints live.
* One engine per command: ``with engine(EnsembleOptions(workers=N)):``
  makes every :func:`run_ensemble` inside that passes no ``options`` run on
  one local pool, one Dask ``LocalCluster`` or one scheduler connection
  (``isostat reproduce --workers N --dask`` wraps all figures in it), so
  library code and figures never pass executor settings.
* Tasks follow :class:`isostat.ensemble.task.EnsembleTask` and live beside
  their physics, not here (e.g. :class:`isostat.lattice.observables.SusceptibilityTask`,
  :class:`isostat.packing.jamming.IsotropicPackingTask`);
  :func:`isostat.ensemble.task.check_task` says what a task lacks before any
  work starts.  The exact merge of blocks is :mod:`isostat.ensemble.task`'s,
  the executors are in :mod:`isostat.ensemble.executors` and the checkpoints
  in :mod:`isostat.ensemble.checkpoint`; this module runs them.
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

import io
import json
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from isostat._progress import Progress
from isostat._validate import check_int, check_real
from isostat.ensemble.checkpoint import (VersionPolicy, _manifest, _missing_blocks,
                                         _open_resume_dir, _ResumeLock, _save_block,
                                         _stored_blocks)
from isostat.ensemble.executors import (WorkerPool, _close_cluster, _dask_client, _run_adaptive, _run_dask,
                                        _run_on_pool)
from isostat.ensemble.task import _merge, _run_block, check_task, default_block_size
from isostat.io import atomic_write_bytes, check_output_dir, provenance

__all__ = ["EnsembleOptions", "EnsembleResult", "run_ensemble", "Executor", "EXECUTORS",
           "Engine", "engine", "active_engine", "current_options"]

Executor = Literal["auto", "serial", "processes", "dask"]
EXECUTORS: tuple[str, ...] = ("auto", "serial", "processes", "dask")


@dataclass(frozen=True)
class EnsembleResult:
    """Merged reduction of a finished ensemble.

    Attributes
    ----------
    task : EnsembleTask
        The task that was run (any :class:`isostat.ensemble.task.EnsembleTask`, e.g.
        :class:`isostat.lattice.observables.SusceptibilityTask`).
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
        path = Path(path)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: np.asarray(v) for k, v in self.data.items()})
        atomic_write_bytes(path.with_suffix(".npz"), buf.getvalue())
        meta = {"format": "isostat.ensemble.engine/1", "task": self.task.name,
                "params": self.task.params(), "samples": self.samples, "seed": self.seed,
                "seconds": self.seconds, "executor": self.executor, **self.provenance}
        atomic_write_bytes(path.with_suffix(".json"), json.dumps(meta, indent=1).encode())



@dataclass(frozen=True)
class EnsembleOptions:
    """How an ensemble runs: executor, workers, blocks, progress, checkpoint policy.

    Frozen and validated when made, so bad settings fail before any work.  Pass
    one to :func:`run_ensemble` (or to any library function that runs an
    ensemble) as ``options=``, or to ``with engine(options):`` to make it the
    default of every call inside that passes none.  The settings never change
    the result: every executor, worker count, block size and resumption gives
    the same ensemble, bit for bit.

    Parameters
    ----------
    executor : {"auto", "serial", "processes", "dask"}
        ``"auto"`` (default): a local pool of ``workers`` processes when the
        estimated work is worth starting one, this process otherwise;
        ``"serial"``: this process; ``"processes"``: always the local pool;
        ``"dask"``: the Dask scheduler at ``scheduler``, or a ``LocalCluster``
        of ``workers`` single-threaded workers (needs ``isostat[dask]``).
    workers : int, optional
        Local worker processes or ``LocalCluster`` workers (>= 1; default: all
        cores, or the shared pool's count).  ``1`` runs in this process.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:8786``); implies
        ``executor="dask"`` (with ``"auto"``) and is refused with any other
        executor.
    scheduler_timeout : float
        Seconds to wait for the scheduler at ``scheduler`` (> 0; default 10).
    block_size : int, optional
        Samples per block, the unit of work and of checkpoint (>= 1; default
        :func:`isostat.ensemble.task.default_block_size`).
    progress : bool or callable
        ``True``: progress bar (rate, ETA) on stderr.  A callable
        ``progress(done, total)`` is called after every finished block, once
        the block is checkpointed (an exception it raises stops the run; the
        finished blocks stay in ``resume_dir``).  Default ``False``.
    dask_retries : int
        Times Dask recomputes a block whose worker was lost (>= 0; default 3).
    force : bool
        With ``resume_dir``: discard every stored block and recompute.
    on_version_change : {"recompute", "refuse"}
        With ``resume_dir``: what to do with blocks written by another isostat
        version (default ``"recompute"``).
    dashboard : bool
        With ``executor="dask"`` and no ``scheduler``: serve the local
        cluster's dashboard on http://127.0.0.1:8787 (plain HTTP, readable by
        every local user; default off).  The local cluster is private either
        way: its comms are mutual TLS with a temporary certificate, and without
        ``dashboard`` its HTTP servers speak TLS and serve nothing.

    Raises
    ------
    ValueError
        A setting out of range, an unknown executor, a scheduler with a
        non-Dask executor, or ``"dask"`` without the optional dependency.

    Examples
    --------
    >>> opts = EnsembleOptions(workers=4, block_size=8)       # doctest: +SKIP
    >>> run_ensemble(SusceptibilityTask(50, 50), 64, seed=1, options=opts)  # doctest: +SKIP
    """

    executor: Executor = "auto"
    workers: int | None = None
    scheduler: str | None = None
    scheduler_timeout: float = 10.0
    block_size: int | None = None
    progress: bool | Callable[[int, int], Any] = False
    dask_retries: int = 3
    force: bool = False
    on_version_change: VersionPolicy = "recompute"
    dashboard: bool = False

    def __post_init__(self) -> None:
        executor = self.executor
        if executor not in EXECUTORS:
            raise ValueError(f"executor must be 'auto', 'serial', 'processes' or 'dask', "
                             f"got {executor!r}")
        if self.workers is not None:
            object.__setattr__(self, "workers", check_int("workers", self.workers, minimum=1))
        scheduler = self.scheduler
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
        object.__setattr__(self, "executor", executor)
        object.__setattr__(self, "scheduler_timeout", check_real(
            "scheduler_timeout", self.scheduler_timeout, 0.0, strict_minimum=True))
        if self.block_size is not None:
            object.__setattr__(self, "block_size",
                               check_int("block_size", self.block_size, minimum=1))
        if not (isinstance(self.progress, bool) or callable(self.progress)):
            raise ValueError(f"progress must be a bool or a callable(done, total), "
                             f"got {self.progress!r}")
        object.__setattr__(self, "dask_retries",
                           check_int("dask_retries", self.dask_retries, minimum=0))
        if not isinstance(self.dashboard, bool):
            raise ValueError(f"dashboard must be a bool, got {self.dashboard!r}")
        if self.dashboard and (executor != "dask" or self.scheduler is not None):
            raise ValueError("dashboard (--dashboard) needs a local Dask cluster (--dask): "
                             "a --scheduler has its own dashboard, the local pool none")
        if not isinstance(self.force, bool):
            raise ValueError(f"force must be a bool, got {self.force!r}")
        if self.on_version_change not in ("recompute", "refuse"):
            raise ValueError(f"on_version_change must be 'recompute' or 'refuse', "
                             f"got {self.on_version_change!r}")


def current_options() -> EnsembleOptions:
    """The options a :func:`run_ensemble` without ``options`` uses here and now.

    The innermost ``with engine(...)`` block's options, or ``EnsembleOptions()``
    outside every engine.  A caller that needs one setting of its own (a figure's
    fixed checkpoint ``block_size``) derives it from these with
    ``dataclasses.replace``, so it still runs where the command's engine runs.
    """
    eng = active_engine()
    return eng.options if eng is not None else EnsembleOptions()


def run_ensemble(task, samples: int, seed: int = 0, *, options: EnsembleOptions | None = None,
                 resume_dir: str | os.PathLike | None = None,
                 pool: WorkerPool | None = None) -> EnsembleResult:
    """Run ``samples`` realisations of ``task`` and merge them exactly.

    Which options apply (one rule, no field-by-field merging): an explicit
    ``options`` argument is used as given; without one, the innermost
    ``with engine(...)`` block's options apply (and its shared pool / Dask
    client); without either, ``EnsembleOptions()``.  Whatever the options'
    origin, a run whose executor is local (``"auto"``, ``"processes"``) uses
    an explicit ``pool`` or else the innermost engine's pool, and a ``"dask"``
    run uses the innermost Dask engine's client, as long as the options ask for
    no other worker count (or scheduler): a command starts at most one pool or
    cluster.

    Parameters
    ----------
    task : EnsembleTask
        Checked by :func:`check_task` before any work.
    samples : int
        Number of disorder realisations (>= 1).
    seed : int
        Master seed (>= 0).
    options : EnsembleOptions, optional
        How the ensemble runs (executor, workers, block size, progress,
        checkpoint policy); see the rule above for the default.
    resume_dir : path, optional
        Where this ensemble's checkpoints live, locked for the run: finished
        blocks are verified and skipped on a re-run (also with a larger
        ``samples``: only the new indices are computed); a block that fails
        verification is reported (:class:`CheckpointWarning`, and in
        ``EnsembleResult.checkpoint_notes``) and recomputed.
    pool : WorkerPool, optional
        A shared local pool, used by executors ``"auto"`` and ``"processes"``
        (unless ``options.workers`` asks for another count); default: the
        innermost engine's pool, or a pool of this call's own, started only if
        the work is worth it.

    Returns
    -------
    EnsembleResult
        Identical (bit for bit) for any executor, worker count and resumption.
    """
    samples = check_int("samples", samples, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    if options is not None and not isinstance(options, EnsembleOptions):
        raise TypeError(f"options must be an EnsembleOptions, got {type(options).__name__}")
    if pool is not None and not isinstance(pool, WorkerPool):
        raise TypeError(f"pool must be a WorkerPool, got {type(pool).__name__}")
    check_task(task)
    opts = options if options is not None else current_options()
    eng = active_engine()
    client = None
    if opts.executor == "dask":
        if (eng is not None and eng.options.executor == "dask"
                and opts.workers in (None, eng.options.workers)
                and opts.scheduler in (None, eng.options.scheduler)):
            client = eng.client()
    elif opts.executor in ("auto", "processes"):
        if pool is None and eng is not None:
            pool = eng.pool
        if pool is not None and opts.workers not in (None, pool.workers):
            pool = None              # an explicit worker count other than the shared pool's
    if resume_dir is not None and str(resume_dir) == "":
        raise ValueError("resume_dir must be a directory path, got an empty string")
    block_size = default_block_size(samples) if opts.block_size is None else opts.block_size
    lock = None
    try:
        if resume_dir is not None:
            root = check_output_dir(resume_dir, "resume")
            root.mkdir(parents=True, exist_ok=True)
            lock = _ResumeLock(root)
            lock.acquire()
        return _run_locked(task, samples, seed, opts, None if lock is None else root,
                           block_size, pool, client)
    finally:
        if lock is not None:
            lock.release()


def _run_locked(task, samples, seed, opts: EnsembleOptions, root, block_size, pool,
                client) -> EnsembleResult:
    executor, workers, progress = opts.executor, opts.workers, opts.progress
    notes: list[str] = []
    states: dict[int, dict] = {}
    if root is not None:
        _open_resume_dir(root, _manifest(task, samples, seed, block_size), force=opts.force,
                         on_version_change=opts.on_version_change, notes=notes)
        states = _stored_blocks(root, task, seed, samples, notes)
    pending = _missing_blocks(samples, block_size, states)
    resumed = len(states)
    t0 = time.perf_counter()
    callback = progress if callable(progress) else None
    with Progress(samples, "samples", enabled=progress is True, ticker=True) as bar:
        bar.skip(sum(len(s["index"]) for s in states.values()))   # resumed: not in the rate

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
            _run_dask(task, seed, pending, workers, opts.scheduler, finished, opts.dask_retries,
                      opts.scheduler_timeout, client=client, dashboard=opts.dashboard)
        elif executor == "serial" or workers == 1:
            for start, stop in pending:
                finished(_run_block(task, seed, start, stop))
        else:
            active = pool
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


#: Engines made the default by ``with engine(...):`` (innermost last).
_ACTIVE_ENGINES: list = []


class Engine:
    """Where every :func:`run_ensemble` without ``options`` inside ``with engine(...)`` runs.

    Made by :func:`engine`; one per command (e.g. a whole ``isostat
    reproduce``), so a local pool, a ``LocalCluster`` or a scheduler
    connection is set up at most once for all the ensembles of all figures.

    Parameters
    ----------
    options : EnsembleOptions, optional
        The engine's options (default ``EnsembleOptions()``).

    Attributes
    ----------
    options : EnsembleOptions
    executor : {"auto", "serial", "processes", "dask"}
    workers : int or None
    scheduler : str or None
    pool : WorkerPool or None
        The shared local pool (executors ``"auto"`` and ``"processes"``),
        started on first use; ``"auto"`` keeps its cost estimate (small work
        stays in this process).
    """

    def __init__(self, options: EnsembleOptions | None = None):
        if options is None:
            options = EnsembleOptions()
        elif not isinstance(options, EnsembleOptions):
            raise TypeError(f"options must be an EnsembleOptions, got {type(options).__name__}")
        self.options = options
        self.pool = (WorkerPool(options.workers) if options.executor in ("auto", "processes")
                     else None)
        self._client = None
        self._cluster = None

    @property
    def executor(self) -> str:
        return self.options.executor

    @property
    def workers(self) -> int | None:
        return self.options.workers

    @property
    def scheduler(self) -> str | None:
        return self.options.scheduler

    def client(self):
        """The Dask client: a ``LocalCluster`` started, or the scheduler connected, once."""
        if self.executor != "dask":
            raise ValueError(f"engine executor is {self.executor!r}, not 'dask'")
        if self._client is None:
            self._client, self._cluster = _dask_client(self.workers, self.scheduler,
                                                       self.options.scheduler_timeout,
                                                       self.options.dashboard)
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
            _close_cluster(self._cluster)
            self._cluster = None


def active_engine() -> Engine | None:
    """The innermost engine of ``with engine(...)``, or None."""
    return _ACTIVE_ENGINES[-1] if _ACTIVE_ENGINES else None


@contextmanager
def engine(options: EnsembleOptions | None = None):
    """Make ``options`` the default of every :func:`run_ensemble` inside, on one engine.

    A :func:`run_ensemble` (or library function) called without ``options``
    inside the block runs with these options, on the engine's shared local pool
    or Dask client.  ``isostat reproduce --workers N [--dask | --scheduler
    ADDR]`` wraps all its figures in one ``with engine(...)``, so no figure
    passes executor settings.

    Parameters
    ----------
    options : EnsembleOptions, optional
        Default ``EnsembleOptions()``.  ``"auto"``/``"processes"``: one local
        pool of ``options.workers`` processes, started on first use;
        ``"dask"``: a ``LocalCluster`` started once on first use, or the
        scheduler at ``options.scheduler`` (connected once, now, so a wrong
        address fails before any work); ``"serial"``: this process.

    Yields
    ------
    Engine

    Examples
    --------
    >>> from isostat.lattice import SusceptibilityTask   # doctest: +SKIP
    >>> with engine(EnsembleOptions(workers=2)):          # doctest: +SKIP
    ...     run_ensemble(SusceptibilityTask(50, 50), 64, seed=1)
    """
    eng = Engine(options)
    try:
        if eng.scheduler is not None:
            eng.client()
        _ACTIVE_ENGINES.append(eng)
        try:
            yield eng
        finally:
            _ACTIVE_ENGINES.remove(eng)
    finally:
        eng.close()
