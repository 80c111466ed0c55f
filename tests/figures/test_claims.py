"""isostat.figures.claims: verdicts computed from numbers, paragraphs that cannot contradict the table."""

import math

import pytest

from isostat.figures import claims
from isostat.figures.claims import Claim, FigureReport, Measured, Sentence


def test_within_thresholds():
    assert claims.within(0.98, 0.01, 0.98).verdict == "yes"
    assert claims.within(1.005, 0.01, 0.98).verdict == "partly"      # 2.5 σ
    j = claims.within(0.872, 0.014, 0.98)                             # 7.7 σ
    assert j.verdict == "no" and "7.7σ" in j.reason
    # A systematic error widens σ.
    assert claims.within(0.872, 0.014, 0.98, systematic=0.06).verdict == "yes"
    assert claims.within(math.nan, 0.1, 1.0).verdict == "not comparable"
    assert claims.within(1.0, math.nan, 1.0).verdict == "not comparable"


def test_one_sided_and_fraction_and_ordering():
    assert claims.at_least(0.5, 0.1, 0.0).verdict == "yes"
    assert claims.at_least(0.1, 0.1, 0.0).verdict == "partly"
    assert claims.at_least(-0.5, 0.1, 0.0).verdict == "no"
    assert claims.at_most(-0.5, 0.1, 0.0).verdict == "yes"
    # f > 0 with 2.5 % of the bonds at exactly zero: not "yes".
    j = claims.fraction_holds(975, 1000, what="bonds")
    assert j.verdict == "partly" and "97.50 %" in j.reason
    assert claims.fraction_holds(1000, 1000).verdict == "yes"
    assert claims.fraction_holds(0, 0).verdict == "not comparable"
    assert claims.ordered([1.0, 2.0, 3.0], [0.1, 0.1, 0.1]).verdict == "yes"
    assert claims.ordered([1.0, 1.05, 3.0], [0.1, 0.1, 0.1]).verdict == "partly"
    assert claims.ordered([3.0, 2.0, 1.0], [0.1, 0.1, 0.1]).verdict == "no"


def _report(verdict_in_text: str):
    c = Claim.judged("theta", "θ = 0.98", [Measured("θ", 0.872, 0.014, 40)],
                     claims.within(0.872, 0.014, 0.98))
    s = claims.says(c, yes="θ matches.", partly="θ is close.", no="θ is below 0.98.",
                    not_comparable="θ cannot be measured here.")
    free = Sentence(verdict_in_text)
    return c, s, FigureReport(5, "t", [c], [s, free])


def test_says_picks_the_verdicts_sentence_and_consistency_check():
    c, s, rep = _report("The window is set by the cutoff.")
    assert c.verdict == "no" and s.text == "θ is below 0.98." and s.asserts == "no"
    assert claims.contradictions(rep) == []
    # A free sentence that judges without naming a claim is caught ...
    _, _, bad = _report("θ is below the paper's 0.98, more than our errors.")
    assert any("free sentence" in m for m in claims.contradictions(bad))
    # ... and so is a sentence asserting another verdict than its claim's.
    wrong = FigureReport(5, "t", [c], [Sentence("θ matches.", about="theta", asserts="yes")])
    assert any("asserts 'yes'" in m for m in claims.contradictions(wrong))
    with pytest.raises(ValueError, match="no text for verdict"):
        claims.says(c, yes="only yes")


def test_records_validate_and_serialise():
    with pytest.raises(ValueError, match="verdict must be one of"):
        Claim("x", "p", (), "maybe", "r", "why")
    with pytest.raises(ValueError, match="both"):
        Sentence("text", about="x")
    c = Claim.judged("a", "p", [Measured("m", 1.0, math.nan, None), Measured("k", 2, 0.1, 7)],
                     claims.within(2.0, 0.1, 2.0))
    d = c.to_dict()
    assert d["measured"][0]["error"] is None and d["measured"][1]["samples"] == 7
    assert c.samples == [7] and "k = 2.000 ± 0.100 (n = 7)" in c.measurement
    with pytest.raises(ValueError, match="duplicate"):
        FigureReport(1, "t", [c, c], [])


# --- added by issue-12-report


def test_all_of_combines_case_verdicts():
    from isostat.figures.claims import all_of, at_least, not_comparable

    yes, no, mid = at_least(1.0, 0.1, 0.0), at_least(-1.0, 0.1, 0.0), at_least(0.1, 0.1, 0.0)
    nc = not_comparable("too small")
    assert (yes.verdict, no.verdict, mid.verdict) == ("yes", "no", "partly")
    assert all_of([yes, yes]).verdict == "yes"
    assert all_of([yes, mid]).verdict == "partly"
    assert all_of([yes, no, mid]).verdict == "no"
    assert all_of([yes, nc]).verdict == "partly"
    assert all_of([nc, nc]).verdict == "not comparable"
    j = all_of([yes, no], ["H = 12", "H = 24"], what="heights")
    assert "H = 24: no" in j.reason and "heights" in j.rule
    with pytest.raises(ValueError, match="labels"):
        all_of([yes], ["a", "b"])


def test_fits_line_uses_the_chi2_survival_probability():
    from isostat.figures.claims import fits_line

    # dof = 2: p = exp(-chi2 / 2) exactly (an independent closed form)
    for chi2_dof in (0.5, 2.5, 4.0, 8.0):
        j = fits_line(chi2_dof, 2)
        p = math.exp(-chi2_dof)
        assert f"p = {p:.2g}" in j.reason
        assert j.verdict == ("yes" if p >= 0.05 else "partly" if p >= 0.001 else "no")
    assert fits_line(1.0, 0).verdict == "not comparable"
    assert fits_line(math.nan, 3).verdict == "not comparable"
