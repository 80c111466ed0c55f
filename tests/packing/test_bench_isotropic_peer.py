"""The isostat side of the jax-md side by side in ``benchmarks/bench_isotropic.py`` (issue 24.3).

jax-md itself is never imported here (a benchmark-only dependency in its own environment); what
is checked is that the benchmark's peer starts from isostat's own initial state, that the one
summary applied to both codes' results agrees with an all-pairs NumPy recomputation, and that
without the peer the benchmark says so and how to install it.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from isostat.packing import isotropic as iso
from isostat.packing.isotropic import generate_isotropic_packing
from tests.bench_helpers import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_isotropic")


def test_peer_initial_state_is_isostats_own(bench):
    # relaxing the benchmark's initial state with isostat's own relaxation reproduces the
    # direct quench of generate_isotropic_packing bit for bit: the peer starts where isostat
    # starts (the peer comparison runs isostat with ladder=False, jax-md's one-stage protocol)
    n, p = 24, 1e-2
    s, box, d, masses = bench.initial_state(n, seed=3)
    pk = generate_isotropic_packing(n, p, seed=3, ladder=False, minimiser="fire")
    assert np.array_equal(d, pk.diameters)
    assert np.array_equal(masses, pk.masses)
    out = iso._relax(s, box, d, masses, p, pk.contact, pk.mixture, pk.polydispersity, 3,
                     pk.force_tol, pk.pressure_tol, 10**6, (), [], False, False, "fire")
    assert out.steps == pk.steps
    np.testing.assert_array_equal(out.positions, pk.positions)


def test_peer_summary_matches_all_pairs_numpy(bench):
    pk = generate_isotropic_packing(32, 1e-3, seed=2)
    summ = bench.packing_summary(pk, pk.positions, pk.box)
    x, L, r = np.asarray(pk.positions), pk.box, 0.5 * pk.diameters
    i, j = np.triu_indices(pk.n_grains, 1)
    v = x[j] - x[i]
    v -= L * np.round(v / L)
    ov = r[i] + r[j] - np.hypot(v[:, 0], v[:, 1])
    ov = ov[ov > 0]
    assert summ["energy_per_grain"] == pytest.approx(np.sum(ov**2) / 2 / pk.n_grains, rel=1e-12)
    assert summ["phi"] == pytest.approx(np.pi * np.sum(pk.diameters**2) / 4 / L**2, rel=1e-14)
    # z over non-rattlers: 2 m / n_nr with rattlers removed iteratively (< 3 contacts)
    pairs = [(a, b) for a in range(pk.n_grains) for b in range(a + 1, pk.n_grains)
             if r[a] + r[b] > math.dist(x[a] - L * np.round((x[a] - x[b]) / L), x[b])]
    alive = set(range(pk.n_grains))
    while True:
        deg = {g: sum(1 for a, b in pairs if g in (a, b) and a in alive and b in alive)
               for g in alive}
        gone = {g for g, k in deg.items() if k < 3}
        if not gone:
            break
        alive -= gone
    m = sum(1 for a, b in pairs if a in alive and b in alive)
    assert summ["z"] == pytest.approx(2 * m / len(alive), rel=1e-14)
    assert summ["fmax_pd"] == pytest.approx(pk.max_force_residual / pk.pressure, rel=1e-6)


def test_benchmark_without_peer_says_how_to_install(bench, capsys):
    ap = argparse.ArgumentParser()
    ap.add_argument("--pressure", type=float, default=1e-5)
    bench._add_peer_arguments(ap)
    args = ap.parse_args(["--peer-only", "--jaxmd-python", "/nonexistent/python"])
    bench.peer_comparison(args)
    out = capsys.readouterr().out
    assert "jax-md peer absent" in out
    assert "pip install jax jax-md" in out and "--jaxmd-python" in out
