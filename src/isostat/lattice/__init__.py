"""The paper's model: contact networks of the vertically oriented triangular lattice (model §1–7).

==================  ============================================================
``geometry``        the lattice, bond kinds and unit vectors (model §1)
``network``         contact networks and their top-down generation (model §2–3)
``perturbation``    boundary shifts and bond stretches (model §4)
``exact``           the exact bottom-up engine and the streaming realisation
                    (model §4–5); ``rational``: the same in exact arithmetic
``solve``           the displacement response: exact engine or elastic solve
``accurate``        accurate elastic solves near the isostatic limit (exact matrix,
                    double-double refinement)
``crossover``       the saturation length ℓ(O_v) of the isostatic transition
``observables``     ``D_y``, ``P_h(δy)`` and their ensemble tasks (model §5)
``scaling``         θ(h), ρ and the weight at δy = 0 at large heights (issue 26)
``response``        response functions and stress statistics (paper §4.1)
``stress``          the stress response to one stretched bond (paper §3)
``pantograph``      lever mechanisms that amplify a stretch (paper §4.2)
``ladder``          the one-dimensional toy model (model §6)
``instability``     finite perturbations: critical overload, cascades
``rigidity``        pebble-game checks of generated networks (model §7)
``io``              saving and loading networks
==================  ============================================================

Compiled kernels (``_kernels``, ``_instability_kernels``, ``_bond_kernels``) and the slow
references they are tested against (``_reference``, ``_instability_reference``)
are private.  Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "accurate": ["ExactStiffness", "AccurateResponse", "exact_stiffness", "accurate_response",
                 "exact_residual"],
    "crossover": ["CrossoverTask", "CrossoverPoint", "CrossoverStudy", "crossover_heights",
                  "crossover_study", "summarise_crossover", "saturation_fit", "study_resources",
                  "check_study_memory", "crossover_ensembles", "summarise_ensembles",
                  "plateau_linear_error"],
    "exact": ["DisplacementField", "StreamResult", "HeightHistograms", "displacements",
              "stream_realisation", "histogram_edges", "perturbation_apex", "StreamPlan",
              "stream_plan", "stream_threads"],
    "geometry": ["Lattice", "lower_neighbours"],
    "instability": ["CriticalOverload", "Cascade", "ElasticRearrangement", "InstabilityTask",
                    "critical_overload", "rearrangement_cascade", "elastic_rearrangement",
                    "bond_critical_overload", "fit_depth_decay", "DepthDecayFit"],
    "io": ["save_network", "load_network"],
    "ladder": ["LadderRealisation", "DecayFit", "LadderEnsemble", "ladder_framework",
               "ladder_realisation", "ladder_ensemble", "fit_decay_length",
               "mean_field_decay_length", "mean_field_decay_length_discrete", "gap_decay_length",
               "LadderTask", "summarise_ladder", "decay_exponent"],
    "network": ["BondArrays", "ContactNetwork", "generate_network", "network_keys",
                "network_from_config"],
    "observables": ["SampleSusceptibility", "susceptibility_sample", "HeightDistribution",
                    "analyse_distribution", "histogram_field", "SusceptibilityTask",
                    "DistributionTask"],
    "pantograph": ["PantographSearch", "Mechanism", "AmplificationStatistics",
                   "BlockedPantograph", "find_pantographs", "minimal_pantograph",
                   "embed_mechanism", "amplification_statistics", "blocked_pantograph_demo",
                   "front_norms", "mechanism_sites", "AmplificationTask", "PantographDensityTask",
                   "summarise_amplification"],
    "perturbation": ["BoundaryShift", "BondStretch", "Perturbation", "default_perturbation"],
    "rational": ["ExactNetwork", "generate_exact", "displacements_exact",
                 "elastic_displacements_exact"],
    "response": ["ResponseIdentity", "MeanResponseScaling", "ForceDistribution", "TailFit",
                 "ResponseScalingTask", "ForceDistributionTask", "summarise_response_scaling",
                 "summarise_force_distribution", "response_identity", "cone_mean_response",
                 "mean_response_scaling", "force_distribution", "fit_tail"],
    "rigidity": ["NetworkRigidityTask"],
    "scaling": ["StudyBins", "study_bins", "ThetaStudyTask", "HeightScaling", "ThetaStudy",
                "analyse_theta_study", "analyse_task_data", "theta_study", "rho_fixed_delta",
                "theta_extrapolation"],
    "solve": ["LatticeResponse", "perturbation_arrays", "lattice_response"],
    "stress": ["ElasticResponse", "StressResponse", "DecayProfile", "StressDecayTask",
               "elastic_response", "stress_response", "decay_profile"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("generate_network", "displacements", "stream_realisation")

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
