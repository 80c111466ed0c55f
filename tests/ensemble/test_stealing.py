"""This process takes blocks while the pool warms up (issue 25, part 7).

A thread pool stands in for the process pool: its one thread is held at a gate until the
test opens it, so the blocks submitted to it stay queued (cancellable) as a spawned pool's
do while its workers start, and ``WorkerPool.warm`` is the gate.  What is checked: the
blocks taken here are the shortest, each block is computed exactly once, the numbers are
those of a serial run, and an error or an interruption in a taken block leaves the finished
blocks checkpointed, from which a re-run resumes to the identical result.  Each test passes
its pool (an ensemble's own pool is closed at its end, which would wait at the gate).
"""

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pytest

import isostat.ensemble.executors as ex
from isostat.ensemble.engine import (
    EnsembleJob,
    EnsembleOptions,
    concurrently,
    engine,
    run_ensemble,
    run_ensembles,
)
from isostat.lattice.observables import SusceptibilityTask

SERIAL = EnsembleOptions(executor="serial")
WORKER = "fake-worker"
#: The sample index at which :class:`FailingTask` raises (None: never).
FAIL_AT: list = [None]


@dataclass(frozen=True)
class FailingTask(SusceptibilityTask):
    """A susceptibility task whose sample ``FAIL_AT[0]`` raises (same name and parameters)."""

    def sample(self, seed):
        if FAIL_AT[0] is not None and seed.spawn_key == (FAIL_AT[0],):
            raise RuntimeError(f"sample {FAIL_AT[0]} failed")
        return super().sample(seed)


def _same(a, b):
    assert a.data.keys() == b.data.keys()
    for k in a.data:
        assert np.array_equal(a.data[k], b.data[k]), k


class ColdPool:
    """The stand-in: ``gate`` (open = warm), ``ran`` = (thread, task, start, stop) per finished
    block."""

    def __init__(self):
        self.gate = threading.Event()
        self.ran = []
        self.active = 0
        self.most_active_here = 0
        self.lock = threading.Lock()

    def here(self):
        return [r[1:] for r in self.ran if not r[0].startswith(WORKER)]

    def on_pool(self):
        return [r[1:] for r in self.ran if r[0].startswith(WORKER)]


@pytest.fixture
def cold_pool(monkeypatch):
    monkeypatch.setattr(ex, "STEAL_WHILE_WARMING", True)      # opt-in (off by default)
    cold = ColdPool()
    pools = []
    real_run_block = ex._run_block

    def executor(self):
        if self._executor is None:
            self._executor = ThreadPoolExecutor(1, thread_name_prefix=WORKER)
            self._executor.submit(cold.gate.wait)      # the worker is "starting"
            pools.append(self._executor)
        return self._executor

    def recording(task, seed, start, stop, threads=None):
        name = threading.current_thread().name
        with cold.lock:
            if not name.startswith(WORKER):
                cold.active += 1
                cold.most_active_here = max(cold.most_active_here, cold.active)
        try:
            state = real_run_block(task, seed, start, stop, threads)
            cold.ran.append((name, task, start, stop))          # finished blocks only
            return state
        finally:
            with cold.lock:
                if not name.startswith(WORKER):
                    cold.active -= 1

    monkeypatch.setattr(ex.WorkerPool, "executor", executor)
    monkeypatch.setattr(ex.WorkerPool, "started", property(lambda self: bool(pools)))
    monkeypatch.setattr(ex.WorkerPool, "warm", property(lambda self: cold.gate.is_set()))
    monkeypatch.setattr(ex, "_run_block", recording)
    yield cold
    cold.gate.set()
    FAIL_AT[0] = None
    for p in pools:
        p.shutdown()


def test_while_the_pool_warms_this_process_takes_the_shortest_blocks(cold_pool, tmp_path):
    short, long_ = SusceptibilityTask(8, 8), SusceptibilityTask(16, 20)
    opts = EnsembleOptions(executor="processes", workers=2, block_size=2)
    taken = []

    def progress(done, total):                     # the pool is warm after 3 blocks here
        taken.append(done)
        if len(cold_pool.here()) == 3:
            cold_pool.gate.set()

    jobs = [EnsembleJob(long_, 6, 1, tmp_path / "long", opts),
            EnsembleJob(short, 6, 1, tmp_path / "short",
                        EnsembleOptions(executor="processes", workers=2, block_size=2,
                                        progress=progress))]
    res = run_ensembles(jobs, pool=ex.WorkerPool(2))
    # taken here: the short task's blocks from the back of the queue (longest first)
    assert cold_pool.here() == [(short, 4, 6), (short, 2, 4), (short, 0, 2)]
    # the rest ran on the pool, and every block exactly once
    assert sorted((id(t), a) for t, a, _ in cold_pool.on_pool()) == sorted(
        (id(long_), a) for a in (0, 2, 4))
    assert len(cold_pool.ran) == 6
    _same(res[0], run_ensemble(long_, 6, seed=1, options=SERIAL))
    _same(res[1], run_ensemble(short, 6, seed=1, options=SERIAL))
    assert [r.computed_blocks for r in res] == [3, 3]


def test_a_cold_pool_that_never_warms_leaves_every_block_here(cold_pool):
    task = SusceptibilityTask(10, 12)
    opts = EnsembleOptions(executor="processes", workers=2, block_size=1)
    res = run_ensemble(task, 5, seed=4, options=opts, pool=ex.WorkerPool(2))
    assert cold_pool.here() == [(task, k, k + 1) for k in (4, 3, 2, 1, 0)]
    assert cold_pool.on_pool() == []
    _same(res, run_ensemble(task, 5, seed=4, options=SERIAL))


