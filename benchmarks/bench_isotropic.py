"""Benchmark of isotropic packings (issues 18, 24): the command line's wall time at p = 1e-5 from a
random state, 50:50 bidisperse 1:1.4, harmonic contacts, default tolerances (max |F| <= 1e-6 p d,
|P - p| <= 1e-6 p), i.e. ``isostat packing --protocol isotropic --grains N --pressure 1e-5
--seed S --json``.

Prints, per N and seed, one row per final-stage minimiser (``--minimisers lbfgs,fire``: the
default compiled L-BFGS, and ``--minimiser fire``, the FIRE-only path before it, bit for bit,
in the same checkout): CLI wall time (median of ``--repeats`` whole processes, start-up,
rigidity and moduli included) and its CPU seconds (``getrusage``: on a shared machine the
figure the load touches least), the seconds the record itself reports, steps, force
evaluations, max|F|/(p d), |P - p|/p, φ, z (mean contacts per non-rattler grain), Δz and the
energy per grain E/N (from the packing written by ``--save``); the ratio of wall times and of
evaluations; and the totals over the seeds of each N.  With ``--baseline SRC`` the default
command on another checkout (``PYTHONPATH=SRC``) is added.  Targets (issue 24): N = 1000 <= 4
s, 4096 <= 20 s, 16384 <= 120 s.

Usage: python benchmarks/bench_isotropic.py [--sizes 1000,4096,16384] [--seeds 1] [--repeats 3]
       [--minimisers lbfgs,fire] [--baseline /path/to/old/src]

Peer side by side (issue 24, part 3): ``--peer-only`` (or after the above) the same protocol run
by isostat and by jax-md's FIRE on CPU, per (N, seed): see :func:`peer_comparison`.
    python benchmarks/bench_isotropic.py --peer-only --peer-sizes 256,1000 --peer-seeds 1,2,3 \
        --jaxmd-python /tmp/jaxmd-venv/bin/python
jax-md is a benchmark-only dependency in its own environment (``python3 -m venv /tmp/jaxmd-venv
&& /tmp/jaxmd-venv/bin/pip install jax jax-md``); without it the section says so and how to
install it.  isostat never imports jax.  jax-md's barostat FIRE relaxes in one stage from the
random state, so the peer comparison runs isostat's direct quench (``ladder=False``, and
``minimiser="fire"``: FIRE against FIRE), the same protocol; the headline CLI figures
above are isostat's default (the decompression ladder).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from isostat.packing import isotropic as _iso
from isostat.packing import read_packing
from isostat.packing._isotropic_kernels import box_forces, build_pairs_box
from isostat.packing.gravity import DT_MAX, DT_START, SKIN

TARGET_SECONDS = {1000: 4.0, 4096: 20.0, 16384: 120.0}


def isostat_cli(n: int, seed: int, pressure: float, src: str | None = None,
                repeats: int = 1, minimiser: str | None = None) -> dict:
    """One engine: ``isostat packing --protocol isotropic`` as a whole process (its record and
    the median wall time of ``repeats`` runs); ``src`` puts another checkout first on the path,
    ``minimiser`` adds ``--minimiser``.  The last run also writes the packing (``--save``), from
    which the energy per grain ``energy_per_grain`` and ``z`` are computed here."""
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src
    cmd = [sys.executable, "-m", "isostat.cli", "packing", "--protocol", "isotropic",
           "--grains", str(n), "--pressure", repr(pressure), "--seed", str(seed), "--json"]
    if minimiser:
        cmd += ["--minimiser", minimiser]
    walls, cpus, record = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        saved = os.path.join(tmp, "packing.npz")
        for k in range(repeats):
            extra = ["--save", saved] if k == repeats - 1 else []
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            out = subprocess.run(cmd + extra, env=env, capture_output=True, text=True,
                                 check=False)
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
            record = json.loads(out.stdout)
        record.update(_energy_and_z(saved))
    return {"wall": statistics.median(walls), "walls": walls, "cpu": statistics.median(cpus),
            **record}


def _energy_and_z(path) -> dict:
    """Energy per grain ``U / N`` (units of k d^2) and the mean contacts per non-rattler grain
    of the packing saved at ``path`` (this checkout's reader and contact count)."""
    pk = read_packing(path).packing
    s = np.ascontiguousarray(pk.positions / pk.box)
    radii = 0.5 * pk.diameters
    pairs = build_pairs_box(s, pk.box, radii, 0.0)
    energy = box_forces(s, pk.box, radii, 1.0, pk.alpha, *pairs, np.empty_like(s))[0]
    c = _iso.count_isotropic_contacts(pk)
    return {"energy_per_grain": float(energy) / pk.n_grains,
            "z": 2.0 * c.contacts / max(pk.n_grains - c.n_rattlers, 1)}


def _row(name: str, r: dict) -> str:
    return (f"  {name:8s} wall {r['wall']:8.2f} s (runs {', '.join(f'{w:.2f}' for w in r['walls'])})"
            f"  CPU {r['cpu']:8.2f} s  record {r['seconds']:7.2f} s  steps {r['steps']:8d}  "
            f"evaluations {r.get('force_evaluations', r['steps']):8d}  "
            f"max|F|/(p d) {r['max_force_residual'] / r['pressure']:.2g}  "
            f"|P-p|/p {r['pressure_residual']:.2g}  phi {r['packing_fraction']:.5f}  "
            f"z {r['z']:.4f}  dz {r['excess_coordination']:.4f}  "
            f"E/N {r['energy_per_grain']:.6e}  converged={r['converged']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,4096")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--pressure", type=float, default=1e-5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", default=None, help="src/ of another checkout (the old code)")
    ap.add_argument("--minimisers", default="lbfgs,fire",
                    help="final-stage minimisers to run side by side (--minimiser of the CLI)")
    _add_peer_arguments(ap)
    args = ap.parse_args()
    if args.peer_only:
        peer_comparison(args)
        return
    print(f"# {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} (timings scale with "
          f"load); python {sys.version.split()[0]}")
    minimisers = args.minimisers.split(",")
    for m in minimisers:
        isostat_cli(16, 0, 1e-2, minimiser=m)      # compile / load the numba cache
    if args.baseline:
        isostat_cli(16, 0, 1e-2, args.baseline)
    for n in [int(s) for s in args.sizes.split(",")]:
        totals = {}
        for seed in [int(s) for s in args.seeds.split(",")]:
            print(f"N = {n}  seed = {seed}  p = {args.pressure:g}  (load "
                  f"{os.getloadavg()[0]:.1f})", flush=True)
            rows = {}
            for m in minimisers:
                rows[m] = isostat_cli(n, seed, args.pressure, repeats=args.repeats, minimiser=m)
                print(_row(m, rows[m]), flush=True)
            if args.baseline:
                rows["baseline"] = isostat_cli(n, seed, args.pressure, args.baseline,
                                               repeats=args.repeats)
                print(_row("baseline", rows["baseline"]), flush=True)
            names = list(rows)
            new = rows[names[0]]
            for other in names[1:]:
                old = rows[other]
                ev_new = new.get("force_evaluations", new["steps"])
                ev_old = old.get("force_evaluations", old["steps"])
                print(f"  ratio {names[0]}/{other}: wall {new['wall'] / old['wall']:.3f}, CPU "
                      f"{new['cpu'] / old['cpu']:.3f}, evaluations {ev_new / ev_old:.3f}",
                      flush=True)
            for name, r in rows.items():
                tot = totals.setdefault(name, [0.0, 0, 0, 0, 0.0])
                tot[0] += r["wall"]
                tot[1] += r.get("force_evaluations", r["steps"])
                tot[2] += int(bool(r["converged"]))
                tot[3] += 1
                tot[4] += r["cpu"]
            target = TARGET_SECONDS.get(n)
            if target is not None:
                for name, r in rows.items():
                    verdict = "met" if r["wall"] <= target else "MISSED"
                    print(f"# target N = {n} <= {target:.0f} s CLI wall ({name}"
                          f"{', the default path' if name == 'lbfgs' else ''}): {verdict} "
                          f"({r['wall']:.1f} s)", flush=True)
        for name, (wall, evals, conv, count, cpu) in totals.items():
            print(f"  total N = {n} {name:8s}: wall {wall:9.2f} s, CPU {cpu:9.2f} s, "
                  f"evaluations {evals:10d}, converged {conv} of {count}", flush=True)

    if args.peer != "none":
        peer_comparison(args)


