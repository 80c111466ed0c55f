"""The contact network of a packing: contacts, rattlers, counting, rigidity, forces, response.

:func:`find_contacts`, :func:`count_contacts` (the Maxwell count ``2 n - 1`` of
:mod:`isostat.elastic.linalg`'s floor convention), :func:`contact_framework` (a ``slides_x``
framework: the sideways translation is a declared zero mode), :func:`rigidity_of_packing`
(exact rank), :func:`force_decomposition` (paper eq. "superposition") and
:func:`packing_susceptibility`, both through the one elastic solve.

References
----------
C. F. Moukarzel (1998), §2.1, §3; model §5, §8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isostat._validate import check_choice
from isostat.elastic.framework import Framework
from isostat.elastic.linalg import (MaxwellCount, compatibility_matrix, degrees_of_freedom,
                                    exact_rank, maxwell_count, numerical_rank)
from isostat.elastic.solvers import ElasticMethod
from isostat.elastic.system import ElasticSolution, bond_force_changes, solve_elastic
from isostat.packing import _kernels as _kern
from isostat.packing.gravity import Packing
from isostat.rigidity.analysis import RigidityResult, analyze_rigidity

__all__ = [
    "PackingContacts", "ContactTotals", "ContactCount", "ContactFramework", "find_contacts", "count_contacts",
    "contact_framework", "rigidity_of_packing", "self_stress_count", "ForceDecomposition",
    "force_decomposition", "PackingSusceptibility", "packing_susceptibility", "PackingRigidity",
    "anchored_framework", "packing_rank", "SUSCEPTIBILITY_SOLVERS", "EXACT_RANK_MAX_GRAINS",
]

#: The one redundant-bond count of a packing (:func:`rigidity_of_packing`) is the exact rank
#: up to this many grains (non-generic geometry included) and the pebble game on the
#: anchored contact framework above it (exact for generic positions, as relaxed packings
#: have): the exact rank takes about 1.1 s at 1000 grains and grows about 4x per doubling,
#: the pebble game stays well under a second at 10^4.  Tests check the two agree.
EXACT_RANK_MAX_GRAINS = 1000

#: Solvers of :func:`packing_susceptibility` (elastic methods of
#: :func:`isostat.elastic.system.solve_elastic`; a packing has no exact engine).
SUSCEPTIBILITY_SOLVERS = ("auto", "direct", "pcg", "cg", "dense")


@dataclass(frozen=True)
class PackingContacts:
    """Force-bearing contacts (overlap > 0) of a packing.

    Attributes
    ----------
    i, j : ndarray, shape (m,), int64
        Grain indices, ``i < j``; ``j = -1`` marks a floor contact of grain ``i``.
    force : ndarray, shape (m,)
        Compressive contact force ``k * overlap`` (> 0, units of mean weight).
    overlap : ndarray, shape (m,)
        ``r_i + r_j - |x_i - x_j|`` (or ``r_i - y_i`` at the floor), > 0.
    normal : ndarray, shape (m, 2)
        Unit vector from grain ``i`` towards ``j`` (``(0, -1)`` at the floor), minimum image.
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    overlap: np.ndarray
    normal: np.ndarray

    @property
    def n_contacts(self) -> int:
        return len(self.i)

    @property
    def is_floor(self) -> np.ndarray:
        return self.j < 0


@dataclass(frozen=True)
class ContactTotals:
    """The scalar contact totals of a packing, declared once: the base of
    :class:`ContactCount` (a packing's full count) and of
    :class:`isostat.packing.sweeps.SweepPoint` (one point of a stiffness sweep).

    Attributes
    ----------
    n_grains : int
    contacts : int
        Force-bearing contacts among non-rattlers, floor contacts included.
    maxwell_count : int
        ``2 n_nr - 1`` (``n_nr`` non-rattler grains; the -1 is the global
        horizontal translation that vertical floor bars cannot remove).
    excess_contacts : int
        ``contacts - maxwell_count`` (>= 0 for a rigid network).
    excess_coordination : float
        ``Δz = 2 excess_contacts / n_nr``, the analogue of ``z - z_iso``.
    weak_contacts : int
        Contacts whose force is below ``10 * force_tol`` (not resolved by the tolerance).
    mean_overlap, max_overlap : float
        Over the counted contacts (mean diameters).
    """

    n_grains: int
    contacts: int
    maxwell_count: int
    excess_contacts: int
    excess_coordination: float
    weak_contacts: int
    mean_overlap: float
    max_overlap: float


