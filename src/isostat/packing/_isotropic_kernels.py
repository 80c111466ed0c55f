"""Compiled kernels of :mod:`isostat.packing.isotropic`: a doubly periodic box of variable size.

Plain numba (``cache=True``, ``fastmath=False``) over float64 arrays; the validated API lives in
:mod:`isostat.packing.isotropic`.

Conventions
-----------
* ``s`` (n, 2): *reduced* grain centres in ``[0, 1)^2``; the real centre is ``L s`` in a square
  periodic box of side ``L`` (area ``A = L^2``).  Pair vectors are the minimum image
  ``L (Δs - round(Δs))``.
* Contact law, overlap ``δ = r_i + r_j - |x_j - x_i| > 0``: energy ``k δ^α / α``, compressive
  force ``f = k δ^{α-1}`` (``α = 2`` one-sided harmonic, ``α = 5/2`` Hertzian), zero when apart.
* Virial ``W = Σ_b f_b r_b``; the internal pressure is ``P = W / (2 A)`` (2D).
* FIRE with a barostat minimises the enthalpy ``H = U + p A`` over the grain positions and the
  box strain ``ε = ln L`` (the box dof is given the length scale ``L``: coordinate ``y = L ε``,
  generalised force ``F_y = (W - 2 p A) / L``, mass = the mean grain mass).

Where the steps and the time go (issue 24; N = 1000, p = 1e-5, bidisperse, harmonic)
--------------------------------------------------------------------------------------
Measured on the shared 2-core machine, FIRE steps being independent of its load:

* **The direct quench** (the path before 0.2.0): 256,179 steps (seed 1).  Followed in chunks,
  the barostat first blows the box up from φ = 0.86 to φ ≈ 0.79 (about 10,000 steps: the random
  state's pressure is ~1e3 p), then the target pressure re-compresses the unjammed system at a
  rate ``~ p`` through ~350,000 steps at ``max|F| ~ 0.1-1 p d`` until it jams at φ = 0.839;
  the final convergence from ``1e-2`` to ``1e-6 p d`` is ~20,000 steps.  The re-compression,
  not the tail, is the cost.
* **The decompression ladder** (now the default, :mod:`isostat.packing.isotropic`): relax at
  ``1e-2`` (where the random state jams in ~1,200-3,500 steps), then ``1e-3``, ``1e-4`` (each
  ~1,000-5,000 steps, to ``1e-2`` relative), then the target.  Seeds 1-11: 617,454 steps in all
  with the FIRE of Bitzek et al. (min 27,796, max 92,319 per packing), 90 % of them in the final
  stage.  There the contact set keeps changing (17-75 of ~1,900 contacts per 2,000 steps at
  ``max|F| ~ 1e-2 p d``: contacts of overlap ``~ 1e-7`` opening and closing while the
  marginal network rearranges) until, in the last ~1,000-15,000 steps, it settles and FIRE
  converges geometrically.
* **FIRE 2.0** (Guénolé et al. 2020): its inertia correction (half a step back when the power
  turns negative) takes the same eleven seeds in 392,160 steps (1.6 times fewer, min 16,901,
  max 53,764): kept.  FIRE 2.0's ``N_delay = 20`` and ``α_0 = 0.25`` on top of it lost
  (565,857 steps on the same seeds): the Bitzek values of ``N_delay`` and ``α`` stay.
* **Newton polish** (:func:`enthalpy_system`, ``polish=True``): exact and quadratically
  convergent once the contact set is fixed (a 1 % pressure step: 7 iterations, no FIRE
  step), but on the default path its attempts from ``max|F| <= 1e-3 p d`` failed the line
  search (the full step opens and closes contacts: the residual *grew* to ~1-5 p d) on seeds 3
  and 5 and saved 284 of 41,876 steps on seed 1, at a cost of ~0.1-0.2 s per sparse LU: off.
* **Time per step**: one fused pass over the pair list (forces, energy, virial, power,
  ``|F|^2``) plus two passes over the grains; the integrator is a few percent of it.  A
  neighbour-list rebuild (cell lists, skin 0.2 d) costs ~20-25 force evaluations; there are
  ~100 of them while the random state is relaxed at ``1e-2`` (there they cost twice the
  steps) and a handful afterwards, so rebuilds are ~5-7 % of the whole: a better cell list or
  skin cannot win much.
  (Measured under a load of 14-20 on 2 cores, in one process: the ratios, not the absolute
  microseconds, are the finding.)
* **Memory order** (kept): the caller (:func:`isostat.packing.isotropic._relax`) hands the
  grains to :func:`fire_barostat` in cell order (cells of ~1 d, rows of cells in serpentine
  order), re-sorted before every chunk of ``FIRE_CHUNK_STEPS`` steps.  The force pass over a
  jammed packing's pair list (2.7 pairs per grain) went from 45.8 to 35.2 ns per grain at
  N = 16384 and is unchanged at N = 4096 (32.2 against 34.4: 4096 grains fit in L2 either way);
  load ~3.7 on 2 cores, one process, ``_forces_power`` called 200 times.
* **Kick fused into the mixing pass** (kept): ``|v + dt F / m|^2`` comes from three sums the
  force pass accumulates anyway (``Σ v^2``, ``Σ v · F / m``, ``Σ F^2 / m^2``), so a step has one
  pass over the grains fewer.  With the memory order: the first 20,000 FIRE steps at
  N = 4096 (the relaxation of the random state, rebuild-heavy) take 0.96 of the time, and at
  N = 1000 (seeds 1-5, whole generations) a step takes 0.81 of the time (load ~5); at
  N = 16384 on a packing jammed at p = 1e-3, 3,000 steps toward 1e-4 (1-2 rebuilds), a whole
  step takes 45.9-46.8 against 50.2-50.5 ns per grain (0.92; load ~0.5).  The wall time at
  large N is the step count, not the step.
* **Per stage, per chunk** (``benchmarks/bench_isotropic_stages.py``, the library's own run with
  its kernel call wrapped; p = 1e-5, seeds 1, 2, 3): N = 1024 93,104 / 33,517 / 32,753 steps,
  N = 4096 75,430 / 62,894 / 105,912; 84-95 % of them in the final stage.  There the contact
  count changes between nearly every pair of 2,000-step chunks (N = 4096: 31 of 31, 25 of 26,
  47 of 48) and max|F| wanders at 1e-3 - 2e-1 p d (the marginal network rearranging after the
  last tenfold decompression) before it converges; the tail after max|F| falls below
  ``NEWTON_START_TOL`` for good, the most a polish from there could save, is 4.5-21.9 % of
  the steps (contacts still flicker in it).  The mean step count grows by 1.53 from N = 1024
  to 4096 (FIRE's ``~ N^{1/2}``: 2.0); N = 16384 seed 1 took 476,735 (6.3 times N = 4096 seed
  1).  At ~45 ns per grain per step (the 349 s quiet run), 120 s at N = 16384 allows ~164,000
  steps: the rearrangement phase, not the step or the tail, would have to shrink ~3 times, and
  two perfect threads would still need <= ~330,000 steps.  At every chunk end of the final
  stage but one (N = 1024 seed 1: 36 of 37) FIRE runs at ``dt = dt_max``: the stage is
  time-step bound.  ``dt_max`` = 0.8 instead of 0.6 ``sqrt(m_min / k)`` (the semi-implicit
  Euler's stability limit ``2 / ω_max`` is ~0.6-0.7 for 4-6 harmonic contacts) took N = 1024
  seeds 1-3 in 23,292 / 21,681 / 44,134 steps (159,374 -> 89,107 together) and N = 4096 seed 3
  in 69,700 (105,912), but N = 4096 seeds 1 and 2 had not converged after 106 s of CPU, 8-9
  times their 0.6 runs (11.4-13.0 s), when stopped, and 1.0 at N = 1024 seed 1 not after 39 s
  (10 times): past ``2 / ω_max`` for some grains the energy safeguard keeps cutting ``dt``.
  A larger ``dt_max`` is not a safe default; an adaptive per-grain (mass-scaled) step might be.
  N = 16384 seed 1 (partial, ``--live``): 7,451 / 5,899 / 6,089 steps at 1e-2 / 1e-3 / 1e-4,
  then 144,000 final-stage steps still at max|F| ~ 1e-3 p d.
* **Step counts are chaotic**: both changes alter only the order of floating-point sums, yet
  the FIRE trajectory through the marginal final stage diverges and its length with it (N = 1000
  seeds 1-5: 41,518 / 44,721 / 78,471 / 23,559 / 44,344 steps against 42,160 / 45,434 / 26,635 /
  47,735 / 31,497 before; N = 4096 seed 1: 75,430 against 126,609).  A step-count difference
  between two codes on a few seeds is therefore no evidence of a better method.  The ladder's
  settings were tried on the same footing (N = 1000, seeds 1-5, total steps; 193,461 with the
  defaults): ``LADDER_FACTOR`` 3 207,746, 100 357,278; ``LADDER_TOL`` 1e-1 559,079, 1e-3
  204,739, 1e-4 173,408 (0.90: inside the chaos above, not established);
  ``LADDER_START_PRESSURE`` 1e-3 331,265.  The defaults stay.
* **Other minimisers and masses for the final stage** (fourth attempt at N = 16384 <= 120 s;
  ``benchmarks/bench_isotropic_minimisers.py``: the library's own path up to the start of the
  final stage, then each method from that same state to the same tolerances; the unit is a
  force evaluation, one pass over the pairs; totals over seeds, the chaos above being what it
  is).  The compiled L-BFGS that followed: the section after this list.

  - *Equal masses* (every grain at ``dt_max = 0.6 sqrt(m / k)``, not just the smallest; the box
    mass, the mean grain mass, with them): N = 1024 seeds 1-6, 347,145 final-stage steps against
    the library's 309,628 (1.12; per seed 58,173 / 116,782 / 28,185 / 84,027 / 35,735 / 24,243
    against 88,165 / 28,162 / 28,095 / 102,535 / 33,665 / 29,006).
  - *Masses from the contact stiffness* (quasi-static DEM's mass scaling): ``m_i = max(n_i, 1)
    / 4`` with ``n_i`` the neighbours of grain ``i`` within a gap ``g`` (recounted every chunk),
    ``dt_max = 0.6``, so every grain has the same Gershgorin bound ``ω_i^2 <= 2 n_i k / m_i = 8
    k`` (``2 / ω_max >= 0.71``): ``g = 0.2`` (the skin: an upper bound on the contacts until
    the next rebuild) 324,787 steps on seeds 1-6 (1.05), 6-21 energy-safeguard rejections a
    packing; ``g = 0.02`` 299,894 on seeds 1-5 against 280,622 (1.07).  The stage is bound by
    ``dt`` in the sense that FIRE runs at ``dt_max`` (above), but putting each grain at its own
    limit does not shorten the rearrangement (our reading: the slow motion is collective,
    which L-BFGS's curvature pairs do reach, below).
  - *L-BFGS* on the enthalpy over the grains and ``y = L0 ln(L / L0)`` (the box strain with the
    length scale of the grains), with a line search on the directional derivative (secant
    brackets; Hager-Zhang's approximate Wolfe test where ``H`` is at its rounding floor, since
    near convergence ``ΔH ~ N |F|^2 / k`` is far below ``ulp(H)``), 1.02-1.04 evaluations per
    iteration: memory 20, N = 1024 seeds 1-6, 123,277 evaluations against 309,628 FIRE steps
    (0.40; 24,101 / 21,236 / 11,772 / 36,675 / 14,199 / 15,294); N = 4096 seeds 1-5, 176,825
    against 506,190 (0.35; 39,936 / 23,173 / 36,538 / 30,862 / 46,316 against 63,246 / 53,781
    / 96,900 / 164,756 / 127,507): from N = 1024 to 4096 the mean count grows by 1.72 against
    FIRE's 1.96.  Memory 3: 85,959 / 101,908 / 33,134 / 83,836 on N = 1024 seeds 1-4 (worse
    than FIRE); memory 8: 176,362 on seeds 1-6 (0.57).  The same tolerances are reached on every
    seed, in the minimum FIRE finds or a neighbour of it (φ within 5e-5, enthalpy within 6e-5
    relative, up to 12 of ~1,950 contacts different).  But an iteration also pays the
    two-loop's ``2 m + 1`` passes over ``2 N + 1`` numbers (fused, strict-order partial sums):
    ``--unit-costs`` at load 3.6 gives, per grain, m = 20: 67 ns at N = 4096 and 76 at 1024
    against a FIRE step's 41-56 and 41-43 and a force evaluation's 37-44 and 34-36 (m = 8: 26
    and 40; under load 12 m = 20 was 282 and 452 against 226 and 155), so the compiled time
    would be ~0.7-0.9 of FIRE's at N = 4096 and ~1.0-1.5 at N = 1024 (``box_forces``, the
    evaluation timed, is a little slower than the FIRE kernel's fused pass).  **But the ratio
    falls with N**: N = 16384 seed 1 (``--sizes 16384 --seeds 1 --methods lbfgs``) converged in
    56,331 evaluations (55,580 iterations) against FIRE's 457,296 final-stage steps (476,735
    less the 19,439 before the stage): 0.12, one seed only.  With the unit costs at N = 16384,
    load 0.7 (FIRE step 49.4 ns per grain, evaluation 42.3, two-loop m = 20 78.5, m = 8 25.2)
    that stage would take ~111 s compiled against FIRE's ~370 s (0.30), so the whole command
    ~130 s plus its analysis: near the 120 s target, not yet at it, and modelled, not
    measured.  The next step: a compiled L-BFGS barostat kernel for the final stage, checked on
    >= 5 seeds at N = 4096 and 16384 (the NumPy one here reached the tolerances on all 12 seeds
    it ran).
  - *Preconditioned L-BFGS* (``--methods lbfgs-pre --memory 8``: initial inverse Hessian
    ``(K_0 + c p I)^{-1}``, ``K_0`` the contact-stiffness matrix ``Σ k n n^T`` of the current
    contacts, SuperLU): N = 1024, ``c = 1``, refactored every iteration: 1,122 and 1,969
    iterations (seeds 1, 2) against 88,165 and
    28,162 FIRE steps, but 5,002 and 8,809 evaluations (4.5 per iteration: grains with a soft
    block take the largest steps, capped at 0.05 d) and one factorisation each: 11-22 ms of CPU
    at N = 1024, 71-133 ms at 4096, 623 ms at 16384 (COLAMD, load 8-12; minimum degree on
    ``A^T + A``: 27 s),
    so ~1,000 of them at N = 16384 are ~600 s.  Refactored every 10 iterations: 5,944
    iterations (the contacts change too often); ``c = 10``: 6,801; a 2 x 2 block-Jacobi
    ``K_0`` (a prototype, not in the script): steps capped to ~1e-4, more than 9,000
    iterations.  Not a route at this size
    without a far cheaper solve.
  - Not tried here: a box mass scaled with ``N`` or with the bulk stiffness, and threads (a
    deterministic prange gather at N = 16384): the helpers' load was 8-14 on the 2 cores, where
    no threading figure is honest.
* **The compiled L-BFGS final stage** (:func:`lbfgs_barostat`, ``minimiser="lbfgs"``; **not
  the default**: it did not win on the totals at N = 4096, below.  The default FIRE path is
  unchanged bit for bit, checked against the code before at N = 256 seeds 1, 2: identical
  positions).  The whole iteration is one numba call per
  ``LBFGS_CHUNK_EVALUATIONS`` evaluations (a Python loop only between chunks, for progress;
  each chunk starts with a pair-list rebuild and one evaluation, ~0.5 % at 5,000): the
  fused two-loop (:func:`two_loop`, ``2 m + 1`` passes), the slope and ``max|d|`` in one pass,
  each line-search trial point built in the pass that measures its drift from the pair list's
  reference, the evaluation (:func:`enthalpy_gradient`: :func:`_forces_power`'s pair pass on
  ``z`` directly, the gradient and the slope ``g · d`` in its grain pass), and one pass that
  writes the new pair into a free ring row, tests its curvature and moves the state.  No
  restart on a contact change: the enthalpy is C¹ for harmonic and Hertz contacts, and over
  the runs below the memory was never reset (no non-descent direction, no failed line
  search: ``n_resets = 0`` in every run of the memory scan below).  Then FIRE's own 0-step
  call judges the state (the same check as a FIRE-only run; FIRE would take over if L-BFGS
  stopped short: at N = 4096 the runs' FIRE steps equal the ladder's pre-stage steps, so it
  never did there).  The packing a seed gives changes (the final stage lands in the same
  minimum or a neighbour: N = 1024 seeds 1-5, φ within 1.1e-4, z within 0.011, E/N within
  1.6 %; seeds 3 and 5 the same φ, z and E/N to 7 digits).  Every generation below converged to
  the tolerances (judged again by :func:`isostat.packing.isotropic.isotropic_forces`).
  Memory (final stage only, from the same states, ``bench_isotropic_minimisers``'s
  ``final_stage_start``; load 8-12, so seconds are ratios within a run): N = 1024 seeds 1-6
  evaluations m = 8 123,719, m = 12 155,745, m = 20 127,767 (seeds 2-6, m = 16 94,908
  against m = 8 101,246), and the seconds follow the cost of an iteration (the two-loop per
  grain m = 8 34, m = 12 51, m = 20 94 ns at N = 4096 against an evaluation's 47, load 7.8):
  m = 8 26.9 s, m = 12 39.9, m = 16 33.3, m = 20 40.4 on seeds 2-6.  N = 4096 seeds 1, 2:
  m = 8 38,524 / 30,349, m = 12 33,806 / 25,174, m = 20 39,328 / 47,343.  Memory 8 is
  ``LBFGS_MEMORY``.  The whole generation (``generate_isotropic_packing``, p = 1e-5, CPU
  seconds by ``process_time``, load 8-9, both minimisers in one process, the ladder's FIRE stages
  shared): N = 1024 seeds 1-5, L-BFGS 156,319 force evaluations and 9.4 s against FIRE's
  305,106 and 10.4 s (0.51 in evaluations, 0.90 in CPU: an L-BFGS evaluation with its
  iteration costs ~1.8 FIRE steps at this size, 59 against 33 ns per grain); per seed
  1.56 / 3.38 / 1.06 / 2.23 / 1.21 s against 3.12 / 1.19 / 1.13 / 3.58 / 1.37 s (seed 2: L-BFGS
  55,780 evaluations against FIRE's 33,517: the chaos of the step counts holds for both).
  N = 4096 (load 8-11, CPU seconds, L-BFGS only; FIRE's counts are those of the unchanged
  FIRE path, ``bench_isotropic_stages.py`` and ``bench_isotropic_minimisers.py`` above, whose
  pre-stage steps equal the L-BFGS runs' to the step): seeds 1-4 L-BFGS 48,588 / 34,150 /
  62,019 / 83,147 evaluations (227,904) against FIRE's 75,430 / 62,894 / 105,912 / 177,718
  (421,954): 0.54; 12.6 / 8.9 / 17.0 / 21.0 CPU s (59.5 s), i.e. 62-67 ns per grain and
  evaluation (FIRE steps of the ladder included) against a FIRE step's 33 (N = 1024, this
  load) to 41-56 (N = 4096, above): the CPU ratio is 0.75-1.0 by that, not the count's 0.54.
  Paired (the same process settings, load 6.3-6.8): FIRE seeds 1, 2, 75,430 / 62,894 steps
  (the counts above, again) in 11.93 / 9.90 CPU s (38.4-38.6 ns per grain and step) against
  L-BFGS's 12.55 / 8.94 s: together 21.49 against 21.83 (0.98) with 0.60 of the evaluations.  Seed 5 went the other way: L-BFGS 228,070 evaluations
  (212,976 iterations, 61.5 CPU s) against FIRE's 139,698, so seeds 1-5 total 455,974 against
  561,652 (0.81) and 121.0 CPU s, against FIRE's ~89 s at its paired 38.6 ns per step: **L-BFGS
  loses on the totals at N = 4096**, and FIRE stays the default.  N = 16384 seed 1
  (``isostat packing --protocol isotropic --grains 16384 --pressure 1e-5 --seed 1 --json
  --minimiser lbfgs``, load 8.4, nice 5): converged, 123,541 evaluations (122,327 steps, of
  them 19,439 FIRE steps before the stage) against FIRE's 476,735 (0.26), 167.5 CPU s for the
  whole command (the wall, 2,771 s, was the machine's share, not the code's) against the
  quiet FIRE run's 349 s: a win at this size, but not the 120 s target; memory 8 took ~1.85
  times the evaluations the NumPy memory-20 run took from the same state (56,331), so memory
  may want to grow with N.  Seed 2 (the same command, load ~8): converged, 210,433
  evaluations (208,346 steps), 283.7 CPU s; FIRE was not run on it (no paired figure).
* **The compact form** (fifth attempt; :func:`lbfgs_compact_barostat`, what
  ``minimiser="lbfgs"`` runs now; :func:`lbfgs_barostat` stays as its two-loop reference).
  Where the seconds of the command went first (``benchmarks/bench_isotropic_split.py
  --grains 16384 --seed 1 --minimiser lbfgs``, the two-loop kernel, load 7, CPU seconds):
  the ladder's FIRE stages 21.5 s (10.1 %; 19,439 steps, 67.6 ns per grain and step), the
  final L-BFGS stage 183.5 s (85.8 %; 104,102 evaluations, 107.6 ns per grain and
  evaluation), the rest (start-up, contacts, rigidity, moduli, JSON) 8.8 s (4.1 %): 213.8 s
  in all (167.5 s at load 8.4 before: at this size the CPU seconds themselves move with the
  load, the L3 cache being shared).  The final stage is the target, and in it the iteration.
  The compact representation of Byrd, Nocedal & Schnabel (1994) gives the direction from
  ``S^T g`` and ``Y^T g`` and small Gram matrices; those dots are taken with the *new*
  gradient in the pass that stores the new pair and makes the move (:func:`history_dots`),
  and the Gram matrices' new column follows from them (``s_i · y = s_i · g_{k+1} - s_i ·
  g_k``), so an iteration makes two blocked passes over the history (that one and
  :func:`compact_direction`'s) against the two-loop's ``2 m + 1``, and no pass over the
  trial direction's dots.  Two things about numba made the difference: a strict-order sum
  does not vectorise (``history_dots`` alone is compiled with ``fastmath={"reassoc"}``: 0.21-
  0.28 against 0.63-0.84 ns per element and row), and neither does a loop over
  ``range(k0, k1)`` with ``k0 != 0`` (numba's negative-index wraparound stays in it: an axpy
  of two rows took 1.51 against 0.43 ns per element), so the blocked passes work on views
  from 0.  Unit costs (load ~7, ns per grain; direction + dots against the two-loop):
  N = 4096, m = 8: 9.3 + 12.6 against 31.8 (float32 history), m = 20: 21.0 + 16.8 against
  96.0; N = 16384, m = 8: 10.4 + 9.4 against 29.8, m = 20: 24.3 + 21.2 against 119.2
  (float64 history 58.5 + 58.5 there: the float32 history halves the bytes streamed, which
  counts once the history leaves L2; but see below).  A whole iteration with its evaluation
  (``benchmarks/bench_isotropic_lbfgs.py --sizes 4096 --seeds 1 --memories 8,20 --cost
  3000``, load 5.9, ns per grain and evaluation): m = 8 two-loop 81.9, compact float64 66.7,
  float32 64.2; m = 20 128.6 / 96.5 / 102.8.  What is left is the evaluation (~40) and the
  trial point's pass.  The iterates are those of the two-loop up to rounding (12 of 12
  evaluations to ~1e-14 with a float64 history, 1e-11 with float32, N = 64), so the step
  counts are chaotic in the same way.  Memory, final stage only from the same states
  (``bench_isotropic_lbfgs.py --converge --kernels compact32``, load 6-9): N = 1024 seeds 1-3
  m = 8 26,121 / 14,053 / 14,714 evaluations (54,888, 2.7 CPU s), m = 20 25,322 / 45,756 /
  11,846 (82,924, 5.4 s); N = 4096 seeds 1, 2 m = 8 60,203 / 32,466 (92,669, 24.9 s), m = 16
  39,998 / 24,039 (64,037, 21.8 s), m = 20 29,855 / 28,458 (58,313, 19.4 s); N = 16384 seed
  1 m = 20 175,597 (290.1 s, load 6.7) against the two-loop m = 8's 104,102 from the same
  state (and the NumPy m = 20's 56,331).  No memory wins at every size on these seeds, and a
  memory growing with N is not established (at 16384 one seed went the other way), so
  ``LBFGS_MEMORY`` stays 8.  **The float32 history lost on the counts** (so the library's is
  float64): the whole command at N = 16384 (``bench_isotropic_split.py --grains 16384 --seed S
  --minimiser lbfgs``, float32, CPU seconds) converged on seed 1 in 212.2 s (load 5.2; the
  two-loop run above: 213.8 s at load 7), the final stage 155,961 evaluations at 73.6 ns per
  grain (the two-loop: 104,102 at 107.6), and on seed 2 in 500.3 s (load 2.9), 414,418
  evaluations at 70.8 ns (the two-loop: ~194,000 in its 283.7 s); at N = 4096 m = 8, final
  stage from the same states (``bench_isotropic_lbfgs.py --sizes 4096 --seeds 1,2 --memories 8
  --kernels compact64,twoloop --converge``, load 2.8): float64 34,722 / 30,970 evaluations in
  8.4 / 6.8 CPU s (59.1 / 53.9 ns per grain), the two-loop 36,404 / 25,037 in 9.9 / 6.9 s
  (66.1 / 67.5 ns), float32 (above, load 6-7) 60,203 / 32,466.  Our reading: the
  softest directions of a marginal packing have ``s · y`` far below ``|s| |y|``, where float32's
  ``6e-8`` relative rounding of the stored pair is no longer small against the curvature
  the pair carries.  The float64 compact kernel costs 0.80-0.89 of the two-loop per evaluation,
  and its counts are the two-loop's within the chaos on these seeds (65,692 against
  61,441).  Evaluations per iteration are 1.01-1.02 in every run here, so accepting the unit
  step without the Wolfe test could save at most ~2 %.
  **With the float64 history at N = 16384** (the library's path; ``bench_isotropic_split.py
  --grains 16384 --seed S --minimiser lbfgs``, the CLI's ``main`` in one process, CPU
  seconds): seed 1 (load 2.0) converged in 112.2 CPU s and 112.8 s wall, the ladder 19.0 s
  (19,439 FIRE steps), the final stage 92.0 s (75,430 evaluations, 74.4 ns per grain; the
  two-loop 104,102 from the same state), the rest 1.2 s: under the 120 s target on this seed.
  Seed 2 (load 1.6): converged in 448.2 CPU s (452.1 s wall), the final stage 328,774
  evaluations (80.0 ns per grain; the two-loop ~194,000, float32 414,418) in 430.9 s: the
  target is missed on seed 2 by 3.7 times, and the final stage's count, not the iteration,
  is what decides at this size (75,430 against 328,774 on two seeds of one protocol).
  Whole commands at N = 1000 and 4096 (``benchmarks/bench_isotropic.py --sizes 1000,4096
  --seeds 1,2,3 --repeats 1 --minimisers lbfgs,fire --peer none``, load 2.5-2.9): N = 1000
  10.52 against FIRE's 13.51 CPU s (0.78; every seed a win), N = 4096 35.95 against 55.44
  (0.65; every seed a win), every run converged.  FIRE at N = 16384 seed 2
  (``bench_isotropic_split.py --grains 16384 --seed 2 --minimiser fire``, load ~1.0) had not
  converged after 884 CPU s when stopped (L-BFGS: 448.2 s); seed 1's FIRE run took 349 s quiet
  (L-BFGS: 112.2 s).  FIRE stays the default here: the quiet walls at N = 1000 and 4096 were
  not measured (at load 2.5 L-BFGS took 3.3 / 3.0 / 4.3 s at N = 1000, FIRE 4.0 / 3.9 / 5.7 s).
  Not tried: a diagonal preconditioner from the contact stiffness
  (in these variables every grain's and the box strain's curvature is ~2 k already, so it
  would be nearly ``γ I``).
* **L-BFGS is the default since 0.2.0** (``minimiser="fire"`` is the FIRE path above, bit for
  bit), and **why N = 16384 seed 2 took 328,774 evaluations** (sixth attempt;
  ``benchmarks/bench_isotropic_trace.py``: the library's final stage from the ladder's state
  in the library's own 5,000-evaluation calls, so its very trajectory, 328,774 again; load
  5-10 on 2 cores, so counts, not seconds).  Where they go: all in the final stage (430.9 of
  448.2 CPU s, above), and in it not in the end game: max|F| stays at 0.03-0.85 p d for
  ~315,000 evaluations while the contact network rearranges (max|F| 0.003-0.85 p d), and falls
  below 1e-3 p d for good only in the last ~4,000-9,000.  Contacts (30,531-31,231) appearing /
  vanishing per call of 5,000 evaluations (~4,950 iterations): 223-796 / 189-922 up to 170,000
  evaluations (a burst at 60,000: 922 vanish, max|F| 0.85 p d; 102-269 changes per 1,000
  iterations), then 53-518 / 56-589 (22-188 per 1,000 iterations), near-converged calls (max|F|
  5e-3 p d at 175,000, 3e-3 at 210,000) followed by new bursts (518 / 407 at 225,000).  Not the cause: the box (|P/p - 1| <= 7e-5 from
  the first call on; the box strain's curvature in the L-BFGS variable ``y = L0 ln(L / L0)`` is
  2.11 k affine and 1.45 k with the grains relaxed, against a grain coordinate's 2.01 k, alike
  at N = 1024, 4096 and 16384: its scaling is right); the line search (no failed search and no
  non-descent direction in 66 calls, ``n_resets = 0``; 1.010 evaluations per iteration; the
  trial cap ``LBFGS_MAX_STEP`` never binds: N = 4096 seeds 1, 2 take the same 34,722 / 30,970
  evaluations at 0.05, 0.2 and 1.0 d); the pair list (1-3 rebuilds per call); rattlers (814-880
  grains without a contact, 0-220 with one or two).  Memory resets on purpose lose: every
  1,000 evaluations 30,923 / 32,005 (N = 4096 seeds 1, 2; inside the chaos), every 200 158,682
  on seed 1 (4.6 times).  **Saddles of the current contact set**: at N = 1024 seed 1 (calls of
  1,000), 9 of the 12 call ends with max|F| <= 3e-2 p d before the last basin had a negative
  lowest eigenvalue of the enthalpy's Hessian over the non-rattler grains and the box
  (-2.9e-6 to -1.1e-5 k, modes on 4-25 % of the dofs; shift-invert Lanczos, checked against
  dense ``eigvalsh`` at N = 128); once it was positive (1.5e-5 k) the stage converged within
  3,000 of its 36,979 evaluations.  The stage creeps past marginal states; it is not slow to
  converge inside a basin, so a Newton polish could save only the last few per cent.  A kick
  along the unstable mode lowers H only for displacements <= 1e-5 d (larger ones open and
  close contacts) and by <= 2e-12 (5 kicks: 31,745 evaluations against 36,979, inside the
  chaos): not the lever.  Levenberg-Marquardt Newton on the full Hessian (CHOLMOD through
  cvxopt, 45 ms a factorisation at N = 16384) from the N = 1024 seed 2 start: after 400
  iterations (6 CPU s) still max|F| ~1 p d, its steps mostly cut (to 5e-4-0.5 of the Newton
  step) by contact changes: lost.
  **What shortens the creep: the last decompression in smaller steps**
  (``isostat.packing.isotropic.LADDER_FINAL_SUBSTAGES``).  Final stage from the ladder's
  1e-4 state, N = 4096 seeds 1-5, evaluations: in one step 34,722 / 30,970 / 39,726 / 101,236 /
  101,530 (308,184); through 10^-4.5 by L-BFGS 45,480 / 19,408 / 25,749 / 34,876 / 22,342
  (147,855); through 10^-4.33 and 10^-4.67 28,534 / 23,840 / 37,318 / 26,740 / 28,098
  (144,530, 0.47; the intermediate stages to ``LADDER_TOL`` by L-BFGS, counted).  Three seeds
  are inside the chaos (0.77-0.94); the two heavy ones fall 3.6-3.8 times, and no run of the
  three-step ladder exceeds 37,318.  Our reading: a tenfold decompression of a marginal packing
  opens many weak contacts at once, and the network re-forms through a long chain of marginal
  states; a 10^{1/3} step opens fewer at a time, at a pressure where the network is stiffer.
  Five steps (N = 16384 seed 2, from the same state): 134,881 evaluations against three steps'
  113,264, so ``LADDER_FINAL_SUBSTAGES`` is 3.  The whole command with it
  (``bench_isotropic_split.py --grains 16384 --seed S --minimiser lbfgs``, CPU seconds, load
  4.4-4.9, the machine shared): seed 1 72,293 evaluations (19,439 FIRE on the decades, 52,854
  L-BFGS), 106.4 CPU s (before: 112.2 quiet); seed 2 141,293 (16,572 FIRE, 124,721 L-BFGS),
  227.4 CPU s (before: 448.2 quiet).  At the quiet 74-80 ns per grain and evaluation that is
  ~85 and ~180 s: the 120 s target is likely met on seed 1 and still missed on seed 2 (not
  measured quiet).  Seed 3 (load 2.75, nearly a core): 172,670 evaluations (17,598 FIRE,
  155,072 L-BFGS at 81.8 ns per grain), 232.2 CPU s and 233.7 s wall: missed by 1.9 times.  What is left on seed 2 is the same creep, shorter; a minimiser that
  follows the negative curvature of the active contact set at the scale of the contact
  changes (a trust region on the exact Hessian of the current contacts), or more seeds to
  learn whether the heavy tail is gone, are the next things to try.
* **Stage by stage, and other schedules of the last decade** (seventh attempt; N = 16384 still
  missed on seeds 2 and 3; ``benchmarks/bench_isotropic_ladder.py``: the library's own path
  up to its first L-BFGS stage, cached, then the library's ``_relax`` from that state with
  each schedule; the default schedule reproduces the library's evaluations exactly: N = 1024
  seed 1 4,939 FIRE + 13,768 L-BFGS = the library's 18,707, N = 16384 seed 2 124,721 L-BFGS
  as in the sixth attempt; machine shared, load 7-11, nice 19, so counts, not seconds).
  Evaluations of the L-BFGS stages (10^-4.33, 10^-4.67, then p = 1e-5), default schedule:
  N = 16384 seed 1 9,031 + 2,443 + 41,380 (92.3 CPU s at load 3.5; 19,439 FIRE steps before),
  seed 2 51,052 + 6,256 + 67,413 (195.5 CPU s under load, 85.9 + 8.5 + 101.0),
  seed 3 19,758 + 14,968 + 120,346 (261.5 CPU s, 31.6 + 27.5 + 202.4; 17,598 FIRE steps
  before); the three totals are the sixth attempt's (52,854, 124,721 and 155,072), the final
  stage 78 %, 54 % and 78 % of them; N = 4096 seeds 1-3 4,666 + 5,288 + 9,691, 2,742 + 3,420 + 13,555, 7,297 +
  1,458 + 14,171.  The intermediate stages are not converged more tightly than they need: a
  stage that ends sooner hands its work to the final stage, which then costs more than both
  did (N = 4096, from the same states, totals of the three stages):

  - *looser intermediate stages* (force 1e-1 p d, pressure 3e-2): seed 1 38,032 (155 + 405 +
    37,472) against 19,645; force 1 p d, pressure 3e-2 ("stop within 3 % of the pressure"):
    46,390 (6 + 22 + 46,362); five ratios at 1e-1 / 3e-2: 28,331;
  - *tighter ones*: 1e-3 33,462 (18,806 + 2,050 + 12,606), 1e-4 55,245; five ratios at 1e-3
    81,778;
  - *FIRE for the intermediate stages* (to ``LADDER_TOL``, as the decades): seed 1 43,832
    (1,074 + 1,363 FIRE steps + 41,395), seed 2 38,598 (1,019 + 521 + 37,058) against 19,717,
    seed 3 97,241 (645 + 592 + 96,004) against 22,926: FIRE reaches 1e-2 p d 3-12 times
    sooner and leaves a state from which the final stage is 3-7 times longer;
  - *the final stage as a compression* (the intermediate stages down to ``p / 1.25`` or
    ``p / 1.1``, then ``p``: a compression closes contacts instead of opening them): seed 1
    22,081 / 37,594 (final stage 12,231 / 29,485), seed 2 27,068 / 22,386 (19,347 / 16,171)
    against 19,645 / 19,717: the creep is there under compression too.

  Our reading: the count is the work of taking the marginal network through its
  rearrangements, and it is not saved by stopping a stage early (it is only moved to a lower
  pressure, where the network is softer and the same rearrangement costs more); the default
  ``LADDER_SUBSTAGE_TOL = (LADDER_TOL, LADDER_TOL)`` was the best of these on every seed
  tried.  A preconditioned L-BFGS (``bench_isotropic_minimisers.py --methods lbfgs-pre
  --memory 8``, ``(K_0 + p I)^{-1}`` refactored every iteration) from the 1e-4 state at
  N = 4096 seed 1 was at max|F| 65 p d and ``|P/p - 1| = 2.6`` after 400 iterations (1,491
  evaluations, 39 CPU s at load ~8), when stopped; CHOLMOD (``isostat.elastic._cholmod``) on
  the contact-stiffness matrix of the N = 16384 seed 2 state (31,622 contacts, ``lnz`` 1.2e6)
  takes 27-29 ms to analyse and 39-40 ms to factorise numerically, 5-6 ms to solve (load
  7.9), so a preconditioner refreshed every iteration fits 120 s only below ~2,000
  iterations.  Not tried (time): a trust-region Newton-CG on the current contacts' exact
  Hessian following negative curvature.  L-BFGS for the 1e-3 -> 1e-4 decade too, in the
  same 10^{1/3} ratios (``--from 1e-3 --variants 6:1e-2:1e-2``; the reading above would have
  the decade's loose FIRE end pay for the first L-BFGS stage's 51,052 evaluations at
  N = 16384 seed 2): N = 4096 seed 1 103,061 evaluations (1,791 + 2,245 + 2,439 + 2,028 +
  4,492 + 90,066) against the default's 4,223 FIRE steps + 19,645, one seed (stopped for time).
* **Trust-region Newton on the exact Hessian** (eighth attempt, newton9, 2026-12-21; built,
  tested and measured, **not kept**: the code is on branch ``h-newton9``).  Moré-Sorensen
  steps: CHOLMOD's numeric factorisation of ``H + σ I`` (the exact enthalpy Hessian over the
  grains and the box, on a pattern fixed per pair list so that one symbolic analysis serves
  every iterate), ``σ`` quadrupled while the factorisation fails (negative curvature then
  followed to the radius), accepted on the true enthalpy, whose change was summed pair by
  pair from the pair vectors' differences (resolving 1e-19 changes of ``H ~ 0.1``).  Checked
  against central differences of the gradient and of the enthalpy, and the Cauchy decrease.
  What the steps show (final stage from the default path's own state; nice 19, load 5-13):

  - *From the start of the final stage* (max|F| ~ 2 p d, N = 4096 seed 1): after 210
    iterations max|F| was still 0.2-0.5 p d (L-BFGS does the whole stage in 9,691
    evaluations).  ``σ`` settles at 1e-4-5e-4 k, ten to a hundred times the saddles'
    negative eigenvalues (-3e-6 to -1e-5 k): the radius binds, not the curvature, and the
    radius is set by contact changes (a step of 2-norm above ~2e-4 d over all dofs opens or
    closes contacts, and the Hessian jumps by ``k`` there).  An iteration costs 2-3
    factorisations, ~100 L-BFGS evaluations' time, and does the work of a few.
  - *As an end game* (L-BFGS to 1e-3 p d in both residuals, then at most 20 iterations,
    up to three attempts, a failed one forgotten): final-stage evaluations against the
    default, N = 4096 seeds 1-3 8,487 / 13,636 / 13,066 against 9,691 / 13,555 / 14,171;
    N = 16384 seeds 1-3 41,472 / 63,726 / 140,012 against 41,380 / 67,413 / 120,346.  At
    N = 16384 no attempt succeeded on any seed: even within 1e-5 p d a Newton step opened or
    closed contacts; the differences are the chaos of the counts (a fresh pair list at each
    call boundary), not savings.  Keeping a failed attempt's state instead: 0.77-0.84 at
    N = 4096, but N = 16384 seed 2 took 96,364 (1.43x).  The same packings (seed 2: φ
    0.843530 against 0.843531, z 4.0140 both).
  - What it could save is the tail after the first state already in its final basin, a few
    per cent of a final stage whose count is the creep; the 120 s target needs ~0.6.  A
    second-order route that pays here would have to cross contact changes inside one step
    (an active-set or complementarity step with cheap factor updates): not tried.
* **The L-BFGS stages on two threads** (ninth attempt, iso11, 2026-12-21; built, tested and
  measured, **not kept**: branch ``h-iso11``).  From 8192 grains every pass of the compact
  L-BFGS in fixed chunks under ``prange``, the chunks' partial sums added in a fixed order
  (the same bits on one or two threads), resumable call by call, the thread count chosen per
  call of 64 evaluations from the last measured rate.  At N = 16384 an evaluation took 0.58
  of the serial wall time with the second core free (47.4 / 37.7 against 74.8 / 71.6 ns per
  grain), and 10-15x the serial time beside a nice-0 job (numba's OpenMP barriers waiting
  for a core).  The chunked sums round differently, so the seeds take other paths: seeds
  1-5 78,951 / 242,385 / 183,485 / 49,345 / 88,771 evaluations against 72,293 / 141,293 /
  172,670 / 73,085 / 84,111 (1.18x in all); quiet CLI seeds 1-3 60.1 / 158.2 / 113.3 s.
  Seed 2 stays over 120 s, the gain needs a free core at ~1.5x the CPU, and the kernel
  repeated this module's line search and passes: not kept.
* **The pair pass in three passes, the same bits** (tenth attempt, iso13, 2026-12-21;
  **kept**: :func:`forces_power_paired`, :func:`enthalpy_gradient_paired`, what
  :func:`fire_barostat` and both L-BFGS kernels evaluate; the serial :func:`_forces_power` and
  :func:`enthalpy_gradient` stay as the reference, ``paired=False``).  Not the step count but
  the cost of a step: the technique of :mod:`isostat.packing._kernels` (grav12, grav12b)
  ported.  At every rebuild a per-pair work array (:func:`pair_work_box`: ``r_i + r_j``, the
  same sum the serial loop forms, and scratch rows); per evaluation (1) the raw differences
  ``pos[j] - pos[i]`` gathered into contiguous rows, one 16-byte load per grain
  (:func:`isostat.packing._rows.row_separation`, zero shift; ``pos`` the reduced positions,
  or ``z``'s grain rows as an ``(n, 2)`` view), (2) a branch-free pass over the rows, the
  serial kernel's operations in its order (``box * (u - floor(u + 0.5))`` with ``u = r *
  inv``, ``inv = 1`` for FIRE: ``r * 1`` is ``r``; test, ``sqrt``, force, ``f / dist``, the
  energy and virial terms), +0 for a pair apart: ``vroundpd`` / ``vsqrtpd`` / ``vdivpd`` on
  ymm, 4 pairs a step (``inspect_asm``); the Hertz power stays behind the contact test (no
  vector ``pow`` in numba's LLVM: that pass is scalar), (3) the scatter in list order
  (``row_sub`` / ``row_add``) with the energy and virial sums.  Why the same bits: a force
  row starts at +0 and an IEEE sum from there is never -0 (only -0 + -0 and -0 - +0 are), so
  the +0 of a pair apart changes no row; the serial kernel adds the +0 energy and virial
  terms of a pair apart itself.  A contact at zero distance gives nan in the vector pass and
  then the serial kernel's ZeroDivisionError.  Per evaluation, the grains in the library's
  cell order (``benchmarks/bench_isotropic_pairpass.py``, a packing relaxed at p = 1e-3,
  seed 1, 2.67-2.68 listed pairs and 2.01 contacts per grain; CPU ns per grain, median of
  5-7 alternating rounds, load 1.2-1.5): N = 4096 FIRE's 44.2 -> 17.8 (0.40), L-BFGS's
  43.1 -> 17.6 (0.41); N = 16384 48.2 -> 18.9 (0.39), 50.3 -> 17.7 (0.35); of them gathers
  3.8-3.9, vector pass 5.3-5.7, scatter 6.5-7.3, the grain pass the rest.  Whole kernels from
  that state toward 1e-4 (``benchmarks/bench_isotropic_evaluation.py --evals 3000 --steps
  2000``, this tree and main af1e684 in turn, twice, the same final states by digest; load
  1.6-2.7): an L-BFGS evaluation with its iteration N = 4096 33.1-35.6 against 60.2-61.7 ns
  per grain (0.55-0.58), N = 16384 35.4-35.6 against 61.2-69.8 (0.51-0.58); a FIRE step
  18.7-20.3 against 42.1-44.0 and 17.5-17.6 against 42.7-45.5 (0.39-0.41).  What is left of
  an L-BFGS iteration at N = 16384 (load 2.8): the evaluation 13.7, :func:`history_dots`
  8.3, :func:`compact_direction` 8.0, the trial point's pass 1.5 ns per grain; the two
  history passes stream 16 rows of ``2 N + 1`` float64 (4.2 MB, out of L2) each, about as
  fast as the memory gives them, and no reordering of them keeps the bits (the dots'
  reassociation is the compiler's; fusing the two needs all the dots before the first
  element of ``d``): left.  No re-sort added: the L-BFGS stages get the grains in cell order
  (:func:`isostat.packing.isotropic._relax` sorts before each) and the FIRE chunks re-sort
  as before.  End to end the same bits: ``generate_isotropic_packing`` N = 1024 seeds 1, 2,
  N = 1024 seed 1 with ``minimiser="fire"``, N = 4096 seed 1 the same steps, evaluations,
  box, enthalpy and positions (SHA-256) as main; the CLI at N = 1000, 4096 and 16384 seeds
  1-3 the same steps, evaluations, φ and contacts.  The whole command
  (``isostat packing --protocol isotropic --grains N --pressure 1e-5 --seed S --json``, this
  tree and main in turn, whole process, nice 19, the machine shared, load 1.6-3.7): N = 16384
  seed 1 43.4 against 67.9 CPU s (0.64; wall 110.5 against 90.3, this tree's run beside a
  test run), seed 2 76.6 against 143.9 CPU s, 86.7 against 190.1 s wall (0.53 CPU), seed 3
  96.6 against 178.9 CPU s, 109.9 against 213.4 s wall (0.54 CPU); N = 4096 seed 1 5.78
  against 9.06 s wall (median of 3, 0.61), N = 1000 seed 1 2.94 against 2.76 (the start-up
  and the analysis are most of it; 1.07, noise).  This tree alone, seeds 1-3 one after the
  other, against main's quiet 73.3 / 139.6 / 166.9 s: 43.0 / 92.3 / 107.4 s wall (36.2 /
  78.0 / 89.8 s user; load 2.7-3.1), then 45.9 / 103.0 / 133.1 (39.4 / 85.1 / 109.2; load
  2.0-3.4, a multi-threaded job beside seed 3) and seed 3 once more 135.1 (112.1; load
  1.7-2.7): at this size the CPU seconds grow with the load.  **The 120 s target at
  N = 16384: met on seeds 1 and 2 in every run, on seed 3 once in three (loaded) runs; not
  measured quiet.**  N = 4096 <= 20 s stays met (5.8-7.4 s); N = 1000 <= 4 s where the
  machine is not loaded (2.9 s; 4.3-4.4 s beside other jobs, main likewise ~2.8 s).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from isostat.packing._kernels import ENERGY_ROUNDING_ULPS, append_pair, scatter_pair_terms
from isostat.packing._rows import row_separation


@njit(cache=True, fastmath=False, inline="always")
def _within_reach(s, i, j, box, radii, skin):
    """Are grains ``i`` and ``j`` (scaled positions ``s``, minimum image in the square
    periodic box of side ``box``) closer than ``r_i + r_j + skin``?"""
    dx = s[j, 0] - s[i, 0]
    dy = s[j, 1] - s[i, 1]
    dx = box * (dx - np.round(dx))
    dy = box * (dy - np.round(dy))
    cut = radii[i] + radii[j] + skin
    return dx * dx + dy * dy < cut * cut


@njit(cache=True, fastmath=False)
def build_pairs_box(s, box, radii, skin):
    """All pairs ``i < j`` with ``|x_j - x_i| < r_i + r_j + skin`` (minimum image), cell lists.

    Returns ``(pi, pj, count)``; only the first ``count`` entries are valid.  With fewer than
    three cells per side every pair is tested (a small box).
    """
    n = s.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    reach = 2.0 * rmax + skin
    nc = int(box // reach)
    pi = np.empty(8 * n + 16, dtype=np.int64)
    pj = np.empty(8 * n + 16, dtype=np.int64)
    count = 0
    if nc < 3:
        for i in range(n):
            for j in range(i + 1, n):
                if _within_reach(s, i, j, box, radii, skin):
                    pi, pj = append_pair(pi, pj, count, i, j)
                    count += 1
        return pi, pj, count
    head = -np.ones(nc * nc, dtype=np.int64)
    nxt = -np.ones(n, dtype=np.int64)
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for i in range(n):
        a = s[i, 0] - np.floor(s[i, 0])
        b = s[i, 1] - np.floor(s[i, 1])
        c = min(int(a * nc), nc - 1)
        r = min(int(b * nc), nc - 1)
        cx[i] = c
        cy[i] = r
        nxt[i] = head[r * nc + c]
        head[r * nc + c] = i
    for i in range(n):
        for oy in range(-1, 2):
            r = (cy[i] + oy) % nc
            for ox in range(-1, 2):
                c = (cx[i] + ox) % nc
                j = head[r * nc + c]
                while j >= 0:
                    if j > i:
                        if _within_reach(s, i, j, box, radii, skin):
                            pi, pj = append_pair(pi, pj, count, i, j)
                            count += 1
                    j = nxt[j]
    return pi, pj, count


@njit(cache=True, fastmath=False)
def box_forces(s, box, radii, k, alpha, pi, pj, npairs, out):
    """Forces ``-∂U/∂x`` at fixed box into ``out`` (n, 2).

    Returns ``(energy, energy_abs, virial, max_force)``: ``U``, the sum of its (positive)
    terms, ``W = Σ f_b r_b`` and ``max_i |F_i|``.
    """
    n = s.shape[0]
    for i in range(n):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    energy = 0.0
    virial = 0.0
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = s[j, 0] - s[i, 0]
        dy = s[j, 1] - s[i, 1]
        dx = box * (dx - np.round(dx))
        dy = box * (dy - np.round(dy))
        sigma = radii[i] + radii[j]
        d2 = dx * dx + dy * dy
        if d2 < sigma * sigma:
            dist = np.sqrt(d2)
            overlap = sigma - dist
            if alpha == 2.0:
                f = k * overlap
            else:
                f = k * overlap ** (alpha - 1.0)
            out[i, 0] -= f * dx / dist
            out[i, 1] -= f * dy / dist
            out[j, 0] += f * dx / dist
            out[j, 1] += f * dy / dist
            energy += f * overlap / alpha
            virial += f * dist
    fmax2 = 0.0
    for i in range(n):
        f2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        if f2 > fmax2:
            fmax2 = f2
    return energy, energy, virial, np.sqrt(fmax2)


@njit(cache=True, fastmath=False)
def enthalpy_system(s, box, radii, k, alpha, pressure, pi, pj, npairs):
    """Gradient and Hessian of the enthalpy ``H = U + p L^2`` at ``(s, box)`` (Newton polish).

    Variables: ``u = L0 s`` (length units at the current box ``L0 = box``) for the grains,
    dofs ``2 i, 2 i + 1``, and the box stretch ``λ = L / L0`` (at 1 now), dof ``2 n``; a pair
    vector is ``r = λ Δu``.  With ``κ = U''(δ) = (α - 1) k δ^{α-2}`` and ``f = k δ^{α-1}``:

    * grain–grain block of a contact ``κ n n^T - (f / r)(I - n n^T)``;
    * grain–box ``±(κ r - f) n`` (``+`` on the ``j`` end);
    * box–box ``Σ κ r^2 + 2 p L0^2``; gradient ``∂H/∂u_j = -f n``, ``∂H/∂λ = 2 p L0^2 - W``.

    Returns ``(rows, cols, vals, grad, degree, n_entries)``: COO triplets (the first
    ``n_entries`` valid; duplicates are summed by the sparse constructor), the gradient
    (2 n + 1,) and the number of force-bearing contacts of every grain.
    """
    n = s.shape[0]
    nb = 2 * n
    # 16 grain-grain and 8 grain-box entries per contact, the box-box one
    cap = 24 * npairs + 1
    rows = np.empty(cap, dtype=np.int64)
    cols = np.empty(cap, dtype=np.int64)
    vals = np.empty(cap)
    grad = np.zeros(nb + 1)
    degree = np.zeros(n, dtype=np.int64)
    e = 0
    bb = 2.0 * pressure * box * box
    virial = 0.0
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = s[j, 0] - s[i, 0]
        dy = s[j, 1] - s[i, 1]
        dx = box * (dx - np.round(dx))
        dy = box * (dy - np.round(dy))
        sigma = radii[i] + radii[j]
        d2 = dx * dx + dy * dy
        if d2 >= sigma * sigma:
            continue
        dist = np.sqrt(d2)
        overlap = sigma - dist
        if alpha == 2.0:
            f = k * overlap
            kap = k
        else:
            f = k * overlap ** (alpha - 1.0)
            kap = (alpha - 1.0) * k * overlap ** (alpha - 2.0)
        degree[i] += 1
        degree[j] += 1
        nx = dx / dist
        ny = dy / dist
        g = f / dist
        kxx = kap * nx * nx - g * (1.0 - nx * nx)
        kyy = kap * ny * ny - g * (1.0 - ny * ny)
        kxy = (kap + g) * nx * ny
        grad[2 * j] -= f * nx
        grad[2 * j + 1] -= f * ny
        grad[2 * i] += f * nx
        grad[2 * i + 1] += f * ny
        virial += f * dist
        bb += kap * d2
        c = kap * dist - f
        for a in range(2):
            for b in range(2):
                kv = kxx if (a == 0 and b == 0) else (kyy if (a == 1 and b == 1) else kxy)
                rows[e] = 2 * i + a
                cols[e] = 2 * i + b
                vals[e] = kv
                rows[e + 1] = 2 * j + a
                cols[e + 1] = 2 * j + b
                vals[e + 1] = kv
                rows[e + 2] = 2 * i + a
                cols[e + 2] = 2 * j + b
                vals[e + 2] = -kv
                rows[e + 3] = 2 * j + a
                cols[e + 3] = 2 * i + b
                vals[e + 3] = -kv
                e += 4
        for a in range(2):
            na = nx if a == 0 else ny
            rows[e] = 2 * j + a
            cols[e] = nb
            vals[e] = c * na
            rows[e + 1] = nb
            cols[e + 1] = 2 * j + a
            vals[e + 1] = c * na
            rows[e + 2] = 2 * i + a
            cols[e + 2] = nb
            vals[e + 2] = -c * na
            rows[e + 3] = nb
            cols[e + 3] = 2 * i + a
            vals[e + 3] = -c * na
            e += 4
    rows[e] = nb
    cols[e] = nb
    vals[e] = bb
    e += 1
    grad[nb] = 2.0 * pressure * box * box - virial
    return rows, cols, vals, grad, degree, e


@njit(cache=True, fastmath=False, inline="always")
def _wrap(d):
    """Minimum image of a reduced difference (``d - round(d)``; ties are never within reach)."""
    return d - np.floor(d + 0.5)


@njit(cache=True, fastmath=False, inline="always")
def _add_pair_force(F, i, j, dx, dy, sigma, k, alpha, harmonic):
    """Contact force of the pair ``(i, j)`` at separation ``(dx, dy)`` (``j - i``) added to
    ``F`` (minus on ``i``, plus on ``j``); returns its ``(energy term f * overlap, virial
    term f * dist)``, both 0 when the grains are apart.  ``f = k overlap^(alpha - 1)``
    (``alpha = 2``: harmonic, no power)."""
    d2 = dx * dx + dy * dy
    if d2 >= sigma * sigma:
        return 0.0, 0.0
    dist = np.sqrt(d2)
    overlap = sigma - dist
    if harmonic:
        f = k * overlap
    else:
        f = k * overlap ** (alpha - 1.0)
    g = f / dist
    fx = g * dx
    fy = g * dy
    F[i, 0] -= fx
    F[i, 1] -= fy
    F[j, 0] += fx
    F[j, 1] += fy
    return f * overlap, f * dist


@njit(cache=True, fastmath=False)
def _forces_power(s, box, radii, k, alpha, pi, pj, npairs, out, v, inv_m):
    """:func:`box_forces` fused with what FIRE needs next: returns ``(energy, virial,
    max_force, power, force_norm2, v2, vf, ff)`` with ``power = Σ F · v``,
    ``force_norm2 = Σ |F|^2``, and the sums ``Σ |v|^2``, ``Σ v · F / m``, ``Σ |F|^2 / m^2``
    from which :func:`fire_barostat` gets ``|v + dt F / m|^2`` after the kick without a pass
    of its own (one pass over the pairs, one over the grains)."""
    out[:, :] = 0.0
    energy = 0.0
    virial = 0.0
    harmonic = alpha == 2.0
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = box * _wrap(s[j, 0] - s[i, 0])
        dy = box * _wrap(s[j, 1] - s[i, 1])
        e, w = _add_pair_force(out, i, j, dx, dy, radii[i] + radii[j], k, alpha, harmonic)
        energy += e
        virial += w
    fmax, power, fn2, v2, vf, ff = _fire_grain_sums(out, v, inv_m)
    return energy / alpha, virial, fmax, power, fn2, v2, vf, ff


@njit(cache=True, fastmath=False, inline="always")
def _fire_grain_sums(out, v, inv_m):
    # the grain pass of both FIRE evaluations: max|F|, F · v, |F|^2 and the three sums from
    # which fire_barostat gets |v + dt F / m|^2 without a pass of its own
    fmax2 = 0.0
    power = 0.0
    fn2 = 0.0
    v2 = 0.0
    vf = 0.0
    ff = 0.0
    for i in range(out.shape[0]):
        f2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        fn2 += f2
        pw = out[i, 0] * v[i, 0] + out[i, 1] * v[i, 1]
        power += pw
        im = inv_m[i]
        v2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
        vf += im * pw
        ff += im * im * f2
        if f2 > fmax2:
            fmax2 = f2
    return np.sqrt(fmax2), power, fn2, v2, vf, ff


# ------------------------------------------------ the pair pass in three passes (iso13)

#: Rows of the per-pair work array of :func:`pair_work_box` (shape ``(ISO_PAIR_ROWS, npairs)``):
#: ``r_i + r_j`` (set at the rebuild), then the scratch rows of :func:`_paired_pass` (raw
#: separation, force on ``j``, energy term, virial term; rewritten every evaluation).
IW_SIGMA, IW_DX, IW_DY, IW_FX, IW_FY, IW_E, IW_W = 0, 1, 2, 3, 4, 5, 6
ISO_PAIR_ROWS = 7


@njit(cache=True, fastmath=False)
def pair_work_box(radii, pi, pj, npairs):
    """The per-pair work array of the pair list ``(pi, pj, npairs)`` of
    :func:`build_pairs_box`: ``pw[IW_SIGMA, p] = radii[pi[p]] + radii[pj[p]]`` (the sum the
    serial kernels form, the same bits), the other rows scratch.  Made once per rebuild, so
    an evaluation allocates nothing."""
    pw = np.empty((ISO_PAIR_ROWS, npairs))
    for p in range(npairs):
        pw[IW_SIGMA, p] = radii[pi[p]] + radii[pj[p]]
    return pw


@njit(cache=True, fastmath=False)
def _gather_separations(pos, pi, pj, npairs, dx, dy):
    # the gathers, apart: the raw differences pos[j] - pos[i] (reduced or L-BFGS coordinates)
    # in contiguous rows for the vector pass; one 16-byte load per grain
    # (``_rows.row_separation`` with a zero shift: ``x - (+0)`` is ``x`` for every ``x``),
    # unsigned indices (no negative-index wrap-around code)
    for p in range(npairs):
        i = np.uint64(pi[p])
        j = np.uint64(pj[p])
        dx[p], dy[p] = row_separation(pos, i, j, 0.0)


@njit(cache=True, fastmath=False, inline="always")
def _image(rx, ry, inv, box):
    # the serial kernel's minimum image ``box * _wrap(r * inv)`` of a raw separation and its
    # squared length, the same operations in the same order
    u = rx * inv
    w = ry * inv
    x = box * (u - np.floor(u + 0.5))
    y = box * (w - np.floor(w + 0.5))
    return x, y, x * x + y * y


@njit(cache=True, fastmath=False, error_model="numpy")
def _pair_terms_harmonic(rx, ry, sigma, inv, box, k, npairs, fx, fy, fe, fw):
    # branch-free over contiguous rows (ymm vroundpd / vsqrtpd / vdivpd, 4 pairs a step): the
    # serial kernel's minimum image ``box * _wrap(r * inv)`` (``inv = 1`` for reduced
    # positions: ``r * 1`` is ``r``), its contact test, force, energy and virial terms, the
    # same operations in the same order; a pair not in contact gets +0 in all four.
    # ``error_model="numpy"``: no zero test on the division (``dist > 0`` for a pair apart;
    # a contact at zero distance gives nan, which the caller turns into the serial kernel's
    # ZeroDivisionError)
    for p in range(npairs):
        x, y, d2 = _image(rx[p], ry[p], inv, box)
        s = sigma[p]
        # the serial kernel's test as it is written (``d2 >= sigma^2``: apart), so a nan
        # separation counts as a contact there and here alike
        touching = not d2 >= s * s
        dist = np.sqrt(d2)
        overlap = s - dist
        f = k * overlap
        g = f / dist
        fx[p] = g * x if touching else 0.0
        fy[p] = g * y if touching else 0.0
        fe[p] = f * overlap if touching else 0.0
        fw[p] = f * dist if touching else 0.0


@njit(cache=True, fastmath=False, error_model="numpy")
def _pair_terms_power(rx, ry, sigma, inv, box, k, alpha, npairs, fx, fy, fe, fw):
    # :func:`_pair_terms_harmonic` for ``f = k overlap^(alpha - 1)`` (Hertz): the power only
    # for a pair in contact (a branch, as in the serial kernel: ``pow`` has no vector form
    # in numba's LLVM, so this loop is scalar either way)
    for p in range(npairs):
        x, y, d2 = _image(rx[p], ry[p], inv, box)
        s = sigma[p]
        if not d2 >= s * s:
            dist = np.sqrt(d2)
            overlap = s - dist
            f = k * overlap ** (alpha - 1.0)
            g = f / dist
            fx[p] = g * x
            fy[p] = g * y
            fe[p] = f * overlap
            fw[p] = f * dist
        else:
            fx[p] = 0.0
            fy[p] = 0.0
            fe[p] = 0.0
            fw[p] = 0.0


@njit(cache=True, fastmath=False, inline="always")
def _scatter_terms(pi, pj, npairs, fx, fy, fe, fw, out):
    # the serial kernel's additions in its order, plus +0 for each pair not in contact
    # (:func:`isostat.packing._kernels.scatter_pair_terms`).  Every force row starts at +0
    # and no IEEE sum from there is -0 (a sum is -0 only from -0 + -0 or -0 - +0; an exact
    # cancellation gives +0): the same bits as the serial kernel, which skips the pair.  The
    # energy and virial terms the serial kernel adds for every listed pair, +0 included, as
    # here.  Returns the sums ``(Σ f overlap, Σ f dist)`` in list order
    return scatter_pair_terms(pi, pj, npairs, fx, fy, fe, fw, out, 0.0, 0.0)


@njit(cache=True, fastmath=False)
def _paired_pass(pos, inv, box, k, alpha, pi, pj, npairs, pw, out):
    """The pair pass of :func:`_forces_power` / :func:`enthalpy_gradient` in three passes over
    the list (gathers, branch-free terms, ordered scatter) into ``out`` (n, 2, zeroed here):
    ``pos`` (n, 2) holds reduced positions (``inv = 1``) or the L-BFGS coordinates
    (``inv = 1 / L0``), the minimum image is ``box * _wrap(Δpos * inv)``.  Returns
    ``(Σ f overlap, Σ f dist)``, the same bits as the serial loop."""
    out[:, :] = 0.0
    _gather_separations(pos, pi, pj, npairs, pw[IW_DX], pw[IW_DY])
    if alpha == 2.0:
        _pair_terms_harmonic(pw[IW_DX], pw[IW_DY], pw[IW_SIGMA], inv, box, k, npairs,
                             pw[IW_FX], pw[IW_FY], pw[IW_E], pw[IW_W])
    else:
        _pair_terms_power(pw[IW_DX], pw[IW_DY], pw[IW_SIGMA], inv, box, k, alpha, npairs,
                          pw[IW_FX], pw[IW_FY], pw[IW_E], pw[IW_W])
    return _scatter_terms(pi, pj, npairs, pw[IW_FX], pw[IW_FY], pw[IW_E], pw[IW_W], out)


@njit(cache=True, fastmath=False)
def _raise_if_coincident(pw, npairs):
    # the serial kernels' error for two grains in contact at one point (``f / dist`` raises
    # under numba's default error model); the paired pass gives a nan force with a finite
    # energy term there (``inf * 0``), while a nan or infinite position makes both nan and
    # passes, as in the serial kernels
    for p in range(npairs):
        if pw[IW_FX, p] != pw[IW_FX, p] and pw[IW_E, p] == pw[IW_E, p]:
            raise ZeroDivisionError("float division by zero")


@njit(cache=True, fastmath=False)
def forces_power_paired(s, box, radii, k, alpha, pi, pj, npairs, pw, out, v, inv_m):
    """:func:`_forces_power` with its pair pass in three passes (:func:`_paired_pass`, the
    list's work array ``pw`` of :func:`pair_work_box`): the same results, bit for bit."""
    energy, virial = _paired_pass(s, 1.0, box, k, alpha, pi, pj, npairs, pw, out)
    fmax, power, fn2, v2, vf, ff = _fire_grain_sums(out, v, inv_m)
    if fn2 != fn2:
        _raise_if_coincident(pw, npairs)
    return energy / alpha, virial, fmax, power, fn2, v2, vf, ff


@njit(cache=True, fastmath=False)
def enthalpy_gradient_paired(z, L0, radii, k, alpha, pressure, pi, pj, npairs, pw, F, g, d):
    """:func:`enthalpy_gradient` with its pair pass in three passes (:func:`_paired_pass` on
    ``z``'s grain rows, the list's work array ``pw`` of :func:`pair_work_box`): the same
    results, bit for bit.  Returns ``(H, g · d, max_i |F_i|, virial)``."""
    n = radii.shape[0]
    inv = 1.0 / L0
    L = L0 * np.exp(z[2 * n] * inv)
    energy, virial = _paired_pass(z[:2 * n].reshape(n, 2), inv, L, k, alpha, pi, pj, npairs,
                                  pw, F)
    H, slope, fmax, bad = _gradient_grain_pass(F, g, d, L, inv, pressure, energy, virial,
                                               alpha)
    if bad:
        _raise_if_coincident(pw, npairs)
    return H, slope, fmax, virial


@njit(cache=True, fastmath=False, inline="always")
def _fire_forces(paired, s, box, radii, k, alpha, pi, pj, npairs, pw, out, v, inv_m):
    # the evaluation of :func:`fire_barostat`: the three passes, or (``paired=False``, the
    # tests' reference) the serial kernel
    if paired:
        return forces_power_paired(s, box, radii, k, alpha, pi, pj, npairs, pw, out, v, inv_m)
    return _forces_power(s, box, radii, k, alpha, pi, pj, npairs, out, v, inv_m)


@njit(cache=True, fastmath=False)
def fire_barostat(s, box, radii, mass, k, alpha, pressure, force_tol, pressure_tol, max_steps,
                   dt_max, dt_min, skin, fixed_box, v, state, n_delay, f_inc, f_dec, alpha0,
                   f_alpha, inertia_correction, paired=True):
    """FIRE 2.0 (Guénolé et al. 2020) on the enthalpy ``H = U + p L^2``, resumable.

    Semi-implicit Euler (masses ``mass``; the box coordinate ``y = L ln L`` has the mean mass),
    the FIRE velocity mixing over all ``2 n + 1`` dofs after the kick, and the energy safeguard
    of :func:`isostat.packing._kernels.fire_minimise` (a step that raises ``H`` beyond its
    rounding floor is undone); with ``fixed_box`` the box is held (plain FIRE on ``U``).
    Converged: ``max_i |F_i| <= force_tol`` and ``|P - p| <= pressure_tol`` (absolute).
    FIRE 2.0's rules:
    ``dt`` grows and ``α`` decays only after ``n_delay`` steps of positive power; on negative
    power ``dt`` is cut, ``α`` reset, the velocities zeroed and, with
    ``inertia_correction``, the positions taken back half a step (``x -= dt v / 2``).  One
    evaluation per step: :func:`forces_power_paired` (the pair pass in three passes over the
    list's work array, remade at each rebuild), or with ``paired=False`` the serial
    :func:`_forces_power`, the same bits (the tests' reference).

    ``s`` (in place), ``v`` (n, 2) and ``state = [w, dt, α, n_pos]`` carry the dynamics from
    one call to the next, so a long relaxation can be run in chunks (progress between them).
    Returns ``(box, steps, max_force, internal_pressure, enthalpy, n_rebuilds, n_uphill,
    converged)``.
    """
    n = s.shape[0]
    mbar = 0.0
    rmax = 0.0
    for i in range(n):
        mbar += mass[i]
        rmax = max(rmax, radii[i])
    mbar /= n
    inv_m = np.empty(n)
    for i in range(n):
        inv_m[i] = 1.0 / mass[i]
    F = np.empty((n, 2))
    s_old = np.empty((n, 2))
    s_ref = s.copy()
    box_ref = box
    pi, pj, npairs = build_pairs_box(s, box, radii, skin)
    pw = pair_work_box(radii, pi, pj, npairs)
    n_rebuilds = 1
    w = state[0]
    dt = state[1]
    mix = state[2]
    n_pos = int(state[3])
    p_target = 0.0 if fixed_box else pressure
    energy, virial, fmax, power, fn2, v2, vf, ff = _fire_forces(
        paired, s, box, radii, k, alpha, pi, pj, npairs, pw, F, v, inv_m)
    area = box * box
    H = energy + p_target * area
    Fy = 0.0 if fixed_box else (virial - 2.0 * p_target * area) / box
    n_uphill = 0
    steps = 0
    eps_floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    pint = virial / (2.0 * area)
    converged = fmax <= force_tol and (fixed_box or abs(pint - pressure) <= pressure_tol)
    while not converged and steps < max_steps:
        power += Fy * w
        zeroed = False
        if power > 0.0:
            n_pos += 1
            if n_pos > n_delay:
                dt = min(dt * f_inc, dt_max)
                mix *= f_alpha
        elif power < 0.0:
            n_pos = 0
            dt = max(dt * f_dec, dt_min)
            mix = alpha0
            if inertia_correction:
                # FIRE 2.0: the step that overshot is taken half back
                h = 0.5 * dt / box
                for i in range(n):
                    s[i, 0] -= h * v[i, 0]
                    s[i, 1] -= h * v[i, 1]
                if not fixed_box:
                    box = box * np.exp(-0.5 * dt * w / box)
            v[:, :] = 0.0
            w = 0.0
            zeroed = True
        # the kick v += dt F / m is fused into the mixing pass below; its |v|^2 comes from
        # the sums of the force pass (rounding aside, the same number)
        if zeroed:
            vn2 = dt * dt * ff
        else:
            vn2 = max(0.0, v2 + 2.0 * dt * vf + dt * dt * ff)
        fn2 += Fy * Fy
        if not fixed_box:
            w += dt * Fy / mbar
            vn2 += w * w
        scale = mix * np.sqrt(vn2 / fn2) if fn2 > 0.0 else 0.0
        keep = 1.0 - mix if fn2 > 0.0 else 1.0
        box_old = box
        drift2 = 0.0
        h = dt / box
        for i in range(n):
            a = dt * inv_m[i]
            vx = keep * (v[i, 0] + a * F[i, 0]) + scale * F[i, 0]
            vy = keep * (v[i, 1] + a * F[i, 1]) + scale * F[i, 1]
            v[i, 0] = vx
            v[i, 1] = vy
            s_old[i, 0] = s[i, 0]
            s_old[i, 1] = s[i, 1]
            sx = s[i, 0] + h * vx
            sy = s[i, 1] + h * vy
            s[i, 0] = sx
            s[i, 1] = sy
            ddx = sx - s_ref[i, 0]
            ddy = sy - s_ref[i, 1]
            drift2 = max(drift2, ddx * ddx + ddy * ddy)
        if not fixed_box:
            w = keep * w + scale * Fy
            box = box * np.exp(dt * w / box)
        # the pair list holds pairs within skin at (s_ref, box_ref); it still covers the
        # contacts while twice the drift plus the shrinkage of the box stays below the skin
        shrink = 2.0 * rmax * max(0.0, box_ref / box - 1.0)
        if 2.0 * np.sqrt(drift2) * box + shrink > skin * min(1.0, box / box_ref):
            pi, pj, npairs = build_pairs_box(s, box, radii, skin)
            pw = pair_work_box(radii, pi, pj, npairs)
            n_rebuilds += 1
            s_ref[:, :] = s
            box_ref = box
        H_old = H
        energy, virial, fmax, power, fn2, v2, vf, ff = _fire_forces(
            paired, s, box, radii, k, alpha, pi, pj, npairs, pw, F, v, inv_m)
        area = box * box
        H = energy + p_target * area
        if H > H_old + eps_floor * H:
            n_uphill += 1
            s[:, :] = s_old
            box = box_old
            v[:, :] = 0.0
            w = 0.0
            energy, virial, fmax, power, fn2, v2, vf, ff = _fire_forces(
                paired, s, box, radii, k, alpha, pi, pj, npairs, pw, F, v, inv_m)
            area = box * box
            H = energy + p_target * area
            dt = max(dt * f_dec, dt_min)
            mix = alpha0
            n_pos = 0
        Fy = 0.0 if fixed_box else (virial - 2.0 * p_target * area) / box
        pint = virial / (2.0 * area)
        steps += 1
        converged = fmax <= force_tol and (fixed_box or abs(pint - pressure) <= pressure_tol)
    state[0] = w
    state[1] = dt
    state[2] = mix
    state[3] = n_pos
    for i in range(n):
        s[i, 0] -= np.floor(s[i, 0])
        s[i, 1] -= np.floor(s[i, 1])
    return box, steps, fmax, pint, H, n_rebuilds, n_uphill, converged


# ----------------------------------------------------------------------------- L-BFGS

@njit(cache=True, fastmath=False)
def two_loop(g, S, Y, rho, head, cnt, gamma, q, al):
    """The L-BFGS two-loop ``q = -H g`` over the ``cnt`` newest pairs of the ring ``S, Y``
    (rows ``head - cnt .. head - 1`` modulo the ring size, newest last), initial inverse
    Hessian ``gamma I``.  Each pass over the vectors fuses one update with the next dot
    product, in four strict-order partial sums: ``2 cnt + 1`` passes, not ``4 cnt``."""
    m = S.shape[0]
    nv = g.shape[0]
    if cnt == 0:
        for k in range(nv):
            q[k] = -gamma * g[k]
        return
    nv4 = nv - nv % 4
    i = (head - 1) % m
    a0 = a1 = a2 = a3 = 0.0
    for k in range(0, nv4, 4):
        q[k] = -g[k]
        q[k + 1] = -g[k + 1]
        q[k + 2] = -g[k + 2]
        q[k + 3] = -g[k + 3]
        a0 += S[i, k] * q[k]
        a1 += S[i, k + 1] * q[k + 1]
        a2 += S[i, k + 2] * q[k + 2]
        a3 += S[i, k + 3] * q[k + 3]
    for k in range(nv4, nv):
        q[k] = -g[k]
        a0 += S[i, k] * q[k]
    for c in range(cnt):
        i = (head - 1 - c) % m
        a = rho[i] * ((a0 + a1) + (a2 + a3))
        al[i] = a
        a0 = a1 = a2 = a3 = 0.0
        last = c + 1 == cnt
        # the next dot: the next older S, or (after the oldest) the oldest Y with q scaled
        j = (head - cnt) % m if last else (head - 2 - c) % m
        w = gamma if last else 1.0
        V = Y if last else S
        for k in range(0, nv4, 4):
            q[k] = w * (q[k] - a * Y[i, k])
            q[k + 1] = w * (q[k + 1] - a * Y[i, k + 1])
            q[k + 2] = w * (q[k + 2] - a * Y[i, k + 2])
            q[k + 3] = w * (q[k + 3] - a * Y[i, k + 3])
            a0 += V[j, k] * q[k]
            a1 += V[j, k + 1] * q[k + 1]
            a2 += V[j, k + 2] * q[k + 2]
            a3 += V[j, k + 3] * q[k + 3]
        for k in range(nv4, nv):
            q[k] = w * (q[k] - a * Y[i, k])
            a0 += V[j, k] * q[k]
    for c in range(cnt - 1, -1, -1):
        i = (head - 1 - c) % m
        b = al[i] - rho[i] * ((a0 + a1) + (a2 + a3))
        a0 = a1 = a2 = a3 = 0.0
        if c == 0:
            for k in range(nv):
                q[k] += b * S[i, k]
            break
        j = (head - c) % m
        for k in range(0, nv4, 4):
            q[k] += b * S[i, k]
            q[k + 1] += b * S[i, k + 1]
            q[k + 2] += b * S[i, k + 2]
            q[k + 3] += b * S[i, k + 3]
            a0 += Y[j, k] * q[k]
            a1 += Y[j, k + 1] * q[k + 1]
            a2 += Y[j, k + 2] * q[k + 2]
            a3 += Y[j, k + 3] * q[k + 3]
        for k in range(nv4, nv):
            q[k] += b * S[i, k]
            a0 += Y[j, k] * q[k]


@njit(cache=True, fastmath=False)
def enthalpy_gradient(z, L0, radii, k, alpha, pressure, pi, pj, npairs, F, g, d):
    """``H = U + p L^2`` and its gradient ``g`` (into ``g``, (2 n + 1,)) in the L-BFGS
    variables ``z = (L0 s, L0 ln(L / L0))`` (grain ``i`` at ``z[2 i], z[2 i + 1]``, the box
    strain last); forces ``-∂U/∂x`` into ``F`` (n, 2).  The pair pass is that of
    :func:`_forces_power`; the grain pass also gives ``g · d`` (the line search's slope).

    Returns ``(H, g · d, max_i |F_i|, virial)``.
    """
    n = radii.shape[0]
    inv = 1.0 / L0
    L = L0 * np.exp(z[2 * n] * inv)
    F[:, :] = 0.0
    energy = 0.0
    virial = 0.0
    harmonic = alpha == 2.0
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = L * _wrap((z[2 * j] - z[2 * i]) * inv)
        dy = L * _wrap((z[2 * j + 1] - z[2 * i + 1]) * inv)
        e, w = _add_pair_force(F, i, j, dx, dy, radii[i] + radii[j], k, alpha, harmonic)
        energy += e
        virial += w
    H, slope, fmax, _ = _gradient_grain_pass(F, g, d, L, inv, pressure, energy, virial, alpha)
    return H, slope, fmax, virial


@njit(cache=True, fastmath=False, inline="always")
def _gradient_grain_pass(F, g, d, L, inv, pressure, energy, virial, alpha):
    # the grain pass of both enthalpy evaluations: the gradient in the L-BFGS variables into
    # ``g``, the slope ``g · d``, max|F| and whether a force is nan; returns
    # ``(H, g · d, max|F|, nan seen)``
    n = F.shape[0]
    c = -L * inv
    fmax2 = 0.0
    slope = 0.0
    bad = False
    for i in range(n):
        fx = F[i, 0]
        fy = F[i, 1]
        gx = c * fx
        gy = c * fy
        g[2 * i] = gx
        g[2 * i + 1] = gy
        slope += gx * d[2 * i] + gy * d[2 * i + 1]
        f2 = fx * fx + fy * fy
        bad |= f2 != f2
        if f2 > fmax2:
            fmax2 = f2
    gb = (2.0 * pressure * L * L - virial) * inv
    g[2 * n] = gb
    slope += gb * d[2 * n]
    return energy / alpha + pressure * L * L, slope, np.sqrt(fmax2), bad


@njit(cache=True, fastmath=False, inline="always")
def _lbfgs_gradient(paired, z, L0, radii, k, alpha, pressure, pi, pj, npairs, pw, F, g, d):
    # the evaluation of the L-BFGS kernels: the three passes, or (``paired=False``, the
    # tests' reference) the serial kernel
    if paired:
        return enthalpy_gradient_paired(z, L0, radii, k, alpha, pressure, pi, pj, npairs, pw,
                                        F, g, d)
    return enthalpy_gradient(z, L0, radii, k, alpha, pressure, pi, pj, npairs, F, g, d)


@njit(cache=True, fastmath=False)
def _rebuild_from(z, L0, radii, skin, s):
    """The pair list at ``z`` (reduced positions into ``s``), and the box side there."""
    n = radii.shape[0]
    inv = 1.0 / L0
    for i in range(n):
        s[i, 0] = z[2 * i] * inv
        s[i, 1] = z[2 * i + 1] * inv
    L = L0 * np.exp(z[2 * n] * inv)
    pi, pj, npairs = build_pairs_box(s, L, radii, skin)
    return pi, pj, npairs, L


@njit(cache=True, fastmath=False)
def _line_search(z, d, zt, z_ref, gt, s, F, dphi0, big, H, L0, inv, rmax, radii, k, alpha,
                 pressure, force_tol, pressure_tol, skin, max_step, c1, c2, floor, pi, pj,
                 npairs, pw, L_ref, paired):
    """The line search of both L-BFGS kernels along ``d`` from ``z`` (enthalpy ``H``, slope
    ``dphi0 < 0``, ``big = max|d|``), as :func:`lbfgs_barostat` describes it: trial points in
    ``zt`` with their gradient in ``gt``, the pair list rebuilt (``z_ref`` updated in place)
    by the drift rule.  Returns ``(accepted, converged, step evaluated last, its enthalpy,
    max force, internal pressure, evaluations, rebuilds, pi, pj, npairs, pw, L_ref)``; ``pw``
    is the list's work array (:func:`pair_work_box`), remade with it.
    """
    n = radii.shape[0]
    n_evals = 0
    n_rebuilt = 0
    Ht = H
    fmax = 0.0
    pint = 0.0

    a = min(1.0, max_step / big)
    lo = 0.0
    dlo = dphi0
    hi = -1.0
    dhi = 0.0
    accepted = False
    ct = False
    a_trial = a
    for _ in range(20):
        # the trial point, and how far it is from the pair list's reference
        drift2 = 0.0
        for i in range(n):
            x0 = z[2 * i] + a * d[2 * i]
            x1 = z[2 * i + 1] + a * d[2 * i + 1]
            zt[2 * i] = x0
            zt[2 * i + 1] = x1
            e0 = (x0 - z_ref[2 * i]) * inv
            e1 = (x1 - z_ref[2 * i + 1]) * inv
            drift2 = max(drift2, e0 * e0 + e1 * e1)
        zt[2 * n] = z[2 * n] + a * d[2 * n]
        Lt = L0 * np.exp(zt[2 * n] * inv)
        shrink = 2.0 * rmax * max(0.0, L_ref / Lt - 1.0)
        if 2.0 * np.sqrt(drift2) * Lt + shrink > skin * min(1.0, Lt / L_ref):
            pi, pj, npairs, L_ref = _rebuild_from(zt, L0, radii, skin, s)
            pw = pair_work_box(radii, pi, pj, npairs)
            z_ref[:] = zt
            n_rebuilt += 1
        Ht, dphi, fmax, virial = _lbfgs_gradient(paired, zt, L0, radii, k, alpha, pressure,
                                                 pi, pj, npairs, pw, F, gt, d)
        n_evals += 1
        a_trial = a
        pint = virial / (2.0 * Lt * Lt)
        ct = fmax <= force_tol and abs(pint - pressure) <= pressure_tol
        armijo = Ht <= H + c1 * a * dphi0
        rounding = (abs(Ht - H) <= floor * abs(H)
                    and c2 * dphi0 <= dphi <= (2 * 0.1 - 1.0) * dphi0)
        if ct or (armijo and c2 * dphi0 <= dphi <= -c2 * dphi0) or rounding:
            accepted = True
            break
        if armijo and dphi < c2 * dphi0:
            # too short: extend (up to the cap) until bracketed
            lo = a
            dlo = dphi
            if hi < 0.0:
                a_new = min(4.0 * a, max_step / big)
                if a_new <= a:
                    accepted = True
                    break
                a = a_new
                continue
        else:
            hi = a
            dhi = dphi
        if dhi > dlo:
            t = lo - dlo * (hi - lo) / (dhi - dlo)
        else:
            t = 0.5 * (lo + hi)
        a = min(max(t, lo + 0.1 * (hi - lo)), hi - 0.1 * (hi - lo))
    return (accepted, ct, a_trial, Ht, fmax, pint, n_evals, n_rebuilt, pi, pj, npairs, pw,
            L_ref)



@njit(cache=True, fastmath=False)
def lbfgs_barostat(z, L0, radii, k, alpha, pressure, force_tol, pressure_tol, max_evals,
                   skin, max_step, c1, c2, memory, S, Y, rho, state, paired=True):
    """L-BFGS on the enthalpy ``H = U + p L^2`` over the grains and the box strain, resumable.

    Variables ``z = (L0 s, L0 ln(L / L0))`` (2 n + 1,), updated in place: the grains and the
    box strain in one length scale, the box side ``L0`` fixed for the whole relaxation.  The
    search direction is the two-loop (:func:`two_loop`) over the ``memory`` newest pairs of the
    ring ``S, Y, rho`` (``S.shape[0] >= memory + 1`` rows: a new pair is written into the free
    row while its curvature is tested, in the same pass); the line search is that of
    ``benchmarks/bench_isotropic_minimisers.py`` (its NumPy reference): first step
    ``min(1, max_step / max|d|)``, accepted on the strong Wolfe conditions ``(c1, c2)``, or where ``H`` is at its rounding floor on Hager-Zhang's
    approximate Wolfe test (near convergence ``ΔH ~ N |F|^2 / k`` is far below ``ulp(H)``),
    or when the state is converged; too short a step is extended fourfold up to the cap,
    otherwise the bracket is cut by a safeguarded secant of the slopes, 20 trials at most.
    The memory is forgotten when the direction is not a descent direction or the line search
    fails (a failed search that would go uphill is not taken).  The enthalpy is C¹ for
    harmonic and Hertz contacts, so a step across a contact change needs no special rule.
    The pair list (skin ``skin``) is rebuilt by :func:`fire_barostat`'s drift rule.  The
    evaluation is :func:`enthalpy_gradient_paired`, or with ``paired=False`` the serial
    :func:`enthalpy_gradient`, the same bits (the tests' reference).

    ``state = [head, cnt, gamma]`` (ring position, pairs held, initial inverse-Hessian
    scale) carries the memory from one call to the next with ``S, Y, rho``.
    Converged: ``max_i |F_i| <= force_tol`` and ``|P - p| <= pressure_tol``.  Returns
    ``(evaluations, iterations, max_force, internal_pressure, enthalpy, n_rebuilds,
    n_resets, converged)``.
    """
    n = radii.shape[0]
    nv = 2 * n + 1
    m = S.shape[0]
    if m < memory + 1:
        raise ValueError("the ring needs memory + 1 rows")
    head = int(state[0])
    cnt = int(state[1])
    gamma = state[2]
    inv = 1.0 / L0
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    s = np.empty((n, 2))
    F = np.empty((n, 2))
    g = np.empty(nv)
    gt = np.empty(nv)
    d = np.zeros(nv)
    zt = np.empty(nv)
    al = np.empty(m)
    z_ref = z.copy()
    pi, pj, npairs, L_ref = _rebuild_from(z, L0, radii, skin, s)
    pw = pair_work_box(radii, pi, pj, npairs)
    n_rebuilds = 1
    H, _, fmax, virial = _lbfgs_gradient(paired, z, L0, radii, k, alpha, pressure, pi, pj,
                                         npairs, pw, F, g, d)
    evals = 1
    L = L0 * np.exp(z[2 * n] * inv)
    pint = virial / (2.0 * L * L)
    conv = fmax <= force_tol and abs(pint - pressure) <= pressure_tol
    iters = 0
    n_resets = 0
    Ht = H
    while not conv and evals < max_evals:
        iters += 1
        two_loop(g, S, Y, rho, head, cnt, gamma, d, al)
        dphi0 = 0.0
        big = 0.0
        for i in range(nv):
            dphi0 += g[i] * d[i]
            big = max(big, abs(d[i]))
        if dphi0 >= 0.0:
            # not a descent direction: forget the memory
            cnt = 0
            n_resets += 1
            dphi0 = 0.0
            big = 0.0
            for i in range(nv):
                d[i] = -gamma * g[i]
                dphi0 += g[i] * d[i]
                big = max(big, abs(d[i]))
        (accepted, ct, a_trial, Ht, fmax, pint, n_ev, n_rb, pi, pj, npairs, pw,
         L_ref) = _line_search(z, d, zt, z_ref, gt, s, F, dphi0, big, H, L0, inv, rmax, radii,
                               k, alpha, pressure, force_tol, pressure_tol, skin, max_step,
                               c1, c2, floor, pi, pj, npairs, pw, L_ref, paired)
        evals += n_ev
        n_rebuilds += n_rb
        if not accepted:
            cnt = 0
            n_resets += 1
            if Ht > H:
                continue
        # s = a d, y = gt - g at the step evaluated last, written into the free row of the
        # ring (the held pairs are rows head - cnt .. head - 1, cnt <= memory < m) and kept
        # when the curvature is safely positive; the move itself in the same pass
        a = a_trial
        sy = 0.0
        ss = 0.0
        yy = 0.0
        for i in range(nv):
            sv = a * d[i]
            yv = gt[i] - g[i]
            S[head, i] = sv
            Y[head, i] = yv
            sy += sv * yv
            ss += sv * sv
            yy += yv * yv
            z[i] = zt[i]
        if sy > 1e-12 * np.sqrt(ss * yy):
            rho[head] = 1.0 / sy
            head = (head + 1) % m
            cnt = min(cnt + 1, memory)
            gamma = sy / yy
        g, gt = gt, g
        H = Ht
        conv = ct
    state[0] = head
    state[1] = cnt
    state[2] = gamma
    return evals, iters, fmax, pint, H, n_rebuilds, n_resets, conv


# ------------------------------------------------------------ L-BFGS, compact form

#: Elements per block of the compact form's passes (a block of ``d`` or ``g`` stays in L1
#: while every held history row streams past it).
_BLOCK = 512


@njit(cache=True, fastmath={"reassoc"})
def history_dots(S, Y, head, cnt, gt, g, zt, z, write, at, bt):
    """``at[r] = S[r] · gt`` and ``bt[r] = Y[r] · gt`` over the ``cnt`` held rows of the ring
    (rows ``head - cnt .. head - 1`` modulo ``S.shape[0]``), in blocks of ``_BLOCK``.  With
    ``write`` the free row ``head`` first gets the new pair ``s = zt - z``, ``y = gt - g`` (in
    the ring's dtype, float32 or float64) and ``z`` becomes ``zt`` (the move); returns
    ``(s · y, s · s, y · y, s · gt, y · gt)`` of the pair as stored (zeros without ``write``).

    The one kernel here compiled with ``fastmath={"reassoc"}``: a strict-order sum does not
    vectorise, and these dots were ~3 times slower so (0.63-0.84 against 0.21-0.28 ns per
    element and row, N = 4096 and 16384, m = 8, load ~7).  The order of its sums is the
    vector unit's, fixed for a compiled kernel; nothing else in the kernel is reassociated.
    """
    M = S.shape[0]
    nv = gt.shape[0]
    for c in range(cnt):
        r = (head - cnt + c) % M
        at[r] = 0.0
        bt[r] = 0.0
    sy = ss = yy = sg = yg = 0.0
    for k0 in range(0, nv, _BLOCK):
        nb = min(_BLOCK, nv - k0)
        # views from 0: a loop index numba knows to be >= 0 is what lets the loop vectorise
        gb = gt[k0:k0 + nb]
        if write:
            Sh = S[head, k0:k0 + nb]
            Yh = Y[head, k0:k0 + nb]
            zb = zt[k0:k0 + nb]
            z0 = z[k0:k0 + nb]
            g0 = g[k0:k0 + nb]
            for k in range(nb):
                Sh[k] = zb[k] - z0[k]
                Yh[k] = gb[k] - g0[k]
                # the move itself, in the same pass
                z0[k] = zb[k]
            for k in range(nb):
                sv = np.float64(Sh[k])
                yv = np.float64(Yh[k])
                sy += sv * yv
                ss += sv * sv
                yy += yv * yv
                sg += sv * gb[k]
                yg += yv * gb[k]
        for c in range(cnt):
            r = (head - cnt + c) % M
            Sr = S[r, k0:k0 + nb]
            Yr = Y[r, k0:k0 + nb]
            a = 0.0
            b = 0.0
            for k in range(nb):
                a += Sr[k] * gb[k]
                b += Yr[k] * gb[k]
            at[r] += a
            bt[r] += b
    return sy, ss, yy, sg, yg


@njit(cache=True, fastmath=False)
def compact_direction(g, S, Y, head, cnt, gamma, SY, YY, av, bv, d):
    """``d = -H g`` for the L-BFGS inverse Hessian ``H`` of the ``cnt`` held pairs (initial
    ``gamma I``) in the compact form of Byrd, Nocedal & Schnabel (1994, Theorem 2.2):
    ``H = γ I + [S γY] M [S γY]^T`` with ``M`` from ``R`` (the upper triangle of ``S^T Y``),
    its diagonal ``D`` and ``Y^T Y``.  ``av = S^T g``, ``bv = Y^T g`` (by ring row) and the
    Gram matrices ``SY[i, j] = s_i · y_j`` (``i`` older or the same), ``YY`` are kept by the
    caller, so ``d`` costs one pass over the history (``d = -γ g - S p + γ Y u``, ``u = R^{-1}
    S^T g``, ``p = R^{-T}((D + γ Y^T Y) u - γ Y^T g)``) and no pass computes a dot of it
    with the history: two passes in all per iteration (this one and :func:`history_dots`)
    against the two-loop's ``2 m + 1``.  Returns ``(g · d, max |d|)``.
    """
    M = S.shape[0]
    nv = g.shape[0]
    rows = np.empty(cnt, dtype=np.int64)
    for t in range(cnt):
        rows[t] = (head - cnt + t) % M
    u = np.empty(cnt)
    for t in range(cnt - 1, -1, -1):
        acc = av[rows[t]]
        for j in range(t + 1, cnt):
            acc -= SY[rows[t], rows[j]] * u[j]
        u[t] = acc / SY[rows[t], rows[t]]
    p = np.empty(cnt)
    for t in range(cnt):
        acc = SY[rows[t], rows[t]] * u[t] - gamma * bv[rows[t]]
        for j in range(cnt):
            acc += gamma * YY[rows[t], rows[j]] * u[j]
        for j in range(t):
            acc -= SY[rows[j], rows[t]] * p[j]
        p[t] = acc / SY[rows[t], rows[t]]
    slope = 0.0
    big = 0.0
    for k0 in range(0, nv, _BLOCK):
        nb = min(_BLOCK, nv - k0)
        # views from 0, as in history_dots: these loops vectorise (no sum in them)
        db = d[k0:k0 + nb]
        gb = g[k0:k0 + nb]
        for k in range(nb):
            db[k] = -gamma * gb[k]
        for t in range(cnt):
            cs = -p[t]
            cy = gamma * u[t]
            Sr = S[rows[t], k0:k0 + nb]
            Yr = Y[rows[t], k0:k0 + nb]
            for k in range(nb):
                db[k] += cs * Sr[k] + cy * Yr[k]
        for k in range(nb):
            slope += gb[k] * db[k]
            big = max(big, abs(db[k]))
    return slope, big


@njit(cache=True, fastmath=False)
def lbfgs_compact_barostat(z, L0, radii, k, alpha, pressure, force_tol, pressure_tol,
                           max_evals, skin, max_step, c1, c2, memory, S, Y, SY, YY, av, bv,
                           state, paired=True):
    """:func:`lbfgs_barostat` with the direction of :func:`compact_direction` (the same
    enthalpy, variables, line search, pair-list rule and verdict; mathematically the same
    iterates, rounded differently): the ring ``S, Y`` may be float32 (half the bytes the
    history passes stream, but more evaluations at large N: the library's is float64; the Gram
    matrices ``SY, YY`` ((M, M)), ``av, bv`` ((M,)) and every sum are float64).  ``S.shape[0] = M >= memory + 1``; ``state = [head, cnt, gamma]``.
    ``paired`` as there.
    Returns what :func:`lbfgs_barostat` returns.
    """
    n = radii.shape[0]
    nv = 2 * n + 1
    m = S.shape[0]
    if m < memory + 1:
        raise ValueError("the ring needs memory + 1 rows")
    head = int(state[0])
    cnt = int(state[1])
    gamma = state[2]
    inv = 1.0 / L0
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    s = np.empty((n, 2))
    F = np.empty((n, 2))
    g = np.empty(nv)
    gt = np.empty(nv)
    d = np.zeros(nv)
    zt = np.empty(nv)
    at = np.zeros(m)
    bt = np.zeros(m)
    z_ref = z.copy()
    pi, pj, npairs, L_ref = _rebuild_from(z, L0, radii, skin, s)
    pw = pair_work_box(radii, pi, pj, npairs)
    n_rebuilds = 1
    H, _, fmax, virial = _lbfgs_gradient(paired, z, L0, radii, k, alpha, pressure, pi, pj,
                                         npairs, pw, F, g, d)
    evals = 1
    # the held rows' dots with this gradient (the pair list, hence the rounding, is new)
    history_dots(S, Y, head, cnt, g, g, z, z, False, av, bv)
    L = L0 * np.exp(z[2 * n] * inv)
    pint = virial / (2.0 * L * L)
    conv = fmax <= force_tol and abs(pint - pressure) <= pressure_tol
    iters = 0
    n_resets = 0
    Ht = H
    while not conv and evals < max_evals:
        iters += 1
        dphi0, big = compact_direction(g, S, Y, head, cnt, gamma, SY, YY, av, bv, d)
        if not dphi0 < 0.0:
            # not a descent direction: forget the memory
            cnt = 0
            n_resets += 1
            dphi0, big = compact_direction(g, S, Y, head, 0, gamma, SY, YY, av, bv, d)
        (accepted, ct, a_trial, Ht, fmax, pint, n_ev, n_rb, pi, pj, npairs, pw,
         L_ref) = _line_search(z, d, zt, z_ref, gt, s, F, dphi0, big, H, L0, inv, rmax, radii,
                               k, alpha, pressure, force_tol, pressure_tol, skin, max_step,
                               c1, c2, floor, pi, pj, npairs, pw, L_ref, paired)
        evals += n_ev
        n_rebuilds += n_rb
        if not accepted:
            cnt = 0
            n_resets += 1
            if Ht > H:
                continue
        # the new pair (the step evaluated last) into the free row and the move, the held
        # rows' dots with the new gradient in the same pass; the Gram matrices' new column
        # from them
        sy, ss, yy, sg, yg = history_dots(S, Y, head, cnt, gt, g, zt, z, True, at, bt)
        keep = sy > 1e-12 * np.sqrt(ss * yy)
        for c in range(cnt):
            r = (head - cnt + c) % m
            if keep:
                # s_r · y = s_r · gt - s_r · g, and y_r · y likewise
                SY[r, head] = at[r] - av[r]
                YY[r, head] = bt[r] - bv[r]
                YY[head, r] = YY[r, head]
            av[r] = at[r]
            bv[r] = bt[r]
        if keep:
            SY[head, head] = sy
            YY[head, head] = yy
            av[head] = sg
            bv[head] = yg
            head = (head + 1) % m
            cnt = min(cnt + 1, memory)
            gamma = sy / yy
        g, gt = gt, g
        H = Ht
        conv = ct
    state[0] = head
    state[1] = cnt
    state[2] = gamma
    return evals, iters, fmax, pint, H, n_rebuilds, n_resets, conv
