"""Small helpers shared by the sub-command modules (standard library only)."""

from __future__ import annotations

import argparse
import json
import sys


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def int_at_least(minimum: int):
    """argparse type factory: an integer >= ``minimum`` (the message states that minimum)."""
    def parse(text: str) -> int:
        return _int_at_least(text, minimum)

    parse.__name__ = f"integer >= {minimum}"
    return parse


def positive_real(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def _int_at_least(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
    return value


def float_list(text: str) -> list[float]:
    """argparse type: comma-separated floats."""
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None


def int_list(text: str) -> list[int]:
    """argparse type: comma-separated integers."""
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated integers, got {text!r}") from None


def emit_json(record: dict) -> None:
    """Print one JSON object on stdout (NaN/inf written as null)."""
    print(json.dumps(_finite(record), sort_keys=False))


def _finite(obj):
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def eprint(*args) -> None:
    print(*args, file=sys.stderr)


def add_ensemble_arguments(p: argparse.ArgumentParser) -> None:
    """--workers, --scheduler, --dask, --resume, --block-size (see isostat.ensemble)."""
    g = p.add_argument_group("ensemble execution")
    g.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes (default: all cores, started only when the "
                        "estimated work is worth a pool; 1 = in this process)")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster (e.g. tcp://host:8786)")
    g.add_argument("--dask", action="store_true",
                   help="run on a Dask LocalCluster with --workers workers")
    g.add_argument("--scheduler-timeout", type=positive_real, default=10.0, metavar="SECONDS",
                   help="give up on --scheduler after this many seconds (default 10)")
    g.add_argument("--resume", metavar="DIR", type=_nonempty_path, default=None,
                   help="checkpoint directory, locked while a run uses it: finished blocks are "
                        "verified and skipped when the command is run again (also with more "
                        "--samples: only the new ones are computed)")
    g.add_argument("--force", action="store_true",
                   help="with --resume: discard the stored blocks and recompute everything")
    g.add_argument("--on-version-change", choices=("recompute", "refuse"), default="recompute",
                   help="with --resume: blocks written by another isostat version are "
                        "recomputed (default) or the run is refused")
    g.add_argument("--block-size", type=positive_int, default=None,
                   help="samples per block (unit of work and checkpoint)")


def _nonempty_path(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a directory path, got an empty string")
    return text


def ensemble_options(args: argparse.Namespace) -> dict:
    """Keyword arguments of isostat.ensemble.run_ensemble from the parsed options."""
    if args.scheduler or args.dask:
        executor = "dask"
    elif args.workers == 1:
        executor = "serial"
    else:
        executor = "auto"       # a pool only when the work is worth its start-up
    return {"executor": executor, "workers": args.workers, "scheduler": args.scheduler,
            "resume_dir": args.resume, "block_size": args.block_size, "force": args.force,
            "on_version_change": args.on_version_change,
            "scheduler_timeout": args.scheduler_timeout,
            "progress": not (getattr(args, "quiet", False) or getattr(args, "json", False))}


def check_outputs(*, files=(), dirs=()) -> None:
    """Refuse unusable output paths before any work starts (``ValueError`` naming the option).

    ``files``/``dirs``: ``(option, path)`` pairs; ``None`` paths are skipped.
    """
    from isostat.io import check_output_dir, check_output_file

    for option, path in files:
        if path is not None:
            check_output_file(path, option)
    for option, path in dirs:
        if path is not None:
            check_output_dir(path, option)


def check_memory(needed_bytes: float, what: str) -> None:
    """Refuse a run whose memory estimate exceeds the available memory, before allocating."""
    from isostat._validate import check_memory as _check

    _check(needed_bytes, what)
