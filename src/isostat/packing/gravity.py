"""Disk packings under gravity: deposition and relaxation to static equilibrium.

The :class:`Packing` record, :func:`generate_packing` (compiled FIRE with a cell list, stiffness
continuation, safeguarded Newton polish, saddle escape) and :func:`relax_packing`; units, the
resolution of float64 forces and the tolerances are in :mod:`isostat.packing`'s docstring.

References
----------
E. Bitzek et al., Phys. Rev. Lett. 97, 170201 (2006) (FIRE); model §8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat._progress import Progress
from isostat._validate import ResourceEstimate, check_int, check_real
from isostat.elastic.direct import _CholmodFactor, _NotPositiveDefinite
from isostat.packing import _kernels as _kern

__all__ = [
    "DEFAULT_FORCE_TOL", "Packing", "generate_packing", "relax_packing", "packing_forces",
    "DEFAULT_MAX_STEPS", "DT_MAX", "DT_MIN", "DT_START", "K_STAGE_FACTOR", "K_START_PER_LAYER",
    "MAX_POLYDISPERSITY", "MAX_SADDLE_ESCAPES", "NEWTON_BACKTRACKS", "NEWTON_FULL_TOL",
    "NEWTON_MAX_ITER", "NEWTON_MAX_STEP", "NEWTON_START_TOL", "SADDLE_CURVATURE_TOL",
    "SADDLE_KICK", "SKIN", "STAGE_FORCE_TOL", "MAX_OVERLAP_FRACTION", "estimated_resources",
]

#: Default force-balance tolerance, in units of the mean grain weight.
DEFAULT_FORCE_TOL = 1e-6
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
#: Default cap on FIRE steps per relaxation stage.
DEFAULT_MAX_STEPS = 2_000_000
#: FIRE steps between two progress lines of a relaxation (one kernel call each: about 0.03 s
#: at 500 grains, 0.6 s at 10^4; the chunked minimisation is bit for bit the one-call one).
FIRE_CHUNK_STEPS = 2000
#: Physical sanity of a relaxed packing: no grain–grain or grain–floor overlap may exceed
#: this fraction of the (mean pair) diameter.  Beyond it the "packing" is a soup of
#: interpenetrating disks (``k`` far too soft for the load): ``converged`` is False.
MAX_OVERLAP_FRACTION = 0.5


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
    reason : str
        Why ``converged`` is False ("" when it is True): the force tolerance
        was not reached, or the state fails a physical check (a grain left
        the box or passed through the floor, an overlap beyond
        ``MAX_OVERLAP_FRACTION`` of the diameter).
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
    reason: str = ""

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
          centre=(0.0, 0.0), report=None):
    """FIRE (:func:`isostat.packing._kernels.fire_minimise`) of ``pos`` in place.

    With ``report``, the same minimisation runs in chunks of :data:`FIRE_CHUNK_STEPS` steps
    (bit for bit the one-call result) and ``report(steps, max|F|)`` is called between them.
    """
    root_m = math.sqrt(weights.min() / k)
    args = (pos, radii, weights, float(k), float(period), field,
            np.asarray(centre, dtype=np.float64), float(force_tol))
    if report is None:
        return _kern.fire_minimise(*args, int(max_steps), DT_START * root_m, DT_MAX * root_m,
                                   DT_MIN * root_m, SKIN, int(trace_len))
    v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist = _kern.fire_begin(
        *args, DT_START * root_m, SKIN, int(trace_len))
    while True:
        pi, pj, npairs, pw, converged = _kern.fire_advance(
            *args, int(max_steps), FIRE_CHUNK_STEPS, DT_MAX * root_m, DT_MIN * root_m, SKIN,
            v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist)
        steps = int(ist[0])
        if converged or steps >= max_steps:
            break
        report(steps, float(st[5]))
    return (steps, float(st[5]), float(st[3]), int(ist[1]), int(ist[2]),
            trace[:min(steps, trace_len)], bool(converged))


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


def _check_load(k: float, diameters, weights, width, force_tol: float | None = None) -> None:
    """Refuse a stiffness too soft for the load before any work (``ValueError``).

    The bottom grains carry the weight of about ``layers`` grains, so their
    overlap with the floor is ``~ layers * w / k`` diameters; above
    ``MAX_OVERLAP_FRACTION`` the grains would sink through the floor and
    each other (and the neighbour grid would grow without bound).
    """
    load = max(1.0, _expected_layers(diameters, width)) * float(weights.max())
    overlap = load / k
    if overlap > MAX_OVERLAP_FRACTION:
        raise ValueError(f"stiffness {k:g} w/d is too soft for the load: the bottom grains carry "
                         f"~{load:.3g} w, an overlap of ~{overlap:.3g} diameters (more than "
                         f"{MAX_OVERLAP_FRACTION} allowed); use stiffness >= "
                         f"{load / MAX_OVERLAP_FRACTION:.3g}")
    # A force residual below k * ulp(height) cannot be resolved in float64.
    floor = k * float(np.spacing(max(1.0, _expected_layers(diameters, width))))
    if force_tol is not None and force_tol < floor:
        raise ValueError(f"force_tol {force_tol:g} w is below the float64 resolution of the "
                         f"contact forces at stiffness {k:g} (k * ulp(height) = {floor:.3g} w); "
                         f"use force_tol >= {floor:.3g} or a smaller stiffness")


def _physical_problem(pos, radii, width, y_top) -> str:
    """"" for a physically sensible state, else what is wrong (grains out of the box, through
    the floor, overlapping beyond ``MAX_OVERLAP_FRACTION`` of a diameter)."""
    if not np.all(np.isfinite(pos)):
        return "grain positions are not finite"
    d = 2.0 * radii
    if np.any(pos[:, 1] > y_top):
        g = int(np.argmax(pos[:, 1]))
        return f"grain {g} left the box (y = {pos[g, 1]:.3g} above the initial top {y_top:.3g})"
    sink = (radii - pos[:, 1]) / d
    if np.any(sink > MAX_OVERLAP_FRACTION):
        g = int(np.argmax(sink))
        return (f"grain {g} passed through the floor (y = {pos[g, 1]:.3g}, radius "
                f"{radii[g]:.3g}: floor overlap {sink[g]:.3g} diameters > "
                f"{MAX_OVERLAP_FRACTION})")
    pi, pj, npairs = _kern.build_pairs(np.ascontiguousarray(pos), width, 2.0 * radii.max())
    pi, pj = pi[:npairs], pj[:npairs]
    if npairs:
        v = pos[pj] - pos[pi]
        v[:, 0] -= width * np.round(v[:, 0] / width)
        frac = (radii[pi] + radii[pj] - np.hypot(v[:, 0], v[:, 1])) / (radii[pi] + radii[pj])
        m = int(np.argmax(frac))
        if frac[m] > MAX_OVERLAP_FRACTION:
            return (f"grains {int(pi[m])} and {int(pj[m])} overlap by {frac[m]:.3g} of their "
                    f"mean diameter (> {MAX_OVERLAP_FRACTION})")
    return ""


def generate_packing(n_grains: int, *, stiffness: float = 1e6, polydispersity: float = 0.1,
                     width: float | None = None, seed: int = 0,
                     force_tol: float = DEFAULT_FORCE_TOL,
                     max_steps: int = DEFAULT_MAX_STEPS, progress: bool = False) -> Packing:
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
    progress : bool
        A progress line on stderr: the stiffness stage (with the ETA from the measured
        rate of the stages), FIRE steps and the force residual every
        :data:`FIRE_CHUNK_STEPS` steps of a FIRE run and after each Newton polish.  Does
        not change the result (the chunked FIRE is bit for bit the one-call one).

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
    _check_load(k, diameters, weights, width, tol)
    pos = _initial_positions(diameters, width, rng)
    k0 = K_START_PER_LAYER * max(1.0, _expected_layers(diameters, width))
    return _relax(pos, diameters, weights, width, _stage_stiffnesses(k0, k), p, seed, tol, steps,
                  progress=progress)


#: Bytes per grain of the arrays a run holds at once, read off the code: positions,
#: diameters, radii, weights, FIRE's velocities, forces and old positions, the cell indices
#: and Newton's saved/reference copies (~17 doubles = 136 B); the pair list (capacity
#: 4 N + 16 doubling to 8 N, two int64 arrays, old and new alive while it grows: 192 B);
#: Newton's Hessian at ~2 N contacts (16 (row, col, value) triplets per contact in lists,
#: their concatenation, the CSC matrix and its pinned copy: ~1.1 kB per contact).
BYTES_PER_GRAIN = 136 + 192 + 2 * 1100
#: SuperLU's L + U of the 2 N-dof Hessian (COLAMD): ``nnz ~ 4 n log2 n`` per factor, as
#: measured for the lattice factors (isostat.elastic.direct.estimated_factor_bytes), 12 B each.
FACTOR_ENTRIES_PER_DOF_LOG2 = 2 * 4.0
#: Wall time at the default stiffness (1e6 w/d) and tolerance, measured on the shared 2-core
#: development machine (one process, numba cache warm, ~1.2 s start-up subtracted):
#: N = 800: 2.2 s, 2000: 19.1 s, 5000: 41 s (N <= 400 is start-up bound) -> least-squares
#: fit in log-log ``seconds ~ 6.8e-5 N^1.6`` (FIRE steps grow with the pile's height, each
#: step O(N)).
SECONDS_COEFF = 6.8e-5
SECONDS_EXPONENT = 1.6
#: Fixed start-up (imports, compiled-kernel loading) not counted in the per-grain law.
SECONDS_FIXED = 1.0


def estimated_resources(n_grains: int, *, stiffness: float = 1e6) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (seconds) of :func:`generate_packing`, before it runs.

    Memory: :data:`BYTES_PER_GRAIN` per grain plus the Newton factor
    (:data:`FACTOR_ENTRIES_PER_DOF_LOG2`); time: the measured law
    ``SECONDS_COEFF * N**SECONDS_EXPONENT`` at ``stiffness = 1e6``, scaled by the number of
    stiffness stages (one per decade above the start).

    >>> estimated_resources(10**7).seconds > 3600
    True
    """
    n = max(int(n_grains), 2)
    n_dof = 2 * n
    factor = 12.0 * FACTOR_ENTRIES_PER_DOF_LOG2 * n_dof * math.log2(n_dof)
    k = max(float(stiffness), 1.0)
    stages = max(1.0, math.log10(k) - 1.0) / 5.0      # 5 stages at the measured 1e6
    seconds = SECONDS_FIXED + SECONDS_COEFF * n**SECONDS_EXPONENT * max(stages, 0.2)
    return ResourceEstimate(float(BYTES_PER_GRAIN * n + factor), float(seconds))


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
    _check_load(k, packing.diameters, packing.weights, packing.width, tol)
    out = _relax(packing.positions.copy(), packing.diameters, packing.weights, packing.width,
                 [k], packing.polydispersity, packing.seed, tol, steps)
    return _replace_history(out, packing)


