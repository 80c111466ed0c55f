"""Panels painted a few at a time (``_style.Painting``, ``paint_early``): the picture of
painting the figure at once, bit for bit; work queued on the runner's plot thread (issue 25,
part 7: figure 7's panels whose data are final are painted while the pool computes the rest)."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from isostat.figures import _style

plt = _style.pyplot()
Image = pytest.importorskip("PIL.Image")

LAYOUT = {"left": 0.08, "right": 0.92, "bottom": 0.25, "top": 0.88, "wspace": 0.45}


def _panel(ax, k: int) -> list:
    """Panel k of a test figure (a log axis, mathtext, a legend below, a twin); its axes."""
    x = np.arange(1, 30)
    ax.semilogy(x, x ** (k + 1.5), "o-", ms=3, label=f"curve {k}")
    ax.fill_between(x, x ** (k + 1.0), x ** (k + 2.0), alpha=0.2)
    ax.set_xlabel(r"$\langle h\rangle$ (rows)")
    ax.set_title(f"({'abc'[k]}) panel title", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=8)
    tw = ax.twinx()
    tw.plot(x, np.sqrt(x), "s--", color="C1")
    tw.set_ylabel("twin axis", color="C1")
    return [ax, tw]


def _figure():
    fig, axs = plt.subplots(1, 3, figsize=(9, 3))
    fig.subplots_adjust(**LAYOUT)
    return fig, axs


def _pixels(path):
    return np.asarray(Image.open(path).convert("RGBA"))


def test_a_figure_painted_panel_by_panel_is_the_figure_painted_at_once(tmp_path):
    fig, axs = _figure()
    for k, ax in enumerate(axs):
        _panel(ax, k)
    _style.plain_log_labels(fig)
    (tmp_path / "once").mkdir()
    want = _pixels(_style.save_figure(fig, tmp_path / "once", layout=LAYOUT))

    fig, axs = _figure()
    painting = _style.Painting(fig, LAYOUT)
    early = _panel(axs[2], 2)                  # the last panel first, then the first
    _style.plain_log_labels(fig)
    painting.paint(early)
    first = _panel(axs[0], 0)
    _style.plain_log_labels(fig)               # (an axes is painted as it stands)
    painting.paint(first)
    _panel(axs[1], 1)                          # left to save_figure
    _style.plain_log_labels(fig)
    (tmp_path / "parts").mkdir()
    got = _pixels(_style.save_figure(fig, tmp_path / "parts", layout=LAYOUT, painting=painting))
    assert got.shape == want.shape and np.array_equal(got, want)
    with pytest.raises(ValueError, match="painted twice"):
        painting.paint(early)


def test_a_painted_figure_with_a_figure_legend_is_painted_again_at_once(tmp_path):
    """A figure-level artist (here a legend above the canvas) is not an axes' child: the
    picture is then ``savefig``'s of the whole figure, the same as without a painting."""
    pictures = []
    for part in ("once", "parts"):
        fig, axs = _figure()
        painting = _style.Painting(fig, LAYOUT) if part == "parts" else None
        for k, ax in enumerate(axs):
            drawn = _panel(ax, k)
            if painting is not None and k == 0:
                painting.paint(drawn)
        fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center",
                   bbox_to_anchor=(0.5, 1.0))
        (tmp_path / part).mkdir()
        pictures.append(_pixels(_style.save_figure(fig, tmp_path / part, layout=LAYOUT,
                                                   painting=painting)))
    assert pictures[0].shape[0] > 3 * _style.DPI       # the legend above the canvas is in
    assert pictures[0].shape == pictures[1].shape and np.array_equal(*pictures)


def test_save_figure_refuses_a_painting_of_another_figure(tmp_path):
    fig, _ = _figure()
    other, _ = _figure()
    with pytest.raises(ValueError, match="painting must be of this figure"):
        _style.save_figure(fig, tmp_path, layout=LAYOUT, painting=_style.Painting(other, LAYOUT))
    plt.close(other)


def test_paint_early_runs_on_the_plot_thread_only_within_plot_thread():
    assert _style.paint_early(lambda: 1) is None          # no plot thread: nothing queued
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="test-plot") as ex:
        with _style.plot_thread(ex):
            fut = _style.paint_early(lambda x: (x, threading.current_thread().name), 3)
            assert fut is not None
            value, name = fut.result()
        assert value == 3 and name.startswith("test-plot")
        assert _style.paint_early(lambda: 1) is None      # left: nothing queued
