"""Isotropic packings at a target pressure: frictionless disks in a periodic box, no gravity.

The protocol of the jamming literature (O'Hern, Silbert, Liu & Nagel 2003), so that the gravity
piles of :mod:`isostat.packing.gravity` can be compared with it:

* :func:`generate_isotropic_packing` — ``N`` disks (50:50 bidisperse with diameter ratio 1.4,
  the standard, or uniformly polydisperse), random reduced positions in a square periodic box at
  packing fraction ``INITIAL_PACKING_FRACTION`` (above jamming), then relaxed (FIRE, below) on the
  enthalpy ``H = U + p A`` with the box side as a degree of freedom (a barostat,
  :mod:`isostat.packing._isotropic_kernels`) down a decompression ladder (loosely at
  ``LADDER_START_PRESSURE``, then pressures lower by ``LADDER_FACTOR``, then ``p``; with
  L-BFGS the last decompression in ``LADDER_FINAL_SUBSTAGES`` steps) to
  ``max_i |F_i| <= force_tol · p d`` and ``|P - p| <= pressure_tol · p``.  The final stage (at
  ``p``) is by default compiled L-BFGS on the same enthalpy (``minimiser="lbfgs"``; FIRE takes
  over only if it stops short); ``minimiser="fire"`` keeps FIRE there, bit for bit the default
  path before 0.2.0's switch.  L-BFGS won on every seed measured quiet (N = 1000 and 4096,
  seeds 1-3: 0.71-0.82 and 0.54-0.70 of FIRE's CLI wall) and at N = 16384 (seed 1: 112 against
  349 CPU s; seed 2: 448 s against FIRE unconverged after 884 s).  Why the ladder, what
  L-BFGS gains and loses, and what did not win (FIRE 2.0's other rules, a Newton polish, cell
  lists, other masses, a preconditioner): the kernel module.
* :func:`relax_isotropic` — the same packing re-relaxed at another pressure (decompression
  continuation, as in O'Hern et al.).
* :func:`find_isotropic_contacts`, :func:`count_isotropic_contacts` — the contact network,
  rattlers (grains with fewer than ``d + 1 = 3`` contacts, removed iteratively) and the Maxwell
  count.
* :func:`isotropic_rigidity` — the exact-rank verdict.

Units
-----
Mean diameter ``d = 1``; contact stiffness ``k = 1``; the pressure ``p`` (force per length in
2D) is therefore in units of ``k`` — harmonic contacts ``f = k δ``, Hertzian ``f = k δ^{3/2}``
(``δ`` the overlap in mean diameters).  Masses (FIRE only) are proportional to the disk area,
mean 1.  O'Hern et al. scale the stiffness of each pair with ``1/σ_ij^2``; here it is one ``k``
for every pair (the exponents do not depend on it, prefactors differ slightly).

Counting convention
-------------------
In a periodic box of fixed shape the contact network of ``n`` non-rattler grains has ``2 n``
degrees of freedom less the 2 global translations; the box *size* is one more degree of freedom
at fixed pressure, so the **Maxwell count is 2 n − 2 + 1 = 2 n − 1** (Goodrich, Liu & Nagel,
PRL 109, 095704 (2012)).  ``excess_contacts = contacts − (2 n − 1)`` and
``Δz = 2 excess_contacts / n`` (so ``z − 4 = Δz − 2/n``).  Rigidity: the exact rank ``r`` of the
compatibility matrix at fixed box; the contact forces of a packing at pressure ``p > 0`` are a
self-stress of the fixed-box network with virial ``Σ f r = 2 p A > 0``, so the box column
(``δl_b = ε r_b`` for an isotropic strain ``ε``) is independent of the others and the rank with
the box dof is ``r + 1``: ``redundant = m − r − 1``, ``floppy = 2 n − 2 − r``, isostatic when
both vanish.

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003);
E. Bitzek et al., PRL 97, 170201 (2006) (FIRE); C. F. Moukarzel (1998) §2.1; model §8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat._progress import Progress
from isostat._random import as_generator
from isostat._validate import ResourceEstimate, check_choice, check_int, check_real
from isostat.elastic.framework import Framework
from isostat.elastic.linalg import exact_rank
from isostat.packing import _isotropic_kernels as _kern
from isostat.packing._kernels import (
    FIRE_ALPHA0,
    FIRE_F_ALPHA,
    FIRE_F_DEC,
    FIRE_F_INC,
    FIRE_N_MIN,
)
from isostat.packing.contacts import ContactCount, PackingContacts
from isostat.packing.gravity import (
    DT_MAX,
    DT_MIN,
    DT_START,
    MAX_POLYDISPERSITY,
    NEWTON_BACKTRACKS,
    NEWTON_MAX_STEP,
    SKIN,
)

__all__ = [
    "ContactLaw", "Mixture", "CONTACT_LAWS", "MIXTURES", "IsotropicPacking",
    "IsotropicRigidity", "generate_isotropic_packing", "relax_isotropic",
    "find_isotropic_contacts", "count_isotropic_contacts", "isotropic_rigidity",
    "isotropic_framework", "isotropic_forces", "DEFAULT_FORCE_TOL", "DEFAULT_PRESSURE_TOL",
    "INITIAL_PACKING_FRACTION", "SIZE_RATIO", "MIN_PRESSURE", "MAX_PRESSURE",
    "RATTLER_MIN_CONTACTS", "ISOTROPIC_MAX_STEPS", "LADDER_START_PRESSURE", "LADDER_FACTOR",
    "LADDER_TOL", "LADDER_FINAL_SUBSTAGES", "LADDER_SUBSTAGE_TOL", "NEWTON_START_TOL",
    "NEWTON_MAX_ITER", "NEWTON_MAX_ATTEMPTS", "FIRE_CHUNK_STEPS",
    "RATTLER_SHIFT", "FIRE_INERTIA_CORRECTION", "estimated_resources", "Minimiser", "MINIMISERS",
    "LBFGS_MEMORY", "LBFGS_MAX_STEP", "LBFGS_WOLFE", "LBFGS_CHUNK_EVALUATIONS",
]

ContactLaw = Literal["harmonic", "hertz"]
Mixture = Literal["bidisperse", "polydisperse"]
Minimiser = Literal["lbfgs", "fire"]
CONTACT_LAWS = ("harmonic", "hertz")
MIXTURES = ("bidisperse", "polydisperse")
#: Minimisers of the final stage (the relaxation at the target pressure): ``"lbfgs"`` (the
#: default: compiled L-BFGS, then FIRE only if it has not converged; fewer force evaluations,
#: each ~1.1-1.6 times a FIRE step's cost; see :mod:`isostat.packing._isotropic_kernels`) or
#: ``"fire"`` (FIRE alone, the default before 0.2.0).  The ladder's decades are FIRE either
#: way; with ``"lbfgs"`` its last decompression is taken in ``LADDER_FINAL_SUBSTAGES`` steps,
#: the intermediate ones by L-BFGS too.
MINIMISERS = ("lbfgs", "fire")
#: Contact-law exponent ``α`` of the energy ``k δ^α / α``.
_ALPHA = {"harmonic": 2.0, "hertz": 2.5}
#: Diameter ratio of the standard 50:50 bidisperse mixture.
SIZE_RATIO = 1.4
#: Force tolerance in units of ``p d`` (the typical contact force at pressure ``p``).
DEFAULT_FORCE_TOL = 1e-6
#: Relative pressure tolerance ``|P - p| / p``.
DEFAULT_PRESSURE_TOL = 1e-6
#: Packing fraction of the random initial state (above jamming, φ_c ≈ 0.84).
INITIAL_PACKING_FRACTION = 0.86
#: Pressures accepted (units of ``k``): above 0.1 overlaps exceed ~10 % of a diameter; below
#: 1e-8 the forces ``~ p`` approach the float64 resolution ``k ulp(L)`` of a box of ~100 d.
MIN_PRESSURE = 1e-8
MAX_PRESSURE = 0.1
#: A grain with fewer contacts than this (``d + 1``) cannot be in stable force balance
#: without gravity: a rattler.
RATTLER_MIN_CONTACTS = 3
#: Default cap on FIRE steps of one isotropic relaxation (its own budget: one relaxation
#: reaches the target pressure, where :data:`isostat.packing.gravity.DEFAULT_MAX_STEPS`
#: caps one stage of a gravity deposit).
ISOTROPIC_MAX_STEPS = 20_000_000
#: Decompression ladder of the default path from the random state: converge loosely (to
#: ``LADDER_TOL`` in both residuals) at ``LADDER_START_PRESSURE``, then at pressures lower by
#: ``LADDER_FACTOR`` each, then at the target to the full tolerances.  A quench from the
#: random state straight to ``p = 1e-5`` expands the box far below jamming (φ ≈ 0.79 at
#: N = 1000) and lets the pressure ``p`` re-compress it at a rate ``~ p``: 256,179 FIRE
#: steps at N = 1000, against ~30,000-80,000 down the ladder (see ``_isotropic_kernels``).
LADDER_START_PRESSURE = 1e-2
LADDER_FACTOR = 10.0
LADDER_TOL = 1e-2
#: With the L-BFGS final stage, the ladder's last decompression (from its last rung to ``p``)
#: is taken in this many equal pressure ratios, the intermediate ones by L-BFGS to
#: ``LADDER_TOL`` as well: a tenfold decompression of a large packing sets off rearrangements
#: through which the final stage creeps (p = 1e-5, final stage from the ladder's 1e-4 state:
#: N = 4096 seeds 1-5 308,184 evaluations in one step against 144,530 in three, the two heavy
#: seeds 101,236 / 101,530 against 26,740 / 28,098; N = 16384 seed 2 328,774 against 113,264;
#: its whole command 448.2 -> 227.4 CPU s, see :mod:`isostat.packing._isotropic_kernels`).
#: Five steps: 134,881 there.  ``minimiser="fire"`` keeps the ladder of FIRE alone.
LADDER_FINAL_SUBSTAGES = 3
#: Tolerances ``(force, pressure)`` (units ``p d``; relative) of those intermediate L-BFGS
#: stages.
LADDER_SUBSTAGE_TOL = (LADDER_TOL, LADDER_TOL)
#: Newton polish of the final stage: tried when ``max|F| <= NEWTON_START_TOL p d`` (at the end
#: of a chunk of ``FIRE_CHUNK_STEPS`` FIRE steps), at most ``NEWTON_MAX_ATTEMPTS`` times,
#: each of at most ``NEWTON_MAX_ITER`` iterations (given up sooner when the residual does not
#: fall by 100 in 4); rattler dofs are held by a spring ``RATTLER_SHIFT p / d`` (above their
#: prestress softening ``f / r ~ p``, far below their contact stiffness ``k``).
#: Off by default (``polish=False``): on the default path it never converged before FIRE did
#: (N = 1000, p = 1e-5, seeds 1 and 3: every attempt from ``max|F| <= 1e-3 p d`` failed its
#: line search; see :mod:`isostat.packing._isotropic_kernels`).
NEWTON_START_TOL = 1e-3
NEWTON_MAX_ITER = 12
NEWTON_MAX_ATTEMPTS = 5
FIRE_CHUNK_STEPS = 2000
RATTLER_SHIFT = 10.0
#: FIRE 2.0's inertia correction (half a step back on negative power): 1.6 times fewer steps
#: on the default path (N = 1000, p = 1e-5, seeds 1-11: 392,160 against 617,454 FIRE steps).
FIRE_INERTIA_CORRECTION = True
#: L-BFGS of the final stage
#: (:func:`isostat.packing._isotropic_kernels.lbfgs_compact_barostat`: the compact form,
#: float64 history): memory (curvature pairs kept), the largest first trial move of a grain
#: or of the box strain (mean diameters), the Wolfe constants ``(c1, c2)``, and the
#: evaluations per kernel call (progress between calls).  Why these: the kernel module's docstring.
LBFGS_MEMORY = 8
LBFGS_MAX_STEP = 0.05
LBFGS_WOLFE = (1e-4, 0.9)
LBFGS_CHUNK_EVALUATIONS = 5000
#: An enthalpy change below this many ulps of ``H`` is rounding (Newton's line search).
ENERGY_FLOOR_ULPS = 64.0


@dataclass(frozen=True)
class IsotropicPacking:
    """A disk packing relaxed at a target pressure in a square periodic box.

    Attributes
    ----------
    positions : ndarray, shape (n, 2)
        Grain centres in ``[0, box)^2``.
    diameters : ndarray, shape (n,)
        Mean exactly 1.
    masses : ndarray, shape (n,)
        ``∝ d^2``, mean 1 (the FIRE dynamics only).
    box : float
        Side of the periodic box (mean diameters).
    pressure : float
        Target pressure ``p`` (units of ``k``).
    internal_pressure : float
        ``P = Σ_b f_b r_b / (2 A)`` of the final state.
    contact : {"harmonic", "hertz"}
    mixture : {"bidisperse", "polydisperse"}
    polydispersity : float
        Relative standard deviation of the diameters (measured).
    seed : int
        The realisation's seed (``-1`` when drawn from a SeedSequence).
    force_tol, pressure_tol : float
        Requested tolerances (units ``p d``; relative).
    max_force_residual : float
        ``max_i |F_i|`` (units of ``k``, absolute).
    converged : bool
        Both tolerances met and the state is physically sensible.
    steps : int
        Minimisation steps, all relaxations together: FIRE steps plus L-BFGS iterations.
    enthalpy : float
        ``U + p A`` at the end.
    uphill_rejections : int
    reason : str
        Why ``converged`` is False ("" otherwise).
    pressures : tuple of float
        Target pressures of the relaxations so far (continuation history, the decompression
        ladder included).
    newton_iterations : int
        Newton iterations of the polish (failed attempts included).
    minimiser : {"lbfgs", "fire"}
        The final stage's minimiser (:data:`MINIMISERS`).
    force_evaluations : int
        Passes over the pair list, all relaxations together: one per FIRE step (its energy
        safeguard's re-evaluations aside) plus every L-BFGS evaluation (line-search trials
        included).
    lbfgs_iterations : int
        L-BFGS iterations (included in ``steps``).
    """

    positions: np.ndarray
    diameters: np.ndarray
    masses: np.ndarray
    box: float
    pressure: float
    internal_pressure: float
    contact: str
    mixture: str
    polydispersity: float
    seed: int
    force_tol: float
    pressure_tol: float
    max_force_residual: float
    converged: bool
    steps: int
    enthalpy: float
    uphill_rejections: int
    reason: str = ""
    pressures: tuple = ()
    newton_iterations: int = 0
    minimiser: str = "fire"
    force_evaluations: int = 0
    lbfgs_iterations: int = 0

    @property
    def n_grains(self) -> int:
        return self.positions.shape[0]

    @property
    def area(self) -> float:
        return self.box * self.box

    @property
    def packing_fraction(self) -> float:
        """``φ = Σ π d_i^2 / 4 / A``."""
        return float(np.sum(np.pi * self.diameters**2) / 4.0 / self.area)

    @property
    def pressure_residual(self) -> float:
        """``|P - p| / p``."""
        return abs(self.internal_pressure - self.pressure) / self.pressure

    @property
    def stiffness(self) -> float:
        """Contact stiffness ``k`` (= 1: the unit of pressure)."""
        return 1.0

    @property
    def alpha(self) -> float:
        """Exponent ``α`` of the contact energy ``k δ^α / α``."""
        return _ALPHA[self.contact]


def _check_pressure(pressure):
    return check_real("pressure", pressure, MIN_PRESSURE, MAX_PRESSURE)


def _check_tols(force_tol, pressure_tol, max_steps):
    ft = check_real("force_tol", force_tol, 0.0, 1.0, strict_minimum=True)
    pt = check_real("pressure_tol", pressure_tol, 0.0, 1.0, strict_minimum=True)
    ms = check_int("max_steps", max_steps, minimum=1)
    return ft, pt, ms


def _rng(seed):
    """The generator of ``seed`` and the int recorded on the packing (``-1``: a SeedSequence).

    ``check_int`` first: an int seed is recorded, and its message names the range.
    """
    if isinstance(seed, np.random.SeedSequence):
        return as_generator(seed), -1
    seed = check_int("seed", seed, minimum=0)
    return as_generator(seed), seed


def _diameters(n, mixture, polydispersity, size_ratio, rng):
    if mixture == "bidisperse":
        d = np.where(np.arange(n) < n // 2, 1.0, size_ratio)
        rng.shuffle(d)
    else:
        u = rng.random(n)
        d = 1.0 + polydispersity * math.sqrt(3.0) * (2.0 * u - 1.0)
    return d / d.mean()


#: Bytes per grain of the arrays a run holds at once, read off the code as for
#: :data:`isostat.packing.gravity.BYTES_PER_GRAIN` (positions, diameters, FIRE state, pair
#: list, ~2 N contacts of Hessian/framework triplets and the elastic moduli's sparse system).
BYTES_PER_GRAIN = 136 + 192 + 2 * 1100
#: Wall time at the default pressure 1e-4, measured on the shared 2-core development machine
#: (one process, numba cache warm, ~1.1 s start-up subtracted): N = 128: 0.1 s, 256: 0.4 s
#: (rigidity and moduli included) -> ``seconds ~ A N^1.5``, A from N = 256.  Kept for 0.2.0:
#: the ladder makes the generation 4-5 times faster at p = 1e-4 (N = 256: 8,971 against
#: 30,755 FIRE steps, 1.13 s against 4.71 s; N = 1000: 14,856 against 79,743 steps, 8.5 s
#: against 43.8 s, mean of seeds 1-3 under a load of ~14), which brings the old law's
#: under-estimate at N = 1000 (measured ~10 s, where the exact rank alone is ~2.5 s) back to
#: about 5 s against its 3.2 s.
SECONDS_COEFF = 1.0e-4
SECONDS_EXPONENT = 1.5


def estimated_resources(n_grains: int, *, exact_rank_grains: int = 0) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds) of :func:`generate_isotropic_packing` and
    the command line's analysis of it, before it runs; ``exact_rank_grains``: when the exact
    rank is asked, its dense (2 N) x (2 N) matrix (8 B per entry) is counted too.

    >>> estimated_resources(10**7).seconds > 3600
    True
    """
    n = max(int(n_grains), 2)
    nbytes = BYTES_PER_GRAIN * n
    if n <= exact_rank_grains:
        nbytes += 8.0 * (2 * n) ** 2
    return ResourceEstimate(float(nbytes), float(SECONDS_COEFF * n**SECONDS_EXPONENT))


