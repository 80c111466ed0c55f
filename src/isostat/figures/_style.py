"""Shared matplotlib set-up for the figure modules (imported only by plot stages)."""

from __future__ import annotations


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
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
