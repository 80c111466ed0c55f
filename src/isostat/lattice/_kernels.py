"""Compiled (numba) kernels of the exact isostatic engine.

Nothing here is public API: :mod:`isostat.lattice.network` and :mod:`isostat.lattice.exact`
wrap these kernels, validate their inputs and return result records.  The
slow references they are tested against live in :mod:`isostat.lattice._reference`
(plain NumPy) and :mod:`isostat.lattice.rational` (rational arithmetic).

Conventions (model §3–4)
-----------------------
* Forces are handled as ``G = F_x / sqrt(3)`` and ``F_y``; displacements as
  ``X = sqrt(3) u_x`` and ``Y = u_y``.  In these variables every step only
  adds, subtracts and halves, so with unit weights all values are dyadic
  rationals and the float64 results are *exact* until they outgrow 53 bits.
* Random numbers are **counter based**: the draw of site ``s = r W + i`` is
  ``splitmix64(key + s * golden)``.  A site's draw therefore does not depend
  on the order in which sites are visited, and results are identical for any
  number of threads.
* Configurations: 0 = S {LL, LR}, 1 = L {D, LL}, 2 = R {D, LR}; boundary rows
  hold :data:`CONFIG_BOUNDARY` = 3.  Streaming kernels pack four 2-bit codes
  per byte.

Streaming engine (issue 26): where the time goes
-------------------------------------------------
``stream_generate`` / ``stream_displace`` are the engine of
:func:`isostat.lattice.exact.stream_realisation`; ``generate_packed`` /
``displace_stream`` (further up) are the previous engine, kept as the benchmarks'
baseline and as the reference the new one is checked against, bit for bit
(``stream_realisation(..., engine="previous")``).  The new kernels do the same
floating-point operations in the same order (the draws, the rule, the 2x2 solves,
the row sums of squares chunk by chunk), reorganised so that LLVM vectorises the
row loops: contiguous ghost-padded rows rotated by reference, the SplitMix64 state
advanced by additions, the S test as an integer comparison, every vectorised loop on
array views that start at index 0 with its neighbour offsets as compile-time constants
(one compiled variant per row parity), the order-dependent sums in a loop of their own
(two chunks side by side), the order-free maxima and counts as integer reductions.

Measured on the shared 2-core AMD EPYC (Zen 2, AVX2, ~2.85 GHz) development machine,
W = H = 2000, seed 0, single thread (``benchmarks/bench_isostatic.py``; medians of 5, once
at load average ~1 and, while other work kept it at 10-22, under ``chrt -f``):

=======================================  ===================  ==================
part                                     this engine          previous engine
=======================================  ===================  ==================
whole realisation, 2000 x 2000           0.024-0.031 s        0.074-0.111 s
                                         128-166 M sites/s    36-54 M sites/s
whole realisation, 20000 x 20000         2.28-2.38 s, 175 M/s 7.5-7.9 s, 51 M/s
generation pass (all W H sites)          3.8-4.3 ns/site      8.4-8.9 ns/site
  of which the SplitMix64 draws alone    0.8 ns/site
  of which packing 2 bits/site           0.15 ns/site
bottom-up pass (W H / 2 cone sites)      4.1-4.9 ns/cone site ~25 ns/cone site
  the 2x2 solves (vectorised span)       ~1 ns/site
  sums of squares (chunk order)          ~1.4 ns/site (FP-add latency bound)
  maxima, counts, copies                 ~1.5 ns/site
rescaling, histogram rows                negligible (one row in ~10^3)
=======================================  ===================  ==================

The draws are not the bottleneck (one SplitMix64 per site costs 0.8 ns even with AVX2's
emulated 64-bit multiply; a stream of one draw per 64 sites would save at most that), so
the stream is unchanged and results are bit-identical.  The generation span is the largest
part: the rule's float arithmetic and three 8-byte stores per site.  Two findings made the
difference (each measured, 1.5-5x on its loop): LLVM vectorises a loop only after
run-time checks that its arrays do not overlap and gives up beyond 8 checks (the spans
touch 6-8 arrays: the limit is raised below); and a vectorised loop whose start index or
neighbour offsets are run-time values ran several times slower than the same loop on views
starting at 0 with constant offsets.  Memory bandwidth is not the limit at these widths:
the rows of forces or displacements stay in L2 -- a NumPy copy of the ~68 B/site the
engine moves through cache takes ~5-7 ms at 2000 x 2000 (40-55 GB/s), the packed
configurations through memory 0.1 ms (22-28 GB/s) -- so the engine runs ~4x above the
floor of its cache traffic.  At W = 10^6 the rows (56 MB) do not fit in the cache; the
generation pass still ran at 150-200 M sites/s there (10^6 x 10^4, load average 3-6),
against 27 M sites/s before the last two changes, so it is not bandwidth bound yet (no
column tiling is done).  Checkpointed (segments regenerated): 1.5x the full-storage time
at 2000^2 and 20000^2.  Unmeasured here: a quiet machine (the lead re-measures).

Heights beyond one float64 scale per row: per-value exponents (issue 26, 0.2)
-----------------------------------------------------------------------------
The previous engine held each row in float64 divided by a power of two of its own, so a
value 2^1074 below its row's largest was flushed to zero (from h ~ 2.5 x 10^4 at W = H: the
nonzero ``|dy|`` of a row span 0.012 decades per row). ``stream_displace`` keeps that row-
scaled representation as its fast path and switches, for good, at the first row whose
smallest input or rescaled value would fall below 2^-900 (:data:`WIDE_BELOW_LOG2`) of its
row scale (until then no value of a row can be subnormal), to **per-value exponents**: every
X and every Y is a float64 mantissa in [1, 2) times 2^E with an int64 E of its own (a site
on a chain of D supports keeps its dy while its dx grows, so X and Y of one site need their
own). The conversion is exact; the sums are formed at the larger exponent with the smaller
term dropped only below half an ulp (``_make_displace_span``), so the values are those of
float64 with an unbounded exponent range, and every output equals the previous engine's, bit
for bit, wherever that one met no subnormal (tests: the 9 engine cases x segment lengths x
threads; against exact rationals on a 4-wide network whose rows span > 2^1100 by row 3400,
where the previous engine loses the dy = 1 site). The row statistics are still computed in
the previous engine's row scales and order. Cost (CPU time per realisation, one core, load
15-19): the fast path at 2000 x 2000 0.029-0.030 s (132-140 M sites/s; last session's kernel
in the same minutes 0.027-0.040 s, 100-148 M sites/s: equal within the noise), at 20000 x
20000 2.66 s (150 M sites/s; last session's 2.50-2.67 s); the per-value path 0.038-0.041 s
at 2000 x 2000 (97-105 M sites/s, from the first row with ``per_value=True``): ~5 ns more
per cone site, the int64 exponent arithmetic (AVX2 has no 64-bit integer max or
double<->int64 conversion: compares and blends). The fast path holds while a row spans less
than ~2^900 (h ~ 2 x 10^4 at W = H), so at W = H = 10^5 ~96 % of the cone sites (h > 2 x
10^4) run on the per-value path.

Two cheaper exponent types were tried for that path and lost (the per-value span alone,
W = 2000 rows in L2, random mantissas and exponents, paired runs of this code and the
variant on the shared machine; ``_displace_span`` as the per-value path's inner loop):

* **int32 exponents** (AVX2 has 32-bit integer max and double <-> int32 conversions):
  22.7 and 23.4 ns per site against 14.0 and 14.4 for int64 (wall, load ~4.8).  The
  doubles' bit fields are 64-bit, so every exponent crosses between 32- and 64-bit lanes
  (sign extensions and packs) and that costs more than the blends it saves.
* **integer-valued float64 exponents** (``vmaxpd`` for the maxima; ``2^d`` from the bits of
  ``d + 2^52 + 1023``; the exponent field back to a double through ``2^52 | k``):
  12.4 and 13.0 ns per site against 8.8 and 11.2 (thread CPU time, load ~7.7).  The
  vectorised loop grew from 149 to 169 instructions per four sites: LLVM kept compare and
  blend for the clamped minima and added mask conversions.

The int64 loop is 149 instructions per iteration of four sites (about 30 of them form the two
lower sites' support terms at a common exponent, about 16 the values in the row scale for the
sums); 7.7 ns per site with its rows in L2 against 12.2 at W = 10^5 (rows of 0.8 MB, light
load).  This path decides the 10^5 x 10^5 time: on a quiet machine (2026-12-21, the CLI
command of the closing note) a seed whose perturbation survives to h = 10^5 (seeds 1, 2) took
65.1 and 70.5 s wall, 105-115 CPU s, the bottom-up pass 54.5 CPU s of it (10.9 ns per cone
site, on the first thread: the critical path, with the two-thread top-down pass's 13.6 s
wall), while seed 0, whose perturbation dies out before the rows need per-value exponents,
took 41.0 s wall on the fast path throughout.

Ten billion sites: where the time goes, and two threads (issue 26, part 2)
-------------------------------------------------------------------------
Measured before this change (the code of ``main`` at 6ad5b56, default path: one thread),
one realisation W = 3 x 10^4, H = 10^5 (3 x 10^9 sites, 2.55 x 10^9 cone sites, five histogram
rows), CPU seconds of each part (thread time: the machine was shared, load average 7.4, the
run under ``nice``; 80.3 s wall, 38.4 s CPU):

=================================================  ==========  ===========================
part                                               CPU s       per site
=================================================  ==========  ===========================
top-down pass (draws, rule, forces; every site)    10.48       3.49 ns
segment regeneration (whole rows, 2.9 x 10^9)      10.41       3.60 ns
bottom-up pass (96 % on per-value exponents)       17.50       6.86 ns per cone site
histogramming (measured apart, 4000^2, every row)  --          22 ns per histogrammed site
=================================================  ==========  ===========================

So at 10^5 x 10^5 (10^10 sites, 5 x 10^9 in the cone) one thread needs ~35 + 36 + 34 s: the
~86 s estimated before.  Histograms cost nothing at the heights a study asks (tens of rows).
Three changes, none of which changes a number:

* **Regeneration on the cone only.**  A site's forces depend only on the sites above it within
  half a column per row on each side: the 120 degree cone of influence has the same slope, so
  the configurations the bottom-up pass reads in a segment (its visited runs) follow from the
  checkpoint's columns under the segment top row's run and a few more
  (``stream_generate_window``: a window of columns that reads zeros beyond its edges; the wrong
  values spread inwards half a column per row, as fast as the cone narrows downwards, so they
  never reach the run: :data:`isostat.lattice.exact.CONE_MARGIN` columns of margin).  At
  W = H the regeneration halves (the cone is half the lattice).
* **The top-down pass on two threads, the cone first.**  Both threads generate each block of
  :data:`isostat.lattice.exact.BLOCK_ROWS` rows on halves of the columns, on windows that
  reach half a block into the other half and synchronise once a block.  Only the columns the
  bottom-up pass needs are generated before it starts (the cone, with margins that grow
  upwards by a few columns per block so that every window lies inside what the block above
  kept); the rest of every row, which only the boundary reaction reads, is generated by the
  second thread between its regenerations while the first propagates, from strips of the cone
  state saved at every block (``exact._generate_cone_first``).  Where the cone is a small part
  of the lattice (W >> H) both threads generate whole rows instead (the estimate that chooses
  is ``exact._cone_first_pays``).
* **Two threads by default** for realisations of at least 2^30 sites (the checkpointed ones;
  ``exact.stream_threads``; one thread in the pool's workers, which set
  ``NUMBA_NUM_THREADS=1``): Python threads running ``nogil`` kernels that meet once per block
  of rows or segment, not numba's thread pool (which spins between rows and stalled badly with
  a core busy, see below).

Measured after, 10^5 x 10^5, default path: every output the same, bit for bit, as
before (digest of all outputs ``edff6163e05993d7``, log10 D_y = 3184.49, seed 0), peak RSS
0.42 GiB (0.34 GiB before: the two threads' windows, the second buffer and the strips; planned
0.29 GiB).  Timed only on the shared machine (``benchmarks/bench_isostatic.py --huge``, under
``nice``, load average 11-14, so wall times say little):

=======================================  ===========  ===========  =========================
run                                      wall s       CPU s        CPU s of the parts
=======================================  ===========  ===========  =========================
one thread, before (main at 6ad5b56)     290; 355     108; 142     --
two threads, the cone first              489; 308     101; 115     top-down 19.2; 21.7,
                                                                   bottom-up 40.6; 46.1,
                                                                   regeneration 23.4; 25.6,
                                                                   rest of the rows 17.5; 21.2
two threads, one more core kept busy     448          119          (load 12-14)
=======================================  ===========  ===========  =========================

The critical path is the top-down cone pass on both threads and then the bottom-up pass on
the first, while the second's regenerations and rest of the rows (41-47 CPU s) keep pace:
from the CPU seconds, 19.2 / 2 + 40.6 = 50 s (21.7 / 2 + 46.1 = 57 s at load 14) on two free
cores, against the 60 s target -- an estimate from loaded CPU times, not a quiet measurement.

10^6 x 10^4 (W >> H: both threads on whole rows, the cone-first estimate does not pay; the
segments regenerated on the cone only): 143 s wall, 63.7 s CPU (top-down 60.8 CPU s on rows
of 8 MB, out of the caches: ~6 ns per site) against 243 s, 98.0 s CPU before (the regeneration
of whole rows gone), same digest; with one core busy 212 s.  Same load.

10^6 x 10^6 with these changes, estimated from the per-site rates above (rows of 8 MB, out of
the caches: the rates may be lower): top-down cone pass 5 x 10^11 sites x 3.5 ns / 2 threads ~
15 min, then the bottom-up pass 5 x 10^11 x ~8 ns ~ 67 min on the first thread while the second
regenerates (~29 min) and generates the rest of the rows (~29 min): about 1.4 h on two quiet
cores (against ~2.4 h estimated before), in 8.0 GiB planned (``stream_plan(10**6, 10**6)``: 125
segments of 8000 rows).  (Demonstrated: 2 h 06 min on shared cores, 7.97 GiB.)

Two threads on the bottom-up pass (issue 26, 0.2)
-------------------------------------------------
With the cone first and no outside pass (``reaction=False``, what the ensembles and the
command line run), the bottom-up pass was the critical path alone: at 10^5 x 10^5, seed 1
(quiet, 2026-12-21 08:55, ``main`` at dc9bbe3) 65.2 s wall, of which the top-down pass 13.8 s
(25.2 CPU s on both threads), then the bottom-up pass 50.7 CPU s on the first thread while the
second regenerated the segments in 30.8 CPU s and then waited: 20 s of a core idle.

The per-value rows now go in blocks of :data:`isostat.lattice.exact.SPLIT_BLOCK_ROWS` rows
split between the threads (``stream_displace_part``, ``stream_combine_parts``,
``exact._displace_split_block``).  Three facts make it exact:

* on per-value rows the *values* never depend on the row scale (only the sums, maxima and
  histograms do), so each thread propagates its part of the runs on a window of columns that
  reaches half a column per row (and a margin) past the cut, like the top-down windows;
* the row sums are chunk sums added in visit order: a cut at a multiple of :data:`CHUNK`
  gives each thread whole chunks, and the join adds the first part's then the second's;
* the row scale changes only when a row's largest value passes 2^rescale_log2 or falls below
  2^-400 of it (once in thousands of rows): the parts work in the block's starting scale and
  report their maxima, and a block in which a scale would have changed is redone on one thread
  by ``stream_displace`` (10 of 587 blocks at 10^5 x 10^5, seed 1).

The second thread's share of each run is chosen so that it still regenerates the next segment
in time (now in steps of :data:`isostat.lattice.exact.REGEN_STEP_ROWS` rows between its parts):
from the measured CPU of the last block and of the regeneration so far, ``f = (1 - need /
(blocks left x block CPU)) / 2``, between 0.05 and 0.5.  Every output is the same, bit for
bit (tests: three cases, segments and full storage, cone first or not, scale changes inside
blocks, the cone wrapping the seam; and narrower windows do change the numbers).  10^5 x
10^5, seed 1, digest ``27fb652dd170fbff`` both ways, measured on the loaded machine (load 8-10,
so only the CPU seconds say something): the first thread's bottom-up part 39.6 CPU s, the
second thread's regeneration 29.0 and its parts 10.7 CPU s (39.7 s): the two threads now
balance; total CPU 103.3 s against 107.0 s.  Quiet (10:19-10:23 the same day, the command line's
``isostat distribution --width 100002 --height 100002 --heights 100000 --samples 1``): 51.7 s
wall (seed 1) against 61.3 s for the one-thread bottom-up pass in the same minutes, the same
user CPU (98.4 and 99.4 s); seeds 2 and 0 51.0 and 42.1 s.

Parallel strategy
-----------------
Every kernel runs **serial** by default: it never starts or wakes a thread
pool.  Parallelism comes from running *samples* side by side (the process
pool of :mod:`isostat.ensemble.engine`, one numba thread per worker), which scales
without synchronisation.  A row-parallel launch per row (``prange`` over
fixed :data:`CHUNK`-site chunks) costs a fork/join per row; at the widths of
the paper (W <= a few thousand) that costs more than it saves, and with the
OpenMP or TBB worker threads spin-waiting between rows it stalls badly
whenever another process holds a core (2000 x 2000 streaming with numba's
default two threads and one core busy: 3.5 s, against 0.32 s serial).  At
W = 65536 (``benchmarks/bench_isostatic.py --wide``, 2 cores) two threads are
1.6x faster than one on an idle machine but 2.5x *slower* while another
process keeps one core busy, which is the usual state of a user's machine.
(The segmented engine's default two threads on the largest realisations, above, are Python
threads meeting once per block of 512 rows, not a parallel launch per row.)  The previous
engine's streaming kernels therefore come in two variants compiled from one source: ``generate_packed``
/ ``displace_stream`` (serial, the default) and ``*_parallel``
(row-parallel), used only when a caller opts in with
``stream_realisation(..., threads=N, engine="previous")`` for rows of at least
:data:`isostat.lattice.exact.PARALLEL_MIN_WIDTH` sites.  The new engine's
opt-in ``threads >= 2`` uses no numba thread pool: a Python thread regenerates
the next segment (``nogil`` kernels) while this one is propagated.  Both variants cut rows into the
same chunks and combine the chunk partial sums in chunk order, so they return
bit-identical results.  The full-storage kernels (``generate_full``,
``displace_full``) are serial only: they serve networks small enough to hold
as (H, W) arrays.
"""

