"""Where the final L-BFGS stage of an isotropic packing spends its evaluations (issue 24, part 2).

Runs the library's final stage (:func:`isostat.packing._isotropic_kernels.lbfgs_compact_barostat`,
memory ``LBFGS_MEMORY``, the library's tolerances) from the state the ladder hands it, in
kernel calls of ``--chunk`` evaluations (5000, the library's ``LBFGS_CHUNK_EVALUATIONS``,
follows the library's own trajectory), and prints one line per call: evaluations, max|F| / (p d),
``|P/p - 1|``, the enthalpy's change, the force-bearing contacts and how many appeared and
vanished since the last line, grains with no contact and with one or two, pair-list rebuilds,
memory resets (non-descent directions and failed line searches), the initial inverse-Hessian
scale ``γ`` and CPU seconds.  With ``--lowest F`` it adds, at every line with max|F| <= F p d,
the two lowest eigenvalues of the enthalpy's Hessian over the non-rattler grains and the box
stretch (one grain pinned; the box row in the L-BFGS variables' scale), by shift-invert
Lanczos (CHOLMOD through cvxopt when installed, SuperLU otherwise), and the lowest mode's
participation ratio.  ``--scales`` prints the diagonal curvature of a grain coordinate
against the box strain's (affine, and relaxed by a Schur complement) at the start.

The start is the ladder's state before the final stage (``--start FILE.npz`` with ``s, box,
radii``, e.g. from ``bench_isotropic_split.py --save-start``, or computed here by the library's
own ladder, ``bench_isotropic_minimisers.final_stage_start``).

Usage: python benchmarks/bench_isotropic_trace.py --grains 16384 --seed 2 [--start FILE.npz]
       [--chunk 5000] [--lowest 3e-2] [--scales]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso
from isostat.packing.gravity import SKIN

PRESSURE = 1e-5
_HERE = Path(__file__).resolve().parent


def _start(args):
    if args.start:
        f = np.load(args.start)
        return f["s"], float(f["box"]), f["radii"]
    spec = importlib.util.spec_from_file_location("bench_isotropic_minimisers",
                                                  _HERE / "bench_isotropic_minimisers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    s, box, radii, _, _ = mod.final_stage_start(args.grains, args.seed)
    return s, box, radii


def _contacts(z, L0, radii):
    n = len(radii)
    s = np.ascontiguousarray(z[:2 * n].reshape(n, 2) / L0) % 1.0
    L = L0 * np.exp(z[2 * n] / L0)
    pi, pj, m = ik.build_pairs_box(s, L, radii, 0.0)
    key = np.sort(np.minimum(pi[:m], pj[:m]) * n + np.maximum(pi[:m], pj[:m]))
    deg = np.bincount(pi[:m], minlength=n) + np.bincount(pj[:m], minlength=n)
    return key, s, L, int((deg == 0).sum()), int(((deg > 0) & (deg < 3)).sum())


def _hessian(s, L, radii, p):
    """The enthalpy's Hessian (grains in length units, the box stretch row scaled to the L-BFGS
    box strain) over the non-rattler grains and the box, one grain pinned."""
    n = len(s)
    nb = 2 * n
    pi, pj, m = ik.build_pairs_box(s, L, radii, SKIN)
    rows, cols, vals, _, deg, ne = ik.enthalpy_system(s, L, radii, 1.0, 2.0, p, pi, pj, m)
    K = sp.csc_matrix((vals[:ne], (rows[:ne], cols[:ne])), shape=(nb + 1, nb + 1))
    _, rattler = iso._contact_rattlers(n, s, L, radii)
    keep = np.ones(nb + 1, dtype=bool)
    keep[:nb] = ~np.repeat(rattler, 2)
    pin = int(np.argmax(np.where(rattler, -1, deg)))
    keep[2 * pin:2 * pin + 2] = False
    kk = np.nonzero(keep)[0]
    scale = np.ones(len(kk))
    scale[-1] = 1.0 / L
    D = sp.diags(scale)
    return (D @ K[kk][:, kk] @ D).tocsc(), int(rattler.sum())


def _factor(A):
    """A solve with the SPD ``A`` (CHOLMOD when cvxopt is there), or None if A is not SPD."""
    try:
        from cvxopt import cholmod, matrix, spmatrix
    except ImportError:
        try:
            lu = spla.splu(A.tocsc())
        except RuntimeError:
            return None
        return lu.solve
    cholmod.options["print"] = 0
    low = sp.tril(A).tocoo()
    M = spmatrix(matrix(low.data), matrix(low.row.astype(np.int32)),
                 matrix(low.col.astype(np.int32)), low.shape)
    try:
        F = cholmod.symbolic(M)
        cholmod.numeric(M, F)
    except ArithmeticError:
        return None

    def solve(x):
        b = matrix(np.ascontiguousarray(x, dtype=float).ravel())
        cholmod.solve(F, b)
        return np.array(b).ravel()
    return solve


def lowest_modes(s, L, radii, p):
    """Two lowest eigenvalues (units of k) of :func:`_hessian`, the shift used, the rattlers
    and the lowest mode's participation ratio ``1 / (n Σ v^4)``."""
    K, n_ratt = _hessian(s, L, radii, p)
    mu = 1e-5
    while True:
        solve = _factor(K + mu * sp.identity(K.shape[0], format="csc"))
        if solve is not None:
            break
        mu *= 10.0
    op = spla.LinearOperator(K.shape, matvec=solve, dtype=np.float64)
    th, vec = spla.eigsh(op, k=2, which="LA", tol=1e-7, maxiter=3000,
                         v0=np.cos(np.arange(K.shape[0]) * 0.7))
    v = vec[:, np.argmax(th)]
    return np.sort(1.0 / th - mu), mu, n_ratt, float(1.0 / (len(v) * np.sum(v**4)))


