"""Is a row of ``validate_errors.py`` off because of the estimator or because of the seeds'
grouping?  Regrouping tests (issue 25, part 2).

``validate_errors.py`` compares each run's quoted error with the scatter of K master seeds.
A run is a group of independent units: a crossover study is four ``O_v`` points (independent
ensembles, each seeded by ``_point_seed(seed, O_v, H)``), a jamming run is 8 packings (each
seeded by ``SeedSequence(seed, spawn_key=(k,))``).  By design nothing ties the units of one
seed together, so regrouping them at random leaves every unit's distribution as it is and
takes out only the chance correlations of the grouping.  Printed side by side:

* ``as grouped``: the row as ``validate_errors.py`` reads it (the package's estimator, re-run
  here; SD of the K estimates / RMS quoted error);
* ``regrouped``: the same estimator on K pseudo-runs whose units come from different seeds
  (crossover: point j of pseudo-study i from seed pi_j(i), the points' own bootstrap
  replicates kept; jamming: the packings shuffled into sets of 8 and bootstrapped again), over
  ``--regroupings`` random regroupings: mean ratio, its 16-84 % range, and the share at or
  above the grouped ratio.

If the regrouped ratio reads 1 and the grouped one does not, the excess sits in the grouping
(correlations between a seed's units, zero by construction), not in the estimator; if both
read off, the estimator is.  Note the regrouped range holds only the grouping's part of the
sampling noise (the units are the same), so it is narrower than the ratio's 1 ± 1/sqrt(2(K-1)).

crossover: ``nu``, ``nu_mean`` (weights (ℓ/err)² fixed in the replicates) and ``mu``
(weights from the linearised plateau errors, recomputed in every replicate), each error the
replicates' SD without runaways x sqrt(n/(n-1)), as :mod:`isostat.lattice.crossover`.  The
summaries (200 replicates) are re-run from ``validate_errors.py``'s caches and kept in
``--dump`` (about 2 CPU s a seed).  jamming: power-law rows of
:func:`isostat.packing.jamming.jamming_scaling` (``y ∝ p^g`` over the window of mean excess
contacts >= ``--min-excess``, re-chosen on every resample; bootstrap over packings, SD x
sqrt(n/(n-1))), vectorised; the values equal the package's (checked by ``--check``).

Usage::

    python benchmarks/regrouped_errors.py crossover --cache DIR [--cache DIR2] \
        --seeds 101-107,201-224,401-424,501-524,601-674,681-720 --dump cross.pkl
    python benchmarks/regrouped_errors.py jamming --cache DIR --seeds 461-580 \
        --quantity shear_modulus_unstressed --regroupings 200 --check
"""

from __future__ import annotations

import argparse
import math
import pickle
from pathlib import Path

import numpy as np
from _seed_ranges import seed_ranges
from scipy import stats as sps

from isostat.lattice import crossover as C
from isostat.packing.jamming import jamming_scaling

OVS = [0.01, 0.02, 0.05, 0.1]
HEIGHTS = [6, 9, 15, 24, 39, 62, 100]
PRESSURES = [float(10 ** x) for x in np.arange(-2.0, math.log10(1e-6) - 0.01, -0.5)]
_X = np.log(OVS)
#: crossover row -> (point field, replicate key)
CROSS_ROWS = {"nu": ("saturation_length", "ell"),
              "nu_mean": ("saturation_length_mean", "ell_mean"),
              "mu": ("log10_Dy_plateau", "P")}


def _first(caches, name):
    hits = [Path(c) / name for c in caches if (Path(c) / name).exists()]
    return hits[0] if hits else None


def ratio_row(x, e) -> dict:
    """SD / RMS error, chi2 about the weighted mean, its p-value (as validate_errors.py)."""
    x, e = np.asarray(x, float), np.asarray(e, float)
    ok = np.isfinite(x) & np.isfinite(e) & (e > 0)
    x, e = x[ok], e[ok]
    w = 1 / e ** 2
    c2 = float(np.sum(w * (x - np.sum(w * x) / np.sum(w)) ** 2))
    k = len(x)
    return {"K": k, "ratio": float(x.std(ddof=1) / np.sqrt(np.mean(e ** 2))), "chi2": c2,
            "p": float(sps.chi2.sf(c2, k - 1))}


# --------------------------------------------------------------------------- crossover

