"""Plain NumPy layer-by-layer reference of the 3D exact engine (slow, simple).

Every kernel of :mod:`isostat.lattice3d._kernels` is tested against these functions,
bit for bit: the same counter-based draws (the 2D reference's vectorised SplitMix64,
reused) and the same floating-point expressions in the same order, written with
whole-layer arrays instead of loops.  Layer sums are sequential (``np.cumsum``), as the
kernel's.
"""

from __future__ import annotations

import math

import numpy as np

from isostat.lattice._reference import splitmix64, uniform53
from isostat.lattice3d.geometry import CONFIG_BOUNDARY, N_BOUNDARY_LAYERS

_ONE = np.uint64(1)


def _incoming(fD_up2, fQ_up1, r, W, weight):
    """``(g_x, g_y, f_z)`` on every site of layer ``r`` (arrays (W, W), ``[j, i]``)."""
    pu = (r + 1) % 2
    a = (np.arange(W) - pu + 1) % W
    b = (np.arange(W) - pu) % W
    f0 = fQ_up1[0][np.ix_(a, a)]
    f1 = fQ_up1[1][np.ix_(a, b)]
    f2 = fQ_up1[2][np.ix_(b, a)]
    f3 = fQ_up1[3][np.ix_(b, b)]
    gx = 0.5 * ((f1 + f3) - (f0 + f2))
    gy = 0.5 * ((f2 + f3) - (f0 + f1))
    fz = (-weight - fD_up2) - 0.5 * ((f0 + f1) + (f2 + f3))
    return gx, gy, fz


def choose(gx, gy, h, p_sym):
    """Configuration codes from the incoming force and the draws (model §9's rule)."""
    oblique = uniform53(h) < p_sym
    plane = (h & _ONE) == 1
    bit1 = ((h >> _ONE) & _ONE) == 1
    d0 = gx - gy
    d1 = gx + gy
    c_plane0 = np.where(d0 > 0, 2, np.where(d0 < 0, 1, np.where(bit1, 2, 1)))
    c_plane1 = np.where(d1 > 0, 0, np.where(d1 < 0, 3, np.where(bit1, 0, 3)))
    c_obl = np.where(plane, c_plane1, c_plane0)
    ax, ay = np.abs(gx), np.abs(gy)
    cx = np.where(gx > 0, 4, 5)
    cy = np.where(gy > 0, 6, 7)
    two = np.where(bit1, cy, cx)
    four = 4 + ((h >> _ONE) & np.uint64(3)).astype(np.int64)
    c_vert = np.where(ax > ay, cx, np.where(ay > ax, cy, np.where(ax > 0, two, four)))
    return np.where(oblique, c_obl, c_vert).astype(np.int64)


def support_forces(c, gx, gy, fz):
    """Forces (…, 5) by kind of configuration codes ``c`` under ``(g_x, g_y, f_z)``."""
    out = np.zeros(c.shape + (5,))
    for m in range(4):
        sel = c == m
        tx, ty = float(2 * (m & 1) - 1), float(2 * (m >> 1) - 1)
        out[sel, 1 + (m ^ 2)] = (-fz + tx * gx)[sel]
        out[sel, 1 + (m ^ 1)] = (-fz + ty * gy)[sel]
        out[sel, 1 + (m ^ 3)] = (-(tx * gx + ty * gy))[sel]
    for code, sg, along_x in ((4, 1.0, True), (5, -1.0, True), (6, 1.0, False),
                              (7, -1.0, False)):
        sel = c == code
        if along_x:
            b = 1 if sg > 0 else 0
            out[sel, 0] = (-fz - sg * gx)[sel]
            out[sel, 1 + b + 2] = (sg * gx + gy)[sel]
            out[sel, 1 + b] = (sg * gx - gy)[sel]
        else:
            b = 2 if sg > 0 else 0
            out[sel, 0] = (-fz - sg * gy)[sel]
            out[sel, 1 + 1 + b] = (sg * gy + gx)[sel]
            out[sel, 1 + b] = (sg * gy - gx)[sel]
    return out


