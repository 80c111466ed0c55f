"""Figure 10 — stiff grains make isostatic networks (paper §2.1, Figs. "packs" and
"degenerate", model §8).

Frictionless polydisperse disks under gravity on a flat floor, periodic sides
(:mod:`isostat.packing`), are stiffened quasi-statically from ``k = 1e2`` to
``1e8 w/d`` (:func:`~isostat.packing.stiffness_sweep`).  Measured: the excess
coordination ``Δz`` over the Maxwell count ``2 n - 1`` against the load ratio
``w/(k d) = 1/k`` and its scaling exponent (literature: 1/2, O'Hern et al.
2003); the fraction of exactly isostatic packings; the self-stress share
``|f^s|/|f|`` of the paper's superposition ``f = f^s + f^l``; the
susceptibility ``D`` to a unit floor shift; the 7-disk degenerate cluster; and
one packing's contact network at the softest and stiffest point.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 10
NAME = "stiffness"
TITLE = "Stiff grains make isostatic networks"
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

PRESETS = {
    "test": {"grains": 20, "stiffnesses": [1e2, 1e4, 1e6], "seeds": 2, "polydispersity": 0.1,
             "min_excess": 1.0},
    "quick": {"grains": 300, "stiffnesses": [float(10**x) for x in np.arange(2, 8.01, 0.5)],
              "seeds": 8, "polydispersity": 0.1, "min_excess": 1.0},
    "paper": {"grains": 500, "stiffnesses": [float(10**x) for x in np.arange(2, 8.01, 0.5)],
              "seeds": 16, "polydispersity": 0.1, "min_excess": 1.0},
    "large": {"grains": 2000, "stiffnesses": [float(10**x) for x in np.arange(2, 7.01, 0.5)],
              "seeds": 16, "polydispersity": 0.1, "min_excess": 1.0},
}

_SWEEP_FIELDS = ("excess_contacts", "excess_coordination", "contacts", "maxwell_count",
                 "rattlers", "self_stress_fraction", "susceptibility", "mean_overlap",
                 "weak_contacts", "max_force_residual", "converged", "stable", "steps")


def _network_arrays(packing, tag: str) -> dict:
    from isostat.packing import count_contacts, find_contacts

    c = find_contacts(packing)
    cc = count_contacts(packing, c)
    return {f"net_{tag}_pos": packing.positions, f"net_{tag}_diam": packing.diameters,
            f"net_{tag}_i": c.i, f"net_{tag}_j": c.j, f"net_{tag}_force": c.force,
            f"net_{tag}_rattler": cc.rattlers}


def _pebble(packing) -> dict:
    from isostat.packing import rigidity_of_packing

    try:
        res = rigidity_of_packing(packing)
    except Exception as exc:  # an optional cross-check; its failure is reported, not fatal
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    if res is None:
        return {"available": False, "reason": "isostat.rigidity not installed"}
    # the generic pebble game (what the caveat below describes) and the verdict itself,
    # from the exact rank with the floor's sideways translation declared
    return {"available": True, "n_redundant": int(res.generic.n_redundant),
            "floppy_modes": int(res.generic.floppy_modes),
            "exact_n_redundant": int(res.n_redundant), "exact_floppy_modes": int(res.floppy_modes),
            "exact_isostatic": bool(res.isostatic)}


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    from isostat.packing import (contact_framework, count_contacts, force_decomposition,
                                 generate_packing, relax_packing, self_stress_count,
                                 seven_disk_cluster, seven_disk_example, stiffness_sweep,
                                 degenerate_outer_radius, find_contacts,
                                 fit_excess_scaling)
    from isostat.reproduce import save_data

    n = int(params["grains"])
    ks = np.unique(np.asarray(params["stiffnesses"], dtype=np.float64))
    seeds = list(range(int(params["seeds"])))
    poly = float(params["polydispersity"])
    t0 = time.perf_counter()
    sweep = stiffness_sweep(n, ks, seeds=seeds, polydispersity=poly, susceptibility=True,
                            min_excess=params["min_excess"])
    t_sweep = time.perf_counter() - t0
    log(f"    sweep: {len(seeds)} seeds x {len(ks)} stiffnesses, N = {n}, {t_sweep:.1f} s")
    arrays: dict = {"stiffness": ks}
    for name in _SWEEP_FIELDS:
        col = sweep.column(name).reshape(len(seeds), len(ks))  # seed-major, k ascending
        arrays[name] = col
    meta: dict = {**params, "sweep_seconds": t_sweep}
    fit = sweep.fit
    meta["fit"] = None if fit is None else {
        "exponent": fit.exponent, "exponent_err": fit.exponent_err,
        "prefactor": fit.prefactor, "window": [float(fit.load_ratios.min()),
                                               float(fit.load_ratios.max())],
        "points": int(len(fit.load_ratios)), "literature": fit.literature_exponent}
    try:
        fo = fit_excess_scaling(sweep, min_excess=params["min_excess"], control="mean_overlap")
        meta["fit_overlap"] = {"exponent": fo.exponent, "exponent_err": fo.exponent_err,
                               "window": [float(fo.load_ratios.min()),
                                          float(fo.load_ratios.max())]}
    except ValueError:
        meta["fit_overlap"] = None

    # seed 0 again, packing by packing (the sweep keeps only numbers): superposition
    # parts, the dense self-stress count, the contact networks to draw
    t1 = time.perf_counter()
    load_norm, self_norm, svd_count, excess0 = [], [], [], []
    probe = []  # (k, factor, slope of ln|f^s|, slope of ln|f^l|) on unchanged contact sets
    svd_at = set(np.linspace(0, len(ks) - 1, min(SVD_POINTS, len(ks))).round().astype(int))
    pack = None
    for idx, k in enumerate(ks):
        pack = (generate_packing(n, stiffness=k, polydispersity=poly, seed=seeds[0])
                if pack is None else relax_packing(pack, k))
        dec = force_decomposition(pack, scales=[1.0])
        neg = dec.self_part < 0
        if dec.self_stress_fraction > ROUNDING_SHARE and neg.any():
            # stay below the factor at which the fixed network would need tension
            lam_k = float(np.min(dec.load_part[neg] / -dec.self_part[neg]))
            factor = min(PROBE_FACTOR, 1.0 + 0.5 * (lam_k - 1.0))
            stiffer = relax_packing(pack, factor * k) if factor > 1 + PROBE_MIN_STEP else None
            c0 = find_contacts(pack)
            c1 = find_contacts(stiffer) if stiffer is not None else None
            if (c1 is not None and np.array_equal(c0.i, c1.i) and np.array_equal(c0.j, c1.j)
                    and stiffer.converged):
                d1 = force_decomposition(stiffer, scales=[1.0])
                rs = np.linalg.norm(d1.self_part) / np.linalg.norm(dec.self_part)
                rl = np.linalg.norm(d1.load_part) / np.linalg.norm(dec.load_part)
                if rs > 0 and rl > 0:
                    # d ln|f^s| / d ln k and d ln|f^l| / d ln k over the step
                    probe.append((float(k), factor, math.log(rs) / math.log(factor),
                                  math.log(rl) / math.log(factor)))
        load_norm.append(float(np.linalg.norm(dec.load_part)))
        self_norm.append(float(np.linalg.norm(dec.self_part)))
        excess0.append(count_contacts(pack).excess_contacts)
        svd_count.append(self_stress_count(contact_framework(pack))
                         if n <= SVD_MAX_GRAINS and idx in svd_at else -1)
        if k == ks[0]:
            arrays.update(_network_arrays(pack, "soft"))
            scan = force_decomposition(pack)
            arrays["scan_scales"] = scan.scales
            arrays["scan_min_force"] = scan.min_force
            arrays["scan_tensile"] = scan.tensile
            arrays["scan_self_norm"] = scan.self_norm
            arrays["scan_load_norm"] = scan.load_norm
            neg = scan.self_part < 0
            # f(λ) = f^l + λ f^s turns tensile on bar b at λ = f^l_b / (-f^s_b)
            meta["lambda_star"] = (float(np.min(scan.load_part[neg] / -scan.self_part[neg]))
                                   if neg.any() and dec.self_stress_fraction > ROUNDING_SHARE
                                   else None)
            meta["pebble_soft"] = _pebble(pack)
    arrays.update(_network_arrays(pack, "stiff"))
    meta["pebble_stiff"] = _pebble(pack)
    meta["width"] = pack.width
    arrays["ex_load_norm"] = np.array(load_norm)
    arrays["ex_self_norm"] = np.array(self_norm)
    arrays["ex_svd_self_stresses"] = np.array(svd_count)
    arrays["ex_excess"] = np.array(excess0)
    arrays["probe"] = np.array(probe, dtype=np.float64).reshape(-1, 4)
    meta["probe_factor"] = PROBE_FACTOR
    log(f"    seed-0 packings re-analysed in {time.perf_counter() - t1:.1f} s")

    # the degenerate 7-disk cluster of Fig. "degenerate"
    recs = seven_disk_example(SEVEN_DETUNINGS, stiffness=SEVEN_STIFFNESS)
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
                             for r in seven_disk_example(SEVEN_SMALL, stiffness=SEVEN_STIFFER,
                                                        force_tol=SEVEN_STIFFER_TOL)]
    meta["seven_stiffer_k"] = SEVEN_STIFFER
    meta["seven_tuned_radius"] = r_star
    meta["seconds"] = time.perf_counter() - t0
    save_data(workdir, arrays, meta)


# ----------------------------------------------------------------------------- analysis

def _analyse(a: dict, m: dict) -> dict:
    ks = a["stiffness"]
    ex = a["excess_contacts"]
    dz = a["excess_coordination"]
    ns = ex.shape[0]
    iso = ex == 0
    share = a["self_stress_fraction"]
    D = a["susceptibility"]
    logD = np.log(D)
    out = {"ks": ks, "n_seeds": ns,
           "dz_mean": dz.mean(axis=0),
           "dz_sem": dz.std(axis=0, ddof=1) / math.sqrt(ns) if ns > 1 else np.zeros(len(ks)),
           "iso_frac": iso.mean(axis=0), "share_mean": share.mean(axis=0),
           "share_sem": share.std(axis=0, ddof=1) / math.sqrt(ns) if ns > 1
           else np.zeros(len(ks)),
           "logD_mean": logD.mean(axis=0),
           "logD_sem": logD.std(axis=0, ddof=1) / math.sqrt(ns) if ns > 1
           else np.zeros(len(ks)),
           "D_median": np.median(D, axis=0)}
    # D growth from the softest to the stiffest point, per seed (paired)
    dl = logD[:, -1] - logD[:, 0]
    out["logD_growth"] = float(dl.mean())
    out["logD_growth_err"] = float(dl.std(ddof=1) / math.sqrt(ns)) if ns > 1 else math.nan
    out["D_grew"] = int((dl > 0).sum())
    # isostatic count <=> no self-stress (independent: counting vs the force split)
    out["iso_without_ss"] = int((iso & (share < ROUNDING_SHARE)).sum())
    out["iso_points"] = int(iso.sum())
    out["hyper_with_ss"] = int((~iso & (share >= ROUNDING_SHARE)).sum())
    out["hyper_points"] = int((~iso).sum())
    return out


def _split_exponents(a: dict, m: dict, n_boot: int = 500) -> list:
    """The fit of ``Δz ∝ (1/k)^β`` redone on the soft and the stiff half of its window
    (same estimator as :func:`isostat.packing.fit_excess_scaling`: least squares on the
    seed means, bootstrap over seeds), to show whether the exponent drifts."""
    ks = a["stiffness"]
    dz = a["excess_coordination"]
    use = np.nonzero(a["excess_contacts"].mean(axis=0) >= m["min_excess"])[0]
    if len(use) < 6 or dz.shape[0] < 2:
        return []
    half = len(use) // 2
    rng = np.random.default_rng(0)
    out = []
    for name, idx in (("soft", use[:half]), ("stiff", use[-half:])):
        x = np.log(1.0 / ks[idx])
        d = dz[:, idx]
        beta = np.polyfit(x, np.log(d.mean(axis=0)), 1)[0]
        boots = []
        for _ in range(n_boot):
            mb = d[rng.integers(0, d.shape[0], d.shape[0])].mean(axis=0)
            if np.all(mb > 0):
                boots.append(np.polyfit(x, np.log(mb), 1)[0])
        err = float(np.std(boots, ddof=1)) if len(boots) > 1 else math.nan
        out.append((name, float(beta), err, float(1 / ks[idx].max()), float(1 / ks[idx].min())))
    return out


def _exponent_disagreement(dev: float, split: list) -> str:
    text = f"no over the whole window: {dev:.1f}σ from 1/2 (bootstrap error only)"
    for name, b, e, _, _ in split:
        if abs(b - 0.5) <= 2 * e:
            text += f"; the {name} half ({b:.2f} ± {e:.2f}) does agree"
    return (text + ". A gravity pile is not a uniformly compressed jammed packing (the "
            "overlaps grow with depth, so 1/k is not the local p/k), and at the stiff end "
            "only a few excess contacts per packing remain, so Δz falls in finite-size steps")


def plot(workdir: Path) -> Path:
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    s = _analyse(a, m)
    ks = s["ks"]
    x = 1.0 / ks
    plt = pyplot()
    fig = plt.figure(figsize=(20, 9.6))
    gs = fig.add_gridspec(2, 4)
    ax = [fig.add_subplot(gs[0, c]) for c in range(4)]
    bx = [fig.add_subplot(gs[1, c]) for c in range(4)]

    # (a) Δz versus w/(k d)
    p = ax[0]
    pos = s["dz_mean"] > 0
    for row in a["excess_coordination"]:
        ok = row > 0
        p.plot(x[ok], row[ok], ".", color="0.7", ms=4, zorder=1)
    p.errorbar(x[pos], s["dz_mean"][pos], yerr=s["dz_sem"][pos], fmt="o", capsize=2,
               color="C0", label=rf"seed mean ({s['n_seeds']} packings, N = {m['grains']})")
    fit = m["fit"]
    if fit is not None:
        g = np.geomspace(fit["window"][0], fit["window"][1], 30)
        p.plot(g, fit["prefactor"] * g ** fit["exponent"], "C3-",
               label=rf"fit $\Delta z\propto(w/kd)^{{{fit['exponent']:.2f}\pm"
                     rf"{fit['exponent_err']:.2f}}}$")
        g2 = np.geomspace(x.min(), x.max(), 30)
        ref = fit["prefactor"] * fit["window"][1] ** (fit["exponent"] - 0.5)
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
    p.semilogx(ks, s["iso_frac"], "o-", color="C2")
    p.set_ylim(-0.03, 1.03)
    p.set_xlabel(r"stiffness $k$ ($w/d$)")
    p.set_ylabel(r"fraction of packings with $m = 2n-1$ (isostatic)")
    p.set_title("(b) exactly isostatic packings")

    # (c) self-stress share
    p = ax[2]
    floor = ROUNDING_SHARE * 1e-3
    for row in a["self_stress_fraction"]:
        p.plot(ks, np.maximum(row, floor), "-", color="0.75", lw=0.7, zorder=1)
    p.plot(ks, np.maximum(s["share_mean"], floor), "o-", color="C1",
           label=r"seed mean $|f^s|/|f|$")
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
    p.set_title(rf"(d) $f = f^l + \lambda f^s$ on seed 0's $k$ = {ks[0]:.0e} network")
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
               fmt="o-", color="C4", capsize=2, label=r"geometric mean $e^{\langle\ln D\rangle}$")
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
        for g in range(len(P)):
            for sh in (-W, 0.0, W):
                if -0.6 < P[g, 0] + sh < W + 0.6:
                    p.add_patch(Circle((P[g, 0] + sh, P[g, 1]), dm[g] / 2, lw=0.3,
                                       fc="#f6e3b4" if rat[g] else "0.93", ec="0.6"))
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
        p.set_title(f"({'g' if tag == 'soft' else 'h'}) seed 0 at k = {k:.0e} w/d: "
                    f"{cnt} excess contacts{extra}", fontsize=10)
        p.grid(False)
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    s = _analyse(a, m)
    ks = s["ks"]
    ns = s["n_seeds"]
    N = m["grains"]
    rows = []
    numbers: dict = {}

    # 1. isostaticity as k grows
    iso_top = int(round(s["iso_frac"][-1] * ns))
    ex = a["excess_contacts"]
    conv = bool(np.all(a["converged"])) and bool(np.all(a["stable"]))
    # the stiffness from which on every packing is isostatic
    tail = np.nonzero(s["iso_frac"] < 1.0)[0]
    start = 0 if len(tail) == 0 else int(tail[-1]) + 1
    first_all = float(ks[start]) if start < len(ks) else math.nan
    claim_ok = s["iso_frac"][-1] == 1.0 and s["dz_mean"][0] > s["dz_mean"][-1]
    rows.append(ClaimRow(
        "The contact network becomes (exactly) isostatic as the stiffness-to-load ratio "
        "grows: excess contacts -> 0",
        f"mean excess contacts {ex[:, 0].mean():.1f} at k = {ks[0]:.0e} -> "
        f"{ex[:, -1].mean():.2f} at k = {ks[-1]:.0e} w/d; {iso_top}/{ns} packings exactly "
        f"isostatic (m = 2n - 1) at the stiffest point"
        + (f", all from k = {first_all:.0e} on" if math.isfinite(first_all) else "")
        + f" (N = {N}; {'all' if conv else 'NOT all'} packings converged to 1e-6 w and stable)",
        "yes" if claim_ok and conv else
        ("partly: not every packing is isostatic at the stiffest point" if
         s["iso_frac"][-1] > 0.5 else "no")))
    numbers.update({"iso_fraction_stiffest": float(s["iso_frac"][-1]),
                    "mean_excess_softest": float(ex[:, 0].mean()),
                    "mean_excess_stiffest": float(ex[:, -1].mean()),
                    "dz_softest": float(s["dz_mean"][0])})

    # 2. exponent
    fit = m["fit"]
    if fit is None:
        rows.append(ClaimRow(
            "Excess coordination Δz ~ (w/kd)^1/2 (harmonic contacts, O'Hern et al. 2003; "
            "not a claim of the paper)",
            f"no fit: fewer than 3 stiffnesses with mean excess >= {m['min_excess']} "
            f"(N = {N}, {len(ks)} stiffnesses)", "n/a at this size (see quick/paper preset)"))
    else:
        err = fit["exponent_err"]
        dev = abs(fit["exponent"] - 0.5) / err if err and math.isfinite(err) else math.nan
        split = _split_exponents(a, m)
        split_text = "".join(f"; {nm} half {lo:.0e}..{hi:.0e}: {fmt_pm(b, e)}"
                             for nm, b, e, lo, hi in split)
        for nm, b, e, _, _ in split:
            numbers[f"exponent_{nm}_half"] = b
            numbers[f"exponent_{nm}_half_err"] = e
        fo = m.get("fit_overlap")
        ov_text = (f"; against the mean overlap <δ>/d: "
                   f"{fmt_pm(fo['exponent'], fo['exponent_err'])}"
                   if fo else "")
        rows.append(ClaimRow(
            "Excess coordination Δz ~ (w/kd)^1/2 (harmonic contacts, O'Hern et al. 2003; "
            "not a claim of the paper, which predicts only Δz -> 0)",
            f"Δz ~ (w/kd)^{fmt_pm(fit['exponent'], err)} (bootstrap over {ns} seeds), fit "
            f"window w/kd = {fit['window'][0]:.0e}..{fit['window'][1]:.0e} ({fit['points']} "
            f"stiffnesses with mean excess >= {m['min_excess']:g}){split_text}{ov_text}",
            "yes (within 2σ)" if dev <= 2 else _exponent_disagreement(dev, split)))
        numbers.update({"exponent": fit["exponent"], "exponent_err": err,
                        "exponent_deviation_sigma": dev})
        if fo:
            numbers.update({"exponent_overlap": fo["exponent"],
                            "exponent_overlap_err": fo["exponent_err"]})

    # 3. superposition
    ln, sn, exs = a["ex_load_norm"], a["ex_self_norm"], a["ex_excess"]
    lam = m.get("lambda_star")
    probe = a["probe"]
    share_iso = float(np.max(a["self_stress_fraction"][ex == 0], initial=0.0))
    if len(probe):
        rs, rl = probe[:, 2], probe[:, 3]
        probe_text = (f"seed 0, k -> λk (λ = {probe[:, 1].min():.4g}..{probe[:, 1].max():.3g}, "
                      f"below the first tension) on an unchanged contact set at {len(probe)} "
                      f"hyperstatic k ({probe[0, 0]:.0e}..{probe[-1, 0]:.0e}): d ln|f^s|/d ln k "
                      f"= {rs.mean():.3f} (range {rs.min():.3f}..{rs.max():.3f}; predicted 1), "
                      f"d ln|f^l|/d ln k = {rl.mean():.4f} (range {rl.min():.4f}..{rl.max():.4f}; "
                      f"predicted 0)")
        last = (f"; at the stiffest probe (k = {probe[-1, 0]:.0e}): {rs[-1]:.3f} and "
                f"{rl[-1]:.4f}")
        probe_text += last
        probe_ok = ("exact" if np.all(np.abs(rs - 1) < 0.1) and np.all(np.abs(rl) < 0.1) else
                    "approx" if abs(rs.mean() - 1) < 0.15 and abs(rl.mean()) < 0.15 else
                    "off")
        numbers.update({"probe_self_slope": float(rs.mean()),
                        "probe_load_slope": float(rl.mean()),
                        "probe_points": float(len(probe))})
    else:
        probe_text = ("no seed-0 hyperstatic packing kept its contact set under a small "
                      "stiffening (fixed-network probe not possible)")
        probe_ok = None
    scan_text = (f"the self-stress of the k = {ks[0]:.0e} packing (|f^s|/|f^l| = "
                 f"{sn[0] / ln[0]:.2f}), scaled with k at fixed mismatches, needs a tensile "
                 f"bar from λ* = {lam:.3g} on (k = {lam * ks[0]:.2g} w/d)"
                 if lam else "the softest seed-0 packing has no self-stress to scale")
    rows.append(ClaimRow(
        "f = f^s + f^l: self-stresses scale with k (∝ k ε), load stresses do not; so at "
        "large k self-stresses would need tension and must vanish",
        f"{probe_text}; {scan_text}; the real packings shed contacts instead: |f^s|/|f| "
        f"{s['share_mean'][0]:.2f} at k = {ks[0]:.0e} -> max {share_iso:.1e} over all "
        f"isostatic packings",
        ("yes" if probe_ok == "exact" and share_iso < ROUNDING_SHARE and
         (lam is None or lam > 1) else
         "yes, approximately: the fixed-geometry argument ignores that a stiffened packing "
         "also changes shape (overlaps shrink by (1 - 1/λ)), a geometric nonlinearity; the "
         "stiffest probe is the closest to the prediction" if probe_ok == "approx" else
         "partly: " + ("no fixed-network probe at this size" if probe_ok is None else
                       "probe slopes off the linear prediction (see measurement)"))))
    numbers.update({"self_share_softest": float(s["share_mean"][0]),
                    "self_share_max_isostatic": share_iso})
    if lam:
        numbers["lambda_star"] = float(lam)

    # 3b. counting vs self-stress (two independent definitions of isostatic)
    svd = a["ex_svd_self_stresses"]
    svd_ok = bool(np.all(svd[svd >= 0] == exs[svd >= 0])) if np.any(svd >= 0) else None
    svd_n = int((svd >= 0).sum())
    peb = m.get("pebble_stiff", {})
    peb_text = (f"; pebble game on the stiffest seed-0 network: {peb['n_redundant']} redundant, "
                f"{peb['floppy_modes']} floppy" if peb.get("available") else
                f"; pebble game not run ({peb.get('reason', 'n/a')})")
    same = bool(np.array_equal(exs, ex[0]))
    peb_text += ("; the seed-0 re-run reproduces the sweep's contact counts" if same else
                 "; NOTE: the seed-0 re-run does NOT reproduce the sweep's contact counts "
                 f"({exs.tolist()} vs {ex[0].tolist()})")
    rows.append(ClaimRow(
        "(method) isostatic by count (m = 2n - 1) <=> no self-stress",
        f"{s['iso_without_ss']}/{s['iso_points']} counted-isostatic packings have "
        f"|f^s|/|f| < {ROUNDING_SHARE:g}, {s['hyper_with_ss']}/{s['hyper_points']} hyperstatic "
        f"ones have a resolved self-stress; dense SVD self-stress count = excess contacts for "
        + (f"every checked seed-0 packing ({svd_n} stiffnesses)" if svd_ok else
           ("NOT every seed-0 packing" if svd_ok is False
            else f"— (skipped, N > {SVD_MAX_GRAINS})"))
        + peb_text,
        "yes" if s["iso_without_ss"] == s["iso_points"] and svd_ok is not False and same
        else "partly"))

    # 4. seven disks
    seven = m["seven"]
    by = {r["detuning"]: r for r in seven}
    tuned = by.get(0.0)
    big, small = by.get(1e-3), by.get(-1e-3)

    def _open(r):
        parts = [f"centre-{g + 1}" for g in r["open_central"]]
        parts += [f"{u + 1}-{v + 1}" for u, v in r["open_ring"]]
        return ", ".join(parts) or "none"

    weak = [r for r in seven if 0 < abs(r["detuning"]) < 1e-3]
    kr = m["seven_stiffness"] * m["seven_tuned_radius"]
    weak_text = "".join(f"; {r['detuning']:+.0e} (k r* |δ| = {kr * abs(r['detuning']):.2g} w): "
                        f"{r['contacts']} contacts, open {_open(r)}" for r in weak)
    stiffer = m.get("seven_stiffer", [])
    kr2 = m.get("seven_stiffer_k", math.nan) * m["seven_tuned_radius"]
    weak_text += "".join(f"; at k = {m['seven_stiffer_k']:.0e}: {r['detuning']:+.0e} (k r* |δ| "
                         f"= {kr2 * abs(r['detuning']):.2g} w): {r['contacts']} contacts, open "
                         f"{_open(r)}" for r in stiffer)
    ok7 = bool(tuned and tuned["contacts"] == 12 and big and small and big["contacts"] == 11
               and small["contacts"] == 11 and big["open_central"] and not big["open_ring"]
               and small["open_ring"] and not small["open_central"])
    closed_small = [r for r in weak if r["contacts"] == 12]
    opened_stiff = [r for r in stiffer if r["contacts"] == 11]
    rows.append(ClaimRow(
        "7 disks: 12 contacts (overconstrained) only for one tuned radius; a slightly larger "
        "disk opens a contact with the centre, a slightly smaller one a ring contact",
        f"tuned (disk 2, r* = {m['seven_tuned_radius']:.6f}): {tuned['contacts']} contacts; "
        f"r*(1+1e-3): {big['contacts']} contacts, open {_open(big)}; r*(1-1e-3): "
        f"{small['contacts']} contacts, open {_open(small)} (k = {m['seven_stiffness']:.0e} w/d, "
        f"trap load 1 w per unit distance){weak_text}; "
        f"{'all' if all(r['converged'] for r in seven + stiffer) else 'NOT all'} converged",
        ("yes" if ok7 else "no (see measurement)")
        + ("; at finite k a window of radii |δ| ≲ f/(k r*) stays overconstrained (f: the "
           "contact forces, a few w here; the compression absorbs the mismatch), and it "
           "shrinks when k grows"
           if ok7 and closed_small and opened_stiff else "")))

    # 5. susceptibility
    g, ge = s["logD_growth"], s["logD_growth_err"]
    sig = g / ge if ge and math.isfinite(ge) else math.nan
    rows.append(ClaimRow(
        "Isostatic networks are very sensitive to perturbation (§3): D grows as the network "
        "approaches isostaticity",
        f"geometric-mean D = {math.exp(s['logD_mean'][0]):.3g} at k = {ks[0]:.0e} -> "
        f"{math.exp(s['logD_mean'][-1]):.3g} at k = {ks[-1]:.0e}; paired <ln D(k_max) - "
        f"ln D(k_min)> = {fmt_pm(g, ge)}; D grew in {s['D_grew']}/{ns} packings; median D "
        f"{s['D_median'][0]:.3g} -> {s['D_median'][-1]:.3g}",
        "yes" if sig > 2 and s["D_grew"] > ns / 2 else
        ("partly: growth in most packings but broad, seed-dependent D (which floor contact "
         "is shifted matters)" if g > 0 else "no")))
    numbers.update({"logD_growth": g, "logD_growth_err": ge,
                    "D_geomean_softest": float(math.exp(s["logD_mean"][0])),
                    "D_geomean_stiffest": float(math.exp(s["logD_mean"][-1]))})

    mean_ex = ex.mean(axis=0)
    monotone = bool(np.all(np.diff(mean_ex) <= 0))
    all_iso_ss = s["iso_without_ss"] == s["iso_points"]
    para = (
        f"Each of {ns} packings of N = {N} frictionless disks (polydispersity "
        f"{100 * m['polydispersity']:.0f} %) is deposited under gravity at k = {ks[0]:.0e} w/d "
        f"and stiffened quasi-statically to k = {ks[-1]:.0e} w/d, relaxed at every step to "
        "max|F| <= 1e-6 w and checked to be a local energy minimum. The Maxwell count is "
        "2n - 1 for the n non-rattler grains, not 2n: with periodic sides and a frictionless "
        "flat floor (all floor contacts are vertical bars) a uniform sideways translation is "
        "always a zero mode that no contact can remove. The seed-mean number of excess "
        f"contacts falls {'monotonically' if monotone else 'non-monotonically'} with "
        f"stiffness, from {mean_ex[0]:.1f} to {mean_ex[-1]:.2f}; at the stiffest point "
        f"{iso_top}/{ns} packings are exactly isostatic. As an independent check, "
        + ("every" if all_iso_ss else "NOT every")
        + " counted-isostatic network carries no self-stress (|f^s|/|f| at rounding level)"
        + (", and the dense SVD of the equilibrium matrix finds exactly as many self-stresses "
           f"as excess contacts in the {svd_n} seed-0 packings checked" if svd_ok else "")
        + ". This is the paper's mechanism made visible: in f = f^s + f^l the load part is "
        "set by geometry and weights and the self-stress part is ∝ k ε (checked by stiffening "
        "a packing slightly without changing its contacts, see the table; across the sweep "
        "|f^l| does change, because the network itself changes). A self-stress has both "
        "signs, so at fixed mismatches it would need tensile contacts beyond a finite "
        "stiffness factor λ*; the compression-only packing instead opens contacts until no "
        "self-stress is left. "
    )
    if fit is not None:
        para += (
            f"Over the fit window Δz ~ (w/kd)^{fit['exponent']:.2f}±{fit['exponent_err']:.2f}"
            + "".join(f", {nm} half {b:.2f}±{e:.2f}" for nm, b, e, _, _ in split)
            + "; the comparison with jamming's 1/2 (an isotropically compressed packing, "
            "not the paper's claim) is indicative only: under gravity the overlap grows with "
            "depth, so 1/k is a global, not a local, load ratio, and with a few hundred "
            "grains the last excess contacts disappear in steps. ")
    para += (
        "The 7-disk cluster "
        + ("reproduces" if ok7 else "does not fully reproduce")
        + " Fig. \"degenerate\": at the tuned radius all 12 contacts close; a disk 0.1 % "
        "larger loses a contact with the centre, one 0.1 % smaller a ring contact; at finite "
        "k a mismatch small against f/k is absorbed by the compression, so the contacts "
        "open only once k r |δ| exceeds the contact forces f (see the table). The "
        "susceptibility D to a unit floor shift is broad from packing to packing (it "
        "depends on which floor contact is pushed and on the path of the force chain), so "
        "we report its geometric "
        "mean and the paired per-packing growth. Caveat on cross-checks: the pebble game "
        "counts generic rigidity and cannot see that all floor bars are parallel, so for an "
        "isostatic packing it reports 0 redundant bonds and 1 floppy mode (the translation) "
        "and for e excess contacts only e - 1 redundant bonds; the package's verdict "
        "(rigidity_of_packing) uses the exact rank with that translation declared as a zero "
        "mode, and gives e redundant bonds and no floppy mode"
    )
    ps = m.get("pebble_soft", {})
    if ps.get("available"):
        para += (f" (softest seed-0 packing: {int(exs[0])} excess contacts, "
                 f"{ps['n_redundant']} redundant bonds, {ps['floppy_modes']} floppy modes)")
    para += "; the self-stress numbers above come from the actual (non-generic) geometry."
    numbers = {k_: float(v) for k_, v in numbers.items()
               if v is not None and math.isfinite(float(v))}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
