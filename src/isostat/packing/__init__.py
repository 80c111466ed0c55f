"""Disk packings: stiff grains make isostatic networks (paper §2.1, model §8).

==================  ============================================================
``gravity``         compression-only piles under gravity, relaxed by FIRE + Newton
``isotropic``       frictionless disks at a target pressure in a periodic box
``contacts``        the contact network: contacts, rattlers, Maxwell count,
                    rigidity, forces, response
``moduli``          bulk and shear moduli
``jamming``         ensembles over isotropic packings, jamming scalings
``sweeps``          stiffness sweeps and the excess-contact scaling
``instability``     finite perturbations of a relaxed packing (paper §4.1)
``stress``          Love–Weber stress, fabric and force chains of the contacts
``analysis``        one analysis of any packing's contact network
``backbone``        contact definitions, the force-aware backbone, physics checks
``files``           LAMMPS dump/data, CSV and NPZ packings in and out
``formats``         LAMMPS data, extended XYZ and GSD writers; their metadata
``vtk``             the contact network as a VTK ``.vtu`` file for ParaView
``lammps``          packings made by LAMMPS itself
``trace``           remove a contact or add a load: rigidity and force changes traced
==================  ============================================================

Compiled kernels (``_kernels``, ``_isotropic_kernels``) are private; tuning
constants stay in their modules.  Names are loaded on first use.

Units
-----
Mean grain diameter ``d = 1``; grain weight ``w_i = m_i g`` with ``g = 1`` and
masses proportional to the disk area, normalised so the mean weight is 1.
Stiffness ``k`` is in units of ``w / d``; a contact force is ``k * overlap``.
The control parameter is the **load-to-stiffness ratio** ``w / (k d) = 1 / k``:
the overlap a single grain weight produces.  Under gravity the load grows with
depth, so the local overlap at ``n`` layers below the surface is about
``n w / (k d)``; :class:`~isostat.packing.sweeps.SweepPoint` also records the
measured mean overlap.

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
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "analysis": ["PackingAnalysis", "analyze_packing"],
    "backbone": ["ForceBackbone", "PhysicsCheck", "select_contacts", "force_backbone",
                 "packing_checks"],
    "contacts": ["PackingContacts", "ContactTotals", "ContactCount", "ContactFramework",
                 "find_contacts", "count_contacts", "contact_framework", "rigidity_of_packing",
                 "anchored_framework", "packing_rank", "self_stress_count", "ForceDecomposition",
                 "force_decomposition",
                 "PackingSusceptibility", "packing_susceptibility", "PackingRigidity"],
    "files": ["PackingFormat", "ContactCrossCheck", "PackingFile", "detect_format",
              "read_packing", "read_lammps_dump", "read_lammps_data", "read_plain",
              "read_extxyz", "read_gsd", "write_packing", "write_lammps_data"],
    "formats": ["save_format", "gsd_available", "packing_metadata"],
    "gravity": ["Packing", "generate_packing", "relax_packing", "packing_forces"],
    "instability": ["PackingPerturbation", "PackingPerturbationTask", "perturb_packing",
                    "top_grain", "PerturbationKind"],
    "isotropic": ["ContactLaw", "Mixture", "IsotropicPacking", "IsotropicRigidity",
                  "generate_isotropic_packing", "relax_isotropic", "find_isotropic_contacts",
                  "count_isotropic_contacts", "isotropic_rigidity", "isotropic_framework",
                  "isotropic_forces"],
    "jamming": ["IsotropicPackingTask", "jamming_sweep", "JammingScaling", "ScalingExponent",
                "jamming_scaling"],
    "lammps": ["load_lammps", "lammps_available", "LammpsRun", "generate_packing_lammps"],
    "moduli": ["ElasticModuli", "network_moduli", "packing_moduli", "packing_hessian",
               "IsotropicSusceptibility", "isotropic_susceptibility"],
    "stress": ["PackingStress", "packing_stress", "ForceChains", "force_chains"],
    "vtk": ["write_vtu", "contact_rigid_clusters", "grain_rigid_clusters"],
    "sweeps": ["SweepPoint", "StiffnessSweep", "ExcessScalingFit", "stiffness_sweep",
               "fit_excess_scaling", "degenerate_outer_radius", "SevenDiskRecord",
               "seven_disk_cluster", "seven_disk_example", "StiffnessSweepTask",
               "sweep_from_ensemble", "SuperpositionDetailTask", "fit_excess_matrix"],
    "trace": ["PerturbationTrace", "perturb_and_trace"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("generate_packing", "generate_isotropic_packing", "analyze_packing")

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
