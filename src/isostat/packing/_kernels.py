"""Compiled kernels for :mod:`isostat.packing`: neighbour lists, contact forces, FIRE.

Everything here is plain numba (``cache=True``, ``fastmath=False``) over
float64 arrays; the public, validated API lives in :mod:`isostat.packing`.

Conventions
-----------
* ``pos`` (n, 2) grain centres, ``radii`` (n,), ``weight`` (n,) (= mass, g = 1).
* ``period > 0``: periodic in ``x`` with that period, minimum image; ``period <= 0``:
  open in ``x``.
* ``field`` 0: gravity ``(0, -weight)`` and a rigid floor ``y = 0`` (one-sided
  harmonic, same stiffness as the grains); ``field`` 1: a harmonic trap
  ``-weight * (x - centre)`` with no floor (used for free clusters).
* Contact force magnitude ``k * overlap`` (compression), zero when apart.

Where a gravity pile's time goes (issue 24; N = 5000, k = 1e7, seed 1)
-----------------------------------------------------------------------
Measured on the shared 2-core machine (AMD EPYC, Zen 2, 2.2 GHz, 512 KB L2 per core) at a
load average of 4.4-5.2, CPU time of one process; the ratios are the finding.

* **Whole run** (``generate_packing``): 299,707 FIRE steps in five stiffness stages
  (12,606 / 23,402 / 26,037 / 63,800 / 173,862), 569 list rebuilds; FIRE is 96.6 % of the
  wall time (91.2 of 94.4 s), the Newton polish 2.7 %, the saddle test (shift-invert
  eigensolve) 0.7 %.
* **One FIRE step** (``benchmarks/bench_fire_step.py``, N = 5000, 2.64 listed pairs per
  grain, about 2 in contact): ~37 ns per grain, of which the force evaluation is ~86 %
  (~32 ns: ~12 ns per listed pair, i.e. ~27 cycles) and the integrator (kick, FIRE mix,
  drift, the ordered sums) ~14 %.  A rebuild costs ~720 ns per grain (~23 force
  evaluations): at 569 rebuilds in 299,707 steps that is ~1.4 ns per grain per step (~3 %).
  No per-step allocation (all buffers are made once per call).
* **Kept** (bit-identical to 0.1, checked on fixed-step runs against 0.1's kernel):
  the periodic image offset of each pair is stored at the rebuild (:func:`pair_shifts`)
  instead of two minimum-image tests per pair and step, and the element-wise kick and drift
  are split from their ordered sums (``|v|^2``, max drift) so that they vectorise: together
  36.2-36.9 against 38.6-40.4 ns per grain per step (CPU, alternating runs, load 4.7), ~8 %.
* **Kept** (issue 24, part 2): the kick's division vectorises only with
  ``error_model="numpy"`` (numba's default Python error model tests each divisor for zero and
  keeps ``vdivsd``; the weights are > 0, the quotients the same bits): the integrator 3.5-4.2
  against 5.4-6.2 ns per grain, the step 32.2-32.7 against 33.6-35.4 (``bench_fire_step.py
  5000 4000``, CPU, alternating with the code before, load 7.3-8.4); the whole N = 5000,
  k = 1e7 pile the same bits (299,707 steps), 53.8 against 57.1 CPU s (0.94x).
* **Tried on two threads, bit-identical, not kept** (grav9, 2026-12-21; load 6-15, no
  quiet window): (1) a branch-free pair-force pass (each listed pair's force, no scatter,
  vectorised) plus a per-grain gather of the pair forces in the serial scatter's order, so
  each grain's sum is the same sequence of additions: 58-68 against 32-34 CPU ns per grain
  per force evaluation on one thread (the gather alone 18-28: the pair-force array pushes the
  working set to ~1 MB, out of L2). (2) Grains split into height layers, each thread walking
  its own grains' pairs in list order with the serial code (1.0 % of pairs, those crossing
  layers, computed twice; the ordered sums kept serial): at N = 5000, 300 fixed steps,
  serial 32.5-33.4 ns per grain per step wall, layered on one thread 57.0-58.1, layered on
  two numba threads 78.0-80.3 wall (146-152 CPU) with the other core partly busy, 252-386
  with it kept busy; an empty parallel region of numba's OpenMP pool cost 25-70 us (3 us with
  ``OMP_WAIT_POLICY=active``), against a step of ~170 us.  Two idle cores would put the
  layered kernel near ~30 ns, not 20, and the shared machine rarely has one: not kept.
* **Tried, bit-identical, no gain**: ``error_model="numpy"`` on the pair pass (27.5-28.2
  against 29.4 ns, within noise; it would also turn a zero-distance error into NaN); the
  Verlet list as per-grain rows (int32 partners),
  each row's force sum in registers and the reductions fused into the pair pass (one pass
  fewer, no store-forwarding chain on ``out[i]``): *slower*, 50-53 against 40-43 ns, the
  unpredictable row-length loop exit costs more than it saves; the external field fused
  into the drift pass: no measurable change; int32 pair indices: none (33-35 against
  29-32 ns per force evaluation); a branch-free contact test (a square root and division
  for every listed pair): none (35-36 against 34-35 ns).
* **Tried, not bit-identical, not used**: re-labelling the grains in cell order (the
  classic locality win) changes the force summation order and gave a factor 1.00-1.07 on
  the force evaluation: at N = 5000 the working set (~0.5 MB with the pair list) already
  sits in L2, so there is no locality to win.  Multiplying by ``1 / m`` instead of dividing
  would change the rounding too (~2 divisions per grain per step, a few %).
* **Verdict (before grav12)**: the pair pass is bound by its dependent chain (gathered
  loads, square root, division, read-modify-write of two force rows, an unpredictable
  contact branch), not by memory.
* **Kept (grav12, 2026-12-21): the force evaluation in three passes**
  (:func:`compute_forces_paired` over the list of :func:`pair_work`): (1) the separations
  gathered into contiguous per-pair rows (``r_i + r_j`` and the image offset are stored at
  the rebuild), (2) every listed pair's force and energy branch-free on those rows, which
  LLVM compiles to ``vsqrtpd`` / ``vdivpd`` on ymm registers (4 pairs at a time; checked with
  ``inspect_asm()``), a non-contact getting +0, (3) the serial kernel's additions in list
  order.  Adding +0 changes no bit (see :func:`scatter_pair_terms`): the same results, bit
  for bit.  The gathers must stay out of the vector pass: with ``pos[pi[p]]`` inside it the
  loop stays scalar (``vsqrtsd``; 18 ns per grain for that pass alone).  On the relaxed
  N = 5000, k = 1e7 pile (2.64 listed pairs per grain, 1.99 in contact; CPU ns per grain,
  median of 5 rounds alternating with the serial kernel, load 1.3-1.8): force evaluation
  18.1-20.5 against 24.0-26.2 (0.56-0.82 per round), FIRE step 21.1-21.2 against 28.8-30.1
  (0.59-0.87); of the 18: separations ~5, vector pass ~3.5-3.9, scatter ~7-8, field pass ~1.5,
  ordered sums ~1.1.  The whole N = 5000, k = 1e7 pile (seed 1, ``generate_packing``,
  ``nice 19``, main b7a1018 and this code in turn, load 1.4-2.8): the same 299,707 steps
  (the same five stage counts), energy, residual, 88 uphill steps, lowest curvature and
  positions (SHA-256 of the array, every bit), 34.4 and 35.2 against 54.3 and 54.9 CPU s
  (0.63, 0.64 for the two pairs; a first lone pair 37.0 against 50.9), i.e. 22.9-23.5
  against 36.2-36.6 ns per grain per step of the whole run (CPU; Newton, saddle test and
  rebuilds included); the least loaded run 34.9 s wall, 23.3 ns per grain-step wall.
  Unsigned pair indices in passes (1) and (3) (no negative-index wrap-around code): scatter
  8.1 against 10.0, separations 5.3 against 6.3 ns per grain (medians of 9, load 1.6); kept,
  not separately visible in the whole step.
* **Tried with the three passes, bit-identical, not kept** (grav12): the scatter in *level*
  order (a pair's level is one more than the last level of either grain, the pairs stably
  sorted by level, so no two pairs of a level share a grain and no force row waits on its
  own store; the energies still summed in list order through the inverse permutation;
  41 levels, 18 ns per grain per rebuild): scatter 8.3 against 9.6, within the noise, and
  the whole evaluation slower (23.0 against 18.9; the rows of ``pi`` are no longer walked
  in order, and the energies come through a gathered index); 64-pair blocks kept in L1
  (gather, vector pass, scatter per block): 24.6 against 17.9 (loop overhead, per-block
  alias checks); ``(x, y)`` interleaved rows for 2-wide
  (SLP) arithmetic: numba's LLVM pipeline leaves them scalar (``vsubsd``), the vector pass
  then 11.6 against 3.5; int32 pair indices: 20.0 against 17.8 (noise, no gain); the
  i-side of a run of equal ``pi`` kept in registers, loads of a discarded row selected
  without a branch: LLVM turns the select into a branch, 10.3 against 9.6; the scatter split
  in two (every ``j`` term in list order, then each grain's own run of ``pi`` summed in
  registers over row offsets: the same order, since a grain's ``j`` terms all come before
  its run): 7.8 against 6.6 (the row loop's exit, as with the per-grain rows above).
* **Smaller skin** (``SKIN`` 0.2): listed pairs per grain on the final pile 2.64 (skin 0.2),
  2.56 (0.15), 2.44 (0.1), 2.29 (0.05), 2.16 (0.02), against 1.99 contacts.  Not
  bit-identical: the list order follows the cell of each grain at the rebuild, and other
  rebuild times give other cells.  The whole pile with this kernel (load 2.3-2.7): skin
  0.1 gives another pile (energy 166099.07 against 166093.32, 586,785 steps, 821 uphill)
  at 22.4 ns per grain-step, skin 0.15 another again (166075.49, 234,184 steps) at 24.0,
  against 22.9-23.5 at 0.2: no per-step gain beyond the noise, and other results.  Not
  used.
* **Verdict (grav12)**: the three passes take the whole pile from ~36 to ~23 ns per grain
  per step with the same bits, but not to the issue's 20: what is left is the gathers
  (~5), the ordered scatter (~7-8, four read-modify-writes per pair, in the order the bits
  need) and the ordered per-grain sums of the field pass, the reductions and the kick
  (~1 ns each, 3-cycle add chains that no reordering may break).
* **Kept (grav12b, 2026-12-21): each grain's ``(x, y)`` row as one 16-byte operand** in the
  gathers and the scatter (:mod:`isostat.packing._rows`: LLVM intrinsics emitting a
  ``<2 x double>`` load, ``vsubpd`` / ``vaddpd`` xmm, store).  numba leaves
  ``out[i, 0] -= a; out[i, 1] -= b`` as two scalar read-modify-writes, and a
  ``complex128`` view of the rows compiles the same way (``vaddsd`` / ``vsubsd`` only, checked
  with ``inspect_asm()``; scatter 5.8 against 6.5 ns per grain from the wider loads alone,
  separations 4.3 against 4.1), so the 2-wide form is written out.  Each lane is the same
  IEEE addition: the same bits (the separation's ``y`` lane subtracts ``+0``, which leaves
  every ``y``, ``-0`` included).  Pass alone on the relaxed N = 5000, k = 1e7 pile (median
  of 7 alternating rounds, load 1.9-2.6): scatter 5.1 against 6.8, separations 4.1
  against 4.4 ns per grain; force evaluation 16.8 against 19.0, FIRE step 19.1 against
  21.2 (5 rounds alternating with the three passes of grav12, ratios 0.78-0.96; load
  2.1-2.5).  ``bench_fire_step.py 5000 4000`` (its k = 1e5 pile,
  load 2.1-2.4, beside the test suite at nice 19): FIRE step 17.8 ns per grain (grav12's
  own run, unpaired: 20.6), force evaluation 16.2 (separations 4.6, vector pass 4.1,
  scatter 5.7), the rest of the step 1.6.  The whole N = 5000, k = 1e7 pile (seed 1,
  ``generate_packing``, ``nice 19``, grav12's commit and this code in turn): the same
  299,707 steps, energy, residual, 88 uphill steps, lowest curvature and positions (SHA-256)
  as main; 33.3 against 36.8 CPU s (0.90, load 3.0) and 28.4 against 30.9 (0.92, load
  2.0-2.2), i.e. 19.0-22.2 against 20.6-24.6 ns per grain per step (CPU); wall 30.3 against
  31.3 s in the quieter pair, **20.2 ns per grain-step wall** (39.6 against 44.9 s, 26.4 ns,
  in the loaded one).  Against main (``bench_packing.py 5000 1e7 --baseline``, load
  2.9-3.2): 39.4 s wall (29.5 CPU) against 55.4 (50.2), 26.3 against 37.0 ns per
  grain-step wall (0.71; CPU 19.7 against 33.5, 0.59).
* **Tried with the 2-wide rows, bit-identical, not kept** (grav12b): the vector pass writing
  the forces as interleaved ``(fx, fy)`` rows, so the scatter loads one 16-byte operand:
  scatter 5.0 against 5.7, but the vector pass 4.7 against 3.7 (LLVM vectorises only part
  of the loop: one ``vsqrtpd`` ymm beside three ``vsqrtsd``), no net gain.  Not tried for
  want of a bit-preserving form: fusing the kick's ``|v|^2`` sum into its loop (the ordered
  sum would keep the two divisions per grain scalar, where they now run 4-wide), the
  Newton polish's 19 SuperLU factorisations (1.4 s of a pile, ~4 %; another ordering or
  solver rounds differently).
* **Verdict (grav12b)**: with the 2-wide rows the whole pile runs at 19.0-22.2 ns per grain
  per step CPU and 20.2 wall at load 2 on this shared 2-core machine (26 at load 3): the
  issue's 20 ns (wall) is still missed here, narrowly; no margin this noise could show.
* **Where the whole pile's time went after grav12b** (grav12c, 2026-12-21; cProfile of
  ``generate_packing(5000, stiffness=1e7, seed=1)``, ``nice 19``, load 1.3-1.7, 32.4 s
  wall): FIRE 29.8 s (569 list rebuilds inside), the Newton polish 2.04 s (SuperLU's 19
  ``gstrf`` 1.74 s of it, with the saddle test's one; the solves 0.41 s with ARPACK's 81;
  the Hessians 0.18 s), the saddle test 0.47 s, everything else < 0.1 s.
* **Kept (grav12c): the list builder without linked lists** (:func:`build_pairs`): the
  grains counting-sorted into contiguous per-cell slices (descending index within a cell,
  the linked lists' order), their ``x, y, r`` beside them in 32-byte rows; the cells of a
  row whose columns follow each other read as one run; every candidate tested without a
  branch (``j`` stored, the count advanced by ``j > i`` and the distance test), ``pi``
  filled per grain after its runs, unsigned indices; the wrap's division only past half a
  period (``np.round`` of a quotient <= 0.5 in magnitude is +-0).  The same list, order
  and count (new test against a brute-force list in the documented order; whole pile
  below).  :func:`pair_work` on the relaxed N = 5000 pile (14,301 pairs; CPU ns per grain
  per call, median of 7 rounds of 20 calls alternating with the old builder, load
  1.6-1.9): 182 (fastest round 112) against 580, 0.31; at 569 rebuilds ~0.5 against
  ~1.65 s of a pile.  On the way: the counting sort alone, reading each cell until its
  first ``j <= i``, 354 against 527 (the data-dependent loop exits and the kept-or-not
  branch are what a candidate cost); the cells only (assignment ~6-9, the sort ~10 ns per
  grain) are not the cost.  Reserving room once per grain instead of once per run:
  slower (131 against 106).  The whole pile (``bench_packing.py 5000 1e7 --baseline`` the
  grav12b tree, ``nice 19``, this code first in each pair): the same 299,707 steps, stage
  counts and contact counts, and (separate run) the same energy 166093.32403866432 and
  positions (SHA-256 063558718329a75e...); wall 28.93 against 29.51 s (19.3 against 19.7 ns
  per grain-step, 0.980, load 1.1-1.2), 32.25 against 29.48 (1.094, load falling 1.7 to
  1.2 during the pair) and, with the first form above (counting sort, early exit), 30.68
  against 34.12 (0.899, load 1.7-2.4); four more runs alternating old, new, old, new
  (``generate_packing`` alone, fresh processes, load 0.8-1.0): 30.98, 31.86, 33.64,
  29.14 s wall (20.7, 21.3, 22.5, 19.4 ns per grain-step), the same energy and positions
  every time.  The ~1.1 s a pile the rebuilds save (~3.5 %) is below what these pairs
  resolve on this host (runs of the same code differ by 8 %).  Not touched: the 19 SuperLU factorisations
  (1.7 s; another ordering or supernode setting rounds differently).
* **Kept (lead14, 2026-12-22): the kick done ahead** (:func:`compute_forces_kick_ahead`).
  Three strict-order sums run one after the other in every step, each a chain of dependent
  3-cycle additions over the grains: ``|F|^2`` and ``F . v`` after the forces, ``|v|^2``
  after the kick, the field energy before the pair passes.  The kick needs the step's ``dt``,
  which needs the sign of ``F . v``, so the two first sums could not share a loop.  The force
  evaluation now also computes ``v + dt' F / m`` into a second buffer, with ``dt'`` the
  ``dt`` the next step takes if its power is > 0 (which the state then fixes), and sums its
  ``|v|^2`` in the loop of the force sums: the same operations in the same order, so the
  same bits.  Where the guess fails (power <= 0: a restart, or the zero velocities after an
  undone uphill step) the step kicks as before; the two velocity buffers trade places, and
  a chunk ends with the velocities in the caller's array.  Pieces on 5000 grains (ns per
  grain, best of 5): kick 2.20 + force sums 1.07 against the kick into the buffer 1.21 + the
  fused sums 1.36.  The whole N = 5000, k = 1e7 pile (``generate_packing``, seed 1, the code
  before and this one in turn, load ~1): 29.30 / 31.06 / 30.05 s against 29.92 / 31.88 /
  30.99 s (0.979, 0.974, 0.970), the same 299,707 steps, energy 166093.32403866443 and
  positions (SHA-256 ``8ef78005cdabd21d...``).
  Tried in the same session, bit-identical, not kept: the field pass riding along the
  first ``n`` iterations of the gathers, so that its energy chain overlaps their loads
  (7.2-7.6 against 4.7-5.6 ns per grain for the two, the guard or the stores' possible
  aliasing costs more than the chain); the drift's maximum as the largest ``int64`` pattern
  of the squared drifts, or as four running maxima, or fused into the mix (2.17 / 2.37 /
  2.71 against 1.95 ns per grain for the whole mix-and-drift).
* **Kept (lead15, 2026-12-22): the forces on a contact shortlist** (:func:`shortlist`).  Of
  the 2.64 listed pairs per grain of the relaxed N = 5000, k = 1e7 pile only ~2.0 touch; the
  gathers, the vector pass and the scatter did all 2.64.  FIRE now evaluates the pairs of the
  Verlet list closer than ``r_i + r_j + SHORT_REACH`` (0.02 d) at the shortlist's reference
  positions, remade when a grain has moved ``SHORT_SLACK * SHORT_REACH`` (0.49 of it: two
  grains then close in by less than the reach, so every contact is on it) and with every
  list.  The forces add ``+0`` for a listed pair apart, so leaving such pairs out changes no
  bit (the one ``-0`` case is at :func:`scatter_pair_terms`).  The list's own rebuild test
  must stay exactly as it was (its rebuild times fix the list's order, hence the bits), and it
  is now a second maximum over the grains; it is skipped where the triangle inequality
  ``|x - ref| <= |x - sref| + |sref - ref|`` rules it out with a margin of 1e-9 (only near
  the list's own limit is it done).  On the pile: 2.16 shortlisted pairs per grain (0.04 d:
  2.25; 0.01 d: 2.10), 5,219 shortlists made in its 299,707 steps (4,394 in the first stage),
  one ~17 ns per grain.  Force evaluation on the relaxed pile 13.7 against 16.7 ns per grain
  (best of 5); FIRE steps on it (``force_tol = 0``, paired in one process with the code before,
  10 rounds) 0.874 of the time (0.746-0.971); the whole pile 0.84-0.90 through the CLI (figures:
  the CHANGELOG), the same 299,707 steps, energy 166093.32403866443 and positions (SHA-256
  ``8ef78005cdabd21d...``).  The reach hardly matters between 0.01 and 0.04 d (the whole pile
  26.5-28.5 s for all of 0.005, 0.01, 0.02, 0.04, two runs each, within the noise).
  Tried in the same session, bit-identical, not kept: the mix, drift and the next field pass
  in one loop (so that the field's energy chains run beside the mix): 1.56 times the step
  (the loop no longer vectorises); each grain's run of ``pi`` accumulated in registers in the
  scatter without a branch (the row loaded from the grain, or from a zero row, by a pointer
  ``cmov``, then a ``vblendvpd``; checked in the assembly): 4.97 against 4.08 ns per grain,
  the blend and the repacking lengthen the chain they were to cut; the pair energies summed
  in the loop of the force sums (two pairs per grain, the rest after it: the same order)
  instead of in the scatter: the evaluation 13.4-17.0 against 12.4-12.7 ns per grain; a
  wider reach where the shortlist lasts only a few steps (the first stage remakes it every
  ~3 steps): that stage took 1.65-2.20 s for reaches 0.02, 0.05 and 0.2, within the noise.
  The shortlist itself is made from the separations pass and one test-and-copy pass (10-12
  against 16-18 ns per grain for one pass with the gathers).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from isostat.packing._rows import row_add, row_separation, row_sub

FIELD_GRAVITY = 0
FIELD_TRAP = 1

# FIRE parameters (Bitzek et al., PRL 97, 170201 (2006)).
FIRE_N_MIN = 5
FIRE_F_INC = 1.1
FIRE_F_DEC = 0.5
FIRE_ALPHA0 = 0.1
FIRE_F_ALPHA = 0.99
#: The contact shortlist of FIRE (:func:`shortlist`): the listed pairs closer than
#: ``r_i + r_j + SHORT_REACH`` (in diameters; the Verlet skin of the gravity piles is 0.2),
#: remade when a grain has moved ``SHORT_SLACK * SHORT_REACH`` (under the half it allows, a
#: margin far above rounding).
SHORT_REACH = 0.02
SHORT_SLACK = 0.49
#: An energy rise smaller than this many ulps of the summed |energy terms| is rounding.
ENERGY_ROUNDING_ULPS = 64.0


@njit(cache=True, fastmath=False, inline="always")
def append_pair(pi, pj, count, i, j):
    """Store the pair ``(i, j)`` at index ``count`` of ``pi``/``pj``, doubling both arrays
    when they are full; returns the (possibly new) arrays.  The caller counts."""
    pi, pj = _reserve_pairs(pi, pj, count, 1)
    pi[count] = i
    pj[count] = j
    return pi, pj


@njit(cache=True, fastmath=False, inline="always")
def _reserve_pairs(pi, pj, count, need):
    # room for ``need`` more pairs after ``count`` (at least doubling the arrays when full)
    if count + need > pi.shape[0]:
        size = max(2 * pi.shape[0], count + need)
        pi2 = np.empty(size, dtype=np.int64)
        pj2 = np.empty(size, dtype=np.int64)
        pi2[:count] = pi[:count]
        pj2[:count] = pj[:count]
        return pi2, pj2
    return pi, pj


@njit(cache=True, fastmath=False)
def build_pairs(pos, period, reach, radii=None, skin=0.0):
    """All pairs ``i < j`` closer than ``reach`` (minimum image), via cell lists.

    With ``radii``, a pair is kept only if closer than ``r_i + r_j + skin``
    (``reach`` must be >= ``2 max(r) + skin``; it sets the cell size).
    Returns ``(pi, pj, count)``; only the first ``count`` entries are valid.

    The order (the force kernels sum in it, so it is part of the results): for each ``i``
    ascending, the rows ``oy = -1, 0, 1``, the columns of the x offsets, and in each cell
    its grains ``j > i`` in *descending* index order (the order of the linked lists of
    0.1's builder).  The grains are counting-sorted into contiguous per-cell slices in that
    order, their coordinates and radii beside them, so the cells of a row whose columns
    follow each other are one contiguous run of candidates; each candidate is tested
    without a branch (its ``j`` stored, and counted only if ``j > i`` and close; ``pi``
    filled per grain afterwards).  The periodic wrap's division is done only for a
    separation beyond half a period (below it ``np.round`` gives +-0: the tested
    ``dx * dx`` is the same bits).  Figures in the module notes (grav12c).
    """
    n = pos.shape[0]
    if period > 0.0:
        nx = int(period // reach)
        if nx < 1:
            nx = 1
        x0 = 0.0
        cx = period / nx
    else:
        x0 = pos[0, 0]
        x1 = pos[0, 0]
        for i in range(n):
            x0 = min(x0, pos[i, 0])
            x1 = max(x1, pos[i, 0])
        nx = int((x1 - x0) // reach) + 1
        cx = reach
    y0 = pos[0, 1]
    y1 = pos[0, 1]
    for i in range(n):
        y0 = min(y0, pos[i, 1])
        y1 = max(y1, pos[i, 1])
    ny = int((y1 - y0) // reach) + 1
    ncell = nx * ny
    cell_x = np.empty(n, dtype=np.int64)
    cell_y = np.empty(n, dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        if period > 0.0:
            xw = pos[i, 0] - period * np.floor(pos[i, 0] / period)
            c = int(xw / cx)
            if c >= nx:
                c = nx - 1
        else:
            c = int((pos[i, 0] - x0) / cx)
        r = int((pos[i, 1] - y0) / reach)
        if r >= ny:
            r = ny - 1
        cell_x[i] = c
        cell_y[i] = r
        start[r * nx + c + 1] += 1
    for b in range(ncell):
        start[b + 1] += start[b]
    # each cell's slice filled from the highest index down: descending within the cell
    fill = start[:ncell].copy()
    member = np.empty(n, dtype=np.int64)
    cand = np.zeros((n, 4))       # each slot's x, y, radius (and a pad: 32-byte rows)
    for i in range(n - 1, -1, -1):
        b = cell_y[i] * nx + cell_x[i]
        q = fill[b]
        fill[b] = q + 1
        member[q] = i
        cand[q, 0] = pos[i, 0]
        cand[q, 1] = pos[i, 1]
        if radii is not None:
            cand[q, 2] = radii[i]
    # the neighbour columns of column c in offset order (-1, 0, 1; distinct columns only:
    # nx < 3 with periodicity would repeat a cell), as at most two runs of consecutive
    # columns [run[c, 0], run[c, 1]] then [run[c, 2], run[c, 3]] (the second empty when
    # run[c, 2] > run[c, 3])
    run = np.empty((nx, 4), dtype=np.int64)
    for c in range(nx):
        run[c, 2] = 1
        run[c, 3] = 0
        if period > 0.0 and nx == 1:
            run[c, 0] = 0
            run[c, 1] = 0
        elif period > 0.0 and nx == 2:      # offsets 0, 1: columns c, then the other
            run[c, 0] = c
            run[c, 1] = 1
            if c == 1:
                run[c, 2] = 0
                run[c, 3] = 0
        elif period > 0.0:                  # nx >= 3: c - 1, c, c + 1 modulo nx
            if c == 0:
                run[c, 0] = nx - 1
                run[c, 1] = nx - 1
                run[c, 2] = 0
                run[c, 3] = 1
            elif c == nx - 1:
                run[c, 0] = nx - 2
                run[c, 1] = nx - 1
                run[c, 2] = 0
                run[c, 3] = 0
            else:
                run[c, 0] = c - 1
                run[c, 1] = c + 1
        else:                               # open: the columns that exist
            run[c, 0] = max(c - 1, 0)
            run[c, 1] = min(c + 1, nx - 1)
    pi = np.empty(4 * n + 16, dtype=np.int64)
    pj = np.empty(4 * n + 16, dtype=np.int64)
    count = 0
    reach2 = reach * reach
    half = 0.5 * period if period > 0.0 else np.inf   # open: never wrapped (no test)
    for i in range(n):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ri = 0.0
        if radii is not None:
            ri = radii[i]
        ci = cell_x[i]
        first = count
        for oy in range(-1, 2):
            r = cell_y[i] + oy
            if r < 0 or r >= ny:
                continue
            for h in range(2):
                c0 = run[ci, 2 * h]
                c1 = run[ci, 2 * h + 1]
                if c0 > c1:
                    continue
                lo = np.uint64(start[r * nx + c0])
                hi = np.uint64(start[r * nx + c1 + 1])
                pi, pj = _reserve_pairs(pi, pj, count, np.int64(hi - lo))
                # unsigned indices: no negative-index wrap-around code in the loop
                ucount = np.uint64(count)
                for q in range(lo, hi):
                    j = member[q]
                    dx = cand[q, 0] - xi
                    # dx - period * round(dx / period), as 0.1 did for every candidate: for
                    # |dx| <= half the quotient is <= 0.5 in magnitude and rounds (half to
                    # even) to +-0, which changes at most the sign of a zero dx, not dx * dx
                    if dx > half or dx < -half:
                        dx -= period * np.round(dx / period)
                    dy = cand[q, 1] - yi
                    cut2 = reach2
                    if radii is not None:
                        cut = ri + cand[q, 2] + skin
                        cut2 = cut * cut
                    # stored always, counted if kept: no branch on the test
                    keep = (j > i) & (dx * dx + dy * dy < cut2)
                    pj[ucount] = j
                    ucount += np.uint64(keep)
                count = np.int64(ucount)
        for p in range(first, count):  # grain i's pairs, after its candidate loops
            pi[p] = i
    return pi, pj, count


@njit(cache=True, fastmath=False, inline="always")
def _min_image(dx, period, half):
    if period > 0.0:
        if dx > half:
            dx -= period * np.floor(dx / period + 0.5)
        elif dx < -half:
            dx -= period * np.floor(dx / period + 0.5)
    return dx


@njit(cache=True, fastmath=False, inline="always")
def _add_contact(out, i, j, dx, dy, sigma, k, energy, energy_abs):
    # the serial kernels' contact of the pair (i, j) at separation (dx, dy): the force into
    # ``out`` (minus on i, plus on j) and its energy into both sums, only when in contact
    d2 = dx * dx + dy * dy
    if d2 < sigma * sigma:
        dist = np.sqrt(d2)
        overlap = sigma - dist
        f = k * overlap / dist
        out[i, 0] -= f * dx
        out[i, 1] -= f * dy
        out[j, 0] += f * dx
        out[j, 1] += f * dy
        e = 0.5 * k * overlap * overlap
        energy += e
        energy_abs += e
    return energy, energy_abs


@njit(cache=True, fastmath=False)
def compute_forces(pos, radii, weight, k, pi, pj, npairs, period, field, centre, out, v):
    """Net force on every grain into ``out`` (n, 2).

    Returns ``(energy, energy_abs, max_force, power, force_norm2)``: the
    potential energy (elastic + external field), the sum of the absolute values
    of its terms (sets the rounding floor of energy comparisons), ``max_i |F_i|``,
    ``F · v`` and ``|F|^2`` (for FIRE; ``v`` may be zeros).
    """
    half = 0.5 * period
    energy, energy_abs = _field_pass(pos, radii, weight, k, field, centre, out)
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = _min_image(pos[j, 0] - pos[i, 0], period, half)
        dy = pos[j, 1] - pos[i, 1]
        energy, energy_abs = _add_contact(out, i, j, dx, dy, radii[i] + radii[j], k, energy,
                                          energy_abs)
    fmax, power, fn2 = _force_sums(out, v)
    return energy, energy_abs, fmax, power, fn2


@njit(cache=True, fastmath=False, inline="always")
def _image_offset(pos, i, j, period):
    # the offset of the pair (i, j) exactly as _min_image forms it (``dx - period * m``,
    # m integral); 0.0 for a pair within half a period
    raw = pos[j, 0] - pos[i, 0]
    half = 0.5 * period
    if period > 0.0 and (raw > half or raw < -half):
        return period * np.floor(raw / period + 0.5)
    return 0.0


@njit(cache=True, fastmath=False)
def pair_shifts(pos, period, reach, radii, skin):
    """The Verlet list of :func:`build_pairs` plus each pair's periodic image offset.

    Returns ``(pi, pj, count, shift)``: ``shift[p]`` is the multiple of ``period`` that
    :func:`_min_image` subtracts for the pair at the listing positions (0.0 for all pairs
    but those across the seam).  While every grain stays within ``skin / 2`` of those
    positions the choice cannot change for a pair in contact (with ``period >= 2 (d_max +
    skin)`` the other image is farther than ``d_max``), so ``dx - shift`` is bit for bit
    the minimum image of every contact, without the two tests per pair.
    """
    pi, pj, npairs = build_pairs(pos, period, reach, radii, skin)
    shift = np.empty(npairs)
    for p in range(npairs):
        shift[p] = _image_offset(pos, pi[p], pj[p], period)
    return pi, pj, npairs, shift


@njit(cache=True, fastmath=False)
def compute_forces_shifted(pos, radii, weight, k, pi, pj, npairs, shift, field, centre, out, v):
    """:func:`compute_forces` with the image offsets of :func:`pair_shifts` in place of the
    minimum-image test: the same results, bit for bit, while the list is valid."""
    energy, energy_abs = _field_pass(pos, radii, weight, k, field, centre, out)
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = (pos[j, 0] - pos[i, 0]) - shift[p]
        dy = pos[j, 1] - pos[i, 1]
        energy, energy_abs = _add_contact(out, i, j, dx, dy, radii[i] + radii[j], k, energy,
                                          energy_abs)
    fmax, power, fn2 = _force_sums(out, v)
    return energy, energy_abs, fmax, power, fn2


#: Rows of the per-pair work array of :func:`pair_work` (shape ``(PAIR_ROWS, npairs)``):
#: the periodic image offset and ``r_i + r_j`` (set at the rebuild), then the scratch rows
#: of :func:`compute_forces_paired` (separation, force on ``j``, energy; rewritten each call).
PW_SHIFT, PW_SIGMA, PW_DX, PW_DY, PW_FX, PW_FY, PW_E = 0, 1, 2, 3, 4, 5, 6
PAIR_ROWS = 7


@njit(cache=True, fastmath=False)
def pair_work(pos, period, reach, radii, skin):
    """The Verlet list of :func:`pair_shifts` plus its per-pair work array.

    Returns ``(pi, pj, count, pw)``: ``pw[PW_SHIFT]`` is :func:`pair_shifts`' image offset,
    ``pw[PW_SIGMA, p]`` is ``radii[pi[p]] + radii[pj[p]]`` (the same sum, the same bits, as
    the force kernels form), the other rows are scratch for :func:`compute_forces_paired`.
    Made once per rebuild: a force evaluation allocates nothing.
    """
    pi, pj, npairs = build_pairs(pos, period, reach, radii, skin)
    pw = np.empty((PAIR_ROWS, npairs))
    for p in range(npairs):
        pw[PW_SHIFT, p] = _image_offset(pos, pi[p], pj[p], period)
        pw[PW_SIGMA, p] = radii[pi[p]] + radii[pj[p]]
    return pi, pj, npairs, pw


@njit(cache=True, fastmath=False, inline="always")
def _field_pass(pos, radii, weight, k, field, centre, out):
    # the external field (gravity + floor, or the trap) into ``out``; returns (energy, eabs)
    n = pos.shape[0]
    energy = 0.0
    energy_abs = 0.0
    for i in range(n):
        if field == FIELD_GRAVITY:
            out[i, 0] = 0.0
            out[i, 1] = -weight[i]
            e = weight[i] * pos[i, 1]
            energy += e
            energy_abs += abs(e)
            d = radii[i] - pos[i, 1]
            if d > 0.0:
                out[i, 1] += k * d
                e = 0.5 * k * d * d
                energy += e
                energy_abs += e
        else:
            dx = pos[i, 0] - centre[0]
            dy = pos[i, 1] - centre[1]
            out[i, 0] = -weight[i] * dx
            out[i, 1] = -weight[i] * dy
            e = 0.5 * weight[i] * (dx * dx + dy * dy)
            energy += e
            energy_abs += e
    return energy, energy_abs


@njit(cache=True, fastmath=False)
def _pair_separations(pos, pi, pj, npairs, shift, dx, dy):
    # the gathers, apart: dx[p], dy[p] contiguous for the vector pass.  Unsigned indices
    # (the list holds none < 0) drop numba's negative-index wrap-around code from the loop;
    # each grain's row comes in one 16-byte load (``_rows.row_separation``)
    for p in range(npairs):
        i = np.uint64(pi[p])
        j = np.uint64(pj[p])
        dx[p], dy[p] = row_separation(pos, i, j, shift[p])


@njit(cache=True, fastmath=False, error_model="numpy")
def _pair_forces(dx, dy, sigma, k, npairs, fx, fy, fe):
    # branch-free over contiguous rows: compiles to ymm vsqrtpd / vdivpd (4 pairs a step).
    # Every listed pair gets its square root and division; a pair not in contact
    # (``d2 >= sigma^2``, the serial kernel's test) gets +0 force and energy.
    # ``error_model="numpy"`` keeps the division vectorisable (no zero test): ``dist`` > 0
    # for every pair apart, and a contact at zero distance, where the serial kernel raises
    # ZeroDivisionError, gives nan here; compute_forces_paired then raises the same error
    for p in range(npairs):
        x = dx[p]
        y = dy[p]
        s = sigma[p]
        d2 = x * x + y * y
        dist = np.sqrt(d2)
        overlap = s - dist
        touching = d2 < s * s
        f = k * overlap / dist
        fx[p] = f * x if touching else 0.0
        fy[p] = f * y if touching else 0.0
        e = 0.5 * k * overlap * overlap
        fe[p] = e if touching else 0.0


@njit(cache=True, fastmath=False)
def scatter_pair_terms(pi, pj, npairs, fx, fy, ta, tb, out, sum_a, sum_b):
    """The serial kernels' force additions in list order, plus +0 for each pair not in
    contact, and two per-pair terms summed in list order onto ``sum_a`` / ``sum_b``; returns
    the two sums.  Used by the gravity pass (``ta = tb`` = the pair energies: energy and its
    rounding floor) and the isotropic ones (:mod:`isostat.packing._isotropic_kernels`:
    energy and virial).

    ``x - (+0)`` is ``x`` for every ``x``, and ``x + (+0)`` for every ``x`` but -0 (it gives
    +0), so a result can differ from the serial kernel's, which skips the pair, only where a
    sum is exactly -0.  Under gravity a force row never is (it starts at +0 or -w, and IEEE
    sums from there round to +0 or to nonzero values); in the trap ``F_x = -w * (+0)`` of a
    grain exactly at the centre is -0 and may come out +0: equal as a number, and FIRE only
    compares (``power > 0``, ``< 0``), multiplies and adds it.  Unsigned indices as in
    :func:`_pair_separations`.
    """
    for p in range(npairs):
        i = np.uint64(pi[p])
        j = np.uint64(pj[p])
        a = fx[p]
        b = fy[p]
        row_sub(out, i, a, b)     # out[i, 0] -= a; out[i, 1] -= b, one 2-wide RMW
        row_add(out, j, a, b)     # out[j, 0] += a; out[j, 1] += b
        sum_a += ta[p]
        sum_b += tb[p]
    return sum_a, sum_b


@njit(cache=True, fastmath=False, inline="always")
def _force_sums(out, v):
    n = out.shape[0]
    fmax2 = 0.0
    power = 0.0
    fn2 = 0.0
    for i in range(n):
        f2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        fn2 += f2
        power += out[i, 0] * v[i, 0] + out[i, 1] * v[i, 1]
        if f2 > fmax2:
            fmax2 = f2
    return np.sqrt(fmax2), power, fn2


@njit(cache=True, fastmath=False, inline="always")
def _paired_pair_pass(pos, radii, weight, k, pi, pj, npairs, pw, field, centre, out):
    # the field pass and the three pair passes of compute_forces_paired: ``out`` complete,
    # returns (energy, energy_abs)
    if pos.shape[1] != 2 or out.shape[1] != 2:     # the 2-wide rows of :mod:`._rows`
        raise ValueError("positions and forces must be (n, 2) arrays")
    energy, energy_abs = _field_pass(pos, radii, weight, k, field, centre, out)
    _pair_separations(pos, pi, pj, npairs, pw[PW_SHIFT], pw[PW_DX], pw[PW_DY])
    _pair_forces(pw[PW_DX], pw[PW_DY], pw[PW_SIGMA], k, npairs, pw[PW_FX], pw[PW_FY],
                 pw[PW_E])
    return scatter_pair_terms(pi, pj, npairs, pw[PW_FX], pw[PW_FY], pw[PW_E], pw[PW_E], out,
                              energy, energy_abs)


@njit(cache=True, fastmath=False)
def compute_forces_paired(pos, radii, weight, k, pi, pj, npairs, pw, field, centre, out, v):
    """:func:`compute_forces_shifted` in three passes over the list of :func:`pair_work`:
    the separations gathered into contiguous rows, every pair's force and energy computed
    branch-free on 4-wide vectors, then scattered in list order.  The same additions in
    the same order: the same results, bit for bit (see the module notes for the figures).
    """
    energy, energy_abs = _paired_pair_pass(pos, radii, weight, k, pi, pj, npairs, pw, field,
                                           centre, out)
    fmax, power, fn2 = _force_sums(out, v)
    if fn2 != fn2:
        _raise_at_zero_distance(pw[PW_DX], pw[PW_DY], npairs)
    return energy, energy_abs, fmax, power, fn2


@njit(cache=True, fastmath=False, error_model="numpy")
def _kick_into(v, F, weight, dt, vk):
    # ``vk = v + dt F / m``: :func:`_kick`'s element-wise pass, the same operations, into
    # another array (vectorisable; error model as there)
    vf = v.reshape(-1)
    ff = F.reshape(-1)
    kf = vk.reshape(-1)
    for i in range(weight.shape[0]):
        kf[2 * i] = vf[2 * i] + dt * ff[2 * i] / weight[i]
        kf[2 * i + 1] = vf[2 * i + 1] + dt * ff[2 * i + 1] / weight[i]


@njit(cache=True, fastmath=False)
def compute_forces_kick_ahead(pos, radii, weight, k, pi, pj, npairs, pw, field, centre, out,
                              v, dt_next, vk):
    """:func:`compute_forces_paired` plus the next step's kick, done ahead on the guess that
    the next step keeps ``v`` (its power ``F . v > 0``) and steps by ``dt_next``.

    ``vk`` (n, 2) receives ``v + dt_next F / m`` and the last return value is its ``|vk|^2``
    summed in grain order: what :func:`_kick` would give that step, bit for bit.  Its sum runs
    in the loop of the force sums, beside theirs: three independent 3-cycle add chains in one
    pass over the grains instead of two passes (one chain each), which is what a step saves
    (figures: the module notes).  The caller uses ``vk`` only when the guess holds.
    """
    energy, energy_abs = _paired_pair_pass(pos, radii, weight, k, pi, pj, npairs, pw, field,
                                           centre, out)
    _kick_into(v, out, weight, dt_next, vk)
    n = out.shape[0]
    fmax2 = 0.0
    power = 0.0
    fn2 = 0.0
    vn2 = 0.0
    for i in range(n):         # _force_sums and _kick's |v|^2, each in grain order
        f2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        fn2 += f2
        power += out[i, 0] * v[i, 0] + out[i, 1] * v[i, 1]
        if f2 > fmax2:
            fmax2 = f2
        vn2 += vk[i, 0] * vk[i, 0] + vk[i, 1] * vk[i, 1]
    if fn2 != fn2:
        _raise_at_zero_distance(pw[PW_DX], pw[PW_DY], npairs)
    return energy, energy_abs, np.sqrt(fmax2), power, fn2, vn2


@njit(cache=True, fastmath=False)
def _raise_at_zero_distance(dx, dy, npairs):
    # the serial kernel's error for two grains at one point (its ``k * overlap / dist``
    # raises under numba's default error model); a nan from elsewhere passes, as there
    for p in range(npairs):
        if dx[p] * dx[p] + dy[p] * dy[p] == 0.0:
            raise ZeroDivisionError("float division by zero")


@njit(cache=True, fastmath=False, error_model="numpy")
def _kick(v, F, weight, dt):
    """``v += dt F / m`` (element-wise, vectorisable); returns ``|v|^2`` summed in grain order.

    ``error_model="numpy"``: under numba's default (Python) error model the division checks
    for zero and stays scalar; the weights are > 0, so the quotients are the same bits."""
    vf = v.reshape(-1)
    ff = F.reshape(-1)
    n = weight.shape[0]
    for i in range(n):
        vf[2 * i] += dt * ff[2 * i] / weight[i]
        vf[2 * i + 1] += dt * ff[2 * i + 1] / weight[i]
    vn2 = 0.0
    for i in range(n):
        vn2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
    return vn2


@njit(cache=True, fastmath=False)
def _mix_drift(v, F, pos, pos_old, pos_ref, keep, scale, dt):
    """FIRE mix and drift (element-wise, vectorisable); returns the largest squared
    displacement from ``pos_ref`` (a maximum: independent of the order)."""
    vf = v.reshape(-1)
    ff = F.reshape(-1)
    xf = pos.reshape(-1)
    of = pos_old.reshape(-1)
    for t in range(vf.shape[0]):
        vf[t] = keep * vf[t] + scale * ff[t]
        of[t] = xf[t]
        xf[t] += dt * vf[t]
    return _largest_drift2(pos, pos_ref)


@njit(cache=True, fastmath=False, inline="always")
def _largest_drift2(pos, pos_ref):
    # the largest squared displacement of a grain from ``pos_ref``
    drift2 = 0.0
    for i in range(pos.shape[0]):
        ddx = pos[i, 0] - pos_ref[i, 0]
        ddy = pos[i, 1] - pos_ref[i, 1]
        drift2 = max(drift2, ddx * ddx + ddy * ddy)
    return drift2


@njit(cache=True, fastmath=False)
def shortlist(pos, pi, pj, npairs, pw, reach, spi, spj, spw):
    """The pairs of a Verlet list (:func:`pair_work`) closer than ``r_i + r_j + reach`` at
    ``pos``, in the list's order, into ``spi``, ``spj`` and the rows ``PW_SHIFT``, ``PW_SIGMA``
    of ``spw`` (all at least ``npairs`` long); returns their count.  The scratch rows of
    ``pw`` are overwritten.

    Every pair of the list in contact while no grain has moved ``reach / 2`` from ``pos`` is
    on it (two grains that close in by less than ``reach`` stay apart), and the force kernels
    add ``+0`` for a listed pair not in contact: evaluated on this shortlist they give the
    same results, bit for bit (see :func:`scatter_pair_terms` for the one ``-0``).  Each pair
    is tested without a branch: stored always, counted if kept (as in :func:`build_pairs`).
    ``reach >= 0``; a reach beyond every listed pair keeps the whole list.
    """
    # the separations as a force evaluation forms them (into the list's scratch rows), then
    # the test and the copy in one branch-free pass: 10-12 against 16-18 ns per grain for
    # one pass with the gathers (the relaxed N = 5000 pile, best of 7)
    _pair_separations(pos, pi, pj, npairs, pw[PW_SHIFT], pw[PW_DX], pw[PW_DY])
    dx = pw[PW_DX]
    dy = pw[PW_DY]
    shift = pw[PW_SHIFT]
    sigma = pw[PW_SIGMA]
    s_shift = spw[PW_SHIFT]
    s_sigma = spw[PW_SIGMA]
    c = np.uint64(0)
    for p in range(npairs):
        x = dx[p]
        y = dy[p]
        g = sigma[p]
        cut = g + reach
        spi[c] = pi[p]
        spj[c] = pj[p]
        s_shift[c] = shift[p]
        s_sigma[c] = g
        c += np.uint64(x * x + y * y < cut * cut)
    return np.int64(c)


@njit(cache=True, fastmath=False, inline="always")
def _remake_shortlist(pos, pi, pj, npairs, pw, short_reach, spi, spj, spw, pos_sref,
                      pos_ref):
    # FIRE's shortlist made at ``pos``, which becomes its reference ``pos_sref``; returns its
    # count and the reference's largest distance from the list's own reference ``pos_ref``
    # (the triangle-inequality bound on the list's rebuild test)
    nshort = shortlist(pos, pi, pj, npairs, pw, short_reach, spi, spj, spw)
    pos_sref[:, :] = pos
    return nshort, np.sqrt(_largest_drift2(pos_sref, pos_ref))


@njit(cache=True, fastmath=False, nogil=True)
def fire_minimise(pos, radii, weight, k, period, field, centre, force_tol, max_steps,
                  dt_start, dt_max, dt_min, skin, trace_len, n_min=FIRE_N_MIN,
                  f_inc=FIRE_F_INC, f_dec=FIRE_F_DEC, alpha0=FIRE_ALPHA0,
                  f_alpha=FIRE_F_ALPHA, short_reach=SHORT_REACH):
    """FIRE energy minimisation with an energy safeguard.

    Standard FIRE (Bitzek et al. 2006; semi-implicit Euler, masses = weights)
    plus one rule: a step that raises the potential energy by more than its
    rounding floor is undone (positions restored, velocities zeroed, ``dt``
    cut), so the accepted potential energy never increases.

    ``pos`` is updated in place.  Returns ``(steps, max_force, energy,
    n_rebuilds, n_uphill, trace, converged)`` where ``trace`` holds the
    potential energy after each of the first ``trace_len`` steps.  The same
    minimisation in chunks of steps (a progress line between them) is
    :func:`fire_begin` then :func:`fire_advance` until it returns converged or
    ``max_steps`` are done: bit for bit this one.  The steps evaluate the forces on the
    contact shortlist of the Verlet list (:func:`shortlist`, pairs within ``r_i + r_j +
    short_reach``, ``short_reach >= 0``): bit for bit the whole list's result, fewer pairs.
    """
    state = fire_begin(pos, radii, weight, k, period, field, centre, force_tol, dt_start,
                       skin, trace_len, alpha0)
    v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist = state
    pi, pj, npairs, pw, converged = fire_advance(
        pos, radii, weight, k, period, field, centre, force_tol, max_steps, max_steps, dt_max,
        dt_min, skin, v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist, n_min,
        f_inc, f_dec, alpha0, f_alpha, short_reach)
    steps = ist[0]
    return (steps, st[5], st[3], ist[1], ist[2], trace[:min(steps, trace_len)], converged)


@njit(cache=True, fastmath=False, nogil=True)
def fire_begin(pos, radii, weight, k, period, field, centre, force_tol, dt_start, skin,
               trace_len, alpha0=FIRE_ALPHA0):
    """The start of :func:`fire_minimise`: its state before the first step.

    Returns ``(v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist)``: velocities,
    forces, the undo and pair-list reference positions, the pair list and its work array
    (:func:`pair_work`), the energy trace,
    ``st = [dt, alpha, n_pos, energy, eabs, fmax, power, fn2]`` and ``ist = [steps,
    n_rebuilds, n_uphill]`` -- everything :func:`fire_advance` carries from chunk to chunk.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    reach = 2.0 * rmax + skin
    v = np.zeros((n, 2))
    F = np.empty((n, 2))
    pos_old = np.empty((n, 2))
    pos_ref = pos.copy()
    pi, pj, npairs, pw = pair_work(pos, period, reach, radii, skin)
    energy, eabs, fmax, power, fn2 = compute_forces_paired(pos, radii, weight, k, pi, pj,
                                                           npairs, pw, field, centre, F, v)
    trace = np.empty(trace_len)
    st = np.array([dt_start, alpha0, 0.0, energy, eabs, fmax, power, fn2])
    ist = np.array([0, 1, 0], dtype=np.int64)
    return v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace, st, ist


@njit(cache=True, fastmath=False, nogil=True)
def fire_advance(pos, radii, weight, k, period, field, centre, force_tol, max_steps, chunk,
                 dt_max, dt_min, skin, v, F, pos_old, pos_ref, pi, pj, npairs, pw, trace,
                 st, ist, n_min=FIRE_N_MIN, f_inc=FIRE_F_INC, f_dec=FIRE_F_DEC,
                 alpha0=FIRE_ALPHA0, f_alpha=FIRE_F_ALPHA, short_reach=SHORT_REACH):
    """Up to ``chunk`` more steps of :func:`fire_minimise` (``max_steps`` in all) from the
    state of :func:`fire_begin` / the previous call, updated in place.

    Returns ``(pi, pj, npairs, pw, converged)`` (the pair list and its work array, rebuilt
    when the grains drifted half a skin).  ``ist[0]`` counts the steps, ``st[5]`` is max|F|.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    reach = 2.0 * rmax + skin
    half_skin = 0.5 * skin
    half_skin2 = half_skin ** 2
    dt, alpha, energy, eabs, fmax, power, fn2 = st[0], st[1], st[3], st[4], st[5], st[6], st[7]
    n_pos = int(st[2])
    steps, n_rebuilds, n_uphill = ist[0], ist[1], ist[2]
    trace_len = trace.shape[0]
    stop = min(max_steps, steps + chunk)
    eps_floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    converged = fmax <= force_tol
    # the kick done ahead (compute_forces_kick_ahead): ``vk`` holds this step's kicked
    # velocities where ``ahead`` and the step keeps ``v``; the two buffers then trade places
    # (the velocities end in the caller's ``v``)
    vk = np.empty_like(v)
    v_own = v
    # the forces are evaluated on the shortlist of the Verlet list (:func:`shortlist`: the
    # same bits), remade when a grain has moved ``SHORT_SLACK * short_reach`` from
    # ``pos_sref`` (a little under the half the shortlist allows) and with every new list
    if not short_reach >= 0.0:
        raise ValueError("short_reach must be >= 0 (a shortlist narrower than the contacts "
                         "would miss forces)")
    short_lim2 = (SHORT_SLACK * short_reach) ** 2
    spi = np.empty(npairs, dtype=np.int64)
    spj = np.empty(npairs, dtype=np.int64)
    spw = np.empty((PAIR_ROWS, npairs))
    pos_sref = np.empty_like(pos)
    nshort, sref_drift = _remake_shortlist(pos, pi, pj, npairs, pw, short_reach, spi, spj,
                                           spw, pos_sref, pos_ref)
    swapped = False
    ahead = False
    vn2_ahead = 0.0
    while not converged and steps < stop:
        if power > 0.0:
            n_pos += 1
            if n_pos > n_min:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        elif power < 0.0:
            n_pos = 0
            dt = max(dt * f_dec, dt_min)
            alpha = alpha0
            v[:, :] = 0.0
        # semi-implicit Euler: kick, mix (FIRE), drift.  The element-wise updates are kept
        # apart from the ordered sums so that they vectorise (SIMD division and
        # multiplication are the same IEEE operations: bit-identical results)
        if ahead and power > 0.0:
            v, vk = vk, v
            swapped = not swapped
            vn2 = vn2_ahead
        else:
            vn2 = _kick(v, F, weight, dt)
        scale = alpha * np.sqrt(vn2 / fn2) if fn2 > 0.0 else 0.0
        keep = 1.0 - alpha if fn2 > 0.0 else 1.0
        sdrift2 = _mix_drift(v, F, pos, pos_old, pos_sref, keep, scale, dt)
        # the Verlet list's own test, exactly as without the shortlist (its rebuilds fix
        # the list's order, hence the bits), done only where the triangle inequality
        # |x - ref| <= |x - sref| + |sref - ref| cannot rule it out by a margin far above
        # the rounding of either side
        drift2 = 0.0
        if np.sqrt(sdrift2) + sref_drift >= half_skin * (1.0 - 1e-9):
            drift2 = _largest_drift2(pos, pos_ref)
        if drift2 > half_skin2:
            pi, pj, npairs, pw = pair_work(pos, period, reach, radii, skin)
            n_rebuilds += 1
            pos_ref[:, :] = pos
            if spi.shape[0] < npairs:
                spi = np.empty(npairs, dtype=np.int64)
                spj = np.empty(npairs, dtype=np.int64)
                spw = np.empty((PAIR_ROWS, npairs))
            sdrift2 = np.inf
        if sdrift2 > short_lim2:
            nshort, sref_drift = _remake_shortlist(pos, pi, pj, npairs, pw, short_reach, spi,
                                                   spj, spw, pos_sref, pos_ref)
        e_old = energy
        # the next step's dt if its power is > 0, as the top of the loop will set it
        dt_next = min(dt * f_inc, dt_max) if n_pos + 1 > n_min else dt
        energy, eabs, fmax, power, fn2, vn2_ahead = compute_forces_kick_ahead(
            pos, radii, weight, k, spi, spj, nshort, spw, field, centre, F, v, dt_next, vk)
        ahead = True
        if energy > e_old + eps_floor * eabs:
            # uphill: undo the step.  The pair list (possibly rebuilt at the trial
            # positions) still covers the restored ones, which lie within one
            # step of them; a later rebuild is triggered by the drift test as usual.
            n_uphill += 1
            pos[:, :] = pos_old
            v[:, :] = 0.0
            if _largest_drift2(pos, pos_sref) > short_lim2:
                nshort, sref_drift = _remake_shortlist(pos, pi, pj, npairs, pw, short_reach,
                                                       spi, spj, spw, pos_sref, pos_ref)
            energy, eabs, fmax, power, fn2 = compute_forces_paired(pos, radii, weight, k, spi,
                                                                   spj, nshort, spw, field,
                                                                   centre, F, v)
            dt = max(dt * f_dec, dt_min)
            alpha = alpha0
            n_pos = 0
            ahead = False       # (also implied: F . 0 = 0 is not > 0)
        if steps < trace_len:
            trace[steps] = energy
        steps += 1
        converged = fmax <= force_tol
    if swapped:
        v_own[:, :] = v
    st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7] = (dt, alpha, float(n_pos), energy,
                                                              eabs, fmax, power, fn2)
    ist[0], ist[1], ist[2] = steps, n_rebuilds, n_uphill
    return pi, pj, npairs, pw, converged
