"""Generic bar-joint frameworks in two or three dimensions.

A :class:`Framework` is the common currency between the lattice model
(:mod:`isostat.lattice.network`), disk packings (:mod:`isostat.packing`), the elastic
solvers (:mod:`isostat.elastic`) and the rigidity tools
(:mod:`isostat.rigidity.analysis`): joints with positions, bars as pairs of joint
indices, a set of joints pinned to a rigid boundary, and optional periods
(the lattice and the packings are periodic in ``x``).

Positions have shape ``(n, d)``, ``d = 2`` (the paper's model, the packings) or
``d = 3`` (the body-centred pile of model §9).  ``period_x`` and ``period_y`` act on
coordinates 0 and 1: in 2D ``x`` is lateral and ``y`` vertical (gravity along
``-y``); in 3D both are lateral and the vertical coordinate ``z`` (index 2) has no
period.

Bar vectors are always taken by the minimum-image convention along every
periodic coordinate, so a bar that crosses the periodic seam has its true short
length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Framework"]


@dataclass(frozen=True)
class Framework:
    """A bar-joint framework in two or three dimensions.

    Parameters
    ----------
    positions : ndarray, shape (n, d), float64, d = 2 or 3
        Joint positions (units of the bond length); ``d`` is the framework's
        :attr:`dim`.
    bonds : ndarray, shape (m, 2), int64
        Bars as pairs of joint indices ``(a, b)``, ``a != b``.
    fixed : ndarray, shape (n,), bool
        Joints pinned to the rigid boundary.  All fixed joints together are
        treated as **one** rigid body (model §7).
    period_x : float or None
        Lateral period of coordinate 0; bar vectors use the minimum image in ``x``.
    stiffness : ndarray, shape (m,), float64
        Bar stiffnesses ``k_b`` (default 1).
    slides_x : bool
        The fixed joints hold the free ones only vertically (a frictionless floor):
        every bar touching a fixed joint must be vertical, and the uniform
        x-translation of the free joints is a **declared zero mode**, counted and
        projected out by :mod:`isostat.elastic.linalg` and :func:`isostat.elastic.system.solve_elastic`
        (disk packings on a floor).  Default False.  Two-dimensional only (a 3D
        framework with ``slides_x`` is refused).
    period_y : float or None
        Period of coordinate 1: in 2D the vertical period (a doubly periodic box, e.g.
        isotropic packings, :mod:`isostat.packing.isotropic`), in 3D the second lateral
        period (the pile of model §9); bar vectors use the minimum image in ``y`` too.
        Default None.

    Examples
    --------
    >>> import numpy as np
    >>> tri = Framework(np.array([[0., 0.], [1., 0.], [0.5, 0.8]]),
    ...                 np.array([[0, 1], [1, 2], [2, 0]]))
    >>> tri.n_joints, tri.n_bonds, tri.dim
    (3, 3, 2)
    >>> tet = Framework(np.array([[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]]),
    ...                 np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]))
    >>> tet.dim
    3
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
        if pos.ndim != 2 or pos.shape[1] not in (2, 3):
            raise ValueError("positions must have shape (n, 2) or (n, 3) (dimension d = 2 or 3), "
                             f"got {pos.shape}")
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
            if pos.shape[1] != 2:
                raise ValueError("slides_x (a frictionless floor under 2D disks) is defined "
                                 f"for two-dimensional frameworks only, got positions of "
                                 f"shape {pos.shape}")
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

    @property
    def dim(self) -> int:
        """Spatial dimension ``d`` (2 or 3): the number of coordinates of a joint."""
        return self.positions.shape[1]

    @property
    def n_periods(self) -> int:
        """Number of periodic coordinates (0, 1 or 2)."""
        return int(self.period_x is not None) + int(self.period_y is not None)

    def bond_vectors(self) -> np.ndarray:
        """Vectors from ``bonds[:, 0]`` to ``bonds[:, 1]``, shape (m, d), minimum image."""
        v = self.positions[self.bonds[:, 1]] - self.positions[self.bonds[:, 0]]
        if self.period_x is not None:
            v[:, 0] -= self.period_x * np.round(v[:, 0] / self.period_x)
        if self.period_y is not None:
            v[:, 1] -= self.period_y * np.round(v[:, 1] / self.period_y)
        return v

    @property
    def is_periodic(self) -> bool:
        """Periodic in ``x`` or ``y`` (in 2D no rigid rotation survives; in 3D only the
        rotation about the one periodic axis, none with both)."""
        return self.period_x is not None or self.period_y is not None

    def unit_vectors(self) -> np.ndarray:
        """Unit bar directions from ``bonds[:, 0]`` to ``bonds[:, 1]``, shape (m, d)."""
        v = self.bond_vectors()
        if v.shape[1] == 2:
            length = np.hypot(v[:, 0], v[:, 1])
        else:
            length = np.sqrt(np.einsum("ij,ij->i", v, v))
        if np.any(length == 0):
            raise ValueError("a bond joins two joints at the same position")
        return v / length[:, None]
