"""Benchmark of the elastic solvers on lattice networks (issues #3 and #27, model §4).

W = H, O_v = 0.02 by default, the paper's boundary-shift perturbation, target relative
residual 1e-10.  Every (code, size, back-end) runs in its own subprocess, so the peak RSS
printed is that process's own.  In one process it solves ``--samples`` realisations of the
same size one after the other (seeds ``seed, seed+1, ...``, as an ensemble does) and prints
the first sample (cold: imports, compiled-kernel cache loads, library start-up) and the
median of the later ones separately, each split into its stages:

  network   generate the contact network and its framework
  assemble  K = A^T diag(k) A
  order     the geometric nested-dissection order (back-ends that take one)
  factor    symbolic analysis + numeric factorisation (inside the back-end); for the
            two-half cholmod factorisation (issue 27, 2D from ``SPLIT_MIN_DOF``) also the
            halves' orders, which it computes in its threads
  solve     the whole solve_elastic call: assembly reused, the ordering, the factorisation,
            the solve, one step of iterative refinement, the residual and forward-error checks

``--baseline DIR`` runs the same cases with the package under ``DIR/src`` too (e.g. a
worktree of the old code), side by side in the same call, and prints the paired ratios
new / old of the solve time, the CPU time and the peak RSS; ``--busy N`` keeps N extra
processes spinning on the CPU during every case (a busy core).  ``--backends`` takes
``direct`` back-ends (``cholmod``, ``pardiso``, ``cholespy``, ``superlu``, ``auto``) and the
Krylov methods ``cg``/``pcg``.  A case that needs more memory than is free is skipped with a
note (a 2000² direct solve needs ~12 GB).

Usage::

    python benchmarks/bench_elasticity.py --sizes 500,1000 --backends cholmod,pardiso,cholespy
    python benchmarks/bench_elasticity.py --sizes 1000 --baseline ../base --busy 1
    python benchmarks/bench_elasticity.py --sizes 2000 --backends cholmod --samples 2
    python benchmarks/bench_elasticity.py --sizes 500,1000,2000 --backends cholmod \
        --baseline ../base --samples 3          # issue 27: before / after, side by side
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


def run_case(width: int, backend: str, ov: float, seed: int, rtol: float, samples: int,
             cg_time_limit: float) -> dict:
    from isostat.elastic import direct
    from isostat.elastic.system import assemble, solve_elastic
    from isostat.lattice.network import generate_network
    from isostat.lattice.perturbation import default_perturbation
    from isostat.lattice.solve import perturbation_arrays

    stage = {"order": 0.0, "factor": 0.0}
    if hasattr(direct, "nested_dissection_order"):
        # time the stages inside solve_elastic by wrapping the module-level functions
        # (the order: fill_reducing_order since issue 27's CAMD hybrid, before it
        # nested_dissection_order)
        import isostat.elastic.system as system_mod

        order_name = ("fill_reducing_order" if hasattr(system_mod, "fill_reducing_order")
                      else "nested_dissection_order")
        nd, fac = getattr(system_mod, order_name), system_mod._factorize

        def timed_nd(*a, **k):
            t = time.perf_counter()
            try:
                return nd(*a, **k)
            finally:
                stage["order"] += time.perf_counter() - t

        def timed_factorize(*a, **k):
            t = time.perf_counter()
            try:
                return fac(*a, **k)
            finally:
                stage["factor"] += time.perf_counter() - t

        setattr(system_mod, order_name, timed_nd)
        system_mod._factorize = timed_factorize
        if hasattr(system_mod, "split_factorize"):
            # the two-half factorisation orders its halves inside: counted as "factor"
            sf = system_mod.split_factorize

            def timed_split(*a, **k):
                t = time.perf_counter()
                try:
                    return sf(*a, **k)
                finally:
                    stage["factor"] += time.perf_counter() - t

            system_mod.split_factorize = timed_split
    if backend in ("cg", "pcg"):
        method, kw = backend, {"time_limit": cg_time_limit}
    else:
        method, kw = "direct", {"backend": backend}
    recs = []
    for k in range(samples):
        stage["order"] = stage["factor"] = 0.0
        c0 = _cpu()
        t = time.perf_counter()
        net = generate_network(width, width, ov=ov, seed=seed + k)
        fw = net.framework()
        t_net = time.perf_counter() - t
        t = time.perf_counter()
        system = assemble(fw)
        t_asm = time.perf_counter() - t
        ub, _ = perturbation_arrays(net, default_perturbation(width))
        t = time.perf_counter()
        sol = solve_elastic(fw, boundary_displacement=ub, method=method, rtol=rtol,
                            system=system, **kw)
        t_solve = time.perf_counter() - t
        recs.append({"cpu_s": _cpu() - c0, "network_s": t_net, "assemble_s": t_asm,
                     "order_s": stage["order"],
                     "factor_s": stage["factor"], "solve_s": t_solve,
                     "residual": sol.residual, "forward_error": sol.forward_error,
                     "trusted": bool(sol.trusted), "reason": sol.reason,
                     "method": sol.method})
        del net, fw, system, sol
    return {"width": width, "n_dof": 2 * width * (width - 2), "samples": recs,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2}


def _cpu() -> float:
    """CPU seconds of this process, all its threads (robust where the wall clock is not)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _available_gb() -> float:
    with open("/proc/meminfo") as fh:
        for line in fh:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) / 1024**2
    return float("inf")


def _needed_gb(width: int, backend: str) -> float:
    """Peak RSS to expect, with margin (measured at 2000²: cholmod 11.2 GiB, pardiso 11.5 GB;
    about 1.5 kB per DOF, network and framework included)."""
    n = 2 * width * width
    per_dof = {"superlu": 3000.0, "cg": 400.0, "pcg": 800.0}.get(backend, 1500.0)
    return 0.5 + 1.1 * per_dof * n / 2**30


