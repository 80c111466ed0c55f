"""Every field a command actually prints is described in ``isostat.cli.schemas``.

Each command runs on a tiny input in every mode that adds fields (``percolation --sweep``
with and without ``--sizes``, ``packing --perturb-weight`` and ``--protocol isotropic``,
``analyze --check --stress --chains --regions --susceptibility``, a trace, an isotropic
file, a sweep over comma lists); its JSON is walked field by field
(:func:`isostat.cli.schemas.undescribed`) and compared with the schema.  A field the
code emits and the schema does not describe fails here, naming the command and the
JSON pointer, so ``docs/cli-json.md`` cannot fall behind the code.
"""

import argparse
import json

import pytest

from isostat import packing
from isostat.cli import build_parser, schemas
from tests.cli_helpers import run_cli

#: One tiny invocation per mode; "{dir}" is a folder with the packing files below.
EMITTING = {
    "susceptibility": ["susceptibility", "--width", "8", "--height", "10", "--samples", "3"],
    "susceptibility sweep": ["susceptibility", "--width", "8", "--height", "10,12",
                             "--samples", "3"],
    "susceptibility --dim 3": ["susceptibility", "--dim", "3", "--width", "6", "--height", "14",
                               "--samples", "4", "--seed", "2"],
    "distribution --dim 3": ["distribution", "--dim", "3", "--width", "6", "--height", "14",
                             "--heights", "2,5,9", "--samples", "3"],
    "crossover": ["crossover", "--ov", "0.1,0.3", "--samples", "3", "--max-height", "10",
                  "--n-heights", "3", "--bootstrap", "10", "--workers", "1"],
    "distribution": ["distribution", "--width", "12", "--height", "16", "--heights", "3,9",
                     "--samples", "3"],
    "ladder": ["ladder", "--length", "6", "--ov", "0.3", "--samples", "3", "--bootstrap", "5"],
    "percolation --p": ["percolation", "--size", "4", "--p", "0.5,0.9", "--samples", "2"],
    "percolation --sweep": ["percolation", "--sweep", "--size", "6", "--samples", "3"],
    "percolation --sweep --sizes": ["percolation", "--sweep", "--sizes", "4,6", "--samples",
                                    "10"],
    "packing --rigidity": ["packing", "--grains", "5", "--rigidity"],
    "packing --perturb-weight": ["packing", "--grains", "6", "--perturb-weight", "0.5"],
    "packing isotropic": ["packing", "--protocol", "isotropic", "--grains", "16",
                          "--rigidity"],
    "network": ["network", "--width", "6", "--height", "6", "--displacement"],
    "rigidity --regions": ["rigidity", "--width", "6", "--height", "6", "--ov", "0.2",
                           "--regions"],
    "instability": ["instability", "--width", "8", "--height", "10", "--overload", "0.5",
                    "--samples", "2"],
    "info": ["info"],
    "analyze, every option": ["analyze", "{dir}/pile.npz", "--check", "--stress", "--chains",
                              "--regions", "--susceptibility"],
    "analyze --add-load": ["analyze", "{dir}/pile.npz", "--add-load", "3", "0", "1"],
    "analyze --remove-contact": ["analyze", "{dir}/pile.npz", "--remove-contact", "{i}", "{j}"],
    "analyze isotropic": ["analyze", "{dir}/box.npz"],
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("packings")
    for argv in (["packing", "--grains", "12", "--save", f"{d}/pile.npz"],
                 ["packing", "--protocol", "isotropic", "--grains", "16", "--save",
                  f"{d}/box.npz"]):
        code, _, err = run_cli(argv)
        assert code == 0, err
    c = packing.find_contacts(packing.read_packing(f"{d}/pile.npz").packing)
    k = next(k for k in range(c.n_contacts) if not c.is_floor[k])
    return {"dir": str(d), "i": str(c.i[k]), "j": str(c.j[k])}


def emitted(argv, files) -> dict:
    argv = [a.format(**files) for a in argv] + ["--json"]
    code, out, err = run_cli(argv)
    assert code == 0, f"isostat {' '.join(argv)}: exit {code}\n{err}"
    return json.loads(out)


@pytest.mark.parametrize("case", sorted(EMITTING))
def test_every_field_a_command_prints_has_a_description(case, files):
    doc = emitted(EMITTING[case], files)
    missing = schemas.undescribed(doc)
    assert not missing, (f"isostat {' '.join(EMITTING[case])} --json prints fields that "
                         f"isostat.cli.schemas does not describe: {missing} (add them with a "
                         "description, then regenerate docs/cli-json.md)")


def test_every_command_with_json_is_run_here():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    with_json = {n for n, p in sub.choices.items() if "--json" in p._option_string_actions}
    assert with_json <= {argv[0] for argv in EMITTING.values()}


def test_every_schema_field_has_a_description():
    missing = [f"{command}: {name}" for command, schema in schemas.SCHEMAS.items()
               for name, field, _ in schemas.fields(schema) if not field.get("description")]
    assert not missing


def test_the_walk_finds_an_unknown_field_and_a_missing_description():
    doc = {"schema_version": schemas.SCHEMA_VERSION, "command": "network", "warnings": [],
           "null_reasons": {}, "width": 4, "mystery": 1,
           "sweep_like": {"nested": 2}}
    assert schemas.undescribed(doc) == ["/mystery", "/sweep_like"]
    schema = {"properties": {"a": {"type": "object", "properties": {"b": {"type": "integer"}},
                                   "description": "an object"},
                             "m": {"type": "object", "description": "a map",
                                   "additionalProperties": {"type": "array"}},
                             "rows": {"type": "array", "description": "rows",
                                      "items": {"type": "object", "properties": {
                                          "x": {"description": "x"}}}}}}
    doc = {"a": {"b": 1}, "m": {"16": [1], "32": [2]}, "rows": [{"x": 1}, {"x": 2, "y": 3},
                                                               {"y": 4}]}
    assert schemas.undescribed(doc, schema) == ["/a/b", "/rows/1/y"]


def test_a_sweep_point_is_walked_with_its_commands_schema():
    doc = {"schema_version": schemas.SCHEMA_VERSION, "command": "ladder", "warnings": [],
           "null_reasons": {}, "sweep": {"axes": {"ov": [0.1, 0.2]}, "points": 2},
           "points": [{"length": 6, "ov": 0.1}, {"length": 6, "ov": 0.2, "new_field": 1}]}
    assert schemas.undescribed(doc) == ["/points/1/new_field"]
