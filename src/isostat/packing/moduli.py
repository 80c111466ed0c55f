"""Bulk and shear moduli of a packing: the full Hessian (stiffness and contact-force terms) with
the non-affine relaxation; and of an unstressed spring network.

A homogeneous deformation ``F = I + γ S`` of the periodic box (``S`` one of the unit strains of
:data:`STRAINS`) moves every bar vector affinely, ``r_b → F r_b``, and the grains then relax
non-affinely: ``r_b = F r_b + u_j − u_i`` with ``u`` minimising the energy at the deformed box.

Packings (:func:`packing_moduli`)
---------------------------------
The energy is the true pair energy ``U = Σ_b V(δ_b)``, ``V = k δ^α / α`` (``α = 2`` harmonic,
``5/2`` Hertz, :mod:`isostat.packing.isotropic`), ``δ_b = σ_b − |r_b|``.  Its Hessian in a bar
vector is

.. math::  K_b = ∂^2 V / ∂r ∂r = k_b\\, n n^T − (f_b / r_b)(I − n n^T),
           \\quad k_b = V''(δ_b), \\; f_b = V'(δ_b) > 0 \\text{ (compressive)},

the *stiffness term* and the *contact-force (prestress) term*; the second is negative for
compressive forces, it softens the transverse directions.  With the ``2 n`` grain
displacements and the strain ``γ`` as degrees of freedom,

.. math::  H_{uu} = Σ_b B_b^T K_b B_b, \\quad Ξ = Σ_b B_b^T K_b\\, S r_b, \\quad
           H_{γγ} = Σ_b (S r_b)^T K_b\\, S r_b

(``B_b u = u_j − u_i``), and the relaxed curvature of the energy per area at the deformed
(prescribed) box is

.. math::  c_S = \\frac{1}{A}\\,\\frac{d^2 U_{min}}{dγ^2} = (H_{γγ} − Ξ^T H_{uu}^{+} Ξ) / A,

one sparse direct solve (SuperLU, one grain pinned: the two translations are the exact zero
modes of ``H_uu`` and ``Ξ`` carries no net force).  ``c_S`` is the *fixed-box* curvature, the
strain-energy definition.  At finite pressure the moduli of a stressed solid are the
stress–strain coefficients (Wallace): with the pressure ``P = Σ_b f_b r_b / (2 A)`` of the
network,

* **bulk modulus** ``B = −A dP/dA = c_bulk / 4 + P / 2`` (``S = I``): the response of the
  pressure to a change of area; the fixed-box curvature ``B_fixed_box = c_bulk / 4 = B − P/2``
  (``d^2 U / dγ^2`` includes the ``−P d^2A/dγ^2`` of the work against the pressure),
* **shear moduli** ``G = dσ_{xy}/dγ = c_S − P / 2`` for pure shear ``S = diag(½, −½)`` and
  simple shear ``S = [[0, ½], [½, 0]]``: the curvature of the energy along an area-preserving
  shear (``diag(e^{γ/2}, e^{−γ/2})``, or Lees–Edwards ``[[1, γ], [0, 1]]`` averaged over its
  two senses); ``I + γS`` shrinks the area at second order, hence
  ``G_fixed_box = c_S = G + P/2``.  ``G`` is the mean of the two (a disordered packing is
  isotropic only on average).

Equivalently ``B`` and ``G`` are the curvatures of the *enthalpy* ``H = U + P A`` per area
along ``I + γ S`` (fixed pressure ``P``), and ``B_fixed_box``, ``G_fixed_box`` those of ``U``
(fixed box); they differ by ``O(p)``.  In every case the box is prescribed by the strain and
only the grains relax.  ``affine_*``: the same without the relaxation (``Ξ`` dropped).

Rattlers (fewer than ``d + 1 = 3`` contacts, removed iteratively) and their contacts are left
out: in a packing converged to ``max|F| ≤ force_tol p d`` they carry forces of that order only.

A packing relaxed with the box *size* free but its *shape* fixed is stable against grain
displacements (``unstable_modes = 0``: the fixed-box Hessian has no negative eigenvalue, counted
from the inertia of its LU) but may be unstable to shear: a shear modulus can be negative
(Dagois-Bohy et al., PRL 109, 095703 (2012); e.g. ``N = 1000`` Hertz at ``p = 1e-3``, seed 4).
Near such an instability the linear response holds only for very small strains.  The moduli are
those of the state given; near jamming the smallest (``G_pure`` of a Hertzian packing at
``p = 1e-4``) move by ~1e-3 relative within the packing's own force tolerance.

The unstressed network
----------------------
:func:`network_moduli`: the same deformation of a spring network at rest (bar stiffness
``k_b``, no force): ``K_b = k_b n n^T``, the one elastic solve of the package
(:func:`isostat.elastic.system.solve_elastic` with rest-length change ``−δl^aff``).  A 2D
isotropic solid has ``E / A = ½ λ (tr ε)^2 + μ ε:ε``, so ``B = λ + μ = E_min / (2 A)`` for
``S = I`` and ``G = μ = 2 E_min / A`` for the shears.  :func:`packing_moduli` also reports these
of the packing's contact network (``bulk_modulus_unstressed``, ``shear_modulus_unstressed``):
the moduli the package reported before the prestress term was added (the *unstressed
network*, which near jamming overestimates ``G`` by a factor ~2–5, issue 24).

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003), §V
(``B ∝ p^0``, ``G ∝ p^{1/2}`` for harmonic contacts, ``G / B ∝ Δz``); D. C. Wallace,
*Thermodynamics of Crystals* (1972), ch. 1 (stress–strain coefficients of a stressed solid);
C. E. Maloney, A. Lemaître, PRE 74, 016118 (2006) (non-affine relaxation through the Hessian);
model §4.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from isostat._validate import check_choice
from isostat.elastic.linalg import FloppyNetworkError, compatibility_matrix
from isostat.elastic.system import assemble, bond_elongations, solve_elastic
from isostat.packing.isotropic import isotropic_framework

__all__ = ["ElasticModuli", "network_moduli", "packing_moduli", "packing_hessian",
           "STRAINS", "IsotropicSusceptibility", "isotropic_susceptibility",
           "HESSIAN_METHODS"]

#: The three unit strains (bulk, pure shear, simple shear).
STRAINS = {
    "bulk": np.array([[1.0, 0.0], [0.0, 1.0]]),
    "pure_shear": np.array([[0.5, 0.0], [0.0, -0.5]]),
    "simple_shear": np.array([[0.0, 0.5], [0.5, 0.0]]),
}
#: An unbalanced affine force below this many ulps of the bar forces is rounding: the affine
#: state is already relaxed (a Bravais crystal), no solve.
AFFINE_ROUNDING_ULPS = 256.0
#: Energy density per unit strain squared -> modulus.
_FACTOR = {"bulk": 0.5, "pure_shear": 2.0, "simple_shear": 2.0}


#: Methods of the full-Hessian solve: SuperLU (sparse) or a dense LU (small packings, tests).
HESSIAN_METHODS = ("direct", "dense")
#: A relative residual of the relaxation solves above this is not trusted.
HESSIAN_RESIDUAL_TOL = 1e-8


@dataclass(frozen=True)
class ElasticModuli:
    """Linear-response moduli (units of ``k``, i.e. of the pressure; module docstring).

    For a packing (:func:`packing_moduli`) the moduli of the packing (full Hessian, relaxed);
    for a spring network at rest (:func:`network_moduli`) the conventions coincide.

    Attributes
    ----------
    bulk_modulus : float
        ``B = −A dP/dA`` (stress–strain; the curvature of the enthalpy at pressure ``P``).
    shear_modulus : float
        ``G = (G_pure + G_simple) / 2``, stress–strain (area-preserving shear).
    shear_pure, shear_simple : float
        The two shear moduli.  NaN (all moduli) when a solve is not trusted.
    affine_bulk, affine_shear : float
        The same without the non-affine relaxation (upper bounds).
    trusted : bool
        Every solve trusted.
    residual : float
        Largest relative residual of the solves.
    solver : str
    reason : str
    bulk_modulus_fixed_box, shear_modulus_fixed_box : float
        The curvatures of the energy at the prescribed box along ``I + γ S``:
        ``B − P/2`` and ``G + P/2`` (equal to ``B``, ``G`` at ``P = 0``).
    pressure : float
        ``P = Σ f_b r_b / (2 A)`` of the (non-rattler) network (0 for a network at rest).
    unstable_modes : int
        Negative eigenvalues of the fixed-box Hessian besides the translations (0 for a
        stable packing; ``-1`` not computed).
    unstressed : ElasticModuli or None
        The moduli of the packing's contact network at rest (:func:`network_moduli`: stiffness
        term only); None for a network at rest itself.
    """

    bulk_modulus: float
    shear_modulus: float
    shear_pure: float
    shear_simple: float
    affine_bulk: float
    affine_shear: float
    trusted: bool
    residual: float
    solver: str
    reason: str = "ok"
    bulk_modulus_fixed_box: float = math.nan
    shear_modulus_fixed_box: float = math.nan
    pressure: float = 0.0
    unstable_modes: int = -1
    unstressed: "ElasticModuli | None" = None

    @property
    def ratio(self) -> float:
        """``G / B``."""
        return self.shear_modulus / self.bulk_modulus

    @property
    def bulk_modulus_unstressed(self) -> float:
        """``B`` of the unstressed contact network (stiffness term only)."""
        return self.bulk_modulus if self.unstressed is None else self.unstressed.bulk_modulus

    @property
    def shear_modulus_unstressed(self) -> float:
        """``G`` of the unstressed contact network (stiffness term only)."""
        return self.shear_modulus if self.unstressed is None else self.unstressed.shear_modulus


def _affine_elongation(unit: np.ndarray, vec: np.ndarray, strain: np.ndarray) -> np.ndarray:
    return np.einsum("bi,ij,bj->b", unit, strain, vec)


def network_moduli(framework, area: float, *, method: str = "direct") -> ElasticModuli:
    """Moduli of a doubly periodic framework (no fixed joint) of box area ``area``.

    Parameters
    ----------
    framework : isostat.elastic.framework.Framework
        ``period_x`` and ``period_y`` set, bar stiffnesses ``k_b``.
    area : float
        Box area ``period_x * period_y``.
    method : {"direct", "dense", "auto", "pcg", "cg"}
        The elastic method (:func:`isostat.elastic.system.solve_elastic`).
    """
    if framework.period_x is None or framework.period_y is None:
        raise ValueError("framework must be periodic in x and y (period_x and period_y)")
    if not area > 0:
        raise ValueError(f"area must be > 0, got {area}")
    vec = framework.bond_vectors()
    unit = vec / np.hypot(vec[:, 0], vec[:, 1])[:, None]
    k = framework.stiffness
    out, aff = {}, {}
    residual, trusted, used, reasons = 0.0, True, "", []
    try:
        system = assemble(framework)
    except FloppyNetworkError as exc:
        system, reasons = None, [str(exc)]
    At = compatibility_matrix(framework, joints="all").T.tocsr()
    for name, strain in STRAINS.items():
        e_aff = _affine_elongation(unit, vec, strain)
        aff[name] = _FACTOR[name] * 0.5 * float(np.sum(k * e_aff**2)) / area
        if system is None:
            out[name] = float("nan")
            trusted = False
            continue
        # the unbalanced force of the affine state; at rounding level (a Bravais crystal)
        # there is no non-affine relaxation to compute
        unbalanced = np.linalg.norm(At @ (k * e_aff))
        scale = float(np.sqrt(np.sum((k * e_aff) ** 2)))
        if unbalanced <= AFFINE_ROUNDING_ULPS * np.finfo(float).eps * max(scale, 1e-300):
            out[name] = aff[name]
            continue
        try:
            sol = solve_elastic(framework, rest_length_change=-e_aff, method=method,
                                system=system)
        except FloppyNetworkError as exc:
            out[name], trusted = float("nan"), False
            reasons.append(str(exc))
            continue
        e = bond_elongations(framework, sol.displacements) + e_aff
        value = _FACTOR[name] * 0.5 * float(np.sum(k * e**2)) / area
        out[name] = value if sol.trusted else float("nan")
        trusted &= bool(sol.trusted)
        residual = max(residual, float(sol.residual))
        used = sol.method
        if not sol.trusted:
            reasons.append(f"{name}: {sol.reason}")
    if not trusted:
        warnings.warn("the contact network is floppy or its solve untrusted, so its elastic "
                      "moduli are not defined (returned as NaN): " + "; ".join(reasons),
                      RuntimeWarning, stacklevel=2)
    g = 0.5 * (out["pure_shear"] + out["simple_shear"])
    return ElasticModuli(bulk_modulus=out["bulk"], shear_modulus=g,
                         shear_pure=out["pure_shear"], shear_simple=out["simple_shear"],
                         affine_bulk=aff["bulk"],
                         affine_shear=0.5 * (aff["pure_shear"] + aff["simple_shear"]),
                         trusted=bool(trusted), residual=residual, solver=used,
                         reason="ok" if not reasons else "; ".join(reasons),
                         bulk_modulus_fixed_box=out["bulk"], shear_modulus_fixed_box=g,
                         pressure=0.0)


def _bar_hessians(network, alpha: float) -> np.ndarray:
    """``K_b = k_b n n^T − (f_b / r_b)(I − n n^T)``, shape (m, 2, 2) (module docstring)."""
    r = np.asarray(network.bond_vectors, dtype=float)
    length = np.hypot(r[:, 0], r[:, 1])
    n = r / length[:, None]
    kb = np.asarray(network.framework.stiffness, dtype=float)
    f = np.asarray(network.force, dtype=float)
    nn = n[:, :, None] * n[:, None, :]
    return kb[:, None, None] * nn - (f / length)[:, None, None] * (np.eye(2) - nn)


def _block_matrix(bonds: np.ndarray, blocks: np.ndarray, n_joints: int) -> sp.csr_matrix:
    """``Σ_b B_b^T K_b B_b`` (2 n × 2 n) from the 2 × 2 blocks, ``B_b u = u_j − u_i``."""
    i, j = bonds[:, 0], bonds[:, 1]
    rows, cols, vals = [], [], []
    for a in range(2):
        for c in range(2):
            kac = blocks[:, a, c]
            for p, q, s in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
                rows.append(2 * p + a)
                cols.append(2 * q + c)
                vals.append(s * kac)
    H = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(2 * n_joints, 2 * n_joints)).tocsr()
    H.sum_duplicates()
    return H


def packing_hessian(packing, *, network=None) -> sp.csr_matrix:
    """The full Hessian ``∂^2 U / ∂u ∂u`` at fixed box of the packing's non-rattler grains.

    Stiffness and contact-force terms (module docstring); shape (2 n, 2 n), joint ``a``'s
    ``x`` and ``y`` in rows ``2 a`` and ``2 a + 1`` (joints: ``network.grain``).  The two
    translations are exact zero modes; a stable packing has no negative eigenvalue.
    """
    if network is None:
        network = isotropic_framework(packing)
    fw = network.framework
    return _block_matrix(np.asarray(fw.bonds), _bar_hessians(network, packing.alpha),
                         fw.n_joints)


class _PinnedSolver:
    """Solves ``H_uu x = b`` for a force-free ``b``, grain 0 pinned (translations removed);
    counts the negative eigenvalues of the pinned matrix (Sylvester's law of inertia on the
    symmetric LU: SuperLU with diagonal pivots and the same row and column order)."""

    def __init__(self, H: sp.csr_matrix, method: str) -> None:
        self.H = H
        K = H[2:, 2:]
        self.method = method
        self.negative = -1
        if method == "dense":
            Kd = K.toarray()
            w = np.linalg.eigvalsh(Kd)
            self.negative = int(np.sum(w < 0))
            self._dense = Kd
        else:
            self._lu = splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
            if np.array_equal(self._lu.perm_r, self._lu.perm_c):
                self.negative = int(np.sum(self._lu.U.diagonal() < 0))

    def solve(self, b: np.ndarray) -> tuple[np.ndarray, float]:
        if self.method == "dense":
            x2 = np.linalg.solve(self._dense, b[2:])
        else:
            x2 = self._lu.solve(b[2:])
        x = np.concatenate([[0.0, 0.0], x2])
        res = float(np.linalg.norm(self.H @ x - b) / max(np.linalg.norm(b), 1e-300))
        return x, res


def _network_pressure(network, area: float) -> float:
    return float(np.sum(network.force * np.hypot(*np.asarray(network.bond_vectors).T))
                 / (2.0 * area))


def packing_moduli(packing, *, method: str = "direct", network=None) -> ElasticModuli:
    """Bulk and shear moduli of an :class:`~isostat.packing.isotropic.IsotropicPacking` from
    the full Hessian of its non-rattler grains (stiffness and contact-force terms, non-affine
    relaxation; module docstring), and those of its unstressed contact network.

    Parameters
    ----------
    packing : IsotropicPacking
        Harmonic or Hertzian contacts.
    method : {"direct", "dense"}
        SuperLU on the sparse Hessian, or a dense solve (small packings).
    network : IsotropicNetwork, optional
        :func:`~isostat.packing.isotropic.isotropic_framework` of ``packing`` if already built.

    Returns
    -------
    ElasticModuli
        ``bulk_modulus`` (``−A dP/dA``), ``shear_modulus`` and the fixed-box curvatures;
        ``unstressed``: :func:`network_moduli` of the contact network.
    """
    check_choice("method", method, HESSIAN_METHODS)
    if network is None:
        network = isotropic_framework(packing)
    fw = network.framework
    area = packing.area
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        unstressed = network_moduli(fw, area, method="direct")
    nan = float("nan")
    P = _network_pressure(network, area) if fw.n_bonds else 0.0
    if fw.n_joints < 2 or fw.n_bonds == 0:
        return ElasticModuli(nan, nan, nan, nan, nan, nan, False, nan, method,
                             "no contact network", nan, nan, P, -1, unstressed)
    blocks = _bar_hessians(network, packing.alpha)
    bonds = np.asarray(fw.bonds)
    H = _block_matrix(bonds, blocks, fw.n_joints)
    r = np.asarray(network.bond_vectors, dtype=float)
    reasons: list[str] = []
    try:
        solver = _PinnedSolver(H, method)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        solver, reasons = None, [f"the fixed-box Hessian is singular beyond the translations "
                                 f"(a floppy mode): {exc}"]
    curv, aff, residual = {}, {}, 0.0
    for name, S in STRAINS.items():
        Sr = r @ S.T
        KSr = np.einsum("bac,bc->ba", blocks, Sr)
        aff[name] = float(np.sum(Sr * KSr)) / area
        if solver is None:
            curv[name] = nan
            continue
        xi = np.zeros((fw.n_joints, 2))
        np.add.at(xi, bonds[:, 1], KSr)
        np.add.at(xi, bonds[:, 0], -KSr)
        xi = xi.ravel()
        # an unbalanced affine force at rounding level (a Bravais crystal): no relaxation
        scale = float(np.sqrt(np.sum(KSr**2)))
        if np.linalg.norm(xi) <= AFFINE_ROUNDING_ULPS * np.finfo(float).eps * max(scale, 1e-300):
            curv[name] = aff[name]
            continue
        x, res = solver.solve(xi)
        residual = max(residual, res)
        curv[name] = aff[name] - float(xi @ x) / area
        if not np.isfinite(curv[name]) or res > HESSIAN_RESIDUAL_TOL:
            reasons.append(f"{name}: relative residual {res:.3g} (tolerance "
                           f"{HESSIAN_RESIDUAL_TOL:g})")
    unstable = -1 if solver is None else solver.negative
    if unstable > 0:
        reasons.append(f"the fixed-box Hessian has {unstable} negative eigenvalue(s): the packing "
                       "is not a stable minimum (not converged?)")
    trusted = not reasons
    if not trusted:
        curv = {k: nan for k in curv}
    bulk_fb = 0.25 * curv["bulk"]
    g_fb = 0.5 * (curv["pure_shear"] + curv["simple_shear"])
    # stress-strain coefficients: B = c/4 + P/2, G = c - P/2 (module docstring)
    return ElasticModuli(
        bulk_modulus=bulk_fb + 0.5 * P, shear_modulus=g_fb - 0.5 * P,
        shear_pure=curv["pure_shear"] - 0.5 * P, shear_simple=curv["simple_shear"] - 0.5 * P,
        affine_bulk=0.25 * aff["bulk"] + 0.5 * P,
        affine_shear=0.5 * (aff["pure_shear"] + aff["simple_shear"]) - 0.5 * P,
        trusted=bool(trusted), residual=residual,
        solver="superlu" if method == "direct" else "dense",
        reason="ok" if trusted else "; ".join(reasons), bulk_modulus_fixed_box=bulk_fb,
        shear_modulus_fixed_box=g_fb, pressure=P, unstable_modes=int(unstable),
        unstressed=unstressed)


@dataclass(frozen=True)
class IsotropicSusceptibility:
    """Response of an isotropic packing's contact network to a unit stretch of one contact.

    The analogue of the gravity piles' floor shift (:func:`isostat.packing.contacts.packing_susceptibility`)
    in a box with no boundary: the contact whose midpoint is closest to the box centre gets the
    rest-length change ``ε = 1`` (model §5, the response field ``δ^{(b)}``), every other bar
    keeps its rest length, the translations are projected out.

    Attributes
    ----------
    bond : int
        The stretched bar (index into the network's bars).
    susceptibility : float
        ``D = Σ_i |u_i|^2``.
    susceptibility_y : float
        ``D_y = Σ_i u_{y,i}^2``.
    solver : str
    residual, forward_error : float
    trusted : bool
    """

    bond: int
    susceptibility: float
    susceptibility_y: float
    solver: str
    residual: float
    forward_error: float
    trusted: bool


def isotropic_susceptibility(packing, *, method: str = "direct",
                             network=None) -> IsotropicSusceptibility:
    """Susceptibility ``D`` of an isotropic packing's contact network (see
    :class:`IsotropicSusceptibility`), through :func:`isostat.elastic.system.solve_elastic`."""
    if network is None:
        network = isotropic_framework(packing)
    fw = network.framework
    if fw.n_bonds == 0:
        raise ValueError("the packing has no contact network to perturb")
    mid = np.asarray(fw.positions)[fw.bonds[:, 0]] + 0.5 * network.bond_vectors
    mid -= packing.box * np.floor(mid / packing.box)
    c = 0.5 * packing.box
    bond = int(np.argmin(np.hypot(mid[:, 0] - c, mid[:, 1] - c)))
    eps = np.zeros(fw.n_bonds)
    eps[bond] = 1.0
    try:
        sol = solve_elastic(fw, rest_length_change=eps, method=method)
    except FloppyNetworkError:
        return IsotropicSusceptibility(bond, float("nan"), float("nan"), "", float("nan"),
                                       float("nan"), False)
    u = sol.displacements
    return IsotropicSusceptibility(bond=bond, susceptibility=float(np.sum(u**2)),
                                   susceptibility_y=float(np.sum(u[:, 1] ** 2)),
                                   solver=sol.method, residual=float(sol.residual),
                                   forward_error=float(sol.forward_error),
                                   trusted=bool(sol.trusted))
