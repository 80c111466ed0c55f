"""Structural rigidity of bar-joint frameworks: the 2D pebble game, and rank-based tools in 2D and 3D (model §7, §9).

Tools to see the paper's structural-rigidity argument on any 2D network — a
contact network of :mod:`isostat.lattice.network`, a packing's contact network, or a
graph loaded from a file:

* :func:`isostat.elastic.linalg.maxwell_count` — Maxwell's constraint counting, with the verdict
  isostatic / hyperstatic / hypostatic;
* :func:`analyze_rigidity` — the (2,3) pebble game of Jacobs & Hendrickson (a
  compiled, iterative kernel in :mod:`isostat.rigidity._pebble`): independent and
  **redundant** bonds, floppy modes, **rigid clusters**, and on demand the
  **overconstrained region** (Laman circuit) of every redundant bond;
* :func:`backbone` — the stress-carrying backbone between two rigid bus bars,
  split into overconstrained bonds and **cutting bonds** (the paper's Fig.
  "backbone");
* :func:`numerical_rigidity` — self-stresses and floppy modes from the sparse
  rigidity (compatibility) matrix, the slow independent reference (2D and 3D);
* interop: :func:`framework_from_edges`, :func:`framework_from_networkx`,
  :func:`to_networkx`, :func:`write_graphml`, :func:`read_graphml`,
  :func:`to_pyrigi`.

Conventions
-----------
Dimension.
    The pebble game (:func:`analyze_rigidity`, :func:`backbone`,
    :func:`cutting_bonds`) is the (2,3) game of the plane, exact for generic 2D
    frameworks by Laman's theorem.  Three dimensions have no such theorem (no
    counting characterises generic rigidity in 3D; model §9): those functions
    refuse a 3D framework, naming the rank-based tools that take it —
    :func:`isostat.elastic.linalg.maxwell_count` (``3 n - 6`` free,
    ``3 n_free`` pinned), :func:`isostat.elastic.linalg.exact_rank` and
    :func:`numerical_rigidity`.
Generic rigidity.
    The pebble game answers for *generic* positions: it depends on the graph
    only.  Lattices are special (collinear bars); the numerical reference uses
    the actual positions, so compare the two on generic (e.g. randomly
    perturbed) positions.
Fixed boundary.
    All fixed joints (``Framework.fixed``) form **one** rigid body, pinned in
    place (zero displacement).  Inside the pebble game the body is a
    minimally rigid fan of virtual bars (joints ``h0, h1`` = the first two
    fixed joints; bar ``h0 h1``; bars ``k h0`` and ``k h1`` for every other
    fixed joint ``k``), inserted before the real bonds.  Counts are then *with
    respect to the boundary*: the Maxwell count is ``2 n_free`` and
    ``floppy_modes`` counts motions of the free joints with the boundary held,
    i.e. the fan's 3 rigid-body motions are removed (2 when a single joint is
    fixed: a pinned point removes translations only, the rotation about it is
    then a floppy mode).  A bond between two fixed joints constrains nothing
    and is redundant.
Free body.
    Without fixed joints ``floppy_modes = 2n - 3 - rank`` (``n >= 2``): the
    three rigid motions of the plane are not counted.
Insertion order.
    Bonds are inserted in index order unless ``order`` says otherwise.
    *Which* bond of a stressed region is flagged redundant depends on that
    order; ``n_redundant``, ``floppy_modes``, the rigid clusters and the
    union of the overconstrained regions do not.
Periodic frameworks.
    A framework with ``period_x`` is analysed through its finite graph, the
    seam bars being ordinary bars (the standard generic count).  On a cylinder
    with a fixed period a subgraph that winds around the period and is not
    attached to the boundary has 2 (not 3) rigid motions, which this count
    does not see; for the contact networks, which are pinned to a boundary
    that spans the period, the counts and the union of the regions agree
    with the periodic rigidity matrix in the tests.

References
----------
C. F. Moukarzel (1998), §2 and Figs. "networks", "backbone"; model §7.
Jacobs, D. J. and Hendrickson, B., J. Comput. Phys. 137, 346 (1997).
Jacobs, D. J. and Thorpe, M. F., Phys. Rev. Lett. 75, 4051 (1995).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import svd

from isostat._validate import check_int
from isostat.elastic.framework import Framework
from isostat.elastic.linalg import (MaxwellCount, compatibility_matrix, declared_zero_modes,
                                    maxwell_count, numerical_rank_tolerance)
from isostat.io import atomic_write_bytes
from isostat.rigidity._pebble import build_adjacency, fundamental_circuits, pebble_game
from isostat.rigidity._sweep import sweep_kernel

__all__ = [
    "RigidityResult", "OverconstrainedRegions", "analyze_rigidity",
    "Backbone", "backbone", "cutting_bonds",
    "NumericalRigidity", "rigidity_matrix", "numerical_rigidity", "STRESS_ATOL",
    "framework_from_edges", "framework_from_networkx", "to_networkx",
    "write_graphml", "read_graphml", "to_pyrigi",
]

#: A bond is loaded by a self-stress when its row of the orthonormal stress
#: basis has norm above this: SVD null vectors carry errors ~ eps / gap, and
#: this leaves room for spectral gaps down to ~1e-6 (ill-conditioned random
#: frameworks have them).
STRESS_ATOL = 1e-9

# RANK_RTOL (the one numerical-rank threshold), MaxwellCount and maxwell_count live in
# isostat.elastic.linalg, the linear-algebra core.


# --------------------------------------------------------------------------
# Maxwell counting
# --------------------------------------------------------------------------

# --------------------------------------------------------------------------
# The pebble game
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class _PebbleState:
    """Internal: the augmented edge list and the final pebble state."""

    n: int
    ea: np.ndarray           # (n_pre + m,) int64, in insertion order
    eb: np.ndarray
    n_pre: int               # virtual bars before the real bonds (boundary fan)
    m: int                   # real bonds
    fixed: np.ndarray        # (n,) bool
    bonds: np.ndarray        # (m, 2) the framework's bonds (bond index order)
    perm: np.ndarray         # (m,) bond inserted at position k is perm[k]
    pos: np.ndarray          # (m,) insertion position of bond j (inverse of perm)
    _cover: list = field(default_factory=list)   # lazily built pebble state (real edges)

    @property
    def cover(self) -> np.ndarray:
        """Final pebble state of :func:`isostat.rigidity._pebble.pebble_game` over ``ea, eb``, shape (n, 2).

        Built on first use (overconstrained regions need pebbles on real edges;
        the rigidity sweep that :func:`analyze_rigidity` runs keeps virtual ones).
        """
        if not self._cover:
            cover = pebble_game(self.n, self.ea, self.eb)[1]
            cover.setflags(write=False)
            self._cover.append(cover)
        return self._cover[0]


@dataclass(frozen=True)
class OverconstrainedRegions:
    """Overconstrained regions (Laman circuits) of a set of redundant bonds.

    Region ``i`` belongs to redundant bond ``redundant_bonds[i]`` and consists
    of ``bonds[indptr[i]:indptr[i+1]]`` (sorted, the redundant bond included):
    the bonds that already provide the rigid connection between its two ends,
    which carry the self-stress its length mismatch creates (Moukarzel 1998,
    Fig. "networks"b).

    Attributes
    ----------
    redundant_bonds : ndarray, shape (q,), int64
    indptr : ndarray, shape (q+1,), int64
    bonds : ndarray, shape (indptr[-1],), int64
    reaches_boundary : ndarray, shape (q,), bool
        The region contains a bond attached to a fixed joint (the paper's
        statement: a redundant contact's overconstrained subgraph extends down
        to the rigid boundary).
    """

    redundant_bonds: np.ndarray
    indptr: np.ndarray
    bonds: np.ndarray
    reaches_boundary: np.ndarray

    def __len__(self) -> int:
        return len(self.redundant_bonds)

    def region(self, i: int) -> np.ndarray:
        """Bonds of region ``i``, shape (k,), int64."""
        return self.bonds[self.indptr[i]:self.indptr[i + 1]]

    def sizes(self) -> np.ndarray:
        """Number of bonds in every region, shape (q,)."""
        return np.diff(self.indptr)


@dataclass(frozen=True)
class RigidityResult:
    """Result of :func:`analyze_rigidity` (conventions: module docstring).

    Attributes
    ----------
    n_joints, n_bonds, n_fixed : int
    pinned : bool
        Counts are with respect to the rigid boundary (``n_fixed > 0``).
    independent : ndarray, shape (m,), bool
        Bonds accepted by the pebble game (a basis of the rigidity matroid,
        with respect to the boundary when pinned).
    redundant : ndarray, shape (m,), bool
        ``~independent``: the two ends were already rigidly connected.
    n_independent, n_redundant : int
        ``n_independent`` is the generic rank of the rigidity matrix (in the
        free coordinates when pinned).
    floppy_modes : int
        Independent zero-energy motions, rigid motions (or the boundary's)
        excluded.
    isostatic : bool
        No redundant bond and no floppy mode: minimally rigid.
    rigid : bool
        No floppy mode.
    cluster_labels : ndarray, shape (m,), int64
        Rigid cluster of every bond, ``0 … n_clusters-1``.  Every bond lies
        in exactly one rigid cluster; two clusters share at most one joint.
        When pinned, every bond rigidly attached to the boundary carries
        ``boundary_cluster``.
    n_clusters : int
    boundary_cluster : int
        Label of the boundary's cluster, ``-1`` when no bond is rigidly
        attached to it (or nothing is fixed).
    maxwell : MaxwellCount
    """

    n_joints: int
    n_bonds: int
    n_fixed: int
    pinned: bool
    independent: np.ndarray
    redundant: np.ndarray
    n_independent: int
    n_redundant: int
    floppy_modes: int
    isostatic: bool
    rigid: bool
    cluster_labels: np.ndarray
    n_clusters: int
    boundary_cluster: int
    maxwell: MaxwellCount
    _state: _PebbleState = field(repr=False, compare=False)

    # -- overconstrained regions --------------------------------------------
    def overconstrained_regions(self, bonds=None) -> OverconstrainedRegions:
        """Overconstrained region of every redundant bond (or of ``bonds``).

        Computed on demand from the final pebble state: with three pebbles
        pinned on the ends of a redundant bond, the failed search for the
        fourth visits exactly the joints of its fundamental circuit (see
        :mod:`isostat.rigidity._pebble`).  Cost: the total size of the regions.

        Pinned frameworks: the circuit found includes virtual bars of the
        boundary fan ``F``; dropping them gives the circuit with respect to the
        boundary exactly.  (The independent set ``I`` plus ``F`` is a basis, so
        ``I + F + bond`` holds one circuit ``C``; a dependent subset of
        ``C - F`` in the contraction by ``F`` would put a circuit inside
        ``I + F + bond`` other than ``C``.)

        Parameters
        ----------
        bonds : array_like of int, optional
            Redundant bonds to report (default: all).

        Raises
        ------
        ValueError
            If a requested bond is not redundant or out of range.
        """
        q = self._redundant_query(bonds)
        st = self._state
        indptr, members, _, _, _ = fundamental_circuits(
            st.n, st.ea, st.eb, st.cover.copy(), st.pos[q] + st.n_pre, True)
        real, indptr = _keep_real(members, indptr, st.n_pre, st.perm)
        touch = st.fixed[st.bonds[:, 0]] | st.fixed[st.bonds[:, 1]]
        region_of = np.repeat(np.arange(len(q)), np.diff(indptr))
        reaches = np.bincount(region_of[touch[real]], minlength=len(q)) > 0
        for arr in (q, indptr, real, reaches):
            arr.setflags(write=False)
        return OverconstrainedRegions(q, indptr, real, reaches)

    def overconstrained_region(self, bond: int) -> np.ndarray:
        """Overconstrained region (Laman circuit) of one redundant bond, sorted bond indices."""
        return self.overconstrained_regions([bond]).region(0)

    def overconstrained_bonds(self) -> np.ndarray:
        """Union of all overconstrained regions, shape (m,), bool.

        These are exactly the bonds that can carry a self-stress (the matroid's
        non-coloops): the support of the self-stress space.
        """
        return self._union_and_components()[0]

    def stressed_clusters(self) -> np.ndarray:
        """Overconstrained clusters, shape (m,), int64 (``-1``: stress-free bond).

        Two bonds share a label when some self-stress loads both (they lie in
        one connected component of the rigidity matroid, found by merging every
        overconstrained region, Krogdahl's fundamental-graph theorem).  Labels
        are ``0 … k-1`` in order of first bond.
        """
        return self._union_and_components()[1]

    def _union_and_components(self):
        st = self._state
        q = np.flatnonzero(self.redundant).astype(np.int64)
        _, _, in_union, comp, _ = fundamental_circuits(
            st.n, st.ea, st.eb, st.cover.copy(), st.pos[q] + st.n_pre, False)
        sl = slice(st.n_pre, st.n_pre + st.m)
        union = in_union[sl][st.pos]
        labels = _relabel(np.where(union, comp[sl][st.pos], -1))
        union.setflags(write=False)
        labels.setflags(write=False)
        return union, labels

    def _redundant_query(self, bonds) -> np.ndarray:
        if bonds is None:
            return np.flatnonzero(self.redundant).astype(np.int64)
        q = np.atleast_1d(np.asarray(bonds))
        if q.dtype.kind not in "iu":
            raise ValueError(f"bonds must be integer bond indices, got dtype {q.dtype}")
        q = q.astype(np.int64)
        if q.size and (q.min() < 0 or q.max() >= self.n_bonds):
            raise ValueError(f"bond indices must be in [0, {self.n_bonds - 1}]")
        if not np.all(self.redundant[q]):
            bad = q[~self.redundant[q]]
            raise ValueError(f"bond {int(bad[0])} is independent: an overconstrained region is "
                             "defined for redundant bonds only (see RigidityResult.redundant)")
        return q

    # -- clusters ------------------------------------------------------------
    def cluster_joints(self, label: int) -> np.ndarray:
        """Joints of rigid cluster ``label`` (sorted), shape (k,), int64."""
        label = check_int("label", label, minimum=0, maximum=max(self.n_clusters - 1, 0))
        sel = self.cluster_labels == label
        return np.unique(self._state.bonds[sel])

    def cluster_sizes(self) -> np.ndarray:
        """Number of bonds in every rigid cluster, shape (n_clusters,), int64."""
        return np.bincount(self.cluster_labels, minlength=self.n_clusters)


def _insertion_order(order, m: int) -> np.ndarray:
    if isinstance(order, str):
        if order == "index":
            return np.arange(m, dtype=np.int64)
        if order == "reverse":
            return np.arange(m - 1, -1, -1, dtype=np.int64)
        raise ValueError(f"order must be 'index', 'reverse' or a permutation of the bonds, "
                         f"got {order!r}")
    perm = np.asarray(order)
    if (perm.shape != (m,) or perm.dtype.kind not in "iu"
            or not np.array_equal(np.sort(perm), np.arange(m))):
        raise ValueError(f"order as an array must be a permutation of 0 … {m - 1}")
    return perm.astype(np.int64)


def _check_framework(framework) -> None:
    if not isinstance(framework, Framework):
        raise ValueError(f"framework must be an isostat.elastic.framework.Framework, got {type(framework).__name__}")


def _check_planar(framework: Framework, what: str) -> None:
    if framework.dim != 2:
        raise ValueError(
            f"{what} is the two-dimensional (2,3) pebble game and needs a 2D framework, got "
            f"framework.dim = {framework.dim}: in 3D no Laman theorem holds (no counting "
            "characterises rigidity, model §9); use the rank of the rigidity matrix instead "
            "(isostat.elastic.linalg.exact_rank, isostat.rigidity.numerical_rigidity; Maxwell "
            "counting: isostat.elastic.linalg.maxwell_count)")


def _fan(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Virtual bars of a minimally rigid fan over ``joints`` (2k - 3 bars, k >= 2)."""
    joints = np.asarray(joints, dtype=np.int64)
    if len(joints) < 2:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    h0, h1, rest = joints[0], joints[1], joints[2:]
    a = np.concatenate([[h0], np.repeat(rest, 2)])
    b = np.concatenate([[h1], np.column_stack([np.full(len(rest), h0),
                                               np.full(len(rest), h1)]).ravel()])
    return a, b


def _keep_real(members, indptr, n_pre, perm):
    """Map circuit members to real bond indices, drop virtual bars, sort each region."""
    m = len(perm)
    real_mask = (members >= n_pre) & (members < n_pre + m)
    region_of = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    vals = perm[members[real_mask] - n_pre]
    reg = region_of[real_mask]
    key = reg.astype(np.int64) * max(m, 1) + vals   # < m^2: no overflow for m < 3e9
    key.sort()
    reg, vals = np.divmod(key, max(m, 1))
    new_ptr = np.zeros(len(indptr), dtype=np.int64)
    np.add.at(new_ptr, reg + 1, 1)
    return vals.astype(np.int64), np.cumsum(new_ptr)


def _relabel(labels: np.ndarray) -> np.ndarray:
    """Relabel ``labels >= 0`` as 0..k-1 in order of first appearance; keep -1."""
    out = np.full(labels.shape, -1, dtype=np.int64)
    sel = labels >= 0
    if sel.any():
        _, first, inv = np.unique(labels[sel], return_index=True, return_inverse=True)
        rank = np.empty(len(first), dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(len(first))
        out[sel] = rank[inv]
    return out


def analyze_rigidity(framework: Framework, *, order="index") -> RigidityResult:
    """Generic rigidity of a 2D bar-joint framework by the (2,3) pebble game.

    Parameters
    ----------
    framework : Framework
        Any framework; its fixed joints, if any, form one rigid body pinned in
        place (conventions: module docstring).
    order : {"index", "reverse"} or array_like of int, shape (m,)
        Order in which the bonds enter the pebble game: by index (default),
        reversed, or an explicit permutation.  It decides *which* bonds are
        flagged redundant (the later ones of each stressed region) and so the
        individual overconstrained regions; counts, rigid clusters and the
        union of the regions do not depend on it.  For a contact network
        (bonds listed bottom-up) "index" flags the third bond of each
        overconstrained site; "reverse" (top-down) is much faster on large
        networks pinned to the boundary: bottom-up, every bond added on top of
        the rigid body must draw two of the body's three spare pebbles up from
        wherever they are (measured: 300 x 300 at O_v = 0, 5 s bottom-up
        against 0.03 s top-down).

    Returns
    -------
    RigidityResult
        Redundant bonds, floppy modes and rigid clusters; overconstrained
        regions on demand.

    Notes
    -----
    The bonds go through one incremental rigidity sweep (:mod:`isostat.rigidity._sweep`):
    rigid clusters are kept up to date, so a bond whose ends already share a
    rigid cluster is redundant without a pebble search, and the cost no longer
    grows above the rigidity threshold (triangular lattice ``L = 256``:
    about 0.2 s at both ``p = 0.66`` and ``p = 0.9``, see
    ``benchmarks/bench_rigidity.py``); memory ``O(n + m)``.  The worst case of
    the pebble game is ``O(n m)``.  The pebble state on real bonds that the
    overconstrained regions need is built on first use by the plain pebble game.

    References
    ----------
    D. J. Jacobs and B. Hendrickson, J. Comput. Phys. 137, 346 (1997);
    Moukarzel (1998) §2, model §7.

    Examples
    --------
    Two triangles sharing an edge plus one extra bar (a braced quadrilateral):

    >>> import numpy as np
    >>> pos = np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]])
    >>> fw = Framework(pos, np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]]))
    >>> res = analyze_rigidity(fw)
    >>> res.n_redundant, res.floppy_modes, res.n_clusters
    (1, 0, 1)
    >>> res.overconstrained_region(5).tolist()
    [0, 1, 2, 3, 4, 5]
    """
    _check_framework(framework)
    _check_planar(framework, "analyze_rigidity")
    n, m = framework.n_joints, framework.n_bonds
    fixed = framework.fixed
    fixed_idx = np.flatnonzero(fixed)
    perm = _insertion_order(order, m)
    pos = np.empty(m, dtype=np.int64)
    pos[perm] = np.arange(m)
    va, vb = _fan(fixed_idx)
    ea = np.concatenate([va, framework.bonds[perm, 0]]).astype(np.int64)
    eb = np.concatenate([vb, framework.bonds[perm, 1]]).astype(np.int64)
    n_pre = len(va)
    m_all = n_pre + m
    # One incremental sweep (isostat.rigidity._sweep): independence in insertion order (the
    # greedy basis, the same as the plain pebble game's) and the rigid clusters, with
    # a bond inside a known rigid cluster recognised without a pebble search.
    ptr, adj = build_adjacency(n, ea, eb)
    zeros = np.zeros(m_all, dtype=np.int64)
    independent_all, _, _, _, labels_all, _, _, _ = sweep_kernel(
        n, ea, eb, zeros, zeros, ptr, adj, np.arange(m_all, dtype=np.int64),
        np.zeros(n, dtype=np.int8), 0, m_all, False)
    independent = independent_all[n_pre:][pos]
    n_ind = int(independent.sum())
    n_fixed = len(fixed_idx)
    free_pebbles = 2 * n - int(independent_all.sum())
    if n_fixed >= 2:
        floppy = free_pebbles - 3
    elif n_fixed == 1:
        floppy = free_pebbles - 2
    else:
        floppy = free_pebbles - (3 if n >= 2 else 2 * n)
    labels = _relabel(labels_all[n_pre:][pos])
    n_clusters = int(labels.max()) + 1 if m else 0
    boundary_cluster = -1
    if n_pre and m:
        # the boundary's cluster is the fan's; a single fixed joint is a point, not a
        # body, and has none
        on = (labels_all[n_pre:] == labels_all[0])[pos]
        if on.any():
            boundary_cluster = int(labels[on][0])
    redundant = ~independent
    for arr in (independent, redundant, labels, perm, pos):
        arr.setflags(write=False)
    state = _PebbleState(n, ea, eb, n_pre, m, fixed, framework.bonds, perm, pos)
    n_red = m - n_ind
    return RigidityResult(
        n_joints=n, n_bonds=m, n_fixed=n_fixed, pinned=n_fixed > 0,
        independent=independent, redundant=redundant, n_independent=n_ind,
        n_redundant=n_red, floppy_modes=floppy, isostatic=(n_red == 0 and floppy == 0),
        rigid=floppy == 0, cluster_labels=labels, n_clusters=n_clusters,
        boundary_cluster=boundary_cluster, maxwell=maxwell_count(framework, periodic=False),
        _state=state)


# --------------------------------------------------------------------------
# Backbone and cutting bonds
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Backbone:
    """The stress-carrying backbone between two rigid bus bars.

    A load bar joins the two bus bars (each a rigid body made of the given
    joints).  The *backbone* is the set of bonds that can carry the stress
    of that load; it splits into *overconstrained* bonds (stressed even
    without the load: overconstrained clusters) and *cutting bonds* (stressed
    only by the load; each is essential — removing one breaks the rigid
    connection between the buses).

    Attributes
    ----------
    spans : bool
        The two bus bars are rigidly connected (the load bar is redundant).
    backbone : ndarray, shape (m,), bool
    overconstrained : ndarray, shape (m,), bool
        Backbone bonds that lie in some self-stress without the load.
    cutting : ndarray, shape (m,), bool
        ``backbone & ~overconstrained``.
    stressed_clusters : ndarray, shape (m,), int64
        Overconstrained cluster of every ``overconstrained`` bond (``-1``
        elsewhere), numbered ``0 … k-1``.
    n_cutting : int

    References
    ----------
    Moukarzel (1998), Fig. "backbone"; Jacobs & Thorpe, PRL 75, 4051 (1995).
    """

    spans: bool
    backbone: np.ndarray
    overconstrained: np.ndarray
    cutting: np.ndarray
    stressed_clusters: np.ndarray
    n_cutting: int


def backbone(framework: Framework, source, sink) -> Backbone:
    """Backbone, overconstrained clusters and cutting bonds between two bus bars.

    Parameters
    ----------
    framework : Framework
        Fixed joints, if any, form one rigid body as in :func:`analyze_rigidity`.
    source, sink : array_like of int or bool mask
        Joints of the two bus bars (disjoint, non-empty).  Each bus is made a
        rigid body (a virtual fan) and a virtual load bar joins their first
        joints; virtual bars are never reported.

    Returns
    -------
    Backbone
        All-False masks when the buses are not rigidly connected.
    """
    _check_framework(framework)
    _check_planar(framework, "backbone")
    n, m = framework.n_joints, framework.n_bonds
    src = _joint_set("source", source, n)
    snk = _joint_set("sink", sink, n)
    if np.intersect1d(src, snk).size:
        raise ValueError("source and sink must be disjoint joint sets")
    parts = [_fan(np.flatnonzero(framework.fixed)), _fan(src), _fan(snk)]
    va = np.concatenate([p[0] for p in parts])
    vb = np.concatenate([p[1] for p in parts])
    n_pre = len(va)
    ea = np.concatenate([va, framework.bonds[:, 0], [src[0]]]).astype(np.int64)
    eb = np.concatenate([vb, framework.bonds[:, 1], [snk[0]]]).astype(np.int64)
    load = n_pre + m
    independent, cover = pebble_game(n, ea, eb)[:2]
    empty_b = np.zeros(m, dtype=bool)
    if independent[load]:
        return Backbone(False, empty_b, empty_b.copy(), empty_b.copy(),
                        np.full(m, -1, dtype=np.int64), 0)
    red = np.flatnonzero(~independent[:load]).astype(np.int64)
    _, _, stressed, comp0, _ = fundamental_circuits(n, ea, eb, cover.copy(), red, False)
    _, _, _, comp1, _ = fundamental_circuits(n, ea, eb, cover.copy(),
                                             np.append(red, load).astype(np.int64), False)
    sl = slice(n_pre, n_pre + m)
    bb = comp1[sl] == comp1[load]
    over = bb & stressed[sl]
    cut = bb & ~stressed[sl]
    labels = _relabel(np.where(over, comp0[sl], -1))
    return Backbone(True, bb, over, cut, labels, int(cut.sum()))


def cutting_bonds(framework: Framework, source, sink) -> np.ndarray:
    """Cutting (red) bonds between two bus bars, shape (m,), bool; see :func:`backbone`."""
    return backbone(framework, source, sink).cutting


def _joint_set(name: str, value, n: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise ValueError(f"{name} as a mask must have shape ({n},), got {arr.shape}")
        arr = np.flatnonzero(arr)
    elif arr.dtype.kind in "iu":
        arr = np.unique(arr.ravel()).astype(np.int64)
        if arr.size and (arr.min() < 0 or arr.max() >= n):
            raise ValueError(f"{name} joints must be in [0, {n - 1}]")
    else:
        raise ValueError(f"{name} must be joint indices or a boolean mask, got dtype {arr.dtype}")
    if arr.size == 0:
        raise ValueError(f"{name} must contain at least one joint")
    return arr.astype(np.int64)


# --------------------------------------------------------------------------
# Numerical reference: the rigidity matrix
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class NumericalRigidity:
    """Rank, self-stresses and floppy modes of the rigidity matrix (actual positions).

    Attributes
    ----------
    rank : int
    n_redundant : int
        ``m - rank``: dimension of the self-stress space.
    floppy_modes : int
        Dimension of the motions modulo the rigid motions that are motions
        (pinned: no rigid motion survives).
    self_stresses : ndarray, shape (m, n_redundant)
        Orthonormal basis of ``ker R^T`` (bond tensions with zero net force).
    floppy_motions : ndarray, shape (d n, floppy_modes)
        Orthonormal motions ``(u_x0, u_y0, u_x1, …)`` (``(u_x0, u_y0, u_z0, …)`` in
        3D), zero on fixed joints when pinned, orthogonal to the rigid motions.
    singular_values : ndarray
    tolerance : float
        Singular values below it count as zero.
    pinned : bool
    """

    rank: int
    n_redundant: int
    floppy_modes: int
    self_stresses: np.ndarray
    floppy_motions: np.ndarray
    singular_values: np.ndarray
    tolerance: float
    pinned: bool

    def stressable_bonds(self) -> np.ndarray:
        """Bonds carried by some self-stress, shape (m,), bool."""
        if self.self_stresses.shape[1] == 0:
            return np.zeros(self.self_stresses.shape[0], dtype=bool)
        return np.linalg.norm(self.self_stresses, axis=1) > STRESS_ATOL


def rigidity_matrix(framework: Framework):
    """Alias of :func:`isostat.elastic.linalg.compatibility_matrix` ``(framework, joints="all")``,
    shape (m, d n), CSR — kept for existing callers; its transpose is the equilibrium
    matrix, so ``ker R^T`` are the self-stresses."""
    _check_framework(framework)
    return compatibility_matrix(framework, "all")


def numerical_rigidity(framework: Framework, *, max_joints: int = 1500) -> NumericalRigidity:
    """Self-stresses and floppy modes from the rigidity matrix (dense SVD).

    The slow, independent reference for :func:`analyze_rigidity`: it uses the
    actual positions (compare on generic ones).  Fixed joints are pinned
    (their columns removed) when there are any.  Takes 2D and 3D frameworks (in
    3D the rigid motions are three translations and three rotations).

    Parameters
    ----------
    framework : Framework
    max_joints : int
        Refuse larger frameworks (the SVD costs ``O((m + 2n)^3)``).
    """
    _check_framework(framework)
    max_joints = check_int("max_joints", max_joints, minimum=1)
    n, m = framework.n_joints, framework.n_bonds
    if n > max_joints:
        raise ValueError(f"numerical_rigidity is a dense reference for small frameworks: "
                         f"n_joints = {n} > max_joints = {max_joints}")
    fixed = framework.fixed
    d = framework.dim
    pinned = bool(fixed.any())
    full = rigidity_matrix(framework).toarray() if m else np.zeros((0, d * n))
    free_cols = np.flatnonzero(np.repeat(~fixed, d))
    R = full[:, free_cols] if pinned else full
    ncol = R.shape[1]
    if m == 0 or ncol == 0:
        s = np.zeros(0)
        U = np.eye(m)
        Vt = np.eye(ncol)
    else:
        U, s, Vt = svd(R, full_matrices=True)
    tol = numerical_rank_tolerance(s, (m, ncol))
    rank = int((s > tol).sum())
    stresses = U[:, rank:]
    kernel = Vt[rank:].T                                  # (ncol, k)
    if pinned:
        # declared zero modes (the floor's sideways translation of a slides_x framework)
        # are not floppy modes
        Zd = declared_zero_modes(framework)
        trivial_in_kernel = (np.zeros((ncol, 0)) if Zd is None or m == 0 else
                             Zd[:, ~fixed].reshape(len(Zd), -1).T)
    else:
        pos = framework.positions - framework.positions.mean(axis=0)
        if d == 2:
            T = np.zeros((2 * n, 3))
            T[0::2, 0] = 1.0
            T[1::2, 1] = 1.0
            T[0::2, 2] = -pos[:, 1]
            T[1::2, 2] = pos[:, 0]
        else:
            # three translations, three rotations e_a x r (the periodic ones drop out
            # below, as rigid motions that are not motions of the framework)
            T = np.zeros((3 * n, 6))
            for a in range(3):
                T[a::3, a] = 1.0
                T[:, 3 + a] = np.cross(np.eye(3)[a][None, :], pos).ravel()
        Ut, sT, _ = np.linalg.svd(T, full_matrices=False)
        T = Ut[:, sT > numerical_rank_tolerance(sT, T.shape)] if n else Ut[:, :0]  # lone joint: 2
        if m == 0:
            trivial_in_kernel = T
        else:
            _, st, Vtt = np.linalg.svd(R @ T)
            rt = int((st > tol).sum())
            trivial_in_kernel = T @ Vtt[rt:].T            # rigid motions that are motions
    k = kernel.shape[1]
    t = trivial_in_kernel.shape[1]
    if k:
        proj = kernel - trivial_in_kernel @ (trivial_in_kernel.T @ kernel)
        Uk, sk, _ = np.linalg.svd(proj, full_matrices=False)
        modes = Uk[:, : k - t]
    else:
        modes = np.zeros((ncol, 0))
    if pinned:
        motions = np.zeros((d * n, modes.shape[1]))
        motions[free_cols] = modes
    else:
        motions = modes
    return NumericalRigidity(rank, m - rank, k - t, stresses, motions, s, float(tol), pinned)


# --------------------------------------------------------------------------
# Interop
# --------------------------------------------------------------------------

def framework_from_edges(edges, positions=None, *, n_joints: int | None = None, fixed=None,
                         period_x: float | None = None, seed: int = 0) -> Framework:
    """A framework from index arrays.

    Parameters
    ----------
    edges : array_like, shape (m, 2), int, or a pair ``(i, j)`` of (m,) arrays
    positions : array_like, shape (n, 2) or (n, 3), optional
        Joint positions; default: generic random positions in the unit square
        (drawn from ``numpy.random.default_rng(seed)``) — the pebble game does
        not need positions, the numerical reference does.
    n_joints : int, optional
        Number of joints when ``positions`` is not given (default: max index + 1).
    fixed : array_like, shape (n,), bool, or joint indices, optional
    period_x : float, optional
    seed : int
    """
    if isinstance(edges, tuple) and len(edges) == 2:
        i, j = (np.asarray(x).ravel() for x in edges)
        if i.shape != j.shape:
            raise ValueError(f"edge index arrays must have equal length, got {i.shape} and {j.shape}")
        bonds = np.column_stack([i, j])
    else:
        bonds = np.asarray(edges)
        if bonds.size == 0:
            bonds = bonds.reshape(0, 2)
        if bonds.ndim != 2 or bonds.shape[1] != 2:
            raise ValueError(f"edges must have shape (m, 2), got {bonds.shape}")
    if bonds.size and bonds.dtype.kind not in "iu":
        raise ValueError(f"edges must be integer joint indices, got dtype {bonds.dtype}")
    bonds = bonds.astype(np.int64)
    if positions is None:
        if n_joints is None:
            n = int(bonds.max()) + 1 if bonds.size else 0
        else:
            n = check_int("n_joints", n_joints, minimum=0)
        positions = np.random.default_rng(seed).random((n, 2))
    else:
        positions = np.asarray(positions, dtype=np.float64)
        n = positions.shape[0] if positions.ndim == 2 else -1
    if fixed is not None:
        f = np.asarray(fixed)
        if f.dtype != bool:
            f = f.ravel()
            if f.size and (f.dtype.kind not in "iu" or f.min() < 0 or f.max() >= n):
                raise ValueError(f"fixed must be a boolean mask or joint indices in [0, {n - 1}]")
            mask = np.zeros(n, dtype=bool)
            mask[f.astype(np.int64)] = True
            fixed = mask
    return Framework(positions, bonds, fixed=fixed, period_x=period_x)


def framework_from_networkx(graph, *, pos: str = "pos", fixed: str = "fixed", seed: int = 0) -> Framework:
    """A framework from a networkx graph.

    Joint ``k`` is the ``k``-th node of ``list(graph.nodes)``.  Positions come
    from the node attribute ``pos`` (a pair) or the attributes ``x`` and
    ``y``; without them, generic random positions (``seed``).  The boolean
    node attribute ``fixed`` marks boundary joints.  Parallel edges of a
    multigraph are kept (a doubled bar is redundant); self-loops are refused.
    """
    nodes = list(graph.nodes)
    index = {v: k for k, v in enumerate(nodes)}
    edges = np.array([(index[u], index[v]) for u, v in graph.edges()], dtype=np.int64).reshape(-1, 2)
    if edges.size and np.any(edges[:, 0] == edges[:, 1]):
        raise ValueError("graph has a self-loop; bars must join two distinct joints")
    data = [graph.nodes[v] for v in nodes]
    positions = None
    if nodes and all(pos in d for d in data):
        positions = np.array([_as_pair(d[pos], pos, v) for v, d in zip(nodes, data)],
                             dtype=np.float64).reshape(-1, 2)
    elif nodes and all("x" in d and "y" in d for d in data):
        positions = np.array([(_as_float(d["x"], "x", v), _as_float(d["y"], "y", v))
                              for v, d in zip(nodes, data)], dtype=np.float64).reshape(-1, 2)
    fix = np.array([_as_bool(d.get(fixed, False), fixed, v) for v, d in zip(nodes, data)],
                   dtype=bool)
    period = graph.graph.get("period_x")
    return framework_from_edges(edges, positions, n_joints=len(nodes), fixed=fix,
                                period_x=None if period is None else float(period), seed=seed)


#: Boolean spellings GraphML allows (XML Schema ``xsd:boolean``), compared case-insensitively.
_TRUE, _FALSE = ("true", "1"), ("false", "0")


def _as_bool(value, name: str, node) -> bool:
    """A node attribute read as a boolean, by type: never ``bool("false")``.

    A string (GraphML ``attr.type="string"``) must spell ``true``/``false``/
    ``1``/``0`` (any case); a number must be 0 or 1; anything else raises
    ``ValueError`` naming the attribute and the node.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str):
        text = value.strip().lower()
        if text in _TRUE:
            return True
        if text in _FALSE:
            return False
    elif isinstance(value, (int, float, np.integer, np.floating)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"node attribute {name!r} of node {node!r} must be a boolean "
                     f"(true/false/1/0), got {value!r}")


def _as_float(value, name: str, node) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"node attribute {name!r} of node {node!r} must be a number, "
                         f"got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"node attribute {name!r} of node {node!r} must be a number, "
                         f"got {value!r}") from None


def _as_pair(value, name: str, node) -> tuple:
    try:
        x, y = value
    except (TypeError, ValueError):
        raise ValueError(f"node attribute {name!r} of node {node!r} must be a pair (x, y), "
                         f"got {value!r}") from None
    return _as_float(x, name, node), _as_float(y, name, node)


def to_networkx(framework: Framework, result: RigidityResult | None = None):
    """A networkx graph of the framework (a MultiGraph if a bar is doubled).

    Node ``k`` carries ``x``, ``y`` (and ``z`` in 3D) and ``fixed``; every edge carries ``bond``
    (its index) and ``stiffness``, and with ``result`` also ``redundant`` and
    ``cluster``.  The graph attribute ``period_x`` is set when periodic.
    """
    import networkx as nx

    _check_framework(framework)
    b = np.sort(framework.bonds, axis=1)
    multi = len(np.unique(b, axis=0)) < len(b) if len(b) else False
    g = nx.MultiGraph() if multi else nx.Graph()
    if framework.period_x is not None:
        g.graph["period_x"] = float(framework.period_x)
    for k, r in enumerate(framework.positions):
        xyz = dict(zip("xyz", map(float, r)))
        g.add_node(k, **xyz, fixed=bool(framework.fixed[k]))
    for e, (i, j) in enumerate(framework.bonds):
        attrs = {"bond": e, "stiffness": float(framework.stiffness[e])}
        if result is not None:
            attrs["redundant"] = bool(result.redundant[e])
            attrs["cluster"] = int(result.cluster_labels[e])
        g.add_edge(int(i), int(j), **attrs)
    return g


def write_graphml(framework: Framework, path, result: RigidityResult | None = None) -> None:
    """Write the framework (and optionally the rigidity result) as GraphML."""
    import io

    import networkx as nx

    buf = io.BytesIO()
    nx.write_graphml(to_networkx(framework, result), buf)
    atomic_write_bytes(path, buf.getvalue())


def read_graphml(path, *, seed: int = 0) -> Framework:
    """Read a framework from GraphML (node attributes ``x``, ``y``, ``fixed``).

    Nodes without positions get generic random ones (``seed``).
    """
    import networkx as nx

    try:
        g = nx.read_graphml(path)
    except FileNotFoundError:
        raise ValueError(f"graph file not found: {path}") from None
    except Exception as exc:  # malformed XML and the like
        raise ValueError(f"cannot read GraphML file {path}: {exc}") from None
    return framework_from_networkx(g, seed=seed)


def to_pyrigi(framework: Framework, *, pin_boundary: bool = False):
    """A :class:`pyrigi.Graph` of the framework's bars (vertices ``0 … n-1``).

    PyRigi knows no fixed joints: with ``pin_boundary`` the fixed joints are
    tied into one rigid body by the same virtual fan :func:`analyze_rigidity`
    uses, so that PyRigi's free-body answers match ours with respect to the
    boundary (up to the fan's bars).  Parallel bars collapse (PyRigi graphs
    are simple).  The fan is minimally rigid in the plane only: ``pin_boundary``
    refuses a 3D framework.

    Raises
    ------
    ImportError
        When PyRigi is not installed (``pip install pyrigi``; optional).
    """
    try:
        import pyrigi
    except ImportError as exc:
        raise ImportError("to_pyrigi needs the optional package PyRigi: pip install pyrigi") from exc
    _check_framework(framework)
    if pin_boundary:
        _check_planar(framework, "to_pyrigi(pin_boundary=True)")
    edges = [tuple(map(int, e)) for e in framework.bonds]
    if pin_boundary:
        fa, fb = _fan(np.flatnonzero(framework.fixed))
        edges += list(zip(fa.tolist(), fb.tolist()))
    return pyrigi.Graph.from_vertices_and_edges(list(range(framework.n_joints)), edges)
