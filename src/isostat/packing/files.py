"""Read and write disk packings: LAMMPS dump and data files, and a plain CSV/NPZ format.

A packing made by a discrete-element code becomes an :class:`isostat.packing.gravity.Packing`
(isostat's own record), so every analysis of :mod:`isostat.packing` and
:mod:`isostat.packing.analysis` applies to it unchanged.

Formats
-------
========================  =====================================================================
``lammps-dump``           ``dump custom`` text: ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``,
                          ``ITEM: BOX BOUNDS`` (flags ``pp``/``ff``/``fm``/``fs``/``mm`` …),
                          ``ITEM: ATOMS id type x y radius …`` (``x``/``xs``/``xu``,
                          ``radius`` or ``diameter``, optional ``mass``, ``fx fy``); the last
                          frame is read unless ``frame`` says otherwise.  Optionally a
                          ``dump local`` of ``compute pair/local`` with per-contact forces.
``lammps-data``           ``write_data`` text, ``atom_style sphere``
                          (``Atoms # sphere``: ``id type diameter density x y z [ix iy iz]``).
``csv``                   the plain format below, as text.
``npz``                   the plain format below, as a NumPy archive.
``xyz``                   extended XYZ (``.xyz``/``.extxyz``: ASE, OVITO).
``gsd``                   HOOMD-blue's GSD (``.gsd``; the ``gsd`` extra).
========================  =====================================================================

Every format holds a gravity pile or an isotropic packing
(:class:`~isostat.packing.isotropic.IsotropicPacking`, periodic in both directions): the
standard formats' conventions and the metadata isostat writes into them are in
:mod:`isostat.packing.formats`.  The protocol is ``protocol=`` (``isostat analyze
--protocol``), else the file's metadata, else gravity — except a GSD file (HOOMD's boxes are
periodic: isotropic) and an extended XYZ file whose ``pbc`` makes ``y`` periodic.  An isotropic
packing needs its contact law and target pressure (``contact=``, ``pressure=``, or the file's
metadata) and is read in the units of its contact stiffness.

Plain format (version 1)
    ``positions`` (n, 2) grain centres; ``radii`` (n,); ``box`` (2, 2)
    ``[[xlo, xhi], [ylo, yhi]]``; ``periodic`` (2,) bool (x must be periodic);
    ``floor`` the height of the rigid floor; optional ``weights`` (n,) (default
    ``∝ r^2``), ``stiffness`` ``k`` and ``force_tol`` (units of the mean weight
    and mean diameter).  In CSV the scalars are ``# key = value`` comment lines
    before a header row ``x,y,radius[,weight]``; in NPZ they are arrays of those
    names.  :func:`write_packing` writes it at full precision (``repr``).

Conventions
-----------
Units
    Lengths are rescaled by the mean diameter and weights by the mean weight,
    as in :mod:`isostat.packing` (a file already in those units is read
    unchanged).  The origin moves to ``(xlo, floor)``.
Boundaries
    The contact model is isostat's: periodic sides and one flat rigid floor
    (a LAMMPS ``fix wall/gran … yplane`` at the lower ``y`` bound).  ``x``
    must be periodic (``pp``); side walls (``ff`` in ``x``) are refused.  The
    floor is the lower ``y`` bound when it is fixed (``f``/``m``), or the
    ``floor`` argument; a shrink-wrapped (``s``) or periodic lower bound needs
    ``floor``.  LAMMPS data files carry no boundary flags: periodic ``x`` and
    the floor at ``ylo`` are assumed unless ``floor`` is given.
Contacts
    A pair is in contact when its overlap ``r_i + r_j - |x_i - x_j|`` exceeds
    the overlap tolerance (likewise ``r_i - y_i`` at the floor).  The
    tolerance is ``max(overlap_tol, POSITION_RESOLUTION_FACTOR × resolution)``,
    where ``resolution`` is half a unit in the last printed place of the
    coordinates when the file was written with fewer than
    ``FULL_PRECISION_DIGITS`` significant digits (LAMMPS' default ``%g`` keeps
    six) and 0 otherwise.  With a force dump, grain–grain contacts are the
    pairs it lists with a nonzero force (see Sign convention), and they are **cross-checked**
    against the geometry: a listed pair whose overlap is below ``-tolerance``,
    or a geometric contact deeper than the tolerance missing from the dump,
    refuses the files (they do not describe the same state).
Pair dumps
    A ``dump local`` of per-contact values at the atom dump's time step.
    Columns are found by name (``id1 id2`` or ``patom1 patom2``, ``force``
    or ``fn``, ``fx fy [fz]``), else by position after an optional
    ``index``: ``id1 id2 force``, ``id1 id2 fx fy``, ``id1 id2 fx fy fz`` —
    LAMMPS' own headers such as ``c_1[1] c_1[2] c_2[1]`` (``compute
    property/local patom1 patom2`` and ``compute pair/local force``) are
    read so.  Any other layout needs ``forces_columns`` (``--forces-columns``):
    one role per column, or ``liggghts[:KEYWORDS]`` for LIGGGHTS' ``compute
    pair/gran/local`` (columns in its documented order ``pos`` (6), ``vel``
    (6), ``id`` (id1 id2 periodic-flag), ``force`` (3), … whatever order the
    keywords were given in; default keywords ``pos vel id force torque …``).
Sign convention
    A scalar ``force`` is the signed normal force as LAMMPS' ``pair/local``
    writes it: ``> 0`` repulsive, ``< 0`` attractive (cohesive, tensile).  A
    force vector (``fx fy``: LAMMPS' force on ``id1``, LIGGGHTS' force on
    atom i) is projected on the branch ``x_id1 - x_id2`` (minimum image): the
    signed normal force, same convention; a tangential part is not used
    (isostat's contacts are central).  Pairs with zero force are neighbours
    within the cutoff, not contacts, and are dropped; negative forces are kept
    negative in the file's contact list (``contact_definition="file"``), while
    the ``force`` definition counts only ``f > 0`` (:mod:`isostat.packing.backbone`).
    Only repulsive pairs are cross-checked for overlap and enter the stiffness
    estimate: a cohesive contact may hold slightly apart.
Precision
    Without a force dump, overlaps in ``(0, tolerance]`` are contacts the
    printed digits cannot decide.  When they are at least as many as the
    resolved ones the file is refused (the message gives both numbers and the
    fix: full-precision output, or ``contact_tol`` / ``--contact-tol``, the
    threshold stated explicitly); when fewer, a :class:`ResolutionWarning`
    gives the numbers.  A packing with no contact is never isostatic.
Limits
    Coordinates, radii, weights, box, floor and tolerances must be finite;
    the box width and heights above the floor at most
    ``MAX_EXTENT_PER_GRAIN`` mean diameters per grain; coincident centres
    are refused.  An NPZ file's members are checked from the zip directory
    and their ``.npy`` headers (shape, dtype, size) before anything is
    decompressed: at most ``MAX_NPZ_GRAINS`` grains, each member at most
    ``NPZ_SIZE_FACTOR`` × 8 bytes per value its shape needs.

Errors
    Malformed, truncated and inconsistent files raise :class:`ValueError`
    naming the file, the line and the field.
"""

from __future__ import annotations

import io
import json
import math
import warnings
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from isostat.io import atomic_write_bytes, check_input_file
from isostat.packing import formats as _formats
from isostat.packing import isotropic as _iso
from isostat.packing.contacts import PackingContacts, find_contacts
from isostat.packing.gravity import DEFAULT_FORCE_TOL, SKIN, Packing, packing_forces

__all__ = [
    "FORMATS", "PackingFormat", "DEFAULT_OVERLAP_TOL", "FULL_PRECISION_DIGITS",
    "POSITION_RESOLUTION_FACTOR", "ROUNDING_ULPS", "ContactCrossCheck", "PackingFile", "detect_format",
    "read_packing", "read_lammps_dump", "read_lammps_data", "read_plain", "read_extxyz",
    "read_gsd", "write_packing", "write_lammps_data", "MAX_EXTENT_PER_GRAIN", "MAX_NPZ_GRAINS",
    "NPZ_SIZE_FACTOR", "ResolutionWarning", "PROTOCOLS",
]

PackingFormat = Literal["auto", "lammps-dump", "lammps-data", "csv", "npz", "xyz", "gsd"]
#: Accepted ``format`` values (``auto``: from the suffix, then the first line).
FORMATS = ("auto", "lammps-dump", "lammps-data", "csv", "npz", "xyz", "gsd")
#: Accepted ``protocol`` values of the readers (``None``: the file's, else the format's default).
PROTOCOLS = ("gravity", "isotropic")
#: Default overlap tolerance (mean diameters) added to the printing resolution.
DEFAULT_OVERLAP_TOL = 0.0
#: A coordinate column printed with at least this many significant digits is exact.
FULL_PRECISION_DIGITS = 15
#: Contact tolerance in units of the printing resolution: an overlap combines two
#: coordinates of two grains and two radii, each off by at most one resolution.
POSITION_RESOLUTION_FACTOR = 6.0
#: Rounding band of the force-dump cross-check, in ulps of the largest coordinate: two
#: engines computing one overlap in different orders differ by a few ulps.
ROUNDING_ULPS = 64
#: Version written in (and accepted from) plain files.
PLAIN_VERSION = 1
#: The box width and every height above the floor must be at most this many mean diameters
#: per grain (a pile of n grains is at most n diameters tall): beyond, the geometry is absurd.
MAX_EXTENT_PER_GRAIN = 1000.0
#: Largest grain count an NPZ file may declare (its ``positions`` header), read before
#: anything is decompressed.
MAX_NPZ_GRAINS = 10_000_000
#: An NPZ member may hold at most this many times the bytes its grain count needs.
NPZ_SIZE_FACTOR = 4
#: Largest ``metadata`` member (JSON text) of an NPZ file, in bytes.
NPZ_METADATA_BYTES = 4096


class ResolutionWarning(UserWarning):
    """Some overlaps of a packing file lie below what its printed digits resolve."""


@dataclass(frozen=True)
class ContactCrossCheck:
    """Agreement of a force dump's contacts with the geometry.

    Attributes
    ----------
    dump_pairs : int
        Grain–grain pairs the force dump lists with a positive force.
    geometric_pairs : int
        Grain–grain pairs with overlap above the tolerance.
    common : int
        Pairs in both.
    marginal : int
        Pairs in only one of them whose overlap is within the tolerance (or
        ``ROUNDING_ULPS`` ulps of the coordinates) of 0: contacts that the
        printing resolution or rounding cannot decide.
    max_force_mismatch : float
        ``max |f_dump - k δ|`` over the common pairs, units of the mean weight
        (NaN without a stiffness).
    """

    dump_pairs: int
    geometric_pairs: int
    common: int
    marginal: int
    max_force_mismatch: float


