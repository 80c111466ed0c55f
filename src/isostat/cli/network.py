"""``isostat network``: generate one contact network; save it and draw it."""

from __future__ import annotations

import argparse

import isostat
from isostat import lattice, plot
from isostat._validate import check_memory
from isostat.cli._common import check_outputs, emit_json, int_at_least, nonnegative_int

#: Measured peak memory of ``isostat network`` per lattice site (bytes), and the extra of
#: drawing a site with matplotlib (an estimate: a patch per site, ~2 kB).
PEAK_BYTES_PER_SITE = 190
PNG_BYTES_PER_SITE = 2000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("network", help="generate a contact network; save .npz, draw .png",
                       description="Generate one W x H contact network with the top-down rule "
                                   "(model §3), optionally save it (.npz) and draw it (.png).")
    p.add_argument("--width", type=int_at_least(2), required=True, help="sites per row W (>= 2)")
    p.add_argument("--height", type=int_at_least(3), required=True, help="rows H in all (>= 3)")
    p.add_argument("--ov", type=float, default=0.0, help="density of overconstraints O_v")
    p.add_argument("--p-sym", type=float, default=0.5, help="probability of configuration S")
    p.add_argument("--weight-disorder", type=float, default=0.0,
                   help="per-site random weights w (1 + a (2u - 1)), a in [0, 1)")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--out", metavar="FILE.npz", help="save the network")
    p.add_argument("--png", metavar="FILE.png", help="draw the network")
    p.add_argument("--displacement", action="store_true",
                   help="colour sites by the displacement of the default perturbation "
                        "(exact engine; needs O_v = 0)")
    p.add_argument("--i0", type=nonnegative_int, default=None,
                   help="perturbed boundary column (default W // 2)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_outputs(files=[("--out", args.out), ("--png", args.png)])

    # Peak of this command (network, bond list, summary): measured ~184 bytes per site at
    # 1000^2 and 2000^2 sites; drawing adds more, so --png is refused earlier still.
    check_memory((PEAK_BYTES_PER_SITE + (PNG_BYTES_PER_SITE if args.png else 0))
                 * float(args.width) * float(args.height),
                 f"a {args.width} x {args.height} network with its bond list")
    i0 = args.width // 2 if args.i0 is None else args.i0
    pert = lattice.BoundaryShift(i0)
    pert.validate(args.width, args.height) if args.width >= 2 else None
    if args.displacement and args.ov > 0:
        raise ValueError("--displacement uses the exact engine and needs --ov 0")
    net = lattice.generate_network(args.width, args.height, ov=args.ov, p_sym=args.p_sym,
                                   weight_disorder=args.weight_disorder, seed=args.seed)
    field = None
    if args.displacement:
        field = lattice.displacements(net, pert)
    if args.out:
        lattice.save_network(args.out, net, seed=args.seed)
    if args.png:
        import io

        fig = plot.draw_network(net, field=field, cone_apex=(i0, 1) if field is not None else None)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
        isostat.io.atomic_write_bytes(args.png, buf.getvalue())
    counts = net.configuration_counts()
    record = {"width": net.width, "height": net.height, "ov": args.ov, "p_sym": args.p_sym,
              "seed": args.seed, "bonds": net.bond_arrays().n_bonds,
              "overconstrained_sites": net.n_overconstrained, **counts,
              "total_weight": net.total_weight(), "boundary_reaction": net.boundary_reaction(),
              "max_force": float(net.forces.max())}
    if field is not None:
        record["Dy"] = field.susceptibility_y
        record["D"] = field.susceptibility
    if args.out:
        record["out"] = args.out
    if args.png:
        record["png"] = args.png
    if args.json:
        emit_json(record)
    else:
        print(net.describe())
        for key in ("out", "png"):
            if key in record:
                print(f"  wrote {record[key]}")
    return 0
