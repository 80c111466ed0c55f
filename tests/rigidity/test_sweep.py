"""Tests of the incremental rigidity sweep (isostat.rigidity._sweep via isostat.rigidity.percolation).

Independent routes: a fresh plain pebble game of the first k bonds at every k
(isostat.rigidity._pebble.pebble_game + rigid_clusters: no cluster tracking, no
triangulation; the route validated against PyRigi and the numerical rank);
explicit unrolled copies of the torus for wrapping; the bisection thresholds
of full one-p analyses; the binomial identity of the canonical ensemble.
"""

from __future__ import annotations

import numpy as np
import pytest

from isostat.ensemble.engine import EnsembleOptions
from isostat.elastic.framework import Framework
from isostat.rigidity.percolation import (SweepTask, bond_uniforms, canonical, curve_grid,
                                          lattice_bonds, spanning_thresholds, sweep,
                                          sweep_ensemble, sweep_state, triangular_lattice)
from isostat.rigidity.analysis import analyze_rigidity


def _partition(labels) -> list:
    groups: dict = {}
    for i, lab in enumerate(np.asarray(labels).tolist()):
        groups.setdefault(lab, []).append(i)
    return sorted(tuple(v) for v in groups.values())


def _fresh(L, boundary, sub):
    """Plain pebble game and rigid clusters of the bonds ``sub`` (the reference route)."""
    from types import SimpleNamespace

    from isostat.rigidity._pebble import pebble_game, rigid_clusters, seed_order

    bonds, _ = lattice_bonds(L, boundary)
    ea = np.ascontiguousarray(bonds[sub, 0])
    eb = np.ascontiguousarray(bonds[sub, 1])
    independent, cover, rsize = pebble_game(L * L, ea, eb)
    labels, nc = rigid_clusters(L * L, ea, eb, cover, seed_order(independent, rsize))
    n_ind = int(independent.sum())
    joints = [np.unique(np.concatenate([ea[labels == c], eb[labels == c]])) for c in range(nc)]
    return SimpleNamespace(n_independent=n_ind, n_redundant=len(sub) - n_ind,
                           floppy_modes=int((cover < 0).sum()) - 3, cluster_labels=labels,
                           n_clusters=nc, cluster_joints=lambda c: joints[c])


def _check_step(L, boundary, order, k, full):
    bonds, _ = lattice_bonds(L, boundary)
    n = L * L
    st = sweep_state(L, order, k, boundary=boundary)
    assert np.array_equal(st["independent"], full.independent[:k])
    sub = order[:k]
    res = _fresh(L, boundary, sub)
    n_ind = int(st["independent"].sum())
    assert n_ind == res.n_independent
    assert k - n_ind == res.n_redundant == full.n_redundant()[k - 1]
    assert 2 * n - 3 - n_ind == res.floppy_modes == full.floppy_modes()[k - 1]
    lab = st["labels"][sub]
    assert _partition(lab) == _partition(res.cluster_labels)
    for r in np.unique(lab):
        ends = bonds[sub][lab == r]
        assert st["n_sites"][r] == len(np.unique(ends))
    if boundary == "open":
        span_b = span_s = 0
        for c in range(res.n_clusters):
            js = res.cluster_joints(c)
            if (js < L).any() and (js >= n - L).any():
                nb = int((res.cluster_labels == c).sum())
                if nb > span_b:
                    span_b, span_s = nb, len(js)
        assert (k >= full.threshold) == (span_b > 0)
        assert full.span_bonds[k - 1] == span_b and full.span_sites[k - 1] == span_s
    return st, res


@pytest.mark.parametrize("boundary,L", [("open", 5), ("periodic", 4)])
def test_sweep_equals_fresh_pebble_game_at_every_step(boundary, L):
    for seed in range(2):
        full = sweep(L, boundary=boundary, rng=seed)
        m = full.n_lattice_bonds
        assert int(full.independent.sum()) == 2 * L * L - 3
        for k in range(1, m + 1):
            _check_step(L, boundary, full.order, k, full)


