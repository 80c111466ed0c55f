"""Two threads for one CHOLMOD solve: one separator, two halves, the interface's Schur complement.

The OpenBLAS in cvxopt's wheel is single-threaded (:mod:`isostat.elastic._cholmod`), so the
one-factor ``cholmod`` back-end leaves the second core idle.  Here the framework's free joints
are split by one separator ``S`` (the minimum vertex cover of the bonds across a median cut,
:func:`isostat.elastic.direct._min_cover`, along the axis with the smaller cover) into halves
``A`` and ``B`` with no bond between them, so that

    K = [[K_AA, 0, K_AS], [0, K_BB, K_BS], [K_SA, K_SB, K_SS]].

Each half's *extended* matrix ``E_A = [[K_AA, K_AS], [K_SA, K_SS]]`` is a principal submatrix
of ``K`` (so positive definite whenever ``K`` is; a split of ``K_SS`` between the halves need
not be: a half above the cut holds its separator joints only from one side) and is ordered
(:func:`isostat.elastic.direct._hybrid_order` of ``K_AA``, ``S`` last) and factorised by
CHOLMOD, both halves at once in two threads (ctypes and the compiled order release the GIL;
one ``cholmod_common`` each).  The trailing block ``L22`` of each factor gives that half's
Schur complement ``K_SS - K_SA K_AA^-1 K_AS = L22 L22^T``, and the interface's

    Sigma = K_SS - K_SA K_AA^-1 K_AS - K_SB K_BB^-1 K_BS = L22_A L22_A^T + L22_B L22_B^T - K_SS

is factorised densely (``dpotrf`` of the same single-threaded OpenBLAS).  A solve is a
forward solve ``L y = P b`` in each half (``b_S`` replaced by zero: the S rows of ``y`` then
give ``K_SA K_AA^-1 b_A = -L22 y_S``), the interface solve, and a backward solve in each half
with ``L22^T x_S`` in the S rows.  Every half runs on one thread with single-threaded BLAS:
the bits do not depend on whether the two threads overlap, nor on the number of cores
(measurements and the comparison with the one-factor solve: :mod:`isostat.elastic.direct`).

Two threads cost CPU: on the 2-core development machine each runs ~25 % slower while the other
runs (1000², in one process, load 9-10: two threads 10.4-10.6 CPU s and 6.9 s wall, the same
halves one after the other 8.2-10.2 CPU s, one factor 8.0-9.3 CPU s and 8.8-10.3 s wall).
Where every core already has a process (the ensemble pool's workers, which run with
``OMP_NUM_THREADS=1``) the halves therefore run one after the other (:func:`_threads_allowed`):
the same bits, about one factor's CPU time.

Memory (issue 27, fourth pass).  RSS by stage of ``isostat susceptibility --width 2000
--height 2000 --ov 0.02 --samples 1 --seed 1 --json`` (one process, the stage functions
wrapped, ``/proc/self/status`` ``VmRSS`` read every 20 ms and at each stage's ends; GiB;
brackets: the highest reading inside the stage; ``nice 19``, load 1.5-3):

=================================================  ===============  ===============
stage (2000², 8 M DOF, ``K`` 80.5 M nonzeros)      before           now
=================================================  ===============  ===============
start-up and imports                               0.12             0.12
network                                            0.31             0.29
framework                                          0.56 (0.87)      0.59 (0.89)
``K`` assembled (0.90 GiB of CSR arrays)           1.67 (1.85)      1.67 (1.85)
load vector; the split starts                      1.82             1.82
top separator                                      1.91 (2.19)      1.85 (2.16)
halves ordered, their matrices extracted           2.93             2.62-2.74
analyses done, factorisations start                3.37-3.42        3.07-3.15
**peak, the two factorisations ending**            **8.81**         **8.18**
both factors freed (-2.53, -2.57 GiB)              2.91             2.81
=================================================  ===============  ===============

The two factors hold 662.8 M float64 entries (4.94 GiB) plus their symbolic structure (the
free-factor steps: 5.1 GiB); the network, framework, ``K`` and ``b`` 1.7 GiB.  What the
factorisation did not need and was alive during it, each half: the extended matrix's
upper triangle with values (:func:`_principal`, ~22 M entries, 0.27 GiB) *and* CHOLMOD's
permuted transpose of it, made inside ``cholmod_factorize`` (another 0.27 GiB); the index
maps (``newidx`` 64 MB, ``old``, the order: ~0.1 GiB) until the factor returned; the
positions.  Now the analysis reads the pattern only, and the values are built once, in the
factor's final order (:func:`_permuted_lower`) after the pattern, the maps and the order are
freed; :meth:`isostat.elastic._cholmod.Factor.factorize_permuted` hands that lower triangle
to CHOLMOD as a natural-order matrix (``stype = -1``), for which ``cholmod_factorize`` makes
no copy.  The values are the same numbers (CHOLMOD assigns the matrix's entries into a
zeroed factor), so the bits are the same (tested; D_y, residual and solution identical to
the code before at 400², 1000² and 2000², seed 1).  Peak -0.63 GiB at 2000² (then
:func:`_trim` and the large factors' amalgamation, :func:`isostat.elastic.direct._amalgamation`:
whole command 7.80 GiB, figures in :mod:`isostat.elastic.direct`); at 1000²
2.17 -> 2.15 GiB (there the halves' copies are ~0.07 GiB each and the first half's are gone
before the second half's factor is complete).  The 6 GB target is not reached: the factors
and what the caller holds (network, framework, ``K``: the caller's, needed after the solve
for the residuals) are 6.6 GiB by themselves.
"""

