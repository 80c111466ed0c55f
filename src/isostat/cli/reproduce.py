"""``isostat reproduce``: regenerate the paper's figures and the comparison report."""

from __future__ import annotations

import argparse

from isostat.cli._common import positive_int


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="regenerate the paper's results and a report",
                       description="Compute, plot and compare with the paper every figure (or "
                                   "the numbered subset), writing one directory per figure plus "
                                   "report.md and a self-contained report.html.")
    p.add_argument("figures", nargs="*", type=int, help="figure numbers (default: all)")
    p.add_argument("--preset", choices=("quick", "paper", "large"), default="quick",
                   help="quick: minutes on a laptop; paper: the paper's sizes (hours, "
                        "resumable); large: beyond the paper")
    p.add_argument("--out", default="reproduce-out", help="output directory")
    p.add_argument("--list", action="store_true", help="list the figures and exit")
    p.add_argument("--force", action="store_true",
                   help="recompute existing data, checkpointed ensemble blocks included")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes shared by every figure's ensembles (default: "
                        "all cores, started only when the work is worth a pool; 1 = in this "
                        "process)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from isostat.reproduce import list_figures, run_reproduce

    if args.list:
        for number, name, title in list_figures():
            print(f"{number:3d}  {name:18s} {title}")
        return 0

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    from isostat.io import check_output_dir

    check_output_dir(args.out, "--out")
    reports = run_reproduce(args.out, figures=args.figures, preset=args.preset, force=args.force,
                            log=log, workers=args.workers)
    for rep in reports:
        verdicts = ", ".join(r.agreement.split(":")[0].split(" (")[0] for r in rep.rows)
        print(f"figure {rep.number:2d} {rep.title}: {verdicts}")
    print(f"report: {args.out}/report.md, {args.out}/report.html")
    return 0
