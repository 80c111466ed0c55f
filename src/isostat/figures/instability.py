"""Figure 11 — the instability itself: finite perturbations and the rearrangements they cause.

Panels: (a) the critical single-site overload per depth below a loaded top site,
``<log10 Δw_c(depth)>``, with its exponential rate against the growth rate of the
displacement cutoff (figure 5); (b) the critical overload of the top site versus
pile height ``H``; (c) the rearrangement cascade of a fixed overload at ``O_v = 0``:
depth reach and size versus ``H``; (d) ``O_v > 0`` against ``O_v = 0`` (elastic
active set, small systems); (e) perturbed disk packings: contacts opened + formed per
perturbation versus stiffness; (f) their displacement amplification.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 11
NAME = "instability"
TITLE = "The instability itself: critical overloads, rearrangement cascades, perturbed packings"

PRESETS = {
    "test": {"heights": [10, 16], "samples": 4, "overloads": [1e-3, 1.0],
             "profile_overload": 1.0, "depth_min": 2, "ov": 0.1, "ov_heights": [8],
             "ov_samples": 2, "ov_overload": 1.0, "grains": 20, "stiffnesses": [1e4, 1e6],
             "packings": 2, "weight_sizes": [1e-2], "radius_sizes": [1e-3], "seed": 11,
             "executor": "serial"},
    "quick": {"heights": [25, 50, 100, 200, 400], "samples": 40,
              "overloads": [1e-6, 1e-3, 1.0], "profile_overload": 1e-3, "depth_min": 20,
              "ov": 0.2, "ov_heights": [12, 24], "ov_samples": 8, "ov_overload": 1.0,
              "grains": 100, "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7], "packings": 4,
              "weight_sizes": [1e-3, 1e-1], "radius_sizes": [1e-3], "seed": 11,
              "executor": "serial"},
    "paper": {"heights": [25, 50, 100, 200, 400, 800, 1600], "samples": 300,
              "overloads": [1e-9, 1e-6, 1e-3, 1e-1, 1.0], "profile_overload": 1e-3,
              "depth_min": 50, "ov": 0.2, "ov_heights": [8, 16, 24, 32, 40], "ov_samples": 40,
              "ov_overload": 1.0, "grains": 400, "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7],
              "packings": 16, "weight_sizes": [1e-4, 1e-2, 1e-1], "radius_sizes": [1e-4, 1e-3],
              "seed": 11, "executor": "processes"},
    "large": {"heights": [100, 200, 400, 800, 1600, 3200, 10000], "samples": 100,
              "overloads": [1e-9, 1e-6, 1e-3, 1e-1, 1.0], "profile_overload": 1e-3,
              "depth_min": 100, "ov": 0.2, "ov_heights": [8, 16, 24, 32, 48, 64],
              "ov_samples": 60, "ov_overload": 1.0, "grains": 2000,
              "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7], "packings": 16,
              "weight_sizes": [1e-4, 1e-2, 1e-1], "radius_sizes": [1e-4, 1e-3], "seed": 11,
              "executor": "processes"},
}

_FIELDS = ("log10_critical", "critical_depth", "n_marginal", "rearranged_sites",
           "rearranged_depth", "rearranged_extent", "loaded_sites", "loaded_depth", "exact",
           "converged")
_PACK_FIELDS = ("contacts_opened", "contacts_formed", "perturbation_reach", "max_displacement",
                "amplification", "excess_before", "null_changed", "converged")


def _tag(x: float) -> str:
    return f"{x:.0e}".replace("+", "")


# --------------------------------------------------------------------------- compute


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    from isostat.ensemble import run_ensemble
    from isostat.instability import InstabilityTask
    from isostat.packing_instability import PackingPerturbationTask
    from isostat.reproduce import save_data

    t0 = time.perf_counter()
    ex = params["executor"]
    arrays = {}
    hmax = max(params["heights"])
    for H in params["heights"]:
        for dw in params["overloads"]:
            first = dw == params["profile_overload"]
            prof = H == hmax and first
            task = InstabilityTask(H, H, dw, profile=prof, critical=first)
            res = run_ensemble(task, params["samples"], params["seed"], executor=ex,
                               resume_dir=workdir / "runs" / f"H{H}_dw{_tag(dw)}")
            for k in _FIELDS:
                arrays[f"{k}_H{H}_dw{_tag(dw)}"] = res.data[k]
            if prof:
                arrays["profile"] = res.data["row_log10_critical"]
        log(f"    O_v = 0, H = {H}: {params['samples']} samples x {len(params['overloads'])} "
            f"overloads ({time.perf_counter() - t0:.1f} s so far)")
    for ov in (0.0, params["ov"]):
        for H in params["ov_heights"]:
            task = InstabilityTask(H, H, params["ov_overload"], ov=ov)
            res = run_ensemble(task, params["ov_samples"], params["seed"], executor=ex,
                               resume_dir=workdir / "runs" / f"ov{ov:g}_H{H}")
            for k in _FIELDS:
                arrays[f"ov_{k}_ov{ov:g}_H{H}"] = res.data[k]
    log(f"    O_v = {params['ov']:g} elastic active set done ({time.perf_counter() - t0:.1f} s)")
    for kind, sizes in (("weight", params["weight_sizes"]), ("radius", params["radius_sizes"])):
        for size in sizes:
            for k in params["stiffnesses"]:
                task = PackingPerturbationTask(params["grains"], k, size, kind=kind)
                res = run_ensemble(task, params["packings"], params["seed"], executor=ex,
                                   resume_dir=workdir / "runs" / f"{kind}{_tag(size)}_k{_tag(k)}")
                for f in _PACK_FIELDS:
                    arrays[f"pk_{f}_{kind}{_tag(size)}_k{_tag(k)}"] = res.data[f]
    log(f"    packings done ({time.perf_counter() - t0:.1f} s)")
    save_data(workdir, arrays, {**params, "seconds": time.perf_counter() - t0})


# --------------------------------------------------------------------------- analysis


def _mean_sem(v):
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), (float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan)


def _analysis(a, m) -> dict:
    from isostat.instability import DISPLACEMENT_CUTOFF_RATE, fit_depth_decay
    from isostat.observables import growth_rate

    H = np.array(m["heights"], dtype=float)
    hmax = int(H.max())
    out = {"H": H}
    fit = fit_depth_decay(a["profile"], hmax - 1, depth_min=m["depth_min"])
    out["depth_fit"] = fit
    dw0 = _tag(m["profile_overload"])
    crit = np.array([_mean_sem(a[f"log10_critical_H{h}_dw{dw0}"]) for h in m["heights"]])
    med = np.array([float(np.median(a[f"log10_critical_H{h}_dw{dw0}"]))
                    for h in m["heights"]])
    out["crit_mean"], out["crit_sem"], out["crit_median"] = crit[:, 0], crit[:, 1], med
    sel = H >= min(H[-2:]) if len(H) < 3 else H >= H[1]
    out["h_fit"] = growth_rate(H[sel], crit[sel, 0], crit[sel, 1])
    out["cutoff_rate"] = DISPLACEMENT_CUTOFF_RATE
    exact = np.array([np.mean(a[f"exact_H{h}_dw{dw0}"]) for h in m["heights"]])
    out["exact_fraction"] = exact
    casc = {}
    for dw in m["overloads"]:
        t = _tag(dw)
        depth = np.array([_mean_sem(np.maximum(a[f"rearranged_depth_H{h}_dw{t}"], 0))
                          for h in m["heights"]])
        size = np.array([_mean_sem(a[f"rearranged_sites_H{h}_dw{t}"]) for h in m["heights"]])
        frac = np.array([np.mean(a[f"rearranged_sites_H{h}_dw{t}"] > 0) for h in m["heights"]])
        ldepth = np.array([_mean_sem(np.maximum(a[f"loaded_depth_H{h}_dw{t}"], 0))
                           for h in m["heights"]])
        lfrac = np.array([np.mean(a[f"loaded_sites_H{h}_dw{t}"] > 0) for h in m["heights"]])
        casc[dw] = {"depth": depth, "size": size, "fraction": frac, "ldepth": ldepth,
                    "lfraction": lfrac}
    out["cascade"] = casc
    ovr = {}
    for ov in (0.0, m["ov"]):
        d = np.array([_mean_sem(np.maximum(a[f"ov_rearranged_depth_ov{ov:g}_H{h}"], 0))
                      for h in m["ov_heights"]])
        s = np.array([_mean_sem(a[f"ov_rearranged_sites_ov{ov:g}_H{h}"])
                      for h in m["ov_heights"]])
        sd = np.array([_mean_sem(np.maximum(a[f"ov_loaded_depth_ov{ov:g}_H{h}"], 0))
                       for h in m["ov_heights"]])
        conv = np.array([np.mean(a[f"ov_converged_ov{ov:g}_H{h}"]) for h in m["ov_heights"]])
        ovr[ov] = {"depth": d, "size": s, "sdepth": sd, "converged": conv}
    out["ov"] = ovr
    pk = {}
    K = np.array(m["stiffnesses"], dtype=float)
    for kind, sizes in (("weight", m["weight_sizes"]), ("radius", m["radius_sizes"])):
        for size in sizes:
            rows = []
            for k in m["stiffnesses"]:
                key = f"{kind}{_tag(size)}_k{_tag(k)}"
                ch = a[f"pk_contacts_opened_{key}"] + a[f"pk_contacts_formed_{key}"]
                rows.append((*_mean_sem(ch), float(np.mean(ch > 0)),
                             *_mean_sem(np.log10(a[f"pk_amplification_{key}"])),
                             *_mean_sem(a[f"pk_perturbation_reach_{key}"]),
                             float(np.mean(a[f"pk_excess_before_{key}"])),
                             float(np.mean(a[f"pk_converged_{key}"])),
                             float(np.sum(a[f"pk_null_changed_{key}"]))))
            pk[(kind, size)] = np.array(rows)
    out["K"] = K
    out["packings"] = pk
    return out


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    r = _analysis(a, m)
    plt = pyplot()
    fig, axs = plt.subplots(2, 3, figsize=(16, 9.5))
    (ax, bx, cx), (dx, ex, fx) = axs
    fit = r["depth_fit"]
    ok = np.isfinite(fit.mean_log10)
    ax.errorbar(fit.depths[ok], fit.mean_log10[ok], yerr=fit.sem_log10[ok], fmt=".", ms=3,
                color="C0", alpha=0.6, label=r"$\langle\log_{10}\Delta w_c(\mathrm{depth})\rangle$")
    dd = fit.depths.astype(float)
    ax.plot(dd, fit.intercept - fit.rate * dd, "-", color="C0",
            label=f"fit: {fit.rate:.4f} ± {fit.rate_err:.4f} decades/row")
    ax.plot(dd, fit.intercept - r["cutoff_rate"] * dd, "k:",
            label=f"cutoff growth of δ_M (fig. 5): {r['cutoff_rate']:.4f}")
    ax.set_xlabel("depth below the loaded top site (rows)")
    ax.set_ylabel(r"$\log_{10}$ critical overload $\Delta w_c / w$ at that depth")
    ax.set_title(f"(a) smallest overload making a bond at that depth tensile\n"
                 f"(H = W = {int(r['H'].max())}, {m['samples']} samples)", fontsize=9)
    ax.legend(fontsize=8)

    H = r["H"]
    bx.errorbar(H, r["crit_mean"], yerr=r["crit_sem"], fmt="o", color="C0", capsize=3,
                label=r"$\langle\log_{10}\Delta w_c\rangle$ (top site)")
    bx.plot(H, r["crit_median"], "s", mfc="none", color="C1", label="median")
    hf = r["h_fit"]
    bx.plot(H, hf.intercept + hf.slope * H, "-", color="C0",
            label=f"slope {hf.slope:.4f} ± {hf.slope_err:.4f} per row")
    bx.set_xlabel("pile height H (rows; W = H)")
    bx.set_ylabel(r"$\log_{10}\Delta w_c / w$")
    bx.set_title("(b) critical overload of a top site versus pile height", fontsize=9)
    bx.legend(fontsize=8)

    for j, (dw, c) in enumerate(r["cascade"].items()):
        cx.errorbar(H, c["depth"][:, 0] / H, yerr=c["depth"][:, 1] / H, fmt="o-", ms=4,
                    color=f"C{j}", capsize=2, label=f"Δw = {dw:g}: depth reach / H")
        cx.plot(H, c["ldepth"][:, 0] / H, "^--", mfc="none", color=f"C{j}", alpha=0.8)
    cx.set_xscale("log")
    cx.set_xlabel("pile height H (rows; W = H)")
    cx.set_ylabel("mean depth reach / H  (triangles: loaded contacts opened only)")
    cx.set_title("(c) O_v = 0: rearrangement cascade of an overload on a top site", fontsize=9)
    cx.legend(fontsize=7)

    Ho = np.array(m["ov_heights"], dtype=float)
    for j, (ov, c) in enumerate(r["ov"].items()):
        dx.errorbar(Ho, c["depth"][:, 0], yerr=c["depth"][:, 1], fmt="o-", color=f"C{j}",
                    capsize=3, label=f"O_v = {ov:g}: depth reach")
        dx.errorbar(Ho, c["sdepth"][:, 0], yerr=c["sdepth"][:, 1], fmt="s--", mfc="none",
                    color=f"C{j}", capsize=3,
                    label=f"O_v = {ov:g}: depth reach of loaded contacts opened")
    dx.plot(Ho, Ho - 2, "k:", label="depth = H - 2 (whole pile)")
    dx.set_xlabel("pile height H (rows; W = H)")
    dx.set_ylabel("depth reach (rows)")
    dx.set_title(f"(d) overload Δw = {m['ov_overload']:g}: O_v = {m['ov']:g} (elastic active "
                 f"set) vs O_v = 0", fontsize=9)
    dx.legend(fontsize=7)

    K = r["K"]
    for j, ((kind, size), rows) in enumerate(r["packings"].items()):
        ex.errorbar(K, rows[:, 0], yerr=rows[:, 1], fmt="o-", color=f"C{j}", capsize=3,
                    label=f"{kind} {size:g}")
        fx.errorbar(K, rows[:, 3], yerr=rows[:, 4], fmt="o-", color=f"C{j}", capsize=3,
                    label=f"{kind} {size:g}")
    for z in (ex, fx):
        z.set_xscale("log")
        z.set_xlabel("contact stiffness k (units w/d)")
        z.legend(fontsize=8)
    ex.set_ylabel("contacts opened + formed per perturbation")
    ex.set_title(f"(e) perturbed packings (N = {m['grains']}, {m['packings']} packings each)",
                 fontsize=9)
    fx.set_ylabel(r"$\langle\log_{10}$ amplification$\rangle$ = max|Δx| / (Δw/k or Δd/2)")
    fx.set_title("(f) displacement amplification of the perturbation", fontsize=9)
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    r = _analysis(a, m)
    fit, hf = r["depth_fit"], r["h_fit"]
    H = r["H"]
    hmax = int(H.max())
    dev = (fit.rate - r["cutoff_rate"]) / fit.rate_err if fit.rate_err > 0 else math.inf
    casc_small = r["cascade"][min(m["overloads"])]
    casc_big = r["cascade"][max(m["overloads"])]
    ov0, ov1 = r["ov"][0.0], r["ov"][m["ov"]]
    d0, d1 = ov0["depth"][:, 0], ov1["depth"][:, 0]
    s1 = ov1["sdepth"][:, 0]
    Ho = np.array(m["ov_heights"], dtype=float)
    s0 = ov0["sdepth"][:, 0]
    grow0 = float(np.polyfit(Ho, s0, 1)[0]) if len(Ho) > 1 else math.nan
    grow1 = float(np.polyfit(Ho, s1, 1)[0]) if len(Ho) > 1 else math.nan
    pk = r["packings"]
    K = r["K"]
    wkey = ("weight", min(m["weight_sizes"]))
    wrows = pk[wkey]
    table = [
        ClaimRow("Isostatic piles are unstable: an arbitrarily small extra load makes some "
                 "contact tensile, so the network must rearrange",
                 f"critical single-site overload of a top site: <log10 Δw_c> falls by "
                 f"{fmt_pm(-hf.slope, hf.slope_err, 4)} per row of pile height; at H = {hmax} "
                 f"the median Δw_c/w is 10^{r['crit_median'][-1]:.1f}",
                 "yes" if -hf.slope > 3 * hf.slope_err else "no"),
        ClaimRow("(implied) the instability is the exponential growth of the response "
                 "function; displacement cutoff δ_M grows by ~0.0173 decades/row (fig. 5)",
                 f"critical overload per depth falls by {fmt_pm(fit.rate, fit.rate_err, 4)} "
                 f"decades/row (depths {fit.depth_min}–{fit.depth_max}, H = {hmax}, "
                 f"{fit.samples} samples); {dev:+.1f} σ from 0.0173",
                 "yes" if abs(dev) < 3 else ("partly: same order, differs by "
                                             f"{abs(dev):.1f} σ")),
        ClaimRow("At O_v = 0 a fixed small perturbation rearranges the pile to a depth that "
                 "grows without bound with H",
                 f"Δw = {min(m['overloads']):g}: depth reach / H = "
                 + ", ".join(f"{x:.2f}" for x in casc_small['depth'][:, 0] / H)
                 + f" for H = {', '.join(str(int(h)) for h in H)}; counting only loaded "
                 "contacts opened (not marginal ties): "
                 + ", ".join(f"{x:.2f}" for x in casc_small['ldepth'][:, 0] / H)
                 + " (fraction of samples "
                 + ", ".join(f"{x:.2f}" for x in casc_small['lfraction'])
                 + f"); Δw = {max(m['overloads']):g}: loaded reach / H "
                 + ", ".join(f"{x:.2f}" for x in casc_big['ldepth'][:, 0] / H),
                 "yes" if casc_small["ldepth"][-1, 0] > casc_small["ldepth"][0, 0] + 3 *
                 (casc_small["ldepth"][-1, 1] + casc_small["ldepth"][0, 1]) else "no"),
        ClaimRow("Overconstraints (O_v > 0) stabilise: rearrangements stay bounded",
                 f"small systems H = {', '.join(str(int(h)) for h in Ho)}, Δw = "
                 f"{m['ov_overload']:g}: depth reach at O_v = {m['ov']:g}: "
                 + ", ".join(f"{x:.1f}" for x in d1) + " rows (loaded contacts opened only: "
                 + ", ".join(f"{x:.1f}" for x in s1) + ") vs O_v = 0: "
                 + ", ".join(f"{x:.1f}" for x in d0) + " (loaded: "
                 + ", ".join(f"{x:.1f}" for x in s0) + ")"
                 + f" (loaded openings: slopes {grow1:.2f} vs {grow0:.2f} rows/row); active set "
                 "converged in "
                 f"{100 * float(np.mean(ov1['converged'])):.0f}% of samples",
                 ("partly: loaded openings reach less deep and grow more slowly with "
                  "O_v > 0, but only small sizes are affordable and zero-force contacts "
                  "(redundant bonds, ties) open everywhere the elastic response reaches"
                  if grow1 < 0.5 * grow0 else
                  ("no at these sizes: O_v > 0 opens loaded contacts deeper than O_v = 0 "
                   "(the elastic response spreads beyond the isostatic cone; zero-force "
                   "redundant bonds open at any Δw); boundedness is not "
                   f"testable at H ≤ {int(Ho.max())}" if np.mean(s1) > np.mean(s0) else
                   "not shown: sizes too small to separate bounded from growing"))),
        ClaimRow("Stiff (isostatic) packings rearrange under arbitrarily small perturbations",
                 f"extra weight {wkey[1]:g} on the top grain, N = {m['grains']}: contacts "
                 f"changed per perturbation "
                 + ", ".join(f"{x:.2f}" for x in wrows[:, 0]) + " for k = "
                 + ", ".join(f"{k:g}" for k in K) + "; fraction of packings with a change "
                 + ", ".join(f"{x:.2f}" for x in wrows[:, 2])
                 + "; mean log10 amplification "
                 + ", ".join(f"{x:.2f}" for x in wrows[:, 3]),
                 "partly: displacements are amplified (max|Δx| ≫ Δw/k) but small "
                 "perturbations rarely change contacts at this N"),
    ]
    para = (
        "Critical overload (exact top-down stress-response pass per loaded site, "
        "configurations fixed; unit weights, exact while the dyadic values fit 53 bits, "
        f"exact in {100 * r['exact_fraction'][0]:.0f}% of samples at H = {int(H[0])} and "
        f"{100 * r['exact_fraction'][-1]:.0f}% at H = {hmax}): the smallest extra weight on a "
        "top grain that drives some loaded bond below it into tension falls exponentially "
        "with the depth of that bond and hence with pile height — the instability the paper "
        "infers from the response identity, measured directly. The rate is compared with "
        "the growth of the displacement cutoff of figure 5, as the response identity says "
        "it should be (the response to a load is the displacement field of a stretched "
        "bond). With unit weights many grains sit at exact ties of the rule and carry a "
        "zero-force contact (marginal); any overload flips them (L ↔ R, no force jump), so "
        "even Δw → 0 rearranges a few sites at O_v = 0 — with random weights it rearranges "
        "nothing (tested). The cascade rule keeps a grain's support while compressive and "
        "otherwise lets the generation rule's own draw choose (docs/model.md §9). "
        "For O_v > 0 the cascade is a compression-only active set on the linear elastic "
        "network (topmost tensile row opened first; oscillating marginal grains held on S "
        "and reported); only small systems are affordable, which limits what panel (d) can "
        "say. Packings: an extra weight on the top grain, or a change of its radius, "
        "re-relaxed by the same FIRE + Newton minimiser to the first relaxation's "
        "tolerance and compared with a null re-relaxation.")
    numbers = {"depth_rate": fit.rate, "depth_rate_err": fit.rate_err,
               "height_rate": -hf.slope, "height_rate_err": hf.slope_err,
               "cutoff_rate": r["cutoff_rate"], "depth_rate_sigma_from_cutoff": dev,
               "ov_depth_slope_ov0": grow0, "ov_depth_slope_ov": grow1}
    for h, mu, md in zip(H, r["crit_mean"], r["crit_median"]):
        numbers[f"mean_log10_critical_H{int(h)}"] = mu
        numbers[f"median_log10_critical_H{int(h)}"] = md
    for dw, c in r["cascade"].items():
        for h, d, s in zip(H, c["depth"][:, 0], c["size"][:, 0]):
            numbers[f"reach_dw{_tag(dw)}_H{int(h)}"] = d
            numbers[f"sites_dw{_tag(dw)}_H{int(h)}"] = s
    for (kind, size), rows in pk.items():
        for k, row in zip(K, rows):
            numbers[f"pk_changed_{kind}{_tag(size)}_k{_tag(k)}"] = row[0]
            numbers[f"pk_log10_amp_{kind}{_tag(size)}_k{_tag(k)}"] = row[3]
    numbers = {k: float(v) for k, v in numbers.items() if np.isfinite(v)}
    return FigureReport(NUMBER, TITLE, table, para, numbers)
