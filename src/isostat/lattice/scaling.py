"""θ(h), ρ and the weight at δy = 0 at large heights: the scaling study of ``P_h(δy)`` (issue 26).

The paper (§3.2) finds ``P_h(δy) ~ h^-ρ |δy|^-θ`` for ``|δy| < δ_M(h)``, fits θ = 0.98 at
h = 2000 on 10^10 < δy < 10^30, suggests θ → 1 and concludes ρ = 1 from normalisation (the
cutoff grows exponentially, so with θ = 1 the ``ln δ_M ∝ h`` decades of the power law must
share a weight that does not grow: ``h^-ρ · h = const``).  This module measures all three
from streamed realisations, never storing a field:

* :class:`ThetaStudyTask` — one realisation of :func:`isostat.lattice.exact.stream_realisation`
  per sample, histograms of ``log10 δy`` at every study height kept *per realisation* (the
  independent unit of every error), at a resolution that follows the height
  (:class:`StudyBins`);
* :func:`analyse_theta_study` — per height: θ with a bootstrap error over realisations and
  the window systematic, the weight at ``δy = 0`` with its error, the cutoff ``δ_M(h)``; and
  ρ from the h-dependence of ``P_h`` at fixed ``δy``;
* :func:`theta_study` — the two together.

Definitions (model §5; notation paper → code: ``δ_M(h) → cutoff``, ``θ → theta``,
``ρ → rho``):

* **cutoff** ``δ_M(h)``: in one realisation, the largest ``|δy|`` over the cone sites of row
  ``1 + h`` (``StreamResult.row_log10_max_dy``; sites outside the cone never move); reported
  as the mean over realisations (whose row moved) of ``log10 δ_M`` and its s.e.m.
* **zero weight**: the fraction of the row's cone sites with ``δy == 0`` exactly (the engine
  is exact: dyadic rationals), pooled over realisations (all of them: a realisation whose
  perturbation died out contributes a row of zeros); error: s.e.m. over realisations (the
  cone has the same number of sites in every realisation).
* **θ(h)**: weighted least-squares slope of the log-binned density of ``δy > 0`` (the paper
  shows ``δy > 0`` only) on the window ``WINDOW_FRACTION`` = 0.3–0.9 of the mean
  ``log10 δ_M(h)`` (the paper's 10^10–10^30 at a cutoff of ~10^33); error: bootstrap over
  realisations; **window systematic**: the largest change of θ over the windows
  :data:`WINDOW_SHIFTS` (windows of the same width, 0.6 of ``log10 δ_M``, whose lower edge
  runs from 0.15 to 0.30 of it: the range where the fit is valid, above the lower edge of
  ``P_h`` and no closer to the cutoff than the paper's window).
  No fit where the mean cutoff is below :data:`MIN_CUTOFF_DECADES` (the distribution then
  spans about a decade of dyadic values: at h = 50, ``log10 δ_M`` ≈ 0.4).
* **ρ**: ``P_h(δy)`` at *fixed* ``δy`` against ``h``.  For every whole decade
  ``[10^j, 10^(j+1))`` that lies inside the θ fit window of at least two heights, the
  fraction of cone sites with ``δy`` in it, ``f_h(j)`` (proportional to ``P_h`` at that
  ``δy``: the decade's width is the same at every height), is fitted as
  ``log10 f_h(j) = c_j − ρ log10 h`` with one intercept per decade and one common ρ (a
  fixed-effects fit: the ``δy``-dependence, whatever θ is, is absorbed by ``c_j``; ρ comes
  only from comparing heights at the same ``δy``); error: bootstrap over realisations
  (all heights of a realisation resampled together, so their correlation is kept); window
  systematic: the largest change of ρ over the same window shifts.  The fit is restricted
  to the power-law window because ``P_h`` also has a *lower* edge that grows with ``h``
  (at h = 2000 no ``|δy|`` below 10^3.9 occurs in 20 realisations): at fixed ``δy`` below
  that edge ``P_h`` falls to zero, which is not the power-law regime the paper's relation
  describes.

**Extrapolation of θ(h)** (:data:`THETA_INF_MIN_CUTOFF`): if the distribution of
``u = log10|δy| / log10 δ_M(h)`` tends to a fixed shape (a scaling form: density per decade
``(1 / log10 δ_M) F(u)``), the local slope on the window (fixed fractions of ``u``) is
``1 − θ(h) = κ / log10 δ_M(h)`` with ``κ`` the mean slope of ``log10 F`` there; so
``θ(h) = θ_∞ − κ / log10 δ_M(h)`` is fitted (weighted least squares, each height's
bootstrap error and window systematic combined in quadrature, heights whose mean cutoff
reaches 10^30, the paper's window, and not ``range_exceeded``) and its χ² says whether
the form holds.  The same form
predicts ρ at fixed ``δy`` inside the window ``≈ 1 + u κ ln 10`` (not 1), tending to 1 only
as ``u → 0``, i.e. at fixed ``δy`` and ``h → ∞``.  The θ errors of different heights come
from the same realisations (correlated), so the χ² is indicative.

References
----------
C. F. Moukarzel (1998), §3.2, the relation ``P_h(δy) ~ h^-ρ |δy|^-θ`` and the paragraph that
follows it; model §5.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from isostat._validate import check_int, check_probability
from isostat.ensemble.engine import run_ensemble
from isostat.lattice.exact import stream_realisation
from isostat.lattice.observables import row_progress
from isostat.stats import (bootstrap, histogram_power_law, log_bin_density, mean_sem,
                           weighted_linear_fit)

__all__ = ["StudyBins", "study_bins", "ThetaStudyTask", "HeightScaling", "ThetaStudy",
           "analyse_theta_study", "analyse_task_data", "theta_study", "rho_fixed_delta",
           "theta_extrapolation"]

#: Growth of ``log10 δ_M(h)`` per row used only to *choose* the resolution at each height:
#: measured 34.6 / 2000 = 0.017 at h = 2000 (20 realisations of 2002 × 2002, mean of
#: ``log10 δ_M``: 0.35, 2.94, 6.09, 16.3, 34.6 at h = 50, 200, 400, 1000, 2000; s.d. over
#: realisations 0.4 to 1.1 decades), rounded up.
PREDICTED_GROWTH_PER_ROW = 0.018
#: Upper end of the histogram at height h: ``HIST_TOP_PER_ROW · h + HIST_TOP_MARGIN``
#: decades, ≥ 1.6 × the measured mean cutoff at every h ≥ 1000 and 10 decades above it at
#: small h (beyond: the overflow bin, counted and reported, never fitted).
HIST_TOP_PER_ROW = 0.03
HIST_TOP_MARGIN = 10.0
#: Lower end (``log10 |δy|``): the smallest nonzero ``|δy|`` seen is 1/2 (dyadic values start at
#: the perturbation's own size); anything below goes to the underflow bin (counted).
HIST_LOG10_LOW = -4.0
#: Resolution rule: at least this many bins in the default fit window (0.6 of the
#: predicted cutoff's decades), bins per decade a power of two between 1 and
#: :data:`MAX_BINS_PER_DECADE` (so every height's bins are unions of the finest bins).
MIN_WINDOW_BINS = 48
MAX_BINS_PER_DECADE = 64
#: θ's default window: fractions of the mean log10 cutoff (the paper's 10^10..10^30 at ~10^33).
WINDOW_FRACTION = (0.3, 0.9)
#: Windows refitted for the window systematic: windows of the default width (0.6 of the
#: mean log10 cutoff: the paper's 20 decades at its cutoff 10^33.3) whose lower edge runs
#: from 0.15 to 0.30 of it in steps of 0.05 — the range where the fit is valid: above the
#: lower edge of P_h (no ``|δy|`` below 10^3.9, 0.11 of log10 δ_M, at h = 2000) and with the
#: upper edge no closer to the cutoff than the paper's window (0.9), beyond which the
#: cutoff's fall steepens the slope (quick preset, h = 398: θ on windows 0.3 wide is flat,
#: 0.83–0.87, for lower edges 0.15–0.55, and rises to 0.93 and 1.05 as the upper edge
#: reaches 0.9 and 0.95).  The default window (0.3, 0.9) is the last of them.
WINDOW_SHIFTS = tuple((round(lo, 2), round(lo + 0.6, 2)) for lo in (0.15, 0.20, 0.25, 0.30))
#: The window systematic in words, for reports.
WINDOW_SYSTEMATIC_TEXT = ("largest change of the fitted exponent over windows 0.6 log10 δ_M "
                          "wide whose lower edge runs from 0.15 to 0.30 of log10 δ_M (upper "
                          "edge 0.75–0.9), the range where the power-law fit is valid")
#: No θ fit below this mean log10 cutoff (decades).
MIN_CUTOFF_DECADES = 3.0
#: θ(h) is extrapolated from heights whose mean log10 cutoff reaches this (the paper's
#: window top, 10^30: h ≳ 2000).
THETA_INF_MIN_CUTOFF = 30.0
#: The streaming engine holds every value as a float64 mantissa times 2^E with an int64
#: exponent E of its own once a row's values span too many decades for one float64 scale
#: per row (:data:`isostat.lattice._kernels.WIDE_MARGIN_LOG2`; before issue 26's per-value
#: exponents, values 2^1074 (323.3 decades) below their row's largest were flushed to zero,
#: which happened from h ≈ 2.5 × 10^4: measured spread 244 decades at h = 2 × 10^4, 327 at
#: 3 × 10^4, growing ~0.012 decades per row).  A height whose largest spread of nonzero
#: ``|δy|`` within one realisation reaches RANGE_LIMIT_DECADES (the int64 exponents' range,
#: ~1.4 × 10^18 decades: never, in practice) is flagged ``range_exceeded``.
RANGE_LIMIT_DECADES = float(2**62) * math.log10(2.0)
#: Bootstrap replicates over realisations, and the resampling seed.
N_BOOT = 400
BOOT_SEED = 26


@dataclass(frozen=True)
class StudyBins:
    """Per-height histogram bins of a study, all unions of one fine regular grid.

    Height ``k`` has ``bins_per_decade[k]`` bins per decade from
    :data:`HIST_LOG10_LOW` to ``top[k]`` plus an underflow (column 0) and an overflow
    (last column), stored at ``offsets[k]:offsets[k+1]`` of one flat vector per sample.
    """

    heights: tuple
    bins_per_decade: tuple
    top: tuple
    fine_bins_per_decade: int
    low: float = HIST_LOG10_LOW

    @property
    def fine_top(self) -> float:
        return float(max(self.top))

    @property
    def sizes(self) -> np.ndarray:
        return np.array([int(round((t - self.low) * b)) + 2
                         for t, b in zip(self.top, self.bins_per_decade)], dtype=np.int64)

    @property
    def offsets(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(self.sizes)])

    def edges(self, k: int) -> np.ndarray:
        """Bin edges of height ``k`` (``log10 |δy|``), without under- and overflow."""
        b = self.bins_per_decade[k]
        n = int(round((self.top[k] - self.low) * b))
        return self.low + np.arange(n + 1) / b

    def rebin(self, fine: np.ndarray) -> np.ndarray:
        """Flat per-height counts from the stream's ``(k, nfine + 2)`` counts."""
        out = np.zeros(int(self.offsets[-1]), dtype=np.int64)
        for k, (b, t) in enumerate(zip(self.bins_per_decade, self.top)):
            f = self.fine_bins_per_decade // b
            n = int(round((t - self.low) * b))
            row = fine[k]
            regular = row[1:1 + n * f].reshape(n, f).sum(axis=1)
            o = int(self.offsets[k])
            out[o] = row[0]
            out[o + 1:o + 1 + n] = regular
            out[o + 1 + n] = row[1 + n * f:].sum()
        return out

    def split(self, flat: np.ndarray) -> list:
        """``flat`` (..., total) → one ``(..., sizes[k])`` array per height."""
        o = self.offsets
        return [flat[..., o[k]:o[k + 1]] for k in range(len(self.heights))]


