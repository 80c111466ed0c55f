"""Packing files: readers on files LAMMPS writes itself, the plain format, refusals, analysis.

The LAMMPS files are written in the test by LAMMPS (``write_dump``,
``compute pair/local``, ``write_data``) from a packing that LAMMPS relaxed;
no hand-written fixture stands in for them.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from isostat import packing as pk
from isostat.packing import contacts as contacts_module
from isostat.packing import files as pio
from isostat.cli import main
from isostat.packing.analysis import RECORD_FIELDS, analyze_packing

lammps_mod = pytest.importorskip("isostat.packing.lammps")
if not lammps_mod.lammps_available():  # pragma: no cover - the test extra installs it
    pytest.skip("LAMMPS not installed (pip install 'isostat[dem]')", allow_module_level=True)

#: Overlaps and positions read back from a %.17g dump are exact to a few ulps of O(10).
READBACK_TOL = 64 * np.finfo(float).eps * 10


@pytest.fixture(scope="module")
def lammps_files(tmp_path_factory):
    """A 24-grain packing relaxed by LAMMPS and its files, full precision and %g."""
    d = tmp_path_factory.mktemp("lammps")
    full = lammps_mod.generate_packing_lammps(24, stiffness=1e3, seed=2, dump=str(d / "full"))
    short = lammps_mod.generate_packing_lammps(24, stiffness=1e3, seed=2, dump=str(d / "short"),
                                               digits=6)
    return d, full, short


def _pairs(c):
    return set(zip(c.i.tolist(), c.j.tolist()))


# ----------------------------------------------------------------------------- LAMMPS files

def test_lammps_dump_written_by_lammps_reads_back_the_packing(lammps_files):
    d, run, _ = lammps_files
    pf = pio.read_packing(d / "full.dump", stiffness=run.packing.stiffness)
    assert pf.format == "lammps-dump" and pf.overlap_tol == 0.0
    order = np.argsort(pf.ids)
    np.testing.assert_allclose(pf.packing.positions[order], run.packing.positions,
                               rtol=0, atol=READBACK_TOL)
    np.testing.assert_allclose(pf.packing.diameters[order], run.packing.diameters, rtol=1e-15)
    np.testing.assert_allclose(pf.packing.weights[order], run.packing.weights, rtol=1e-15)
    assert pf.packing.width == run.packing.width
    # the same contact network, and the file's residual is LAMMPS's converged one
    ref = pk.find_contacts(run.packing)
    relabel = pf.ids[...] - 1
    got = {(min(relabel[i], relabel[j]), max(relabel[i], relabel[j])) if j >= 0 else (relabel[i], -1)
           for i, j in zip(pf.contacts.i, pf.contacts.j)}
    assert got == _pairs(ref)
    assert pf.packing.max_force_residual <= run.packing.force_tol


def test_lammps_force_dump_contacts_cross_check_the_geometry(lammps_files):
    d, run, _ = lammps_files
    pf = pio.read_packing(d / "full.dump", forces=d / "full.pairs",
                          stiffness=run.packing.stiffness)
    c = pf.cross_check
    assert pf.contacts_source == "force-dump"
    assert c.dump_pairs == c.geometric_pairs == c.common and c.marginal == 0
    # LAMMPS' pair force is k * overlap: the same contact law as isostat's
    assert c.max_force_mismatch <= 1e-9 * run.packing.stiffness
    geo = pio.read_packing(d / "full.dump", stiffness=run.packing.stiffness)
    assert analyze_packing(pf.packing, pf.contacts).record() == \
        analyze_packing(geo.packing, geo.contacts).record()


def test_stiffness_is_estimated_from_the_force_dump(lammps_files):
    d, run, _ = lammps_files
    pf = pio.read_packing(d / "full.dump", forces=d / "full.pairs")
    assert pf.packing.stiffness == pytest.approx(run.packing.stiffness, rel=1e-9)


def test_six_digit_dump_uses_the_printing_resolution_and_agrees(lammps_files):
    d, _, run = lammps_files
    pf = pio.read_packing(d / "short.dump", forces=d / "short.pairs")
    # %g keeps 6 digits: positions of O(5) are printed to 5e-6
    assert 1e-6 < pf.overlap_tol < 1e-4
    # six digits cannot resolve the balance (k × 5e-6 per contact): LAMMPS' own fx fy are used
    assert pf.residual_source == "file-forces" and pf.packing.converged
    assert pf.packing.max_force_residual == pytest.approx(run.lammps_residual, rel=1e-4)
    # the stiffness estimated from six-digit forces and overlaps, to the printing resolution
    assert pf.packing.stiffness == pytest.approx(run.packing.stiffness, rel=1e-2)
    assert pf.cross_check.common + pf.cross_check.marginal == pf.cross_check.dump_pairs
    full = analyze_packing(run.packing).record()
    got = analyze_packing(pf.packing, pf.contacts).record()
    for key in ("grains", "contacts", "rattlers", "maxwell_count", "excess_contacts"):
        assert got[key] == full[key]


def test_lammps_data_file_written_by_lammps(lammps_files):
    d, run, _ = lammps_files
    pf = pio.read_packing(d / "full.data", stiffness=run.packing.stiffness)
    assert pf.format == "lammps-data"
    order = np.argsort(pf.ids)
    np.testing.assert_allclose(pf.packing.positions[order], run.packing.positions,
                               rtol=0, atol=READBACK_TOL)
    np.testing.assert_allclose(pf.packing.weights[order], run.packing.weights, rtol=1e-12)
    assert analyze_packing(pf.packing, pf.contacts).count.contacts == \
        pk.count_contacts(run.packing).contacts


def test_lammps_and_isostat_compute_the_same_residual(lammps_files):
    _, run, _ = lammps_files
    # LAMMPS' own conservative force (run 0) and isostat's kernel on the gathered state
    assert run.lammps_residual == pytest.approx(run.packing.max_force_residual,
                                                rel=1e-6, abs=1e-12)


# ----------------------------------------------------------------------------- refusals

def _lines(path):
    return path.read_text().splitlines(keepends=True)


def test_truncated_dump_is_refused_with_line_and_field(lammps_files, tmp_path):
    d, _, _ = lammps_files
    lines = _lines(d / "full.dump")
    bad = tmp_path / "cut.dump"
    bad.write_text("".join(lines[:15]))
    with pytest.raises(ValueError, match=r"cut\.dump:\d+: field 'ATOMS'.*truncated"):
        pio.read_packing(bad)
    bad.write_text("".join(lines[:6]))
    with pytest.raises(ValueError, match=r"cut\.dump:7: field 'BOX BOUNDS y'.*truncated"):
        pio.read_packing(bad, format="lammps-dump")


def test_malformed_dump_value_names_line_and_column(lammps_files, tmp_path):
    d, _, _ = lammps_files
    lines = _lines(d / "full.dump")
    parts = lines[11].split()
    parts[3] = "nan?"
    lines[11] = " ".join(parts) + "\n"
    bad = tmp_path / "bad.dump"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"bad\.dump:12: field 'y': expected a"):
        pio.read_packing(bad)


def test_dump_without_radius_or_with_side_walls_is_refused(lammps_files, tmp_path):
    d, _, _ = lammps_files
    lines = _lines(d / "full.dump")
    bad = tmp_path / "walls.dump"
    bad.write_text("".join(lines).replace("BOX BOUNDS pp fm pp", "BOX BOUNDS ff fm pp"))
    with pytest.raises(ValueError, match=r"walls\.dump:5: field 'BOX BOUNDS'.*periodic"):
        pio.read_packing(bad)
    bad.write_text("".join(lines).replace("x y radius mass", "x y rad mass"))
    with pytest.raises(ValueError, match=r"walls\.dump:9: field 'ATOMS'.*radius or diameter"):
        pio.read_packing(bad)


def test_force_dump_of_another_state_is_refused(lammps_files, tmp_path):
    d, _, _ = lammps_files
    lines = _lines(d / "full.pairs")
    # move one listed contact to a pair of grains that are far apart (ids 1 and the farthest)
    pf = pio.read_packing(d / "full.dump")
    far = int(pf.ids[np.argmax(np.abs(pf.packing.positions[:, 1]
                                      - pf.packing.positions[np.argsort(pf.ids)[0], 1]))])
    first = 9
    parts = lines[first].split()
    lines[first] = f"1 {far} {parts[2]}\n"
    bad = tmp_path / "bad.pairs"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=rf"bad\.pairs:{first + 1}: field 'force'.*apart"):
        pio.read_packing(d / "full.dump", forces=bad)
    # a dropped contact: the geometry has a deep overlap the dump does not list
    lines = _lines(d / "full.pairs")
    del lines[first]
    lines[3] = f"{int(lines[3]) - 1}\n"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"field 'entries'.*lists no force"):
        pio.read_packing(d / "full.dump", forces=bad)
    # unknown atom id, and a frame at another time step
    lines = _lines(d / "full.pairs")
    lines[first] = "1 999 1.0\n"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=rf"bad\.pairs:{first + 1}: field 'id'.*999"):
        pio.read_packing(d / "full.dump", forces=bad)
    lines = _lines(d / "full.pairs")
    lines[1] = "7\n"
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"field 'TIMESTEP'.*no frame at time step"):
        pio.read_packing(d / "full.dump", forces=bad)


def test_truncated_and_inconsistent_data_file_is_refused(lammps_files, tmp_path):
    d, _, _ = lammps_files
    lines = _lines(d / "full.data")
    start = next(i for i, line in enumerate(lines) if line.startswith("Atoms"))
    bad = tmp_path / "cut.data"
    bad.write_text("".join(lines[:start + 5]))
    with pytest.raises(ValueError, match=r"cut\.data:\d+: field 'Atoms'.*truncated"):
        pio.read_packing(bad)
    lines[start + 3] = lines[start + 3].replace(lines[start + 3].split()[2], "-1.0", 1)
    bad.write_text("".join(lines))
    with pytest.raises(ValueError, match=rf"cut\.data:{start + 4}: field 'diameter'"):
        pio.read_packing(bad)
    bad.write_text("".join(_lines(d / "full.data")).replace("Atoms # sphere", "Atoms # atomic"))
    with pytest.raises(ValueError, match=r"field 'Atoms'.*sphere"):
        pio.read_packing(bad)


def test_plain_format_refusals(tmp_path):
    p = _known_packing()
    good = pio.write_packing(tmp_path / "p.csv", p)
    lines = _lines(good)
    bad = tmp_path / "bad.csv"
    bad.write_text("".join(lines[:-1] + ["1.0,2.0\n"]))
    with pytest.raises(ValueError, match=rf"bad\.csv:{len(lines)}: field 'radius'.*expected 4"):
        pio.read_packing(bad)
    bad.write_text("".join(lines).replace("# periodic = x", "# periodic = none"))
    with pytest.raises(ValueError, match=r"bad\.csv:3: field 'periodic'"):
        pio.read_packing(bad)
    bad.write_text("".join(lines[:6]))
    with pytest.raises(ValueError, match=r"bad\.csv:7: field 'columns'.*truncated"):
        pio.read_packing(bad)
    np.savez(tmp_path / "bad.npz", positions=np.zeros((3, 2)), radii=np.ones(2),
             box=np.eye(2), floor=0.0)
    with pytest.raises(ValueError, match=r"bad\.npz: field 'radii'.*shape"):
        pio.read_packing(tmp_path / "bad.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk\.npz: field 'npz'"):
        pio.read_packing(tmp_path / "junk.npz")
    with pytest.raises(ValueError, match="format must be one of"):
        pio.read_packing(good, format="pdb")


# ----------------------------------------------------------------------------- known network

def _known_packing() -> pk.Packing:
    """Six unit disks, every overlap chosen: a rigid trio, a rattler, a floppy seam pair.

    Grains 0, 1 rest on the floor (overlap 0.01) touching (0.02); grain 2 sits
    in their groove (0.01 with each); grain 3 rests alone on the floor (a
    rattler); grains 4 and 5 touch across the periodic seam (0.01), each on
    the floor.
    """
    w = 6.0
    y0 = 0.49
    h = math.sqrt(0.99**2 - 0.49**2)
    pos = np.array([[2.0, y0], [2.98, y0], [2.49, y0 + h], [4.0, 0.495], [0.45, y0],
                    [w - 0.54, y0]])
    n = len(pos)
    return pk.Packing(positions=pos, diameters=np.ones(n), weights=np.ones(n), width=w,
                      stiffness=100.0, polydispersity=0.0, seed=0, force_tol=1e-6,
                      max_force_residual=float("nan"), converged=False, steps=0,
                      energy=float("nan"), uphill_rejections=0, stages=(100.0,),
                      stage_steps=(0,))


@pytest.mark.parametrize("suffix", ["csv", "npz"])
def test_contact_network_of_a_known_configuration_is_exact(tmp_path, suffix):
    pf = pio.read_packing(pio.write_packing(tmp_path / f"k.{suffix}", _known_packing()))
    c = pf.contacts
    got = dict(zip(zip(c.i.tolist(), c.j.tolist()), c.overlap.tolist()))
    want = {(0, 1): 0.02, (0, 2): 0.01, (1, 2): 0.01, (4, 5): 0.01,
            (0, -1): 0.01, (1, -1): 0.01, (3, -1): 0.005, (4, -1): 0.01, (5, -1): 0.01}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, abs=1e-14)
    a = analyze_packing(pf.packing, pf.contacts)
    assert a.count.rattlers.tolist() == [False, False, False, True, False, False]
    assert (a.count.contacts, a.count.maxwell_count, a.count.excess_contacts) == (8, 9, -1)
    # the seam pair slides as a whole: one mechanism besides the global translation
    assert (a.redundant_bonds, a.floppy_modes, a.isostatic) == (0, 1, False)


def test_redundant_bonds_are_the_self_stresses_of_the_real_network():
    # hyperstatic soft packing: pebble game with the anchor bar against the SVD rank
    p = pk.generate_packing(40, stiffness=1e3, seed=5)
    a = analyze_packing(p)
    assert a.count.excess_contacts > 0
    assert a.redundant_bonds == pk.self_stress_count(pk.contact_framework(p))
    assert a.floppy_modes == 0
    # one count: analyze reports the verdict of `isostat packing --rigidity` (exact rank here),
    # and the anchored pebble game it keeps for the clusters counts the same
    verdict = pk.rigidity_of_packing(p)
    assert verdict.method == "exact-rank"
    assert a.redundant_bonds == verdict.n_redundant
    assert (a.rigidity.n_redundant, a.rigidity.floppy_modes) == (a.redundant_bonds, 0)


@pytest.mark.parametrize("stiffness, seed", [(1e3, 5), (1e3, 6), (1e7, 3)])
def test_above_the_exact_limit_the_anchored_pebble_game_gives_the_same_count(
        monkeypatch, stiffness, seed):
    """The count switches route by size; on the same packing both routes must agree."""
    p = pk.generate_packing(60, stiffness=stiffness, seed=seed)
    exact = pk.rigidity_of_packing(p)
    monkeypatch.setattr(contacts_module, "EXACT_RANK_MAX_GRAINS", 10)
    pebble = pk.rigidity_of_packing(p)
    assert (exact.method, pebble.method) == ("exact-rank", "anchored-pebble-game")
    assert (pebble.n_redundant, pebble.floppy_modes, pebble.isostatic) == \
        (exact.n_redundant, exact.floppy_modes, exact.isostatic)
    assert analyze_packing(p).redundant_bonds == exact.n_redundant


# ----------------------------------------------------------------------------- CLI

@pytest.mark.parametrize("suffix", ["npz", "csv"])
def test_analyze_of_a_saved_packing_equals_its_record(tmp_path, capsys, suffix):
    out = tmp_path / f"p.{suffix}"
    assert main(["packing", "--grains", "30", "--stiffness", "1e5", "--seed", "4",
                 "--save", str(out), "--json"]) == 0
    made = json.loads(capsys.readouterr().out)
    assert main(["analyze", str(out), "--json"]) == 0
    read = json.loads(capsys.readouterr().out)
    for key in RECORD_FIELDS + ("stiffness", "width", "force_tol", "converged"):
        assert read[key] == made[key], key
    assert "seconds" in read


def test_analyze_options_and_png(tmp_path, capsys, lammps_files):
    d, _, _ = lammps_files
    png = tmp_path / "net.png"
    assert main(["analyze", str(d / "full.dump"), "--forces", str(d / "full.pairs"),
                 "--susceptibility", "--regions", "--png", str(png), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["contacts_source"] == "force-dump"
    assert rec["susceptibility"] > 0 and rec["overconstrained_regions"] == rec["redundant_bonds"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_analyze_refuses_bad_input_cleanly(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "missing.npz")]) == 2
    assert "no such file" in capsys.readouterr().err


# ----------------------------------------------------------------------------- issue 23: bad files

@pytest.fixture(scope="module")
def stiff_pile():
    """The default stiff pile (k = 1e6): real overlaps <= 1e-5 mean diameters."""
    return pk.generate_packing(50, seed=0)


def _write_dump(path, p, fmt, box=None):
    r = 0.5 * p.diameters
    xlo, xhi = box if box is not None else (0.0, p.width)
    with open(path, "w") as fh:
        fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{p.n_grains}\n"
                 "ITEM: BOX BOUNDS pp fm pp\n")
        fh.write(f"{xlo:{fmt}} {xhi:{fmt}}\n0 {p.positions[:, 1].max() + 2:{fmt}}\n-0.5 0.5\n"
                 "ITEM: ATOMS id type x y radius\n")
        for g, ((x, y), rr) in enumerate(zip(p.positions, r)):
            fh.write(f"{g + 1} 1 {x:{fmt}} {y:{fmt}} {rr:{fmt}}\n")
    return path


def _npz(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _plain(p):
    return dict(positions=p.positions, radii=0.5 * p.diameters, weights=p.weights,
                box=np.array([[0.0, p.width], [0.0, 20.0]]), periodic=np.array([True, False]),
                floor=0.0, stiffness=p.stiffness, force_tol=1e-6)


def _err(capsys, argv):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse refuses an option value itself
        rc = exc.code
    return rc, capsys.readouterr().err


def test_six_digit_dump_of_a_stiff_pile_is_refused_with_the_numbers(stiff_pile, tmp_path, capsys):
    # row 1: %.6g of coordinates ~7 resolves 5e-6, the overlaps are <= 1e-5
    path = _write_dump(tmp_path / "p6.dump", stiff_pile, ".6g")
    with pytest.raises(ValueError, match=r"p6\.dump: field 'x y radius'.*cannot resolve.*"
                       r"threshold 3e-05.*--contact-tol"):
        pio.read_packing(path)
    rc, err = _err(capsys, ["analyze", str(path), "--json"])
    assert rc == 2 and "overlap by at most" in err and "dump_modify format float" in err
    # an explicit threshold is accepted, with a warning naming both numbers, never isostatic
    with pytest.warns(pio.ResolutionWarning, match="3e-05"):
        pf = pio.read_packing(path, contact_tol=0.0)
    assert pf.overlap_tol == 0.0 and pf.contacts.n_contacts > 0


def test_full_precision_dump_without_stiffness_is_analysed(stiff_pile, tmp_path, capsys):
    # row 6: the pebble game does not need k; the susceptibility does and says which option
    path = _write_dump(tmp_path / "full.dump", stiff_pile, ".17g")
    assert main(["analyze", str(path), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert (rec["contacts"], rec["rattlers"], rec["isostatic"]) == (99, 0, True)
    rc, err = _err(capsys, ["analyze", str(path), "--susceptibility"])
    assert rc == 2 and "full.dump" in err and "--stiffness" in err


def test_zero_contacts_is_never_isostatic(stiff_pile):
    # shrunken grains touch nothing: rattlers only, no network, not isostatic
    apart = dataclasses.replace(stiff_pile, diameters=0.5 * stiff_pile.diameters)
    a = analyze_packing(apart)
    assert a.count.contacts == 0 and a.count.n_rattlers == 50 and not a.isostatic


@pytest.mark.parametrize("change, field", [
    (dict(floor=np.nan), "floor"), (dict(floor=-np.inf), "floor"),
    (dict(floor=-1e300), "floor"),
    (dict(weights=np.full(50, np.nan)), "weights"), (dict(weights=np.full(50, np.inf)), "weights"),
    (dict(force_tol=np.nan), "force_tol"), (dict(force_tol=-1.0), "force_tol"),
    (dict(stiffness=np.inf), "stiffness"),
    (dict(box=np.array([[-1e300, 1e300], [0.0, 1.0]])), "box"),
])
def test_non_finite_or_absurd_npz_geometry_is_refused(stiff_pile, tmp_path, capsys, change, field):
    # rows 2 and 10
    path = _npz(tmp_path / "bad.npz", **{**_plain(stiff_pile), **change})
    with pytest.raises(ValueError, match=rf"bad\.npz: field '{field}'"):
        pio.read_packing(path)
    rc, err = _err(capsys, ["analyze", str(path)])
    assert rc == 2 and "bad.npz" in err and field in err


def test_absurd_dump_box_and_options_are_refused(stiff_pile, tmp_path, capsys):
    # row 2: a box of [-1e308, 1e308]; --floor nan; options out of range (row 10)
    path = _write_dump(tmp_path / "box.dump", stiff_pile, ".17g", box=(-1e308, 1e308))
    rc, err = _err(capsys, ["analyze", str(path)])
    assert rc == 2 and "box.dump: field 'box'" in err
    good = _write_dump(tmp_path / "good.dump", stiff_pile, ".17g")
    rc, err = _err(capsys, ["analyze", str(good), "--floor", "nan"])
    assert rc == 2 and "--floor" in err
    for kw, option in (("force_tol", "--tol"), ("overlap_tol", "--overlap-tol"),
                       ("floor", "--floor"), ("stiffness", "--stiffness")):
        for bad in (float("nan"), -1.0 if kw != "floor" else float("inf")):
            with pytest.raises(ValueError, match=rf"{kw}=.*{option}"):
                pio.read_packing(good, **{kw: bad})


@pytest.mark.parametrize("change, field", [
    (dict(positions=np.zeros(3)), "positions"),
    (dict(floor=np.zeros(3)), "floor"),
    (dict(periodic=np.array(True)), "periodic"),
    (dict(periodic=np.array([True])), "periodic"),
    (dict(radii=np.array(["a"] * 50)), "radii"),
    (dict(weights=np.zeros((50, 2))), "weights"),
    ("coincident", "x y"),
])
def test_malformed_npz_or_coincident_grains_are_input_errors(stiff_pile, tmp_path, capsys,
                                                           change, field):
    # row 9: exit 2 with the array named, never an internal error
    arrays = _plain(stiff_pile)
    if change == "coincident":
        pos = arrays["positions"].copy()
        pos[1] = pos[0]
        change = dict(positions=pos)
    path = _npz(tmp_path / "bad.npz", **{**arrays, **change})
    rc, err = _err(capsys, ["analyze", str(path)])
    assert rc == 2 and f"bad.npz: field '{field}'" in err, err


def test_npz_bomb_is_refused_before_decompressing(tmp_path, capsys):
    # row 11: ~3 MB on disk, 3.2 GB declared; the zip directory and .npy header give it away
    import time
    import zipfile
    path = tmp_path / "bomb.npz"
    n = 200_000_000
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("positions.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (n, 2)})
            fh.write(bytes(1 << 24))
        for name, value in (("radii", np.ones(3)), ("box", np.eye(2)), ("floor", 0.0)):
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asarray(value))
    t0 = time.perf_counter()
    rc, err = _err(capsys, ["analyze", str(path)])
    assert rc == 2 and "field 'positions'" in err and "limit of 10000000" in err
    assert time.perf_counter() - t0 < 10
    # a small header in front of a large member: the zip directory's file_size gives it away
    lying = tmp_path / "lying.npz"
    with zipfile.ZipFile(lying, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, value in (("positions", np.zeros((3, 2))), ("box", np.eye(2)), ("floor", 0.0),
                            ("radii", np.ones(3))):
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asarray(value))
                if name == "radii":
                    fh.write(bytes(1 << 24))
    with pytest.raises(ValueError, match=r"lying\.npz: field 'radii': declares 16777\d+ bytes"):
        pio.read_packing(lying)
