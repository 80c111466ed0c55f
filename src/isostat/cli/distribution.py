"""``isostat distribution``: P_h(δy) at chosen heights, pooled over disorder (O_v = 0)."""

from __future__ import annotations

import argparse

from isostat.cli._common import (add_ensemble_arguments, check_outputs, emit_json,
                                 ensemble_options, float_list, int_at_least, int_list,
                                 nonnegative_int, positive_int)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "distribution",
        help="distribution P_h(dy) of induced displacements at heights h (O_v = 0)",
        description="Histogram dy over the influence cone of the boundary shift at heights h "
                    "above it, pooled over realisations: weight at dy = 0, power-law exponent "
                    "theta of P_h(|dy|), cutoff delta_M(h). Exact streaming engine (O_v = 0).",
    )
    p.add_argument("--width", type=int_at_least(2), required=True)
    p.add_argument("--height", type=int_at_least(3), required=True)
    p.add_argument("--heights", type=int_list, required=True,
                   help="comma-separated heights h above the perturbed site (1 <= h <= H-2)")
    p.add_argument("--samples", type=positive_int, default=10)
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--p-sym", type=float, default=0.5)
    p.add_argument("--fit-window", type=float_list, default=None, metavar="LO,HI",
                   help="log10 limits of the power-law fit (default: 0.3..0.9 of log10 cutoff)")
    p.add_argument("--bins-per-decade", type=positive_int, default=4)
    add_ensemble_arguments(p)
    p.add_argument("--save", metavar="PATH", help="write PATH.npz + PATH.json (histograms)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from isostat._validate import check_probability
    from isostat.ensemble import DistributionTask, run_ensemble
    from isostat.lattice import Lattice
    from isostat.observables import analyse_distribution, growth_rate

    Lattice(args.width, args.height)
    check_probability("p_sym", args.p_sym)
    heights = sorted(set(args.heights))
    if not heights or heights[0] < 1 or heights[-1] > args.height - 2:
        raise ValueError(f"--heights must lie in [1, {args.height - 2}] (row 1 + h < H), "
                         f"got {args.heights}")
    if args.save is not None:
        check_outputs(files=[("--save", args.save + ".npz"), ("--save", args.save + ".json")])
    task = DistributionTask(args.width, args.height, tuple(heights), p_sym=args.p_sym,
                            bins_per_decade=args.bins_per_decade)
    if args.fit_window is not None:
        _check_fit_window(args.fit_window, task.edges())
    result = run_ensemble(task, args.samples, args.seed, **ensemble_options(args))
    d = result.data
    rows = analyse_distribution(heights, task.edges(), d["zero"], d["positive"], d["negative"],
                                d["cone_sites"], d["log10_cutoff"], fit_window=args.fit_window)
    if args.save is not None:
        result.save(args.save + ".npz")
    growth = growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                         [r.log10_cutoff_err for r in rows])
    record = {
        "width": args.width, "height": args.height, "samples": args.samples, "seed": args.seed,
        "p_sym": args.p_sym,
        "heights": [{
            "h": r.height, "cone_sites": r.cone_sites, "zero_weight": r.zero_weight,
            "theta": r.theta, "theta_err": r.theta_err, "theta_negative": r.theta_negative,
            "theta_negative_err": r.theta_negative_err, "fit_window": list(r.fit_window),
            "theta_reason": r.theta_reason or None,
            "theta_negative_reason": r.theta_negative_reason or None,
            "log10_cutoff": r.log10_cutoff, "log10_cutoff_err": r.log10_cutoff_err,
            "positive_fraction": r.positive_fraction,
        } for r in rows],
        "log10_cutoff_growth_per_row": growth.slope,
        "log10_cutoff_growth_per_row_err": growth.slope_err,
        "log10_cutoff_growth_per_row_reason": None if growth.slope == growth.slope else
        "needs at least two heights with a finite cutoff",
        "seconds": result.seconds,
    }
    if args.json:
        emit_json(record)
    else:
        print(f"P_h(dy) on {args.width} x {args.height}, {args.samples} samples, seed {args.seed} "
              f"({result.seconds:.1f} s)")
        print(f"{'h':>6} {'zero_w':>7} {'pos_frac':>8} {'theta':>14} {'window':>14} "
              f"{'log10 cutoff':>14}")
        for r in rows:
            print(f"{r.height:6d} {r.zero_weight:7.3f} {r.positive_fraction:8.3f} "
                  f"{r.theta:7.3f}±{r.theta_err:<6.3f} {r.fit_window[0]:6.1f}..{r.fit_window[1]:<6.1f}"
                  f" {r.log10_cutoff:8.2f}±{r.log10_cutoff_err:<5.2f}")
        print(f"cutoff grows by {growth.slope:.4g} ± {growth.slope_err:.2g} decades per row")

    return 0


def _check_fit_window(window: list, edges) -> None:
    """``--fit-window LO,HI``: two finite numbers, LO < HI, inside the histogram's range."""
    lo_lim, hi_lim = float(edges[0]), float(edges[-1])
    if len(window) != 2:
        raise ValueError(f"--fit-window takes two numbers LO,HI, got {window}")
    lo, hi = window
    if not all(x == x and abs(x) != float("inf") for x in (lo, hi)):
        raise ValueError(f"--fit-window must be two finite numbers LO,HI, got {lo},{hi}")
    if not lo < hi:
        raise ValueError(f"--fit-window needs LO < HI (log10 |dy| limits), got {lo},{hi}")
    if lo < lo_lim or hi > hi_lim:
        raise ValueError(f"--fit-window must lie in the histogram's range [{lo_lim:g}, "
                         f"{hi_lim:g}] (log10 |dy|), got {lo},{hi}")