def _replace_history(new: Packing, old: Packing) -> Packing:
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


def _symmetric_solver(A):
    """``solve(b)`` for the symmetric sparse ``A`` (a Hessian, (m, m)): CHOLMOD's supernodal
    ``L L^T`` with its AMD order where ``A`` is numerically positive definite and cvxopt
    (the ``elastic`` extra) is installed, else SuperLU with partial pivoting (COLAMD), which
    also takes an indefinite ``A`` (the Newton step's slope test then decides).

    Why (issue 24, the gravity pile N = 5000, k = 1e7): its Newton polish factorises a
    ~10,000-dof Hessian 18 times (16 iterations whose full steps are mostly cut back by
    contact changes, plus a failed first attempt) and the saddle test once; SuperLU (COLAMD on
    the ``A^T A`` pattern, 1.22 M entries in ``L + U``) took 72-99 ms a factorisation,
    CHOLMOD 12.8 ms (``L`` 0.26 M entries), and a solve 2.45 against 0.64 ms (one matrix of
    that polish, best of 5, quiet): ~1.3 s of a ~31 s pile.  The Newton steps then differ in
    the last bits (6e-12 relative in a step at this conditioning), so the final state does
    too (figures: the CHANGELOG); FIRE's trajectory before the polish is the same.
    """
    csr = sp.csr_matrix(A)
    csr.sort_indices()
    try:
        return _CholmodFactor(csr).solve
    except (_NotPositiveDefinite, ImportError):     # indefinite, or no cvxopt
        return spla.splu(csr.tocsc(), permc_spec="COLAMD").solve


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
            dx[keep] = _symmetric_solver(H[keep][:, keep])(F.ravel()[keep])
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
    # positive definite by the shift: CHOLMOD where installed (_symmetric_solver)
    solve = _symmetric_solver(Hk - shift * sp.identity(len(keep), format="csr"))
    op = spla.LinearOperator(Hk.shape, matvec=solve, dtype=np.float64)
    mu, vec = spla.eigsh(op, k=1, which="LA", tol=1e-8, maxiter=5000,
                         v0=np.cos(np.arange(len(keep)) * 0.7))
    full = np.zeros(2 * n)
    full[keep] = vec[:, 0]
    return float(shift + 1.0 / mu[0]), full.reshape(n, 2)


