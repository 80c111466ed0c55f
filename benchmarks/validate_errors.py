"""Do the quoted errors match the scatter of independent runs?  (issue 25, part 2)

For each estimator, ``--seeds K`` independent master seeds are run (each one exactly what the
CLI command of the row runs with ``--seed``), and the table prints, side by side:

* ``mean quoted``: the mean over the K runs of the error each run quotes for itself;
* ``observed SD``: the standard deviation (ddof = 1) of the K estimates;
* ``ratio``: observed SD / RMS quoted error (1 when the quoted error is honest; the 68 % range of
  this ratio for an honest error is about 1 ± 1/sqrt(2(K-1)));
* ``chi2/dof``: ``sum_k (x_k - x_w)^2 / err_k^2`` over K - 1 degrees of freedom, with ``x_w``
  the weighted mean, and its p-value (chi² upper tail);
* ``cov68``, ``cov95``: the share of runs whose own ``± err`` (``± 1.96 err``) holds the median of
  the other K - 1 estimates (about 0.67 and 0.95 for an honest Gaussian error at K = 40).  Where
  an estimator has heavy tails the SD ratio and chi² are set by a few far runs, and these
  say whether the quoted interval still covers as often as it claims.

Where each run's error is itself estimated from few independent units (the jamming rows: 8
packings), ``(x_k - x_w) / err_k`` is Student-t with n - 1 dof, not Gaussian: an honest error
then gives chi²/dof about (n - 1)/(n - 3) = 1.4 (chi² about 55 on 39 dof) and cov68 about 0.65,
so the chi² p-value reads pessimistic there; the SD ratio (err² unbiased) is the fair test.

Seeds used so far: jamming 11-15, 101-140, 301-340, 401-580; crossover 101-107, 201-224,
401-424, 501-524, 601-674, 681-720 (675-680 never run; stat10's 681-720 and 521-580 as far as
generated: the caches say which).  ``regrouped_errors.py`` tells a row off because of the
estimator from one off because of the seeds' grouping.  Every estimator is printed twice where it changed: ``old`` (the error as main quoted it before
issue 25) and ``new`` (the error the package quotes now), on the *same* runs.

Per-seed data are cached under ``--cache`` (default ``benchmarks/out/validate_errors``): a rerun
with the same arguments only re-evaluates the estimators; a larger ``--seeds`` computes only the
new seeds.

Usage (the runs behind the CHANGELOG's table; each caches its seeds, ``--cached-only`` only
re-evaluates)::

    python benchmarks/validate_errors.py percolation --seeds 7 --sizes 16,32,64,128 --pool-replicas 200
    python benchmarks/validate_errors.py percolation --seeds 24 --sizes 8,16,32,64
    python benchmarks/validate_errors.py susceptibility --seeds 16 --width 70 --height 500 --samples 500
    python benchmarks/validate_errors.py susceptibility --seeds 24 --width 70 --height 70 --samples 500
    python benchmarks/validate_errors.py distribution --seeds 10
    python benchmarks/validate_errors.py ladder --seeds 24
    python benchmarks/validate_errors.py jamming --seeds 40      # figure 10's isotropic quick preset
    python benchmarks/validate_errors.py crossover --seeds 24    # figure 13's quick preset
    python benchmarks/validate_errors.py jamming --seeds 40 --first-seed 301    # fresh seeds (stat7)
    python benchmarks/validate_errors.py crossover --seeds 24 --first-seed 401
    python benchmarks/validate_errors.py crossover --seeds 40 --first-seed 601  # fresh (stat8)
    python benchmarks/validate_errors.py jamming --seeds 60 --first-seed 401    # fresh (stat8)
    python benchmarks/validate_errors.py crossover --seeds 40 --first-seed 641  # fresh (stat9: 641-674 run)
    python benchmarks/validate_errors.py jamming --seeds 60 --first-seed 461    # fresh (stat9)
    python benchmarks/validate_errors.py crossover --seeds 40 --first-seed 681  # fresh (stat10)
    python benchmarks/validate_errors.py jamming --seeds 60 --first-seed 521    # fresh (stat10)
    python benchmarks/validate_errors.py all --seeds 7 --pool-replicas 200    # one table, defaults

The default sizes are the issue's cases (percolation 16-128 periodic, 300 samples; W = 70,
H = 500, 500 samples; jamming and crossover: the quick presets of figures 10 and 13).
Percolation at 16-128 costs about 1-2 min of CPU per seed (L = 128), crossover about a minute
(its bootstrap included), jamming about 5 s, the rest seconds to a minute per seed.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy import stats as sps

from isostat import ensemble, lattice, rigidity
from isostat import stats as istats
from isostat.ensemble import EnsembleOptions


def _table_row(name: str, values, errors) -> dict:
    x = np.asarray(values, dtype=float)
    e = np.asarray(errors, dtype=float)
    ok = np.isfinite(x) & np.isfinite(e) & (e > 0)
    x, e = x[ok], e[ok]
    k = len(x)
    if k < 2:
        return {"estimator": name, "K": k}
    w = 1.0 / e ** 2
    xw = float(np.sum(w * x) / np.sum(w))
    chi2 = float(np.sum((x - xw) ** 2 * w))
    sd = float(x.std(ddof=1))
    rms = float(np.sqrt(np.mean(e ** 2)))
    # coverage: the share of runs whose own +-err (+-1.96 err) holds the median of the other
    # K - 1 runs (robust to a few far estimates; an honest Gaussian error gives about 0.67
    # and 0.95 at K = 40, the reference's own scatter included)
    ref = np.array([np.median(np.delete(x, i)) for i in range(k)])
    z = np.abs(x - ref) / e
    return {"estimator": name, "K": k, "mean": float(x.mean()), "mean_quoted": float(e.mean()),
            "observed_sd": sd, "ratio": sd / rms, "chi2": chi2, "dof": k - 1,
            "p_value": float(sps.chi2.sf(chi2, k - 1)),
            "cover68": float(np.mean(z <= 1.0)), "cover95": float(np.mean(z <= 1.96))}


def _honest_reference(k: int, n: int, replicas: int = 2000) -> dict:
    """The table's row for an *honest* error estimated from ``n`` Gaussian units per run (the
    mean of n values, error SD/sqrt(n)), K runs, averaged over ``replicas`` simulated tables:
    what ratio, chi2, cov68 and cov95 read when nothing is wrong (``p``: the share of
    simulated tables with chi2 above its mean; the name carries the 16-84 % range of the
    ratio)."""
    rng = np.random.default_rng(12345)
    rows = []
    for _ in range(replicas):
        x = rng.standard_normal((k, n))
        rows.append(_table_row("", x.mean(axis=1), x.std(axis=1, ddof=1) / math.sqrt(n)))
    r = {key: float(np.mean([q[key] for q in rows]))
         for key in ("ratio", "chi2", "cover68", "cover95")}
    lo, hi = np.percentile([q["ratio"] for q in rows], [15.865, 84.135])
    chi2 = np.array([q["chi2"] for q in rows])
    return {"estimator": f"reference: honest err, {n} units (ratio {lo:.2f}-{hi:.2f})", "K": k,
            "mean": math.nan, "mean_quoted": math.nan, "observed_sd": math.nan,
            "ratio": r["ratio"], "chi2": r["chi2"], "dof": k - 1,
            "p_value": float(np.mean(chi2 > r["chi2"])), "cover68": r["cover68"],
            "cover95": r["cover95"]}


def _print(rows) -> None:
    print(f"{'estimator':<46} {'K':>3} {'mean':>11} {'mean quoted':>12} {'observed SD':>12} "
          f"{'ratio':>6} {'chi2/dof':>10} {'p':>7} {'cov68':>6} {'cov95':>6}")
    for r in rows:
        if "chi2" not in r:
            print(f"{r['estimator']:<46} {r['K']:>3}  (too few finite estimates)")
            continue
        print(f"{r['estimator']:<46} {r['K']:>3} {r['mean']:>11.5g} {r['mean_quoted']:>12.3g} "
              f"{r['observed_sd']:>12.3g} {r['ratio']:>6.2f} "
              f"{r['chi2']:>6.1f}/{r['dof']:<3d} {r['p_value']:>7.3f} {r['cover68']:>6.2f} "
              f"{r['cover95']:>6.2f}")


# --------------------------------------------------------------------------- percolation

def _percolation_data(cache: Path, sizes, samples: int, seeds, boundary: str, opts,
                      cached_only: bool = False):
    out = {}
    for s in seeds:
        files = [cache / f"perc_{boundary}_L{L}_n{samples}_s{s}.npy" for L in sizes]
        if cached_only and not all(f.exists() for f in files):
            continue
        out[s] = {}
        for L, f in zip(sizes, files):
            if not f.exists():
                t0 = time.perf_counter()
                ens = rigidity.sweep_ensemble(L, samples, s, boundary=boundary, options=opts)
                np.save(f, ens.thresholds)
                print(f"  [percolation] seed {s} L {L}: {time.perf_counter() - t0:.1f} s",
                      flush=True)
            out[s][L] = np.load(f)
    return out


def _old_fss(th_by_size, seed):
    """main before issue 25: the paired bootstrap's SD, 400 resamples (kept for the table)."""
    from isostat.rigidity.percolation import _fss_fit
    sizes = sorted(th_by_size)
    th = [th_by_size[L] for L in sizes]
    fit = _fss_fit(sizes, th)
    bs = istats.bootstrap_groups(lambda *t: np.array(_fss_fit(sizes, t)[4:6]), *th,
                                 n_boot=400, seed=seed)
    return fit[5], float(bs.err[1]), 1.0 / fit[4], float(bs.err[0]) * fit[4] ** -2


