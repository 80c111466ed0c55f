"""Accurate elastic solves of lattice networks near the isostatic limit (model §4).

At small ``O_v`` the response of a contact network first grows by many decades with height
(as at ``O_v = 0``) before the overconstraints saturate it, and the stiffness matrix ``K`` is
as ill-conditioned as that growth: a plain float64 Cholesky solve then carries a relative
error of order ``eps * cond(K)``.  Worse, the usual trust test cannot see all of it: ``K`` is
assembled from the *rounded* unit vectors ``(±sqrt(3)/2, -1/2)``, so the matrix the solver
sees differs from the true one by ``eps`` in every entry, and a solution that is accurate for
the stored matrix (small residual, small refinement step) can still be far from the true
response — by the same ``eps * cond(K)``.

This module removes both errors:

1. **Exact matrix.**  In the variables ``X = sqrt(3) δx`` and ``δy`` (model §4: the
   propagation's own variables) every entry of the compatibility matrix is ``0``, ``±1/2`` or
   ``±1``, so ``K' = A'ᵀ A'`` (unit stiffness) has entries that are small multiples of
   ``1/4``: float64 stores it *exactly*, and so the load vector.  ``K' = S K S`` with
   ``S = diag(1/sqrt(3), 1)`` per site: the same energy, the same minimiser.
2. **Extended-precision residuals.**  The float64 Cholesky factor of ``K'`` is used only as
   the solver of correction equations; the residual ``b' - K' x`` of the iterate (kept as a
   double-double ``x_hi + x_lo``) is computed with error-free transformations (Dekker's
   product, Knuth's sum: about 106 bits), so iterative refinement converges to the true
   solution wherever the factor's contraction ``ρ = ||I - F⁻¹K'||`` is below one — not just
   to float64's ``eps * cond`` neighbourhood.

The result carries what a user must know: the steps, the measured contraction ``ρ`` (the
ratio of successive corrections), the forward-error estimate ``|last correction| · ρ/(1-ρ)``
and ``trusted``.  Where the factor no longer contracts (``cond(K) ≳ 1/eps``: at ``O_v = 0``
``W = 100``, ``H = 350``), the refinement stalls or diverges and the answer is *untrusted*, not
silently wrong.

Checked against the exact rational elastic solve (:func:`isostat.lattice.rational.elastic_displacements_exact`)
on small systems and, at ``O_v = 0``, against the exact bottom-up engine, where the plain
float64 solve is already wrong (``tests/lattice/test_accurate.py``).

References
----------
C. F. Moukarzel (1998), §4; model §4.  N. J. Higham, *Accuracy and Stability of Numerical
Algorithms* (2002), ch. 12 (iterative refinement with extended-precision residuals);
T. J. Dekker (1971), *Numer. Math.* 18, 224 (error-free products).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from isostat._validate import check_int
from isostat.elastic.direct import _factorize
from isostat.lattice.geometry import N_BOUNDARY_ROWS, SQRT3
from isostat.lattice.perturbation import BondStretch, BoundaryShift, default_perturbation

__all__ = ["ExactStiffness", "AccurateResponse", "exact_stiffness", "accurate_response",
           "exact_residual"]

#: Scaled compatibility coefficients per bond kind (D, LL, LR) on the *lower* site:
#: ``(d_x / sqrt(3), d_y)``; the upper site gets the negatives.  All exact in float64.
_COEFF = np.array([[0.0, -1.0], [-0.5, -0.5], [0.5, -0.5]])

#: Refinement stops once a correction is below this fraction of the solution (the
#: double-double iterate then holds the solution to far better than float64's eps).
CORRECTION_FLOOR = 1e-18
#: Refinement that contracted at first and then stalls with corrections below this fraction
#: has reached the noise of the double-double residual (``cond(K') · 1e-32``): converged.
STALL_FLOOR = 1e-14
#: A trusted answer needs a measured contraction ``ρ`` below this (refinement converging).
MAX_CONTRACTION = 0.5
#: ... and an estimated relative forward error (max norm) below this.
FORWARD_ERROR_TOL = 1e-10


@dataclass(frozen=True)
class ExactStiffness:
    """``K' u' = b'`` of a lattice network in the exact variables ``(X, δy)``.

    Attributes
    ----------
    K : scipy.sparse.csr_matrix, shape (2 n_free, 2 n_free)
        Exact stiffness (entries multiples of 1/4); free site ``f`` (site ``2W + f``) owns
        DOFs ``2f`` (``X = sqrt(3) δx``) and ``2f + 1`` (``δy``).
    b : ndarray, shape (2 n_free,)
        Exact load of the perturbation.
    width, height : int
    fixed_dy : ndarray, shape (2, W)
        ``δy`` prescribed on the boundary rows (``δx = 0`` there).
    """

    K: sp.csr_matrix
    b: np.ndarray
    width: int
    height: int
    fixed_dy: np.ndarray


def exact_stiffness(network, perturbation=None) -> ExactStiffness:
    """Assemble ``K' = A'ᵀ A'`` and ``b' = A'ᵀ e`` exactly (unit stiffness; model §4).

    Parameters
    ----------
    network : ContactNetwork
    perturbation : BoundaryShift or BondStretch, optional
        Default: the paper's (boundary site ``(W // 2, 1)`` moved by ``(0, 1)``).
    """
    W, H = network.width, network.height
    if perturbation is None:
        perturbation = default_perturbation(W)
    perturbation.validate(W, H)
    bonds = network.bond_arrays()
    m = bonds.n_bonds
    nb = N_BOUNDARY_ROWS * W
    n_free = W * H - nb
    coeff = _COEFF[bonds.kind]                          # (m, 2) on the lower site
    fixed_dy = np.zeros(nb)
    eps = np.zeros(m)
    if isinstance(perturbation, BoundaryShift):
        fixed_dy[perturbation.row * W + perturbation.i0] = perturbation.amount
    elif isinstance(perturbation, BondStretch):
        site = perturbation.r * W + perturbation.i
        hit = np.flatnonzero((bonds.upper == site) & (bonds.kind == perturbation.kind))
        if len(hit) == 0:
            raise ValueError(f"bond {perturbation.kind_name} below site ({perturbation.i}, "
                             f"{perturbation.r}) is not in this network")
        eps[hit[0]] = perturbation.eps
    else:
        raise ValueError(f"perturbation must be a BoundaryShift or BondStretch, got "
                         f"{perturbation!r}")
    rows, cols, vals = [], [], []
    e = eps.copy()
    bidx = np.arange(m)
    for site, sign in ((bonds.lower, 1.0), (bonds.upper, -1.0)):
        free = site >= nb
        f = site[free] - nb
        for comp in (0, 1):
            rows.append(bidx[free])
            cols.append(2 * f + comp)
            vals.append(sign * coeff[free, comp])
        # the fixed endpoint's prescribed δy moves the bond: e = eps - δl_fixed
        fx = ~free
        e[fx] -= sign * coeff[fx, 1] * fixed_dy[site[fx]]
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(m, 2 * n_free))
    K = (A.T @ A).tocsr()
    K.sum_duplicates()
    K.sort_indices()
    b = A.T @ e
    return ExactStiffness(K, np.asarray(b, dtype=np.float64), W, H,
                          fixed_dy.reshape(N_BOUNDARY_ROWS, W))


# --------------------------------------------------------------------------------------
# error-free transformations (double-double arithmetic)
# --------------------------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _two_sum(a, b):  # pragma: no cover - compiled
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@numba.njit(cache=True, inline="always")
def _split(a):  # pragma: no cover - compiled
    c = 134217729.0 * a            # 2**27 + 1 (Veltkamp)
    hi = c - (c - a)
    return hi, a - hi


@numba.njit(cache=True, inline="always")
def _two_prod(a, b):  # pragma: no cover - compiled
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@numba.njit(cache=True, fastmath=False)
def _dd_residual_kernel(indptr, indices, data, b, xh, xl):  # pragma: no cover - compiled
    """``b - K (xh + xl)`` per row in double-double; returns ``(r_hi, r_lo)``."""
    n = b.shape[0]
    rh = np.empty(n)
    rl = np.empty(n)
    for i in range(n):
        sh = b[i]
        sl = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            a = -data[p]
            ph, pl = _two_prod(a, xh[j])
            pl += a * xl[j]
            sh, e = _two_sum(sh, ph)
            sl += e + pl
        sh, sl = _two_sum(sh, sl)
        rh[i] = sh
        rl[i] = sl
    return rh, rl


@numba.njit(cache=True, fastmath=False)
def _dd_add_kernel(xh, xl, d):  # pragma: no cover - compiled
    """``(xh + xl) + d`` renormalised, in place."""
    for i in range(xh.shape[0]):
        s, e = _two_sum(xh[i], d[i])
        e += xl[i]
        s, e = _two_sum(s, e)
        xh[i] = s
        xl[i] = e


def exact_residual(K: sp.csr_matrix, b: np.ndarray, x_hi: np.ndarray,
                   x_lo: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``b - K (x_hi + x_lo)`` to about 106 bits, as ``(r_hi, r_lo)`` (double-double).

    Exact to that accuracy for the stored ``K`` and ``b``; with :func:`exact_stiffness`'s
    matrix that is the true residual of the model.
    """
    x_lo = np.zeros_like(x_hi) if x_lo is None else x_lo
    return _dd_residual_kernel(K.indptr.astype(np.int64), K.indices.astype(np.int64),
                               K.data, b, x_hi, x_lo)


