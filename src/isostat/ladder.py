"""The one-dimensional toy model: a ladder with random diagonals (model §6).

Bottom rail fixed: sites ``(k, 0)``, ``k = 0 … L+1``.  Top rail free: sites
``(k, 1)``, ``k = 1 … L``, plus a fixed anchor ``(0, 1)``.  Bonds: horizontal
``(k-1, 1)–(k, 1)`` for ``k = 1 … L`` (the first one, from the anchor, is the
perturbed "left-most horizontal bond"), rungs ``(k, 1)–(k, 0)``, and with
probability ``O_v`` per cell a diagonal ``(k, 1)–(k+1, 0)`` of length ``sqrt 2``.
All stiffnesses 1; unit spacing.  At ``O_v = 0`` the ladder is exactly
isostatic and stretching the first bond by ``Δl`` shifts every top site by
``Δl``; each diagonal is one overconstraint.

The realisations are solved with the elastic machinery of
:mod:`isostat.elasticity` (exact sparse direct solve of ``K u = b``).

Mean field versus the exact model
---------------------------------
Eliminating the vertical displacement ``v`` of a top site that has a
diagonal (rung + diagonal energy ``v^2/2 + (u - v)^2/4``, minimal at
``v = u/3`` where it is ``u^2/6``) leaves an on-site spring of stiffness
``kappa^2 = 1/3`` on its horizontal displacement ``u``.  Replacing the random
springs by their average gives the paper's ``u'' = kappa^2 O_v u``, i.e.
``xi_MF = (kappa^2 O_v)^{-1/2} = sqrt(3 / O_v)``.  (At ``O_v = 1`` the model is
homogeneous and the discrete form ``1/arccosh(1 + kappa^2/2) = 1.77`` is exact.)
In the exact model the chain between two diagonals (``ℓ ~ 1/O_v`` bonds in
series) is far softer than a diagonal's spring, so the disorder is strong:
each diagonal cuts ``u`` by about ``1/(1 + kappa^2 ℓ)`` (typical decay length
``~ 1/(O_v ln(1/O_v))``), while the **mean** ``<u(x)>`` is dominated by the
rare realisations with no diagonal in the first ``x`` cells, probability
``(1 - O_v)^x``: ``xi_mean ~ -1/ln(1 - O_v) ~ 1/O_v``.  Both diverge as
``O_v -> 0`` (the isostatic critical point), but faster than ``O_v^{-1/2}``.

References
----------
C. F. Moukarzel (1998), §3.1, Fig. "onedim" and the equation
``∂²u/∂x² = κ² O_v u``; model §6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isostat._validate import check_int, check_probability, check_real
from isostat.elastic_system import solve_elastic
from isostat.framework import Framework

__all__ = [
    "KAPPA_SQUARED", "U_FLOOR", "LadderRealisation", "DecayFit", "LadderEnsemble",
    "ladder_framework", "ladder_realisation", "ladder_ensemble", "fit_decay_length",
    "mean_field_decay_length", "mean_field_decay_length_discrete", "gap_decay_length",
]

#: Effective on-site stiffness a diagonal gives a top site's horizontal motion (see module doc).
KAPPA_SQUARED = 1.0 / 3.0
#: Displacements below this (relative to the perturbation) are not used in fits: a float64
#: direct solve resolves ``u`` to ~1e-15 of its largest value, not to ~1e-15 of ``u(x)``.
U_FLOOR = 1e-10


def ladder_framework(diagonals: np.ndarray) -> Framework:
    """The ladder of ``L = len(diagonals)`` cells as a :class:`Framework`.

    Joints: bottom ``(k, 0)`` -> index ``k`` (``k = 0 … L+1``); top ``(k, 1)`` ->
    ``L + 2 + k`` (``k = 0 … L``).  Fixed: the bottom rail and the anchor ``(0, 1)``.
    Bonds in order: ``L`` horizontals (bond 0 = the first, from the anchor), ``L``
    rungs, then the present diagonals in increasing ``k``.

    Parameters
    ----------
    diagonals : ndarray, shape (L,), bool
        ``diagonals[k-1]``: the diagonal ``(k, 1)–(k+1, 0)`` is present.
    """
    diag = np.asarray(diagonals, dtype=bool)
    if diag.ndim != 1 or len(diag) < 1:
        raise ValueError(f"diagonals must be a 1-D array of length L >= 1, got shape {diag.shape}")
    L = len(diag)
    bottom = np.column_stack([np.arange(L + 2, dtype=float), np.zeros(L + 2)])
    top = np.column_stack([np.arange(L + 1, dtype=float), np.ones(L + 1)])
    pos = np.vstack([bottom, top])
    k = np.arange(1, L + 1)
    topi = L + 2 + k
    horizontal = np.column_stack([topi - 1, topi])
    rungs = np.column_stack([topi, k])
    kd = k[diag]
    diagonal = np.column_stack([L + 2 + kd, kd + 1])
    fixed = np.zeros(len(pos), dtype=bool)
    fixed[: L + 2] = True
    fixed[L + 2] = True
    return Framework(pos, np.vstack([horizontal, rungs, diagonal]), fixed=fixed)


@dataclass(frozen=True)
class LadderRealisation:
    """One disorder realisation of the ladder, first bond stretched by ``delta_l``.

    Attributes
    ----------
    diagonals : ndarray, shape (L,), bool
    u, v : ndarray, shape (L,)
        Horizontal and vertical displacements of the top sites ``k = 1 … L``.
    susceptibility : float
        ``D = sum_k (u_k^2 + v_k^2)`` (units of ``delta_l^2``).
    residual : float
        Relative residual of the elastic solve.
    trusted : bool
    """

    diagonals: np.ndarray
    u: np.ndarray
    v: np.ndarray
    susceptibility: float
    residual: float
    trusted: bool


def ladder_realisation(length: int, ov: float, rng: np.random.Generator, *,
                       delta_l: float = 1.0) -> LadderRealisation:
    """Draw and solve one ladder: a pure function of ``(length, ov, delta_l)`` and ``rng``.

    Examples
    --------
    >>> r = ladder_realisation(5, 0.0, np.random.default_rng(0))
    >>> np.allclose(r.u, 1.0), float(round(r.susceptibility, 9))
    (True, 5.0)
    """
    length = check_int("length", length, minimum=1)
    ov = check_probability("ov", ov)
    delta_l = check_real("delta_l", delta_l)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    diag = rng.random(length) < ov
    fw = ladder_framework(diag)
    eps = np.zeros(fw.n_bonds)
    eps[0] = delta_l
    sol = solve_elastic(fw, rest_length_change=eps, method="direct")
    top = sol.displacements[length + 3:]
    u, v = top[:, 0].copy(), top[:, 1].copy()
    return LadderRealisation(diag, u, v, float(np.sum(u * u + v * v)), sol.residual, sol.trusted)


@dataclass(frozen=True)
class DecayFit:
    """Fit ``log u(x) = a - x / xi`` over ``window``.

    Attributes
    ----------
    decay_length : float
        ``xi`` (bond lengths); ``inf`` when ``u`` does not decay.
    uncertainty : float
        Bootstrap standard deviation of ``xi`` over realisations (``nan`` if unavailable).
    window : tuple of int
        ``(x_min, x_max)``, top-site positions used (inclusive).
    """

    decay_length: float
    uncertainty: float
    window: tuple[int, int]


def fit_decay_length(x: np.ndarray, u: np.ndarray) -> float:
    """Least-squares decay length of ``log u`` versus ``x`` (``inf`` if not decaying)."""
    slope = np.polyfit(np.asarray(x, dtype=float), np.log(np.asarray(u, dtype=float)), 1)[0]
    return float(-1.0 / slope) if slope < -1e-12 else float("inf")


def mean_field_decay_length(ov: float) -> float:
    """The paper's mean-field ``xi = (kappa^2 O_v)^{-1/2}`` with ``kappa^2 = 1/3`` (continuum)."""
    ov = check_probability("ov", ov)
    return math.inf if ov == 0 else 1.0 / math.sqrt(KAPPA_SQUARED * ov)