def _relax_stage(pos, radii, weights, k, width, stage_tol, max_steps, bar=None):
    """FIRE, then Newton once FIRE has converged a few decades (see ``_newton_polish``).

    If Newton fails, FIRE goes a decade further first.  (Newton straight after
    a stiffness change fails: contacts open and the grains must rearrange,
    which FIRE does.)  Returns ``(steps, fmax, energy, converged, uphill)``.
    """
    steps, n_up = 0, 0
    fire_tol = NEWTON_START_TOL
    head = "" if bar is None else bar.note
    while True:
        fire_tol = max(fire_tol, stage_tol)
        if bar is not None:
            bar.note = f"{head}: FIRE to max|F| {fire_tol:.2g} w (after {steps} steps)"
            bar.update(0)
        def report(done, fmax, before=steps, fire_tol=fire_tol):
            bar.note = (f"{head}: FIRE to max|F| {fire_tol:.2g} w: {before + done} steps, "
                        f"max|F| = {fmax:.2g} w")
            bar.update(0)

        more, fmax, energy, _, up, _, converged = _fire(
            pos, radii, weights, k, width, _kern.FIELD_GRAVITY, fire_tol,
            max(1, max_steps - steps), report=None if bar is None else report)
        steps += more
        n_up += up
        if bar is not None:
            bar.note = f"{head}: {steps} FIRE steps, max|F| = {fmax:.2g} w"
            bar.update(0)
        if not converged or fmax <= stage_tol:
            return steps, fmax, energy, converged, n_up
        saved = pos.copy()
        its, fmax_n, energy_n, conv_n = _newton_polish(pos, radii, weights, k, width, stage_tol)
        if bar is not None:
            bar.note = (f"{head}: {steps} FIRE steps, Newton {its} iterations, max|F| = "
                        f"{fmax_n:.2g} w{'' if conv_n else ' (failed: FIRE goes further)'}")
            bar.update(0)
        if conv_n:
            return steps, fmax_n, energy_n, True, n_up
        pos[:, :] = saved
        fire_tol *= 0.1


