"""Observables of the 3D pile and their disorder averages (model §9 with §5's definitions).

* :class:`SusceptibilityTask3D` — ``log10 D_z`` (``D_z = Σ δz²`` over free sites), ``log10 D``,
  the per-layer profile ``log10 Σ_layer δz²``, the zero-force share and the oblique share of
  one streamed realisation (``O_v = 0``).
* :func:`susceptibility_profile`, :func:`growth_rate` — ``log10 <Σ_layer δz²>`` against the
  layer, and its growth rate per layer with a bootstrap error over realisations.
* :class:`DistributionTask3D`, :func:`histogram_field` — ``P_h(δz)`` over the influence cone
  (the square pyramid of :meth:`~isostat.lattice3d.geometry.Lattice3D.cone_mask`), with the
  exact weight at ``δz = 0``; analysed by :func:`isostat.lattice.analyse_distribution`, which
  only reads histograms.
* :func:`force_distribution`, :func:`zero_force_share` — ``P(f / <f>)`` at chosen depths and
  the share of support bonds that carry exactly zero force.

Notation (model -> code): ``D_z -> Dz``, ``δ_M(h) -> log10_cutoff``, ``O_v -> ov``.

2D ⊂ 3D: the diagonal plane ``x = y`` of the lattice holds the triangular lattice of model §1
(``D``, ``Q(-,-)`` as ``LL``, ``Q(+,+)`` as ``LR``).  For an in-plane force, the 3D rule's
in-plane outcomes (the oblique triple of that plane, either side; the vertical wedges)
reproduce the 2D rule's choice and forces exactly with zero force on the out-of-plane bond
(``tests/lattice3d/test_network.py``).  What does *not* reduce: the oblique triple of the
other plane leaves the plane, so no 3D pile stays planar and ``D_z`` is not ``D_y``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from isostat._validate import ResourceEstimate, check_int
from isostat.lattice.exact import histogram_edges
from isostat.lattice3d.exact import stream_plan, stream_realisation
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS, SUPPORTS, Lattice3D
from isostat.lattice3d.network import Pile
from isostat.stats import bootstrap
from isostat.stats import growth_rate as _fit_growth

__all__ = ["SusceptibilityTask3D", "DistributionTask3D", "estimated_resources",
           "susceptibility_profile", "growth_rate", "GrowthRate", "force_distribution",
           "ForceDistribution3D", "zero_force_share", "histogram_field"]

#: Seconds per site of one streamed realisation (generation + propagation), single
#: thread: 1/30 M sites/s, the engine's floor target (measured faster; see
#: benchmarks/bench_3d.py), so estimates err long.
SECONDS_PER_SITE = 1.0 / 30e6


def estimated_resources(width: int, height: int, samples: int = 1) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (s, one core) of ``samples`` streamed 3D realisations.

    >>> estimated_resources(1000, 1000).bytes > 5e8
    True
    """
    W, H, n = max(int(width), 1), max(int(height), 3), max(int(samples), 1)
    return ResourceEstimate(stream_plan(W, H).nbytes + 8.0 * H * n,
                            SECONDS_PER_SITE * float(W) ** 2 * H * n)


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class SusceptibilityTask3D:
    """``D_z`` of the default perturbation (site ``(W//2, W//2, 1)`` shifted by ``(0, 0, 1)``),
    per sample, ``O_v = 0`` (exact streaming engine).

    Per-sample fields: ``log10_Dz``, ``log10_D``, ``layer_log10_Dz`` (H,) (``log10 Σ δz²`` of
    each layer), ``zero_force_share``, ``oblique_fraction``, ``residual`` (the relative
    mismatch of the boundary reaction and the total weight), ``trusted``.
    """

    width: int
    height: int
    p_sym: float = 0.5
    name: str = field(default="susceptibility3d", init=False)

    per_sample = ("log10_Dz", "log10_D", "layer_log10_Dz", "zero_force_share",
                  "oblique_fraction", "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        Lattice3D(self.width, self.height)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "p_sym": self.p_sym, "dim": 3}

    def estimated_sample_seconds(self) -> float:
        return SECONDS_PER_SITE * float(self.width) ** 2 * self.height + 1e-4

    def sample(self, seed) -> dict:
        s = stream_realisation(self.width, self.height, p_sym=self.p_sym, seed=seed)
        return {"log10_Dz": s.log10_Dz, "log10_D": s.log10_D,
                "layer_log10_Dz": s.layer_log10_sum_dz2, "zero_force_share": s.zero_force_share,
                "oblique_fraction": s.oblique_fraction,
                "residual": abs(s.boundary_reaction - s.total_weight) / s.total_weight,
                "trusted": True, "solver": "exact"}


@dataclass(frozen=True)
class DistributionTask3D:
    """Histograms of ``δz`` over the influence cone at heights ``h`` (layer ``1 + h``).

    Summed: ``zero``, ``positive``, ``negative``, ``cone_sites``; per sample:
    ``log10_cutoff`` (``log10 max |δz|`` of each chosen layer), ``log10_Dz``,
    ``zero_fraction`` and ``zero_force_share``.
    """

    width: int
    height: int
    heights: tuple
    p_sym: float = 0.5
    hist_log10_min: float = -20.0
    hist_log10_max: float | None = None
    bins_per_decade: int = 4
    name: str = field(default="distribution3d", init=False)

    summed = ("zero", "positive", "negative", "cone_sites")
    per_sample = ("log10_cutoff", "log10_Dz", "zero_fraction", "zero_force_share", "trusted")

    def __post_init__(self) -> None:
        Lattice3D(self.width, self.height)
        for h in self.heights:
            check_int("heights", h, minimum=1, maximum=self.height - 2)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "heights": list(self.heights),
                "p_sym": self.p_sym, "hist_log10_min": self.hist_log10_min,
                "hist_log10_max": self.hist_log10_max, "bins_per_decade": self.bins_per_decade,
                "dim": 3}

    def edges(self) -> np.ndarray:
        top = (self.hist_log10_max if self.hist_log10_max is not None
               else max(40.0, 0.06 * self.height))
        return histogram_edges(self.hist_log10_min, top, self.bins_per_decade)

    def estimated_sample_seconds(self) -> float:
        return SECONDS_PER_SITE * float(self.width) ** 2 * self.height + 1e-4

    def sample(self, seed) -> dict:
        s = stream_realisation(self.width, self.height, p_sym=self.p_sym, seed=seed,
                               hist_heights=self.heights, hist_log10_min=self.hist_log10_min,
                               hist_log10_max=self.hist_log10_max,
                               bins_per_decade=self.bins_per_decade)
        hist = s.histograms
        return {"zero": hist.zero, "positive": hist.positive, "negative": hist.negative,
                "cone_sites": hist.cone_sites, "log10_cutoff": s.layer_log10_max_dz[hist.rows],
                "log10_Dz": s.log10_Dz, "zero_fraction": hist.zero / hist.cone_sites,
                "zero_force_share": s.zero_force_share, "trusted": True}


