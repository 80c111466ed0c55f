"""Pantographs: the factor-2 lever, its minimality, and blocking by one redundant bond."""

import itertools

import numpy as np
import pytest

from tests.tolerances import ROUNDING
from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice import _kernels
from isostat.lattice.exact import displacements
from isostat.lattice.network import SUPPORTS, generate_network, network_from_config
from isostat.lattice.pantograph import (amplification_statistics, blocked_pantograph_demo,
                                        embed_mechanism, find_pantographs, front_norms,
                                        minimal_pantograph)
from isostat.lattice.stress import elastic_response
from isostat.lattice.perturbation import BondStretch

#: Dense least-squares solves of ~100 DOFs: allow 1000 ulps of the largest displacement.
ELASTIC_TOL = 1000 * np.finfo(float).eps


@pytest.fixture(scope="module")
def embedded():
    return embed_mechanism(minimal_pantograph())


@pytest.fixture(scope="module")
def demo():
    return blocked_pantograph_demo(use_solve_elastic=False)


def _stretch(emb, eps=1.0):
    m = emb.mechanism
    return BondStretch(m.bond_i, m.bond_r, m.bond_kind, eps)


def test_factor_two_is_exact_in_rational_arithmetic(embedded):
    i, r = embedded.site
    exact = displacements(embedded.network, _stretch(embedded), method="rational")
    fast = displacements(embedded.network, _stretch(embedded))
    assert exact.dy[r, i] == 2.0
    assert np.array_equal(exact.dy, fast.dy) and np.array_equal(exact.X, fast.X)


def test_response_is_linear_in_the_stretch(embedded):
    i, r = embedded.site
    field = displacements(embedded.network, _stretch(embedded, eps=-0.375))
    assert field.dy[r, i] == -0.75


def test_embedded_network_is_a_strictly_compressive_isostatic_network(embedded):
    net = embedded.network
    b = net.bond_arrays()
    assert net.is_isostatic
    assert b.force.min() > 0 and embedded.min_force == b.force.min()
    scale = float(b.force.max())
    assert np.abs(net.force_residual()).max() <= ROUNDING * scale
    assert net.boundary_reaction() == pytest.approx(net.total_weight(), rel=ROUNDING * b.n_bonds)


def test_no_amplification_two_below_height_three():
    """Brute force over every configuration of the cone rows h <= 2 (independent of the search)."""
    W, H, r0, i0 = 8, 5, 2, 4
    cone = [(r, i) for r in range(r0, H) for i in range(W)
            if abs(2 * (i - i0) + ((r & 1) - (r0 & 1))) <= r - r0]
    # All 3**6 configurations at once; the 2x2 solves written out from the paper's geometry:
    # a support bond of unit vector d to a neighbour displaced by u fixes d . u_site = d . u - eps.
    cfg = np.array(list(itertools.product(range(3), repeat=len(cone))))
    d = np.array([[0.0, -1.0], [-np.sqrt(3) / 2, -0.5], [np.sqrt(3) / 2, -0.5]])
    largest = 0.0
    for kind in range(3):
        u = {}
        ok = SUPPORTS[cfg[:, 0], kind]
        for k, (r, i) in enumerate(cone):
            p = r % 2
            nbrs = [(r - 2, i), (r - 1, (i + p - 1) % W), (r - 1, (i + p) % W)]
            rhs = np.zeros((len(cfg), 3))
            for b, n in enumerate(nbrs):
                if n in u:
                    rhs[:, b] = u[n] @ d[b]
            if k == 0:
                rhs[:, kind] -= 1.0
            sol = np.zeros((len(cfg), 2))
            for c in range(3):
                bonds = np.flatnonzero(SUPPORTS[c])
                sel = cfg[:, k] == c
                sol[sel] = np.linalg.solve(d[bonds], rhs[sel][:, bonds].T).T
            u[(r, i)] = sol
            if r > r0:
                largest = max(largest, float(np.abs(sol[ok, 1]).max()))
    assert largest < 2.0
    with pytest.raises(ValueError, match="no mechanism"):
        minimal_pantograph(2.0, max_height=2)