def study_bins(heights) -> StudyBins:
    """The bins of a study at ``heights`` (the rule of :data:`MIN_WINDOW_BINS`).

    >>> b = study_bins([50, 2000, 100000])
    >>> b.bins_per_decade, b.top
    ((64, 4, 1), (12.0, 70.0, 3010.0))
    """
    hs = tuple(int(h) for h in heights)
    bpd, top = [], []
    for h in hs:
        window_decades = (WINDOW_FRACTION[1] - WINDOW_FRACTION[0]) * max(
            1.0, PREDICTED_GROWTH_PER_ROW * h)
        need = MIN_WINDOW_BINS / window_decades
        b = 1
        while b < need and b < MAX_BINS_PER_DECADE:
            b *= 2
        bpd.append(b)
        top.append(float(math.ceil(HIST_TOP_PER_ROW * h + HIST_TOP_MARGIN)))
    return StudyBins(hs, tuple(bpd), tuple(top), max(bpd) if bpd else 1)


@dataclass(frozen=True)
class ThetaStudyTask:
    """Per-realisation histograms of ``δy`` at study heights (O_v = 0, exact stream).

    Per-sample fields: ``zero`` and ``cone_sites`` (heights,) counts, ``log10_cutoff``
    (heights,) = ``log10 δ_M`` of the realisation (``-inf`` where nothing moved), and
    ``positive`` / ``negative``: the flat per-height counts of :class:`StudyBins`.
    """

    width: int
    height: int
    heights: tuple
    p_sym: float = 0.5
    name: str = field(default="theta_study", init=False)

    per_sample = ("zero", "cone_sites", "log10_cutoff", "positive", "negative")
    summed = ()

    def __post_init__(self) -> None:
        check_int("width", self.width, minimum=2)
        check_int("height", self.height, minimum=3)
        check_probability("p_sym", self.p_sym)
        hs = tuple(sorted({check_int("heights", h, minimum=1) for h in self.heights}))
        if not hs or hs[-1] > self.height - 2:
            raise ValueError(f"heights must lie in [1, {self.height - 2}] (row 1 + h < H = "
                             f"{self.height}), got {list(self.heights)}")
        object.__setattr__(self, "heights", hs)

    @property
    def bins(self) -> StudyBins:
        return study_bins(self.heights)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "heights": list(self.heights),
                "p_sym": self.p_sym}

    def estimated_sample_seconds(self) -> float:
        """One core, one realisation: ~5e7 sites/s of the streaming engine."""
        return 2e-8 * float(self.width) * float(self.height) + 1e-3

    def sample(self, seed) -> dict:
        b = self.bins
        s = stream_realisation(self.width, self.height, p_sym=self.p_sym, seed=seed,
                               hist_heights=self.heights, hist_log10_min=b.low,
                               hist_log10_max=b.fine_top,
                               bins_per_decade=b.fine_bins_per_decade, reaction=False,
                               progress=row_progress(self.width, self.height))
        h = s.histograms
        return {"zero": h.zero.astype(np.int64), "cone_sites": h.cone_sites.astype(np.int64),
                "log10_cutoff": s.row_log10_max_dy[h.rows].astype(float),
                "positive": b.rebin(h.positive).astype(np.int32),
                "negative": b.rebin(h.negative).astype(np.int32)}


