"""Shared matplotlib set-up for the figure modules (imported only by plot stages)."""

from __future__ import annotations

import io
import math
import re
import threading
from contextlib import contextmanager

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


#: Superscript forms of the characters in a tick label's exponent.
_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
#: matplotlib's log-axis tick label ``$\mathdefault{M\times10^{E}}$`` (mantissa optional).
_SCI_LABEL = re.compile(r"^\$\\mathdefault\{(?:(.+?)\\times)?10\^\{(-?\d+)\}\}\$$")
#: A label that is a plain number in mathtext (``$\mathdefault{1}$``).
_PLAIN_LABEL = re.compile(r"^\$\\mathdefault\{([0-9.]+)\}\$$")


def plain_log_labels(fig) -> None:
    """Label every log axis of ``fig`` in plain text (``10⁻³``, ``2×10⁻³``) instead of mathtext.

    The ticks labelled are matplotlib's own (its log formatters decide, as before); only
    the label's text changes, from a mathtext string (parsed and laid out as a formula for
    every label and layout pass, a large share of a figure's plot stage) to the same number
    with Unicode superscripts in the axes' ordinary font.  Call it once the axes' scales are
    final (setting a scale installs fresh formatters).
    """
    from matplotlib import ticker

    class Plain(ticker.Formatter):
        """matplotlib's formatter ``inner``, its labels in plain text."""

        def __init__(self, inner):
            self.inner = inner

        def set_axis(self, axis):
            super().set_axis(axis)
            self.inner.set_axis(axis)

        def set_locs(self, locs):
            self.inner.set_locs(locs)

        def __call__(self, x, pos=None):
            return plain_label(self.inner(x, pos))

        def format_data(self, value):
            return plain_label(self.inner.format_data(value))

        def format_data_short(self, value):
            return self.inner.format_data_short(value)

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log":
                continue
            major, minor = axis.get_major_formatter(), axis.get_minor_formatter()
            if isinstance(major, ticker.LogFormatterSciNotation):
                axis.set_major_formatter(Plain(major))
            if isinstance(minor, ticker.LogFormatterSciNotation):
                axis.set_minor_formatter(Plain(minor))


def plain_label(label: str) -> str:
    """``$\\mathdefault{2\\times10^{-3}}$`` → ``2×10⁻³``; any other label unchanged."""
    match = _SCI_LABEL.match(label)
    if match is None:
        plain = _PLAIN_LABEL.match(label)
        return label if plain is None else plain.group(1)
    mantissa, exponent = match.groups()
    power = "10" + exponent.translate(_SUPERSCRIPT)
    return power if mantissa is None else f"{mantissa}×{power}"


#: The runner's plot thread while one runs the plot stages beside the computes
#: (:func:`plot_thread`), else ``None``.
_PLOT_THREAD = None
_PLOT_THREAD_LOCK = threading.Lock()


@contextmanager
def plot_thread(executor):
    """Within: ``executor`` (one thread, the runner's plot thread) takes :func:`paint_early` work.

    The runner opens it where a started pool computes the figures while that thread plots the
    figures already computed: a figure's compute stage can then hand the panels whose data
    are final to the thread (:func:`paint_early`), which paints them while the pool computes
    the rest, instead of in the serial plot stage after the compute.
    """
    global _PLOT_THREAD
    with _PLOT_THREAD_LOCK:
        previous, _PLOT_THREAD = _PLOT_THREAD, executor
    try:
        yield executor
    finally:
        with _PLOT_THREAD_LOCK:
            _PLOT_THREAD = previous


def paint_early(fn, *args):
    """Queue ``fn(*args)`` on the plot thread (:func:`plot_thread`); its future, or ``None``
    (no plot thread: the plot stage then draws everything itself).

    The plot thread runs its work in order, so what a compute stage queues runs before that
    figure's plot stage, which the runner queues only once the compute has returned.
    """
    with _PLOT_THREAD_LOCK:
        executor = _PLOT_THREAD
    return None if executor is None else executor.submit(fn, *args)


