"""``isostat analyze FILE``: the contact network of a packing read from a file."""

from __future__ import annotations

import time

import isostat
from isostat import packing, plot
from isostat.cli._common import (check_outputs, emit_json, finite_real, nonnegative_real,
                                 null_reason, positive_real)
from isostat.cli.packing import isotropic_record

#: Kept in step with isostat.packing.files.FORMATS (not imported: --help stays light).
_FORMATS = ("auto", "lammps-dump", "lammps-data", "csv", "npz", "xyz", "gsd")
#: Kept in step with isostat.packing.backbone.CONTACT_DEFINITIONS (plus the default "auto").
_CONTACT_DEFINITIONS = ("auto", "overlap", "force", "file")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze",
        help="count contacts, rattlers and rigid clusters of a packing read from a file",
        description="Read a 2D disk packing (a LAMMPS dump or data file, extended XYZ, "
                    "HOOMD-blue GSD, or isostat's plain CSV/NPZ format, e.g. from 'isostat "
                    "packing --save', either protocol), find its contact "
                    "network (from the geometry with the stated overlap tolerance, or from a "
                    "per-contact force dump, cross-checked), and report the same record as "
                    "'isostat packing': contacts against the Maxwell count 2 n - 1, rattlers, "
                    "redundant bonds and rigid clusters (pebble game), force residual.")
    p.add_argument("file", metavar="FILE", help="the packing file")
    p.add_argument("--format", choices=_FORMATS, default="auto",
                   help="file format (default: from the suffix, then the first line)")
    p.add_argument("--protocol", choices=("gravity", "isotropic"), default=None,
                   help="gravity: a pile on a floor, periodic in x; isotropic: a square box "
                        "periodic in x and y, the record of 'isostat packing --protocol "
                        "isotropic' (default: the file's metadata, else gravity; GSD, and "
                        "extended XYZ with pbc periodic in y: isotropic)")
    p.add_argument("--pressure", type=positive_real, default=None,
                   help="isotropic: target pressure in units of the contact stiffness "
                        "(default: the file's; needed for a file that states none)")
    p.add_argument("--contact", choices=("harmonic", "hertz"), default=None,
                   help="isotropic: contact law (default: the file's; needed for a file that "
                        "states none)")
    p.add_argument("--pressure-tol", type=positive_real, default=None,
                   help="isotropic: relative pressure tolerance for 'converged' (default: the "
                        "file's, else 1e-6)")
    p.add_argument("--forces", metavar="DUMP", default=None,
                   help="LAMMPS 'dump local' of compute pair/local: contacts and their forces "
                        "(columns id1 id2 force), cross-checked with the geometry")
    p.add_argument("--forces-columns", metavar="ROLES", default=None,
                   help="the roles of the --forces dump's columns when they cannot be inferred: "
                        "comma-separated id1,id2,force,fx,fy,fz,skip (e.g. id1,id2,force), or "
                        "liggghts[:KEYWORDS] for LIGGGHTS' compute pair/gran/local (e.g. "
                        "liggghts:pos,id,force); a scalar force is signed (> 0 repulsive, < 0 "
                        "tensile, kept negative), a force vector is projected on the branch")
    p.add_argument("--stiffness", type=positive_real, default=None,
                   help="contact stiffness k in units of mean weight / mean diameter (default: "
                        "the file's, else estimated from --forces, else unknown)")
    p.add_argument("--floor", type=finite_real, default=None,
                   help="height of the floor in the file's units (LAMMPS files; default: the "
                        "lower y bound of the box)")
    p.add_argument("--tol", type=positive_real, default=None,
                   help="force-balance tolerance for 'converged' (units of the mean weight; "
                        "isotropic: of p d; default the file's or 1e-6)")
    p.add_argument("--overlap-tol", type=nonnegative_real, default=0.0,
                   help="extra contact tolerance in mean diameters, added to the file's "
                        "printing resolution (default 0)")
    p.add_argument("--contact-tol", type=nonnegative_real, default=None,
                   help="the contact threshold itself in mean diameters, replacing the one "
                        "inferred from the file's printed digits (default: inferred; a file "
                        "whose overlaps its digits cannot resolve is refused)")
    p.add_argument("--susceptibility", action="store_true",
                   help="also solve the elastic response to a unit floor shift (model §5)")
    p.add_argument("--regions", action="store_true",
                   help="also find the overconstrained region of every redundant bond")
    p.add_argument("--stress", action="store_true",
                   help="also report the Love-Weber contact stress of the packing (tension "
                        "positive, over width x pile height), its pressure and the fabric "
                        "anisotropy and angle of the contact normals")
    p.add_argument("--chains", action="store_true",
                   help="also find the strong network (f > <f>) and the force chains of "
                        "Peters et al. 2005 (45 degrees, at least 3 grains)")
    p.add_argument("--png", metavar="PATH", default=None,
                   help="draw the contact network coloured by rigid cluster to exactly PATH (PNG, "
                        "or the format its suffix names; with --regions the overconstrained "
                        "regions in orange)")
    p.add_argument("--plot", metavar="FILE", default=None,
                   help="draw the packing to exactly FILE, PNG, PDF or SVG by its suffix: "
                        "contacts with line width proportional to |force| (tensile dashed), "
                        "force chains in red, grains coloured by rigid cluster, with --regions "
                        "the overconstrained regions in orange")
    p.add_argument("--save", "--save-vtu", dest="save_vtu", metavar="FILE.vtu", default=None,
                   help="write the contact network for ParaView to exactly FILE.vtu, a VTK XML "
                        "UnstructuredGrid (.vtu, ASCII): grains as points (radius, grain id, "
                        "rattler, rigid cluster), contacts as lines (force, overlap, chain id, "
                        "rigid cluster, floor)")
    p.add_argument("--contact-definition", choices=_CONTACT_DEFINITIONS, default="auto",
                   help="which pairs are contacts: 'overlap' (geometric overlap above the "
                        "contact tolerance), 'force' (force > 0: the --forces dump's, else "
                        "k * overlap), 'file' (the --forces dump's contact list as given); "
                        "default 'auto' = today's behaviour: 'file' with --forces, else "
                        "'overlap'")
    p.add_argument("--check", action="store_true",
                   help="also run a physics check of the packing (force balance, Maxwell count "
                        "vs exact rank vs pebble game, contact virial, contact-definition "
                        "sensitivity) and the force-aware backbone; a failed check is reported, "
                        "the exit status stays 0")
    trace = p.add_mutually_exclusive_group()
    trace.add_argument("--remove-contact", nargs=2, type=int, metavar=("I", "J"), default=None,
                       help="remove the contact between grains I and J (J = -1: the floor) and "
                            "trace floppy modes, lost rigid clusters, the mechanism's grains "
                            "and the force changes (undefined for a mechanism)")
    trace.add_argument("--add-load", nargs=3, metavar=("GRAIN", "FX", "FY"), default=None,
                       help="add the force (FX, FY) (mean weights) on GRAIN and trace the exact "
                            "change of every contact force")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    # Inputs must be regular files (a FIFO would block, a device never end) and --png a
    # writable file path: both refused before any work.
    isostat.io.check_input_file(args.file, "FILE")
    if args.forces is not None:
        isostat.io.check_input_file(args.forces, "--forces")
    check_outputs(files=[("--png", args.png), ("--plot", args.plot),
                         ("--save", args.save_vtu)])
    if args.save_vtu is not None and not str(args.save_vtu).lower().endswith(".vtu"):
        raise ValueError(f"--save path {args.save_vtu} must end in .vtu, the one format analyze "
                         "writes (ParaView picks its reader by the suffix)")
    t0 = time.perf_counter()
    pf = packing.read_packing(args.file, args.format, forces=args.forces, stiffness=args.stiffness,
                              floor=args.floor, force_tol=args.tol, overlap_tol=args.overlap_tol,
                              contact_tol=args.contact_tol, forces_columns=args.forces_columns,
                              protocol=args.protocol, pressure=args.pressure,
                              contact=args.contact, pressure_tol=args.pressure_tol)
    if isinstance(pf.packing, packing.IsotropicPacking):
        return _run_isotropic(args, pf, t0)
    if not pf.packing.stiffness > 0:
        needs = [flag for flag, given in (("--susceptibility", args.susceptibility),
                                          ("--remove-contact", args.remove_contact is not None),
                                          ("--add-load", args.add_load is not None)) if given]
        if needs:
            raise ValueError(f"{pf.path}: field 'stiffness': unknown (the file states none and "
                             f"no force dump gives it), and {' and '.join(needs)} need"
                             f"{'s' if len(needs) == 1 else ''} it: pass --stiffness K (units "
                             "of mean weight / mean diameter)")
        null_reason("/stiffness", "the file states no contact stiffness (isostat's own files "
                                  "do) and no force dump gives it: pass --stiffness K")
        null_reason("/max_force_residual", "unknown without the contact stiffness: pass "
                                           "--stiffness K (or --forces with a force dump)")
    file_contacts = pf.contacts if pf.contacts_source != "geometry" else None
    contacts = packing.select_contacts(pf.packing, args.contact_definition,
                                       file_contacts=file_contacts, overlap_tol=pf.overlap_tol)
    definition = args.contact_definition
    if definition == "auto":
        definition = "file" if file_contacts is not None else "overlap"
    analysis = packing.analyze_packing(pf.packing, contacts, susceptibility=args.susceptibility,
                                       regions=args.regions,
                                       max_force_residual=pf.packing.max_force_residual)
    stress = chains = None
    if args.stress or args.chains or args.plot is not None or args.save_vtu is not None:
        stress = packing.packing_stress(pf.packing, contacts)
    if args.chains or args.plot is not None or args.save_vtu is not None:
        chains = packing.force_chains(pf.packing, contacts, stress=stress)
    checks = backbone = None
    if args.check:
        defs = [d for d in packing.backbone.CONTACT_DEFINITIONS
                if d != "file" or file_contacts is not None]
        if "force" in defs and file_contacts is None and not pf.packing.stiffness > 0:
            defs.remove("force")
        by_def = {d: packing.select_contacts(pf.packing, d, file_contacts=file_contacts,
                                             overlap_tol=pf.overlap_tol) for d in defs}
        backbone = packing.force_backbone(pf.packing, contacts)
        checks = packing.packing_checks(pf.packing, contacts, by_definition=by_def,
                                        backbone=backbone)
    trace = None
    if args.remove_contact is not None:
        trace = packing.perturb_and_trace(pf.packing, contacts,
                                          remove_contact=tuple(args.remove_contact))
    elif args.add_load is not None:
        g, fx, fy = args.add_load
        trace = packing.perturb_and_trace(pf.packing, contacts,
                                          add_load=(int(g), finite_real(fx), finite_real(fy)))
    seconds = time.perf_counter() - t0
    pack = pf.packing
    record = {
        "file": pf.path,
        "format": pf.format,
        "protocol": "gravity",
        "stiffness": pack.stiffness,
        "width": pack.width,
        "overlap_tol": pf.overlap_tol,
        "contacts_source": pf.contacts_source,
        "contact_definition": definition,
        "residual_source": pf.residual_source,
        "timestep": pf.timestep,
        "force_tol": pack.force_tol,
        "converged": pack.converged,
    }
    if pf.cross_check is not None:
        c = pf.cross_check
        record.update(dump_pairs=c.dump_pairs, geometric_pairs=c.geometric_pairs,
                      marginal_pairs=c.marginal, max_force_mismatch=c.max_force_mismatch)
    record.update(analysis.record())
    if args.stress:
        record.update(stress.record())
    if args.chains:
        record.update(chains.record())
        if chains.n_chains == 0:
            null_reason("/chain_length_mean", "no force chain in this packing")
    if backbone is not None:
        record.update(backbone.record())
        record["checks"] = [c.record() for c in checks]
    if trace is not None:
        record.update(trace.record())
        if not trace.forces_defined:
            for key in ("trace_max_delta_force", "trace_balance_residual", "trace_decay_rate"):
                null_reason("/" + key, trace.reason)
        elif trace.decay_rate != trace.decay_rate:
            null_reason("/trace_decay_rate", "fewer than 3 distance bins with a force change")
    record["seconds"] = seconds
    if args.png is not None:
        plot.plot_contact_network(pack, analysis, path=args.png)
        record["png"] = args.png
    if args.plot is not None:
        plot.plot_forces_chains_clusters(pack, analysis, contacts, chains, path=args.plot)
        record["plot"] = args.plot
    if args.save_vtu is not None:
        t1 = time.perf_counter()
        packing.write_vtu(args.save_vtu, pack, contacts, chains=chains, clusters=analysis,
                          rattlers=analysis.count.rattlers)
        record["vtu"] = args.save_vtu
        record["vtu_seconds"] = time.perf_counter() - t1
    if args.json:
        emit_json(record)
    else:
        for key, value in record.items():
            if key != "checks":
                print(f"{key:>26}: {value}")
        if checks is not None:
            print(f"\n{'check':<22} {'verdict':<8} {'value':>12} {'threshold':>12}  detail")
            for c in checks:
                print(f"{c.name:<22} {c.verdict:<8} {c.value:>12.4g} {c.threshold:>12.4g}  "
                      f"{c.detail}")
    return 0


