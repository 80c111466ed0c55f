"""Figure 13 — the saturation length ℓ(O_v) of the isostatic transition (issue 27).

Compute: :func:`isostat.lattice.crossover.crossover_ensembles` (one accurate-solve ensemble per
``(O_v, H)``, ``W = width_ratio · H``, checkpointed under ``workdir/runs/ov<O_v>_H<H>``), saved
per sample.  Plot and report use the same analysis
(:func:`isostat.lattice.crossover.summarise_crossover`): (a) ``<log10 D_y>(H)`` per ``O_v`` with
its fit, (b) ``ℓ(O_v)`` (two definitions, typical and mean) against the ladder's and mean
field's exponents, (c) ``log10 D_max(O_v)``, (d) the collapse ``log D_y / log D_max`` against
``(H - 2)/ℓ``.  Verdicts compare ``ν`` with mean field (1/2) and the exact ladder (0.67
typical, 0.86 mean), the fit-range spread counted as a systematic error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat.figures import claims
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.claims import Claim, Measured, Sentence, says
from isostat.figures.data import load_data, memoised_on_data, save_data
from isostat.lattice import crossover
from isostat.lattice.crossover import CrossoverTask, crossover_ensembles, summarise_crossover

NUMBER = 13
NAME = "crossover"
TITLE = "The saturation length of the isostatic transition, l(O_v)"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "beyond the paper"
PRESETS = {
    "test": {"ovs": [0.1, 0.3], "heights": [5, 8, 12], "samples": 4, "width_ratio": 1.0,
             "seed": 12, "n_boot": 20},
    "quick": {"ovs": [0.01, 0.02, 0.05, 0.1], "heights": [6, 9, 15, 24, 39, 62, 100],
              "samples": 24, "width_ratio": 1.0, "seed": 12, "n_boot": 200},
    "paper": {"ovs": [0.002, 0.005, 0.01, 0.02, 0.05, 0.1],
              "heights": [6, 9, 15, 24, 39, 62, 100, 160, 256, 400], "samples": 100,
              "width_ratio": 2.0, "seed": 12, "n_boot": 200},
    "large": {"ovs": [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1],
              "heights": [6, 9, 15, 24, 39, 62, 100, 160, 256, 400, 640, 1000], "samples": 200,
              "width_ratio": 2.0, "seed": 12, "n_boot": 200},
}

#: A collapse whose rms distance from the common curve is at most this counts (yes); up to
#: twice it, partly.  The typical curves scatter by ~0.1 decade per point at quick sizes.
COLLAPSE_RMS = 0.1


def _key(ov, H):
    return f"ov{ov:g}_H{H}"


def compute(params: dict, workdir: Path, log=print) -> None:
    raw = crossover_ensembles(params["ovs"], params["samples"], params["seed"],
                              heights=params["heights"], width_ratio=params["width_ratio"],
                              resume_dir=workdir / "runs",
                              log=lambda line: log(f"    {line}"))
    arrays = {}
    for j, ov in enumerate(raw["ovs"]):
        for k, H in enumerate(raw["heights"]):
            for f in ("log10_Dy", "trusted", "float64_error"):
                arrays[f"{f}_{_key(ov, H)}"] = raw[f][j][k]
    save_data(workdir, arrays, {**params, "widths": raw["widths"]})


@memoised_on_data  # the plot and the report analyse the same data: once
def _study(a, m):
    ovs, hs = m["ovs"], m["heights"]
    data = [[a[f"log10_Dy_{_key(ov, H)}"] for H in hs] for ov in ovs]
    extra = [{"untrusted": int(sum(np.sum(~a[f"trusted_{_key(ov, H)}"].astype(bool))
                                   for H in hs)),
              "max_float64_error": float(max(np.max(a[f"float64_error_{_key(ov, H)}"])
                                             for H in hs))} for ov in ovs]
    return summarise_crossover(ovs, [hs] * len(ovs), m["widths"], data,
                               width_ratio=m["width_ratio"], seed=m["seed"],
                               n_boot=m["n_boot"], extra_by_ov=extra)


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    st = _study(a, m)
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 8.0))
    ax = axes[0, 0]
    for j, p in enumerate(st.points):
        h = np.array(p.heights, dtype=float)
        ax.errorbar(h, p.log10_Dy_typical, yerr=p.log10_Dy_typical_err, fmt="o", ms=3,
                    color=f"C{j}", capsize=2, label=f"$O_v$ = {p.ov:g}")
        if math.isfinite(p.saturation_length):
            xx = np.linspace(h.min(), h.max(), 100)
            ax.plot(xx, p.log10_Dy_plateau * (1 - np.exp(-(xx - 2) / p.saturation_length)),
                    "-", lw=0.8, color=f"C{j}")
    ax.set_xscale("log")
    ax.set_xlabel("height H (rows; W = %g H)" % m["width_ratio"])
    ax.set_ylabel(r"$\langle\log_{10} D_y\rangle$ (typical)")
    ax.set_title("(a) D_y(H) and the fits P(1 − exp(−(H−2)/ℓ))")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    ov = np.array([p.ov for p in st.points])
    for key, err, fmt, lab in (("saturation_length", "saturation_length_err", "o",
                                f"ℓ (typical fit): ν = {st.nu:.2f} ± {st.nu_err:.2f}"),
                               ("saturation_length_half", "saturation_length_half_err", "s",
                                f"ℓ½ (half plateau): ν = {st.nu_half:.2f} ± "
                                f"{st.nu_half_err:.2f}"),
                               ("saturation_length_mean", "saturation_length_mean_err", "^",
                                f"ℓ (mean curve): ν = {st.nu_mean:.2f} ± {st.nu_mean_err:.2f}")):
        v = np.array([getattr(p, key) for p in st.points])
        e = np.array([getattr(p, err) for p in st.points])
        ax.errorbar(ov, v, yerr=np.nan_to_num(e), fmt=fmt, capsize=2, label=lab)
    ref = np.array([p.saturation_length for p in st.points])
    if np.isfinite(ref).any():
        k = int(np.nanargmin(np.abs(np.log(ov) - np.log(ov).mean())))
        xx = np.geomspace(ov.min(), ov.max(), 20)
        for nu, ls, lab in ((st.mean_field_nu, ":", "mean field 1/2"),
                            (st.ladder_nu_typical, "--", "ladder typical 0.67"),
                            (st.ladder_nu_mean, "-.", "ladder mean 0.86")):
            ax.plot(xx, ref[k] * (xx / ov[k]) ** -nu, ls, color="gray", lw=1, label=lab)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("$O_v$")
    ax.set_ylabel("saturation length (free rows)")
    ax.set_title("(b) ℓ(O_v)")
    ax.legend(fontsize=6)
    ax = axes[1, 0]
    P = np.array([p.log10_Dy_plateau for p in st.points])
    Pe = np.array([p.log10_Dy_plateau_err for p in st.points])
    ax.errorbar(ov, P, yerr=np.nan_to_num(Pe), fmt="o", capsize=2,
                label=f"typical: μ = {st.plateau_exponent:.2f} ± {st.plateau_exponent_err:.2f}")
    ax.plot(ov, [p.log10_Dy_plateau_mean for p in st.points], "^", label="mean curve")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("$O_v$")
    ax.set_ylabel(r"$\log_{10} D_{\max}$")
    ax.set_title(r"(c) plateau $\log_{10} D_{\max} \propto O_v^{-\mu}$")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    for j, p in enumerate(st.points):
        if math.isfinite(p.saturation_length) and p.log10_Dy_plateau > 0:
            x = (np.array(p.heights) - 2) / p.saturation_length
            ax.plot(x, np.array(p.log10_Dy_typical) / p.log10_Dy_plateau, "o", ms=3,
                    color=f"C{j}", label=f"$O_v$ = {p.ov:g}")
    xx = np.geomspace(0.01, 100, 200)
    ax.plot(xx, 1 - np.exp(-xx), "k-", lw=1, label="1 − exp(−x)")
    ax.set_xscale("log")
    ax.set_xlabel("(H − 2) / ℓ")
    ax.set_ylabel(r"$\langle\log_{10} D_y\rangle / \log_{10} D_{\max}$")
    ax.set_title(f"(d) collapse (rms {st.collapse_rms:.3f})")
    ax.legend(fontsize=7)
    note_samples(axes[0, 0], f"n = {m['samples']} realisations per (O_v, H)")
    fig.tight_layout()
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    st = _study(a, m)
    n = m["samples"]
    sat = sum(p.saturated for p in st.points)
    lo, hi = st.nu_fit_range
    syst = (hi - lo) / 2 if math.isfinite(lo) and math.isfinite(hi) else 0.0
    m_nu = Measured("ν (ℓ ∝ O_v^-ν, typical fit)", st.nu, st.nu_err, n)
    m_nu_mean = Measured("ν (mean curve)", st.nu_mean, st.nu_mean_err, n)
    m_syst = Measured("fit-range half spread of ν", syst, math.nan, n)
    c_sat = Claim.judged(
        "saturation", "For any O_v > 0, D_y saturates at a finite plateau as H grows",
        [Measured(f"O_v = {p.ov:g}: ℓ", p.saturation_length, p.saturation_length_err, n,
                  "free rows", 1) for p in st.points],
        # a curve that has not saturated by the largest H is undecided, not a counterexample
        claims.fraction_holds(sat, len(st.points), partly=1 / max(1, len(st.points)),
                              otherwise="inconclusive", what="O_v values with H_max ≥ 2ℓ"))
    c_mf = Claim.judged(
        "nu_mean_field", "ℓ ∝ O_v^-1/2, the exponent of the paper's mean-field argument "
        "(made for the ladder)", [m_nu, m_syst],
        claims.within(st.nu, st.nu_err, st.mean_field_nu, systematic=syst), kind="our check")
    c_lt = Claim.judged(
        "nu_ladder_typical", "ℓ scales like the exact ladder's typical decay length, "
        "O_v^-0.67", [m_nu, m_syst],
        claims.within(st.nu, st.nu_err, st.ladder_nu_typical, systematic=syst),
        kind="our check")
    c_lm = Claim.judged(
        "nu_ladder_mean", "The mean curve's ℓ scales like the ladder's mean decay length, "
        "O_v^-0.86", [m_nu_mean, m_syst],
        claims.within(st.nu_mean, st.nu_mean_err, st.ladder_nu_mean, systematic=syst),
        kind="our check")
    rms = st.collapse_rms
    rule = (f"rms distance ≤ {COLLAPSE_RMS:g}: yes, ≤ {2 * COLLAPSE_RMS:g}: inconclusive, "
            "else no (decades relative to the plateau)")
    if not math.isfinite(rms):
        collapse = claims.not_comparable("no finite ℓ and plateau to scale by", rule)
    else:
        collapse = claims.Judgement("yes" if rms <= COLLAPSE_RMS else
                                    "inconclusive" if rms <= 2 * COLLAPSE_RMS else "no", rule,
                                    f"rms {rms:.3f} over {len(st.points)} curves")
    c_col = Claim.judged(
        "collapse", "log D_y / log D_max is one function of H/ℓ for all O_v",
        [Measured("rms distance from 1 − exp(−x)", rms, math.nan, n, digits=3)], collapse,
        kind="our check")
    table = (c_sat, c_mf, c_lt, c_lm, c_col)
    untrusted = sum(p.untrusted_samples for p in st.points)
    sentences = [
        Sentence(f"D_y(H) for O_v = {', '.join(f'{p.ov:g}' for p in st.points)} on W = "
                 f"{m['width_ratio']:g} H networks up to H = {max(m['heights'])}, {n} "
                 f"realisations per point, every solve accurate (exact stiffness and "
                 f"double-double refinement; {untrusted} untrusted)."),
        says(c_sat, yes="Every curve reaches its plateau within the heights computed ({reason}).",
             partly="Some curves reach their plateau ({reason}); the others need larger H.",
             inconclusive="No curve reaches its plateau within the heights computed "
                          "({reason}).",
             no="",
             not_comparable="Saturation cannot be judged ({reason})."),
        says(c_mf, yes="ν agrees with mean field's 1/2 ({reason}).",
             partly="ν is 1/2 only within the fit-range systematic ({reason}).",
             inconclusive="ν is two to three combined errors from mean field's 1/2 "
                          "({reason}).",
             no="ν differs from mean field's 1/2 ({reason}).",
             not_comparable="ν could not be measured ({reason})."),
        says(c_lt, yes="ν agrees with the ladder's typical 0.67 ({reason}).",
             partly="ν is the ladder's typical 0.67 only within the fit-range systematic "
                    "({reason}).",
             inconclusive="ν is two to three combined errors from the ladder's typical 0.67 "
                          "({reason}).",
             no="ν differs from the ladder's typical 0.67 ({reason}).",
             not_comparable="ν could not be measured ({reason})."),
        says(c_lm, yes="The mean curve's ν agrees with the ladder's mean 0.86 ({reason}).",
             partly="The mean curve's ν is 0.86 only within the fit-range systematic "
                    "({reason}).",
             inconclusive="The mean curve's ν is two to three combined errors from 0.86 "
                          "({reason}).",
             no="The mean curve's ν differs from the ladder's mean 0.86 ({reason}).",
             not_comparable="The mean curve's ν could not be measured ({reason})."),
        says(c_col, yes="The curves collapse onto 1 − exp(−(H−2)/ℓ) ({reason}).",
             partly="",
             inconclusive="The collapse is approximate: the rms distance lies between the "
                          "tolerance and twice it ({reason}).",
             no="The curves do not collapse onto one form ({reason}).",
             not_comparable="The collapse cannot be judged ({reason})."),
    ]
    numbers = {"nu": st.nu, "nu_err": st.nu_err, "nu_half": st.nu_half,
               "nu_half_err": st.nu_half_err, "nu_mean": st.nu_mean,
               "nu_mean_err": st.nu_mean_err, "nu_fit_low": lo, "nu_fit_high": hi,
               "plateau_exponent": st.plateau_exponent, "collapse_rms": st.collapse_rms}
    for p in st.points:
        numbers[f"saturation_length_ov{p.ov:g}"] = p.saturation_length
        numbers[f"saturation_length_err_ov{p.ov:g}"] = p.saturation_length_err
        numbers[f"log10_Dy_plateau_ov{p.ov:g}"] = p.log10_Dy_plateau
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    samples = {"realisations per (O_v, H)": n, "points": len(st.points) * len(m["heights"])}
    return claims.FigureReport(NUMBER, TITLE, table, sentences, numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    out = []
    for ov in params["ovs"]:
        for H in params["heights"]:
            W = max(2, int(round(params["width_ratio"] * H)))
            out.append(ensemble(CrossoverTask(W, H, ov), params["samples"],
                                crossover.estimated_resources(W, H, 1)))
    return total(out)
