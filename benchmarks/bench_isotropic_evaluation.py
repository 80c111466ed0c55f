"""Whole-kernel cost per evaluation of the isotropic minimisers (issue 24): a fixed number of
L-BFGS evaluations (:func:`lbfgs_compact_barostat`, iteration included) and of FIRE steps
(:func:`fire_barostat`) from a saved state, printed as CPU ns per grain and evaluation with
the counts and a digest of the final state (runs of two trees with the same bits print the
same digest).  Run it under each tree (``PYTHONPATH=<tree>/src``) in turn for a paired figure;
no timing is asserted.

    python benchmarks/bench_isotropic_evaluation.py --state s.npz --evals 3000 --steps 2000
"""

from __future__ import annotations

import argparse
import hashlib
import time

import numpy as np

from isostat.packing import _isotropic_kernels as kern
from isostat.packing import isotropic as iso


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", required=True, help=".npz with pos, d, box, m")
    ap.add_argument("--pressure", type=float, default=1e-4, help="relax toward this pressure")
    ap.add_argument("--evals", type=int, default=3000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    st = np.load(a.state)
    box = float(st["box"])
    s0 = st["pos"] / box
    perm = iso._cell_order(s0)
    s0 = np.ascontiguousarray(s0[perm])
    radii = np.ascontiguousarray(0.5 * st["d"][perm])
    m = np.ascontiguousarray(st["m"][perm])
    n = len(s0)
    p = a.pressure
    rows = iso.LBFGS_MEMORY + 1
    c1, c2 = iso.LBFGS_WOLFE
    root = np.sqrt(m.min())
    out = {}
    for r in range(a.rounds):
        z = np.concatenate([(box * s0).ravel(), [0.0]])
        S, Y = np.zeros((rows, 2 * n + 1)), np.zeros((rows, 2 * n + 1))
        t = time.process_time()
        res = kern.lbfgs_compact_barostat(z, box, radii, 1.0, 2.0, p, 1e-16, 1e-16, a.evals,
                                          iso.SKIN, iso.LBFGS_MAX_STEP, c1, c2,
                                          iso.LBFGS_MEMORY, S, Y, np.zeros((rows, rows)),
                                          np.zeros((rows, rows)), np.zeros(rows),
                                          np.zeros(rows), np.array([0.0, 0.0, 0.1]))
        dt = time.process_time() - t
        out.setdefault("lbfgs", []).append(dt / res[0] / n * 1e9)
        dig_l = hashlib.sha256(z.tobytes()).hexdigest()[:16]
        s, v = s0.copy(), np.zeros_like(s0)
        state = np.array([0.0, iso.DT_START * root, iso.FIRE_ALPHA0, 0.0])
        t = time.process_time()
        fr = kern.fire_barostat(s, box, radii, m, 1.0, 2.0, p, 1e-16, 1e-16, a.steps,
                                iso.DT_MAX * root, iso.DT_MIN * root, iso.SKIN, False, v, state,
                                iso.FIRE_N_MIN, iso.FIRE_F_INC, iso.FIRE_F_DEC, iso.FIRE_ALPHA0,
                                iso.FIRE_F_ALPHA, iso.FIRE_INERTIA_CORRECTION)
        dt = time.process_time() - t
        out.setdefault("fire", []).append(dt / fr[1] / n * 1e9)
        dig_f = hashlib.sha256(s.tobytes()).hexdigest()[:16]
        if r == 0:
            print(f"N = {n}: L-BFGS {res[0]} evaluations, {res[1]} iterations, {res[5]} rebuilds,"
                  f" state {dig_l}; FIRE {fr[1]} steps, {fr[5]} rebuilds, state {dig_f}")
    for k, xs in out.items():
        print(f"{k:6s} ns per grain and evaluation: median {np.median(xs):.1f} "
              f"({', '.join(f'{x:.1f}' for x in xs)})")


if __name__ == "__main__":
    main()
