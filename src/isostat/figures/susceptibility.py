"""Figure 3 — susceptibility D_y versus O_v and versus H (paper Fig. "results_ab").

Compute: one :class:`isostat.lattice.observables.SusceptibilityTask` ensemble per point
``(H, O_v)`` (``W = H``), checkpointed under ``workdir/runs/H<H>_ov<O_v>``.
Report: the paper's four statements about panels (a) and (b) as claim records
with verdicts computed from ``log10 <D_y>`` and its bootstrap error over
realisations (:func:`isostat.stats.bootstrap_log10_mean`).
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
from isostat.stats import bootstrap_log10_mean, growth_rate, saturation, summarize_log_values

NUMBER = 3
NAME = "susceptibility"
TITLE = "Susceptibility D_y versus overconstraint density and system size"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 8 a, b"
PRESETS = {
    "test": {"a_heights": [12], "a_ov": [0.0, 0.1, 1.0], "b_ov": [0.0, 1.0], "b_heights": [12, 16],
             "samples": 3, "seed": 3},
    "quick": {"a_heights": [12, 24, 50], "a_ov": [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 70],
              "samples": 24, "seed": 3},
    "paper": {"a_heights": [12, 24, 50, 100],
              "a_ov": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 100, 150, 200],
              "samples": 200, "seed": 3},
    "large": {"a_heights": [12, 24, 50, 100, 200],
              "a_ov": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 100, 200, 400],
              "samples": 200, "seed": 3},
}

#: Coverage of the plotted and tabulated bootstrap intervals (one standard error).
LEVEL = 0.6827
#: Plateau band of :func:`isostat.stats.saturation` (decades of D_y).
PLATEAU_TOLERANCE = 0.1


def _points(params):
    pts = {(H, ov) for H in params["a_heights"] for ov in params["a_ov"]}
    pts |= {(H, ov) for H in params["b_heights"] for ov in params["b_ov"]}
    return sorted(pts)


def _key(H, ov):
    return f"H{H}_ov{ov:g}"


def compute(params: dict, workdir: Path, log=print) -> None:
    arrays = {}
    for H, ov in _points(params):
        res = run_ensemble(SusceptibilityTask(H, H, ov=ov), params["samples"], params["seed"],
                           resume_dir=workdir / "runs" / _key(H, ov))
        for f in ("log10_Dy", "trusted", "residual"):
            arrays[f"{f}_{_key(H, ov)}"] = res.data[f]
        log(f"    H = {H}, O_v = {ov:g}: {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


def _summary(a, H, ov) -> dict:
    """``log10 <D_y>`` of one point with its bootstrap interval over realisations."""
    lv = a[f"log10_Dy_{_key(H, ov)}"]
    trusted = a[f"trusted_{_key(H, ov)}"].astype(bool)
    s = summarize_log_values(lv)
    lo, hi = bootstrap_log10_mean(lv, seed=H, level=LEVEL)
    return {"log10_mean": s.log10_mean, "lo": lo, "hi": hi, "err": (hi - lo) / 2,
            "untrusted": int((~trusted).sum()), "n": len(lv),
            "max_residual": float(np.max(a[f"residual_{_key(H, ov)}"]))}


def _analysis(a, m) -> dict:
    """Every number the plot and the report use (one computation for both)."""
    pts = {p: _summary(a, *p) for p in _points(m)}
    n = sorted({s["n"] for s in pts.values()})
    top = max(m["a_ov"])
    rise = {}
    for H in m["a_heights"]:
        s0, s1 = pts[(H, 0.0)], pts[(H, top)]
        rise[H] = (s0["log10_mean"] - s1["log10_mean"], math.hypot(s0["err"], s1["err"]))
    curves = {}
    for ov in m["b_ov"]:
        s = [pts[(H, ov)] for H in m["b_heights"]]
        y = np.array([r["log10_mean"] for r in s])
        e = np.array([r["err"] for r in s])
        curves[ov] = {"y": y, "e": e,
                      "last_step": (float(y[-1] - y[-2]), float(math.hypot(e[-1], e[-2]))),
                      "growth": growth_rate(m["b_heights"], y, e) if ov == 0 else None,
                      "saturation": (saturation(m["b_heights"], y, e,
                                                tolerance=PLATEAU_TOLERANCE) if ov > 0 else None)}
    return {"points": pts, "n": n, "top_ov": top, "rise": rise, "curves": curves,
            "untrusted": sum(s["untrusted"] for s in pts.values()),
            "total": sum(s["n"] for s in pts.values()),
            "max_residual": max(s["max_residual"] for s in pts.values())}


def _n_text(r) -> str:
    n = r["n"]
    return (f"n = {n[0]} realisations per point" if len(n) == 1 else
            f"n = {n[0]}–{n[-1]} realisations per point")


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    r = _analysis(a, m)
    pts = r["points"]
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    ovs = np.array(m["a_ov"], dtype=float)
    x = np.where(ovs > 0, ovs, min(ovs[ovs > 0]) / 3)   # O_v = 0 drawn at the left edge
    for H in m["a_heights"]:
        s = [pts[(H, ov)] for ov in m["a_ov"]]
        y = np.array([p["log10_mean"] for p in s])
        e = np.array([[p["log10_mean"] - p["lo"] for p in s],
                      [p["hi"] - p["log10_mean"] for p in s]])
        ax.errorbar(x, y, yerr=e, fmt="o-", capsize=2, label=f"H = {H}")
    ax.set_xscale("log")
    ax.set_xlabel(r"density of overconstraints $O_v$ (leftmost points: $O_v = 0$)")
    ax.set_ylabel(r"$\log_{10}\langle D_y\rangle$ (bars: 68% bootstrap interval)")
    ax.set_title(r"(a) $D_y$ versus $O_v$")
    ax.legend()
    note_samples(ax, _n_text(r), loc="upper right")
    markers = ["o", "s", "D", "^", "v", "<", ">"]
    Hs = np.array(m["b_heights"], dtype=float)
    for k, ov in enumerate(m["b_ov"]):
        s = [pts[(int(H), ov)] for H in Hs]
        y = np.array([p["log10_mean"] for p in s])
        e = np.array([[p["log10_mean"] - p["lo"] for p in s],
                      [p["hi"] - p["log10_mean"] for p in s]])
        bx.errorbar(Hs, y, yerr=e, fmt=markers[k % 7] + "-", capsize=2,
                    mfc="none" if ov == 0 else None, label=f"$O_v$ = {ov:g}")
    bx.set_xlabel("system height H (rows; W = H)")
    bx.set_ylabel(r"$\log_{10}\langle D_y\rangle$ (bars: 68% bootstrap interval)")
    bx.set_title(r"(b) $D_y$ versus $H$ at fixed $O_v$")
    bx.legend(loc="upper left")
    note_samples(bx, _n_text(r))
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    r = _analysis(a, m)
    pts, top, rise = r["points"], r["top_ov"], r["rise"]
    Ha = list(m["a_heights"])
    na = {H: pts[(H, 0.0)]["n"] for H in Ha}

    c_rise = Claim.judged(
        "rise",
        "D_y increases rapidly on approach to the isostatic limit O_v = 0 (Fig. a)",
        [Measured(f"log10[D_y(0)/D_y({top:g})] (H = {H})", *rise[H], na[H]) for H in Ha],
        claims.all_of([claims.at_least(*rise[H], 0.0) for H in Ha],
                      [f"H = {H}" for H in Ha], what="heights"))
    c_faster = Claim.judged(
        "faster_for_larger_H",
        "this increase is faster for larger systems, so D_y diverges at O_v = 0 as H → ∞",
        [Measured(f"log10[D_y(0)/D_y({top:g})] (H = {H})", *rise[H], na[H]) for H in Ha],
        claims.ordered([rise[H][0] for H in Ha], [rise[H][1] for H in Ha],
                       labels=[f"H = {H}" for H in Ha]) if len(Ha) > 1 else
        claims.not_comparable("only one height in panel (a) of this preset"))

    sat_curves = [ov for ov in m["b_ov"] if ov > 0]
    Hb = m["b_heights"]
    nb = pts[(Hb[-1], sat_curves[0] if sat_curves else 0.0)]["n"]
    measured, holding = [], 0
    for ov in sat_curves:
        c = r["curves"][ov]
        sat = c["saturation"]
        holding += int(sat.saturated)
        measured.append(Measured(f"O_v = {ov:g}: log10 D_y({Hb[-1]}) − log10 D_y({Hb[-2]})",
                                 *c["last_step"], nb))
        measured.append(Measured(f"O_v = {ov:g}: plateau log10 D_y from H = "
                                 f"{sat.saturation_height:g}" if sat.saturated else
                                 f"O_v = {ov:g}: no plateau yet; log10 D_y({Hb[-1]})",
                                 sat.plateau_log10 if sat.saturated else c["y"][-1],
                                 sat.plateau_log10_err if sat.saturated else c["e"][-1], nb))
    rising = ", ".join(f"{ov:g}" for ov in sat_curves
                       if not r["curves"][ov]["saturation"].saturated) or "none"
    # a curve still rising at the largest H computed is undecided, not a counterexample
    j_sat = claims.fraction_holds(holding, len(sat_curves),
                                  partly=1 / max(1, len(sat_curves)),
                                  otherwise="inconclusive",
                                  what=f"O_v > 0 curves with a plateau (the last points within "
                                       f"{PLATEAU_TOLERANCE:g} decades or 2σ of the last)")
    c_sat = Claim.judged("saturation",
                         "For any O_v ≠ 0, D_y goes to a finite limit for large sizes (Fig. b)",
                         measured, j_sat)
    g = r["curves"][0.0]["growth"] if 0.0 in r["curves"] else None
    c_div = Claim.judged(
        "divergence_ov0",
        "while it diverges with system size if O_v = 0 (Fig. b)",
        [Measured(f"O_v = 0: slope of log10 <D_y> versus H (H = {Hb[0]}–{Hb[-1]})",
                  g.slope, g.slope_err, pts[(Hb[-1], 0.0)]["n"], "decades/row", 4)]
        if g is not None else [],
        claims.at_least(g.slope, g.slope_err, 0.0, digits=4) if g is not None else
        claims.not_comparable("no O_v = 0 curve in panel (b) of this preset"))
    elastic = [p for p in r["points"] if p[1] > 0]
    n_el = sum(pts[p]["n"] for p in elastic)
    bad_el = sum(pts[p]["untrusted"] for p in elastic)
    c_acc = Claim.judged(
        "elastic_accuracy",
        "The O_v > 0 points solve the linear elastic equations accurately: every sample's "
        "solve passes its residual and forward-error checks (the exact-versus-elastic "
        "cross-check the paper made is not part of this figure)",
        [Measured("samples whose solution is flagged untrusted", bad_el, math.nan, n_el,
                  digits=0),
         Measured("largest relative residual", r["max_residual"], math.nan, n_el, digits=1)],
        claims.fraction_holds(n_el - bad_el, n_el, what="O_v > 0 samples with a trusted solve"),
        kind="method check")
    table = (c_rise, c_faster, c_sat, c_div, c_acc)

    n = r["n"]
    n_txt = f"{n[0]}" if len(n) == 1 else f"{n[0]}–{n[-1]}"
    sentences = [
        Sentence(f"D_y = Σ δy² for the boundary shift, averaged over {n_txt} disorder "
                 "realisations per point, with the exact engine at O_v = 0 and the sparse "
                 "elastic solver at O_v > 0; errors are 68% bootstrap intervals over "
                 "realisations of log10 <D_y>."),
        says(c_rise, yes="At every height D_y rises as overconstraints are removed, by "
                         "more than twice its error.",
             partly="D_y rises as overconstraints are removed at some heights, but the rise "
                    "is within two errors at others ({reason}).",
             inconclusive="The rise of D_y as overconstraints are removed is within two "
                          "errors at every height ({reason}).",
             no="At some height D_y does not rise towards O_v = 0 ({reason}).",
             not_comparable="The rise towards O_v = 0 cannot be judged ({reason})."),
        says(c_faster, yes="The rise grows with H at every step, as the paper says.",
             partly="The rise grows with H where the steps are resolved, but not every step "
                    "between heights is resolved beyond two errors ({reason}).",
             inconclusive="No step of the rise between heights is resolved beyond two errors "
                          "({reason}).",
             no="The rise does not grow with H at every step ({reason}).",
             not_comparable="Whether the rise grows with H cannot be judged here ({reason})."),
        says(c_sat, yes="Every O_v > 0 curve reaches a plateau within the heights computed.",
             partly=f"Some O_v > 0 curves reach a plateau; the curve(s) at O_v = {rising} "
                    f"still rise at H = {Hb[-1]}, the largest height computed here.",
             inconclusive=f"No O_v > 0 curve has reached a plateau by H = {Hb[-1]}, the "
                          "largest height computed here.",
             no="",
             not_comparable="No O_v > 0 curve to judge."),
        says(c_div, yes="At O_v = 0 log10 <D_y> grows with H (slope {value:.4f} ± {error:.4f} "
                        "per row).",
             partly="",
             inconclusive="At O_v = 0 the growth with H is not resolved beyond two errors "
                          "({reason}).",
             no="At O_v = 0 log10 <D_y> does not grow with H here.",
             not_comparable="The O_v = 0 growth cannot be judged ({reason})."),
        says(c_acc, yes="Every elastic solve passed its residual and forward-error checks.",
             partly="", inconclusive="",
             no="Not every elastic solve passed its checks ({reason}).",
             not_comparable="No elastic solves in this preset."),
        Sentence("The elastic solver itself is cross-checked against the exact engine at "
                 "O_v = 0 by the package's tests, not in this figure."),
        Sentence("D_y is broadly distributed at small O_v (a few realisations dominate the "
                 "mean), so its errors there are large. O_v = 0 points are drawn at the left "
                 "edge of the logarithmic O_v axis."),
    ]
    if 1.0 in r["curves"]:
        step = r["curves"][1.0]["last_step"][0]
        sentences.append(Sentence(
            f"At O_v = 1 (the full triangular lattice, no disorder, so every realisation is "
            f"the same) D_y still changes by {step:.3f} decades from H = {Hb[-2]} to "
            f"{Hb[-1]}: a slow approach to its limit."))
    if max(Ha) < 100:
        sentences.append(Sentence(f"The paper's panel (a) goes to H = 100; this preset stops "
                                  f"at H = {max(Ha)} (the paper preset reaches 100)."))
    numbers = {}
    for H in Ha:
        numbers[f"a_log10_ratio_H{H}"], numbers[f"a_log10_ratio_H{H}_err"] = rise[H]
    if g is not None:
        numbers["b_growth_ov0"], numbers["b_growth_ov0_err"] = g.slope, g.slope_err
    for ov in sat_curves:
        sat = r["curves"][ov]["saturation"]
        numbers[f"b_plateau_ov{ov:g}"] = sat.plateau_log10
        numbers[f"b_last_step_ov{ov:g}"] = r["curves"][ov]["last_step"][0]
    numbers["untrusted_samples"] = float(r["untrusted"])
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    samples = {"realisations per point": n[0] if len(n) == 1 else f"{n[0]}–{n[-1]}",
               "points (H, O_v)": len(pts), "realisations in all": r["total"]}
    return claims.FigureReport(NUMBER, TITLE, table, sentences, numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    return total(ensemble(SusceptibilityTask(H, H, ov=ov), params["samples"],
                          observables.estimated_resources(H, H, 1, ov=ov))
                 for H, ov in _points(params))
