"""The isostatic transition as a critical point: the saturation length ``ℓ(O_v)`` (issue 27).

At ``O_v = 0`` the susceptibility ``D_y`` of the paper's perturbation grows exponentially with
the height ``H``; for any ``O_v > 0`` it saturates at a plateau ``D_max(O_v)``.  This module
measures *how*: ``D_y(H)`` per ``O_v`` up to saturation (every point an ensemble of independent
``W × H`` realisations, ``W = width_ratio · H``), the saturation length ``ℓ(O_v)``, the plateau
``log10 D_max(O_v)`` and the exponent ``ν`` of ``ℓ ∝ O_v^-ν``, compared with the exact ladder's
(:mod:`isostat.lattice.ladder`: ``ξ ∝ O_v^-0.67`` typical, about ``O_v^-0.86`` mean) and with
mean field (``1/2``).

Every solve is :func:`isostat.lattice.accurate.accurate_response` (exact stiffness, double-double
refinement): at small ``O_v`` the field first grows by many decades and a plain float64 solve
loses digits; each sample records its refinement's trust flag and the float64 solve's own
error (the first correction).

Definitions (stated, so that numbers are comparable):

``typical`` curve
    ``T(H) = <log10 D_y>`` over the realisations with ``D_y > 0`` (a realisation whose
    perturbed site supports nothing has ``D_y = 0``; their share is reported).
``mean`` curve
    ``M(H) = log10 <D_y>`` over all realisations (zeros included, as the paper averages).
saturation length ``ℓ`` (primary)
    The weighted least-squares fit of ``T(H) = P (1 - exp(-(H - 2)/ℓ))`` (``H - 2``: free
    rows); ``P`` is ``log10 D_max`` (``log10_Dy_plateau``).  The initial slope ``P/ℓ`` is the
    ``O_v = 0`` growth rate.  The same fit of ``M(H)`` gives ``saturation_length_mean``.
saturation length, second definition (a systematic)
    ``ℓ_½``: the free-row count ``H - 2`` where ``T(H)`` first reaches half its value at the
    largest height (linear interpolation; below the first height, from ``T = 0`` at no free
    row, the anchor of the fit's form).  For the fit's form ``ℓ_½ = ℓ ln 2``; the ratio
    ``ℓ_½ / (ℓ ln 2)`` says how well the form fits.
errors
    Bootstrap over realisations (each height's samples resampled independently, every
    statistic recomputed per replicate): half the central 68 % interval of the replicates
    (robust to the rare replicate whose fit runs away).
``ν``
    Weighted least squares of ``ln ℓ`` on ``ln O_v``, each point weighted by its inverse
    relative variance ``(ℓ/err)²``; ``nu_err`` is the SD of the refitted slope over the
    bootstrap replicates (each replicate refits all points with the data's weights; runaway
    fits beyond ``RUNAWAY_SPREADS`` half-widths left out) scaled by ``sqrt(n/(n-1))``, as
    ``μ``'s.  (Until issue 25 the replicates' weights were ``(ℓ_rep/err)²``: a replicate
    whose ``ℓ`` ran long weighed more, and the quoted error, half the 68 % interval, read
    10 % (``ν``) and 15 % (``ν_mean``) above the scatter of 119 independent seeds.)
    ``nu_half`` and ``nu_mean`` the same of ``ℓ_½`` and of the mean curve's ``ℓ``.
    ``nu_fit_range``: the extremes over fits that drop the smallest or the largest ``O_v``
    (>= 3 points kept).
``μ``
    Weighted least squares of ``ln P`` on ``ln O_v`` (``log10 D_max ∝ O_v^-μ``), each plateau
    weighted by its linearised error (:func:`plateau_linear_error`, from the fit's Jacobian
    and the per-height errors).  ``plateau_exponent_err`` is the SD of bootstrap replicates
    (runaway fits beyond ``RUNAWAY_SPREADS`` half-widths left out) that repeat the whole
    estimator, the weights recomputed from each replicate's own data, and scaled by
    ``sqrt(n/(n-1))`` (the bootstrap's plug-in variance of ``n`` samples per height is
    ``(n-1)/n`` of the unbiased one).  With the weights held at the data's values, half the
    68 % interval quoted and no ``n/(n-1)``, the error read 16 % short against 79
    independent seeds, about 7 % of it from these three (issue 25).  ``plateau_exponent_trusted`` is false, with the
    reasons in ``plateau_exponent_warnings``, for fewer than 3 plateaus, a plateau not
    saturated, a chi² p-value below ``MIN_FIT_P`` or more than 5 % failed replicates.
collapse
    ``T(H)/P`` against ``(H - 2)/ℓ`` for all ``O_v``: ``collapse_rms`` is the rms distance of
    all points from the common curve ``1 - exp(-x)``.

References
----------
C. F. Moukarzel (1998), §4 (saturation for ``O_v > 0``, the mean-field ``ξ ~ O_v^-1/2``);
model §4–6; issue 27.
"""

from __future__ import annotations

import math
import os
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.stats

from isostat._validate import (ResourceEstimate, available_memory, check_int, check_probability,
                               check_real)
from isostat.ensemble.engine import (EnsembleJob, EnsembleOptions, active_engine,
                                     current_options, engine, run_ensembles)
from isostat.lattice.accurate import accurate_response
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.network import generate_network