class Painting:
    """A figure painted a few axes at a time onto its one canvas, its layout fixed first.

    ``Painting(fig, layout)`` applies ``fig.subplots_adjust(**layout)`` (every axes created
    later, twins included, takes its place from those parameters) and paints the figure's
    background; :meth:`paint` paints given axes (each with its children: legends, texts)
    and measures their tight boxes on the same renderer; :func:`save_figure` with
    ``painting=`` paints the axes not painted yet and cuts the picture to the union of the
    boxes.  Axes are painted as ``Figure.draw`` paints them (``apply_aspect``, then ``draw``
    on the canvas's renderer); the picture is that of painting the figure at once as long as
    painted axes do not overlap (their order among themselves then does not matter; a twin
    is painted after the axes it twins) and the figure has no artists of its own besides its
    background (a figure legend or title: :func:`save_figure` then paints the figure again
    at once).
    """

    def __init__(self, fig, layout: dict):
        self.fig = fig
        self.layout = dict(layout)
        fig.subplots_adjust(**self.layout)
        self.renderer = fig.canvas.get_renderer()
        self.renderer.clear()
        fig.patch.draw(self.renderer)
        self.painted: list = []
        self.boxes: list = []

    def paint(self, axes) -> None:
        """Paint ``axes`` (in the order given) and measure their tight boxes."""
        for ax in axes:
            if ax in self.painted:
                raise ValueError("axes painted twice")
            ax.apply_aspect()
            for child in ax.get_children():
                if hasattr(child, "apply_aspect"):
                    child.apply_aspect()
            ax.draw(self.renderer)
            self.painted.append(ax)
            if ax.get_visible():
                self.boxes.append(ax.get_tightbbox(self.renderer))

    def finish(self):
        """Paint the axes not painted yet; ``(painted at once as the figure, box in inches)``:
        whether the canvas holds the whole figure, and the figure's tight box."""
        from matplotlib.transforms import Bbox

        fig = self.fig
        self.paint([ax for ax in fig.axes if ax not in self.painted])
        own = [a for a in fig.get_children() if a is not fig.patch and a not in fig.axes
               and a.get_visible() and a.get_in_layout()]
        boxes = [b for b in self.boxes if np.isfinite(b.width) and np.isfinite(b.height)
                 and (b.width != 0 or b.height != 0)]
        if own or not boxes:
            return False, None
        box = Bbox.union(boxes).transformed(fig.dpi_scale_trans.inverted())
        return True, box


def save_figure(fig, workdir, *, layout: dict | None = None, painting: Painting | None = None):
    """Lay out, write ``workdir/figure.png`` and close ``fig``; returns the path.

    ``layout``: fixed subplot parameters (``fig.subplots_adjust(**layout)``) instead of
    ``tight_layout`` -- for a figure whose labels keep their extent from run to run, the
    values ``tight_layout`` found, written down (it measures every text of the figure, a
    third of some plot stages).  The saved picture is still cut to the tight box, so
    nothing that outgrows them is clipped.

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
    if painting is not None:
        if painting.fig is not fig or (layout is not None and dict(layout) != painting.layout):
            raise ValueError("painting must be of this figure, with this layout")
        png, box = _painted_png(painting)
    else:
        if layout is None:
            fig.tight_layout()
        else:
            fig.subplots_adjust(**layout)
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
    return _cut(fig, box, np.asarray(canvas.buffer_rgba()))


def _painted_png(painting: Painting):
    """:func:`_tight_png` of a :class:`Painting`: its remaining axes painted, the canvas cut
    to the union of the axes' boxes, padded (``(None, None)``: paint it at once again, where
    the figure has artists of its own; ``(None, box)`` where the box leaves the canvas)."""
    import matplotlib as mpl

    fig = painting.fig
    whole, box = painting.finish()
    if not whole or fig.dpi != mpl.rcParams["savefig.dpi"]:
        return None, None
    box = box.padded(mpl.rcParams["savefig.pad_inches"])
    return _cut(fig, box, np.asarray(fig.canvas.buffer_rgba()))


def _cut(fig, box, rgba):
    """``(PNG of rgba cut to box, box)``, or ``(None, box)`` where the box leaves the canvas."""
    width, height = fig.get_size_inches()
    if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height:
        return None, box
    d = fig.dpi
    # rows count from the top; the box's corners in pixels, rounded outwards
    c0, c1 = math.floor(box.x0 * d), math.ceil(box.x1 * d)
    r0, r1 = math.floor((height - box.y1) * d), math.ceil((height - box.y0) * d)
    return _png(rgba[r0:r1, c0:c1], d), box


#: zlib level of the PNGs written by :func:`save_figure` (PIL's default is 6): level 3 writes
#: the quick preset's figures in about half the time, and no larger.
PNG_COMPRESS_LEVEL = 3


def _png(rgba: np.ndarray, dpi: float) -> bytes:
    """PNG bytes of the ``(rows, columns, 4)`` uint8 picture ``rgba`` at ``dpi``.

    An opaque picture (every alpha 255: a figure on its white canvas) is written as RGB, the
    same pixels without the constant alpha channel (a quarter less to compress), at
    :data:`PNG_COMPRESS_LEVEL`: figure 10's 2986 x 2146 picture in 0.23 s instead of 0.53 s,
    1.30 instead of 1.64 MB (figure 7: 0.11 instead of 0.22 s).  Any other picture is written
    as RGBA, as matplotlib's ``imsave`` writes it.
    """
    import matplotlib as mpl
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{mpl.__version__}, https://matplotlib.org/")
    opaque = bool(np.all(rgba[..., 3] == 255))
    pixels = np.ascontiguousarray(rgba[..., :3] if opaque else rgba)
    buf = io.BytesIO()
    Image.fromarray(pixels, "RGB" if opaque else "RGBA").save(
        buf, format="png", dpi=(dpi, dpi), pnginfo=info, compress_level=PNG_COMPRESS_LEVEL)
    return buf.getvalue()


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
