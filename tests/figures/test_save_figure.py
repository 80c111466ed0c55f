"""``save_figure``: the picture of ``savefig(bbox_inches="tight")`` from one layout and one
painting (issue 25, part 7), checked bit for bit against matplotlib's own saves."""

from __future__ import annotations

import io
import math
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.transforms import Bbox

from isostat.figures import _style

plt = _style.pyplot()
Image = pytest.importorskip("PIL.Image")


def _figure(legend_above: bool):
    fig, axs = plt.subplots(1, 2, figsize=(6, 3))
    for k, ax in enumerate(axs):
        ax.semilogy(np.arange(1, 20), np.arange(1, 20) ** (k + 1), "o-", label=f"curve {k}")
        ax.set_xlabel(r"$h$ (rows)")
        ax.set_title(f"({'ab'[k]}) a title", fontsize=9)
    # an axes legend below its axes: inside tight_layout's reach
    axs[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=8)
    if legend_above:        # a figure legend above the top edge: outside the canvas
        fig.legend(*axs[1].get_legend_handles_labels(), loc="lower center",
                   bbox_to_anchor=(0.5, 1.0))
    return fig


def _reference(fig):
    """``savefig`` of ``fig`` laid out by ``tight_layout``, cut to matplotlib's own tight box
    (``get_tightbbox`` padded by ``savefig.pad_inches``) widened to whole pixels, and that box
    (inches) unwidened."""
    fig.tight_layout()
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(
        plt.rcParams["savefig.pad_inches"])
    d = fig.dpi
    height = fig.get_size_inches()[1]
    c0, c1 = math.floor(box.x0 * d), math.ceil(box.x1 * d)
    r0, r1 = math.floor((height - box.y1) * d), math.ceil((height - box.y0) * d)
    snapped = Bbox([[c0 / d, height - r1 / d], [c1 / d, height - r0 / d]])
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches=snapped)
    return np.asarray(Image.open(buf).convert("RGBA")), box


def test_save_figure_is_bit_for_bit_savefig_of_the_tight_box_on_whole_pixels(tmp_path):
    ref, box = _reference(_figure(False))
    out = _style.save_figure(_figure(False), tmp_path)
    got = np.asarray(Image.open(out).convert("RGBA"))
    assert got.shape == ref.shape and np.array_equal(got, ref)
    # the box, widened by less than a pixel on each side
    assert abs(got.shape[0] - box.height * _style.DPI) < 2
    assert abs(got.shape[1] - box.width * _style.DPI) < 2


def test_save_figure_fits_what_sticks_out_of_the_canvas_as_savefig_tight_does(tmp_path):
    ref = _figure(True)
    ref.tight_layout()
    buf = io.BytesIO()
    ref.savefig(buf, format="png", bbox_inches="tight")
    want = np.asarray(Image.open(buf).convert("RGBA"))
    fig = _figure(True)
    height = fig.get_size_inches()[1]
    got = np.asarray(Image.open(_style.save_figure(fig, tmp_path)).convert("RGBA"))
    assert got.shape[0] > height * _style.DPI      # taller than the canvas: the legend is in it
    assert got.shape == want.shape and np.array_equal(got, want)


def test_reproduce_of_one_figure_imports_only_that_figure_module():
    code = ("import sys; import isostat.figures.runner as r; r.estimated_resources('quick', [7]); "
            "mods = sorted(m for m in sys.modules if m.startswith('isostat.figures.')); "
            "print(mods)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "isostat.figures.response" in out
    for other in ("stiffness", "crossover", "rigidity_backbone", "instability", "ladder"):
        assert f"isostat.figures.{other}'" not in out


def _tick_texts(fig):
    fig.canvas.draw()
    return [[t.get_text() for t in ticks] for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)
            for ticks in (axis.get_majorticklabels(), axis.get_minorticklabels())]


@pytest.mark.parametrize("limits", [(1e-5, 3e1), (2e-3, 3e-2)])   # many decades; one decade
def test_plain_log_labels_label_the_same_ticks_with_the_same_numbers(limits):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(6, 3))
    ax.set_yscale("log")
    ax.set_ylim(*limits)
    bx.plot([0, 1], [0, 1])                      # a linear axis: left alone
    before = _tick_texts(fig)
    _style.plain_log_labels(fig)
    after = _tick_texts(fig)
    plt.close(fig)
    assert len(before) == len(after) and any("$" in t for ts in before for t in ts)
    assert not any("$" in t for ts in after for t in ts)
    # every label is the tick's own value, read back from the plain text
    sup = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
    for b, a in zip(before, after):
        assert [bool(t) for t in b] == [bool(t) for t in a]      # the same ticks labelled
        for tb, ta in zip(b, a):
            if not tb.startswith("$"):
                assert ta == tb                   # not a mathtext label: unchanged
            elif ta:
                mant, _, power = ta.rpartition("×")
                value = float(mant or 1) * 10.0 ** int(power.removeprefix("10").translate(sup))
                inner = tb.removeprefix("$\\mathdefault{").removesuffix("}$")
                m2, _, p2 = inner.rpartition("\\times")
                assert value == float(m2 or 1) * 10.0 ** int(p2[4:-1])


def test_save_figure_with_a_fixed_layout_is_the_tight_box_of_those_subplot_parameters(
        tmp_path, monkeypatch):
    layout = {"left": 0.1, "right": 0.95, "bottom": 0.3, "top": 0.9, "wspace": 0.3}
    ref = _figure(False)
    ref.subplots_adjust(**layout)
    buf = io.BytesIO()
    ref.savefig(buf, format="png", bbox_inches="tight")
    want = np.asarray(Image.open(buf).convert("RGBA"))
    fig = _figure(False)

    def no_tight_layout(*a, **k):
        raise AssertionError("tight_layout called with a fixed layout")

    monkeypatch.setattr(fig, "tight_layout", no_tight_layout)
    got = np.asarray(Image.open(_style.save_figure(fig, tmp_path, layout=layout))
                     .convert("RGBA"))
    sp = fig.subplotpars
    assert (sp.left, sp.right, sp.bottom, sp.top, sp.wspace) == (0.1, 0.95, 0.3, 0.9, 0.3)
    # matplotlib's tight box is fractional; ours is widened to whole pixels (< 1 px a side)
    assert abs(got.shape[0] - want.shape[0]) <= 2 and abs(got.shape[1] - want.shape[1]) <= 2


def test_an_opaque_picture_is_written_as_rgb_with_the_same_pixels_and_any_other_as_rgba():
    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, size=(40, 60, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    img = Image.open(io.BytesIO(_style._png(rgba, 150)))
    assert img.mode == "RGB" and round(img.info["dpi"][0]) == 150
    assert np.array_equal(np.asarray(img.convert("RGBA")), rgba)
    rgba[5, 7, 3] = 254                          # one pixel not opaque: the alpha is kept
    img = Image.open(io.BytesIO(_style._png(rgba, 150)))
    assert img.mode == "RGBA" and np.array_equal(np.asarray(img), rgba)
