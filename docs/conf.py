"""Sphinx configuration of the isostat documentation.

What is computed at build time, and where it goes (nothing is written into the source
tree: ``git status`` is the same before and after a build, which ``.ci/run`` checks):

* ``tutorial.md`` is a MyST-NB notebook (text, code cells) **executed** during the
  build, its printed output and figures inline; the execution runs in a temporary
  folder and is cached by jupyter-cache in ``<build>/../.jupyter_cache`` (the code
  cells' hash: an unchanged tutorial is not re-run);
* ``cli.md`` **runs** one example of every sub-command (``isostat-cli-example``, in
  ``_ext/isostat_docs.py``) in ``<build>/../cli-examples/`` and shows its real output;
* the API pages ``api/*.md`` list every public module by themselves
  (``isostat-modules``), and the CLI help comes from ``isostat.cli.build_parser()``.

Build: ``.venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.dont_write_bytecode = True      # no __pycache__ under docs/_ext: the source tree stays clean
sys.path.insert(0, str(HERE.parent / "src"))
sys.path.insert(0, str(HERE / "_ext"))

import isostat  # noqa: E402

project = "isostat"
author = "the isostat authors"
copyright = "2026, the isostat authors"
release = version = isostat.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",          # MyST Markdown and executed notebooks (it includes myst_parser)
    "isostat_docs",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]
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
# "ignore-module-all": a subpackage face lists its API in __all__ (lazily, from its modules);
# each name is documented once, on the page of the module that defines it.
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False,
                           "ignore-module-all": True}
autodoc_typehints = "none"
autodoc_member_order = "bysource"
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
suppress_warnings = ["myst.header"]

# MyST-NB: execute the tutorial, cache it (the path is set beside the build directory by
# isostat_docs at config-inited), fail the build on any error in a cell.
nb_execution_mode = "cache"
nb_execution_in_temp = True
nb_execution_timeout = 300
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