def generate_isotropic_packing(n_grains: int, pressure: float, *,
                               contact: ContactLaw = "harmonic",
                               mixture: Mixture = "bidisperse", size_ratio: float = SIZE_RATIO,
                               polydispersity: float = 0.1, seed=0,
                               force_tol: float = DEFAULT_FORCE_TOL,
                               pressure_tol: float = DEFAULT_PRESSURE_TOL,
                               max_steps: int = ISOTROPIC_MAX_STEPS, ladder: bool = True,
                               polish: bool = False, minimiser: Minimiser = "lbfgs",
                               progress: bool = False) -> IsotropicPacking:
    """``N`` frictionless disks in a square periodic box, relaxed at pressure ``p``.

    Random reduced positions at packing fraction ``INITIAL_PACKING_FRACTION`` (overlapping),
    then FIRE down the decompression ladder and L-BFGS at ``p`` (``minimiser``) on the enthalpy
    with the box as a degree of freedom (the box expands or shrinks until the virial pressure
    equals ``p``), to both tolerances.

    Parameters
    ----------
    n_grains : int
        Number of disks, >= 4.
    pressure : float
        Target pressure in units of the contact stiffness, in [1e-8, 0.1].
    contact : {"harmonic", "hertz"}
        One-sided harmonic (``f = k δ``) or Hertzian (``f = k δ^{3/2}``) contacts.
    mixture : {"bidisperse", "polydisperse"}
        50:50 mixture of diameter ratio ``size_ratio`` (standard), or uniform diameters of
        relative standard deviation ``polydispersity``.
    size_ratio : float
        In [1, 3].
    polydispersity : float
        In [0, 0.3] (``"polydisperse"`` only).
    seed : int or numpy.random.SeedSequence
        The realisation (diameters and initial positions).
    force_tol : float
        ``max_i |F_i| <= force_tol · p d`` (units of the typical contact force), in (0, 1].
    pressure_tol : float
        ``|P - p| <= pressure_tol · p``, in (0, 1].
    max_steps : int
        Cap on minimisation steps (FIRE steps and L-BFGS evaluations, all stages together).
    ladder : bool
        Relax at ``LADDER_START_PRESSURE`` first and step down by ``LADDER_FACTOR`` to ``p``
        (default; each intermediate stage to ``LADDER_TOL``); False: straight from the random
        state to ``p`` (the path before 0.2.0: several times more FIRE steps at low ``p``, and
        a packing of slightly lower φ, see the CHANGELOG).
    polish : bool
        Try Newton iterations on the enthalpy once FIRE is within ``NEWTON_START_TOL``
        (off by default: it did not win on this path, see ``NEWTON_START_TOL``); it sits in
        the FIRE loop, so with ``minimiser="lbfgs"`` only a final stage that FIRE takes over
        reaches it.
    minimiser : {"lbfgs", "fire"}
        The final stage's minimiser: compiled L-BFGS on the enthalpy (default; FIRE takes over
        only if it stops short; fewer force evaluations, ~1.1-1.6 times the cost of a FIRE
        step each) or FIRE (the default before 0.2.0, bit for bit).  The ladder's decades
        are FIRE either way; with L-BFGS the last decompression (its last rung to ``p``) is
        taken in ``LADDER_FINAL_SUBSTAGES`` equal pressure ratios, the intermediate stages by
        L-BFGS to ``LADDER_TOL``.  The tolerances and the check of them are the same.
    progress : bool
        A progress line on stderr (stage, FIRE steps, residual).

    Returns
    -------
    IsotropicPacking

    Examples
    --------
    >>> pk = generate_isotropic_packing(64, 1e-3, seed=1)
    >>> pk.converged, abs(pk.internal_pressure / 1e-3 - 1) <= 1e-6
    (True, True)
    """
    n = check_int("n_grains", n_grains, minimum=4)
    p = _check_pressure(pressure)
    check_choice("contact", contact, CONTACT_LAWS)
    check_choice("mixture", mixture, MIXTURES)
    check_choice("minimiser", minimiser, MINIMISERS)
    ratio = check_real("size_ratio", size_ratio, 1.0, 3.0)
    poly = check_real("polydispersity", polydispersity, 0.0, MAX_POLYDISPERSITY)
    ft, pt, ms = _check_tols(force_tol, pressure_tol, max_steps)
    rng, seed_int = _rng(seed)
    d = _diameters(n, mixture, poly, ratio, rng)
    masses = d**2 / np.mean(d**2)
    box = math.sqrt(np.sum(np.pi * d**2) / 4.0 / INITIAL_PACKING_FRACTION)
    s = rng.random((n, 2))
    measured_poly = float(np.std(d) / np.mean(d))
    ladder_p = []
    if ladder:
        q = LADDER_START_PRESSURE
        while q > p * (1.0 + 1e-9):
            ladder_p.append(q)
            q /= LADDER_FACTOR
    substages = 0
    if ladder_p and minimiser == "lbfgs":
        # the last decompression in equal ratios, by L-BFGS (LADDER_FINAL_SUBSTAGES)
        last = ladder_p[-1]
        substages = LADDER_FINAL_SUBSTAGES - 1
        ladder_p += [p * (last / p) ** (1.0 - k / LADDER_FINAL_SUBSTAGES)
                     for k in range(1, LADDER_FINAL_SUBSTAGES)]
    return _relax(s, box, d, masses, p, contact, mixture, measured_poly, seed_int, ft, pt, ms,
                  (), ladder_p, polish, progress, minimiser, substages)


