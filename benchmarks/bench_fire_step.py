"""Benchmark: where one FIRE step of a gravity pile goes (issue 24, part 2).

Times, on one relaxed pile (default N = 5000, seed 1, relaxed at ``k = 1e5``, then stepped at
the same ``k`` with ``force_tol = 0`` so every step is taken), the pieces of
:func:`isostat.packing._kernels.fire_minimise`: the whole step, one force evaluation
(:func:`~isostat.packing._kernels.compute_forces_paired`, what FIRE uses: field pass, the
gathered separations, the branch-free vector pass, the ordered scatter, reductions; beside
it the one-pass serial kernel it replaced,
:func:`~isostat.packing._kernels.compute_forces_shifted`, and 0.1's
:func:`~isostat.packing._kernels.compute_forces`), one Verlet-list rebuild
(:func:`~isostat.packing._kernels.build_pairs`), the same evaluation on the contact shortlist
FIRE uses (:func:`~isostat.packing._kernels.shortlist`) and its making, and, for comparison, the
force evaluation with the grains re-labelled in cell order (what a cell sort would give; it
changes the summation order, so it is not used).  The integrator (kick, FIRE mix, drift) is
the step less the shortlist's force evaluation.  CPU seconds of this process
(``time.process_time``), in ns per grain, the least disturbed of the rounds (the pieces are
interleaved); the load average is printed beside them.

Usage::

    python benchmarks/bench_fire_step.py [N] [STEPS]
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from isostat.packing import _kernels as kern
from isostat.packing import gravity as gr


def _per_grain(fn, n: int, reps: int) -> float:
    fn()
    t = time.process_time()
    for _ in range(reps):
        fn()
    return (time.process_time() - t) / reps / n * 1e9


def main(argv: list[str]) -> int:
    n = int(argv[0]) if argv else 5000
    steps = int(argv[1]) if len(argv) > 1 else 10000
    k = 1e5
    pile = gr.generate_packing(n, stiffness=k, seed=1)
    pos = np.ascontiguousarray(pile.positions)
    r, w, width = 0.5 * pile.diameters, pile.weights, pile.width
    reach = 2.0 * r.max() + gr.SKIN
    pi, pj, m = kern.build_pairs(pos, width, reach, r, gr.SKIN)
    F, v, c = np.empty_like(pos), np.zeros_like(pos), np.zeros(2)
    print(f"# N={n}, k={k:.0e}, {m / n:.2f} listed pairs per grain, load average "
          f"{os.getloadavg()[0]:.1f} (2-core shared machine: absolute figures scale with it)")
    force_old = _per_grain(
        lambda: kern.compute_forces(pos, r, w, k, pi, pj, m, width, 0, c, F, v), n, 2000)
    _, _, _, shift = kern.pair_shifts(pos, width, reach, r, gr.SKIN)
    _, _, _, pw = kern.pair_work(pos, width, reach, r, gr.SKIN)
    serial, force, parts = [], [], {"separations": [], "vector pass": [], "scatter": []}
    for _ in range(3):     # interleaved, for the ratio
        serial.append(_per_grain(lambda: kern.compute_forces_shifted(
            pos, r, w, k, pi, pj, m, shift, 0, c, F, v), n, 1000))
        force.append(_per_grain(lambda: kern.compute_forces_paired(
            pos, r, w, k, pi, pj, m, pw, 0, c, F, v), n, 1000))
        parts["separations"].append(_per_grain(lambda: kern._pair_separations(
            pos, pi, pj, m, pw[kern.PW_SHIFT], pw[kern.PW_DX], pw[kern.PW_DY]), n, 1000))
        parts["vector pass"].append(_per_grain(lambda: kern._pair_forces(
            pw[kern.PW_DX], pw[kern.PW_DY], pw[kern.PW_SIGMA], k, m, pw[kern.PW_FX],
            pw[kern.PW_FY], pw[kern.PW_E]), n, 1000))
        parts["scatter"].append(_per_grain(lambda: kern.scatter_pair_terms(
            pi, pj, m, pw[kern.PW_FX], pw[kern.PW_FY], pw[kern.PW_E], pw[kern.PW_E], F, 0.0,
            0.0), n, 1000))
    serial, force = float(np.min(serial)), float(np.min(force))   # least disturbed round
    # what FIRE evaluates: the contact shortlist of the list (_kernels.shortlist)
    spi, spj, spw = np.empty(m, np.int64), np.empty(m, np.int64), np.empty((kern.PAIR_ROWS, m))
    ns = kern.shortlist(pos, pi, pj, m, pw, kern.SHORT_REACH, spi, spj, spw)
    short = float(np.min([_per_grain(lambda: kern.compute_forces_paired(
        pos, r, w, k, spi, spj, ns, spw, 0, c, F, v), n, 1000) for _ in range(3)]))
    shortlist = _per_grain(lambda: kern.shortlist(pos, pi, pj, m, pw, kern.SHORT_REACH, spi, spj,
                                                  spw), n, 200)
    build = _per_grain(lambda: kern.build_pairs(pos, width, reach, r, gr.SKIN), n, 200)
    root = np.sqrt(w.min() / k)

    def fire():
        p = pos.copy()
        return kern.fire_minimise(p, r, w, k, width, 0, c, 0.0, steps, gr.DT_START * root,
                                  gr.DT_MAX * root, gr.DT_MIN * root, gr.SKIN, 0)

    out = fire()
    rounds = []
    for _ in range(3):
        t = time.process_time()
        out = fire()
        rounds.append((time.process_time() - t) / steps / n * 1e9)
    step = min(rounds)
    cx = np.floor(pos[:, 0] / reach).astype(np.int64)
    cy = np.floor(pos[:, 1] / reach).astype(np.int64)
    perm = np.lexsort((cx, cy))
    ps, rs, ws = pos[perm].copy(), r[perm].copy(), w[perm].copy()
    si, sj, sm = kern.build_pairs(ps, width, reach, rs, gr.SKIN)
    sorted_force = _per_grain(
        lambda: kern.compute_forces(ps, rs, ws, k, si, sj, sm, width, 0, c, F, v), n, 2000)
    force_old = _per_grain(   # again, beside the sorted run, for the ratio
        lambda: kern.compute_forces(pos, r, w, k, pi, pj, m, width, 0, c, F, v), n, 2000)
    print(f"FIRE step            {step:6.1f} ns/grain  ({steps} steps, {out[3]} rebuilds)")
    print(f"  force evaluation   {force:6.1f} ns/grain  ({100 * force / step:.0f} % of a step; "
          f"the one-pass serial kernel {serial:.1f}, x{force / serial:.2f}; "
          f"with the minimum-image tests of 0.1: {force_old:.1f})")
    for name, vals in parts.items():
        print(f"    {name:16s} {float(np.min(vals)):6.1f} ns/grain")
    print(f"  on the shortlist   {short:6.1f} ns/grain  ({ns / n:.2f} pairs per grain within "
          f"r_i + r_j + {kern.SHORT_REACH}: what FIRE evaluates; the same bits)")
    print(f"  integrator (rest)  {step - short:6.1f} ns/grain  ({100 * (step - short) / step:.0f} %; "
          f"the step less the shortlist's evaluation)")
    print(f"list rebuild         {build:6.1f} ns/grain  (= {build / force:.0f} force evaluations)")
    print(f"shortlist remade     {shortlist:6.1f} ns/grain")
    print(f"0.1's force eval, cell-sorted grains {sorted_force:6.1f} ns/grain against "
          f"{force_old:.1f} unsorted (x{force_old / sorted_force:.2f}; not bit-identical, not used)")
    print(f"# load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
