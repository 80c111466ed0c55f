"""Block timeline of a pool run, for ``bench_reproduce.py --trace`` (a benchmark aid, no
library code).

:func:`traced_pool_block` stands in for :func:`isostat.ensemble.executors._pool_block`
(the bench sets it in the parent; the spawned workers unpickle it by reference from this
module, on the ``sys.path`` the parent hands them): it runs the real one and appends one
JSON line per block -- the worker's pid, the block's start and end (``time.time()``,
seconds since the epoch: comparable across processes), the task's class and the block's
samples -- to a file of its own under the directory ``$ISOSTAT_BENCH_TRACE``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

#: The environment variable naming the trace directory (inherited by the workers).
TRACE_VARIABLE = "ISOSTAT_BENCH_TRACE"
#: SciPy's subpackages whose import in a worker the trace records (the top-level package
#: alone is imported by numba).
SCIPY_PARTS = ("scipy.sparse", "scipy.linalg", "scipy.optimize", "scipy.stats", "scipy.special",
               "scipy.spatial", "scipy.signal", "scipy.ndimage", "scipy.interpolate")


def traced_pool_block(task, seed, start, stop, threads=None):
    from isostat.ensemble import executors

    t0 = time.time()
    out = executors._pool_block(task, seed, start, stop, threads)
    t1 = time.time()
    rec = {"pid": os.getpid(), "t0": t0, "t1": t1, "task": type(task).__name__,
           "samples": stop - start,
           # which of SciPy's larger subpackages this worker has imported by now
           "scipy": [m for m in SCIPY_PARTS if m in sys.modules]}
    with open(Path(os.environ[TRACE_VARIABLE]) / f"blocks-{os.getpid()}.jsonl", "a") as fh:
        fh.write(json.dumps(rec) + "\n")
    return out


def read_blocks(directory) -> list[dict]:
    """Every block line written under ``directory``, in start order."""
    out = []
    for f in sorted(Path(directory).glob("blocks-*.jsonl")):
        out += [json.loads(line) for line in f.read_text().splitlines() if line]
    return sorted(out, key=lambda r: r["t0"])


def summary(blocks: list[dict], t_start: float, wall: float) -> list[str]:
    """Lines: per worker, its first block's start, last block's end, busy seconds and blocks
    (times in s from the runner's start, ``t_start`` in epoch seconds); per task, blocks,
    samples and busy seconds; and the idle worker-seconds between the first block and
    the run's end (``wall``)."""
    lines = []
    by_pid: dict = {}
    for b in blocks:
        by_pid.setdefault(b["pid"], []).append(b)
    idle = 0.0
    for pid, bs in sorted(by_pid.items(), key=lambda kv: kv[1][0]["t0"]):
        first, last = bs[0]["t0"] - t_start, max(b["t1"] for b in bs) - t_start
        busy = sum(b["t1"] - b["t0"] for b in bs)
        idle += (last - first) - busy
        lines.append(f"    worker {pid}: first block at {first:.2f}, last ends {last:.2f}, "
                     f"busy {busy:.2f} s in {len(bs)} blocks, idle between {last - first - busy:.2f}"
                     f", after {wall - last:.2f}")
        if any("scipy" in b for b in bs):
            seen: dict = {}
            for b in bs:                   # the first task after which each part was loaded
                for m in b.get("scipy", []):
                    seen.setdefault(m, b["task"])
            lines.append("      SciPy subpackages imported: "
                         + (", ".join(f"{m} (by the end of a {t} block)" for m, t in seen.items())
                            or "none"))
    lines += gaps(by_pid, t_start)
    by_task: dict = {}
    for b in blocks:
        t = by_task.setdefault(b["task"], [0, 0, 0.0, 0.0, math_inf(), 0.0])
        t[0] += 1
        t[1] += b["samples"]
        t[2] += b["t1"] - b["t0"]
        t[3] = max(t[3], b["t1"] - b["t0"])
        t[4] = min(t[4], b["t0"] - t_start)
        t[5] = max(t[5], b["t1"] - t_start)
    for name, (n, s, busy, longest, first, last) in by_task.items():
        lines.append(f"    {name}: {n} blocks, {s} samples, {busy:.2f} s busy (longest block "
                     f"{longest:.2f} s), from {first:.2f} to {last:.2f}")
    return lines


#: Idle gaps of a worker (between two of its blocks) at least this long are listed one by one.
LONG_GAP_S = 0.25


def gaps(by_pid: dict, t_start: float) -> list[str]:
    """Lines: per worker, its idle between blocks split into short gaps (under
    :data:`LONG_GAP_S`: the round trip of a result and the next block) and long ones, the
    long ones listed (start in s from the runner's start, length, the tasks before and after)."""
    lines = []
    for pid, bs in sorted(by_pid.items(), key=lambda kv: kv[1][0]["t0"]):
        bs = sorted(bs, key=lambda b: b["t0"])
        short = [0, 0.0]
        long = []
        for prev, nxt in zip(bs, bs[1:]):
            g = nxt["t0"] - prev["t1"]
            if g < LONG_GAP_S:
                short[0] += 1
                short[1] += max(g, 0.0)
            else:
                long.append((prev["t1"] - t_start, g, prev["task"], nxt["task"]))
        lines.append(f"    worker {pid}: {short[0]} short gaps {short[1]:.2f} s "
                     f"(mean {1000 * short[1] / max(short[0], 1):.1f} ms); {len(long)} long gaps "
                     f"{sum(g for _, g, _, _ in long):.2f} s:")
        lines += [f"      at {t:.2f} for {g:.2f} s ({a} -> {b})" for t, g, a, b in long]
    return lines


def math_inf() -> float:
    return float("inf")
