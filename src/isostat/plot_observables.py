"""Figures for the pantograph and response-function observables (plot stage only).

Every function takes a result record of :mod:`isostat.pantograph` or
:mod:`isostat.response` and returns a :class:`matplotlib.figure.Figure`;
nothing is computed here beyond what drawing needs.  matplotlib is imported
inside the functions, so importing this module costs nothing.

Figures: :func:`plot_pantograph` (paper Fig. "pantograph": the mechanism,
free and blocked), :func:`plot_mean_response` (``<δy^(b)>`` versus ``H``,
paper eq. "deltav", with the growth of ``<δy²>``), :func:`plot_force_distribution`
(``P(f/<f>)``, semi-log) and :func:`plot_amplification` (row amplification
factors).
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_pantograph", "plot_mean_response", "plot_force_distribution",
           "plot_amplification"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _draw_panel(ax, network, field, *, stretched: int, site_a, highlight, redundant=None,
                force_change=None, arrow_scale: float = 0.25, title: str = ""):
    """One network with displacement arrows; mechanism bonds thick, or bonds coloured by δf."""
    from matplotlib.collections import LineCollection

    from isostat.lattice import N_BOUNDARY_ROWS

    W, H = network.width, network.height
    pos = network.lattice.positions()
    b = network.bond_arrays()
    start = pos[b.upper]
    segs = np.stack([start, start + b.unit], axis=1)
    ax.add_collection(LineCollection(segs, colors="#bbbbbb", linewidths=1.0, zorder=1))
    if force_change is not None:
        mag = np.abs(force_change)
        top = max(float(mag.max()), 1e-300)
        on = mag > 1e-9 * top
        cmap = _pyplot().get_cmap("RdBu_r")
        colours = cmap(0.5 + 0.5 * force_change[on] / top)
        lc = LineCollection(segs[on], colors=colours, linewidths=1.5 + 3.5 * mag[on] / top,
                            zorder=2)
        ax.add_collection(lc)
        import matplotlib as mpl

        sm = mpl.cm.ScalarMappable(cmap=cmap, norm=mpl.colors.Normalize(-top, top))
        ax.figure.colorbar(sm, ax=ax, shrink=0.7,
                           label=r"force change $\delta f$ ($k\,\epsilon$; > 0: compression)")
    else:
        ax.add_collection(LineCollection(segs[highlight], colors="#1f77b4", linewidths=3.0,
                                         zorder=2, label="mechanism bonds"))
    ax.plot(*segs[stretched].T, color="#d62728", lw=3.5, ls="--", zorder=3,
            label=r"stretched bond B ($+\epsilon$)")
    if redundant is not None:
        ax.plot(*segs[redundant].T, color="k", lw=3.0, ls=":", zorder=3,
                label="redundant bond (block)")
    boundary = np.arange(N_BOUNDARY_ROWS * W)
    ax.scatter(*pos[boundary].T, s=25, c="#444444", marker="s", zorder=4, label="fixed boundary")
    free = np.arange(N_BOUNDARY_ROWS * W, H * W)
    ax.scatter(*pos[free].T, s=10, c="k", zorder=4)
    u = field.reshape(-1, 2)
    moving = np.flatnonzero(np.hypot(u[:, 0], u[:, 1]) > 1e-9)
    ax.quiver(pos[moving, 0], pos[moving, 1], u[moving, 0], u[moving, 1], angles="xy",
              scale_units="xy", scale=1.0 / arrow_scale, color="#2ca02c", width=0.006, zorder=5,
              label=f"displacement (x{arrow_scale:g})")
    ia, ra = site_a
    xa, ya = pos[ra * W + ia]
    ax.scatter([xa], [ya], s=160, facecolors="none", edgecolors="#ff7f0e", linewidths=2.0,
               zorder=6, label="site A")
    ax.annotate("A", (xa, ya), xytext=(6, 6), textcoords="offset points", fontsize=11,
                color="#ff7f0e", weight="bold")
    ax.set_xlim(-1.0, W * np.sqrt(3) + 0.2)
    ax.set_ylim(-0.4, 0.5 * H + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (bond lengths)")
    ax.set_ylabel("y (bond lengths)")
    ax.set_title(title, fontsize=10)


def plot_pantograph(demo, *, arrow_scale: float = 0.4):
    """Paper Fig. "pantograph": the factor-2 mechanism, free (left) and blocked (right).

    Parameters
    ----------
    demo : isostat.pantograph.BlockedPantograph
    arrow_scale : float
        Displacement arrows drawn at this many bond lengths per unit ``eps``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    from isostat.pantograph import _mechanism_sites

    emb = demo.embedded
    net = emb.network
    m = emb.mechanism
    W = net.width
    b = net.bond_arrays()
    X = np.sqrt(3.0) * demo.free_field[:, :, 0]
    mech = _mechanism_sites(net, X, demo.free_field[:, :, 1], (m.site_r, m.site_i), m.bond_r)
    mech_idx = {r * W + i for r, i in mech}
    highlight = np.array([(u in mech_idx) and (lo in mech_idx or k == emb.bond)
                          for k, (u, lo) in enumerate(zip(b.upper, b.lower))])
    bb = demo.blocked_network.bond_arrays()
    sB = m.bond_r * W + m.bond_i
    kB = int(np.flatnonzero((bb.upper == sB) & (bb.kind == m.bond_kind))[0])
    bi, br = demo.blocking_site
    red = np.flatnonzero(bb.upper == br * W + bi)
    present = net.has_bond()[br, bi]
    redundant = int(red[np.flatnonzero(~present[bb.kind[red]])[0]])
    aspect = (0.5 * net.height + 0.6) / (W * np.sqrt(3) + 1.2)
    fig, axes = plt.subplots(1, 2, figsize=(12, 1.6 + 5.0 * aspect), constrained_layout=True)
    _draw_panel(axes[0], net, demo.free_field, stretched=emb.bond, site_a=emb.site,
                highlight=highlight, arrow_scale=arrow_scale,
                title=(f"isostatic: stretching B by ε moves A by "
                       f"δy = {demo.exact_dy_A / demo.eps:g} ε"
                       f"\n(mechanism of {len(mech)} sites, exact engine)"))
    _draw_panel(axes[1], demo.blocked_network, demo.blocked_field, stretched=kB, site_a=emb.site,
                highlight=None, redundant=redundant, force_change=demo.blocked_force_change,
                arrow_scale=arrow_scale,
                title=(f"blocked by one redundant bond at A: δy = "
                       f"{demo.blocked_dy_A / demo.eps:.3g} ε\n(elastic solve, k = 1; "
                       f"{demo.stressed_bonds.size} bonds stressed)"))
    axes[0].legend(loc="upper right", fontsize=7, framealpha=0.9)
    axes[1].legend(loc="upper right", fontsize=7, framealpha=0.9)
    return fig


