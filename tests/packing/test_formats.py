"""Standard files out and back: LAMMPS data, extended XYZ, GSD, NPZ and CSV, both protocols.

Each file is checked by a reader that is not ours where one exists — LAMMPS itself
(``read_data``), ASE (``ase.io.read``), the ``gsd`` package — and read back by
:func:`isostat.packing.read_packing` and ``isostat analyze`` to the packing's own contacts and
record.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from isostat import packing as pk
from isostat.packing import files as pio
from isostat.packing import formats
from isostat.packing.analysis import RECORD_FIELDS
from tests.cli_helpers import run_cli

SUFFIXES = ("data", "xyz", "gsd", "npz", "csv")
#: Rounding of an internal pressure or residual evaluated afresh (another summation order).
RECOMPUTE_RTOL = 1e-9


@pytest.fixture(scope="module")
def packings():
    gravity = pk.generate_packing(30, stiffness=1e5, seed=4)
    isotropic = pk.generate_isotropic_packing(64, 1e-3, seed=1)
    hertz = pk.generate_isotropic_packing(32, 1e-3, seed=2, contact="hertz",
                                          mixture="polydisperse")
    assert gravity.converged and isotropic.converged and hertz.converged
    return {"gravity": gravity, "isotropic": isotropic, "hertz": hertz}


def _pairs(c):
    return list(zip(c.i.tolist(), c.j.tolist()))


def _reference_contacts(p):
    if isinstance(p, pk.IsotropicPacking):
        return pk.find_isotropic_contacts(p)
    return pk.find_contacts(p)


@pytest.mark.parametrize("suffix", SUFFIXES)
@pytest.mark.parametrize("which", ["gravity", "isotropic", "hertz"])
def test_written_file_reads_back_the_same_packing_and_contacts(packings, tmp_path, which,
                                                               suffix):
    p = packings[which]
    path = pk.write_packing(tmp_path / f"p.{suffix}", p)
    pf = pk.read_packing(path)
    q = pf.packing
    assert type(q) is type(p)
    np.testing.assert_array_equal(q.positions, p.positions)
    np.testing.assert_array_equal(q.diameters, p.diameters)
    assert _pairs(pf.contacts) == _pairs(_reference_contacts(p))
    np.testing.assert_array_equal(pf.contacts.overlap, _reference_contacts(p).overlap)
    assert pf.overlap_tol == 0.0 and q.force_tol == p.force_tol and q.converged
    if which == "gravity":
        assert q.width == p.width and q.stiffness == p.stiffness
        np.testing.assert_allclose(q.weights, p.weights, rtol=4 * np.finfo(float).eps)
    else:
        assert (q.box, q.contact, q.mixture, q.pressure, q.pressure_tol) == \
            (p.box, p.contact, p.mixture, p.pressure, p.pressure_tol)
        assert math.isclose(q.internal_pressure, p.internal_pressure, rel_tol=RECOMPUTE_RTOL)


def test_format_by_suffix_or_name_and_refusals(packings, tmp_path):
    p = packings["isotropic"]
    path = pk.write_packing(tmp_path / "p.txt", p, format="xyz")
    assert pk.read_packing(path, format="xyz").format == "xyz"
    for name, fmt in (("a.lmp", "lammps-data"), ("a.extxyz", "xyz"), ("a.DATA", "lammps-data")):
        assert formats.save_format(name) == fmt
    with pytest.raises(ValueError, match=r"\.data.*--format"):
        formats.save_format("a.txt")
    with pytest.raises(ValueError, match="format must be one of"):
        formats.save_format("a.data", "pdb")


# ----------------------------------------------------------------------------- other readers

@pytest.mark.parametrize("which", ["gravity", "isotropic"])
def test_lammps_itself_reads_the_data_file_back(packings, tmp_path, which):
    lammps_mod = pytest.importorskip("isostat.packing.lammps")
    if not lammps_mod.lammps_available():
        pytest.skip("the lammps Python module is not importable (pip install 'isostat[dem]')")
    lammps = lammps_mod.load_lammps()
    p = packings[which]
    path = pk.write_packing(tmp_path / "p.data", p)
    boundary = "p p p" if which == "isotropic" else "p f p"
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.commands_string(f"dimension 2\nboundary {boundary}\natom_style sphere\n"
                            f"read_data {path}")
        n = p.n_grains
        assert lmp.get_natoms() == n
        lo, hi, *_ = lmp.extract_box()
        side = (p.box, p.box) if which == "isotropic" else (p.width, None)
        assert (lo[0], hi[0], lo[1]) == (0.0, side[0], 0.0)
        if which == "isotropic":
            assert hi[1] == p.box
        else:
            assert hi[1] > float(np.max(p.positions[:, 1] + 0.5 * p.diameters))
        ids = np.array(lmp.numpy.extract_atom("id")[:n], dtype=np.int64)
        order = np.argsort(ids)
        x = np.array(lmp.numpy.extract_atom("x")[:n])[order]
        radius = np.array(lmp.numpy.extract_atom("radius")[:n])[order]
        rmass = np.array(lmp.numpy.extract_atom("rmass")[:n])[order]
    finally:
        lmp.close()
    np.testing.assert_array_equal(ids[order], np.arange(1, n + 1))
    np.testing.assert_array_equal(x[:, :2], p.positions)
    np.testing.assert_array_equal(x[:, 2], 0.0)
    np.testing.assert_array_equal(2 * radius, p.diameters)
    masses = p.masses if which == "isotropic" else p.weights
    np.testing.assert_allclose(rmass, masses, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("which", ["gravity", "isotropic"])
def test_ase_reads_the_extended_xyz_file(packings, tmp_path, which):
    ase_io = pytest.importorskip("ase.io")
    p = packings[which]
    path = pk.write_packing(tmp_path / "p.xyz", p)
    atoms = ase_io.read(str(path), format="extxyz")
    assert len(atoms) == p.n_grains
    np.testing.assert_array_equal(atoms.positions[:, :2], p.positions)
    np.testing.assert_array_equal(2 * atoms.arrays["radius"], p.diameters)
    cell = np.asarray(atoms.cell)
    if which == "isotropic":
        assert list(atoms.pbc) == [True, True, False]
        assert (cell[0, 0], cell[1, 1]) == (p.box, p.box)
        assert atoms.info["isostat_protocol"] == "isotropic"
        assert atoms.info["isostat_pressure"] == p.pressure
    else:
        assert list(atoms.pbc) == [True, False, False] and cell[0, 0] == p.width
        assert atoms.info["isostat_stiffness"] == p.stiffness


@pytest.mark.parametrize("which", ["gravity", "isotropic"])
def test_gsd_file_is_hoomds_box_and_particles(packings, tmp_path, which):
    hoomd = pytest.importorskip("gsd.hoomd")
    p = packings[which]
    path = pk.write_packing(tmp_path / "p.gsd", p)
    with hoomd.open(str(path), "r") as traj:
        assert len(traj) == 1
        frame = traj[0]
    lx, ly, lz, xy, xz, yz = frame.configuration.box
    assert frame.configuration.dimensions == 2 and (lz, xy, xz, yz) == (0, 0, 0, 0)
    assert frame.particles.N == p.n_grains and list(frame.particles.types) == ["A"]
    np.testing.assert_array_equal(frame.particles.typeid, 0)
    if which == "isotropic":
        assert lx == ly == np.float32(p.box)
    pos = np.asarray(frame.particles.position, dtype=float)
    centred = p.positions - 0.5 * np.array([lx, ly])
    # float32 fields in HOOMD's centred box, within a float32 rounding
    np.testing.assert_allclose(pos[:, :2], centred, rtol=0, atol=4 * np.spacing(np.float32(lx)))
    assert np.all(np.abs(pos[:, :2]) <= 0.5 * np.array([lx, ly]))
    np.testing.assert_allclose(frame.particles.diameter, p.diameters, rtol=2 ** -23)


def test_a_foreign_float32_gsd_file_gives_the_same_contacts(packings, tmp_path):
    hoomd = pytest.importorskip("gsd.hoomd")
    p = packings["isotropic"]
    path = pk.write_packing(tmp_path / "p.gsd", p)
    with hoomd.open(str(path), "r") as traj:
        frame = traj[0]
    frame.log = {}  # what HOOMD itself writes: float32 fields, no isostat metadata
    foreign = tmp_path / "foreign.gsd"
    with hoomd.open(str(foreign), "w") as traj:
        traj.append(frame)
    with pytest.raises(ValueError, match="--contact"):
        pk.read_packing(foreign, pressure=1e-3)
    with pytest.raises(ValueError, match="--pressure"):
        pk.read_packing(foreign, contact="harmonic")
    pf = pk.read_packing(foreign, pressure=1e-3, contact="harmonic")
    assert isinstance(pf.packing, pk.IsotropicPacking) and pf.overlap_tol > 0
    # overlaps ~1e-3 d are far above float32's resolution (~1e-6 d): the same network
    assert _pairs(pf.contacts) == _pairs(pk.find_isotropic_contacts(p))
    # but the forces do not balance to 1e-6 p d in float32 positions: stated, not hidden
    assert not pf.packing.converged


def test_without_the_gsd_package_the_message_names_the_extra(packings, tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_gsd(name, *args, **kwargs):
        if name == "gsd" or name.startswith("gsd."):
            raise ImportError("No module named 'gsd'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_gsd)
    assert not formats.gsd_available()
    with pytest.raises(ImportError, match=r"isostat\[gsd\]"):
        pk.write_packing(tmp_path / "p.gsd", packings["gravity"])
    code, _, err = run_cli(["packing", "--grains", "4", "--save", str(tmp_path / "p.gsd")])
    assert code == 2 and "isostat[gsd]" in err and not (tmp_path / "p.gsd").exists()


# ----------------------------------------------------------------------------- the CLI

def _json(argv):
    code, out, err = run_cli(argv)
    assert code == 0, err
    return json.loads(out)


ISOTROPIC_KEYS = ("contacts", "rattlers", "maxwell_count", "excess_contacts",
                  "excess_coordination", "weak_contacts", "mean_overlap", "max_overlap",
                  "redundant_bonds", "floppy_modes", "isostatic", "rigid_clusters", "converged",
                  "grains", "width", "contact", "mixture", "pressure", "pressure_tol",
                  "packing_fraction", "force_tol", "bulk_modulus",
                  "shear_modulus", "moduli_trusted", "recomputed_max_force", "polydispersity")


@pytest.mark.parametrize("suffix", SUFFIXES)
@pytest.mark.parametrize("protocol", ["gravity", "isotropic"])
def test_analyze_reads_a_saved_file_back_to_the_same_record(tmp_path, protocol, suffix):
    path = tmp_path / f"p.{suffix}"
    made = _json(["packing", "--protocol", protocol, "--grains", "24", "--pressure", "1e-3",
                  "--stiffness", "1e5", "--seed", "3", "--save", str(path), "--json"])
    read = _json(["analyze", str(path), "--json"])
    assert read["protocol"] == protocol and read["format"] == pio.detect_format(path)
    keys = (RECORD_FIELDS + ("stiffness", "width", "force_tol", "converged")
            if protocol == "gravity" else ISOTROPIC_KEYS)
    for key in keys:
        assert read[key] == made[key], key
    if protocol == "isotropic":
        # the minimiser's last values (from reduced coordinates s, positions = s L rounded)
        # against a fresh evaluation at the saved positions: a force differs by about
        # k ulp(L) per contact
        assert math.isclose(read["internal_pressure"], made["internal_pressure"],
                            rel_tol=RECOMPUTE_RTOL)
        assert abs(read["max_force_residual"] - made["max_force_residual"]) <= \
            16 * np.spacing(made["width"])
    assert read["null_reasons"].keys() <= {"/timestep"}


def test_packing_help_states_the_save_formats():
    code, out, _ = run_cli(["packing", "--help"])
    assert code == 0
    text = " ".join(out.split())
    for word in (".data", ".xyz", ".gsd", ".npz", ".csv", "both protocols", "--format"):
        assert word in text, word


def test_save_format_is_checked_before_the_relaxation(tmp_path):
    code, _, err = run_cli(["packing", "--protocol", "isotropic", "--grains", "8",
                            "--save", str(tmp_path / "p.pdb")])
    assert code == 2 and "--save" in err and ".gsd" in err
    code, _, err = run_cli(["packing", "--grains", "8", "--format", "xyz"])
    assert code == 2 and "pass --save" in err


# ----------------------------------------------------------------------------- foreign files

def test_a_foreign_data_file_names_the_options_it_needs(packings, tmp_path):
    gravity, iso = packings["gravity"], packings["isotropic"]
    pile = pio.write_lammps_data(tmp_path / "pile.data", gravity, height=40.0)  # no metadata
    code, _, err = run_cli(["analyze", str(pile), "--remove-contact", "0", "1"])
    assert code == 2 and "--stiffness" in err and "--remove-contact" in err
    rec = _json(["analyze", str(pile), "--json"])
    assert rec["stiffness"] is None and "--stiffness" in rec["null_reasons"]["/stiffness"]
    assert "--stiffness" in rec["null_reasons"]["/max_force_residual"]
    with_k = _json(["analyze", str(pile), "--stiffness", "1e5", "--json"])
    made = _json(["analyze", str(pk.write_packing(tmp_path / "own.data", gravity)), "--json"])
    for key in RECORD_FIELDS + ("stiffness", "converged"):
        assert with_k[key] == made[key], key

    # an isotropic packing written without metadata (LAMMPS' own write_data has none)
    text = (tmp_path / "own_iso.data")
    pk.write_packing(text, iso)
    stripped = tmp_path / "iso.data"
    stripped.write_text("".join(line for line in text.read_text().splitlines(True)
                                if not line.startswith("#")))
    code, _, err = run_cli(["analyze", str(stripped), "--protocol", "isotropic"])
    assert code == 2 and "--contact" in err
    code, _, err = run_cli(["analyze", str(stripped), "--protocol", "isotropic",
                            "--contact", "harmonic"])
    assert code == 2 and "--pressure" in err
    got = _json(["analyze", str(stripped), "--protocol", "isotropic", "--contact", "harmonic",
                 "--pressure", "1e-3", "--json"])
    own = _json(["analyze", str(text), "--json"])
    for key in ISOTROPIC_KEYS:
        assert got[key] == own[key], key
    # without --protocol a data file is a pile (LAMMPS data files carry no boundary flags),
    # and the record says which reading it is
    assert _json(["analyze", str(stripped), "--stiffness", "1", "--json"])["protocol"] == \
        "gravity"


def test_isotropic_reading_refuses_gravity_only_options(packings, tmp_path):
    path = pk.write_packing(tmp_path / "p.xyz", packings["isotropic"])
    for extra in (["--stress"], ["--stiffness", "3"], ["--floor", "0"], ["--check"]):
        code, _, err = run_cli(["analyze", str(path), *extra])
        assert code == 2 and extra[0] in err, extra
    pile = pk.write_packing(tmp_path / "g.xyz", packings["gravity"])
    code, _, err = run_cli(["analyze", str(pile), "--pressure", "1e-3"])
    assert code == 2 and "--pressure" in err and "isotropic" in err


def test_a_foreign_extxyz_without_radius_or_box_is_refused(tmp_path):
    no_radius = tmp_path / "a.xyz"
    no_radius.write_text('2\nLattice="4 0 0 0 4 0 0 0 1" Properties=species:S:1:pos:R:3 '
                         'pbc="T T F"\nX 0 0 0\nX 1 1 0\n')
    with pytest.raises(ValueError, match="radius"):
        pk.read_packing(no_radius)
    no_box = tmp_path / "b.xyz"
    no_box.write_text("2\nProperties=species:S:1:pos:R:3:radius:R:1\nX 0 0 0 0.5\nX 1 1 0 0.5\n")
    with pytest.raises(ValueError, match="Lattice"):
        pk.read_packing(no_box)
    tilted = tmp_path / "c.xyz"
    tilted.write_text('2\nLattice="4 0 0 1 4 0 0 0 1" Properties=species:S:1:pos:R:3:radius:R:1'
                      '\nX 0 0 0 0.5\nX 1 1 0 0.5\n')
    with pytest.raises(ValueError, match="tilted"):
        pk.read_packing(tilted)


def test_bad_gsd_and_truncated_xyz_files_are_refused_naming_the_field(packings, tmp_path):
    hoomd = pytest.importorskip("gsd.hoomd")
    junk = tmp_path / "junk.gsd"
    junk.write_bytes(b"not a gsd file at all")
    with pytest.raises(ValueError, match=r"junk\.gsd: field 'gsd'"):
        pk.read_packing(junk)
    frame = hoomd.Frame()
    frame.configuration.box = [4, 4, 4, 0, 0, 0]
    frame.particles.N = 2
    frame.particles.position = [[0, 0, 0], [1, 1, 1]]
    frame.particles.types = ["A"]
    three_d = tmp_path / "3d.gsd"
    with hoomd.open(str(three_d), "w") as traj:
        traj.append(frame)
    with pytest.raises(ValueError, match="dimensions"):
        pk.read_packing(three_d)
    # a chunk declaring 2^40 values is refused from the index, before gsd allocates it
    good = bytearray(pk.write_packing(tmp_path / "p.gsd", packings["isotropic"]).read_bytes())
    index_at = int.from_bytes(good[8:16], "little")     # header: magic, index_location, ...
    good[index_at + 8:index_at + 16] = (1 << 40).to_bytes(8, "little")   # entry 0: frame, N
    bomb = tmp_path / "bomb.gsd"
    bomb.write_bytes(bytes(good))
    with pytest.raises(ValueError, match=r"bomb\.gsd: field 'gsd': corrupt.*beyond the end"):
        pk.read_packing(bomb)
    path = pk.write_packing(tmp_path / "p.xyz", packings["isotropic"])
    lines = path.read_text().splitlines(True)
    cut = tmp_path / "cut.xyz"
    cut.write_text("".join(lines[:-3]))
    with pytest.raises(ValueError, match=r"cut\.xyz.*truncated"):
        pk.read_packing(cut)
