"""The linear elastic problem of a bar-joint framework: assembly and the one solve (model §4).

With overconstraints (``O_v > 0``) the displacement response of a contact
network no longer follows from bottom-up propagation: one minimises the
linear elastic energy

.. math::  E(u) = \\tfrac12 \\sum_b k_b\\,(\\delta l_b - \\varepsilon_b)^2,
           \\qquad \\delta l_b = d_b \\cdot (u_{b_1} - u_{b_0}),

over the displacements ``u`` of the free joints, with the boundary held (or
moved by a prescribed amount).  Here ``d_b`` is the unit vector from joint
``bonds[b, 0]`` to ``bonds[b, 1]`` (for the lattice: upper site -> lower
neighbour, model §4) and ``eps_b`` a rest-length change.  Writing
``δl = A u + δl_fixed`` with the *compatibility* (rigidity) matrix ``A``
(bonds × free DOFs), the minimiser solves

.. math::  K u = b, \\qquad K = A^T \\operatorname{diag}(k) A,
           \\qquad b = A^T \\operatorname{diag}(k)\\,(\\varepsilon - \\delta l_{\\rm fixed}).

Free DOFs are interleaved per joint: free joint ``f`` owns DOFs ``2f`` (x)
and ``2f + 1`` (y), free joints numbered in increasing joint index; in three
dimensions (``Framework.dim == 3``, model §9) it owns ``3f, 3f + 1, 3f + 2``
(x, y, z), and every shape ``(n, 2)`` below reads ``(n, 3)``.

Solvers (one entry, :func:`solve_elastic`):

``direct``
    Sparse Cholesky with a nested-dissection ordering (back-ends and the measurements
    behind the choice: :mod:`isostat.elastic.direct`).  Supernodal CHOLMOD on OpenBLAS
    (cvxopt's wheels, the ``isostat[elastic]`` extra) is ``auto``'s first choice, MKL
    PARDISO (:mod:`pypardiso`) the next; both are fed a *geometric* nested-dissection
    ordering computed here from the joint positions (:func:`nested_dissection_order`;
    in 2D with CAMD inside its leaves); from ``SPLIT_MIN_DOF`` DOFs the 2D CHOLMOD path
    factorises two halves and their interface in two threads
    (:func:`isostat.elastic._split.split_factorize`); cholespy (CHOLMOD on the reference
    BLAS, AMD order) is still used when it is all
    there is; SciPy's SuperLU (``splu``, minimum degree on ``K + K^T``, symmetric mode)
    is the always-present fallback.
``pcg``
    Conjugate gradients preconditioned by PyAMG smoothed aggregation with the
    rigid-body modes as near-null space (3 in 2D; in 3D the three translations and
    the rotations the periods allow).
``cg``
    Plain conjugate gradients, the paper's method, kept for comparison.
``dense``
    Dense eigen-decomposition of ``K`` (built from the dense compatibility
    matrix, independent of the sparse assembly kernel): the reference for
    small systems (at most ``DENSE_MAX_DOF`` DOFs).
``auto``
    ``direct`` when the factor fits comfortably in memory, else ``pcg``.
    (:func:`lattice_response` uses the exact engine for isostatic networks.)

The vocabulary and the exact-versus-elastic decision live in :mod:`isostat.elastic.solvers`;
the compatibility matrix, rigid-body modes and the Maxwell count in :mod:`isostat.elastic.linalg`.

Known zero modes
    An unpinned framework's rigid-body motions, and the x-translation of a
    ``Framework.slides_x`` framework (disks on a frictionless floor), are zero modes
    of ``K``: they are declared (:func:`isostat.elastic.linalg.declared_zero_modes`, or
    ``zero_modes=`` for more), held out of the solve by pinning one well-chosen DOF
    per mode (QR with column pivoting), projected out of the answer and reported
    in :attr:`ElasticSolution.zero_modes`.  A load with a component along a zero
    mode has no equilibrium: the residual says so.

Reproducibility: ``direct`` and ``dense`` are deterministic; ``cg`` and ``pcg`` are
bit-identical on repeated runs and across worker counts (fixed reduction order, fixed
AMG set-up seed; see :mod:`isostat.elastic.solvers`).

Near the isostatic limit ``K`` is exponentially ill-conditioned (its
smallest eigenvalue decays exponentially with the height), so every solution
carries a ``trusted`` flag: finite, relative residual ``<= rtol``, and a
forward-error estimate ``<= FORWARD_ERROR_TOL / FORWARD_ERROR_SAFETY`` (one step of iterative
refinement for ``direct``; the Hestenes–Stiefel energy-error estimate for the
CG family).  At ``O_v = 0`` :func:`lattice_response` also checks the elastic
answer against the exact engine.

Notes
-----
Measured on this project's 2-core machine (details in the issue-3 report):

* ``O_v = 0``, ``W = H``: the elastic solve matches the exact engine to
  ``<= 2e-7`` up to 150 x 150 on every seed tried; at 200 x 200 it holds for
  some seeds only (errors up to 3e-5), beyond 250 x 250 it fails (errors
  O(1) by 400 x 400).  The refinement estimate flags every such case.
* Least squares without ``K`` (LSMR on ``A``) squares nothing but converges
  slowly: ~10^4 iterations at 60 x 60, no convergence in 2·10^4 at 80 x 80.
* Exact propagation as a right preconditioner (LSQR on ``A A_0^{-1}``,
  ``A_0`` = the isostatic sub-network, i.e. the bottom-up engine) converges
  in about twice the number of overconstraints (16 iterations for 12, 660
  for 328) to 1e-12 accuracy: excellent when overconstraints are few, but
  ``~2 O_v N`` iterations do not scale to 10^6 sites.
* PyAMG smoothed aggregation needs ~500–1500 iterations at ``O_v = 0.02``
  (the near-isostatic network has many soft modes besides the rigid-body
  ones) and each V-cycle costs ~40 matrix-vector products, so plain CG is
  faster than ``pcg`` here; the sparse direct factorisation wins by far.

References
----------
C. F. Moukarzel (1998), §4 (the conjugate-gradient solution and the
cross-check against the exact solver at ``O_v = 0``); §3 (stresses are
uncorrelated on isostatic networks); model §4.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg
import scipy.sparse as sp

from isostat._validate import check_choice, check_int, check_real
from isostat.elastic._split import SPLIT_MIN_DOF, split_factorize
from isostat.elastic.direct import (_available_memory, _factorize, estimated_factor_bytes,
                                    fill_reducing_order, quiet_stdout)
from isostat.elastic.framework import Framework
from isostat.elastic.krylov import _amg_preconditioner, _cg, _norm
from isostat.elastic.linalg import (FloppyNetworkError, compatibility_matrix, declared_zero_modes,
                                    free_numbering, maxwell_count, numerical_rank_tolerance,
                                    rigid_body_modes)
from isostat.elastic.solvers import (DIRECT_BACKENDS, ELASTIC_METHODS, ORDERED_BACKENDS,
                                     DirectBackend, ElasticMethod, choose_direct_backend)

__all__ = [
    "Method", "DENSE_MAX_DOF", "FORWARD_ERROR_TOL", "FORWARD_ERROR_SAFETY",
    "ElasticSystem", "ElasticSolution", "assemble", "stiffness_matrix", "load_vector",
    "bond_elongations", "bond_force_changes", "solve_elastic",
]

#: The elastic methods (:data:`isostat.elastic.solvers.ELASTIC_METHODS`).
Method = ElasticMethod
#: ``method="dense"`` refuses systems with more free DOFs than this (O(n^3) time, O(n^2) memory).
DENSE_MAX_DOF = 6000

#: A solution is trusted only if its relative forward error is believed below this.
FORWARD_ERROR_TOL = 1e-6
#: The forward-error estimates must be this far below FORWARD_ERROR_TOL: measured at
#: O_v = 0 against the exact engine, one-step refinement under-estimates the true error
#: of an ill-conditioned solve by up to ~10x.
FORWARD_ERROR_SAFETY = 100.0


# --------------------------------------------------------------------------------------
# assembly
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ElasticSystem:
    """The assembled linear-elastic problem of a framework.

    Attributes
    ----------
    framework : Framework
    free_joints : ndarray, shape (n_free,), int64
        Joint index of every free joint; free joint ``f`` owns DOFs ``d f … d f + d - 1``.
    joint_dof : ndarray, shape (n,), int64
        Free-joint number of every joint, ``-1`` for fixed joints.
    unit : ndarray, shape (m, d)
        Unit bond vectors ``d_b`` (from ``bonds[:, 0]`` to ``bonds[:, 1]``, minimum image).
    K : scipy.sparse.csr_matrix, shape (d n_free, d n_free)
        Stiffness ``A^T diag(k) A``; symmetric positive semi-definite.
    """

    framework: Framework
    free_joints: np.ndarray
    joint_dof: np.ndarray
    unit: np.ndarray
    K: sp.csr_matrix

    @property
    def n_dof(self) -> int:
        return self.framework.dim * len(self.free_joints)


@numba.njit(cache=True, fastmath=False)
def _bond_terms_2d(positions, bonds, joint_dof, k, period_x, period_y):  # pragma: no cover
    """One pass over the bonds of a 2D framework: ``(unit (m, 2), fa, fb, kxx, kxy, kyy,
    ok)``, the same numbers as :meth:`Framework.unit_vectors` (minimum image by ``rint``,
    ``hypot``, one division per component) and ``k u_r u_c`` multiplied left to right as
    NumPy's ``k * unit[:, r] * unit[:, c]``; ``ok`` is False when a bond has length zero.
    A period of 0 means none."""
    m = bonds.shape[0]
    unit = np.empty((m, 2))
    fa = np.empty(m, dtype=np.int64)
    fb = np.empty(m, dtype=np.int64)
    kxx = np.empty(m)
    kxy = np.empty(m)
    kyy = np.empty(m)
    ok = True
    for e in range(m):
        a = bonds[e, 0]
        b = bonds[e, 1]
        v0 = positions[b, 0] - positions[a, 0]
        v1 = positions[b, 1] - positions[a, 1]
        if period_x != 0.0:
            v0 -= period_x * np.rint(v0 / period_x)
        if period_y != 0.0:
            v1 -= period_y * np.rint(v1 / period_y)
        length = np.hypot(v0, v1)
        if length == 0.0:
            ok = False                  # refused by the caller
            length = np.nan
        u0 = v0 / length
        u1 = v1 / length
        unit[e, 0] = u0
        unit[e, 1] = u1
        fa[e] = joint_dof[a]
        fb[e] = joint_dof[b]
        ke = k[e]
        kxx[e] = ke * u0 * u0
        kxy[e] = ke * u0 * u1
        kyy[e] = ke * u1 * u1
    return unit, fa, fb, kxx, kxy, kyy, ok


@numba.njit(cache=True, fastmath=False)
def _assemble_kernel(n_free, fa, fb, kxx, kxy, kyy):  # pragma: no cover - compiled
    """CSR of K directly from the bonds (2x2 blocks per joint pair, duplicates merged)."""
    m = fa.shape[0]
    diag = np.zeros((n_free, 3))
    deg = np.zeros(n_free + 1, dtype=np.int64)
    for e in range(m):
        a = fa[e]
        b = fb[e]
        if a >= 0:
            diag[a, 0] += kxx[e]
            diag[a, 1] += kxy[e]
            diag[a, 2] += kyy[e]
        if b >= 0:
            diag[b, 0] += kxx[e]
            diag[b, 1] += kxy[e]
            diag[b, 2] += kyy[e]
        if a >= 0 and b >= 0:
            deg[a + 1] += 1
            deg[b + 1] += 1
    for f in range(n_free):
        deg[f + 1] += deg[f]
    nbr = np.empty(deg[n_free], dtype=np.int64)
    nbe = np.empty(deg[n_free], dtype=np.int64)
    fill = deg[:-1].copy()
    for e in range(m):
        a = fa[e]
        b = fb[e]
        if a >= 0 and b >= 0:
            nbr[fill[a]] = b
            nbe[fill[a]] = e
            fill[a] += 1
            nbr[fill[b]] = a
            nbe[fill[b]] = e
            fill[b] += 1
    # pass 1: sort each joint's neighbours, count distinct block columns (+ diagonal)
    nblock = np.empty(n_free, dtype=np.int64)
    for f in range(n_free):
        s, t = deg[f], deg[f + 1]
        # insertion sort: a lattice joint has at most six neighbours
        for j in range(s + 1, t):
            key = nbr[j]
            kb = nbe[j]
            q = j - 1
            while q >= s and nbr[q] > key:
                nbr[q + 1] = nbr[q]
                nbe[q + 1] = nbe[q]
                q -= 1
            nbr[q + 1] = key
            nbe[q + 1] = kb
        cnt = 1
        prev = -1
        for j in range(s, t):
            if nbr[j] != prev:
                cnt += 1
                prev = nbr[j]
        nblock[f] = cnt
    indptr = np.empty(2 * n_free + 1, dtype=np.int64)
    indptr[0] = 0
    for f in range(n_free):
        w = 2 * nblock[f]
        indptr[2 * f + 1] = indptr[2 * f] + w
        indptr[2 * f + 2] = indptr[2 * f + 1] + w
    nnz = indptr[2 * n_free]
    indices = np.empty(nnz, dtype=np.int32)
    data = np.empty(nnz)
    # pass 2: fill rows 2f, 2f+1 in increasing block-column order
    for f in range(n_free):
        s, t = deg[f], deg[f + 1]
        p0 = indptr[2 * f]
        p1 = indptr[2 * f + 1]
        diag_done = False
        j = s
        while j < t or not diag_done:
            if j < t and (diag_done or nbr[j] < f):
                g = nbr[j]
                xx = 0.0
                xy = 0.0
                yy = 0.0
                while j < t and nbr[j] == g:
                    e = nbe[j]
                    xx -= kxx[e]
                    xy -= kxy[e]
                    yy -= kyy[e]
                    j += 1
            else:
                g = f
                xx = diag[f, 0]
                xy = diag[f, 1]
                yy = diag[f, 2]
                diag_done = True
            indices[p0] = 2 * g
            indices[p0 + 1] = 2 * g + 1
            data[p0] = xx
            data[p0 + 1] = xy
            indices[p1] = 2 * g
            indices[p1 + 1] = 2 * g + 1
            data[p1] = xy
            data[p1 + 1] = yy
            p0 += 2
            p1 += 2
    return indptr, indices, data


@numba.njit(cache=True, fastmath=False)
def _assemble_kernel_3d(n_free, fa, fb, kc):  # pragma: no cover - compiled
    """CSR of K in 3D directly from the bonds: 3x3 blocks per joint pair, duplicates merged.

    ``kc`` (m, 6) holds the six independent entries of ``k_b d_b d_b^T`` in the order
    ``xx, xy, xz, yy, yz, zz`` (entry ``(r, c)``, ``r <= c``, at ``3 r - r (r - 1) / 2 + c - r``).
    The same two passes as :func:`_assemble_kernel`, block size 3.
    """
    m = fa.shape[0]
    diag = np.zeros((n_free, 6))
    deg = np.zeros(n_free + 1, dtype=np.int64)
    for e in range(m):
        a = fa[e]
        b = fb[e]
        if a >= 0:
            for q in range(6):
                diag[a, q] += kc[e, q]
        if b >= 0:
            for q in range(6):
                diag[b, q] += kc[e, q]
        if a >= 0 and b >= 0:
            deg[a + 1] += 1
            deg[b + 1] += 1
    for f in range(n_free):
        deg[f + 1] += deg[f]
    nbr = np.empty(deg[n_free], dtype=np.int64)
    nbe = np.empty(deg[n_free], dtype=np.int64)
    fill = deg[:-1].copy()
    for e in range(m):
        a = fa[e]
        b = fb[e]
        if a >= 0 and b >= 0:
            nbr[fill[a]] = b
            nbe[fill[a]] = e
            fill[a] += 1
            nbr[fill[b]] = a
            nbe[fill[b]] = e
            fill[b] += 1
    nblock = np.empty(n_free, dtype=np.int64)
    for f in range(n_free):
        s, t = deg[f], deg[f + 1]
        for j in range(s + 1, t):       # insertion sort: a pile joint has at most ten neighbours
            key = nbr[j]
            kb = nbe[j]
            q = j - 1
            while q >= s and nbr[q] > key:
                nbr[q + 1] = nbr[q]
                nbe[q + 1] = nbe[q]
                q -= 1
            nbr[q + 1] = key
            nbe[q + 1] = kb
        cnt = 1
        prev = -1
        for j in range(s, t):
            if nbr[j] != prev:
                cnt += 1
                prev = nbr[j]
        nblock[f] = cnt
    indptr = np.empty(3 * n_free + 1, dtype=np.int64)
    indptr[0] = 0
    for f in range(n_free):
        w = 3 * nblock[f]
        for r in range(3):
            indptr[3 * f + r + 1] = indptr[3 * f + r] + w
    nnz = indptr[3 * n_free]
    indices = np.empty(nnz, dtype=np.int32)
    data = np.empty(nnz)
    blk = np.empty(6)
    for f in range(n_free):
        s, t = deg[f], deg[f + 1]
        p0 = indptr[3 * f]
        w = indptr[3 * f + 1] - p0
        diag_done = False
        j = s
        while j < t or not diag_done:
            if j < t and (diag_done or nbr[j] < f):
                g = nbr[j]
                for q in range(6):
                    blk[q] = 0.0
                while j < t and nbr[j] == g:
                    e = nbe[j]
                    for q in range(6):
                        blk[q] -= kc[e, q]
                    j += 1
            else:
                g = f
                for q in range(6):
                    blk[q] = diag[f, q]
                diag_done = True
            for r in range(3):
                for c in range(3):
                    lo = min(r, c)
                    indices[p0 + r * w + c] = 3 * g + c
                    data[p0 + r * w + c] = blk[3 * lo - lo * (lo - 1) // 2 + abs(c - r)]
            p0 += 3
    return indptr, indices, data


def assemble(framework: Framework) -> ElasticSystem:
    """Assemble the stiffness matrix ``K = A^T diag(k) A`` of a framework (vectorised).

    Each bond contributes the ``d x d`` block ``k_b d_b d_b^T`` to its free
    endpoints' diagonal blocks and ``-k_b d_b d_b^T`` to the off-diagonal block
    between them; a compiled kernel writes the CSR arrays directly (no Python
    loop over bonds, no COO intermediate).  In 3D the block has six independent
    components (``xx, xy, xz, yy, yz, zz``).  In 2D the unit vectors, the bonds' DOF
    numbers and ``k_b d_b d_b^T`` come from one compiled pass over the bonds
    (:func:`_bond_terms_2d`, issue 27 part 1) with the operations of
    :meth:`Framework.unit_vectors` and NumPy's products in their order: the same bits
    (``tests/elastic/test_assemble_bits.py``; figures in :mod:`isostat.lattice.solve`).

    Parameters
    ----------
    framework : Framework
        Any bar-joint framework, 2D or 3D; fixed joints carry no DOFs.

    Returns
    -------
    ElasticSystem

    Examples
    --------
    >>> import numpy as np
    >>> fw = Framework(np.array([[0., 0.], [1., 0.], [0., 1.]]),
    ...                np.array([[0, 1], [0, 2], [1, 2]]), fixed=np.array([False, True, True]))
    >>> assemble(fw).K.toarray()
    array([[1., 0.],
           [0., 1.]])
    """
    free_joints, joint_dof = free_numbering(framework)
    d = framework.dim
    k = framework.stiffness
    if d == 2:
        # unit vectors, DOF numbers and k d d^T in one compiled pass (the same bits as
        # Framework.unit_vectors and the products below: tests/elastic/test_assemble_bits.py)
        unit, fa, fb, kxx, kxy, kyy, ok = _bond_terms_2d(
            framework.positions, framework.bonds, joint_dof, k,
            float(framework.period_x or 0.0), float(framework.period_y or 0.0))
        if not ok:
            raise ValueError("a bond joins two joints at the same position")
        indptr, indices, data = _assemble_kernel(len(free_joints), fa, fb, kxx, kxy, kyy)
        del fa, fb, kxx, kxy, kyy
    else:
        unit = framework.unit_vectors() if framework.n_bonds else np.zeros((0, d))
        fa = joint_dof[framework.bonds[:, 0]]
        fb = joint_dof[framework.bonds[:, 1]]
        kc = np.column_stack([k * unit[:, r] * unit[:, c]
                              for r, c in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))])
        indptr, indices, data = _assemble_kernel_3d(len(free_joints), fa, fb,
                                                    np.ascontiguousarray(kc))
    n_dof = d * len(free_joints)
    if indptr[-1] < 2**31 - 1:
        indptr = indptr.astype(np.int32)
    else:  # pragma: no cover - beyond ~ 200 M nonzeros
        indices = indices.astype(np.int64)
    K = sp.csr_matrix((data, indices, indptr), shape=(n_dof, n_dof))
    K.has_sorted_indices = True
    return ElasticSystem(framework, free_joints, joint_dof, unit, K)


def stiffness_matrix(framework: Framework) -> sp.csr_matrix:
    """``K = A^T diag(k) A`` restricted to free DOFs, shape (d n_free, d n_free)."""
    return assemble(framework).K


def _check_displacement_field(name: str, value, n: int, d: int = 2) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n, d):
        raise ValueError(f"{name} must have shape ({n}, {d}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _checked_perturbation(framework: Framework, boundary_displacement, rest_length_change
                          ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(ub, eps)`` as float64 arrays (None where not given), shapes and values checked."""
    m = framework.n_bonds
    eps = ub = None
    if rest_length_change is not None:
        eps = np.asarray(rest_length_change, dtype=np.float64)
        if eps.shape != (m,):
            raise ValueError(f"rest_length_change must have shape ({m},), got {eps.shape}")
        if not np.all(np.isfinite(eps)):
            raise ValueError("rest_length_change must be finite")
    if boundary_displacement is not None:
        ub = _check_displacement_field("boundary_displacement", boundary_displacement,
                                       framework.n_joints, framework.dim)
        if np.any(ub[~framework.fixed] != 0):
            raise ValueError("boundary_displacement must be zero on free joints "
                             "(it prescribes the motion of fixed joints only)")
    return ub, eps


