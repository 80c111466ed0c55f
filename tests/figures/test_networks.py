"""Figures 1, 2, 8 and 9 (issue 12): claim records computed from the numbers, paragraphs
that cannot contradict their tables, and the verdicts issue 12 found wrong."""

from __future__ import annotations

import importlib

import pytest

from isostat.figures import claims

FIGURES = {1: "ladder", 2: "model", 8: "pantographs", 9: "rigidity_backbone"}


@pytest.fixture(scope="module")
def reports(request, tmp_path_factory):
    """Test-preset reports of the four figures: from the session's reproduce run where the
    suite has one (tests/conftest.py), else computed here (compute + report, no plot)."""
    try:
        _, by_number = request.getfixturevalue("reproduce_test_run")
        return {n: by_number[n] for n in FIGURES}
    except pytest.FixtureLookupError:
        out = {}
        for number, name in FIGURES.items():
            mod = importlib.import_module(f"isostat.figures.{name}")
            wd = tmp_path_factory.mktemp(name)
            mod.compute(mod.PRESETS["test"], wd, log=lambda *_: None)
            out[number] = mod.report(wd)
        return out


@pytest.mark.parametrize("number", sorted(FIGURES))
def test_report_is_claim_records_with_samples_and_no_contradiction(reports, number):
    rep = reports[number]
    assert isinstance(rep, claims.FigureReport)
    assert claims.contradictions(rep) == []
    assert rep.samples and all(int(v) >= 1 for v in rep.samples.values())
    for c in rep.claims:
        assert c.verdict in claims.VERDICTS and c.rule and c.reason, c.claim_id
        assert c.measured, c.claim_id


@pytest.mark.parametrize("number", sorted(FIGURES))
def test_presets_leave_the_engine_to_the_runner(number):
    mod = importlib.import_module(f"isostat.figures.{FIGURES[number]}")
    src = open(mod.__file__).read()
    assert "isostat.figures.runner" not in src and "default_rng(0)" not in src
    for params in mod.PRESETS.values():
        assert not {"executor", "workers", "scheduler"} & set(params)


def test_figure2_f_positive_is_not_yes_while_bonds_carry_zero_force(reports):
    rep = reports[2]
    pos = rep.claim("positive")
    zero = next(m for m in pos.measured if m.name.startswith("share of bonds with f = 0"))
    assert zero.value > 0 and pos.verdict in ("partly", "no")
    assert rep.claim("compressive").verdict == "yes"
    # the zero-force bonds are all explained (vertically loaded L/R sites)
    explained = next(m for m in pos.measured if m.name.startswith("of them: oblique"))
    assert explained.value == rep.numbers["zero_force_bonds"]


def test_figure9_judges_crossings_only_where_measured_curves_cross(reports):
    rep = reports[9]
    for bc in ("open", "periodic"):
        c = rep.claim(f"crossing_{bc}")
        if c.verdict != "not comparable":
            assert c.measured and all(m.error > 0 for m in c.measured)
            assert "replicates cross" in c.reason
        pc = rep.claim(f"p_c_{bc}")
        # three sizes (test preset): the finite-size-scaling fit has one dof, never judged
        assert pc.verdict == "not comparable"