__all__ = ["CrossoverTask", "CrossoverPoint", "CrossoverStudy", "crossover_heights",
           "crossover_study", "summarise_crossover", "saturation_fit", "plateau_linear_error",
           "estimated_resources",
           "study_resources", "check_study_memory", "crossover_ensembles", "summarise_ensembles",
           "LADDER_NU_TYPICAL", "LADDER_NU_MEAN", "MEAN_FIELD_NU"]

#: The exact ladder's decay-length exponents (issue 27, from :mod:`isostat.lattice.ladder`) and
#: mean field, the three the two-dimensional ``ν`` is compared with.
LADDER_NU_TYPICAL = 0.67
LADDER_NU_MEAN = 0.86
MEAN_FIELD_NU = 0.5
#: Bootstrap replicates of every error.
N_BOOT = 200
#: A bootstrap replicate of the plateau exponent farther than this many half-widths of the
#: replicates' central 68 % interval from their median is a runaway fit, left out of its SD.
RUNAWAY_SPREADS = 5.0
#: The plateau exponent is not trusted when the chi² p-value of its fit is below this.
MIN_FIT_P = 0.01
#: A point counts as saturated when its largest height is at least this many ``ℓ``.
SATURATED_HEIGHTS = 2.0
#: Memory of one accurate sample: the full network (184 B per site, as
#: :mod:`isostat.lattice.observables`), the exact stiffness (~18 nonzeros per DOF, 12 B), its
#: compatibility matrix and transpose (~2 x 3 bonds x 2 entries x 16 B per site), the factor
#: (~4 n log2 n entries, 12 B) and ~12 refinement vectors of n doubles.
_BYTES_PER_SITE = 184 + 2 * 18 * 12 + 2 * 6 * 16 + 12 * 2 * 8
#: Seconds per site and log2(sites) of one accurate sample (factor + ~4 refinement steps),
#: measured on the shared 2-core development machine: W = 100, H = 400 at O_v = 0.002 took
#: 3.7 s at load 4 (3.7 / (4e4 * 15.3) = 6e-6); quiet about half.
_SECONDS_PER_SITE_LOG2 = 4e-6


def _dofs(width: int, height: int) -> float:
    return 2.0 * width * max(height - N_BOUNDARY_ROWS, 1)


def estimated_resources(width: int, height: int, samples: int = 1) -> ResourceEstimate:
    """Peak memory (bytes, one sample) and wall time (seconds, one core, ``samples`` samples)
    of accurate ``width`` x ``height`` samples, before any work.

    >>> estimated_resources(1000, 1000).bytes > 1e9
    True
    """
    sites = float(width) * float(height)
    n = _dofs(width, height)
    factor = 12.0 * 4.0 * n * math.log2(max(n, 2.0))
    return ResourceEstimate(_BYTES_PER_SITE * sites + factor,
                            _SECONDS_PER_SITE_LOG2 * sites * math.log2(max(sites, 2.0))
                            * max(int(samples), 1))