@dataclass(frozen=True)
class HeightScaling:
    """One height of a :class:`ThetaStudy` (every error over realisations).

    Attributes
    ----------
    height : int
    samples : int
        Realisations.
    cone_sites : int
        Cone sites of the row per realisation.
    zero_weight, zero_weight_err : float
        Weight at ``δy = 0`` (all realisations) and its s.e.m.
    zero_weight_moving, zero_weight_moving_err : float
        The same over the realisations whose row moved.
    moving_samples : int
    log10_cutoff, log10_cutoff_err : float
        Mean over moving realisations of ``log10 δ_M(h)`` and its s.e.m.
    theta, theta_err, theta_fit_err : float
        θ of ``δy > 0`` on ``fit_window``, its bootstrap error over realisations, and the
        fit's own error (Poisson weights, sites taken as independent).
    theta_window_syst : float
        Largest ``|θ(shifted window) − θ|`` over :data:`WINDOW_SHIFTS`.
    fit_window : tuple of float
        ``(log10 low, log10 high)``.
    theta_reason : str
        Why θ is NaN ("" when fitted).
    positive_fraction : float
        Share of moving sites with ``δy > 0`` (symmetry: 1/2).
    underflow, overflow : int
        Sites outside the histogram's range (never fitted; should be 0).
    rho_local, rho_local_err : float
        ρ from this height and the next one up only (the same fixed-``δy`` fit), and its
        bootstrap error: the local exponent ``-d log P_h(δy) / d log h`` (NaN at the top
        height, or when the two windows share no decade).
    log10_spread : float
        Largest spread (decades, to a bin) between the largest and the smallest nonzero
        ``|δy|`` of the row within one realisation.
    range_exceeded : bool
        ``log10_spread >= RANGE_LIMIT_DECADES``: the engine's exponents cannot hold the row
        exactly (never in practice since per-value exponents); the zero weight and the low part of ``P_h`` are not exact (the height is
        left out of every ρ fit and of the θ extrapolation).
    log10_centre, log10_density : ndarray
        Pooled log-binned density of ``δy > 0`` (per unit ``δy``, normalised by cone sites).
    """

    height: int
    samples: int
    cone_sites: int
    zero_weight: float
    zero_weight_err: float
    zero_weight_moving: float
    zero_weight_moving_err: float
    moving_samples: int
    log10_cutoff: float
    log10_cutoff_err: float
    theta: float
    theta_err: float
    theta_fit_err: float
    theta_window_syst: float
    fit_window: tuple
    theta_reason: str
    positive_fraction: float
    underflow: int
    overflow: int
    rho_local: float = math.nan
    rho_local_err: float = math.nan
    log10_spread: float = math.nan
    range_exceeded: bool = False
    log10_centre: np.ndarray = field(repr=False, default=None)
    log10_density: np.ndarray = field(repr=False, default=None)


