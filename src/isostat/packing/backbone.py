"""The force-aware load-bearing backbone of a packing, and a physics check of any packing.

Contact definitions
-------------------
Which pairs are "in contact" is a choice, made explicitly (:data:`CONTACT_DEFINITIONS`):

``overlap``
    Geometric overlap above the contact tolerance (:func:`~isostat.packing.contacts.find_contacts`,
    a file reader's threshold): every contact carries the model force ``k * overlap``.
``force``
    Contacts whose known force is ``> 0``: a pair-force dump's forces when the file has one,
    else the model forces ``k * overlap`` of the geometric contacts at zero tolerance (for
    isostat's own packings these are the forces :func:`~isostat.packing.gravity.packing_forces`
    balances).
``file``
    The file's own contact list as given (a LAMMPS ``dump local`` of ``compute pair/local``,
    ``isostat analyze --forces``), floor contacts from the geometry.

``isostat analyze`` has always used ``file`` when a force dump is given and ``overlap``
otherwise: that is its default ``auto`` (:data:`DEFAULT_CONTACT_DEFINITION`).

Force rattlers
--------------
After the count rule (:func:`~isostat.packing.contacts.count_contacts`, iterated), a grain is
a **force rattler** when its remaining contacts cannot balance its external load with
compressive (non-negative) contact forces — whatever the forces are:

* with a load ``b_i`` (gravity, ``b_i = (0, -w_i)``): the non-negative least-squares
  residual ``min_{f >= 0} |sum_c f_c u_c + b_i|`` exceeds ``force_tol`` (``u_c`` the unit
  push of contact ``c`` on the grain); e.g. a grain held only by two collinear horizontal
  contacts;
* without a load (isotropic packings): the contact directions do not positively span the
  plane: fewer than 3 contacts, or the largest angular gap between consecutive contact
  directions is ``>= pi - ANGLE_TOL`` (all in a closed half-plane, e.g. two collinear
  contacts) — the idea of jax-md's ``is_force_rattler``.

Both rules are iterated together until no grain is removed.  Separately, a grain is
**unbalanced** when the *given* contact forces leave a residual ``|sum_c f_c u_c + b_i| >
force_tol``: reported (:attr:`ForceBackbone.n_unbalanced`), not removed.

The **backbone** is then the contacts with ``f > 0`` between non-rattlers (floor contacts of
non-rattlers included).

The checks of :func:`packing_checks` are plain records in the verdict vocabulary of the
report's claims (:data:`isostat.figures.claims.VERDICTS`): ``"yes"`` (the number is within
its threshold), ``"no"``, or ``"not comparable"`` (the check could not be made), with the
number and the threshold; the CLI prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isostat.packing.contacts import (EXACT_RANK_MAX_GRAINS, PackingContacts, _alive,
                                      _rattlers, contact_framework, find_contacts,
                                      rigidity_of_packing)
from isostat.packing.gravity import Packing
from isostat.packing.isotropic import (IsotropicPacking, find_isotropic_contacts,
                                       isotropic_forces, isotropic_framework,
                                       isotropic_rigidity)
from isostat.packing.isotropic import _rattlers as _iso_rattlers
from isostat.packing.stress import packing_stress
from isostat.rigidity.analysis import analyze_rigidity

__all__ = ["CONTACT_DEFINITIONS", "DEFAULT_CONTACT_DEFINITION", "ForceBackbone",
           "PhysicsCheck", "select_contacts", "force_backbone", "packing_checks",
           "CONTACT_COUNT_RTOL", "ANGLE_TOL", "SYMMETRY_RTOL"]

#: The contact definitions (module docstring).
CONTACT_DEFINITIONS = ("overlap", "force", "file")
#: ``isostat analyze``'s default: ``file`` with a force dump, ``overlap`` without.
DEFAULT_CONTACT_DEFINITION = "auto"
#: Angular tolerance (radians) of the no-load force-rattler rule.
ANGLE_TOL = 1e-9
#: Contact-definition sensitivity: the counts agree when ``(max - min) / max`` is at most this.
CONTACT_COUNT_RTOL = 0.01
#: The contact virial is symmetric when ``|W_xy - W_yx| / |W|`` is at most this.
SYMMETRY_RTOL = 1e-10
#: The two routes to the packing stress (per-grain Love-Weber moments summed, the contact
#: virial) add the same products in another order: rounding only.
STRESS_VIRIAL_RTOL = 1e-10


def _is_isotropic(packing) -> bool:
    return isinstance(packing, IsotropicPacking)


def _subset(c: PackingContacts, keep) -> PackingContacts:
    return PackingContacts(i=c.i[keep], j=c.j[keep], force=c.force[keep], overlap=c.overlap[keep],
                           normal=np.asarray(c.normal)[keep].reshape(-1, 2))


def select_contacts(packing, definition: str, *, file_contacts: PackingContacts | None = None,
                    overlap_tol: float = 0.0) -> PackingContacts:
    """The contacts of ``packing`` under one definition (module docstring).

    Parameters
    ----------
    packing : Packing or IsotropicPacking
    definition : {"overlap", "force", "file", "auto"}
        ``auto``: ``file`` when ``file_contacts`` is given, else ``overlap``.
    file_contacts : PackingContacts, optional
        The file's own contact list with its forces (``PackingFile.contacts`` of a file read
        with a force dump).
    overlap_tol : float
        The overlap threshold of ``overlap`` (mean diameters).

    Raises
    ------
    ValueError
        ``file`` without a file contact list; ``force`` with no known force (no dump and an
        unknown stiffness).
    """
    if definition == "auto":
        definition = "file" if file_contacts is not None else "overlap"
    if definition not in CONTACT_DEFINITIONS:
        raise ValueError(f"contact definition must be one of {', '.join(CONTACT_DEFINITIONS)} "
                         f"or auto, got {definition!r}")
    geo = find_isotropic_contacts(packing) if _is_isotropic(packing) else find_contacts(packing)
    if definition == "file":
        if file_contacts is None:
            raise ValueError("contact definition 'file' needs the file's own contact list "
                             "(a pair-force dump: isostat analyze --forces DUMP)")
        return file_contacts
    if definition == "overlap":
        return _subset(geo, geo.overlap > overlap_tol)
    if file_contacts is not None:
        return _subset(file_contacts, file_contacts.force > 0)
    k = getattr(packing, "stiffness", 1.0)
    if not (np.isfinite(k) and k > 0):
        raise ValueError("contact definition 'force' needs known forces: a pair-force dump "
                         "(--forces) or the contact stiffness (--stiffness)")
    return _subset(geo, geo.force > 0)


def _loads(packing) -> np.ndarray:
    n = packing.n_grains
    if _is_isotropic(packing):
        return np.zeros((n, 2))
    return np.column_stack([np.zeros(n), -np.asarray(packing.weights, dtype=float)])


def _pushes(packing, c: PackingContacts):
    """(grain, unit push on it, force) for both ends of every contact."""
    n = np.asarray(c.normal, dtype=float).reshape(-1, 2)
    gg = c.j >= 0
    grain = np.concatenate([c.i, c.j[gg]])
    # the force on i points from j to i: -normal; on j: +normal
    push = np.concatenate([-n, n[gg]])
    force = np.concatenate([c.force, c.force[gg]])
    return grain, push, force


def _force_residuals(packing, c: PackingContacts) -> np.ndarray:
    grain, push, force = _pushes(packing, c)
    net = _loads(packing).copy()
    np.add.at(net, grain, force[:, None] * push)
    return np.hypot(net[:, 0], net[:, 1])


#: Radians: two pushes on either side of the load that span pi to within this are taken as
#: antiparallel (rounding of the angles of exactly opposite pushes is ~1e-16).
CONE_ROUNDING = 1e-12


def _cannot_balance(packing, c: PackingContacts, candidates: np.ndarray, tol: float) -> np.ndarray:
    """Grains among ``candidates`` whose contacts cannot balance their load (module docstring).

    Vectorised over grains, in closed form for 2D (the same answer as a non-negative least
    squares per grain): the pushes ``u`` of a grain span a convex cone; a load ``b`` is
    balanced when ``t = -b`` lies in it (the nearest pushes on either side of ``t`` less
    than pi apart, by more than ``CONE_ROUNDING``), else its residual is the distance from ``t`` to the nearest ray
    ``min_u |t - max(t.u, 0) u|`` (the projection on a 2D cone lies on a boundary ray).
    Without a load: fewer than 3 pushes, or an angular gap of at least ``pi - ANGLE_TOL``.
    """
    grain, push, _ = _pushes(packing, c)
    n = packing.n_grains
    load = _loads(packing)
    cand = np.asarray(candidates, dtype=bool)
    count = np.bincount(grain, minlength=n)
    loaded = np.any(load != 0, axis=1)
    out = np.zeros(n, dtype=bool)
    # no load (a box): a cage of at least 3 pushes with no gap of pi
    free = cand & ~loaded
    out[free & (count < 3)] = True
    sel = free[grain] & (count[grain] >= 3)
    if sel.any():
        g, u = grain[sel], push[sel]
        ang = np.arctan2(u[:, 1], u[:, 0])
        order = np.lexsort((ang, g))
        g, ang = g[order], ang[order]
        first = np.r_[True, g[1:] != g[:-1]]
        last = np.r_[g[1:] != g[:-1], True]
        gap = np.full(n, -np.inf)
        inner = ~first
        np.maximum.at(gap, g[inner], ang[inner] - ang[np.nonzero(inner)[0] - 1])
        np.maximum.at(gap, g[first], ang[first] + 2 * np.pi - ang[last])
        hit = np.unique(g)
        out[hit] = gap[hit] >= np.pi - ANGLE_TOL
    # a load: is -b in the cone of the pushes, and if not how far from it
    heavy = cand & loaded
    out[heavy & (count == 0)] = True
    sel = heavy[grain]
    if sel.any():
        g, u = grain[sel], push[sel]
        t = -load[g]
        dot = np.einsum("ij,ij->i", u, t)
        rest = t - np.maximum(dot, 0.0)[:, None] * u
        dist = np.full(n, np.inf)
        np.minimum.at(dist, g, np.hypot(rest[:, 0], rest[:, 1]))
        theta = np.arctan2(t[:, 0] * u[:, 1] - t[:, 1] * u[:, 0], dot)  # from t to u
        left = np.full(n, np.inf)
        right = np.full(n, np.inf)
        pos, neg = theta >= 0, theta <= 0
        np.minimum.at(left, g[pos], theta[pos])
        np.minimum.at(right, g[neg], -theta[neg])
        # antiparallel pushes (a lattice) span pi up to rounding: a half-plane's edge, not a cone
        inside = left + right < np.pi - CONE_ROUNDING
        hit = np.unique(g)
        out[hit] = ~inside[hit] & (dist[hit] > tol)
    return out


@dataclass(frozen=True)
class ForceBackbone:
    """What :func:`force_backbone` found (module docstring for the definitions).

    Attributes
    ----------
    count_rattlers : ndarray, shape (n,), bool
        Rattlers of the count rule alone (iterated, as ``count_contacts``).
    rattlers : ndarray, shape (n,), bool
        Rattlers of the count rule and the force rule together (iterated).
    force_rattlers : ndarray, shape (n,), bool
        ``rattlers & ~count_rattlers``: grains only the force rule removes.
    unbalanced : ndarray, shape (n,), bool
        Non-rattlers whose given contact forces leave a residual above ``force_tol``.
    max_force_residual : float
        ``max |sum f u + b|`` over non-rattlers with the given forces (units of the forces).
    contacts : PackingContacts
        The backbone: contacts with ``f > 0`` between non-rattlers.
    maxwell_count : int
        Of the backbone (``2 n - 1`` on a floor, ``2 n - 1`` in a periodic box with its size).
    excess_contacts : int
        ``backbone contacts - maxwell_count``.
    rank : int
        Rank of the backbone's compatibility matrix (``rank_method``).
    rank_method : str
        ``exact-rank`` or ``anchored-pebble-game`` (above ``EXACT_RANK_MAX_GRAINS``).
    n_redundant, floppy_modes : int
        Self-stresses and mechanisms of the backbone from that rank.
    pebble_redundant : int
        Redundant bonds of the pebble game (anchored framework on a floor; the plain
        periodic framework in a box, whose trivial motions differ: compare with care).
    rigid_clusters : int
        Rigid clusters of the pebble game.
    moduli_allowed : bool
        The backbone is rigid (no floppy mode) and not empty: elastic moduli are defined.
    reason : str
        Why ``moduli_allowed`` is False ("ok" when it is True).
    """

    count_rattlers: np.ndarray
    rattlers: np.ndarray
    force_rattlers: np.ndarray
    unbalanced: np.ndarray
    max_force_residual: float
    contacts: PackingContacts
    grains: int
    maxwell_count: int
    excess_contacts: int
    rank: int
    rank_method: str
    n_redundant: int
    floppy_modes: int
    pebble_redundant: int
    rigid_clusters: int
    moduli_allowed: bool
    reason: str

    @property
    def n_force_rattlers(self) -> int:
        return int(self.force_rattlers.sum())

    @property
    def n_unbalanced(self) -> int:
        return int(self.unbalanced.sum())

    def record(self) -> dict:
        """A flat JSON-ready dict (``backbone_*`` fields)."""
        return {
            "backbone_grains": self.grains,
            "backbone_contacts": int(self.contacts.n_contacts),
            "count_rattlers": int(self.count_rattlers.sum()),
            "force_rattlers": self.n_force_rattlers,
            "unbalanced_grains": self.n_unbalanced,
            "backbone_maxwell_count": self.maxwell_count,
            "backbone_excess_contacts": self.excess_contacts,
            "backbone_rank": self.rank, "backbone_rank_method": self.rank_method,
            "backbone_redundant": self.n_redundant, "backbone_floppy_modes": self.floppy_modes,
            "backbone_pebble_redundant": self.pebble_redundant,
            "backbone_rigid_clusters": self.rigid_clusters,
            "moduli_allowed": self.moduli_allowed, "moduli_reason": self.reason,
        }


def _count_rattlers(packing, c: PackingContacts) -> np.ndarray:
    if _is_isotropic(packing):
        return _iso_rattlers(packing.n_grains, c)
    return _rattlers(packing.n_grains, c)


def _alive_of(c: PackingContacts, rattler: np.ndarray) -> np.ndarray:
    return _alive(c, rattler)


def force_backbone(packing, contacts: PackingContacts | None = None, *,
                   force_tol: float | None = None) -> ForceBackbone:
    """Rattlers by count and by force balance, the compression-only backbone and its rigidity.

    Parameters
    ----------
    packing : Packing or IsotropicPacking
    contacts : PackingContacts, optional
        The contacts with their forces (default: the geometric ones, :func:`select_contacts`
        ``overlap``).
    force_tol : float, optional
        Force-balance tolerance (default ``packing.force_tol``; for an isotropic packing
        ``force_tol * pressure``, its force unit).

    Returns
    -------
    ForceBackbone
    """
    if contacts is None:
        contacts = select_contacts(packing, "overlap")
    if force_tol is None:
        force_tol = float(packing.force_tol)
        if _is_isotropic(packing):
            force_tol *= float(packing.pressure)
    n = packing.n_grains
    positive = _subset(contacts, contacts.force > 0)
    count_r = _count_rattlers(packing, positive)
    rattler = count_r.copy()
    while True:
        rattler |= _count_rattlers_given(packing, positive, rattler)
        live = _subset(positive, _alive_of(positive, rattler))
        new = _cannot_balance(packing, live, ~rattler, force_tol) & ~rattler
        if not new.any():
            break
        rattler |= new
    backbone = _subset(positive, _alive_of(positive, rattler))
    residual = _force_residuals(packing, backbone)
    unbalanced = (residual > force_tol) & ~rattler
    max_res = float(residual[~rattler].max()) if (~rattler).any() else 0.0
    n_nr = int(n - rattler.sum())
    m = backbone.n_contacts
    if n_nr == 0:
        rank, method, redundant, floppy, pebble, clusters = 0, "none", 0, 0, 0, 0
        maxwell = 0
    elif _is_isotropic(packing):
        net = isotropic_framework(packing, backbone)
        if n_nr <= EXACT_RANK_MAX_GRAINS:
            rig = isotropic_rigidity(packing, net)
            rank, method = rig.rank, rig.method
            redundant, floppy, maxwell = rig.n_redundant, rig.floppy_modes, rig.maxwell_count
        else:
            rank, method, redundant, floppy, maxwell = -1, "not computed", -1, -1, 2 * n_nr - 1
        peb = analyze_rigidity(net.framework)
        pebble, clusters = int(peb.n_redundant), int(peb.n_clusters)
    else:
        rig = rigidity_of_packing(packing, backbone, generic=False)
        rank, method = int(rig.rank), rig.method
        redundant, floppy = int(rig.n_redundant), int(rig.floppy_modes)
        maxwell = int(rig.maxwell.degrees_of_freedom)
        pebble, clusters = int(rig.anchored.n_redundant), int(rig.anchored.n_clusters)
    if n_nr == 0 or m == 0:
        allowed, reason = False, "the backbone is empty: every grain is a rattler"
    elif floppy < 0:
        allowed, reason = False, "the backbone's rank was not computed (too large)"
    elif floppy > 0:
        allowed, reason = False, (f"the backbone is floppy ({floppy} floppy modes): elastic "
                                  "moduli are not defined")
    else:
        allowed, reason = True, "ok"
    return ForceBackbone(count_rattlers=count_r, rattlers=rattler,
                         force_rattlers=rattler & ~count_r, unbalanced=unbalanced,
                         max_force_residual=max_res, contacts=backbone, grains=n_nr,
                         maxwell_count=int(maxwell), excess_contacts=int(m - maxwell),
                         rank=int(rank), rank_method=method, n_redundant=int(redundant),
                         floppy_modes=int(floppy), pebble_redundant=pebble,
                         rigid_clusters=clusters, moduli_allowed=allowed, reason=reason)


def _count_rattlers_given(packing, c: PackingContacts, rattler: np.ndarray) -> np.ndarray:
    """The count rule on the contacts among non-rattlers (iterated)."""
    return _count_rattlers(packing, _subset(c, _alive_of(c, rattler))) | rattler


# ----------------------------------------------------------------------------- checks

@dataclass(frozen=True)
class PhysicsCheck:
    """One row of :func:`packing_checks`.

    Attributes
    ----------
    name : str
    verdict : {"yes", "no", "not comparable"}
        ``"yes"`` when ``value <= threshold`` (the report's claims vocabulary).
    value : float
        The number checked (NaN when skipped).
    threshold : float
        Pass when ``value <= threshold``.
    detail : str
        What was compared, in words.
    """

    name: str
    verdict: str
    value: float
    threshold: float
    detail: str

    def record(self) -> dict:
        return {"name": self.name, "verdict": self.verdict, "value": self.value,
                "threshold": self.threshold, "detail": self.detail}


def _row(name, value, threshold, detail) -> PhysicsCheck:
    value = float(value)
    if not np.isfinite(value):
        return PhysicsCheck(name, "not comparable", float("nan"), float(threshold), detail)
    return PhysicsCheck(name, "yes" if value <= threshold else "no", value, float(threshold),
                        detail)


def _virial(packing, c: PackingContacts) -> np.ndarray:
    """``W = sum_c f_c r_c (x) n_c`` (branch vector ``r``; floor contacts from ``y = 0``)."""
    normal = np.asarray(c.normal, dtype=float).reshape(-1, 2)
    pos = np.asarray(packing.positions, dtype=float)
    gg = c.j >= 0
    r = np.zeros_like(normal)
    v = pos[c.j[gg]] - pos[c.i[gg]]
    if _is_isotropic(packing):
        v -= packing.box * np.round(v / packing.box)
    else:
        v[:, 0] -= packing.width * np.round(v[:, 0] / packing.width)
    r[gg] = v
    # floor contact: the floor pushes up on grain i at height y_i; branch from floor to grain,
    # force direction (0, 1) = -normal
    r[~gg] = np.column_stack([np.zeros((~gg).sum()), -pos[c.i[~gg], 1]])
    return np.einsum("c,ca,cb->ab", np.asarray(c.force, dtype=float), r, normal)


def packing_checks(packing, contacts: PackingContacts, *, by_definition: dict | None = None,
                   backbone: ForceBackbone | None = None,
                   force_tol: float | None = None) -> list[PhysicsCheck]:
    """A physics check of a packing: rows of (name, verdict, number, threshold).

    Rows: ``force_balance`` (largest residual of the given contact forces on a backbone grain,
    against ``force_tol``); ``maxwell_calladine`` (``|excess - (redundant - floppy)|`` of the
    backbone, 0); ``rank_vs_pebble_game`` (``|exact redundant - pebble redundant|``, 0; skipped
    above ``EXACT_RANK_MAX_GRAINS`` and in a periodic box); ``virial_symmetry``
    (``|W_xy - W_yx| / |W|`` of the contact virial, :data:`SYMMETRY_RTOL`); ``stress_vs_virial``
    (the per-grain Love–Weber stress moments of :func:`isostat.packing.stress.packing_stress`
    summed, against the contact virial, relative, :data:`STRESS_VIRIAL_RTOL`); ``virial_load``
    (under gravity: ``|W_yy - sum_i w_i y_i| / sum_i w_i y_i``, which force balance makes 0,
    threshold ``force_tol sum_i y_i / sum_i w_i y_i``; in a box: the contact virial pressure
    ``tr W / 2A`` against :func:`isotropic_forces`' virial, relative, 1e-9);
    ``contact_definitions`` (``(max - min) / max`` of the contact counts under each
    definition in ``by_definition``, :data:`CONTACT_COUNT_RTOL`).

    Parameters
    ----------
    packing : Packing or IsotropicPacking
    contacts : PackingContacts
        The contacts analysed (the chosen definition).
    by_definition : dict of str to PackingContacts, optional
        Contacts under every available definition (default: only ``contacts``).
    backbone : ForceBackbone, optional
        Of ``contacts`` (default computed).
    force_tol : float, optional
        As :func:`force_backbone`.
    """
    if backbone is None:
        backbone = force_backbone(packing, contacts, force_tol=force_tol)
    if force_tol is None:
        force_tol = float(packing.force_tol) * (float(packing.pressure)
                                                if _is_isotropic(packing) else 1.0)
    rows = [_row("force_balance", backbone.max_force_residual, force_tol,
                 "max |sum f u + load| over backbone grains with the given forces")]
    b = backbone
    mc = np.nan if b.floppy_modes < 0 else abs(b.excess_contacts - (b.n_redundant
                                                                    - b.floppy_modes))
    rows.append(_row("maxwell_calladine", mc, 0,
                     f"backbone: contacts - Maxwell count = {b.excess_contacts}, redundant - "
                     f"floppy = {b.n_redundant} - {b.floppy_modes} ({b.rank_method})"))
    if b.rank_method == "exact-rank" and not _is_isotropic(packing):
        rp = abs(b.n_redundant - b.pebble_redundant)
    else:
        rp = np.nan
    rows.append(_row("rank_vs_pebble_game", rp, 0,
                     f"redundant bonds: {b.rank_method} {b.n_redundant}, pebble game "
                     f"{b.pebble_redundant}" + ("" if np.isfinite(rp) else
                                               " (skipped: no exact rank above EXACT_RANK_MAX_GRAINS, or a periodic box where "
                                               "the pebble game's trivial motions differ)")))
    W = _virial(packing, b.contacts)
    norm = float(np.linalg.norm(W))
    # Stress vs virial: the Love-Weber per-grain stress moments of packing_stress summed over
    # grains, against this module's own contact virial (tension-positive vs compressive sign)
    st = packing_stress(packing, b.contacts)
    rows.append(_row("stress_vs_virial",
                     float(np.linalg.norm(st.moment.sum(axis=0) + W)) / norm if norm else np.nan,
                     STRESS_VIRIAL_RTOL,
                     "|sum_i Love-Weber moment_i + W| / |W| (two routes to the packing stress)"))
    rows.append(_row("virial_symmetry", abs(W[0, 1] - W[1, 0]) / norm if norm else np.nan,
                     SYMMETRY_RTOL, "|W_xy - W_yx| / |W| of the backbone's contact virial"))
    if _is_isotropic(packing):
        _, p_kernel = isotropic_forces(packing)
        p_contacts = float(np.trace(W)) / (2.0 * packing.area)
        rows.append(_row("virial_load", abs(p_contacts - p_kernel) / abs(p_kernel)
                         if p_kernel else np.nan, 1e-9,
                         f"contact virial pressure {p_contacts:.6g} vs kernel {p_kernel:.6g}"))
    else:
        nr = ~b.rattlers
        y = np.asarray(packing.positions)[nr, 1]
        wy = float(np.sum(np.asarray(packing.weights)[nr] * y))
        rows.append(_row("virial_load", abs(W[1, 1] - wy) / wy if wy else np.nan,
                         force_tol * float(np.sum(y)) / wy if wy else 0.0,
                         f"W_yy {W[1, 1]:.8g} vs sum w y {wy:.8g} over backbone grains"))
    if by_definition is None:
        by_definition = {"given": contacts}
    counts = {k: int(v.n_contacts) for k, v in by_definition.items()}
    hi, lo = max(counts.values()), min(counts.values())
    rows.append(_row("contact_definitions", (hi - lo) / hi if hi else 0.0, CONTACT_COUNT_RTOL,
                     "contacts: " + ", ".join(f"{k} {v}" for k, v in counts.items())))
    return rows
