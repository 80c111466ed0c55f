"""Figure 8 — pantographs: lever mechanisms that amplify displacements (paper Fig. "pantograph").

Panels: (a) the smallest factor-2 mechanism (bond B stretched by ε moves site A by
``δy = 2ε``, exact arithmetic) and (b) the same network with one redundant bond between A and
the site below it (elastic solve: A barely moves, the pantograph is stressed); (c, d) the same
for the smallest mechanism in which A moves purely vertically; (e) the distribution of the
row amplification factors ``a_h`` in generated networks; (f) the growth ``<log10 N_h>`` of the
displacement front that they produce; (g) the density of factor-2 pantographs per bond
versus system size.
"""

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
from isostat.lattice.exact import displacements
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.network import network_from_config
from isostat.lattice.pantograph import (AmplificationTask, PantographDensityTask,
                                        amplification_statistics, blocked_pantograph_demo,
                                        mechanism_sites)
from isostat.lattice.perturbation import BondStretch
from isostat.stats import bootstrap, mean_sem

NUMBER = 8
NAME = "pantographs"
TITLE = "Pantographs: factor-2 levers, blocked by one redundant bond, and their density"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 10"
#: Weight increment for the linear stress response Δf_B / Δw_A (forces are linear in weights).
DELTA_W = 2.0**-10
#: A free-versus-blocked ratio |δy_A(blocked) / δy_A(free)| below this counts as "blocked".
BLOCKED_RATIO = 0.5

PRESETS = {
    "test": {"sparse_solver": False, "amp_width": 60, "amp_height": 30, "amp_samples": 20,
             "density_sizes": [12, 16], "density_samples": 2, "max_height": 4, "seed": 8},
    "quick": {"sparse_solver": True, "amp_width": 400, "amp_height": 200, "amp_samples": 400,
              "density_sizes": [20, 40], "density_samples": 4, "max_height": 4, "seed": 8},
    "paper": {"sparse_solver": True, "amp_width": 2000, "amp_height": 1000, "amp_samples": 400,
              "density_sizes": [20, 40, 80], "density_samples": 10, "max_height": 4, "seed": 8},
    "large": {"sparse_solver": True, "amp_width": 4000, "amp_height": 2000, "amp_samples": 1000,
              "density_sizes": [20, 40, 80], "density_samples": 40, "max_height": 4, "seed": 8},
}
_DEMOS = (("min", False), ("vert", True))


# --------------------------------------------------------------------------- compute


