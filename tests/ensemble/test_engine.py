"""Ensembles: identical results for any executor, kill and resume, lost Dask workers."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from isostat.lattice.observables import DistributionTask, SusceptibilityTask
from isostat.ensemble.task import (MIN_BLOCK_SECONDS, _merge, _run_block, block_size_for,
                                   default_block_size)
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.lattice.exact import stream_realisation
from isostat._random import sample_seed

TASK = SusceptibilityTask(24, 30)


def _same(a, b):
    assert a.data.keys() == b.data.keys()
    for k in a.data:
        assert np.array_equal(a.data[k], b.data[k]), k


def test_sample_is_recomputable_alone():
    res = run_ensemble(TASK, 7, seed=4, options=EnsembleOptions(executor="serial"))
    k = 5
    alone = stream_realisation(24, 30, seed=sample_seed(4, k))
    assert res.data["log10_Dy"][k] == alone.log10_Dy
    assert np.array_equal(res.data["index"], np.arange(7))


def test_block_size_and_order_do_not_matter():
    a = run_ensemble(TASK, 10, seed=1, options=EnsembleOptions(executor="serial", block_size=1))
    b = run_ensemble(TASK, 10, seed=1, options=EnsembleOptions(executor="serial", block_size=4))
    _same(a, b)
    # merging blocks in a scrambled order gives the same state
    blocks = [_run_block(TASK, 1, s, min(10, s + 3)) for s in range(0, 10, 3)]
    merged = _merge(TASK, blocks[::-1])
    for k in a.data:
        assert np.array_equal(merged[k], a.data[k])


def test_one_vs_two_worker_processes_identical():
    a = run_ensemble(TASK, 8, seed=2, options=EnsembleOptions(executor="serial"))
    b = run_ensemble(TASK, 8, seed=2,
                     options=EnsembleOptions(executor="processes", workers=2, block_size=2))
    _same(a, b)


def test_dask_local_cluster_identical():
    pytest.importorskip("distributed", reason="Dask is an optional extra (isostat[dask])")
    a = run_ensemble(TASK, 6, seed=3, options=EnsembleOptions(executor="serial"))
    b = run_ensemble(TASK, 6, seed=3,
                     options=EnsembleOptions(executor="dask", workers=2, block_size=2))
    _same(a, b)


def test_histogram_merge_equals_histogram_of_union():
    task = DistributionTask(40, 60, (20, 50))
    both = run_ensemble(task, 6, seed=5, options=EnsembleOptions(executor="serial", block_size=6))
    parts = [_run_block(task, 5, 0, 2), _run_block(task, 5, 2, 6)]
    merged = _merge(task, parts)
    for key in ("zero", "positive", "negative", "cone_sites"):
        assert np.array_equal(merged[key], both.data[key])
    # and equals the histogram of all samples' values, binned directly
    direct = np.zeros_like(both.data["positive"])
    for k in range(6):
        s = stream_realisation(40, 60, seed=sample_seed(5, k), hist_heights=(20, 50))
        direct += s.histograms.positive
    assert np.array_equal(direct, both.data["positive"])


def test_resume_directory_guards_parameters(tmp_path):
    run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path, options=EnsembleOptions(executor="serial"))
    again = run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial"))
    # every stored block resumed (one block: the task's samples are cheap, block_size_for)
    assert again.computed_blocks == 0 and again.resumed_blocks == len(list(
        (tmp_path / "blocks").glob("block_*.npz"))) >= 1
    with pytest.raises(ValueError, match="different parameters"):
        run_ensemble(TASK, 4, seed=1, resume_dir=tmp_path,
                     options=EnsembleOptions(executor="serial"))
    assert (tmp_path / "result.npz").exists() and (tmp_path / "result.json").exists()
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["params"]["width"] == 24 and meta["isostat_version"]


def test_killed_run_resumes_to_the_identical_result(tmp_path):
    """A real subprocess is SIGKILLed mid-run; the re-run skips finished blocks."""
    samples = 400
    cmd = [sys.executable, "-m", "isostat.cli", "susceptibility", "--width", "120", "--height",
           "120", "--samples", str(samples), "--seed", "11", "--workers", "1", "--block-size",
           "1", "--resume", str(tmp_path), "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    blocks = tmp_path / "blocks"
    deadline = time.time() + 60
    while time.time() < deadline:
        if blocks.exists() and len(list(blocks.glob("block_*.npz"))) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(list(blocks.glob("block_*.npz")))
    assert 3 <= done_before < samples, "the run must be killed part-way"
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rec = json.loads(out)
    assert rec["resumed_blocks"] == done_before
    assert rec["computed_blocks"] == samples - done_before
    full = run_ensemble(SusceptibilityTask(120, 120), samples, seed=11,
                        options=EnsembleOptions(executor="serial"))
    resumed = np.load(tmp_path / "result.npz")
    assert np.array_equal(resumed["log10_Dy"], full.data["log10_Dy"])
    assert rec["log10_Dy_mean"] == pytest.approx(
        __import__("isostat.stats", fromlist=["x"]).summarize_log_values(
            full.data["log10_Dy"]).log10_mean, rel=0, abs=0)


@dataclass(frozen=True)
class KillFirstWorker:
    """Wraps a task; the first sample computed anywhere kills its worker process."""

    inner: SusceptibilityTask
    marker: str
    name: str = "susceptibility"
    per_sample = SusceptibilityTask.per_sample
    summed = ()

    def params(self):
        return self.inner.params()

    def sample(self, seed):
        if not os.path.exists(self.marker):
            Path(self.marker).write_text("killed")
            os._exit(1)                         # the worker dies mid-task
        return self.inner.sample(seed)


def test_lost_dask_worker_loses_and_duplicates_nothing(tmp_path):
    pytest.importorskip("distributed", reason="Dask is an optional extra (isostat[dask])")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        task = KillFirstWorker(TASK, str(tmp_path / "marker"))
        res = run_ensemble(task, 6, seed=7,
                           options=EnsembleOptions(executor="dask", workers=2, block_size=1))
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (tmp_path / "marker").exists(), "a worker must have been killed"
    ref = run_ensemble(TASK, 6, seed=7, options=EnsembleOptions(executor="serial"))
    assert np.array_equal(res.data["index"], np.arange(6))
    assert np.array_equal(res.data["log10_Dy"], ref.data["log10_Dy"])


def test_default_block_size_depends_on_samples_only():
    assert default_block_size(1) == 1
    assert default_block_size(64) == 1
    assert default_block_size(10_000) == 32


def test_cheap_samples_share_a_block_and_the_result_does_not_change():
    # at least MIN_BLOCK_SECONDS of estimated work a block, at most every sample
    assert default_block_size(300, 1e-3) == math.ceil(MIN_BLOCK_SECONDS / 1e-3)
    assert default_block_size(300, 1e-6) == 300
    assert default_block_size(300, 10.0) == default_block_size(300) == 5
    assert default_block_size(300, float("nan")) == default_block_size(300, 0.0) == 5
    assert block_size_for(TASK, 64) == default_block_size(64, TASK.estimated_sample_seconds())
    # the engine's default blocks are block_size_for's; the numbers those of one sample a block
    res = run_ensemble(TASK, 9, seed=2, options=EnsembleOptions(executor="serial"))
    assert res.computed_blocks == math.ceil(9 / block_size_for(TASK, 9)) < 9
    one = run_ensemble(TASK, 9, seed=2, options=EnsembleOptions(executor="serial", block_size=1))
    assert one.computed_blocks == 9
    for key in one.data:
        assert np.array_equal(res.data[key], one.data[key])


@pytest.mark.parametrize("kwargs, match", [
    (dict(samples=0), "samples"), (dict(samples=3, seed=-1), "seed"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        run_ensemble(TASK, **kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(executor="mpi"), "executor"), (dict(workers=0), "workers"),
    (dict(block_size=0), "block_size"), (dict(scheduler_timeout=0), "scheduler_timeout"),
    (dict(on_version_change="keep"), "on_version_change"), (dict(dask_retries=-1), "dask_retries"),
])
def test_bad_options_fail_when_the_options_are_made(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EnsembleOptions(**kwargs)


def test_options_are_frozen_and_not_a_dict():
    opts = EnsembleOptions(workers=2)
    with pytest.raises(AttributeError):
        opts.workers = 3
    with pytest.raises(TypeError, match="EnsembleOptions"):
        run_ensemble(TASK, 2, options={"executor": "serial"})


def test_small_work_runs_in_process_without_starting_a_pool(monkeypatch):
    import isostat.ensemble.engine as ens

    def no_pool(self):
        raise AssertionError("a pool was started for a millisecond of work")

    monkeypatch.setattr(ens.WorkerPool, "executor", no_pool)
    res = run_ensemble(TASK, 64, seed=1, options=EnsembleOptions(workers=2, block_size=1))  # auto
    _same(res, run_ensemble(TASK, 64, seed=1, options=EnsembleOptions(executor="serial")))
    # a task without a cost estimate is timed on its first block, then stays here too
    untimed = _NoEstimate(24, 30)
    assert not hasattr(untimed, "estimated_sample_seconds")
    run_ensemble(untimed, 16, seed=1, options=EnsembleOptions(workers=2, block_size=4))


@dataclass(frozen=True)
class _NoEstimate:
    width: int
    height: int
    name: str = "no-estimate"
    per_sample = ("log10_Dy",)
    summed = ()

    def params(self):
        return {"width": self.width, "height": self.height}

    def sample(self, seed):
        return {"log10_Dy": stream_realisation(self.width, self.height, seed=seed).log10_Dy}


def test_pool_pays_only_when_the_work_outweighs_its_start_up():
    from isostat.ensemble.executors import POOL_START_SECONDS, WorkerPool, _pool_pays

    pool = WorkerPool(2)
    assert not _pool_pays(1e-3, 1000, pool)                 # 1 s of work: stay here
    assert _pool_pays(0.5, 100, pool)                       # 50 s of work: start the pool
    assert not _pool_pays(100.0, 1, pool)                   # one sample: nothing to share
    assert not _pool_pays(10.0, 100, WorkerPool(1))         # one worker: never
    # once started, the pool's start-up is paid: smaller work goes to it too
    pool._executor = object()
    assert _pool_pays(POOL_START_SECONDS / 10, 20, pool)


def test_one_shared_pool_serves_every_ensemble_given_it(monkeypatch):
    import isostat.ensemble.engine as ens

    starts = []
    real = ens.WorkerPool.executor

    def counting(self):
        if self._executor is None:
            starts.append(self)
        return real(self)

    monkeypatch.setattr(ens.WorkerPool, "executor", counting)
    opts = EnsembleOptions(executor="processes", block_size=2)
    with ens.WorkerPool(2) as pool:
        a = [run_ensemble(SusceptibilityTask(24, H), 4, seed=2, options=opts, pool=pool)
             for H in (20, 30, 40)]
    assert len(starts) == 1
    for H, res in zip((20, 30, 40), a):
        _same(res, run_ensemble(SusceptibilityTask(24, H), 4, seed=2,
                                options=EnsembleOptions(executor="serial")))
