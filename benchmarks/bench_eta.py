"""How good are the progress line's ETAs?  The old code against this one, on one command.

Runs ``isostat ARGS`` with stderr on a pseudo-terminal (so both draw their redrawn line),
time-stamps every redraw, and compares each shown ETA with the time the run actually had
left (its end minus the redraw's time).  Prints, per code: the wall time, the longest
time without a byte on stderr, the first ETA shown and when, the ratio first ETA / true
time left, and the median and worst ratio over the ETAs shown in the first, middle and
last third of the run.

    python benchmarks/bench_eta.py --old /work/base-showwork/src --new src -- \\
        instability --width 64 --height 64 --overload 0.1 --samples 64

The old code showed an ETA from the first finished block on (a rate including numba's
start-up and the pool's); this one waits for two blocks after the first and smooths.
"""

from __future__ import annotations

import argparse
import os
import pty
import re
import select
import statistics
import subprocess
import sys
import time

#: ``ETA  1082s`` (0.1) or ``ETA 18 s`` / ``ETA 2.1 min`` / ``ETA 1.2 h`` (0.2).
ETA = re.compile(r"ETA\s+(\?|[0-9.]+)\s*(s|min|h)?")
#: ``12/40 samples``: the items done (the last count of a line: the innermost bar's).
DONE = re.compile(r"(\d+)/(\d+) (samples|points|figures|stages)")
SCALE = {"s": 1.0, None: 1.0, "min": 60.0, "h": 3600.0}


def run(src: str, args: list[str], eta=ETA) -> tuple[float, list[tuple[float, float]], float]:
    """``(wall seconds, [(t, eta seconds)], longest silence)`` of one run with stderr on a pty
    (the silence: the longest time without a byte on stderr, start and end included)."""
    master, slave = pty.openpty()
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src), COLUMNS="200")
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "isostat.cli", *args],
                            stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    buf, seen, last, silence = b"", [], 0.0, 0.0
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                chunk = b""
            if not chunk:
                break
            now = time.perf_counter() - t0
            silence, last = max(silence, now - last), now
            buf += chunk
            *lines, buf = re.split(rb"[\r\n]", buf)
            for line in lines:
                text = line.decode(errors="replace")
                m = eta.search(text)
                if m and m.group(1) != "?":
                    seen.append((now, float(m.group(1)) * SCALE[m.group(2)]))
                counts = DONE.findall(text)
                if counts:
                    done, total = int(counts[-1][0]), int(counts[-1][1])
                    if not DONE_AT or DONE_AT[-1][1] != done:
                        DONE_AT.append((now, done, total))
        elif proc.poll() is not None:
            break
    proc.wait()
    wall = time.perf_counter() - t0
    os.close(master)
    return wall, seen, max(silence, wall - last)


#: ``(t, done, total)`` whenever the innermost bar's count changed (the last run's).
DONE_AT: list = []


def summary(name: str, wall: float, seen: list, silence: float) -> None:
    print(f"{name}: wall {wall:.1f} s, {len(seen)} ETAs shown, longest silence on stderr "
          f"{silence:.1f} s")
    if DONE_AT:
        total = DONE_AT[-1][2]
        marks = []
        for frac in (0.25, 0.5, 0.75, 0.9, 1.0):
            t = next((t for t, d, n in DONE_AT if n == total and d >= frac * total), None)
            if t is not None:
                marks.append(f"{frac:.0%} at {t:.0f} s")
        print(f"  items done (innermost bar, {total} in all): " + ", ".join(marks))
    DONE_AT.clear()
    if not seen:
        return
    t, eta = seen[0]
    left = wall - t
    print(f"  first ETA {eta:.0f} s at t = {t:.1f} s; true time left {left:.1f} s; "
          f"ratio {eta / left:.2f}")
    for part, lo, hi in (("first third", 0, 1 / 3), ("middle third", 1 / 3, 2 / 3),
                         ("last third", 2 / 3, 1.0)):
        ratios = [max(e, 1e-3) / (wall - s) for s, e in seen
                  if lo * wall <= s < hi * wall and wall - s > 1.0]
        if ratios:
            worst = max(ratios, key=lambda r: abs(r - 1.0) if r >= 1 else abs(1 / r - 1.0))
            print(f"  {part:12s}: {len(ratios):4d} ETAs, median ratio "
                  f"{statistics.median(ratios):.2f}, worst {worst:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="src directory of the old code")
    ap.add_argument("--new", required=True, help="src directory of the new code")
    ap.add_argument("--new-flags", default="--progress",
                    help="flags added to the new code's command (default --progress)")
    ap.add_argument("--new-eta", default=None, metavar="REGEX",
                    help="the new code's ETA to read: a regex whose groups 1 and 2 are the "
                         "number and unit (default: the first 'ETA N unit' of a line; a "
                         "sweep: 'sweep \\d+/\\d+ \\(ETA ([0-9.]+) (s|min|h)' reads the sweep's "
                         "ETA, not a point's)")
    ap.add_argument("--skip-old", action="store_true", help="run the new code only")
    ap.add_argument("command", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    cmd = [c for c in a.command if c != "--"]
    print(f"isostat {' '.join(cmd)}  (load {os.getloadavg()[0]:.2f})")
    if not a.skip_old:
        summary("old", *run(a.old, cmd))
    summary("new", *run(a.new, cmd + a.new_flags.split(),
                        ETA if a.new_eta is None else re.compile(a.new_eta)))
    print(f"load at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
