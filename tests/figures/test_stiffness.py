"""Figure 10 (issue 18 and 12): the isotropic row, claim records whose verdicts follow from
their numbers, sample counts, and the β comparison as one claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isostat.figures import stiffness as fig10

pytestmark = pytest.mark.slow  # the test preset of figure 10 runs in test_reproduce already


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fig10")
    fig10.compute(fig10.PRESETS["test"], d, log=lambda *_: None)
    return d


def test_report_is_claim_records_that_do_not_contradict_the_paragraph(workdir):
    from isostat.figures.claims import VERDICTS, contradictions

    rep = fig10.claim_report(workdir)
    assert contradictions(rep) == []
    ids = [c.claim_id for c in rep.claims]
    for cid in ("isostatic", "beta_gravity", "iso_dz", "iso_phi_c", "iso_z_c", "iso_bulk",
                "iso_shear", "iso_ratio", "iso_rigidity", "iso_susceptibility",
                "beta_vs_isotropic"):
        assert cid in ids
    assert all(c.verdict in VERDICTS for c in rep.claims)
    assert rep.samples == {"gravity packings": 2, "isotropic packings": 2}
    # every sampled number states its sample count
    for c in rep.claims:
        if c.measured and c.claim_id != "seven_disks":
            assert c.samples, c.claim_id
    assert fig10.report(workdir).to_dict() == rep.to_dict()


def test_verdicts_follow_from_the_numbers(workdir):
    from isostat.figures.claims import within
    from isostat.figures.data import load_data
    from isostat.packing.jamming import PHI_C_PUBLISHED

    rep = fig10.claim_report(workdir)
    phi = rep.claim("iso_phi_c").measured[0]
    assert rep.claim("iso_phi_c").verdict == within(phi.value, phi.error, PHI_C_PUBLISHED[0],
                                                    target_error=PHI_C_PUBLISHED[1]).verdict
    a, _ = load_data(workdir)
    iso_top = int(np.sum(a["excess_contacts"][:, -1] == 0))
    assert rep.claim("isostatic").measured[0].value == iso_top
    assert rep.claim("iso_rigidity").measured[0].samples == 2


def test_figure_has_the_isotropic_row_and_isostatic_fraction_errors(workdir):
    from isostat.figures.data import load_data

    a, m = load_data(workdir)
    s = fig10._analyse(a, m)
    assert s["iso"] is not None and s["iso"]["samples"] == 2
    # bootstrap error of a fraction of 2 packings: 0 where all agree, > 0 where they split
    frac, err = s["iso_frac"], s["iso_frac_err"]
    assert np.all(err[(frac == 0) | (frac == 1)] == 0)
    assert np.all(err[(frac > 0) & (frac < 1)] > 0)
    assert math.isfinite(s["iso"]["scaling"].phi_c)


def test_report_says_the_moduli_are_the_packings_not_the_unstressed_networks(workdir):
    # B and G from the full Hessian; the unstressed network's G beside them, larger (the
    # report names no internal issue numbers any more)
    rep = fig10.claim_report(workdir)
    assert any("contact-force term" in s.text for s in rep.sentences)
    assert rep.numbers["iso_unstressed_over_packing_shear"] > 1
    assert "iso_shear_modulus_unstressed_exponent" in rep.numbers


def test_the_plot_and_the_report_analyse_the_data_once(workdir):
    fig10._analyse.memo.clear()
    fig10.plot(workdir)
    assert len(fig10._analyse.memo) == 1
    (digest, first), = fig10._analyse.memo.items()
    rep = fig10.report(workdir).to_dict()
    assert list(fig10._analyse.memo) == [digest] and fig10._analyse.memo[digest] is first
    fig10._analyse.memo.clear()                   # afresh: the same report
    assert fig10.report(workdir).to_dict() == rep
