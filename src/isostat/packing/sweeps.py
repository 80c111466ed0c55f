"""Experiments on packings: stiffness sweeps, the excess-contact scaling fit, seven disks.

References
----------
C. F. Moukarzel (1998), §2.1, Figs. "packs" and "degenerate"; C. S. O'Hern et al.,
Phys. Rev. E 68, 011306 (2003).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import brentq

from isostat._random import int_seed
from isostat._validate import check_int, check_real
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.packing import _kernels as _kern
from isostat.packing.contacts import (ContactTotals, contact_framework, count_contacts,
                                      find_contacts, force_decomposition, packing_susceptibility,
                                      rigidity_of_packing, self_stress_count)
from isostat.packing.gravity import (DEFAULT_FORCE_TOL, DEFAULT_MAX_STEPS, _fire, generate_packing,
                                     relax_packing)
from isostat.stats import bootstrap, weighted_linear_fit

__all__ = [
    "JAMMING_EXPONENT", "SweepPoint", "StiffnessSweep", "ExcessScalingFit", "stiffness_sweep",
    "fit_excess_scaling", "degenerate_outer_radius", "SevenDiskRecord", "seven_disk_cluster",
    "seven_disk_example", "EXACT_RIGIDITY_MAX_GRAINS", "StiffnessSweepTask",
    "sweep_from_ensemble", "SuperpositionDetailTask", "ROUNDING_SHARE", "fit_excess_matrix",
]

#: Literature exponent for harmonic contacts: ``z - z_iso ~ (p / k)^{1/2}`` (O'Hern et al. 2003).
JAMMING_EXPONENT = 0.5
#: stiffness_sweep records the exact-rank rigidity verdict up to this many grains (the
#: modular elimination costs ~1.6 s at 1000 grains, ~4x per doubling).
EXACT_RIGIDITY_MAX_GRAINS = 1000


# ----------------------------------------------------------------------------- sweep

@dataclass(frozen=True)
class SweepPoint(ContactTotals):
    """One packing of a stiffness sweep: its :class:`ContactTotals` (the count fields,
    declared there) and the sweep's own fields below.

    ``rattlers`` is the number of rattlers (:attr:`ContactCount.n_rattlers`);
    ``load_ratio = w / (k d) = 1 / k``; ``excess_coordination`` is ``Δz``
    (see :class:`ContactCount`); ``self_stress_fraction`` is ``|f^s| / |f|``
    (:func:`force_decomposition`), ``susceptibility`` the ``D`` of
    :func:`packing_susceptibility` (NaN when not computed); ``stable`` is
    :attr:`Packing.is_stable`.  ``self_stresses`` and ``rigidity_isostatic`` are the
    exact-rank verdict of :func:`rigidity_of_packing` (``-1`` and False when the
    packing has more than ``EXACT_RIGIDITY_MAX_GRAINS`` grains).
    """

    seed: int
    stiffness: float
    load_ratio: float
    rattlers: int
    max_force_residual: float
    converged: bool
    stable: bool
    steps: int
    self_stress_fraction: float
    susceptibility: float
    self_stresses: int = -1
    rigidity_isostatic: bool = False


@dataclass(frozen=True)
class ExcessScalingFit:
    """Power-law fit ``Δz = A (w / (k d))^β`` over the non-isostatic points.

    Attributes
    ----------
    exponent, exponent_err : float
        ``β`` and its standard error (bootstrap over seeds).
    prefactor : float
        ``A``.
    load_ratios : ndarray
        Control-parameter values used in the fit (``1/k``, or ``<δ>/d`` when
        fitted against the mean overlap).
    mean_excess_coordination, sem_excess_coordination : ndarray
        Seed-averaged ``Δz`` and its standard error at those values.
    literature_exponent : float
        ``1/2`` (O'Hern et al. 2003: ``z - z_iso ~ (p/k)^{1/2}``, harmonic).
    deviation_sigma : float
        ``|β - 1/2| / exponent_err``.
    """

    exponent: float
    exponent_err: float
    prefactor: float
    load_ratios: np.ndarray
    mean_excess_coordination: np.ndarray
    sem_excess_coordination: np.ndarray
    literature_exponent: float
    deviation_sigma: float


@dataclass(frozen=True)
class StiffnessSweep:
    """All packings of a sweep (``points``, seed-major, stiffness ascending) and the fit."""

    points: tuple
    fit: ExcessScalingFit | None

    def column(self, name: str) -> np.ndarray:
        """One field of every point as an array, e.g. ``sweep.column("excess_contacts")``."""
        return np.array([getattr(p, name) for p in self.points])


def _check_sweep_fields(task) -> None:
    """Validate a stiffness-sweep task's ``n_grains`` and ``stiffnesses`` (sorted, distinct)."""
    ks = np.unique(np.asarray(task.stiffnesses, dtype=np.float64).ravel())
    if ks.size < 2 or np.any(~np.isfinite(ks)) or np.any(ks <= 0) or ks.max() > 1e10:
        raise ValueError("stiffnesses must hold >= 2 distinct finite values in (0, 1e10]")
    object.__setattr__(task, "stiffnesses", tuple(float(k) for k in ks))
    check_int("n_grains", task.n_grains, minimum=2)


@dataclass(frozen=True)
class StiffnessSweepTask:
    """One ensemble sample of :func:`stiffness_sweep`: a packing deposited at the smallest
    stiffness and stiffened quasi-statically through ``stiffnesses`` (ascending).

    The packing seed is drawn from the sample's SeedSequence (the ensemble's one seeding
    scheme); per-sample fields are arrays over the stiffnesses (the :class:`SweepPoint`
    fields), plus ``seed`` (the packing seed, a scalar).
    """

    n_grains: int
    stiffnesses: tuple
    polydispersity: float = 0.1
    width: float | None = None
    force_tol: float = DEFAULT_FORCE_TOL
    decompose: bool = True
    susceptibility: bool = False
    name: str = field(default="stiffness_sweep", init=False)

    per_sample = ("seed", "rattlers", "contacts", "maxwell_count", "excess_contacts",
                  "excess_coordination", "weak_contacts", "mean_overlap", "max_overlap",
                  "max_force_residual", "converged", "stable", "steps", "self_stress_fraction",
                  "susceptibility", "self_stresses", "rigidity_isostatic")
    summed = ()

    def __post_init__(self) -> None:
        _check_sweep_fields(self)

    def params(self) -> dict:
        return {"n_grains": self.n_grains, "stiffnesses": list(self.stiffnesses),
                "polydispersity": self.polydispersity, "width": self.width,
                "force_tol": self.force_tol, "decompose": self.decompose,
                "susceptibility": self.susceptibility}

    def packing_seed(self, seed) -> int:
        """The packing seed of a sample (an int for :func:`generate_packing`)."""
        return int_seed(seed)

    def points(self, seed) -> list:
        """The :class:`SweepPoint` of every stiffness for one sample."""
        pseed = self.packing_seed(seed)
        out, pack = [], None
        for k in self.stiffnesses:
            pack = (generate_packing(self.n_grains, stiffness=k,
                                     polydispersity=self.polydispersity, width=self.width,
                                     seed=pseed, force_tol=self.force_tol)
                    if pack is None else relax_packing(pack, k, force_tol=self.force_tol))
            cc = count_contacts(pack)
            frac = (force_decomposition(pack, scales=[1.0]).self_stress_fraction
                    if self.decompose else float("nan"))
            chi = float("nan")
            if self.susceptibility:
                resp = packing_susceptibility(pack)
                # an untrusted elastic solve is recorded as NaN, never as a number
                chi = resp.susceptibility if resp.trusted else float("nan")
            rig = (rigidity_of_packing(pack) if self.n_grains <= EXACT_RIGIDITY_MAX_GRAINS
                   else None)
            out.append(SweepPoint(
                seed=pseed, stiffness=float(k), load_ratio=1.0 / float(k),
                n_grains=self.n_grains, rattlers=cc.n_rattlers, contacts=cc.contacts,
                maxwell_count=cc.maxwell_count, excess_contacts=cc.excess_contacts,
                excess_coordination=cc.excess_coordination, weak_contacts=cc.weak_contacts,
                mean_overlap=cc.mean_overlap, max_overlap=cc.max_overlap,
                max_force_residual=pack.max_force_residual, converged=pack.converged,
                stable=pack.is_stable, steps=pack.steps, self_stress_fraction=frac,
                susceptibility=chi,
                self_stresses=-1 if rig is None else rig.n_redundant,
                rigidity_isostatic=False if rig is None else bool(rig.isostatic)))
        return out

    def sample(self, seed) -> dict:
        pts = self.points(seed)
        res = {name: np.array([getattr(p, name) for p in pts])
               for name in self.per_sample if name != "seed"}
        res["seed"] = pts[0].seed
        return res


def stiffness_sweep(n_grains: int, stiffnesses, *, seeds=range(4), polydispersity: float = 0.1,
                    width: float | None = None, force_tol: float = DEFAULT_FORCE_TOL,
                    decompose: bool = True, susceptibility: bool = False,
                    min_excess: float = 1.0, seed: int = 0,
                    options: EnsembleOptions | None = None, resume_dir=None) -> StiffnessSweep:
    """Excess contacts versus the load-to-stiffness ratio, by stiffness continuation.

    Each sample is one packing deposited at the smallest stiffness and then
    quasi-statically stiffened through ``stiffnesses`` (ascending), re-relaxed
    at each value (:func:`relax_packing`): a :class:`StiffnessSweepTask` run by
    :func:`isostat.ensemble.engine.run_ensemble`.

    Parameters
    ----------
    n_grains : int
    stiffnesses : array_like
        Contact stiffnesses ``k`` (units ``w/d``), at least 2 distinct values.
    seeds : int or iterable
        The number of packings (an iterable: its length; kept for the former signature,
        which took the packing seeds themselves).  Packing seeds now come from the
        ensemble's one seeding scheme: sample ``j`` of master ``seed`` gets
        ``SeedSequence(seed, spawn_key=(j,))``; :attr:`SweepPoint.seed` records the
        packing seed it drew.
    polydispersity, width, force_tol
        As in :func:`generate_packing`.
    decompose : bool
        Also record ``|f^s| / |f|`` (:func:`force_decomposition`).
    susceptibility : bool
        Also record ``D`` (:func:`packing_susceptibility`).
    min_excess : float
        Fit only stiffnesses whose seed-mean excess contacts is >= this.
    seed : int
        Master seed of the ensemble.
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).

    Returns
    -------
    StiffnessSweep
    """
    samples = seeds if isinstance(seeds, (int, np.integer)) else len(list(seeds))
    samples = check_int("seeds", samples, minimum=1) if samples else 0
    if not samples:
        raise ValueError("seeds must not be empty")
    task = StiffnessSweepTask(n_grains=n_grains, stiffnesses=tuple(np.atleast_1d(
        np.asarray(stiffnesses, dtype=np.float64))), polydispersity=polydispersity, width=width,
        force_tol=force_tol, decompose=decompose, susceptibility=susceptibility)
    res = run_ensemble(task, samples, check_int("seed", seed, minimum=0),
                       options=options, resume_dir=resume_dir)
    return sweep_from_ensemble(res, min_excess=min_excess)


def sweep_from_ensemble(result, *, min_excess: float = 1.0) -> StiffnessSweep:
    """The :class:`StiffnessSweep` (points seed-major, stiffness ascending, and the fit) of a
    :class:`StiffnessSweepTask` ensemble result."""
    task, d = result.task, result.data
    names = [f.name for f in SweepPoint.__dataclass_fields__.values()]
    points = []
    for s in range(result.samples):
        for c, k in enumerate(task.stiffnesses):
            row = {"seed": int(d["seed"][s]), "stiffness": float(k), "load_ratio": 1.0 / k,
                   "n_grains": task.n_grains}
            for name in names:
                if name not in row:
                    v = d[name][s, c]
                    row[name] = v.item() if hasattr(v, "item") else v
            points.append(SweepPoint(**row))
    sweep = StiffnessSweep(points=tuple(points), fit=None)
    try:
        fit = fit_excess_scaling(sweep, min_excess=min_excess)
    except ValueError:
        fit = None
    return StiffnessSweep(points=tuple(points), fit=fit)


def _loglog_fit(x, y):
    """``y = A x^β`` by least squares of ``log y`` on ``log x`` (:func:`isostat.stats.
    weighted_linear_fit`, equal weights): ``(β, A)``."""
    f = weighted_linear_fit(np.log(x), np.log(y))
    return f.slope, math.exp(f.intercept)


def fit_excess_scaling(sweep: StiffnessSweep, *, min_excess: float = 1.0,
                       control: Literal["load_ratio", "mean_overlap"] = "load_ratio",
                       n_bootstrap: int = 500, seed: int = 0) -> ExcessScalingFit:
    """Fit ``Δz ∝ x^β`` on the stiffnesses whose mean excess is >= ``min_excess``.

    ``x`` is the control parameter ``w/(k d) = 1/k`` (``control="load_ratio"``)
    or the seed-mean contact overlap ``<δ>/d`` (``"mean_overlap"``, the
    analogue of ``p/k`` in jamming).  Least squares of ``log Δz`` on ``log x``
    for the seed means; the error is :func:`isostat.stats.bootstrap` over the packings
    (``n_bootstrap`` resamples).

    Raises
    ------
    ValueError
        Fewer than 3 stiffnesses qualify.
    """
    min_excess = check_real("min_excess", min_excess, 0.0, strict_minimum=True)
    if control not in ("load_ratio", "mean_overlap"):
        raise ValueError(f"control must be load_ratio or mean_overlap, got {control!r}")
    pts = sweep.points
    seeds = sorted({p.seed for p in pts})
    ks = sorted({p.stiffness for p in pts})
    dz = np.full((len(seeds), len(ks)), np.nan)
    ex = np.full((len(seeds), len(ks)), np.nan)
    ov = np.full((len(seeds), len(ks)), np.nan)
    for p in pts:
        a, b = seeds.index(p.seed), ks.index(p.stiffness)
        dz[a, b] = p.excess_coordination
        ex[a, b] = p.excess_contacts
        ov[a, b] = p.mean_overlap
    return fit_excess_matrix(np.array(ks), dz, ex, ov, min_excess=min_excess, control=control,
                             n_bootstrap=n_bootstrap, seed=seed)


def fit_excess_matrix(stiffness, excess_coordination, excess_contacts, mean_overlap, *,
                      min_excess: float = 1.0,
                      control: Literal["load_ratio", "mean_overlap"] = "load_ratio",
                      n_bootstrap: int = 500, seed: int = 0, columns=None) -> ExcessScalingFit:
    """:func:`fit_excess_scaling` on arrays of shape (packings, stiffnesses).

    ``columns`` (indices or a boolean mask) restricts the fit to some stiffnesses (e.g. one
    half of the window) before the ``min_excess`` selection.
    """
    min_excess = check_real("min_excess", min_excess, 0.0, strict_minimum=True)
    if control not in ("load_ratio", "mean_overlap"):
        raise ValueError(f"control must be load_ratio or mean_overlap, got {control!r}")
    ks = np.asarray(stiffness, dtype=float)
    dz = np.asarray(excess_coordination, dtype=float)
    ex = np.asarray(excess_contacts, dtype=float)
    ov = np.asarray(mean_overlap, dtype=float)
    use = np.nanmean(ex, axis=0) >= min_excess
    if columns is not None:
        pick = np.zeros(len(ks), dtype=bool)
        pick[np.asarray(columns)] = True
        use &= pick
    if use.sum() < 3:
        raise ValueError(f"need >= 3 stiffnesses with mean excess >= {min_excess}, got {use.sum()}")
    n = dz.shape[0]
    x = 1.0 / ks[use] if control == "load_ratio" else np.nanmean(ov[:, use], axis=0)
    d = dz[:, use]
    mean = np.nanmean(d, axis=0)
    sem = (np.nanstd(d, axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.zeros_like(mean))
    beta, pref = _loglog_fit(x, mean)

    def slope(rows):
        m = np.nanmean(rows, axis=0)
        return _loglog_fit(x, m)[0] if np.all(m > 0) else float("nan")

    err = float(bootstrap(slope, d, n_boot=n_bootstrap, seed=seed).err) if n > 1 \
        else float("nan")
    return ExcessScalingFit(exponent=float(beta), exponent_err=err, prefactor=float(pref),
                            load_ratios=x, mean_excess_coordination=mean,
                            sem_excess_coordination=sem, literature_exponent=JAMMING_EXPONENT,
                            deviation_sigma=float(abs(beta - JAMMING_EXPONENT) / err)
                            if err == err and err > 0 else float("nan"))


# ----------------------------------------------------------------------------- 7 disks

def _ring_angle(r0, ra, rb):
    # angle at the central disk between tangent outer disks a and b (law of cosines)
    A, B, C = r0 + ra, r0 + rb, ra + rb
    return math.acos((A * A + B * B - C * C) / (2 * A * B))


def degenerate_outer_radius(central_radius: float, outer_radii, index: int = 1) -> float:
    """The radius of outer disk ``index`` that closes the hexagonal ring exactly.

    Six outer disks around a central one, each tangent to the centre and to
    its two ring neighbours, fit only if the six angles at the centre add up
    to ``2π``: one condition on the seven radii (Fig. "degenerate" a).

    Parameters
    ----------
    central_radius : float
    outer_radii : array_like, shape (6,)
        Outer radii in ring order; entry ``index`` is ignored (solved for).
    index : int
        Which outer disk is tuned, 0…5.
    """
    r0 = check_real("central_radius", central_radius, 0.0, strict_minimum=True)
    r = np.asarray(outer_radii, dtype=np.float64).copy()
    if r.shape != (6,) or np.any(r <= 0):
        raise ValueError("outer_radii must be 6 numbers > 0")
    index = check_int("index", index, 0, 5)

    def gap(x):
        r[index] = x
        return sum(_ring_angle(r0, r[a], r[(a + 1) % 6]) for a in range(6)) - 2 * math.pi

    lo, hi = 1e-6 * r0, 1e3 * r0
    if gap(lo) * gap(hi) > 0:
        raise ValueError("no radius closes the ring for these radii")
    return float(brentq(gap, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps))


def seven_disk_cluster(central_radius: float, outer_radii) -> np.ndarray:
    """Positions (7, 2) of the tangent cluster: centre at the origin, then outer disks in
    ring order, each tangent to the centre and to its predecessor (the ring closes
    exactly only for :func:`degenerate_outer_radius`)."""
    r = np.asarray(outer_radii, dtype=np.float64)
    pos = np.zeros((7, 2))
    phi = 0.0
    for a in range(6):
        pos[a + 1] = (central_radius + r[a]) * np.array([math.cos(phi), math.sin(phi)])
        phi += _ring_angle(central_radius, r[a], r[(a + 1) % 6])
    return pos


@dataclass(frozen=True)
class SevenDiskRecord:
    """Equilibrium of the 7-disk cluster with outer disk ``index`` detuned by ``detuning``.

    Attributes
    ----------
    detuning : float
        Relative change of the tuned radius: ``r = r* (1 + detuning)``.
    stiffness : float
    contacts : int
        Force-bearing contacts (12 = overconstrained, 11 = isostatic ``2·7 - 3``).
    open_central : tuple of int
        Outer disks (0…5) whose contact with the centre is open.
    open_ring : tuple of (int, int)
        Ring contacts ``(a, a+1 mod 6)`` that are open.
    forces : ndarray, shape (7, 7)
        Contact force matrix (0 where apart).
    max_force_residual : float
    converged : bool
    """

    detuning: float
    stiffness: float
    contacts: int
    open_central: tuple
    open_ring: tuple
    forces: np.ndarray
    max_force_residual: float
    converged: bool


def seven_disk_example(detunings=(-1e-3, 0.0, 1e-3), *, stiffness: float = 1e6,
                       central_radius: float = 0.5, outer_radii=None, index: int = 1,
                       force_tol: float = 1e-9) -> tuple:
    """The degenerate 7-disk cluster (Fig. "degenerate"), detuned either way.

    The outer radius ``index`` is tuned (:func:`degenerate_outer_radius`) so
    that all 12 contacts can close with zero length mismatch, then scaled by
    ``1 + detuning``.  The cluster is held together by a harmonic trap
    ``F_i = -w (x_i - 0)`` (unit weights: every grain pulled to the origin)
    and relaxed by FIRE with one-sided contacts of stiffness ``k``.  Expected
    (paper): an outer disk too large opens a contact with the centre, too small
    opens a ring contact, once ``k |detuning| r`` beats the load.

    Returns
    -------
    tuple of SevenDiskRecord
    """
    k = check_real("stiffness", stiffness, 0.0, 1e10, strict_minimum=True)
    tol = check_real("force_tol", force_tol, 0.0, 1.0, strict_minimum=True)
    if outer_radii is None:
        outer_radii = [0.52, 0.47, 0.55, 0.5, 0.45, 0.53]
    r_star = degenerate_outer_radius(central_radius, outer_radii, index)
    records = []
    for eta in detunings:
        eta = check_real("detuning", eta, -0.5, 0.5)
        r = np.array(outer_radii, dtype=np.float64)
        r[index] = r_star
        pos = seven_disk_cluster(central_radius, r)
        r[index] = r_star * (1.0 + eta)
        radii = np.concatenate([[central_radius], r])
        w = np.ones(7)
        steps, fmax, _, _, _, _, conv = _fire(pos, radii, w, k, 0.0, _kern.FIELD_TRAP, tol,
                                              DEFAULT_MAX_STEPS)
        forces = np.zeros((7, 7))
        for a in range(7):
            for b in range(a + 1, 7):
                ov = radii[a] + radii[b] - np.linalg.norm(pos[a] - pos[b])
                if ov > 0:
                    forces[a, b] = forces[b, a] = k * ov
        forces.setflags(write=False)
        open_c = tuple(a for a in range(6) if forces[0, a + 1] == 0)
        open_r = tuple((a, (a + 1) % 6) for a in range(6)
                       if forces[a + 1, (a + 1) % 6 + 1] == 0)
        records.append(SevenDiskRecord(
            detuning=float(eta), stiffness=k, contacts=int((forces > 0).sum() // 2),
            open_central=open_c, open_ring=open_r, forces=forces,
            max_force_residual=float(fmax), converged=bool(conv)))
    return tuple(records)


# ----------------------------------------------------------------------------- one packing, in detail

#: ``|f^s| / |f|`` below this is rounding (the force tolerance is 1e-6 w on ~N contacts).
ROUNDING_SHARE = 1e-6


@dataclass(frozen=True)
class SuperpositionDetailTask:
    """One packing of a stiffness sweep followed stiffness by stiffness, in detail.

    The sample's packing is the one :class:`StiffnessSweepTask` draws for the same
    SeedSequence (same master seed and index).  At each stiffness: ``|f^l|`` and ``|f^s|``
    (:func:`force_decomposition`), the excess contacts, the dense-SVD self-stress count at
    ``svd_points`` stiffnesses (``-1`` elsewhere or above ``svd_max_grains``), and the
    *fixed-network probe*: a hyperstatic packing relaxed again at ``λ k`` with
    ``λ = min(probe_factor, (1 + λ*) / 2)`` (``λ*``: the factor at which the fixed network
    would need a tensile bar; skipped when ``λ - 1 < probe_min_step``); where the contact set
    is unchanged it records ``(k, λ, d ln|f^s| / d ln k, d ln|f^l| / d ln k)`` (eq.
    "superposition" predicts 1 and 0; NaN rows elsewhere).  Also the superposition scan and
    the contact networks at the softest and stiffest point, and the exact-rank and pebble-game
    rigidity of both.
    """

    n_grains: int
    stiffnesses: tuple
    polydispersity: float = 0.1
    svd_max_grains: int = 600
    svd_points: int = 5
    probe_factor: float = 2.0
    probe_min_step: float = 1e-3
    name: str = field(default="superposition_detail", init=False)

    per_sample = ("seed", "load_norm", "self_norm", "svd_self_stresses", "excess", "probe",
                  "scan_scales", "scan_min_force", "scan_tensile", "scan_self_norm",
                  "scan_load_norm", "lambda_star", "width",
                  "net_soft_pos", "net_soft_diam", "net_soft_i", "net_soft_j", "net_soft_force",
                  "net_soft_rattler", "net_stiff_pos", "net_stiff_diam", "net_stiff_i",
                  "net_stiff_j", "net_stiff_force", "net_stiff_rattler",
                  "pebble_soft", "pebble_stiff")
    summed = ()

    def __post_init__(self) -> None:
        _check_sweep_fields(self)

    def params(self) -> dict:
        return {"n_grains": self.n_grains, "stiffnesses": list(self.stiffnesses),
                "polydispersity": self.polydispersity, "svd_max_grains": self.svd_max_grains,
                "svd_points": self.svd_points, "probe_factor": self.probe_factor,
                "probe_min_step": self.probe_min_step}

    def sample(self, seed) -> dict:
        pseed = StiffnessSweepTask(self.n_grains, self.stiffnesses).packing_seed(seed)
        ks = np.asarray(self.stiffnesses)
        n = self.n_grains
        load_norm, self_norm, svd_count, excess = [], [], [], []
        probe = np.full((len(ks), 4), np.nan)
        svd_at = set(np.linspace(0, len(ks) - 1, min(self.svd_points, len(ks))).round()
                     .astype(int))
        out: dict = {"seed": pseed}
        pack = None
        for idx, k in enumerate(ks):
            pack = (generate_packing(n, stiffness=k, polydispersity=self.polydispersity,
                                     seed=pseed) if pack is None else relax_packing(pack, k))
            dec = force_decomposition(pack, scales=[1.0])
            neg = dec.self_part < 0
            if dec.self_stress_fraction > ROUNDING_SHARE and neg.any():
                lam_k = float(np.min(dec.load_part[neg] / -dec.self_part[neg]))
                factor = min(self.probe_factor, 1.0 + 0.5 * (lam_k - 1.0))
                stiffer = (relax_packing(pack, factor * k)
                           if factor > 1 + self.probe_min_step else None)
                c0 = find_contacts(pack)
                c1 = find_contacts(stiffer) if stiffer is not None else None
                if (c1 is not None and np.array_equal(c0.i, c1.i)
                        and np.array_equal(c0.j, c1.j) and stiffer.converged):
                    d1 = force_decomposition(stiffer, scales=[1.0])
                    rs = np.linalg.norm(d1.self_part) / np.linalg.norm(dec.self_part)
                    rl = np.linalg.norm(d1.load_part) / np.linalg.norm(dec.load_part)
                    if rs > 0 and rl > 0:
                        probe[idx] = (float(k), factor, math.log(rs) / math.log(factor),
                                      math.log(rl) / math.log(factor))
            load_norm.append(float(np.linalg.norm(dec.load_part)))
            self_norm.append(float(np.linalg.norm(dec.self_part)))
            excess.append(count_contacts(pack).excess_contacts)
            svd_count.append(self_stress_count(contact_framework(pack))
                             if n <= self.svd_max_grains and idx in svd_at else -1)
            if idx == 0:
                out.update(_network(pack, "soft"))
                scan = force_decomposition(pack)
                out.update(scan_scales=scan.scales, scan_min_force=scan.min_force,
                           scan_tensile=scan.tensile, scan_self_norm=scan.self_norm,
                           scan_load_norm=scan.load_norm)
                sneg = scan.self_part < 0
                # f(λ) = f^l + λ f^s turns tensile on bar b at λ = f^l_b / (-f^s_b)
                out["lambda_star"] = (float(np.min(scan.load_part[sneg] / -scan.self_part[sneg]))
                                      if sneg.any() and dec.self_stress_fraction > ROUNDING_SHARE
                                      else float("nan"))
                out["pebble_soft"] = _pebble_counts(pack)
        out.update(_network(pack, "stiff"))
        out["pebble_stiff"] = _pebble_counts(pack)
        out.update(load_norm=np.array(load_norm), self_norm=np.array(self_norm),
                   svd_self_stresses=np.array(svd_count), excess=np.array(excess), probe=probe,
                   width=float(pack.width))
        return out


def _network(packing, tag: str) -> dict:
    c = find_contacts(packing)
    cc = count_contacts(packing, c)
    return {f"net_{tag}_pos": np.asarray(packing.positions),
            f"net_{tag}_diam": np.asarray(packing.diameters), f"net_{tag}_i": c.i,
            f"net_{tag}_j": c.j, f"net_{tag}_force": c.force, f"net_{tag}_rattler": cc.rattlers}


def _pebble_counts(packing) -> np.ndarray:
    """``[generic n_redundant, generic floppy, exact n_redundant, exact floppy, exact
    isostatic]`` of :func:`rigidity_of_packing` (the pebble game's generic answer and the
    exact-rank verdict)."""
    res = rigidity_of_packing(packing)
    return np.array([res.generic.n_redundant, res.generic.floppy_modes, res.n_redundant,
                     res.floppy_modes, int(res.isostatic)], dtype=np.int64)
