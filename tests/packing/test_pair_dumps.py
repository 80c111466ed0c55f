"""Contacts from the files DEM users have: LAMMPS and LIGGGHTS ``dump local`` pair dumps.

A pile made by LAMMPS is re-read by a LAMMPS input written here (``read_data`` of the
pile, the same contact model, ``run 0``) that writes an atom dump and a ``dump local``
of ``compute pair/local`` with LAMMPS' own column names (``c_1[1] c_1[2] c_2[1]``),
and ``isostat analyze --contact-definition file --check --stress --chains`` reads
them.  Hand-written dumps cover LIGGGHTS' ``compute pair/gran/local`` column layout
and a tensile (cohesive, negative) contact force.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from isostat.cli import main
from isostat.packing import files as pio
from isostat.packing import select_contacts

STIFFNESS = 1e4

#: The LAMMPS input that writes the dumps from a ``write_data`` file of a pile.
LAMMPS_INPUT = """\
units lj
dimension 2
atom_style sphere
atom_modify map array
boundary p fm p
comm_modify vel yes
newton off
read_data {data}
pair_style gran/hooke {k!r} 0.0 0.0 0.0 0.0 0
pair_coeff * *
neighbor 0.2 bin
fix floor all wall/gran hooke {k!r} 0.0 0.0 0.0 0.0 0 yplane 0.0 NULL
fix grav all gravity 1.0 vector 0 -1 0
fix integ all nve/sphere
fix e2d all enforce2d
compute 1 all property/local patom1 patom2
compute 2 all pair/local force fx fy
dump pairs all local 1 {out}/pairs.dump c_1[1] c_1[2] c_2[1]
dump vec all local 1 {out}/vec.dump index c_1[1] c_1[2] c_2[2] c_2[3]
dump_modify pairs format float %.17g
dump_modify vec format float %.17g
dump atoms all custom 1 {out}/atoms.dump id type x y radius mass fx fy
dump_modify atoms format float %.17g sort id
run 0
"""


@pytest.fixture(scope="module")
def lammps_files(tmp_path_factory):
    lm = pytest.importorskip("isostat.packing.lammps")
    if not lm.lammps_available():  # pragma: no cover - the test extra installs it
        pytest.skip("LAMMPS not installed (pip install 'isostat[dem]')")
    out = tmp_path_factory.mktemp("lammps_pairs")
    run = lm.generate_packing_lammps(60, stiffness=STIFFNESS, seed=3, dump=str(out / "pile"))
    assert run.packing.converged
    script = out / "in.dumps"
    script.write_text(LAMMPS_INPUT.format(data=out / "pile.data", k=STIFFNESS, out=out))
    lammps = lm.load_lammps()
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.file(str(script))
    finally:
        lmp.close()
    return out


def _stress_from(pf):
    """Tension-positive Love–Weber stress of the file's contacts, computed here."""
    p, c = pf.packing, pf.contacts
    floor = c.j < 0
    jg = np.where(floor, 0, c.j)
    branch = p.positions[jg] - p.positions[c.i]
    branch[:, 0] -= p.width * np.round(branch[:, 0] / p.width)
    branch[floor] = np.column_stack([np.zeros(floor.sum()), -p.positions[c.i[floor], 1]])
    length = np.hypot(branch[:, 0], branch[:, 1])
    w = np.einsum("c,ci,cj->ij", c.force / length, branch, branch)
    area = p.width * float(np.max(p.positions[:, 1] + 0.5 * p.diameters))
    return -w / area


def test_lammps_default_column_names_are_read(lammps_files):
    head = (lammps_files / "pairs.dump").read_text().splitlines()[8]
    assert head == "ITEM: ENTRIES c_1[1] c_1[2] c_2[1]"
    named = pio.read_packing(lammps_files / "pile.dump", forces=lammps_files / "pile.pairs")
    for dump in ("pairs.dump", "vec.dump"):
        pf = pio.read_packing(lammps_files / "atoms.dump", forces=lammps_files / dump)
        assert pf.contacts_source == "force-dump"
        assert pf.cross_check.dump_pairs == named.cross_check.dump_pairs
        np.testing.assert_allclose(np.sort(pf.contacts.force), np.sort(named.contacts.force),
                                   rtol=1e-9, atol=1e-12)
        assert np.all(pf.contacts.force > 0)  # a repulsive pile