# ------------------------------------------------------------------ peer: jax-md (issue 24.3)

#: How to get the peer (a separate environment: jax is never a dependency of isostat).
JAXMD_INSTALL = ("python3 -m venv /tmp/jaxmd-venv && /tmp/jaxmd-venv/bin/pip install jax jax-md; "
                 "then pass --jaxmd-python /tmp/jaxmd-venv/bin/python (or set "
                 "ISOSTAT_JAXMD_PYTHON)")
_PEER_SCRIPT = Path(__file__).with_name("_jaxmd_peer.py")


def _add_peer_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--peer", choices=("jaxmd", "none"), default="jaxmd",
                    help="run the jax-md side by side after the isostat benchmark")
    ap.add_argument("--peer-only", action="store_true", help="only the side by side")
    ap.add_argument("--peer-sizes", default="256,1000")
    ap.add_argument("--peer-seeds", default="1,2,3")
    ap.add_argument("--peer-modes", default="pressure",
                    help="pressure: both barostat FIRE from the same random state; fixed: both "
                         "fixed-box FIRE at the box isostat ends at, same initial positions (the "
                         "two often end in different basins, jammed or not)")
    ap.add_argument("--peer-max-steps", type=int, default=3_000_000)
    ap.add_argument("--peer-profile", default="",
                    help="sizes at which to time one FIRE step of each code (isostat: 2000 steps "
                         "from the random state; jax-md: _jaxmd_peer.py --profile), e.g. 4096")
    ap.add_argument("--jaxmd-python", default=os.environ.get("ISOSTAT_JAXMD_PYTHON", ""),
                    help="Python of an environment with jax and jax-md (default "
                         "$ISOSTAT_JAXMD_PYTHON)")
    ap.add_argument("--jaxmd-fnorm-eps", type=float, default=-1.0,
                    help="experiment: replace the 1e-6 jax-md's FIRE adds to |F|^2 in its "
                         "mixing by this (< 0: jax-md as shipped)")
    ap.add_argument("--jaxmd-threads", type=int, default=1,
                    help="XLA CPU threads for the peer (1: single-threaded like isostat's "
                         "numba kernels; 0: XLA's default)")