@dataclass(frozen=True)
class PackingFile:
    """A packing read from a file.

    Attributes
    ----------
    packing : isostat.packing.gravity.Packing
        The packing in isostat's units (mean diameter 1, mean weight 1, floor
        at ``y = 0``, ``x`` in ``[0, width)``).  ``steps`` is 0;
        ``max_force_residual`` is described by ``residual_source``.
    contacts : isostat.packing.contacts.PackingContacts
        The contacts used for the analysis (see the module's Conventions).
    path : str
    format : str
        The format actually read.
    overlap_tol : float
        Contact tolerance used (mean diameters).
    contacts_source : {"geometry", "force-dump"}
    residual_source : {"geometry", "file-forces", "none"}
        Where ``packing.max_force_residual`` comes from: isostat's contact
        model at ``stiffness`` on the file's positions, or the file's per-atom
        ``fx fy`` (used when the positions are printed with fewer than
        ``FULL_PRECISION_DIGITS`` digits, or the stiffness is unknown).
    cross_check : ContactCrossCheck or None
        Present when a force dump was read.
    timestep : int or None
        LAMMPS time step of the frame (dump files).
    length_unit : float
        Mean diameter in the file's length unit.
    ids : ndarray, shape (n,), int64
        Atom ids in the order of the packing's grains.
    """

    packing: Packing
    contacts: PackingContacts
    path: str
    format: str
    overlap_tol: float
    contacts_source: str
    residual_source: str
    cross_check: ContactCrossCheck | None
    timestep: int | None
    length_unit: float
    ids: np.ndarray


# ----------------------------------------------------------------------------- helpers

def _fail(path, line, field, message) -> ValueError:
    where = f"{path}" if line is None else f"{path}:{line}"
    return ValueError(f"{where}: field {field!r}: {message}")


def _to_float(tok: str, path, line, field) -> float:
    try:
        value = float(tok)
    except ValueError:
        raise _fail(path, line, field, f"expected a number, got {tok!r}") from None
    if not math.isfinite(value):
        raise _fail(path, line, field, f"expected a finite number, got {tok!r}")
    return value


def _to_int(tok: str, path, line, field) -> int:
    try:
        return int(tok)
    except ValueError:
        raise _fail(path, line, field, f"expected an integer, got {tok!r}") from None


def _check_option(name: str, value, *, minimum: float | None = None, strict: bool = False,
                  option: str | None = None) -> float:
    """A finite real option (``None`` passes through), naming the keyword and the CLI flag."""
    if value is None:
        return None
    flag = f" (isostat analyze {option})" if option else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r}{flag}: must be a finite number") from None
    bad = not math.isfinite(v) or (minimum is not None and (v <= minimum if strict
                                                            else v < minimum))
    if bad:
        rng = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
        raise ValueError(f"{name}={value!r}{flag}: must be a finite number{rng}")
    return v


def _check_finite(path, field, values, ids, what="") -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise _fail(path, None, field, f"must be finite, got {values[i]} for atom id {ids[i]}"
                    f"{what}")


def _significant_digits(tok: str) -> int:
    mant = tok.lower().split("e")[0].lstrip("+-").replace(".", "").lstrip("0")
    return max(len(mant), 1)


def _resolution(tokens) -> float:
    """Half a unit in the last printed place, 0 for full-precision columns.

    The printing precision is the largest number of significant digits of
    any token (``%g`` drops trailing zeros, so single tokens undercount).
    Vectorised over the tokens (``numpy.char``): the same count as
    :func:`_significant_digits` token by token.
    """
    if not len(tokens):
        return 0.0
    arr = np.asarray(tokens, dtype=str)
    mant = np.char.partition(np.char.lower(arr), "e")[:, 0]
    mant = np.char.lstrip(np.char.replace(np.char.lstrip(mant, "+-"), ".", ""), "0")
    digits = max(int(np.char.str_len(mant).max()), 1)
    if digits >= FULL_PRECISION_DIGITS:
        return 0.0
    biggest = float(np.max(np.abs(arr.astype(float))))
    if biggest == 0:
        return 0.0
    return 0.5 * 10.0 ** (math.floor(math.log10(biggest)) - digits + 1)


def _unit(values: np.ndarray) -> float:
    mean = float(np.mean(values))
    return 1.0 if abs(mean - 1.0) <= 1e-12 else mean


def detect_format(path) -> str:
    """The format of ``path``: from its suffix, else from its first line.

    ``.npz`` → ``npz``, ``.csv`` → ``csv``, ``.xyz``/``.extxyz`` → ``xyz``, ``.gsd`` →
    ``gsd``; ``ITEM: TIMESTEP`` → ``lammps-dump``;
    a file whose header has an ``atoms`` count line → ``lammps-data``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".npz", ".csv", ".xyz", ".extxyz", ".gsd"):
        return _formats.SUFFIXES[suffix]
    try:
        with open(path) as fh:
            head = [fh.readline() for _ in range(30)]
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file and not .npz: cannot tell its format") from None
    if head and head[0].strip() == "ITEM: TIMESTEP":
        return "lammps-dump"
    if head and head[0].startswith("# isostat packing"):
        return "csv"
    for line in head[1:]:
        parts = line.split("#")[0].split()
        if len(parts) == 2 and parts[1] == "atoms":
            return "lammps-data"
    raise ValueError(f"{path}: cannot tell its format (not a LAMMPS dump or data file, "
                     "no .csv/.npz suffix); pass format=")


# ----------------------------------------------------------------------------- assembly

def _assemble(path, fmt, *, x, y, radii, weights, ids, xlo, xhi, floor, stiffness,
              force_tol, overlap_tol, resolution, timestep, atom_forces=None,
              pair_dump=None, contact_tol=None) -> PackingFile:
    """Rescale to isostat's units, build the Packing, find and cross-check contacts."""
    n = len(x)
    if n < 2:
        raise _fail(path, None, "atoms", f"a packing needs at least 2 grains, got {n}")
    try:  # values from the file or the caller: the message names the file too
        force_tol = _check_option("force_tol", force_tol, minimum=0.0, option="--tol")
        overlap_tol = _check_option("overlap_tol", overlap_tol, minimum=0.0,
                                    option="--overlap-tol")
        contact_tol = _check_option("contact_tol", contact_tol, minimum=0.0,
                                    option="--contact-tol")
        if stiffness is not None and not (isinstance(stiffness, float) and math.isnan(stiffness)):
            stiffness = _check_option("stiffness", stiffness, minimum=0.0, strict=True,
                                      option="--stiffness")
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    ids = np.asarray(ids)
    for field, values in (("x", x), ("y", y), ("radius", radii), ("weight", weights)):
        _check_finite(path, field, np.asarray(values, dtype=float), ids)
    for field, value in (("xlo", xlo), ("xhi", xhi)):
        if not math.isfinite(value):
            raise _fail(path, None, "box", f"{field} must be finite, got {value}")
    if not math.isfinite(floor):
        raise _fail(path, None, "floor", f"must be finite, got {floor} (isostat analyze --floor)")
    if np.any(radii <= 0):
        bad = int(np.argmax(radii <= 0))
        raise _fail(path, None, "radius", f"must be > 0, got {radii[bad]} for atom id {ids[bad]}")
    if np.any(weights <= 0):
        bad = int(np.argmax(weights <= 0))
        raise _fail(path, None, "mass", f"must be > 0, got {weights[bad]} for atom id {ids[bad]}")
    if len(np.unique(ids)) != n:
        raise _fail(path, None, "id", "atom ids are not unique")
    if not xhi > xlo:
        raise _fail(path, None, "box", f"xhi must exceed xlo, got [{xlo}, {xhi}]")
    diam = 2.0 * radii
    L = _unit(diam)
    W = _unit(weights)
    width = (xhi - xlo) / L
    extent = MAX_EXTENT_PER_GRAIN * max(n, 10)
    if not (math.isfinite(width) and width <= extent):
        raise _fail(path, None, "box", f"the x period [{xlo}, {xhi}] is {width:.6g} mean "
                    f"diameters, more than {MAX_EXTENT_PER_GRAIN:g} per grain ({extent:.6g} for "
                    f"{n} grains): not the box of this packing")
    if not width >= 2.0 * (diam.max() / L + SKIN):
        raise _fail(path, None, "box", f"the x period ({width:.6g} mean diameters) must be at "
                    f"least 2 (d_max + {SKIN}) for the minimum image to be unique")
    pos = np.column_stack([np.mod((x - xlo) / L, width), (y - floor) / L])
    pos[pos[:, 0] >= width, 0] = 0.0
    if np.any(pos[:, 1] < 0):
        bad = int(np.argmin(pos[:, 1]))
        raise _fail(path, None, "y", f"atom id {ids[bad]} lies below the floor "
                    f"(y = {y[bad]} < floor = {floor})")
    top = float(np.max(pos[:, 1]))
    if not (math.isfinite(top) and top <= extent):
        bad = int(np.argmax(pos[:, 1]))
        raise _fail(path, None, "floor", f"atom id {ids[bad]} lies {top:.6g} mean diameters "
                    f"above the floor (y = {y[bad]}, floor = {floor}), more than "
                    f"{MAX_EXTENT_PER_GRAIN:g} per grain ({extent:.6g}): pass the floor's "
                    "height (isostat analyze --floor)")
    printed = POSITION_RESOLUTION_FACTOR * resolution / L
    tol = max(float(overlap_tol), printed) if contact_tol is None else float(contact_tol)
    k = float("nan") if stiffness is None else float(stiffness)
    d = diam / L
    w = weights / W
    base = Packing(positions=pos, diameters=d, weights=w, width=float(width), stiffness=k,
                      polydispersity=float(np.std(d) / np.mean(d)), seed=0,
                      force_tol=float(force_tol), max_force_residual=float("nan"),
                      converged=False, steps=0, energy=float("nan"), uphill_rejections=0,
                      stages=(k,), stage_steps=(0,))
    _check_coincident(path, pos, d, float(width), ids)
    geo = find_contacts(base)
    keep = geo.overlap > tol
    if pair_dump is None:
        _check_resolution(path, geo.overlap, tol, printed, resolution / L, contact_tol)
    geo = _subset(geo, keep)
    source, check, contacts = "geometry", None, geo
    if pair_dump is not None:
        pair_i, pair_j, pair_f, pair_vec, dump_path, entry_lines = pair_dump
        order = np.argsort(ids, kind="stable")
        sorted_ids = np.asarray(ids, dtype=np.int64)[order]
        both = []
        for atoms in (pair_i, pair_j):
            at = np.searchsorted(sorted_ids, atoms).clip(0, n - 1)
            absent = sorted_ids[at] != atoms
            if absent.any():
                e = int(np.argmax(absent))
                raise _fail(dump_path, entry_lines[e], "id",
                            f"atom id {int(atoms[e])} is not in the atom file {path}")
            both.append(order[at])
        gi, gj = both
        if pair_f is None:  # a force vector on id1: its normal part, signed (> 0 repulsive)
            v = base.positions[gi] - base.positions[gj]
            v[:, 0] -= base.width * np.round(v[:, 0] / base.width)
            dist = np.hypot(v[:, 0], v[:, 1])
            dist[dist == 0] = 1.0
            pair_f = np.einsum("ij,ij->i", pair_vec, v) / dist
        pair_f = pair_f / W
        # zero-force pairs are neighbours within the cutoff, not contacts; tensile
        # (negative) forces are cohesive contacts and keep their sign
        listed = pair_f != 0
        contacts, check = _cross_check(base, geo, gi[listed], gj[listed], pair_f[listed],
                                       tol, dump_path, entry_lines[listed], k)
        k_est = k
        if stiffness is None and contacts.n_contacts:
            gg = contacts.j >= 0
            deep = gg & (contacts.overlap > 10 * tol) & (contacts.force > 0)
            if deep.any():
                k_est = float(np.median(contacts.force[deep] / contacts.overlap[deep]))
                base = replace(base, stiffness=k_est, stages=(k_est,))
                k = k_est
                floor_c = ~gg
                force = contacts.force.copy()
                force[floor_c] = k * contacts.overlap[floor_c]
                contacts = replace(contacts, force=force)
                resolved = gg & (contacts.overlap > tol) & (contacts.force > 0)
                if resolved.any():
                    check = replace(check, max_force_mismatch=float(np.max(np.abs(
                        contacts.force[resolved] - k * contacts.overlap[resolved]))))
        source = "force-dump"
    else:
        if math.isfinite(k):
            contacts = replace(geo, force=k * geo.overlap)
    # positions printed with few digits cannot resolve the force balance (an error of
    # k × resolution per contact): then the file's own per-atom forces are the better measure
    if atom_forces is not None and (resolution > 0 or not math.isfinite(k)):
        residual = float(np.max(np.hypot(atom_forces[:, 0], atom_forces[:, 1]))) / W
        residual_source = "file-forces"
    elif math.isfinite(k):
        residual = float(np.max(np.hypot(*packing_forces(base).T)))
        residual_source = "geometry"
    else:
        residual, residual_source = float("nan"), "none"
    packing = replace(base, max_force_residual=residual, converged=bool(residual <= force_tol))
    return PackingFile(packing=packing, contacts=contacts, path=str(path), format=fmt,
                       overlap_tol=tol, contacts_source=source, cross_check=check,
                       residual_source=residual_source,
                       timestep=timestep, length_unit=L, ids=np.asarray(ids, dtype=np.int64))