from __future__ import annotations

import os
import threading
import time
from types import SimpleNamespace

import numba
import numpy as np
import scipy.sparse as sp

from isostat.elastic import _cholmod
from isostat.elastic.direct import (_LIBC, _amalgamation, _Factor, _cover_workspace,
                                    _cut_separator, _hybrid_order, _min_cover,
                                    _NotPositiveDefinite)

__all__ = ["SplitFactor", "top_split", "split_factorize", "SPLIT_MIN_DOF"]


@numba.njit(cache=True, nogil=True)
def _top_split_kernel(xy, indptr, indices, axis):  # pragma: no cover - compiled
    """``side`` (int8, shape (n,)): 1 / 2 for the halves, 3 for the separator (a minimum
    vertex cover of the bonds across the median of ``axis``); and the separator's size."""
    n = xy.shape[0]
    perm = np.arange(n)
    side = np.zeros(n, dtype=np.int8)
    cdeg = np.zeros(n, dtype=np.int64)
    mate, stamp, stk_v, stk_p, via, tagbox = _cover_workspace(n)
    _cut_separator(perm, 0, n, xy, axis, side, cdeg, indptr, indices, 2, False)
    size = _min_cover(perm, 0, n, side, indptr, indices, 2, mate, stamp, stk_v, stk_p, via,
                      tagbox)
    return side, size


def top_split(positions: np.ndarray, K: sp.csr_matrix, period_x: float | None
              ) -> np.ndarray:
    """The joints' sides (int8: 1, 2 halves, 3 separator) of the cut with the smaller
    separator, across the median of x or of y (x wrapped into its period)."""
    xy = np.array(positions, dtype=float)
    if period_x is not None:
        xy[:, 0] = np.mod(xy[:, 0], period_x)
    best = None
    for axis in (1, 0):
        side, size = _top_split_kernel(xy, K.indptr, K.indices, axis)
        if best is None or size < best[1]:
            best = (side, size)
    return best[0]


@numba.njit(cache=True, nogil=True)
def _principal(indptr, indices, data, old, newidx, split, upper, with_data,
               chain):  # pragma: no cover - compiled
    """CSR (int32 indices, sorted) of ``K[old][:, old]``, ``newidx[old[r]] = r`` and -1
    elsewhere, ``newidx`` increasing on ``old[:split]`` and on ``old[split:]``: each row's
    entries below ``split`` come first, then the others, each run in the old row's order.
    ``upper``: only the entries with column <= row (CHOLMOD's ``stype = 1`` read as CSC).
    ``data`` copied when ``with_data`` (else an empty array).  ``chain``: rows ``r > chain``
    (with ``upper``) get an explicit zero at column ``r - 1`` where ``K`` has none, so that
    the rows from ``chain`` on form a path of the elimination tree and CHOLMOD's postorder
    keeps them last."""
    n = old.shape[0]
    ip = np.zeros(n + 1, dtype=np.int32)
    for r in range(n):
        o = old[r]
        c = 0
        prev = False
        for p in range(indptr[o], indptr[o + 1]):
            j = newidx[indices[p]]
            if j >= 0 and (not upper or j <= r):
                c += 1
                if j == r - 1:
                    prev = True
        if upper and r > chain and not prev:
            c += 1
        ip[r + 1] = ip[r] + c
    ix = np.empty(ip[n], dtype=np.int32)
    dx = np.empty(ip[n] if with_data else 0, dtype=np.float64)
    for r in range(n):
        o = old[r]
        q = ip[r]
        for run in range(2):
            for p in range(indptr[o], indptr[o + 1]):
                j = newidx[indices[p]]
                if j < 0 or (upper and j > r) or (j < split) != (run == 0):
                    continue
                if upper and r > chain and j == r and (q == ip[r] or ix[q - 1] != r - 1):
                    ix[q] = r - 1                  # the path's explicit zero, before the diagonal
                    if with_data:
                        dx[q] = 0.0
                    q += 1
                ix[q] = j
                if with_data:
                    dx[q] = data[p]
                q += 1
    return ip, ix, dx


