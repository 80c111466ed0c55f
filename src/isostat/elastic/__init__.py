"""Generic bar-joint frameworks and their linear elasticity: knows no lattice and no packing (model §4).

==================  ============================================================
``framework``       the :class:`Framework` record: joints, bonds, pins
``linalg``          compatibility matrix, Maxwell count, numerical and exact rank
``solvers``         the one solver vocabulary and :func:`plan`
``system``          assembly of ``K = Aᵀ diag(k) A`` and :func:`solve_elastic`
``direct``          sparse Cholesky back-ends and nested dissection
``krylov``          conjugate gradients, plain and AMG-preconditioned
==================  ============================================================

Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "direct": ["nested_dissection_order", "estimated_factor_bytes"],
    "framework": ["Framework"],
    "linalg": ["Joints", "Verdict", "MaxwellCount", "FloppyNetworkError", "free_numbering",
               "compatibility_matrix", "rigid_body_modes", "declared_zero_modes",
               "degrees_of_freedom", "maxwell_count", "numerical_rank_tolerance",
               "numerical_rank", "exact_rank"],
    "solvers": ["Solver", "ElasticMethod", "DirectBackend", "UnsupportedValueError",
                "check_choice", "check_solver", "Plan", "plan", "DirectBackendReport",
                "available_direct_backends", "direct_backends", "choose_direct_backend"],
    "system": ["Method", "ElasticSystem", "ElasticSolution", "assemble", "stiffness_matrix",
               "load_vector", "bond_elongations", "bond_force_changes", "solve_elastic"],
}

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
