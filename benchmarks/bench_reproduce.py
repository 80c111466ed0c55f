"""Wall and CPU time of the main job, ``isostat reproduce --preset quick``, 1 worker vs 2.

Each run is a fresh interpreter running the runner exactly as the command line does
(``isostat.cli`` with ``reproduce --preset quick --workers N --out DIR --force``), with
timers wrapped round every figure's stages: for each figure the wall time of its compute
stage, the CPU of this process's threads (compute in the main thread, plot and report in
whichever thread ran them) and the CPU the pool's workers spent meanwhile, and the wall
and CPU of its plot and report stages; for the run, the wall time, the CPU of the whole
process tree (``getrusage`` of the reaped children, plus the CPU of the descendants still
alive when the inner run leaves: the pool's fork server, which outlives it by a moment, and
the workers it reaped), the time numba spent loading or compiling kernels in this process,
and when the pool's workers were ready.

The inner run leaves with ``os._exit`` after writing its record, as the ``isostat`` script
does (:func:`isostat.cli.console_main`): before issue 25 part 7's last stop it returned, and
every outer wall held the interpreter's teardown (0.3-0.9 s with numba loaded), which the
command does not pay.  ``--trace`` prints each run's timeline: the runner's stages and every
pool worker's blocks (:mod:`_bench_trace`).

Runs alternate (1 worker, 2 workers, 1, 2, ...) so that a drifting load on a shared
machine hits both alike; ratios are taken pair by pair and the median printed.  The
numbers of the report are compared between the runs (``compare_reports``: every number,
row and paragraph of ``report.json``).  ``--baseline SRC`` adds the same runs of another
checkout (its ``src`` directory, e.g. a worktree of main), side by side.

Usage::

    python benchmarks/bench_reproduce.py [--runs 1] [--figures 7] [--baseline ../base/src]
    python benchmarks/bench_reproduce.py --figures 7 --runs 5        # figure 7: 2 vs 1 worker
    python benchmarks/bench_reproduce.py --figures 7 --runs 3 --steal-both --baseline ../base/src

``--steal-both`` adds this checkout a second time (variant ``steal``: the parent takes blocks while the pool warms up,
``ensemble.executors.STEAL_WHILE_WARMING`` on; off by default); ``--steal`` / ``--no-steal``
set it for the ``new`` variant itself.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: When this interpreter started running this file (the inner run's imports count from here).
T_IMPORT = time.perf_counter()


# --------------------------------------------------------------------------- inner run


def _worker_cpu(pids: set) -> float:
    """CPU seconds (user + system) of the live processes ``pids`` (from /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError, ValueError):
            pass
    return total