def relax_isotropic(packing: IsotropicPacking, pressure: float, *,
                    force_tol: float | None = None, pressure_tol: float | None = None,
                    max_steps: int = ISOTROPIC_MAX_STEPS, polish: bool = False,
                    minimiser: Minimiser = "lbfgs",
                    progress: bool = False) -> IsotropicPacking:
    """Re-relax a packing at another target pressure (compression or decompression
    continuation), from its positions and box (``polish``, ``minimiser``, ``progress``: as in
    :func:`generate_isotropic_packing`)."""
    p = _check_pressure(pressure)
    check_choice("minimiser", minimiser, MINIMISERS)
    ft, pt, ms = _check_tols(packing.force_tol if force_tol is None else force_tol,
                             packing.pressure_tol if pressure_tol is None else pressure_tol,
                             max_steps)
    s = np.array(packing.positions) / packing.box
    out = _relax(s, packing.box, packing.diameters, packing.masses, p, packing.contact,
                 packing.mixture, packing.polydispersity, packing.seed, ft, pt, ms,
                 packing.pressures, [], polish, progress, minimiser)
    return replace(out, steps=out.steps + packing.steps,
                   uphill_rejections=out.uphill_rejections + packing.uphill_rejections,
                   newton_iterations=out.newton_iterations + packing.newton_iterations,
                   force_evaluations=out.force_evaluations + packing.force_evaluations,
                   lbfgs_iterations=out.lbfgs_iterations + packing.lbfgs_iterations)