def _check_coincident(path, pos, d, width, ids) -> None:
    """Refuse two grains whose centres coincide (no contact normal exists)."""
    key = np.round(pos, 12)
    order = np.lexsort((key[:, 1], key[:, 0]))
    same = np.all(np.diff(key[order], axis=0) == 0, axis=1)
    if same.any():
        e = int(np.argmax(same))
        a, b = ids[order[e]], ids[order[e + 1]]
        raise _fail(path, None, "x y", f"atoms ids {a} and {b} have the same centre "
                    f"({pos[order[e], 0]:.17g}, {pos[order[e], 1]:.17g} mean diameters): "
                    "coincident grains have no contact normal")


def _check_resolution(path, overlap, tol, printed, resolution, contact_tol) -> None:
    """Refuse or warn when overlaps lie below what the printed digits resolve.

    ``overlap`` are the positive overlaps (mean diameters); ``printed`` the
    threshold the digits impose (``POSITION_RESOLUTION_FACTOR × resolution``).
    """
    small = (overlap > 0) & (overlap <= tol)
    n_small, n_deep = int(small.sum()), int((overlap > tol).sum())
    if contact_tol is not None and contact_tol < printed and n_small + n_deep:
        warnings.warn(f"{path}: contacts are overlaps > {contact_tol:.3g} (contact_tol, "
                      f"--contact-tol), below the file's printing resolution: the threshold its "
                      f"digits support is {printed:.3g} mean diameters "
                      f"({POSITION_RESOLUTION_FACTOR:g} × {resolution:.3g}); "
                      f"{int(((overlap > contact_tol) & (overlap <= printed)).sum())} contacts "
                      "are decided by digits the file does not hold", ResolutionWarning,
                      stacklevel=3)
        return
    if not n_small:
        return
    largest = float(np.max(overlap[small]))
    numbers = (f"{n_small} of the {n_small + n_deep} overlapping pairs overlap by at most "
               f"{largest:.3g} mean diameters, not above the contact threshold {tol:.3g} "
               f"({POSITION_RESOLUTION_FACTOR:g} × the printing resolution {resolution:.3g} "
               "of the coordinates and radii)")
    fix = ("write the file with full precision (LAMMPS: dump_modify format float %.17g), or "
           "state the threshold with contact_tol= (isostat analyze --contact-tol)")
    if n_small >= n_deep:
        raise _fail(path, None, "x y radius", f"the file's digits cannot resolve its contacts: "
                    f"{numbers}; {fix}")
    warnings.warn(f"{path}: {numbers}: they are counted as not touching; {fix}",
                  ResolutionWarning, stacklevel=3)


def _subset(c: PackingContacts, keep: np.ndarray) -> PackingContacts:
    return PackingContacts(i=c.i[keep], j=c.j[keep], force=c.force[keep],
                              overlap=c.overlap[keep], normal=c.normal[keep])


def _cross_check(base, geo, gi, gj, force, tol, dump_path, lines, k):
    lo, hi = np.minimum(gi, gj), np.maximum(gi, gj)
    if np.any(lo == hi):
        e = int(np.argmax(lo == hi))
        raise _fail(dump_path, lines[e], "id", "a contact of an atom with itself")
    key = lo * base.n_grains + hi
    order = np.argsort(key, kind="stable")
    key, lo, hi, force, lines = key[order], lo[order], hi[order], force[order], lines[order]
    dup = np.nonzero(np.diff(key) == 0)[0]
    if len(dup):
        raise _fail(dump_path, lines[dup[0] + 1], "id", "the same pair is listed twice")
    # geometry of every dumped pair
    v = base.positions[hi] - base.positions[lo]
    v[:, 0] -= base.width * np.round(v[:, 0] / base.width)
    dist = np.hypot(v[:, 0], v[:, 1])
    overlap = 0.5 * (base.diameters[lo] + base.diameters[hi]) - dist
    # below the file's resolution, and within rounding of the two engines' arithmetic,
    # a contact is undecidable: "marginal", never a reason to refuse
    band = max(tol, ROUNDING_ULPS * np.finfo(float).eps
               * max(base.width, float(np.max(np.abs(base.positions)))))
    # a repulsive force needs an overlap; a cohesive (tensile) contact may hold apart
    separated = (overlap < -band) & (force > 0)
    if separated.any():
        e = int(np.argmax(separated))
        raise _fail(dump_path, lines[e], "force",
                    f"the pair of grains {lo[e]}, {hi[e]} carries a force {force[e]:.6g} but is "
                    f"{-overlap[e]:.3g} mean diameters apart (tolerance {band:.3g}): the force "
                    "dump does not belong to this atom file")
    gg = geo.j >= 0
    gkey = geo.i[gg] * base.n_grains + geo.j[gg]
    in_dump = np.isin(gkey, key)
    missing = ~in_dump & (geo.overlap[gg] > band)
    if missing.any():
        m = int(np.argmax(missing))
        raise _fail(dump_path, None, "entries",
                    f"grains {geo.i[gg][m]} and {geo.j[gg][m]} overlap by "
                    f"{geo.overlap[gg][m]:.3g} mean diameters (tolerance {band:.3g}) but the "
                    "force dump lists no force between them")
    common = np.isin(key, gkey)
    marginal = int((~common).sum() + (~in_dump).sum())
    mismatch = float("nan")
    repulsive = common & (force > 0)
    if math.isfinite(k) and repulsive.any():
        mismatch = float(np.max(np.abs(force[repulsive] - k * overlap[repulsive])))
    floor = ~gg
    normal = v / dist[:, None]
    contacts = PackingContacts(
        i=np.concatenate([lo, geo.i[floor]]).astype(np.int64),
        j=np.concatenate([hi, geo.j[floor]]).astype(np.int64),
        force=np.concatenate([force, geo.force[floor]]),
        overlap=np.concatenate([overlap, geo.overlap[floor]]),
        normal=np.concatenate([normal, geo.normal[floor]]).reshape(-1, 2))
    check = ContactCrossCheck(dump_pairs=len(key), geometric_pairs=int(gg.sum()),
                              common=int(common.sum()), marginal=marginal,
                              max_force_mismatch=mismatch)
    return contacts, check


# ----------------------------------------------------------------------------- LAMMPS dump

_X = (("x", "xu", "xs", "xsu"), ("y", "yu", "ys", "ysu"))


class _Lines:
    """Line reader that remembers line numbers and names the field at EOF."""

    def __init__(self, path):
        self.path = path
        with open(path) as fh:
            self.lines = fh.read().splitlines()
        self.pos = 0

    def next(self, field: str) -> tuple[int, str]:
        if self.pos >= len(self.lines):
            raise _fail(self.path, len(self.lines) + 1, field,
                        "the file ends here (truncated)")
        self.pos += 1
        return self.pos, self.lines[self.pos - 1]

    def expect(self, header: str) -> tuple[int, str]:
        no, line = self.next(header)
        if not line.startswith(f"ITEM: {header}"):
            raise _fail(self.path, no, header, f"expected 'ITEM: {header}', got {line.strip()!r}")
        return no, line

    def done(self) -> bool:
        while self.pos < len(self.lines) and not self.lines[self.pos].strip():
            self.pos += 1
        return self.pos >= len(self.lines)


