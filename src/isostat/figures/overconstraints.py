"""Figure 6 — overconstraints kill criticality (paper Fig. "deltaov"): P_h(δy) at
O_v = 0.02 versus O_v = 0 on systems of height 100."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 6
NAME = "overconstraints"
TITLE = "Overconstraints kill criticality: P_h(δy) at O_v = 0.02 versus O_v = 0"
PRESETS = {
    "test": {"size": 20, "heights": [4, 10, 18], "ov": 0.02, "samples": 3, "seed": 6,
             "executor": "serial", "stress_size": 16, "stress_samples": 2},
    "quick": {"size": 60, "heights": [10, 20, 30, 40, 58], "ov": 0.02, "samples": 30, "seed": 6,
              "executor": "auto", "stress_size": 60, "stress_samples": 6},
    "paper": {"size": 100, "heights": [10, 20, 40, 60, 80, 98], "ov": 0.02, "samples": 400,
              "seed": 6, "executor": "auto", "stress_size": 100, "stress_samples": 40},
    "large": {"size": 200, "heights": [20, 50, 100, 150, 198], "ov": 0.02, "samples": 400,
              "seed": 6, "executor": "auto", "stress_size": 200, "stress_samples": 40},
}


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.ensemble import DistributionTask, run_ensemble
    from isostat.reproduce import save_data

    L = params["size"]
    arrays = {}
    for tag, ov in (("iso", 0.0), ("ov", params["ov"])):
        task = DistributionTask(L, L, tuple(params["heights"]), ov=ov, hist_log10_min=-16,
                                hist_log10_max=20)
        res = run_ensemble(task, params["samples"], params["seed"], executor=params["executor"],
                           resume_dir=workdir / "runs" / tag)
        arrays["edges"] = task.edges()
        for k in ("zero", "positive", "negative", "cone_sites", "log10_cutoff", "trusted"):
            arrays[f"{k}_{tag}"] = res.data[k]
        log(f"    O_v = {ov:g}: {res.seconds:.1f} s")
    arrays.update(_stress_decay(params))
    save_data(workdir, arrays, dict(params))


def _stress_decay(params: dict) -> dict:
    """Paper §3: stretch one bond in the middle; mean |δf| and |δ| versus distance.

    Isostatic networks: no other force changes (stresses uncorrelated), displacements
    spread; overconstrained: forces change far away, displacements decay.  Averaged
    over ``stress_samples`` realisations; the stretched bond is the first support of
    the site in the middle of the lattice.
    """
    from isostat.elasticity import decay_profile, stress_response
    from isostat.network import SUPPORTS, generate_network
    from isostat.observables import sample_seed

    L = params["stress_size"]
    out = {}
    for tag, ov in (("iso", 0.0), ("ov", params["ov"])):
        df, du, dmax_far = [], [], []
        for k in range(params["stress_samples"]):
            net = generate_network(L, L, ov=ov, seed=sample_seed(params["seed"] + 1, k))
            i, r = L // 2, L // 2
            kind = int(np.flatnonzero(SUPPORTS[net.config[r, i]])[0])
            b = net.bond_arrays()
            bond = int(np.flatnonzero((b.upper == r * L + i) & (b.kind == kind))[0])
            fw = net.framework()
            resp = stress_response(fw, bond, 1.0)
            prof = decay_profile(fw, resp, bin_width=2.0, max_distance=L / 2)
            df.append(prof.force_change)
            du.append(prof.displacement)
            dmax_far.append(float(np.max(np.abs(np.delete(resp.force_change, bond)))))
        out[f"stress_distance_{tag}"] = prof.distance
        out[f"stress_force_change_{tag}"] = np.nanmean(np.array(df), axis=0)
        out[f"stress_displacement_{tag}"] = np.nanmean(np.array(du), axis=0)
        out[f"stress_max_other_force_change_{tag}"] = np.array(dmax_far)
    return out


def _analyse(a, m, tag):
    from isostat.observables import analyse_distribution, growth_rate

    rows = analyse_distribution(m["heights"], a["edges"], a[f"zero_{tag}"], a[f"positive_{tag}"],
                                a[f"negative_{tag}"], a[f"cone_sites_{tag}"],
                                a[f"log10_cutoff_{tag}"], fit_window=(-20, -19))
    g = growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                    [r.log10_cutoff_err for r in rows])
    return rows, g


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.6))
    cmap = plt.get_cmap("viridis")
    for ax, tag, label in ((axes[0], "ov", f"$O_v$ = {m['ov']:g}"), (axes[1], "iso", "$O_v$ = 0")):
        rows, _ = _analyse(a, m, tag)
        for k, r in enumerate(rows):
            ok = np.isfinite(r.log10_density_positive)
            ax.plot(r.log10_centre[ok], r.log10_density_positive[ok], "-",
                    color=cmap(k / max(1, len(rows) - 1)), label=f"h = {r.height}")
        ax.set_xlabel(r"$\log_{10}\delta y$ ($\delta y > 0$)")
        ax.set_title(f"{label}, H = W = {m['size']}")
        ax.legend(fontsize=8)
    axes[0].set_ylabel(r"$\log_{10} P_h(\delta y)$")
    cx = axes[2]
    for tag, c, label in (("iso", "C0", "$O_v$ = 0"), ("ov", "C3", f"$O_v$ = {m['ov']:g}")):
        d = a[f"stress_distance_{tag}"]
        f = np.maximum(a[f"stress_force_change_{tag}"], 1e-18)
        u = a[f"stress_displacement_{tag}"]
        cx.semilogy(d, f, "-o", color=c, ms=3, label=rf"$|\delta f|$, {label}")
        cx.semilogy(d, u, "--s", color=c, ms=3, label=rf"$|\delta|$, {label}")
    cx.set_xlabel("distance from the stretched bond (bond lengths)")
    cx.set_ylabel(r"mean $|\delta f|$ (units of $k\,\epsilon$), mean $|\delta|$ (units of $\epsilon$)")
    cx.set_title(f"(c) one bond stretched, L = {m['stress_size']}: stresses vs displacements")
    cx.legend(fontsize=7)
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    rows_ov, g_ov = _analyse(a, m, "ov")
    rows_iso, g_iso = _analyse(a, m, "iso")
    untrusted = int((~a["trusted_ov"].astype(bool)).sum())
    fo, uo = a["stress_force_change_ov"], a["stress_displacement_ov"]
    ok = np.isfinite(fo) & np.isfinite(uo)
    far = (float(fo[ok][0]), float(fo[ok][-1]), float(uo[ok][0]), float(uo[ok][-1]))
    bounded = g_ov.slope < 3 * g_ov.slope_err and g_ov.slope < 0.25 * g_iso.slope
    if g_ov.slope + 2 * g_ov.slope_err < 0:
        decrease = "yes"
    elif g_ov.slope - 2 * g_ov.slope_err > 0:
        decrease = "no: the cutoff grows (slowly) with h at this size"
    else:
        decrease = "inconclusive: flat within 2σ at this size (bounded, not visibly decreasing)"
    table = [
        ClaimRow(f"With overconstraints (O_v = {m['ov']:g}) P_h(δy) has a size-independent "
                 "bound",
                 f"log10 δ_M changes by {fmt_pm(g_ov.slope, g_ov.slope_err, 4)} per row "
                 f"(δ_M = 10^{rows_ov[0].log10_cutoff:.2f} at h = {rows_ov[0].height}, "
                 f"10^{rows_ov[-1].log10_cutoff:.2f} at h = {rows_ov[-1].height}), against "
                 f"{fmt_pm(g_iso.slope, g_iso.slope_err, 4)} at O_v = 0",
                 "yes" if bounded else "no"),
        ClaimRow("... and induced displacements decrease with distance, as in an elastic "
                 "continuum", f"slope {fmt_pm(g_ov.slope, g_ov.slope_err, 4)} decades per row",
                 decrease),
        ClaimRow("At O_v = 0 the distribution gets broader with distance (pantographs)",
                 f"log10 δ_M grows by {fmt_pm(g_iso.slope, g_iso.slope_err, 4)} per row",
                 "yes" if g_iso.slope > 3 * g_iso.slope_err else "no"),
        ClaimRow("On isostatic networks stretching a bond changes no other bond's force "
                 "(stresses are uncorrelated)",
                 f"O_v = 0: max |δf| on the other bonds "
                 f"{float(np.max(a['stress_max_other_force_change_iso'])):.1e} (rounding), over "
                 f"{len(a['stress_max_other_force_change_iso'])} networks of {m['stress_size']}²",
                 "yes" if float(np.max(a["stress_max_other_force_change_iso"])) < 1e-9 else "no"),
        ClaimRow("With overconstraints stresses change far from the stretched bond, while "
                 "displacements decay fast",
                 f"O_v = {m['ov']:g}: mean |δf| {far[0]:.2g} → {far[1]:.2g} (×{far[1] / far[0]:.2g}), "
                 f"mean |δ| {far[2]:.2g} → {far[3]:.2g} (×{far[3] / far[2]:.2g}) from the first to "
                 f"the last distance bin (≈ {m['stress_size'] // 2} bond lengths)",
                 "yes" if far[1] / far[0] > far[3] / far[2] else
                 "partly: forces do change far away (zero at O_v = 0), but at this size and "
                 "O_v they decay faster than the displacements"),
        ClaimRow("(method) elastic solutions trusted",
                 f"{untrusted} of {len(a['trusted_ov'])} samples untrusted",
                 "yes" if untrusted == 0 else "partly"),
    ]
    para = ("The same perturbation and observable as figure 5, on square systems of height "
            f"{m['size']}. With a small density of overconstraints the displacement "
            "distribution narrows with height, like an elastic continuum, while the isostatic "
            "network's distribution broadens. For the elastic field 'δy = 0' is taken as "
            "|δy| ≤ 1e-12 max|δy| (the weight at zero is exact only for the exact engine).")
    numbers = {"cutoff_growth_ov": g_ov.slope, "cutoff_growth_ov_err": g_ov.slope_err,
               "cutoff_growth_iso": g_iso.slope, "cutoff_growth_iso_err": g_iso.slope_err,
               "untrusted_samples": float(untrusted)}
    numbers = {k: v for k, v in numbers.items() if math.isfinite(v)}
    return FigureReport(NUMBER, TITLE, table, para, numbers)
