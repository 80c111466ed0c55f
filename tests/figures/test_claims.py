"""isostat.figures.claims: verdicts computed from numbers, paragraphs that cannot contradict the table."""

import math

import pytest

from isostat.figures import claims
from isostat.figures.claims import Claim, FigureReport, Measured, Sentence


def test_within_thresholds():
    assert claims.within(0.98, 0.01, 0.98).verdict == "yes"
    # 2.5 σ: the errors admit both equality and a difference
    j = claims.within(1.005, 0.01, 0.98)
    assert j.verdict == "inconclusive" and "2.5σ" in j.reason
    assert "≤ 2σ_stat: yes" in j.rule and "≤ 3σ: inconclusive" in j.rule
    j = claims.within(0.872, 0.014, 0.98)                             # 7.7 σ
    assert j.verdict == "no" and "7.7σ" in j.reason
    # Agreement only thanks to a stated systematic is "partly", and the rule says so.
    j = claims.within(0.872, 0.010, 0.98, systematic=0.059)           # 10.8σ_stat, 1.8σ
    assert j.verdict == "partly" and "10.8σ_stat" in j.reason and "1.8σ" in j.reason
    assert "partly (only within the systematic)" in j.rule and "0.059" in j.rule
    # ... yes when the statistical error alone covers it, whatever the systematic
    assert claims.within(0.975, 0.010, 0.98, systematic=0.059).verdict == "yes"
    # ... inconclusive between 2σ and 3σ of the combined error, no beyond
    assert claims.within(0.872, 0.010, 0.98, systematic=0.04).verdict == "inconclusive"
    assert claims.within(0.872, 0.010, 0.98, systematic=0.02).verdict == "no"
    assert claims.within(0.872, 0.010, 0.98, systematic=math.nan).verdict == "no"
    assert claims.within(math.nan, 0.1, 1.0).verdict == "not comparable"
    assert claims.within(1.0, math.nan, 1.0).verdict == "not comparable"


def test_one_sided_and_fraction_and_ordering():
    assert claims.at_least(0.5, 0.1, 0.0).verdict == "yes"
    assert claims.at_least(0.1, 0.1, 0.0).verdict == "inconclusive"
    assert claims.at_least(-0.5, 0.1, 0.0).verdict == "no"
    assert claims.at_most(-0.5, 0.1, 0.0).verdict == "yes"
    # figure 6 row 2 (quick preset): a slope +0.0014 ± 0.0033 for "decreases"
    j = claims.at_most(0.0014, 0.0033, 0.0, digits=4)
    assert j.verdict == "inconclusive" and "inconclusive in between" in j.rule
    # figure 11 row 4: −2.00 ± 3.02 for "grows less"
    assert claims.at_most(-2.00, 3.02, 0.0).verdict == "inconclusive"
    # an exact count (error 0) decides by its value
    assert claims.at_most(0.0, 0.0, 0.0).verdict == "yes"
    assert claims.at_most(1.0, 0.0, 0.0).verdict == "no"


def test_a_universal_claim_is_judged_on_every_case():
    # figure 2: f > 0 on 96.99 % of the bonds is not "every bond"
    j = claims.fraction_holds(171086, 176400, what="bonds")
    assert j.verdict == "no" and "96.99 %" in j.reason and "171086 of 176400" in j.reason
    assert "a claim for every case" in j.rule
    assert claims.fraction_holds(1000, 1000).verdict == "yes"
    assert claims.fraction_holds(999, 1000).verdict == "no"
    assert claims.fraction_holds(0, 0).verdict == "not comparable"
    # a claim that may hold in part says so, with its threshold
    j = claims.fraction_holds(3, 4, partly=0.5, what="curves")
    assert j.verdict == "partly" and "≥ 0.5: partly" in j.rule
    assert claims.fraction_holds(1, 4, partly=0.5).verdict == "no"
    j = claims.fraction_holds(0, 4, partly=0.25, otherwise="inconclusive")
    assert j.verdict == "inconclusive" and "else inconclusive" in j.rule
    with pytest.raises(ValueError, match="otherwise"):
        claims.fraction_holds(1, 2, otherwise="partly")