def crossover_dump(caches, seeds, dump: Path | None) -> dict:
    """Per seed: the points' values and the 200 bootstrap replicates of ``P``, ``ℓ``,
    ``ℓ_mean`` and ``P_lin_err`` (base fit first), from the package's own summary."""
    res = pickle.loads(dump.read_bytes()) if dump is not None and dump.exists() else {}
    tag = f"cross_ov{'-'.join(f'{v:g}' for v in OVS)}_H{'-'.join(map(str, HEIGHTS))}_n24"
    orig = C._point_statistics
    for s in seeds:
        f = _first(caches, f"{tag}_s{s}.npz")
        if s in res or f is None:
            continue
        z = np.load(f)
        raw = {"ovs": OVS, "heights": HEIGHTS, "widths": [list(w) for w in z["widths"]]}
        for k in ("log10_Dy", "trusted", "float64_error"):
            raw[k] = [[z[f"{k}_{j}_{i}"] for i in range(len(HEIGHTS))] for j in range(len(OVS))]
        seen = []

        def spy(h, d):
            r = orig(h, d)
            seen.append({k: r[k] for k in ("P", "ell", "ell_mean", "P_lin_err")})
            return r

        C._point_statistics = spy
        try:
            st = C.summarise_ensembles(raw, width_ratio=1.0, seed=s, n_boot=200)
        finally:
            C._point_statistics = orig
        reps = {k: np.array([r[k] for r in seen]).reshape(len(OVS), 201) for k in seen[0]}
        res[s] = {"st": st.record(), "reps": reps}
        print(f"  [crossover] seed {s} summarised", flush=True)
    if dump is not None:
        dump.write_bytes(pickle.dumps(res))
    return {s: res[s] for s in seeds if s in res}


def _slopes(v, rel):
    """``-slope`` of ``ln v`` on ``ln O_v``, weights ``1/rel²`` (last axis: the points), as
    ``crossover._slope`` (points with a value or weight not finite and positive left out)."""
    ok = np.isfinite(v) & (v > 0) & np.isfinite(rel) & (rel > 0)
    w = np.where(ok, 1 / np.where(ok, rel, 1.0) ** 2, 0.0)
    y = np.log(np.where(ok, v, 1.0))
    sw = w.sum(-1)
    xm, ym = (w * _X).sum(-1) / sw, (w * y).sum(-1) / sw
    b = ((w * (_X - xm[..., None]) * (y - ym[..., None])).sum(-1)
         / (w * (_X - xm[..., None]) ** 2).sum(-1))
    return np.where(ok.sum(-1) >= 2, -b, np.nan)


def crossover_arrays(res: dict) -> dict:
    """Per row: values (K, 4), data weights (K, 4), replicates (K, 4, B), their weights."""
    seeds = sorted(res)
    out = {}
    for row, (key, rk) in CROSS_ROWS.items():
        V = np.array([[p[key] for p in res[s]["st"]["points"]] for s in seeds])
        R = np.array([res[s]["reps"][rk][:, 1:] for s in seeds])
        if row == "mu":     # the linearised plateau errors, recomputed in every replicate
            W = np.array([res[s]["reps"]["P_lin_err"][:, 0] for s in seeds]) / V
            WR = np.array([res[s]["reps"]["P_lin_err"][:, 1:] for s in seeds]) / R
        else:               # the data's relative errors, held in the replicates
            W = np.array([[C._spread(R[i, j]) for j in range(len(OVS))]
                          for i in range(len(seeds))]) / V
            WR = np.broadcast_to(W[:, :, None], R.shape)
        out[row] = (V, W, R, WR)
    return out


def crossover_estimates(arrays, perm=None) -> dict:
    """``{row: (values, errors)}`` of K (pseudo-)studies; ``perm`` (K, 4): point j of study
    i from seed ``perm[i, j]`` (None: as grouped)."""
    out = {}
    n = 24
    for row, (V, W, R, WR) in arrays.items():
        if perm is not None:
            V, W, R, WR = (np.stack([a[perm[:, j], j] for j in range(len(OVS))], 1)
                           for a in (V, W, R, WR))
        val = _slopes(V, W)
        rep = _slopes(np.moveaxis(R, 2, 1), np.moveaxis(WR, 2, 1))      # (K, B)
        err = np.array([C._sd(r) for r in rep]) * math.sqrt(n / (n - 1))
        out[row] = (val, err)
    return out


def crossover(args) -> None:
    seeds = seed_ranges(args.seeds)
    res = crossover_dump(args.cache, seeds, args.dump)
    arrays = crossover_arrays(res)
    grouped = crossover_estimates(arrays)
    if args.check:
        for row, key in (("nu", "nu_err"), ("nu_mean", "nu_mean_err"),
                         ("mu", "plateau_exponent_err")):
            vkey = "plateau_exponent" if row == "mu" else row
            dv = max(abs(v - res[s]["st"][vkey]) for v, s in zip(grouped[row][0], sorted(res)))
            de = max(abs(e - res[s]["st"][key]) for e, s in zip(grouped[row][1], sorted(res)))
            print(f"check {row}: max |value - package| {dv:.2g}, max |error - package| {de:.2g}")
    rng = np.random.default_rng(args.seed)
    k = len(res)
    regrouped = {row: [] for row in grouped}
    for _ in range(args.regroupings):
        perm = np.stack([np.arange(k)] + [rng.permutation(k) for _ in OVS[1:]], 1)
        for row, (v, e) in crossover_estimates(arrays, perm).items():
            regrouped[row].append(ratio_row(v, e)["ratio"])
    print(f"crossover, K = {k} seeds ({args.seeds})")
    _report(grouped, regrouped)


# --------------------------------------------------------------------------- jamming

