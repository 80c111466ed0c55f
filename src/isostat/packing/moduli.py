"""Bulk and shear moduli of a contact network: affine deformation plus non-affine relaxation.

A homogeneous strain ``ε`` (symmetric 2 × 2) of the periodic box stretches every bar ``b`` of the
contact network affinely by ``δl^aff_b = n_b · ε r_b`` (``r_b`` the minimum-image bar vector,
``n_b`` its direction).  The grains then relax non-affinely: the displacements ``u`` minimise

.. math::  E(u) = \\tfrac12 \\sum_b k_b (A u + δl^{aff})_b^2,

the one elastic solve of the package (:func:`isostat.elastic.system.solve_elastic` with the
rest-length change ``-δl^aff``; the two translations are the declared zero modes of the doubly
periodic framework).  With ``E_min`` the relaxed energy and ``A`` the box area, a 2D isotropic
solid has ``E_min / A = ½ λ (tr ε)^2 + μ ε:ε``, so

* **bulk modulus** ``B = λ + μ = E_min / (2 A)`` for ``ε = 1`` (unit isotropic strain),
* **shear modulus** ``G = μ = 2 E_min / A`` for pure shear ``ε = diag(½, −½)`` and for simple
  shear ``ε = [[0, ½], [½, 0]]`` (a disordered packing is isotropic only on average: both are
  reported and ``G`` is their mean).

The bar stiffness is ``k_b = U''(δ_b)`` (``k`` harmonic, ``(3/2) k δ^{1/2}`` Hertzian): the
*unstressed* network.  The prestress term ``-(f_b / r_b)(I - n n^T)`` of the full Hessian and the
``O(p)`` terms of moduli at finite pressure are left out: they change ``B`` and ``G`` by
``O(p / k)``, below the ``G ∝ p^{1/2}`` (harmonic) being measured only at the largest pressures.

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306 (2003), §V
(``B ∝ p^0``, ``G ∝ p^{1/2}`` for harmonic contacts, ``G / B ∝ Δz``); model §4.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from isostat.elastic.linalg import FloppyNetworkError, compatibility_matrix
from isostat.elastic.system import assemble, bond_elongations, solve_elastic
from isostat.packing.isotropic import isotropic_framework

__all__ = ["ElasticModuli", "network_moduli", "packing_moduli", "STRAINS", "IsotropicSusceptibility",
           "isotropic_susceptibility"]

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


@dataclass(frozen=True)
class ElasticModuli:
    """Linear-response moduli of a contact network (units of ``k``, i.e. of the pressure).

    Attributes
    ----------
    bulk_modulus, shear_modulus : float
        ``B`` and ``G = (G_pure + G_simple) / 2`` (relaxed); NaN when a solve is not trusted.
    shear_pure, shear_simple : float
        The two shear moduli.
    affine_bulk, affine_shear : float
        Without the non-affine relaxation (upper bounds).
    trusted : bool
        All three elastic solves trusted.
    residual : float
        Largest relative residual of the three solves.
    solver : str
    reason : str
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

    @property
    def ratio(self) -> float:
        """``G / B``."""
        return self.shear_modulus / self.bulk_modulus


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
                         reason="ok" if not reasons else "; ".join(reasons))


def packing_moduli(packing, *, method: str = "direct", network=None) -> ElasticModuli:
    """Bulk and shear moduli of an :class:`~isostat.packing.isotropic.IsotropicPacking`'s
    non-rattler contact network (module docstring)."""
    if network is None:
        network = isotropic_framework(packing)
    return network_moduli(network.framework, packing.area, method=method)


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
