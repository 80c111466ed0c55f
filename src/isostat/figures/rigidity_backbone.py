"""Figure 9 — structural rigidity (paper Figs. "networks" and "backbone", model §7): the
rigidity-percolation backbone near p_c (overconstrained clusters joined by cutting bonds),
the threshold from one incremental sweep per sample (finite-size scaling, open and periodic
boundaries, measured crossings only), and the isostaticity of the
generated contact networks checked by the pebble game."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import current_options, run_ensemble
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, network_bytes, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.data import load_data, save_data
from isostat.lattice.rigidity import NetworkRigidityTask
from isostat.plot.rigidity import plot_backbone
from isostat.rigidity import percolation
from isostat.rigidity.percolation import (PC_REFERENCE, PC_REFERENCE_ERROR, BackboneData,
                                          BackboneTask, SweepTask, backbone_near_pc,
                                          canonical_spanning, finite_size_scaling,
                                          measured_crossing, sweep_ensemble)
from isostat.stats import bootstrap, mean_sem

NUMBER = 9
NAME = "rigidity_backbone"
TITLE = "Rigidity: percolation backbone near p_c, threshold, isostatic contact networks"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Figs. 2 and 5"
PRESETS = {
    "test": {"backbone_size": 16, "pc_sizes": [8, 16, 32], "pc_samples": 30,
             "backbone_samples": 3, "network_size": 12, "network_ov": 0.1, "networks": 3,
             "seed": 9},
    "quick": {"backbone_size": 48, "pc_sizes": [16, 32, 64], "pc_samples": 300,
              "backbone_samples": 10, "network_size": 60, "network_ov": 0.05, "networks": 10,
              "seed": 9},
    "paper": {"backbone_size": 64, "pc_sizes": [16, 32, 64, 128], "pc_samples": 1000,
              "backbone_samples": 20, "network_size": 200, "network_ov": 0.02, "networks": 20,
              "seed": 9},
    "large": {"backbone_size": 128, "pc_sizes": [32, 64, 128, 256], "pc_samples": 2000,
              "backbone_samples": 20, "network_size": 400, "network_ov": 0.02, "networks": 20,
              "seed": 9},
}
BOUNDARIES = ("open", "periodic")
#: Samples per checkpoint block of this figure's ensembles: their samples take milliseconds,
#: and with the engine's default (about 64 blocks a run) writing checkpoints would cost more
#: than computing.  Any block size gives the same bits; a kill loses at most one block.
CHECKPOINT_BLOCK = 32


def _checkpoint_options():
    """The command's options (``with engine(...)``) with the fixed checkpoint block size."""
    return replace(current_options(), block_size=CHECKPOINT_BLOCK)


#: Coarse grid of the spanning curves' bootstrap bands (the curves are drawn on a finer one).
BAND_POINTS = 61
BAND_BOOT = 100
#: A measured crossing counts as resolved when at least this fraction of the bootstrap
#: replicates (realisations resampled) cross too.
CROSSING_RESOLVED = 0.9


