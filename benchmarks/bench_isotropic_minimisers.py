"""Other minimisers for the final ladder stage of an isotropic packing (issue 24, part 2),
counted against the library's FIRE from the same state.

The final stage (the relaxation at the target ``p`` after the ladder's last tenfold
decompression) holds 84-95 % of the FIRE steps (``bench_isotropic_stages.py``).  This script
runs the library's own default path (:func:`isostat.packing.isotropic.generate_isotropic_packing`,
p = 1e-5, harmonic, bidisperse) up to the start of that stage (its kernel call wrapped), keeps
the state, and relaxes it to the library's tolerances (max|F| <= 1e-6 p d, |P - p| <= 1e-6 p)
with each method:

* ``fire``: the library's FIRE 2.0 barostat kernel, chunked and cell-sorted as ``_relax`` does
  (the reference: its steps are the library's final-stage steps);
* ``fire-equal``: the same with every mass 1 (so ``dt_max = 0.6 sqrt(m / k)`` for every grain,
  instead of the smallest grain's 0.6 sqrt(m_min / k));
* ``fire-contact``: masses ``m_i = max(n_i, 1) / 4`` from the number ``n_i`` of neighbours within
  ``--contact-gap`` of grain ``i`` (recounted every chunk) and ``dt_max = 0.6``: every grain at the
  same Gershgorin bound ``ω_i^2 <= 2 n_i k / m_i = 8 k`` (quasi-static DEM's mass scaling);
* ``lbfgs``: L-BFGS (memory ``--memory``) on the enthalpy over the grains and the box strain,
  with a line search that uses the directional derivative (secant; Hager-Zhang's approximate Wolfe
  test where ``H`` is at its rounding floor) — NumPy, on the library's force kernel;
* ``lbfgs-pre``: the same with the initial inverse Hessian ``(K_0 + c p I)^{-1}``: ``K_0`` the
  contact-stiffness matrix ``Σ k n n^T`` of the current contacts (SuperLU, refactored every
  ``--refresh`` iterations), ``c = --shift``; the box by its diagonal curvature.

Printed per method: force evaluations (the cost unit: one pass over the pairs), iterations,
converged, φ, enthalpy per grain, contacts; and, measured in the same run, the seconds of a FIRE
step, a force evaluation, an L-BFGS two-loop (numba, fused and unrolled) and a factorisation, with
the wall time each method would take as compiled code (evaluations x evaluation + iterations x
two-loop [+ factorisations]) against FIRE's steps x step.  Counts do not depend on the load; the
seconds do (the load is printed).

Usage: python benchmarks/bench_isotropic_minimisers.py [--sizes 1024] [--seeds 1,2,3,4,5]
       [--methods fire,fire-equal,fire-contact,lbfgs,lbfgs-pre] [--memory 20] [--shift 1]
       [--refresh 1] [--contact-gap 0.2] [--progress 5000]
       python benchmarks/bench_isotropic_minimisers.py --unit-costs --sizes 1024,4096 --memory 8,20
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

# one BLAS thread: the L-BFGS vectors (2 N + 1 long) pass OpenBLAS's threading threshold at
# N ~ 16384, where its threads cost ~20 times the work on a shared machine, and a threaded dot
# changes the rounding, so the counts would depend on the thread count
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings, which numpy reads on import)
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso
from isostat.packing._kernels import (
    FIRE_ALPHA0,
    FIRE_F_ALPHA,
    FIRE_F_DEC,
    FIRE_F_INC,
    FIRE_N_MIN,
)
from isostat.packing.gravity import DT_MAX, DT_MIN, DT_START, SKIN

PRESSURE = 1e-5
#: ``H`` changes below this fraction of ``H`` are rounding (the line search's floor).
ENERGY_FLOOR = 64 * 2.2e-16


class _Stage(Exception):
    pass


def final_stage_start(n: int, seed: int):
    """``(s, box, radii, masses, steps before)`` at the first kernel call of the final stage."""
    real = ik.fire_barostat
    before = [0]

    def wrapped(s, box, radii, masses, k, alpha, q, *rest):
        if q == PRESSURE:
            raise _Stage(s.copy(), box, radii.copy(), masses.copy())
        out = real(s, box, radii, masses, k, alpha, q, *rest)
        before[0] += out[1]
        return out

    iso._kern.fire_barostat = wrapped
    try:
        iso.generate_isotropic_packing(n, PRESSURE, seed=seed, minimiser="fire")
    except _Stage as got:
        return (*got.args, before[0])
    finally:
        iso._kern.fire_barostat = real
    raise RuntimeError("no final stage")


def _tols():
    return iso.DEFAULT_FORCE_TOL * PRESSURE, iso.DEFAULT_PRESSURE_TOL * PRESSURE


def _neighbour_masses(s, box, radii, gap):
    pi, pj, c = ik.build_pairs_box(s, box, radii, gap)
    cnt = np.bincount(pi[:c], minlength=len(s)) + np.bincount(pj[:c], minlength=len(s))
    return np.maximum(cnt, 1) / 4.0


def fire(s, box, radii, masses, mode="library", gap=SKIN, max_steps=5_000_000):
    """The library's chunked FIRE from ``(s, box)``; ``mode``: library / equal / contact masses."""
    tf, tp = _tols()
    if mode == "equal":
        masses = np.ones_like(masses)
    root = 1.0 if mode == "contact" else math.sqrt(masses.min())
    v = np.zeros_like(s)
    state = np.array([0.0, DT_START * root, FIRE_ALPHA0, 0.0])
    steps = 0
    while True:
        perm = iso._cell_order(s)
        s, v, radii, masses = s[perm], v[perm], radii[perm], masses[perm]
        if mode == "contact":
            masses = _neighbour_masses(s, box, radii, gap)
        box, more, fmax, pint, H, _, _, conv = ik.fire_barostat(
            s, box, radii, masses, 1.0, 2.0, PRESSURE, tf, tp, iso.FIRE_CHUNK_STEPS,
            DT_MAX * root, DT_MIN * root, SKIN, False, v, state, FIRE_N_MIN, FIRE_F_INC,
            FIRE_F_DEC, FIRE_ALPHA0, FIRE_F_ALPHA, iso.FIRE_INERTIA_CORRECTION)
        steps += more
        if conv or steps >= max_steps:
            return dict(evals=steps, iters=steps, conv=bool(conv), s=s, box=box, radii=radii,
                        H=H)


