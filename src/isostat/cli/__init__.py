"""The ``isostat`` command line.

Each sub-command lives in its own module ``isostat.cli.<name>`` exposing
``register(subparsers)`` and a ``run(args) -> int`` set as the parser default.
``main`` hands the parsed arguments to :func:`isostat.cli._sweep.dispatch`,
which runs the command once, or over the grid of its comma-list options
(sweeps), or as CSV.  Those modules import only the standard library at module level, so that
``isostat --help`` answers without loading NumPy, numba or matplotlib.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shlex
import sys
import time

import isostat
from isostat import __version__, _progress
from isostat.cli import _common
from isostat.cli._common import (
    Parser,
    add_force_size_argument,
    add_output_arguments,
    run_context,
    warn,
)

__all__ = ["main", "console_main", "build_parser"]

#: Sub-commands in the order ``--help`` lists them.  A module that is not
#: present in this installation is skipped.
COMMANDS = (
    "network",
    "susceptibility",
    "crossover",
    "distribution",
    "ladder",
    "rigidity",
    "percolation",
    "packing",
    "instability",
    "analyze",
    "reproduce",
    "info",
)


class _Parser(Parser):
    """argparse with a one-line error: ``isostat CMD: error: ... (see isostat CMD --help)``,
    and defaults in every option's help (:class:`isostat.cli._common.Parser`)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} "
                     f"(see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="isostat",
        description="Isostatic granular contact networks: generation, exact and elastic "
                    "displacement response, susceptibility ensembles, structural rigidity "
                    "(after C. F. Moukarzel, 1998).",
    )
    parser.add_argument("--version", action="version", version=f"isostat {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of a failure (also ISOSTAT_DEBUG=1)")
    # Every sub-command's help shows the defaults (isostat.cli._common.HelpFormatter).
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"isostat.cli.{name}")
        except ModuleNotFoundError as exc:  # a command not shipped in this build
            if exc.name == f"isostat.cli.{name}":
                continue
            raise
        module.register(sub)
    for p in sub.choices.values():
        # --force-size wherever a size estimate is checked before the run (isostat.cli._sweep)
        if p.get_default("estimate") is not None and "--force-size" not in p._option_string_actions:
            add_force_size_argument(p)
        # --csv wherever there is --json (isostat.cli._sweep)
        if "--json" in p._option_string_actions and "--csv" not in p._option_string_actions:
            p.add_argument("--csv", action="store_true",
                           help="print CSV (one row per point, or per point and sub-row)")
        # --quiet, --progress and --log FILE everywhere (progress on stderr, the run log)
        add_output_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one sub-command; every failure is one line on stderr and a non-zero status.

    Exit status: 0 success, 1 a failure of the run or its environment (an
    unwritable file, a broken pipe, too little memory, an unconverged
    packing), 2 bad input, 130 interrupted.  ``--debug`` or ``ISOSTAT_DEBUG=1``
    re-raises instead, with the traceback.
    """
    # NumPy's bundled OpenBLAS starts a thread pool when it loads; nothing on the command
    # line's paths uses dense BLAS at a size where threads pay (parallelism is across
    # samples), and the pool costs about a tenth of a small job's wall time and would
    # oversubscribe the cores in ensemble workers (which inherit this).  A user's own
    # setting wins.  MKL (PARDISO) is left alone: its threads do pay on large solves.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    debug = args.debug or os.environ.get("ISOSTAT_DEBUG", "") not in ("", "0")
    name = f"isostat {args.command}"
    t0 = time.perf_counter()
    try:
        log = _open_log(args, sys.argv[1:] if argv is None else argv)
    except ValueError as exc:
        _error(f"{name}: error: {_one_line(exc)}")
        return 2
    quiet = bool(getattr(args, "quiet", False))
    display = not quiet and (bool(getattr(args, "progress", False)) or _isatty(sys.stderr))
    _progress.configure(display=display, log=log)
    _common.QUIET[0] = quiet
    status = None
    try:
        status = _run(args, name, debug)
        return status
    finally:
        _progress.break_line()
        _close_log(log, status, time.perf_counter() - t0)
        _progress.reset()
        _common.QUIET[0] = False


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


#: Exit statuses in words, for the run log.
_STATUS = {0: "success", 1: "failure", 2: "bad input", 130: "interrupted"}


def _open_log(args, argv) -> object:
    """``--log FILE``: open it for appending (refused before any work when unwritable) and
    write the run's header: command line, start time, provenance, seed."""
    path = getattr(args, "log", None)
    if path is None:
        return None
    isostat.io.check_output_file(path, "--log")
    try:
        log = open(path, "a", encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"--log {path}: {exc.strerror or exc}") from None
    prov = isostat.io.provenance()
    # importlib.metadata costs ~50 ms to import (as much again as the whole of `isostat
    # --help`): imported here, where a log is asked for, not at the top
    import importlib.metadata

    try:                         # its metadata, not the module: no numba start-up here
        numba_version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:     # pragma: no cover - a dependency
        numba_version = "absent"
    lines = [f"# isostat run log, started {prov['time_utc']}",
             f"command: isostat {shlex.join(str(a) for a in argv)}",
             f"cwd: {os.getcwd()}",
             f"isostat: {prov['isostat_version']} (git {prov['git_revision'] or 'unknown'})",
             f"python: {prov['python']}, numpy: {prov['numpy']}, numba: {numba_version}",
             f"machine: {prov['node']} ({prov['machine']}, {prov['cpus']} cpus), pid "
             f"{os.getpid()}"]
    if getattr(args, "seed", None) is not None:
        lines.append(f"seed: {args.seed}")
    log.write("\n".join(lines) + "\n")
    log.flush()
    return log


