"""``--dim 3`` of ``isostat susceptibility``, ``distribution`` and ``instability``: the 3D pile
(model §9).

The records mirror the 2D ones with ``Dz_*`` in place of ``Dy_*`` and carry ``dim: 3``
(schemas ``susceptibility --dim 3`` and ``distribution --dim 3`` in
:mod:`isostat.cli.schemas`).  ``O_v = 0`` runs the exact streaming engine of
:mod:`isostat.lattice3d.exact`; ``O_v > 0`` (or an elastic ``--solver`` at ``O_v = 0``) runs
the 3D elastic solve of :mod:`isostat.lattice3d.elastic` for ``susceptibility`` (the dispatch
point is :func:`check_ov` / :func:`uses_elastic`); ``distribution --dim 3`` stays at
``O_v = 0``.
"""

from __future__ import annotations

import argparse
import math

import isostat
from isostat import elastic, ensemble, lattice, lattice3d
from isostat._validate import check_probability
from isostat.cli._common import (emit_json, ensemble_options, log10_mean_error, null_reason,
                                 warn)

#: Solvers of the 3D exact engine (``auto`` = ``exact`` at O_v = 0).
SOLVERS_3D = ("auto", "exact")
#: Solvers of ``susceptibility --dim 3`` through the elastic route (the 2D vocabulary).
ELASTIC_SOLVERS_3D = ("auto", "exact", "rational", "direct", "pcg", "cg", "dense")


def uses_elastic(ov: float, solver: str) -> bool:
    """Whether ``susceptibility --dim 3`` runs the elastic route (:mod:`isostat.lattice3d.elastic`):
    ``O_v > 0``, or a solver other than the exact streaming engine's."""
    return ov > 0.0 or solver not in SOLVERS_3D


def add_dim_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dim", type=int, choices=(2, 3), default=2,
                   help="dimension: 2 = the paper's triangular lattice (default), 3 = the "
                        "body-centred pile of model §9 (W x W x H; O_v = 0: exact engine; "
                        "O_v > 0 in susceptibility: the 3D elastic solve)")


def check_ov(ov: float, solver: str = "auto", *, elastic: bool = False) -> None:
    """Refuse what the 3D route cannot do, before any work.

    ``O_v > 0`` in 3D is the elastic solve of the 3D bar-joint framework
    (:mod:`isostat.lattice3d.elastic`), offered where ``elastic`` (``susceptibility``); the
    solver vocabulary is then the 2D one, ``exact`` and ``rational`` only at ``O_v = 0``.
    """
    if elastic:
        if solver not in ELASTIC_SOLVERS_3D:
            raise ValueError(f"--solver must be one of {', '.join(ELASTIC_SOLVERS_3D)} with "
                             f"--dim 3, got {solver}")
        if ov > 0.0 and solver in ("exact", "rational"):
            raise ValueError(f"--solver {solver} needs an isostatic pile (--ov 0); with --dim 3 "
                             f"--ov {ov} use auto or an elastic method (direct, pcg, cg, dense)")
        return
    if ov > 0.0:
        raise ValueError(f"--dim 3 with --ov {ov} needs the 3D elastic solve "
                         f"(isostat.lattice3d.elastic, issue 28 part 3), which is not available "
                         f"yet; --dim 3 supports --ov 0 (the exact engine)")
    if solver not in SOLVERS_3D:
        raise ValueError(f"--solver must be one of {', '.join(SOLVERS_3D)} with --dim 3 at "
                         f"O_v = 0 (the exact engine), got {solver}")


def check_point(args: argparse.Namespace, *, elastic: bool = False) -> None:
    if getattr(args, "plot", None):
        raise ValueError("--plot draws the 2D records; with --dim 3 use `isostat reproduce 14` "
                         "or isostat.lattice3d's observables")
    lattice3d.Lattice3D(args.width, args.height)
    check_ov(check_probability("ov", getattr(args, "ov", 0.0)), getattr(args, "solver", "auto"),
             elastic=elastic)
    check_probability("p_sym", args.p_sym)


def estimate(args: argparse.Namespace, what: str):
    try:
        if what == "susceptibility" and uses_elastic(float(args.ov), args.solver):
            est = lattice3d.estimated_elastic_resources(args.width, args.height, args.samples,
                                                        ov=float(args.ov), solver=args.solver)
        elif what == "instability":
            est = lattice3d.estimated_instability_resources(args.width, args.height,
                                                            args.samples)
        else:
            est = lattice3d.estimated_resources(args.width, args.height, args.samples)
    except (TypeError, ValueError):
        return None
    return (est, f"{what} --dim 3 --width {args.width} --height {args.height} --samples "
                 f"{args.samples}", "--width, --height or --samples")