@dataclass(frozen=True)
class CrossoverTask:
    """``D_y`` of the default boundary shift from an accurate solve, per sample.

    Per-sample fields: ``log10_Dy``, ``log10_D`` (``-inf`` when nothing moved), ``trusted``
    (the refinement's flag), ``steps``, ``forward_error`` (its estimate) and
    ``float64_error`` (relative size of the first correction: the error of a plain float64
    solve of the exact matrix).
    """

    width: int
    height: int
    ov: float
    p_sym: float = 0.5
    name: str = field(default="crossover", init=False)

    per_sample = ("log10_Dy", "log10_D", "trusted", "steps", "forward_error", "float64_error")
    summed = ()

    def __post_init__(self) -> None:
        check_int("width", self.width, minimum=2)
        check_int("height", self.height, minimum=N_BOUNDARY_ROWS + 1)
        check_probability("ov", self.ov)
        check_probability("p_sym", self.p_sym)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "ov": self.ov, "p_sym": self.p_sym}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (decides pool versus in-process)."""
        return estimated_resources(self.width, self.height).seconds

    def sample(self, seed) -> dict:
        net = generate_network(self.width, self.height, ov=self.ov, p_sym=self.p_sym, seed=seed)
        r = accurate_response(net)
        free = slice(N_BOUNDARY_ROWS, None)
        dy2 = float(np.sum(r.dy[free] ** 2))
        d2 = dy2 + float(np.sum(r.dx[free] ** 2))
        return {"log10_Dy": math.log10(dy2) if dy2 > 0 else -math.inf,
                "log10_D": math.log10(d2) if d2 > 0 else -math.inf,
                "trusted": bool(r.trusted), "steps": int(r.steps),
                "forward_error": float(r.forward_error),
                "float64_error": float(r.first_correction)}


def crossover_heights(max_height: int, points: int = 9, min_height: int = 6) -> list[int]:
    """Heights of the ``D_y(H)`` curves: ``points`` roughly geometric from ``min_height`` to
    ``max_height`` (rows in all, boundary included).

    >>> crossover_heights(100, 5)
    [6, 12, 24, 49, 100]
    """
    max_height = check_int("max_height", max_height, minimum=N_BOUNDARY_ROWS + 2)
    points = check_int("points", points, minimum=2)
    lo = min(min_height, max_height - 1)
    hs = np.unique(np.floor(np.geomspace(lo, max_height, points) + 1e-9).astype(int))
    return [int(h) for h in hs]


# --------------------------------------------------------------------------------------
# analysis
# --------------------------------------------------------------------------------------

def _typical(lv: np.ndarray) -> float:
    f = lv[np.isfinite(lv)]
    return float(f.mean()) if f.size else math.nan


def _mean_log(lv: np.ndarray) -> float:
    f = lv[np.isfinite(lv)]
    if not f.size:
        return -math.inf
    m = f.max()
    return float(m + math.log10(np.sum(10.0 ** (f - m)) / lv.size))


def saturation_fit(heights, log10_values, errors=None) -> tuple[float, float]:
    """``(P, ℓ)`` of the weighted fit ``log10 D_y = P (1 - exp(-(H - 2)/ℓ))``.

    ``(nan, nan)`` when the fit fails (fewer than 3 finite points, no growth).

    >>> h = np.array([6, 12, 24, 50, 100, 200])
    >>> p, l = saturation_fit(h, 5 * (1 - np.exp(-(h - 2) / 30.0)))
    >>> round(p, 6), round(l, 6)
    (5.0, 30.0)
    """
    h = np.asarray(heights, dtype=float) - N_BOUNDARY_ROWS
    y = np.asarray(log10_values, dtype=float)
    s = np.ones_like(y) if errors is None else np.asarray(errors, dtype=float)
    ok = np.isfinite(y) & np.isfinite(s)
    if ok.sum() < 3 or not np.nanmax(y[ok]) > 0:
        return math.nan, math.nan
    h, y, s = h[ok], y[ok], s[ok]
    s = np.where(s > 0, s, max(float(np.min(s[s > 0])) if np.any(s > 0) else 1.0, 1e-3))
    w = 1.0 / s**2
    # variable projection: for a fixed ℓ the best P is linear least squares, so only ln ℓ
    # is searched (bounded, 1-D): fast enough for every bootstrap replicate

    def best(log_ell):
        f = 1.0 - np.exp(-h / math.exp(log_ell))
        P = max(float(np.sum(w * y * f) / np.sum(w * f * f)), 0.0)
        return P, float(np.sum(w * (y - P * f) ** 2))

    lo, hi = math.log(0.05), math.log(1e3 * float(h.max()))
    grid = np.linspace(lo, hi, 48)
    F = 1.0 - np.exp(-h[None, :] / np.exp(grid)[:, None])          # (48, n), all at once
    Pg = np.maximum((F * (w * y)).sum(1) / (F * F * w).sum(1), 0.0)
    k = int(np.argmin((w * (y - Pg[:, None] * F) ** 2).sum(1)))
    res = scipy.optimize.minimize_scalar(lambda g: best(g)[1], method="bounded",
                                         bounds=(grid[max(k - 1, 0)], grid[min(k + 1, 47)]),
                                         options={"xatol": 1e-9})
    ell = math.exp(float(res.x))
    P = best(float(res.x))[0]
    if not (math.isfinite(P) and P > 0) or ell >= 0.999 * math.exp(hi):
        return math.nan, math.nan
    return float(P), float(ell)


def plateau_linear_error(heights, log10_values, errors, P: float, ell: float) -> float:
    """Linearised (delta-method) standard error of the plateau ``P`` of
    :func:`saturation_fit`: ``sqrt([(J^T W J)^-1]_PP)`` with ``J`` the Jacobian of
    ``P (1 - exp(-(H - 2)/ℓ))`` in ``(P, ℓ)`` at the fit and ``W = 1/errors^2`` (the same
    weights as the fit, not rescaled by its chi²); ``nan`` where the fit failed or ``J^T W J``
    is singular.

    It is cheap enough for every bootstrap replicate, where it carries the data dependence of
    the plateau exponent's weights (see :func:`summarise_crossover`).

    >>> h = np.array([6, 12, 24, 50, 100, 200])
    >>> y = 5 * (1 - np.exp(-(h - 2) / 30.0))
    >>> 0 < plateau_linear_error(h, y, np.full(6, 0.1), 5.0, 30.0) < 0.2
    True
    """
    if not (math.isfinite(P) and math.isfinite(ell) and P > 0 and ell > 0):
        return math.nan
    h = np.asarray(heights, dtype=float) - N_BOUNDARY_ROWS
    y = np.asarray(log10_values, dtype=float)
    s = np.asarray(errors, dtype=float)
    ok = np.isfinite(y) & np.isfinite(s)
    if ok.sum() < 3:
        return math.nan
    h, s = h[ok], s[ok]
    # the fit's own treatment of zero errors
    s = np.where(s > 0, s, max(float(np.min(s[s > 0])) if np.any(s > 0) else 1.0, 1e-3))
    e = np.exp(-h / ell)
    J = np.column_stack([1.0 - e, -P * e * h / ell**2])
    A = J.T @ (J / s[:, None] ** 2)
    det = A[0, 0] * A[1, 1] - A[0, 1] ** 2
    if not (det > 1e-12 * A[0, 0] * A[1, 1]):
        return math.nan
    return float(math.sqrt(A[1, 1] / det))


def _half_length(heights, curve) -> float:
    """Free rows where ``curve`` first reaches half its value at the largest height."""
    h = np.asarray(heights, dtype=float) - N_BOUNDARY_ROWS
    y = np.asarray(curve, dtype=float)
    ok = np.isfinite(y)
    h, y = h[ok], y[ok]
    if len(y) < 2 or not y[-1] > 0:
        return math.nan
    half = 0.5 * y[-1]
    k = int(np.argmax(y >= half))
    if k == 0:
        # Reached at or below the first height: interpolate from T = 0 at no free row (the
        # anchor of the fit's form; the data extrapolate there within their noise).  Returning
        # the first height itself, as before, made a share of the values at large O_v (a
        # third of the replicates at O_v = 0.1 with the quick preset's heights) a bound
        # piled up on one number, which the bootstrap of ν_½ then took for a measurement.
        return float(h[0] * half / y[0]) if y[0] > 0 else math.nan
    return float(h[k - 1] + (half - y[k - 1]) * (h[k] - h[k - 1]) / (y[k] - y[k - 1]))


def _curves(samples_by_height: list[np.ndarray]):
    T = np.array([_typical(s) for s in samples_by_height])
    M = np.array([_mean_log(s) for s in samples_by_height])
    Terr = np.array([float(np.std(s[np.isfinite(s)], ddof=1) / math.sqrt(np.isfinite(s).sum()))
                     if np.isfinite(s).sum() > 1 else math.nan for s in samples_by_height])
    return T, M, Terr


def _point_statistics(heights, samples_by_height):
    T, M, Terr = _curves(samples_by_height)
    P, ell = saturation_fit(heights, T, Terr)
    Pm, ellm = saturation_fit(heights, M, Terr)
    return {"P": P, "ell": ell, "P_mean": Pm, "ell_mean": ellm,
            "ell_half": _half_length(heights, T), "T": T, "M": M,
            "P_lin_err": plateau_linear_error(heights, T, Terr, P, ell)}


@dataclass(frozen=True)
class CrossoverPoint:
    """``D_y(H)`` of one ``O_v`` and its saturation (see the module docstring).

    Attributes
    ----------
    ov : float
    heights, widths : list of int
    samples : int
        Realisations per height.
    log10_Dy_typical, log10_Dy_typical_err : list of float
        ``T(H)`` and its bootstrap error, per height.
    log10_Dy_mean, log10_Dy_mean_err : list of float
        ``M(H)`` and its bootstrap error.
    zero_fraction : list of float
        Share of realisations with ``D_y = 0`` per height.
    saturation_length, saturation_length_err : float
        ``ℓ`` (free rows) from the fit of ``T(H)``.
    log10_Dy_plateau, log10_Dy_plateau_err : float
        ``P = log10 D_max`` (typical) from the same fit.
    saturation_length_mean, saturation_length_mean_err, log10_Dy_plateau_mean : float
        The same fit of ``M(H)``.
    saturation_length_half, saturation_length_half_err : float
        ``ℓ_½`` (second definition).
    saturated : bool
        Largest height ``>= SATURATED_HEIGHTS · ℓ`` (free rows).
    untrusted_samples : int
        Samples whose accurate solve was not trusted (kept, counted).
    max_float64_error : float
        Largest first correction: how wrong a plain float64 solve of the exact matrix was.
    """

    ov: float
    heights: list
    widths: list
    samples: int
    log10_Dy_typical: list
    log10_Dy_typical_err: list
    log10_Dy_mean: list
    log10_Dy_mean_err: list
    zero_fraction: list
    saturation_length: float
    saturation_length_err: float
    log10_Dy_plateau: float
    log10_Dy_plateau_err: float
    saturation_length_mean: float
    saturation_length_mean_err: float
    log10_Dy_plateau_mean: float
    saturation_length_half: float
    saturation_length_half_err: float
    saturated: bool
    untrusted_samples: int
    max_float64_error: float


@dataclass(frozen=True)
class CrossoverStudy:
    """``ℓ(O_v)``, ``D_max(O_v)``, ``ν`` and the collapse (see the module docstring).

    Attributes
    ----------
    points : list of CrossoverPoint
    nu, nu_err : float
        ``ℓ ∝ O_v^-ν`` from the primary ``ℓ``.
    nu_half, nu_half_err, nu_mean, nu_mean_err : float
        The same from ``ℓ_½`` and from the mean curve's ``ℓ``.
    nu_fit_range : tuple of float
        Smallest and largest ``ν`` over fits dropping the smallest / largest ``O_v``.
    plateau_exponent, plateau_exponent_err : float
        ``log10 D_max ∝ O_v^-μ`` (typical plateau), weighted by the plateaus' linearised
        errors; the error is the SD of bootstrap replicates that re-estimate the weights.
    plateau_exponent_trusted, plateau_exponent_warnings : bool, tuple of str
        False, with the reasons, where the fit's own diagnostics fail (module docstring).
    collapse_rms : float
        rms of ``T/P - (1 - exp(-(H-2)/ℓ))`` over all points.
    width_ratio : float
    seed : int
    ladder_nu_typical, ladder_nu_mean, mean_field_nu : float
        The exponents compared with.
    """

    points: list
    nu: float
    nu_err: float
    nu_half: float
    nu_half_err: float
    nu_mean: float
    nu_mean_err: float
    nu_fit_range: tuple
    plateau_exponent: float
    plateau_exponent_err: float
    collapse_rms: float
    width_ratio: float
    seed: int
    ladder_nu_typical: float = LADDER_NU_TYPICAL
    ladder_nu_mean: float = LADDER_NU_MEAN
    mean_field_nu: float = MEAN_FIELD_NU
    plateau_exponent_trusted: bool = True
    plateau_exponent_warnings: tuple = ()

    def record(self) -> dict:
        """JSON-ready fields (the CLI record's physics part)."""
        pts = []
        for p in self.points:
            pts.append({k: getattr(p, k) for k in CrossoverPoint.__dataclass_fields__})
        return {"points": pts, "nu": self.nu, "nu_err": self.nu_err, "nu_half": self.nu_half,
                "nu_half_err": self.nu_half_err, "nu_mean": self.nu_mean,
                "nu_mean_err": self.nu_mean_err, "nu_fit_range": list(self.nu_fit_range),
                "plateau_exponent": self.plateau_exponent,
                "plateau_exponent_err": self.plateau_exponent_err,
                "plateau_exponent_trusted": self.plateau_exponent_trusted,
                "plateau_exponent_warnings": list(self.plateau_exponent_warnings),
                "collapse_rms": self.collapse_rms, "width_ratio": self.width_ratio,
                "ladder_nu_typical": self.ladder_nu_typical,
                "ladder_nu_mean": self.ladder_nu_mean, "mean_field_nu": self.mean_field_nu}


def _spread(values) -> float:
    """Half the central 68 % interval of bootstrap replicates (a standard error robust to
    the few replicates whose fit runs away); nan if fewer than 10 finite replicates."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 10:
        return math.nan
    lo, hi = np.percentile(v, [15.865, 84.135])
    return float((hi - lo) / 2)


def _sd(values) -> float:
    """Standard deviation (ddof = 1) of bootstrap replicates, leaving out runaway fits: those
    farther than ``RUNAWAY_SPREADS`` half-widths of the central 68 % interval from the median
    (none for a near-normal distribution, where P(|z| > 5) is 6e-7, so there it is the plain
    SD; the half-width itself reads ~1 % low against the SD of a normal sample of 200, and
    more where the tails are a little heavy).  ``nan`` if fewer than 10 finite replicates."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 10:
        return math.nan
    half = _spread(v)
    keep = np.abs(v - np.median(v)) <= RUNAWAY_SPREADS * half if half > 0 else np.ones(v.size, bool)
    return float(np.std(v[keep], ddof=1)) if keep.sum() >= 10 else math.nan


def _slope(ovs, values, errors=None, *, chi2: bool = False):
    """``(-slope, se)`` of ``ln value`` on ``ln ov`` (weighted by relative errors); with
    ``chi2``, ``(-slope, se, chi2, dof)`` of the weighted fit."""
    x = np.log(np.asarray(ovs, dtype=float))
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v) & (v > 0)
    if errors is not None:
        e = np.asarray(errors, dtype=float)
        ok &= np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        return (math.nan,) * (4 if chi2 else 2)
    y = np.log(v[ok])
    w = np.ones(ok.sum()) if errors is None else (v[ok] / e[ok]) ** 2
    X = np.column_stack([np.ones(ok.sum()), x[ok]])
    cov = np.linalg.pinv(X.T @ (w[:, None] * X))
    beta = cov @ (X.T @ (w * y))
    resid = (y - X @ beta) * np.sqrt(w)
    c2 = float(resid @ resid)
    se = (math.sqrt(cov[1, 1]) * max(1.0, math.sqrt(c2 / max(ok.sum() - 2, 1)))
          if errors is not None else math.nan)
    return (float(-beta[1]), se, c2, int(ok.sum()) - 2) if chi2 else (float(-beta[1]), se)