def _bond_mismatch(framework: Framework, unit: np.ndarray, boundary_displacement,
                   rest_length_change) -> np.ndarray:
    """``e = eps - δl_fixed``, shape (m,): what the free DOFs must make up, bond by bond."""
    ub, eps = _checked_perturbation(framework, boundary_displacement, rest_length_change)
    e = np.zeros(framework.n_bonds)
    if eps is not None:
        e += eps
    if ub is not None:
        # only the bonds at a moved joint change length (the paper's shift moves one site);
        # the others would add -0.0
        moved = np.any(ub != 0, axis=1)
        bonds = framework.bonds
        at = np.flatnonzero(moved[bonds[:, 0]] | moved[bonds[:, 1]])
        e[at] -= np.einsum("ij,ij->i", unit[at], ub[bonds[at, 1]] - ub[bonds[at, 0]])
    return e


def _force_vector(system: ElasticSystem, ke: np.ndarray) -> np.ndarray:
    """``A^T w`` for a bond vector ``w``, shape (d n_free,), without forming ``A``."""
    fw = system.framework
    nf = len(system.free_joints)
    d = fw.dim
    out = np.zeros(d * nf)
    # bonds with w = 0 add nothing (bincount sums in bond order either way: same bits)
    live = np.flatnonzero(ke)
    bonds, unit, ke = fw.bonds[live], system.unit[live], ke[live]
    for col, sgn in ((1, 1.0), (0, -1.0)):
        f = system.joint_dof[bonds[:, col]]
        keep = f >= 0
        for c in range(d):
            out[c::d] += sgn * np.bincount(f[keep], weights=ke[keep] * unit[keep, c],
                                           minlength=nf)
    return out


