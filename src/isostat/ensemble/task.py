"""The task protocol of the ensemble engine, and the exact reduction of samples into blocks.

A task is one sampled observable (model §5): a frozen, picklable record whose
``sample(seed)`` computes one realisation.  The engine knows nothing else of the
physics; the tasks live beside their observables (``isostat.lattice.observables``,
``isostat.packing.sweeps``, ...).  This module is what every executor runs:
:func:`_run_block` computes consecutive samples and :func:`_merge` reduces them
exactly (per-sample fields concatenated by index, summed fields added), so the
result does not depend on where or in which order blocks ran.
"""

from __future__ import annotations

import json
import math
from typing import Any, Protocol, runtime_checkable

import numpy as np

from isostat._random import sample_seed

__all__ = ["EnsembleTask", "check_task", "default_block_size", "block_size_for"]

# ---------------------------------------------------------------------------
# The task protocol.


@runtime_checkable
class EnsembleTask(Protocol):
    """What :func:`run_ensemble` needs of a task (one sampled observable).

    A task is a frozen dataclass (picklable: it travels to pool and Dask
    workers) in the module of its physics, with

    * ``name`` — a short stable string (recorded in checkpoints);
    * ``per_sample`` — tuple of field names kept *per sample* (scalars or
      fixed-shape arrays), concatenated in sample order by the merge;
    * ``summed`` — tuple of field names *added* across samples (integer counts
      or other exact reductions only: the merge must not depend on order);
    * ``params() -> dict`` — every parameter that changes a sample, JSON-able
      (checkpoints are matched on it);
    * ``sample(seed) -> dict`` — one realisation from a
      :class:`numpy.random.SeedSequence` (turned into a generator with
      ``np.random.default_rng(seed)``), returning at least every
      ``per_sample`` and ``summed`` field (and optionally ``"solver"``).

    Optionally ``estimated_sample_seconds() -> float`` (decides pool versus
    this process without timing a first block).  :func:`check_task` verifies
    all of this before any work starts.
    """

    name: str
    per_sample: tuple
    summed: tuple

    def params(self) -> dict: ...

    def sample(self, seed) -> dict: ...


#: Field names the merge uses itself (a task must not use them).
_RESERVED_FIELDS = ("index", "solvers")


def check_task(task) -> None:
    """``ValueError`` naming everything ``task`` lacks of :class:`EnsembleTask` (else None).

    Checked without computing a sample: ``name`` is a non-empty string,
    ``per_sample`` and ``summed`` are tuples of distinct field names (not
    overlapping, not the merge's own ``index``/``solvers``), ``params`` and
    ``sample`` are callable and ``params()`` returns a JSON-able dict.
    """
    what = type(task).__name__
    problems = []
    name = getattr(task, "name", None)
    if not isinstance(name, str) or not name:
        problems.append("a 'name' (non-empty str)" if name is None else
                        f"'name' must be a non-empty str, got {name!r}")
    fields = {}
    for attr in ("per_sample", "summed"):
        value = getattr(task, attr, None)
        if value is None:
            problems.append(f"a '{attr}' tuple of field names")
        elif not isinstance(value, tuple) or not all(isinstance(v, str) and v for v in value):
            problems.append(f"'{attr}' must be a tuple of field names (str), got {value!r}")
        else:
            fields[attr] = value
            if len(set(value)) != len(value):
                problems.append(f"'{attr}' names a field twice: {value!r}")
            bad = sorted(set(value) & set(_RESERVED_FIELDS))
            if bad:
                problems.append(f"'{attr}' uses the merge's reserved field name(s) {bad}")
    if len(fields) == 2:
        both = sorted(set(fields["per_sample"]) & set(fields["summed"]))
        if both:
            problems.append(f"field(s) {both} are both per-sample and summed")
        if not fields["per_sample"] and not fields["summed"]:
            problems.append("at least one per-sample or summed field")
    for meth in ("params", "sample"):
        if not callable(getattr(task, meth, None)):
            problems.append(f"a '{meth}()' method")
    if callable(getattr(task, "params", None)):
        try:
            params = task.params()
            if not isinstance(params, dict):
                raise TypeError(f"returned {type(params).__name__}, not a dict")
            json.dumps(params)
        except Exception as exc:  # a task whose params() fails cannot be checkpointed
            problems.append(f"'params()' must return a JSON-able dict ({exc})")
    if problems:
        raise ValueError(f"task {what} is not an EnsembleTask: it needs "
                         + "; ".join(problems) + " (see isostat.ensemble.task.EnsembleTask)")