def jaxmd_available(python: str) -> str:
    """"" when ``python`` imports jax_md, else why not."""
    if not python:
        return "no --jaxmd-python given"
    try:
        r = subprocess.run([python, "-c", "import jax, jax_md"], capture_output=True, text=True,
                           timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{python}: {exc}"
    return "" if r.returncode == 0 else f"{python}: {r.stderr.strip().splitlines()[-1:]}"


def initial_state(n: int, seed: int):
    """The random initial state of ``generate_isotropic_packing(n, pressure, seed=seed)``
    (default bidisperse mixture): reduced positions, box, diameters, masses, redrawn from the
    same generator in the same order as :mod:`isostat.packing.isotropic` does."""
    rng, _ = _iso._rng(seed)
    d = _iso._diameters(n, "bidisperse", 0.1, _iso.SIZE_RATIO, rng)
    masses = d**2 / np.mean(d**2)
    box = math.sqrt(np.sum(np.pi * d**2) / 4.0 / _iso.INITIAL_PACKING_FRACTION)
    return rng.random((n, 2)), box, d, masses


def fire_time_steps(masses) -> tuple[float, float]:
    """isostat's FIRE ``dt_start`` and ``dt_max`` for harmonic contacts (``k = 1``)."""
    root = math.sqrt(float(np.min(masses)))
    return DT_START * root, DT_MAX * root


def run_jaxmd(python: str, mode: str, s0, box0: float, diameters, masses, pressure: float,
              force_tol: float, pressure_tol: float, max_steps: int, threads: int = 1,
              chunk: int = 20_000, fnorm_eps: float = -1.0) -> dict:
    """Run :mod:`_jaxmd_peer` in a subprocess (``python``) and return its record plus
    ``wall_s`` (the whole subprocess, interpreter start and jax import included) and
    ``cpu_s`` (its user + system time).  Tolerances as isostat's (units of ``p d``, relative)."""
    dt_start, dt_max = fire_time_steps(masses)
    env = dict(os.environ)
    env["JAX_PLATFORMS"] = "cpu"
    if threads > 0:
        env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false "
                            f"intra_op_parallelism_threads={threads}").strip()
    with tempfile.TemporaryDirectory(prefix="isostat-jaxmd-") as tmp:
        fin, fout = os.path.join(tmp, "in.npz"), os.path.join(tmp, "out.npz")
        np.savez(fin, mode=mode, s0=np.asarray(s0, dtype=np.float64), box0=float(box0),
                 diameters=np.asarray(diameters), masses=np.asarray(masses),
                 pressure=float(pressure), force_tol_abs=force_tol * pressure,
                 pressure_tol_abs=pressure_tol * pressure, max_steps=int(max_steps),
                 chunk=int(chunk), skin=float(SKIN), dt_start=dt_start, dt_max=dt_max,
                 fnorm_eps=float(fnorm_eps))
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run([python, str(_PEER_SCRIPT), fin, fout], env=env, capture_output=True,
                           text=True)
        wall = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError(f"jax-md peer failed ({r.returncode}):\n{r.stderr[-3000:]}")
        with np.load(fout) as f:
            out = {k: f[k][()] if f[k].ndim == 0 else np.array(f[k]) for k in f.files}
    out["wall_s"] = wall
    out["cpu_s"] = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    return out


