"""Loading a benchmark script (``benchmarks/*.py``, not a package) as a module, for the tests
of what a benchmark computes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(script: str, module_name: str | None = None):
    """The module of ``benchmarks/<script>.py``, executed afresh (``module_name`` defaults to
    ``script``; the module is not entered in ``sys.modules``)."""
    spec = importlib.util.spec_from_file_location(module_name or script,
                                                  BENCHMARKS / f"{script}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