def percolation(args, cache: Path) -> list[dict]:
    sizes = [int(x) for x in args.sizes.split(",")]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    opts = EnsembleOptions(workers=args.workers)
    data = _percolation_data(cache, sizes, args.perc_samples, seeds, args.boundary, opts,
                             args.cached_only)
    seeds = sorted(data)
    old_pc, old_pe, old_nu, old_ne = [], [], [], []
    new_pc, new_pe, new_nu, new_ne, trusted = [], [], [], [], []
    for s in seeds:
        a, ae, n, ne = _old_fss(data[s], s)
        old_pc.append(a), old_pe.append(ae), old_nu.append(n), old_ne.append(ne)
        f = rigidity.finite_size_scaling(data[s], boundary=args.boundary, seed=s)
        new_pc.append(f.p_c), new_pe.append(f.p_c_error), new_nu.append(f.nu)
        new_ne.append(f.nu_error), trusted.append(f.trusted)
    tag = f"L={args.sizes} N={args.perc_samples} {args.boundary}"
    print(f"percolation {tag}: trusted (new) in {sum(trusted)} of {len(trusted)} runs")
    rows = [_table_row(f"p_c old ({tag})", old_pc, old_pe),
            _table_row("p_c new", new_pc, new_pe),
            _table_row("nu old", old_nu, old_ne),
            _table_row("nu new", new_nu, new_ne)]
    if args.pool_replicas:
        # Many more "independent runs" than seeds: N thresholds per size drawn from the pool
        # of every seed's real thresholds (their true, non-Gaussian distribution), fitted and
        # bootstrapped as a run would be.  Tests the estimator, not the generator.
        pool = {L: np.concatenate([data[s][L] for s in seeds]) for L in sizes}
        rng = np.random.default_rng(2025)
        pc, pe, nu, ne, ne_old = [], [], [], [], []
        for r in range(args.pool_replicas):
            th = {L: pool[L][rng.integers(0, len(pool[L]), args.perc_samples)] for L in sizes}
            f = rigidity.finite_size_scaling(th, boundary=args.boundary, bootstrap=200, seed=r)
            pc.append(f.p_c), pe.append(f.p_c_error), nu.append(f.nu), ne.append(f.nu_error)
            ne_old.append(f.inv_nu_error / f.inv_nu ** 2)     # main's linearised nu_error
        n_pool = {L: len(pool[L]) for L in sizes}
        rows += [_table_row(f"p_c, {args.pool_replicas} replicas from the pool {n_pool}",
                            pc, pe),
                 _table_row("nu old (inv_nu_error / inv_nu^2), the same replicas", nu, ne_old),
                 _table_row("nu new, the same replicas", nu, ne)]
    return rows


