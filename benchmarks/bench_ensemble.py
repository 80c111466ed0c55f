"""Parallel efficiency of the ensemble engine and the overhead of Dask (issue 4 targets).

One run, side by side, of the same 2000 x 2000 O_v = 0 susceptibility ensemble:

* serial, in this process, numba limited to one thread (the one-core baseline);
* the local process pool with ``--workers`` processes (default: all cores);
* a Dask ``LocalCluster`` with the same number of single-threaded workers.

Prints wall times (start-up of the pools included, as a user sees them), the
parallel efficiency ``T_serial / (workers · T_pool)`` and the Dask overhead
``T_dask / T_pool - 1``, and checks all three results are identical.

Usage::

    python benchmarks/bench_ensemble.py [--size 2000] [--samples 64] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=2000)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()

    import numba

    from isostat.lattice.observables import SusceptibilityTask
    from isostat.ensemble.engine import EnsembleOptions, run_ensemble
    from isostat.lattice.exact import stream_realisation

    task = SusceptibilityTask(args.size, args.size)
    stream_realisation(64, 64, seed=0)          # compiled kernels loaded before timing
    numba.set_num_threads(1)
    t = time.perf_counter()
    serial = run_ensemble(task, args.samples, args.seed,
                          options=EnsembleOptions(executor="serial"))
    t_serial = time.perf_counter() - t
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

    t = time.perf_counter()
    pool = run_ensemble(task, args.samples, args.seed, options=EnsembleOptions(
        executor="processes", workers=args.workers))
    t_pool = time.perf_counter() - t
    out = {"size": args.size, "samples": args.samples, "workers": args.workers,
           "cpus": os.cpu_count(), "serial_seconds": t_serial, "pool_seconds": t_pool,
           "parallel_efficiency": t_serial / (args.workers * t_pool),
           "pool_identical": bool(np.array_equal(serial.data["log10_Dy"], pool.data["log10_Dy"]))}
    if not args.no_dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            out["dask"] = "not installed (pip install 'isostat[dask]')"
        else:
            t = time.perf_counter()
            dask = run_ensemble(task, args.samples, args.seed, options=EnsembleOptions(
                executor="dask", workers=args.workers))
            t_dask = time.perf_counter() - t
            out.update(dask_seconds=t_dask, dask_overhead=t_dask / t_pool - 1.0,
                       dask_identical=bool(np.array_equal(serial.data["log10_Dy"],
                                                          dask.data["log10_Dy"])))
    print(json.dumps(out, indent=1))
    line = (f"{args.samples} samples of {args.size}^2 on {args.workers} workers: serial "
            f"{t_serial:.1f} s, pool {t_pool:.1f} s -> efficiency "
            f"{100 * out['parallel_efficiency']:.1f}%")
    if "dask_seconds" in out:
        line += f"; Dask {out['dask_seconds']:.1f} s -> overhead {100 * out['dask_overhead']:.1f}%"
    print(line)


if __name__ == "__main__":
    main()
