"""The layers of the package, as rules on its imports (every import, function-level included).

The folders are the architecture (``docs/architecture.md``); these rules keep them so:

* ``elastic/`` (generic frameworks and linear algebra) imports only the base modules;
* ``rigidity/`` imports only ``elastic/``, ``ensemble/`` and the base modules;
* ``ensemble/`` (the engine, which knows only the task protocol) imports only the base modules;
* ``lattice/`` and ``packing/`` never import each other;
* ``lattice3d/`` (the 3D pile) may import ``lattice/``'s generic helpers, ``lattice/`` never
  imports it, and ``packing/`` and ``lattice3d/`` never import each other;
* no library subpackage imports ``plot/``, ``figures/`` or ``cli/``;
* ``figures/`` and ``cli/`` use no ``_``-prefixed name of another subpackage;
* the base modules (``io``, ``stats``, ``_validate``, ``_random``, ``_progress``) import no subpackage.

A violation names the file, the line and the rule.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "isostat"
SUBPACKAGES = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists())
LIBRARY = {"lattice", "lattice3d", "elastic", "rigidity", "ensemble", "packing"}
PRESENTATION = {"plot", "figures", "cli"}
#: Which subpackages each may import (besides itself and the base modules).
ALLOWED = {
    "elastic": set(),
    "ensemble": set(),
    "rigidity": {"elastic", "ensemble"},
    "lattice": {"elastic", "rigidity", "ensemble"},
    "lattice3d": {"lattice", "elastic", "rigidity", "ensemble"},
    "packing": {"elastic", "rigidity", "ensemble"},
    "plot": {"lattice", "lattice3d", "elastic", "rigidity", "packing"},
    "figures": set(SUBPACKAGES) - {"cli"},
    "cli": set(SUBPACKAGES),
}


def _layer(module: str) -> str:
    """``isostat.lattice.network`` -> ``lattice``; a base module -> ``base``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in SUBPACKAGES else "base"


def _module_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path):
    """Every import of the package's own modules in ``path``: (line, module, names)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and \
                node.module.split(".")[0] == "isostat":
            if node.module == "isostat":
                for a in node.names:     # `from isostat import lattice` imports a subpackage
                    yield node.lineno, f"isostat.{a.name}", ()
            else:
                yield node.lineno, node.module, tuple(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "isostat":
                    yield node.lineno, a.name, ()


def violations() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        here = _layer(_module_of(path))
        rel = path.relative_to(PACKAGE.parent)
        for line, module, names in imports(path):
            there = _layer(module)
            if module in ("isostat", "isostat.__version__") or there == here:
                continue
            where = f"{rel}:{line}: imports {module}"
            if here == "base" and there != "base":
                found.append(f"{where} (rule: base modules import no subpackage)")
            elif there != "base" and there not in ALLOWED[here]:
                if here in LIBRARY and there in PRESENTATION:
                    rule = "no library subpackage imports plot/, figures/ or cli/"
                elif {here, there} == {"lattice", "packing"}:
                    rule = "lattice/ and packing/ never import each other"
                else:
                    allowed = "".join(f"{p}/, " for p in sorted(ALLOWED[here]))
                    rule = f"{here}/ imports only {allowed}the base modules"
                found.append(f"{where} (rule: {rule})")
            if here in ("figures", "cli") and there not in ("base", here):
                private = [p for p in module.split(".")[2:] if p.startswith("_")]
                private += [n for n in names if n.startswith("_")]
                if private:
                    found.append(f"{where} (rule: {here}/ uses no _-prefixed name of another "
                                 f"subpackage: {', '.join(private)})")
    return found


def test_the_subpackages_are_the_ones_the_rules_know():
    assert set(SUBPACKAGES) == set(ALLOWED)


def test_every_import_respects_the_layers():
    found = violations()
    assert not found, "layering violations:\n" + "\n".join(found)


@pytest.mark.parametrize("source, rule", [
    ("from isostat.lattice.network import generate_network\n", "elastic/ imports only"),
    ("def f():\n    from isostat.figures import claims\n", "no library subpackage imports"),
])
def test_a_violation_names_the_file_the_line_and_the_rule(tmp_path, monkeypatch, source, rule):
    """The check itself can fail: a planted import in elastic/ is reported with its line."""
    fake = tmp_path / "isostat"
    for sub in SUBPACKAGES:
        (fake / sub).mkdir(parents=True)
        (fake / sub / "__init__.py").write_text("")
    (fake / "__init__.py").write_text("")
    (fake / "elastic" / "planted.py").write_text("import numpy\n\n" + source)
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    found = violations()
    assert len(found) == 1
    assert found[0].startswith(str(Path("isostat") / "elastic" / "planted.py") + ":")
    assert rule in found[0]