@dataclass(frozen=True)
class ContactCount(ContactTotals):
    """Isostaticity count of a packing's contact network: the :class:`ContactTotals`
    and the rattlers and floor contacts behind them.

    Attributes
    ----------
    rattlers : ndarray, shape (n,), bool
        Grains with < 2 force-bearing contacts (iteratively).
    n_rattlers : int
    floor_contacts : int
    """

    rattlers: np.ndarray
    n_rattlers: int
    floor_contacts: int

    @property
    def is_isostatic_count(self) -> bool:
        """Contacts equal the Maxwell count (necessary for isostaticity)."""
        return self.excess_contacts == 0


@dataclass(frozen=True)
class ContactFramework:
    """The contact network of a packing as a bar-joint framework.

    Attributes
    ----------
    framework : Framework
        Joints ``0 … n_nr-1`` are the non-rattler grains (in increasing grain
        index), then one **fixed** floor joint per floor contact at ``(x_i, 0)``
        directly below its grain; bars in the order of ``contacts`` (rattler
        contacts dropped); ``period_x = width``; every bar has stiffness ``k``.
    grain : ndarray, shape (n_nr,), int64
        Packing grain index of each free joint.
    force : ndarray, shape (m,)
        Contact force on each bar (compressive > 0).
    is_floor : ndarray, shape (m,), bool
    """

    framework: Framework
    grain: np.ndarray
    force: np.ndarray
    is_floor: np.ndarray

    @property
    def n_grains(self) -> int:
        return len(self.grain)


# ----------------------------------------------------------------------------- contacts

def find_contacts(packing: Packing) -> PackingContacts:
    """All force-bearing contacts (overlap > 0), grain–grain then grain–floor.

    Returns
    -------
    PackingContacts
        Grain–grain pairs sorted by ``(i, j)``, then floor contacts sorted by grain.
    """
    radii = 0.5 * packing.diameters
    pos = np.ascontiguousarray(packing.positions)
    pi, pj, npairs = _kern.build_pairs(pos, packing.width, 2.0 * radii.max())
    pi, pj = pi[:npairs], pj[:npairs]
    v = pos[pj] - pos[pi]
    v[:, 0] -= packing.width * np.round(v[:, 0] / packing.width)
    dist = np.hypot(v[:, 0], v[:, 1])
    overlap = radii[pi] + radii[pj] - dist
    keep = overlap > 0
    order = np.lexsort((pj[keep], pi[keep]))
    gi, gj = pi[keep][order], pj[keep][order]
    ov = overlap[keep][order]
    normal = v[keep][order] / dist[keep][order, None]
    floor = np.nonzero(radii - pos[:, 1] > 0)[0]
    fov = radii[floor] - pos[floor, 1]
    i = np.concatenate([gi, floor]).astype(np.int64)
    j = np.concatenate([gj, -np.ones(len(floor), dtype=np.int64)])
    overlap = np.concatenate([ov, fov])
    normal = np.concatenate([normal, np.tile([0.0, -1.0], (len(floor), 1))]).reshape(-1, 2)
    return PackingContacts(i=i, j=j, force=packing.stiffness * overlap, overlap=overlap,
                           normal=normal)


def _rattlers(n: int, contacts: PackingContacts) -> np.ndarray:
    rattler = np.zeros(n, dtype=bool)
    while True:
        alive = ~rattler[contacts.i] & ((contacts.j < 0) | ~rattler[np.maximum(contacts.j, 0)])
        deg = np.bincount(contacts.i[alive], minlength=n)
        gg = alive & (contacts.j >= 0)
        deg += np.bincount(contacts.j[gg], minlength=n)
        new = (deg < 2) & ~rattler
        if not new.any():
            return rattler
        rattler |= new


def _alive(contacts: PackingContacts, rattler: np.ndarray) -> np.ndarray:
    return ~rattler[contacts.i] & ((contacts.j < 0) | ~rattler[np.maximum(contacts.j, 0)])


