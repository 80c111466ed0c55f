"""Tests of isostat.rigidity.percolation: the diluted lattice, spanning, thresholds, backbone, p_c."""

from __future__ import annotations

import numpy as np
import pytest

from isostat.ensemble.engine import EnsembleOptions
from isostat.elastic.framework import Framework
from isostat.rigidity.percolation import (PC_REFERENCE, _bus_spans, backbone_near_pc,
                                          bond_uniforms, diluted_lattice, estimate_pc,
                                          spanning_probability, spanning_sample,
                                          spanning_thresholds, triangular_lattice)
from isostat.rigidity.analysis import analyze_rigidity, backbone, numerical_rigidity


def test_lattice_geometry():
    for L in (2, 3, 7):
        pos, bonds = triangular_lattice(L)
        assert bonds.shape == (3 * L * L - 4 * L + 1, 2)
        length = np.linalg.norm(pos[bonds[:, 1]] - pos[bonds[:, 0]], axis=1)
        assert np.allclose(length, 1.0)
        assert len(np.unique(np.sort(bonds, axis=1), axis=0)) == len(bonds)
        # every pair of joints at unit distance is bonded (full triangular lattice)
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        assert np.isclose(d, 1.0).sum() // 2 == len(bonds)


def test_full_lattice_is_rigid_and_spans():
    L = 6
    fw = diluted_lattice(L, 1.0)
    res = analyze_rigidity(fw)
    n = L * L
    assert res.floppy_modes == 0 and res.n_clusters == 1
    assert res.n_redundant == fw.n_bonds - (2 * n - 3)
    s = spanning_sample(L, 1.0)
    assert s.spans and s.fraction == 1.0
    assert not spanning_sample(L, 0.0).spans


def test_diluted_lattice_counts_match_rigidity_matrix():
    rng = np.random.default_rng(0)
    for sample, p in enumerate([0.55, 0.66, 0.75, 0.9]):
        fw = diluted_lattice(7, p, sample=sample, seed=3)
        gen = Framework(fw.positions + 0.1 * rng.standard_normal(fw.positions.shape), fw.bonds)
        res, num = analyze_rigidity(fw), numerical_rigidity(gen)
        assert (res.n_redundant, res.floppy_modes) == (num.n_redundant, num.floppy_modes)


def test_spanning_is_monotone_and_thresholds_are_exact():
    L, seed = 10, 5
    th = spanning_thresholds(L, 6, seed)
    for s, t in enumerate(th):
        assert spanning_sample(L, np.nextafter(t, 1), sample=s, seed=seed).spans
        assert not spanning_sample(L, t, sample=s, seed=seed).spans
    # P_span(p) from direct analyses equals the distribution function of the thresholds
    ps = [0.6, 0.66, 0.7, 0.75]
    est = spanning_probability(L, ps, 6, seed)
    assert np.array_equal(est.probability, [(th < p).mean() for p in ps])
    assert np.all(np.diff(est.probability) >= 0)
    assert np.all((est.mean_fraction >= 0) & (est.mean_fraction <= 1))
    assert est.boundary == "open"


def test_spanning_fraction_is_that_of_the_spanning_cluster():
    L = 12
    s = spanning_sample(L, 0.8, sample=1, seed=2)
    fw = diluted_lattice(L, 0.8, sample=1, seed=2)
    res = analyze_rigidity(fw)
    sizes = res.cluster_sizes()
    spanning = [c for c in range(res.n_clusters)
                if (res.cluster_joints(c) < L).any() and (res.cluster_joints(c) >= L * L - L).any()]
    assert s.spans == bool(spanning)
    assert s.spanning_bonds == max(sizes[spanning])
    assert s.fraction == pytest.approx(s.spanning_bonds / fw.n_bonds)


