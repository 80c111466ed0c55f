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
:mod:`isostat.elastic` (exact sparse direct solve of ``K u = b``).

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
from dataclasses import dataclass, field

import numpy as np

from isostat._validate import ResourceEstimate, check_int, check_probability, check_real
from isostat.elastic.framework import Framework
from isostat.elastic.system import solve_elastic
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.stats import Bootstrap, bootstrap_groups, mean_sem, weighted_linear_fit
from isostat.stats import bootstrap as _bootstrap

__all__ = [
    "KAPPA_SQUARED", "U_FLOOR", "LadderRealisation", "DecayFit", "LadderEnsemble",
    "ladder_framework", "ladder_realisation", "ladder_ensemble", "fit_decay_length",
    "mean_field_decay_length", "mean_field_decay_length_discrete", "gap_decay_length",
    "LadderTask", "summarise_ladder", "decay_exponent", "estimated_resources",
]

#: Bytes per rung while one realisation is solved (the ladder framework's joints and bonds,
#: its sparse elastic system and factor: ~2 kB), plus its profile kept per sample (8 B).
BYTES_PER_RUNG = 2000
#: Seconds per rung and sample, measured on the shared 2-core development machine (one
#: process, ~1.1 s start-up subtracted): length 10^4 x 4 samples 4.5 s -> 1.1e-4.
SECONDS_PER_RUNG = 1.1e-4


