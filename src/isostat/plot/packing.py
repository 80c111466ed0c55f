"""Pictures of a packing's contact network (matplotlib is imported inside the functions only).

The compute stage is :func:`isostat.packing.analysis.analyze_packing`; this
module only reads its record.
"""

from __future__ import annotations

from isostat.io import atomic_savefig

__all__ = ["plot_contact_network"]


def plot_contact_network(packing, analysis, ax=None, *, path=None, cmap: str = "tab20"):
    """Draw the grains (grey disks) and the contacts coloured by rigid cluster.

    Parameters
    ----------
    packing : isostat.packing.gravity.Packing
    analysis : isostat.packing.analysis.PackingAnalysis
        Of this packing; its pebble-game cluster labels colour the contacts
        (one colour per rigid cluster; the floor's cluster included).
    ax : matplotlib Axes, optional
        Drawn into a new figure when omitted.
    path : str or path-like, optional
        Save the figure there (PNG by suffix) and close it.
    cmap : str
        Colour map cycling over the clusters.

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Moukarzel (1998), Fig. "packs".
    """
    import matplotlib

    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import EllipseCollection, LineCollection

    pos = np.asarray(packing.positions)
    width = float(packing.width)
    top = float(pos[:, 1].max() + packing.diameters.max())
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 7 * max(0.3, min(3.0, top / width))))
    else:
        fig = ax.figure
    d = np.asarray(packing.diameters)
    ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=pos,
                                        offset_transform=ax.transData, facecolors="0.88",
                                        edgecolors="0.6", linewidths=0.3))
    fw = analysis.framework
    if fw is not None and fw.n_bonds > 1:
        jp = np.asarray(fw.positions)
        bonds = np.asarray(fw.bonds)[1:]          # bond 0 is the anchor
        a = jp[bonds[:, 0]]
        v = np.asarray(fw.bond_vectors())[1:]
        segs = np.stack([a, a + v], axis=1)
        labels = np.asarray(analysis.rigidity.cluster_labels)[1:]
        colours = plt.get_cmap(cmap)(labels % plt.get_cmap(cmap).N)
        redundant = np.zeros(fw.n_bonds, dtype=bool)
        redundant[np.asarray(analysis.rigidity.redundant, dtype=np.int64)] = True
        lw = np.where(redundant[1:], 2.2, 1.1)
        ax.add_collection(LineCollection(segs, colors=colours, linewidths=lw))
    ax.axhline(0.0, color="k", lw=1.5)
    ax.set_xlim(-0.5, width + 0.5)
    ax.set_ylim(-0.3, top + 0.3)
    ax.set_aspect("equal")
    c = analysis.count
    ax.set_title(f"{c.n_grains} grains, {c.contacts} contacts, excess {c.excess_contacts}, "
                 f"{analysis.rigid_clusters} rigid cluster(s)", fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    if path is not None:
        atomic_savefig(fig, path, dpi=120)
        plt.close(fig)
    return fig

