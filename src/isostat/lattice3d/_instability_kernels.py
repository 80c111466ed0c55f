"""Compiled (numba) kernel of the 3D critical overload (model §9 with the 2D definition).

Nothing here is public API: :mod:`isostat.lattice3d.instability` wraps it, validates its
inputs and returns a record; the independent reference it is tested against is the
pile's equilibrium matrix solved with NumPy (``tests/lattice3d/test_instability.py``).

The kernel is a top-down stress pass of a unit extra weight on one site with every
configuration fixed (the pile's own): the incoming force of a site is the extra weight
(on the loaded site only) plus ``φ d`` of every bond from above, its three supports
solve it with the generation's own coefficient table (:mod:`isostat.lattice3d._kernels`),
in the exact variables ``(g_x, g_y, f_z) = (F_x / a, F_y / a, F_z)``: with a unit load
every value is a dyadic rational (additions, subtractions, halvings).  Incoming forces
live in a ring of three layers; when they outgrow ``2**rescale_log2`` the ring is divided
by that power of two (exact) and the exponent kept.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from isostat.lattice3d._kernels import _GF, _wrap


@njit(cache=True)
def critical_overload_pass(W, config, forces, r0, i0, j0, rescale_log2, row_log2, row_driven,
                           row_marginal, best_idx, best_val, phi_full):
    """Top-down response ``φ`` of a unit extra weight on ``(i0, j0, r0)``, and the minima.

    ``config`` (H, W, W) uint8 and ``forces`` (H, W, W, 5): the pile.  Writes, per layer
    ``r`` (<= r0): ``row_log2[r]`` = ``min log2(f / -φ)`` over bonds with ``f > 0``,
    ``φ < 0`` (``inf`` if none), ``row_driven[r]`` bonds with ``φ < 0``, ``row_marginal[r]``
    of those with ``f == 0``.  ``best_idx`` (4,) = (layer, j, i, kind) of the overall
    arg-min (-1 if none), ``best_val`` (4,) = (log2 ratio, f, φ stored, exponent).
    ``phi_full`` (H, W, W, 5) receives the true ``φ`` (times ``2**-exponent``: the stored
    value; the exponent is returned) when it has a first axis.  Returns the final
    exponent ``E`` (true ``φ`` = stored ``φ`` × ``2**E``).
    """
    full = phi_full.shape[0] > 0
    Fx = np.zeros((3, W, W))
    Fy = np.zeros((3, W, W))
    Fz = np.zeros((3, W, W))
    Fz[r0 % 3, j0, i0] = -1.0
    E = 0
    best = np.inf
    big = 2.0 ** rescale_log2
    small = 2.0 ** (-rescale_log2)
    for r in range(r0, 1, -1):
        slot = r % 3
        s1 = (r - 1) % 3
        s2 = (r + 1) % 3                 # layer r - 2 (the slot of r + 1, done)
        Fx[s2] = 0.0
        Fy[s2] = 0.0
        Fz[s2] = 0.0
        p = r & 1
        rmin = np.inf
        nd = 0
        nm = 0
        for j in range(W):
            for i in range(W):
                gx = Fx[slot, j, i]
                gy = Fy[slot, j, i]
                fz = Fz[slot, j, i]
                if gx == 0.0 and gy == 0.0 and fz == 0.0:
                    continue
                c = config[r, j, i]
                nfz = -fz
                t = c * 15
                for k in range(5):
                    o = (_GF[t + 3 * k] * nfz + _GF[t + 3 * k + 1] * gx) + _GF[t + 3 * k + 2] * gy
                    if full:
                        phi_full[r, j, i, k] = o
                    if o == 0.0:
                        continue
                    if o < 0.0:
                        nd += 1
                        f = forces[r, j, i, k]
                        if f == 0.0:
                            nm += 1
                        elif f > 0.0:
                            lv = math.log2(f / -o) - E
                            if lv < rmin:
                                rmin = lv
                            if lv < best:
                                best = lv
                                best_idx[0] = r
                                best_idx[1] = j
                                best_idx[2] = i
                                best_idx[3] = k
                                best_val[0] = lv
                                best_val[1] = f
                                best_val[2] = o
                                best_val[3] = E
                    if k == 0:
                        if r - 2 >= 2:
                            Fz[s2, j, i] -= o
                    elif r - 1 >= 2:
                        q = k - 1
                        ii = _wrap(i + p + (q & 1) - 1, W)
                        jj = _wrap(j + p + (q >> 1) - 1, W)
                        sx = 2 * (q & 1) - 1
                        sy = 2 * (q >> 1) - 1
                        Fx[s1, jj, ii] += 0.5 * sx * o
                        Fy[s1, jj, ii] += 0.5 * sy * o
                        Fz[s1, jj, ii] -= 0.5 * o
        row_log2[r] = rmin
        row_driven[r] = nd
        row_marginal[r] = nm
        m = 0.0
        for s in (s1, s2):
            for j in range(W):
                for i in range(W):
                    m = max(m, abs(Fx[s, j, i]), abs(Fy[s, j, i]), abs(Fz[s, j, i]))
        if m > big:
            for s in (s1, s2):
                Fx[s] *= small
                Fy[s] *= small
                Fz[s] *= small
            E += rescale_log2
    return E