# --------------------------------------------------------------------------- susceptibility

def susceptibility(args, cache: Path) -> list[dict]:
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    old_v, old_e, new_v, new_e = [], [], [], []
    for s in seeds:
        f = cache / f"sus_W{args.width}_H{args.height}_n{args.samples}_s{s}.npy"
        if args.cached_only and not f.exists():
            continue
        if not f.exists():
            t0 = time.perf_counter()
            task = lattice.SusceptibilityTask(args.width, args.height)
            res = ensemble.run_ensemble(task, args.samples, s,
                                        options=EnsembleOptions(workers=args.workers))
            np.save(f, np.asarray(res.data["log10_Dy"], dtype=float))
            print(f"  [susceptibility] seed {s}: {time.perf_counter() - t0:.1f} s", flush=True)
        lv = np.load(f)
        dy = istats.summarize_log_values(lv)
        old_v.append(dy.log10_mean)
        old_e.append(10.0 ** (dy.log10_sem - dy.log10_mean) / math.log(10.0))
        est = istats.log10_mean_error(lv, seed=s)
        new_v.append(est.value), new_e.append(est.err)
    tag = f"{args.width}x{args.height} N={args.samples}"
    return [_table_row(f"log10<D_y> old, delta method ({tag})", old_v, old_e),
            _table_row("log10<D_y> new", new_v, new_e)]


