"""``isostat percolation``: rigidity percolation of the bond-diluted triangular lattice."""

from __future__ import annotations

import argparse

from isostat import plot, rigidity
from isostat._progress import Progress
from isostat.cli._common import (add_ensemble_arguments, add_plot_argument, check_outputs,
                                 emit_json, ensemble_options, float_list, int_at_least, int_list,
                                 nonnegative_int, null_reason, positive_int, progress_wanted,
                                 sweep_of, warn)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "percolation", help="spanning rigid cluster of the bond-diluted triangular lattice",
        description="Generic rigidity percolation on an L x L bond-diluted triangular lattice. "
                    "--p: per p, the probability that a rigid cluster spans bottom to top "
                    "(open boundaries) and the mean fraction of present bonds in it.  --sweep: "
                    "one incremental sweep per sample (bonds inserted in random order, rigid "
                    "clusters kept up to date) gives each sample's threshold p* = n*/m and the "
                    "whole curve; --sizes adds the finite-size-scaling fit of p_c and nu.  "
                    "Published threshold: p_c = 0.6602 +- 0.0004 (Jacobs & Thorpe 1995).")
    p.add_argument("--size", type=sweep_of(int_at_least(2)), default=None,
                   help="lattice size L, sites per side (>= 2; comma list: one run per size)")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--p", type=float_list, metavar="P[,P2,...]",
                      help="bond occupation probabilities in [0, 1] (open boundaries; all in "
                           "one run, samples coupled across p)")
    mode.add_argument("--sweep", action="store_true",
                      help="one incremental sweep per sample: thresholds and whole curves")
    p.add_argument("--sizes", type=int_list, default=None, metavar="L1,L2,...",
                   help="with --sweep: several sizes and the finite-size-scaling fit")
    p.add_argument("--boundary", choices=("open", "periodic"), default="open",
                   help="with --sweep: open (spanning = a rigid cluster touching the bottom "
                        "and top rows) or periodic (spanning = a rigid cluster that wraps; "
                        "L even)")
    p.add_argument("--samples", type=positive_int, default=10, help="lattices (per p / per size)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="master seed")
    p.add_argument("--save", metavar="PATH",
                   help="with --sweep: write PATH.npz + PATH.json (per-sample records and "
                        "summed curves; PATH_L<L> for each size with --sizes)")
    add_plot_argument(p, "the spanning probability against p per size and p_c (--sweep: from "
                         "the sample thresholds; with --sizes also the finite-size scaling)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    add_ensemble_arguments(p)
    p.set_defaults(func=run, estimate=estimate, plot_records=draw)


def draw(records: list, path: str) -> None:
    """``--plot``: one run's or a sweep's records (isostat.plot.plot_percolation)."""
    plot.plot_percolation(records, path=path)


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    sizes = set(args.sizes or []) | ({args.size} if args.size is not None else set())
    if not sizes:
        return None
    n_p = None if args.sweep else len(args.p or [1])
    try:
        total = None
        for size in sorted(sizes):
            est = rigidity.percolation.estimated_resources(size, args.samples, n_p=n_p)
            total = est if total is None else total + est
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    what = f"percolation --size {max(sizes)} --samples {args.samples}"
    return total, what, "--size/--sizes or --samples"


def run(args: argparse.Namespace) -> int:
    if args.sweep:
        return _run_sweep(args)
    if args.size is None:
        raise ValueError("--size is required with --p")
    if args.sizes is not None or args.save or args.boundary != "open":
        raise ValueError("--sizes, --save and --boundary periodic need --sweep")
    return _run_p(args)


def _run_p(args: argparse.Namespace) -> int:
    import time

    if not args.p:
        raise ValueError("--p needs at least one probability")
    t0 = time.perf_counter()
    est = rigidity.spanning_probability(args.size, args.p, args.samples, args.seed,
                                        options=ensemble_options(args), resume_dir=args.resume)
    seconds = time.perf_counter() - t0
    if est.samples < 2:
        warn("too_few_samples", f"{est.samples} sample: the errors of P_span and of the "
                                "spanning fraction need at least 2 samples")
        for k in range(len(est.p)):
            null_reason(f"/results/{k}/mean_fraction_error", "needs at least 2 samples")
    rows = [{"p": float(p), "spanning_probability": float(P), "spanning_probability_error": float(pe),
             "mean_fraction": float(f), "mean_fraction_error": float(fe)}
            for p, P, pe, f, fe in zip(est.p, est.probability, est.probability_error,
                                       est.mean_fraction, est.mean_fraction_error)]
    record = {"size": est.size, "samples": est.samples, "seed": est.seed,
              "boundary": est.boundary, "spanning": "bottom-to-top rigid cluster",
              "fraction_of": "present bonds", "p_c_reference": rigidity.percolation.PC_REFERENCE,
              "results": rows, "seconds": seconds}
    if getattr(args, "plot", None):
        draw([record], args.plot)
    if args.json:
        emit_json(record)
    else:
        print(f"L = {est.size}, {est.samples} samples, {est.boundary} boundaries "
              f"(p_c reference {rigidity.percolation.PC_REFERENCE})")
        print("     p   P_span  +-err   fraction")
        for r in rows:
            print(f"{r['p']:6.4f}  {r['spanning_probability']:6.3f}  {r['spanning_probability_error']:5.3f}"
                  f"   {r['mean_fraction']:.4f}")
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    import time

    sizes = sorted(set(args.sizes or []) | ({args.size} if args.size is not None else set()))
    if not sizes:
        raise ValueError("--sweep needs --size or --sizes")
    if args.sizes is not None and len(set(args.sizes)) < 2:
        raise ValueError(f"--sizes needs at least two distinct sizes, got {args.sizes}")
    for L in sizes:  # validate every size before any work starts
        rigidity.lattice_bonds(L, args.boundary)
    if args.sizes is not None and args.samples < 10:
        raise ValueError(f"--samples must be >= 10 for the finite-size-scaling fit, got {args.samples}")
    if args.save:
        targets = ([args.save] if len(sizes) == 1 else [f"{args.save}_L{L}" for L in sizes])
        check_outputs(files=[("--save", t + ext) for t in targets for ext in (".npz", ".json")])
    opts = ensemble_options(args)
    t0 = time.perf_counter()
    per_size = {}
    # one line over the sizes (ETA weighted by each size's estimated seconds), each size's
    # ensemble bar after it
    weights = [rigidity.percolation.estimated_resources(L, args.samples).seconds
               for L in sizes]
    with Progress(len(sizes), "sizes", label="percolation", weights=weights,
                  enabled=progress_wanted() and len(sizes) > 1) as bar:
        for L in sizes:
            bar.note = f"L = {L}"
            ens = rigidity.sweep_ensemble(L, args.samples, args.seed, boundary=args.boundary,
                                          options=opts, resume_dir=args.resume)
            per_size[L] = ens
            if args.save:
                ens.ensemble.save(args.save if len(sizes) == 1 else f"{args.save}_L{L}")
            bar.update()
    main = per_size[args.size if args.size is not None else max(sizes)]
    pc_ref, pc_ref_err = rigidity.percolation.PC_REFERENCE, rigidity.percolation.PC_REFERENCE_ERROR
    rows = [{"size": L, "mean": e.mean, "mean_error": e.mean_error, "width": e.width,
             "width_error": e.width_error,
             "p_inf_bonds_at_reference": float(e.canonical([pc_ref], "p_inf_bonds")[0]),
             "spanning_probability_at_reference": float(e.canonical([pc_ref])[0]),
             "seconds": e.seconds}
            for L, e in per_size.items()]
    record = {"size": main.size, "samples": main.samples, "seed": args.seed,
              "boundary": args.boundary,
              "spanning": ("a rigid cluster touching the bottom and top rows"
                           if args.boundary == "open" else
                           "a rigid cluster that wraps (contains a site and a periodic image)"),
              "thresholds": main.thresholds.tolist(),
              "threshold_unit": "bond fraction n*/m (m = all lattice bonds)",
              "n_lattice_bonds": main.n_lattice_bonds,
              "pc_estimate": main.mean, "pc_error": main.mean_error,
              "pc_method": f"mean sample threshold at L = {main.size} (finite-size biased)",
              "p_c_reference": pc_ref, "p_c_reference_error": pc_ref_err,
              "by_size": rows}
    if args.sizes is not None:
        fss = rigidity.finite_size_scaling({L: e.thresholds for L, e in per_size.items()},
                                           boundary=args.boundary, seed=args.seed)
        record.update({
            "sizes": [int(L) for L in fss.sizes],
            "thresholds_by_size": {str(L): e.thresholds.tolist() for L, e in per_size.items()},
            "pc_estimate": fss.p_c, "pc_error": fss.p_c_error,
            "pc_method": "finite-size scaling: mean threshold = p_c + A L^(-1/nu), "
                         "width = B L^(-1/nu); bootstrap errors",
            "fss": {"p_c": fss.p_c, "p_c_error": fss.p_c_error, "nu": fss.nu,
                    "nu_error": fss.nu_error, "inv_nu": fss.inv_nu,
                    "inv_nu_error": fss.inv_nu_error, "amplitude": fss.amplitude,
                    "chi2_mean": fss.chi2_mean, "chi2_width": fss.chi2_width, "dof": fss.dof,
                    "trusted": fss.trusted, "p_c_without_smallest": fss.p_c_without_smallest,
                    "p_c_systematic": fss.p_c_systematic}})
    record["seconds"] = time.perf_counter() - t0
    if getattr(args, "plot", None):
        draw([record], args.plot)
    if args.json:
        emit_json(record)
        return 0
    print(f"{args.boundary} boundaries, {main.samples} samples per size, seed {args.seed} "
          f"(p_c reference {pc_ref} ± {pc_ref_err})")
    print("    L   mean p*     ±err     width    P_span(p_ref)  P_inf(p_ref)")
    for r in rows:
        print(f"{r['size']:5d}  {r['mean']:.5f}  {r['mean_error']:.5f}  {r['width']:.5f}"
              f"    {r['spanning_probability_at_reference']:.3f}        "
              f"{r['p_inf_bonds_at_reference']:.4f}")
    if args.sizes is not None:
        f = record["fss"]
        print(f"finite-size scaling: p_c = {f['p_c']:.5f} ± {f['p_c_error']:.5f} (statistical), "
              f"nu = {f['nu']:.3f} ± {f['nu_error']:.3f} (chi2 {f['chi2_mean']:.1f}/{f['dof']}, "
              f"{'trusted' if f['trusted'] else 'NOT trusted'})")
        print(f"  without the smallest size: p_c = {f['p_c_without_smallest']:.5f} "
              f"(shift {f['p_c_systematic']:.5f}, a gauge of corrections to scaling)")
    else:
        print(f"p_c estimate (mean threshold at L = {main.size}): "
              f"{record['pc_estimate']:.5f} ± {record['pc_error']:.5f}")
    print(f"{record['seconds']:.2f} s")
    return 0
