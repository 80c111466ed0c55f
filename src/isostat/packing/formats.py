"""Standard packing files out and in: LAMMPS data, extended XYZ and GSD, for both protocols.

:func:`isostat.packing.files.write_packing` writes a gravity pile
(:class:`~isostat.packing.gravity.Packing`) or an isotropic packing
(:class:`~isostat.packing.isotropic.IsotropicPacking`) in the format its suffix (or
``format``) names; :func:`isostat.packing.files.read_packing` reads each of them back.  This
module holds the formats' own parts: the writers, the readers of the raw columns of extended
XYZ and GSD, and the metadata isostat writes so that reading its own files needs no option.

Formats
-------
``lammps-data`` (``.data``, ``.lmp``)
    ``write_data`` text, ``atom_style sphere``: ``Atoms # sphere`` rows ``id type diameter
    density x y z`` (2D: ``z = 0`` in a thin box ``-0.5 0.5 zlo zhi``, read with ``dimension
    2``); densities ``m / (4/3 π r^3)``, LAMMPS' convention for ``atom_style sphere`` in 2D
    too (checked by LAMMPS itself in the tests).
``xyz`` (``.xyz``, ``.extxyz``)
    Extended XYZ (ASE, OVITO): ``Lattice="Lx 0 0 0 Ly 0 0 0 Lz"``,
    ``Properties=species:S:1:pos:R:3:radius:R:1:mass:R:1``, ``pbc="T T F"`` (isotropic) or
    ``"T F F"`` (gravity); species ``X`` (ASE's dummy element).
``gsd`` (``.gsd``)
    HOOMD-blue's GSD (the ``gsd`` package, the ``gsd`` extra): ``configuration/box = [Lx, Ly,
    0, 0, 0, 0]``, ``dimensions = 2``, ``particles/position`` (centred on the origin, HOOMD's
    convention), ``diameter``, ``mass``, ``typeid`` 0 of type ``A``.
``csv``, ``npz`` (``.csv``, ``.npz``)
    isostat's plain format (:mod:`isostat.packing.files`).

Everything is written at full precision: text with ``repr`` (17 significant digits), GSD's
standard ``float32`` fields plus float64 copies of the positions, diameters, masses and box in
the frame's log (``log/isostat/position`` …), which isostat reads in preference, so that a
packing read back has the same contacts bit for bit.  A foreign GSD file is read from its
``float32`` fields, its contact threshold set by their resolution.  Before ``gsd`` reads a
file, its header, index and every chunk's declared size are checked against the file's length
(gsd's documented layout), so a corrupt count is refused rather than allocated.

Boundaries
    Isotropic packings: a square periodic box ``[0, L)^2`` (GSD: ``[-L/2, L/2)^2``, HOOMD's).
    Gravity piles: periodic in ``x``, the floor at ``y = 0`` = the box's lower ``y`` bound
    (LAMMPS: ``boundary p f p`` and ``fix wall/gran … yplane 0.0 NULL``, as the data file's
    header comments say; GSD: the floor at ``-Ly/2``, a ``hoomd.wall.Plane`` there), the box
    two largest diameters above the top grain.

Metadata
    ``protocol`` (gravity or isotropic) and what the analysis needs: gravity ``stiffness``,
    ``force_tol``, ``floor``; isotropic ``contact``, ``mixture``, ``pressure``,
    ``pressure_tol``, ``force_tol``.  LAMMPS data: ``# isostat: key = value`` comment lines in
    the header (``read_data`` skips comments); extended XYZ: ``isostat_key=value`` pairs on the
    comment line (ASE puts them in ``atoms.info``); GSD: the frame's log entry
    ``isostat/metadata`` (JSON text as ``uint8``).  A foreign file without them is read with the
    values :func:`isostat.packing.files.read_packing` is given (``isostat analyze --stiffness``,
    ``--pressure``, ``--contact``, ``--protocol``); a missing one the analysis needs is named
    with its option.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import struct
import tempfile
from pathlib import Path

import numpy as np

from isostat.io import atomic_write_bytes
from isostat.packing.gravity import Packing
from isostat.packing.isotropic import IsotropicPacking

__all__ = ["SAVE_FORMATS", "SUFFIXES", "METADATA_VERSION", "save_format", "gsd_available",
           "packing_metadata", "write_lammps_data_file", "write_extxyz", "write_gsd",
           "read_metadata_comments", "read_extxyz_columns", "read_gsd_columns"]

#: Formats ``write_packing`` writes (and ``read_packing`` reads).
SAVE_FORMATS = ("csv", "npz", "lammps-data", "xyz", "gsd")
#: File suffix -> format.
SUFFIXES = {".csv": "csv", ".npz": "npz", ".data": "lammps-data", ".lmp": "lammps-data",
            ".xyz": "xyz", ".extxyz": "xyz", ".gsd": "gsd"}
#: Version of the metadata isostat writes (``isostat_format`` / ``format_version``).
METADATA_VERSION = 1
#: Metadata keys and their types, as written and accepted.
_META_TYPES = {"protocol": str, "stiffness": float, "force_tol": float, "floor": float,
               "contact": str, "mixture": str, "pressure": float, "pressure_tol": float,
               "format_version": int}
_PROTOCOLS = ("gravity", "isotropic")
#: GSD's on-disk header and index entry (gsd's documented layout, little-endian).
_GSD_HEADER = struct.Struct("<QQQQQII64s64s80s")
_GSD_ENTRY = struct.Struct("<QQqIHBB")
_GSD_MAGIC = 0x65DF65DF65DF65DF
#: Bytes per value of GSD's type codes (uint8 … float64, str).
_GSD_ITEMSIZE = {1: 1, 2: 2, 3: 4, 4: 8, 5: 1, 6: 2, 7: 4, 8: 8, 9: 4, 10: 8, 11: 1}


def _fail(path, line, field, message) -> ValueError:
    where = f"{path}" if line is None else f"{path}:{line}"
    return ValueError(f"{where}: field {field!r}: {message}")


def gsd_available() -> bool:
    """Whether the ``gsd`` package (the ``gsd`` extra) can be imported."""
    try:
        _gsd_hoomd()
    except ImportError:
        return False
    return True


def _gsd_hoomd():
    try:
        import gsd.hoomd
    except ImportError:
        raise ImportError("GSD files need the gsd package: pip install 'isostat[gsd]' "
                          "(or pip install gsd)") from None
    return gsd.hoomd


def save_format(path, format: str = "auto") -> str:
    """The format ``path`` is written in: ``format``, or its suffix when ``"auto"``.

    Raises ``ValueError`` naming the suffixes for an unknown one, and ``ImportError`` for GSD
    without the ``gsd`` package — before any work, so a long run is not lost.
    """
    if format == "auto":
        fmt = SUFFIXES.get(Path(path).suffix.lower())
        if fmt is None:
            raise ValueError(f"cannot tell the format of {str(path)!r} from its suffix: use one "
                             f"of {', '.join(SUFFIXES)} or pass format= (--format "
                             f"{'|'.join(SAVE_FORMATS)})")
    elif format in SAVE_FORMATS:
        fmt = format
    else:
        raise ValueError(f"format must be one of auto, {', '.join(SAVE_FORMATS)}, got {format!r}")
    if fmt == "gsd":
        _gsd_hoomd()
    return fmt


def packing_metadata(packing) -> dict:
    """What the analysis of ``packing`` needs besides the geometry (module Metadata)."""
    if isinstance(packing, IsotropicPacking):
        return {"format_version": METADATA_VERSION, "protocol": "isotropic",
                "contact": packing.contact, "mixture": packing.mixture,
                "pressure": float(packing.pressure), "pressure_tol": float(packing.pressure_tol),
                "force_tol": float(packing.force_tol)}
    if isinstance(packing, Packing):
        return {"format_version": METADATA_VERSION, "protocol": "gravity",
                "stiffness": float(packing.stiffness), "force_tol": float(packing.force_tol),
                "floor": 0.0}
    raise TypeError(f"packing must be a Packing or an IsotropicPacking, got "
                    f"{type(packing).__name__}")


def _geometry(packing):
    """``(positions, radii, masses, (Lx, Ly), periodic_y)`` in isostat's units, origin 0."""
    pos = np.asarray(packing.positions, dtype=float)
    radii = 0.5 * np.asarray(packing.diameters, dtype=float)
    if isinstance(packing, IsotropicPacking):
        return pos, radii, np.asarray(packing.masses, dtype=float), \
            (float(packing.box), float(packing.box)), True
    top = float(pos[:, 1].max() + 2.0 * (2.0 * radii.max())) if len(pos) else 1.0
    return pos, radii, np.asarray(packing.weights, dtype=float), (float(packing.width), top), \
        False


