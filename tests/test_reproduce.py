"""isostat reproduce: every figure's compute/plot/report stages, and the report files."""

import json
import math

import pytest

from isostat.reproduce import available_figures, run_reproduce


def _finite_numbers(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _finite_numbers(v)


@pytest.fixture(scope="module")
def test_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    reports = run_reproduce(out, preset="test")
    return out, reports


def test_every_available_figure_has_all_presets():
    for number, mod in available_figures().items():
        assert {"quick", "paper", "large", "test"} <= set(mod.PRESETS), mod.NAME
        assert mod.NUMBER == number


def test_every_figure_writes_data_png_and_rows(test_report):
    out, reports = test_report
    assert [r.number for r in reports] == sorted(available_figures())
    for rep in reports:
        mod = available_figures()[rep.number]
        d = out / f"fig{rep.number:02d}_{mod.NAME}"
        for f in ("data.npz", "data.json", "figure.png", "params.json"):
            assert (d / f).exists(), (mod.NAME, f)
        assert (d / "figure.png").stat().st_size > 5000
        assert rep.rows and rep.paragraph
        for row in rep.rows:
            assert row.claim and row.measurement and row.agreement
        assert all(math.isfinite(x) for x in _finite_numbers(rep.numbers)), mod.NAME


def test_report_files(test_report):
    out, reports = test_report
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    summary = json.loads((out / "report.json").read_text())
    for rep in reports:
        assert f"## Figure {rep.number}:" in md
        assert f"Figure {rep.number}:" in page
        for row in rep.rows:
            assert row.claim.replace("|", "\\|") in md
        assert str(rep.number) in summary
    assert page.count("data:image/png;base64,") == len(reports)


def test_resume_does_not_recompute(test_report, capsys):
    out, _ = test_report
    messages = []
    run_reproduce(out, figures=[2], preset="test", log=messages.append)
    assert any("not recomputed" in m for m in messages)


def test_unknown_figure_and_preset():
    with pytest.raises(ValueError, match="unknown figure"):
        run_reproduce("/tmp/never", figures=[99], preset="test")
    with pytest.raises(ValueError, match="preset"):
        run_reproduce("/tmp/never", preset="huge")


@pytest.mark.slow
def test_quick_preset_end_to_end(tmp_path):
    reports = run_reproduce(tmp_path, preset="quick")
    assert len(reports) == len(available_figures())
    for rep in reports:
        assert all(math.isfinite(x) for x in _finite_numbers(rep.numbers))
