"""Finite perturbations of relaxed disk packings: contacts opened and formed (paper §4.1).

The experiment the paper argues for: take a relaxed, compression-only packing
(:mod:`isostat.packing.gravity`), perturb it slightly — an extra weight on one top
grain, or a small change of one radius — and re-relax it with the same
minimiser.  If stiff packings are isostatic and isostatic networks amplify
perturbations, a vanishing perturbation should still open and form contacts,
possibly far away, and move grains by much more than the perturbation's own
elastic scale.

* :func:`perturb_packing` — one perturbation of one packing: the contacts
  opened and formed, their distance from the perturbed grain, the grain
  displacements and their amplification.
* :class:`PackingPerturbationTask` — one sample (fresh packing, perturbation)
  for :func:`isostat.ensemble.engine.run_ensemble`, so sweeps over stiffness and
  perturbation size get error bars over packings.

Only the public API of :mod:`isostat.packing` is used (``generate_packing``,
``relax_packing``, ``find_contacts``, ``count_contacts``).

Definitions
-----------
* Reference state: the packing re-relaxed by the same minimiser *without*
  perturbation (null control), so that minimiser noise on near-zero contacts
  is not counted as a rearrangement; how many contacts the null control itself
  changes is reported (``null_changed``).
* Contacts are the force-bearing ones of :func:`isostat.packing.contacts.find_contacts`
  (overlap > 0), identified by the grain pair (floor = -1).  Contacts involving
  a rattler before *and* after are ignored (a rattler's contacts are not part
  of the load-bearing network).
* Distance of a contact from the perturbation: from the perturbed grain's
  centre to the contact point (the midpoint of the two centres; the grain's
  foot for a floor contact), minimum image in ``x``.  **Reach** = the largest
  such distance over contacts opened or formed (0 when none changed).
* Displacement amplification: ``max_i |Δx_i|`` divided by the perturbation's
  own elastic scale, ``Δw / k`` (the overlap an extra weight Δw makes on one
  contact) for a weight, ``|Δd| / 2`` for a radius change.

Units as :mod:`isostat.packing`: mean diameter 1, mean weight 1, ``k`` in w/d.

References
----------
C. F. Moukarzel (1998), §2.1 and §4.1; model §8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from isostat._random import int_seed
from isostat._validate import check_int, check_real
from isostat.packing.contacts import count_contacts, find_contacts
from isostat.packing.gravity import generate_packing, relax_packing

__all__ = ["PackingPerturbation", "PackingPerturbationTask", "perturb_packing",
           "top_grain", "PerturbationKind"]

PerturbationKind = Literal["weight", "radius"]


@dataclass(frozen=True)
class PackingPerturbation:
    """One perturbation of one relaxed packing and what the re-relaxation changed.

    Attributes
    ----------
    kind : {"weight", "radius"}
    grain : int
        Perturbed grain.
    size : float
        Extra weight (units of the mean weight) or relative diameter change ``Δd / d``.
    contacts_opened, contacts_formed : int
        Load-bearing contacts lost / gained.
    opened_distance, formed_distance : ndarray
        Distance of each opened / formed contact from the perturbed grain (diameters).
    perturbation_reach : float
        Largest of those distances (0 if nothing changed).
    max_displacement, mean_displacement : float
        ``max_i |Δx_i|`` and its mean over grains (diameters).
    amplification : float
        ``max_displacement`` over the perturbation's elastic scale (module docstring).
    displacement_distance : float
        Distance from the perturbed grain of the grain that moved most.
    excess_before, excess_after : int
        Excess contacts over the Maxwell count, before and after.
    force_tol : float
        Tolerance of the first relaxation (units of the mean weight).
    residual_before, residual_after : float
        ``max_i |F_i|`` of the packing before and after re-relaxation.
    converged : bool
        The re-relaxation met ``force_tol`` (the first relaxation's tolerance).
    steps : int
        FIRE steps of the re-relaxation.
    null_changed : int
        Contacts that differ between the packing and its re-relaxation *without*
        perturbation (the null control; the comparison above is made against that
        re-relaxed state).
    packing : Packing
        The re-relaxed packing.
    """

    kind: str
    grain: int
    size: float
    stiffness: float
    contacts_opened: int
    contacts_formed: int
    opened_distance: np.ndarray = field(repr=False)
    formed_distance: np.ndarray = field(repr=False)
    perturbation_reach: float = 0.0
    max_displacement: float = 0.0
    mean_displacement: float = 0.0
    amplification: float = 0.0
    displacement_distance: float = 0.0
    excess_before: int = 0
    excess_after: int = 0
    force_tol: float = 0.0
    residual_before: float = 0.0
    residual_after: float = 0.0
    converged: bool = False
    steps: int = 0
    null_changed: int = 0
    packing: object = field(default=None, repr=False)


def top_grain(packing) -> int:
    """The grain whose top (``y + d/2``) is highest."""
    return int(np.argmax(packing.positions[:, 1] + 0.5 * packing.diameters))


def _contact_keys(packing, contacts, rattler) -> dict:
    keep = ~rattler[contacts.i] & ((contacts.j < 0) | ~rattler[np.maximum(contacts.j, 0)])
    out = {}
    pos = packing.positions
    for a, b, ok in zip(contacts.i, contacts.j, keep):
        if not ok:
            continue
        a, b = int(a), int(b)
        if b < 0:
            point = np.array([pos[a, 0], 0.0])
        else:
            v = pos[b] - pos[a]
            v[0] -= packing.width * round(v[0] / packing.width)
            point = pos[a] + 0.5 * v
        out[(min(a, b), max(a, b)) if b >= 0 else (a, -1)] = point
    return out


def _distance(width, p, q) -> float:
    dx = q[0] - p[0]
    dx -= width * round(dx / width)
    return math.hypot(dx, q[1] - p[1])


def perturb_packing(packing, kind: PerturbationKind = "weight", size: float = 1e-3, *,
                    grain: int | None = None) -> PackingPerturbation:
    """Perturb one grain of a relaxed packing, re-relax with the same minimiser, compare.

    Parameters
    ----------
    packing : Packing
        A relaxed packing (:func:`isostat.packing.gravity.generate_packing`).
    kind : {"weight", "radius"}
        ``"weight"``: add ``size`` (units of the mean weight, > -w of that grain) to the
        grain's weight.  ``"radius"``: multiply its diameter by ``1 + size``
        (``|size| <= 0.1``; weight kept, so the perturbation is purely geometric).
    size : float
        Perturbation size, non-zero.
    grain : int, optional
        Perturbed grain; default :func:`top_grain`.

    Returns
    -------
    PackingPerturbation

    Examples
    --------
    >>> from isostat.packing import generate_packing
    >>> p = generate_packing(30, stiffness=1e5, seed=2)
    >>> r = perturb_packing(p, "weight", 1e-6)
    >>> r.converged, r.residual_after <= r.force_tol
    (True, True)
    """
    if kind not in ("weight", "radius"):
        raise ValueError(f"kind must be 'weight' or 'radius', got {kind!r}")
    n = packing.n_grains
    g = top_grain(packing) if grain is None else check_int("grain", grain, 0, n - 1)
    if kind == "weight":
        size = check_real("size", size, minimum=-float(packing.weights[g]), strict_minimum=True)
    else:
        size = check_real("size", size, minimum=-0.1, maximum=0.1)
    if size == 0.0:
        raise ValueError("size must be non-zero")
    if kind == "weight":
        w = np.array(packing.weights)
        w[g] += size
        perturbed = replace(packing, weights=w)
        scale = abs(size) / packing.stiffness
    else:
        d = np.array(packing.diameters)
        d[g] *= 1.0 + size
        perturbed = replace(packing, diameters=d)
        scale = 0.5 * abs(d[g] - packing.diameters[g])
    after = relax_packing(perturbed, packing.stiffness, force_tol=packing.force_tol)
    # Null control: the same re-relaxation without the perturbation.  It is the
    # reference state, so minimiser noise on near-zero contacts is not counted.
    original = packing
    packing = relax_packing(original, original.stiffness, force_tol=original.force_tol)
    null_changed = len(set(_contact_keys(original, find_contacts(original),
                                         count_contacts(original).rattlers))
                       ^ set(_contact_keys(packing, find_contacts(packing),
                                           count_contacts(packing).rattlers)))
    c0, c1 = find_contacts(packing), find_contacts(after)
    n0, n1 = count_contacts(packing, c0), count_contacts(after, c1)
    rattler = n0.rattlers & n1.rattlers
    k0 = _contact_keys(packing, c0, rattler)
    k1 = _contact_keys(after, c1, rattler)
    centre = packing.positions[g]
    opened = np.array([_distance(packing.width, centre, k0[key]) for key in k0 if key not in k1])
    formed = np.array([_distance(packing.width, centre, k1[key]) for key in k1 if key not in k0])
    du = after.positions - packing.positions
    du[:, 0] -= packing.width * np.round(du[:, 0] / packing.width)
    mag = np.hypot(du[:, 0], du[:, 1])
    imax = int(np.argmax(mag))
    reach = float(max(opened.max(initial=0.0), formed.max(initial=0.0)))
    return PackingPerturbation(
        kind=kind, grain=g, size=float(size), stiffness=packing.stiffness,
        contacts_opened=len(opened), contacts_formed=len(formed), opened_distance=opened,
        formed_distance=formed, perturbation_reach=reach, max_displacement=float(mag.max()),
        mean_displacement=float(mag.mean()), amplification=float(mag.max() / scale),
        displacement_distance=_distance(packing.width, centre, packing.positions[imax]),
        excess_before=n0.excess_contacts, excess_after=n1.excess_contacts,
        force_tol=packing.force_tol, residual_before=packing.max_force_residual,
        residual_after=after.max_force_residual,
        converged=bool(after.converged and after.max_force_residual <= packing.force_tol),
        steps=after.steps - original.steps, null_changed=null_changed, packing=after)


@dataclass(frozen=True)
class PackingPerturbationTask:
    """One sample: a fresh packing (seed from the sample's SeedSequence), one perturbation.

    Per-sample fields: ``contacts_opened``, ``contacts_formed``, ``perturbation_reach``,
    ``max_displacement``, ``amplification``, ``excess_before``, ``null_changed``,
    ``converged``.
    """

    n_grains: int
    stiffness: float
    size: float
    kind: str = "weight"
    polydispersity: float = 0.1
    name: str = field(default="packing_perturbation", init=False)

    per_sample = ("contacts_opened", "contacts_formed", "perturbation_reach",
                  "max_displacement", "amplification", "excess_before", "null_changed",
                  "converged")
    summed = ()

    def __post_init__(self) -> None:
        check_int("n_grains", self.n_grains, minimum=2)
        check_real("stiffness", self.stiffness, 0.0, 1e10, strict_minimum=True)
        if self.kind not in ("weight", "radius"):
            raise ValueError(f"kind must be 'weight' or 'radius', got {self.kind!r}")

    def params(self) -> dict:
        return {"n_grains": self.n_grains, "stiffness": self.stiffness, "size": self.size,
                "kind": self.kind, "polydispersity": self.polydispersity}

    def sample(self, seed) -> dict:
        pseed = int_seed(seed)
        p = generate_packing(self.n_grains, stiffness=self.stiffness,
                             polydispersity=self.polydispersity, seed=pseed)
        r = perturb_packing(p, self.kind, self.size)
        return {"contacts_opened": r.contacts_opened, "contacts_formed": r.contacts_formed,
                "perturbation_reach": r.perturbation_reach,
                "max_displacement": r.max_displacement, "amplification": r.amplification,
                "excess_before": r.excess_before, "null_changed": r.null_changed,
                "converged": r.converged and p.converged}
