"""Benchmark of the rigidity toolkit (isostat.rigidity / isostat._pebble).

1. Bond-diluted triangular lattice, L x L sites (default L = 1000: 10^6 sites,
   ~3x10^6 lattice bonds), at p = 0.6602 (the rigidity threshold): the full
   analysis — redundant bonds and rigid clusters — timed.  Target: < 60 s.
2. Side by side with PyRigi (optional; pip install pyrigi) on one random graph
   of ~2000 vertices: our full analysis against PyRigi's pebble game
   (``spanning_kl_sparse_subgraph(2, 3)``, the independent bonds) and its
   ``is_rigid``; answers compared.  Goal: >= 1000x.
3. Rigid components against PyRigi's ``rigid_components`` (pebble algorithm,
   which tests vertex pairs) on a smaller random graph (default 200 vertices:
   it costs PyRigi minutes at 500), answers compared.

Run:  python benchmarks/bench_rigidity.py [--size 1000] [--p 0.6602]
          [--pyrigi-n 2000] [--components-n 200] [--no-pyrigi]
All times are wall-clock seconds on this machine, measured in this one run
(first calls warm the numba cache before timing).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def random_graph(n: int, mean_degree: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    m = int(mean_degree * n / 2)
    e = rng.integers(0, n, (3 * m, 2))
    e = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0)
    return e[rng.permutation(len(e))[:m]]


def lattice_benchmark(size: int, p: float, seed: int) -> None:
    from isostat.percolation import bond_uniforms, triangular_lattice
    from isostat.rigidity import analyze_rigidity
    from isostat.framework import Framework

    analyze_rigidity(Framework(np.random.rand(4, 2), np.array([[0, 1], [1, 2], [2, 0], [2, 3]])))
    t0 = time.perf_counter()
    pos, bonds = triangular_lattice(size)
    sub = bonds[bond_uniforms(size, 0, seed) < p]
    fw = Framework(pos, sub)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = analyze_rigidity(fw)
    t_analysis = time.perf_counter() - t0
    sizes = res.cluster_sizes()
    print(f"[lattice] L = {size}: {size * size} sites, {len(bonds)} lattice bonds, "
          f"{fw.n_bonds} present at p = {p}")
    print(f"[lattice] build {t_build:.2f} s; full analysis (pebble game + rigid clusters) "
          f"{t_analysis:.2f} s  (target < 60 s: {'met' if t_analysis < 60 else 'MISSED'})")
    print(f"[lattice] redundant {res.n_redundant}, floppy modes {res.floppy_modes}, "
          f"rigid clusters {res.n_clusters}, largest {int(sizes.max())} bonds")


def pyrigi_benchmark(n: int, n_comp: int, seed: int) -> None:
    try:
        import pyrigi  # noqa: F401
    except ImportError:
        print("[pyrigi] PyRigi not installed (pip install pyrigi): comparison skipped")
        return
    from isostat.rigidity import analyze_rigidity, framework_from_edges, to_pyrigi

    for label, nv, degree in (("rank", n, 4.4), ("components", n_comp, 4.4)):
        fw = framework_from_edges(random_graph(nv, degree, seed), n_joints=nv, seed=seed)
        analyze_rigidity(fw)
        reps = 20
        t0 = time.perf_counter()
        for _ in range(reps):
            res = analyze_rigidity(fw)
        t_ours = (time.perf_counter() - t0) / reps
        G = to_pyrigi(fw)
        if label == "rank":
            t0 = time.perf_counter()
            sparse = G.spanning_kl_sparse_subgraph(2, 3)
            t_rank = time.perf_counter() - t0
            t0 = time.perf_counter()
            rigid = G.is_rigid()
            t_rigid = time.perf_counter() - t0
            same = sparse.number_of_edges() == res.n_independent and rigid == res.rigid
            print(f"[pyrigi] random graph n = {nv}, m = {fw.n_bonds}: ours (full analysis, "
                  f"mean of {reps}) {t_ours * 1e3:.2f} ms")
            print(f"[pyrigi]   PyRigi spanning_kl_sparse_subgraph(2,3) {t_rank:.2f} s -> ratio "
                  f"{t_rank / t_ours:.0f}x; is_rigid {t_rigid:.2f} s -> ratio {t_rigid / t_ours:.0f}x")
            print(f"[pyrigi]   independent bonds ours {res.n_independent} vs PyRigi "
                  f"{sparse.number_of_edges()}; rigid {res.rigid} vs {rigid}: "
                  f"{'identical' if same else 'DIFFERENT'}")
        else:
            t0 = time.perf_counter()
            comps = G.rigid_components()
            t_comp = time.perf_counter() - t0
            theirs = {frozenset(c) for c in comps if len(c) >= 2}
            ours = {frozenset(res.cluster_joints(c).tolist()) for c in range(res.n_clusters)}
            print(f"[pyrigi] random graph n = {nv}, m = {fw.n_bonds}: rigid components ours "
                  f"{t_ours * 1e3:.2f} ms, PyRigi {t_comp:.2f} s -> ratio {t_comp / t_ours:.0f}x; "
                  f"{len(ours)} vs {len(theirs)} components: "
                  f"{'identical' if ours == theirs else 'DIFFERENT'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1000)
    ap.add_argument("--p", type=float, default=0.6602)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pyrigi-n", type=int, default=2000)
    ap.add_argument("--components-n", type=int, default=200)
    ap.add_argument("--no-pyrigi", action="store_true")
    args = ap.parse_args()
    lattice_benchmark(args.size, args.p, args.seed)
    if not args.no_pyrigi:
        pyrigi_benchmark(args.pyrigi_n, args.components_n, args.seed)


if __name__ == "__main__":
    main()
