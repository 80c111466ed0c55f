"""Generic two-dimensional bar-joint frameworks.

A :class:`Framework` is the common currency between the lattice model
(:mod:`isostat.lattice.network`), disk packings (:mod:`isostat.packing`), the elastic
solvers (:mod:`isostat.elastic`) and the rigidity tools
(:mod:`isostat.rigidity.analysis`): joints with positions, bars as pairs of joint
indices, a set of joints pinned to a rigid boundary, and an optional lateral
period (the lattice and the packings are periodic in ``x``).

Bar vectors are always taken by the minimum-image convention in ``x`` when a
period is set, so a bar that crosses the periodic seam has its true short
length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Framework"]


@dataclass(frozen=True)
class Framework:
    """A 2D bar-joint framework.

    Parameters
    ----------
    positions : ndarray, shape (n, 2), float64
        Joint positions (units of the bond length).
    bonds : ndarray, shape (m, 2), int64
        Bars as pairs of joint indices ``(a, b)``, ``a != b``.
    fixed : ndarray, shape (n,), bool
        Joints pinned to the rigid boundary.  All fixed joints together are
        treated as **one** rigid body (model §7).
    period_x : float or None
        Lateral period; bar vectors use the minimum image in ``x``.
    stiffness : ndarray, shape (m,), float64
        Bar stiffnesses ``k_b`` (default 1).
    slides_x : bool
        The fixed joints hold the free ones only vertically (a frictionless floor):
        every bar touching a fixed joint must be vertical, and the uniform
        x-translation of the free joints is a **declared zero mode**, counted and
        projected out by :mod:`isostat.elastic.linalg` and :func:`isostat.elastic.system.solve_elastic`
        (disk packings on a floor).  Default False.
    period_y : float or None
        Vertical period (a doubly periodic box, e.g. isotropic packings,
        :mod:`isostat.packing.isotropic`); bar vectors use the minimum image in ``y``
        too.  Default None.

    Examples
    --------
    >>> import numpy as np
    >>> tri = Framework(np.array([[0., 0.], [1., 0.], [0.5, 0.8]]),
    ...                 np.array([[0, 1], [1, 2], [2, 0]]))
    >>> tri.n_joints, tri.n_bonds
    (3, 3)
    """

    positions: np.ndarray
    bonds: np.ndarray
    fixed: np.ndarray = field(default=None)  # type: ignore[assignment]
    period_x: float | None = None
    stiffness: np.ndarray = field(default=None)  # type: ignore[assignment]
    slides_x: bool = False
    period_y: float | None = None

    def __post_init__(self) -> None:
        pos = np.ascontiguousarray(self.positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must have shape (n, 2), got {pos.shape}")
        bonds = np.ascontiguousarray(self.bonds, dtype=np.int64).reshape(-1, 2)
        n = pos.shape[0]
        if bonds.size and (bonds.min() < 0 or bonds.max() >= n):
            raise ValueError(f"bonds must index joints in [0, {n - 1}]")
        if bonds.size and np.any(bonds[:, 0] == bonds[:, 1]):
            raise ValueError("bonds must join two distinct joints (found a loop a == b)")
        fixed = (np.zeros(n, dtype=bool) if self.fixed is None
                 else np.ascontiguousarray(self.fixed, dtype=bool))
        if fixed.shape != (n,):
            raise ValueError(f"fixed must have shape ({n},), got {fixed.shape}")
        k = (np.ones(len(bonds)) if self.stiffness is None
             else np.ascontiguousarray(self.stiffness, dtype=np.float64))
        if k.shape != (len(bonds),):
            raise ValueError(f"stiffness must have shape ({len(bonds)},), got {k.shape}")
        if np.any(k <= 0) or not np.all(np.isfinite(k)):
            raise ValueError("stiffness must be finite and > 0 on every bond")
        if self.period_x is not None and not self.period_x > 0:
            raise ValueError(f"period_x must be > 0, got {self.period_x}")
        if self.period_y is not None and not self.period_y > 0:
            raise ValueError(f"period_y must be > 0, got {self.period_y}")
        if self.slides_x:
            if not fixed.any():
                raise ValueError("slides_x needs fixed joints (the floor)")
            touch = fixed[bonds[:, 0]] | fixed[bonds[:, 1]]
            dx = pos[bonds[touch, 1], 0] - pos[bonds[touch, 0], 0]
            if np.any(dx != 0):
                raise ValueError("slides_x needs every bar touching a fixed joint to be "
                                 "vertical (equal x at both ends)")
        object.__setattr__(self, "slides_x", bool(self.slides_x))
        for name, value in (("positions", pos), ("bonds", bonds), ("fixed", fixed),
                            ("stiffness", k)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_joints(self) -> int:
        return self.positions.shape[0]

    @property
    def n_bonds(self) -> int:
        return self.bonds.shape[0]

    def bond_vectors(self) -> np.ndarray:
        """Vectors from ``bonds[:, 0]`` to ``bonds[:, 1]``, shape (m, 2), minimum image."""
        v = self.positions[self.bonds[:, 1]] - self.positions[self.bonds[:, 0]]
        if self.period_x is not None:
            v[:, 0] -= self.period_x * np.round(v[:, 0] / self.period_x)
        if self.period_y is not None:
            v[:, 1] -= self.period_y * np.round(v[:, 1] / self.period_y)
        return v

    @property
    def is_periodic(self) -> bool:
        """Periodic in ``x`` or ``y`` (no rigid rotation survives)."""
        return self.period_x is not None or self.period_y is not None

    def unit_vectors(self) -> np.ndarray:
        """Unit bar directions from ``bonds[:, 0]`` to ``bonds[:, 1]``, shape (m, 2)."""
        v = self.bond_vectors()
        length = np.hypot(v[:, 0], v[:, 1])
        if np.any(length == 0):
            raise ValueError("a bond joins two joints at the same position")
        return v / length[:, None]