def load_vector(framework: Framework, boundary_displacement=None, rest_length_change=None,
                *, system: ElasticSystem | None = None) -> np.ndarray:
    """Right-hand side ``b = A^T diag(k) (eps - δl_fixed)``, shape (d n_free,).

    Parameters
    ----------
    framework : Framework
    boundary_displacement : ndarray, shape (n, d), optional
        Prescribed displacement of the fixed joints (zero on free joints); e.g. the
        paper's perturbation moves one boundary site by ``(0, 1)``.
    rest_length_change : ndarray, shape (m,), optional
        Rest-length change ``eps_b`` of every bond (a bond stretch).
    system : ElasticSystem, optional
        A previously assembled system of the same framework (saves the unit vectors).
    """
    if system is None:
        system = _numbering_only(framework)
    e = _bond_mismatch(framework, system.unit, boundary_displacement, rest_length_change)
    return _force_vector(system, framework.stiffness * e)


def _numbering_only(framework: Framework) -> ElasticSystem:
    free_joints, joint_dof = free_numbering(framework)
    unit = framework.unit_vectors() if framework.n_bonds else np.zeros((0, framework.dim))
    return ElasticSystem(framework, free_joints, joint_dof, unit, None)  # type: ignore[arg-type]


def bond_elongations(framework: Framework, displacements: np.ndarray) -> np.ndarray:
    """Length change ``δl_b = d_b · (u_{b1} - u_{b0})`` of every bond, shape (m,).

    ``displacements`` has shape (n, d) over **all** joints (fixed ones included).
    """
    u = _check_displacement_field("displacements", displacements, framework.n_joints,
                                  framework.dim)
    unit = framework.unit_vectors()
    return np.einsum("ij,ij->i", unit, u[framework.bonds[:, 1]] - u[framework.bonds[:, 0]])