def _relax(pos, diameters, weights, width, stages, polydispersity, seed, tol, max_steps,
           progress: bool = False):
    with Progress(len(stages), "stages", enabled=progress, label="packing", ticker=True,
                  show_rate=False) as bar:
        return _relax_stages(pos, diameters, weights, width, stages, polydispersity, seed, tol,
                             max_steps, bar if bar.enabled else None)


def _relax_stages(pos, diameters, weights, width, stages, polydispersity, seed, tol, max_steps,
                  bar):
    radii = 0.5 * diameters
    # Energy descent under gravity only lowers grains: above the start is out of the box.
    y_top = float(np.max(pos[:, 1] + radii)) + float(diameters.max())
    total_steps = 0
    uphill = 0
    stage_steps = []
    escapes = 0
    lowest = float("nan")
    for s, k in enumerate(stages):
        last = s == len(stages) - 1
        stage_tol = tol if last else max(tol, STAGE_FORCE_TOL)
        if bar is not None:
            bar.note = f"k = {k:.3g} w/d"
        steps, fmax, energy, converged, n_up = _relax_stage(pos, radii, weights, k, width,
                                                            stage_tol, max_steps, bar)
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
            if bar is not None:
                bar.note = f"k = {k:.3g} w/d, saddle escape {escapes}"
            more, fmax, energy, converged, up = _relax_stage(pos, radii, weights, k, width,
                                                             stage_tol, max_steps, bar)
            steps += more
            n_up += up
        total_steps += steps
        stage_steps.append(int(steps))
        uphill += n_up
        if bar is not None:
            bar.note = f"k = {k:.3g} w/d: {steps} FIRE steps, max|F| = {fmax:.2g} w"
            bar.update()
    reason = "" if converged else (f"force residual {fmax:.3g} w above the tolerance {tol:.3g} "
                                   f"after {total_steps} steps")
    problem = _physical_problem(pos, radii, width, y_top)
    if problem:
        converged, reason = False, problem
    pos[:, 0] -= width * np.floor(pos[:, 0] / width)
    for name, arr in (("positions", pos), ("diameters", diameters), ("weights", weights)):
        arr.setflags(write=False)
    return Packing(positions=pos, diameters=diameters, weights=weights, width=float(width),
                   stiffness=float(stages[-1]), polydispersity=float(polydispersity),
                   seed=int(seed), force_tol=float(tol), max_force_residual=float(fmax),
                   converged=bool(converged), steps=int(total_steps), energy=float(energy),
                   uphill_rejections=int(uphill), stages=tuple(float(k) for k in stages),
                   stage_steps=tuple(stage_steps), lowest_curvature=float(lowest),
                   saddle_escapes=int(escapes), reason=reason)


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
