"""Slow, independent references for :mod:`isostat.lattice.instability` (tests only).

* :func:`response_bruteforce` — the force change per unit extra weight by
  *regenerating* the stresses with the configurations fixed (the engine's
  prescribed-configuration solve) and subtracting: no response pass.
* :func:`critical_overload_bruteforce` — the minimum ratio over all bonds, in NumPy.
* :func:`tensile_bonds_after` — add ``Δw``, re-solve with fixed configurations,
  list the loaded bonds that went tensile (the definition, read literally).
* :func:`critical_overload_exact` — generation and response in
  :class:`fractions.Fraction` (:mod:`isostat.lattice.rational`), the minimum as an exact rational.
* :func:`cascade_reference` — the rearrangement rule in plain Python loops.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from isostat.lattice import _kernels
from isostat.lattice._kernels import splitmix64, uniform53
from isostat.lattice.geometry import CONFIG_L, CONFIG_R, CONFIG_S, N_BOUNDARY_ROWS
from isostat.lattice.rational import generate_exact


def fixed_config_forces(net, weights: np.ndarray) -> np.ndarray:
    """Bond forces (H, W, 3) of ``net``'s configurations under ``weights`` (top-down solve)."""
    H, W = net.height, net.width
    cfg = np.ascontiguousarray(net.config)
    forces = np.zeros((H, W, 3))
    _kernels.generate_full(W, H, np.uint64(0), np.uint64(0), np.uint64(0), 0.0, 0.0, 1.0, 0.0,
                           cfg, cfg.copy(), np.zeros((H, W), dtype=bool), forces,
                           np.array(weights, dtype=float))
    return forces


def response_bruteforce(net, i0: int, r0: int) -> np.ndarray:
    """``forces(w + e_{i0,r0}) - forces(w)``, shape (H, W, 3)."""
    w = np.array(net.weights, dtype=float)
    w1 = w.copy()
    w1[r0, i0] += 1.0
    return fixed_config_forces(net, w1) - fixed_config_forces(net, w)


def critical_overload_bruteforce(net, i0: int, r0: int):
    """``(value, argmin set {(r, i, kind)}, per-row minimum (H,))`` from the brute-force response."""
    phi = response_bruteforce(net, i0, r0)
    f = np.asarray(net.forces)
    driven = (phi < 0) & (f > 0)
    ratio = np.full(f.shape, np.inf)
    ratio[driven] = f[driven] / -phi[driven]
    value = float(ratio.min())
    arg = {tuple(int(x) for x in a) for a in np.argwhere(ratio == value)} if np.isfinite(value) \
        else set()
    return value, arg, ratio.min(axis=(1, 2))


def tensile_bonds_after(net, i0: int, r0: int, overload: float) -> np.ndarray:
    """Loaded bonds (``f > 0``) that are tensile after adding ``overload`` on (i0, r0)."""
    w = np.array(net.weights, dtype=float)
    w[r0, i0] += overload
    f1 = fixed_config_forces(net, w)
    return np.argwhere((f1 < 0) & (np.asarray(net.forces) > 0))


def critical_overload_exact(width: int, height: int, keys, i0: int, r0: int, p_sym: float = 0.5):
    """Exact rationals: ``(forces, response, min ratio, argmin set)``; forces/response ``[r][i]``."""
    ex = generate_exact(width, height, keys, p_sym, 0.0, 1.0)
    W, H = width, height
    zero = (Fraction(0),) * 3
    phi = [[zero] * W for _ in range(H)]
    for r in range(r0, 1, -1):
        for i in range(W):
            if r == r0 and i != i0:
                continue
            g, fy = Fraction(0), -Fraction(1 if (r == r0 and i == i0) else 0)
            if r + 2 <= r0:
                fy -= phi[r + 2][i][0]
            if r + 1 <= r0:
                p1 = (r + 1) % 2
                f_ll = phi[r + 1][(i - p1 + 1) % W][1]
                f_lr = phi[r + 1][(i - p1) % W][2]
                g += (f_lr - f_ll) / 2
                fy -= (f_ll + f_lr) / 2
            c = ex.config[r][i]
            if c == CONFIG_S:
                phi[r][i] = (Fraction(0), -fy - g, -fy + g)
            elif c == CONFIG_L:
                phi[r][i] = (-fy + g, -2 * g, Fraction(0))
            else:
                phi[r][i] = (-fy - g, Fraction(0), 2 * g)
    best, arg = None, set()
    for r in range(r0, 1, -1):
        for i in range(W):
            for k in range(3):
                p, f = phi[r][i][k], ex.forces[r][i][k]
                if p < 0 and f > 0:
                    q = f / -p
                    if best is None or q < best:
                        best, arg = q, {(r, i, k)}
                    elif q == best:
                        arg.add((r, i, k))
    return ex.forces, phi, best, arg


def cascade_reference(net, i0: int, r0: int, overload: float, p_sym: float = 0.5):
    """The rearrangement rule of ``docs/model.md §9`` in plain Python.

    Returns ``(config, forces)`` of the rearranged network, shape (H, W), (H, W, 3).
    """
    H, W = net.height, net.width
    key = np.uint64(net.keys[0])
    cfg = np.array(net.config)
    f = np.zeros((H, W, 3))
    for r in range(H - 1, N_BOUNDARY_ROWS - 1, -1):
        for i in range(W):
            w = float(net.weights[r, i]) + (overload if (r, i) == (r0, i0) else 0.0)
            g, fy = 0.0, -w
            if r + 2 < H:
                fy -= f[r + 2, i, 0]
            if r + 1 < H:
                p1 = (r + 1) % 2
                ll = f[r + 1, (i - p1 + 1) % W, 1]
                lr = f[r + 1, (i - p1) % W, 2]
                g = 0.5 * (lr - ll)
                fy = -w - (f[r + 2, i, 0] if r + 2 < H else 0.0) - 0.5 * (ll + lr)

            def forces_of(c):
                if c == CONFIG_S:
                    return (0.0, -fy - g, -fy + g)
                if c == CONFIG_L:
                    return (-fy + g, -2.0 * g, 0.0)
                return (-fy - g, 0.0, 2.0 * g)

            c = int(cfg[r, i])
            fc = forces_of(c)
            if min(fc) < 0:
                h = int(splitmix64(key, np.uint64(r * W + i)))
                if uniform53(np.uint64(h)) < p_sym:
                    c = CONFIG_S
                elif g > 0:
                    c = CONFIG_R
                elif g < 0:
                    c = CONFIG_L
                else:
                    c = CONFIG_R if h & 1 else CONFIG_L
                fc = forces_of(c)
            cfg[r, i] = c
            f[r, i] = fc
    return cfg, f