# --------------------------------------------------------------------------------------
# the solve
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AccurateResponse:
    """Displacement response from :func:`accurate_response`.

    Attributes
    ----------
    dx, dy : ndarray, shape (H, W)
        Displacements (boundary rows included), rounded from the double-double iterate.
    steps : int
        Refinement steps taken (each one exact residual and one solve with the factor).
    contraction : float
        Measured ``ρ``: the ratio of the last two corrections (``nan`` if fewer than two).
    forward_error : float
        Estimated relative error (max norm) of the iterate before rounding: the last
        correction times ``ρ / (1 - ρ)``; ``inf`` when refinement does not converge.
    first_correction : float
        Relative size (max norm) of the first correction: the float64 solve's own error.
    residual : float
        Relative residual ``||b' - K' u'|| / ||b'||`` of the final iterate (exact matrix,
        double-double).
    trusted : bool
        ``contraction < MAX_CONTRACTION`` and ``forward_error <= FORWARD_ERROR_TOL``.
    reason : str
    backend : str
        The direct back-end of the float64 factor.
    seconds : float
    """

    dx: np.ndarray
    dy: np.ndarray
    steps: int
    contraction: float
    forward_error: float
    first_correction: float
    residual: float
    trusted: bool
    reason: str
    backend: str
    seconds: float

    @property
    def log10_Dy(self) -> float:
        """``log10 Σ δy²`` over free sites (``-inf`` when nothing moved)."""
        s = float(np.sum(self.dy[N_BOUNDARY_ROWS:] ** 2))
        return math.log10(s) if s > 0 else -math.inf


