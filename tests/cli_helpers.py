"""Running the command line in-process for tests: exit code, stdout and stderr."""

import contextlib
import io

from isostat.cli import main


def run_cli(argv) -> tuple[int, str, str]:
    """``(exit code, stdout, stderr)`` of ``isostat ARGV`` run in this process
    (argparse's ``SystemExit`` becomes its code)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()
