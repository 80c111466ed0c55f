"""Every ensemble task: serial = 2 worker processes = Dask bit for bit; killed and resumed =
uninterrupted (issue 12).  Each helper adds its tasks to TASKS in its own block."""

from __future__ import annotations

import numpy as np
import pytest

from isostat.ensemble.executors import WorkerPool
from isostat.ensemble.engine import EnsembleOptions, run_ensemble

TASKS = []

# --- issue 12 response: figures 5, 6, 7 (response, stress, distribution tasks) ----------------
from isostat.lattice.observables import DistributionTask  # noqa: E402
from isostat.lattice.response import ForceDistributionTask, ResponseScalingTask  # noqa: E402
from isostat.lattice.stress import StressDecayTask  # noqa: E402

TASKS.append(pytest.param(ResponseScalingTask(8, 10), 4, id="response_scaling"))
TASKS.append(pytest.param(ForceDistributionTask(8, 10, (0, 5), weight_disorder=0.3), 4,
                          id="force_distribution"))
TASKS.append(pytest.param(StressDecayTask(8, 8, ov=0.1), 4, id="stress_decay_ov"))
TASKS.append(pytest.param(StressDecayTask(8, 8), 4, id="stress_decay_iso"))
TASKS.append(pytest.param(DistributionTask(12, 12, (4, 9), sample_histograms=True), 4,
                          id="distribution_sample_histograms"))

# --- issue 18: isotropic packings (packing_jamming) -------------------------------------------
from isostat.packing.jamming import IsotropicPackingTask  # noqa: E402
from isostat.packing.sweeps import StiffnessSweepTask  # noqa: E402

TASKS.append(pytest.param(IsotropicPackingTask(n_grains=16, pressures=(1e-2, 1e-3)), 4,
                          id="isotropic_packing"))
TASKS.append(pytest.param(StiffnessSweepTask(n_grains=12, stiffnesses=(1e2, 1e4),
                                             susceptibility=True), 4, id="stiffness_sweep"))

# --- issue-12-networks: ladder, percolation, rigidity, pantographs, generation rule -----------
from isostat.lattice.ladder import LadderTask  # noqa: E402
from isostat.lattice.network import NetworkStatisticsTask  # noqa: E402
from isostat.lattice.pantograph import AmplificationTask, PantographDensityTask  # noqa: E402
from isostat.rigidity.percolation import BackboneTask, SpanningTask, SweepTask, ThresholdTask  # noqa: E402
from isostat.lattice.rigidity import NetworkRigidityTask  # noqa: E402

TASKS.append(pytest.param(LadderTask(30, 0.2), 4, id="ladder"))
TASKS.append(pytest.param(SpanningTask(6, (0.6, 0.7)), 4, id="spanning"))
TASKS.append(pytest.param(ThresholdTask(6), 4, id="threshold"))
TASKS.append(pytest.param(SweepTask(8, "periodic"), 4, id="sweep_periodic"))
TASKS.append(pytest.param(BackboneTask(8, "open"), 4, id="backbone"))
TASKS.append(pytest.param(NetworkRigidityTask(8, 0.2), 4, id="network_rigidity"))
TASKS.append(pytest.param(AmplificationTask(16, 10), 4, id="amplification"))
TASKS.append(pytest.param(PantographDensityTask(8), 4, id="pantograph_density"))
TASKS.append(pytest.param(NetworkStatisticsTask(10, 10), 4, id="network_statistics"))

# --- the engine's own tasks and the instability experiment (figures 3, 4, 11) -----------------
from isostat.lattice.observables import SusceptibilityTask  # noqa: E402
from isostat.lattice.instability import InstabilityTask  # noqa: E402
from isostat.packing.instability import PackingPerturbationTask  # noqa: E402

TASKS.append(pytest.param(SusceptibilityTask(12, 16), 4, id="susceptibility"))
TASKS.append(pytest.param(SusceptibilityTask(8, 8, ov=0.1), 4, id="susceptibility_ov"))
TASKS.append(pytest.param(InstabilityTask(10, 12, 1e-3), 4, id="instability"))
TASKS.append(pytest.param(InstabilityTask(8, 8, 1e-3, ov=0.1), 4, id="instability_ov"))
TASKS.append(pytest.param(PackingPerturbationTask(10, 1e4, 1e-3), 4,
                          id="packing_perturbation"))
# Not listed: SuperpositionDetailTask (arrays of a size that varies between packings, so
# only samples = 1 is defined; figure 10 runs it once) and cli._sweep.PointsTask (a sweep's
# grid points; equal to individual runs in test_cli_contract).
# ----------------------------------------------------------------------------------------------


def _same(a, b):
    assert set(a.data) == set(b.data)
    for key in a.data:
        x, y = np.asarray(a.data[key]), np.asarray(b.data[key])
        assert x.shape == y.shape and x.dtype == y.dtype, key
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), key


@pytest.fixture(scope="module")
def two_workers():
    """One pool of 2 worker processes for every task (a pool start costs ~1 s)."""
    with WorkerPool(2) as pool:
        yield pool


@pytest.mark.parametrize("task, samples", TASKS)
def test_serial_equals_two_worker_processes(task, samples, two_workers):
    serial = run_ensemble(task, samples, seed=3,
                          options=EnsembleOptions(executor="serial", block_size=1))
    procs = run_ensemble(task, samples, seed=3, pool=two_workers,
                         options=EnsembleOptions(executor="processes", block_size=1))
    assert procs.executor != "serial"
    _same(serial, procs)


@pytest.mark.slow
@pytest.mark.parametrize("task, samples", TASKS)
def test_serial_equals_dask(task, samples):
    pytest.importorskip("distributed")
    serial = run_ensemble(task, samples, seed=3,
                          options=EnsembleOptions(executor="serial", block_size=1))
    dask = run_ensemble(task, samples, seed=3,
                        options=EnsembleOptions(executor="dask", workers=2, block_size=1))
    _same(serial, dask)


@pytest.mark.parametrize("task, samples", TASKS)
def test_killed_and_resumed_equals_uninterrupted(task, samples, tmp_path):
    full = run_ensemble(task, samples, seed=5,
                        options=EnsembleOptions(executor="serial", block_size=1))
    # "killed" after half the samples: the checkpoint holds the first blocks only
    half = run_ensemble(task, samples // 2, seed=5, resume_dir=tmp_path,
                        options=EnsembleOptions(executor="serial", block_size=1))
    assert half.computed_blocks == samples // 2
    resumed = run_ensemble(task, samples, seed=5, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=1))
    assert resumed.resumed_blocks == samples // 2
    _same(full, resumed)
