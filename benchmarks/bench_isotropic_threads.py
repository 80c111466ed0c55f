"""The isotropic packings' L-BFGS stages on one thread or two (issue 24, part 2: N = 16384 in
<= 120 s): whole commands, and the cost of an evaluation paired.

``--commands``: ``isostat packing --protocol isotropic --grains N --pressure P --seed S --json``
through the CLI's ``main`` in this process (numba caches warm after the first), one JSON line
per seed: wall and CPU seconds of the command, its force evaluations, convergence, φ, z and
E/N of the packing, and per L-BFGS stage its pressure, evaluations, wall and CPU seconds and
how many kernel calls ran on one and on two threads (``--threads``: as the API's, default
None = the library's choice).  Counts do not depend on the load or the threads; seconds do.

``--per-eval``: from one jammed state (the library's packing at ``1e-3``, cached in
``--cache``), ``--evaluations`` L-BFGS evaluations toward ``1e-4`` by the serial kernel
(``_isotropic_kernels.lbfgs_compact_barostat``) and by the chunked one on one and on two
threads, interleaved ``--repeats`` times: wall and CPU nanoseconds per grain and evaluation,
and the ratios.  State the load (``uptime``) beside them.

Usage: python benchmarks/bench_isotropic_threads.py --commands --grains 16384 --seeds 1-5
       python benchmarks/bench_isotropic_threads.py --per-eval --grains 16384 --repeats 3
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import resource
import time

import numpy as np

from isostat.packing import _isotropic_kernels as _kern
from isostat.packing import isotropic as iso

try:
    from isostat.packing import _isotropic_threads as _thr
except ImportError:         # a checkout before the chunked kernel (--commands only: a baseline)
    _thr = None


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def commands(args) -> None:
    from isostat import cli

    stages = []
    real = iso._lbfgs_stage

    chunked = getattr(iso, "_lbfgs_chunked", None)

    def stage(*a, **k):
        if chunked is not None:
            chunked.last_choice = None
            if args.threads:
                a = a[:9] + (args.threads,)
        p = a[4]
        t0, c0 = time.perf_counter(), _cpu()
        out = real(*a, **k)
        choice = getattr(chunked, "last_choice", None)
        stages.append({"p": p, "evaluations": out[3], "wall_s": time.perf_counter() - t0,
                       "cpu_s": _cpu() - c0,
                       "calls": {str(k): v for k, v in (choice.calls if choice else {}).items()},
                       "seconds_by_threads": {str(k): round(v, 2) for k, v in
                                              (choice.seconds if choice else {}).items()}})
        return out

    iso._lbfgs_stage = stage
    made = []
    generate = iso.generate_isotropic_packing

    def generated(*a, **k):
        made.append(generate(*a, **k))
        return made[-1]

    iso.generate_isotropic_packing = generated
    for seed in _seeds(args.seeds):
        made.clear()
        stages.clear()
        argv = ["packing", "--protocol", "isotropic", "--grains", str(args.grains),
                "--pressure", str(args.pressure), "--seed", str(seed), "--json"]
        buf = io.StringIO()
        t0, c0 = time.perf_counter(), _cpu()
        with contextlib.redirect_stdout(buf):
            rc = cli.main(argv)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        rec = json.loads(buf.getvalue())
        pk = made[-1]
        count = iso.count_isotropic_contacts(pk)
        forces, pint = iso.isotropic_forces(pk)
        fmax = float(np.hypot(*forces.T).max())
        print(json.dumps({
            "grains": args.grains, "seed": seed, "rc": rc, "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2), "load": os.getloadavg()[0],
            "force_evaluations": rec["force_evaluations"], "converged": rec["converged"],
            "phi": round(pk.packing_fraction, 7),
            "z": round(2.0 * count.contacts / (pk.n_grains - count.n_rattlers), 5),
            "energy_per_grain": (pk.enthalpy - pk.pressure * pk.area) / pk.n_grains,
            # the residuals afresh (isotropic_forces), in units of p d and relative
            "max_force_over_pd": fmax / pk.pressure, "pressure_residual": abs(pint / pk.pressure - 1),
            "stages": [{k: (round(v, 2) if isinstance(v, float) and k != "p" else v)
                        for k, v in st.items()} for st in stages]}), flush=True)


def per_eval(args) -> None:
    import numba

    n = args.grains
    path = os.path.join(args.cache, f"jammed-{n}-1e-3.npz")
    if not os.path.exists(path):
        os.makedirs(args.cache, exist_ok=True)
        pk = iso.generate_isotropic_packing(n, 1e-3, seed=1)
        np.savez(path, s=pk.positions / pk.box, box=pk.box, d=pk.diameters)
    f = np.load(path)
    s0, L0, diam = f["s"], float(f["box"]), f["d"]
    perm = iso._cell_order(s0)
    s0, radii = s0[perm], 0.5 * diam[perm]
    top = max(2, numba.config.NUMBA_NUM_THREADS)

    def run(kind, threads):
        z = np.empty(2 * n + 1)
        z[:2 * n] = (L0 * s0).ravel()
        z[2 * n] = 0.0
        rows = iso.LBFGS_MEMORY + 1
        S = np.zeros((rows, 2 * n + 1))
        Y = np.zeros_like(S)
        SY, YY = np.zeros((rows, rows)), np.zeros((rows, rows))
        av, bv = np.zeros(rows), np.zeros(rows)
        st = np.array([0.0, 0.0, 0.1])
        c1, c2 = iso.LBFGS_WOLFE
        numba.set_num_threads(min(threads, top))
        t0, c0 = time.perf_counter(), _cpu()
        if kind == "serial":
            out = _kern.lbfgs_compact_barostat(
                z, L0, radii, 1.0, 2.0, 1e-4, 1e-12, 1e-12, args.evaluations, iso.SKIN,
                iso.LBFGS_MAX_STEP, c1, c2, iso.LBFGS_MEMORY, S, Y, SY, YY, av, bv, st)
        else:
            g, hs, zr = np.zeros_like(z), np.zeros(5), np.zeros_like(z)
            pi = pj = np.zeros(1, dtype=np.int64)
            out = _thr.lbfgs_chunked_barostat(
                z, g, hs, zr, pi, pj, 0, L0, radii, 1.0, 2.0, 1e-4, 1e-12, 1e-12,
                args.evaluations, iso.SKIN, iso.LBFGS_MAX_STEP, c1, c2, iso.LBFGS_MEMORY,
                S, Y, SY, YY, av, bv, st)
        return time.perf_counter() - t0, _cpu() - c0, int(out[0])

    kinds = (("serial", 1), ("chunked", 1), ("chunked", 2))
    for kind, th in kinds:           # compile / warm
        run(kind, th)
    rows = {k: [] for k in kinds}
    for rep in range(args.repeats):
        for k in kinds:
            w, c, ev = run(*k)
            rows[k].append((1e9 * w / ev / n, 1e9 * c / ev / n))
            print(f"{k[0]:8s} {k[1]} thread(s): {rows[k][-1][0]:6.1f} ns wall, "
                  f"{rows[k][-1][1]:6.1f} ns CPU per grain and evaluation "
                  f"(load {os.getloadavg()[0]:.2f})", flush=True)
    med = {k: float(np.median([r[0] for r in v])) for k, v in rows.items()}
    print(json.dumps({"grains": n, "evaluations": args.evaluations, "repeats": args.repeats,
                      "median_wall_ns": {f"{k[0]}-{k[1]}": round(v, 1) for k, v in med.items()},
                      "two_over_one_chunked": round(med[("chunked", 2)] / med[("chunked", 1)], 3),
                      "two_chunked_over_serial": round(med[("chunked", 2)] / med[("serial", 1)], 3)}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commands", action="store_true")
    ap.add_argument("--per-eval", action="store_true")
    ap.add_argument("--grains", type=int, default=16384)
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--pressure", type=float, default=1e-5)
    ap.add_argument("--threads", type=int, default=0, help="0: the library's choice")
    ap.add_argument("--evaluations", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cache", default="/tmp/isostat-bench-threads")
    args = ap.parse_args()
    if args.per_eval:
        per_eval(args)
    if args.commands or not args.per_eval:
        commands(args)


if __name__ == "__main__":
    main()
