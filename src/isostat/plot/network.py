"""Drawing networks and fields (the only library module that imports matplotlib).

Figures are publication quality: labelled axes in units of the bond length,
colour bars with labels, no chart junk.
"""

from __future__ import annotations

import numpy as np

from isostat.lattice.geometry import N_BOUNDARY_ROWS, SQRT3

__all__ = ["draw_network", "CONFIG_COLOURS"]

#: Bond colours by the configuration of the upper site (S, L, R) and for the
#: redundant third bond of an overconstrained site.
CONFIG_COLOURS = {"S": "#1f77b4", "L": "#d62728", "R": "#2ca02c", "redundant": "#7f7f7f"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def draw_network(network, *, field=None, ax=None, cone_apex=None, max_linewidth: float = 4.0,
                 title: str | None = None):
    """Draw a contact network: bonds coloured by configuration, width by force.

    Parameters
    ----------
    network : ContactNetwork
    field : DisplacementField, optional
        Colour sites by ``sign(δy) log10(1 + |δy|)``.
    ax : matplotlib Axes, optional
    cone_apex : (i0, row), optional
        Draw the 120° influence cone of a perturbation at that site.
    max_linewidth : float
        Line width of the most loaded bond (points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    W, H = network.width, network.height
    if ax is None:
        fig, ax = plt.subplots(figsize=(min(12, 1.0 + 0.55 * W * SQRT3 / 1.2),
                                        min(12, 1.0 + 0.55 * H / 2 / 1.2 + 0.5)))
    else:
        fig = ax.figure
    pos = network.lattice.positions()
    b = network.bond_arrays()
    start = pos[b.upper]
    end = start + b.unit            # draw the true short bond even across the periodic seam
    fmax = max(float(b.force.max(initial=0.0)), 1e-300)
    conf = network.config.reshape(-1)[b.upper]
    redundant = network.overconstrained.reshape(-1)[b.upper] & (b.force == 0)
    names = np.array(["S", "L", "R", "S"])[np.minimum(conf, 3)]
    colours = [CONFIG_COLOURS["redundant"] if red else CONFIG_COLOURS[n]
               for n, red in zip(names, redundant)]
    widths = 0.4 + (max_linewidth - 0.4) * b.force / fmax
    styles = ["--" if red else "-" for red in redundant]
    ax.add_collection(LineCollection(np.stack([start, end], axis=1), colors=colours,
                                     linewidths=widths, linestyles=styles, capstyle="round"))
    boundary = np.arange(N_BOUNDARY_ROWS * W)
    ax.scatter(pos[boundary, 0], pos[boundary, 1], s=30, c="#444444", marker="s", zorder=3,
               label="fixed boundary")
    free = np.arange(N_BOUNDARY_ROWS * W, H * W)
    if field is not None:
        dy = field.dy.reshape(-1)[free]
        value = np.sign(dy) * np.log10(1.0 + np.abs(dy))
        vmax = max(float(np.abs(value).max()), 1e-12)
        sc = ax.scatter(pos[free, 0], pos[free, 1], c=value, cmap="coolwarm", vmin=-vmax,
                        vmax=vmax, s=28, zorder=4, edgecolors="k", linewidths=0.3)
        fig.colorbar(sc, ax=ax, shrink=0.8, label=r"sign$(\delta y)\,\log_{10}(1+|\delta y|)$")
    else:
        ax.scatter(pos[free, 0], pos[free, 1], s=12, c="k", zorder=4)
    if cone_apex is not None:
        i0, row = cone_apex
        x0, y0 = SQRT3 * (i0 + 0.5 * (row % 2)), 0.5 * row
        top = 0.5 * (H - 1)
        dh = 2 * (top - y0)
        for sgn in (-1, 1):
            ax.plot([x0, x0 + sgn * SQRT3 * dh / 2], [y0, top], "k:", lw=1.2)
        ax.scatter([x0], [y0], marker="*", s=220, c="gold", edgecolors="k", zorder=5,
                   label="perturbed site")
    handles = [Line2D([], [], color=CONFIG_COLOURS[k], lw=2, label=k) for k in ("S", "L", "R")]
    if network.n_overconstrained:
        handles.append(Line2D([], [], color=CONFIG_COLOURS["redundant"], lw=1.5, ls="--",
                              label="redundant (overconstraint)"))
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    ax.set_xlim(-1.0, W * SQRT3 + 0.5)
    ax.set_ylim(-0.5, 0.5 * H)
    ax.set_aspect("equal")
    ax.set_xlabel("x (bond lengths)")
    ax.set_ylabel("y (bond lengths)")
    ax.set_title(title or f"contact network {W} x {H}; line width ∝ force")
    return fig