def compute(params: dict, workdir: Path, log=print) -> None:
    seed = params["seed"]
    runs = workdir / "runs"
    bb = backbone_near_pc(params["backbone_size"], seed=seed)
    log(f"    backbone at p* = {bb.p:.4f}: {int(bb.overconstrained.sum())} overconstrained, "
        f"{bb.n_cutting} cutting bonds")
    arrays: dict = {}
    meta: dict = {}
    p_grid = np.linspace(0.55, 0.80, 501)
    band_grid = np.linspace(0.60, 0.75, BAND_POINTS)
    arrays["p_grid"] = p_grid
    arrays["band_grid"] = band_grid
    for bc in BOUNDARIES:
        ens = {L: sweep_ensemble(L, params["pc_samples"], seed, boundary=bc,
                                 resume_dir=runs / f"sweep_{bc}_L{L}",
                                 options=_checkpoint_options())
               for L in params["pc_sizes"]}
        for L, e in ens.items():
            n_star = e.data["threshold"]
            m = e.n_lattice_bonds
            arrays[f"{bc}_thresholds_L{L}"] = e.thresholds
            arrays[f"{bc}_P_L{L}"] = canonical_spanning(n_star, m, p_grid)
            band = bootstrap(lambda n: canonical_spanning(n, m, band_grid), n_star,
                             n_boot=BAND_BOOT, seed=seed)
            arrays[f"{bc}_Pband_L{L}"] = np.asarray(band.value)
            arrays[f"{bc}_Pband_err_L{L}"] = np.asarray(band.err)
        fss = finite_size_scaling({L: e.thresholds for L, e in ens.items()}, boundary=bc,
                                  seed=seed)
        sizes = sorted(ens)
        crossings = [measured_crossing(ens[a], ens[b], seed=seed)
                     for a, b in zip(sizes[:-1], sizes[1:])]
        back = run_ensemble(BackboneTask(params["backbone_size"], bc), params["backbone_samples"],
                            seed, resume_dir=runs / f"backbone_{bc}")
        dens, dens_se, n_bb = mean_sem(back.data["backbone_density"])
        meta[bc] = {
            "mean": fss.mean.tolist(), "mean_error": fss.mean_error.tolist(),
            "width": fss.width.tolist(), "width_error": fss.width_error.tolist(),
            "p_c": fss.p_c, "p_c_error": fss.p_c_error, "nu": fss.nu, "nu_error": fss.nu_error,
            "inv_nu": fss.inv_nu, "amplitude": fss.amplitude, "chi2_mean": fss.chi2_mean,
            "dof": fss.dof, "trusted": fss.trusted, "p_c_systematic": fss.p_c_systematic,
            "crossings": [{"sizes": list(c.sizes), "crosses": c.crosses, "p": c.p,
                           "p_error": c.p_error, "n_sign_changes": c.n_sign_changes,
                           "bootstrap_fraction": c.bootstrap_fraction,
                           "p_range": list(c.p_range)} for c in crossings],
            "backbone_density": dens, "backbone_density_error": dens_se,
            "backbone_samples_with_backbone": int(np.sum(back.data["backbone_density"] > 0)),
            "backbone_samples": n_bb,
            "spanning_density": mean_sem(back.data["spanning_density"])[0],
            "spanning_density_error": mean_sem(back.data["spanning_density"])[1],
            "p_inf_at_reference": {str(L): float(e.canonical([PC_REFERENCE], "p_inf_bonds")[0])
                                   for L, e in ens.items()},
        }
        cross_txt = "; ".join(
            f"{c.sizes[0]}/{c.sizes[1]}: " + (f"{c.p:.4f} ± {c.p_error:.4f}" if c.crosses
                                               else "no crossing in the measured range")
            for c in crossings)
        log(f"    {bc}: FSS p_c = {fss.p_c:.4f} ± {fss.p_c_error:.4f}, nu = {fss.nu:.2f}; "
            f"crossings {cross_txt}")
    checks = {}
    for ov in (0.0, params["network_ov"]):
        res = run_ensemble(NetworkRigidityTask(params["network_size"], ov), params["networks"],
                           seed, resume_dir=runs / f"networks_ov{ov:g}")
        checks[f"{ov:g}"] = {k: np.asarray(res.data[k]).astype(int).tolist()
                             for k in NetworkRigidityTask.per_sample}
    arrays.update({"positions": bb.positions, "bonds": bb.bonds, "backbone": bb.backbone,
                   "overconstrained": bb.overconstrained, "cutting": bb.cutting,
                   "stressed_clusters": bb.stressed_clusters})
    meta.update({**params, "backbone_p": bb.p, "backbone_spans": bool(bb.spans),
                 "backbone_sample": bb.sample, "n_cutting": bb.n_cutting,
                 "reference": PC_REFERENCE, "reference_error": PC_REFERENCE_ERROR,
                 "checks": checks})
    save_data(workdir, arrays, meta)


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    plt = pyplot()
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(18, 5.6),
                                     gridspec_kw={"width_ratios": [1.2, 1, 1]})
    data = BackboneData(m["backbone_size"], m["backbone_p"], m["backbone_sample"], m["seed"],
                        a["positions"], a["bonds"], m["backbone_spans"], a["backbone"],
                        a["overconstrained"], a["cutting"], a["stressed_clusters"],
                        m["n_cutting"])
    plot_backbone(data, ax=ax)
    ax.set_title(f"(a) backbone at p* = {m['backbone_p']:.4f}, L = {m['backbone_size']}: "
                 "overconstrained clusters (thick), cutting bonds (red)", fontsize=9)
    ax.set_xlabel("x (bond lengths)")
    ax.set_ylabel("y (bond lengths)")
    note_samples(ax, "one sample (at its own threshold)")
    p = a["p_grid"]
    pb = a["band_grid"]
    styles = {"open": "-", "periodic": "--"}
    for bc in BOUNDARIES:
        for i, L in enumerate(m["pc_sizes"]):
            bx.plot(p, a[f"{bc}_P_L{L}"], styles[bc], color=f"C{i}", lw=1.0,
                    label=f"L = {L}, {bc}")
            v, e = a[f"{bc}_Pband_L{L}"], a[f"{bc}_Pband_err_L{L}"]
            bx.fill_between(pb, v - e, v + e, color=f"C{i}", alpha=0.25, lw=0)
        for c in m[bc]["crossings"]:
            if c["crosses"]:   # only crossings the measured curves actually have
                y = np.interp(c["p"], p, a[f"{bc}_P_L{c['sizes'][0]}"])
                bx.errorbar([c["p"]], [y], xerr=[c["p_error"]], fmt="o", color="k", ms=3,
                            capsize=2)
    bx.axvline(m["reference"], color="k", ls=":", label=f"Jacobs & Thorpe: {m['reference']}")
    bx.set_xlim(0.6, 0.75)
    bx.set_xlabel("bond occupation p")
    bx.set_ylabel("P(spanning / wrapping rigid cluster)")
    bx.set_title("(b) spanning probability (canonical; bands ±1 bootstrap s.e.);\n"
                 "dots: measured crossings of consecutive sizes", fontsize=9)
    bx.legend(fontsize=7, ncol=2, loc="upper left")
    note_samples(bx, f"n = {m['pc_samples']} samples per size and boundary")
    for bc, mk, col in (("open", "o", "C0"), ("periodic", "s", "C3")):
        f = m[bc]
        L = np.array(m["pc_sizes"], dtype=float)
        x = L ** -f["inv_nu"]
        cx.errorbar(x, f["mean"], yerr=f["mean_error"], fmt=mk, color=col, capsize=2,
                    label=f"{bc}: mean p*(L)")
        xx = np.linspace(0, x.max() * 1.05, 50)
        cx.plot(xx, f["p_c"] + f["amplitude"] * xx, ":", color=col,
                label=f"{bc} fit: p_c = {f['p_c']:.4f} ± {f['p_c_error']:.4f}, "
                      f"ν = {f['nu']:.2f}")
    cx.axhline(m["reference"], color="k", lw=0.8)
    cx.set_xlabel("L^(-1/ν)  (ν fitted per boundary from the threshold widths)")
    cx.set_ylabel("mean sample threshold p*(L)")
    cx.set_title("(c) finite-size scaling of the thresholds", fontsize=9)
    cx.legend(fontsize=7)
    note_samples(cx, f"n = {m['pc_samples']} samples per point", loc="upper right")
    return save_figure(fig, workdir)


