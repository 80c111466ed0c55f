"""Benchmark: disk packings under gravity relaxed by the compiled FIRE minimiser.

Target (issue #7): an N = 5000 packing relaxed to the force tolerance at the
stiffest setting of the sweep (k = 1e7 w/d) in under 2 minutes; report the
time per grain per FIRE step.

Prints, for each N: wall time of ``generate_packing`` (deposition at a soft
stiffness + stiffness continuation to k), FIRE steps per stage, ns per grain
per step, the achieved residual and the contact count.  The kernels are
compiled (or loaded from the numba cache) by a warm-up run first.

Usage::

    python benchmarks/bench_packing.py            # N = 500, 2000, 5000 at k = 1e7
    python benchmarks/bench_packing.py 5000 1e7   # one size, one stiffness
"""

from __future__ import annotations

import os
import platform
import sys
import time

from isostat import packing as pk

TARGET_SECONDS = 120.0


def run(n: int, k: float, seed: int = 1) -> float:
    t0, c0 = time.perf_counter(), time.process_time()
    p = pk.generate_packing(n, stiffness=k, seed=seed)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    c = pk.count_contacts(p)
    per = seconds / p.steps / n * 1e9  # wall time, Newton/eigen solves included
    print(f"N={n:5d} k={k:.0e}  {seconds:8.2f} s wall ({cpu:.2f} s CPU)  steps={p.steps:8d} "
          f"(stages {list(p.stage_steps)})  {per:6.1f} ns/grain/step  "
          f"residual={p.max_force_residual:.2e} (tol {p.force_tol:.0e}, "
          f"converged={p.converged})  contacts={c.contacts} maxwell={c.maxwell_count} "
          f"excess={c.excess_contacts} rattlers={c.n_rattlers}", flush=True)
    return seconds


def main(argv: list[str]) -> int:
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: timings scale with load)")
    pk.generate_packing(20, stiffness=1e4, seed=0)  # compile / load the numba cache
    if len(argv) >= 2:
        sizes, ks = [int(argv[0])], [float(argv[1])]
    else:
        sizes, ks = [500, 2000, 5000], [1e7]
    for k in ks:
        for n in sizes:
            s = run(n, k)
            if n >= 5000:
                verdict = "met" if s < TARGET_SECONDS else "MISSED"
                print(f"# target N=5000 under {TARGET_SECONDS:.0f} s at k={k:.0e}: {verdict} "
                      f"({s:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
