"""Throughput and memory of the 3D exact engine (issue 28 part 5, kernel half).

Prints, for each size (``--sizes``, default ``W = H = 200`` and ``1000``; a pile has
``W² H`` sites), single thread (the kernels are serial):

* the whole streamed realisation (:func:`isostat.lattice3d.stream_realisation`: generation
  + propagation), wall and CPU seconds, M sites/s per core (from CPU time, the figure the
  issue's >= 30 M sites/s/core target is read against, and from wall time);
* the generation pass and the propagation pass alone (CPU ns per site);
* the memory plan (bytes per site: 0.5 B of packed configurations plus the O(W²) rings)
  and the process's peak RSS after the run (each size in a fresh interpreter, so the peak
  is that size's);
* the load average at the start and at the end (state it beside every figure).

Usage::

    python benchmarks/bench_3d.py                        # 200 and 1000 (minutes)
    python benchmarks/bench_3d.py --sizes 200 --repeat 5
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np


def _one(width: int, repeat: int) -> dict:
    from isostat.lattice3d import _kernels
    from isostat.lattice3d.exact import _run_propagation, stream_plan, stream_realisation

    W = H = width
    stream_realisation(8, 8, seed=0)        # load the cached kernels outside the timings
    whole_wall, whole_cpu, gen_cpu, prop_cpu = [], [], [], []
    for k in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        s = stream_realisation(W, H, seed=k)
        whole_wall.append(time.perf_counter() - t)
        whole_cpu.append(time.process_time() - c)
    # the two passes alone (same calls as stream_realisation makes)
    packed = np.zeros((H, (W * W + 1) // 2), dtype=np.uint8)
    for k in range(max(1, min(repeat, 3))):
        c = time.process_time()
        _kernels.generate_layers(W, H - 1, 2, np.uint64(1 + k), np.uint64(2), 0.5, 0.0, 1.0,
                                 np.zeros((3, W, W)), np.zeros((3, 4, W, W)), packed, 0,
                                 np.zeros((0, 1, 1), np.uint8), np.zeros((0, 1, 1), np.int8),
                                 np.zeros((0, 1, 1, 5)), np.zeros(10, np.int64), np.zeros(1))
        gen_cpu.append(time.process_time() - c)
        c = time.process_time()
        _run_propagation(packed, W, H, W // 2, W // 2, 1.0, 400, np.zeros(0, np.int64), 0.0, 1,
                         2, np.zeros((0, 1, 1, 3)))
        prop_cpu.append(time.process_time() - c)
    sites = float(W) ** 2 * H
    plan = stream_plan(W, H)
    return {"width": W, "height": H, "sites": sites, "repeat": repeat,
            "wall_s_median": statistics.median(whole_wall),
            "cpu_s_median": statistics.median(whole_cpu), "cpu_s_best": min(whole_cpu),
            "Msites_per_s_cpu": sites / statistics.median(whole_cpu) / 1e6,
            "Msites_per_s_cpu_best": sites / min(whole_cpu) / 1e6,
            "Msites_per_s_wall": sites / statistics.median(whole_wall) / 1e6,
            "gen_ns_per_site_cpu": 1e9 * statistics.median(gen_cpu) / sites,
            "prop_ns_per_site_cpu": 1e9 * statistics.median(prop_cpu) / sites,
            "plan_bytes": plan.nbytes, "plan_bytes_per_site": plan.bytes_per_site,
            "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "log10_Dz_last": s.log10_Dz}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="200,1000", help="comma list of W (= H)")
    ap.add_argument("--repeat", type=int, default=3, help="realisations per size (median)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        print(json.dumps(_one(args.child, args.repeat)))
        return
    print(f"load average at start: {os.getloadavg()}")
    print(f"{'W=H':>6} {'sites':>9} {'M sites/s/core (cpu med, best)':>31} {'wall M/s':>9} "
          f"{'gen ns/site':>11} {'prop ns/site':>12} {'B/site plan':>11} {'peak RSS':>10}")
    for w in (int(x) for x in args.sizes.split(",")):
        repeat = args.repeat if w <= 400 else 1
        out = subprocess.run([sys.executable, __file__, "--child", str(w), "--repeat",
                              str(repeat)], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{w:6d} {r['sites']:9.3g} {r['Msites_per_s_cpu']:15.1f} "
              f"{r['Msites_per_s_cpu_best']:15.1f} {r['Msites_per_s_wall']:9.1f} "
              f"{r['gen_ns_per_site_cpu']:11.2f} {r['prop_ns_per_site_cpu']:12.2f} "
              f"{r['plan_bytes_per_site']:11.3f} {r['peak_rss_bytes'] / 2**20:8.0f} MiB")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
