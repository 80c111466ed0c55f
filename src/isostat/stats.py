"""Statistics: the one home of every fit, bootstrap and summary the package reports.

Every error bar in :mod:`isostat` comes from a function here, so each estimator
has one implementation, one docstring and one set of tests:

* straight lines and growth rates — :func:`weighted_linear_fit`,
  :func:`growth_rate` (``log10 y`` against ``x``: the paper's exponential
  divergences), :func:`power_law_fit` (``y = A x^a`` in log-log space);
* power laws of binned counts — :func:`histogram_power_law` (the exponent θ of
  ``P_h(δy) ~ |δy|^-θ``, model §5), :func:`log_bin_density`;
* broad positive observables given by their ``log10`` values —
  :func:`summarize_log_values`, :func:`bootstrap_log10_mean`,
  :func:`log10_mean_error` (``D_y`` spans hundreds of decades between realisations, so
  ``log10 <D_y>`` is set by its few largest samples and needs a tail-aware error);
* plateaus — :func:`saturation`;
* resampling — :func:`bootstrap`, which resamples *realisations* (rows of its
  arrays), the independent unit of every ensemble: sites, bonds or heights of
  one realisation are correlated, so errors that treat them as independent are
  too small (issue 12).

Conventions: errors are one standard error unless a function says otherwise;
``nan`` means "not measurable from these data" and every record says why where
it can.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["LinearFit", "weighted_linear_fit", "growth_rate", "PowerLawFit", "power_law_fit",
           "log_bin_density", "histogram_power_law", "LogSummary", "summarize_log_values",
           "bootstrap_log10_mean", "Log10MeanError", "log10_mean_error", "Saturation", "saturation", "Bootstrap", "bootstrap",
           "mean_sem", "linear_slope"]


# --------------------------------------------------------------------------- lines and laws


@dataclass(frozen=True)
class LinearFit:
    """``y = intercept + slope x`` by weighted least squares.

    ``slope_err`` is the standard error, scaled up by ``sqrt(chi2/dof)`` when
    the scatter exceeds the stated errors (never scaled down).
    """

    slope: float
    slope_err: float
    intercept: float
    intercept_err: float
    chi2_dof: float
    n_points: int


def weighted_linear_fit(x, y, sigma=None) -> LinearFit:
    """Weighted least-squares straight line with standard errors."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    s = np.ones_like(y) if sigma is None else np.asarray(sigma, dtype=float)
    ok &= np.isfinite(s) & (s > 0)
    x, y, s = x[ok], y[ok], s[ok]
    n = x.size
    if n < 2:
        return LinearFit(math.nan, math.nan, math.nan, math.nan, math.nan, n)
    w = 1.0 / s**2
    sw, sx, sy = w.sum(), (w * x).sum(), (w * y).sum()
    sxx, sxy = (w * x * x).sum(), (w * x * y).sum()
    det = sw * sxx - sx * sx
    if det <= 0:
        return LinearFit(math.nan, math.nan, math.nan, math.nan, math.nan, n)
    slope = (sw * sxy - sx * sy) / det
    intercept = (sxx * sy - sx * sxy) / det
    resid = y - intercept - slope * x
    dof = n - 2
    chi2_dof = float((w * resid**2).sum() / dof) if dof > 0 else math.nan
    inflate = math.sqrt(max(1.0, chi2_dof)) if (dof > 0 and sigma is not None) else (
        math.sqrt(chi2_dof) if dof > 0 else math.nan)
    return LinearFit(float(slope), float(math.sqrt(sw / det) * inflate), float(intercept),
                     float(math.sqrt(sxx / det) * inflate), chi2_dof, n)


def growth_rate(x, log10_y, log10_err=None) -> LinearFit:
    """Slope of ``log10 y`` against ``x`` (e.g. ``log10 <D_y>`` vs ``H``, ``log10 δ_M`` vs ``h``)."""
    return weighted_linear_fit(x, log10_y, log10_err)

