"""The force-aware backbone, the contact definitions and the physics check (issue 29)."""

import json
import warnings

import numpy as np
import pytest

from isostat import packing as P
from isostat.cli import schemas
from isostat.cli import main
from isostat.elastic.framework import Framework
from isostat.figures.claims import VERDICTS
from isostat.packing.gravity import Packing
from isostat.packing.moduli import network_moduli


@pytest.fixture(scope="module")
def pile():
    return P.generate_packing(60, stiffness=1e7, seed=3)


def _hand_packing():
    """Grains 0 and 1 each on a grain (3, 4) resting on the floor; grain 2 between 0 and 1,
    held only by two collinear horizontal contacts: it cannot carry its weight (a force
    rattler with 2 contacts)."""
    pos = np.array([[1.0001, 1.4997], [2.9999, 1.4997], [2.0, 1.4997], [1.0001, 0.4999],
                    [2.9999, 0.4999]])
    d = np.ones(5)
    return Packing(positions=pos, diameters=d, weights=np.ones(5), width=8.0, stiffness=1e4,
                   polydispersity=0.0, seed=0, force_tol=1e-6, max_force_residual=0.0,
                   converged=True, steps=0, energy=0.0, uphill_rejections=0, stages=(1e4,),
                   stage_steps=(0,))


def test_gravity_pile_backbone_and_checks(pile):
    b = P.force_backbone(pile)
    assert b.moduli_allowed and b.reason == "ok"
    assert b.n_force_rattlers == 0 and b.floppy_modes == 0
    assert b.excess_contacts == b.n_redundant - b.floppy_modes
    assert b.n_redundant == b.pebble_redundant
    rows = P.packing_checks(pile, P.select_contacts(pile, "overlap"),
                            by_definition={d: P.select_contacts(pile, d)
                                           for d in ("overlap", "force")})
    assert {r.name: r.verdict for r in rows} == {
        "force_balance": "yes", "maxwell_calladine": "yes", "rank_vs_pebble_game": "yes",
        "stress_vs_virial": "yes",
        "virial_symmetry": "yes", "virial_load": "yes", "contact_definitions": "yes"}


def test_isotropic_backbone():
    ip = P.generate_isotropic_packing(64, 1e-3, seed=1)
    b = P.force_backbone(ip)
    assert b.floppy_modes == 0 and b.moduli_allowed
    assert b.excess_contacts == b.n_redundant
    verdicts = {r.name: r.verdict for r in P.packing_checks(ip, P.select_contacts(ip, "overlap"))}
    assert verdicts["virial_load"] == "yes" and verdicts["maxwell_calladine"] == "yes"
    assert verdicts["rank_vs_pebble_game"] == "not comparable"


def test_force_rattler_with_two_collinear_contacts():
    p = _hand_packing()
    c = P.select_contacts(p, "overlap")
    b = P.force_backbone(p, c)
    # the count rule keeps grain 2 (two contacts) ...
    assert not b.count_rattlers[2]
    # ... the force rule removes it (no compressive forces hold its weight), and then
    # grains 0 and 1 rest on the floor alone: rattlers by count
    assert b.force_rattlers[2]
    assert b.rattlers.all() and not b.moduli_allowed


def test_contact_definition_file_needs_a_dump(pile):
    with pytest.raises(ValueError, match="--forces"):
        P.select_contacts(pile, "file")
    with pytest.raises(ValueError, match="contact definition"):
        P.select_contacts(pile, "nonsense")


def test_floppy_moduli_warn():
    fw = Framework(positions=np.array([[0.0, 0.0], [0.5, 0.0]]), bonds=np.array([[0, 1]]),
                   period_x=1.0, period_y=1.0, stiffness=np.ones(1))
    with pytest.warns(RuntimeWarning, match="floppy"):
        m = network_moduli(fw, 1.0)
    assert np.isnan(m.bulk_modulus)


@pytest.mark.parametrize("suffix", ["csv", "npz"])
def test_cli_check_on_a_written_file(tmp_path, capsys, pile, suffix):
    path = tmp_path / f"pile.{suffix}"
    P.write_packing(path, pile)
    assert main(["analyze", str(path), "--check", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["contact_definition"] == "overlap"
    assert schemas.validate(rec, schemas.schema_for("analyze")) == []
    assert {c["name"] for c in rec["checks"]} >= {"force_balance", "contact_definitions"}
    assert rec["moduli_allowed"] is True
    assert main(["analyze", str(path), "--check", "--contact-definition", "force"]) == 0
    out = capsys.readouterr().out
    assert "verdict" in out and "force_balance" in out


def test_cli_file_definition_needs_forces(tmp_path, capsys, pile):
    path = tmp_path / "pile.csv"
    P.write_packing(path, pile)
    assert main(["analyze", str(path), "--contact-definition", "file"]) != 0


def test_check_verdicts_speak_the_report_claims_vocabulary():
    """`analyze --check` rows use the verdicts the report's claims use (no second vocabulary)."""
    p = P.generate_packing(40, stiffness=1e7, seed=2)
    rows = P.packing_checks(p, P.find_contacts(p))
    assert rows and {r.verdict for r in rows} <= set(VERDICTS)
