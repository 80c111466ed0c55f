"""Disk packings made by LAMMPS, the discrete-element engine granular physicists use.

:func:`generate_packing_lammps` runs the physical set-up of
:func:`isostat.packing.gravity.generate_packing` through the LAMMPS Python module
(GRANULAR package) and returns the same :class:`isostat.packing.gravity.Packing`
record, so :func:`isostat.packing.analysis.analyze_packing` and everything in
:mod:`isostat.packing` apply unchanged.

Set-up (the same physics, a different relaxation)
-------------------------------------------------
====================  =============================================================
grains                2D frictionless polydisperse disks, the diameters and the
                      initial jittered grid of ``generate_packing`` for the same
                      seed (same random stream), masses = weights ``∝ d^2``, mean 1
box                   ``boundary p fm p``: periodic in ``x`` (``width``), floor at
                      ``y = 0``
contacts              ``pair_style gran/hooke k 0 γ_n 0 0 0`` (normal Hookean
                      ``k δ`` only: no tangential spring, no friction)
floor                 ``fix wall/gran hooke k 0 γ_n 0 0 0 yplane 0 NULL``
gravity               ``fix gravity 1 vector 0 -1 0`` (``g = 1``, weight = mass)
relaxation            damped dynamics (``nve/sphere`` + ``viscous``), not FIRE +
                      Newton: a soft start at ``k0 = 50 × layers`` and stiffness
                      steps of 10 as in ``generate_packing``, each stage run until
                      ``max |F| < tol`` (``fix halt``); at the end velocities are
                      zeroed, damping removed, and the conservative residual
                      measured (``run 0``)
====================  =============================================================

Units are isostat's: mean diameter 1, mean weight 1, ``k`` in ``w / d``,
LAMMPS ``units lj``.  Time step ``DT_FACTOR × sqrt(m_min / k)``; viscous
damping ``γ = DAMPING_FACTOR × sqrt(k m̄) / layers``.  The column-like mode of a
pile of that many layers would be critically damped near 2; the soft modes of a
nearly isostatic pile are far slower, and an overdamped soft mode relaxes in a
time ``∝ γ``, so the lighter default (0.2) relaxes 5–10× faster.  The damping
is part of the protocol: it changes which local minimum the pile ends in (see
``damping`` of :func:`generate_packing_lammps` for the measured effect on the
excess contacts).

Loading LAMMPS
--------------
The PyPI wheel (``pip install "isostat[dem]"``, i.e. ``lammps[mpi]``) links
``libmpi.so.12`` from the MPICH wheel, which lives in the environment's
``lib/`` — not on the loader path.  :func:`load_lammps` preloads it with
``ctypes`` (``RTLD_GLOBAL``) before importing :mod:`lammps`, so nothing needs
to be set by hand.

MPI
---
For large piles run the whole command under MPI, e.g.
``mpirun -np 4 isostat packing --engine lammps --grains 100000 --json``:
every rank runs the same Python script, LAMMPS decomposes the box over the
ranks (``MPI_COMM_WORLD``), the packing is gathered on every rank and only
rank 0 prints.  Use the ``mpirun`` of the environment (the MPICH wheel's).

References
----------
A. P. Thompson et al., Comput. Phys. Commun. 271, 108171 (2022) (LAMMPS).
L. E. Silbert et al., Phys. Rev. E 64, 051302 (2001) (``gran/hooke``).
"""

from __future__ import annotations

import ctypes
import math
import os
import sys
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from isostat._validate import check_int, check_real
from isostat.packing import gravity as relax
from isostat.packing.gravity import (DEFAULT_FORCE_TOL, DEFAULT_MAX_STEPS, MAX_OVERLAP_FRACTION,
                                     MAX_POLYDISPERSITY, SKIN, Packing, packing_forces)

__all__ = ["load_lammps", "lammps_available", "LammpsRun", "generate_packing_lammps",
           "DT_FACTOR", "DAMPING_FACTOR", "CONTACT_DAMPING",
           "HALT_EVERY"]

#: Time step in units of ``sqrt(m_min / k)`` (velocity Verlet is stable below ~0.5).
DT_FACTOR = 0.2
#: Viscous damping ``γ = DAMPING_FACTOR × sqrt(k m̄) / layers`` (mass / time).
DAMPING_FACTOR = 0.2
#: Normal contact damping ``γ_n`` in units of ``sqrt(k / m̄)`` (collisions while falling).
CONTACT_DAMPING = 0.5
#: ``fix halt`` checks the force every this many steps.
HALT_EVERY = 50
#: Soft start and stage factor, as in :func:`isostat.packing.gravity.generate_packing`.
K_START_PER_LAYER = 50.0
K_STAGE_FACTOR = 10.0
STAGE_FORCE_TOL = 1e-2

