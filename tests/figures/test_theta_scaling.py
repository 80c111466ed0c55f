"""Figure 12 (θ(h), ρ, zero weight at large heights): its test preset end to end, and its rules."""

import math

import numpy as np
import pytest

from isostat.figures import claims as C
from isostat.figures import theta_scaling as fig
from isostat.figures.data import load_data
from isostat.figures.runner import estimated_resources, run_reproduce


@pytest.fixture(scope="module")
def fig12_dir(tmp_path_factory):
    """The compute stage of the test preset alone (the plot is tested in the slow test)."""
    out = tmp_path_factory.mktemp("fig12")
    fig.compute(fig.PRESETS["test"], out, log=lambda s: None)
    return out


@pytest.mark.slow
def test_figure12_runs_through_reproduce_and_plots(tmp_path):
    reports = run_reproduce(tmp_path, figures=[12], preset="test", workers=1)
    assert [r.number for r in reports] == [12]
    assert (tmp_path / "fig12_theta_scaling" / "figure.png").stat().st_size > 10_000


def test_figure12_report_judges_theta_rho_and_the_zero_weight_at_every_height(fig12_dir):
    a, m = load_data(fig12_dir)
    rep = fig.build_report(a, m)
    assert C.contradictions(rep) == []
    assert {c.claim_id for c in rep.claims} == {"theta_to_1", "rho_1", "zero_weight_any_height"}
    z = rep.claim("zero_weight_any_height")
    heights = fig.PRESETS["test"]["runs"][0]["heights"]
    assert len(z.measured) == len(heights)
    assert all(f"h = {h}" in z.reason for h in heights)
    for c in rep.claims:
        assert c.rule and c.verdict in C.VERDICTS


def test_figure12_zero_weight_verdict_follows_the_data(fig12_dir):
    a, m = load_data(fig12_dir)
    a = dict(a)
    cone = np.asarray(a["run0_cone_sites"])
    rng = np.random.default_rng(0)
    a["run0_zero"] = np.rint(cone * (0.47 + 0.01 * rng.standard_normal(cone.shape))).astype(int)
    assert fig.build_report(a, m).claim("zero_weight_any_height").verdict == "yes"
    z = a["run0_zero"].copy()
    z[:, 0] = np.rint(cone[:, 0] * 0.7)                  # one height off: "at any height" fails
    a["run0_zero"] = z
    assert fig.build_report(a, m).claim("zero_weight_any_height").verdict == "no"


def test_theta_to_one_rule():
    rising = [(1000, 0.92, 0.003, 0.02), (2000, 0.96, 0.001, 0.01), (3000, 0.977, 0.001, 0.007),
              (4000, 0.983, 0.0005, 0.005)]
    assert fig.theta_to_one_judgement(rising).verdict == "partly"     # up, not yet 1
    arrived = rising[:-1] + [(4000, 0.997, 0.002, 0.004)]             # 1.5σ_stat from 1
    assert fig.theta_to_one_judgement(arrived).verdict == "yes"
    # 1 only within the window systematic (2.5σ_stat, 1.1σ with it): partly, not yes
    nearly = rising[:-1] + [(4000, 0.995, 0.002, 0.004)]
    assert fig.theta_to_one_judgement(nearly).verdict == "partly"
    # no step resolved and θ 2.5σ from 1: the heights do not decide
    undecided = [(h, 0.95, 0.02, 0.0) for h in (3000, 4000, 5000, 6000)]
    assert fig.theta_to_one_judgement(undecided).verdict == "inconclusive"
    # a resolved step down: no
    falling = rising[:-1] + [(4000, 0.95, 0.001, 0.0)]
    assert fig.theta_to_one_judgement(falling).verdict == "no"
    flat = [(h, 0.9, 0.001, 0.002) for h in (1000, 2000, 3000, 4000)]
    assert fig.theta_to_one_judgement(flat).verdict == "no"
    assert fig.theta_to_one_judgement([]).verdict == "not comparable"
    early = [(h, 1.0, 0.01, 0.0) for h in (500, 1000, 2000)]     # not beyond the paper's h
    assert fig.theta_to_one_judgement(early).verdict == "not comparable"
    assert "σ_window" in fig.theta_to_one_judgement(rising).rule


def test_rho_rule_lets_the_window_spread_give_partly_at_most():
    assert fig.rho_judgement(1.02, 0.03, 0.5).verdict == "yes"
    # the h <= 10^4 numbers of the old window family: 2.1σ with its systematic
    assert fig.rho_judgement(2.45, 0.034, 0.69).verdict == "inconclusive"
    assert fig.rho_judgement(2.45, 0.034, 0.3).verdict == "no"
    assert fig.rho_judgement(2.66, 0.034, 1.13).verdict == "partly"
    assert fig.rho_judgement(2.45, 0.034, math.nan).verdict == "no"


def test_figure12_presets_reach_the_issue_heights_and_estimates_exist():
    paper = fig.PRESETS["paper"]["runs"]
    big = [r for r in paper if 10 ** 5 in r["heights"]]
    assert min(min(r["heights"]) for r in paper) == 50
    assert any(max(r["heights"]) >= 3 * 10 ** 4 and r["samples"] >= 100 for r in paper)
    assert big and all(r["samples"] >= 20 for r in big)
    quick = estimated_resources("quick", [12])
    assert 0 < quick.seconds < 30
    assert estimated_resources("paper", [12]).seconds > 3600
    assert math.isfinite(estimated_resources("paper", [12]).bytes)