@pytest.mark.parametrize("boundary,L", [("open", 24), ("periodic", 16)])
def test_sweep_equals_fresh_pebble_game_at_sampled_steps(boundary, L):
    full = sweep(L, boundary=boundary, rng=11)
    m = full.n_lattice_bonds
    ks = sorted({1, m // 3, full.threshold - 1, full.threshold, full.threshold + 1, (3 * m) // 4, m})
    for k in ks:
        _check_step(L, boundary, full.order, k, full)


def _unrolled_wraps(L, bonds, cells, sub, copies=5):
    """Winding bits of the bond set ``sub`` from explicit copies of the torus.

    Lays ``copies × copies`` copies of the cell in the plane (no wrap), adds every
    lifted bond whose two ends fall inside, and looks for a site whose images in two
    different copies lie in one connected component (union–find over lifted sites).
    Returns (wraps in x, wraps in y).
    """
    n = L * L
    C = copies
    parent = np.arange(C * C * n)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def idx(u, v, z):
        return (v * C + u) * n + z

    for e in sub:
        a, b = bonds[e]
        du, dv = cells[e]
        for u in range(C):
            for v in range(C):
                if 0 <= u + du < C and 0 <= v + dv < C:
                    ra, rb = find(idx(u, v, a)), find(idx(u + du, v + dv, b))
                    if ra != rb:
                        parent[ra] = rb
    wx = wy = False
    sites = np.unique(bonds[sub])
    for z in sites:
        comps: dict = {}
        for u in range(C):
            for v in range(C):
                comps.setdefault(find(idx(u, v, z)), []).append((u, v))
        for cells_z in comps.values():      # copies of z joined in the cover
            wx |= len({c[0] for c in cells_z}) > 1
            wy |= len({c[1] for c in cells_z}) > 1
    return wx, wy


def test_periodic_wrapping_against_unrolled_copies():
    L = 4
    bonds, cells = lattice_bonds(L, "periodic")
    m = len(bonds)
    n_checked = n_wrapping = 0
    for seed in range(3):
        full = sweep(L, boundary="periodic", rng=seed)
        for k in range(1, m + 1, 3):
            st = sweep_state(L, full.order, k, boundary="periodic")
            sub = full.order[:k]
            lab = st["labels"][sub]
            any_wrap = False
            for r in np.unique(lab):
                members = sub[lab == r]
                wx, wy = _unrolled_wraps(L, bonds, cells, members)
                fl = int(st["flags"][r])
                assert bool(fl & 4) == wx and bool(fl & 8) == wy, (seed, k, r)
                any_wrap |= wx or wy
                n_checked += 1
                n_wrapping += wx or wy
            assert (k >= full.threshold) == any_wrap
    assert n_wrapping > 10 and n_checked > n_wrapping   # both outcomes exercised


def test_periodic_lattice_geometry():
    L = 6
    bonds, cells = lattice_bonds(L, "periodic")
    assert bonds.shape == (3 * L * L, 2)
    assert len(np.unique(np.sort(bonds, axis=1), axis=0)) == len(bonds)
    assert np.all(np.bincount(bonds.ravel(), minlength=L * L) == 6)
    # the lifted bond has unit length in the plane
    pos, _ = triangular_lattice(L)
    period = np.array([L, L * np.sqrt(3) / 2])
    d = pos[bonds[:, 1]] + cells * period - pos[bonds[:, 0]]
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    with pytest.raises(ValueError, match="even"):
        lattice_bonds(7, "periodic")
    with pytest.raises(ValueError, match="boundary"):
        lattice_bonds(8, "helical")


def test_thresholds_equal_bisection_on_the_same_order():
    from isostat.rigidity.percolation import _spanning_thresholds_bisection

    L, seed, samples = 10, 5, 5
    th = _spanning_thresholds_bisection(L, samples, seed)
    for s in range(samples):
        u = bond_uniforms(L, s, seed)
        order = np.argsort(u, kind="stable")
        res = sweep(L, order=order)
        assert u[order[res.threshold - 1]] == th[s]
    assert np.array_equal(spanning_thresholds(L, samples, seed), th)


def test_measured_crossing_only_where_curves_cross():
    from types import SimpleNamespace

    from isostat.rigidity.percolation import canonical_spanning, measured_crossing

    rng = np.random.default_rng(0)
    m = 3000

    def ens(n_star, size):
        n_star = np.asarray(n_star, dtype=np.int64)
        return SimpleNamespace(size=size, n_lattice_bonds=m, thresholds=n_star / m,
                               data={"threshold": n_star})

    wide = ens(np.round(2000 + 80 * rng.standard_normal(400)), 16)
    narrow = ens(np.round(2000 + 20 * rng.standard_normal(400)), 32)
    c = measured_crossing(wide, narrow, bootstrap=30)
    assert c.crosses and abs(c.p - 2000 / m) < 0.005 and c.p_error < 0.005
    pa = canonical_spanning(wide.data["threshold"], m, [c.p])
    pb = canonical_spanning(narrow.data["threshold"], m, [c.p])
    assert abs(pa - pb) < 0.02
    shifted = ens(narrow.data["threshold"] + 40, 64)   # same shape, to the right: never crosses
    c = measured_crossing(narrow, shifted, bootstrap=10)
    assert not c.crosses and np.isnan(c.p)


def test_ensemble_task_records_are_exact_and_executor_independent(tmp_path):
    from isostat.ensemble.engine import run_ensemble
    from isostat._random import sample_seed

    task = SweepTask(12, "open")
    a = run_ensemble(task, 6, 3, options=EnsembleOptions(executor="serial"))
    b = run_ensemble(task, 6, 3, resume_dir=tmp_path / "r",
                     options=EnsembleOptions(executor="serial", block_size=2))
    for key in task.per_sample + task.summed:
        assert np.array_equal(a.data[key], b.data[key])
    # per-sample record = a sweep with the sample's own Generator
    res = sweep(12, rng=np.random.default_rng(sample_seed(3, 4)))
    assert a.data["threshold"][4] == res.threshold
    grid = curve_grid(12)
    assert np.array_equal(a.data["spanning"], sum((grid >= t) for t in a.data["threshold"]))
    ens = sweep_ensemble(12, 6, 3, options=EnsembleOptions(executor="serial"))
    assert np.array_equal(ens.thresholds, a.data["threshold"] / res.n_lattice_bonds)


def test_canonical_convolution():
    ens = sweep_ensemble(8, 8, 0, options=EnsembleOptions(executor="serial"))
    m = ens.n_lattice_bonds
    # exact spanning probability equals the binomial convolution of the microcanonical one
    p = [0.5, 0.66, 0.8]
    assert np.allclose(ens.canonical(p), canonical(ens.grid, ens.spanning_probability, m, p))
    # a constant curve convolves to itself; the curves are monotone
    assert np.allclose(canonical(ens.grid, np.ones(len(ens.grid)), m, p), 1.0)
    assert np.all(np.diff(ens.spanning_probability) >= 0)
    assert ens.canonical([0.0])[0] == 0.0 and ens.canonical([1.0])[0] == pytest.approx(1.0)


def test_sweep_bad_input():
    with pytest.raises(ValueError, match="boundary"):
        sweep(8, boundary="closed")
    with pytest.raises(ValueError, match="order"):
        sweep(4, order=np.zeros(33, dtype=int))
    with pytest.raises(ValueError, match="rng"):
        sweep(4, rng=-1)
    with pytest.raises(ValueError, match="size"):
        sweep(1)


def test_finite_size_scaling_recovers_synthetic_pc_and_nu():
    from isostat.rigidity.percolation import finite_size_scaling

    rng = np.random.default_rng(4)
    pc, nu, A, B = 0.66, 4 / 3, 0.3, 0.5
    th = {L: pc + L ** (-1 / nu) * (A + B * rng.standard_normal(400)) for L in (16, 32, 64, 128)}
    fss = finite_size_scaling(th, bootstrap=100)
    assert abs(fss.p_c - pc) < 4 * fss.p_c_error and fss.p_c_error < 0.005
    assert abs(fss.nu - nu) < 4 * fss.nu_error
    assert fss.amplitude > 0 and fss.trusted and fss.dof == 2
    assert fss.p_c_systematic < 4 * fss.p_c_error   # no corrections to scaling in the model data
    three = finite_size_scaling({L: th[L] for L in (16, 32, 64)}, bootstrap=20)
    assert not three.trusted and np.isnan(three.p_c_systematic)   # dof = 1 tests nothing
    with pytest.raises(ValueError, match="two sizes"):
        finite_size_scaling({16: th[16]})
    with pytest.raises(ValueError, match="at least 10"):
        finite_size_scaling({16: th[16], 32: th[32][:5]})


def test_finite_size_scaling_says_why_it_is_not_trusted():
    from isostat.rigidity.percolation import finite_size_scaling

    rng = np.random.default_rng(5)
    pc, x, sizes = 0.66, 0.75, (16, 32, 64, 128)
    good = finite_size_scaling({L: pc + L ** -x * (0.3 + 0.5 * rng.standard_normal(400))
                                for L in sizes}, bootstrap=100)
    assert good.trusted and good.warnings == ()
    assert "bootstrap" in good.p_c_error_method and 0.05 <= good.p_chi2_mean <= 1
    # a strong correction to scaling (L^(-2x), the mean only): the fit misses it
    bent = finite_size_scaling({L: pc + L ** -x * (0.3 + 20 * L ** -x
                                                   + 0.5 * rng.standard_normal(4000))
                                for L in sizes}, bootstrap=100)
    assert not bent.trusted and any("chi2" in w or "smallest" in w for w in bent.warnings)
    # widths too noisy (20 samples): 1/nu poorly constrained
    noisy = finite_size_scaling({L: pc + L ** -x * (0.3 + 0.5 * rng.standard_normal(20))
                                 for L in sizes}, bootstrap=100)
    assert not noisy.trusted and any("poorly constrained" in w for w in noisy.warnings)
    few = finite_size_scaling({L: pc + L ** -x * rng.standard_normal(100) for L in sizes[:3]},
                              bootstrap=20)
    assert not few.trusted and any("4 are needed" in w for w in few.warnings)


@pytest.mark.parametrize("boundary", ["open", "periodic"])
def test_spanning_backbone_is_the_stressed_part_of_the_spanning_cluster(boundary):
    from isostat.rigidity.percolation import spanning_backbone

    L = 8
    bb = spanning_backbone(L, boundary=boundary, rng=2)
    assert not np.any(bb.backbone & ~bb.spanning)
    assert bb.backbone_density == bb.backbone.sum() / bb.n_lattice_bonds
    # a bond is stressed iff removing it leaves the rank unchanged (independent route)
    pos = np.random.default_rng(1).random((L * L, 2))
    rank = analyze_rigidity(Framework(pos, bb.bonds)).n_independent
    for e in np.flatnonzero(bb.spanning):
        rest = np.delete(bb.bonds, e, axis=0)
        assert (analyze_rigidity(Framework(pos, rest)).n_independent == rank) == bb.backbone[e]


def test_cli_sweep_json(capsys):
    import json

    from isostat.cli import main

    assert main(["percolation", "--size", "8", "--sweep", "--samples", "4", "--seed", "2",
                 "--boundary", "periodic", "--workers", "1", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("size", "samples", "seed", "boundary", "thresholds", "pc_estimate", "pc_error",
                "seconds"):
        assert key in rec
    assert rec["boundary"] == "periodic" and len(rec["thresholds"]) == 4
    ens = sweep_ensemble(8, 4, 2, boundary="periodic", options=EnsembleOptions(executor="serial"))
    assert rec["thresholds"] == ens.thresholds.tolist()
    assert main(["percolation", "--sizes", "6,8", "--sweep", "--samples", "10", "--workers", "1",
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["sizes"] == [6, 8] and "nu" in rec["fss"] and len(rec["thresholds"]) == 10
    assert main(["percolation", "--size", "7", "--sweep", "--boundary", "periodic"]) == 2
    assert main(["percolation", "--size", "8", "--p", "0.7", "--boundary", "periodic"]) == 2