def count_contacts(packing: Packing, contacts: PackingContacts | None = None) -> ContactCount:
    """Remove rattlers and compare the contacts with the Maxwell count ``2 n_nr - 1``.

    Examples
    --------
    >>> from isostat.packing.gravity import generate_packing
    >>> c = count_contacts(generate_packing(30, stiffness=1e7, seed=3))
    >>> c.excess_contacts
    0
    """
    if contacts is None:
        contacts = find_contacts(packing)
    n = packing.n_grains
    rattler = _rattlers(n, contacts)
    alive = _alive(contacts, rattler)
    n_nr = int(n - rattler.sum())
    m = int(alive.sum())
    # the floor holds grains only vertically: 2 n_nr - 1 (isostat.elastic.linalg conventions)
    maxwell = degrees_of_freedom(n_nr, 0, slides_x=n_nr > 0, pinned=True) if n_nr else 0
    excess = m - maxwell
    ov = contacts.overlap[alive]
    return ContactCount(
        n_grains=n, rattlers=rattler, n_rattlers=int(rattler.sum()), contacts=m,
        floor_contacts=int((alive & contacts.is_floor).sum()), maxwell_count=maxwell,
        excess_contacts=excess,
        excess_coordination=(2.0 * excess / n_nr) if n_nr else float("nan"),
        weak_contacts=int((contacts.force[alive] < 10 * packing.force_tol).sum()),
        mean_overlap=float(ov.mean()) if m else 0.0,
        max_overlap=float(ov.max()) if m else 0.0)


def contact_framework(packing: Packing, contacts: PackingContacts | None = None) -> ContactFramework:
    """The non-rattler contact network as a :class:`~isostat.elastic.framework.Framework`.

    Floor contacts become bars to **fixed** floor joints at ``(x_i, 0)``, one
    per floor contact, directly below the grain; all fixed joints form one
    rigid body (the floor).  Every floor bar is vertical, so the framework
    declares ``slides_x``: the uniform x-translation of the grains is a known
    zero mode (:mod:`isostat.elastic.linalg`), counted in the Maxwell count ``2 n - 1``
    and projected out by :func:`isostat.elastic.system.solve_elastic`.
    """
    if contacts is None:
        contacts = find_contacts(packing)
    rattler = _rattlers(packing.n_grains, contacts)
    alive = _alive(contacts, rattler)
    grain = np.nonzero(~rattler)[0]
    joint_of = -np.ones(packing.n_grains, dtype=np.int64)
    joint_of[grain] = np.arange(len(grain))
    ci, cj = contacts.i[alive], contacts.j[alive]
    floor = cj < 0
    n_floor = int(floor.sum())
    floor_joint = len(grain) + np.arange(n_floor)
    a = joint_of[ci]
    b = np.empty_like(a)
    b[~floor] = joint_of[cj[~floor]]
    b[floor] = floor_joint
    positions = np.concatenate([packing.positions[grain],
                                np.column_stack([packing.positions[ci[floor], 0],
                                                 np.zeros(n_floor)])])
    fixed = np.zeros(len(positions), dtype=bool)
    fixed[len(grain):] = True
    fw = Framework(positions=positions, bonds=np.column_stack([a, b]), fixed=fixed,
                   period_x=packing.width, stiffness=np.full(len(a), packing.stiffness),
                   slides_x=n_floor > 0)
    return ContactFramework(framework=fw, grain=grain, force=contacts.force[alive],
                            is_floor=floor)


@dataclass(frozen=True)
class PackingRigidity:
    """Rigidity of a packing's contact network (:func:`rigidity_of_packing`): the one count.

    Attributes
    ----------
    rank : int
        Rank of the compatibility matrix at the actual positions: over the rationals
        (:func:`isostat.elastic.linalg.exact_rank`) with ``method == "exact-rank"``, the
        generic rank of the anchored framework with ``method == "anchored-pebble-game"``.
    n_independent : int
        ``rank``.
    n_redundant : int
        ``m - rank``: the self-stresses (each excess contact of a rigid network is one).
    floppy_modes : int
        ``(2 n - 1) - rank``: motions beyond the declared sideways translation.
    isostatic : bool
        No redundant bar and no floppy mode.
    rigid : bool
        No floppy mode.
    zero_modes : int
        Declared zero modes (1: the translation along the floor), not floppy modes.
    maxwell : MaxwellCount
        The count ``2 n - 1`` (:func:`isostat.elastic.linalg.maxwell_count`).
    generic : RigidityResult or None
        The pebble game's *generic* answer on the plain contact framework, for comparison
        (None when asked with ``generic=False``):
        it cannot see that all floor bars are parallel, so on a hyperstatic packing it
        spends one excess contact on the translation (``n_redundant`` one lower, no floppy
        mode).
    anchored : RigidityResult
        The pebble game on :func:`anchored_framework` (one horizontal anchor bar takes up the
        translation the parallel floor bars leave): its rigid clusters and overconstrained
        regions, and the count above :data:`EXACT_RANK_MAX_GRAINS`.
    method : {"exact-rank", "anchored-pebble-game"}
        Which route gave the count.
    """

    rank: int
    n_independent: int
    n_redundant: int
    floppy_modes: int
    isostatic: bool
    rigid: bool
    zero_modes: int
    maxwell: MaxwellCount
    generic: RigidityResult
    anchored: RigidityResult
    method: str = "exact-rank"