def _demo(vertical: bool, sparse: bool) -> tuple[dict, dict]:
    """Arrays for drawing one free/blocked pantograph and its scalars."""
    demo = blocked_pantograph_demo(vertical=vertical, use_solve_elastic=sparse)
    emb = demo.embedded
    net = emb.network
    mech = emb.mechanism
    W, H = net.width, net.height
    ia, ra = emb.site
    exact = displacements(net, BondStretch(mech.bond_i, mech.bond_r, mech.bond_kind, 1.0),
                          method="rational")
    sites = mechanism_sites(net, exact.X, exact.dy, (ra, ia), mech.bond_r)
    idx = {r * W + i for r, i in sites}
    b = net.bond_arrays()
    highlight = np.array([(u in idx) and (lo in idx or k == emb.bond)
                          for k, (u, lo) in enumerate(zip(b.upper, b.lower))], dtype=bool)
    bb = demo.blocked_network.bond_arrays()
    sB = mech.bond_r * W + mech.bond_i
    kB = int(np.flatnonzero((bb.upper == sB) & (bb.kind == mech.bond_kind))[0])
    bi, br = demo.blocking_site
    red = np.flatnonzero(bb.upper == br * W + bi)
    present = net.has_bond()[br, bi]
    redundant = int(red[np.flatnonzero(~present[bb.kind[red]])[0]])
    # Converse (paper's caption): a load at A changes f_B by δy_A per unit load.  Forces are
    # linear in the weights for a fixed configuration, so one small increment gives the
    # response of every bond exactly up to rounding.
    w2 = np.array(net.weights)
    w2[ra, ia] += DELTA_W
    response = (network_from_config(net.config, weights=w2).forces - net.forces) / DELTA_W
    dfB = float(response[mech.bond_r, mech.bond_i, mech.bond_kind])
    present_all = net.has_bond()
    after_unit = (net.forces + response)[present_all]     # one extra grain weight on A
    free_field = np.stack([exact.dx, exact.dy], axis=-1)
    arrays = {"pos": net.lattice.positions(), "upper": b.upper, "unit": b.unit,
              "highlight": highlight, "field": free_field, "elastic_field": demo.free_field,
              "blk_upper": bb.upper, "blk_unit": bb.unit, "blk_df": demo.blocked_force_change,
              "blk_field": demo.blocked_field}
    meta = {**demo.summary(),
            "width": W, "height": H, "site_A": [int(ia), int(ra)], "stretched": int(emb.bond),
            "blk_stretched": kB, "redundant": redundant, "mechanism_size": len(sites),
            "bond_height": int(ra - mech.bond_r), "exact_dx_A": float(exact.dx[ra, ia]),
            "response_dfB_per_w": dfB, "unit_load_min_force": float(after_unit.min()),
            "min_force": float(net.forces[present_all].min()), "embed_attempts": emb.attempts,
            "isolated": bool(emb.isolated)}
    return arrays, meta


#: Samples per checkpoint block of this figure's ensembles: their samples take milliseconds,
#: and with the engine's default (about 64 blocks a run) writing checkpoints would cost more
#: than computing.  Any block size gives the same bits; a kill loses at most one block.
CHECKPOINT_BLOCK = 32


def _checkpoint_options():
    """The command's options (``with engine(...)``) with the fixed checkpoint block size."""
    return replace(current_options(), block_size=CHECKPOINT_BLOCK)


#: Bootstrap replicates of the histogram's error bars (drawn only: ~7 % on the bar length).
HIST_BOOT = 100
#: Bins per unit of log2 a_h in the histogram of panel (e).
HIST_BINS_PER_OCTAVE = 8
#: |Δf_B / Δw_A| equals 2 up to the rounding of one top-down stress solve.
RESPONSE_TOL = 1e-9


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    t0 = time.perf_counter()
    seed = params["seed"]
    arrays, meta = {}, {**params}
    for prefix, vertical in _DEMOS:
        arr, m = _demo(vertical, params["sparse_solver"])
        arrays.update({f"{prefix}_{k}": v for k, v in arr.items()})
        meta[prefix] = m
        log(f"    {'vertical' if vertical else 'minimal'} pantograph: δy_A = {m['exact_dy_A']:g}, "
            f"blocked {m['blocked_dy_A']:.3g}")
    st = amplification_statistics(params["amp_width"], params["amp_height"],
                                  params["amp_samples"], seed,
                                  resume_dir=workdir / "runs" / "amplification",
                                  options=_checkpoint_options())
    arrays["amp_log2_factor"] = st.log2_factor
    arrays["amp_mean_log10_front"] = st.mean_log10_front
    arrays["amp_mean_log10_front_se"] = st.mean_log10_front_se
    arrays["amp_mean_log10_cutoff"] = st.mean_log10_cutoff
    f = st.log2_factor
    lo, hi = (np.floor(f.min()) - 0.5, np.ceil(f.max()) + 0.5) if f.size else (-1.0, 1.0)
    edges = np.arange(lo, hi + 0.5 / HIST_BINS_PER_OCTAVE, 1.0 / HIST_BINS_PER_OCTAVE)
    per_sample = np.array([np.histogram(a, edges)[0] for a in st.per_sample_factors])
    width = edges[1] - edges[0]
    # density of log2 a_h over the pooled steps; error: realisations resampled
    dens = bootstrap(lambda c: c.sum(axis=0) / max(c.sum(), 1) / width, per_sample,
                     n_boot=HIST_BOOT, seed=seed)
    arrays["amp_hist_edges"] = edges
    arrays["amp_hist_density"] = np.asarray(dens.value)
    arrays["amp_hist_err"] = np.asarray(dens.err)
    meta["amp"] = st.summary()
    meta["amp"]["lyapunov_log10_se"] = st.lyapunov_log10_se
    log(f"    amplification factors: <log10 a> = {st.lyapunov_log10:.4f} per row")
    fractions, sizes_hist, heights_hist = [], None, None
    for L in params["density_sizes"]:
        res = run_ensemble(PantographDensityTask(L, params["max_height"]),
                           params["density_samples"], seed,
                           resume_dir=workdir / "runs" / f"density_L{L}")
        fractions.append(res.data["fraction"])
        sizes_hist = res.data["mechanism_sizes"] + (0 if sizes_hist is None else sizes_hist)
        heights_hist = res.data["heights"] + (0 if heights_hist is None else heights_hist)
        log(f"    L = {L}: {100 * np.mean(res.data['fraction']):.2f}% of bonds drive a "
            f"factor-2 pantograph")
    arrays["density_fraction"] = np.array(fractions)           # (n_sizes, samples)
    arrays["density_mech_size_counts"] = np.asarray(sizes_hist, dtype=np.int64)
    arrays["density_height_counts"] = np.asarray(heights_hist, dtype=np.int64)
    meta["seconds"] = time.perf_counter() - t0
    save_data(workdir, arrays, meta)