#: analyze options that apply to gravity piles only (their analyses assume a floor).
_GRAVITY_ONLY = (("--forces", "forces"), ("--susceptibility", "susceptibility"),
                 ("--regions", "regions"), ("--stress", "stress"), ("--chains", "chains"),
                 ("--png", "png"), ("--plot", "plot"), ("--save", "save_vtu"),
                 ("--check", "check"), ("--remove-contact", "remove_contact"),
                 ("--add-load", "add_load"))


def _run_isotropic(args, pf, t0) -> int:
    """An isotropic packing read from a file: the record of ``isostat packing --protocol
    isotropic`` (contacts, rattlers, exact-rank rigidity, moduli), less what only the run
    that made it knows (seed, steps, engine, minimiser, force evaluations)."""
    for flag, name in _GRAVITY_ONLY:
        if getattr(args, name) not in (None, False):
            raise ValueError(f"{flag} applies to gravity piles; {pf.path} is read as an "
                             "isotropic packing (--protocol gravity reads it as a pile)")
    if args.contact_definition not in ("auto", "overlap"):
        raise ValueError("--contact-definition: an isotropic packing's contacts are its "
                         "overlaps (overlap)")
    made = isotropic_record(pf.packing, pf.contacts)
    record = {"file": pf.path, "format": pf.format, "protocol": "isotropic",
              "overlap_tol": pf.overlap_tol, "contacts_source": pf.contacts_source,
              "contact_definition": "overlap", "residual_source": pf.residual_source,
              "timestep": pf.timestep}
    for key, value in made.items():
        if key not in ("seed", "steps", "engine", "reason", "load_ratio", "minimiser",
                       "force_evaluations"):
            record.setdefault(key, value)
    record["seconds"] = time.perf_counter() - t0
    if args.json:
        emit_json(record)
    else:
        for key, value in record.items():
            print(f"{key:>26}: {value}")
    return 0
