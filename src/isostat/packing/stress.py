"""The stress and fabric state of a packing's contact network, and its force chains.

:func:`packing_stress` gives the Love–Weber stress of every grain and of the whole packing,
and the fabric tensor of the contact normals; :func:`force_chains` the strong network and the
force chains of Peters et al. (2005) built on that stress.  Both accept a gravity pile
(:class:`isostat.packing.gravity.Packing`: periodic in ``x``, rigid floor at ``y = 0``) or an
isotropic packing (:class:`isostat.packing.isotropic.IsotropicPacking`: doubly periodic
box), with their own contacts or the ones the caller passes (a packing read from a file).

Conventions
-----------
Contacts are central (frictionless): contact ``c = (i, j)`` with scalar force ``f_c``
(``f > 0`` compressive, ``f < 0`` tensile/cohesive) and unit normal ``n_c`` from ``i``
towards ``j``.  The force *on* ``i`` is ``-f_c n_c``, the force on ``j`` is ``+f_c n_c``.

- **Branch vector** ``l_c = x_j - x_i`` by minimum image across the periodic seam(s); at a
  floor contact (``j = -1``) ``l_c = (0, -y_i)``, from the centre to the floor point below it.
- **Contact point** of a grain–grain contact: the middle of the overlap lens,
  ``x_c = x_i + (r_i - δ/2) n_c`` with ``δ = r_i + r_j - |l_c|``; of a floor contact, the
  floor point ``(x_i, 0)``.  Hence ``r_ic - r_jc = l_c`` exactly (``r_ic = x_c - x_i``).
- **Stress sign**: tension positive (the mechanics convention), so a compressed packing has
  negative normal stresses; the **pressure** is ``p = -tr(σ)/2``, compressive positive.
- **Stress moment** of grain ``i`` (force × length): ``M_i = Σ_{c ∋ i} f_{c→i} ⊗ r_ic``;
  **contact virial** ``W = Σ_c f_{c→i} ⊗ l_c = -Σ_c f_c |l_c| n_c ⊗ n_c``; ``Σ_i M_i = W``
  (the two routes are computed independently and tested against each other).
- **Areas**: the packing's area ``A`` is ``box²`` (isotropic) or ``width × H`` with ``H`` the
  top of the highest grain, ``max_i (y_i + r_i)`` (pile).  A grain's area is its disk area
  divided by the packing fraction, ``A_i = π r_i² / φ`` with ``φ = Σ π r_i² / A`` (a
  Voronoi-like share: ``Σ A_i = A``), so ``σ_i = M_i / A_i`` and ``σ = W / A = Σ A_i σ_i / A``.
  Body forces (gravity) are not in ``σ``: it is the contact part of the stress.

For central forces ``M_i``, ``W`` and ``σ`` are symmetric by construction (each term is
``∝ n ⊗ n``); for a packing in force balance the Love–Weber formula is the grain's mean stress.

References
----------
A. E. H. Love, *A Treatise on the Mathematical Theory of Elasticity* (1927);
N. P. Kruyt and L. Rothenburg, J. Appl. Mech. 63 (1996) 706 (the stress and fabric of
granular assemblies); M. Oda, Soils Found. 12 (1972) 17 (fabric tensor);
J. F. Peters, M. Muthuswamy, J. Wibowo and A. Tordesillas, Mech. Mater. 37 (2005) 1063
(force chains from the principal stress of each grain).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from isostat.packing.contacts import PackingContacts, find_contacts
from isostat.packing.gravity import Packing
from isostat.packing.isotropic import IsotropicPacking, find_isotropic_contacts

__all__ = ["PackingStress", "packing_stress", "ForceChains", "force_chains",
           "CHAIN_ANGLE_DEG", "CHAIN_MIN_LENGTH"]

#: Peters et al.'s angle criterion: a chain link's branch vector lies within this angle
#: (degrees) of both grains' most compressive principal directions.
CHAIN_ANGLE_DEG = 45.0

#: Shortest chain kept, in grains (Peters et al.: three).
CHAIN_MIN_LENGTH = 3


@dataclass(frozen=True)
class PackingStress:
    """Love–Weber stress and fabric of a packing (conventions: module docstring).

    Attributes
    ----------
    contacts : isostat.packing.contacts.PackingContacts
        The contacts used (``m`` of them).
    branch : ndarray, shape (m, 2)
        Branch vectors ``l_c`` (mean diameters).
    moment : ndarray, shape (n, 2, 2)
        Stress moment ``M_i = Σ f_{c→i} ⊗ r_ic`` of every grain (force × length; tension
        positive; zero for a grain without contact).
    grain_area : ndarray, shape (n,)
        ``A_i = π r_i² / φ`` (squared mean diameters).
    grain_stress : ndarray, shape (n, 2, 2)
        ``σ_i = M_i / A_i`` (force / length; tension positive).
    principal_stress : ndarray, shape (n,)
        Most compressive principal stress of each grain, compressive positive:
        ``-λ_min(σ_i)`` (negative when the grain is in tension in every direction).
    principal_direction : ndarray, shape (n, 2)
        Unit eigenvector of ``λ_min(σ_i)`` (a direction: the sign is arbitrary; ``(1, 0)``
        for a grain with isotropic or zero stress).
    virial : ndarray, shape (2, 2)
        Contact virial ``W = Σ_c f_{c→i} ⊗ l_c`` (force × length, tension positive).
    area : float
        ``A`` (squared mean diameters).
    stress : ndarray, shape (2, 2)
        ``σ = W / A`` (tension positive).
    pressure : float
        ``-tr(σ) / 2`` (compressive positive; for an isotropic packing, its virial pressure).
    fabric : ndarray, shape (2, 2)
        ``F = (1/m) Σ_c n_c ⊗ n_c`` over all contacts, floor contacts included (trace 1;
        NaN without contacts).
    grain_fabric : ndarray, shape (n, 2, 2)
        The same over each grain's contacts (NaN for a grain without contact).
    fabric_anisotropy : float
        ``2 (λ1 - λ2)`` of ``F``: 0 isotropic, 2 all normals parallel.
    fabric_angle : float
        Angle of the major principal direction of ``F`` from the ``x`` axis, degrees in
        ``[0, 180)`` (90: vertical).
    """

    contacts: PackingContacts
    branch: np.ndarray
    moment: np.ndarray
    grain_area: np.ndarray
    grain_stress: np.ndarray
    principal_stress: np.ndarray
    principal_direction: np.ndarray
    virial: np.ndarray
    area: float
    stress: np.ndarray
    pressure: float
    fabric: np.ndarray
    grain_fabric: np.ndarray
    fabric_anisotropy: float
    fabric_angle: float

    def record(self) -> dict:
        """JSON-ready fields: ``stress_xx``, ``stress_xy``, ``stress_yy`` (tension positive,
        force / length), ``pressure``, ``fabric_anisotropy``, ``fabric_angle``."""
        s = self.stress
        return {"stress_xx": float(s[0, 0]), "stress_xy": float(s[0, 1]),
                "stress_yy": float(s[1, 1]), "pressure": float(self.pressure),
                "fabric_anisotropy": float(self.fabric_anisotropy),
                "fabric_angle": float(self.fabric_angle)}


@dataclass(frozen=True)
class ForceChains:
    """The strong network and the force chains of a packing.

    Attributes
    ----------
    strong : ndarray, shape (m,), bool
        Contacts with ``f > <f>``, the mean over the compressive contacts (``f > 0``);
        tensile contacts are never strong.
    strong_contact_share : float
        ``strong.sum() / m`` (NaN without contacts).
    contact_chain : ndarray, shape (m,), int64
        Chain of each contact (``-1``: none); chains are numbered ``0, 1, ...`` by their
        smallest grain index.  Floor contacts are never chain links (the floor is no grain).
    grain_chain : ndarray, shape (n,), int64
        Chain of each grain (``-1``: none).
    lengths : ndarray, shape (k,), int64
        Grains in each chain.
    grains_in_chains : float
        Share of all grains that belong to a chain.
    angle : float
        The angle criterion used (degrees).
    min_length : int
        The shortest chain kept (grains).
    """

    strong: np.ndarray
    strong_contact_share: float
    contact_chain: np.ndarray
    grain_chain: np.ndarray
    lengths: np.ndarray
    grains_in_chains: float
    angle: float
    min_length: int

    @property
    def n_chains(self) -> int:
        return len(self.lengths)

    @property
    def length_mean(self) -> float:
        """Mean chain length in grains (NaN without chains)."""
        return float(self.lengths.mean()) if len(self.lengths) else float("nan")

    @property
    def length_max(self) -> int:
        """Longest chain in grains (0 without chains)."""
        return int(self.lengths.max()) if len(self.lengths) else 0

    def record(self) -> dict:
        """JSON-ready fields: ``chains``, ``chain_length_mean``, ``chain_length_max``,
        ``strong_contact_share``, ``grains_in_chains``."""
        return {"chains": self.n_chains, "chain_length_mean": self.length_mean,
                "chain_length_max": self.length_max,
                "strong_contact_share": float(self.strong_contact_share),
                "grains_in_chains": float(self.grains_in_chains)}


def _geometry(packing):
    """``(positions, radii, area, periods)``; ``periods`` (2,) with ``inf`` for none."""
    if isinstance(packing, IsotropicPacking):
        L = float(packing.box)
        return packing.positions, 0.5 * packing.diameters, L * L, np.array([L, L])
    if isinstance(packing, Packing):
        radii = 0.5 * packing.diameters
        top = float(np.max(packing.positions[:, 1] + radii)) if packing.n_grains else 0.0
        return packing.positions, radii, packing.width * top, np.array([packing.width, np.inf])
    raise ValueError(f"packing must be a Packing or an IsotropicPacking, got "
                     f"{type(packing).__name__}")


def _sym_eig_min(a, b, c):
    """Smallest eigenvalue of ``[[a, b], [b, c]]`` and its unit eigenvector (vectorised)."""
    half = 0.5 * (a - c)
    rad = np.hypot(half, b)
    lam = 0.5 * (a + c) - rad
    # the major eigenvector is at 0.5 atan2(2b, a - c); the minor one 90 degrees further
    theta = 0.5 * np.arctan2(2.0 * b, a - c) + 0.5 * np.pi
    theta = np.where(rad > 0, theta, 0.0)
    return lam, np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def packing_stress(packing: Packing | IsotropicPacking,
                   contacts: PackingContacts | None = None) -> PackingStress:
    """Love–Weber stress of every grain and of the packing, and the contact fabric.

    Parameters
    ----------
    packing : isostat.packing.gravity.Packing or isostat.packing.isotropic.IsotropicPacking
    contacts : isostat.packing.contacts.PackingContacts, optional
        Default: :func:`~isostat.packing.contacts.find_contacts` (pile) or
        :func:`~isostat.packing.isotropic.find_isotropic_contacts` (box).  Only ``i``, ``j``
        and ``force`` are used; normals and branch vectors come from the positions.

    Returns
    -------
    PackingStress
        Tension-positive stresses; ``pressure`` compressive positive (module docstring).

    Examples
    --------
    >>> from isostat.packing import generate_isotropic_packing
    >>> p = generate_isotropic_packing(64, 1e-3, seed=1)
    >>> s = packing_stress(p)
    >>> abs(s.pressure - p.internal_pressure) < 1e-12 * p.internal_pressure
    True
    """
    pos, radii, area, period = _geometry(packing)
    if contacts is None:
        contacts = (find_isotropic_contacts(packing) if isinstance(packing, IsotropicPacking)
                    else find_contacts(packing))
    n = len(radii)
    i = np.asarray(contacts.i, dtype=np.int64)
    j = np.asarray(contacts.j, dtype=np.int64)
    f = np.asarray(contacts.force, dtype=float)
    if i.shape != j.shape or f.shape != i.shape:
        raise ValueError("contacts: i, j and force must have the same length")
    if len(i) and (i.min() < 0 or i.max() >= n or j.max() >= n or j.min() < -1):
        raise ValueError(f"contacts: grain indices must be in [0, {n}) (j = -1: floor)")
    floor = j < 0
    if floor.any() and isinstance(packing, IsotropicPacking):
        raise ValueError("contacts: an isotropic packing has no floor (j = -1)")
    jg = np.where(floor, 0, j)
    branch = pos[jg] - pos[i]
    finite = np.isfinite(period)
    branch[:, finite] -= period[finite] * np.round(branch[:, finite] / period[finite])
    branch[floor] = np.column_stack([np.zeros(floor.sum()), -pos[i[floor], 1]])
    dist = np.hypot(branch[:, 0], branch[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = branch / dist[:, None]
    # contact points: the middle of the overlap lens; the floor point below the grain
    delta = radii[i] + radii[jg] - dist
    r_ic = normal * (radii[i] - 0.5 * delta)[:, None]
    r_ic[floor] = branch[floor]
    r_jc = r_ic - branch
    f_on_i = -f[:, None] * normal
    # route 1: the stress moment of every grain, its contacts' f ⊗ r summed
    mi = f_on_i[:, :, None] * r_ic[:, None, :]
    mj = (-f_on_i)[:, :, None] * r_jc[:, None, :]
    moment = np.zeros((n, 2, 2))
    gg = ~floor
    for a in range(2):
        for b in range(2):
            moment[:, a, b] = (np.bincount(i, mi[:, a, b], minlength=n)
                               + np.bincount(j[gg], mj[gg, a, b], minlength=n))
    # route 2: the contact virial, f ⊗ l per contact
    virial = np.einsum("ca,cb->ab", f_on_i, branch) if len(i) else np.zeros((2, 2))
    disk = np.pi * radii**2
    phi = disk.sum() / area if area > 0 else np.nan
    grain_area = disk / phi
    grain_stress = moment / grain_area[:, None, None]
    lam, direction = _sym_eig_min(grain_stress[:, 0, 0], 0.5 * (grain_stress[:, 0, 1]
                                  + grain_stress[:, 1, 0]), grain_stress[:, 1, 1])
    stress = virial / area if area > 0 else np.full((2, 2), np.nan)
    # fabric: n ⊗ n per contact, per grain (both ends) and for the packing
    nn = normal[:, :, None] * normal[:, None, :]
    deg = (np.bincount(i, minlength=n) + np.bincount(j[gg], minlength=n)).astype(float)
    gfab = np.zeros((n, 2, 2))
    for a in range(2):
        for b in range(2):
            gfab[:, a, b] = (np.bincount(i, nn[:, a, b], minlength=n)
                             + np.bincount(j[gg], nn[gg, a, b], minlength=n))
    with np.errstate(invalid="ignore", divide="ignore"):
        gfab /= deg[:, None, None]
    if len(i):
        fabric = nn.mean(axis=0)
        d = fabric[0, 0] - fabric[1, 1]
        anis = 2.0 * float(np.hypot(d, 2.0 * fabric[0, 1]))
        angle = float(np.degrees(0.5 * np.arctan2(2.0 * fabric[0, 1], d))) % 180.0
    else:
        fabric = np.full((2, 2), np.nan)
        anis = angle = float("nan")
    return PackingStress(contacts=contacts, branch=branch, moment=moment, grain_area=grain_area,
                         grain_stress=grain_stress, principal_stress=-lam,
                         principal_direction=direction, virial=virial, area=float(area),
                         stress=stress, pressure=float(-0.5 * np.trace(stress)), fabric=fabric,
                         grain_fabric=gfab, fabric_anisotropy=anis, fabric_angle=angle)


def force_chains(packing: Packing | IsotropicPacking, contacts: PackingContacts | None = None, *,
                 angle: float = CHAIN_ANGLE_DEG, min_length: int = CHAIN_MIN_LENGTH,
                 stress: PackingStress | None = None) -> ForceChains:
    """The strong network and the force chains (Peters et al. 2005) of a packing.

    A grain–grain contact ``(i, j)`` is a **chain link** when (a) it is compressive
    (``f > 0``: a tensile, cohesive contact is never a link, whatever its magnitude);
    (b) both grains' most compressive principal stresses (``PackingStress.principal_stress``,
    compressive positive) are positive and exceed their mean over **all** grains (rattlers
    and grains without contact count as zero, as in Peters et al.); and (c) its branch vector
    lies within ``angle`` of both grains' most compressive principal directions (directions,
    not vectors: ``|cos| >= cos angle``).  A **chain** is a connected component of links with
    at least ``min_length`` grains.  Floor contacts are never links.

    Parameters
    ----------
    packing : isostat.packing.gravity.Packing or isostat.packing.isotropic.IsotropicPacking
    contacts : isostat.packing.contacts.PackingContacts, optional
        As in :func:`packing_stress`.
    angle : float
        Angle criterion in degrees, in ``[0, 90]`` (default :data:`CHAIN_ANGLE_DEG`).
    min_length : int
        Shortest chain kept, in grains, ``>= 2`` (default :data:`CHAIN_MIN_LENGTH`).
    stress : PackingStress, optional
        :func:`packing_stress` of the same packing and contacts, if already computed.

    Returns
    -------
    ForceChains
    """
    angle = float(angle)
    if not 0.0 <= angle <= 90.0:
        raise ValueError(f"angle must be in [0, 90] degrees, got {angle}")
    if isinstance(min_length, bool) or int(min_length) != min_length or min_length < 2:
        raise ValueError(f"min_length must be an integer >= 2, got {min_length!r}")
    min_length = int(min_length)
    if stress is None:
        stress = packing_stress(packing, contacts)
    c = stress.contacts
    i, j = np.asarray(c.i, dtype=np.int64), np.asarray(c.j, dtype=np.int64)
    f = np.asarray(c.force, dtype=float)
    n, m = len(stress.grain_area), len(i)
    compressive = f > 0
    strong = compressive & (f > f[compressive].mean()) if compressive.any() else compressive
    s = stress.principal_stress
    hot = (s > 0) & (s > s.mean()) if n else np.zeros(0, dtype=bool)
    gg = j >= 0
    jg = np.where(gg, j, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = stress.branch / np.hypot(*stress.branch.T)[:, None]
    d = stress.principal_direction
    cos_min = np.cos(np.radians(angle))
    aligned = ((np.abs(np.sum(u * d[i], axis=1)) >= cos_min - 1e-12)
               & (np.abs(np.sum(u * d[jg], axis=1)) >= cos_min - 1e-12))
    link = gg & compressive & hot[i] & hot[jg] & aligned
    graph = coo_matrix((np.ones(int(link.sum())), (i[link], j[link])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    linked = np.zeros(n, dtype=bool)
    linked[i[link]] = True
    linked[j[link]] = True
    size = np.bincount(label, minlength=n)
    keep = linked & (size[label] >= min_length)
    # number the kept components by their smallest grain (labels are first-visit ordered)
    kept_labels = np.unique(label[keep])
    first = np.full(n, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    order = kept_labels[np.argsort(first[kept_labels], kind="stable")]
    renumber = np.full(n, -1, dtype=np.int64)
    renumber[order] = np.arange(len(order))
    grain_chain = np.where(keep, renumber[label], -1)
    contact_chain = np.where(link & keep[i], renumber[label[i]], -1)
    lengths = size[order].astype(np.int64)
    return ForceChains(strong=strong, strong_contact_share=float(strong.mean()) if m else np.nan,
                       contact_chain=contact_chain.astype(np.int64),
                       grain_chain=grain_chain.astype(np.int64), lengths=lengths,
                       grains_in_chains=float(keep.mean()) if n else np.nan, angle=angle,
                       min_length=min_length)