def plot_mean_response(scaling):
    """``<δy^(b)>_H`` versus ``H`` (log-log, with the fit) and ``<δy²>_h`` versus ``h``.

    Parameters
    ----------
    scaling : isostat.response.MeanResponseScaling

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    H = scaling.heights.astype(float)
    ax.errorbar(H, scaling.mean, yerr=scaling.mean_se, fmt="o", color="#1f77b4", capsize=3,
                label=r"$\langle\delta y^{(b)}\rangle$ over the cone")
    fit = scaling.fit
    hh = np.geomspace(H.min(), H.max(), 50)
    ax.plot(hh, fit.prefactor * hh**fit.exponent, "-", color="#1f77b4",
            label=f"fit: exponent {fit.exponent:.3f} ± {fit.exponent_se:.3f}")
    ax.plot(hh, scaling.mean[-1] * H[-1] / hh, ":", color="k", label=r"$\propto H^{-1}$ (paper)")
    good = scaling.top_layer_mean > 0
    if good.any():
        ax.errorbar(H[good], scaling.top_layer_mean[good], yerr=scaling.top_layer_se[good],
                    fmt="s", mfc="none", color="#d62728", capsize=3,
                    label=(r"top layer only (noisy: $\langle\delta y^2\rangle$ grows as $e^{cH}$;"
                           "\nnegative means not shown)"))
    ax.set_xscale("log")
    ax.set_yscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xticks(H)
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("system height H (rows; W = H)")
    ax.set_ylabel(r"$\langle \delta y^{(b)} \rangle$ (units of the stretch ε)")
    ax.set_title(f"mean response to a unit bond stretch ({scaling.samples} samples per H)",
                 fontsize=10)
    ax.legend(fontsize=8)
    for H_, m2, typ in zip(scaling.heights, scaling.layer_second_moment,
                           scaling.layer_log10_typical):
        line, = bx.semilogy(np.arange(len(m2)), m2, "-", lw=1.2, label=f"H = {H_}")
        bx.semilogy(np.arange(len(typ)), 10.0**typ, "--", lw=1.0, color=line.get_color())
    bx.plot([], [], "k-", label=r"$\langle \delta y^2 \rangle_h$")
    bx.plot([], [], "k--", label=r"typical: $10^{\langle \log_{10} \overline{\delta y^2} \rangle}$")
    bx.set_xlabel("h (rows above the stretched bond)")
    bx.set_ylabel(r"second moment of $\delta y$ in layer h (units of ε²)")
    bx.set_title(f"log10 slope per row: mean {scaling.growth_log10_per_layer:.4f} ± "
                 f"{scaling.growth_log10_se:.4f}, typical "
                 f"{scaling.typical_growth_log10_per_layer:.4f} ± "
                 f"{scaling.typical_growth_log10_se:.4f}", fontsize=10)
    bx.legend(fontsize=8)
    return fig


def plot_force_distribution(dist):
    """``P(f/<f>)`` at each depth (semi-log) with the exponential tail fits.

    Parameters
    ----------
    dist : isostat.response.ForceDistribution

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.8), constrained_layout=True)
    centres = 0.5 * (dist.edges[1:] + dist.edges[:-1])
    for j, d in enumerate(dist.depths):
        p = dist.density[j]
        nz = p > 0
        line, = ax.semilogy(centres[nz], p[nz], "o-", ms=3, lw=1.0,
                            label=f"depth {d} rows (⟨f⟩ = {dist.mean_force[j]:.3g} w)")
        t = dist.tail[j]
        qq = np.linspace(t.q_min, dist.edges[-1], 40)
        # Exponential tail: P(q) = tail_fraction / q0 exp(-(q - q_min) / q0).
        ax.semilogy(qq, t.tail_fraction / t.exp_scale * np.exp(-(qq - t.q_min) / t.exp_scale),
                    "--", color=line.get_color(), lw=1.0,
                    label=(f"  exp. tail q0 = {t.exp_scale:.2f}; "
                           f"stretched β = {t.stretch_beta:.2f}"))
    ax.set_xlabel(r"normalised force $q = f / \langle f \rangle_{\rm depth}$")
    ax.set_ylabel(r"$P(q)$")
    ax.set_title(f"bond-force distribution, {dist.width} x {dist.height}, "
                 f"{dist.samples} samples", fontsize=10)
    ax.legend(fontsize=7)
    return fig


