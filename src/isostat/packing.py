"""Compression-only disk packings under gravity: stiff grains make isostatic networks.

The public façade of three modules, one concept each: :mod:`isostat.packing_relaxation`
(deposition and relaxation), :mod:`isostat.packing_contacts` (the contact network: counting,
rigidity, forces, response) and :mod:`isostat.packing_sweeps` (stiffness sweeps, the scaling
fit, the seven-disk example).  ``from isostat.packing import ...`` keeps working.

The paper's central claim (§2.1, model §8): the contact network of a
polydisperse, frictionless, cohesionless packing becomes exactly isostatic as
the stiffness-to-load ratio grows, because self-stresses (of order ``k ε``)
would need tensile contacts.  This module turns the argument into a
measurement:

* :func:`generate_packing` — ``N`` polydisperse disks dropped under gravity on
  a rigid floor, periodic in ``x``, one-sided harmonic contacts of stiffness
  ``k``, relaxed to static equilibrium by a compiled FIRE minimiser with
  cell-list neighbour search (finished by safeguarded Newton iterations and
  checked to be a local minimum), to ``max_i |F_i| <= force_tol * w``.
* :func:`find_contacts`, :func:`count_contacts` — the force-bearing contact
  network, rattlers, and the Maxwell count of the non-rattler grains.
* :func:`contact_framework` — the network as an :class:`isostat.framework.Framework`
  (floor contacts are bars to fixed floor joints directly below the grain).
* :func:`stiffness_sweep`, :func:`fit_excess_scaling` — the excess contact
  number over many decades of ``w / (k d)`` and its scaling exponent.
* :func:`force_decomposition` — the paper's eq. "superposition",
  ``f = f^s + f^l``, on the elastic network of a packing.
* :func:`seven_disk_example` — the overconstrained hexagonal cluster of
  Fig. "degenerate" and which contact opens when one radius is detuned.
* :func:`packing_susceptibility` — the susceptibility ``D`` (model §5) of a
  packing's contact network to a unit shift of one floor contact.

Without gravity: :mod:`isostat.packing_isotropic` (periodic box at a target pressure, the
jamming literature's protocol), :mod:`isostat.packing_moduli` (bulk and shear moduli),
:mod:`isostat.packing_jamming` (ensembles over packings and the jamming scalings).

Units
-----
Mean grain diameter ``d = 1``; grain weight ``w_i = m_i g`` with ``g = 1`` and
masses proportional to the disk area, normalised so the mean weight is 1.
Stiffness ``k`` is in units of ``w / d``; a contact force is ``k * overlap``.
The control parameter is the **load-to-stiffness ratio** ``w / (k d) = 1 / k``:
the overlap a single grain weight produces.  Under gravity the load grows with
depth, so the local overlap at ``n`` layers below the surface is about
``n w / (k d)``; :class:`SweepPoint` also records the measured mean overlap.

Resolution
----------
Positions are float64, so a contact force is resolved only to about
``k ulp(y_max)`` per contact: at ``k = 1e8`` and a pile 20 diameters high that
is ~4e-7 w, at ``k = 1e8`` and 70 diameters ~1.4e-6 w.  The default tolerance
``1e-6 w`` is therefore reachable up to ``k ~ 1e8`` for piles of a few hundred
grains and ``k ~ 1e7`` for ``N ~ 5000``; beyond that ``converged`` is False
(stated, not hidden).

Counting
--------
With a flat frictionless floor and periodic sides, a uniform horizontal
translation of all grains is always a zero mode (floor contacts are vertical
bars), so a rigid contact network of ``n`` non-rattler grains needs
``2 n - 1`` contacts: the **Maxwell count** here is ``2 n - 1`` and the
network is isostatic when it has exactly that many contacts and no
self-stress.  Under gravity a grain is stable with two contacts (the weight is
an external load), so a **rattler** is a grain left with fewer than two
force-bearing contacts (the floor counts as one) after iteratively removing
rattlers — in practice only grains resting alone on the floor.

References
----------
C. F. Moukarzel (1998), §2.1, eq. (superposition), Figs. "packs" and "degenerate";
model §5, §8.
E. Bitzek et al., Phys. Rev. Lett. 97, 170201 (2006) (FIRE).
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003)
(``z - z_iso ~ (phi - phi_c)^{1/2} ~ (p/k)^{1/2}`` for harmonic contacts).
"""

from __future__ import annotations

from isostat.packing_contacts import (SUSCEPTIBILITY_SOLVERS, ContactCount, ContactFramework,
                                      ForceDecomposition, PackingContacts, PackingRigidity,
                                      PackingSusceptibility, contact_framework, count_contacts,
                                      find_contacts, force_decomposition, packing_susceptibility,
                                      rigidity_of_packing, self_stress_count)
from isostat.packing_relaxation import (DEFAULT_FORCE_TOL, DEFAULT_MAX_STEPS, DT_MAX, DT_MIN,
                                        DT_START, K_STAGE_FACTOR, K_START_PER_LAYER,
                                        MAX_OVERLAP_FRACTION, MAX_POLYDISPERSITY,
                                        MAX_SADDLE_ESCAPES, NEWTON_BACKTRACKS,
                                        NEWTON_FULL_TOL, NEWTON_MAX_ITER, NEWTON_MAX_STEP,
                                        NEWTON_START_TOL, SADDLE_CURVATURE_TOL, SADDLE_KICK, SKIN,
                                        STAGE_FORCE_TOL, Packing, generate_packing, packing_forces,
                                        relax_packing)
from isostat.packing_sweeps import (EXACT_RIGIDITY_MAX_GRAINS, JAMMING_EXPONENT, ExcessScalingFit,
                                    SevenDiskRecord, StiffnessSweep, SweepPoint,
                                    degenerate_outer_radius, fit_excess_scaling,
                                    seven_disk_cluster, seven_disk_example, stiffness_sweep)

__all__ = [
    "DEFAULT_FORCE_TOL", "JAMMING_EXPONENT", "Packing", "PackingContacts", "ContactCount",
    "ContactFramework", "generate_packing", "relax_packing", "find_contacts", "count_contacts",
    "contact_framework", "rigidity_of_packing", "self_stress_count", "SweepPoint",
    "StiffnessSweep", "ExcessScalingFit", "stiffness_sweep", "fit_excess_scaling",
    "ForceDecomposition", "force_decomposition", "degenerate_outer_radius", "SevenDiskRecord",
    "seven_disk_cluster", "seven_disk_example", "PackingSusceptibility", "packing_susceptibility",
    "packing_forces", "PackingRigidity", "SUSCEPTIBILITY_SOLVERS", "EXACT_RIGIDITY_MAX_GRAINS",
    "DEFAULT_MAX_STEPS", "DT_MAX", "DT_MIN", "DT_START", "K_STAGE_FACTOR", "K_START_PER_LAYER",
    "MAX_POLYDISPERSITY", "MAX_SADDLE_ESCAPES", "NEWTON_BACKTRACKS", "NEWTON_FULL_TOL",
    "NEWTON_MAX_ITER", "NEWTON_MAX_STEP", "NEWTON_START_TOL", "SADDLE_CURVATURE_TOL",
    "SADDLE_KICK", "SKIN", "STAGE_FORCE_TOL", "MAX_OVERLAP_FRACTION",
]
