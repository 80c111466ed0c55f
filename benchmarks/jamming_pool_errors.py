"""Is the unstressed G/B exponent's error short?  Pool replicas (issue 25, part 2).

``validate_errors.py jamming`` compares each run's quoted error with the scatter of K
independent seeds: with K = 40 that ratio is itself uncertain by about ±0.11 (more with the
window flips' non-Gaussian tails).  Here the packings of many cached seeds are pooled (every
packing is an independent draw of one distribution: the seeds only seed them) and
``--replicas`` runs of ``n`` packings are drawn from the pool without replacement, each fitted
and bootstrapped exactly as :func:`isostat.packing.jamming.jamming_scaling` does for
``ratio_vs_excess_unstressed`` (``G/B ∝ Δz^r`` of the unstressed network; the window of
pressures with mean excess contacts ≥ ``min_excess`` chosen again on every resample; the SD
scaled by sqrt(n/(n-1))).  Over thousands of replicas the SD of the estimates against the
RMS quoted error is known to a few per cent, for the estimator as it is, on the real
distribution of the packings.  Printed side by side:

* ``bootstrap`` (the package's error), a leave-one-packing-out jackknife of the whole fit
  (window re-chosen) as the alternative the brief names;
* ratio (SD of the estimates / RMS quoted error) with its 68 % range from resampling the
  replicas, cov68 / cov95 of the replicas' mean, and the window's flip rate in the
  replicas against the bootstrap's mean flip rate.

Usage::

    python benchmarks/jamming_pool_errors.py --cache DIR --seeds 11-15,101-140,301-340 --replicas 3000
    python benchmarks/jamming_pool_errors.py --cache DIR1 --cache DIR2 --quantity stressed \
        --seeds 11-15,101-140,301-340,401-460 --replicas 2000 --boot 200 --no-jackknife
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from isostat.packing.jamming import _slope
from isostat.stats import bootstrap, jackknife

from _seed_ranges import seed_ranges

PRESSURES = [float(10 ** x) for x in np.arange(-2.0, math.log10(1e-6) - 0.01, -0.5)]
KEYS = ("converged", "excess_contacts", "excess_coordination", "shear_modulus_unstressed",
        "bulk_modulus_unstressed", "shear_modulus", "bulk_modulus")
#: ``--quantity``: whose G/B (the packing's own, prestress term included, or the unstressed
#: contact network's)
MODULI = {"unstressed": ("shear_modulus_unstressed", "bulk_modulus_unstressed"),
          "stressed": ("shear_modulus", "bulk_modulus")}


def load_pool(caches, seeds) -> dict:
    """The packings of ``seeds``, each read from the first of ``caches`` (a path or a list)
    that holds it."""
    caches = [caches] if isinstance(caches, (str, Path)) else list(caches)
    rows = {k: [] for k in KEYS}
    used = []
    for s in seeds:
        hits = [c / f"jam_N256_p{len(PRESSURES)}_n8_s{s}.npz" for c in map(Path, caches)]
        hits = [f for f in hits if f.exists()]
        if not hits:
            continue
        f = hits[0]
        z = np.load(f)
        for k in KEYS:
            rows[k].append(np.asarray(z[k]))
        used.append(s)
    out = {k: np.concatenate(v) for k, v in rows.items()}
    out["seeds"] = used
    return out


def columns(d, idx, quantity: str = "unstressed"):
    ok = np.asarray(d["converged"][idx], dtype=bool)

    def col(name):
        return np.where(ok, np.asarray(d[name][idx], dtype=float), np.nan)

    g, b = MODULI[quantity]
    return col(g) / col(b), col("excess_coordination"), col("excess_contacts")


def _trimmed(v, axis=0):
    """Mean over packings without the lowest and highest value of each column (NaN ignored)."""
    v = np.sort(v, axis=axis)          # NaN last
    k = np.sum(np.isfinite(v), axis=axis)
    out = np.full(v.shape[1], np.nan)
    for j in range(v.shape[1]):
        if k[j] >= 3:
            out[j] = v[1:k[j] - 1, j].mean()
    return out


#: ``--estimator``: the per-pressure location of G/B over the packings (Δz: always the mean)
LOCATIONS = {"mean": lambda v: np.nanmean(v, axis=0),
             "median": lambda v: np.nanmedian(v, axis=0),
             "trimmed": _trimmed}


def estimator(min_excess: float, location: str = "mean"):
    p = np.asarray(PRESSURES)
    loc = LOCATIONS[location]

    def window(e):
        return np.nanmean(e, axis=0) >= min_excess

    def along(y, x, e):
        m = window(e)
        return _slope(np.nanmean(x[:, m], axis=0), loc(y[:, m]))

    def windows(e):
        return int(window(e).sum())

    return p, along, windows


def run(d, n: int, replicas: int, n_boot: int, min_excess: float, seed: int,
        quantity: str = "unstressed", jack: bool = True, location: str = "mean"):
    _, along, windows = estimator(min_excess, location)
    rng = np.random.default_rng(seed)
    N = len(d["converged"])
    val, eb, ej, pts, bflip = [], [], [], [], []
    inflate = math.sqrt(n / (n - 1))
    for r in range(replicas):
        idx = rng.choice(N, n, replace=False)
        ratio, dz, exc = columns(d, idx, quantity)
        b = bootstrap(along, ratio, dz, exc, n_boot=n_boot, seed=r)
        val.append(float(b.value)), eb.append(float(b.err) * inflate)
        if jack:
            jk = jackknife(along, ratio, dz, exc, groups=n)
            ej.append(float(np.atleast_1d(jk.err)[0]))
        else:
            ej.append(math.nan)
        k = windows(exc)
        pts.append(k)
        # the bootstrap's flip rate: resamples whose window differs from the data's
        ii = np.random.default_rng(r + 10**6).integers(0, n, (200, n))
        bflip.append(float(np.mean([windows(exc[i]) != k for i in ii])))
    return np.array(val), np.array(eb), np.array(ej), np.array(pts), np.array(bflip)


def summary(name, val, err, rng):
    ok = np.isfinite(val) & np.isfinite(err) & (err > 0)
    v, e = val[ok], err[ok]
    ratio = v.std(ddof=1) / np.sqrt(np.mean(e ** 2))
    bs = []
    for _ in range(400):
        i = rng.integers(0, v.size, v.size)
        bs.append(v[i].std(ddof=1) / np.sqrt(np.mean(e[i] ** 2)))
    lo, hi = np.percentile(bs, [15.865, 84.135])
    z = np.abs(v - v.mean()) / e
    print(f"{name:<34} ratio {ratio:.3f} ({lo:.3f}-{hi:.3f})  cov68 {np.mean(z <= 1):.3f}  "
          f"cov95 {np.mean(z <= 1.96):.3f}  (t_7: 0.645, 0.908 at +-1, +-1.96)  "
          f"SD {v.std(ddof=1):.4f} RMS err {np.sqrt(np.mean(e ** 2)):.4f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, action="append",
                    help="cache directory of validate_errors.py (repeat for several; default "
                         "benchmarks/out/validate_errors)")
    ap.add_argument("--seeds", default="11-15,101-140,301-340")
    ap.add_argument("--samples", type=int, default=8, help="packings per run")
    ap.add_argument("--replicas", type=int, default=2000)
    ap.add_argument("--boot", type=int, default=500)
    ap.add_argument("--min-excess", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--quantity", choices=sorted(MODULI), default="unstressed",
                    help="whose G/B: the unstressed contact network's (ratio_vs_excess_"
                         "unstressed) or the packing's own (ratio_vs_excess)")
    ap.add_argument("--no-jackknife", action="store_true", help="skip the jackknife column")
    ap.add_argument("--estimator", default="mean", help="per-pressure location of G/B over "
                    "the packings, comma-separated for several: " + ", ".join(LOCATIONS))
    ap.add_argument("--set-size", type=int, default=0,
                    help="also print the 16-84 %% and 2.5-97.5 %% range of the ratio over "
                         "random sets of this many replicas (what K seeds can read)")
    args = ap.parse_args(argv)
    d = load_pool(args.cache or [Path("benchmarks/out/validate_errors")], seed_ranges(args.seeds))
    print(f"pool: {len(d['seeds'])} seeds, {len(d['converged'])} packings; replicas of "
          f"{args.samples}: {args.replicas}, bootstrap {args.boot}")
    print(f"G/B: {args.quantity} ({' / '.join(MODULI[args.quantity])})")
    for location in args.estimator.split(","):
        print(f"location of G/B over packings: {location}")
        val, eb, ej, pts, bflip = run(d, args.samples, args.replicas, args.boot,
                                      args.min_excess, args.seed, args.quantity,
                                      not args.no_jackknife, location)
        _report(args, val, eb, ej, pts, bflip)
    return 0


def _report(args, val, eb, ej, pts, bflip) -> None:
    rng = np.random.default_rng(1)
    summary("bootstrap (package)", val, eb, rng)
    if not args.no_jackknife:
        summary("jackknife of the whole fit", val, ej, rng)
    if args.set_size:
        ok = np.isfinite(val) & np.isfinite(eb) & (eb > 0)
        v, e = val[ok], eb[ok]
        r = []
        for _ in range(4000):
            i = rng.choice(v.size, args.set_size, replace=False)
            r.append(v[i].std(ddof=1) / np.sqrt(np.mean(e[i] ** 2)))
        q = np.percentile(r, [2.5, 15.865, 50, 84.135, 97.5])
        print(f"  ratio over sets of {args.set_size} replicas: median {q[2]:.3f}, 68 % "
              f"{q[1]:.3f}-{q[3]:.3f}, 95 % {q[0]:.3f}-{q[4]:.3f}")
    ks, cnt = np.unique(pts, return_counts=True)
    print("window points in the replicas:", dict(zip(ks.tolist(), cnt.tolist())),
          f"-> flip rate {1 - cnt.max() / cnt.sum():.3f}; the bootstrap's mean flip rate "
          f"{bflip.mean():.3f}")
    for k in ks:
        m = pts == k
        print(f"  {k} points: mean {val[m].mean():.4f}, SD {val[m].std(ddof=1):.4f}, "
              f"RMS bootstrap err {np.sqrt(np.mean(eb[m] ** 2)):.4f}, n {m.sum()}")


if __name__ == "__main__":
    raise SystemExit(main())