def _power_fits(y, e, lp, min_excess):
    """The package's power law (``jamming._slope`` over the window of packing-mean excess
    contacts >= min_excess), vectorised over leading axes; y, e: (..., packings, pressures)."""
    m = np.nanmean(e, -2) >= min_excess
    with np.errstate(invalid="ignore", divide="ignore"):
        ym = np.nanmean(y, -2)
        ok = m & np.isfinite(ym) & (ym > 0)
        ly = np.where(ok, np.log(np.where(ok, ym, 1.0)), 0.0)
    w = ok.astype(float)
    n = w.sum(-1)
    xm, yb = (w * lp).sum(-1) / n, (w * ly).sum(-1) / n
    b = ((w * (lp - xm[..., None]) * (ly - yb[..., None])).sum(-1)
         / (w * (lp - xm[..., None]) ** 2).sum(-1))
    return np.where(n >= 2, b, np.nan)


def jamming_estimates(y, e, rng, n_boot: int, min_excess: float):
    """Values and bootstrap errors of K runs ``y, e`` (K, packings, pressures)."""
    lp = np.log(PRESSURES)
    n = y.shape[-2]
    val = _power_fits(y, e, lp, min_excess)
    idx = rng.integers(0, n, (n_boot,) + y.shape[:-2] + (n,))
    yb = np.take_along_axis(y[None], idx[..., None], -2)
    eb = np.take_along_axis(e[None], idx[..., None], -2)
    with np.errstate(invalid="ignore"):
        err = np.nanstd(_power_fits(yb, eb, lp, min_excess), 0, ddof=1) * math.sqrt(n / (n - 1))
    return val, err


def jamming(args) -> None:
    seeds = seed_ranges(args.seeds)
    ys, es, used = [], [], []
    for s in seeds:
        f = _first(args.cache, f"jam_N256_p{len(PRESSURES)}_n8_s{s}.npz")
        if f is None:
            continue
        z = np.load(f)
        ok = z["converged"].astype(bool)
        ys.append(np.where(ok, z[args.quantity], np.nan))
        es.append(np.where(ok, z["excess_contacts"], np.nan))
        used.append((s, f))
    y, e = np.array(ys, float), np.array(es, float)
    rng = np.random.default_rng(args.seed)
    val, err = jamming_estimates(y, e, rng, args.boot, args.min_excess)
    if args.check:
        dev = []
        for v, (s, f) in zip(val, used):
            z = np.load(f)

            class _Res:
                task = type("T", (), {"pressures": tuple(PRESSURES), "contact": "harmonic"})()
                data = {k: z[k] for k in z.files}

            ex = jamming_scaling(_Res(), min_excess=args.min_excess, n_boot=20, seed=s)
            dev.append(abs(v - ex.exponents[args.quantity].exponent))
        print(f"check: max |value - jamming_scaling| {max(dev):.2g} over {len(dev)} seeds")
    k, n = y.shape[:2]
    flat_y, flat_e = y.reshape(k * n, -1), e.reshape(k * n, -1)
    regrouped = []
    for _ in range(args.regroupings):
        p = rng.permutation(k * n)
        v, r = jamming_estimates(flat_y[p].reshape(y.shape), flat_e[p].reshape(e.shape), rng,
                                 args.boot, args.min_excess)
        regrouped.append(ratio_row(v, r)["ratio"])
    print(f"jamming {args.quantity}, K = {k} seeds ({args.seeds}), {k * n} packings")
    _report({args.quantity: (val, err)}, {args.quantity: regrouped})


def _report(grouped, regrouped) -> None:
    for row, (v, e) in grouped.items():
        g = ratio_row(v, e)
        r = np.asarray(regrouped[row])
        line = (f"  {row:28s} as grouped: ratio {g['ratio']:.3f} (±{1 / math.sqrt(2 * (g['K'] - 1)):.2f}), "
                f"chi2 {g['chi2']:.1f}/{g['K'] - 1}, p {g['p']:.3f}")
        if r.size:
            line += (f" | regrouped ({r.size}): mean {r.mean():.3f}, 16-84 % "
                     f"{np.percentile(r, 15.87):.3f}-{np.percentile(r, 84.13):.3f}, "
                     f"share >= grouped {np.mean(r >= g['ratio']):.3f}")
        print(line)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("which", choices=("crossover", "jamming"))
    ap.add_argument("--cache", type=Path, action="append", required=True,
                    help="validate_errors.py cache (repeatable; a seed is read from the first "
                         "that holds it)")
    ap.add_argument("--seeds", required=True, help="e.g. 101-107,201-224")
    ap.add_argument("--regroupings", type=int, default=200)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--dump", type=Path, help="crossover: keep the summaries' replicates here")
    ap.add_argument("--quantity", default="shear_modulus_unstressed",
                    help="jamming: the power-law row (a data field fitted over the window)")
    ap.add_argument("--boot", type=int, default=500, help="jamming: bootstrap resamples")
    ap.add_argument("--min-excess", type=float, default=4.0)
    ap.add_argument("--check", action="store_true",
                    help="compare the re-implemented estimators with the package's")
    args = ap.parse_args(argv)
    (crossover if args.which == "crossover" else jamming)(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
