"""The README's promises: its tour prints what it shows, its set-up commands are what CI runs."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _bash_blocks(text: str) -> list[str]:
    return [b.strip() for b in re.findall(r"```bash\n(.*?)```", text, flags=re.S)]


def test_readme_tour_prints_the_numbers_it_shows():
    failures, tried = doctest.testfile(str(README), module_relative=False,
                                       optionflags=doctest.NORMALIZE_WHITESPACE)
    assert tried >= 10
    assert failures == 0


def test_readme_has_two_setup_commands_that_make_their_own_venv():
    text = README.read_text()
    setup = text[text.index("## Set-up on a fresh machine"):text.index("## A short tour")]
    commands = _bash_blocks(setup)
    assert len(commands) == 2
    for cmd in commands:
        # PEP 668: a fresh Debian/Ubuntu refuses pip outside a virtual environment.
        assert cmd.startswith("python3 -m venv .venv && .venv/bin/python -m pip install -e ")
        assert "\n" not in cmd
    assert "isostat reproduce --preset quick" in commands[0]
    assert commands[1].endswith("-m pytest -q") and '".[test]"' in commands[1]


def test_ci_runs_the_readme_test_command_verbatim():
    test_command = _bash_blocks(README.read_text())[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in ci


def test_files_the_readme_points_to_are_in_the_repository():
    text = README.read_text()
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" not in target:
            assert (ROOT / target).exists(), target
    assert "../shared" not in text
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert "Moukarzel" in (ROOT / "CITATION.cff").read_text()
