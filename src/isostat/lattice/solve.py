"""The displacement response of a lattice contact network: exact engine or elastic solve.

:func:`lattice_response` is the lattice adapter of the one elastic solve: the solver vocabulary
is dispatched by :func:`isostat.elastic.solvers.plan` (exact / rational bottom-up propagation for
isostatic networks, :func:`isostat.elastic.system.solve_elastic` otherwise), and at ``O_v = 0``
an elastic answer is checked against the exact engine (the paper's cross-check).

Issue 27, part 1: the serial stages around the factorisation.  By stage, ``isostat
susceptibility --width W --height W --ov 0.02 --samples 1 --seed 1 --json`` in one process
(default install, the stage functions wrapped; wall s, in brackets system s; RSS GiB at the
stage's end, ``/proc/self/status``, peak ``VmHWM``; ``nice 19``; 1000² both at load 1.7,
2000² this code at 1.8 and the code before at 3.2):

==========================================  =====================  =====================
stage                                       before                 now
==========================================  =====================  =====================
1000²: network (its kernel's cache load)    0.39 [0.03], 0.19      0.23 [0.04], 0.19
framework                                   0.55 [0.36], 0.32      0.15 [0.12], 0.25
Maxwell / floppy check                      0.02                   0.04
``assemble``                                0.80 [0.39], 0.59      0.44 [0.26], 0.56
load vector                                 0.09                   0.06
RSS when the factorisation starts           0.59                   0.56
two solves, refinement, residuals (load)    1.58                   1.06
peak (the factorisation)                    1.99                   1.94
2000²: framework                            0.93 [0.13], 0.58      0.93 [0.74], 0.53
``assemble``                                2.46 [1.08], 1.66      2.39 [1.39], 1.51
load vector                                 0.32, 1.75             0.86, 1.60
RSS when the factorisation starts           1.75                   1.48
peak (the factorisation)                    7.82                   7.54
==========================================  =====================  =====================

What changed, all with the same bits (``K``'s arrays, the solution, ``D_y``, the residual
and forward error identical to the code before at 400², 1000² and 2000², seed 1;
``tests/elastic/test_assemble_bits.py``): :meth:`ContactNetwork.framework` takes its bonds
from one compiled pass (:mod:`isostat.lattice._bond_kernels`) instead of
:meth:`ContactNetwork.bond_arrays` and its temporaries; ``assemble`` computes the 2D unit
vectors, DOF numbers and ``k d d^T`` in one compiled pass; :func:`solve_elastic` reuses the
refinement's ``||b - K x||`` for the reported residual (one sparse product fewer, ~0.05 s at
1000²) and drops the unit vectors and the DOF map before the factorisation; here the network
is dropped before the solve (the susceptibility sample holds no other reference), 0.13 GiB at
2000².
The serial stages alone (framework, floppy check, assembly, load vector; one process each,
the code before and this one in turn, load 1.4-1.8): 1000² median 0.79 s against 1.11 s
(5 pairs, ratios 0.45-1.02, median 0.64), 2000² 3.62 / 3.20 s against 5.86 / 6.06 s.
The whole command (``/usr/bin/time``, ``nice 19``, load 2.1-3.3 from other jobs, in turn):
peak 1.93-1.96 against 1.99-2.02 GiB at 1000² (6 pairs), 7.51-7.57 against 7.76-7.85 GiB at
2000² (5 pairs); wall time within the noise at 1000², and at 2000² slower in four pairs of five
(by 3.5-16 s, the factorisation's share; the same code's factorisation alone took 33 s and
60 s a minute apart): CHANGELOG, issue 27 part 1 (el13).

Not changed, and why: ``scipy.linalg`` (~0.1 s) is imported by numba itself (its BLAS check,
``numba.np.linalg.ensure_blas``, on the first compiled-kernel load), so a lazy import here
would save nothing; ``generate_network`` itself takes 25 ms at 1000² (84 ms at 2000²), the
rest of its stage is the compiled kernel's cache load; the assembly kernel (0.45-0.6 s at
1000², ~2 s at 2000²) is mostly system time, first touches of ``K``'s arrays and its
neighbour lists in 4 KiB pages.  Allocating those arrays with NumPy instead (huge pages)
cut the minor faults 527 k -> 155 k at 2000² but made the assembly 4.9-6.4 s against
2.7-3.0 s (system 3.0-4.3 against 1.4-2.9 s; two pairs, load 3.4): this virtual machine's
huge pages are dearer to touch the first time (compaction), as :mod:`isostat.elastic.direct`
found for the factor; not kept.  The factorisation itself (two halves in two threads,
:mod:`isostat.elastic._split`) is the rest of the run and was not touched.

References
----------
C. F. Moukarzel (1998), §4; model §4.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from isostat._validate import check_real
from isostat.elastic.solvers import Solver, plan
from isostat.elastic.system import solve_elastic
from isostat.lattice.accurate import accurate_response
from isostat.lattice.exact import displacements
from isostat.lattice.perturbation import BondStretch, BoundaryShift, default_perturbation

__all__ = ["EXACT_AGREEMENT_TOL", "LatticeResponse", "perturbation_arrays", "lattice_response"]

#: At O_v = 0 the elastic displacements must match the exact engine to this
#: relative (max-norm) accuracy, or the elastic answer is flagged untrusted.
EXACT_AGREEMENT_TOL = 1e-6


@dataclass(frozen=True)
class LatticeResponse:
    """Displacement response of a lattice contact network (:func:`lattice_response`).

    Attributes
    ----------
    dx, dy : ndarray, shape (H, W)
        Displacements ``δx``, ``δy`` of every site (boundary rows included).
    residual : float
        Relative residual of the elastic solve (0 for the exact engine).
    iterations : int
    method : str
        ``"exact"`` or the elastic method that ran (``"direct:pardiso"``, ``"pcg"``...).
    seconds : float
    trusted : bool
        For elastic solves at ``O_v = 0``: also requires agreement with the exact
        engine to ``EXACT_AGREEMENT_TOL`` (the paper's cross-check).
    reason : str
    exact_difference : float
        ``max |u_elastic - u_exact| / max |u_exact|`` when that check ran, else ``nan``.
    """

    dx: np.ndarray
    dy: np.ndarray
    residual: float
    iterations: int
    method: str
    seconds: float
    trusted: bool
    reason: str = "ok"
    exact_difference: float = float("nan")


def perturbation_arrays(network, perturbation) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(boundary_displacement (n, 2) or None, rest_length_change (m,) or None)`` of a
    :class:`~isostat.lattice.perturbation.BoundaryShift` / :class:`~isostat.lattice.perturbation.BondStretch`.

    Raises ``ValueError`` if a stretched bond is absent from the network.
    """
    W, H = network.width, network.height
    perturbation.validate(W, H)
    if isinstance(perturbation, BoundaryShift):
        ub = np.zeros((W * H, 2))
        ub[perturbation.row * W + perturbation.i0, 1] = perturbation.amount
        return ub, None
    if isinstance(perturbation, BondStretch):
        bonds = network.bond_arrays()
        site = perturbation.r * W + perturbation.i
        hit = np.flatnonzero((bonds.upper == site) & (bonds.kind == perturbation.kind))
        if len(hit) == 0:
            raise ValueError(f"bond {perturbation.kind_name} below site ({perturbation.i}, "
                             f"{perturbation.r}) is not in this network")
        eps = np.zeros(bonds.n_bonds)
        eps[hit[0]] = perturbation.eps
        return None, eps
    raise ValueError(f"perturbation must be a BoundaryShift or BondStretch, got {perturbation!r}")


def lattice_response(network, perturbation=None, *, solver: Solver = "auto",
                     rtol: float = 1e-10, check_exact: bool = True, method=None,
                     refine: bool = False, **solver_options) -> LatticeResponse:
    """Displacement response of a contact network to a perturbation (model §4).

    Parameters
    ----------
    network : ContactNetwork
    perturbation : BoundaryShift or BondStretch, optional
        Default: the paper's, boundary site ``(W // 2, 1)`` moved by ``(0, 1)``.
    solver : {"auto", "exact", "rational", "direct", "pcg", "cg", "dense"}
        Dispatched by :func:`isostat.elastic.solvers.plan`: ``exact``/``rational`` =
        bottom-up propagation (isostatic networks only), the others the elastic
        method of :func:`solve_elastic`; ``auto`` = ``exact`` when the network is
        isostatic, else the elastic ``auto`` choice.
    rtol : float
        Relative residual target of the elastic solve.
    check_exact : bool
        At ``O_v = 0`` with an elastic method, compare with the exact engine and mark
        the answer untrusted beyond ``EXACT_AGREEMENT_TOL`` (default True).
    method : str, optional
        Deprecated spelling of ``solver``.
    refine : bool
        With an elastic method (``"direct"``, or ``"auto"`` at ``O_v > 0``): solve by
        :func:`isostat.lattice.accurate.accurate_response` instead — the exact stiffness in
        ``(X, δy)`` and iterative refinement with double-double residuals, accurate where
        the plain float64 solve loses digits (small ``O_v``, heights of many decades of
        growth); ``trusted`` then comes from the refinement's measured contraction.
        ``method`` reads ``"accurate:<backend>"``, ``iterations`` the refinement steps.
    **solver_options
        Passed to :func:`solve_elastic` (``maxiter``, ``time_limit``, ``backend``).

    Returns
    -------
    LatticeResponse

    Examples
    --------
    >>> from isostat.lattice.network import generate_network
    >>> net = generate_network(8, 8, seed=2)
    >>> a = lattice_response(net, solver="exact")
    >>> b = lattice_response(net, solver="direct")
    >>> bool(b.trusted), bool(np.allclose(a.dy, b.dy, atol=1e-8))
    (True, True)
    """
    t0 = time.perf_counter()
    if method is not None:
        warnings.warn("lattice_response(method=...) is deprecated; use solver=...",
                      DeprecationWarning, stacklevel=2)
        solver = method
    how = plan(solver, isostatic=network.is_isostatic)
    rtol = check_real("rtol", rtol, minimum=0.0, maximum=1.0, strict_minimum=True)
    if perturbation is None:
        perturbation = default_perturbation(network.width)
    ub, eps = perturbation_arrays(network, perturbation)
    H, W = network.height, network.width
    if how.engine != "elastic":
        exact = displacements(network, perturbation,
                              method="rational" if how.engine == "rational" else "numba")
        ok = bool(np.all(np.isfinite(exact.dx)) and np.all(np.isfinite(exact.dy)))
        return LatticeResponse(exact.dx, exact.dy, 0.0, 0, how.engine, time.perf_counter() - t0,
                               ok, "ok" if ok else "non-finite displacements (overflow)")
    exact = displacements(network, perturbation) if network.is_isostatic and check_exact else None
    if refine:
        if how.method not in ("auto", "direct"):
            raise ValueError(f"refine=True refines a direct factorisation: solver must be "
                             f"'auto' or 'direct', got {solver!r}")
        acc = accurate_response(network, perturbation,
                                backend=solver_options.get("backend", "auto"))
        trusted, reason, diff = acc.trusted, acc.reason, float("nan")
        if exact is not None:
            diff = _relative_difference(acc.dx, acc.dy, exact)
            if not diff <= EXACT_AGREEMENT_TOL:
                trusted = False
                reason = (f"disagrees with the exact engine by {diff:.3g} (relative, max norm) "
                          f"> {EXACT_AGREEMENT_TOL:g}; " + reason)
        return LatticeResponse(acc.dx, acc.dy, acc.residual, acc.steps,
                               f"accurate:{acc.backend}", time.perf_counter() - t0, trusted,
                               reason, diff)
    framework = network.framework()
    # nothing below reads the network: where the caller holds none either (the susceptibility
    # sample), its arrays (0.13 GiB at 2000^2) are freed before the factorisation
    del network
    sol = solve_elastic(framework, boundary_displacement=ub, rest_length_change=eps,
                        method=how.method, rtol=rtol, **solver_options)
    del framework
    dx = sol.displacements[:, 0].reshape(H, W)
    dy = sol.displacements[:, 1].reshape(H, W)
    trusted, reason, diff = sol.trusted, sol.reason, float("nan")
    if exact is not None:
        diff = _relative_difference(dx, dy, exact)
        if not diff <= EXACT_AGREEMENT_TOL:
            trusted = False
            reason = (f"disagrees with the exact engine by {diff:.3g} (relative, max norm) > "
                      f"{EXACT_AGREEMENT_TOL:g}; " + reason)
    return LatticeResponse(dx, dy, sol.residual, sol.iterations, sol.method,
                           time.perf_counter() - t0, trusted, reason, diff)


def _relative_difference(dx, dy, exact) -> float:
    """``max |u - u_exact| / max |u_exact|`` (max norm over both components)."""
    scale = max(float(np.max(np.abs(exact.dx))), float(np.max(np.abs(exact.dy))))
    err = max(float(np.max(np.abs(dx - exact.dx))), float(np.max(np.abs(dy - exact.dy))))
    return err / scale if scale > 0 else err