def _check_value(path, key, value):
    kind = _META_TYPES[key]
    if kind is str:
        if key == "protocol" and value not in _PROTOCOLS:
            raise _fail(path, None, key, f"must be gravity or isotropic, got {value!r}")
        return str(value)
    try:
        out = kind(value)
    except (TypeError, ValueError):
        raise _fail(path, None, key, f"expected a number, got {value!r}") from None
    if kind is float and math.isnan(out) and key != "stiffness":
        raise _fail(path, None, key, "must be a number, got NaN")
    return out


# ----------------------------------------------------------------------------- LAMMPS data

def write_lammps_data_file(path, packing) -> Path:
    """A LAMMPS data file (``atom_style sphere``) of either protocol, with isostat's metadata
    as header comments (module Formats, Boundaries, Metadata)."""
    path = Path(path)
    pos, radii, mass, (lx, ly), periodic_y = _geometry(packing)
    meta = packing_metadata(packing)
    dens = mass / ((4.0 / 3.0) * math.pi * radii**3)
    boundary = "p p p" if periodic_y else "p f p"
    lines = [f"isostat packing, {meta['protocol']} protocol (LAMMPS data file, atom_style "
             "sphere, 2D)\n\n"]
    lines += [f"# isostat: {k} = {v!r}\n" if not isinstance(v, str) else
              f"# isostat: {k} = {v}\n" for k, v in meta.items()]
    lines.append(f"# LAMMPS: dimension 2; boundary {boundary}; atom_style sphere; read_data "
                 f"{path.name}\n")
    if not periodic_y:
        lines.append("# LAMMPS: the floor is y = ylo = 0: fix wall/gran ... yplane 0.0 NULL; "
                     "gravity along -y\n")
    lines += [f"\n{len(pos)} atoms\n1 atom types\n\n",
              f"0.0 {lx!r} xlo xhi\n0.0 {ly!r} ylo yhi\n-0.5 0.5 zlo zhi\n\n",
              "Atoms # sphere\n\n"]
    for g, ((x, y), r, rho) in enumerate(zip(pos.tolist(), radii.tolist(), dens.tolist())):
        lines.append(f"{g + 1} 1 {2 * r!r} {rho!r} {x!r} {y!r} 0.0\n")
    atomic_write_bytes(path, "".join(lines).encode())
    return path


