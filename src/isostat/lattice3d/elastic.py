"""The elastic response of the 3D pile: the ``O_v > 0`` solve of model §9 (and its ``O_v = 0`` check).

With overconstraints the bottom-up 3x3 propagation of :mod:`isostat.lattice3d.exact` no
longer applies: the displacement response to the perturbation of model §9 (boundary site
``(i0, j0, 1)`` shifted by ``(0, 0, amount)``, every other boundary site held) minimises the
linear elastic energy of model §4,

.. math::  E = \\tfrac12 \\sum_b k_b\\, \\delta l_b^2, \\qquad
           \\delta l_b = d_b \\cdot (u_{\\rm lower} - u_{\\rm upper}),

over the free sites of the 3D bar-joint framework
(:func:`isostat.lattice3d.network.to_framework`), by the one elastic solve of the package
(:func:`isostat.elastic.system.solve_elastic`, dimension-generic).  The solver vocabulary is
the 2D one (:mod:`isostat.elastic.solvers`): ``auto`` runs the exact engine on an isostatic
pile and the elastic ``auto`` choice otherwise; ``direct``, ``pcg``, ``cg`` and ``dense``
force an elastic solve, also at ``O_v = 0``, where it is checked against the exact engine (the
paper's cross-check, as in 2D: :func:`isostat.lattice.solve.lattice_response`) and flagged
untrusted beyond :data:`EXACT_AGREEMENT_TOL`.

Arrays are indexed ``[r, j, i]`` (layer, y, x), as in :class:`isostat.lattice3d.exact.DisplacementField3D`.

References
----------
C. F. Moukarzel (1998), §4; model §4, §9.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from isostat._validate import ResourceEstimate, check_int, check_probability, check_real
from isostat.elastic.direct import estimated_factor_bytes
from isostat.elastic.solvers import DIRECT_BACKENDS, DirectBackend, Solver, check_solver, plan
from isostat.elastic.system import solve_elastic
from isostat.lattice3d.exact import _check_apex, displacements
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS, Lattice3D
from isostat.lattice3d.network import Pile, generate_pile, to_framework
from isostat.lattice3d.observables import zero_force_share

__all__ = ["EXACT_AGREEMENT_TOL", "PileResponse3D", "boundary_shift", "pile_response",
           "ElasticSusceptibilityTask3D", "estimated_elastic_resources"]

#: At ``O_v = 0`` an elastic solve must match the exact engine to this relative (max-norm)
#: accuracy, or it is flagged untrusted (the 2D value,
#: :data:`isostat.lattice.solve.EXACT_AGREEMENT_TOL`).
EXACT_AGREEMENT_TOL = 1e-6


@dataclass(frozen=True)
class PileResponse3D:
    """Displacement response of a 3D pile (:func:`pile_response`).

    Attributes
    ----------
    dx, dy, dz : ndarray, shape (H, W, W)
        Displacements of every site, indexed ``[r, j, i]`` (boundary layers included).
    residual : float
        Relative residual of the elastic solve (0 for the exact engine).
    forward_error : float
        The elastic solve's forward-error estimate (``nan`` for the exact engine).
    iterations : int
    method : str
        ``"exact"``, ``"rational"`` or the elastic method that ran (``"direct:cholmod"``, …).
    seconds : float
    trusted : bool
        The elastic solve's trust flag (residual and forward error, as in 2D); at ``O_v = 0``
        also agreement with the exact engine to :data:`EXACT_AGREEMENT_TOL`.
    reason : str
    exact_difference : float
        ``max |u_elastic - u_exact| / max |u_exact|`` when that check ran, else ``nan``.
    n_dof : int
        Free degrees of freedom of the elastic problem (0 for the exact engine).
    """

    dx: np.ndarray
    dy: np.ndarray
    dz: np.ndarray
    residual: float
    forward_error: float
    iterations: int
    method: str
    seconds: float
    trusted: bool
    reason: str = "ok"
    exact_difference: float = float("nan")
    n_dof: int = 0

    @property
    def susceptibility_z(self) -> float:
        """``D_z = Σ δz²`` over the free sites (model §9)."""
        return float(np.sum(self.dz[N_BOUNDARY_LAYERS:] ** 2))

    @property
    def susceptibility(self) -> float:
        """``D = Σ |δ|²`` over the free sites."""
        free = slice(N_BOUNDARY_LAYERS, None)
        return float(np.sum(self.dx[free] ** 2 + self.dy[free] ** 2 + self.dz[free] ** 2))

    def layer_sum_dz2(self) -> np.ndarray:
        """``Σ δz²`` of every layer, shape (H,)."""
        return np.sum(self.dz ** 2, axis=(1, 2))


def boundary_shift(lattice: Lattice3D, i0: int | None = None, j0: int | None = None,
                   amount: float = 1.0) -> np.ndarray:
    """The perturbation of model §9 as a prescribed boundary displacement, shape (n, 3):
    site ``(i0, j0, 1)`` (default ``(W // 2, W // 2, 1)``) moved by ``(0, 0, amount)``, in
    the site order of :meth:`isostat.lattice3d.geometry.Lattice3D.positions`."""
    W = lattice.width
    i0, j0 = _check_apex(W, i0, j0)
    amount = check_real("amount", amount)
    ub = np.zeros((lattice.n_sites, 3))
    ub[(1 * W + j0) * W + i0, 2] = amount
    return ub


def _relative_difference(u: np.ndarray, exact: np.ndarray) -> float:
    scale = float(np.abs(exact).max())
    diff = float(np.abs(u - exact).max())
    return diff / scale if scale > 0 else diff


def pile_response(pile: Pile, *, i0: int | None = None, j0: int | None = None,
                  amount: float = 1.0, solver: Solver = "auto", backend: DirectBackend = "auto",
                  rtol: float = 1e-10, maxiter: int | None = None,
                  check_exact: bool = True) -> PileResponse3D:
    """Displacement response of a 3D pile to the perturbation of model §9.

    Parameters
    ----------
    pile : Pile
        Any pile (:func:`isostat.lattice3d.network.generate_pile`); overconstrained piles
        need an elastic solver.
    i0, j0 : int, optional
        The perturbed boundary site ``(i0, j0, 1)``; default ``(W // 2, W // 2)``.
    amount : float
        Its vertical shift.
    solver : {"auto", "exact", "rational", "direct", "pcg", "cg", "dense"}
        As in 2D (:func:`isostat.elastic.solvers.plan`): ``auto`` = the exact engine at
        ``O_v = 0``, else the elastic ``auto`` (``direct`` while the factor fits).
    backend : {"auto", "cholmod", "pardiso", "cholespy", "superlu"}
        The factorisation of ``direct``.
    rtol : float
        Target relative residual of the elastic solve, in (0, 1).
    maxiter : int, optional
        Iteration cap of ``cg`` / ``pcg``.
    check_exact : bool
        At ``O_v = 0``, compare an elastic answer with the exact engine (default True).

    Returns
    -------
    PileResponse3D

    Examples
    --------
    >>> from isostat.lattice3d.network import generate_pile
    >>> pile = generate_pile(4, 6, ov=0.0, seed=3)
    >>> r = pile_response(pile, solver="direct")
    >>> bool(r.trusted), r.exact_difference < EXACT_AGREEMENT_TOL
    (True, True)
    """
    t0 = time.perf_counter()
    if not isinstance(pile, Pile):
        raise ValueError(f"pile must be an isostat.lattice3d.network.Pile, got "
                         f"{type(pile).__name__}")
    solver = check_solver(solver)
    check_solver(backend, "backend", DIRECT_BACKENDS)
    rtol = check_real("rtol", rtol, minimum=0.0, maximum=1.0, strict_minimum=True)
    if maxiter is not None:
        maxiter = check_int("maxiter", maxiter, minimum=1)
    W, H = pile.width, pile.height
    i0, j0 = _check_apex(W, i0, j0)
    amount = check_real("amount", amount)
    isostatic = pile.is_isostatic
    p = plan(solver, isostatic=isostatic)
    if p.engine in ("exact", "rational"):
        f = displacements(pile, i0=i0, j0=j0, amount=amount,
                          method="numba" if p.engine == "exact" else "rational")
        return PileResponse3D(f.dx, f.dy, f.dz, 0.0, float("nan"), 0, p.engine,
                              time.perf_counter() - t0, True)
    fw = to_framework(pile)
    ub = boundary_shift(pile.lattice, i0, j0, amount)
    sol = solve_elastic(fw, boundary_displacement=ub, method=p.method, rtol=rtol,
                        maxiter=maxiter, backend=backend)
    u = sol.displacements.reshape(H, W, W, 3)
    trusted, reason, diff = sol.trusted, sol.reason, float("nan")
    if isostatic and check_exact:
        ex = displacements(pile, i0=i0, j0=j0, amount=amount)
        diff = _relative_difference(u, np.stack([ex.dx, ex.dy, ex.dz], axis=-1))
        if not diff <= EXACT_AGREEMENT_TOL:
            trusted = False
            reason = (f"elastic solve differs from the exact engine by {diff:.3g} (relative) > "
                      f"{EXACT_AGREEMENT_TOL:g}; " + reason)
    return PileResponse3D(u[..., 0].copy(), u[..., 1].copy(), u[..., 2].copy(), sol.residual,
                          sol.forward_error, sol.iterations, sol.method,
                          time.perf_counter() - t0, bool(trusted), reason, diff, sol.n_dof)


#: Direct (CHOLMOD, geometric nested dissection) solve of the pile at ``W = H = 40``
#: (182 400 DOF), seconds; nested dissection in 3D costs ``~ n^2`` flops.  Measured by
#: ``benchmarks/bench_elastic3d.py``: 438 s wall at load average 18 on the 2-core development
#: machine (peak RSS 1.86 GiB); the figure here assumes about a tenth of that on a quiet core
#: and is to be re-measured there.
_DIRECT_SECONDS_40 = 60.0


def _direct_seconds(width: int, height: int) -> float:
    n = 3.0 * float(width) ** 2 * max(int(height) - N_BOUNDARY_LAYERS, 1)
    return _DIRECT_SECONDS_40 * (n / 182_400.0) ** 2 + 1e-3


def estimated_elastic_resources(width: int, height: int, samples: int = 1, *, ov: float = 0.05,
                                solver: str = "auto") -> ResourceEstimate:
    """Peak memory (bytes) and wall time (s, one core) of ``samples`` elastic solves of the
    pile (the direct factor's fill, :func:`isostat.elastic.direct.estimated_factor_bytes` in
    3D, plus the stiffness matrix and the pile's arrays).

    >>> estimated_elastic_resources(40, 40).bytes > 1e8
    True
    """
    W, H, k = max(int(width), 2), max(int(height), 3), max(int(samples), 1)
    check_solver(solver)
    n_dof = 3 * W * W * (H - N_BOUNDARY_LAYERS)
    matrix = 12.0 * 33.0 * n_dof + 400.0 * W * W * H     # K (~33 nonzeros a row), pile, framework
    factor = estimated_factor_bytes(n_dof, dim=3) if solver in ("auto", "direct") else 0.0
    return ResourceEstimate(matrix + factor, k * _direct_seconds(W, H))


def _log10(x: float) -> float:
    return math.log10(x) if x > 0 else -math.inf


@dataclass(frozen=True)
class ElasticSusceptibilityTask3D:
    """``D_z`` of the default perturbation per sample, any ``O_v``, by :func:`pile_response`.

    The ``O_v > 0`` counterpart of :class:`isostat.lattice3d.observables.SusceptibilityTask3D`,
    with the same per-sample fields (``log10_Dz``, ``log10_D``, ``layer_log10_Dz`` (H,),
    ``zero_force_share``, ``oblique_fraction``, ``residual``, ``trusted``) plus ``method``;
    ``residual`` is here the elastic solve's relative residual.  Sample ``seed`` generates
    ``generate_pile(width, height, ov=ov, p_sym=p_sym, seed=seed)``, so at ``O_v = 0`` it is
    the exact task's pile.
    """

    width: int
    height: int
    ov: float = 0.0
    p_sym: float = 0.5
    solver: str = "auto"
    backend: str = "auto"
    rtol: float = 1e-10
    name: str = field(default="susceptibility3d_elastic", init=False)

    per_sample = ("log10_Dz", "log10_D", "layer_log10_Dz", "zero_force_share",
                  "oblique_fraction", "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        Lattice3D(self.width, self.height)
        check_probability("ov", self.ov)
        check_probability("p_sym", self.p_sym)
        check_solver(self.solver)
        check_solver(self.backend, "backend", DIRECT_BACKENDS)
        check_real("rtol", self.rtol, minimum=0.0, maximum=1.0, strict_minimum=True)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "ov": self.ov,
                "p_sym": self.p_sym, "solver": self.solver, "dim": 3}

    def estimated_sample_seconds(self) -> float:
        return _direct_seconds(self.width, self.height)

    def sample(self, seed) -> dict:
        pile = generate_pile(self.width, self.height, ov=self.ov, p_sym=self.p_sym, seed=seed)
        r = pile_response(pile, solver=self.solver, backend=self.backend, rtol=self.rtol)
        layer = r.layer_sum_dz2()
        layer_log = np.array([_log10(v) for v in layer])
        layer_log[:N_BOUNDARY_LAYERS] = -np.inf
        return {"log10_Dz": _log10(r.susceptibility_z), "log10_D": _log10(r.susceptibility),
                "layer_log10_Dz": layer_log, "zero_force_share": zero_force_share(pile),
                "oblique_fraction": pile.oblique_fraction, "residual": float(r.residual),
                "trusted": bool(r.trusted), "solver": r.method}