_MPI_LIBS = ("libmpi.so.12", "libmpi.so")


def _preload_mpi() -> str | None:
    """Load the MPICH wheel's libmpi globally so liblammps.so can resolve it."""
    dirs = [Path(sys.prefix) / "lib", Path(sys.exec_prefix) / "lib",
            Path(sys.base_prefix) / "lib"]
    dirs += [Path(d) for d in os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if d]
    for d in dirs:
        for name in _MPI_LIBS:
            lib = d / name
            if lib.is_file():
                ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
                return str(lib)
    return None


def load_lammps():
    """Import and return the :mod:`lammps` Python module (preloading its MPI library).

    Loads the MPI runtime globally (``ctypes``, ``RTLD_GLOBAL``) and checks
    that ``liblammps.so`` loads (locally), but creates no LAMMPS instance: MPI
    is not initialised until a packing is generated.  ``liblammps.so`` itself
    is not made global here because it carries its own OpenMP runtime, whose
    symbols would then capture numba's OpenMP threading layer loaded later
    (measured: 10× slower LAMMPS runs after a numba parallel kernel).

    Raises
    ------
    ImportError
        LAMMPS is not installed (``pip install "isostat[dem]"``), or its shared
        library cannot be loaded (the message says why).
    """
    try:
        import lammps
    except ImportError:
        raise ImportError("the LAMMPS engine needs the lammps Python module: "
                          'pip install "isostat[dem]"') from None
    _preload_mpi()
    here = Path(lammps.__file__).resolve().parent
    libs = sorted(here.glob("liblammps*.so*"))
    try:
        if libs:
            ctypes.CDLL(str(libs[0]), mode=ctypes.RTLD_LOCAL)
    except OSError as exc:
        raise ImportError(f"the LAMMPS shared library could not be loaded ({exc}); "
                          "reinstall with pip install 'isostat[dem]'") from None
    return lammps


def lammps_available() -> bool:
    """Whether :func:`load_lammps` succeeds here (cheap: no LAMMPS instance, no MPI start)."""
    try:
        load_lammps()
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class LammpsRun:
    """A packing made by LAMMPS and what the run did.

    Attributes
    ----------
    packing : isostat.packing.gravity.Packing
        ``max_force_residual`` is the conservative residual of the final state
        as isostat's kernel computes it from the gathered positions;
        ``steps`` the LAMMPS time steps of all stages.
    lammps_residual : float
        The same residual as LAMMPS computes it (``run 0``, damping off,
        velocities zero): equal to ``packing.max_force_residual`` up to
        rounding, a check that the two contact models are the same.
    version : int
        LAMMPS version (``YYYYMMDD``).
    ranks : int
        MPI ranks LAMMPS ran on.
    rank : int
        This process's rank (only rank 0 should print).
    seconds : float
        Wall time of the LAMMPS part.
    """

    packing: Packing
    lammps_residual: float
    version: int
    ranks: int
    rank: int
    seconds: float


def _draw(n, polydispersity, width, rng):
    """Diameters, box width and the initial grid: the random stream of
    :func:`isostat.packing.gravity.generate_packing`, from the same helpers."""
    d = relax._draw_diameters(n, polydispersity, rng)
    if width is None:
        width = relax._default_width(n)
    return d, float(width), relax._initial_positions(d, width, rng)