def read_metadata_comments(path, lines) -> dict:
    """The ``# isostat: key = value`` comments of a LAMMPS data file's header (``{}`` when
    it has none: a foreign file)."""
    meta = {}
    for no, line in enumerate(lines, start=1):
        text = line.strip()
        if not text.startswith("# isostat:"):
            if text.startswith("Atoms"):
                break
            continue
        body = text[len("# isostat:"):]
        if "=" not in body:
            raise _fail(path, no, "metadata", f"expected '# isostat: key = value', got {text!r}")
        key, value = (s.strip() for s in body.split("=", 1))
        if key not in _META_TYPES:
            raise _fail(path, no, key, f"unknown metadata key (known: {', '.join(_META_TYPES)})")
        meta[key] = _check_value(f"{path}:{no}", key, value)
    return meta


# ----------------------------------------------------------------------------- extended XYZ

def write_extxyz(path, packing) -> Path:
    """An extended XYZ file of either protocol (module Formats), metadata as
    ``isostat_key=value`` pairs."""
    path = Path(path)
    pos, radii, mass, (lx, ly), periodic_y = _geometry(packing)
    meta = packing_metadata(packing)
    pbc = "T T F" if periodic_y else "T F F"
    info = " ".join(f"isostat_{k}={v!r}" if not isinstance(v, str) else f"isostat_{k}={v}"
                    for k, v in meta.items())
    lines = [f"{len(pos)}\n",
             f'Lattice="{lx!r} 0.0 0.0 0.0 {ly!r} 0.0 0.0 0.0 1.0" '
             f"Properties=species:S:1:pos:R:3:radius:R:1:mass:R:1 pbc=\"{pbc}\" {info}\n"]
    for (x, y), r, m in zip(pos.tolist(), radii.tolist(), mass.tolist()):
        lines.append(f"X {x!r} {y!r} 0.0 {r!r} {m!r}\n")
    atomic_write_bytes(path, "".join(lines).encode())
    return path


