"""Compression-only disk packings under gravity: stiff grains make isostatic networks.

The paper's central claim (§2.1, model §8): the contact network of a
polydisperse, frictionless, cohesionless packing becomes exactly isostatic as
the stiffness-to-load ratio grows, because self-stresses (of order ``k ε``)
would need tensile contacts.  This module turns the argument into a
measurement:

* :func:`generate_packing` — ``N`` polydisperse disks dropped under gravity on
  a rigid floor, periodic in ``x``, one-sided harmonic contacts of stiffness
  ``k``, relaxed to static equilibrium by a compiled FIRE minimiser with
  cell-list neighbour search (finished by safeguarded Newton iterations and
  checked to be a local minimum), to ``max_i |F_i| <= force_tol * w``.
* :func:`find_contacts`, :func:`count_contacts` — the force-bearing contact
  network, rattlers, and the Maxwell count of the non-rattler grains.
* :func:`contact_framework` — the network as an :class:`isostat.framework.Framework`
  (floor contacts are bars to fixed floor joints directly below the grain).
* :func:`stiffness_sweep`, :func:`fit_excess_scaling` — the excess contact
  number over many decades of ``w / (k d)`` and its scaling exponent.
* :func:`force_decomposition` — the paper's eq. "superposition",
  ``f = f^s + f^l``, on the elastic network of a packing.
* :func:`seven_disk_example` — the overconstrained hexagonal cluster of
  Fig. "degenerate" and which contact opens when one radius is detuned.
* :func:`packing_susceptibility` — the susceptibility ``D`` (model §5) of a
  packing's contact network to a unit shift of one floor contact.

Units
-----
Mean grain diameter ``d = 1``; grain weight ``w_i = m_i g`` with ``g = 1`` and
masses proportional to the disk area, normalised so the mean weight is 1.
Stiffness ``k`` is in units of ``w / d``; a contact force is ``k * overlap``.
The control parameter is the **load-to-stiffness ratio** ``w / (k d) = 1 / k``:
the overlap a single grain weight produces.  Under gravity the load grows with
depth, so the local overlap at ``n`` layers below the surface is about
``n w / (k d)``; :class:`SweepPoint` also records the measured mean overlap.

Resolution
----------
Positions are float64, so a contact force is resolved only to about
``k ulp(y_max)`` per contact: at ``k = 1e8`` and a pile 20 diameters high that
is ~4e-7 w, at ``k = 1e8`` and 70 diameters ~1.4e-6 w.  The default tolerance
``1e-6 w`` is therefore reachable up to ``k ~ 1e8`` for piles of a few hundred
grains and ``k ~ 1e7`` for ``N ~ 5000``; beyond that ``converged`` is False
(stated, not hidden).

Counting
--------
With a flat frictionless floor and periodic sides, a uniform horizontal
translation of all grains is always a zero mode (floor contacts are vertical
bars), so a rigid contact network of ``n`` non-rattler grains needs
``2 n - 1`` contacts: the **Maxwell count** here is ``2 n - 1`` and the
network is isostatic when it has exactly that many contacts and no
self-stress.  Under gravity a grain is stable with two contacts (the weight is
an external load), so a **rattler** is a grain left with fewer than two
force-bearing contacts (the floor counts as one) after iteratively removing
rattlers — in practice only grains resting alone on the floor.

References
----------
C. F. Moukarzel (1998), §2.1, eq. (superposition), Figs. "packs" and "degenerate";
model §5, §8.
E. Bitzek et al., Phys. Rev. Lett. 97, 170201 (2006) (FIRE).
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003)
(``z - z_iso ~ (phi - phi_c)^{1/2} ~ (p/k)^{1/2}`` for harmonic contacts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from isostat import _packing_kernels as _kern
from isostat._validate import check_int, check_real
from isostat.elastic_system import ElasticSolution, bond_force_changes, solve_elastic
from isostat.framework import Framework
from isostat.linalg import (MaxwellCount, compatibility_matrix, degrees_of_freedom,
                            exact_rank, maxwell_count, numerical_rank)
from isostat.rigidity import RigidityResult, analyze_rigidity
from isostat.solvers import ElasticMethod, check_choice, deprecated_alias

__all__ = [
    "DEFAULT_FORCE_TOL", "JAMMING_EXPONENT", "Packing", "PackingContacts", "ContactCount",
    "ContactFramework", "generate_packing", "relax_packing", "find_contacts", "count_contacts",
    "contact_framework", "rigidity_of_packing", "self_stress_count", "SweepPoint",
    "StiffnessSweep", "ExcessScalingFit", "stiffness_sweep", "fit_excess_scaling",
    "ForceDecomposition", "force_decomposition", "degenerate_outer_radius", "SevenDiskRecord",
    "seven_disk_cluster", "seven_disk_example", "PackingSusceptibility",
    "packing_susceptibility", "packing_forces", "PackingRigidity", "SUSCEPTIBILITY_SOLVERS",
    "EXACT_RIGIDITY_MAX_GRAINS",
]

#: Solvers of :func:`packing_susceptibility` (elastic methods of
#: :func:`isostat.elasticity.solve_elastic`; a packing has no exact engine).
SUSCEPTIBILITY_SOLVERS = ("auto", "direct", "pcg", "cg", "dense")

#: Default force-balance tolerance, in units of the mean grain weight.
DEFAULT_FORCE_TOL = 1e-6
#: Literature exponent for harmonic contacts: ``z - z_iso ~ (p / k)^{1/2}`` (O'Hern et al. 2003).
JAMMING_EXPONENT = 0.5
#: Largest polydispersity (relative standard deviation of the diameters) accepted.
MAX_POLYDISPERSITY = 0.3
#: Verlet skin of the neighbour list, in mean diameters.
SKIN = 0.2
#: Soft deposition stiffness per expected layer of grains: the first relaxation
#: uses ``k0 = K_START_PER_LAYER * layers`` so the bottom overlap is ~2 % of d.
K_START_PER_LAYER = 50.0
#: Stiffness continuation factor between relaxation stages.
K_STAGE_FACTOR = 10.0
#: Tolerance of the intermediate (not final) continuation stages.
STAGE_FORCE_TOL = 1e-2
#: FIRE time steps in units of ``sqrt(m_min / k)``: stability of the
#: semi-implicit Euler step needs ``dt < 2 / omega_max`` with
#: ``omega_max^2 <= 2 z_max k / m_min`` (Gershgorin, ``z_max ~ 7``).
DT_MAX = 0.6
DT_START = 0.1
DT_MIN = 1e-3
#: FIRE relaxes to this residual (units of w); Newton iterations take it to the tolerance.
NEWTON_START_TOL = 1e-2
NEWTON_MAX_ITER = 50
#: Newton uses the full Hessian (with the prestress term) below this residual (units w).
NEWTON_FULL_TOL = 1e-1
NEWTON_MAX_STEP = 0.05
NEWTON_BACKTRACKS = 30
#: A balanced state whose lowest Hessian eigenvalue is below ``-this`` (units w/d) is a
#: saddle: the final stage is pushed along that mode (by ``SADDLE_KICK`` d at most) and
#: relaxed again, at most ``MAX_SADDLE_ESCAPES`` times.
SADDLE_CURVATURE_TOL = 1e-6
SADDLE_KICK = 1e-2
MAX_SADDLE_ESCAPES = 5
#: stiffness_sweep records the exact-rank rigidity verdict up to this many grains (the
#: modular elimination costs ~1.6 s at 1000 grains, ~4x per doubling).
EXACT_RIGIDITY_MAX_GRAINS = 1000
#: Default cap on FIRE steps per relaxation stage.
DEFAULT_MAX_STEPS = 2_000_000


# ----------------------------------------------------------------------------- records

@dataclass(frozen=True)
class Packing:
    """A relaxed disk packing under gravity.

    Attributes
    ----------
    positions : ndarray, shape (n, 2)
        Grain centres; ``x`` wrapped into ``[0, width)``, floor at ``y = 0``.
    diameters : ndarray, shape (n,)
        Grain diameters (mean exactly 1).
    weights : ndarray, shape (n,)
        Grain weights = masses (``g = 1``), proportional to ``d^2``, mean exactly 1.
    width : float
        Lateral period (mean diameters).
    stiffness : float
        Contact stiffness ``k`` (units ``w / d``), grain–grain and grain–floor.
    polydispersity : float
        Relative standard deviation of the diameter distribution (uniform).
    seed : int
        Seed of the realisation.
    force_tol : float
        Requested tolerance: ``max_i |F_i| <= force_tol`` (units of mean weight).
    max_force_residual : float
        Achieved ``max_i |F_i|`` over all grains (units of mean weight).
    converged : bool
        ``max_force_residual <= force_tol``.
    steps : int
        FIRE steps, all stages together.
    energy : float
        Potential energy (elastic + gravitational) at the end.
    uphill_rejections : int
        FIRE steps undone by the energy safeguard.
    stages : tuple of float
        Stiffnesses of the continuation stages (last one = ``stiffness``).
    stage_steps : tuple of int
        FIRE steps of each stage.
    lowest_curvature : float
        Lowest eigenvalue of the energy Hessian at the end (units ``w / d``;
        translation pinned); ``>= -1e-6`` means a local minimum, not a saddle.
    saddle_escapes : int
        Times the final stage was pushed off a saddle and relaxed again.
    """

    positions: np.ndarray
    diameters: np.ndarray
    weights: np.ndarray
    width: float
    stiffness: float
    polydispersity: float
    seed: int
    force_tol: float
    max_force_residual: float
    converged: bool
    steps: int
    energy: float
    uphill_rejections: int
    stages: tuple
    stage_steps: tuple
    lowest_curvature: float = float("nan")
    saddle_escapes: int = 0

    @property
    def is_stable(self) -> bool:
        """Converged to a local minimum (no negative curvature beyond rounding)."""
        return self.converged and self.lowest_curvature > -SADDLE_CURVATURE_TOL

    @property
    def n_grains(self) -> int:
        return self.positions.shape[0]

    @property
    def load_ratio(self) -> float:
        """The control parameter ``w / (k d)`` (mean weight over stiffness times mean diameter)."""
        return 1.0 / self.stiffness


@dataclass(frozen=True)
class PackingContacts:
    """Force-bearing contacts (overlap > 0) of a packing.

    Attributes
    ----------
    i, j : ndarray, shape (m,), int64
        Grain indices, ``i < j``; ``j = -1`` marks a floor contact of grain ``i``.
    force : ndarray, shape (m,)
        Compressive contact force ``k * overlap`` (> 0, units of mean weight).
    overlap : ndarray, shape (m,)
        ``r_i + r_j - |x_i - x_j|`` (or ``r_i - y_i`` at the floor), > 0.
    normal : ndarray, shape (m, 2)
        Unit vector from grain ``i`` towards ``j`` (``(0, -1)`` at the floor), minimum image.
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    overlap: np.ndarray
    normal: np.ndarray

    @property
    def n_contacts(self) -> int:
        return len(self.i)

    @property
    def is_floor(self) -> np.ndarray:
        return self.j < 0