def summarise_crossover(ovs, heights_by_ov, widths_by_ov, data_by_ov, *, width_ratio: float,
                        seed: int = 0, n_boot: int = N_BOOT,
                        extra_by_ov=None) -> CrossoverStudy:
    """Analyse the ensembles of a study (see the module docstring).

    Parameters
    ----------
    ovs : sequence of float
    heights_by_ov, widths_by_ov : sequences of lists of int
    data_by_ov : sequence of lists of ndarray
        ``log10_Dy`` per sample, per height, per ``O_v``.
    extra_by_ov : sequence of dicts, optional
        ``untrusted`` (int) and ``max_float64_error`` (float) per ``O_v``.
    """
    rng = np.random.default_rng(seed)
    points, boots, bases = [], [], []
    for j, ov in enumerate(ovs):
        hs = list(heights_by_ov[j])
        data = [np.asarray(d, dtype=float) for d in data_by_ov[j]]
        base = _point_statistics(hs, data)
        bases.append(base)
        reps = []
        for _ in range(n_boot):
            res = [d[rng.integers(0, len(d), len(d))] for d in data]
            reps.append(_point_statistics(hs, res))
        boots.append(reps)

        def sd(key, reps=reps):
            return _spread([r[key] for r in reps])

        Tb = np.array([r["T"] for r in reps])
        Mb = np.array([r["M"] for r in reps])
        with np.errstate(invalid="ignore"):
            Terr = np.nanstd(np.where(np.isfinite(Tb), Tb, np.nan), axis=0, ddof=1)
            Merr = np.nanstd(np.where(np.isfinite(Mb), Mb, np.nan), axis=0, ddof=1)
        extra = (extra_by_ov[j] if extra_by_ov is not None else {})
        ell = base["ell"]
        points.append(CrossoverPoint(
            ov=float(ov), heights=hs, widths=list(widths_by_ov[j]),
            samples=int(min(len(d) for d in data)),
            log10_Dy_typical=[float(v) for v in base["T"]],
            log10_Dy_typical_err=[float(v) for v in Terr],
            log10_Dy_mean=[float(v) for v in base["M"]],
            log10_Dy_mean_err=[float(v) for v in Merr],
            zero_fraction=[float(np.mean(~np.isfinite(d))) for d in data],
            saturation_length=ell, saturation_length_err=sd("ell"),
            log10_Dy_plateau=base["P"], log10_Dy_plateau_err=sd("P"),
            saturation_length_mean=base["ell_mean"], saturation_length_mean_err=sd("ell_mean"),
            log10_Dy_plateau_mean=base["P_mean"],
            saturation_length_half=base["ell_half"], saturation_length_half_err=sd("ell_half"),
            saturated=bool(math.isfinite(ell) and hs[-1] - N_BOUNDARY_ROWS
                           >= SATURATED_HEIGHTS * ell),
            untrusted_samples=int(extra.get("untrusted", 0)),
            max_float64_error=float(extra.get("max_float64_error", math.nan))))
    ovs_a = np.array([p.ov for p in points])

    n_min = min(p.samples for p in points)
    inflate = math.sqrt(n_min / (n_min - 1)) if n_min > 1 else math.nan

    def exponent(key, err_key):
        vals = [getattr(p, key) for p in points]
        errs = [getattr(p, err_key) for p in points]
        nu, _ = _slope(ovs_a, vals, errs)
        # Each replicate refits with the data's weights (ℓ/err)², held fixed: passing the
        # absolute errors with the replicate's own lengths made the weights (ℓ_rep/err)²,
        # up-weighting exactly the replicates whose ℓ ran long, and over-quoted ν's error
        # by 10-15 % against 119 independent seeds (issue 25).
        rel = [e / v if math.isfinite(v) and v > 0 else math.nan for v, e in zip(vals, errs)]
        rep = []
        for b in range(n_boot):
            rv = [boots[j][b][_BOOT_KEY[key]] for j in range(len(points))]
            v, _ = _slope(ovs_a, rv, [r * x for r, x in zip(rel, rv)])
            rep.append(v)
        return nu, _sd(rep) * inflate

    nu, nu_err = exponent("saturation_length", "saturation_length_err")
    nu_half, nu_half_err = exponent("saturation_length_half", "saturation_length_half_err")
    nu_mean, nu_mean_err = exponent("saturation_length_mean", "saturation_length_mean_err")
    mu, mu_err, mu_trusted, mu_warnings = _plateau_exponent(ovs_a, points, bases, boots, n_boot)
    ells = [p.saturation_length for p in points]
    errs = [p.saturation_length_err for p in points]
    order = np.argsort(ovs_a)
    subsets = []
    n = len(points)
    for lo in range(n):
        for hi in range(lo + 3, n + 1):
            if (lo, hi) != (0, n):
                subsets.append(order[lo:hi])
    fits = [_slope(ovs_a[s], np.array(ells)[s], np.array(errs)[s])[0] for s in subsets]
    fits = [f for f in fits if math.isfinite(f)] + ([nu] if math.isfinite(nu) else [])
    fit_range = (float(min(fits)), float(max(fits))) if fits else (math.nan, math.nan)
    dev = []
    for p in points:
        if math.isfinite(p.saturation_length) and p.log10_Dy_plateau > 0:
            x = (np.array(p.heights) - N_BOUNDARY_ROWS) / p.saturation_length
            y = np.array(p.log10_Dy_typical) / p.log10_Dy_plateau
            dev.extend((y - (1 - np.exp(-x)))[np.isfinite(y)])
    rms = float(np.sqrt(np.mean(np.square(dev)))) if dev else math.nan
    return CrossoverStudy(points, nu, nu_err, nu_half, nu_half_err, nu_mean, nu_mean_err,
                          fit_range, mu, mu_err, rms, float(width_ratio), int(seed),
                          plateau_exponent_trusted=mu_trusted,
                          plateau_exponent_warnings=tuple(mu_warnings))