def test_backbone_near_pc_is_overconstrained_clusters_joined_by_cutting_bonds():
    data = backbone_near_pc(12, seed=1)
    assert data.spans and data.n_cutting > 0
    assert np.array_equal(data.backbone, data.overconstrained | data.cutting)
    assert not np.any(data.overconstrained & data.cutting)
    L = data.size
    bottom, top = np.arange(L), np.arange(L * L - L, L * L)
    # at the threshold, the bond that completed the connection is a cutting bond, and
    # cutting bonds are essential while overconstrained backbone bonds are not
    for e in np.flatnonzero(data.backbone)[:40]:
        rest = np.delete(data.bonds, e, axis=0)
        assert _bus_spans(L, rest) == (not data.cutting[e])
    u = bond_uniforms(L, data.sample, data.seed)
    u_present = u[u <= data.p]                  # data.bonds, in lattice order
    assert data.cutting[np.argmax(u_present)]   # the bond that arrived last
    # just below its threshold the sample's bus bars are not rigidly connected
    assert not backbone(Framework(data.positions, triangular_lattice(L)[1][u < data.p]),
                        bottom, top).spans


def test_bad_input():
    with pytest.raises(ValueError, match="size"):
        triangular_lattice(1)
    with pytest.raises(ValueError, match=r"p_values\[1\]"):
        spanning_probability(4, [0.5, 1.2], 2)
    with pytest.raises(ValueError, match="samples"):
        spanning_probability(4, [0.5], 0)
    with pytest.raises(ValueError, match="sizes"):
        estimate_pc([16], 10)


@pytest.mark.slow
def test_threshold_from_crossings_matches_published_value():
    """Crossing of P_L(p) for L = 32 and 64 (200 samples each, ~2 min on 2 cores).

    Allowance: 3 bootstrap errors plus 0.005 for the finite-size shift of the
    crossing (measured: the 16/32 crossing sits 0.01 low, the 32/64 one 0.002 low).
    """
    est = estimate_pc([16, 32, 64], 200, seed=0)
    assert abs(est.p_c - PC_REFERENCE) < 3 * est.p_c_error + 0.005
    # thresholds of finite samples approach p_c from above as L grows
    assert np.all(np.diff(est.mean) < 0) and np.all(est.mean > PC_REFERENCE)


def test_cli_percolation_json(capsys):
    import json

    from isostat.cli import main

    assert main(["percolation", "--size", "8", "--p", "0.5,1.0", "--samples", "3",
                 "--seed", "1", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["boundary"] == "open" and len(rec["results"]) == 2
    lo, hi = rec["results"]
    assert hi["spanning_probability"] == 1.0 and hi["mean_fraction"] == 1.0
    assert 0.0 <= lo["spanning_probability"] <= 1.0
    assert main(["percolation", "--size", "8", "--p", "1.5", "--json"]) == 2


# --- added by issue-12-networks


def test_bond_uniforms_follow_the_engines_seeding_and_the_tasks_use_them():
    from isostat.ensemble.engine import run_ensemble
    from isostat._random import sample_seed
    from isostat.rigidity.percolation import SpanningTask

    L, seed = 8, 4
    m = len(triangular_lattice(L)[1])
    for s in range(3):
        assert np.array_equal(bond_uniforms(L, s, seed),
                              np.random.default_rng(sample_seed(seed, s)).random(m))
    d = run_ensemble(SpanningTask(L, (0.65, 0.8)), 3, seed,
                     options=EnsembleOptions(executor="serial")).data
    for s in range(3):
        for k, p in enumerate((0.65, 0.8)):
            ref = spanning_sample(L, p, sample=s, seed=seed)
            assert d["spans"][s, k] == ref.spans and d["fraction"][s, k] == ref.fraction


def test_threshold_crossing_is_reported_only_where_the_measured_curves_cross():
    from isostat.rigidity.percolation import threshold_crossing

    rng = np.random.default_rng(1)
    wide, narrow = 0.66 + 0.03 * rng.standard_normal(300), 0.66 + 0.01 * rng.standard_normal(300)
    c = threshold_crossing(wide, narrow, n_boot=50)
    assert c.crosses and abs(c.x - 0.66) < 4 * c.err + 0.003
    # two Gaussians of different width always cross somewhere when extrapolated; these
    # measured curves (disjoint ranges) never do, and nothing is reported
    far = threshold_crossing(0.60 + 0.01 * rng.standard_normal(300),
                             0.70 + 0.003 * rng.standard_normal(300), n_boot=20)
    assert not far.crosses and np.isnan(far.x)