def test_only_one_thread_computes_taken_blocks_at_a_time(cold_pool):
    tasks = [SusceptibilityTask(10, 12), SusceptibilityTask(12, 10), SusceptibilityTask(9, 9)]
    with engine(EnsembleOptions(workers=2, block_size=1)) as eng:
        eng.pool.start()
        res = concurrently(*[lambda t=t: run_ensemble(t, 4, seed=2) for t in tasks])
        cold_pool.gate.set()                       # the engine's close waits for the worker
    assert cold_pool.most_active_here == 1
    assert len(cold_pool.here()) == 12 and cold_pool.on_pool() == []
    for t, r in zip(tasks, res):
        _same(r, run_ensemble(t, 4, seed=2, options=SERIAL))


def test_an_error_in_a_taken_block_cancels_the_rest_and_a_rerun_resumes(cold_pool, tmp_path):
    task = FailingTask(10, 12)
    opts = EnsembleOptions(executor="processes", workers=2, block_size=2)
    FAIL_AT[0] = 6                                 # in the second block taken (6, 8)
    pool = ex.WorkerPool(2)
    with pytest.raises(RuntimeError, match="sample 6 failed"):
        run_ensemble(task, 10, seed=3, options=opts, resume_dir=tmp_path / "r", pool=pool)
    assert cold_pool.here() == [(task, 8, 10)]     # finished before the error ...
    stored = sorted(p.name for p in (tmp_path / "r" / "blocks").glob("block_*.npz"))
    assert stored == ["block_0000000008-0000000010.npz"]      # ... and checkpointed
    cold_pool.gate.set()                           # nothing was left for the pool to run
    FAIL_AT[0] = None
    again = run_ensemble(task, 10, seed=3, options=opts, resume_dir=tmp_path / "r", pool=pool)
    assert again.resumed_blocks == 1 and again.computed_blocks == 4
    assert len(cold_pool.ran) == 5                 # the four missing blocks, once each
    _same(again, run_ensemble(SusceptibilityTask(10, 12), 10, seed=3, options=SERIAL))


def test_an_error_on_the_pool_while_this_process_takes_blocks(cold_pool, tmp_path):
    task = FailingTask(10, 12)
    FAIL_AT[0] = 0                                 # the first (longest) block, on the pool
    opts = EnsembleOptions(executor="processes", workers=2, block_size=2,
                           progress=lambda done, total: cold_pool.gate.set())
    with pytest.raises(RuntimeError, match="sample 0 failed"):
        run_ensemble(task, 10, seed=3, options=opts, resume_dir=tmp_path / "r",
                     pool=ex.WorkerPool(2))
    assert cold_pool.here() == [(task, 8, 10)]
    FAIL_AT[0] = None
    again = run_ensemble(task, 10, seed=3, options=SERIAL, resume_dir=tmp_path / "r")
    assert again.resumed_blocks >= 1
    _same(again, run_ensemble(SusceptibilityTask(10, 12), 10, seed=3, options=SERIAL))


def test_an_interrupt_in_a_taken_block_stops_the_pool_and_a_rerun_resumes(cold_pool, tmp_path,
                                                                         monkeypatch):
    task = SusceptibilityTask(10, 12)
    terminated = []
    monkeypatch.setattr(ex.WorkerPool, "terminate", lambda self: terminated.append(self))

    def interrupt(done, total):
        if done == 4:
            raise KeyboardInterrupt

    opts = EnsembleOptions(executor="processes", workers=2, block_size=2, progress=interrupt)
    pool = ex.WorkerPool(2)
    with pytest.raises(KeyboardInterrupt):
        run_ensemble(task, 10, seed=5, options=opts, resume_dir=tmp_path / "r", pool=pool)
    assert len(terminated) == 1
    assert cold_pool.here() == [(task, 8, 10), (task, 6, 8)]
    cold_pool.gate.set()
    again = run_ensemble(task, 10, seed=5, options=EnsembleOptions(
        executor="processes", workers=2, block_size=2), resume_dir=tmp_path / "r", pool=pool)
    assert again.resumed_blocks == 2 and again.computed_blocks == 3
    _same(again, run_ensemble(task, 10, seed=5, options=SERIAL))


def test_a_pool_is_warm_once_every_worker_has_returned_a_block():
    pool = ex.WorkerPool(2)
    assert not pool.warm
    pool._executor = object()                      # started (never used here)
    pool._warm_pids.update({101, 101})
    assert not pool.warm
    pool._warm_pids.add(102)
    assert pool.warm
    pool._executor = None
    assert not pool.warm


def test_with_taking_switched_off_every_block_waits_for_the_pool(cold_pool, monkeypatch):
    monkeypatch.setattr(ex, "STEAL_WHILE_WARMING", False)
    task = SusceptibilityTask(10, 12)
    threading.Timer(0.2, cold_pool.gate.set).start()      # the pool is ready a little later
    res = run_ensemble(task, 4, seed=4, pool=ex.WorkerPool(2),
                       options=EnsembleOptions(executor="processes", workers=2, block_size=1))
    assert cold_pool.here() == [] and len(cold_pool.on_pool()) == 4
    _same(res, run_ensemble(task, 4, seed=4, options=SERIAL))