def mean_field_decay_length_discrete(ov: float) -> float:
    """Mean field on the lattice: ``u_{k+1} - 2u_k + u_{k-1} = kappa^2 O_v u_k``."""
    ov = check_probability("ov", ov)
    return math.inf if ov == 0 else 1.0 / math.acosh(1.0 + 0.5 * KAPPA_SQUARED * ov)


def gap_decay_length(ov: float) -> float:
    """Rare-gap decay of the mean: ``(1 - O_v)^x = exp(-x / xi)``, ``xi = -1/ln(1 - O_v)``."""
    ov = check_probability("ov", ov)
    if ov == 0:
        return math.inf
    if ov == 1:
        return 0.0
    return -1.0 / math.log1p(-ov)


@dataclass(frozen=True)
class LadderEnsemble:
    """Disorder averages over ``samples`` ladders (:func:`ladder_ensemble`).

    Attributes
    ----------
    length, ov, samples
    x : ndarray, shape (L,)
        Top-site positions ``1 … L``.
    u_mean : ndarray, shape (L,)
        ``<u(x)>``.
    u_mean_stderr : ndarray, shape (L,)
        Standard error of ``<u(x)>``.
    u_typical : ndarray, shape (L,)
        ``exp <log |u(x)|>``.
    mean_fit, typical_fit : DecayFit
    susceptibility_mean, susceptibility_stderr : float
        ``<D>`` and its standard error.
    mean_field : float
        :func:`mean_field_decay_length` for this ``ov``.
    mean_field_discrete, gap_prediction : float
    max_residual : float
    untrusted : int
        Realisations whose solve was not trusted.
    """

    length: int
    ov: float
    samples: int
    x: np.ndarray
    u_mean: np.ndarray
    u_mean_stderr: np.ndarray
    u_typical: np.ndarray
    mean_fit: DecayFit
    typical_fit: DecayFit
    susceptibility_mean: float
    susceptibility_stderr: float
    mean_field: float
    mean_field_discrete: float
    gap_prediction: float
    max_residual: float
    untrusted: int


