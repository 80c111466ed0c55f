"""Figure 4 — exponential divergence of D_y with H at O_v = 0 (paper Fig. "results_cd" a).

Compute: one :class:`isostat.lattice.observables.SusceptibilityTask` ensemble per height
(``W = H``, exact engine), checkpointed under ``workdir/runs/H<H>``.  Plot and
report use the same fits (:func:`_analysis`): the legend and the table quote
one number per fit.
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
from isostat.lattice import observables
from isostat.lattice.observables import SusceptibilityTask
from isostat.stats import bootstrap_log10_mean, growth_rate, mean_sem, summarize_log_values

NUMBER = 4
NAME = "divergence"
TITLE = "Exponential divergence of the susceptibility at O_v = 0"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 9 a"
PRESETS = {
    "test": {"heights": [12, 24, 50], "samples": 6, "seed": 4, "fit_min_height": 12},
    "quick": {"heights": [12, 24, 50, 100, 200, 400], "samples": 60, "seed": 4,
              "fit_min_height": 50},
    "paper": {"heights": [12, 24, 50, 100, 200, 400, 700, 1000, 1500, 2000], "samples": 400,
              "seed": 4, "fit_min_height": 100},
    "large": {"heights": [100, 200, 500, 1000, 2000, 4000, 7000, 10000], "samples": 200,
              "seed": 4, "fit_min_height": 500},
}

#: Coverage of the bootstrap interval of log10 <D_y> (one standard error).
LEVEL = 0.6827


def compute(params: dict, workdir: Path, log=print) -> None:
    arrays = {}
    for H in params["heights"]:
        res = run_ensemble(SusceptibilityTask(H, H), params["samples"], params["seed"],
                           resume_dir=workdir / "runs" / f"H{H}")
        arrays[f"log10_Dy_H{H}"] = res.data["log10_Dy"]
        log(f"    H = {H}: {params['samples']} samples in {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


def _analysis(a, m) -> dict:
    """Per-height summaries and the two growth fits (used by both plot and report)."""
    rows = []
    for H in m["heights"]:
        lv = a[f"log10_Dy_H{H}"]
        s = summarize_log_values(lv)
        lo, hi = bootstrap_log10_mean(lv, seed=H, level=LEVEL)
        typ, typ_err, n_pos = mean_sem(lv)          # over the realisations with D_y > 0
        rows.append({"H": H, "n": s.n, "log10_mean": s.log10_mean, "lo": lo, "hi": hi,
                     "err": (hi - lo) / 2, "mean_log10": typ, "mean_log10_err": typ_err,
                     "n_positive": n_pos, "log10_median": s.log10_median,
                     "zero_fraction": s.zero_fraction})
    H = np.array([r["H"] for r in rows], dtype=float)
    sel = H >= m["fit_min_height"]
    col = {k: np.array([r[k] for r in rows]) for k in ("log10_mean", "err", "mean_log10",
                                                        "mean_log10_err")}
    fit_mean = growth_rate(H[sel], col["log10_mean"][sel], col["err"][sel])
    fit_typ = growth_rate(H[sel], col["mean_log10"][sel], col["mean_log10_err"][sel])
    return {"rows": rows, "H": H, "sel": sel, "fit_mean": fit_mean, "fit_typ": fit_typ,
            "n": sorted({r["n"] for r in rows})}


def _slope_text(f) -> str:
    """The one rendering of a fit's slope (legend and table)."""
    return f"{f.slope:.4f} ± {f.slope_err:.4f}"


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    r = _analysis(a, m)
    rows, H, sel = r["rows"], r["H"], r["sel"]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.2, 5.0))
    mean = np.array([q["log10_mean"] for q in rows])
    err = np.array([[q["log10_mean"] - q["lo"] for q in rows],
                    [q["hi"] - q["log10_mean"] for q in rows]])
    typ = np.array([q["mean_log10"] for q in rows])
    typ_err = np.array([q["mean_log10_err"] for q in rows])
    ax.errorbar(H, mean, yerr=err, fmt="o", color="C0", capsize=3,
                label=r"$\log_{10}\langle D_y\rangle$ (68% bootstrap interval)")
    ax.errorbar(H, typ, yerr=typ_err, fmt="s", color="C1", capsize=3,
                label=r"$\langle\log_{10} D_y\rangle$ (typical, $D_y>0$; s.e.)")
    xx = np.linspace(H[sel].min(), H.max(), 50)
    for f, c, what in ((r["fit_mean"], "C0", r"$\log_{10}\langle D_y\rangle$"),
                       (r["fit_typ"], "C1", r"$\langle\log_{10} D_y\rangle$")):
        ax.plot(xx, f.intercept + f.slope * xx, "-", color=c, lw=1,
                label=f"fit of {what}, H ≥ {m['fit_min_height']}: slope {_slope_text(f)} "
                      f"per row")
    ax.set_xlabel("system height H (rows; W = H)")
    ax.set_ylabel(r"$\log_{10} D_y$")
    ax.set_title(r"$O_v = 0$: $\log D_y$ versus $H$")
    ax.legend(loc="upper left", fontsize=8)
    n = r["n"]
    note_samples(ax, f"n = {n[0]} realisations per height" if len(n) == 1 else
                 f"n = {n[0]}–{n[-1]} realisations per height")
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    r = _analysis(a, m)
    rows, H, sel = r["rows"], r["H"], r["sel"]
    fm, ft = r["fit_mean"], r["fit_typ"]
    n_fit = min(q["n"] for q, s in zip(rows, sel) if s)
    last = rows[-1]
    window = f"H = {int(H[sel].min())}–{int(H.max())}"
    m_mean = Measured(f"slope of log10 <D_y> ({window})", fm.slope, fm.slope_err, n_fit,
                      "decades/row", 4)
    m_typ = Measured(f"slope of <log10 D_y> ({window})", ft.slope, ft.slope_err, n_fit,
                     "decades/row", 4)
    c_growth = Claim.judged(
        "exponential_growth",
        "At O_v = 0, D_y diverges exponentially fast with system size: log D_y grows with H",
        [m_mean], claims.at_least(fm.slope, fm.slope_err, 0.0, digits=4))
    c_form = Claim.judged(
        "log_linear",
        "D_y(O_v = 0) is of the form log D_y ~ H (a straight line in the paper's plot)",
        [Measured(f"χ²/dof of the straight line through log10 <D_y> ({window})", fm.chi2_dof,
                  math.nan, n_fit, digits=2)],
        claims.fits_line(fm.chi2_dof, fm.n_points - 2))
    c_typ = Claim.judged(
        "typical_rate",
        "The disorder average <D_y> the paper plots grows at the rate of a typical "
        "realisation, <log10 D_y>",
        [m_mean, m_typ,
         Measured(f"log10 <D_y> − log10 median D_y at H = {last['H']}",
                  last["log10_mean"] - last["log10_median"], math.nan, last["n"], "decades", 1),
         Measured(f"fraction of realisations with D_y = 0 at H = {last['H']}",
                  last["zero_fraction"], math.nan, last["n"], digits=3)],
        claims.within(fm.slope, fm.slope_err, ft.slope, target_error=ft.slope_err, digits=4),
        kind="our check")
    table = (c_growth, c_form, c_typ)
    n = r["n"]
    sentences = [
        Sentence(f"At O_v = 0 the exact engine gives D_y for heights up to H = {int(H.max())} "
                 f"({n[0] if len(n) == 1 else f'{n[0]}–{n[-1]}'} realisations each); both "
                 f"lines are weighted fits for {window}, and the legend quotes the same fits."),
        says(c_growth, yes="log10 <D_y> grows by {value:.4f} ± {error:.4f} decades per row: "
                           "D_y grows exponentially with system size.",
             partly="",
             inconclusive="The growth of log10 <D_y> with H is not resolved beyond two errors "
                          "({reason}).",
             no="log10 <D_y> does not grow with H here.",
             not_comparable="The growth with H cannot be judged ({reason})."),
        says(c_form, yes="A straight line describes log10 <D_y> within its errors ({reason}).",
             partly="",
             inconclusive="The χ² test neither accepts nor rejects a straight line through "
                          "log10 <D_y> ({reason}): the points scatter about it somewhat more "
                          "than their errors.",
             no="log10 <D_y> is not a straight line in H within its errors ({reason}).",
             not_comparable="Too few heights in the fit window to test the form."),
        says(c_typ, yes="The typical value grows at the same rate as the mean ({reason}).",
             partly="",
             inconclusive="The typical and the mean rates differ by two to three errors, "
                          "which does not decide ({reason}).",
             no="The mean grows at a different rate from the typical value ({reason}): "
                "<D_y> is dominated by rare realisations.",
             not_comparable="The two rates cannot be compared ({reason})."),
        Sentence("D_y spans tens of decades between realisations (and vanishes when the "
                 "perturbed site supports nothing), so log10 <D_y> follows the largest "
                 "realisations drawn: its bootstrap interval measures their scatter, not the "
                 "rarer, larger realisations a bigger ensemble would find, and so understates "
                 "the uncertainty of the mean. <log10 D_y> is the typical value."),
    ]
    numbers = {"slope_log10_mean": fm.slope, "slope_log10_mean_err": fm.slope_err,
               "chi2_dof_log10_mean": fm.chi2_dof,
               "slope_mean_log10": ft.slope, "slope_mean_log10_err": ft.slope_err}
    for q in rows:
        numbers[f"log10_mean_H{q['H']}"] = q["log10_mean"]
        numbers[f"log10_mean_err_H{q['H']}"] = q["err"]
        numbers[f"mean_log10_H{q['H']}"] = q["mean_log10"]
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    samples = {"realisations per height": n[0] if len(n) == 1 else f"{n[0]}–{n[-1]}",
               "heights": len(rows)}
    return claims.FigureReport(NUMBER, TITLE, table, sentences, numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    return total(ensemble(SusceptibilityTask(H, H), params["samples"],
                          observables.estimated_resources(H, H, 1))
                 for H in params["heights"])
