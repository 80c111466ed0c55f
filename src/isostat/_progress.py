"""A minimal progress line on stderr: count, rate and ETA (no dependency)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress(total, "samples") as bar: bar.update()`` — silent when ``enabled`` is False.

    Redraws at most every ``interval`` seconds; writes nothing to stdout.
    """

    def __init__(self, total: int, unit: str = "it", *, enabled: bool = True,
                 interval: float = 0.5, stream=None) -> None:
        self.total, self.unit, self.enabled = total, unit, enabled
        self.interval = interval
        self.stream = stream or sys.stderr
        self.done = 0
        #: Free text drawn after the counts (e.g. a solver's residual).
        self.note = ""
        self._t0 = time.perf_counter()
        self._last = -1e9

    def update(self, n: int = 1) -> None:
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self._last >= self.interval or self.done >= self.total):
            self._last = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        elapsed = now - self._t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(24 * frac)
        eta_text = f"{eta:6.0f}s" if eta != float("inf") else "     ?s"
        self.stream.write(f"\r[{bar:<24}] {self.done}/{self.total} {self.unit} "
                          f"{rate:8.3g} {self.unit}/s ETA {eta_text}"
                          + (f"  {self.note}" if self.note else ""))
        self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self.done:
            self.stream.write("\n")
            self.stream.flush()
