"""Figure 10 — stiff grains make isostatic networks (paper §2.1, Figs. "packs" and
"degenerate", model §8).

Frictionless polydisperse disks under gravity on a flat floor, periodic sides
(:mod:`isostat.packing.gravity`), are stiffened quasi-statically from ``k = 1e2`` to
``1e8 w/d`` (:func:`~isostat.packing.sweeps.stiffness_sweep`).  Measured: the excess
coordination ``Δz`` over the Maxwell count ``2 n - 1`` against the load ratio
``w/(k d) = 1/k`` and its scaling exponent (literature: 1/2, O'Hern et al.
2003); the fraction of exactly isostatic packings; the self-stress share
``|f^s|/|f|`` of the paper's superposition ``f = f^s + f^l``; the
susceptibility ``D`` to a unit floor shift; the 7-disk degenerate cluster; and
one packing's contact network at the softest and stiffest point.

Row 3 (issue 18): the jamming literature's test on isotropic packings at fixed pressure in a
periodic box (:mod:`isostat.packing.isotropic`, :mod:`isostat.packing.jamming`): ``Δz`` and
``φ − φ_c`` against ``p``, the piles and the isotropic packings at matched local load (``Δz``
against the mean overlap), the bulk and shear moduli of the packings (full Hessian with the
contact-force term, :func:`isostat.packing.moduli.packing_moduli`; issue 24: before, those of the
unstressed contact network, still shown faint for comparison), and ``D`` near jamming.

The compute stage is ensemble tasks plus saving; every estimate is made from the saved arrays
by library estimators (:mod:`isostat.stats`, :func:`isostat.packing.sweeps.fit_excess_matrix`,
:func:`isostat.packing.jamming.jamming_scaling`), and the report is a list of claim records
(:func:`claim_report`, :mod:`isostat.figures.claims`) whose verdicts are computed from the numbers.
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import numpy as np

from isostat._validate import ResourceEstimate
from isostat.ensemble.engine import EnsembleJob, concurrently, run_ensembles
from isostat.figures._estimate import total
from isostat.figures._style import pyplot, save_figure
from isostat.figures.claims import (Claim, FigureReport, Judgement, Measured, Sentence, at_least,
                                    fraction_holds, not_comparable, says, within)
from isostat.figures.data import load_data, memoised_on_data, save_data
from isostat.packing import gravity, isotropic
from isostat.packing.jamming import (PHI_C_PUBLISHED, Z_C_PUBLISHED, IsotropicPackingTask,
                                     jamming_scaling)
from isostat.packing.sweeps import (StiffnessSweepTask, SuperpositionDetailTask,
                                    degenerate_outer_radius, fit_excess_matrix, seven_disk_cluster,
                                    seven_disk_example)
from isostat.stats import bootstrap, mean_sem

NUMBER = 10
NAME = "stiffness"
TITLE = "Stiff grains make isostatic networks"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Figs. 3 and 4 (§2.1); the isotropic packings beyond the paper"
#: |f^s| / |f| below this is rounding (the force tolerance is 1e-6 w on ~N contacts).
ROUNDING_SHARE = 1e-6
#: Detunings of the tuned 7-disk radius (relative), stiffness of that cluster (units w/d).
SEVEN_DETUNINGS = (-1e-3, -1e-5, -1e-7, 0.0, 1e-7, 1e-5, 1e-3)
SEVEN_STIFFNESS = 1e6
#: The small detunings again at a 100 times stiffer cluster: the window of radii that
#: stays overconstrained should shrink ~ 1/k.
SEVEN_STIFFER = 1e8
SEVEN_SMALL = (-1e-5, 1e-5)
#: Force tolerance there (units w): k ulp(r) ~ 1e-8 w at k = 1e8 rules out the default 1e-9.
SEVEN_STIFFER_TOL = 1e-6
#: Fixed-network probe: each hyperstatic seed-0 packing is also relaxed at ``λ k``, with
#: ``λ = min(PROBE_FACTOR, (1 + λ*) / 2)`` (``λ*``: the factor at which the fixed network
#: would need a tensile bar) and skipped when ``λ - 1 < PROBE_MIN_STEP``; where the contact
#: set is unchanged the paper's eq. (superposition) predicts d ln|f^s| / d ln k = 1 and
#: d ln|f^l| / d ln k = 0.
PROBE_FACTOR = 2.0
PROBE_MIN_STEP = 1e-3
#: Dense SVD cross-check of the self-stress count only up to this many grains, and at
#: SVD_POINTS stiffnesses spread over the sweep (ends included).
SVD_MAX_GRAINS = 600
SVD_POINTS = 5

#: Isotropic packings of the presets (issue 18): pressures by half decades (units of k).
#: From 1e-2 down: above, the packings are far from jamming (φ ≈ 0.90 at 3e-2) and the
#: power laws bend.
_ISO_QUICK = [float(10**x) for x in np.arange(-2.0, -6.01, -0.5)]
_ISO_PAPER = [float(10**x) for x in np.arange(-2.0, -6.51, -0.5)]

PRESETS = {
    "test": {"grains": 20, "stiffnesses": [1e2, 1e4, 1e6], "seeds": 2, "polydispersity": 0.1,
             "min_excess": 1.0,
             "isotropic": {"grains": 16, "pressures": [1e-2, 1e-3, 1e-4, 1e-5], "samples": 2,
                           "min_excess": 1.0}},
    "quick": {"grains": 300, "stiffnesses": [float(10**x) for x in np.arange(2, 8.01, 0.5)],
              "seeds": 8, "polydispersity": 0.1, "min_excess": 1.0,
              "isotropic": {"grains": 256, "pressures": _ISO_QUICK, "samples": 8,
                            "min_excess": 4.0}},
    "paper": {"grains": 500, "stiffnesses": [float(10**x) for x in np.arange(2, 8.01, 0.5)],
              "seeds": 16, "polydispersity": 0.1, "min_excess": 1.0,
              "isotropic": {"grains": 1024, "pressures": _ISO_PAPER, "samples": 16,
                            "min_excess": 10.0}},
    "large": {"grains": 2000, "stiffnesses": [float(10**x) for x in np.arange(2, 7.01, 0.5)],
              "seeds": 16, "polydispersity": 0.1, "min_excess": 1.0,
              "isotropic": {"grains": 4096, "pressures": _ISO_PAPER, "samples": 16,
                            "min_excess": 10.0}},
}

_SWEEP_FIELDS = ("excess_contacts", "excess_coordination", "contacts", "maxwell_count",
                 "rattlers", "self_stress_fraction", "susceptibility", "mean_overlap",
                 "weak_contacts", "max_force_residual", "converged", "stable", "steps")


def compute(params: dict, workdir: Path, log=print) -> None:
    """Tasks plus saving: the stiffness sweep (:class:`~isostat.packing.sweeps.StiffnessSweepTask`),
    sample 0 of it in detail (:class:`~isostat.packing.sweeps.SuperpositionDetailTask`), the
    isotropic packings (:class:`~isostat.packing.jamming.IsotropicPackingTask`) and the
    deterministic 7-disk cluster."""
    import time

    n = int(params["grains"])
    ks = np.unique(np.asarray(params["stiffnesses"], dtype=np.float64))
    samples = int(params["seeds"])
    poly = float(params["polydispersity"])
    seed = int(params.get("seed", 0))
    t0 = time.perf_counter()
    # The stiffness sweep, sample 0 of it in detail (same SeedSequence, same packing), the
    # isotropic packings and the deterministic 7-disk cluster are independent: the cluster
    # is computed here while the three ensembles share the command's pool.
    iso = params.get("isotropic")
    iso_task = (IsotropicPackingTask(n_grains=int(iso["grains"]),
                                     pressures=tuple(float(p) for p in iso["pressures"]),
                                     contact=iso.get("contact", "harmonic")) if iso else None)
    jobs = [EnsembleJob(StiffnessSweepTask(n_grains=n, stiffnesses=tuple(ks),
                                           polydispersity=poly, susceptibility=True),
                        samples, seed),
            EnsembleJob(SuperpositionDetailTask(n_grains=n, stiffnesses=tuple(ks),
                                                polydispersity=poly,
                                                svd_max_grains=SVD_MAX_GRAINS,
                                                svd_points=SVD_POINTS,
                                                probe_factor=PROBE_FACTOR,
                                                probe_min_step=PROBE_MIN_STEP), 1, seed)]
    if iso_task is not None:
        jobs.append(EnsembleJob(iso_task, int(iso["samples"]), seed))
    (recs, stiffer), (sweep, detail, *iso_res) = concurrently(
        lambda: (seven_disk_example(SEVEN_DETUNINGS, stiffness=SEVEN_STIFFNESS),
                 seven_disk_example(SEVEN_SMALL, stiffness=SEVEN_STIFFER,
                                    force_tol=SEVEN_STIFFER_TOL)),
        partial(run_ensembles, jobs))
    t_sweep = sweep.seconds
    log(f"    sweep: {samples} packings x {len(ks)} stiffnesses, N = {n}, {t_sweep:.1f} s")
    arrays: dict = {"stiffness": ks}
    for name in _SWEEP_FIELDS + ("seed",):
        arrays[name] = np.asarray(sweep.data[name])  # sample-major, k ascending
    meta: dict = {**params, "sweep_seconds": t_sweep}

    for key in SuperpositionDetailTask.per_sample:
        value = np.asarray(detail.data[key])[0]
        arrays[key if key.startswith(("net_", "scan_", "pebble_", "probe")) else
               f"ex_{key}"] = value
    arrays["ex_svd_self_stresses"] = arrays.pop("ex_svd_self_stresses")
    probe = arrays["probe"]
    arrays["probe"] = probe[np.isfinite(probe[:, 0])]
    meta["lambda_star"] = (None if not np.isfinite(arrays["ex_lambda_star"])
                           else float(arrays["ex_lambda_star"]))
    meta["width"] = float(arrays.pop("ex_width"))
    meta["probe_factor"] = PROBE_FACTOR
    log(f"    sample 0 followed in detail, {detail.seconds:.1f} s")

    # isotropic packings at fixed pressure (issue 18), decompressed through the pressures
    if iso_task is not None:
        task, res = iso_task, iso_res[0]
        arrays["iso_pressure"] = np.asarray(task.pressures)
        for key in task.per_sample:
            arrays[f"iso_{key}"] = np.asarray(res.data[key])
        meta["iso_seconds"] = res.seconds
        log(f"    isotropic: {iso['samples']} packings x {len(task.pressures)} pressures, "
            f"N = {iso['grains']}, {meta['iso_seconds']:.1f} s")

    # the degenerate 7-disk cluster of Fig. "degenerate" (deterministic: not sampled)
    outer = [0.52, 0.47, 0.55, 0.5, 0.45, 0.53]  # the library's default radii, index 1 tuned
    r_star = degenerate_outer_radius(0.5, outer, 1)
    outer[1] = r_star
    arrays["seven_pos"] = seven_disk_cluster(0.5, outer)
    arrays["seven_radii"] = np.concatenate([[0.5], outer])
    arrays["seven_forces"] = np.stack([r.forces for r in recs])
    meta["seven"] = [{"detuning": r.detuning, "contacts": r.contacts,
                      "open_central": list(r.open_central),
                      "open_ring": [list(p) for p in r.open_ring],
                      "converged": r.converged, "max_force_residual": r.max_force_residual}
                     for r in recs]
    meta["seven_stiffness"] = SEVEN_STIFFNESS
    meta["seven_stiffer"] = [{"detuning": r.detuning, "contacts": r.contacts,
                              "open_central": list(r.open_central),
                              "open_ring": [list(p) for p in r.open_ring],
                              "converged": r.converged}
                             for r in stiffer]
    meta["seven_stiffer_k"] = SEVEN_STIFFER
    meta["seven_tuned_radius"] = r_star
    meta["seconds"] = time.perf_counter() - t0
    save_data(workdir, arrays, meta)


# ----------------------------------------------------------------------------- analysis

@memoised_on_data  # the plot and the report analyse the same data: once
def _analyse(a: dict, m: dict) -> dict:
    """Every estimate the plot and the report use, from the saved arrays (library estimators
    only: :func:`isostat.packing.sweeps.fit_excess_matrix`, :func:`isostat.stats.bootstrap`,
    :func:`isostat.packing.jamming.jamming_scaling`)."""
    ks = a["stiffness"]
    ex = a["excess_contacts"]
    dz = a["excess_coordination"]
    ns = ex.shape[0]
    iso = ex == 0
    share = a["self_stress_fraction"]
    D = a["susceptibility"]
    logD = np.log(D)

    def sem(v):
        return np.array([mean_sem(c)[1] for c in v.T]) if ns > 1 else np.zeros(len(ks))

    iso_b = bootstrap(lambda r: r.mean(axis=0), iso.astype(float), n_boot=500, seed=0)
    out = {"ks": ks, "n_seeds": ns,
           "dz_mean": dz.mean(axis=0), "dz_sem": sem(dz),
           "iso_frac": iso.mean(axis=0),
           "iso_frac_err": np.nan_to_num(np.atleast_1d(iso_b.err)),
           "share_mean": share.mean(axis=0), "share_sem": sem(share),
           "logD_mean": logD.mean(axis=0), "logD_sem": sem(logD),
           "D_median": np.median(D, axis=0)}
    # D growth from the softest to the stiffest point, per packing (paired)
    dl = logD[:, -1] - logD[:, 0]
    out["logD_growth"], out["logD_growth_err"], _ = mean_sem(dl)
    out["D_grew"] = int((dl > 0).sum())
    # isostatic count <=> no self-stress (independent: counting vs the force split)
    out["iso_without_ss"] = int((iso & (share < ROUNDING_SHARE)).sum())
    out["iso_points"] = int(iso.sum())
    out["hyper_with_ss"] = int((~iso & (share >= ROUNDING_SHARE)).sum())
    out["hyper_points"] = int((~iso).sum())
    ov = a["mean_overlap"]
    fits = {}
    for name, control in (("fit", "load_ratio"), ("fit_overlap", "mean_overlap")):
        try:
            fits[name] = fit_excess_matrix(ks, dz, ex, ov, min_excess=m["min_excess"],
                                           control=control)
        except ValueError:
            fits[name] = None
    out.update(fits)
    # the fit redone on the soft and the stiff half of its window: does β drift?
    split = []
    use = np.nonzero(ex.mean(axis=0) >= m["min_excess"])[0]
    if len(use) >= 6 and ns >= 2:
        half = len(use) // 2
        for name, idx in (("soft", use[:half]), ("stiff", use[-half:])):
            f = fit_excess_matrix(ks, dz, ex, ov, min_excess=m["min_excess"], columns=idx)
            split.append((name, f.exponent, f.exponent_err, float(1 / ks[idx].max()),
                          float(1 / ks[idx].min())))
    out["split"] = split
    out["iso"] = _isotropic(a, m) if "iso_pressure" in a else None
    return out


def _isotropic(a: dict, m: dict) -> dict:
    from types import SimpleNamespace

    iso = m["isotropic"]
    data = {k[4:]: v for k, v in a.items() if k.startswith("iso_")}
    res = SimpleNamespace(task=SimpleNamespace(pressures=a["iso_pressure"],
                                               contact=iso.get("contact", "harmonic")),
                          data=data)
    js = jamming_scaling(res, min_excess=iso.get("min_excess", 10.0))
    chi = np.log(np.asarray(data["susceptibility"], dtype=float))
    growth = mean_sem(chi[:, -1] - chi[:, 0])
    lowest = np.asarray(data["lowest_isostatic"])
    # the verdict (rank: isostatic = no self-stress, no mechanism) against the count
    # (contacts = 2n - 2 + 1)
    agree = int(np.sum((lowest >= 0) & ((lowest == 1) == (np.asarray(data["lowest_excess"]) == 0))))
    return {"scaling": js, "data": data, "samples": int(chi.shape[0]),
            "logD_growth": growth[0], "logD_growth_err": growth[1],
            "rigidity_checked": int(np.sum(lowest >= 0)), "rigidity_agree": agree}


def plot(workdir: Path) -> Path:
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    a, m = load_data(workdir)
    s = _analyse(a, m)
    ks = s["ks"]
    x = 1.0 / ks
    ns = s["n_seeds"]
    plt = pyplot()
    rows = 3 if s["iso"] is not None else 2
    fig = plt.figure(figsize=(20, 4.8 * rows))
    gs = fig.add_gridspec(rows, 4)
    ax = [fig.add_subplot(gs[0, c]) for c in range(4)]
    bx = [fig.add_subplot(gs[1, c]) for c in range(4)]

    # (a) Δz versus w/(k d)
    p = ax[0]
    pos = s["dz_mean"] > 0
    for row in a["excess_coordination"]:
        ok = row > 0
        p.plot(x[ok], row[ok], ".", color="0.7", ms=4, zorder=1)
    p.errorbar(x[pos], s["dz_mean"][pos], yerr=s["dz_sem"][pos], fmt="o", capsize=2,
               color="C0", label=rf"mean ± s.e. ({ns} packings, N = {m['grains']})")
    fit = s["fit"]
    if fit is not None:
        w0, w1 = float(fit.load_ratios.min()), float(fit.load_ratios.max())
        g = np.geomspace(w0, w1, 30)
        p.plot(g, fit.prefactor * g ** fit.exponent, "C3-",
               label=rf"fit $\Delta z\propto(w/kd)^{{{fit.exponent:.2f}\pm "
                     rf"{fit.exponent_err:.2f}}}$ (bootstrap, {ns} packings)")
        g2 = np.geomspace(x.min(), x.max(), 30)
        ref = fit.prefactor * w1 ** (fit.exponent - 0.5)
        p.plot(g2, ref * g2 ** 0.5, "k:", label=r"slope 1/2 (O'Hern et al. 2003)")
    p.plot([], [], ".", color="0.7", label="single packings (0 not shown)")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"load ratio $w/(k\,d) = 1/k$")
    p.set_ylabel(r"excess coordination $\Delta z = 2(m - m_{\rm Maxwell})/n$")
    p.set_title(r"(a) excess contacts vanish as $k\to\infty$")
    p.legend(fontsize=7.5)

    # (b) fraction isostatic
    p = ax[1]
    p.errorbar(ks, s["iso_frac"], yerr=s["iso_frac_err"], fmt="o-", color="C2", capsize=2,
               label=f"fraction ± bootstrap s.e. ({ns} packings)")
    p.set_xscale("log")
    p.set_ylim(-0.03, 1.03)
    p.set_xlabel(r"stiffness $k$ ($w/d$)")
    p.set_ylabel(r"fraction of packings with $m = 2n-1$ (isostatic)")
    p.set_title(f"(b) exactly isostatic packings (n = {ns})")
    p.legend(fontsize=8)

    # (c) self-stress share
    p = ax[2]
    floor = ROUNDING_SHARE * 1e-3
    for row in a["self_stress_fraction"]:
        p.plot(ks, np.maximum(row, floor), "-", color="0.75", lw=0.7, zorder=1)
    p.plot(ks, np.maximum(s["share_mean"], floor), "o-", color="C1",
           label=rf"mean $|f^s|/|f|$ ({ns} packings)")
    p.axhline(ROUNDING_SHARE, color="k", ls=":", lw=1, label="rounding level (isostatic)")
    p.plot([], [], "-", color="0.75", label="single packings")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_ylim(floor * 0.5, 2)
    p.set_xlabel(r"stiffness $k$ ($w/d$)")
    p.set_ylabel(r"self-stress share $|f^s|/|f|$  ($f = f^s + f^l$)")
    p.set_title("(c) self-stresses disappear")
    p.legend(fontsize=8)

    # (d) the superposition scan on the softest seed-0 packing
    p = ax[3]
    lam = a["scan_scales"]
    p.loglog(lam, a["scan_self_norm"], "C1-", label=r"$|\lambda f^s|$ (scales with $k$)")
    p.loglog(lam, a["scan_load_norm"], "C0-", label=r"$|f^l|$ (independent of $k$)")
    p.set_xlabel(r"stiffness factor $\lambda$  ($k\to\lambda k$, mismatches fixed)")
    p.set_ylabel(r"force norm ($w$)")
    ten = a["scan_tensile"] > 0
    q = p.twinx()
    q.semilogx(lam, a["scan_tensile"], "C3s--", ms=3, label="tensile bars needed")
    q.set_ylabel(r"bars with $f^l + \lambda f^s < 0$", color="C3")
    q.grid(False)
    if m.get("lambda_star"):
        p.axvline(m["lambda_star"], color="C3", lw=0.8, ls=":")
    p.set_title(rf"(d) $f = f^l + \lambda f^s$ on packing 0's $k$ = {ks[0]:.0e} network")
    h1, l1 = p.get_legend_handles_labels()
    h2, l2 = q.get_legend_handles_labels()
    p.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    if not ten.any():
        p.text(0.5, 0.1, "no self-stress: no tension at any λ", transform=p.transAxes,
               ha="center")

    # (e) susceptibility
    p = bx[0]
    for row in a["susceptibility"]:
        p.plot(ks, row, "-", color="0.75", lw=0.7, zorder=1)
    gm = np.exp(s["logD_mean"])
    p.errorbar(ks, gm, yerr=[gm * (1 - np.exp(-s["logD_sem"])), gm * (np.exp(s["logD_sem"]) - 1)],
               fmt="o-", color="C4", capsize=2,
               label=rf"geometric mean $e^{{\langle\ln D\rangle}}$ ({ns} packings)")
    p.plot(ks, s["D_median"], "s--", color="C5", ms=4, label="median")
    p.plot([], [], "-", color="0.75", label="single packings")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"stiffness $k$ ($w/d$)")
    p.set_ylabel(r"$D = \sum_i |u_i|^2$ (unit floor shift, $d^2$)")
    p.set_title("(e) susceptibility to a floor perturbation")
    p.legend(fontsize=8)

    # (f) the 7-disk cluster
    p = bx[1]
    seven = m["seven"]
    show = [r for r in seven if r["detuning"] in (-1e-3, 0.0, 1e-3)] or seven[:3]
    pos7, rad7 = a["seven_pos"], a["seven_radii"]
    for c, rec in enumerate(show):
        off = np.array([3.2 * c, 0.0])
        F = a["seven_forces"][seven.index(rec)]
        for g in range(7):
            p.add_patch(Circle(pos7[g] + off, rad7[g], fc="C0" if g == 2 else "0.9",
                               ec="0.3", lw=0.6, alpha=0.6 if g == 2 else 1))
            p.text(*(pos7[g] + off), str(g), ha="center", va="center", fontsize=7)
        pairs = [(0, g) for g in range(1, 7)] + [(g, g % 6 + 1) for g in range(1, 7)]
        for u, v in pairs:
            xy = np.array([pos7[u], pos7[v]]) + off
            if F[u, v] > 0:
                p.plot(xy[:, 0], xy[:, 1], "k-", lw=1.2)
            else:
                p.plot(xy[:, 0], xy[:, 1], "r--", lw=1.5)
        det = rec["detuning"]
        lab = ("tuned: $r_2 = r^*$" if det == 0 else
               rf"$r_2 = r^*(1 {'+' if det > 0 else '-'} 10^{{{math.log10(abs(det)):.0f}}})$")
        p.text(off[0], -1.75, f"{lab}\n{rec['contacts']} contacts",
               ha="center", va="top", fontsize=8)
    p.set_xlim(-1.7, 3.2 * (len(show) - 1) + 1.7)
    p.set_ylim(-2.6, 1.7)
    p.set_aspect("equal")
    p.axis("off")
    p.legend(handles=[Line2D([], [], color="k", lw=1.2, label="contact (compressed)"),
                      Line2D([], [], color="r", ls="--", lw=1.5, label="open contact"),
                      Line2D([], [], marker="o", color="C0", ls="", alpha=0.6,
                             label="tuned disk 2")],
             fontsize=7, loc="upper center", ncol=3, bbox_to_anchor=(0.5, 1.08))
    p.set_title(rf"(f) degenerate 7-disk cluster, $k$ = {m['seven_stiffness']:.0e} $w/d$",
                pad=18)

    # (g, h) contact networks, softest and stiffest
    W = m["width"]
    soft_pairs = set(zip(a["net_soft_i"].tolist(), a["net_soft_j"].tolist()))
    stiff_pairs = set(zip(a["net_stiff_i"].tolist(), a["net_stiff_j"].tolist()))
    for p, tag, k, other in ((bx[2], "soft", ks[0], stiff_pairs),
                             (bx[3], "stiff", ks[-1], soft_pairs)):
        P, dm = a[f"net_{tag}_pos"], a[f"net_{tag}_diam"]
        ci, cj, f = a[f"net_{tag}_i"], a[f"net_{tag}_j"], a[f"net_{tag}_force"]
        rat = a[f"net_{tag}_rattler"]
        # the grains and their periodic images as one collection: ~320 patches added one
        # by one cost 1-2 s of the plot stage (each updates the data limits), drawn alike
        disks, faces = [], []
        for g in range(len(P)):
            for sh in (-W, 0.0, W):
                if -0.6 < P[g, 0] + sh < W + 0.6:
                    disks.append(Circle((P[g, 0] + sh, P[g, 1]), dm[g] / 2))
                    faces.append("#f6e3b4" if rat[g] else "0.93")
        p.add_collection(PatchCollection(disks, facecolors=faces, edgecolors="0.6",
                                         linewidths=0.3))
        segs, seg_f, dashed = [], [], []
        for i, j, fb in zip(ci, cj, f):
            if j < 0:
                seg = [[P[i, 0], P[i, 1]], [P[i, 0], 0.0]]
            else:
                d = P[j] - P[i]
                d[0] -= W * round(d[0] / W)
                seg = [P[i], P[i] + d]
            if tag == "soft" and (int(i), int(j)) not in other:
                dashed.append(seg)
            else:
                segs.append(seg)
                seg_f.append(fb)
        fmean = float(np.mean(f)) if len(f) else 1.0
        widths = [0.4 + 1.2 * min(3.0, fb / fmean) for fb in seg_f]
        for sh in (-W, 0.0, W):
            p.add_collection(LineCollection([np.array(s_) + [sh, 0] for s_ in segs],
                                            colors="k", linewidths=widths))
            if dashed:
                p.add_collection(LineCollection([np.array(s_) + [sh, 0] for s_ in dashed],
                                                colors="r", linewidths=1.0,
                                                linestyles="--"))
        cnt = int(a["ex_excess"][0 if tag == "soft" else -1])
        p.set_xlim(0, W)
        p.set_ylim(-0.2, P[:, 1].max() + 1)
        p.set_aspect("equal")
        p.set_xlabel("x (mean diameters)")
        p.set_ylabel("height y (mean diameters)")
        extra = (f"\nred dashed: contacts open at k = {ks[-1]:.0e} w/d" if tag == "soft"
                 else "\nline width ∝ contact force")
        p.set_title(f"({'g' if tag == 'soft' else 'h'}) packing 0 at k = {k:.0e} w/d: "
                    f"{cnt} excess contacts{extra}", fontsize=10)
        p.grid(False)
    if s["iso"] is not None:
        _plot_isotropic([fig.add_subplot(gs[2, c]) for c in range(4)], a, m, s)
    return save_figure(fig, workdir)


def _plot_isotropic(cx, a: dict, m: dict, s: dict) -> None:
    """Row 3: isotropic packings at fixed pressure (issue 18)."""
    iso = s["iso"]
    js, d, n = iso["scaling"], iso["data"], iso["samples"]
    P = a["iso_pressure"]
    N = m["isotropic"]["grains"]
    e = js.exponents
    ok = np.asarray(d["converged"], dtype=bool)

    def mean_err(name):
        v = np.where(ok, np.asarray(d[name], dtype=float), np.nan)
        mu = np.nanmean(v, axis=0)
        se = np.nanstd(v, axis=0, ddof=1) / np.sqrt(np.maximum(np.sum(np.isfinite(v), 0), 1))
        return mu, se

    # (i) Δz and φ - φ_c against p
    p = cx[0]
    dz, dze = mean_err("excess_coordination")
    pos = dz > 0
    p.errorbar(P[pos], dz[pos], yerr=dze[pos], fmt="o", color="C0", capsize=2,
               label=rf"$\Delta z$ ({n} packings, N = {N})")
    f = e["excess_coordination"]
    if np.isfinite(f.exponent):
        g = np.geomspace(*f.window, 20)
        sel = (P >= f.window[0]) & (P <= f.window[1])
        c = np.exp(np.nanmean(np.log(dz[sel]) - f.exponent * np.log(P[sel])))
        p.plot(g, c * g ** f.exponent, "C0-",
               label=rf"fit $p^{{{f.exponent:.2f}\pm {f.exponent_err:.2f}}}$")
    phi, phie = mean_err("packing_fraction")
    if np.isfinite(js.phi_c):
        dphi = phi - js.phi_c
        okp = dphi > 0
        p.errorbar(P[okp], dphi[okp], yerr=phie[okp], fmt="s", color="C1", ms=4, capsize=2,
                   label=rf"$\varphi-\varphi_c$, $\varphi_c$ = {js.phi_c:.4f}$\pm${js.phi_c_err:.4f}")
    g = np.geomspace(P.min(), P.max(), 20)
    p.plot(g, dz[0] * (g / P[0]) ** 0.5, "k:", lw=1, label="slope 1/2 (O'Hern et al. 2003)")
    p.plot(g, 0.5 * (g / P[0]) * max(float(phi[0] - js.phi_c), 1e-6) if np.isfinite(js.phi_c)
           else g * np.nan, "k--", lw=0.8, label="slope 1")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"pressure $p/k$")
    p.set_ylabel(r"$\Delta z$, $\varphi-\varphi_c$")
    p.set_title(f"(i) isotropic packings at fixed pressure (n = {n})")
    p.legend(fontsize=7)

    # (j) matched local load: Δz against the mean overlap, both protocols
    p = cx[1]
    ov, _ = mean_err("mean_overlap")
    p.errorbar(ov[pos], dz[pos], yerr=dze[pos], fmt="o", color="C0", capsize=2,
               label=f"isotropic, N = {N} (n = {n})")
    gov = a["mean_overlap"].mean(axis=0)
    gpos = s["dz_mean"] > 0
    p.errorbar(gov[gpos], s["dz_mean"][gpos], yerr=s["dz_sem"][gpos], fmt="^", color="C3",
               capsize=2, label=f"gravity piles, N = {m['grains']} (n = {s['n_seeds']})")
    fo = e["excess_vs_overlap"]
    fg = s["fit_overlap"]
    txt = [rf"isotropic: $\Delta z\propto\langle\delta\rangle^{{{fo.exponent:.2f}\pm "
           rf"{fo.exponent_err:.2f}}}$"]
    if fg is not None:
        txt.append(rf"gravity: $\propto\langle\delta\rangle^{{{fg.exponent:.2f}\pm "
                   rf"{fg.exponent_err:.2f}}}$")
    p.text(0.04, 0.96, "\n".join(txt), transform=p.transAxes, va="top", fontsize=8)
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"mean contact overlap $\langle\delta\rangle/d$ (local load / $k$)")
    p.set_ylabel(r"$\Delta z$")
    p.set_title("(j) matched local load: piles vs isotropic")
    p.legend(fontsize=7, loc="lower right")

    # (k) moduli
    p = cx[2]
    B, Be = mean_err("bulk_modulus")
    G, Ge = mean_err("shear_modulus")
    p.errorbar(P, B, yerr=Be, fmt="o-", color="C2", capsize=2,
               label=rf"$B\propto p^{{{e['bulk_modulus'].exponent:.2f}\pm "
                     rf"{e['bulk_modulus'].exponent_err:.2f}}}$")
    p.errorbar(P, G, yerr=Ge, fmt="s-", color="C4", capsize=2, ms=4,
               label=rf"$G\propto p^{{{e['shear_modulus'].exponent:.2f}\pm "
                     rf"{e['shear_modulus'].exponent_err:.2f}}}$")
    p.plot(P, G / B, "d--", color="C5", ms=4,
           label=rf"$G/B\propto\Delta z^{{{e['ratio_vs_excess'].exponent:.2f}\pm "
                 rf"{e['ratio_vs_excess'].exponent_err:.2f}}}$")
    if "shear_modulus_unstressed" in e:
        # the contact network at rest (no contact-force term): what was plotted before
        # issue 24, kept faint for comparison
        Gu, _ = mean_err("shear_modulus_unstressed")
        fu = e["shear_modulus_unstressed"]
        p.plot(P, Gu, "s:", color="C4", alpha=0.4, ms=3, mfc="none",
               label=rf"$G$ unstressed network $\propto p^{{{fu.exponent:.2f}\pm "
                     rf"{fu.exponent_err:.2f}}}$")
    p.plot(g, G[0] * (g / P[0]) ** 0.5, "k:", lw=1, label=r"slope 1/2")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"pressure $p/k$")
    p.set_ylabel(r"modulus ($k$)")
    p.set_title(f"(k) moduli of the packings, full Hessian (mean ± s.e., n = {n})")
    p.legend(fontsize=7)

    # (l) susceptibility
    p = cx[3]
    chi = np.log(np.asarray(d["susceptibility"], dtype=float))
    mu = np.nanmean(chi, axis=0)
    se = np.nanstd(chi, axis=0, ddof=1) / np.sqrt(np.maximum(np.sum(np.isfinite(chi), 0), 1))
    gm = np.exp(mu)
    for row in chi:
        p.plot(P, np.exp(row), "-", color="0.8", lw=0.6, zorder=1)
    p.errorbar(P, gm, yerr=[gm * (1 - np.exp(-se)), gm * (np.exp(se) - 1)], fmt="o-",
               color="C4", capsize=2, label=f"geometric mean ({n} packings)")
    p.plot([], [], "-", color="0.8", label="single packings")
    p.set_xscale("log")
    p.set_yscale("log")
    p.set_xlabel(r"pressure $p/k$")
    p.set_ylabel(r"$D=\sum_i|u_i|^2$ (unit stretch of one contact)")
    p.set_title("(l) susceptibility near jamming")
    p.legend(fontsize=7)


def _worst(*judgements):
    """The least favourable of several judgements of one claim (rules joined)."""
    order = {"no": 0, "inconclusive": 1, "partly": 2, "yes": 3, "not comparable": -1}
    js = [j for j in judgements if j is not None]
    worst = min(js, key=lambda j: order[j.verdict])
    return Judgement(worst.verdict, " and ".join(dict.fromkeys(j.rule for j in js)),
                     "; ".join(j.reason for j in js))


#: Probe slopes within this of the linear prediction count as one standard error (the
#: geometric nonlinearity of a finite stiffening step): yes within 2x, inconclusive within 3x.
PROBE_TOLERANCE = 0.05
#: The gravity piles' β of the paper preset (N = 500, 16 packings; README).
GRAVITY_BETA_PAPER = {"excess >= 10": (0.515, 0.007), "whole window": (0.57, None)}


def claim_report(workdir: Path):
    """Figure 10's comparison as claim records (:class:`isostat.figures.claims.FigureReport`)."""
    a, m = load_data(workdir)
    s = _analyse(a, m)
    ks = s["ks"]
    ns = s["n_seeds"]
    N = m["grains"]
    ex = a["excess_contacts"]
    claims, sentences = [], []
    numbers: dict = {}
    samples = {"gravity packings": ns}

    # 1. isostaticity as k grows
    iso_top = int(round(s["iso_frac"][-1] * ns))
    conv = bool(np.all(a["converged"])) and bool(np.all(a["stable"]))
    c = Claim.judged(
        "isostatic",
        "The contact network becomes (exactly) isostatic as the stiffness-to-load ratio grows",
        [Measured(f"packings with m = 2n - 1 at k = {ks[-1]:.0e}", iso_top, samples=ns, digits=0),
         Measured(f"mean excess contacts at k = {ks[0]:.0e}", ex[:, 0].mean(),
                  np.std(ex[:, 0], ddof=1) / math.sqrt(ns) if ns > 1 else math.nan, ns),
         Measured(f"mean excess contacts at k = {ks[-1]:.0e}", ex[:, -1].mean(), samples=ns),
         Measured("packings converged and stable", int(conv) * ns, samples=ns, digits=0)],
        _worst(fraction_holds(iso_top, ns, what="packings isostatic at the stiffest k"),
               fraction_holds(int(conv) * ns, ns, what="packings converged and stable")))
    claims.append(c)
    sentences.append(says(
        c, yes=f"At k = {ks[-1]:.0e} w/d every one of the {ns} packings (N = {N}) is exactly "
               "isostatic, as the paper says.",
        partly="", inconclusive="",
        no=f"At k = {ks[-1]:.0e} w/d only {iso_top} of {ns} packings are exactly isostatic "
           "({reason}).",
        not_comparable="No packing to count."))
    numbers.update({"iso_fraction_stiffest": float(s["iso_frac"][-1]),
                    "mean_excess_softest": float(ex[:, 0].mean()),
                    "mean_excess_stiffest": float(ex[:, -1].mean())})

    # 2. exponent of the gravity piles
    fit = s["fit"]
    if fit is None:
        j = not_comparable(f"fewer than 3 stiffnesses with mean excess >= {m['min_excess']}")
        meas = [Measured("β (Δz ∝ (w/kd)^β)", math.nan, samples=ns)]
    else:
        j = within(fit.exponent, fit.exponent_err, 0.5)
        meas = [Measured("β (Δz ∝ (w/kd)^β), whole window", fit.exponent, fit.exponent_err, ns)]
        meas += [Measured(f"β, {nm} half of the window", b, e, ns) for nm, b, e, _, _ in s["split"]]
        numbers.update({"exponent": fit.exponent, "exponent_err": fit.exponent_err})
    c = Claim.judged("beta_gravity",
                     "Δz ∝ (w/kd)^{1/2} (O'Hern et al. 2003 for jammed packings; the paper "
                     "predicts only Δz → 0)", meas, j, kind="literature check")
    claims.append(c)
    sentences.append(says(
        c, yes="The gravity piles' exponent β {measurement} is 1/2 within the errors.",
        partly="",
        inconclusive="The gravity piles' exponent ({measurement}) lies two to three errors "
                     "from 1/2 ({reason}).",
        no="The gravity piles' exponent ({measurement}) is not 1/2 ({reason}). Under gravity "
           "the overlap grows with depth, so 1/k is a global, not a local, load ratio; whether "
           "that explains the difference is tested below against isotropic packings.",
        not_comparable="At this size no exponent can be fitted ({reason})."))

    # 3. superposition probe
    probe = a["probe"]
    exs = a["ex_excess"]
    share_iso = float(np.max(a["self_stress_fraction"][ex == 0], initial=0.0))
    if len(probe):
        rs, rl = float(probe[:, 2].mean()), float(probe[:, 3].mean())
        j = _worst(within(rs, PROBE_TOLERANCE, 1.0), within(rl, PROBE_TOLERANCE, 0.0),
                   fraction_holds(s["iso_without_ss"], s["iso_points"],
                                  what=f"isostatic packings with |f^s|/|f| < {ROUNDING_SHARE:g}"))
        meas = [Measured("d ln|f^s| / d ln k (probe mean, predicted 1)", rs, samples=1),
                Measured("d ln|f^l| / d ln k (probe mean, predicted 0)", rl, samples=1),
                Measured("probes on unchanged contact sets", len(probe), samples=1, digits=0),
                Measured("max |f^s|/|f| over isostatic packings", share_iso, samples=ns)]
        numbers.update({"probe_self_slope": rs, "probe_load_slope": rl})
    else:
        j = not_comparable("no hyperstatic packing kept its contacts under a small stiffening")
        meas = [Measured("probes on unchanged contact sets", 0, samples=1, digits=0)]
    c = Claim.judged("superposition",
                     "f = f^s + f^l: self-stresses scale with k (∝ k ε), load stresses do not; "
                     "so at large k self-stresses would need tension and must vanish", meas, j)
    claims.append(c)
    sentences.append(says(
        c, yes="Stiffening a packing slightly without changing its contacts scales the "
               "self-stress with k and leaves the load part unchanged ({measurement}), and no "
               "isostatic packing keeps a self-stress: the paper's superposition argument holds.",
        partly="",
        inconclusive="The fixed-network probe ({measurement}) is two to three tolerances from "
                     "the linear prediction ({reason}).",
        no="The fixed-network probe contradicts the linear prediction ({reason}).",
        not_comparable="The superposition argument could not be probed here ({reason})."))

    # 4. counting vs self-stress
    svd = a["ex_svd_self_stresses"]
    checked = svd >= 0
    svd_agree = int(np.sum(svd[checked] == exs[checked]))
    same = bool(np.array_equal(exs, ex[0]))
    held = s["iso_without_ss"] + s["hyper_with_ss"] + svd_agree + int(same)
    total = s["iso_points"] + s["hyper_points"] + int(checked.sum()) + 1
    c = Claim.judged("count_vs_self_stress",
                     "Isostatic by count (m = 2n - 1) <=> no self-stress",
                     [Measured("counted-isostatic packings without self-stress",
                               s["iso_without_ss"], samples=s["iso_points"], digits=0),
                      Measured("hyperstatic packings with a resolved self-stress",
                               s["hyper_with_ss"], samples=s["hyper_points"], digits=0),
                      Measured("dense-SVD self-stress count = excess contacts",
                               svd_agree, samples=int(checked.sum()), digits=0)],
                     fraction_holds(held, total, what="checks"), kind="method check")
    claims.append(c)
    sentences.append(says(
        c, yes="Counting and the force split agree on every packing ({reason}).",
        partly="", inconclusive="",
        no="Counting and the force split disagree on some packings ({reason}).",
        not_comparable="No packing to check."))

    # 5. seven disks
    by = {r["detuning"]: r for r in m["seven"]}
    tuned, big, small = by.get(0.0), by.get(1e-3), by.get(-1e-3)
    checks = [bool(tuned and tuned["contacts"] == 12), bool(big and big["contacts"] == 11),
              bool(small and small["contacts"] == 11),
              bool(big and big["open_central"] and not big["open_ring"]),
              bool(small and small["open_ring"] and not small["open_central"])]
    c = Claim.judged("seven_disks",
                     "7 disks: 12 contacts (overconstrained) only for one tuned radius; a "
                     "slightly larger disk opens a contact with the centre, a slightly smaller "
                     "one a ring contact",
                     [Measured("contacts at the tuned radius", tuned["contacts"] if tuned else
                               math.nan),
                      Measured("contacts at r*(1 ± 1e-3)", big["contacts"] if big else math.nan),
                      Measured("conditions met", sum(checks), samples=None, digits=0)],
                     fraction_holds(sum(checks), len(checks), what="conditions"))
    claims.append(c)
    sentences.append(says(
        c, yes="The degenerate 7-disk cluster behaves as in Fig. \"degenerate\".",
        partly="", inconclusive="",
        no="The 7-disk cluster does not meet every one of the paper's conditions ({reason}).",
        not_comparable="The 7-disk cluster was not computed."))

    # 6. susceptibility of the piles
    g, ge = s["logD_growth"], s["logD_growth_err"]
    c = Claim.judged("susceptibility_gravity",
                     "Isostatic networks are very sensitive to perturbation (§3): D grows as "
                     "the network approaches isostaticity",
                     [Measured("<ln D(k_max) - ln D(k_min)> (paired)", g, ge, ns),
                      Measured("packings where D grew", s["D_grew"], samples=ns, digits=0)],
                     at_least(g, ge, 0.0))
    claims.append(c)
    sentences.append(says(
        c, yes="The susceptibility to a floor shift grows towards isostaticity ({measurement}).",
        partly="",
        inconclusive="D grows on average but not resolved from zero ({measurement}).",
        no="D does not grow towards isostaticity ({measurement}).",
        not_comparable="D could not be compared ({reason})."))
    numbers.update({"logD_growth": g, "logD_growth_err": ge})

    iso = s["iso"]
    if iso is not None:
        _isotropic_claims(iso, m, s, claims, sentences, numbers, samples)
    sentences.append(Sentence(
        "Method: each pile of frictionless polydisperse disks is deposited under gravity at "
        f"k = {ks[0]:.0e} w/d and stiffened quasi-statically to {ks[-1]:.0e} w/d, relaxed to "
        "max|F| <= 1e-6 w; the Maxwell count is 2n - 1 (a frictionless flat floor leaves the "
        "sideways translation a zero mode). The isotropic packings are 50:50 bidisperse "
        "(1:1.4) disks in a periodic box at fixed pressure (box size free), decompressed "
        "through the pressures; their Maxwell count is 2n - 2 + 1."))
    numbers = {k_: float(v) for k_, v in numbers.items()
               if v is not None and math.isfinite(float(v))}
    return FigureReport(NUMBER, TITLE, claims, sentences, numbers, samples)