def _density(a):
    """Mean and standard error over networks of the pantograph share, per size."""
    rows = [mean_sem(fr) for fr in a["density_fraction"]]
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def _mechanism_sizes(a):
    c = a["density_mech_size_counts"]
    nz = np.flatnonzero(c)
    if nz.size == 0:
        return 0, 0, 0
    return int(nz.min()), int(nz.max()), int(np.argmax(c))


# --------------------------------------------------------------------------- plot


def _draw(ax, a, m, prefix: str, *, blocked: bool, arrow_scale: float = 0.4):
    """One pantograph network from saved arrays (bonds, displacement arrows, site A)."""
    import matplotlib as mpl
    from matplotlib.collections import LineCollection

    d = m[prefix]
    W, H = d["width"], d["height"]
    pos = a[f"{prefix}_pos"]
    up, unit = (a[f"{prefix}_blk_upper"], a[f"{prefix}_blk_unit"]) if blocked else \
        (a[f"{prefix}_upper"], a[f"{prefix}_unit"])
    start = pos[up]
    segs = np.stack([start, start + unit], axis=1)
    ax.add_collection(LineCollection(segs, colors="#bbbbbb", linewidths=1.0, zorder=1))
    if blocked:
        df = a[f"{prefix}_blk_df"]
        mag = np.abs(df)
        top = max(float(mag.max()), 1e-300)
        on = mag > 1e-9 * top
        cmap = mpl.colormaps["RdBu_r"]
        ax.add_collection(LineCollection(segs[on], colors=cmap(0.5 + 0.5 * df[on] / top),
                                         linewidths=1.5 + 3.5 * mag[on] / top, zorder=2))
        sm = mpl.cm.ScalarMappable(cmap=cmap, norm=mpl.colors.Normalize(-top, top))
        ax.figure.colorbar(sm, ax=ax, shrink=0.8, pad=0.02,
                           label=r"force change $\delta f$ ($k\epsilon$; >0 compression)")
        kB = d["blk_stretched"]
        red = d["redundant"]
        ax.plot(*segs[red].T, color="k", lw=3.0, ls=":", zorder=3,
                label="redundant bond (block)")
        field = a[f"{prefix}_blk_field"]
    else:
        hl = a[f"{prefix}_highlight"]
        ax.add_collection(LineCollection(segs[hl], colors="#1f77b4", linewidths=3.0, zorder=2))
        ax.plot([], [], color="#1f77b4", lw=3.0, label="mechanism bonds")
        kB = d["stretched"]
        field = a[f"{prefix}_field"]
    ax.plot(*segs[kB].T, color="#d62728", lw=3.5, ls="--", zorder=3,
            label=r"bond B, stretched by $\epsilon$")
    nb = N_BOUNDARY_ROWS * W
    ax.scatter(*pos[:nb].T, s=25, c="#444444", marker="s", zorder=4, label="fixed boundary")
    ax.scatter(*pos[nb:].T, s=10, c="k", zorder=4)
    u = field.reshape(-1, 2)
    mov = np.flatnonzero(np.hypot(u[:, 0], u[:, 1]) > 1e-9)
    ax.quiver(pos[mov, 0], pos[mov, 1], u[mov, 0], u[mov, 1], angles="xy", scale_units="xy",
              scale=1.0 / arrow_scale, color="#2ca02c", width=0.006, zorder=5,
              label=f"displacement (×{arrow_scale:g} bond lengths per ε)")
    ia, ra = d["site_A"]
    xa, ya = pos[ra * W + ia]
    ax.scatter([xa], [ya], s=170, facecolors="none", edgecolors="#ff7f0e", linewidths=2.0,
               zorder=6)
    ax.annotate("A", (xa, ya), xytext=(7, 5), textcoords="offset points", fontsize=12,
                color="#ff7f0e", weight="bold")
    ax.set_xlim(-1.0, W * math.sqrt(3) + 0.3)
    ax.set_ylim(-0.5, 0.5 * H + 0.3)
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_xlabel("x (bond lengths)")
    ax.set_ylabel("y (bond lengths)")


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    plt = pyplot()
    fig = plt.figure(figsize=(17, 14))
    gs = fig.add_gridspec(3, 6, height_ratios=[1.0, 1.0, 1.1])
    letters = iter("abcdefg")
    for row, (prefix, vertical) in enumerate(_DEMOS):
        d = m[prefix]
        kind = "vertical" if vertical else "smallest"
        ax = fig.add_subplot(gs[row, :3])
        _draw(ax, a, m, prefix, blocked=False)
        ax.set_title(f"({next(letters)}) {kind} factor-2 pantograph, isostatic: stretching B by ε "
                     f"moves A by\nδy = {d['exact_dy_A']:g} ε, δx = {d['exact_dx_A']:.3g} ε "
                     f"(exact arithmetic; mechanism of {d['mechanism_size']} sites, "
                     f"{d['bond_height']} rows)", fontsize=9)
        bx = fig.add_subplot(gs[row, 3:])
        _draw(bx, a, m, prefix, blocked=True)
        bx.set_title(f"({next(letters)}) one redundant bond between A and the site below: "
                     f"δy_A = {d['blocked_dy_A']:.3g} ε\n(elastic solve, k = 1; B stretches "
                     f"{d['blocked_dl_B']:.3g} ε; {d['n_stressed_bonds']} bonds stressed)",
                     fontsize=9)
        # One legend per row, in the gap between the free and the blocked panel.
        handles = {}
        for axis in (ax, bx):
            for hd, lb in zip(*axis.get_legend_handles_labels()):
                handles.setdefault(lb, hd)
        ax.legend(list(handles.values()), list(handles), loc="center left",
                  bbox_to_anchor=(1.01, 0.5), fontsize=7, framealpha=0.9)
        note_samples(ax, "one constructed network (exact)", loc="upper left")
        note_samples(bx, "one constructed network (elastic solve)", loc="upper left")

    amp = m["amp"]
    ex = fig.add_subplot(gs[2, :2])
    edges, dens, derr = a["amp_hist_edges"], a["amp_hist_density"], a["amp_hist_err"]
    if dens.size:
        centre = 0.5 * (edges[1:] + edges[:-1])
        ok = dens > 0
        ex.stairs(dens, edges, color="#1f77b4", label=f"{amp['n_factors']} steps a_h > 0")
        ex.errorbar(centre[ok], dens[ok], yerr=derr[ok], fmt="none", ecolor="#1f77b4",
                    capsize=1.5, lw=0.8, label="±1 bootstrap s.e. (realisations)")
    ex.axvline(1.0, color="#d62728", lw=1.0, ls="--", label="a = 2 (one lever)")
    ex.axvline(0.0, color="k", lw=0.8)
    ex.set_yscale("log")
    ex.set_xlabel(r"$\log_2 a_h$,  $a_h = N_h / N_{h-1}$ (front norm ratio per row)")
    ex.set_ylabel("probability density")
    ex.set_title(f"(e) row amplification factors, {amp['width']}×{amp['height']}\n"
                 f"P(a>1) = {amp['fraction_amplifying']:.2f}, "
                 f"P(a=1) = {amp['fraction_equal']:.2f}, P(a<1) = {amp['fraction_reducing']:.2f}, "
                 f"P(a≥2) = {amp['fraction_at_least_2']:.3f}", fontsize=9)
    ex.legend(fontsize=7, loc="upper right")
    note_samples(ex, f"n = {amp['samples']} realisations (fronts)", loc="lower left")

    fx = fig.add_subplot(gs[2, 2:4])
    front = a["amp_mean_log10_front"]
    h = np.arange(len(front))
    fse = a["amp_mean_log10_front_se"]
    fx.plot(h, front, "-", color="#1f77b4", label=r"$\langle\log_{10} N_h\rangle$ (live fronts)")
    fx.fill_between(h, front - np.nan_to_num(fse), front + np.nan_to_num(fse), color="#1f77b4",
                    alpha=0.3, lw=0, label="±1 s.e. over realisations")
    lyap = amp["lyapunov_log10_per_row"]
    fx.plot(h, lyap * h, ":", color="k",
            label=f"⟨log10 a⟩ = {lyap:.4f} ± {amp['lyapunov_log10_se']:.4f} per row")
    cut = a["amp_mean_log10_cutoff"]
    fx.plot(np.arange(len(cut)), cut, "--", color="#d62728", lw=0.9,
            label=r"$\langle\log_{10}\delta_M(h)\rangle$ (same fronts): "
                  f"{amp['cutoff_growth_log10_per_row']:.4f} ± "
                  f"{amp['cutoff_growth_log10_se']:.4f} per row")
    fx.set_xlabel("h (rows above the stretched bond)")
    fx.set_ylabel(r"$\langle\log_{10} N_h\rangle$  (front norm, units of ε)")
    fx.set_title("(f) products of amplification factors:\nexponential growth of displacements",
                 fontsize=9)
    fx.legend(fontsize=7, loc="upper left")
    note_samples(fx, f"n = {amp['samples']} realisations", loc="lower right")

    gx = fig.add_subplot(gs[2, 4:])
    sizes = np.array(m["density_sizes"], dtype=float)
    mean, se = _density(a)
    gx.errorbar(sizes, 100 * mean, yerr=100 * se, fmt="o-", capsize=3, color="#2ca02c",
                label=f"bonds driving |δy| ≥ 2ε within {m['max_height']} rows")
    gx.set_xscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    gx.set_xticks(sizes)
    gx.xaxis.set_major_formatter(ScalarFormatter())
    gx.xaxis.set_minor_formatter(NullFormatter())
    gx.set_ylim(0, max(5.0, float(np.nanmax(100 * (mean + np.nan_to_num(se)))) * 1.4))
    gx.set_xlabel("system size L (L × L networks)")
    gx.set_ylabel("pantographs per bond (%)")
    typ = _mechanism_sizes(a)[2]
    gx.set_title(f"(g) density of factor-2 pantographs\n(most common mechanism: "
                 f"{typ} sites; error bars ±1 s.e. over networks)", fontsize=9)
    gx.legend(fontsize=7, loc="lower right")
    note_samples(gx, f"n = {m['density_samples']} networks per L", loc="upper left")
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    a, m = load_data(workdir)
    mn, vt = m["min"], m["vert"]
    amp = m["amp"]
    n_amp = int(amp["samples"])

    holds = int(abs(mn["exact_dy_A"]) == 2.0) + int(abs(vt["exact_dy_A"]) == 2.0
                                                    and vt["exact_dx_A"] == 0)
    two = C.Claim.judged(
        "factor_two", "A pantograph with amplification factor 2: stretching bond B by ε moves "
                      "site A vertically by 2ε",
        (C.Measured(f"δy_A, smallest mechanism ({mn['mechanism_size']} sites)", mn["exact_dy_A"],
                    math.nan, None, "ε", 4),
         C.Measured(f"δy_A, vertical one ({vt['mechanism_size']} sites)", vt["exact_dy_A"],
                    math.nan, None, "ε", 4),
         C.Measured("δx_A, vertical one", vt["exact_dx_A"], math.nan, None, "ε", 4)),
        C.fraction_holds(holds, 2, what="constructions with |δy_A| = 2ε exactly (exact "
                                        "rational arithmetic; the vertical one with δx_A = 0)"))
    conv_ok = sum(abs(abs(d["response_dfB_per_w"]) - 2.0) <= RESPONSE_TOL for d in (mn, vt))
    tensile = [d["unit_load_min_force"] < 0 for d in (mn, vt)]
    converse = C.Claim.judged(
        "converse", "Conversely a unitary weight at A produces a stress of magnitude 2 on bond B",
        (C.Measured("Δf_B/Δw_A (smallest)", mn["response_dfB_per_w"], math.nan, None, "", 12),
         C.Measured("Δf_B/Δw_A (vertical)", vt["response_dfB_per_w"], math.nan, None, "", 12)),
        C.fraction_holds(int(conv_ok), 2, what=f"constructions with |Δf_B/Δw_A| = 2 to "
                                               f"{RESPONSE_TOL:g}"))
    ratios = [d["blocked_dy_A"] / d["exact_dy_A"] for d in (mn, vt)]
    n_blocked = sum(abs(r) < BLOCKED_RATIO and d["n_stressed_bonds"] > 0
                    and d["max_free_force_change"] < 1e-9 for r, d in zip(ratios, (mn, vt)))
    blocked = C.Claim.judged(
        "blocked", "An additional (redundant) bond between A and the site below blocks the "
                   "pantograph: stretching B stresses the whole pantograph and A moves only a "
                   "little",
        (C.Measured("δy_A blocked / free (smallest)", ratios[0], math.nan, None, "", 3),
         C.Measured("δy_A blocked / free (vertical)", ratios[1], math.nan, None, "", 3),
         C.Measured("bonds stressed (smallest)", mn["n_stressed_bonds"], math.nan, None, "", 0)),
        C.fraction_holds(n_blocked, 2, what=f"constructions where the block stresses bonds and "
                                            f"cuts |δy_A| below {BLOCKED_RATIO:g} of its free "
                                            "value"))
    mean, se = _density(a)
    sizes = list(m["density_sizes"])
    nd = int(m["density_samples"])
    j = C.at_least(float(mean[-1]), float(se[-1]), 0.0, digits=4)
    if j.verdict == "yes" and len(sizes) >= 2:
        jj = C.within(float(mean[-1]), float(se[-1]), float(mean[-2]),
                      target_error=float(se[-2]), digits=4)
        j = C.Judgement("yes" if jj.verdict == "yes" else "partly",
                        "yes: the share at the largest size exceeds 0 by > 2σ and the two "
                        "largest sizes agree within 2σ; partly: only the first; otherwise as "
                        "the first", f"{j.reason}; L = {sizes[-2]} vs {sizes[-1]}: {jj.reason}")
    density = C.Claim.judged(
        "density", "There is a finite density of similar pantographs in the system",
        tuple(C.Measured(f"share of bonds driving |δy| ≥ 2ε within {m['max_height']} rows, "
                         f"L = {L}", mu, s_, nd, "", 4) for L, mu, s_ in zip(sizes, mean, se)),
        j)
    lyap, lse = amp["lyapunov_log10_per_row"], amp["lyapunov_log10_se"]
    growth = C.Claim.judged(
        "growth", "Given a finite density of pantographs, displacements grow exponentially "
                  "with system height",
        (C.Measured("<log10 a_h> per row", lyap, lse, n_amp, "decades", 4),),
        C.at_least(lyap, lse, 0.0, digits=4))
    claims = (two, converse, blocked, density, growth)
    lo_ms, hi_ms, typ = _mechanism_sizes(a)
    fe = {k: amp.get(f"{k}_se", math.nan) for k in ("fraction_amplifying", "fraction_reducing",
                                                    "fraction_at_least_2")}
    S = C.Sentence
    sentences = (
        S("An exhaustive search over contact patterns finds the smallest lever: a mechanism of "
          f"{mn['mechanism_size']} sites (the sites whose motion is passed on to A) with A "
          f"{mn['bond_height']} rows above the stretched bond B. The factor 2 comes from sites "
          "resting on a vertical D bond (L or R): they turn about it, so a tilt of their "
          "oblique support moves them sideways twice as far, and a site above turns that into "
          "vertical motion. Requiring A to move straight up or down, as in the paper's figure, "
          f"needs {vt['mechanism_size']} sites and {vt['bond_height']} rows."),
        C.says(two, yes="In both, A moves by exactly 2ε (exact rational arithmetic).",
               partly="", inconclusive="",
               no="Not both constructions move A by exactly 2ε ({reason}).", not_comparable=""),
        S("Both are completed into strictly compressive networks"
          + ("." if mn["isolated"] and vt["isolated"] else
             " (in the completions some sites outside the mechanism move too, without passing "
             "anything on to A).")),
        C.says(converse,
               yes="By the response identity a load on A changes f_B by the same factor, "
                   "Δf_B/Δw_A = ±2, checked by re-solving the stresses"
                   + (", and a single extra grain weight on A would already make a bond "
                      "tensile." if any(tensile) else "."),
               partly="", inconclusive="",
               no="Δf_B/Δw_A is not ±2 in both constructions ({reason}).", not_comparable=""),
        C.says(blocked,
               yes="One redundant bond between A and the site below turns the mechanism into "
                   "an overconstrained graph: the elastic solution spreads the stretch over it "
                   f"as a self-stress on {mn['n_stressed_bonds']} bonds, B itself stretches "
                   f"only {mn['blocked_dl_B']:.2f}ε, and A moves {abs(ratios[0]):.2f} "
                   f"(vertical pantograph: {abs(ratios[1]):.2f}) times as far as without the "
                   "block" + ("; the blocked vertical one even moves the other way."
                              if ratios[1] < 0 else "."),
               partly="", inconclusive="",
               no="The redundant bond does not block both pantographs ({reason}).",
               not_comparable=""),
        C.says(density,
               yes=f"In generated isostatic networks such levers are common and their share is "
                   f"size-independent within the errors: {100 * mean[-1]:.2f} ± "
                   f"{100 * se[-1]:.2f}% of bonds at L = {sizes[-1]} ({nd} networks per size; "
                   f"mechanisms of {lo_ms}–{hi_ms} sites, most often {typ}).",
               partly=f"Such levers are found at every size ({100 * mean[-1]:.2f} ± "
                      f"{100 * se[-1]:.2f}% of bonds at L = {sizes[-1]}), but the share still "
                      "changes with size ({reason}).",
               inconclusive="The share of pantographs at the largest size is not resolved "
                            "from zero ({reason}).",
               no="No finite share of pantographs is resolved ({reason}).",
               not_comparable="The share of pantographs is not resolved ({reason})."),
        S(f"Along the displacement front the per-row factor exceeds 1 in "
          f"{100 * amp['fraction_amplifying']:.0f} ± {100 * fe['fraction_amplifying']:.0f}% of "
          f"the rows and falls below 1 in {100 * amp['fraction_reducing']:.0f} ± "
          f"{100 * fe['fraction_reducing']:.0f}% (errors: bootstrap over the {n_amp} "
          "realisations)."),
        C.says(growth,
               yes="Their product grows by {value:.4f} ± {error:.4f} decades per row: "
                   "displacements grow exponentially with height, the multiplicative effect of "
                   "a finite density of pantographs the paper describes.",
               partly="",
               inconclusive="Their product grows by {value:.4f} ± {error:.4f} decades per row, "
                            "not resolved from zero at this size.",
               no="Their product does not grow ({reason}).",
               not_comparable="The growth is not measured ({reason})."),
        S(f"In the same fronts the cutoff δ_M(h) = max |δy| of row h grows by "
          f"{amp['cutoff_growth_log10_per_row']:.4f} ± {amp['cutoff_growth_log10_se']:.4f} "
          "decades per row (bootstrap over realisations). The row factor is a ratio of front norms (max over two rows, since "
          "D bonds span two rows), one of several reasonable definitions."),
    )
    numbers = {
        "exact_dy_A_min": mn["exact_dy_A"], "exact_dy_A_vertical": vt["exact_dy_A"],
        "exact_dx_A_vertical": vt["exact_dx_A"],
        "elastic_dy_A_min": mn["elastic_dy_A"], "elastic_dy_A_vertical": vt["elastic_dy_A"],
        "response_dfB_per_w_min": mn["response_dfB_per_w"],
        "response_dfB_per_w_vertical": vt["response_dfB_per_w"],
        "blocked_dy_A_min": mn["blocked_dy_A"], "blocked_dy_A_vertical": vt["blocked_dy_A"],
        "blocking_ratio_min": ratios[0], "blocking_ratio_vertical": ratios[1],
        "blocked_dl_B_min": mn["blocked_dl_B"], "n_stressed_bonds_min": mn["n_stressed_bonds"],
        "max_blocked_force_change_min": mn["max_blocked_force_change"],
        "mechanism_size_min": mn["mechanism_size"],
        "mechanism_size_vertical": vt["mechanism_size"],
        "lyapunov_log10_per_row": lyap, "lyapunov_log10_err": lse,
        "cutoff_growth_log10_per_row": amp["cutoff_growth_log10_per_row"],
        "cutoff_growth_log10_err": amp["cutoff_growth_log10_se"],
        "fraction_amplifying": amp["fraction_amplifying"],
        "fraction_reducing": amp["fraction_reducing"],
        "fraction_factor_at_least_2": amp["fraction_at_least_2"],
        "pantograph_fraction_per_bond": float(mean[-1]),
    }
    for L, mu, s_ in zip(sizes, mean, se):
        numbers[f"pantograph_fraction_L{L}"] = float(mu)
        numbers[f"pantograph_fraction_L{L}_err"] = float(s_)
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(float(v))}
    samples = {"realisations (amplification fronts)": n_amp, "networks per size (density)": nd,
               "constructed networks (panels a–d)": 1}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers, samples)


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    W, H = params["amp_width"], params["amp_height"]
    parts = [ensemble(AmplificationTask(W, H, N_BOUNDARY_ROWS), params["amp_samples"],
                      nbytes=network_bytes(W, H))]
    parts += [ensemble(PantographDensityTask(L, params["max_height"]), params["density_samples"],
                       nbytes=network_bytes(L, L)) for L in params["density_sizes"]]
    return total(parts)