@dataclass(frozen=True)
class ContactCount:
    """Isostaticity count of a packing's contact network.

    Attributes
    ----------
    n_grains : int
    rattlers : ndarray, shape (n,), bool
        Grains with < 2 force-bearing contacts (iteratively).
    n_rattlers : int
    contacts : int
        Force-bearing contacts among non-rattlers, floor contacts included.
    floor_contacts : int
    maxwell_count : int
        ``2 n_nr - 1`` (``n_nr`` non-rattler grains; the -1 is the global
        horizontal translation that vertical floor bars cannot remove).
    excess_contacts : int
        ``contacts - maxwell_count`` (>= 0 for a rigid network).
    excess_coordination : float
        ``Δz = 2 excess_contacts / n_nr``, the analogue of ``z - z_iso``.
    weak_contacts : int
        Contacts whose force is below ``10 * force_tol`` (not resolved by the tolerance).
    mean_overlap, max_overlap : float
        Over the counted contacts (mean diameters).
    """

    n_grains: int
    rattlers: np.ndarray
    n_rattlers: int
    contacts: int
    floor_contacts: int
    maxwell_count: int
    excess_contacts: int
    excess_coordination: float
    weak_contacts: int
    mean_overlap: float
    max_overlap: float

    @property
    def is_isostatic_count(self) -> bool:
        """Contacts equal the Maxwell count (necessary for isostaticity)."""
        return self.excess_contacts == 0


@dataclass(frozen=True)
class ContactFramework:
    """The contact network of a packing as a bar-joint framework.

    Attributes
    ----------
    framework : Framework
        Joints ``0 … n_nr-1`` are the non-rattler grains (in increasing grain
        index), then one **fixed** floor joint per floor contact at ``(x_i, 0)``
        directly below its grain; bars in the order of ``contacts`` (rattler
        contacts dropped); ``period_x = width``; every bar has stiffness ``k``.
    grain : ndarray, shape (n_nr,), int64
        Packing grain index of each free joint.
    force : ndarray, shape (m,)
        Contact force on each bar (compressive > 0).
    is_floor : ndarray, shape (m,), bool
    """

    framework: Framework
    grain: np.ndarray
    force: np.ndarray
    is_floor: np.ndarray

    @property
    def n_grains(self) -> int:
        return len(self.grain)


# ----------------------------------------------------------------------------- generation

def _check_common(polydispersity, force_tol, max_steps):
    p = check_real("polydispersity", polydispersity, 0.0, MAX_POLYDISPERSITY)
    tol = check_real("force_tol", force_tol, 0.0, 1.0, strict_minimum=True)
    steps = check_int("max_steps", max_steps, minimum=1)
    return p, tol, steps


def _draw_diameters(n: int, polydispersity: float, rng: np.random.Generator) -> np.ndarray:
    # uniform distribution of relative standard deviation `polydispersity`
    u = rng.random(n)
    d = 1.0 + polydispersity * math.sqrt(3.0) * (2.0 * u - 1.0)
    return d / d.mean()