@numba.njit(cache=True, nogil=True)
def _permuted_lower(indptr, indices, data, old, newidx, pos):  # pragma: no cover - compiled
    """CSC (int32, rows sorted) of the lower triangle of ``E(q, q)``, ``E = K[old][:, old]``
    (``newidx[old[r]] = r``, -1 elsewhere) and ``pos[r]`` the position of ``E``'s index ``r``
    in the order ``q``.  Each entry comes from the row of ``K`` that :func:`_principal`'s
    upper triangle reads it from (the larger ``E`` index), so the values are those CHOLMOD's
    own permuted transpose of that triangle holds; no explicit zeros (CHOLMOD assigns the
    matrix's entries into a zeroed factor: a zero it is not given is the same zero)."""
    n = old.shape[0]
    ip = np.zeros(n + 1, dtype=np.int32)
    for r in range(n):
        o = old[r]
        pr = pos[r]
        for p in range(indptr[o], indptr[o + 1]):
            j = newidx[indices[p]]
            if j >= 0 and j <= r:
                ip[min(pr, pos[j]) + 1] += 1
    for c in range(n):
        ip[c + 1] += ip[c]
    fill = ip[:n].copy()
    ix = np.empty(ip[n], dtype=np.int32)
    dx = np.empty(ip[n], dtype=np.float64)
    for r in range(n):
        o = old[r]
        pr = pos[r]
        for p in range(indptr[o], indptr[o + 1]):
            j = newidx[indices[p]]
            if j >= 0 and j <= r:
                pj = pos[j]
                c = min(pr, pj)
                q = fill[c]
                ix[q] = max(pr, pj)
                dx[q] = data[p]
                fill[c] = q + 1
    for c in range(n):                      # insertion sort: a column has a dozen entries
        for k in range(ip[c] + 1, ip[c + 1]):
            key = ix[k]
            val = dx[k]
            q = k - 1
            while q >= ip[c] and ix[q] > key:
                ix[q + 1] = ix[q]
                dx[q + 1] = dx[q]
                q -= 1
            ix[q + 1] = key
            dx[q + 1] = val
    return ip, ix, dx


def _separator_last(q: np.ndarray, na: int) -> np.ndarray | None:
    """``q`` (CHOLMOD's postordered order of an extended matrix, separator = indices from
    ``na``) with the separator moved to the end, each part in its order; None where it is
    there already.  CHOLMOD orders a node's children by their column counts, so a separator
    column with few rows below it can precede the half's heavier subtrees (seen at 1000²,
    seed 2).  The separator's columns are a chain at the root of the elimination tree (the
    path of :func:`_principal`): no half node descends from them, so the moved order is a
    topological reordering of the same tree, with the same fill."""
    s = q >= na
    if not s[:na].any():
        return None
    return np.concatenate([q[~s], q[s]])


def _trim() -> None:
    """glibc's ``malloc_trim(0)``: the freed heap memory of the order and the extraction
    (medium arrays below the mmap threshold, 0.2-0.3 GiB at 2000²) goes back to the
    system before the factor grows, instead of staying resident beside it (2000², seed 1:
    highest reading during the factorisations 8.18 -> 7.85 GiB; the run's ``VmHWM`` 8.18 ->
    8.03 GiB, now reached in the solves).  Nothing where there is no glibc."""
    try:
        _LIBC.malloc_trim(0)
    except AttributeError:          # pragma: no cover - not glibc
        pass


def _dofs(joints: np.ndarray) -> np.ndarray:
    return np.column_stack([2 * joints, 2 * joints + 1]).ravel()


