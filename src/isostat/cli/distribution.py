"""``isostat distribution``: P_h(δy) at chosen heights, pooled over disorder (O_v = 0)."""

from __future__ import annotations

import argparse

import isostat
from isostat import ensemble, lattice, plot
from isostat._validate import check_probability
from isostat.cli import _dim3
from isostat.cli._common import (add_ensemble_arguments, add_plot_argument, check_outputs,
                                 concurrent_samples, emit_json, ensemble_options, float_list,
                                 int_at_least, int_list, nonnegative_int, null_reason,
                                 positive_int, sweep_of, warn)

#: Below this many realisations the s.e.m. of log10 delta_M(h) (and its growth
#: rate) rests on too few values to mean much.
MIN_SAMPLES_ERR = 5


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "distribution",
        help="distribution P_h(dy) of induced displacements at heights h (O_v = 0)",
        description="Histogram dy over the influence cone of the boundary shift at heights h "
                    "above it, pooled over realisations: weight at dy = 0, power-law exponent "
                    "theta of P_h(|dy|), cutoff delta_M(h). Exact streaming engine (O_v = 0).",
    )
    p.add_argument("--width", type=sweep_of(int_at_least(2)), required=True,
                   help="sites per row W (>= 2; lattice units; comma list: sweep)")
    p.add_argument("--height", type=sweep_of(int_at_least(3)), required=True,
                   help="rows H in all (>= 3; lattice units; comma list: sweep)")
    p.add_argument("--heights", type=int_list, required=True,
                   help="comma-separated heights h above the perturbed site, in rows "
                        "(1 <= h <= H-2); all are measured in one run")
    p.add_argument("--samples", type=positive_int, default=10, help="disorder realisations")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--p-sym", type=sweep_of(float), default=0.5,
                   help="probability of configuration S, in [0, 1] (comma list: sweep)")
    p.add_argument("--fit-window", type=float_list, default=None, metavar="LO,HI",
                   help="log10(dy) limits of the power-law fit, in decades of the boundary "
                        "shift (default: 0.3..0.9 of the mean log10 cutoff at each h)")
    p.add_argument("--bins-per-decade", type=positive_int, default=4,
                   help="histogram bins per decade of |dy|")
    _dim3.add_dim_argument(p)
    add_ensemble_arguments(p)
    p.add_argument("--save", metavar="PATH", help="write PATH.npz + PATH.json (histograms)")
    add_plot_argument(p, "P_h(|dy|) at every --heights h with the fitted power law over its "
                         "window (one run, not a sweep)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run, check=check, estimate=estimate)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    if args.dim == 3:
        return _dim3.estimate(args, "distribution")
    try:
        est = lattice.observables.estimated_resources(
            args.width, args.height, args.samples, distribution=True,
            concurrent=concurrent_samples(args), n_heights=len(set(args.heights)),
            bins_per_decade=args.bins_per_decade)
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    return (est, f"distribution --width {args.width} --height {args.height} --samples "
                 f"{args.samples}", "--width, --height or --samples")


def run(args: argparse.Namespace) -> int:
    if args.dim == 3:
        _dim3.check_point(args)
    else:
        lattice.Lattice(args.width, args.height)
    check_probability("p_sym", args.p_sym)
    heights = sorted(set(args.heights))
    if not heights or heights[0] < 1 or heights[-1] > args.height - 2:
        raise ValueError(f"--heights must lie in [1, {args.height - 2}] (row 1 + h < H), "
                         f"got {args.heights}")
    if args.save is not None:
        check_outputs(files=[("--save", args.save + ".npz"), ("--save", args.save + ".json")])
    if args.dim == 3:
        return _dim3.run_distribution(args, heights, _check_fit_window)
    # Each realisation's own histograms: every error below is bootstrapped over realisations.
    task = lattice.DistributionTask(args.width, args.height, tuple(heights), p_sym=args.p_sym,
                                    bins_per_decade=args.bins_per_decade, sample_histograms=True)
    if args.fit_window is not None:
        _check_fit_window(args.fit_window, task.edges())
    result = ensemble.run_ensemble(task, args.samples, args.seed,
                                   options=ensemble_options(args), resume_dir=args.resume)
    d = result.data
    rows = lattice.analyse_distribution(heights, task.edges(), d["zero"], d["positive"],
                                        d["negative"], d["cone_sites"], d["log10_cutoff"],
                                        fit_window=args.fit_window)
    study = _study(task, heights, d, args.fit_window)
    if args.save is not None:
        result.save(args.save + ".npz")
    growth = isostat.stats.growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                                       [r.log10_cutoff_err for r in rows])
    growth_reason = _explain(args, task, rows, d, growth)
    _explain_study(args, study)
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
            "theta_bootstrap_err": q.theta_err, "theta_window_syst": q.theta_window_syst,
            "zero_weight_err": q.zero_weight_err, "zero_weight_moving": q.zero_weight_moving,
            "rho_local": q.rho_local, "rho_local_err": q.rho_local_err,
            "log10_spread": q.log10_spread, "range_exceeded": q.range_exceeded,
        } for r, q in zip(rows, study.heights)],
        "rho": study.rho, "rho_err": study.rho_err, "rho_window_syst": study.rho_window_syst,
        "rho_heights": list(study.rho_heights),
        "rho_prefactor": study.rho_prefactor, "rho_prefactor_err": study.rho_prefactor_err,
        "theta_inf": study.theta_inf, "theta_inf_err": study.theta_inf_err,
        "theta_inf_kappa": study.theta_inf_kappa, "theta_inf_chi2_dof": study.theta_inf_chi2_dof,
        "theta_inf_heights": list(study.theta_inf_heights),
        "log10_cutoff_growth_per_row": growth.slope,
        "log10_cutoff_growth_per_row_err": growth.slope_err,
        "log10_cutoff_growth_per_row_reason": None if growth.slope == growth.slope else
        (growth_reason or "needs at least two heights with a finite cutoff"),
        "seconds": result.seconds,
    }
    if getattr(args, "plot", None):
        plot.plot_distribution(rows, path=args.plot,
                               title=f"W x H = {args.width} x {args.height}, {args.samples} "
                                     f"samples, $p_S = {args.p_sym:g}$")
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
        print(f"cutoff grows by {growth.slope:.4g} ± {growth.slope_err:.2g} decades per row"
              + (f" ({growth_reason})" if growth_reason and growth.slope != growth.slope else ""))
        for r in rows:
            if r.theta != r.theta:
                print(f"  h = {r.height}: theta is nan: {r.theta_reason}")
        print(f"{'h':>6} {'theta (bootstrap, window syst)':>32} {'zero weight':>15} "
              f"{'rho_local (h, next h)':>22}")
        for q in study.heights:
            print(f"{q.height:6d} {q.theta:9.4f} ± {q.theta_err:<7.4f} syst {q.theta_window_syst:<7.4f}"
                  f" {q.zero_weight:7.4f} ± {q.zero_weight_err:<6.4f} "
                  f"{q.rho_local:9.3f} ± {q.rho_local_err:<6.3f}")
        print(f"rho = {study.rho:.4g} ± {study.rho_err:.2g} (window systematic "
              f"{study.rho_window_syst:.2g}; P_h at fixed dy, heights "
              f"{', '.join(map(str, study.rho_heights)) or 'none'})"
              + (f": {study.rho_reason}" if study.rho_reason else ""))
        print(f"rho of the amplitude A_h of P_h = A_h dy^-theta_h: {study.rho_prefactor:.4g} ± "
              f"{study.rho_prefactor_err:.2g}")
        print(f"theta(h) = theta_inf - kappa / log10 delta_M(h) over h = "
              f"{', '.join(map(str, study.theta_inf_heights)) or 'none'}: theta_inf = "
              f"{study.theta_inf:.4f} ± {study.theta_inf_err:.2g}, kappa = "
              f"{study.theta_inf_kappa:.3g}, chi2/dof = {study.theta_inf_chi2_dof:.2g}")

    return 0


