"""Several ensembles on one pool at once: ``run_ensembles``, ``concurrently``, the started pool.

The fast tests stand a thread pool in for the process pool (``WorkerPool.executor``), so the
blocks of several ensembles really run interleaved and out of order, without the seconds a
spawned pool costs; the slow ones use real spawned workers.
"""

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import isostat.ensemble.executors as ex
from isostat.ensemble.engine import (EnsembleJob, EnsembleOptions, concurrently, engine,
                                     run_ensemble, run_ensembles)
from isostat.lattice.observables import SusceptibilityTask

SERIAL = EnsembleOptions(executor="serial")


def _same(a, b):
    assert a.data.keys() == b.data.keys()
    for k in a.data:
        assert np.array_equal(a.data[k], b.data[k]), k


@pytest.fixture
def thread_pool(monkeypatch):
    """``WorkerPool.executor`` is a 2-thread pool, warm from the start (this process takes no
    block); yields the list of blocks submitted."""
    submitted = []
    pools = []

    def executor(self):
        if self._executor is None:
            self._executor = ThreadPoolExecutor(2)
            pools.append(self._executor)
        real = self._executor

        class Spy:
            def submit(self, fn, *args):
                submitted.append(args[:4] if fn is ex._pool_block else (fn.__name__,))
                return real.submit(fn, *args)

        return Spy()

    monkeypatch.setattr(ex.WorkerPool, "executor", executor)
    monkeypatch.setattr(ex.WorkerPool, "started", property(lambda self: bool(pools)))
    monkeypatch.setattr(ex.WorkerPool, "warm", property(lambda self: bool(pools)))
    yield submitted
    for p in pools:
        p.shutdown()


TASKS = (SusceptibilityTask(12, 12), SusceptibilityTask(16, 30), SusceptibilityTask(10, 14, ov=0.2))


def test_a_batch_on_a_pool_equals_each_ensemble_run_alone_here(thread_pool, tmp_path):
    alone = [run_ensemble(t, 7, seed=3, options=EnsembleOptions(executor="serial", block_size=2))
             for t in TASKS]
    opts = EnsembleOptions(executor="processes", workers=2, block_size=2)
    jobs = [EnsembleJob(t, 7, 3, tmp_path / f"r{k}", opts) for k, t in enumerate(TASKS)]
    batch = run_ensembles(jobs)
    for a, b in zip(alone, batch):
        _same(a, b)
    # every block of every job went to the pool (4 blocks of 2, 2, 2, 1 samples each) ...
    blocks = [b for b in thread_pool if len(b) == 4]
    assert sorted((id(b[0]), b[2], b[3]) for b in blocks) == sorted(
        (id(t), s, min(s + 2, 7)) for t in TASKS for s in range(0, 7, 2))
    # ... and each job wrote its own checkpoints, from which a re-run resumes everything
    again = run_ensembles(jobs)
    assert [r.resumed_blocks for r in again] == [4, 4, 4]
    assert [r.computed_blocks for r in again] == [0, 0, 0]
    for a, b in zip(alone, again):
        _same(a, b)


def test_the_longest_blocks_are_submitted_first(thread_pool):
    short, long_ = SusceptibilityTask(8, 8), SusceptibilityTask(40, 60)
    assert long_.estimated_sample_seconds() > short.estimated_sample_seconds()
    opts = EnsembleOptions(executor="processes", workers=2, block_size=3)
    run_ensembles([EnsembleJob(short, 6, 1, options=opts), EnsembleJob(long_, 6, 1, options=opts)])
    order = [b[0] for b in thread_pool if len(b) == 4]
    assert order == [long_, long_, short, short]


def test_a_started_pool_takes_every_later_ensemble_however_small(thread_pool):
    with engine(EnsembleOptions(workers=2, block_size=1)) as eng:
        run_ensemble(TASKS[0], 3, seed=1)           # milliseconds of work: stays here
        assert not eng.started and thread_pool == []
        eng.pool.start()                            # a command's pool, started once
        tiny = run_ensemble(TASKS[0], 3, seed=1)
        one = run_ensemble(TASKS[0], 1, seed=1)     # a single block goes there too
    assert sum(len(b) == 4 for b in thread_pool) == 4
    _same(tiny, run_ensemble(TASKS[0], 3, seed=1, options=SERIAL))
    _same(one, run_ensemble(TASKS[0], 1, seed=1, options=SERIAL))


def test_a_batch_of_small_work_stays_here_while_no_pool_is_started(monkeypatch):
    def no_pool(self):
        raise AssertionError("a pool was started for milliseconds of work")

    monkeypatch.setattr(ex.WorkerPool, "executor", no_pool)
    with engine(EnsembleOptions(workers=2)):
        res = run_ensembles([EnsembleJob(t, 4, 2) for t in TASKS])
    for t, r in zip(TASKS, res):
        _same(r, run_ensemble(t, 4, seed=2, options=SERIAL))