def generate(W: int, H: int, key_c: int, key_ov: int, p_sym: float, ov: float, weight: float):
    """Reference of ``generate_layers`` on a full record.

    Returns ``config (H, W, W) uint8, extra (H, W, W) int8, forces (H, W, W, 5),
    reaction``.
    """
    key_c, key_ov = np.uint64(key_c), np.uint64(key_ov)
    config = np.full((H, W, W), CONFIG_BOUNDARY, dtype=np.uint8)
    extra = np.full((H, W, W), -1, dtype=np.int8)
    forces = np.zeros((H, W, W, 5))
    zeros = np.zeros((4, W, W))
    reaction = 0.0
    site = np.arange(W * W).reshape(W, W)
    for r in range(H - 1, N_BOUNDARY_LAYERS - 1, -1):
        fD_up2 = forces[r + 2, :, :, 0] if r + 2 < H else zeros[0]
        fQ_up1 = np.moveaxis(forces[r + 1, :, :, 1:], -1, 0) if r + 1 < H else zeros
        gx, gy, fz = _incoming(fD_up2, fQ_up1, r, W, weight)
        s = (r * W * W + site).astype(np.uint64)
        c = choose(gx, gy, splitmix64(key_c, s), p_sym)
        forces[r] = support_forces(c, gx, gy, fz)
        config[r] = c
        if ov > 0.0:
            hv = splitmix64(key_ov, s)
            over = uniform53(hv) < ov
            pick = (hv & _ONE).astype(np.int64)
            unused = np.where(c < 4, np.where(pick == 0, 0, 1 + c),
                              np.where(c < 6, 1 + np.where(c == 4, 0, 1) + 2 * pick,
                                       1 + np.where(c == 6, 0, 2) + pick))
            extra[r] = np.where(over, unused, -1)
        o = forces[r].reshape(-1, 5)
        if r == 2:      # the kernel's order: site by site, o0 + 0.5 ((o1 + o2) + (o3 + o4))
            for v in o0_plus_half(o):
                reaction += v
        elif r == 3:
            for v in o[:, 0]:
                reaction += v
    return config, extra, forces, reaction


def o0_plus_half(o):
    return o[:, 0] + 0.5 * ((o[:, 1] + o[:, 2]) + (o[:, 3] + o[:, 4]))


def _seq_sum(v: np.ndarray) -> float:
    """Left-to-right sum (the kernel's order)."""
    return float(np.cumsum(v.ravel())[-1]) if v.size else 0.0


