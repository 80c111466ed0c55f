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
  A pool is only worth its start-up (:data:`isostat.ensemble.executors.POOL_START_SECONDS`:
  workers that import NumPy, numba and isostat, or are forked from a server that has)
  when the work is larger:
  ``"auto"`` estimates the work first — from the task's
  ``estimated_sample_seconds()`` where it has one, otherwise by timing the
  first block here — and runs small work in this process.  A
  :class:`WorkerPool` is started on first use and can be shared by many
  ensembles (``run_ensemble(..., pool=pool)``), so a command with many points
  starts at most one pool; once started it takes every later ensemble (its
  start-up is paid).  Independent ensembles run *together* on it:
  :func:`run_ensembles` submits the blocks of several ensembles at once
  (longest first), and :func:`concurrently` runs independent stages that each
  run ensembles in threads of this process, all submitting to the one pool.
  Opt-in (``executors.STEAL_WHILE_WARMING``, off by default): while the pool
  warms up (until every worker has returned a block), this process takes the
  shortest blocks not yet given to a worker and computes them itself
  (:func:`isostat.ensemble.executors._run_many_on_pool`).
  None of this changes a result (the merge is exact).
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
import math
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from isostat._progress import Progress
from isostat._validate import check_int, check_real
from isostat.ensemble import executors as _executors
from isostat.ensemble.checkpoint import (VersionPolicy, _manifest, _missing_blocks,
                                         _open_resume_dir, _ResumeLock, _save_block,
                                         _stored_blocks)
from isostat.ensemble.executors import (WorkerPool, _close_cluster, _dask_client, _run_adaptive,
                                        _run_dask, _run_many_dask, _run_many_on_pool,
                                        _run_on_pool)
from isostat.ensemble.task import _merge, _run_block, block_size_for, check_task
from isostat.io import atomic_write_bytes, check_output_dir, provenance

