"""Observables of the 3D pile: D_z profiles and growth rates, P_h(δz), forces, tasks."""

import math

import numpy as np
import pytest

from isostat.ensemble import run_ensemble
from isostat.lattice3d.exact import stream_realisation
from isostat.lattice3d.network import generate_pile
from isostat.lattice3d.observables import (DistributionTask3D, SusceptibilityTask3D,
                                           estimated_resources, force_distribution, growth_rate,
                                           susceptibility_profile, zero_force_share)


def test_profile_is_the_log_of_the_mean_over_realisations():
    prof = np.array([[-np.inf, 1.0, 2.0], [-np.inf, -np.inf, 3.0]])
    out = susceptibility_profile(prof)
    assert out[0] == -np.inf
    assert out[1] == pytest.approx(math.log10(10 / 2))
    assert out[2] == pytest.approx(math.log10((100 + 1000) / 2))


def test_growth_rate_recovers_a_known_slope_with_a_bootstrap_error():
    rng = np.random.default_rng(1)
    layers = np.arange(60)
    prof = 0.05 * layers[None, :] + rng.normal(0, 0.3, (30, 60))
    g = growth_rate(prof, 5, 59, n_boot=200)
    assert g.realisations == 30 and g.layers == (5, 59)
    assert g.slope_err > 0
    assert abs(g.slope - 0.05) < 4 * g.slope_err + 0.002


def test_zero_force_share_of_the_stream_equals_the_piles():
    for seed in range(3):
        s = stream_realisation(7, 15, seed=seed)
        assert s.zero_force_share == zero_force_share(generate_pile(7, 15, seed=seed))
    assert 0 < s.zero_force_share < 1


def test_force_distribution_is_normalised_with_unit_mean():
    piles = [generate_pile(10, 20, seed=s) for s in range(4)]
    fd = force_distribution(piles, (0, 5, 17), bins=40, q_max=8.0)
    width = np.diff(fd.edges)
    assert (fd.density * width).sum() == pytest.approx(1.0, abs=1e-3)    # q < 8: all but a tail
    centres = 0.5 * (fd.edges[1:] + fd.edges[:-1])
    assert (fd.density * width * centres).sum() == pytest.approx(1.0, abs=0.05)
    assert fd.mean_force[0] < fd.mean_force[1] < fd.mean_force[2]       # load grows with depth
    assert fd.bonds == 4 * 3 * 100 * 3
    with pytest.raises(ValueError, match="depths"):
        force_distribution(piles, (18,))


def test_tasks_run_on_the_ensemble_engine_and_match_the_stream():
    task = SusceptibilityTask3D(6, 12)
    res = run_ensemble(task, 3, 5)
    assert res.data["log10_Dz"].shape == (3,)
    assert np.asarray(res.data["layer_log10_Dz"]).shape == (3, 12)
    one = task.sample(np.random.SeedSequence(5, spawn_key=(1,)))
    assert one["log10_Dz"] == res.data["log10_Dz"][1]
    dist = DistributionTask3D(6, 12, (2, 8))
    out = run_ensemble(dist, 2, 0)
    assert np.asarray(out.data["cone_sites"]).tolist() == [2 * 9, 2 * 36]
    with pytest.raises(ValueError, match="heights"):
        DistributionTask3D(6, 12, (11,))


def test_estimates_state_memory_and_time_before_any_work():
    est = estimated_resources(1000, 1000, 1)
    assert 5e8 < est.bytes < 7e8 and est.seconds > 1
