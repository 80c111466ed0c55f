"""Contact networks of the triangular model and their top-down generation (model §2–3).

A :class:`ContactNetwork` holds, for every free site, its isostatic support
configuration (S, L or R), whether it is overconstrained (all three lower
bonds present, the third carrying zero force), the compressive bond forces
and the grain weights.  :func:`generate_network` builds one realisation with
the paper's rule: top-down, S with probability ``p_sym``, otherwise R if the
total force on the site points right, L if left (a fair coin on a tie).

References
----------
C. F. Moukarzel (1998), §3.1, Fig. "twodim"; model §2–3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from isostat._random import as_generator
from isostat._validate import check_choice, check_int, check_memory, check_probability, check_real
from isostat.elastic.framework import Framework
from isostat.lattice import _kernels, _reference
from isostat.lattice._bond_kernels import bond_pairs
from isostat.lattice.geometry import (BOND_KINDS, BOND_UNIT_VECTORS, CONFIG_BOUNDARY, CONFIG_L,
                                      CONFIG_NAMES, CONFIG_R, CONFIG_S, N_BOUNDARY_ROWS, Lattice)
from isostat.lattice.rational import generate_exact

__all__ = [
    "BondArrays", "ContactNetwork", "generate_network", "network_keys", "network_from_config",
]

#: Support bonds (by kind) of each configuration: S = {LL, LR}, L = {D, LL}, R = {D, LR}.
SUPPORTS = np.array([[False, True, True], [True, True, False], [True, False, True]])


def network_keys(seed) -> tuple[int, int, int]:
    """Three 64-bit keys (configuration, overconstraint, weight streams) from a seed.

    ``seed`` may be an int, a :class:`numpy.random.SeedSequence` or a
    :class:`numpy.random.Generator`; the keys are drawn from it, so one
    realisation is a pure function of ``(parameters, seed)``.
    """
    rng = as_generator(seed)
    keys = rng.integers(0, 2**64, size=3, dtype=np.uint64)
    return tuple(int(k) for k in keys)


@dataclass(frozen=True)
class BondArrays:
    """The network's bonds as index arrays, ordered by upper site then kind.

    Attributes
    ----------
    upper, lower : ndarray, shape (m,), int64
        Site indices (``r * W + i``) of the upper (free) site and its lower neighbour.
    kind : ndarray, shape (m,), int8
        0 = D, 1 = LL, 2 = LR.
    unit : ndarray, shape (m, 2)
        Unit vector ``d`` from upper to lower site.
    force : ndarray, shape (m,)
        Compressive force (>= 0); 0 on the redundant bond of an overconstrained site.
    """

    upper: np.ndarray
    lower: np.ndarray
    kind: np.ndarray
    unit: np.ndarray
    force: np.ndarray

    @property
    def n_bonds(self) -> int:
        return len(self.upper)


@dataclass(frozen=True)
class ContactNetwork:
    """One realisation of the contact network on a ``W × H`` lattice.

    Attributes
    ----------
    lattice : Lattice
    config : ndarray, shape (H, W), uint8
        0 = S, 1 = L, 2 = R on free rows; 3 on the boundary rows 0–1.
    overconstrained : ndarray, shape (H, W), bool
        All three lower bonds present (the third carries zero force).
    forces : ndarray, shape (H, W, 3), float64
        Compressive force on the bond of each kind below each site (units of w).
    weights : ndarray, shape (H, W), float64
        Grain weights (0 on the boundary rows).
    p_sym, ov : float
        Generation parameters (``nan`` when the network was given, not generated).
    keys : tuple of int or None
        Random-stream keys it was generated with.
    """

    lattice: Lattice
    config: np.ndarray
    overconstrained: np.ndarray
    forces: np.ndarray
    weights: np.ndarray
    p_sym: float = float("nan")
    ov: float = float("nan")
    keys: tuple | None = None

    def __post_init__(self) -> None:
        shape = (self.lattice.height, self.lattice.width)
        for name in ("config", "overconstrained", "weights"):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {getattr(self, name).shape}")
        if self.forces.shape != shape + (3,):
            raise ValueError(f"forces must have shape {shape + (3,)}, got {self.forces.shape}")
        for name in ("config", "overconstrained", "forces", "weights"):
            getattr(self, name).setflags(write=False)

    @property
    def width(self) -> int:
        return self.lattice.width

    @property
    def height(self) -> int:
        return self.lattice.height

    @property
    def is_isostatic(self) -> bool:
        """True when no site is overconstrained (O_v = 0 realisation)."""
        return not bool(self.overconstrained.any())

    @property
    def n_overconstrained(self) -> int:
        return int(self.overconstrained.sum())

    def has_bond(self) -> np.ndarray:
        """Which lower bonds exist, shape (H, W, 3), bool (rows 0–1 have none)."""
        H = self.height
        present = np.zeros((H, self.width, 3), dtype=bool)
        free = self.config[N_BOUNDARY_ROWS:]
        present[N_BOUNDARY_ROWS:] = SUPPORTS[np.minimum(free, 2)]
        present[N_BOUNDARY_ROWS:] |= self.overconstrained[N_BOUNDARY_ROWS:, :, None]
        return present

    def bond_arrays(self) -> BondArrays:
        """All bonds as index arrays (see :class:`BondArrays`)."""
        present = self.has_bond()
        lower_all = np.zeros((self.height, self.width, 3), dtype=np.int64)
        lower_all[N_BOUNDARY_ROWS:] = self.lattice.lower_neighbour_indices()
        site, kind = np.nonzero(present.reshape(-1, 3))
        return BondArrays(
            upper=site.astype(np.int64),
            lower=lower_all.reshape(-1, 3)[site, kind],
            kind=kind.astype(np.int8),
            unit=BOND_UNIT_VECTORS[kind],
            force=self.forces.reshape(-1, 3)[site, kind],
        )

    def framework(self, stiffness: np.ndarray | float | None = None) -> Framework:
        """The network as a :class:`Framework` over all ``H·W`` sites, rows 0–1 fixed.

        Bonds are ``(upper, lower)`` pairs in :meth:`bond_arrays` order.
        """
        # the pairs straight from the configurations: no BondArrays temporaries
        # (isostat.lattice._bond_kernels; the same bonds in the same order)
        pairs = bond_pairs(self.config, self.overconstrained, N_BOUNDARY_ROWS)
        fixed = np.zeros(self.lattice.n_sites, dtype=bool)
        fixed[: N_BOUNDARY_ROWS * self.width] = True
        k = None if stiffness is None else np.broadcast_to(
            np.asarray(stiffness, dtype=float), (len(pairs),)).copy()
        return Framework(self.lattice.positions(), pairs, fixed=fixed,
                         period_x=self.lattice.period_x, stiffness=k)

    def total_weight(self) -> float:
        return float(self.weights[N_BOUNDARY_ROWS:].sum())

    def boundary_reaction(self) -> float:
        """Total vertical force the free rows exert on the boundary rows 0–1."""
        b = self.bond_arrays()
        into_boundary = b.lower < N_BOUNDARY_ROWS * self.width
        return float(np.sum(b.force[into_boundary] * -b.unit[into_boundary, 1]))

    def force_residual(self) -> np.ndarray:
        """Net force on every free site, shape (H, W, 2) (zero at equilibrium; rows 0–1 zero).

        Weight ``(0, -w)`` plus the push ``f d`` of every bond from an upper
        neighbour, minus the supports' reactions ``f d`` (model §3).
        """
        b = self.bond_arrays()
        n = self.lattice.n_sites
        net = np.zeros((n, 2))
        net[:, 1] -= self.weights.reshape(-1)
        fd = b.force[:, None] * b.unit
        np.add.at(net, b.lower, fd)     # pushed by the upper grain along d
        np.add.at(net, b.upper, -fd)    # the support pushes back
        net = net.reshape(self.height, self.width, 2)
        net[:N_BOUNDARY_ROWS] = 0.0
        return net

    def configuration_counts(self) -> dict[str, int]:
        """Number of free sites in each configuration, ``{"S": …, "L": …, "R": …}``."""
        free = self.config[N_BOUNDARY_ROWS:].ravel()
        counts = np.bincount(free, minlength=3)
        return {name: int(counts[c]) for c, name in enumerate(CONFIG_NAMES[:3])}

    def mirrored(self) -> ContactNetwork:
        """The mirror image ``x -> -x``: L <-> R, LL <-> LR, column ``i -> -i - p (mod W)``."""
        H, W = self.height, self.width
        r = np.arange(H)[:, None]
        i = np.arange(W)[None, :]
        src = (-i - (r % 2)) % W              # mirrored (i, r) comes from (src, r)
        rows = np.broadcast_to(r, (H, W))
        swap_lr = np.array([CONFIG_S, CONFIG_R, CONFIG_L, CONFIG_BOUNDARY], dtype=np.uint8)
        config = swap_lr[self.config[rows, src]]
        forces = self.forces[rows, src][:, :, [0, 2, 1]]
        return ContactNetwork(self.lattice, config, self.overconstrained[rows, src].copy(),
                              forces.copy(), self.weights[rows, src].copy(), self.p_sym, self.ov)

    def describe(self) -> str:
        c = self.configuration_counts()
        return (f"ContactNetwork {self.width}x{self.height}: S={c['S']} L={c['L']} R={c['R']}, "
                f"{self.n_overconstrained} overconstrained, {self.bond_arrays().n_bonds} bonds")


#: Bytes per site of a ContactNetwork's arrays (config 1, overconstrained 1, forces 24,
#: weights 8): checked against the available memory before anything is allocated.
NETWORK_BYTES_PER_SITE = 34


def generate_network(width: int, height: int, *, ov: float = 0.0, p_sym: float = 0.5,
                     weight: float = 1.0, weight_disorder: float = 0.0,
                     seed=0, method: str = "numba") -> ContactNetwork:
    """Generate one contact network with the top-down rule of model §3.

    Parameters
    ----------
    width, height : int
        ``W >= 2`` sites per row, ``H >= 3`` rows in all (rows 0–1 fixed).
    ov : float
        Probability ``O_v`` in [0, 1] that a site is overconstrained.
    p_sym : float
        Probability in [0, 1] of the symmetric configuration S (paper: 1/2).
    weight : float
        Grain weight ``w > 0`` (units of force).
    weight_disorder : float
        Per-site random weights ``w (1 + a (2u - 1))``, ``u`` uniform, ``a`` in [0, 1).
    seed : int, SeedSequence or Generator
        Source of the three random-stream keys (:func:`network_keys`).
    method : {"numba", "numpy", "rational"}
        Compiled kernel (default), the NumPy reference, or exact rational arithmetic
        (forces rounded to float64 at the end). All give the same network.

    Returns
    -------
    ContactNetwork

    Examples
    --------
    >>> net = generate_network(6, 8, seed=1)
    >>> bool((net.forces >= 0).all()), net.is_isostatic
    (True, True)
    """
    lattice = Lattice(width, height)
    ov = check_probability("ov", ov)
    p_sym = check_probability("p_sym", p_sym)
    weight = check_real("weight", weight, minimum=0.0, strict_minimum=True)
    weight_disorder = check_real("weight_disorder", weight_disorder, minimum=0.0, maximum=1.0)
    if weight_disorder >= 1.0:
        raise ValueError(f"weight_disorder must be in [0, 1) so that weights stay > 0, "
                         f"got {weight_disorder}")
    check_choice("method", method, ("numba", "numpy", "rational"))
    W, H = lattice.width, lattice.height
    check_memory(NETWORK_BYTES_PER_SITE * float(W) * float(H), f"a {W} x {H} network")
    keys = network_keys(seed)
    if method == "numba":
        config = np.full((H, W), CONFIG_BOUNDARY, dtype=np.uint8)
        over = np.zeros((H, W), dtype=bool)
        forces = np.zeros((H, W, 3))
        weights = np.zeros((H, W))
        k = [np.uint64(x) for x in keys]
        _kernels.generate_full(W, H, k[0], k[1], k[2], p_sym, ov, weight, weight_disorder,
                               np.zeros((0, 0), dtype=np.uint8), config, over, forces, weights)
    elif method == "numpy":
        config, over, forces, weights = _reference.generate(W, H, keys, p_sym, ov, weight,
                                                            weight_disorder)
    else:
        if weight_disorder:
            raise ValueError("method='rational' supports uniform weights only (weight_disorder=0)")

        ex = generate_exact(W, H, keys, p_sym, ov, weight)
        config = np.array(ex.config, dtype=np.uint8)
        over = np.array(ex.overconstrained, dtype=bool)
        forces = np.array([[[float(f) for f in site] for site in row] for row in ex.forces])
        weights = np.zeros((H, W))
        weights[N_BOUNDARY_ROWS:] = weight
    over[:N_BOUNDARY_ROWS] = False
    return ContactNetwork(lattice, config, over, forces, weights, p_sym, ov, keys)


def network_from_config(config: np.ndarray, *, overconstrained: np.ndarray | None = None,
                        weights: np.ndarray | float = 1.0) -> ContactNetwork:
    """A network with prescribed configurations; stresses solved top-down (model §3 step 3).

    Parameters
    ----------
    config : ndarray, shape (H, W)
        0 = S, 1 = L, 2 = R on rows 2…H-1 (rows 0–1 are ignored).
    overconstrained : ndarray, shape (H, W), bool, optional
    weights : float or ndarray, shape (H, W)

    Raises
    ------
    ValueError
        If a configuration code is not 0, 1 or 2, or a resulting force is tensile.
    """
    config = np.array(config, dtype=np.int64)
    if config.ndim != 2:
        raise ValueError(f"config must be a 2-D (H, W) array, got shape {config.shape}")
    H, W = config.shape
    lattice = Lattice(W, H)
    free = config[N_BOUNDARY_ROWS:]
    if free.size and (free.min() < 0 or free.max() > 2):
        raise ValueError("config must hold 0 (S), 1 (L) or 2 (R) on rows 2..H-1")
    config = config.astype(np.uint8)
    config[:N_BOUNDARY_ROWS] = CONFIG_BOUNDARY
    w = np.zeros((H, W))
    w[N_BOUNDARY_ROWS:] = np.broadcast_to(np.asarray(weights, dtype=float), (H, W))[N_BOUNDARY_ROWS:]
    if np.any(w[N_BOUNDARY_ROWS:] <= 0):
        raise ValueError("weights must be > 0 on every free site")
    over = (np.zeros((H, W), dtype=bool) if overconstrained is None
            else np.array(overconstrained, dtype=bool))
    over[:N_BOUNDARY_ROWS] = False

    forces = np.zeros((H, W, 3))
    _kernels.generate_full(W, H, np.uint64(0), np.uint64(0), np.uint64(0), 0.0, 0.0, 1.0, 0.0,
                           config, config.copy(), over.copy(), forces, w)
    if np.any(forces < -1e-12 * max(1.0, float(np.abs(forces).max(initial=0.0)))):
        bad = np.argwhere(forces < 0)[0]
        raise ValueError(f"configuration gives a tensile force on bond {BOND_KINDS[bad[2]]} below "
                         f"site (i={bad[1]}, r={bad[0]}): not a granular (compression-only) network")
    return ContactNetwork(lattice, config, over, forces, w)


# --------------------------------------------------------------------------- ensembles


def incoming_forces(network: ContactNetwork) -> np.ndarray:
    """Total force on every site before its supports react, shape (H, W, 2).

    The weight ``(0, -w)`` plus the push ``f_b d_b`` of every bond reaching the
    site from an upper neighbour (model §3): the ``F`` from which the generation
    rule chooses the site's configuration (rows 0–1: what the boundary receives).
    """
    b = network.bond_arrays()
    F = np.zeros((network.lattice.n_sites, 2))
    F[:, 1] -= network.weights.reshape(-1)
    np.add.at(F, b.lower, b.force[:, None] * b.unit)
    return F.reshape(network.height, network.width, 2)


@dataclass(frozen=True)
class NetworkStatisticsTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): the generation rule's
    invariants on one generated ``width × height`` network (model §3).

    Per-sample fields (integer counts unless stated):

    * ``n_S``, ``n_L``, ``n_R`` — free sites by configuration;
    * ``n_bonds``, ``n_negative`` (``f < 0``), ``n_zero`` (``f == 0`` exactly);
    * ``n_zero_vertical_load`` — zero-force bonds that are the oblique support of
      an L or R site whose incoming force is exactly vertical (``F_x == 0``: then
      the D bond alone carries ``F``); ``n_zero_top`` — those of the top row,
      where ``F`` is the weight alone;
    * ``n_rule_violations`` — L sites with ``F_x > 0`` or R sites with ``F_x < 0``;
    * ``max_residual`` — largest ``|net force|`` over the total weight (float);
    * ``reaction_over_weight`` — boundary reaction over the total weight (float).
    """

    width: int
    height: int
    p_sym: float = 0.5
    name: str = field(default="network_statistics", init=False)

    per_sample = ("n_S", "n_L", "n_R", "n_bonds", "n_negative", "n_zero",
                  "n_zero_vertical_load", "n_zero_top", "n_rule_violations", "max_residual",
                  "reaction_over_weight")
    summed = ()

    def __post_init__(self):
        check_int("width", self.width, minimum=2)
        check_int("height", self.height, minimum=N_BOUNDARY_ROWS + 1)
        check_probability("p_sym", self.p_sym)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "p_sym": self.p_sym}

    def estimated_sample_seconds(self) -> float:
        """Generation and bond bookkeeping: about 5e-7 s per site (5.6 ms at 100 x 100)."""
        return 5e-7 * self.width * self.height + 3e-4

    def sample(self, seed) -> dict:
        net = generate_network(self.width, self.height, p_sym=self.p_sym, seed=seed)
        counts = net.configuration_counts()
        present = net.has_bond()
        f = net.forces
        F = incoming_forces(net)
        free = np.zeros(net.config.shape, dtype=bool)
        free[N_BOUNDARY_ROWS:] = True
        cfg = net.config
        is_l = free & (cfg == CONFIG_L)
        is_r = free & (cfg == CONFIG_R)
        zero = present & (f == 0.0)
        # the oblique support of an L (LL, kind 1) or R (LR, kind 2) site under a vertical load
        vertical = F[:, :, 0] == 0.0
        oblique = np.zeros_like(present)
        oblique[:, :, 1] = is_l & vertical
        oblique[:, :, 2] = is_r & vertical
        explained = zero & oblique
        top = np.zeros_like(present)
        top[-1] = True
        residual = float(np.abs(net.force_residual()).max() / net.total_weight())
        return {"n_S": counts["S"], "n_L": counts["L"], "n_R": counts["R"],
                "n_bonds": int(present.sum()), "n_negative": int((present & (f < 0)).sum()),
                "n_zero": int(zero.sum()), "n_zero_vertical_load": int(explained.sum()),
                "n_zero_top": int((explained & top).sum()),
                "n_rule_violations": int((is_l & (F[:, :, 0] > 0)).sum()
                                         + (is_r & (F[:, :, 0] < 0)).sum()),
                "max_residual": residual,
                "reaction_over_weight": net.boundary_reaction() / net.total_weight(),
                "solver": "exact"}


__all__ += ["incoming_forces", "NetworkStatisticsTask"]
