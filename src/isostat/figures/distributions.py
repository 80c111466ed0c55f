"""Figure 5 — P_h(δy) at O_v = 0 (paper Fig. "results_cd" b): power law, cutoff, weight at 0."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 5
NAME = "distributions"
TITLE = "Power-law distribution of induced displacements at O_v = 0"
#: The paper's fit: h = 2000, 1e10 < δy < 1e30, θ = 0.98; weight 0.47 at δy = 0.
PAPER_WINDOW = (10.0, 30.0)
PAPER_THETA = 0.98
PAPER_ZERO_WEIGHT = 0.47
PRESETS = {
    "test": {"size": 60, "heights": [20, 40, 58], "samples": 6, "seed": 5,
             "executor": "serial"},
    "quick": {"size": 400, "heights": [50, 100, 200, 300, 398], "samples": 80, "seed": 5,
              "executor": "serial"},
    "paper": {"size": 2000, "heights": [200, 400, 600, 800, 1000, 1200, 1400, 1600, 1800, 1998],
              "samples": 1000, "seed": 5, "executor": "auto"},
    "large": {"size": 10000, "heights": [1000, 2000, 4000, 6000, 8000, 9998], "samples": 200,
              "seed": 5, "executor": "auto"},
}


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.ensemble import DistributionTask, run_ensemble
    from isostat.reproduce import save_data

    L = params["size"]
    task = DistributionTask(L, L, tuple(params["heights"]))
    res = run_ensemble(task, params["samples"], params["seed"], executor=params["executor"],
                       resume_dir=workdir / "runs" / "ensemble")
    d = res.data
    save_data(workdir, {"edges": task.edges(), "zero": d["zero"], "positive": d["positive"],
                        "negative": d["negative"], "cone_sites": d["cone_sites"],
                        "log10_cutoff": d["log10_cutoff"], "zero_fraction": d["zero_fraction"]},
              {**params, "seconds": res.seconds})


def _analyse(a, m):
    from isostat.observables import analyse_distribution, fit_power_law

    rows = analyse_distribution(m["heights"], a["edges"], a["zero"], a["positive"],
                                a["negative"], a["cone_sites"], a["log10_cutoff"])
    top = len(m["heights"]) - 1
    paper_fit = fit_power_law(a["edges"], a["positive"][top], PAPER_WINDOW,
                              total=int(a["cone_sites"][top]))
    return rows, paper_fit


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    rows, _ = _analyse(a, m)
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(rows):
        c = cmap(k / max(1, len(rows) - 1))
        ok = np.isfinite(r.log10_density_positive)
        ax.plot(r.log10_centre[ok], r.log10_density_positive[ok], "-", color=c, lw=1.2,
                label=f"h = {r.height}")
        okn = np.isfinite(r.log10_density_negative)
        ax.plot(r.log10_centre[okn], r.log10_density_negative[okn], ":", color=c, lw=1)
        if math.isfinite(r.theta):
            lo, hi = r.fit_window
            sel = (r.log10_centre >= lo) & (r.log10_centre <= hi) & ok
            if sel.any():
                x = r.log10_centre[sel]
                y0 = np.mean(r.log10_density_positive[sel] + r.theta * x)
                ax.plot(x, y0 - r.theta * x, "k--", lw=0.8)
    ax.set_xlabel(r"$\log_{10} |\delta y|$")
    ax.set_ylabel(r"$\log_{10} P_h(\delta y)$  (per unit $\delta y$)")
    ax.set_title(r"$P_h(\delta y)$: solid $\delta y>0$, dotted $\delta y<0$; dashed: fits")
    ax.legend(fontsize=7, ncol=2)
    h = np.array([r.height for r in rows])
    bx.errorbar(h, [r.log10_cutoff for r in rows], yerr=[r.log10_cutoff_err for r in rows],
                fmt="o-", label=r"$\langle\log_{10}\max|\delta y|\rangle$ = cutoff $\delta_M(h)$")
    bx2 = bx.twinx()
    bx2.plot(h, [r.zero_weight for r in rows], "s--", color="C3", label="weight at δy = 0")
    bx2.axhline(PAPER_ZERO_WEIGHT, color="C3", lw=0.8, ls=":", label="paper: 0.47")
    bx2.set_ylim(0, 1)
    bx2.set_ylabel("weight at δy = 0", color="C3")
    bx.set_xlabel("height h above the perturbation (rows)")
    bx.set_ylabel(r"$\log_{10}\delta_M(h)$")
    bx.set_title("cutoff grows exponentially; half the cone does not move")
    lines = bx.get_legend_handles_labels()
    lines2 = bx2.get_legend_handles_labels()
    bx.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.observables import growth_rate
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    rows, paper_fit = _analyse(a, m)
    top = rows[-1]
    zf = a["zero_fraction"][:, -1]
    zf_err = float(zf.std(ddof=1) / math.sqrt(len(zf))) if len(zf) > 1 else math.nan
    alive = a["zero_fraction"][:, -1] < 1.0
    zf_alive = float(zf[alive].mean()) if alive.any() else math.nan
    zf_alive_err = (float(zf[alive].std(ddof=1) / math.sqrt(alive.sum()))
                    if alive.sum() > 1 else math.nan)
    growth = growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                         [r.log10_cutoff_err for r in rows])
    reach = top.log10_cutoff >= PAPER_WINDOW[1]
    theta_paper, theta_paper_err, nb = paper_fit
    if reach:
        # The statistical error of the fit is tiny at the paper's size; the real uncertainty
        # is systematic (where the window sits on a curved log-log density): refit over
        # windows shifted by a few decades and quote their spread.
        from isostat.observables import fit_power_law

        shifted = [fit_power_law(a["edges"], a["positive"][-1], w,
                                 total=int(a["cone_sites"][-1]))[0]
                   for w in ((8, 28), (12, 32), (10, 25), (15, 30), (10, 20), (20, 30))]
        shifted = [t for t in shifted if math.isfinite(t)]
        syst = float(np.max(np.abs(np.array(shifted) - theta_paper))) if shifted else math.nan
        theta_text = (f"θ = {theta_paper:.4f} ± {theta_paper_err:.4f} (stat.) ± {syst:.3f} "
                      f"(window: spread over windows shifted by up to 10 decades) on "
                      f"1e10 < δy < 1e30 at h = {top.height} ({nb} bins)")
        delta = abs(theta_paper - PAPER_THETA)
        theta_ok = delta <= 3 * theta_paper_err + syst
        theta_verdict = ("yes, within the window systematics" if theta_ok else
                         f"no: differs by {delta:.3f}, beyond stat. and window errors")
    else:
        theta_text = (f"paper's window not reached (cutoff 10^{top.log10_cutoff:.1f} at "
                      f"h = {top.height}); θ = {fmt_pm(top.theta, top.theta_err, 3)} on "
                      f"10^{top.fit_window[0]:.1f}..10^{top.fit_window[1]:.1f}")
        theta_ok = None
    table = [
        ClaimRow(f"P_h(δy) ~ |δy|^-θ with θ = {PAPER_THETA} (h = 2000, 1e10 < δy < 1e30)",
                 theta_text,
                 "n/a at this size (see paper preset)" if theta_ok is None else theta_verdict),
        ClaimRow("Weight 0.47 at δy = 0 (about half the cone sites do not move)",
                 f"{fmt_pm(float(np.mean(zf)), zf_err, 3)} at h = {top.height} (all samples); "
                 f"{fmt_pm(zf_alive, zf_alive_err, 3)} over samples where the row moves",
                 "yes" if abs(float(np.mean(zf)) - PAPER_ZERO_WEIGHT) <= 3 * zf_err + 0.01
                 else "no"),
        ClaimRow("P_h(δy) is approximately symmetric",
                 f"fraction of moving sites with δy > 0: {top.positive_fraction:.3f}; θ(δy<0) = "
                 f"{fmt_pm(top.theta_negative, top.theta_negative_err, 3)}",
                 "yes" if abs(top.positive_fraction - 0.5) < 0.05 else "no"),
        ClaimRow("The cutoff δ_M(h) grows exponentially with h",
                 f"log10 δ_M grows by {fmt_pm(growth.slope, growth.slope_err, 4)} per row",
                 "yes" if growth.slope > 5 * growth.slope_err else "no"),
    ]
    para = (f"Displacements over the influence cone of {m['size']} × {m['size']} isostatic "
            f"networks ({m['samples']} samples). For δy > 0 and δy < 0 alike the log-binned "
            "density is flat-to-slowly-decaying in log-log, a power law |δy|^-θ with θ close to "
            "1, up to a cutoff δ_M(h) whose logarithm grows linearly with h (pantographs "
            "multiply displacements). The weight at δy = 0 is measured on every cone site; "
            "samples where the perturbation dies out (the shifted site supports nothing that "
            "propagates) contribute a whole row of zeros, so we also quote it over samples "
            "whose row moves. The paper's fit window 1e10..1e30 needs cutoffs beyond 1e30, "
            "reached on 2000 × 2000 systems (paper preset); smaller presets fit the scaled "
            "window 0.3..0.9 of log10 δ_M. Note h ≤ H - 2 = 1998 on a 2000-row system with "
            "the perturbation on row 1, so our top height is 1998 where the paper says 2000."
            + (f" At that height our exponent is {theta_paper:.4f}, {abs(theta_paper - 0.98):.3f} "
               "below the paper's 0.98, more than our statistical and window errors; the paper "
               "quotes no error bar (its sample count is not stated), and both values are "
               "slightly below 1, consistent with its remark that θ → 1 asymptotically."
               if reach else ""))
    numbers = {"theta_top": top.theta, "theta_top_err": top.theta_err,
               "theta_paper_window": theta_paper, "theta_paper_window_err": theta_paper_err,
               "zero_weight_top": float(np.mean(zf)), "zero_weight_top_err": zf_err,
               "positive_fraction_top": top.positive_fraction,
               "cutoff_growth_per_row": growth.slope, "cutoff_growth_per_row_err": growth.slope_err}
    # Quantities that cannot be measured at this size (no fit window) are "n/a" in the
    # table and left out of the numbers.
    numbers = {k: v for k, v in numbers.items() if math.isfinite(v)}
    return FigureReport(NUMBER, TITLE, table, para, numbers)
