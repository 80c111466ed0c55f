"""``isostat reproduce``: regenerate the paper's figures and the comparison report."""

from __future__ import annotations

import argparse
import os
import re

import isostat
from isostat import figures
from isostat._progress import Progress
from isostat._validate import ResourceEstimate
from isostat.cli._common import (
    check_size,
    concurrent_samples,
    positive_int,
    positive_real,
    progress_wanted,
    say,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="regenerate the paper's results and a report",
                       description="Compute, plot and compare with the paper every figure (or "
                                   "the numbered subset, keeping the others already in --out), "
                                   "writing one directory per figure plus report.md, "
                                   "report.html and report.json. A killed run resumes every "
                                   "figure's ensembles when run again. Before any work the run's "
                                   "size is estimated: refused (exit 2) only when its memory "
                                   "will not fit (unless --force-size), announced when it "
                                   "takes more than a minute; never refused for its time "
                                   "(a reproduce run is resumable and expected to be long).")
    p.add_argument("figures", nargs="*", type=int, help="figure numbers (default: all)")
    p.add_argument("--preset", choices=("quick", "paper", "large"), default="quick",
                   help="quick: minutes on a laptop; paper: the paper's sizes (hours, "
                        "resumable); large: beyond the paper")
    p.add_argument("--out", default="reproduce-out", help="output directory")
    p.add_argument("--list", action="store_true", help="list the figures and exit")
    p.add_argument("--force", action="store_true",
                   help="recompute existing data, checkpointed ensemble blocks included")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes shared by every figure's ensembles (default: all "
                        "cores, a local pool started only when the work is worth it; 1 = in "
                        "this process); with --dask the LocalCluster's workers")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--dask", action="store_true",
                       help="run every figure's ensembles on one private Dask LocalCluster "
                            "(started once; TLS with a temporary certificate, on 127.0.0.1; no "
                            "dashboard unless --dashboard)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run every figure's ensembles on a running Dask cluster (e.g. "
                            "tcp://host:8786; connected once)")
    p.add_argument("--scheduler-timeout", type=positive_real, default=10.0, metavar="SECONDS",
                   help="give up on --scheduler after this many seconds (default 10)")
    p.add_argument("--dashboard", action="store_true",
                   help="with --dask: serve the cluster's dashboard on http://127.0.0.1:8787 "
                        "(unauthenticated: readable by every local user)")
    p.add_argument("--force-size", action="store_true",
                   help="run even when the estimate before the run says it needs more memory "
                        "than is available (default: refuse, exit status 2; the time is only "
                        "announced, never refused)")
    p.set_defaults(func=run)


#: The runner's per-figure messages: ``[k/n] figure N (name): computing (quick)...``.
_FIGURE_LINE = re.compile(r"\[(\d+)/(\d+)\] figure (\d+) \(([^)]*)\): (.*)")


def run(args: argparse.Namespace) -> int:
    if args.list:
        for number, name, title in figures.list_figures():
            print(f"{number:3d}  {name:18s} {title}")
        return 0

    isostat.io.check_output_dir(args.out, "--out")
    if not args.dask and args.scheduler is None and (args.workers or os.cpu_count() or 1) > 1:
        # the local pool's fork server imports NumPy and numba while the figures' modules
        # are imported and estimated here (isostat.ensemble.executors.WORKER_START_METHOD)
        from isostat.ensemble.executors import start_fork_server

        start_fork_server()
    each = check_reproduce_size(args)
    # One progress line over the figures (the elapsed time of the one in hand moves, the
    # ETA from the measured rate, each figure weighted by its estimated seconds).
    weights = [max(e.seconds, 1e-3) for e in each.values()]
    with Progress(len(each), "figures", label="reproduce", weights=weights, ticker=True,
                  enabled=progress_wanted()) as bar:

        def log(msg: str) -> None:
            say(msg)
            m = _FIGURE_LINE.match(msg)
            if m is None:
                return
            if m.group(5).startswith("done"):
                bar.note = ""
                bar.update()
            else:
                bar.note = f"figure {m.group(3)} ({m.group(4)}): {m.group(5).rstrip('.')}"
                bar.update(0)

        reports = figures.run_reproduce(args.out, figures=args.figures, preset=args.preset,
                                        force=args.force, log=log, workers=args.workers,
                                        dask=args.dask, scheduler=args.scheduler,
                                        scheduler_timeout=args.scheduler_timeout,
                                        dashboard=args.dashboard)
    for rep in reports:
        print(f"figure {rep.number:2d} {rep.title}: {', '.join(_verdicts(rep))}")
    print(f"report: {args.out}/report.md, {args.out}/report.html, {args.out}/report.json")
    return 0


def check_reproduce_size(args: argparse.Namespace) -> None:
    """The size policy of ``reproduce``, before any work: refuse (``ValueError``, exit 2) a
    run whose estimated memory (one sample of the largest ensemble per worker) exceeds the
    available memory unless ``--force-size``; announce
    one estimated past a minute (warning ``long_run``).  Unlike the other commands, never
    refused on time: a reproduce run is resumable and expected to be long.  Returns each
    chosen figure's estimate (``{number: ResourceEstimate}``)."""
    est, each = figures.runner.estimated_resources(args.preset, args.figures or None,
                                                   per_figure=True)
    chosen = " ".join(str(n) for n in args.figures) if args.figures else "all figures"
    # every worker may hold one sample of the largest ensemble at once
    est = ResourceEstimate(est.bytes * concurrent_samples(args), est.seconds)
    check_size(est, f"reproduce --preset {args.preset} ({chosen}, one core)",
               "--preset or fewer figure numbers", args, refuse_time=False)
    return each


def _verdicts(rep) -> list[str]:
    return [c.verdict for c in rep.claims]
