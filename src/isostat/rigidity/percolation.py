"""Rigidity percolation of the bond-diluted triangular lattice.

Each bond of an ``L × L`` triangular lattice is present with probability
``p``; rigidity is *generic* (the pebble game, :mod:`isostat.rigidity.analysis`).  A
rigid cluster **spans** when it contains a joint of the bottom row and a
joint of the top row.  Near the threshold ``p_c`` the stress-carrying
backbone consists of overconstrained clusters joined by cutting bonds
(Moukarzel 1998, Fig. "backbone").

Lattice and boundary
--------------------
Open boundaries in both directions for the one-p analyses (no periodic
wrap: the plain (2,3) count is then exact for the finite graph); the sweep
(:func:`sweep`) also offers periodic boundaries (:func:`lattice_bonds`),
where spanning means a *wrapping* rigid cluster.  Rows ``j = 0 … L-1`` of ``L``
sites; site ``(i, j)`` sits at ``(i + (j % 2)/2, j sqrt(3)/2)``, index
``j L + i``.  Bonds: right ``(i+1, j)``, and to the row above the up-left and
up-right neighbours (``(i-1, j+1)``, ``(i, j+1)`` for even ``j``;
``(i, j+1)``, ``(i+1, j+1)`` for odd ``j``) when inside: ``3L² - 4L + 1``
bonds.  The sample is a rectangle of aspect ratio ``sqrt(3)/2``; spanning is
bottom-to-top.

Disorder
--------
Sample ``s`` draws one uniform ``u_b`` per lattice bond from
``numpy.random.default_rng(sample_seed(seed, s))`` — the ensemble engine's one
seeding scheme (:func:`isostat._random.sample_seed`; before the loops ran on
the engine it was ``default_rng([seed, L, s])``); bond ``b`` is present at ``p``
when ``u_b < p``.  The same sample at several ``p`` is therefore one growing
network (coupled), and spanning is monotone in ``p``: each sample has a
threshold ``p*`` (the ``u`` of the bond whose arrival makes it span): it
spans for every ``p > p*`` and for no ``p <= p*``.

Sweeps (Newman & Ziff 2001)
---------------------------
:func:`sweep` inserts all bonds of a lattice in one random order and keeps
the rigid clusters up to date (:mod:`isostat.rigidity._sweep`), so a single pass gives
a sample's threshold ``n*`` (bond count) and its whole curve: spanning flag,
spanning-cluster bonds and sites, redundant bonds, after every insertion.
Fixed-``p`` (canonical) quantities are binomial convolutions of these
(:func:`canonical`, :func:`canonical_spanning`); ensembles run through
:func:`isostat.ensemble.engine.run_ensemble` (:class:`SweepTask`); thresholds of
several sizes give ``p_c`` and ``ν`` (:func:`finite_size_scaling`).

References
----------
D. J. Jacobs and M. F. Thorpe, Phys. Rev. Lett. 75, 4051 (1995):
``p_c = 0.6602 ± 0.0004`` for the bond-diluted triangular lattice.
C. Moukarzel and P. M. Duxbury, Phys. Rev. Lett. 75, 4055 (1995).
M. E. J. Newman and R. M. Ziff, Phys. Rev. E 64, 016706 (2001).
C. F. Moukarzel (1998), Fig. "backbone".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Literal

import numpy as np
from scipy import stats as _sps

from isostat._random import as_generator, sample_seed
from isostat._validate import ResourceEstimate, check_int, check_probability
from isostat.elastic.framework import Framework
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.rigidity._pebble import build_adjacency, pebble_game
from isostat.rigidity._sweep import sweep_kernel
from isostat.rigidity.analysis import _fan, analyze_rigidity, backbone
from isostat.stats import bootstrap_groups, curve_crossing, weighted_linear_fit

__all__ = [
    "PC_REFERENCE", "PC_REFERENCE_ERROR", "BOUNDARY",
    "triangular_lattice", "diluted_lattice", "bond_uniforms",
    "estimated_resources", "SpanningSample", "spanning_sample", "SpanningEstimate", "spanning_probability",
    "spanning_thresholds", "ThresholdEstimate", "estimate_pc",
    "BackboneData", "backbone_near_pc",
    "Boundary", "BOUNDARIES", "lattice_bonds", "SweepResult", "sweep", "sweep_state",
    "curve_grid", "SweepTask", "binomial_weights", "canonical", "SweepEnsemble", "sweep_ensemble",
    "FiniteSizeScaling", "finite_size_scaling", "SpanningBackbone", "spanning_backbone",
    "canonical_spanning", "Crossing", "measured_crossing", "SpanningTask", "ThresholdTask",
    "threshold_crossing", "CROSSING_GRID_STEP",
]

#: Published threshold of generic rigidity percolation, bond-diluted
#: triangular lattice (Jacobs & Thorpe 1995).
PC_REFERENCE = 0.6602
PC_REFERENCE_ERROR = 0.0004
#: Boundary conditions used here.
BOUNDARY = "open"

SQRT3 = float(np.sqrt(3.0))


#: Bytes per bond of an L x L lattice (3 L^2 bonds) while a sample runs: the bond list and
#: its uniforms (two int64 ends, one float64), the pebble game's adjacency and pebble
#: arrays (~6 int64 per bond-end pair), the cluster labels and the curve grid (~4 doubles).
BYTES_PER_BOND = 3 * 8 + 6 * 8 + 4 * 8
#: Seconds per bond and sample, measured on the shared 2-core development machine
#: (``--workers 1``, ~1.1 s start-up subtracted), L = 128 x 4 samples: ``--sweep`` 1.9 s
#: (whole curves; 1e-5 per bond), ``--p 0.6,0.7`` 0.45 s (1.1e-6 per bond and p).
SWEEP_SECONDS_PER_BOND = 1e-5
SECONDS_PER_BOND = 1.1e-6
#: The finite-size-scaling fit is not trusted below this chi² p-value (either fit).
FSS_MIN_P_VALUE = 0.05
#: ... nor when 1/ν's relative bootstrap error exceeds this (ν too poorly constrained for
#: an extrapolation in L^(-1/ν)).
FSS_MAX_INV_NU_RELATIVE_ERROR = 0.1
#: ... nor when dropping the smallest size moves p_c by more than this many bootstrap
#: standard deviations of that shift (corrections to scaling the fit does not model).
FSS_MAX_SHIFT_SIGMAS = 2.0


def estimated_resources(size: int, samples: int, *, n_p: int | None = None) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds, one core) of ``samples`` lattices of side
    ``size``: an incremental sweep each, or ``n_p`` probabilities each
    (:func:`spanning_probability`), before any work.

    >>> estimated_resources(10**5, 10).seconds > 3600
    True
    """
    bonds = 3.0 * float(max(int(size), 2)) ** 2
    rate = SWEEP_SECONDS_PER_BOND if n_p is None else SECONDS_PER_BOND * max(int(n_p), 1)
    return ResourceEstimate(BYTES_PER_BOND * bonds, rate * bonds * max(int(samples), 1))


