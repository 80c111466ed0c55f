"""``isostat crossover``: the saturation length ℓ(O_v) of the isostatic transition (issue 27)."""

from __future__ import annotations

import argparse
import os

from isostat import lattice
from isostat.cli._common import (add_ensemble_arguments, emit_json, ensemble_options, int_at_least,
                                 nonnegative_int, positive_real, say, warn)


def _ov_list(text: str) -> list[float]:
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one O_v")
    for v in values:
        if not 0.0 < v <= 1.0:
            raise argparse.ArgumentTypeError(f"every O_v must be in (0, 1], got {v:g}")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"O_v values must be distinct, got {text!r}")
    return values


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "crossover",
        help="saturation length l(O_v) of D_y(H) and its exponent nu",
        description="For every O_v, disorder ensembles of D_y(H) on W x H networks (W = "
                    "--width-ratio x H) at heights up to --max-height, each solved accurately "
                    "(exact stiffness, double-double refinement); the saturation length l "
                    "(fit of <log10 D_y> = P (1 - exp(-(H-2)/l)); second definition: half "
                    "plateau), the plateau log10 D_max, nu of l ~ O_v^-nu, the data collapse, "
                    "compared with the ladder (0.67 typical, 0.86 mean) and mean field (1/2).")
    p.add_argument("--ov", type=_ov_list, required=True,
                   help="overconstraint densities, comma list, each in (0, 1] (e.g. "
                        "0.002,0.005,0.01,0.02,0.05,0.1)")
    p.add_argument("--samples", type=int_at_least(2), default=16,
                   help="realisations per (O_v, H) point (>= 2)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--max-height", type=int_at_least(8), default=100,
                   help="largest H, rows in all (>= 8); should be a few l of the smallest O_v")
    p.add_argument("--n-heights", type=int_at_least(3), default=9, metavar="N",
                   help="number of heights per O_v, roughly geometric from 6 to --max-height")
    p.add_argument("--width-ratio", type=positive_real, default=1.0,
                   help="W / H of every network (W = H: the paper's square systems)")
    p.add_argument("--bootstrap", type=int_at_least(10), default=200,
                   help="bootstrap replicates of every error")
    add_ensemble_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run, estimate=estimate)


def _heights(args):
    return lattice.crossover.crossover_heights(args.max_height, args.n_heights)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    try:
        est = lattice.crossover.study_resources(args.ov, _heights(args), args.samples,
                                                args.width_ratio)
    except (TypeError, ValueError):
        return None
    return (est, f"crossover --ov {','.join(f'{v:g}' for v in args.ov)} --samples "
                 f"{args.samples} --max-height {args.max_height}",
            "--max-height, --width-ratio or --samples")


def run(args: argparse.Namespace) -> int:
    heights = _heights(args)
    opts = ensemble_options(args)
    workers = 1 if opts.executor == "serial" else (opts.workers or os.cpu_count() or 1)
    # memory per worker, stated before any work and refused when the workers do not fit
    per_worker = lattice.crossover.check_study_memory(
        args.ov, heights, args.width_ratio, 1 if opts.scheduler else workers)
    quiet = args.quiet or args.json      # the notes: on stderr unless so, always in --log
    say(f"isostat crossover: about {per_worker / 2**20:.0f} MiB per worker (largest sample), "
        f"up to {workers} worker(s)", echo=not quiet)
    study, facts = lattice.crossover_study(
        args.ov, args.samples, args.seed, heights=heights, width_ratio=args.width_ratio,
        resume_dir=args.resume, options=opts, n_boot=args.bootstrap,
        log=lambda line: say(f"  {line}", echo=not quiet))
    record = {"samples": args.samples, "seed": args.seed, "max_height": args.max_height,
              "heights": heights, **study.record(),
              "untrusted_samples": int(sum(p.untrusted_samples for p in study.points)),
              "max_float64_error": max(p.max_float64_error for p in study.points),
              "bytes_per_worker": facts["bytes_per_worker"], "workers": facts["workers"],
              "executor": facts["executor"], "computed_blocks": facts["computed_blocks"],
              "resumed_blocks": facts["resumed_blocks"], "seconds": facts["seconds"]}
    for p in study.points:
        if not p.saturated:
            warn("not_saturated", f"O_v = {p.ov:g}: the largest height {heights[-1]} is below "
                                  f"{lattice.crossover.SATURATED_HEIGHTS:g} l = "
                                  f"{lattice.crossover.SATURATED_HEIGHTS * p.saturation_length:.3g}"
                                  " free rows: raise --max-height")
    if not study.plateau_exponent_trusted:
        warn("plateau_exponent_untrusted", "the plateau exponent mu is not trusted: "
                                           + "; ".join(study.plateau_exponent_warnings))
    if record["untrusted_samples"]:
        warn("untrusted_solves", f"{record['untrusted_samples']} samples failed the accurate "
                                 "solver's trust check (kept in the averages)")
    if args.json:
        emit_json(record)
        return 0
    print(f"crossover: {len(args.ov)} O_v x {len(heights)} heights (H = {heights[0]}..."
          f"{heights[-1]}, W = {args.width_ratio:g} H), {args.samples} samples each, seed "
          f"{args.seed} ({facts['seconds']:.1f} s)")
    print(f"  {'O_v':>7} {'l (rows)':>16} {'l_1/2':>14} {'l mean':>14} {'log10 D_max':>14}")
    for p in study.points:
        print(f"  {p.ov:7.4g} {p.saturation_length:8.3g} ± {p.saturation_length_err:<5.2g} "
              f"{p.saturation_length_half:6.3g} ± {p.saturation_length_half_err:<5.2g} "
              f"{p.saturation_length_mean:6.3g} ± {p.saturation_length_mean_err:<5.2g} "
              f"{p.log10_Dy_plateau:6.3g} ± {p.log10_Dy_plateau_err:<5.2g}"
              + ("" if p.saturated else "  (not saturated)"))
    print(f"  nu = {study.nu:.3g} ± {study.nu_err:.2g} (l_1/2: {study.nu_half:.3g} ± "
          f"{study.nu_half_err:.2g}; mean: {study.nu_mean:.3g} ± {study.nu_mean_err:.2g}; fit "
          f"range {study.nu_fit_range[0]:.3g}..{study.nu_fit_range[1]:.3g})")
    print(f"  plateau: log10 D_max ~ O_v^-mu, mu = {study.plateau_exponent:.3g} ± "
          f"{study.plateau_exponent_err:.2g}"
          + ("" if study.plateau_exponent_trusted else " (not trusted)"))
    print(f"  ladder: {study.ladder_nu_typical} typical, {study.ladder_nu_mean} mean; mean "
          f"field {study.mean_field_nu}; collapse rms {study.collapse_rms:.3g}")
    return 0
