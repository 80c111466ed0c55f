"""Figure 5 — P_h(δy) at O_v = 0 (paper Fig. "results_cd" b): power law, cutoff, weight at 0.

Compute: one :class:`isostat.lattice.observables.DistributionTask` ensemble (with each realisation's
own histograms, so that errors are bootstrapped over realisations), saved.  Plot and report
read the saved data only; every verdict is computed from the numbers
(:mod:`isostat.figures.claims`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import run_ensemble
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.data import load_data, save_data
from isostat.lattice import observables
from isostat.lattice.observables import DistributionTask, analyse_distribution
from isostat.lattice.scaling import WINDOW_SHIFTS, WINDOW_SYSTEMATIC_TEXT
from isostat.stats import bootstrap, growth_rate, histogram_power_law, mean_sem, pooled_count_error

NUMBER = 5
NAME = "distributions"
TITLE = "Power-law distribution of induced displacements at O_v = 0"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 9 b"
#: The paper's fit: h = 2000, 1e10 < δy < 1e30, θ = 0.98; weight 0.47 at δy = 0.
PAPER_WINDOW = (10.0, 30.0)
PAPER_THETA = 0.98
PAPER_ZERO_WEIGHT = 0.47
#: Scaled fit window (fractions of the mean log10 cutoff) where the paper's is out of reach:
#: the paper's 1e10..1e30 at a cutoff of ~1e33 is 0.3..0.9 of it.
WINDOW_FRACTION = (0.3, 0.9)
#: Windows refitted for the window systematic (the largest |θ_w − θ| over them): the
#: family of :data:`isostat.lattice.scaling.WINDOW_SHIFTS` (the nominal width, lower edge
#: over the range where the power law holds), as fractions of the mean log10 cutoff ...
FRACTION_SHIFTS = WINDOW_SHIFTS
#: ... and, where the paper's window is reached, the same windows in decades at the paper's
#: cutoff 10^33.3 (where 1e10..1e30 is 0.3..0.9 of it).
PAPER_WINDOW_SHIFTS = tuple((lo * 33.3, hi * 33.3) for lo, hi in WINDOW_SHIFTS)
#: "Approximately symmetric": the share of moving sites with δy > 0 is within this of 1/2.
SYMMETRY_TOLERANCE = 0.05
#: Bootstrap replicates (over realisations) and the resampling seed.
N_BOOT = 400
BOOT_SEED = 12
PRESETS = {
    "test": {"size": 60, "heights": [20, 40, 58], "samples": 6, "seed": 5},
    "quick": {"size": 400, "heights": [50, 100, 200, 300, 398], "samples": 80, "seed": 5},
    "paper": {"size": 2000, "heights": [200, 400, 600, 800, 1000, 1200, 1400, 1600, 1800, 1998],
              "samples": 1000, "seed": 5},
    "large": {"size": 10000, "heights": [1000, 2000, 4000, 6000, 8000, 9998], "samples": 200,
              "seed": 5},
}


# --------------------------------------------------------------------------- compute


def compute(params: dict, workdir: Path, log=print) -> None:
    L = params["size"]
    task = DistributionTask(L, L, tuple(params["heights"]), sample_histograms=True)
    res = run_ensemble(task, params["samples"], params["seed"],
                       resume_dir=workdir / "runs" / "ensemble")
    d = res.data
    save_data(workdir, {"edges": task.edges(), "zero": d["zero"], "positive": d["positive"],
                        "negative": d["negative"], "cone_sites": d["cone_sites"],
                        "log10_cutoff": d["log10_cutoff"], "zero_fraction": d["zero_fraction"],
                        "sample_positive": d["sample_positive"],
                        "sample_negative": d["sample_negative"],
                        "sample_cone_sites": d["sample_cone_sites"]},
              {**params, "seconds": res.seconds})


# --------------------------------------------------------------------------- analysis


def _analyse(a, m):
    return analyse_distribution(m["heights"], a["edges"], a["zero"], a["positive"],
                                a["negative"], a["cone_sites"], a["log10_cutoff"],
                                window_fraction=WINDOW_FRACTION)


def _theta(a, k: int, window) -> dict:
    """θ at height index ``k`` on ``window``: pooled fit, the fit's own error (Poisson
    weights, sites taken as independent, inflated by √(χ²/dof)) and the bootstrap error
    over realisations (the independent unit)."""
    edges = a["edges"]
    pos = np.asarray(a["sample_positive"][:, k], dtype=np.int64)
    cone = np.asarray(a["sample_cone_sites"][:, k], dtype=np.int64)
    theta, poisson_err, nb = histogram_power_law(edges, pos.sum(axis=0), window,
                                                 total=int(cone.sum()))

    def stat(p, c):
        return histogram_power_law(edges, p.sum(axis=0), window, total=int(c.sum()))[0]

    boot = bootstrap(stat, pos, cone, n_boot=N_BOOT, seed=BOOT_SEED) \
        if math.isfinite(theta) else None
    return {"theta": theta, "poisson_err": poisson_err, "bins": nb,
            "err": float(boot.err) if boot is not None else math.nan,
            "failed": float(boot.failed) if boot is not None else math.nan}


def _theta_claim_numbers(a, m, rows) -> dict:
    """θ at the top height: the paper's window where the cutoff reaches it, the scaled
    window otherwise; plus the window systematic (spread over shifted windows)."""
    top = len(rows) - 1
    r = rows[top]
    reach = r.log10_cutoff >= PAPER_WINDOW[1]
    if reach:
        window = PAPER_WINDOW
        shifted = PAPER_WINDOW_SHIFTS
    elif math.isfinite(r.log10_cutoff) and r.log10_cutoff > 3:
        lc = r.log10_cutoff
        window = (WINDOW_FRACTION[0] * lc, WINDOW_FRACTION[1] * lc)
        shifted = tuple((f0 * lc, f1 * lc) for f0, f1 in FRACTION_SHIFTS)
    else:
        return {"reach": False, "window": (math.nan, math.nan), "theta": math.nan,
                "err": math.nan, "poisson_err": math.nan, "syst": math.nan, "bins": 0,
                "height": r.height, "failed": math.nan}
    t = _theta(a, top, window)
    total = int(a["cone_sites"][top])
    alt = [histogram_power_law(a["edges"], a["positive"][top], w, total=total)[0]
           for w in shifted]
    alt = [x for x in alt if math.isfinite(x)]
    syst = float(np.max(np.abs(np.array(alt) - t["theta"]))) if alt and \
        math.isfinite(t["theta"]) else math.nan
    return {**t, "reach": reach, "window": window, "syst": syst, "height": r.height}


def theta_judgement(theta: float, err: float, syst: float):
    """Verdict on θ = 0.98 where the paper's window is reached (:func:`claims.within` with
    the window systematic): "yes" when the statistical error alone covers the difference
    (2σ), "partly" when only the window systematic makes it do so, "inconclusive" within
    3σ of both, "no" otherwise."""
    j = C.within(theta, err, PAPER_THETA, systematic=syst if math.isfinite(syst) else 0.0)
    return C.Judgement(j.verdict, j.rule + f"; σ_stat: bootstrap over realisations; "
                                           f"systematic: {WINDOW_SYSTEMATIC_TEXT}", j.reason)


def _bin_errors(a, k: int, key: str, prefix: str = "sample_", suffix: str = "") -> np.ndarray:
    """σ(log10 pooled count) of each bin from the scatter over realisations
    (:func:`isostat.stats.pooled_count_error`)."""
    c = np.asarray(a[f"{prefix}{key}{suffix}"][:, k, 1:-1], dtype=float)
    tot = c.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(tot > 0, pooled_count_error(c) / (tot * math.log(10.0)), np.nan)


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    rows = _analyse(a, m)
    n = int(m["samples"])
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.2))
    cmap = plt.get_cmap("viridis")
    for k, r in enumerate(rows):
        c = cmap(0.85 * k / max(1, len(rows) - 1))
        for key, dens, ls in (("positive", r.log10_density_positive, "-"),
                              ("negative", r.log10_density_negative, ":")):
            ok = np.isfinite(dens)
            err = np.nan_to_num(_bin_errors(a, k, key))
            ax.plot(r.log10_centre[ok], dens[ok], ls, color=c, lw=1.2,
                    label=f"h = {r.height}" if key == "positive" else None)
            ax.fill_between(r.log10_centre[ok], dens[ok] - err[ok], dens[ok] + err[ok],
                            color=c, alpha=0.2, lw=0)
        if math.isfinite(r.theta):
            lo, hi = r.fit_window
            ok = np.isfinite(r.log10_density_positive)
            sel = (r.log10_centre >= lo) & (r.log10_centre <= hi) & ok
            if sel.any():
                x = r.log10_centre[sel]
                y0 = np.mean(r.log10_density_positive[sel] + r.theta * x)
                ax.plot(x, y0 - r.theta * x, "k--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label=f"fits, window {WINDOW_FRACTION[0]:g}–"
                                         f"{WINDOW_FRACTION[1]:g} of log10 δ_M")
    ax.set_xlabel(r"$\log_{10} |\delta y|$  (units of the shift)")
    ax.set_ylabel(r"$\log_{10} P_h(\delta y)$  (per unit $\delta y$)")
    ax.set_title(r"$P_h(\delta y)$ over the cone: solid $\delta y>0$, dotted $\delta y<0$;"
                 "\nbands: ±1 s.e. from the scatter over realisations", fontsize=10)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    note_samples(ax, f"n = {n} realisations of {m['size']}×{m['size']}", loc="lower left")

    h = np.array([r.height for r in rows])
    bx.errorbar(h, [r.log10_cutoff for r in rows], yerr=[r.log10_cutoff_err for r in rows],
                fmt="o-", capsize=3,
                label=r"$\langle\log_{10}\max|\delta y|\rangle$ = cutoff $\delta_M(h)$")
    bx2 = bx.twinx()
    zf = np.asarray(a["zero_fraction"], dtype=float)
    zf_err = zf.std(axis=0, ddof=1) / math.sqrt(len(zf)) if len(zf) > 1 else np.zeros(len(h))
    bx2.errorbar(h, zf.mean(axis=0), yerr=zf_err, fmt="s--", color="C3", capsize=3,
                 label="weight at δy = 0 (mean over realisations)")
    bx2.axhline(PAPER_ZERO_WEIGHT, color="C3", lw=0.8, ls=":", label="paper: 0.47")
    bx2.set_ylim(0, 1)
    bx2.set_ylabel("weight at δy = 0", color="C3")
    bx2.grid(False)
    bx.set_xlabel("height h above the perturbation (rows)")
    bx.set_ylabel(r"$\log_{10}\delta_M(h)$")
    bx.set_title("cutoff versus h; weight at δy = 0 (error bars: ±1 s.e. over realisations)",
                 fontsize=10)
    lines = bx.get_legend_handles_labels()
    lines2 = bx2.get_legend_handles_labels()
    bx.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    note_samples(bx, f"n = {n} realisations per point")
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    a, m = load_data(workdir)
    return build_report(a, m)


def build_report(a, m):
    """The :class:`isostat.figures.claims.FigureReport` of the data ``a``, ``m`` (as saved)."""
    rows = _analyse(a, m)
    n = int(m["samples"])
    top = rows[-1]
    kt = len(rows) - 1

    # (1) θ
    t = _theta_claim_numbers(a, m, rows)
    if t["reach"]:
        where = (f"on the paper's window 1e10 < δy < 1e30 at h = {t['height']}")
    else:
        where = (f"on the reachable window 10^{t['window'][0]:.1f}..10^{t['window'][1]:.1f} "
                 f"({WINDOW_FRACTION[0]:g}–{WINDOW_FRACTION[1]:g} of log10 δ_M) at "
                 f"h = {t['height']}")
    theta_m = (C.Measured(f"θ (h = {t['height']}, bootstrap over realisations)", t["theta"],
                          t["err"], n),
               C.Measured("window systematic (largest change over the window family)",
                          t["syst"], samples=n))
    if not t["reach"]:
        # The paper's θ is a fit at h ≈ 2000 on 1e10..1e30; ours at a smaller height on a
        # scaled window is another quantity (θ depends on h: figure 12), not a test of it.
        j = C.not_comparable(
            f"the paper's window 1e10 < δy < 1e30 (at h ≈ 2000) is not reached: the largest "
            f"height here, h = {t['height']}, has a cutoff of 10^{top.log10_cutoff:.1f}; θ "
            f"measured {where}" if math.isfinite(t["theta"]) else
            f"no power-law fit possible at h = {t['height']}: cutoff "
            f"10^{top.log10_cutoff:.1f} too small for a window",
            rule=f"compared with the paper's θ only on the paper's window 1e10..1e30 (a cutoff "
                 f"beyond 1e30); then |θ − {PAPER_THETA}| ≤ {C.YES_SIGMA:g}σ_stat: yes, ≤ "
                 f"{C.YES_SIGMA:g}σ with the window systematic: partly, ≤ {C.NO_SIGMA:g}σ: "
                 f"inconclusive, else no (systematic: {WINDOW_SYSTEMATIC_TEXT})")
    elif math.isfinite(t["theta"]) and math.isfinite(t["err"]):
        j = theta_judgement(t["theta"], t["err"], t["syst"])
        j = C.Judgement(j.verdict, j.rule, j.reason + f"; fitted {where}")
    else:
        j = C.not_comparable(f"no power-law fit possible at h = {t['height']}: cutoff "
                             f"10^{top.log10_cutoff:.1f} too small for a window")
    c_theta = C.Claim.judged("theta", f"P_h(δy) ~ |δy|^-θ with θ = {PAPER_THETA} (fit at "
                             "h = 2000 on 1e10 < δy < 1e30), suggesting θ → 1", theta_m, j)

    # (2) weight at zero, judged at every measured height ("at any height")
    zf_all = np.asarray(a["zero_fraction"], dtype=float)
    zf = zf_all[:, -1]
    zmean, zerr, _ = mean_sem(zf)
    alive = zf < 1.0
    za, za_err, _ = mean_sem(zf[alive]) if alive.sum() > 1 else (math.nan, math.nan, 0)
    per_height = [mean_sem(zf_all[:, k])[:2] for k in range(len(rows))]
    c_zero = C.Claim.judged(
        "zero_weight", f"Weight {PAPER_ZERO_WEIGHT} at δy = 0: at any height about half the "
        "cone sites do not move (judged at every measured height)",
        tuple(C.Measured(f"weight at δy = 0 (h = {r.height}, all realisations)", w, e, n)
              for r, (w, e) in zip(rows, per_height))
        + (C.Measured(f"the same over realisations whose row moves (h = {top.height})", za,
                      za_err, int(alive.sum())),),
        C.all_of([C.within(w, e, PAPER_ZERO_WEIGHT) for w, e in per_height],
                 [f"h = {r.height}" for r in rows], what="measured heights"))

    # (3) symmetry
    pos = np.asarray(a["sample_positive"][:, kt], dtype=np.int64).sum(axis=1)
    neg = np.asarray(a["sample_negative"][:, kt], dtype=np.int64).sum(axis=1)

    def imbalance(p, q):
        tot = p.sum() + q.sum()
        return abs(p.sum() / tot - 0.5) if tot else math.nan

    b_sym = bootstrap(imbalance, pos, neg, n_boot=N_BOOT, seed=BOOT_SEED)
    c_sym = C.Claim.judged(
        "symmetric", "P_h(δy) is approximately symmetric (only δy > 0 is shown)",
        (C.Measured(f"share of moving sites with δy > 0 (h = {top.height})",
                    top.positive_fraction, b_sym.err, n),
         C.Measured("|share − 1/2|", float(b_sym.value), b_sym.err, n)),
        C.at_most(float(b_sym.value), float(b_sym.err), SYMMETRY_TOLERANCE))

    # (4) cutoff growth
    growth = growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                         [r.log10_cutoff_err for r in rows])
    c_growth = C.Claim.judged(
        "cutoff_growth", "The cutoff δ_M(h) grows exponentially with h",
        (C.Measured("d log10 δ_M / dh", growth.slope, growth.slope_err, n, "per row", 4),),
        C.at_least(growth.slope, growth.slope_err, 0.0, digits=4))

    claims = (c_theta, c_zero, c_sym, c_growth)
    S = C.Sentence
    sentences = (
        S(f"Displacements over the influence cone of {m['size']} × {m['size']} isostatic "
          f"networks, {n} realisations; every error is one standard error over realisations "
          "(θ's by a bootstrap that resamples whole realisations, since the sites of one "
          "realisation are correlated)."),
        C.says(c_theta,
               yes="θ = {value:.3f} ± {error:.3f} matches the paper's 0.98 within its "
                   "statistical error ({reason}).",
               partly="θ = {value:.3f} ± {error:.3f} differs from the paper's 0.98 beyond "
                      "its statistical error, by less than the window systematic "
                      "({reason}).",
               inconclusive="θ = {value:.3f} ± {error:.3f} lies between two and three "
                            "combined errors from the paper's 0.98 ({reason}).",
               no="θ = {value:.3f} ± {error:.3f} differs from the paper's 0.98 beyond the "
                  "statistical and window errors ({reason}).",
               not_comparable=(f"Our θ here is {C.fmt_pm(t['theta'], t['err'], 3)} (window "
                               f"systematic {t['syst']:.3f}), but it is not set against the "
                               "paper's 0.98: {reason}. Figure 12 measures θ(h) up to larger "
                               "heights." if math.isfinite(t["theta"]) else
                               "θ cannot be measured at this size ({reason}).")),
        S(f"The fit's own error (Poisson weights, every site taken as independent, inflated "
          f"by √(χ²/dof)) is {t['poisson_err']:.2g}; the bootstrap over realisations gives "
          f"{t['err']:.2g}."
          if math.isfinite(t["err"]) else ""),
        C.says(c_zero,
               yes="The weight at δy = 0 is the paper's 0.47 within errors at every measured "
                   "height ({reason}).",
               partly="The weight at δy = 0 is the paper's 0.47 within errors at some "
                      "measured heights and undecided at the others ({reason}).",
               inconclusive="The weight at δy = 0 is neither clearly the paper's 0.47 nor "
                            "clearly not at the measured heights ({reason}).",
               no="The weight at δy = 0 is not the paper's 0.47 at every measured height "
                  "({reason}).",
               not_comparable="The weight at δy = 0 could not be measured ({reason})."),
        S(f"Realisations in which the perturbation dies out contribute a whole row of zeros; "
          f"over the {int(alive.sum())} realisations whose row moves the weight is "
          f"{C.fmt_pm(za, za_err, 3)}."),
        C.says(c_sym,
               yes="Positive and negative displacements are equally frequent to within "
                   f"{SYMMETRY_TOLERANCE:g} ({{reason}}).",
               partly="",
               inconclusive="The sign balance cannot be decided at this ensemble size "
                            "({reason}).",
               no=f"The sign imbalance exceeds {SYMMETRY_TOLERANCE:g} ({{reason}}).",
               not_comparable="No site moves, so symmetry is undefined."),
        C.says(c_growth,
               yes="log10 δ_M grows linearly with h ({value:.4f} ± {error:.4f} per row): the "
                   "cutoff grows exponentially.",
               partly="",
               inconclusive="The growth of log10 δ_M is not resolved ({value:.4f} ± "
                            "{error:.4f} per row).",
               no="log10 δ_M does not grow with h ({value:.4f} ± {error:.4f} per row).",
               not_comparable="The cutoff could not be measured."),
        S("Note h ≤ H − 2 on an H-row system with the perturbation on row 1, so the top "
          "height of the paper preset is 1998 where the paper says 2000."),
    )
    numbers = {"theta_top": top.theta, "theta_top_err_poisson": top.theta_err,
               "theta_claim": t["theta"], "theta_claim_err": t["err"],
               "theta_claim_err_poisson": t["poisson_err"], "theta_claim_window_syst": t["syst"],
               "theta_claim_window_low": t["window"][0], "theta_claim_window_high": t["window"][1],
               "theta_bootstrap_failed_fraction": t["failed"],
               "zero_weight_top": zmean, "zero_weight_top_err": zerr,
               "positive_fraction_top": top.positive_fraction,
               "positive_fraction_top_err": float(b_sym.err),
               "cutoff_growth_per_row": growth.slope, "cutoff_growth_per_row_err": growth.slope_err}
    numbers = {k: float(v) for k, v in numbers.items() if v is not None and math.isfinite(v)}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {"realisations": n, "system": f"{m['size']}×{m['size']}"})



# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    L = params["size"]
    task = DistributionTask(L, L, tuple(params["heights"]), sample_histograms=True)
    return total([ensemble(task, params["samples"],
                           observables.estimated_resources(L, L, 1, distribution=True))])
