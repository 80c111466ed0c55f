"""Tests of isostat.rigidity.analysis: pebble game vs rigidity matrix, classic frameworks, the paper's claims."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isostat.elastic.framework import Framework
from isostat.rigidity.analysis import (analyze_rigidity, backbone, cutting_bonds,
                                       framework_from_edges, framework_from_networkx,
                                       numerical_rigidity, read_graphml, rigidity_matrix,
                                       to_networkx, to_pyrigi, write_graphml)
from isostat.elastic.linalg import maxwell_count

#: Random positions are generic with probability 1; this jitter keeps lattice
#: frameworks away from their special (collinear) geometry.
JITTER = 0.15


def random_framework(rng, n_max=12, fixed_fraction=0.0):
    n = int(rng.integers(2, n_max + 1))
    m = int(rng.integers(0, 3 * n))
    e = rng.integers(0, n, (m, 2))
    e = e[e[:, 0] != e[:, 1]]
    fixed = rng.random(n) < fixed_fraction
    return Framework(rng.random((n, 2)), e, fixed=fixed)


def jittered(fw, seed=0):
    rng = np.random.default_rng(seed)
    return Framework(fw.positions + JITTER * rng.standard_normal(fw.positions.shape), fw.bonds,
                     fixed=fw.fixed, period_x=fw.period_x)


def strip(n, rng=None):
    """Triangle strip: joints 0..n-1, bars (i, i+1), (i, i+2): 2n - 3 bars, minimally rigid."""
    i = np.arange(n)
    pos = np.column_stack([0.5 * i, 0.8 * (i % 2)])
    if rng is not None:
        pos = pos + 0.1 * rng.standard_normal(pos.shape)
    bonds = np.concatenate([np.column_stack([i[:-1], i[1:]]), np.column_stack([i[:-2], i[2:]])])
    return Framework(pos, bonds)


def generate(width, height, ov, seed):
    network = pytest.importorskip("isostat.lattice.network")
    return network.generate_network(width, height, ov=ov, seed=seed)


# ---------------------------------------------------------------- Maxwell counting

def test_maxwell_counts_free_and_pinned():
    fw = strip(7)
    c = maxwell_count(fw)
    assert (c.degrees_of_freedom, c.n_constraints, c.excess, c.verdict) == (11, 11, 0, "isostatic")
    fixed = np.zeros(7, bool)
    fixed[:2] = True
    pinned = Framework(fw.positions, fw.bonds, fixed=fixed)
    c = maxwell_count(pinned)
    # the bar 0-1 joins two fixed joints: it constrains nothing and is redundant
    assert c.pinned and c.degrees_of_freedom == 10 and c.n_constraints == 11
    assert c.n_boundary_bonds == 1 and c.verdict == "hyperstatic"
    res = analyze_rigidity(pinned)
    assert res.n_redundant == 1 and res.redundant[0] and res.floppy_modes == 0
    assert maxwell_count(pinned, pinned=False).degrees_of_freedom == 11
    extra = Framework(fw.positions, np.vstack([fw.bonds, [[0, 3]]]))
    assert maxwell_count(extra).verdict == "hyperstatic"
    fewer = Framework(fw.positions, fw.bonds[1:])
    assert maxwell_count(fewer).verdict == "hypostatic"


def test_maxwell_pinned_needs_fixed_joints():
    with pytest.raises(ValueError, match="pinned"):
        maxwell_count(strip(4), pinned=True)
    with pytest.raises(ValueError, match="pinned"):
        maxwell_count(strip(4), pinned="yes")


# ---------------------------------------------------------------- pebble game vs rigidity matrix

@pytest.mark.parametrize("fixed_fraction", [0.0, 0.3])
def test_pebble_game_matches_numerical_rank(fixed_fraction):
    rng = np.random.default_rng(11 + int(10 * fixed_fraction))
    for _ in range(120):
        fw = random_framework(rng, fixed_fraction=fixed_fraction)
        res = analyze_rigidity(fw)
        num = numerical_rigidity(fw)
        assert res.n_redundant == num.n_redundant
        assert res.floppy_modes == num.floppy_modes
        assert res.n_independent + res.n_redundant == fw.n_bonds
        # the union of overconstrained regions is the support of the self-stresses
        assert np.array_equal(res.overconstrained_bonds(), num.stressable_bonds())


def test_each_region_is_a_circuit_with_one_full_self_stress():
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(40):
        fw = random_framework(rng, fixed_fraction=0.25)
        res = analyze_rigidity(fw)
        regions = res.overconstrained_regions()
        for k in range(len(regions)):
            reg = regions.region(k)
            assert regions.redundant_bonds[k] in reg
            sub = numerical_rigidity(Framework(fw.positions, fw.bonds[reg], fixed=fw.fixed))
            # a circuit: exactly one self-stress, and it loads every bond
            assert sub.n_redundant == 1 and sub.stressable_bonds().all()
            checked += 1
    assert checked > 20


def test_rigid_clusters_are_rigid_and_maximal():
    rng = np.random.default_rng(8)
    for _ in range(30):
        fw = random_framework(rng, n_max=10)
        res = analyze_rigidity(fw)
        joints_of = [set(res.cluster_joints(c).tolist()) for c in range(res.n_clusters)]
        for c, joints in enumerate(joints_of):
            sel = res.cluster_labels == c
            sub = analyze_rigidity(Framework(fw.positions, fw.bonds[sel]))
            # rigid: the cluster's bonds alone hold its joints (isolated joints excluded)
            idx = sorted(joints)
            remap = {v: k for k, v in enumerate(idx)}
            b = np.array([[remap[i], remap[j]] for i, j in fw.bonds[sel]])
            alone = analyze_rigidity(Framework(fw.positions[idx], b))
            assert alone.floppy_modes == 0
            assert sub.n_redundant == alone.n_redundant
        # two rigid clusters share at most one joint
        for a in range(len(joints_of)):
            for b in range(a + 1, len(joints_of)):
                assert len(joints_of[a] & joints_of[b]) <= 1


def test_clusters_match_numerical_rigidity_of_bond_pairs():
    """Two bonds are in one rigid cluster iff adding a bar between their far ends is redundant."""
    rng = np.random.default_rng(21)
    for _ in range(20):
        fw = random_framework(rng, n_max=8)
        res = analyze_rigidity(fw)
        for e in range(fw.n_bonds):
            for f in range(e + 1, fw.n_bonds):
                ends = set(fw.bonds[e]) | set(fw.bonds[f])
                if len(ends) < 3:
                    continue
                # all pairs of the joints of e and f rigidly connected <=> same cluster
                pairs = [(i, j) for i in ends for j in ends if i < j]
                rank0 = numerical_rigidity(fw).rank
                connected = all(
                    numerical_rigidity(Framework(fw.positions, np.vstack([fw.bonds, [p]]))).rank == rank0
                    for p in pairs)
                assert connected == (res.cluster_labels[e] == res.cluster_labels[f])


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 14), st.lists(st.tuples(st.integers(0, 13), st.integers(0, 13)), max_size=40),
       st.lists(st.integers(0, 13), max_size=4))
def test_calladine_index_theorem(n, pairs, fixed_idx):
    bonds = np.array([(a % n, b % n) for a, b in pairs if a % n != b % n], dtype=np.int64).reshape(-1, 2)
    fixed = np.zeros(n, bool)
    fixed[[f % n for f in fixed_idx]] = True
    fw = Framework(np.random.default_rng(n).random((n, 2)), bonds, fixed=fixed)
    res = analyze_rigidity(fw)
    assert res.floppy_modes - res.n_redundant == -res.maxwell.excess
    assert res.floppy_modes >= 0 and 0 <= res.n_redundant <= fw.n_bonds
    assert res.cluster_labels.shape == (fw.n_bonds,) and np.all(res.cluster_labels >= 0)


# ---------------------------------------------------------------- classic frameworks

def test_triangle_strip_is_minimally_rigid():
    for n in (3, 4, 9, 30):
        fw = strip(n)
        res = analyze_rigidity(fw)
        assert fw.n_bonds == 2 * n - 3
        assert res.isostatic and res.n_clusters == 1 and res.n_redundant == 0
        # every bar is essential: removing any one leaves exactly one floppy mode
        for e in range(fw.n_bonds):
            cut = analyze_rigidity(Framework(fw.positions, np.delete(fw.bonds, e, axis=0)))
            assert cut.floppy_modes == 1 and cut.n_redundant == 0


def test_counting_says_rigid_but_overbraced_part_leaves_another_floppy():
    # K4 on 0..3 (one bar too many) plus joints 4, 5 hung on 3 bars: 9 = 2*6 - 3 bars
    pos = np.array([[0, 0], [1, 0.1], [0.9, 1], [0.1, 0.9], [1.6, 1.5], [2.2, 0.4]])
    bonds = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3], [3, 4], [4, 5], [5, 2]])
    fw = Framework(pos, bonds)
    assert maxwell_count(fw).verdict == "isostatic"
    res = analyze_rigidity(fw)
    assert res.n_redundant == 1 and res.floppy_modes == 1 and not res.rigid
    num = numerical_rigidity(fw)
    assert (num.n_redundant, num.floppy_modes) == (1, 1)
    (red,) = np.flatnonzero(res.redundant)
    assert res.overconstrained_region(red).tolist() == [0, 1, 2, 3, 4, 5]
    # the K4 is one rigid cluster; the three hanging bars are three clusters
    assert res.n_clusters == 4
    assert len(set(res.cluster_labels[:6])) == 1 and len(set(res.cluster_labels[6:])) == 3


def test_redundant_bar_stresses_exactly_its_overconstrained_region():
    """The paper's Fig. "networks": bar AB on a minimally rigid network stresses the
    bars that already connect A and B rigidly, and only those."""
    rng = np.random.default_rng(2)
    base = strip(10, rng)
    A, B = 2, 5
    fw = Framework(base.positions, np.vstack([base.bonds, [[A, B]]]))
    res = analyze_rigidity(fw)
    ab = fw.n_bonds - 1
    assert res.n_redundant == 1 and res.redundant[ab]
    region = set(res.overconstrained_region(ab).tolist())
    expected = {e for e, (i, j) in enumerate(fw.bonds) if A <= i <= B and A <= j <= B}
    assert region == expected
    # physics: a length mismatch on AB, relaxed elastically, stresses exactly the region
    num = numerical_rigidity(fw)
    S = num.self_stresses
    mismatch = np.zeros(fw.n_bonds)
    mismatch[ab] = 1.0
    tension = S @ (S.T @ mismatch)   # projection on the self-stresses (k = 1)
    stressed = np.abs(tension) > 1e-9
    assert set(np.flatnonzero(stressed).tolist()) == expected


def test_doubled_bar_and_boundary_bars():
    pos = np.array([[0., 0.], [1., 0.], [0.5, 1.]])
    fw = Framework(pos, np.array([[0, 1], [1, 2], [2, 0], [0, 1]]))
    res = analyze_rigidity(fw)
    assert res.n_redundant == 1 and res.overconstrained_region(3).tolist() == [0, 3]
    fixed = np.array([True, True, False])
    fw = Framework(pos, np.array([[0, 1], [1, 2], [2, 0]]), fixed=fixed)
    res = analyze_rigidity(fw)
    assert res.redundant.tolist() == [True, False, False] and res.floppy_modes == 0
    assert res.boundary_cluster == res.cluster_labels[1] == res.cluster_labels[2]


def test_single_fixed_joint_leaves_the_rotation():
    pos = np.array([[0., 0.], [1., 0.], [0.5, 1.]])
    fw = Framework(pos, np.array([[0, 1], [1, 2], [2, 0]]), fixed=np.array([True, False, False]))
    res = analyze_rigidity(fw)
    assert res.floppy_modes == 1 == numerical_rigidity(fw).floppy_modes


# ---------------------------------------------------------------- the paper's claims on the model

@pytest.mark.parametrize("seed", range(4))
def test_generated_isostatic_network_is_exactly_isostatic(seed):
    net = generate(16, 20, 0.0, seed)
    fw = net.framework()
    res = analyze_rigidity(fw)
    assert res.n_redundant == 0 and res.floppy_modes == 0 and res.isostatic
    assert res.maxwell.verdict == "isostatic"
    # one rigid body with the boundary
    assert res.n_clusters == 1 and np.all(res.cluster_labels == res.boundary_cluster)


@pytest.mark.parametrize("ov", [0.05, 0.3])
def test_overconstrained_sites_are_the_redundant_bonds_and_reach_the_boundary(ov):
    for seed in range(3):
        net = generate(14, 16, ov, seed)
        fw = net.framework()
        res = analyze_rigidity(fw)
        assert res.n_redundant == net.n_overconstrained > 0
        assert res.floppy_modes == 0
        # bonds go in bottom-up: each overconstrained site's third bond is the redundant one
        upper = fw.bonds[res.redundant, 0]
        r, i = np.divmod(upper, net.width)
        assert len(set(upper.tolist())) == len(upper)
        assert np.all(net.overconstrained[r, i])
        regions = res.overconstrained_regions()
        assert len(regions) == net.n_overconstrained and regions.reaches_boundary.all()


def test_generated_network_counts_match_the_periodic_rigidity_matrix():
    for ov, seed in [(0.0, 1), (0.2, 2), (0.6, 3)]:
        net = generate(8, 10, ov, seed)
        fw = jittered(net.framework(), seed)
        res = analyze_rigidity(fw)
        num = numerical_rigidity(fw)
        assert (res.n_redundant, res.floppy_modes) == (num.n_redundant, num.floppy_modes)
        assert np.array_equal(res.overconstrained_bonds(), num.stressable_bonds())


def test_rigidity_matrix_sign_convention():
    fw = Framework(np.array([[0., 0.], [2., 0.]]), np.array([[0, 1]]))
    R = rigidity_matrix(fw).toarray()
    # moving joint 1 along +x (away from 0) lengthens the bar
    assert np.allclose(R, [[-1, 0, 1, 0]])


# ---------------------------------------------------------------- backbone / cutting bonds

def test_backbone_cutting_bonds_are_essential():
    # two braced squares (overconstrained) in series through two single bars
    pos = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.2, 2], [1.1, 2.1], [1, 3], [0, 3.1]], float)
    sq = lambda a, b, c, d: [[a, b], [b, c], [c, d], [d, a], [a, c], [b, d]]
    bonds = np.array(sq(0, 1, 2, 3) + [[3, 4], [2, 5], [2, 4]] + sq(4, 5, 6, 7))
    fw = Framework(pos, bonds)
    bb = backbone(fw, [0, 1], [6, 7])
    assert bb.spans
    assert bb.backbone.all()
    assert set(np.flatnonzero(bb.cutting).tolist()) == {6, 7, 8}
    assert len(set(bb.stressed_clusters[bb.overconstrained].tolist())) == 2
    assert np.array_equal(cutting_bonds(fw, [0, 1], [6, 7]), bb.cutting)
    # removing a cutting bond disconnects the buses; removing an overconstrained one does not
    for e in range(fw.n_bonds):
        rest = Framework(pos, np.delete(bonds, e, axis=0))
        assert backbone(rest, [0, 1], [6, 7]).spans == (not bb.cutting[e])


def test_backbone_rejects_bad_bus_bars():
    fw = strip(5)
    with pytest.raises(ValueError, match="disjoint"):
        backbone(fw, [0, 1], [1, 2])
    with pytest.raises(ValueError, match="sink"):
        backbone(fw, [0], [])
    with pytest.raises(ValueError, match="source"):
        backbone(fw, [0, 9], [3])


# ---------------------------------------------------------------- validation and interop

def test_bad_input():
    with pytest.raises(ValueError, match="Framework"):
        analyze_rigidity(np.zeros((3, 2)))
    res = analyze_rigidity(strip(5))
    with pytest.raises(ValueError, match="independent"):
        res.overconstrained_region(0)
    with pytest.raises(ValueError, match=r"\[0, 6\]"):
        res.overconstrained_regions([7])
    with pytest.raises(ValueError, match="max_joints"):
        numerical_rigidity(strip(20), max_joints=10)
    with pytest.raises(ValueError, match="shape"):
        framework_from_edges(np.array([1, 2, 3]))


def test_empty_and_tiny_frameworks():
    res = analyze_rigidity(Framework(np.zeros((0, 2)), np.zeros((0, 2), int)))
    assert (res.n_bonds, res.floppy_modes, res.n_clusters) == (0, 0, 0)
    two = Framework(np.array([[0., 0.], [1., 0.]]), np.zeros((0, 2), int))
    assert analyze_rigidity(two).floppy_modes == 1 == numerical_rigidity(two).floppy_modes


def test_networkx_and_graphml_round_trip(tmp_path):
    nx = pytest.importorskip("networkx")
    net = generate(6, 7, 0.3, 4)
    fw = net.framework()
    res = analyze_rigidity(fw)
    g = to_networkx(fw, res)
    assert g.number_of_nodes() == fw.n_joints and g.number_of_edges() == fw.n_bonds
    assert sum(d["redundant"] for _, _, d in g.edges(data=True)) == res.n_redundant
    path = tmp_path / "net.graphml"
    write_graphml(fw, path, res)
    back = read_graphml(path)
    assert np.allclose(back.positions, fw.positions) and np.array_equal(back.fixed, fw.fixed)
    assert back.period_x == pytest.approx(fw.period_x)
    res2 = analyze_rigidity(back)
    assert (res2.n_redundant, res2.floppy_modes, res2.n_clusters) == (
        res.n_redundant, res.floppy_modes, res.n_clusters)
    # a plain networkx graph without positions gets generic ones
    G = nx.complete_graph(4)
    fw4 = framework_from_networkx(G)
    assert analyze_rigidity(fw4).n_redundant == 1 == numerical_rigidity(fw4).n_redundant


def test_from_index_arrays():
    fw = framework_from_edges((np.array([0, 1, 2]), np.array([1, 2, 0])), fixed=[0])
    assert fw.n_joints == 3 and fw.fixed.tolist() == [True, False, False]
    assert analyze_rigidity(fw).floppy_modes == 1


def test_pyrigi_agrees_on_random_graphs():
    pyrigi = pytest.importorskip("pyrigi", reason="PyRigi not installed (optional: pip install pyrigi)")
    rng = np.random.default_rng(4)
    for _ in range(15):
        n = int(rng.integers(5, 25))
        m = int(rng.integers(n, 3 * n))
        e = rng.integers(0, n, (m, 2))
        e = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0)  # PyRigi graphs are simple
        fw = framework_from_edges(e, n_joints=n, seed=1)
        res = analyze_rigidity(fw)
        G = to_pyrigi(fw)
        assert isinstance(G, pyrigi.Graph)
        rank = G.spanning_kl_sparse_subgraph(2, 3).number_of_edges()
        assert res.n_independent == rank
        assert res.rigid == G.is_rigid()
        ours = {frozenset(res.cluster_joints(c).tolist()) for c in range(res.n_clusters)}
        theirs = {frozenset(c) for c in G.rigid_components() if len(c) >= 2}
        assert ours == theirs


def test_pyrigi_with_pinned_boundary():
    pytest.importorskip("pyrigi", reason="PyRigi not installed (optional: pip install pyrigi)")
    net = generate(5, 6, 0.0, 2)
    G = to_pyrigi(net.framework(), pin_boundary=True)
    assert G.is_rigid() and analyze_rigidity(net.framework()).isostatic


# ---------------------------------------------------------------- command line

def test_cli_rigidity_json(capsys, tmp_path):
    import json

    from isostat.cli import main

    pytest.importorskip("isostat.lattice.network")
    out = tmp_path / "net.graphml"
    assert main(["rigidity", "--width", "10", "--height", "12", "--ov", "0.2", "--seed", "3",
                 "--regions", "--out", str(out), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("n_sites", "n_bonds", "redundant_bonds", "floppy_modes", "isostatic",
                "rigid_clusters", "seconds"):
        assert key in rec
    assert rec["redundant_bonds"] == rec["overconstrained_sites"] == rec["regions_reaching_boundary"]
    assert rec["floppy_modes"] == 0 and rec["rigid_clusters"] == 1
    assert main(["rigidity", "--graph", str(out), "--json"]) == 0
    back = json.loads(capsys.readouterr().out)
    assert (back["n_bonds"], back["redundant_bonds"]) == (rec["n_bonds"], rec["redundant_bonds"])


def test_cli_rigidity_bad_input(capsys, tmp_path):
    from isostat.cli import main

    assert main(["rigidity", "--width", "10"]) == 2
    assert "--height" in capsys.readouterr().err
    assert main(["rigidity", "--graph", str(tmp_path / "missing.graphml")]) == 2
    assert main(["rigidity", "--width", "5", "--height", "5", "--ov", "2"]) == 2
    assert "ov" in capsys.readouterr().err


def test_stressed_clusters_merge_only_through_shared_bars():
    rng = np.random.default_rng(9)
    k4 = lambda a, b, c, d: [[a, b], [a, c], [a, d], [b, c], [b, d], [c, d]]
    # two K4s sharing one joint: two stressed clusters, each its own rigid cluster
    fw = Framework(rng.random((7, 2)), np.array(k4(0, 1, 2, 3) + k4(3, 4, 5, 6)))
    res = analyze_rigidity(fw)
    lab = res.stressed_clusters()
    assert res.n_redundant == 2 and res.n_clusters == 2
    assert len(set(lab[:6])) == 1 and len(set(lab[6:])) == 1 and lab[0] != lab[6]
    # sharing two joints (bar 2-3 present in both): one stressed cluster; the doubled
    # bar is a third redundant bar
    fw = Framework(rng.random((6, 2)), np.array(k4(0, 1, 2, 3) + k4(2, 3, 4, 5)))
    res = analyze_rigidity(fw)
    assert res.n_redundant == 3 and res.n_clusters == 1
    assert set(res.stressed_clusters().tolist()) == {0}


def test_insertion_order_changes_only_which_bonds_are_flagged():
    rng = np.random.default_rng(13)
    net = generate(8, 10, 0.3, 5)
    cases = [jittered(net.framework())] + [random_framework(rng, fixed_fraction=0.2)
                                           for _ in range(10)]
    for fw in cases:
        base = analyze_rigidity(fw)
        for order in ("reverse", rng.permutation(fw.n_bonds)):
            other = analyze_rigidity(fw, order=order)
            assert (other.n_redundant, other.floppy_modes, other.n_clusters) == (
                base.n_redundant, base.floppy_modes, base.n_clusters)
            assert np.array_equal(other.cluster_labels, base.cluster_labels)
            assert np.array_equal(other.overconstrained_bonds(), base.overconstrained_bonds())
            # the flagged bonds differ; each region is still a circuit (one
            # self-stress, loading all of it)
            for red in np.flatnonzero(other.redundant)[:6]:
                region = other.overconstrained_region(red)
                assert red in region
                sub = numerical_rigidity(Framework(fw.positions, fw.bonds[region], fixed=fw.fixed,
                                                   period_x=fw.period_x))
                assert sub.n_redundant == 1 and sub.stressable_bonds().all()
    with pytest.raises(ValueError, match="order"):
        analyze_rigidity(strip(4), order="sideways")
    with pytest.raises(ValueError, match="permutation"):
        analyze_rigidity(strip(4), order=[0, 0, 1, 2, 3])