def _read_box(src: _Lines):
    no, line = src.expect("BOX BOUNDS")
    flags = line.split()[3:]
    if flags[:3] and flags[0] in ("xy", "abc"):
        raise _fail(src.path, no, "BOX BOUNDS", "triclinic boxes are not supported")
    if len(flags) != 3 or any(len(f) != 2 or set(f) - set("pfsm") for f in flags):
        raise _fail(src.path, no, "BOX BOUNDS",
                    f"expected three boundary flags like 'pp fm pp', got {' '.join(flags)!r}")
    bounds = []
    for axis in "xyz":
        no, line = src.next(f"BOX BOUNDS {axis}")
        parts = line.split()
        if len(parts) != 2:
            raise _fail(src.path, no, f"BOX BOUNDS {axis}",
                        f"expected '{axis}lo {axis}hi', got {line.strip()!r}")
        bounds.append((_to_float(parts[0], src.path, no, f"{axis}lo"),
                       _to_float(parts[1], src.path, no, f"{axis}hi")))
    return flags, bounds, no


def _read_dump_frames(path, kind: Literal["ATOMS", "ENTRIES"]):
    src = _Lines(path)
    count_item = "NUMBER OF ATOMS" if kind == "ATOMS" else "NUMBER OF ENTRIES"
    frames = []
    while not src.done():
        src.expect("TIMESTEP")
        no, line = src.next("TIMESTEP")
        timestep = _to_int(line.strip(), path, no, "TIMESTEP")
        src.expect(count_item)
        no, line = src.next(count_item)
        count = _to_int(line.strip(), path, no, count_item)
        if count < 0:
            raise _fail(path, no, count_item, f"must be >= 0, got {count}")
        flags, bounds, _ = _read_box(src)
        no, line = src.expect(kind)
        columns = line.split()[2:]
        if not columns:
            raise _fail(path, no, kind, "no column names")
        first = src.pos + 1
        rows = src.lines[src.pos:src.pos + count]
        if len(rows) < count:
            raise _fail(path, len(src.lines) + 1, kind,
                        f"the file ends after {len(rows)} of {count} rows (truncated)")
        src.pos += count
        frames.append(dict(timestep=timestep, flags=flags, bounds=bounds, columns=columns,
                           rows=rows, first=first, header_line=no))
    if not frames:
        raise _fail(path, 1, "TIMESTEP", "empty file")
    return frames


def _table(path, frame, required_any, kind: str = "ATOMS"):
    cols = frame["columns"]
    rows = frame["rows"]
    ncol = len(cols)
    tokens = list(map(str.split, rows))
    try:  # one 2-D array when every row has ncol values (a ragged table raises)
        grid = np.array(tokens, dtype=str).reshape(len(rows), ncol)
    except ValueError:
        grid = None
    if grid is None or (len(rows) and grid.shape[1] != ncol):
        for r, parts in enumerate(tokens):
            if len(parts) != ncol:
                raise _fail(path, frame["first"] + r, cols[min(len(parts), ncol - 1)],
                            f"expected {ncol} values ({' '.join(cols)}), got {len(parts)}")
    table = {}
    for c, name in enumerate(cols):
        col = grid[:, c].tolist() if len(rows) else []
        try:
            values = np.array(col, dtype=float)
        except ValueError:
            for r, tok in enumerate(col):
                _to_float(tok, path, frame["first"] + r, name)
            raise
        bad = ~np.isfinite(values)
        if bad.any():
            r = int(np.argmax(bad))
            raise _fail(path, frame["first"] + r, name, f"expected a finite number, got {col[r]!r}")
        table[name] = (values, col)
    for options in required_any:
        if not any(o in table for o in options):
            raise _fail(path, frame["header_line"], kind,
                        f"needs a column {' or '.join(options)}; has {' '.join(cols)}")
    return table


#: Roles a ``dump local`` column can play (``forces_columns`` / ``--forces-columns``).
PAIR_ROLES = ("id1", "id2", "force", "fx", "fy", "fz", "skip")

#: LIGGGHTS ``compute pair/gran/local``: the keywords' column counts, in the order LIGGGHTS
#: writes them whatever order they are given in (its manual); the default set is
#: ``pos vel id force torque history contactArea`` (history's count depends on the pair
#: style, so only the columns up to ``force`` are located, and nothing after them is read).
LIGGGHTS_KEYWORDS = (("pos", 6), ("vel", 6), ("id", 3), ("force", 3), ("force_normal", 3),
                     ("force_tangential", 3), ("torque", 3))
LIGGGHTS_DEFAULT = ("pos", "vel", "id", "force", "torque")


def _liggghts_roles(spec: str) -> list[str]:
    """Column roles of a LIGGGHTS ``compute pair/gran/local`` with the given keywords."""
    _, _, kws = spec.partition(":")
    given = [k for k in kws.split(",") if k] or list(LIGGGHTS_DEFAULT)
    known = dict(LIGGGHTS_KEYWORDS)
    bad = [k for k in given if k not in known]
    if bad:
        raise ValueError(f"forces_columns {spec!r}: LIGGGHTS keywords are "
                         f"{', '.join(known)} (those up to the force), got {', '.join(bad)}")
    if "id" not in given or not ({"force", "force_normal"} & set(given)):
        raise ValueError(f"forces_columns {spec!r}: the compute must output id and force "
                         "(or force_normal)")
    # the normal component when given (exactly the central force), else the total force
    use = "force_normal" if "force_normal" in given else "force"
    roles: list[str] = []
    for kw, count in LIGGGHTS_KEYWORDS:
        if kw not in given:
            continue
        if kw == "id":
            roles += ["id1", "id2", "skip"]  # the third is the periodic flag
        elif kw == use:
            roles += ["fx", "fy", "fz"]
        else:
            roles += ["skip"] * count
    return roles


def _pair_roles(path, frame, columns):
    """The role of each column of a pair dump frame (module docstring, Pair dumps)."""
    cols = frame["columns"]
    if columns is not None:
        spec = str(columns).strip()
        if spec.lower().startswith("liggghts"):
            roles = _liggghts_roles(spec)
            if len(roles) > len(cols):
                raise _fail(path, frame["header_line"], "ENTRIES",
                            f"forces_columns {spec!r} needs at least {len(roles)} columns, the "
                            f"dump has {len(cols)}")
            return roles + ["skip"] * (len(cols) - len(roles))
        roles = [r.strip() for r in spec.split(",")]
        bad = [r for r in roles if r not in PAIR_ROLES]
        if bad:
            raise ValueError(f"forces_columns: roles are {', '.join(PAIR_ROLES)} (one per "
                             f"column, comma-separated) or liggghts[:KEYWORDS], got "
                             f"{', '.join(map(repr, bad))}")
        if len(roles) > len(cols):
            raise _fail(path, frame["header_line"], "ENTRIES",
                        f"forces_columns names {len(roles)} columns, the dump has {len(cols)}")
        return roles + ["skip"] * (len(cols) - len(roles))
    # named columns (dump_modify colname, or compute property/local's own names)
    alias = {"id1": "id1", "patom1": "id1", "id2": "id2", "patom2": "id2", "force": "force",
             "fn": "force", "fx": "fx", "fy": "fy", "fz": "fz"}
    named = [alias.get(c, "skip") for c in cols]
    if "id1" in named and "id2" in named:
        return named
    # unnamed: LAMMPS' own c_ID[k] / c_ID names, positional after an optional 'index'
    lead = 1 if cols and cols[0] == "index" else 0
    body = len(cols) - lead
    layouts = {3: ["id1", "id2", "force"], 4: ["id1", "id2", "fx", "fy"],
               5: ["id1", "id2", "fx", "fy", "fz"]}
    if body not in layouts:
        raise _fail(path, frame["header_line"], "ENTRIES",
                    "cannot tell which columns are the ids and the force: unnamed columns must "
                    "be 'id1 id2 force', 'id1 id2 fx fy' or 'id1 id2 fx fy fz' (after an "
                    f"optional index); got {len(cols)} ({' '.join(cols)}); name them with "
                    "forces_columns (isostat analyze --forces-columns id1,id2,force,... or "
                    "liggghts[:KEYWORDS] for compute pair/gran/local)")
    return ["skip"] * lead + layouts[body]


def _read_pair_dump(path, timestep, columns=None):
    """Ids, signed scalar force or force vector, and line numbers of a pair dump's frame.

    Returns ``(id1, id2, force, vector, path, lines)``: ``force`` is the signed normal
    force when the dump gives a scalar (LAMMPS' ``pair/local force``: > 0 repulsive,
    < 0 attractive) and None otherwise; ``vector`` (m, 2) the force on atom ``id1``
    when the dump gives components (projected on the branch by the caller).
    """
    frames = _read_dump_frames(path, "ENTRIES")
    match = [f for f in frames if f["timestep"] == timestep]
    if not match:
        raise _fail(path, frames[-1]["header_line"], "TIMESTEP",
                    f"no frame at time step {timestep} (the atom dump's frame); has "
                    f"{', '.join(str(f['timestep']) for f in frames)}")
    frame = match[-1]
    cols = frame["columns"]
    roles = _pair_roles(path, frame, columns)
    for need in ("id1", "id2"):
        if roles.count(need) != 1:
            raise _fail(path, frame["header_line"], "ENTRIES",
                        f"needs exactly one {need} column; roles {','.join(roles)}")
    has_scalar = "force" in roles
    has_vec = "fx" in roles and "fy" in roles
    if not (has_scalar or has_vec):
        raise _fail(path, frame["header_line"], "ENTRIES",
                    f"needs a column force (fn) or fx fy; has {' '.join(cols)}")
    table = _table(path, frame, [], "ENTRIES")
    col = {r: table[cols[c]][0] for c, r in enumerate(roles) if r != "skip"}
    a, b = col["id1"], col["id2"]
    for arr, name in ((a, "id1"), (b, "id2")):
        frac = arr != np.round(arr)
        if frac.any():
            r = int(np.argmax(frac))
            raise _fail(path, frame["first"] + r, name, f"atom ids are integers, got {arr[r]}")
    f = col["force"] if has_scalar else None
    vec = None if has_scalar else np.column_stack([col["fx"], col["fy"]])
    if columns is None and "fz" in col and len(a):
        # unnamed 'id1 id2 fx fy fz' in 2D has fz = 0; anything else (e.g. 'force fx fy')
        # is another layout, which must be named rather than guessed
        scale = float(np.max(np.abs(vec))) if vec.size else 0.0
        if float(np.max(np.abs(col["fz"]))) > 1e-6 * max(scale, np.finfo(float).tiny):
            raise _fail(path, frame["header_line"], "ENTRIES",
                        "read as 'id1 id2 fx fy fz' by position, but the fifth column is not "
                        "0 as fz is in 2D: another layout (e.g. 'id1 id2 force fx fy'); name the "
                        "columns with forces_columns (isostat analyze --forces-columns "
                        "id1,id2,force,skip,skip)")
    lines = frame["first"] + np.arange(len(a))
    return a.astype(np.int64), b.astype(np.int64), f, vec, str(path), lines