def _study(task, heights, d, fit_window):
    """θ with bootstrap errors, window systematic, zero-weight errors and ρ
    (:func:`isostat.lattice.scaling.analyse_theta_study`) from the per-realisation histograms."""
    import numpy as np

    k = len(heights)
    cone = np.asarray(d["sample_cone_sites"], dtype=np.int64).reshape(-1, k)
    zero = np.rint(np.asarray(d["zero_fraction"], dtype=float).reshape(-1, k) * cone)
    pos = np.asarray(d["sample_positive"]).reshape(len(cone), k, -1)
    neg = np.asarray(d["sample_negative"]).reshape(len(cone), k, -1)
    edges = task.edges()
    return lattice.scaling.analyse_theta_study(
        heights, [edges] * k, [pos[:, i] for i in range(k)], [neg[:, i] for i in range(k)],
        zero.astype(np.int64), cone[0], d["log10_cutoff"], fit_window=fit_window)


def _explain_study(args, study) -> None:
    """Null reasons of the study's fields (θ's bootstrap and window errors, zero weight, ρ)."""
    import math

    few = "needs at least 2 samples" if args.samples < 2 else None
    over = [q.height for q in study.heights if q.range_exceeded]
    if over:
        warn("range_exceeded", f"at h = {', '.join(map(str, over))} the nonzero |dy| of one "
                               "realisation span more than "
                               f"{lattice.scaling.RANGE_LIMIT_DECADES:g} decades, beyond the "
                               "engine's per-value exponents: zero_weight and the low part of "
                               "P_h are not exact there")
    for k, q in enumerate(study.heights):
        base = f"/heights/{k}"
        no_theta = f"h = {q.height}: {q.theta_reason}" if q.theta_reason else None
        reasons = {
            "theta_bootstrap_err": no_theta or few or "the bootstrap failed on every resample",
            "theta_window_syst": no_theta or ("an explicit --fit-window: no window systematic"
                                              if args.fit_window is not None else
                                              "no shifted window could be fitted"),
            "zero_weight_err": few or "undefined",
            "zero_weight_moving": "no realisation's row moved at this height",
            "log10_spread": "no site of this row moved in any sample",
            "rho_local": ("the top height has no next height" if k == len(study.heights) - 1
                          else f"the fit windows of h = {q.height} and the next height share "
                               "no decade of dy (or one has no window)"),
        }
        reasons["rho_local_err"] = (reasons["rho_local"] if not math.isfinite(q.rho_local)
                                    else few or "the bootstrap failed on every resample")
        for key, why in reasons.items():
            if not math.isfinite(getattr(q, "theta_err" if key == "theta_bootstrap_err" else key)):
                null_reason(f"{base}/{key}", why)
    for key in ("theta_inf", "theta_inf_err", "theta_inf_kappa", "theta_inf_chi2_dof"):
        if not math.isfinite(getattr(study, key)):
            null_reason(f"/{key}", "needs at least 3 heights with a theta whose mean cutoff "
                                   "reaches 10^30" if not math.isfinite(study.theta_inf) else
                        "needs a degree of freedom (4 heights)")
    if not math.isfinite(study.rho):
        for key in ("rho", "rho_err", "rho_window_syst", "rho_prefactor", "rho_prefactor_err"):
            null_reason(f"/{key}", study.rho_reason)
    else:
        if not math.isfinite(study.rho_err):
            null_reason("/rho_err", few or "the bootstrap failed on every resample")
        if not math.isfinite(study.rho_prefactor):
            null_reason("/rho_prefactor", "a height in the fit has no theta")
        if not math.isfinite(study.rho_prefactor_err):
            null_reason("/rho_prefactor_err", few or "the bootstrap failed on every resample"
                        if math.isfinite(study.rho_prefactor) else "a height in the fit has no "
                        "theta")
        if not math.isfinite(study.rho_window_syst):
            null_reason("/rho_window_syst", "an explicit --fit-window: no window systematic"
                        if args.fit_window is not None else "no shifted window could be fitted")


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