def packing_summary(template, positions, box: float) -> dict:
    """φ, z, Δz, energy per grain, max|F|/(p d) and |P/p - 1| of a state, by isostat's own
    functions: the one definition applied to both codes' results (``template``: an isostat
    packing of the same grains, whose positions and box are replaced)."""
    L = float(box)
    pos = np.asarray(positions, dtype=np.float64) % L
    pos.setflags(write=False)
    pk = dataclasses.replace(template, positions=pos, box=L)
    c = _iso.find_isotropic_contacts(pk)
    cc = _iso.count_isotropic_contacts(pk, c)
    forces, pint = _iso.isotropic_forces(pk)
    n_nr = pk.n_grains - cc.n_rattlers
    # harmonic: U = Σ δ^2 / 2 (k = 1); Hertz: Σ δ^{5/2} / (5/2)
    u = float(np.sum(c.overlap ** pk.alpha) / pk.alpha)
    return dict(phi=pk.packing_fraction, z=2.0 * cc.contacts / n_nr if n_nr else float("nan"),
                dz=cc.excess_coordination, rattlers=cc.n_rattlers, energy_per_grain=u / pk.n_grains,
                fmax_pd=float(np.max(np.hypot(*forces.T))) / pk.pressure,
                dp=abs(pint - pk.pressure) / pk.pressure)


def _fmt_row(name, wall, cpu, steps, summ, conv, extra=""):
    return (f"  {name:<14s} {wall:8.2f} {cpu:8.2f} {steps:9d} {1e6 * wall / max(steps, 1):8.1f}  "
            f"{summ['phi']:.6f} {summ['z']:7.4f} {summ['dz']:7.4f} {summ['rattlers']:4d} "
            f"{summ['energy_per_grain']:11.5e} {summ['fmax_pd']:8.2g} {summ['dp']:8.2g} "
            f"{'yes' if conv else 'NO':>4s}{extra}")


