"""Benchmark of isotropic packings (issues 18, 24): the command line's wall time at p = 1e-5 from a
random state, 50:50 bidisperse 1:1.4, harmonic contacts, default tolerances (max |F| <= 1e-6 p d,
|P - p| <= 1e-6 p), i.e. ``isostat packing --protocol isotropic --grains N --pressure 1e-5
--seed S --json``.

Prints, per N and seed, one row per engine: CLI wall time (median of ``--repeats`` whole
processes, start-up, rigidity and moduli included), the seconds the record itself reports,
FIRE steps, max|F|/(p d), |P - p|/p, φ and Δz; with ``--baseline SRC`` the same command on
another checkout (``PYTHONPATH=SRC``, e.g. a worktree of the old code) side by side, and the
ratio of wall times.  Targets (issue 24): N = 1000 <= 4 s, 4096 <= 20 s, 16384 <= 120 s.

Usage: python benchmarks/bench_isotropic.py [--sizes 1000,4096] [--seeds 1] [--repeats 3]
       [--baseline /path/to/old/src]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

TARGET_SECONDS = {1000: 4.0, 4096: 20.0, 16384: 120.0}


def isostat_cli(n: int, seed: int, pressure: float, src: str | None = None,
                repeats: int = 1) -> dict:
    """One engine: ``isostat packing --protocol isotropic`` as a whole process (its record and
    the median wall time of ``repeats`` runs); ``src`` puts another checkout first on the path."""
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src
    cmd = [sys.executable, "-m", "isostat.cli", "packing", "--protocol", "isotropic",
           "--grains", str(n), "--pressure", repr(pressure), "--seed", str(seed), "--json"]
    walls, record = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        walls.append(time.perf_counter() - t0)
        record = json.loads(out.stdout)
    return {"wall": statistics.median(walls), "walls": walls, **record}


def _row(name: str, r: dict) -> str:
    return (f"  {name:8s} wall {r['wall']:8.2f} s (runs {', '.join(f'{w:.2f}' for w in r['walls'])})"
            f"  record {r['seconds']:7.2f} s  steps {r['steps']:8d}  "
            f"max|F|/(p d) {r['max_force_residual'] / r['pressure']:.2g}  "
            f"|P-p|/p {r['pressure_residual']:.2g}  phi {r['packing_fraction']:.5f}  "
            f"dz {r['excess_coordination']:.4f}  converged={r['converged']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,4096")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--pressure", type=float, default=1e-5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", default=None, help="src/ of another checkout (the old code)")
    args = ap.parse_args()
    print(f"# {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} (timings scale with "
          f"load); python {sys.version.split()[0]}")
    isostat_cli(16, 0, 1e-2)                      # compile / load the numba cache
    if args.baseline:
        isostat_cli(16, 0, 1e-2, args.baseline)
    for n in [int(s) for s in args.sizes.split(",")]:
        for seed in [int(s) for s in args.seeds.split(",")]:
            print(f"N = {n}  seed = {seed}  p = {args.pressure:g}", flush=True)
            new = isostat_cli(n, seed, args.pressure, repeats=args.repeats)
            print(_row("isostat", new), flush=True)
            if args.baseline:
                old = isostat_cli(n, seed, args.pressure, args.baseline, repeats=args.repeats)
                print(_row("baseline", old))
                print(f"  ratio wall new/old = {new['wall'] / old['wall']:.3f}, steps "
                      f"{new['steps'] / old['steps']:.3f}", flush=True)
            target = TARGET_SECONDS.get(n)
            if target is not None:
                verdict = "met" if new["wall"] <= target else "MISSED"
                print(f"# target N = {n} <= {target:.0f} s CLI wall: {verdict} "
                      f"({new['wall']:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
