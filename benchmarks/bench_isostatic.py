"""Throughput and memory of the streaming exact engine, as a user gets it (issue 26).

Prints, measured side by side in one run (medians and bests over ``--repeat`` calls):

1. ``W = H = 2000`` and ``W = H = 20000`` (``--sizes``): :func:`stream_realisation` on the
   **default path** (no thread setting: the segmented engine), the previous engine
   (``engine="previous"``, isostat 0.1: today's kernel before issue 26) and, at the sizes
   up to ``--numpy-max`` only, the plain NumPy row loop (``generate_network(method="numpy")``
   + ``displacements(method="numpy")``), and the per-value-exponent path that heights
   beyond ~2 x 10^4 run on (from the first row on: ``per_value=True``) — each
   quiet and again while a competitor process
   keeps one core busy.  M sites/s per core (single thread), ratios, and whether every
   configuration gave the same numbers, bit for bit.
2. Where the time goes: the generation pass alone, the bottom-up pass alone, and the
   SplitMix64 draws alone (one per site), at ``W = H = 2000``.
3. The memory-bandwidth floor: a NumPy copy of the bytes the engine must move (the packed
   configurations, written and read once, and the three rows of forces and displacements
   per row), and the copy rate of a large array.
4. ``--huge``: one realisation each at ``10^4 x 10^4``, ``10^5 x 10^5`` and
   ``10^6 x 10^4`` (width x height), each in a fresh interpreter: wall time, peak RSS,
   the planned memory, log10 D_y (``--huge-sizes`` to choose; ``--huge-threads``).

Usage::

    python benchmarks/bench_isostatic.py                      # parts 1-3 (a few minutes)
    python benchmarks/bench_isostatic.py --huge               # and part 4 (long)
    python benchmarks/bench_isostatic.py --huge-only --huge-sizes 100000x100000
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


def _numpy_row_loop(width, height, seed):
    from isostat.lattice.exact import displacements
    from isostat.lattice.network import generate_network

    net = generate_network(width, height, seed=seed, method="numpy")
    return displacements(net, method="numpy")


def throughput(size: int, repeat: int, seed: int, numpy_reference: bool) -> dict:
    """Median and best seconds of each configuration, quiet and with one core busy."""
    from isostat.lattice.exact import stream_realisation

    stream_realisation(64, 64, seed=0)                       # load compiled kernels
    stream_realisation(64, 64, seed=0, engine="previous")
    configs = [("default", lambda: stream_realisation(size, size, seed=seed), repeat),
               ("previous_engine",
                lambda: stream_realisation(size, size, seed=seed, engine="previous"), repeat),
               # rows on per-value exponents from the first row on (the path of heights
               # beyond ~2e4): its speed, not the default's
               ("per_value_path",
                lambda: stream_realisation(size, size, seed=seed, per_value=True), repeat)]
    if numpy_reference:
        configs.append(("numpy_row_loop", lambda: _numpy_row_loop(size, size, seed), 1))
    out = {"width": size, "height": size, "sites": size * size, "repeat": repeat, "seed": seed}
    results = {}
    for loaded in (False, True):
        tag = "loaded" if loaded else "quiet"
        with busy_core(loaded):
            for name, fn, rep in configs:
                best, med, res = _time(fn, rep)
                out[f"{name}_{tag}_median_s"] = med
                out[f"{name}_{tag}_best_s"] = best
                out[f"{name}_{tag}_msites_per_s"] = size * size / med / 1e6
                if name == "per_value_path":
                    out[f"log10_Dy_per_value_path_{tag}"] = res.log10_Dy
                elif name != "numpy_row_loop":
                    results[(name, tag)] = (res.log10_Dy, res.row_log10_sum_dy2.tobytes(),
                                            res.row_zero.tobytes(), res.last_rows_dy.tobytes())
                else:
                    dy = res.susceptibility_y
                    out["log10_Dy_numpy_row_loop"] = math.log10(dy) if dy > 0 else -math.inf
    first = next(iter(results.values()))
    out["bit_identical_default_and_previous"] = all(v == first for v in results.values())
    out["log10_Dy"] = first[0]
    for tag in ("quiet", "loaded"):
        d = out[f"default_{tag}_median_s"]
        out[f"previous_over_default_{tag}"] = out[f"previous_engine_{tag}_median_s"] / d
        if numpy_reference:
            out[f"numpy_over_default_{tag}"] = out[f"numpy_row_loop_{tag}_median_s"] / d
    return out


def breakdown(size: int, repeat: int, seed: int) -> dict:
    """Seconds of the generation pass, the bottom-up pass and the draws alone (W = H = size)."""
    import numpy as np

    from isostat.lattice import _kernels, exact
    from isostat.lattice.network import network_keys

    W = H = size
    keys = [np.uint64(k) for k in network_keys(seed)]
    thr = _kernels.s_threshold(0.5)
    buf = np.zeros((H - 2, (W + 3) // 4), dtype=np.uint8)

    def generation():
        st = exact._GenState(W, 1.0)
        _kernels.stream_generate(W, H - 1, 2, keys[0], keys[2], thr, 1.0, 0.0, st.rows,
                                 st.wts, st.codes, buf, 2, 0.0)

    def generation_unpacked():
        st = exact._GenState(W, 1.0)
        _kernels.stream_generate(W, H - 1, 2, keys[0], keys[2], thr, 1.0, 0.0, st.rows,
                                 st.wts, st.codes, buf[:0], 2, 0.0)

    outs = exact._stream_outputs(H, W, 0, 10)
    none = np.zeros(0, dtype=np.int64)

    def bottom_up():
        X = np.zeros((3, W + 2))
        Y = np.zeros((3, W + 2))
        Y[1, W // 2 + 1] = 1.0
        EX = np.full((3, W + 2), _kernels._NEG_EXP, dtype=np.int64)
        _kernels.stream_displace(W, H, 2, H - 1, buf, 2, 0, W // 2, 1, 0, 0.0, 400, none,
                                 -20.0, 4, X, Y, EX, EX.copy(), np.zeros(3, dtype=np.int64),
                                 np.zeros(W + 8, dtype=np.uint8), np.zeros(2, dtype=np.int64),
                                 *outs, np.zeros(W), np.zeros(W))

    draws = np.zeros(W * H // 8, dtype=np.uint8)
    _kernels.draw_bits(W * H, keys[0], draws)

    out = {"width": W, "height": H}
    for name, fn in (("generation_pass", generation),
                     ("generation_pass_without_packing", generation_unpacked),
                     ("bottom_up_pass", bottom_up),
                     ("splitmix64_draws", lambda: _kernels.draw_bits(W * H, keys[0], draws))):
        fn()
        best, med, _ = _time(fn, repeat)
        out[f"{name}_median_s"] = med
        out[f"{name}_best_s"] = best
        out[f"{name}_ns_per_site"] = med / (W * H) * 1e9
    cone = int(outs[4].sum())
    out["cone_sites"] = cone
    out["bottom_up_ns_per_cone_site"] = out["bottom_up_pass_median_s"] / cone * 1e9
    return out


def bandwidth_floor(size: int, repeat: int) -> dict:
    """Seconds a NumPy copy takes to move the bytes the engine moves, and a large copy's rate."""
    import numpy as np

    W = H = size
    big = np.ones(2**27 // 8 * 4)          # 512 MiB: memory, not cache
    dst = np.empty_like(big)
    best, med, _ = _time(lambda: np.copyto(dst, big), max(3, repeat // 2))
    dram = 2 * big.nbytes / med              # read + write
    # Per row: generation reads 3 rows of forces and writes 3 (+ codes); the bottom-up pass
    # reads 3 rows of displacements and writes 2 over the cone (half the lattice at W = H).
    row = np.ones(3 * (W + 2))
    row_dst = np.empty_like(row)

    def rows():
        for _ in range(H):
            np.copyto(row_dst, row)

    best_r, med_r, _ = _time(rows, repeat)
    per_site_bytes = 48 + 0.25 + 0.5 * 40 + 0.25
    return {"dram_copy_gb_per_s": dram / 1e9, "ring_copy_s": med_r,
            "ring_copy_gb_per_s": 2 * row.nbytes * H / med_r / 1e9,
            "bytes_per_site": per_site_bytes,
            "floor_s_from_cache_copy": per_site_bytes * W * H / (2 * row.nbytes * H / med_r),
            "floor_s_packed_configurations_dram": 0.5 * W * H / dram}


def huge(width: int, height: int, seed: int, threads: int | None) -> dict:
    """One streamed realisation in a fresh interpreter: wall time, peak RSS, log10 D_y."""
    code = (
        "import json, resource, time, sys\n"
        "from isostat.lattice.exact import stream_plan, stream_realisation\n"
        "stream_realisation(64, 64, seed=0)\n"
        f"plan = stream_plan({width}, {height}, threads={threads})\n"
        "t = time.perf_counter()\n"
        f"r = stream_realisation({width}, {height}, seed={seed}, threads={threads})\n"
        "dt = time.perf_counter() - t\n"
        "rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print(json.dumps({'width': r.width, 'height': r.height, 'sites': r.width * r.height,\n"
        "  'seconds': dt, 'peak_rss_bytes': rss, 'planned_bytes': plan.nbytes,\n"
        "  'segments': plan.segments, 'segment_rows': plan.segment_rows,\n"
        "  'log10_Dy': r.log10_Dy, 'log10_D': r.log10_D, 'log2_max_row_scale': r.log2_scale,\n"
        "  'reaction_over_weight': r.boundary_reaction / r.total_weight}))\n"
    )
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    rec["threads"] = threads
    rec["wall_seconds_with_startup"] = time.perf_counter() - t
    return rec


def _print_throughput(t: dict) -> None:
    print(json.dumps(t, indent=1))
    line = [f"throughput {t['width']}x{t['height']} (seed {t['seed']}):"]
    for tag in ("quiet", "loaded"):
        part = (f"{tag}: default {t[f'default_{tag}_median_s']:.3f} s "
                f"({t[f'default_{tag}_msites_per_s']:.1f} M sites/s/core), previous engine "
                f"{t[f'previous_engine_{tag}_median_s']:.3f} s "
                f"({t[f'previous_engine_{tag}_msites_per_s']:.1f}; "
                f"{t[f'previous_over_default_{tag}']:.2f}x the default's time), per-value "
                f"path {t[f'per_value_path_{tag}_median_s']:.3f} s "
                f"({t[f'per_value_path_{tag}_msites_per_s']:.1f})")
        if f"numpy_row_loop_{tag}_median_s" in t:
            part += (f", NumPy row loop {t[f'numpy_row_loop_{tag}_median_s']:.2f} s "
                     f"({t[f'numpy_over_default_{tag}']:.1f}x slower than the default)")
        line.append(part)
    line.append(f"bit-identical default vs previous engine: "
                f"{t['bit_identical_default_and_previous']}")
    print("\n  ".join(line))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=str, default="2000,20000", help="W = H of part 1")
    ap.add_argument("--numpy-max", type=int, default=2000,
                    help="largest size at which the NumPy row loop is timed")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--huge", action="store_true", help="also run part 4")
    ap.add_argument("--huge-only", action="store_true")
    ap.add_argument("--huge-sizes", type=str, default="10000x10000,100000x100000,1000000x10000")
    ap.add_argument("--huge-threads", type=int, default=2)
    args = ap.parse_args()
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}; "
          f"load average {os.getloadavg()[0]:.2f} at start")
    if not args.huge_only:
        for size in (int(x) for x in args.sizes.split(",")):
            rep = args.repeat if size <= 5000 else max(1, args.repeat // 3)
            _print_throughput(throughput(size, rep, args.seed, size <= args.numpy_max))
        b = breakdown(2000, args.repeat, args.seed)
        print(json.dumps(b, indent=1))
        print(f"breakdown 2000x2000: generation {b['generation_pass_ns_per_site']:.2f} ns/site "
              f"(without packing {b['generation_pass_without_packing_ns_per_site']:.2f}), "
              f"draws alone {b['splitmix64_draws_ns_per_site']:.2f}, bottom-up "
              f"{b['bottom_up_pass_ns_per_site']:.2f} ns/site "
              f"({b['bottom_up_ns_per_cone_site']:.2f} per cone site)")
        f = bandwidth_floor(2000, args.repeat)
        print(json.dumps(f, indent=1))
        print(f"bandwidth floor 2000x2000: {f['floor_s_from_cache_copy'] * 1e3:.1f} ms to copy the "
              f"{f['bytes_per_site']:.1f} B/site the engine moves (cache-resident rows, "
              f"{f['ring_copy_gb_per_s']:.1f} GB/s); the packed configurations through memory: "
              f"{f['floor_s_packed_configurations_dram'] * 1e3:.2f} ms "
              f"(large-array copy {f['dram_copy_gb_per_s']:.1f} GB/s)")
        print(f"# load average {os.getloadavg()[0]:.2f} at the end of parts 1-3")
    if args.huge or args.huge_only:
        for spec in args.huge_sizes.split(","):
            w, h = (int(x) for x in spec.split("x"))
            rec = huge(w, h, args.seed, args.huge_threads)
            print(json.dumps(rec, indent=1))
            print(f"huge {w}x{h} ({rec['sites']:.3g} sites, threads={rec['threads']}): "
                  f"{rec['seconds']:.1f} s, peak RSS {rec['peak_rss_bytes'] / 2**30:.2f} GiB "
                  f"(planned {rec['planned_bytes'] / 2**30:.2f} GiB, {rec['segments']} segments "
                  f"of {rec['segment_rows']} rows), log10 D_y = {rec['log10_Dy']:.2f}; "
                  f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
