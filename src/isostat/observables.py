"""The paper's observables and their disorder averages (model §5).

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

from isostat.isostatic import stream_realisation
from isostat.lattice import Lattice
from isostat.network import generate_network
from isostat.perturbation import BoundaryShift
from isostat.solvers import Solver, plan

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
                          seed=0, i0: int | None = None, solver: Solver = "auto"
                          ) -> SampleSusceptibility:
    """Susceptibility of one realisation to the default boundary shift (model §4–5).

    Parameters
    ----------
    width, height : int
    ov, p_sym : float
    seed : int, SeedSequence or Generator
    i0 : int, optional
        Perturbed boundary column (default ``W // 2``).
    solver : {"auto", "exact", "rational", "direct", "pcg", "cg", "dense"}
        :data:`isostat.solvers.SOLVERS`, decided by :func:`isostat.solvers.plan`:
        ``"auto"`` / ``"exact"`` use the exact streaming engine at ``ov == 0``; an
        elastic method (or ``"auto"`` at ``ov > 0``) the elastic solver of
        :mod:`isostat.elasticity`; ``"rational"`` the exact rational engine.
    """
    pert = BoundaryShift(width // 2 if i0 is None else i0)
    how = plan(solver, isostatic=ov == 0.0)
    if how.engine == "exact":
        s = stream_realisation(width, height, p_sym=p_sym, seed=seed, perturbation=pert)
        return SampleSusceptibility(s.log10_Dy, s.log10_D)
    # elasticity (scipy, ~0.2 s to import) only when an elastic or rational solve runs:
    # the O_v = 0 ensembles' workers never pay for it
    from isostat.lattice_solve import lattice_response

    net = generate_network(width, height, ov=ov, p_sym=p_sym, seed=seed)
    resp = lattice_response(net, pert, solver=solver)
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


# ---------------------------------------------------------------------------
# P_h(δy): distributions of induced displacements (model §5, paper Fig. results_cd b).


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


def fit_power_law(edges, counts, window: tuple[float, float], total: float | None = None):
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


@dataclass(frozen=True)
class HeightDistribution:
    """``P_h(δy)`` at one height, pooled over samples (model §5).

    Attributes
    ----------
    height : int
        ``h`` rows above the perturbed site.
    cone_sites : int
        Sites pooled (cone sites at that height × samples).
    zero_weight : float
        Fraction of those sites with ``δy == 0`` exactly (paper: 0.47).
    positive_fraction : float
        Among moving sites, the fraction with ``δy > 0`` (symmetry: 1/2).
    theta, theta_err : float
        Power-law exponent of ``P_h(|δy|)`` for ``δy > 0`` and its standard error.
    theta_negative, theta_negative_err : float
        The same for ``δy < 0`` (symmetry check).
    theta_reason, theta_negative_reason : str
        Why the exponent is NaN ("" when it was fitted).
    fit_window : tuple of float
        ``(log10 low, log10 high)`` of the fit.
    log10_cutoff, log10_cutoff_err : float
        Mean over samples of ``log10 max |δy|`` in the row (``δ_M(h)``) and its s.e.m.
    log10_centre, log10_density_positive, log10_density_negative : ndarray
        Log-binned densities (normalised by ``cone_sites``).
    """

    height: int
    cone_sites: int
    zero_weight: float
    positive_fraction: float
    theta: float
    theta_err: float
    theta_negative: float
    theta_negative_err: float
    fit_window: tuple
    log10_cutoff: float
    log10_cutoff_err: float
    log10_centre: np.ndarray
    log10_density_positive: np.ndarray
    log10_density_negative: np.ndarray
    theta_reason: str = ""
    theta_negative_reason: str = ""


def _fit_reason(value: float, n_bins: int, window) -> str:
    """Why a fitted exponent is NaN ("" when it is not)."""
    if math.isfinite(value):
        return ""
    if not all(math.isfinite(w) for w in window):
        return ("no fit window: the mean log10 cutoff is below 3 decades (give an explicit "
                "fit window)")
    return (f"{n_bins} non-empty histogram bins in the fit window "
            f"[{window[0]:.3g}, {window[1]:.3g}] (3 needed)")


def analyse_distribution(heights, edges, zero, positive, negative, cone_sites,
                         log10_cutoff_samples, *, fit_window=None,
                         window_fraction=(0.3, 0.9)) -> list[HeightDistribution]:
    """Analyse pooled ``δy`` histograms at each height (see :class:`HeightDistribution`).

    Parameters
    ----------
    heights : (k,) ints
    edges : (nbins + 1,) log10 bin edges
    zero, cone_sites : (k,) counts; positive, negative : (k, nbins + 2) counts
    log10_cutoff_samples : (samples, k) per-sample ``log10 max |δy|`` (-inf if none)
    fit_window : (lo, hi) in log10, optional
        Same window at every height.  Default: ``window_fraction`` of the mean
        log10 cutoff at that height (the paper fits 10^10…10^30 at h = 2000,
        where the cutoff is ~10^33: fractions 0.3…0.9).
    """
    out = []
    cut = np.asarray(log10_cutoff_samples, dtype=float).reshape(-1, len(heights))
    for k, h in enumerate(heights):
        n = int(cone_sites[k])
        moving = int(positive[k].sum() + negative[k].sum())
        c = cut[:, k][np.isfinite(cut[:, k])]
        lc = float(c.mean()) if c.size else -math.inf
        lc_err = float(c.std(ddof=1) / math.sqrt(c.size)) if c.size > 1 else math.nan
        if fit_window is not None:
            window = (float(fit_window[0]), float(fit_window[1]))
        elif lc > 3:
            window = (window_fraction[0] * lc, window_fraction[1] * lc)
        else:
            window = (math.nan, math.nan)
        theta, theta_err, nb_p = fit_power_law(edges, positive[k], window, total=n)
        theta_n, theta_n_err, nb_n = fit_power_law(edges, negative[k], window, total=n)
        centre, dens_p, _ = log_bin_density(edges, positive[k], max(n, 1))
        _, dens_n, _ = log_bin_density(edges, negative[k], max(n, 1))
        out.append(HeightDistribution(
            height=int(h), cone_sites=n, zero_weight=float(zero[k]) / n if n else math.nan,
            positive_fraction=float(positive[k].sum()) / moving if moving else math.nan,
            theta=theta, theta_err=theta_err, theta_negative=theta_n,
            theta_negative_err=theta_n_err, fit_window=window, log10_cutoff=lc,
            log10_cutoff_err=lc_err, log10_centre=centre, log10_density_positive=dens_p,
            log10_density_negative=dens_n, theta_reason=_fit_reason(theta, nb_p, window),
            theta_negative_reason=_fit_reason(theta_n, nb_n, window)))
    return out


def growth_rate(x, log10_y, log10_err=None) -> LinearFit:
    """Slope of ``log10 y`` against ``x`` (e.g. ``log10 <D_y>`` vs ``H``, ``log10 δ_M`` vs ``h``)."""
    return weighted_linear_fit(x, log10_y, log10_err)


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


def histogram_field(dy: np.ndarray, apex_i: int, apex_row: int, heights, edges: np.ndarray
                    ) -> dict:
    """Histograms of ``δy`` over the influence cone of a full ``(H, W)`` field.

    The NumPy counterpart of the streaming kernel's histograms (same bins:
    column 0 is the underflow, the last the overflow), for fields from the
    elastic solver.  Returns ``zero``, ``cone_sites`` (k,), ``positive``,
    ``negative`` (k, nbins + 2) and ``log10_cutoff`` (k,) = log10 max |δy| per row.

    Note: an elastic solution is exact only to rounding, so "δy == 0" means
    ``|δy| <= 1e-12 max|δy|`` here (the weight at zero is not exactly
    defined for an elastic field).
    """
    H, W = dy.shape
    cone = Lattice(W, H).cone_mask(apex_i, apex_row=apex_row)
    nb = len(edges) + 1
    k = len(heights)
    out = {"zero": np.zeros(k, np.int64), "cone_sites": np.zeros(k, np.int64),
           "positive": np.zeros((k, nb), np.int64), "negative": np.zeros((k, nb), np.int64),
           "log10_cutoff": np.full(k, -np.inf)}
    scale = float(np.max(np.abs(dy))) if dy.size else 0.0
    tiny = 1e-12 * scale
    inv = 1.0 / (edges[1] - edges[0])
    for j, h in enumerate(heights):
        v = dy[apex_row + h][cone[apex_row + h]]
        out["cone_sites"][j] = v.size
        moving = np.abs(v) > tiny
        out["zero"][j] = int((~moving).sum())
        if moving.any():
            out["log10_cutoff"][j] = float(np.log10(np.abs(v[moving]).max()))
        for key, sel in (("positive", v > tiny), ("negative", v < -tiny)):
            b = np.floor((np.log10(np.abs(v[sel])) - edges[0]) * inv).astype(np.int64) + 1
            out[key][j] = np.bincount(np.clip(b, 0, nb - 1), minlength=nb)
    return out
