"""Directives of the isostat documentation that generate content at build time.

Nothing here writes into the source tree: the content is made in memory, while the
page that holds the directive is read, so a new module or a new sub-command appears
without a generated page, and the build leaves ``git status`` as it found it.

``.. isostat-modules:: PACKAGE``
    One section per public module of ``PACKAGE`` (``pkgutil.walk_packages``, skipping
    ``_private`` modules), each an ``automodule`` of its docstrings.

``.. isostat-cli-help::`` (``:command: NAME`` for one sub-command)
    The ``--help`` text, from ``isostat.cli.build_parser()``.

``.. isostat-cli-example::`` with a ``$ isostat ...`` command line as its content
    **Runs** the command in this process (``isostat.cli.main``), in a scratch folder
    of the build directory shared by the examples of one page (so one example can read
    the file an earlier one wrote), and shows the command and its standard output.  A
    command that exits non-zero fails the build.  Options: ``:lines: N`` keeps the first
    N lines of the output (the rest is counted, not shown); ``:json:`` abridges a JSON
    document (lists cut to their first items, nested records kept whole).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import pkgutil
import shlex
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

#: Items of a JSON list shown by ``:json:`` before the rest is elided.
JSON_ITEMS = 3


def public_modules(package: str) -> list[str]:
    """The package itself and every public module below it, sorted."""
    import importlib

    pkg = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(getattr(pkg, "__path__", []), package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return sorted(names)


class ModulesDirective(SphinxDirective):
    required_arguments = 1

    def run(self):
        if type(self.state).__module__.startswith("myst"):
            raise self.error("isostat-modules writes reStructuredText: use it in an .rst page")
        lines = []
        for name in public_modules(self.arguments[0]):
            lines += [f"``{name}``", "-" * (len(name) + 4), "", f".. automodule:: {name}", ""]
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=self.get_source_info()[0]),
                                 node)
        return node.children


def _subparsers():
    import argparse

    from isostat.cli import build_parser

    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, action.choices


class CliHelpDirective(SphinxDirective):
    option_spec = {"command": directives.unchanged}

    def run(self):
        parser, sub = _subparsers()
        name = self.options.get("command")
        if name is not None and name not in sub:
            raise self.error(f"isostat-cli-help: no sub-command {name!r}")
        text = (sub[name] if name else parser).format_help()
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def _abridge(value):
    if isinstance(value, list):
        head = [_abridge(v) for v in value[:JSON_ITEMS]]
        return head + ([f"... {len(value) - JSON_ITEMS} more"] if len(value) > JSON_ITEMS else [])
    if isinstance(value, dict):
        return {k: _abridge(v) for k, v in value.items()}
    return value


def run_example(argv: list[str], workdir: Path) -> tuple[int, str, str]:
    """``(exit code, stdout, stderr)`` of ``isostat ARGV`` run here, inside ``workdir``."""
    from isostat.cli import main

    workdir.mkdir(parents=True, exist_ok=True)
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(workdir)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code
    finally:
        os.chdir(cwd)
    return code, out.getvalue(), err.getvalue()


def parse_example(content: list[str]) -> list[str]:
    """The argv of a ``$ isostat ...`` example (one logical line, ``\\`` continuations)."""
    text = " ".join(line.rstrip("\\").strip() for line in content if line.strip())
    words = shlex.split(text.removeprefix("$").strip())
    if not words or words[0] != "isostat":
        raise ValueError(f"an example starts with '$ isostat', got {text!r}")
    return words[1:]


def abridged_output(stdout: str, *, lines: int | None, as_json: bool) -> str:
    if as_json:
        return json.dumps(_abridge(json.loads(stdout)), indent=1, ensure_ascii=False)
    out = stdout.rstrip("\n").splitlines()
    if lines is not None and len(out) > lines:
        out = out[:lines] + [f"... ({len(out) - lines} more lines)"]
    return "\n".join(out)


class CliExampleDirective(SphinxDirective):
    has_content = True
    option_spec = {"lines": directives.positive_int, "json": directives.flag}

    def run(self):
        try:
            argv = parse_example(list(self.content))
        except ValueError as exc:
            raise self.error(str(exc)) from None
        workdir = Path(self.env.app.outdir).parent / "cli-examples" / self.env.docname
        code, stdout, stderr = run_example(argv, workdir)
        if code != 0:
            raise self.error(f"isostat {shlex.join(argv)} exited {code}:\n{stderr}")
        try:
            shown = abridged_output(stdout, lines=self.options.get("lines"),
                                    as_json="json" in self.options)
        except json.JSONDecodeError as exc:
            raise self.error(f":json: given but isostat {shlex.join(argv)} printed no JSON "
                             f"({exc})") from None
        text = f"$ isostat {shlex.join(argv)}\n{shown}"
        block = nodes.literal_block(text, text)
        block["language"] = "console"
        return [block]


def _configure(app, config) -> None:
    # The notebooks' execution cache beside the HTML, in the build directory.
    config.nb_execution_cache_path = str(Path(app.outdir).parent / ".jupyter_cache")


def check_api_pages(app) -> None:
    """Every public subpackage has its page under ``api/`` (a new one fails the build)."""
    import isostat

    pages = {p.stem for p in (Path(app.srcdir) / "api").glob("*.rst")}
    wanted = {info.name for info in pkgutil.iter_modules(isostat.__path__)
              if not info.name.startswith("_") and info.name not in ("cli", "figures")}
    missing = sorted(wanted - pages)
    if missing:
        raise RuntimeError(f"docs/api/ has no page for {missing}: add docs/api/NAME.rst with "
                           "'.. isostat-modules:: isostat.NAME' (see docs/api/lattice.rst)")


def setup(app):
    app.add_directive("isostat-modules", ModulesDirective)
    app.add_directive("isostat-cli-help", CliHelpDirective)
    app.add_directive("isostat-cli-example", CliExampleDirective)
    app.connect("config-inited", _configure)
    app.connect("builder-inited", check_api_pages)
    return {"parallel_read_safe": False, "parallel_write_safe": True}