def _plateau_exponent(ovs, points, bases, boots, n_boot):
    """``(μ, μ_err, trusted, warnings)`` of ``log10 D_max ∝ O_v^-μ``.

    The weights of the fit are the plateaus' linearised errors
    (:func:`plateau_linear_error`), computed from the data in the fit and *again from each
    replicate's data* in every bootstrap replicate, so that the replicates repeat the whole
    estimator, weights included (weights held at the data's values leave out their own
    scatter and its correlation with the plateaus: 4 % of the error at the quick preset,
    issue 25).  The error is the replicates' SD without runaway fits (:func:`_sd`), scaled by
    ``sqrt(n/(n-1))`` for the bootstrap's plug-in variance of ``n`` samples per height.  Not
    trusted, with the reason, where the fit's own diagnostics fail: fewer than 3 plateaus,
    a plateau not saturated (an extrapolation), the plateaus off one power law (chi² p <
    ``MIN_FIT_P``), or more than 5 % of the replicates failed."""
    P = [p.log10_Dy_plateau for p in points]
    lin = [b["P_lin_err"] for b in bases]
    mu, _, c2, dof = _slope(ovs, P, lin, chi2=True)
    rep = [_slope(ovs, [boots[j][b]["P"] for j in range(len(points))],
                  [boots[j][b]["P_lin_err"] for j in range(len(points))])[0]
           for b in range(n_boot)]
    # The bootstrap's variance of a statistic that is (to first order) linear in the
    # per-height means of n samples is (n - 1)/n of the unbiased one (the plug-in variance):
    # its SD is scaled by sqrt(n/(n - 1)), 2 % at 24 samples (as jamming_scaling's errors).
    n = min(p.samples for p in points)
    err = _sd(rep) * math.sqrt(n / (n - 1)) if n > 1 else math.nan
    warnings = []
    used = [p.ov for p, v, e in zip(points, P, lin)
            if math.isfinite(v) and v > 0 and math.isfinite(e) and e > 0]
    if len(used) < 3:
        warnings.append(f"only {len(used)} plateau(s) fitted: nothing tests the power law")
    elif not math.isfinite(c2) or scipy.stats.chi2.sf(c2, dof) < MIN_FIT_P:
        warnings.append(f"the plateaus are off one power law of O_v: chi2 {c2:.3g} on "
                        f"{dof} dof, p {scipy.stats.chi2.sf(c2, dof):.2g} < {MIN_FIT_P:g}")
    unsat = [f"{p.ov:g}" for p in points if not p.saturated]
    if unsat:
        warnings.append(f"plateau of O_v = {', '.join(unsat)} extrapolated (not saturated "
                        f"within the heights)")
    failed = sum(not math.isfinite(v) for v in rep)
    if failed > 0.05 * max(n_boot, 1):
        warnings.append(f"{failed} of {n_boot} bootstrap replicates failed")
    return mu, err, not warnings, warnings