def profile_step(args, n: int, steps: int = 2000) -> None:
    """Time per FIRE step of both codes at ``N = n`` without relaxing to the end: isostat's
    barostat FIRE for ``steps`` steps from the random state (seed 1), and the pieces of a jax-md
    step (:func:`_jaxmd_peer.profile`)."""
    c0, t0 = time.process_time(), time.perf_counter()
    pk = _iso.generate_isotropic_packing(n, args.pressure, seed=1, max_steps=steps,
                                         ladder=False, minimiser="fire")
    print(f"isostat N = {n}: {pk.steps} barostat FIRE steps from the random state: "
          f"{1e6 * (time.perf_counter() - t0) / pk.steps:.1f} us/step wall, "
          f"{1e6 * (time.process_time() - c0) / pk.steps:.1f} us/step cpu "
          f"(load {os.getloadavg()[0]:.2f})")
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    if args.jaxmd_threads > 0:
        env["XLA_FLAGS"] = ("--xla_cpu_multi_thread_eigen=false "
                            f"intra_op_parallelism_threads={args.jaxmd_threads}")
    r = subprocess.run([args.jaxmd_python, str(_PEER_SCRIPT), "--profile", str(n)], env=env,
                       capture_output=True, text=True)
    print(r.stdout.rstrip() if r.returncode == 0 else f"jax-md profile failed: {r.stderr[-2000:]}")


