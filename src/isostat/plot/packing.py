"""Pictures of a packing's contact network (matplotlib is imported inside the functions only).

The compute stage is :func:`isostat.packing.analysis.analyze_packing`; this
module only reads its record.
"""

from __future__ import annotations

from isostat.io import atomic_savefig
from isostat.packing.isotropic import count_isotropic_contacts, find_isotropic_contacts
from isostat.packing.vtk import contact_rigid_clusters, grain_rigid_clusters

__all__ = ["plot_contact_network", "plot_forces_chains_clusters", "plot_isotropic_packing"]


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

    Notes
    -----
    An analysis made with ``regions=True`` (``isostat analyze --regions``) also draws
    the overconstrained region of every redundant contact as an orange halo.

    References
    ----------
    Moukarzel (1998), Fig. "packs" and Fig. "networks"b (overconstrained regions).
    """
    import matplotlib

    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.lines import Line2D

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
        in_region = _region_bonds(analysis, fw.n_bonds)[1:]
        if in_region.any():             # --regions: the overconstrained regions, under a halo
            ax.add_collection(LineCollection(segs[in_region], colors="orange",
                                             linewidths=6.0, alpha=0.55, zorder=0.5))
        ax.add_collection(LineCollection(segs, colors=colours, linewidths=lw))
        if analysis.regions is not None:
            ax.legend(handles=[
                Line2D([], [], color="0.3", lw=1.1, label="contact (colour: rigid cluster)"),
                Line2D([], [], color="0.3", lw=2.2, label="redundant contact"),
                Line2D([], [], color="orange", lw=6, alpha=0.55,
                       label=(f"overconstrained regions ({len(analysis.regions)}, "
                              f"{int(in_region.sum())} contacts)" if len(analysis.regions)
                              else "overconstrained regions: none"))],
                loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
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



def plot_forces_chains_clusters(packing, analysis, contacts, chains=None, ax=None, *, path=None,
                                cmap: str = "tab20"):
    """One picture of a packing: contact forces, force chains and rigid clusters.

    Grains are disks filled with the colour of their rigid cluster (light; grey when a
    grain's contacts lie in several clusters, white with a dashed rim for a rattler).
    Every contact is a line from centre to centre (to the floor below the grain for a
    floor contact; across a periodic side from both ends, clipped at the sides, and a
    grain that crosses a side is drawn on both) whose width is
    proportional to ``|force|``: compressive contacts solid dark grey, tensile ones
    dashed blue, force-chain links (``chains.contact_chain >= 0``) solid red on top.
    The title gives the grains, the contacts against the Maxwell count and the
    isostatic verdict.

    Parameters
    ----------
    packing : isostat.packing.gravity.Packing
    analysis : isostat.packing.analysis.PackingAnalysis
        Of ``contacts``.
    contacts : isostat.packing.contacts.PackingContacts
    chains : isostat.packing.stress.ForceChains, optional
        Of ``contacts``; no chain drawn when omitted.
    ax : matplotlib Axes, optional
    path : str or path-like, optional
        Save the figure exactly there (format by suffix, else PNG) and close it.
    cmap : str
        Qualitative colour map cycling over the rigid clusters.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    pos = np.asarray(packing.positions, dtype=float)
    d = np.asarray(packing.diameters, dtype=float)
    width = float(packing.width)
    n = len(pos)
    top = float((pos[:, 1] + 0.5 * d).max()) if n else 1.0
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 1.6 + 6.4 * max(0.3, min(3.0, top / width))))
    else:
        fig = ax.figure
    rattler = np.asarray(analysis.count.rattlers, dtype=bool)
    ccl = contact_rigid_clusters(analysis, contacts)
    gcl = grain_rigid_clusters(n, contacts, ccl)
    cm = plt.get_cmap(cmap)
    ncol = getattr(cm, "N", 20)
    face = np.tile(np.array([0.85, 0.85, 0.85, 1.0]), (n, 1))
    inc = gcl >= 0
    if inc.any():
        face[inc] = cm(gcl[inc] % ncol)
        face[inc, :3] = 0.45 * face[inc, :3] + 0.55       # light: the lines stay readable
    face[rattler] = (1.0, 1.0, 1.0, 1.0)
    # periodic sides: a grain that crosses one is drawn on both (clipped at x = 0, width)
    xs, ds, fs, rs = [pos], [d], [face], [rattler]
    for shift in (-width, width):
        cross = (pos[:, 0] + shift - 0.5 * d < width) & (pos[:, 0] + shift + 0.5 * d > 0)
        xs.append(pos[cross] + [shift, 0.0])
        ds.append(d[cross])
        fs.append(face[cross])
        rs.append(rattler[cross])
    xs, ds, fs, rs = (np.concatenate(v) for v in (xs, ds, fs, rs))
    ax.add_collection(PatchCollection(
        [Circle(xy, 0.5 * di) for xy, di in zip(xs, ds)], facecolors=fs,
        edgecolors=np.where(rs[:, None], 0.3, 0.55).repeat(3, 1), linewidths=0.4,
        linestyles=["--" if r else "-" for r in rs], zorder=1))
    ci, cj = np.asarray(contacts.i), np.asarray(contacts.j)
    force = np.asarray(contacts.force, dtype=float)
    a = pos[ci] if len(ci) else np.zeros((0, 2))
    b = np.empty_like(a)
    fl = cj < 0
    b[fl] = np.column_stack([a[fl, 0], np.zeros(int(fl.sum()))])
    gg = ~fl
    br = pos[cj[gg]] - a[gg]
    br[:, 0] -= width * np.round(br[:, 0] / width)
    b[gg] = a[gg] + br
    segs = np.stack([a, b], axis=1)
    # a contact across a periodic side is drawn from both ends (each half clipped at the side)
    wrap = np.zeros(len(ci), dtype=bool)
    wrap[np.nonzero(gg)[0]] = (b[gg, 0] < 0) | (b[gg, 0] > width)
    back = np.stack([pos[cj[wrap]], pos[cj[wrap]] - (segs[wrap, 1] - segs[wrap, 0])], axis=1)
    segs = np.concatenate([segs, back])
    force = np.concatenate([force, force[wrap]])
    src = np.concatenate([np.arange(len(ci)), np.nonzero(wrap)[0]])
    fmax = float(np.max(np.abs(force))) if len(force) else 0.0
    scale = 4.0 / fmax if fmax > 0 else 0.0
    lw = np.clip(np.abs(force) * scale, 0.15, None)
    in_chain = (np.asarray(chains.contact_chain)[src] >= 0) if chains is not None else \
        np.zeros(len(force), dtype=bool)
    tensile = force < 0
    comp = ~tensile & ~in_chain
    in_region = _region_contacts(analysis, contacts, rattler)
    halo = in_region[src]
    if halo.any():                      # --regions: the overconstrained regions
        ax.add_collection(LineCollection(segs[halo], colors="orange", linewidths=lw[halo] + 5,
                                         alpha=0.5, zorder=1.5, capstyle="round"))
    ax.add_collection(LineCollection(segs[comp], colors="0.2", linewidths=lw[comp], zorder=2,
                                     capstyle="round"))
    if tensile.any():
        ax.add_collection(LineCollection(segs[tensile], colors="tab:blue", linewidths=lw[tensile],
                                         linestyles="--", zorder=3))
    chain_c = in_chain & ~tensile
    if chain_c.any():
        ax.add_collection(LineCollection(segs[chain_c], colors="crimson", linewidths=lw[chain_c],
                                         zorder=4, capstyle="round"))
    ax.axhline(0.0, color="k", lw=1.5, zorder=0)
    # a periodic box: draw its sides so that the wrapped contacts read as such
    ax.set_xlim(0.0, width)
    ax.set_ylim(-0.4, top + 0.4)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    c = analysis.count
    verdict = "isostatic" if analysis.isostatic else (
        f"not isostatic: {analysis.redundant_bonds} redundant, {analysis.floppy_modes} floppy")
    ax.set_title(f"N = {c.n_grains} grains ({c.n_rattlers} rattlers), {c.contacts} contacts "
                 f"(Maxwell count {c.maxwell_count}): {verdict}\n"
                 f"{analysis.rigid_clusters} rigid cluster(s); line width \u221d |force|, "
                 f"max {fmax:.3g} w", fontsize=9)
    handles = [Line2D([], [], color="0.2", lw=2.5, label="compressive contact"),
               Line2D([], [], color="tab:blue", lw=2.5, ls="--", label="tensile contact")]
    if chains is not None:
        handles.append(Line2D([], [], color="crimson", lw=2.5,
                              label=f"force chain ({chains.n_chains})"))
    sizes = np.bincount(gcl[inc], minlength=0) if inc.any() else np.zeros(0, dtype=np.int64)
    for lab in np.argsort(-sizes, kind="stable")[:4]:
        if sizes[lab] == 0:
            break
        col = np.array(cm(lab % ncol))
        col[:3] = 0.45 * col[:3] + 0.55
        handles.append(Patch(facecolor=col, edgecolor="0.55",
                             label=f"rigid cluster {lab} ({sizes[lab]} grains)"))
    if int(np.count_nonzero(sizes)) > 4:
        handles.append(Patch(facecolor="none", edgecolor="none",
                             label=f"... {int(np.count_nonzero(sizes)) - 4} more clusters"))
    if (~inc & ~rattler).any():
        handles.append(Patch(facecolor=(0.85, 0.85, 0.85), edgecolor="0.55",
                             label="grain in several clusters / none"))
    if rattler.any():
        handles.append(Patch(facecolor="white", edgecolor="0.3", ls="--", label="rattler"))
    if analysis.regions is not None:
        handles.append(Line2D([], [], color="orange", lw=6, alpha=0.5,
                              label=(f"overconstrained regions ({len(analysis.regions)}, "
                                     f"{int(in_region.sum())} contacts)"
                                     if len(analysis.regions)
                                     else "overconstrained regions: none")))
    return _legend_and_save(fig, ax, handles, path, plt)



