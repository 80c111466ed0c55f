"""A contact network's bonds as ``(upper, lower)`` pairs in one compiled pass (issue 27, part 1).

:meth:`isostat.lattice.network.ContactNetwork.framework` needs the bonds only as the
``(m, 2)`` pairs of :class:`isostat.elastic.framework.Framework`; building them through
:meth:`~isostat.lattice.network.ContactNetwork.bond_arrays` made six bond-sized and three
site-sized temporaries (the presence mask, every site's three lower neighbours, ``np.nonzero``'s
two index arrays, their gathers, the unit vectors and forces nobody reads there): 0.6 s and
~0.2 GiB of temporaries at 1000² (figures in :mod:`isostat.lattice.solve`).  Here the
pairs come straight from the configurations and the overconstraint mask: the same bonds in
the same order (by upper site, then kind D, LL, LR), tested against ``bond_arrays``.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["bond_pairs"]


@numba.njit(cache=True, nogil=True)
def _bond_pairs_kernel(config, over, width, first_row):  # pragma: no cover - compiled
    """``(m, 2)`` int64 pairs: present bonds of the rows from ``first_row`` on, by site then
    kind; kind ``k`` is present when the configuration supports it (S = {LL, LR},
    L = {D, LL}, R = {D, LR}) or the site is overconstrained."""
    H = config.shape[0]
    m = 0
    for r in range(first_row, H):
        for i in range(width):
            m += 3 if over[r, i] else 2
    out = np.empty((m, 2), dtype=np.int64)
    q = 0
    for r in range(first_row, H):
        p = r % 2
        for i in range(width):
            c = min(config[r, i], 2)              # as has_bond's np.minimum(free, 2)
            o = over[r, i]
            site = r * width + i
            if o or c != 0:                        # D: L, R (and overconstrained)
                out[q, 0] = site
                out[q, 1] = (r - 2) * width + i
                q += 1
            if o or c != 2:                        # LL: S, L
                out[q, 0] = site
                out[q, 1] = (r - 1) * width + (i + p - 1) % width
                q += 1
            if o or c != 1:                        # LR: S, R
                out[q, 0] = site
                out[q, 1] = (r - 1) * width + (i + p) % width
                q += 1
    return out


def bond_pairs(config: np.ndarray, overconstrained: np.ndarray, first_row: int) -> np.ndarray:
    """The network's bonds as ``(m, 2)`` int64 ``(upper, lower)`` site pairs (see the module).

    ``config`` (H, W) uint8 holds 0 (S), 1 (L), 2 (R) on rows ``first_row`` on;
    ``overconstrained`` (H, W) bool.
    """
    H, W = config.shape
    return _bond_pairs_kernel(np.ascontiguousarray(config), np.ascontiguousarray(overconstrained),
                              W, first_row)
