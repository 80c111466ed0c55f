"""Perturb and trace: remove one contact or add one load and follow rigidity and forces.

:func:`perturb_and_trace` takes a packing's contact network (:func:`contact_framework`) and
one perturbation — a removed contact ``(i, j)`` (``j = -1`` the floor) or an extra load
``(grain, fx, fy)`` — and reports

(a) rigidity: the floppy modes before and after (the one count of
    :func:`~isostat.packing.contacts.rigidity_of_packing`: exact rank up to
    :data:`~isostat.packing.contacts.EXACT_RANK_MAX_GRAINS` grains, the anchored pebble game
    above), the rigid-cluster labels of the pebble game on the anchored framework before and
    after, the clusters that lose rigidity and the grains of a new mechanism;
(b) forces: the exact change ``δf`` of every contact force, or the statement that the
    forces are undefined (a mechanism, or an unbalanced sideways load).

Sign convention: forces are compressive positive and ``A`` is the compatibility matrix
(``δl = A u``), so the balance of an extra external load ``δF`` at the free grains reads
``Aᵀ δf + δF = 0`` (the paper's ``Aᵀ δf = δF`` with the load taken as the reaction).

This is the packing analogue of :func:`isostat.lattice.solve.elastic_rearrangement`: an
isostatic network answers a load by one unique, exactly solvable set of force changes and
a removed contact by a mechanism (model §4, paper §4.1).

References
----------
C. F. Moukarzel (1998), §2.1, §4.1; model §4, §7–8.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat.elastic.framework import Framework
from isostat.elastic.linalg import compatibility_matrix, maxwell_count
from isostat.elastic.system import bond_force_changes, solve_elastic
from isostat.packing.contacts import (ContactFramework, PackingContacts, _alive, _rattlers,
                                      anchored_framework, contact_framework, find_contacts,
                                      packing_rank)
from isostat.packing.gravity import Packing
from isostat.rigidity.analysis import RigidityResult, analyze_rigidity

__all__ = ["PerturbationTrace", "perturb_and_trace"]

#: A grain belongs to a mechanism when its displacement exceeds this share of the largest.
_MECHANISM_REL = 1e-6
#: Force balance of the force changes, relative to the load (checked, raised on failure).
_BALANCE_RTOL = 1e-9


@dataclass(frozen=True)
class PerturbationTrace:
    """What one perturbation does to a packing's contact network (:func:`perturb_and_trace`).

    Bars are those of :func:`contact_framework` (non-rattler contacts, in contact order).

    Attributes
    ----------
    perturbation : {"remove-contact", "add-load"}
    contact : tuple (i, j) or None
        The removed contact (``j = -1`` the floor).
    load : tuple (grain, fx, fy) or None
        The added load (units of the mean weight).
    bar : int
        Bar of the removed contact (``-1`` for a load).
    floppy_before, floppy_after : int
        Floppy modes (the sideways translation excluded), by exact rank up to
        ``EXACT_RANK_MAX_GRAINS`` grains, else by the anchored pebble game.
    redundant_before, redundant_after : int
        Redundant bars (self-stresses), same count.
    count_method : {"exact-rank", "anchored-pebble-game"}
    clusters_before, clusters_after : ndarray, int64
        Rigid-cluster label of every bar (pebble game on :func:`anchored_framework`; the
        anchor bar left out); ``clusters_after`` lacks the removed bar.  After a removal the
        pebble game is **recomputed** on the new network (O(n)), not updated incrementally.
    boundary_before, boundary_after : int
        Label of the floor's cluster (``-1``: none).
    clusters_lost : ndarray, int64
        Labels (before) of the clusters that lose rigidity: their remaining bars fall into
        more than one cluster after, or they were rigid to the floor and no longer are.
    mechanism_grains : ndarray, int64
        Packing grains that move in the new mechanism (empty when none appears): the
        displacement ``u`` with ``A u = e_b`` (the removed bar stretched, every other bar
        rigid), i.e. the one new vector of the null space of the compatibility matrix after
        the removal, from a sparse elastic solve; grains with ``|u| > 1e-6 max |u|``.  When
        the network was already floppy it is the pebble game's region instead.
    floppy_region : ndarray, int64
        Packing grains rigid to the floor before and not after (pebble game).
    forces_defined : bool
        Whether the new forces are determined by statics / elasticity.
    reason : str
        Why forces are undefined, or which solve gave them.
    force_before : ndarray, shape (m,)
    delta_force : ndarray, shape (m,)
        Change of every bar force (compressive positive; the removed bar's is ``-f_b``);
        NaN when ``forces_defined`` is False.
    max_delta_force : float
        ``max |δf|`` (NaN when undefined).
    balance_residual : float
        ``max_grain |Aᵀ δf + δF|_grain / max_grain |δF|_grain`` (<= 1e-9, checked; NaN when
        undefined).
    distance : ndarray, shape (m,)
        Distance of each contact point from the perturbed grain (or the removed contact's
        point), minimum image along x, mean diameters.
    profile_edges : ndarray, shape (k + 1,)
        Unit distance bins.
    profile : ndarray, shape (k,)
        ``max |δf|`` over the contacts in each bin (NaN in empty bins or when undefined).
    decay_rate : float
        ``-slope`` of a least-squares line through ``log`` of the non-zero bin maxima
        against the bin centres (per mean diameter; > 0 decays, NaN with < 3 bins).
    """

    perturbation: str
    contact: tuple | None
    load: tuple | None
    bar: int
    floppy_before: int
    floppy_after: int
    redundant_before: int
    redundant_after: int
    count_method: str
    clusters_before: np.ndarray
    clusters_after: np.ndarray
    boundary_before: int
    boundary_after: int
    clusters_lost: np.ndarray
    mechanism_grains: np.ndarray
    floppy_region: np.ndarray
    forces_defined: bool
    reason: str
    force_before: np.ndarray
    delta_force: np.ndarray
    max_delta_force: float
    balance_residual: float
    distance: np.ndarray
    profile_edges: np.ndarray
    profile: np.ndarray
    decay_rate: float

    @property
    def new_floppy_modes(self) -> int:
        return self.floppy_after - self.floppy_before

    def record(self) -> dict:
        """JSON-ready ``trace_*`` fields (declared in :mod:`isostat.cli.schemas`)."""
        return {
            "trace_perturbation": self.perturbation,
            "trace_floppy_before": self.floppy_before,
            "trace_floppy_after": self.floppy_after,
            "trace_redundant_before": self.redundant_before,
            "trace_redundant_after": self.redundant_after,
            "trace_clusters_lost": int(len(self.clusters_lost)),
            "trace_mechanism_grains": int(len(self.mechanism_grains)),
            "trace_forces_defined": bool(self.forces_defined),
            "trace_reason": self.reason,
            "trace_max_delta_force": float(self.max_delta_force),
            "trace_balance_residual": float(self.balance_residual),
            "trace_decay_rate": float(self.decay_rate),
        }


def _count(fw: Framework, anchored: RigidityResult) -> tuple[int, int, str]:
    """``(floppy, redundant, method)``: the one count of ``rigidity_of_packing``."""
    mc = maxwell_count(fw) if fw.fixed.any() else maxwell_count(fw, pinned=False)
    rank, method = packing_rank(fw, anchored)
    return mc.degrees_of_freedom - rank, fw.n_bonds - rank, method


def _rigid_to_floor(res: RigidityResult, fw: Framework, n_free: int) -> np.ndarray:
    """Free joints touched by a bar of the floor's cluster (anchor bar 0 skipped)."""
    out = np.zeros(n_free, dtype=bool)
    if res.boundary_cluster < 0:
        return out
    bonds = np.asarray(fw.bonds)
    ends = bonds[np.asarray(res.cluster_labels)[1:] == res.boundary_cluster].ravel()
    out[ends[ends < n_free]] = True
    return out


def _without_bar(cf: ContactFramework, bar: int) -> ContactFramework:
    fw = cf.framework
    keep = np.ones(fw.n_bonds, dtype=bool)
    keep[bar] = False
    new = Framework(positions=fw.positions, bonds=np.asarray(fw.bonds)[keep], fixed=fw.fixed,
                    period_x=fw.period_x, stiffness=np.asarray(fw.stiffness)[keep],
                    slides_x=bool(cf.is_floor[keep].any()))
    return ContactFramework(framework=new, grain=cf.grain, force=cf.force[keep],
                            is_floor=cf.is_floor[keep])


def _contact_points(packing: Packing, contacts: PackingContacts) -> np.ndarray:
    r = 0.5 * packing.diameters[contacts.i]
    p = packing.positions[contacts.i] + contacts.normal * (r - 0.5 * contacts.overlap)[:, None]
    p[contacts.is_floor, 1] = 0.0
    return p


def _profile(dist: np.ndarray, df: np.ndarray):
    edges = np.arange(0.0, np.floor(dist.max()) + 2.0) if len(dist) else np.array([0.0, 1.0])
    prof = np.full(len(edges) - 1, np.nan)
    which = np.minimum(np.digitize(dist, edges) - 1, len(prof) - 1)
    a = np.abs(df)
    if np.all(np.isfinite(a)):
        for k in np.unique(which):
            prof[k] = a[which == k].max()
    centres = 0.5 * (edges[1:] + edges[:-1])
    ok = np.isfinite(prof) & (prof > 0)
    rate = float("nan")
    if ok.sum() >= 3:
        rate = float(-np.polyfit(centres[ok], np.log(prof[ok]), 1)[0])
    return edges, prof, rate


def _isostatic_statics(A: sp.csr_matrix, dF: np.ndarray) -> np.ndarray:
    """``δf`` with ``Aᵀ δf = -δF`` for a square-up-to-translation ``A`` (m = 2 n - 1).

    The x rows of ``Aᵀ`` sum to zero (floor bars are vertical, grain bars internal), so one
    is dropped and the remaining square system is solved exactly (sparse LU).
    """
    AT = sp.csc_matrix(A.T)
    rows = np.arange(1, AT.shape[0])            # drop the x row of the first free grain
    return spla.spsolve(sp.csc_matrix(AT[rows]), -dF[rows])


def _bar_of(contacts, bar_contact, remove_contact) -> int:
    """The bar of the contact ``(i, j)`` (either order; ``-1`` is the floor), or ValueError."""
    a, b = (int(v) for v in remove_contact)
    if a == -1:
        a, b = b, a
    elif b != -1 and a > b:
        a, b = b, a
    hit = np.flatnonzero((contacts.i[bar_contact] == a) & (contacts.j[bar_contact] == b))
    if len(hit) == 0:
        raise ValueError(f"remove_contact: ({a}, {b}) is not a contact between non-rattler "
                         "grains of this network")
    return int(hit[0])


def perturb_and_trace(packing: Packing, contacts: PackingContacts | None = None, *,
                      remove_contact=None, add_load=None) -> PerturbationTrace:
    """Remove one contact or add one load and trace rigidity and contact forces.

    Exactly one of ``remove_contact`` and ``add_load`` is given.

    Rigidity: floppy modes and redundant bars before and after by the one count of
    :func:`~isostat.packing.contacts.rigidity_of_packing` (exact rank to 1000 grains, the
    anchored pebble game above); rigid clusters by the pebble game on the anchored
    framework, **recomputed** from scratch after a removal (O(n)), not an incremental
    removal.  The grains of a new mechanism are the support of the one displacement with
    ``A u = e_b`` (the removed bar's elongation alone), found by a sparse elastic solve of
    the network before the removal (rest-length change ``e_b``): exact when the network
    was rigid, and the residual ``|A u - e_b|`` tells whether the bar was independent.

    Forces (compression positive, ``Aᵀ δf + δF = 0`` at every free grain):

    * load on an isostatic network: the unique statics solution, by an exact sparse solve;
    * load on a rigid hyperstatic network, or removal of a redundant contact: the elastic
      solve :func:`~isostat.elastic.system.solve_elastic` with the contact stiffness ``k``
      (a removal releases the bar's force ``f_b`` as a load ``-a_b f_b`` on its ends);
    * removal of an independent contact (every contact of an isostatic network): the
      network becomes a mechanism, forces are undefined (NaN), no number is reported;
    * a load with net ``fx != 0``: the frictionless floor cannot balance it, undefined;
    * a load on a floppy network: undefined.

    Defined force changes are checked: ``max_grain |Aᵀ δf + δF| <= 1e-9 max_grain |δF|``
    (``RuntimeError`` otherwise).

    Parameters
    ----------
    packing : Packing
    contacts : PackingContacts, optional
        Default :func:`find_contacts`.
    remove_contact : (i, j), optional
        Grain indices of a contact (order free; ``-1`` for the floor).
    add_load : (grain, fx, fy), optional
        Extra force on one non-rattler grain, units of the mean weight.

    Returns
    -------
    PerturbationTrace

    Examples
    --------
    >>> from isostat.packing.gravity import generate_packing
    >>> p = generate_packing(30, stiffness=1e7, seed=3)
    >>> t = perturb_and_trace(p, add_load=(int(p.positions[:, 1].argmax()), 0.0, -0.1))
    >>> t.forces_defined, t.balance_residual < 1e-9
    (True, True)
    """
    if (remove_contact is None) == (add_load is None):
        raise ValueError("give exactly one of remove_contact=(i, j) and add_load=(grain, fx, fy)")
    if contacts is None:
        contacts = find_contacts(packing)
    cf = contact_framework(packing, contacts)
    fw = cf.framework
    n = cf.n_grains
    alive = _alive(contacts, _rattlers(packing.n_grains, contacts))
    bar_contact = np.flatnonzero(alive)           # contact index of every bar
    points = _contact_points(packing, contacts)[alive]
    joint_of = -np.ones(packing.n_grains, dtype=np.int64)
    joint_of[cf.grain] = np.arange(n)

    origin = (points[_bar_of(contacts, bar_contact, remove_contact)] if remove_contact
              is not None else packing.positions[int(add_load[0])])
    # anchor on the floor grain farthest from the perturbation (see _anchored)
    bonds = np.asarray(fw.bonds)
    on_floor = np.unique(bonds[cf.is_floor, 0]) if cf.is_floor.any() else np.arange(min(n, 1))
    dx = packing.positions[cf.grain[on_floor]] - origin
    dx[:, 0] -= packing.width * np.round(dx[:, 0] / packing.width)
    anchor = int(on_floor[np.argmax(np.hypot(dx[:, 0], dx[:, 1]))]) if len(on_floor) else 0
    anchored_before = analyze_rigidity(anchored_framework(cf, anchor))
    floppy_b, redundant_b, method = _count(fw, anchored_before)
    A = compatibility_matrix(fw)                  # free joints 0 … n-1 first (contact_framework)
    k = float(packing.stiffness)
    m = fw.n_bonds

    contact = load = None
    bar = -1
    dF = np.zeros(2 * n)
    if remove_contact is not None:
        bar = _bar_of(contacts, bar_contact, remove_contact)
        contact = (int(contacts.i[bar_contact][bar]), int(contacts.j[bar_contact][bar]))
        origin = points[bar]
        after = _without_bar(cf, bar)
        anchored_after = analyze_rigidity(anchored_framework(after, anchor))
        floppy_a, redundant_a, _ = _count(after.framework, anchored_after)
        # the bar's force, released: the load -a_b f_b on its ends
        dF = -np.asarray(A[bar].todense()).ravel() * cf.force[bar]
        kind = "remove-contact"
    else:
        g, fx, fy = int(add_load[0]), float(add_load[1]), float(add_load[2])
        if not 0 <= g < packing.n_grains or joint_of[g] < 0:
            raise ValueError(f"add_load: grain {g} is not a non-rattler grain of this packing")
        if not (np.isfinite(fx) and np.isfinite(fy)) or fx == fy == 0.0:
            raise ValueError("add_load: the force (fx, fy) must be finite and non-zero")
        load = (g, fx, fy)
        origin = packing.positions[g]
        after, anchored_after = cf, anchored_before
        floppy_a, redundant_a = floppy_b, redundant_b
        dF[2 * joint_of[g]:2 * joint_of[g] + 2] = (fx, fy)
        kind = "add-load"

    labels_b = np.asarray(anchored_before.cluster_labels)[1:]
    labels_a = np.asarray(anchored_after.cluster_labels)[1:]
    keep = np.ones(m, dtype=bool)
    if bar >= 0:
        keep[bar] = False
    floor_b = _rigid_to_floor(anchored_before, fw, n)
    floor_a = _rigid_to_floor(anchored_after, after.framework, n)
    lost = []
    if bar >= 0:
        bar_after = np.cumsum(keep) - 1           # index of a kept bar after the removal
        for c in np.unique(labels_b):
            members = np.flatnonzero((labels_b == c) & keep)
            if len(members) == 0:
                continue
            la = labels_a[bar_after[members]]
            if len(np.unique(la)) > 1 or (c == anchored_before.boundary_cluster
                                          and np.any(la != anchored_after.boundary_cluster)):
                lost.append(int(c))
    floppy_region = cf.grain[floor_b & ~floor_a]

    # the new mechanism: A u = e_b through the network before the removal
    mechanism = np.zeros(0, dtype=np.int64)
    if bar >= 0 and floppy_a > floppy_b:
        if floppy_b == 0:
            eps = np.zeros(m)
            eps[bar] = 1.0
            sol = solve_elastic(fw, rest_length_change=eps, method="auto")
            u = np.array(sol.displacements[:n], dtype=np.float64)
            # u is defined up to the sideways translation: take it out where the grains
            # stay rigid to the floor (pebble game), else at the median
            ref = u[floor_a, 0] if floor_a.any() else u[:, 0]
            u[:, 0] -= np.median(ref)
            size = np.hypot(u[:, 0], u[:, 1])
            mechanism = cf.grain[size > _MECHANISM_REL * size.max()]
        else:
            mechanism = floppy_region

    # forces
    df = np.full(m, np.nan)
    reason = ""
    balance = float("nan")
    if kind == "remove-contact" and floppy_a > floppy_b:
        reason = ("the removed contact was independent: the network becomes a mechanism "
                  f"({floppy_a - floppy_b} new floppy mode), forces are undefined")
    elif floppy_a > 0:
        reason = f"the network is floppy ({floppy_a} floppy modes): forces are undefined"
    elif abs(dF[0::2].sum()) > 1e-12 * np.abs(dF).max():
        reason = ("the load has a net sideways component, which the frictionless floor cannot "
                  "balance (periodic sides): the pile slides, forces are undefined")
    else:
        Aa = compatibility_matrix(after.framework)
        if redundant_a == 0:
            dfa = _isostatic_statics(Aa, dF)
            reason = "isostatic: unique statics solution (exact sparse solve)"
        else:
            F = np.zeros((after.framework.n_joints, 2))
            F[:n] = dF.reshape(-1, 2)
            sol = solve_elastic(after.framework, loads=F, method="auto")
            if not sol.trusted:
                raise RuntimeError(f"the elastic solve is not trusted: {sol.reason}")
            dfa = bond_force_changes(after.framework, sol.displacements)
            reason = f"hyperstatic: elastic solve with contact stiffness k = {k:g} ({sol.method})"
        res = (Aa.T @ dfa + dF).reshape(-1, 2)
        scale = np.hypot(*dF.reshape(-1, 2).T).max()
        balance = float(np.hypot(res[:, 0], res[:, 1]).max() / scale)
        if not balance <= _BALANCE_RTOL:
            raise RuntimeError(f"force changes do not balance the load: relative residual "
                               f"{balance:.3g} > {_BALANCE_RTOL:g}")
        df[keep] = dfa
        if bar >= 0:
            df[bar] = -cf.force[bar]

    d = points - origin
    d[:, 0] -= packing.width * np.round(d[:, 0] / packing.width)
    dist = np.hypot(d[:, 0], d[:, 1])
    edges, prof, rate = _profile(dist, df)
    defined = bool(np.all(np.isfinite(df)))
    for arr in (labels_b, labels_a, df, dist, edges, prof):
        arr.setflags(write=False)
    return PerturbationTrace(
        perturbation=kind, contact=contact, load=load, bar=bar, floppy_before=int(floppy_b),
        floppy_after=int(floppy_a), redundant_before=int(redundant_b),
        redundant_after=int(redundant_a), count_method=method, clusters_before=labels_b,
        clusters_after=labels_a, boundary_before=int(anchored_before.boundary_cluster),
        boundary_after=int(anchored_after.boundary_cluster),
        clusters_lost=np.asarray(lost, dtype=np.int64), mechanism_grains=mechanism,
        floppy_region=floppy_region, forces_defined=defined, reason=reason,
        force_before=cf.force, delta_force=df,
        max_delta_force=float(np.abs(df).max()) if defined and m else float("nan"),
        balance_residual=balance, distance=dist, profile_edges=edges, profile=prof,
        decay_rate=rate)
