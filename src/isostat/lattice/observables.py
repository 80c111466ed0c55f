"""The paper's observables and their disorder averages (model §5).

* :func:`susceptibility_sample` — ``D_y`` and ``D`` of one realisation
  (exact streaming engine at ``O_v = 0``, elastic solver otherwise).
* :func:`analyse_distribution`, :func:`histogram_field` — ``P_h(δy)`` at chosen
  heights: the power law, its cutoff and the weight at ``δy = 0``.
* :class:`SusceptibilityTask`, :class:`DistributionTask` — the two as ensemble
  tasks (:func:`isostat.ensemble.engine.run_ensemble`).
* Their estimators live in :mod:`isostat.stats` (e.g. :func:`isostat.stats.summarize_log_values`:
  mean, median and standard error of ``D_y``, which spans hundreds of decades, in log space).

Notation (paper -> code): ``D_y -> Dy`` / ``susceptibility_y``, ``D -> D``,
``O_v -> ov``, ``δ_M(h) -> cutoff``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isostat import _progress
from isostat._validate import ResourceEstimate
from isostat.elastic.solvers import Solver, check_solver, plan
from isostat.lattice.exact import histogram_edges, stream_plan, stream_realisation, stream_threads
from isostat.lattice.geometry import Lattice
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import BoundaryShift
from isostat.stats import histogram_power_law, log_bin_density, mean_sem

__all__ = ["SampleSusceptibility", "susceptibility_sample", "HeightDistribution",
           "analyse_distribution", "histogram_field", "SusceptibilityTask", "DistributionTask",
           "estimated_resources"]

#: Streaming (O_v = 0, susceptibility and distribution): the rings of rows in flight
#: (forces, weights, configurations, response: ~24 doubles per column), per sample; the
#: packed configurations and row checkpoints come on top (:func:`isostat.lattice.exact.stream_plan`).
STREAM_BYTES_PER_COLUMN = 24 * 8
#: Full network (O_v > 0): 184 B per site (measured by ``isostat network``), the elastic
#: system (2 dofs per site, ~18 nonzeros each, 12 B) and its factor (~4 n log2 n entries).
FULL_BYTES_PER_SITE = 184 + 2 * 18 * 12
#: CPU seconds per site and sample, O_v = 0 (the streaming engine, generation and propagation;
#: distribution adds its histograms), measured with ``/usr/bin/time`` through the CLI
#: (start-up included): distribution 10^4 x 10^4 x 2 samples with 3 heights 1.4e-8
#: (2.85 CPU s, ~0.8 s of it start-up), 30002^2 x 1 6.9e-9, 10^5 x 10^5 x 1 1.09e-8
#: (108.8 CPU s, quiet); susceptibility 2000 x 2000 x 4 samples 3e-8 (start-up dominated).
#: The previous 8e-8 for distribution (10^4 x 10^4 x 10 on two loaded workers, older
#: engine) made 10^6 x 10^6 read 22 h; it runs in about 2 h.
SUSCEPTIBILITY_SECONDS_PER_SITE = 3e-8
DISTRIBUTION_SECONDS_PER_SITE = 1.2e-8
#: A realisation large enough for the streaming engine's two threads
#: (:func:`isostat.lattice.exact.stream_threads`) finishes in its CPU time divided by this
#: (10^5 x 10^5: 108.8 CPU s in 66.1 s wall on two quiet cores).
TWO_THREAD_SPEEDUP = 1.6
#: O_v > 0: one sparse solve per sample, ~n log2 n; measured susceptibility 64 x 64 x 4 at
#: O_v = 0.1: 0.29 s -> 1.5e-6 s per site and log2(sites).
FULL_SECONDS_PER_SITE_LOG2 = 1.5e-6


#: A realisation estimated to take longer than this (seconds, one core) shows the progress
#: of its own rows, under the ensemble's samples, when the command line routes progress
#: somewhere (a pool's workers stay silent: :func:`isostat._progress.configured` is false there).
ROW_PROGRESS_MIN_S = 10.0


def row_progress(width: int, height: int) -> bool:
    """Whether one streamed ``width`` x ``height`` realisation shows its rows' progress."""
    return (_progress.configured() and _progress.wanted()
            and DISTRIBUTION_SECONDS_PER_SITE * float(width) * float(height) > ROW_PROGRESS_MIN_S)


