"""Benchmark of the rigidity toolkit (isostat.rigidity.analysis / isostat.rigidity._pebble).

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

4. The incremental sweep (isostat.rigidity.percolation.sweep: all bonds inserted in
   random order, rigid clusters kept up to date; one pass gives the whole
   curve) side by side with NZRP (C++, Javerzat & Bouzid, GPL-3; source in
   ../shared/anchors/nzrp, or --nzrp DIR): NZRP is copied to a temporary
   directory and built there with ``make o=1`` (never into this package);
   skipped with a message when the source or a compiler is absent.  NZRP
   uses periodic boundaries, so the ratio is against isostat's periodic
   sweep (the open one is timed too).  Runs alternate (isostat, NZRP,
   isostat, …) so that machine load hits both alike; medians and the ratio
   of medians are reported.  Target: isostat/NZRP <= 2 at L = 256 and 512.
5. The one-p analysis (analyze_rigidity) at p = 0.66 and 0.9 (default
   L = 256).  Target: t(0.9) / t(0.66) <= 2.

Run:  python benchmarks/bench_rigidity.py [--size 1000] [--p 0.6602]
          [--pyrigi-n 2000] [--components-n 200] [--no-pyrigi]
          [--sweep-sizes 64,128,256,512,1024] [--nzrp-max 512] [--reps 3]
          [--per-p-size 256] [--only sweep,per-p,lattice,pyrigi]
All times are wall-clock seconds on this machine, measured in this one run
(first calls warm the numba cache before timing).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def random_graph(n: int, mean_degree: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    m = int(mean_degree * n / 2)
    e = rng.integers(0, n, (3 * m, 2))
    e = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0)
    return e[rng.permutation(len(e))[:m]]


def lattice_benchmark(size: int, p: float, seed: int) -> None:
    from isostat.rigidity.percolation import bond_uniforms, triangular_lattice
    from isostat.rigidity.analysis import analyze_rigidity
    from isostat.elastic.framework import Framework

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
    print(f"[lattice] build {t_build:.2f} s; full analysis (rigidity sweep: independence + rigid clusters) "
          f"{t_analysis:.2f} s  (target < 60 s: {'met' if t_analysis < 60 else 'MISSED'})")
    print(f"[lattice] redundant {res.n_redundant}, floppy modes {res.floppy_modes}, "
          f"rigid clusters {res.n_clusters}, largest {int(sizes.max())} bonds")


def pyrigi_benchmark(n: int, n_comp: int, seed: int) -> None:
    try:
        import pyrigi  # noqa: F401
    except ImportError:
        print("[pyrigi] PyRigi not installed (pip install pyrigi): comparison skipped")
        return
    from isostat.rigidity.analysis import analyze_rigidity, framework_from_edges, to_pyrigi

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


def _default_nzrp() -> Path:
    """``../shared/anchors/nzrp`` next to the repository (or next to any parent folder)."""
    for parent in Path(__file__).resolve().parents[1:]:
        cand = parent / "shared" / "anchors" / "nzrp"
        if cand.exists():
            return cand
    return Path(__file__).resolve().parents[2] / "shared" / "anchors" / "nzrp"


NZRP_DEFAULT = _default_nzrp()


def build_nzrp(source: Path, workdir: Path) -> Path | None:
    """Copy NZRP's tree to ``workdir`` and build it there (``make o=1``); the executable or None."""
    import shutil
    import subprocess

    if not (source / "code" / "makefile").exists():
        print(f"[sweep] NZRP source not found at {source}: comparison skipped")
        return None
    if shutil.which("make") is None or shutil.which("g++") is None:
        print("[sweep] make or g++ not found: NZRP comparison skipped")
        return None
    dst = workdir / "nzrp"
    shutil.copytree(source, dst)
    for path in dst.rglob("*"):
        path.chmod(path.stat().st_mode | 0o200)
    (dst / "code").chmod(0o755)
    (dst / "res").mkdir()
    r = subprocess.run(["make", "o=1"], cwd=dst / "code", capture_output=True, text=True)
    exe = dst / "code" / "rp.exe"
    if r.returncode != 0 or not exe.exists():
        print(f"[sweep] NZRP build failed: comparison skipped\n{r.stderr[-2000:]}")
        return None
    return exe


