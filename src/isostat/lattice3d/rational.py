"""Exact rational arithmetic route of the 3D isostatic engine (small piles only).

An independent implementation of model §9 in :class:`fractions.Fraction`: the rule is
written from the model's wording (the plane's side, the wedge conditions ``F_x >= |F_y|``
…, ties among the *valid* choices) and each 3×3 system — forces from ``F``, a site's
displacement from its three supports — is solved by generic Gaussian elimination on the
bonds' (scaled) unit vectors, not by the kernels' closed forms.  With unit weights every
value is a dyadic rational, so the float64 kernels must equal these exactly.

The draws are the kernels' SplitMix64 on Python integers
(:func:`isostat.lattice.rational.splitmix64`, reused).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from isostat.lattice.rational import _uniform_below, splitmix64
from isostat.lattice3d.geometry import CONFIG_BOUNDARY, N_BOUNDARY_LAYERS, SUPPORTS

__all__ = ["ExactPile", "generate_exact", "displacements_exact"]

#: Scaled unit vectors ``(d_x / a, d_y / a, d_z)`` by kind: exact halves.
_HALF = Fraction(1, 2)
SCALED = [(Fraction(0), Fraction(0), Fraction(-1))] + [
    (_HALF * (2 * (q & 1) - 1), _HALF * (2 * (q >> 1) - 1), -_HALF) for q in range(4)]
#: Configurations by the model's names: oblique triple missing Q(tx, ty), vertical wedges.
_OBLIQUE_MISSING = {(-1, -1): 0, (1, -1): 1, (-1, 1): 2, (1, 1): 3}
_WEDGES = ((4, "+x"), (5, "-x"), (6, "+y"), (7, "-y"))


def solve3(rows, rhs):
    """Solve the 3×3 system ``rows · v = rhs`` exactly (Gauss–Jordan, Fractions)."""
    a = [list(r) + [b] for r, b in zip(rows, rhs)]
    for col in range(3):
        piv = next(k for k in range(col, 3) if a[k][col] != 0)
        a[col], a[piv] = a[piv], a[col]
        inv = 1 / a[col][col]
        a[col] = [v * inv for v in a[col]]
        for k in range(3):
            if k != col and a[k][col] != 0:
                fct = a[k][col]
                a[k] = [v - fct * w for v, w in zip(a[k], a[col])]
    return [a[k][3] for k in range(3)]


def _wedge_valid(name, gx, gy):
    return {"+x": gx >= abs(gy), "-x": -gx >= abs(gy), "+y": gy >= abs(gx),
            "-y": -gy >= abs(gx)}[name]


def choose(gx, gy, h: int, p_sym: float) -> int:
    """The generation rule of model §9 on exact ``(g_x, g_y)`` and the site's draw ``h``."""
    if _uniform_below(h, p_sym):
        bit1 = (h >> 1) & 1
        if h & 1 == 0:
            # plane x = y (holds Q(-,-), Q(+,+)); F's side x > y takes Q(+,-): missing Q(-,+)
            side = gx - gy
            side_pos, side_neg = (-1, 1), (1, -1)
        else:
            # plane x = -y (holds Q(+,-), Q(-,+)); side x + y > 0 takes Q(+,+): missing Q(-,-)
            side = gx + gy
            side_pos, side_neg = (-1, -1), (1, 1)
        if side > 0 or (side == 0 and bit1 == 1):
            return _OBLIQUE_MISSING[side_pos]
        return _OBLIQUE_MISSING[side_neg]
    valid = [code for code, name in _WEDGES if _wedge_valid(name, gx, gy)]
    if len(valid) == 1:
        return valid[0]
    if len(valid) == 2:
        return valid[(h >> 1) & 1]
    return valid[(h >> 1) & 3]


@dataclass(frozen=True)
class ExactPile:
    """Configurations and exact forces, nested lists ``[r][j][i]``; ``forces[r][j][i]``
    is a list of five Fractions by kind."""

    width: int
    height: int
    config: list
    forces: list


def generate_exact(width: int, height: int, key_c: int, p_sym: float = 0.5,
                   weight=1) -> ExactPile:
    """Top-down generation (model §9) in exact arithmetic, ``O_v = 0``, uniform weights."""
    W, H = width, height
    w = Fraction(weight)
    zero = [Fraction(0)] * 5
    forces = [[[zero for _ in range(W)] for _ in range(W)] for _ in range(H)]
    config = [[[CONFIG_BOUNDARY] * W for _ in range(W)] for _ in range(H)]
    for r in range(H - 1, N_BOUNDARY_LAYERS - 1, -1):
        for j in range(W):
            for i in range(W):
                F = [Fraction(0), Fraction(0), -w]
                # pushes from every bond that lands here, found from the upper sites' side
                for rr, kinds in ((r + 1, range(1, 5)), (r + 2, (0,))):
                    if rr >= H:
                        continue
                    for jj in range(W):
                        for ii in range(W):
                            for kind in kinds:
                                if _lower(ii, jj, rr, kind, W) == (i, j):
                                    f = forces[rr][jj][ii][kind]
                                    for k in range(3):
                                        F[k] += f * SCALED[kind][k]
                s = (r * W + j) * W + i
                c = choose(F[0], F[1], splitmix64(int(key_c), s), p_sym)
                kinds = [k for k in range(5) if SUPPORTS[c, k]]
                cols = [SCALED[k] for k in kinds]
                f = solve3([[cols[b][k] for b in range(3)] for k in range(3)], F)
                out = [Fraction(0)] * 5
                for k, v in zip(kinds, f):
                    out[k] = v
                forces[r][j][i] = out
                config[r][j][i] = c
    return ExactPile(W, H, config, forces)


def _lower(i, j, r, kind, W):
    """``(i, j)`` of the lower neighbour of ``(i, j, r)`` through ``kind`` (model §9 table)."""
    if kind == 0:
        return i, j
    q = kind - 1
    p = r % 2
    sx, sy = 2 * (q & 1) - 1, 2 * (q >> 1) - 1
    return (i + p + (sx - 1) // 2) % W, (j + p + (sy - 1) // 2) % W


def displacements_exact(config, width: int, height: int, i0: int, j0: int, amount=1):
    """Bottom-up displacements ``(X, Y, Z)`` (scaled, exact) of layers 0 … H-1 given the
    configurations ``config[r][j][i]`` (0–7 on free layers); site ``(i0, j0, 1)`` shifted
    by ``(0, 0, amount)``.  Returns nested lists ``[r][j][i]`` of 3-lists of Fractions."""
    W, H = width, height
    U = [[[[Fraction(0)] * 3 for _ in range(W)] for _ in range(W)] for _ in range(H)]
    U[1][j0][i0] = [Fraction(0), Fraction(0), Fraction(amount)]
    for r in range(N_BOUNDARY_LAYERS, H):
        for j in range(W):
            for i in range(W):
                c = int(config[r][j][i])
                rows, rhs = [], []
                for kind in range(5):
                    if not SUPPORTS[c, kind]:
                        continue
                    ni, nj = _lower(i, j, r, kind, W)
                    un = U[r - 2 if kind == 0 else r - 1][nj][ni]
                    d = SCALED[kind]
                    # unit length kept: d · u_site = d · u_neighbour
                    rows.append(d)
                    rhs.append(sum(d[k] * un[k] for k in range(3)))
                U[r][j][i] = solve3(rows, rhs)
    return U
