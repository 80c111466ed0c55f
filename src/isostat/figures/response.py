"""Figure 7 — response function, ``<δy^(b)> ~ 1/H`` and the stress distribution (paper §4.1).

Panels: (a) the virtual-work identity ``f_b = Σ_i W_i δy_i^(b)`` (paper eq. "sum") on every
bond of one network with random weights; (b) ``<δy^(b)>`` versus ``H`` (eq. "deltav") with
the paper's ``1/H``; (c) the second moment ``<δy²>_h`` growing exponentially with the height
``h`` above the stretched bond; (d) the single-site overload that would make the stretched
bond tensile (the instability the identity implies); (e) ``P(f / <f>)`` of bond forces at a
few depths (semi-log) with exponential tail fits; (f) the shape of the tail versus depth.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 7
NAME = "response"
TITLE = "Displacements are stress response functions: <δy> ~ 1/H, <δy²> ~ exp(H), P(f)"
#: Relative rounding of ``Σ_cone δy`` against ``f_b`` above which a height's cone mean is
#: not trusted (the sum cancels numbers that grow as 10^(0.02 h); beyond H ~ 800 the
#: float64 sum of the displacements no longer resolves f_b).
TRUST_ROUNDING = 1e-6
#: Tail fits start at q = f / <f> = 1.
Q_MIN = 1.0
#: Contiguous blocks of the pooled (sample-ordered) forces used for jackknife errors.
JACKKNIFE_BLOCKS = 10

PRESETS = {
    "test": {"identity_size": 8, "identity_weight_disorder": 0.5, "heights": [8, 12, 16],
             "samples": 8, "growth_h_min": 2, "force_size": 20, "depths": [2, 8, 17],
             "force_samples": 6, "q_max": 8.0, "bins": 32, "seed": 7},
    "quick": {"identity_size": 32, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400], "samples": 300, "growth_h_min": 20,
              "force_size": 400, "depths": [10, 50, 100, 397], "force_samples": 20,
              "q_max": 15.0, "bins": 60, "seed": 7},
    "paper": {"identity_size": 64, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400, 700], "samples": 2000, "growth_h_min": 50,
              "force_size": 1000, "depths": [10, 30, 100, 300, 997], "force_samples": 100,
              "q_max": 20.0, "bins": 80, "seed": 7},
    "large": {"identity_size": 100, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400, 700, 1000], "samples": 4000,
              "growth_h_min": 100, "force_size": 2000, "depths": [10, 30, 100, 300, 1000, 1997],
              "force_samples": 100, "q_max": 25.0, "bins": 100, "seed": 7},
}


# --------------------------------------------------------------------------- compute


def _sign_statistics(H: int, samples: int, seed: int, apex_row: int) -> dict:
    """Signs of the cone response per sample, on the same realisations as
    :func:`isostat.response.mean_response_scaling` (same seeds, same bond choice)."""
    from isostat.isostatic import displacements
    from isostat.network import SUPPORTS, generate_network
    from isostat.perturbation import BondStretch

    W = H
    i0 = W // 2
    out = {k: np.zeros(samples) for k in ("force", "sum", "abs", "npos", "nneg", "nzero",
                                          "maxneg", "maxpos", "top_npos", "top_nneg")}
    cone = None
    for k in range(samples):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
        net = generate_network(W, H, seed=rng)
        kinds = np.flatnonzero(SUPPORTS[net.config[apex_row, i0]])
        kind = int(kinds[rng.integers(len(kinds))])
        field = displacements(net, BondStretch(i0, apex_row, kind, 1.0))
        if cone is None:
            cone = net.lattice.cone_mask(i0, apex_row)
        dy = field.dy[cone]
        top = field.dy[H - 1][cone[H - 1]]
        out["force"][k] = net.forces[apex_row, i0, kind]
        out["sum"][k] = dy.sum()
        out["abs"][k] = np.abs(dy).sum()
        out["npos"][k] = (dy > 0).sum()
        out["nneg"][k] = (dy < 0).sum()
        out["nzero"][k] = (dy == 0).sum()
        out["maxneg"][k] = max(0.0, -float(dy.min()))
        out["maxpos"][k] = max(0.0, float(dy.max()))
        out["top_npos"][k] = (top > 0).sum()
        out["top_nneg"][k] = (top < 0).sum()
    return out


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    from isostat.lattice import N_BOUNDARY_ROWS
    from isostat.network import generate_network
    from isostat.reproduce import save_data
    from isostat.response import force_distribution, mean_response_scaling, response_identity

    t0 = time.perf_counter()
    L = params["identity_size"]
    net = generate_network(L, L, seed=params["seed"],
                           weight_disorder=params["identity_weight_disorder"])
    ri = response_identity(net)
    ri_unit = response_identity(generate_network(L, L, seed=params["seed"]))
    log(f"    identity on {L} x {L}: {ri.n_bonds} bonds, max rel. deviation "
        f"{ri.max_rel_deviation:.2g}")
    arrays = {"id_force": ri.force, "id_vw": ri.virtual_work, "id_scale": ri.scale,
              "id_unit_force": ri_unit.force, "id_unit_vw": ri_unit.virtual_work}

    sc = mean_response_scaling(params["heights"], params["samples"], params["seed"],
                               growth_h_min=params["growth_h_min"])
    log(f"    <δy> vs H: exponent {sc.fit.exponent:.3f} ± {sc.fit.exponent_se:.3f}")
    arrays.update({"heights": sc.heights, "sc_mean": sc.mean, "sc_mean_se": sc.mean_se,
                   "sc_mean_force": sc.mean_force, "sc_mean_cone": sc.mean_cone_sites,
                   "sc_top_mean": sc.top_layer_mean, "sc_top_se": sc.top_layer_se})
    for H, lm, m2, typ in zip(sc.heights, sc.layer_mean, sc.layer_second_moment,
                              sc.layer_log10_typical):
        arrays[f"layer_mean_H{H}"] = lm
        arrays[f"layer_m2_H{H}"] = m2
        arrays[f"layer_typ_H{H}"] = typ
        sg = _sign_statistics(int(H), params["samples"], params["seed"], N_BOUNDARY_ROWS)
        for key, v in sg.items():
            arrays[f"sg_{key}_H{H}"] = v
    log(f"    sign statistics done ({time.perf_counter() - t0:.1f} s so far)")

    fd = force_distribution(params["force_size"], params["force_size"], params["depths"],
                            params["force_samples"], params["seed"], q_min=Q_MIN,
                            bins=params["bins"], q_max=params["q_max"])
    arrays.update({"fd_depths": fd.depths, "fd_edges": fd.edges, "fd_density": fd.density,
                   "fd_overflow": fd.overflow, "fd_zero": fd.zero_fraction,
                   "fd_mean_force": fd.mean_force})
    for j, q in enumerate(fd.q):
        arrays[f"fd_q{j}"] = q
    meta = {**params, "apex_row": sc.apex_row, "scaling": sc.summary(),
            "identity": {"n_bonds": ri.n_bonds, "max_abs_deviation": ri.max_abs_deviation,
                         "max_rel_deviation": ri.max_rel_deviation,
                         "exact_matches": ri.exact_matches,
                         "unit_n_bonds": ri_unit.n_bonds,
                         "unit_max_abs_deviation": ri_unit.max_abs_deviation,
                         "unit_exact_matches": ri_unit.exact_matches},
            "seconds": time.perf_counter() - t0}
    save_data(workdir, arrays, meta)


# --------------------------------------------------------------------------- analysis


def _tail_fits(a, m) -> list[dict]:
    """Tail fits at each depth with jackknife errors over contiguous (sample-ordered) blocks."""
    from isostat.response import fit_tail

    out = []
    for j, d in enumerate(a["fd_depths"]):
        q = a[f"fd_q{j}"]
        t = fit_tail(q, Q_MIN)
        blocks = np.array_split(np.arange(len(q)), JACKKNIFE_BLOCKS)
        betas, scales = [], []
        for blk in blocks:
            try:
                tb = fit_tail(np.delete(q, blk), Q_MIN)
            except ValueError:
                continue
            betas.append(tb.stretch_beta)
            scales.append(tb.exp_scale)
        n = len(betas)
        betas, scales = np.array(betas), np.array(scales)

        def jk(v):
            v = v[np.isfinite(v)]
            return float(math.sqrt((len(v) - 1) / len(v) * np.sum((v - v.mean()) ** 2))) \
                if len(v) > 2 else math.nan
        out.append({"depth": int(d), "fit": t, "beta_se": jk(betas) if n else math.nan,
                    "scale_se": jk(scales) if n else math.nan, "var": float(np.var(q)),
                    "max": float(np.max(q)), "n": len(q)})
    return out


def _scaling(a, m):
    """Per-height cone means, the trusted heights and the power-law fit over them."""
    from isostat.response import fit_power_law

    H = np.asarray(a["heights"], dtype=float)
    rounding = np.array([np.max(np.abs(a[f"sg_sum_H{h}"] - a[f"sg_force_H{h}"]))
                         / max(float(np.mean(a[f"sg_force_H{h}"])), 1e-300)
                         for h in a["heights"]])
    trusted = rounding < TRUST_ROUNDING
    fit = None
    if trusted.sum() >= 2:
        fit = fit_power_law(H[trusted], a["sc_mean"][trusted], a["sc_mean_se"][trusted])
    return H, rounding, trusted, fit


def _instability(a, h):
    """Critical single-site overload ``w_c = f_b / max(-δy_i)`` per sample (units of w)."""
    from isostat.instability import bond_critical_overload

    return bond_critical_overload(a[f"sg_force_H{h}"], a[f"sg_maxneg_H{h}"])


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    plt = pyplot()
    fig, axs = plt.subplots(2, 3, figsize=(16, 9.5))
    (ax, bx, cx), (dx, ex, fx) = axs

    # (a) the identity
    f, vw = a["id_force"], a["id_vw"]
    idm = m["identity"]
    ax.plot([0, f.max() * 1.05], [0, f.max() * 1.05], "-", color="0.6", lw=1, label="y = x")
    ax.scatter(vw, f, s=8, color="C0", alpha=0.7,
               label=f"{idm['n_bonds']} bonds, random weights "
                     f"(±{m['identity_weight_disorder']:g})")
    ax.set_xlabel(r"$\sum_i W_i\,\delta y_i^{(b)}$ per unit stretch of $b$  (units of w)")
    ax.set_ylabel(r"bond force $f_b$ from the top-down solve (units of w)")
    ax.set_title(f"(a) identity f_b = Σ W δy on {m['identity_size']}×{m['identity_size']}: "
                 f"max |dev| = {idm['max_abs_deviation']:.1e}\n(relative "
                 f"{idm['max_rel_deviation']:.1e}; unit weights: {idm['unit_exact_matches']}/"
                 f"{idm['unit_n_bonds']} bit-identical)", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)

    # (b) <δy> vs H
    H, rounding, trusted, fit = _scaling(a, m)
    mean, se = a["sc_mean"], a["sc_mean_se"]
    pos = mean > 0
    bx.errorbar(H[pos & trusted], mean[pos & trusted], yerr=se[pos & trusted], fmt="o",
                color="C0", capsize=3, label=r"$\langle\delta y^{(b)}\rangle$ over the cone")
    if (pos & ~trusted).any():
        bx.errorbar(H[pos & ~trusted], mean[pos & ~trusted], yerr=se[pos & ~trusted], fmt="o",
                    mfc="none", color="0.5", capsize=3,
                    label="float64 sum cannot resolve f_b (not fitted)")
    bx.plot(H, a["sc_mean_force"] / a["sc_mean_cone"], "+", color="C3", ms=14, mew=1.5,
            zorder=5, label=r"$\langle f_b\rangle / N_{\rm cone}$ (identity, unit weights)")
    hh = np.geomspace(H.min(), H.max(), 50)
    if fit is not None:
        bx.plot(hh, fit.prefactor * hh ** fit.exponent, "-", color="C0",
                label=f"fit: exponent {fit.exponent:.3f} ± {fit.exponent_se:.3f}")
    ref = mean[trusted & pos][-1] * H[trusted & pos][-1] if (trusted & pos).any() else 1.0
    bx.plot(hh, ref / hh, "k:", label=r"paper: $\propto H^{-1}$")
    bx.set_xscale("log")
    bx.set_yscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    bx.set_xticks(H)
    bx.xaxis.set_major_formatter(ScalarFormatter())
    bx.xaxis.set_minor_formatter(NullFormatter())
    bx.set_xlabel("system height H (rows; W = H)")
    bx.set_ylabel(r"$\langle\delta y^{(b)}\rangle$  (units of the stretch ε)")
    bx.set_title(f"(b) mean response to a unit stretch of a bottom bond\n"
                 f"({m['samples']} samples per H)", fontsize=9)
    bx.legend(fontsize=8, loc="lower left")

    # (c) second moment per layer
    sc = m["scaling"]
    viridis = plt.get_cmap("viridis")

    def cmap(x):
        return viridis(0.85 * x)    # the palest yellow is unreadable on white
    for k, h in enumerate(a["heights"]):
        c = cmap(k / max(1, len(H) - 1))
        m2 = a[f"layer_m2_H{h}"]
        typ = a[f"layer_typ_H{h}"]
        ok = m2 > 0
        cx.semilogy(np.arange(len(m2))[ok], m2[ok], "-", color=c, lw=1.2, label=f"H = {h}")
        cx.semilogy(np.arange(len(typ)), 10.0 ** typ, "--", color=c, lw=0.9)
    cx.plot([], [], "k-", label=r"$\langle\delta y^2\rangle_h$")
    cx.plot([], [], "k--", label=r"typical $10^{\langle\log_{10}\overline{\delta y^2}\rangle}$")
    cx.set_xlabel("h (rows above the stretched bond)")
    cx.set_ylabel(r"second moment of $\delta y$ in layer h  (units of ε²)")
    cx.set_title(f"(c) second moment per layer: log10 slope "
                 f"{sc['second_moment_growth_log10_per_layer']:.4f} ± "
                 f"{sc['second_moment_growth_se']:.4f} per row\n(typical "
                 f"{sc['typical_second_moment_growth_log10_per_layer']:.4f} ± "
                 f"{sc['typical_second_moment_growth_se']:.4f}; H = {int(H[-1])}, "
                 f"h ≥ {m['growth_h_min']})", fontsize=9)
    cx.legend(fontsize=7, ncol=2, loc="upper left")

    # (d) instability: critical single-site overload
    med, q1, q3, frac = [], [], [], []
    for h in a["heights"]:
        wc, has = _instability(a, h)
        fin = wc[np.isfinite(wc)]
        pos_wc = fin[fin > 0]
        if pos_wc.size:
            med.append(np.median(pos_wc))
            q1.append(np.quantile(pos_wc, 0.25))
            q3.append(np.quantile(pos_wc, 0.75))
        else:
            for lst in (med, q1, q3):
                lst.append(np.nan)
        frac.append(float(np.mean(wc < 1.0)))
    med, q1, q3 = map(np.array, (med, q1, q3))
    dx.fill_between(H, q1, q3, color="C3", alpha=0.25, label="quartiles over samples")
    dx.semilogy(H, med, "o-", color="C3",
                label=r"median $w_c = f_b / \max_i(-\delta y_i^{(b)})$")
    dx.axhline(1.0, color="k", lw=0.8, ls=":", label="one grain weight")
    for hx, mx, fr in zip(H, med, frac):
        if np.isfinite(mx):
            dx.annotate(f"{100 * fr:.0f}%", (hx, mx), xytext=(4, 6), textcoords="offset points",
                        fontsize=7, color="C3")
    dx.set_xlabel("system height H (rows)")
    dx.set_ylabel(r"overload at one site making $b$ tensile, $w_c$  (units of w)")
    dx.set_title("(d) instability: smallest single-site overload that makes the stretched\n"
                 "bond tensile (labels: share of samples with w_c < w; linear response)",
                 fontsize=9)
    dx.legend(fontsize=8, loc="lower left")

    # (e) P(f / <f>)
    tails = _tail_fits(a, m)
    edges = a["fd_edges"]
    centres = 0.5 * (edges[1:] + edges[:-1])
    for j, t in enumerate(tails):
        c = cmap(j / max(1, len(tails) - 1))
        p = a["fd_density"][j]
        nz = p > 0
        ex.semilogy(centres[nz], p[nz], "o-", ms=3, lw=1.0, color=c,
                    label=f"depth {t['depth']} (⟨f⟩ = {a['fd_mean_force'][j]:.3g} w)")
        tf = t["fit"]
        qq = np.linspace(tf.q_min, edges[-1], 40)
        ex.semilogy(qq, tf.tail_fraction / tf.exp_scale * np.exp(-(qq - tf.q_min) / tf.exp_scale),
                    "--", color=c, lw=0.9)
    ex.plot([], [], "k--", label=r"exponential tail fit, $q \geq 1$")
    ex.set_ylim(bottom=max(0.3 / (len(a["fd_q0"]) * (edges[1] - edges[0])), 1e-7))
    ex.set_xlabel(r"normalised bond force $q = f / \langle f\rangle_{\rm depth}$")
    ex.set_ylabel(r"$P(q)$  (per unit q)")
    ex.set_title(f"(e) bond-force distribution, {m['force_size']}×{m['force_size']}, "
                 f"{m['force_samples']} samples", fontsize=9)
    ex.legend(fontsize=7)

    # (f) tail shape vs depth
    d = np.array([t["depth"] for t in tails], dtype=float)
    beta = np.array([t["fit"].stretch_beta for t in tails])
    bse = np.array([t["beta_se"] for t in tails])
    fx.errorbar(d, beta, yerr=np.nan_to_num(bse), fmt="o-", color="C0", capsize=3,
                label=r"stretched-exp. exponent $\beta$: $S(q) \propto e^{-(q/s)^\beta}$, $q\geq1$")
    fx.axhline(1.0, color="C3", ls=":", label="β = 1: exponential (paper's intro)")
    fx.axhline(2.0, color="C2", ls=":", label="β = 2: Gaussian")
    fx.set_xscale("log")
    fx.set_xlabel("depth below the top (rows)")
    fx.set_ylabel(r"tail exponent $\beta$")
    fx2 = fx.twinx()
    fx2.plot(d, [t["var"] for t in tails], "s--", color="C1", label="variance of q")
    fx2.set_ylabel("variance of q = f/<f>", color="C1")
    fx2.grid(False)
    fx.set_title("(f) shape (β, jackknife errors) and width of P(q) versus depth",
                 fontsize=9)
    fx.set_xticks(d)
    fx.xaxis.set_major_formatter(ScalarFormatter())
    fx.xaxis.set_minor_formatter(NullFormatter())
    l1, l2 = fx.get_legend_handles_labels(), fx2.get_legend_handles_labels()
    fx.legend(l1[0] + l2[0], l1[1] + l2[1], fontsize=7, loc="upper center")
    fx.set_ylim(0, max(2.6, float(np.nanmax(beta + np.nan_to_num(bse))) + 0.3))

    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    idm = m["identity"]
    sc = m["scaling"]
    H, rounding, trusted, fit = _scaling(a, m)
    Htop = int(a["heights"][-1])
    tails = _tail_fits(a, m)
    deep = tails[-1]

    # (1) identity
    id_ok = idm["max_rel_deviation"] < 1e-12 and idm["unit_exact_matches"] == idm["unit_n_bonds"]
    row_id = ClaimRow(
        "f_b = Σ_i W_i δy_i^(b) exactly in an isostatic network (eq. 'sum'): the displacement "
        "field of a unit stretch of b is the response function of f_b to a load on i",
        f"{m['identity_size']}×{m['identity_size']}, random weights: max |f_b − Σ W δy| = "
        f"{idm['max_abs_deviation']:.1e} w over {idm['n_bonds']} bonds (relative to Σ|W δy|: "
        f"{idm['max_rel_deviation']:.1e}); unit weights: {idm['unit_exact_matches']}/"
        f"{idm['unit_n_bonds']} bonds bit-for-bit equal",
        "yes: exact to float64 rounding" if id_ok else "no: deviation beyond rounding")

    # (2) <δy> ~ 1/H
    if fit is None:
        row_mean = ClaimRow("<δy^(b)>_H ~ H^-1 (eq. 'deltav')",
                            "fewer than two heights resolved by float64", "n/a")
        exp_ok = None
    else:
        exp_ok = abs(fit.exponent + 1.0) <= 3 * fit.exponent_se + 0.02
        sharp = fit.exponent_se < 0.1
        used = [int(h) for h in H[trusted]]
        row_mean = ClaimRow(
            "<δy^(b)>_H ~ H^-1 (eq. 'deltav': <f_b> grows linearly with depth and "
            "Σ_i W_i <δy_i> = <f_b>)",
            f"exponent {fmt_pm(fit.exponent, fit.exponent_se, 3)} (χ²/dof {fit.chi2_dof:.2g}) "
            f"over H = {used[0]}…{used[-1]} ({m['samples']} samples each); <f_b> = "
            f"{a['sc_mean_force'][0]:.3g} … {a['sc_mean_force'][-1]:.3g} w, N_cone ≈ H²/2",
            ("yes" if sharp else "partly: consistent, but the error bar is wide")
            if exp_ok else "no: exponent differs from -1 by more than 3 s.e.")

    # (3) second moment
    g, gse = sc["second_moment_growth_log10_per_layer"], sc["second_moment_growth_se"]
    gt, gtse = (sc["typical_second_moment_growth_log10_per_layer"],
                sc["typical_second_moment_growth_se"])
    grow_ok = math.isfinite(gt) and gt > 5 * gtse
    row_m2 = ClaimRow(
        "The second moment of P_H(δy) diverges as exp(H)",
        f"log10 <δy²>_h grows by {fmt_pm(g, gse, 4)} per row (typical "
        f"<log10 δy²>: {fmt_pm(gt, gtse, 4)}) at H = {Htop}, h ≥ {m['growth_h_min']}, i.e. "
        f"|δy| by ≈ {gt / 2:.4f} decades per row",
        "yes" if grow_ok else "no: growth not resolved")

    # (4) symmetry
    npos = float(a[f"sg_npos_H{Htop}"].sum())
    nneg = float(a[f"sg_nneg_H{Htop}"].sum())
    nzero = float(a[f"sg_nzero_H{Htop}"].sum())
    moving = npos + nneg
    pos_frac = npos / moving if moving else math.nan
    # Sites of one sample are correlated: ratio-estimator error with samples as units.
    mov_k = a[f"sg_npos_H{Htop}"] + a[f"sg_nneg_H{Htop}"]
    n_k = len(mov_k)
    pos_frac_se = (math.sqrt(np.sum((a[f"sg_npos_H{Htop}"] - pos_frac * mov_k) ** 2)
                             / (n_k * (n_k - 1))) / float(np.mean(mov_k))
                   if moving and n_k > 1 else math.nan)
    tpos = float(a[f"sg_top_npos_H{Htop}"].sum())
    tneg = float(a[f"sg_top_nneg_H{Htop}"].sum())
    top_frac = tpos / (tpos + tneg) if tpos + tneg else math.nan
    absum = a[f"sg_abs_H{Htop}"]
    # Samples whose perturbation reaches the top layer (about half the fronts die out and
    # then move only a few sites, where nothing cancels).
    live = (absum > 0) & (a[f"sg_top_npos_H{Htop}"] + a[f"sg_top_nneg_H{Htop}"] > 0)
    cancel = (np.abs(a[f"sg_force_H{Htop}"][live]) / absum[live]) if live.any() else np.zeros(0)
    cancel_med = float(np.median(cancel)) if cancel.size else math.nan
    sym_ok = math.isfinite(pos_frac) and abs(pos_frac - 0.5) < 0.05
    row_sym = ClaimRow(
        "First moment → 0 while the second diverges, so P_H(δy) is approximately symmetric "
        "(large positive and negative δy equally likely)",
        f"H = {Htop}: share of moving cone sites with δy > 0: {fmt_pm(pos_frac, pos_frac_se, 4)} "
        f"(top layer {top_frac:.3f}); {100 * nzero / max(moving + nzero, 1):.0f}% of cone sites "
        f"do not move; median f_b / Σ_cone|δy| = {cancel_med:.1e} over the {int(live.sum())} "
        "samples whose top layer moves (the mean is a tiny remainder of cancelling terms)",
        "yes" if sym_ok else "no: sign imbalance beyond 5%")

    # (5) instability
    wc, has = _instability(a, Htop)
    fin = wc[np.isfinite(wc)]
    wc_med = float(np.median(fin)) if fin.size else math.nan
    frac_neg = float(has.mean())
    frac_small = float(np.mean(wc < 1.0))
    wc0, _ = _instability(a, int(a["heights"][0]))
    fin0 = wc0[np.isfinite(wc0)]
    wc0_med = float(np.median(fin0)) if fin0.size else math.nan
    inst_ok = frac_neg > 0.5 and math.isfinite(wc_med) and wc_med < wc0_med
    row_inst = ClaimRow(
        "A positive overload at a random site often produces a (very large) negative stress "
        "on a bond: isostatic packings are unstable",
        f"H = {Htop}: {100 * frac_neg:.0f}% of stretched bonds have sites with δy < 0; the "
        f"smallest single-site overload making b tensile, w_c = f_b / max(−δy), has median "
        f"{wc_med:.2g} w (H = {int(a['heights'][0])}: {wc0_med:.2g} w); w_c < one grain weight "
        f"in {100 * frac_small:.0f}% of samples (linear response)",
        "yes" if inst_ok else "partly: see numbers")

    # (6) P(f) tail
    beta, bse = deep["fit"].stretch_beta, deep["beta_se"]
    first = tails[0]
    beta0 = first["fit"].stretch_beta
    broadening = deep["var"] > first["var"]
    if not (math.isfinite(beta) and math.isfinite(bse)) or bse > 0.3:
        tail_verdict = "n/a: tail shape not resolved at this size (see the paper preset)"
    elif abs(beta - 1.0) <= 0.5:
        tail_verdict = (f"partly: near-exponential (β = {beta:.2f}) at depth {deep['depth']}, "
                        f"{'Gaussian-like' if beta0 > 1.7 else 'steeper'} (β = {beta0:.2f}) "
                        f"near the top"
                        + (", and P(f/<f>) keeps broadening with depth" if broadening else ""))
    else:
        tail_verdict = f"no: β = {beta:.2f}, closer to Gaussian (2) than exponential (1)"
    row_tail = ClaimRow(
        "(introduction) observed force distributions P(f) decay exponentially for large f",
        f"{m['force_size']}×{m['force_size']}, {m['force_samples']} samples, q = f/<f> ≥ 1: "
        f"stretched exponent β = {fmt_pm(beta, bse, 2)} at depth {deep['depth']} "
        f"(exp. decay length q0 = {fmt_pm(deep['fit'].exp_scale, deep['scale_se'], 2)}; "
        f"likelihood prefers {deep['fit'].preferred}); β = "
        f"{fmt_pm(first['fit'].stretch_beta, first['beta_se'], 2)} at depth {first['depth']}; "
        f"var(q) grows {first['var']:.2f} → {deep['var']:.2f}",
        tail_verdict)

    rows = [row_id, row_mean, row_m2, row_sym, row_inst, row_tail]
    untrusted = [int(h) for h in H[~trusted]]
    falls = math.isfinite(wc_med) and math.isfinite(wc0_med) and wc_med < wc0_med
    parts = [
        "Stretching a bond b by ε and solving the isostatic network bottom-up gives a "
        "displacement field whose weighted sum Σ W_i δy_i equals the bond's compressive force "
        "from the independent top-down stress solve, "
        + ("to the last bit with unit weights (all quantities are dyadic rationals) and to "
           "rounding with random weights" if id_ok else
           f"but only to {idm['max_rel_deviation']:.1e} (beyond rounding)")
        + ": δy_i^(b) is the response of f_b to an overload on site i. Averaged over disorder, "
        "the cone mean <δy^(b)> is therefore <f_b>/N_cone; <f_b> grows about linearly with H "
        "(the column above the bond) and N_cone as H², which is the paper's 1/H"
        + (f"; measured exponent {fit.exponent:.3f} ± {fit.exponent_se:.3f}"
           + ("" if exp_ok else ", not consistent with -1 at this size")
           if fit is not None else "") + "."]
    if grow_ok:
        parts.append(
            f"Meanwhile the second moment grows exponentially (typical log10 <δy²> by "
            f"{gt:.4f} per row, i.e. |δy| by ≈ {gt / 2:.4f} decades per row, close to the "
            "growth of the cutoff δ_M(h) in figure 5 and of the pantograph amplification in "
            "figure 8), so the mean is a tiny remainder of huge positive and negative "
            f"responses (share of δy > 0 among moving sites: {pos_frac:.3f}"
            + (", i.e. nearly symmetric)." if sym_ok else ", not symmetric at this size)."))
    else:
        parts.append("At this size the exponential growth of the second moment is not "
                     "resolved (too few rows; see the larger presets).")
    parts.append(
        f"A single-site overload of w_c = f_b / max(−δy) makes the stretched bond tensile; "
        f"its median is {wc_med:.2g} w at H = {Htop}"
        + (" and falls roughly exponentially with H (panel d): the isostatic network "
           "cannot bear a generic load change without rearranging, which is the paper's "
           "instability argument."
           if falls else " (no decrease with H resolved at this size)."))
    if untrusted:
        parts.append(f"At H = {', '.join(map(str, untrusted))} the float64 sum Σ_cone δy no "
                     "longer resolves f_b (terms of order 10^(0.02 H) cancel), so those cone "
                     "means are shown but not fitted.")
    parts.append(
        "The bond-force distribution, normalised by the mean force at each depth, "
        + (f"is not stationary: its variance grows from {first['var']:.2f} at depth "
           f"{first['depth']} to {deep['var']:.2f} at depth {deep['depth']}, "
           if broadening else "does not broaden with depth at this size, ")
        + f"and the stretched exponent of its tail goes from β = {beta0:.2f} to "
        f"{beta:.2f} (1: exponential, 2: Gaussian). The exponential tails the introduction "
        "cites from experiments and the scalar q-model are thus "
        + ("approached only deep in the pile in this vectorial isostatic model"
           if abs(beta - 1.0) <= 0.5 else "not seen at these depths")
        + f". About {100 * float(np.mean(a['fd_zero'])):.1f}% of bonds carry exactly zero "
        "force (L/R sites with F_x = 0): a finite weight at f = 0, the arch-like small-force "
        "part the scalar q-model underestimates.")
    para = " ".join(parts)
    numbers = {
        "identity_max_abs_deviation": idm["max_abs_deviation"],
        "identity_max_rel_deviation": idm["max_rel_deviation"],
        "identity_unit_exact_fraction": idm["unit_exact_matches"] / max(idm["unit_n_bonds"], 1),
        "mean_exponent": fit.exponent if fit is not None else math.nan,
        "mean_exponent_err": fit.exponent_se if fit is not None else math.nan,
        "mean_exponent_chi2_dof": fit.chi2_dof if fit is not None else math.nan,
        "second_moment_growth_log10_per_row": g, "second_moment_growth_err": gse,
        "typical_second_moment_growth_log10_per_row": gt,
        "typical_second_moment_growth_err": gtse,
        "positive_fraction_top": pos_frac, "positive_fraction_top_err": pos_frac_se,
        "median_cancellation_top": cancel_med,
        "median_critical_overload_top": wc_med, "fraction_overload_below_weight_top": frac_small,
        "fraction_with_negative_response_top": frac_neg,
        "tail_beta_deepest": beta, "tail_beta_deepest_err": bse,
        "tail_beta_shallowest": first["fit"].stretch_beta,
        "tail_exp_scale_deepest": deep["fit"].exp_scale,
        "force_variance_deepest": deep["var"], "force_variance_shallowest": first["var"],
        "zero_force_fraction": float(np.mean(a["fd_zero"])),
    }
    for h, mu, r in zip(a["heights"], a["sc_mean"], rounding):
        numbers[f"mean_dy_H{int(h)}"] = float(mu)
        numbers[f"cone_sum_rounding_H{int(h)}"] = float(r)
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
