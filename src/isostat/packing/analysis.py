"""One analysis of a packing's contact network, whoever made the packing.

:func:`analyze_packing` is what ``isostat packing`` (isostat's own packings, or
``--engine lammps``) and ``isostat analyze FILE`` (a packing read by
:mod:`isostat.packing.files`) both report: the contact count against the Maxwell
count, the redundant bonds and rigid clusters of the pebble game, the force
residual and, on demand, the susceptibility and the overconstrained regions.
It uses only the public API of :mod:`isostat.packing` and
:mod:`isostat.rigidity.analysis`.

Counting convention
-------------------
The floor bars of a packing are all vertical, so the horizontal translation
of all grains is always a zero mode — a non-generic degeneracy the generic
pebble game cannot see (it would spend one contact on it).  The rigidity
analysis therefore adds one horizontal **anchor bar** from the first
non-rattler grain to the floor, inserted first: it removes exactly that mode
and carries no force (the weights have no horizontal part).  With it,
``redundant_bonds`` is the number of independent self-stresses of the real
network (``excess_contacts`` for a rigid one; checked against the SVD rank of
the equilibrium matrix in the tests), ``floppy_modes`` the mechanisms besides
the translation, and ``isostatic`` means no redundant bond and no floppy
mode.

References
----------
C. F. Moukarzel (1998), §2.1; model §7, §8.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from isostat.elastic.framework import Framework
from isostat.packing.contacts import (PackingContacts, anchored_framework, contact_framework,
                                      count_contacts, find_contacts, packing_susceptibility,
                                      rigidity_of_packing)
from isostat.packing.gravity import Packing, packing_forces

__all__ = ["PackingAnalysis", "analyze_packing", "RECORD_FIELDS"]

#: Fields of :meth:`PackingAnalysis.record` (``seconds`` is added by the caller).
RECORD_FIELDS = ("grains", "contacts", "floor_contacts", "rattlers", "maxwell_count",
                 "excess_contacts", "excess_coordination", "weak_contacts", "mean_overlap",
                 "max_overlap", "redundant_bonds", "floppy_modes", "isostatic",
                 "rigid_clusters", "max_force_residual")


@dataclass(frozen=True)
class PackingAnalysis:
    """What :func:`analyze_packing` found.

    Attributes
    ----------
    count : isostat.packing.contacts.ContactCount
        Rattlers removed, contacts against the Maxwell count ``2 n - 1``.
    rigidity : isostat.rigidity.analysis.RigidityResult or None
        Pebble game on the contact framework plus the anchor bar (bond 0); None
        when the network has no non-rattler grain.
    framework : isostat.elastic.framework.Framework or None
        That framework (bond 0 the anchor, then the contacts of ``count``).
    grain : ndarray, shape (n_nr,), int64
        Packing index of each free joint.
    redundant_bonds : int
        Independent self-stresses.
    floppy_modes : int
        Mechanisms other than the horizontal translation.
    isostatic : bool
        ``redundant_bonds == 0 and floppy_modes == 0`` and at least one contact (a
        packing of rattlers only is not isostatic).
    rigid_clusters : int
        Rigid clusters of the pebble game (the floor's cluster included).
    max_force_residual : float
        ``max_i |F_i|`` (units of the mean weight), evaluated afresh by
        :func:`isostat.packing.gravity.packing_forces` (so a packing and the same
        packing read back from a file agree to the bit); the packing record's
        value when its stiffness is unknown (NaN).
    susceptibility : isostat.packing.contacts.PackingSusceptibility or None
    regions : isostat.rigidity.analysis.OverconstrainedRegions or None
        Overconstrained region of every redundant bond (bond indices of ``framework``).
    """

    count: object
    rigidity: object
    framework: Framework | None
    grain: np.ndarray
    redundant_bonds: int
    floppy_modes: int
    isostatic: bool
    rigid_clusters: int
    max_force_residual: float
    susceptibility: object = None
    regions: object = None

    def record(self) -> dict:
        """A flat JSON-ready dict: :data:`RECORD_FIELDS`, then the optional parts."""
        c = self.count
        out = {
            "grains": c.n_grains, "contacts": c.contacts, "floor_contacts": c.floor_contacts,
            "rattlers": c.n_rattlers, "maxwell_count": c.maxwell_count,
            "excess_contacts": c.excess_contacts, "excess_coordination": c.excess_coordination,
            "weak_contacts": c.weak_contacts, "mean_overlap": c.mean_overlap,
            "max_overlap": c.max_overlap, "redundant_bonds": self.redundant_bonds,
            "floppy_modes": self.floppy_modes, "isostatic": self.isostatic,
            "rigid_clusters": self.rigid_clusters,
            "max_force_residual": self.max_force_residual,
        }
        if self.susceptibility is not None:
            s = self.susceptibility
            out["susceptibility"] = s.susceptibility
            out["susceptibility_y"] = s.susceptibility_y
            out["solver"] = s.solver
        if self.regions is not None:
            sizes = self.regions.sizes()
            out["overconstrained_regions"] = len(self.regions)
            out["overconstrained_bonds"] = int(len(np.unique(self.regions.bonds)))
            out["largest_region"] = int(sizes.max()) if len(sizes) else 0
            out["regions_reaching_floor"] = int(np.sum(self.regions.reaches_boundary))
        return out


def analyze_packing(packing: Packing, contacts: PackingContacts | None = None, *,
                    susceptibility: bool = False, regions: bool = False,
                    max_force_residual: float | None = None) -> PackingAnalysis:
    """Count, rigidity and (optionally) susceptibility of a packing's contact network.

    Parameters
    ----------
    packing : isostat.packing.gravity.Packing
    contacts : isostat.packing.contacts.PackingContacts, optional
        Contacts to analyse (default :func:`isostat.packing.contacts.find_contacts`);
        a packing read from a file passes its own (``PackingFile.contacts``).
    susceptibility : bool
        Also solve the elastic response to a unit floor shift
        (:func:`isostat.packing.contacts.packing_susceptibility`, geometric contacts).
    regions : bool
        Also find the overconstrained region of every redundant bond.
    max_force_residual : float, optional
        The residual to report (a file reader's, see
        ``PackingFile.residual_source``); default: evaluated afresh by
        :func:`isostat.packing.gravity.packing_forces`, or the record's value when
        the stiffness is unknown.

    Returns
    -------
    PackingAnalysis

    Examples
    --------
    >>> from isostat.packing import generate_packing
    >>> p = generate_packing(30, stiffness=1e7, seed=3)
    >>> a = analyze_packing(p)
    >>> a.count.excess_contacts, a.redundant_bonds, a.isostatic
    (0, 0, True)
    """
    if contacts is None:
        contacts = find_contacts(packing)
    count = count_contacts(packing, contacts)
    rigidity = framework = None
    redundant = floppy = clusters = 0
    grain = np.zeros(0, dtype=np.int64)
    reg = None
    if susceptibility and not (np.isfinite(packing.stiffness) and packing.stiffness > 0):
        raise ValueError(f"the susceptibility needs the contact stiffness, and this packing's is "
                         f"unknown ({packing.stiffness}): pass it (read_packing stiffness=, "
                         "isostat analyze --stiffness)")
    if count.n_grains - count.n_rattlers > 0:
        # the pebble game is geometric: an unknown stiffness (a file without one) is no obstacle
        rigid = packing if np.isfinite(packing.stiffness) and packing.stiffness > 0 else replace(
            packing, stiffness=1.0)
        cf = contact_framework(rigid, contacts)
        grain = np.asarray(cf.grain)
        framework = anchored_framework(cf)
        # the one count of a packing (exact rank, or the anchored pebble game when large);
        # the anchored pebble game also gives the rigid clusters and regions
        verdict = rigidity_of_packing(rigid, contacts, generic=False)
        rigidity = verdict.anchored
        redundant = int(verdict.n_redundant)
        floppy = int(verdict.floppy_modes)
        clusters = int(rigidity.n_clusters)
        if regions:
            reg = rigidity.overconstrained_regions()
    residual = float(packing.max_force_residual)
    if max_force_residual is not None:
        residual = float(max_force_residual)
    elif np.isfinite(packing.stiffness):
        residual = float(np.max(np.hypot(*packing_forces(packing).T)))
    sus = packing_susceptibility(packing) if susceptibility else None
    return PackingAnalysis(count=count, rigidity=rigidity, framework=framework, grain=grain,
                           redundant_bonds=redundant, floppy_modes=floppy,
                           # no contact network at all is not an isostatic one
                           isostatic=bool(redundant == 0 and floppy == 0 and count.contacts > 0),
                           rigid_clusters=clusters,
                           max_force_residual=residual,
                           susceptibility=sus, regions=reg)
