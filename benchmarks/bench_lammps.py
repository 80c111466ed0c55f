"""Benchmark: the LAMMPS engine against isostat's own relaxation, side by side.

For each N (default 5000) and stiffness, relaxes the same initial state (same
seed) with :func:`isostat.packing.lammps.generate_packing_lammps` (damped granular
dynamics in LAMMPS) and with :func:`isostat.packing.gravity.generate_packing` (FIRE +
Newton), and prints wall time, steps, ns per grain per step, the residual and
the contact statistics of both, and the time ratio.  Run it under MPI to time
the parallel route (only rank 0 prints; the isostat run is skipped):

    python benchmarks/bench_lammps.py                  # N = 5000, k = 1e5
    python benchmarks/bench_lammps.py 5000 1e5 1e-4    # N, k, force tolerance
    mpirun -np 2 python benchmarks/bench_lammps.py 5000 1e5 --lammps-only
    python benchmarks/bench_lammps.py --sweep 100 8    # the cross-check table of docs/lammps.rst

``--sweep N SEEDS`` prints, for k = 1e2 … 1e6, the seed mean ± standard error of the excess
contact number and the rattler fraction of both engines (same seeds, same initial states).
"""

from __future__ import annotations

import os
import platform
import sys
import time

from isostat.packing.contacts import count_contacts
from isostat.packing.gravity import DEFAULT_FORCE_TOL, generate_packing
from isostat.packing.lammps import generate_packing_lammps
from isostat.packing.analysis import analyze_packing


def _line(tag, p, seconds):
    a = analyze_packing(p)
    c = a.count
    per = seconds / max(p.steps, 1) / p.n_grains * 1e9
    return (f"{tag:8s} N={p.n_grains} k={p.stiffness:.0e}  {seconds:8.2f} s  steps={p.steps:8d} "
            f"{per:7.1f} ns/grain/step  residual={p.max_force_residual:.2e} "
            f"(tol {p.force_tol:.0e}, converged={p.converged})  contacts={c.contacts} "
            f"maxwell={c.maxwell_count} excess={c.excess_contacts} rattlers={c.n_rattlers} "
            f"redundant={a.redundant_bonds} isostatic={a.isostatic}")


def sweep(n: int, seeds: int, tol: float = DEFAULT_FORCE_TOL) -> None:
    import numpy as np

    def stat(values):
        v = np.asarray(values, dtype=float)
        return f"{v.mean():6.2f} ± {v.std(ddof=1) / np.sqrt(len(v)):.2f}"

    print(f"# N={n}, {seeds} seeds, tol={tol:g}; load average {os.getloadavg()[0]:.1f}")
    for k in (1e2, 1e3, 1e4, 1e5, 1e6):
        rows = {"lammps": ([], [], 0.0), "isostat": ([], [], 0.0)}
        for s in range(seeds):
            for tag in rows:
                t0 = time.perf_counter()
                p = (generate_packing_lammps(n, stiffness=k, seed=s, force_tol=tol).packing
                     if tag == "lammps" else generate_packing(n, stiffness=k, seed=s,
                                                              force_tol=tol))
                dt = time.perf_counter() - t0
                c = count_contacts(p)
                ex, rat, secs = rows[tag]
                ex.append(c.excess_contacts)
                rat.append(c.n_rattlers / n)
                rows[tag] = (ex, rat, secs + dt)
        print(f"k={k:.0e}  " + "  |  ".join(
            f"{tag}: excess {stat(ex)}  rattlers {stat(rat)}  ({secs:.1f} s)"
            for tag, (ex, rat, secs) in rows.items()), flush=True)


def main(argv: list[str]) -> int:
    if argv[:1] == ["--sweep"]:
        sweep(int(argv[1]) if len(argv) > 1 else 100, int(argv[2]) if len(argv) > 2 else 8)
        return 0
    lammps_only = "--lammps-only" in argv
    argv = [a for a in argv if a != "--lammps-only"]
    n = int(argv[0]) if argv else 5000
    k = float(argv[1]) if len(argv) > 1 else 1e5
    tol = float(argv[2]) if len(argv) > 2 else DEFAULT_FORCE_TOL
    t0 = time.perf_counter()
    run = generate_packing_lammps(n, stiffness=k, seed=1, force_tol=tol)
    t_lammps = time.perf_counter() - t0
    if run.rank != 0:
        return 0
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} (shared machine: timings scale with load); "
          f"LAMMPS {run.version} on {run.ranks} MPI rank(s)", flush=True)
    print(_line("lammps", run.packing, t_lammps), flush=True)
    print(f"#        LAMMPS' own residual {run.lammps_residual:.3e}, stages "
          f"{list(run.packing.stage_steps)}", flush=True)
    if lammps_only:
        return 0
    generate_packing(20, stiffness=1e4, seed=0)  # compile / load the numba cache
    t0 = time.perf_counter()
    own = generate_packing(n, stiffness=k, seed=1, force_tol=tol)
    t_own = time.perf_counter() - t0
    print(_line("isostat", own, t_own), flush=True)
    print(f"# time ratio lammps / isostat = {t_lammps / t_own:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
