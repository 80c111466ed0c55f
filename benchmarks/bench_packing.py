"""Benchmark: disk packings under gravity relaxed by the compiled FIRE minimiser.

Target (issue #7): an N = 5000 packing relaxed to the force tolerance at the
stiffest setting of the sweep (k = 1e7 w/d) in under 2 minutes; report the
time per grain per FIRE step.

Prints, for each N: wall time of ``generate_packing`` (deposition at a soft
stiffness + stiffness continuation to k), FIRE steps per stage, ns per grain
per step, the achieved residual and the contact count.  The kernels are
compiled (or loaded from the numba cache) by a warm-up run first.

Issue 24: N = 5000 at k = 1e7 <= 20 ns per grain per step (36.5 ns measured before); with
``--baseline SRC`` the same run of another checkout (``PYTHONPATH=SRC``, e.g. a worktree of
the old code) follows each row, in a fresh process, with the ratio and whether both piles
agree (contacts, residual).

Usage::

    python benchmarks/bench_packing.py            # N = 500, 2000, 5000 at k = 1e7
    python benchmarks/bench_packing.py 5000 1e7   # one size, one stiffness
    python benchmarks/bench_packing.py 5000 1e7 --baseline /path/to/old/src
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time

from isostat import packing as pk

TARGET_SECONDS = 120.0
TARGET_NS_PER_GRAIN_STEP = 20.0


def measure(n: int, k: float, seed: int = 1) -> dict:
    """One pile in this process: wall and CPU seconds, steps, ns per grain per step (wall time,
    Newton/eigen solves included), residual and contact counts."""
    t0, c0 = time.perf_counter(), time.process_time()
    p = pk.generate_packing(n, stiffness=k, seed=seed)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    c = pk.count_contacts(p)
    return {"n": n, "k": k, "seconds": seconds, "cpu": cpu, "steps": p.steps,
            "stage_steps": list(p.stage_steps), "ns": seconds / p.steps / n * 1e9,
            "residual": p.max_force_residual, "force_tol": p.force_tol,
            "converged": p.converged, "contacts": c.contacts, "maxwell": c.maxwell_count,
            "excess": c.excess_contacts, "rattlers": c.n_rattlers}


def _print(name: str, r: dict) -> None:
    print(f"{name:8s} N={r['n']:5d} k={r['k']:.0e}  {r['seconds']:8.2f} s wall ({r['cpu']:.2f} s "
          f"CPU)  steps={r['steps']:8d} (stages {r['stage_steps']})  {r['ns']:6.1f} ns/grain/step"
          f"  residual={r['residual']:.2e} (tol {r['force_tol']:.0e}, converged="
          f"{r['converged']})  contacts={r['contacts']} maxwell={r['maxwell']} "
          f"excess={r['excess']} rattlers={r['rattlers']}", flush=True)


def baseline(src: str, n: int, k: float) -> dict:
    """The same measurement by another checkout, in a fresh process."""
    code = (f"import json, sys; sys.argv = ['x']; import runpy; "
            f"m = runpy.run_path({__file__!r}); pk = m['pk']; "
            f"pk.generate_packing(20, stiffness=1e4, seed=0); "
            f"print(json.dumps(m['measure']({n}, {k})))")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": src},
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(n: int, k: float, seed: int = 1, base: str | None = None) -> dict:
    r = measure(n, k, seed)
    _print("isostat", r)
    if base:
        b = baseline(base, n, k)
        _print("baseline", b)
        same = (r["contacts"], r["excess"], r["rattlers"]) == (b["contacts"], b["excess"],
                                                               b["rattlers"])
        print(f"  ratio ns/grain/step new/old = {r['ns'] / b['ns']:.3f}, steps "
              f"{r['steps'] / b['steps']:.3f}; same contact counts: {same}", flush=True)
    return r


def main(argv: list[str]) -> int:
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: timings scale with load)")
    base = None
    if "--baseline" in argv:
        i = argv.index("--baseline")
        base = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    pk.generate_packing(20, stiffness=1e4, seed=0)  # compile / load the numba cache
    if len(argv) >= 2:
        sizes, ks = [int(argv[0])], [float(argv[1])]
    else:
        sizes, ks = [500, 2000, 5000], [1e7]
    for k in ks:
        for n in sizes:
            r = run(n, k, base=base)
            if n >= 5000:
                verdict = "met" if r["seconds"] < TARGET_SECONDS else "MISSED"
                print(f"# target N=5000 under {TARGET_SECONDS:.0f} s at k={k:.0e}: {verdict} "
                      f"({r['seconds']:.1f} s)")
                verdict = "met" if r["ns"] <= TARGET_NS_PER_GRAIN_STEP else "MISSED"
                print(f"# target N=5000 k={k:.0e} <= {TARGET_NS_PER_GRAIN_STEP:.0f} ns/grain/step: "
                      f"{verdict} ({r['ns']:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
