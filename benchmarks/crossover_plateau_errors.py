"""Why the crossover plateau exponent's error reads short (issue 25, part 2): a decomposition.

Reads the crossover seeds cached by ``validate_errors.py crossover`` (``--cache``), re-runs
each seed's summary (200 bootstrap replicates, as the package) keeping every point's plateau
replicates, and prints, over all seeds found:

* the SD ratio of μ (observed SD / RMS quoted error), as ``validate_errors.py``;
* the per-point ratios of ln P (observed SD / RMS replicate SD);
* μ refitted with one common set of weights: its scatter, the same from the points' own
  scatter as independent points (diagonal of the sample covariance), and the replicates'
  SD: the split of μ's ratio into per-point errors x sample correlations x per-seed
  weights x the 68 % half-width;
* the mean correlation of T(H) between every two O_v (independent ensembles by design).

Since stat8 the first line's μ and quoted error are the package's (weights recomputed in
every replicate, SD x sqrt(n/(n-1))); the split still describes the estimator before it
(weights fixed at the plateaus' bootstrap errors, half-width), which it was written to
diagnose.

With ``--synthetic K`` it instead runs K synthetic studies of known μ (the generator of
``tests/lattice/test_crossover.py``: Gaussian noise on ``P (1 - exp(-(H-2)/ℓ))``) and prints
the SD ratio of main's estimator (weights fixed in the replicates, 68 % half-width) and the
package's (weights recomputed per replicate, SD × sqrt(n/(n-1))) on the same replicates, and
the first-order SD they should both match.

Usage::

    python benchmarks/crossover_plateau_errors.py --cache DIR --seeds 101-107,201-224,401-424,501-524
    python benchmarks/crossover_plateau_errors.py --synthetic 60 --boot 100
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from isostat.lattice import crossover as C

from _seed_ranges import seed_ranges

OVS = [0.01, 0.02, 0.05, 0.1]
HEIGHTS = [6, 9, 15, 24, 39, 62, 100]


def _summary(z, seed: int, n_boot: int):
    data = [[z[f"log10_Dy_{j}_{i}"] for i in range(len(HEIGHTS))] for j in range(len(OVS))]
    st, prep, _ = _summary_of(data, OVS, HEIGHTS, seed, n_boot)
    T = [float(np.mean(v[np.isfinite(v)])) for row in data for v in row]
    return st, prep, T


def synthetic(K: int, n_boot: int, samples: int = 24, noise: float = 0.3) -> None:
    import math
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "lattice"))
    from test_crossover import _linearised_mu_error, _plateau_study

    ovs = [0.01, 0.02, 0.05, 0.1]
    hs = C.crossover_heights(600, 9)
    rng = np.random.default_rng(2025)
    new, old = ([], []), ([], [])
    for _ in range(K):
        data = _plateau_study(ovs, hs, samples, rng, noise=noise)
        st, prep, _ = _summary_of(data, ovs, hs, int(rng.integers(1 << 30)), n_boot)
        new[0].append(st.plateau_exponent), new[1].append(st.plateau_exponent_err)
        errs = [p.log10_Dy_plateau_err for p in st.points]
        old[0].append(C._slope(ovs, [p.log10_Dy_plateau for p in st.points], errs)[0])
        old[1].append(C._spread([C._slope(ovs, prep[:, b], errs)[0] for b in range(n_boot)]))
    ref = _linearised_mu_error(ovs, hs, samples, noise)
    print(f"synthetic: K = {K} studies, mu = 0.7, noise {noise:g} decades, {samples} samples "
          f"per height, bootstrap "
          f"{n_boot}; first-order SD of mu {ref:.4f}; honest ratio 1 +- "
          f"{1 / math.sqrt(2 * (K - 1)):.2f}")
    for name, (v, e) in (("main (weights fixed, half-width)", old),
                         ("package (weights per replicate, SD)", new)):
        v, e = np.array(v), np.array(e)
        print(f"  {name:<38} mean {v.mean():.4f}  SD {v.std(ddof=1):.4f}  RMS err "
              f"{np.sqrt(np.mean(e**2)):.4f}  ratio {v.std(ddof=1) / np.sqrt(np.mean(e**2)):.3f}"
              f"  RMS err / first-order {np.sqrt(np.mean(e**2)) / ref:.3f}")


def _summary_of(data, ovs, hs, seed, n_boot):
    reps = []
    orig = C._point_statistics

    def spy(h, d):
        r = orig(h, d)
        reps.append(r["P"])
        return r

    C._point_statistics = spy
    try:
        st = C.summarise_crossover(ovs, [hs] * len(ovs), [hs] * len(ovs), data, width_ratio=1.0,
                                   seed=seed, n_boot=n_boot)
    finally:
        C._point_statistics = orig
    return st, np.array(reps).reshape(len(ovs), n_boot + 1)[:, 1:], None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=Path("benchmarks/out/validate_errors"))
    ap.add_argument("--seeds", default="201-224")
    ap.add_argument("--boot", type=int, default=C.N_BOOT)
    ap.add_argument("--synthetic", type=int, default=0, metavar="K",
                    help="K synthetic studies of known mu instead of cached seeds")
    ap.add_argument("--noise", type=float, default=0.3,
                    help="synthetic: SD of log10 D_y per sample (decades)")
    args = ap.parse_args(argv)
    if args.synthetic:
        synthetic(args.synthetic, args.boot, noise=args.noise)
        return 0
    mu, me, P, Pe, Prep, T = [], [], [], [], [], []
    for s in seed_ranges(args.seeds):
        f = args.cache / (f"cross_ov{'-'.join(f'{o:g}' for o in OVS)}_H"
                          f"{'-'.join(map(str, HEIGHTS))}_n24_s{s}.npz")
        if not f.exists():
            continue
        st, prep, t = _summary(np.load(f), s, args.boot)
        mu.append(st.plateau_exponent), me.append(st.plateau_exponent_err)
        P.append([p.log10_Dy_plateau for p in st.points])
        Pe.append([p.log10_Dy_plateau_err for p in st.points])
        Prep.append(prep), T.append(t)
    mu, me, P, Pe, Prep, T = map(np.array, (mu, me, P, Pe, Prep, T))
    K = len(mu)
    lP = np.log(P)
    lrep = np.log(np.where(Prep > 0, Prep, np.nan))
    rep_sd = np.nanstd(lrep, axis=2, ddof=1)
    print(f"seeds {K}; mu: SD {mu.std(ddof=1):.4f}, RMS quoted {np.sqrt(np.mean(me**2)):.4f}, "
          f"ratio {mu.std(ddof=1) / np.sqrt(np.mean(me**2)):.3f} (honest: 1 +- "
          f"{1 / np.sqrt(2 * (K - 1)):.2f})")
    print("per-point ln P ratio:", np.round(lP.std(0, ddof=1) / np.sqrt((rep_sd**2).mean(0)), 3))
    x = np.log(OVS)
    w = (P.mean(0) / np.sqrt((Pe**2).mean(0))) ** 2
    X = np.column_stack([np.ones(4), x])
    c = (np.linalg.inv(X.T @ (w[:, None] * X)) @ (X.T * w))[1]
    mu_c = -(lP @ c)
    rep_c = -(lrep.transpose(0, 2, 1) @ c)
    q_c = np.sqrt(np.nanmean(np.nanvar(rep_c, axis=1, ddof=1)))
    diag = np.sqrt(np.sum(c**2 * lP.var(0, ddof=1)))
    rep_ps = np.array([[C._slope(OVS, Prep[k][:, b], Pe[k])[0] for b in range(Prep.shape[2])]
                       for k in range(K)])
    q_ps = np.sqrt(np.mean(np.nanvar(rep_ps, axis=1, ddof=1)))
    print(f"common weights: scatter {mu_c.std(ddof=1):.4f}, independent points {diag:.4f}, "
          f"replicate SD {q_c:.4f}")
    print(f"split: per-point {diag / q_c:.3f} x correlations {mu_c.std(ddof=1) / diag:.3f} x "
          f"per-seed weights {(mu.std(ddof=1) / mu_c.std(ddof=1)) * (q_c / q_ps):.3f} x "
          f"half-width {q_ps / np.sqrt(np.mean(me**2)):.3f}")
    print("corr of ln P between O_v:\n", np.round(np.corrcoef(lP.T), 2))
    Cm = np.corrcoef(T.T)
    n = len(HEIGHTS)
    for a in range(4):
        for b in range(a + 1, 4):
            blk = Cm[a * n:(a + 1) * n, b * n:(b + 1) * n]
            print(f"T(H) corr O_v={OVS[a]:g} vs {OVS[b]:g}: mean {blk.mean():+.3f} "
                  f"(chance ~{1 / np.sqrt(K - 1) / n:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
