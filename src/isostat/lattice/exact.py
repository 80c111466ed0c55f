"""Exact displacement response of isostatic networks (model §4–5).

In an isostatic network (``O_v = 0``) every unperturbed bond keeps its length,
so each free site's displacement follows from its two supports by a 2×2
solve, bottom-up, with no iteration and no round-off beyond float64's own
(with unit weights every value is a dyadic rational).  Three routes:

* :func:`displacements` — full ``(H, W)`` fields for a given network, by the
  compiled kernel (``method="numba"``), the NumPy reference (``"numpy"``) or
  exact rational arithmetic (``"exact"``).
* :func:`stream_realisation` — generation *and* propagation streamed row by
  row: configurations packed at 2 bits/site, three rows of forces and
  displacements in memory, rows rescaled by powers of two (exact) and, once a
  row's values span too many decades for one scale, a binary exponent per value,
  so that heights far beyond float64's range work; returns logarithms and per-height
  statistics.  Large lattices keep only row checkpoints of the top-down state
  (every ~sqrt(128 H) rows) and regenerate each segment for the bottom-up pass
  (the draws are counter based, so the network is the same), on the cone's columns only:
  memory O(W sqrt(H)) (:func:`stream_plan`), about 1.5x the generation work at W = H.
  Realisations of at least :data:`AUTO_THREADS_MIN_SITES` sites run on two threads by
  default (:func:`stream_threads`): the top-down pass in column halves, the cone first and
  the rest of the rows later on the second thread, which also regenerates the segments
  while the first propagates (see "Ten billion sites" in :mod:`isostat.lattice._kernels`);
  where the second thread has nothing else to do (no outside pass: ``reaction=False``), the
  per-value rows of the bottom-up pass are split between both threads too ("Two threads on
  the bottom-up pass" there).
  The result is the same, bit for bit, for any thread count and layout.

References
----------
C. F. Moukarzel (1998), §3.1 ("displacements are propagated upwards");
model §4–5.
"""

from __future__ import annotations

import math
import os
import queue
import sys
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from isostat._progress import Progress
from isostat._validate import (check_choice, check_int, check_memory, check_probability,
                                check_real)
from isostat.lattice import _kernels, _reference
from isostat.lattice.geometry import N_BOUNDARY_ROWS, SQRT3, Lattice
from isostat.lattice.network import SUPPORTS, ContactNetwork, network_keys
from isostat.lattice.perturbation import (BondStretch, BoundaryShift, Perturbation,
                                          default_perturbation)
from isostat.lattice.rational import displacements_exact

#: Engines of :func:`displacements`.
DISPLACEMENT_METHODS = ("numba", "numpy", "rational")
#: Engines of :func:`stream_realisation`.
STREAM_ENGINES = ("segmented", "previous")

__all__ = [
    "DisplacementField", "StreamResult", "HeightHistograms",
    "DISPLACEMENT_METHODS", "STREAM_ENGINES", "displacements", "stream_realisation",
    "histogram_edges", "perturbation_apex", "StreamPlan", "stream_plan", "stream_threads",
    "FULL_STORAGE_BYTES",
]

LOG10_2 = math.log10(2.0)
#: Rows are rescaled once their largest entry exceeds 2**RESCALE_LOG2: squares
#: of such values summed over 10**6 sites stay far below float64's 2**1024.
RESCALE_LOG2 = 400


@dataclass(frozen=True)
class DisplacementField:
    """Displacements of every site, shape (H, W) each (boundary rows included).

    Attributes
    ----------
    dx, dy : ndarray, shape (H, W)
        Displacement components ``δx``, ``δy`` (units of the perturbation amplitude).
    X : ndarray, shape (H, W)
        ``sqrt(3) δx``: the variable in which propagation is exact (dyadic).
    perturbation : BoundaryShift or BondStretch
    method : str
    """

    dx: np.ndarray
    dy: np.ndarray
    X: np.ndarray
    perturbation: Perturbation
    method: str

    @property
    def susceptibility_y(self) -> float:
        """``D_y = Σ δy_i²`` over free sites (model §5)."""
        return float(np.sum(self.dy[N_BOUNDARY_ROWS:] ** 2))

    @property
    def susceptibility(self) -> float:
        """``D = Σ |δ_i|²`` over free sites."""
        free = slice(N_BOUNDARY_ROWS, None)
        return float(np.sum(self.dx[free] ** 2) + np.sum(self.dy[free] ** 2))

    @property
    def is_finite(self) -> bool:
        return bool(np.isfinite(self.dx).all() and np.isfinite(self.dy).all())


def perturbation_apex(perturbation: Perturbation) -> tuple[int, int]:
    """Column and row of the apex of the perturbation's influence cone."""
    if isinstance(perturbation, BoundaryShift):
        return perturbation.i0, perturbation.row
    return perturbation.i, perturbation.r


def _kernel_args(perturbation: Perturbation, network_config: np.ndarray | None):
    if isinstance(perturbation, BoundaryShift):
        return 0, perturbation.i0, perturbation.row, perturbation.amount, 0, 0.0
    if not isinstance(perturbation, BondStretch):
        raise TypeError(f"perturbation must be BoundaryShift or BondStretch, got {perturbation!r}")
    if network_config is not None:
        c = int(network_config[perturbation.r, perturbation.i])
        if not SUPPORTS[c, perturbation.kind]:
            raise ValueError(f"bond {perturbation.kind_name} below site (i={perturbation.i}, "
                             f"r={perturbation.r}) does not exist (site configuration "
                             f"{'SLR'[c]})")
    return 1, perturbation.i, perturbation.r, 0.0, perturbation.kind, perturbation.eps


def displacements(network: ContactNetwork, perturbation: Perturbation | None = None,
                  *, method: str = "numba") -> DisplacementField:
    """Exact displacement field of an isostatic network, propagated bottom-up.

    Parameters
    ----------
    network : ContactNetwork
        Must be isostatic (no overconstrained site); use
        :mod:`isostat.elastic` otherwise.
    perturbation : BoundaryShift or BondStretch, optional
        Default: boundary site ``(W // 2, 1)`` shifted by ``(0, 1)``.
    method : {"numba", "numpy", "rational"}
        Compiled kernel, NumPy reference, or exact rational arithmetic (then
        converted to float64; only for small systems).

    Returns
    -------
    DisplacementField

    Examples
    --------
    >>> from isostat.lattice.network import generate_network
    >>> field = displacements(generate_network(8, 10, seed=3))
    >>> field.dy.shape
    (10, 8)
    """
    check_choice("method", method, DISPLACEMENT_METHODS)
    if perturbation is None:
        perturbation = default_perturbation(network.width)
    perturbation.validate(network.width, network.height)
    if not network.is_isostatic:
        raise ValueError(f"the exact engine needs an isostatic network, this one has "
                         f"{network.n_overconstrained} overconstrained sites; use "
                         f"isostat.lattice.solve.lattice_response")
    mode, ai, ar, amount, kind, eps = _kernel_args(perturbation, network.config)
    W, H = network.width, network.height
    if method == "numba":
        X = np.empty((H, W))
        Y = np.empty((H, W))
        _kernels.displace_full(network.config, W, H, mode, ai, ar, amount, kind, eps, X, Y)
    elif method == "numpy":
        X, Y = _reference.displacements(network.config, mode, ai, ar, amount, kind, eps)
    else:  # rational

        Xq, Yq = displacements_exact(network.config, W, H, mode=mode, apex_i=ai, apex_row=ar,
                                     amount=amount, bond_kind=kind, eps=eps)
        X = np.array([[float(v) for v in row] for row in Xq])
        Y = np.array([[float(v) for v in row] for row in Yq])
    return DisplacementField(X / SQRT3, Y, X, perturbation, method)


def histogram_edges(log10_min: float, log10_max: float, bins_per_decade: int) -> np.ndarray:
    """Edges (in ``log10 |δy|``) of the regular bins between the under- and overflow bins."""
    n = int(math.ceil((log10_max - log10_min) * bins_per_decade))
    return log10_min + np.arange(n + 1) / bins_per_decade