# --------------------------------------------------------------------------- distribution θ

def distribution(args, cache: Path) -> list[dict]:
    """θ of ``isostat distribution`` at the top height: the Poisson-count fit error of the
    pooled histogram (``theta_err``; the sites of one realisation are correlated) and the
    bootstrap over realisations (``theta_bootstrap_err``), each against the scatter."""
    import contextlib
    import io

    from isostat.cli import main as cli_main

    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    W, hs, n = args.dist_width, args.dist_heights, args.dist_samples
    tag = f"W=H={W} h={hs} N={n}"
    th, e_poisson, e_boot = [], [], []
    for s in seeds:
        f = cache / f"dist_W{W}_h{hs.replace(',', '-')}_n{n}_s{s}.json"
        if args.cached_only and not f.exists():
            continue
        if not f.exists():
            t0 = time.perf_counter()
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                cli_main(["distribution", "--width", str(W), "--height", str(W), "--heights", hs,
                          "--samples", str(n), "--seed", str(s), "--json", "--quiet",
                          "--workers", str(args.workers)])
            f.write_text(buf.getvalue())
            print(f"  [distribution] seed {s}: {time.perf_counter() - t0:.1f} s", flush=True)
        top = json.loads(f.read_text())["heights"][-1]
        if top["theta"] is None:
            continue
        th.append(top["theta"]), e_poisson.append(top["theta_err"])
        e_boot.append(top["theta_bootstrap_err"])
    return [_table_row(f"theta, Poisson fit error theta_err ({tag})", th, e_poisson),
            _table_row("theta, bootstrap theta_bootstrap_err", th, e_boot)]


# --------------------------------------------------------------------------- ladder exponent

def ladder(args, cache: Path) -> list[dict]:
    """The ladder's effective exponent d log ξ / d log O_v (figure 1's fit: O_v = 0.01-0.2,
    length 400, 60 samples per O_v, one master seed for all O_v, bootstrap 200), with the
    fit windows held fixed in the replicates (old) and chosen again in each (new)."""
    from isostat.lattice.ladder import LadderTask, decay_exponent, summarise_ladder

    ovs = (0.01, 0.02, 0.05, 0.1, 0.2)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    vals = {k: ([], []) for k in ("mean old", "mean new", "typical old", "typical new")}
    L, n = args.ladder_length, args.ladder_samples
    for s in seeds:
        f = cache / f"ladder_L{L}_n{n}_s{s}.npz"
        if args.cached_only and not f.exists():
            continue
        if not f.exists():
            t0 = time.perf_counter()
            arrays = {}
            for ov in ovs:
                res = ensemble.run_ensemble(LadderTask(L, ov), n, s,
                                            options=EnsembleOptions(workers=args.workers))
                for k in ("u", "v", "susceptibility", "residual", "trusted"):
                    arrays[f"{k}_{ov:g}"] = np.asarray(res.data[k])
            np.savez(f, **arrays)
            print(f"  [ladder] seed {s}: {time.perf_counter() - t0:.1f} s", flush=True)
        z = np.load(f)
        ens = [summarise_ladder(L, ov, {k: z[f"{k}_{ov:g}"] for k in
                                        ("u", "v", "susceptibility", "residual", "trusted")},
                                seed=s) for ov in ovs]
        for which in ("mean", "typical"):
            for tag, rw in (("old", False), ("new", True)):
                ex = decay_exponent(ens, which=which, max_ov=0.2, n_boot=200, seed=s,
                                    rewindow=rw)
                vals[f"{which} {tag}"][0].append(float(ex.value))
                vals[f"{which} {tag}"][1].append(float(ex.err))
    tag = f"L={L} N={n}"
    return [_table_row(f"ladder exponent, {k}" + (f" ({tag})" if i == 0 else ""), *v)
            for i, (k, v) in enumerate(vals.items())]


