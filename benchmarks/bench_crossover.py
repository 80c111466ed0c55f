"""Issue 27 parts 2-3: accuracy and cost of the accurate lattice solve against the plain float64
solve, side by side in one run (``python benchmarks/bench_crossover.py [--quick]``).

Prints, per case: log10 D_y, the relative max-norm error of the plain float64 direct solve
(``solve_elastic`` on the float stiffness) and of the accurate route
(:func:`isostat.lattice.accurate.accurate_response`) against the reference — the exact
bottom-up engine at O_v = 0, the accurate route itself at O_v > 0 (checked against the exact
rational solve in ``tests/lattice/test_accurate.py``) — both trust flags, the plain solve's
forward-error estimate and the ratio true error / estimate, and the wall times.
Run ``uptime`` beside it: the machine's load changes every time.
"""

import argparse
import math
import os
import time

import numpy as np

from isostat.elastic.system import solve_elastic
from isostat.lattice.accurate import accurate_response
from isostat.lattice.exact import displacements
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import default_perturbation
from isostat.lattice.solve import perturbation_arrays


def _rel(ax, ay, bx, by):
    s = max(np.max(np.abs(bx)), np.max(np.abs(by)))
    return max(np.max(np.abs(ax - bx)), np.max(np.abs(ay - by))) / s if s > 0 else 0.0


def case(W, H, ov, seed):
    net = generate_network(W, H, ov=ov, seed=seed)
    ub, eps = perturbation_arrays(net, default_perturbation(W))
    t = time.perf_counter()
    sol = solve_elastic(net.framework(), boundary_displacement=ub, rest_length_change=eps,
                        method="direct")
    t_plain = time.perf_counter() - t
    px, py = sol.displacements[:, 0].reshape(H, W), sol.displacements[:, 1].reshape(H, W)
    t = time.perf_counter()
    acc = accurate_response(net)
    t_acc = time.perf_counter() - t
    if ov == 0:
        ex = displacements(net)
        rx, ry, ref = ex.dx, ex.dy, "exact engine"
    else:
        rx, ry, ref = acc.dx, acc.dy, "accurate"
    e_plain = _rel(px, py, rx, ry)
    e_acc = _rel(acc.dx, acc.dy, rx, ry) if ov == 0 else float("nan")
    dy2 = float(np.sum(ry[2:] ** 2))
    print(f"{ov:6.3g} {W:5d} {H:5d} {seed:4d} {math.log10(dy2) if dy2 > 0 else -math.inf:8.2f} "
          f"{e_plain:10.2e} {str(sol.trusted):>6} {sol.forward_error:10.2e} "
          f"{e_plain / sol.forward_error if sol.forward_error > 0 else math.nan:7.2g} "
          f"{e_acc:10.2e} {str(acc.trusted):>6} {acc.steps:3d} {t_plain:7.2f} {t_acc:7.2f} "
          f"{t_acc / t_plain:5.2f}  {ref}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    print(f"load {os.getloadavg()}")
    print(f"{'O_v':>6} {'W':>5} {'H':>5} {'seed':>4} {'log10Dy':>8} {'err plain':>10} "
          f"{'trust':>6} {'est plain':>10} {'err/est':>7} {'err acc':>10} {'trust':>6} "
          f"{'st':>3} {'t plain':>7} {'t acc':>7} {'ratio':>5}  reference")
    cases = [(100, 200, 0.0, 1), (100, 250, 0.0, 1), (100, 300, 0.0, 1), (100, 400, 0.0, 1),
             (200, 200, 0.002, 0), (200, 300, 0.002, 0), (200, 450, 0.002, 0),
             (200, 300, 0.005, 0), (200, 300, 0.01, 0)]
    if args.quick:
        cases = cases[:2] + cases[4:5]
    else:
        cases += [(400, 400, 0.002, 0), (600, 600, 0.002, 0)]
    for W, H, ov, seed in cases:
        case(W, H, ov, seed)
    print(f"load {os.getloadavg()}")


if __name__ == "__main__":
    main()
