"""Estimates before work for ``isostat reproduce`` (issue 23): every figure has one, they grow
with the preset, the ``test`` preset's is near its measured time, and the command announces
before work and refuses only on memory (``--force-size`` lifts it)."""


import pytest

from isostat import figures
from isostat._validate import ResourceEstimate
from isostat.cli import _common
from isostat.figures import runner
from tests.cli_helpers import run_cli

#: Wall seconds of ``run_reproduce(preset="test", workers=1)``, all figures, measured on the
#: shared 2-core development machine (plots and reports included; 101 s with the lead sharing the cores), for the 10x check.
MEASURED_TEST_SECONDS = 101.0





def test_every_figure_module_has_an_estimate():
    for number, mod in runner.figure_modules().items():
        for preset in mod.PRESETS:
            est = mod.estimated_resources(mod.PRESETS[preset])
            assert isinstance(est, ResourceEstimate), (number, preset)
            assert est.bytes > 0 and est.seconds > 0, (number, preset)


def test_estimates_grow_from_test_to_quick_to_paper():
    est = {p: runner.estimated_resources(p) for p in ("test", "quick", "paper")}
    assert est["test"].seconds < est["quick"].seconds < est["paper"].seconds
    assert est["test"].bytes < est["quick"].bytes < est["paper"].bytes
    chosen = runner.estimated_resources("quick", [1, 4])
    assert chosen.seconds < est["quick"].seconds
    with pytest.raises(ValueError, match="unknown figure"):
        runner.estimated_resources("quick", [99])


def test_the_test_preset_estimate_is_within_10x_of_its_measured_time():
    s = runner.estimated_resources("test").seconds
    assert MEASURED_TEST_SECONDS / 10 <= s <= 10 * MEASURED_TEST_SECONDS, s


@pytest.fixture
def no_work(monkeypatch):
    calls = []
    monkeypatch.setattr(figures, "run_reproduce", lambda *a, **k: calls.append(k) or [])
    return calls


def test_reproduce_announces_the_estimate_before_any_work(monkeypatch, tmp_path, no_work):
    monkeypatch.setattr(_common, "SIZE_NOTICE_S", 0.0)        # everything is "long"
    argv = ["reproduce", "1", "--out", str(tmp_path / "o")]
    code, _, err = run_cli(argv)
    assert code == 0 and "warning: reproduce --preset quick (1, one core) needs about" in err
    assert len(no_work) == 1


def test_reproduce_refuses_only_on_memory_and_force_size_lifts_it(monkeypatch, tmp_path,
                                                                 no_work):
    monkeypatch.setattr(_common, "SIZE_TIME_LIMIT_S", 0.0)    # time is never refused
    argv = ["reproduce", "--preset", "paper", "--out", str(tmp_path / "o")]
    code, _, err = run_cli(argv)
    assert code == 0 and len(no_work) == 1, err
    monkeypatch.setattr(_common, "available_memory", lambda: 1.0)
    code, _, err = run_cli(argv)
    assert code == 2 and "more memory than" in err and "--preset" in err
    assert len(no_work) == 1                                  # refused before any work
    code, _, err = run_cli(argv + ["--force-size"])
    assert code == 0 and len(no_work) == 2, err