@dataclass(frozen=True)
class PowerLawFit:
    """Weighted least-squares fit ``log y = log A + exponent · log x``.

    Attributes
    ----------
    exponent, exponent_se : float
        Slope and its standard error (from the weights; multiplied by
        ``sqrt(chi2/dof)`` when that exceeds 1).
    prefactor : float
    chi2_dof : float
        Reduced chi-square with the given errors.
    """

    exponent: float
    exponent_se: float
    prefactor: float
    chi2_dof: float


def power_law_fit(x, y, y_se) -> PowerLawFit:
    """Fit ``y = A x^exponent`` by weighted least squares in log-log space.

    Parameters
    ----------
    x, y, y_se : array_like, shape (n,)
        ``y > 0`` with standard errors ``y_se > 0`` (``σ_log y = y_se / y``); ``n >= 2``.

    Returns
    -------
    PowerLawFit
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    s = np.asarray(y_se, dtype=float) / y
    if len(x) < 2 or np.any(y <= 0) or np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise ValueError("power_law_fit needs >= 2 points with y > 0 and positive errors")
    X = np.column_stack([np.ones_like(x), np.log(x)])
    w = 1.0 / s**2
    try:
        cov = np.linalg.inv(X.T @ (w[:, None] * X))
    except np.linalg.LinAlgError:
        raise ValueError("power_law_fit: the x values are degenerate (all equal)") from None
    beta = cov @ (X.T @ (w * np.log(y)))
    resid = (np.log(y) - X @ beta) / s
    chi2 = float(resid @ resid) / max(len(x) - 2, 1)
    # Scaled up (never down) when the scatter exceeds the stated errors; with two
    # points chi2 = 0 and the error is the propagated one.
    se = math.sqrt(cov[1, 1]) * max(1.0, math.sqrt(chi2))
    return PowerLawFit(float(beta[1]), se, float(math.exp(beta[0])), chi2)


def linear_slope(values, x_min: float = 0.0, x=None) -> tuple[float, float]:
    """Unweighted least-squares slope of ``values`` against ``x`` (default: their index)
    over the finite points with ``x >= x_min``, and its standard error from the scatter.

    Returns ``(nan, nan)`` with fewer than 3 points.
    """
    v = np.asarray(values, dtype=float)
    xs = np.arange(len(v), dtype=float) if x is None else np.asarray(x, dtype=float)
    sel = (xs >= x_min) & np.isfinite(v)
    if sel.sum() < 3:
        return math.nan, math.nan
    fit = weighted_linear_fit(xs[sel], v[sel])
    return fit.slope, fit.slope_err


# --------------------------------------------------------------------------- binned power laws


def log_bin_density(edges: np.ndarray, counts: np.ndarray, total: float):
    """Centres and ``log10`` densities of log-binned counts of ``|δy|``.

    ``edges`` are bin edges in ``log10 |δy|`` (regular, ``nbins + 1``) and
    ``counts`` the ``nbins + 2`` counts including under/overflow (dropped
    here).  The density per unit ``δy``, normalised by ``total`` sites, is
    ``count / (total · Δδy)``; computed in log space (bins reach 10**1000).

    Returns ``(log10_centre, log10_density, counts_in_bins)``; empty bins
    have density ``-inf``.
    """
    width = edges[1] - edges[0]
    c = np.asarray(counts[1:-1], dtype=float)
    log10_delta = edges[:-1] + math.log10(10.0**width - 1.0)
    with np.errstate(divide="ignore"):
        dens = np.log10(c) - math.log10(total) - log10_delta
    centre = edges[:-1] + width / 2          # geometric centre of the bin
    return centre, dens, c


def histogram_power_law(edges, counts, window: tuple[float, float], total: float | None = None):
    """Fit ``P(δy) ~ |δy|^-θ`` to log-binned counts over ``window`` (log10 limits).

    Weighted least squares of ``log10 density`` against ``log10 δy`` on the
    non-empty bins whose centre lies in the window, with Poisson errors
    ``σ(log10 n) = 1 / (ln 10 · sqrt(n))``.  Returns ``(theta, theta_err, n_bins)``.
    """
    total = float(np.sum(counts)) if total is None else total
    centre, dens, c = log_bin_density(np.asarray(edges), np.asarray(counts), max(total, 1.0))
    sel = (centre >= window[0]) & (centre <= window[1]) & (c > 0)
    if sel.sum() < 3:
        return math.nan, math.nan, int(sel.sum())
    fit = weighted_linear_fit(centre[sel], dens[sel], 1.0 / (math.log(10.0) * np.sqrt(c[sel])))
    return -fit.slope, fit.slope_err, int(sel.sum())

# --------------------------------------------------------------------------- broad positive samples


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
    >>> print(f"{s.mean:.6f} {s.zero_fraction:.6f}")
    3.666667 0.333333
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
    srt = np.sort(lv)
    a, b = srt[(n - 1) // 2], srt[n // 2]
    if a == b or a == -math.inf:
        # Even n: the median is the arithmetic mean of the two middle values (log-added).
        log10_median = float(b - math.log10(2.0) if a == -math.inf and n % 2 == 0 and b > a
                             else b)
    else:
        log10_median = float(b + math.log10((1.0 + 10.0 ** (a - b)) / 2.0))
    return LogSummary(
        n=n, log10_mean=float(log10_mean), mean=_pow10(log10_mean),
        sem=_pow10(log10_sem) if not math.isnan(log10_sem) else math.nan,
        log10_sem=float(log10_sem), median=_pow10(log10_median), log10_median=log10_median,
        mean_log10=float(nz.mean()), std_log10=float(nz.std(ddof=1)) if nz.size > 1 else math.nan,
        zero_fraction=zero_fraction,
    )


def bootstrap_log10_mean(log10_values, *, n_boot: int = 2000, level: float = 0.95,
                         seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of ``log10 <v>`` (samples given as log10).

    Resamples the samples with replacement ``n_boot`` times; all in log space.
    Returns ``(low, high)`` in log10 units.
    """
    lv = np.asarray(log10_values, dtype=float)
    if lv.size < 2:
        return (math.nan, math.nan)
    finite = np.isfinite(lv)
    if not finite.any():
        return (-math.inf, -math.inf)
    m = lv[finite].max()
    rel = np.where(finite, 10.0 ** (np.where(finite, lv, m) - m), 0.0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, lv.size, size=(n_boot, lv.size))
    means = rel[idx].mean(axis=1)
    with np.errstate(divide="ignore"):
        logs = m + np.log10(means)
    a = (1.0 - level) / 2
    logs = np.sort(logs)             # -inf (a resample of zeros only) sorts first
    k_lo = int(math.floor(a * (n_boot - 1)))
    k_hi = int(math.ceil((1 - a) * (n_boot - 1)))
    return (float(logs[k_lo]), float(logs[k_hi]))


