"""``isostat rigidity``: pebble-game rigidity analysis of a network or a GraphML file."""

from __future__ import annotations

import argparse

from isostat import elastic, lattice, rigidity
from isostat._validate import check_probability
from isostat.cli._common import check_outputs, emit_json, int_at_least, nonnegative_int


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rigidity", help="redundant bonds, floppy modes, rigid clusters (pebble game)",
        description="Generic rigidity of a generated contact network (--width --height --ov "
                    "--seed) or of a bar-joint graph read from GraphML (--graph), by the (2,3) "
                    "pebble game.  Fixed joints (the network's rows 0-1, or GraphML nodes with "
                    "fixed=true) form one rigid body pinned in place; counts are with respect "
                    "to it.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--graph", metavar="FILE.graphml",
                     help="read a framework (node attributes x, y, fixed) instead of generating")
    p.add_argument("--width", type=int_at_least(2), default=None, help="sites per row W (>= 2)")
    p.add_argument("--height", type=int_at_least(3), default=None, help="rows H in all (>= 3)")
    p.add_argument("--ov", type=float, default=0.0, help="density of overconstraints O_v in [0, 1]")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--order", choices=("auto", "index", "reverse"), default="auto",
                   help="bond insertion order of the pebble game: it decides which bonds are "
                        "flagged redundant, not the counts or clusters.  'index': as listed "
                        "(a network's bonds bottom-up: the third bond of each overconstrained "
                        "site is the redundant one); 'reverse': top-down, much faster on large "
                        "networks; 'auto' (default): reverse for a generated network unless "
                        "--regions, else index")
    p.add_argument("--regions", action="store_true",
                   help="also compute the overconstrained regions (sizes, whether each reaches "
                        "the boundary, their union)")
    p.add_argument("--out", metavar="FILE.graphml",
                   help="write the framework with per-bond 'redundant' and 'cluster' attributes")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    check_outputs(files=[("--out", args.out)])
    record: dict = {}
    if args.graph:
        if args.width is not None or args.height is not None:
            raise ValueError("give either --graph or --width/--height, not both")
        framework = rigidity.read_graphml(args.graph)
        record["source"] = args.graph
    else:
        if args.width is None or args.height is None:
            raise ValueError("--width and --height are required unless --graph is given")

        ov = check_probability("ov", args.ov)
        net = lattice.generate_network(args.width, args.height, ov=ov, seed=args.seed)
        framework = net.framework()
        record.update(width=net.width, height=net.height, ov=ov, seed=args.seed,
                      overconstrained_sites=net.n_overconstrained)
    order = args.order
    if order == "auto":
        order = "reverse" if (not args.graph and not args.regions) else "index"
    record["order"] = order
    _warm_up()
    t0 = time.perf_counter()
    res = rigidity.analyze_rigidity(framework, order=order)
    seconds = time.perf_counter() - t0
    sizes = res.cluster_sizes()
    record.update(
        n_sites=res.n_joints, n_fixed=res.n_fixed, n_bonds=res.n_bonds,
        redundant_bonds=res.n_redundant, floppy_modes=res.floppy_modes,
        isostatic=bool(res.isostatic), rigid=bool(res.rigid), rigid_clusters=res.n_clusters,
        largest_cluster_bonds=int(sizes.max()) if sizes.size else 0,
        boundary_cluster_bonds=int(sizes[res.boundary_cluster]) if res.boundary_cluster >= 0 else 0,
        maxwell_excess=res.maxwell.excess, maxwell_verdict=res.maxwell.verdict,
        seconds=seconds)
    if args.regions:
        t1 = time.perf_counter()
        regs = res.overconstrained_regions()
        union = res.overconstrained_bonds()
        record.update(
            regions_reaching_boundary=int(regs.reaches_boundary.sum()),
            mean_region_bonds=float(regs.sizes().mean()) if len(regs) else 0.0,
            overconstrained_bonds=int(union.sum()),
            region_seconds=time.perf_counter() - t1)
    if args.out:
        rigidity.write_graphml(framework, args.out, res)
        record["out"] = args.out
    if args.json:
        emit_json(record)
    else:
        print(f"{res.n_joints} joints ({res.n_fixed} fixed), {res.n_bonds} bonds: "
              f"{res.n_redundant} redundant, {res.floppy_modes} floppy modes, "
              f"{res.n_clusters} rigid clusters -> "
              f"{'isostatic' if res.isostatic else ('rigid' if res.rigid else 'flexible')} "
              f"(Maxwell count: {res.maxwell.verdict}, excess {res.maxwell.excess}); "
              f"{seconds:.3f} s")
        if args.regions:
            print(f"  overconstrained regions: {len(regs)}, reaching the boundary: "
                  f"{int(regs.reaches_boundary.sum())}, bonds in their union: {int(union.sum())}")
        if args.out:
            print(f"  wrote {args.out}")
    return 0


def _warm_up() -> None:
    """Load the compiled kernels on a triangle, so ``seconds`` times the analysis only."""
    import numpy as np

    rigidity.analyze_rigidity(elastic.Framework(np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]),
                               np.array([[0, 1], [1, 2], [2, 0]]), fixed=np.array([1, 1, 0], bool)))
