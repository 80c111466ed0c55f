"""The ``isostat`` command line.

Each sub-command lives in its own module ``isostat.cli.<name>`` exposing
``register(subparsers)`` and a ``run(args) -> int`` set as the parser default.
Those modules import only the standard library at module level, so that
``isostat --help`` answers without loading NumPy, numba or matplotlib.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "build_parser"]

#: Sub-commands in the order ``--help`` lists them.  A module that is not
#: present in this installation is skipped.
COMMANDS = (
    "network",
    "susceptibility",
    "distribution",
    "ladder",
    "rigidity",
    "percolation",
    "packing",
    "instability",
    "reproduce",
)


def build_parser() -> argparse.ArgumentParser:
    from isostat import __version__

    parser = argparse.ArgumentParser(
        prog="isostat",
        description="Isostatic granular contact networks: generation, exact and elastic "
                    "displacement response, susceptibility ensembles, structural rigidity "
                    "(after C. F. Moukarzel, 1998).",
    )
    parser.add_argument("--version", action="version", version=f"isostat {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"isostat.cli.{name}")
        except ModuleNotFoundError as exc:  # a command not shipped in this build
            if exc.name == f"isostat.cli.{name}":
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:  # bad input: a clear message, no traceback
        print(f"isostat {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"isostat {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
