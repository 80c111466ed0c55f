"""Shared matplotlib set-up for the figure modules (imported only by plot stages)."""

from __future__ import annotations

import io
import math

import numpy as np

from isostat.io import atomic_savefig, atomic_write_bytes

#: Resolution of every figure, on screen and saved: one value, so that the layout pass and the
#: drawing share one renderer and its cached text metrics (see :func:`save_figure`).
DPI = 150


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": DPI, "savefig.dpi": DPI, "font.size": 10,
                         "axes.labelsize": 11, "legend.fontsize": 9, "axes.grid": True,
                         "grid.alpha": 0.3})
    return plt


def save_figure(fig, workdir):
    """Lay out, write ``workdir/figure.png`` and close ``fig``; returns the path.

    The picture is what ``savefig(bbox_inches="tight")`` writes -- the tight bounding box of
    everything drawn, padded by ``savefig.pad_inches`` -- with the text laid out once instead
    of three times: ``tight_layout``, the measuring of the box and the painting run at the same
    resolution on the canvas's one renderer (so they share its cached text metrics, which
    are most of the time), and the tight box is cut from that one painting.  Where something
    lies outside the canvas (a legend above the top edge), the box is larger than the
    canvas and ``savefig`` paints the figure onto a canvas of the box's size instead.
    """
    import matplotlib.pyplot as plt

    out = workdir / "figure.png"
    fig.tight_layout()
    png, box = _tight_png(fig)
    if png is None:
        # savefig with the box already measured: no second measuring pass
        atomic_savefig(fig, out, bbox_inches=box if box is not None else "tight")
    else:
        atomic_write_bytes(out, png)
    plt.close(fig)
    return out


def _tight_png(fig):
    """``(PNG bytes, box)`` of ``fig`` drawn once and cut to its padded tight box (inches);
    the PNG is ``None`` where that box is not inside the canvas, both are where the canvas is
    not Agg at the saving resolution."""
    import matplotlib as mpl
    from matplotlib import image

    canvas = fig.canvas
    if not hasattr(canvas, "buffer_rgba") or fig.dpi != mpl.rcParams["savefig.dpi"]:
        return None, None
    # measured on the renderer tight_layout used (its text metrics cached), before painting:
    # where the box leaves the canvas, the one painting is savefig's onto the box's canvas
    box = fig.get_tightbbox(canvas.get_renderer()).padded(mpl.rcParams["savefig.pad_inches"])
    width, height = fig.get_size_inches()
    if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height:
        return None, box
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    d = fig.dpi
    # rows count from the top; the box's corners in pixels, rounded outwards
    c0, c1 = math.floor(box.x0 * d), math.ceil(box.x1 * d)
    r0, r1 = math.floor((height - box.y1) * d), math.ceil((height - box.y0) * d)
    buf = io.BytesIO()
    image.imsave(buf, rgba[r0:r1, c0:c1], format="png", origin="upper", dpi=d)
    return buf.getvalue(), box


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
