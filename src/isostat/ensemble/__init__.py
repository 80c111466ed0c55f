"""The ensemble engine: disorder ensembles, reproducible, resumable, from one core to a cluster.

It knows only the task protocol (:class:`EnsembleTask`); the tasks live beside
their physics.

==================  ============================================================
``task``            the task protocol and the exact reduction of blocks
``engine``          :func:`run_ensemble`, :class:`EnsembleOptions`, ``with engine(...)``
``checkpoint``      verified blocks, manifests, one run per resume directory
``executors``       this process, a local pool, a Dask cluster
==================  ============================================================

How an ensemble runs is one frozen :class:`EnsembleOptions` (executor, workers,
scheduler, block size, progress, checkpoint policy).  Which options apply is one
rule: an explicit ``options`` argument is used as given; without one, the
innermost ``with engine(...)`` block's options (and its shared pool / Dask
client) apply; without either, ``EnsembleOptions()``.  No field-by-field
merging.  ``resume_dir`` is a per-call argument (where that ensemble's
checkpoints live), never an option.

Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "checkpoint": ["CheckpointWarning", "VersionPolicy"],
    "engine": ["EnsembleOptions", "EnsembleResult", "run_ensemble", "EnsembleJob", "run_ensembles",
               "concurrently", "Executor", "Engine", "engine", "active_engine",
               "current_options"],
    "executors": ["WorkerPool"],
    "task": ["EnsembleTask", "check_task", "default_block_size", "block_size_for"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("run_ensemble",)

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
