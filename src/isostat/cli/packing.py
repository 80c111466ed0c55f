"""``isostat packing``: one disk packing (under gravity, or isotropic at a target pressure) and
its isostaticity count."""

from __future__ import annotations

import argparse

from isostat import packing, plot
from isostat._validate import check_real
from isostat.cli._common import (add_plot_argument, check_outputs, emit_json, int_at_least,
                                 nonnegative_int, null_reason, positive_real, progress_wanted,
                                 sweep_of, warn)


#: Kept in step with isostat.packing.formats.SAVE_FORMATS (not imported: --help stays light).
_SAVE_FORMATS = ("auto", "csv", "npz", "lammps-data", "xyz", "gsd")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "packing",
        help="relax a polydisperse disk packing under gravity and count its contacts",
        description="Deposit N frictionless polydisperse disks on a rigid floor (periodic in x), "
                    "relax to static equilibrium with one-sided harmonic contacts of stiffness K "
                    "(units: weight / diameter), and compare the force-bearing contacts with the "
                    "Maxwell count 2 n - 1 of the non-rattler grains (paper §2.1).  With "
                    "--protocol isotropic: N frictionless disks (50:50 bidisperse 1:1.4) in a "
                    "periodic box without gravity, compressed to the target --pressure (units of "
                    "the contact stiffness) with the box size free; Maxwell count 2 n - 2 + 1.")
    p.add_argument("--protocol", choices=("gravity", "isotropic"), default="gravity",
                   help="gravity: a pile on a floor (default); isotropic: a periodic box at a "
                        "target pressure (O'Hern et al. 2003)")
    p.add_argument("--pressure", type=sweep_of(positive_real), default=1e-4,
                   help="isotropic: target pressure in units of the contact stiffness, in "
                        "[1e-8, 0.1] (default 1e-4; comma list: sweep)")
    p.add_argument("--contact", choices=("harmonic", "hertz"), default="harmonic",
                   help="isotropic: one-sided harmonic (default) or Hertzian contacts")
    p.add_argument("--mixture", choices=("bidisperse", "polydisperse"), default="bidisperse",
                   help="isotropic: 50:50 bidisperse 1:1.4 (default) or uniform diameters of "
                        "relative std --polydispersity")
    p.add_argument("--pressure-tol", type=positive_real, default=None,
                   help="isotropic: relative pressure tolerance |P - p| / p (default 1e-6)")
    p.add_argument("--minimiser", choices=("lbfgs", "fire"), default=None,
                   help="isotropic: minimiser of the final relaxation at --pressure (the "
                        "decompression ladder's decades are FIRE either way): lbfgs (default), "
                        "compiled L-BFGS on the enthalpy, the last decade in three steps (FIRE "
                        "takes over only if it stops short), or fire, FIRE alone (the default "
                        "before 0.2.0)")
    p.add_argument("--grains", type=sweep_of(int_at_least(2)), default=200,
                   help="number of disks N (>= 2; comma list: sweep)")
    p.add_argument("--stiffness", type=sweep_of(positive_real), default=1e6,
                   help="contact stiffness k in units of w/d, grain weight per mean diameter "
                        "(default 1e6; comma list: sweep)")
    p.add_argument("--polydispersity", type=sweep_of(float), default=0.1,
                   help="relative std of the diameters, in [0, 0.3] (dimensionless; default "
                        "0.1; comma list: sweep)")
    p.add_argument("--width", type=positive_real, default=None,
                   help="lateral period in diameters (default max(4, round(sqrt(N))))")
    p.add_argument("--seed", type=sweep_of(nonnegative_int), default=0,
                   help="realisation seed (comma list: one packing per seed)")
    p.add_argument("--tol", type=positive_real, default=None,
                   help="force-balance tolerance in units of the mean weight (default 1e-6; "
                        "isotropic: in units of p d, default 1e-6)")
    p.add_argument("--engine", choices=("isostat", "lammps"), default="isostat",
                   help="who relaxes the packing: isostat's FIRE + Newton (default) or LAMMPS "
                        "(damped granular dynamics; needs the dem extra; runs under mpirun -np N)")
    p.add_argument("--save", metavar="FILE", default=None,
                   help="write the packing to FILE, both protocols, in the format its suffix "
                        "(or --format) names: .data/.lmp LAMMPS data (atom_style sphere), "
                        ".xyz/.extxyz extended XYZ (ASE, OVITO), .gsd HOOMD-blue GSD (needs "
                        "the gsd extra), .npz or .csv (isostat's plain format); every one "
                        "carries the metadata isostat analyze needs to read it back alone")
    p.add_argument("--format", choices=_SAVE_FORMATS, default="auto",
                   help="format of --save FILE (default auto: from its suffix)")
    p.add_argument("--rigidity", action="store_true",
                   help="also give the rigidity verdict of the contact network (exact rank, the "
                        "floor's sideways translation a declared zero mode)")
    p.add_argument("--perturb-weight", type=float, default=None, metavar="DW",
                   help="then add DW (units of the mean weight) to the top grain, re-relax and "
                        "report the contacts opened and formed (isostat.packing.instability)")
    p.add_argument("--perturb-radius", type=float, default=None, metavar="REL",
                   help="instead change the top grain's diameter by the factor 1 + REL")
    add_plot_argument(p, "the packing, contact forces as line widths (gravity: grains coloured "
                         "by rigid cluster, force chains red; one packing, not a sweep)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run, check=check, estimate=estimate)


def run(args) -> int:
    import time

    if getattr(args, "protocol", "gravity") == "isotropic":
        return run_isotropic(args)

    check(args)
    if args.grains < 2:
        raise ValueError(f"--grains must be an integer >= 2, got {args.grains}")
    if args.perturb_weight is not None and args.perturb_radius is not None:
        raise ValueError("give --perturb-weight or --perturb-radius, not both")
    for name in ("perturb_weight", "perturb_radius"):
        v = getattr(args, name)
        if v is not None and (v != v or v == 0 or abs(v) == float("inf")):
            raise ValueError(f"--{name.replace('_', '-')} must be a finite non-zero number, "
                             f"got {v}")
    tol = packing.gravity.DEFAULT_FORCE_TOL if args.tol is None else args.tol

    engine = getattr(args, "engine", "isostat")
    _check_save(args)
    t0 = time.perf_counter()
    rank = 0
    if engine == "lammps":
        run_ = packing.generate_packing_lammps(args.grains, stiffness=args.stiffness,
                                       polydispersity=args.polydispersity, width=args.width,
                                       seed=args.seed, force_tol=tol)
        pack, rank, ranks = run_.packing, run_.rank, run_.ranks
    else:
        pack = packing.generate_packing(args.grains, stiffness=args.stiffness,
                                   polydispersity=args.polydispersity, width=args.width,
                                   seed=args.seed, force_tol=tol, progress=progress_wanted())
    analysis = packing.analyze_packing(pack)
    count = analysis.count
    seconds = time.perf_counter() - t0
    if args.save is not None and rank == 0:
        packing.write_packing(args.save, pack, format=getattr(args, "format", "auto"))
    record = {
        "grains": pack.n_grains,
        "stiffness": pack.stiffness,
        "load_ratio": pack.load_ratio,
        "polydispersity": pack.polydispersity,
        "width": pack.width,
        "seed": pack.seed,
        "contacts": count.contacts,
        "floor_contacts": count.floor_contacts,
        "maxwell_count": count.maxwell_count,
        "rattlers": count.n_rattlers,
        "excess_contacts": count.excess_contacts,
        "excess_coordination": count.excess_coordination,
        "weak_contacts": count.weak_contacts,
        "mean_overlap": count.mean_overlap,
        "max_overlap": count.max_overlap,
        "force_tol": pack.force_tol,
        "max_force_residual": pack.max_force_residual,
        "converged": pack.converged,
        "reason": pack.reason or None,
        "steps": pack.steps,
        "engine": engine,
    }
    if engine == "lammps":
        record["mpi_ranks"] = ranks
    record.update(analysis.record())
    record["seconds"] = seconds
    if not pack.converged and rank == 0:
        why = f" ({pack.reason})" if pack.reason else ""
        warn("not_converged", f"the packing did not reach force balance{why}: max force "
                              f"residual {pack.max_force_residual:.3g}, tolerance "
                              f"{pack.force_tol:.3g} (in units of the mean weight), after "
                              f"{pack.steps} steps; its contact count is not trustworthy")
    if args.perturb_weight is not None or args.perturb_radius is not None:
        kind = "weight" if args.perturb_weight is not None else "radius"
        size = args.perturb_weight if kind == "weight" else args.perturb_radius
        pr = packing.perturb_packing(pack, kind, size)
        record.update({
            "perturbation": kind, "perturbation_size": pr.size, "perturbed_grain": pr.grain,
            "contacts_opened": pr.contacts_opened, "contacts_formed": pr.contacts_formed,
            "max_displacement": pr.max_displacement, "perturbation_reach": pr.perturbation_reach,
            "displacement_amplification": pr.amplification,
            "null_control_changes": pr.null_changed,
            "perturbed_max_force_residual": pr.residual_after,
            "perturbed_converged": pr.converged,
        })
        record["seconds"] = time.perf_counter() - t0
    if args.rigidity:
        result = packing.rigidity_of_packing(pack)
        record["rigidity"] = None if result is None else _rigidity_fields(result)
    if getattr(args, "plot", None) and rank == 0:
        contacts = packing.find_contacts(pack)
        plot.plot_forces_chains_clusters(pack, analysis, contacts,
                                         packing.force_chains(pack, contacts), path=args.plot)
    if rank != 0:  # MPI: rank 0 reports
        return 0 if pack.converged else 1
    return _emit(record, args.json, pack.converged)


def _emit(record: dict, as_json: bool, converged: bool) -> int:
    """Print the record (JSON or one aligned line per field); exit status 1 if not converged."""
    if as_json:
        emit_json(record)
    else:
        for key, value in record.items():
            print(f"{key:>20}: {value}")
    return 0 if converged else 1


def estimate(args: argparse.Namespace):
    """``(ResourceEstimate, what, parameter)`` of this run, before it (isostat.cli._sweep)."""
    try:
        if getattr(args, "protocol", "gravity") == "isotropic":
            exact = packing.jamming.EXACT_RIGIDITY_MAX_GRAINS
            est = packing.isotropic.estimated_resources(
                args.grains, exact_rank_grains=args.grains if args.rigidity else exact)
        else:
            est = packing.gravity.estimated_resources(args.grains, stiffness=args.stiffness)
    except (TypeError, ValueError):      # not a valid point: its run says why
        return None
    return est, f"packing --grains {args.grains}", "--grains"


def _rigidity_fields(result) -> dict:
    out = {}
    for name in ("n_independent", "n_redundant", "floppy_modes", "isostatic", "rigid",
                 "zero_modes", "method"):
        value = getattr(result, name, None)
        if isinstance(value, (bool, int, float, str)):
            out[name] = value
    return out


def _check_save(args) -> None:
    """``--save FILE`` and ``--format``: a known format (the gsd package there for GSD) and a
    writable path, refused before the (long) relaxation, not after it."""
    fmt = getattr(args, "format", "auto")
    if args.save is None:
        if fmt != "auto":
            raise ValueError(f"--format {fmt} is the format of --save FILE: pass --save too")
        return
    try:
        packing.formats.save_format(args.save, fmt)
    except ImportError as exc:
        raise ValueError(f"--save {args.save}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"--save: {exc}") from None
    # a missing directory, a directory, a device, FIFO or a read-only place is refused now
    check_outputs(files=[("--save", args.save)])


def _isotropic_refusals(args) -> None:
    for flag, given in (("--engine lammps", getattr(args, "engine", "isostat") != "isostat"),
                        ("--width", args.width is not None),
                        ("--perturb-weight", args.perturb_weight is not None),
                        ("--perturb-radius", args.perturb_radius is not None)):
        if given:
            raise ValueError(f"{flag} applies to --protocol gravity only")


def run_isotropic(args) -> int:
    """``--protocol isotropic``: one packing at a target pressure, the gravity record plus
    ``pressure, packing_fraction`` and the packing's moduli (full Hessian, issue 24) beside the
    unstressed contact network's."""
    import time

    check(args)
    _check_save(args)
    t0 = time.perf_counter()
    pack = packing.isotropic.generate_isotropic_packing(
        args.grains, args.pressure, contact=args.contact, mixture=args.mixture,
        polydispersity=args.polydispersity, seed=args.seed,
        force_tol=packing.isotropic.DEFAULT_FORCE_TOL if args.tol is None else args.tol,
        pressure_tol=(packing.isotropic.DEFAULT_PRESSURE_TOL if args.pressure_tol is None
                      else args.pressure_tol),
        minimiser=getattr(args, "minimiser", None) or "lbfgs", progress=progress_wanted())
    record = isotropic_record(pack, rigidity=args.rigidity)
    null_reason("/load_ratio", "no gravity: the control parameter is the pressure")
    record["seconds"] = time.perf_counter() - t0
    if args.save is not None:
        packing.write_packing(args.save, pack, format=getattr(args, "format", "auto"))
    if getattr(args, "plot", None):
        plot.plot_isotropic_packing(pack, path=args.plot)
    if not pack.converged:
        warn("not_converged", f"the packing did not reach force and pressure balance "
                              f"({pack.reason}); its contact count is not trustworthy")
    return _emit(record, args.json, pack.converged)


def isotropic_record(pack, contacts=None, *, rigidity: bool = False) -> dict:
    """The record of an isotropic packing (its null reasons noted), made or read from a
    file: ``isostat packing --protocol isotropic`` and ``isostat analyze`` share it."""
    count = packing.isotropic.count_isotropic_contacts(pack, contacts)
    net = packing.isotropic.isotropic_framework(pack, contacts)

    exact = rigidity or pack.n_grains <= packing.jamming.EXACT_RIGIDITY_MAX_GRAINS
    rig = (packing.isotropic.isotropic_rigidity(pack, net) if net.framework.n_joints and exact
           else None)
    mod = packing.packing_moduli(pack, network=net) if net.framework.n_joints else None
    forces, _ = packing.isotropic.isotropic_forces(pack)
    record = {
        "grains": pack.n_grains, "stiffness": pack.stiffness, "load_ratio": None,
        "polydispersity": pack.polydispersity, "width": pack.box, "seed": pack.seed,
        "contacts": count.contacts, "floor_contacts": 0, "maxwell_count": count.maxwell_count,
        "rattlers": count.n_rattlers, "excess_contacts": count.excess_contacts,
        "excess_coordination": count.excess_coordination, "weak_contacts": count.weak_contacts,
        "mean_overlap": count.mean_overlap, "max_overlap": count.max_overlap,
        "force_tol": pack.force_tol, "max_force_residual": pack.max_force_residual,
        "converged": pack.converged, "reason": pack.reason or None, "steps": pack.steps,
        "engine": "isostat", "minimiser": pack.minimiser,
        "force_evaluations": pack.force_evaluations,
        "redundant_bonds": None if rig is None else rig.n_redundant,
        "floppy_modes": None if rig is None else rig.floppy_modes,
        "isostatic": None if rig is None else rig.isostatic,
        "rigid_clusters": None if rig is None else (1 if rig.rigid else None),
        "protocol": "isotropic", "contact": pack.contact, "mixture": pack.mixture,
        "pressure": pack.pressure, "internal_pressure": pack.internal_pressure,
        "pressure_tol": pack.pressure_tol, "pressure_residual": pack.pressure_residual,
        "packing_fraction": pack.packing_fraction,
        "bulk_modulus": None if mod is None else mod.bulk_modulus,
        "shear_modulus": None if mod is None else mod.shear_modulus,
        "shear_pure": None if mod is None else mod.shear_pure,
        "shear_simple": None if mod is None else mod.shear_simple,
        "bulk_modulus_fixed_box": None if mod is None else mod.bulk_modulus_fixed_box,
        "shear_modulus_fixed_box": None if mod is None else mod.shear_modulus_fixed_box,
        "bulk_modulus_unstressed": None if mod is None else mod.bulk_modulus_unstressed,
        "shear_modulus_unstressed": None if mod is None else mod.shear_modulus_unstressed,
        "moduli_trusted": None if mod is None else mod.trusted,
        "unstable_modes": None if mod is None else mod.unstable_modes,
        "recomputed_max_force": float(abs(forces).max()),
    }
    if rig is None and not exact:
        limit = packing.jamming.EXACT_RIGIDITY_MAX_GRAINS
        for key in ("/redundant_bonds", "/floppy_modes", "/isostatic", "/rigid_clusters"):
            null_reason(key, f"the exact rank is computed up to {limit} grains (seconds there, "
                             "~N^2 beyond); ask with --rigidity")
    if rig is not None and not rig.rigid:
        null_reason("/rigid_clusters", "the network has floppy modes: no single rigid cluster")
    if mod is not None and not mod.trusted:
        for key in ("/bulk_modulus", "/shear_modulus", "/shear_pure", "/shear_simple",
                    "/bulk_modulus_fixed_box", "/shear_modulus_fixed_box"):
            null_reason(key, f"elastic solve not trusted: {mod.reason}")
    if mod is not None and not (mod.unstressed is not None and mod.unstressed.trusted):
        for key in ("/bulk_modulus_unstressed", "/shear_modulus_unstressed"):
            null_reason(key, "the unstressed contact network is floppy or its solve untrusted")
    if mod is None:
        for key in ("/bulk_modulus", "/shear_modulus", "/shear_pure", "/shear_simple",
                    "/bulk_modulus_fixed_box", "/shear_modulus_fixed_box",
                    "/bulk_modulus_unstressed", "/shear_modulus_unstressed",
                    "/moduli_trusted", "/unstable_modes"):
            null_reason(key, "every grain is a rattler: no contact network")
    if rigidity and rig is not None:
        record["rigidity"] = {"n_independent": rig.rank, "n_redundant": rig.n_redundant,
                              "floppy_modes": rig.floppy_modes, "isostatic": rig.isostatic,
                              "rigid": rig.rigid, "zero_modes": 2, "method": rig.method}
    return record


def check(args: argparse.Namespace) -> None:
    """Validate one point's parameters (a sweep checks every point before running any)."""
    if args.grains < 2:
        raise ValueError(f"--grains must be an integer >= 2, got {args.grains}")
    check_real("polydispersity", args.polydispersity, minimum=0.0, maximum=0.3)
    if getattr(args, "protocol", "gravity") == "isotropic":
        if args.grains < 4:
            raise ValueError(f"--grains must be an integer >= 4 with --protocol isotropic, "
                             f"got {args.grains}")
        check_real("pressure", args.pressure, packing.isotropic.MIN_PRESSURE,
                   packing.isotropic.MAX_PRESSURE)
        if args.tol is not None:
            check_real("tol", args.tol, 0.0, 1.0, strict_minimum=True)
        if args.pressure_tol is not None:
            check_real("pressure_tol", args.pressure_tol, 0.0, 1.0, strict_minimum=True)
        _isotropic_refusals(args)
    elif getattr(args, "minimiser", None) is not None:
        raise ValueError("--minimiser applies to --protocol isotropic only (a gravity pile is "
                         "relaxed by FIRE and Newton)")
