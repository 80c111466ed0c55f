"""Generic bar-joint frameworks and their linear elasticity: knows no lattice and no packing (model §4).

==================  ============================================================
``framework``       the :class:`Framework` record: joints, bonds, pins
``linalg``          compatibility matrix, Maxwell count, numerical and exact rank
``solvers``         the one solver vocabulary and :func:`plan`
``system``          assembly of ``K = Aᵀ diag(k) A`` and :func:`solve_elastic`
``direct``          sparse Cholesky back-ends and nested dissection
``krylov``          conjugate gradients, plain and AMG-preconditioned
==================  ============================================================

Names are loaded on first use.  :class:`UnsupportedValueError`, the error of every option
check, is defined with the other argument checks in :mod:`isostat._validate` and offered here.
"""

import importlib as _importlib

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "direct": ["nested_dissection_order", "fill_reducing_order", "estimated_factor_bytes"],
    "framework": ["Framework"],
    "linalg": ["Joints", "Verdict", "MaxwellCount", "FloppyNetworkError", "free_numbering",
               "compatibility_matrix", "rigid_body_modes", "declared_zero_modes",
               "degrees_of_freedom", "maxwell_count", "numerical_rank_tolerance",
               "numerical_rank", "exact_rank"],
    "solvers": ["Solver", "ElasticMethod", "DirectBackend", "check_solver", "Plan", "plan",
                "DirectBackendReport", "available_direct_backends", "direct_backends", "choose_direct_backend"],
    "system": ["Method", "ElasticSystem", "ElasticSolution", "assemble", "stiffness_matrix",
               "load_vector", "bond_elongations", "bond_force_changes", "solve_elastic"],
}

#: Public names defined outside this subpackage, by their (absolute) defining module.
_API_ELSEWHERE = {"isostat._validate": ["UnsupportedValueError"]}

_ELSEWHERE = {name: mod for mod, names in _API_ELSEWHERE.items() for name in names}
_lazy_getattr, _, _lazy_all = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
__all__ = sorted([*_lazy_all, *_ELSEWHERE])


def __getattr__(name: str):
    if name in _ELSEWHERE:
        attr = getattr(_importlib.import_module(_ELSEWHERE[name]), name)
        globals()[name] = attr
        return attr
    return _lazy_getattr(name)


def __dir__():
    return list(__all__)
