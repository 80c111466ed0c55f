"""Wall time of a small job from the command line, and where it goes.

The job is the one a user runs many times a day::

    isostat susceptibility --width 100 --height 100 --samples 1 --json

Prints, each as the median of ``--repeat`` fresh processes (the compiled-kernel
cache warm: one untimed run first):

* the whole command, quiet and while a competitor process keeps one core busy;
* ``isostat --help``;
* the breakdown, each stage in a fresh interpreter, cumulative: the bare
  interpreter, ``import numpy``, ``import numba``, ``import isostat.lattice.exact``,
  the first call (numba's registries, its ``scipy.linalg`` import and loading
  the cached kernels), and the work itself (a second, identical call).

Usage::

    python benchmarks/bench_startup.py [--repeat 9]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from bench_isostatic import busy_core  # noqa: E402

JOB = ["susceptibility", "--width", "100", "--height", "100", "--samples", "1", "--json"]

_STAGES = (
    "import time; t0 = time.perf_counter(); marks = {}\n"
    "import numpy; marks['numpy'] = time.perf_counter()\n"
    "import numba; marks['numba'] = time.perf_counter()\n"
    "import isostat.lattice.exact as iso; marks['isostat'] = time.perf_counter()\n"
    "iso.stream_realisation(100, 100, seed=0); marks['first_call'] = time.perf_counter()\n"
    "iso.stream_realisation(100, 100, seed=0); marks['work'] = time.perf_counter()\n"
    "import json; prev = t0; out = {}\n"
    "for k, v in marks.items():\n"
    "    out[k] = v - prev; prev = v\n"
    "print(json.dumps(out))\n"
)


def _isostat_command() -> list[str]:
    exe = shutil.which("isostat", path=os.path.dirname(sys.executable))
    return [exe] if exe else [sys.executable, "-m", "isostat.cli"]


def _wall(cmd: list[str], repeat: int) -> tuple[float, float, float]:
    subprocess.run(cmd, capture_output=True, check=True)            # warm the kernel cache
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), max(times)


def _breakdown(repeat: int) -> dict:
    bare = _wall([sys.executable, "-c", "pass"], repeat)[1]
    rows = []
    for _ in range(repeat):
        proc = subprocess.run([sys.executable, "-c", _STAGES], capture_output=True, text=True,
                              check=True)
        rows.append(json.loads(proc.stdout))
    out = {"interpreter": bare}
    for key in rows[0]:
        out[key] = statistics.median(r[key] for r in rows)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    cmd = _isostat_command()
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}; command: "
          f"{' '.join(cmd + JOB)}")
    record = {}
    for loaded in (False, True):
        tag = "loaded" if loaded else "quiet"
        with busy_core(loaded):
            lo, med, hi = _wall(cmd + JOB, args.repeat)
            record[f"small_job_{tag}_median_s"] = med
            record[f"small_job_{tag}_min_max_s"] = [lo, hi]
            record[f"help_{tag}_median_s"] = _wall(cmd + ["--help"], args.repeat)[1]
            record[f"breakdown_{tag}_s"] = _breakdown(args.repeat)
    print(json.dumps(record, indent=1))
    for tag in ("quiet", "loaded"):
        b = record[f"breakdown_{tag}_s"]
        print(f"{tag}: small job {record[f'small_job_{tag}_median_s']:.3f} s median "
              f"(isostat --help {record[f'help_{tag}_median_s']:.3f} s); breakdown: "
              + ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in b.items()))


if __name__ == "__main__":
    main()
