"""The bar-joint linear-algebra core: one compatibility matrix, one Maxwell count, one rank.

Every subsystem that needs the linear algebra of a :class:`~isostat.elastic.framework.Framework`
(elasticity, rigidity, pantographs, packings) takes it from here, with one set of
conventions:

=====================  ==============================================================
Quantity               Convention
=====================  ==============================================================
DOF numbering          interleaved per joint, ``(u_x, u_y)`` in 2D and
                       ``(u_x, u_y, u_z)`` in 3D (``d`` = :attr:`Framework.dim`);
                       the *free* form numbers the free joints in increasing joint
                       index (free joint ``f`` owns DOFs ``d f … d f + d - 1``), the
                       *all* form every joint (joint ``j`` owns ``d j … d j + d - 1``)
compatibility ``A``    ``δl = A u``; row ``b`` holds ``-d_b`` on ``bonds[b, 0]`` and
                       ``+d_b`` on ``bonds[b, 1]``, ``d_b`` the unit vector from
                       ``bonds[b, 0]`` to ``bonds[b, 1]`` (minimum image; model §4).
                       Its transpose is the equilibrium matrix: ``A^T t`` is the
                       net force of bar tensions ``t`` (``-A^T f`` for compressions)
pinned                 all fixed joints form **one** rigid body held in place
                       (model §7): ``d n_free`` degrees of freedom (``2 n_free``,
                       ``3 n_free``)
free body, 2D          ``2 n - 3`` (``2 n - 2`` when periodic with a fixed period: no
                       rotation survives; ``periodic=False`` asks for the finite-graph
                       count that the pebble game answers)
free body, 3D          ``3 n - 6`` (``n >= 3``; 1 for two joints, 0 for one); periodic
                       in one lateral coordinate ``3 n - 4`` (the rotation about the
                       periodic axis survives, the other two do not), in both
                       ``3 n - 3`` (translations only)
floor                  ``Framework.slides_x``: the fixed joints hold the free ones only
                       vertically (a frictionless floor), so the uniform x-translation
                       of the free joints is a **declared zero mode**:
                       ``2 n_free - 1``
numerical rank         singular values above ``max(shape) * RANK_RTOL * s_max``
exact rank             rank over the rationals, by Gaussian elimination modulo large
                       primes: at the framework's actual float64 positions (exact
                       dyadic rationals) or at random integer positions (generic)
=====================  ==============================================================

References
----------
C. F. Moukarzel (1998), §2 ("a rigid cluster of n points must be connected by at least
dn - d(d+1)/2 bars"); model §4, §7.  C. R. Calladine, Int. J. Solids Struct. 14, 161 (1978)
(``m - rank`` self-stresses, ``dof - rank`` mechanisms).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

from isostat._validate import UnsupportedValueError
from isostat.elastic import _linalg_kernels as _lk
from isostat.elastic.framework import Framework

__all__ = [
    "RANK_RTOL", "EXACT_RANK_PRIMES", "Joints", "Verdict", "MaxwellCount", "FloppyNetworkError",
    "free_numbering", "compatibility_matrix", "rigid_body_modes", "declared_zero_modes",
    "degrees_of_freedom", "maxwell_count", "numerical_rank_tolerance", "numerical_rank",
    "exact_rank",
]

Joints = Literal["free", "all"]
Verdict = Literal["isostatic", "hyperstatic", "hypostatic"]

#: Relative singular-value threshold of the numerical rank: ``max(shape) * eps`` (LAPACK's
#: accuracy bound for an SVD) times 100, for the moderately conditioned rigidity matrices of
#: random frameworks and packings.  The one threshold of the package.
RANK_RTOL = 100 * np.finfo(np.float64).eps

#: Primes below 2^31 (products of two residues fit in int64) of the exact rank.  A rank
#: modulo p can only be lower than the rank over Q; the maximum over these primes is the
#: rank unless every prime divides all maximal non-zero minors.
EXACT_RANK_PRIMES = (2_147_483_647, 2_147_483_629, 2_147_483_587)


class FloppyNetworkError(ValueError):
    """The network has floppy modes (too few bonds, or a singular stiffness matrix)."""


def free_numbering(framework: Framework) -> tuple[np.ndarray, np.ndarray]:
    """``(free_joints (n_free,), joint_dof (n,))``: joint of each free joint, and the
    free-joint number of each joint (``-1`` for fixed joints)."""
    free_joints = np.flatnonzero(~framework.fixed).astype(np.int64)
    joint_dof = np.full(framework.n_joints, -1, dtype=np.int64)
    joint_dof[free_joints] = np.arange(len(free_joints))
    return free_joints, joint_dof


def _check_joints(joints) -> None:
    if joints not in ("free", "all"):
        raise UnsupportedValueError("joints", joints, ("free", "all"))


def compatibility_matrix(framework: Framework, joints: Joints = "free") -> sp.csr_matrix:
    """Compatibility (rigidity) matrix ``A`` with ``δl = A u``, CSR.

    Parameters
    ----------
    framework : Framework
        Of dimension ``d`` (2 or 3).
    joints : {"free", "all"}
        ``"free"``: columns of the free joints only, shape (m, d n_free) (the boundary
        held: the elastic problem); ``"all"``: every joint, shape (m, d n).

    Examples
    --------
    >>> fw = Framework(np.array([[0., 0.], [2., 0.]]), np.array([[0, 1]]))
    >>> compatibility_matrix(fw, "all").toarray()
    array([[-1.,  0.,  1.,  0.]])
    """
    _check_joints(joints)
    m = framework.n_bonds
    d = framework.dim
    unit = framework.unit_vectors() if m else np.zeros((0, d))
    if joints == "all":
        ends = framework.bonds
        ncol = d * framework.n_joints
    else:
        free_joints, joint_dof = free_numbering(framework)
        ends = joint_dof[framework.bonds]
        ncol = d * len(free_joints)
    rows = np.repeat(np.arange(m), 2 * d).reshape(m, 2, d)
    cols = d * ends[:, :, None] + np.arange(d)[None, None, :]
    vals = np.array([-1.0, 1.0])[None, :, None] * unit[:, None, :]
    keep = np.broadcast_to((ends >= 0)[:, :, None], cols.shape)
    A = sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(m, ncol))
    A.sum_duplicates()
    return A


def _rotation_axes(framework: Framework) -> list[int]:
    """Axes of the infinitesimal rotations that survive the periods (in 3D the rotation
    about axis ``a`` moves a joint by ``e_a x (r - c)``, periodic along ``e_a`` only; in 2D
    the one rotation, about ``z``, survives no period)."""
    if framework.dim == 2:
        return [] if framework.is_periodic else [2]
    if framework.period_x is not None and framework.period_y is not None:
        return []
    if framework.period_x is not None:
        return [0]
    if framework.period_y is not None:
        return [1]
    return [0, 1, 2]


def rigid_body_modes(framework: Framework, *, restrict_to_free: bool = False) -> np.ndarray:
    """Orthonormal rigid-body motions, shape (k, n, d).

    2D: translations along x and y, and (for a non-periodic framework) the infinitesimal
    rotation about the centroid: ``k`` = 3, or 2 if periodic.  3D: translations along x, y
    and z, and the rotations about the centroid that the periods allow: ``k`` = 6, 4 with one
    lateral period (the rotation about that axis survives), 3 with both.  With
    ``restrict_to_free`` the fixed joints' entries are zeroed (the near-null space of the
    pinned stiffness, for AMG).
    """
    pos = framework.positions
    n, d = pos.shape
    modes = [np.tile(np.eye(d)[a], (n, 1)) for a in range(d)]
    axes = _rotation_axes(framework)
    if axes:
        c = pos - pos.mean(axis=0)
        if d == 2:
            modes.append(np.column_stack([-c[:, 1], c[:, 0]]))
        else:
            for a in axes:
                modes.append(np.cross(np.eye(3)[a][None, :], c))
    Z = np.stack(modes)
    if restrict_to_free:
        Z[:, framework.fixed] = 0.0
    q, _ = np.linalg.qr(Z.reshape(len(Z), -1).T)
    return q.T.reshape(len(Z), n, d)


def declared_zero_modes(framework: Framework) -> np.ndarray | None:
    """The zero modes a framework declares, orthonormal, shape (k, n, d), or None.

    * no fixed joint: the rigid-body motions (:func:`rigid_body_modes`);
    * ``framework.slides_x``: the uniform x-translation of the free joints (k = 1);
    * otherwise None (the boundary pins everything).
    """
    if not framework.fixed.any():
        return rigid_body_modes(framework)
    if framework.slides_x:
        z = np.zeros((1, framework.n_joints, 2))                 # slides_x is 2D only
        z[0, ~framework.fixed, 0] = 1.0
        return z / np.linalg.norm(z)
    return None


# --------------------------------------------------------------------------- Maxwell counting

@dataclass(frozen=True)
class MaxwellCount:
    """Maxwell's constraint count of a framework (:func:`maxwell_count`).

    Attributes
    ----------
    n_joints, n_free_joints, n_bonds : int
    n_constraints : int
        All bonds (a bond between two fixed joints counts, and is redundant).
    n_boundary_bonds : int
        Bonds between two fixed joints when pinned (they constrain nothing).
    degrees_of_freedom : int
        ``d n_free - z`` (pinned, ``z`` declared zero modes: 1 for a floor) or, free body,
        ``2 n - 3`` in 2D (``2 n - 2`` periodic; 0 for ``n < 2``) and ``3 n - 6`` in 3D
        (``3 n - 4`` with one period, ``3 n - 3`` with two; module docstring).
    excess : int
        ``n_constraints - degrees_of_freedom``.  Calladine's index theorem:
        ``floppy_modes - n_redundant = -excess``.
    pinned : bool
    periodic : bool
        Whether the free-body count took the fixed period into account.
    zero_modes : int
        Declared zero modes removed from the pinned count (``Framework.slides_x``).
    dim : int
        The framework's dimension ``d``.
    verdict : {"isostatic", "hyperstatic", "hypostatic"}
        ``excess`` zero, positive or negative (counting alone).
    """

    n_joints: int
    n_free_joints: int
    n_bonds: int
    n_constraints: int
    n_boundary_bonds: int
    degrees_of_freedom: int
    excess: int
    pinned: bool
    verdict: Verdict
    periodic: bool = False
    zero_modes: int = 0
    dim: int = 2

    @property
    def is_isostatic(self) -> bool:
        return self.verdict == "isostatic"

    @property
    def constraining_excess(self) -> int:
        """``excess`` without the bonds between fixed joints (which constrain nothing):
        negative means at least that many floppy modes."""
        return self.excess - self.n_boundary_bonds


def degrees_of_freedom(n_joints: int, n_fixed: int = 0, *, periodic: bool | int = False,
                       slides_x: bool = False, pinned: bool | None = None, dim: int = 2) -> int:
    """Degrees of freedom a rigid framework must constrain (the table in the module docstring).

    ``periodic`` is the number of periodic coordinates (``True`` counts as one; in 2D any
    period removes the rotation, in 3D one period leaves the rotation about its axis, two
    leave none); ``dim`` is 2 or 3.

    >>> degrees_of_freedom(5), degrees_of_freedom(5, periodic=True)
    (7, 8)
    >>> degrees_of_freedom(7, 3), degrees_of_freedom(7, 3, slides_x=True)
    (8, 7)
    >>> degrees_of_freedom(4, dim=3), degrees_of_freedom(7, 3, dim=3)
    (6, 12)
    >>> degrees_of_freedom(5, dim=3, periodic=1), degrees_of_freedom(5, dim=3, periodic=2)
    (11, 12)
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    if pinned is None:
        pinned = n_fixed > 0
    if pinned:
        n_free = n_joints - n_fixed
        if slides_x and dim != 2:
            raise ValueError("slides_x is defined for two-dimensional frameworks only")
        return max(dim * n_free - (1 if slides_x else 0), 0)
    if n_joints < 2:
        return 0
    if dim == 2:
        return 2 * n_joints - (2 if periodic else 3)
    periods = int(periodic)
    if periods not in (0, 1, 2):
        raise ValueError(f"periodic must count 0, 1 or 2 periodic coordinates, got {periodic!r}")
    if periods == 0 and n_joints == 2:
        return 1                                     # a lone bar: 6 - 5 rigid motions
    return 3 * n_joints - (6, 4, 3)[periods]


