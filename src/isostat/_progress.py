"""Progress lines on stderr and in a run log: count, rate and ETA (no dependency).

Where progress goes is decided once, by the command line (:func:`configure`):

* the *display*: stderr, redrawn in place (``\\r``) when it is a terminal, as one
  full line every :data:`LINE_INTERVAL` seconds otherwise (``--progress`` into a
  file or a pipe);
* the *log* (``isostat CMD --log FILE``): one time-stamped line every
  :data:`LOG_INTERVAL` seconds and the last line of every bar.

Library code only says ``Progress(total, unit, enabled=...)``; unconfigured
(``isostat`` used from Python) an enabled bar draws on stderr as it always did.

Rates and ETAs come from the measured rate of the work done *after* the first
item: the first item of a run pays the one-off costs (numba's compiled-code
cache, a pool's start-up), and a rate that includes it made the first ETA 5-20x
too long.  No ETA is shown until three items after the first are done; the rate
is then the work of the latest half of the increments over the time from their
start to now (so that a stall, slow items in flight, makes the ETA grow rather than
count down to 0 s; a window of several increments, not a per-item average: a
pool's blocks finish in bursts, and a moving average of the increments, tried
first, read a burst as a huge rate), weighted by each item's work where the
caller gives weights (e.g. the estimated seconds of each point of a sweep).

Bars nest: a bar started while another is running (a sweep point's ensemble
inside the sweep) draws its parents' position in front of its own line.
"""

from __future__ import annotations

import os
import sys
import threading
import time

#: Seconds between two full lines on a display that is not a terminal.
LINE_INTERVAL = 10.0
#: Seconds between two lines of one bar in the run log.
LOG_INTERVAL = 10.0
#: The rate is measured over this fraction of the increments since the first item (the
#: latest ones, at least :data:`MIN_WINDOW`), from the start of the window to now.
RATE_WINDOW = 0.5
#: The fewest increments in the rate's window.
MIN_WINDOW = 2
#: Increments after the first item needed before an ETA is shown (the window then leaves
#: out the first increment too: a pool's second worker pays its start-up as well).
MIN_INCREMENTS_FOR_ETA = 3

_lock = threading.RLock()
_state = {"configured": False, "display": True, "log": None, "log_t0": None,
          "pending": None}
_stack: list = []


def configure(*, display: bool, log=None) -> None:
    """Route progress: ``display`` on stderr or not, ``log`` a text stream or None."""
    with _lock:
        _state.update(configured=True, display=bool(display), log=log,
                      log_t0=time.perf_counter(), pending=None)


def reset() -> None:
    """Back to the unconfigured default (library use: enabled bars draw on stderr)."""
    with _lock:
        _state.update(configured=False, display=True, log=None, log_t0=None, pending=None)
        _stack.clear()


def configured() -> bool:
    """Whether :func:`configure` has routed progress in this process (a spawned pool
    worker has not: its bars must stay silent, the main process draws the run's)."""
    return bool(_state["configured"])


def wanted() -> bool:
    """Whether a progress bar has anywhere to go (the display or the log)."""
    return bool(_state["display"] or _state["log"] is not None)


def _stamp() -> str:
    t0 = _state["log_t0"]
    return f"[{time.perf_counter() - t0:9.1f} s] " if t0 is not None else ""


def log_line(text: str) -> None:
    """Append one time-stamped line to the run log (nothing without a log)."""
    log = _state["log"]
    if log is None:
        return
    with _lock:
        try:
            log.write(_stamp() + text.rstrip("\n") + "\n")
            log.flush()
        except (OSError, ValueError):     # a full disk or closed log must not end the run
            pass


def break_line() -> None:
    """End a progress line drawn in place, so that the next message starts on its own line."""
    with _lock:
        stream = _state["pending"]
        if stream is not None:
            _state["pending"] = None
            try:
                stream.write("\n")
                stream.flush()
            except (OSError, ValueError):
                pass


def message(text: str, *, display: bool = True) -> None:
    """A progress message (a figure started, a stage done): on the display and in the log."""
    log_line(text)
    if display and _state["display"]:
        with _lock:
            break_line()
            try:
                print(text, file=sys.stderr, flush=True)
            except (OSError, ValueError):
                pass


