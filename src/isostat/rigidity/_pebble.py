"""Compiled kernels of the (2,3) pebble game (Jacobs & Hendrickson 1997).

Everything here is iterative (explicit queues, no recursion) and compiled with
numba (``cache=True``, ``fastmath=False``).  The public, validated interface is
:mod:`isostat.rigidity.analysis`; these functions trust their inputs.

Data structure
--------------
Every joint owns two pebbles.  ``cover[v, s]`` is the index of the edge that
pebble ``s`` of joint ``v`` covers, or ``-1`` when the pebble is free; the
kernels keep ``tgt[v, s]``, the joint at the edge's far end, beside it (a
search step then reads one array).  An edge covered by a pebble of ``v`` is
directed *out of* ``v``, so every joint has out-degree at most 2 and a pebble
search touches at most two edges per joint, whatever the joint's degree (the
hubs of a boundary fan included).  Only ``cover`` is returned.

Invariant (Laman, (2,3)-sparsity): the covered edges are independent, and a
set ``R`` of joints closed under out-edges spans exactly ``2|R| - free(R)``
independent edges.  Consequences used below:

* a new edge ``(a, b)`` is independent iff four pebbles can be gathered on
  ``{a, b}``;
* when the search for the fourth pebble fails, the joints it visited (plus
  ``a``) form the smallest tight set containing ``a`` and ``b``; the covered
  edges inside it are exactly the fundamental circuit of ``(a, b)`` with
  respect to the independent set — its *overconstrained region* (Laman
  circuit).  Proof: the visited set ``R`` is closed, holds 3 pebbles, hence
  spans ``2|R| - 3`` edges (tight, rigid); every tight set containing ``a, b``
  is closed once 3 pebbles sit on ``a, b``, so it contains ``R``; the circuit's
  vertex set is tight and contains ``a, b``, and it spans ``2|V| - 3`` edges.
* a tight set stays rigid as edges are added, so a new edge with both ends in
  one earlier region is redundant without a search;
* with three pebbles pinned on ``a, b``, a joint ``c`` is rigidly connected to
  them iff no free pebble can be reached from ``c`` (rigid-cluster step).

Searches are breadth-first: the nearest free pebble is found first, which
keeps searches short next to large rigid clusters that hold few pebbles.

References
----------
D. J. Jacobs and B. Hendrickson, J. Comput. Phys. 137, 346 (1997);
D. J. Jacobs and M. F. Thorpe, Phys. Rev. Lett. 75, 4051 (1995).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["pebble_game", "rigid_clusters", "seed_order", "fundamental_circuits", "build_adjacency"]


@njit(cache=True, inline="always")
def _move_pebble(w, root, pv, ps, cover, tgt):
    """Bring the free pebble of ``w`` to ``root`` along the search path (pv, ps).

    Reverses the path root -> ... -> w: each edge is handed to its head, which
    frees a pebble one step closer to the root.
    """
    f = 0 if tgt[w, 0] < 0 else 1
    c = w
    while c != root:
        p = pv[c]
        sp = ps[c]
        cover[c, f] = cover[p, sp]
        tgt[c, f] = p
        cover[p, sp] = -1
        tgt[p, sp] = -1
        f = sp
        c = p


@njit(cache=True, fastmath=False)
def _has_free(tgt, v):
    return tgt[v, 0] < 0 or tgt[v, 1] < 0


@njit(cache=True, fastmath=False)
def _n_free(tgt, v):
    k = 0
    if tgt[v, 0] < 0:
        k += 1
    if tgt[v, 1] < 0:
        k += 1
    return k


@njit(cache=True, fastmath=False)
def _targets(ea, eb, cover):
    """``tgt[v, s]``: the joint at the far end of the edge pebble ``s`` of ``v`` covers (-1: free).

    Kept beside ``cover`` so that a search step reads one array: the searches
    are memory bound.
    """
    n = cover.shape[0]
    tgt = -np.ones((n, 2), dtype=np.int64)
    for v in range(n):
        for s in range(2):
            e = cover[v, s]
            if e >= 0:
                tgt[v, s] = ea[e] + eb[e] - v
    return tgt


@njit(cache=True, fastmath=False)
def _find_pebble(root, excl, cover, tgt, mark, stamp, queue, pv, ps):
    """Breadth-first search for a free pebble reachable from ``root``.

    Joints ``root`` and ``excl`` (``-1``: none) are not searched for pebbles.
    On success the pebble is moved to ``root`` by reversing the path and the
    function returns ``-1``; on failure it returns the number of visited
    joints, listed in ``queue[:count]`` (``root`` first; ``excl`` is not
    listed).
    """
    mark[root] = stamp
    if excl >= 0:
        mark[excl] = stamp
    queue[0] = root
    head = 0
    tail = 1
    while head < tail:
        v = queue[head]
        head += 1
        for s in range(2):
            w = tgt[v, s]
            if w < 0:
                continue
            if mark[w] == stamp:
                continue
            mark[w] = stamp
            pv[w] = v
            ps[w] = s
            if tgt[w, 0] < 0 or tgt[w, 1] < 0:
                # Reverse the path root -> ... -> w: each edge is handed to its
                # head, which frees a pebble one step closer to the root.
                _move_pebble(w, root, pv, ps, cover, tgt)
                return -1
            queue[tail] = w
            tail += 1
    return tail


@njit(cache=True, fastmath=False)
def _gather4(a, b, cover, tgt, mark, stamp, queue, pv, ps):
    """Try to hold two free pebbles on ``a`` and two on ``b``.

    Returns ``(ok, count, stamp)``: ``ok`` true on success; on failure
    ``queue[:count]`` lists the failed search's visited joints (``b``'s side)
    and ``a`` must be added to obtain the tight set.
    """
    while _n_free(tgt, a) < 2:
        stamp += 1
        r = _find_pebble(a, -1, cover, tgt, mark, stamp, queue, pv, ps)
        if r >= 0:  # cannot happen for a (2,3)-sparse pebble state
            return False, -1, stamp
    while _n_free(tgt, b) < 2:
        stamp += 1
        r = _find_pebble(b, a, cover, tgt, mark, stamp, queue, pv, ps)
        if r >= 0:
            return False, r, stamp
    return True, 0, stamp


@njit(cache=True, fastmath=False)
def pebble_game(n, ea, eb):
    """Run the (2,3) pebble game over the edges in the given order.

    Parameters
    ----------
    n : int
        Number of joints.
    ea, eb : ndarray, shape (m,), int64
        Edge end points, ``ea[e] != eb[e]``.

    Returns
    -------
    independent : ndarray, shape (m,), bool
    cover : ndarray, shape (n, 2), int64
        Final pebble state (see module docstring).
    region_size : ndarray, shape (m,), int64
        Joints in the overconstrained region of each redundant edge at its
        insertion (0 for independent edges); for an edge recognised inside an
        earlier region without a search, that region's size (an upper bound).
        Used only to order the rigid-cluster seeds.
    """
    m = ea.shape[0]
    cover = -np.ones((n, 2), dtype=np.int64)
    independent = np.zeros(m, dtype=np.bool_)
    region_size = np.zeros(m, dtype=np.int64)
    tgt = -np.ones((n, 2), dtype=np.int64)
    mark = np.zeros(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    pv = np.empty(n, dtype=np.int64)
    ps = np.empty(n, dtype=np.int64)
    # region[v]: the largest overconstrained region found so far that holds v.
    # A region is rigid and stays so, hence two joints of one region are
    # rigidly connected and a bar between them is redundant without a search.
    region = -np.ones(n, dtype=np.int64)
    stamp = 0
    for e in range(m):
        a = ea[e]
        b = eb[e]
        ra = region[a]
        if ra >= 0 and ra == region[b]:
            region_size[e] = region_size[ra]
            continue
        ok, count, stamp = _gather4(a, b, cover, tgt, mark, stamp, queue, pv, ps)
        if ok:
            s = 0 if tgt[a, 0] < 0 else 1
            cover[a, s] = e
            tgt[a, s] = b
            independent[e] = True
        elif count >= 0:
            queue[count] = a
            size = count + 1
            region_size[e] = size
            for k in range(size):
                v = queue[k]
                r = region[v]
                if r < 0 or region_size[r] < size:
                    region[v] = e
    return independent, cover, region_size


@njit(cache=True, fastmath=False)
def build_adjacency(n, ea, eb):
    """Incidence lists in CSR form: edges of joint ``v`` are ``adj[ptr[v]:ptr[v+1]]``."""
    m = ea.shape[0]
    ptr = np.zeros(n + 1, dtype=np.int64)
    for e in range(m):
        ptr[ea[e] + 1] += 1
        ptr[eb[e] + 1] += 1
    for v in range(n):
        ptr[v + 1] += ptr[v]
    fill = ptr[:-1].copy()
    adj = np.empty(2 * m, dtype=np.int64)
    for e in range(m):
        adj[fill[ea[e]]] = e
        fill[ea[e]] += 1
        adj[fill[eb[e]]] = e
        fill[eb[e]] += 1
    return ptr, adj


@njit(cache=True, fastmath=False)
def rigid_clusters(n, ea, eb, cover, order):
    """Label every edge with its rigid cluster (Jacobs & Hendrickson 1997, §4).

    Edges are taken in the given ``order``; the first unlabelled edge
    ``(a, b)`` seeds a cluster: three pebbles are pinned on ``a, b`` and the
    cluster grows over neighbouring joints ``c`` that cannot reach a free
    pebble.  Whether a joint is rigidly connected to the seed is a property
    of the graph, not of the pebble state, so the marks stay true while
    pebbles move: a failed test marks all its visited joints rigid, a
    successful one marks its path floppy and pulls the pebble it found to
    the tested joint (later tests nearby end at once).

    Two distinct rigid clusters share at most one joint.  Hence (i) a joint
    reached from the cluster through an edge already labelled is not in it,
    and (ii) a test that walks along an edge already labelled is successful:
    both ends lie in an earlier cluster, so one of them is outside the
    current one and reaches a free pebble.  The test then stops instead of
    exploring that cluster's interior, which holds few pebbles.  Seeding with
    redundant edges first (largest overconstrained regions first) labels the
    large clusters early, so that (ii) applies to them.
    ``cover`` is modified (pebbles moved, still a valid state).

    Parameters
    ----------
    n : int
    ea, eb : ndarray, shape (m,), int64
    cover : ndarray, shape (n, 2), int64
        A valid pebble state holding all independent edges.
    order : ndarray, shape (m,), int64
        Seeding order (a permutation of the edges).

    Returns
    -------
    labels : ndarray, shape (m,), int64
        Cluster label of every edge, ``0 … n_clusters-1`` in order of first
        appearance.
    n_clusters : int
    """
    m = ea.shape[0]
    ptr, adj = build_adjacency(n, ea, eb)
    labels = -np.ones(m, dtype=np.int64)
    rig = -np.ones(n, dtype=np.int64)
    flo = -np.ones(n, dtype=np.int64)
    mark = np.zeros(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    pv = np.empty(n, dtype=np.int64)
    ps = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    tgt = _targets(ea, eb, cover)
    stamp = 0
    c = 0
    for oi in range(m):
        e0 = order[oi]
        if labels[e0] >= 0:
            continue
        a = ea[e0]
        b = eb[e0]
        while _n_free(tgt, a) < 2:
            stamp += 1
            _find_pebble(a, -1, cover, tgt, mark, stamp, queue, pv, ps)
        while _n_free(tgt, b) < 1:
            stamp += 1
            _find_pebble(b, a, cover, tgt, mark, stamp, queue, pv, ps)
        rig[a] = c
        rig[b] = c
        members[0] = a
        members[1] = b
        n_mem = 2
        idx = 0
        while idx < n_mem:
            v = members[idx]
            idx += 1
            for k in range(ptr[v], ptr[v + 1]):
                f = adj[k]
                w = ea[f] + eb[f] - v
                if rig[w] == c or flo[w] == c:
                    continue
                if labels[f] >= 0:
                    # f belongs to an earlier cluster; two clusters share at
                    # most one joint, so w (with v in both) is not in this one.
                    continue
                # Test w: can it reach a free pebble without entering the
                # cluster found so far (which holds only the 3 pinned ones)?
                stamp += 1
                mark[w] = stamp
                queue[0] = w
                head = 0
                tail = 1
                hit = -1
                shortcut = False
                if _has_free(tgt, w):
                    hit = w
                while head < tail and hit < 0 and not shortcut:
                    x = queue[head]
                    head += 1
                    for s in range(2):
                        y = tgt[x, s]
                        if y < 0:
                            continue
                        if labels[cover[x, s]] >= 0:
                            # both ends lie in an earlier cluster, so one of
                            # them is outside this one and reaches a pebble
                            shortcut = True
                            break
                        if mark[y] == stamp or rig[y] == c:
                            continue
                        mark[y] = stamp
                        pv[y] = x
                        ps[y] = s
                        if flo[y] == c or _has_free(tgt, y):
                            hit = y
                            break
                        queue[tail] = y
                        tail += 1
                if shortcut:
                    flo[w] = c
                elif hit >= 0:
                    y = hit
                    while True:
                        flo[y] = c
                        if y == w:
                            break
                        y = pv[y]
                    if hit != w and _has_free(tgt, hit):
                        # Bring the pebble to w: later tests that start near w
                        # find it at once.  Rigid/floppy marks stay true: they
                        # are properties of the graph, not of the pebble state.
                        _move_pebble(hit, w, pv, ps, cover, tgt)
                else:
                    for q in range(tail):
                        y = queue[q]
                        rig[y] = c
                        members[n_mem] = y
                        n_mem += 1
        for q in range(n_mem):
            v = members[q]
            for k in range(ptr[v], ptr[v + 1]):
                f = adj[k]
                w = ea[f] + eb[f] - v
                if rig[w] == c and labels[f] < 0:
                    labels[f] = c
        c += 1
    return labels, c


def seed_order(independent: np.ndarray, region_size: np.ndarray, n_first: int = 0) -> np.ndarray:
    """Seeding order for :func:`rigid_clusters`: the first ``n_first`` edges
    (a boundary fan), then the redundant edges by decreasing overconstrained
    region (large clusters first), then the independent ones."""
    idx = np.arange(n_first, independent.shape[0])
    rest = independent[n_first:]
    red = idx[~rest]
    red = red[np.argsort(-region_size[red], kind="stable")]
    return np.concatenate([np.arange(n_first), red, idx[rest]]).astype(np.int64)


@njit(cache=True, fastmath=False)
def _uf_find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@njit(cache=True, fastmath=False)
def fundamental_circuits(n, ea, eb, cover, queries, store):
    """Overconstrained regions (fundamental circuits) of redundant edges.

    Parameters
    ----------
    n : int
    ea, eb : ndarray, shape (m,), int64
    cover : ndarray, shape (n, 2), int64
        Final pebble state of :func:`pebble_game` (modified: pebbles move).
    queries : ndarray, shape (q,), int64
        Redundant edges whose circuits are wanted.
    store : bool
        Whether to return the circuits themselves (CSR) or only their union.

    Returns
    -------
    indptr : ndarray, shape (q+1,), int64
    members : ndarray, shape (indptr[-1],), int64
        Edges of circuit ``i`` (query edge first) in ``members[indptr[i]:indptr[i+1]]``
        (empty unless ``store``).
    in_union : ndarray, shape (m,), bool
        Edges that belong to at least one circuit (the query edges included).
    component : ndarray, shape (m,), int64
        Union-find root of every edge after merging each circuit with its
        query edge: edges in one class share self-stresses (matroid
        connectivity, via the fundamental graph).
    sizes : ndarray, shape (q,), int64
        Number of joints in each circuit's tight set (0: query not redundant).
    """
    m = ea.shape[0]
    q = queries.shape[0]
    mark = np.zeros(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    pv = np.empty(n, dtype=np.int64)
    ps = np.empty(n, dtype=np.int64)
    indptr = np.zeros(q + 1, dtype=np.int64)
    cap = 16 if not store else max(16, 4 * q)
    members = np.empty(cap, dtype=np.int64)
    n_members = 0
    in_union = np.zeros(m, dtype=np.bool_)
    parent = np.arange(m)
    sizes = np.zeros(q, dtype=np.int64)
    tgt = _targets(ea, eb, cover)
    stamp = 0
    for i in range(q):
        e = queries[i]
        a = ea[e]
        b = eb[e]
        ok, count, stamp = _gather4(a, b, cover, tgt, mark, stamp, queue, pv, ps)
        if ok or count < 0:  # not redundant: empty region
            indptr[i + 1] = n_members
            continue
        queue[count] = a
        count += 1
        sizes[i] = count
        if store:
            need = n_members + 2 * count + 1
            if need > cap:
                while cap < need:
                    cap *= 2
                grown = np.empty(cap, dtype=np.int64)
                grown[:n_members] = members[:n_members]
                members = grown
            members[n_members] = e
            n_members += 1
        in_union[e] = True
        re = _uf_find(parent, e)
        for k in range(count):
            v = queue[k]
            for s in range(2):
                f = cover[v, s]
                if f < 0:
                    continue
                if store:
                    members[n_members] = f
                    n_members += 1
                in_union[f] = True
                rf = _uf_find(parent, f)
                if rf != re:
                    parent[rf] = re
        indptr[i + 1] = n_members
    component = np.empty(m, dtype=np.int64)
    for e in range(m):
        component[e] = _uf_find(parent, e)
    return indptr, members[:n_members].copy(), in_union, component, sizes