def anchored_framework(cf: ContactFramework, joint: int = 0) -> Framework:
    """The contact framework with a horizontal anchor bar (bond 0) from free ``joint`` to an
    extra fixed joint.

    The vertical floor bars are all parallel, so they leave the sideways translation free
    however many there are; the anchor bar takes it up, and the pebble game (which assumes
    generic bar directions) then counts the packing's real redundancy and floppy modes.
    The counts do not depend on ``joint``; which grains the pebble game reports as floppy
    does, so a caller that changes the network (:mod:`isostat.packing.trace`) anchors on a
    grain that stays rigid to the floor.
    """
    fw = cf.framework
    anchor = np.asarray(fw.positions[joint]) + np.array([1.0, 0.0])
    bonds = np.vstack([[[joint, fw.n_joints]], np.asarray(fw.bonds)]).astype(np.int64)
    return Framework(positions=np.vstack([fw.positions, anchor]), bonds=bonds,
                     fixed=np.append(np.asarray(fw.fixed), True), period_x=fw.period_x,
                     stiffness=np.append([float(np.asarray(fw.stiffness)[0])
                                          if fw.n_bonds else 1.0], np.asarray(fw.stiffness)))


def packing_rank(fw: Framework, anchored: RigidityResult) -> tuple[int, str]:
    """``(rank, method)`` of a packing's contact framework ``fw``: the one route of the count.

    The exact rank up to :data:`EXACT_RANK_MAX_GRAINS` free grains, else the generic rank
    from the pebble game on the anchored framework (``anchored``, its result).
    """
    if fw.n_joints - int(np.count_nonzero(fw.fixed)) <= EXACT_RANK_MAX_GRAINS:
        return exact_rank(fw), "exact-rank"
    return fw.n_bonds - int(anchored.n_redundant), "anchored-pebble-game"


def rigidity_of_packing(packing: Packing, contacts: PackingContacts | None = None, *,
                        generic: bool = True) -> PackingRigidity:
    """Rigidity verdict of the contact network, the floor as a known constraint: the one count.

    The vertical floor bars are non-generic (all parallel), so the generic pebble game
    does not answer for the plain contact framework.  Up to :data:`EXACT_RANK_MAX_GRAINS`
    grains the exact rank of the compatibility matrix at the actual positions does, with
    the sideways translation declared as a zero mode (:attr:`Framework.slides_x`); above
    it the pebble game on :func:`anchored_framework` does (generic positions).
    ``isostatic`` then agrees with the contact count :func:`count_contacts`
    (``excess_contacts == 0``) whenever the network is rigid.  ``isostat analyze`` and
    ``isostat packing --rigidity`` both report this count.

    Parameters
    ----------
    packing : Packing
    contacts : PackingContacts, optional
        The contacts to analyse (default :func:`find_contacts`; a file's own list).
    generic : bool
        Also run the pebble game on the plain framework (``PackingRigidity.generic``, a
        comparison only); callers that need just the count skip it (``generic=None``).
    """
    cf = contact_framework(packing, contacts)
    fw = cf.framework
    mc = maxwell_count(fw) if fw.fixed.any() else maxwell_count(fw, pinned=False)
    anchored = analyze_rigidity(anchored_framework(cf))
    rank, method = packing_rank(fw, anchored)
    redundant = fw.n_bonds - rank
    floppy = mc.degrees_of_freedom - rank
    return PackingRigidity(rank=rank, n_independent=rank, n_redundant=redundant,
                           floppy_modes=floppy, isostatic=redundant == 0 and floppy == 0,
                           rigid=floppy == 0, zero_modes=mc.zero_modes, maxwell=mc,
                           generic=analyze_rigidity(fw) if generic else None,
                           anchored=anchored, method=method)


