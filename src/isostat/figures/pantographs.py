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
from pathlib import Path

import numpy as np

NUMBER = 8
NAME = "pantographs"
TITLE = "Pantographs: factor-2 levers, blocked by one redundant bond, and their density"
#: Growth of log10 δ_M(h) per row measured for figure 5 (quick/paper presets, ~0.019).
FIG5_CUTOFF_GROWTH = 0.019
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
    from isostat.isostatic import displacements
    from isostat.network import network_from_config
    from isostat.pantograph import _mechanism_sites, blocked_pantograph_demo
    from isostat.perturbation import BondStretch

    demo = blocked_pantograph_demo(vertical=vertical, use_solve_elastic=sparse)
    emb = demo.embedded
    net = emb.network
    mech = emb.mechanism
    W, H = net.width, net.height
    ia, ra = emb.site
    exact = displacements(net, BondStretch(mech.bond_i, mech.bond_r, mech.bond_kind, 1.0),
                          method="rational")
    sites = _mechanism_sites(net, exact.X, exact.dy, (ra, ia), mech.bond_r)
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


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    from isostat.network import generate_network
    from isostat.pantograph import amplification_statistics, find_pantographs
    from isostat.reproduce import save_data

    t0 = time.perf_counter()
    arrays, meta = {}, {**params}
    for prefix, vertical in _DEMOS:
        arr, m = _demo(vertical, params["sparse_solver"])
        arrays.update({f"{prefix}_{k}": v for k, v in arr.items()})
        meta[prefix] = m
        log(f"    {'vertical' if vertical else 'minimal'} pantograph: δy_A = {m['exact_dy_A']:g}, "
            f"blocked {m['blocked_dy_A']:.3g}")
    st = amplification_statistics(params["amp_width"], params["amp_height"],
                                  params["amp_samples"], params["seed"])
    arrays["amp_log2_factor"] = st.log2_factor
    arrays["amp_mean_log10_front"] = st.mean_log10_front
    meta["amp"] = st.summary()
    meta["amp"]["lyapunov_log10_se"] = st.lyapunov_log10_se
    log(f"    amplification factors: <log10 a> = {st.lyapunov_log10:.4f} per row")
    fractions, sizes, heights, amps = [], [], [], []
    for L in params["density_sizes"]:
        fr = []
        for k in range(params["density_samples"]):
            net = generate_network(L, L, seed=np.random.SeedSequence(params["seed"],
                                                                     spawn_key=(L, k)))
            b = net.bond_arrays()
            # Only bonds with the whole search window above them (no top-edge bias).
            sel = np.flatnonzero(b.upper // L + params["max_height"] < L)
            ps = find_pantographs(net, threshold=2.0, max_height=params["max_height"], bonds=sel)
            fr.append(ps.per_bond_fraction())
            # One entry per driving bond: its smallest mechanism.
            for bond in np.unique(ps.bond):
                rows = np.flatnonzero(ps.bond == bond)
                best = rows[np.lexsort((ps.height[rows], ps.mechanism_size[rows]))[0]]
                sizes.append(int(ps.mechanism_size[best]))
                heights.append(int(ps.height[best]))
                amps.append(float(np.max(ps.amplification[rows])))
        fractions.append(fr)
        log(f"    L = {L}: {100 * np.mean(fr):.2f}% of bonds drive a factor-2 pantograph")
    arrays["density_fraction"] = np.array(fractions)           # (n_sizes, samples)
    arrays["density_mech_size"] = np.array(sizes, dtype=np.int64)
    arrays["density_height"] = np.array(heights, dtype=np.int64)
    arrays["density_max_amp"] = np.array(amps, dtype=float)
    meta["seconds"] = time.perf_counter() - t0
    save_data(workdir, arrays, meta)


# --------------------------------------------------------------------------- plot


def _draw(ax, a, m, prefix: str, *, blocked: bool, arrow_scale: float = 0.4):
    """One pantograph network from saved arrays (bonds, displacement arrows, site A)."""
    import matplotlib as mpl
    from matplotlib.collections import LineCollection

    from isostat.lattice import N_BOUNDARY_ROWS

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
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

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

    amp = m["amp"]
    ex = fig.add_subplot(gs[2, :2])
    f = a["amp_log2_factor"]
    if f.size:
        lo, hi = np.floor(f.min()) - 0.5, np.ceil(f.max()) + 0.5
        ex.hist(f, bins=np.arange(lo, hi + 0.125, 0.125), density=True, color="#1f77b4",
                label=f"{amp['n_factors']} steps a_h > 0")
    ex.axvline(1.0, color="#d62728", lw=1.0, ls="--", label="a = 2 (one lever)")
    ex.axvline(0.0, color="k", lw=0.8)
    ex.set_yscale("log")
    ex.set_xlabel(r"$\log_2 a_h$,  $a_h = N_h / N_{h-1}$ (front norm ratio per row)")
    ex.set_ylabel("probability density")
    ex.set_title(f"(e) row amplification factors, {amp['width']}×{amp['height']}, "
                 f"{amp['samples']} samples\nP(a>1) = {amp['fraction_amplifying']:.2f}, "
                 f"P(a=1) = {amp['fraction_equal']:.2f}, P(a<1) = {amp['fraction_reducing']:.2f}, "
                 f"P(a≥2) = {amp['fraction_at_least_2']:.3f}", fontsize=9)
    ex.legend(fontsize=7)

    fx = fig.add_subplot(gs[2, 2:4])
    front = a["amp_mean_log10_front"]
    h = np.arange(len(front))
    fx.plot(h, front, "-", color="#1f77b4", label=r"$\langle\log_{10} N_h\rangle$ (live fronts)")
    lyap = amp["lyapunov_log10_per_row"]
    fx.plot(h, lyap * h, ":", color="k",
            label=f"⟨log10 a⟩ = {lyap:.4f} ± {amp['lyapunov_log10_se']:.4f} per row")
    fx.plot(h, FIG5_CUTOFF_GROWTH * h, "--", color="#d62728", lw=0.9,
            label=f"figure 5 cutoff growth ≈ {FIG5_CUTOFF_GROWTH} per row")
    fx.set_xlabel("h (rows above the stretched bond)")
    fx.set_ylabel(r"$\langle\log_{10} N_h\rangle$  (front norm, units of ε)")
    fx.set_title("(f) products of amplification factors:\nexponential growth of displacements",
                 fontsize=9)
    fx.legend(fontsize=7, loc="upper left")

    gx = fig.add_subplot(gs[2, 4:])
    sizes = np.array(m["density_sizes"], dtype=float)
    fr = a["density_fraction"]
    mean = fr.mean(axis=1)
    se = fr.std(axis=1, ddof=1) / math.sqrt(fr.shape[1]) if fr.shape[1] > 1 else 0 * mean
    gx.errorbar(sizes, 100 * mean, yerr=100 * se, fmt="o-", capsize=3, color="#2ca02c",
                label=f"bonds driving |δy| ≥ 2ε within {m['max_height']} rows")
    gx.set_xscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    gx.set_xticks(sizes)
    gx.xaxis.set_major_formatter(ScalarFormatter())
    gx.xaxis.set_minor_formatter(NullFormatter())
    gx.set_ylim(0, max(5.0, float(np.max(100 * (mean + se))) * 1.4))
    gx.set_xlabel("system size L (L × L networks)")
    gx.set_ylabel("pantographs per bond (%)")
    ms = a["density_mech_size"]
    typ = int(np.bincount(ms).argmax()) if ms.size else 0
    gx.set_title(f"(g) finite density of factor-2 pantographs\n(most common mechanism: "
                 f"{typ} sites; {m['density_samples']} networks per L)", fontsize=9)
    gx.legend(fontsize=7, loc="lower right")
    return save_figure(fig, workdir)


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    mn, vt = m["min"], m["vert"]
    amp = m["amp"]

    two = abs(mn["exact_dy_A"]) == 2.0 and abs(vt["exact_dy_A"]) == 2.0 and vt["exact_dx_A"] == 0
    row_two = ClaimRow(
        "A pantograph with amplification factor 2 exists: stretching bond B by ε shifts site A "
        "vertically by 2ε",
        f"smallest mechanism ({mn['mechanism_size']} sites, A {mn['bond_height']} rows "
        f"above B): δy_A = {mn['exact_dy_A']:g} ε, δx_A = {mn['exact_dx_A']:.4g} ε; purely "
        f"vertical one ({vt['mechanism_size']} sites, {vt['bond_height']} rows): δy_A = "
        f"{vt['exact_dy_A']:g} ε, δx_A = {vt['exact_dx_A']:g} (exact rational arithmetic; "
        f"the elastic solve agrees to {abs(mn['elastic_dy_A'] - mn['exact_dy_A']):.1e} and "
        f"{abs(vt['elastic_dy_A'] - vt['exact_dy_A']):.1e})",
        "yes: |δy_A| = 2ε exactly" if two else "no")

    conv = [abs(abs(d["response_dfB_per_w"]) - 2.0) for d in (mn, vt)]
    tensile = [d["unit_load_min_force"] < 0 for d in (mn, vt)]
    row_conv = ClaimRow(
        "Conversely a unit weight at A produces a stress of magnitude 2 on bond B",
        f"Δf_B / Δw_A = {mn['response_dfB_per_w']:.12g} (smallest) and "
        f"{vt['response_dfB_per_w']:.12g} (vertical) from re-solving the stresses top-down; "
        f"adding one whole grain weight at A would make some bond tensile: "
        f"{'yes' if tensile[0] else 'no'} / {'yes' if tensile[1] else 'no'} "
        f"(smallest force after: {mn['unit_load_min_force']:.3g}, "
        f"{vt['unit_load_min_force']:.3g} w)",
        "yes (the identity f_B = Σ W δy^(B) on this network)" if max(conv) < 1e-9 else "no")

    ratios = [d["blocked_dy_A"] / d["exact_dy_A"] for d in (mn, vt)]
    block_ok = all(abs(r) < BLOCKED_RATIO for r in ratios) and all(
        d["max_free_force_change"] < 1e-9 for d in (mn, vt))
    row_block = ClaimRow(
        "A redundant bond between A and the site below blocks the pantograph: stretching B then "
        "stresses the whole pantograph and A moves much less",
        f"smallest: δy_A = {mn['blocked_dy_A']:.4g} ε (free {mn['exact_dy_A']:g} ε, ratio "
        f"{ratios[0]:.3f}); B stretches only {mn['blocked_dl_B']:.3g} ε; "
        f"{mn['n_stressed_bonds']} bonds stressed, max |δf| = "
        f"{mn['max_blocked_force_change']:.3g} kε (free: {mn['max_free_force_change']:.1e}); "
        f"vertical: δy_A = {vt['blocked_dy_A']:.4g} ε (free {vt['exact_dy_A']:g} ε, ratio "
        f"{ratios[1]:.3f}), {vt['n_stressed_bonds']} bonds stressed ({m['min']['solver']})",
        "yes" if block_ok else "partly: see the ratios")

    fr = a["density_fraction"]
    mean = fr.mean(axis=1)
    se = (fr.std(axis=1, ddof=1) / math.sqrt(fr.shape[1]) if fr.shape[1] > 1
          else np.full(len(mean), math.nan))
    sizes = list(m["density_sizes"])
    dens_text = "; ".join(f"L = {L}: {fmt_pm(100 * mu, 100 * s, 2)}%"
                          for L, mu, s in zip(sizes, mean, se))
    finite = bool(mean[-1] > 0 and (not math.isfinite(se[-1]) or mean[-1] > 5 * se[-1]))
    # Converged: the two largest sizes agree within 20% (or within 3 s.e.).
    converged = len(mean) >= 2 and (
        abs(mean[-1] - mean[-2]) <= 0.2 * mean[-1]
        or (math.isfinite(se[-1]) and abs(mean[-1] - mean[-2]) <= 3 * math.hypot(se[-1], se[-2])))
    ms = a["density_mech_size"]
    typ = int(np.bincount(ms).argmax()) if ms.size else 0
    row_dens = ClaimRow(
        "There is a finite density of similar pantographs in the system",
        f"share of bonds whose stretch moves a site ≤ {m['max_height']} rows above by ≥ 2ε: "
        f"{dens_text} ({m['density_samples']} networks each); mechanisms of "
        f"{int(ms.min()) if ms.size else 0}–{int(ms.max()) if ms.size else 0} sites (most often "
        f"{typ}); per row, P(a_h ≥ 2) = {amp['fraction_at_least_2']:.3f}, "
        f"P(a_h > 1) = {amp['fraction_amplifying']:.2f}, P(a_h < 1) = "
        f"{amp['fraction_reducing']:.2f}",
        (f"yes: a finite density, ≈ {100 * mean[-1]:.1f}% of bonds at L = {sizes[-1]} (the "
         f"two largest sizes differ by {100 * abs(mean[-1] - mean[-2]) / mean[-1]:.0f}%)")
        if finite and converged else
        ("partly: found at every size, but still size-dependent" if finite else
         "n/a: too few networks to resolve the density"))

    lyap, lse = amp["lyapunov_log10_per_row"], amp["lyapunov_log10_se"]
    grow_ok = math.isfinite(lyap) and math.isfinite(lse) and lyap > 3 * lse
    match = grow_ok and abs(lyap - FIG5_CUTOFF_GROWTH) <= 3 * lse + 0.002
    row_grow = ClaimRow(
        "Hence displacements grow exponentially with height (the cutoff δ_M(h) of figure 5)",
        f"<log10 a_h> = {fmt_pm(lyap, lse, 4)} decades per row ({amp['width']}×{amp['height']}, "
        f"{amp['samples']} samples; median a_h = {amp['quantiles']['0.5']:.3g}); figure 5's "
        f"cutoff grows by ≈ {FIG5_CUTOFF_GROWTH} per row; {amp['died']} of {amp['samples']} "
        "fronts die out",
        ("yes: matches figure 5's growth" if match else
         "partly: growth resolved, rate differs from figure 5") if grow_ok else
        "n/a: growth not resolved at this size")

    rows = [row_two, row_conv, row_block, row_dens, row_grow]
    para = (
        "An exhaustive search over contact patterns finds the smallest lever: a mechanism of "
        f"{mn['mechanism_size']} sites (the sites whose motion is passed on to A) in which A, "
        f"{mn['bond_height']} rows above the stretched bond B, moves by exactly "
        f"δy = {mn['exact_dy_A']:g}ε. The factor 2 comes from sites resting on a vertical D bond "
        "(L or R): they turn about it, so a tilt of their oblique support moves them sideways "
        "twice as far, and a site above turns that into vertical motion. Requiring A to move "
        f"straight up or down, as in the paper's figure, needs {vt['mechanism_size']} sites "
        f"and {vt['bond_height']} rows. Both "
        "are completed into strictly compressive networks"
        + ("" if mn["isolated"] and vt["isolated"] else
           " (in the completions some sites outside the mechanism move too, without passing "
           "anything on to A)") +
        ". By the response identity, a load on "
        "A changes f_B by the same factor (Δf_B/Δw_A = ±2, checked by re-solving the stresses)"
        + (", and a single extra grain weight on A would already make a bond tensile." if any(
            tensile) else ".") +
        " Adding one redundant bond between A and the site below turns the mechanism into an "
        "overconstrained graph: the elastic solution spreads the imposed stretch over it as a "
        f"self-stress on {mn['n_stressed_bonds']} bonds, B itself stretches only "
        f"{mn['blocked_dl_B']:.2f}ε, and A moves {abs(ratios[0]):.2f} (vertical pantograph: "
        f"{abs(ratios[1]):.2f}) times as far as without the block"
        + ("; the blocked vertical one even moves the other way" if ratios[1] < 0 else "") +
        ". In generated isostatic networks such levers are common: "
        + f"{100 * mean[-1]:.1f}% of bonds drive a site at least 2ε within {m['max_height']} "
        f"rows at L = {sizes[-1]}"
        + (" (" + ", ".join(f"{100 * mu:.1f}% at L = {L}" for L, mu in zip(sizes[:-1], mean))
           + ")" if len(sizes) > 1 else "")
        + ", and along the displacement front the per-row factor "
        f"exceeds 1 in {100 * amp['fraction_amplifying']:.0f}% of the rows and falls below 1 in "
        f"{100 * amp['fraction_reducing']:.0f}%. Their product grows by "
        f"{lyap:.4f} ± {lse:.4f} decades per row"
        + (f", matching the cutoff growth ≈ {FIG5_CUTOFF_GROWTH} of figure 5" if match else
           f", to be compared with ≈ {FIG5_CUTOFF_GROWTH} for the cutoff of figure 5")
        + (": the exponential growth of displacements, and of the susceptibility, is the "
           "multiplicative effect of a finite density of pantographs, as the paper argues."
           if grow_ok else "; the growth is not resolved at this size.") + " The "
        "row factor is a ratio of front norms (max over two rows, since D bonds span two "
        "rows), one of several reasonable definitions.")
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
        "fraction_amplifying": amp["fraction_amplifying"],
        "fraction_reducing": amp["fraction_reducing"],
        "fraction_factor_at_least_2": amp["fraction_at_least_2"],
        "pantograph_fraction_per_bond": float(mean[-1]),
    }
    for L, mu, s in zip(sizes, mean, se):
        numbers[f"pantograph_fraction_L{L}"] = float(mu)
        numbers[f"pantograph_fraction_L{L}_err"] = float(s)
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(float(v))}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
