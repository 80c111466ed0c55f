"""``memoised_on_data``: a figure's plot and report analyse the same data once."""

import numpy as np

from isostat.figures.data import MEMO_ENTRIES, data_digest, memoised_on_data


def _counting():
    calls = []

    @memoised_on_data
    def analyse(a, m, *extra):
        calls.append(extra)
        return {"mean": a["x"].mean() + m["shift"], "rows": [a["x"].tolist()], "extra": extra}

    return analyse, calls


def test_equal_data_are_analysed_once_and_each_caller_gets_its_own_copy():
    analyse, calls = _counting()
    a, m = {"x": np.arange(5.0)}, {"shift": 1.0}
    first = analyse(a, m)
    first["rows"].append("changed by the plot")
    # the same values in fresh arrays (a second load_data) hit the memo
    second = analyse({"x": np.arange(5.0)}, {"shift": 1.0})
    assert len(calls) == 1
    assert second == {"mean": 3.0, "rows": [[0.0, 1.0, 2.0, 3.0, 4.0]], "extra": ()}


def test_other_values_dtypes_metadata_or_arguments_are_analysed_afresh():
    analyse, calls = _counting()
    a, m = {"x": np.arange(5.0)}, {"shift": 1.0}
    analyse(a, m)
    assert analyse({"x": np.arange(5.0) + 1e-12}, m)["mean"] == 2.0 + 1e-12 + 1.0
    analyse({"x": np.arange(5.0).astype(np.float32)}, m)
    analyse(a, {"shift": 2.0})
    analyse(a, m, "iso")
    assert len(calls) == 5
    analyse(a, m, "iso")
    assert len(calls) == 5


def test_only_the_last_results_are_kept():
    analyse, calls = _counting()
    m = {"shift": 0.0}
    for k in range(MEMO_ENTRIES + 1):
        analyse({"x": np.full(3, float(k))}, m)
    assert len(analyse.memo) == MEMO_ENTRIES
    analyse({"x": np.full(3, 0.0)}, m)             # the oldest was dropped: computed again
    assert len(calls) == MEMO_ENTRIES + 2


def test_the_digest_sees_names_shapes_and_bytes():
    base = data_digest({"x": np.zeros(4)}, {})
    assert data_digest({"y": np.zeros(4)}, {}) != base
    assert data_digest({"x": np.zeros((2, 2))}, {}) != base
    assert data_digest({"x": np.array([0.0, 0.0, 0.0, -0.0])}, {}) != base
    assert data_digest({"x": np.zeros(4)}, {}) == base
