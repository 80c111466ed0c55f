"""Figure 14 — three dimensions: the isostatic pile on the body-centred lattice (issue 28,
model §9; beyond the paper, which argues in ``d`` dimensions but computes in 2D).

Compute (every quantity by the library, :mod:`isostat.lattice3d`, beside the same quantity of
the 2D lattice, :mod:`isostat.lattice`, with the same definitions):

(a) ``<log10 D_z>(H)`` of separate ``W = H`` piles at ``O_v = 0`` (exact engine) against 2D's
    ``<log10 D_y>(H)``, the per-layer profile ``log10 <Σ_layer δz²>`` of the largest ensemble
    (its growth rate with a bootstrap error, :func:`isostat.lattice3d.growth_rate`) and single
    piles at the largest size;
(b) ``P_h(δz)`` in the cone of influence at ``h`` near the top of the largest ensemble with its
    power-law fit (:func:`isostat.lattice.analyse_distribution`), and the fit-window systematic
    (θ over shifted and narrowed windows);
(c) ``P(f / <f>)`` of the support forces at three depths and the zero-force share;
(d) ``<log10 D_z>(H)`` at ``O_v > 0`` (the 3D elastic solve,
    :class:`isostat.lattice3d.ElasticSusceptibilityTask3D`): saturation;
(e) the critical overload of the top-centre grain against ``H``
    (:func:`isostat.lattice3d.critical_overload`) beside 2D's
    (:func:`isostat.lattice.instability.critical_overload`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat import lattice, lattice3d, stats
from isostat.ensemble import run_ensemble
from isostat.figures import claims
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.claims import Claim, Measured, Sentence, says
from isostat.figures.data import load_data, save_data

NUMBER = 14
NAME = "three_dimensions"
TITLE = "Three dimensions: isostatic piles on the body-centred lattice (beyond the paper)"
PAPER_FIGURE = "beyond the paper"
PRESETS = {
    "test": {"sizes": [6, 8, 10], "samples": 6, "profile_size": 10, "profile_samples": 6,
             "big_size": 12, "big_samples": 1, "force_size": 8, "force_samples": 2,
             "ovs": [0.2], "ov_sizes": [4, 6, 8], "ov_samples": 3,
             "critical_sizes": [6, 8, 10], "critical_samples": 6, "seed": 14},
    "quick": {"sizes": [10, 20, 30, 40], "samples": 20, "profile_size": 40,
              "profile_samples": 20, "big_size": 60, "big_samples": 2, "force_size": 30,
              "force_samples": 4, "ovs": [0.1, 0.3], "ov_sizes": [8, 12, 16], "ov_samples": 4,
              "critical_sizes": [10, 20, 30, 40], "critical_samples": 20, "seed": 14},
    "paper": {"sizes": [25, 50, 100, 150, 200], "samples": 20, "profile_size": 200,
              "profile_samples": 100, "big_size": 1000, "big_samples": 3, "force_size": 100,
              "force_samples": 10, "ovs": [0.1, 0.3], "ov_sizes": [8, 12, 16, 24, 32, 40],
              "ov_samples": 6, "critical_sizes": [20, 40, 80, 120, 160, 200],
              "critical_samples": 20, "seed": 14},
    "large": {"sizes": [25, 50, 100, 200, 400], "samples": 40, "profile_size": 400,
              "profile_samples": 100, "big_size": 1000, "big_samples": 10, "force_size": 200,
              "force_samples": 10, "ovs": [0.05, 0.1, 0.3], "ov_sizes": [8, 12, 16, 24, 32, 40, 48],
              "ov_samples": 10, "critical_sizes": [20, 40, 80, 160, 320],
              "critical_samples": 40, "seed": 14},
}
#: Samples of the 2D counterparts per size (cheap: the 2D engines stream rows).
SAMPLES_2D = 100


def _fit_top(L: int) -> int:
    """First layer of the profile's growth fit (the 3D CLI's choice: a quarter of H)."""
    return max(2, L // 4)


def compute(params: dict, workdir: Path, log=print) -> None:
    seed = params["seed"]
    a: dict = {}
    for L in params["sizes"]:
        log(f"    D_z(H): 3D and 2D piles W = H = {L}")
        r = run_ensemble(lattice3d.SusceptibilityTask3D(L, L), params["samples"], seed)
        a[f"log10_Dz_L{L}"] = np.asarray(r.data["log10_Dz"], float)
        r2 = run_ensemble(lattice.SusceptibilityTask(L, L), SAMPLES_2D, seed)
        a[f"log10_Dy_L{L}"] = np.asarray(r2.data["log10_Dy"], float)
    L, n = params["profile_size"], params["profile_samples"]
    log(f"    profile and P_h: W = H = {L}, {n} samples")
    r = run_ensemble(lattice3d.SusceptibilityTask3D(L, L), n, seed + 1)
    a["profile"] = np.asarray(r.data["layer_log10_Dz"], float).reshape(n, L)
    a["profile_log10_Dz"] = np.asarray(r.data["log10_Dz"], float)
    a["zero_force_share"] = np.asarray(r.data["zero_force_share"], float)
    h = L - 10 if L > 20 else L - 3
    task = lattice3d.DistributionTask3D(L, L, (h,))
    rd = run_ensemble(task, n, seed + 1)
    for k in ("zero", "positive", "negative", "cone_sites", "log10_cutoff"):
        a[f"dist_{k}"] = np.asarray(rd.data[k])
    a["dist_edges"] = task.edges()
    Lb = params["big_size"]
    log(f"    single piles W = H = {Lb}")
    a["big_log10_Dz"] = np.array([lattice3d.stream_realisation(Lb, Lb, seed=seed + 100 + s)
                                  .log10_Dz for s in range(params["big_samples"])])
    Lf = params["force_size"]
    piles = [lattice3d.generate_pile(Lf, Lf, seed=seed + 200 + s)
             for s in range(params["force_samples"])]
    depths = (max(1, Lf // 10), Lf // 2, Lf - 3)
    for d in depths:
        fd = lattice3d.force_distribution(piles, (d,), bins=60, q_max=6.0)
        a[f"force_density_d{d}"] = fd.density
        a["force_edges"] = fd.edges
        a[f"force_zero_d{d}"] = np.array([fd.zero_share])
    del piles
    for ov in params["ovs"]:
        for Lo in params["ov_sizes"]:
            log(f"    O_v = {ov:g}: elastic W = H = {Lo}")
            r = run_ensemble(lattice3d.ElasticSusceptibilityTask3D(Lo, Lo, ov=ov),
                             params["ov_samples"], seed + 2)
            a[f"ov_log10_Dz_ov{ov:g}_L{Lo}"] = np.asarray(r.data["log10_Dz"], float)
            a[f"ov_trusted_ov{ov:g}_L{Lo}"] = np.asarray(r.data["trusted"], bool)
    for Lc in params["critical_sizes"]:
        log(f"    critical overload W = H = {Lc}")
        r = run_ensemble(lattice3d.CriticalOverloadTask3D(Lc, Lc), params["critical_samples"],
                         seed + 3)
        a[f"crit3_L{Lc}"] = np.asarray(r.data["log10_critical"], float)
        a[f"crit2_L{Lc}"] = np.array([lattice.instability.critical_overload(
            Lc, Lc, seed=seed + 3 + s).log10 for s in range(SAMPLES_2D)])
    save_data(workdir, a, {**params, "theta_h": h, "force_depths": list(depths),
                           "samples_2d": SAMPLES_2D})


def _mean_err(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    m, e, _ = stats.mean_sem(v)
    return float(m), float(e)


def _rate(xs, vals):
    ms = [_mean_err(v) for v in vals]
    x = np.array(xs, float)
    y = np.array([m for m, _ in ms])
    e = np.array([s for _, s in ms])
    ok = np.isfinite(y) & np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        return math.nan, math.nan, y, e
    g = stats.growth_rate(x[ok], y[ok], e[ok])
    return float(g.slope), float(g.slope_err), y, e


def _study(a, m) -> dict:
    s: dict = {}
    sizes = m["sizes"]
    s["rate3"], s["rate3_err"], s["dz3"], s["dz3_err"] = _rate(
        sizes, [a[f"log10_Dz_L{L}"] for L in sizes])
    s["rate2"], s["rate2_err"], s["dy2"], s["dy2_err"] = _rate(
        sizes, [a[f"log10_Dy_L{L}"] for L in sizes])
    L = m["profile_size"]
    prof = a["profile"]
    first = _fit_top(L)
    if L - 1 - first >= 2 and prof.shape[0] >= 2:
        g = lattice3d.growth_rate(prof, first, seed=m["seed"], n_boot=200)
        s["profile_rate"], s["profile_rate_err"] = float(g.slope), float(g.slope_err)
    else:
        s["profile_rate"] = s["profile_rate_err"] = math.nan
    ci = stats.bootstrap_log10_mean(a["profile_log10_Dz"], seed=m["seed"])
    s["profile_log10_mean"] = float(stats.summarize_log_values(a["profile_log10_Dz"]).log10_mean)
    s["profile_ci"] = (float(ci[0]), float(ci[1]))
    h = m["theta_h"]
    edges = a["dist_edges"]
    args = (a["dist_zero"], a["dist_positive"], a["dist_negative"], a["dist_cone_sites"],
            a["dist_log10_cutoff"])
    row = lattice.analyse_distribution([h], edges, *args)[0]
    s["theta"], s["theta_err"], s["zero_weight"] = row.theta, row.theta_err, row.zero_weight
    s["fit_window"] = row.fit_window
    s["theta_reason"] = row.theta_reason
    s["log10_cutoff"] = row.log10_cutoff
    thetas = []
    hi = row.log10_cutoff
    for width in (3, 4, 5, 6):
        for shift in (0.5, 1.0, 2.0):
            try:
                t = lattice.analyse_distribution([h], edges, *args,
                                                 fit_window=(hi - shift - width, hi - shift))[0]
            except ValueError:
                continue
            if math.isfinite(t.theta):
                thetas.append(t.theta)
    s["theta_windows"] = len(thetas)
    s["theta_syst"] = float((max(thetas) - min(thetas)) / 2) if len(thetas) >= 2 else math.nan
    s["zero_force_share"] = float(np.mean(a["zero_force_share"]))
    s["big"] = [float(v) for v in a["big_log10_Dz"]]
    # O_v > 0: log10 <D_z> per size (bootstrap error: a pile whose perturbed site carries
    # almost no load has log10 D_z far below the rest, which <log10 D_z> would follow), and
    # its slope over the three largest sizes (saturation: ~ 0)
    s["ov"] = {}
    for ov in m["ovs"]:
        sz = m["ov_sizes"]
        y, e = [], []
        for Lo in sz:
            v = a[f"ov_log10_Dz_ov{ov:g}_L{Lo}"]
            y.append(float(stats.summarize_log_values(v).log10_mean))
            lo, hi = stats.bootstrap_log10_mean(v, seed=m["seed"])
            e.append(float(hi - lo) / (2 * 1.96) if len(v) >= 2 else math.nan)
        y, e = np.array(y), np.array(e)
        ok = np.isfinite(y[-3:]) & np.isfinite(e[-3:]) & (e[-3:] > 0)
        if ok.sum() >= 2:
            g = stats.growth_rate(np.array(sz[-3:], float)[ok], y[-3:][ok], e[-3:][ok])
            r, re = float(g.slope), float(g.slope_err)
        else:
            r = re = math.nan
        untrusted = int(sum(np.sum(~a[f"ov_trusted_ov{ov:g}_L{Lo}"]) for Lo in sz))
        s["ov"][ov] = {"late_rate": r, "late_rate_err": re, "untrusted": untrusted,
                       "mean": y, "err": e}
    cs = m["critical_sizes"]
    s["crit3_rate"], s["crit3_rate_err"], s["crit3"], s["crit3_err"] = _rate(
        cs, [a[f"crit3_L{Lc}"] for Lc in cs])
    s["crit2_rate"], s["crit2_rate_err"], s["crit2"], s["crit2_err"] = _rate(
        cs, [a[f"crit2_L{Lc}"] for Lc in cs])
    return s


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    s = _study(a, m)
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(14.0, 8.0))
    ax = axes[0, 0]
    sz = np.array(m["sizes"], float)
    ax.errorbar(sz, s["dz3"], yerr=s["dz3_err"], fmt="o", capsize=2,
                label=f"3D ⟨log10 D_z⟩: {claims.fmt_pm(s['rate3'], s['rate3_err'], 4)}/layer")
    ax.errorbar(sz, s["dy2"], yerr=s["dy2_err"], fmt="s", capsize=2,
                label=f"2D ⟨log10 D_y⟩: {claims.fmt_pm(s['rate2'], s['rate2_err'], 4)}/row")
    L = m["profile_size"]
    prof = lattice3d.susceptibility_profile(a["profile"])
    ax.plot(np.arange(L), prof, "-", lw=0.8, color="C2",
            label=f"3D layer profile (W = H = {L}): "
                  f"{claims.fmt_pm(s['profile_rate'], s['profile_rate_err'], 4)}/layer")
    ax.plot([m["big_size"]] * len(s["big"]), s["big"], "kx",
            label=f"single piles W = H = {m['big_size']}")
    ax.set_xlabel("H (layers / rows; W = H)")
    ax.set_ylabel("log10 D")
    ax.set_title("(a) D_z(H) at O_v = 0 vs 2D D_y(H)")
    ax.legend(fontsize=6)
    ax = axes[0, 1]
    e = a["dist_edges"]
    pos = np.asarray(a["dist_positive"], float).reshape(-1)
    if pos.size == e.size + 1:          # under- and overflow bins
        pos = pos[1:-1]
    cone = float(np.sum(a["dist_cone_sites"]))
    width = 10.0 ** e[1:] - 10.0 ** e[:-1]
    dens = pos / (cone * width)
    c = 10.0 ** (0.5 * (e[1:] + e[:-1]))
    ok = dens > 0
    ax.loglog(c[ok], dens[ok], "o", ms=3, label=f"h = {m['theta_h']}, δz > 0")
    lo, hi = s["fit_window"]
    if math.isfinite(s["theta"]) and math.isfinite(lo):
        sel = ok & (np.log10(c) >= lo) & (np.log10(c) <= hi)
        if sel.any():
            x0, y0 = c[sel][0], dens[sel][0]
            xx = np.array([10.0 ** lo, 10.0 ** hi])
            ax.loglog(xx, y0 * (xx / x0) ** -s["theta"], "k-",
                      label=f"θ = {claims.fmt_pm(s['theta'], s['theta_err'], 3)} "
                            f"(window syst. ±{s['theta_syst']:.2f})")
    if ok.any() and np.log10(c[ok].max() / c[ok].min()) < 2.0:
        # a narrow range of δz (the quick preset's one decade) makes matplotlib label its
        # minor ticks, which then overlap: label 1 and 3 of each decade instead
        from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter
        ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 3.0)))
        ax.xaxis.set_major_formatter(LogFormatterSciNotation(labelOnlyBase=False))
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("δz")
    ax.set_ylabel("P_h(δz)")
    ax.set_title(f"(b) P_h(δz), zero weight {s['zero_weight']:.3f}")
    ax.legend(fontsize=6)
    ax = axes[0, 2]
    fe = a["force_edges"]
    fc = 0.5 * (fe[1:] + fe[:-1])
    for k, d in enumerate(m["force_depths"]):
        ax.semilogy(fc, np.where(a[f"force_density_d{d}"] > 0, a[f"force_density_d{d}"],
                                 np.nan), ".-", ms=3, lw=0.6, color=f"C{k}",
                    label=f"depth {d}: zero share {float(a[f'force_zero_d{d}'][0]):.3f}")
    ax.set_xlabel("f / ⟨f⟩")
    ax.set_ylabel("P(f / ⟨f⟩)")
    ax.set_title(f"(c) P(f), W = H = {m['force_size']}")
    ax.legend(fontsize=6)
    ax = axes[1, 0]
    for j, ov in enumerate(m["ovs"]):
        o = s["ov"][ov]
        ax.errorbar(m["ov_sizes"], o["mean"], yerr=o["err"], fmt="o-", capsize=2,
                    color=f"C{j}", label=f"O_v = {ov:g}")
    ax.set_xlabel("H (W = H)")
    ax.set_ylabel("log10 ⟨D_z⟩ (bootstrap errors)")
    ax.set_title("(d) D_z(H) at O_v > 0 (elastic solve)")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    cs = np.array(m["critical_sizes"], float)
    ax.errorbar(cs, s["crit3"], yerr=s["crit3_err"], fmt="o", capsize=2,
                label=f"3D: {claims.fmt_pm(s['crit3_rate'], s['crit3_rate_err'], 4)}/layer")
    ax.errorbar(cs, s["crit2"], yerr=s["crit2_err"], fmt="s", capsize=2,
                label=f"2D: {claims.fmt_pm(s['crit2_rate'], s['crit2_rate_err'], 4)}/row")
    ax.set_xlabel("H (W = H)")
    ax.set_ylabel("⟨log10 ΔW_c / w⟩")
    ax.set_title("(e) critical overload of the top-centre grain")
    ax.legend(fontsize=7)
    axes[1, 2].axis("off")
    note_samples(axes[0, 0], f"n = {m['samples']} (3D), {m['samples_2d']} (2D) per size")
    fig.tight_layout()
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    s = _study(a, m)
    n = m["samples"]
    n2 = m["samples_2d"]
    m3 = Measured("3D growth of <log10 D_z> per layer (separate piles)", s["rate3"],
                  s["rate3_err"], n, "decades/layer", 4)
    mp = Measured(f"3D growth of log10 <Σ_layer δz²> per layer (W = H = {m['profile_size']})",
                  s["profile_rate"], s["profile_rate_err"], m["profile_samples"],
                  "decades/layer", 4)
    m2 = Measured("2D growth of <log10 D_y> per row (separate networks)", s["rate2"],
                  s["rate2_err"], n2, "decades/row", 4)
    c_lin = Claim.judged(
        "linear_growth", "log D_z grows linearly with H at O_v = 0: separate "
        "piles and the layer profile of one ensemble give the same rate", [m3, mp],
        claims.within(s["rate3"], s["rate3_err"], s["profile_rate"],
                      target_error=s["profile_rate_err"], digits=4)
        if all(math.isfinite(v) for v in (s["rate3"], s["profile_rate"]))
        else claims.not_comparable("a growth rate is not defined at these sizes"),
        kind="our check")
    c_fast = Claim.judged(
        "faster_than_2d", "D_z grows faster per layer in 3D than D_y per row "
        "in 2D", [m2, m3],
        claims.ordered([s["rate2"], s["rate3"]], [s["rate2_err"], s["rate3_err"]],
                       labels=["2D per row", "3D per layer"]), kind="our check")
    ov_claims = []
    for ov in m["ovs"]:
        o = s["ov"][ov]
        meas = [Measured(f"O_v = {ov:g}: slope of log10 <D_z> over H = "
                         f"{', '.join(map(str, m['ov_sizes'][-3:]))}", o["late_rate"],
                         o["late_rate_err"], m["ov_samples"], "decades/layer", 3)]
        j = (claims.at_most(o["late_rate"], o["late_rate_err"], s["rate3"] / 2)
             if math.isfinite(o["late_rate"]) and math.isfinite(s["rate3"])
             else claims.not_comparable("slope not defined"))
        ov_claims.append(Claim.judged(
            f"saturation_ov{ov:g}", f"With O_v = {ov:g} D_z saturates, as in 2D (model §9): "
            "its growth at the largest sizes is below half the isostatic rate", meas, j,
            kind="our check"))
    mc3 = Measured("3D slope of <log10 ΔW_c/w> against H", s["crit3_rate"], s["crit3_rate_err"],
                   m["critical_samples"], "decades/layer", 4)
    mc2 = Measured("2D slope of <log10 ΔW_c/w> against H", s["crit2_rate"], s["crit2_rate_err"],
                   n2, "decades/row", 4)
    c_crit = Claim.judged(
        "critical_decays", "The critical overload of the top grain falls exponentially with H, "
        "as the paper's §4.1 argues in 2D: slope < 0", [mc3, mc2],
        claims.at_most(s["crit3_rate"], s["crit3_rate_err"], 0.0, digits=4), kind="our check")
    table = (c_lin, c_fast, *ov_claims, c_crit)
    sentences = [
        Sentence(f"Piles W = H = {', '.join(map(str, m['sizes']))} ({n} realisations each; 2D "
                 f"networks {n2} each); the profile and P_h from W = H = {m['profile_size']} "
                 f"({m['profile_samples']} realisations): log10 <D_z> = "
                 f"{s['profile_log10_mean']:.3g} (95 % {s['profile_ci'][0]:.3g} .. "
                 f"{s['profile_ci'][1]:.3g}); single piles W = H = {m['big_size']}: log10 D_z "
                 f"= {', '.join(f'{v:.3g}' for v in s['big'])}."),
        says(c_lin, yes="log D_z grows linearly with H ({reason}).",
             partly="The two growth rates agree only marginally ({reason}).",
             inconclusive="Whether the two growth rates agree is not resolved ({reason}).",
             no="The separate piles and the layer profile give different rates ({reason}).",
             not_comparable="Linearity cannot be judged ({reason})."),
        says(c_fast, yes="The 3D pile amplifies faster per layer than the 2D lattice per row "
                         "({reason}).",
             partly="3D grows faster than 2D only marginally ({reason}).",
             inconclusive="Whether 3D grows faster than 2D is not resolved ({reason}).",
             no="3D does not grow faster than 2D ({reason}).",
             not_comparable="The rates cannot be compared ({reason})."),
        Sentence(f"P_h(δz) at h = {m['theta_h']}: zero weight {s['zero_weight']:.3f}, "
                 f"{_theta_text(s)}; zero-force share of support bonds "
                 f"{s['zero_force_share']:.3f}."),
    ]
    for ov, c in zip(m["ovs"], ov_claims):
        w = f"With O_v = {ov:g}"
        sentences.append(says(c, yes=f"{w}, D_z saturates ({{reason}}).",
                              partly=f"{w}, saturation is not clear at these sizes ({{reason}}).",
                              inconclusive=f"{w}, saturation is not resolved at these sizes "
                                           "({reason}).",
                              no=f"{w}, D_z still grows at the isostatic pace ({{reason}}).",
                              not_comparable=f"{w}, saturation cannot be judged ({{reason}})."))
    sentences.append(says(c_crit, yes="The critical overload falls exponentially with H, as "
                                      "in 2D ({reason}).",
                          partly="The fall of the critical overload is marginal ({reason}).",
                          inconclusive="The fall of the critical overload is not resolved "
                                       "({reason}).",
                          no="The critical overload does not fall with H ({reason}).",
                          not_comparable="The critical overload cannot be judged ({reason})."))
    numbers = {"Dz_rate_3d": s["rate3"], "Dz_rate_3d_err": s["rate3_err"],
               "Dz_profile_rate_3d": s["profile_rate"],
               "Dz_profile_rate_3d_err": s["profile_rate_err"],
               "Dy_rate_2d": s["rate2"], "Dy_rate_2d_err": s["rate2_err"],
               "theta_3d": s["theta"], "theta_3d_err": s["theta_err"],
               "theta_3d_window_syst": s["theta_syst"], "zero_weight": s["zero_weight"],
               "zero_force_share": s["zero_force_share"],
               "critical_rate_3d": s["crit3_rate"], "critical_rate_3d_err": s["crit3_rate_err"],
               "critical_rate_2d": s["crit2_rate"], "critical_rate_2d_err": s["crit2_rate_err"]}
    for ov in m["ovs"]:
        numbers[f"late_rate_ov{ov:g}"] = s["ov"][ov]["late_rate"]
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    samples = {"3D piles per size": n, "2D networks per size": n2,
               "profile ensemble": m["profile_samples"], "single large piles": m["big_samples"],
               "O_v > 0 piles per size": m["ov_samples"],
               "critical-overload piles per size": m["critical_samples"]}
    return claims.FigureReport(NUMBER, TITLE, table, sentences, numbers, samples)


def _theta_text(s: dict) -> str:
    """θ_3D with its window and window systematic, or why it was not fitted (no template
    text left with NaNs in the report)."""
    if not math.isfinite(s["theta"]):
        return f"θ_3D not fitted ({s['theta_reason'] or 'no power-law window'})"
    lo, hi = s["fit_window"]
    syst = (f"half spread over {s['theta_windows']} shifted and narrowed windows "
            f"{s['theta_syst']:.2f}" if math.isfinite(s["theta_syst"]) else
            f"window systematic not estimated: {s['theta_windows']} of the shifted and "
            "narrowed windows could be fitted, 2 needed")
    return (f"θ_3D = {claims.fmt_pm(s['theta'], s['theta_err'], 3)} (fit window {lo:.2f} .. "
            f"{hi:.2f} in log10 δz; {syst})")


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute`, before work."""
    out = []
    for L in params["sizes"]:
        out.append(ensemble(lattice3d.SusceptibilityTask3D(L, L), params["samples"],
                            lattice3d.estimated_resources(L, L, 1)))
    L = params["profile_size"]
    out.append(ensemble(lattice3d.SusceptibilityTask3D(L, L), 2 * params["profile_samples"],
                        lattice3d.estimated_resources(L, L, 1)))
    out.append(lattice3d.estimated_resources(params["big_size"], params["big_size"],
                                             params["big_samples"]))
    for ov in params["ovs"]:
        for Lo in params["ov_sizes"]:
            out.append(lattice3d.estimated_elastic_resources(Lo, Lo, params["ov_samples"],
                                                             ov=ov))
    for Lc in params["critical_sizes"]:
        out.append(lattice3d.estimated_instability_resources(Lc, Lc,
                                                             params["critical_samples"]))
    return total(out)