_BOOT_KEY = {"saturation_length": "ell", "saturation_length_half": "ell_half",
             "saturation_length_mean": "ell_mean", "log10_Dy_plateau": "P"}


# --------------------------------------------------------------------------------------
# the study
# --------------------------------------------------------------------------------------

def _point_seed(seed: int, ov: float, height: int) -> int:
    """Independent master seed of the ensemble at ``(O_v, H)`` (distinct networks per point)."""
    ss = np.random.SeedSequence([int(seed), int(round(ov * 1e9)), int(height)])
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _points(ovs, heights, width_ratio):
    return [(ov, H, max(2, int(round(width_ratio * H)))) for ov in ovs for H in heights]


def study_resources(ovs, heights, samples: int, width_ratio: float = 1.0) -> ResourceEstimate:
    """``(peak bytes of one sample, seconds on one core)`` of a whole study."""
    est = ResourceEstimate(0.0, 0.0)
    for _, H, W in _points(ovs, heights, width_ratio):
        est = est + estimated_resources(W, H, samples)
    return est


def check_study_memory(ovs, heights, width_ratio: float, workers: int) -> float:
    """Bytes per worker (the largest sample); ``ValueError`` naming the options when
    ``workers`` of them do not fit in the available memory."""
    per_worker = max(estimated_resources(W, H).bytes for _, H, W in
                     _points(ovs, heights, width_ratio))
    limit = available_memory()
    if per_worker * workers > limit:
        raise ValueError(
            f"crossover needs about {per_worker / 2**30:.2f} GiB per worker (largest sample "
            f"{max(W for *_, W in _points(ovs, heights, width_ratio))} x {max(heights)}), "
            f"{workers} worker(s): {per_worker * workers / 2**30:.2f} GiB, more than the "
            f"{limit / 2**30:.1f} GiB available; use a smaller --max-height, --width-ratio or "
            "fewer --workers")
    return per_worker


