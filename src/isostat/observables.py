"""The paper's observables and their disorder averages (SPEC §5).

* :func:`susceptibility_sample` — ``D_y`` and ``D`` of one realisation
  (exact streaming engine at ``O_v = 0``, elastic solver otherwise).
* :func:`summarize_log_values` — mean, median, standard error, mean of the
  logarithm and the zero fraction of a very broad positive observable given
  by its ``log10`` values, computed without leaving log space (``D_y`` at
  ``O_v = 0`` spans hundreds of decades between samples).

Notation (paper -> code): ``D_y -> Dy`` / ``susceptibility_y``, ``D -> D``,
``O_v -> ov``, ``δ_M(h) -> cutoff``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SampleSusceptibility", "LogSummary", "susceptibility_sample", "summarize_log_values",
           "sample_seed"]

LN10 = math.log(10.0)


def sample_seed(seed: int, index: int) -> np.random.SeedSequence:
    """Seed of sample ``index`` of an ensemble with master ``seed``.

    Equal to ``SeedSequence(seed).spawn(n)[index]`` for any ``n > index``, so
    any sample can be recomputed alone, whatever the scheduling.
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


@dataclass(frozen=True)
class SampleSusceptibility:
    """``log10 D_y`` and ``log10 D`` of one realisation (``-inf`` when nothing moved)."""

    log10_Dy: float
    log10_D: float
    solver: str = "exact"
    residual: float = 0.0
    trusted: bool = True


def susceptibility_sample(width: int, height: int, *, ov: float = 0.0, p_sym: float = 0.5,
                          seed=0, i0: int | None = None, solver: str = "auto"
                          ) -> SampleSusceptibility:
    """Susceptibility of one realisation to the default boundary shift (SPEC §4–5).

    Parameters
    ----------
    width, height : int
    ov, p_sym : float
    seed : int, SeedSequence or Generator
    i0 : int, optional
        Perturbed boundary column (default ``W // 2``).
    solver : str
        ``"auto"`` / ``"exact"`` use the exact streaming engine at ``ov == 0``;
        at ``ov > 0`` (or with an elastic method named) the elastic solver of
        :mod:`isostat.elasticity` with that ``method``.
    """
    from isostat.perturbation import BoundaryShift

    pert = BoundaryShift(width // 2 if i0 is None else i0)
    if ov == 0.0 and solver in ("auto", "exact"):
        from isostat.isostatic import stream_realisation

        s = stream_realisation(width, height, p_sym=p_sym, seed=seed, perturbation=pert)
        return SampleSusceptibility(s.log10_Dy, s.log10_D)
    if solver == "exact":
        raise ValueError("solver 'exact' needs ov == 0 (an isostatic network); use auto or an "
                         "elastic method for ov > 0")
    try:
        from isostat.elasticity import lattice_response
    except ImportError as exc:  # pragma: no cover - elasticity ships with the package
        raise ValueError(f"ov > 0 needs the elastic solver (isostat.elasticity): {exc}") from None
    from isostat.network import generate_network

    net = generate_network(width, height, ov=ov, p_sym=p_sym, seed=seed)
    resp = lattice_response(net, pert, method=solver)
    dy2 = float(np.sum(resp.dy[2:] ** 2))
    d2 = dy2 + float(np.sum(resp.dx[2:] ** 2))
    return SampleSusceptibility(math.log10(dy2) if dy2 > 0 else -math.inf,
                                math.log10(d2) if d2 > 0 else -math.inf,
                                solver=str(resp.method), residual=float(resp.residual),
                                trusted=bool(resp.trusted))


@dataclass(frozen=True)
class LogSummary:
    """Summary of positive samples ``v_k = 10**log10_values[k]`` (zeros allowed).

    Attributes
    ----------
    n : int
    log10_mean : float
        ``log10 <v>`` (zeros included).
    mean : float
        ``<v>``, ``inf`` when beyond float64.
    sem : float
        Standard error of the mean, ``std / sqrt(n)`` (``nan`` for n < 2).
    log10_sem : float
    median, log10_median : float
    mean_log10 : float
        ``<log10 v>`` over the samples with ``v > 0`` (the typical value).
    std_log10 : float
        Standard deviation of ``log10 v`` over those samples.
    zero_fraction : float
        Fraction of samples with ``v == 0``.
    """

    n: int
    log10_mean: float
    mean: float
    sem: float
    log10_sem: float
    median: float
    log10_median: float
    mean_log10: float
    std_log10: float
    zero_fraction: float


def _pow10(x: float) -> float:
    if x == -math.inf:
        return 0.0
    if not math.isfinite(x):
        return x
    return math.inf if x > 308.25 else 10.0 ** x


def summarize_log_values(log10_values) -> LogSummary:
    """Mean, median, s.e.m. and log statistics of samples given as ``log10`` values.

    Works for values far outside float64's range (all arithmetic is done
    relative to the largest sample).

    >>> s = summarize_log_values([0.0, 1.0, -np.inf])
    >>> round(s.mean, 12), s.zero_fraction
    (3.666666666667, 0.3333333333333333)
    """
    lv = np.asarray(log10_values, dtype=float)
    n = lv.size
    if n == 0:
        raise ValueError("summarize_log_values needs at least one sample")
    if np.any(np.isnan(lv)) or np.any(lv == math.inf):
        raise ValueError("log10 values must be finite or -inf (a zero sample)")
    nz = lv[np.isfinite(lv)]
    zero_fraction = 1.0 - nz.size / n
    if nz.size == 0:
        return LogSummary(n, -math.inf, 0.0, 0.0, -math.inf, 0.0, -math.inf, math.nan, math.nan,
                          zero_fraction)
    m = nz.max()
    rel = np.zeros(n)
    rel[np.isfinite(lv)] = 10.0 ** (nz - m)          # v / max, in [0, 1]
    mean_rel = rel.mean()
    log10_mean = m + math.log10(mean_rel)
    if n > 1:
        std_rel = rel.std(ddof=1)
        log10_sem = (m + math.log10(std_rel / math.sqrt(n))) if std_rel > 0 else -math.inf
    else:
        log10_sem = math.nan
    log10_median = float(np.median(lv))
    return LogSummary(
        n=n, log10_mean=float(log10_mean), mean=_pow10(log10_mean),
        sem=_pow10(log10_sem) if not math.isnan(log10_sem) else math.nan,
        log10_sem=float(log10_sem), median=_pow10(log10_median), log10_median=log10_median,
        mean_log10=float(nz.mean()), std_log10=float(nz.std(ddof=1)) if nz.size > 1 else math.nan,
        zero_fraction=zero_fraction,
    )
