"""Exact rational arithmetic route of the isostatic engine (small systems only).

An independent implementation, in Python integers and
:class:`fractions.Fraction`, of the generation rule (model §3) and the
bottom-up displacement propagation (model §4).  It proves the float64 kernels:
with unit weights every value is a dyadic rational, and the float results
must equal these exactly.  Cost is O(N) Python operations with growing
integers; use it for ``W × H`` up to a few thousand sites.

The random draws use the same counter-based SplitMix64 as the kernels, here
re-implemented on Python integers (mod 2**64), so decisions can be compared
site by site.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from isostat.lattice.geometry import CONFIG_BOUNDARY, CONFIG_L, CONFIG_R, CONFIG_S

__all__ = ["ExactNetwork", "generate_exact", "displacements_exact", "elastic_displacements_exact"]

_MASK = (1 << 64) - 1


def splitmix64(key: int, counter: int) -> int:
    """SplitMix64 output number ``counter`` for seed ``key`` (Python integers)."""
    z = (key + counter * 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def _uniform_below(h: int, p: float) -> bool:
    """``uniform53(h) < p`` evaluated exactly: (h >> 11) / 2**53 < p."""
    return Fraction(h >> 11, 1 << 53) < Fraction(p)


@dataclass(frozen=True)
class ExactNetwork:
    """Configurations and exact bond forces, as nested lists indexed ``[r][i]``.

    ``forces[r][i]`` is a tuple ``(f_D, f_LL, f_LR)`` of Fractions.
    """

    width: int
    height: int
    config: list
    overconstrained: list
    forces: list
    weights: list


def generate_exact(width: int, height: int, keys: tuple[int, int, int], p_sym: float = 0.5,
                   ov: float = 0.0, weight: float = 1.0) -> ExactNetwork:
    """Top-down generation in exact arithmetic (uniform weights ``weight``)."""
    key_config, key_ov, _ = (int(k) for k in keys)
    W, H = width, height
    w = Fraction(weight)
    zero = (Fraction(0), Fraction(0), Fraction(0))
    forces = [[zero] * W for _ in range(H)]
    config = [[CONFIG_BOUNDARY] * W for _ in range(H)]
    over = [[False] * W for _ in range(H)]
    for r in range(H - 1, 1, -1):
        for i in range(W):
            s = r * W + i
            # Total force on the site, in G = F_x / sqrt(3) and F_y (model §3).
            g, fy = Fraction(0), -w
            if r + 2 < H:
                fy -= forces[r + 2][i][0]
            if r + 1 < H:
                p1 = (r + 1) % 2
                f_ll = forces[r + 1][(i - p1 + 1) % W][1]
                f_lr = forces[r + 1][(i - p1) % W][2]
                g += (f_lr - f_ll) / 2
                fy -= (f_ll + f_lr) / 2
            h = splitmix64(key_config, s)
            if _uniform_below(h, p_sym):
                c = CONFIG_S
            elif g > 0:
                c = CONFIG_R
            elif g < 0:
                c = CONFIG_L
            else:
                c = CONFIG_R if h & 1 else CONFIG_L
            if c == CONFIG_S:
                f = (Fraction(0), -fy - g, -fy + g)
            elif c == CONFIG_L:
                f = (-fy + g, -2 * g, Fraction(0))
            else:
                f = (-fy - g, Fraction(0), 2 * g)
            config[r][i] = c
            forces[r][i] = f
            over[r][i] = _uniform_below(splitmix64(key_ov, s), ov)
    weights = [[w] * W for _ in range(H)]
    return ExactNetwork(W, H, config, over, forces, weights)


def displacements_exact(config, width: int, height: int, *, mode: int = 0, apex_i: int = 0,
                        apex_row: int = 1, amount=1, bond_kind: int = 0, eps=1):
    """Exact bottom-up displacements ``X = sqrt(3) u_x``, ``Y = u_y`` as Fractions ``[r][i]``.

    ``mode`` 0 shifts boundary site (apex_i, apex_row) by (0, amount); ``mode``
    1 stretches bond ``bond_kind`` below free site (apex_i, apex_row) by eps.
    ``config`` is indexable as ``config[r][i]`` (a list or an (H, W) array).
    """
    W, H = width, height
    X = [[Fraction(0)] * W for _ in range(H)]
    Y = [[Fraction(0)] * W for _ in range(H)]
    if mode == 0:
        Y[apex_row][apex_i] = Fraction(amount)
    for r in range(2, H):
        p = r % 2
        for i in range(W):
            ill, ilr = (i + p - 1) % W, (i + p) % W
            e = [Fraction(0)] * 3
            if mode == 1 and r == apex_row and i == apex_i:
                e[bond_kind] = Fraction(eps)
            # c_b = d_b . u_neighbour - eps_b; each support keeps d_b . (u_n - u_s) = eps_b.
            c_d = -Y[r - 2][i] - e[0]
            c_ll = -(X[r - 1][ill] + Y[r - 1][ill]) / 2 - e[1]
            c_lr = (X[r - 1][ilr] - Y[r - 1][ilr]) / 2 - e[2]
            c = int(config[r][i])
            if c == CONFIG_S:
                X[r][i], Y[r][i] = c_lr - c_ll, -(c_ll + c_lr)
            elif c == CONFIG_L:
                X[r][i], Y[r][i] = c_d - 2 * c_ll, -c_d
            elif c == CONFIG_R:
                X[r][i], Y[r][i] = 2 * c_lr - c_d, -c_d
            else:
                raise ValueError(f"site ({i}, {r}) has no isostatic configuration ({c})")
    return X, Y


#: Scaled compatibility coefficients ``(d_x / sqrt(3), d_y)`` of bond kinds D, LL, LR on the
#: lower site (the upper site gets the negatives): exact rationals.
_EXACT_COEFF = ((Fraction(0), Fraction(-1)), (Fraction(-1, 2), Fraction(-1, 2)),
                (Fraction(1, 2), Fraction(-1, 2)))


def elastic_displacements_exact(width: int, height: int, bonds, *, apex_i: int, apex_row: int = 1,
                                amount=1):
    """Exact rational minimiser of the elastic energy (model §4), any ``O_v``: small systems.

    Minimises ``E = 1/2 sum_b dl_b^2`` (unit stiffness) over the free sites with boundary
    site ``(apex_i, apex_row)`` moved by ``(0, amount)``, in the variables ``X = sqrt(3) u_x``
    and ``Y = u_y`` where every coefficient is rational: ``K' u = b'`` assembled here in
    Fractions (independently of the float assembly) and solved by Gaussian elimination in
    the band of the natural order (free sites row by row; bonds reach two rows down, so the
    band is ``4 W + 2`` DOFs).  Cost ``O(n (4W)^2)`` Fraction operations: ``W x H`` up to a
    few hundred sites.

    Parameters
    ----------
    width, height : int
    bonds : iterable of (upper, lower, kind)
        Site indices ``r * W + i`` and bond kind (0 = D, 1 = LL, 2 = LR), e.g. from
        :meth:`ContactNetwork.bond_arrays` (``zip(b.upper, b.lower, b.kind)``).

    Returns
    -------
    X, Y : lists of lists of Fraction, ``[r][i]``
    """
    W, H = width, height
    nb = 2 * W
    n = 2 * (W * H - nb)
    K = [dict() for _ in range(n)]
    rhs = [Fraction(0)] * n
    fixed_y = {apex_row * W + apex_i: Fraction(amount)}
    for upper, lower, kind in bonds:
        cx, cy = _EXACT_COEFF[int(kind)]
        terms, e = [], Fraction(0)
        for site, sign in ((int(lower), 1), (int(upper), -1)):
            if site >= nb:
                f = site - nb
                terms.append((2 * f, sign * cx))
                terms.append((2 * f + 1, sign * cy))
            else:
                e -= sign * cy * fixed_y.get(site, 0)
        terms = [(j, c) for j, c in terms if c != 0]
        for j, cj in terms:
            rhs[j] += cj * e
            row = K[j]
            for k, ck in terms:
                row[k] = row.get(k, Fraction(0)) + cj * ck
    band = 4 * W + 2
    for k in range(n):
        pivot = K[k][k]
        row_k = K[k]
        for i in range(k + 1, min(n, k + band + 1)):
            a = K[i].get(k)
            if not a:
                continue
            m = a / pivot
            row_i = K[i]
            for j, v in row_k.items():
                if j >= k:
                    row_i[j] = row_i.get(j, Fraction(0)) - m * v
            rhs[i] -= m * rhs[k]
    u = [Fraction(0)] * n
    for k in range(n - 1, -1, -1):
        s = rhs[k]
        for j, v in K[k].items():
            if j > k:
                s -= v * u[j]
        u[k] = s / K[k][k]
    X = [[Fraction(0)] * W for _ in range(H)]
    Y = [[Fraction(0)] * W for _ in range(H)]
    for site, v in fixed_y.items():
        Y[site // W][site % W] = v
    for f in range(n // 2):
        r, i = divmod(f + nb, W)
        X[r][i], Y[r][i] = u[2 * f], u[2 * f + 1]
    return X, Y
