"""Benchmark of the elastic solvers on lattice networks (issue #3, model §4).

W = H, O_v = 0.02 by default, the paper's boundary-shift perturbation, target
relative residual 1e-10.  Every (size, method) runs in its own subprocess so
that the peak RSS printed is that solve's own.  Prints absolute times on this
machine and the speed-up of the best method over plain CG, measured side by side.

Usage::

    python benchmarks/bench_elasticity.py                      # 1000 and 2000
    python benchmarks/bench_elasticity.py --sizes 200,400 --cg-time-limit 60   # quick
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def run_case(width: int, method: str, ov: float, seed: int, rtol: float,
             time_limit: float | None) -> dict:

    from isostat.elastic.system import assemble, solve_elastic
    from isostat.lattice.solve import perturbation_arrays
    from isostat.lattice.network import generate_network
    from isostat.lattice.perturbation import default_perturbation

    t = time.perf_counter()
    net = generate_network(width, width, ov=ov, seed=seed)
    t_gen = time.perf_counter() - t
    t = time.perf_counter()
    fw = net.framework()
    t_fw = time.perf_counter() - t
    assemble(fw)  # warm the compiled kernel's cache and the page allocator
    t = time.perf_counter()
    system = assemble(fw)
    t_asm = time.perf_counter() - t
    ub, _ = perturbation_arrays(net, default_perturbation(width))
    kw = {"time_limit": time_limit} if method in ("cg", "pcg") else {}
    t = time.perf_counter()
    sol = solve_elastic(fw, boundary_displacement=ub, method=method, rtol=rtol,
                        system=system, **kw)
    t_solve = time.perf_counter() - t
    return {
        "width": width, "method": sol.method, "n_dof": sol.n_dof, "nnz_K": int(system.K.nnz),
        "generate_s": t_gen, "framework_s": t_fw, "assemble_s": t_asm, "solve_s": t_solve,
        "iterations": sol.iterations, "residual": sol.residual,
        "forward_error": sol.forward_error, "converged": sol.converged,
        "trusted": sol.trusted, "reason": sol.reason,
        "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,2000", help="comma-separated W (= H)")
    ap.add_argument("--methods", default="direct,cg", help="comma-separated methods")
    ap.add_argument("--ov", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--cg-time-limit", type=float, default=600.0,
                    help="wall-time cap (s) of the CG/PCG runs")
    ap.add_argument("--case", nargs=2, metavar=("W", "METHOD"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        rec = run_case(int(args.case[0]), args.case[1], args.ov, args.seed, args.rtol,
                       args.cg_time_limit)
        print("RESULT " + json.dumps(rec))
        return 0
    sizes = [int(s) for s in args.sizes.split(",") if s]
    methods = [m for m in args.methods.split(",") if m]
    print(f"# bench_elasticity: W=H in {sizes}, O_v={args.ov}, seed={args.seed}, "
          f"rtol={args.rtol:g}, CG cap {args.cg_time_limit:g} s")
    print(f"{'W':>5} {'method':>15} {'n_dof':>9} {'assemble_s':>10} {'solve_s':>9} "
          f"{'iters':>7} {'residual':>9} {'fwd_err':>9} {'trusted':>7} {'RSS_GB':>7}")
    results: dict[tuple[int, str], dict] = {}
    for w in sizes:
        for m in methods:
            cmd = [sys.executable, __file__, "--case", str(w), m, "--ov", str(args.ov),
                   "--seed", str(args.seed), "--rtol", str(args.rtol),
                   "--cg-time-limit", str(args.cg_time_limit)]
            out = subprocess.run(cmd, capture_output=True, text=True)
            line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")]
            if out.returncode or not line:
                print(f"{w:>5} {m:>15} FAILED rc={out.returncode}: {out.stderr[-400:]}")
                continue
            r = json.loads(line[0][7:])
            results[(w, m)] = r
            print(f"{w:>5} {r['method']:>15} {r['n_dof']:>9} {r['assemble_s']:>10.2f} "
                  f"{r['solve_s']:>9.2f} {r['iterations']:>7} {r['residual']:>9.1e} "
                  f"{r['forward_error']:>9.1e} {str(r['trusted']):>7} {r['peak_rss_gb']:>7.2f}",
                  flush=True)
            if not r["trusted"]:
                print(f"      reason: {r['reason']}")
    for w in sizes:
        best = [r for (ww, m), r in results.items() if ww == w and m != "cg" and r["trusted"]]
        cg = results.get((w, "cg"))
        if best and cg:
            b = min(best, key=lambda r: r["solve_s"])
            if cg["converged"]:
                print(f"W={w}: speed-up of {b['method']} over plain CG: "
                      f"{cg['solve_s'] / b['solve_s']:.1f}x ({cg['iterations']} CG iterations)")
            else:
                print(f"W={w}: plain CG did not converge within {cg['solve_s']:.0f} s "
                      f"({cg['iterations']} iterations, residual {cg['residual']:.1e}); speed-up "
                      f"of {b['method']} > {cg['solve_s'] / b['solve_s']:.1f}x (lower bound)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