def _legend_and_save(fig, ax, handles, path, plt):
    """The packing drawings' legend (outside the axes, right) and optional write to ``path``."""
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              frameon=False)
    if path is not None:
        atomic_savefig(fig, path, dpi=130)
        plt.close(fig)
    return fig

def _region_bonds(analysis, n_bonds: int):
    """Bonds of the framework in some overconstrained region, shape (n_bonds,), bool."""
    import numpy as np

    out = np.zeros(n_bonds, dtype=bool)
    if getattr(analysis, "regions", None) is not None and len(analysis.regions):
        out[np.asarray(analysis.regions.bonds, dtype=np.int64)] = True
    return out


def _region_contacts(analysis, contacts, rattler):
    """Contacts in some overconstrained region, shape (m,), bool: the framework's bonds
    after the anchor (bond 0) are the contacts between non-rattlers, in order."""
    import numpy as np

    ci, cj = np.asarray(contacts.i), np.asarray(contacts.j)
    out = np.zeros(len(ci), dtype=bool)
    fw = analysis.framework
    if getattr(analysis, "regions", None) is None or fw is None or not len(ci):
        return out
    alive = ~rattler[ci] & ((cj < 0) | ~rattler[np.maximum(cj, 0)])
    bonds = _region_bonds(analysis, fw.n_bonds)[1:]
    if len(bonds) == int(alive.sum()):
        out[np.nonzero(alive)[0][bonds]] = True
    return out