__all__ = ["EnsembleOptions", "EnsembleResult", "run_ensemble", "EnsembleJob", "run_ensembles",
           "concurrently",
           "Executor", "EXECUTORS",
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
        :func:`isostat.ensemble.task.block_size_for`: from the sample count and the task's
        estimate of a sample's cost).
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
    cluster.  Once that pool is started, ``"auto"`` runs every later ensemble on
    it (its start-up is paid).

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

    See Also
    --------
    run_ensembles : several independent ensembles at once, on one pool.
    """
    call = _checked_call(task, samples, seed, options, resume_dir, pool)
    lock = None
    try:
        if call.root is not None:
            lock = _lock(call.root)
        return _run_locked(call.task, call.samples, call.seed, call.opts, call.root,
                           call.block_size, call.pool, call.client)
    finally:
        if lock is not None:
            lock.release()


@dataclass(frozen=True)
class EnsembleJob:
    """One ensemble of a batch for :func:`run_ensembles`: the arguments of :func:`run_ensemble`.

    Attributes
    ----------
    task : EnsembleTask
    samples : int
    seed : int
    resume_dir : path, optional
        This ensemble's own checkpoint directory (two jobs of a batch may not share one).
    options : EnsembleOptions, optional
        As for :func:`run_ensemble` (default: the innermost engine's).
    """

    task: Any
    samples: int
    seed: int = 0
    resume_dir: str | os.PathLike | None = None
    options: EnsembleOptions | None = None


def run_ensembles(jobs, *, pool: WorkerPool | None = None) -> list[EnsembleResult]:
    """Run several independent ensembles at once and return their results in order.

    Each result is the one :func:`run_ensemble` gives for the same job, bit for
    bit; only the schedule differs.  Jobs that run on the same local pool (or
    the same Dask client) have all their blocks submitted together, the longest
    expected first, so a figure's heights or points keep every worker busy
    instead of waiting for each ensemble's last block.  With ``"auto"`` the
    decision pool-or-here is taken once, for the batch's whole work (a started
    pool is always used).  Jobs that would run in this process (``"serial"``,
    one worker), or on different executors, run one after another.

    Parameters
    ----------
    jobs : iterable of EnsembleJob
    pool : WorkerPool, optional
        As for :func:`run_ensemble`.

    Returns
    -------
    list of EnsembleResult
        In the order of ``jobs``.  ``seconds`` of each is the wall time from the
        batch's start to that ensemble's last block.

    Raises
    ------
    ValueError
        A bad job (checked, all of them, before any work), or two jobs with the
        same ``resume_dir``.

    Examples
    --------
    >>> jobs = [EnsembleJob(SusceptibilityTask(H, H), 64, seed=1)     # doctest: +SKIP
    ...         for H in (50, 100, 200)]
    >>> results = run_ensembles(jobs)                                 # doctest: +SKIP
    """
    jobs = list(jobs)
    for k, job in enumerate(jobs):
        if not isinstance(job, EnsembleJob):
            raise TypeError(f"jobs[{k}] must be an EnsembleJob, got {type(job).__name__}")
    calls = [_checked_call(j.task, j.samples, j.seed, j.options, j.resume_dir, pool)
             for j in jobs]
    roots = [str(c.root) for c in calls if c.root is not None]
    if len(set(roots)) != len(roots):
        twice = sorted({r for r in roots if roots.count(r) > 1})
        raise ValueError(f"two jobs of one batch share the resume_dir {twice[0]!r}: each "
                         f"ensemble needs its own checkpoint directory")
    routes = {_route(c) for c in calls}
    if len(calls) <= 1 or len(routes) != 1 or next(iter(routes))[0] == "here":
        return [run_ensemble(j.task, j.samples, j.seed, options=j.options,
                             resume_dir=j.resume_dir, pool=pool) for j in jobs]
    locks = []
    try:
        for c in calls:
            if c.root is not None:
                locks.append(_lock(c.root))
        return _run_batch(calls, next(iter(routes)))
    finally:
        for lock in locks:
            lock.release()


def concurrently(*calls: Callable[[], Any]) -> list:
    """Call each of ``calls`` (no arguments) at once and return their results in order.

    For independent stages that each run ensembles (a figure's scaling and its
    force distribution): each call runs in a thread of this process and
    submits its blocks to the same shared pool, so the pool's workers are kept
    busy by all of them together.  The results are those of calling them one
    after another, bit for bit (every ensemble's merge is exact; the calls must
    not share mutable state).  Where the innermost engine would run ensembles in
    this process (no engine with a local pool or Dask client, ``"serial"``, one
    worker), or its pool is not started, the calls simply run one after
    another, here.  The first exception raised, in the order of ``calls``, is
    re-raised once every call has ended.

    Parameters
    ----------
    *calls : callable
        Zero-argument callables (e.g. ``functools.partial`` or ``lambda``).

    Returns
    -------
    list
        ``[calls[0](), calls[1](), ...]``.
    """
    for k, call in enumerate(calls):
        if not callable(call):
            raise TypeError(f"calls[{k}] must be callable, got {type(call).__name__}")
    eng = active_engine()
    shared = eng is not None and (eng._client is not None or (
        eng.pool is not None and eng.pool.started and eng.pool.workers > 1))
    if len(calls) <= 1 or not shared:
        return [call() for call in calls]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=len(calls) - 1,
                            thread_name_prefix="isostat-concurrently") as threads:
        futures = [threads.submit(call) for call in calls[1:]]
        outcomes = []
        try:
            try:
                outcomes.append((True, calls[0]()))
            except Exception as exc:      # re-raised below, after the others ended
                outcomes.append((False, exc))
            for fut in futures:
                try:
                    outcomes.append((True, fut.result()))
                except Exception as exc:
                    outcomes.append((False, exc))
        except (KeyboardInterrupt, SystemExit):
            # The threads wait on the pool's blocks: stop the workers so that they end now
            # (their waits fail), rather than when every submitted block has run.
            for fut in futures:
                fut.cancel()
            if eng.pool is not None:
                eng.pool.terminate()
            raise
    for ok, value in outcomes:
        if not ok:
            raise value
    return [value for _, value in outcomes]


@dataclass(frozen=True)
class _Call:
    """One ensemble's validated arguments and where it runs."""

    task: Any
    samples: int
    seed: int
    opts: EnsembleOptions
    root: Path | None
    block_size: int
    pool: WorkerPool | None
    client: Any


def _checked_call(task, samples, seed, options, resume_dir, pool) -> _Call:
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
    else:
        pool = None
    if resume_dir is not None and str(resume_dir) == "":
        raise ValueError("resume_dir must be a directory path, got an empty string")
    root = None
    if resume_dir is not None:
        root = check_output_dir(resume_dir, "resume")
    block_size = block_size_for(task, samples) if opts.block_size is None else opts.block_size
    return _Call(task, samples, seed, opts, root, block_size, pool, client)


def _lock(root: Path) -> _ResumeLock:
    root.mkdir(parents=True, exist_ok=True)
    lock = _ResumeLock(root)
    lock.acquire()
    return lock


def _route(call: _Call) -> tuple:
    """Where ``call``'s blocks run: jobs of one batch with the same route share it."""
    opts = call.opts
    if opts.executor == "dask":
        return ("dask", id(call.client)) if call.client is not None else ("here",)
    if opts.executor == "serial" or opts.workers == 1:
        return ("here",)
    if call.pool is not None:
        return ("pool", id(call.pool), opts.executor)
    return ("own pool", opts.workers, opts.executor)


class _Run:
    """One ensemble's checkpoint directory, stored and finished blocks, and its result."""

    def __init__(self, call: _Call, bar: Progress):
        self.call, self.bar = call, bar
        self.notes: list[str] = []
        self.states: dict[int, dict] = {}
        task, opts = call.task, call.opts
        if call.root is not None:
            _open_resume_dir(call.root, _manifest(task, call.samples, call.seed, call.block_size),
                             force=opts.force, on_version_change=opts.on_version_change,
                             notes=self.notes)
            self.states = _stored_blocks(call.root, task, call.seed, call.samples, self.notes)
        self.pending = _missing_blocks(call.samples, call.block_size, self.states)
        self.resumed = len(self.states)
        self.done = sum(len(s["index"]) for s in self.states.values())
        bar.skip(self.done)               # resumed: not in the rate
        self.callback = opts.progress if callable(opts.progress) else None
        self.t0 = self.t_end = time.perf_counter()

    def finished(self, state) -> None:
        start = int(state["index"][0])
        if start in self.states:          # a duplicate (e.g. a retried Dask task): ignore
            return
        self.states[start] = state
        if self.call.root is not None:
            _save_block(self.call.root, state, self.call.task, self.call.seed)
        self.done += len(state["index"])
        self.bar.update(len(state["index"]))
        self.t_end = time.perf_counter()
        if self.callback is not None:     # after the checkpoint: a raising callback loses nothing
            self.callback(self.done, self.call.samples)

    def result(self) -> EnsembleResult:
        call = self.call
        data = _merge(call.task, list(self.states.values()))
        # The merged set must be exactly range(samples), each index once (never a silent mix).
        if not np.array_equal(data["index"], np.arange(call.samples)):
            raise RuntimeError(f"internal error: merged sample indices are not "
                               f"0..{call.samples - 1} exactly once ({len(data['index'])} "
                               f"indices)")
        result = EnsembleResult(call.task, call.samples, call.seed, data,
                                self.t_end - self.t0, len(self.pending), self.resumed,
                                call.opts.executor, provenance(), tuple(self.notes))
        if call.root is not None:
            result.save(call.root / "result")
        return result


def _run_locked(task, samples, seed, opts: EnsembleOptions, root, block_size, pool,
                client) -> EnsembleResult:
    executor, workers, progress = opts.executor, opts.workers, opts.progress
    call = _Call(task, samples, seed, opts, root, block_size, pool, client)
    with Progress(samples, "samples", enabled=progress is True, ticker=True) as bar:
        run = _Run(call, bar)
        pending, finished = run.pending, run.finished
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
        run.t_end = time.perf_counter()
    return run.result()


def _run_batch(calls: list[_Call], route: tuple) -> list[EnsembleResult]:
    """The ensembles of ``calls`` (one route, not "here") with their blocks run together."""
    total = sum(c.samples for c in calls if c.opts.progress is True)
    with Progress(total, "samples", enabled=total > 0) as shown, \
            Progress(0, "samples", enabled=False) as silent:
        runs = [_Run(c, shown if c.opts.progress is True else silent) for c in calls]
        jobs = [(r.call.task, r.call.seed, r.pending, r.finished) for r in runs]
        first = calls[0]
        if route[0] == "dask":
            _run_many_dask(first.client, jobs, first.opts.dask_retries)
        else:
            pool = first.pool
            own = pool is None
            if own:
                pool = WorkerPool(first.opts.workers)
            try:
                busy = [j for j in jobs if j[2]]
                if not busy:
                    pass                          # every block was resumed: nothing to start
                elif first.opts.executor == "processes" or _batch_pays(runs, pool):
                    _run_many_on_pool([j for j in jobs if j[2]], pool)
                else:
                    for task, seed, pending, finished in jobs:
                        for start, stop in pending:
                            finished(_run_block(task, seed, start, stop))
            finally:
                if own:
                    pool.close()
        return [r.result() for r in runs]


def _batch_pays(runs: list[_Run], pool: WorkerPool) -> bool:
    """``"auto"`` for a batch: its whole work decides once whether the pool pays.

    A task without ``estimated_sample_seconds`` has its first pending block run
    here and timed (as :func:`isostat.ensemble.executors._run_adaptive` does).
    """
    n_left = sum(stop - start for r in runs for start, stop in r.pending)
    if pool.started:
        return _executors._pool_pays(math.nan, n_left, pool)
    seconds = 0.0
    for r in runs:
        estimate = getattr(r.call.task, "estimated_sample_seconds", None)
        if estimate is not None:
            seconds += float(estimate()) * sum(b - a for a, b in r.pending)
        elif r.pending:
            start, stop = r.pending.pop(0)
            t0 = time.perf_counter()
            r.finished(_run_block(r.call.task, r.call.seed, start, stop))
            per_sample = (time.perf_counter() - t0) / (stop - start)
            seconds += per_sample * sum(b - a for a, b in r.pending)
            n_left -= stop - start
    if n_left < 1:
        return False
    return _executors._pool_pays(seconds / n_left, n_left, pool)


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