def maxwell_count(framework: Framework, pinned: bool | None = None, *,
                  periodic: bool | None = None) -> MaxwellCount:
    """Maxwell counting: bars against degrees of freedom (the one count of the package).

    Parameters
    ----------
    framework : Framework
    pinned : bool or None
        Count with respect to the rigid boundary (the fixed joints held in place) or as a
        free body.  Default: pinned iff the framework has fixed joints.
    periodic : bool or None
        Free body only: count the fixed periods (2D: ``2 n - 2``; 3D: ``3 n - 4`` with one
        period, ``3 n - 3`` with two) or not (``2 n - 3``, the finite-graph count of the
        pebble game; ``3 n - 6`` in 3D).  Default: whether the framework is periodic.

    Returns
    -------
    MaxwellCount

    References
    ----------
    Moukarzel (1998) §2; model §7.

    Examples
    --------
    >>> tri = Framework(np.array([[0., 0.], [1., 0.], [0.5, 0.8]]),
    ...                 np.array([[0, 1], [1, 2], [2, 0]]))
    >>> maxwell_count(tri).verdict
    'isostatic'
    """
    if not isinstance(framework, Framework):
        raise ValueError("framework must be an isostat.elastic.framework.Framework, got "
                         f"{type(framework).__name__}")
    fixed = framework.fixed
    n, m = framework.n_joints, framework.n_bonds
    n_fixed = int(fixed.sum())
    if pinned is None:
        pinned = n_fixed > 0
    elif not isinstance(pinned, (bool, np.bool_)):
        raise ValueError(f"pinned must be True, False or None, got {pinned!r}")
    pinned = bool(pinned)
    if periodic is None:
        periodic = framework.is_periodic
    elif not isinstance(periodic, (bool, np.bool_)):
        raise ValueError(f"periodic must be True, False or None, got {periodic!r}")
    dim = framework.dim
    if pinned:
        if n_fixed == 0:
            raise ValueError("pinned=True needs fixed joints (framework.fixed is all False)")
        n_boundary = int((fixed[framework.bonds[:, 0]] & fixed[framework.bonds[:, 1]]).sum())
        slides = bool(framework.slides_x)
        dof = degrees_of_freedom(n, n_fixed, slides_x=slides, pinned=True, dim=dim)
        periodic, zero = False, int(slides)
    else:
        n_boundary, zero = 0, 0
        periods = (framework.n_periods or 1) if periodic else 0
        dof = degrees_of_freedom(n, periodic=periods, pinned=False, dim=dim)
    excess = m - dof
    verdict: Verdict = ("isostatic" if excess == 0 else
                        ("hyperstatic" if excess > 0 else "hypostatic"))
    return MaxwellCount(n, n - n_fixed if pinned else n, m, m, n_boundary, dof, excess, pinned,
                        verdict, bool(periodic), zero, dim)