@dataclass(frozen=True)
class HeightHistograms:
    """Counts of δy over the influence-cone sites of chosen rows (model §5, ``P_h(δy)``).

    Attributes
    ----------
    heights : ndarray, shape (k,)
        ``h`` = rows above the apex.
    rows : ndarray, shape (k,)
    edges : ndarray, shape (nbins + 1,)
        Bin edges in ``log10 |δy|``; counts have ``nbins + 2`` columns (column 0 is
        the underflow ``|δy| < 10**edges[0]``, the last the overflow).
    zero, positive, negative : ndarray
        ``zero`` (k,) counts of ``δy == 0`` exactly; ``positive``/``negative``
        (k, nbins + 2) log-binned counts of ``δy > 0`` and ``δy < 0``.
    cone_sites : ndarray, shape (k,)
    """

    heights: np.ndarray
    rows: np.ndarray
    edges: np.ndarray
    zero: np.ndarray
    positive: np.ndarray
    negative: np.ndarray
    cone_sites: np.ndarray

    def merge(self, other: HeightHistograms) -> HeightHistograms:
        """Pool counts of two runs with the same rows and bins (a reducer)."""
        if not (np.array_equal(self.rows, other.rows) and np.array_equal(self.edges, other.edges)):
            raise ValueError("histograms with different rows or bins cannot be merged")
        return HeightHistograms(self.heights, self.rows, self.edges, self.zero + other.zero,
                                self.positive + other.positive, self.negative + other.negative,
                                self.cone_sites + other.cone_sites)


@dataclass(frozen=True)
class StreamResult:
    """One realisation streamed by :func:`stream_realisation` (logarithms throughout).

    Attributes
    ----------
    width, height : int
    log10_Dy, log10_D : float
        ``log10 D_y`` and ``log10 D`` (``-inf`` when nothing moved).
    row_log10_sum_dy2 : ndarray, shape (H,)
        ``log10 Σ_i δy_i²`` of each row (``-inf`` for rows that did not move).
    row_log10_max_dy : ndarray, shape (H,)
        ``log10 max_i |δy_i|`` of each row: the cutoff ``δ_M`` of one sample.
    row_cone, row_zero, row_positive : ndarray, shape (H,), int64
        Cone sites, and those with ``δy == 0`` and ``δy > 0``, per row.
    histograms : HeightHistograms or None
    boundary_reaction, total_weight : float
        Force balance of the generation pass (equal up to rounding); ``boundary_reaction``
        is ``nan`` when it was not asked for (``stream_realisation(..., reaction=False)``).
    log2_scale : int
        Largest power of two by which a row was rescaled.
    last_rows_dy : ndarray, shape (2, W)
        True ``δy`` of the two top rows where representable (``inf`` otherwise).
    seconds : float
    phase_seconds : dict or None
        Wall and CPU seconds of the parts of the segmented engine (``top_down``,
        ``regenerate``, ``bottom_up``: ``*_wall_s``, ``*_cpu_s``; CPU summed over threads;
        with the bottom-up pass on two threads also ``split_cpu_s``, the second thread's
        parts, ``split_wait_wall_s``, ``regenerate_wait_wall_s``, and the counts
        ``split_blocks`` and ``split_redone_blocks``).
    """

    width: int
    height: int
    log10_Dy: float
    log10_D: float
    row_log10_sum_dy2: np.ndarray
    row_log10_max_dy: np.ndarray
    row_cone: np.ndarray
    row_zero: np.ndarray
    row_positive: np.ndarray
    histograms: HeightHistograms | None
    boundary_reaction: float
    total_weight: float
    log2_scale: int
    last_rows_dy: np.ndarray
    seconds: float
    phase_seconds: dict | None = None

    @property
    def Dy(self) -> float:
        """``D_y`` as a float (``inf`` when it exceeds float64's range)."""
        return _pow10(self.log10_Dy)

    @property
    def D(self) -> float:
        return _pow10(self.log10_D)


def _pow10(x: float) -> float:
    if x == -math.inf:
        return 0.0
    return math.inf if x > 308.2 else 10.0 ** x


#: Rows narrower than this always run on the serial kernels, even when
#: ``stream_realisation(..., threads=N)`` asks for more: a parallel launch per
#: row of fewer sites never pays (see "Parallel strategy" in :mod:`isostat.lattice._kernels`).
PARALLEL_MIN_WIDTH = 8192


def _row_threads(width: int, threads: int | None) -> int:
    """Threads for the row-parallel kernels (1: the serial kernels, the default)."""
    # the module global is read at call time, so tests can lower the threshold (monkeypatch)
    if threads is None or threads == 1 or width < PARALLEL_MIN_WIDTH:
        return 1                # decided without touching numba's thread pool
    import numba

    return min(threads, numba.config.NUMBA_NUM_THREADS)


def _log10_sum(log2_terms: np.ndarray) -> float:
    """log10 of Σ 2**t over finite t (log-sum-exp, no overflow)."""
    t = log2_terms[np.isfinite(log2_terms)]
    if t.size == 0:
        return -math.inf
    m = t.max()
    return float((m + np.log2(np.sum(np.exp2(t - m)))) * LOG10_2)


def _check_stretched_bond_exists(packed, ai, ar, kind, perturbation) -> None:
    c = (int(packed[ar, ai >> 2]) >> (2 * (ai & 3))) & 3
    if not SUPPORTS[c, kind]:
        raise ValueError(f"bond {perturbation.kind_name} below site (i={ai}, r={ar}) does "
                         f"not exist (site configuration {'SLR'[c]})")


def _stream_outputs(H: int, W: int, n_hist: int, nb: int) -> tuple:
    """Per-row and histogram output arrays of the streaming displacement kernel."""
    sy2 = np.empty(H)
    sx2 = np.empty(H)
    ymax = np.empty(H)
    for arr in (sy2, sx2, ymax):
        arr[:N_BOUNDARY_ROWS] = -np.inf
    counts = [np.zeros(H, dtype=np.int64) for _ in range(4)]      # exponent, cone, zero, pos
    hz = np.zeros(n_hist, dtype=np.int64)
    hp = np.zeros((n_hist, nb), dtype=np.int64)
    hn = np.zeros((n_hist, nb), dtype=np.int64)
    return (sy2, sx2, ymax, *counts, hz, hp, hn, np.zeros((2, 2, W)))


#: Below this many bytes of packed configurations (2 bits per site) a realisation keeps
#: them all (one generation pass); above it, it keeps row checkpoints every
#: ``checkpoint_rows`` rows and regenerates each segment for the bottom-up pass.
FULL_STORAGE_BYTES = 256 * 2**20


#: Realisations of at least this many sites run on two threads by default (``threads=None``):
#: the checkpointed sizes (``W H / 4`` bytes of configurations beyond
#: :data:`FULL_STORAGE_BYTES`), tens of seconds of work, where a thread start is nothing and
#: one realisation is what a user waits for.  Smaller ones run on the calling thread only
#: (ensembles parallelise across samples, one thread per worker).
AUTO_THREADS_MIN_SITES = 4 * FULL_STORAGE_BYTES
#: Narrower rows generate on one thread: the column halves of the top-down pass overlap by
#: ``BLOCK_ROWS`` columns (see :func:`_generate_top_down`).
WINDOW_MIN_WIDTH = 4096
#: Rows the two column halves of the top-down pass generate between synchronisations.
BLOCK_ROWS = 512
#: Columns a regenerated cone window extends beyond the visited run of its segment's top row
#: (the cone narrows downwards as fast as the wrong values spread in from the edges).
CONE_MARGIN = 8
#: The bottom-up pass on two threads (per-value rows, see :func:`_propagate_bottom_up`):
#: None where the rows allow it and a second thread is free (the default), True the same
#: (tests), False never; the numbers are the same either way.
SPLIT_BOTTOM_UP = None
#: Rows of one block of the two-thread bottom-up pass (its threads meet once a block).
SPLIT_BLOCK_ROWS = 128
#: The shortest visited run (sites) a block of the bottom-up pass is split for.
SPLIT_MIN_RUN = 8192
#: Columns a part's window reaches past the cut beyond the half column per row that its
#: wrong edge values spread (tests narrow it to see the numbers change).
SPLIT_WINDOW_MARGIN = 8
#: Rows one step of a segment's regeneration generates while the bottom-up pass is split (the
#: second thread takes its part of a block after the step it is in: keep the steps short).
REGEN_STEP_ROWS = 64


