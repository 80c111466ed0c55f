"""``isostat percolation``: rigidity percolation of the bond-diluted triangular lattice."""

from __future__ import annotations

import argparse

from isostat.cli._common import (emit_json, float_list, int_at_least, nonnegative_int,
                                 positive_int)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "percolation", help="spanning rigid cluster of the bond-diluted triangular lattice",
        description="Generic rigidity percolation on an L x L bond-diluted triangular lattice "
                    "with OPEN boundaries: per p, the probability that a rigid cluster spans "
                    "bottom to top and the mean fraction of present bonds in it (0 when none "
                    "spans).  Published threshold: p_c = 0.6602 (Jacobs & Thorpe 1995).")
    p.add_argument("--size", type=int_at_least(2), required=True, help="lattice size L (>= 2)")
    p.add_argument("--p", type=float_list, required=True, metavar="P[,P2,...]",
                   help="bond occupation probabilities in [0, 1]")
    p.add_argument("--samples", type=positive_int, default=10, help="lattices per p")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from isostat.percolation import PC_REFERENCE, spanning_probability

    if not args.p:
        raise ValueError("--p needs at least one probability")
    t0 = time.perf_counter()
    est = spanning_probability(args.size, args.p, args.samples, args.seed)
    seconds = time.perf_counter() - t0
    rows = [{"p": float(p), "spanning_probability": float(P), "spanning_probability_error": float(pe),
             "mean_fraction": float(f), "mean_fraction_error": float(fe)}
            for p, P, pe, f, fe in zip(est.p, est.probability, est.probability_error,
                                       est.mean_fraction, est.mean_fraction_error)]
    record = {"size": est.size, "samples": est.samples, "seed": est.seed,
              "boundary": est.boundary, "spanning": "bottom-to-top rigid cluster",
              "fraction_of": "present bonds", "p_c_reference": PC_REFERENCE,
              "results": rows, "seconds": seconds}
    if args.json:
        emit_json(record)
    else:
        print(f"L = {est.size}, {est.samples} samples, {est.boundary} boundaries "
              f"(p_c reference {PC_REFERENCE})")
        print("     p   P_span  +-err   fraction")
        for r in rows:
            print(f"{r['p']:6.4f}  {r['spanning_probability']:6.3f}  {r['spanning_probability_error']:5.3f}"
                  f"   {r['mean_fraction']:.4f}")
    return 0
