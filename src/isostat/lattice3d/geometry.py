"""Geometry of the body-centred stack of square layers (model §9).

Layers ``r = 0 … H-1`` sit at height ``z = r/2``; layer ``r`` is a ``W × W`` square
lattice of spacing ``a = sqrt(3/2)``, site ``(i, j, r)`` at ``x = a (i + p/2)``,
``y = a (j + p/2)`` with parity ``p = r % 2``, periodic in ``x`` and ``y`` with
period ``W a``.  Layers 0 and 1 form the fixed rigid boundary.

Site index convention: ``site = (r W + j) W + i`` (row-major, shape ``(H, W, W)``
indexed ``[r, j, i]``).

Every free site has five unit *lower* bonds, numbered by kind:

====  ============  ========================================  ===========================
kind  name          lower neighbour                           unit vector ``d``
====  ============  ========================================  ===========================
0     D             ``(i, j, r-2)``                           ``(0, 0, -1)``
1     Q(-,-)        ``(i+p-1, j+p-1, r-1)``                   ``(-a/2, -a/2, -1/2)``
2     Q(+,-)        ``(i+p,   j+p-1, r-1)``                   ``(+a/2, -a/2, -1/2)``
3     Q(-,+)        ``(i+p-1, j+p,   r-1)``                   ``(-a/2, +a/2, -1/2)``
4     Q(+,+)        ``(i+p,   j+p,   r-1)``                   ``(+a/2, +a/2, -1/2)``
====  ============  ========================================  ===========================

(indices modulo ``W``).  The oblique bond ``Q(sx, sy)`` has kind ``1 + q`` with
``q = [sx > 0] + 2 [sy > 0]``; ``sx = 2 (q & 1) - 1``, ``sy = 2 (q >> 1) - 1``.

Configurations (three non-coplanar supports, model §9), one code per free site:

====  ==========  ==========================================
code  name        supports
====  ==========  ==========================================
0-3   ``O<q>``    oblique: the three ``Q`` other than ``q``
4     ``V+x``     ``D, Q(+,-), Q(+,+)`` (wedge around ``+x``)
5     ``V-x``     ``D, Q(-,-), Q(-,+)``
6     ``V+y``     ``D, Q(-,+), Q(+,+)``
7     ``V-y``     ``D, Q(-,-), Q(+,-)``
8     boundary    layers 0–1
====  ==========  ==========================================

Exact variables: forces as ``(g_x, g_y, f_z) = (F_x / a, F_y / a, F_z)`` and
displacements as ``(X, Y, Z) = (a u_x, a u_y, u_z)``; then ``d_Q = (sx, sy, -1)/2``
and ``d_Q · u = (sx X + sy Y - Z)/2``: every step adds, subtracts and halves, so
with unit weights all values are dyadic rationals (exact in float64 until they
outgrow 53 bits).

References
----------
Model §9 (the three-dimensional analogue of §§1–5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isostat._validate import check_int

__all__ = ["Lattice3D", "SPACING", "BOND_KINDS", "BOND_UNIT_VECTORS", "SUPPORTS",
           "CONFIG_NAMES", "CONFIG_BOUNDARY", "N_BOUNDARY_LAYERS", "N_CONFIGS"]

#: Lateral spacing ``a = sqrt(3/2)`` of each square layer: all five lower bonds have length 1.
SPACING = float(np.sqrt(1.5))
BOND_KINDS = ("D", "Q(-,-)", "Q(+,-)", "Q(-,+)", "Q(+,+)")
#: Unit vectors ``d`` (site -> lower neighbour), shape (5, 3), by bond kind.
BOND_UNIT_VECTORS = np.array([[0.0, 0.0, -1.0]]
                             + [[(2 * (q & 1) - 1) * SPACING / 2, (2 * (q >> 1) - 1) * SPACING / 2,
                                 -0.5] for q in range(4)])
BOND_UNIT_VECTORS.setflags(write=False)
#: Layers 0 and 1 are the fixed rigid boundary.
N_BOUNDARY_LAYERS = 2
N_CONFIGS = 8
CONFIG_BOUNDARY = 8
CONFIG_NAMES = ("O0", "O1", "O2", "O3", "V+x", "V-x", "V+y", "V-y", "boundary")
#: Support bonds (by kind) of each configuration code 0-7, shape (8, 5), bool.
SUPPORTS = np.zeros((N_CONFIGS, 5), dtype=bool)
for _q in range(4):
    SUPPORTS[_q, 1:] = True
    SUPPORTS[_q, 1 + _q] = False
SUPPORTS[4, [0, 2, 4]] = True
SUPPORTS[5, [0, 1, 3]] = True
SUPPORTS[6, [0, 3, 4]] = True
SUPPORTS[7, [0, 1, 2]] = True
SUPPORTS.setflags(write=False)
del _q


@dataclass(frozen=True)
class Lattice3D:
    """A ``W × W × H`` body-centred stack of square layers, periodic in ``x`` and ``y``.

    Parameters
    ----------
    width : int
        Sites per layer edge, ``W >= 2``.
    height : int
        Layers in all, boundary included, ``H >= 3`` (layers 0–1 fixed).

    Examples
    --------
    >>> lat = Lattice3D(4, 5)
    >>> lat.n_sites, lat.n_free_sites
    (80, 48)
    """

    width: int
    height: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", check_int("width", self.width, minimum=2))
        object.__setattr__(self, "height", check_int("height", self.height, minimum=3))

    @property
    def n_sites(self) -> int:
        return self.width * self.width * self.height

    @property
    def n_free_sites(self) -> int:
        return self.width * self.width * (self.height - N_BOUNDARY_LAYERS)

    @property
    def period(self) -> float:
        """Lateral period ``W a`` in ``x`` and in ``y``."""
        return self.width * SPACING

    def positions(self) -> np.ndarray:
        """Site positions, shape (H*W*W, 3), in site-index order."""
        W = self.width
        s = np.arange(self.n_sites)
        r, rest = np.divmod(s, W * W)
        j, i = np.divmod(rest, W)
        p = 0.5 * (r % 2)
        return np.column_stack([SPACING * (i + p), SPACING * (j + p), 0.5 * r])

    def lower_neighbour_indices(self) -> np.ndarray:
        """Lower-neighbour site index of every free site by kind, shape (H-2, W, W, 5)."""
        W = self.width
        r = np.arange(N_BOUNDARY_LAYERS, self.height)[:, None, None]
        j = np.arange(W)[None, :, None]
        i = np.arange(W)[None, None, :]
        p = r % 2
        out = np.empty((self.height - N_BOUNDARY_LAYERS, W, W, 5), dtype=np.int64)
        out[..., 0] = ((r - 2) * W + j) * W + i
        for q in range(4):
            di = p + (q & 1) - 1
            dj = p + (q >> 1) - 1
            out[..., 1 + q] = ((r - 1) * W + (j + dj) % W) * W + (i + di) % W
        return out

    def cone_mask(self, i0: int, j0: int, apex_layer: int = 1) -> np.ndarray:
        """Influence cone of a perturbation at ``(i0, j0, apex_layer)``, shape (H, W, W), bool.

        Site ``(i, j, apex_layer + h)`` is inside when ``|x - x0| <= a h / 2`` and
        ``|y - y0| <= a h / 2`` (minimum images): the square pyramid spanned by the
        four ``Q`` directions, which each step up a layer widens by ``a/2`` per side.
        Sites outside it cannot move.  Evaluated in integers (``2 x / a``), exactly.
        """
        return cone_axis_mask(self.width, self.height, i0, apex_layer)[:, None, :] & \
            cone_axis_mask(self.width, self.height, j0, apex_layer)[:, :, None]


def cone_axis_mask(width: int, height: int, i0: int, apex_layer: int = 1) -> np.ndarray:
    """The cone's condition along one axis, shape (H, W), bool: ``|2 (x - x0) / a| <= h``."""
    W = width
    r = np.arange(height)[:, None]
    i = np.arange(W)[None, :]
    d = (2 * i + r % 2 - 2 * i0 - apex_layer % 2) % (2 * W)
    d = np.where(d > W, d - 2 * W, d)
    h = r - apex_layer
    return (h >= 0) & (np.abs(d) <= h)
