"""StressDecayTask: one bottom bond stretched, the response per layer inside its cone (§3)."""

import numpy as np
import pytest

from isostat.lattice.exact import displacements
from isostat.lattice.network import generate_network
from isostat._random import sample_seed
from isostat.lattice.perturbation import BondStretch
from isostat.lattice.stress import StressDecayTask

#: The elastic solve reproduces the exact isostatic field to its forward error (~1e-10).
ELASTIC_VS_EXACT = 1e-8


def _same_network_and_bond(task, seed):
    """The network and bond the task's sample draws from ``seed`` (same generator order)."""
    rng = np.random.default_rng(seed)
    net = generate_network(task.width, task.height, ov=task.ov, seed=rng)
    kinds = np.flatnonzero(net.has_bond()[task.apex_row, task.width // 2])
    return net, int(kinds[rng.integers(len(kinds))])


@pytest.mark.parametrize("k", [0, 1, 2])
def test_isostatic_cone_displacements_equal_the_exact_engine(k):
    task = StressDecayTask(10, 12)
    seed = sample_seed(4, k)
    rec = task.sample(seed)
    net, kind = _same_network_and_bond(task, sample_seed(4, k))
    f = displacements(net, BondStretch(task.width // 2, task.apex_row, kind, 1.0))
    cone = net.lattice.cone_mask(task.width // 2, task.apex_row)
    u = np.hypot(f.dx, f.dy)
    ref = np.array([u[r][cone[r]].mean() for r in range(task.apex_row, task.height)])
    assert np.allclose(rec["layer_displacement"], ref, rtol=ELASTIC_VS_EXACT,
                       atol=ELASTIC_VS_EXACT)
    # No other bond's force changes on an isostatic network (exact zero, to rounding).
    assert rec["trusted"] and rec["max_other_force_change"] < 1e-9
    assert np.all(np.nan_to_num(rec["layer_force_change"]) < 1e-9)


def test_overconstraints_change_forces_far_away():
    task = StressDecayTask(12, 12, ov=0.2)
    recs = [task.sample(sample_seed(2, k)) for k in range(4)]
    assert all(r["trusted"] for r in recs)
    assert max(r["max_other_force_change"] for r in recs) > 1e-6
    far = np.array([r["layer_force_change"][-3:] for r in recs])
    assert np.nanmax(far) > 1e-8


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="height"):
        StressDecayTask(8, 3)
    with pytest.raises(ValueError, match="ov"):
        StressDecayTask(8, 8, ov=1.5)