def estimated_resources(width: int, height: int, samples: int = 1, *, ov: float = 0.0,
                        distribution: bool = False, concurrent: int = 1, n_heights: int = 0,
                        bins_per_decade: int = 4) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds, one core) of ``samples`` samples of
    :class:`SusceptibilityTask` (or :class:`DistributionTask` with ``distribution``) on a
    ``width`` x ``height`` network, before any work.

    ``concurrent``: samples held at once (the workers of a pool; at most ``samples``), each
    with its own streamed layout (:func:`isostat.lattice.exact.stream_plan`) or elastic
    system; ``n_heights`` histogrammed heights of ``bins_per_decade`` (the default range)
    add their counts: two int64 arrays per height in the kernel, the sample's record and
    the running merge.

    >>> estimated_resources(10**5, 10**5, 100).seconds > 3600
    True
    >>> two = estimated_resources(10**5, 10**5, 4, concurrent=2).bytes
    >>> two > 1.9 * estimated_resources(10**5, 10**5, 4).bytes
    True
    """
    W, H, n = max(int(width), 1), max(int(height), 1), max(int(samples), 1)
    held = max(1, min(int(concurrent), n))
    sites = float(W) * float(H)
    if ov == 0.0:
        rate = DISTRIBUTION_SECONDS_PER_SITE if distribution else SUSCEPTIBILITY_SECONDS_PER_SITE
        layout = stream_plan(W, max(H, 3)).nbytes
        nbins = (max(40.0, 0.03 * H) + 20.0) * max(int(bins_per_decade), 1) + 3
        hist = 3 * 16.0 * max(int(n_heights), 0) * nbins
        seconds = rate * sites * n
        if held == 1 and stream_threads(W, max(H, 3)) > 1:
            seconds /= TWO_THREAD_SPEEDUP
        return ResourceEstimate(held * (max(layout, STREAM_BYTES_PER_COLUMN * W) + hist)
                                + 64.0 * n, seconds)
    dofs = 2.0 * sites
    factor = 12.0 * 4.0 * dofs * math.log2(max(dofs, 2.0))
    return ResourceEstimate(held * (FULL_BYTES_PER_SITE * sites + factor),
                            FULL_SECONDS_PER_SITE_LOG2 * sites * math.log2(max(sites, 2.0)) * n)

LN10 = math.log(10.0)


@dataclass(frozen=True)
class SampleSusceptibility:
    """``log10 D_y`` and ``log10 D`` of one realisation (``-inf`` when nothing moved)."""

    log10_Dy: float
    log10_D: float
    solver: str = "exact"
    residual: float = 0.0
    trusted: bool = True


def susceptibility_sample(width: int, height: int, *, ov: float = 0.0, p_sym: float = 0.5,
                          seed=0, i0: int | None = None, solver: Solver = "auto",
                          refine: bool = False) -> SampleSusceptibility:
    """Susceptibility of one realisation to the default boundary shift (model §4–5).

    Parameters
    ----------
    width, height : int
    ov, p_sym : float
    seed : int, SeedSequence or Generator
    i0 : int, optional
        Perturbed boundary column (default ``W // 2``).
    solver : {"auto", "exact", "rational", "direct", "pcg", "cg", "dense"}
        :data:`isostat.elastic.solvers.SOLVERS`, decided by :func:`isostat.elastic.solvers.plan`:
        ``"auto"`` / ``"exact"`` use the exact streaming engine at ``ov == 0``; an
        elastic method (or ``"auto"`` at ``ov > 0``) the elastic solver of
        :mod:`isostat.elastic`; ``"rational"`` the exact rational engine.
    refine : bool
        Elastic solves by :func:`isostat.lattice.accurate.accurate_response` (exact
        stiffness, double-double refinement; see :func:`lattice_response`).
    """
    pert = BoundaryShift(width // 2 if i0 is None else i0)
    how = plan(solver, isostatic=ov == 0.0)
    if how.engine == "exact":
        s = stream_realisation(width, height, p_sym=p_sym, seed=seed, perturbation=pert,
                               reaction=False,     # D_y only: no force-balance pass
                               progress=row_progress(width, height))
        return SampleSusceptibility(s.log10_Dy, s.log10_D)
    # the elastic route (scipy, ~0.2 s to import) only when an elastic or rational solve runs:
    # the O_v = 0 ensembles' workers never pay for it
    from isostat.lattice.solve import lattice_response

    # the network passed without a name kept here: lattice_response frees it before the solve
    resp = lattice_response(generate_network(width, height, ov=ov, p_sym=p_sym, seed=seed),
                            pert, solver=solver, refine=refine)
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
    ``negative`` (k, nbins + 2) and ``log10_cutoff`` (k,) = ``log10 max |δy|`` per row.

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


# ---------------------------------------------------------------------------
# Ensemble tasks (isostat.ensemble.engine.run_ensemble): what one sample computes.


@dataclass(frozen=True)
class SusceptibilityTask:
    """``D_y``, ``D`` of the default boundary shift, per sample (model §5).

    Per-sample fields: ``log10_Dy``, ``log10_D``, ``residual``, ``trusted``.  With
    ``refine`` the elastic solves are accurate ones (:func:`lattice_response`).
    """

    width: int
    height: int
    ov: float = 0.0
    p_sym: float = 0.5
    solver: str = "auto"
    refine: bool = False
    name: str = field(default="susceptibility", init=False)

    per_sample = ("log10_Dy", "log10_D", "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        check_solver(self.solver)

    def params(self) -> dict:
        p = {"width": self.width, "height": self.height, "ov": self.ov, "p_sym": self.p_sym,
             "solver": self.solver}
        if self.refine:               # only then: older manifests stay valid
            p["refine"] = True
        return p

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (decides pool versus in-process)."""
        return _estimated_lattice_seconds(self.width, self.height, self.ov, self.solver)

    def sample(self, seed) -> dict:
        s = susceptibility_sample(self.width, self.height, ov=self.ov, p_sym=self.p_sym,
                                  seed=seed, solver=self.solver, refine=self.refine)
        return {"log10_Dy": s.log10_Dy, "log10_D": s.log10_D, "residual": s.residual,
                "trusted": s.trusted, "solver": s.solver}


@dataclass(frozen=True)
class DistributionTask:
    """Histograms of ``δy`` over the influence cone at chosen heights (``P_h(δy)``).

    Summed fields: integer ``zero``, ``positive``, ``negative``, ``cone_sites``
    counts; per-sample fields: ``log10_cutoff`` (``log10 max |δy|`` of each
    chosen row, the sample's ``δ_M(h)``), ``log10_Dy`` and ``zero_fraction``
    (fraction of the row's cone sites with ``δy == 0``, per sample and height).
    With ``sample_histograms=True`` each sample's own counts are kept as well
    (``sample_positive``, ``sample_negative``, ``sample_cone_sites``), for errors
    bootstrapped over realisations.
    """

    width: int
    height: int
    heights: tuple
    p_sym: float = 0.5
    hist_log10_min: float = -20.0
    hist_log10_max: float | None = None
    bins_per_decade: int = 4
    ov: float = 0.0
    solver: str = "auto"
    sample_histograms: bool = False
    name: str = field(default="distribution", init=False)

    def __post_init__(self) -> None:
        check_solver(self.solver)

    summed = ("zero", "positive", "negative", "cone_sites")

    @property
    def per_sample(self) -> tuple:
        """Per-sample fields; with ``sample_histograms`` also each sample's own
        ``sample_positive`` / ``sample_negative`` counts (heights, nbins + 2) and
        ``sample_cone_sites`` (heights,), so that errors can be bootstrapped over
        realisations (the sites of one realisation are correlated)."""
        base = ("log10_cutoff", "log10_Dy", "zero_fraction", "trusted")
        if self.sample_histograms:
            base += ("sample_positive", "sample_negative", "sample_cone_sites")
        return base

    def params(self) -> dict:
        p = {"width": self.width, "height": self.height, "heights": list(self.heights),
             "p_sym": self.p_sym, "hist_log10_min": self.hist_log10_min,
             "hist_log10_max": self.hist_log10_max, "bins_per_decade": self.bins_per_decade,
             "ov": self.ov, "solver": self.solver}
        if self.sample_histograms:    # only then: older manifests stay valid
            p["sample_histograms"] = True
        return p

    def _with_sample_histograms(self, row: dict) -> dict:
        if self.sample_histograms:
            row["sample_positive"] = np.asarray(row["positive"], dtype=np.int32)
            row["sample_negative"] = np.asarray(row["negative"], dtype=np.int32)
            row["sample_cone_sites"] = np.asarray(row["cone_sites"], dtype=np.int64)
        return row

    def edges(self) -> np.ndarray:
        top = self.hist_log10_max if self.hist_log10_max is not None else max(40.0, 0.03 * self.height)
        return histogram_edges(self.hist_log10_min, top, self.bins_per_decade)

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (decides pool versus in-process)."""
        return _estimated_lattice_seconds(self.width, self.height, self.ov, self.solver)

    def sample(self, seed) -> dict:
        if plan(self.solver, isostatic=self.ov == 0.0).engine != "exact":
            return self._sample_elastic(seed)
        s = stream_realisation(self.width, self.height, p_sym=self.p_sym, seed=seed,
                               hist_heights=self.heights, hist_log10_min=self.hist_log10_min,
                               hist_log10_max=self.hist_log10_max,
                               bins_per_decade=self.bins_per_decade, reaction=False,
                               progress=row_progress(self.width, self.height))
        hist = s.histograms
        return self._with_sample_histograms(
            {"zero": hist.zero, "positive": hist.positive, "negative": hist.negative,
             "cone_sites": hist.cone_sites, "log10_cutoff": s.row_log10_max_dy[hist.rows],
             "log10_Dy": s.log10_Dy, "zero_fraction": hist.zero / hist.cone_sites,
             "trusted": True})

    def _sample_elastic(self, seed) -> dict:
        """O_v > 0: full field from the elastic solver, histogrammed like the stream kernel."""
        # scipy (the elastic solver) is imported only when an elastic solve runs (start-up)
        from isostat.lattice.solve import lattice_response

        net = generate_network(self.width, self.height, ov=self.ov, p_sym=self.p_sym, seed=seed)
        resp = lattice_response(net, solver=self.solver)
        h = histogram_field(resp.dy, self.width // 2, 1, self.heights, self.edges())
        dy2 = float(np.sum(resp.dy[2:] ** 2))
        return self._with_sample_histograms(
            {**h, "log10_Dy": math.log10(dy2) if dy2 > 0 else -math.inf,
             "zero_fraction": h["zero"] / h["cone_sites"], "trusted": bool(resp.trusted),
             "solver": resp.method})


def _estimated_lattice_seconds(width: int, height: int, ov: float, solver: str) -> float:
    """Seconds per realisation of a W x H lattice network on one core (order of magnitude).

    Exact streaming engine: about 5e7 sites/s (generation + propagation);
    sparse elastic solve: about 1e-5 s per site, growing like N**0.3 (direct
    factorisation fill-in).  Only used to choose in-process versus a pool, so a
    factor of two either way changes nothing that matters.
    """
    sites = float(width) * float(height)
    # The same decision as the sample's own (solvers.plan), so the estimate follows the route.
    if ov == 0 and plan(solver, isostatic=True).engine == "exact":
        return 2e-8 * sites + 1e-4
    return 1e-5 * sites * (max(sites, 1e4) / 1e4) ** 0.3 + 1e-3
