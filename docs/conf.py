"""Sphinx configuration of the isostat documentation.

Three parts are generated at build time, so that new modules, new
sub-commands and new examples appear without editing these pages:

* ``_generated/api.rst`` — an autosummary over every public subpackage and
  module of the package (``pkgutil.walk_packages`` over ``isostat``, skipping
  ``_private`` modules and the ``cli``/``figures`` packages);
* ``_generated/cli.rst`` — the help of every sub-command, from
  ``isostat.cli.build_parser()``;
* ``_generated/gallery/`` — each ``examples/*.py`` is **run** (in parallel,
  skipped when its picture is newer than the script) and its page shows the
  source and the PNG it wrote.

Build: ``.venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import argparse
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
GEN = HERE / "_generated"
sys.path.insert(0, str(HERE.parent / "src"))

import isostat  # noqa: E402

project = "isostat"
author = "the isostat authors"
copyright = "2026, the isostat authors"
release = version = isostat.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples", "Thumbs.db", ".DS_Store"]
templates_path = []
html_theme = "alabaster"
html_static_path = []
html_title = f"isostat {release}"

# numpydoc with -W: render, do not lint (the house style is reviewed, not linted here)
numpydoc_validation_checks = set()
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
nitpicky = False
autosummary_generate = True
autosummary_imported_members = False
# "ignore-module-all": a subpackage face lists its API in __all__ (lazily, from its modules);
# each name is documented once, on the page of the module that defines it.
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False,
                           "ignore-module-all": True}
autodoc_typehints = "none"
autodoc_member_order = "bysource"
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "autosummary.import_cycle"]

#: Sub-packages documented elsewhere (the CLI page) or not a library API.
SKIP_PACKAGES = {"cli", "figures"}
#: Seconds an example may run before the build fails.
EXAMPLE_TIMEOUT = 300


def public_modules() -> list[str]:
    """Every public module and subpackage, sorted (new modules appear by themselves)."""
    names = []
    for info in pkgutil.walk_packages(isostat.__path__, "isostat."):
        parts = info.name.split(".")[1:]
        if any(p.startswith("_") for p in parts) or parts[0] in SKIP_PACKAGES:
            continue
        names.append(info.name)
    return sorted(names)


def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def write_api() -> None:
    lines = ["API reference", "=============", "",
             "Every public module of the package, generated from the docstrings.", "",
             ".. autosummary::", "   :toctree: api", ""]
    modules = public_modules()
    lines += [f"   {name}" for name in modules]
    _write_if_changed(GEN / "api.rst", "\n".join(lines) + "\n")
    # Pages autosummary generated for modules that no longer exist would fail the
    # -W build of a tree that was built before (a removed module).
    for page in (GEN / "api").glob("isostat.*.rst"):
        if page.stem not in modules and not any(page.stem.startswith(m + ".") for m in modules):
            page.unlink()


def write_cli() -> None:
    from isostat.cli import build_parser

    parser = build_parser()
    out = ["Command line", "============", "",
           "Generated from the argument parsers (``isostat.cli.build_parser()``).", "",
           ".. code-block:: text", ""]
    out += ["   " + line for line in parser.format_help().splitlines()]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        out += ["", f"isostat {name}", "-" * (len(name) + 8), "", ".. code-block:: text", ""]
        out += ["   " + line.rstrip() for line in p.format_help().splitlines()]
    _write_if_changed(GEN / "cli.rst", "\n".join(out) + "\n")


def run_examples() -> None:
    """Run every examples/*.py (in parallel) and write one gallery page each."""
    examples = sorted((HERE / "examples").glob("*.py"))
    gallery = GEN / "gallery"
    gallery.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(HERE.parent / "src"), env.get("PYTHONPATH", "")])
    running = []
    for script in examples:
        png = gallery / f"{script.stem}.png"
        if png.exists() and png.stat().st_mtime >= script.stat().st_mtime:
            continue
        proc = subprocess.Popen([sys.executable, str(script), str(png)], env=env,
                                cwd=str(gallery), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        running.append((script, png, proc))
    for script, png, proc in running:
        try:
            output, _ = proc.communicate(timeout=EXAMPLE_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise RuntimeError(f"example {script.name} ran over {EXAMPLE_TIMEOUT} s") from None
        if proc.returncode != 0 or not png.exists():
            png.unlink(missing_ok=True)
            raise RuntimeError(f"example {script.name} failed (exit {proc.returncode}):\n{output}")
        (gallery / f"{script.stem}.txt").write_text(output)
    index = ["Examples gallery", "================", "",
             "Each picture is produced by running the script shown on its page during the "
             "documentation build; its printed output is shown below the picture.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    for script in examples:
        title = _title(script)
        index.append(f"   {script.stem}")
        text = [title, "=" * len(title), "", f".. image:: {script.stem}.png",
                f"   :alt: {title}", "", "Output:", "",
                f".. literalinclude:: {script.stem}.txt", "   :language: text", "",
                "Source:", "", f".. literalinclude:: ../../examples/{script.name}",
                "   :language: python", ""]
        _write_if_changed(gallery / f"{script.stem}.rst", "\n".join(text))
    _write_if_changed(gallery / "index.rst", "\n".join(index) + "\n")


def _title(script: Path) -> str:
    import ast

    doc = ast.get_docstring(ast.parse(script.read_text())) or script.stem
    return doc.strip().splitlines()[0].rstrip(".")


write_api()
write_cli()
run_examples()
