"""The final stage's L-BFGS kernels side by side (issue 24, part 2): the two-loop kernel
(:func:`~isostat.packing._isotropic_kernels.lbfgs_barostat`) against the compact form
(:func:`~isostat.packing._isotropic_kernels.lbfgs_compact_barostat`, float64 or float32
history), over memories, from the same final-stage starting state (the library's own ladder,
``bench_isotropic_minimisers.final_stage_start``).

* ``--cost E``: CPU seconds (``process_time``) per evaluation and grain over the first ``E``
  evaluations (an evaluation with its share of the iteration: direction, line search, update);
* ``--converge``: evaluations and CPU seconds to the package's tolerances (the final stage
  only; ``evaluations x cost`` is the figure that decides).

Usage: python benchmarks/bench_isotropic_lbfgs.py --sizes 4096 --seeds 1,2 --memories 8,16,20
       [--kernels twoloop,compact64,compact32] [--cost 2000] [--converge] [--start FILE.npz]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
from pathlib import Path

import numpy as np

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso
from isostat.packing.gravity import SKIN

_HERE = Path(__file__).resolve().parent
PRESSURE = 1e-5


def _minimisers():
    spec = importlib.util.spec_from_file_location("bench_isotropic_minimisers",
                                                  _HERE / "bench_isotropic_minimisers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run(kernel, s, box, radii, memory, max_evals):
    """One final stage from ``(s, box)`` (cell order), in the library's chunks; returns
    ``(evaluations, iterations, resets, converged, CPU seconds)``."""
    n = len(s)
    z = np.concatenate([(box * s).ravel(), [0.0]])
    tf, tp = iso.DEFAULT_FORCE_TOL * PRESSURE, iso.DEFAULT_PRESSURE_TOL * PRESSURE
    c1, c2 = iso.LBFGS_WOLFE
    dtype = np.float32 if kernel == "compact32" else np.float64
    M = memory + 1
    S, Y = np.zeros((M, 2 * n + 1), dtype), np.zeros((M, 2 * n + 1), dtype)
    rho, SY, YY = np.zeros(M), np.zeros((M, M)), np.zeros((M, M))
    av, bv = np.zeros(M), np.zeros(M)
    state = np.array([0.0, 0.0, 0.1])
    evals = iters = resets = 0
    conv = False
    c0 = time.process_time()
    while evals < max_evals and not conv:
        chunk = min(iso.LBFGS_CHUNK_EVALUATIONS, max_evals - evals)
        if kernel == "twoloop":
            out = ik.lbfgs_barostat(z, box, radii, 1.0, 2.0, PRESSURE, tf, tp, chunk, SKIN,
                                    iso.LBFGS_MAX_STEP, c1, c2, memory, S, Y, rho, state)
        else:
            out = ik.lbfgs_compact_barostat(z, box, radii, 1.0, 2.0, PRESSURE, tf, tp, chunk,
                                            SKIN, iso.LBFGS_MAX_STEP, c1, c2, memory, S, Y,
                                            SY, YY, av, bv, state)
        evals += out[0]
        iters += out[1]
        resets += out[6]
        conv = bool(out[7])
    return evals, iters, resets, conv, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="4096")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--memories", default="8,16,20")
    ap.add_argument("--kernels", default="twoloop,compact64,compact32")
    ap.add_argument("--cost", type=int, default=0)
    ap.add_argument("--converge", action="store_true")
    ap.add_argument("--max-evals", type=int, default=2_000_000)
    ap.add_argument("--start", default="", help="an .npz with s, box, radii (one size, seed)")
    args = ap.parse_args()
    bench = _minimisers()
    # compile outside the timings
    st = bench.final_stage_start(64, 1)
    for k in args.kernels.split(","):
        run(k, st[0][iso._cell_order(st[0])], st[1], st[2][iso._cell_order(st[0])], 8, 30)
    for n in (int(x) for x in args.sizes.split(",")):
        for seed in (int(x) for x in args.seeds.split(",")):
            if args.start:
                f = np.load(args.start)
                s, box, radii = f["s"], float(f["box"]), f["radii"]
            else:
                s, box, radii, _, _ = bench.final_stage_start(n, seed)
                perm = iso._cell_order(s)
                s, radii = np.ascontiguousarray(s[perm]), radii[perm]
            n = len(s)
            for memory in (int(x) for x in args.memories.split(",")):
                for k in args.kernels.split(","):
                    if args.cost:
                        e, it, r, c, cpu = run(k, s, box, radii, memory, args.cost)
                        print(f"N = {n} seed {seed} m = {memory:2d} {k:9s} cost: {e} evals "
                              f"{it} iters, {1e9 * cpu / e / n:6.1f} ns/grain/eval "
                              f"(load {os.getloadavg()[0]:.1f})", flush=True)
                    if args.converge:
                        e, it, r, c, cpu = run(k, s, box, radii, memory, args.max_evals)
                        print(f"N = {n} seed {seed} m = {memory:2d} {k:9s} converge: "
                              f"converged {c}, {e} evals, {it} iters, {r} resets, CPU "
                              f"{cpu:.1f} s, {1e9 * cpu / e / n:6.1f} ns/grain/eval "
                              f"(load {os.getloadavg()[0]:.1f})", flush=True)


if __name__ == "__main__":
    main()
