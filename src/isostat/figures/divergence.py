"""Figure 4 — exponential divergence of D_y with H at O_v = 0 (paper Fig. "results_cd" a)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 4
NAME = "divergence"
TITLE = "Exponential divergence of the susceptibility at O_v = 0"
PRESETS = {
    "test": {"heights": [12, 24, 50], "samples": 6, "seed": 4, "fit_min_height": 12,
             "executor": "serial"},
    "quick": {"heights": [12, 24, 50, 100, 200, 400], "samples": 60, "seed": 4,
              "fit_min_height": 50, "executor": "serial"},
    "paper": {"heights": [12, 24, 50, 100, 200, 400, 700, 1000, 1500, 2000], "samples": 400,
              "seed": 4, "fit_min_height": 100, "executor": "auto"},
    "large": {"heights": [100, 200, 500, 1000, 2000, 4000, 7000, 10000], "samples": 200,
              "seed": 4, "fit_min_height": 500, "executor": "auto"},
}


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.ensemble import SusceptibilityTask, run_ensemble
    from isostat.reproduce import save_data

    arrays = {}
    for H in params["heights"]:
        res = run_ensemble(SusceptibilityTask(H, H), params["samples"], params["seed"],
                           executor=params["executor"], resume_dir=workdir / "runs" / f"H{H}")
        arrays[f"log10_Dy_H{H}"] = res.data["log10_Dy"]
        log(f"    H = {H}: {params['samples']} samples in {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


def _summaries(arrays, heights):
    from isostat.observables import bootstrap_log10_mean, summarize_log_values

    rows = []
    for H in heights:
        lv = arrays[f"log10_Dy_H{H}"]
        s = summarize_log_values(lv)
        lo, hi = bootstrap_log10_mean(lv, seed=H)
        n_pos = int(np.isfinite(lv).sum())
        rows.append({"H": H, "log10_mean": s.log10_mean, "ci_lo": lo, "ci_hi": hi,
                     "mean_log10": s.mean_log10,
                     "mean_log10_err": s.std_log10 / math.sqrt(max(n_pos, 1)),
                     "log10_median": s.log10_median, "zero_fraction": s.zero_fraction})
    return rows


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.observables import growth_rate
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    rows = _summaries(a, m["heights"])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    H = np.array([r["H"] for r in rows], dtype=float)
    mean = np.array([r["log10_mean"] for r in rows])
    err = np.array([[r["log10_mean"] - r["ci_lo"] for r in rows],
                    [r["ci_hi"] - r["log10_mean"] for r in rows]])
    typ = np.array([r["mean_log10"] for r in rows])
    typ_err = np.array([r["mean_log10_err"] for r in rows])
    ax.errorbar(H, mean, yerr=err, fmt="o", color="C0", capsize=3,
                label=r"$\log_{10}\langle D_y\rangle$ (95% bootstrap CI)")
    ax.errorbar(H, typ, yerr=typ_err, fmt="s", color="C1", capsize=3,
                label=r"$\langle\log_{10} D_y\rangle$ (typical, $D_y>0$)")
    sel = H >= m["fit_min_height"]
    for y, e, c in ((mean, err.mean(axis=0), "C0"), (typ, typ_err, "C1")):
        f = growth_rate(H[sel], y[sel], e[sel])
        xx = np.linspace(H[sel].min(), H.max(), 50)
        ax.plot(xx, f.intercept + f.slope * xx, "-", color=c, lw=1,
                label=f"fit: slope {f.slope:.4f} ± {f.slope_err:.4f} per row")
    ax.set_xlabel("system height H (rows; W = H)")
    ax.set_ylabel(r"$\log_{10} D_y$")
    ax.set_title(r"$O_v = 0$: $\log D_y \propto H$")
    ax.legend(loc="upper left")
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.observables import growth_rate
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    rows = _summaries(a, m["heights"])
    H = np.array([r["H"] for r in rows], dtype=float)
    sel = H >= m["fit_min_height"]
    mean = np.array([r["log10_mean"] for r in rows])
    mean_err = np.array([(r["ci_hi"] - r["ci_lo"]) / 3.92 for r in rows])
    typ = np.array([r["mean_log10"] for r in rows])
    typ_err = np.array([r["mean_log10_err"] for r in rows])
    f_mean = growth_rate(H[sel], mean[sel], mean_err[sel])
    f_typ = growth_rate(H[sel], typ[sel], typ_err[sel])
    linear = f_typ.chi2_dof < 3
    table = [
        ClaimRow("log D_y ∝ H: D_y diverges exponentially with system size at O_v = 0",
                 f"log10<D_y> grows by {fmt_pm(f_mean.slope, f_mean.slope_err, 4)} per row "
                 f"(χ²/dof {f_mean.chi2_dof:.2g}); typical <log10 D_y> by "
                 f"{fmt_pm(f_typ.slope, f_typ.slope_err, 4)} per row (χ²/dof "
                 f"{f_typ.chi2_dof:.2g}), fit H ≥ {m['fit_min_height']}",
                 "yes" if f_typ.slope > 5 * f_typ.slope_err and f_mean.slope > 0 else "no"),
        ClaimRow("(implicit) the mean is representative",
                 f"median/mean differ by {rows[-1]['log10_mean'] - rows[-1]['log10_median']:.1f} "
                 f"decades at H = {int(H[-1])}; D_y = 0 in "
                 f"{100 * rows[-1]['zero_fraction']:.0f}% of samples",
                 "partly: the distribution of D_y is extremely broad; the mean is dominated by "
                 "rare samples, the typical value grows linearly in log"),
    ]
    para = (f"At O_v = 0 the exact engine gives D_y for heights up to H = {int(H.max())} "
            f"({m['samples']} samples each). Both the log of the mean and the mean of the log "
            "grow linearly with H, i.e. D_y grows exponentially with system size, as the paper "
            "claims. The paper's figure plots the disorder average <D_y>; because D_y spans "
            "tens of decades between samples (and vanishes when the perturbed site supports "
            "nothing), log10<D_y> is dominated by the largest sample and has wide bootstrap "
            "intervals, while <log10 D_y> is the robust measure of the growth rate. "
            + ("The straight-line fit of the typical value is acceptable (χ²/dof < 3)."
               if linear else "The typical value deviates from a straight line beyond its "
               "errors at small H (finite-size crossover); the slope is fitted at large H."))
    numbers = {"slope_log10_mean": f_mean.slope, "slope_log10_mean_err": f_mean.slope_err,
               "slope_mean_log10": f_typ.slope, "slope_mean_log10_err": f_typ.slope_err}
    for r in rows:
        numbers[f"log10_mean_H{r['H']}"] = r["log10_mean"]
        numbers[f"mean_log10_H{r['H']}"] = r["mean_log10"]
    return FigureReport(NUMBER, TITLE, table, para, numbers)
