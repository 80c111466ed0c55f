"""isostat — isostatic granular contact networks and their anomalous susceptibility.

Implements and extends C. F. Moukarzel, *Granular matter instability: a
structural rigidity point of view* (1998).  The model is fixed in
``docs/model.md`` (cited in docstrings as "model §N", with the notation table:
paper symbol -> code name); ``README.md`` has a tour and ``docs/architecture.md``
the layers.

The folders are the architecture:

==================  ==========================================================
``lattice``         the paper's model: triangular lattice, generation, exact
                    engine, observables, response, stress, pantographs, ladder,
                    instability
``lattice3d``       the 3D pile on the body-centred lattice (model §9): generation,
                    exact engine, observables
``elastic``         generic bar-joint frameworks: linear algebra, solvers
``rigidity``        pebble game, incremental sweep, rigidity percolation
``ensemble``        the engine: disorder ensembles, checkpoints, executors
``packing``         disk packings: gravity, isotropic, contacts, moduli, files
``plot``            pictures (matplotlib)
``figures``         ``isostat reproduce``: the paper's figures, claims, report
``cli``             the ``isostat`` command line and its JSON schemas
==================  ==========================================================

with the base modules ``io``, ``stats`` (and the private ``_validate``,
``_random``, ``_progress``).  Every subpackage is imported lazily on first
attribute access (``isostat.lattice`` loads nothing heavy until a name of it is
used), so ``import isostat`` and the command line start quickly.  The
top-level namespace offers the subpackages, the public base modules and each
subpackage's entry points (its ``__entry_points__``), all found from the
package itself rather than listed here.
"""

__version__ = "0.1.0"


def _public_modules(packages_only: bool = False) -> frozenset:
    """Subpackages (and public base modules) of this package, read from its folder.

    A directory listing rather than ``pkgutil`` (which imports ``inspect``): this runs on
    every ``from isostat import <subpackage>``, the command line's start-up included.
    """
    import os

    here = __path__[0]
    names = set()
    for entry in os.scandir(here):
        name = entry.name
        if name.startswith(("_", ".")):
            continue
        if entry.is_dir():
            if os.path.exists(os.path.join(entry.path, "__init__.py")):
                names.add(name)
        elif not packages_only and name.endswith(".py"):
            names.add(name[:-3])
    return frozenset(names)


def _entry_points() -> dict:
    """``name -> subpackage`` for every subpackage's declared ``__entry_points__``.

    Importing a subpackage's face is cheap (its names load lazily).
    """
    import importlib

    out = {}
    for sub in sorted(_public_modules(packages_only=True)):
        mod = importlib.import_module(f"{__name__}.{sub}")
        for name in getattr(mod, "__entry_points__", ()):
            out[name] = sub
    return out


def __getattr__(name: str):
    import importlib

    if name in _public_modules():
        return importlib.import_module(f"{__name__}.{name}")
    if not name.startswith("_"):
        sub = _entry_points().get(name)
        if sub is not None:
            return getattr(importlib.import_module(f"{__name__}.{sub}"), name)
    raise AttributeError(f"module 'isostat' has no attribute {name!r}")


def __dir__():
    return sorted({"__version__"} | _public_modules() | set(_entry_points()))
