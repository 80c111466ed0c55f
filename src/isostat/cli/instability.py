"""``isostat instability``: critical overload and rearrangement cascades of W x H networks."""

from __future__ import annotations

import argparse
import math

import isostat
from isostat import ensemble, lattice, plot
from isostat.cli import _dim3
from isostat._validate import check_int, check_probability, check_real
from isostat.cli._common import (add_ensemble_arguments, add_plot_argument, emit_json,
                                 ensemble_options, finite_real, nonnegative_int, positive_int,
                                 sweep_of)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "instability",
        help="critical single-site overload and the rearrangement it causes",
        description="For each realisation: the smallest extra weight dW/w on the top-middle "
                    "site that drives a loaded bond below it tensile (exact top-down "
                    "stress-response pass, configurations fixed), and the rearrangement "
                    "cascade of an overload --overload (sites change support where their "
                    "configuration would need tension; O_v > 0 through the elastic solver "
                    "with a compression-only active set). Paper §4.1.")
    p.add_argument("--width", type=sweep_of(positive_int), required=True,
                   help="sites per row W (>= 2; comma list: sweep)")
    p.add_argument("--height", type=sweep_of(positive_int), required=True,
                   help="rows H in all, boundary rows 0-1 included (>= 3; comma list: sweep)")
    p.add_argument("--overload", type=sweep_of(finite_real), default=None,
                   help="extra weight on the loaded site, units of w (> -1; comma list: sweep); "
                        "required in 2D; --dim 3 measures the critical overload only")
    p.add_argument("--samples", type=positive_int, default=10, help="disorder realisations")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--ov", type=sweep_of(float), default=0.0,
                   help="density of overconstraints O_v in [0, 1] (cascade through the "
                        "elastic solver when > 0: small sizes; comma list: sweep)")
    p.add_argument("--p-sym", type=float, default=0.5, help="probability of configuration S")
    p.add_argument("--load-row", type=int, default=None,
                   help="row of the loaded site (default: the top row H-1)")
    _dim3.add_dim_argument(p)
    add_ensemble_arguments(p)
    add_plot_argument(p, "the critical overload and the cascade size against H, one curve per "
                         "O_v (a sweep over --height draws the curves)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run, estimate=estimate, plot_records=draw)


def draw(records: list, path: str) -> None:
    """``--plot``: one run's or a sweep's records (isostat.plot.plot_instability)."""
    plot.plot_instability(records, path=path)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    if args.dim == 3:
        return _dim3.estimate(args, "instability")
    try:
        ov = float(args.ov)
        est = lattice.instability.estimated_resources(args.width, args.height, args.samples,
                                                      ov=ov)
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    return (est, f"instability --width {args.width} --height {args.height} --samples "
                 f"{args.samples}" + (f" --ov {ov:g}" if ov else ""),
            "--width, --height or --samples")


def run(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    if args.dim == 3:
        return _dim3.run_instability(args)
    if args.overload is None:
        raise ValueError("--overload is required (the rearrangement cascade of the 2D run)")
    t0 = time.perf_counter()
    lattice.Lattice(args.width, args.height)
    ov = check_probability("ov", args.ov)
    check_probability("p_sym", args.p_sym)
    check_real("overload", args.overload, minimum=-1.0, strict_minimum=True)
    check_int("samples", args.samples, minimum=1)
    if args.load_row is not None:
        check_int("load_row", args.load_row, 2, args.height - 1)

    task = lattice.InstabilityTask(args.width, args.height, args.overload, ov=ov, p_sym=args.p_sym,
                                   load_row=args.load_row)

    res = ensemble.run_ensemble(task, args.samples, args.seed, options=ensemble_options(args),
                                resume_dir=args.resume)
    d = res.data
    lg = np.asarray(d["log10_critical"], dtype=float)
    fin = lg[np.isfinite(lg)]
    if fin.size:
        m = fin.max()
        log10_mean = float(m + math.log10(np.mean(10.0 ** (fin - m))))
        log10_median = float(np.median(fin))
        mean_log10, sem_log10, _ = isostat.stats.mean_sem(fin)
    else:
        log10_mean = log10_median = mean_log10 = sem_log10 = math.nan
    sites = np.asarray(d["rearranged_sites"], dtype=float)
    depth = np.asarray(d["rearranged_depth"], dtype=float)
    extent = np.asarray(d["rearranged_extent"], dtype=float)
    depth_c = np.asarray(d["critical_depth"], dtype=float)

    def sem(v):
        return isostat.stats.mean_sem(v)[1]

    record = {
        "width": args.width, "height": args.height, "ov": ov, "overload": args.overload,
        "samples": args.samples, "seed": args.seed, "p_sym": args.p_sym,
        "load_row": args.height - 1 if args.load_row is None else args.load_row,
        "critical_overload_median": 10.0 ** log10_median if fin.size else math.nan,
        "critical_overload_log10_median": log10_median,
        "critical_overload_log10_mean": log10_mean,
        "critical_overload_mean_log10": mean_log10,
        "critical_overload_mean_log10_sem": sem_log10,
        "critical_overload_none_fraction": float(1.0 - fin.size / lg.size),
        "critical_depth_mean": float(depth_c[np.isfinite(lg)].mean()) if fin.size else math.nan,
        "exact_samples": int(np.sum(np.asarray(d["exact"], dtype=bool))),
        "marginal_bonds_mean": float(np.mean(d["n_marginal"])),
        "rearranged_sites_mean": float(sites.mean()), "rearranged_sites_sem": sem(sites),
        "rearranged_depth_mean": float(np.where(depth >= 0, depth, 0).mean()),
        "rearranged_depth_sem": sem(np.where(depth >= 0, depth, 0)),
        "rearranged_extent_mean": float(np.where(extent >= 0, extent, 0).mean()),
        "rearranged_fraction": float(np.mean(sites > 0)),
        "converged_samples": int(np.sum(np.asarray(d["converged"], dtype=bool))),
        "executor": res.executor,
        "seconds": time.perf_counter() - t0,
    }
    if getattr(args, "plot", None):
        draw([record], args.plot)
    if args.json:
        emit_json(record)
    else:
        for key, value in record.items():
            print(f"{key:>34}: {value}")
    return 0