@dataclass(frozen=True)
class ThetaStudy:
    """θ(h), the zero weight and ρ of a study (see the module docstring for definitions).

    Attributes
    ----------
    heights : tuple of HeightScaling
    rho, rho_err, rho_window_syst : float
        ρ from ``P_h`` at fixed ``δy``, its bootstrap error, the window systematic.
    rho_heights : tuple of int
        Heights that enter the ρ fit (their fit windows share a decade with another's).
    rho_decades : int
        Decades (fixed ``δy`` values) in the fit.
    rho_reason : str
        Why ρ is NaN ("" when fitted).
    rho_prefactor, rho_prefactor_err : float
        ρ of the amplitude ``A_h`` of ``P_h(δy) = A_h δy^-θ_h`` (``δy`` in units of the
        perturbation) on the same decades, with θ_h each height's own fitted θ, and its
        bootstrap error (θ refitted on every resample): where θ depends on h, P_h at fixed
        δy changes also through ``δy^-θ_h``, so this exponent and ``rho`` differ by about
        ``log10 δy · dθ/d log10 h``; the paper's normalisation argument concerns this one.
    theta_inf, theta_inf_err, theta_inf_kappa, theta_inf_chi2_dof : float
        Fit of ``θ(h) = θ_∞ − κ / log10 δ_M(h)`` (module docstring): ``θ_∞``, its error,
        ``κ`` and ``χ²/dof`` (NaN with fewer than 3 heights of cutoff ≥ 10^30).
    theta_inf_heights : tuple of int
    width, height, samples, seed : int
    """

    heights: tuple
    rho: float
    rho_err: float
    rho_window_syst: float
    rho_heights: tuple
    rho_decades: int
    rho_reason: str
    rho_prefactor: float = math.nan
    rho_prefactor_err: float = math.nan
    theta_inf: float = math.nan
    theta_inf_err: float = math.nan
    theta_inf_kappa: float = math.nan
    theta_inf_chi2_dof: float = math.nan
    theta_inf_heights: tuple = ()
    width: int = 0
    height: int = 0
    samples: int = 0
    seed: int = 0


