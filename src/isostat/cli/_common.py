"""Small helpers shared by the sub-command modules (standard library only)."""

from __future__ import annotations

import argparse
import copy
import json
import os
import re
import sys

import isostat
from isostat import _progress, ensemble
from isostat._validate import available_memory
from isostat._validate import check_memory as _check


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


def nonnegative_real(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = finite_real(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def finite_real(text: str) -> float:
    """argparse type: any finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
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


def add_ensemble_arguments(p: argparse.ArgumentParser) -> None:
    """--workers, --scheduler, --dask, --resume, --block-size (see isostat.ensemble.engine)."""
    g = p.add_argument_group("ensemble execution")
    g.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes (default: all cores, started only when the "
                        "estimated work is worth a pool; 1 = in this process)")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster (e.g. tcp://host:8786; default: local)")
    g.add_argument("--dask", action="store_true",
                   help="run on a private Dask LocalCluster with --workers workers (TLS with "
                        "a temporary certificate, on 127.0.0.1; no dashboard unless --dashboard)")
    g.add_argument("--dashboard", action="store_true",
                   help="with --dask: serve the cluster's dashboard on http://127.0.0.1:8787 "
                        "(unauthenticated: readable by every local user)")
    g.add_argument("--scheduler-timeout", type=positive_real, default=10.0, metavar="SECONDS",
                   help="give up on --scheduler after this many seconds (default 10)")
    g.add_argument("--resume", metavar="DIR", type=_nonempty_path, default=None,
                   help="checkpoint directory, locked while a run uses it: finished blocks are "
                        "verified and skipped when the command is run again (also with more "
                        "--samples: only the new ones are computed); a sweep keeps one "
                        "sub-directory per point (default: no checkpoints)")
    g.add_argument("--force", action="store_true",
                   help="with --resume: discard the stored blocks and recompute everything")
    g.add_argument("--on-version-change", choices=("recompute", "refuse"), default="recompute",
                   help="with --resume: blocks written by another isostat version are "
                        "recomputed (default) or the run is refused")
    g.add_argument("--block-size", type=positive_int, default=None,
                   help="samples per block, the unit of work and checkpoint (default: "
                        "ceil(samples / 64), at most 32)")


def _nonempty_path(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a directory path, got an empty string")
    return text


def ensemble_options(args: argparse.Namespace) -> ensemble.EnsembleOptions:
    """The :class:`isostat.ensemble.EnsembleOptions` of the parsed options.

    ``--resume`` is not among them: callers pass ``resume_dir=args.resume``.
    """
    if args.scheduler or args.dask:
        executor = "dask"
    elif args.workers == 1:
        executor = "serial"
    else:
        executor = "auto"       # a pool only when the work is worth its start-up
    return ensemble.EnsembleOptions(
        executor=executor, workers=args.workers, scheduler=args.scheduler,
        block_size=args.block_size, force=args.force,
        on_version_change=args.on_version_change, scheduler_timeout=args.scheduler_timeout,
        dashboard=getattr(args, "dashboard", False), progress=progress_wanted())


def concurrent_samples(args: argparse.Namespace) -> int:
    """Samples an ensemble command may hold in memory at once: one per worker (``--workers``;
    by default the pool's, one per core; 1 with ``--workers 1``).  A size estimate multiplies
    one sample's memory by it."""
    workers = getattr(args, "workers", None)
    if workers is None:
        workers = os.cpu_count() or 1
    return max(1, int(workers))


def progress_wanted() -> bool:
    """Whether long work should report progress: on stderr (a terminal, or ``--progress``;
    never with ``--quiet``) or into the ``--log`` file (:func:`isostat._progress.configure`,
    set by :func:`isostat.cli.main`).  Progress never goes to stdout, so ``--json`` and
    ``--csv`` do not turn it off."""
    return _progress.wanted()


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """``--quiet``, ``--progress`` and ``--log FILE``: every sub-command has them
    (:func:`isostat.cli.build_parser`)."""
    g = p.add_argument_group("progress and run log")
    shown = g.add_mutually_exclusive_group()
    shown.add_argument("--quiet", action="store_true",
                       help="nothing on stderr but errors: no progress, notes or warnings "
                            "(warnings stay in the JSON 'warnings' and in --log)")
    shown.add_argument("--progress", action="store_true",
                       help="show progress on stderr even when it is not a terminal (a line "
                            "every 10 s; default: only on a terminal, redrawn in place)")
    g.add_argument("--log", metavar="FILE", default=None, type=_nonempty_path,
                   help="append to FILE the command line, provenance (versions, git commit, "
                        "seed, start time), every progress line, the warnings and the final "
                        "status and elapsed time, as LAMMPS writes log.lammps")


#: Suffixes --plot FILE understands (the format is the suffix's).
PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def add_plot_argument(p: argparse.ArgumentParser, what: str) -> None:
    """``--plot FILE``: draw the command's result (``what``) as PNG, PDF or SVG."""
    p.add_argument("--plot", metavar="FILE", default=None,
                   help=f"draw {what} to FILE, PNG, PDF or SVG by its suffix (matplotlib)")


def check_plot_path(path) -> None:
    """Refuse an unknown --plot suffix or an unwritable path before any work (``ValueError``)."""
    if path is None:
        return
    text = str(path)
    suffix = text[text.rfind("."):].lower() if "." in text.rsplit("/", 1)[-1] else ""
    if suffix not in PLOT_SUFFIXES:
        raise ValueError(f"--plot {text}: the suffix must be .png, .pdf or .svg (the format "
                         f"is the suffix's), got {suffix or 'none'}")
    check_outputs(files=[("--plot", text)])


def check_outputs(*, files=(), dirs=()) -> None:
    """Refuse unusable output paths before any work starts (``ValueError`` naming the option).

    ``files``/``dirs``: ``(option, path)`` pairs; ``None`` paths are skipped.
    """
    for option, path in files:
        if path is not None:
            isostat.io.check_output_file(path, option)
    for option, path in dirs:
        if path is not None:
            isostat.io.check_output_dir(path, option)


def check_memory(needed_bytes: float, what: str) -> None:
    """Refuse a run whose memory estimate exceeds the available memory, before allocating."""
    _check(needed_bytes, what)


# ---------------------------------------------------------------------------
# Size policy: estimates before work (memory always, time when long), refusal, --force-size.

#: A run estimated to take longer than this (seconds) is refused unless --force-size.
SIZE_TIME_LIMIT_S = 3600.0
#: A run estimated to take longer than this (seconds) is announced before it starts.
SIZE_NOTICE_S = 60.0


def add_force_size_argument(p: argparse.ArgumentParser) -> None:
    """``--force-size``: run even when the size estimate says it will not fit or is too long."""
    p.add_argument("--force-size", action="store_true",
                   help=f"run even when the estimate before the run says it needs more memory "
                        f"than is available or more than {SIZE_TIME_LIMIT_S / 3600:g} h "
                        f"(default: refuse, exit status 2)")


def describe_resources(estimate) -> str:
    """``about 1.2 GiB of memory and 3.4 h`` for an :class:`isostat._validate.ResourceEstimate`."""
    return f"about {_bytes_text(estimate.bytes)} of memory and {_seconds_text(estimate.seconds)}"


def _bytes_text(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def _seconds_text(s: float) -> str:
    if s >= 86400 * 365:
        return f"{s / (86400 * 365):.3g} years"
    for unit, scale in (("days", 86400), ("h", 3600), ("min", 60)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s:.2g} s"


def check_size(estimate, what: str, parameter: str, args: argparse.Namespace, *,
               refuse_time: bool = True) -> None:
    """The size policy, before any work: refuse (``ValueError``, exit 2) a run whose
    estimated memory exceeds the available memory or (with ``refuse_time``) whose estimated
    time exceeds :data:`SIZE_TIME_LIMIT_S`, unless ``--force-size``; announce one longer than
    :data:`SIZE_NOTICE_S` (on stderr, or only in the JSON ``warnings`` with --json/--quiet).

    ``what``: the run (``"packing --grains 10000000"``); ``parameter``: the option(s) that
    set the size, named in the refusal.
    """
    text = f"{what} needs {describe_resources(estimate)} (estimated before the run)"
    force = bool(getattr(args, "force_size", False))
    if not force:
        limit = available_memory()
        if estimate.bytes > limit:
            raise ValueError(f"{text}: more memory than the {_bytes_text(limit)} available; "
                             f"use a smaller {parameter}, or --force-size to run it anyway")
        if refuse_time and estimate.seconds > SIZE_TIME_LIMIT_S:
            raise ValueError(f"{text}: longer than the {_seconds_text(SIZE_TIME_LIMIT_S)} limit; "
                             f"use a smaller {parameter}, or --force-size to run it anyway")
    if estimate.seconds > SIZE_NOTICE_S:
        ctx = current_context()
        quiet = bool(getattr(args, "quiet", False) or getattr(args, "json", False))
        echo, ctx.echo = ctx.echo, ctx.echo and not quiet
        try:
            warn("long_run", text)
        finally:
            ctx.echo = echo


# ---------------------------------------------------------------------------
# Self-describing help: every option shows its default.


#: A help text that already states its default: "(default: X)", "(default X",
#: "'auto' (default)", "(>= 2, default 200)", "; default 0.1" — not "the default perturbation".
STATES_DEFAULT = re.compile(r"\(default\b|[,;]\s*default\b|\bdefault\s*[:=)]")


class HelpFormatter(argparse.HelpFormatter):
    """Help formatter that appends ``(default: X)`` to every option that does not state it.

    Installed once in :func:`isostat.cli.build_parser` (through :class:`Parser`),
    so every present and future sub-command gets it.  A help text that already
    states its default (:data:`STATES_DEFAULT`, e.g. ``"... (default: all
    cores)"``) is left as written; an option without help gets one.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (not action.option_strings or action.required or action.default is argparse.SUPPRESS
                or STATES_DEFAULT.search(text)):
            return text
        return f"{text} (default: {describe_default(action)})".lstrip()

    def _format_action(self, action: argparse.Action) -> str:
        if (action.option_strings and not (action.help and action.help.strip())
                and action.default is not argparse.SUPPRESS and not action.required):
            action = copy.copy(action)      # argparse skips the help of an option without one
            action.help = f"(default: {describe_default(action)})"
        return super()._format_action(action)


def describe_default(action: argparse.Action) -> str:
    """Readable default of an argparse action ("off" for flags, "not set" for None)."""
    default = action.default
    if isinstance(action, argparse._StoreTrueAction) and default is False:
        return "off"
    if default is None:
        return "not set"
    if isinstance(default, (list, tuple)):
        return ",".join(str(v) for v in default)
    return str(default).replace("%", "%%")


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose help lists defaults (:class:`HelpFormatter`) unless told otherwise."""

    def __init__(self, *args, formatter_class=HelpFormatter, **kwargs):
        super().__init__(*args, formatter_class=formatter_class, **kwargs)


# ---------------------------------------------------------------------------
# Sweepable parameters: comma lists expanded into a grid by isostat.cli._sweep.


class SweepValues(list):
    """The values of one sweepable option (a comma list); a single value is a plain run."""


def sweep_of(convert, what: str = "number"):
    """argparse type: ``convert`` applied to each item of a comma list -> :class:`SweepValues`.

    A command declares a parameter sweepable by giving it this type; ``main``
    turns a one-item list back into the scalar, so the command's code only ever
    sees scalars, and runs a grid when any list has several values.
    """

    def parse(text: str) -> SweepValues:
        items = [t.strip() for t in str(text).split(",") if t.strip()]
        if not items:
            raise argparse.ArgumentTypeError(f"needs at least one {what}, got {text!r}")
        out = SweepValues()
        for item in items:
            try:
                out.append(convert(item))
            except (ValueError, argparse.ArgumentTypeError) as exc:
                raise argparse.ArgumentTypeError(f"{exc} (in the list {text!r})") from None
        return out

    parse.__name__ = f"list of {getattr(convert, '__name__', what)}"
    return parse


# ---------------------------------------------------------------------------
# The JSON contract: one envelope (schema_version, command, warnings, null_reasons).

#: Version of the JSON contract (docs/cli-json.md); equal to isostat.cli.schemas.SCHEMA_VERSION
#: (a test checks), not imported from there so that ``--help`` does not build the schemas.
SCHEMA_VERSION = "1.2"


class RunContext:
    """Warnings and explanations of nulls collected while one command runs."""

    def __init__(self, command: str | None = None):
        self.command = command
        self.warnings: list[dict] = []
        self.null_reasons: dict[str, str] = {}
        self.echo = True            # print warnings on stderr as they are raised
        self.log = True             # and write them in the --log file (even when not echoed)


_CONTEXT: list[RunContext] = [RunContext()]


def current_context() -> RunContext:
    return _CONTEXT[-1]


class run_context:
    """``with run_context(command) as ctx:`` — a fresh warnings/null-reasons collector."""

    def __init__(self, command: str | None, *, echo: bool = True, log: bool = True):
        self.ctx = RunContext(command)
        self.ctx.echo = echo
        self.ctx.log = log

    def __enter__(self) -> RunContext:
        _CONTEXT.append(self.ctx)
        return self.ctx

    def __exit__(self, *exc) -> None:
        _CONTEXT.remove(self.ctx)


def log10_mean_error(log10_values, *, seed: int, samples: int, symbol: str):
    """The error of log10 <D> in decades for a record (``symbol``: ``"D_y"`` or ``"D_z"``).

    Not the delta method (sem / (<D> ln 10)): a few samples set <D>, and that error was 0.64
    of the seed-to-seed scatter at 70 x 500 (issue 25); the m-out-of-n bootstrap extrapolation
    of :func:`isostat.stats.log10_mean_error`.  Warns ``few_effective_samples`` when <D>
    rests on fewer than 10 effective samples.  Returns the
    :class:`isostat.stats.Log10MeanError`.
    """
    import math

    lme = isostat.stats.log10_mean_error(log10_values, seed=seed)
    if math.isfinite(lme.effective_samples) and 2 <= samples and lme.effective_samples < 10:
        warn("few_effective_samples",
             f"<{symbol}> rests on about {lme.effective_samples:.1f} samples ((sum {symbol})^2 "
             f"/ sum {symbol}^2): log10 <{symbol}> and its error are themselves uncertain; more "
             f"samples help")
    return lme


def warn(code: str, message: str) -> None:
    """A warning that matters: on stderr now, and in the JSON ``warnings`` list.

    ``code`` is a stable identifier (``"cone_wraps"``, ``"too_few_samples"``,
    ``"fit_window_not_reached"``, ...) that scripts can test for.
    """
    ctx = current_context()
    entry = {"code": code, "message": message}
    if entry in ctx.warnings:
        return
    ctx.warnings.append(entry)
    if ctx.echo or ctx.log:
        say(f"isostat {ctx.command or ''}: warning: {message}".replace("  ", " "),
            echo=ctx.echo)


def say(line: str, *, echo: bool = True) -> None:
    """A note or warning line: into the ``--log`` file, and on stderr unless ``--quiet``
    (``echo`` False: the log only).  A progress line drawn in place is ended first."""
    _progress.log_line(line)
    if echo and not QUIET[0]:
        _progress.break_line()
        print(line, file=sys.stderr)


#: ``[True]`` while a ``--quiet`` command runs (set by :func:`isostat.cli.main`).
QUIET = [False]


def null_reason(path: str, reason: str) -> None:
    """Say why the JSON field at ``path`` (a JSON pointer, e.g. ``/heights/0/theta``) is null."""
    current_context().null_reasons[path] = reason


def envelope(record: dict, command: str | None = None) -> dict:
    """``record`` inside the JSON contract: ``schema_version``, ``command``, ``warnings``,
    ``null_reasons`` (NaN and infinities written as null, each null explained)."""
    ctx = current_context()
    command = command or ctx.command
    body = {k: v for k, v in record.items()
            if k not in ("schema_version", "command", "warnings", "null_reasons")}
    reasons: dict[str, str] = {}
    clean = _finite_with_reasons(body, "", ctx.null_reasons, reasons)
    out = {"schema_version": SCHEMA_VERSION, "command": command, **clean,
           "warnings": list(record.get("warnings", [])) + ctx.warnings,
           "null_reasons": {**record.get("null_reasons", {}), **reasons}}
    return out


def emit_json(record: dict, command: str | None = None) -> None:
    """Print one JSON object on stdout, in the envelope of :func:`envelope`."""
    print(json.dumps(envelope(record, command), sort_keys=False))


def _generic_reason(value) -> str:
    if value is None:
        return "not applicable to this run"
    if value != value:
        return "undefined (NaN): not computable from these samples"
    if value > 0:
        return "infinite"
    return "-inf: the log10 of an exact zero"


def _finite_with_reasons(obj, path: str, given: dict, out: dict):
    if isinstance(obj, float) and (obj != obj or obj in (float("inf"), float("-inf"))):
        out[path] = given.get(path, _generic_reason(obj))
        return None
    if obj is None:
        out[path] = given.get(path, _generic_reason(None))
        return None
    if isinstance(obj, dict):
        return {k: _finite_with_reasons(v, f"{path}/{k}", given, out) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_with_reasons(v, f"{path}/{i}", given, out) for i, v in enumerate(obj)]
    return obj