def _properties(path, spec: str):
    """``[(name, kind, count), ...]`` of an extxyz ``Properties=`` value."""
    parts = spec.split(":")
    if len(parts) % 3:
        raise _fail(path, 2, "Properties", f"expected name:type:count triples, got {spec!r}")
    out = []
    for k in range(0, len(parts), 3):
        name, kind, count = parts[k:k + 3]
        if kind not in "SRIL" or not count.isdigit() or int(count) < 1:
            raise _fail(path, 2, "Properties", f"bad column {':'.join(parts[k:k + 3])!r}")
        out.append((name, kind, int(count)))
    return out


def read_extxyz_columns(path):
    """The last frame of an extended XYZ file: ``(meta, x, y, radii, masses, box, pbc,
    tokens)`` with ``box = ((xlo, xhi), (ylo, yhi))`` from ``Lattice`` (and ``Origin``),
    ``pbc`` the ``(x, y)`` flags (``None`` when the file states none), ``tokens`` the printed
    coordinates and radii (for their resolution)."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    start, frame = 0, None
    while start < len(lines) and lines[start].strip():
        tok = lines[start].strip()
        if not tok.isdigit():
            raise _fail(path, start + 1, "atoms", f"expected the atom count, got {tok!r}")
        n = int(tok)
        if start + 2 + n > len(lines):
            raise _fail(path, len(lines) + 1, "atoms",
                        f"the file ends before the {n} atoms of this frame (truncated)")
        frame = (start, n)
        start += 2 + n
    if frame is None:
        raise _fail(path, 1, "atoms", "empty file")
    start, n = frame
    try:
        pairs = shlex.split(lines[start + 1])
    except ValueError as exc:
        raise _fail(path, start + 2, "comment", f"unbalanced quotes ({exc})") from None
    info = {}
    for item in pairs:
        key, eq, value = item.partition("=")
        info[key.lower() if key.lower() in ("lattice", "properties", "pbc", "origin") else key] = \
            value if eq else "T"
    if "lattice" not in info:
        raise _fail(path, start + 2, "Lattice", "missing: the box is unknown (no option supplies "
                    "it; write the file with Lattice=\"Lx 0 0 0 Ly 0 0 0 Lz\")")
    try:
        cell = np.array([float(v) for v in info["lattice"].split()]).reshape(3, 3)
        origin = np.array([float(v) for v in info.get("origin", "0 0 0").split()])[:3]
    except ValueError:
        raise _fail(path, start + 2, "Lattice", f"expected 9 numbers, got "
                    f"{info['lattice']!r}") from None
    if cell[0, 1] != 0 or cell[1, 0] != 0 or np.any(cell[:2, 2] != 0) or np.any(cell[2, :2] != 0):
        raise _fail(path, start + 2, "Lattice", "tilted (triclinic) boxes are not supported: "
                    "expected 'Lx 0 0 0 Ly 0 0 0 Lz'")
    box = ((float(origin[0]), float(origin[0] + cell[0, 0])),
           (float(origin[1]), float(origin[1] + cell[1, 1])))
    pbc = None
    if "pbc" in info:
        flags = info["pbc"].split()
        if len(flags) != 3 or set(flags) - {"T", "F"}:
            raise _fail(path, start + 2, "pbc", f"expected three T/F flags, got {info['pbc']!r}")
        pbc = (flags[0] == "T", flags[1] == "T")
    props = _properties(path, info.get("properties", "species:S:1:pos:R:3"))
    col, at = {}, 0
    for name, kind, count in props:
        col[name.lower()] = (at, kind, count)
        at += count
    if "pos" not in col or col["pos"][2] < 2:
        raise _fail(path, start + 2, "Properties", "needs a pos column (pos:R:3)")
    if "radius" not in col and "diameter" not in col:
        raise _fail(path, start + 2, "Properties", "no radius column: the grains' sizes are "
                    "unknown (no option supplies them; write radius:R:1, OVITO's Radius)")
    rows = []
    for no in range(start + 3, start + 3 + n):
        parts = lines[no - 1].split()
        if len(parts) != at:
            raise _fail(path, no, "atoms", f"expected {at} values, got {len(parts)}")
        rows.append(parts)
    grid = np.array(rows, dtype=str).reshape(n, at)

    def column(name):
        c, kind, _ = col[name]
        try:
            return grid[:, c].astype(float)
        except ValueError:
            bad = next(r for r in range(n) if not _is_float(grid[r, c]))
            raise _fail(path, start + 3 + bad, name, f"expected a number, got "
                        f"{grid[bad, c]!r}") from None

    x, y = column("pos"), grid[:, col["pos"][0] + 1].astype(float)
    if "radius" in col:
        radii, rtok = column("radius"), grid[:, col["radius"][0]]
    else:
        radii, rtok = 0.5 * column("diameter"), grid[:, col["diameter"][0]]
    masses = column("mass") if "mass" in col else (column("masses") if "masses" in col
                                                    else None)
    meta = {}
    for key, value in info.items():
        if key.startswith("isostat_"):
            name = key[len("isostat_"):]
            if name not in _META_TYPES:
                raise _fail(path, start + 2, key, f"unknown metadata key (known: "
                            f"{', '.join('isostat_' + k for k in _META_TYPES)})")
            meta[name] = _check_value(f"{path}:{start + 2}", name, value)
    tokens = list(grid[:, col["pos"][0]]) + list(grid[:, col["pos"][0] + 1]) + list(rtok)
    return meta, x, y, radii, masses, box, pbc, tokens


def _is_float(tok) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


# ----------------------------------------------------------------------------- GSD

def write_gsd(path, packing) -> Path:
    """A GSD file (one frame) of either protocol (module Formats), atomically."""
    hoomd = _gsd_hoomd()
    path = Path(path)
    pos, radii, mass, (lx, ly), _ = _geometry(packing)
    n = len(pos)
    frame = hoomd.Frame()
    frame.configuration.box = [lx, ly, 0.0, 0.0, 0.0, 0.0]
    frame.configuration.dimensions = 2
    frame.particles.N = n
    centred = np.column_stack([pos[:, 0] - 0.5 * lx, pos[:, 1] - 0.5 * ly, np.zeros(n)])
    frame.particles.position = centred.astype(np.float32)
    frame.particles.diameter = (2.0 * radii).astype(np.float32)
    frame.particles.mass = mass.astype(np.float32)
    frame.particles.types = ["A"]
    frame.particles.typeid = np.zeros(n, dtype=np.uint32)
    # float64 copies, read in preference: the float32 fields cannot hold overlaps of 1e-8 d
    frame.log["isostat/position"] = np.ascontiguousarray(pos, dtype=np.float64)
    frame.log["isostat/diameter"] = np.ascontiguousarray(2.0 * radii, dtype=np.float64)
    frame.log["isostat/mass"] = np.ascontiguousarray(mass, dtype=np.float64)
    frame.log["isostat/box"] = np.array([lx, ly], dtype=np.float64)
    frame.log["isostat/metadata"] = np.frombuffer(
        json.dumps(packing_metadata(packing)).encode(), dtype=np.uint8)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_file = Path(tmp) / "packing.gsd"
        with hoomd.open(str(tmp_file), "w") as traj:
            traj.append(frame)
        atomic_write_bytes(path, tmp_file.read_bytes())
    return path


def read_gsd_columns(path):
    """The last frame of a GSD file: ``(meta, x, y, radii, masses, box, resolution)``.

    Positions in the box's frame ``[xlo, xhi) × [ylo, yhi)``; ``resolution`` half a float32
    ulp of the largest coordinate, or 0 when the float64 copies of isostat's log are read.
    """
    hoomd = _gsd_hoomd()
    _check_gsd_index(path)
    try:
        with hoomd.open(str(path), "r") as traj:
            nframes = len(traj)
            frame = traj[nframes - 1] if nframes else None
            if frame is None:
                raise EOFError("the file has no frame")
            n = int(frame.particles.N)
            cfg = frame.configuration
            box = [float(v) for v in np.asarray(cfg.box, dtype=float).ravel()]
            dimensions = int(cfg.dimensions)
            log = {k: np.asarray(v) for k, v in frame.log.items()}
            fields = {k: np.asarray(getattr(frame.particles, k), dtype=float)
                      for k in ("position", "diameter", "mass")}
    except Exception as exc:  # noqa: BLE001 - gsd raises RuntimeError/OSError/KeyError/TypeError
        raise _fail(path, None, "gsd", f"not a readable GSD file ({type(exc).__name__}: "
                    f"{exc})") from None
    return _gsd_columns(path, n, box, dimensions, log, fields)


def _check_gsd_index(path) -> None:
    """Refuse a GSD file whose header, index or chunks point past its end, before gsd
    allocates what they declare (a corrupt ``N`` would ask for petabytes)."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        raw = fh.read(_GSD_HEADER.size)
        if len(raw) < _GSD_HEADER.size:
            raise _fail(path, None, "gsd", f"not a GSD file ({size} bytes, shorter than the "
                        f"{_GSD_HEADER.size}-byte header)")
        magic, index_at, index_n, names_at, names_n = _GSD_HEADER.unpack(raw)[:5]
        if magic != _GSD_MAGIC:
            raise _fail(path, None, "gsd", "not a GSD file (bad magic number)")
        for what, at, count, width in (("index", index_at, index_n, _GSD_ENTRY.size),
                                       ("name list", names_at, names_n, 64)):
            if at < _GSD_HEADER.size or at + count * width > size:
                raise _fail(path, None, "gsd", f"corrupt: its {what} ({count} entries at byte "
                            f"{at}) lies beyond the end of the file ({size} bytes)")
        fh.seek(index_at)
        block = fh.read(index_n * _GSD_ENTRY.size)
    for k in range(index_n):
        frame, n, location, m, _, kind, _ = _GSD_ENTRY.unpack_from(block, k * _GSD_ENTRY.size)
        if location == 0:
            break
        nbytes = n * m * _GSD_ITEMSIZE.get(kind, 0)
        if kind not in _GSD_ITEMSIZE or location < 0 or location + nbytes > size:
            raise _fail(path, None, "gsd", f"corrupt: index entry {k} (frame {frame}) declares "
                        f"{n} x {m} values of type {kind} at byte {location}, beyond the end of "
                        f"the file ({size} bytes)")