def _isotropic_claims(iso, m, s, claims, sentences, numbers, samples) -> None:
    js, n = iso["scaling"], iso["samples"]
    e = js.exponents
    N = m["isotropic"]["grains"]
    samples["isotropic packings"] = n
    ref = "O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003)"
    rows = (
        ("iso_dz", "excess_coordination", f"Δz ∝ p^{{1/2}} (harmonic; {ref})"),
        ("iso_phi", "packing_fraction", f"φ − φ_c ∝ p (harmonic: p ∝ (φ − φ_c)^{{α−1}}; {ref})"),
        ("iso_bulk", "bulk_modulus", f"B ∝ p^0 (harmonic; {ref}; B of the packing, "
                                     "contact-force term included)"),
        ("iso_shear", "shear_modulus", f"G ∝ p^{{1/2}} (harmonic; {ref}; G of the packing, "
                                       "contact-force term included)"),
        ("iso_ratio", "ratio_vs_excess", f"G/B ∝ Δz ({ref})"),
    )
    for cid, key, paper in rows:
        f = e[key]
        c = Claim.judged(cid, paper,
                         [Measured(f"exponent of {key.replace('_', ' ')}", f.exponent,
                                   f.exponent_err, n)],
                         within(f.exponent, f.exponent_err, f.published),
                         kind="literature check")
        claims.append(c)
        sentences.append(says(
            c, yes=f"Isotropic packings (N = {N}): {{measurement}}, the published {f.published:.3g}.",
            partly="",
            inconclusive=f"Isotropic packings (N = {N}): {{measurement}}, two to three errors "
                         f"from the published {f.published:.3g} ({{reason}}).",
            no=f"Isotropic packings (N = {N}): {{measurement}}, not the published "
               f"{f.published:.3g} ({{reason}})" + (
                   ": towards p → 0 the last excess contacts of a finite packing vanish in "
                   "steps (the crossover at p N² ~ 1 of Goodrich, Liu & Nagel 2012) and the "
                   "local slope steepens; far from jamming the power laws bend."
                   if key in ("excess_coordination", "shear_modulus", "ratio_vs_excess") else
                   ": the power law is approached only near jamming (corrections of order "
                   "p^{{1/2}}); B changes little over the window."
                   if key == "bulk_modulus" else "."),
            not_comparable="No exponent could be fitted ({reason})."))
        numbers[f"iso_{key}_exponent"] = f.exponent
        numbers[f"iso_{key}_exponent_err"] = f.exponent_err
        if not getattr(f, "trusted", True):
            sentences.append(Sentence(
                f"The fit of {key.replace('_', ' ')} is not trusted by its own diagnostics: "
                + "; ".join(f.warnings) + " (with the contact-force term, G < 0 in 10 to 30 % "
                "of the packings at the window's low end)."))
    if "shear_modulus_unstressed" in e:
        fu, fr = e["shear_modulus_unstressed"], e["ratio_vs_excess_unstressed"]
        d = iso["data"]
        ok = np.asarray(d["converged"], dtype=bool)
        g = np.where(ok, np.asarray(d["shear_modulus"], dtype=float), np.nan)
        gu = np.where(ok, np.asarray(d["shear_modulus_unstressed"], dtype=float), np.nan)
        excess = np.nanmean(np.where(ok, np.asarray(d["excess_contacts"], float), np.nan), 0)
        fitted = np.nonzero(excess >= m["isotropic"].get("min_excess", 10.0))[0]
        j = int(fitted[-1]) if len(fitted) else int(np.argmin(js.pressures))
        over = float(np.nanmean(gu[:, j]) / np.nanmean(g[:, j]))
        sentences.append(Sentence(
            f"B and G are the moduli of the packing, from the full Hessian (the contact-force "
            f"term −(f/r)(I − nnᵀ) included) with the non-affine relaxation (B = −A dP/dA, G "
            f"the stress–strain shear modulus); the unstressed contact network's moduli "
            f"(stiffness term only, drawn faint) give a G {over:.2f} "
            f"times larger at p = {js.pressures[j]:.2g} that scales as p^{fu.exponent:.2f} ± "
            f"{fu.exponent_err:.2f} (G/B ∝ Δz^{fr.exponent:.2f} ± {fr.exponent_err:.2f})."))
        numbers.update({"iso_shear_modulus_unstressed_exponent": fu.exponent,
                        "iso_shear_modulus_unstressed_exponent_err": fu.exponent_err,
                        "iso_ratio_unstressed_exponent": fr.exponent,
                        "iso_ratio_unstressed_exponent_err": fr.exponent_err,
                        "iso_unstressed_over_packing_shear": over})
    c = Claim.judged("iso_phi_c", f"φ_c ≈ {PHI_C_PUBLISHED[0]} for 2D 50:50 bidisperse 1:1.4 ({ref})",
                     [Measured("φ_c (fit φ = φ_c + C p^b)", js.phi_c, js.phi_c_err, n)],
                     within(js.phi_c, js.phi_c_err, PHI_C_PUBLISHED[0],
                            target_error=PHI_C_PUBLISHED[1]), kind="literature check")
    claims.append(c)
    sentences.append(says(
        c, yes="The extrapolated {measurement} is the published jamming density.",
        partly="",
        inconclusive="The extrapolated {measurement} lies two to three errors from the "
                     f"published 0.842 ({{reason}}); at N = {N} finite-size shifts of φ_c are "
                     "expected.",
        no="The extrapolated {measurement} is not the published 0.842 ({reason}); at "
           f"N = {N} finite-size shifts of φ_c are expected.",
        not_comparable="φ_c could not be extrapolated ({reason})."))
    # a finite rigid packing needs z = 2 (2 n - 1) / n = 4 - 2/n (box size a degree of freedom)
    n_nr = float(np.mean(m["isotropic"]["grains"] - np.asarray(iso["data"]["rattlers"])[:, -1]))
    z_iso = Z_C_PUBLISHED - 2.0 / n_nr
    c = Claim.judged("iso_z_c", f"z_c = 2d = {Z_C_PUBLISHED:g} at jamming ({ref}); for n grains "
                     "the isostatic count gives 4 − 2/n",
                     [Measured("z_c (fit z = z_c + D p^a)", js.z_c, js.z_c_err, n),
                      Measured("4 − 2/n (non-rattlers at the lowest p)", z_iso)],
                     within(js.z_c, js.z_c_err, z_iso), kind="literature check")
    claims.append(c)
    sentences.append(says(
        c, yes="The extrapolated z_c is the isostatic value ({measurement}).",
        partly="",
        inconclusive="The extrapolated z_c lies two to three errors from the isostatic value "
                     "({measurement}; {reason}).",
        no="The extrapolated z_c is not the isostatic value ({measurement}; {reason}): the "
           "fit z_c + D p^a absorbs the curvature of the finite-size crossover.",
        not_comparable="z_c could not be extrapolated ({reason})."))
    numbers.update({"iso_phi_c": js.phi_c, "iso_phi_c_err": js.phi_c_err, "iso_z_c": js.z_c,
                    "iso_z_c_err": js.z_c_err})
    checked, agree = iso["rigidity_checked"], iso["rigidity_agree"]
    c = Claim.judged("iso_rigidity",
                     "At the lowest pressure the Maxwell count 2n − 2 + 1 and the "
                     "exact-rank rigidity verdict agree",
                     [Measured("packings where count and verdict agree", agree, samples=checked, digits=0)],
                     fraction_holds(agree, checked, what="packings"), kind="method check")
    claims.append(c)
    sentences.append(says(
        c, yes="At the lowest pressure the contact count and the exact-rank verdict agree on "
               "every packing ({reason}).",
        partly="", inconclusive="",
        no="Count and verdict disagree on some packings ({reason}).",
        not_comparable="The exact-rank verdict was not computed at this size."))
    c = Claim.judged("iso_susceptibility",
                     "D diverges as the network approaches isostaticity (§3), here as p → 0",
                     [Measured("<ln D(p_min) − ln D(p_max)> (paired)", iso["logD_growth"],
                               iso["logD_growth_err"], n)],
                     at_least(iso["logD_growth"], iso["logD_growth_err"], 0.0))
    claims.append(c)
    sentences.append(says(
        c, yes="The susceptibility of the isotropic packings grows towards jamming "
               "({measurement}).",
        partly="",
        inconclusive="D grows towards jamming but not resolved from zero ({measurement}).",
        no="D does not grow towards jamming ({measurement}).",
        not_comparable="D was not computed ({reason})."))
    # β of the piles against the isotropic exponent at matched local load
    fg = s["fit_overlap"]
    fi = e["excess_vs_overlap"]
    meas = [Measured("isotropic: Δz ∝ <δ>^a", fi.exponent, fi.exponent_err, n)]
    if fg is not None:
        meas.insert(0, Measured("gravity: Δz ∝ <δ>^β (matched local load)", fg.exponent,
                                fg.exponent_err, s["n_seeds"]))
    if s["fit"] is not None:
        meas.insert(1, Measured("gravity: Δz ∝ (w/kd)^β", s["fit"].exponent,
                                s["fit"].exponent_err, s["n_seeds"]))
    j = (within(fg.exponent, fg.exponent_err, fi.exponent, target_error=fi.exponent_err)
         if fg is not None else within(math.nan, math.nan, fi.exponent))
    b0, b0e = GRAVITY_BETA_PAPER["excess >= 10"]
    b1, _ = GRAVITY_BETA_PAPER["whole window"]
    c = Claim.judged("beta_vs_isotropic",
                     f"The gravity piles' β ({b0} ± {b0e} at N = 500, excess ≥ 10; "
                     f"{b1} over the whole window) is the isotropic jamming exponent once the "
                     "load is matched locally (Δz against the mean overlap <δ>)", meas, j,
                     kind="our check")
    claims.append(c)
    sentences.append(says(
        c, yes="At matched local load the piles and the isotropic packings share the exponent "
               "({measurement}).",
        partly="",
        inconclusive="At matched local load the two exponents differ by two to three errors "
                     "({reason}).",
        no="At matched local load the exponents still differ ({reason}): the depth-dependent "
           "pressure is not the whole story of the piles' β.",
        not_comparable="The exponents could not be compared ({reason})."))
    iso_dz = next((x for x in claims if x.claim_id == "iso_dz"), None)
    if c.verdict == "yes" and iso_dz is not None:
        # What the shared exponent means depends on whether the isotropic one is 1/2.
        sentences.append(says(
            iso_dz, yes="With the isotropic exponent at 1/2, the piles' departure from 1/2 "
                        "against 1/k comes from the depth-dependent load.",
            partly="",
            inconclusive="So the piles' departure from 1/2 is not an effect of gravity's "
                         "depth-dependent load: isotropic packings of the same size depart "
                         "from 1/2 about as much (finite size).",
            no="So the piles' departure from 1/2 is not an effect of gravity's depth-dependent "
               "load: isotropic packings of the same size, without gravity, depart from 1/2 as "
               "much (finite size: the Δz ∝ p^a row).",
            not_comparable="Without an isotropic exponent the cause of the piles' β is open."))
    numbers.update({"iso_overlap_exponent": fi.exponent, "iso_overlap_exponent_err":
                    fi.exponent_err})


def report(workdir: Path):
    """Figure 10's report: the claim records of :func:`claim_report` (a
    :class:`isostat.figures.claims.FigureReport`; the runner checks its paragraph against its table)."""
    return claim_report(workdir)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    n, samples = int(params["grains"]), int(params["seeds"])
    ks = np.unique(np.asarray(params["stiffnesses"], dtype=np.float64))
    # a sweep sample: one gravity packing per stiffness (each the library's estimate)
    sweep = total(gravity.estimated_resources(n, stiffness=float(k)) for k in ks)
    parts = [ResourceEstimate(sweep.bytes, sweep.seconds * samples),
             sweep]                                  # sample 0 again, in detail
    iso = params.get("isotropic")
    if iso:
        one = isotropic.estimated_resources(int(iso["grains"]))
        parts.append(ResourceEstimate(one.bytes, one.seconds * int(iso["samples"])))
    return total(parts)