def test_two_jobs_may_not_share_a_checkpoint_directory(tmp_path):
    with pytest.raises(ValueError, match="share the resume_dir"):
        run_ensembles([EnsembleJob(TASKS[0], 2, 1, tmp_path / "r"),
                       EnsembleJob(TASKS[1], 2, 1, tmp_path / "r")])
    with pytest.raises(TypeError, match=r"jobs\[1\] must be an EnsembleJob"):
        run_ensembles([EnsembleJob(TASKS[0], 2, 1), (TASKS[1], 2, 1)])
    with pytest.raises(ValueError, match="samples"):
        run_ensembles([EnsembleJob(TASKS[0], 2, 1), EnsembleJob(TASKS[1], 0, 1)])
    assert not (tmp_path / "r").exists()            # refused before any work


def test_concurrently_returns_the_results_in_order_and_raises_the_first_error(thread_pool):
    seen = []

    def record(k):
        seen.append(threading.current_thread() is threading.main_thread())
        return k * k

    # no started pool: one after another, here
    assert concurrently(*(lambda k=k: record(k) for k in range(4))) == [0, 1, 4, 9]
    assert seen == [True] * 4
    seen.clear()
    with engine(EnsembleOptions(workers=2)) as eng:
        eng.pool.start()
        assert concurrently(*(lambda k=k: record(k) for k in range(4))) == [0, 1, 4, 9]
        assert seen.count(True) == 1 and len(seen) == 4      # the first call runs here
        ended = []

        def fails():
            raise KeyError("first")

        def slow():
            threading.Event().wait(0.2)
            ended.append(True)
            raise ValueError("second")

        with pytest.raises(KeyError, match="first"):
            concurrently(fails, slow)
        assert ended == [True]                      # raised only once every call had ended
        # ensembles of several calls share the pool and equal the ensembles run alone
        a, b = concurrently(lambda: run_ensemble(TASKS[1], 5, seed=4),
                            lambda: run_ensemble(TASKS[2], 5, seed=4))
    _same(a, run_ensemble(TASKS[1], 5, seed=4, options=SERIAL))
    _same(b, run_ensemble(TASKS[2], 5, seed=4, options=SERIAL))
    with pytest.raises(TypeError, match=r"calls\[1\] must be callable"):
        concurrently(lambda: 1, 2)


def test_only_the_main_thread_starts_a_pool():
    pool = ex.WorkerPool(2)
    assert ex._pool_pays(1.0, 100, pool)
    out = []
    t = threading.Thread(target=lambda: out.append(ex._pool_pays(1.0, 100, pool)))
    t.start()
    t.join()
    assert out == [False]        # workers die with the thread that spawned them


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="reads /proc/self/maps")
def test_spawned_workers_run_single_threaded_and_the_parent_environment_is_kept(monkeypatch):
    for k in ex.WORKER_THREAD_VARIABLES:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")          # a user's own setting wins
    before = dict(os.environ)
    with ex.WorkerPool(2) as pool:
        seen = [pool.executor().submit(_threads_here).result() for _ in range(4)]
        # both workers started at once (a forked worker may run both warm-up calls alone)
        pids = set(pool.executor()._processes)
    assert dict(os.environ) == before
    assert len(pids) == 2
    for env, blas in seen:
        assert env == {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                       "MKL_NUM_THREADS": "3", "NUMBA_NUM_THREADS": "1"}
        if blas is None:
            pytest.skip("no OpenBLAS thread query in this NumPy build")
        assert blas == 1     # today's library path: the machine's core count (2 here)


def _threads_here():
    """This worker's thread variables and the thread count its OpenBLAS really uses."""
    import ctypes

    assert np.ones((2, 2)).dot(np.ones(2))[0] == 2.0      # OpenBLAS loaded, as in a block

    env = {k: os.environ.get(k) for k in ex.WORKER_THREAD_VARIABLES}
    with open("/proc/self/maps") as fh:
        libs = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln})
    blas = None
    for path in libs:
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
                     "openblas_get_num_threads64_", "openblas_get_num_threads"):
            if hasattr(lib, name):
                blas = int(getattr(lib, name)())
    return env, blas


@pytest.mark.slow
def test_a_batch_on_spawned_workers_equals_each_ensemble_run_alone_here(tmp_path):
    alone = [run_ensemble(t, 6, seed=5, options=SERIAL) for t in TASKS]
    with engine(EnsembleOptions(executor="processes", workers=2)) as eng:
        batch = run_ensembles([EnsembleJob(t, 6, 5) for t in TASKS])
        assert eng.started
    for a, b in zip(alone, batch):
        _same(a, b)
