"""Issue 28 part 4: the 3D physics, measured; prints every figure and saves JSON.

    PYTHONPATH=src python benchmarks/d3_physics.py PART OUTDIR [--quick]

PART: ``critical`` (critical overload vs H, 3D and 2D), ``saturation`` (D_z(H) at O_v > 0,
elastic solve), ``theta`` (theta_3D at h = 190 of W = H = 200 with the window
systematic), ``forces`` (P(f) and the zero-force share).
"""

import json
import math
import sys
import time

import numpy as np

from isostat import ensemble, lattice, lattice3d
from isostat.stats import mean_sem

OPT = ensemble.EnsembleOptions(workers=1, progress=False)


def save(outdir, name, rec):
    with open(f"{outdir}/{name}.json", "w") as fh:
        json.dump(rec, fh, indent=1, default=float)
    print(json.dumps(rec, default=float)[:4000], flush=True)


def critical(outdir, quick):
    plan = [(10, 40), (20, 40)] if quick else [(10, 100), (20, 100), (40, 100), (80, 60),
                                                (120, 30), (160, 20), (200, 20)]
    rows = []
    for L, n in plan:
        t = time.perf_counter()
        r3 = ensemble.run_ensemble(lattice3d.CriticalOverloadTask3D(L, L), n, 0, options=OPT)
        lg = np.asarray(r3.data["log10_critical"], float)
        fin = lg[np.isfinite(lg)]
        m3, e3, _ = mean_sem(fin)
        dep = np.asarray(r3.data["critical_depth"], float)[np.isfinite(lg)]
        c2 = [lattice.instability.critical_overload(L, L, seed=s) for s in range(200)]
        lg2 = np.array([c.log10 for c in c2])
        f2 = lg2[np.isfinite(lg2)]
        m2, e2, _ = mean_sem(f2)
        row = {"L": L, "samples_3d": n, "mean_log10_3d": m3, "sem_3d": e3,
               "median_log10_3d": float(np.median(fin)), "none_3d": int(lg.size - fin.size),
               "depth_mean_3d": float(dep.mean()),
               "samples_2d": 200, "mean_log10_2d": m2, "sem_2d": e2,
               "none_2d": int(lg2.size - f2.size),
               "seconds_3d": time.perf_counter() - t}
        if L >= 40:
            prof = np.asarray(r3.data["layer_log10_critical"], float).reshape(n, L)
            fit = lattice3d.fit_depth_decay(prof, L - 1, depth_min=L // 4)
            row.update(depth_rate_3d=fit.rate, depth_rate_3d_err=fit.rate_err)
            p2 = np.array([c.row_log10 for c in c2])
            fit2 = lattice.instability.fit_depth_decay(p2, L - 1, depth_min=L // 4)
            row.update(depth_rate_2d=fit2.rate, depth_rate_2d_err=fit2.rate_err)
        rows.append(row)
        print(row, flush=True)
    Ls = np.array([r["L"] for r in rows], float)
    out = {"rows": rows}
    for d in ("3d", "2d"):
        y = np.array([r[f"mean_log10_{d}"] for r in rows])
        e = np.array([r[f"sem_{d}"] for r in rows])
        sel = Ls >= 20
        if sel.sum() >= 2:
            g = __import__("isostat").stats.growth_rate(Ls[sel], y[sel], e[sel])
            out[f"slope_per_layer_{d}"] = g.slope
            out[f"slope_per_layer_{d}_err"] = g.slope_err
    save(outdir, "critical", out)


def saturation(outdir, quick):
    plan = [(6, 6), (8, 6)] if quick else [(8, 20), (12, 20), (16, 16), (24, 10), (32, 6),
                                           (40, 4)]
    out = {"rows": []}
    for ov in (0.1, 0.3) if not quick else (0.2,):
        for L, n in plan:
            t = time.perf_counter()
            r = ensemble.run_ensemble(lattice3d.ElasticSusceptibilityTask3D(L, L, ov=ov), n, 0,
                                      options=OPT)
            lg = np.asarray(r.data["log10_Dz"], float)
            m, e, _ = mean_sem(lg[np.isfinite(lg)])
            ci = __import__("isostat").stats.bootstrap_log10_mean(lg, seed=0)
            row = {"ov": ov, "L": L, "samples": n, "mean_log10_Dz": m, "sem": e,
                   "median_log10_Dz": float(np.median(lg)),
                   "log10_mean_Dz": float(np.log10(np.mean(10.0 ** lg))) if np.all(
                       np.isfinite(lg)) else math.nan, "ci95": list(ci),
                   "untrusted": int(np.sum(~np.asarray(r.data["trusted"], bool))),
                   "max_residual": float(np.max(r.data["residual"])),
                   "seconds": time.perf_counter() - t}
            out["rows"].append(row)
            print(row, flush=True)
            save(outdir, "saturation", out)
    # O_v = 0 at the same sizes (exact engine) for the comparison
    for L, n in plan:
        r = ensemble.run_ensemble(lattice3d.SusceptibilityTask3D(L, L), max(n, 20), 0,
                                  options=OPT)
        lg = np.asarray(r.data["log10_Dz"], float)
        m, e, _ = mean_sem(lg[np.isfinite(lg)])
        out["rows"].append({"ov": 0.0, "L": L, "samples": max(n, 20), "mean_log10_Dz": m,
                            "median_log10_Dz": float(np.median(lg)),
                            "sem": e})
    save(outdir, "saturation", out)


def theta(outdir, quick):
    L, n, h = (40, 10, 36) if quick else (200, 100, 190)
    task = lattice3d.DistributionTask3D(L, L, (h,))
    r = ensemble.run_ensemble(task, n, 0, options=OPT)
    d = r.data
    out = {"L": L, "samples": n, "h": h, "windows": []}
    edges = task.edges()
    base = lattice.analyse_distribution([h], edges, d["zero"], d["positive"], d["negative"],
                                        d["cone_sites"], d["log10_cutoff"])[0]
    out.update(theta_default=base.theta, theta_default_err=base.theta_err,
               default_window=list(base.fit_window), zero_weight=base.zero_weight,
               log10_cutoff=base.log10_cutoff)
    hi = base.log10_cutoff
    for width in (3, 4, 5, 6, 8):
        for shift in (0, 1, 2):
            w = (hi - shift - width, hi - shift)
            try:
                a = lattice.analyse_distribution([h], edges, d["zero"], d["positive"],
                                                 d["negative"], d["cone_sites"],
                                                 d["log10_cutoff"], fit_window=w)[0]
                out["windows"].append({"window": list(w), "theta": a.theta,
                                       "theta_err": a.theta_err})
            except ValueError as exc:
                out["windows"].append({"window": list(w), "error": str(exc)})
    th = np.array([x["theta"] for x in out["windows"] if "theta" in x and
                   math.isfinite(x["theta"])])
    out["theta_window_min"] = float(th.min()) if th.size else math.nan
    out["theta_window_max"] = float(th.max()) if th.size else math.nan
    out["theta_window_std"] = float(th.std()) if th.size else math.nan
    save(outdir, "theta", out)


def forces(outdir, quick):
    L, n = (20, 4) if quick else (100, 10)
    piles = [lattice3d.generate_pile(L, L, seed=s) for s in range(n)]
    depths = (L // 10, L // 2, L - 10)
    out = {"L": L, "samples": n, "per_depth": []}
    for dd in depths:
        fd = lattice3d.force_distribution(piles, (dd,), bins=60, q_max=6.0)
        c = 0.5 * (fd.edges[1:] + fd.edges[:-1])
        sel = (c > 1.5) & (c < 4.5) & (fd.density > 0)
        slope = float(np.polyfit(c[sel], np.log(fd.density[sel]), 1)[0]) if sel.sum() > 3 \
            else math.nan
        out["per_depth"].append({"depth": dd, "zero_share": fd.zero_share,
                                 "density_first_bins": fd.density[:5].tolist(),
                                 "density": fd.density.tolist(), "edges": fd.edges.tolist(),
                                 "tail_log_slope_1.5_4.5": slope,
                                 "peak_q": float(c[np.argmax(fd.density[1:]) + 1]),
                                 "mean_force": float(fd.mean_force[0])})
    out["zero_force_share_piles"] = float(np.mean([lattice3d.zero_force_share(p)
                                                   for p in piles]))
    save(outdir, "forces", out)


if __name__ == "__main__":
    part, outdir = sys.argv[1], sys.argv[2]
    {"critical": critical, "saturation": saturation, "theta": theta,
     "forces": forces}[part](outdir, "--quick" in sys.argv)
