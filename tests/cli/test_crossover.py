"""``isostat crossover``: the record's contract fields, refusals before work."""

import json

from isostat.cli import schemas
from tests.cli_helpers import run_cli

ARGV = ["crossover", "--ov", "0.1,0.3", "--samples", "3", "--max-height", "10", "--n-heights",
        "3", "--bootstrap", "10", "--workers", "1", "--json"]


def test_record_holds_the_issue_fields_per_point_and_validates():
    code, out, _ = run_cli(ARGV)
    assert code == 0
    rec = json.loads(out)
    assert schemas.validate(rec, schemas.schema_for("crossover")) == []
    assert [p["ov"] for p in rec["points"]] == [0.1, 0.3]
    for p in rec["points"]:
        assert {"ov", "saturation_length", "saturation_length_err", "log10_Dy_plateau",
                "samples"} <= set(p)
        assert p["samples"] == 3 and p["heights"] == rec["heights"]
    assert {"nu", "nu_err"} <= set(rec) and rec["bytes_per_worker"] > 0


def test_bad_ov_and_sizes_beyond_memory_are_refused_before_any_work():
    code, _, err = run_cli(["crossover", "--ov", "0,0.1", "--samples", "3"])
    assert code == 2 and "O_v" in err
    code, _, err = run_cli(["crossover", "--ov", "0.1,0.1", "--samples", "3"])
    assert code == 2 and "distinct" in err
    code, _, err = run_cli(["crossover", "--ov", "0.1", "--samples", "3",
                            "--max-height", "1000000"])
    assert code == 2 and "memory" in err and "--max-height" in err