def test_cli_file_definition_checks_stress_and_chains(lammps_files, capsys):
    atoms, pairs = lammps_files / "atoms.dump", lammps_files / "pairs.dump"
    assert main(["analyze", str(atoms), "--forces", str(pairs), "--contact-definition",
                 "file", "--check", "--stress", "--chains", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["contact_definition"] == "file" and rec["contacts_source"] == "force-dump"
    checks = {c["name"]: c for c in rec["checks"]}
    assert all(c["verdict"] != "no" for c in rec["checks"]), rec["checks"]
    detail = checks["contact_definitions"]["detail"]
    for d in ("overlap", "force", "file"):
        assert f"{d} " in detail, detail
    assert checks["contact_definitions"]["verdict"] == "yes"
    # the whole-packing stress from the file's forces is the contact virial over the area
    pf = pio.read_packing(atoms, forces=pairs)
    s = _stress_from(pf)
    got = np.array([[rec["stress_xx"], rec["stress_xy"]], [rec["stress_xy"], rec["stress_yy"]]])
    np.testing.assert_allclose(got, s, rtol=1e-9, atol=1e-12 * abs(s).max())
    assert rec["chains"] >= 1


LIGGGHTS_ATOMS = """\
ITEM: TIMESTEP
100
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp fm pp
0 6
0 10
-0.5 0.5
ITEM: ATOMS id type x y radius mass
1 1 1.0 0.49 0.5 1.0
2 1 1.98 0.49 0.5 1.0
3 1 1.49 1.34 0.5 1.0
"""

#: ``compute pl all pair/gran/local pos id force`` + ``dump local ... c_pl[1] ... c_pl[12]``:
#: pos (6), id1 id2 periodic-flag, force on atom i (3); a zero-force neighbour last.
LIGGGHTS_PAIRS = """\
ITEM: TIMESTEP
100
ITEM: NUMBER OF ENTRIES
3
ITEM: BOX BOUNDS pp fm pp
0 6
0 10
-0.5 0.5
ITEM: ENTRIES {cols}
1.0 0.49 0 1.98 0.49 0 1 2 0 {f12} 0 0
1.98 0.49 0 1.49 1.34 0 2 3 0 {f23x} {f23y} 0
1.0 0.49 0 1.49 1.34 0 1 3 0 0 0 0
"""


def _liggghts(tmp_path, f12=-0.02, f23=0.3):
    a = tmp_path / "atoms.dump"
    a.write_text(LIGGGHTS_ATOMS)
    p = tmp_path / "pairs.dump"
    n = np.array([1.98 - 1.49, 0.49 - 1.34])
    n /= np.hypot(*n)  # from 3 to 2: the push on 2 of a repulsive contact
    cols = " ".join(f"c_pl[{k}]" for k in range(1, 13))
    # the force on atom 1 from 2 points from 2 to 1 (-x) when repulsive
    p.write_text(LIGGGHTS_PAIRS.format(cols=cols, f12=-f12, f23x=f23 * n[0], f23y=f23 * n[1]))
    return a, p


def test_liggghts_pair_gran_local_layout_and_a_tensile_force(tmp_path, capsys):
    a, p = _liggghts(tmp_path)
    with pytest.raises(ValueError, match="forces-columns"):
        pio.read_packing(a, forces=p)  # twelve unnamed columns: the layout must be named
    for spec in ("liggghts:pos,id,force", "liggghts:force,id,pos",
                 "skip,skip,skip,skip,skip,skip,id1,id2,skip,fx,fy,fz"):
        pf = pio.read_packing(a, forces=p, forces_columns=spec, stiffness=10.0)
        c = pf.contacts
        gg = c.j >= 0
        pairs = {(int(i), int(j)): f for i, j, f in zip(c.i[gg], c.j[gg], c.force[gg])}
        assert set(pairs) == {(0, 1), (1, 2)}  # the zero-force neighbour is no contact
        assert pairs[(0, 1)] == pytest.approx(-0.02)  # tensile: stays negative
        assert pairs[(1, 2)] == pytest.approx(0.3)
    file_c = pf.contacts
    force_c = select_contacts(pf.packing, "force", file_contacts=file_c)
    assert file_c.n_contacts - force_c.n_contacts == 1  # the tensile one is no force contact
    assert np.all(force_c.force > 0)
    assert main(["analyze", str(a), "--forces", str(p), "--forces-columns",
                 "liggghts:pos,id,force", "--stiffness", "10", "--contact-definition", "file",
                 "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["dump_pairs"] == 2 and rec["contacts_source"] == "force-dump"


def test_tensile_scalar_force_is_kept_negative(tmp_path):
    a, _ = _liggghts(tmp_path)
    a.write_text(LIGGGHTS_ATOMS.replace("3 1 1.49 1.34", "3 1 1.49 1.40"))
    p = tmp_path / "scalar.dump"
    body = LIGGGHTS_PAIRS.split("ITEM: ENTRIES")[0]
    # grains 1 and 2 overlap by 0.02 (tensile), 2 and 3 are 0.034 apart yet cohesive, 1 and 3 too
    p.write_text(body + "ITEM: ENTRIES c_1[1] c_1[2] c_2[1]\n1 2 -0.05\n2 3 -0.03\n1 3 -0.01\n")
    pf = pio.read_packing(a, forces=p, stiffness=10.0)
    gg = pf.contacts.j >= 0
    assert sorted(pf.contacts.force[gg].round(12).tolist()) == [-0.05, -0.03, -0.01]
    forced = select_contacts(pf.packing, "force", file_contacts=pf.contacts)
    assert int((forced.j >= 0).sum()) == 0  # f > 0 only
    # a repulsive force between separated grains is still refused
    p.write_text(body + "ITEM: ENTRIES c_1[1] c_1[2] c_2[1]\n1 2 0.1\n2 3 0.03\n1 3 -0.01\n")
    with pytest.raises(ValueError, match="apart"):
        pio.read_packing(a, forces=p, stiffness=10.0)


def test_bad_forces_columns_are_refused(tmp_path):
    a, p = _liggghts(tmp_path)
    with pytest.raises(ValueError, match="roles are"):
        pio.read_packing(a, forces=p, forces_columns="id1,id2,pressure")
    with pytest.raises(ValueError, match="LIGGGHTS keywords"):
        pio.read_packing(a, forces=p, forces_columns="liggghts:pos,heatFlux")
    with pytest.raises(ValueError, match="forces= too"):
        pio.read_packing(a, forces_columns="id1,id2,force")


def test_five_unnamed_columns_that_are_not_fx_fy_fz_must_be_named(tmp_path):
    a, _ = _liggghts(tmp_path)
    p = tmp_path / "five.dump"
    body = LIGGGHTS_PAIRS.split("ITEM: ENTRIES")[0]
    # compute pair/local force fx fy: the fifth column is fy, not a 2D fz
    p.write_text(body + "ITEM: ENTRIES c_1[1] c_1[2] c_2[1] c_2[2] c_2[3]\n"
                 "1 2 0.2 -0.2 0\n2 3 0.3 0.15 -0.26\n1 3 0.1 -0.05 -0.087\n")
    with pytest.raises(ValueError, match="forces-columns"):
        pio.read_packing(a, forces=p, stiffness=10.0)
    pf = pio.read_packing(a, forces=p, stiffness=10.0, forces_columns="id1,id2,force")
    assert sorted(pf.contacts.force[pf.contacts.j >= 0].round(12).tolist()) == [0.1, 0.2, 0.3]