def _gsd_columns(path, n, box, dimensions, log, fields):
    if dimensions != 2:
        raise _fail(path, None, "configuration/dimensions", f"must be 2 (disks), got {dimensions}")
    if len(box) != 6:
        raise _fail(path, None, "configuration/box", f"expected 6 values, got {len(box)}")
    lx, ly, _, xy, xz, yz = box
    if xy != 0 or xz != 0 or yz != 0:
        raise _fail(path, None, "configuration/box", f"tilted boxes are not supported (xy = "
                    f"{xy:g}, xz = {xz:g}, yz = {yz:g})")
    shapes = {"position": (n, 3), "diameter": (n,), "mass": (n,)}
    for name, shape in shapes.items():
        if fields[name].shape != shape:
            raise _fail(path, None, f"particles/{name}", f"expected shape {shape} for N = {n}, "
                        f"got {fields[name].shape}")
    meta = {}
    if "isostat/metadata" in log:
        try:
            raw = json.loads(bytes(np.asarray(log["isostat/metadata"], dtype=np.uint8)))
        except (ValueError, UnicodeDecodeError) as exc:
            raise _fail(path, None, "log/isostat/metadata", f"not JSON ({exc})") from None
        if not isinstance(raw, dict):
            raise _fail(path, None, "log/isostat/metadata", "expected a JSON object")
        for key, value in raw.items():
            if key not in _META_TYPES:
                raise _fail(path, None, "log/isostat/metadata",
                            f"unknown key {key!r} (known: {', '.join(_META_TYPES)})")
            meta[key] = _check_value(path, key, value)
    exact = all(f"isostat/{k}" in log for k in ("position", "diameter", "mass", "box"))
    if exact:
        sizes = {k: log[f"isostat/{k}"].size for k in ("position", "diameter", "mass", "box")}
        if sizes != {"position": 2 * n, "diameter": n, "mass": n, "box": 2}:
            raise _fail(path, None, "log/isostat", f"expected {2 * n} position, {n} diameter "
                        f"and mass and 2 box values for N = {n}, got {sizes}")
        pos = np.asarray(log["isostat/position"], dtype=float).reshape(-1, 2)
        diam = np.asarray(log["isostat/diameter"], dtype=float).ravel()
        masses = np.asarray(log["isostat/mass"], dtype=float).ravel()
        lx, ly = (float(v) for v in np.asarray(log["isostat/box"], dtype=float).ravel()[:2])
        return meta, pos[:, 0], pos[:, 1], 0.5 * diam, masses, ((0.0, lx), (0.0, ly)), 0.0
    pos, diam, masses = fields["position"], fields["diameter"], fields["mass"]
    biggest = max(float(np.max(np.abs(pos[:, :2]))) if n else 0.0, 0.5 * max(lx, ly))
    resolution = 0.5 * float(np.spacing(np.float32(biggest)))
    return (meta, pos[:, 0], pos[:, 1], 0.5 * diam, masses,
            ((-0.5 * lx, 0.5 * lx), (-0.5 * ly, 0.5 * ly)), resolution)