def bond_force_changes(framework: Framework, displacements: np.ndarray,
                       rest_length_change=None) -> np.ndarray:
    """Change of every bond force, **compression positive** (model §3), shape (m,).

    ``δf_b = k_b (eps_b - δl_b)``: a bond prevented from reaching its new rest
    length pushes its ends apart.
    """
    dl = bond_elongations(framework, displacements)
    eps = 0.0 if rest_length_change is None else np.asarray(rest_length_change, dtype=float)
    return framework.stiffness * (eps - dl)


def _check_not_floppy(framework: Framework) -> None:
    count = maxwell_count(framework).constraining_excess
    fw = framework
    if count < 0:
        need = fw.n_bonds - count
        raise FloppyNetworkError(
            f"network is floppy: Maxwell count {count} < 0 ({fw.n_bonds} bonds, {need} needed to "
            f"constrain {int((~fw.fixed).sum())} free joints); it has at least {-count} floppy "
            "mode(s), so the elastic problem has no unique solution")
    free = ~fw.fixed
    deg = np.bincount(fw.bonds.ravel(), minlength=fw.n_joints)
    low = np.flatnonzero(free & (deg < fw.dim))
    if len(low) and fw.n_joints > 1:
        raise FloppyNetworkError(
            f"network is floppy: {len(low)} free joint(s) have fewer than {fw.dim} bonds "
            f"(first: joint {int(low[0])}), each a floppy mode")

