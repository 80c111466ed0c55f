"""Jamming scalings with the packing's moduli (issue 24, part 5): G ∝ p^a and G/B ∝ Δz.

Isotropic packings (50:50 bidisperse 1:1.4, default tolerances) at ``--grains`` N, each made at
the highest pressure and decompressed through the ladder ``--pressures`` (as in O'Hern et al.
2003), through :func:`isostat.packing.jamming.jamming_sweep`.  At every pressure: Δz, φ and the
moduli of :func:`isostat.packing.moduli.packing_moduli` (full Hessian with the contact-force term,
non-affine relaxation; ``B = −A dP/dA``, ``G`` the mean of pure and simple shear) beside those of
the unstressed contact network (stiffness term only, what the package reported before).
Fits (:func:`isostat.packing.jamming.jamming_scaling`, bootstrap over packings):
``Δz ∝ p^a`` (published 1/2), ``B ∝ p^c`` (0), ``G ∝ p^g`` (1/2), ``G/B ∝ Δz^r`` (1),
for the packing's moduli and for the unstressed network's, side by side.

Resumable and cheap to rerun: every packing is a checkpointed block in ``--resume-dir`` (default
``benchmarks/out/jamming_N{N}_{contact}``); a rerun with the same arguments only refits, one with
a larger ``--samples`` computes only the new packings.  ``--json FILE`` writes every figure.

Usage::

    python benchmarks/jamming_scalings.py --grains 1024 --samples 8
    python benchmarks/jamming_scalings.py --grains 4096 --samples 8 --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

#: Half decades from 1e-2 to 1e-5 (harmonic): Δz from ~0.9 down to ~0.03 at N = 1024.
DEFAULT_PRESSURES = "1e-2,3.16e-3,1e-3,3.16e-4,1e-4,3.16e-5,1e-5"


def _table(p, d):
    """Per-pressure means and standard errors over the converged, trusted packings."""
    ok = np.asarray(d["converged"], bool) & np.asarray(d["moduli_trusted"], bool)
    rows = []
    for j, pj in enumerate(p):
        sel = ok[:, j]
        n = int(sel.sum())

        def ms(key, sel=sel, j=j, n=n):
            v = np.asarray(d[key], float)[sel, j]
            return (float(v.mean()), float(v.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan)

        g, gu, b, bu = (np.asarray(d[k], float)[sel, j] for k in
                        ("shear_modulus", "shear_modulus_unstressed", "bulk_modulus",
                         "bulk_modulus_unstressed"))
        rows.append({"pressure": float(pj), "packings": n, "excess_coordination": ms(
            "excess_coordination"), "packing_fraction": ms("packing_fraction"),
            "bulk_modulus": ms("bulk_modulus"), "shear_modulus": ms("shear_modulus"),
            "shear_pure": ms("shear_pure"), "shear_simple": ms("shear_simple"),
            "bulk_modulus_unstressed": ms("bulk_modulus_unstressed"),
            "shear_modulus_unstressed": ms("shear_modulus_unstressed"),
            "G_over_B": float(np.mean(g / b)) if n else math.nan,
            "G_over_B_unstressed": float(np.mean(gu / bu)) if n else math.nan,
            "G_unstressed_over_G": float(np.mean(gu) / np.mean(g)) if n else math.nan,
            "negative_shear": int(np.sum(np.minimum(*(np.asarray(d[k], float)[sel, j] for k in
                                                      ("shear_pure", "shear_simple"))) < 0))})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=1024)
    ap.add_argument("--pressures", default=DEFAULT_PRESSURES)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--contact", default="harmonic", choices=("harmonic", "hertz"))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--min-excess", type=float, default=10.0,
                    help="pressures enter the Δz, G and G/B fits where the mean excess "
                         "contacts >= this (jamming_scaling)")
    ap.add_argument("--n-boot", type=int, default=1000)
    ap.add_argument("--resume-dir", default=None)
    ap.add_argument("--json", default=None, help="write every figure to this file")
    args = ap.parse_args()

    from isostat.ensemble.engine import EnsembleOptions
    from isostat.packing.jamming import jamming_scaling, jamming_sweep

    pressures = sorted((float(x) for x in args.pressures.split(",")), reverse=True)
    resume = Path(args.resume_dir or Path(__file__).parent / "out"
                  / f"jamming_N{args.grains}_{args.contact}")
    resume.mkdir(parents=True, exist_ok=True)
    opts = EnsembleOptions(executor="serial" if args.workers == 1 else "processes",
                           workers=args.workers, block_size=1, progress=True)
    t0 = time.perf_counter()
    res = jamming_sweep(args.grains, pressures, samples=args.samples, seed=args.seed,
                        contact=args.contact, susceptibility=False, rigidity=False,
                        options=opts, resume_dir=resume)
    wall = time.perf_counter() - t0
    d = res.data
    conv = np.asarray(d["converged"], bool)
    trusted = np.asarray(d["moduli_trusted"], bool)
    js = jamming_scaling(res, min_excess=args.min_excess, n_boot=args.n_boot, seed=args.seed)
    p = np.asarray(res.task.pressures)
    rows = _table(p, d)

    print(f"N = {args.grains}, {args.contact}, {args.samples} packings (seed {args.seed}), "
          f"pressures {', '.join(f'{x:.3g}' for x in p)}; this call {wall:.1f} s (stored "
          f"packings reused from {resume})")
    print(f"converged: {int(conv.sum())}/{conv.size} (packing, pressure) points; moduli "
          f"trusted: {int(trusted.sum())}/{trusted.size}")
    print(f"{'p':>9} {'n':>3} {'dz':>16} {'phi':>9} {'B':>18} {'G':>20} {'G_unstr':>20} "
          f"{'G/B':>9} {'Gu/Bu':>9} {'<Gu>/<G>':>8} {'G<0':>4}")
    for r in rows:
        print(f"{r['pressure']:9.3g} {r['packings']:3d} "
              f"{r['excess_coordination'][0]:8.4f}±{r['excess_coordination'][1]:<7.4f}"
              f"{r['packing_fraction'][0]:9.5f} "
              f"{r['bulk_modulus'][0]:9.5f}±{r['bulk_modulus'][1]:<8.5f}"
              f"{r['shear_modulus'][0]:10.3e}±{r['shear_modulus'][1]:<9.2e}"
              f"{r['shear_modulus_unstressed'][0]:10.3e}±{r['shear_modulus_unstressed'][1]:<9.2e}"
              f"{r['G_over_B']:9.3e} {r['G_over_B_unstressed']:9.3e} "
              f"{r['G_unstressed_over_G']:8.2f} {r['negative_shear']:4d}")
    e = js.exponents
    print("(G/B: mean over packings of G/B; <Gu>/<G>: ratio of the means; G<0: packings with a "
          "negative pure or simple shear modulus, unstable to that shear at fixed box shape)")
    print(f"fits (bootstrap over {js.samples} packings, {args.n_boot} resamples; Δz, G and G/B "
          f"where mean excess contacts >= {args.min_excess:g}):")
    lines = [("Δz ∝ p^a", "excess_coordination"), ("B ∝ p^c", "bulk_modulus"),
             ("G ∝ p^g  (packing)", "shear_modulus"),
             ("G ∝ p^g  (unstressed network)", "shear_modulus_unstressed"),
             ("G/B ∝ Δz^r  (packing)", "ratio_vs_excess"),
             ("G/B ∝ Δz^r  (unstressed network)", "ratio_vs_excess_unstressed")]
    for label, key in lines:
        f = e[key]
        pub = "" if math.isnan(f.published) else f"  published {f.published:g}"
        print(f"  {label:34s} {f.exponent:7.3f} ± {f.exponent_err:.3f}   window "
              f"[{f.window[0]:.3g}, {f.window[1]:.3g}], {f.points} points{pub}")
    print(f"  φ_c = {js.phi_c:.4f} ± {js.phi_c_err:.4f}, z_c = {js.z_c:.3f} ± {js.z_c_err:.3f}")
    if args.json:
        out = {"grains": args.grains, "contact": args.contact, "samples": args.samples,
               "seed": args.seed, "pressures": [float(x) for x in p], "min_excess":
               args.min_excess, "n_boot": args.n_boot, "converged_points": int(conv.sum()),
               "trusted_points": int(trusted.sum()), "points": int(conv.size),
               "table": rows, "phi_c": [js.phi_c, js.phi_c_err], "z_c": [js.z_c, js.z_c_err],
               "fits": {k: {"exponent": f.exponent, "err": f.exponent_err,
                            "published": None if math.isnan(f.published) else f.published,
                            "window": list(f.window), "points": f.points}
                        for k, f in e.items()}}
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
