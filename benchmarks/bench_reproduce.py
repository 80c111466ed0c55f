"""Wall time of the main job, ``isostat reproduce --preset quick``, quiet and loaded.

Runs the command line exactly as the README does (a fresh output directory,
default settings: no thread count, no worker count, no environment variable),
once on a quiet machine and once while a competitor process keeps one core
busy, and prints the total and each figure's time (from the command's own
progress lines).  The compiled-kernel cache is warmed first by an untimed run
of the tiny ``figure 2`` stage.

Usage::

    python benchmarks/bench_reproduce.py [--figures 7] [--workers N] [--no-loaded]
    python benchmarks/bench_reproduce.py --worker-ratio 7 [--runs 5]

``--worker-ratio FIG`` (issue 12) times ``isostat reproduce FIG --preset quick
--workers 2 --out DIR --force`` against the same with ``--workers 1``, paired run
by run through ``farm-bench`` when it is installed (A B A B ...; the ratio is taken
pair by pair, so drifting load on a shared machine cancels), otherwise by
alternating runs here; prints the median wall times and the median ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from bench_isostatic import busy_core  # noqa: E402
from bench_startup import _isostat_command  # noqa: E402

_DONE = re.compile(r"figure (\d+) \((\w+)\): done in ([0-9.]+) s")


def run_quick(figures: list[str], workers: int | None, loaded: bool) -> dict:
    out = tempfile.mkdtemp(prefix="isostat-bench-reproduce-")
    cmd = _isostat_command() + ["reproduce", *figures, "--preset", "quick", "--out", out]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    try:
        with busy_core(loaded):
            t = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - t
    finally:
        shutil.rmtree(out, ignore_errors=True)
    if proc.returncode != 0:
        raise SystemExit(f"reproduce failed:\n{proc.stderr[-2000:]}")
    per_figure = {f"{m.group(1)}_{m.group(2)}": float(m.group(3))
                  for m in _DONE.finditer(proc.stderr)}
    return {"wall_s": wall, "per_figure_s": per_figure, "loaded": loaded, "workers": workers,
            "figures": figures or "all"}


def worker_ratio(figure: str, runs: int = 5, timeout: int = 900) -> dict:
    """Median wall time of ``reproduce FIG --preset quick --force`` with 1 and 2 workers."""
    outs = {w: tempfile.mkdtemp(prefix=f"isostat-bench-w{w}-") for w in (1, 2)}
    cmds = {w: _isostat_command() + ["reproduce", figure, "--preset", "quick", "--workers",
                                     str(w), "--out", outs[w], "--force", "--quiet"]
            for w in (1, 2)}
    try:
        farm = shutil.which("farm-bench")
        if farm:
            import shlex

            cmd = [farm, "-n", str(runs), "--timeout", str(timeout), "--vs",
                   shlex.join(cmds[1]), "--", *cmds[2]]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            print(proc.stdout + proc.stderr)
            return {"figure": figure, "runs": runs, "tool": "farm-bench (A = 2 workers, "
                    "B = 1 worker)", "output": proc.stdout}
        walls = {1: [], 2: []}
        ratios = []
        for _ in range(runs):
            pair = {}
            for w in (1, 2):
                t = time.perf_counter()
                subprocess.run(cmds[w], capture_output=True, check=True)
                pair[w] = time.perf_counter() - t
                walls[w].append(pair[w])
            ratios.append(pair[2] / pair[1])
        import statistics

        rec = {"figure": figure, "runs": runs, "tool": "alternating runs",
               "median_1_worker_s": statistics.median(walls[1]),
               "median_2_workers_s": statistics.median(walls[2]),
               "median_ratio_2_over_1": statistics.median(ratios)}
        print(json.dumps(rec))
        return rec
    finally:
        for d in outs.values():
            shutil.rmtree(d, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", default="", help="comma-separated figure numbers (default all)")
    ap.add_argument("--workers", default=None,
                    help="comma-separated worker counts to compare (default: the default)")
    ap.add_argument("--no-loaded", action="store_true", help="skip the loaded run")
    ap.add_argument("--worker-ratio", metavar="FIG", default=None,
                    help="time reproduce FIG --preset quick with 2 workers against 1 worker "
                         "(paired runs) and exit")
    ap.add_argument("--runs", type=int, default=5, help="pairs for --worker-ratio (default 5)")
    args = ap.parse_args()
    if args.worker_ratio:
        worker_ratio(args.worker_ratio, args.runs)
        return
    figures = [f for f in args.figures.split(",") if f]
    workers = [int(w) for w in args.workers.split(",")] if args.workers else [None]
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}")
    warm = tempfile.mkdtemp(prefix="isostat-bench-warm-")
    subprocess.run(_isostat_command() + ["reproduce", "2", "--preset", "test", "--out", warm],
                   capture_output=True)
    shutil.rmtree(warm, ignore_errors=True)
    rows = []
    for loaded in ([False] if args.no_loaded else [False, True]):
        for w in workers:
            rec = run_quick(figures, w, loaded)
            rows.append(rec)
            print(json.dumps(rec))
            slowest = sorted(rec["per_figure_s"].items(), key=lambda kv: -kv[1])[:3]
            print(f"quick preset ({rec['figures']}), workers {w or 'default'}, "
                  f"{'loaded' if loaded else 'quiet'}: {rec['wall_s']:.1f} s "
                  f"(slowest: {', '.join(f'{k} {v:.1f} s' for k, v in slowest)})")
    if len(workers) > 1:
        for loaded in sorted({r["loaded"] for r in rows}):
            sel = [r for r in rows if r["loaded"] == loaded]
            base = sel[0]["wall_s"]
            print(f"{'loaded' if loaded else 'quiet'}: " + ", ".join(
                f"workers {r['workers']}: {r['wall_s']:.1f} s ({base / r['wall_s']:.2f}x vs "
                f"workers {sel[0]['workers']})" for r in sel))
            # Chosen figures with 1 and 2 workers (``--figures 3,4,11 --workers 1,2
            # --no-loaded``): the ratio of each figure's own "done in" time too.
            for fig in sel[0]["per_figure_s"]:
                t0 = sel[0]["per_figure_s"][fig]
                print(f"  figure {fig}: " + ", ".join(
                    f"workers {r['workers']}: {r['per_figure_s'].get(fig, float('nan')):.1f} s "
                    f"({t0 / r['per_figure_s'][fig]:.2f}x)" if r["per_figure_s"].get(fig)
                    else f"workers {r['workers']}: n/a" for r in sel))


if __name__ == "__main__":
    main()
