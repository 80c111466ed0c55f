"""packing.write_vtu (VTK XML UnstructuredGrid) and isostat analyze --plot / --save-vtu."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from isostat import packing
from isostat.cli import main


@pytest.fixture(scope="module")
def pile(tmp_path_factory):
    p = packing.generate_packing(60, stiffness=1e7, seed=3)
    path = tmp_path_factory.mktemp("pile") / "pile.csv"
    packing.write_packing(str(path), p)
    return p, path


def _arrays(section):
    out = {}
    for el in section.findall("DataArray"):
        conv = float if el.get("type").startswith("Float") else int
        out[el.get("Name")] = np.array([conv(t) for t in (el.text or "").split()])
    return out


def test_write_vtu_reads_back(pile, tmp_path):
    p, _ = pile
    c = packing.find_contacts(p)
    a = packing.analyze_packing(p, c)
    ch = packing.force_chains(p, c)
    out = tmp_path / "p.vtu"
    info = packing.write_vtu(out, p, c, chains=ch, clusters=a, rattlers=a.count.rattlers)
    root = ET.parse(out).getroot()
    assert root.get("type") == "UnstructuredGrid" and root.get("byte_order") == "LittleEndian"
    piece = root.find("UnstructuredGrid/Piece")
    n, m, nf = p.n_grains, c.n_contacts, int(c.is_floor.sum())
    npts = int(piece.get("NumberOfPoints"))
    assert int(piece.get("NumberOfCells")) == m == info["cells"]
    assert npts == n + nf + info["image_points"] == info["points"]
    pd, cd = _arrays(piece.find("PointData")), _arrays(piece.find("CellData"))
    assert all(len(v) == npts for v in pd.values())
    assert all(len(v) == m for v in cd.values())
    np.testing.assert_array_equal(cd["force"], c.force)            # repr: bit-exact
    np.testing.assert_array_equal(cd["overlap"], c.overlap)
    np.testing.assert_array_equal(cd["chain_id"], ch.contact_chain)
    np.testing.assert_array_equal(cd["rigid_cluster"], packing.contact_rigid_clusters(a, c))
    np.testing.assert_array_equal(cd["floor"], c.is_floor)
    np.testing.assert_array_equal(pd["radius"][:n], 0.5 * p.diameters)
    np.testing.assert_array_equal(pd["grain_id"][:n], np.arange(n))
    np.testing.assert_array_equal(pd["rattler"][:n], a.count.rattlers)
    assert (pd["point_kind"][:n] == 0).all() and (pd["point_kind"][n:n + nf] == 1).all()
    pts = _arrays(piece.find("Points"))["Points"].reshape(-1, 3)
    np.testing.assert_array_equal(pts[:n, :2], p.positions)
    cells = _arrays(piece.find("Cells"))
    assert (cells["types"] == packing.vtk.VTK_LINE).all()
    np.testing.assert_array_equal(cells["offsets"], 2 * np.arange(1, m + 1))
    conn = cells["connectivity"].reshape(-1, 2)
    np.testing.assert_array_equal(conn[:, 0], c.i)
    # floor contacts end at a flagged floor point directly below their grain
    fl = np.asarray(c.is_floor)
    fpt = conn[fl, 1]
    assert (pd["point_kind"][fpt] == 1).all()
    np.testing.assert_array_equal(pts[fpt, 0], p.positions[c.i[fl], 0])
    assert (pts[fpt, 1] == 0).all()
    # every line is as long as its contact's branch vector: no line spans the periodic box
    length = np.hypot(*(pts[conn[:, 1], :2] - pts[conn[:, 0], :2]).T)
    assert length.max() < p.diameters.max() + 1e-9
    # an isostatic pile is one rigid cluster: every grain carries its label
    assert a.rigid_clusters == 1 and (pd["rigid_cluster"][:n] == 0).all()


def test_write_vtu_external_reader(pile, tmp_path):
    p, _ = pile
    c = packing.find_contacts(p)
    out = tmp_path / "p.vtu"
    packing.write_vtu(out, p, c)
    try:
        import meshio
    except ImportError:
        meshio = None
    if meshio is not None:
        mesh = meshio.read(out)
        assert len(mesh.points) >= p.n_grains
        assert sum(len(b.data) for b in mesh.cells if b.type == "line") == c.n_contacts
        return
    try:
        import vtk
    except ImportError:
        pytest.skip("neither meshio nor vtk is importable: only the xml.etree check ran")
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(out))
    r.Update()
    assert r.GetOutput().GetNumberOfCells() == c.n_contacts


def test_write_vtu_refuses_bad_arrays(pile, tmp_path):
    p, _ = pile
    c = packing.find_contacts(p)
    with pytest.raises(ValueError, match="chains"):
        packing.write_vtu(tmp_path / "x.vtu", p, c, chains=np.zeros(3, dtype=int))
    assert not (tmp_path / "x.vtu").exists()


def test_cli_plot_and_vtu(pile, tmp_path, capsys):
    _, path = pile
    png, vtu = tmp_path / "fig.png", tmp_path / "net.vtu"
    assert main(["analyze", str(path), "--plot", str(png), "--save", str(vtu),
                 "--json"]) == 0
    capsys.readouterr()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image
    img = matplotlib.image.imread(png)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    piece = ET.parse(vtu).getroot().find("UnstructuredGrid/Piece")
    assert int(piece.get("NumberOfCells")) == packing.find_contacts(packing.read_packing(
        str(path)).packing).n_contacts
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png", "net.vtu"]


@pytest.mark.parametrize("option", ["--plot", "--save", "--save-vtu"])
def test_cli_refuses_bad_paths(pile, tmp_path, capsys, option):
    _, path = pile
    named = "--save" if option.startswith("--save") else option
    for bad in [str(tmp_path), str(tmp_path / "missing" / "x.vtu")]:
        assert main(["analyze", str(path), option, bad]) == 2
        assert named in capsys.readouterr().err
    if option.startswith("--save"):
        assert main(["analyze", str(path), option, str(tmp_path / "net.txt")]) == 2
        assert ".vtu" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
