"""Compiled (numba) kernels of the instability experiments (critical overload, cascades).

Nothing here is public API: :mod:`isostat.lattice.instability` wraps these kernels,
validates inputs and returns result records.  Slow references live in
:mod:`isostat.lattice._instability_reference` (plain NumPy brute force and exact
rational arithmetic).

Both kernels regenerate the base network top-down with the engine's own
helpers (:func:`isostat.lattice._kernels._incoming`, :func:`isostat.lattice._kernels._rule`,
counter-based draws), so the configurations are bit-identical to
:func:`isostat.lattice.network.generate_network` with the same keys, and keep only
three rows of forces: memory is O(W) (plus O(H) per-row statistics).

Exactness
---------
With unit weights every force and every response is a dyadic rational, and
float64 holds it exactly until it outgrows 53 bits.  The kernels *check*
this: every addition is followed by the error term of Knuth's TwoSum, and a
non-zero error clears the ``exact`` flag.  Multiplying by 2 or 1/2 is exact
(no under/overflow at these magnitudes).  The critical ratio ``f / (-φ)`` of
two exact dyadics is then the correctly rounded value of the exact rational,
and the minimum over bonds is found with an exact cross-multiplication
(Dekker's two-product), so the arg-min is exact too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from isostat.lattice._kernels import (CONFIG_S, _cone_delta, _incoming, _rule, _site_weight,
                                      _support_forces, splitmix64)

#: Veltkamp splitter 2**27 + 1 (Dekker's exact product).
_SPLIT = 134217729.0


@njit(cache=True, inline="always")
def _sum_err(a, b, s):
    """Error ``(a + b) - s`` of the rounded sum ``s = fl(a + b)`` (Knuth's TwoSum)."""
    bb = s - a
    return (a - (s - bb)) + (b - bb)


@njit(cache=True, inline="always")
def _incoming_checked(i, r, W, fD2, fLL1, fLR1, w):
    """:func:`isostat.lattice._kernels._incoming` plus whether it rounded (same operations)."""
    p1 = (r + 1) & 1
    jll = i - p1 + 1
    if jll >= W:
        jll -= W
    jlr = i - p1
    if jlr < 0:
        jlr += W
    ll = fLL1[jll]
    lr = fLR1[jlr]
    d = fD2[i]
    t1 = lr - ll
    t2 = ll + lr
    u1 = -w - d
    fy = u1 - 0.5 * t2
    err = (_sum_err(lr, -ll, t1) != 0.0) or (_sum_err(ll, lr, t2) != 0.0) \
        or (_sum_err(-w, -d, u1) != 0.0) or (_sum_err(u1, -0.5 * t2, fy) != 0.0)
    return 0.5 * t1, fy, err


@njit(cache=True, inline="always")
def _support_rounded(g, fy):
    """Whether ``-fy - g`` or ``-fy + g`` (the support forces) rounded."""
    a = -fy - g
    b = -fy + g
    return (_sum_err(-fy, -g, a) != 0.0) or (_sum_err(-fy, g, b) != 0.0)


@njit(cache=True, inline="always")
def _two_prod(a, b):
    """``(p, e)`` with ``p = fl(a b)`` and ``a b = p + e`` exactly (Dekker)."""
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@njit(cache=True, inline="always")
def _ratio_less(f1, m1, f2, m2):
    """Exactly ``f1 / m1 < f2 / m2`` for ``m1, m2 > 0``: ``f1 m2 < f2 m1``."""
    p1, e1 = _two_prod(f1, m2)
    p2, e2 = _two_prod(f2, m1)
    if p1 != p2:
        return p1 < p2
    return e1 < e2


@njit(cache=True)
def critical_overload_stream(W, H, key_config, key_weight, p_sym, weight, weight_disorder,
                             load_row, load_i, rescale_log2, row_log2_crit, row_neg,
                             row_marginal, best_i, best_f):
    """One top-down stress-response pass for a unit extra weight on site (load_i, load_row).

    Generates the base forces ``f`` with the engine's rule and, from row
    ``load_row`` down, the change ``φ`` of every bond force per unit extra
    weight (configurations fixed).  A bond is *driven tensile* when ``φ < 0``;
    its critical overload is ``f / (-φ)``.

    Outputs (per row ``r`` of the bond's upper site): ``row_log2_crit[r]``,
    log2 of the smallest ``f / (-φ)`` over bonds with ``f > 0``, ``φ < 0``
    (``+inf`` if none); ``row_neg[r]`` the number of bonds with ``φ < 0``;
    ``row_marginal[r]`` those of them with ``f == 0`` (a marginal contact, opened
    by any ``Δw > 0``).  ``best_i`` (int64[4]) receives row, column, kind of the
    arg-min (first in scan order: rows down, columns up, kinds D, LL, LR; -1 if
    none) and the number of rescalings; ``best_f`` (float64[4]) the stored
    ratio ``q`` (true value ``q · 2**-E``), ``E``, the base force and ``-φ`` (stored).
    Returns ``(exact, reaction)``: no addition rounded and no rescaling happened;
    the total vertical reaction on the boundary of the base network.
    """
    ring = np.zeros((3, 3, W))           # base forces [row % 3, kind, i]
    resp = np.zeros((3, 3, W))           # response, stored (true = stored * 2**E)
    exact = True
    reaction = 0.0
    e_scale = 0
    n_rescale = 0
    have = False
    bq = 0.0
    bf = 0.0
    bm = 1.0
    be = 0
    best_i[0] = -1
    best_i[1] = -1
    best_i[2] = -1
    thresh = math.ldexp(1.0, rescale_log2)
    for r in range(H - 1, 1, -1):
        cur = ring[r % 3]
        up1 = ring[(r + 1) % 3]
        up2 = ring[(r + 2) % 3]
        rc = resp[r % 3]
        ru1 = resp[(r + 1) % 3]
        ru2 = resp[(r + 2) % 3]
        if r == H - 1:
            up1[:, :] = 0.0
            up2[:, :] = 0.0
        elif r == H - 2:
            up2[:, :] = 0.0
        if r >= load_row:
            rc[:, :] = 0.0
        row_log2_crit[r] = np.inf
        row_neg[r] = 0
        row_marginal[r] = 0
        rmin_f = 0.0
        rmin_m = 1.0
        rhave = False
        vmax = 0.0
        for i in range(W):
            s = r * W + i
            w = _site_weight(key_weight, s, weight, weight_disorder)
            g, fy, err = _incoming_checked(i, r, W, up2[0], up1[1], up1[2], w)
            conf, fd, fll, flr = _rule(g, fy, splitmix64(key_config, np.uint64(s)), p_sym)
            if err or _support_rounded(g, fy):
                exact = False
            cur[0, i] = fd
            cur[1, i] = fll
            cur[2, i] = flr
            if r > load_row:
                continue
            wl = 1.0 if (r == load_row and i == load_i) else 0.0
            if wl == 0.0 and r == load_row:
                continue
            gr, fyr, err = _incoming_checked(i, r, W, ru2[0], ru1[1], ru1[2], wl)
            if err or _support_rounded(gr, fyr):
                exact = False
            pd, pll, plr = _support_forces(conf, gr, fyr)
            rc[0, i] = pd
            rc[1, i] = pll
            rc[2, i] = plr
            for k in range(3):
                phi = rc[k, i]
                a = abs(phi)
                if a > vmax:
                    vmax = a
                if phi >= 0.0:
                    continue
                f = cur[k, i]
                row_neg[r] += 1
                if f == 0.0:
                    row_marginal[r] += 1
                    continue
                m = -phi
                if (not rhave) or _ratio_less(f, m, rmin_f, rmin_m):
                    rhave = True
                    rmin_f = f
                    rmin_m = m
                if not have:
                    better = True
                elif be == e_scale:
                    better = _ratio_less(f, m, bf, bm)
                else:
                    better = math.log2(f / m) - e_scale < math.log2(bq) - be
                if better:
                    have = True
                    bf = f
                    bm = m
                    bq = f / m
                    be = e_scale
                    best_i[0] = r
                    best_i[1] = i
                    best_i[2] = k
        if rhave:
            row_log2_crit[r] = math.log2(rmin_f / rmin_m) - e_scale
        if r <= 3:
            for i in range(W):
                reaction += cur[0, i]
                if r == 2:
                    reaction += 0.5 * (cur[1, i] + cur[2, i])
        if vmax > thresh:
            # Power-of-two rescaling of the response ring (exact, but it ends the
            # exactness guarantee of the small entries once they could underflow).
            _, k2 = math.frexp(vmax)
            for a_ in range(3):
                for k in range(3):
                    for i in range(W):
                        resp[a_, k, i] = math.ldexp(resp[a_, k, i], -k2)
            e_scale += k2
            n_rescale += 1
            exact = False
    best_i[3] = n_rescale
    best_f[0] = bq
    best_f[1] = be
    best_f[2] = bf
    best_f[3] = bm
    return exact, reaction


@njit(cache=True)
def cascade_stream(W, H, key_config, key_weight, p_sym, weight, weight_disorder, load_row,
                   load_i, overload, row_changed, row_loaded, row_delta_min, row_delta_max,
                   store, config_out, forces_out, weights_out, stats):
    """Rearrangement cascade of an extra weight ``overload`` on site (load_i, load_row).

    The base network is generated with the engine's rule.  The perturbed
    network is solved top-down with the same weights plus ``overload`` on the
    loaded site: each site keeps its base configuration while that
    configuration's two support forces stay ``>= 0``; otherwise it takes the
    configuration the generation rule picks with the site's own draw under the
    new force (see ``docs/model.md §9``).

    Per row: ``row_changed[r]`` sites whose configuration changed,
    ``row_loaded[r]`` those of them whose opened contact was loaded (base force
    ``> 0``; the others are marginal grains at an exact tie), and the
    smallest/largest cone offset ``delta`` (:func:`isostat.lattice._kernels._cone_delta`,
    twice the lateral offset in columns) among them.  If ``store`` the
    perturbed configurations, forces and weights go to ``config_out`` (H, W),
    ``forces_out`` (H, W, 3), ``weights_out`` (H, W).  ``stats`` (float64[4])
    receives: the number of sites where no compressive configuration was found
    (must be 0), the most negative perturbed force, the total reaction of the
    perturbed network, the largest |Δf| over all bonds.
    """
    base = np.zeros((3, 3, W))
    pert = np.zeros((3, 3, W))
    failures = 0
    fmin = np.inf
    reaction = 0.0
    dfmax = 0.0
    for r in range(H - 1, 1, -1):
        cur = base[r % 3]
        up1 = base[(r + 1) % 3]
        up2 = base[(r + 2) % 3]
        pc = pert[r % 3]
        pu1 = pert[(r + 1) % 3]
        pu2 = pert[(r + 2) % 3]
        if r == H - 1:
            up1[:, :] = 0.0
            up2[:, :] = 0.0
            pu1[:, :] = 0.0
            pu2[:, :] = 0.0
        elif r == H - 2:
            up2[:, :] = 0.0
            pu2[:, :] = 0.0
        row_changed[r] = 0
        row_loaded[r] = 0
        dmin = W
        dmax = -W
        for i in range(W):
            s = r * W + i
            h = splitmix64(key_config, np.uint64(s))
            w = _site_weight(key_weight, s, weight, weight_disorder)
            g, fy = _incoming(i, r, W, up2[0], up1[1], up1[2], w)
            conf, fd, fll, flr = _rule(g, fy, h, p_sym)
            cur[0, i] = fd
            cur[1, i] = fll
            cur[2, i] = flr
            wp = w + overload if (r == load_row and i == load_i) else w
            gp, fyp = _incoming(i, r, W, pu2[0], pu1[1], pu1[2], wp)
            qd, qll, qlr = _support_forces(conf, gp, fyp)
            cp = conf
            if qd < 0.0 or qll < 0.0 or qlr < 0.0:
                cp, qd, qll, qlr = _rule(gp, fyp, h, p_sym)
                if qd < 0.0 or qll < 0.0 or qlr < 0.0:
                    failures += 1
                    # Last resort (never reached inside the cone, see the model
                    # document): S, whose forces are the sums below.
                    cp = CONFIG_S
                    qd, qll, qlr = _support_forces(CONFIG_S, gp, fyp)
            pc[0, i] = qd
            pc[1, i] = qll
            pc[2, i] = qlr
            fmin = min(fmin, qd, qll, qlr)
            dfmax = max(dfmax, abs(qd - fd), abs(qll - fll), abs(qlr - flr))
            if cp != conf:
                row_changed[r] += 1
                # The contact given up: L loses LL, R loses LR (S never changes).
                if (conf == 1 and fll > 0.0) or (conf == 2 and flr > 0.0):
                    row_loaded[r] += 1
                dl = _cone_delta(i, r, W, load_i, load_row)
                if dl < dmin:
                    dmin = dl
                if dl > dmax:
                    dmax = dl
            if store:
                config_out[r, i] = cp
                forces_out[r, i, 0] = qd
                forces_out[r, i, 1] = qll
                forces_out[r, i, 2] = qlr
                weights_out[r, i] = wp
        row_delta_min[r] = dmin
        row_delta_max[r] = dmax
        if r <= 3:
            for i in range(W):
                reaction += pc[0, i]
                if r == 2:
                    reaction += 0.5 * (pc[1, i] + pc[2, i])
    stats[0] = failures
    stats[1] = fmin
    stats[2] = reaction
    stats[3] = dfmax
    return failures == 0

