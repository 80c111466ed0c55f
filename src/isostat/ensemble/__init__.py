"""The ensemble engine: disorder ensembles, reproducible, resumable, from one core to a cluster.

It knows only the task protocol (:class:`EnsembleTask`); the tasks live beside
their physics.

==================  ============================================================
``task``            the task protocol and the exact reduction of blocks
``engine``          :func:`run_ensemble`, :class:`EnsembleOptions`, ``with engine(...)``
``checkpoint``      verified blocks, manifests, one run per resume directory
``executors``       this process, a local pool, a Dask cluster
==================  ============================================================

Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "checkpoint": ["CheckpointWarning", "VersionPolicy"],
    "engine": ["EnsembleResult", "run_ensemble", "Executor", "Engine", "engine", "active_engine"],
    "executors": ["WorkerPool"],
    "task": ["EnsembleTask", "check_task", "default_block_size"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("run_ensemble",)

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