#: auto: use ``direct`` while the estimated factor needs at most this share of free memory.
_DIRECT_MEMORY_SHARE = 0.5


# --------------------------------------------------------------------------------------
# the one entry point
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ElasticSolution:
    """Result of :func:`solve_elastic`.

    Attributes
    ----------
    displacements : ndarray, shape (n, d)
        Displacement of every joint (the prescribed one on fixed joints), units of the
        bond length per unit perturbation.
    residual : float
        ``||K u - b|| / ||b||`` over the free DOFs (0 when ``b = 0``).
    forward_error : float
        Estimated relative error of ``u``: the size of one step of iterative refinement
        (``direct``), the Hestenes–Stiefel energy-norm estimate (``cg``/``pcg``),
        ``eps * cond(K)`` on the complement of the zero modes (``dense``); ``nan`` where
        none is available.
    iterations : int
        Krylov iterations (0 for ``direct`` and ``dense``; refinement steps not counted).
    converged : bool
        The solver reached ``rtol`` (always True for a completed factorisation).
    method : str
        What ran, e.g. ``"direct:pardiso"``, ``"pcg"``, ``"cg"``, ``"dense"``.
    seconds : float
        Wall time of the whole call (assembly included).
    trusted : bool
        Finite, ``residual <= rtol`` and
        ``forward_error * FORWARD_ERROR_SAFETY <= FORWARD_ERROR_TOL``.
    reason : str
        Why ``trusted`` is what it is (and notes such as a Cholesky fallback).
    zero_modes : ndarray, shape (k, n, d) or None
        Orthonormal known zero modes (rigid motions of an unpinned framework, the floor's
        x-translation of a ``slides_x`` one, and any passed in): the solution is
        orthogonal to them.  None when the boundary pins everything.
    n_dof : int
        Number of free DOFs.
    backend : str
        The direct back-end that factorised ``K`` (``"cholmod"``, ``"pardiso"``, ``"cholespy"``,
        ``"superlu"``), ``"lapack"`` for ``dense``, ``""`` for the Krylov methods.
    """

    displacements: np.ndarray
    residual: float
    forward_error: float
    iterations: int
    converged: bool
    method: str
    seconds: float
    trusted: bool
    reason: str
    zero_modes: np.ndarray | None
    n_dof: int
    backend: str = ""