def cone_wraps(height: int, width: int) -> bool:
    """Whether the influence cone ``h`` rows above the apex wraps the periodic width.

    The cone widens by one site per row, so at height ``h`` it spans about
    ``h + 1`` sites; beyond ``W`` sites it overlaps itself around the cylinder,
    and ``P_h(δy)`` is no longer the paper's infinite-width measurement.
    """
    return height + 1 > width


def _explain(args, task, rows, d, growth) -> str | None:
    """Warnings (stderr + JSON) and null reasons for one distribution run."""
    import math

    import numpy as np

    wrapped = [r.height for r in rows if cone_wraps(r.height, args.width)]
    if wrapped:
        warn("cone_wraps", f"the influence cone wraps the periodic width W = {args.width} at "
                           f"h = {', '.join(map(str, wrapped))} (cone width h + 1 > W): the "
                           "distribution there is not the paper's (infinite-width) measurement")
    if args.samples < MIN_SAMPLES_ERR:
        warn("too_few_samples", f"{args.samples} samples: the s.e.m. of log10 delta_M(h) and "
                                f"its growth rate need at least {MIN_SAMPLES_ERR} "
                                f"({'null' if args.samples < 2 else 'unreliable'} here)")
    cut = np.asarray(d["log10_cutoff"], dtype=float).reshape(-1, len(rows))
    unreached = []
    for k, r in enumerate(rows):
        base = f"/heights/{k}"
        if args.samples < 2:
            null_reason(f"{base}/log10_cutoff_err", "needs at least 2 samples")
        # The fit's own reasons (isostat.lattice.observables.analyse_distribution) explain the nulls.
        for key, value, reason in (("theta", r.theta, r.theta_reason),
                                   ("theta_negative", r.theta_negative, r.theta_negative_reason)):
            if value != value:
                null_reason(f"{base}/{key}", f"h = {r.height}: {reason}")
                null_reason(f"{base}/{key}_err", f"h = {r.height}: {reason}")
            else:
                null_reason(f"{base}/{key}_reason", f"{key} is defined")
        if r.theta != r.theta:
            if not all(math.isfinite(w) for w in r.fit_window):
                for j in (0, 1):
                    null_reason(f"{base}/fit_window/{j}", f"h = {r.height}: {r.theta_reason}")
            unreached.append(r.height)
        if math.isfinite(r.fit_window[1]):
            top = cut[:, k][np.isfinite(cut[:, k])]
            if r.height not in unreached and (not top.size or r.fit_window[1] > top.max()):
                unreached.append(r.height)
        if r.log10_cutoff == -math.inf:
            null_reason(f"{base}/log10_cutoff", "-inf: no site of this row moved in any sample")
    if unreached:
        warn("fit_window_not_reached",
             f"the power-law fit window is not reached at h = {', '.join(map(str, unreached))} "
             "(too few non-empty bins in it, or its upper limit beyond the largest |dy| seen): "
             "theta there is null or rests on an extrapolated window")
    growth_reason = None
    errs = [r.log10_cutoff_err for r in rows]
    if len(rows) < 2:
        growth_reason = "the growth rate needs at least 2 heights"
    elif not all(math.isfinite(r.log10_cutoff) for r in rows):
        growth_reason = "a height has no finite cutoff (no site moved there)"
    elif not all(math.isfinite(e) and e > 0 for e in errs):
        growth_reason = ("the weighted fit needs a positive, finite error of log10 delta_M(h) "
                         "at every height (at least 2 samples that differ)")
    if growth_reason is not None and not math.isfinite(growth.slope):
        null_reason("/log10_cutoff_growth_per_row", growth_reason)
        null_reason("/log10_cutoff_growth_per_row_err", growth_reason)
    elif not math.isfinite(growth.slope_err):
        null_reason("/log10_cutoff_growth_per_row_err",
                    growth_reason or "needs at least 3 heights for an error")
    if math.isfinite(growth.slope):
        null_reason("/log10_cutoff_growth_per_row_reason", "the growth rate is defined")
    return growth_reason


def check(args: argparse.Namespace) -> None:
    """Validate one point's parameters (a sweep checks every point before running any)."""
    if args.dim == 3:
        _dim3.check_point(args)
    else:
        lattice.Lattice(args.width, args.height)
    check_probability("p_sym", args.p_sym)
    if max(args.heights) > args.height - 2 or min(args.heights) < 1:
        raise ValueError(f"--heights must lie in [1, {args.height - 2}] (row 1 + h < H) at "
                         f"height {args.height}, got {args.heights}")
