"""Infinitesimal perturbations of a contact network (model §4).

Two kinds, both linear:

* :class:`BoundaryShift` — the paper's perturbation: boundary site
  ``(i0, row)`` (``row`` 0 or 1) is displaced by ``(0, 1)``; every other
  boundary site stays put.
* :class:`BondStretch` — the rest length of one bond grows by ``eps``; in an
  isostatic network its length then changes by exactly ``eps``.

A bond is named by its **upper** free site ``(i, r)`` and its kind
(0 = D, 1 = LL, 2 = LR, see :mod:`isostat.lattice.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

from isostat._validate import check_int, check_real
from isostat.lattice.geometry import BOND_KINDS, N_BOUNDARY_ROWS

__all__ = ["BoundaryShift", "BondStretch", "Perturbation", "default_perturbation"]


@dataclass(frozen=True)
class BoundaryShift:
    """Boundary site ``(i0, row)`` moved by ``(0, amount)``.

    Parameters
    ----------
    i0 : int
        Column of the shifted boundary site, ``0 <= i0 < W``.
    row : int
        Boundary row, 0 or 1 (default 1, the paper's "lowest layer" touching the free rows).
    amount : float
        Size of the upward shift (default 1; the response is linear in it).
    """

    i0: int
    row: int = 1
    amount: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "i0", check_int("i0", self.i0, minimum=0))
        object.__setattr__(self, "row", check_int("row", self.row, minimum=0,
                                                  maximum=N_BOUNDARY_ROWS - 1))
        object.__setattr__(self, "amount", check_real("amount", self.amount))

    def validate(self, width: int, height: int) -> None:
        if self.i0 >= width:
            raise ValueError(f"perturbed boundary site i0 must be in [0, {width - 1}], got {self.i0}")


@dataclass(frozen=True)
class BondStretch:
    """Rest-length change ``eps`` of the bond of kind ``kind`` below free site ``(i, r)``."""

    i: int
    r: int
    kind: int
    eps: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "i", check_int("i", self.i, minimum=0))
        object.__setattr__(self, "r", check_int("r", self.r, minimum=N_BOUNDARY_ROWS))
        object.__setattr__(self, "kind", check_int("kind", self.kind, minimum=0, maximum=2))
        object.__setattr__(self, "eps", check_real("eps", self.eps))

    def validate(self, width: int, height: int) -> None:
        if self.i >= width:
            raise ValueError(f"bond column i must be in [0, {width - 1}], got {self.i}")
        if self.r >= height:
            raise ValueError(f"bond row r must be in [{N_BOUNDARY_ROWS}, {height - 1}], got {self.r}")

    @property
    def kind_name(self) -> str:
        return BOND_KINDS[self.kind]


Perturbation = BoundaryShift | BondStretch


def default_perturbation(width: int) -> BoundaryShift:
    """The paper's perturbation: boundary site ``(W // 2, 1)`` shifted up by 1."""
    return BoundaryShift(i0=width // 2, row=1)