# --------------------------------------------------------------------------- crossover ν

def _old_plateau_exponent(st, reps):
    """main before stat8: μ weighted by the plateaus' bootstrap errors, those weights held
    fixed in the replicates, half the central 68 % interval quoted (the same replicates)."""
    from isostat.lattice import crossover as C

    ovs = [p.ov for p in st.points]
    P = [p.log10_Dy_plateau for p in st.points]
    errs = [p.log10_Dy_plateau_err for p in st.points]
    mu = C._slope(ovs, P, errs)[0]
    rep = [C._slope(ovs, [reps[j][b] for j in range(len(ovs))], errs)[0]
           for b in range(len(reps[0]))]
    return mu, C._spread(rep)


def _old_nu(st, reps, key, boot_key):
    """main before issue 25's stat9: ν refitted in each replicate with the absolute errors
    held, so the weights were (ℓ_rep/err)², and half the 68 % interval quoted."""
    from isostat.lattice import crossover as C

    ovs = [p.ov for p in st.points]
    errs = [getattr(p, key + "_err") for p in st.points]
    rep = [C._slope(ovs, [reps[j][b][boot_key] for j in range(len(ovs))], errs)[0]
           for b in range(len(reps[0]))]
    return C._spread(rep)


def crossover(args, cache: Path) -> list[dict]:
    """``isostat crossover``'s exponents and per-point fits (figure 13's quick preset by
    default: O_v = 0.01-0.1, H = 6-100, W = H, 24 samples per point, bootstrap 200): ``nu``,
    ``nu_half``, ``nu_mean``, the plateau exponent, and ``ℓ`` and ``P`` of every ``O_v``, each
    quoted error against the scatter of independent master seeds."""
    from isostat.lattice.crossover import crossover_ensembles, summarise_ensembles

    ovs = [float(x) for x in args.cross_ovs.split(",")]
    hs = [int(x) for x in args.cross_heights.split(",")]
    n = args.cross_samples
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    keys = [("nu", "nu_err"), ("nu_half", "nu_half_err"), ("nu_mean", "nu_mean_err"),
            ("plateau_exponent", "plateau_exponent_err")]
    vals = {}
    for k, _ in keys:       # each new estimator, then main's before it on the same replicates
        vals[k] = ([], [])
        vals[f"{k} old"] = ([], [])
    trusted = []
    pts = {(ov, k): ([], []) for ov in ovs for k in ("ell", "P")}
    from isostat.lattice import crossover as C
    point_statistics = C._point_statistics
    for s in seeds:
        f = cache / (f"cross_ov{args.cross_ovs.replace(',', '-')}_H{args.cross_heights.replace(',', '-')}"
                     f"_n{n}_s{s}.npz")
        if args.cached_only and not f.exists():
            continue
        if not f.exists():
            t0 = time.perf_counter()
            raw = crossover_ensembles(ovs, n, s, heights=hs, width_ratio=1.0,
                                      options=EnsembleOptions(workers=args.workers))
            np.savez(f, **{f"{k}_{j}_{i}": np.asarray(raw[k][j][i])
                           for k in ("log10_Dy", "trusted", "float64_error")
                           for j in range(len(ovs)) for i in range(len(hs))},
                     widths=np.asarray(raw["widths"]))
            print(f"  [crossover] seed {s}: {time.perf_counter() - t0:.1f} s", flush=True)
        z = np.load(f)
        raw = {"ovs": ovs, "heights": hs, "widths": [list(w) for w in z["widths"]]}
        for k in ("log10_Dy", "trusted", "float64_error"):
            raw[k] = [[z[f"{k}_{j}_{i}"] for i in range(len(hs))] for j in range(len(ovs))]
        seen = []

        def spy(h, d):      # every point statistic, the base fit first, then its replicates
            r = point_statistics(h, d)
            seen.append(r)
            return r

        C._point_statistics = spy
        try:
            st = summarise_ensembles(raw, width_ratio=1.0, seed=s, n_boot=args.cross_boot)
        finally:
            C._point_statistics = point_statistics
        per = [seen[j * (args.cross_boot + 1) + 1:(j + 1) * (args.cross_boot + 1)]
               for j in range(len(ovs))]
        reps = np.array([[r["P"] for r in row] for row in per])
        mu_old = _old_plateau_exponent(st, reps)
        for k, key, bk in (("nu", "saturation_length", "ell"),
                           ("nu_half", "saturation_length_half", "ell_half"),
                           ("nu_mean", "saturation_length_mean", "ell_mean")):
            vals[f"{k} old"][0].append(getattr(st, k))
            vals[f"{k} old"][1].append(_old_nu(st, per, key, bk))
        vals["plateau_exponent old"][0].append(mu_old[0])
        vals["plateau_exponent old"][1].append(mu_old[1])
        trusted.append(getattr(st, "plateau_exponent_trusted", True))
        for k, e in keys:
            vals[k][0].append(getattr(st, k)), vals[k][1].append(getattr(st, e))
        for p in st.points:
            pts[(p.ov, "ell")][0].append(p.saturation_length)
            pts[(p.ov, "ell")][1].append(p.saturation_length_err)
            pts[(p.ov, "P")][0].append(p.log10_Dy_plateau)
            pts[(p.ov, "P")][1].append(p.log10_Dy_plateau_err)
    tag = f"O_v={args.cross_ovs} H={hs[0]}-{hs[-1]} N={n}"
    print(f"crossover {tag}: plateau exponent trusted (new) in {sum(trusted)} of "
          f"{len(trusted)} runs")
    rows = [_table_row(f"crossover {k}" + (f" ({tag})" if i == 0 else ""), *v)
            for i, (k, v) in enumerate(vals.items())]
    rows += [_table_row(f"crossover {'l' if k == 'ell' else 'P'}(O_v={ov:g})", *v)
             for (ov, k), v in pts.items()]
    return rows