from __future__ import annotations

import math

import llvmlite.binding as _llvm
import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from isostat.lattice.geometry import CONFIG_L, CONFIG_S

# The row spans of the streaming kernels read and write 6-8 distinct arrays; LLVM vectorises
# a loop only after runtime checks that they do not overlap, and by default gives up beyond
# 8 such checks (then the generation span runs 2x slower, scalar).  Raising the limit changes
# no result: vectorising never reorders floating-point operations without fast-math.
_llvm.set_option("", "-runtime-memory-check-threshold=64")

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_TWO_M53 = 1.0 / 9007199254740992.0

#: Perturbation modes of the displacement kernels.
MODE_BOUNDARY_SHIFT, MODE_BOND_STRETCH = 0, 1


@njit(cache=True, inline="always")
def splitmix64(key, counter):
    """Counter-based 64-bit hash: the ``counter``-th output of SplitMix64 seeded ``key``."""
    z = key + counter * _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def uniform53(h):
    """Uniform double in [0, 1) from the top 53 bits of a hash."""
    # Through int64: exact (< 2**53) and a single instruction, unlike uint64 -> double.
    return float(np.int64(h >> _S11)) * _TWO_M53


@njit(cache=True, inline="always")
def _site_weight(key_weight, s, weight, weight_disorder):
    if weight_disorder == 0.0:
        return weight
    u = uniform53(splitmix64(key_weight, np.uint64(s)))
    return weight * (1.0 + weight_disorder * (2.0 * u - 1.0))


@njit(cache=True, inline="always")
def _incoming(i, r, W, fD_up2, fLL_up1, fLR_up1, w):
    """Total force (G, F_y) on free site (i, r): weight plus pushes from upper bonds."""
    p1 = (r + 1) & 1
    jll = i - p1 + 1          # upper-row site whose LL bond lands on (i, r)
    if jll >= W:
        jll -= W
    jlr = i - p1              # upper-row site whose LR bond lands on (i, r)
    if jlr < 0:
        jlr += W
    g = 0.5 * (fLR_up1[jlr] - fLL_up1[jll])
    fy = -w - fD_up2[i] - 0.5 * (fLL_up1[jll] + fLR_up1[jlr])
    return g, fy


@njit(cache=True, inline="always")
def _support_forces(config, g, fy):
    """Bond forces (f_D, f_LL, f_LR) equilibrating (G, F_y) with the chosen supports."""
    if config == CONFIG_S:
        return 0.0, -fy - g, -fy + g
    if config == CONFIG_L:
        return -fy + g, -2.0 * g, 0.0
    return -fy - g, 0.0, 2.0 * g


@njit(cache=True, inline="always")
def _rule(g, fy, h, p_sym):
    """The generation rule and the support forces, branch free (model §3 steps 1–3).

    S with probability ``p_sym``, else R if ``G > 0``, L if ``G < 0``, a fair coin
    (the hash's low bit) on a tie; then the forces of ``_support_forces``.  Written with
    0/1 masks because the choice is random and a branch on it is mispredicted
    half of the time (this kernel runs 2.5x faster so).  Multiplying a finite
    force by 0.0 or 1.0 is exact.
    """
    not_s = np.int64(uniform53(h) >= p_sym)
    right = not_s & (np.int64(g > 0.0) | (np.int64(g == 0.0) & np.int64(h & _ONE)))
    left = not_s & (1 - right)
    fs = np.float64(1 - not_s)
    fl = np.float64(left)
    fr = np.float64(right)
    a = -fy - g
    b = -fy + g
    return left + 2 * right, fl * b + fr * a, fs * a - fl * 2.0 * g, fs * b + fr * 2.0 * g


@njit(cache=True)
def generate_full(W, H, key_config, key_ov, key_weight, p_sym, ov, weight, weight_disorder,
                  config_in, config_out, overconstrained_out, forces_out, weights_out):
    """Top-down generation (or stress solve for given configurations), full storage.

    If ``config_in`` has shape (H, W) its configurations are used instead of
    the random rule (stresses of a prescribed network); pass a (0, 0) array to
    generate.  Outputs have shape (H, W) and (H, W, 3).
    """
    given = config_in.shape[0] == H
    # A strided view, so that it unifies with the strided force slices below.
    zeros = np.zeros((W, 3))[:, 0]
    for r in range(H - 1, 1, -1):
        if r + 2 < H:
            fD2 = forces_out[r + 2, :, 0]
        else:
            fD2 = zeros
        if r + 1 < H:
            fLL1 = forces_out[r + 1, :, 1]
            fLR1 = forces_out[r + 1, :, 2]
        else:
            fLL1 = zeros
            fLR1 = zeros
        for i in range(W):
            s = r * W + i
            w = weights_out[r, i] if given else _site_weight(key_weight, s, weight, weight_disorder)
            g, fy = _incoming(i, r, W, fD2, fLL1, fLR1, w)
            if given:
                c = config_in[r, i]
                fd, fll, flr = _support_forces(c, g, fy)
            else:
                c, fd, fll, flr = _rule(g, fy, splitmix64(key_config, np.uint64(s)), p_sym)
                weights_out[r, i] = w
                overconstrained_out[r, i] = uniform53(splitmix64(key_ov, np.uint64(s))) < ov
            config_out[r, i] = c
            forces_out[r, i, 0] = fd
            forces_out[r, i, 1] = fll
            forces_out[r, i, 2] = flr


#: Sites per parallel work item.  Rows are cut into fixed chunks (independent of
#: the thread count) and per-chunk partial sums are combined in chunk order,
#: so every floating-point reduction is identical for any number of threads.
CHUNK = 1024