def run_susceptibility(args: argparse.Namespace) -> int:
    import numpy as np

    check_point(args, elastic=True)
    if getattr(args, "refine", False):
        raise ValueError("--refine (the accurate 2D solve) is not available with --dim 3")
    elastic_route = uses_elastic(float(args.ov), args.solver)
    if elastic_route:
        task = lattice3d.ElasticSusceptibilityTask3D(args.width, args.height, ov=float(args.ov),
                                                     p_sym=args.p_sym, solver=args.solver)
    else:
        task = lattice3d.SusceptibilityTask3D(args.width, args.height, p_sym=args.p_sym)
    result = ensemble.run_ensemble(task, args.samples, args.seed,
                                   options=ensemble_options(args), resume_dir=args.resume)
    data = result.data
    dz = isostat.stats.summarize_log_values(data["log10_Dz"])
    d = isostat.stats.summarize_log_values(data["log10_D"])
    ci = isostat.stats.bootstrap_log10_mean(data["log10_Dz"], seed=args.seed)
    # The error of log10 <D_z> as in 2D (the tail-aware bootstrap, not the delta method).
    lme = log10_mean_error(data["log10_Dz"], seed=args.seed, samples=args.samples,
                           symbol="D_z")
    log10_err = lme.err
    prof = np.asarray(data["layer_log10_Dz"], dtype=float).reshape(args.samples, args.height)
    first = max(2, args.height // 4)
    if args.height - 1 - first >= 2:
        growth = lattice3d.growth_rate(prof, first, seed=args.seed)
        slope, slope_err = growth.slope, growth.slope_err
    else:
        slope = slope_err = math.nan
        null_reason("/log10_Dz_growth_per_layer", "needs at least 3 fitted layers (H >= 7)")
        null_reason("/log10_Dz_growth_per_layer_err", "needs at least 3 fitted layers (H >= 7)")
    if args.samples < 2:
        warn("too_few_samples", f"{args.samples} sample: the standard error and the bootstrap "
                                "interval need at least 2 samples (they are null)")
    if dz.zero_fraction == 1.0:
        for key in ("log10_Dz_mean", "log10_Dz_median", "log10_Dz_mean_ci95/0",
                    "log10_Dz_mean_ci95/1", "mean_log10_Dz", "std_log10_Dz",
                    "log10_Dz_mean_err"):
            null_reason(f"/{key}", "D_z = 0 in every sample (the perturbed site carries no load)")
    record = {
        "width": args.width, "height": args.height, "ov": float(args.ov), "p_sym": args.p_sym,
        "samples": args.samples, "seed": args.seed, "dim": 3,
        "Dz_mean": dz.mean, "Dz_median": dz.median, "log10_Dz_mean": dz.log10_mean,
        "Dz_sem": dz.sem, "log10_Dz_mean_err": log10_err,
        "log10_Dz_mean_err_method": lme.method, "log10_Dz_mean_err_delta": lme.delta_err,
        "log10_Dz_mean_err_bootstrap": lme.bootstrap_err,
        "Dz_effective_samples": lme.effective_samples,
        "log10_Dz_median": dz.log10_median,
        "mean_log10_Dz": dz.mean_log10, "std_log10_Dz": dz.std_log10,
        "D_mean": d.mean, "log10_D_mean": d.log10_mean,
        "zero_fraction": dz.zero_fraction,
        "log10_Dz_mean_ci95": list(ci),
        "log10_Dz_growth_per_layer": slope, "log10_Dz_growth_per_layer_err": slope_err,
        "growth_layers": [first, args.height - 1],
        "zero_force_share": float(np.mean(data["zero_force_share"])),
        "oblique_fraction": float(np.mean(data["oblique_fraction"])),
        "solver": _solver_label(args) if elastic_route else "exact",
        "max_residual": float(np.max(data["residual"])),
        "untrusted_samples": int(np.sum(~np.asarray(data["trusted"]).astype(bool))),
        "executor": result.executor, "computed_blocks": result.computed_blocks,
        "resumed_blocks": result.resumed_blocks, "seconds": result.seconds,
    }
    if args.json:
        emit_json(record)
    else:
        print(f"3D pile W x W x H = {args.width} x {args.width} x {args.height}, O_v = "
              f"{float(args.ov):g}, {args.samples} samples, seed {args.seed}, solver "
              f"{record['solver']} ({result.seconds:.2f} s)")
        print(f"  log10 <D_z>  = {dz.log10_mean:.4g} (± {log10_err:.2g} decades; 95% bootstrap "
              f"CI {ci[0]:.4g} .. {ci[1]:.4g})")
        print(f"  <log10 D_z>  = {dz.mean_log10:.4g} over samples with D_z > 0")
        print(f"  log10 <sum of dz^2 of a layer> grows by {slope:.4g} ± {slope_err:.2g} decades "
              f"per layer (layers {first}..{args.height - 1})")
        print(f"  D_z = 0 in a fraction {dz.zero_fraction:.3g} of samples; zero-force share of "
              f"support bonds {record['zero_force_share']:.4g}")
        if record["untrusted_samples"]:
            print(f"  WARNING: {record['untrusted_samples']} samples failed the solver's trust "
                  f"checks (max relative residual {record['max_residual']:.3g})")
    return 0


def _solver_label(args: argparse.Namespace) -> str:
    """What the elastic route ran, in the 2D vocabulary (``exact`` at O_v = 0 under ``auto``)."""
    p = elastic.plan(args.solver, isostatic=float(args.ov) == 0.0, parameter="--solver")
    return p.engine if p.engine != "elastic" else p.method


def run_distribution(args: argparse.Namespace, heights: list, check_fit_window) -> int:
    import numpy as np

    check_point(args)
    task = lattice3d.DistributionTask3D(args.width, args.height, tuple(heights),
                                        p_sym=args.p_sym, bins_per_decade=args.bins_per_decade)
    if args.fit_window is not None:
        check_fit_window(args.fit_window, task.edges())
    result = ensemble.run_ensemble(task, args.samples, args.seed,
                                   options=ensemble_options(args), resume_dir=args.resume)
    d = result.data
    rows = lattice.analyse_distribution(heights, task.edges(), d["zero"], d["positive"],
                                        d["negative"], d["cone_sites"], d["log10_cutoff"],
                                        fit_window=args.fit_window)
    if args.save is not None:
        result.save(args.save + ".npz")
    growth = isostat.stats.growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                                       [r.log10_cutoff_err for r in rows])
    wrapped = [r.height for r in rows if r.height + 1 > args.width]
    if wrapped:
        warn("cone_wraps", f"the influence cone wraps the periodic width W = {args.width} at "
                           f"h = {', '.join(map(str, wrapped))} (cone side h + 1 > W)")
    for k, r in enumerate(rows):
        for key, value, reason in (("theta", r.theta, r.theta_reason),
                                   ("theta_negative", r.theta_negative, r.theta_negative_reason)):
            if value != value:
                null_reason(f"/heights/{k}/{key}", f"h = {r.height}: {reason}")
                null_reason(f"/heights/{k}/{key}_err", f"h = {r.height}: {reason}")
            else:
                null_reason(f"/heights/{k}/{key}_reason", f"{key} is defined")
        if not all(math.isfinite(w) for w in r.fit_window):
            for j in (0, 1):
                null_reason(f"/heights/{k}/fit_window/{j}", f"h = {r.height}: {r.theta_reason}")
        if r.log10_cutoff == -math.inf:
            null_reason(f"/heights/{k}/log10_cutoff",
                        "-inf: no site of this layer moved in any sample")
    growth_reason = None
    if not math.isfinite(growth.slope):
        growth_reason = ("needs at least two heights with a finite cutoff and a positive "
                         "error (at least 2 samples that differ)")
        null_reason("/log10_cutoff_growth_per_layer", growth_reason)
        null_reason("/log10_cutoff_growth_per_layer_err", growth_reason)
    else:
        null_reason("/log10_cutoff_growth_per_layer_reason", "the growth rate is defined")
        if not math.isfinite(growth.slope_err):
            null_reason("/log10_cutoff_growth_per_layer_err", "needs at least 3 heights for an "
                                                              "error")
    record = {
        "width": args.width, "height": args.height, "samples": args.samples, "seed": args.seed,
        "p_sym": args.p_sym, "dim": 3,
        "heights": [{
            "h": r.height, "cone_sites": r.cone_sites, "zero_weight": r.zero_weight,
            "theta": r.theta, "theta_err": r.theta_err, "theta_negative": r.theta_negative,
            "theta_negative_err": r.theta_negative_err, "fit_window": list(r.fit_window),
            "theta_reason": r.theta_reason or None,
            "theta_negative_reason": r.theta_negative_reason or None,
            "log10_cutoff": r.log10_cutoff, "log10_cutoff_err": r.log10_cutoff_err,
            "positive_fraction": r.positive_fraction,
        } for r in rows],
        "log10_cutoff_growth_per_layer": growth.slope,
        "log10_cutoff_growth_per_layer_err": growth.slope_err,
        "log10_cutoff_growth_per_layer_reason": growth_reason,
        "zero_force_share": float(np.mean(d["zero_force_share"])),
        "seconds": result.seconds,
    }
    if args.json:
        emit_json(record)
    else:
        print(f"P_h(dz) on the 3D pile {args.width} x {args.width} x {args.height}, "
              f"{args.samples} samples, seed {args.seed} ({result.seconds:.1f} s)")
        print(f"{'h':>6} {'zero_w':>7} {'pos_frac':>8} {'theta':>14} {'log10 cutoff':>14}")
        for r in rows:
            print(f"{r.height:6d} {r.zero_weight:7.3f} {r.positive_fraction:8.3f} "
                  f"{r.theta:7.3f}±{r.theta_err:<6.3f} {r.log10_cutoff:8.2f}±"
                  f"{r.log10_cutoff_err:<5.2f}")
        print(f"cutoff grows by {growth.slope:.4g} ± {growth.slope_err:.2g} decades per layer")
    return 0