# --------------------------------------------------------------------------- D_z profiles


def _log10_mean(log10_values: np.ndarray, axis: int = 0) -> np.ndarray:
    """``log10 <10**v>`` along ``axis`` without overflow (``-inf`` entries are zeros)."""
    lv = np.asarray(log10_values, dtype=float)
    m = np.max(np.where(np.isfinite(lv), lv, -np.inf), axis=axis, keepdims=True)
    safe_m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(np.isfinite(lv), 10.0 ** (lv - safe_m), 0.0)
        out = np.squeeze(safe_m, axis=axis) + np.log10(rel.mean(axis=axis))
    return np.where(np.isfinite(np.squeeze(m, axis=axis)), out, -np.inf)


def susceptibility_profile(layer_log10_Dz) -> np.ndarray:
    """``log10 <Σ_layer δz²>`` of each layer over realisations, from the per-sample
    profiles (samples, H) of :class:`SusceptibilityTask3D` (``-inf`` where none moved).

    One streamed pile of height ``H`` gives the whole profile in one pass.  Note that the
    bottom ``H'`` layers of a pile of height ``H`` are not a pile of height ``H'`` (the
    configurations depend on the load above), so this is the growth *along* one pile;
    ``D_z(H)`` of separate piles is :class:`SusceptibilityTask3D` at each ``H``.
    """
    return _log10_mean(np.atleast_2d(layer_log10_Dz), axis=0)


@dataclass(frozen=True)
class GrowthRate:
    """Slope of ``log10 <Σ_layer δz²>`` against the layer over ``[first, last]``.

    ``slope`` (decades per layer), ``slope_err`` (bootstrap over realisations, the
    independent unit), ``fit_err`` (the least-squares error of the mean profile, which
    ignores the layers' correlation), ``layers`` (first, last), ``realisations``.
    """

    slope: float
    slope_err: float
    fit_err: float
    layers: tuple
    realisations: int