class Enthalpy:
    """``H = U + p L^2`` and its gradient in ``z = (L0 s, L0 ln(L / L0))``, with the kernel's
    pair list (skin ``SKIN``, rebuilt by the kernel's drift rule); counts evaluations."""

    def __init__(self, s, box, radii):
        self.n, self.L0, self.radii = len(s), box, radii
        self.F = np.empty_like(s)
        self.evals = 0
        self._rebuild(s, box)

    def _rebuild(self, s, L):
        self.pairs = ik.build_pairs_box(s, L, self.radii, SKIN)
        self.s_ref, self.L_ref = s.copy(), L

    def state(self, z):
        n, L0 = self.n, self.L0
        return z[:2 * n].reshape(n, 2) / L0, L0 * math.exp(z[2 * n] / L0)

    def __call__(self, z):
        n, L0 = self.n, self.L0
        s, L = self.state(z)
        drift = math.sqrt(float(np.max(np.sum((s - self.s_ref) ** 2, axis=1))))
        shrink = 2.0 * self.radii.max() * max(0.0, self.L_ref / L - 1.0)
        if 2.0 * drift * L + shrink > SKIN * min(1.0, L / self.L_ref):
            self._rebuild(s, L)
        e, _, vir, fmax = ik.box_forces(s, L, self.radii, 1.0, 2.0, *self.pairs, self.F)
        self.evals += 1
        g = np.empty(2 * n + 1)
        g[:2 * n] = -(L / L0) * self.F.ravel()
        g[2 * n] = (2.0 * PRESSURE * L * L - vir) / L0
        pint = vir / (2.0 * L * L)
        tf, tp = _tols()
        return e + PRESSURE * L * L, g, fmax <= tf and abs(pint - PRESSURE) <= tp


