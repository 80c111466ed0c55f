"""The engine context (``with ensemble.engine(...)``) and the task protocol (``check_task``)."""

from dataclasses import dataclass

import numpy as np
import pytest

import isostat.ensemble.engine as ens
from isostat.ensemble.task import EnsembleTask, check_task
from isostat.lattice.observables import SusceptibilityTask
from isostat.ensemble.engine import EnsembleOptions, engine, run_ensemble

TASK = SusceptibilityTask(16, 20)


def _same(a, b):
    assert a.data.keys() == b.data.keys()
    for k in a.data:
        assert np.array_equal(a.data[k], b.data[k]), k


# --------------------------------------------------------------------------- check_task


@dataclass(frozen=True)
class _Good:
    n: int = 3
    name: str = "good"
    per_sample = ("x",)
    summed = ("counts",)

    def params(self):
        return {"n": self.n}

    def sample(self, seed):
        rng = np.random.default_rng(seed)
        x = rng.random(self.n)
        return {"x": float(x.sum()), "counts": np.bincount((x * 4).astype(int), minlength=4)}


class _NoSample:
    name = "broken"
    per_sample = ("x",)
    summed = ()

    def params(self):
        return {}


class _Bad:
    name = ""
    per_sample = ["x"]                 # a list, not a tuple
    summed = ("index",)                # the merge's own field

    def params(self):
        return {"f": object()}         # not JSON-able

    def sample(self, seed):
        return {}


def test_the_library_tasks_satisfy_the_protocol():
    from isostat.lattice.observables import DistributionTask

    for task in (TASK, DistributionTask(8, 10, (4,)), _Good()):
        check_task(task)
        assert isinstance(task, EnsembleTask)


def test_check_task_names_what_is_missing():
    with pytest.raises(ValueError, match=r"_NoSample.*'sample\(\)' method"):
        check_task(_NoSample())
    with pytest.raises(ValueError) as exc:
        check_task(_Bad())
    msg = str(exc.value)
    for part in ("'name' must be a non-empty str", "'per_sample' must be a tuple",
                 "reserved field name(s) ['index']", "JSON-able"):
        assert part in msg
    with pytest.raises(ValueError, match="a 'name'"):
        check_task(object())


def test_run_ensemble_checks_the_task_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="not an EnsembleTask"):
        run_ensemble(_NoSample(), 4, seed=1, resume_dir=tmp_path / "r")
    assert not (tmp_path / "r").exists()          # nothing was started


def test_a_protocol_task_runs_and_merges_exactly():
    a = run_ensemble(_Good(), 9, seed=5, options=EnsembleOptions(executor="serial", block_size=2))
    b = run_ensemble(_Good(), 9, seed=5, options=EnsembleOptions(executor="serial", block_size=4))
    _same(a, b)
    assert a.data["counts"].sum() == 9 * 3


# --------------------------------------------------------------------------- progress callback


def test_progress_callback_sees_every_block_after_its_checkpoint(tmp_path):
    seen = []

    def progress(done, total):
        seen.append((done, total, len(list((tmp_path / "r" / "blocks").glob("block_*")))))

    run_ensemble(TASK, 6, seed=1, resume_dir=tmp_path / "r",
                 options=EnsembleOptions(executor="serial", block_size=2, progress=progress))
    assert seen == [(2, 6, 1), (4, 6, 2), (6, 6, 3)]
    with pytest.raises(ValueError, match="progress"):
        run_ensemble(TASK, 6, seed=1, options=EnsembleOptions(progress="yes"))


# --------------------------------------------------------------------------- engine


def test_engine_reaches_default_executor_calls(monkeypatch):
    """Inside ``engine(EnsembleOptions(executor="processes"))`` a run_ensemble without
    options runs with the engine's options, on the engine's pool."""
    used = []

    def on_pool(task, seed, pending, pool, finished):
        used.append(pool)
        for start, stop in pending:
            finished(ens._run_block(task, seed, start, stop))

    monkeypatch.setattr(ens, "_run_on_pool", on_pool)
    with engine(EnsembleOptions(executor="processes", workers=3, block_size=2)) as eng:
        assert ens.active_engine() is eng
        assert ens.current_options() is eng.options
        a = run_ensemble(TASK, 4, seed=2)
        b = run_ensemble(SusceptibilityTask(16, 24), 4, seed=2)
        # explicit options are used as given (no merging with the engine's)
        c = run_ensemble(TASK, 4, seed=2, options=EnsembleOptions(executor="serial"))
    assert c.executor == "serial"
    assert ens.current_options() == EnsembleOptions()
    assert ens.active_engine() is None
    assert len(used) == 2 and used[0] is used[1] is eng.pool and eng.pool.workers == 3
    _same(a, run_ensemble(TASK, 4, seed=2, options=EnsembleOptions(executor="serial")))
    assert b.executor == "processes"