def _pc_claim(C, m, bc):
    f = m[bc]
    ref, ref_err = m["reference"], m["reference_error"]
    n = m["pc_samples"]
    sizes = m["pc_sizes"]
    measured = (C.Measured(f"{bc}: p_c from finite-size scaling (L = {sizes[0]}…{sizes[-1]})",
                           f["p_c"], f["p_c_error"], n, digits=4),
                C.Measured(f"{bc}: ν", f["nu"], f["nu_error"], n, digits=2))
    paper = (f"Rigidity percolation threshold of the bond-diluted triangular lattice: "
             f"p_c = {ref} ± {ref_err} (Jacobs & Thorpe 1995; {bc} boundaries)")
    z = abs(f["p_c"] - ref) / math.hypot(f["p_c_error"], ref_err)
    if not f["trusted"]:
        j = C.not_comparable(
            f"{len(sizes)} sizes leave the fit {f['dof']} degree(s) of freedom, which cannot "
            f"test corrections to scaling (statistically p_c = {f['p_c']:.4f} ± "
            f"{f['p_c_error']:.4f}, {z:.1f}σ from the reference)",
            rule="finite-size scaling is judged only with >= 4 sizes and chi²/dof < 3 "
                 "(then |p_c - reference| against σ with the drop-smallest shift as systematic)")
    else:
        syst = f["p_c_systematic"] if math.isfinite(f["p_c_systematic"]) else 0.0
        j = C.within(f["p_c"], f["p_c_error"], ref, target_error=ref_err, systematic=syst,
                     digits=4)
    return C.Claim.judged(f"p_c_{bc}", paper, measured, j, kind="literature check")