def _default_width(n: int) -> float:
    return float(max(4, round(math.sqrt(n))))


def _initial_positions(diameters, width, rng):
    # jittered square grid of pitch >= the largest diameter: no initial overlaps
    n = len(diameters)
    pitch = diameters.max() * 1.02
    ncol = max(1, int(width // pitch))
    pitch_x = width / ncol
    order = rng.permutation(n)
    pos = np.empty((n, 2))
    for slot, g in enumerate(order):
        row, col = divmod(slot, ncol)
        free_x = pitch_x - diameters[g]
        free_y = pitch - diameters[g]
        pos[g, 0] = (col + 0.5) * pitch_x + (rng.random() - 0.5) * free_x
        pos[g, 1] = (row + 0.5) * pitch + (rng.random() - 0.5) * free_y + 0.5 * (pitch - 1.0)
    return pos


def _fire(pos, radii, weights, k, period, field, force_tol, max_steps, trace_len=0,
          centre=(0.0, 0.0)):
    root_m = math.sqrt(weights.min() / k)
    return _kern.fire_minimise(pos, radii, weights, float(k), float(period), field,
                               np.asarray(centre, dtype=np.float64), float(force_tol),
                               int(max_steps), DT_START * root_m, DT_MAX * root_m,
                               DT_MIN * root_m, SKIN, int(trace_len))


def _stage_stiffnesses(k_start: float, k_target: float) -> list[float]:
    # geometric ladder from k_start to k_target, no step above K_STAGE_FACTOR
    if k_target <= k_start:
        return [k_target]
    n = math.ceil(math.log(k_target / k_start) / math.log(K_STAGE_FACTOR) - 1e-9)
    ratio = (k_target / k_start) ** (1.0 / n)
    return [k_start * ratio**i for i in range(n)] + [k_target]


def _expected_layers(diameters, width) -> float:
    area = float(np.sum(np.pi * diameters**2 / 4))
    return area / (0.8 * width)


def generate_packing(n_grains: int, *, stiffness: float = 1e6, polydispersity: float = 0.1,
                     width: float | None = None, seed: int = 0,
                     force_tol: float = DEFAULT_FORCE_TOL,
                     max_steps: int = DEFAULT_MAX_STEPS) -> Packing:
    """Deposit ``n_grains`` polydisperse disks under gravity and relax to static equilibrium.

    Protocol: grains on a jittered grid above the floor (no overlaps) fall and
    are relaxed at a soft stiffness ``k0 = 50 × (expected layers)`` (bottom
    overlaps ~2 % of d); the stiffness is then raised geometrically, by
    factors of at most 10, to ``stiffness``, re-relaxing from the previous
    state each time (intermediate stages to ``1e-2 w``, the last to
    ``force_tol``).  Each relaxation is FIRE (compiled, cell-list Verlet
    neighbour list, energy safeguard) down to ``1e-2 w``, then Newton iterations with the exact sparse Hessian and an
    energy-descent line search (FIRE needs ``~ sqrt(k d / w)`` steps per
    decade near isostaticity, Newton a few solves); if Newton fails FIRE goes
    a decade further first.  The final state is checked for negative
    curvature (a balanced compressed mechanism is a saddle): if found, it is
    pushed along the unstable mode and relaxed again (``saddle_escapes``).

    Parameters
    ----------
    n_grains : int
        Number of disks, >= 2.
    stiffness : float
        Contact stiffness ``k`` in units of ``w / d`` (> 0, <= 1e10).
    polydispersity : float
        Relative standard deviation of the (uniform) diameter distribution, in [0, 0.3].
    width : float or None
        Lateral period in mean diameters; default ``max(4, round(sqrt(n_grains)))``.
        Must be >= ``2 (d_max + skin)`` so the minimum image is unique.
    seed : int
        Seed of the realisation (diameters and initial positions).
    force_tol : float
        Force-balance tolerance in units of the mean grain weight, in (0, 1].
    max_steps : int
        Cap on FIRE steps per continuation stage.

    Returns
    -------
    Packing
        ``converged`` tells whether the final tolerance was reached.

    Examples
    --------
    >>> p = generate_packing(20, stiffness=1e4, seed=1)
    >>> p.converged, p.max_force_residual <= p.force_tol
    (True, True)
    """
    n = check_int("n_grains", n_grains, minimum=2)
    k = check_real("stiffness", stiffness, 0.0, 1e10, strict_minimum=True)
    p, tol, steps = _check_common(polydispersity, force_tol, max_steps)
    seed = check_int("seed", seed, minimum=0)
    rng = np.random.default_rng(seed)
    diameters = _draw_diameters(n, p, rng)
    if width is None:
        width = _default_width(n)
    width = check_real("width", width, 2.0 * (diameters.max() + SKIN), 1e6)
    weights = diameters**2 / np.mean(diameters**2)
    pos = _initial_positions(diameters, width, rng)
    k0 = K_START_PER_LAYER * max(1.0, _expected_layers(diameters, width))
    return _relax(pos, diameters, weights, width, _stage_stiffnesses(k0, k), p, seed, tol, steps)


def relax_packing(packing: Packing, stiffness: float, *, force_tol: float | None = None,
                  max_steps: int = DEFAULT_MAX_STEPS) -> Packing:
    """Change the stiffness of a relaxed packing and re-relax from its positions.

    Used for stiffness continuation (:func:`stiffness_sweep`): the same grains,
    quasi-statically stiffened or softened.

    Parameters
    ----------
    packing : Packing
    stiffness : float
        New contact stiffness (units ``w / d``), in (0, 1e10].
    force_tol : float or None
        Default: the packing's tolerance.
    max_steps : int
    """
    k = check_real("stiffness", stiffness, 0.0, 1e10, strict_minimum=True)
    tol = packing.force_tol if force_tol is None else force_tol
    _, tol, steps = _check_common(packing.polydispersity, tol, max_steps)
    out = _relax(packing.positions.copy(), packing.diameters, packing.weights, packing.width,
                 [k], packing.polydispersity, packing.seed, tol, steps)
    return _replace_history(out, packing)


def _replace_history(new: Packing, old: Packing) -> Packing:
    from dataclasses import replace
    return replace(new, steps=old.steps + new.steps,
                   saddle_escapes=old.saddle_escapes + new.saddle_escapes,
                   uphill_rejections=old.uphill_rejections + new.uphill_rejections,
                   stages=old.stages + new.stages,
                   stage_steps=old.stage_steps + new.stage_steps)


def _gravity_forces(pos, radii, weights, k, width, pairs):
    out = np.empty_like(pos)
    pi, pj, npairs = pairs
    energy, _, fmax, _, _ = _kern.compute_forces(pos, radii, weights, k, pi, pj, npairs, width,
                                                 _kern.FIELD_GRAVITY, np.zeros(2), out,
                                                 np.zeros_like(pos))
    return out, energy, fmax


def _hessian(pos, radii, k, width, pairs, geometric=True):
    """Sparse Hessian (2n × 2n) of the contact energy at ``pos`` (gravity is linear).

    For a compressed pair ``U = k (σ - r)^2 / 2``: block
    ``k n n^T - (f / r)(I - n n^T)`` with ``f = k (σ - r)`` (the second, negative
    term is the geometric softening by the compressive prestress).
    """
    import scipy.sparse as sp

    n = len(pos)
    pi, pj, npairs = pairs
    pi, pj = pi[:npairs], pj[:npairs]
    d = pos[pj] - pos[pi]
    d[:, 0] -= width * np.round(d[:, 0] / width)
    r = np.hypot(d[:, 0], d[:, 1])
    sigma = radii[pi] + radii[pj]
    on = r < sigma
    pi, pj, d, r, sigma = pi[on], pj[on], d[on], r[on], sigma[on]
    nv = d / r[:, None]
    f = k * (sigma - r)
    g = f / r if geometric else np.zeros_like(r)
    B = (k + g)[:, None, None] * nv[:, :, None] * nv[:, None, :]
    B -= g[:, None, None] * np.eye(2)[None]
    rows, cols, vals = [], [], []
    for a, b, sign in ((pi, pi, 1.0), (pj, pj, 1.0), (pi, pj, -1.0), (pj, pi, -1.0)):
        for p in range(2):
            for q in range(2):
                rows.append(2 * a + p)
                cols.append(2 * b + q)
                vals.append(sign * B[:, p, q])
    floor = np.nonzero(pos[:, 1] < radii)[0]
    rows.append(2 * floor + 1)
    cols.append(2 * floor + 1)
    vals.append(np.full(len(floor), float(k)))
    return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(2 * n, 2 * n))


def _stiff_dofs(H) -> np.ndarray:
    """Dofs with any Hessian entry (a grain resting alone on the floor has none along x;
    the diagonal itself can be negative under compression)."""
    H = H.tocsc()
    return np.diff(H.indptr) > 0


def _energy_scale(pos, weights, energy):
    return float(np.sum(weights * np.abs(pos[:, 1]))) + abs(energy)


def _newton_polish(pos, radii, weights, k, width, tol, max_iter=NEWTON_MAX_ITER):
    """Newton iterations on the force balance, from a FIRE-relaxed state.

    Near the isostatic limit the Hessian's softest modes are set by the
    prestress (``~ w / d``) and its stiffest by ``k``, so FIRE needs
    ``~ sqrt(k d / w)`` steps per decade of residual; Newton with the exact
    sparse Hessian (the contact set re-evaluated every iteration) converges in
    a few solves.  Steps are backtracked until ``|F|_2`` decreases; the
    horizontal translation (a zero mode, unloaded) is removed by pinning
    ``x_0``.  Works in place on ``pos``; returns ``(iterations, max_force,
    energy, converged)`` and gives up (leaving the best state) when a step
    fails to reduce the residual.
    """
    import scipy.sparse.linalg as spla

    reach = 2.0 * radii.max() + SKIN
    pairs = _kern.build_pairs(pos, width, reach)
    ref = pos.copy()
    F, energy, fmax = _gravity_forces(pos, radii, weights, k, width, pairs)
    it = 0
    gauss_newton = False
    while fmax > tol and it < max_iter:
        it += 1
        # far from balance (e.g. just after a stiffness change, when the prestress
        # is k_new/k_old times too large) the full Hessian is indefinite: use the
        # positive semi-definite Gauss-Newton part k A^T A until forces are close
        H = _hessian(pos, radii, k, width, pairs,
                     geometric=not gauss_newton and fmax < NEWTON_FULL_TOL)
        # pin the translation (x of the best-connected grain) and any dof without
        # stiffness (a grain resting alone on the floor has none along x)
        diag = H.diagonal()
        free = _stiff_dofs(H)
        free[2 * int(np.argmax(np.abs(diag[0::2])))] = False
        keep = np.nonzero(free)[0]
        try:
            dx = np.zeros(2 * len(pos))
            dx[keep] = spla.splu(H[keep][:, keep], permc_spec="COLAMD").solve(F.ravel()[keep])
        except RuntimeError:  # singular (a floppy grain): leave it to FIRE
            break
        if not np.all(np.isfinite(dx)):
            break
        dx = dx.reshape(-1, 2)
        slope = float(np.sum(F * dx))  # -dE/dalpha at alpha = 0
        if not slope > 0:  # not a descent direction: the Hessian is indefinite here
            if gauss_newton:
                break
            gauss_newton = True
            continue
        gauss_newton = False
        norm0 = np.linalg.norm(F)
        floor = 64 * np.finfo(float).eps * _energy_scale(pos, weights, energy)
        # trust region: no grain moves more than NEWTON_MAX_STEP d in one step
        alpha = min(1.0, NEWTON_MAX_STEP / max(float(np.abs(dx).max()), 1e-300))
        accepted = False
        for _ in range(NEWTON_BACKTRACKS):
            trial = pos + alpha * dx
            if np.max(np.sum((trial - ref) ** 2, axis=1)) > (0.5 * SKIN) ** 2:
                tpairs = _kern.build_pairs(trial, width, reach)
            else:
                tpairs = pairs
            Ft, et, ft = _gravity_forces(trial, radii, weights, k, width, tpairs)
            if alpha * slope > 1e3 * floor:
                # energy resolvable: Armijo descent, so saddles are not targets
                ok = et <= energy - 1e-4 * alpha * slope
            else:
                # at the rounding floor of the energy: the residual decides
                ok = et <= energy + floor and np.linalg.norm(Ft) < (1 - 1e-4 * alpha) * norm0
            if ok:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            break
        pos[:, :] = trial
        if tpairs is not pairs:
            pairs, ref = tpairs, trial.copy()
        F, energy, fmax = Ft, et, ft
    return it, fmax, energy, fmax <= tol


def _lowest_mode(pos, radii, k, width, pairs):
    """Lowest eigenvalue (units w/d) and eigenvector (n, 2) of the Hessian.

    The translation (``x`` of the best-connected grain) and stiffness-free
    dofs are pinned.  Shift-invert about a Gershgorin lower bound of the
    geometric (prestress) part, below every eigenvalue, so the eigenvalue of
    ``(H - σ)^{-1}`` of largest value belongs to the lowest ``λ``.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n = len(pos)
    H = _hessian(pos, radii, k, width, pairs)
    diag = H.diagonal()
    free = _stiff_dofs(H)
    free[2 * int(np.argmax(np.abs(diag[0::2])))] = False
    keep = np.nonzero(free)[0]
    Hk = H[keep][:, keep].tocsc()
    pi, pj, npairs = pairs
    d = pos[pj[:npairs]] - pos[pi[:npairs]]
    d[:, 0] -= width * np.round(d[:, 0] / width)
    r = np.hypot(d[:, 0], d[:, 1])
    sigma_ij = radii[pi[:npairs]] + radii[pj[:npairs]]
    g = np.where(r < sigma_ij, k * (sigma_ij - r) / r, 0.0)
    load = np.bincount(pi[:npairs], g, n) + np.bincount(pj[:npairs], g, n)
    shift = -2.0 * float(load.max(initial=0.0)) - 1.0
    lu = spla.splu((Hk - shift * sp.identity(len(keep), format="csc")).tocsc())
    op = spla.LinearOperator(Hk.shape, matvec=lu.solve, dtype=np.float64)
    mu, vec = spla.eigsh(op, k=1, which="LA", tol=1e-8, maxiter=5000,
                         v0=np.cos(np.arange(len(keep)) * 0.7))
    full = np.zeros(2 * n)
    full[keep] = vec[:, 0]
    return float(shift + 1.0 / mu[0]), full.reshape(n, 2)


def _relax_stage(pos, radii, weights, k, width, stage_tol, max_steps):
    """FIRE, then Newton once FIRE has converged a few decades (see ``_newton_polish``).

    If Newton fails, FIRE goes a decade further first.  (Newton straight after
    a stiffness change fails: contacts open and the grains must rearrange,
    which FIRE does.)  Returns ``(steps, fmax, energy, converged, uphill)``.
    """
    steps, n_up = 0, 0
    fire_tol = NEWTON_START_TOL
    while True:
        fire_tol = max(fire_tol, stage_tol)
        more, fmax, energy, _, up, _, converged = _fire(
            pos, radii, weights, k, width, _kern.FIELD_GRAVITY, fire_tol,
            max(1, max_steps - steps))
        steps += more
        n_up += up
        if not converged or fmax <= stage_tol:
            return steps, fmax, energy, converged, n_up
        saved = pos.copy()
        _, fmax_n, energy_n, conv_n = _newton_polish(pos, radii, weights, k, width, stage_tol)
        if conv_n:
            return steps, fmax_n, energy_n, True, n_up
        pos[:, :] = saved
        fire_tol *= 0.1


def _relax(pos, diameters, weights, width, stages, polydispersity, seed, tol, max_steps):
    radii = 0.5 * diameters
    total_steps = 0
    uphill = 0
    stage_steps = []
    escapes = 0
    lowest = float("nan")
    for s, k in enumerate(stages):
        last = s == len(stages) - 1
        stage_tol = tol if last else max(tol, STAGE_FORCE_TOL)
        steps, fmax, energy, converged, n_up = _relax_stage(pos, radii, weights, k, width,
                                                            stage_tol, max_steps)
        while last and converged:
            # a force-balanced state may be a saddle: a compressed mechanism (e.g.
            # at the free surface) has negative curvature -sum f |du_perp|^2 / r.
            # Push along the unstable mode and relax again.
            pairs = _kern.build_pairs(pos, width, 2.0 * radii.max() + SKIN)
            lowest, mode = _lowest_mode(pos, radii, k, width, pairs)
            if lowest > -SADDLE_CURVATURE_TOL or escapes >= MAX_SADDLE_ESCAPES:
                break
            escapes += 1
            pos += SADDLE_KICK * mode / np.abs(mode).max()
            more, fmax, energy, converged, up = _relax_stage(pos, radii, weights, k, width,
                                                             stage_tol, max_steps)
            steps += more
            n_up += up
        total_steps += steps
        stage_steps.append(int(steps))
        uphill += n_up
    pos[:, 0] -= width * np.floor(pos[:, 0] / width)
    for name, arr in (("positions", pos), ("diameters", diameters), ("weights", weights)):
        arr.setflags(write=False)
    return Packing(positions=pos, diameters=diameters, weights=weights, width=float(width),
                   stiffness=float(stages[-1]), polydispersity=float(polydispersity),
                   seed=int(seed), force_tol=float(tol), max_force_residual=float(fmax),
                   converged=bool(converged), steps=int(total_steps), energy=float(energy),
                   uphill_rejections=int(uphill), stages=tuple(float(k) for k in stages),
                   stage_steps=tuple(stage_steps), lowest_curvature=float(lowest),
                   saddle_escapes=int(escapes))


def packing_forces(packing: Packing) -> np.ndarray:
    """Net force on every grain, shape (n, 2), units of mean weight (compiled kernel)."""
    radii = 0.5 * packing.diameters
    pos = np.ascontiguousarray(packing.positions)
    pi, pj, npairs = _kern.build_pairs(pos, packing.width, 2.0 * radii.max())
    out = np.empty_like(pos)
    _kern.compute_forces(pos, radii, packing.weights, packing.stiffness, pi, pj, npairs,
                         packing.width, _kern.FIELD_GRAVITY, np.zeros(2), out,
                         np.zeros_like(pos))
    return out


# ----------------------------------------------------------------------------- contacts

def find_contacts(packing: Packing) -> PackingContacts:
    """All force-bearing contacts (overlap > 0), grain–grain then grain–floor.

    Returns
    -------
    PackingContacts
        Grain–grain pairs sorted by ``(i, j)``, then floor contacts sorted by grain.
    """
    radii = 0.5 * packing.diameters
    pos = np.ascontiguousarray(packing.positions)
    pi, pj, npairs = _kern.build_pairs(pos, packing.width, 2.0 * radii.max())
    pi, pj = pi[:npairs], pj[:npairs]
    v = pos[pj] - pos[pi]
    v[:, 0] -= packing.width * np.round(v[:, 0] / packing.width)
    dist = np.hypot(v[:, 0], v[:, 1])
    overlap = radii[pi] + radii[pj] - dist
    keep = overlap > 0
    order = np.lexsort((pj[keep], pi[keep]))
    gi, gj = pi[keep][order], pj[keep][order]
    ov = overlap[keep][order]
    normal = v[keep][order] / dist[keep][order, None]
    floor = np.nonzero(radii - pos[:, 1] > 0)[0]
    fov = radii[floor] - pos[floor, 1]
    i = np.concatenate([gi, floor]).astype(np.int64)
    j = np.concatenate([gj, -np.ones(len(floor), dtype=np.int64)])
    overlap = np.concatenate([ov, fov])
    normal = np.concatenate([normal, np.tile([0.0, -1.0], (len(floor), 1))]).reshape(-1, 2)
    return PackingContacts(i=i, j=j, force=packing.stiffness * overlap, overlap=overlap,
                           normal=normal)


def _rattlers(n: int, contacts: PackingContacts) -> np.ndarray:
    rattler = np.zeros(n, dtype=bool)
    while True:
        alive = ~rattler[contacts.i] & ((contacts.j < 0) | ~rattler[np.maximum(contacts.j, 0)])
        deg = np.bincount(contacts.i[alive], minlength=n)
        gg = alive & (contacts.j >= 0)
        deg += np.bincount(contacts.j[gg], minlength=n)
        new = (deg < 2) & ~rattler
        if not new.any():
            return rattler
        rattler |= new


def _alive(contacts: PackingContacts, rattler: np.ndarray) -> np.ndarray:
    return ~rattler[contacts.i] & ((contacts.j < 0) | ~rattler[np.maximum(contacts.j, 0)])


def count_contacts(packing: Packing, contacts: PackingContacts | None = None) -> ContactCount:
    """Remove rattlers and compare the contacts with the Maxwell count ``2 n_nr - 1``.

    Examples
    --------
    >>> c = count_contacts(generate_packing(30, stiffness=1e7, seed=3))
    >>> c.excess_contacts
    0
    """
    if contacts is None:
        contacts = find_contacts(packing)
    n = packing.n_grains
    rattler = _rattlers(n, contacts)
    alive = _alive(contacts, rattler)
    n_nr = int(n - rattler.sum())
    m = int(alive.sum())
    # the floor holds grains only vertically: 2 n_nr - 1 (isostat.linalg conventions)
    maxwell = degrees_of_freedom(n_nr, 0, slides_x=n_nr > 0, pinned=True) if n_nr else 0
    excess = m - maxwell
    ov = contacts.overlap[alive]
    return ContactCount(
        n_grains=n, rattlers=rattler, n_rattlers=int(rattler.sum()), contacts=m,
        floor_contacts=int((alive & contacts.is_floor).sum()), maxwell_count=maxwell,
        excess_contacts=excess,
        excess_coordination=(2.0 * excess / n_nr) if n_nr else float("nan"),
        weak_contacts=int((contacts.force[alive] < 10 * packing.force_tol).sum()),
        mean_overlap=float(ov.mean()) if m else 0.0,
        max_overlap=float(ov.max()) if m else 0.0)


def contact_framework(packing: Packing, contacts: PackingContacts | None = None) -> ContactFramework:
    """The non-rattler contact network as a :class:`~isostat.framework.Framework`.

    Floor contacts become bars to **fixed** floor joints at ``(x_i, 0)``, one
    per floor contact, directly below the grain; all fixed joints form one
    rigid body (the floor).  Every floor bar is vertical, so the framework
    declares ``slides_x``: the uniform x-translation of the grains is a known
    zero mode (:mod:`isostat.linalg`), counted in the Maxwell count ``2 n - 1``
    and projected out by :func:`isostat.elasticity.solve_elastic`.
    """
    if contacts is None:
        contacts = find_contacts(packing)
    rattler = _rattlers(packing.n_grains, contacts)
    alive = _alive(contacts, rattler)
    grain = np.nonzero(~rattler)[0]
    joint_of = -np.ones(packing.n_grains, dtype=np.int64)
    joint_of[grain] = np.arange(len(grain))
    ci, cj = contacts.i[alive], contacts.j[alive]
    floor = cj < 0
    n_floor = int(floor.sum())
    floor_joint = len(grain) + np.arange(n_floor)
    a = joint_of[ci]
    b = np.empty_like(a)
    b[~floor] = joint_of[cj[~floor]]
    b[floor] = floor_joint
    positions = np.concatenate([packing.positions[grain],
                                np.column_stack([packing.positions[ci[floor], 0],
                                                 np.zeros(n_floor)])])
    fixed = np.zeros(len(positions), dtype=bool)
    fixed[len(grain):] = True
    fw = Framework(positions=positions, bonds=np.column_stack([a, b]), fixed=fixed,
                   period_x=packing.width, stiffness=np.full(len(a), packing.stiffness),
                   slides_x=n_floor > 0)
    return ContactFramework(framework=fw, grain=grain, force=contacts.force[alive],
                            is_floor=floor)


@dataclass(frozen=True)
class PackingRigidity:
    """Rigidity of a packing's contact network from the **exact** rank (:func:`rigidity_of_packing`).

    Attributes
    ----------
    rank : int
        Rank over the rationals of the compatibility matrix at the actual positions
        (:func:`isostat.linalg.exact_rank`).
    n_independent : int
        ``rank``.
    n_redundant : int
        ``m - rank``: the self-stresses (each excess contact of a rigid network is one).
    floppy_modes : int
        ``(2 n - 1) - rank``: motions beyond the declared sideways translation.
    isostatic : bool
        No redundant bar and no floppy mode.
    rigid : bool
        No floppy mode.
    zero_modes : int
        Declared zero modes (1: the translation along the floor), not floppy modes.
    maxwell : MaxwellCount
        The count ``2 n - 1`` (:func:`isostat.linalg.maxwell_count`).
    generic : RigidityResult
        The pebble game's *generic* answer, for comparison: it cannot see that all
        floor bars are parallel, so on a hyperstatic packing it spends one excess
        contact on the translation (``n_redundant`` one lower, no floppy mode).
    method : str
        ``"exact-rank"``.
    """

    rank: int
    n_independent: int
    n_redundant: int
    floppy_modes: int
    isostatic: bool
    rigid: bool
    zero_modes: int
    maxwell: MaxwellCount
    generic: RigidityResult
    method: str = "exact-rank"


def rigidity_of_packing(packing: Packing) -> PackingRigidity:
    """Rigidity verdict of the contact network: exact rank, the floor as a known constraint.

    The vertical floor bars are non-generic (all parallel), so the generic pebble
    game does not answer for a packing; the exact rank of the compatibility matrix at
    the actual positions does, with the sideways translation declared as a zero mode
    (:attr:`Framework.slides_x`).  ``isostatic`` then agrees with the contact count
    :func:`count_contacts` (``excess_contacts == 0``) whenever the network is rigid.
    """
    fw = contact_framework(packing).framework
    mc = maxwell_count(fw) if fw.fixed.any() else maxwell_count(fw, pinned=False)
    rank = exact_rank(fw)
    redundant = fw.n_bonds - rank
    floppy = mc.degrees_of_freedom - rank
    return PackingRigidity(rank=rank, n_independent=rank, n_redundant=redundant,
                           floppy_modes=floppy, isostatic=redundant == 0 and floppy == 0,
                           rigid=floppy == 0, zero_modes=mc.zero_modes, maxwell=mc,
                           generic=analyze_rigidity(fw))


def self_stress_count(cf: ContactFramework) -> int:
    """Dimension of the self-stress space ``m - rank(A)`` by dense SVD (small networks only).

    An independent (floating-point) check of the Maxwell count and of the exact rank:
    an isostatic network has 0, each excess contact of a rigid network adds one.
    One rank threshold: :func:`isostat.linalg.numerical_rank`.
    """
    A = compatibility_matrix(cf.framework)
    return A.shape[0] - numerical_rank(A) if A.shape[0] else 0


# ----------------------------------------------------------------------------- superposition

@dataclass(frozen=True)
class ForceDecomposition:
    """Contact forces split as ``f = f^s + f^l`` (paper eq. "superposition").

    ``f^l`` is the load-dependent part: the stress of the linear elastic
    contact network (stiffness ``k`` on every bar, geometry of the packing)
    under the grain weights with **zero** length mismatches — the
    minimum-``sum f^2/k`` force set balancing the weights.  It is linear in the
    load and unchanged by ``k -> λ k``.  ``f^s = f - f^l`` lies in the null
    space of the equilibrium matrix: a self-stress, balanced without external
    force, proportional to ``k ε`` (ε the length mismatches), so it scales by
    ``λ`` under ``k -> λ k`` at fixed mismatches.

    Attributes
    ----------
    force, load_part, self_part : ndarray, shape (m,)
        ``f``, ``f^l``, ``f^s`` on the bars of :func:`contact_framework`.
    load_residual : float
        ``|E f^l - W| / |W|`` (how well ``f^l`` balances the weights).
    self_stress_residual : float
        ``|E f^s| / |W|`` (zero for a true self-stress, up to ``force_tol``).
    scales : ndarray, shape (s,)
        Stiffness factors ``λ``.
    self_norm, load_norm : ndarray, shape (s,)
        ``|λ f^s|`` and ``|f^l|`` (the latter constant).
    min_force : ndarray, shape (s,)
        ``min_b (f^l + λ f^s)_b``; negative means a tensile contact is needed.
    tensile : ndarray, shape (s,), int
        Number of bars with ``f^l + λ f^s < 0``.
    self_stress_fraction : float
        ``|f^s| / |f|`` at ``λ = 1``.
    """

    force: np.ndarray
    load_part: np.ndarray
    self_part: np.ndarray
    load_residual: float
    self_stress_residual: float
    scales: np.ndarray
    self_norm: np.ndarray
    load_norm: np.ndarray
    min_force: np.ndarray
    tensile: np.ndarray
    self_stress_fraction: float


def _load_part(cf: ContactFramework, weights: np.ndarray) -> tuple[np.ndarray, ElasticSolution]:
    """Load part ``f^l``: compressions of the elastic network under the weights alone.

    ``solve_elastic`` with ``loads = (0, -w)`` and no length mismatch; the sideways
    translation is the framework's declared zero mode (the weights do not load it).
    With uniform ``k`` these are the minimum-norm forces balancing the weights.
    """
    fw = cf.framework
    F = np.zeros((fw.n_joints, 2))
    F[: cf.n_grains, 1] = -weights
    sol = solve_elastic(fw, loads=F, method="direct")
    if not sol.trusted:
        raise RuntimeError(f"the load part's elastic solve is not trusted: {sol.reason}")
    return bond_force_changes(fw, sol.displacements), sol


def force_decomposition(packing: Packing, scales=None) -> ForceDecomposition:
    """Decompose a packing's contact forces into load and self-stress parts.

    Parameters
    ----------
    packing : Packing
    scales : array_like or None
        Stiffness factors ``λ`` for the scan ``f(λ) = f^l + λ f^s`` of the
        same elastic network with the same length mismatches; default
        ``10**arange(-2, 6.5, 0.5)``.

    Returns
    -------
    ForceDecomposition

    References
    ----------
    C. F. Moukarzel (1998), §2.1, eq. (superposition).
    """
    scales = (10.0 ** np.arange(-2, 6.5, 0.5) if scales is None
              else np.asarray(scales, dtype=np.float64).ravel())
    if scales.size == 0 or np.any(~np.isfinite(scales)) or np.any(scales <= 0):
        raise ValueError("scales must be a non-empty array of finite numbers > 0")
    cf = contact_framework(packing)
    n = cf.n_grains
    loads = np.zeros(2 * n)
    loads[1::2] = packing.weights[cf.grain]  # E f must cancel the weights (0, -w)
    # equilibrium matrix E = A^T: a compression f_b pushes bonds[b, 0] along -d_b and
    # bonds[b, 1] along +d_b, exactly row b of A
    E = compatibility_matrix(cf.framework).T
    f = cf.force
    fl, _ = _load_part(cf, packing.weights[cf.grain])
    fs = f - fl
    wn = np.linalg.norm(loads)
    total = fl[None, :] + scales[:, None] * fs[None, :]
    return ForceDecomposition(
        force=f, load_part=fl, self_part=fs,
        load_residual=float(np.linalg.norm(E @ fl - loads) / wn),
        self_stress_residual=float(np.linalg.norm(E @ fs) / wn),
        scales=scales, self_norm=scales * np.linalg.norm(fs),
        load_norm=np.full(len(scales), np.linalg.norm(fl)),
        min_force=total.min(axis=1), tensile=(total < 0).sum(axis=1),
        self_stress_fraction=float(np.linalg.norm(fs) / np.linalg.norm(f)))


# ----------------------------------------------------------------------------- susceptibility

@dataclass(frozen=True)
class PackingSusceptibility:
    """Linear response of a packing's contact network to a unit floor shift.

    Attributes
    ----------
    stiffness : float
    excess_contacts : int
    floor_grain : int
        Grain (packing index) above the shifted floor joint.
    displacements : ndarray, shape (n_nr, 2)
        Displacements of the non-rattler grains (the sideways translation, a declared
        zero mode, projected out: mean ``u_x = 0``), for a unit upward shift.
    susceptibility : float
        ``D = sum_i |u_i|^2`` (model §5).
    susceptibility_y : float
        ``D_y = sum_i u_{y,i}^2``.
    solver : str
        The elastic method that ran (``"direct:cholespy"``, ``"dense"``...).
    residual, forward_error : float
        Of the elastic solve.
    trusted : bool
        The elastic solve's trust flag.
    """

    stiffness: float
    excess_contacts: int
    floor_grain: int
    displacements: np.ndarray
    susceptibility: float
    susceptibility_y: float
    solver: str
    residual: float = 0.0
    forward_error: float = float("nan")
    trusted: bool = True


def packing_susceptibility(packing: Packing, *, solver: ElasticMethod = "auto"
                           ) -> PackingSusceptibility:
    """Susceptibility ``D`` of the contact network to a unit upward shift of one floor contact.

    The floor joint shifted is the one under the floor grain closest to
    ``x = width / 2``; every other floor joint stays fixed, all bars keep
    their rest length (the analogue of model §4's boundary shift), and the
    linear elastic energy ``1/2 sum_b k (δl_b)^2`` is minimised by
    :func:`isostat.elasticity.solve_elastic`.

    The horizontal translation of all grains is a zero mode (vertical floor
    bars) that the shift does not load (it exerts no net horizontal force); the
    contact framework declares it (``slides_x``), the solve projects it out
    (mean ``u_x = 0``) and reports it.

    Parameters
    ----------
    packing : Packing
    solver : {"auto", "direct", "pcg", "cg", "dense"}
        The elastic method (:data:`SUSCEPTIBILITY_SOLVERS`); ``"dense"`` is the
        small-system reference.  The former ``"elasticity"`` and ``"scipy"`` are
        deprecated spellings of ``"direct"``.

    References
    ----------
    C. F. Moukarzel (1998), §3; model §4–5.
    """
    solver = deprecated_alias("solver", solver, {"elasticity": "direct", "scipy": "direct"})
    solver = check_choice("solver", solver, SUSCEPTIBILITY_SOLVERS)
    cf = contact_framework(packing)
    fw = cf.framework
    n = cf.n_grains
    floor_bars = np.nonzero(cf.is_floor)[0]
    if len(floor_bars) == 0:
        raise ValueError("the packing has no floor contact to perturb")
    xf = fw.positions[fw.bonds[floor_bars, 1], 0]
    bar = floor_bars[np.argmin(np.abs(xf - 0.5 * packing.width))]
    bd = np.zeros((fw.n_joints, 2))
    bd[fw.bonds[bar, 1]] = (0.0, 1.0)
    sol = solve_elastic(fw, boundary_displacement=bd, method=solver)
    u = np.array(sol.displacements[:n], dtype=np.float64)
    u.setflags(write=False)
    return PackingSusceptibility(
        stiffness=packing.stiffness, excess_contacts=count_contacts(packing).excess_contacts,
        floor_grain=int(cf.grain[fw.bonds[bar, 0]]), displacements=u,
        susceptibility=float(np.sum(u**2)), susceptibility_y=float(np.sum(u[:, 1]**2)),
        solver=sol.method, residual=float(sol.residual),
        forward_error=float(sol.forward_error), trusted=bool(sol.trusted))


# ----------------------------------------------------------------------------- sweep

@dataclass(frozen=True)
class SweepPoint:
    """One packing of a stiffness sweep.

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
    n_grains: int
    rattlers: int
    contacts: int
    maxwell_count: int
    excess_contacts: int
    excess_coordination: float
    weak_contacts: int
    mean_overlap: float
    max_overlap: float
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


def stiffness_sweep(n_grains: int, stiffnesses, *, seeds=range(4), polydispersity: float = 0.1,
                    width: float | None = None, force_tol: float = DEFAULT_FORCE_TOL,
                    decompose: bool = True, susceptibility: bool = False,
                    min_excess: float = 1.0) -> StiffnessSweep:
    """Excess contacts versus the load-to-stiffness ratio, by stiffness continuation.

    For each seed one packing is deposited at the smallest stiffness and then
    quasi-statically stiffened through ``stiffnesses`` (ascending), re-relaxed
    at each value (:func:`relax_packing`).

    Parameters
    ----------
    n_grains : int
    stiffnesses : array_like
        Contact stiffnesses ``k`` (units ``w/d``), at least 2 distinct values.
    seeds : iterable of int
    polydispersity, width, force_tol
        As in :func:`generate_packing`.
    decompose : bool
        Also record ``|f^s| / |f|`` (:func:`force_decomposition`).
    susceptibility : bool
        Also record ``D`` (:func:`packing_susceptibility`).
    min_excess : float
        Fit only stiffnesses whose seed-mean excess contacts is >= this.

    Returns
    -------
    StiffnessSweep
    """
    ks = np.unique(np.asarray(stiffnesses, dtype=np.float64).ravel())
    if ks.size < 2 or np.any(~np.isfinite(ks)) or np.any(ks <= 0) or ks.max() > 1e10:
        raise ValueError("stiffnesses must hold >= 2 distinct finite values in (0, 1e10]")
    seeds = [check_int("seed", s, minimum=0) for s in seeds]
    if not seeds:
        raise ValueError("seeds must not be empty")
    n_grains = check_int("n_grains", n_grains, minimum=2)
    points = []
    for seed in seeds:
        pack = None
        for k in ks:
            pack = (generate_packing(n_grains, stiffness=k, polydispersity=polydispersity,
                                     width=width, seed=seed, force_tol=force_tol)
                    if pack is None else relax_packing(pack, k, force_tol=force_tol))
            cc = count_contacts(pack)
            frac = force_decomposition(pack, scales=[1.0]).self_stress_fraction if decompose \
                else float("nan")
            chi = packing_susceptibility(pack).susceptibility if susceptibility else float("nan")
            rig = rigidity_of_packing(pack) if n_grains <= EXACT_RIGIDITY_MAX_GRAINS else None
            points.append(SweepPoint(
                seed=seed, stiffness=float(k), load_ratio=1.0 / float(k), n_grains=n_grains,
                rattlers=cc.n_rattlers, contacts=cc.contacts, maxwell_count=cc.maxwell_count,
                excess_contacts=cc.excess_contacts, excess_coordination=cc.excess_coordination,
                weak_contacts=cc.weak_contacts, mean_overlap=cc.mean_overlap,
                max_overlap=cc.max_overlap, max_force_residual=pack.max_force_residual,
                converged=pack.converged, stable=pack.is_stable, steps=pack.steps,
                self_stress_fraction=frac,
                susceptibility=chi,
                self_stresses=-1 if rig is None else rig.n_redundant,
                rigidity_isostatic=False if rig is None else bool(rig.isostatic)))
    sweep = StiffnessSweep(points=tuple(points), fit=None)
    try:
        fit = fit_excess_scaling(sweep, min_excess=min_excess)
    except ValueError:
        fit = None
    return StiffnessSweep(points=tuple(points), fit=fit)


def _loglog_fit(x, y):
    A = np.column_stack([np.ones_like(x), np.log(x)])
    coef, *_ = np.linalg.lstsq(A, np.log(y), rcond=None)
    return coef[1], math.exp(coef[0])


def fit_excess_scaling(sweep: StiffnessSweep, *, min_excess: float = 1.0,
                       control: Literal["load_ratio", "mean_overlap"] = "load_ratio",
                       n_bootstrap: int = 500, seed: int = 0) -> ExcessScalingFit:
    """Fit ``Δz ∝ x^β`` on the stiffnesses whose mean excess is >= ``min_excess``.

    ``x`` is the control parameter ``w/(k d) = 1/k`` (``control="load_ratio"``)
    or the seed-mean contact overlap ``<δ>/d`` (``"mean_overlap"``, the
    analogue of ``p/k`` in jamming).  Least squares of ``log Δz`` on ``log x``
    for the seed means; the error is the standard deviation of ``β`` over
    ``n_bootstrap`` resamplings of the seeds (with replacement).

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
    ks = np.array(ks)
    use = np.nanmean(ex, axis=0) >= min_excess
    if use.sum() < 3:
        raise ValueError(f"need >= 3 stiffnesses with mean excess >= {min_excess}, got {use.sum()}")
    x = 1.0 / ks[use] if control == "load_ratio" else np.nanmean(ov[:, use], axis=0)
    d = dz[:, use]
    mean = np.nanmean(d, axis=0)
    sem = (np.nanstd(d, axis=0, ddof=1) / math.sqrt(len(seeds)) if len(seeds) > 1
           else np.zeros_like(mean))
    beta, pref = _loglog_fit(x, mean)
    rng = np.random.default_rng(seed)
    boots = []
    for _ in range(n_bootstrap if len(seeds) > 1 else 0):
        m = np.nanmean(d[rng.integers(0, len(seeds), len(seeds))], axis=0)
        if np.all(m > 0):
            boots.append(_loglog_fit(x, m)[0])
    err = float(np.std(boots, ddof=1)) if len(boots) > 1 else float("nan")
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
    from scipy.optimize import brentq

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
