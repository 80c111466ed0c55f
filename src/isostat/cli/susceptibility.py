"""``isostat susceptibility``: disorder-averaged D_y and D of the default perturbation."""

from __future__ import annotations

import argparse
import math

from isostat.cli._common import (add_ensemble_arguments, emit_json, ensemble_options,
                                 int_at_least, nonnegative_int, positive_int)

# The solver vocabulary (isostat.solvers.SOLVERS), spelled here so that --help needs no import;
# tests/test_cli.py checks the two agree.
SOLVERS = ("auto", "exact", "rational", "direct", "pcg", "cg", "dense")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "susceptibility",
        help="disorder-averaged susceptibility D_y of W x H networks",
        description="Average D_y = sum of dy^2 (and D = sum |delta|^2) over disorder realisations "
                    "for the paper's perturbation: boundary site (W//2, 1) shifted by (0, 1). "
                    "O_v = 0 uses the exact streaming engine; O_v > 0 the elastic solver.",
    )
    p.add_argument("--width", type=int_at_least(2), required=True, help="sites per row W (>= 2)")
    p.add_argument("--height", type=int_at_least(3), required=True,
                   help="rows H in all, boundary rows 0-1 included (>= 3)")
    p.add_argument("--ov", type=float, default=0.0, help="density of overconstraints O_v in [0, 1]")
    p.add_argument("--p-sym", type=float, default=0.5, help="probability of configuration S")
    p.add_argument("--samples", type=positive_int, default=10, help="disorder realisations")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--solver", choices=SOLVERS, default="auto",
                   help="exact engine (O_v = 0; rational: exact fractions), or an elastic "
                        "method (default: auto = exact at O_v = 0, else direct or pcg)")
    add_ensemble_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from isostat._validate import check_int, check_probability
    from isostat.lattice import Lattice
    from isostat.observables import summarize_log_values
    from isostat.solvers import plan

    Lattice(args.width, args.height)               # validates width and height
    ov = check_probability("ov", args.ov)
    check_probability("p_sym", args.p_sym)
    check_int("samples", args.samples, minimum=1)
    plan(args.solver, isostatic=ov == 0.0, parameter="--solver")   # refuse before any work
    from isostat.ensemble import SusceptibilityTask, run_ensemble
    from isostat.observables import bootstrap_log10_mean

    task = SusceptibilityTask(args.width, args.height, ov=ov, p_sym=args.p_sym,
                              solver=args.solver)
    result = run_ensemble(task, args.samples, args.seed, **ensemble_options(args))
    seconds = result.seconds
    data = result.data
    dy = summarize_log_values(data["log10_Dy"])
    d = summarize_log_values(data["log10_D"])
    ci = bootstrap_log10_mean(data["log10_Dy"], seed=args.seed)
    record = {
        "width": args.width, "height": args.height, "ov": ov, "p_sym": args.p_sym,
        "samples": args.samples, "seed": args.seed,
        "Dy_mean": dy.mean, "Dy_median": dy.median, "log10_Dy_mean": dy.log10_mean,
        "Dy_sem": dy.sem, "log10_Dy_sem": dy.log10_sem, "log10_Dy_median": dy.log10_median,
        "mean_log10_Dy": dy.mean_log10, "std_log10_Dy": dy.std_log10,
        "D_mean": d.mean, "log10_D_mean": d.log10_mean,
        "zero_fraction": dy.zero_fraction,
        "log10_Dy_mean_ci95": list(ci),
        "solver": str(data["solvers"]),
        "max_residual": float(np.max(data["residual"])),
        "untrusted_samples": int(np.sum(~data["trusted"].astype(bool))),
        "executor": result.executor, "computed_blocks": result.computed_blocks,
        "resumed_blocks": result.resumed_blocks,
        "seconds": seconds,
    }
    if args.json:
        emit_json(record)
    else:
        print(f"W x H = {args.width} x {args.height}, O_v = {ov}, {args.samples} samples, "
              f"seed {args.seed} ({seconds:.2f} s)")
        print(f"  <D_y>       = {_fmt(dy.log10_mean)}  (s.e.m. {_fmt(dy.log10_sem)}; 95% "
              f"bootstrap CI {_fmt(ci[0])} .. {_fmt(ci[1])})")
        print(f"  median D_y  = {_fmt(dy.log10_median)}")
        print(f"  <log10 D_y> = {dy.mean_log10:.4g} over samples with D_y > 0")
        print(f"  <D>         = {_fmt(d.log10_mean)}")
        print(f"  D_y = 0 in a fraction {dy.zero_fraction:.3g} of samples")
        if record["untrusted_samples"]:
            print(f"  WARNING: {record['untrusted_samples']} samples failed the solver's "
                  f"trust checks (max residual {record['max_residual']:.3g})")
    return 0


def _fmt(log10_value: float) -> str:
    if log10_value == -math.inf:
        return "0"
    if math.isnan(log10_value):
        return "nan"
    e = math.floor(log10_value)
    return f"{10 ** (log10_value - e):.4f}e{e:+d}"