def _zero_mode_basis(framework: Framework, system: ElasticSystem, extra) -> np.ndarray | None:
    """Declared plus extra zero modes, orthonormal over all joints, shape (k, n, d)."""
    modes = [] if (d := declared_zero_modes(framework)) is None else [d]
    if extra is not None:
        z = np.asarray(extra, dtype=np.float64)
        if z.ndim == 2:
            z = z[None]
        if z.ndim != 3 or z.shape[1:] != (framework.n_joints, framework.dim):
            raise ValueError(f"zero_modes must have shape (k, {framework.n_joints}, "
                             f"{framework.dim}), got {z.shape}")
        if not np.all(np.isfinite(z)) or np.any(z[:, framework.fixed] != 0):
            raise ValueError("zero_modes must be finite and zero on fixed joints")
        zf = z[:, system.free_joints].reshape(len(z), -1)
        scale = np.linalg.norm(zf, axis=1)
        if np.any(scale == 0):
            raise ValueError("zero_modes must be non-zero")
        kz = system.K @ (zf / scale[:, None]).T
        knorm = abs(system.K).sum(axis=1).max() if system.K.nnz else 0.0
        if np.abs(kz).max() > 1e3 * np.finfo(float).eps * max(knorm, 1.0) * np.sqrt(
                system.n_dof):
            raise ValueError("zero_modes must be zero modes of K (K z = 0): "
                             f"max |K z| = {np.abs(kz).max():.3g} for unit z")
        modes.append(z)
    if not modes:
        return None
    Z = np.concatenate(modes)
    flat = Z.reshape(len(Z), -1)
    u, s, vt = np.linalg.svd(flat, full_matrices=False)
    keep = s > numerical_rank_tolerance(s, flat.shape)
    return vt[keep].reshape(-1, framework.n_joints, framework.dim)


def _pin_dofs(Z: np.ndarray, system: ElasticSystem) -> np.ndarray:
    """One free DOF per zero mode to hold, chosen by QR with column pivoting so that the
    modes restricted to them are well conditioned (then ``K`` without them is definite)."""
    zf = Z[:, system.free_joints].reshape(len(Z), -1)
    _, _, piv = scipy.linalg.qr(zf, pivoting=True, mode="economic")
    return np.sort(piv[: len(Z)])


def _dense_solve(system: ElasticSystem, b: np.ndarray, n_zero: int, notes: list
                 ) -> tuple[np.ndarray, float]:
    """Reference: ``K = A^T diag(k) A`` from the dense compatibility matrix, eigh, the
    ``n_zero`` declared zero modes' eigenvalues dropped.  Returns ``(x, eps * cond)``."""
    fw = system.framework
    A = compatibility_matrix(fw).toarray()
    K = A.T @ (fw.stiffness[:, None] * A)
    lam, V = np.linalg.eigh(K)
    sv = np.sqrt(np.clip(lam, 0.0, None))
    tol = numerical_rank_tolerance(sv, A.shape)
    zero = sv <= tol
    if zero.sum() > n_zero:
        raise FloppyNetworkError(
            f"stiffness matrix has {int(zero.sum())} zero eigenvalue(s) (numerical rank "
            f"threshold {tol:.3g} on sqrt(lambda)) but {n_zero} declared zero mode(s): the "
            "network is floppy")
    if zero.sum() < n_zero:
        notes.append(f"dense: {n_zero} zero mode(s) declared, only {int(zero.sum())} found")
    order = np.argsort(sv)
    live = np.ones(len(lam), dtype=bool)
    live[order[:n_zero]] = False
    x = V[:, live] @ ((V[:, live].T @ b) / lam[live]) if live.any() else np.zeros_like(b)
    lam_live = lam[live]
    fwd = (np.finfo(float).eps * lam_live.max() / lam_live.min()) if live.any() else 0.0
    return x, float(fwd)