def plot_amplification(stats):
    """Histogram of the row amplification factors ``log2 a_h`` and ``<log10 N_h>`` versus ``h``.

    Parameters
    ----------
    stats : isostat.pantograph.AmplificationStatistics

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    f = stats.log2_factor
    if f.size:
        lo, hi = np.floor(f.min()) - 0.5, np.ceil(f.max()) + 0.5
        ax.hist(f, bins=np.arange(lo, hi + 0.125, 0.125), density=True, color="#1f77b4")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axvline(1.0, color="#d62728", lw=0.8, ls="--", label="a = 2 (one lever)")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\log_2 a_h$ (row amplification factor)")
    ax.set_ylabel("probability density")
    ax.set_title(f"{stats.width} x {stats.height}, {stats.samples} samples; "
                 f"P(a>1) = {stats.fraction_amplifying:.2f}, P(a<1) = "
                 f"{stats.fraction_reducing:.2f}", fontsize=10)
    ax.legend(fontsize=8)
    h = np.arange(len(stats.mean_log10_front))
    bx.plot(h, stats.mean_log10_front, "-", color="#1f77b4", label=r"$\langle\log_{10} N_h\rangle$")
    bx.plot(h, stats.lyapunov_log10 * h, ":", color="k",
            label=f"slope ⟨log10 a⟩ = {stats.lyapunov_log10:.4f} per row")
    bx.set_xlabel("h (rows above the stretched bond)")
    bx.set_ylabel(r"$\langle \log_{10} N_h \rangle$ (front norm, units of ε)")
    bx.legend(fontsize=8)
    return fig
