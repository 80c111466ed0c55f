"""perturb_and_trace: removed contacts and added loads on isostatic and hyperstatic piles."""

import json
import subprocess
import sys

import numpy as np
import pytest

from isostat import packing
from isostat.elastic.linalg import compatibility_matrix


@pytest.fixture(scope="module")
def iso():
    p = packing.generate_packing(60, stiffness=1e7, seed=3)
    return p, packing.find_contacts(p)


@pytest.fixture(scope="module")
def soft():
    p = packing.generate_packing(60, stiffness=1e3, seed=3)
    return p, packing.find_contacts(p)


def test_isostatic_removal_makes_one_mechanism(iso):
    p, c = iso
    assert packing.rigidity_of_packing(p, c).isostatic
    cf = packing.contact_framework(p, c)
    rng = np.random.default_rng(0)
    for bar in rng.choice(cf.framework.n_bonds, 6, replace=False):
        a, b = cf.grain[cf.framework.bonds[bar]] if not cf.is_floor[bar] else \
            (cf.grain[cf.framework.bonds[bar, 0]], -1)
        t = packing.perturb_and_trace(p, c, remove_contact=(int(a), int(b)))
        assert t.floppy_before == 0 and t.floppy_after == 1
        assert not t.forces_defined and np.all(np.isnan(t.delta_force))
        assert np.isnan(t.max_delta_force)
        assert len(t.mechanism_grains) > 0 and len(t.clusters_lost) >= 1
        # the elastic null vector and the pebble game agree on who moves
        assert set(t.mechanism_grains) == set(t.floppy_region)


def test_isostatic_load_statics_and_superposition(iso):
    p, c = iso
    top = int(p.positions[:, 1].argmax())
    t1 = packing.perturb_and_trace(p, c, add_load=(top, 0.0, -0.01))
    t2 = packing.perturb_and_trace(p, c, add_load=(top, 0.0, -0.02))
    assert t1.forces_defined and t1.reason.startswith("isostatic")
    cf = packing.contact_framework(p, c)
    A = compatibility_matrix(cf.framework)
    dF = np.zeros(2 * cf.n_grains)
    dF[2 * int(np.flatnonzero(cf.grain == top)[0]) + 1] = -0.01
    assert np.abs(A.T @ t1.delta_force + dF).max() <= 1e-9 * 0.01
    assert t1.balance_residual <= 1e-9
    np.testing.assert_allclose(t2.delta_force, 2 * t1.delta_force, rtol=1e-9, atol=1e-15)
    assert t1.max_delta_force > 0 and len(t1.profile) == len(t1.profile_edges) - 1


def test_sideways_load_is_unbalanced(iso):
    p, c = iso
    t = packing.perturb_and_trace(p, c, add_load=(int(p.positions[:, 1].argmax()), 0.01, 0.0))
    assert not t.forces_defined and "sideways" in t.reason


def test_hyperstatic_redundant_removal_stays_rigid(soft):
    p, c = soft
    r = packing.rigidity_of_packing(p, c)
    assert r.n_redundant > 0 and r.rigid
    cf = packing.contact_framework(p, c)
    bar = int(np.flatnonzero(np.asarray(r.anchored.redundant)[1:])[0])
    a = int(cf.grain[cf.framework.bonds[bar, 0]])
    b = -1 if cf.is_floor[bar] else int(cf.grain[cf.framework.bonds[bar, 1]])
    t = packing.perturb_and_trace(p, c, remove_contact=(a, b))
    assert t.floppy_after == t.floppy_before == 0
    assert t.redundant_after == t.redundant_before - 1
    assert t.forces_defined and t.reason.startswith("hyperstatic")
    assert t.balance_residual <= 1e-9 and len(t.mechanism_grains) == 0
    assert t.delta_force[bar] == -cf.force[bar]


def test_cli_trace(iso, tmp_path):
    p, _ = iso
    path = tmp_path / "pile.npz"
    packing.write_packing(path, p)
    top = int(p.positions[:, 1].argmax())
    out = subprocess.run([sys.executable, "-m", "isostat.cli", "analyze", str(path), "--add-load",
                          str(top), "0", "-0.01", "--json"], capture_output=True, text=True,
                         check=True)
    doc = json.loads(out.stdout)
    assert doc["trace_perturbation"] == "add-load" and doc["trace_forces_defined"] is True
    assert doc["trace_balance_residual"] <= 1e-9
    c = packing.find_contacts(p)
    out = subprocess.run([sys.executable, "-m", "isostat.cli", "analyze", str(path),
                          "--remove-contact", str(int(c.i[0])), str(int(c.j[0])), "--json"],
                         capture_output=True, text=True, check=True)
    doc = json.loads(out.stdout)
    assert doc["trace_floppy_after"] == doc["trace_floppy_before"] + 1
    assert doc["trace_forces_defined"] is False and doc["trace_max_delta_force"] is None