def read_lammps_dump(path, *, forces=None, frame: int = -1, stiffness: float | None = None,
                     gravity: float = 1.0, floor: float | None = None,
                     force_tol: float = DEFAULT_FORCE_TOL,
                     overlap_tol: float = DEFAULT_OVERLAP_TOL,
                     contact_tol: float | None = None,
                     forces_columns: str | None = None) -> PackingFile:
    """Read one frame of a LAMMPS ``dump custom`` file of a 2D disk packing.

    Parameters
    ----------
    path : str or path-like
        The atom dump: ``ITEM: ATOMS`` with ``id``, ``x`` (or ``xu``/``xs``),
        ``y``, and ``radius`` or ``diameter``; optional ``mass`` (weights;
        default ``∝ r^2``) and ``fx fy`` (per-atom forces, used for the
        residual when ``stiffness`` is unknown).
    forces : str or path-like, optional
        A ``dump local`` of ``compute pair/local`` (with ``compute
        property/local patom1 patom2``) at the same time step: columns named
        ``id1 id2 force`` (``dump_modify colname``), or unnamed in the order
        ``id1 id2 force`` / ``id1 id2 fx fy [fz]`` (LAMMPS' own names such as
        ``c_1[1] c_1[2] c_2[1]``, and a leading ``index``, are read so), or
        LIGGGHTS' ``compute pair/gran/local`` with ``forces_columns``; see the
        module's Pair dumps.
    forces_columns : str, optional
        The role of each column of ``forces`` when it cannot be inferred:
        comma-separated ``id1,id2,force,fx,fy,fz,skip`` (trailing columns are
        skipped), or ``liggghts`` (the default ``pair/gran/local`` output) /
        ``liggghts:pos,id,force`` (the keywords the compute was given).
    frame : int
        Which frame (Python index; default the last).
    stiffness : float, optional
        Contact stiffness ``k`` in isostat units (mean weight per mean
        diameter).  Without it, and with a force dump, ``k`` is the median of
        force / overlap over the deep contacts; otherwise NaN.
    gravity : float
        ``g`` in the file's units: weights are ``mass × g`` (forces are
        divided by the mean weight).
    floor : float, optional
        Height of the rigid floor in the file's units (default: the lower
        ``y`` bound when fixed).
    force_tol : float
        Tolerance for ``converged`` (units of the mean weight).
    overlap_tol : float
        Extra contact tolerance in mean diameters (see the module's Conventions).
    contact_tol : float, optional
        The contact threshold itself (mean diameters), replacing the one inferred
        from the printed digits (a :class:`ResolutionWarning` says when it is below
        them).  Without it, a file whose overlaps are mostly below the inferred
        threshold is refused, and one with a few such pairs warned about.

    Returns
    -------
    PackingFile

    Raises
    ------
    ValueError
        Malformed, truncated or inconsistent files, with the line and field.
    """
    check_input_file(path, "path")
    if forces is not None:
        check_input_file(forces, "forces")
    frames = _read_dump_frames(path, "ATOMS")
    try:
        fr = frames[frame]
    except IndexError:
        raise ValueError(f"frame must index the {len(frames)} frames of {path}, got {frame}") from None
    flags, bounds = fr["flags"], fr["bounds"]
    box_line = fr["header_line"] - 4
    if flags[0] != "pp":
        raise _fail(path, box_line, "BOX BOUNDS",
                    f"x must be periodic ('pp'): isostat's packings have periodic sides, "
                    f"got {flags[0]!r} (side walls are not supported)")
    table = _table(path, fr, [("id",), _X[0], _X[1], ("radius", "diameter")])
    (xlo, xhi), (ylo, yhi) = bounds[0], bounds[1]
    coords, tokens = [], []
    for axis, names, lo, hi in ((0, _X[0], xlo, xhi), (1, _X[1], ylo, yhi)):
        name = next(nm for nm in names if nm in table)
        v, tok = table[name]
        tokens += tok
        if name.endswith("s") or name.endswith("su"):
            v = lo + v * (hi - lo)
        coords.append(v)
    if "radius" in table:
        radii, rtok = table["radius"]
    else:
        radii, rtok = 0.5 * table["diameter"][0], table["diameter"][1]
    ids = table["id"][0]
    if np.any(ids != np.round(ids)):
        r = int(np.argmax(ids != np.round(ids)))
        raise _fail(path, fr["first"] + r, "id", f"atom ids are integers, got {ids[r]}")
    if floor is None:
        if flags[1][0] not in "fm":
            raise _fail(path, box_line, "BOX BOUNDS",
                        f"the lower y bound is {flags[1]!r}, not fixed ('f' or 'm'): pass floor=")
        floor = ylo
    g = _check_positive("gravity", gravity)
    weights = table["mass"][0] * g if "mass" in table else radii**2
    atom_forces = None
    if "fx" in table and "fy" in table:
        atom_forces = np.column_stack([table["fx"][0], table["fy"][0]])
    pair_dump = None
    if forces is not None:
        pair_dump = _read_pair_dump(forces, fr["timestep"], forces_columns)
    return _assemble(path, "lammps-dump", x=coords[0], y=coords[1], radii=radii,
                     weights=weights, ids=ids.astype(np.int64), xlo=xlo, xhi=xhi, floor=floor,
                     stiffness=stiffness, force_tol=force_tol, overlap_tol=overlap_tol,
                     resolution=_resolution(tokens + rtok), timestep=fr["timestep"],
                     atom_forces=atom_forces, pair_dump=pair_dump, contact_tol=contact_tol)


def _check_positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


# ----------------------------------------------------------------------------- LAMMPS data

def read_lammps_data(path, *, stiffness: float | None = None, gravity: float = 1.0,
                     floor: float | None = None, force_tol: float | None = None,
                     overlap_tol: float = DEFAULT_OVERLAP_TOL,
                     contact_tol: float | None = None, protocol: str | None = None,
                     pressure: float | None = None, contact: str | None = None,
                     pressure_tol: float | None = None) -> PackingFile:
    """Read a LAMMPS data file (``atom_style sphere``) of a 2D disk packing.

    The ``Atoms`` section has ``id type diameter density x y z [ix iy iz]``;
    masses are ``density × 4/3 π r^3`` — LAMMPS' convention for
    ``atom_style sphere`` in ``read_data``/``write_data``, in 2D too (only
    the mass ratios matter here).  Data files
    carry no boundary flags: periodic ``x`` and the floor at ``ylo`` are
    assumed unless ``floor`` is given.  Parameters as :func:`read_lammps_dump`.
    """
    check_input_file(path, "path")
    with open(path) as fh:
        lines = fh.read().splitlines()
    n_atoms = None
    box = {}
    k = 1
    # header: after the title line, until the first section keyword
    sections = ("Atoms", "Velocities", "Masses", "Bonds", "Angles", "Dihedrals", "Impropers",
                "Ellipsoids", "Lines", "Triangles", "Bodies", "Pair Coeffs", "PairIJ Coeffs")
    while k < len(lines):
        text = lines[k].split("#")[0].strip()
        if any(text.startswith(s) for s in sections):
            break
        parts = text.split()
        if len(parts) == 2 and parts[1] == "atoms":
            n_atoms = _to_int(parts[0], path, k + 1, "atoms")
        elif len(parts) == 4 and parts[2].endswith("lo") and parts[3].endswith("hi"):
            axis = parts[2][0]
            box[axis] = (_to_float(parts[0], path, k + 1, parts[2]),
                         _to_float(parts[1], path, k + 1, parts[3]))
        elif len(parts) >= 3 and parts[-3:] == ["xy", "xz", "yz"]:
            raise _fail(path, k + 1, "xy xz yz", "triclinic boxes are not supported")
        k += 1
    if n_atoms is None:
        raise _fail(path, None, "atoms", "no 'N atoms' line in the header")
    for axis in "xy":
        if axis not in box:
            raise _fail(path, None, f"{axis}lo {axis}hi", "missing from the header")
    start = None
    while k < len(lines):
        text = lines[k].strip()
        if text.startswith("Atoms"):
            style = text.split("#")[1].strip() if "#" in text else "sphere"
            if style != "sphere":
                raise _fail(path, k + 1, "Atoms", f"atom_style must be sphere, got {style!r}")
            start = k + 1
            break
        k += 1
    if start is None:
        raise _fail(path, None, "Atoms", "no Atoms section")
    # skip the blank line after the section keyword
    while start < len(lines) and not lines[start].strip():
        start += 1
    rows = []
    r = start
    while len(rows) < n_atoms:
        if r >= len(lines):
            raise _fail(path, len(lines) + 1, "Atoms",
                        f"the file ends after {len(rows)} of {n_atoms} atoms (truncated)")
        text = lines[r].split("#")[0].strip()
        if not text:
            raise _fail(path, r + 1, "Atoms",
                        f"the section ends after {len(rows)} of {n_atoms} atoms")
        parts = text.split()
        if len(parts) not in (7, 10):
            raise _fail(path, r + 1, "Atoms", "expected 'id type diameter density x y z "
                        f"[ix iy iz]' (7 or 10 values), got {len(parts)}")
        rows.append((r + 1, parts))
        r += 1
    names = ("id", "type", "diameter", "density", "x", "y", "z")
    cols = {nm: [] for nm in names}
    for no, parts in rows:
        for c, nm in enumerate(names):
            cols[nm].append(parts[c])
        _to_int(parts[0], path, no, "id")
    values = {}
    for nm in names:
        arr = np.empty(n_atoms)
        for idx, tok in enumerate(cols[nm]):
            arr[idx] = _to_float(tok, path, rows[idx][0], nm)
        values[nm] = arr
    radii = 0.5 * values["diameter"]
    bad = radii <= 0
    if bad.any():
        i = int(np.argmax(bad))
        raise _fail(path, rows[i][0], "diameter", f"must be > 0, got {cols['diameter'][i]}")
    bad = values["density"] <= 0
    if bad.any():
        i = int(np.argmax(bad))
        raise _fail(path, rows[i][0], "density", f"must be > 0, got {cols['density'][i]}")
    g = _check_positive("gravity", gravity)
    weights = values["density"] * (4.0 / 3.0) * math.pi * radii**3 * g
    meta = _formats.read_metadata_comments(path, lines)
    return _finish(path, "lammps-data", meta=meta, x=values["x"], y=values["y"], radii=radii,
                   masses=weights, ids=values["id"].astype(np.int64),
                   box=(box["x"], box["y"]),
                   resolution=_resolution(cols["x"] + cols["y"] + cols["diameter"]),
                   default_protocol="gravity", protocol=protocol, stiffness=stiffness,
                   force_tol=force_tol, floor=floor, overlap_tol=overlap_tol,
                   contact_tol=contact_tol, pressure=pressure, contact=contact,
                   pressure_tol=pressure_tol)


