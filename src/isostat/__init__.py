"""isostat — isostatic granular contact networks and their anomalous susceptibility.

Implements and extends C. F. Moukarzel, *Granular matter instability: a
structural rigidity point of view* (1998).  The model is fixed in
``docs/model.md`` (cited in docstrings as "model §N", with the notation table:
paper symbol -> code name); ``README.md`` has a tour.

Submodules are imported lazily (``isostat.network`` is loaded on first use),
so that ``import isostat`` and the command line start quickly.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_SUBMODULES = {
    "lattice", "network", "isostatic", "observables", "framework", "elasticity",
    "rigidity", "ladder", "ensemble", "packing", "io", "plot", "exact", "percolation",
    "plot_rigidity", "pantograph", "response", "perturbation",
    "reproduce", "instability", "packing_instability", "schemas",
    "linalg", "solvers", "elastic_system", "direct", "krylov", "lattice_solve", "stress",
    "packing_relaxation", "packing_contacts", "packing_sweeps",
    "packing_io", "packing_analysis", "lammps", "plot_packing",
    "packing_isotropic", "packing_moduli", "packing_jamming",
}


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f"isostat.{name}")
    raise AttributeError(f"module 'isostat' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _SUBMODULES)
