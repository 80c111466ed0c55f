"""Jamming scalings of isotropic packings: ensembles over packings, fits with bootstrap errors.

:class:`IsotropicPackingTask` is one ensemble sample (the task protocol of
:mod:`isostat.ensemble.engine`): a fresh packing at the highest pressure, decompressed through a
ladder of pressures (each relaxation starts from the previous state, as in O'Hern et al.), with
the contact count, moduli and susceptibility at each.  :func:`jamming_sweep` runs it through
:func:`isostat.ensemble.engine.run_ensemble`; :func:`jamming_scaling` fits

* ``Δz ∝ p^a`` (harmonic: ``a = 1/2``; Hertz: ``1/3``),
* ``φ = φ_c + C p^b`` (harmonic: ``b = 1``, i.e. ``p ∝ φ − φ_c``; Hertz ``2/3``) and
  ``z = z_c + D p^a`` — the extrapolated ``φ_c`` and ``z_c``,
* ``B ∝ p^c`` (harmonic ``0``; Hertz ``1/3``), ``G ∝ p^g`` (harmonic ``1/2``; Hertz ``2/3``),
* ``G / B ∝ Δz^r`` (``r = 1``),

each with its error from resampling packings (the independent unit), the whole fit repeated
on every resample: for the power laws the bootstrap, its fit window (the pressures with
enough excess contacts) chosen again on each resample and its SD scaled by sqrt(n/(n-1)),
for the offset fits of ``φ_c`` and ``z_c`` the leave-one-packing-out jackknife.  (The
bootstrap's variance of a statistic linear in the packings' means is (n-1)/n of the unbiased
one, 7 % short in the error at 8 packings; a window held fixed leaves out the scatter of
the window's own choice, the larger part of what ``G/B ∝ Δz^r`` of the unstressed network
missed: issue 25.)  With ``n`` packings
every error is itself estimated from ``n`` values: ``(estimate - truth) / error`` then
follows Student's t with ``n - 1`` degrees of freedom rather than a Gaussian (at 8
packings ``± error`` covers about 65 % and ``± 2.36 error`` 95 %).
A power law is fitted to logarithms of packing-means: where one of them is not positive the
pressure drops out, and the fit is marked untrusted (``ScalingExponent.trusted``, the reason
in ``warnings``), as it is where more than 5 % of the bootstrap resamples lost a pressure so.
This is the packing's own ``G/B`` at the window's low end: with the contact-force term 10 to
30 % of the packings have ``G < 0`` there, and the mean of 8 can sit at zero (seed 408 of
``validate_errors.py jamming``: ``G/B`` 0.00004 at p = 1e-4 against a median of 0.011, and an
exponent 2.7 ± 0.3 against 0.86 for the others).  Its error is not short over the ensemble
(145 independent seeds: SD / RMS error 1.05; 1000 runs of 8 of their 1160 packings: 0.88),
but runs like that one are far outside their own error (issue 25).
``B`` and ``G`` are the packing's moduli (:func:`isostat.packing.moduli.packing_moduli`: full
Hessian with the contact-force term, stress–strain convention); the unstressed contact
network's (stiffness term only, what was fitted before issue 24) are recorded beside them
(``bulk_modulus_unstressed``, ``shear_modulus_unstressed``) and fitted for comparison
(``shear_modulus_unstressed``, ``ratio_vs_excess_unstressed``).

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003):
``z − z_c ∝ (φ − φ_c)^{1/2}``, ``p ∝ (φ − φ_c)^{α−1}``, ``B ∝ (φ − φ_c)^{α−2}``,
``G ∝ (φ − φ_c)^{α−3/2}``; 2D 50:50 bidisperse 1:1.4: ``φ_c ≈ 0.842``, ``z_c = 4``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isostat._random import as_seed_sequence
from isostat._validate import check_int, check_real
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.packing.isotropic import (CONTACT_LAWS, DEFAULT_FORCE_TOL, DEFAULT_PRESSURE_TOL,
                                       MAX_PRESSURE, MIN_PRESSURE, MIXTURES, SIZE_RATIO,
                                       count_isotropic_contacts, generate_isotropic_packing,
                                       isotropic_framework, isotropic_rigidity, relax_isotropic)
from isostat.packing.moduli import isotropic_susceptibility, packing_moduli
from isostat.stats import bootstrap, jackknife, weighted_linear_fit

__all__ = ["IsotropicPackingTask", "jamming_sweep", "JammingScaling", "ScalingExponent",
           "jamming_scaling", "PUBLISHED", "PHI_C_PUBLISHED", "EXPONENTS",
           "EXACT_RIGIDITY_MAX_GRAINS"]

#: O'Hern et al. (2003), 2D 50:50 bidisperse (diameter ratio 1.4): φ_c (N → ∞) and its
#: spread quoted there, and z_c = 2d.
PHI_C_PUBLISHED = (0.842, 0.002)
Z_C_PUBLISHED = 4.0
#: Exponents of p (O'Hern et al. 2003, with p ∝ (φ−φ_c)^{α−1}): per contact law.
EXPONENTS = {
    "harmonic": {"excess_coordination": 0.5, "packing_fraction": 1.0, "bulk_modulus": 0.0,
                 "shear_modulus": 0.5},
    "hertz": {"excess_coordination": 1.0 / 3.0, "packing_fraction": 2.0 / 3.0,
              "bulk_modulus": 1.0 / 3.0, "shear_modulus": 2.0 / 3.0},
}
PUBLISHED = {"phi_c": PHI_C_PUBLISHED, "z_c": Z_C_PUBLISHED, "exponents": EXPONENTS,
             "ratio_vs_excess": 1.0}
#: The exact-rank rigidity verdict is recorded at the lowest pressure up to this size.
EXACT_RIGIDITY_MAX_GRAINS = 1024

_PER_PRESSURE = ("packing_fraction", "excess_coordination", "excess_contacts", "contacts",
                 "coordination", "rattlers", "maxwell_count", "bulk_modulus", "shear_modulus",
                 "shear_pure", "shear_simple", "affine_shear", "bulk_modulus_unstressed",
                 "shear_modulus_unstressed", "moduli_trusted", "susceptibility",
                 "susceptibility_trusted", "mean_overlap", "internal_pressure",
                 "max_force_residual", "pressure_residual", "converged", "steps")


@dataclass(frozen=True)
class IsotropicPackingTask:
    """One sample: a packing decompressed through ``pressures`` (descending).

    Per-sample fields are arrays over the pressures (in descending order): those of
    ``_PER_PRESSURE``, plus the exact-rank verdict at the lowest pressure
    (``lowest_isostatic``, ``lowest_redundant``, ``lowest_floppy``, ``lowest_excess``;
    ``-1`` when ``n_grains > EXACT_RIGIDITY_MAX_GRAINS`` or ``rigidity`` is False).
    """

    n_grains: int
    pressures: tuple
    contact: str = "harmonic"
    mixture: str = "bidisperse"
    size_ratio: float = SIZE_RATIO
    polydispersity: float = 0.1
    force_tol: float = DEFAULT_FORCE_TOL
    pressure_tol: float = DEFAULT_PRESSURE_TOL
    moduli: bool = True
    susceptibility: bool = True
    rigidity: bool = True
    name: str = field(default="isotropic_packing", init=False)

    per_sample = _PER_PRESSURE + ("lowest_isostatic", "lowest_redundant", "lowest_floppy",
                                  "lowest_excess")
    summed = ()

    def __post_init__(self) -> None:
        check_int("n_grains", self.n_grains, minimum=4)
        ps = sorted({check_real("pressure", p, MIN_PRESSURE, MAX_PRESSURE)
                     for p in np.atleast_1d(np.asarray(self.pressures, dtype=float))},
                    reverse=True)
        if not ps:
            raise ValueError("pressures must not be empty")
        object.__setattr__(self, "pressures", tuple(float(p) for p in ps))
        if self.contact not in CONTACT_LAWS:
            raise ValueError(f"contact must be one of {CONTACT_LAWS}, got {self.contact!r}")
        if self.mixture not in MIXTURES:
            raise ValueError(f"mixture must be one of {MIXTURES}, got {self.mixture!r}")

    def params(self) -> dict:
        return {"n_grains": self.n_grains, "pressures": list(self.pressures),
                "contact": self.contact, "mixture": self.mixture, "size_ratio": self.size_ratio,
                "polydispersity": self.polydispersity, "force_tol": self.force_tol,
                "pressure_tol": self.pressure_tol, "moduli": self.moduli,
                "susceptibility": self.susceptibility, "rigidity": self.rigidity}

    def sample(self, seed) -> dict:
        ss = as_seed_sequence(seed)
        out = {k: [] for k in _PER_PRESSURE}
        pack = None
        for p in self.pressures:
            pack = (generate_isotropic_packing(
                self.n_grains, p, contact=self.contact, mixture=self.mixture,
                size_ratio=self.size_ratio, polydispersity=self.polydispersity, seed=ss,
                force_tol=self.force_tol, pressure_tol=self.pressure_tol)
                if pack is None else relax_isotropic(pack, p))
            cc = count_isotropic_contacts(pack)
            net = isotropic_framework(pack)
            n_nr = cc.n_grains - cc.n_rattlers
            B = G = Gp = Gs = Ga = Bu = Gu = chi = math.nan
            mt = st = False
            if self.moduli and n_nr:
                m = packing_moduli(pack, network=net)
                B, G, Gp, Gs, Ga, mt = (m.bulk_modulus, m.shear_modulus, m.shear_pure,
                                        m.shear_simple, m.affine_shear, m.trusted)
                Bu, Gu = m.bulk_modulus_unstressed, m.shear_modulus_unstressed
            if self.susceptibility and n_nr:
                s = isotropic_susceptibility(pack, network=net)
                chi, st = (s.susceptibility if s.trusted else math.nan), s.trusted
            row = {"packing_fraction": pack.packing_fraction,
                   "excess_coordination": cc.excess_coordination,
                   "excess_contacts": cc.excess_contacts, "contacts": cc.contacts,
                   "coordination": 2.0 * cc.contacts / n_nr if n_nr else math.nan,
                   "rattlers": cc.n_rattlers, "maxwell_count": cc.maxwell_count,
                   "bulk_modulus": B, "shear_modulus": G, "shear_pure": Gp,
                   "shear_simple": Gs, "affine_shear": Ga, "bulk_modulus_unstressed": Bu,
                   "shear_modulus_unstressed": Gu,
                   "moduli_trusted": mt, "susceptibility": chi, "susceptibility_trusted": st,
                   "mean_overlap": cc.mean_overlap, "internal_pressure": pack.internal_pressure,
                   "max_force_residual": pack.max_force_residual,
                   "pressure_residual": pack.pressure_residual, "converged": pack.converged,
                   "steps": pack.steps}
            for k in _PER_PRESSURE:
                out[k].append(row[k])
        res = {k: np.asarray(v) for k, v in out.items()}
        iso, red, flop, exc = -1, -1, -1, int(res["excess_contacts"][-1])
        if self.rigidity and self.n_grains <= EXACT_RIGIDITY_MAX_GRAINS:
            r = isotropic_rigidity(pack)
            iso, red, flop = int(r.isostatic), r.n_redundant, r.floppy_modes
        res.update(lowest_isostatic=iso, lowest_redundant=red, lowest_floppy=flop,
                   lowest_excess=exc)
        return res


def jamming_sweep(n_grains: int, pressures, *, samples: int = 8, seed: int = 0,
                  contact: str = "harmonic", mixture: str = "bidisperse",
                  moduli: bool = True, susceptibility: bool = True, rigidity: bool = True,
                  options: EnsembleOptions | None = None, resume_dir=None):
    """Run :class:`IsotropicPackingTask` over ``samples`` packings through the ensemble engine.

    Returns its :class:`~isostat.ensemble.engine.EnsembleResult` (``data[field]`` has
    shape (samples, pressures)).

    Parameters
    ----------
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).
    """
    task = IsotropicPackingTask(n_grains=n_grains, pressures=tuple(np.atleast_1d(pressures)),
                                contact=contact, mixture=mixture, moduli=moduli,
                                susceptibility=susceptibility, rigidity=rigidity)
    return run_ensemble(task, samples, seed, options=options, resume_dir=resume_dir)


# ----------------------------------------------------------------------------- fits

@dataclass(frozen=True)
class ScalingExponent:
    """``y ∝ x^exponent`` (or ``y = y_c + C x^exponent``) with its error over packings.

    ``published`` is the literature exponent, ``window`` the fitted ``x`` range, ``points``
    the number of pressures, ``samples`` the packings resampled; ``offset``/``offset_err``
    the extrapolated ``y_c`` (NaN for a pure power law).  ``trusted`` is false, with the
    reasons in ``warnings``, where the fit's own diagnostics fail: a window pressure whose
    packing-mean of the fitted quantity is not positive (its logarithm is undefined, so the
    pressure drops out of the fit), or more than :data:`MAX_DROPPED_SHARE` of the bootstrap
    resamples that lost a window pressure that way (their replicates are then fits to other
    pressures, and the error does not describe the data's fit).
    """

    quantity: str
    exponent: float
    exponent_err: float
    published: float
    window: tuple
    points: int
    samples: int
    offset: float = math.nan
    offset_err: float = math.nan
    trusted: bool = True
    warnings: tuple = ()


@dataclass(frozen=True)
class JammingScaling:
    """All fits of :func:`jamming_scaling` (``exponents`` keyed by quantity)."""

    contact: str
    pressures: np.ndarray
    exponents: dict
    phi_c: float
    phi_c_err: float
    z_c: float
    z_c_err: float
    samples: int


#: A power-law fit is not trusted when more than this share of its bootstrap resamples lost
#: a window pressure (a packing-mean that is not positive).
MAX_DROPPED_SHARE = 0.05


def _slope(x, y):
    """The one fit behind every exponent: least squares of ``log y`` on ``log x``
    (:func:`isostat.stats.weighted_linear_fit`, equal weights)."""
    ok = np.isfinite(y) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return weighted_linear_fit(np.log(x[ok]), np.log(y[ok])).slope


def _offset_fit(x, y, exponent_guess):
    """``y = y_c + C x^b``: ``(b, y_c)`` by nonlinear least squares (NaN if it fails)."""
    from scipy.optimize import curve_fit

    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 4:
        return math.nan, math.nan
    i = np.argmin(x)
    try:
        popt, _ = curve_fit(lambda t, yc, c, b: yc + c * t**b, x, y,
                            p0=(y[i], (y.max() - y[i]) / max(x.max()**exponent_guess, 1e-300),
                                exponent_guess), maxfev=20000)
    except (RuntimeError, ValueError):
        return math.nan, math.nan
    return float(popt[2]), float(popt[0])


def jamming_scaling(result, *, min_excess: float = 10.0, n_boot: int = 500,
                    seed: int = 0) -> JammingScaling:
    """Fit the jamming scalings of a :func:`jamming_sweep` result (see the module docstring).

    Pressures enter the ``Δz``, ``G`` and ``G/B`` fits only where the packing-mean excess
    contacts is at least ``min_excess`` (below, the count is dominated by the finite-size
    floor ``Δz ~ 1/N``); ``φ_c`` and ``z_c`` come from fits with an offset over all pressures.
    Errors of the power laws: :func:`isostat.stats.bootstrap` over packings (rows), ``n_boot``
    resamples, each refitted with its window chosen again by the ``min_excess`` rule, and the
    replicates' SD scaled by ``sqrt(n/(n-1))`` (the bootstrap's variance of a statistic
    linear in the packings' means is ``(n-1)/n`` of the unbiased one); those of the offset
    fits (``φ_c``, ``z_c`` and their exponents) the leave-one-packing-out
    :func:`isostat.stats.jackknife` (unbiased for their near-linear dependence on the
    packings' means).  ``window`` and ``points`` of each :class:`ScalingExponent` are those
    of the data's own window; ``trusted`` / ``warnings`` say where a packing-mean in the
    window is not positive, in the data or in more than 5 % of the resamples (module
    docstring).

    ``result`` is an :class:`~isostat.ensemble.engine.EnsembleResult` of
    :class:`IsotropicPackingTask`, or anything with ``.task.pressures``, ``.task.contact``
    and ``.data`` (e.g. arrays read back from a figure's data).
    """
    return _jamming_scaling(result, min_excess, n_boot, seed)


def _jamming_scaling(result, min_excess, n_boot, seed) -> JammingScaling:
    task = result.task
    p = np.asarray(task.pressures, dtype=float)
    d = result.data
    ok = np.asarray(d["converged"], dtype=bool)
    n = ok.shape[0]

    def col(name):
        return np.where(ok, np.asarray(d[name], dtype=float), np.nan)

    exc = col("excess_contacts")

    def window(e):
        # the fit window is part of the estimator: the pressures whose packing-mean excess
        # contacts reach ``min_excess``, chosen again on every resample
        return np.nanmean(e, axis=0) >= min_excess

    use = window(exc)
    lit = EXPONENTS[task.contact]
    exps = {}
    every = np.ones_like(use)
    # The bootstrap's variance of a statistic that is (to first order) linear in the packings'
    # means is (n - 1)/n of the unbiased one (the plug-in variance of n values), so its SD is
    # scaled by sqrt(n/(n - 1)) (7 % at 8 packings; issue 25).
    inflate = math.sqrt(n / (n - 1)) if n > 1 else math.nan

    def fitted(name, statistic, *values, x_shown, mask, published):
        lost = []       # per call of the statistic: did a window pressure drop out?

        def counted(*a):
            lost.append(False)
            return statistic(*a, lost)

        b = bootstrap(counted, *values, exc, n_boot=n_boot, seed=seed)
        warnings = []
        if lost and lost[0]:
            warnings.append("a window pressure's packing-mean is not positive (its logarithm "
                            "is undefined): that pressure is left out of the fit")
        share = float(np.mean(lost[1:])) if len(lost) > 1 else 0.0
        if share > MAX_DROPPED_SHARE:
            warnings.append(f"{100 * share:.0f} % of the bootstrap resamples lost a window "
                            f"pressure to a packing-mean that is not positive (more than "
                            f"{100 * MAX_DROPPED_SHARE:.0f} %): the error describes other fits")
        exps[name] = ScalingExponent(name, float(b.value), float(b.err) * inflate,
                                     math.nan if published is None else published,
                                     (float(np.nanmin(x_shown)), float(np.nanmax(x_shown)))
                                     if mask.any() else (math.nan, math.nan),
                                     int(mask.sum()), n, trusted=not warnings,
                                     warnings=tuple(warnings))

    def _fit(x, y, lost):
        # the fit, noting when a window pressure drops out (y not positive)
        if np.any(~(y > 0) & np.isfinite(x)):
            lost[-1] = True
        return _slope(x, y)

    def power(name, values, windowed=True, published=None):
        def stat(v, e, lost):
            m = window(e) if windowed else every
            return _fit(p[m], np.nanmean(v[:, m], axis=0), lost)

        mask = use if windowed else every
        fitted(name, stat, values, x_shown=p[mask], mask=mask, published=published)

    def along(y, x, e, lost):
        # y against x, packing-mean by packing-mean over the window
        m = window(e)
        return _fit(np.nanmean(x[:, m], axis=0), np.nanmean(y[:, m], axis=0), lost)

    dz = col("excess_coordination")
    power("excess_coordination", dz, published=lit["excess_coordination"])
    power("bulk_modulus", col("bulk_modulus"), windowed=False, published=lit["bulk_modulus"])
    power("shear_modulus", col("shear_modulus"), published=lit["shear_modulus"])
    # Δz against the mean overlap <δ>/d: the matched "local load" of the gravity piles
    ov = col("mean_overlap")
    fitted("excess_vs_overlap", along, dz, ov,
           x_shown=np.nanmean(ov[:, use], axis=0), mask=use,
           published=lit["excess_coordination"] * (1.0 if task.contact == "harmonic" else 1.5))
    # G/B against Δz, packing by packing means
    zm = np.nanmean(dz[:, use], axis=0)
    ratio = col("shear_modulus") / col("bulk_modulus")
    fitted("ratio_vs_excess", along, ratio, dz, x_shown=zm, mask=use, published=1.0)
    # the unstressed contact network's moduli (stiffness term only), where recorded: the
    # values reported before issue 24, kept for comparison (no published exponent)
    if "shear_modulus_unstressed" in d and "bulk_modulus_unstressed" in d:
        power("shear_modulus_unstressed", col("shear_modulus_unstressed"))
        ratio_u = col("shear_modulus_unstressed") / col("bulk_modulus_unstressed")
        fitted("ratio_vs_excess_unstressed", along, ratio_u, dz, x_shown=zm, mask=use,
               published=None)
    # offsets: φ = φ_c + C p^b and z = z_c + D p^a over all pressures
    for name, guess, key in (("packing_fraction", lit["packing_fraction"], "phi"),
                             ("coordination", lit["excess_coordination"], "z")):
        vals = col(name)

        def stat_off(v, g=guess):
            return np.array(_offset_fit(p, np.nanmean(v, axis=0), g))

        # Leave-one-packing-out jackknife, not the bootstrap: the offset is in effect the
        # mean of the packings' own jamming densities (their spread is 5 to 100 times that
        # of φ(p) - φ(p_min) within a packing), and for a smooth statistic of n packings the
        # jackknife variance is unbiased where the n-out-of-n bootstrap's is (n-1)/n of it:
        # in expectation 7 % short in the error at 8 packings (sqrt(7/8)).
        jk = jackknife(stat_off, vals, groups=n)
        value, err = np.atleast_1d(jk.value), np.atleast_1d(jk.err)
        exps[name] = ScalingExponent(name, float(value[0]), float(err[0]),
                                     lit["packing_fraction"] if key == "phi"
                                     else lit["excess_coordination"],
                                     (float(p.min()), float(p.max())), len(p), n,
                                     float(value[1]), float(err[1]))
    return JammingScaling(contact=task.contact, pressures=p, exponents=exps,
                          phi_c=exps["packing_fraction"].offset,
                          phi_c_err=exps["packing_fraction"].offset_err,
                          z_c=exps["coordination"].offset, z_c_err=exps["coordination"].offset_err,
                          samples=n)