@dataclass(frozen=True)
class Log10MeanError:
    """``log10 <v>`` of broad positive samples and an error that matches run-to-run scatter.

    Attributes
    ----------
    value : float
        ``log10 <v>`` (zeros included).
    err : float
        Its standard error (decades): the m-out-of-n bootstrap extrapolation (see
        :func:`log10_mean_error`), never below ``bootstrap_err``.
    bootstrap_err : float
        Standard deviation of ``log10`` of the mean over ordinary (n-out-of-n) bootstrap
        resamples.
    delta_err : float
        First-order propagation of the s.e.m., ``sem / (<v> ln 10)`` (what the CLI quoted
        before issue 25).
    exponent : float
        ``b`` of ``SD(m) ∝ m^-b`` over the subsample sizes (1/2 for a light-tailed ``v``;
        smaller when a few samples set the mean); ``nan`` where too few samples.
    effective_samples : float
        ``(Σ v)² / Σ v²``: how many samples the mean effectively rests on.
    method : str
        ``"m-out-of-n bootstrap extrapolation"`` or ``"bootstrap"`` (too few samples to
        extrapolate).
    """

    value: float
    err: float
    bootstrap_err: float
    delta_err: float
    exponent: float
    effective_samples: float
    method: str


#: Smallest subsample of the m-out-of-n extrapolation of :func:`log10_mean_error`.
LOG10_MEAN_MIN_SUBSAMPLE = 8