# ---------------------------------------------------------------------------
# Blocks and exact reduction.


def _run_block(task, seed: int, start: int, stop: int, threads: int | None = None) -> dict:
    """Compute samples ``start … stop-1`` in order; return the block's reduction state."""
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    # Each sample is a one-sample state; the block is their exact merge.
    return _merge(task, [_sample_state(task, k, task.sample(sample_seed(seed, k)))
                         for k in range(start, stop)])


def _sample_state(task, index: int, row: dict) -> dict:
    state: dict[str, Any] = {"index": np.array([index], dtype=np.int64)}
    for key in task.per_sample:
        state[key] = np.array([row[key]])
    for key in task.summed:
        state[key] = np.asarray(row[key])
    state["solvers"] = np.array(str(row.get("solver", "")))
    return state


def _merge(task, states: list[dict]) -> dict:
    """Exact merge: per-sample arrays concatenated in index order, counts added."""
    states = sorted(states, key=lambda s: int(s["index"][0]))
    out: dict[str, Any] = {"index": np.concatenate([s["index"] for s in states])}
    for key in task.per_sample:
        out[key] = np.concatenate([s[key] for s in states])
    for key in task.summed:
        total = np.array(states[0][key], copy=True)
        for s in states[1:]:
            total = total + s[key]
        out[key] = total
    solvers = set()
    for s in states:
        solvers |= set(str(s["solvers"]).split(",")) - {""}
    out["solvers"] = np.array(",".join(sorted(solvers)))
    return out


#: Estimated seconds of work a block holds at least, for a task that estimates the cost of
#: its samples (:func:`default_block_size`).  Every block is a round trip to a pool worker
#: (the result pickled, collected by the parent, the next block dispatched) and, with a
#: ``resume_dir``, a checkpoint file: 2.5-2.8 ms to write one of figure 7's blocks, 3-11 ms
#: of a worker's idle between two blocks in ``bench_reproduce.py --trace`` (the parent's
#: threads share one GIL and two cores with the workers).  Figure 7's quick preset ran 380
#: blocks of 5 samples, 300 of them 2-5 ms of work (``ResponseScalingTask`` at H <= 100:
#: 0.5-0.8 ms a sample), so a worker spent about as long between blocks as in them.
MIN_BLOCK_SECONDS = 0.05


def default_block_size(samples: int, sample_seconds: float | None = None) -> int:
    """Block size from the sample count and the task's own estimate of a sample's cost
    (never from the worker count or a measured time: the same run always has the same
    blocks).

    About 64 blocks per run, at most 32 samples a block: small enough that an
    interruption loses little and the load balances over many workers.  Where the task
    estimates a sample's seconds (``sample_seconds``, its ``estimated_sample_seconds()``),
    a block holds at least :data:`MIN_BLOCK_SECONDS` of estimated work (at most all
    ``samples``), so cheap samples do not pay a round trip and a checkpoint each few
    milliseconds.  Which samples share a block never changes a result: sample ``k``'s seed
    is fixed by ``k`` alone and the merge is exact (:func:`_merge`).
    """
    size = max(1, min(32, math.ceil(samples / 64)))
    if sample_seconds is not None and math.isfinite(sample_seconds) and sample_seconds > 0:
        size = max(size, min(samples, math.ceil(MIN_BLOCK_SECONDS / sample_seconds)))
    return size


def block_size_for(task, samples: int) -> int:
    """:func:`default_block_size` of ``samples`` of ``task`` (with its
    ``estimated_sample_seconds()`` where it has one)."""
    estimate = getattr(task, "estimated_sample_seconds", None)
    return default_block_size(samples, None if estimate is None else float(estimate()))


