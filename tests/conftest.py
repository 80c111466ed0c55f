"""Shared fixtures (tolerances live in :mod:`tests.tolerances`, a module tests import)."""

import pytest


@pytest.fixture(scope="session")
def reproduce_test_run(tmp_path_factory):
    """Every figure's ``test`` preset, run once per session: ``(out_dir, {number: report})``.

    The runner's own contradiction check is off here so that one inconsistent
    figure fails its own test (tests/figures/test_report.py), not every test
    that uses this run; tests/figures/test_runner.py checks the runner refuses.
    """
    import isostat.figures.runner as rp

    out = tmp_path_factory.mktemp("reproduce")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rp, "check_report", lambda rep: None)
        reports = rp.run_reproduce(out, preset="test")
    return out, {rep.number: rep for rep in reports}
