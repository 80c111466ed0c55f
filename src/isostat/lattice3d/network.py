"""Isostatic piles on the body-centred lattice and their top-down generation (model §9).

A :class:`Pile` holds, for every free site, its configuration (three non-coplanar
supports: an oblique triple or a vertical wedge), the redundant bond an overconstrained
site adds (``-1`` if none), and the compressive bond forces.  :func:`generate_pile`
builds one realisation with model §9's rule; :func:`framework_arrays` and
:func:`to_framework` turn it into a three-dimensional bar-joint framework.

References
----------
Model §9; C. F. Moukarzel (1998), §2 (isostaticity in ``d`` dimensions) and §3.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isostat._random import as_generator
from isostat._validate import check_choice, check_memory, check_probability, check_real
from isostat.elastic.framework import Framework
from isostat.lattice3d import _kernels, _reference
from isostat.lattice3d.geometry import (BOND_UNIT_VECTORS, CONFIG_BOUNDARY, CONFIG_NAMES,
                                        N_BOUNDARY_LAYERS, N_CONFIGS, SPACING, SUPPORTS,
                                        Lattice3D)
from isostat.lattice3d.rational import generate_exact

__all__ = ["Pile", "PileBonds", "FrameworkArrays", "pile_keys", "generate_pile",
           "framework_arrays", "to_framework", "incoming_forces"]

#: Bytes per site of a Pile's arrays (config 1, extra 1, forces 40), checked up front.
PILE_BYTES_PER_SITE = 42


def pile_keys(seed) -> tuple[int, int]:
    """Two 64-bit keys (configuration and overconstraint streams) from a seed."""
    rng = as_generator(seed)
    keys = rng.integers(0, 2**64, size=2, dtype=np.uint64)
    return int(keys[0]), int(keys[1])


@dataclass(frozen=True)
class PileBonds:
    """The pile's bonds as index arrays, ordered by upper site then kind.

    ``upper``, ``lower`` (m,) int64 site indices; ``kind`` (m,) int8 (0 = D, 1–4 = Q);
    ``unit`` (m, 3) unit vectors upper -> lower; ``force`` (m,) compressive forces (0 on
    the redundant bond of an overconstrained site); ``redundant`` (m,) bool.
    """

    upper: np.ndarray
    lower: np.ndarray
    kind: np.ndarray
    unit: np.ndarray
    force: np.ndarray
    redundant: np.ndarray

    @property
    def n_bonds(self) -> int:
        return len(self.upper)


@dataclass(frozen=True)
class FrameworkArrays:
    """A pile as the arrays of a 3D bar-joint framework.

    ``positions`` (n, 3); ``bonds`` (m, 2) ``(upper, lower)`` in :class:`PileBonds`
    order; ``fixed`` (n,) bool (layers 0–1); ``period_x = period_y = W a``.
    """

    positions: np.ndarray
    bonds: np.ndarray
    fixed: np.ndarray
    period_x: float
    period_y: float


@dataclass(frozen=True)
class Pile:
    """One realisation of the 3D contact network on a ``W × W × H`` lattice.

    Attributes
    ----------
    lattice : Lattice3D
    config : ndarray, shape (H, W, W), uint8
        Configuration codes 0–7 (:mod:`isostat.lattice3d.geometry`); 8 on layers 0–1.
    extra : ndarray, shape (H, W, W), int8
        Kind of the redundant bond of an overconstrained site, ``-1`` if none.
    forces : ndarray, shape (H, W, W, 5), float64
        Compressive force on the bond of each kind below each site (units of ``w``).
    weight : float
    p_sym, ov : float
    keys : tuple of int
    """

    lattice: Lattice3D
    config: np.ndarray
    extra: np.ndarray
    forces: np.ndarray
    weight: float
    p_sym: float
    ov: float
    keys: tuple

    def __post_init__(self) -> None:
        shape = (self.lattice.height, self.lattice.width, self.lattice.width)
        for name, want in (("config", shape), ("extra", shape), ("forces", shape + (5,))):
            if getattr(self, name).shape != want:
                raise ValueError(f"{name} must have shape {want}, got {getattr(self, name).shape}")
            getattr(self, name).setflags(write=False)

    @property
    def width(self) -> int:
        return self.lattice.width

    @property
    def height(self) -> int:
        return self.lattice.height

    @property
    def is_isostatic(self) -> bool:
        return not bool((self.extra >= 0).any())

    @property
    def n_overconstrained(self) -> int:
        return int((self.extra >= 0).sum())

    def has_bond(self) -> np.ndarray:
        """Which lower bonds exist, shape (H, W, W, 5), bool (layers 0–1 have none)."""
        present = np.zeros(self.forces.shape, dtype=bool)
        free = self.config[N_BOUNDARY_LAYERS:]
        present[N_BOUNDARY_LAYERS:] = SUPPORTS[np.minimum(free, N_CONFIGS - 1)]
        e = self.extra
        idx = np.nonzero(e >= 0)
        present[idx + (e[idx].astype(np.int64),)] = True
        return present

    def bonds(self) -> PileBonds:
        """All bonds as index arrays (see :class:`PileBonds`)."""
        present = self.has_bond()
        lower_all = np.zeros(self.forces.shape, dtype=np.int64)
        lower_all[N_BOUNDARY_LAYERS:] = self.lattice.lower_neighbour_indices()
        site, kind = np.nonzero(present.reshape(-1, 5))
        extra = self.extra.reshape(-1)[site]
        return PileBonds(site.astype(np.int64), lower_all.reshape(-1, 5)[site, kind],
                         kind.astype(np.int8), BOND_UNIT_VECTORS[kind],
                         self.forces.reshape(-1, 5)[site, kind], extra == kind)

    def total_weight(self) -> float:
        """``W² (H - 2) w``."""
        return float(self.weight * self.lattice.n_free_sites)

    def boundary_reaction(self) -> float:
        """Total vertical force the free layers exert on layers 0–1."""
        b = self.bonds()
        into = b.lower < N_BOUNDARY_LAYERS * self.width ** 2
        return float(np.sum(b.force[into] * -b.unit[into, 2]))

    def force_residual(self) -> np.ndarray:
        """Net force on every free site, shape (H, W, W, 3) (layers 0–1 zero).

        Weight ``(0, 0, -w)`` plus ``f d`` of every bond from above, minus the supports'
        ``f d``: the vector identity of force balance (model §9).
        """
        b = self.bonds()
        n = self.lattice.n_sites
        net = np.zeros((n, 3))
        net[:, 2] -= self.weight
        fd = b.force[:, None] * b.unit
        np.add.at(net, b.lower, fd)
        np.add.at(net, b.upper, -fd)
        net = net.reshape(self.height, self.width, self.width, 3)
        net[:N_BOUNDARY_LAYERS] = 0.0
        return net

    def configuration_counts(self) -> dict[str, int]:
        """Free sites by configuration code name (``O0`` … ``O3``, ``V+x`` … ``V-y``)."""
        counts = np.bincount(self.config[N_BOUNDARY_LAYERS:].ravel(), minlength=N_CONFIGS)
        return {CONFIG_NAMES[c]: int(counts[c]) for c in range(N_CONFIGS)}

    @property
    def oblique_fraction(self) -> float:
        """Share of free sites on an oblique triple (``p_sym`` in expectation)."""
        return float((self.config[N_BOUNDARY_LAYERS:] < 4).mean())


def generate_pile(width: int, height: int, *, ov: float = 0.0, p_sym: float = 0.5,
                  weight: float = 1.0, seed=0, method: str = "numba") -> Pile:
    """Generate one pile with the top-down rule of model §9.

    Parameters
    ----------
    width, height : int
        ``W >= 2`` sites per layer edge, ``H >= 3`` layers (layers 0–1 fixed).
    ov : float
        Probability ``O_v`` in [0, 1] that a site gets one redundant bond (zero force).
    p_sym : float
        Probability in [0, 1] of an oblique triple (model: 1/2).
    weight : float
        Grain weight ``w > 0``.
    seed : int, SeedSequence or Generator
    method : {"numba", "numpy", "rational"}
        Compiled kernel, NumPy reference, or exact fractions (``ov = 0`` only; forces
        rounded to float64 at the end).  All give the same pile.

    Examples
    --------
    >>> pile = generate_pile(4, 6, seed=1)
    >>> bool((pile.forces >= 0).all()), pile.is_isostatic
    (True, True)
    """
    lattice = Lattice3D(width, height)
    ov = check_probability("ov", ov)
    p_sym = check_probability("p_sym", p_sym)
    weight = check_real("weight", weight, minimum=0.0, strict_minimum=True)
    check_choice("method", method, ("numba", "numpy", "rational"))
    W, H = lattice.width, lattice.height
    check_memory(PILE_BYTES_PER_SITE * float(W) ** 2 * H, f"a {W} x {W} x {H} pile")
    keys = pile_keys(seed)
    if method == "numba":
        config = np.full((H, W, W), CONFIG_BOUNDARY, dtype=np.uint8)
        extra = np.full((H, W, W), -1, dtype=np.int8)
        forces = np.zeros((H, W, W, 5))
        _kernels.generate_layers(W, H - 1, N_BOUNDARY_LAYERS, np.uint64(keys[0]),
                                 np.uint64(keys[1]), p_sym, ov, weight, np.zeros((3, W, W)),
                                 np.zeros((3, 4, W, W)), np.zeros((0, 1), dtype=np.uint8), 0,
                                 config, extra, forces, np.zeros(10, dtype=np.int64),
                                 np.zeros(1))
    elif method == "numpy":
        config, extra, forces, _ = _reference.generate(W, H, keys[0], keys[1], p_sym, ov, weight)
    else:
        if ov != 0.0:
            raise ValueError(f"method='rational' generates isostatic piles only (ov = 0), "
                             f"got ov={ov}")
        ex = generate_exact(W, H, keys[0], p_sym, weight)
        config = np.array(ex.config, dtype=np.uint8)
        extra = np.full((H, W, W), -1, dtype=np.int8)
        forces = np.array([[[[float(f) for f in site] for site in row] for row in layer]
                           for layer in ex.forces])
    return Pile(lattice, config, extra, forces, weight, p_sym, ov, keys)


def incoming_forces(pile: Pile, *, scaled: bool = False) -> np.ndarray:
    """The force ``F`` on every site before its supports react, shape (H, W, W, 3): the
    weight plus ``f d`` of every bond from above (what the rule chooses from).

    ``scaled``: in the exact variables ``(F_x / a, F_y / a, F_z)``, where the unit vectors
    are ``(±1/2, ±1/2, -1/2)`` and ``(0, 0, -1)``: with unit weights the sums are exact, so
    ties (``F_x == |F_y|``) are seen as the generation saw them.
    """
    b = pile.bonds()
    unit = b.unit.copy()
    if scaled:
        unit[:, :2] = np.rint(unit[:, :2] / SPACING * 2) / 2
    F = np.zeros((pile.lattice.n_sites, 3))
    F[:, 2] -= pile.weight
    np.add.at(F, b.lower, b.force[:, None] * unit)
    return F.reshape(pile.height, pile.width, pile.width, 3)


def framework_arrays(pile: Pile) -> FrameworkArrays:
    """The pile as 3D bar-joint arrays over all ``W² H`` sites, layers 0–1 fixed."""
    b = pile.bonds()
    fixed = np.zeros(pile.lattice.n_sites, dtype=bool)
    fixed[: N_BOUNDARY_LAYERS * pile.width ** 2] = True
    period = pile.lattice.period
    return FrameworkArrays(pile.lattice.positions(), np.column_stack([b.upper, b.lower]),
                           fixed, period, period)


def to_framework(pile: Pile, stiffness: np.ndarray | float | None = None) -> Framework:
    """The pile as an :class:`isostat.elastic.Framework` in three dimensions.

    Needs the dimension-generic ``Framework`` (positions ``(n, d)``; ``period_x`` and
    ``period_y`` acting on coordinates 0 and 1); with a two-dimensional-only
    ``Framework`` this raises its ``ValueError`` on the positions' shape.
    """
    arr = framework_arrays(pile)
    k = None if stiffness is None else np.broadcast_to(
        np.asarray(stiffness, dtype=float), (len(arr.bonds),)).copy()
    return Framework(arr.positions, arr.bonds, fixed=arr.fixed, period_x=arr.period_x,
                     period_y=arr.period_y, stiffness=k)