def _close_log(log, status, seconds: float) -> None:
    if log is None:
        return
    try:
        if status is None:
            word = "ended by an exception (its traceback on stderr)"
        else:
            word = f"{status} ({_STATUS.get(status, 'failure')})"
        log.write(f"status: {word}, elapsed {seconds:.3f} s, ended "
                  f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n\n")
        log.close()
    except (OSError, ValueError):
        pass


def _run(args, name: str, debug: bool) -> int:
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        # On stderr as before, and in the JSON "warnings" list (code: the category).
        warn(category.__name__, str(message))

    with warnings.catch_warnings(), run_context(args.command,
                                                 echo=not getattr(args, "quiet", False)):
        warnings.showwarning = show
        try:
            # One run, a sweep over comma lists, or CSV (isostat.cli._sweep).  Imported here,
            # after parsing: its records are dataclasses, whose import (inspect) would cost
            # `isostat --help` about 10 ms.
            from isostat.cli._sweep import dispatch

            status = int(dispatch(args) or 0)
            sys.stdout.flush()            # a full or closed stdout fails here, not at exit
            return status
        except BrokenPipeError:
            _silence_stdout()
            if debug:
                raise
            _error(f"{name}: output closed (broken pipe)")
            return 1
        except ValueError as exc:  # bad input: a clear message, no traceback
            if debug:
                raise
            _error(f"{name}: error: {_one_line(exc)}")
            return 2
        except KeyboardInterrupt:
            _error(f"{name}: interrupted")
            return 130
        except MemoryError:
            if debug:
                raise
            _error(f"{name}: error: out of memory; use a smaller size")
            return 1
        except OSError as exc:
            if exc.errno in (28, 32) or getattr(exc, "filename", None) is None:
                _silence_stdout_if_broken()
            if debug:
                raise
            _error(f"{name}: error: {_os_message(exc)}")
            return 1
        except Exception as exc:  # a bug: still one line, the traceback on request
            if debug:
                raise
            _error(f"{name}: internal error: {type(exc).__name__}: {_one_line(exc)} "
                   f"(run with --debug for the traceback)")
            return 1


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _os_message(exc: OSError) -> str:
    if exc.strerror and exc.filename:
        return f"{exc.filename}: {exc.strerror}"
    if exc.strerror:
        return f"{exc.strerror} (writing the output)" if exc.errno in (28, 32) else exc.strerror
    return _one_line(exc)


def _error(line: str) -> None:
    _progress.break_line()
    _progress.log_line(line)
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:  # stderr closed too: nothing left to tell
        pass


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's exit flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def _silence_stdout_if_broken() -> None:
    try:
        sys.stdout.flush()
    except OSError:
        _silence_stdout()


def console_main() -> None:
    """The ``isostat`` script: :func:`main`, then leave without the interpreter's teardown.

    By the time :func:`main` returns, everything a command writes is complete
    (outputs are atomic files, stdout is flushed) and its pools and clusters are
    shut down.  Tearing down numba's and LLVM's module state at interpreter exit
    cost about a fifth of a small job's wall time (``benchmarks/bench_startup.py``),
    so the script exits with :func:`os._exit`.  ``--debug`` tracebacks still
    propagate normally.
    """
    status = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):     # closed streams: main has already said so
        pass
    if "mpi4py" in sys.modules or "lammps" in sys.modules:
        # Under mpirun every rank must reach MPI_Finalize (run at interpreter exit);
        # a rank leaving with os._exit makes the launcher drop the job's output.
        sys.exit(status)
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    console_main()