def _available_threads() -> int:
    """Cores this process may use, capped by ``NUMBA_NUM_THREADS`` (1 in pool workers)."""
    import numba

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:              # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, int(numba.config.NUMBA_NUM_THREADS)))


def stream_threads(width: int, height: int, threads: int | None = None) -> int:
    """Threads :func:`stream_realisation` uses (1 or 2) for ``threads`` (None: automatic).

    Automatic: two for realisations of at least :data:`AUTO_THREADS_MIN_SITES` sites when
    the process may use two cores, else one.  The result never depends on it.
    """
    if threads is None:
        if int(width) * int(height) < AUTO_THREADS_MIN_SITES:
            return 1
        return min(2, _available_threads())
    return 1 if threads <= 1 else 2


@dataclass(frozen=True)
class StreamPlan:
    """How :func:`stream_realisation` lays out one realisation in memory.

    ``segment_rows`` rows of packed configurations per buffer (``buffers`` of them),
    ``segments`` segments; the top-down state is checkpointed at the top of each
    segment but the first (4 rows of doubles, ``32 (W + 2)`` bytes each checkpoint).
    ``threads`` (1 or 2) the threads it runs on.
    ``nbytes`` is the total of the arrays the engine allocates (outputs included).
    """

    width: int
    height: int
    segment_rows: int
    segments: int
    buffers: int
    nbytes: int
    threads: int = 1

    @property
    def checkpointed(self) -> bool:
        return self.segments > 1