def test_minimal_mechanism_values_follow_the_two_by_two_solves():
    m = minimal_pantograph()
    assert m.site_r - m.bond_r == 3 and m.amplification == 2.0
    # Re-propagate the pattern alone with the engine: only the listed sites move.
    c = np.zeros((m.height, m.width), dtype=np.uint8)
    c[:2] = 3
    for i, r, conf in m.moving:
        c[r, i] = conf
    for i, r, allowed in m.still:
        c[r, i] = allowed[0]
    X, Y = np.empty(c.shape), np.empty(c.shape)
    _kernels.displace_full(c, m.width, m.height, 1, m.bond_i, m.bond_r, 0.0, m.bond_kind, 1.0,
                           X, Y)
    moving = {(r, i) for i, r, _ in m.moving}
    moved = {(int(r), int(i)) for r, i in zip(*np.nonzero((X != 0) | (Y != 0)))}
    assert moved == moving
    for (i, r, _), x, y in zip(m.moving, m.X, m.Y):
        assert (X[r, i], Y[r, i]) == (x, y)


def test_vertical_pantograph_moves_straight_up_or_down():
    m = minimal_pantograph(vertical=True)
    emb = embed_mechanism(m)
    i, r = emb.site
    field = displacements(emb.network, _stretch(emb), method="rational")
    assert abs(field.dy[r, i]) == 2.0 and field.dx[r, i] == 0.0
    assert m.size > minimal_pantograph().size


def test_find_pantographs_recovers_the_embedded_mechanism(embedded):
    found = find_pantographs(embedded.network)
    m = embedded.mechanism
    hit = (found.bond == embedded.bond) & (found.site_i == m.site_i) & (found.site_r == m.site_r)
    assert hit.sum() == 1
    k = int(np.flatnonzero(hit)[0])
    assert found.dy[k] == 2.0 and found.mechanism_size[k] == m.size == 4
    assert found.mechanism_size[found.smallest()] <= 4
    assert np.all(found.amplification >= 2.0)


def test_unit_load_at_A_puts_a_stress_of_two_on_B(embedded):
    """Paper Fig. "pantograph", converse: a unitary weight at A produces a stress 2 on B.

    Linear response with a small extra load: a whole unit would make other bonds of this
    small network tensile (the negative response functions behind the instability).
    """
    net = embedded.network
    i, r = embedded.site
    delta = 1e-3
    w = net.weights.copy()
    w[r, i] += delta
    loaded = network_from_config(net.config, weights=w)
    k = embedded.bond
    df = (loaded.bond_arrays().force[k] - net.bond_arrays().force[k]) / delta
    assert df == pytest.approx(2.0, abs=ROUNDING * net.total_weight() / delta)
    with pytest.raises(ValueError, match="tensile"):
        w[r, i] += 1.0
        network_from_config(net.config, weights=w)


def test_pantographs_are_mirror_symmetric():
    net = generate_network(8, 10, seed=21)
    a = find_pantographs(net, max_height=3)
    b = find_pantographs(net.mirrored(), max_height=3)
    assert a.count == b.count
    assert sorted(a.dy.tolist()) == sorted(b.dy.tolist())
    assert sorted(a.dx.tolist()) == pytest.approx(sorted((-b.dx).tolist()))


def test_find_pantographs_agrees_with_a_direct_scan():
    net = generate_network(8, 9, seed=11)
    found = find_pantographs(net, threshold=2.0, max_height=3)
    b = net.bond_arrays()
    expected = 0
    for k in range(b.n_bonds):
        r, i = divmod(int(b.upper[k]), net.width)
        dy = displacements(net, BondStretch(i, r, int(b.kind[k]))).dy
        expected += int((np.abs(dy[r + 1:r + 4]) >= 2.0).sum())
    assert found.count == expected


