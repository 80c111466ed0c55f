"""Throughput and memory of the streaming exact engine, as a user gets it (issue 26).

Prints, measured side by side in one run (medians and bests over ``--repeat`` calls):

1. ``W = H = 2000`` and ``W = H = 20000`` (``--sizes``): :func:`stream_realisation` on the
   **default path** (no thread setting), the previous engine (``engine="previous"``,
   isostat 0.1: the kernel before issue 26) and, at the sizes up to ``--numpy-max`` only,
   the plain NumPy row loop (``generate_network(method="numpy")`` +
   ``displacements(method="numpy")``), and the per-value-exponent path that heights beyond
   ~2 x 10^4 run on (from the first row on: ``per_value=True``) — each quiet and again
   while a competitor process keeps one core busy.  M sites/s per core (sites / wall
   seconds / threads the default path used), ratios, and whether every configuration gave
   the same numbers, bit for bit.  With ``--baseline-src DIR`` (the ``src`` of a checkout
   of the code to compare with, e.g. a worktree of ``main``), the default path of that code
   too, in fresh interpreters, run in turn with this code's (A B A B ...): today's kernel
   against the new one.
2. Where the time goes: the generation pass alone, the bottom-up pass alone, and the
   SplitMix64 draws alone (one per site), at ``W = H = 2000``.
3. The memory-bandwidth floor: a NumPy copy of the bytes the engine must move (the packed
   configurations, written and read once, and the three rows of forces and displacements
   per row), and the copy rate of a large array; at ``W = H = 2000`` and, for the rows of
   the huge sizes, at ``W = 10^5`` (rows out of L2).
4. The host's state (``--host-trace SECONDS``, default 20; 0 skips it): the same 2000 x 2000
   realisation over and over in this process for that long, each followed by a 64 MiB
   NumPy copy, so that the spread of M sites/s can be set beside the machine's copy rate
   at the same moments.  On this machine (a VM on a shared host) the realisation's speed
   switches between states every few seconds to minutes *within one process* (e.g. ~160,
   ~130 and ~105 M sites/s), and moves with the host's large-copy rate: a one-shot figure
   is one draw of that state, so this part prints the quantiles and the share of
   realisations at or above the issue's 150.
5. ``--huge``: one realisation each at ``10^4 x 10^4``, ``10^5 x 10^5`` and
   ``10^6 x 10^4`` (width x height), each in a fresh interpreter, on the default path
   (``--huge-threads`` to force a thread count): wall time, peak RSS, the planned memory,
   the threads used, the seconds of each part (top-down pass, regeneration, bottom-up
   pass), log10 D_y and a digest of every output; with ``--baseline-src`` the same for the
   baseline code, and whether the digests agree (``--huge-sizes`` to choose).

Usage::

    python benchmarks/bench_isostatic.py                      # parts 1-4 (a few minutes)
    python benchmarks/bench_isostatic.py --huge               # and part 5 (long)
    python benchmarks/bench_isostatic.py --huge --baseline-src ../base/src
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


#: Bytes the engine moves per site (8-byte values): the generation span reads three rows of
#: forces (D two rows up, LL and LR one up) and writes three, plus 2 bits of configuration;
#: the row-scaled bottom-up span reads three rows of displacements and writes two (40 B)
#: over the cone; on per-value exponents it reads X, Y, their exponents and the D row's
#: (48 B) and writes X, Y, exponents and the two row-scaled copies the sums read back (64 B).
GENERATION_BYTES = 48.25
ROW_SCALED_BYTES = 40.25
PER_VALUE_BYTES = 112.25


def bandwidth_floor(width: int, height: int, repeat: int, sample_rows: int | None = None) -> dict:
    """Seconds a NumPy copy takes to move the bytes the engine moves at ``width x height``,
    copying rows as wide as the engine's (cache or memory, as the engine's rows are), and a
    large copy's rate.  ``sample_rows`` rows are copied and the rate scaled to ``height``."""
    import numpy as np

    W, H = width, height
    n = min(H, sample_rows or H)
    big = np.ones(2**27 // 8 * 4)          # 512 MiB: memory, not cache
    dst = np.empty_like(big)
    best, med, _ = _time(lambda: np.copyto(dst, big), max(3, repeat // 2))
    dram = 2 * big.nbytes / med              # read + write
    # The engine's ring (seven rows of the width: in cache at W = 2000, out of L2 at 10^5),
    # copied as one block per row step, so that NumPy's per-call cost stays small.
    ring = np.ones((7, W + 2))
    out = np.empty_like(ring)
    steps = max(1, n // 7)

    def rows():
        for _ in range(steps):
            np.copyto(out, ring)

    best_r, med_r, _ = _time(rows, repeat)
    rate = 2 * ring.nbytes * steps / med_r          # bytes read + written per second
    cone = 0.5 if W >= H else 1.0 - 0.5 * W / H   # cone share of the sites
    full_storage = GENERATION_BYTES + cone * ROW_SCALED_BYTES
    checkpointed = GENERATION_BYTES + cone * (GENERATION_BYTES + PER_VALUE_BYTES)
    sites = float(W) * H
    return {"width": W, "height": H, "dram_copy_gb_per_s": dram / 1e9,
            "row_copy_gb_per_s": rate / 1e9, "cone_share": cone,
            "bytes_per_site_full_storage_row_scaled": full_storage,
            "bytes_per_site_checkpointed_per_value": checkpointed,
            "floor_s_full_storage_row_scaled": full_storage * sites / rate,
            "floor_s_checkpointed_per_value": checkpointed * sites / rate,
            "floor_s_packed_configurations_dram": 0.5 * sites / dram}


_DIGEST = (
    "import hashlib\n"
    "def digest(r):\n"
    "    h = hashlib.sha256()\n"
    "    for a in (r.row_log10_sum_dy2, r.row_log10_max_dy, r.row_cone, r.row_zero,\n"
    "              r.row_positive, r.last_rows_dy):\n"
    "        h.update(a.tobytes())\n"
    "    h.update(repr((r.log10_Dy, r.log10_D, r.boundary_reaction, r.log2_scale)).encode())\n"
    "    return h.hexdigest()[:16]\n"
)


def _env(src: str | None) -> dict | None:
    """The environment of a fresh interpreter importing isostat from ``src`` (None: as this one)."""
    if src is None:
        return None
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.abspath(src)
    return env


def default_path_seconds(size: int, repeat: int, seed: int, src: str | None) -> list[float]:
    """Seconds of ``repeat`` default-path realisations ``size x size`` in a fresh interpreter
    importing isostat from ``src`` (after one warm-up)."""
    code = ("import json, time\n"
            "from isostat.lattice.exact import stream_realisation\n"
            f"stream_realisation({size}, {size}, seed={seed})\n"
            "out = []\n"
            f"for _ in range({repeat}):\n"
            "    t = time.perf_counter()\n"
            f"    stream_realisation({size}, {size}, seed={seed})\n"
            "    out.append(time.perf_counter() - t)\n"
            "print(json.dumps(out))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env=_env(src))
    return json.loads(proc.stdout.strip().splitlines()[-1])


def against_baseline(size: int, repeat: int, seed: int, baseline_src: str) -> dict:
    """Default path of this code (A) and of the baseline (B), in turn, quiet and busy."""
    import isostat.lattice.exact as exact

    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(exact.__file__))))
    threads = exact.stream_threads(size, size)
    out = {"width": size, "height": size, "threads_new": threads}
    for loaded in (False, True):
        tag = "loaded" if loaded else "quiet"
        a, b = [], []
        with busy_core(loaded):
            for _ in range(repeat):
                a += default_path_seconds(size, 1, seed, here)
                b += default_path_seconds(size, 1, seed, baseline_src)
        ma, mb = statistics.median(a), statistics.median(b)
        ratios = sorted(x / y for x, y in zip(a, b))
        out[f"new_{tag}_median_s"] = ma
        out[f"baseline_{tag}_median_s"] = mb
        out[f"new_{tag}_msites_per_s_per_core"] = size * size / ma / 1e6 / threads
        out[f"baseline_{tag}_msites_per_s_per_core"] = size * size / mb / 1e6
        out[f"new_over_baseline_{tag}_paired_median"] = statistics.median(ratios)
    return out


def huge(width: int, height: int, seed: int, threads: int | None, src: str | None = None,
         reaction: bool = False) -> dict:
    """One streamed realisation in a fresh interpreter (isostat from ``src``): wall time,
    peak RSS, the planned memory, the parts' seconds, log10 D_y and a digest of the outputs.
    ``reaction=False`` is what the command line and the ensembles run (no boundary reaction);
    True the API's default."""
    code = (
        "import json, os, resource, time, sys\n"
        "from isostat.lattice import exact\n"
        "from isostat.lattice.exact import stream_plan, stream_realisation\n"
        + _DIGEST +
        "stream_realisation(64, 64, seed=0)\n"
        f"plan = stream_plan({width}, {height}, threads={threads})\n"
        "load = os.getloadavg()[0]\n"
        "t = time.perf_counter()\n"
        "c = time.process_time()\n"
        f"r = stream_realisation({width}, {height}, seed={seed}, threads={threads}, "
        f"reaction={reaction})\n"
        "dt = time.perf_counter() - t\n"
        "cpu = time.process_time() - c\n"
        # VmHWM: this process's own peak (ru_maxrss also counts the parent's pages at fork)
        "try:\n"
        "    rss = [int(x.split()[1]) * 1024 for x in open('/proc/self/status')\n"
        "           if x.startswith('VmHWM')][0]\n"
        "except (OSError, IndexError):\n"
        "    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print(json.dumps({'width': r.width, 'height': r.height, 'sites': r.width * r.height,\n"
        "  'seconds': dt, 'cpu_seconds': cpu, 'peak_rss_bytes': rss,\n"
        "  'planned_bytes': plan.nbytes, 'threads_used': getattr(plan, 'threads', 1),\n"
        "  'segments': plan.segments, 'segment_rows': plan.segment_rows,\n"
        "  'parts': getattr(r, 'phase_seconds', None),\n"
        "  'log10_Dy': r.log10_Dy, 'log10_D': r.log10_D, 'log2_max_row_scale': r.log2_scale,\n"
        "  'reaction_over_weight': r.boundary_reaction / r.total_weight,\n"
        f"  'reaction': {reaction},\n"
        "  'digest': digest(r), 'load_at_start': load, 'load_at_end': os.getloadavg()[0]}))\n"
    )
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env=_env(src))
    rec = json.loads(proc.stdout.strip().splitlines()[-1])
    rec["threads"] = threads
    rec["src"] = src or "this"
    rec["wall_seconds_with_startup"] = time.perf_counter() - t
    return rec


def host_trace(size: int, seconds: float, seed: int) -> dict:
    """Realisations ``size x size`` back to back for ``seconds``, each followed by a 64 MiB
    copy: quantiles of the M sites/s, the share at or above 150, and their correlation
    with the copy rate measured next to each (the host's state, not the code's)."""
    import numpy as np

    from isostat.lattice.exact import stream_realisation

    stream_realisation(size, size, seed=seed)
    src = np.ones(2**23)                     # 64 MiB: beyond every cache
    dst = np.empty_like(src)
    rate, copy, stamp = [], [], []
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        t = time.perf_counter()
        stream_realisation(size, size, seed=seed)
        t1 = time.perf_counter()
        np.copyto(dst, src)
        t2 = time.perf_counter()
        rate.append(size * size / (t1 - t) / 1e6)
        copy.append(2 * src.nbytes / (t2 - t1) / 1e9)
        stamp.append(t - t0)
    r, c = np.array(rate), np.array(copy)
    q = np.quantile(r, [0.05, 0.25, 0.5, 0.75, 0.95])
    # the trace in tenths of the run: how the state moves with time
    tenths = [float(np.median(x)) for x in np.array_split(r, 10)]
    return {"width": size, "height": size, "seconds": seconds, "realisations": len(r),
            "msites_per_s_quantiles_5_25_50_75_95": [float(x) for x in q],
            "share_at_or_above_150": float(np.mean(r >= 150.0)),
            "median_by_tenth_of_the_run": tenths,
            "copy_gb_per_s_median": float(np.median(c)),
            "correlation_with_copy_rate": float(np.corrcoef(r, c)[0, 1]) if len(r) > 2
            else float("nan")}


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
    ap.add_argument("--host-trace", type=float, default=20.0,
                    help="seconds of part 4, the host-state trace at 2000 x 2000 (0: skip)")
    ap.add_argument("--huge", action="store_true", help="also run part 5")
    ap.add_argument("--huge-only", action="store_true")
    ap.add_argument("--huge-busy", action="store_true",
                    help="part 5 also with one core kept busy (this code, not the baseline)")
    ap.add_argument("--huge-sizes", type=str, default="10000x10000,100000x100000,1000000x10000")
    ap.add_argument("--huge-reaction", action="store_true",
                    help="part 5 with the boundary reaction (the API's default); without it "
                         "(the default here) as the command line and the ensembles run")
    ap.add_argument("--huge-threads", type=int, default=None,
                    help="threads of part 5 (default: none given, the default path)")
    ap.add_argument("--baseline-src", default=None,
                    help="src directory of the code to compare with (today's kernel)")
    args = ap.parse_args()
    print(f"# machine: {os.cpu_count()} cpus; python {sys.version.split()[0]}; "
          f"load average {os.getloadavg()[0]:.2f} at start")
    if not args.huge_only:
        for size in (int(x) for x in args.sizes.split(",")):
            rep = args.repeat if size <= 5000 else max(1, args.repeat // 3)
            _print_throughput(throughput(size, rep, args.seed, size <= args.numpy_max))
            if args.baseline_src:
                c = against_baseline(size, rep, args.seed, args.baseline_src)
                print(json.dumps(c, indent=1))
                print(f"default path {size}x{size}, new vs baseline ({args.baseline_src}): quiet "
                      f"{c['new_quiet_msites_per_s_per_core']:.1f} vs "
                      f"{c['baseline_quiet_msites_per_s_per_core']:.1f} M sites/s/core "
                      f"(paired time ratio {c['new_over_baseline_quiet_paired_median']:.3f}); "
                      f"one core busy {c['new_loaded_msites_per_s_per_core']:.1f} vs "
                      f"{c['baseline_loaded_msites_per_s_per_core']:.1f} "
                      f"({c['new_over_baseline_loaded_paired_median']:.3f}); new uses "
                      f"{c['threads_new']} thread(s)")
        b = breakdown(2000, args.repeat, args.seed)
        print(json.dumps(b, indent=1))
        print(f"breakdown 2000x2000: generation {b['generation_pass_ns_per_site']:.2f} ns/site "
              f"(without packing {b['generation_pass_without_packing_ns_per_site']:.2f}), "
              f"draws alone {b['splitmix64_draws_ns_per_site']:.2f}, bottom-up "
              f"{b['bottom_up_pass_ns_per_site']:.2f} ns/site "
              f"({b['bottom_up_ns_per_cone_site']:.2f} per cone site)")
        for w, h, sample in ((2000, 2000, None), (100000, 100000, 2000)):
            f = bandwidth_floor(w, h, args.repeat, sample)
            print(json.dumps(f, indent=1))
            print(f"bandwidth floor {w}x{h}: rows of {w} copied at {f['row_copy_gb_per_s']:.1f} "
                  f"GB/s: {f['floor_s_full_storage_row_scaled']:.3g} s for the "
                  f"{f['bytes_per_site_full_storage_row_scaled']:.0f} B/site of one pass and a "
                  f"row-scaled bottom-up pass, {f['floor_s_checkpointed_per_value']:.3g} s for "
                  f"the {f['bytes_per_site_checkpointed_per_value']:.0f} B/site of the "
                  f"checkpointed per-value engine; the packed configurations through memory "
                  f"{f['floor_s_packed_configurations_dram']:.3g} s (large-array copy "
                  f"{f['dram_copy_gb_per_s']:.1f} GB/s)")
        if args.host_trace > 0:
            ht = host_trace(2000, args.host_trace, args.seed)
            print(json.dumps(ht, indent=1))
            q = ht["msites_per_s_quantiles_5_25_50_75_95"]
            print(f"host state 2000x2000 over {ht['seconds']:.0f} s ({ht['realisations']} "
                  f"realisations in this process): M sites/s 5/25/50/75/95 % "
                  f"{' / '.join(f'{x:.1f}' for x in q)}; {100 * ht['share_at_or_above_150']:.0f} % "
                  f"at or above 150; by tenths of the run "
                  f"{' '.join(f'{x:.0f}' for x in ht['median_by_tenth_of_the_run'])}; "
                  f"correlation with the 64 MiB copy rate ({ht['copy_gb_per_s_median']:.1f} "
                  f"GB/s median) {ht['correlation_with_copy_rate']:.2f}")
        print(f"# load average {os.getloadavg()[0]:.2f} at the end of parts 1-4")
    if args.huge or args.huge_only:
        for spec in args.huge_sizes.split(","):
            w, h = (int(x) for x in spec.split("x"))
            for src in (None, args.baseline_src) if args.baseline_src else (None,):
                # one core busy: the new code only (its default path uses both cores)
                for loaded in (False, True) if args.huge_busy and src is None else (False,):
                    with busy_core(loaded):
                        rec = huge(w, h, args.seed, args.huge_threads, src,
                                   args.huge_reaction)
                    rec["one_core_busy"] = loaded
                    print(json.dumps(rec, indent=1))
                    parts = rec.get("parts") or {}
                    part = ", ".join(f"{k[:-7]} {v:.1f} s" for k, v in parts.items()
                                     if k.endswith("_wall_s"))
                    print(f"huge {w}x{h} ({rec['sites']:.3g} sites, {rec['src']} code, "
                          f"reaction {'on' if rec['reaction'] else 'off'}, threads "
                          f"{rec['threads_used']}{', one core busy' if loaded else ''}): "
                          f"{rec['seconds']:.1f} s wall ({rec['cpu_seconds']:.1f} s CPU"
                          f"{'; ' + part if part else ''}), peak RSS "
                          f"{rec['peak_rss_bytes'] / 2**30:.2f} GiB (planned "
                          f"{rec['planned_bytes'] / 2**30:.2f} GiB, {rec['segments']} segments "
                          f"of {rec['segment_rows']} rows), log10 D_y = {rec['log10_Dy']:.2f}, "
                          f"digest {rec['digest']}; load average {rec['load_at_start']:.2f} at "
                          f"start, {rec['load_at_end']:.2f} at the end")


if __name__ == "__main__":
    main()
