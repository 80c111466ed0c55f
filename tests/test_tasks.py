"""Every ensemble task: serial = 2 worker processes = Dask bit for bit; killed and resumed =
uninterrupted (issue 12).  Each helper adds its tasks to TASKS in its own block."""

from __future__ import annotations

import numpy as np
import pytest

from isostat.ensemble import WorkerPool, run_ensemble

TASKS = []

# --- issue 18: isotropic packings (packing_jamming) -------------------------------------------
from isostat.packing_jamming import IsotropicPackingTask  # noqa: E402

from isostat.packing_sweeps import StiffnessSweepTask  # noqa: E402

TASKS.append(pytest.param(IsotropicPackingTask(n_grains=16, pressures=(1e-2, 1e-3)), 4,
                          id="isotropic_packing"))
TASKS.append(pytest.param(StiffnessSweepTask(n_grains=12, stiffnesses=(1e2, 1e4),
                                             susceptibility=True), 4, id="stiffness_sweep"))
# ----------------------------------------------------------------------------------------------


def _same(a, b):
    assert set(a.data) == set(b.data)
    for key in a.data:
        x, y = np.asarray(a.data[key]), np.asarray(b.data[key])
        assert x.shape == y.shape and x.dtype == y.dtype, key
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), key


@pytest.fixture(scope="module")
def pool():
    """One pool of 2 workers for every task (its start-up is paid once)."""
    with WorkerPool(2) as p:
        yield p


@pytest.mark.parametrize("task, samples", TASKS)
def test_serial_equals_two_worker_processes(task, samples, pool):
    serial = run_ensemble(task, samples, seed=3, executor="serial", block_size=1)
    procs = run_ensemble(task, samples, seed=3, executor="processes", workers=2, block_size=1,
                         pool=pool)
    _same(serial, procs)


@pytest.mark.slow
@pytest.mark.parametrize("task, samples", TASKS)
def test_serial_equals_dask(task, samples):
    pytest.importorskip("distributed")
    serial = run_ensemble(task, samples, seed=3, executor="serial", block_size=1)
    dask = run_ensemble(task, samples, seed=3, executor="dask", workers=2, block_size=1)
    _same(serial, dask)


@pytest.mark.parametrize("task, samples", TASKS)
def test_killed_and_resumed_equals_uninterrupted(task, samples, tmp_path):
    full = run_ensemble(task, samples, seed=5, executor="serial", block_size=1)
    # "killed" after half the samples: the checkpoint holds the first blocks only
    half = run_ensemble(task, samples // 2, seed=5, executor="serial", block_size=1,
                        resume_dir=tmp_path)
    assert half.computed_blocks == samples // 2
    resumed = run_ensemble(task, samples, seed=5, executor="serial", block_size=1,
                           resume_dir=tmp_path)
    assert resumed.resumed_blocks == samples // 2
    _same(full, resumed)
