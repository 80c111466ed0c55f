"""The LAMMPS engine: same physical set-up as isostat's packings, same contact statistics.

The cross-check relaxes the same initial states (same seeds, same random
stream) with LAMMPS' damped granular dynamics and with isostat's FIRE + Newton
over four decades of stiffness, and compares the seed averages of the excess
contact number and of the rattler fraction within their error bars.  The two
relaxations end in different local minima (inertia and damping pick the
basin), so single packings differ; the statistics must not.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isostat import packing as pk
from isostat.cli import main

lammps_mod = pytest.importorskip("isostat.packing.lammps")
if not lammps_mod.lammps_available():  # pragma: no cover - the test extra installs it
    pytest.skip("LAMMPS not installed (pip install 'isostat[dem]')", allow_module_level=True)

#: Cross-check set-up: small piles, many seeds, five stiffnesses over four decades.
N_GRAINS = 20
SEEDS = range(8)
STIFFNESSES = (1e2, 1e3, 1e4, 1e5, 1e6)
#: Agreement criterion: difference of means within this many combined standard errors.
SIGMAS = 3.0


def _sem(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(values.std(ddof=1) / math.sqrt(len(values)))


@pytest.fixture(scope="module")
def sweep():
    rows = {}
    for k in STIFFNESSES:
        ours, theirs = [], []
        for s in SEEDS:
            run = lammps_mod.generate_packing_lammps(N_GRAINS, stiffness=k, seed=s)
            assert run.packing.converged
            theirs.append(pk.count_contacts(run.packing))
            ours.append(pk.count_contacts(pk.generate_packing(N_GRAINS, stiffness=k, seed=s)))
        rows[k] = (ours, theirs)
    return rows


def test_excess_contacts_agree_with_isostat_over_four_decades(sweep):
    for k, (ours, theirs) in sweep.items():
        a = [c.excess_contacts for c in ours]
        b = [c.excess_contacts for c in theirs]
        bound = SIGMAS * math.hypot(_sem(a), _sem(b))
        assert abs(np.mean(a) - np.mean(b)) <= max(bound, 1.0 / len(SEEDS)), (k, a, b)


def test_rattler_fraction_agrees_with_isostat(sweep):
    # one sample per seed (its mean over the stiffnesses): packings of one seed at
    # different k are correlated, packings of different seeds are independent
    def per_seed(which):
        return [np.mean([sweep[k][which][s].n_rattlers / N_GRAINS for k in STIFFNESSES])
                for s in range(len(SEEDS))]
    a, b = per_seed(0), per_seed(1)
    assert abs(np.mean(a) - np.mean(b)) <= SIGMAS * math.hypot(_sem(a), _sem(b))


def test_lammps_packings_become_isostatic_as_stiffness_grows(sweep):
    soft = np.mean([c.excess_contacts for c in sweep[STIFFNESSES[0]][1]])
    stiff = np.mean([c.excess_contacts for c in sweep[STIFFNESSES[-1]][1]])
    assert soft >= 3.0 and stiff <= 0.25


def test_same_initial_state_as_isostat():
    # the engines share the random stream: same diameters for the same seed
    run = lammps_mod.generate_packing_lammps(6, stiffness=1e2, seed=11, force_tol=1e-3)
    ref = pk.generate_packing(6, stiffness=1e2, seed=11, force_tol=1e-3)
    np.testing.assert_array_equal(run.packing.diameters, ref.diameters)
    np.testing.assert_array_equal(run.packing.weights, ref.weights)
    assert run.packing.width == ref.width


def test_bad_parameters_are_refused_before_lammps_starts():
    for kwargs, name in (({"stiffness": -1.0}, "stiffness"), ({"polydispersity": 0.5},
                                                              "polydispersity"),
                         ({"force_tol": 0.0}, "force_tol"), ({"width": 1.0}, "width"),
                         ({"stiffness": 1e-2}, "too soft")):
        with pytest.raises(ValueError, match=name):
            lammps_mod.generate_packing_lammps(10, **kwargs)


def test_cli_engine_lammps_reports_the_same_record(capsys, tmp_path):
    out = tmp_path / "l.npz"
    assert main(["packing", "--engine", "lammps", "--grains", "12", "--stiffness", "1e3",
                 "--save", str(out), "--json"]) == 0
    made = json.loads(capsys.readouterr().out)
    assert made["engine"] == "lammps" and made["converged"]
    assert main(["analyze", str(out), "--json"]) == 0
    read = json.loads(capsys.readouterr().out)
    for key in ("grains", "contacts", "rattlers", "maxwell_count", "excess_contacts",
                "redundant_bonds", "isostatic", "rigid_clusters", "max_force_residual"):
        assert read[key] == made[key], key


@pytest.mark.slow
def test_mpi_route_runs_on_two_ranks_and_prints_one_record(tmp_path):
    mpirun = Path(sys.prefix) / "bin" / "mpirun"
    if not mpirun.exists():
        pytest.skip("no mpirun in this environment (the MPICH wheel provides one)")
    save = tmp_path / "p.npz"
    out = subprocess.run([str(mpirun), "-np", "2", sys.executable, "-m", "isostat.cli", "packing",
                          "--engine", "lammps", "--grains", "60", "--stiffness", "1e3", "--json",
                          "--save", str(save)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    records = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert len(records) == 1
    rec = records[0]
    assert rec["mpi_ranks"] == 2 and rec["converged"] and rec["grains"] == 60
    assert main(["analyze", str(save), "--json"]) == 0