def _print_ratios(w: int, backend: str, new: dict, old: dict) -> None:
    """new / old, first sample and the median of the later ones (same process kind, same
    seeds, run back to back: the ratios are paired)."""
    def pick(r, later):
        rows = r["samples"][1:] if later else r["samples"][:1]
        return {k: statistics.median(s[k] for s in rows) for k in ("solve_s", "cpu_s")}

    parts = []
    for later in (False, True):
        if later and len(new["samples"]) < 2:
            continue
        a, b = pick(new, later), pick(old, later)
        tag = "later" if later else "first"
        parts.append(f"{tag}: solve {a['solve_s'] / b['solve_s']:.2f}, "
                     f"cpu {a['cpu_s'] / b['cpu_s']:.2f}")
    parts.append(f"peak RSS {new['peak_rss_gb'] / old['peak_rss_gb']:.2f}")
    print(f"{'':>4} {w:>5} {backend:>16} ratio new/old  " + "; ".join(parts)
          + f"  (load {os.getloadavg()[0]:.2f})", flush=True)


def _spin():  # pragma: no cover - a busy core for the "busy" runs
    while True:
        pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="500,1000", help="comma-separated W (= H)")
    ap.add_argument("--backends", default="cholmod,pardiso,cholespy",
                    help="comma-separated direct back-ends and/or cg, pcg")
    ap.add_argument("--ov", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--samples", type=int, default=3,
                    help="realisations per process (first = cold, the rest = later samples)")
    ap.add_argument("--baseline", default=None,
                    help="a checkout of the old code (DIR/src on PYTHONPATH), run side by side")
    ap.add_argument("--busy", type=int, default=0, help="extra spinning processes")
    ap.add_argument("--cg-time-limit", type=float, default=600.0)
    ap.add_argument("--case", nargs=2, metavar=("W", "BACKEND"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        rec = run_case(int(args.case[0]), args.case[1], args.ov, args.seed, args.rtol,
                       args.samples, args.cg_time_limit)
        print("RESULT " + json.dumps(rec))
        return 0
    sizes = [int(s) for s in args.sizes.split(",") if s]
    if args.samples < 1:
        ap.error("--samples must be >= 1")
    backends = [b for b in args.backends.split(",") if b]
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    codes = [("new", os.path.join(here, "src"))]
    if args.baseline:
        codes.append(("old", os.path.join(os.path.abspath(args.baseline), "src")))
    print(f"# bench_elasticity: W=H in {sizes}, O_v={args.ov}, seeds {args.seed}.."
          f"{args.seed + args.samples - 1}, rtol={args.rtol:g}, busy={args.busy}, "
          f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    print(f"{'code':>4} {'W':>5} {'backend':>16} {'n_dof':>9} {'sample':>6} {'network':>8} "
          f"{'assemble':>8} {'order':>6} {'factor':>7} {'solve':>7} {'residual':>8} "
          f"{'fwd_err':>8} {'trusted':>7} {'RSS_GB':>6} {'cpu_s':>7}")
    spinners = []
    try:
        if args.busy:
            import multiprocessing as mp
            spinners = [mp.Process(target=_spin, daemon=True) for _ in range(args.busy)]
            for p in spinners:
                p.start()
        for w in sizes:
            for b in backends:
                got = {}
                for code, src in codes:
                    need, have = _needed_gb(w, b), _available_gb()
                    if need > have:
                        print(f"{code:>4} {w:>5} {b:>16} skipped: needs ~{need:.1f} GB, "
                              f"{have:.1f} GB available")
                        continue
                    env = dict(os.environ, PYTHONPATH=src)
                    cmd = [sys.executable, os.path.abspath(__file__), "--case", str(w), b,
                           "--ov", str(args.ov), "--seed", str(args.seed), "--rtol",
                           str(args.rtol), "--samples", str(args.samples),
                           "--cg-time-limit", str(args.cg_time_limit)]
                    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
                    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")]
                    if out.returncode or not line:
                        print(f"{code:>4} {w:>5} {b:>16} FAILED rc={out.returncode}: "
                              f"{out.stderr[-400:]}")
                        continue
                    r = json.loads(line[0][7:])
                    got[code] = r
                    rows = [("first", r["samples"][0])]
                    if len(r["samples"]) > 1:
                        later = r["samples"][1:]
                        med = {k: statistics.median(s[k] for s in later)
                               for k in ("network_s", "assemble_s", "order_s", "factor_s",
                                         "solve_s", "residual", "forward_error", "cpu_s")}
                        med.update(trusted=all(s["trusted"] for s in later),
                                   method=later[0]["method"])
                        rows.append((f"later{len(later)}", med))
                    for name, s in rows:
                        print(f"{code:>4} {w:>5} {s['method']:>16} {r['n_dof']:>9} {name:>6} "
                              f"{s['network_s']:>8.2f} {s['assemble_s']:>8.2f} "
                              f"{s['order_s']:>6.2f} {s['factor_s']:>7.2f} {s['solve_s']:>7.2f} "
                              f"{s['residual']:>8.1e} {s['forward_error']:>8.1e} "
                              f"{str(s['trusted']):>7} {r['peak_rss_gb']:>6.2f} {s['cpu_s']:>7.1f}",
                              flush=True)
                if len(got) == 2:
                    _print_ratios(w, b, got["new"], got["old"])
    finally:
        for p in spinners:
            p.terminate()
    return 0


if __name__ == "__main__":
    sys.exit(main())
