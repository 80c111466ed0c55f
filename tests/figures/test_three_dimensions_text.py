"""Figure 14's θ sentence: no NaN template text when θ or its window systematic is missing."""

import math

from isostat.figures import three_dimensions


def _summary(theta, syst, windows):
    return {"theta": theta, "theta_err": 0.01, "fit_window": (1.0, 5.0) if math.isfinite(theta)
            else (math.nan, math.nan), "theta_syst": syst, "theta_windows": windows,
            "theta_reason": "" if math.isfinite(theta) else "2 non-empty bins in the window"}


def test_unfitted_theta_says_why_without_nan():
    text = three_dimensions._theta_text(_summary(math.nan, math.nan, 0))
    assert "nan" not in text
    assert "not fitted (2 non-empty bins in the window)" in text


def test_missing_window_systematic_is_said_not_printed_as_nan():
    text = three_dimensions._theta_text(_summary(0.91, math.nan, 1))
    assert "nan" not in text
    assert "0.910 ± 0.010" in text and "1 of the shifted and narrowed windows" in text


def test_fitted_theta_keeps_window_and_systematic():
    text = three_dimensions._theta_text(_summary(0.91, 0.04, 12))
    assert "fit window 1.00 .. 5.00" in text and "over 12 shifted and narrowed windows 0.04" in text