def test_ordering_verdicts():
    assert claims.ordered([1.0, 2.0, 3.0], [0.1, 0.1, 0.1]).verdict == "yes"
    # some steps resolved, none reversed: holds in part
    j = claims.ordered([1.0, 1.05, 3.0], [0.1, 0.1, 0.1])
    assert j.verdict == "partly" and "0→1: unresolved (1 ± 0.1 → 1.05 ± 0.1)" in j.reason
    # no step resolved: the errors do not decide
    assert claims.ordered([1.0, 1.05, 1.1], [0.1, 0.1, 0.1]).verdict == "inconclusive"
    assert claims.ordered([3.0, 2.0, 1.0], [0.1, 0.1, 0.1]).verdict == "no"
    # figure 11 row 3: reach 0 ± 0 up to H = 200, 193 ± 31 at H = 400 — one jump
    j = claims.ordered([0.0, 0.0, 0.0, 0.0, 193.0], [0.0, 0.0, 0.0, 0.0, 31.0],
                       labels=[f"H = {h}" for h in (25, 50, 100, 200, 400)])
    assert j.verdict == "partly"
    assert j.reason.count("equal") == 3 and "H = 200→H = 400: resolved" in j.reason


def test_every_verdict_is_reachable_from_numbers():
    """Each verdict of the vocabulary comes out of some rule for some numbers."""
    reached = {
        claims.within(1.0, 0.1, 1.0).verdict,                         # yes
        claims.within(1.3, 0.1, 1.0, systematic=0.2).verdict,          # partly
        claims.within(1.25, 0.1, 1.0).verdict,                        # inconclusive
        claims.within(2.0, 0.1, 1.0).verdict,                         # no
        claims.within(math.nan, 0.1, 1.0).verdict,                    # not comparable
    }
    assert reached == set(claims.VERDICTS)
    for rule in (lambda v: claims.at_least(v, 0.1, 0.0),
                 lambda v: claims.ordered([0.0, v], [0.1, 0.1])):
        assert {rule(1.0).verdict, rule(0.05).verdict, rule(-1.0).verdict} == \
            {"yes", "inconclusive", "no"}
    assert claims.not_comparable("out of range").verdict == "not comparable"
    assert "inconclusive" in claims.VERDICTS and "not comparable" in claims.VERDICTS


def test_counts_print_as_integers():
    m = Measured("overconstrained bonds", 1784, samples=1, digits=0)
    assert m.text == "overconstrained bonds = 1784 (n = 1)"
    j = claims.within(1784, 0.0, 1784, digits=0)
    assert "2e+03" not in j.reason and j.verdict == "yes"
    j = claims.at_most(1784.0, 0.0, 2000.0, digits=0)
    assert "1784 ± 0 vs bound 2000" in j.reason
    assert claims.fmt_count(1784.0) == "1784" and claims.fmt_count(math.nan) == "n/a"


TEXTS = dict(yes="θ matches.", partly="θ is close within the systematic.",
             inconclusive="θ is two to three errors off.", no="θ is below 0.98.",
             not_comparable="θ cannot be measured here.")


def _report(verdict_in_text: str):
    c = Claim.judged("theta", "θ = 0.98", [Measured("θ", 0.872, 0.014, 40)],
                     claims.within(0.872, 0.014, 0.98))
    s = claims.says(c, **TEXTS)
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
    # says() needs a text for every verdict, the new ones included
    with pytest.raises(ValueError, match="no text for verdict"):
        claims.says(c, yes="only yes")
    without = {k: v for k, v in TEXTS.items() if k != "inconclusive"}
    with pytest.raises(ValueError, match=r"\['inconclusive'\]"):
        claims.says(c, **without)
    with pytest.raises(ValueError, match="unknown verdict key"):
        claims.says(c, maybe="?", **TEXTS)


@pytest.mark.parametrize("verdict", ["inconclusive", "not comparable", "partly"])
def test_the_contradiction_check_covers_the_new_verdicts(verdict):
    c = Claim("slope", "displacements decrease", (Measured("slope", 0.0014, 0.0033, 40),),
              verdict, "r", "0.0014 ± 0.0033 vs bound 0")
    ok = claims.says(c, **{k: f"Text for {k}." for k in TEXTS})
    assert ok.asserts == verdict and claims.contradictions(FigureReport(6, "t", [c], [ok])) == []
    # a constructed contradiction: the sentence asserts "yes" for this claim
    lie = Sentence("Displacements decrease.", about="slope", asserts="yes")
    msgs = claims.contradictions(FigureReport(6, "t", [c], [lie]))
    assert msgs and f"claim 'slope' is {verdict!r}" in msgs[0]
    # a sentence that asserts the verdict but still calls the claim confirmed
    if verdict != "partly":
        sly = Sentence("The slope confirms the paper.", about="slope", asserts=verdict)
        msgs = claims.contradictions(FigureReport(6, "t", [c], [sly]))
        assert msgs and "says it agrees or not" in msgs[0]
    # and a free sentence that calls it inconclusive without naming the claim
    free = Sentence("The decrease is inconclusive.")
    assert any("free sentence" in m for m in
               claims.contradictions(FigureReport(6, "t", [c], [ok, free])))


