"""The public faces: ``import isostat`` and each subpackage's ``__init__`` (lazy, derived, complete)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import subprocess
import sys

import pytest

import isostat

FACES = sorted(m.name for m in pkgutil.iter_modules(isostat.__path__) if m.ispkg)
LIBRARY_FACES = [f for f in FACES if f != "cli"]


def test_every_subpackage_and_public_base_module_is_an_attribute():
    on_disk = {m.name for m in pkgutil.iter_modules(isostat.__path__) if not m.name.startswith("_")}
    assert {"lattice", "elastic", "rigidity", "ensemble", "packing", "plot", "figures", "cli",
            "io", "stats"} <= on_disk
    for name in on_disk:
        assert getattr(isostat, name).__name__ == f"isostat.{name}"


def test_the_top_level_namespace_leaks_nothing():
    public = {n for n in dir(isostat) if not n.startswith("_")}
    assert not public & {"annotations", "importlib", "pkgutil"}
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        isostat.nonexistent


@pytest.mark.parametrize("face", LIBRARY_FACES)
def test_every_name_a_face_lists_resolves_to_its_defining_module(face):
    mod = importlib.import_module(f"isostat.{face}")
    for name in mod.__all__:
        obj = getattr(mod, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            # records and functions (not type aliases) come from a module of the face, or
            # from a base module (the elastic face offers _validate's UnsupportedValueError)
            home = obj.__module__
            assert home.startswith(f"isostat.{face}.") or home.count(".") == 1, (name, home)


@pytest.mark.parametrize("face", LIBRARY_FACES)
def test_faces_list_records_and_functions_not_tuning_constants(face):
    mod = importlib.import_module(f"isostat.{face}")
    constants = [n for n in mod.__all__ if re.fullmatch(r"[A-Z0-9_]+", n)]
    assert constants == []


def test_entry_points_are_found_from_the_faces():
    for name in ("generate_network", "stream_realisation", "run_ensemble", "generate_packing"):
        assert name in dir(isostat)
        assert callable(getattr(isostat, name))


def test_import_isostat_and_a_face_load_no_numpy():
    """Laziness lives in the faces: importing them costs nothing until a name is used."""
    code = ("import sys, isostat, isostat.lattice, isostat.packing, isostat.ensemble; "
            "print('numpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