# --------------------------------------------------------------------------- numerical rank

def numerical_rank_tolerance(singular_values: np.ndarray, shape: tuple[int, int]) -> float:
    """Singular values at or below this count as zero: ``s_max * max(shape) * RANK_RTOL``."""
    s = np.asarray(singular_values)
    return float((s.max() if s.size else 0.0) * max(shape) * RANK_RTOL)


def numerical_rank(M) -> int:
    """Numerical rank of a (small, dense or sparse) matrix by SVD, one threshold
    (:func:`numerical_rank_tolerance`).

    >>> numerical_rank(np.array([[1.0, 2.0], [2.0, 4.0]]))
    1
    """
    M = M.toarray() if sp.issparse(M) else np.asarray(M, dtype=np.float64)
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int((s > numerical_rank_tolerance(s, M.shape)).sum())


# --------------------------------------------------------------------------- exact rank

def _rank_mod_p(M: np.ndarray, p: int) -> int:
    """Rank of an int64 matrix modulo the prime ``p < 2^31`` (Gaussian elimination, the
    compiled kernel :func:`isostat.elastic._linalg_kernels.rank_mod_p`)."""
    return int(_lk.rank_mod_p(np.array(M, dtype=np.int64) % p, p))


def _rank_mod_p_numpy(M: np.ndarray, p: int) -> int:
    """:func:`_rank_mod_p` in plain NumPy (the slow reference the kernel is tested against)."""
    M = np.array(M, dtype=np.int64) % p
    rows, cols = M.shape
    r = 0
    for c in range(cols):
        if r == rows:
            break
        nz = np.flatnonzero(M[r:, c])
        if nz.size == 0:
            continue
        piv = r + int(nz[0])
        if piv != r:
            M[[r, piv], c:] = M[[piv, r], c:]
        # the pivot row is zero beyond its last non-zero: update only up to there (with a
        # banded column order this keeps the elimination O(cols * band^2))
        hi = c + 1 + int(np.flatnonzero(M[r, c:])[-1])
        inv = pow(int(M[r, c]), p - 2, p)
        M[r, c:hi] = (M[r, c:hi] * inv) % p
        below = r + 1 + np.flatnonzero(M[r + 1:, c])
        if below.size:
            M[below, c:hi] = (M[below, c:hi]
                              - (M[below, c][:, None] * M[r, c:hi][None, :]) % p) % p
        r += 1
    return r