def run_instability(args: argparse.Namespace) -> int:
    """``isostat instability --dim 3``: the critical overload of the top-centre grain
    (:func:`isostat.lattice3d.critical_overload`, ``O_v = 0``), schema ``instability --dim 3``."""
    import numpy as np

    if check_probability("ov", args.ov) > 0.0:
        raise ValueError(f"--ov {args.ov} with --dim 3: the 3D critical overload is defined on "
                         f"the isostatic pile only (--ov 0); an overconstrained pile's response "
                         f"needs the elastic solve, not offered by instability --dim 3")
    check_point(args)
    if args.overload is not None:
        raise ValueError("--overload (the rearrangement cascade) is not available with --dim 3; "
                         "--dim 3 measures the critical overload only (leave --overload out)")
    if args.load_row is not None:
        raise ValueError("--load-row is not available with --dim 3 (the loaded site is the "
                         "top-centre grain (W//2, W//2, H-1))")
    task = lattice3d.CriticalOverloadTask3D(args.width, args.height, p_sym=args.p_sym)
    result = ensemble.run_ensemble(task, args.samples, args.seed,
                                   options=ensemble_options(args), resume_dir=args.resume)
    d = result.data
    lg = np.asarray(d["log10_critical"], dtype=float)
    fin = lg[np.isfinite(lg)]
    if fin.size:
        m = fin.max()
        log10_mean = float(m + math.log10(np.mean(10.0 ** (fin - m))))
        log10_median = float(np.median(fin))
        mean_log10, sem_log10, _ = isostat.stats.mean_sem(fin)
        depth_mean = float(np.asarray(d["critical_depth"], float)[np.isfinite(lg)].mean())
    else:
        log10_mean = log10_median = mean_log10 = sem_log10 = depth_mean = math.nan
        for key in ("critical_overload_median", "critical_overload_log10_median",
                    "critical_overload_log10_mean", "critical_overload_mean_log10",
                    "critical_overload_mean_log10_sem", "critical_depth_mean"):
            null_reason(f"/{key}", "no bond is driven toward tension in any sample")
    if fin.size < 2 and fin.size:
        null_reason("/critical_overload_mean_log10_sem", "needs at least 2 samples with a "
                                                         "critical bond")
    H = args.height
    rate = rate_err = math.nan
    prof = np.asarray(d["layer_log10_critical"], dtype=float).reshape(args.samples, H)
    dmin = max(1, (H - 1) // 4)
    if args.samples >= 2 and H - 3 - dmin >= 1:
        fit = lattice3d.fit_depth_decay(prof, H - 1, depth_min=dmin)
        rate, rate_err = fit.rate, fit.rate_err
    if not math.isfinite(rate):
        null_reason("/critical_depth_decay_per_layer", "needs at least 2 samples and 2 depths "
                                                       "in the window")
    if not math.isfinite(rate_err):
        null_reason("/critical_depth_decay_per_layer_err", "needs at least 2 samples and 2 "
                                                           "depths in the window")
    record = {
        "width": args.width, "height": H, "ov": 0.0, "samples": args.samples,
        "seed": args.seed, "p_sym": args.p_sym, "dim": 3, "load_layer": H - 1,
        "load_site": [args.width // 2, args.width // 2],
        "critical_overload_median": 10.0 ** log10_median if fin.size else math.nan,
        "critical_overload_log10_median": log10_median,
        "critical_overload_log10_mean": log10_mean,
        "critical_overload_mean_log10": mean_log10,
        "critical_overload_mean_log10_sem": sem_log10,
        "critical_overload_none_fraction": float(1.0 - fin.size / lg.size),
        "critical_depth_mean": depth_mean,
        "critical_depth_decay_per_layer": rate,
        "critical_depth_decay_per_layer_err": rate_err,
        "critical_depth_window": [dmin, H - 3],
        "marginal_bonds_mean": float(np.mean(d["n_marginal"])),
        "executor": result.executor, "seconds": result.seconds,
    }
    if args.json:
        emit_json(record)
    else:
        for key, value in record.items():
            print(f"{key:>36}: {value}")
    return 0