def solve_elastic(framework: Framework, *, boundary_displacement=None, rest_length_change=None,
                  loads=None, method: Method = "auto", rtol: float = 1e-10,
                  maxiter: int | None = None, time_limit: float | None = None,
                  backend: DirectBackend = "auto", system: ElasticSystem | None = None,
                  zero_modes=None) -> ElasticSolution:
    """Linear elastic response of a framework to boundary motion, rest-length changes and loads.

    Minimises ``E = 1/2 sum_b k_b (δl_b - eps_b)^2 - sum_j F_j · u_j`` over the free
    joints' displacements (model §4), i.e. solves ``K u = b``.  The one elastic solve of
    the package.

    Parameters
    ----------
    framework : Framework
        Any bar-joint framework (e.g. ``ContactNetwork.framework()``), of dimension
        ``d = framework.dim`` (2 or 3).
    boundary_displacement : ndarray, shape (n, d), optional
        Prescribed displacement of the fixed joints (zero on free joints).
    rest_length_change : ndarray, shape (m,), optional
        Rest-length change ``eps_b`` of every bond.
    loads : ndarray, shape (n, d), optional
        External force ``F_j`` on every joint (units of ``k`` times length; ignored on
        fixed joints), e.g. the grain weights ``(0, -w)``.  Bar forces follow from
        :func:`bond_force_changes`.
    method : {"auto", "direct", "pcg", "cg", "dense"}
        See the module docstring.  ``auto`` = ``direct`` unless the estimated factor
        exceeds half the available memory, then ``pcg``; ``dense`` is the reference for
        small systems (``<= DENSE_MAX_DOF`` DOFs).
    rtol : float
        Target relative residual ``||K u - b|| / ||b||``, in (0, 1).
    maxiter : int, optional
        Iteration cap of the Krylov methods (default ``max(1000, 10 n_dof)``).
    time_limit : float, optional
        Wall-time cap (s) of the Krylov methods; stopping early gives ``converged=False``.
    backend : {"auto", "cholmod", "pardiso", "cholespy", "superlu"}
        Factorisation used by ``direct`` (``auto``: :func:`isostat.elastic.solvers.choose_direct_backend`).
    system : ElasticSystem, optional
        A previously assembled system of the same framework (reuses ``K``).
    zero_modes : ndarray, shape (k, n, d), optional
        Known zero modes of ``K`` beyond the framework's declared ones
        (:func:`isostat.elastic.linalg.declared_zero_modes`); zero on fixed joints.  All are
        projected out of the solution and reported.

    Returns
    -------
    ElasticSolution

    Raises
    ------
    FloppyNetworkError
        Negative Maxwell count, a free joint with fewer than ``d`` bonds, or an
        exactly singular stiffness matrix.
    UnsupportedValueError
        ``method`` or ``backend`` outside its set.
    ValueError
        Bad arguments (named, with the allowed range).

    References
    ----------
    Moukarzel (1998) §4 ("linear elasticity ... by means of a conjugate gradient solver").

    Examples
    --------
    >>> import numpy as np
    >>> fw = Framework(np.array([[0., 0.], [1., 0.], [0.5, 1.]]),
    ...                np.array([[2, 0], [2, 1]]), fixed=np.array([True, True, False]))
    >>> sol = solve_elastic(fw, rest_length_change=np.array([1.0, 1.0]), method="direct")
    >>> bool(sol.trusted), float(np.round(sol.displacements[2, 1], 6))
    (True, 1.118034)
    """
    t0 = time.perf_counter()
    method = check_choice("method", method, ELASTIC_METHODS)
    backend = check_choice("backend", backend, DIRECT_BACKENDS)
    rtol = check_real("rtol", rtol, minimum=0.0, maximum=1.0, strict_minimum=True)
    if maxiter is not None:
        maxiter = check_int("maxiter", maxiter, minimum=1)
    if time_limit is not None:
        time_limit = check_real("time_limit", time_limit, minimum=0.0, strict_minimum=True)
    if system is not None and system.framework is not framework:
        raise ValueError("system was assembled for a different framework")
    n, d = framework.n_joints, framework.dim
    F = None if loads is None else _check_displacement_field("loads", loads, n, d)
    if system is None:
        # validate the perturbation shapes before assembling anything
        _checked_perturbation(framework, boundary_displacement, rest_length_change)
    _check_not_floppy(framework)
    assembled_here = system is None
    if system is None:
        system = assemble(framework)
    if method == "dense" and system.n_dof > DENSE_MAX_DOF:
        raise ValueError(f"method 'dense' is a reference for small systems: {system.n_dof} "
                         f"DOFs > DENSE_MAX_DOF = {DENSE_MAX_DOF}")
    b = load_vector(framework, boundary_displacement, rest_length_change, system=system)
    if F is not None:
        b = b + F[system.free_joints].reshape(-1)
    if assembled_here:
        # nothing below reads the unit vectors or the joints' DOF numbers (d x m doubles and
        # n int64: 0.15 GiB at 2000^2; the system is not returned): freed before the
        # factorisation, which then reuses that memory
        system = ElasticSystem(framework, system.free_joints, np.zeros(0, dtype=np.int64),
                               np.zeros((0, d)), system.K)
    Z = _zero_mode_basis(framework, system, zero_modes)
    K = system.K
    keep = None
    b_solve = b
    bnorm = _norm(b)
    notes: list[str] = []
    if Z is not None:
        zf = Z[:, system.free_joints].reshape(len(Z), -1)
        load_along = float(np.abs(zf @ b).max()) if bnorm > 0 else 0.0
        if load_along > 1e3 * np.finfo(float).eps * bnorm * np.sqrt(len(b)):
            notes.append(f"the load has a component {load_along:.3g} along a declared zero "
                         "mode: no equilibrium exists")
        if method != "dense":
            keep = np.ones(system.n_dof, dtype=bool)
            keep[_pin_dofs(Z, system)] = False
            K = K[keep][:, keep].tocsr()
            b_solve = b[keep]
    iterations, converged, fwd = 0, True, float("nan")
    if method == "auto":
        fits = (estimated_factor_bytes(len(b_solve), dim=d)
                <= _DIRECT_MEMORY_SHARE * _available_memory())
        method = "direct" if fits else "pcg"
        if not fits:
            notes.append("auto chose pcg: the direct factor would not fit in memory")
    if maxiter is None:
        maxiter = max(1000, 10 * len(b_solve))
    used, used_backend = method, ""
    rnorm = None                    # ||K x - b|| of the answer, where the solve measured it
    if bnorm == 0.0:
        x = np.zeros_like(b_solve)
    elif method == "dense":
        x, fwd = _dense_solve(system, b, 0 if Z is None else len(Z), notes)
        used_backend = "lapack"
    elif method == "direct":
        x, fwd, used, used_backend, rnorm = _direct_solve(framework, system, K, b_solve,
                                                          backend, keep is None, notes)
    else:  # cg, pcg
        M = None
        if method == "pcg":
            nn = rigid_body_modes(framework, restrict_to_free=True)[:, ~framework.fixed]
            B = nn.reshape(len(nn), -1).T
            if keep is not None:
                B = B[keep]
            M = _amg_preconditioner(K, np.ascontiguousarray(B), block=d)
        res = _cg(K, b_solve, rtol, maxiter, time_limit, M)
        x, iterations, converged, fwd = res.x, res.iterations, res.converged, res.energy_error
        if res.note:
            notes.append(res.note)
    full = np.zeros(system.n_dof)
    if keep is None:
        full[:] = x
    else:
        full[keep] = x
    u = np.zeros((n, d)) if boundary_displacement is None else np.array(
        boundary_displacement, dtype=np.float64)
    u[system.free_joints] = full.reshape(-1, d)
    if Z is not None:
        coeff = np.einsum("kij,ij->k", Z, u)
        u = u - np.einsum("k,kij->ij", coeff, Z)
        full = u[system.free_joints].reshape(-1)
    if rnorm is not None and keep is None and Z is None:
        # full is the solve's x and K system.K: its ||b - K x|| is ||K x - b|| bit for bit
        # (a - b = -(b - a) exactly), one sparse product fewer
        residual = rnorm / bnorm
    else:
        residual = _norm(system.K @ full - b) / bnorm if bnorm > 0 else 0.0
    trusted, reason = _judge(u, residual, fwd, converged, rtol, notes)
    return ElasticSolution(u, residual, fwd, iterations, bool(converged), used,
                           time.perf_counter() - t0, trusted, reason, Z, system.n_dof,
                           used_backend)