def test_unfilled_template_text_is_a_contradiction():
    c, s, _ = _report("")
    left = Sentence("A sentence with an unfilled {reason} in it.")
    msgs = claims.contradictions(FigureReport(1, "t", [c], [s, left]))
    assert any("unfilled template text '{reason}'" in m for m in msgs)
    fmt = Sentence("θ = {value:.3f}.")
    assert any("'{value:.3f}'" in m for m in claims.contradictions(FigureReport(1, "t", [c], [fmt])))
    # set notation and a bare brace are not templates
    plain = Sentence("The sets {1, 2} and { } are fine.")
    assert claims.contradictions(FigureReport(1, "t", [c], [s, plain])) == []
    with pytest.raises(ValueError, match="unknown field"):
        claims.says(c, **{**TEXTS, "no": "θ is {nonsense}."})


def test_claim_kinds():
    c = Claim.judged("a", "p", [], claims.within(1.0, 0.1, 1.0))
    assert c.kind == "paper claim" and c.to_dict()["kind"] == "paper claim"
    m = Claim.judged("b", "solver accurate", [], claims.within(1.0, 0.1, 1.0),
                     kind="method check")
    assert m.kind == "method check"
    with pytest.raises(ValueError, match="kind must be one of"):
        Claim.judged("c", "p", [], claims.within(1.0, 0.1, 1.0), kind="our claim")
    assert claims.KINDS == ("paper claim", "method check", "literature check", "our check")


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
    assert d["kind"] == "paper claim"
    with pytest.raises(ValueError, match="duplicate"):
        FigureReport(1, "t", [c, c], [])


# --- added by issue-12-report


def test_all_of_combines_case_verdicts():
    from isostat.figures.claims import all_of, at_least, not_comparable

    yes, no, mid = at_least(1.0, 0.1, 0.0), at_least(-1.0, 0.1, 0.0), at_least(0.1, 0.1, 0.0)
    nc = not_comparable("too small")
    assert (yes.verdict, no.verdict, mid.verdict) == ("yes", "no", "inconclusive")
    assert all_of([yes, yes]).verdict == "yes"
    assert all_of([yes, mid]).verdict == "partly"           # holds at some, undecided at others
    assert all_of([mid, mid]).verdict == "inconclusive"
    assert all_of([mid, nc]).verdict == "inconclusive"
    assert all_of([yes, no, mid]).verdict == "no"            # one counterexample
    assert all_of([yes, nc]).verdict == "partly"
    assert all_of([nc, nc]).verdict == "not comparable"
    j = all_of([yes, no], ["H = 12", "H = 24"], what="heights")
    assert "H = 24: no" in j.reason and "heights" in j.rule
    # figure 5: "weight 0.47 at any height", 0.696 ± 0.029 at h = 50 and 0.47 at h = 398
    j = all_of([claims.within(0.696, 0.029, 0.47), claims.within(0.48, 0.039, 0.47)],
               ["h = 50", "h = 398"], what="measured heights")
    assert j.verdict == "no" and "h = 50: no" in j.reason
    with pytest.raises(ValueError, match="labels"):
        all_of([yes], ["a", "b"])


def test_fits_line_uses_the_chi2_survival_probability():
    from isostat.figures.claims import fits_line

    # dof = 2: p = exp(-chi2 / 2) exactly (an independent closed form)
    for chi2_dof in (0.5, 2.5, 4.0, 8.0):
        j = fits_line(chi2_dof, 2)
        p = math.exp(-chi2_dof)
        assert f"p = {p:.2g}" in j.reason
        assert j.verdict == ("yes" if p >= 0.05 else "inconclusive" if p >= 0.001 else "no")
    assert fits_line(1.0, 0).verdict == "not comparable"
    assert fits_line(math.nan, 3).verdict == "not comparable"