def growth_rate(layer_log10_Dz, first: int, last: int | None = None, *, n_boot: int = 400,
                seed: int = 0) -> GrowthRate:
    """Growth rate per layer of ``log10 <Σ_layer δz²>`` with a bootstrap error.

    Parameters
    ----------
    layer_log10_Dz : array_like, shape (samples, H)
    first, last : int
        Layers fitted (inclusive; default last: ``H - 1``).
    n_boot, seed : int
        Bootstrap replicates and their seed.
    """
    prof = np.atleast_2d(np.asarray(layer_log10_Dz, dtype=float))
    H = prof.shape[1]
    last = H - 1 if last is None else last
    first = check_int("first", first, minimum=N_BOUNDARY_LAYERS, maximum=H - 2)
    last = check_int("last", last, minimum=first + 1, maximum=H - 1)
    layers = np.arange(first, last + 1)

    def slope(p):
        return _fit_growth(layers, susceptibility_profile(p)[first:last + 1]).slope

    fit = _fit_growth(layers, susceptibility_profile(prof)[first:last + 1])
    bs = bootstrap(slope, prof, n_boot=n_boot, seed=seed)
    return GrowthRate(fit.slope, float(bs.err), fit.slope_err, (first, last), prof.shape[0])


# --------------------------------------------------------------------------- P_h(δz)


def histogram_field(dz: np.ndarray, i0: int, j0: int, heights, edges: np.ndarray):
    """``(zero, positive, negative)`` counts of ``δz`` over the cone of a full (H, W, W)
    field at heights ``h`` (layer ``1 + h``), in the streaming kernel's bins (column 0 the
    underflow, the last the overflow); ``δz == 0`` exactly (the exact engine's fields)."""
    H, W = dz.shape[0], dz.shape[1]
    cone = Lattice3D(W, H).cone_mask(i0, j0)
    nb = len(edges) + 1
    k = len(heights)
    zero = np.zeros(k, np.int64)
    pos = np.zeros((k, nb), np.int64)
    neg = np.zeros((k, nb), np.int64)
    inv = 1.0 / (edges[1] - edges[0])
    for n, h in enumerate(heights):
        v = dz[1 + h][cone[1 + h]]
        zero[n] = int((v == 0).sum())
        for out, sel in ((pos, v > 0), (neg, v < 0)):
            b = np.floor((np.log10(np.abs(v[sel])) - edges[0]) * inv).astype(np.int64) + 1
            out[n] = np.bincount(np.clip(b, 0, nb - 1), minlength=nb)
    return zero, pos, neg


# --------------------------------------------------------------------------- forces


def zero_force_share(pile: Pile) -> float:
    """Share of the support bonds of free sites that carry exactly zero force (redundant
    bonds, zero by construction, are not counted)."""
    free = pile.config[N_BOUNDARY_LAYERS:]
    sup = SUPPORTS[free]
    return float(((pile.forces[N_BOUNDARY_LAYERS:] == 0.0) & sup).sum() / sup.sum())


@dataclass(frozen=True)
class ForceDistribution3D:
    """``P(q)``, ``q = f / <f>`` over the support bonds of the layers at ``depths`` below
    the top (``<f>`` the mean of each layer), pooled: ``edges`` (bins + 1,), ``density``
    (bins,), ``zero_share`` (share with ``f == 0``), ``bonds`` pooled, ``mean_force`` per
    depth (units of ``w``)."""

    depths: tuple
    edges: np.ndarray
    density: np.ndarray
    zero_share: float
    bonds: int
    mean_force: np.ndarray


def force_distribution(piles, depths, *, bins: int = 60, q_max: float = 6.0
                       ) -> ForceDistribution3D:
    """Pooled ``P(f / <f>)`` of the support forces of ``piles`` at ``depths`` (layers below
    the top, ``0 <= d <= H - 3``), each layer's forces in units of that layer's mean over
    the pooled piles (the mean grows with depth: the supports carry the weight above)."""
    piles = list(piles)
    if not piles:
        raise ValueError("piles must hold at least one Pile")
    H = piles[0].height
    depths = tuple(check_int("depths", d, minimum=0, maximum=H - 1 - N_BOUNDARY_LAYERS)
                   for d in depths)
    if not depths:
        raise ValueError("depths must name at least one depth")
    bins = check_int("bins", bins, minimum=1)
    edges = np.linspace(0.0, q_max, bins + 1)
    counts = np.zeros(bins, np.int64)
    n = zeros = 0
    means = []
    for d in depths:
        r = H - 1 - d
        f = np.concatenate([p.forces[r][SUPPORTS[p.config[r]]] for p in piles])
        mean = f.mean()
        means.append(mean)
        q = f / mean
        counts += np.histogram(q, bins=edges)[0]
        n += f.size
        zeros += int((f == 0).sum())
    density = counts / (n * np.diff(edges))
    return ForceDistribution3D(depths, edges, density, zeros / n, n, np.array(means))