def _windows(lc: float, fraction) -> tuple:
    if math.isfinite(lc) and lc > MIN_CUTOFF_DECADES:
        return (fraction[0] * lc, fraction[1] * lc)
    return (math.nan, math.nan)


def _max_spread(edges: np.ndarray, counts: np.ndarray) -> float:
    """Largest (top − bottom nonempty bin edge) over realisations, ``counts`` (n, nbins + 2)."""
    reg = counts[:, 1:-1] > 0
    if not reg.any():
        return math.nan
    any_ = reg.any(axis=1)
    lo = np.argmax(reg, axis=1)
    hi = reg.shape[1] - 1 - np.argmax(reg[:, ::-1], axis=1)
    spread = edges[hi + 1] - edges[lo]
    return float(spread[any_].max())


def _decade_counts(edges: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Counts per whole decade ``[j, j+1)`` of regular-bin counts ``(..., nbins + 2)``."""
    bpd = int(round(1.0 / (edges[1] - edges[0])))
    lo = int(round(edges[0]))
    n = (len(edges) - 1) // bpd
    reg = counts[..., 1:1 + n * bpd]
    per = reg.reshape(reg.shape[:-1] + (n, bpd)).sum(axis=-1)
    return lo + np.arange(n), per


def rho_fixed_delta(heights, decades, counts, cone_sites, windows, thetas=None
                    ) -> tuple[float, int, tuple]:
    """ρ from ``log10 f_h(j) = c_j − ρ log10 h`` over decades inside each height's window.

    With ``thetas`` (one θ per height) the prefactor's exponent instead: each decade's
    fraction is turned into the amplitude ``A_h`` of ``P_h = A_h δy^-θ_h`` it implies,
    ``log10 A_h = log10 f_h(j) − (1 − θ_h) j − log10((10^(1−θ_h) − 1) / (1 − θ_h))``
    (``δy`` in units of the perturbation), and ``log10 A_h = c_j − ρ log10 h`` is fitted.

    Parameters
    ----------
    heights : (k,) ints
    decades : list of (m_k,) int arrays — the decade ``j`` of each column of ``counts[k]``
    counts : list of (m_k,) pooled counts of ``δy > 0`` per decade
    cone_sites : (k,) pooled cone sites
    windows : list of (lo, hi) log10 windows (NaN: height left out)

    Returns
    -------
    (rho, decades used, heights used)
    """
    js, xs, ys, ws, hs = [], [], [], [], []
    thetas = [None] * len(heights) if thetas is None else thetas
    for h, j, c, n, (lo, hi), t in zip(heights, decades, counts, cone_sites, windows, thetas):
        if not (math.isfinite(lo) and math.isfinite(hi)) or n <= 0:
            continue
        c = np.asarray(c, dtype=float)
        inside = (j >= lo) & (j + 1 <= hi) & (c > 0)
        m = int(inside.sum())
        js.append(j[inside])
        xs.append(np.full(m, math.log10(h)))
        y = np.log10(c[inside] / n)
        if t is not None:
            if not math.isfinite(t):
                return math.nan, 0, ()
            a = 1.0 - t
            y = y - a * j[inside] - (math.log10((10.0 ** a - 1.0) / a) if a != 0 else
                                     math.log10(math.log(10.0)))
        ys.append(y)
        ws.append(c[inside])
        hs.append(np.full(m, int(h)))
    if not js:
        return math.nan, 0, ()
    j, x, y, w, hh = (np.concatenate(a) for a in (js, xs, ys, ws, hs))
    _, g, size = np.unique(j, return_inverse=True, return_counts=True)
    keep = size[g] >= 2
    if not keep.any():
        return math.nan, 0, ()
    g, x, y, w, hh = g[keep], x[keep], y[keep], w[keep], hh[keep]
    sw = np.bincount(g, w)
    with np.errstate(invalid="ignore", divide="ignore"):
        xm = (np.bincount(g, w * x) / sw)[g]
        ym = (np.bincount(g, w * y) / sw)[g]
    den = float(np.sum(w * (x - xm) ** 2))
    if not den > 0:
        return math.nan, 0, ()
    rho = -float(np.sum(w * (x - xm) * (y - ym))) / den
    return rho, int(np.count_nonzero(np.bincount(g))), tuple(int(v) for v in np.unique(hh))


def analyse_theta_study(heights, edges, sample_positive, sample_negative, sample_zero,
                        cone_sites, log10_cutoff, *, fit_window=None,
                        window_fraction=WINDOW_FRACTION, window_shifts=WINDOW_SHIFTS,
                        n_boot: int = N_BOOT, boot_seed: int = BOOT_SEED) -> ThetaStudy:
    """θ(h), zero weight, ``δ_M(h)`` and ρ from per-realisation histograms.

    Parameters
    ----------
    heights : (k,) ints
    edges : list of k arrays (nbins_k + 1,)
        Regular ``log10 |δy|`` bin edges of each height (whole decades apart at integer
        edges, so that decades are unions of bins).
    sample_positive, sample_negative : list of k arrays (samples, nbins_k + 2)
        Counts of ``δy > 0`` / ``δy < 0`` per realisation (column 0 underflow, last overflow).
    sample_zero : (samples, k) counts of ``δy == 0``
    cone_sites : (k,) cone sites per realisation
    log10_cutoff : (samples, k) ``log10 δ_M`` per realisation (``-inf``: nothing moved)
    fit_window : (lo, hi), optional
        One θ window at every height (then no window systematic is computed, and ρ uses
        it too).  Default: ``window_fraction`` of each height's mean log10 cutoff.
    window_shifts : sequence of (lo, hi) fractions for the window systematic.
    n_boot, boot_seed : bootstrap replicates and resampling seed.
    """
    heights = [int(h) for h in heights]
    k = len(heights)
    zero = np.asarray(sample_zero, dtype=np.int64).reshape(-1, k)
    n = zero.shape[0]
    cut = np.asarray(log10_cutoff, dtype=float).reshape(n, k)
    cone = np.asarray(cone_sites, dtype=np.int64).reshape(k)
    pos = [np.asarray(p, dtype=np.int64).reshape(n, -1) for p in sample_positive]
    neg = [np.asarray(p, dtype=np.int64).reshape(n, -1) for p in sample_negative]
    out, windows, lcs = [], [], []
    for i, h in enumerate(heights):
        c = cut[:, i][np.isfinite(cut[:, i])]
        lc, lc_err, _ = mean_sem(c) if c.size else (-math.inf, math.nan, 0)
        lcs.append(lc)
        window = (tuple(float(x) for x in fit_window) if fit_window is not None
                  else _windows(lc, window_fraction))
        windows.append(window)
        e = np.asarray(edges[i], dtype=float)
        total = int(cone[i]) * n
        pooled = pos[i].sum(axis=0)
        theta, fit_err, nb = (histogram_power_law(e, pooled, window, total=total)
                              if all(math.isfinite(w) for w in window) else (math.nan, math.nan, 0))
        if math.isfinite(theta):
            def stat(p, e=e, window=window, per=int(cone[i])):
                return histogram_power_law(e, p.sum(axis=0), window, total=per * len(p))[0]

            boot = bootstrap(stat, pos[i], n_boot=n_boot, seed=boot_seed)
            theta_err = float(boot.err)
            if fit_window is None:
                alt = [histogram_power_law(e, pooled, _windows(lc, f), total=total)[0]
                       for f in window_shifts]
                alt = [a for a in alt if math.isfinite(a)]
                syst = float(np.max(np.abs(np.array(alt) - theta))) if alt else math.nan
            else:
                syst = math.nan
            reason = ""
        else:
            theta_err = syst = math.nan
            reason = (f"mean log10 cutoff {lc:.2f} is not above {MIN_CUTOFF_DECADES:g} decades: "
                      "no power-law window" if not all(math.isfinite(w) for w in window) else
                      f"{nb} non-empty bins in the window [{window[0]:.3g}, {window[1]:.3g}] "
                      "(3 needed)")
        zf = zero[:, i] / cone[i] if cone[i] else np.full(n, math.nan)
        zw, zw_err, _ = mean_sem(zf)
        moving = np.isfinite(cut[:, i])
        zm, zm_err, nm = mean_sem(zf[moving])
        npos, nneg = int(pooled[1:-1].sum()), int(neg[i][:, 1:-1].sum())
        centre, dens, _ = log_bin_density(e, pooled, max(total, 1))     # log space: 10^1000 ok
        spread = _max_spread(e, pos[i] + neg[i])
        out.append(HeightScaling(
            height=h, samples=n, cone_sites=int(cone[i]), zero_weight=zw, zero_weight_err=zw_err,
            zero_weight_moving=zm, zero_weight_moving_err=zm_err, moving_samples=int(nm),
            log10_cutoff=lc, log10_cutoff_err=lc_err, theta=theta, theta_err=theta_err,
            theta_fit_err=fit_err, theta_window_syst=syst, fit_window=window,
            theta_reason=reason,
            positive_fraction=npos / (npos + nneg) if npos + nneg else math.nan,
            underflow=int(pooled[0] + neg[i][:, 0].sum()),
            overflow=int(pooled[-1] + neg[i][:, -1].sum()),
            log10_centre=centre, log10_density=dens, log10_spread=spread,
            range_exceeded=bool(spread >= RANGE_LIMIT_DECADES)))

    # a height beyond the engine's exponent range has lost the low part of its window
    windows = [(math.nan, math.nan) if q.range_exceeded else w for q, w in zip(out, windows)]
    lcs = [math.nan if q.range_exceeded else lc for q, lc in zip(out, lcs)]
    rho, rho_err, rho_syst, rho_h, rho_d, rho_reason = _rho(
        heights, edges, pos, cone, lcs, windows, fit_window, window_shifts, n_boot, boot_seed)
    for i in range(k - 1):
        pair = [w if q in (i, i + 1) else (math.nan, math.nan) for q, w in enumerate(windows)]
        r, e = _rho(heights, edges, pos, cone, lcs, pair, pair, (), n_boot, boot_seed)[:2]
        out[i] = dataclasses.replace(out[i], rho_local=r, rho_local_err=e)
    rho_a, rho_a_err = (_rho_prefactor(heights, edges, pos, cone, windows, n_boot, boot_seed)
                        if math.isfinite(rho) else (math.nan, math.nan))
    return ThetaStudy(tuple(out), rho, rho_err, rho_syst, rho_h, rho_d, rho_reason,
                      rho_prefactor=rho_a, rho_prefactor_err=rho_a_err, samples=n,
                      **theta_extrapolation(out))


def theta_extrapolation(points, min_cutoff: float = THETA_INF_MIN_CUTOFF) -> dict:
    """``θ(h) = θ_∞ − κ / log10 δ_M(h)`` fitted to :class:`HeightScaling` ``points``."""
    use = [q for q in points if math.isfinite(q.theta) and math.isfinite(q.theta_err)
           and q.log10_cutoff >= min_cutoff and not q.range_exceeded]
    nan = {"theta_inf": math.nan, "theta_inf_err": math.nan, "theta_inf_kappa": math.nan,
           "theta_inf_chi2_dof": math.nan, "theta_inf_heights": tuple(q.height for q in use)}
    if len(use) < 3:
        return nan
    sig = [math.hypot(q.theta_err, q.theta_window_syst if math.isfinite(q.theta_window_syst)
                      else 0.0) for q in use]
    fit = weighted_linear_fit([1.0 / q.log10_cutoff for q in use], [q.theta for q in use], sig)
    return {**nan, "theta_inf": fit.intercept, "theta_inf_err": fit.intercept_err,
            "theta_inf_kappa": -fit.slope, "theta_inf_chi2_dof": fit.chi2_dof}


def _rho_prefactor(heights, edges, pos, cone, windows, n_boot, boot_seed) -> tuple:
    """ρ of the amplitude of ``P_h = A_h δy^-θ_h`` (θ_h refitted on every resample)."""
    dec = [_decade_counts(np.asarray(e, dtype=float), p) for e, p in zip(edges, pos)]
    decades = [d[0] for d in dec]
    use = [all(math.isfinite(w) for w in win) for win in windows]

    def stat(*ps):
        m = len(ps[0])
        thetas = [histogram_power_law(np.asarray(e, dtype=float), p.sum(axis=0), win,
                                      total=int(c) * m)[0] if u else math.nan
                  for e, p, win, c, u in zip(edges, ps, windows, cone, use)]
        counts = [_decade_counts(np.asarray(e, dtype=float), p.sum(axis=0))[1]
                  for e, p in zip(edges, ps)]
        wins = [w if u else (math.nan, math.nan) for w, u in zip(windows, use)]
        return rho_fixed_delta(heights, decades, counts, cone * m, wins,
                               [t if u else 0.0 for t, u in zip(thetas, use)])[0]

    value = stat(*pos)
    if not math.isfinite(value):
        return math.nan, math.nan
    return value, float(bootstrap(stat, *pos, n_boot=n_boot, seed=boot_seed).err)


def _rho(heights, edges, pos, cone, lcs, windows, fit_window, window_shifts, n_boot, boot_seed):
    dec = [_decade_counts(np.asarray(e, dtype=float), p) for e, p in zip(edges, pos)]
    decades = [d[0] for d in dec]
    per_sample = [d[1] for d in dec]            # (samples, m_k)
    n = per_sample[0].shape[0] if per_sample else 0

    def fit(samples_counts, wins, m):
        return rho_fixed_delta(heights, decades, [c.sum(axis=0) for c in samples_counts],
                               cone * m, wins)

    rho, nd, used = fit(per_sample, windows, n)
    if not math.isfinite(rho):
        return (math.nan, math.nan, math.nan, (), 0,
                "no decade of δy lies inside the power-law windows of two heights (heights "
                "too far apart, or cutoffs below 3 decades)")

    def stat(*cs):
        return fit(list(cs), windows, len(cs[0]))[0]

    boot = bootstrap(stat, *per_sample, n_boot=n_boot, seed=boot_seed)
    if fit_window is None:
        alt = [fit(per_sample, [_windows(lc, f) for lc in lcs], n)[0] for f in window_shifts]
        alt = [a for a in alt if math.isfinite(a)]
        syst = float(np.max(np.abs(np.array(alt) - rho))) if alt else math.nan
    else:
        syst = math.nan
    return rho, float(boot.err), syst, used, nd, ""


def theta_study(heights, width: int | None = None, samples: int = 100, seed: int = 0, *,
                p_sym: float = 0.5, options=None, resume_dir=None, n_boot: int = N_BOOT,
                window_fraction=WINDOW_FRACTION) -> ThetaStudy:
    """Run and analyse a θ(h) study: ``samples`` realisations of a ``width × (max h + 2)``
    isostatic network, histograms at every height of ``heights`` streamed (no field stored).

    Parameters
    ----------
    heights : sequence of int
        ``h >= 1`` rows above the perturbed site.
    width : int, optional
        Default ``max(heights) + 2``: the cone at height h spans h + 1 sites, so it never
        wraps the periodic width.
    samples, seed : int
        Realisations and master seed (:func:`isostat.ensemble.engine.run_ensemble`).
    options, resume_dir
        Passed to :func:`isostat.ensemble.engine.run_ensemble`.

    Examples
    --------
    >>> s = theta_study([20, 40], samples=4, seed=1, n_boot=20)
    >>> [round(r.zero_weight, 3) >= 0 for r in s.heights]
    [True, True]
    """
    samples = check_int("samples", samples, minimum=1)
    hs = sorted({int(h) for h in heights})
    H = hs[-1] + 2 if hs else 3
    W = hs[-1] + 2 if width is None else width
    task = ThetaStudyTask(W, H, tuple(hs), p_sym=p_sym)
    res = run_ensemble(task, samples, seed, options=options, resume_dir=resume_dir)
    out = analyse_task_data(task, res.data, n_boot=n_boot, window_fraction=window_fraction)
    return ThetaStudy(**{**out.__dict__, "width": W, "height": H, "seed": int(seed)})


def analyse_task_data(task: ThetaStudyTask, data: dict, **kw) -> ThetaStudy:
    """:func:`analyse_theta_study` of a :class:`ThetaStudyTask` ensemble's merged data."""
    b = task.bins
    k = len(task.heights)
    return analyse_theta_study(task.heights, [b.edges(i) for i in range(k)],
                               b.split(np.asarray(data["positive"])),
                               b.split(np.asarray(data["negative"])), data["zero"],
                               np.asarray(data["cone_sites"]).reshape(-1, k)[0],
                               data["log10_cutoff"], **kw)
