"""Benchmark: ``isostat analyze FILE --forces PAIRS --check --stress --chains --json`` at scale.

Builds its own inputs (issue 29 item 8): generating isostat gravity piles of 10^4–10^5
grains takes too long for a benchmark, so each size gets a **synthetic** packing — a
slightly polydisperse triangular arrangement (diameters ``(1 + OVERLAP) (1 ± POLY)``,
periodic in x, bottom row on the floor) whose neighbours overlap a little, written as a
LAMMPS ``dump custom`` atom file plus a ``dump local`` pair file (``c_1[1] c_1[2] c_2[1]``)
with forces ``k × overlap``.  It is **not in force balance** (the force-balance checks
fail, by design): it is only for timing.  With ``--lammps N`` a real pile made by LAMMPS
(:func:`isostat.packing.lammps.generate_packing_lammps`, ``dump=``) is timed too (k = 1e3: about 2 min for N = 10^4 on one core here).

For each input it prints the wall time and peak RSS of the whole command (``/usr/bin/time
-v`` when present, else wall time only) and the JSON ``seconds`` (read to the end of the
analysis, without interpreter start-up and JSON output)::

    python benchmarks/bench_analyze.py                       # --sizes 10000,100000
    python benchmarks/bench_analyze.py --sizes 10000 --lammps 10000
    python benchmarks/bench_analyze.py --sizes 10000 --profile   # cProfile, top 25

The command runs in a subprocess with this interpreter (``python -m isostat.cli``), so
the isostat on ``PYTHONPATH`` is the one timed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: Base overlap of neighbouring grains (mean diameters) and the diameter spread.
OVERLAP = 0.03
POLY = 0.01
#: Contact stiffness of the synthetic forces (file units).
STIFFNESS = 1e3


def _columns(n: int) -> int:
    """Grains per row: the divisor of n nearest 1.6 sqrt(n) (a wide, flat pile)."""
    target = 1.6 * math.sqrt(n)
    divisors = [m for m in range(2, n + 1) if n % m == 0 and n // m >= 2]
    return min(divisors, key=lambda m: abs(m - target))


def synthetic_packing(n: int, out: Path, seed: int = 0) -> tuple[Path, Path]:
    """Write ``tri{n}.dump`` (atoms) and ``tri{n}.pairs`` (pair forces); see the module."""
    m = _columns(n)
    rows = n // m
    rng = np.random.default_rng(seed)
    d = (1.0 + OVERLAP) * (1.0 + POLY * rng.uniform(-1.0, 1.0, n))
    r_idx, c_idx = np.divmod(np.arange(n), m)
    h = math.sqrt(3.0) / 2.0
    x = c_idx + 0.5 * (r_idx % 2)
    y = 0.5 - 0.5 * OVERLAP + h * r_idx
    width = float(m)
    # nearest neighbours of the triangular lattice: right, and the two in the row above
    g = np.arange(n)
    right = r_idx * m + (c_idx + 1) % m
    up = r_idx + 1 < rows
    shift = r_idx % 2  # odd rows sit half a spacing to the right
    ul = (r_idx + 1) * m + (c_idx - 1 + shift) % m
    ur = (r_idx + 1) * m + (c_idx + shift) % m
    i = np.concatenate([g, g[up], g[up]])
    j = np.concatenate([right, ul[up], ur[up]])
    dx = x[j] - x[i]
    dx -= width * np.round(dx / width)
    dist = np.hypot(dx, y[j] - y[i])
    delta = 0.5 * (d[i] + d[j]) - dist
    assert delta.min() > 0, "the synthetic lattice must overlap everywhere"
    top = float(y.max() + 2.0)
    box = f"ITEM: BOX BOUNDS pp fm pp\n0 {width!r}\n0 {top!r}\n-0.5 0.5\n"
    atoms = out / f"tri{n}.dump"
    with open(atoms, "w") as fh:
        fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\n{box}"
                 "ITEM: ATOMS id type x y radius mass\n")
        np.savetxt(fh, np.column_stack([g + 1, np.ones(n), x, y, 0.5 * d, d * d]),
                   fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g"])
    pairs = out / f"tri{n}.pairs"
    with open(pairs, "w") as fh:
        fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n{len(i)}\n{box}"
                 "ITEM: ENTRIES c_1[1] c_1[2] c_2[1]\n")
        np.savetxt(fh, np.column_stack([i + 1, j + 1, STIFFNESS * delta]),
                   fmt=["%d", "%d", "%.17g"])
    return atoms, pairs


def lammps_pile(n: int, out: Path) -> tuple[Path, Path, float]:
    from isostat.packing.lammps import generate_packing_lammps
    t0 = time.perf_counter()
    run = generate_packing_lammps(n, stiffness=1e3, seed=1, dump=str(out / f"lammps{n}"))
    secs = time.perf_counter() - t0
    print(f"# LAMMPS pile N={n}: {secs:.1f} s, converged={run.packing.converged}", flush=True)
    return out / f"lammps{n}.dump", out / f"lammps{n}.pairs", secs


def time_analyze(atoms: Path, pairs: Path, extra=()) -> dict:
    argv = [sys.executable, "-m", "isostat.cli", "analyze", str(atoms), "--forces", str(pairs),
            "--check", "--stress", "--chains", "--json", *extra]
    timer = ["/usr/bin/time", "-v"] if os.path.exists("/usr/bin/time") else []
    t0 = time.perf_counter()
    proc = subprocess.run(timer + argv, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    return {"wall": wall, "rss_mib": int(rss.group(1)) / 1024 if rss else float("nan"),
            "seconds": rec["seconds"], "contacts": rec["contacts"],
            "checks": {c["name"]: c["verdict"] for c in rec.get("checks", [])}}


def profile(atoms: Path, pairs: Path, top: int = 25) -> None:
    import cProfile
    import pstats

    from isostat.cli import main
    prof = cProfile.Profile()
    prof.enable()
    with open(os.devnull, "w") as null:
        stdout, sys.stdout = sys.stdout, null
        try:
            main(["analyze", str(atoms), "--forces", str(pairs), "--check", "--stress",
                  "--chains", "--json"])
        finally:
            sys.stdout = stdout
    prof.disable()
    stats = pstats.Stats(prof)
    stats.sort_stats("cumulative").print_stats(top)
    stats.sort_stats("tottime").print_stats(top)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,100000", help="comma-separated grain counts")
    ap.add_argument("--lammps", default="", help="comma-separated sizes of LAMMPS piles too")
    ap.add_argument("--profile", action="store_true", help="cProfile each synthetic input")
    ap.add_argument("--dir", default=None, help="keep the inputs here (default: a temp dir)")
    args = ap.parse_args(argv)
    tmp = None if args.dir else tempfile.TemporaryDirectory()
    out = Path(args.dir or tmp.name)
    out.mkdir(parents=True, exist_ok=True)
    print(f"# python {sys.version.split()[0]}, {os.cpu_count()} cpus, load "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    jobs = [("synthetic", int(s)) for s in args.sizes.split(",") if s]
    jobs += [("lammps", int(s)) for s in args.lammps.split(",") if s]
    for kind, n in jobs:
        t0 = time.perf_counter()
        if kind == "synthetic":
            atoms, pairs = synthetic_packing(n, out)
            made = time.perf_counter() - t0
        else:
            atoms, pairs, made = lammps_pile(n, out)
        r = time_analyze(atoms, pairs)
        fails = [k for k, v in r["checks"].items() if v == "no"]
        print(f"{kind:9s} N={n:7d} contacts={r['contacts']:7d}  input {made:6.1f} s  "
              f"analyze wall {r['wall']:7.2f} s  json seconds {r['seconds']:7.2f}  "
              f"peak RSS {r['rss_mib']:7.0f} MiB  failing checks: {','.join(fails) or '-'}",
              flush=True)
        if args.profile and kind == "synthetic":
            profile(atoms, pairs)
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
