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
# The estimators live in isostat.stats (one home for statistics); these names stay
# importable from here for existing scripts.
from isostat.stats import (LinearFit, LogSummary, Saturation, bootstrap_log10_mean,  # noqa: F401
                           growth_rate, histogram_power_law, log_bin_density, mean_sem,
                           saturation,
                           summarize_log_values, weighted_linear_fit)

#: Former name of :func:`isostat.stats.histogram_power_law`.
fit_power_law = histogram_power_law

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


# ---------------------------------------------------------------------------
# P_h(δy): distributions of induced displacements (model §5, paper Fig. results_cd b).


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
        lc, lc_err, _ = mean_sem(c) if c.size else (-math.inf, math.nan, 0)
        if fit_window is not None:
            window = (float(fit_window[0]), float(fit_window[1]))
        elif lc > 3:
            window = (window_fraction[0] * lc, window_fraction[1] * lc)
        else:
            window = (math.nan, math.nan)
        theta, theta_err, nb_p = histogram_power_law(edges, positive[k], window, total=n)
        theta_n, theta_n_err, nb_n = histogram_power_law(edges, negative[k], window, total=n)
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
