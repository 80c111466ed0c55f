"""Throughput and memory of the exact isostatic engine (issue 2 targets).

Prints, measured side by side in one run:

1. ``W = H = 2000`` generate + propagate: the compiled streaming engine
   (1 thread and all threads) against the plain NumPy reference; sites per
   second per core; the same seed gives the same result for every thread count.
2. ``--huge``: one ``W = H = 100 000`` realisation (10^10 sites), streaming,
   in a fresh subprocess: wall time, peak RSS and the final log10 D_y.

Usage::

    python benchmarks/bench_isostatic.py            # part 1 (about a minute)
    python benchmarks/bench_isostatic.py --huge     # parts 1 and 2 (several minutes)
    python benchmarks/bench_isostatic.py --huge-only --size 100000
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time


def _time(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), out


def throughput(size: int, repeat: int, seed: int) -> dict:
    import numba

    from isostat.isostatic import displacements, stream_realisation
    from isostat.network import generate_network

    import isostat.isostatic as iso

    n_sites = size * size
    stream_realisation(64, 64, seed=0)                       # load compiled kernels
    threads_all = numba.config.NUMBA_NUM_THREADS
    rows = {}
    results = {}
    default_min_width = iso.PARALLEL_MIN_WIDTH
    # 1 thread; all threads with the row-parallel path forced on (at W = 2000 the default
    # keeps rows serial: a parallel launch per 2000-site row costs more than it saves).
    for threads in sorted({1, threads_all}):
        numba.set_num_threads(threads)
        iso.PARALLEL_MIN_WIDTH = 0 if threads > 1 else default_min_width
        best, med, res = _time(lambda: stream_realisation(size, size, seed=seed), repeat)
        rows[threads] = (best, med)
        results[threads] = (res.log10_Dy, res.row_log10_sum_dy2.tobytes())
    iso.PARALLEL_MIN_WIDTH = default_min_width
    numba.set_num_threads(threads_all)

    def numpy_reference():
        net = generate_network(size, size, seed=seed, method="numpy")
        return displacements(net, method="numpy").susceptibility_y

    ref_best, ref_med, ref_dy = _time(numpy_reference, 1)
    import math

    same_threads = all(v == results[1] for v in results.values())
    log10_ref = math.log10(ref_dy) if ref_dy > 0 else -math.inf
    out = {
        "size": size, "sites": n_sites, "repeat": repeat,
        "numpy_reference_seconds": ref_best,
        "identical_across_thread_counts": same_threads,
        "log10_Dy": results[1][0], "log10_Dy_numpy_reference": log10_ref,
    }
    for threads, (best, med) in rows.items():
        out[f"stream_seconds_{threads}_threads_best"] = best
        out[f"stream_seconds_{threads}_threads_median"] = med
        out[f"msites_per_second_per_core_{threads}_threads"] = n_sites / best / threads / 1e6
        out[f"speedup_vs_numpy_{threads}_threads"] = ref_best / best
    return out


def huge(size: int, seed: int) -> dict:
    """One streamed realisation in a fresh interpreter: wall time, peak RSS, log10 D_y."""
    code = (
        "import json, resource, time, sys\n"
        "from isostat.isostatic import stream_realisation\n"
        "stream_realisation(64, 64, seed=0)\n"
        "t = time.perf_counter()\n"
        f"r = stream_realisation({size}, {size}, seed={seed})\n"
        "dt = time.perf_counter() - t\n"
        "rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print(json.dumps({'size': r.width, 'sites': r.width * r.height, 'seconds': dt,\n"
        "  'peak_rss_bytes': rss, 'log10_Dy': r.log10_Dy, 'log10_D': r.log10_D,\n"
        "  'log2_max_row_scale': r.log2_scale,\n"
        "  'reaction_over_weight': r.boundary_reaction / r.total_weight}))\n"
    )
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    rec["wall_seconds_with_startup"] = time.perf_counter() - t
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=100_000, help="W = H of the huge run")
    ap.add_argument("--throughput-size", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--huge", action="store_true", help="also run the 10^10-site realisation")
    ap.add_argument("--huge-only", action="store_true")
    args = ap.parse_args()
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}")
    if not args.huge_only:
        t = throughput(args.throughput_size, args.repeat, args.seed)
        print(json.dumps(t, indent=1))
        print(f"throughput {t['size']}x{t['size']}: "
              + ", ".join(f"{k.split('_')[5]} thread(s) {t[k]:.1f} Msites/s/core"
                          for k in t if k.startswith("msites"))
              + "; speed-up vs NumPy reference: "
              + ", ".join(f"{t[k]:.1f}x" for k in t if k.startswith("speedup"))
              + f"; identical across thread counts: {t['identical_across_thread_counts']}")
    if args.huge or args.huge_only:
        h = huge(args.size, args.seed)
        print(json.dumps(h, indent=1))
        print(f"huge {h['size']}x{h['size']} ({h['sites']:.3g} sites): {h['seconds']:.1f} s, "
              f"peak RSS {h['peak_rss_bytes'] / 2**30:.2f} GiB, log10 D_y = {h['log10_Dy']:.2f}")


if __name__ == "__main__":
    main()
