"""Where the L-BFGS stages of the default isotropic path spend their evaluations, stage by stage,
and what other schedules of the last decompression do from the same state (issue 24, part 2).

The library's own path (``generate_isotropic_packing``, L-BFGS, p = 1e-5) is run up to the first
L-BFGS stage (the state after the FIRE decades 1e-2, 1e-3, 1e-4, cached in ``--cache``); from
that state each ``--variant`` runs the library's ``_relax`` with its own ladder of L-BFGS
stages: ``K:F:P`` is ``K`` equal pressure ratios from the last FIRE rung to ``p`` (``K - 1``
intermediate stages) to force tolerance ``F`` p d and relative pressure tolerance ``P``
(``K:F:P:O``: the ``K - 1`` intermediate stages end at ``p / O``, the final stage compresses;
``K:F:P:fire``: the intermediate stages by FIRE to ``F`` in both residuals)
(``3:1e-2:1e-2`` is the library's default at the time of writing, and reproduces its
trajectory).  One line per variant and seed: evaluations of every stage, CPU seconds, the
final residuals checked afresh (``isotropic_forces``), and the packing's φ, z (non-rattlers)
and energy per grain, so that variants are compared on the same protocol.

Usage: python benchmarks/bench_isotropic_ladder.py --grains 16384 --seeds 2,3
       --variants 3:1e-2:1e-2,3:1e-1:3e-2 [--cache /tmp/ladder-start]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from isostat.packing import isotropic as iso

PRESSURE = 1e-5


class _Start(Exception):
    pass


def ladder_start(n: int, seed: int, cache: str, frm: float = 1e-4):
    """``(s, box, radii, FIRE steps, polydispersity)`` handed to the first L-BFGS stage of
    the default path (``frm = 1e-4``), or, with ``frm = 1e-3``, to the FIRE stage at 1e-4
    (the state after the decade at 1e-3)."""
    tag = "" if frm == 1e-4 else f"-from{frm:g}"
    path = Path(cache) / f"start-{n}-{seed}{tag}.npz"
    if path.exists():
        f = np.load(path)
        return f["s"], float(f["box"]), f["radii"], int(f["steps"]), float(f["poly"])
    real = iso._lbfgs_stage
    fire = iso._kern.fire_barostat
    steps = [0]

    def fire_counted(s, box, radii, masses, k, alpha, q, *rest):
        if frm != 1e-4 and q < frm * (1 - 1e-9):
            raise _Start(s.copy(), float(box), radii.copy())
        out = fire(s, box, radii, masses, k, alpha, q, *rest)
        steps[0] += out[1]
        return out

    def stage(s, box, radii, *rest):
        raise _Start(s.copy(), float(box), radii.copy())

    iso._lbfgs_stage, iso._kern.fire_barostat = stage, fire_counted
    try:
        iso.generate_isotropic_packing(n, PRESSURE, seed=seed)
    except _Start as got:
        s, box, radii = got.args
    finally:
        iso._lbfgs_stage, iso._kern.fire_barostat = real, fire
    d = 2.0 * radii
    poly = float(np.std(d) / np.mean(d))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, s=s, box=box, radii=radii, steps=steps[0], poly=poly)
    return s, box, radii, steps[0], poly


def run_variant(s, box, radii, poly, seed, k, ftol, ptol, over=1.0, fire=False, last=1e-4):
    """The L-BFGS stages of the variant from ``(s, box)``: returns the packing, the per-stage
    ``(pressure, evaluations, CPU s)`` and the total CPU seconds.  ``over > 1``: the
    intermediate stages go in equal ratios from ``last`` down to ``p / over`` (the last of
    them), so that the final stage is a compression by ``over``; ``fire``: the intermediate
    stages by FIRE (the final stage by L-BFGS)."""
    if over == 1.0:
        ladder = [PRESSURE * (last / PRESSURE) ** (1.0 - j / k) for j in range(1, k)]
    else:
        low = PRESSURE / over
        ladder = [low * (last / low) ** (1.0 - j / (k - 1)) for j in range(1, k)]
    real = iso._lbfgs_stage
    real_fire = iso._kern.fire_barostat
    record = []
    fire_steps = {}

    def fire_counted(s, box, radii, masses, k_, alpha, q, *rest):
        c0 = time.process_time()
        out = real_fire(s, box, radii, masses, k_, alpha, q, *rest)
        got = fire_steps.setdefault(q, [0, 0.0])
        got[0] += out[1]
        got[1] += time.process_time() - c0
        return out

    def stage(s, box, radii, alpha, q, *rest):
        c0 = time.process_time()
        out = real(s, box, radii, alpha, q, *rest)
        record.append((q, out[3], time.process_time() - c0))
        return out

    d = 2.0 * radii
    masses = d**2 / np.mean(d**2)
    saved = iso.LADDER_SUBSTAGE_TOL
    saved_ladder_tol = iso.LADDER_TOL
    iso._lbfgs_stage, iso.LADDER_SUBSTAGE_TOL = stage, (ftol, ptol)
    iso._kern.fire_barostat = fire_counted
    if fire:
        iso.LADDER_TOL = ftol       # the FIRE rungs' tolerance (one for both residuals)
    c0 = time.process_time()
    try:
        pk = iso._relax(np.array(s), box, d, masses, PRESSURE, "harmonic", "bidisperse", poly,
                        seed, iso.DEFAULT_FORCE_TOL, iso.DEFAULT_PRESSURE_TOL,
                        iso.ISOTROPIC_MAX_STEPS, (), ladder, False, False, "lbfgs",
                        0 if fire else len(ladder))
    finally:
        iso._lbfgs_stage, iso.LADDER_SUBSTAGE_TOL = real, saved
        iso._kern.fire_barostat, iso.LADDER_TOL = real_fire, saved_ladder_tol
    if fire:
        # the FIRE stages first, in the record's order
        record = [(q, st, c) for q, (st, c) in fire_steps.items() if st] + record
    return pk, record, time.process_time() - c0


def describe(pk):
    F, P = iso.isotropic_forces(pk)
    fmax = float(np.abs(np.hypot(F[:, 0], F[:, 1])).max())
    cc = iso.count_isotropic_contacts(pk)
    n_nr = cc.n_grains - cc.n_rattlers
    z = 2.0 * cc.contacts / n_nr
    energy = pk.enthalpy - pk.pressure * pk.area
    ok = fmax <= pk.force_tol * pk.pressure and abs(P - pk.pressure) <= (
        pk.pressure_tol * pk.pressure)
    return (f"max|F| {fmax / pk.pressure:.2e} p d, |P/p-1| {abs(P / pk.pressure - 1):.1e} "
            f"({'ok' if ok else 'NOT CONVERGED'}), phi {pk.packing_fraction:.6f}, z {z:.4f}, "
            f"E/N {energy / pk.n_grains:.6e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=16384)
    ap.add_argument("--seeds", default="2,3")
    ap.add_argument("--variants", default="3:1e-2:1e-2")
    ap.add_argument("--cache", default="/tmp/isostat-ladder-start")
    ap.add_argument("--from", dest="frm", type=float, default=1e-4,
                    help="the rung the L-BFGS stages start from: 1e-4 (the default path's) "
                         "or 1e-3 (the decade 1e-3 -> 1e-4 by L-BFGS stages too; K counts "
                         "the ratios of both decades)")
    args = ap.parse_args()
    for seed in [int(x) for x in args.seeds.split(",")]:
        c0 = time.process_time()
        s, box, radii, fire_steps, poly = ladder_start(args.grains, seed, args.cache,
                                                       args.frm)
        print(f"N = {args.grains} seed {seed}: FIRE decades {fire_steps} steps "
              f"({time.process_time() - c0:.1f} CPU s here, 0 if cached)", flush=True)
        for v in args.variants.split(","):
            k, ftol, ptol, *more = v.split(":")
            over = float(more[0]) if more and more[0] != "fire" else 1.0
            pk, record, cpu = run_variant(s, box, radii, poly, seed, int(k), float(ftol),
                                          float(ptol), over, "fire" in more, args.frm)
            stages = " + ".join(f"{ev}" for _, ev, _ in record)
            lb = sum(ev for _, ev, _ in record)
            extra = pk.force_evaluations - lb
            print(f"  {v:>16s}: stages {lb:7d} evaluations ({stages})"
                  + (f" + {extra} other FIRE" if extra else "")
                  + f", {cpu:6.1f} CPU s (stages {' + '.join(f'{c:.1f}' for *_, c in record)}),"
                  f" load {os.getloadavg()[0]:.2f}; {describe(pk)}", flush=True)


if __name__ == "__main__":
    main()