def log10_mean_error(log10_values, *, n_boot: int = 1000, seed: int = 0) -> Log10MeanError:
    """``log10 <v>`` and a standard error for it that holds when a few samples dominate.

    Why not the delta method or the plain bootstrap: ``D_y`` is broad (at 70 × 500 its
    ``log10`` spreads over eight decades), so ``<v>`` rests on its largest few samples and a
    run that happens to hold no extreme one quotes a small error; both the s.e.m. and the
    n-out-of-n bootstrap then fall short of the scatter of independent runs (0.14 against
    0.21 decades at 70 × 500, 500 samples, 16 seeds; ``benchmarks/validate_errors.py``).
    Here the standard deviation ``SD(m)`` of ``log10`` of the mean of ``m`` samples drawn with
    replacement is measured at ``m = n/16, n/8, n/4`` (at least
    :data:`LOG10_MEAN_MIN_SUBSAMPLE`; m-out-of-n bootstrap, consistent for heavy tails), the
    decay ``SD ∝ m^-b`` fitted (``b`` clipped to ``[0, 1/2]``) and extrapolated to ``m = n``.
    For light tails ``b = 1/2`` and the result is the ordinary bootstrap error; it is never
    below it.

    Parameters
    ----------
    log10_values : array_like, shape (n,)
        ``log10 v`` per sample (``-inf`` for ``v = 0``).
    n_boot : int
        Resamples per subsample size.
    seed : int
        Seed of the resampling.

    Returns
    -------
    Log10MeanError
        ``nan`` errors for fewer than 2 samples or when every sample is zero.
    """
    lv = np.asarray(log10_values, dtype=float)
    s = summarize_log_values(lv)
    n = lv.size
    delta = (10.0 ** (s.log10_sem - s.log10_mean) / math.log(10.0)
             if math.isfinite(s.log10_mean) and not math.isnan(s.log10_sem) else math.nan)
    finite = np.isfinite(lv)
    if n < 2 or not finite.any():
        return Log10MeanError(s.log10_mean, math.nan, math.nan, delta, math.nan,
                              float(finite.sum()), "bootstrap")
    rel = np.where(finite, 10.0 ** (np.where(finite, lv, 0.0) - lv[finite].max()), 0.0)
    n_eff = float(rel.sum() ** 2 / (rel ** 2).sum())
    rng = np.random.default_rng(seed)

    def sd_at(m):
        means = rel[rng.integers(0, n, size=(n_boot, m))].mean(axis=1)
        with np.errstate(divide="ignore"):
            logs = np.log10(means)
        logs = logs[np.isfinite(logs)]      # a resample of zeros only has no log
        return float(logs.std(ddof=1)) if logs.size > 1 else math.nan

    boot = sd_at(n)
    ms = [m for m in (n // 16, n // 8, n // 4) if m >= LOG10_MEAN_MIN_SUBSAMPLE]
    if len(ms) < 2 or not math.isfinite(boot):
        return Log10MeanError(s.log10_mean, boot, boot, delta, math.nan, n_eff, "bootstrap")
    sds = np.array([sd_at(m) for m in ms])
    if not np.all(np.isfinite(sds) & (sds > 0)):
        return Log10MeanError(s.log10_mean, boot, boot, delta, math.nan, n_eff, "bootstrap")
    b = -float(np.polyfit(np.log(ms), np.log(sds), 1)[0])
    b = min(max(b, 0.0), 0.5)
    extrapolated = float(sds[-1] * (ms[-1] / n) ** b)
    return Log10MeanError(s.log10_mean, max(extrapolated, boot), boot, delta, b, n_eff,
                          "m-out-of-n bootstrap extrapolation")


# --------------------------------------------------------------------------- plateaus


@dataclass(frozen=True)
class Saturation:
    """Saturation of ``D_y(H)`` for ``O_v > 0``: plateau value and where it is reached."""

    plateau_log10: float
    plateau_log10_err: float
    saturation_height: float
    saturated: bool


def saturation(heights, log10_values, log10_errs, *, tolerance: float = 0.1) -> Saturation:
    """Plateau of a curve ``log10 y(H)``: mean of the points within ``tolerance`` decades
    (and their errors) of the last point; the saturation height is the smallest
    ``H`` from which all later points lie within that band.  ``saturated`` is
    False when only the last point is in the band (no plateau seen)."""
    h = np.asarray(heights, dtype=float)
    y = np.asarray(log10_values, dtype=float)
    e = np.asarray(log10_errs, dtype=float)
    order = np.argsort(h)
    h, y, e = h[order], y[order], e[order]
    band = np.abs(y - y[-1]) <= np.maximum(tolerance, 2 * np.nan_to_num(e, nan=0.0))
    k = len(y) - 1
    while k > 0 and band[k - 1]:
        k -= 1
    plateau = y[k:]
    err = float(np.sqrt(np.nansum(e[k:] ** 2)) / len(plateau)) if len(plateau) else math.nan
    return Saturation(float(plateau.mean()), err, float(h[k]), bool(len(plateau) >= 2))


# --------------------------------------------------------------------------- resampling


def mean_sem(values) -> tuple[float, float, int]:
    """Mean, standard error ``std(ddof=1)/sqrt(n)`` and count of the finite values.

    The standard error is ``nan`` for fewer than two values.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return math.nan, math.nan, 0
    return float(v.mean()), (float(v.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan), n


@dataclass(frozen=True)
class Bootstrap:
    """A statistic of an ensemble and its bootstrap error over realisations.

    Attributes
    ----------
    value : float or ndarray
        The statistic of the full ensemble.
    err : float or ndarray
        Standard deviation of the bootstrap replicates (the standard error).
    low, high : float or ndarray
        Percentile interval of the replicates at ``level``.
    n_realisations : int
        Realisations resampled (the independent unit).
    n_boot : int
        Replicates drawn.
    failed : float
        Fraction of replicates whose statistic was not finite (left out of
        ``err``, ``low`` and ``high``; a large value means the statistic is
        fragile at this ensemble size).
    level : float
    """

    value: float | np.ndarray
    err: float | np.ndarray
    low: float | np.ndarray
    high: float | np.ndarray
    n_realisations: int
    n_boot: int
    failed: float
    level: float


#: Default number of bootstrap replicates: the error of a standard error from B
#: replicates is ~1/sqrt(2B), 2 % here.
N_BOOT = 1000


def bootstrap(statistic: Callable, *data, n_boot: int = N_BOOT, seed: int = 0,
              level: float = 0.6827) -> Bootstrap:
    """Bootstrap ``statistic(*data)`` by resampling realisations with replacement.

    Parameters
    ----------
    statistic : callable
        ``statistic(*arrays) -> float or ndarray``; called on the full data and on
        ``n_boot`` resamples.  It may return ``nan`` (a fit that fails on a
        resample): those replicates are counted in ``failed``.
    *data : array_like
        Arrays whose axis 0 is the realisation (all the same length ``n``).  A
        resample draws ``n`` realisation indices and takes the same rows of every
        array, so quantities measured on one realisation stay together (their
        correlations are kept).
    n_boot : int
    seed : int
        Seed of the resampling (not of any realisation): the same data and seed
        give the same error.
    level : float in (0, 1)
        Coverage of ``low``/``high`` (default: one standard deviation).

    Returns
    -------
    Bootstrap
    """
    if not data:
        raise ValueError("bootstrap needs at least one array of realisations")
    arrays = [np.asarray(d) for d in data]
    n = len(arrays[0])
    if any(len(a) != n for a in arrays):
        raise ValueError("bootstrap: every array needs the same number of realisations "
                         f"(axis 0); got {[len(a) for a in arrays]}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if n_boot < 2:
        raise ValueError(f"n_boot must be >= 2, got {n_boot}")
    value = np.asarray(statistic(*arrays), dtype=float)
    if n < 2:
        nan = np.full(value.shape, math.nan)
        return Bootstrap(_scalar(value), _scalar(nan), _scalar(nan), _scalar(nan), n, 0, 1.0,
                         level)
    rng = np.random.default_rng(seed)
    reps = np.empty((n_boot,) + value.shape)
    for b in range(n_boot):
        idx = rng.integers(0, n, size=n)
        reps[b] = statistic(*(a[idx] for a in arrays))
    return _from_replicates(value, reps, n, level)


def _from_replicates(value: np.ndarray, reps: np.ndarray, n: int, level: float) -> Bootstrap:
    """The :class:`Bootstrap` record of ``reps`` (shape ``(n_boot,) + value.shape``)."""
    ok = np.isfinite(reps)
    failed = float(1.0 - ok.all(axis=tuple(range(1, reps.ndim))).mean()) if reps.ndim > 1 \
        else float(1.0 - ok.mean())
    kept = np.where(ok, reps, np.nan)
    with warnings.catch_warnings():
        # All-nan columns (a statistic that failed on every resample) give nan, quietly.
        warnings.simplefilter("ignore", RuntimeWarning)
        err = np.nanstd(kept, axis=0, ddof=1)
        a = (1.0 - level) / 2
        low = np.nanquantile(kept, a, axis=0)
        high = np.nanquantile(kept, 1.0 - a, axis=0)
    return Bootstrap(_scalar(value), _scalar(err), _scalar(low), _scalar(high), n, len(reps),
                     failed, level)


def _scalar(a: np.ndarray):
    return float(a) if np.ndim(a) == 0 else a



# --- added by issue-12-response


@dataclass(frozen=True)
class Jackknife:
    """A statistic of an ensemble and its delete-one-group jackknife error.

    Attributes
    ----------
    value : float or ndarray
        The statistic of the full ensemble (a statistic may return an array: each
        component gets its own error).
    err : float or ndarray
        ``sqrt((g - 1)/g · Σ (θ_(k) − mean θ_(·))²)`` over the ``g`` finite
        leave-one-group-out replicates (``nan`` with fewer than 3).
    n_groups : int
        Groups of consecutive realisations left out in turn.
    n_realisations : int
    """

    value: float
    err: float
    n_groups: int
    n_realisations: int


def jackknife(statistic: Callable, *data, groups: int = 10) -> Jackknife:
    """Jackknife ``statistic(*data)`` over realisations, leaving out one group of
    consecutive realisations at a time (for statistics too costly to bootstrap,
    e.g. a nonlinear fit per replicate).

    Parameters
    ----------
    statistic : callable
        ``statistic(*arrays) -> float or ndarray`` (a ``nan`` component of a replicate
        is dropped from that component's error).
    *data : sequence
        Per-realisation items, all of the same length ``n`` (arrays with axis 0 the
        realisation, or lists of arrays of different lengths — e.g. the values each
        realisation contributes to a pooled sample).
    groups : int
        Number of groups (``min(groups, n)`` are used).

    Returns
    -------
    Jackknife

    Examples
    --------
    >>> x = np.arange(20.0)
    >>> j = jackknife(lambda v: float(np.mean(v)), x, groups=20)
    >>> bool(abs(j.err - x.std(ddof=1) / np.sqrt(20)) < 1e-12)
    True
    """
    if not data:
        raise ValueError("jackknife needs at least one sequence of realisations")
    n = len(data[0])
    if any(len(d) != n for d in data):
        raise ValueError("jackknife: every sequence needs the same number of realisations; "
                         f"got {[len(d) for d in data]}")
    if groups < 2:
        raise ValueError(f"groups must be >= 2, got {groups}")

    def take(d, idx):
        if isinstance(d, np.ndarray):
            return d[idx]
        return [d[i] for i in idx]

    value = np.asarray(statistic(*data), dtype=float)
    g = min(int(groups), n)
    reps = []
    if g >= 2:
        for blk in np.array_split(np.arange(n), g):
            keep = np.setdiff1d(np.arange(n), blk)
            reps.append(np.asarray(statistic(*(take(d, keep) for d in data)), dtype=float))
    r = np.array(reps, dtype=float).reshape((len(reps),) + value.shape)
    fin = np.isfinite(r)
    k = fin.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(fin, r, 0.0).sum(axis=0) / np.maximum(k, 1)
        ss = np.where(fin, (r - mean) ** 2, 0.0).sum(axis=0)
        err = np.where(k >= 3, np.sqrt((k - 1) / np.maximum(k, 1) * ss), np.nan)
    return Jackknife(_scalar(value), _scalar(err), g, n)


def pooled_count_error(per_realisation_counts) -> np.ndarray:
    """Standard error of pooled counts ``C_b = Σ_k c_kb`` from the scatter over realisations.

    The pooled count of bin ``b`` is a sum of ``n`` independent realisations' counts, so
    ``σ(C_b) = sqrt(n) · std_k(c_kb)`` — unlike the Poisson ``sqrt(C_b)``, this keeps the
    correlations between the sites of one realisation.

    Parameters
    ----------
    per_realisation_counts : array_like, shape (n, nbins)

    Returns
    -------
    ndarray, shape (nbins,)
        ``nan`` for fewer than two realisations.

    Examples
    --------
    >>> bool(np.allclose(pooled_count_error([[1, 0], [3, 0]]), [2.0, 0.0]))
    True
    """
    c = np.asarray(per_realisation_counts, dtype=float)
    n = c.shape[0]
    if n < 2:
        return np.full(c.shape[1:], np.nan)
    return c.std(axis=0, ddof=1) * math.sqrt(n)


# --- added by issue-12-networks: several ensembles, and where two measured curves cross


def bootstrap_groups(statistic: Callable, *groups, paired: bool | None = None,
                     n_boot: int = N_BOOT, seed: int = 0, level: float = 0.6827) -> Bootstrap:
    """Bootstrap a statistic of several ensembles, resampling each one's realisations.

    Parameters
    ----------
    statistic : callable
        ``statistic(*groups) -> float or ndarray`` (``nan`` allowed: counted in
        ``failed``).
    *groups : array_like
        One array per ensemble, axis 0 its realisations (e.g. the sample
        thresholds of each lattice size).
    paired : bool, optional
        Resample the *same* indices in every group (realisation ``k`` of every
        ensemble stays together: right when the ensembles share master seeds and
        may be correlated sample by sample).  Default: paired when every group
        has the same length, independent resampling of each group otherwise.
    n_boot, seed, level
        As :func:`bootstrap`.

    Returns
    -------
    Bootstrap
        ``n_realisations`` is the realisations per group when paired, the
        smallest group otherwise.
    """
    arrays = [np.asarray(g) for g in groups]
    if not arrays:
        raise ValueError("bootstrap_groups needs at least one ensemble")
    sizes = [len(a) for a in arrays]
    if paired is None:
        paired = len(set(sizes)) == 1
    if paired:
        return bootstrap(statistic, *arrays, n_boot=n_boot, seed=seed, level=level)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if n_boot < 2:
        raise ValueError(f"n_boot must be >= 2, got {n_boot}")
    value = np.asarray(statistic(*arrays), dtype=float)
    if min(sizes) < 2:
        nan = np.full(value.shape, math.nan)
        return Bootstrap(_scalar(value), _scalar(nan), _scalar(nan), _scalar(nan), min(sizes),
                         0, 1.0, level)
    rng = np.random.default_rng(seed)
    reps = np.empty((n_boot,) + value.shape)
    for b in range(n_boot):
        reps[b] = statistic(*(a[rng.integers(0, len(a), size=len(a))] for a in arrays))
    return _from_replicates(value, reps, min(sizes), level)


def first_crossing(x, y_a, y_b) -> tuple[float, int]:
    """First sign change of ``y_a - y_b`` along ``x`` (exact zeros skipped), linearly
    interpolated, and the number of sign changes; ``(nan, 0)`` when they do not cross.

    Only the given points are used: nothing is extrapolated beyond ``x``.

    >>> first_crossing([0, 1, 2], [0, 1, 2], [1, 1.5, 1.5])
    (1.5, 1)
    """
    x = np.asarray(x, dtype=float)
    d = np.asarray(y_a, dtype=float) - np.asarray(y_b, dtype=float)
    s = np.sign(np.where(np.isfinite(d), d, 0.0))
    nz = np.flatnonzero(s != 0)
    if nz.size < 2:
        return math.nan, 0
    ch = np.flatnonzero(s[nz][1:] != s[nz][:-1])
    if ch.size == 0:
        return math.nan, 0
    i, j = nz[ch[0]], nz[ch[0] + 1]
    return float(x[i] + (x[j] - x[i]) * d[i] / (d[i] - d[j])), int(ch.size)


@dataclass(frozen=True)
class CurveCrossing:
    """Where two measured curves cross, with a bootstrap error over realisations.

    Attributes
    ----------
    x : float
        First crossing inside the measured range (``nan``: the curves do not cross there).
    err, low, high : float
        Bootstrap standard deviation and percentile interval of the crossing over
        the replicates in which the curves cross (``nan`` when they do not).
    crosses : bool
    n_sign_changes : int
        More than one: the curves touch at noise level more than once.
    bootstrap_fraction : float
        Fraction of replicates in which the resampled curves cross.
    n_realisations : int
        As :class:`Bootstrap` (per ensemble when paired).
    x_range : tuple of float
        The range the curves were compared over.
    """

    x: float
    err: float
    low: float
    high: float
    crosses: bool
    n_sign_changes: int
    bootstrap_fraction: float
    n_realisations: int
    x_range: tuple


def curve_crossing(x, curve_a: Callable, curve_b: Callable, data_a, data_b, *,
                   paired: bool | None = None, n_boot: int = 200, seed: int = 0,
                   level: float = 0.6827) -> CurveCrossing:
    """Crossing of two curves measured from two ensembles, only where they are measured.

    ``curve_a(data_a)`` and ``curve_b(data_b)`` give the two curves on the grid
    ``x`` from per-realisation data (axis 0: realisations); the crossing is
    :func:`first_crossing` of the two, and its error comes from resampling the
    realisations (:func:`bootstrap_groups`).  No model is fitted and nothing is
    extrapolated: curves that do not change order inside ``x`` have no crossing.
    """
    x = np.asarray(x, dtype=float)
    xa = (float(x.min()), float(x.max())) if x.size else (math.nan, math.nan)
    ya, yb = curve_a(np.asarray(data_a)), curve_b(np.asarray(data_b))
    x0, k = first_crossing(x, ya, yb)

    def stat(da, db):
        return first_crossing(x, curve_a(da), curve_b(db))[0]

    bs = bootstrap_groups(stat, data_a, data_b, paired=paired, n_boot=n_boot, seed=seed,
                          level=level)
    crosses = bool(math.isfinite(x0))
    nan = math.nan
    return CurveCrossing(x0, float(bs.err) if crosses else nan,
                         float(bs.low) if crosses else nan, float(bs.high) if crosses else nan,
                         crosses, k, 1.0 - bs.failed if bs.n_boot else nan, bs.n_realisations, xa)


__all__ += ["bootstrap_groups", "first_crossing", "CurveCrossing", "curve_crossing"]