def triangular_lattice(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and all bonds of the open ``L × L`` triangular lattice.

    Returns
    -------
    positions : ndarray, shape (L*L, 2)
    bonds : ndarray, shape (3L² - 4L + 1, 2), int64
        Sorted by lower-left end point (row-major), which keeps the pebble
        game's searches local.

    Examples
    --------
    >>> pos, bonds = triangular_lattice(3)
    >>> pos.shape, bonds.shape
    ((9, 2), (16, 2))
    """
    L = check_int("size", size, minimum=2)
    j, i = np.divmod(np.arange(L * L), L)
    pos = np.column_stack([i + 0.5 * (j % 2), 0.5 * SQRT3 * j])
    par = j % 2
    ul, ur = i - 1 + par, i + par
    parts = []
    sel = i < L - 1
    parts.append(np.column_stack([j[sel] * L + i[sel], j[sel] * L + i[sel] + 1]))
    sel = (j < L - 1) & (ul >= 0)
    parts.append(np.column_stack([j[sel] * L + i[sel], (j[sel] + 1) * L + ul[sel]]))
    sel = (j < L - 1) & (ur < L)
    parts.append(np.column_stack([j[sel] * L + i[sel], (j[sel] + 1) * L + ur[sel]]))
    bonds = np.concatenate(parts).astype(np.int64)
    bonds = bonds[np.lexsort((bonds[:, 1], bonds[:, 0]))]
    return pos, bonds


def bond_uniforms(size: int, sample: int, seed: int) -> np.ndarray:
    """The uniforms ``u_b`` of sample ``sample``, shape (n_lattice_bonds,)."""
    L = check_int("size", size, minimum=2)
    sample = check_int("sample", sample, minimum=0)
    seed = check_int("seed", seed, minimum=0)

    return _uniforms(L, sample_seed(seed, sample))


def _uniforms(L: int, seed) -> np.ndarray:
    """One uniform per bond of the open ``L × L`` lattice from ``default_rng(seed)``."""
    return np.random.default_rng(seed).random(3 * L * L - 4 * L + 1)


def diluted_lattice(size: int, p: float, *, sample: int = 0, seed: int = 0) -> Framework:
    """One bond-diluted lattice (sample ``sample`` of ``seed``) as a free :class:`Framework`."""
    p = check_probability("p", p)
    pos, bonds = triangular_lattice(size)
    u = bond_uniforms(size, sample, seed)
    return Framework(pos, bonds[u < p])


@dataclass(frozen=True)
class SpanningSample:
    """Spanning rigid cluster of one diluted lattice.

    Attributes
    ----------
    spans : bool
    n_bonds : int
        Bonds present.
    spanning_bonds : int
        Bonds of the spanning cluster (the largest, if several span; 0 if none).
    fraction : float
        ``spanning_bonds / n_bonds`` (0 when nothing spans).
    n_redundant, floppy_modes, n_clusters : int
    """

    spans: bool
    n_bonds: int
    spanning_bonds: int
    fraction: float
    n_redundant: int
    floppy_modes: int
    n_clusters: int


def _spanning_of(size: int, bonds: np.ndarray):
    """(spans, bonds of the largest spanning cluster, redundant, floppy modes, clusters)."""
    L = size
    n = L * L
    ea = np.ascontiguousarray(bonds[:, 0], dtype=np.int64)
    eb = np.ascontiguousarray(bonds[:, 1], dtype=np.int64)
    m = len(ea)
    if m == 0:
        return False, 0, 0, 2 * n - 3, 0
    flag = np.zeros(n, dtype=np.int8)
    flag[:L] |= 1
    flag[-L:] |= 2
    ptr, adj = build_adjacency(n, ea, eb)
    zeros = np.zeros(m, dtype=np.int64)
    independent, _, _, _, labels, flags, _, _ = sweep_kernel(
        n, ea, eb, zeros, zeros, ptr, adj, np.arange(m, dtype=np.int64), flag, 0, m, False)
    roots, sizes = np.unique(labels, return_counts=True)
    spanning = (flags[roots] & 3) == 3
    best = int(sizes[spanning].max()) if spanning.any() else 0
    n_ind = int(independent.sum())
    return bool(spanning.any()), best, m - n_ind, 2 * n - 3 - n_ind, int(len(roots))


def spanning_sample(size: int, p: float, *, sample: int = 0, seed: int = 0) -> SpanningSample:
    """Analyse one diluted lattice: spanning rigid cluster and its bond fraction."""
    L = check_int("size", size, minimum=2)
    p = check_probability("p", p)
    _, bonds = triangular_lattice(L)
    sub = bonds[bond_uniforms(L, sample, seed) < p]
    spans, best, red, floppy, nc = _spanning_of(L, sub)
    m = len(sub)
    return SpanningSample(spans, m, best, best / m if m else 0.0, red, floppy, nc)


@dataclass(frozen=True)
class SpanningEstimate:
    """Spanning probability and spanning-cluster bond fraction versus ``p``.

    Attributes
    ----------
    size, samples, seed : int
    boundary : str
        ``"open"``.
    p : ndarray, shape (k,)
    probability : ndarray, shape (k,)
        Fraction of samples with a spanning rigid cluster.
    probability_error : ndarray, shape (k,)
        Binomial standard error ``sqrt(P(1-P)/N)``.
    mean_fraction : ndarray, shape (k,)
        Mean over samples of (bonds in the spanning cluster) / (bonds present),
        0 for samples that do not span.
    mean_fraction_error : ndarray, shape (k,)
        Standard error of that mean.
    """

    size: int
    samples: int
    seed: int
    boundary: str
    p: np.ndarray
    probability: np.ndarray
    probability_error: np.ndarray
    mean_fraction: np.ndarray
    mean_fraction_error: np.ndarray


@dataclass(frozen=True)
class SpanningTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): one diluted lattice per sample,
    analysed at every ``p`` of ``p_values`` (coupled: one set of uniforms per sample).

    Per-sample fields: ``spans`` (k,) bool and ``fraction`` (k,), the bonds of the
    spanning cluster over the bonds present (0 when nothing spans).
    """

    size: int
    p_values: tuple
    name: str = field(default="rigidity_spanning", init=False)

    per_sample = ("spans", "fraction")
    summed = ()

    def __post_init__(self):
        check_int("size", self.size, minimum=2)
        ps = tuple(float(p) for p in np.atleast_1d(np.asarray(self.p_values, dtype=np.float64)))
        if not ps:
            raise ValueError("p_values must contain at least one probability")
        for k, p in enumerate(ps):
            check_probability(f"p_values[{k}]", p)
        object.__setattr__(self, "p_values", ps)

    def params(self) -> dict:
        return {"size": self.size, "p_values": list(self.p_values)}

    def estimated_sample_seconds(self) -> float:
        """One pebble game of ``3L²`` bonds per ``p`` (about 2 µs a bond)."""
        return 2e-6 * 3 * self.size ** 2 * len(self.p_values) + 1e-3

    def sample(self, seed) -> dict:
        L = self.size
        _, bonds = triangular_lattice(L)
        u = _uniforms(L, seed)
        spans = np.zeros(len(self.p_values), dtype=bool)
        frac = np.zeros(len(self.p_values))
        for k, p in enumerate(self.p_values):
            sub = bonds[u < p]
            ok, best, _, _, _ = _spanning_of(L, sub)
            spans[k] = ok
            frac[k] = best / len(sub) if len(sub) else 0.0
        return {"spans": spans, "fraction": frac}


@dataclass(frozen=True)
class ThresholdTask:
    """Ensemble task: one sample's spanning threshold ``p*`` (a ``u`` value, open boundaries).

    Per-sample field ``threshold``: the bonds are swept in increasing ``u``
    (:func:`sweep`); ``p*`` is the ``u`` of the bond whose arrival makes a rigid
    cluster span.  The same uniforms as :class:`SpanningTask` and
    :func:`spanning_sample`, so the sample spans for ``p > p*`` and not below.
    """

    size: int
    name: str = field(default="rigidity_threshold", init=False)

    per_sample = ("threshold",)
    summed = ()

    def __post_init__(self):
        check_int("size", self.size, minimum=2)

    def params(self) -> dict:
        return {"size": self.size}

    def estimated_sample_seconds(self) -> float:
        return 2e-6 * 3 * self.size ** 2 + 1e-3

    def sample(self, seed) -> dict:
        u = _uniforms(self.size, seed)
        order = np.argsort(u, kind="stable")
        return {"threshold": float(u[order[sweep(self.size, order=order).threshold - 1]])}


def spanning_probability(size: int, p_values, samples: int, seed: int = 0, *,
                         options: EnsembleOptions | None = None, resume_dir=None) -> SpanningEstimate:
    """Estimate ``P_span(p)`` and the spanning cluster's bond fraction on ``samples`` lattices.

    Samples are coupled across ``p`` (module docstring), which makes the
    curves monotone sample by sample.  Runs :class:`SpanningTask` through
    :func:`isostat.ensemble.engine.run_ensemble`.

    Parameters
    ----------
    size : int
    p_values : sequence of float
    samples, seed : int
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).
    """
    L = check_int("size", size, minimum=2)
    samples = check_int("samples", samples, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    task = SpanningTask(L, tuple(np.atleast_1d(np.asarray(p_values, dtype=np.float64))))
    d = run_ensemble(task, samples, seed, options=options, resume_dir=resume_dir).data
    ps = np.array(task.p_values)
    span = np.asarray(d["spans"], dtype=bool)
    frac = np.asarray(d["fraction"], dtype=np.float64)
    # Samples are independent, so the binomial error of the fraction spanning is exact.
    P = span.mean(axis=0)
    err = np.sqrt(P * (1 - P) / samples)
    fm = frac.mean(axis=0)
    fe = frac.std(axis=0, ddof=1) / np.sqrt(samples) if samples > 1 else np.full(ps.size, np.nan)
    return SpanningEstimate(L, samples, seed, BOUNDARY, ps, P, err, fm, fe)


def spanning_thresholds(size: int, samples: int, seed: int = 0, *,
                        options: EnsembleOptions | None = None, resume_dir=None) -> np.ndarray:
    """Per-sample spanning threshold ``p*``, shape (samples,).

    ``p*`` is the ``u`` of the bond whose arrival makes the sample span: the
    bonds are swept in increasing ``u`` (:class:`ThresholdTask`, one pass per
    sample, through :func:`isostat.ensemble.engine.run_ensemble`;
    equal to the bisection over full analyses, :func:`_spanning_thresholds_bisection`).
    The sample spans for ``p > p*`` and not for ``p <= p*``, so ``P_span(p)``
    is the fraction of samples with ``p* < p``.

    Parameters
    ----------
    size, samples, seed : int
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).
    """
    L = check_int("size", size, minimum=2)
    samples = check_int("samples", samples, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    return np.asarray(run_ensemble(ThresholdTask(L), samples, seed, options=options, resume_dir=resume_dir
                                   ).data["threshold"],
                      dtype=np.float64)


def _spanning_thresholds_bisection(size: int, samples: int, seed: int = 0) -> np.ndarray:
    """Reference for :func:`spanning_thresholds`: bisection over full analyses
    (``log2(3L²)`` pebble games per sample)."""
    L = check_int("size", size, minimum=2)
    _, bonds = triangular_lattice(L)
    out = np.empty(samples)
    for s in range(samples):
        out[s] = _threshold(bond_uniforms(L, s, seed), bonds,
                            lambda sub: _spanning_of(L, sub)[0])
    return out


def _threshold(u: np.ndarray, bonds: np.ndarray, spans) -> float:
    """Smallest ``u`` at which ``spans(bonds[u <= p])`` holds (bisection; monotone)."""
    order = np.argsort(u, kind="stable")
    lo, hi = 0, len(u)  # the first lo bonds do not span, the first hi bonds do
    while hi - lo > 1:
        mid = (lo + hi) // 2
        keep = np.zeros(len(u), dtype=bool)
        keep[order[:mid]] = True
        if spans(bonds[keep]):
            hi = mid
        else:
            lo = mid
    return float(u[order[hi - 1]])


def _bus_spans(size: int, bonds: np.ndarray) -> bool:
    """Are the bottom and top rows, as rigid bus bars, rigidly connected?"""
    L = size
    fa, fb = _fan(np.arange(L))
    ta, tb = _fan(np.arange(L * L - L, L * L))
    ea = np.concatenate([fa, ta, bonds[:, 0], [0]]).astype(np.int64)
    eb = np.concatenate([fb, tb, bonds[:, 1], [L * L - L]]).astype(np.int64)
    independent = pebble_game(L * L, ea, eb)[0]
    return not independent[-1]


@dataclass(frozen=True)
class ThresholdEstimate:
    """``p_c`` from where the measured spanning probabilities of several sizes cross.

    ``P_L(p)`` is the measured distribution function of the per-sample
    thresholds (the fraction of samples with ``p* < p``), evaluated on a grid of
    step :data:`CROSSING_GRID_STEP` over the range where both sizes have
    samples.  Two sizes' curves cross where their difference changes sign
    (:func:`isostat.stats.curve_crossing`): no model is fitted and nothing is
    extrapolated, so curves that do not cross inside the measured range give
    ``nan``.  (An earlier version summarised each curve by a normal
    distribution function and reported where those *fitted* curves crossed,
    which could be far outside the data.)

    Attributes
    ----------
    sizes : ndarray, shape (k,)
    mean, width : ndarray, shape (k,)
        Mean and standard deviation of the thresholds ``p*``.
    thresholds : tuple of ndarray
        The per-sample ``p*`` for each size.
    crossings : ndarray, shape (k-1,)
        Measured crossing of consecutive sizes' curves (``nan``: none).
    crossing_errors : ndarray, shape (k-1,)
        Bootstrap standard errors over realisations.
    crossing_records : tuple of isostat.stats.CurveCrossing
    p_c, p_c_error : float
        Crossing of the two largest sizes and its error (``nan``: they do not cross).
    reference, reference_error : float
        Jacobs & Thorpe (1995): 0.6602 ± 0.0004.
    boundary : str
    """

    sizes: np.ndarray
    mean: np.ndarray
    width: np.ndarray
    thresholds: tuple
    crossings: np.ndarray
    crossing_errors: np.ndarray
    p_c: float
    p_c_error: float
    reference: float
    reference_error: float
    boundary: str
    crossing_records: tuple = ()


#: Grid step (in p) on which measured spanning curves are compared for a crossing.
CROSSING_GRID_STEP = 1e-4


def _ecdf(grid: np.ndarray):
    """``P(p)`` = fraction of samples with ``p* < p``, on ``grid``."""
    def curve(t):
        return np.searchsorted(np.sort(t), grid, side="left") / len(t)
    return curve


def threshold_crossing(a: np.ndarray, b: np.ndarray, *, n_boot: int = 200, seed: int = 0):
    """Measured crossing of the spanning curves of two sets of sample thresholds ``p*``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    lo, hi = max(a.min(), b.min()), min(a.max(), b.max())
    grid = np.arange(lo, hi + CROSSING_GRID_STEP / 2, CROSSING_GRID_STEP) if hi > lo else \
        np.zeros(0)
    curve = _ecdf(grid)
    return curve_crossing(grid, curve, curve, a, b, n_boot=n_boot, seed=seed)


def estimate_pc(sizes, samples: int, seed: int = 0, *, bootstrap: int = 200,
                options: EnsembleOptions | None = None, resume_dir=None) -> ThresholdEstimate:
    """Estimate ``p_c`` from the measured crossings of ``P_L(p)`` at several sizes.

    Parameters
    ----------
    sizes : sequence of int
        At least two distinct sizes ``L >= 4``, increasing.
    samples : int
        Lattices per size (at least 10).
    seed : int
    bootstrap : int
        Bootstrap resamples of the realisations for the errors.
    options : EnsembleOptions, optional
        How the ensembles run (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory: one sub-directory ``L<size>`` per size.
    """
    sz = np.array([check_int("sizes[i]", s, minimum=4) for s in np.atleast_1d(sizes)])
    if sz.size < 2 or np.any(np.diff(sz) <= 0):
        raise ValueError(f"sizes must be at least two increasing sizes, got {sz.tolist()}")
    samples = check_int("samples", samples, minimum=10)
    bootstrap = check_int("bootstrap", bootstrap, minimum=10)
    th = tuple(spanning_thresholds(int(L), samples, seed, options=options,
                                   resume_dir=None if resume_dir is None
                                   else Path(resume_dir) / f"L{int(L)}") for L in sz)
    recs = tuple(threshold_crossing(a, b, n_boot=bootstrap, seed=seed)
                 for a, b in zip(th[:-1], th[1:]))
    cross = np.array([r.x for r in recs])
    cerr = np.array([r.err for r in recs])
    return ThresholdEstimate(
        sizes=sz, mean=np.array([t.mean() for t in th]), width=np.array([t.std(ddof=1) for t in th]),
        thresholds=th, crossings=cross, crossing_errors=cerr,
        p_c=float(cross[-1]), p_c_error=float(cerr[-1]), reference=PC_REFERENCE,
        reference_error=PC_REFERENCE_ERROR, boundary=BOUNDARY, crossing_records=recs)


@dataclass(frozen=True)
class BackboneData:
    """Data for the backbone picture (plot with :func:`isostat.plot.rigidity.plot_backbone`).

    Attributes
    ----------
    size : int
    p : float
        Bond occupation used.
    sample, seed : int
    positions : ndarray, shape (L*L, 2)
    bonds : ndarray, shape (m, 2), int64
        Present bonds.
    spans : bool
        Bottom and top rows (as rigid bus bars) are rigidly connected.
    backbone, overconstrained, cutting : ndarray, shape (m,), bool
        See :class:`isostat.rigidity.analysis.Backbone`.
    stressed_clusters : ndarray, shape (m,), int64
    n_cutting : int
    """

    size: int
    p: float
    sample: int
    seed: int
    positions: np.ndarray
    bonds: np.ndarray
    spans: bool
    backbone: np.ndarray
    overconstrained: np.ndarray
    cutting: np.ndarray
    stressed_clusters: np.ndarray
    n_cutting: int


def backbone_near_pc(size: int = 48, p: float | None = None, *, seed: int = 0,
                     max_tries: int = 200) -> BackboneData:
    """The stress-carrying backbone of a diluted lattice near ``p_c``.

    Bus bars: the bottom and top rows, each made one rigid body.  With
    ``p=None`` sample 0 is taken at its own threshold (the ``u`` of the bond
    whose arrival rigidly connects the bus bars), where the backbone has just
    formed and cutting bonds are as numerous as they get; otherwise the first
    sample (``0, 1, …``) whose bus bars are rigidly connected at ``p``.
    (Bus-bar spanning is stricter than the rigid-cluster spanning of
    :func:`spanning_probability`, which asks one cluster to touch both rows.)
    """
    L = check_int("size", size, minimum=4)
    seed = check_int("seed", seed, minimum=0)
    max_tries = check_int("max_tries", max_tries, minimum=1)
    if p is not None:
        p = check_probability("p", p)
    pos, bonds = triangular_lattice(L)
    bottom = np.arange(L)
    top = np.arange(L * L - L, L * L)
    for s in range(max_tries):
        u = bond_uniforms(L, s, seed)
        pp = _threshold(u, bonds, lambda sub: _bus_spans(L, sub)) if p is None else p
        # at the threshold: the bonds up to and including the one that connects
        sub = bonds[u <= pp] if p is None else bonds[u < pp]
        bb = backbone(Framework(pos, sub), bottom, top)
        if bb.spans:
            return BackboneData(L, pp, s, seed, pos, sub, True, bb.backbone, bb.overconstrained,
                                bb.cutting, bb.stressed_clusters, bb.n_cutting)
    raise ValueError(f"no sample out of max_tries={max_tries} spans at p={p}")


# --------------------------------------------------------------------------
# One incremental sweep per sample (Newman–Ziff order, rigid clusters tracked)
# --------------------------------------------------------------------------

Boundary = Literal["open", "periodic"]
BOUNDARIES = ("open", "periodic")


def _check_boundary(boundary) -> str:
    if boundary not in BOUNDARIES:
        raise ValueError(f"boundary must be one of {BOUNDARIES}, got {boundary!r}")
    return boundary


def lattice_bonds(size: int, boundary: Boundary = "open") -> tuple[np.ndarray, np.ndarray]:
    """All bonds of the ``L × L`` triangular lattice and their periodic cell offsets.

    ``open``: the bonds of :func:`triangular_lattice` (``3L² - 4L + 1``), all
    offsets zero.  ``periodic``: the same brick layout wrapped in both
    directions (a torus with periods ``(L, 0)`` and ``(0, L sqrt(3)/2)``;
    ``L`` even and ``>= 4``, so that the rows' alternation closes and no bond
    is doubled): ``3L²`` bonds, right / up-left / up-right of every site.
    Rigidity on the torus is the generic rigidity of this finite graph (seam
    bonds are ordinary bars: ``2L² - 3`` independent bonds when full), as in
    :mod:`isostat.rigidity.analysis` and in NZRP.  A rigid cluster **wraps** when its
    lift to the unrolled cover joins a site to one of its periodic images
    (a closed path of nonzero winding; :mod:`isostat.rigidity._sweep`).

    Returns
    -------
    bonds : ndarray, shape (m, 2), int64
    cells : ndarray, shape (m, 2), int64
        ``cells[e]``: the lattice cell (in periods, x then y) of the lift of
        ``bonds[e, 1]`` when ``bonds[e, 0]`` is lifted to cell ``(0, 0)`` of the
        unrolled cover (``-1``, ``0`` or ``1``; nonzero only for seam bonds).
    """
    boundary = _check_boundary(boundary)
    if boundary == "open":
        _, bonds = triangular_lattice(size)
        return bonds, np.zeros_like(bonds)
    L = check_int("size", size, minimum=4)
    if L % 2:
        raise ValueError(f"size must be even for periodic boundaries (brick rows alternate), got {L}")
    j, i = np.divmod(np.arange(L * L), L)
    par = j % 2
    parts = []
    for di_even, di_odd, dj in ((1, 1, 0), (-1, 0, 1), (0, 1, 1)):
        ii = i + np.where(par == 0, di_even, di_odd)
        jj = j + dj
        parts.append(np.column_stack([j * L + i, (jj % L) * L + ii % L,
                                      np.floor_divide(ii, L), np.floor_divide(jj, L)]))
    rows = np.concatenate(parts).astype(np.int64)
    return np.ascontiguousarray(rows[:, :2]), np.ascontiguousarray(rows[:, 2:])


@lru_cache(maxsize=8)
def _sweep_arrays(L: int, boundary: str):
    """Kernel inputs of one lattice (cached per process: an ensemble reuses them; the
    kernel never writes to them)."""
    bonds, cells = lattice_bonds(L, boundary)
    ea = np.ascontiguousarray(bonds[:, 0])
    eb = np.ascontiguousarray(bonds[:, 1])
    ptr, adj = build_adjacency(L * L, ea, eb)
    flag = np.zeros(L * L, dtype=np.int8)
    if boundary == "open":
        flag[:L] |= 1
        flag[-L:] |= 2
    return (ea, eb, np.ascontiguousarray(cells[:, 0]), np.ascontiguousarray(cells[:, 1]),
            ptr, adj, flag, 0 if boundary == "open" else 1)


@dataclass(frozen=True)
class SweepResult:
    """One sample's whole rigidity-percolation curve from a single incremental sweep.

    Bond ``order[k]`` is inserted at step ``k``; "after ``n`` bonds" means
    after steps ``0 … n-1``.

    Attributes
    ----------
    size : int
    boundary : {"open", "periodic"}
    n_lattice_bonds : int
        ``m``, all bonds of the lattice (the denominator of bond fractions).
    order : ndarray, shape (m,), int64
        Insertion order (indices into :func:`lattice_bonds`).
    independent : ndarray, shape (m,), bool
        Step ``k``'s bond was independent (the greedy basis of the order).
    threshold : int
        ``n*``: the number of bonds present when a rigid cluster first spans
        (open: contains a site of the bottom row and one of the top row;
        periodic: wraps, see :mod:`isostat.rigidity._sweep`).  Spanning is monotone:
        it holds for every ``n >= n*``.
    span_bonds, span_sites : ndarray, shape (m,), int32
        After ``k+1`` bonds: bonds and sites of the spanning cluster (the
        spanning one with most bonds; 0 before ``n*``).
    largest_bonds : ndarray, shape (m,), int32
        After ``k+1`` bonds: bonds of the largest rigid cluster.
    seconds : float
        Kernel time.
    """

    size: int
    boundary: str
    n_lattice_bonds: int
    order: np.ndarray
    independent: np.ndarray
    threshold: int
    span_bonds: np.ndarray
    span_sites: np.ndarray
    largest_bonds: np.ndarray
    seconds: float

    @property
    def threshold_fraction(self) -> float:
        """``p* = n* / m``, the sample's threshold as a bond fraction."""
        return self.threshold / self.n_lattice_bonds

    def n_redundant(self) -> np.ndarray:
        """Redundant bonds after ``k+1`` insertions, shape (m,), int64."""
        return np.cumsum(~self.independent)

    def floppy_modes(self) -> np.ndarray:
        """Floppy modes after ``k+1`` insertions (rigid motions excluded), shape (m,)."""
        n = self.size * self.size
        return 2 * n - 3 - np.cumsum(self.independent)

    def spans(self) -> np.ndarray:
        """Spanning flag after ``k+1`` insertions, shape (m,), bool."""
        return np.arange(1, self.n_lattice_bonds + 1) >= self.threshold


def sweep(size: int, *, boundary: Boundary = "open", rng=0, order=None) -> SweepResult:
    """Insert the lattice's bonds one by one in random order; the whole curve in one pass.

    After every insertion the redundant-bond count, the floppy modes and the
    rigid clusters are up to date (:mod:`isostat.rigidity._sweep`): a bond inside a
    known rigid cluster costs O(1); an independent bond grows its cluster by
    pebble searches over the neighbouring clusters.

    Parameters
    ----------
    size : int
        ``L`` (``>= 2`` open; even ``>= 4`` periodic).
    boundary : {"open", "periodic"}
    rng : numpy Generator, SeedSequence or int
        Source of the insertion order (``rng.permutation(m)``), ignored with ``order``.
    order : array_like of int, shape (m,), optional
        Explicit insertion order (a permutation of the lattice bonds).

    Returns
    -------
    SweepResult

    References
    ----------
    C. Moukarzel and P. M. Duxbury, PRL 75, 4055 (1995); D. J. Jacobs and
    M. F. Thorpe, PRL 75, 4051 (1995); M. E. J. Newman and R. M. Ziff, PRE 64,
    016706 (2001).

    Examples
    --------
    >>> res = sweep(16, rng=1)
    >>> int(res.independent.sum()) == 2 * 16 * 16 - 3   # the full lattice is rigid
    True
    """
    import time

    boundary = _check_boundary(boundary)
    L = check_int("size", size, minimum=2)
    ea, eb, cx, cy, ptr, adj, flag, mode = _sweep_arrays(L, boundary)
    m = len(ea)
    if order is None:
        perm = as_generator(rng, "rng").permutation(m).astype(np.int64)
    else:
        perm = np.asarray(order)
        if (perm.shape != (m,) or perm.dtype.kind not in "iu"
                or not np.array_equal(np.sort(perm), np.arange(m))):
            raise ValueError(f"order must be a permutation of the {m} lattice bonds")
        perm = np.ascontiguousarray(perm, dtype=np.int64)
    t0 = time.perf_counter()
    ind, sb, ss, big, _, _, _, thr = sweep_kernel(L * L, ea, eb, cx, cy, ptr, adj, perm, flag,
                                                   mode, m, True)
    seconds = time.perf_counter() - t0
    if thr < 0:  # pragma: no cover - the full lattice spans / wraps
        raise RuntimeError("the full lattice did not span: kernel error")
    return SweepResult(L, boundary, m, perm, ind, int(thr) + 1, sb, ss, big, seconds)


def sweep_state(size: int, order, n_bonds: int, *, boundary: Boundary = "open") -> dict:
    """State of the sweep after the first ``n_bonds`` insertions of ``order`` (for checks).

    Returns a dict: ``independent`` (n_bonds,) bool, ``labels`` (m,) int64
    (rigid-cluster root of every present bond, -1 absent), ``flags`` and
    ``n_sites`` (per root, see :mod:`isostat.rigidity._sweep`), ``threshold`` (-1: no
    spanning yet).
    """
    boundary = _check_boundary(boundary)
    L = check_int("size", size, minimum=2)
    ea, eb, cx, cy, ptr, adj, flag, mode = _sweep_arrays(L, boundary)
    m = len(ea)
    perm = np.ascontiguousarray(order, dtype=np.int64)
    n_bonds = check_int("n_bonds", n_bonds, minimum=0, maximum=m)
    ind, sb, ss, big, labels, flags, ns, thr = sweep_kernel(L * L, ea, eb, cx, cy, ptr, adj, perm,
                                                             flag, mode, n_bonds, True)
    return {"independent": ind, "labels": labels, "flags": flags, "n_sites": ns,
            "threshold": int(thr), "span_bonds": sb, "span_sites": ss, "largest_bonds": big}


def curve_grid(size: int, boundary: Boundary = "open") -> np.ndarray:
    """Bond counts at which ensemble curves are stored: ``0, Δ, 2Δ, …, m``.

    ``Δ = max(1, L // 16)``: at least ~13 points across the binomial width
    ``sqrt(m p (1-p)) ≈ 0.8 L`` of the canonical convolution.
    """
    m = len(lattice_bonds(size, boundary)[0])
    step = max(1, int(size) // 16)
    grid = np.arange(0, m + 1, step, dtype=np.int64)
    if grid[-1] != m:
        grid = np.append(grid, m)
    return grid


def _on_grid(curve: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Value after ``n`` bonds for each ``n`` in ``grid`` (0 bonds: 0)."""
    out = np.zeros(len(grid), dtype=np.int64)
    sel = grid > 0
    out[sel] = curve[grid[sel] - 1]
    return out


@dataclass(frozen=True)
class SweepTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): one sweep per sample.

    Per-sample fields (exact): ``threshold`` (``n*``, int), ``threshold_fraction``
    (``n*/m``), ``redundant_at_threshold``, ``span_bonds_at_threshold``,
    ``span_sites_at_threshold``.  Summed fields (integer sums over samples, on
    the bond counts of :func:`curve_grid`): ``spanning`` (samples spanning),
    ``span_bonds``, ``span_sites`` (spanning-cluster sizes), ``largest_bonds``,
    ``redundant``.
    """

    size: int
    boundary: str = "open"
    name: str = field(default="rigidity_sweep", init=False)

    per_sample = ("threshold", "threshold_fraction", "redundant_at_threshold",
                  "span_bonds_at_threshold", "span_sites_at_threshold")
    summed = ("spanning", "span_bonds", "span_sites", "largest_bonds", "redundant")

    def __post_init__(self):
        _check_boundary(self.boundary)
        lattice_bonds(self.size, self.boundary)   # validates size

    def params(self) -> dict:
        return {"size": self.size, "boundary": self.boundary}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sweep on one core (about 2 µs per bond, measured at
        L = 256 on an unloaded core), which decides pool versus in-process."""
        return 2e-6 * 3 * self.size ** 2 + 1e-3

    def sample(self, seed) -> dict:
        res = sweep(self.size, boundary=self.boundary, rng=np.random.default_rng(seed))
        grid = curve_grid(self.size, self.boundary)
        red = res.n_redundant()
        k = res.threshold - 1
        return {"threshold": res.threshold, "threshold_fraction": res.threshold_fraction,
                "redundant_at_threshold": int(red[k]),
                "span_bonds_at_threshold": int(res.span_bonds[k]),
                "span_sites_at_threshold": int(res.span_sites[k]),
                "spanning": (grid >= res.threshold).astype(np.int64),
                "span_bonds": _on_grid(res.span_bonds, grid),
                "span_sites": _on_grid(res.span_sites, grid),
                "largest_bonds": _on_grid(res.largest_bonds, grid),
                "redundant": _on_grid(red, grid)}


def _log_binom_pmf(n: np.ndarray, m: int, p: np.ndarray) -> np.ndarray:
    from scipy.special import gammaln, xlog1py, xlogy

    return (gammaln(m + 1) - gammaln(n + 1) - gammaln(m - n + 1)
            + xlogy(n, p) + xlog1py(m - n, -p))


def binomial_weights(m: int, p: float) -> np.ndarray:
    """``B(m, n, p)`` for ``n = 0 … m``, shape (m+1,) (Newman & Ziff 2001, eq. 2)."""
    return np.exp(_log_binom_pmf(np.arange(m + 1, dtype=np.float64), m, np.float64(p)))


#: Half-width of the binomial window in standard deviations: the weight left
#: outside is below exp(-BINOMIAL_WINDOW²/2) ~ 1e-31 per side.
BINOMIAL_WINDOW = 12.0


def canonical(grid: np.ndarray, values: np.ndarray, m: int, p_values) -> np.ndarray:
    """Convolve a microcanonical curve ``Q(n)`` with the binomial: ``Q(p) = Σ_n B(m,n,p) Q(n)``.

    ``values`` is given at the bond counts ``grid`` (ascending, ``0 … m``) and
    linearly interpolated in between (exact when ``grid`` is every ``n``).
    The sum runs over ``n`` within ``BINOMIAL_WINDOW`` standard deviations of
    ``m p``.
    """
    grid = np.asarray(grid, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    out = []
    for p in np.atleast_1d(np.asarray(p_values, dtype=np.float64)):
        half = BINOMIAL_WINDOW * np.sqrt(m * p * (1 - p)) + 2
        lo = int(max(0, np.floor(m * p - half)))
        hi = int(min(m, np.ceil(m * p + half)))
        n = np.arange(lo, hi + 1, dtype=np.float64)
        w = np.exp(_log_binom_pmf(n, m, p))
        out.append(float(w @ np.interp(n, grid, values) / w.sum()))
    return np.array(out)


@dataclass(frozen=True)
class SweepEnsemble:
    """Rigidity percolation of one size from an ensemble of sweeps.

    Attributes
    ----------
    size, samples, seed : int
    boundary : str
    n_lattice_bonds, n_sites : int
    thresholds : ndarray, shape (samples,)
        Per-sample ``p* = n*/m`` (bond fractions).
    grid : ndarray, shape (g,), int64
        Bond counts of the curves.
    spanning_probability : ndarray, shape (g,)
        Fraction of samples spanning after ``grid`` bonds (microcanonical).
    p_inf_bonds, p_inf_sites : ndarray, shape (g,)
        Mean spanning-cluster bonds / ``m`` and sites / ``L²`` (0 when none spans).
    redundant_fraction : ndarray, shape (g,)
        Mean redundant bonds / ``m``.
    mean, width : float
        Mean and standard deviation of the thresholds.
    mean_error, width_error : float
        Their standard errors (``width/sqrt(N)``, ``width/sqrt(2(N-1))``).
    seconds : float
    """

    size: int
    samples: int
    seed: int
    boundary: str
    n_lattice_bonds: int
    n_sites: int
    thresholds: np.ndarray
    grid: np.ndarray
    spanning_probability: np.ndarray
    p_inf_bonds: np.ndarray
    p_inf_sites: np.ndarray
    redundant_fraction: np.ndarray
    mean: float
    width: float
    mean_error: float
    width_error: float
    seconds: float
    data: dict = field(repr=False, compare=False, default_factory=dict)
    ensemble: object = field(repr=False, compare=False, default=None)

    def canonical(self, p_values, quantity: str = "spanning_probability") -> np.ndarray:
        """``quantity`` at fixed bond probability ``p`` (canonical ensemble)."""
        if quantity not in ("spanning_probability", "p_inf_bonds", "p_inf_sites",
                            "redundant_fraction"):
            raise ValueError("quantity must be 'spanning_probability', 'p_inf_bonds', "
                             f"'p_inf_sites' or 'redundant_fraction', got {quantity!r}")
        if quantity == "spanning_probability":
            # exact: Σ_n B(m,n,p) [n >= n*] per sample
            return canonical_spanning(self.data["threshold"], self.n_lattice_bonds, p_values)
        return canonical(self.grid, getattr(self, quantity), self.n_lattice_bonds, p_values)


def sweep_ensemble(size: int, samples: int, seed: int = 0, *, boundary: Boundary = "open",
                   options: EnsembleOptions | None = None, resume_dir=None) -> SweepEnsemble:
    """Run :class:`SweepTask` through :func:`isostat.ensemble.engine.run_ensemble` and summarise.

    Parameters
    ----------
    size, samples, seed : int
    boundary : {"open", "periodic"}
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).
    """
    samples = check_int("samples", samples, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    task = SweepTask(int(size), _check_boundary(boundary))
    res = run_ensemble(task, samples, seed, options=options, resume_dir=resume_dir)
    d = res.data
    m = len(lattice_bonds(task.size, task.boundary)[0])
    n = task.size * task.size
    th = np.asarray(d["threshold_fraction"], dtype=np.float64)
    N = len(th)
    w = float(th.std(ddof=1)) if N > 1 else float("nan")
    return SweepEnsemble(
        size=task.size, samples=N, seed=seed, boundary=task.boundary, n_lattice_bonds=m,
        n_sites=n, thresholds=th, grid=curve_grid(task.size, task.boundary),
        spanning_probability=d["spanning"] / N, p_inf_bonds=d["span_bonds"] / (N * m),
        p_inf_sites=d["span_sites"] / (N * n), redundant_fraction=d["redundant"] / (N * m),
        mean=float(th.mean()), width=w, mean_error=w / np.sqrt(N) if N > 1 else float("nan"),
        width_error=w / np.sqrt(2 * (N - 1)) if N > 1 else float("nan"),
        seconds=res.seconds, data=dict(d), ensemble=res)


@dataclass(frozen=True)
class FiniteSizeScaling:
    """``p_c`` and ``ν`` from the sample thresholds at several sizes.

    Model (Jacobs & Thorpe 1995; standard finite-size scaling): the mean
    threshold ``p_av(L) = p_c + A L^{-1/ν}`` and the width
    ``σ(L) = B L^{-1/ν}``.  ``1/ν`` comes from a weighted least-squares fit of
    ``log σ`` against ``log L``; ``p_c`` and ``A`` from a weighted linear fit
    of ``p_av`` against ``L^{-1/ν}`` with that exponent.  Errors are bootstrap
    standard deviations (the samples of every size resampled, both fits
    redone), so the uncertainty of ``ν`` propagates into ``p_c``.

    Attributes
    ----------
    sizes : ndarray, shape (k,)
    mean, mean_error, width, width_error : ndarray, shape (k,)
    inv_nu, inv_nu_error, nu, nu_error : float
    p_c, p_c_error : float
    amplitude : float
        ``A`` (its sign says from which side ``p_av`` approaches ``p_c``).
    chi2_mean, chi2_width : float
        Weighted residuals of the two fits; ``dof_mean = dof_width = k - 2``.
    dof : int
    trusted : bool
        ``warnings`` is empty: at least 4 sizes (``dof >= 2``; with fewer nothing
        tests the model against corrections to scaling), both fits' chi² p-values
        at least :data:`FSS_MIN_P_VALUE`, ``inv_nu_error / inv_nu`` at most
        :data:`FSS_MAX_INV_NU_RELATIVE_ERROR`, the shift of ``p_c`` without the
        smallest size within :data:`FSS_MAX_SHIFT_SIGMAS` of its bootstrap error,
        and no failed bootstrap resample.
    p_c_without_smallest : float
        The same fit without the smallest size (NaN with fewer than 4 sizes).
    p_c_systematic : float
        ``|p_c - p_c_without_smallest|``: a gauge of the corrections to
        scaling that the statistical ``p_c_error`` does not contain (NaN with
        fewer than 4 sizes).
    p_c_shift_error : float
        Bootstrap standard deviation of ``p_c - p_c_without_smallest`` (the same
        resamples; NaN with fewer than 4 sizes).
    p_chi2_mean, p_chi2_width : float
        chi² upper-tail p-values of the two fits (NaN with two sizes).
    p_c_error_method : str
        How ``p_c_error`` (and ``inv_nu_error``, ``nu_error``) were obtained.
    warnings : tuple of str
        Why the fit is not trusted (empty when it is).
    reference, reference_error : float
        Jacobs & Thorpe: 0.6602 ± 0.0004.
    boundary : str
    """

    sizes: np.ndarray
    mean: np.ndarray
    mean_error: np.ndarray
    width: np.ndarray
    width_error: np.ndarray
    inv_nu: float
    inv_nu_error: float
    nu: float
    nu_error: float
    p_c: float
    p_c_error: float
    amplitude: float
    chi2_mean: float
    chi2_width: float
    dof: int
    trusted: bool
    p_c_without_smallest: float
    p_c_systematic: float
    reference: float
    reference_error: float
    boundary: str
    p_c_shift_error: float = float("nan")
    p_chi2_mean: float = float("nan")
    p_chi2_width: float = float("nan")
    p_c_error_method: str = ""
    warnings: tuple = ()


def _fss_fit(sizes, th):
    """Both finite-size-scaling fits (:func:`isostat.stats.weighted_linear_fit`)."""
    L = np.asarray(sizes, dtype=np.float64)
    N = np.array([len(t) for t in th], dtype=np.float64)
    mu = np.array([t.mean() for t in th])
    sd = np.array([t.std(ddof=1) for t in th])
    mu_e = sd / np.sqrt(N)
    sd_e = sd / np.sqrt(2 * (N - 1))
    width = weighted_linear_fit(np.log(L), np.log(sd), sd_e / sd)
    inv_nu = -width.slope
    mean = weighted_linear_fit(L ** -inv_nu, mu, mu_e)
    dof = len(L) - 2
    # chi² (not per dof): 0 for two sizes, where the lines pass through both points.
    chi_w = width.chi2_dof * dof if dof > 0 else 0.0
    chi_m = mean.chi2_dof * dof if dof > 0 else 0.0
    return mu, mu_e, sd, sd_e, inv_nu, mean.intercept, mean.slope, chi_m, chi_w


def finite_size_scaling(thresholds_by_size: dict, *, boundary: str = "open",
                        bootstrap: int = 400, seed: int = 0) -> FiniteSizeScaling:
    """Fit ``p_c`` and ``ν`` to per-sample thresholds ``{L: array of p*}`` (see the record).

    Parameters
    ----------
    thresholds_by_size : dict of int -> ndarray, shape (N_L,)
        At least two sizes, at least 10 samples each.
    boundary : str
        Recorded only.
    bootstrap : int
        Resamples of the realisations for the errors
        (:func:`isostat.stats.bootstrap_groups`: paired when every size has the same
        number of samples — ensembles of one master seed share their sample seeds —
        independent per size otherwise).
    seed : int
        Seed of the bootstrap.
    """
    sizes = sorted(int(k) for k in thresholds_by_size)
    if len(sizes) < 2:
        raise ValueError(f"thresholds_by_size needs at least two sizes, got {sizes}")
    th = [np.asarray(thresholds_by_size[L], dtype=np.float64) for L in sizes]
    for L, t in zip(sizes, th):
        if t.size < 10:
            raise ValueError(f"size {L} has {t.size} thresholds; at least 10 are needed")
    bootstrap = check_int("bootstrap", bootstrap, minimum=10)
    mu, mu_e, sd, sd_e, inv_nu, pc, amp, chi_m, chi_w = _fss_fit(sizes, th)
    drop = len(sizes) >= 4

    def statistic(*t):
        fit = _fss_fit(sizes, t)
        # ν itself, not only 1/ν: its error from the replicates, not the linearised
        # inv_nu_error / inv_nu² (0.91 of the scatter of 200 replica runs, issue 25)
        nu_b = 1.0 / fit[4] if fit[4] != 0 else np.nan
        if not drop:
            return np.array([fit[4], fit[5], nu_b])
        return np.array([fit[4], fit[5], nu_b, fit[5] - _fss_fit(sizes[1:], t[1:])[5]])

    # Joint bootstrap: each resample refits 1/ν (from the widths) and then p_c with that
    # exponent, so ν's uncertainty and its correlation with p_c propagate.  Validated
    # against independent seeds by benchmarks/validate_errors.py (issue 25).
    bs = bootstrap_groups(statistic, *th, n_boot=bootstrap,
                          seed=check_int("seed", seed, minimum=0))
    inv_nu_err, pc_err, nu_err = float(bs.err[0]), float(bs.err[1]), float(bs.err[2])
    shift_err = float(bs.err[3]) if drop else float("nan")
    paired = len({len(t) for t in th}) == 1
    method = (f"{'paired' if paired else 'per-size'} bootstrap over samples ({bootstrap} "
              "resamples), 1/nu and p_c refitted together in each; standard deviations")
    dof = len(sizes) - 2
    p_m = float(_sps.chi2.sf(chi_m, dof)) if dof > 0 else float("nan")
    p_w = float(_sps.chi2.sf(chi_w, dof)) if dof > 0 else float("nan")
    nu = 1.0 / inv_nu if inv_nu != 0 else float("inf")
    pc_drop = _fss_fit(sizes[1:], th[1:])[5] if drop else float("nan")
    warns = []
    if dof < 2:
        warns.append(f"{len(sizes)} sizes: at least 4 are needed for the fit to test its "
                     f"model against corrections to scaling")
    for name, p in (("mean threshold", p_m), ("width", p_w)):
        if p < FSS_MIN_P_VALUE:
            warns.append(f"the {name} fit's chi2 has p = {p:.3g} < {FSS_MIN_P_VALUE} on {dof} "
                         f"dof: the scaling form does not describe these sizes")
    rel = inv_nu_err / abs(inv_nu) if inv_nu != 0 else float("inf")
    if not rel <= FSS_MAX_INV_NU_RELATIVE_ERROR:
        warns.append(f"1/nu = {inv_nu:.3f} ± {inv_nu_err:.3f} ({100 * rel:.0f} %, above "
                     f"{100 * FSS_MAX_INV_NU_RELATIVE_ERROR:.0f} %): nu is too poorly "
                     f"constrained for the extrapolation of p_c")
    if drop and abs(pc - pc_drop) > FSS_MAX_SHIFT_SIGMAS * shift_err:
        warns.append(f"without the smallest size p_c moves by {pc_drop - pc:+.5f}, "
                     f"{abs(pc - pc_drop) / shift_err:.1f} times its bootstrap error "
                     f"{shift_err:.5f} (above {FSS_MAX_SHIFT_SIGMAS:g}): corrections to "
                     f"scaling")
    if bs.failed > 0:
        warns.append(f"{100 * bs.failed:.1f} % of the bootstrap resamples failed")
    return FiniteSizeScaling(
        sizes=np.array(sizes), mean=mu, mean_error=mu_e, width=sd, width_error=sd_e,
        inv_nu=inv_nu, inv_nu_error=inv_nu_err, nu=nu, nu_error=nu_err,
        p_c=pc, p_c_error=pc_err, amplitude=amp, chi2_mean=chi_m, chi2_width=chi_w, dof=dof,
        trusted=not warns, p_c_without_smallest=pc_drop, p_c_systematic=abs(pc - pc_drop),
        reference=PC_REFERENCE, reference_error=PC_REFERENCE_ERROR,
        boundary=boundary, p_c_shift_error=shift_err, p_chi2_mean=p_m, p_chi2_width=p_w,
        p_c_error_method=method, warnings=tuple(warns))


@dataclass(frozen=True)
class SpanningBackbone:
    """The overconstrained part (backbone) of the spanning rigid cluster at a sample's threshold.

    Attributes
    ----------
    size : int
    boundary : str
    threshold : int
        ``n*`` (bonds present).
    n_lattice_bonds : int
    bonds : ndarray, shape (n*, 2), int64
        Present bonds (insertion order).
    spanning : ndarray, shape (n*,), bool
        Bonds of the spanning cluster.
    backbone : ndarray, shape (n*,), bool
        Spanning-cluster bonds that carry a self-stress (overconstrained).
    backbone_density : float
        ``backbone.sum() / m`` (per lattice bond).
    spanning_density : float
        ``spanning.sum() / m``.
    """

    size: int
    boundary: str
    threshold: int
    n_lattice_bonds: int
    bonds: np.ndarray
    spanning: np.ndarray
    backbone: np.ndarray
    backbone_density: float
    spanning_density: float


def spanning_backbone(size: int, *, boundary: Boundary = "open", rng=0) -> SpanningBackbone:
    """Sweep one sample to its threshold, then find the stressed part of its spanning cluster.

    The spanning cluster is the sweep's (the spanning cluster with most bonds);
    its overconstrained bonds are the union of the Laman circuits
    (:meth:`isostat.rigidity.analysis.RigidityResult.overconstrained_bonds`) of a fresh
    analysis of the ``n*`` present bonds.  Cost: the circuits' total size
    (use ``L <= 128``).
    """
    res = sweep(size, boundary=boundary, rng=rng)
    st = sweep_state(size, res.order, res.threshold, boundary=boundary)
    bonds_all, _ = lattice_bonds(size, boundary)
    sub = res.order[:res.threshold]
    lab = st["labels"][sub]
    flags = st["flags"]
    roots = np.unique(lab)
    if boundary == "open":
        span_roots = roots[(flags[roots] & 3) == 3]
    else:
        span_roots = roots[(flags[roots] & 12) != 0]
    sizes = np.array([(lab == r).sum() for r in span_roots])
    root = span_roots[np.argmax(sizes)]
    spanning = lab == root
    L = res.size
    pos = np.random.default_rng(0).random((L * L, 2))   # generic: the analysis is graph-only
    over = analyze_rigidity(Framework(pos, bonds_all[sub])).overconstrained_bonds()
    bb = spanning & over
    m = res.n_lattice_bonds
    return SpanningBackbone(L, boundary, res.threshold, m, bonds_all[sub], spanning, bb,
                            float(bb.sum() / m), float(spanning.sum() / m))


def _spanning_operator(m: int, lo: int, hi: int, ps: np.ndarray):
    """``(W, tail)`` with ``P(p) = W @ F[lo:hi] + tail`` for any spanning fraction ``F(n)``
    that is 0 below ``lo`` and 1 from ``hi`` on: ``W[i, j] = B(m, lo + j, p_i)``,
    ``tail[i] = P(n >= hi)``."""
    from scipy.special import bdtrc

    n = np.arange(lo, hi, dtype=np.float64)
    return np.exp(_log_binom_pmf(n[None, :], m, ps[:, None])), bdtrc(hi - 1, m, ps)


def _spanning_fraction(n_star_sorted: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``F(n)`` = fraction of samples with ``n* <= n``, for ``n = lo … hi-1``."""
    n = np.arange(lo, hi)
    return np.searchsorted(n_star_sorted, n, side="right") / n_star_sorted.size


def canonical_spanning(n_star, m: int, p_values) -> np.ndarray:
    """Exact canonical spanning probability from per-sample thresholds ``n*``.

    A sample spans at ``n`` bonds iff ``n >= n*``, so
    ``P(p) = Σ_n B(m, n, p) F(n)`` with ``F(n)`` the fraction of samples with
    ``n* <= n`` (Newman & Ziff 2001), shape (len(p_values),).
    """
    ns = np.sort(np.asarray(n_star, dtype=np.int64))
    ps = np.atleast_1d(np.asarray(p_values, dtype=np.float64))
    lo, hi = int(ns[0]), int(ns[-1])
    W, tail = _spanning_operator(m, lo, hi, ps)
    return W @ _spanning_fraction(ns, lo, hi) + tail


@dataclass(frozen=True)
class Crossing:
    """Where two sizes' measured spanning-probability curves cross (if they do).

    Attributes
    ----------
    sizes : tuple of int
    crosses : bool
        The difference of the two canonical curves changes sign inside the
        measured range.
    p, p_error : float
        First sign change (linear interpolation on a 1e-4 grid) and its
        bootstrap standard deviation (NaN when the curves do not cross).
    n_sign_changes : int
        Sign changes in the range (more than one: noise-level crossing).
    bootstrap_fraction : float
        Fraction of bootstrap resamples in which the curves cross.
    p_range : tuple of float
        Measured range: from the larger of the two smallest thresholds to the
        smaller of the two largest.
    """

    sizes: tuple
    crosses: bool
    p: float
    p_error: float
    n_sign_changes: int
    bootstrap_fraction: float
    p_range: tuple


def measured_crossing(a: "SweepEnsemble", b: "SweepEnsemble", *, bootstrap: int = 100,
                      seed: int = 0) -> Crossing:
    """Crossing of the canonical ``P_span(p)`` of two ensembles, only where measured.

    No extrapolation and no fitted model: the curves are the exact binomial
    convolutions of the sample thresholds (:func:`canonical_spanning`); a
    crossing is reported only when their difference changes sign inside the
    range where both sizes have samples (:func:`isostat.stats.curve_crossing`,
    error from a bootstrap over realisations, paired when both ensembles have
    the same number of samples).
    """
    bootstrap = check_int("bootstrap", bootstrap, minimum=0)
    na = np.asarray(a.data["threshold"], dtype=np.int64)
    nb_ = np.asarray(b.data["threshold"], dtype=np.int64)
    lo = max(a.thresholds.min(), b.thresholds.min())
    hi = min(a.thresholds.max(), b.thresholds.max())
    sizes = (a.size, b.size)
    if not hi > lo:
        return Crossing(sizes, False, float("nan"), float("nan"), 0, 0.0, (float(lo), float(hi)))
    grid = np.arange(lo, hi + 1e-4, 1e-4)

    def curve_of(ns_all, m):
        n_lo, n_hi = int(ns_all.min()), int(ns_all.max())
        W, tail = _spanning_operator(m, n_lo, n_hi, grid)

        def curve(ns):
            # Resampled thresholds lie inside [n_lo, n_hi]: the operator stays valid.
            return W @ _spanning_fraction(np.sort(ns), n_lo, n_hi) + tail
        return curve

    c = curve_crossing(grid, curve_of(na, a.n_lattice_bonds), curve_of(nb_, b.n_lattice_bonds),
                       na, nb_, n_boot=max(bootstrap, 2), seed=check_int("seed", seed, minimum=0))
    frac = c.bootstrap_fraction if bootstrap else float("nan")
    err = c.err if bootstrap else float("nan")
    return Crossing(sizes, c.crosses, c.x, err, c.n_sign_changes, frac, (float(lo), float(hi)))


@dataclass(frozen=True)
class BackboneTask:
    """Ensemble task: :func:`spanning_backbone` of one sample (its sweep's own generator).

    Per-sample fields: ``backbone_density`` and ``spanning_density`` (per lattice
    bond) and ``threshold`` (``n*``).
    """

    size: int
    boundary: str = "open"
    name: str = field(default="rigidity_backbone", init=False)

    per_sample = ("backbone_density", "spanning_density", "threshold")
    summed = ()

    def __post_init__(self):
        _check_boundary(self.boundary)
        lattice_bonds(self.size, self.boundary)   # validates size

    def params(self) -> dict:
        return {"size": self.size, "boundary": self.boundary}

    def estimated_sample_seconds(self) -> float:
        """A sweep plus one analysis with circuits: about 3.5e-6 s per bond (25 ms at L = 48)."""
        return 3.5e-6 * 3 * self.size ** 2 + 1e-3

    def sample(self, seed) -> dict:
        sb = spanning_backbone(self.size, boundary=self.boundary, rng=np.random.default_rng(seed))
        return {"backbone_density": sb.backbone_density, "spanning_density": sb.spanning_density,
                "threshold": sb.threshold}


__all__ += ["BackboneTask"]