class _Half:
    """One half's extended matrix, its order and CHOLMOD factor, and ``L22 L22^T``."""

    def __init__(self, K: sp.csr_matrix, xy: np.ndarray, joints: np.ndarray,
                 sep_dofs: np.ndarray, period_x: float | None) -> None:
        self.dofs = _dofs(joints)
        self.na = len(self.dofs)
        self.m = len(sep_dofs)
        self._args = (K, xy, joints, sep_dofs, period_x)
        self.error: BaseException | None = None

    def factor(self) -> None:
        """Order, factorise, Schur complement (in a thread; exceptions kept in ``error``)."""
        try:
            self._factor()
        except BaseException as exc:  # re-raised in the calling thread
            self.error = exc
        self._args = None

    def _factor(self) -> None:
        K, xy, joints, sep_dofs, period_x = self._args
        self._args = None           # what is dropped below is then freed as soon as it is
        t = [time.thread_time()]
        n = K.shape[0]
        na, m = self.na, self.m
        newidx = np.full(n, -1, dtype=np.int64)
        newidx[self.dofs] = np.arange(na)
        ip, ix, _ = _principal(K.indptr, K.indices, K.data, self.dofs, newidx, na, False,
                               False, n)
        inner = SimpleNamespace(indptr=ip, indices=ix)      # the pattern is all the order reads
        order = _hybrid_order(xy[joints], inner, period_x)
        del inner, ip, ix, xy, joints
        t.append(time.thread_time())
        old = np.concatenate([self.dofs, sep_dofs])
        newidx[sep_dofs] = na + np.arange(m)
        ip, ix, _ = _principal(K.indptr, K.indices, K.data, old, newidx, na, True, False, na)
        perm = np.concatenate([order, na + np.arange(m)])
        del order
        t.append(time.thread_time())
        # the analysis reads the pattern only (the path's zeros included); then the values
        # are put in the factor's order, and CHOLMOD factorises that one copy of the matrix
        # without making its own (figures: isostat.elastic.direct)
        self.F = _cholmod.Factor(ip, ix, None, perm, **_amalgamation(na + m),
                                 fix_perm=lambda q: _separator_last(q, na))
        del ip, ix, perm
        pos = np.empty(na + m, dtype=np.int64)
        pos[self.F.perm()] = np.arange(na + m)
        lower = _permuted_lower(K.indptr, K.indices, K.data, old, newidx, pos)
        del old, newidx, pos
        _trim()
        self.F.factorize_permuted(*lower)
        del lower
        t.append(time.thread_time())
        p = self.F.perm()
        tail = p[na:] - na
        if len(tail) != m or tail.min(initial=0) < 0 or np.any(np.sort(tail) != np.arange(m)):
            raise _cholmod.CholmodError("the separator is not last in the factor")
        self.perm = p
        self.tail = tail                    # S index (0..m-1) of each trailing factor row
        # M = the trailing block L22 with its rows in the S order: M M^T = that half's
        # Schur complement K_SS - K_SA K_AA^-1 K_AS, in the S order
        self.M = self.F.trailing_block(m, rows=tail)
        G = np.zeros((m, m), order="F")
        _cholmod.syrk_lower(self.M, G)      # its lower triangle
        self.G = G
        t.append(time.thread_time())
        #: CPU seconds of this half's stages (its thread's)
        self.times = dict(zip(("order", "extract", "factor", "schur"), np.diff(t)))

    def forward(self, b_half: np.ndarray) -> None:
        """``y = L^-1 P [b_A; 0]`` and ``c = L22 y_S = -K_SA K_AA^-1 b_A`` (S order)."""
        rhs = np.zeros(self.na + self.m)
        rhs[:self.na] = b_half
        y = self.F.solve(rhs[self.perm], _cholmod.SOLVE_L)
        self.c = _cholmod.gemv(self.M, y[self.na:])     # = -K_SA K_AA^-1 b_A, S order
        self.y = y

    def backward(self, x_s: np.ndarray) -> None:
        """``x_A = K_AA^-1 (b_A - K_AS x_S)`` from ``y`` and ``x_S``."""
        z = self.y
        z[self.na:] = _cholmod.gemv(self.M, x_s, trans=True)     # L22^T x_S, factor order
        z = self.F.solve(z, _cholmod.SOLVE_LT)
        x = np.empty_like(z)
        x[self.perm] = z
        self.x = x[:self.na]
        self.y = None

    def free(self) -> None:
        if getattr(self, "F", None) is not None:
            self.F.free()
            self.F = None