def estimated_resources(length: int, samples: int) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds, one core) of :func:`ladder_ensemble`.

    >>> estimated_resources(10**7, 200).seconds > 3600
    True
    """
    L, n = max(int(length), 1), max(int(samples), 1)
    return ResourceEstimate(float(BYTES_PER_RUNG * L + 8 * L * n), SECONDS_PER_RUNG * L * n)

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
    """Least-squares decay length of ``log u`` versus ``x`` (``inf`` if not decaying).

    An unweighted straight line through ``(x, log u)``
    (:func:`isostat.stats.weighted_linear_fit`); ``xi = -1 / slope``.
    """
    slope = weighted_linear_fit(np.asarray(x, dtype=float),
                                np.log(np.asarray(u, dtype=float))).slope
    if not math.isfinite(slope):
        return float("nan")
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
    profiles : ndarray, shape (samples, L), optional
        Per-realisation ``u(x)`` (for bootstraps over realisations, :func:`decay_exponent`).
    u_typical_log_stderr : ndarray, shape (L,), optional
        Standard error of ``<ln |u(x)|>`` over realisations (the typical profile's
        error is a factor ``exp(±·)``).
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
    profiles: np.ndarray | None = field(default=None, repr=False, compare=False)
    u_typical_log_stderr: np.ndarray | None = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class LadderTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): one ladder realisation per sample.

    Per-sample fields: ``u``, ``v`` (shape (L,), the top sites' displacements),
    ``susceptibility``, ``residual``, ``trusted``.  The sample's generator draws
    the diagonals (:func:`ladder_realisation`), so ensembles of the same seed at
    several ``O_v`` are coupled: realisation ``k`` at ``O_v`` has the diagonals
    ``u_k < O_v`` of one set of uniforms (nested diagonal sets).
    """

    length: int
    ov: float
    delta_l: float = 1.0
    name: str = field(default="ladder", init=False)

    per_sample = ("u", "v", "susceptibility", "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        check_int("length", self.length, minimum=1)
        check_probability("ov", self.ov)
        check_real("delta_l", self.delta_l)

    def params(self) -> dict:
        return {"length": self.length, "ov": self.ov, "delta_l": self.delta_l}

    def estimated_sample_seconds(self) -> float:
        """A sparse direct solve of ``~2L`` joints: about 2e-6 s per cell plus set-up
        (1.1 ms at L = 400 measured)."""
        return 2e-6 * self.length + 3e-4

    def sample(self, seed) -> dict:
        r = ladder_realisation(self.length, self.ov, np.random.default_rng(seed),
                               delta_l=self.delta_l)
        return {"u": r.u, "v": r.v, "susceptibility": r.susceptibility, "residual": r.residual,
                "trusted": r.trusted, "solver": "direct"}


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


def ladder_ensemble(length: int, ov: float, samples: int, seed: int = 0, *,
                    bootstrap: int = 200, max_rel_err: float = 0.2,
                    options: EnsembleOptions | None = None, resume_dir=None) -> LadderEnsemble:
    """Disorder-averaged response of the ladder and its decay lengths (model §6).

    Build a :class:`LadderTask`, run it through
    :func:`isostat.ensemble.engine.run_ensemble` (pool, Dask, resume, progress) and
    summarise (:func:`summarise_ladder`).

    Parameters
    ----------
    length : int
        ``L >= 4`` cells.
    ov : float
        Probability ``O_v`` of a diagonal per cell.
    samples : int
        Realisations (``>= 2``).
    seed : int
        Master seed: realisation ``k`` uses ``isostat._random.sample_seed(seed, k)``
        (the same realisations as ``rng.spawn`` of ``numpy.random.default_rng(seed)``
        gave before this function ran on the ensemble engine); the bootstrap
        resamples with its own generator seeded by ``seed``.
    bootstrap : int
        Bootstrap resamples of the realisations for the decay-length uncertainties
        (fewer than 2: none).
    max_rel_err : float
        The mean's fit window ends where the standard error of ``<u(x)>`` exceeds this
        fraction of it (the mean is carried by rare realisations there).
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).

    Notes
    -----
    Fit windows: from ``x = 1`` to the last ``x`` (before the first failure) where the
    profile exceeds :data:`U_FLOOR` and ``x <= 0.9 L`` (the free right end flattens ``u``);
    the mean additionally needs its relative standard error ``<= max_rel_err``.
    """
    length = check_int("length", length, minimum=4)
    ov = check_probability("ov", ov)
    samples = check_int("samples", samples, minimum=2)
    if isinstance(seed, np.random.Generator) or isinstance(seed, bool):
        raise ValueError("seed must be a non-negative int (the ensemble's master seed), "
                         f"got {type(seed).__name__}")
    seed = check_int("seed", seed, minimum=0)
    bootstrap = check_int("bootstrap", bootstrap, minimum=0)
    max_rel_err = check_real("max_rel_err", max_rel_err, minimum=0.0, strict_minimum=True)
    res = run_ensemble(LadderTask(length, ov), samples, seed, options=options, resume_dir=resume_dir)
    return summarise_ladder(length, ov, res.data, bootstrap=bootstrap, max_rel_err=max_rel_err,
                            seed=seed)


def _fit_profile(x, profile, w) -> float:
    sl = slice(w[0] - 1, w[1])
    return fit_decay_length(x[sl], profile[sl]) if w[1] - w[0] >= 2 else float("nan")


def summarise_ladder(length: int, ov: float, data: dict, *, bootstrap: int = 200,
                     max_rel_err: float = 0.2, seed: int = 0) -> LadderEnsemble:
    """:class:`LadderEnsemble` from the per-sample records of :class:`LadderTask`.

    ``data`` holds ``u`` (samples, L), ``v``, ``susceptibility``, ``residual`` and
    ``trusted`` (the ``data`` of an :class:`isostat.ensemble.engine.EnsembleResult`).
    Errors: standard errors over realisations, and for the decay lengths a
    bootstrap over realisations (:func:`isostat.stats.bootstrap`) with the fit
    windows held fixed.
    """
    U = np.asarray(data["u"], dtype=float)
    samples = U.shape[0]
    with np.errstate(divide="ignore"):
        logs = np.log(np.abs(U))
    x = np.arange(1, length + 1)
    mean = U.mean(axis=0)
    stderr = U.std(axis=0, ddof=1) / math.sqrt(samples)
    typ = _typical(logs)
    cap = int(0.9 * length)
    wm = _window(x, mean, stderr, 1, cap, max_rel_err)
    wt = _window(x, typ, None, 1, cap, max_rel_err)
    xi_m, xi_t = _fit_profile(x, mean, wm), _fit_profile(x, typ, wt)
    err_m = err_t = float("nan")
    if bootstrap >= 2:
        bm = _bootstrap(lambda u: _fit_profile(x, u.mean(axis=0), wm), U, n_boot=bootstrap,
                        seed=seed)
        bt = _bootstrap(lambda lg: _fit_profile(x, _typical(lg), wt), logs, n_boot=bootstrap,
                        seed=seed)
        err_m, err_t = float(bm.err), float(bt.err)
    D, D_se, _ = mean_sem(data["susceptibility"])
    return LadderEnsemble(
        length, ov, samples, x, mean, stderr, typ,
        DecayFit(xi_m, err_m, wm), DecayFit(xi_t, err_t, wt), D, D_se,
        mean_field_decay_length(ov), mean_field_decay_length_discrete(ov), gap_decay_length(ov),
        float(np.max(data["residual"])), int(np.sum(~np.asarray(data["trusted"], dtype=bool))),
        profiles=U, u_typical_log_stderr=logs.std(axis=0, ddof=1) / math.sqrt(samples),
    )


def decay_exponent(ensembles, *, which: str = "mean", max_ov: float = 0.2,
                   n_boot: int = 1000, seed: int = 0, max_rel_err: float = 0.2,
                   rewindow: bool = True):
    """Effective exponent ``d log xi / d log O_v`` over the ensembles with ``O_v <= max_ov``.

    A weighted straight line through ``(log O_v, log xi)`` (weights from each
    point's bootstrap error, fit windows as in each ensemble); its error is a
    bootstrap over *realisations* that refits every point of a replicate
    (:func:`isostat.stats.bootstrap_groups`): ensembles of one master seed are
    coupled sample by sample (:class:`LadderTask`), so the points are correlated and
    realisation ``k`` is resampled in all of them together.

    Parameters
    ----------
    ensembles : sequence of LadderEnsemble
        With ``profiles`` (from :func:`ladder_ensemble`).
    which : {"mean", "typical"}
    max_ov : float
    n_boot, seed : int
    max_rel_err : float
        The window rule of :func:`ladder_ensemble` (give the value its ensembles used).
    rewindow : bool
        Choose each point's fit window again on every replicate (default; the window is
        part of the estimator).  ``False``: hold the data's windows fixed (the error before
        issue 25, optimistic).

    Returns
    -------
    isostat.stats.Bootstrap
        ``value`` the exponent (``nan`` with fewer than 2 usable points).
    """
    if which not in ("mean", "typical"):
        raise ValueError(f"which must be 'mean' or 'typical', got {which!r}")
    rows = []
    for e in ensembles:
        fit = e.mean_fit if which == "mean" else e.typical_fit
        if e.ov <= max_ov and math.isfinite(fit.decay_length) and fit.decay_length > 0:
            rows.append((e, fit))
    missing = [e.ov for e, _ in rows if e.profiles is None]
    if missing:
        raise ValueError(f"ensembles at O_v = {missing} carry no per-sample profiles")
    log_ov = np.log([e.ov for e, _ in rows])
    rel = np.array([f.uncertainty / f.decay_length if math.isfinite(f.uncertainty) else 0.1
                    for _, f in rows])
    sigma = np.maximum(rel, 1e-3)

    def profile(e, U):
        if which == "mean":
            return U.mean(axis=0)
        with np.errstate(divide="ignore"):
            return _typical(np.log(np.abs(U)))

    def window(e, U, prof):
        # The fit window is chosen again on every replicate, by the rule that chose it on the
        # data (summarise_ladder): held fixed, the window's own variation between ensembles is
        # missing from the error (0.78 of the scatter of 24 master seeds, issue 25).
        stderr = U.std(axis=0, ddof=1) / math.sqrt(len(U)) if which == "mean" else None
        return _window(e.x, prof, stderr, 1, int(0.9 * e.length), max_rel_err)

    def stat(*profiles):
        xi = []
        for (e, f), U in zip(rows, profiles):
            prof = profile(e, U)
            xi.append(_fit_profile(e.x, prof, window(e, U, prof)) if rewindow else
                      _fit_profile(e.x, prof, f.window))
        xi = np.array(xi)
        if not np.all(np.isfinite(xi) & (xi > 0)):
            return math.nan
        return weighted_linear_fit(log_ov, np.log(xi), sigma).slope

    if len(rows) < 2:
        nan = float("nan")
        return Bootstrap(nan, nan, nan, nan, min((e.samples for e, _ in rows), default=0), 0,
                         1.0, 0.6827)
    return bootstrap_groups(stat, *[e.profiles for e, _ in rows], n_boot=n_boot, seed=seed)