def _exact_integers(values: np.ndarray) -> list[int]:
    """float64 values as exact integers over one common power-of-two denominator."""
    ratios = [float(v).as_integer_ratio() for v in values]
    den = max((d for _, d in ratios), default=1)
    return [num * (den // d) for num, d in ratios]


def _bar_vectors_mod_p(framework: Framework, positions: str, p: int,
                       rng: np.random.Generator) -> np.ndarray:
    """Bar vectors ``p_b1 - p_b0`` (minimum image) modulo ``p``, shape (m, d), int64.

    Rank is invariant under row scaling, so bar vectors replace the unit vectors.
    """
    n, m, d = framework.n_joints, framework.n_bonds, framework.dim
    b0, b1 = framework.bonds[:, 0], framework.bonds[:, 1]
    wind = np.zeros(m, dtype=np.int64)
    wind_y = np.zeros(m, dtype=np.int64)
    if framework.period_x is not None:
        dx = framework.positions[b1, 0] - framework.positions[b0, 0]
        wind = np.round(dx / framework.period_x).astype(np.int64)
    if framework.period_y is not None:
        dy = framework.positions[b1, 1] - framework.positions[b0, 1]
        wind_y = np.round(dy / framework.period_y).astype(np.int64)
    if positions == "actual":
        ints = _exact_integers(np.concatenate([framework.positions.ravel(),
                                               [framework.period_x or 0.0,
                                                framework.period_y or 0.0]]))
        P = np.array([v % p for v in ints[:-2]], dtype=np.int64).reshape(n, d)
        L = ints[-2] % p
        Ly = ints[-1] % p
    else:
        P = rng.integers(0, p, size=(n, d), dtype=np.int64)
        L = int(rng.integers(1, p))
        Ly = int(rng.integers(1, p)) if framework.period_y is not None else 0
    v = (P[b1] - P[b0]) % p
    v[:, 0] = (v[:, 0] - (wind % p) * L % p) % p
    v[:, 1] = (v[:, 1] - (wind_y % p) * Ly % p) % p
    if positions == "generic" and framework.slides_x:
        # keep the declared geometry: bars to the floor stay vertical
        v[framework.fixed[b0] | framework.fixed[b1], 0] = 0
    return v


def exact_rank(framework: Framework, *, joints: Joints = "free",
               positions: Literal["actual", "generic"] = "actual", seed: int = 0) -> int:
    """Rank over the rationals of the compatibility matrix, by modular arithmetic.

    The slow exact reference for the pebble game and for the numerical rank, and the
    answer for non-generic frameworks (collinear lattice bars, vertical floor bars) where
    the pebble game's generic count is not the framework's.  In 3D, where no counting
    characterises rigidity (no Laman theorem; model §9), it is *the* rigidity test.

    Parameters
    ----------
    framework : Framework
    joints : {"free", "all"}
        Columns as in :func:`compatibility_matrix`.
    positions : {"actual", "generic"}
        ``"actual"``: the float64 positions as exact dyadic rationals (the rank of
        this very framework); ``"generic"``: random integer positions modulo each
        prime (the generic rank of the graph; a floor of a ``slides_x`` framework
        stays horizontal, i.e. its bars stay vertical).  Bars keep their winding
        across the periodic seam.
    seed : int
        Seed of the generic positions.

    Returns
    -------
    int
        The maximum of the ranks modulo :data:`EXACT_RANK_PRIMES` (a lower bound that
        equals the rank with overwhelming probability; never above it).

    Examples
    --------
    >>> sq = Framework(np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]),
    ...                np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]]))
    >>> exact_rank(sq, joints="all"), exact_rank(sq, joints="all", positions="generic")
    (5, 5)
    """
    _check_joints(joints)
    if positions not in ("actual", "generic"):
        raise UnsupportedValueError("positions", positions, ("actual", "generic"))
    m = framework.n_bonds
    d = framework.dim
    if m == 0:
        return 0
    if joints == "all":
        ends, ncol = framework.bonds, d * framework.n_joints
    else:
        free_joints, joint_dof = free_numbering(framework)
        ends, ncol = joint_dof[framework.bonds], d * len(free_joints)
    if ncol == 0:
        return 0
    # rank is invariant under row and column permutations: order the joints by height (the
    # last coordinate) and the bars by their lowest column, so that the elimination stays
    # banded in layered networks (2D: a band of ~2 rows; 3D: of ~2 layers)
    pos = framework.positions
    joint_rank = np.empty(framework.n_joints, dtype=np.int64)
    joint_rank[np.lexsort(tuple(pos[:, c] for c in range(d)))] = np.arange(framework.n_joints)
    if joints == "all":
        col_joint = joint_rank
    else:
        free_rank = np.empty(len(free_joints), dtype=np.int64)
        free_rank[np.argsort(joint_rank[free_joints], kind="stable")] = np.arange(len(free_joints))
        col_joint = free_rank
    ends = np.where(ends >= 0, col_joint[np.maximum(ends, 0)], -1)
    lowest = np.where(ends >= 0, ends, np.iinfo(np.int64).max).min(axis=1)
    row_order = np.argsort(lowest, kind="stable")
    ends = ends[row_order]
    rng = np.random.default_rng(seed)
    best = 0
    for p in EXACT_RANK_PRIMES:
        v = _bar_vectors_mod_p(framework, positions, p, rng)[row_order]
        M = np.zeros((m, ncol), dtype=np.int64)
        rows = np.arange(m)
        for end, sign in ((0, -1), (1, 1)):
            ok = ends[:, end] >= 0
            for c in range(d):
                M[rows[ok], d * ends[ok, end] + c] += sign * v[ok, c]
        best = max(best, _rank_mod_p(M, p))
        if best == min(m, ncol):
            break
    return best
