"""Benchmark of isotropic packings (issue 18): N = 1000 and N = 4096 at p = 1e-5 (units of the
contact stiffness), 50:50 bidisperse 1:1.4, harmonic contacts, relaxed from the random initial
state to the default tolerances (max |F| <= 1e-6 p d, |P - p| <= 1e-6 p).

Prints: wall time, FIRE steps, time per grain per step, the achieved residuals, φ and Δz; and
the same packing reached by decompression continuation (1e-2 -> 1e-5 in half decades).
Usage: python benchmarks/bench_isotropic.py [--sizes 1000,4096] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,4096")
    ap.add_argument("--pressure", type=float, default=1e-5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from isostat.packing.isotropic import (count_isotropic_contacts, generate_isotropic_packing,
                                           relax_isotropic)

    generate_isotropic_packing(16, 1e-2, seed=0)  # compile (cached kernels load)
    for n in [int(s) for s in args.sizes.split(",")]:
        t0 = time.perf_counter()
        pk = generate_isotropic_packing(n, args.pressure, seed=args.seed)
        dt = time.perf_counter() - t0
        cc = count_isotropic_contacts(pk)
        print(f"N = {n:5d}  p = {args.pressure:g}  direct: {dt:7.2f} s  {pk.steps:8d} steps  "
              f"{1e9 * dt / (n * pk.steps):6.1f} ns/grain/step  converged={pk.converged}  "
              f"max|F|/p = {pk.max_force_residual / pk.pressure:.2g}  |P/p-1| = "
              f"{pk.pressure_residual:.2g}  phi = {pk.packing_fraction:.5f}  "
              f"dz = {cc.excess_coordination:.4f}")
        t0 = time.perf_counter()
        ladder = 10.0 ** np.arange(-2.0, np.log10(args.pressure) - 0.01, -0.5)
        pk = generate_isotropic_packing(n, float(ladder[0]), seed=args.seed)
        for p in list(ladder[1:]) + [args.pressure]:
            pk = relax_isotropic(pk, float(p))
        dt = time.perf_counter() - t0
        cc = count_isotropic_contacts(pk)
        print(f"N = {n:5d}  p = {args.pressure:g}  ladder: {dt:7.2f} s  {pk.steps:8d} steps  "
              f"{1e9 * dt / (n * pk.steps):6.1f} ns/grain/step  converged={pk.converged}  "
              f"phi = {pk.packing_fraction:.5f}  dz = {cc.excess_coordination:.4f}")


if __name__ == "__main__":
    main()