def _relax(s, box, diameters, masses, p, contact, mixture, poly, seed, ft, pt, ms, history,
           ladder, polish, progress, minimiser="lbfgs", lbfgs_rungs=0):
    """Relax down ``ladder`` and then at ``p``; with ``minimiser="lbfgs"`` the final stage and
    the last ``lbfgs_rungs`` rungs of the ladder are L-BFGS (the earlier rungs FIRE)."""
    radii = 0.5 * diameters
    alpha = _ALPHA[contact]
    # the stiffest contact sets the time step: harmonic k, Hertz k (3/2) δ^{1/2} with δ ~ p^{2/3}
    kmax = 1.0 if contact == "harmonic" else max(1.5 * max(p, 1e-3) ** (1.0 / 3.0), 1e-2)
    root = math.sqrt(float(masses.min()) / kmax)
    s = np.ascontiguousarray(s, dtype=np.float64)
    tol_f = ft * p
    # a residual below k ulp(box) cannot be resolved in float64
    floor = float(np.spacing(box))
    if tol_f < 8 * floor:
        raise ValueError(f"force_tol {ft:g} p d = {tol_f:.3g} k is below the float64 resolution "
                         f"of the contact forces in a box of side {box:.3g} d (~{8 * floor:.3g} "
                         f"k); use a larger force_tol or pressure")
    rungs = len(ladder) - (lbfgs_rungs if minimiser == "lbfgs" else 0)
    stages = ([(float(q), LADDER_TOL, LADDER_TOL) for q in ladder[:rungs]]
              + [(float(q), *LADDER_SUBSTAGE_TOL) for q in ladder[rungs:]]
              + [(float(p), ft, pt)])
    steps = up = newton_iterations = evaluations = lbfgs_iterations = 0
    box = float(box)
    # the kernels work on the grains in cell order (re-sorted before every chunk), so that a
    # pair's two grains are near in memory; ``order[k]`` is the caller's index of grain k
    order = np.arange(len(s))
    work_masses = np.array(masses, dtype=np.float64)
    with Progress(len(stages), "stages", enabled=progress, label="packing",
                  show_rate=False) as bar:
        for number, (q, f_rel, p_rel) in enumerate(stages):
            final = number == len(stages) - 1
            v = np.zeros_like(s)
            state = np.array([0.0, DT_START * root, FIRE_ALPHA0, 0.0])
            attempts = 0
            # with the polish, the final stage is measured first (0 steps): a state already
            # near balance (a small pressure change) goes to Newton at once
            first = final and polish
            if minimiser == "lbfgs" and number >= len(stages) - 1 - lbfgs_rungs:
                perm = _cell_order(s)
                s, radii, work_masses = s[perm], radii[perm], work_masses[perm]
                order = order[perm]
                s, box, its, evs = _lbfgs_stage(s, box, radii, alpha, q, f_rel * q, p_rel * q,
                                                ms - steps, bar)
                steps += its
                evaluations += evs
                lbfgs_iterations += its
                # then the FIRE loop below: its first call (0 steps when L-BFGS converged)
                # judges the state by the same check as a FIRE-only run
                first = True
            while True:
                chunk = 0 if first else max(1, min(FIRE_CHUNK_STEPS, ms - steps))
                first = False
                perm = _cell_order(s)
                s, v, radii, work_masses = s[perm], v[perm], radii[perm], work_masses[perm]
                order = order[perm]
                box, more, fmax, pint, H, _, n_up, conv = _kern.fire_barostat(
                    s, box, radii, work_masses, 1.0, alpha, q, f_rel * q, p_rel * q, chunk,
                    DT_MAX * root, DT_MIN * root, SKIN, False, v, state, FIRE_N_MIN,
                    FIRE_F_INC, FIRE_F_DEC, FIRE_ALPHA0, FIRE_F_ALPHA, FIRE_INERTIA_CORRECTION)
                steps += more
                evaluations += more
                up += n_up
                bar.note = (f"p = {q:.3g}: {steps} steps, max|F| = {fmax / q:.2g} p d, "
                            f"|P/p - 1| = {abs(pint / q - 1):.2g}")
                bar.update(0)
                if conv or steps >= ms:
                    break
                if (final and polish and fmax <= NEWTON_START_TOL * q
                        and attempts < NEWTON_MAX_ATTEMPTS):
                    attempts += 1
                    its, result = _newton_polish(s, box, radii, alpha, q, f_rel * q, p_rel * q)
                    newton_iterations += its
                    if result is not None:
                        # the kernel's own verdict on the polished state (0 steps if balanced)
                        s[:, :], box = result
                        v[:, :] = 0.0
                        state[:] = (0.0, DT_START * root, FIRE_ALPHA0, 0.0)
            bar.update()
    reason = "" if conv else (f"force residual {fmax:.3g} (tolerance {tol_f:.3g}) or pressure "
                              f"residual {abs(pint - p) / p:.3g} (tolerance {pt:.3g}) not reached "
                              f"after {steps} steps")
    if not (np.all(np.isfinite(s)) and np.isfinite(box) and box > 0):
        conv, reason = False, "the state is not finite"
    pos = np.empty_like(s)
    pos[order] = s * box
    pos -= box * np.floor(pos / box)
    for arr in (pos, diameters, masses):
        arr.setflags(write=False)
    return IsotropicPacking(
        positions=pos, diameters=diameters, masses=masses, box=float(box), pressure=float(p),
        internal_pressure=float(pint), contact=contact, mixture=mixture,
        polydispersity=float(poly), seed=int(seed), force_tol=float(ft),
        pressure_tol=float(pt), max_force_residual=float(fmax), converged=bool(conv),
        steps=int(steps), enthalpy=float(H), uphill_rejections=int(up), reason=reason,
        pressures=tuple(history) + tuple(float(q) for q in ladder) + (float(p),),
        newton_iterations=int(newton_iterations), minimiser=minimiser,
        force_evaluations=int(evaluations), lbfgs_iterations=int(lbfgs_iterations))