def peer_comparison(args) -> None:
    """isostat and jax-md side by side on the same protocol, per (N, seed) and mode.

    * ``pressure``: isostat's :func:`generate_isotropic_packing` (FIRE on the enthalpy, box
      dof) against jax-md's ``fire_descent_box(scalar_pressure=p, hydrostatic_strain=True)``,
      from the same random initial state (same diameters, reduced positions, box at
      φ = 0.86, masses, dt_start, dt_max), to the same tolerances
      ``max|F| <= force_tol p d`` and ``|P - p| <= pressure_tol p``.
    * ``fixed``: both codes' fixed-box FIRE (isostat's kernel with ``fixed_box=True``, jax-md's
      ``fire_descent``) at the box isostat's pressure run ends at, from the same initial
      reduced positions, to ``max|F| <= force_tol p d``: the minimisers alone, no barostat.

    φ, z (contacts per non-rattler grain), Δz, E/N, max|F|/(p d) and |P/p - 1| are computed by
    :func:`packing_summary` for both results.  Times: isostat in this process (numba kernels
    loaded from the cache by a warm-up); jax-md ``total`` = the whole subprocess (interpreter,
    jax import, tracing, XLA compilation, run), ``run`` = the compiled FIRE loop only.
    """
    p = args.pressure
    ft, pt = _iso.DEFAULT_FORCE_TOL, _iso.DEFAULT_PRESSURE_TOL
    sizes = [int(s) for s in args.peer_sizes.split(",") if s]
    seeds = [int(s) for s in args.peer_seeds.split(",") if s]
    modes = [m for m in args.peer_modes.split(",") if m]
    print(f"\n== peer side by side: isostat vs jax-md FIRE (CPU), p = {p:g}, bidisperse 1:1.4, "
          f"harmonic k = 1, max|F| <= {ft:g} p d, |P/p - 1| <= {pt:g}")
    why = jaxmd_available(args.jaxmd_python) if args.peer == "jaxmd" or args.peer_only else "off"
    if why:
        print(f"jax-md peer absent ({why}).  To run it: {JAXMD_INSTALL}")
        return
    print(f"load average {os.getloadavg()[0]:.2f} at start; jax-md XLA threads: "
          f"{args.jaxmd_threads or 'default'}; python {sys.version.split()[0]}"
          + (f"; EXPERIMENT: jax-md FIRE |F|^2 epsilon {args.jaxmd_fnorm_eps:g} (shipped: 1e-6)"
             if args.jaxmd_fnorm_eps >= 0 else ""))
    _iso.generate_isotropic_packing(16, 1e-2, seed=0)  # numba kernels from the cache
    head = (f"  {'':<14s} {'wall_s':>8s} {'cpu_s':>8s} {'steps':>9s} {'us/step':>8s}  "
            f"{'phi':>8s} {'z':>7s} {'dz':>7s} {'ratt':>4s} {'E/N':>11s} {'|F|/pd':>8s} "
            f"{'|P/p-1|':>8s} {'conv':>4s}")
    ratios = {m: [] for m in modes}
    for n in sizes:
        for seed in seeds:
            s0, box0, d, masses = initial_state(n, seed)
            c0 = time.process_time()
            t0 = time.perf_counter()
            pk = _iso.generate_isotropic_packing(n, p, seed=seed, ladder=False,
                                                 minimiser="fire")
            iso_wall, iso_cpu = time.perf_counter() - t0, time.process_time() - c0
            if not np.array_equal(pk.diameters, d):
                raise RuntimeError("initial_state no longer reproduces isostat's diameters")
            for mode in modes:
                print(f"N = {n}  seed = {seed}  mode = {mode}   (load {os.getloadavg()[0]:.2f})")
                print(head)
                if mode == "pressure":
                    iso = dict(wall=iso_wall, cpu=iso_cpu, steps=pk.steps, conv=pk.converged,
                               summ=packing_summary(pk, pk.positions, pk.box))
                    jx = run_jaxmd(args.jaxmd_python, "pressure", s0, box0, d, masses, p, ft,
                                   pt, args.peer_max_steps, args.jaxmd_threads,
                                   fnorm_eps=args.jaxmd_fnorm_eps)
                else:
                    # the FIRE 2.0 kernel (resumable, chunked) has no one-call fixed-box entry
                    # point any more: the fixed-box comparison is not available
                    raise SystemExit("--peer-modes fixed: not available since the FIRE 2.0 "
                                     "barostat kernel (issue 24.2); use --peer-modes pressure")
                js = packing_summary(pk, np.asarray(jx["s"]) * float(jx["box"]), jx["box"])
                jconv = bool(js["fmax_pd"] <= ft and (mode == "fixed" or js["dp"] <= pt))
                print(_fmt_row("isostat", iso["wall"], iso["cpu"], iso["steps"], iso["summ"],
                               iso["conv"]))
                print(_fmt_row("jax-md total", jx["wall_s"], jx["cpu_s"], int(jx["steps"]), js,
                               jconv))
                print(f"  {'jax-md run':<14s} {jx['run_s']:8.2f} {jx['run_cpu_s']:8.2f} "
                      f"{int(jx['steps']):9d} "
                      f"{1e6 * jx['run_s'] / max(int(jx['steps']), 1):8.1f}  (compiled FIRE loop "
                      f"only; import {jx['import_s']:.1f} s, setup {jx['setup_s']:.1f} s, "
                      f"compile {jx['compile_s']:.1f} s, {int(jx['reallocations'])} list "
                      f"reallocations; jax-md's own max|F|/pd {jx['max_force'] / p:.2g}, "
                      f"E/N {jx['energy'] / n:.5e})")
                r_run = jx["run_s"] / iso["wall"]
                r_tot = jx["wall_s"] / iso["wall"]
                r_step = (jx["run_s"] / max(int(jx["steps"]), 1)) / (iso["wall"] / iso["steps"])
                r_cpu = jx["run_cpu_s"] / iso["cpu"]
                r_cstep = r_cpu * iso["steps"] / max(int(jx["steps"]), 1)
                if not (iso["conv"] and jconv):
                    print(f"  no ratio: not converged ({'isostat' if not iso['conv'] else ''}"
                          f"{' ' if not (iso['conv'] or jconv) else ''}"
                          f"{'jax-md' if not jconv else ''})")
                    continue
                ratios[mode].append((n, seed, r_run, r_tot, r_step, r_cpu, r_cstep))
                print(f"  ratio jax-md / isostat: wall: run {r_run:.2f}x, total {r_tot:.2f}x, "
                      f"per step {r_step:.2f}x; cpu: run {r_cpu:.2f}x, per step {r_cstep:.2f}x; "
                      f"steps {int(jx['steps']) / iso['steps']:.2f}x")
    for n in [int(x) for x in args.peer_profile.split(",") if x]:
        profile_step(args, n)
    print("\nsummary (jax-md time / isostat time; > 1: isostat faster)")
    for mode in modes:
        for n in sizes:
            rs = [r for r in ratios[mode] if r[0] == n]
            if rs:
                med = np.median(np.array([r[2:] for r in rs]), axis=0)
                print(f"  {mode:<8s} N = {n:5d}: wall: run {med[0]:.2f}x  total {med[1]:.2f}x  "
                      f"per step {med[2]:.2f}x;  cpu: run {med[3]:.2f}x  per step {med[4]:.2f}x  "
                      f"(median of {len(rs)} seeds)")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