def _direct_solve(framework: Framework, system: ElasticSystem, K: sp.csr_matrix,
                  b: np.ndarray, backend: str, ordered: bool, notes: list
                  ) -> tuple[np.ndarray, float, str, str, float]:
    """Factorise, solve, one step of iterative refinement: ``(x, forward error, method,
    backend, ||b - K x||)``.  ``ordered``: ``K`` is the system's own (no DOF pinned), so the
    geometric order applies.  fd 1 is diverted to stderr throughout (:func:`quiet_stdout`)."""
    d = framework.dim
    order = None
    if backend == "auto":
        backend = choose_direct_backend(len(b))
    with quiet_stdout():
        factor = None
        if ordered and d == 2 and backend == "cholmod" and len(b) >= SPLIT_MIN_DOF:
            # two halves and their interface in two threads (_split.split_factorize)
            factor = split_factorize(K, framework.positions[system.free_joints],
                                     framework.period_x, notes)
        if factor is None and ordered and backend in ORDERED_BACKENDS:
            # 2D dissects with the x period only (as it always has); 3D wraps both lateral
            # periods; cholmod in 2D: dissection + CAMD (direct.fill_reducing_order)
            order = fill_reducing_order(framework.positions[system.free_joints], system.K,
                                        backend, framework.period_x,
                                        period_y=framework.period_y if d == 3 else None)
        if factor is None:
            factor = _factorize(K, backend, order)
        del order
        notes += factor.notes
        if factor.perturbed_pivots:
            notes.append(f"{factor.perturbed_pivots} pivot(s) perturbed: K numerically singular")
        x = factor.solve(b)
        r = b - K @ x
        dx = factor.solve(r)                       # one step of iterative refinement
        factor.free()
    xnorm = _norm(x)
    fwd = _norm(dx) / xnorm if xnorm > 0 else float("nan")
    x2 = x + dx
    rnorm = _norm(r)
    r2 = b - K @ x2
    rnorm2 = _norm(r2)
    del r, r2, dx
    if rnorm2 <= rnorm:
        x, rnorm = x2, rnorm2
    return x, fwd, f"direct:{factor.backend}", factor.backend, rnorm


def _judge(u, residual, fwd, converged, rtol, notes) -> tuple[bool, str]:
    tail = ("; " + "; ".join(notes)) if notes else ""
    if not np.all(np.isfinite(u)):
        return False, "non-finite displacements" + tail
    if not converged:
        return False, "solver did not converge" + tail
    if not residual <= rtol:
        return False, (f"relative residual {residual:.3g} > rtol {rtol:.3g} (float64 cannot "
                       "resolve K: too close to the isostatic limit)" + tail)
    if fwd == fwd and fwd * FORWARD_ERROR_SAFETY > FORWARD_ERROR_TOL:
        return False, (f"estimated forward error {fwd:.3g} (x{FORWARD_ERROR_SAFETY:g} safety) > "
                       f"{FORWARD_ERROR_TOL:g}: K is too ill-conditioned for float64 (near the "
                       "isostatic limit)" + tail)
    return True, "ok" + tail