def _lbfgs_stage(s, box, radii, alpha, p, tol_f, tol_p, budget, bar):
    """The final stage by compiled L-BFGS from ``(s, box)`` (reduced positions, in cell
    order), in calls of ``LBFGS_CHUNK_EVALUATIONS`` evaluations (the memory carried from one
    to the next) until converged or ``budget`` evaluations are spent.  Returns ``(s, box,
    iterations, evaluations)``; the verdict is left to the caller's FIRE check."""
    n = len(s)
    L0 = float(box)
    z = np.empty(2 * n + 1)
    z[:2 * n] = (L0 * s).ravel()
    z[2 * n] = 0.0
    rows = LBFGS_MEMORY + 1
    # the compact form's history in float64: a float32 one streams half the bytes but took
    # 1.5-2.1 times the evaluations at N = 16384 (the kernel module's docstring)
    S = np.zeros((rows, 2 * n + 1))
    Y = np.zeros_like(S)
    SY, YY = np.zeros((rows, rows)), np.zeros((rows, rows))
    av, bv = np.zeros(rows), np.zeros(rows)
    state = np.array([0.0, 0.0, 0.1])
    iterations = evaluations = 0
    c1, c2 = LBFGS_WOLFE
    while evaluations < budget:
        evs, its, fmax, pint, _, _, _, conv = _kern.lbfgs_compact_barostat(
            z, L0, radii, 1.0, alpha, p, tol_f, tol_p,
            min(LBFGS_CHUNK_EVALUATIONS, budget - evaluations), SKIN, LBFGS_MAX_STEP, c1, c2,
            LBFGS_MEMORY, S, Y, SY, YY, av, bv, state)
        iterations += its
        evaluations += evs
        bar.note = (f"p = {p:.3g}: {iterations} L-BFGS iterations, max|F| = {fmax / p:.2g} p d, "
                    f"|P/p - 1| = {abs(pint / p - 1):.2g}")
        bar.update(0)
        if conv or not np.all(np.isfinite(z)):
            break
    s = np.ascontiguousarray(z[:2 * n].reshape(n, 2) / L0)
    return s, L0 * math.exp(z[2 * n] / L0), iterations, evaluations