def test_engine_serial_never_starts_a_pool(monkeypatch):
    def no_pool(self):
        raise AssertionError("a pool was started inside engine('serial')")

    monkeypatch.setattr(ens.WorkerPool, "executor", no_pool)
    with engine(EnsembleOptions(executor="serial", block_size=2)):
        res = run_ensemble(TASK, 8, seed=3)
    assert res.executor == "serial"


def test_engine_auto_keeps_the_cost_estimate(monkeypatch):
    """"auto": millisecond work stays in this process even with a pool on offer."""
    def no_pool(self):
        raise AssertionError("a pool was started for a millisecond of work")

    monkeypatch.setattr(ens.WorkerPool, "executor", no_pool)
    with engine(EnsembleOptions(workers=2, block_size=1)) as eng:
        run_ensemble(TASK, 16, seed=3)
        assert not eng.started


def test_explicit_pool_wins_over_the_engines(monkeypatch):
    used = []
    monkeypatch.setattr(ens, "_run_on_pool", lambda task, seed, pending, pool, finished: (
        used.append(pool), [finished(ens._run_block(task, seed, *p)) for p in pending]))
    opts = EnsembleOptions(executor="processes", block_size=2)
    with engine(EnsembleOptions(executor="processes", workers=3)) as eng:
        with ens.WorkerPool(2) as inner:
            run_ensemble(TASK, 4, seed=1, options=opts, pool=inner)
        run_ensemble(TASK, 4, seed=1, options=opts)       # explicit options, shared pool
        # a worker count other than the shared pool's gets a pool of its own
        run_ensemble(TASK, 4, seed=1, options=EnsembleOptions(
            executor="processes", workers=2, block_size=2))
    assert used[:2] == [inner, eng.pool] and used[2] is not eng.pool and used[2].workers == 2


@pytest.mark.parametrize("kwargs, match", [
    (dict(executor="mpi"), "executor"),
    (dict(workers=0), "workers"),
    (dict(executor="serial", scheduler="tcp://127.0.0.1:1"), "needs executor 'dask'"),
    (dict(scheduler=""), "scheduler"),
])
def test_engine_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        with engine(EnsembleOptions(**kwargs)):
            pass
    assert ens.active_engine() is None


def test_engine_with_a_dead_scheduler_fails_before_any_work():
    pytest.importorskip("distributed")
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                                   # nothing listens there now
    with pytest.raises(ConnectionError, match="refused"):
        with engine(EnsembleOptions(scheduler=f"tcp://127.0.0.1:{port}", scheduler_timeout=2)):
            raise AssertionError("entered the engine without a scheduler")
    assert ens.active_engine() is None


@pytest.mark.slow
def test_engine_dask_starts_one_local_cluster_for_all_ensembles(monkeypatch):
    pytest.importorskip("distributed")
    starts = []
    real = ens._dask_client

    def counting(*args):
        starts.append(args)
        return real(*args)

    monkeypatch.setattr(ens, "_dask_client", counting)
    with engine(EnsembleOptions(executor="dask", workers=2, block_size=2)):
        a = run_ensemble(TASK, 6, seed=4)
        # explicit Dask options asking for no other workers share the engine's cluster
        b = run_ensemble(SusceptibilityTask(16, 24), 6, seed=4,
                         options=EnsembleOptions(executor="dask", block_size=3))
    assert len(starts) == 1
    assert a.executor == b.executor == "dask"
    _same(a, run_ensemble(TASK, 6, seed=4, options=EnsembleOptions(executor="serial")))
    _same(b, run_ensemble(SusceptibilityTask(16, 24), 6, seed=4,
                          options=EnsembleOptions(executor="serial")))


@pytest.mark.slow
def test_engine_processes_real_pool_is_bit_identical():
    with engine(EnsembleOptions(executor="processes", workers=2, block_size=2)) as eng:
        a = run_ensemble(TASK, 8, seed=6)
        assert eng.pool.started
    _same(a, run_ensemble(TASK, 8, seed=6, options=EnsembleOptions(executor="serial")))


def test_every_task_of_the_package_satisfies_the_protocol():
    from isostat.lattice.instability import InstabilityTask
    from isostat.packing.instability import PackingPerturbationTask
    from isostat.rigidity.percolation import SweepTask

    for task in (InstabilityTask(10, 10, 1.0), PackingPerturbationTask(20, 1e4, 1e-2),
                 SweepTask(8)):
        check_task(task)
        assert isinstance(task, EnsembleTask)