# ----------------------------------------------------------------------------- plain format

def read_plain(path, *, format: Literal["auto", "csv", "npz"] = "auto",
               stiffness: float | None = None, force_tol: float | None = None,
               overlap_tol: float = DEFAULT_OVERLAP_TOL,
               contact_tol: float | None = None, protocol: str | None = None,
               pressure: float | None = None, contact: str | None = None,
               pressure_tol: float | None = None) -> PackingFile:
    """Read the plain CSV or NPZ format (see the module docstring).

    ``stiffness``, ``force_tol`` (and for isotropic packings ``pressure``, ``contact``,
    ``pressure_tol``) override the file's values.
    """
    check_input_file(path, "path")
    fmt = detect_format(path) if format == "auto" else format
    if fmt == "npz":
        meta, x, y, radii, weights, resolution = _read_npz(path)
    elif fmt == "csv":
        meta, x, y, radii, weights, resolution = _read_csv(path)
    else:
        raise ValueError(f"format must be one of auto, csv, npz, got {format!r}")
    box = meta.pop("box")
    periodic = meta.pop("periodic")
    line = meta.pop("_line_periodic", None)
    if not periodic[0]:
        raise _fail(path, line, "periodic",
                    "x must be periodic: isostat's packings have periodic sides")
    proto = protocol or meta.get("protocol") or ("isotropic" if periodic[1] else "gravity")
    if periodic[1] != (proto == "isotropic"):
        raise _fail(path, line, "periodic",
                    "y must not be periodic: the packing rests on a floor" if periodic[1] else
                    "y must be periodic in an isotropic packing (periodic = x y)")
    if proto == "gravity" and "floor" not in meta:
        raise _fail(path, None, "floor", "missing: a gravity pile states its floor")
    return _finish(path, fmt, meta=meta, x=x, y=y, radii=radii, masses=weights,
                   ids=np.arange(1, len(x) + 1), box=box, resolution=resolution,
                   default_protocol="gravity", protocol=proto, stiffness=stiffness,
                   force_tol=force_tol, floor=None, overlap_tol=overlap_tol,
                   contact_tol=contact_tol, pressure=pressure, contact=contact,
                   pressure_tol=pressure_tol)


def read_extxyz(path, **options) -> PackingFile:
    """Read the last frame of an extended XYZ file (:mod:`isostat.packing.formats`).

    ``pos`` and ``radius`` (or ``diameter``) columns and a ``Lattice`` are required; ``mass``
    is optional (default ``∝ r^2``).  Options as :func:`read_packing`.
    """
    check_input_file(path, "path")
    meta, x, y, radii, masses, box, pbc, tokens = _formats.read_extxyz_columns(path)
    default = "isotropic" if pbc is not None and pbc[1] else "gravity"
    if pbc is not None and not pbc[0]:
        raise _fail(path, 2, "pbc", "x must be periodic: isostat's packings have periodic sides")
    return _finish(path, "xyz", meta=meta, x=x, y=y, radii=radii, masses=masses,
                   ids=np.arange(1, len(x) + 1), box=box, resolution=_resolution(tokens),
                   default_protocol=default, **options)


def read_gsd(path, **options) -> PackingFile:
    """Read the last frame of a GSD file (HOOMD-blue; :mod:`isostat.packing.formats`).

    Needs the ``gsd`` package.  Options as :func:`read_packing`; a foreign file's gravity
    floor defaults to the box's lower ``y`` bound ``-Ly/2``.
    """
    check_input_file(path, "path")
    meta, x, y, radii, masses, box, resolution = _formats.read_gsd_columns(path)
    return _finish(path, "gsd", meta=meta, x=x, y=y, radii=radii, masses=masses,
                   ids=np.arange(1, len(x) + 1), box=box, resolution=resolution,
                   default_protocol="isotropic", **options)


def _finish(path, fmt, *, meta, x, y, radii, masses, ids, box, resolution, default_protocol,
            protocol=None, stiffness=None, force_tol=None, floor=None,
            overlap_tol=DEFAULT_OVERLAP_TOL, contact_tol=None, pressure=None, contact=None,
            pressure_tol=None) -> PackingFile:
    """The options, else the file's metadata, else the defaults: one packing of either
    protocol."""
    proto = protocol or meta.get("protocol") or default_protocol
    if proto not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {proto!r}")
    if proto == "isotropic":
        for name, value, flag in (("stiffness", stiffness, "--stiffness"),
                                  ("floor", floor, "--floor")):
            if value is not None:
                raise ValueError(f"{path}: {name}= ({flag}) applies to gravity piles; an "
                                 "isotropic packing is read in units of its contact stiffness")
        return _assemble_isotropic(path, fmt, meta=meta, x=x, y=y, radii=radii, masses=masses,
                                   ids=ids, box=box, resolution=resolution,
                                   force_tol=force_tol, overlap_tol=overlap_tol,
                                   contact_tol=contact_tol, pressure=pressure, contact=contact,
                                   pressure_tol=pressure_tol)
    for name, value, flag in (("pressure", pressure, "--pressure"),
                              ("contact", contact, "--contact"),
                              ("pressure_tol", pressure_tol, "--pressure-tol")):
        if value is not None:
            raise ValueError(f"{path}: {name}= ({flag}) applies to isotropic packings "
                             "(--protocol isotropic); this one is a gravity pile")
    k = meta.get("stiffness") if stiffness is None else stiffness
    tol = meta.get("force_tol", DEFAULT_FORCE_TOL) if force_tol is None else force_tol
    fl = meta.get("floor", box[1][0]) if floor is None else floor
    weights = radii**2 if masses is None else masses
    return _assemble(path, fmt, x=x, y=y, radii=radii, weights=weights, ids=ids,
                     xlo=box[0][0], xhi=box[0][1], floor=fl, stiffness=k, force_tol=tol,
                     overlap_tol=overlap_tol, resolution=resolution, timestep=None,
                     contact_tol=contact_tol)


def _assemble_isotropic(path, fmt, *, meta, x, y, radii, masses, ids, box, resolution,
                        force_tol, overlap_tol, contact_tol, pressure, contact,
                        pressure_tol) -> PackingFile:
    """An :class:`~isostat.packing.isotropic.IsotropicPacking` from a file's columns: square
    periodic box, lengths in mean diameters, forces and pressure in units of the stiffness;
    residual and internal pressure evaluated afresh."""
    n = len(x)
    if n < 2:
        raise _fail(path, None, "atoms", f"a packing needs at least 2 grains, got {n}")
    ids = np.asarray(ids)
    for field, values in (("x", x), ("y", y), ("radius", radii)):
        _check_finite(path, field, np.asarray(values, dtype=float), ids)
    if np.any(radii <= 0):
        bad = int(np.argmax(radii <= 0))
        raise _fail(path, None, "radius", f"must be > 0, got {radii[bad]} for atom id {ids[bad]}")
    if masses is not None and np.any(~(masses > 0)):
        bad = int(np.argmax(~(masses > 0)))
        raise _fail(path, None, "mass", f"must be > 0, got {masses[bad]} for atom id {ids[bad]}")
    (xlo, xhi), (ylo, yhi) = box
    for field, value in (("xlo", xlo), ("xhi", xhi), ("ylo", ylo), ("yhi", yhi)):
        if not math.isfinite(value):
            raise _fail(path, None, "box", f"{field} must be finite, got {value}")
    lx, ly = xhi - xlo, yhi - ylo
    if not (lx > 0 and ly > 0):
        raise _fail(path, None, "box", f"the box [{xlo}, {xhi}] x [{ylo}, {yhi}] is empty")
    if abs(lx - ly) > 1e-12 * max(lx, ly):
        raise _fail(path, None, "box", f"an isotropic packing is in a square periodic box, "
                    f"got {lx:.17g} x {ly:.17g} (a pile on a floor? --protocol gravity)")
    diam = 2.0 * radii
    L = _unit(diam)
    side = lx / L
    extent = MAX_EXTENT_PER_GRAIN * max(n, 10)
    if not side <= extent:
        raise _fail(path, None, "box", f"the box side is {side:.6g} mean diameters, more than "
                    f"{MAX_EXTENT_PER_GRAIN:g} per grain ({extent:.6g}): not this packing's box")
    if not side >= 2.0 * (diam.max() / L + SKIN):
        raise _fail(path, None, "box", f"the box side ({side:.6g} mean diameters) must be at "
                    f"least 2 (d_max + {SKIN}) for the minimum image to be unique")
    pos = np.column_stack([np.mod((x - xlo) / L, side), np.mod((y - ylo) / L, side)])
    pos[pos >= side] = 0.0
    d = diam / L
    _check_coincident(path, pos, d, side, ids)
    try:
        law = contact if contact is not None else meta.get("contact")
        if law is None:
            raise ValueError("the contact law is unknown (the file states none): pass "
                             "contact= (isostat analyze --contact harmonic|hertz)")
        if law not in _iso.CONTACT_LAWS:
            raise ValueError(f"contact must be one of {', '.join(_iso.CONTACT_LAWS)}, got "
                             f"{law!r} (isostat analyze --contact)")
        p = pressure if pressure is not None else meta.get("pressure")
        if p is None:
            raise ValueError("the target pressure is unknown (the file states none): pass "
                             "pressure= (isostat analyze --pressure P, units of the contact "
                             "stiffness)")
        p = _check_option("pressure", p, minimum=0.0, strict=True, option="--pressure")
        ft = force_tol if force_tol is not None else meta.get("force_tol",
                                                              _iso.DEFAULT_FORCE_TOL)
        ft = _check_option("force_tol", ft, minimum=0.0, strict=True, option="--tol")
        pt = pressure_tol if pressure_tol is not None else meta.get("pressure_tol",
                                                                    _iso.DEFAULT_PRESSURE_TOL)
        pt = _check_option("pressure_tol", pt, minimum=0.0, strict=True,
                           option="--pressure-tol")
        for name, value in (("overlap_tol", overlap_tol), ("contact_tol", contact_tol)):
            _check_option(name, value, minimum=0.0, option="--" + name.replace("_", "-"))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    m = d**2 if masses is None else np.asarray(masses, dtype=float)
    m = m / np.mean(m)
    sizes = np.unique(d)
    mixture = meta.get("mixture", "bidisperse" if len(sizes) == 2 else "polydisperse")
    for arr in (pos, d, m):
        arr.setflags(write=False)
    base = _iso.IsotropicPacking(
        positions=pos, diameters=d, masses=m, box=float(side), pressure=float(p),
        internal_pressure=float("nan"), contact=law, mixture=mixture,
        polydispersity=float(np.std(d) / np.mean(d)), seed=0, force_tol=float(ft),
        pressure_tol=float(pt), max_force_residual=float("nan"), converged=False, steps=0,
        enthalpy=float("nan"), uphill_rejections=0, reason="", pressures=(float(p),))
    forces, pint = _iso.isotropic_forces(base)
    fmax = float(np.max(np.hypot(forces[:, 0], forces[:, 1])))
    conv = bool(fmax <= ft * p and abs(pint - p) <= pt * p)
    reason = "" if conv else (f"force residual {fmax:.3g} (tolerance {ft * p:.3g}) or pressure "
                              f"residual {abs(pint - p) / p:.3g} (tolerance {pt:.3g}) of the "
                              "state read from the file")
    pack = replace(base, internal_pressure=float(pint), max_force_residual=fmax, converged=conv,
                   reason=reason)
    printed = POSITION_RESOLUTION_FACTOR * resolution / L
    tol = max(float(overlap_tol), printed) if contact_tol is None else float(contact_tol)
    geo = _iso.find_isotropic_contacts(pack)
    _check_resolution(path, geo.overlap, tol, printed, resolution / L, contact_tol)
    contacts = _subset(geo, geo.overlap > tol)
    return PackingFile(packing=pack, contacts=contacts, path=str(path), format=fmt,
                       overlap_tol=tol, contacts_source="geometry", cross_check=None,
                       residual_source="geometry", timestep=None, length_unit=L,
                       ids=np.asarray(ids, dtype=np.int64))