def _check_study(ovs, samples, seed, max_height, heights, width_ratio):
    ovs = [check_probability("ov", v) for v in ovs]
    if not ovs or any(v <= 0 for v in ovs):
        raise ValueError(f"ov must be a non-empty list of densities in (0, 1], got {ovs}")
    if len(set(ovs)) != len(ovs):
        raise ValueError(f"ov values must be distinct, got {ovs}")
    samples = check_int("samples", samples, minimum=2)
    seed = check_int("seed", seed, minimum=0)
    width_ratio = check_real("width_ratio", width_ratio, minimum=0.0, strict_minimum=True)
    if heights is None:
        heights = crossover_heights(100 if max_height is None else max_height)
    else:
        heights = sorted({check_int("heights", h, minimum=N_BOUNDARY_ROWS + 1) for h in heights})
        if len(heights) < 3:
            raise ValueError(f"heights needs at least 3 distinct heights, got {heights}")
    return ovs, samples, seed, heights, width_ratio


def crossover_ensembles(ovs, samples: int, seed: int = 0, *, max_height: int | None = None,
                        heights=None, width_ratio: float = 1.0, p_sym: float = 0.5,
                        resume_dir: str | os.PathLike | None = None,
                        options: EnsembleOptions | None = None, log=None) -> dict:
    """Run the study's ensembles (one per ``(O_v, H)``, all on one engine) and return their
    raw data: ``ovs``, ``heights``, ``widths`` (per ``O_v``), ``log10_Dy`` (per ``O_v``, per
    height, an array over samples), ``trusted`` and ``float64_error`` (the same shape),
    and the run's facts ``executor``, ``computed_blocks``, ``resumed_blocks``, ``seconds``,
    ``bytes_per_worker``, ``workers``.  Parameters as :func:`crossover_study`."""
    ovs, samples, seed, heights, width_ratio = _check_study(ovs, samples, seed, max_height,
                                                            heights, width_ratio)
    check_probability("p_sym", p_sym)
    opts = options if options is not None else current_options()
    workers = 1 if opts.executor == "serial" else (opts.workers or os.cpu_count() or 1)
    per_worker = check_study_memory(ovs, heights, width_ratio,
                                    1 if opts.scheduler is not None else workers)
    out = {"ovs": ovs, "heights": heights, "widths": [], "log10_Dy": [], "trusted": [],
           "float64_error": [], "executor": "", "computed_blocks": 0, "resumed_blocks": 0,
           "seconds": 0.0, "bytes_per_worker": per_worker, "workers": workers}
    executors = set()
    # one engine (one pool or cluster) for all points; inside a caller's engine, that one
    with engine(opts) if options is not None or active_engine() is None else nullcontext():
        points = [(ov, H, max(2, int(round(width_ratio * H)))) for ov in ovs for H in heights]
        # The points are independent ensembles: run together (on a shared pool, at once).
        results = run_ensembles([
            EnsembleJob(CrossoverTask(W, H, ov, p_sym), samples, _point_seed(seed, ov, H),
                        None if resume_dir is None else Path(resume_dir) / f"ov{ov:g}_H{H}")
            for ov, H, W in points])
        by_point = dict(zip(((ov, H) for ov, H, _ in points), results))
        for ov in ovs:
            rows = {"log10_Dy": [], "trusted": [], "float64_error": []}
            ws = []
            for H in heights:
                W = max(2, int(round(width_ratio * H)))
                res = by_point[(ov, H)]
                for k in rows:
                    rows[k].append(np.asarray(res.data[k]))
                ws.append(W)
                executors.add(res.executor)
                out["computed_blocks"] += res.computed_blocks
                out["resumed_blocks"] += res.resumed_blocks
                if log is not None:
                    log(f"O_v = {ov:g}, W x H = {W} x {H}: done {res.seconds:.1f} s after "
                        f"the start")
            out["widths"].append(ws)
            for k in rows:
                out[k].append(rows[k])
        # wall time of the batch: each result's seconds run from its start
        out["seconds"] = max((res.seconds for res in results), default=0.0)
    out["executor"] = ",".join(sorted(executors))
    return out


