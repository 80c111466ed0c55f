"""Shared test settings.

Tolerances are derived from float64's machine epsilon and stated once here.
"""

import numpy as np

EPS = np.finfo(np.float64).eps
#: Force balance and virtual-work identities sum O(10) terms of magnitude up to
#: the total weight above a site; allow 64 ulps of that scale.
ROUNDING = 64 * EPS


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def reproduce_test_run(tmp_path_factory):
    """Every figure's ``test`` preset, run once per session: ``(out_dir, {number: report})``.

    The runner's own contradiction check is off here so that one inconsistent
    figure fails its own test (tests/test_report_claims.py), not every test
    that uses this run; tests/test_reproduce.py checks the runner refuses.
    """
    import isostat.figures.runner as rp

    out = tmp_path_factory.mktemp("reproduce")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rp, "check_report", lambda rep: None)
        reports = rp.run_reproduce(out, preset="test")
    return out, {rep.number: rep for rep in reports}
