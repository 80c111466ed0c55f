"""Linear elasticity of bar-joint networks — the public façade (model §4).

The concepts live in their own modules; this one re-exports their public names so that
``from isostat.elasticity import ...`` keeps working:

* :mod:`isostat.elastic_system` — assembly of ``K = A^T diag(k) A`` and the one elastic
  solve :func:`solve_elastic` (its design notes and measurements);
* :mod:`isostat.direct` — direct back-ends (PARDISO, CHOLMOD, SuperLU) and the
  nested-dissection ordering;
* :mod:`isostat.krylov` — CG and AMG-preconditioned CG;
* :mod:`isostat.lattice_solve` — :func:`lattice_response`, the lattice adapter;
* :mod:`isostat.stress` — stress response to one stretched bond;
* :mod:`isostat.linalg` — compatibility matrix, rigid-body modes, Maxwell count, ranks;
* :mod:`isostat.solvers` — the solver vocabulary and the direct back-end report.
"""

from __future__ import annotations

from isostat.direct import estimated_factor_bytes, nested_dissection_order
from isostat.elastic_system import (DENSE_MAX_DOF, FORWARD_ERROR_SAFETY, FORWARD_ERROR_TOL,
                                    ElasticSolution, ElasticSystem, Method, assemble,
                                    bond_elongations, bond_force_changes, load_vector,
                                    solve_elastic, stiffness_matrix)
from isostat.lattice_solve import (EXACT_AGREEMENT_TOL, LatticeResponse, lattice_response,
                                   perturbation_arrays)
from isostat.linalg import (FloppyNetworkError, compatibility_matrix, maxwell_count,
                            rigid_body_modes)
from isostat.solvers import DirectBackend, available_direct_backends
from isostat.stress import DecayProfile, StressResponse, decay_profile, stress_response

__all__ = [
    "Method", "DirectBackend", "FORWARD_ERROR_TOL", "FORWARD_ERROR_SAFETY", "EXACT_AGREEMENT_TOL",
    "FloppyNetworkError", "ElasticSystem", "ElasticSolution", "LatticeResponse",
    "StressResponse", "DecayProfile",
    "assemble", "compatibility_matrix", "stiffness_matrix", "load_vector",
    "bond_elongations", "bond_force_changes", "rigid_body_modes", "maxwell_count",
    "available_direct_backends", "estimated_factor_bytes", "nested_dissection_order",
    "DENSE_MAX_DOF", "solve_elastic", "perturbation_arrays", "lattice_response",
    "stress_response", "decay_profile",
]
