"""One solver vocabulary, dispatched in one place.

Every entry that computes a displacement response (the CLI's ``--solver``,
:func:`isostat.lattice.observables.susceptibility_sample`, the ensemble tasks,
:func:`isostat.lattice.solve.lattice_response`, :func:`isostat.packing.contacts.packing_susceptibility`)
takes ``solver`` from :data:`SOLVERS` and asks :func:`plan` what to run:

============  =============================================================================
``solver``    what runs
============  =============================================================================
``auto``      ``exact`` on an isostatic network, else the elastic ``auto`` choice
              (``direct`` while the factor fits in memory, else ``pcg``)
``exact``     bottom-up propagation in float64 (isostatic networks only; model §4)
``rational``  the same propagation in exact rational arithmetic, then rounded (small
              systems)
``direct``    sparse Cholesky (:data:`DIRECT_BACKENDS`; :func:`direct_backends` says which)
``pcg``       conjugate gradients, smoothed-aggregation AMG preconditioner
``cg``        plain conjugate gradients (the paper's method)
``dense``     dense eigen-decomposition of ``K``: the small-system reference
============  =============================================================================

An unsupported value raises :class:`isostat._validate.UnsupportedValueError` (a ``ValueError``,
also offered as ``isostat.elastic.UnsupportedValueError``) naming the
value, the parameter and the allowed set.

Reproducibility
---------------
``exact``, ``rational``, ``direct`` and ``dense`` are deterministic for a given machine and
library build.  ``cg`` and ``pcg`` are **bit-identical on repeated runs and across worker
counts**: the Krylov loop reduces in a fixed sequential order (a compiled loop, not a
threaded BLAS), the sparse products are single-threaded, and the one random draw of the
AMG set-up (PyAMG's power-iteration start vector for the prolongation smoother's spectral
radius) is made from a fixed seed (:data:`AMG_SETUP_SEED`) with the global NumPy random
state saved and restored around it.  Results may differ in the last digits between
machines or library versions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from isostat._validate import check_choice

__all__ = [
    "Solver", "SOLVERS", "ElasticMethod", "ELASTIC_METHODS", "DirectBackend",
    "DIRECT_BACKENDS", "ORDERED_BACKENDS", "SMALL_DIRECT_DOF", "SMALL_PREFERENCE",
    "LARGE_PREFERENCE", "AMG_SETUP_SEED",
    "check_solver", "Plan", "plan", "DirectBackendReport",
    "available_direct_backends", "direct_backends", "choose_direct_backend",
]

Solver = Literal["auto", "exact", "rational", "direct", "pcg", "cg", "dense"]
SOLVERS: tuple[str, ...] = ("auto", "exact", "rational", "direct", "pcg", "cg", "dense")
ElasticMethod = Literal["auto", "direct", "pcg", "cg", "dense"]
ELASTIC_METHODS: tuple[str, ...] = ("auto", "direct", "pcg", "cg", "dense")
DirectBackend = Literal["auto", "cholmod", "pardiso", "cholespy", "superlu"]
DIRECT_BACKENDS: tuple[str, ...] = ("auto", "cholmod", "pardiso", "cholespy", "superlu")

#: At or below this many DOFs the start-up of a back-end matters more than its speed: ``auto``
#: prefers :data:`SMALL_PREFERENCE` there, :data:`LARGE_PREFERENCE` above (measurements in
#: :mod:`isostat.elastic.direct`).
SMALL_DIRECT_DOF = 200_000
#: ``auto``'s order of preference up to :data:`SMALL_DIRECT_DOF` DOFs.
SMALL_PREFERENCE: tuple[str, ...] = ("cholmod", "cholespy", "pardiso")
#: ``auto``'s order of preference above :data:`SMALL_DIRECT_DOF` DOFs.
LARGE_PREFERENCE: tuple[str, ...] = ("cholmod", "pardiso", "cholespy")
#: Back-ends fed this package's geometric nested-dissection order (measured faster than
#: their own orderings on lattice matrices: see :mod:`isostat.elastic.direct`).
ORDERED_BACKENDS: tuple[str, ...] = ("cholmod", "pardiso")
#: Seed of the AMG set-up's one random draw (see Reproducibility).
AMG_SETUP_SEED = 20_260_101

_IMPORT_NAME = {"cholmod": "cvxopt", "pardiso": "pypardiso", "cholespy": "cholespy"}


def check_solver(value, parameter: str = "solver", allowed=SOLVERS) -> str:
    """Validate a ``solver`` value (from ``allowed``, by default :data:`SOLVERS`)."""
    return check_choice(parameter, value, allowed)


@dataclass(frozen=True)
class Plan:
    """What :func:`plan` decided.

    Attributes
    ----------
    engine : {"exact", "rational", "elastic"}
    method : str
        The elastic method (:data:`ELASTIC_METHODS`) when ``engine == "elastic"``, else ``""``.
    """

    engine: Literal["exact", "rational", "elastic"]
    method: str = ""


def plan(solver, *, isostatic: bool, parameter: str = "solver") -> Plan:
    """The one exact-versus-elastic decision.

    Parameters
    ----------
    solver : one of :data:`SOLVERS`
    isostatic : bool
        Whether the network has no overconstrained site (the exact engines need that).

    Raises
    ------
    UnsupportedValueError
        ``solver`` not in :data:`SOLVERS`.
    ValueError
        ``exact`` or ``rational`` on an overconstrained network.

    Examples
    --------
    >>> plan("auto", isostatic=True), plan("auto", isostatic=False)
    (Plan(engine='exact', method=''), Plan(engine='elastic', method='auto'))
    """
    solver = check_solver(solver, parameter)
    if solver in ("exact", "rational"):
        if not isostatic:
            raise ValueError(f"{parameter} {solver!r} needs an isostatic network (ov == 0, no "
                             "overconstrained site); use 'auto' or an elastic method "
                             f"({', '.join(ELASTIC_METHODS[1:])})")
        return Plan(solver)
    if solver == "auto":
        return Plan("exact") if isostatic else Plan("elastic", "auto")
    return Plan("elastic", solver)


# --------------------------------------------------------------------------- direct back-ends

def _importable(module: str) -> tuple[bool, str]:
    try:
        __import__(module)
    except Exception as exc:  # ImportError, or a broken binary wheel
        return False, f"{type(exc).__name__}: {exc}"
    return True, ""


@dataclass(frozen=True)
class DirectBackendReport:
    """Which direct back-ends are importable here, and what ``auto`` picks.

    Attributes
    ----------
    available : tuple of str
        Importable back-ends, best first (``superlu``, SciPy's, is always there).
    missing : dict
        Back-end -> why it is not importable (``cholmod`` needs cvxopt, the
        ``isostat[elastic]`` extra; ``pardiso`` the ``isostat[pardiso]`` extra, i.e.
        pypardiso/MKL; ``cholespy`` the package cholespy).
    n_dof : int or None
        The system size asked about.
    auto : str
        What ``backend="auto"`` picks at ``n_dof`` (at a large size when None).
    """

    available: tuple[str, ...]
    missing: dict
    n_dof: int | None
    auto: str


def available_direct_backends() -> tuple[str, ...]:
    """Direct back-ends importable here, best first (``superlu`` is always present)."""
    return tuple(b for b in LARGE_PREFERENCE if _importable(_IMPORT_NAME[b])[0]) + (
        "superlu",)


def choose_direct_backend(n_dof: int, available: tuple[str, ...] | None = None) -> str:
    """``backend="auto"``: the first importable of :data:`SMALL_PREFERENCE` (up to
    :data:`SMALL_DIRECT_DOF` DOFs) or :data:`LARGE_PREFERENCE` (above), else superlu.

    Without ``available`` the preferences are imported in order and the first that imports
    is taken: the ones after it are never imported.  That matters for the command line:
    ``import pypardiso`` alone takes 1.0-1.5 s here (it globs the environment for MKL and
    runs ``ldconfig``, ``gcc`` and ``ld`` through :func:`ctypes.util.find_library`), which a
    1000² solve paid on every call where ``cholmod`` was chosen anyway (issue 27).
    """
    prefer = SMALL_PREFERENCE if n_dof <= SMALL_DIRECT_DOF else LARGE_PREFERENCE
    if available is None:
        return next((b for b in prefer if _importable(_IMPORT_NAME[b])[0]), "superlu")
    return next((b for b in prefer if b in available), "superlu")


def direct_backends(n_dof: int | None = None) -> DirectBackendReport:
    """Report the importable direct back-ends and ``auto``'s choice at ``n_dof`` DOFs.

    >>> r = direct_backends(1000)
    >>> "superlu" in r.available and r.auto in r.available
    True
    """
    missing = {}
    for b, mod in _IMPORT_NAME.items():
        ok, why = _importable(mod)
        if not ok:
            missing[b] = why
    available = tuple(b for b in LARGE_PREFERENCE if b not in missing) + ("superlu",)
    size = SMALL_DIRECT_DOF + 1 if n_dof is None else int(n_dof)
    return DirectBackendReport(available, missing, n_dof, choose_direct_backend(size, available))