def summarise_ensembles(raw: dict, *, width_ratio: float, seed: int = 0,
                        n_boot: int = N_BOOT) -> CrossoverStudy:
    """:func:`summarise_crossover` of :func:`crossover_ensembles`' raw data."""
    extra = [{"untrusted": int(sum(np.sum(~np.asarray(t, dtype=bool)) for t in tr)),
              "max_float64_error": float(max(np.max(f) for f in fe))}
             for tr, fe in zip(raw["trusted"], raw["float64_error"])]
    return summarise_crossover(raw["ovs"], [raw["heights"]] * len(raw["ovs"]), raw["widths"],
                               raw["log10_Dy"], width_ratio=width_ratio, seed=seed,
                               n_boot=n_boot, extra_by_ov=extra)


def crossover_study(ovs, samples: int, seed: int = 0, *, max_height: int | None = None,
                    heights=None, width_ratio: float = 1.0, p_sym: float = 0.5,
                    resume_dir: str | os.PathLike | None = None,
                    options: EnsembleOptions | None = None, n_boot: int = N_BOOT,
                    log=None) -> tuple[CrossoverStudy, dict]:
    """Run the study: one ensemble per ``(O_v, H)``, all on one engine (pool or Dask).

    Parameters
    ----------
    ovs : sequence of float
        Overconstraint densities, each in (0, 1].
    samples : int
        Realisations per ``(O_v, H)``.
    seed : int
    max_height : int, optional
        Largest ``H`` (default 100); the heights are :func:`crossover_heights`.
    heights : sequence of int, optional
        Explicit heights instead (rows in all, >= 3).
    width_ratio : float
        ``W = round(width_ratio · H)`` (>= 2 sites).
    resume_dir : path, optional
        Checkpoints, one sub-directory per point (``ov<O_v>_H<H>``).
    options : EnsembleOptions, optional
        How the ensembles run (default: the current engine's); all points share one engine.
        The memory of one worker (the largest sample) is checked before any work: refused
        when ``workers`` of them do not fit.
    log : callable, optional
        Called with one line per finished point.

    Returns
    -------
    (CrossoverStudy, dict)
        The analysis, and the run's facts: ``executor``, ``computed_blocks``,
        ``resumed_blocks``, ``seconds``, ``bytes_per_worker``, ``workers``.
    """
    raw = crossover_ensembles(ovs, samples, seed, max_height=max_height, heights=heights,
                              width_ratio=width_ratio, p_sym=p_sym, resume_dir=resume_dir,
                              options=options, log=log)
    study = summarise_ensembles(raw, width_ratio=width_ratio, seed=seed, n_boot=n_boot)
    facts = {k: raw[k] for k in ("executor", "computed_blocks", "resumed_blocks", "seconds",
                                 "bytes_per_worker", "workers")}
    return study, facts
