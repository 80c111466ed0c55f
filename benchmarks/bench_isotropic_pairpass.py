"""Per-pass cost of the isotropic kernels' pair pass: serial against three passes (issue 24).

Loads a relaxed state (``--state``: an ``.npz`` with ``pos``, ``d``, ``box``, ``m`` as written
by ``--make``), puts the grains in the library's cell order, builds the pair list (skin
``SKIN``) and times, in alternating rounds, the serial kernels (:func:`_forces_power`,
:func:`enthalpy_gradient`) against the paired ones and each of the paired passes alone; prints
the median ns per grain and call (CPU time of this process) and checks the outputs are the same
bits.  Figures, not a test: no timing is asserted.

    python benchmarks/bench_isotropic_pairpass.py --make 16384 --pressure 1e-3 --state s.npz
    python benchmarks/bench_isotropic_pairpass.py --state s.npz --calls 200 --rounds 7
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from isostat.packing import _isotropic_kernels as kern
from isostat.packing.isotropic import SKIN, _cell_order, generate_isotropic_packing


def _time(fn, calls):
    t = time.process_time()
    for _ in range(calls):
        fn()
    return time.process_time() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", required=True)
    ap.add_argument("--make", type=int, default=0, help="generate a state of this many grains")
    ap.add_argument("--pressure", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--alpha", type=float, default=2.0)
    a = ap.parse_args(argv)
    if a.make:
        pk = generate_isotropic_packing(a.make, a.pressure, seed=a.seed)
        np.savez(a.state, pos=pk.positions, d=pk.diameters, box=pk.box, m=pk.masses)
    st = np.load(a.state)
    box = float(st["box"])
    s = st["pos"] / box
    perm = _cell_order(s)
    s = np.ascontiguousarray(s[perm])
    radii = np.ascontiguousarray(0.5 * st["d"][perm])
    m = np.ascontiguousarray(st["m"][perm])
    n = len(s)
    alpha = a.alpha
    pi, pj, npairs = kern.build_pairs_box(s, box, radii, SKIN)
    pw = kern.pair_work_box(radii, pi, pj, npairs)
    rng = np.random.default_rng(0)
    v = rng.normal(size=(n, 2)) * 1e-4
    inv_m = 1.0 / m
    F0, F1 = np.empty((n, 2)), np.empty((n, 2))
    L0 = box * 0.999
    z = np.empty(2 * n + 1)
    z[:2 * n] = (L0 * s).ravel()
    z[2 * n] = L0 * np.log(box / L0)
    d = rng.normal(size=2 * n + 1)
    g0, g1 = np.empty(2 * n + 1), np.empty(2 * n + 1)
    zr = z[:2 * n].reshape(n, 2)
    cases = {
        "fire old": lambda: kern._forces_power(s, box, radii, 1.0, alpha, pi, pj, npairs, F0,
                                               v, inv_m),
        "fire new": lambda: kern.forces_power_paired(s, box, radii, 1.0, alpha, pi, pj,
                                                     npairs, pw, F1, v, inv_m),
        "lbfgs old": lambda: kern.enthalpy_gradient(z, L0, radii, 1.0, alpha, 1e-3, pi, pj,
                                                    npairs, F0, g0, d),
        "lbfgs new": lambda: kern.enthalpy_gradient_paired(z, L0, radii, 1.0, alpha, 1e-3, pi,
                                                           pj, npairs, pw, F1, g1, d),
        " gather": lambda: kern._gather_separations(zr, pi, pj, npairs, pw[kern.IW_DX],
                                                    pw[kern.IW_DY]),
        " terms": lambda: kern._pair_terms_harmonic(
            pw[kern.IW_DX], pw[kern.IW_DY], pw[kern.IW_SIGMA], 1.0 / L0, box, 1.0, npairs,
            pw[kern.IW_FX], pw[kern.IW_FY], pw[kern.IW_E], pw[kern.IW_W]) if alpha == 2.0 else
        kern._pair_terms_power(pw[kern.IW_DX], pw[kern.IW_DY], pw[kern.IW_SIGMA], 1.0 / L0,
                               box, 1.0, alpha, npairs, pw[kern.IW_FX], pw[kern.IW_FY],
                               pw[kern.IW_E], pw[kern.IW_W]),
        " scatter": lambda: kern._scatter_terms(pi, pj, npairs, pw[kern.IW_FX], pw[kern.IW_FY],
                                                pw[kern.IW_E], pw[kern.IW_W], F1),
    }
    # the same bits (checked before timing)
    r0 = cases["fire old"]()
    F0c = F0.copy()
    r1 = cases["fire new"]()
    assert r0 == r1 and np.array_equal(F0c.view(np.int64), F1.view(np.int64)), "fire differs"
    r0 = cases["lbfgs old"]()
    F0c, g0c = F0.copy(), g0.copy()
    r1 = cases["lbfgs new"]()
    assert r0 == r1 and np.array_equal(F0c.view(np.int64), F1.view(np.int64)) and \
        np.array_equal(g0c.view(np.int64), g1.view(np.int64)), "lbfgs differs"
    touching = int(np.count_nonzero(pw[kern.IW_E, :npairs]))
    print(f"N = {n}, {npairs} listed pairs ({npairs / n:.2f} per grain), {touching} in contact"
          f" ({touching / n:.2f}); outputs identical bit for bit")
    for fn in cases.values():
        fn()
    res = {k: [] for k in cases}
    for _ in range(a.rounds):
        for key, fn in cases.items():
            res[key].append(_time(fn, a.calls) / a.calls / n * 1e9)
    for key, xs in res.items():
        print(f"{key:10s} median {np.median(xs):6.1f} ns per grain (min {min(xs):.1f}, "
              f"max {max(xs):.1f})")
    for old, new in (("fire old", "fire new"), ("lbfgs old", "lbfgs new")):
        rat = [b / c for b, c in zip(res[new], res[old])]
        print(f"{new} / {old}: median ratio {np.median(rat):.3f} (per round "
              f"{', '.join(f'{x:.2f}' for x in rat)})")


if __name__ == "__main__":
    main()
