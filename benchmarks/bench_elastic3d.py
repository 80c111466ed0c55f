"""The 3D elastic solve of the body-centred pile (issue 28 part 5): time per back-end, peak RSS.

For each size ``W = H`` (default 40 and 80) one pile is generated at ``O_v`` (default 0.05, seed
1) with :func:`isostat.lattice3d.network.generate_pile`, turned into its 3D bar-joint framework
and solved for the perturbation of model §9 (site ``(W//2, W//2, 1)`` lifted by 1) with every
back-end asked for (``cholmod``, ``pardiso``, ``cholespy``, ``superlu``: ``method="direct"``;
``pcg``, ``cg``: the Krylov methods).  Each (size, back-end) runs in a fresh child process, so
that its peak RSS (``ru_maxrss``) is its own; a run whose estimated memory exceeds
``--max-gib`` is skipped with the estimate printed (the direct factor of a 3D lattice grows like
``n^(4/3)``: :func:`isostat.elastic.direct.estimated_factor_bytes`).  Printed per run: DOFs,
seconds (generation + framework, the solve: wall), the child's CPU seconds (all of it,
imports included), iterations, residual, forward-error estimate,
trusted, peak RSS, and the load average beside it.  Back-ends that are not installed are
reported as such.

    python benchmarks/bench_elastic3d.py                       # 40 and 80, default back-ends
    python benchmarks/bench_elastic3d.py --sizes 40 --backends cholmod,pcg --max-gib 3
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

DIRECT = ("cholmod", "pardiso", "cholespy", "superlu")
KRYLOV = ("pcg", "cg")


def child(width: int, ov: float, seed: int, backend: str, time_limit: float) -> None:
    from isostat.elastic.system import solve_elastic
    from isostat.lattice3d.elastic import boundary_shift
    from isostat.lattice3d.network import generate_pile, to_framework

    t0 = time.perf_counter()
    pile = generate_pile(width, width, ov=ov, seed=seed)
    fw = to_framework(pile)
    ub = boundary_shift(pile.lattice)
    t1 = time.perf_counter()
    if backend in DIRECT:
        sol = solve_elastic(fw, boundary_displacement=ub, method="direct", backend=backend)
    else:
        sol = solve_elastic(fw, boundary_displacement=ub, method=backend, time_limit=time_limit)
    t2 = time.perf_counter()
    dz2 = float((sol.displacements[2 * width * width:, 2] ** 2).sum())
    print(json.dumps({
        "W": width, "backend": backend, "method": sol.method, "n_dof": sol.n_dof,
        "n_overconstrained": pile.n_overconstrained, "setup_s": t1 - t0, "solve_s": t2 - t1,
        "iterations": sol.iterations, "residual": sol.residual,
        "forward_error": sol.forward_error, "trusted": sol.trusted, "reason": sol.reason,
        "Dz": dz2, "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "cpu_s": (lambda u: u.ru_utime + u.ru_stime)(resource.getrusage(resource.RUSAGE_SELF)),
    }))


def estimated_gib(width: int, backend: str) -> float:
    from isostat.lattice3d.elastic import estimated_elastic_resources

    solver = "direct" if backend in DIRECT else backend
    return estimated_elastic_resources(width, width, ov=0.05, solver=solver).bytes / 2**30


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="40,80", help="comma-separated W = H (default 40,80)")
    ap.add_argument("--ov", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backends", default="cholmod,pardiso,superlu,pcg,cg")
    ap.add_argument("--max-gib", type=float, default=3.0,
                    help="skip runs estimated above this many GiB (default 3)")
    ap.add_argument("--time-limit", type=float, default=900.0,
                    help="wall-time cap of each Krylov solve (s); each child is also killed "
                         "after 3x this")
    ap.add_argument("--child", nargs=2, metavar=("W", "BACKEND"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(int(args.child[0]), args.ov, args.seed, args.child[1], args.time_limit)
        return 0
    from isostat.elastic.solvers import available_direct_backends

    have = set(available_direct_backends()) | set(KRYLOV)
    sizes = [int(s) for s in args.sizes.split(",")]
    backends = args.backends.split(",")
    print(f"# bench_elastic3d: O_v = {args.ov}, seed {args.seed}, W = H in {sizes}; "
          f"cpus {os.cpu_count()}, max {args.max_gib:g} GiB per run")
    print(f"{'W':>4} {'backend':>9} {'n_dof':>9} {'setup s':>8} {'solve s':>9} {'cpu s':>8} "
          f"{'iters':>6} "
          f"{'residual':>9} {'fwd err':>9} {'trusted':>7} {'peak MiB':>9} {'est GiB':>8} "
          f"{'load':>5}  note")
    for W in sizes:
        for b in backends:
            est = estimated_gib(W, b)
            load = os.getloadavg()[0]
            if b not in have:
                print(f"{W:>4} {b:>9}  not installed here")
                continue
            if est > args.max_gib:
                print(f"{W:>4} {b:>9} {'':>9} {'':>8} {'':>9} {'':>8} {'':>6} {'':>9} {'':>9} "
                      f"{'':>7} "
                      f"{'':>9} {est:8.2f} {load:5.1f}  skipped: estimated {est:.2f} GiB > "
                      f"--max-gib {args.max_gib:g}")
                continue
            cmd = [sys.executable, __file__, "--child", str(W), b, "--ov", str(args.ov),
                   "--seed", str(args.seed), "--time-limit", str(args.time_limit)]
            try:
                out = subprocess.run(cmd, capture_output=True, text=True,
                                     timeout=3 * args.time_limit + 600)
            except subprocess.TimeoutExpired:
                print(f"{W:>4} {b:>9}  killed after {3 * args.time_limit + 600:.0f} s")
                continue
            if out.returncode != 0:
                tail = (out.stderr.strip().splitlines() or ["?"])[-1]
                print(f"{W:>4} {b:>9}  failed (exit {out.returncode}): {tail}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            note = "" if r["trusted"] else r["reason"][:70]
            print(f"{W:>4} {b:>9} {r['n_dof']:>9} {r['setup_s']:8.2f} {r['solve_s']:9.2f} "
                  f"{r['cpu_s']:8.1f} "
                  f"{r['iterations']:>6} {r['residual']:9.1e} {r['forward_error']:9.1e} "
                  f"{str(r['trusted']):>7} {r['peak_rss_mib']:9.0f} {est:8.2f} "
                  f"{os.getloadavg()[0]:5.1f}  {note}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