def _cell_order(s):
    """A permutation of the grains (reduced positions ``s``) by cells of about one mean
    diameter, rows of cells in turn: neighbours in space become near in memory, so the pair
    pass reads and writes cached lines (the grains' indices are otherwise random)."""
    n = len(s)
    nc = max(1, int(math.sqrt(n)))
    c = np.minimum((np.mod(s, 1.0) * nc).astype(np.int64), nc - 1)
    # serpentine rows: the last cell of a row is next to the first of the next one
    cx = np.where(c[:, 1] % 2 == 0, c[:, 0], nc - 1 - c[:, 0])
    return np.lexsort((cx, c[:, 1]))


def _balance(s, box, radii, alpha, p):
    """Pair list (skin ``SKIN``), forces, enthalpy, virial pressure and ``max|F|`` at a state."""
    pairs = _kern.build_pairs_box(s, box, radii, SKIN)
    F = np.empty_like(s)
    energy, _, virial, fmax = _kern.box_forces(s, box, radii, 1.0, alpha, *pairs, F)
    return pairs, F, energy + p * box * box, virial / (2.0 * box * box), fmax


def _contact_rattlers(n, s, box, radii):
    """Force-bearing contacts ``(i, j)`` and the rattler mask (fewer than 3, iteratively)."""
    pi, pj, npairs = _kern.build_pairs_box(s, box, radii, 0.0)
    pi, pj = pi[:npairs], pj[:npairs]
    rattler = np.zeros(n, dtype=bool)
    while True:
        alive = ~rattler[pi] & ~rattler[pj]
        deg = np.bincount(pi[alive], minlength=n) + np.bincount(pj[alive], minlength=n)
        new = (deg < RATTLER_MIN_CONTACTS) & ~rattler
        if not new.any():
            return (pi, pj), rattler
        rattler |= new


