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

from isostat.ensemble.engine import run_ensemble
from isostat.figures import claims
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.claims import Claim, Measured, Sentence, says
from isostat.figures.data import load_data, save_data
from isostat.lattice import instability as lib
from isostat.lattice import observables
from isostat.lattice.instability import InstabilityTask, fit_depth_decay
from isostat.lattice.observables import DistributionTask
from isostat.packing import gravity
from isostat.packing.instability import PackingPerturbationTask
from isostat.stats import growth_rate, mean_sem, weighted_linear_fit

NUMBER = 11
NAME = "instability"
TITLE = "The instability itself: critical overloads, rearrangement cascades, perturbed packings"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "no figure of the paper (its §3.2 text); the perturbed packings beyond the paper"

PRESETS = {
    "test": {"heights": [10, 16], "samples": 4, "overloads": [1e-3, 1.0],
             "profile_overload": 1.0, "depth_min": 2, "ov": 0.1, "ov_heights": [8],
             "ov_samples": 2, "ov_overload": 1.0, "grains": 20, "stiffnesses": [1e4, 1e6],
             "packings": 2, "weight_sizes": [1e-2], "radius_sizes": [1e-3], "seed": 11},
    "quick": {"heights": [25, 50, 100, 200, 400], "samples": 40,
              "overloads": [1e-6, 1e-3, 1.0], "profile_overload": 1e-3, "depth_min": 20,
              "ov": 0.2, "ov_heights": [12, 24], "ov_samples": 8, "ov_overload": 1.0,
              "grains": 100, "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7], "packings": 4,
              "weight_sizes": [1e-3, 1e-1], "radius_sizes": [1e-3], "seed": 11},
    "paper": {"heights": [25, 50, 100, 200, 400, 800, 1600], "samples": 300,
              "overloads": [1e-9, 1e-6, 1e-3, 1e-1, 1.0], "profile_overload": 1e-3,
              "depth_min": 50, "ov": 0.2, "ov_heights": [8, 16, 24, 32, 40], "ov_samples": 40,
              "ov_overload": 1.0, "grains": 400, "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7],
              "packings": 16, "weight_sizes": [1e-4, 1e-2, 1e-1], "radius_sizes": [1e-4, 1e-3],
              "seed": 11},
    "large": {"heights": [100, 200, 400, 800, 1600, 3200, 10000], "samples": 100,
              "overloads": [1e-9, 1e-6, 1e-3, 1e-1, 1.0], "profile_overload": 1e-3,
              "depth_min": 100, "ov": 0.2, "ov_heights": [8, 16, 24, 32, 48, 64],
              "ov_samples": 60, "ov_overload": 1.0, "grains": 2000,
              "stiffnesses": [1e3, 1e4, 1e5, 1e6, 1e7], "packings": 16,
              "weight_sizes": [1e-4, 1e-2, 1e-1], "radius_sizes": [1e-4, 1e-3], "seed": 11},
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

    t0 = time.perf_counter()
    arrays = {}
    hmax = max(params["heights"])
    for H in params["heights"]:
        for dw in params["overloads"]:
            first = dw == params["profile_overload"]
            prof = H == hmax and first
            task = InstabilityTask(H, H, dw, profile=prof, critical=first)
            res = run_ensemble(task, params["samples"], params["seed"],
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
            res = run_ensemble(task, params["ov_samples"], params["seed"],
                               resume_dir=workdir / "runs" / f"ov{ov:g}_H{H}")
            for k in _FIELDS:
                arrays[f"ov_{k}_ov{ov:g}_H{H}"] = res.data[k]
    # The displacement cutoff δ_M(h) of the same pile size, for panel (a)'s comparison.
    heights = _cutoff_heights(params)
    res = run_ensemble(DistributionTask(hmax, hmax, heights), params["samples"],
                       params["seed"], resume_dir=workdir / "runs" / f"cutoff_H{hmax}")
    arrays["cutoff_heights"] = np.array(heights)
    arrays["cutoff_log10"] = res.data["log10_cutoff"]
    log(f"    O_v = {params['ov']:g} elastic active set done ({time.perf_counter() - t0:.1f} s)")
    for kind, sizes in (("weight", params["weight_sizes"]), ("radius", params["radius_sizes"])):
        for size in sizes:
            for k in params["stiffnesses"]:
                task = PackingPerturbationTask(params["grains"], k, size, kind=kind)
                res = run_ensemble(task, params["packings"], params["seed"],
                                   resume_dir=workdir / "runs" / f"{kind}{_tag(size)}_k{_tag(k)}")
                for f in _PACK_FIELDS:
                    arrays[f"pk_{f}_{kind}{_tag(size)}_k{_tag(k)}"] = res.data[f]
    log(f"    packings done ({time.perf_counter() - t0:.1f} s)")
    save_data(workdir, arrays, {**params, "seconds": time.perf_counter() - t0})


def _cutoff_heights(params) -> tuple:
    """Heights above the perturbed bond for the cutoff fit: the depth window of panel (a)."""
    hmax = max(params["heights"])
    lo = max(params["depth_min"], 2)
    step = max(1, (hmax - 2 - lo) // 40)
    return tuple(range(lo, hmax - 1, step))


# --------------------------------------------------------------------------- analysis


def _mean_sem(v):
    """Mean and standard error over realisations (:func:`isostat.stats.mean_sem`)."""
    return mean_sem(v)[:2]


def _per_sample_rate(x, rows):
    """Slope of ``rows[k]`` against ``x`` per realisation, then mean ± s.e. over them.

    Points of one realisation are correlated, so the error comes from the
    scatter of the per-realisation slopes (the independent unit).
    """
    slopes = [weighted_linear_fit(x, row).slope for row in np.asarray(rows, dtype=float)]
    return mean_sem(slopes)


def _analysis(a, m) -> dict:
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
    h = a["cutoff_heights"].astype(float)
    cut = np.where(np.isfinite(a["cutoff_log10"]), a["cutoff_log10"], np.nan)
    out["cutoff_h"] = h
    out["cutoff_mean"] = np.nanmean(cut, axis=0)
    out["cutoff_rate"], out["cutoff_rate_err"], _ = _per_sample_rate(h, cut)
    out["cutoff_intercept"] = weighted_linear_fit(h, out["cutoff_mean"]).intercept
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
        ovr[ov] = {"depth": d, "size": s, "sdepth": sd, "converged": conv,
                   "n": len(a[f"ov_converged_ov{ov:g}_H{m['ov_heights'][0]}"]),
                   # loaded-opening depth: tallest minus smallest pile, errors in quadrature
                   "growth": (float(sd[-1, 0] - sd[0, 0]),
                              float(math.hypot(*np.nan_to_num(sd[[0, -1], 1]))))}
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
    out["n"] = {"profile": int(a["profile"].shape[0]),
                "pile": len(a[f"exact_H{m['heights'][0]}_dw{dw0}"]),
                "ov": ovr[0.0]["n"], "packings": int(m["packings"])}
    return out


# --------------------------------------------------------------------------- plot


def _height_axis(ax, heights) -> None:
    """Log axis labelled at the computed heights only (no overlapping minor labels)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator([float(h) for h in heights]))
    ax.xaxis.set_major_formatter(_int_formatter())
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _int_formatter():
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda x, _: f"{x:g}")


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    r = _analysis(a, m)
    n = r["n"]
    plt = pyplot()
    # One row of two panels per line: readable at page width.
    fig, axs = plt.subplots(3, 2, figsize=(13, 14))
    (ax, bx), (cx, dx), (ex, fx) = axs
    fit = r["depth_fit"]
    ok = np.isfinite(fit.mean_log10)
    ax.errorbar(fit.depths[ok], fit.mean_log10[ok], yerr=fit.sem_log10[ok], fmt=".", ms=3,
                color="C0", alpha=0.6, label=r"$\langle\log_{10}\Delta w_c(\mathrm{depth})\rangle$")
    dd = fit.depths.astype(float)
    ax.plot(dd, fit.intercept - fit.rate * dd, "-", color="C0",
            label=f"fit: falls {fit.rate:.4f} ± {fit.rate_err:.4f} decades/row")
    ax.plot(dd, fit.intercept - r["cutoff_rate"] * dd, "k:",
            label=f"growth of the cutoff δ_M(h), same piles: {r['cutoff_rate']:.4f} ± "
                  f"{r['cutoff_rate_err']:.4f}")
    ax.set_xlabel("depth below the loaded top site (rows)")
    ax.set_ylabel(r"$\log_{10}$ critical overload $\Delta w_c / w$ at that depth")
    ax.set_title(f"(a) smallest overload making a bond at that depth tensile "
                 f"(H = W = {int(r['H'].max())})", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    note_samples(ax, f"n = {n['profile']} realisations", loc="upper right")

    H = r["H"]
    bx.errorbar(H, r["crit_mean"], yerr=r["crit_sem"], fmt="o", color="C0", capsize=3,
                label=r"$\langle\log_{10}\Delta w_c\rangle$ (top site; s.e.)")
    bx.plot(H, r["crit_median"], "s", mfc="none", color="C1", label="median")
    hf = r["h_fit"]
    bx.plot(H, hf.intercept + hf.slope * H, "-", color="C0",
            label=f"slope {hf.slope:.4f} ± {hf.slope_err:.4f} per row")
    bx.set_xlabel("pile height H (rows; W = H)")
    bx.set_ylabel(r"$\log_{10}\Delta w_c / w$")
    bx.set_title("(b) critical overload of a top site versus pile height", fontsize=10)
    bx.legend(fontsize=8, loc="lower left")
    note_samples(bx, f"n = {n['pile']} realisations per height", loc="upper right")

    for j, (dw, c) in enumerate(r["cascade"].items()):
        cx.errorbar(H, c["depth"][:, 0] / H, yerr=c["depth"][:, 1] / H, fmt="o-", ms=4,
                    color=f"C{j}", capsize=2, label=f"Δw = {dw:g}: any rearrangement")
        cx.errorbar(H, c["ldepth"][:, 0] / H, yerr=c["ldepth"][:, 1] / H, fmt="^--", ms=5,
                    mfc="none", color=f"C{j}", capsize=2, alpha=0.8,
                    label=f"Δw = {dw:g}: loaded contacts opened")
    _height_axis(cx, H)
    cx.set_xlabel("pile height H (rows; W = H)")
    cx.set_ylabel("mean depth reach / H")
    cx.set_title("(c) O_v = 0: rearrangement cascade of an overload on a top site",
                 fontsize=10)
    cx.legend(fontsize=7, loc="upper left")
    note_samples(cx, f"n = {n['pile']} realisations per point")

    Ho = np.array(m["ov_heights"], dtype=float)
    for j, (ov, c) in enumerate(r["ov"].items()):
        dx.errorbar(Ho, c["depth"][:, 0], yerr=c["depth"][:, 1], fmt="o-", color=f"C{j}",
                    capsize=3, label=f"O_v = {ov:g}: any rearrangement")
        dx.errorbar(Ho, c["sdepth"][:, 0], yerr=c["sdepth"][:, 1], fmt="s--", mfc="none",
                    color=f"C{j}", capsize=3, label=f"O_v = {ov:g}: loaded contacts opened")
    dx.plot(Ho, Ho - 2, "k:", label="depth = H - 2 (whole pile)")
    dx.set_xlabel("pile height H (rows; W = H)")
    dx.set_ylabel("depth reach (rows)")
    dx.set_title(f"(d) overload Δw = {m['ov_overload']:g}: O_v = {m['ov']:g} (elastic active "
                 f"set) vs O_v = 0", fontsize=10)
    dx.legend(fontsize=7, loc="upper left")
    note_samples(dx, f"n = {n['ov']} realisations per point")

    K = r["K"]
    for j, ((kind, size), rows) in enumerate(r["packings"].items()):
        ex.errorbar(K, rows[:, 0], yerr=np.nan_to_num(rows[:, 1]), fmt="o-", color=f"C{j}",
                    capsize=3, label=f"{kind} {size:g}")
        fx.errorbar(K, rows[:, 3], yerr=np.nan_to_num(rows[:, 4]), fmt="o-", color=f"C{j}",
                    capsize=3, label=f"{kind} {size:g}")
    for z in (ex, fx):
        z.set_xscale("log")
        z.set_xlabel("contact stiffness k (units w/d)")
        z.legend(fontsize=8, loc="upper left")
        note_samples(z, f"n = {n['packings']} packings per point")
    ex.set_ylabel("contacts opened + formed per perturbation")
    ex.set_title(f"(e) perturbed packings (N = {m['grains']} grains)", fontsize=10)
    fx.set_ylabel(r"$\langle\log_{10}$ amplification$\rangle$ = max|Δx| / (Δw/k or Δd/2)")
    fx.set_title("(f) displacement amplification of the perturbation", fontsize=10)
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    a, m = load_data(workdir)
    r = _analysis(a, m)
    n = r["n"]
    fit, hf = r["depth_fit"], r["h_fit"]
    H = r["H"]
    hmax, hmin = int(H.max()), int(H.min())
    h_window = f"H = {int(H[H >= H[1]].min()) if len(H) >= 3 else int(min(H[-2:]))}–{hmax}"

    c_unstable = Claim.judged(
        "unstable",
        "Isostatic packings are unstable: a positive overload at a random site often makes "
        "some bond tensile, so the pile must rearrange on the slightest change in load",
        [Measured(f"slope of <log10 Δw_c> of a top site versus H ({h_window})", hf.slope,
                  hf.slope_err, n["pile"], "decades/row", 4),
         Measured(f"median log10 Δw_c at H = {hmax}", r["crit_median"][-1], math.nan,
                  n["pile"], digits=1)],
        claims.at_most(hf.slope, hf.slope_err, 0.0, digits=4))
    c_rate = Claim.judged(
        "rate_equals_cutoff_growth",
        "The critical overload falls with depth at the rate the displacement cutoff δ_M(h) "
        "grows (our reading of the response identity f_b = Σ_i W_i δy_i^(b))",
        [Measured(f"fall of <log10 Δw_c(depth)> (depths {fit.depth_min}–{fit.depth_max}, "
                  f"H = {hmax})", fit.rate, fit.rate_err, fit.samples, "decades/row", 4),
         Measured(f"growth of <log10 δ_M(h)> (h = {int(r['cutoff_h'][0])}–"
                  f"{int(r['cutoff_h'][-1])}, same H)", r["cutoff_rate"], r["cutoff_rate_err"],
                  n["profile"], "decades/row", 4)],
        claims.within(fit.rate, fit.rate_err, r["cutoff_rate"],
                      target_error=r["cutoff_rate_err"], digits=4), kind="our check")
    rate_sigma = math.hypot(fit.rate_err, r["cutoff_rate_err"])
    # the smallest relative difference of the two rates this test would see at 2σ
    rate_resolution = (2 * rate_sigma / abs(r["cutoff_rate"])
                       if math.isfinite(rate_sigma) and r["cutoff_rate"] else math.nan)
    rate_test = (f"the test's σ = {rate_sigma:.4f} decades/row combines the depth fit "
                 f"({fit.samples} realisations) and the cutoff growth ({n['profile']} "
                 f"realisations); at 2σ it resolves only differences above "
                 f"{100 * rate_resolution:.0f} % of the rate")
    dw_small = min(m["overloads"])
    cs = r["cascade"][dw_small]
    c_cascade = Claim.judged(
        "tiny_overload_rearranges",
        f"Isostatic piles reorganise on the slightest change in load: a fixed tiny overload "
        f"(Δw = {dw_small:g} w on a top site) opens loaded contacts, deeper in taller piles",
        [Measured(f"depth reach of loaded contacts opened, H = {h}", d, e, n["pile"], "rows", 1)
         for h, (d, e) in zip(H.astype(int), cs["ldepth"])]
        + [Measured(f"fraction of piles with a loaded contact opened, H = {hmax}",
                    cs["lfraction"][-1], math.nan, n["pile"], digits=2)],
        claims.ordered([d for d, _ in cs["ldepth"]], [e for _, e in cs["ldepth"]],
                       increasing=True, labels=[f"H = {h}" for h in H.astype(int)]))
    ov0, ov1 = r["ov"][0.0], r["ov"][m["ov"]]
    Ho = [int(h) for h in m["ov_heights"]]
    if len(Ho) > 1:
        diff = ov1["growth"][0] - ov0["growth"][0]
        j_ov = claims.at_most(diff, math.hypot(ov1["growth"][1], ov0["growth"][1]), 0.0,
                              digits=2)
    else:
        j_ov = claims.not_comparable("one pile height only: no growth with H to compare")
    c_ov = Claim.judged(
        "overconstraints_stabilise",
        "With overconstraints (O_v > 0) the response is bounded: rearrangements need a finite "
        f"overload and stay bounded (tested here: loaded openings under Δw = "
        f"{m['ov_overload']:g} grow less from H = {Ho[0]} to {Ho[-1]} than at O_v = 0)",
        [Measured(f"O_v = {m['ov']:g}: growth of loaded-opening depth, H = {Ho[0]}→{Ho[-1]}",
                  *ov1["growth"], ov1["n"], "rows", 2),
         Measured(f"O_v = 0: growth of loaded-opening depth, H = {Ho[0]}→{Ho[-1]}",
                  *ov0["growth"], ov0["n"], "rows", 2),
         Measured(f"O_v = {m['ov']:g}: fraction of active-set runs converged",
                  float(np.mean(ov1["converged"])), math.nan, ov1["n"], digits=2)],
        j_ov)
    pk = r["packings"]
    K = r["K"]
    wkey = ("weight", min(m["weight_sizes"]))
    rows = pk[wkey]
    kmax = int(np.argmax(K))
    changed = int(round(rows[kmax, 2] * n["packings"]))
    c_pack = Claim.judged(
        "stiff_packings_rearrange",
        "Stiff packings are isostatic and so rearrange under arbitrarily small perturbations "
        f"(tested: an extra weight {wkey[1]:g} w on the top grain of the stiffest packings, "
        f"k = {K[kmax]:g})",
        [Measured(f"packings with a contact opened or formed (k = {K[kmax]:g})", changed,
                  math.nan, n["packings"], digits=0),
         Measured(f"excess contacts over isostatic before the perturbation (k = {K[kmax]:g})",
                  rows[kmax, 7], math.nan, n["packings"], digits=2),
         Measured(f"<log10 amplification> max|Δx| / (Δw/k) (k = {K[kmax]:g})", rows[kmax, 3],
                  rows[kmax, 4], n["packings"], digits=2)],
        claims.fraction_holds(changed, n["packings"], partly=0.5,
                              what="perturbed packings"))
    table = (c_unstable, c_rate, c_cascade, c_ov, c_pack)

    sentences = [
        Sentence(
            "Critical overload: an exact top-down stress-response pass per loaded site, the "
            "configuration held fixed (unit weights, exact while the dyadic values fit 53 "
            f"bits: exact in {100 * r['exact_fraction'][0]:.0f}% of piles at H = {hmin} and "
            f"{100 * r['exact_fraction'][-1]:.0f}% at H = {hmax}); errors are standard errors "
            "over realisations."),
        says(c_unstable,
             yes="The smallest extra weight on a top grain that drives some loaded bond below "
                 "it into tension falls exponentially with pile height ({value:.4f} ± "
                 "{error:.4f} decades per row), so large piles rearrange under vanishing "
                 "overloads.",
             partly="",
             inconclusive="The critical overload of a top site is not resolved to decrease "
                          "with H: the slope is within two errors of zero ({reason}).",
             no="The critical overload of a top site does not decrease with H here.",
             not_comparable="The critical overload cannot be judged ({reason})."),
        says(c_rate,
             yes="Its fall with depth and the growth of the displacement cutoff in the same "
                 "piles are equal within two combined errors ({reason}); " + rate_test + ".",
             partly="",
             inconclusive="Its fall with depth and the growth of the displacement cutoff in "
                          "the same piles differ by two to three combined errors ({reason}); "
                          + rate_test + ".",
             no="Its fall with depth differs from the growth of the displacement cutoff in "
                "the same piles ({reason}): the critical overload follows the largest "
                "response of one bond, the cutoff the largest displacement of a row.",
             not_comparable="The two rates cannot be compared ({reason})."),
        says(c_cascade,
             yes="A fixed tiny overload opens loaded contacts deeper in every taller pile "
                 "({reason}).",
             partly="A fixed tiny overload opens loaded contacts deeper in taller piles only "
                    "at some steps of H; at the others the reach does not change beyond two "
                    "errors ({reason}).",
             inconclusive="No step of H changes the depth reached by a fixed tiny overload "
                          "beyond two errors ({reason}).",
             no="A fixed tiny overload opens loaded contacts less deep in some taller pile "
                "than in a smaller one ({reason}).",
             not_comparable="The cascade cannot be judged ({reason})."),
        Sentence("With unit weights many grains sit at exact ties of the rule and carry a "
                 "zero-force contact; any overload flips them (no force jump), so even Δw → 0 "
                 "rearranges a few sites at O_v = 0; panel (c) therefore also shows loaded "
                 "contacts opened alone. The cascade rule keeps a grain's support while "
                 "compressive and otherwise lets the generation rule's own draw choose "
                 "(docs/model.md §9)."),
        says(c_ov,
             yes="With overconstraints the loaded openings grow less with H ({reason}).",
             partly="",
             inconclusive="With overconstraints the loaded openings do not grow measurably "
                          "differently with H at these small sizes ({reason}).",
             no="With overconstraints the loaded openings grow more with H at these small "
                "sizes ({reason}): the elastic response spreads beyond the isostatic cone.",
             not_comparable="Overconstraints cannot be judged here ({reason})."),
        Sentence(f"For O_v > 0 the cascade is a compression-only active set on the linear "
                 f"elastic network; only H ≤ {max(Ho)} is affordable, which limits what panel "
                 "(d) can say about boundedness."),
        says(c_pack,
             yes="Every stiff packing rearranged under the small extra weight.",
             partly="Some of the stiff packings rearranged under the small extra weight "
                    "(rearranged: {reason}).",
             inconclusive="",
             no=f"At N = {m['grains']} grains the stiff packings did not rearrange under the "
                "small extra weight (rearranged: {reason}), although their displacements are "
                "amplified: at this size the perturbation is below what they need to "
                "rearrange, while for the lattice model panel (b) shows that threshold "
                "falling exponentially with pile height.",
             not_comparable="The packings cannot be judged ({reason})."),
        Sentence("Packings: an extra weight on the top grain, or a change of its radius, "
                 "re-relaxed by the same FIRE + Newton minimiser to the first relaxation's "
                 "tolerance and compared with a null re-relaxation."),
    ]
    numbers = {"depth_rate": fit.rate, "depth_rate_err": fit.rate_err,
               "height_rate": -hf.slope, "height_rate_err": hf.slope_err,
               "cutoff_rate": r["cutoff_rate"], "cutoff_rate_err": r["cutoff_rate_err"],
               "ov_loaded_growth_ov0": ov0["growth"][0],
               "ov_loaded_growth_ov": ov1["growth"][0]}
    for h, mu, md in zip(H, r["crit_mean"], r["crit_median"]):
        numbers[f"mean_log10_critical_H{int(h)}"] = mu
        numbers[f"median_log10_critical_H{int(h)}"] = md
    for dw, c in r["cascade"].items():
        for h, d, sz, ld in zip(H, c["depth"][:, 0], c["size"][:, 0], c["ldepth"][:, 0]):
            numbers[f"reach_dw{_tag(dw)}_H{int(h)}"] = d
            numbers[f"loaded_reach_dw{_tag(dw)}_H{int(h)}"] = ld
            numbers[f"sites_dw{_tag(dw)}_H{int(h)}"] = sz
    for (kind, size), prow in pk.items():
        for k, row in zip(K, prow):
            numbers[f"pk_changed_{kind}{_tag(size)}_k{_tag(k)}"] = row[0]
            numbers[f"pk_log10_amp_{kind}{_tag(size)}_k{_tag(k)}"] = row[3]
    numbers = {k: float(v) for k, v in numbers.items() if np.isfinite(v)}
    samples = {"realisations per pile height and overload": n["pile"],
               "realisations of the depth profile and cutoff": n["profile"],
               "realisations per O_v point": n["ov"], "packings per stiffness": n["packings"]}
    return claims.FigureReport(NUMBER, TITLE, table, sentences, numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    parts = []
    for H in params["heights"]:
        parts += [ensemble(InstabilityTask(H, H, dw), params["samples"],
                           lib.estimated_resources(H, H, 1)) for dw in params["overloads"]]
    for ov in (0.0, params["ov"]):
        parts += [ensemble(InstabilityTask(H, H, params["ov_overload"], ov=ov),
                           params["ov_samples"], lib.estimated_resources(H, H, 1, ov=ov))
                  for H in params["ov_heights"]]
    hmax = max(params["heights"])
    parts.append(ensemble(DistributionTask(hmax, hmax, _cutoff_heights(params)),
                          params["samples"],
                          observables.estimated_resources(hmax, hmax, 1, distribution=True)))
    n_sizes = len(params["weight_sizes"]) + len(params["radius_sizes"])
    for k in params["stiffnesses"]:
        one = gravity.estimated_resources(params["grains"], stiffness=k)
        parts += [ensemble(PackingPerturbationTask(params["grains"], k, 1e-3), params["packings"],
                           one)] * n_sizes
    return total(parts)
