"""Throughput and memory of the exact isostatic engine, as a user gets it.

Prints, measured side by side in one run (medians over ``--repeat`` calls):

1. ``W = H = 2000`` generate + propagate with :func:`stream_realisation`:
   the **default configuration** (no thread count or environment variable
   set: what the README's tour runs), the same with one numba thread forced,
   and the plain NumPy reference — each on a quiet machine and again while a
   competitor process keeps one core busy.  Sites per second; the same seed
   gives the same result in every configuration.
2. ``--wide``: very wide rows (``W = 65536``): the default (serial kernels)
   against the opt-in row-parallel kernels (``threads=`` all cores), quiet
   and loaded — is row parallelism worth it, and when?
3. ``--huge``: one ``W = H = 100 000`` realisation (10^10 sites), streaming,
   in a fresh subprocess: wall time, peak RSS and the final log10 D_y.

Usage::

    python benchmarks/bench_isostatic.py            # part 1 (about a minute)
    python benchmarks/bench_isostatic.py --wide     # parts 1 and 2
    python benchmarks/bench_isostatic.py --huge     # parts 1 and 3 (several minutes)
    python benchmarks/bench_isostatic.py --huge-only --size 100000
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import statistics
import subprocess
import sys
import time


def _time(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), statistics.median(times), out


@contextlib.contextmanager
def busy_core(enabled: bool = True):
    """A competitor process spinning on one core for the duration of the block."""
    proc = (subprocess.Popen([sys.executable, "-c", "while True: pass"]) if enabled else None)
    try:
        time.sleep(0.2 if enabled else 0.0)
        yield
    finally:
        if proc is not None:
            proc.kill()
            proc.wait()


def _stream_configurations(width: int, height: int, repeat: int, seed: int,
                           numpy_reference: bool, opt_in_threads: int | None = None) -> dict:
    """Median seconds of each configuration, quiet and with one core busy."""
    import numba

    from isostat.lattice.exact import displacements, stream_realisation
    from isostat.lattice.network import generate_network

    stream_realisation(64, 64, seed=0)                       # load compiled kernels
    default_threads = numba.get_num_threads()

    def stream():
        return stream_realisation(width, height, seed=seed)

    def forced_one_thread():
        numba.set_num_threads(1)
        try:
            return stream_realisation(width, height, seed=seed)
        finally:
            numba.set_num_threads(default_threads)

    def row_parallel():
        return stream_realisation(width, height, seed=seed, threads=opt_in_threads)

    def numpy_ref():
        net = generate_network(width, height, seed=seed, method="numpy")
        return displacements(net, method="numpy")

    configs = [("default", stream, repeat), ("one_thread_forced", forced_one_thread, repeat)]
    if opt_in_threads:
        row_parallel()                                       # compile the parallel variant
        configs.append((f"row_parallel_{opt_in_threads}_threads", row_parallel, repeat))
    if numpy_reference:
        configs.append(("numpy_reference", numpy_ref, 1))
    out = {"width": width, "height": height, "sites": width * height,
           "numba_default_threads": default_threads, "repeat": repeat}
    results = {}
    for loaded in (False, True):
        tag = "loaded" if loaded else "quiet"
        with busy_core(loaded):
            for name, fn, rep in configs:
                best, med, res = _time(fn, rep)
                out[f"{name}_{tag}_median_s"] = med
                out[f"{name}_{tag}_best_s"] = best
                if name != "numpy_reference":
                    results[(name, tag)] = (res.log10_Dy, res.row_log10_sum_dy2.tobytes())
                else:
                    dy = res.susceptibility_y
                    out["log10_Dy_numpy_reference"] = math.log10(dy) if dy > 0 else -math.inf
    first = next(iter(results.values()))
    out["identical_in_every_configuration"] = all(v == first for v in results.values())
    out["log10_Dy"] = first[0]
    for tag in ("quiet", "loaded"):
        d = out[f"default_{tag}_median_s"]
        out[f"default_msites_per_s_{tag}"] = width * height / d / 1e6
        out[f"default_over_one_thread_{tag}"] = d / out[f"one_thread_forced_{tag}_median_s"]
        if numpy_reference:
            out[f"numpy_over_default_{tag}"] = out[f"numpy_reference_{tag}_median_s"] / d
        if opt_in_threads:
            out[f"default_over_row_parallel_{tag}"] = (
                d / out[f"row_parallel_{opt_in_threads}_threads_{tag}_median_s"])
    return out


def throughput(size: int, repeat: int, seed: int) -> dict:
    return _stream_configurations(size, size, repeat, seed, numpy_reference=True)


def wide(width: int, height: int, repeat: int, seed: int) -> dict:
    """Very wide rows: the default (serial) against the opt-in row-parallel kernels."""
    return _stream_configurations(width, height, repeat, seed, numpy_reference=False,
                                  opt_in_threads=os.cpu_count() or 1)


def huge(size: int, seed: int) -> dict:
    """One streamed realisation in a fresh interpreter: wall time, peak RSS, log10 D_y."""
    code = (
        "import json, resource, time, sys\n"
        "from isostat.lattice.exact import stream_realisation\n"
        "stream_realisation(64, 64, seed=0)\n"
        "t = time.perf_counter()\n"
        f"r = stream_realisation({size}, {size}, seed={seed})\n"
        "dt = time.perf_counter() - t\n"
        "rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print(json.dumps({'size': r.width, 'sites': r.width * r.height, 'seconds': dt,\n"
        "  'peak_rss_bytes': rss, 'log10_Dy': r.log10_Dy, 'log10_D': r.log10_D,\n"
        "  'log2_max_row_scale': r.log2_scale,\n"
        "  'reaction_over_weight': r.boundary_reaction / r.total_weight}))\n"
    )
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    rec["wall_seconds_with_startup"] = time.perf_counter() - t
    return rec


def _print_configurations(label: str, t: dict) -> None:
    print(json.dumps(t, indent=1))
    line = [f"{label} {t['width']}x{t['height']}:"]
    for tag in ("quiet", "loaded"):
        part = (f"{tag}: default {t[f'default_{tag}_median_s']:.3f} s "
                f"({t[f'default_msites_per_s_{tag}']:.1f} Msites/s), one thread forced "
                f"{t[f'one_thread_forced_{tag}_median_s']:.3f} s (default/forced "
                f"{t[f'default_over_one_thread_{tag}']:.2f})")
        if f"numpy_reference_{tag}_median_s" in t:
            part += (f", NumPy reference {t[f'numpy_reference_{tag}_median_s']:.2f} s "
                     f"({t[f'numpy_over_default_{tag}']:.1f}x slower)")
        for k in t:
            if k.startswith("row_parallel_") and k.endswith(f"_{tag}_median_s"):
                name = k[len("row_parallel_"):-len(f"_{tag}_median_s")]
                ratio = t[f"default_over_row_parallel_{tag}"]
                part += f", opt-in {name} {t[k]:.3f} s (default/opt-in {ratio:.2f})"
        line.append(part)
    line.append(f"identical in every configuration: {t['identical_in_every_configuration']}")
    print("\n  ".join(line))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=100_000, help="W = H of the huge run")
    ap.add_argument("--throughput-size", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--wide", action="store_true", help="also measure very wide rows")
    ap.add_argument("--wide-width", type=int, default=65536)
    ap.add_argument("--wide-height", type=int, default=400)
    ap.add_argument("--huge", action="store_true", help="also run the 10^10-site realisation")
    ap.add_argument("--huge-only", action="store_true")
    args = ap.parse_args()
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}; "
          f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', '(unset)')}")
    if not args.huge_only:
        _print_configurations("throughput", throughput(args.throughput_size, args.repeat,
                                                       args.seed))
    if args.wide:
        _print_configurations("wide rows", wide(args.wide_width, args.wide_height, args.repeat,
                                                args.seed))
    if args.huge or args.huge_only:
        h = huge(args.size, args.seed)
        print(json.dumps(h, indent=1))
        print(f"huge {h['size']}x{h['size']} ({h['sites']:.3g} sites): {h['seconds']:.1f} s, "
              f"peak RSS {h['peak_rss_bytes'] / 2**30:.2f} GiB, log10 D_y = {h['log10_Dy']:.2f}")


if __name__ == "__main__":
    main()