def _newton_polish(s, box, radii, alpha, p, tol_f, tol_p):
    """Newton iterations on the enthalpy over the positions and the box (fixed pressure).

    The sparse Hessian of :func:`isostat.packing._isotropic_kernels.enthalpy_system`
    (stiffness and contact-force terms), one grain pinned (the translations), rattler dofs
    held by a spring ``RATTLER_SHIFT p``; the dense box row and column are eliminated by a
    Schur complement (two solves with one sparse LU of the grain block).  Steps are
    backtracked to an Armijo decrease of ``H`` (or, at its rounding floor, of the residual).
    Returns ``(iterations, (s, box))`` on success and ``(iterations, None)`` when a step is
    not a descent direction (the Hessian is indefinite: FIRE has not found the basin yet),
    the line search fails, or the residual falls too slowly (the contact set is changing);
    ``s`` is not modified.
    """
    n = len(s)
    nb = 2 * n
    s = s.copy()
    pairs, F, H, pint, fmax = _balance(s, box, radii, alpha, p)
    it = 0
    start = max(fmax / tol_f, abs(pint - p) / tol_p)
    while fmax > tol_f or abs(pint - p) > tol_p:
        if it >= NEWTON_MAX_ITER or (it >= 4 and max(fmax / tol_f, abs(pint - p) / tol_p)
                                     > 1e-2 * start):
            return it, None
        it += 1
        rows, cols, vals, grad, deg, ne = _kern.enthalpy_system(s, box, radii, 1.0, alpha, p,
                                                                *pairs)
        rows, cols, vals = rows[:ne], cols[:ne], vals[:ne]
        _, rattler = _contact_rattlers(n, s, box, radii)
        grain = (rows < nb) & (cols < nb)
        A = sp.csc_matrix((vals[grain], (rows[grain], cols[grain])), shape=(nb, nb))
        A = A + sp.diags(np.repeat(rattler, 2) * (RATTLER_SHIFT * p), format="csc")
        col = (cols == nb) & (rows < nb)
        b = np.bincount(rows[col], vals[col], nb)
        c = float(vals[(rows == nb) & (cols == nb)].sum())
        pin = int(np.argmax(np.where(rattler, -1, deg)))
        keep = np.ones(nb, dtype=bool)
        keep[2 * pin:2 * pin + 2] = False
        kk = np.nonzero(keep)[0]
        try:
            y = spla.splu(A[kk][:, kk].tocsc(), permc_spec="COLAMD").solve(
                np.column_stack([-grad[kk], b[kk]]))
        except RuntimeError:        # exactly singular: a floppy grain
            return it, None
        schur = c - float(b[kk] @ y[:, 1])
        dq = np.zeros(nb + 1)
        dq[nb] = (-grad[nb] - float(b[kk] @ y[:, 0])) / schur
        dq[kk] = y[:, 0] - y[:, 1] * dq[nb]
        slope = float(grad @ dq)
        if not (np.all(np.isfinite(dq)) and slope < 0.0 and schur > 0.0):
            return it, None
        big = max(float(np.abs(dq[:nb]).max()), box * abs(float(dq[nb])))
        step = min(1.0, NEWTON_MAX_STEP / max(big, 1e-300))
        g0 = math.hypot(float(np.linalg.norm(F)), 2.0 * box * (pint - p))
        floor = ENERGY_FLOOR_ULPS * np.finfo(float).eps * H
        for _ in range(NEWTON_BACKTRACKS):
            st = s + (step / box) * dq[:nb].reshape(n, 2)
            bt = box * (1.0 + step * float(dq[nb]))
            trial = _balance(st, bt, radii, alpha, p)
            if -step * slope > 1e3 * floor:
                ok = trial[2] <= H + 1e-4 * step * slope
            else:
                g1 = math.hypot(float(np.linalg.norm(trial[1])), 2.0 * bt * (trial[3] - p))
                ok = trial[2] <= H + floor and g1 < (1.0 - 1e-4 * step) * g0
            if ok:
                break
            step *= 0.5
        else:
            return it, None
        s, box = st, bt
        pairs, F, H, pint, fmax = trial
    s -= np.floor(s)
    return it, (s, box)


def isotropic_forces(packing: IsotropicPacking) -> tuple[np.ndarray, float]:
    """Net force on every grain, shape (n, 2) (units of ``k``), and the virial pressure ``P``,
    evaluated afresh by the compiled kernel."""
    s = np.ascontiguousarray(packing.positions / packing.box)
    radii = 0.5 * packing.diameters
    pi, pj, npairs = _kern.build_pairs_box(s, packing.box, radii, 0.0)
    out = np.empty_like(s)
    _, _, virial, _ = _kern.box_forces(s, packing.box, radii, 1.0, packing.alpha, pi, pj,
                                       npairs, out)
    return out, float(virial / (2.0 * packing.area))


# ----------------------------------------------------------------------------- contacts

def find_isotropic_contacts(packing: IsotropicPacking) -> PackingContacts:
    """Force-bearing contacts (overlap > 0), sorted by ``(i, j)``; normals by minimum image."""
    L = packing.box
    s = np.ascontiguousarray(packing.positions / L)
    radii = 0.5 * packing.diameters
    pi, pj, npairs = _kern.build_pairs_box(s, L, radii, 0.0)
    pi, pj = pi[:npairs], pj[:npairs]
    v = packing.positions[pj] - packing.positions[pi]
    v -= L * np.round(v / L)
    dist = np.hypot(v[:, 0], v[:, 1])
    overlap = radii[pi] + radii[pj] - dist
    keep = overlap > 0
    order = np.lexsort((pj[keep], pi[keep]))
    ov = overlap[keep][order]
    force = ov if packing.contact == "harmonic" else ov ** (packing.alpha - 1.0)
    return PackingContacts(i=pi[keep][order].astype(np.int64),
                           j=pj[keep][order].astype(np.int64), force=force, overlap=ov,
                           normal=(v[keep][order] / dist[keep][order, None]).reshape(-1, 2))


def _rattlers(n: int, c: PackingContacts) -> np.ndarray:
    rattler = np.zeros(n, dtype=bool)
    while True:
        alive = ~rattler[c.i] & ~rattler[c.j]
        deg = np.bincount(c.i[alive], minlength=n) + np.bincount(c.j[alive], minlength=n)
        new = (deg < RATTLER_MIN_CONTACTS) & ~rattler
        if not new.any():
            return rattler
        rattler |= new