def nzrp_trial_seconds(exe: Path, L: int, trials: int, run: int) -> tuple[list[float], int]:
    """Run NZRP (``rp.exe L T run``); per-trial times from its LOG file, and max RSS (KB)."""
    import subprocess

    subprocess.run([str(exe), str(L), str(trials), str(run)], cwd=exe.parent, check=True,
                   capture_output=True)
    log = exe.parent.parent / "res" / f"LOG_L{L}_T{trials}_num{run}.txt"
    times, rss = [], -1
    for line in log.read_text().splitlines():
        if line.startswith("# Max memory"):
            rss = int(line.split(":")[1].split()[0])
        elif line.strip() and not line.startswith("#"):
            times.append(float(line))
    return times, rss


def sweep_benchmark(sizes, nzrp_max: int, reps: int, nzrp_source: Path) -> None:
    import resource
    import tempfile

    from isostat.rigidity.percolation import sweep

    sweep(8, rng=0)
    sweep(8, boundary="periodic", rng=0)
    with tempfile.TemporaryDirectory() as tmp:
        exe = build_nzrp(nzrp_source, Path(tmp))
        print(f"[sweep] one full sweep (all 3L^2 bonds), median of {reps} runs; isostat and "
              "NZRP alternate in one loop")
        print("[sweep]     L   isostat periodic   isostat open   NZRP (periodic)   "
              "isostat/NZRP   NZRP max RSS")
        run = 0
        for L in sizes:
            ours_p, ours_o, theirs, rss = [], [], [], -1
            for rep in range(reps):
                t0 = time.perf_counter()
                sweep(L, boundary="periodic", rng=rep)
                ours_p.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                sweep(L, boundary="open", rng=rep)
                ours_o.append(time.perf_counter() - t0)
                if exe is not None and L <= nzrp_max:
                    run += 1
                    # small lattices: several trials per run (LOG has 10 ms resolution)
                    trials = max(1, 2 ** 18 // (L * L))
                    t, rss = nzrp_trial_seconds(exe, L, trials, run)
                    theirs.append(float(np.sum(t)) / trials)
            mp, mo = float(np.median(ours_p)), float(np.median(ours_o))
            if theirs:
                mt = float(np.median(theirs))
                verdict = "met" if mp <= 2 * mt else "MISSED"
                cmp = f"{mt:10.3f} s      {mp / mt:6.2f} ({verdict})   {rss / 1024:6.0f} MB"
            else:
                cmp = ("      (NZRP not run: above --nzrp-max)" if exe is not None and L > nzrp_max
                       else "      (NZRP unavailable)")
            print(f"[sweep] {L:5d}   {mp:10.3f} s      {mo:8.3f} s    {cmp}")
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(f"[sweep] isostat peak RSS of this process: {peak / 1024:.0f} MB")


def per_p_benchmark(size: int, reps: int) -> None:
    from isostat.rigidity.percolation import diluted_lattice
    from isostat.rigidity.analysis import analyze_rigidity

    analyze_rigidity(diluted_lattice(8, 0.7))
    out = {}
    for p in (0.66, 0.9):
        fw = diluted_lattice(size, p, seed=1)
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            res = analyze_rigidity(fw)
            ts.append(time.perf_counter() - t0)
        out[p] = float(np.median(ts))
        print(f"[per-p] L = {size}, p = {p}: analyze_rigidity {out[p]:.3f} s (median of {reps}); "
              f"{res.n_redundant} redundant, {res.n_clusters} clusters")
    ratio = out[0.9] / out[0.66]
    print(f"[per-p] t(0.9)/t(0.66) = {ratio:.2f} (target <= 2: {'met' if ratio <= 2 else 'MISSED'})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1000)
    ap.add_argument("--p", type=float, default=0.6602)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pyrigi-n", type=int, default=2000)
    ap.add_argument("--components-n", type=int, default=200)
    ap.add_argument("--no-pyrigi", action="store_true")
    ap.add_argument("--sweep-sizes", default="64,128,256,512,1024")
    ap.add_argument("--nzrp-max", type=int, default=512,
                    help="largest L run with NZRP (1024 costs it minutes)")
    ap.add_argument("--nzrp", type=Path, default=NZRP_DEFAULT, help="NZRP source tree")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--per-p-size", type=int, default=256)
    ap.add_argument("--only", default="sweep,per-p,lattice,pyrigi")
    args = ap.parse_args()
    parts = set(args.only.split(","))
    if "sweep" in parts:
        sweep_benchmark([int(x) for x in args.sweep_sizes.split(",")], args.nzrp_max, args.reps,
                        args.nzrp)
    if "per-p" in parts:
        per_p_benchmark(args.per_p_size, args.reps)
    if "lattice" in parts:
        lattice_benchmark(args.size, args.p, args.seed)
    if "pyrigi" in parts and not args.no_pyrigi:
        pyrigi_benchmark(args.pyrigi_n, args.components_n, args.seed)


if __name__ == "__main__":
    main()
