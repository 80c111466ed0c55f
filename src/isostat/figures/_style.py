"""Shared matplotlib set-up for the figure modules (imported only by plot stages)."""

from __future__ import annotations

from isostat.io import atomic_savefig


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 150, "font.size": 10,
                         "axes.labelsize": 11, "legend.fontsize": 9, "axes.grid": True,
                         "grid.alpha": 0.3})
    return plt


def save_figure(fig, workdir):
    """Lay out, write ``workdir/figure.png`` and close ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = workdir / "figure.png"
    atomic_savefig(fig, out, bbox_inches="tight")
    plt.close(fig)
    return out


def note_samples(ax, text: str, *, loc: str = "lower right"):
    """Print the ensemble size (e.g. ``"n = 60 realisations per point"``) inside ``ax``.

    Every figure states how many independent realisations stand behind its
    points, on the figure itself and not only in ``data.json``.
    """
    corners = {"lower right": (0.98, 0.02, "right", "bottom"),
               "lower left": (0.02, 0.02, "left", "bottom"),
               "upper right": (0.98, 0.98, "right", "top"),
               "upper left": (0.02, 0.98, "left", "top")}
    if loc not in corners:
        raise ValueError(f"loc must be one of {sorted(corners)}, got {loc!r}")
    x, y, ha, va = corners[loc]
    return ax.text(x, y, text, transform=ax.transAxes, ha=ha, va=va, fontsize=8,
                   bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7", "alpha": 0.85})