@njit(cache=True, inline="always")
def _generate_chunk(c, r, W, key_config, key_weight, p_sym, weight, weight_disorder,
                    fD2, fLL1, fLR1, cur, packed_out):
    """Sites ``[c CHUNK, (c+1) CHUNK)`` of row ``r``: forces into ``cur``, packed codes."""
    b0 = c * (CHUNK // 4)
    b1 = min((W + 3) // 4, b0 + CHUNK // 4)
    for b in range(b0, b1):
        byte = 0
        for k in range(4):
            i = 4 * b + k
            if i >= W:
                break
            s = r * W + i
            w = _site_weight(key_weight, s, weight, weight_disorder)
            g, fy = _incoming(i, r, W, fD2, fLL1, fLR1, w)
            conf, fd, fll, flr = _rule(g, fy, splitmix64(key_config, np.uint64(s)), p_sym)
            cur[0, i] = fd
            cur[1, i] = fll
            cur[2, i] = flr
            byte |= conf << (2 * k)
        packed_out[r, b] = byte


def _make_generate_packed(parallel):
    """Compile :func:`generate_packed` serial (no thread launch) or row-parallel (``prange``)."""
    loop = prange if parallel else range

    def generate_packed(W, H, key_config, key_weight, p_sym, weight, weight_disorder, packed_out):
        """Top-down generation keeping three rows of forces; configurations packed 2 bits/site.

        ``packed_out`` has shape (H, ceil(W/4)), uint8.  Memory is O(W) besides it.
        Rows are cut into chunks of :data:`CHUNK` sites (processed in parallel by
        the row-parallel variant).  Returns the total vertical reaction on the
        boundary rows (= total weight).
        """
        ring = np.zeros((3, 3, W))          # [row % 3, kind, i]
        nchunks = (W + CHUNK - 1) // CHUNK
        reaction = 0.0
        for r in range(H - 1, 1, -1):
            cur = ring[r % 3]
            up1 = ring[(r + 1) % 3]
            up2 = ring[(r + 2) % 3]
            if r == H - 1:
                up1[:, :] = 0.0
                up2[:, :] = 0.0
            elif r == H - 2:
                up2[:, :] = 0.0
            fD2 = up2[0]
            fLL1 = up1[1]
            fLR1 = up1[2]
            for c in loop(nchunks):
                _generate_chunk(c, r, W, key_config, key_weight, p_sym, weight, weight_disorder,
                                fD2, fLL1, fLR1, cur, packed_out)
            # Forces into the boundary: D of rows 2-3, LL/LR of row 2 (serial: deterministic order).
            if r <= 3:
                for i in range(W):
                    reaction += cur[0, i]
                    if r == 2:
                        reaction += 0.5 * (cur[1, i] + cur[2, i])
        return reaction

    return njit(cache=True, parallel=parallel)(generate_packed)


generate_packed = _make_generate_packed(False)
generate_packed_parallel = _make_generate_packed(True)


@njit(cache=True, inline="always")
def _site_displacement(c, xd, yd, xll, yll, xlr, ylr, eps_d, eps_ll, eps_lr):
    """(X, Y) of a site from its two supports (model §4): every support keeps d·(u_n - u_s) = eps.

    ``c_b = d_b · u_n - eps_b`` with ``d_D·u = -Y``, ``d_LL·u = -(X + Y)/2``,
    ``d_LR·u = (X - Y)/2``; solving the 2×2 system of the chosen pair gives
    the formulas below (note the factor 2 of L and R: the pantograph lever).
    All three candidates are formed and one is *selected* (no branch on the
    random configuration, which would be mispredicted half of the time).
    """
    cd = -yd - eps_d
    cll = -0.5 * (xll + yll) - eps_ll
    clr = 0.5 * (xlr - ylr) - eps_lr
    x = (clr - cll) if c == CONFIG_S else ((cd - 2.0 * cll) if c == CONFIG_L else (2.0 * clr - cd))
    y = -(cll + clr) if c == CONFIG_S else -cd
    return x, y


@njit(cache=True, inline="always")
def _lower_columns(i, p, W):
    """Columns of the LL and LR lower neighbours of column ``i`` in a row of parity ``p``."""
    ill = i + p - 1
    if ill < 0:
        ill += W
    ilr = i + p
    if ilr >= W:
        ilr -= W
    return ill, ilr


@njit(cache=True, inline="always")
def _stretch(mode, r, i, apex_row, apex_i, bond_kind, eps):
    """Rest-length changes (eps_D, eps_LL, eps_LR) of the bonds below site (i, r)."""
    if mode == MODE_BOND_STRETCH and r == apex_row and i == apex_i:
        if bond_kind == 0:
            return eps, 0.0, 0.0
        if bond_kind == 1:
            return 0.0, eps, 0.0
        return 0.0, 0.0, eps
    return 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def _cone_delta(i, r, W, apex_i, apex_row):
    """Twice the lateral offset from the apex in units of sqrt(3)/2·2, minimum image.

    Site (i, r) lies in the 120° cone of (apex_i, apex_row) iff
    ``|delta| <= r - apex_row`` (model §5), with delta an exact integer.
    """
    delta = 2 * (i - apex_i) + ((r & 1) - (apex_row & 1))     # in (-2W, 2W)
    if delta >= W:
        delta -= 2 * W
    elif delta < -W:
        delta += 2 * W
    return delta


@njit(cache=True)
def displace_full(config, W, H, mode, apex_i, apex_row, amount, bond_kind, eps, X, Y):
    """Bottom-up exact displacements, plain float64, full (H, W) output arrays ``X``, ``Y``.

    ``mode`` 0: boundary site (apex_i, apex_row) moved by (0, amount).
    ``mode`` 1: the bond ``bond_kind`` below free site (apex_i, apex_row) stretched by eps.
    """
    X[:, :] = 0.0
    Y[:, :] = 0.0
    if mode == MODE_BOUNDARY_SHIFT:
        Y[apex_row, apex_i] = amount
    for r in range(2, H):
        p = r & 1
        for i in range(W):
            ill, ilr = _lower_columns(i, p, W)
            e_d, e_ll, e_lr = _stretch(mode, r, i, apex_row, apex_i, bond_kind, eps)
            x, y = _site_displacement(config[r, i], X[r - 2, i], Y[r - 2, i],
                                      X[r - 1, ill], Y[r - 1, ill], X[r - 1, ilr], Y[r - 1, ilr],
                                      e_d, e_ll, e_lr)
            X[r, i] = x
            Y[r, i] = y


@njit(cache=True, inline="always")
def _packed_config(packed, r, i):
    return (packed[r, i >> 2] >> (2 * (i & 3))) & 3


@njit(cache=True)
def _log2_abs(v, e):
    """log2 |v · 2^e| for v != 0."""
    m, k = math.frexp(abs(v))
    return math.log2(m) + k + e


@njit(cache=True, inline="always")
def _displace_chunk(c, r, W, n_visit, start, p, mode, apex_i, apex_row, h, check_cone,
                    bond_kind, eps_scaled, packed, s1, s2, x1, y1, x2, y2, xc, yc,
                    part_f, part_n):
    """Cone columns ``[c CHUNK, (c+1) CHUNK)`` of row ``r``; partial sums into ``part_*[c]``."""
    sy = 0.0
    sx = 0.0
    vmax = 0.0
    ymax = 0.0
    n_cone = 0
    n_zero = 0
    n_pos = 0
    for k in range(c * CHUNK, min(n_visit, (c + 1) * CHUNK)):
        i = start + k
        if i >= W:
            i -= W
        ill, ilr = _lower_columns(i, p, W)
        e_d, e_ll, e_lr = _stretch(mode, r, i, apex_row, apex_i, bond_kind, eps_scaled)
        x, y = _site_displacement(_packed_config(packed, r, i), s2 * x2[i], s2 * y2[i],
                                  s1 * x1[ill], s1 * y1[ill], s1 * x1[ilr],
                                  s1 * y1[ilr], e_d, e_ll, e_lr)
        xc[i] = x
        yc[i] = y
        ax = abs(x)
        ay = abs(y)
        if ax > vmax:
            vmax = ax
        if ay > vmax:
            vmax = ay
        if ay > ymax:
            ymax = ay
        sx += x * x
        sy += y * y
        if (not check_cone) or abs(_cone_delta(i, r, W, apex_i, apex_row)) <= h:
            n_cone += 1
            if y == 0.0:
                n_zero += 1
            elif y > 0.0:
                n_pos += 1
    part_f[c, 0] = sy
    part_f[c, 1] = sx
    part_f[c, 2] = vmax
    part_f[c, 3] = ymax
    part_n[c, 0] = n_cone
    part_n[c, 1] = n_zero
    part_n[c, 2] = n_pos



def _make_displace_stream(parallel):
    """Compile :func:`displace_stream` serial (no thread launch) or row-parallel."""
    loop = prange if parallel else range

    def displace_stream(packed, W, H, mode, apex_i, apex_row, amount, bond_kind, eps,
                        rescale_log2, hist_rows, hist_log10_min, bins_per_decade,
                        row_log2_sum_y2, row_log2_sum_x2, row_log2_max_y, row_exponent, row_cone,
                        row_zero, row_positive, hist_zero, hist_positive, hist_negative, last_rows):
        """Bottom-up exact displacements streaming three rows, with power-of-two row rescaling.

        True values are ``stored · 2**row_exponent[r]``; a row whose largest
        magnitude exceeds ``2**rescale_log2`` is divided by a power of two
        (exact).  Only the influence cone is visited.  Per row ``r`` it writes
        ``log2 Σ δy²`` and ``log2 Σ (√3 δx)²`` over free sites (``-inf`` when 0),
        ``log2 max |δy|``, the exponent, the cone size, and the counts of cone
        sites with ``δy == 0`` and ``δy > 0``.  For each row in ``hist_rows`` it
        bins ``log10|δy|`` of cone sites (bin 0 = underflow, last = overflow).
        ``last_rows`` (2, 2, W) receives the (X, Y) stored values of rows H-2, H-1.
        """
        ring_x = np.zeros((3, W))
        ring_y = np.zeros((3, W))
        exps = np.zeros(3, dtype=np.int64)
        nb = hist_positive.shape[1]
        inv_bin = float(bins_per_decade)
        log10_2 = math.log10(2.0)
        nchunks_max = (W + CHUNK - 1) // CHUNK
        part_f = np.zeros((nchunks_max, 4))          # Σy², Σx², max|v|, max|y| per chunk
        part_n = np.zeros((nchunks_max, 3), dtype=np.int64)   # cone, zero, positive
        if mode == MODE_BOUNDARY_SHIFT:
            ring_y[apex_row % 3, apex_i] = amount
        hist_index = 0
        for r in range(2, H):
            cur = r % 3
            a1 = (r - 1) % 3
            a2 = (r - 2) % 3
            e_new = max(exps[a1], exps[a2])
            s1 = math.ldexp(1.0, int(exps[a1] - e_new))
            s2 = math.ldexp(1.0, int(exps[a2] - e_new))
            eps_scaled = math.ldexp(eps, int(-e_new)) if mode == MODE_BOND_STRETCH else 0.0
            h = r - apex_row
            p = r & 1
            xc = ring_x[cur]
            yc = ring_y[cur]
            x1 = ring_x[a1]
            y1 = ring_y[a1]
            x2 = ring_x[a2]
            y2 = ring_y[a2]
            if h < 0:
                n_visit = 0
                start = 0
            elif h >= W - 1:
                n_visit = W
                start = 0
            else:
                # Columns with |delta| <= h+1 form one contiguous (periodic) run.
                n_visit = h + 2 if h + 2 < W else W
                start = apex_i - (h + 2) // 2
                if start < 0:
                    start += W
            if n_visit < W:
                xc[:] = 0.0
                yc[:] = 0.0
            check_cone = h < W
            nchunks = (n_visit + CHUNK - 1) // CHUNK
            for c in loop(nchunks):
                _displace_chunk(c, r, W, n_visit, start, p, mode, apex_i, apex_row, h,
                                check_cone, bond_kind, eps_scaled, packed, s1, s2, x1, y1, x2,
                                y2, xc, yc, part_f, part_n)
            # Combine chunk partials in chunk order: deterministic for any thread count.
            sy = 0.0
            sx = 0.0
            vmax = 0.0
            ymax = 0.0
            n_cone = 0
            n_zero = 0
            n_pos = 0
            for c in range(nchunks):
                sy += part_f[c, 0]
                sx += part_f[c, 1]
                vmax = max(vmax, part_f[c, 2])
                ymax = max(ymax, part_f[c, 3])
                n_cone += part_n[c, 0]
                n_zero += part_n[c, 1]
                n_pos += part_n[c, 2]
            e_row = e_new
            if vmax > math.ldexp(1.0, rescale_log2):
                _, k2 = math.frexp(vmax)
                for k in loop(n_visit):
                    i = start + k
                    if i >= W:
                        i -= W
                    xc[i] = math.ldexp(xc[i], -k2)
                    yc[i] = math.ldexp(yc[i], -k2)
                e_row = e_new + k2
                # Sums of squares were accumulated before rescaling: in the old scale e_new.
            exps[cur] = e_row
            row_exponent[r] = e_row
            row_log2_sum_y2[r] = math.log2(sy) + 2 * e_new if sy > 0.0 else -np.inf
            row_log2_sum_x2[r] = math.log2(sx) + 2 * e_new if sx > 0.0 else -np.inf
            row_log2_max_y[r] = _log2_abs(ymax, e_new) if ymax > 0.0 else -np.inf
            row_cone[r] = n_cone
            row_zero[r] = n_zero
            row_positive[r] = n_pos
            if hist_index < hist_rows.shape[0] and hist_rows[hist_index] == r:
                for k in range(n_visit):
                    i = start + k
                    if i >= W:
                        i -= W
                    if check_cone and abs(_cone_delta(i, r, W, apex_i, apex_row)) > h:
                        continue
                    y = yc[i]
                    if y == 0.0:
                        hist_zero[hist_index] += 1
                        continue
                    lg = _log2_abs(y, e_row) * log10_2
                    b = int(math.floor((lg - hist_log10_min) * inv_bin)) + 1
                    if b < 0:
                        b = 0
                    if b > nb - 1:
                        b = nb - 1
                    if y > 0.0:
                        hist_positive[hist_index, b] += 1
                    else:
                        hist_negative[hist_index, b] += 1
                hist_index += 1
            if r >= H - 2:
                j = r - (H - 2)
                for i in range(W):
                    last_rows[j, 0, i] = xc[i]
                    last_rows[j, 1, i] = yc[i]

    return njit(cache=True, parallel=parallel)(displace_stream)


displace_stream = _make_displace_stream(False)
displace_stream_parallel = _make_displace_stream(True)


# ---------------------------------------------------------------------------
# The streaming engine: row-vectorised spans, segments regenerated from checkpoints.
#
# Same arithmetic, operation for operation, as ``generate_packed`` / ``displace_stream``
# above (which are kept as the previous engine: the benchmark's baseline and the
# bit-identity tests), reorganised so that LLVM vectorises the inner loops: every row
# is a contiguous span over arrays with one ghost cell each side (index ``i + 1``;
# the periodic images are copied into the ghosts after each row), the random draw
# walks the SplitMix64 state by additions (``z += golden``), the S test is an integer
# comparison, and order-dependent reductions (the row sums of squares) run in a loop
# of their own, in the old chunk order.

_MASK_ABS = np.int64(0x7FFFFFFFFFFFFFFF)


def s_threshold(p_sym: float) -> np.uint64:
    """Integer form of the S test: ``uniform53(h) >= p_sym`` iff ``h >> 11 >= threshold``.

    ``uniform53(h) = m 2**-53`` with the integer ``m = h >> 11`` exactly, and ``p 2**53``
    is exact (a power-of-two scaling), so ``m 2**-53 >= p`` iff ``m >= ceil(p 2**53)``.
    """
    return np.uint64(math.ceil(float(p_sym) * 9007199254740992.0))


def _make_generate_span(dll, dlr):
    """``_generate_span`` with the neighbour offsets of one row parity as constants (LLVM
    vectorises a loop with constant offsets better: measured ~1.5x)."""

    def generate_span(n, z, thr, wts, D2, LL1, LR1, outD, outLL, outLR, codes):
        """Sites ``1 <= k <= n`` of one row (ghost-padded arrays, index ``i + 1``).

        ``z`` is the SplitMix64 state (``key + counter * golden``) of site ``k = 1``.
        Arithmetic identical to ``_incoming`` + ``_rule``, except that the support forces
        are selected rather than formed as ``mask * value`` sums: the same values (adding
        ``0 * x`` or multiplying by 1 is exact), up to the sign of a zero force, which no
        comparison (``g > 0``, ``g == 0``), no later force and no output can see (forces are
        only added, subtracted and halved; ``x + (+-0) = x`` for ``x != 0``).  Fewer
        instructions per vector of four sites (no ``vmulpd`` by the masks): the span ~10 %
        faster in-process, the 2000 x 2000 realisation 3-5 % (paired fresh processes,
        8 x 41 runs, load ~7 of niced work).
        """
        for k in range(1, n + 1):
            a = LL1[k + dll]
            b = LR1[k + dlr]
            g = 0.5 * (b - a)
            fy = -wts[k] - D2[k] - 0.5 * (a + b)
            y = (z ^ (z >> _S30)) * _MIX1
            y = (y ^ (y >> _S27)) * _MIX2
            h = y ^ (y >> _S31)
            z += _GOLDEN
            not_s = (h >> _S11) >= thr
            right = not_s & ((g > 0.0) | ((g == 0.0) & ((h & _ONE) != _ZERO)))
            left = not_s & ~right
            aa = -fy - g
            bb = -fy + g
            g2 = 2.0 * g
            outD[k] = bb if left else (aa if right else 0.0)
            outLL[k] = -g2 if left else (0.0 if right else aa)
            outLR[k] = 0.0 if left else (g2 if right else bb)
            codes[k] = np.uint8(left) + np.uint8(2) * np.uint8(right)

    return njit(cache=True, nogil=True)(generate_span)


# Row r reads LL of site i + 1 - p1 and LR of site i - p1 in row r + 1, p1 = (r + 1) % 2.
_generate_span_p0 = _make_generate_span(1, 0)
_generate_span_p1 = _make_generate_span(0, -1)


@njit(cache=True, nogil=True)
def _pack_row(codes, k0, n, out):
    """Pack ``codes[k0 : k0 + n]`` (values 0-2) four to a byte into ``out``."""
    nb = n // 4
    for b in range(nb):
        k = k0 + 4 * b
        out[b] = codes[k] | (codes[k + 1] << 2) | (codes[k + 2] << 4) | (codes[k + 3] << 6)
    rem = n - 4 * nb
    if rem:
        byte = np.uint8(0)
        for j in range(rem):
            byte |= codes[k0 + 4 * nb + j] << (2 * j)
        out[nb] = byte


@njit(cache=True, nogil=True)
def stream_generate(W, r_top, r_bot, key_config, key_weight, thr, weight, weight_disorder,
                    state, wts, codes, packed, prow0, reaction):
    """Generate rows ``r_top`` down to ``r_bot`` (inclusive) from the ring state.

    ``state`` (7, W + 2), ghost-padded rows: on entry ``state[0]`` = D of row
    ``r_top + 1``, ``[1]`` = D of ``r_top + 2``, ``[2]`` = LL and ``[3]`` = LR of
    ``r_top + 1``, ``[4:7]`` scratch; on exit the same for ``r_bot - 1``'s needs
    (D of ``r_bot`` and ``r_bot + 1``, LL/LR of ``r_bot``).  ``wts`` (W + 2) is the weight
    row (constant ``weight`` when there is no disorder, filled by the caller).  If
    ``packed.shape[0] > 0`` row ``r``'s codes go to ``packed[r - prow0]``.  Returns
    ``reaction`` plus the forces that rows ``r <= 3`` pass into the boundary, summed in
    the order of ``generate_packed``.

    The rows rotate as separate one-dimensional arrays (copies of the references):
    rows of one two-dimensional ring array made LLVM's vectorised loop 2.5-4x slower.
    """
    keep = packed.shape[0] > 0
    d1 = state[0].copy()
    d2 = state[1].copy()
    l1 = state[2].copy()
    q1 = state[3].copy()
    d0 = np.zeros(W + 2)
    l0 = np.zeros(W + 2)
    q0 = np.zeros(W + 2)
    for r in range(r_top, r_bot - 1, -1):
        if weight_disorder != 0.0:
            for i in range(W):
                wts[i + 1] = _site_weight(key_weight, r * W + i, weight, weight_disorder)
        z = key_config + np.uint64(r * W) * _GOLDEN
        if (r + 1) & 1:
            _generate_span_p1(W, z, thr, wts, d2, l1, q1, d0, l0, q0, codes)
        else:
            _generate_span_p0(W, z, thr, wts, d2, l1, q1, d0, l0, q0, codes)
        l0[0] = l0[W]
        l0[W + 1] = l0[1]
        q0[0] = q0[W]
        q0[W + 1] = q0[1]
        if keep:
            _pack_row(codes, 1, W, packed[r - prow0])
        if r <= 3:
            for i in range(1, W + 1):
                reaction += d0[i]
                if r == 2:
                    reaction += 0.5 * (l0[i] + q0[i])
        d0, d1, d2 = d2, d0, d1
        l0, l1 = l1, l0
        q0, q1 = q1, q0
    state[0] = d1
    state[1] = d2
    state[2] = l1
    state[3] = q1
    return reaction


@njit(cache=True, nogil=True)
def _pack_window(codes, c0, n, W, a, b, out):
    """Pack the codes of columns ``[a, b)`` (unwrapped, ``c0 <= a``, ``b <= c0 + n``, ``a`` a
    multiple of 4 modulo ``W``) from a window whose local index ``k`` is column ``c0 + k - 1``
    into the packed row ``out``: at most two pieces, split where the columns wrap."""
    while a < b:
        col = a % W
        m = min(b - a, W - col)
        _pack_row(codes, a - c0 + 1, m, out[col >> 2:])
        a += m


@njit(cache=True, nogil=True)
def stream_generate_window(W, r_top, r_bot, c0, n, key_config, key_weight, thr, weight,
                           weight_disorder, state, out_state, q0, q1, packed, prow0, a, b):
    """:func:`stream_generate` on a window of columns: rows ``r_top`` down to ``r_bot`` of
    columns ``c0 .. c0 + n - 1`` (unwrapped: column ``c`` is ``c mod W``; ``n < W``).

    The window is not periodic: its edge columns read zeros beyond it, so after ``m`` rows
    the values within about ``m / 2 + 1`` columns of its edges are wrong (row ``r`` reads
    row ``r + 1`` one column to one side, the side alternating with the parity, and row
    ``r + 2`` in its own column).  A caller keeps only columns far enough inside: those
    are *the same numbers* as the periodic kernel's (every site's forces depend only on
    its upper neighbours' and its own counter-based draw).  ``state`` (4, W + 2) is read
    as :func:`stream_generate` reads its ``state[0:4]`` (ghost-padded full rows);
    ``out_state`` receives, for columns ``[q0, q1)`` (unwrapped), the exit state of the
    same layout; packed codes of columns ``[a, b)`` of row ``r`` go to ``packed[r - prow0]``
    when ``packed.shape[0] > 0``.  No reaction sum: the caller forms it from the final
    full rows (:func:`boundary_reaction`).
    """
    keep = packed.shape[0] > 0
    d1 = np.empty(n + 2)
    d2 = np.empty(n + 2)
    l1 = np.empty(n + 2)
    q1r = np.empty(n + 2)
    for k in range(n + 2):
        col = (c0 - 1 + k) % W + 1
        d1[k] = state[0, col]
        d2[k] = state[1, col]
        l1[k] = state[2, col]
        q1r[k] = state[3, col]
    d0 = np.zeros(n + 2)
    l0 = np.zeros(n + 2)
    qq = np.zeros(n + 2)
    wts = np.full(n + 2, weight)
    codes = np.zeros(n + 8, dtype=np.uint8)
    cm = c0 % W                       # column of local index 1
    n1 = min(n, W - cm)               # local 1 .. n1: columns cm .. cm + n1 - 1, then from 0
    for r in range(r_top, r_bot - 1, -1):
        if weight_disorder != 0.0:
            for k in range(1, n + 1):
                wts[k] = _site_weight(key_weight, r * W + (cm + k - 1) % W, weight,
                                      weight_disorder)
        z = key_config + np.uint64(r * W + cm) * _GOLDEN
        z2 = key_config + np.uint64(r * W) * _GOLDEN
        if (r + 1) & 1:
            _generate_span_p1(n1, z, thr, wts, d2, l1, q1r, d0, l0, qq, codes)
            if n1 < n:
                _generate_span_p1(n - n1, z2, thr, wts[n1:], d2[n1:], l1[n1:], q1r[n1:],
                                  d0[n1:], l0[n1:], qq[n1:], codes[n1:])
        else:
            _generate_span_p0(n1, z, thr, wts, d2, l1, q1r, d0, l0, qq, codes)
            if n1 < n:
                _generate_span_p0(n - n1, z2, thr, wts[n1:], d2[n1:], l1[n1:], q1r[n1:],
                                  d0[n1:], l0[n1:], qq[n1:], codes[n1:])
        if keep:
            _pack_window(codes, c0, n, W, a, b, packed[r - prow0])
        d0, d1, d2 = d2, d0, d1
        l0, l1 = l1, l0
        qq, q1r = q1r, qq
    for c in range(q0, q1):
        k = c - c0 + 1
        col = c % W + 1
        out_state[0, col] = d1[k]
        out_state[1, col] = d2[k]
        out_state[2, col] = l1[k]
        out_state[3, col] = q1r[k]


@njit(cache=True, nogil=True)
def boundary_reaction(reaction, W, state):
    """``reaction`` plus the forces rows 3 and 2 pass into the boundary, in the order
    :func:`stream_generate` adds them; ``state`` is the exit state after row 2 (D of rows 2
    and 3, LL and LR of row 2, ghost-padded)."""
    for i in range(1, W + 1):
        reaction += state[1, i]
    for i in range(1, W + 1):
        reaction += state[0, i]
        reaction += 0.5 * (state[2, i] + state[3, i])
    return reaction


@njit(cache=True, nogil=True)
def _unpack_bytes(n, prow, codes):
    """Bytes ``prow[0:n]`` into ``codes[0:4 n]`` (views: loops that start at 0 vectorise)."""
    for b in range(n):
        v = prow[b]
        codes[4 * b] = v & 3
        codes[4 * b + 1] = (v >> 2) & 3
        codes[4 * b + 2] = (v >> 4) & 3
        codes[4 * b + 3] = v >> 6


@njit(cache=True, nogil=True)
def _unpack_span(prow, i0, i1, codes):
    """Codes of columns ``[i0, i1)`` (whole bytes around them) into ``codes[i]``."""
    b0 = i0 >> 2
    _unpack_bytes(((i1 + 3) >> 2) - b0, prow[b0:], codes[4 * b0:])


@njit(cache=True, nogil=True)
def _copy(n, src, dst):
    for k in range(n):
        dst[k] = src[k]


# Per-site binary exponents (issue 26: heights beyond 2.5e4).  The bottom-up pass stores
# each site as mantissas (X, Y) and one int64 exponent E shared by both: true values
# X 2^E, Y 2^E with max(|X|, |Y|) in [1, 2) (E = _NEG_EXP for a site that does not move).
# A row's values may then span any number of decades (the per-row float64 scaling of the
# previous engine flushed values 2^1074 below the row's largest to zero).
_NEG_EXP = np.int64(-(1 << 62))
_LOG10_2 = math.log10(2.0)
_INF_BITS = np.int64(0x7FF0000000000000)
_EXP_MASK = np.int64(0x7FF)
_I52 = np.int64(52)
_I1023 = np.int64(1023)
_I2046 = np.int64(2046)
_IM1023 = np.int64(-1023)


@intrinsic
def _i64_as_f64(typingctx, x):
    """The float64 whose bits are the int64 ``x`` (a register move)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return sig, codegen


@intrinsic
def _f64_as_i64(typingctx, x):
    """The bits of the float64 ``x`` as an int64."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return sig, codegen


@njit(cache=True, inline="always")
def _pow2(d):
    """``2.0 ** d`` for integer ``d <= 1023`` built from its bits; 0.0 for ``d < -1022``
    (such a factor only ever multiplies a term below half an ulp of the term it is added
    to: see ``_make_displace_span``)."""
    d = max(d, _IM1023)
    return _i64_as_f64((d + _I1023) << _I52)


@njit(cache=True, inline="always")
def _normalise(x, e):
    """``x 2^e`` as (mantissa in [1, 2), exponent), exactly; 0 gets the exponent _NEG_EXP."""
    bx = _f64_as_i64(x) & _MASK_ABS
    b = bx >> _I52
    return x * _i64_as_f64((_I2046 - b) << _I52), (e + b - _I1023) if bx != 0 else _NEG_EXP


def _make_displace_span_row_scaled(p):
    """``_displace_span_row_scaled`` for rows of parity ``p`` (a constant: the neighbour offsets are
    then known to LLVM, which vectorises the loop)."""

    def displace_span(n, s1, s2, X1, Y1, Y2, codes, Xc, Yc):
        """Sites ``0 <= k < n`` of a run of columns ``i0 + k``, on views that start there:
        ``X1 = x1[i0:]``, ``Y1 = y1[i0:]`` (so ``k + p`` is column ``i0 + k + p - 1``,
        ghost-padded), ``Y2 = y2[i0 + 1:]``, ``codes = codes[i0:]``, ``Xc = xc[i0 + 1:]``.

        Views rather than a start index: with a loop that starts at a run-time index the
        vectorised loop ran ~5x slower (measured; LLVM's code for an unknown start).
        The arithmetic of ``_site_displacement`` with ``eps = 0`` (``v - 0.0 == v``
        exactly, signed zeros included); the row ``r - 2`` X is never needed.
        """
        for k in range(n):
            c = codes[k]
            yd = s2 * Y2[k]
            xll = s1 * X1[k + p]
            yll = s1 * Y1[k + p]
            xlr = s1 * X1[k + p + 1]
            ylr = s1 * Y1[k + p + 1]
            cd = -yd - 0.0
            cll = -0.5 * (xll + yll) - 0.0
            clr = 0.5 * (xlr - ylr) - 0.0
            xs = clr - cll
            xl = cd - 2.0 * cll
            xr = 2.0 * clr - cd
            Xc[k] = xs if c == CONFIG_S else (xl if c == CONFIG_L else xr)
            Yc[k] = -(cll + clr) if c == CONFIG_S else -cd

    return njit(cache=True, nogil=True)(displace_span)


_row_span_even = _make_displace_span_row_scaled(0)
_row_span_odd = _make_displace_span_row_scaled(1)


@njit(cache=True, nogil=True)
def _displace_span_row_scaled(i0, i1, p, s1, s2, x1, y1, y2, codes, xc, yc):
    """Columns ``[i0, i1)`` of a row in one float64 scale (ghost-padded rows, no stretched
    bond): the fast path, while the row's values span few enough decades."""
    n = i1 - i0
    if p == 0:
        _row_span_even(n, s1, s2, x1[i0:], y1[i0:], y2[i0 + 1:], codes[i0:], xc[i0 + 1:],
                            yc[i0 + 1:])
    else:
        _row_span_odd(n, s1, s2, x1[i0:], y1[i0:], y2[i0 + 1:], codes[i0:], xc[i0 + 1:],
                           yc[i0 + 1:])


def _make_displace_span(p):
    """``_displace_span`` for rows of parity ``p`` (a constant: the neighbour offsets are
    then known to LLVM, which vectorises the loop)."""

    def displace_span(n, X1, Y1, EX1, EY1, Y2, EY2, codes, Xc, Yc, EXc, EYc, e_ref, Dx, Dy):
        """Sites ``0 <= k < n`` of a run of columns ``i0 + k``, on views that start there:
        ``X1 = x1[i0:]`` (and ``Y1``, ``EX1``, ``EY1``: so ``k + p`` is column
        ``i0 + k + p - 1``, ghost-padded), ``Y2 = y2[i0 + 1:]`` (and ``EY2``),
        ``codes = codes[i0:]``, ``Xc = xc[i0 + 1:]`` (and ``Yc``, ``EXc``, ``EYc``);
        ``Dx``, ``Dy`` receive the same values in the common scale ``2^e_ref`` (for the row
        sums; those below 2^-1022 of it dropped to 0), which saves a pass over the row.

        Per-value exponents: every stored X and Y is a mantissa in [1, 2) (or 0, with the
        exponent _NEG_EXP) times 2^E, X and Y of a site with exponents of their own (a site
        on a chain of D supports keeps its δy while its δx grows without bound).  A sum of
        two values (``X + Y`` of a lower site; the chosen pair of support terms: S: LL, LR;
        L: D, LL; R: LR, D) is formed at the larger exponent of its two nonzero terms, the
        smaller term times 2^(difference), or 0 when that factor would be below 2^-1022:
        a nonzero term in its own scale is at least 2^-55 (mantissas in [1, 2); an exact
        cancellation gives 0 and then does not count), so the dropped term is below half an
        ulp of the kept one and the rounded sum is the kept term either way.  Every value
        is therefore the one float64 arithmetic with an unbounded exponent range gives, and
        equals the previous engine's (the same operations on the same values times powers
        of two) bit for bit wherever that one met no subnormal.
        """
        for k in range(n):
            c = codes[k]
            xa = X1[k + p]
            ya = Y1[k + p]
            xb = X1[k + p + 1]
            yb = Y1[k + p + 1]
            exa = EX1[k + p]
            eya = EY1[k + p]
            exb = EX1[k + p + 1]
            eyb = EY1[k + p + 1]
            ea = max(exa, eya)
            eb = max(exb, eyb)
            cll = -0.5 * (xa * _pow2(exa - ea) + ya * _pow2(eya - ea))
            clr = 0.5 * (xb * _pow2(exb - eb) - yb * _pow2(eyb - eb))
            cd = -Y2[k]
            ed = EY2[k]
            ell = ea if cll != 0.0 else _NEG_EXP
            elr = eb if clr != 0.0 else _NEG_EXP
            ex = max(ell, elr) if c == CONFIG_S else (max(ed, ell) if c == CONFIG_L
                                                      else max(elr, ed))
            sd = cd * _pow2(ed - ex)
            sll = cll * _pow2(ell - ex)
            slr = clr * _pow2(elr - ex)
            xs = slr - sll
            xl = sd - 2.0 * sll
            xr = 2.0 * slr - sd
            x = xs if c == CONFIG_S else (xl if c == CONFIG_L else xr)
            y = -(sll + slr) if c == CONFIG_S else -cd
            ey = ex if c == CONFIG_S else ed
            bx = _f64_as_i64(x) & _MASK_ABS
            by = _f64_as_i64(y) & _MASK_ABS
            kx = bx >> _I52
            ky = by >> _I52
            Xc[k] = x * _i64_as_f64((_I2046 - kx) << _I52)
            Yc[k] = y * _i64_as_f64((_I2046 - ky) << _I52)
            EXc[k] = (ex + kx - _I1023) if bx != 0 else _NEG_EXP
            EYc[k] = (ey + ky - _I1023) if by != 0 else _NEG_EXP
            Dx[k] = x * _pow2(min(ex - e_ref, _I1023))
            Dy[k] = y * _pow2(min(ey - e_ref, _I1023))

    return njit(cache=True, nogil=True)(displace_span)


_displace_span_even = _make_displace_span(0)
_displace_span_odd = _make_displace_span(1)


@njit(cache=True, nogil=True)
def _displace_span(i0, i1, p, x1, y1, ex1, ey1, y2, ey2, codes, xc, yc, exc, eyc, e_ref, dx, dy):
    """Columns ``[i0, i1)`` of a row (ghost-padded rows, no stretched bond); ``dx``, ``dy``
    (views at the run's place in visit order) get them in the scale ``2^e_ref``."""
    n = i1 - i0
    if p == 0:
        _displace_span_even(n, x1[i0:], y1[i0:], ex1[i0:], ey1[i0:], y2[i0 + 1:], ey2[i0 + 1:],
                            codes[i0:], xc[i0 + 1:], yc[i0 + 1:], exc[i0 + 1:], eyc[i0 + 1:],
                            e_ref, dx, dy)
    else:
        _displace_span_odd(n, x1[i0:], y1[i0:], ex1[i0:], ey1[i0:], y2[i0 + 1:], ey2[i0 + 1:],
                           codes[i0:], xc[i0 + 1:], yc[i0 + 1:], exc[i0 + 1:], eyc[i0 + 1:],
                           e_ref, dx, dy)


@njit(cache=True, nogil=True)
def _scaled_copy(n, X, Y, EX, EY, e_ref, dx, dy):
    """``dx[k] = X[k] 2^(EX[k] - e_ref)`` (and ``dy``), ``k < n``: the run in one common scale,
    values below 2^-1022 of it dropped to 0."""
    for k in range(n):
        dx[k] = X[k] * _pow2(min(EX[k] - e_ref, _I1023))
        dy[k] = Y[k] * _pow2(min(EY[k] - e_ref, _I1023))


@njit(cache=True, nogil=True)
def _max_exponent(n, E):
    m = _NEG_EXP
    for k in range(n):
        m = max(m, E[k])
    return m


@njit(cache=True, nogil=True)
def _count_run(n, i0, W, r, apex_i, apex_row, h, check_cone, Yv):
    """Cone sites, and those with δy == 0 and δy > 0, among columns ``i0 + k``, ``k < n``
    (``Yv = yc[i0 + 1:]``: a loop from 0, which vectorises)."""
    n_cone = 0
    n_zero = 0
    n_pos = 0
    Yi = Yv.view(np.int64)
    q = (r & 1) - (apex_row & 1)
    for k in range(n):
        delta = 2 * (i0 + k - apex_i) + q
        if delta >= W:
            delta -= 2 * W
        elif delta < -W:
            delta += 2 * W
        inside = (not check_cone) or (abs(delta) <= h)
        bits = Yi[k]
        n_cone += 1 if inside else 0
        n_zero += 1 if inside and (bits & _MASK_ABS) == 0 else 0
        n_pos += 1 if inside and bits > 0 else 0
    return n_cone, n_zero, n_pos


@njit(cache=True, nogil=True)
def _count_span(i0, i1, W, r, apex_i, apex_row, h, check_cone, Yc):
    """Cone sites, and those with δy == 0 and δy > 0, among columns ``[i0, i1)``."""
    return _count_run(i1 - i0, i0, W, r, apex_i, apex_row, h, check_cone, Yc[i0 + 1:])


@njit(cache=True, inline="always")
def _visit_run(r, W, apex_i, apex_row):
    """(n_visit, start) of row ``r``: the columns with ``|delta| <= h + 1``, one periodic run."""
    h = r - apex_row
    if h < 0:
        return 0, 0
    if h >= W - 1:
        return W, 0
    n_visit = h + 2 if h + 2 < W else W
    start = apex_i - (h + 2) // 2
    if start < 0:
        start += W
    return n_visit, start


@njit(cache=True, nogil=True)
def _unpack_run(prow, r, W, apex_i, apex_row, codes):
    """Codes of row ``r``'s visited run (both pieces) into ``codes[i]``."""
    n_visit, start = _visit_run(r, W, apex_i, apex_row)
    if n_visit > 0:
        end1 = min(start + n_visit, W)
        _unpack_span(prow, start, end1, codes)
        if start + n_visit > W:
            _unpack_span(prow, 0, start + n_visit - W, codes)


@njit(cache=True, nogil=True)
def _chunk_sums_into(y, x, n, out):
    """The :data:`CHUNK` sums of ``y²`` and ``x²`` over ``[0, n)`` into ``out[j, 0]``,
    ``out[j, 1]`` (``out`` at least (ceil(n / CHUNK), 2)); returns their number.

    Sequential within each chunk, as the 0.1 kernel sums; two chunks side by side
    (independent dependency chains: the sums run at twice the speed of one floating-point
    addition's latency)."""
    j = 0
    c0 = 0
    while c0 + 2 * CHUNK <= n:
        ya = 0.0
        xa = 0.0
        yb = 0.0
        xb = 0.0
        for k in range(c0, c0 + CHUNK):
            ya += y[k] * y[k]
            xa += x[k] * x[k]
            yb += y[k + CHUNK] * y[k + CHUNK]
            xb += x[k + CHUNK] * x[k + CHUNK]
        out[j, 0] = ya
        out[j, 1] = xa
        out[j + 1, 0] = yb
        out[j + 1, 1] = xb
        j += 2
        c0 += 2 * CHUNK
    while c0 < n:
        ya = 0.0
        xa = 0.0
        for k in range(c0, min(n, c0 + CHUNK)):
            ya += y[k] * y[k]
            xa += x[k] * x[k]
        out[j, 0] = ya
        out[j, 1] = xa
        j += 1
        c0 += CHUNK
    return j


@njit(cache=True, nogil=True)
def _chunk_sums(y, x, n, buf):
    """(Σ y², Σ x²) over ``[0, n)`` in the order of ``displace_stream``: the chunk sums of
    :func:`_chunk_sums_into` (``buf`` its scratch) added in order, as the 0.1 kernel does."""
    m = _chunk_sums_into(y, x, n, buf)
    sy = 0.0
    sx = 0.0
    for j in range(m):
        sy += buf[j, 0]
        sx += buf[j, 1]
    return sy, sx


@njit(cache=True, nogil=True)
def _abs_max(x, y, n):
    """(max(|x|, |y|), max |y|, smallest nonzero |x| or |y|: inf if none) over ``[0, n)``:
    compared as integers (the bits of non-negative doubles order like their values), so
    that the loop vectorises."""
    xi = x.view(np.int64)
    yi = y.view(np.int64)
    m = np.int64(0)
    my = np.int64(0)
    mn = _INF_BITS
    for k in range(n):
        ax = xi[k] & _MASK_ABS
        ay = yi[k] & _MASK_ABS
        m = max(m, max(ax, ay))
        my = max(my, ay)
        mn = min(mn, min(ax if ax != 0 else _INF_BITS, ay if ay != 0 else _INF_BITS))
    out = np.empty(3, dtype=np.int64)
    out[0] = m
    out[1] = my
    out[2] = mn
    f = out.view(np.float64)
    return f[0], f[1], f[2]


@njit(cache=True, inline="always")
def _periodic_ghosts(row, W):
    """The ghost entries of a ghost-padded periodic row (index ``i + 1`` is column ``i``)."""
    row[0] = row[W]
    row[W + 1] = row[1]


@njit(cache=True, inline="always")
def _hist_bin(y, g, e_row, hist_log10_min, inv_bin, nb):
    """Histogram bin (0 .. nb - 1, the ends open) of ``log10 |y 2^g|``, ``y != 0``, formed as
    the previous engine forms it from its row-scaled value: frexp's exponent relative to the
    row exponent ``e_row``, then the row exponent (``g = e_row`` for a row-scaled value)."""
    m, k1 = math.frexp(abs(y))
    rel = k1 + g - e_row
    lg = (math.log2(m) + rel + e_row) * _LOG10_2
    b = int(math.floor((lg - hist_log10_min) * inv_bin)) + 1
    if b < 0:
        b = 0
    if b > nb - 1:
        b = nb - 1
    return b


#: The fast path computes a row in one float64 scale while every nonzero input, in that scale,
#: is at least 2^-WIDE_BELOW_LOG2: a 2x2 solve then forms nothing below 2^-(900 + 1 + 2 x 53)
#: (a halving and two cancellations), a normal number, so every result is exactly what
#: unbounded-exponent float64 gives.  A row whose inputs fall below it, or whose rescaling
#: would push a stored value below it, switches (with the rows the next rows read) to
#: per-value exponents, for good, converted exactly from values still in range.
WIDE_BELOW_LOG2 = 900


@njit(cache=True, nogil=True)
def _to_per_value(x, e, gx):
    """Row ``x`` (in the scale 2^e) as mantissas in [1, 2) and exponents ``gx``, exactly."""
    for i in range(x.shape[0]):
        x[i], gx[i] = _normalise(x[i], e)


@njit(cache=True, nogil=True)
def stream_displace(W, H, r_lo, r_hi, packed, prow0, mode, apex_i, apex_row, bond_kind, eps,
                    rescale_log2, hist_rows, hist_log10_min, bins_per_decade, X, Y, EX, EY,
                    exps, codes, hist_state, row_log2_sum_y2, row_log2_sum_x2, row_log2_max_y,
                    row_exponent, row_cone, row_zero, row_positive, hist_zero, hist_positive,
                    hist_negative, last_rows, sx_buf, sy_buf):
    """Bottom-up displacements of rows ``r_lo .. r_hi`` (inclusive), codes ``packed[r - prow0]``.

    The ring ``X``, ``Y``, ``EX``, ``EY`` (each (3, W + 2), ghost-padded, row ``r`` at
    ``r % 3``), the row scales ``exps`` (3,) and ``hist_state`` (2,: the next histogram
    row's index; 1 once the rows hold per-value exponents) carry the state from one call to
    the next.  Two representations, one set of numbers:

    * **row-scaled** (the fast path, while a row's values span few enough decades, see
      :data:`WIDE_BELOW_LOG2`): ``X``, ``Y`` are row ``r``'s values divided by
      ``2^exps[r % 3]``, exactly the previous engine's ``displace_stream`` (``EX``, ``EY``
      unused);
    * **per-value exponents** (from the first row whose spread needs them, for good):
      ``X 2^EX``, ``Y 2^EY`` (``_make_displace_span``), any spread.

    ``exps`` are the previous engine's row scales in both, and the row statistics (sums of
    squares, maxima) are computed in them in its order: every output is that kernel's, bit
    for bit, wherever its float64 rows met no subnormal, and the values, zero counts and
    histograms are those of float64 with an unbounded exponent range at any height.  A row
    whose largest value falls 2^400 below its scale gets a new scale (the previous engine
    never rescaled down: it lost such rows to subnormals).
    """
    nb = hist_positive.shape[1]
    inv_bin = float(bins_per_decade)
    # Separate one-dimensional rows, rotated by reference (see stream_generate).
    r0 = r_lo
    x0 = X[r0 % 3].copy()
    x1 = X[(r0 - 1) % 3].copy()
    x2 = X[(r0 - 2) % 3].copy()
    y0 = Y[r0 % 3].copy()
    y1 = Y[(r0 - 1) % 3].copy()
    y2 = Y[(r0 - 2) % 3].copy()
    gx0 = EX[r0 % 3].copy()
    gx1 = EX[(r0 - 1) % 3].copy()
    gx2 = EX[(r0 - 2) % 3].copy()
    gy0 = EY[r0 % 3].copy()
    gy1 = EY[(r0 - 1) % 3].copy()
    gy2 = EY[(r0 - 2) % 3].copy()
    e1 = exps[(r0 - 1) % 3]
    e2 = exps[(r0 - 2) % 3]
    wide = hist_state[1] != 0
    low = math.ldexp(1.0, -400)
    tiny = math.ldexp(1.0, -WIDE_BELOW_LOG2)
    # smallest nonzero stored value of the two rows below (the fast path's inputs)
    m1 = _abs_max(x1[1:], y1[1:], W)[2]
    m2 = _abs_max(x2[1:], y2[1:], W)[2]
    # Codes are unpacked one row ahead: reading bytes just stored by the unpacking loop in
    # wider, misaligned loads defeats store-to-load forwarding and stalled the span ~10x.
    codes_next = np.zeros_like(codes)
    chunk_buf = np.empty((W // CHUNK + 2, 2))
    if r_hi >= r_lo:
        _unpack_run(packed[r_lo - prow0], r_lo, W, apex_i, apex_row, codes)
    for r in range(r_lo, r_hi + 1):
        if r + 1 <= r_hi:
            _unpack_run(packed[r + 1 - prow0], r + 1, W, apex_i, apex_row, codes_next)
        e_new = max(e1, e2)
        h = r - apex_row
        p = r & 1
        xc = x0
        yc = y0
        gxc = gx0
        gyc = gy0
        if h < 0:
            n_visit = 0
            start = 0
        elif h >= W - 1:
            n_visit = W
            start = 0
        else:
            n_visit = h + 2 if h + 2 < W else W
            start = apex_i - (h + 2) // 2
            if start < 0:
                start += W
        check_cone = h < W
        # The visited run as at most two contiguous pieces [start, end1) and [0, end2).
        end1 = min(start + n_visit, W)
        end2 = start + n_visit - W if start + n_visit > W else 0
        n1 = end1 - start
        if not wide and n_visit > 0 and (m1 * math.ldexp(1.0, int(e1 - e_new)) < tiny
                                         or m2 * math.ldexp(1.0, int(e2 - e_new)) < tiny):
            # this row's inputs would leave the fast path's range: rows r - 1 and r - 2 to
            # per-value form (exact: their stored values are still normal numbers)
            _to_per_value(x1, e1, gx1)
            _to_per_value(y1, e1, gy1)
            _to_per_value(x2, e2, gx2)
            _to_per_value(y2, e2, gy2)
            wide = True
        if wide and n_visit > 0:
            # the visited run, contiguous in visit order and in the row scale e_new, goes
            # to sx_buf / sy_buf for the order-dependent sums
            _displace_span(start, end1, p, x1, y1, gx1, gy1, y2, gy2, codes, xc, yc, gxc, gyc,
                           e_new, sx_buf, sy_buf)
            if end2 > 0:
                _displace_span(0, end2, p, x1, y1, gx1, gy1, y2, gy2, codes, xc, yc, gxc, gyc,
                               e_new, sx_buf[n1:], sy_buf[n1:])
            if mode == MODE_BOND_STRETCH and r == apex_row:
                # the stretched bond's site, in the row scale e_new
                i = apex_i
                ill, ilr = _lower_columns(i, p, W)
                e_d, e_ll, e_lr = _stretch(mode, r, i, apex_row, apex_i, bond_kind,
                                           math.ldexp(eps, int(-e_new)))
                x, y = _site_displacement(_packed_config(packed, r - prow0, i),
                                          x2[i + 1] * _pow2(min(gx2[i + 1] - e_new, _I1023)),
                                          y2[i + 1] * _pow2(min(gy2[i + 1] - e_new, _I1023)),
                                          x1[ill + 1] * _pow2(min(gx1[ill + 1] - e_new, _I1023)),
                                          y1[ill + 1] * _pow2(min(gy1[ill + 1] - e_new, _I1023)),
                                          x1[ilr + 1] * _pow2(min(gx1[ilr + 1] - e_new, _I1023)),
                                          y1[ilr + 1] * _pow2(min(gy1[ilr + 1] - e_new, _I1023)),
                                          e_d, e_ll, e_lr)
                xc[i + 1], gxc[i + 1] = _normalise(x, e_new)
                yc[i + 1], gyc[i + 1] = _normalise(y, e_new)
                kv = i - start if i >= start else i + W - start
                sx_buf[kv] = x
                sy_buf[kv] = y
        elif n_visit > 0:
            s1 = math.ldexp(1.0, int(e1 - e_new))
            s2 = math.ldexp(1.0, int(e2 - e_new))
            _displace_span_row_scaled(start, end1, p, s1, s2, x1, y1, y2, codes, xc, yc)
            if end2 > 0:
                _displace_span_row_scaled(0, end2, p, s1, s2, x1, y1, y2, codes, xc, yc)
            if mode == MODE_BOND_STRETCH and r == apex_row:
                i = apex_i
                ill, ilr = _lower_columns(i, p, W)
                e_d, e_ll, e_lr = _stretch(mode, r, i, apex_row, apex_i, bond_kind,
                                           math.ldexp(eps, int(-e_new)))
                x, y = _site_displacement(_packed_config(packed, r - prow0, i),
                                          s2 * x2[i + 1], s2 * y2[i + 1],
                                          s1 * x1[ill + 1], s1 * y1[ill + 1],
                                          s1 * x1[ilr + 1], s1 * y1[ilr + 1],
                                          e_d, e_ll, e_lr)
                xc[i + 1] = x
                yc[i + 1] = y
            _copy(n1, xc[start + 1:], sx_buf)
            _copy(n1, yc[start + 1:], sy_buf)
            if end2 > 0:
                _copy(end2, xc[1:], sx_buf[n1:])
                _copy(end2, yc[1:], sy_buf[n1:])
        sy, sx = _chunk_sums(sy_buf, sx_buf, n_visit, chunk_buf)
        vmax, ymax, vmin = _abs_max(sx_buf, sy_buf, n_visit)
        e_sum = e_new
        if wide and vmax < low and n_visit > 0:
            g_max = max(_max_exponent(n1, gxc[start + 1:]), _max_exponent(n1, gyc[start + 1:]))
            if end2 > 0:
                g_max = max(g_max, _max_exponent(end2, gxc[1:]), _max_exponent(end2, gyc[1:]))
            if g_max != _NEG_EXP:
                # rescale down: the row's values are far below its scale
                e_sum = g_max + 1
                _scaled_copy(n1, xc[start + 1:], yc[start + 1:], gxc[start + 1:],
                             gyc[start + 1:], e_sum, sx_buf, sy_buf)
                if end2 > 0:
                    _scaled_copy(end2, xc[1:], yc[1:], gxc[1:], gyc[1:], e_sum, sx_buf[n1:],
                                 sy_buf[n1:])
                sy, sx = _chunk_sums(sy_buf, sx_buf, n_visit, chunk_buf)
                vmax, ymax, vmin = _abs_max(sx_buf, sy_buf, n_visit)
        n_cone, n_zero, n_pos = _count_span(start, end1, W, r, apex_i, apex_row, h,
                                            check_cone, yc)
        if end2 > 0:
            m_cone, m_zero, m_pos = _count_span(0, end2, W, r, apex_i, apex_row, h,
                                                check_cone, yc)
            n_cone += m_cone
            n_zero += m_zero
            n_pos += m_pos
        e_row = e_sum
        k2 = 0
        if vmax > math.ldexp(1.0, rescale_log2):
            _, k2 = math.frexp(vmax)
            e_row = e_sum + k2
            if not wide and vmin * math.ldexp(1.0, -k2) < tiny:
                # rescaling would push values out of the fast path's range: this row (from
                # its values in the scale e_new) and row r - 1 to per-value form instead
                _to_per_value(xc, e_new, gxc)
                _to_per_value(yc, e_new, gyc)
                _to_per_value(x1, e1, gx1)
                _to_per_value(y1, e1, gy1)
                wide = True
            elif not wide:
                for k in range(n_visit):
                    i = start + k
                    if i >= W:
                        i -= W
                    xc[i + 1] = math.ldexp(xc[i + 1], -k2)
                    yc[i + 1] = math.ldexp(yc[i + 1], -k2)
                vmin = vmin * math.ldexp(1.0, -k2)
        _periodic_ghosts(xc, W)
        _periodic_ghosts(yc, W)
        _periodic_ghosts(gxc, W)
        _periodic_ghosts(gyc, W)
        row_exponent[r] = e_row
        row_log2_sum_y2[r] = math.log2(sy) + 2 * e_sum if sy > 0.0 else -np.inf
        row_log2_sum_x2[r] = math.log2(sx) + 2 * e_sum if sx > 0.0 else -np.inf
        row_log2_max_y[r] = _log2_abs(ymax, e_sum) if ymax > 0.0 else -np.inf
        row_cone[r] = n_cone
        row_zero[r] = n_zero
        row_positive[r] = n_pos
        hi = hist_state[0]
        if hi < hist_rows.shape[0] and hist_rows[hi] == r:
            for k in range(n_visit):
                i = start + k
                if i >= W:
                    i -= W
                if check_cone and abs(_cone_delta(i, r, W, apex_i, apex_row)) > h:
                    continue
                y = yc[i + 1]
                if y == 0.0:
                    hist_zero[hi] += 1
                    continue
                b = _hist_bin(y, gyc[i + 1] if wide else e_row, e_row, hist_log10_min,
                              inv_bin, nb)
                if y > 0.0:
                    hist_positive[hi, b] += 1
                else:
                    hist_negative[hi, b] += 1
            hist_state[0] = hi + 1
        if r >= H - 2:
            j = r - (H - 2)
            for i in range(W):
                if wide:
                    last_rows[j, 0, i] = xc[i + 1] * _pow2(min(gxc[i + 1] - e_row, _I1023))
                    last_rows[j, 1, i] = yc[i + 1] * _pow2(min(gyc[i + 1] - e_row, _I1023))
                else:
                    last_rows[j, 0, i] = xc[i + 1]
                    last_rows[j, 1, i] = yc[i + 1]
        # rotate: row r becomes r - 1 of the next row; the old r - 2 is the next scratch
        x0, x1, x2 = x2, x0, x1
        y0, y1, y2 = y2, y0, y1
        gx0, gx1, gx2 = gx2, gx0, gx1
        gy0, gy1, gy2 = gy2, gy0, gy1
        e1, e2 = e_row, e1
        m1, m2 = vmin, m1
        codes, codes_next = codes_next, codes
    hist_state[1] = 1 if wide else 0
    r1 = r_hi + 1
    X[r1 % 3] = x0
    X[(r1 - 1) % 3] = x1
    X[(r1 - 2) % 3] = x2
    Y[r1 % 3] = y0
    Y[(r1 - 1) % 3] = y1
    Y[(r1 - 2) % 3] = y2
    EX[r1 % 3] = gx0
    EX[(r1 - 1) % 3] = gx1
    EX[(r1 - 2) % 3] = gx2
    EY[r1 % 3] = gy0
    EY[(r1 - 1) % 3] = gy1
    EY[(r1 - 2) % 3] = gy2
    exps[(r1 - 1) % 3] = e1
    exps[(r1 - 2) % 3] = e2


# ---------------------------------------------------------------------------------------------
# The bottom-up pass on two threads (per-value rows; see "Two threads on the bottom-up pass"
# in the module docstring and exact._propagate_bottom_up)
# ---------------------------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _wrapped_pieces(c_lo, c_hi, W):
    """Columns ``[c_lo, c_hi)`` (unwrapped, ``c_hi - c_lo <= W``) as at most two pieces of
    absolute columns: ``(a1, b1, a2, b2)`` with ``[a2, b2)`` empty when they do not wrap."""
    a = c_lo % W
    n = c_hi - c_lo
    if n <= 0:
        return 0, 0, 0, 0
    if a + n <= W:
        return a, a + n, 0, 0
    return a, W, 0, a + n - W


@njit(cache=True, inline="always")
def _part_columns(r, W, apex_i, apex_row, w_lo, w_hi):
    """(n_visit, first column of the run, and the run's columns within the window
    ``[w_lo, w_hi)``: ``c_lo``, ``c_hi``), unwrapped, of row ``r`` (at or above the apex)."""
    h = r - apex_row
    n_visit = h + 2 if h + 2 < W else W
    s_u = apex_i - (h + 2) // 2
    return n_visit, s_u, max(s_u, w_lo), min(s_u + n_visit, w_hi)


@njit(cache=True, nogil=True)
def _unpack_part(prow, r, W, apex_i, apex_row, w_lo, w_hi, codes):
    """Codes of row ``r``'s run within the window into ``codes[column]``."""
    _, _, c_lo, c_hi = _part_columns(r, W, apex_i, apex_row, w_lo, w_hi)
    p1, q1, p2, q2 = _wrapped_pieces(c_lo, c_hi, W)
    if q1 > p1:
        _unpack_span(prow, p1, q1, codes)
    if q2 > p2:
        _unpack_span(prow, p2, q2, codes)


@njit(cache=True, nogil=True)
def stream_displace_part(W, r_lo, r_hi, packed, prow0, apex_i, apex_row, X, Y, EX, EY, e_ref,
                         w_lo, w_hi, k_lo, k_hi, own_lo, own_hi, nX, nY, nEX, nEY, frows, erows,
                         codes, codes_next, sx_buf, sy_buf, hist_rows, hist_first,
                         hist_log10_min, bins_per_decade, hz, hp, hn, vmax_out, ymax_out,
                         gmax_out, counts_out, chunks_out, nchunks_out):
    """One thread's part of rows ``r_lo .. r_hi`` of the per-value bottom-up pass.

    The rows are those of :func:`stream_displace` with per-value exponents, no stretched
    bond and no rescaling within them (the caller checks the last with
    :func:`stream_combine_parts` and redoes the rows on one thread where one happened),
    so every row is formed in the one scale ``2^e_ref``.  This thread computes the visited
    runs' sites in the window of columns ``[w_lo, w_hi)`` (unwrapped: column ``c mod W``)
    on its own ghost-padded rows ``frows`` (6, W + 2; X and Y of three rows) and ``erows``
    (6, W + 2, int64; EX and EY), read
    from ``X, Y, EX, EY`` at the start (the shared ring, row ``r`` at ``r % 3``).  Beyond
    the window it reads whatever its rows hold, so the values within about half a column
    per row of a window edge that lies inside a run are wrong (as in
    :func:`stream_generate_window`); the caller places the windows so that every site this
    part counts, visit positions ``[k_lo, min(k_hi, n_visit))`` of each row (``k_hi < 0``:
    to the run's end), and every exit column ``[own_lo, own_hi)`` lies far enough inside.

    Per row ``t = r - r_lo``: ``vmax_out``, ``ymax_out`` (as :func:`_abs_max`, in the
    scale ``2^e_ref``), ``gmax_out`` (the largest exponent, only where ``vmax`` is below
    2^-400), ``counts_out[t]`` (cone, zero, positive sites), the :data:`CHUNK` sums of the
    visited run's ``y²``, ``x²`` in visit order ``chunks_out[t, j]`` (``k_lo`` must be a
    multiple of CHUNK) and their number ``nchunks_out[t]``; histogram rows (``hist_rows``
    from index ``hist_first``) counted into ``hz``, ``hp``, ``hn`` as :func:`stream_displace`
    counts them.  At the end the three rows go, on the columns ``[own_lo, own_hi)``, to the
    next ring ``nX, nY, nEX, nEY``.
    """
    nb = hp.shape[1]
    inv_bin = float(bins_per_decade)
    low = math.ldexp(1.0, -400)
    x0, x1, x2, y0, y1, y2 = frows[0], frows[1], frows[2], frows[3], frows[4], frows[5]
    gx0, gx1, gx2, gy0, gy1, gy2 = erows[0], erows[1], erows[2], erows[3], erows[4], erows[5]
    # the window's columns of the shared ring (a margin of 2 for the neighbours read)
    a1, b1, a2, b2 = _wrapped_pieces(w_lo - 2, w_hi + 2, W)
    for (s, dst, src) in ((r_lo % 3, x0, X), ((r_lo - 1) % 3, x1, X), ((r_lo - 2) % 3, x2, X),
                          (r_lo % 3, y0, Y), ((r_lo - 1) % 3, y1, Y), ((r_lo - 2) % 3, y2, Y)):
        for c in range(a1 + 1, b1 + 1):
            dst[c] = src[s, c]
        for c in range(a2 + 1, b2 + 1):
            dst[c] = src[s, c]
    for (s, dst, src) in ((r_lo % 3, gx0, EX), ((r_lo - 1) % 3, gx1, EX),
                          ((r_lo - 2) % 3, gx2, EX), (r_lo % 3, gy0, EY),
                          ((r_lo - 1) % 3, gy1, EY), ((r_lo - 2) % 3, gy2, EY)):
        for c in range(a1 + 1, b1 + 1):
            dst[c] = src[s, c]
        for c in range(a2 + 1, b2 + 1):
            dst[c] = src[s, c]
    for (dst, src) in ((x0, x0), (x1, x1), (x2, x2), (y0, y0), (y1, y1), (y2, y2)):
        dst[0] = src[W]
        dst[W + 1] = src[1]
    for (dst, src) in ((gx0, gx0), (gx1, gx1), (gx2, gx2), (gy0, gy0), (gy1, gy1), (gy2, gy2)):
        dst[0] = src[W]
        dst[W + 1] = src[1]
    hi = hist_first
    # codes one row ahead (see stream_displace: store-to-load forwarding)
    _unpack_part(packed[r_lo - prow0], r_lo, W, apex_i, apex_row, w_lo, w_hi, codes)
    for r in range(r_lo, r_hi + 1):
        t = r - r_lo
        h = r - apex_row
        p = r & 1
        n_visit, s_u, c_lo, c_hi = _part_columns(r, W, apex_i, apex_row, w_lo, w_hi)
        p1, q1, p2, q2 = _wrapped_pieces(c_lo, c_hi, W)
        if r + 1 <= r_hi:
            _unpack_part(packed[r + 1 - prow0], r + 1, W, apex_i, apex_row, w_lo, w_hi,
                         codes_next)
        k0 = c_lo - s_u                              # visit position of c_lo
        if q1 > p1:
            _displace_span(p1, q1, p, x1, y1, gx1, gy1, y2, gy2, codes, x0, y0, gx0, gy0,
                           e_ref, sx_buf[k0:], sy_buf[k0:])
        if q2 > p2:
            _displace_span(p2, q2, p, x1, y1, gx1, gy1, y2, gy2, codes, x0, y0, gx0, gy0,
                           e_ref, sx_buf[k0 + q1 - p1:], sy_buf[k0 + q1 - p1:])
        _periodic_ghosts(x0, W)
        _periodic_ghosts(y0, W)
        _periodic_ghosts(gx0, W)
        _periodic_ghosts(gy0, W)
        # the statistics of visit positions [k_lo, k_end)
        k_end = n_visit if k_hi < 0 else min(k_hi, n_visit)
        m = k_end - k_lo
        if m > 0:
            nchunks_out[t] = _chunk_sums_into(sy_buf[k_lo:], sx_buf[k_lo:], m, chunks_out[t])
            vmax, ymax, _ = _abs_max(sx_buf[k_lo:], sy_buf[k_lo:], m)
        else:
            nchunks_out[t] = 0
            vmax, ymax = 0.0, 0.0
        vmax_out[t] = vmax
        ymax_out[t] = ymax
        s1, e1, s2, e2 = _wrapped_pieces(s_u + k_lo, s_u + k_end, W)
        g = _NEG_EXP
        if vmax < low and m > 0:
            g = max(_max_exponent(e1 - s1, gx0[s1 + 1:]), _max_exponent(e1 - s1, gy0[s1 + 1:]))
            if e2 > s2:
                g = max(g, _max_exponent(e2 - s2, gx0[s2 + 1:]),
                        _max_exponent(e2 - s2, gy0[s2 + 1:]))
        gmax_out[t] = g
        n_cone, n_zero, n_pos = 0, 0, 0
        if e1 > s1:
            n_cone, n_zero, n_pos = _count_span(s1, e1, W, r, apex_i, apex_row, h, h < W, y0)
        if e2 > s2:
            m_cone, m_zero, m_pos = _count_span(s2, e2, W, r, apex_i, apex_row, h, h < W, y0)
            n_cone += m_cone
            n_zero += m_zero
            n_pos += m_pos
        counts_out[t, 0] = n_cone
        counts_out[t, 1] = n_zero
        counts_out[t, 2] = n_pos
        if hi < hist_rows.shape[0] and hist_rows[hi] == r:
            for kk in range(k_lo, k_end):
                i = (s_u + kk) % W
                if h < W and abs(_cone_delta(i, r, W, apex_i, apex_row)) > h:
                    continue
                y = y0[i + 1]
                if y == 0.0:
                    hz[hi] += 1
                    continue
                b = _hist_bin(y, gy0[i + 1], e_ref, hist_log10_min, inv_bin, nb)
                if y > 0.0:
                    hp[hi, b] += 1
                else:
                    hn[hi, b] += 1
            hi += 1
        x0, x1, x2 = x2, x0, x1
        y0, y1, y2 = y2, y0, y1
        gx0, gx1, gx2 = gx2, gx0, gx1
        gy0, gy1, gy2 = gy2, gy0, gy1
        codes, codes_next = codes_next, codes
    # the exit rows r_hi, r_hi - 1, r_hi - 2 (in x1, x2, x0) on this part's own columns
    o1, f1, o2, f2 = _wrapped_pieces(own_lo, own_hi, W)
    for (s, src, dst) in ((r_hi % 3, x1, nX), ((r_hi - 1) % 3, x2, nX), ((r_hi - 2) % 3, x0, nX),
                          (r_hi % 3, y1, nY), ((r_hi - 1) % 3, y2, nY), ((r_hi - 2) % 3, y0, nY)):
        for c in range(o1 + 1, f1 + 1):
            dst[s, c] = src[c]
        for c in range(o2 + 1, f2 + 1):
            dst[s, c] = src[c]
    for (s, src, dst) in ((r_hi % 3, gx1, nEX), ((r_hi - 1) % 3, gx2, nEX),
                          ((r_hi - 2) % 3, gx0, nEX), (r_hi % 3, gy1, nEY),
                          ((r_hi - 1) % 3, gy2, nEY), ((r_hi - 2) % 3, gy0, nEY)):
        for c in range(o1 + 1, f1 + 1):
            dst[s, c] = src[c]
        for c in range(o2 + 1, f2 + 1):
            dst[s, c] = src[c]


@njit(cache=True, nogil=True)
def stream_combine_parts(r_lo, r_hi, e_ref, rescale_log2, vmax_a, vmax_b, ymax_a, ymax_b,
                         gmax_a, gmax_b, counts_a, counts_b, chunks_a, nchunks_a, chunks_b,
                         nchunks_b, row_log2_sum_y2, row_log2_sum_x2, row_log2_max_y,
                         row_exponent, row_cone, row_zero, row_positive):
    """Join the two parts of rows ``r_lo .. r_hi`` (:func:`stream_displace_part`): returns
    the first row (offset from ``r_lo``) where :func:`stream_displace` would have changed
    the row scale (a largest value above ``2^rescale_log2`` or below 2^-400 with a nonzero
    value in the row), and writes nothing; or -1, after writing every row's outputs as
    :func:`stream_displace` forms them (the chunk sums added in visit order: the first
    part's, then the second's)."""
    big = math.ldexp(1.0, rescale_log2)
    low = math.ldexp(1.0, -400)
    n = r_hi - r_lo + 1
    for t in range(n):
        vmax = max(vmax_a[t], vmax_b[t])
        if vmax > big:
            return t
        if vmax < low and max(gmax_a[t], gmax_b[t]) != _NEG_EXP:
            return t
    for t in range(n):
        r = r_lo + t
        sy = 0.0
        sx = 0.0
        for j in range(nchunks_a[t]):
            sy += chunks_a[t, j, 0]
            sx += chunks_a[t, j, 1]
        for j in range(nchunks_b[t]):
            sy += chunks_b[t, j, 0]
            sx += chunks_b[t, j, 1]
        ymax = max(ymax_a[t], ymax_b[t])
        row_exponent[r] = e_ref
        row_log2_sum_y2[r] = math.log2(sy) + 2 * e_ref if sy > 0.0 else -np.inf
        row_log2_sum_x2[r] = math.log2(sx) + 2 * e_ref if sx > 0.0 else -np.inf
        row_log2_max_y[r] = _log2_abs(ymax, e_ref) if ymax > 0.0 else -np.inf
        row_cone[r] = counts_a[t, 0] + counts_b[t, 0]
        row_zero[r] = counts_a[t, 1] + counts_b[t, 1]
        row_positive[r] = counts_a[t, 2] + counts_b[t, 2]
    return -1


@njit(cache=True, nogil=True)
def draw_bits(n, key, out):
    """The S bits of sites ``0 .. n-1`` (``h >> 63`` of their SplitMix64 draws), packed eight
    to a byte into ``out``: the draws alone, for the benchmark's breakdown of the time."""
    z = key
    for b in range(n // 8):
        byte = np.uint8(0)
        for j in range(8):
            y = (z ^ (z >> _S30)) * _MIX1
            y = (y ^ (y >> _S27)) * _MIX2
            h = y ^ (y >> _S31)
            z += _GOLDEN
            byte |= np.uint8(h >> np.uint64(63)) << j
        out[b] = byte
