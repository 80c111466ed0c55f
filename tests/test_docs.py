"""The documentation: one worked example per command, examples that run, a clean build.

``docs/cli.md`` shows every sub-command of ``isostat --help`` with one example that the
build runs (``isostat-cli-example``, ``docs/_ext/isostat_docs.py``); here each documented
example is run the same way, and the fields its JSON prints must be described by the
schemas.  The slow test builds the whole site, as ``.ci/docs`` does, and checks that the
build leaves ``git status`` as it found it.
"""

import argparse
import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from isostat.cli import build_parser, schemas

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
_spec = importlib.util.spec_from_file_location("isostat_docs", DOCS / "_ext" / "isostat_docs.py")
isostat_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(isostat_docs)

#: A fenced directive of a MyST page: its name, its options and its content.
FENCE = re.compile(r"^```\{(?P<name>[\w-]+)\}[^\n]*\n(?P<body>.*?)^```", re.M | re.S)


def commands() -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def documented(page: str = "cli.md") -> list[tuple[list[str], dict]]:
    """``(argv, options)`` of every ``isostat-cli-example`` of a page, in page order."""
    out = []
    for m in FENCE.finditer((DOCS / page).read_text()):
        if m.group("name") != "isostat-cli-example":
            continue
        lines = m.group("body").splitlines()
        options = dict(re.match(r":([\w-]+):\s*(.*)", line).groups()
                       for line in lines if line.startswith(":"))
        argv = isostat_docs.parse_example([line for line in lines if not line.startswith(":")])
        out.append((argv, options))
    return out


def test_every_command_has_one_worked_example_and_its_help():
    examples = {argv[0] for argv, _ in documented()}
    assert commands() <= examples, f"add an example to docs/cli.md for {commands() - examples}"
    helps = set(re.findall(r"^:command: ([\w-]+)$", (DOCS / "cli.md").read_text(), re.M))
    assert commands() <= helps


def test_an_example_that_is_not_an_isostat_command_is_refused():
    with pytest.raises(ValueError, match="starts with"):
        isostat_docs.parse_example(["$ python -c 1"])
    assert isostat_docs.parse_example(["$ isostat ladder \\", "  --length 6"]) == [
        "ladder", "--length", "6"]


def test_json_abridging_keeps_every_field_and_cuts_only_lists():
    doc = {"a": [1, 2, 3, 4, 5], "b": {"c": [{"d": 1}] * 4}, "e": 1.5}
    shown = json.loads(isostat_docs.abridged_output(json.dumps(doc), lines=None, as_json=True))
    assert shown == {"a": [1, 2, 3, "... 2 more"],
                     "b": {"c": [{"d": 1}] * 3 + ["... 1 more"]}, "e": 1.5}
    text = isostat_docs.abridged_output("1\n2\n3\n", lines=2, as_json=False)
    assert text == "1\n2\n... (1 more lines)"


def test_every_public_subpackage_has_its_api_page(tmp_path):
    isostat_docs.check_api_pages(SimpleNamespace(srcdir=DOCS))
    (tmp_path / "api").mkdir()
    for page in (DOCS / "api").glob("*.rst"):
        if page.stem != "lattice":
            shutil.copy(page, tmp_path / "api")
    with pytest.raises(RuntimeError, match=r"no page for \['lattice'\]"):
        isostat_docs.check_api_pages(SimpleNamespace(srcdir=tmp_path))


@pytest.mark.slow
def test_every_documented_example_runs_and_prints_only_described_fields(tmp_path):
    for argv, options in documented():
        code, out, err = isostat_docs.run_example(argv, tmp_path)
        assert code == 0, f"isostat {' '.join(argv)}: exit {code}\n{err}"
        if "json" in options:
            doc = json.loads(out)
            assert schemas.validate(doc, schemas.schema_for(doc["command"])) == []
            assert schemas.undescribed(doc) == [], argv


def tree_state() -> list[str]:
    """``git status`` with ignored files, less the build folder and interpreter caches."""
    out = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all", "--ignored"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    skip = re.compile(r"^!! (docs/_build/|.*__pycache__/|.*\.egg-info/|\.venv/|\.pytest_cache/|"
                      r"\.hypothesis/)")
    return [line for line in out.splitlines() if not skip.match(line)]


@pytest.mark.slow
def test_the_docs_build_passes_with_warnings_as_errors_and_leaves_the_tree_clean(tmp_path):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout")
    before = tree_state()
    out = tmp_path / "_build" / "html"
    run = subprocess.run([sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q",
                          "-b", "html", str(DOCS), str(out)], cwd=ROOT, capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-4000:]
    assert tree_state() == before
    tutorial = (out / "tutorial.html").read_text()
    assert tutorial.count("<img") >= 6 and "cell_output" in tutorial
    assert (tmp_path / "_build" / ".jupyter_cache").is_dir()
    cli = re.sub(r"<[^>]+>", "", (out / "cli.html").read_text())
    assert all(re.search(rf"\$ isostat {c}\b", cli) for c in commands())
