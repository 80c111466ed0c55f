"""Structural rigidity of bar-joint frameworks: pebble game, incremental sweep, percolation (model §7).

Takes a :class:`isostat.elastic.Framework` (or a bond list) and knows no
contact-network model.

==================  ============================================================
``analysis``        the (2,3) pebble game: rigid clusters, redundant bonds,
                    backbone, numerical cross-checks, GraphML and PyRigi
``percolation``     rigidity percolation of the bond-diluted triangular lattice:
                    one incremental sweep per sample, finite-size scaling
==================  ============================================================

The compiled kernels (``_pebble``, ``_sweep``) are private.  Names are loaded
on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "analysis": ["RigidityResult", "OverconstrainedRegions", "analyze_rigidity", "Backbone",
                 "backbone", "cutting_bonds", "NumericalRigidity", "rigidity_matrix",
                 "numerical_rigidity", "framework_from_edges", "framework_from_networkx",
                 "to_networkx", "write_graphml", "read_graphml", "to_pyrigi"],
    "percolation": ["triangular_lattice", "diluted_lattice", "bond_uniforms", "SpanningSample",
                    "spanning_sample", "SpanningEstimate", "spanning_probability",
                    "spanning_thresholds", "ThresholdEstimate", "estimate_pc", "BackboneData",
                    "backbone_near_pc", "Boundary", "lattice_bonds", "SweepResult", "sweep",
                    "sweep_state", "curve_grid", "SweepTask", "binomial_weights", "canonical",
                    "SweepEnsemble", "sweep_ensemble", "FiniteSizeScaling", "finite_size_scaling",
                    "SpanningBackbone", "spanning_backbone", "canonical_spanning", "Crossing",
                    "measured_crossing", "SpanningTask", "ThresholdTask", "threshold_crossing"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("analyze_rigidity",)

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
