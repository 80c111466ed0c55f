"""Where the FIRE steps of an isotropic packing go (issue 24, part 2): per ladder stage and,
in each stage, per chunk of :data:`~isostat.packing.isotropic.FIRE_CHUNK_STEPS` steps.

Runs :func:`isostat.packing.isotropic.generate_isotropic_packing` on the FIRE path
(``minimiser="fire"``: the default since 0.2.0 ends in L-BFGS; p = 1e-5, the decompression
ladder, harmonic, bidisperse) with its kernel call
(``_kern.fire_barostat``) wrapped, so the figures are those of the library's own run: for
every stage (target pressure q) the FIRE steps, and at each chunk's end the cumulative steps,
``max|F| / (q d)``, ``|P / q - 1|`` and the number of contacts (overlapping pairs).  Prints a
per-stage summary, the steps of the final stage in which ``max|F|`` first fell below
``1e-2, 1e-3, 1e-4`` q d, the number of contact-count changes in the final stage, and, over the
sizes, the growth of the step count against FIRE's expected ``~ N^{1/2}``.  Step counts do not
depend on the machine's load; the CPU seconds printed beside them do not either, much.

Usage: python benchmarks/bench_isotropic_stages.py [--sizes 1024,4096,16384] [--seed 1]
       [--chunks]   (also print every chunk)  [--live]   (each chunk as it ends, with FIRE's
       dt / dt_max and uphill rejections)  [--dt-max X]   (experiment)
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso


def _contacts(s, box, radii):
    pi, pj, m = ik.build_pairs_box(s, box, radii, 0.0)
    pi, pj = pi[:m], pj[:m]
    d = s[pj] - s[pi]
    d = box * (d - np.round(d))
    return int(np.count_nonzero(np.hypot(d[:, 0], d[:, 1]) < radii[pi] + radii[pj]))


def run(n: int, seed: int, chunks: bool, live: bool = False) -> int:
    log = []   # (q, steps of this call, max|F|/(q d), |P/q - 1|, contacts)
    real = ik.fire_barostat

    def wrapped(s, box, radii, masses, k, alpha, q, *rest):
        out = real(s, box, radii, masses, k, alpha, q, *rest)
        log.append((q, out[1], out[2] / q, abs(out[3] / q - 1.0), _contacts(s, out[0], radii)))
        if live:   # as it happens (a long run can be followed, or cut short)
            dt_max, state = rest[3], rest[8]
            print(f"    live: q = {q:.0e}  +{out[1]:5d} steps  max|F| {log[-1][2]:9.2e} q d  "
                  f"|P/q-1| {log[-1][3]:9.2e}  contacts {log[-1][4]}  dt/dt_max "
                  f"{state[1] / dt_max:.2f}  uphill {out[6]}  CPU "
                  f"{time.process_time() - c0:.0f} s", flush=True)
        return out

    c0 = time.process_time()
    iso._kern.fire_barostat = wrapped
    try:
        c0, w0 = time.process_time(), time.perf_counter()
        pk = iso.generate_isotropic_packing(n, 1e-5, seed=seed, minimiser="fire")
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    finally:
        iso._kern.fire_barostat = real
    print(f"\nN = {n}, seed {seed}: {pk.steps} FIRE steps, converged {pk.converged}, "
          f"max|F| = {pk.max_force_residual / 1e-5:.2g} p d, |P/p - 1| = "
          f"{abs(pk.internal_pressure / 1e-5 - 1):.2g}; generation CPU {cpu:.1f} s, wall "
          f"{wall:.1f} s (load {os.getloadavg()[0]:.1f})")
    qs = sorted({row[0] for row in log}, reverse=True)
    for q in qs:
        rows = [row for row in log if row[0] == q]
        st = sum(row[1] for row in rows)
        print(f"  stage q = {q:.0e}: {st:8d} steps ({100 * st / max(pk.steps, 1):5.1f} %), "
              f"{len(rows)} chunks, end max|F| = {rows[-1][2]:.2g} q d, |P/q - 1| = "
              f"{rows[-1][3]:.2g}, contacts {rows[-1][4]} ({2 * rows[-1][4] / n:.3f} per grain)")
        if chunks:
            cum = 0
            for row in rows:
                cum += row[1]
                print(f"      {cum:8d}  max|F| {row[2]:9.2e} q d  |P/q-1| {row[3]:9.2e}  "
                      f"contacts {row[4]}")
    final = [row for row in log if row[0] == qs[-1]]
    cum, first = 0, {}
    for row in final:
        cum += row[1]
        for lvl in (1e-2, 1e-3, 1e-4):
            if lvl not in first and row[2] <= lvl:
                first[lvl] = cum
    changes = sum(1 for a, b in zip(final, final[1:]) if a[4] != b[4])
    # the tail a Newton polish started at NEWTON_START_TOL could replace, at most: the steps
    # after the last chunk that ended above it
    cum, last_above = 0, 0
    for row in final:
        cum += row[1]
        if row[2] > iso.NEWTON_START_TOL:
            last_above = cum
    tail = cum - last_above
    print(f"  final-stage tail below {iso.NEWTON_START_TOL:.0e} q d for good: {tail} steps "
          f"({100 * tail / max(pk.steps, 1):.1f} % of all; what a polish could save at most)")
    print("  final stage: max|F| first <= " + ", ".join(
        f"{lvl:.0e} q d after {first.get(lvl, 'never')} steps" for lvl in (1e-2, 1e-3, 1e-4))
        + f" (of {cum}); contact count changed between {changes} of {len(final) - 1} chunk pairs")
    return pk.steps


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1024,4096,16384")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--chunks", action="store_true")
    ap.add_argument("--live", action="store_true", help="print each chunk as it ends")
    ap.add_argument("--dt-max", type=float, default=None,
                    help="experiment: FIRE's dt_max in units of sqrt(m_min / k) (default "
                         f"{iso.DT_MAX}, the library's)")
    a = ap.parse_args(argv)
    sizes = [int(x) for x in a.sizes.split(",")]
    if a.dt_max is not None:
        print(f"# experiment: dt_max = {a.dt_max} sqrt(m_min / k) instead of {iso.DT_MAX}")
        iso.DT_MAX = a.dt_max
    steps = {}
    for n in sizes:
        steps[n] = run(n, a.seed, a.chunks, a.live)
        sys.stdout.flush()
    for n0, n1 in zip(sizes, sizes[1:]):
        print(f"steps N = {n0} -> {n1}: x{steps[n1] / steps[n0]:.2f} (FIRE's ~N^1/2: "
              f"x{math.sqrt(n1 / n0):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