def self_stress_count(cf: ContactFramework) -> int:
    """Dimension of the self-stress space ``m - rank(A)`` by dense SVD (small networks only).

    An independent (floating-point) check of the Maxwell count and of the exact rank:
    an isostatic network has 0, each excess contact of a rigid network adds one.
    One rank threshold: :func:`isostat.elastic.linalg.numerical_rank`.
    """
    A = compatibility_matrix(cf.framework)
    return A.shape[0] - numerical_rank(A) if A.shape[0] else 0


# ----------------------------------------------------------------------------- superposition

@dataclass(frozen=True)
class ForceDecomposition:
    """Contact forces split as ``f = f^s + f^l`` (paper eq. "superposition").

    ``f^l`` is the load-dependent part: the stress of the linear elastic
    contact network (stiffness ``k`` on every bar, geometry of the packing)
    under the grain weights with **zero** length mismatches — the
    minimum-``sum f^2/k`` force set balancing the weights.  It is linear in the
    load and unchanged by ``k -> λ k``.  ``f^s = f - f^l`` lies in the null
    space of the equilibrium matrix: a self-stress, balanced without external
    force, proportional to ``k ε`` (ε the length mismatches), so it scales by
    ``λ`` under ``k -> λ k`` at fixed mismatches.

    Attributes
    ----------
    force, load_part, self_part : ndarray, shape (m,)
        ``f``, ``f^l``, ``f^s`` on the bars of :func:`contact_framework`.
    load_residual : float
        ``|E f^l - W| / |W|`` (how well ``f^l`` balances the weights).
    self_stress_residual : float
        ``|E f^s| / |W|`` (zero for a true self-stress, up to ``force_tol``).
    scales : ndarray, shape (s,)
        Stiffness factors ``λ``.
    self_norm, load_norm : ndarray, shape (s,)
        ``|λ f^s|`` and ``|f^l|`` (the latter constant).
    min_force : ndarray, shape (s,)
        ``min_b (f^l + λ f^s)_b``; negative means a tensile contact is needed.
    tensile : ndarray, shape (s,), int
        Number of bars with ``f^l + λ f^s < 0``.
    self_stress_fraction : float
        ``|f^s| / |f|`` at ``λ = 1``.
    """

    force: np.ndarray
    load_part: np.ndarray
    self_part: np.ndarray
    load_residual: float
    self_stress_residual: float
    scales: np.ndarray
    self_norm: np.ndarray
    load_norm: np.ndarray
    min_force: np.ndarray
    tensile: np.ndarray
    self_stress_fraction: float


def _load_part(cf: ContactFramework, weights: np.ndarray) -> tuple[np.ndarray, ElasticSolution]:
    """Load part ``f^l``: compressions of the elastic network under the weights alone.

    ``solve_elastic`` with ``loads = (0, -w)`` and no length mismatch; the sideways
    translation is the framework's declared zero mode (the weights do not load it).
    With uniform ``k`` these are the minimum-norm forces balancing the weights.
    """
    fw = cf.framework
    F = np.zeros((fw.n_joints, 2))
    F[: cf.n_grains, 1] = -weights
    sol = solve_elastic(fw, loads=F, method="direct")
    if not sol.trusted:
        raise RuntimeError(f"the load part's elastic solve is not trusted: {sol.reason}")
    return bond_force_changes(fw, sol.displacements), sol


def force_decomposition(packing: Packing, scales=None) -> ForceDecomposition:
    """Decompose a packing's contact forces into load and self-stress parts.

    Parameters
    ----------
    packing : Packing
    scales : array_like or None
        Stiffness factors ``λ`` for the scan ``f(λ) = f^l + λ f^s`` of the
        same elastic network with the same length mismatches; default
        ``10**arange(-2, 6.5, 0.5)``.

    Returns
    -------
    ForceDecomposition

    References
    ----------
    C. F. Moukarzel (1998), §2.1, eq. (superposition).
    """
    scales = (10.0 ** np.arange(-2, 6.5, 0.5) if scales is None
              else np.asarray(scales, dtype=np.float64).ravel())
    if scales.size == 0 or np.any(~np.isfinite(scales)) or np.any(scales <= 0):
        raise ValueError("scales must be a non-empty array of finite numbers > 0")
    cf = contact_framework(packing)
    n = cf.n_grains
    loads = np.zeros(2 * n)
    loads[1::2] = packing.weights[cf.grain]  # E f must cancel the weights (0, -w)
    # equilibrium matrix E = A^T: a compression f_b pushes bonds[b, 0] along -d_b and
    # bonds[b, 1] along +d_b, exactly row b of A
    E = compatibility_matrix(cf.framework).T
    f = cf.force
    fl, _ = _load_part(cf, packing.weights[cf.grain])
    fs = f - fl
    wn = np.linalg.norm(loads)
    total = fl[None, :] + scales[:, None] * fs[None, :]
    return ForceDecomposition(
        force=f, load_part=fl, self_part=fs,
        load_residual=float(np.linalg.norm(E @ fl - loads) / wn),
        self_stress_residual=float(np.linalg.norm(E @ fs) / wn),
        scales=scales, self_norm=scales * np.linalg.norm(fs),
        load_norm=np.full(len(scales), np.linalg.norm(fl)),
        min_force=total.min(axis=1), tensile=(total < 0).sum(axis=1),
        self_stress_fraction=float(np.linalg.norm(fs) / np.linalg.norm(f)))