def test_elastic_solve_reproduces_the_exact_isostatic_field(demo):
    net = demo.embedded.network
    m = demo.embedded.mechanism
    field = displacements(net, BondStretch(m.bond_i, m.bond_r, m.bond_kind, demo.eps))
    scale = max(np.abs(field.dx).max(), np.abs(field.dy).max())
    assert np.abs(demo.free_field[:, :, 0] - field.dx).max() <= ELASTIC_TOL * scale
    assert np.abs(demo.free_field[:, :, 1] - field.dy).max() <= ELASTIC_TOL * scale
    # Isostatic: every bond reaches its new rest length, so no stress builds up.
    assert np.abs(demo.free_force_change).max() <= ELASTIC_TOL
    assert demo.free_dl_B == pytest.approx(demo.eps, abs=ELASTIC_TOL)


def test_one_redundant_bond_at_A_blocks_the_lever(demo):
    assert demo.exact_dy_A == 2.0 * demo.eps
    assert abs(demo.blocked_dy_A) < 0.5 * abs(demo.exact_dy_A)
    assert demo.blocked_dl_B < demo.eps          # B can no longer reach its rest length
    assert np.abs(demo.blocked_force_change).max() > 0.05 * demo.eps
    b = demo.blocked_network.bond_arrays()
    W = demo.blocked_network.width
    bi, br = demo.blocking_site
    redundant = np.flatnonzero((b.upper == br * W + bi) & (b.force == 0))
    assert redundant.size == 1 and redundant[0] in demo.stressed_bonds


def test_blocked_force_changes_are_a_self_stress(demo):
    """No external load: the force changes must balance at every free joint (A^T δf = 0)."""
    fw = demo.blocked_network.framework()
    d = fw.unit_vectors()
    net = np.zeros((fw.n_joints, 2))
    fd = demo.blocked_force_change[:, None] * d
    np.add.at(net, fw.bonds[:, 1], fd)
    np.add.at(net, fw.bonds[:, 0], -fd)
    assert np.abs(net[~fw.fixed]).max() <= ELASTIC_TOL


def test_redundant_bond_off_the_mechanism_changes_nothing(embedded):
    """A redundant bond between two sites that do not move carries no stress."""
    net = embedded.network
    m = embedded.mechanism
    field = displacements(net, _stretch(embedded))
    still = (field.dx == 0) & (field.dy == 0)
    present = net.has_bond()
    lower = net.lattice.lower_neighbour_indices()
    W = net.width
    target = None
    for r in range(net.height - 1, 1, -1):
        for i in range(W):
            missing = int(np.flatnonzero(~present[r, i])[0])
            n = lower[r - 2, i, missing]
            if still[r, i] and still.reshape(-1)[n]:
                target = (i, r)
                break
        if target:
            break
    assert target is not None
    over = np.zeros(net.config.shape, dtype=bool)
    over[target[1], target[0]] = True
    blocked = network_from_config(net.config, overconstrained=over, weights=net.weights)
    eps = np.zeros(blocked.bond_arrays().n_bonds)
    bb = blocked.bond_arrays()
    eps[(bb.upper == m.bond_r * W + m.bond_i) & (bb.kind == m.bond_kind)] = 1.0
    sol = elastic_response(blocked.framework(), eps)
    ia, ra = embedded.site
    assert sol.u[ra * W + ia, 1] == pytest.approx(2.0, abs=ELASTIC_TOL * 10)
    assert np.abs(sol.force_change).max() <= ELASTIC_TOL * 10


@pytest.mark.slow  # the first call of the sparse solver loads its compiled kernels (~2 s)
def test_dense_helper_matches_solve_elastic(demo):
    elasticity = pytest.importorskip("isostat.elastic")
    if not hasattr(elasticity, "solve_elastic"):
        pytest.skip("isostat.elastic.system.solve_elastic is not available in this build")
    other = blocked_pantograph_demo(use_solve_elastic=True)
    assert other.blocked_dy_A == pytest.approx(demo.blocked_dy_A, abs=1e-10)
    assert np.allclose(other.blocked_force_change, demo.blocked_force_change, atol=1e-10)