def _seconds(s: float) -> str:
    if s != s or s == float("inf"):
        return "?"
    s = max(0.0, s)
    if s < 100:
        return f"{s:.0f} s"
    if s < 6000:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class Progress:
    """``with Progress(total, "samples") as bar: bar.update()`` — silent when ``enabled`` is False.

    Parameters
    ----------
    total : int
        Items in all.
    unit : str
        What an item is (``"samples"``, ``"points"``).
    enabled : bool
        False: nothing is drawn or logged.
    interval : float
        Seconds between two redraws on a terminal.
    stream : text stream, optional
        The display (default ``sys.stderr``).
    label : str
        Named in front of the counts (``"sweep"``, ``"packing"``).
    weights : sequence of float, optional
        Work of each item (length ``total``), for the rate and ETA; default all equal.
    ticker : bool
        Redraw every ``interval`` seconds from a background thread even between
        updates (long single items: the elapsed time keeps moving).
    show_rate : bool
        Draw the rate and ETA; False for items of unlike cost without weights (a
        packing's stiffness stages), whose count says nothing of the time left.

    Attributes
    ----------
    note : str
        Free text drawn after the counts (a solver's residual, the current point).
    """

    def __init__(self, total: int, unit: str = "it", *, enabled: bool = True,
                 interval: float = 0.5, stream=None, label: str = "", weights=None,
                 ticker: bool = False, show_rate: bool = True) -> None:
        self.total, self.unit = int(total), unit
        self.enabled = bool(enabled) and wanted()
        self.interval = interval
        self.stream = stream or sys.stderr
        self.label = label
        self.weights = None if weights is None else [float(w) for w in weights]
        if self.weights is not None and len(self.weights) != self.total:
            raise ValueError(f"weights must have one entry per item ({self.total}), "
                             f"got {len(self.weights)}")
        self.done = 0
        self.note = ""
        self._t0 = time.perf_counter()
        self._last = -1e9
        self._last_line = self._t0
        self._last_log = self._t0
        self._skipped = 0
        self._base = None            # (time, work) after the first item
        self._prev = None
        self._times: list[float] = []     # (time, work) of every update after the first
        self._works: list[float] = []
        self._increments = 0
        self._ticker = None
        self._stop = threading.Event()
        self._want_ticker = ticker
        self.show_rate = show_rate
        self._display = (self.enabled and _state["display"])
        self._tty = _isatty(self.stream)

    # -- counting ------------------------------------------------------------------------
    def _work(self, done: int) -> float:
        if self.weights is None:
            return float(done)
        return float(sum(self.weights[:done]))

    def total_work(self) -> float:
        return self._work(self.total)

    def skip(self, n: int = 1) -> None:
        """Count ``n`` items done before this run (resumed blocks): not in the rate."""
        self.done += n
        self._skipped += n

    def update(self, n: int = 1) -> None:
        """``n`` more items done (``n = 0``: redraw, e.g. after a new note)."""
        now = time.perf_counter()
        if n:
            self.done += n
            self._observe(now)
        if not self.enabled:
            return
        final = self.done >= self.total
        if now - self._last >= self.interval or (n and final):
            self._draw(now)

    def _observe(self, now: float) -> None:
        work = self._work(self.done)
        if self._base is None:       # the first item pays the one-off costs: not in the rate
            self._base = self._prev = (now, work)
            self._times.append(now)
            self._works.append(work)
            return
        self._prev = (now, work)
        self._times.append(now)
        self._works.append(work)
        self._increments += 1

    def rate(self, now: float | None = None) -> float:
        """Measured work per second after the first item: the work of the latest
        :data:`RATE_WINDOW` of the increments (at least :data:`MIN_WINDOW`) over the time
        from the window's start to ``now`` (NaN until one increment).

        Measured up to ``now``, not to the last update: while the items in flight
        take longer than the ones before (a heavy tail of slow samples), the rate
        falls and the ETA grows, instead of counting down to 0 s.
        """
        if self._increments < 1:
            return float("nan")
        now = time.perf_counter() if now is None else now
        work = self._prev[1] + self._partial()
        n = self._increments
        k = n - min(n, max(MIN_WINDOW, int(RATE_WINDOW * n)))   # the window's first update
        dt = now - self._times[k]
        return (work - self._works[k]) / dt if dt > 0 else float("nan")

    def eta(self, now: float | None = None) -> float:
        """Seconds left, from the measured rate (NaN until :data:`MIN_INCREMENTS_FOR_ETA`)."""
        if self._increments < MIN_INCREMENTS_FOR_ETA:
            return float("nan")
        now = time.perf_counter() if now is None else now
        rate = self.rate(now)
        if not rate > 0:
            return float("nan")
        return max(0.0, self.total_work() - self._work(self.done) - self._partial()) / rate

    def _partial(self) -> float:
        """The work of the item in hand already done, from the bar nested in this one (a
        sweep point's ensemble): its fraction of this item's weight, else 0."""
        if self.done >= self.total or self not in _stack:
            return 0.0
        i = _stack.index(self)
        if i + 1 >= len(_stack):
            return 0.0
        child = _stack[i + 1]
        weight = 1.0 if self.weights is None else self.weights[self.done]
        return weight * min(1.0, max(0.0, child.fraction()))

    def fraction(self) -> float:
        tw = self.total_work()
        return self._work(self.done) / tw if tw > 0 else 1.0

    # -- drawing -------------------------------------------------------------------------
    def _text(self, now: float, *, bar: bool) -> str:
        elapsed = now - self._t0
        parts = []
        if self.label:
            parts.append(self.label)
        if bar:
            filled = int(20 * min(1.0, self.fraction()))
            parts.append(f"[{'#' * filled:<20}]")
        parts.append(f"{self.done}/{self.total} {self.unit}")
        items_rate = self.rate(now)
        if self.show_rate and self.weights is None and items_rate == items_rate:
            parts.append(f"{items_rate:.3g} {self.unit}/s")
        parts.append(f"elapsed {_seconds(elapsed)}")
        if self.show_rate and self.done < self.total:
            eta = self.eta(now)
            parts.append(f"ETA {_seconds(eta)}" if eta == eta else "ETA ?")
        text = " ".join(parts)
        if self.note:
            text += f"  {self.note}"
        return text

    def _prefix(self) -> str:
        out = []
        for parent in _stack:
            if parent is self or not parent.enabled:
                continue
            where = f"{parent.label} {min(parent.done + 1, parent.total)}/{parent.total}"
            eta = parent.eta()
            if eta == eta:
                where += f" (ETA {_seconds(eta)})"
            if parent.note:
                where += f" {parent.note}"
            out.append(where)
        return " | ".join(out) + (" | " if out else "")

    def _draw(self, now: float, *, last: bool = False) -> None:
        self._last = now
        with _lock:
            if self._display:
                if self._tty:
                    line = self._prefix() + self._text(now, bar=True)
                    width = _terminal_width(self.stream)
                    if len(line) > width - 1:
                        line = line[:width - 2] + "…"
                    self._write("\r" + line + "\x1b[K")
                    _state["pending"] = self.stream
                elif last or now - self._last_line >= LINE_INTERVAL:
                    self._last_line = now
                    self._write(self._prefix() + self._text(now, bar=False) + "\n")
            if _state["log"] is not None and (last or now - self._last_log >= LOG_INTERVAL):
                self._last_log = now
                log_line(self._prefix() + self._text(now, bar=False))

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            pass

    def _tick(self) -> None:
        while not self._stop.wait(self.interval if self._tty else 1.0):
            with _lock:
                if _stack and _stack[-1] is self:
                    self._draw(time.perf_counter())

    def __enter__(self) -> Progress:
        if self.enabled:
            with _lock:
                _stack.append(self)
            if self._want_ticker:
                self._ticker = threading.Thread(target=self._tick, daemon=True,
                                                name="isostat-progress")
                self._ticker.start()
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(2.0)
        with _lock:
            if self.done or exc[0] is None:
                self._draw(time.perf_counter(), last=True)
            if self._display and self._tty and _state["pending"] is self.stream:
                _state["pending"] = None
                self._write("\n")
            if self in _stack:
                _stack.remove(self)


def _terminal_width(stream) -> int:
    try:
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        columns = 0
    if columns > 0:
        return columns
    # a terminal that reports no size (a bare pseudo-terminal): $COLUMNS, else 80 (as
    # shutil.get_terminal_size, whose import would cost `isostat --help` ~10 ms)
    try:
        return max(20, int(os.environ.get("COLUMNS", "80")))
    except ValueError:
        return 80