def _stiffness_preconditioner(fun, z, shift):
    """``(K_0 + shift p I)`` factorised (grains) and the box's diagonal curvature."""
    n, L0 = fun.n, fun.L0
    s, L = fun.state(z)
    pi, pj, c = fun.pairs
    pi, pj = pi[:c], pj[:c]
    d = s[pj] - s[pi]
    d = L * (d - np.round(d))
    r = np.hypot(d[:, 0], d[:, 1])
    keep = r < fun.radii[pi] + fun.radii[pj]
    pi, pj, d, r = pi[keep], pj[keep], d[keep], r[keep]
    nx, ny = d[:, 0] / r, d[:, 1] / r
    kb = (L / L0) ** 2
    rows, cols, vals = [], [], []
    for a, b, v in ((0, 0, nx * nx), (0, 1, nx * ny), (1, 0, nx * ny), (1, 1, ny * ny)):
        rows += [2 * pi + a, 2 * pj + a, 2 * pi + a, 2 * pj + a]
        cols += [2 * pi + b, 2 * pj + b, 2 * pj + b, 2 * pi + b]
        vals += [kb * v, kb * v, -kb * v, -kb * v]
    K = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(2 * n, 2 * n)) + sp.identity(2 * n, format="csc") * (shift * PRESSURE)
    return spla.splu(K, permc_spec="COLAMD"), float(np.sum(kb * r * r)) / L0 ** 2


def lbfgs(s, box, radii, memory=20, precondition=False, shift=1.0, refresh=1,
          max_evals=5_000_000, max_step=0.05, c1=1e-4, c2=0.9, progress=0):
    """L-BFGS on the enthalpy from ``(s, box)`` to the library's tolerances (see the module
    docstring); ``precondition``: the stiffness-matrix initial inverse Hessian."""
    n = len(s)
    # how far past the step cap a too-short step may be extended (the preconditioned steps'
    # scale is set by their softest grains, so they may go four caps out)
    reach = 4.0 if precondition else 1.0
    L0_, c_0 = box, time.process_time()
    fun = Enthalpy(s, box, radii)
    z = np.concatenate([(box * s).ravel(), [0.0]])
    H, g, conv = fun(z)
    S, Y, rho = [], [], []
    gamma, iters, factors, t_factor = 0.1, 0, 0, 0.0
    floor = ENERGY_FLOOR
    lu = hbox = None

    def h0(q):
        if lu is None:
            return gamma * q
        out = np.empty_like(q)
        out[:2 * n] = lu.solve(q[:2 * n])
        out[2 * n] = q[2 * n] / hbox
        return out

    while not conv and fun.evals < max_evals:
        if precondition and (lu is None or iters % refresh == 0):
            t0 = time.process_time()
            lu, hbox = _stiffness_preconditioner(fun, z, shift)
            t_factor += time.process_time() - t0
            factors += 1
        iters += 1
        q = -g
        alphas = []
        for si, yi, ri in zip(reversed(S), reversed(Y), reversed(rho)):
            a = ri * (si @ q)
            alphas.append(a)
            q = q - a * yi
        q = h0(q)
        for (si, yi, ri), a in zip(zip(S, Y, rho), reversed(alphas)):
            q = q + (a - ri * (yi @ q)) * si
        d, dphi0 = q, g @ q
        if dphi0 >= 0.0:           # not a descent direction: forget the memory
            S, Y, rho = [], [], []
            d = h0(-g)
            dphi0 = g @ d
        big = float(np.max(np.abs(d)))
        a = min(1.0, max_step / big)
        lo, dlo, hi, dhi, accepted = 0.0, dphi0, None, 0.0, None
        for _ in range(20):
            Ht, gt, ct = fun(z + a * d)
            dphi = gt @ d
            armijo = Ht <= H + c1 * a * dphi0
            rounding = (abs(Ht - H) <= floor * abs(H)
                        and c2 * dphi0 <= dphi <= (2 * 0.1 - 1.0) * dphi0)
            if ct or (armijo and c2 * dphi0 <= dphi <= -c2 * dphi0) or rounding:
                accepted = (a, Ht, gt, ct)
                break
            if armijo and dphi < c2 * dphi0:      # too short
                lo, dlo = a, dphi
                if hi is None:
                    a_new = min(4.0 * a, reach * max_step / big)
                    if a_new <= a:
                        accepted = (a, Ht, gt, ct)
                        break
                    a = a_new
                    continue
            else:
                hi, dhi = a, dphi
            t = lo - dlo * (hi - lo) / (dhi - dlo) if dhi > dlo else 0.5 * (lo + hi)
            a = min(max(t, lo + 0.1 * (hi - lo)), hi - 0.1 * (hi - lo))
        if accepted is None:
            S, Y, rho = [], [], []
            if Ht > H:
                continue
            accepted = (a, Ht, gt, ct)
        a, Ht, gt, ct = accepted
        sv, yv = a * d, gt - g
        sy = sv @ yv
        if sy > 1e-12 * math.sqrt((sv @ sv) * (yv @ yv)):
            S.append(sv)
            Y.append(yv)
            rho.append(1.0 / sy)
            if len(S) > memory:
                S.pop(0)
                Y.pop(0)
                rho.pop(0)
            gamma = sy / (yv @ yv)
        z = z + sv
        H, g, conv = Ht, gt, ct
        if progress and iters % progress == 0:
            s1, L = fun.state(z)
            print(f"    lbfgs: {iters} iterations, {fun.evals} evaluations, max|F| "
                  f"{np.max(np.hypot(*fun.F.T)) / PRESSURE:.2e} p d, |P/p - 1| "
                  f"{abs(g[2 * n] * L0_ / (2 * PRESSURE * L * L)):.2e}, CPU "
                  f"{time.process_time() - c_0:.0f} s", file=sys.stderr, flush=True)
    s1, L = fun.state(z)
    return dict(evals=fun.evals, iters=iters, conv=bool(conv), s=s1, box=L, radii=radii, H=H,
                factors=factors, t_factor=t_factor)