def test_front_norms_on_a_hand_made_field():
    X = np.zeros((6, 3))
    Y = np.zeros((6, 3))
    Y[2, 1] = 1.0
    X[3, 0] = -2.0
    Y[5, 2] = 0.5
    N = front_norms(X, Y, 2)
    assert N.tolist() == [1.0, 2.0, 2.0, 0.5]


def test_amplification_statistics_shares_and_first_sample():
    st = amplification_statistics(24, 14, 12, seed=3)
    total = st.fraction_amplifying + st.fraction_equal + st.fraction_reducing
    assert total == pytest.approx(1.0)
    assert st.fraction_at_least_2 <= st.fraction_amplifying
    # Recompute sample 0 independently: cone mask, row by row, two-row maxima.
    rng = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(0,)))
    net = generate_network(24, 14, seed=rng)
    kinds = np.flatnonzero(SUPPORTS[net.config[2, 12]])
    kind = int(kinds[rng.integers(len(kinds))])
    field = displacements(net, BondStretch(12, 2, kind))
    cone = net.lattice.cone_mask(12, 2)
    size = np.where(cone, np.maximum(np.sqrt(3) * np.abs(field.dx), np.abs(field.dy)), 0.0)
    rows = [size[r].max() for r in range(2, 14)]
    N = [rows[0]] + [max(rows[h], rows[h - 1]) for h in range(1, len(rows))]
    expect = [np.log2(N[h] / N[h - 1]) for h in range(1, len(N)) if N[h - 1] > 0 and N[h] > 0]
    assert np.allclose(st.log2_factor[:len(expect)], expect, rtol=0, atol=1e-12)
    again = amplification_statistics(24, 14, 12, seed=3)
    assert np.array_equal(st.log2_factor, again.log2_factor)


def test_bad_input_is_rejected_before_work():
    net = generate_network(6, 6, ov=0.5, seed=1)
    with pytest.raises(ValueError, match="isostatic"):
        find_pantographs(net)
    iso = generate_network(6, 6, seed=1)
    with pytest.raises(ValueError, match="threshold"):
        find_pantographs(iso, threshold=0.0)
    with pytest.raises(ValueError, match="max_height"):
        find_pantographs(iso, max_height=0)
    with pytest.raises(ValueError, match="samples"):
        amplification_statistics(8, 8, 0)


# --- added by issue-12-networks


@pytest.mark.slow
def test_growth_error_is_the_scatter_of_repeated_ensembles():
    """The bootstrap over realisations of <log10 a_h> against 12 independent ensembles."""
    runs = [amplification_statistics(200, 100, 100, seed=100 + s,
                                     options=EnsembleOptions(executor="serial"))
            for s in range(12)]
    scatter = np.std([r.lyapunov_log10 for r in runs], ddof=1)
    ratio = np.mean([r.lyapunov_log10_se for r in runs]) / scatter
    assert 0.5 < ratio < 1.6, ratio      # 12 runs: the scatter itself is known to ~20 %


def test_amplification_summary_is_the_pooled_loop_over_the_tasks_records():
    from isostat.ensemble.engine import run_ensemble
    from isostat.lattice.pantograph import AmplificationTask

    st = amplification_statistics(24, 14, 6, seed=3, options=EnsembleOptions(executor="serial"))
    d = run_ensemble(AmplificationTask(24, 14), 6, 3, options=EnsembleOptions(executor="serial")).data
    steps = []
    for N in d["front"]:
        h = np.arange(1, len(N))
        ok = (N[h - 1] > 0) & (N[h] > 0)
        steps.append(np.log2(N[h][ok]) - np.log2(N[h - 1][ok]))
    assert np.array_equal(st.log2_factor, np.concatenate(steps))
    assert st.pantograph_fraction == np.mean(d["pantograph"])
    assert np.isfinite(st.lyapunov_log10_se) and st.lyapunov_log10_se > 0