def _threads_allowed() -> bool:
    """Whether the halves may run in two threads: this process may use 2 cores or more,
    and ``OMP_NUM_THREADS`` (which the ensemble pool sets to 1 in its workers, one per core:
    :data:`isostat.ensemble.executors.WORKER_THREAD_VARIABLES`) does not say 1.  Either way
    the bits are the same (each half runs on one thread)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    try:
        omp = int(os.environ.get("OMP_NUM_THREADS", "0") or 0)
    except ValueError:
        omp = 0
    return cores >= 2 and omp != 1


def _run_both(a, b) -> None:
    """Run ``a()`` in a second thread and ``b()`` in this one and wait for both, or one after
    the other here where :func:`_threads_allowed` says no."""
    if not _threads_allowed():
        a()
        b()
        return
    t = threading.Thread(target=a, name="isostat-split-half")
    t.start()
    try:
        b()
    finally:
        t.join()


class SplitFactor(_Factor):
    """``K`` (2D, CSR, SPD) factorised as two halves and their interface, in two threads.

    ``positions`` (n_free, 2) are the free joints' positions in DOF order, ``period_x`` the
    period of x (or None).  Raises :class:`isostat.elastic.direct._NotPositiveDefinite` when
    a half or the interface is not numerically positive definite.
    """

    backend = "cholmod"

    def __init__(self, K: sp.csr_matrix, positions: np.ndarray,
                 period_x: float | None = None) -> None:
        super().__init__()
        self.n = K.shape[0]
        xy = np.array(positions, dtype=float)
        if period_x is not None:
            xy[:, 0] = np.mod(xy[:, 0], period_x)
        side = top_split(xy, K, None)
        ja, jb, js = (np.flatnonzero(side == k) for k in (1, 2, 3))
        if not (len(ja) and len(jb)):
            raise ValueError("the cut left a half empty")
        self.sep = _dofs(js)
        m = len(self.sep)
        self.halves = [_Half(K, xy, j, self.sep, period_x) for j in (ja, jb)]
        del xy, side, ja, jb, js        # the halves drop them once ordered
        try:
            _run_both(self.halves[0].factor, self.halves[1].factor)
            for h in self.halves:
                if h.error is not None:
                    if isinstance(h.error, _cholmod.NotPositiveDefinite):
                        raise _NotPositiveDefinite(str(h.error))
                    raise h.error
            # Sigma = G_A + G_B - K_SS, in the S order (lower triangles: all dpotrf reads)
            ha, hb = self.halves
            S, ha.G = ha.G, None
            S += hb.G
            hb.G = None
            kss = K[self.sep][:, self.sep].tocoo()
            low = kss.row >= kss.col
            np.subtract.at(S, (kss.row[low], kss.col[low]), kss.data[low])
            del kss, low
            info = _cholmod.potrf_lower(S)
            if info != 0:
                raise _NotPositiveDefinite(f"interface Schur complement not positive "
                                           f"definite (dpotrf info {info} of {m})")
        except BaseException:
            self.free()
            raise
        self.S = S
        self.separator_size = m
        self.factor_nnz = sum(h.F.stored for h in self.halves) + m * (m + 1) // 2
        self.notes.append(f"two-half CHOLMOD factorisation (separator {m} DOFs)")

    def _solve1(self, b: np.ndarray) -> np.ndarray:
        ha, hb = self.halves
        _run_both(lambda: ha.forward(b[ha.dofs]), lambda: hb.forward(b[hb.dofs]))
        r = b[self.sep] + ha.c
        r += hb.c
        _cholmod.trsv_lower(self.S, r)
        _cholmod.trsv_lower(self.S, r, trans=True)
        _run_both(lambda: ha.backward(r), lambda: hb.backward(r))
        x = np.empty(self.n)
        x[ha.dofs] = ha.x
        x[hb.dofs] = hb.x
        x[self.sep] = r
        ha.x = hb.x = None
        return x

    def solve(self, b: np.ndarray) -> np.ndarray:
        B = np.asarray(b, dtype=np.float64)
        if B.ndim == 1:
            return self._solve1(np.ascontiguousarray(B))
        return np.column_stack([self._solve1(np.ascontiguousarray(B[:, k]))
                                for k in range(B.shape[1])])

    def free(self) -> None:
        for h in getattr(self, "halves", ()):
            h.free()


#: From this many DOFs the 2D ``cholmod`` back-end (with its order, no DOF pinned) factorises
#: two halves and their interface in two threads (:func:`split_factorize`); below, one
#: factor.  By size only, so that the bits never depend on the machine's cores or load.
#: Measured (:mod:`isostat.elastic.direct`): on 2 loaded cores the split's wall time passes
#: one factor's between 300² (178 800 DOFs) and 400² (318 400).
SPLIT_MIN_DOF = 200_000


def split_factorize(K: sp.csr_matrix, positions: np.ndarray, period_x: float | None,
                    notes: list) -> _Factor | None:
    """A :class:`SplitFactor` where the bundled CHOLMOD is usable and the split works; else
    None (and why, in ``notes``): the caller factorises ``K`` in one piece as before."""
    if not _cholmod.available():
        return None
    try:
        return SplitFactor(K, positions, period_x)
    except (_NotPositiveDefinite, _cholmod.CholmodError, ValueError) as exc:
        notes.append(f"two-half factorisation not used ({exc}); one factor")
        return None