def _npz_header(path, zf, name):
    """Shape and dtype of member ``name`` from the zip directory and its .npy header."""
    info = zf.getinfo(name + ".npy")
    try:
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read = {(1, 0): np.lib.format.read_array_header_1_0,
                    (2, 0): np.lib.format.read_array_header_2_0}.get(version)
            if read is None:
                raise ValueError(f"unsupported .npy format version {version}")
            shape, _, dtype = read(fh)
            header_bytes = fh.tell() if fh.seekable() else 128
    except Exception as exc:  # noqa: BLE001 - a bad magic, a bad header, a corrupt stream
        raise _fail(path, None, name, f"not a readable .npy array ({exc})") from None
    if dtype.hasobject or dtype.kind not in "biuf" or dtype.fields is not None:
        raise _fail(path, None, name, f"expected a real number array, got dtype {dtype}")
    return info, shape, dtype, header_bytes


def _npz_array(path, zf, name, shape, dtype, info, header_bytes, limit):
    """Read one member after checking its declared sizes against ``limit`` bytes."""
    nbytes = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    if nbytes > limit or info.file_size > limit + header_bytes + 4096:
        raise _fail(path, None, name, f"declares {max(nbytes, info.file_size)} bytes "
                    f"(shape {shape}, dtype {dtype}, {info.file_size} bytes uncompressed), more "
                    f"than the limit of {limit} bytes for this packing: refused before "
                    "decompressing")
    try:
        with zf.open(info) as fh:
            arr = np.lib.format.read_array(fh, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - truncated or corrupt data (zlib, CRC, EOF)
        raise _fail(path, None, name, f"cannot be read ({exc})") from None
    return np.asarray(arr, dtype=float)


def _read_npz(path):
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise _fail(path, None, "npz", f"not a readable NumPy archive ({exc})") from None
    with zf:
        keys = {nm[:-4] for nm in zf.namelist() if nm.endswith(".npy")}
        for need in ("positions", "radii", "box"):
            if need not in keys:
                raise _fail(path, None, need, f"missing (has {', '.join(sorted(keys))})")
        heads = {nm: _npz_header(path, zf, nm) for nm in keys
                 if nm in ("positions", "radii", "box", "floor", "weights", "periodic",
                           "stiffness", "force_tol", "format_version", "pressure",
                           "pressure_tol")}
        text = None
        if "metadata" in keys:  # protocol, contact law, mixture: JSON text as uint8
            info = zf.getinfo("metadata.npy")
            if info.file_size > NPZ_METADATA_BYTES:
                raise _fail(path, None, "metadata", f"declares {info.file_size} bytes, more "
                            f"than the limit of {NPZ_METADATA_BYTES}")
            try:
                with zf.open(info) as fh:
                    raw = np.lib.format.read_array(fh, allow_pickle=False)
                text = json.loads(bytes(np.asarray(raw, dtype=np.uint8)))
            except Exception as exc:  # noqa: BLE001 - not an array, not uint8 JSON
                raise _fail(path, None, "metadata", f"not JSON text as uint8 ({exc})") from None
            if not isinstance(text, dict) or set(text) - {"protocol", "contact", "mixture"}:
                raise _fail(path, None, "metadata", "expected a JSON object with keys "
                            "protocol, contact, mixture")
        info, shape, dtype, hb = heads["positions"]
        if len(shape) != 2 or shape[1] != 2:
            raise _fail(path, None, "positions", f"expected shape (n, 2), got {shape}")
        n = shape[0]
        if n > MAX_NPZ_GRAINS:
            raise _fail(path, None, "positions", f"declares {n} grains, more than the limit "
                        f"of {MAX_NPZ_GRAINS}: refused before decompressing")
        per_grain = {"positions": 2, "radii": 1, "weights": 1}
        want = {"positions": (n, 2), "radii": (n,), "weights": (n,), "box": (2, 2),
                "periodic": (2,)}
        arrays = {}
        for name, (info, shape, dtype, hb) in heads.items():
            count = per_grain.get(name, 0) * n or int(np.prod(want.get(name, (1,))))
            limit = NPZ_SIZE_FACTOR * 8 * max(count, 1)
            if name in want and tuple(shape) != want[name]:
                raise _fail(path, None, name, f"expected shape {want[name]}, got {shape}")
            if name not in want and int(np.prod(shape)) != 1:
                raise _fail(path, None, name, f"expected a scalar, got shape {shape}")
            arrays[name] = _npz_array(path, zf, name, shape, dtype, info, hb, limit)
    pos, radii, box = arrays["positions"], arrays["radii"], arrays["box"]
    weights = arrays.get("weights")
    periodic = (tuple(bool(b) for b in arrays["periodic"]) if "periodic" in arrays
                else (True, False))
    meta = {"box": box.tolist(), "periodic": periodic}
    for name, value in (text or {}).items():
        meta[name] = _formats._check_value(path, name, value)
    for name in ("floor", "stiffness", "force_tol", "pressure", "pressure_tol"):
        if name in arrays:
            meta[name] = float(arrays[name].ravel()[0])
    if "format_version" in arrays:
        version = float(arrays["format_version"].ravel()[0])
        if version != PLAIN_VERSION:
            raise _fail(path, None, "format_version", f"expected {PLAIN_VERSION}, got {version:g}")
    for name, arr in (("positions", pos), ("radii", radii), ("box", box),
                      ("weights", weights), ("floor", arrays.get("floor"))):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise _fail(path, None, name, "contains non-finite values")
    if "force_tol" in meta and not (meta["force_tol"] >= 0 and math.isfinite(meta["force_tol"])):
        raise _fail(path, None, "force_tol", f"must be a finite number >= 0, got "
                    f"{meta['force_tol']} (override with isostat analyze --tol)")
    if "stiffness" in meta and not (math.isnan(meta["stiffness"])
                                    or (meta["stiffness"] > 0
                                        and math.isfinite(meta["stiffness"]))):
        raise _fail(path, None, "stiffness", f"must be a finite number > 0 (or NaN: unknown), got "
                    f"{meta['stiffness']} (override with isostat analyze --stiffness)")
    return meta, pos[:, 0], pos[:, 1], radii, weights, 0.0


def _read_csv(path):
    with open(path) as fh:
        lines = fh.read().splitlines()
    meta = {}
    k = 0
    if not lines or not lines[0].startswith("# isostat packing"):
        raise _fail(path, 1, "header", "the first line must be '# isostat packing v1'")
    version = lines[0].split()[-1]
    if version != f"v{PLAIN_VERSION}":
        raise _fail(path, 1, "header", f"expected version v{PLAIN_VERSION}, got {version!r}")
    k = 1
    while k < len(lines) and lines[k].startswith("#"):
        body = lines[k][1:]
        if "=" not in body:
            raise _fail(path, k + 1, "metadata", f"expected '# key = value', got {lines[k]!r}")
        key, value = (s.strip() for s in body.split("=", 1))
        parts = value.split()
        if key == "box":
            if len(parts) != 4:
                raise _fail(path, k + 1, "box", f"expected 'xlo xhi ylo yhi', got {value!r}")
            b = [_to_float(t, path, k + 1, "box") for t in parts]
            meta["box"] = [[b[0], b[1]], [b[2], b[3]]]
        elif key == "periodic":
            axes = set(value.replace(",", " ").split()) - {"none"}
            if axes - {"x", "y"}:
                raise _fail(path, k + 1, "periodic", f"expected axes x and/or y, got {value!r}")
            meta["periodic"] = ("x" in axes, "y" in axes)
            meta["_line_periodic"] = k + 1
        elif key in ("floor", "stiffness", "force_tol", "pressure", "pressure_tol"):
            meta[key] = _to_float(value, path, k + 1, key)
        elif key in ("protocol", "contact", "mixture"):
            meta[key] = _formats._check_value(f"{path}:{k + 1}", key, value)
        else:
            raise _fail(path, k + 1, key, "unknown key (known: box, periodic, floor, "
                        "stiffness, force_tol, protocol, contact, mixture, pressure, "
                        "pressure_tol)")
        k += 1
    for need in ("box",):
        if need not in meta:
            raise _fail(path, k + 1, need, "missing from the '# key = value' header")
    meta.setdefault("periodic", (True, False))
    if k >= len(lines):
        raise _fail(path, k + 1, "columns", "the file ends before the column header (truncated)")
    header = [c.strip() for c in lines[k].split(",")]
    if header[:3] != ["x", "y", "radius"] or header[3:] not in ([], ["weight"]):
        raise _fail(path, k + 1, "columns", f"expected 'x,y,radius[,weight]', got {lines[k]!r}")
    k += 1
    rows = [(no + 1, line) for no, line in enumerate(lines) if no >= k and line.strip()]
    if not rows:
        raise _fail(path, k + 1, "x", "no grains (truncated?)")
    ncol = len(header)
    data = np.empty((len(rows), ncol))
    tokens = []
    for r, (no, line) in enumerate(rows):
        parts = [p.strip() for p in line.split(",")]
        if len(parts) != ncol:
            raise _fail(path, no, header[min(len(parts), ncol - 1)],
                        f"expected {ncol} values ({','.join(header)}), got {len(parts)}")
        for c, tok in enumerate(parts):
            data[r, c] = _to_float(tok, path, no, header[c])
        tokens += parts[:3]
    weights = data[:, 3] if ncol == 4 else None
    return meta, data[:, 0], data[:, 1], data[:, 2], weights, _resolution(tokens)


def write_packing(path, packing, *, format: str = "auto") -> Path:
    """Write ``packing`` (a gravity pile or an isotropic packing) at full precision.

    ``format`` is ``auto`` (from the suffix: ``.csv``, ``.npz``, ``.data``/``.lmp``,
    ``.xyz``/``.extxyz``, ``.gsd``) or one of ``csv, npz, lammps-data, xyz, gsd``
    (:mod:`isostat.packing.formats`).  The file is written atomically and carries the metadata
    :func:`read_packing` needs: reading it back gives the same positions, diameters, box,
    stiffness (or contact law and pressure) and tolerances, hence the same contacts.
    """
    fmt = _formats.save_format(path, format)
    path = Path(path)
    if fmt == "lammps-data":
        return _formats.write_lammps_data_file(path, packing)
    if fmt == "xyz":
        return _formats.write_extxyz(path, packing)
    if fmt == "gsd":
        return _formats.write_gsd(path, packing)
    meta = _formats.packing_metadata(packing)
    isotropic = meta["protocol"] == "isotropic"
    pos = np.asarray(packing.positions)
    radii = 0.5 * np.asarray(packing.diameters)
    if isotropic:
        box = np.array([[0.0, packing.box], [0.0, packing.box]])
        weights = np.asarray(packing.masses)
    else:
        top = float(pos[:, 1].max() + radii.max()) if len(pos) else 1.0
        box = np.array([[0.0, packing.width], [0.0, top]])
        weights = np.asarray(packing.weights)
    # Built in memory, then written atomically (temporary file + rename): a full disk or
    # a killed run leaves the old file or none, never a shorter packing that reads back.
    if fmt == "npz":
        buf = io.BytesIO()
        scalars = {k: v for k, v in meta.items()
                   if k in ("floor", "stiffness", "force_tol", "pressure", "pressure_tol")}
        extra = {}
        if isotropic:
            text = {k: meta[k] for k in ("protocol", "contact", "mixture")}
            extra["metadata"] = np.frombuffer(json.dumps(text).encode(), dtype=np.uint8)
        np.savez(buf, positions=pos, radii=radii, weights=weights, box=box,
                 periodic=np.array([True, isotropic]), format_version=PLAIN_VERSION,
                 **scalars, **extra)
        atomic_write_bytes(path, buf.getvalue())
        return path
    lines = [f"# isostat packing v{PLAIN_VERSION}\n",
             "# box = " + " ".join(repr(v) for v in box.ravel().tolist()) + "\n",
             f"# periodic = {'x y' if isotropic else 'x'}\n"]
    for key, value in meta.items():
        if key != "format_version":
            lines.append(f"# {key} = {value if isinstance(value, str) else repr(value)}\n")
    lines.append("x,y,radius,weight\n")
    for (x, y), r, w in zip(pos.tolist(), radii.tolist(), weights.tolist()):
        lines.append(f"{x!r},{y!r},{r!r},{w!r}\n")
    atomic_write_bytes(path, "".join(lines).encode())
    return path


def write_lammps_data(path, packing, *, height: float | None = None) -> Path:
    """Write ``packing`` as a LAMMPS data file (``atom_style sphere``, full precision).

    Masses are written as densities ``w / (4/3 π r^3)`` (LAMMPS' convention,
    see :func:`read_lammps_data`), so that LAMMPS and :func:`read_lammps_data`
    give back the weights.  ``height`` (gravity piles) sets ``yhi``; without it the file is
    :func:`write_packing`'s, metadata included.
    """
    path = Path(path)
    if height is None:
        return _formats.write_lammps_data_file(path, packing)
    pos = np.asarray(packing.positions)
    radii = 0.5 * np.asarray(packing.diameters)
    dens = np.asarray(packing.weights) / ((4.0 / 3.0) * math.pi * radii**3)
    lines = ["isostat packing (atom_style sphere)\n\n",
             f"{len(pos)} atoms\n1 atom types\n\n",
             f"0.0 {float(packing.width)!r} xlo xhi\n0.0 {float(height)!r} ylo yhi\n"
             "-0.5 0.5 zlo zhi\n\n",
             "Atoms # sphere\n\n"]
    for g, ((x, y), r, rho) in enumerate(zip(pos.tolist(), radii.tolist(), dens.tolist())):
        lines.append(f"{g + 1} 1 {2 * r!r} {rho!r} {x!r} {y!r} 0.0\n")
    atomic_write_bytes(path, "".join(lines).encode())
    return path


# ----------------------------------------------------------------------------- dispatch

def read_packing(path, format: PackingFormat = "auto", *, forces=None,
                 stiffness: float | None = None, floor: float | None = None,
                 force_tol: float | None = None,
                 overlap_tol: float = DEFAULT_OVERLAP_TOL,
                 contact_tol: float | None = None,
                 forces_columns: str | None = None, protocol: str | None = None,
                 pressure: float | None = None, contact: str | None = None,
                 pressure_tol: float | None = None) -> PackingFile:
    """Read a packing in any supported format (the one dispatch point).

    Parameters
    ----------
    path : str or path-like
    format : {"auto", "lammps-dump", "lammps-data", "csv", "npz", "xyz", "gsd"}
        ``auto`` detects it (:func:`detect_format`).
    forces : str or path-like, optional
        A per-contact force dump (``lammps-dump`` only).
    forces_columns : str, optional
        The roles of its columns (:func:`read_lammps_dump`).
    stiffness, floor, force_tol, overlap_tol, contact_tol
        As :func:`read_lammps_dump`; ``None`` takes the file's value or the default.
    protocol : {"gravity", "isotropic"}, optional
        ``None``: the file's metadata, else the format's default (module docstring).
    pressure, contact, pressure_tol
        Isotropic packings: target pressure (units of the contact stiffness), contact law
        (``harmonic``/``hertz``) and relative pressure tolerance; ``None`` takes the file's.

    Returns
    -------
    PackingFile
        ``packing`` is a :class:`~isostat.packing.gravity.Packing` or, for the isotropic
        protocol, an :class:`~isostat.packing.isotropic.IsotropicPacking`.
    """
    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    if protocol is not None and protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    check_input_file(path, "path")
    if forces is not None:
        check_input_file(forces, "forces")
    fmt = detect_format(path) if format == "auto" else format
    if forces_columns is not None and forces is None:
        raise ValueError("forces_columns names the columns of a force dump: pass forces= too")
    if forces is not None and fmt != "lammps-dump":
        raise ValueError(f"forces= is a LAMMPS pair/local dump and goes with a lammps-dump atom "
                         f"file, not {fmt}")
    stiffness = _check_option("stiffness", stiffness, minimum=0.0, strict=True,
                              option="--stiffness")
    floor = _check_option("floor", floor, option="--floor")
    force_tol = _check_option("force_tol", force_tol, minimum=0.0, option="--tol")
    overlap_tol = _check_option("overlap_tol", overlap_tol, minimum=0.0, option="--overlap-tol")
    contact_tol = _check_option("contact_tol", contact_tol, minimum=0.0, option="--contact-tol")
    pressure = _check_option("pressure", pressure, minimum=0.0, strict=True, option="--pressure")
    pressure_tol = _check_option("pressure_tol", pressure_tol, minimum=0.0, strict=True,
                                 option="--pressure-tol")
    if contact is not None and contact not in _iso.CONTACT_LAWS:
        raise ValueError(f"contact must be one of {', '.join(_iso.CONTACT_LAWS)}, got "
                         f"{contact!r} (isostat analyze --contact)")
    iso = dict(protocol=protocol, pressure=pressure, contact=contact, pressure_tol=pressure_tol)
    if fmt == "lammps-dump":
        if protocol == "isotropic" or any(v is not None for v in iso.values()):
            raise ValueError("LAMMPS dumps are read as gravity piles; an isotropic packing "
                             "is read from a data file, extended XYZ, GSD, CSV or NPZ")
        tol = DEFAULT_FORCE_TOL if force_tol is None else force_tol
        return read_lammps_dump(path, forces=forces, stiffness=stiffness, floor=floor,
                                force_tol=tol, overlap_tol=overlap_tol, contact_tol=contact_tol,
                                forces_columns=forces_columns)
    common = dict(stiffness=stiffness, force_tol=force_tol, overlap_tol=overlap_tol,
                  contact_tol=contact_tol, **iso)
    if fmt == "lammps-data":
        return read_lammps_data(path, floor=floor, **common)
    if fmt == "xyz":
        return read_extxyz(path, floor=floor, **common)
    if fmt == "gsd":
        return read_gsd(path, floor=floor, **common)
    if floor is not None:
        raise ValueError("floor= applies to LAMMPS, XYZ and GSD files; the plain format states "
                         "its floor")
    return read_plain(path, format=fmt, **common)