def _crossing_claim(C, m, bc):
    ref, ref_err = m["reference"], m["reference_error"]
    crossings = m[bc]["crossings"]
    last = crossings[-1]
    n = m["pc_samples"]
    measured = tuple(
        C.Measured(f"{bc} {c['sizes'][0]}/{c['sizes'][1]} crossing", c["p"], c["p_error"], n,
                   digits=4) for c in crossings if c["crosses"])
    a, b = last["sizes"]
    paper = (f"The spanning probabilities of consecutive sizes cross at p_c ({bc} "
             f"boundaries; the largest pair, L = {a}/{b})")
    if not last["crosses"]:
        lo, hi = last["p_range"]
        j = C.not_comparable(f"the measured L = {a} and {b} curves do not cross between "
                             f"p = {lo:.4f} and {hi:.4f} (where both have samples); no crossing "
                             "is extrapolated",
                             rule="a crossing is reported only where the measured curves cross")
    elif not last["bootstrap_fraction"] >= CROSSING_RESOLVED:
        j = C.not_comparable(
            f"the measured L = {a}/{b} curves cross at p = {last['p']:.4f}, but only "
            f"{100 * last['bootstrap_fraction']:.0f}% of the bootstrap replicates cross: the "
            "crossing is not resolved with these samples",
            rule=f"a crossing is judged only where the measured curves cross, in >= "
                 f"{100 * CROSSING_RESOLVED:.0f}% of bootstrap replicates")
    else:
        j = C.within(last["p"], last["p_error"], ref, target_error=ref_err, digits=4)
        j = C.Judgement(j.verdict, j.rule + "; only where the measured curves cross",
                        j.reason + f" ({100 * last['bootstrap_fraction']:.0f}% of bootstrap "
                        f"replicates cross; {last['n_sign_changes']} sign change(s))")
    return C.Claim.judged(f"crossing_{bc}", paper, measured, j, kind="literature check")