# --------------------------------------------------------------------------- jamming

def jamming(args, cache: Path) -> list[dict]:
    """``jamming_scaling``'s exponents and extrapolations (figure 10's isotropic quick preset
    by default: N = 256 harmonic bidisperse, p = 1e-2 ... 1e-6 in half decades, 8 packings,
    min_excess 4, bootstrap 500 over packings), each quoted error against the scatter of
    independent master seeds."""
    from isostat.packing.jamming import jamming_scaling, jamming_sweep

    N, n = args.jam_grains, args.jam_samples
    ps = [float(10 ** x) for x in np.arange(-2.0, math.log10(args.jam_min_pressure) - 0.01,
                                             -0.5)]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    vals: dict = {}
    trusted: dict = {}
    for s in seeds:
        f = cache / f"jam_N{N}_p{len(ps)}_n{n}_s{s}.npz"
        if args.cached_only and not f.exists():
            continue
        if not f.exists():
            t0 = time.perf_counter()
            res = jamming_sweep(N, ps, samples=n, seed=s,
                                options=EnsembleOptions(workers=args.workers))
            np.savez(f, **{k: np.asarray(v) for k, v in res.data.items()})
            print(f"  [jamming] seed {s}: {time.perf_counter() - t0:.1f} s", flush=True)
        z = np.load(f)

        class _Res:     # what jamming_scaling reads: .task.pressures, .task.contact, .data
            task = type("T", (), {"pressures": tuple(ps), "contact": "harmonic"})()
            data = {k: z[k] for k in z.files}

        js = jamming_scaling(_Res(), min_excess=args.jam_min_excess, n_boot=args.jam_boot,
                             seed=s)
        for k, e in js.exponents.items():
            vals.setdefault(k, ([], []))
            vals[k][0].append(e.exponent), vals[k][1].append(e.exponent_err)
            trusted.setdefault(k, []).append(bool(getattr(e, "trusted", True)))
        vals.setdefault("phi_c", ([], []))
        vals["phi_c"][0].append(js.phi_c), vals["phi_c"][1].append(js.phi_c_err)
        vals.setdefault("z_c", ([], []))
        vals["z_c"][0].append(js.z_c), vals["z_c"][1].append(js.z_c_err)
    tag = f"N={N} p=1e-2..{args.jam_min_pressure:g} n={n} min_excess={args.jam_min_excess:g}"
    rows = [_table_row(f"jamming {k}" + (f" ({tag})" if i == 0 else ""), *v)
            for i, (k, v) in enumerate(vals.items())]
    # the fits whose own diagnostics failed in some runs: the row of the trusted runs only
    for k, t in trusted.items():
        t = np.asarray(t, dtype=bool)
        if not t.all():
            print(f"jamming {k}: trusted in {int(t.sum())} of {t.size} runs")
            if t.sum() > 1:
                rows.append(_table_row(f"jamming {k}, trusted runs only",
                                       np.asarray(vals[k][0])[t], np.asarray(vals[k][1])[t]))
    k = max((r["K"] for r in rows), default=0)
    return rows + ([_honest_reference(k, n)] if k > 1 else [])


