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
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from isostat._validate import check_int
from isostat.solvers import check_solver, plan

__all__ = [
    "SusceptibilityTask", "DistributionTask", "EnsembleResult", "run_ensemble",
    "default_block_size", "Executor", "WorkerPool", "POOL_START_SECONDS",
]

Executor = Literal["auto", "serial", "processes", "dask"]
MANIFEST = "manifest.json"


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
    name: str = field(default="distribution", init=False)

    def __post_init__(self) -> None:
        check_solver(self.solver)

    per_sample = ("log10_cutoff", "log10_Dy", "zero_fraction", "trusted")
    summed = ("zero", "positive", "negative", "cone_sites")

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "heights": list(self.heights),
                "p_sym": self.p_sym, "hist_log10_min": self.hist_log10_min,
                "hist_log10_max": self.hist_log10_max, "bins_per_decade": self.bins_per_decade,
                "ov": self.ov, "solver": self.solver}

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
        return {"zero": hist.zero, "positive": hist.positive, "negative": hist.negative,
                "cone_sites": hist.cone_sites, "log10_cutoff": s.row_log10_max_dy[hist.rows],
                "log10_Dy": s.log10_Dy, "zero_fraction": hist.zero / hist.cone_sites,
                "trusted": True}

    def _sample_elastic(self, seed) -> dict:
        """O_v > 0: full field from the elastic solver, histogrammed like the stream kernel."""
        from isostat.lattice_solve import lattice_response
        from isostat.network import generate_network
        from isostat.observables import histogram_field

        net = generate_network(self.width, self.height, ov=self.ov, p_sym=self.p_sym, seed=seed)
        resp = lattice_response(net, solver=self.solver)
        h = histogram_field(resp.dy, self.width // 2, 1, self.heights, self.edges())
        dy2 = float(np.sum(resp.dy[2:] ** 2))
        return {**h, "log10_Dy": math.log10(dy2) if dy2 > 0 else -math.inf,
                "zero_fraction": h["zero"] / h["cone_sites"], "trusted": bool(resp.trusted),
                "solver": resp.method}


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


def _manifest(task, samples: int, seed: int, block_size: int) -> dict:
    from isostat import __version__

    return {"format": "isostat.ensemble-run/1", "task": task.name, "params": task.params(),
            "samples": samples, "seed": seed, "block_size": block_size,
            "isostat_version": __version__}


def _block_path(root: Path, start: int) -> Path:
    return root / "blocks" / f"block_{start:010d}.npz"


def _save_block(root: Path, state: dict) -> None:
    import io as _io

    from isostat.io import atomic_write_bytes

    buf = _io.BytesIO()
    np.savez(buf, **state)
    atomic_write_bytes(_block_path(root, int(state["index"][0])), buf.getvalue())


def _load_block(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k].copy() for k in data.files}


def _open_resume_dir(resume_dir, manifest: dict) -> Path:
    root = Path(resume_dir)
    (root / "blocks").mkdir(parents=True, exist_ok=True)
    mpath = root / MANIFEST
    if mpath.exists():
        old = json.loads(mpath.read_text())
        if {k: v for k, v in old.items() if k != "isostat_version"} != \
                {k: v for k, v in manifest.items() if k != "isostat_version"}:
            raise ValueError(f"resume directory {root} holds a run with different parameters "
                             f"({old.get('params')}, samples={old.get('samples')}, "
                             f"seed={old.get('seed')}); use another directory")
    else:
        from isostat.io import atomic_write_bytes

        atomic_write_bytes(mpath, json.dumps(manifest, indent=1).encode())
    return root


def run_ensemble(task, samples: int, seed: int = 0, *, executor: Executor = "auto",
                 workers: int | None = None, scheduler: str | None = None,
                 resume_dir: str | os.PathLike | None = None, block_size: int | None = None,
                 progress: bool = False, dask_retries: int = 3,
                 pool: WorkerPool | None = None) -> EnsembleResult:
    """Run ``samples`` realisations of ``task`` and merge them exactly.

    Parameters
    ----------
    task : SusceptibilityTask or DistributionTask
    samples : int
        Number of disorder realisations (>= 1).
    seed : int
        Master seed (>= 0).
    executor : {"auto", "serial", "processes", "dask"}
        ``"auto"`` runs on ``workers`` local processes (default: all cores)
        when the estimated work is worth starting a pool, in this process
        otherwise; ``"processes"`` always uses the pool; ``"dask"`` connects to ``scheduler`` (an address) or starts a
        ``LocalCluster`` with ``workers`` single-threaded workers.
    resume_dir : path, optional
        Checkpoint directory: finished blocks are skipped on a re-run.
    block_size : int, optional
        Samples per block (default :func:`default_block_size`).
    progress : bool
        Progress bar (rate, ETA) on stderr.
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
    if executor not in ("auto", "serial", "processes", "dask"):
        raise ValueError(f"executor must be 'auto', 'serial', 'processes' or 'dask', "
                         f"got {executor!r}")
    if workers is not None:
        workers = check_int("workers", workers, minimum=1)
    block_size = default_block_size(samples) if block_size is None else check_int(
        "block_size", block_size, minimum=1)
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ValueError("executor 'dask' needs the optional dependency: "
                             "pip install 'isostat[dask]'") from None
    from isostat._progress import Progress
    from isostat.io import provenance

    blocks = [(s, min(samples, s + block_size)) for s in range(0, samples, block_size)]
    states: dict[int, dict] = {}
    root = None
    if resume_dir is not None:
        root = _open_resume_dir(resume_dir, _manifest(task, samples, seed, block_size))
        for start, _ in blocks:
            path = _block_path(root, start)
            if path.exists():
                states[start] = _load_block(path)
    pending = [b for b in blocks if b[0] not in states]
    resumed = len(states)
    t0 = time.perf_counter()
    with Progress(samples, "samples", enabled=progress) as bar:
        bar.update(sum(stop - start for start, stop in blocks if start in states))

        def finished(state):
            start = int(state["index"][0])
            if start in states:           # a duplicate (e.g. a retried Dask task): ignore
                return
            states[start] = state
            if root is not None:
                _save_block(root, state)
            bar.update(len(state["index"]))

        if executor == "dask":
            _run_dask(task, seed, pending, workers, scheduler, finished, dask_retries)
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
    missing = [b for b in blocks if b[0] not in states]
    if missing:  # pragma: no cover - executors raise before this
        raise RuntimeError(f"{len(missing)} blocks did not complete")
    data = _merge(task, list(states.values()))
    result = EnsembleResult(task, samples, seed, data, seconds, len(pending), resumed,
                            executor, provenance())
    if root is not None:
        result.save(root / "result")
    return result


def _worker_init() -> None:
    # One process per core: numba's own threads would only oversubscribe the cores.
    os.environ["NUMBA_NUM_THREADS"] = "1"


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


def _run_dask(task, seed, pending, workers, scheduler, finished, retries) -> None:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None,
                               env={"NUMBA_NUM_THREADS": "1"})
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(_run_block, task, seed, start, stop, 1, pure=False,
                                 retries=retries, key=f"isostat-block-{seed}-{start}-{stop}-"
                                                      f"{os.getpid()}-{time.time_ns()}")
                   for start, stop in pending]
        for fut in as_completed(futures):
            finished(fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
