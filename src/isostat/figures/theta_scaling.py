"""Figure 12 — θ(h), ρ and the weight at δy = 0 far beyond the paper's heights (issue 26).

The paper fits θ = 0.98 at h = 2000, *suggests* θ → 1 and concludes ρ = 1 from
normalisation (``P_h(δy) ~ h^-ρ |δy|^-θ``), and reports a weight 0.47 at ``δy = 0`` "at any
height".  Compute: one :class:`isostat.lattice.scaling.ThetaStudyTask` ensemble per run
(``W = H = max h + 2``, each realisation's histograms kept, the field never stored),
checkpointed under ``workdir/runs/run<i>``.  Plot and report read the saved data only and
analyse it with :func:`isostat.lattice.scaling.analyse_task_data` (definitions of θ, its
window systematic, ρ at fixed ``δy``, the zero weight and ``δ_M(h)``: that module's
docstring).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import EnsembleJob, run_ensembles
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.data import load_data, memoised_on_data, save_data
from isostat.lattice import observables
from isostat.lattice.scaling import (
    WINDOW_FRACTION,
    WINDOW_SYSTEMATIC_TEXT,
    ThetaStudyTask,
    analyse_task_data,
)

NUMBER = 12
NAME = "theta_scaling"
TITLE = "θ(h), ρ and the weight at δy = 0 at large heights (O_v = 0)"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "beyond the paper (its Fig. 9 b claims at larger heights)"
PAPER_ZERO_WEIGHT = 0.47
#: θ(h) "increases towards 1" is judged on the last TREND_POINTS heights with a θ.
TREND_POINTS = 4
#: The paper's own height: an asymptotic claim is judged only with θ measured beyond it.
PAPER_HEIGHT = 2000
_LOW = [50, 100, 200, 300, 400, 600, 800, 1000, 1500, 2000]
PRESETS = {
    "test": {"runs": [{"heights": [50, 100, 200, 300], "samples": 6}], "seed": 26},
    "quick": {"runs": [{"heights": _LOW[:-1], "samples": 40}], "seed": 26},
    "paper": {"runs": [{"heights": _LOW + [3000, 4000, 6000, 8000, 10000, 15000, 20000, 30000],
                        "samples": 100},
                       {"heights": [20000, 30000, 50000, 70000, 100000], "samples": 20}],
              "seed": 26},
    "large": {"runs": [{"heights": _LOW + [3000, 4000, 6000, 8000, 10000, 15000, 20000, 30000],
                        "samples": 400},
                       {"heights": [20000, 30000, 50000, 70000, 100000], "samples": 100}],
              "seed": 26},
}


def _task(run: dict) -> ThetaStudyTask:
    hs = sorted(int(h) for h in run["heights"])
    return ThetaStudyTask(hs[-1] + 2, hs[-1] + 2, tuple(hs))


# --------------------------------------------------------------------------- compute


def compute(params: dict, workdir: Path, log=print) -> None:
    arrays = {}
    tasks = [_task(run) for run in params["runs"]]
    results = run_ensembles([EnsembleJob(task, run["samples"], params["seed"] + i,
                                         workdir / "runs" / f"run{i}")
                             for i, (task, run) in enumerate(zip(tasks, params["runs"]))])
    for i, (run, task, res) in enumerate(zip(params["runs"], tasks, results)):
        for key in task.per_sample:
            arrays[f"run{i}_{key}"] = res.data[key]
        log(f"    {task.width} x {task.height}: {run['samples']} samples in {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


@memoised_on_data  # the plot and the report analyse the same data: once
def _analyse(a, m) -> list:
    """One :class:`isostat.lattice.scaling.ThetaStudy` per run (plot and report share it)."""
    out = []
    for i, run in enumerate(m["runs"]):
        task = _task(run)
        data = {key: a[f"run{i}_{key}"] for key in task.per_sample}
        out.append(analyse_task_data(task, data))
    return out


def _points(studies) -> list:
    """Every measured height of every run, as ``(run, HeightScaling)``, by height."""
    return sorted(((i, q) for i, s in enumerate(studies) for q in s.heights),
                  key=lambda p: (p[1].height, p[0]))


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    studies = _analyse(a, m)
    plt = pyplot()
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(16, 5.0))
    for i, s in enumerate(studies):
        q = [r for r in s.heights if math.isfinite(r.theta)]
        h = np.array([r.height for r in q], dtype=float)
        lab = f"W = H = {max(r.height for r in s.heights) + 2}, n = {s.samples}"
        ax.errorbar(h, [r.theta for r in q],
                    yerr=[math.hypot(r.theta_err, np.nan_to_num(r.theta_window_syst)) for r in q],
                    fmt="o", color=f"C{i}", alpha=0.35, capsize=0, lw=3)
        ax.errorbar(h, [r.theta for r in q], yerr=[r.theta_err for r in q], fmt="o-",
                    color=f"C{i}", capsize=3, label=lab)
        if math.isfinite(s.theta_inf):
            qi = [r for r in s.heights if r.height in s.theta_inf_heights]
            ax.plot([r.height for r in qi],
                    [s.theta_inf - s.theta_inf_kappa / r.log10_cutoff for r in qi], "--",
                    color=f"C{i}", lw=1,
                    label=f"θ_∞ − κ/log10 δ_M: θ_∞ = {C.fmt_pm(s.theta_inf, s.theta_inf_err, 4)}")
        hz = np.array([r.height for r in s.heights], dtype=float)
        bx.errorbar(hz, [r.zero_weight for r in s.heights],
                    yerr=[r.zero_weight_err for r in s.heights], fmt="s-", color=f"C{i}",
                    capsize=3, label=f"all realisations ({lab})")
        bx.errorbar(hz, [r.zero_weight_moving for r in s.heights],
                    yerr=[r.zero_weight_moving_err for r in s.heights], fmt="^:",
                    color=f"C{i}", capsize=3, label="realisations whose row moves")
        ql = [r for r in s.heights if math.isfinite(r.rho_local)]
        cx.errorbar([r.height for r in ql], [r.rho_local for r in ql],
                    yerr=[r.rho_local_err for r in ql], fmt="o-", color=f"C{i}", capsize=3,
                    label=f"local ρ (h, next h); all heights: ρ = "
                          f"{C.fmt_pm(s.rho, s.rho_err, 2)} ± {s.rho_window_syst:.2f} (window)")
    hall = [q.height for s in studies for q in s.heights]
    for axis in (ax, bx, cx):                # explicit limits: a panel may have no point
        axis.set_xscale("log")
        axis.set_xlim(min(hall) / 1.5, max(max(hall), 2000) * 1.5)
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.plot([2000], [0.98], "k*", ms=10, label="paper: θ = 0.98 at h = 2000")
    ax.set_xlabel("height h above the perturbation (rows)")
    ax.set_ylabel("θ(h)")
    ax.set_title(f"θ of P_h(δy > 0), window {WINDOW_FRACTION[0]:g}–{WINDOW_FRACTION[1]:g} of "
                 "log10 δ_M(h)\nbars: bootstrap over realisations; pale: with window "
                 "systematic", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    bx.axhline(PAPER_ZERO_WEIGHT, color="k", lw=0.8, ls=":", label="paper: 0.47")
    bx.set_ylim(0, 1)
    bx.set_xlabel("height h (rows)")
    bx.set_ylabel("weight at δy = 0")
    bx.set_title("weight at δy = 0 (±1 s.e. over realisations)", fontsize=9)
    bx.legend(fontsize=7)
    cx.axhline(1.0, color="k", lw=0.8, ls=":", label="paper: ρ = 1")
    cx.set_xlabel("height h (rows)")
    cx.set_ylabel("ρ = −d log P_h(δy) / d log h at fixed δy")
    cx.set_title("ρ from P_h at fixed δy (bootstrap errors)", fontsize=9)
    cx.legend(fontsize=7)
    note_samples(cx, "; ".join(f"n = {s.samples}" for s in studies), loc="upper left")
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def theta_to_one_judgement(points) -> C.Judgement:
    """Verdict on "θ → 1" from ``(h, θ, σ_stat, σ_window)`` of the fitted heights."""
    rule = (f"judged only with θ beyond the paper's h = {PAPER_HEIGHT}; with θ over the "
            f"last {TREND_POINTS} heights not decreasing (no step down by > "
            f"{C.YES_SIGMA:g}σ_stat): yes if θ at the largest height is 1 within "
            f"{C.YES_SIGMA:g}σ_stat, partly if only within {C.YES_SIGMA:g}·sqrt(σ_stat² + "
            f"σ_window²) or if θ still increases there (every step up by > "
            f"{C.YES_SIGMA:g}σ_stat) without being 1; no if θ decreases, or is more than "
            f"{C.NO_SIGMA:g}σ from 1 with no step up resolved; inconclusive otherwise "
            f"(σ_window: {WINDOW_SYSTEMATIC_TEXT})")
    if not points:
        return C.not_comparable("no height with a θ fit", rule)
    h, t, e, s = points[-1]
    if h <= PAPER_HEIGHT:
        return C.not_comparable(f"θ measured up to h = {h} only (≤ the paper's {PAPER_HEIGHT}): "
                                "the asymptotic claim is not tested", rule)
    top = C.within(t, e, 1.0, systematic=s if math.isfinite(s) else 0.0)
    last = points[-TREND_POINTS:]
    trend = C.ordered([p[1] for p in last], [p[2] for p in last], increasing=True,
                      labels=[f"h = {p[0]}" for p in last])
    if len(last) < 2:
        trend = C.Judgement("inconclusive", trend.rule, "one height: no trend")
    if trend.verdict == "no":
        verdict = "no"
    elif top.verdict == "yes":
        verdict = "yes"
    elif top.verdict == "partly" or trend.verdict == "yes":
        verdict = "partly"
    elif top.verdict == "no" and trend.verdict == "inconclusive":
        verdict = "no"
    else:
        verdict = "inconclusive"
    return C.Judgement(verdict, rule, f"at h = {h}: {top.reason}; trend: {trend.reason}")


def rho_judgement(rho: float, err: float, syst: float) -> C.Judgement:
    """Verdict on ρ = 1 (figure 5's rule for θ, :func:`claims.within` with the window
    systematic): "yes" when the statistical error alone covers the difference (2σ),
    "partly" when only the window systematic makes it do so, "inconclusive" within 3σ of
    both, "no" otherwise.  The window systematic of ρ at fixed δy is mostly physics, not
    noise (ρ there depends on where in the distribution δy sits), so it may not turn a miss
    into a hit."""
    j = C.within(rho, err, 1.0, systematic=syst if math.isfinite(syst) else 0.0)
    return C.Judgement(j.verdict, j.rule + f"; σ_stat: bootstrap over realisations; "
                                           f"systematic: {WINDOW_SYSTEMATIC_TEXT}", j.reason)


def report(workdir: Path):
    a, m = load_data(workdir)
    return build_report(a, m)


def build_report(a, m):
    studies = _analyse(a, m)
    pts = _points(studies)
    # heights beyond the engine's exponent range (never, since per-value exponents) are
    # reported, never judged
    over = sorted({q.height for _, q in pts if q.range_exceeded})
    fitted = [(q.height, q.theta, q.theta_err, q.theta_window_syst) for _, q in pts
              if math.isfinite(q.theta) and math.isfinite(q.theta_err) and not q.range_exceeded]
    # one θ per height: the run with the smaller error where two runs share a height
    best = {}
    for p in fitted:
        if p[0] not in best or p[2] < best[p[0]][2]:
            best[p[0]] = p
    fitted = [best[h] for h in sorted(best)]
    n_min = min(s.samples for s in studies)
    top = fitted[-1] if fitted else None
    theta_m = tuple(C.Measured(f"θ (h = {h}, bootstrap)", t, e, None, digits=4)
                    for h, t, e, s in fitted[-TREND_POINTS:])
    theta_m += (C.Measured(f"window systematic of θ at h = {top[0]}" if top else
                           "window systematic", top[3] if top else math.nan, digits=4),)
    ext = max(studies, key=lambda s: len(s.theta_inf_heights))
    theta_m += (C.Measured("θ_∞ of θ(h) = θ_∞ − κ / log10 δ_M(h) (h = "
                           f"{', '.join(map(str, ext.theta_inf_heights)) or '–'}; not judged)",
                           ext.theta_inf, ext.theta_inf_err, ext.samples, digits=4),)
    c_theta = C.Claim.judged(
        "theta_to_1", "θ = 0.98 at h = 2000 suggests that θ → 1 asymptotically",
        theta_m, theta_to_one_judgement(fitted))

    s0 = studies[0]
    rho_m = (C.Measured(f"ρ (P_h at fixed δy, h = {', '.join(map(str, s0.rho_heights)) or '–'})",
                        s0.rho, s0.rho_err, s0.samples),
             C.Measured("window systematic of ρ", s0.rho_window_syst, samples=s0.samples),
             C.Measured("ρ of the amplitude A_h of P_h = A_h δy^-θ_h (not judged)",
                        s0.rho_prefactor, s0.rho_prefactor_err, s0.samples))
    locs = [(i, q) for i, q in pts if math.isfinite(q.rho_local)]
    if locs:
        i, q = locs[-1]
        rho_m += (C.Measured(f"local ρ between h = {q.height} and the next height (not judged)",
                             q.rho_local, q.rho_local_err, studies[i].samples),)
    j_rho = rho_judgement(s0.rho, s0.rho_err, s0.rho_window_syst) if math.isfinite(s0.rho) \
        else C.not_comparable(s0.rho_reason or "no ρ fit")
    c_rho = C.Claim.judged("rho_1", "Normalization then requires ρ = 1 (P_h(δy) ~ h^-ρ "
                                    "|δy|^-θ, with θ → 1 and δ_M(h) growing exponentially)",
                           rho_m, j_rho)

    zj, zl, zm = [], [], []
    for i, q in pts:
        zj.append(C.not_comparable(f"|δy| spans {q.log10_spread:.0f} decades in one "
                                   "realisation, beyond the engine's exponents: zeros not exact")
                  if q.range_exceeded else
                  C.within(q.zero_weight, q.zero_weight_err, PAPER_ZERO_WEIGHT))
        zl.append(f"h = {q.height}" + (f" (run {i})" if len(studies) > 1 else ""))
        zm.append(C.Measured(f"weight at δy = 0, h = {q.height}", q.zero_weight,
                             q.zero_weight_err, studies[i].samples))
    c_zero = C.Claim.judged(
        "zero_weight_any_height", f"Weight {PAPER_ZERO_WEIGHT} at δy = 0 at any height "
        "(judged at every measured height, all realisations)", zm,
        C.all_of(zj, zl, what="measured heights"))

    claims = (c_theta, c_rho, c_zero)
    S = C.Sentence
    theta_text = ", ".join(f"{t:.4f} ± {e:.4f} (h = {h})" for h, t, e, _ in fitted[-TREND_POINTS:])
    moving = [(q.height, q.zero_weight_moving, q.zero_weight_moving_err) for _, q in pts]
    sentences = (
        S(f"{len(studies)} ensemble(s) of isostatic W × H networks (W = H = largest height + 2, "
          f"so the cone never wraps), {', '.join(str(s.samples) for s in studies)} "
          "realisations, histograms of δy streamed at every height; every error is one "
          "standard error over realisations (θ and ρ by a bootstrap resampling whole "
          f"realisations), and the window systematic is the {WINDOW_SYSTEMATIC_TEXT}."),
        S(f"θ at the largest heights: {theta_text}." if fitted else
          "No height has a cutoff beyond 3 decades, so θ is not fitted."),
        S(f"At h = {', '.join(map(str, over))} the nonzero |δy| of one realisation span more "
          "decades than the engine's exponents hold: those heights are shown but not used for "
          "any verdict or fit." if over else ""),
        C.says(c_theta,
               yes="θ reaches 1 within its errors at the largest height ({reason}).",
               partly="θ still increases with h, or is 1 only within the window "
                      "systematic, at the largest heights ({reason}).",
               inconclusive="Whether θ tends to 1 is not decided by the measured heights "
                            "({reason}).",
               no="θ does not approach 1 over the measured heights ({reason}).",
               not_comparable="θ → 1 cannot be judged here ({reason})."),
        C.says(c_rho,
               yes="ρ from P_h at fixed δy is {value:.3f} ± {error:.3f}: 1 within errors "
                   "({reason}).",
               partly="ρ from P_h at fixed δy is {value:.3f} ± {error:.3f}: not 1 beyond its "
                      "statistical error, but within the window systematic ({reason}).",
               inconclusive="ρ from P_h at fixed δy is {value:.3f} ± {error:.3f}: two to three "
                            "combined errors from 1 ({reason}).",
               no="ρ from P_h at fixed δy is {value:.3f} ± {error:.3f}, not 1 ({reason}).",
               not_comparable="ρ cannot be measured here ({reason})."),
        S(f"The amplitude A_h of P_h = A_h δy^-θ_h (each height's own θ, δy in units of the "
          f"shift) falls like h^-ρ with ρ = {C.fmt_pm(s0.rho_prefactor, s0.rho_prefactor_err, 3)} "
          "on the same decades; the two exponents differ because P_h at fixed δy also "
          "changes through δy^-θ_h while θ changes with h (by about log10 δy · dθ/d log10 h)."
          if math.isfinite(s0.rho_prefactor) else ""),
        C.says(c_zero,
               yes="The weight at δy = 0 is 0.47 within errors at every measured height.",
               partly="The weight at δy = 0 is 0.47 within errors at some heights and "
                      "undecided at the others ({reason}).",
               inconclusive="The weight at δy = 0 is neither clearly 0.47 nor clearly not at "
                            "the measured heights ({reason}).",
               no="The weight at δy = 0 differs from 0.47 at some measured heights "
                  "({reason}).",
               not_comparable="The weight at δy = 0 was not measured."),
        S("Over the realisations whose row moves the weight at δy = 0 is "
          + ", ".join(f"{C.fmt_pm(w, e, 3)} (h = {h})" for h, w, e in moving[::max(1, len(moving) // 5)])
          + "; the rest of the pooled weight comes from realisations in which the perturbation "
            "died out."),
        S(f"If log10|δy| / log10 δ_M(h) has a limiting distribution, 1 − θ(h) = κ / log10 "
          f"δ_M(h) on the window; fitted to the heights whose cutoff reaches 10^30 (h = "
          f"{', '.join(map(str, ext.theta_inf_heights))}), θ(h) = θ_∞ − κ / log10 δ_M(h) gives "
          f"θ_∞ = {C.fmt_pm(ext.theta_inf, ext.theta_inf_err, 4)} and κ = "
          f"{ext.theta_inf_kappa:.3f} (χ²/dof = {ext.theta_inf_chi2_dof:.2g}, errors "
          "combining the bootstrap and the window systematic of each height; the heights share "
          "realisations, so the χ² is indicative). The same form makes ρ at fixed δy inside "
          "the window about 1 + u κ ln 10 for δy = δ_M^u, tending to 1 only at fixed δy as "
          "h → ∞." if math.isfinite(ext.theta_inf) else
          "θ(h) is not extrapolated: fewer than three heights have a cutoff beyond 10^30."),
    )
    numbers = {"rho": s0.rho, "rho_err": s0.rho_err, "rho_window_syst": s0.rho_window_syst,
               "rho_prefactor": s0.rho_prefactor, "rho_prefactor_err": s0.rho_prefactor_err,
               "theta_inf": ext.theta_inf, "theta_inf_err": ext.theta_inf_err,
               "theta_inf_kappa": ext.theta_inf_kappa,
               "theta_inf_chi2_dof": ext.theta_inf_chi2_dof}
    for i, q in pts:
        tag = f"h{q.height}" + (f"_run{i}" if len(studies) > 1 else "")
        numbers.update({f"theta_{tag}": q.theta, f"theta_err_{tag}": q.theta_err,
                        f"theta_window_syst_{tag}": q.theta_window_syst,
                        f"zero_weight_{tag}": q.zero_weight,
                        f"zero_weight_err_{tag}": q.zero_weight_err,
                        f"log10_cutoff_{tag}": q.log10_cutoff,
                        f"rho_local_{tag}": q.rho_local})
    numbers = {k: float(v) for k, v in numbers.items() if v is not None and math.isfinite(v)}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {"realisations": n_min if len(studies) == 1 else
                           ", ".join(str(s.samples) for s in studies),
                           "largest height": max(q.height for _, q in pts)})


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    out = []
    for run in params["runs"]:
        task = _task(run)
        lib = observables.estimated_resources(task.width, task.height, 1, distribution=True)
        hist = 16.0 * len(task.heights) * (task.bins.fine_top - task.bins.low + 1) \
            * task.bins.fine_bins_per_decade
        out.append(ensemble(task, run["samples"], lib, nbytes=lib.bytes + hist))
    return total(out)
