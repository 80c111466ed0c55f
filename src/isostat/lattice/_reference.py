"""Plain NumPy row-by-row reference of the exact isostatic engine (slow, simple).

Every compiled kernel of :mod:`isostat.lattice._kernels` is tested against these
functions.  They use the same counter-based random numbers (vectorised
SplitMix64 on ``uint64`` arrays, which wrap modulo 2**64 like the kernel), so
results agree bit for bit.  Written for clarity, one row at a time.
"""

from __future__ import annotations

import numpy as np

from isostat.lattice.geometry import CONFIG_BOUNDARY, CONFIG_L, CONFIG_R, CONFIG_S

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


def splitmix64(key: np.uint64, counter: np.ndarray) -> np.ndarray:
    """Vectorised :func:`isostat.lattice._kernels.splitmix64` (uint64 arithmetic wraps)."""
    with np.errstate(over="ignore"):
        z = np.uint64(key) + counter.astype(np.uint64) * _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def uniform53(h: np.ndarray) -> np.ndarray:
    return (h >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def generate(W: int, H: int, keys: tuple[int, int, int], p_sym: float, ov: float,
             weight: float, weight_disorder: float):
    """Reference of :func:`isostat.lattice._kernels.generate_full` (random rule).

    Returns ``config (H, W) uint8, overconstrained (H, W) bool, forces (H, W, 3),
    weights (H, W)``.
    """
    key_config, key_ov, key_weight = (np.uint64(k) for k in keys)
    config = np.full((H, W), CONFIG_BOUNDARY, dtype=np.uint8)
    overconstrained = np.zeros((H, W), dtype=bool)
    forces = np.zeros((H, W, 3))
    weights = np.zeros((H, W))
    i = np.arange(W)
    for r in range(H - 1, 1, -1):
        s = r * W + i
        if weight_disorder == 0.0:
            w = np.full(W, float(weight))
        else:
            u = uniform53(splitmix64(key_weight, s))
            w = weight * (1.0 + weight_disorder * (2.0 * u - 1.0))
        g, fy = _incoming(forces, r, W, w)
        h = splitmix64(key_config, s)
        c = np.where(g > 0, CONFIG_R, CONFIG_L)
        tie = g == 0
        c[tie] = np.where((h[tie] & np.uint64(1)) == 1, CONFIG_R, CONFIG_L)
        c[uniform53(h) < p_sym] = CONFIG_S
        config[r] = c
        overconstrained[r] = uniform53(splitmix64(key_ov, s)) < ov
        weights[r] = w
        forces[r] = _support_forces(c, g, fy)
    return config, overconstrained, forces, weights


def stresses(config: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Bond forces (H, W, 3) of a network with prescribed configurations."""
    H, W = config.shape
    forces = np.zeros((H, W, 3))
    for r in range(H - 1, 1, -1):
        g, fy = _incoming(forces, r, W, weights[r])
        forces[r] = _support_forces(config[r], g, fy)
    return forces


def _incoming(forces, r, W, w):
    """(G, F_y) on every site of row r from the weight and the pushes of rows r+1, r+2."""
    H = forces.shape[0]
    i = np.arange(W)
    g = np.zeros(W)
    fy = -np.asarray(w, dtype=float).copy()
    if r + 2 < H:
        fy -= forces[r + 2, :, 0]
    if r + 1 < H:
        p1 = (r + 1) % 2
        f_ll = forces[r + 1, (i - p1 + 1) % W, 1]
        f_lr = forces[r + 1, (i - p1) % W, 2]
        g += 0.5 * (f_lr - f_ll)
        fy -= 0.5 * (f_ll + f_lr)
    return g, fy


def _support_forces(c, g, fy):
    out = np.zeros((len(g), 3))
    s, left, right = c == CONFIG_S, c == CONFIG_L, c == CONFIG_R
    out[s, 1] = -fy[s] - g[s]
    out[s, 2] = -fy[s] + g[s]
    out[left, 0] = -fy[left] + g[left]
    out[left, 1] = -2.0 * g[left]
    out[right, 0] = -fy[right] - g[right]
    out[right, 2] = 2.0 * g[right]
    return out


def displacements(config: np.ndarray, mode: int, apex_i: int, apex_row: int, amount: float,
                  bond_kind: int, eps: float):
    """Reference of :func:`isostat.lattice._kernels.displace_full`: returns ``X, Y`` (H, W)."""
    H, W = config.shape
    X = np.zeros((H, W))
    Y = np.zeros((H, W))
    if mode == 0:
        Y[apex_row, apex_i] = amount
    i = np.arange(W)
    for r in range(2, H):
        p = r % 2
        ill, ilr = (i + p - 1) % W, (i + p) % W
        e = np.zeros((W, 3))
        if mode == 1 and r == apex_row:
            e[apex_i, bond_kind] = eps
        c_d = -Y[r - 2] - e[:, 0]
        c_ll = -0.5 * (X[r - 1, ill] + Y[r - 1, ill]) - e[:, 1]
        c_lr = 0.5 * (X[r - 1, ilr] - Y[r - 1, ilr]) - e[:, 2]
        c = config[r]
        s, left, right = c == CONFIG_S, c == CONFIG_L, c == CONFIG_R
        X[r, s] = (c_lr - c_ll)[s]
        Y[r, s] = -(c_ll + c_lr)[s]
        X[r, left] = (c_d - 2.0 * c_ll)[left]
        Y[r, left] = -c_d[left]
        X[r, right] = (2.0 * c_lr - c_d)[right]
        Y[r, right] = -c_d[right]
    return X, Y