def _children() -> set:
    """Every descendant of this process: the pool's workers (spawned children, or children of
    the pool's fork server, itself a child) and the helpers (resource tracker, fork server)."""
    parent = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                parent[int(p.name)] = int(p.joinpath("stat").read_text().rsplit(")", 1)[1]
                                          .split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, todo = set(), [os.getpid()]
    while todo:
        pid = todo.pop()
        kids = [k for k, pp in parent.items() if pp == pid]
        out.update(kids)
        todo += kids
    return out


def _unreaped_cpu() -> float:
    """CPU seconds of the live descendants and of the children they reaped (``/proc``
    utime + stime + cutime + cstime): the fork server outlives this process by a moment, so
    its CPU and that of the workers it reaped never reach this process's reaped children."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in _children():
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += sum(int(f) for f in fields[11:15]) / tick
        except (OSError, IndexError, ValueError):
            pass
    return total


def inner(args) -> None:
    """One instrumented ``isostat reproduce`` in this process; a JSON record to --json."""
    import numba.core.dispatcher as nd

    import isostat.ensemble.executors as ex
    import isostat.figures.runner as runner
    from isostat.cli import main

    t_start = time.perf_counter()
    numba_s = [0.0]
    real_compile = nd.Dispatcher.compile

    def compile_(self, sig):                       # a cache load or a compilation
        t = time.perf_counter()
        try:
            return real_compile(self, sig)
        finally:
            if threading.current_thread() is threading.main_thread():
                numba_s[0] += time.perf_counter() - t

    nd.Dispatcher.compile = compile_
    pool_ready: dict = {}
    real_start = getattr(ex.WorkerPool, "start", None)     # absent before issue 25 part 7

    def start(self):
        t = time.perf_counter()
        out = real_start(self)

        def wait():
            for f in self._ready:
                f.result()
            pool_ready["start_s"] = t - t_start
            pool_ready["ready_after_s"] = time.perf_counter() - t
            # warm: every worker has returned a block (absent before issue 25 part 7's stealing)
            while hasattr(type(self), "warm") and not self.warm and self.started:
                time.sleep(0.005)
            if hasattr(type(self), "warm"):
                pool_ready["warm_after_s"] = time.perf_counter() - t

        threading.Thread(target=wait, daemon=True).start()
        return out

    if real_start is not None:
        ex.WorkerPool.start = start
    # blocks computed in this process (with a started pool: taken while it warms up)
    here = {"blocks": 0, "seconds": 0.0}
    real_run_block = ex._run_block

    def run_block_here(*a, **k):
        t = time.perf_counter()
        try:
            return real_run_block(*a, **k)
        finally:
            here["blocks"] += 1
            here["seconds"] += time.perf_counter() - t

    if hasattr(ex, "_pool_block"):   # else _run_block itself is submitted (and must pickle)
        ex._run_block = run_block_here
    if args.no_steal is not None:
        ex.STEAL_WHILE_WARMING = not args.no_steal
    trace_dir = None
    if args.trace:
        import _bench_trace

        trace_dir = Path(args.json).parent / "trace"
        trace_dir.mkdir(exist_ok=True)
        os.environ[_bench_trace.TRACE_VARIABLE] = str(trace_dir)   # the workers inherit it
        ex._pool_block = _bench_trace.traced_pool_block
    t_epoch = time.time() - (time.perf_counter() - t_start)
    stages: dict = {}
    workers_seen: set = set()

    def wrap(mod, stage):
        real = getattr(mod, stage)

        def timed(*a, **k):
            kids = _children()
            workers_seen.update(kids)
            t, c, w = time.perf_counter(), time.thread_time(), _worker_cpu(kids)
            try:
                return real(*a, **k)
            finally:
                rec = stages.setdefault(str(mod.NUMBER), {})
                rec[stage] = {"wall": time.perf_counter() - t, "cpu": time.thread_time() - c,
                              "worker_cpu": _worker_cpu(kids) - w if stage == "compute"
                              else 0.0, "start": t - t_start,
                              "end": time.perf_counter() - t_start}

        setattr(mod, stage, timed)

    # each figure module's stages wrapped when the runner first looks the module up, so that
    # the run imports the modules when the runner does (before issue 25 part 7's last stop the
    # runner imported every chosen module before starting its pool; importing them all here
    # first hid when it now starts it)
    registry = getattr(runner, "_FigureModules", None)
    wrapped: set = set()
    if registry is not None:
        real_getitem = registry.__getitem__

        def getitem(self, number):
            mod = real_getitem(self, number)
            if number not in wrapped:
                wrapped.add(number)
                for stage in ("compute", "plot", "report"):
                    wrap(mod, stage)
            return mod

        registry.__getitem__ = getitem
    else:
        mods = runner.figure_modules()
        for number in ([int(f) for f in args.figures] or list(mods)):
            for stage in ("compute", "plot", "report"):
                wrap(mods[number], stage)
    written: dict = {}
    real_write = runner.write_report

    def write_report(*a, **k):
        t = time.perf_counter()
        try:
            return real_write(*a, **k)
        finally:
            written.update(start=t - t_start, wall=time.perf_counter() - t)

    runner.write_report = write_report
    argv = ["reproduce", *args.figures, "--preset", args.preset, "--workers", str(args.workers),
            "--out", args.out, "--force", "--quiet"]
    status = main(argv)
    wall = time.perf_counter() - t_start
    unreaped = _unreaped_cpu()
    Path(args.json).write_text(json.dumps({"status": status, "wall": wall, "stages": stages,
                                           "numba_main_s": numba_s[0], "pool": pool_ready,
                                           "write_report": written, "here": here,
                                           "imports_s": t_start - T_IMPORT,
                                           "t_epoch": t_epoch, "unreaped_cpu": unreaped,
                                           "trace": str(trace_dir) if trace_dir else None}))


# --------------------------------------------------------------------------- outer runs


def run_once(src: str, workers: int, figures: list, preset: str, no_steal=None,
             trace: bool = False) -> dict:
    out = tempfile.mkdtemp(prefix=f"isostat-bench-w{workers}-")
    rec_file = Path(out) / "bench.json"
    env = {**os.environ, "PYTHONPATH": src}
    cmd = [sys.executable, str(Path(__file__)), "--inner", "--workers", str(workers),
           "--preset", preset, "--out", str(Path(out) / "run"), "--json", str(rec_file),
           "--figures", ",".join(figures)]
    cmd += {True: ["--no-steal"], False: ["--steal"]}.get(no_steal, [])
    cmd += ["--trace"] if trace else []
    before = os.times()
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = os.times()
    if proc.returncode != 0:
        raise SystemExit(f"run failed ({' '.join(cmd)}):\n{proc.stderr[-3000:]}")
    rec = json.loads(rec_file.read_text())
    if rec["status"] != 0:
        raise SystemExit(f"run exited {rec['status']} ({' '.join(cmd)}):\n{proc.stderr[-3000:]}")
    rec["outer_wall"] = wall
    rec["cpu"] = (after.children_user - before.children_user
                  + after.children_system - before.children_system
                  + rec.get("unreaped_cpu", 0.0))
    rec["out"] = str(Path(out) / "run")
    rec["load"] = os.getloadavg()
    if rec.get("trace"):
        rec["timeline"] = _timeline(rec)
    return rec


def _timeline(rec: dict) -> list[str]:
    """The run's timeline (``--trace``): the runner's stages and the pool's blocks, in s from
    the runner's start."""
    import _bench_trace

    lines = []
    pool = rec.get("pool") or {}
    if pool:
        lines.append(f"    pool started at {pool.get('start_s', float('nan')):.2f}, ready "
                     f"{pool.get('start_s', 0) + pool.get('ready_after_s', float('nan')):.2f}")
    for fig, st in sorted(rec["stages"].items(), key=lambda kv: kv[1]["compute"]["start"]):
        lines.append(f"    figure {fig}: " + ", ".join(
            f"{name} {s['start']:.2f}-{s['end']:.2f} (cpu {s['cpu']:.2f})"
            for name, s in st.items()))
    w = rec.get("write_report") or {}
    if w:
        lines.append(f"    write_report {w['start']:.2f}-{w['start'] + w['wall']:.2f}; runner "
                     f"ends {rec['wall']:.2f}; process ends (outer wall - imports) "
                     f"{rec['outer_wall'] - rec['imports_s']:.2f}")
    blocks = _bench_trace.read_blocks(rec["trace"])
    lines += _bench_trace.summary(blocks, rec["t_epoch"], rec["wall"])
    return lines


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    ap.add_argument("--workers", default="1,2", help="worker counts, compared in turn (1,2)")
    ap.add_argument("--figures", default="", help="comma-separated figure numbers (all)")
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--runs", type=int, default=1, help="runs of each worker count (1)")
    ap.add_argument("--baseline", default=None, metavar="SRC",
                    help="the src directory of another checkout, run the same way")
    ap.add_argument("--no-steal", action="store_const", const=True, default=None,
                    help="this checkout without its parent taking blocks while the pool warms "
                         "up (ensemble.executors.STEAL_WHILE_WARMING = False, the default)")
    ap.add_argument("--steal", action="store_const", const=False, dest="no_steal",
                    help="this checkout with its parent taking blocks while the pool warms up "
                         "(STEAL_WHILE_WARMING = True)")
    ap.add_argument("--trace", action="store_true",
                    help="print each run's timeline: the runner's stages and every pool "
                         "worker's blocks (first, last, busy, idle; per task)")
    ap.add_argument("--steal-both", action="store_true",
                    help="run this checkout twice, with and without taking blocks (variants "
                         "'new' as configured and 'steal' with the taking on), side by side")
    args = ap.parse_args()
    args.figures = [f for f in args.figures.split(",") if f]
    if args.inner:
        args.workers = int(args.workers)
        inner(args)
        # leave as the command does (isostat.cli.console_main: os._exit, no interpreter
        # teardown), so that the outer wall is the command's
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    counts = [int(w) for w in args.workers.split(",")]
    variants = [("new", str(HERE.parent / "src"), args.no_steal)]
    if args.steal_both:
        variants.append(("steal", str(HERE.parent / "src"), False))
    if args.baseline:
        variants.append(("baseline", str(Path(args.baseline).resolve()), None))
    print(f"# {os.cpu_count()} cpus; load before {os.getloadavg()}; preset {args.preset}; "
          f"figures {args.figures or 'all'}; {args.runs} run(s) of each")
    # warm the compiled-kernel caches of every variant (untimed)
    for name, src, no_steal in variants:
        run_once(src, counts[-1], args.figures, args.preset, no_steal)
    runs: dict = {}
    trace = args.trace
    for _ in range(args.runs):
        for name, src, no_steal in variants:
            for w in counts:
                rec = run_once(src, w, args.figures, args.preset, no_steal, trace)
                runs.setdefault((name, w), []).append(rec)
                print(f"{name} workers {w}: wall {rec['outer_wall']:.1f} s, cpu "
                      f"{rec['cpu']:.1f} s, load {rec['load'][0]:.1f}", flush=True)
                for line in rec.get("timeline", []):
                    print(line, flush=True)
    figs = sorted({f for recs in runs.values() for r in recs for f in r["stages"]}, key=int)
    keys = list(runs)
    head = " ".join(f"{n[:4]}/w{w}".rjust(21) for n, w in keys)
    print("\nper figure (median over runs): compute wall s | main CPU s + workers CPU s | "
          "plot+report wall s")
    print(f"{'fig':>3} {head}")
    for f in figs:
        cells = []
        for k in keys:
            st = [r["stages"].get(f, {}) for r in runs[k]]
            cw = _median([s["compute"]["wall"] for s in st if "compute" in s])
            cc = _median([s["compute"]["cpu"] for s in st if "compute" in s])
            wc = _median([s["compute"]["worker_cpu"] for s in st if "compute" in s])
            pr = _median([s["plot"]["wall"] + s.get("report", {}).get("wall", 0.0) for s in st
                          if "plot" in s])
            cells.append(f"{cw:5.1f}|{cc:5.1f}+{wc:5.1f}|{pr:4.1f}")
        print(f"{f:>3} " + " ".join(c.rjust(21) for c in cells))
    print("\nserial timeline (median, s from the runner's start): before the first compute | "
          "compute of all figures | after the last compute (plot + report + write_report) | "
          "plot, report, write_report walls of the last figure")
    for k in keys:
        recs = runs[k]

        def med(fn, recs=recs):
            return _median([fn(r) for r in recs])

        def last(r):
            return max(r["stages"].values(), key=lambda s: s["compute"]["end"])

        first = med(lambda r: min(s["compute"]["start"] for s in r["stages"].values()))
        comp = med(lambda r: last(r)["compute"]["end"]
                   - min(s["compute"]["start"] for s in r["stages"].values()))
        tail = med(lambda r: r["wall"] - last(r)["compute"]["end"])
        print(f"  {k[0]} workers {k[1]}: {first:.2f} | {comp:.2f} | {tail:.2f} | plot "
              f"{med(lambda r: last(r)['plot']['wall']):.2f}, report "
              + (f"{med(lambda r: last(r)['report']['wall']):.2f}"
                 if all("report" in last(r) for r in recs) else "on the pool")
              + ", write_report "
              f"{med(lambda r: r['write_report'].get('wall', float('nan'))):.2f}; "
              f"imports before the runner {med(lambda r: r['imports_s']):.2f}; outer wall "
              f"{med(lambda r: r['outer_wall']):.2f}")

    print("\nwhole run (median): wall s, CPU s of the process tree, numba loads in the main "
          "process s, pool ready after s (every worker up) and warm after s (every worker has "
          "returned a block), blocks computed in this process (with a pool: taken while it "
          "warms up) and their wall s")
    for k in keys:
        recs = runs[k]
        print(f"  {k[0]} workers {k[1]}: wall {_median([r['outer_wall'] for r in recs]):.1f}, "
              f"cpu {_median([r['cpu'] for r in recs]):.1f}, numba "
              f"{_median([r['numba_main_s'] for r in recs]):.1f}, pool "
              + (f"{_median([r['pool'].get('ready_after_s', float('nan')) for r in recs]):.2f}"
                 f", warm {_median([r['pool'].get('warm_after_s', float('nan')) for r in recs]):.2f}"
                 if any(r["pool"] for r in recs) else "not started")
              + f", here {_median([r.get('here', {}).get('blocks', 0) for r in recs]):.0f} blocks "
                f"{_median([r.get('here', {}).get('seconds', 0.0) for r in recs]):.2f} s")
    for name, _, _ in variants:
        if len(counts) >= 2 and (name, counts[0]) in runs and (name, counts[1]) in runs:
            pairs = [b["outer_wall"] / a["outer_wall"]
                     for a, b in zip(runs[(name, counts[0])], runs[(name, counts[1])])]
            print(f"  {name}: wall ratio workers {counts[1]} / workers {counts[0]}, median of "
                  f"{len(pairs)} pair(s): {_median(pairs):.3f} (pairs {[round(p, 3) for p in pairs]})")
    for other, _, _ in variants[1:]:
        for w in counts:
            pairs = [b["outer_wall"] / a["outer_wall"]
                     for a, b in zip(runs[(other, w)], runs[("new", w)])]
            print(f"  workers {w}: wall ratio new / {other}, median of {len(pairs)} pair(s): "
                  f"{_median(pairs):.3f}")
    from isostat.figures.runner import compare_reports

    first = runs[keys[0]][0]["out"]
    for k in keys:
        for r in runs[k]:
            same, total, diffs = compare_reports(first, r["out"])
            print(f"numbers: {k[0]} workers {k[1]} vs {keys[0][0]} workers {keys[0][1]}: "
                  f"{same} of {total} identical" + (f"; {len(diffs)} differences, first: "
                                                    f"{diffs[0]}" if diffs else ""))
    for recs in runs.values():
        for r in recs:
            shutil.rmtree(Path(r["out"]).parent, ignore_errors=True)
    print(f"# load after {os.getloadavg()}")


if __name__ == "__main__":
    main()
