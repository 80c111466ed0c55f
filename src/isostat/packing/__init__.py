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
``analysis``        one analysis of any packing's contact network
``files``           LAMMPS dump/data, CSV and NPZ packings in and out
``lammps``          packings made by LAMMPS itself
==================  ============================================================

Compiled kernels (``_kernels``, ``_isotropic_kernels``) are private; tuning
constants stay in their modules.  Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "analysis": ["PackingAnalysis", "analyze_packing"],
    "contacts": ["PackingContacts", "ContactTotals", "ContactCount", "ContactFramework", "find_contacts",
                 "count_contacts", "contact_framework", "rigidity_of_packing",
                 "self_stress_count", "ForceDecomposition", "force_decomposition",
                 "PackingSusceptibility", "packing_susceptibility", "PackingRigidity"],
    "files": ["PackingFormat", "ContactCrossCheck", "PackingFile", "detect_format",
              "read_packing", "read_lammps_dump", "read_lammps_data", "read_plain",
              "write_packing", "write_lammps_data"],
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
    "moduli": ["ElasticModuli", "network_moduli", "packing_moduli", "IsotropicSusceptibility",
               "isotropic_susceptibility"],
    "sweeps": ["SweepPoint", "StiffnessSweep", "ExcessScalingFit", "stiffness_sweep",
               "fit_excess_scaling", "degenerate_outer_radius", "SevenDiskRecord",
               "seven_disk_cluster", "seven_disk_example", "StiffnessSweepTask",
               "sweep_from_ensemble", "SuperpositionDetailTask", "fit_excess_matrix"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("generate_packing", "generate_isotropic_packing", "analyze_packing")

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