def scales(s, L, radii, p):
    """Mean diagonal curvature of a contacted grain coordinate, and the box strain's curvature
    in the L-BFGS variable ``y = L0 ln(L / L0)``: affine, and relaxed (grains re-balanced)."""
    n = len(s)
    nb = 2 * n
    pi, pj, m = ik.build_pairs_box(s, L, radii, SKIN)
    rows, cols, vals, _, deg, ne = ik.enthalpy_system(s, L, radii, 1.0, 2.0, p, pi, pj, m)
    K = sp.csc_matrix((vals[:ne], (rows[:ne], cols[:ne])), shape=(nb + 1, nb + 1))
    dg = K.diagonal()
    # a shift 1e-3 k holds the translations, the rattlers and the grains of one or two contacts
    # (their transverse curvature -f / r < 0) in the grain block's solve
    solve = _factor(K[:nb, :nb] + 1e-3 * sp.identity(nb, format="csc"))
    b = K[:nb, nb].toarray().ravel()
    relaxed = dg[nb] - b @ solve(b)
    return float(dg[:nb][np.repeat(deg, 2) > 0].mean()), dg[nb] / L**2, relaxed / L**2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--start", default="")
    ap.add_argument("--chunk", type=int, default=iso.LBFGS_CHUNK_EVALUATIONS)
    ap.add_argument("--lowest", type=float, default=0.0)
    ap.add_argument("--scales", action="store_true")
    ap.add_argument("--max-evals", type=int, default=2_000_000)
    args = ap.parse_args()
    s, box, radii = _start(args)
    perm = iso._cell_order(s)
    s, radii = np.ascontiguousarray(s[perm]), np.ascontiguousarray(radii[perm])
    n, p, L0 = len(s), PRESSURE, box
    if args.scales:
        grain, affine, relaxed = scales(s, box, radii, p)
        print(f"curvatures at the start: grain coordinate (mean diagonal) {grain:.3f} k, box "
              f"strain affine {affine:.3f} k, relaxed {relaxed:.3f} k")
    z = np.concatenate([(L0 * s).ravel(), [0.0]])
    rows = iso.LBFGS_MEMORY + 1
    S = np.zeros((rows, 2 * n + 1))
    Y = np.zeros_like(S)
    SY, YY = np.zeros((rows, rows)), np.zeros((rows, rows))
    av, bv = np.zeros(rows), np.zeros(rows)
    state = np.array([0.0, 0.0, 0.1])
    c1, c2 = iso.LBFGS_WOLFE
    prev, *_ = _contacts(z, L0, radii)
    ev = it = 0
    H_prev = None
    t0 = time.process_time()
    print(f"N = {n} seed {args.seed}: {len(prev)} contacts at the start, load "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    while ev < args.max_evals:
        evs, its, fmax, pint, H, nrb, nres, conv = ik.lbfgs_compact_barostat(
            z, L0, radii, 1.0, 2.0, p, iso.DEFAULT_FORCE_TOL * p, iso.DEFAULT_PRESSURE_TOL * p,
            args.chunk, SKIN, iso.LBFGS_MAX_STEP, c1, c2, iso.LBFGS_MEMORY, S, Y, SY, YY, av, bv,
            state)
        ev += evs
        it += its
        key, sc, L, free, under3 = _contacts(z, L0, radii)
        new = np.setdiff1d(key, prev, assume_unique=True).size
        gone = np.setdiff1d(prev, key, assume_unique=True).size
        prev = key
        dH = "" if H_prev is None else f" dH {H - H_prev:9.2e}"
        H_prev = H
        line = (f"ev {ev:8d} it {it:8d} max|F|/p {fmax / p:9.3g} |P/p-1| {abs(pint / p - 1):9.3g}"
                f"{dH} contacts {len(key)} +{new} -{gone} none {free} one-two {under3} rebuilds "
                f"{nrb} resets {nres} gamma {state[2]:.3g} cpu {time.process_time() - t0:.1f}")
        if args.lowest and fmax <= args.lowest * p:
            lam, mu, n_ratt, part = lowest_modes(sc, L, radii, p)
            line += (f" lowest {lam[0]:.3g} {lam[1]:.3g} (shift {mu:g}, rattlers {n_ratt}, "
                     f"participation {part:.3g})")
        print(line, flush=True)
        if conv:
            break
    print(f"converged {conv}: {ev} evaluations, {it} iterations, {time.process_time() - t0:.1f} "
          f"CPU s, load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
