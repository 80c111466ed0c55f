"""The progress line (isostat._progress): ETAs from measured rates, where lines go."""

import io

import pytest

from isostat import _progress
from isostat._progress import Progress


class Clock:
    """A fake ``time.perf_counter``: the test moves time on."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


class Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def clock(monkeypatch):
    c = Clock()
    monkeypatch.setattr(_progress.time, "perf_counter", c)
    _progress.reset()
    yield c
    _progress.reset()


def test_first_eta_ignores_the_compile_bound_first_item(clock):
    # item 1 pays a 10 s start-up (numba's cache, a pool), the other 99 take 0.1 s each:
    # the old rate (done / elapsed) put the first ETA at ~96 x 10 s / 4; the true time
    # left after item 4 is 96 x 0.1 s = 9.6 s.
    bar = Progress(100, "samples", stream=io.StringIO())
    clock.t += 10.0
    bar.update()
    assert bar.eta() != bar.eta()             # NaN: no ETA from the first item
    for _ in range(2):
        clock.t += 0.1
        bar.update()
        assert bar.eta() != bar.eta()         # fewer than 3 increments after it: none
    clock.t += 0.1
    bar.update()
    true_left = 96 * 0.1
    assert bar.eta() == pytest.approx(true_left, rel=1e-9)
    old_eta = (100 - 4) / (4 / 10.3)          # the 0.1 formula, for the record
    assert old_eta / true_left > 20


def test_eta_is_not_fooled_by_blocks_that_finish_in_bursts(clock):
    # two workers: their blocks (2 s each) finish in pairs, 1 ms apart; a per-increment
    # moving average read the 1 ms gaps as a rate ~1000x too high
    bar = Progress(41, "samples", stream=io.StringIO())
    clock.t += 8.0
    bar.update()                              # the first block, after the pool's start-up
    for _ in range(10):
        clock.t += 1.999
        bar.update()
        clock.t += 0.001
        bar.update()
    true_left = 20 / 2 * 2.0                  # 20 blocks, 2 at a time, 2 s each
    assert bar.eta() == pytest.approx(true_left, rel=0.02)


def test_eta_follows_a_change_of_rate(clock):
    bar = Progress(60, "samples", stream=io.StringIO())
    clock.t += 5.0
    bar.update()
    for _ in range(9):                        # 1 s per item ...
        clock.t += 1.0
        bar.update()
    for _ in range(30):                       # ... then 0.2 s per item (true left: 4 s)
        clock.t += 0.2
        bar.update()
    # measured over the latest half of the 39 increments, all of them fast: exact, where
    # the whole span's rate (1.9x) or the 0.1 rate from the start (2.5x) would be long
    assert bar.eta() == pytest.approx(4.0, rel=1e-9)


def test_weighted_eta_counts_the_work_left_not_the_items(clock):
    # items of work 1, 1, 1, 1, 10, 10: after the first four at 1 s per unit of work,
    # 20 units are left: 20 s, not 2 items x 1 s
    bar = Progress(6, "points", weights=[1, 1, 1, 1, 10, 10], stream=io.StringIO())
    for _ in range(4):
        clock.t += 1.0
        bar.update()
    assert bar.eta() == pytest.approx(20.0)


def test_resumed_items_are_not_in_the_rate(clock):
    bar = Progress(12, "samples", stream=io.StringIO())
    bar.skip(5)                               # checkpointed blocks, found at once
    for _ in range(4):
        clock.t += 2.0
        bar.update()
    assert bar.done == 9
    assert bar.eta() == pytest.approx(3 * 2.0)


def test_a_terminal_is_redrawn_in_place_a_file_gets_lines(clock):
    _progress.configure(display=True)
    tty, plain = Terminal(), io.StringIO()
    for stream in (tty, plain):
        with Progress(3, "samples", stream=stream, interval=0.0) as bar:
            for _ in range(3):
                clock.t += 1.0
                bar.update()
    assert "\r" in tty.getvalue() and "3/3 samples" in tty.getvalue()
    assert "\r" not in plain.getvalue()
    assert plain.getvalue().splitlines()[-1].startswith("3/3 samples")


def test_nothing_is_drawn_when_neither_display_nor_log_wants_it(clock):
    _progress.configure(display=False, log=None)
    out = Terminal()
    with Progress(3, stream=out, interval=0.0) as bar:
        bar.update(3)
    assert out.getvalue() == ""
    assert not bar.enabled and not _progress.wanted()


def test_the_log_gets_time_stamped_lines_and_a_child_names_its_parent(clock):
    log = io.StringIO()
    _progress.configure(display=False, log=log)
    with Progress(2, "points", label="sweep") as outer:
        outer.note = "height=12"
        with Progress(4, "samples") as inner:
            clock.t += 1.0
            inner.update(4)
        outer.update()
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("[") and "s] sweep 1/2" in lines[0]
    assert "height=12 | 4/4 samples" in lines[0]
    assert "sweep 1/2 points" in lines[-1]


def test_bad_weights_are_refused():
    with pytest.raises(ValueError, match="weights must have one entry per item"):
        Progress(3, weights=[1.0, 2.0])


def test_a_stall_makes_the_eta_grow_instead_of_counting_down(clock):
    # a heavy tail: 20 quick samples, then the slow ones in flight finish late
    bar = Progress(24, "samples", stream=io.StringIO())
    clock.t += 5.0
    bar.update()
    for _ in range(20):
        clock.t += 0.5
        bar.update()
    at_last_update = bar.eta()
    assert at_last_update == pytest.approx(3 * 0.5)
    clock.t += 20.0                           # nothing finishes for 20 s
    assert bar.eta() > 4 * at_last_update


def test_a_parent_counts_the_part_of_its_item_that_its_child_has_done(clock):
    _progress.configure(display=False, log=io.StringIO())
    with Progress(5, "points", label="sweep", weights=[1, 1, 1, 1, 1]) as outer:
        for _ in range(4):                    # points 1-4, 10 s each
            with Progress(10, "samples") as inner:
                for _ in range(10):
                    clock.t += 1.0
                    inner.update()
            outer.update()
        before = outer.eta()
        assert before == pytest.approx(10.0)
        with Progress(10, "samples") as inner:  # the last point, half done
            for _ in range(5):
                clock.t += 1.0
                inner.update()
            assert outer.eta() == pytest.approx(5.0)