def generate_packing_lammps(n_grains: int, *, stiffness: float = 1e6,
                            polydispersity: float = 0.1, width: float | None = None,
                            seed: int = 0, force_tol: float = DEFAULT_FORCE_TOL,
                            max_steps: int = DEFAULT_MAX_STEPS, threads: int = 1,
                            log: str | None = None, dump: str | None = None,
                            digits: int = 17, damping: float = DAMPING_FACTOR) -> LammpsRun:
    """Deposit ``n_grains`` disks under gravity with LAMMPS and damp them to rest.

    Parameters
    ----------
    n_grains, stiffness, polydispersity, width, seed, force_tol
        As :func:`isostat.packing.gravity.generate_packing` (same units, same ranges,
        same initial state for the same seed).
    max_steps : int
        Cap on LAMMPS time steps per stiffness stage.
    threads : int
        OpenMP threads per rank (``-sf omp``) when > 1.
    log : str, optional
        A LAMMPS log file (default: none).
    dump : str, optional
        Write the final state with LAMMPS itself: ``{dump}.dump`` (``write_dump
        custom``: ``id type x y radius mass fx fy``, forces conservative),
        ``{dump}.pairs`` (``compute pair/local force`` with ``property/local
        patom1 patom2``: columns ``id1 id2 force``) and ``{dump}.data``
        (``write_data``) — the files :mod:`isostat.packing.files` reads.
    digits : int
        Significant digits of the dumped floats (``%.{digits}g``; LAMMPS'
        own default is 6).
    damping : float
        Viscous damping ``γ`` in units of ``sqrt(k m̄) / layers`` (> 0).  It
        sets how inertial the deposition is, and so which minimum the pile
        ends in: at ``N = 100``, ``k = 1e4`` the mean excess contact number
        is 4.1 ± 0.4 at 0.2 (the default, fast) and 3.5 ± 0.3 at 2.0 (5×
        slower), against 3.25 ± 0.2 for isostat's FIRE + Newton (16 seeds).

    Returns
    -------
    LammpsRun
        ``run.packing.converged`` tells whether ``force_tol`` was reached.

    Raises
    ------
    ImportError
        LAMMPS is not installed.
    ValueError
        Parameters out of range (before LAMMPS starts).
    RuntimeError
        LAMMPS stopped with an error (its message is included).
    """
    n = check_int("n_grains", n_grains, minimum=2)
    k = check_real("stiffness", stiffness, 0.0, 1e10, strict_minimum=True)
    p = check_real("polydispersity", polydispersity, 0.0, MAX_POLYDISPERSITY)
    tol = check_real("force_tol", force_tol, 0.0, 1.0, strict_minimum=True)
    seed = check_int("seed", seed, minimum=0)
    max_steps = check_int("max_steps", max_steps, minimum=1)
    threads = check_int("threads", threads, minimum=1)
    damping = check_real("damping", damping, 0.0, 1e3, strict_minimum=True)
    rng = np.random.default_rng(seed)
    d, width, pos = _draw(n, p, width, rng)
    width = check_real("width", width, 2.0 * (d.max() + SKIN), 1e6)
    weights = d**2 / np.mean(d**2)
    layers = max(1.0, float(np.sum(d**2)) * math.pi / 4 / (0.82 * width))
    # the same refusal as generate_packing: grains would sink through the floor
    max_overlap = MAX_OVERLAP_FRACTION
    load = layers * float(weights.max())
    if load / k > max_overlap:
        raise ValueError(f"stiffness {k:g} w/d is too soft for the load: the bottom grains carry "
                         f"~{load:.3g} w, an overlap of ~{load / k:.3g} diameters (more than "
                         f"{max_overlap} allowed); use stiffness >= {load / max_overlap:.3g}")
    k0 = min(k, K_START_PER_LAYER * layers)
    stages = [k0]
    while stages[-1] < k:
        stages.append(min(k, stages[-1] * K_STAGE_FACTOR))

    lammps = load_lammps()
    t0 = time.perf_counter()
    args = ["-log", log or "none", "-screen", "none", "-nocite"]
    # the OpenMP thread count explicit (1 unless asked): never inherited from the process
    args += ["-pk", "omp", str(threads)]
    if threads > 1:
        args += ["-sf", "omp"]
    lmp = lammps.lammps(cmdargs=args)
    try:
        rank = int(lmp.extract_setting("world_rank"))
        ranks = int(lmp.extract_setting("world_size"))
        height = float(pos[:, 1].max() + 2.0)
        lmp.commands_list([
            "units lj", "dimension 2", "atom_style sphere", "atom_modify map array",
            "boundary p fm p", "comm_modify vel yes", "newton off",
            f"region box block 0 {width!r} 0 {height!r} -0.5 0.5",
            "create_box 1 box",
        ])
        xyz = np.zeros((n, 3))
        xyz[:, :2] = pos
        lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, xyz.ravel().tolist())
        tag = lmp.numpy.extract_atom("id")
        nlocal = int(lmp.extract_global("nlocal"))
        g = np.asarray(tag[:nlocal], dtype=np.int64) - 1
        lmp.numpy.extract_atom("radius")[:nlocal] = 0.5 * d[g]
        lmp.numpy.extract_atom("rmass")[:nlocal] = weights[g]
        m_min, m_mean = float(weights.min()), float(weights.mean())
        lmp.commands_list([
            "neighbor 0.2 bin", "neigh_modify delay 0 every 1 check yes",
            "fix grav all gravity 1.0 vector 0 -1 0",
            "fix integ all nve/sphere", "fix e2d all enforce2d",
            "variable fm atom sqrt(fx*fx+fy*fy)",
            "compute fmax all reduce max v_fm",
            "variable fmax equal c_fmax",
            "thermo 0",
        ])
        steps, stage_steps = 0, []
        for s, ks in enumerate(stages):
            final = s == len(stages) - 1
            stage_tol = tol if final else max(tol, STAGE_FORCE_TOL)
            gn = CONTACT_DAMPING * math.sqrt(ks / m_mean)
            gamma = damping * math.sqrt(ks * m_mean) / layers
            dt = DT_FACTOR * math.sqrt(m_min / ks)
            lmp.commands_list([
                f"pair_style gran/hooke {ks!r} 0.0 {gn!r} 0.0 0.0 0",
                "pair_coeff * *",
                f"fix floor all wall/gran hooke {ks!r} 0.0 {gn!r} 0.0 0.0 0 yplane 0.0 NULL",
                f"timestep {dt!r}",
            ])
            done = 0
            while True:
                lmp.commands_list([
                    f"fix damp all viscous {gamma!r}",
                    f"fix halt all halt {HALT_EVERY} v_fmax < {stage_tol!r} error continue",
                    f"run {max_steps - done} pre yes post no",
                    "unfix halt",
                ])
                ran = int(lmp.get_thermo("step")) - steps - done
                done += ran
                # the conservative residual: damping off, at rest
                lmp.commands_list(["unfix damp", "velocity all set 0.0 0.0 0.0",
                                   "run 0 post no"])
                residual = float(lmp.extract_variable("fmax"))
                if residual <= stage_tol or done >= max_steps:
                    break
            steps += done
            stage_steps.append(done)
        if dump is not None:
            fmt = f"%.{int(digits)}g"
            lmp.commands_list([
                "compute pl all pair/local force",
                "compute pa all property/local patom1 patom2",
                f"dump pd all local 1 {dump}.pairs c_pa[1] c_pa[2] c_pl",
                f'dump_modify pd colname 1 id1 colname 2 id2 colname 3 force format float {fmt}',
                f"dump ad all custom 1 {dump}.dump id type x y radius mass fx fy",
                f"dump_modify ad format float {fmt} sort id",
                "run 0 post no",
                "undump pd", "undump ad",
                f"write_data {dump}.data nocoeff",
            ])
        x = lmp.numpy.gather_atoms("x", 1, 3) if hasattr(lmp.numpy, "gather_atoms") else None
        if x is None:
            x = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3))
        x = np.asarray(x, dtype=float).reshape(n, 3)[:, :2].copy()
        version = int(lmp.version())
    except Exception as exc:  # LAMMPS raises a bare Exception carrying its error message
        if isinstance(exc, (ValueError, ImportError)):
            raise
        raise RuntimeError(f"LAMMPS stopped: {exc}") from exc
    finally:
        lmp.close()
    seconds = time.perf_counter() - t0
    x[:, 0] = np.mod(x[:, 0], width)
    x[x[:, 0] >= width, 0] = 0.0
    base = Packing(positions=x, diameters=d, weights=weights, width=width, stiffness=k,
                      polydispersity=p, seed=seed, force_tol=tol,
                      max_force_residual=float("nan"), converged=False, steps=steps,
                      energy=float("nan"), uphill_rejections=0, stages=tuple(stages),
                      stage_steps=tuple(stage_steps))
    mine = float(np.max(np.hypot(*packing_forces(base).T)))
    packing = replace(base, max_force_residual=mine, converged=bool(mine <= tol))
    if not packing.converged and "reason" in {f.name for f in fields(packing)}:
        packing = replace(packing, reason=f"force residual {mine:.3g} w above the tolerance "
                          f"{tol:.3g} w after {max_steps} LAMMPS steps in the last stage")
    return LammpsRun(packing=packing, lammps_residual=residual, version=version, ranks=ranks,
                     rank=rank, seconds=seconds)
