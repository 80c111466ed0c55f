"""Size estimates of the figures' compute stages, before any work (issue 23).

Each figure module's ``estimated_resources(params)`` mirrors its ``compute``: for every
ensemble it runs, the task's per-sample time (``task.estimated_sample_seconds()`` where the
task has it, else the library estimator of that size) times the samples, and the memory of
the largest single sample (per worker), from the library estimators
(:func:`isostat.lattice.observables.estimated_resources` and its siblings).  The plot and
report stages are not counted (seconds).  Seconds are one core's, as the library's.
"""

from __future__ import annotations

from isostat._validate import ResourceEstimate

#: A whole generated network held by one sample (configurations, forces, weights, the bond
#: list): ~184 B per site, measured by ``isostat network`` (its PEAK_BYTES_PER_SITE, 190).
NETWORK_BYTES_PER_SITE = 190.0

NOTHING = ResourceEstimate(0.0, 0.0)


def ensemble(task, samples: int, library: ResourceEstimate | None = None, *,
             nbytes: float | None = None) -> ResourceEstimate:
    """``samples`` samples of ``task``: its own per-sample seconds where it has them, else
    ``library`` (the library estimator's one-sample estimate); memory ``nbytes`` or the
    library's."""
    n = max(int(samples), 1)
    per = getattr(task, "estimated_sample_seconds", None)
    if per is not None:
        seconds = float(per())
    elif library is not None:
        seconds = float(library.seconds)
    else:
        raise ValueError(f"no time estimate for {type(task).__name__}")
    mem = nbytes if nbytes is not None else (library.bytes if library is not None else 0.0)
    return ResourceEstimate(float(mem), seconds * n)


def network_bytes(width: int, height: int) -> float:
    """Memory of one whole generated ``width`` x ``height`` network (:data:`NETWORK_BYTES_PER_SITE`)."""
    return NETWORK_BYTES_PER_SITE * float(width) * float(height)


def total(estimates) -> ResourceEstimate:
    """Ensembles run in turn: largest memory, summed seconds."""
    out = NOTHING
    for e in estimates:
        out = out + e
    return out