def propagate(config: np.ndarray, i0: int, j0: int, amount: float, rescale_log2: int,
              hist_rows, hist_log10_min: float, bins_per_decade: int, nb: int) -> dict:
    """Reference of ``propagate_layers`` over layers 2 … H-1 of ``config`` (H, W, W).

    Returns the scaled fields ``X, Y, Z`` (H, W, W), the layer exponents and every
    per-layer output of the kernel.
    """
    H, W = config.shape[0], config.shape[1]
    X = np.zeros((H, W, W))
    Y = np.zeros((H, W, W))
    Z = np.zeros((H, W, W))
    Z[1, j0, i0] = amount
    exps = np.zeros(H, dtype=np.int64)
    out = {k: np.full(H, -np.inf) for k in ("sum_z2", "sum_xy2", "max_z")}
    for k in ("n_cone", "n_zero", "n_pos"):
        out[k] = np.zeros(H, dtype=np.int64)
    hist_rows = list(hist_rows)
    hz = np.zeros(len(hist_rows), dtype=np.int64)
    hp = np.zeros((len(hist_rows), nb), dtype=np.int64)
    hn = np.zeros((len(hist_rows), nb), dtype=np.int64)
    idx = np.arange(W)
    for r in range(N_BOUNDARY_LAYERS, H):
        p = r % 2
        im, ip = (idx + p - 1) % W, (idx + p) % W
        Xl, Yl, Zl = X[r - 1], Y[r - 1], Z[r - 1]
        q = [(-Xl[np.ix_(im, im)] - Yl[np.ix_(im, im)]) - Zl[np.ix_(im, im)],
             (Xl[np.ix_(im, ip)] - Yl[np.ix_(im, ip)]) - Zl[np.ix_(im, ip)],
             (-Xl[np.ix_(ip, im)] + Yl[np.ix_(ip, im)]) - Zl[np.ix_(ip, im)],
             (Xl[np.ix_(ip, ip)] + Yl[np.ix_(ip, ip)]) - Zl[np.ix_(ip, ip)]]
        e1 = exps[r - 1]
        factor = 2.0 ** float(exps[r - 2] - e1)
        c = config[r].astype(np.int64)
        x = np.zeros((W, W))
        y = np.zeros((W, W))
        z = np.zeros((W, W))
        for m in range(4):
            sel = c == m
            ca, cb, co = q[m ^ 2][sel], q[m ^ 1][sel], q[m ^ 3][sel]
            tx, ty = float(2 * (m & 1) - 1), float(2 * (m >> 1) - 1)
            z[sel] = -0.5 * (ca + cb)
            x[sel] = tx * (0.5 * (ca - co))
            y[sel] = ty * (0.5 * (cb - co))
        zd = Z[r - 2] * factor
        for code, b, sg in ((4, 1, 1.0), (5, 0, -1.0)):
            sel = c == code
            c1, c2 = q[b + 2][sel], q[b][sel]
            z[sel] = zd[sel]
            y[sel] = 0.5 * (c1 - c2)
            x[sel] = sg * (0.5 * (c1 + c2) + zd[sel])
        for code, b, sg in ((6, 2, 1.0), (7, 0, -1.0)):
            sel = c == code
            c1, c2 = q[1 + b][sel], q[b][sel]
            z[sel] = zd[sel]
            x[sel] = 0.5 * (c1 - c2)
            y[sel] = sg * (0.5 * (c1 + c2) + zd[sel])
        e = int(e1)
        top = max(np.abs(x).max(), np.abs(y).max(), np.abs(z).max())
        if top > 2.0 ** rescale_log2:
            k = int(np.frexp(top)[1])
            scale = 2.0 ** (-k)
            x, y, z = x * scale, y * scale, z * scale
            e += k
        X[r], Y[r], Z[r] = x, y, z
        exps[r] = e
        sz = _seq_sum(z * z)
        sxy = _seq_sum(x * x + y * y)
        zmax = float(np.abs(z).max())
        out["sum_z2"][r] = math.log2(sz) + 2 * e if sz > 0 else -np.inf
        out["sum_xy2"][r] = math.log2(sxy) + 2 * e if sxy > 0 else -np.inf
        out["max_z"][r] = math.log2(zmax) + e if zmax > 0 else -np.inf
        h = r - 1
        dx = (2 * idx + p - 2 * i0 - 1) % (2 * W)
        dx = np.where(dx > W, dx - 2 * W, dx)
        dy = (2 * idx + p - 2 * j0 - 1) % (2 * W)
        dy = np.where(dy > W, dy - 2 * W, dy)
        cone = (np.abs(dy) <= h)[:, None] & (np.abs(dx) <= h)[None, :]
        zc = z[cone]
        out["n_cone"][r] = cone.sum()
        out["n_zero"][r] = (zc == 0).sum()
        out["n_pos"][r] = (zc > 0).sum()
        if r in hist_rows:
            k = hist_rows.index(r)
            hz[k] = (zc == 0).sum()
            nzv = zc[zc != 0]
            # math.log2 element by element, as the kernel (NumPy's SIMD log2 may differ by an ulp)
            lg = np.array([(math.log2(abs(v)) + e) * math.log10(2.0) for v in nzv])
            b = np.array([min(max(int(math.floor((v - hist_log10_min) * float(bins_per_decade)))
                                   + 1, 0), nb - 1) for v in lg], dtype=np.int64)
            np.add.at(hp[k], b[nzv > 0], 1)
            np.add.at(hn[k], b[nzv < 0], 1)
    out.update(X=X, Y=Y, Z=Z, exps=exps, hist_zero=hz, hist_pos=hp, hist_neg=hn)
    return out