def two_loop(g, S, Y, rho, cnt, gamma, q, al):
    """The L-BFGS two-loop ``q = -H g`` over the ``cnt`` pairs in rows ``0 .. cnt-1`` of the
    ring ``S, Y`` (oldest first): the package's compiled kernel
    (:func:`isostat.packing._isotropic_kernels.two_loop`, whose ring starts at
    ``head = cnt % m``), the cost model's figure."""
    ik.two_loop(g, S, Y, rho, cnt % S.shape[0], cnt, gamma, q, al)


def unit_costs(n, start, memory, repeats=200):
    """Seconds of one FIRE step, one force evaluation, one two-loop, one factorisation."""
    s, box, radii, masses, _ = start
    perm = iso._cell_order(s)
    s, radii, masses = s[perm].copy(), radii[perm].copy(), masses[perm].copy()
    pairs = ik.build_pairs_box(s, box, radii, SKIN)
    F = np.empty_like(s)
    ik.box_forces(s, box, radii, 1.0, 2.0, *pairs, F)
    t0 = time.perf_counter()
    for _ in range(repeats):
        ik.box_forces(s, box, radii, 1.0, 2.0, *pairs, F)
    t_eval = (time.perf_counter() - t0) / repeats
    rng = np.random.default_rng(0)
    nv = 2 * n + 1
    S, Y = rng.random((memory, nv)), rng.random((memory, nv))
    g, q, al, rho = rng.random(nv), np.empty(nv), np.empty(memory), np.ones(memory)
    two_loop(g, S, Y, rho, memory, 1.0, q, al)
    t0 = time.perf_counter()
    for _ in range(repeats):
        two_loop(g, S, Y, rho, memory, 1.0, q, al)
    t_two = (time.perf_counter() - t0) / repeats
    root = math.sqrt(masses.min())
    v = np.zeros_like(s)
    state = np.array([0.0, DT_START * root, FIRE_ALPHA0, 0.0])
    t0 = time.perf_counter()
    out = ik.fire_barostat(s, box, radii, masses, 1.0, 2.0, PRESSURE, 0.0, 0.0, 2000,
                           DT_MAX * root, DT_MIN * root, SKIN, False, v, state, FIRE_N_MIN,
                           FIRE_F_INC, FIRE_F_DEC, FIRE_ALPHA0, FIRE_F_ALPHA, True)
    t_step = (time.perf_counter() - t0) / max(out[1], 1)
    fun = Enthalpy(*start[:3])
    z = np.concatenate([(start[1] * start[0]).ravel(), [0.0]])
    t0 = time.process_time()
    _stiffness_preconditioner(fun, z, 1.0)
    t_fac = time.process_time() - t0
    return t_step, t_eval, t_two, t_fac