# ----------------------------------------------------------------------------- susceptibility

@dataclass(frozen=True)
class PackingSusceptibility:
    """Linear response of a packing's contact network to a unit floor shift.

    Attributes
    ----------
    stiffness : float
    excess_contacts : int
    floor_grain : int
        Grain (packing index) above the shifted floor joint.
    displacements : ndarray, shape (n_nr, 2)
        Displacements of the non-rattler grains (the sideways translation, a declared
        zero mode, projected out: mean ``u_x = 0``), for a unit upward shift.
    susceptibility : float
        ``D = sum_i |u_i|^2`` (model §5).
    susceptibility_y : float
        ``D_y = sum_i u_{y,i}^2``.
    solver : str
        The elastic method that ran (``"direct:cholespy"``, ``"dense"``...).
    residual, forward_error : float
        Of the elastic solve.
    trusted : bool
        The elastic solve's trust flag.
    """

    stiffness: float
    excess_contacts: int
    floor_grain: int
    displacements: np.ndarray
    susceptibility: float
    susceptibility_y: float
    solver: str
    residual: float = 0.0
    forward_error: float = float("nan")
    trusted: bool = True


def packing_susceptibility(packing: Packing, *, solver: ElasticMethod = "auto"
                           ) -> PackingSusceptibility:
    """Susceptibility ``D`` of the contact network to a unit upward shift of one floor contact.

    The floor joint shifted is the one under the floor grain closest to
    ``x = width / 2``; every other floor joint stays fixed, all bars keep
    their rest length (the analogue of model §4's boundary shift), and the
    linear elastic energy ``1/2 sum_b k (δl_b)^2`` is minimised by
    :func:`isostat.elastic.system.solve_elastic`.

    The horizontal translation of all grains is a zero mode (vertical floor
    bars) that the shift does not load (it exerts no net horizontal force); the
    contact framework declares it (``slides_x``), the solve projects it out
    (mean ``u_x = 0``) and reports it.

    Parameters
    ----------
    packing : Packing
    solver : {"auto", "direct", "pcg", "cg", "dense"}
        The elastic method (:data:`SUSCEPTIBILITY_SOLVERS`); ``"dense"`` is the
        small-system reference.

    References
    ----------
    C. F. Moukarzel (1998), §3; model §4–5.
    """
    solver = check_choice("solver", solver, SUSCEPTIBILITY_SOLVERS)
    cf = contact_framework(packing)
    fw = cf.framework
    n = cf.n_grains
    floor_bars = np.nonzero(cf.is_floor)[0]
    if len(floor_bars) == 0:
        raise ValueError("the packing has no floor contact to perturb")
    xf = fw.positions[fw.bonds[floor_bars, 1], 0]
    bar = floor_bars[np.argmin(np.abs(xf - 0.5 * packing.width))]
    bd = np.zeros((fw.n_joints, 2))
    bd[fw.bonds[bar, 1]] = (0.0, 1.0)
    sol = solve_elastic(fw, boundary_displacement=bd, method=solver)
    u = np.array(sol.displacements[:n], dtype=np.float64)
    u.setflags(write=False)
    return PackingSusceptibility(
        stiffness=packing.stiffness, excess_contacts=count_contacts(packing).excess_contacts,
        floor_grain=int(cf.grain[fw.bonds[bar, 0]]), displacements=u,
        susceptibility=float(np.sum(u**2)), susceptibility_y=float(np.sum(u[:, 1]**2)),
        solver=sol.method, residual=float(sol.residual),
        forward_error=float(sol.forward_error), trusted=bool(sol.trusted))
