"""Benchmark: the instability experiments (issue 15).

Prints, side by side in one run (so the ratios are meaningful on a shared machine):

* the plain generation kernel (``_kernels.generate_packed``, serial, configurations
  only) on W × H, in sites/s;
* one critical-overload pass (generation + stress response + exact checks) on W × H;
* one rearrangement cascade (base + perturbed network, streaming) on W × H;
* one packing perturbation at N grains (re-relaxation + null control), with the
  time of the packing's own generation for reference.

Each kernel timing is the median of ``REPEATS`` runs after a warm-up (compile / cache load).

Usage::

    python benchmarks/bench_instability.py                 # 2000 x 2000, N = 2000
    python benchmarks/bench_instability.py 1000 1000 500   # W H N
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time

import numpy as np

REPEATS = 5


def _median_time(fn, repeats=REPEATS) -> float:
    fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main(argv: list[str]) -> int:
    from isostat.lattice import _kernels
    from isostat.lattice.instability import critical_overload, rearrangement_cascade
    from isostat.lattice.network import network_keys

    W = int(argv[0]) if len(argv) > 0 else 2000
    H = int(argv[1]) if len(argv) > 1 else 2000
    N = int(argv[2]) if len(argv) > 2 else 2000
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f} (shared machine: timings scale with load; ratios are "
          f"measured side by side)")
    sites = W * H
    k = [np.uint64(x) for x in network_keys(1)]
    packed = np.zeros((H, (W + 3) // 4), dtype=np.uint8)
    t_gen = _median_time(lambda: _kernels.generate_packed(W, H, k[0], k[2], 0.5, 1.0, 0.0,
                                                          packed))
    t_crit = _median_time(lambda: critical_overload(W, H, seed=1))
    t_cas = _median_time(lambda: rearrangement_cascade(W, H, 1e-3, seed=1))
    c = critical_overload(W, H, seed=1)
    cas = rearrangement_cascade(W, H, 1e-3, seed=1)
    print(f"generation kernel (serial)    {W}x{H}: {t_gen:7.3f} s  {sites / t_gen / 1e6:7.1f} "
          f"M sites/s")
    print(f"critical-overload pass        {W}x{H}: {t_crit:7.3f} s  {sites / t_crit / 1e6:7.1f} "
          f"M sites/s  ({t_crit / t_gen:.2f} x generation)  log10 dw_c = {c.log10:.2f} at "
          f"depth {c.depth}, exact={c.exact}")
    print(f"rearrangement cascade dw=1e-3 {W}x{H}: {t_cas:7.3f} s  {sites / t_cas / 1e6:7.1f} "
          f"M sites/s  ({t_cas / t_gen:.2f} x generation)  {cas.n_rearranged} sites, "
          f"depth reach {cas.depth_reach}, compressive={cas.compressive}")

    from isostat.packing.gravity import generate_packing
    from isostat.packing.instability import perturb_packing

    generate_packing(20, stiffness=1e4, seed=0)
    perturb_packing(generate_packing(20, stiffness=1e4, seed=0), "weight", 1e-3)
    for k_stiff in (1e5, 1e6):
        t = time.perf_counter()
        p = generate_packing(N, stiffness=k_stiff, seed=1)
        t_p = time.perf_counter() - t
        t = time.perf_counter()
        r = perturb_packing(p, "weight", 1e-3)
        t_r = time.perf_counter() - t
        print(f"packing perturbation N={N} k={k_stiff:.0e}: {t_r:7.2f} s (packing itself "
              f"{t_p:.2f} s)  opened={r.contacts_opened} formed={r.contacts_formed} "
              f"reach={r.perturbation_reach:.2f} amplification={r.amplification:.3g} "
              f"residual={r.residual_after:.1e} (tol {r.force_tol:.0e}) "
              f"null_changed={r.null_changed}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