def count_isotropic_contacts(packing: IsotropicPacking,
                             contacts: PackingContacts | None = None) -> ContactCount:
    """Remove rattlers (< 3 contacts, iteratively) and compare with the Maxwell count
    ``2 n - 2 + 1`` (translations removed, box size added; see the module docstring).

    ``weak_contacts`` counts contacts whose force is below ``10 force_tol p d``.
    """
    if contacts is None:
        contacts = find_isotropic_contacts(packing)
    n = packing.n_grains
    rattler = _rattlers(n, contacts)
    alive = ~rattler[contacts.i] & ~rattler[contacts.j]
    n_nr = int(n - rattler.sum())
    m = int(alive.sum())
    maxwell = 2 * n_nr - 2 + 1 if n_nr else 0
    excess = m - maxwell
    ov = contacts.overlap[alive]
    return ContactCount(
        n_grains=n, rattlers=rattler, n_rattlers=int(rattler.sum()), contacts=m,
        floor_contacts=0, maxwell_count=maxwell, excess_contacts=excess,
        excess_coordination=(2.0 * excess / n_nr) if n_nr else float("nan"),
        weak_contacts=int((contacts.force[alive] < 10 * packing.force_tol
                           * packing.pressure).sum()),
        mean_overlap=float(ov.mean()) if m else 0.0,
        max_overlap=float(ov.max()) if m else 0.0)


@dataclass(frozen=True)
class IsotropicNetwork:
    """The non-rattler contact network as a doubly periodic framework.

    Attributes
    ----------
    framework : isostat.elastic.framework.Framework
        Joints = non-rattler grains (increasing index), one bar per contact between them,
        ``period_x = period_y = box``, bar stiffness ``U''(δ)`` (``k`` harmonic,
        ``(3/2) k δ^{1/2}`` Hertz); no fixed joint (translations are the declared zero modes).
    grain : ndarray, shape (n_nr,)
        Packing index of each joint.
    force, overlap : ndarray, shape (m,)
    bond_vectors : ndarray, shape (m, 2)
        Minimum-image vectors ``r_b`` (from ``bonds[:, 0]`` to ``bonds[:, 1]``).
    """

    framework: object
    grain: np.ndarray
    force: np.ndarray
    overlap: np.ndarray
    bond_vectors: np.ndarray


def isotropic_framework(packing: IsotropicPacking,
                        contacts: PackingContacts | None = None) -> IsotropicNetwork:
    """The non-rattler contact network of ``packing`` (:class:`IsotropicNetwork`)."""
    if contacts is None:
        contacts = find_isotropic_contacts(packing)
    rattler = _rattlers(packing.n_grains, contacts)
    alive = ~rattler[contacts.i] & ~rattler[contacts.j]
    grain = np.nonzero(~rattler)[0]
    joint = -np.ones(packing.n_grains, dtype=np.int64)
    joint[grain] = np.arange(len(grain))
    bonds = np.column_stack([joint[contacts.i[alive]], joint[contacts.j[alive]]])
    ov = contacts.overlap[alive]
    kb = np.ones(len(ov)) if packing.contact == "harmonic" else 1.5 * np.sqrt(ov)
    fw = Framework(positions=np.asarray(packing.positions)[grain], bonds=bonds,
                   period_x=packing.box, period_y=packing.box, stiffness=kb)
    return IsotropicNetwork(framework=fw, grain=grain, force=contacts.force[alive], overlap=ov,
                            bond_vectors=fw.bond_vectors())


@dataclass(frozen=True)
class IsotropicRigidity:
    """Exact-rank rigidity of an isotropic packing's contact network (module docstring).

    Attributes
    ----------
    rank : int
        Exact rank of the fixed-box compatibility matrix (:func:`isostat.elastic.linalg.exact_rank`).
    contacts, grains : int
        ``m`` bars, ``n`` non-rattler grains.
    maxwell_count : int
        ``2 n - 2 + 1``.
    n_redundant : int
        Self-stresses with the box free: ``m - rank - 1`` (``m - rank`` when the fixed-box
        network has no self-stress, see below).
    floppy_modes : int
        Mechanisms besides the translations, the box size included:
        ``2 n - 1 - rank - 1`` (``2 n - 1 - rank``: then the box mode is floppy, the packing is
        not jammed at the resolution of its forces).
    virial : float
        ``Σ f_b r_b``.  With a fixed-box self-stress (``m > rank``) the contact forces are one,
        with ``Σ f r = 2 p A > 0``: the box column is independent and the rank with the box is
        ``rank + 1``.
    isostatic, rigid : bool
    method : str
    """

    rank: int
    contacts: int
    grains: int
    maxwell_count: int
    n_redundant: int
    floppy_modes: int
    virial: float
    isostatic: bool
    rigid: bool
    method: str = "exact-rank"


def isotropic_rigidity(packing: IsotropicPacking,
                       network: IsotropicNetwork | None = None) -> IsotropicRigidity:
    """Rigidity verdict from the exact rank (slow reference-grade: ~seconds at 1000 grains)."""
    if network is None:
        network = isotropic_framework(packing)
    fw = network.framework
    n, m = fw.n_joints, fw.n_bonds
    rank = exact_rank(fw, joints="all") if m else 0
    virial = float(np.sum(network.force * np.hypot(*network.bond_vectors.T)))
    # the box column c_b = r_b is outside the column space of A iff some fixed-box
    # self-stress s has s · c != 0; the contact forces are one (virial > 0) whenever the
    # fixed-box network has a self-stress at all.  Without one (m == rank: the forces balance
    # only to within the tolerance) c lies in the column space and the box adds no rank.
    box_rank = 1 if (m > rank and virial > 0) else 0
    redundant = m - rank - box_rank
    floppy = max(2 * n - 2 + 1, 0) - rank - box_rank
    return IsotropicRigidity(rank=int(rank), contacts=m, grains=n,
                             maxwell_count=2 * n - 1 if n else 0, n_redundant=int(redundant),
                             floppy_modes=int(floppy), virial=virial,
                             isostatic=bool(redundant == 0 and floppy == 0),
                             rigid=bool(floppy == 0))