def _maxnorm(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0


def accurate_response(network, perturbation=None, *, max_steps: int = 40,
                      backend: str = "auto", system: ExactStiffness | None = None
                      ) -> AccurateResponse:
    """Displacement response of a lattice network, accurate near the isostatic limit.

    Exact stiffness in ``(X, δy)`` (entries multiples of 1/4), a float64 sparse Cholesky
    factor, and iterative refinement with double-double residuals (see the module
    docstring).  Works for any ``O_v``, ``O_v = 0`` included (where it must agree with the
    exact bottom-up engine).

    Parameters
    ----------
    network : ContactNetwork
    perturbation : BoundaryShift or BondStretch, optional
    max_steps : int
        Cap on refinement steps, at least 1.
    backend : {"auto", "pardiso", "cholespy", "superlu"}
        The float64 factorisation (:mod:`isostat.elastic.direct`).
    system : ExactStiffness, optional
        A previously assembled :func:`exact_stiffness` of this network and perturbation.

    Returns
    -------
    AccurateResponse

    Examples
    --------
    >>> from isostat.lattice.network import generate_network
    >>> from isostat.lattice.exact import displacements
    >>> net = generate_network(8, 40, seed=1)
    >>> a = accurate_response(net)
    >>> ex = displacements(net)
    >>> bool(a.trusted), bool(np.max(np.abs(a.dy - ex.dy)) <= 1e-12 * np.max(np.abs(ex.dy)))
    (True, True)
    """
    t0 = time.perf_counter()
    max_steps = check_int("max_steps", max_steps, minimum=1)
    W, H = network.width, network.height
    if system is None:
        system = exact_stiffness(network, perturbation)
    K, b = system.K, system.b
    nb = N_BOUNDARY_ROWS * W
    factor = _factorize(K, backend)
    notes = list(factor.notes)
    xh = factor.solve(b) if _maxnorm(b) > 0 else np.zeros_like(b)
    xl = np.zeros_like(xh)
    corr: list[float] = []
    steps = 0
    scale = _maxnorm(xh)
    if scale > 0:
        indptr, indices = K.indptr.astype(np.int64), K.indices.astype(np.int64)
        for steps in range(1, max_steps + 1):
            rh, _ = _dd_residual_kernel(indptr, indices, K.data, b, xh, xl)
            d = factor.solve(rh)
            c = _maxnorm(d) / max(_maxnorm(xh), np.finfo(float).tiny)
            if not math.isfinite(c):
                corr.append(math.inf)
                break
            _dd_add_kernel(xh, xl, d)
            corr.append(c)
            if c <= CORRECTION_FLOOR:
                break
            if len(corr) >= 3 and corr[-1] > MAX_CONTRACTION * corr[-2] and \
                    corr[-2] > MAX_CONTRACTION * corr[-3]:
                break                      # stalled or diverging: stop, report untrusted
    factor.free()
    if len(corr) >= 2 and corr[-2] > 0:
        rho = corr[-1] / corr[-2]
    else:
        rho = 0.0 if (corr and corr[-1] <= CORRECTION_FLOOR) or not corr else math.nan
    if not corr:
        fwd = 0.0
    elif rho == rho and rho < 1.0:
        fwd = corr[-1] * rho / (1.0 - rho)
    elif (len(corr) >= 3 and corr[0] > 0 and corr[1] / corr[0] < MAX_CONTRACTION
          and min(corr) <= STALL_FLOOR):
        # contracted, then stalled at double-double's own noise (cond(K') x 1e-32): the
        # iterate is as good as the noise; report the first contraction and the noise level
        rho = corr[1] / corr[0]
        fwd = max(corr[-3:])
    else:
        fwd = math.inf
    rh, rl = _dd_residual_kernel(K.indptr.astype(np.int64), K.indices.astype(np.int64),
                                 K.data, b, xh, xl)
    bn = float(np.linalg.norm(b))
    residual = float(np.linalg.norm(rh + rl)) / bn if bn > 0 else 0.0
    finite = bool(np.all(np.isfinite(xh)))
    rho_ok = not (rho == rho) or rho < MAX_CONTRACTION   # nan: converged in one step
    trusted = finite and rho_ok and fwd <= FORWARD_ERROR_TOL
    if trusted:
        reason = "ok"
    elif not finite:
        reason = "non-finite displacements"
    else:
        reason = (f"refinement did not converge (contraction {rho:.3g}, corrections "
                  f"{', '.join(f'{c:.2g}' for c in corr[-3:])}): K' too ill-conditioned for a "
                  "float64 factor (cond ~ 1/eps)")
    if notes:
        reason += "; " + "; ".join(notes)
    dx = np.zeros(W * H)
    dy = np.zeros(W * H)
    dy[:nb] = system.fixed_dy.reshape(-1)
    dx[nb:] = xh[0::2] / SQRT3
    dy[nb:] = xh[1::2]
    return AccurateResponse(dx.reshape(H, W), dy.reshape(H, W), steps, float(rho), float(fwd),
                            corr[0] if corr else 0.0, residual, bool(trusted), reason,
                            factor.backend, time.perf_counter() - t0)