def _summary(r):
    s, box, radii = r["s"], r["box"], r["radii"]
    pi, pj, c = ik.build_pairs_box(np.ascontiguousarray(s), box, radii, 0.0)
    phi = float(np.sum(np.pi * radii ** 2) / box ** 2)
    return phi, r["H"] / len(s), 2.0 * c / len(s)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1024")
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument("--methods", default="fire,fire-equal,fire-contact,lbfgs")
    ap.add_argument("--memory", default="20", help="L-BFGS memory (a list with --unit-costs)")
    ap.add_argument("--shift", type=float, default=1.0)
    ap.add_argument("--refresh", type=int, default=1)
    ap.add_argument("--contact-gap", type=float, default=SKIN)
    ap.add_argument("--unit-costs", action="store_true",
                    help="only the unit costs (seed 1's final-stage state), for each --memory")
    ap.add_argument("--progress", type=int, default=0,
                    help="print the L-BFGS state every this many iterations (stderr)")
    a = ap.parse_args(argv)
    methods = a.methods.split(",")
    if a.unit_costs:
        for n in (int(x) for x in a.sizes.split(",")):
            start = final_stage_start(n, 1)
            for mem in (int(x) for x in a.memory.split(",")):
                t_step, t_eval, t_two, t_fac = unit_costs(n, start, mem)
                print(f"N = {n} unit costs (load {os.getloadavg()[0]:.1f}): FIRE step "
                      f"{t_step / n * 1e9:.1f} ns/grain, force evaluation {t_eval / n * 1e9:.1f}, "
                      f"two-loop (m = {mem}) {t_two / n * 1e9:.1f}, stiffness factorisation "
                      f"{t_fac * 1e3:.1f} ms", flush=True)
        return 0
    a.memory = int(a.memory)
    for n in (int(x) for x in a.sizes.split(",")):
        totals = {m: [0, 0, 0, 0.0] for m in methods}
        costs = None
        for seed in (int(x) for x in a.seeds.split(",")):
            start = final_stage_start(n, seed)
            if costs is None:
                costs = unit_costs(n, start, a.memory)
            print(f"N = {n}, seed {seed}: {start[4]} FIRE steps before the final stage",
                  flush=True)
            for m in methods:
                s, box, radii, masses = (np.array(x) if isinstance(x, np.ndarray) else x
                                         for x in start[:4])
                c0 = time.process_time()
                if m.startswith("fire"):
                    r = fire(s, box, radii, masses, {"fire": "library", "fire-equal": "equal",
                                                     "fire-contact": "contact"}[m],
                             a.contact_gap)
                else:
                    r = lbfgs(s, box, radii, a.memory, m == "lbfgs-pre", a.shift, a.refresh,
                              progress=a.progress)
                cpu = time.process_time() - c0
                phi, h, z = _summary(r)
                tot = totals[m]
                tot[0] += r["evals"]
                tot[1] += r["iters"]
                tot[2] += r.get("factors", 0)
                tot[3] += float(r["conv"])
                extra = (f"  factorisations {r['factors']}" if r.get("factors") else "")
                print(f"  {m:13s} evaluations {r['evals']:8d}  iterations {r['iters']:8d}  "
                      f"converged {r['conv']!s:5s}  phi {phi:.6f}  H/N {h:.10e}  z {z:.4f}  "
                      f"CPU {cpu:6.1f} s{extra}", flush=True)
        t_step, t_eval, t_two, t_fac = costs
        print(f"N = {n} unit costs (load {os.getloadavg()[0]:.1f}): FIRE step "
              f"{t_step / n * 1e9:.1f} ns/grain, force evaluation {t_eval / n * 1e9:.1f}, "
              f"two-loop (m = {a.memory}) {t_two / n * 1e9:.1f}, stiffness factorisation "
              f"{t_fac * 1e3:.1f} ms")
        ref = totals.get("fire")
        for m, (ev, it, fac, nconv) in totals.items():
            if m.startswith("fire"):
                model = ev * t_step
            else:
                model = ev * t_eval + it * t_two + fac * t_fac
            ratio = (f"  x{ev / ref[0]:.2f} evaluations, x{model / (ref[0] * t_step):.2f} "
                     "modelled time against fire" if ref else "")
            print(f"  total {m:13s} evaluations {ev:9d}  iterations {it:9d}  converged "
                  f"{int(nconv)}  modelled compiled time {model:7.1f} s{ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