ESTIMATORS = {"percolation": percolation, "susceptibility": susceptibility,
              "distribution": distribution, "ladder": ladder, "crossover": crossover,
              "jamming": jamming}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("which", choices=[*ESTIMATORS, "all"])
    ap.add_argument("--seeds", type=int, default=8, help="independent master seeds K")
    ap.add_argument("--first-seed", type=int, default=11)
    ap.add_argument("--sizes", default="16,32,64,128", help="percolation sizes")
    ap.add_argument("--perc-samples", type=int, default=300, help="percolation samples per size")
    ap.add_argument("--boundary", default="periodic")
    ap.add_argument("--width", type=int, default=70)
    ap.add_argument("--height", type=int, default=500)
    ap.add_argument("--samples", type=int, default=500, help="susceptibility samples")
    ap.add_argument("--dist-width", type=int, default=250, help="distribution: W = H")
    ap.add_argument("--dist-heights", default="150,240", help="distribution: heights h")
    ap.add_argument("--dist-samples", type=int, default=60, help="distribution samples")
    ap.add_argument("--ladder-length", type=int, default=400)
    ap.add_argument("--ladder-samples", type=int, default=60)
    ap.add_argument("--cross-ovs", default="0.01,0.02,0.05,0.1", help="crossover: O_v list")
    ap.add_argument("--cross-heights", default="6,9,15,24,39,62,100",
                    help="crossover: heights H (W = H)")
    ap.add_argument("--cross-samples", type=int, default=24,
                    help="crossover: samples per (O_v, H)")
    ap.add_argument("--cross-boot", type=int, default=200, help="crossover: bootstrap replicates")
    ap.add_argument("--jam-grains", type=int, default=256, help="jamming: grains N")
    ap.add_argument("--jam-samples", type=int, default=8, help="jamming: packings per seed")
    ap.add_argument("--jam-min-pressure", type=float, default=1e-6,
                    help="jamming: lowest pressure (from 1e-2 in half decades)")
    ap.add_argument("--jam-min-excess", type=float, default=4.0, help="jamming: min_excess")
    ap.add_argument("--jam-boot", type=int, default=500, help="jamming: bootstrap replicates")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--cache", type=Path, default=Path("benchmarks/out/validate_errors"))
    ap.add_argument("--pool-replicas", type=int, default=0,
                    help="percolation: also fit this many replicas drawn from the pooled "
                         "thresholds of all seeds")
    ap.add_argument("--cached-only", action="store_true",
                    help="evaluate only the seeds already in --cache (compute nothing)")
    ap.add_argument("--json", type=Path, help="write the table as JSON")
    args = ap.parse_args(argv)
    args.cache.mkdir(parents=True, exist_ok=True)
    names = list(ESTIMATORS) if args.which == "all" else [args.which]
    rows = []
    for n in names:
        rows += ESTIMATORS[n](args, args.cache)
    print()
    _print(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
