"""Response functions and stress statistics of isostatic networks (paper §4.1, model §5).

* :func:`response_identity` — the virtual-work identity
  ``f_b = Σ_i w_i δy_i^(b)`` (paper eq. "sum"): the displacement field of a
  unit stretch of bond ``b`` is the response function of the stress on ``b``
  to a load on site ``i``.  Checked bond by bond.
* :func:`mean_response_scaling` — ``<δy^(b)>`` over the influence cone of a
  bond near the bottom of a ``W × H`` network versus ``H`` (paper eq.
  "deltav": ``~ 1/H``), per layer and overall, with the second moment
  ``<δy²>`` that grows exponentially with the height above the bond.
* :func:`force_distribution` — ``P(f / <f>)`` of the bond forces at a given
  depth, pooled over samples, with fits of its tail.

Exactness: with unit weights the forces (in ``G = F_x / sqrt 3``, ``F_y``) and
the displacements (``X = sqrt 3 δx``, ``Y = δy``) are dyadic rationals, so for
moderate sizes both sides of the identity are *exact* float64 numbers and agree
to the last bit; with random weights they agree to rounding.

Ensembles: (b) and (c) are :class:`ResponseScalingTask` and
:class:`ForceDistributionTask` run by :func:`isostat.ensemble.engine.run_ensemble`
(pool, Dask, resume and progress through the engine keywords of
:func:`mean_response_scaling` / :func:`force_distribution`), then summarised by
:func:`summarise_response_scaling` / :func:`summarise_force_distribution`.

Seeds: sample ``k`` of an ensemble with master seed ``seed`` uses
``numpy.random.SeedSequence(seed, spawn_key=(k,))``
(:func:`isostat._random.sample_seed`), so any sample can be recomputed alone.

References
----------
C. F. Moukarzel (1998), §4.1 "Isostaticity implies instability", eqs.
"response", "sum", "deltav"; introduction (exponential tails of stress
distributions); model §5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from isostat._validate import check_int, check_real
from isostat.ensemble.engine import EnsembleJob, EnsembleOptions, run_ensemble, run_ensembles
from isostat.lattice.exact import displacements
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.network import SUPPORTS, ContactNetwork, generate_network
from isostat.lattice.perturbation import BondStretch
from isostat.stats import PowerLawFit, linear_slope, power_law_fit

__all__ = [
    "ResponseIdentity", "MeanResponseScaling", "ForceDistribution", "TailFit",
    "ResponseScalingTask", "ForceDistributionTask", "summarise_response_scaling",
    "summarise_force_distribution",
    "response_identity", "cone_mean_response", "mean_response_scaling", "force_distribution",
    "fit_tail",
]


# --------------------------------------------------------------------------- (a) identity


@dataclass(frozen=True)
class ResponseIdentity:
    """``f_b`` versus ``Σ_i w_i δy_i^(b) / eps`` for every bond of one network.

    Attributes
    ----------
    upper, kind : ndarray, shape (m,)
        Bonds in ``network.bond_arrays()`` order (upper site index, kind).
    force : ndarray, shape (m,)
        Compressive bond force ``f_b`` from the top-down stress solve (units of w).
    virtual_work : ndarray, shape (m,)
        ``Σ_i w_i δy_i^(b) / eps`` from the bottom-up displacement solve.
    scale : ndarray, shape (m,)
        ``Σ_i w_i |δy_i^(b)| / |eps|``: the size of the terms summed (sets the rounding).
    max_abs_deviation : float
        ``max_b |f_b - Σ w δy|``.
    max_rel_deviation : float
        ``max_b |f_b - Σ w δy| / scale_b``; a few ulps when the identity holds.
    exact_matches : int
        Bonds where the two sides are bit-for-bit equal.
    """

    upper: np.ndarray
    kind: np.ndarray
    force: np.ndarray
    virtual_work: np.ndarray
    scale: np.ndarray
    max_abs_deviation: float
    max_rel_deviation: float
    exact_matches: int

    @property
    def n_bonds(self) -> int:
        return len(self.force)


def response_identity(network: ContactNetwork, *, eps: float = 1.0,
                      method: str = "numba") -> ResponseIdentity:
    """Check ``f_b = Σ_i w_i δy_i^(b)`` (paper eq. "sum") on every bond of an isostatic network.

    Parameters
    ----------
    network : ContactNetwork
        Isostatic (``O_v = 0``); any weights.
    eps : float
        Stretch used for each bond (non-zero; the identity is per unit stretch).
    method : {"numba", "numpy", "rational"}
        Displacement engine (:func:`isostat.lattice.exact.displacements`).

    Returns
    -------
    ResponseIdentity

    Examples
    --------
    >>> net = generate_network(6, 8, seed=2)
    >>> response_identity(net).max_rel_deviation < 1e-12
    True
    """
    eps = check_real("eps", eps)
    if eps == 0.0:
        raise ValueError("eps must be non-zero")
    if not network.is_isostatic:
        raise ValueError("the identity f_b = sum_i w_i dy_i holds for isostatic networks only; "
                         f"this one has {network.n_overconstrained} overconstrained sites "
                         "(paper eq. 'response' then has extra terms)")
    b = network.bond_arrays()
    W = network.width
    w = network.weights
    vw = np.empty(b.n_bonds)
    scale = np.empty(b.n_bonds)
    for k in range(b.n_bonds):
        r, i = divmod(int(b.upper[k]), W)
        field = displacements(network, BondStretch(i, r, int(b.kind[k]), eps), method=method)
        terms = w * field.dy
        vw[k] = float(terms.sum()) / eps
        scale[k] = float(np.abs(terms).sum()) / abs(eps)
    dev = np.abs(b.force - vw)
    rel = dev / np.maximum(scale, np.finfo(float).tiny)
    return ResponseIdentity(b.upper, b.kind, b.force, vw, scale,
                            float(dev.max(initial=0.0)), float(rel.max(initial=0.0)),
                            int((b.force == vw).sum()))


# --------------------------------------------------------------------------- (b) <δy> vs H


@dataclass(frozen=True)
class ConeResponse:
    """Cone statistics of one bond stretch (one sample).

    Attributes
    ----------
    force : float
        ``f_b`` (units of w).
    weighted_sum : float
        ``Σ_i w_i δy_i`` over the cone (``= f_b`` by the identity).
    cone_sites : int
        Free sites of the influence cone (apex included).
    layer_sum, layer_sum2 : ndarray, shape (H - apex_row,)
        ``Σ δy`` and ``Σ δy²`` over the cone sites of each layer ``h`` above the apex.
    layer_sites : ndarray, shape (H - apex_row,)
    """

    force: float
    weighted_sum: float
    cone_sites: int
    layer_sum: np.ndarray
    layer_sum2: np.ndarray
    layer_sites: np.ndarray

    @property
    def mean(self) -> float:
        """Mean ``δy`` over the cone sites."""
        return float(self.layer_sum.sum() / self.cone_sites)


def cone_mean_response(network: ContactNetwork, i: int, r: int, kind: int) -> ConeResponse:
    """Per-layer and overall cone sums of ``δy^(b)`` for a unit stretch of one bond.

    Parameters
    ----------
    network : ContactNetwork
        Isostatic.
    i, r, kind : int
        The bond (upper site and kind); it must exist.

    Returns
    -------
    ConeResponse
    """
    dy = displacements(network, BondStretch(i, r, kind, 1.0)).dy
    return _cone_statistics(network, dy, network.lattice.cone_mask(i, r), i, r, kind)




@dataclass(frozen=True)
class MeanResponseScaling:
    """``<δy^(b)>`` versus system height (paper eq. "deltav") and the growth of ``<δy²>``.

    For each height ``H`` (width ``W = H`` unless given): ``samples``
    realisations, each with one bond below site ``(W // 2, apex_row)`` (chosen
    at random among its two) stretched by ``eps = 1``.

    Attributes
    ----------
    heights : ndarray, shape (n,)
    widths : ndarray, shape (n,)
    samples : int
    apex_row : int
    mean : ndarray, shape (n,)
        ``<δy>`` over cone sites and samples, per ``H``: ``<Σ_cone δy / N_cone>``.
    mean_se : ndarray, shape (n,)
        Its standard error (samples independent).
    mean_force, mean_cone_sites : ndarray, shape (n,)
        ``<f_b>`` and ``<N_cone>``: the identity gives ``mean = <f_b / (w N_cone)>``
        exactly for unit weights.
    top_layer_mean, top_layer_se : ndarray, shape (n,)
        ``<δy>`` over the cone sites of the top layer.
    layer_mean, layer_se, layer_second_moment : list of ndarray, shape (H - apex_row,)
        Per layer ``h`` above the bond: ``<δy>`` with standard error and
        ``<δy²>`` (over the cone sites of that layer and the samples).
    layer_log10_typical : list of ndarray, shape (H - apex_row,)
        ``<log10 (Σ_layer δy² / n_layer)>`` over the samples in which the layer
        moves: the *typical* second moment (the plain ``<δy²>`` is dominated by
        rare samples, so its log grows faster than linearly at finite sample size).
    fit : PowerLawFit
        ``mean ~ H^exponent`` (the paper: exponent -1).
    top_fit : PowerLawFit or None
        The same for the top-layer means, when all are positive.
    growth_log10_per_layer, growth_log10_se : float
        Slope of ``log10 <δy²>_h`` versus ``h`` (largest ``H``, layers
        ``h >= growth_h_min``), and its standard error from the residuals.
    typical_growth_log10_per_layer, typical_growth_log10_se : float
        The same for ``layer_log10_typical``.
    growth_h_min : int
    records : tuple of dict
        Per height, the per-sample fields of :class:`ResponseScalingTask` (sample order).
    layer_m2_se, layer_log10_typical_se : list of ndarray, shape (H - apex_row,)
        Standard errors over realisations of ``layer_second_moment`` and
        ``layer_log10_typical`` (``nan`` with fewer than two moving samples).
    """

    heights: np.ndarray
    widths: np.ndarray
    samples: int
    apex_row: int
    mean: np.ndarray
    mean_se: np.ndarray
    mean_force: np.ndarray
    mean_cone_sites: np.ndarray
    top_layer_mean: np.ndarray
    top_layer_se: np.ndarray
    layer_mean: list
    layer_se: list
    layer_second_moment: list
    layer_log10_typical: list
    fit: PowerLawFit
    top_fit: PowerLawFit | None
    growth_log10_per_layer: float
    growth_log10_se: float
    typical_growth_log10_per_layer: float
    typical_growth_log10_se: float
    growth_h_min: int
    records: tuple = ()
    layer_m2_se: list = ()
    layer_log10_typical_se: list = ()

    def summary(self) -> dict:
        """JSON-ready scalars and per-H tables."""
        return {
            "heights": self.heights.tolist(), "widths": self.widths.tolist(),
            "samples": self.samples, "apex_row": self.apex_row,
            "mean": self.mean.tolist(), "mean_se": self.mean_se.tolist(),
            "mean_force": self.mean_force.tolist(),
            "mean_cone_sites": self.mean_cone_sites.tolist(),
            "top_layer_mean": self.top_layer_mean.tolist(),
            "top_layer_se": self.top_layer_se.tolist(),
            "exponent": self.fit.exponent, "exponent_se": self.fit.exponent_se,
            "chi2_dof": self.fit.chi2_dof,
            "top_exponent": None if self.top_fit is None else self.top_fit.exponent,
            "top_exponent_se": None if self.top_fit is None else self.top_fit.exponent_se,
            "second_moment_growth_log10_per_layer": self.growth_log10_per_layer,
            "second_moment_growth_se": self.growth_log10_se,
            "typical_second_moment_growth_log10_per_layer": self.typical_growth_log10_per_layer,
            "typical_second_moment_growth_se": self.typical_growth_log10_se,
        }


@dataclass(frozen=True)
class ResponseScalingTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): one stretched bond per sample.

    Sample ``k`` (a ``SeedSequence`` from the ensemble) draws a ``width × height``
    isostatic network, picks one of the bonds below site ``(width // 2, apex_row)``
    at random with the same generator, stretches it by ``eps = 1`` and records the
    cone statistics of :func:`cone_mean_response` together with the sign
    statistics of the displacement field (one solve per realisation).

    Per-sample fields (``L = height - apex_row`` layers)

    * ``mean`` — ``Σ_cone δy / N_cone``; ``force`` — ``f_b``; ``weighted_sum`` —
      ``Σ_cone w δy``; ``cone_sites`` — ``N_cone``;
    * ``layer_mean``, ``layer_m2`` (L,) — ``<δy>`` and ``<δy²>`` over the cone
      sites of each layer; ``layer_log10_m2`` (L,) — ``log10`` of ``layer_m2``
      (``-inf`` where the layer does not move);
    * signs over the cone: ``sum`` (``Σ δy``, boolean-mask order), ``abs``
      (``Σ |δy|``), ``npos``/``nneg``/``nzero`` (counts), ``maxneg`` /
      ``maxpos`` (``max(0, -min δy)``, ``max(0, max δy)``), ``top_npos`` /
      ``top_nneg`` (counts in the top row).

    No summed fields.

    References
    ----------
    Moukarzel (1998), §4.1, eqs. "sum" and "deltav".
    """

    width: int
    height: int
    apex_row: int = N_BOUNDARY_ROWS
    name: str = field(default="response_scaling", init=False)

    per_sample = ("mean", "force", "weighted_sum", "cone_sites", "layer_mean", "layer_m2",
                  "layer_log10_m2", "sum", "abs", "npos", "nneg", "nzero", "maxneg", "maxpos",
                  "top_npos", "top_nneg")
    summed = ()

    def __post_init__(self) -> None:
        check_int("apex_row", self.apex_row, minimum=N_BOUNDARY_ROWS)
        check_int("height", self.height, minimum=self.apex_row + 3)
        check_int("width", self.width, minimum=2)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "apex_row": self.apex_row}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (generation + one bottom-up solve).

        Measured on a 2.x GHz Xeon core: 1.3 ms at 100 x 100, 9.1 ms at 400 x 400.
        """
        return 5.5e-8 * self.width * self.height + 4e-4

    def sample(self, seed) -> dict:
        W, H, r = self.width, self.height, self.apex_row
        i0 = W // 2
        rng = np.random.default_rng(seed)
        net = generate_network(W, H, seed=rng)
        kinds = np.flatnonzero(SUPPORTS[net.config[r, i0]])
        kind = int(kinds[rng.integers(len(kinds))])
        field_ = displacements(net, BondStretch(i0, r, kind, 1.0))
        cone = _cone_mask(net.lattice, i0, r)
        cr = _cone_statistics(net, field_.dy, cone, i0, r, kind)
        moved = cr.layer_sum2 > 0
        with np.errstate(divide="ignore"):
            log_m2 = np.where(moved, np.log10(np.where(moved, cr.layer_sum2, 1.0)
                                              / cr.layer_sites), -np.inf)
        dy = field_.dy[cone]
        top = field_.dy[H - 1][cone[H - 1]]
        return {"mean": cr.mean, "force": cr.force, "weighted_sum": cr.weighted_sum,
                "cone_sites": cr.cone_sites, "layer_mean": cr.layer_sum / cr.layer_sites,
                "layer_m2": cr.layer_sum2 / cr.layer_sites, "layer_log10_m2": log_m2,
                "sum": float(dy.sum()), "abs": float(np.abs(dy).sum()),
                "npos": int((dy > 0).sum()), "nneg": int((dy < 0).sum()),
                "nzero": int((dy == 0).sum()), "maxneg": max(0.0, -float(dy.min())),
                "maxpos": max(0.0, float(dy.max())), "top_npos": int((top > 0).sum()),
                "top_nneg": int((top < 0).sum())}


def _cone_mask(lattice, i: int, r: int) -> np.ndarray:
    """``lattice.cone_mask(i, r)``, cached: it is geometry only, and building it costs as
    much as generating the network (the positions of every site)."""
    key = (lattice.width, lattice.height, i, r)
    cone = _CONES.get(key)
    if cone is None:
        if len(_CONES) >= 16:
            _CONES.clear()
        cone = lattice.cone_mask(i, r)
        cone.setflags(write=False)
        _CONES[key] = cone
    return cone


_CONES: dict = {}


def _cone_statistics(network, dy_field, cone, i, r, kind) -> ConeResponse:
    dy = np.where(cone, dy_field, 0.0)[r:]
    force = float(network.forces[r, i, kind])
    return ConeResponse(force, float((network.weights[r:] * dy).sum()), int(cone.sum()),
                        dy.sum(axis=1), (dy * dy).sum(axis=1), cone[r:].sum(axis=1))


def _sub_dir(resume_dir, key: str):
    """The sub-directory ``key`` of ``resume_dir``, or None without one."""
    return None if resume_dir is None else Path(resume_dir) / key


def mean_response_scaling(heights, samples: int, seed: int = 0, *, widths=None,
                          apex_row: int = N_BOUNDARY_ROWS, growth_h_min: int = 10,
                          options: EnsembleOptions | None = None, resume_dir=None) -> MeanResponseScaling:
    """Measure ``<δy^(b)>_H`` for several heights and fit ``~ H^exponent``.

    One :class:`ResponseScalingTask` ensemble per height, run together by
    :func:`isostat.ensemble.engine.run_ensembles`, then summarised.

    Parameters
    ----------
    heights : sequence of int
        System heights ``H`` (rows in all), each ``>= apex_row + 3``.
    samples : int
        Realisations per height.
    seed : int
        Master seed; sample ``k`` at every height uses ``SeedSequence(seed, spawn_key=(k,))``.
    widths : sequence of int, optional
        Widths (default ``W = H``, the paper's square systems).
    apex_row : int
        Row of the upper site of the stretched bond.
    growth_h_min : int
        First layer used in the fit of the growth of ``<δy²>_h``.
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory: one sub-directory ``H<height>_W<width>`` per height.

    Returns
    -------
    MeanResponseScaling
        ``records`` holds each height's per-sample fields (:class:`ResponseScalingTask`).

    References
    ----------
    Moukarzel (1998), eq. "deltav": ``<δy_i^(b)>_H ~ H^-1`` because
    ``<f_b> = Σ_i W_i <δy_i^(b)>`` and stresses grow linearly with depth.
    """
    heights = np.array([check_int("heights", h, minimum=apex_row + 3) for h in heights],
                       dtype=np.int64)
    if heights.size < 2:
        raise ValueError("heights must hold at least two values to fit an exponent")
    samples = check_int("samples", samples, minimum=2)
    apex_row = check_int("apex_row", apex_row, minimum=N_BOUNDARY_ROWS)
    if widths is None:
        widths = heights.copy()
    widths = np.array([check_int("widths", w, minimum=2) for w in widths], dtype=np.int64)
    if widths.shape != heights.shape:
        raise ValueError(f"widths must have one entry per height ({heights.size}), "
                         f"got {widths.size}")
    growth_h_min = check_int("growth_h_min", growth_h_min, minimum=0)
    # The heights are independent ensembles: run together (on a shared pool, at once).
    results = run_ensembles([EnsembleJob(ResponseScalingTask(int(W), int(H), apex_row), samples,
                                         seed, _sub_dir(resume_dir, f"H{int(H)}_W{int(W)}"),
                                         options)
                             for H, W in zip(heights, widths)])
    records = [res.data for res in results]
    return summarise_response_scaling(heights, widths, samples, apex_row, records, growth_h_min)


def summarise_response_scaling(heights, widths, samples: int, apex_row: int, records,
                               growth_h_min: int) -> MeanResponseScaling:
    """:class:`MeanResponseScaling` from each height's per-sample records (see
    :class:`ResponseScalingTask`); exact reductions in sample order."""
    n = len(heights)
    mean = np.empty(n)
    mean_se = np.empty(n)
    mforce = np.empty(n)
    mcone = np.empty(n)
    top = np.empty(n)
    top_se = np.empty(n)
    layer_mean, layer_se, layer_m2, layer_typ = [], [], [], []
    m2_se, typ_se_layers = [], []
    for j, d in enumerate(records):
        means = np.asarray(d["mean"], dtype=float)
        mean[j] = means.mean()
        mean_se[j] = means.std(ddof=1) / math.sqrt(samples)
        mforce[j] = float(np.mean(d["force"]))
        mcone[j] = float(np.mean(d["cone_sites"]))
        per_layer = np.asarray(d["layer_mean"])
        lm = per_layer.sum(axis=0) / samples
        lsq = (per_layer**2).sum(axis=0)
        lse = np.sqrt(np.maximum(lsq / samples - lm**2, 0.0) * samples / (samples - 1)
                      / samples)
        logs = np.asarray(d["layer_log10_m2"])
        alive = np.isfinite(logs)
        llog = np.where(alive, logs, 0.0).sum(axis=0)
        lalive = alive.sum(axis=0)
        layer_mean.append(lm)
        layer_se.append(lse)
        layer_m2.append(np.asarray(d["layer_m2"]).sum(axis=0) / samples)
        with np.errstate(invalid="ignore", divide="ignore"):
            layer_typ.append(np.where(lalive > 0, llog / np.maximum(lalive, 1), np.nan))
        top[j] = lm[-1]
        top_se[j] = lse[-1]
        m2 = np.asarray(d["layer_m2"])
        m2_se.append(m2.std(axis=0, ddof=1) / math.sqrt(samples))
        with np.errstate(invalid="ignore", divide="ignore"):
            dev = np.where(alive, logs - layer_typ[-1], 0.0)
            typ_se_layers.append(np.where(lalive > 1, np.sqrt((dev**2).sum(axis=0)
                                                       / np.maximum(lalive - 1, 1)
                                                       / np.maximum(lalive, 1)), np.nan))
    fit = power_law_fit(heights, mean, mean_se)
    top_fit = None
    if np.all(top > 0) and np.all(top_se > 0):
        top_fit = power_law_fit(heights, top, top_se)
    growth, growth_se = linear_slope(np.log10(np.where(layer_m2[-1] > 0, layer_m2[-1], np.nan)),
                                     growth_h_min)
    typ, typ_se = linear_slope(layer_typ[-1], growth_h_min)
    return MeanResponseScaling(np.asarray(heights), np.asarray(widths), samples, apex_row, mean,
                               mean_se, mforce, mcone, top, top_se, layer_mean, layer_se,
                               layer_m2, layer_typ, fit, top_fit, growth, growth_se, typ, typ_se,
                               growth_h_min, tuple(records), m2_se, typ_se_layers)


# --------------------------------------------------------------------------- (c) P(f)


@dataclass(frozen=True)
class TailFit:
    """Fits of the tail ``q >= q_min`` of a distribution of ``q = f / <f>``.

    Attributes
    ----------
    q_min : float
    n_tail : int
        Values in the tail.
    tail_fraction : float
        ``P(q >= q_min)``.
    exp_scale, exp_scale_se : float
        Maximum-likelihood decay length ``q0`` of ``P(q) ∝ exp(-q / q0)`` on the
        tail: ``q0 = <q - q_min>``, standard error ``q0 / sqrt(n)``.
    stretch_beta, stretch_beta_se, stretch_scale : float
        Least-squares fit of the survival function ``S(q) ∝ exp(-(q / s)^β)``
        on the tail (``β = 1``: exponential, ``β = 2``: Gaussian).
    loglik_exp, loglik_gauss : float
        Log-likelihood per value of the truncated exponential and truncated
        half-Gaussian tail models (maximum-likelihood parameters): the larger
        wins.
    gauss_sigma : float
        Scale of the truncated Gaussian ``∝ exp(-(q - q_min)² / (2σ²))``.
    """

    q_min: float
    n_tail: int
    tail_fraction: float
    exp_scale: float
    exp_scale_se: float
    stretch_beta: float
    stretch_beta_se: float
    stretch_scale: float
    loglik_exp: float
    loglik_gauss: float
    gauss_sigma: float

    @property
    def preferred(self) -> str:
        """``"exponential"`` or ``"gaussian"``, whichever tail model has the larger likelihood."""
        return "exponential" if self.loglik_exp >= self.loglik_gauss else "gaussian"


def fit_tail(q, q_min: float = 1.0, *, min_count: int = 10) -> TailFit:
    """Fit the tail ``q >= q_min`` of a sample of normalised forces (see :class:`TailFit`).

    Parameters
    ----------
    q : array_like, shape (n,)
        Values (``f / <f>``).
    q_min : float
        Start of the tail.
    min_count : int
        Survival-function points with fewer values above them are left out of the
        stretched-exponential fit.
    """
    from scipy.optimize import curve_fit

    q = np.sort(np.asarray(q, dtype=float))
    q_min = check_real("q_min", q_min, minimum=0.0)
    tail = q[q >= q_min]
    n = len(tail)
    if n < 20:
        raise ValueError(f"only {n} values with q >= q_min = {q_min}; need >= 20 for a tail fit")
    x = tail - q_min
    q0 = float(x.mean())
    ll_exp = -math.log(q0) - 1.0
    sigma = float(math.sqrt(np.mean(x**2)))
    ll_gauss = 0.5 * math.log(2.0 / math.pi) - math.log(sigma) - 0.5
    # Empirical survival S(q_k) = (n - k) / n of the tail sample at distinct points.
    surv = (n - np.arange(n)) / n
    keep = (n - np.arange(n)) >= min_count
    step = max(1, int(keep.sum() // 200))
    qs, ss = tail[keep][::step], surv[keep][::step]
    beta = beta_se = scale = math.nan
    try:
        def model(qq, logc, s, b):
            return logc - (qq / s) ** b

        popt, pcov = curve_fit(model, qs, np.log(ss), p0=(q_min / max(q0, 1e-12), max(q0, 1e-3),
                                                          1.0),
                               bounds=([-np.inf, 1e-6, 0.1], [np.inf, np.inf, 10.0]),
                               maxfev=20000)
        scale, beta = float(popt[1]), float(popt[2])
        beta_se = float(math.sqrt(pcov[2, 2])) if np.isfinite(pcov[2, 2]) else math.nan
    except (RuntimeError, ValueError):
        pass
    return TailFit(q_min, n, n / len(q), q0, q0 / math.sqrt(n), beta, beta_se, scale, ll_exp,
                   ll_gauss, sigma)


@dataclass(frozen=True)
class ForceDistribution:
    """Distribution of bond forces at given depths, normalised by the mean at that depth.

    Depth ``d`` counts rows from the top: bonds below the sites of row ``H - 1 - d``.

    Attributes
    ----------
    width, height, samples : int
    depths : ndarray, shape (k,)
    mean_force : ndarray, shape (k,)
        ``<f>`` at each depth over bonds and samples (units of w).
    q : list of ndarray
        Pooled ``f / <f>`` at each depth (all present bonds).
    edges : ndarray, shape (nbins + 1,)
        Bin edges of ``q`` (linear).
    density : ndarray, shape (k, nbins)
        ``P(q)`` histograms (normalised: ``Σ density · Δq = 1`` including values
        beyond the last edge, which are counted in ``overflow``).
    overflow : ndarray, shape (k,)
        Share of values ``q > edges[-1]``.
    zero_fraction : ndarray, shape (k,)
        Share of bonds with exactly zero force (ties ``F_x = 0`` at L/R sites).
    tail : list of TailFit
        Tail fits at each depth.
    kinds : tuple of int
        Bond kinds pooled.
    sample_counts : ndarray, shape (samples, k), int64
        Bonds each realisation contributes to ``q`` at each depth (``q[j]`` is the
        concatenation of the realisations' values in sample order), for errors
        over realisations.
    """

    width: int
    height: int
    samples: int
    depths: np.ndarray
    mean_force: np.ndarray
    q: list
    edges: np.ndarray
    density: np.ndarray
    overflow: np.ndarray
    zero_fraction: np.ndarray
    tail: list
    kinds: tuple
    sample_counts: np.ndarray | None = None

    def summary(self) -> dict:
        return {
            "width": self.width, "height": self.height, "samples": self.samples,
            "kinds": list(self.kinds), "depths": self.depths.tolist(),
            "mean_force": self.mean_force.tolist(),
            "n_bonds": [int(len(q)) for q in self.q],
            "zero_fraction": self.zero_fraction.tolist(),
            "variance_q": [float(np.var(q)) for q in self.q],
            "max_q": [float(np.max(q)) for q in self.q],
            "tail": [{"q_min": t.q_min, "n_tail": t.n_tail, "exp_scale": t.exp_scale,
                      "exp_scale_se": t.exp_scale_se, "stretch_beta": t.stretch_beta,
                      "stretch_beta_se": t.stretch_beta_se, "loglik_exp": t.loglik_exp,
                      "loglik_gauss": t.loglik_gauss, "preferred": t.preferred}
                     for t in self.tail],
        }


@dataclass(frozen=True)
class ForceDistributionTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): bond forces at chosen depths.

    Sample ``k`` draws a ``width × height`` network (``O_v = 0`` generation, per-site
    weight spread ``weight_disorder``) and records

    * ``forces`` — shape ``(len(depths), width, len(kinds))``: the compressive force of
      bond ``kinds[c]`` below site ``(i, height - 1 - depths[j])`` (units of w), ``nan``
      where that bond is absent (a fixed shape, so samples stack; the present bonds
      in row-major ``(site, kind)`` order are exactly the pooled values).

    No summed fields.
    """

    width: int
    height: int
    depths: tuple
    kinds: tuple = (0, 1, 2)
    weight_disorder: float = 0.0
    name: str = field(default="force_distribution", init=False)

    per_sample = ("forces",)
    summed = ()

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "depths": list(self.depths),
                "kinds": list(self.kinds), "weight_disorder": self.weight_disorder}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (network generation).

        Measured on a 2.x GHz Xeon core: 5.6 ms at 400 x 400.
        """
        return 3.4e-8 * self.width * self.height + 2e-4

    def sample(self, seed) -> dict:
        net = generate_network(self.width, self.height, seed=np.random.default_rng(seed),
                               weight_disorder=self.weight_disorder)
        rows = self.height - 1 - np.asarray(self.depths, dtype=np.int64)
        kinds = list(self.kinds)
        present = net.has_bond()[rows][:, :, kinds]
        return {"forces": np.where(present, net.forces[rows][:, :, kinds], np.nan)}


def force_distribution(width: int, height: int, depths, samples: int, seed: int = 0, *,
                       kinds=(0, 1, 2), weight_disorder: float = 0.0, q_min: float = 1.0,
                       bins: int = 60, q_max: float = 6.0,
                       options: EnsembleOptions | None = None, resume_dir=None) -> ForceDistribution:
    """Pooled ``P(f / <f>)`` of bond forces at given depths (O_v = 0 generation).

    Parameters
    ----------
    width, height : int
    depths : sequence of int
        Rows below the top, ``0 <= d <= height - 3``.
    samples : int
    seed : int
        Sample ``k`` uses ``SeedSequence(seed, spawn_key=(k,))``.
    kinds : sequence of int
        Bond kinds pooled (0 = D, 1 = LL, 2 = LR).
    weight_disorder : float
        Per-site weight spread (:func:`isostat.lattice.network.generate_network`).
    q_min : float
        Start of the fitted tail.
    bins, q_max : int, float
        Histogram of ``q`` on ``[0, q_max]``.
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).

    Returns
    -------
    ForceDistribution
    """
    width = check_int("width", width, minimum=2)
    height = check_int("height", height, minimum=N_BOUNDARY_ROWS + 1)
    samples = check_int("samples", samples, minimum=1)
    depths = np.array([check_int("depths", d, minimum=0, maximum=height - 1 - N_BOUNDARY_ROWS)
                       for d in depths], dtype=np.int64)
    if depths.size == 0:
        raise ValueError("depths must name at least one depth")
    kinds = tuple(sorted({check_int("kinds", k, minimum=0, maximum=2) for k in kinds}))
    if not kinds:
        raise ValueError("kinds must name at least one bond kind")
    bins = check_int("bins", bins, minimum=1)
    q_max = check_real("q_max", q_max, minimum=0.0, strict_minimum=True)

    task = ForceDistributionTask(width, height, tuple(int(d) for d in depths), kinds,
                                 float(weight_disorder))
    res = run_ensemble(task, samples, seed, options=options, resume_dir=resume_dir)
    return summarise_force_distribution(task, samples, res.data["forces"], q_min=q_min,
                                        bins=bins, q_max=q_max)


def summarise_force_distribution(task: ForceDistributionTask, samples: int, forces, *,
                                 q_min: float = 1.0, bins: int = 60, q_max: float = 6.0
                                 ) -> ForceDistribution:
    """:class:`ForceDistribution` from the per-sample ``forces`` of a
    :class:`ForceDistributionTask` ensemble, shape ``(samples, depths, width, kinds)``."""
    forces = np.asarray(forces, dtype=float)
    depths = np.asarray(task.depths, dtype=np.int64)
    pooled = []
    for j in range(len(depths)):
        f = forces[:, j]
        pooled.append(f[~np.isnan(f)])
    edges = np.linspace(0.0, q_max, bins + 1)
    dq = np.diff(edges)
    qs, means, dens, over, zero, tails = [], [], [], [], [], []
    for j in range(len(depths)):
        f = pooled[j]
        m = float(f.mean())
        q = f / m
        qs.append(q)
        means.append(m)
        counts, _ = np.histogram(q, bins=edges)
        dens.append(counts / (len(q) * dq))
        over.append(float((q > edges[-1]).sum() / len(q)))
        zero.append(float((f == 0).sum() / len(f)))
        tails.append(fit_tail(q, q_min))
    counts = (~np.isnan(forces)).sum(axis=(2, 3)).astype(np.int64)
    return ForceDistribution(task.width, task.height, samples, depths, np.array(means), qs,
                             edges, np.array(dens), np.array(over), np.array(zero), tails,
                             tuple(task.kinds), counts)