def plot_isotropic_packing(packing, contacts=None, ax=None, *, path=None):
    """An isotropic packing in its periodic box, contact forces as line widths.

    Grains are disks (their periodic images drawn where they cross the box, clipped at
    its sides; rattlers white with a dashed rim); every contact is a line from centre
    to centre along the minimum image, drawn from both ends where it crosses a side,
    of width proportional to its force.

    Parameters
    ----------
    packing : isostat.packing.isotropic.IsotropicPacking
    contacts : isostat.packing.contacts.PackingContacts, optional
        Default :func:`isostat.packing.isotropic.find_isotropic_contacts`.
    ax : matplotlib Axes, optional
    path : str or path-like, optional
        Save the figure exactly there (format by suffix) and close it.

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    O'Hern, Silbert, Liu & Nagel, Phys. Rev. E 68, 011306 (2003).
    """
    import matplotlib

    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    if contacts is None:
        contacts = find_isotropic_contacts(packing)
    count = count_isotropic_contacts(packing, contacts)
    L = float(packing.box)
    pos = np.asarray(packing.positions, dtype=float) % L
    d = np.asarray(packing.diameters, dtype=float)
    rattler = np.asarray(count.rattlers, dtype=bool)
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.8, 6.4))
    else:
        fig = ax.figure
    circles, faces, dashed = [], [], []
    for sx in (-L, 0.0, L):
        for sy in (-L, 0.0, L):
            shifted = pos + [sx, sy]
            inside = ((shifted[:, 0] + 0.5 * d > 0) & (shifted[:, 0] - 0.5 * d < L)
                      & (shifted[:, 1] + 0.5 * d > 0) & (shifted[:, 1] - 0.5 * d < L))
            for g in np.nonzero(inside)[0]:
                circles.append(Circle(shifted[g], 0.5 * d[g]))
                faces.append("white" if rattler[g] else ("0.80" if d[g] > d.min() * 1.2
                                                         else "0.90"))
                dashed.append(bool(rattler[g]))
    ax.add_collection(PatchCollection(circles, facecolors=faces, edgecolors="0.45",
                                      linewidths=0.4,
                                      linestyles=["--" if r else "-" for r in dashed],
                                      zorder=1))
    ci, cj = np.asarray(contacts.i), np.asarray(contacts.j)
    force = np.asarray(contacts.force, dtype=float)
    branch = pos[cj] - pos[ci]
    branch -= L * np.round(branch / L)
    a = pos[ci]
    segs = np.stack([a, a + branch], axis=1)
    out = ((a + branch) < 0).any(axis=1) | ((a + branch) > L).any(axis=1)
    back = np.stack([pos[cj[out]], pos[cj[out]] - branch[out]], axis=1)
    segs = np.concatenate([segs, back])
    f = np.concatenate([force, force[out]])
    fmax = float(f.max()) if len(f) else 0.0
    lw = np.clip(4.0 * f / fmax, 0.15, None) if fmax > 0 else np.full(len(f), 0.5)
    ax.add_collection(LineCollection(segs, colors="0.15", linewidths=lw, capstyle="round",
                                     zorder=2))
    ax.plot([0, L, L, 0, 0], [0, 0, L, L, 0], color="k", lw=1.0, zorder=3)
    ax.set_xlim(0, L)
    ax.set_ylim(0, L)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mean grain diameters)")
    ax.set_ylabel("y (mean grain diameters)")
    unit = "k d" if packing.contact == "harmonic" else "k d^{3/2}"
    ax.set_title(f"N = {count.n_grains} grains ({count.n_rattlers} rattlers), "
                 f"{count.contacts} contacts (Maxwell count {count.maxwell_count}); "
                 f"p = {packing.pressure:.3g} k, $\\phi$ = {packing.packing_fraction:.4f}\n"
                 f"periodic box; line width \u221d contact force (max {fmax:.3g} ${unit}$)",
                 fontsize=9)
    handles = [Line2D([], [], color="0.15", lw=3, label="contact (width \u221d force)"),
               Patch(facecolor="0.80", edgecolor="0.45", label="large grain"),
               Patch(facecolor="0.90", edgecolor="0.45", label="small grain")]
    if rattler.any():
        handles.append(Patch(facecolor="white", edgecolor="0.45", ls="--", label="rattler"))
    return _legend_and_save(fig, ax, handles, path, plt)