def _window(x, profile, stderr, x_min, x_max_cap, max_rel_err):
    """Longest ``[x_min, x_hi]`` with ``profile > U_FLOOR`` and relative error <= max_rel_err."""
    ok = profile > U_FLOOR
    if stderr is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            ok &= stderr <= max_rel_err * profile
    ok &= x <= x_max_cap
    ok[: x_min - 1] = True
    bad = np.flatnonzero(~ok[x_min - 1:])
    last = (x_min - 1 + bad[0] - 1) if len(bad) else len(x) - 1
    return x_min, int(x[max(last, 0)])


def _typical(logs: np.ndarray) -> np.ndarray:
    return np.exp(logs.mean(axis=0))


def ladder_ensemble(length: int, ov: float, samples: int, rng: np.random.Generator, *,
                    bootstrap: int = 200, max_rel_err: float = 0.2) -> LadderEnsemble:
    """Disorder-averaged response of the ladder and its decay lengths (model §6).

    Parameters
    ----------
    length : int
        ``L >= 4`` cells.
    ov : float
        Probability ``O_v`` of a diagonal per cell.
    samples : int
        Realisations (``>= 2``).
    rng : numpy.random.Generator
        Realisation ``j`` uses ``rng.spawn``-independent child ``j``; the bootstrap another.
    bootstrap : int
        Bootstrap resamples for the decay-length uncertainties (0: none).
    max_rel_err : float
        The mean's fit window ends where the standard error of ``<u(x)>`` exceeds this
        fraction of it (the mean is carried by rare realisations there).

    Notes
    -----
    Fit windows: from ``x = 1`` to the last ``x`` (before the first failure) where the
    profile exceeds :data:`U_FLOOR` and ``x <= 0.9 L`` (the free right end flattens ``u``);
    the mean additionally needs its relative standard error ``<= max_rel_err``.
    """
    length = check_int("length", length, minimum=4)
    ov = check_probability("ov", ov)
    samples = check_int("samples", samples, minimum=2)
    bootstrap = check_int("bootstrap", bootstrap, minimum=0)
    max_rel_err = check_real("max_rel_err", max_rel_err, minimum=0.0, strict_minimum=True)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    children = rng.spawn(samples + 1)
    reals = [ladder_realisation(length, ov, children[j]) for j in range(samples)]
    U = np.array([r.u for r in reals])
    with np.errstate(divide="ignore"):
        logs = np.log(np.abs(U))
    x = np.arange(1, length + 1)
    mean = U.mean(axis=0)
    stderr = U.std(axis=0, ddof=1) / math.sqrt(samples)
    typ = _typical(logs)
    cap = int(0.9 * length)
    wm = _window(x, mean, stderr, 1, cap, max_rel_err)
    wt = _window(x, typ, None, 1, cap, max_rel_err)

    def fit(profile, w):
        sl = slice(w[0] - 1, w[1])
        return fit_decay_length(x[sl], profile[sl]) if w[1] - w[0] >= 2 else float("nan")

    xi_m, xi_t = fit(mean, wm), fit(typ, wt)
    err_m = err_t = float("nan")
    if bootstrap:
        brng = children[samples]
        bm, bt = [], []
        for _ in range(bootstrap):
            pick = brng.integers(0, samples, samples)
            bm.append(fit(U[pick].mean(axis=0), wm))
            bt.append(fit(_typical(logs[pick]), wt))
        bm, bt = np.array(bm), np.array(bt)
        err_m = float(np.std(bm[np.isfinite(bm)], ddof=1)) if np.isfinite(bm).sum() > 1 else err_m
        err_t = float(np.std(bt[np.isfinite(bt)], ddof=1)) if np.isfinite(bt).sum() > 1 else err_t
    D = np.array([r.susceptibility for r in reals])
    return LadderEnsemble(
        length, ov, samples, x, mean, stderr, typ,
        DecayFit(xi_m, err_m, wm), DecayFit(xi_t, err_t, wt),
        float(D.mean()), float(D.std(ddof=1) / math.sqrt(samples)),
        mean_field_decay_length(ov), mean_field_decay_length_discrete(ov), gap_decay_length(ov),
        float(max(r.residual for r in reals)), int(sum(not r.trusted for r in reals)),
    )
