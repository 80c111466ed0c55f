"""OVITO reads the files ``isostat packing --save`` writes: a check outside the test suite.

OVITO (``pip install ovito``, about 300 MB with Qt) is no dependency of isostat, not even for
tests, so this runs in two environments::

    .venv/bin/python benchmarks/ovito_readback.py write DIR         # isostat writes the files
    /tmp/ovito-venv/bin/python benchmarks/ovito_readback.py check DIR  # OVITO reads them

``write`` saves a gravity pile and an isotropic packing as LAMMPS data, extended XYZ and GSD, and
the reference geometry as ``reference.npz``; ``check`` (numpy and ovito only) imports each file
with ``ovito.io.import_file`` and prints, per file, the particle count, the largest position and
radius differences against the reference (GSD: float32 fields, in HOOMD's centred box), the cell
and its periodic flags, and exits 1 when a count or a difference is wrong.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

FILES = ("gravity.data", "gravity.xyz", "gravity.gsd", "isotropic.data", "isotropic.xyz",
         "isotropic.gsd")


def write(out: Path) -> None:
    from isostat import packing

    out.mkdir(parents=True, exist_ok=True)
    made = {"gravity": packing.generate_packing(200, stiffness=1e5, seed=1),
            "isotropic": packing.generate_isotropic_packing(256, 1e-4, seed=1)}
    ref = {}
    for name, p in made.items():
        for suffix in ("data", "xyz", "gsd"):
            packing.write_packing(out / f"{name}.{suffix}", p)
        ref[f"{name}_positions"] = p.positions
        ref[f"{name}_diameters"] = p.diameters
        ref[f"{name}_lx"] = p.box if name == "isotropic" else p.width
    np.savez(out / "reference.npz", **ref)
    print(f"wrote {', '.join(FILES)} and reference.npz to {out}")


def check(out: Path) -> int:
    from ovito.io import import_file

    ref = np.load(out / "reference.npz")
    bad = 0
    for name in FILES:
        protocol, suffix = name.split(".")
        pos, diam = ref[f"{protocol}_positions"], ref[f"{protocol}_diameters"]
        kwargs = {"atom_style": "sphere"} if suffix == "data" else {}
        data = import_file(str(out / name), **kwargs).compute()
        got = np.asarray(data.particles.positions)[:, :2]
        radius = np.asarray(data.particles["Radius"])
        cell = np.asarray(data.cell.matrix)
        origin = cell[:2, 3]
        if suffix == "gsd":  # HOOMD's box is centred on the origin: OVITO's cell says so
            got = got - origin
        if "Particle Identifier" in data.particles:
            order = np.argsort(np.asarray(data.particles["Particle Identifier"]))
            got, radius = got[order], radius[order]
        dpos = float(np.max(np.abs(got - pos)))
        drad = float(np.max(np.abs(2 * radius - diam)))
        # float32 in GSD's standard fields (and OVITO's Radius): a few float32 ulps of the box
        tol = 8 * float(np.spacing(np.float32(ref[f"{protocol}_lx"])))
        ok = data.particles.count == len(pos) and dpos <= tol and drad <= tol
        bad += not ok
        print(f"{name:16s} n={data.particles.count:4d} max|dx|={dpos:.2e} max|dd|={drad:.2e} "
              f"Lx={cell[0, 0]:.6f} Ly={cell[1, 1]:.6f} pbc={tuple(data.cell.pbc)} "
              f"2D={data.cell.is2D} {'ok' if ok else 'MISMATCH'}")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("write", "check"):
        sys.exit(__doc__)
    if sys.argv[1] == "write":
        write(Path(sys.argv[2]))
    else:
        sys.exit(check(Path(sys.argv[2])))
