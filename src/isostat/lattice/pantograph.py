"""Pantographs: lever mechanisms that amplify a bond stretch (paper §4.2, Fig. "pantograph").

In an isostatic network every free site follows its two supports through a
2×2 solve (model §4).  In the variables ``X = sqrt(3) δx``, ``Y = δy`` and
with ``c_b = d_b · u_n - eps_b`` for a support bond ``b`` to the lower
neighbour ``n`` the solves are

* S ``{LL, LR}``: ``X = c_LR - c_LL``,   ``Y = -(c_LL + c_LR)``;
* L ``{D, LL}``:  ``X = c_D - 2 c_LL``,  ``Y = -c_D``;
* R ``{D, LR}``:  ``X = 2 c_LR - c_D``,  ``Y = -c_D``.

The factor 2 of L and R is a lever: a site resting on a vertical bond D
turns about it, and a small tilt of its oblique support moves it sideways
twice as far; a site above converts that sideways motion back into a
vertical one.  A chain of such levers is a *pantograph*.  Definitions used
here (all with a stretch ``eps`` of one bond ``B``; values in units of
``eps``):

Amplification of a site
    ``a_A = |δy_A| / |eps|``.  A **pantograph of amplification a** is a pair
    ``(B, A)`` with ``a_A >= a``; its **mechanism** is the set of sites whose
    motion is transmitted to ``A``: ``A`` itself and, recursively, every
    support ``n`` of a mechanism site that moves along the bond to it
    (``d_b · u_n != 0``; all in ``A``'s backward cone and ``B``'s forward
    cone).  The paper's Fig. "pantograph" is a pair with
    ``δy_A = 2 eps`` exactly.
Row amplification factor
    With the two-row *front* norm ``N_h = max |X_i|, |Y_i|`` over the cone
    sites of rows ``r_B + h`` and ``r_B + h - 1`` (``N_0`` over the upper site
    of ``B``), ``a_h = N_h / N_{h-1}``.  Rows ``r + 1`` depend only on rows
    ``r`` and ``r - 1`` (the D bond spans two rows), so the front is the state
    of the bottom-up propagation and ``a_h`` is the growth of that state over
    one row; ``<log10 a_h>`` is the Lyapunov exponent of ``log10 δ_M(h)``.
    The literal per-row ratio ``max_row(r+1) |δy| / max_row(r) |δy|`` is also
    reported where both are non-zero.

Blocking: one redundant bond on the mechanism (for instance the vertical bond
between ``A`` and the site below it, making ``A`` overconstrained) turns the
pantograph into an overconstrained graph; the elastic solve then spreads the
stretch of ``B`` over it as a self-stress and ``A`` barely moves
(:func:`blocked_pantograph_demo`).

References
----------
C. F. Moukarzel (1998), §4.2 "Pantographs" and Fig. "pantograph"; model §5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isostat._validate import check_int, check_real
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.lattice.exact import displacements
from isostat.lattice.geometry import (BOND_KINDS, BOND_UNIT_VECTORS, N_BOUNDARY_ROWS, SQRT3,
                                      lower_neighbours)
from isostat.lattice.network import SUPPORTS, ContactNetwork, generate_network, network_from_config
from isostat.lattice.perturbation import BondStretch
from isostat.lattice.stress import elastic_response
from isostat.stats import bootstrap, mean_sem, weighted_linear_fit

__all__ = [
    "PantographSearch", "Mechanism", "AmplificationStatistics", "BlockedPantograph",
    "find_pantographs", "minimal_pantograph", "embed_mechanism", "amplification_statistics",
    "blocked_pantograph_demo", "front_norms", "mechanism_sites", "AmplificationTask", "PantographDensityTask",
    "summarise_amplification", "PANTOGRAPH_WINDOW",
]

#: Displacements within this many float64 ulps of the largest one count as zero
#: when deciding which sites move (exact engine values are dyadic: zero is exact,
#: this only matters for weights or eps that are not powers of two).
_MOVE_ULPS = 8


# --------------------------------------------------------------------------- helpers


def _supports_rc(i: int, r: int, W: int) -> tuple[tuple[int, int], ...]:
    """(row, column) keys of the lower neighbours of site (i, r), for the searches below,
    whose dictionaries are keyed row first so that sorting walks the rows bottom-up."""
    return tuple((rn, jn) for jn, rn in lower_neighbours(i, r, W))


def _transmitted(kind: int, X: float, Y: float) -> float:
    """``d_b · u_n`` in the (X, Y) variables: what support ``n`` passes on through bond ``b``."""
    if kind == 0:
        return -Y
    if kind == 1:
        return -0.5 * (X + Y)
    return 0.5 * (X - Y)


def mechanism_sites(network: ContactNetwork, X: np.ndarray, Y: np.ndarray,
                    site: tuple[int, int], floor_row: int) -> list[tuple[int, int]]:
    """Sites whose motion is transmitted to ``site`` (the mechanism of a pair, module docs).

    A support ``n`` of a mechanism site belongs to the mechanism when it moves
    *along* the bond, ``d_b · u_n != 0``; a support moving perpendicular to the
    bond passes nothing on.
    """
    present = network.has_bond()
    W = network.width
    scale = max(float(np.abs(X).max(initial=0.0)), float(np.abs(Y).max(initial=0.0)))
    tol = _MOVE_ULPS * np.finfo(float).eps * scale
    seen = {site}
    stack = [site]
    while stack:
        r, i = stack.pop()
        if r < N_BOUNDARY_ROWS:
            continue
        for kind, (rn, jn) in enumerate(_supports_rc(i, r, W)):
            if (present[r, i, kind] and rn >= floor_row and (rn, jn) not in seen
                    and abs(_transmitted(kind, X[rn, jn], Y[rn, jn])) > tol):
                seen.add((rn, jn))
                stack.append((rn, jn))
    return sorted(seen)


def front_norms(X: np.ndarray, Y: np.ndarray, apex_row: int) -> np.ndarray:
    """Two-row front norms ``N_h`` of a field, shape (H - apex_row,).

    ``N_h = max(|X|, |Y|)`` over rows ``apex_row + h`` and ``apex_row + h - 1``
    (row ``apex_row`` alone for ``h = 0``); ``X = sqrt(3) δx``.  Sites outside
    the cone are zero, so no mask is needed.
    """
    row_max = np.maximum(np.abs(X), np.abs(Y)).max(axis=1)[apex_row:]
    out = row_max.copy()
    out[1:] = np.maximum(row_max[1:], row_max[:-1])
    return out


# --------------------------------------------------------------------------- search


@dataclass(frozen=True)
class PantographSearch:
    """Pantographs ``(B, A)`` found in one network (see the module docstring).

    One entry per (stretched bond ``B``, amplified site ``A``) pair with
    ``|δy_A| >= threshold · |eps|`` and ``0 < r_A - r_B <= max_height``.

    Attributes
    ----------
    bond : ndarray, shape (k,), int64
        Index of ``B`` in ``network.bond_arrays()`` order.
    bond_i, bond_r, bond_kind : ndarray, shape (k,)
        Upper site and kind (0 = D, 1 = LL, 2 = LR) of ``B``.
    site_i, site_r : ndarray, shape (k,)
        The amplified site ``A``.
    height : ndarray, shape (k,)
        ``r_A - r_B`` (rows).
    dx, dy : ndarray, shape (k,)
        Displacement of ``A`` per unit stretch (bond lengths per unit ``eps``).
    mechanism_size : ndarray, shape (k,)
        Number of sites in the mechanism of the pair (``A`` included).
    n_bonds_searched : int
    threshold : float
    max_height : int
    """

    bond: np.ndarray
    bond_i: np.ndarray
    bond_r: np.ndarray
    bond_kind: np.ndarray
    site_i: np.ndarray
    site_r: np.ndarray
    height: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    mechanism_size: np.ndarray
    n_bonds_searched: int
    threshold: float
    max_height: int

    @property
    def count(self) -> int:
        return len(self.bond)

    @property
    def amplification(self) -> np.ndarray:
        """``|δy_A| / eps``, shape (k,)."""
        return np.abs(self.dy)

    def per_bond_fraction(self) -> float:
        """Fraction of searched bonds that drive at least one pantograph."""
        if self.n_bonds_searched == 0:
            return 0.0
        return len(np.unique(self.bond)) / self.n_bonds_searched

    def smallest(self) -> int:
        """Index of the pair with the smallest mechanism (ties: lowest height, then first)."""
        if self.count == 0:
            raise ValueError("no pantograph was found")
        return int(np.lexsort((self.height, self.mechanism_size))[0])


def find_pantographs(network: ContactNetwork, *, threshold: float = 2.0, max_height: int = 4,
                     bonds=None, eps: float = 1.0) -> PantographSearch:
    """Find the pantographs of an isostatic network by stretching its bonds one by one.

    Parameters
    ----------
    network : ContactNetwork
        Isostatic (``O_v = 0``).
    threshold : float
        Minimum amplification ``|δy_A| / |eps|`` (default 2, the paper's lever).
    max_height : int
        Only sites at most this many rows above ``B`` count (pantographs are
        local mechanisms; far above, displacements are exponentially large
        anyway).
    bonds : array of int, optional
        Indices (``bond_arrays()`` order) of the bonds to stretch; default all.
    eps : float
        Stretch (non-zero); results are per unit ``eps``.

    Returns
    -------
    PantographSearch

    References
    ----------
    Moukarzel (1998), §4.2 and Fig. "pantograph".

    Examples
    --------
    >>> net = embed_mechanism(minimal_pantograph()).network
    >>> bool((find_pantographs(net).amplification == 2.0).any())
    True
    """
    threshold = check_real("threshold", threshold, minimum=0.0, strict_minimum=True)
    max_height = check_int("max_height", max_height, minimum=1)
    eps = check_real("eps", eps)
    if eps == 0.0:
        raise ValueError("eps must be non-zero")
    if not network.is_isostatic:
        raise ValueError("find_pantographs needs an isostatic network (O_v = 0); "
                         f"this one has {network.n_overconstrained} overconstrained sites")
    b = network.bond_arrays()
    W = network.width
    if bonds is None:
        bonds = np.arange(b.n_bonds)
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1)
    if bonds.size and (bonds.min() < 0 or bonds.max() >= b.n_bonds):
        raise ValueError(f"bonds must be indices in [0, {b.n_bonds - 1}]")
    rows: list[tuple] = []
    for k in bonds:
        r, i = divmod(int(b.upper[k]), W)
        field = displacements(network, BondStretch(i, r, int(b.kind[k]), eps))
        dx = field.dx / eps
        dy = field.dy / eps
        top = min(network.height, r + max_height + 1)
        hits = np.argwhere(np.abs(dy[r + 1:top]) >= threshold * (1 - 1e-12))
        for hr, ia in hits:
            ra = r + 1 + int(hr)
            size = len(mechanism_sites(network, field.X, field.dy, (ra, int(ia)), r))
            rows.append((int(k), i, r, int(b.kind[k]), int(ia), ra, ra - r, float(dx[ra, ia]),
                         float(dy[ra, ia]), size))
    cols = list(zip(*rows)) if rows else [()] * 10
    ints = [np.array(c, dtype=np.int64) for c in cols[:7]]
    return PantographSearch(*ints, np.array(cols[7], dtype=float), np.array(cols[8], dtype=float),
                            np.array(cols[9], dtype=np.int64), int(bonds.size), threshold,
                            max_height)


# --------------------------------------------------------------------------- minimal mechanism


@dataclass(frozen=True)
class Mechanism:
    """A minimal pantograph pattern found by exhaustive search (see :func:`minimal_pantograph`).

    Coordinates are on a ``width × height`` lattice with ``B`` below ``(bond_i, bond_r)``.

    Attributes
    ----------
    width, height : int
        Smallest lattice holding the pattern with ``A`` on the top row.
    bond_i, bond_r, bond_kind : int
        The stretched bond ``B``.
    site_i, site_r : int
        The amplified site ``A``.
    moving : tuple of (i, r, config)
        Every site that moves (row by row, the package's ``(i, r)`` site order),
        with its configuration (0 = S, 1 = L, 2 = R).
    still : tuple of (i, r, allowed)
        Sites resting on a moving site that must *not* move, with the
        configurations allowed for that (a tuple of codes).
    X, Y : tuple of float
        ``sqrt(3) δx`` and ``δy`` of the moving sites (same order, units of eps).
    amplification : float
        ``δy_A / eps``.
    vertical : bool
        Whether ``δx_A = 0`` was required.
    """

    width: int
    height: int
    bond_i: int
    bond_r: int
    bond_kind: int
    site_i: int
    site_r: int
    moving: tuple
    still: tuple
    X: tuple
    Y: tuple
    amplification: float
    vertical: bool

    @property
    def size(self) -> int:
        """Number of moving sites (``A`` included)."""
        return len(self.moving)


def _site_solve(c: int, cd: float, cll: float, clr: float) -> tuple[float, float]:
    if c == 0:
        return clr - cll, -(cll + clr)
    if c == 1:
        return cd - 2.0 * cll, -cd
    return 2.0 * clr - cd, -cd


def minimal_pantograph(amplification: float = 2.0, *, vertical: bool = False,
                       max_height: int = 4, max_moving: int = 9) -> Mechanism:
    """Smallest mechanism with ``|δy_A| = amplification · eps``, by exhaustive search.

    Sites of the influence cone of ``B`` are visited in propagation order
    (bottom-up); a site none of whose lower neighbours moves cannot move
    whatever its configuration, so only sites resting on a moving site branch
    (over "stays still" and each configuration that moves it).  Iterative
    deepening on the number of moving sites returns a mechanism with the
    fewest moving sites, the lowest ``A`` among those, then the first found.
    The search is over *patterns*; :func:`embed_mechanism` then completes it
    into a compressive network.

    Parameters
    ----------
    amplification : float
        Target ``|δy_A| / eps`` (exact comparison: values are dyadic).
    vertical : bool
        Also require ``δx_A = 0`` (``A`` moves straight up or down).
    max_height : int
        Largest ``r_A - r_B`` searched.
    max_moving : int
        Largest mechanism searched.

    Returns
    -------
    Mechanism

    Raises
    ------
    ValueError
        If no mechanism within the limits exists.

    Notes
    -----
    Result of the search (checked in the tests): ``|δy_A| = 2`` first occurs at
    height 3 with 4 moving sites (a D stretch under an L site, an R lever, an
    L site, and ``A`` in S); a purely vertical ``δy_A = 2`` needs height 4 and
    7 moving sites.
    """
    target = check_real("amplification", amplification, minimum=0.0, strict_minimum=True)
    max_height = check_int("max_height", max_height, minimum=1, maximum=8)
    max_moving = check_int("max_moving", max_moving, minimum=1, maximum=16)
    W = 2 * max_height + 6
    r0, i0 = N_BOUNDARY_ROWS, W // 2
    H = r0 + max_height + 1
    cone = []
    for r in range(r0, H):
        h = r - r0
        for i in range(W):
            d = 2 * (i - i0) + ((r & 1) - (r0 & 1))
            if abs(d) <= h:
                cone.append((r, i))
    best: list = []

    def search(limit: int):
        val: dict[tuple[int, int], tuple[float, float]] = {}
        conf: dict[tuple[int, int], int] = {}
        still: dict[tuple[int, int], tuple[int, ...]] = {}

        def rec(k: int, kind: int, n_moving: int, last_moving_row: int):
            if k == len(cone):
                return None
            r, i = cone[k]
            if r - last_moving_row > 2:        # the front died: nothing above can move
                return None
            sup = _supports_rc(i, r, W)
            vals = [val.get(s, (0.0, 0.0)) for s in sup]
            e = [0.0, 0.0, 0.0]
            is_apex = (r, i) == (r0, i0)
            if is_apex:
                e[kind] = 1.0
            if not is_apex and all(v == (0.0, 0.0) for v in vals):
                return rec(k + 1, kind, n_moving, last_moving_row)
            cd = -vals[0][1] - e[0]
            cll = -0.5 * (vals[1][0] + vals[1][1]) - e[1]
            clr = 0.5 * (vals[2][0] - vals[2][1]) - e[2]
            options = [c for c in range(3) if not is_apex or SUPPORTS[c, kind]]
            outcomes = {c: _site_solve(c, cd, cll, clr) for c in options}
            stay = tuple(c for c in options if outcomes[c] == (0.0, 0.0))
            if stay:
                still[(r, i)] = stay
                found = rec(k + 1, kind, n_moving, last_moving_row)
                del still[(r, i)]
                if found is not None:
                    return found
            if n_moving + 1 > limit:
                return None
            for c in options:
                x, y = outcomes[c]
                if (x, y) == (0.0, 0.0):
                    continue
                val[(r, i)] = (x, y)
                conf[(r, i)] = c
                if (not is_apex and abs(y) == target and (not vertical or x == 0.0)
                        and n_moving + 1 == limit):
                    return (kind, (r, i), dict(conf), dict(val), dict(still))
                found = rec(k + 1, kind, n_moving + 1, r)
                del val[(r, i)]
                del conf[(r, i)]
                if found is not None:
                    return found
            return None

        results = []
        for kind in range(3):
            found = rec(0, kind, 0, r0)
            if found is not None:
                results.append(found)
        return results

    for limit in range(2, max_moving + 1):
        found = search(limit)
        if found:
            best = sorted(found, key=lambda f: (f[1][0], f[0]))
            break
    if not best:
        raise ValueError(f"no mechanism with |dy_A| = {target:g} eps within max_height="
                         f"{max_height}, max_moving={max_moving}")
    kind, (ra, ia), conf, val, still = best[0]
    # Sites of A's row to its right were not visited: keep those resting on a moving
    # site still where some configuration allows it (rows above A are not in the pattern).
    for r, i in cone:
        if r != ra or i <= ia:
            continue
        sup = _supports_rc(i, r, W)
        vals = [val.get(s, (0.0, 0.0)) for s in sup]
        if all(v == (0.0, 0.0) for v in vals):
            continue
        cd = -vals[0][1]
        cll = -0.5 * (vals[1][0] + vals[1][1])
        clr = 0.5 * (vals[2][0] - vals[2][1])
        stay = tuple(c for c in range(3) if _site_solve(c, cd, cll, clr) == (0.0, 0.0))
        if stay:
            still[(r, i)] = stay
    keep = sorted(conf)
    # Shift columns (parity depends on the row only, so any integer shift is allowed) so
    # that the pattern sits in the narrowest lattice with one spare column on each side.
    cols = [i for _, i in keep] + [i for _, i in still]
    lo = min(cols) - 1
    width = max(max(cols) - lo + 2, 4)
    shift = -lo
    # the search keys sites by (row, column) so that sorting walks rows bottom-up; the
    # record uses the package's (i, r) convention
    moving = tuple(((i + shift) % width, r, conf[(r, i)]) for r, i in keep)
    still_t = tuple(((i + shift) % width, r, still[(r, i)]) for r, i in sorted(still)
                    if r <= ra)
    return Mechanism(width, ra + 1, (i0 + shift) % width, r0, kind, (ia + shift) % width, ra,
                     moving, still_t, tuple(val[s][0] for s in keep),
                     tuple(val[s][1] for s in keep), float(val[(ra, ia)][1]), bool(vertical))


@dataclass(frozen=True)
class EmbeddedMechanism:
    """A :class:`Mechanism` completed into a compressive isostatic network.

    Attributes
    ----------
    mechanism : Mechanism
    network : ContactNetwork
        ``mechanism.width × (mechanism.height + extra_rows)``, random weights,
        every bond force ``> 0``.
    bond : int
        Index of ``B`` in ``network.bond_arrays()`` order.
    site : tuple of int
        ``(i, r)`` of ``A``.
    min_force : float
        Smallest bond force of the network (units of w).
    attempts : int
        Random completions tried.
    isolated : bool
        Whether the "still" sites of the pattern could be kept still, so that only
        the mechanism moves below and beside ``A`` (otherwise some neighbours of the
        mechanism move too, without passing anything on to ``A``).
    mechanism_size : int
        Size of the mechanism of ``(B, A)`` measured in the completed network
        (completions that change it, or ``δy_A``, are rejected).
    """

    mechanism: Mechanism
    network: ContactNetwork
    bond: int
    site: tuple
    min_force: float
    attempts: int
    isolated: bool
    mechanism_size: int


def _incoming(f: np.ndarray, i: int, r: int, W: int, H: int, w: float = 1.0
              ) -> tuple[float, float]:
    """Total force (G = F_x / sqrt(3), F_y) on (i, r): weight plus pushes from above."""
    g, fy = 0.0, -w
    for kind in range(3):
        # Upper sites whose bond of this kind lands on (i, r).
        if kind == 0:
            ru, iu = r + 2, i
        else:
            ru = r + 1
            p = ru % 2
            iu = (i - (p - 1)) % W if kind == 1 else (i - p) % W
        if ru < H:
            fb = f[ru, iu, kind]
            d = BOND_UNIT_VECTORS[kind]
            g += fb * d[0] / SQRT3
            fy += fb * d[1]
    return g, fy


def _support_forces(c: int, g: float, fy: float) -> tuple[float, float, float]:
    if c == 0:
        return 0.0, -fy - g, -fy + g
    if c == 1:
        return -fy + g, -2.0 * g, 0.0
    return -fy - g, 0.0, 2.0 * g


def embed_mechanism(mechanism: Mechanism, *, seed: int = 0, max_attempts: int = 20000,
                    extra_rows: int = 2, weight_disorder: float = 0.5) -> EmbeddedMechanism:
    """Complete a mechanism pattern into a compressive isostatic network.

    The moving sites keep their configurations, the "still" sites one of their
    allowed ones (for the first attempts; then they are drawn freely, since
    keeping them still can contradict compression), every other
    site is drawn top-down: S with probability 1/2,
    otherwise the L or R that the force on it makes compressive (the
    generation rule).  Completions are drawn until every bond force is
    strictly positive (so the network is a genuine granular network, not a
    marginal one with zero-force contacts).

    With equal weights the top rows are left-right symmetric (``F_x = 0``
    exactly), so an L or R site there has a zero-force contact; random weights
    ``1 + a (2u - 1)`` break the tie.  The displacement response (and so the
    mechanism) does not depend on the weights.

    Parameters
    ----------
    mechanism : Mechanism
    seed : int
        Seed of the completions and weights (deterministic).
    max_attempts : int
    extra_rows : int
        Rows of free sites added above ``A`` (drawn like the rest).
    weight_disorder : float
        ``a`` in [0, 1): spread of the grain weights.

    Returns
    -------
    EmbeddedMechanism

    Raises
    ------
    ValueError
        If no strictly compressive completion was found.
    """
    max_attempts = check_int("max_attempts", max_attempts, minimum=1)
    extra_rows = check_int("extra_rows", extra_rows, minimum=0)
    weight_disorder = check_real("weight_disorder", weight_disorder, minimum=0.0, maximum=0.99)
    W, H = mechanism.width, mechanism.height + extra_rows
    fixed = {(r, i): c for i, r, c in mechanism.moving}
    allowed = {(r, i): a for i, r, a in mechanism.still}
    stretch = BondStretch(mechanism.bond_i, mechanism.bond_r, mechanism.bond_kind, 1.0)
    site_ra = (mechanism.site_r, mechanism.site_i)
    rng = np.random.default_rng(seed)
    best = None
    for attempt in range(1, max_attempts + 1):
        isolated = attempt <= max(1, min(max_attempts // 2, 100))
        config = np.full((H, W), 3, dtype=np.int64)
        weights = np.zeros((H, W))
        weights[N_BOUNDARY_ROWS:] = 1.0 + weight_disorder * (
            2.0 * rng.random((H - N_BOUNDARY_ROWS, W)) - 1.0)
        f = np.zeros((H, W, 3))
        ok = True
        for r in range(H - 1, N_BOUNDARY_ROWS - 1, -1):
            for i in range(W):
                g, fy = _incoming(f, i, r, W, H, weights[r, i])
                if (r, i) in fixed:
                    c = fixed[(r, i)]
                else:
                    options = list(allowed.get((r, i), (0, 1, 2)) if isolated else (0, 1, 2))
                    good = [c for c in options if c == 0 or (c == 1 and g < 0) or
                            (c == 2 and g > 0)]
                    if not good:
                        ok = False
                        break
                    if 0 in good and (len(good) == 1 or rng.random() < 0.5):
                        c = 0
                    else:
                        rest = [c for c in good if c != 0]
                        c = int(rest[rng.integers(len(rest))])
                config[r, i] = c
                f[r, i] = _support_forces(c, g, fy)
                present = SUPPORTS[c]
                if np.any(f[r, i][present] <= 1e-12):
                    ok = False
                    break
            if not ok:
                break
        if ok:
            net = network_from_config(config, weights=weights)
            field = displacements(net, stretch)
            size = len(mechanism_sites(net, field.X, field.dy, site_ra, mechanism.bond_r))
            # A completion may move a still site that then feeds A: reject it.
            if field.dy[site_ra] == mechanism.amplification and size == mechanism.size:
                best = net
                break
    if best is None:
        raise ValueError(f"no strictly compressive completion of the mechanism in "
                         f"{max_attempts} attempts")
    net = best
    bonds = net.bond_arrays()
    upper = mechanism.bond_r * W + mechanism.bond_i
    bond = int(np.flatnonzero((bonds.upper == upper) & (bonds.kind == mechanism.bond_kind))[0])
    return EmbeddedMechanism(mechanism, net, bond, (mechanism.site_i, mechanism.site_r),
                             float(bonds.force.min()), attempt, isolated, size)


# --------------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class AmplificationStatistics:
    """Row amplification factors ``a_h = N_h / N_{h-1}`` pooled over samples (module docstring).

    Attributes
    ----------
    width, height, samples, apex_row : int
    log2_factor : ndarray, shape (n,)
        ``log2 a_h`` for every sample and ``h`` in ``[h_min, h_max]`` where
        ``N_{h-1} > 0`` (exact dyadic ratios give many exact integers).
    mean_log10_front : ndarray, shape (h_max + 1,)
        ``<log10 N_h>`` over the samples whose front is alive at ``h``.
    lyapunov_log10 : float
        ``<log10 a_h>`` per row over the steps where the front survives (pooled), and
        ``lyapunov_log10_se`` its bootstrap standard error over realisations.
    fraction_amplifying, fraction_equal, fraction_reducing : float
        Shares of ``a_h > 1``, ``== 1``, ``< 1`` (``a_h = 0`` steps included).
    fraction_at_least_2 : float
        Share of ``a_h >= 2`` (a lever step).
    quantiles : dict
        ``a_h`` at probabilities 0.05, 0.25, 0.5, 0.75, 0.95 (``a_h = 0`` steps included).
    row_ratio_log2 : ndarray
        ``log2`` of the literal ratio ``max_{r+1}|δy| / max_r|δy|`` where both are > 0.
    row_ratio_undefined : float
        Share of row pairs where that ratio is undefined (a row with ``δy = 0`` everywhere).
    died : int
        Samples whose front vanished (nothing moves above some row).
    kill_steps : int
        Pooled steps with ``N_{h-1} > 0`` and ``N_h = 0`` (``a_h = 0``; not in
        ``log2_factor``, counted in ``fraction_reducing``).
    pantograph_fraction : float
        Share of samples whose stretched bond drives a site with ``|δy| >= 2 eps``
        at most 4 rows above it.
    h_min, h_max : int
    mean_log10_front_se : ndarray, shape (h_max + 1,)
        Standard error of ``<log10 N_h>`` over the live samples.
    fraction_errors : dict
        Bootstrap standard errors over realisations of ``fraction_amplifying``,
        ``fraction_reducing``, ``fraction_at_least_2`` and ``pantograph_fraction``.
    per_sample_factors : tuple of ndarray
        ``log2 a_h`` of each sample (for bootstraps over realisations).
    mean_log10_cutoff : ndarray, shape (h_max + 1,)
        ``<log10 δ_M(h)>``, ``δ_M(h) = max |δy|`` of row ``apex_row + h``, over the
        samples where that row moves.
    cutoff_growth_log10, cutoff_growth_log10_se : float
        Slope of ``<log10 δ_M(h)>`` against ``h`` over ``[h_min, h_max]`` and its
        bootstrap error over realisations.
    """

    width: int
    height: int
    samples: int
    apex_row: int
    log2_factor: np.ndarray
    mean_log10_front: np.ndarray
    lyapunov_log10: float
    lyapunov_log10_se: float
    fraction_amplifying: float
    fraction_equal: float
    fraction_reducing: float
    fraction_at_least_2: float
    quantiles: dict
    row_ratio_log2: np.ndarray
    row_ratio_undefined: float
    died: int
    kill_steps: int
    pantograph_fraction: float
    h_min: int
    h_max: int
    mean_log10_front_se: np.ndarray | None = field(default=None, repr=False, compare=False)
    fraction_errors: dict = field(default_factory=dict, compare=False)
    per_sample_factors: tuple = field(default=(), repr=False, compare=False)
    mean_log10_cutoff: np.ndarray | None = field(default=None, repr=False, compare=False)
    cutoff_growth_log10: float = math.nan
    cutoff_growth_log10_se: float = math.nan

    def summary(self) -> dict:
        """JSON-ready scalars."""
        return {
            "width": self.width, "height": self.height, "samples": self.samples,
            "h_min": self.h_min, "h_max": self.h_max, "n_factors": int(self.log2_factor.size),
            "lyapunov_log10_per_row": self.lyapunov_log10,
            "lyapunov_log10_se": self.lyapunov_log10_se,
            "fraction_amplifying": self.fraction_amplifying,
            "fraction_equal": self.fraction_equal,
            "fraction_reducing": self.fraction_reducing,
            "fraction_at_least_2": self.fraction_at_least_2,
            "quantiles": {str(k): v for k, v in self.quantiles.items()},
            "row_ratio_median": float(2.0 ** np.median(self.row_ratio_log2))
            if self.row_ratio_log2.size else math.nan,
            "row_ratio_undefined": self.row_ratio_undefined,
            "died": self.died, "kill_steps": self.kill_steps,
            "pantograph_fraction": self.pantograph_fraction,
            **{f"{k}_se": v for k, v in self.fraction_errors.items()},
            "cutoff_growth_log10_per_row": self.cutoff_growth_log10,
            "cutoff_growth_log10_se": self.cutoff_growth_log10_se,
        }


#: Rows above the stretched bond searched for a factor-2 site in each amplification sample.
PANTOGRAPH_WINDOW = 4
#: Bootstrap replicates of the cutoff growth (its error is then known to ~5 %).
CUTOFF_BOOT = 200


@dataclass(frozen=True)
class AmplificationTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): the displacement front of one
    bond stretch in one generated isostatic network.

    Sample: ``generate_network(width, height, seed=rng)`` from the sample's
    generator, then from the same generator one of the two support bonds of
    ``(W // 2, apex_row)``, stretched by ``eps = 1``.  Per-sample fields (shape
    ``(height - apex_row,)``): ``front`` (``N_h``, :func:`front_norms`) and
    ``row_max`` (``max |δy|`` of row ``apex_row + h``); scalar ``pantograph``
    (a site with ``|δy| >= 2`` at most :data:`PANTOGRAPH_WINDOW` rows above).
    """

    width: int
    height: int
    apex_row: int = N_BOUNDARY_ROWS
    name: str = field(default="pantograph_amplification", init=False)

    per_sample = ("front", "row_max", "pantograph")
    summed = ()

    def __post_init__(self):
        check_int("width", self.width, minimum=2)
        check_int("height", self.height, minimum=N_BOUNDARY_ROWS + 2)
        check_int("apex_row", self.apex_row, minimum=N_BOUNDARY_ROWS, maximum=self.height - 2)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "apex_row": self.apex_row}

    def estimated_sample_seconds(self) -> float:
        """Generation plus exact propagation: about 5e-8 s per site (4 ms at 400 x 200,
        measured on the 2-core development machine)."""
        return 5e-8 * self.width * self.height + 2e-4

    def sample(self, seed) -> dict:
        rng = np.random.default_rng(seed)
        net = generate_network(self.width, self.height, seed=rng)
        i0, r0 = self.width // 2, self.apex_row
        kinds = np.flatnonzero(SUPPORTS[net.config[r0, i0]])
        kind = int(kinds[rng.integers(len(kinds))])
        f = displacements(net, BondStretch(i0, r0, kind, 1.0))
        win = np.abs(f.dy[r0 + 1:r0 + 1 + PANTOGRAPH_WINDOW])
        return {"front": front_norms(f.X, f.dy, r0), "row_max": np.abs(f.dy).max(axis=1)[r0:],
                "pantograph": bool((win >= 2.0).any()), "solver": "exact"}


def amplification_statistics(width: int, height: int, samples: int, seed: int = 0, *,
                             apex_row: int = N_BOUNDARY_ROWS, h_min: int = 1,
                             h_max: int | None = None,
                             options: EnsembleOptions | None = None, resume_dir=None) -> AmplificationStatistics:
    """Distribution of row amplification factors over disorder (O_v = 0).

    Runs :class:`AmplificationTask` through :func:`isostat.ensemble.engine.run_ensemble`
    (sample ``k`` uses ``isostat._random.sample_seed(seed, k)``) and summarises
    (:func:`summarise_amplification`).

    Parameters
    ----------
    width, height : int
        Lattice size; take ``width >= 2 (height - apex_row)`` so that the cone
        does not wrap around the periodic direction.
    samples : int
    seed : int
    apex_row : int
        Row of the upper site of the stretched bond (default 2, the bottom free row).
    h_min, h_max : int
        Heights pooled (default ``1 … height - 1 - apex_row``).
    options : EnsembleOptions, optional
        How the ensemble runs (see :func:`isostat.ensemble.run_ensemble`).
    resume_dir : path, optional
        Checkpoint directory of the ensemble (see :func:`isostat.ensemble.run_ensemble`).

    Returns
    -------
    AmplificationStatistics
    """
    width = check_int("width", width, minimum=2)
    height = check_int("height", height, minimum=N_BOUNDARY_ROWS + 2)
    samples = check_int("samples", samples, minimum=1)
    apex_row = check_int("apex_row", apex_row, minimum=N_BOUNDARY_ROWS, maximum=height - 2)
    top = height - 1 - apex_row
    h_max = top if h_max is None else check_int("h_max", h_max, minimum=1, maximum=top)
    h_min = check_int("h_min", h_min, minimum=1, maximum=h_max)
    res = run_ensemble(AmplificationTask(width, height, apex_row), samples, seed,
                       options=options, resume_dir=resume_dir)
    return summarise_amplification(width, height, apex_row, res.data, h_min=h_min, h_max=h_max,
                                   seed=seed)


def summarise_amplification(width: int, height: int, apex_row: int, data: dict, *,
                            h_min: int = 1, h_max: int | None = None,
                            seed: int = 0) -> AmplificationStatistics:
    """:class:`AmplificationStatistics` from the per-sample records of :class:`AmplificationTask`.

    Errors of ``<log10 a_h>`` and of the shares are bootstraps over realisations
    (:func:`isostat.stats.bootstrap`): the steps of one front are correlated.
    """
    import warnings

    fronts = np.asarray(data["front"], dtype=float)
    row_max = np.asarray(data["row_max"], dtype=float)
    samples = fronts.shape[0]
    top = fronts.shape[1] - 1
    h_max = top if h_max is None else h_max
    hs = np.arange(h_min, h_max + 1)
    factors, ratios = [], []
    undefined = total_pairs = died = kills = 0
    log_front = np.zeros(top + 1)
    alive = np.zeros(top + 1)
    # per sample: [sum log10 a, steps, a > 1, a == 1, a < 1 (kills included), a >= 2]
    counts = np.zeros((samples, 6))
    for k in range(samples):
        N = fronts[k]
        live = N > 0
        log_front[live] += np.log10(N[live])
        alive += live
        if not live.all():
            died += 1
        ok = N[hs - 1] > 0
        dead = ok & (N[hs] == 0)
        kills += int(dead.sum())
        ok &= ~dead
        a = np.log2(N[hs][ok]) - np.log2(N[hs - 1][ok])
        factors.append(a)
        counts[k] = [a.sum() * math.log10(2.0), a.size, (a > 0).sum(), (a == 0).sum(),
                     (a < 0).sum() + dead.sum(), (a >= 1).sum()]
        lo, hi = row_max[k][hs - 1], row_max[k][hs]
        both = (lo > 0) & (hi > 0)
        ratios.append(np.log2(hi[both]) - np.log2(lo[both]))
        undefined += int((~both).sum())
        total_pairs += len(hs)
    f = np.concatenate(factors) if factors else np.zeros(0)
    a_lin = np.concatenate([np.exp2(f), np.zeros(kills)])
    q = {p: float(np.quantile(a_lin, p)) if a_lin.size else math.nan
         for p in (0.05, 0.25, 0.5, 0.75, 0.95)}
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_front = np.where(alive > 0, log_front / np.maximum(alive, 1), np.nan)
        logs = np.where(fronts > 0, np.log10(np.where(fronts > 0, fronts, 1.0)), np.nan)
    front_se = np.array([_sem(logs[:, h]) for h in range(top + 1)])
    n = max(f.size + kills, 1)
    pant = np.asarray(data["pantograph"], dtype=float)

    def shares(c, p):
        # pooled over the resampled realisations, as the estimates themselves are
        tot = max(c[:, 2].sum() + c[:, 3].sum() + c[:, 4].sum(), 1.0)
        lyap = c[:, 0].sum() / c[:, 1].sum() if c[:, 1].sum() > 0 else math.nan
        return np.array([lyap, c[:, 2].sum() / tot, c[:, 4].sum() / tot, c[:, 5].sum() / tot,
                         p.mean()])

    bs = bootstrap(shares, counts, pant, seed=seed) if samples > 1 else None
    # The cutoff δ_M(h) = max |δy| of row apex_row + h, in the same fronts: <log10 δ_M(h)>
    # over the samples where the row moves, and its growth per row (error: realisations
    # resampled, the rows of one front being correlated).
    with np.errstate(divide="ignore", invalid="ignore"):
        log_cut = np.where(row_max > 0, np.log10(np.where(row_max > 0, row_max, 1.0)), np.nan)

    def cutoff_growth(lc):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # rows where nothing moves
            mean = np.nanmean(lc, axis=0)
        return weighted_linear_fit(np.arange(len(mean))[hs], mean[hs]).slope

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean_cut = np.nanmean(log_cut, axis=0)
    cut = (bootstrap(cutoff_growth, log_cut, n_boot=CUTOFF_BOOT, seed=seed) if samples > 1
           else None)
    err = (np.asarray(bs.err) if bs is not None else np.full(5, math.nan))
    return AmplificationStatistics(
        width, height, samples, apex_row, f, mean_front,
        float(np.mean(f) * math.log10(2.0)) if f.size else math.nan, float(err[0]),
        float((f > 0).sum() / n), float((f == 0).sum() / n), float(((f < 0).sum() + kills) / n),
        float((f >= 1).sum() / n), q,
        np.concatenate(ratios) if ratios else np.zeros(0),
        undefined / max(total_pairs, 1), died, kills, float(pant.mean()), h_min, h_max,
        mean_log10_front_se=front_se,
        fraction_errors={"fraction_amplifying": float(err[1]),
                         "fraction_reducing": float(err[2]),
                         "fraction_at_least_2": float(err[3]),
                         "pantograph_fraction": float(err[4])},
        per_sample_factors=tuple(factors), mean_log10_cutoff=mean_cut,
        cutoff_growth_log10=cutoff_growth(log_cut) if samples > 0 else math.nan,
        cutoff_growth_log10_se=float(cut.err) if cut is not None else math.nan)


def _sem(values) -> float:
    return mean_sem(values)[1]


@dataclass(frozen=True)
class PantographDensityTask:
    """Ensemble task: factor-``threshold`` pantographs in one generated ``L × L`` network.

    Only bonds with the whole search window above them are searched (no top-edge
    bias).  Per-sample fields: ``fraction`` (share of searched bonds that drive a
    pantograph, :meth:`PantographSearch.per_bond_fraction`), ``n_searched``,
    ``n_driving``.  Summed: ``mechanism_sizes`` (counts of the smallest
    mechanism's size per driving bond, index = sites; the last bin collects
    larger ones) and ``heights`` (its height, ``0 … max_height``).
    """

    size: int
    max_height: int = 4
    threshold: float = 2.0
    name: str = field(default="pantograph_density", init=False)

    per_sample = ("fraction", "n_searched", "n_driving")
    summed = ("mechanism_sizes", "heights")
    #: Bins of the mechanism-size histogram.
    SIZE_BINS = 64

    def __post_init__(self):
        check_int("size", self.size, minimum=N_BOUNDARY_ROWS + 2)
        check_int("max_height", self.max_height, minimum=1)
        check_real("threshold", self.threshold, minimum=0.0, strict_minimum=True)

    def params(self) -> dict:
        return {"size": self.size, "max_height": self.max_height, "threshold": self.threshold}

    def estimated_sample_seconds(self) -> float:
        """One exact propagation per searched bond, each over the bond's cone: ~4e-8 L^4 s
        (15 ms at L = 20, 95 ms at L = 40 measured)."""
        return 4e-8 * self.size ** 4 + 8e-3

    def sample(self, seed) -> dict:
        L = self.size
        net = generate_network(L, L, seed=seed)
        b = net.bond_arrays()
        sel = np.flatnonzero(b.upper // L + self.max_height < L)
        ps = find_pantographs(net, threshold=self.threshold, max_height=self.max_height,
                              bonds=sel)
        sizes = np.zeros(self.SIZE_BINS, dtype=np.int64)
        heights = np.zeros(self.max_height + 1, dtype=np.int64)
        for bond in np.unique(ps.bond):
            rows = np.flatnonzero(ps.bond == bond)
            best = rows[np.lexsort((ps.height[rows], ps.mechanism_size[rows]))[0]]
            sizes[min(int(ps.mechanism_size[best]), self.SIZE_BINS - 1)] += 1
            heights[int(ps.height[best])] += 1
        return {"fraction": ps.per_bond_fraction(), "n_searched": int(ps.n_bonds_searched),
                "n_driving": int(len(np.unique(ps.bond))), "mechanism_sizes": sizes,
                "heights": heights, "solver": "exact"}


# --------------------------------------------------------------------------- blocking


@dataclass(frozen=True)
class BlockedPantograph:
    """A factor-2 pantograph, free and blocked by one redundant bond (paper Fig. "pantograph").

    Attributes
    ----------
    embedded : EmbeddedMechanism
        The isostatic network holding the mechanism, ``B`` and ``A``.
    blocked_network : ContactNetwork
        The same network with ``blocking_site`` overconstrained (its third bond added).
    blocking_site : tuple of int
        ``(i, r)`` of the overconstrained site (default ``A``: the bond between ``A``
        and the site below it).
    eps : float
    exact_dy_A : float
        ``δy_A`` from the exact engine (``= 2 eps``).
    elastic_dy_A : float
        ``δy_A`` from the elastic solve of the isostatic network (cross-check).
    blocked_dy_A : float
        ``δy_A`` of the blocked network (elastic solve).
    free_dl_B, blocked_dl_B : float
        Length change of ``B`` without and with the block (``eps`` and less).
    free_force_change, blocked_force_change : ndarray, shape (m_free,), (m_blocked,)
        ``δf`` on every bond (compression positive; bond order of each network's
        ``bond_arrays()``): zero everywhere in the isostatic case.
    stressed_bonds : ndarray, shape (k,), int64
        Bonds of the blocked network with ``|δf| > tol``: the overconstrained
        graph (pantograph + redundant bond).
    free_field, blocked_field : ndarray, shape (H, W, 2)
        Displacements of every site.
    residual : float
        Largest relative residual of the elastic solves.
    solver : str
        Which elastic solver ran.
    """

    embedded: EmbeddedMechanism
    blocked_network: ContactNetwork
    blocking_site: tuple
    eps: float
    exact_dy_A: float
    elastic_dy_A: float
    blocked_dy_A: float
    free_dl_B: float
    blocked_dl_B: float
    free_force_change: np.ndarray
    blocked_force_change: np.ndarray
    stressed_bonds: np.ndarray
    free_field: np.ndarray
    blocked_field: np.ndarray
    residual: float
    solver: str

    @property
    def blocking_ratio(self) -> float:
        """``blocked δy_A / free δy_A``."""
        return self.blocked_dy_A / self.exact_dy_A

    def summary(self) -> dict:
        emb = self.embedded
        m = emb.mechanism
        return {
            "width": emb.network.width, "height": emb.network.height,
            "bond": {"i": m.bond_i, "r": m.bond_r, "kind": BOND_KINDS[m.bond_kind]},
            "site_A": {"i": m.site_i, "r": m.site_r}, "mechanism_size": m.size,
            "blocking_site": {"i": self.blocking_site[0], "r": self.blocking_site[1]},
            "eps": self.eps, "exact_dy_A": self.exact_dy_A, "elastic_dy_A": self.elastic_dy_A,
            "blocked_dy_A": self.blocked_dy_A, "blocking_ratio": self.blocking_ratio,
            "free_dl_B": self.free_dl_B, "blocked_dl_B": self.blocked_dl_B,
            "max_free_force_change": float(np.abs(self.free_force_change).max()),
            "max_blocked_force_change": float(np.abs(self.blocked_force_change).max()),
            "n_stressed_bonds": int(self.stressed_bonds.size), "residual": self.residual,
            "solver": self.solver,
        }


def _stretch_vector(network: ContactNetwork, i: int, r: int, kind: int, eps: float) -> np.ndarray:
    b = network.bond_arrays()
    sel = (b.upper == r * network.width + i) & (b.kind == kind)
    if sel.sum() != 1:
        raise ValueError(f"bond {BOND_KINDS[kind]} below site (i={i}, r={r}) does not exist")
    out = np.zeros(b.n_bonds)
    out[sel] = eps
    return out


def blocked_pantograph_demo(*, eps: float = 1.0, vertical: bool = False,
                            blocking_site: tuple | None = None, seed: int = 0,
                            use_solve_elastic: bool = True) -> BlockedPantograph:
    """The minimal factor-2 pantograph, free (exact and elastic) and blocked by a redundant bond.

    Parameters
    ----------
    eps : float
        Stretch of ``B`` (non-zero).
    vertical : bool
        Use the purely vertical pantograph (``δx_A = 0``; 7 sites) instead of the
        smallest one (4 sites).
    blocking_site : (i, r), optional
        Site made overconstrained (default ``A``: the bond between ``A`` and the
        site below it).
    seed : int
        Seed of the compressive completion (:func:`embed_mechanism`).
    use_solve_elastic : bool
        Solve with the sparse direct method of :func:`isostat.elastic.system.solve_elastic`
        (True) or its dense reference method (False).

    Returns
    -------
    BlockedPantograph

    References
    ----------
    Moukarzel (1998), §4.2: "an additional (redundant) bond between site A and
    the site below it would block the amplification effect of the pantograph".
    """
    eps = check_real("eps", eps)
    if eps == 0.0:
        raise ValueError("eps must be non-zero")
    emb = embed_mechanism(minimal_pantograph(2.0, vertical=vertical), seed=seed)
    m = emb.mechanism
    net = emb.network
    W, H = net.width, net.height
    ia, ra = emb.site
    if blocking_site is None:
        blocking_site = (ia, ra)
    bi, br = (check_int("blocking_site[0]", blocking_site[0], minimum=0, maximum=W - 1),
              check_int("blocking_site[1]", blocking_site[1], minimum=N_BOUNDARY_ROWS,
                        maximum=H - 1))
    exact = displacements(net, BondStretch(m.bond_i, m.bond_r, m.bond_kind, eps), method="rational")
    over = np.zeros((H, W), dtype=bool)
    over[br, bi] = True
    blocked = network_from_config(net.config, overconstrained=over, weights=net.weights)
    how = "direct" if use_solve_elastic else "dense"
    free, blk = (elastic_response(nw.framework(), _stretch_vector(nw, m.bond_i, m.bond_r,
                                                                  m.bond_kind, eps), method=how)
                 for nw in (net, blocked))
    solver = f"isostat.elastic.system.solve_elastic({free.solution.method})"
    sB = m.bond_r * W + m.bond_i
    b_free = net.bond_arrays()
    b_blk = blocked.bond_arrays()
    kB_free = int(np.flatnonzero((b_free.upper == sB) & (b_free.kind == m.bond_kind))[0])
    kB_blk = int(np.flatnonzero((b_blk.upper == sB) & (b_blk.kind == m.bond_kind))[0])
    tol = 1e-9 * abs(eps)
    stressed = np.flatnonzero(np.abs(blk.force_change) > tol)
    a = ra * W + ia
    return BlockedPantograph(
        emb, blocked, (bi, br), eps, float(exact.dy[ra, ia]), float(free.u[a, 1]),
        float(blk.u[a, 1]), float(free.elongation[kB_free]), float(blk.elongation[kB_blk]),
        free.force_change, blk.force_change, stressed.astype(np.int64),
        free.u.reshape(H, W, 2), blk.u.reshape(H, W, 2), max(free.residual, blk.residual),
        solver)
