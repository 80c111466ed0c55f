"""Direct factorisations of the stiffness matrix: CHOLMOD, PARDISO, SuperLU, nested dissection.

The back-ends of ``solve_elastic(method="direct")`` (:mod:`isostat.elastic.system`); which are
importable and which ``auto`` picks: :func:`isostat.elastic.solvers.direct_backends`.

============  ==================================================================================
back-end      what runs
============  ==================================================================================
``cholmod``   supernodal CHOLMOD 3.0.6 (SuiteSparse 4.4.6) on OpenBLAS, both bundled in cvxopt's
              pip wheels (the ``isostat[elastic]`` extra), driven through its C interface
              (:mod:`isostat.elastic._cholmod`), fed :func:`fill_reducing_order` (in 2D the
              dissection with minimum-cover separators + CAMD, :func:`_hybrid_order`);
              in 2D from :data:`isostat.elastic._split.SPLIT_MIN_DOF` DOFs two halves and their interface in two
              threads (:mod:`isostat.elastic._split`);
              ``auto``'s first choice at every size
``pardiso``   MKL PARDISO through pypardiso (``isostat[pardiso]``, ~1 GB of MKL), fed
              :func:`fill_reducing_order` (in 2D the same hybrid order as ``cholmod``)
``cholespy``  CHOLMOD as bundled in cholespy, AMD order (the former ``isostat[elastic]``)
``superlu``   SciPy's SuperLU, symmetric mode, minimum degree on ``K + K^T``: always there
============  ==================================================================================

Issue 27, fourth pass: the memory diet at 2000² (on this virtual machine a page touched for
the first time costs ~3 s of system time per GiB once the process is large, so the peak is
also wall time).  RSS by stage and what was alive during the factorisation:
:mod:`isostat.elastic._split`.  Three changes: (1) each half's matrix is built once, in the
factor's order, after the analysis of its pattern, and CHOLMOD factorises it without its
own permuted copy (:meth:`isostat.elastic._cholmod.Factor.factorize_permuted`; the index
maps and the order freed before; same bits); (2) ``malloc_trim`` before the factorisation
(:func:`isostat.elastic._split._trim`); (3) less amalgamation for factors from
:data:`_LARGE_FACTOR_DOF` DOFs (:func:`_amalgamation`: 4.94 -> 4.69 GiB stored at 2000²,
the bits change there by ~2e-13 relative in D_y).  Whole command, ``isostat susceptibility
--width W --height W --ov 0.02 --samples 1 --seed 1 --json``, default install, the code
before and this one in turn (``/usr/bin/time``; ``nice 19`` at 2000²; load 2.9-3.6, two
other jobs running).  2000², three pairs: peak **7.79-7.80 GiB (8.37 GB)** against 8.75 GiB
(9.40 GB) every time, minor faults 2.52 M against 2.69 M; wall 58.8 / 66.1 / 62.8 s against
66.9 / 66.7 / 61.9 s (ratios 0.88, 0.99, 1.01: no wall-time gain shown at this load),
system 14.1 / 16.2 / 10.9 s against 22.9 / 13.5 / 14.9 s, user 48.5 / 52.8 / 53.2 s against
45.2 / 46.0 / 49.0 s.  (Against (1) alone, load 2.6: 41.7 against 44.7 s, peak 7.80
against 8.19 GiB, system 10.9 against 15.9 s.)  D_y 126.913549964911 against
126.913549964888, residual 3.0e-15 both, trusted.  1000² (3 pairs) 9.24 s (9.03-9.99)
against 9.68 s (8.97-10.36) median wall, peak 2.02 against 2.15 GiB, D_y and residual
identical.  Targets still missed: 2000² <= 6 GB (the factors 4.7 GiB and what the caller
holds, 1.7 GiB, are above it together) and <= 25 s, 1000² <= 5 s.
Quiet (the lead, 20:37-20:45 UTC, nothing else running, load 1.0-1.7; the same command, the
default install, this code against the session's start ``287c8b4`` in turn): 2000² 42.7
against 46.6 s wall, user 51.1 / 55.3 s, system 20.5 / 25.4 s, peak **7.83 GiB (8.40 GB)**
against 8.77 GiB (9.42 GB), 2.52 M / 2.70 M minor faults; 1000² 8.93 / 8.79 / 9.82 s against
16.96 / 10.07 / 9.31 s (the 16.96 an outlier of the old code, user 19.6 s), peak 2.02 against
2.14-2.26 GiB; with one core kept busy 14.2 against 12.4 s.  ``bench_elasticity.py --sizes
1000 --samples 3 --backends cholmod --baseline`` (the API, seeds 1-3): solve 7.13 / 6.17 s
(first / later samples) against 6.97 / 5.97 (1.02-1.03), peak 2.09 against 2.25 GB.
Where the system time comes from (measured by the lead, outside the package): this
virtual machine (Firecracker, free page reporting) charges ~3 s of system time per GiB
the first time a process touches memory beyond the small pool of recently freed pages: an
8 GiB ``np.ones`` in a fresh process took 24.8 s of system time with 4 KiB pages and 17.5 s
with NumPy's huge pages, and 9.6 / 0.8 s to touch again in the same process; 2 GiB
freshly touched, 1.5-1.6 s (4 KiB) and 2.3-6.4 s (huge pages, after the memory had been
idle a few seconds).  So at 2000² about 20-25 s of the run is the first touch of its ~8 GiB,
and NumPy's huge-page advice (``NUMPY_MADVISE_HUGEPAGE=0``) changed nothing measurable
there (33.5 against 35.4 s of system time, one pair).

Issue 27, third pass: the second core (2 cores, shared with other jobs; ``O_v = 0.02``,
``W = H``).  Measured first, by stage, one 1000² solve in one process (wall / CPU s,
load ~3): imports 0.69 / 0.70, network 0.28 / 0.26, framework 0.56 / 0.54, assembly 0.60 /
0.55, load vector 0.07, order 1.64 / 1.61, factorisation 7.19 / 6.88 (CHOLMOD's analysis 1.03,
numeric 5.84 CPU s), two solves 0.61 / 0.61; 11.6 s wall.  The serial Python before the
order is ~2.2 s; the order, the factorisation and the solves (~9.4 s) are what two threads
can share.

* **PARDISO with two threads** (MKL, ``MKL_NUM_THREADS=2``), 1000², same load: fed the
  hybrid order, its analysis (phase 11) 1.6-1.9 s wall / 2.6-2.9 CPU s and its numeric
  factorisation (phase 22) 5.2-6.0 s wall / 9.2-9.7 CPU s, nnz(L) 122.1 M; fed the plain
  dissection (as before) nnz(L) 151.4 M and the order itself 8.2 s against 1.9 s.  So
  PARDISO now gets the hybrid order too (:func:`fill_reducing_order`), but its two threads
  need twice CHOLMOD's CPU for the numeric phase (9.7 against 4.5-5.8 CPU s on one core) and
  buy no wall time here: ``auto`` keeps ``cholmod`` first.  Bits: five factorisations with 2
  threads at 400² gave identical solutions, with and without ``MKL_CBWR=COMPATIBLE``; MKL
  promises run-to-run bits only in its CNR mode, so that is an observation, not a claim.
* **Two halves in two threads** (:mod:`isostat.elastic._split`): one separator ``S`` (the
  minimum vertex cover across the median of y or of x, whichever is smaller: at 1000² the
  y cut, 1768 DOFs, one seam where the periodic x cut has two), each half's extended matrix
  ``[[K_AA, K_AS], [K_SA, K_SS]]`` ordered (hybrid, ``S`` last) and factorised by CHOLMOD in
  its own thread, the interface ``Sigma = L22_A L22_A^T + L22_B L22_B^T - K_SS`` by dense
  ``dpotrf``.  1000², per half (its thread's CPU s): order 0.7, extraction of its matrices
  0.1, CHOLMOD 2.8, Schur complement 0.16; nnz stored 72.7 + 73.1 M (one factor: 141.0 M),
  36.6 + 36.9 GFlop (71.1).  In one process, interleaved, load ~5: order + factorisation
  5.56 and 7.21 s wall (7.9, 7.7 CPU s) against 7.32 and 7.56 s (6.7, 6.9 CPU s) for one
  factor; the split costs ~15 % more CPU (the halves' extra flops, the copies, the dense
  interface), so it wins only where the second core is free.  Smaller sizes (best of 3,
  load ~6, split / one factor, wall and CPU): 100² 1.48, 1.47; 200² 1.27, 1.75; 300² 1.02,
  1.26; 400² 0.86, 1.33: hence ``SPLIT_MIN_DOF`` = 200 000 (between 300² and 400²).
  2000² (``nice``, load 5-9; CPU s of the stages): order + factorisation 54.3 CPU s (per
  half: order 3.8, extraction 0.5, CHOLMOD 20.8, Schur 1.2-1.6; 298 + 301 GFlop; separator
  3542 DOFs) against 43.7 (order 7.2, CHOLMOD 36.5) for one factor; peak RSS 8.76 against
  7.71 GiB: both CHOLMOD workspaces and permuted copies are alive at once, and the halves'
  own upper-triangle copies of ``K`` (~0.55 GiB, estimated).  Residual 4.0e-16,
  forward-error estimate 6e-16 (one factor 3.9e-16, 2.5e-14).
  ``benchmarks/bench_elasticity.py --backends cholmod --baseline`` (the code before, seeds
  1-3, nice 19, load 9-10), new / old: 500² solve 1.37 (first) and 1.31 (later), CPU 1.19,
  1.22; 1000² solve 1.25 and 1.13, CPU 1.10 and 1.08, peak RSS 2.20 / 1.95 GB; with
  ``--busy 1`` (load 10.8) 1000² solve 0.67 and 0.89, CPU 1.02 and 1.13.  With no idle core
  the second thread is a cost of 8-22 % CPU; its wall-time gain needs a free core, which the
  machine never had while these were taken.
  Why ``K_SS`` whole in both halves and not split between them: each extended matrix is
  then a principal submatrix of ``K``, positive definite whenever ``K`` is; with a split
  ``K_SS`` the half above the cut holds its separator joints only through the bonds above
  them, singular at the isostatic limit.  The cancellation in ``Sigma`` is the one the
  one-factor elimination does (the same Schur complement, rounding of the size of
  ``eps ||K_SS||``).  Why explicit zeros on a path through ``S``: CHOLMOD postorders the
  elimination tree, and where ``S`` is not connected through one half the postorder moves
  parts of that half after ``S`` (seen at 40 x 60); the path makes ``S`` a chain at the
  root.  CHOLMOD still orders a node's children by column count, which can put a light
  separator column before a heavy subtree (1000², seed 2: the first separator column at
  position 42); then the separator is moved back to the end of the postordered order and
  analysed again without a postorder (the same tree, the same fill; one more symbolic
  analysis, ~0.4 CPU s per half at 1000²).  Checked on every factor; if it ever failed the
  solve would fall back to one factor.  Dense parts use the wheel's own OpenBLAS, single-threaded and
  built with locking (its ``blas_memory_alloc`` takes a mutex), so both threads may call it
  at once and no result depends on a thread count: same input, same bits, whether the two
  halves overlap or run one after the other (tested).
* **Paired runs at 2000² need both orders** (lead14, 2026-12-22, quiet, default install,
  ``isostat susceptibility --width 2000 --height 2000 --ov 0.02 --samples 1 --seed 1
  --json``, el13's serial stages against the code before them, ``af1e684``): the first run
  of a series pays more system time (first touch of memory the host has taken back), so
  pairs run always new-then-old read as a regression of the new code.  Run as old, new,
  new, old and then new, old, old, new: new 43.6 / 42.3 / 47.1 / 43.6 s wall (user 53.6 /
  51.1 / 54.1 / 53.6, system 24.7 / 22.3 / 28.6 / 24.4), old 48.9 / 41.7 / 47.1 / 47.8 s
  (user 57.1 / 51.3 / 57.6 / 57.8, system 28.2 / 21.7 / 26.4 / 26.6); peak 7.50-7.54 against
  7.78-7.86 GiB; D_y 126.91354996491103 in all eight.  So el13's stages cost no time at
  2000² (medians 43.6 against 47.5 s; user time 3.5 s less), and the "+4-6 s of system time"
  of the stop before came from the order of its pairs.  glibc's transparent huge pages
  for every allocation (``GLIBC_TUNABLES=glibc.malloc.hugetlb=1``: minor faults 0.11-0.14 M
  against 2.63 M) gave 45.8 / 40.0 / 56.6 / 51.7 s against 45.6 / 39.2 / 45.5 s: no gain
  on this host, not used.
* **Misses** (one sample, 2 shared cores, never quiet while measured): 1000² <= 5 s and
  2000² <= 25 s need the second core free and more: the serial Python before the order
  (~2.2 s at 1000², ~6 s at 2000²) and the halves' own ~3.8 s (1000²) / ~26 s (2000²) of CPU
  each are above them even with perfect overlap.  6 GB at 2000²: the float64 factor alone is
  ~5.3 GiB (5.7 GB) with this order (the halves together 5.4 GiB), the network, framework
  and ``K`` 1.8 GiB at the factorisation's start: not reachable with a float64 direct
  factor, split or not (the split adds ~1 GiB of concurrent workspace).
* **Quiet, whole command** (the lead, 18:24-18:39 UTC, nothing else running; ``isostat
  susceptibility --width W --height W --ov 0.02 --samples 1 --seed 1 --json``, split against
  the one-factor code run in turn): 1000² 9.71 against 12.13 s wall (3 pairs, 0.81), CPU
  14.97 against 12.12 s, peak 2.21 against 1.98 GiB; with one core kept busy 11.60 against
  10.32 s (1.12); 2000² 40.4 against 64.2 s, peak 8.77 against 7.65 GiB, D_y equal to
  1.3e-13 relative.  Kept for the quiet wall time; on a busy machine it costs ~12 %.

Issue 27, second pass (``isostat susceptibility --width 1000 --height 1000 --ov 0.02
--samples 1 --json``, seed 0; per-stage CPU seconds of the process (all threads) and RSS,
from wrapping the stage functions and reading ``/proc/self/status`` ``VmRSS``/``VmHWM``; the
machine was loaded, load average 11-12 on 2 cores, so wall times there say little and the
CPU seconds are inflated by the shared caches):

========================================  ===========  =====================================
stage at 1000² (2 M DOF)                  before       now
========================================  ===========  =====================================
start-up, imports, numba cache loads      0.90         0.86
generate the network                      0.34         0.34
its framework                             0.37         0.38
perturbation check (a zero bond array)    0.21         0.02
assemble ``K``                            0.42         0.44
load vector                               0.32         0.08
order                                     1.46         2.03 (dissection 1.11, CAMD 0.67)
cvxopt's triplets + ``spmatrix``          1.26         --
symbolic analysis                         1.31         ~0.9-1.0
numeric factorisation                     5.76         ~4.6
two solves (refinement step)              0.91         0.73
residual / forward error, record          0.22         0.22
**total CPU s**                           **13.55**    **11.37**
peak RSS (``VmHWM``)                      2.77 GiB     1.93 GiB
========================================  ===========  =====================================

The same factorisation in one process, orders interleaved (1000², CPU s, load 11-12): the
former order with CHOLMOD's default amalgamation, numeric 5.53 / 5.59 s, 144.1 M nnz(L),
188.3 M stored, 95.3 GFlop; now 4.54 / 4.62 s, 115.5 M, 141.0 M, 71.1 GFlop (-18 % time,
-25 % memory of the factor).  What changed, each measured:

* **No copy of K.**  cvxopt's interface needs its ``spmatrix`` (built from triplets of the
  upper triangle with 64-bit indices, 1.26 s) and copies it again into a CHOLMOD matrix on
  each of ``symbolic`` and ``numeric``.  The C interface takes ``K``'s CSR arrays as they are
  (int32; a symmetric CSR is its CSC, ``stype = 1`` reads one triangle); CHOLMOD's permuted
  copy of that triangle is the only one.  Bits: identical to cvxopt's interface for the
  same order and parameters (tested).
* **Separators**: the minimum vertex cover of the cut bonds (König, from a maximum
  matching; :func:`_min_cover`) instead of the smaller one-sided cover: -22 % flops, -9 %
  stored at 1000² (91.0 -> 71.1 GFlop, 154.4 M -> 141.0 M), for +0.4 s of ordering.
  Several cut positions per part (the 0.42 ... 0.58 quantiles, keeping the smallest cover)
  gave 1-2 % at 500² for twice the ordering time: not kept.
* **CAMD below 4096 joints** (:data:`_CAMD_LEAF`): -14 % nnz(L), -6 % flops at 500².
* **Amalgamation** (:data:`_NRELAX`, :data:`_ZRELAX`): -12 % stored at the same speed.
* **Threads**: none to be had.  The OpenBLAS in cvxopt's wheel is built ``SINGLE_THREADED``
  (``openblas_get_config()``: ``OpenBLAS 0.3.15 DYNAMIC_ARCH NO_AFFINITY Zen
  SINGLE_THREADED``): the factorisation runs on one core on the default path, whatever
  ``OPENBLAS_NUM_THREADS`` says, and so one per worker in a pool (the earlier note of "the
  same bits with 1 and 2 OpenBLAS threads" compared one thread with one thread).  PARDISO
  (MKL) is the threaded back-end.
* **Reuse across an ensemble**: the order of the full lattice (every bond present; computed
  once per size) costs more fill than each sample's own order, at 500² nnz(L) / flops:
  own geometric order 30.7 M / 11.4 G; full-lattice geometric 37.2 M / 14.9 G; METIS
  (pymetis, joint graph) on the sample 22.2 M / 6.8 G, on the full lattice 39.8 M / 16.4 G.
  So no order is shared; what is sample-independent and reused is the loaded library, its
  checked layout and the compiled kernels.  METIS itself took 1.6 CPU s at 500² (250 k
  joints): more than the flops it saves over the order here.
* **The trust check** needs ``x``, ``r = b - K x`` and ``dx = K^-1 r``: two solves are the
  least for a refinement-based forward-error estimate; each is one pass over the factor
  (0.36 CPU s at 1000²).  Solves go column by column (as cvxopt does), so a column's bits do
  not depend on the others.
* **2000²** (8 M DOF; ``nice``, load ~11): before 88.8 CPU s and 11.2 GiB (issue 27's first
  pass, load 14-20); with the C interface, CAMD and the amalgamation but the one-sided
  separators 63.9 CPU s (factorisation 47.2 s) and 8.15 GiB; RSS by stage: network 0.29,
  framework 0.59 (transient 0.89), ``K`` assembled 1.67 (transient 2.42), order 2.54, at the
  factorisation's start 1.79, after it 7.56 (so the factor ~5.8 GiB), peak 8.15 GiB during it
  (CHOLMOD's permuted triangle and workspace).  With the minimum-cover separators (this
  order): 60.5 and 62.8 CPU s in two runs (load 11 and 14; factorisation 37.7 and 41.6 s,
  dissection 8.0 then, after a fix, 5.4 s, CAMD 3.2 s), RSS 1.79 GiB at the
  factorisation's start, 7.08 after it (the factor ~5.3 GiB), peak 7.66 GiB; trusted,
  residual 4.4e-15, log10 D_y as before to 1e-13.  ``benchmarks/bench_elasticity.py --sizes
  2000 --backends cholmod --baseline <old tree> --samples 1`` (seed 1, load 11-12): 63.7
  against 94.9 CPU s, 7.65 against 11.19 GiB.
  The issue's 6 GB would need a factor below ~4.5 GiB: a float64 direct factor of this
  lattice does not fit there with any order tried (METIS saves another ~10 % of nnz(L)).

Earlier measurements (issue 27, first pass):

Why (issue 27; ``O_v = 0.02``, ``W = H``, seed 1; figures from ``benchmarks/bench_elasticity.py``
and from PARDISO's symbolic analysis, which reports ``nnz(L)`` and the factorisation's flops for
any given order, so that orders can be compared independently of the machine's load):

* **Where the time went.**  At 400² (318 400 DOF) with cholespy the factorisation was 6.0 s of a
  6.9 s solve (assembly 0.28 s, ordering 0.16 s, solves 0.10 s; quiet machine); with ``cholmod``
  it is ~70 % and the geometric order ~15 % (wall, loaded machine; the rest assembly, load vector,
  the two solves of the refinement step and the residual checks, a few per cent each).  cholespy
  compiles CHOLMOD's supernodal code but links the *reference* BLAS/LAPACK 3.8 that it bundles
  (``cholespy.libs/libblas-*.so.3.8.0``), so the dense supernode updates run unblocked: one core,
  a few GFlop/s.  cvxopt bundles the same CHOLMOD with OpenBLAS (blocked; single-threaded,
  see above).  Same run, load ~10 on 2 cores: whole solve 6.7 s (cholmod) vs 10.2 s (pardiso) vs 21.6 s (cholespy).
* **Orders** (``nnz(L)`` / factor flops): 400²: this module's geometric nested dissection
  19.8 M / 6.3 GFlop (before issue 27: 24.2 M / 6.8 GFlop, with 64-joint leaves in natural order
  and the separator always on the lower side of the cut), METIS (pymetis) 14.2 M / 3.6 GFlop,
  PARDISO's own METIS 14.6 M / 3.8 GFlop, AMD 16.3 M / 6.7 GFlop.  1000² (2 M DOF): geometric
  152.0 M / 101 GFlop in 1.4 s CPU (before: 178.3 M / 103 GFlop), METIS 109.6 M / 60 GFlop in
  11.7 s CPU, AMD 136.9 M / 143 GFlop.  METIS's separators follow the missing bonds and save 40 %
  of the flops, but computing them costs more than they save on 2 cores (and pymetis would be one
  more dependency); the geometric order is computed in O(n log n) from the positions and stays
  the default.
* **At 2000²** (8 M DOF) one ``cholmod`` sample (generation, assembly, order, factorisation,
  solves, checks) took 89 CPU seconds and 11.2 GiB peak RSS (residual 5e-16, trusted), with the
  machine loaded (load average 14-20 on 2 cores, so the wall time, 736 s, says nothing). The
  factor alone is an estimated ~5 GB in float64 with this order (~4 n log2 n entries), and a METIS
  order would save about a quarter of it: the 6 GB of the issue's target needs a different method,
  not a different back-end.
* **Reuse across an ensemble.** The full-lattice pattern with absent bonds as explicit zeros (one
  ordering and one symbolic analysis for every realisation) has 34 % more fill than each
  realisation's own pattern (400²: 32.5 M vs 24.2 M, both with the pre-issue-27 order), more than
  the ordering and symbolic analysis it would save (the order ~15 % of a solve): not used. What is
  reused is what is sample-independent and costly: the compiled kernels (numba cache), the loaded
  libraries, MKL's location (:func:`_locate_mkl_rt`).
* **Mixed precision** is not usable here: ``K`` of a near-isostatic network is beyond single
  precision.  PARDISO's float32 Cholesky (``iparm[27] = 1``) stops on a zero pivot already at
  200² (error -4), and its float32 LDLᵀ perturbs 1488 pivots, after which float64 iterative
  refinement diverges (NaN).
* **Not counted for the default install**: scikit-sparse (CHOLMOD) has no wheels on PyPI (an
  sdist needing ``libsuitesparse-dev``); MUMPS: the only wheel of python-mumps for CPython 3.11
  (0.0.2) was built against NumPy 1 and fails to import under NumPy 2, mumpspy needs a system
  MUMPS.

Bit-reproducibility: every back-end is deterministic on one machine and library build (same input
-> same bits, tested for ``cholmod``, which runs on one thread, above, and for its two-half
form, each half on one thread with single-threaded BLAS); the order is a pure function of the
positions and the pattern.  The two-half form rounds differently from the one factor (at 1000²
the solutions differ by 2e-13 relative; both pass the same residual and forward-error checks):
which one runs depends on the system's size only (:data:`isostat.elastic._split.SPLIT_MIN_DOF`).
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import math
import os
import site
import sys
from ctypes.util import find_library

import numba
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from isostat._validate import UnsupportedValueError
from isostat.elastic import _cholmod
from isostat.elastic.linalg import FloppyNetworkError
from isostat.elastic.solvers import (DIRECT_BACKENDS, _importable, available_direct_backends,
                                     choose_direct_backend)


__all__ = ["nested_dissection_order", "estimated_factor_bytes", "fill_reducing_order"]

#: Joints per leaf of :func:`_hybrid_order`: below this the dissection stops and CAMD orders
#: the leaves (and, within their constraint sets, the separators).  Measured at 500²
#: (``O_v = 0.02``, seed 1; CHOLMOD's symbolic analysis): leaves of 4 joints without CAMD
#: (the plain order) nnz(L) 30.7 M, 11.4 GFlop; with CAMD, leaves of 4 / 64 / 512 / 4096:
#: 29.8 / 28.8 / 27.5 / 26.4 M and 10.9 / 10.9 / 10.8 / 10.7 GFlop.
_CAMD_LEAF = 4096

#: CHOLMOD's relaxed amalgamation (``Common->nrelax``, ``zrelax``; its defaults 4, 16, 48 and
#: 0.8, 0.1, 0.05).  Measured at 500² (hybrid order, 10.7 GFlop, CPU seconds of the
#: numeric factorisation, one core): defaults 37.2 M stored entries, 1.12-1.18 s; these
#: (2, 8, 24; 0.5, 0.05, 0.02) 32.7 M, 1.14-1.25 s; (1, 4, 12; 0.3, 0.02, 0.01) 30.7 M,
#: 1.29 s; none 29.7 M, 1.52 s; (8, 32, 96; 0.9, 0.2, 0.1) 47.5 M, 1.14 s.  12 % less memory
#: for the factor at the same speed (within the noise of a loaded machine).
_NRELAX = (2, 8, 24)
_ZRELAX = (0.5, 0.05, 0.02)

#: Less amalgamation for a factor of at least :data:`_LARGE_FACTOR_DOF` DOFs (one half of the
#: split at 2000², issue 27's fourth pass; CHOLMOD's symbolic analysis of both halves, seed
#: 1, stored entries / GiB: CHOLMOD's defaults 737.0 M / 5.49, :data:`_NRELAX` 662.8 M /
#: 4.94, these 630.1 M / 4.69, none 602.3 M / 4.49; nnz(L) 539.7 M and 599 GFlop in every
#: case).  Numeric factorisation, both halves one after the other in one process (CPU s,
#: faults included; load 2-3): 2000² 34.5, 29.6 s (these: 31.7, 30.7 s); 1000² (the halves
#: there ~1 M DOFs) 4.87 s against 5.24 s for these (+8 %) and 6.01 s (+23 %) for none.  So
#: from this size the smaller factor costs no time (its 0.25 GiB fewer pages to fault, at
#: ~3 s of system time per GiB on this virtual machine, pay for the smaller supernodes),
#: and below it the amalgamation above stays.
_NRELAX_LARGE = (1, 4, 12)
_ZRELAX_LARGE = (0.3, 0.02, 0.01)
_LARGE_FACTOR_DOF = 3_000_000


def _amalgamation(n: int) -> dict:
    """CHOLMOD's ``nrelax``/``zrelax`` (keywords of :class:`isostat.elastic._cholmod.Factor`)
    for a factor of ``n`` DOFs: by size only, so the bits never depend on the machine."""
    if n >= _LARGE_FACTOR_DOF:
        return {"nrelax": _NRELAX_LARGE, "zrelax": _ZRELAX_LARGE}
    return {"nrelax": _NRELAX, "zrelax": _ZRELAX}

#: 3D fill constant of :func:`estimated_factor_bytes`: ``nnz(L) ~ _FILL_3D n^(4/3)`` with the
#: geometric order.  Measured (CHOLMOD simplicial factor of the 3D pile, ``O_v = 0.05``, seed 1,
#: this module's order): ``nnz(L) / n^(4/3)`` = 7.8 at 12³ (4 320 DOF), 10.0 at 20³ (21 600),
#: 11.5 at 30³ (75 600); it still creeps up (the separators' ``log`` factors), so 13 is a 40³
#: figure, an under-estimate at 80³ by perhaps 15 %.
_FILL_3D = 13.0

class _Factor:
    """A factorisation of the SPD stiffness with ``solve(b)``; ``notes`` says what happened."""

    backend = ""

    def __init__(self) -> None:
        self.notes: list[str] = []
        self.perturbed_pivots = 0

    def solve(self, b: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def free(self) -> None:
        pass


@numba.njit(cache=True, fastmath=False)
def _cut_separator(perm, lo, hi, xy, axis, side, cdeg, indptr, indices, d=2,
                   mark=True):  # pragma: no cover
    """Split ``perm[lo:hi]`` at the median of ``axis`` and mark a separator of the cut.

    On return ``side[j]`` is 1 or 2 (below / above the median) or 3 (separator) for every
    joint of the part; returns the separator size.  The separator is the smaller of the
    two one-sided covers of the cut bonds (the side-1 joints with a side-2 neighbour, or
    the side-2 joints with a side-1 neighbour), so no bond joins the sides once it is out.
    ``cdeg`` is workspace; ``d`` the block size of ``K`` (the dimension); ``mark=False``
    only splits (sides 1 and 2, no separator; returns 0), for :func:`_min_cover`.
    """
    m = hi - lo
    vals = np.empty(m)
    for q in range(m):
        vals[q] = xy[perm[lo + q], axis]
    med = np.median(vals)
    na = 0
    for q in range(lo, hi):
        j = perm[q]
        if xy[j, axis] < med:
            side[j] = 1
            na += 1
        else:
            side[j] = 2
    if na == 0 or na == m:  # degenerate coordinates: split by position in the list
        for q in range(lo, hi):
            side[perm[q]] = 1 if q - lo < m // 2 else 2
    if not mark:
        return 0
    count = np.zeros(3, dtype=np.int64)
    for q in range(lo, hi):
        j = perm[q]
        cdeg[j] = 0
        for p in range(indptr[d * j], indptr[d * j + 1], d):
            g = indices[p] // d
            if side[g] != 0 and side[g] != side[j]:
                cdeg[j] = 1
                count[side[j]] += 1
                break
    keep = 1 if count[1] <= count[2] else 2
    for q in range(lo, hi):
        j = perm[q]
        if cdeg[j] == 1 and side[j] == keep:
            side[j] = 3
    return count[keep]


@numba.njit(cache=True, fastmath=False)
def _min_cover(perm, lo, hi, side, indptr, indices, d, mate, stamp, stk_v, stk_p, via,
               tagbox):  # pragma: no cover - compiled
    """Mark (``side = 3``) a minimum vertex cover of the bonds between sides 1 and 2.

    König: a maximum matching of the bipartite graph of the cut bonds (augmenting paths,
    Kuhn's depth-first search from every side-1 joint in part order), then ``Z`` = the
    joints reachable from the unmatched side-1 joints by alternating paths; the cover is
    (side 1 without ``Z``) plus (side 2 in ``Z``).  Never larger than either one-sided cover
    of :func:`_cut_separator`.  ``mate`` (all -1 on entry and on return), ``stamp`` (values
    at most ``tagbox[0]``, which grows), ``stk_v``, ``stk_p``, ``via``: workspace of length n.
    Returns the cover's size.
    """
    tag = tagbox[0] + 1
    for q in range(lo, hi):
        u = perm[q]
        if side[u] != 1 or mate[u] >= 0 or stamp[u] == tag:
            continue
        # the stamps of a failed search stay: what it saw cannot reach a free side-2 joint
        # until the matching changes (a new stamp after each augmentation), so a run of
        # failures costs one pass over the cut, not one each
        stamp[u] = tag
        top = 1
        stk_v[0] = u
        stk_p[0] = indptr[d * u]
        via[0] = -1
        found = -1
        while top > 0:
            v = stk_v[top - 1]
            p = stk_p[top - 1]
            end = indptr[d * v + 1]
            pushed = False
            while p < end:
                g = indices[p] // d
                p += d
                if side[g] != 2 or stamp[g] == tag:
                    continue
                stamp[g] = tag
                if mate[g] < 0:
                    found = g
                    break
                w = mate[g]
                if stamp[w] != tag:
                    stamp[w] = tag
                    stk_p[top - 1] = p
                    stk_v[top] = w
                    stk_p[top] = indptr[d * w]
                    via[top] = g
                    top += 1
                    pushed = True
                    break
            if found >= 0:
                break
            if not pushed:
                stk_p[top - 1] = p
                top -= 1
        if found >= 0:
            r = found
            for k in range(top - 1, -1, -1):
                v = stk_v[k]
                nxt = via[k]
                mate[v] = r
                mate[r] = v
                r = nxt
            tag += 1
    # König: alternating reachability from the unmatched side-1 joints of the cut
    tag += 1
    nq = 0
    for q in range(lo, hi):
        u = perm[q]
        if side[u] == 1 and mate[u] < 0:
            stamp[u] = tag
            stk_v[nq] = u
            nq += 1
    head = 0
    while head < nq:
        v = stk_v[head]
        head += 1
        for p in range(indptr[d * v], indptr[d * v + 1], d):
            g = indices[p] // d
            if side[g] != 2 or stamp[g] == tag:
                continue
            stamp[g] = tag
            w = mate[g]
            if w >= 0 and stamp[w] != tag:
                stamp[w] = tag
                stk_v[nq] = w
                nq += 1
    size = 0
    for q in range(lo, hi):
        u = perm[q]
        cut = False
        for p in range(indptr[d * u], indptr[d * u + 1], d):
            g = indices[p] // d
            if (side[g] == 1 or side[g] == 2) and side[g] != side[u]:
                cut = True
                break
        if cut:
            if (side[u] == 1 and stamp[u] != tag) or (side[u] == 2 and stamp[u] == tag):
                via[size] = u
                size += 1
    for q in range(size):
        side[via[q]] = 3
    for q in range(lo, hi):
        mate[perm[q]] = -1
    tagbox[0] = tag
    return size


@numba.njit(cache=True, fastmath=False, nogil=True)
def _cover_workspace(n):  # pragma: no cover - compiled
    """The work arrays of :func:`_min_cover` for ``n`` joints: ``(mate, stamp, stk_v, stk_p,
    via, tagbox)`` (int64; ``mate`` all -1, ``stamp`` and ``tagbox`` zero)."""
    return (np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64),
            np.empty(n, dtype=np.int64), np.zeros(1, dtype=np.int64))


@numba.njit(cache=True, fastmath=False, nogil=True)
def _nested_dissection_kernel(xy, indptr, indices, leaf, cover=0):  # pragma: no cover
    """Geometric nested dissection of the free joints (``d x d``-block CSR of K given,
    ``d = xy.shape[1]``).

    A part is cut at the median of its longest coordinate, the first on ties
    (:func:`_cut_separator`; choosing instead the axis with the smaller separator, at twice
    the cost, gave the same fill at 400²); the separator is numbered after both sides, which
    are dissected in turn.  In 3D the separators are planes of the box.  Returns the
    elimination order of the joints, and ``starts`` (int8, shape (n,)): 1 where a part or a
    separator begins in that order, so that the runs between two starts are the leaves and
    separators of the dissection tree (the constraint sets of :func:`_hybrid_order`).
    """
    n = xy.shape[0]
    d = xy.shape[1]
    perm = np.arange(n)
    starts = np.zeros(n + 1, dtype=np.int8)
    starts[0] = 1
    side = np.zeros(n, dtype=np.int8)
    cdeg = np.zeros(n, dtype=np.int64)
    stack_lo = np.empty(256, dtype=np.int64)
    stack_hi = np.empty(256, dtype=np.int64)
    stack_lo[0] = 0
    stack_hi[0] = n
    top = 1
    buf = np.empty(n, dtype=np.int64)
    if cover:
        mate, stamp, stk_v, stk_p, via, tagbox = _cover_workspace(n)
    while top > 0:
        top -= 1
        lo = stack_lo[top]
        hi = stack_hi[top]
        m = hi - lo
        if m <= leaf:
            continue
        axis = 0
        best = -1.0
        for c in range(d):
            cmin = np.inf
            cmax = -np.inf
            for q in range(lo, hi):
                j = perm[q]
                cmin = min(cmin, xy[j, c])
                cmax = max(cmax, xy[j, c])
            if c == 0 or cmax - cmin > best:
                axis = c
                best = cmax - cmin
        if cover:
            _cut_separator(perm, lo, hi, xy, axis, side, cdeg, indptr, indices, d, False)
            _min_cover(perm, lo, hi, side, indptr, indices, d, mate, stamp, stk_v, stk_p, via,
                       tagbox)
        else:
            _cut_separator(perm, lo, hi, xy, axis, side, cdeg, indptr, indices, d)
        k = 0
        for want in (1, 2, 3):
            for q in range(lo, hi):
                j = perm[q]
                if side[j] == want:
                    buf[k] = j
                    k += 1
        n1 = 0
        n2 = 0
        for q in range(m):
            j = buf[q]
            perm[lo + q] = j
            if side[j] == 1:
                n1 += 1
            elif side[j] == 2:
                n2 += 1
        for q in range(lo, hi):
            side[perm[q]] = 0
        starts[lo + n1] = 1
        starts[lo + n1 + n2] = 1
        if top + 2 > stack_lo.shape[0]:  # grow the explicit stack
            stack_lo = np.concatenate((stack_lo, np.empty(stack_lo.shape[0], dtype=np.int64)))
            stack_hi = np.concatenate((stack_hi, np.empty(stack_hi.shape[0], dtype=np.int64)))
        stack_lo[top] = lo
        stack_hi[top] = lo + n1
        top += 1
        stack_lo[top] = lo + n1
        stack_hi[top] = lo + n1 + n2
        top += 1
    return perm, starts[:n]


def nested_dissection_order(positions: np.ndarray, K: sp.csr_matrix,
                            period_x: float | None = None, leaf: int = 4, *,
                            period_y: float | None = None) -> np.ndarray:
    """Fill-reducing DOF order (shape (d n_free,)) by geometric nested dissection.

    ``positions`` (shape (n_free, d), ``d`` = 2 or 3) are the positions of the free joints
    in DOF order, ``K`` the (d n_free, d n_free) CSR stiffness matrix whose sparsity pattern
    is dissected, ``period_x`` the period of x (``None``: not periodic; x is then wrapped
    into ``[0, period_x)``), ``period_y`` likewise for y (3D lateral period); the ``d`` DOFs
    of a joint stay together; parts of at most ``leaf`` joints are not dissected further.
    Computed in O(n log n); the user ordering of CHOLMOD and PARDISO (measurements in the
    module docstring).  The same code orders 3D frameworks (cuts by planes normal to the
    longest side of each part).
    """
    xy = np.array(positions, dtype=float)
    if xy.ndim != 2 or xy.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape (n_free, 2) or (n_free, 3), got {xy.shape}")
    d = xy.shape[1]
    if K.shape != (d * len(xy), d * len(xy)):
        raise ValueError(f"K must have shape ({d * len(xy)}, {d * len(xy)}) for {len(xy)} "
                         f"joints in {d}D, got {K.shape}")
    if period_x is not None:
        xy[:, 0] = np.mod(xy[:, 0], period_x)
    if period_y is not None:
        xy[:, 1] = np.mod(xy[:, 1], period_y)
    order, _ = _nested_dissection_kernel(xy, K.indptr.astype(np.int64),
                                         K.indices.astype(np.int64), leaf)
    return np.column_stack([d * order + c for c in range(d)]).ravel()


@numba.njit(cache=True, fastmath=False, nogil=True)
def _joint_pattern(indptr, indices, d):  # pragma: no cover - compiled
    """CSR pattern (int32) of the joint graph of a ``d x d``-block CSR matrix."""
    n = (indptr.shape[0] - 1) // d
    jp = np.empty(n + 1, dtype=np.int32)
    jp[0] = 0
    for f in range(n):
        jp[f + 1] = jp[f] + (indptr[d * f + 1] - indptr[d * f]) // d
    ji = np.empty(jp[n], dtype=np.int32)
    for f in range(n):
        q = jp[f]
        for p in range(indptr[d * f], indptr[d * f + 1], d):
            ji[q] = indices[p] // d
            q += 1
    return jp, ji


def _hybrid_order(positions: np.ndarray, K: sp.csr_matrix, period_x: float | None,
                  leaf: int = _CAMD_LEAF, cover: int = 1) -> np.ndarray:
    """DOF order: geometric nested dissection down to ``leaf`` joints, then CAMD.

    The dissection's leaves and separators, in its elimination order, are CAMD's constraint
    sets (``cholmod_camd`` on the joint graph): the tree is kept, CAMD's minimum degree
    orders the joints inside each set (what CHOLMOD's own NESDIS does after METIS).  2D.
    """
    xy = np.array(positions, dtype=float)
    if period_x is not None:
        xy[:, 0] = np.mod(xy[:, 0], period_x)
    # K's own int32 arrays (no int64 copy: 0.7 GB at 2000²)
    perm, starts = _nested_dissection_kernel(xy, K.indptr, K.indices, leaf, cover)
    cmember = np.empty(len(perm), dtype=np.int32)
    cmember[perm] = np.cumsum(starts, dtype=np.int64) - 1
    jp, ji = _joint_pattern(K.indptr, K.indices, 2)
    order = _cholmod.camd(jp, ji, cmember)
    return np.column_stack([2 * order, 2 * order + 1]).ravel()


def fill_reducing_order(positions: np.ndarray, K: sp.csr_matrix, backend: str,
                        period_x: float | None = None, period_y: float | None = None
                        ) -> np.ndarray:
    """The order fed to ``backend``: :func:`_hybrid_order` for ``cholmod`` in 2D where the
    ctypes binding (:mod:`isostat.elastic._cholmod`) works, else :func:`nested_dissection_order`
    (PARDISO, and 3D: as before, bit for bit)."""
    if backend in ("cholmod", "pardiso") and positions.shape[1] == 2 and _cholmod.available():
        return _hybrid_order(positions, K, period_x)
    return nested_dissection_order(positions, K, period_x, period_y=period_y)


@contextlib.contextmanager
def quiet_stdout():
    """File descriptor 1 points at 2 (stderr) inside the block: whatever a C library prints
    (CHOLMOD, OpenBLAS's ``xerbla``, MKL) cannot reach stdout, where ``--json`` records go.

    C's buffered ``stdout`` is flushed before fd 1 is put back, so nothing printed inside
    leaks out later.  Not thread-safe against another thread writing to fd 1 meanwhile.
    """
    try:
        sys.stdout.flush()
    except (AttributeError, ValueError, OSError):
        pass
    try:
        saved = os.dup(1)
    except OSError:  # no fd 1 at all: nothing to protect
        yield
        return
    try:
        os.dup2(2, 1)
    except OSError:  # no fd 2 to point at: leave fd 1 as it is
        os.close(saved)
        yield
        return
    try:
        yield
    finally:
        try:
            _LIBC.fflush(None)
        except (AttributeError, OSError):  # pragma: no cover - no C library handle
            pass
        os.dup2(saved, 1)
        os.close(saved)


_LIBC = ctypes.CDLL(None)


def _locate_mkl_rt() -> None:
    """Point pypardiso at MKL's runtime once per process.

    ``PyPardisoSolver()`` otherwise searches the whole of ``sys.prefix`` with
    a recursive glob on *every* construction (measured: 0.25-3 s each); we do
    that search once, in pypardiso's own order, and pass the result through
    its documented ``PYPARDISO_MKL_RT`` variable.
    """
    if os.environ.get("PYPARDISO_MKL_RT") or _MKL_RT_SEARCHED:
        return
    _MKL_RT_SEARCHED.append(True)
    # pip's mkl wheel puts it straight into <prefix>/lib: look there first (cheap), then
    # where pypardiso would (find_library runs ldconfig/gcc: slow, but once).
    quick = sorted(glob.glob(f"{sys.prefix}/lib/libmkl_rt.so*"), key=len)
    path = quick[0] if quick else (find_library("mkl_rt") or find_library("mkl_rt.1"))
    if path is None:
        hits = (glob.glob(f"{sys.prefix}/[Ll]ib*/**/*mkl_rt*", recursive=True)
                or glob.glob(f"{site.USER_BASE}/[Ll]ib*/**/*mkl_rt*", recursive=True))
        path = sorted(hits, key=len)[0] if hits else None
    if path is not None:
        os.environ["PYPARDISO_MKL_RT"] = path


_MKL_RT_SEARCHED: list = []


class _PardisoFactor(_Factor):
    backend = "pardiso"

    def __init__(self, K: sp.csr_matrix, order: np.ndarray | None = None) -> None:
        super().__init__()
        self._A = sp.triu(K, format="csr")
        self._A.sort_indices()
        if not np.diff(self._A.indptr).all():
            raise FloppyNetworkError("stiffness matrix has an empty row: a DOF no bond reaches")
        self._order = order
        try:
            self._ps = self._factor(2)                      # real SPD: Cholesky
        except _PardisoError:
            # Not numerically positive definite (a zero mode, or conditioning beyond float64):
            # symmetric indefinite LDL^T with pivot perturbation, which reports perturbed pivots.
            self.notes.append("Cholesky failed (K not numerically positive definite); used LDL^T")
            self._ps = self._factor(-2)
            self.perturbed_pivots = int(self._ps.iparm[13])
        self.factor_nnz = int(self._ps.iparm[17])

    def _factor(self, mtype: int):
        _locate_mkl_rt()
        import pypardiso
        from pypardiso.pardiso_wrapper import PyPardisoError

        ps = pypardiso.PyPardisoSolver(mtype=mtype)
        # iparm (0-based as in MKL's C interface): [0]=1 use these values, [1]=2 METIS,
        # [4]=1 user ordering, [9]=8 pivot perturbation 1e-8, [17]=-1 report nnz(L),
        # [20]=1 Bunch-Kaufman pivoting (indefinite case).
        ps.iparm[0] = 1
        ps.iparm[1] = 2
        ps.iparm[9] = 8
        ps.iparm[17] = -1
        ps.iparm[20] = 1
        if self._order is not None:
            ps.perm = (self._order + 1).astype(np.int32)   # pypardiso passes 1-based indices
            ps.iparm[4] = 1
        ps._check_A(self._A)
        ps.set_phase(12)
        try:
            ps._call_pardiso(self._A, np.zeros((self._A.shape[0], 1)))
        except PyPardisoError as exc:
            ps.free_memory(everything=True)
            raise _PardisoError(str(exc)) from None
        return ps

    def solve(self, b: np.ndarray) -> np.ndarray:
        # phase 33 straight away: pypardiso's public solve() re-hashes K on every call
        self._ps.set_phase(33)
        x = self._ps._call_pardiso(self._A, np.asfortranarray(b.reshape(-1, 1)))
        return np.asarray(x).reshape(b.shape)

    def free(self) -> None:
        self._ps.free_memory(everything=True)


class _PardisoError(Exception):
    pass


class _CholespyFactor(_Factor):
    backend = "cholespy"

    def __init__(self, K: sp.csr_matrix) -> None:
        super().__init__()
        import cholespy

        try:
            self._cs = cholespy.CholeskySolverD(
                K.shape[0], K.indptr.astype(np.int32), K.indices.astype(np.int32),
                np.ascontiguousarray(K.data), cholespy.MatrixType.CSR)
        except ValueError as exc:
            raise _NotPositiveDefinite(str(exc)) from None

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.zeros_like(b)
        self._cs.solve(np.ascontiguousarray(b), x)
        return x


class _CholmodFactor(_Factor):
    """Supernodal CHOLMOD (SuiteSparse) with OpenBLAS, the library in cvxopt's pip wheel.

    Driven through its C interface (:mod:`isostat.elastic._cholmod`): ``K``'s CSR arrays
    go in as they are, int32, no copy; where that binding refuses the bundled library
    (another version), through cvxopt's ``cholmod`` module (a triplet copy of the
    triangle with 64-bit indices, and cvxopt's own copy per call).  ``order`` (a
    fill-reducing DOF permutation) is used as given; without one CHOLMOD's default runs
    (AMD).  ``L L^T`` in float64, on one core: the wheel's OpenBLAS is built
    ``SINGLE_THREADED`` (``openblas_get_config()``).  A matrix that is not numerically
    positive definite raises :class:`_NotPositiveDefinite` (the caller falls back).
    """

    backend = "cholmod"

    def __init__(self, K: sp.csr_matrix, order: np.ndarray | None = None) -> None:
        super().__init__()
        self._F = self._C = None
        if _cholmod.available():
            try:
                self._C = _cholmod.Factor(K.indptr, K.indices, K.data, order,
                                          **_amalgamation(K.shape[0]))
            except _cholmod.NotPositiveDefinite as exc:
                raise _NotPositiveDefinite(str(exc)) from None
            self.factor_nnz = self._C.stored
            return
        self._factor_cvxopt(K, order)

    def _factor_cvxopt(self, K: sp.csr_matrix, order: np.ndarray | None) -> None:
        from cvxopt import cholmod, matrix, spmatrix

        self._cholmod, self._matrix = cholmod, matrix
        n = K.shape[0]
        # K is symmetric: its upper triangle in CSR is the lower triangle in CSC, which is
        # what cvxopt stores, so the triplets come out in column order without a sort.
        U = sp.triu(K, format="csr")
        U.sort_indices()
        cols = np.repeat(np.arange(n, dtype=np.int64), np.diff(U.indptr))
        A = spmatrix(matrix(np.ascontiguousarray(U.data)),
                     matrix(U.indices.astype(np.int64)), matrix(cols), (n, n))
        del U, cols  # before the factor is allocated: the peak memory is the factor's
        options = cholmod.options
        saved = dict(options)
        options.clear()
        options.update({"supernodal": 2, "postorder": True, "print": 0,
                        "nmethods": 0 if order is None else 1})
        try:
            if order is None:
                F = cholmod.symbolic(A, uplo="L")
            else:
                F = cholmod.symbolic(A, p=matrix(np.asarray(order, dtype=np.int64)), uplo="L")
            cholmod.numeric(A, F)
        except ArithmeticError as exc:
            raise _NotPositiveDefinite(str(exc)) from None
        finally:
            options.clear()
            options.update(saved)
        self._F = F  # A is not kept: the solves need only the factor

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self._C is not None:
            return self._C.solve(b)
        B = self._matrix(np.ascontiguousarray(b, dtype=np.float64).reshape(len(b), -1))
        self._cholmod.solve(self._F, B)
        return np.asarray(B).reshape(b.shape)

    def free(self) -> None:
        if self._C is not None:
            self._C.free()
        self._F = self._C = None


class _SuperLUFactor(_Factor):
    backend = "superlu"

    def __init__(self, K: sp.csr_matrix) -> None:
        super().__init__()
        try:
            # Symmetric mode: diagonal pivots and a minimum-degree ordering of K + K^T.
            self._lu = splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise FloppyNetworkError(
                f"stiffness matrix is exactly singular (SuperLU: {exc}): the network is floppy "
                "or too close to the isostatic limit for float64") from None

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b)


class _NotPositiveDefinite(Exception):
    pass


def _factorize(K: sp.csr_matrix, backend: str, order: np.ndarray | None = None) -> _Factor:
    """Factorise ``K`` with ``backend``, fd 1 diverted to stderr (:func:`quiet_stdout`)."""
    with quiet_stdout():
        return _factorize_loud(K, backend, order)


def _factorize_loud(K: sp.csr_matrix, backend: str, order: np.ndarray | None) -> _Factor:
    if backend == "auto":
        backend = choose_direct_backend(K.shape[0])
    if backend == "pardiso":
        if not _importable("pypardiso")[0]:
            raise ValueError("direct backend 'pardiso' needs the optional package pypardiso "
                             "(pip install 'isostat[pardiso]', or pip install pypardiso); available: "
                             f"{', '.join(available_direct_backends())}")
        return _PardisoFactor(K, order)
    if backend == "cholmod":
        if not _importable("cvxopt")[0]:
            raise ValueError("direct backend 'cholmod' needs the package cvxopt "
                             "(pip install 'isostat[elastic]', or pip install cvxopt); available: "
                             f"{', '.join(available_direct_backends())}")
        try:
            return _CholmodFactor(K, order)
        except _NotPositiveDefinite:
            f = _SuperLUFactor(K)
            f.notes.append("CHOLMOD: K not numerically positive definite; fell back to SuperLU")
            return f
    if backend == "cholespy":
        if not _importable("cholespy")[0]:
            raise ValueError("direct backend 'cholespy' needs the optional package cholespy "
                             "(pip install 'isostat[elastic]', or pip install cholespy); available: "
                             f"{', '.join(available_direct_backends())}")
        try:
            return _CholespyFactor(K)
        except _NotPositiveDefinite:
            f = _SuperLUFactor(K)
            f.notes.append("CHOLMOD: K not numerically positive definite; fell back to SuperLU")
            return f
    if backend == "superlu":
        return _SuperLUFactor(K)
    raise UnsupportedValueError("backend", backend, DIRECT_BACKENDS)


def estimated_factor_bytes(n_dof: int, dim: int = 2) -> float:
    """Rough memory of a nested-dissection Cholesky factor of a lattice ``K`` (bytes).

    2D: ``nnz(L) ~ 4 n log2 n`` (measured with PARDISO at 2 M DOF: 2.7 n log2 n with METIS,
    3.8 n log2 n with the geometric ordering; CHOLMOD with the vertex-cover order 3.4 at
    1000^2 and ~3.9 at 2000^2), 8 bytes per stored entry: a supernodal factor keeps its row
    indices per supernode, not per entry (2000^2, 8 M DOF: the factor measured ~5.3 GiB,
    this estimate 5.5 GiB; 12 bytes per entry read 8.2 GiB and made ``auto`` choose the
    iterative solver whenever less than 16.4 GiB was available).  3D: nested
    dissection's separators are planes, ``nnz(L) ~ c n^(4/3)``, with ``c = _FILL_3D``
    measured on the body-centred pile (``_FILL_3D``; supernodal storage adds some padding).
    """
    n = max(n_dof, 2)
    if dim == 3:
        return 12.0 * _FILL_3D * n ** (4.0 / 3.0)
    return 8.0 * 4.0 * n * math.log2(n)


def _available_memory() -> float:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:  # pragma: no cover - not Linux
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) / 2
