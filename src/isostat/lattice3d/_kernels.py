"""Compiled (numba) kernels of the three-dimensional exact isostatic engine (model §9).

Nothing here is public API: :mod:`isostat.lattice3d.network` and
:mod:`isostat.lattice3d.exact` wrap these kernels, validate their inputs and return
records.  The slow references they are tested against, bit for bit, are
:mod:`isostat.lattice3d._reference` (plain NumPy, layer by layer) and
:mod:`isostat.lattice3d.rational` (Python fractions).

Conventions (see :mod:`isostat.lattice3d.geometry`)
--------------------------------------------------
* Forces in ``(g_x, g_y, f_z) = (F_x / a, F_y / a, F_z)``, displacements in
  ``(X, Y, Z) = (a u_x, a u_y, u_z)``: only additions, subtractions and halvings.
* Random numbers are the 2D engine's counter-based SplitMix64
  (:func:`isostat.lattice._kernels.splitmix64`, reused, not copied): the draw of site
  ``s = (r W + j) W + i`` is ``splitmix64(key, s)``; ``uniform53`` of it decides
  oblique (``< p_sym``), bit 0 the diagonal plane, bit 1 an oblique tie, bits 1–2 a
  wedge tie.  The overconstraint stream ``key_ov`` decides ``uniform53 < O_v`` and, by
  its bit 0, which of the two unused lower bonds is added.
* Layers live in rings of three slots, layer ``r`` in slot ``r % 3``; the kernels work on
  a range of layers per call and keep their state in those rings, so a caller can draw
  progress between calls and the result does not depend on how the range is cut.
* Configurations are packed two per byte (4 bits per site, site ``s = j W + i`` of a
  layer in byte ``s >> 1``, the high nibble for odd ``s``).

Every arithmetic expression is written once here and once, in the same order, in the
NumPy reference: that is what makes the comparison bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from isostat.lattice._kernels import splitmix64, uniform53

_ONE = np.uint64(1)
_THREE = np.uint64(3)


@njit(cache=True, inline="always")
def _wrap(k, W):
    if k < 0:
        return k + W
    if k >= W:
        return k - W
    return k


def _tables():
    """Coefficient tables of the kernels' branch-free solves, by configuration code.

    ``G[c, k]``: the force on bond kind ``k`` as ``G[c,k,0] (-f_z) + G[c,k,1] g_x +
    G[c,k,2] g_y``; ``P[c, v]``: the displacement ``v`` (X, Y, Z) as a combination of the
    four ``C_q = sx X + sy Y - Z`` of the ``Q`` neighbours and the ``D`` neighbour's ``Z``.
    Entries are 0, ±1/2 or ±1, and every entry has at most three non-zero terms summed in
    the closed forms' order, so (adding exact zeros, scaling by exact powers of two) the
    results equal the reference's closed forms bit for bit.
    """
    G = np.zeros((8, 5, 3))
    P = np.zeros((8, 3, 5))
    for m in range(4):
        tx, ty = 2 * (m & 1) - 1, 2 * (m >> 1) - 1
        a, b, o = m ^ 2, m ^ 1, m ^ 3       # Q(tx,-ty), Q(-tx,ty), Q(-tx,-ty)
        G[m, 1 + a] = (1, tx, 0)
        G[m, 1 + b] = (1, 0, ty)
        G[m, 1 + o] = (0, -tx, -ty)
        P[m, 2, a] = P[m, 2, b] = -0.5
        P[m, 0, a], P[m, 0, o] = 0.5 * tx, -0.5 * tx
        P[m, 1, b], P[m, 1, o] = 0.5 * ty, -0.5 * ty
    # vertical wedges: (code, sign, along x, the Q of sign (sg, +) / (+, sg), and (sg, -) / (-, sg))
    for c, sg, along_x, q1, q2 in ((4, 1, True, 3, 1), (5, -1, True, 2, 0),
                                   (6, 1, False, 3, 2), (7, -1, False, 1, 0)):
        P[c, 2, 4] = 1.0
        u, v = (0, 1) if along_x else (1, 0)   # u: the wedge's axis, v: across it
        G[c, 0] = (1, -sg, 0) if along_x else (1, 0, -sg)
        G[c, 1 + q1] = (0, sg, 1) if along_x else (0, 1, sg)
        G[c, 1 + q2] = (0, sg, -1) if along_x else (0, -1, sg)
        P[c, v, q1], P[c, v, q2] = 0.5, -0.5
        P[c, u, q1] = P[c, u, q2] = 0.5 * sg
        P[c, u, 4] = sg
    return G, P


_G, _P = _tables()
_GF = _G.ravel().copy()
_PF = _P.ravel().copy()


@njit(cache=True)
def generate_layers(W, r_top, r_bottom, key_c, key_ov, p_sym, ov, weight, fD, fQ,
                    packed, pack_row0, config_full, extra_full, forces_full, stats, reaction):
    """Top-down generation of layers ``r_top`` down to ``r_bottom`` (inclusive), model §9.

    ``fD`` (3, W, W) and ``fQ`` (3, 4, W, W) are the force rings (zero above the top).
    ``packed`` (rows, ceil(W²/2)) receives the configurations of layer ``r`` in row
    ``r - pack_row0`` when it has rows; ``config_full`` (H, W, W) uint8, ``extra_full``
    (H, W, W) int8 and ``forces_full`` (H, W, W, 5) receive the full record when they
    have a first axis.  ``stats`` (int64, 10): counts by configuration 0–7, support bonds
    with zero force, support bonds.  ``reaction`` (1,): vertical force into layers 0–1.
    """
    full = config_full.shape[0] > 0
    pack = packed.shape[0] > 0
    for r in range(r_top, r_bottom - 1, -1):
        slot = r % 3
        up1 = (r + 1) % 3
        up2 = (r + 2) % 3
        pu = (r + 1) & 1            # parity of the layer above
        base = r * W * W
        for j in range(W):
            ja = _wrap(j - pu + 1, W)      # upper site whose Q(., -) lands here
            jb = _wrap(j - pu, W)          # upper site whose Q(., +) lands here
            # one-dimensional row views: the inner loop then indexes with one integer
            # (four-index accesses cost more integer work than the rule itself)
            q0 = fQ[up1, 0, ja]
            q1 = fQ[up1, 1, ja]
            q2 = fQ[up1, 2, jb]
            q3 = fQ[up1, 3, jb]
            dd = fD[up2, j]
            oD = fD[slot, j]
            oQ0 = fQ[slot, 0, j]
            oQ1 = fQ[slot, 1, j]
            oQ2 = fQ[slot, 2, j]
            oQ3 = fQ[slot, 3, j]
            for i in range(W):
                ia = _wrap(i - pu + 1, W)  # upper site whose Q(-, .) lands here
                ib = _wrap(i - pu, W)      # upper site whose Q(+, .) lands here
                f0 = q0[ia]
                f1 = q1[ib]
                f2 = q2[ia]
                f3 = q3[ib]
                gx = 0.5 * ((f1 + f3) - (f0 + f2))
                gy = 0.5 * ((f2 + f3) - (f0 + f1))
                fz = (-weight - dd[i]) - 0.5 * ((f0 + f1) + (f2 + f3))
                s = np.uint64(base + j * W + i)
                h = splitmix64(key_c, s)
                # the rule, branch free (the choice is random: a branch on it is mispredicted
                # half of the time); the same decisions as the closed forms of the reference
                bit1 = np.int64((h >> _ONE) & _ONE)
                d0 = gx - gy
                d1 = gx + gy
                c0 = 1 + (np.int64(d0 > 0.0) | (np.int64(d0 == 0.0) & bit1))
                c1 = 3 * (1 - (np.int64(d1 > 0.0) | (np.int64(d1 == 0.0) & bit1)))
                plane = np.int64(h & _ONE)
                c_obl = c0 + (c1 - c0) * plane
                ax = abs(gx)
                ay = abs(gy)
                cx = 5 - np.int64(gx > 0.0)
                cy = 7 - np.int64(gy > 0.0)
                use_y = np.int64(ay > ax) | (np.int64(ay == ax) & bit1)
                c_v = cx + (cy - cx) * use_y
                if ax == 0.0 and ay == 0.0:
                    c_v = 4 + np.int64((h >> _ONE) & _THREE)
                obl = np.int64(uniform53(h) < p_sym)
                c = c_v + (c_obl - c_v) * obl      # integer blends: no branch to mispredict
                nfz = -fz
                t = c * 15                  # _GF[c * 15 + 3 k + term] = _G[c, k, term]
                o0 = (_GF[t] * nfz + _GF[t + 1] * gx) + _GF[t + 2] * gy
                o1 = (_GF[t + 3] * nfz + _GF[t + 4] * gx) + _GF[t + 5] * gy
                o2 = (_GF[t + 6] * nfz + _GF[t + 7] * gx) + _GF[t + 8] * gy
                o3 = (_GF[t + 9] * nfz + _GF[t + 10] * gx) + _GF[t + 11] * gy
                o4 = (_GF[t + 12] * nfz + _GF[t + 13] * gx) + _GF[t + 14] * gy
                oD[i] = o0
                oQ0[i] = o1
                oQ1[i] = o2
                oQ2[i] = o3
                oQ3[i] = o4
                stats[c] += 1
                stats[9] += 3
                # the two unused bonds hold exact zeros: the rest are the supports' zeros
                stats[8] += (int(o0 == 0.0) + int(o1 == 0.0) + int(o2 == 0.0) + int(o3 == 0.0)
                             + int(o4 == 0.0) - 2)
                if r == 2:
                    reaction[0] += o0 + 0.5 * ((o1 + o2) + (o3 + o4))
                elif r == 3:
                    reaction[0] += o0
                if pack:
                    sl = j * W + i
                    row = r - pack_row0
                    if sl & 1:
                        packed[row, sl >> 1] |= np.uint8(c << 4)
                    else:
                        packed[row, sl >> 1] = np.uint8(c)
                if full:
                    config_full[r, j, i] = c
                    forces_full[r, j, i, 0] = o0
                    forces_full[r, j, i, 1] = o1
                    forces_full[r, j, i, 2] = o2
                    forces_full[r, j, i, 3] = o3
                    forces_full[r, j, i, 4] = o4
                    if ov > 0.0:
                        hv = splitmix64(key_ov, s)
                        if uniform53(hv) < ov:
                            pick = int(hv & _ONE)
                            if c < 4:
                                extra_full[r, j, i] = 0 if pick == 0 else 1 + c
                            elif c < 6:
                                b0 = 0 if c == 4 else 1     # unused: Q with sx = -sg
                                extra_full[r, j, i] = 1 + b0 + 2 * pick
                            else:
                                b1 = 0 if c == 6 else 2     # unused: Q with sy = -sg
                                extra_full[r, j, i] = 1 + b1 + pick
    return 0


@njit(cache=True, inline="always")
def _log2_abs(v, e):
    return math.log2(abs(v)) + e


@njit(cache=True)
def propagate_layers(W, r_lo, r_hi, packed, pack_row0, X, Y, Z, exps, i0, j0, rescale_log2,
                     hist_rows, hist_state, hist_log10_min, bins_per_decade,
                     sum_z2, sum_xy2, max_z, layer_exp, n_cone, n_zero, n_pos,
                     hist_zero, hist_pos, hist_neg, store):
    """Bottom-up propagation of layers ``r_lo`` … ``r_hi`` (model §9, ``O_v = 0``).

    Rings ``X, Y, Z`` (3, W, W) hold the scaled displacements of the layers below
    (true value = stored · 2**exps[slot]); a layer is computed at the exponent of the
    layer below it (the D neighbour's ``Z`` two layers down is brought to it by an
    exact power of two: exponents never decrease upwards) and rescaled by a power of
    two once its largest entry exceeds ``2**rescale_log2``.  Per layer: log2 of
    ``Σ Z²`` and ``Σ (X² + Y²)`` (summed in site order), log2 ``max |Z|``, the layer's
    exponent, and inside the cone of the apex ``(i0, j0, 1)`` the numbers of sites, of
    ``Z == 0`` and of ``Z > 0``; at ``hist_rows`` (sorted) log-binned counts of ``Z``.
    ``store`` (H, W, W, 3), when it has a first axis, receives the scaled layers.
    """
    nb = hist_pos.shape[1]
    inv_bin = float(bins_per_decade)
    log10_2 = math.log10(2.0)
    threshold = 2.0 ** rescale_log2
    mx = np.zeros(W, dtype=np.bool_)
    my = np.zeros(W, dtype=np.bool_)
    il = np.zeros(W, dtype=np.int64)
    jl = np.zeros(W, dtype=np.int64)
    keep = store.shape[0] > 0
    for r in range(r_lo, r_hi + 1):
        p = r & 1
        slot = r % 3
        lo1 = (r - 1) % 3
        lo2 = (r - 2) % 3
        e1 = exps[lo1]
        factor = 2.0 ** (exps[lo2] - e1)
        row = r - pack_row0
        # Only the influence cone moves (its sites' supports lie in the cones below), and
        # the cone grows upwards, so the ring slot's other entries are zeros already; the
        # cone is visited in site order, so its sums equal whole-layer sums bit for bit
        # (the skipped terms are exact zeros).
        h = r - 1
        ni = 0
        nj = 0
        for i in range(W):
            d = (2 * i + p - 2 * i0 - 1) % (2 * W)
            if d > W:
                d -= 2 * W
            mx[i] = abs(d) <= h
            if mx[i]:
                il[ni] = i
                ni += 1
            d = (2 * i + p - 2 * j0 - 1) % (2 * W)
            if d > W:
                d -= 2 * W
            my[i] = abs(d) <= h
            if my[i]:
                jl[nj] = i
                nj += 1
        top = 0.0
        for jj in range(nj):
            j = jl[jj]
            jm = _wrap(j + p - 1, W)
            jp = _wrap(j + p, W)
            xm = X[lo1, jm]
            ym = Y[lo1, jm]
            zm = Z[lo1, jm]
            xp = X[lo1, jp]
            yp = Y[lo1, jp]
            zp = Z[lo1, jp]
            z2 = Z[lo2, j]
            xo = X[slot, j]
            yo = Y[slot, j]
            zo = Z[slot, j]
            prow = packed[row]
            for ii in range(ni):
                i = il[ii]
                im = _wrap(i + p - 1, W)
                ip = _wrap(i + p, W)
                sl = j * W + i
                c = (prow[sl >> 1] >> (4 * (sl & 1))) & 15
                q0 = (-xm[im] - ym[im]) - zm[im]
                q1 = (xm[ip] - ym[ip]) - zm[ip]
                q2 = (-xp[im] + yp[im]) - zp[im]
                q3 = (xp[ip] + yp[ip]) - zp[ip]
                zd = z2[i] * factor
                t = c * 15                  # _PF[c * 15 + 5 v + term] = _P[c, v, term]
                x = (((_PF[t] * q0 + _PF[t + 1] * q1) + _PF[t + 2] * q2)
                     + _PF[t + 3] * q3) + _PF[t + 4] * zd
                y = (((_PF[t + 5] * q0 + _PF[t + 6] * q1) + _PF[t + 7] * q2)
                     + _PF[t + 8] * q3) + _PF[t + 9] * zd
                z = (((_PF[t + 10] * q0 + _PF[t + 11] * q1) + _PF[t + 12] * q2)
                     + _PF[t + 13] * q3) + _PF[t + 14] * zd
                xo[i] = x
                yo[i] = y
                zo[i] = z
                m = max(abs(x), max(abs(y), abs(z)))
                if m > top:
                    top = m
        e = e1
        if top > threshold:
            k = math.frexp(top)[1]
            scale = 2.0 ** (-k)
            for jj in range(nj):
                j = jl[jj]
                for ii in range(ni):
                    i = il[ii]
                    X[slot, j, i] *= scale
                    Y[slot, j, i] *= scale
                    Z[slot, j, i] *= scale
            e = e1 + k
        exps[slot] = e
        layer_exp[r] = e
        sz = 0.0
        sxy = 0.0
        zmax = 0.0
        nz = 0
        npos = 0
        for jj in range(nj):
            j = jl[jj]
            xo = X[slot, j]
            yo = Y[slot, j]
            zo = Z[slot, j]
            for ii in range(ni):
                i = il[ii]
                z = zo[i]
                x = xo[i]
                y = yo[i]
                sz += z * z
                sxy += x * x + y * y
                az = abs(z)
                if az > zmax:
                    zmax = az
                nz += np.int64(z == 0.0)
                npos += np.int64(z > 0.0)
        sum_z2[r] = math.log2(sz) + 2 * e if sz > 0.0 else -np.inf
        sum_xy2[r] = math.log2(sxy) + 2 * e if sxy > 0.0 else -np.inf
        max_z[r] = _log2_abs(zmax, e) if zmax > 0.0 else -np.inf
        n_cone[r] = ni * nj
        n_zero[r] = nz
        n_pos[r] = npos
        hi = hist_state[0]
        if hi < hist_rows.shape[0] and hist_rows[hi] == r:
            for j in range(W):
                if not my[j]:
                    continue
                for i in range(W):
                    if not mx[i]:
                        continue
                    z = Z[slot, j, i]
                    if z == 0.0:
                        hist_zero[hi] += 1
                        continue
                    lg = _log2_abs(z, e) * log10_2
                    b = int(math.floor((lg - hist_log10_min) * inv_bin)) + 1
                    if b < 0:
                        b = 0
                    if b > nb - 1:
                        b = nb - 1
                    if z > 0.0:
                        hist_pos[hi, b] += 1
                    else:
                        hist_neg[hi, b] += 1
            hist_state[0] = hi + 1
        if keep:
            for jj in range(nj):
                j = jl[jj]
                for ii in range(ni):
                    i = il[ii]
                    store[r, j, i, 0] = X[slot, j, i]
                    store[r, j, i, 1] = Y[slot, j, i]
                    store[r, j, i, 2] = Z[slot, j, i]
    return 0
