"""Pictures of rigidity data (matplotlib is imported inside the functions only).

The compute stage is :func:`isostat.rigidity.percolation.backbone_near_pc`; this module
only reads its record.
"""

from __future__ import annotations

__all__ = ["plot_backbone"]


def plot_backbone(data, ax=None, *, show_floppy: bool = True, cmap: str = "tab20"):
    """Draw a backbone: overconstrained clusters (thick) joined by cutting bonds (thin red).

    Parameters
    ----------
    data : isostat.rigidity.percolation.BackboneData
    ax : matplotlib Axes, optional
        Drawn into a new figure when omitted.
    show_floppy : bool
        Also draw the present bonds outside the backbone, in light grey.
    cmap : str
        Colour map cycling over the overconstrained clusters.

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Moukarzel (1998), Fig. "backbone".
    """
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 7 * np.sqrt(3) / 2))
    else:
        fig = ax.figure
    seg = data.positions[data.bonds]                       # (m, 2, 2)
    if show_floppy:
        rest = ~data.backbone
        ax.add_collection(LineCollection(seg[rest], colors="0.85", linewidths=0.5, zorder=1))
    over = data.overconstrained
    colours = plt.get_cmap(cmap)(data.stressed_clusters[over] % 20)
    ax.add_collection(LineCollection(seg[over], colors=colours, linewidths=2.2, zorder=2))
    ax.add_collection(LineCollection(seg[data.cutting], colors="crimson", linewidths=0.9, zorder=3))
    ax.set_xlim(data.positions[:, 0].min() - 0.5, data.positions[:, 0].max() + 0.5)
    ax.set_ylim(data.positions[:, 1].min() - 0.5, data.positions[:, 1].max() + 0.5)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(f"rigid backbone, L = {data.size}, p = {data.p:.4f}: "
                 f"{int(over.sum())} overconstrained bonds (thick), "
                 f"{data.n_cutting} cutting bonds (red)", fontsize=9)
    return fig