def stream_plan(width: int, height: int, *, checkpoint_rows: int | None = None,
                threads: int | None = None) -> StreamPlan:
    """The memory layout (and its size) :func:`stream_realisation` uses, before any work.

    Automatic (``checkpoint_rows=None``): all rows at once while the packed
    configurations take at most :data:`FULL_STORAGE_BYTES`; otherwise segments of
    ``sqrt(128 (H - 2) / buffers)`` rows, which minimises checkpoints plus buffers:
    memory ``~ 2 W sqrt(32 H buffers)`` bytes, O(W sqrt(H)).  ``threads`` as in
    :func:`stream_realisation` (None: :func:`stream_threads` decides).

    >>> stream_plan(10**5, 10**5).nbytes < 2**30
    True
    """
    W, H = int(width), int(height)
    n_threads = stream_threads(W, H, threads)
    nbytes_row = (W + 3) // 4
    free = max(H - N_BOUNDARY_ROWS, 1)
    buffers = 2 if n_threads > 1 else 1
    if checkpoint_rows is None:
        if free * nbytes_row <= FULL_STORAGE_BYTES:
            K = free
        else:
            K = max(2, int(round(math.sqrt(128.0 * free / buffers))))
    else:
        K = check_int("checkpoint_rows", checkpoint_rows, minimum=2)
    K = min(K, free)
    segments = -(-free // K)
    if segments == 1:
        buffers = 1
    per_row_outputs = 8 * 8 * H
    rings = 8 * (7 + 6) * (W + 2) * buffers + 3 * (W + 8) * buffers + 32 * W
    rings += 8 * 12 * (W + 2)       # per-value exponents: EX, EY rings and the kernel's rows
    if n_threads > 1:
        # two column windows of the top-down pass (7 rows each, half the width plus margins),
        # the second copy of the shared state and the outside pass's, and the strips the
        # cone-first pass saves for it (two per block: 4 rows of values and their columns)
        rings += 8 * 7 * (W + 2 * BLOCK_ROWS + 8) + 2 * 8 * 4 * (W + 2)
        blocks = free // BLOCK_ROWS + segments + 1
        rings += blocks * 2 * (4 * 8 + 8) * (BLOCK_ROWS + 32)
        # the split bottom-up pass: each thread's three rows (values and exponents), codes
        # and sums buffers, and the second ring
        rings += 2 * (8 * 12 * (W + 2) + 2 * (W + 8) + 16 * W) + 8 * 12 * (W + 2)
    nbytes = ((segments - 1) * 32 * (W + 2) + buffers * K * nbytes_row + rings
              + per_row_outputs)
    return StreamPlan(W, H, K, segments, buffers, int(nbytes), n_threads)


def _segments(H: int, K: int) -> list[tuple[int, int]]:
    """(bottom, top) rows, inclusive, of each segment from the bottom up."""
    out = []
    b = N_BOUNDARY_ROWS
    while b < H:
        t = min(b + K, H) - 1
        out.append((b, t))
        b = t + 1
    return out


class _GenState:
    """The top-down state of one generator (forces of rows ``r + 1``, ``r + 2``) and its
    scratch rows; see :func:`isostat.lattice._kernels.stream_generate` for the layout."""

    def __init__(self, W: int, weight: float) -> None:
        self.rows = np.zeros((7, W + 2))
        self.wts = np.full(W + 2, weight)
        self.codes = np.zeros(W + 8, dtype=np.uint8)

    def checkpoint(self) -> np.ndarray:
        """What generating the next row down needs: D of the two rows above, LL/LR of one."""
        return self.rows[:4].copy()

    def restore(self, ck: np.ndarray) -> None:
        self.rows[:4] = ck


def _visit_run(W: int, r: int, apex_i: int, apex_row: int) -> tuple[int, int]:
    """(n_visit, start) of row ``r`` in the bottom-up pass (``_kernels._visit_run``)."""
    h = r - apex_row
    if h < 0:
        return 0, 0
    if h >= W - 1:
        return W, 0
    n_visit = min(h + 2, W)
    return n_visit, (apex_i - (h + 2) // 2) % W


def _add_time(timer: dict, part: str, t0: float, cpu: float) -> None:
    """Wall seconds since ``t0`` and the CPU seconds ``cpu`` of its threads, added to ``part``."""
    timer[part + "_wall_s"] = timer.get(part + "_wall_s", 0.0) + time.perf_counter() - t0
    timer[part + "_cpu_s"] = timer.get(part + "_cpu_s", 0.0) + cpu


def _generate_top_down(W, segs, keys, thr, weight, weight_disorder, buffer0, bar, pool,
                       n_threads, timer) -> tuple[dict, float]:
    """Pass 1: every row top-down; the state at the top of every segment but the lowest
    (the checkpoints) and the lowest segment's configurations in ``buffer0``.

    On two threads each generates one column half, in blocks of :data:`BLOCK_ROWS` rows
    between synchronisations, on a window reaching ``BLOCK_ROWS / 2 + 4`` columns into the
    other half (``_kernels.stream_generate_window``: the columns it keeps are the same
    numbers as one periodic row's); the two halves' exit states meet in a second copy of
    the shared state, so neither reads what the other writes within a block.
    """
    key_c, key_w = keys[0], keys[2]
    nbytes_row = (W + 3) // 4
    no_pack = np.zeros((0, nbytes_row), dtype=np.uint8)
    checkpoints = {}
    t0 = time.perf_counter()
    c0 = time.thread_time()
    # two halves only where each window (half the row and two margins) is well inside the row
    if n_threads == 1 or W < max(WINDOW_MIN_WIDTH, 4 * (BLOCK_ROWS // 2 + 4) + 8):
        gen = _GenState(W, weight)
        reaction = 0.0
        for j in range(len(segs) - 1, -1, -1):
            b, t = segs[j]
            if j > 0:
                checkpoints[j] = gen.checkpoint()
            reaction = _kernels.stream_generate(W, t, b, key_c, key_w, thr, weight,
                                                weight_disorder, gen.rows, gen.wts, gen.codes,
                                                buffer0 if j == 0 else no_pack, b, reaction)
            bar.update(t - b + 1)
        _add_time(timer, "top_down", t0, time.thread_time() - c0)
        return checkpoints, reaction
    cur = np.zeros((4, W + 2))
    nxt = np.zeros((4, W + 2))
    cpu = 0.0
    split = (W // 2) & ~3
    halves = ((0, split), (split, W))
    for j in range(len(segs) - 1, -1, -1):
        b, t = segs[j]
        if j > 0:
            checkpoints[j] = cur.copy()
        packed = buffer0 if j == 0 else no_pack
        top = t
        while top >= b:
            bot = max(b, top - BLOCK_ROWS + 1)
            margin = (top - bot + 1) // 2 + 4

            def half(q, top=top, bot=bot, margin=margin, packed=packed):
                c = time.thread_time()
                qa, qb = q
                _kernels.stream_generate_window(W, top, bot, qa - margin, qb - qa + 2 * margin,
                                                key_c, key_w, thr, weight, weight_disorder,
                                                cur, nxt, qa, qb, packed, b, qa, qb)
                return time.thread_time() - c

            other = pool.submit(half, halves[1])
            cpu += half(halves[0])
            cpu += other.result()
            for row in (2, 3):              # LL, LR: the periodic ghosts the serial kernel reads
                nxt[row, 0] = nxt[row, W]
                nxt[row, W + 1] = nxt[row, 1]
            cur, nxt = nxt, cur
            bar.update(top - bot + 1)
            top = bot - 1
    _add_time(timer, "top_down", t0, cpu)
    return checkpoints, float(_kernels.boundary_reaction(0.0, W, cur))


class _Worker:
    """A second thread running submitted tasks first and, when none is waiting, the steps
    of a background job (the outside pass of :func:`_generate_cone_first`)."""

    def __init__(self) -> None:
        self._tasks: queue.Queue = queue.Queue()
        self._filler = None
        self._filler_done = threading.Event()
        self._filler_done.set()
        self._thread = threading.Thread(target=self._loop, name="isostat-stream", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            try:
                task = self._tasks.get_nowait()
            except queue.Empty:
                step = self._filler
                if step is not None:
                    try:
                        more = step()
                    except BaseException:       # noqa: BLE001 - handed to drain()
                        more = False
                        self._filler_error = sys.exc_info()[1]
                    if not more:
                        self._filler = None
                        self._filler_done.set()
                    continue
                task = self._tasks.get()
            if task is None:
                return
            fn, args, fut = task
            try:
                fut.set_result(fn(*args))
            except BaseException as exc:         # noqa: BLE001 - re-raised by result()
                fut.set_exception(exc)

    def submit(self, fn, *args) -> Future:
        fut: Future = Future()
        self._tasks.put((fn, args, fut))
        return fut

    def set_filler(self, step) -> None:
        """``step()`` runs whenever no task waits, until it returns False."""
        self._filler_error = None
        self._filler_done.clear()
        self._filler = step
        self._tasks.put((lambda: None, (), Future()))     # wake the thread

    def drain(self) -> None:
        """Wait until the background job is done (re-raising its error)."""
        self._filler_done.wait()
        if getattr(self, "_filler_error", None) is not None:
            raise self._filler_error

    def shutdown(self) -> None:
        self._filler = None
        self._tasks.put(None)
        self._thread.join()


#: Rows of one step of the cone-first pass's outside part (see :func:`_generate_cone_first`).
OUTSIDE_STEP_ROWS = 64
#: Generate the cone first on two threads (True), never (False) or where it is estimated to
#: pay (None, :func:`_cone_first_pays`); the numbers are the same either way.
CONE_FIRST = None
#: Relative cost of one bottom-up site against one generated site (measured at 10^5 x 10^5:
#: ~8 against ~3.5 ns; only the ratio is used, to choose the top-down pass's layout).
BOTTOM_UP_OVER_GENERATION = 2.3


def _blocks(segs: list) -> list[tuple[int, int, int]]:
    """``(segment, top, bottom)`` rows top-down: every segment in near-equal blocks of at most
    :data:`BLOCK_ROWS` rows (equal blocks keep the cone windows' margins small)."""
    out = []
    for j in range(len(segs) - 1, -1, -1):
        b, t = segs[j]
        n_rows = t - b + 1
        nb = -(-n_rows // BLOCK_ROWS)
        top = t
        for k in range(nb):
            rows = n_rows // nb + (1 if k < n_rows % nb else 0)
            out.append((j, top, top - rows + 1))
            top -= rows
    return out


def _cone_layout(W: int, blocks: list, ai: int, ar: int) -> list[dict]:
    """Per block (top-down): its rows, margin ``m``, whether it is generated whole (``full``)
    and else the columns ``[ai + L, ai + R)`` (unwrapped) the cone pass keeps: the visited
    run of its top row and ``E`` columns each side, ``E`` growing upwards fast enough that
    every block's windows lie inside what the block above kept (the cone narrows downwards
    as fast as wrong values spread in from a window's edges, so a fixed margin would not do).
    """
    out = []
    for j, top, bot in blocks:
        h = top - ar
        if h >= W - 1:
            left, right = 0, W                  # placeholder: whole rows
        elif h < 0:
            left, right = -1, 1                 # below the apex: the apex's own run
        else:
            left = -((h + 2) // 2)
            right = left + min(h + 2, W)
        out.append({"segment": j, "top": top, "bot": bot, "rows": top - bot + 1,
                    "m": (top - bot + 1) // 2 + 4, "left": left, "right": right,
                    "whole": h >= W - 1})
    # E from the lowest block up: E_i >= E_(i-1) + m_(i-1) - (how far the run narrowed)
    E = 16
    full = False
    for k in range(len(out) - 1, -1, -1):
        blk = out[k]
        if k < len(out) - 1:
            below = out[k + 1]
            shrink = min(below["left"] - blk["left"], blk["right"] - below["right"])
            E = E + max(4, below["m"] - shrink + 2)
        blk["E"] = E
        blk["L"] = blk["left"] - E
        blk["R"] = blk["right"] + E
        full = full or blk["whole"] or (blk["R"] - blk["L"]) + 2 * blk["m"] + 16 >= W
        blk["full"] = full
    return out


def _cone_first_pays(W: int, H: int, layout: list, cone_sites: float, *,
                     outside: bool = True) -> bool:
    """Whether generating the cone first (both threads) and the rest during the bottom-up
    pass (the second thread; ``outside=False``: not at all) is estimated faster than both
    threads on every row."""
    g, d = 1.0, BOTTOM_UP_OVER_GENERATION
    cone_work = sum(b["rows"] * (W if b["full"] else b["R"] - b["L"] + 4 * b["m"])
                    for b in layout)
    outside = outside * sum(b["rows"] * (W - (b["R"] - b["L"]) + 2 * b["m"])
                            for b in layout if not b["full"])
    plain = 0.5 * g * W * H + max(d * cone_sites, g * cone_sites)
    first = 0.5 * g * cone_work + max(d * cone_sites, g * cone_sites + g * outside)
    return first < plain


def _generate_cone_first(W, segs, layout, keys, thr, weight, weight_disorder, ai, bar,
                         worker, timer, outside: bool = True):
    """Pass 1 on two threads, the cone first: each block of rows is generated by both
    threads on halves of the columns the bottom-up pass needs (the cone and its margins,
    ``_cone_layout``; whole rows where the cone spans them), which is all the checkpoints
    must hold; the rest of every row, needed only for the boundary reaction, is generated
    later by the second thread between its regenerations (``outside_step``), from strips of
    the cone's state saved at every block.  Returns the checkpoints (the lowest segment's
    too: it is regenerated like the others), the outside pass's step function and a function
    giving the boundary reaction once it is done.  ``outside=False``: no strips are saved
    (the caller never runs the outside pass)."""
    key_c, key_w = keys[0], keys[2]
    no_pack = np.zeros((0, (W + 3) // 4), dtype=np.uint8)
    checkpoints = {}
    cur = np.zeros((4, W + 2))
    nxt = np.zeros((4, W + 2))
    ost = np.zeros((4, W + 2))          # the outside pass's own state
    strips = {}                          # block index -> [(columns, values), ...]
    t0 = time.perf_counter()
    cpu = 0.0
    seg_of_prev = None
    first_cone = next((k for k, b in enumerate(layout) if not b["full"]), None)
    for k, blk in enumerate(layout):
        j, top, bot, m = blk["segment"], blk["top"], blk["bot"], blk["m"]
        if j != seg_of_prev:
            checkpoints[j] = cur.copy()
            seg_of_prev = j
        if k == first_cone:
            ost[:] = cur                 # the outside pass starts from whole rows
        if blk["full"]:
            split = W // 2
            halves = ((0, split), (split, W))
        else:
            a, b = ai + blk["L"], ai + blk["R"]
            split = (a + b) // 2
            halves = ((a, split), (split, b))

        def half(q, top=top, bot=bot, m=m):
            c = time.thread_time()
            qa, qb = q
            _kernels.stream_generate_window(W, top, bot, qa - m, qb - qa + 2 * m, key_c, key_w,
                                            thr, weight, weight_disorder, cur, nxt, qa, qb,
                                            no_pack, 0, 0, 0)
            return time.thread_time() - c

        other = worker.submit(half, halves[1])
        cpu += half(halves[0])
        cpu += other.result()
        # the exit state: whole rows after a full block, else valid on the kept columns
        # (the rest is stale and never read: the next block's windows lie inside them)
        cur, nxt = nxt, cur
        for row in (2, 3):                  # LL, LR: the periodic ghosts the serial kernel reads
            cur[row, 0] = cur[row, W]
            cur[row, W + 1] = cur[row, 1]
        if outside and k + 1 < len(layout) and not layout[k + 1]["full"] and not blk["full"]:
            nb_ = layout[k + 1]
            mm = nb_["m"]
            pieces = []
            for lo, hi in ((ai + nb_["R"] - mm, ai + blk["R"]),
                           (ai + blk["L"], ai + nb_["L"] + mm)):
                cols = (np.arange(lo, hi) % W) + 1
                pieces.append((cols, cur[:4, cols].copy()))
            strips[k + 1] = pieces
        bar.update(top - bot + 1)
    _add_time(timer, "top_down", t0, cpu)

    # The outside pass in steps of at most OUTSIDE_STEP_ROWS rows (a regeneration the first
    # thread waits for starts after the current step: keep the steps short).  Within a block
    # every step writes back its whole window: the values near the window's edges are wrong
    # but spread inwards no faster than in one call over the block, so the block's kept
    # columns (everything but the cone's) come out the same.
    steps = []
    for k, blk in enumerate(layout):
        if blk["full"]:
            continue
        top = blk["top"]
        while top >= blk["bot"]:
            bot = max(blk["bot"], top - OUTSIDE_STEP_ROWS + 1)
            steps.append((k, top, bot, top == blk["top"]))
            top = bot - 1
    pos = [0]

    def outside_step() -> bool:
        if pos[0] >= len(steps):
            return False
        c = time.thread_time()
        t1 = time.perf_counter()
        k, top, bot, first = steps[pos[0]]
        blk = layout[k]
        if first:
            for cols, vals in strips.pop(k, ()):
                ost[:, cols] = vals
        m = blk["m"]
        a, b = ai + blk["R"] - m, ai + blk["L"] + W + m
        _kernels.stream_generate_window(W, top, bot, a, b - a, key_c, key_w, thr, weight,
                                        weight_disorder, ost, ost, a, b, no_pack, 0, 0, 0)
        pos[0] += 1
        _add_time(timer, "outside", t1, time.thread_time() - c)
        return pos[0] < len(steps)

    def reaction() -> float:
        final = ost.copy() if steps else cur
        if steps:
            last = layout[steps[-1][0]]
            cols = (np.arange(ai + last["L"], ai + last["R"]) % W) + 1
            final[:, cols] = cur[:, cols]
        return float(_kernels.boundary_reaction(0.0, W, final))

    return checkpoints, outside_step, reaction


def _run_stream(W, H, keys, p_sym, weight, weight_disorder, perturbation, kargs, rescale_log2,
                rows, edges0, bins_per_decade, outputs, plan: StreamPlan, progress: bool,
                per_value: bool = False, timer: dict | None = None,
                reaction: bool = True) -> float:
    """Generation (with checkpoints) and the bottom-up pass, segment by segment.

    Pass 1 generates every row top-down, keeping the state at the top of each segment
    and the configurations of the lowest segment (:func:`_generate_top_down`; on two
    threads, column halves); pass 2 goes up segment by segment, regenerating each from its
    checkpoint (counter-based draws: the same network) and propagating the displacements
    through it.  A segment is regenerated only on the columns its visited runs need (the
    top row's run and :data:`CONE_MARGIN`; the whole row once the run spans it).  With two
    threads the next segment is regenerated on the second thread while this one is
    propagated.  ``timer`` (optional) receives the seconds of each part.  ``reaction=False``:
    the cone-first layout skips the rest of the rows (the returned reaction is then
    meaningless; the caller drops it).
    """
    timer = {} if timer is None else timer
    thr = _kernels.s_threshold(p_sym)
    K = plan.segment_rows
    segs = _segments(H, K)
    nbytes_row = (W + 3) // 4
    ai, ar = kargs[1], kargs[2]
    buffers = [np.zeros((K, nbytes_row), dtype=np.uint8) for _ in range(plan.buffers)]
    layout = None
    if (plan.threads > 1 and len(segs) > 1
            and W >= max(WINDOW_MIN_WIDTH, 4 * (BLOCK_ROWS // 2 + 4) + 8)):
        layout = _cone_layout(W, _blocks(segs), ai, ar)
        h = np.arange(N_BOUNDARY_ROWS, H) - ar
        cone_sites = float(np.where(h < 0, 0, np.minimum(h + 2, W)).sum())
        choice = CONE_FIRST if CONE_FIRST is not None else _cone_first_pays(
            W, H, layout, cone_sites, outside=reaction)
        if not choice:
            layout = None
    total_rows = 2 * (H - N_BOUNDARY_ROWS) + sum(t - b + 1 for b, t in segs[1:])
    if layout is not None:
        total_rows += segs[0][1] - segs[0][0] + 1          # the lowest segment regenerated too
    bar = Progress(total_rows, "rows", enabled=progress)
    worker = _Worker() if plan.threads > 1 else None
    try:
        with bar:
            if layout is None:
                checkpoints, value = _generate_top_down(W, segs, keys, thr, weight,
                                                           weight_disorder, buffers[0], bar,
                                                           worker, plan.threads, timer)
            else:
                checkpoints, outside_step, reaction_of = _generate_cone_first(
                    W, segs, layout, keys, thr, weight, weight_disorder, ai, bar, worker,
                    timer, outside=reaction)
                if reaction:
                    worker.set_filler(outside_step)
            # the bottom-up pass may take the second thread too where it has no other job
            # (the outside pass of the cone-first layout is one)
            _propagate_bottom_up(W, H, segs, checkpoints, keys, thr, weight, weight_disorder,
                                 perturbation, kargs, rescale_log2, rows, edges0,
                                 bins_per_decade, outputs, buffers, bar, worker, per_value,
                                 timer, split=layout is None or not reaction)
            if layout is not None and reaction:
                t0 = time.perf_counter()
                worker.drain()
                timer["outside_wait_wall_s"] = time.perf_counter() - t0
                value = reaction_of()
            elif layout is not None:
                value = math.nan
    finally:
        if worker is not None:
            worker.shutdown()
    return value


class _PartBuffers:
    """One thread's rows and outputs for :func:`_kernels.stream_displace_part`."""

    def __init__(self, W: int, n_hist: int, nb: int, T: int) -> None:
        self.frows = np.zeros((6, W + 2))
        self.erows = np.full((6, W + 2), _kernels._NEG_EXP, dtype=np.int64)
        self.codes = np.zeros(W + 8, dtype=np.uint8)
        self.codes_next = np.zeros(W + 8, dtype=np.uint8)
        self.sx = np.zeros(W + 8)
        self.sy = np.zeros(W + 8)
        self.hz = np.zeros(n_hist, dtype=np.int64)
        self.hp = np.zeros((n_hist, nb), dtype=np.int64)
        self.hn = np.zeros((n_hist, nb), dtype=np.int64)
        self.vmax = np.zeros(T)
        self.ymax = np.zeros(T)
        self.gmax = np.zeros(T, dtype=np.int64)
        self.counts = np.zeros((T, 3), dtype=np.int64)
        self.chunks = np.zeros((T, W // _kernels.CHUNK + 2, 2))
        self.nchunks = np.zeros(T, dtype=np.int64)


class _Regeneration:
    """A segment's regeneration in steps of :data:`REGEN_STEP_ROWS` rows (the background job
    of the second thread while the bottom-up pass is split); ``step()`` returns whether
    rows remain.  The same configurations as one call: a window's wrong edge values spread
    inwards no faster in steps (each writes its whole window back) than in one call."""

    def __init__(self, run_rows) -> None:
        self._run_rows = run_rows
        self.rows_left = 0
        self.cpu = 0.0
        self.rows_done = 0

    def start(self, top: int, bottom: int) -> None:
        self.top, self.bottom = top, bottom
        self.rows_left = top - bottom + 1

    def step(self) -> bool:
        if self.rows_left <= 0:
            return False
        c = time.thread_time()
        top = self.bottom + self.rows_left - 1
        bot = max(self.bottom, top - REGEN_STEP_ROWS + 1)
        self._run_rows(top, bot)
        self.rows_left -= top - bot + 1
        self.rows_done += top - bot + 1
        self.cpu += time.thread_time() - c
        return self.rows_left > 0


def _propagate_bottom_up(W, H, segs, checkpoints, keys, thr, weight, weight_disorder,
                         perturbation, kargs, rescale_log2, rows, edges0, bins_per_decade,
                         outputs, buffers, bar, pool, per_value, timer,
                         split: bool = False) -> None:
    """Pass 2 of :func:`_run_stream`: segments regenerated and propagated bottom-up.

    One thread propagates while the second (``pool``) regenerates the next segment.  With
    ``split`` (a second thread with nothing else to do), the per-value rows also go in
    blocks of :data:`SPLIT_BLOCK_ROWS` rows whose visited runs are cut in two, one part
    per thread (:func:`_displace_split_block`), the second thread's part sized so that it
    still regenerates the next segment in time; the numbers are the same.
    """
    mode, ai, ar, amount, kind, eps = kargs
    sy2, sx2, ymax, expo, cone, zero, pos, hz, hp, hn, last = outputs
    key_c, key_w = keys[0], keys[2]
    X = np.zeros((3, W + 2))
    Y = np.zeros((3, W + 2))
    # per-value exponents, used once the rows need them (the kernel starts row-scaled)
    EX = np.full((3, W + 2), _kernels._NEG_EXP, dtype=np.int64)
    EY = EX.copy()
    if mode == _kernels.MODE_BOUNDARY_SHIFT:
        Y[ar % 3, ai + 1] = amount
        if per_value and amount != 0.0:
            m, k = math.frexp(amount)            # mantissa in [1, 2) and exponent
            Y[ar % 3, ai + 1] = 2.0 * m
            EY[ar % 3, ai + 1] = k - 1
        for a in (Y, EY):
            a[ar % 3, 0] = a[ar % 3, W]
            a[ar % 3, W + 1] = a[ar % 3, 1]
    ring = [X, Y, EX, EY]
    exps = np.zeros(3, dtype=np.int64)
    dcodes = np.zeros(W + 8, dtype=np.uint8)
    hist_state = np.zeros(2, dtype=np.int64)      # next histogram row; per-value flag
    hist_state[1] = int(per_value)
    sx_buf = np.zeros(W)
    sy_buf = np.zeros(W)
    split = split and pool is not None and SPLIT_BOTTOM_UP is not False
    T = SPLIT_BLOCK_ROWS
    if split:
        nb = hp.shape[1]
        parts = (_PartBuffers(W, len(rows), nb, T), _PartBuffers(W, len(rows), nb, T))
        nring = [np.zeros((3, W + 2)), np.zeros((3, W + 2)),
                 np.full((3, W + 2), _kernels._NEG_EXP, dtype=np.int64),
                 np.full((3, W + 2), _kernels._NEG_EXP, dtype=np.int64)]
        hist_rows = np.asarray(rows, dtype=np.int64)
    share = {"b": 0.2, "block_cpu": None}        # the second thread's share of a split run

    def regeneration_rows(j, buf):
        """A function generating rows top .. bot of segment ``j`` (downwards, in order)."""
        b, t = segs[j]
        ck = checkpoints.pop(j)
        n_visit, start = _visit_run(W, t, ai, ar)
        n = n_visit + 2 * CONE_MARGIN
        if n_visit == 0:
            return lambda top, bot: None    # the segment lies below the apex: no code is read
        if n < W - 2 * CONE_MARGIN:
            # the cone's columns only (the window's wrong edge values stay outside every run)
            w0 = start - CONE_MARGIN
            state = ck

            def run_rows(top, bot):
                _kernels.stream_generate_window(W, top, bot, w0, n, key_c, key_w, thr, weight,
                                                weight_disorder, state, state, w0, w0 + n,
                                                buf, b, start & ~3, start + n_visit)
            return run_rows
        gen = _GenState(W, weight)
        gen.restore(ck)

        def run_rows(top, bot):
            _kernels.stream_generate(W, top, bot, key_c, key_w, thr, weight, weight_disorder,
                                     gen.rows, gen.wts, gen.codes, buf, b, 0.0)
        return run_rows

    def regenerate(j, buf):
        t0 = time.perf_counter()
        c0 = time.thread_time()
        b, t = segs[j]
        regeneration_rows(j, buf)(t, b)
        bar.update(t - b + 1)
        _add_time(timer, "regenerate", t0, time.thread_time() - c0)

    def serial_rows(r_lo, r_hi, buf, b):
        X, Y, EX, EY = ring
        _kernels.stream_displace(W, H, r_lo, r_hi, buf, b, mode, ai, ar, kind, eps,
                                 rescale_log2, rows, edges0, bins_per_decade, X, Y, EX, EY,
                                 exps, dcodes, hist_state, sy2, sx2, ymax, expo, cone, zero, pos,
                                 hz, hp, hn, last, sx_buf, sy_buf)

    def displace(j, buf, regen=None):
        t0 = time.perf_counter()
        c0 = time.thread_time()
        b, t = segs[j]
        if mode == 1 and b <= ar <= t:
            _check_stretched_bond_exists(buf, ai, ar - b, kind, perturbation)
        if not split or not hist_state[1]:
            serial_rows(b, t, buf, b)
        else:
            r = b
            while r <= t:
                r_hi = min(t, r + T - 1)
                if not _displace_split_block(W, H, r, r_hi, buf, b, kargs, ring, nring, parts,
                                             exps, hist_state, hist_rows, edges0,
                                             bins_per_decade, rescale_log2, outputs, pool,
                                             share, regen, t - r_hi, timer):
                    serial_rows(r, r_hi, buf, b)
                r = r_hi + 1
        bar.update(t - b + 1)
        _add_time(timer, "bottom_up", t0, time.thread_time() - c0)

    if len(buffers) == 1:
        for j in range(len(segs)):
            if j in checkpoints:
                regenerate(j, buffers[0])
            displace(j, buffers[0])
        return
    if 0 in checkpoints:
        regenerate(0, buffers[0])       # the cone-first pass kept no configurations
    if not split:
        pending = None
        for j in range(len(segs)):
            buf = buffers[j % 2]
            if pending is not None:
                pending.result()
            pending = (pool.submit(regenerate, j + 1, buffers[(j + 1) % 2])
                       if j + 1 < len(segs) else None)
            displace(j, buf)
        if pending is not None:
            pending.result()
        return
    # split: the next segment's regeneration is the second thread's background job, in
    # steps, and its parts of the blocks come first
    regen = None
    for j in range(len(segs)):
        if regen is not None:
            t0 = time.perf_counter()
            pool.drain()
            _add_time(timer, "regenerate_wait", t0, 0.0)
            _add_time(timer, "regenerate", t0, regen.cpu)
            bar.update(regen.rows_done)
            if regen.rows_done:
                share["regen_row_cpu"] = regen.cpu / regen.rows_done
            regen = None
        if j + 1 < len(segs):
            b1, t1 = segs[j + 1]
            regen = _Regeneration(regeneration_rows(j + 1, buffers[(j + 1) % 2]))
            regen.start(t1, b1)
            pool.set_filler(regen.step)
        displace(j, buffers[j % 2], regen)
    if regen is not None:
        pool.drain()


def _displace_split_block(W, H, r_lo, r_hi, buf, prow0, kargs, ring, nring, parts, exps,
                          hist_state, hist_rows, edges0, bins_per_decade, rescale_log2,
                          outputs, pool, share, regen, rows_after, timer) -> bool:
    """Rows ``r_lo .. r_hi`` of the per-value bottom-up pass on two threads, if they allow it
    (else False, and nothing is done).

    The visited run of every row is cut at one visit position ``k_s`` (a multiple of the
    sums' :data:`_kernels.CHUNK`): the first thread counts ``[0, k_s)``, the second the rest,
    each computing its sites on a window of columns that reaches ``SPLIT_BLOCK_ROWS / 2 + 8``
    columns past the cut (the wrong values near a window's inner edge spread half a column a
    row and never reach what it counts or keeps).  Both form the rows' values in the row
    scale at the block's start; if a row would have been rescaled (rare: once in thousands of
    rows), the block is redone on one thread by :func:`_kernels.stream_displace`, which does
    so.  Otherwise the row statistics are joined in visit order and the two rings of exit
    columns become the state: the same bits as one thread.
    """
    mode, ai, ar, amount, kind, eps = kargs
    sy2, sx2, ymax, expo, cone, zero, pos, hz, hp, hn, last = outputs
    T = r_hi - r_lo + 1
    h_lo, h_hi = r_lo - ar, r_hi - ar
    if (T < 2 or h_lo < 2 or (mode == _kernels.MODE_BOND_STRETCH and r_lo <= ar)
            or r_hi >= H - 2):
        return False
    n_lo, n_hi = min(h_lo + 2, W), min(h_hi + 2, W)
    if n_lo < SPLIT_MIN_RUN or n_hi + 2 * T + 64 >= W:
        return False
    CH = _kernels.CHUNK
    # the second thread's share: enough left over to regenerate the next segment in time
    fb = 0.5
    if regen is not None and regen.rows_left > 0 and share["block_cpu"]:
        per_row = (regen.cpu / regen.rows_done if regen.rows_done
                   else share.get("regen_row_cpu", 0.0))
        need = regen.rows_left * per_row
        blocks_left = 1 + rows_after / T
        fb = 0.5 * (1.0 - need / (blocks_left * share["block_cpu"]))
    elif regen is not None and regen.rows_left > 0:
        fb = share["b"]
    fb = min(0.5, max(0.05, fb))
    k_s = CH * min(max(1, int(round((1.0 - fb) * n_lo / CH))), n_lo // CH - 1)
    s_lo = ai - (h_lo + 2) // 2
    s_hi = ai - (h_hi + 2) // 2
    e_ref = int(max(exps[(r_lo - 1) % 3], exps[(r_lo - 2) % 3]))
    n_hist = len(hist_rows)
    hist_first = int(hist_state[0])
    X, Y, EX, EY = ring
    nX, nY, nEX, nEY = nring
    pa, pb = parts
    # (window, counted visit positions, exit columns, buffers) of each part; the run's outer
    # ends lie inside the windows (beyond them every value is 0, and so is what the window's
    # rows read there), its inner ends half a column per row of the block (and a margin)
    # further from the cut than anything the part counts or keeps
    m = SPLIT_WINDOW_MARGIN
    windows = ((s_hi - 4, s_lo + k_s + T // 2 + m, 0, k_s, s_hi - 4, s_hi + k_s, pa),
               (s_lo + k_s - T - m, s_hi + n_hi + 4, k_s, -1, s_hi + k_s, s_hi + n_hi + 4, pb))

    def part(w):
        c = time.thread_time()
        w_lo, w_hi, k_lo, k_hi, own_lo, own_hi, q = w
        _kernels.stream_displace_part(
            W, r_lo, r_hi, buf, prow0, ai, ar, X, Y, EX, EY, e_ref, w_lo, w_hi, k_lo, k_hi,
            own_lo, own_hi, nX, nY, nEX, nEY, q.frows, q.erows, q.codes, q.codes_next, q.sx,
            q.sy, hist_rows, hist_first, edges0, bins_per_decade, q.hz, q.hp, q.hn, q.vmax,
            q.ymax, q.gmax, q.counts, q.chunks, q.nchunks)
        return time.thread_time() - c

    other = pool.submit(part, windows[1])
    cpu_a = part(windows[0])
    t0 = time.perf_counter()
    cpu_b = other.result()
    _add_time(timer, "split_wait", t0, 0.0)
    timer["split_cpu_s"] = timer.get("split_cpu_s", 0.0) + cpu_b    # the second thread's part
    share["block_cpu"] = cpu_a + cpu_b      # a whole block's CPU, for the next share
    in_block = [k for k in range(hist_first, n_hist) if r_lo <= hist_rows[k] <= r_hi]
    event = _kernels.stream_combine_parts(
        r_lo, r_hi, e_ref, rescale_log2, pa.vmax, pb.vmax, pa.ymax, pb.ymax, pa.gmax, pb.gmax,
        pa.counts, pb.counts, pa.chunks, pa.nchunks, pb.chunks, pb.nchunks, sy2, sx2, ymax,
        expo, cone, zero, pos)
    for k in in_block:
        if event < 0:
            hz[k] += pa.hz[k] + pb.hz[k]
            hp[k] += pa.hp[k] + pb.hp[k]
            hn[k] += pa.hn[k] + pb.hn[k]
        for q in parts:
            q.hz[k] = 0
            q.hp[k] = 0
            q.hn[k] = 0
    if event >= 0:
        timer["split_redone_blocks"] = timer.get("split_redone_blocks", 0) + 1
        return False                        # the caller redoes the block on one thread
    timer["split_blocks"] = timer.get("split_blocks", 0) + 1
    for a in nring:
        a[:, 0] = a[:, W]
        a[:, W + 1] = a[:, 1]
    new_ring, old_ring = list(nring), list(ring)
    ring[:] = new_ring
    nring[:] = old_ring
    exps[r_hi % 3] = e_ref
    exps[(r_hi - 1) % 3] = e_ref
    hist_state[0] = hist_first + len(in_block)
    return True


def _run_previous(W, H, keys, p_sym, weight, weight_disorder, perturbation, kargs, rescale_log2,
                  rows, edges0, bins_per_decade, outputs, threads) -> float:
    """The 0.1 engine: all packed configurations, then one bottom-up pass (the baseline)."""
    mode, ai, ar, amount, kind, eps = kargs
    sy2, sx2, ymax, expo, cone, zero, pos, hz, hp, hn, last = outputs
    packed = np.empty((H, (W + 3) // 4), dtype=np.uint8)
    packed[:N_BOUNDARY_ROWS] = 0
    n_threads = _row_threads(W, threads)
    if n_threads > 1:
        import numba

        threads_before = numba.get_num_threads()
        numba.set_num_threads(n_threads)
        generate, displace = _kernels.generate_packed_parallel, _kernels.displace_stream_parallel
    else:
        generate, displace = _kernels.generate_packed, _kernels.displace_stream
    try:
        reaction = generate(W, H, keys[0], keys[2], p_sym, weight, weight_disorder, packed)
        if mode == 1:
            _check_stretched_bond_exists(packed, ai, ar, kind, perturbation)
        displace(packed, W, H, mode, ai, ar, amount, kind, eps, rescale_log2, rows, edges0,
                 bins_per_decade, sy2, sx2, ymax, expo, cone, zero, pos, hz, hp, hn, last)
    finally:
        if n_threads > 1:
            numba.set_num_threads(threads_before)
    return reaction


def stream_realisation(width: int, height: int, *, p_sym: float = 0.5, weight: float = 1.0,
                       weight_disorder: float = 0.0, seed=0,
                       perturbation: Perturbation | None = None,
                       hist_heights=(), hist_log10_min: float = -20.0,
                       hist_log10_max: float | None = None, bins_per_decade: int = 4,
                       rescale_log2: int = RESCALE_LOG2,
                       threads: int | None = None, checkpoint_rows: int | None = None,
                       progress: bool = False, engine: str = "segmented",
                       per_value: bool = False, reaction: bool = True) -> StreamResult:
    """Generate an isostatic network and propagate a perturbation, streaming (O_v = 0).

    Memory: the packed configurations (``ceil(W/4)`` bytes per row) of all rows
    while they fit in :data:`FULL_STORAGE_BYTES`, else O(W sqrt(H)): row
    checkpoints of the top-down state every ``checkpoint_rows`` rows, and one
    segment's configurations at a time, regenerated for the bottom-up pass
    (:func:`stream_plan` gives the layout and its size).  The result is the
    same, bit for bit, for every layout and thread count, and the network is
    identical to ``generate_network(width, height, seed=seed, p_sym=p_sym, ...)``
    (same random streams), so results can be cross-checked.

    Parameters
    ----------
    width, height : int
        ``W >= 2``, ``H >= 3``.
    p_sym, weight, weight_disorder, seed
        As in :func:`isostat.lattice.network.generate_network`.
    perturbation : BoundaryShift or BondStretch, optional
        Default: the paper's boundary shift at ``(W // 2, 1)``.  A bond stretch
        must name an existing bond; its existence is only known after
        generation, so a missing bond raises ``ValueError`` then.
    hist_heights : sequence of int
        Heights ``h`` above the apex at which to histogram ``log10 |δy|``.
    hist_log10_min, hist_log10_max, bins_per_decade
        Histogram range and resolution (default max: ``max(40, 0.03 H)``).
    rescale_log2 : int
        Rows are rescaled by a power of two when they exceed ``2**rescale_log2``
        (tests lower it to exercise rescaling on small systems).
    threads : int, optional
        ``threads >= 2``: two threads (more are not used).  The top-down pass generates
        two column halves side by side (rows at least :data:`WINDOW_MIN_WIDTH` wide) and
        the bottom-up pass regenerates the next segment on the second thread while this
        one is propagated.  ``None`` (the default): :func:`stream_threads` decides, two
        threads for realisations of at least :data:`AUTO_THREADS_MIN_SITES` sites when the
        process may use two cores (``NUMBA_NUM_THREADS`` is 1 in the ensemble pool's
        workers, which parallelise across samples instead), else the calling thread only
        (no thread pool is started).  The result is identical for any value.
    checkpoint_rows : int, optional
        Rows per segment (``>= 2``); default automatic (see :func:`stream_plan`).
        ``checkpoint_rows >= height`` keeps every row's configurations.
    progress : bool
        A progress line (rows generated and propagated) on stderr.
    engine : {"segmented", "previous"}
        ``"previous"``: the engine of isostat 0.1 (every row's configurations kept,
        kernels not vectorised; ``threads`` then selects its row-parallel kernels
        for rows of at least :data:`PARALLEL_MIN_WIDTH` sites).  Kept as the
        benchmarks' baseline and to check, bit for bit, that the default engine
        computes the same numbers.
    per_value : bool
        Hold the rows with per-value exponents from the first row on (the default switches
        to them only where a row's spread needs it): the same numbers, slower; for tests
        and the benchmarks of that path.
    reaction : bool
        Compute the boundary reaction, the force-balance check of the generation pass (the
        default).  ``False`` (the ensembles of :mod:`isostat.lattice.observables`, which never
        read it): ``boundary_reaction`` is ``nan``, and where the cone is generated first the
        rest of every row, which only the reaction needs, is not generated at all (at
        10^5 x 10^5 a sixth of the CPU time).  Every other output is the same, bit for bit.

    Returns
    -------
    StreamResult

    Notes
    -----
    Rows are held in one float64 scale each (a power of two) while their values span few
    enough decades, then with a binary exponent per value (int64): no value is lost to the
    exponent range at any height, and the results are those of float64 arithmetic with an
    unbounded exponent (see "Heights beyond one float64 scale per row" in
    :mod:`isostat.lattice._kernels`).  ``engine="previous"`` keeps one scale per row
    throughout: there a value ``2**-1074`` below its row's largest underflows to zero
    (rows spanning more than ~10**320, h beyond ~2.5 × 10^4 at W = H).
    """
    lattice = Lattice(width, height)
    W, H = lattice.width, lattice.height
    check_choice("engine", engine, STREAM_ENGINES)
    p_sym = check_probability("p_sym", p_sym)
    weight = check_real("weight", weight, minimum=0.0, strict_minimum=True)
    weight_disorder = check_real("weight_disorder", weight_disorder, minimum=0.0, maximum=1.0)
    if weight_disorder >= 1.0:
        raise ValueError(f"weight_disorder must be in [0, 1), got {weight_disorder}")
    bins_per_decade = check_int("bins_per_decade", bins_per_decade, minimum=1)
    rescale_log2 = check_int("rescale_log2", rescale_log2, minimum=2, maximum=480)
    if threads is not None:
        threads = check_int("threads", threads, minimum=1)
    if perturbation is None:
        perturbation = default_perturbation(W)
    perturbation.validate(W, H)
    mode, ai, ar, amount, kind, eps = _kernel_args(perturbation, None)
    heights = np.array(sorted({check_int("hist_heights", h, minimum=0) for h in hist_heights}),
                       dtype=np.int64)
    rows = heights + ar
    if rows.size and (rows.min() < N_BOUNDARY_ROWS or rows.max() >= H):
        raise ValueError(f"hist_heights must put rows in [{N_BOUNDARY_ROWS}, {H - 1}] "
                         f"(h in [{N_BOUNDARY_ROWS - ar}, {H - 1 - ar}]), got {heights.tolist()}")
    if hist_log10_max is None:
        hist_log10_max = max(40.0, 0.03 * H)
    edges = histogram_edges(hist_log10_min, hist_log10_max, bins_per_decade)
    nb = len(edges) + 1

    if engine == "previous":
        plan = StreamPlan(W, H, H - N_BOUNDARY_ROWS, 1, 1, H * ((W + 3) // 4) + 200 * W)
    else:
        plan = stream_plan(W, H, checkpoint_rows=checkpoint_rows, threads=threads)
    check_memory(plan.nbytes, f"a {W} x {H} streamed realisation")

    t0 = time.perf_counter()
    timer = {} if engine != "previous" else None
    keys = [np.uint64(k) for k in network_keys(seed)]
    outputs = _stream_outputs(H, W, len(rows), nb)
    kargs = (mode, ai, ar, amount, kind, eps)
    if engine == "previous":
        balance = _run_previous(W, H, keys, p_sym, weight, weight_disorder, perturbation, kargs,
                                 rescale_log2, rows, float(edges[0]), bins_per_decade, outputs,
                                 threads)
    else:
        balance = _run_stream(W, H, keys, p_sym, weight, weight_disorder, perturbation, kargs,
                               rescale_log2, rows, float(edges[0]), bins_per_decade, outputs,
                               plan, progress, bool(per_value), timer, bool(reaction))
    sy2, sx2, ymax, expo, cone, zero, pos, hz, hp, hn, last = outputs
    seconds = time.perf_counter() - t0
    # D = Σ (δx² + δy²) with δx = X / sqrt(3): log2 of the x part gets - log2(3).
    log10_Dy = _log10_sum(sy2[N_BOUNDARY_ROWS:])
    log10_D = _log10_sum(np.concatenate([sy2[N_BOUNDARY_ROWS:],
                                         sx2[N_BOUNDARY_ROWS:] - math.log2(3.0)]))
    with np.errstate(over="ignore", invalid="ignore"):
        # a zero stays zero (not 0 * inf = nan, with a RuntimeWarning, beyond 2**1024)
        last_dy = np.where(last[:, 1, :] == 0.0, last[:, 1, :],
                           last[:, 1, :] * np.exp2(expo[H - 2:, None].astype(float)))
    hist = None
    if len(rows):
        hist = HeightHistograms(heights, rows, edges, hz, hp, hn, cone[rows].copy())
    total_weight = (weight * W * (H - N_BOUNDARY_ROWS) if weight_disorder == 0.0 else math.nan)
    if not reaction:
        balance = math.nan
    return StreamResult(W, H, log10_Dy, log10_D, sy2 * LOG10_2, ymax * LOG10_2, cone, zero, pos,
                        hist, float(balance), total_weight, int(expo.max()), last_dy, seconds,
                        timer)
