"""Figure 6 — overconstraints kill criticality (paper Fig. "deltaov"): P_h(δy) at
O_v = 0.02 versus O_v = 0 on systems of height 100, and (c) the response to one stretched
bond inside its influence cone.

Compute: two :class:`isostat.lattice.observables.DistributionTask` ensembles (O_v = 0.02 and 0) and two
:class:`isostat.lattice.stress.StressDecayTask` ensembles, saved.  Panel (c) stretches a bond at
the bottom of the network (below site ``(W/2, 2)``, the apex of figure 5's cone) and
measures, layer by layer at height h above it and over the cone sites of that layer only,
the mean ``|δ|`` of the sites and the mean ``|δf|`` of the bonds below them: the paper's
statement (§3, Fig. "deltaov" and the conclusions) is that displacements grow with distance
on an isostatic network and decay on an overconstrained one, while stresses change far away
only with overconstraints.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import run_ensemble
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, network_bytes, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.data import load_data, save_data
from isostat.lattice import observables
from isostat.lattice.observables import DistributionTask, analyse_distribution
from isostat.lattice.stress import StressDecayTask
from isostat.stats import bootstrap, growth_rate, pooled_count_error

NUMBER = 6
NAME = "overconstraints"
TITLE = "Overconstraints kill criticality: P_h(δy) at O_v = 0.02 versus O_v = 0"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 11"
#: Force changes below this (units of k ε) are float64 rounding of an exact zero: the
#: elastic solve of an isostatic network reproduces δf = 0 to ~1e3 ulps of the
#: displacements it sums (|δ| ≲ 10^2 at these sizes), far below any real change (≥ 1e-4).
ROUNDING_FORCE = 1e-9
#: First layer of the decay/growth fits of panel (c) (layer 0 is the stretched bond's site).
FIT_H_MIN = 1
N_BOOT = 400
BOOT_SEED = 6
PRESETS = {
    "test": {"size": 20, "heights": [4, 10, 18], "ov": 0.02, "samples": 3, "seed": 6,
             "stress_size": 16, "stress_samples": 4},
    "quick": {"size": 60, "heights": [10, 20, 30, 40, 58], "ov": 0.02, "samples": 30, "seed": 6,
              "stress_size": 60, "stress_samples": 20},
    "paper": {"size": 100, "heights": [10, 20, 40, 60, 80, 98], "ov": 0.02, "samples": 400,
              "seed": 6, "stress_size": 100, "stress_samples": 100},
    "large": {"size": 200, "heights": [20, 50, 100, 150, 198], "ov": 0.02, "samples": 400,
              "seed": 6, "stress_size": 200, "stress_samples": 100},
}


# --------------------------------------------------------------------------- compute


def compute(params: dict, workdir: Path, log=print) -> None:
    L = params["size"]
    arrays = {}
    for tag, ov in (("iso", 0.0), ("ov", params["ov"])):
        task = DistributionTask(L, L, tuple(params["heights"]), ov=ov, hist_log10_min=-16,
                                hist_log10_max=20, sample_histograms=True)
        res = run_ensemble(task, params["samples"], params["seed"],
                           resume_dir=workdir / "runs" / tag)
        arrays["edges"] = task.edges()
        for k in ("zero", "positive", "negative", "cone_sites", "log10_cutoff", "trusted",
                  "sample_positive"):
            arrays[f"{k}_{tag}"] = res.data[k]
        log(f"    O_v = {ov:g}: {res.seconds:.1f} s")
    Ls = params["stress_size"]
    for tag, ov in (("iso", 0.0), ("ov", params["ov"])):
        task = StressDecayTask(Ls, Ls, ov=ov)
        res = run_ensemble(task, params["stress_samples"], params["seed"] + 1,
                           resume_dir=workdir / "runs" / f"stress_{tag}")
        for k in task.per_sample:
            arrays[f"stress_{k}_{tag}"] = res.data[k]
        log(f"    stress response, O_v = {ov:g}: {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


# --------------------------------------------------------------------------- analysis


def _analyse(a, m, tag):
    rows = analyse_distribution(m["heights"], a["edges"], a[f"zero_{tag}"], a[f"positive_{tag}"],
                                a[f"negative_{tag}"], a[f"cone_sites_{tag}"],
                                a[f"log10_cutoff_{tag}"], fit_window=(-20, -19))
    g = growth_rate([r.height for r in rows], [r.log10_cutoff for r in rows],
                    [r.log10_cutoff_err for r in rows])
    return rows, g


def _bin_errors(a, k: int, tag: str) -> np.ndarray:
    """σ(log10 pooled count) of each δy > 0 bin at height index ``k``, from the scatter
    over realisations (:func:`isostat.stats.pooled_count_error`)."""
    c = np.asarray(a[f"sample_positive_{tag}"][:, k, 1:-1], dtype=float)
    tot = c.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(tot > 0, pooled_count_error(c) / (tot * math.log(10.0)), np.nan)


def _layer_slope(values) -> float:
    """Slope of ``log10 <v>_h`` (mean over realisations, rows of ``values``) versus h for
    ``h >= FIT_H_MIN`` over the layers where the mean is positive."""
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(v, axis=0) if np.isnan(v).any() else v.mean(axis=0)
    h = np.arange(mean.size)
    ok = (h >= FIT_H_MIN) & np.isfinite(mean) & (mean > 0)
    if ok.sum() < 3:
        return math.nan
    return float(growth_rate(h[ok], np.log10(mean[ok])).slope)


def _stress(a, tag) -> dict:
    """Panel (c) numbers for one ensemble: per-layer means with their standard errors over
    realisations, and bootstrapped log10 slopes versus h."""
    u = np.asarray(a[f"stress_layer_displacement_{tag}"], dtype=float)
    f = np.asarray(a[f"stress_layer_force_change_{tag}"], dtype=float)
    n = len(u)
    far = np.asarray(a[f"stress_max_other_force_change_{tag}"], dtype=float)
    out = {"n": n, "u_mean": u.mean(axis=0),
           "u_se": u.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.zeros(u.shape[1]),
           "max_other": far, "trusted": np.asarray(a[f"stress_trusted_{tag}"], dtype=bool)}
    with np.errstate(invalid="ignore"):
        out["f_mean"] = np.nanmean(f, axis=0)
        cnt = np.sum(np.isfinite(f), axis=0)
        out["f_se"] = np.where(cnt > 1, np.nanstd(f, axis=0, ddof=1)
                               / np.sqrt(np.maximum(cnt, 1)), np.nan)
    for key, arr in (("u", u), ("f", f)):
        b = bootstrap(_layer_slope, arr, n_boot=N_BOOT, seed=BOOT_SEED) if n > 1 else None
        out[f"{key}_slope"] = _layer_slope(arr)
        out[f"{key}_slope_err"] = float(b.err) if b is not None else math.nan
    # Exact zeros: every other bond's |δf| at rounding level in every realisation.
    out["exact_zero_force"] = bool(np.all(far < ROUNDING_FORCE))
    return out


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.4))
    cmap = plt.get_cmap("viridis")
    n = int(m["samples"])
    for ax, tag, label in ((axes[0], "ov", f"$O_v$ = {m['ov']:g}"), (axes[1], "iso", "$O_v$ = 0")):
        rows, _ = _analyse(a, m, tag)
        for k, r in enumerate(rows):
            ok = np.isfinite(r.log10_density_positive)
            c = cmap(0.85 * k / max(1, len(rows) - 1))
            err = np.nan_to_num(_bin_errors(a, k, tag))
            ax.errorbar(r.log10_centre[ok], r.log10_density_positive[ok], yerr=err[ok],
                        fmt="-", color=c, lw=1.1, elinewidth=0.6, capsize=1.5,
                        label=f"h = {r.height}")
        ax.set_xlabel(r"$\log_{10}\delta y$ ($\delta y > 0$)")
        ax.set_title(f"({'a' if tag == 'ov' else 'b'}) {label}, H = W = {m['size']} "
                     "(error bars: ±1 s.e. over realisations)", fontsize=10)
        ax.legend(fontsize=8)
        note_samples(ax, f"n = {n} realisations", loc="lower left")
    axes[0].set_ylabel(r"$\log_{10} P_h(\delta y)$")

    cx = axes[2]
    floor = None
    for tag, c, label in (("iso", "C0", "$O_v$ = 0"), ("ov", "C3", f"$O_v$ = {m['ov']:g}")):
        s = _stress(a, tag)
        h = np.arange(s["u_mean"].size)
        cx.errorbar(h, s["u_mean"], yerr=s["u_se"], fmt="--s", color=c, ms=3, capsize=2,
                    label=rf"$\langle|\delta|\rangle_h$, {label}")
        if s["exact_zero_force"]:
            floor = (tag, c, label, float(np.max(s["max_other"])))
            continue
        ok = np.isfinite(s["f_mean"]) & (s["f_mean"] > 0)
        cx.errorbar(h[ok], s["f_mean"][ok], yerr=np.nan_to_num(s["f_se"][ok]), fmt="-o",
                    color=c, ms=3, capsize=2, label=rf"$\langle|\delta f|\rangle_h$, {label}")
    cx.set_yscale("log")
    if floor is not None:
        lo = cx.get_ylim()[0]
        tag, c, label, mx = floor
        h = np.arange(_stress(a, tag)["u_mean"].size)
        cx.plot(h[::3], np.full(h[::3].size, lo), "v", color=c, ms=5, clip_on=False,
                label=rf"$\delta f \equiv 0$ exactly, {label} (not drawn: elastic-solve "
                      f"rounding ≤ {mx:.0e})")
        cx.set_ylim(bottom=lo)
    cx.set_xlabel("h: rows above the stretched bond (its upper site is layer 0)")
    cx.set_ylabel(r"mean $|\delta|$ (units of ε), mean $|\delta f|$ (units of $k\,ε$)")
    cx.set_title(f"(c) one bottom bond stretched, {m['stress_size']}×{m['stress_size']}: means "
                 "over the cone sites of layer h\n(|δf|: bonds below those sites; error bars: "
                 "±1 s.e. over realisations)", fontsize=10)
    cx.legend(fontsize=7, loc="lower left")
    note_samples(cx, f"n = {m['stress_samples']} realisations per curve", loc="upper right")
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    a, m = load_data(workdir)
    return build_report(a, m)


def build_report(a, m):
    """The :class:`isostat.figures.claims.FigureReport` of the data ``a``, ``m`` (as saved)."""
    n = int(m["samples"])
    ns = int(m["stress_samples"])
    rows_ov, g_ov = _analyse(a, m, "ov")
    rows_iso, g_iso = _analyse(a, m, "iso")
    s_iso, s_ov = _stress(a, "iso"), _stress(a, "ov")
    ov = m["ov"]
    M = C.Measured

    c_bound = C.Claim.judged(
        "bounded", f"With overconstraints (O_v = {ov:g}) P_h(δy) has a size-independent bound, "
        "unlike O_v = 0",
        (M(f"d log10 δ_M / dh, O_v = {ov:g}", g_ov.slope, g_ov.slope_err, n, "per row", 4),
         M("d log10 δ_M / dh, O_v = 0", g_iso.slope, g_iso.slope_err, n, "per row", 4)),
        C.ordered([g_ov.slope, g_iso.slope], [g_ov.slope_err, g_iso.slope_err],
                  labels=[f"O_v = {ov:g}", "O_v = 0"]))
    c_decrease = C.Claim.judged(
        "ov_decrease", f"For O_v = {ov:g} induced displacements decrease with distance h, as "
        "in an elastic continuum",
        (M(f"d log10 δ_M / dh, O_v = {ov:g}", g_ov.slope, g_ov.slope_err, n, "per row", 4),),
        C.at_most(g_ov.slope, g_ov.slope_err, 0.0, digits=4))
    c_broader = C.Claim.judged(
        "iso_broader", "At O_v = 0 the distribution gets broader with distance (pantographs)",
        (M("d log10 δ_M / dh, O_v = 0", g_iso.slope, g_iso.slope_err, n, "per row", 4),),
        C.at_least(g_iso.slope, g_iso.slope_err, 0.0, digits=4))
    c_cone = C.Claim.judged(
        "cone_growth_vs_decay", "(c) one bond stretched: on an isostatic system the induced "
        "displacements grow with distance; on an overconstrained one they decay",
        (M("d log10 <|δ|>_h / dh, O_v = 0", s_iso["u_slope"], s_iso["u_slope_err"], ns,
           "per row", 4),
         M(f"d log10 <|δ|>_h / dh, O_v = {ov:g}", s_ov["u_slope"], s_ov["u_slope_err"], ns,
           "per row", 4)),
        C.ordered([s_ov["u_slope"], 0.0, s_iso["u_slope"]],
                  [s_ov["u_slope_err"], 0.0, s_iso["u_slope_err"]],
                  labels=[f"O_v = {ov:g}", "0 (flat)", "O_v = 0"]))
    far_iso = float(np.max(s_iso["max_other"]))
    held = int(np.sum(s_iso["max_other"] < ROUNDING_FORCE))
    c_uncorr = C.Claim.judged(
        "iso_uncorrelated", "On isostatic networks stretching a bond changes no other bond's "
        "force (stresses are uncorrelated)",
        (M("max |δf| on the other bonds, O_v = 0", far_iso, samples=ns, unit="k ε", digits=1),
         M("networks with every other |δf| < rounding bound", held, samples=ns, digits=0)),
        C.fraction_holds(held, ns, what=f"networks (|δf| < {ROUNDING_FORCE:g} k ε)"))
    c_order = C.Claim.judged(
        "ov_stress_vs_displacement", f"With overconstraints (O_v = {ov:g}) stresses change far "
        "from the stretched bond, while displacements decay very fast: the displacement "
        "decays faster with distance than the stress change",
        (M(f"d log10 <|δ|>_h / dh, O_v = {ov:g}", s_ov["u_slope"], s_ov["u_slope_err"], ns,
           "per row", 4),
         M(f"d log10 <|δf|>_h / dh, O_v = {ov:g}", s_ov["f_slope"], s_ov["f_slope_err"], ns,
           "per row", 4)),
        C.ordered([s_ov["u_slope"], s_ov["f_slope"]], [s_ov["u_slope_err"], s_ov["f_slope_err"]],
                  labels=["d log|δ|/dh", "d log|δf|/dh"]))
    trusted = int(np.sum(a["trusted_ov"])) + int(np.sum(s_ov["trusted"])) + \
        int(np.sum(s_iso["trusted"]))
    total = len(a["trusted_ov"]) + len(s_ov["trusted"]) + len(s_iso["trusted"])
    c_trust = C.Claim.judged(
        "trusted", "Every elastic solution is trusted (residual and forward error checked)",
        (M("trusted elastic solutions", trusted, samples=total, digits=0),),
        C.fraction_holds(trusted, total, what="elastic solutions"), kind="method check")
    claims = (c_bound, c_decrease, c_broader, c_cone, c_uncorr, c_order, c_trust)

    S = C.Sentence
    sentences = (
        S(f"The perturbation and observable of figure 5 on square systems of height "
          f"{m['size']}, {n} realisations per O_v; for the elastic field 'δy = 0' is taken as "
          "|δy| ≤ 1e-12 max|δy| (the weight at zero is exact only for the exact engine)."),
        C.says(c_bound,
               yes="The cutoff of P_h(δy) grows with h at O_v = 0 and not (or much less) at "
                   f"O_v = {ov:g} ({{reason}}).",
               partly="",
               inconclusive="The growth rates of the cutoff at the two densities are not "
                            "resolved apart at this size ({reason}).",
               no="The overconstrained cutoff grows at least as fast as the isostatic one "
                  "({reason}).",
               not_comparable="The cutoffs could not be measured ({reason})."),
        C.says(c_decrease,
               yes=f"At O_v = {ov:g} the cutoff decreases with h ({{reason}}).",
               partly="",
               inconclusive=f"At O_v = {ov:g} the cutoff is flat within two standard errors: "
                            "bounded, but whether it decreases is not decided at this size "
                            "({reason}).",
               no=f"At O_v = {ov:g} the cutoff still grows with h at this size ({{reason}}).",
               not_comparable="The cutoff could not be measured ({reason})."),
        C.says(c_broader,
               yes="At O_v = 0 the cutoff grows exponentially with h ({reason}).",
               partly="",
               inconclusive="At O_v = 0 the growth of the cutoff is not resolved ({reason}).",
               no="At O_v = 0 the cutoff does not grow with h ({reason}).",
               not_comparable="The cutoff could not be measured ({reason})."),
        S(f"Panel (c) stretches one bond at the bottom of {m['stress_size']} × "
          f"{m['stress_size']} networks ({ns} realisations each) and averages |δ| over the "
          "cone sites of each layer h above it, and |δf| over the bonds below those sites; "
          f"slopes are fitted to log10 of the means for h ≥ {FIT_H_MIN}, errors bootstrapped "
          "over realisations."),
        C.says(c_cone,
               yes="Inside the cone the isostatic displacements grow with h while the "
                   "overconstrained ones decay ({reason}).",
               partly="Inside the cone the growth of the isostatic and the decay of the "
                      "overconstrained displacements are not both resolved ({reason}).",
               inconclusive="Inside the cone neither the growth of the isostatic nor the "
                            "decay of the overconstrained displacements is resolved "
                            "({reason}).",
               no="Inside the cone the displacements do not grow at O_v = 0 and decay at "
                  f"O_v = {ov:g} ({{reason}}).",
               not_comparable="The cone displacements could not be compared ({reason})."),
        C.says(c_uncorr,
               yes="On every isostatic network no other bond's force changes: the elastic "
                   f"solve gives |δf| ≤ {far_iso:.0e} k ε, the rounding of an exact zero, "
                   "drawn as markers at the floor of panel (c), not as data.",
               partly="", inconclusive="",
               no="Some isostatic networks show force changes above rounding ({reason}).",
               not_comparable="No isostatic network was solved."),
        C.says(c_order,
               yes=f"At O_v = {ov:g} the displacements decay faster with h than the stress "
                   "changes ({reason}).",
               partly="",
               inconclusive=f"At O_v = {ov:g} the decay rates of displacements and stress "
                            "changes are not resolved apart ({reason}).",
               no=f"At O_v = {ov:g} the stress changes decay faster with h than the "
                  "displacements, the opposite ordering; they are nevertheless non-zero "
                  "far away, where they vanish exactly at O_v = 0 ({reason}).",
               not_comparable="The decay rates could not be measured ({reason})."),
        C.says(c_trust,
               yes="Every elastic solution passed its residual and forward-error checks.",
               partly="", inconclusive="",
               no="Some elastic solutions failed their checks ({reason}).",
               not_comparable="No elastic solution was computed."),
    )
    numbers = {"cutoff_growth_ov": g_ov.slope, "cutoff_growth_ov_err": g_ov.slope_err,
               "cutoff_growth_iso": g_iso.slope, "cutoff_growth_iso_err": g_iso.slope_err,
               "cone_displacement_slope_iso": s_iso["u_slope"],
               "cone_displacement_slope_iso_err": s_iso["u_slope_err"],
               "cone_displacement_slope_ov": s_ov["u_slope"],
               "cone_displacement_slope_ov_err": s_ov["u_slope_err"],
               "cone_force_change_slope_ov": s_ov["f_slope"],
               "cone_force_change_slope_ov_err": s_ov["f_slope_err"],
               "max_other_force_change_iso": far_iso,
               "untrusted_samples": float(total - trusted)}
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {"realisations per O_v (P_h)": n,
                           "realisations per O_v (panel c)": ns})


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    L, Ls = params["size"], params["stress_size"]
    parts = []
    for ov in (0.0, params["ov"]):
        task = DistributionTask(L, L, tuple(params["heights"]), ov=ov, hist_log10_min=-16,
                                hist_log10_max=20, sample_histograms=True)
        parts.append(ensemble(task, params["samples"],
                              observables.estimated_resources(L, L, 1, ov=ov, distribution=True)))
    for ov in (0.0, params["ov"]):
        # a sparse direct solve of the whole network: the full-network memory of observables
        parts.append(ensemble(StressDecayTask(Ls, Ls, ov=ov), params["stress_samples"],
                              nbytes=observables.estimated_resources(Ls, Ls, 1, ov=1.0).bytes))
    return total(parts)
