"""Geometry of the vertically oriented triangular lattice (model §1).

Rows ``r = 0 … H-1`` sit at height ``y = r/2``; row ``r`` has ``W`` sites at
``x = sqrt(3) (i + p/2)`` with parity ``p = r % 2``.  The lattice is periodic
in ``x`` with period ``W sqrt(3)``.  Rows 0 and 1 form the fixed rigid
boundary (the paper's "two first layers").

Site index convention: ``site = r * W + i`` (row-major, shape ``(H, W)``).

Every free site has three *lower* bonds, numbered by :data:`BOND_KINDS`:

====  =====  ======================  =====================
kind  name   lower neighbour         unit vector ``d``
====  =====  ======================  =====================
0     D      ``(i, r-2)``            ``(0, -1)``
1     LL     ``(i+p-1 mod W, r-1)``  ``(-sqrt(3)/2, -1/2)``
2     LR     ``(i+p mod W, r-1)``    ``(+sqrt(3)/2, -1/2)``
====  =====  ======================  =====================

``d`` points from the site to its lower neighbour; a compressive bond force
``f > 0`` pushes the lower grain along ``d``.

References
----------
C. F. Moukarzel (1998), §3.1 and Fig. "twodim"; model §1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isostat._validate import check_int

__all__ = [
    "SQRT3", "BOND_KINDS", "BOND_D", "BOND_LL", "BOND_LR", "BOND_UNIT_VECTORS",
    "N_BOUNDARY_ROWS", "CONFIG_S", "CONFIG_L", "CONFIG_R", "CONFIG_BOUNDARY", "CONFIG_NAMES",
    "Lattice", "lower_neighbours",
]

SQRT3 = float(np.sqrt(3.0))
BOND_D, BOND_LL, BOND_LR = 0, 1, 2
BOND_KINDS = ("D", "LL", "LR")
#: Unit vectors ``d`` (site -> lower neighbour), shape (3, 2), indexed by bond kind.
BOND_UNIT_VECTORS = np.array([[0.0, -1.0], [-SQRT3 / 2, -0.5], [SQRT3 / 2, -0.5]])
BOND_UNIT_VECTORS.setflags(write=False)
#: Rows 0 and 1 are the fixed rigid boundary.
N_BOUNDARY_ROWS = 2
#: Configuration code of a site (model §2): which two lower bonds support it
#: (S = {LL, LR}, L = {D, LL}, R = {D, LR}); the boundary rows carry CONFIG_BOUNDARY.
CONFIG_S, CONFIG_L, CONFIG_R, CONFIG_BOUNDARY = 0, 1, 2, 3
CONFIG_NAMES = ("S", "L", "R", "boundary")


def lower_neighbours(i: int, r: int, width: int) -> tuple[tuple[int, int], ...]:
    """``(i, r)`` of the D, LL and LR lower neighbours of site ``(i, r)`` (any row >= 2;
    no bounds check: pattern searches use it on unbounded lattices).

    >>> lower_neighbours(0, 3, 4)
    ((0, 1), (0, 2), (1, 2))
    """
    p = r % 2
    return (i % width, r - 2), ((i + p - 1) % width, r - 1), ((i + p) % width, r - 1)


@dataclass(frozen=True)
class Lattice:
    """A ``W × H`` vertically oriented triangular lattice, periodic in ``x``.

    Parameters
    ----------
    width : int
        Sites per row, ``W >= 2``.
    height : int
        Rows in all, boundary included, ``H >= 3`` (rows 0–1 fixed).

    Examples
    --------
    >>> lat = Lattice(4, 5)
    >>> lat.n_sites, lat.n_free_sites
    (20, 12)
    >>> lat.lower_neighbour(1, 3, BOND_LR)   # parity 1: (i + 1, r - 1)
    (2, 2)
    """

    width: int
    height: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", check_int("width", self.width, minimum=2))
        object.__setattr__(self, "height", check_int("height", self.height, minimum=3))

    @property
    def n_sites(self) -> int:
        return self.width * self.height

    @property
    def n_free_sites(self) -> int:
        return self.width * (self.height - N_BOUNDARY_ROWS)

    @property
    def period_x(self) -> float:
        """Lateral period ``W sqrt(3)`` (bond length 1)."""
        return self.width * SQRT3

    def site_index(self, i, r):
        """Row-major site index ``r * W + i`` (``i`` taken modulo ``W``)."""
        return np.asarray(r) * self.width + np.mod(i, self.width)

    def positions(self) -> np.ndarray:
        """Site positions, shape (H*W, 2), row-major; ``x`` in ``[0, W sqrt(3))``."""
        r, i = np.divmod(np.arange(self.n_sites), self.width)
        x = SQRT3 * (i + 0.5 * (r % 2))
        return np.column_stack([x, 0.5 * r])

    def lower_neighbour(self, i: int, r: int, kind: int) -> tuple[int, int]:
        """Column and row of the lower neighbour of free site ``(i, r)`` through ``kind``."""
        if not N_BOUNDARY_ROWS <= r < self.height:
            raise ValueError(f"row must be a free row in [{N_BOUNDARY_ROWS}, {self.height - 1}], got {r}")
        p = r % 2
        if kind == BOND_D:
            return i % self.width, r - 2
        if kind == BOND_LL:
            return (i + p - 1) % self.width, r - 1
        if kind == BOND_LR:
            return (i + p) % self.width, r - 1
        raise ValueError(f"bond kind must be 0 (D), 1 (LL) or 2 (LR), got {kind}")

    def lower_neighbour_indices(self) -> np.ndarray:
        """Lower-neighbour site index of every free site, shape (H-2, W, 3), by kind."""
        W = self.width
        r = np.arange(N_BOUNDARY_ROWS, self.height)[:, None]
        i = np.arange(W)[None, :]
        p = r % 2
        out = np.empty((self.height - N_BOUNDARY_ROWS, W, 3), dtype=np.int64)
        out[:, :, BOND_D] = (r - 2) * W + i
        out[:, :, BOND_LL] = (r - 1) * W + (i + p - 1) % W
        out[:, :, BOND_LR] = (r - 1) * W + (i + p) % W
        return out

    def cone_mask(self, i0: int, apex_row: int = 1) -> np.ndarray:
        """Influence cone of a perturbation at site ``(i0, apex_row)``, shape (H, W), bool.

        Site ``(i, apex_row + h)`` is inside when ``|x_i - x_0| <= sqrt(3) h / 2``
        (minimum image in ``x``; a 120° cone, model §5).  Sites outside it cannot
        move.  The apex itself is included; rows below it are not.
        """
        pos = self.positions().reshape(self.height, self.width, 2)
        x0 = SQRT3 * (i0 + 0.5 * (apex_row % 2))
        dx = pos[:, :, 0] - x0
        dx -= self.period_x * np.round(dx / self.period_x)
        h = np.arange(self.height)[:, None] - apex_row
        # A half-bond tolerance keeps sites exactly on the cone edge inside despite rounding.
        return (h >= 0) & (np.abs(dx) <= SQRT3 * h / 2 + 1e-9)
