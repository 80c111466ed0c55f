"""``isostat susceptibility``: disorder-averaged D_y and D of the default perturbation."""

from __future__ import annotations

import argparse
import math

import isostat
from isostat import elastic, ensemble, lattice, plot
from isostat._validate import check_int, check_probability
from isostat.cli import _dim3
from isostat.cli._common import (add_ensemble_arguments, add_plot_argument, concurrent_samples,
                                 emit_json, ensemble_options, int_at_least, log10_mean_error,
                                 nonnegative_int, null_reason, positive_int, sweep_of, warn)

#: Fewer samples than this make the 95 % percentile-bootstrap interval of
#: log10 <D_y> unreliable (its 2.5 % tails are then set by one or two samples).
MIN_SAMPLES_CI = 10

# The solver vocabulary (isostat.elastic.solvers.SOLVERS), spelled here so that --help needs no import;
# tests/cli/test_cli.py checks the two agree.
SOLVERS = ("auto", "exact", "rational", "direct", "pcg", "cg", "dense")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "susceptibility",
        help="disorder-averaged susceptibility D_y of W x H networks",
        description="Average D_y = sum of dy^2 (and D = sum |delta|^2) over disorder realisations "
                    "for the paper's perturbation: boundary site (W//2, 1) shifted by (0, 1). "
                    "O_v = 0 uses the exact streaming engine; O_v > 0 the elastic solver.",
    )
    p.add_argument("--width", type=sweep_of(int_at_least(2)), required=True,
                   help="sites per row W (>= 2; lattice units; comma list: sweep)")
    p.add_argument("--height", type=sweep_of(int_at_least(3)), required=True,
                   help="rows H in all, boundary rows 0-1 included (>= 3; lattice units; "
                        "comma list: sweep)")
    p.add_argument("--ov", type=sweep_of(float), default=0.0,
                   help="density of overconstraints O_v in [0, 1] (fraction of sites with a "
                        "third bond; comma list: sweep)")
    p.add_argument("--p-sym", type=sweep_of(float), default=0.5,
                   help="probability of configuration S, in [0, 1] (comma list: sweep)")
    p.add_argument("--samples", type=positive_int, default=10, help="disorder realisations")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--solver", choices=SOLVERS, default="auto",
                   help="exact engine (O_v = 0; rational: exact fractions), or an elastic "
                        "method (default: auto = exact at O_v = 0, else direct or pcg)")
    p.add_argument("--refine", action="store_true",
                   help="elastic solves with the exact stiffness and double-double iterative "
                        "refinement (accurate near the isostatic limit, e.g. O_v < 0.01 at "
                        "large H; about 1.5x the time; default: plain float64)")
    _dim3.add_dim_argument(p)
    add_ensemble_arguments(p)
    add_plot_argument(p, "<D_y> against H on a log scale with error bars, one curve per O_v "
                         "(a sweep over --height and --ov draws the curves)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run, check=check, estimate=estimate, plot_records=draw)


def draw(records: list, path: str) -> None:
    """``--plot``: one run's or a sweep's records (isostat.plot.plot_susceptibility)."""
    plot.plot_susceptibility(records, path=path)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    if args.dim == 3:
        return _dim3.estimate(args, "susceptibility")
    try:
        est = lattice.observables.estimated_resources(args.width, args.height, args.samples,
                                                      ov=float(args.ov),
                                                      concurrent=concurrent_samples(args))
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    return (est, f"susceptibility --width {args.width} --height {args.height} --samples "
                 f"{args.samples}", "--width, --height or --samples")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    if args.dim == 3:
        return _dim3.run_susceptibility(args)
    lattice.Lattice(args.width, args.height)               # validates width and height
    ov = check_probability("ov", args.ov)
    check_probability("p_sym", args.p_sym)
    check_int("samples", args.samples, minimum=1)
    elastic.plan(args.solver, isostatic=ov == 0.0, parameter="--solver")   # refuse before any work

    if args.refine:
        if args.solver not in ("auto", "direct"):
            raise ValueError(f"--refine refines the direct solve: --solver must be auto or "
                             f"direct, got {args.solver}")
    task = lattice.SusceptibilityTask(args.width, args.height, ov=ov, p_sym=args.p_sym,
                                      solver=args.solver, refine=args.refine)
    result = ensemble.run_ensemble(task, args.samples, args.seed,
                                   options=ensemble_options(args), resume_dir=args.resume)
    seconds = result.seconds
    data = result.data
    dy = isostat.stats.summarize_log_values(data["log10_Dy"])
    d = isostat.stats.summarize_log_values(data["log10_D"])
    ci = isostat.stats.bootstrap_log10_mean(data["log10_Dy"], seed=args.seed)
    # Uncertainty of log10 <D_y> in decades (the tail-aware bootstrap, not the delta method).
    lme = log10_mean_error(data["log10_Dy"], seed=args.seed, samples=args.samples,
                           symbol="D_y")
    log10_err = lme.err
    _explain(args.samples, dy, log10_err)
    record = {
        "width": args.width, "height": args.height, "ov": ov, "p_sym": args.p_sym,
        "samples": args.samples, "seed": args.seed,
        "Dy_mean": dy.mean, "Dy_median": dy.median, "log10_Dy_mean": dy.log10_mean,
        "Dy_sem": dy.sem, "log10_Dy_mean_err": log10_err,
        "log10_Dy_mean_err_method": lme.method,
        "log10_Dy_mean_err_delta": lme.delta_err,
        "log10_Dy_mean_err_bootstrap": lme.bootstrap_err,
        "Dy_effective_samples": lme.effective_samples,
        "log10_Dy_sem": dy.log10_sem,     # deprecated alias: log10(Dy_sem), not an uncertainty
        "log10_Dy_median": dy.log10_median,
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
    if getattr(args, "plot", None):
        draw([record], args.plot)
    if args.json:
        emit_json(record)
    else:
        print(f"W x H = {args.width} x {args.height}, O_v = {ov}, {args.samples} samples, "
              f"seed {args.seed} ({seconds:.2f} s)")
        print(f"  <D_y>       = {_fmt(dy.log10_mean)}  (s.e.m. {_fmt(dy.log10_sem)}, "
              f"{log10_err:.2g} decades; 95% bootstrap CI {_fmt(ci[0])} .. {_fmt(ci[1])})")
        print(f"  median D_y  = {_fmt(dy.log10_median)}")
        print(f"  <log10 D_y> = {dy.mean_log10:.4g} over samples with D_y > 0")
        print(f"  <D>         = {_fmt(d.log10_mean)}")
        print(f"  D_y = 0 in a fraction {dy.zero_fraction:.3g} of samples")
        if record["untrusted_samples"]:
            print(f"  WARNING: {record['untrusted_samples']} samples failed the solver's "
                  f"trust checks (max residual {record['max_residual']:.3g})")
    return 0


def _explain(samples: int, dy, log10_err: float) -> None:
    """Warnings and null reasons for statistics these samples cannot support."""
    if samples < 2:
        warn("too_few_samples", f"{samples} sample: the standard error and the bootstrap "
                                "interval need at least 2 samples (they are null)")
        for key in ("Dy_sem", "log10_Dy_sem", "log10_Dy_mean_err", "log10_Dy_mean_ci95",
                    "log10_Dy_mean_err_delta", "log10_Dy_mean_err_bootstrap"):
            null_reason(f"/{key}", "needs at least 2 samples")
        null_reason("/log10_Dy_mean_ci95/0", "needs at least 2 samples")
        null_reason("/log10_Dy_mean_ci95/1", "needs at least 2 samples")
    elif samples < MIN_SAMPLES_CI:
        warn("too_few_samples", f"{samples} samples: the 95% bootstrap interval of log10 <D_y> "
                                f"needs about {MIN_SAMPLES_CI} or more to be meaningful")
    if dy.zero_fraction == 1.0:
        for key in ("log10_Dy_mean", "log10_Dy_median", "log10_Dy_mean_ci95/0",
                    "log10_Dy_mean_ci95/1", "log10_Dy_sem"):
            null_reason(f"/{key}", "-inf: D_y = 0 in every sample (log10 of zero)")
        for key in ("mean_log10_Dy", "std_log10_Dy", "log10_Dy_mean_err",
                    "log10_Dy_mean_err_delta", "log10_Dy_mean_err_bootstrap"):
            null_reason(f"/{key}", "no sample with D_y > 0")
    elif dy.zero_fraction > 0:
        null_reason("/log10_Dy_median", "-inf: D_y = 0 in at least half of the samples")
    if math.isnan(getattr(dy, "std_log10", 0.0)) and dy.zero_fraction < 1.0:
        null_reason("/std_log10_Dy", "needs at least 2 samples with D_y > 0")


def _fmt(log10_value: float) -> str:
    if log10_value == -math.inf:
        return "0"
    if math.isnan(log10_value):
        return "nan"
    e = math.floor(log10_value)
    return f"{10 ** (log10_value - e):.4f}e{e:+d}"


def check(args: argparse.Namespace) -> None:
    """Validate one point's parameters (a sweep checks every point before running any)."""
    if args.dim == 3:
        return _dim3.check_point(args, elastic=True)
    lattice.Lattice(args.width, args.height)
    check_probability("ov", args.ov)
    check_probability("p_sym", args.p_sym)
