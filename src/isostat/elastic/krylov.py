"""Krylov solvers of the stiffness system: conjugate gradients, plain and AMG-preconditioned.

Both are deterministic: reductions run in a fixed sequential order (a compiled loop, not a
threaded BLAS), sparse products are single-threaded, and the AMG set-up's one random draw is
seeded (:data:`isostat.elastic.solvers.AMG_SETUP_SEED`), so iterates are bit-identical from run to run
and across worker counts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from isostat.elastic.solvers import AMG_SETUP_SEED

__all__: list[str] = []

#: CG family: the energy-error estimate sums this many trailing CG terms.
_HS_DELAY = 10


@dataclass(frozen=True)
class _IterResult:
    x: np.ndarray
    iterations: int
    converged: bool
    energy_error: float
    note: str


@numba.njit(cache=True, fastmath=False)
def _dot(a, b):  # pragma: no cover - compiled
    # A plain loop: BLAS ddot's thread pool spins badly on a loaded 2-core machine
    # (measured 4 ms for a 20 k-vector dot product vs 0.01 ms here).
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


def _norm(a) -> float:
    return math.sqrt(_dot(a, a))


def _cg(K, b, rtol, maxiter, time_limit, M=None) -> _IterResult:
    """(Preconditioned) conjugate gradients with a true-residual stopping test.

    Also returns the Hestenes–Stiefel estimate of the relative energy-norm error,
    ``||u* - u||_K^2 ~ sum_j alpha_j (r_j, z_j)`` over the last ``_HS_DELAY`` steps.
    """
    t0 = time.perf_counter()
    n = len(b)
    bnorm = _norm(b)
    x = np.zeros(n)
    r = b.copy()
    z = r if M is None else M(r)
    p = z.copy()
    rz = _dot(r, z)
    terms: list[float] = []
    converged = False
    note = ""
    it = 0
    while it < maxiter:
        Kp = K @ p
        pKp = _dot(p, Kp)
        if not pKp > 0:
            note = "CG breakdown (p^T K p <= 0: K not numerically positive definite)"
            break
        alpha = rz / pKp
        x += alpha * p
        r -= alpha * Kp
        terms.append(alpha * rz)
        it += 1
        if _norm(r) <= rtol * bnorm:
            r = b - K @ x                                  # the recursion drifts: check truly
            if _norm(r) <= rtol * bnorm:
                converged = True
                break
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            note = f"stopped at the time limit {time_limit:g} s"
            break
        z = r if M is None else M(r)
        rz_new = _dot(r, z)
        p *= rz_new / rz
        p += z
        rz = rz_new
    if not converged and not note:
        note = f"not converged in {maxiter} iterations"
    energy = _dot(x, b)
    if len(terms) >= 2 * _HS_DELAY and energy > 0:
        energy_error = math.sqrt(max(sum(terms[-_HS_DELAY:]), 0.0) / energy)
    else:
        energy_error = float("nan")
    return _IterResult(x, it, converged, energy_error, note)


def _amg_preconditioner(K: sp.csr_matrix, near_null: np.ndarray, block: int = 2):
    """One smoothed-aggregation V-cycle as ``M(r)``, set up reproducibly.

    PyAMG estimates the prolongation smoother's spectral radius by a power iteration from
    ``numpy.random.rand`` (its docs: "set numpy.random.seed(..) ... for precise
    reproducibility"); the draw is made here from ``AMG_SETUP_SEED`` with the global state
    saved and restored, so the preconditioner, hence every PCG iterate, is bit-identical
    from run to run.  The cycle is walked here rather than through
    ``MultilevelSolver.aspreconditioner``, whose per-call residual norms go through BLAS
    (slow under a loaded thread pool).  ``block`` is the number of DOFs per joint (2 or 3):
    PyAMG aggregates joints as ``block x block`` BSR blocks; the near-null space is the
    rigid-body modes (in 3D up to three translations and three rotations).
    """
    import pyamg  # ~0.2 s to import: only when pcg runs

    A = K.tobsr(blocksize=(block, block)) if K.shape[0] % block == 0 else K.tocsr()
    state = np.random.get_state()
    np.random.seed(AMG_SETUP_SEED)
    try:
        ml = pyamg.smoothed_aggregation_solver(A, B=near_null, symmetry="symmetric",
                                               strength="symmetric", max_coarse=500,
                                               coarse_solver="splu")
    finally:
        np.random.set_state(state)
    levels = ml.levels
    last = len(levels) - 1

    def cycle(b: np.ndarray, lvl: int = 0) -> np.ndarray:
        level = levels[lvl]
        if lvl == last:
            return np.asarray(ml.coarse_solver(level.A, b)).reshape(b.shape)
        x = np.zeros_like(b)
        level.presmoother(level.A, x, b)
        x += level.P @ cycle(level.R @ (b - level.A @ x), lvl + 1)
        level.postsmoother(level.A, x, b)
        return x

    return cycle
