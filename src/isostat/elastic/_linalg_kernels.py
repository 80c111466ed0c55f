"""Compiled kernel of :mod:`isostat.elastic.linalg`: the rank of an integer matrix modulo a
prime, by Gaussian elimination in place (plain numba, ``cache=True``)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def _inverse_mod(a, p):
    """``a^(p-2) mod p`` (Fermat), by squaring; ``a, p < 2^31`` so products fit in int64."""
    result = 1
    base = a % p
    e = p - 2
    while e > 0:
        if e & 1:
            result = (result * base) % p
        base = (base * base) % p
        e >>= 1
    return result


@njit(cache=True)
def rank_mod_p(M, p):
    """Rank of ``M`` (int64, entries in ``[0, p)``, modified in place) modulo the prime
    ``p < 2^31``.

    Row echelon form column by column; the pivot row is normalised and subtracted from the
    rows below that have a non-zero in the pivot column, only up to the pivot row's last
    non-zero (with a banded column order, :func:`isostat.elastic.linalg.exact_rank`'s, that
    keeps the work ``O(cols * band^2)`` plus an ``O(rows * cols)`` scan).  Every product is
    of two residues ``< 2^31``: below ``2^62``, exact in int64.
    """
    rows, cols = M.shape
    r = 0
    for c in range(cols):
        if r == rows:
            break
        piv = -1
        for i in range(r, rows):
            if M[i, c] != 0:
                piv = i
                break
        if piv < 0:
            continue
        if piv != r:
            for j in range(c, cols):
                t = M[r, j]
                M[r, j] = M[piv, j]
                M[piv, j] = t
        hi = c + 1
        for j in range(cols - 1, c, -1):
            if M[r, j] != 0:
                hi = j + 1
                break
        inv = _inverse_mod(M[r, c], p)
        for j in range(c, hi):
            M[r, j] = (M[r, j] * inv) % p
        for i in range(r + 1, rows):
            a = M[i, c]
            if a != 0:
                for j in range(c, hi):
                    M[i, j] = (M[i, j] - (a * M[r, j]) % p) % p
        r += 1
    return r