def report(workdir: Path):
    a, m = load_data(workdir)
    iso, over = m["checks"]["0"], m["checks"][f"{m['network_ov']:g}"]
    nnet = len(iso["isostatic"])
    n_iso = int(sum(1 for r, f in zip(iso["n_redundant"], iso["floppy_modes"])
                    if r == 0 and f == 0))
    n_third = int(sum(1 for o, r, reach in zip(over["n_overconstrained"], over["n_redundant"],
                                               over["regions_reach_boundary"])
                      if o == r and reach))
    n_over = int(a["overconstrained"].sum())
    L = m["network_size"]
    isostatic = C.Claim.judged(
        "isostatic", "Generated O_v = 0 contact networks are isostatic (no redundant bond, no "
                     "floppy mode with respect to the rigid boundary)",
        (C.Measured(f"max redundant bonds ({L}×{L})", max(iso["n_redundant"]), math.nan, nnet,
                    digits=0),
         C.Measured("max floppy modes", max(iso["floppy_modes"]), math.nan, nnet, digits=0)),
        C.fraction_holds(n_iso, nnet, what="networks (pebble game)"), kind="method check")
    third = C.Claim.judged(
        "third_bond", "Each third bond creates an overconstrained subgraph that extends all the "
                      "way down to the rigid boundary",
        (C.Measured(f"overconstrained sites (O_v = {m['network_ov']:g}, total)",
                    sum(over["n_overconstrained"]), math.nan, nnet, digits=0),
         C.Measured("redundant bonds (total)", sum(over["n_redundant"]), math.nan, nnet,
                    digits=0)),
        C.fraction_holds(n_third, nnet, what="networks with one redundant bond per "
                                             "overconstrained site, every region reaching the "
                                             "boundary"))
    backbone = C.Claim.judged(
        "backbone", "Near p_c the backbone is overconstrained clusters isostatically joined by "
                    "cutting bonds",
        (C.Measured(f"overconstrained bonds (L = {m['backbone_size']}, p* = "
                    f"{m['backbone_p']:.4f})", n_over, math.nan, 1, digits=0),
         C.Measured("cutting bonds", m["n_cutting"], math.nan, 1, digits=0)),
        C.fraction_holds(int(n_over > 0 and m["n_cutting"] > 0), 1,
                         what="backbone samples with both"))
    nb = sum(m[bc]["backbone_samples"] for bc in BOUNDARIES)
    nb_with = sum(m[bc]["backbone_samples_with_backbone"] for bc in BOUNDARIES)
    stressed = C.Claim.judged(
        "stressed_backbone", "The spanning rigid cluster at p_c carries a stressed "
                             "(overconstrained) backbone",
        tuple(C.Measured(f"{bc}: backbone bonds per lattice bond (L = {m['backbone_size']})",
                         m[bc]["backbone_density"], m[bc]["backbone_density_error"],
                         m[bc]["backbone_samples"]) for bc in BOUNDARIES),
        C.fraction_holds(nb_with, nb, what="samples at their threshold"))
    pcs = [_pc_claim(C, m, bc) for bc in BOUNDARIES]
    crs = [_crossing_claim(C, m, bc) for bc in BOUNDARIES]
    claims = (isostatic, third, backbone, stressed, *pcs, *crs)
    S = C.Sentence
    sentences = [
        C.says(isostatic, yes="The (2,3) pebble game finds every generated O_v = 0 contact "
                              "network exactly isostatic with respect to the rigid boundary.",
               partly="", inconclusive="",
               no="Not every generated O_v = 0 network is isostatic ({reason}).",
               not_comparable=""),
        C.says(third, yes="Each overconstrained site adds exactly one redundant bond whose "
                          "Laman circuit reaches the boundary, as the paper states.",
               partly="", inconclusive="",
               no="Not every overconstrained site adds a redundant bond reaching the "
                  "boundary ({reason}).", not_comparable=""),
        C.says(backbone, yes="For contrast, the bond-diluted triangular lattice at its "
                             "rigidity threshold has a backbone of overconstrained clusters "
                             "joined by cutting bonds (panel a).",
               partly="", inconclusive="",
               no="The sample's backbone lacks overconstrained clusters or cutting "
                  "bonds ({reason}).", not_comparable=""),
        C.says(stressed, yes="At their thresholds all sampled spanning clusters carry a "
                             "stressed backbone.",
               partly="", inconclusive="",
               no="Not every sampled spanning cluster carries a stressed backbone "
                  "({reason}).",
               not_comparable=""),
        S(f"In that sample {m['n_cutting']} of the {len(a['bonds'])} present bonds "
          f"({100 * m['n_cutting'] / max(len(a['bonds']), 1):.0f}%) are cutting bonds, the "
          "only isostatic (critical) ones; the paper notes that at p_c their number grows "
          "only as L^(1/ν), which one size does not test. A stiff granular packing is instead "
          "isostatic everywhere ('extended isostaticity'). Each sample's threshold comes from one incremental sweep (bonds "
          "inserted in random order, rigid clusters kept up to date); spanning probabilities "
          "at fixed p are the exact binomial convolution (Newman & Ziff)."),
    ]
    for c, bc in zip(pcs, BOUNDARIES):
        f = m[bc]
        sentences.append(C.says(
            c, yes=f"Finite-size scaling of the {bc}-boundary thresholds gives "
                   f"p_c = {f['p_c']:.4f} ± {f['p_c_error']:.4f}, the published value.",
            partly=f"Finite-size scaling of the {bc}-boundary thresholds gives "
                   f"p_c = {f['p_c']:.4f} ± {f['p_c_error']:.4f}: off the published value "
                   "beyond its statistical error, within the drop-smallest-size systematic "
                   "({reason}).",
            inconclusive=f"Finite-size scaling of the {bc}-boundary thresholds gives "
                         f"p_c = {f['p_c']:.4f} ± {f['p_c_error']:.4f}, two to three errors "
                         "from the published value ({reason}).",
            no=f"Finite-size scaling of the {bc}-boundary thresholds gives "
               f"p_c = {f['p_c']:.4f} ± {f['p_c_error']:.4f}, off the published value "
               "({reason}).",
            not_comparable=f"The {bc}-boundary finite-size-scaling fit cannot be judged: "
                           "{reason}."))
    for c, bc in zip(crs, BOUNDARIES):
        sentences.append(C.says(
            c, yes=f"The largest {bc}-boundary pair's measured curves cross at the published "
                   "threshold ({reason}).",
            partly="",
            inconclusive=f"The largest {bc}-boundary pair's measured curves cross two to three "
                         "errors from the published threshold ({reason}).",
            no=f"The largest {bc}-boundary pair's measured curves cross away from the "
               "published threshold ({reason}): a finite-size shift of the crossing.",
            not_comparable=f"No {bc}-boundary crossing is reported: {{reason}}."))
    sentences.append(S("Open boundaries (a rigid cluster touching bottom and top) and periodic "
                       "ones (a wrapping rigid cluster) approach p_c from different sides."))
    numbers = {**{f"{bc}_{k}": m[bc][k] for bc in BOUNDARIES
                  for k in ("p_c", "p_c_error", "nu", "nu_error", "backbone_density",
                            "backbone_density_error")},
               "backbone_p": m["backbone_p"],
               "n_cutting": float(m["n_cutting"]), "n_overconstrained_backbone": float(n_over)}
    for bc in BOUNDARIES:
        for c in m[bc]["crossings"]:
            if c["crosses"]:
                numbers[f"{bc}_crossing_{c['sizes'][0]}_{c['sizes'][1]}"] = c["p"]
                numbers[f"{bc}_crossing_{c['sizes'][0]}_{c['sizes'][1]}_err"] = c["p_error"]
    numbers = {k: float(v) for k, v in numbers.items() if v is not None and math.isfinite(v)}
    samples = {"samples per size and boundary (thresholds)": m["pc_samples"],
               "backbone samples per boundary": m["backbone_samples"],
               "contact networks per O_v": m["networks"]}
    return C.FigureReport(NUMBER, TITLE, claims, tuple(sentences), numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    Lb = params["backbone_size"]
    parts = [ensemble(SweepTask(Lb, "open"), 1, percolation.estimated_resources(Lb, 1))]
    for bc in BOUNDARIES:
        parts += [ensemble(SweepTask(L, bc), params["pc_samples"],
                           percolation.estimated_resources(L, 1)) for L in params["pc_sizes"]]
        parts.append(ensemble(BackboneTask(Lb, bc), params["backbone_samples"],
                              percolation.estimated_resources(Lb, 1)))
    Ln = params["network_size"]
    parts += [ensemble(NetworkRigidityTask(Ln, ov), params["networks"],
                       nbytes=network_bytes(Ln, Ln)) for ov in (0.0, params["network_ov"])]
    return total(parts)
