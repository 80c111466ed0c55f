"""``isostat ladder``: the one-dimensional toy model with random diagonals (model §6)."""

from __future__ import annotations

import argparse

from isostat import ensemble, lattice, plot
from isostat._validate import check_int, check_probability
from isostat.cli._common import (add_plot_argument, emit_json, int_at_least, nonnegative_int,
                                 null_reason, progress_wanted, sweep_of, warn)

#: A decay-length fit needs a window of at least this many sites.
MIN_FIT_POINTS = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ladder", help="1-D ladder toy model: decay length of the response",
                       description="Solve disorder realisations of the ladder toy model (model "
                                   "§6) exactly (sparse direct elastic solve), stretching the "
                                   "left-most horizontal bond; fit the decay lengths of the "
                                   "mean and typical horizontal displacement and compare with "
                                   "the paper's mean-field xi ~ O_v^-1/2.")
    p.add_argument("--length", type=sweep_of(int_at_least(4)), required=True,
                   help="number of cells L (>= 4; in bond lengths; comma list: sweep)")
    p.add_argument("--ov", type=sweep_of(float), required=True,
                   help="probability O_v of a diagonal per cell, in [0, 1] (comma list: sweep)")
    p.add_argument("--samples", type=int_at_least(2), default=200,
                   help="disorder realisations (>= 2, default 200)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--bootstrap", type=nonnegative_int, default=200,
                   help="bootstrap resamples for the uncertainties (default 200)")
    add_plot_argument(p, "the response profile u(x) with the fitted decay (a sweep over --ov: "
                         "the decay lengths against O_v with the mean field)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run, check=check, estimate=estimate, plot_records=draw)


def draw(records: list, path: str) -> None:
    """``--plot`` of a sweep: decay lengths against O_v (isostat.plot.plot_ladder)."""
    plot.plot_ladder(records, path=path)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    try:
        est = lattice.ladder.estimated_resources(args.length, args.samples)
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    return (est, f"ladder --length {args.length} --samples {args.samples}",
            "--length or --samples")


def run(args: argparse.Namespace) -> int:
    if args.samples < 2:
        raise ValueError(f"--samples must be an integer >= 2, got {args.samples}")
    ens = lattice.ladder_ensemble(args.length, args.ov, args.samples, args.seed,
                                  bootstrap=args.bootstrap,
                                  options=ensemble.EnsembleOptions(progress=progress_wanted()))
    record = {
        "length": ens.length, "ov": ens.ov, "samples": ens.samples, "seed": args.seed,
        "decay_length_mean": ens.mean_fit.decay_length,
        "decay_length_mean_uncertainty": ens.mean_fit.uncertainty,
        "fit_window_mean": list(ens.mean_fit.window),
        "decay_length_typical": ens.typical_fit.decay_length,
        "decay_length_typical_uncertainty": ens.typical_fit.uncertainty,
        "fit_window_typical": list(ens.typical_fit.window),
        "D_mean": ens.susceptibility_mean, "D_sem": ens.susceptibility_stderr,
        "D_stderr": ens.susceptibility_stderr,      # deprecated alias of D_sem
        "mean_field_decay_length": ens.mean_field,
        "mean_field_decay_length_discrete": ens.mean_field_discrete,
        "gap_decay_length": ens.gap_prediction,
        "kappa_squared": lattice.ladder.KAPPA_SQUARED,
        "max_residual": ens.max_residual, "untrusted_samples": ens.untrusted,
    }
    _explain(args, ens)
    if getattr(args, "plot", None):
        plot.plot_ladder_profile(ens, path=args.plot)
    if args.json:
        emit_json(record)
        return 0
    m, t = ens.mean_fit, ens.typical_fit
    print(f"ladder L={ens.length} O_v={ens.ov:g}, {ens.samples} samples (seed {args.seed})")
    print(f"  decay length, mean    <u(x)>      : {m.decay_length:.4g} +- {m.uncertainty:.2g}"
          f"  (fit x in [{m.window[0]}, {m.window[1]}])")
    print(f"  decay length, typical exp<ln u(x)>: {t.decay_length:.4g} +- {t.uncertainty:.2g}"
          f"  (fit x in [{t.window[0]}, {t.window[1]}])")
    print(f"  mean field (kappa^2 = 1/3)        : {ens.mean_field:.4g} "
          f"(discrete {ens.mean_field_discrete:.4g});  rare-gap -1/ln(1-O_v): "
          f"{ens.gap_prediction:.4g}")
    print(f"  D = <sum |delta|^2>               : {ens.susceptibility_mean:.6g} "
          f"+- {ens.susceptibility_stderr:.2g}")
    if ens.untrusted:
        print(f"  WARNING: {ens.untrusted} realisation(s) untrusted "
              f"(max residual {ens.max_residual:.2g})")
    return 0


def _explain(args, ens) -> None:
    """Warnings and null reasons: unreached fit windows, no decay, no bootstrap."""
    import math

    short = []
    for name, fit in (("mean", ens.mean_fit), ("typical", ens.typical_fit)):
        if math.isnan(fit.decay_length):
            short.append(name)
            reason = (f"fit window x in [{fit.window[0]}, {fit.window[1]}] has fewer than "
                      f"{MIN_FIT_POINTS} sites above the noise floor (fit window not reached)")
            null_reason(f"/decay_length_{name}", reason)
            null_reason(f"/decay_length_{name}_uncertainty", reason)
        elif math.isinf(fit.decay_length):
            null_reason(f"/decay_length_{name}", "infinite: the profile does not decay")
        if not math.isnan(fit.decay_length) and math.isnan(fit.uncertainty):
            null_reason(f"/decay_length_{name}_uncertainty",
                        "no bootstrap (--bootstrap 0)" if args.bootstrap == 0
                        else "fewer than 2 bootstrap resamples gave a finite decay length")
    if short:
        warn("fit_window_not_reached",
             f"the decay-length fit window of the {' and '.join(short)} profile holds fewer "
             f"than {MIN_FIT_POINTS} sites (the response falls below the noise floor or the "
             "mean's relative error exceeds 0.2 too soon): that decay length is null")
    if ens.ov == 0:
        for key in ("mean_field_decay_length", "mean_field_decay_length_discrete",
                    "gap_decay_length"):
            null_reason(f"/{key}", "infinite at O_v = 0 (no diagonals: no decay)")


def check(args: argparse.Namespace) -> None:
    """Validate one point's parameters (a sweep checks every point before running any)."""
    check_int("length", args.length, minimum=4)
    check_probability("ov", args.ov)
