"""The three-dimensional isostatic pile on the body-centred lattice (model §9).

==================  ============================================================
``geometry``        the lattice: layers of square lattices, five unit lower bonds
``network``         piles and their top-down generation; 3D bar-joint arrays
``exact``           the exact bottom-up engine (``O_v = 0``) and the streamed
                    realisation, with layer rescaling; ``rational``: the same in
                    exact arithmetic
``observables``     ``D_z``, ``P_h(δz)``, the zero-force share, ``P(f)`` and their
                    ensemble tasks
``instability``     the critical overload of the top-centre grain (``O_v = 0``)
``elastic``         the elastic response (``O_v > 0``; at ``O_v = 0`` checked against the
                    exact engine) and its ensemble task
==================  ============================================================

A peer of :mod:`isostat.lattice` (which never imports it); it reuses the 2D engine's
counter-based random streams and histogram records.  Compiled kernels (``_kernels``) and
their NumPy reference (``_reference``) are private.  Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "elastic": ["PileResponse3D", "boundary_shift", "pile_response",
                "ElasticSusceptibilityTask3D", "estimated_elastic_resources"],
    "exact": ["DisplacementField3D", "StreamResult3D", "StreamPlan3D", "displacements",
              "stream_realisation", "stream_plan"],
    "geometry": ["Lattice3D"],
    "instability": ["CriticalOverload3D", "critical_overload", "force_response",
                    "fit_depth_decay", "DepthDecay3D", "CriticalOverloadTask3D",
                    "estimated_instability_resources"],
    "network": ["Pile", "PileBonds", "FrameworkArrays", "pile_keys", "generate_pile",
                "framework_arrays", "to_framework", "incoming_forces"],
    "observables": ["SusceptibilityTask3D", "DistributionTask3D", "estimated_resources",
                    "susceptibility_profile", "force_distribution", "zero_force_share",
                    "histogram_field", "growth_rate", "GrowthRate",
                    "ForceDistribution3D"],
    "rational": ["ExactPile", "generate_exact", "displacements_exact"],
}

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
