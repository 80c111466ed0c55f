"""Where the CPU seconds of one ``isostat packing --protocol isotropic`` command go (issue 24):
the ladder's FIRE stages, the final stage (FIRE or L-BFGS; "L-BFGS stages" also holds the
last decade's intermediate stages of the default path), and the record (contacts, rigidity,
moduli), by wrapping the kernels of the library's own run inside the CLI's ``main``.

Usage: python benchmarks/bench_isotropic_split.py --grains 16384 --seed 1 [--minimiser lbfgs]
       [--save-start FILE.npz]   (also the final stage's starting state, for experiments)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import time

import numpy as np

from isostat import cli
from isostat.packing import isotropic as iso


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pressure", type=float, default=1e-5)
    ap.add_argument("--minimiser", default="fire")
    ap.add_argument("--save-start", default="")
    args = ap.parse_args()
    cpu = {"ladder FIRE": 0.0, "final FIRE": 0.0, "L-BFGS stages": 0.0}
    count = {"ladder FIRE": 0, "final FIRE": 0, "L-BFGS stages": 0}
    fire, lbfgs = iso._kern.fire_barostat, iso._kern.lbfgs_compact_barostat
    saved = [False]

    def fire_wrapped(s, box, radii, masses, k, alpha, q, *rest):
        key = "final FIRE" if q == args.pressure else "ladder FIRE"
        if key == "final FIRE" and args.save_start and not saved[0]:
            np.savez(args.save_start, s=s, box=box, radii=radii, masses=masses)
            saved[0] = True
        c0 = time.process_time()
        out = fire(s, box, radii, masses, k, alpha, q, *rest)
        cpu[key] += time.process_time() - c0
        count[key] += out[1]
        return out

    def lbfgs_wrapped(*a):
        c0 = time.process_time()
        out = lbfgs(*a)
        cpu["L-BFGS stages"] += time.process_time() - c0
        count["L-BFGS stages"] += out[0]
        return out

    if args.save_start and args.minimiser == "lbfgs":
        # the final stage's start is the state L-BFGS is handed
        def stage(s, box, radii, *rest):
            if not saved[0]:
                np.savez(args.save_start, s=s, box=box, radii=radii)
                saved[0] = True
            return real_stage(s, box, radii, *rest)
        real_stage = iso._lbfgs_stage
        iso._lbfgs_stage = stage
    iso._kern.fire_barostat, iso._kern.lbfgs_compact_barostat = fire_wrapped, lbfgs_wrapped
    argv = ["packing", "--protocol", "isotropic", "--grains", str(args.grains), "--pressure",
            str(args.pressure), "--seed", str(args.seed), "--json"]
    if args.minimiser != "fire":
        argv += ["--minimiser", args.minimiser]
    out = io.StringIO()
    c0, w0 = time.process_time(), time.perf_counter()
    with contextlib.redirect_stdout(out):
        rc = cli.main(argv)
    total, wall = time.process_time() - c0, time.perf_counter() - w0
    rec = json.loads(out.getvalue())
    rest = total - sum(cpu.values())
    print(f"N = {args.grains} seed {args.seed} minimiser {args.minimiser}: rc {rc}, converged "
          f"{rec['converged']}, steps {rec['steps']}, force evaluations "
          f"{rec['force_evaluations']}; CPU {total:.1f} s, wall {wall:.1f} s, load "
          f"{os.getloadavg()[0]:.2f}")
    for key, sec in cpu.items():
        print(f"  {key:13s} {sec:8.1f} CPU s ({100 * sec / total:5.1f} %), "
              f"{count[key]:8d} evaluations"
              + (f", {1e9 * sec / count[key] / args.grains:.1f} ns/grain each"
                 if count[key] else ""))
    print(f"  {'rest':13s} {rest:8.1f} CPU s ({100 * rest / total:5.1f} %): setup, record "
          f"(contacts, rigidity, moduli), JSON")


if __name__ == "__main__":
    main()
