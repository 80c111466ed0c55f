"""The θ(h) study of issue 26 (parts 3–4): θ(h), the weight at δy = 0, δ_M(h) and ρ, one table.

Runs :func:`isostat.lattice.scaling.theta_study` on ``W = H = max h + 2`` and prints, side by
side for every height: θ with its bootstrap error over realisations and its window
systematic, the fit's own (Poisson) error, the zero weight over all realisations and over
those whose row moves, ``log10 δ_M(h)``, the local ρ (this height and the next) and
``(1 − θ)·h``; then ρ at fixed δy (bootstrap error, window systematic), ρ of the amplitude,
the wall time, the peak RSS and the load average before and after.

Usage::

    python benchmarks/bench_theta_study.py                              # h <= 4000, 100 realisations
    python benchmarks/bench_theta_study.py --heights 1000,...,30000 --samples 10 --workers 2
    python benchmarks/bench_theta_study.py --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import time

from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice.scaling import theta_study

DEFAULT_HEIGHTS = "50,100,200,300,400,600,800,1000,1500,2000,3000,4000"


def _f(x, d=4):
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{d}f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--heights", default=DEFAULT_HEIGHTS)
    p.add_argument("--samples", type=int, default=100)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--json", metavar="PATH", help="also write the numbers as JSON")
    args = p.parse_args()
    heights = [int(h) for h in args.heights.split(",")]
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    opts = (EnsembleOptions(executor="serial", progress=False) if args.workers == 1 else
            EnsembleOptions(workers=args.workers, progress=False))
    s = theta_study(heights, samples=args.samples, seed=args.seed, options=opts)
    seconds = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20
    load1 = os.getloadavg()
    print(f"theta_study: W = H = {s.width}, {s.samples} realisations, seed {s.seed}: "
          f"{seconds:.1f} s, peak RSS {rss:.2f} GiB (this process), load average "
          f"{load0[0]:.2f} -> {load1[0]:.2f}")
    print(f"{'h':>7} {'theta':>8} {'boot':>7} {'window':>7} {'poisson':>7} {'zero_w':>7} "
          f"{'±':>6} {'zero_mov':>8} {'±':>6} {'lg dM':>8} {'±':>5} {'rho_loc':>7} {'±':>6} "
          f"{'(1-θ)h':>7}")
    rows = []
    for q in s.heights:
        one_minus = (1 - q.theta) * q.height if math.isfinite(q.theta) else math.nan
        print(f"{q.height:7d} {_f(q.theta):>8} {_f(q.theta_err):>7} {_f(q.theta_window_syst):>7} "
              f"{_f(q.theta_fit_err):>7} {_f(q.zero_weight):>7} {_f(q.zero_weight_err):>6} "
              f"{_f(q.zero_weight_moving):>8} {_f(q.zero_weight_moving_err):>6} "
              f"{_f(q.log10_cutoff, 2):>8} {_f(q.log10_cutoff_err, 2):>5} "
              f"{_f(q.rho_local, 3):>7} {_f(q.rho_local_err, 3):>6} {_f(one_minus, 1):>7}")
        rows.append({k: v for k, v in q.__dict__.items()
                     if k not in ("log10_centre", "log10_density")})
    print(f"rho (P_h at fixed dy, heights {', '.join(map(str, s.rho_heights))}; "
          f"{s.rho_decades} decades) = {_f(s.rho, 3)} ± {_f(s.rho_err, 3)} (bootstrap) "
          f"± {_f(s.rho_window_syst, 3)} (window)")
    print(f"rho of the amplitude A_h of P_h = A_h dy^-theta_h = {_f(s.rho_prefactor, 3)} ± "
          f"{_f(s.rho_prefactor_err, 3)}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"width": s.width, "samples": s.samples, "seed": s.seed,
                       "seconds": seconds, "load": [load0[0], load1[0]], "rho": s.rho,
                       "rho_err": s.rho_err, "rho_window_syst": s.rho_window_syst,
                       "rho_prefactor": s.rho_prefactor, "rho_prefactor_err": s.rho_prefactor_err,
                       "rho_heights": list(s.rho_heights), "heights": rows}, fh, indent=1,
                      default=lambda o: None if isinstance(o, float) and not math.isfinite(o)
                      else o)


if __name__ == "__main__":
    main()
