"""Finite perturbations of granular contact networks: what breaks and what rearranges.

The paper's title claim (§4.1 "Isostaticity implies instability"): the stress
response of an isostatic network is its displacement field (virtual work,
``f_b = Σ_i w_i δy_i^(b)``), and that field grows exponentially with
distance, so an arbitrarily small extra load somewhere drives some contact far
below into tension: the network must rearrange.  This module applies finite
perturbations and follows them.

* :func:`critical_overload` — for an extra weight ``Δw`` on one site, the
  change ``Δw φ_b`` of every bond force is one top-down stress pass
  (configurations fixed); the **critical overload** ``Δw_c / w`` is the
  smallest ratio ``f_b / (-φ_b)`` over loaded bonds below the site, with the
  depth and position of that bond and the minimum per depth.  Streaming
  (memory O(W)), exact with unit weights (checked, ``exact`` flag).
* :func:`rearrangement_cascade` — apply ``Δw`` and re-solve top-down: every
  site keeps its configuration while its two supports stay compressive,
  otherwise it changes support by the generation rule's own draw
  (``docs/model.md §9``).  Measures the rearranged set.
* :func:`elastic_rearrangement` — the same for overconstrained networks
  (``O_v > 0``), with the elastic solver and a compression-only active set.
* :func:`bond_critical_overload` — the dual reading used by figure 7: the
  smallest single-site overload that makes one *given* bond tensile,
  ``f_b / max_i(-δy_i^(b))``.
* :class:`InstabilityTask` — one sample of both experiments, for
  :func:`isostat.ensemble.engine.run_ensemble`.

Conventions
-----------
Loaded site ``(i0, r0)`` (default: the middle of the top row).  The **depth**
of a bond is ``r0 - r`` with ``r`` the row of its upper site (0 = the loaded
site's own supports).  Lateral offsets are the cone offset ``delta`` of
:func:`isostat.lattice._kernels._cone_delta` halved, i.e. in lattice columns
(``x`` offset / sqrt 3); the response of ``(i0, r0)`` lives where
``|delta| <= depth``.  Overloads are in units of the grain weight ``w``.

References
----------
C. F. Moukarzel (1998), §4.1, eqs. "response", "sum"; model §3, §5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isostat._random import as_generator, as_seed_sequence
from isostat._validate import ResourceEstimate, check_int, check_probability, check_real
from isostat.elastic.framework import Framework
from isostat.elastic.system import bond_force_changes, solve_elastic
from isostat.lattice import _instability_kernels as ik
from isostat.lattice._kernels import _cone_delta, splitmix64, uniform53
from isostat.lattice.geometry import BOND_UNIT_VECTORS, N_BOUNDARY_ROWS, Lattice
from isostat.lattice.network import SUPPORTS, ContactNetwork, generate_network, network_keys
from isostat.stats import mean_sem, weighted_linear_fit

__all__ = [
    "CriticalOverload", "Cascade", "ElasticRearrangement", "InstabilityTask",
    "critical_overload", "rearrangement_cascade", "elastic_rearrangement",
    "bond_critical_overload", "fit_depth_decay", "DepthDecayFit", "estimated_resources",
]

#: Rows whose response exceeds ``2**RESCALE_LOG2`` are divided by a power of two.
RESCALE_LOG2 = 512
#: Force tolerance (units of w, relative to the largest force) of the elastic
#: active-set iteration: a bond is tensile when ``f < -TENSION_TOL * f_max``.
TENSION_TOL = 1e-9
#: A grain whose support changes more often than this in one active-set run
#: (an L <-> R oscillation of a marginal grain) is put on S, its symmetric pair.
MAX_SIDE_FLIPS = 2
#: Cap on active-set iterations, per row of the network.
ACTIVE_SET_ITERATIONS_PER_ROW = 20


def _keys(seed):
    return [np.uint64(k) for k in network_keys(seed)]


def _load_site(width: int, height: int, load_row, load_column) -> tuple[int, int]:
    r0 = height - 1 if load_row is None else check_int("load_row", load_row, N_BOUNDARY_ROWS,
                                                         height - 1)
    i0 = width // 2 if load_column is None else check_int("load_column", load_column, 0,
                                                            width - 1)
    return i0, r0


def _check_common(width, height, p_sym, weight, weight_disorder):
    Lattice(width, height)
    p_sym = check_probability("p_sym", p_sym)
    weight = check_real("weight", weight, minimum=0.0, strict_minimum=True)
    weight_disorder = check_real("weight_disorder", weight_disorder, minimum=0.0, maximum=1.0)
    if weight_disorder >= 1.0:
        raise ValueError(f"weight_disorder must be in [0, 1), got {weight_disorder}")
    return p_sym, weight, weight_disorder


# --------------------------------------------------------------------------- critical overload


@dataclass(frozen=True)
class CriticalOverload:
    """Smallest extra weight on one site that drives a loaded bond below it tensile.

    Attributes
    ----------
    value : float
        ``Δw_c / w = min_b f_b / (-φ_b)`` over bonds with ``f_b > 0`` and ``φ_b < 0``
        (``inf`` if no such bond; may underflow to 0 — use ``log10``).
    log10 : float
        ``log10`` of it (finite even where ``value`` underflows).
    row, column, kind : int
        Upper site and kind (0 D, 1 LL, 2 LR) of the arg-min bond (-1 if none).
    depth : int
        ``load_row - row``.
    lateral : float
        Its lateral offset from the loaded site, in columns (cone offset / 2).
    row_log10 : ndarray, shape (H,)
        Per row ``r``: ``log10`` of the smallest ratio over bonds of row ``r`` (``inf``
        where none, and above the loaded row).
    row_driven : ndarray, shape (H,), int64
        Bonds of row ``r`` with ``φ_b < 0`` (pushed toward tension by the load).
    row_marginal : ndarray, shape (H,), int64
        Of those, bonds with ``f_b == 0``: marginal contacts that any ``Δw > 0`` opens
        (exact ties of the rule with unit weights; they change support continuously,
        the forces do not jump).
    load_row, load_column : int
    exact : bool
        Every addition of the pass was exact (checked by TwoSum) and no rescaling
        happened: then ``value`` is the correctly rounded exact rational and the
        arg-min is exact.
    reaction : float
        Total vertical reaction of the base network on the boundary (= total weight).
    force, response : float
        ``f_b`` and ``φ_b`` of the arg-min bond (``φ_b`` may overflow to -inf at huge depth).
    """

    value: float
    log10: float
    row: int
    column: int
    kind: int
    depth: int
    lateral: float
    row_log10: np.ndarray
    row_driven: np.ndarray
    row_marginal: np.ndarray
    load_row: int
    load_column: int
    exact: bool
    reaction: float
    force: float
    response: float

    @property
    def found(self) -> bool:
        return self.row >= 0

    @property
    def n_marginal(self) -> int:
        return int(self.row_marginal.sum())

    def depth_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """``(depth, log10 Δw_c(depth))`` for depths 0 … load_row - 2 (``inf`` where none)."""
        rows = np.arange(self.load_row, N_BOUNDARY_ROWS - 1, -1)
        return self.load_row - rows, self.row_log10[rows]


def critical_overload(width: int, height: int, *, load_row: int | None = None,
                      load_column: int | None = None, seed=0, p_sym: float = 0.5,
                      weight: float = 1.0, weight_disorder: float = 0.0) -> CriticalOverload:
    """Critical single-site overload of one isostatic realisation (``O_v = 0``), streaming.

    One top-down pass generates the network of :func:`isostat.lattice.network.generate_network`
    (same ``seed``, same configurations) and, below the loaded site, the force
    change ``φ_b`` per unit extra weight on it.  Memory O(W).

    Parameters
    ----------
    width, height : int
        Lattice ``W × H`` (``W >= 2``, ``H >= 3``).
    load_row, load_column : int, optional
        Loaded site; default the top row ``H - 1``, column ``W // 2``.
    seed : int, SeedSequence or Generator
        Realisation (as :func:`isostat.lattice.network.network_keys`).
    p_sym, weight, weight_disorder : float
        Generation parameters (model §3).

    Returns
    -------
    CriticalOverload

    References
    ----------
    Moukarzel (1998) §4.1 (eq. "sum" read as a stress response).

    Examples
    --------
    >>> c = critical_overload(16, 16, seed=3)
    >>> c.exact, c.found, 0 < c.value < 1e3
    (True, True, True)
    """
    p_sym, weight, weight_disorder = _check_common(width, height, p_sym, weight, weight_disorder)
    i0, r0 = _load_site(width, height, load_row, load_column)
    k = _keys(seed)
    H = height
    row_log2 = np.full(H, np.inf)
    row_neg = np.zeros(H, dtype=np.int64)
    row_marg = np.zeros(H, dtype=np.int64)
    bi = np.zeros(4, dtype=np.int64)
    bf = np.zeros(4)
    exact, reaction = ik.critical_overload_stream(width, H, k[0], k[2], p_sym, weight,
                                                  weight_disorder, r0, i0, RESCALE_LOG2,
                                                  row_log2, row_neg, row_marg, bi, bf)
    row, col, kind = int(bi[0]), int(bi[1]), int(bi[2])
    row_log10 = row_log2 * math.log10(2.0)
    if row < 0:
        value, log10, lateral, force, resp = math.inf, math.inf, math.nan, math.nan, math.nan
    else:
        q, e = float(bf[0]), int(bf[1])
        value = math.ldexp(q, -e)
        log10 = math.log10(q) - e * math.log10(2.0)

        lateral = 0.5 * float(_cone_delta(col, row, width, i0, r0))
        force = float(bf[2])
        resp = -float(bf[3]) * 2.0**e if e < 1000 else -math.inf
    return CriticalOverload(value=value, log10=log10, row=row, column=col, kind=kind,
                            depth=(r0 - row) if row >= 0 else -1, lateral=lateral,
                            row_log10=row_log10, row_driven=row_neg, row_marginal=row_marg,
                            load_row=r0, load_column=i0, exact=bool(exact),
                            reaction=float(reaction), force=force, response=resp)


def bond_critical_overload(force, max_negative_response):
    """Smallest single-site overload making a *given* bond tensile (the dual reading).

    By virtue of ``f_b = Σ_i w_i δy_i^(b)``, an extra weight ``Δw`` on site ``i``
    changes ``f_b`` by ``Δw δy_i^(b)``; bond ``b`` goes tensile first under a load on
    the site of most negative ``δy^(b)``, at ``w_c = f_b / max_i(-δy_i^(b))``.

    Parameters
    ----------
    force : array_like
        ``f_b`` per sample (units of w).
    max_negative_response : array_like
        ``max(0, -min_i δy_i^(b))`` per sample (units of the stretch).

    Returns
    -------
    w_c : ndarray
        ``inf`` where no site has ``δy < 0``.
    has : ndarray of bool
        Where some site has ``δy < 0``.
    """
    f = np.asarray(force, dtype=float)
    mn = np.asarray(max_negative_response, dtype=float)
    has = mn > 0
    return np.where(has, f / np.where(has, mn, 1.0), np.inf), has


@dataclass(frozen=True)
class DepthDecayFit:
    """``<log10 Δw_c(depth)> = a - rate · depth`` over a depth window.

    ``rate`` in decades per row, ``rate_err`` its standard error from the
    scatter between samples (the per-depth means are correlated along a
    sample, so the error is from the per-sample slopes: mean ± std/sqrt(n)).
    """

    rate: float
    rate_err: float
    intercept: float
    depth_min: int
    depth_max: int
    samples: int
    depths: np.ndarray = field(repr=False)
    mean_log10: np.ndarray = field(repr=False)
    sem_log10: np.ndarray = field(repr=False)


def fit_depth_decay(row_log10: np.ndarray, load_row: int, depth_min: int = 1,
                    depth_max: int | None = None) -> DepthDecayFit:
    """Exponential decay rate of the per-depth critical overload over samples.

    Parameters
    ----------
    row_log10 : ndarray, shape (n_samples, H)
        :attr:`CriticalOverload.row_log10` of each sample (same loaded row).
    load_row : int
    depth_min, depth_max : int
        Fit window (depth_max default ``load_row - 2``).
    """
    a = np.asarray(row_log10, dtype=float)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError("row_log10 must have shape (n_samples >= 2, H)")
    dmax = load_row - N_BOUNDARY_ROWS if depth_max is None else int(depth_max)
    depths = np.arange(depth_min, dmax + 1)
    if len(depths) < 2:
        raise ValueError("fit window must hold at least two depths")
    v = a[:, load_row - depths]
    v = np.where(np.isfinite(v), v, np.nan)

    # One slope per realisation (the independent unit): their scatter is the error.
    slopes = [weighted_linear_fit(depths, row).slope for row in v]
    _, err, _ = mean_sem(slopes)
    mean = np.nanmean(v, axis=0)
    n = np.sum(np.isfinite(v), axis=0)
    sem = np.nanstd(v, axis=0) / np.sqrt(np.maximum(n, 1))
    fit = weighted_linear_fit(depths, mean)
    return DepthDecayFit(rate=-fit.slope, rate_err=err, intercept=fit.intercept,
                         depth_min=int(depth_min), depth_max=int(dmax), samples=a.shape[0],
                         depths=depths, mean_log10=mean, sem_log10=sem)


# --------------------------------------------------------------------------- cascade (O_v = 0)


@dataclass(frozen=True)
class Cascade:
    """The rearranged set after an overload on one site of an isostatic network.

    Attributes
    ----------
    overload : float
        ``Δw / w``.
    n_rearranged : int
        Sites whose configuration changed.
    depth_reach : int
        Depth (``load_row - r``) of the deepest rearranged site; -1 if none.
    lateral_extent : float
        Largest ``|lateral offset|`` of a rearranged site, in columns; -1 if none.
    row_rearranged : ndarray, shape (H,), int64
        Rearranged sites per row.
    n_loaded, loaded_depth_reach, row_loaded
        The same restricted to sites whose given-up contact was *loaded* (base force
        ``> 0``); the others are marginal grains at an exact tie (unit weights), which
        any ``Δw > 0`` flips.  This is the measure comparable across ``O_v``.
    compressive : bool
        Every bond force of the rearranged network is ``>= 0`` (always, by the
        cone argument of the model document; checked).
    min_force : float
        Smallest bond force of the rearranged network.
    reaction : float
        Its total vertical reaction on the boundary (= total weight + Δw).
    max_force_change : float
        Largest ``|Δf|`` over all bonds.
    network : ContactNetwork or None
        The rearranged network (only with ``store=True``).
    """

    overload: float
    load_row: int
    load_column: int
    n_rearranged: int
    depth_reach: int
    lateral_extent: float
    row_rearranged: np.ndarray
    n_loaded: int
    loaded_depth_reach: int
    row_loaded: np.ndarray
    compressive: bool
    min_force: float
    reaction: float
    max_force_change: float
    network: object = None


def rearrangement_cascade(width: int, height: int, overload: float, *,
                          load_row: int | None = None, load_column: int | None = None, seed=0,
                          p_sym: float = 0.5, weight: float = 1.0, weight_disorder: float = 0.0,
                          store: bool = False) -> Cascade:
    """Rearrangement cascade of an extra weight on one site (``O_v = 0``), streaming.

    Parameters
    ----------
    width, height : int
    overload : float
        Extra weight ``Δw`` in units of ``w``, ``> -weight`` (the loaded grain keeps a
        positive weight; negative values unload it).
    load_row, load_column : int, optional
        Default top row, column ``W // 2``.
    seed, p_sym, weight, weight_disorder
        As :func:`critical_overload` (the base network is the same realisation).
    store : bool
        Also return the rearranged network as a :class:`~isostat.lattice.network.ContactNetwork`
        (full (H, W) arrays; for tests and small systems).

    Returns
    -------
    Cascade

    Examples
    --------
    >>> rearrangement_cascade(16, 16, 1e-12, seed=3, weight_disorder=0.5).n_rearranged
    0
    """
    p_sym, weight, weight_disorder = _check_common(width, height, p_sym, weight, weight_disorder)
    overload = check_real("overload", overload, minimum=-weight * (1 - weight_disorder),
                          strict_minimum=True)
    i0, r0 = _load_site(width, height, load_row, load_column)
    k = _keys(seed)
    H, W = height, width
    row_changed = np.zeros(H, dtype=np.int64)
    row_loaded = np.zeros(H, dtype=np.int64)
    dmin = np.zeros(H, dtype=np.int64)
    dmax = np.zeros(H, dtype=np.int64)
    shape = (H, W) if store else (0, 0)
    config = np.full(shape, 3, dtype=np.uint8)
    forces = np.zeros(shape + (3,))
    weights = np.zeros(shape)
    stats = np.zeros(4)
    ik.cascade_stream(W, H, k[0], k[2], p_sym, weight, weight_disorder, r0, i0,
                      float(overload), row_changed, row_loaded, dmin, dmax, bool(store), config,
                      forces, weights, stats)
    changed_rows = np.flatnonzero(row_changed)
    if len(changed_rows):
        depth = int(r0 - changed_rows.min())
        ext = 0.5 * float(max(np.abs(dmin[changed_rows]).max(), np.abs(dmax[changed_rows]).max()))
    else:
        depth, ext = -1, -1.0
    loaded_rows = np.flatnonzero(row_loaded)
    loaded_depth = int(r0 - loaded_rows.min()) if len(loaded_rows) else -1
    net = None
    if store:
        net = ContactNetwork(Lattice(W, H), config, np.zeros((H, W), dtype=bool), forces,
                             weights, p_sym, 0.0)
    return Cascade(overload=float(overload), load_row=r0, load_column=i0,
                   n_rearranged=int(row_changed.sum()), depth_reach=depth, lateral_extent=ext,
                   row_rearranged=row_changed, n_loaded=int(row_loaded.sum()),
                   loaded_depth_reach=loaded_depth, row_loaded=row_loaded, compressive=bool(stats[0] == 0 and stats[1] >= 0),
                   min_force=float(stats[1]), reaction=float(stats[2]),
                   max_force_change=float(stats[3]), network=net)


# --------------------------------------------------------------------------- elastic (O_v > 0)


@dataclass(frozen=True)
class ElasticRearrangement:
    """Compression-only rearrangement of an overconstrained network (active set).

    Attributes
    ----------
    n_rearranged : int
        Sites whose set of contacts changed (a redundant bond lost counts).
    n_loaded : int
        Sites where a *loaded* contact (``f > 0`` before) opened.  Opening a zero-force
        contact (every redundant bond starts at zero force, model §3 step 4; marginal
        ties) happens at any ``Δw > 0`` wherever the elastic response pulls, and is
        not counted here (as :attr:`Cascade.n_loaded`).
    depth_reach, lateral_extent : int, float
        As :class:`Cascade` over all rearranged sites (-1 if nothing changed).
    loaded_depth_reach, loaded_lateral_extent : int, float
        The same over the loaded openings only.
    iterations : int
        Active-set iterations (elastic solves).
    converged : bool
        Every active bond outside the held grains compressive
        (``f >= -TENSION_TOL f_max``) within the iteration cap.
    max_residual : float
        Largest force imbalance on a free site at the end (units of w).
    min_force : float
        Smallest force on an active bond outside the held grains.
    n_stuck : int
        Marginal grains held on S after oscillating L <-> R (``MAX_SIDE_FLIPS``).
    stuck_tension : float
        Largest tension left on a held grain's bond (units of w; 0 if none).
    active : ndarray, shape (H, W, 3), bool
        Final contacts.
    forces : ndarray, shape (H, W, 3)
        Final forces (0 on inactive bonds).
    trusted : bool
        Every elastic solve of the active set was trusted
        (:attr:`isostat.elastic.system.ElasticSolution.trusted`).
    """

    overload: float
    load_row: int
    load_column: int
    n_rearranged: int
    n_loaded: int
    depth_reach: int
    lateral_extent: float
    loaded_depth_reach: int
    loaded_lateral_extent: float
    iterations: int
    converged: bool
    max_residual: float
    min_force: float
    n_stuck: int
    stuck_tension: float
    active: np.ndarray = field(repr=False)
    forces: np.ndarray = field(repr=False)
    trusted: bool = True


def _net_force(W, H, weights, forces, lower_idx):
    """Net force on every site, shape (H*W, 2): weight + pushes from above - supports."""
    n = W * H
    net = np.zeros((n, 2))
    net[:, 1] -= weights.reshape(-1)
    f = forces.reshape(n, 3)
    for k in range(3):
        fd = f[:, k, None] * BOND_UNIT_VECTORS[k]
        np.add.at(net, lower_idx[:, k], fd)
        net -= fd
    return net


def elastic_rearrangement(network, overload: float, *, load_row: int | None = None,
                          load_column: int | None = None,
                          max_iterations: int | None = None) -> ElasticRearrangement:
    """Rearrangement after an overload, through linear elasticity with a compression-only
    active set (any ``O_v``).

    Rule (``docs/model.md §9``): start from the network's contacts and
    forces (redundant bonds at zero force).  Repeat: (1) solve the linear
    elastic response (all bonds ``k = 1``, rows 0–1 fixed) to the current force
    imbalance, add it to the forces; (2) if no active bond is tensile, stop;
    (3) otherwise, in the **topmost** row holding tensile bonds, open them all;
    a site left with fewer than two contacts takes the configuration its own
    generation draw picks among those not containing a bond just opened: S if
    ``u < p_S``, else R/L by the sign of the horizontal force on it (coin on a
    tie), else the first allowed of S, L, R; a new contact starts at zero
    force (it touches with zero mismatch).  A grain changed more than
    ``MAX_SIDE_FLIPS`` times (a marginal grain oscillating L <-> R) is held on S
    and excluded from further opening; how many and the tension left on them
    are reported (``n_stuck``, ``stuck_tension``): the compression-only
    constraint is then met everywhere except on those grains.  Top-down opening makes the result
    equal the isostatic cascade at ``O_v = 0``.

    Parameters
    ----------
    network : ContactNetwork
        Generated (so the keys give each site's draw).
    overload : float
        ``Δw / w`` (> -w).
    load_row, load_column : int, optional
    max_iterations : int, optional
        Default ``ACTIVE_SET_ITERATIONS_PER_ROW * H``.

    Returns
    -------
    ElasticRearrangement
    """
    W, H = network.width, network.height
    i0, r0 = _load_site(W, H, load_row, load_column)
    overload = check_real("overload", overload, minimum=-float(network.weights[r0, i0]),
                          strict_minimum=True)
    if network.keys is None:
        raise ValueError("network must be generated (its keys give each site's draw)")
    p_sym = network.p_sym
    if max_iterations is None:
        max_iterations = ACTIVE_SET_ITERATIONS_PER_ROW * H
    n = W * H
    lower = np.zeros((H, W, 3), dtype=np.int64)
    lower[N_BOUNDARY_ROWS:] = network.lattice.lower_neighbour_indices()
    lower = lower.reshape(n, 3)
    active0 = network.has_bond()
    active = active0.copy()
    forces = np.where(active, network.forces, 0.0)
    weights = network.weights.copy()
    weights[r0, i0] += overload
    positions = network.lattice.positions()
    fixed = np.zeros(n, dtype=bool)
    fixed[:N_BOUNDARY_ROWS * W] = True
    trusted = True
    key_config = np.uint64(network.keys[0])
    flips = np.zeros((H, W), dtype=np.int64)
    stuck = np.zeros((H, W), dtype=bool)
    iterations = 0
    converged = False
    while iterations < max_iterations:
        iterations += 1
        site, kind = np.nonzero(active.reshape(n, 3))
        lo = lower[site, kind]
        # the active contacts as a framework (bars upper site -> lower neighbour, k = 1);
        # the elastic response to the force imbalance through the one elastic solve
        fw = Framework(positions, np.column_stack([site, lo]), fixed=fixed,
                       period_x=network.lattice.period_x)
        sol = solve_elastic(fw, loads=_net_force(W, H, weights, forces, lower),
                            method="direct")
        trusted &= bool(sol.trusted)
        df = bond_force_changes(fw, sol.displacements)
        f = forces.reshape(n, 3)
        f[site, kind] += df
        fmax = float(np.abs(forces).max(initial=1.0))
        tensile = active & (forces < -TENSION_TOL * fmax) & ~stuck[:, :, None]
        if not tensile.any():
            converged = True
            break
        r_top = int(np.flatnonzero(tensile.any(axis=(1, 2))).max())
        row_t = tensile[r_top]
        for i in np.flatnonzero(row_t.any(axis=1)):
            bad = row_t[i]
            active[r_top, i] &= ~bad
            forces[r_top, i][bad] = 0.0
            if active[r_top, i].sum() >= 2:
                continue
            s = r_top * W + i
            h = np.uint64(splitmix64(key_config, np.uint64(s)))
            # Horizontal force on the site: weight + pushes from the bonds above.
            fx = _net_force_site(W, H, weights, forces, lower, r_top, i)
            allowed = [c for c in range(3) if not (SUPPORTS[c] & bad).any()]
            flips[r_top, i] += 1
            if flips[r_top, i] > MAX_SIDE_FLIPS:
                # L <-> R oscillation of a marginal grain (zero-force side contact,
                # pulled by the elastic response both ways): held on S, reported.
                c = 0
                stuck[r_top, i] = True
            elif uniform53(h) < p_sym and 0 in allowed:
                c = 0
            else:
                side = 2 if fx > 0 else (1 if fx < 0 else (2 if int(h) & 1 else 1))
                c = side if side in allowed else (allowed[0] if allowed else 0)
            active[r_top, i] = SUPPORTS[c] | active[r_top, i]
    net = _net_force(W, H, weights, forces, lower)[N_BOUNDARY_ROWS * W:]
    changed = (active != active0).any(axis=2)
    changed[:N_BOUNDARY_ROWS] = False
    # A loaded contact (f > 0 before) opened.  Opening a zero-force contact (every
    # redundant bond, a marginal tie) happens at any Δw > 0 and is not counted here.
    opened_loaded = active0 & ~active & (network.forces > 0)
    cfg_changed = opened_loaded.any(axis=2)
    cfg_changed[:N_BOUNDARY_ROWS] = False
    rs, is_ = np.nonzero(cfg_changed)
    if len(rs):
        s_depth = int(r0 - rs.min())
        s_ext = 0.5 * max(abs(int(_cone_delta(int(i), int(r), W, i0, r0)))
                          for r, i in zip(rs, is_))
    else:
        s_depth, s_ext = -1, -1.0
    held = active & stuck[:, :, None]
    stuck_tension = float(max(0.0, -forces[held].min(initial=0.0)))
    free_active = active & ~stuck[:, :, None]
    rr, ii = np.nonzero(changed)
    if len(rr):
        depth = int(r0 - rr.min())
        ext = 0.5 * max(abs(int(_cone_delta(int(i), int(r), W, i0, r0))) for r, i in zip(rr, ii))
    else:
        depth, ext = -1, -1.0
    return ElasticRearrangement(
        overload=float(overload), load_row=r0, load_column=i0, n_rearranged=int(changed.sum()),
        n_loaded=int(cfg_changed.sum()), depth_reach=depth, lateral_extent=float(ext),
        loaded_depth_reach=s_depth, loaded_lateral_extent=float(s_ext),
        iterations=iterations, converged=converged,
        max_residual=float(np.abs(net).max(initial=0.0)),
        min_force=float(forces[free_active].min(initial=0.0)), n_stuck=int(stuck.sum()),
        stuck_tension=stuck_tension, active=active, forces=forces, trusted=trusted)


def _net_force_site(W, H, weights, forces, lower, r, i) -> float:
    """Horizontal force ``F_x`` on site (i, r) from its weight and the bonds above it."""
    s = r * W + i
    fx = 0.0
    f = forces.reshape(W * H, 3)
    for k in range(3):
        up = np.flatnonzero(lower[:, k] == s)
        up = up[up >= N_BOUNDARY_ROWS * W]
        fx += float(f[up, k].sum()) * BOND_UNIT_VECTORS[k, 0]
    return fx


# --------------------------------------------------------------------------- resources

#: ``O_v = 0`` (streaming): bytes per column (two rings of 3 x 3 x W doubles) and per row
#: (the per-row minima, counts and cascade extents: seven 8-byte arrays of length H).
STREAM_BYTES_PER_COLUMN = 2 * 9 * 8
STREAM_BYTES_PER_ROW = 7 * 8
#: ``O_v > 0``: the full network (measured 184 B per site by ``isostat network``), the
#: elastic system's sparse matrix (~2 dofs, ~18 nonzeros each, 12 B) and its factor.
FULL_BYTES_PER_SITE = 184 + 2 * 18 * 12
#: Wall seconds per site and sample (critical pass + cascade, ``O_v = 0``), measured on the
#: shared 2-core development machine (``--workers 1``, ~1.1 s start-up subtracted): 2000 x 2000
#: x 4 samples 2.8 s (1.75e-7), 10 x 10^7 x 4: 40.5 s (1.0e-7); small sizes are dominated by
#: the start-up (512 x 512 x 4: 0.56 s) -> 1.75e-7 s per site and sample, the larger rate.
STREAM_SECONDS_PER_SITE = 1.75e-7
#: ``O_v > 0``: a sparse factorisation per active-set iteration (~n log n); measured 32 x 32
#: x 4 samples at O_v = 0.1: 1.65 s (0.41 s a sample) -> 4e-5 s per site and log2(sites).
FULL_SECONDS_PER_SITE_LOG2 = 4.0e-5


def estimated_resources(width: int, height: int, samples: int = 1, *,
                        ov: float = 0.0) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds, one core) of ``samples`` runs of
    :class:`InstabilityTask` on a ``width`` x ``height`` network, before any work.

    >>> estimated_resources(10**5, 10**5, 10).seconds > 3600
    True
    """
    W, H, n = max(int(width), 1), max(int(height), 1), max(int(samples), 1)
    sites = float(W) * float(H)
    per_sample = 11 * 8 * n                         # the ensemble's per-sample fields
    if ov == 0.0:
        nbytes = STREAM_BYTES_PER_COLUMN * W + STREAM_BYTES_PER_ROW * H + per_sample
        seconds = STREAM_SECONDS_PER_SITE * sites * n
    else:
        dofs = 2.0 * sites
        factor = 12.0 * 4.0 * dofs * math.log2(max(dofs, 2.0))
        nbytes = FULL_BYTES_PER_SITE * sites + factor + per_sample
        seconds = FULL_SECONDS_PER_SITE_LOG2 * sites * math.log2(max(sites, 2.0)) * n
    return ResourceEstimate(float(nbytes), float(seconds))


# --------------------------------------------------------------------------- ensemble task


@dataclass(frozen=True)
class InstabilityTask:
    """One sample: critical overload of the top-middle site and the cascade of ``overload``.

    ``ov == 0``: streaming kernels (any size).  ``ov > 0``: the network is generated
    in full and the cascade goes through :func:`elastic_rearrangement` (small sizes);
    the critical overload is then that of the isostatic network with the same draws
    (the ``O_v = 0`` realisation of the same seed), stated in ``ov_note``.

    Per-sample fields: ``log10_critical``, ``critical_depth``, ``critical_lateral``,
    ``n_marginal``, ``rearranged_sites``, ``rearranged_depth``, ``rearranged_extent``,
    ``loaded_sites``, ``loaded_depth`` (sites where a loaded contact opened, see
    :attr:`Cascade.n_loaded`),
    ``exact``, ``converged``; and ``row_log10_critical`` (per-depth minimum, shape
    (H,)) when ``profile``.  ``critical=False`` skips the critical-overload pass (its
    fields are then NaN / -1 / False), for sweeps over several overloads.
    """

    width: int
    height: int
    overload: float
    ov: float = 0.0
    p_sym: float = 0.5
    load_row: int | None = None
    profile: bool = False
    critical: bool = True
    name: str = field(default="instability", init=False)

    summed = ()

    @property
    def per_sample(self) -> tuple:
        base = ("log10_critical", "critical_depth", "critical_lateral", "n_marginal",
                "rearranged_sites", "rearranged_depth", "rearranged_extent", "loaded_sites",
                "loaded_depth", "exact", "converged")
        return base + (("row_log10_critical",) if self.profile else ())

    def __post_init__(self) -> None:
        Lattice(self.width, self.height)
        check_real("overload", self.overload, minimum=-1.0, strict_minimum=True)
        check_probability("ov", self.ov)
        check_probability("p_sym", self.p_sym)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "overload": self.overload,
                "ov": self.ov, "p_sym": self.p_sym, "load_row": self.load_row,
                "profile": self.profile, "critical": self.critical}

    def sample(self, seed) -> dict:
        ss = as_seed_sequence(seed)
        if self.critical or self.profile:
            c = critical_overload(self.width, self.height, load_row=self.load_row,
                                  p_sym=self.p_sym, seed=as_generator(ss))
            out = {"log10_critical": c.log10, "critical_depth": c.depth,
                   "critical_lateral": c.lateral, "n_marginal": c.n_marginal, "exact": c.exact}
            if self.profile:
                out["row_log10_critical"] = c.row_log10
        else:
            out = {"log10_critical": math.nan, "critical_depth": -1, "critical_lateral": math.nan,
                   "n_marginal": -1, "exact": False}
        if self.ov == 0.0:
            cas = rearrangement_cascade(self.width, self.height, self.overload,
                                        load_row=self.load_row, p_sym=self.p_sym,
                                        seed=as_generator(ss))
            out.update(rearranged_sites=cas.n_rearranged, rearranged_depth=cas.depth_reach,
                       rearranged_extent=cas.lateral_extent, loaded_sites=cas.n_loaded,
                       loaded_depth=cas.loaded_depth_reach, converged=cas.compressive)
        else:
            net = generate_network(self.width, self.height, ov=self.ov, p_sym=self.p_sym,
                                   seed=as_generator(ss))
            er = elastic_rearrangement(net, self.overload, load_row=self.load_row)
            out.update(rearranged_sites=er.n_rearranged, rearranged_depth=er.depth_reach,
                       rearranged_extent=er.lateral_extent, loaded_sites=er.n_loaded,
                       loaded_depth=er.loaded_depth_reach, converged=er.converged)
        return out
