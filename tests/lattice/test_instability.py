"""Critical overload, rearrangement cascades and the elastic active set (isostat.lattice.instability)."""

import math
from fractions import Fraction

import numpy as np
import pytest

from tests.tolerances import ROUNDING
from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice import _instability_reference as ref
from isostat.lattice.instability import (InstabilityTask, critical_overload, elastic_rearrangement,
                                         fit_depth_decay, rearrangement_cascade)
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.network import generate_network

#: Relative step around the critical overload for the literal (brute-force) check.
STEP = 1e-9


def _balance_tol(net):
    return ROUNDING * max(1.0, float(np.abs(net.forces).max()))


@pytest.mark.parametrize("seed,wd,row,col", [(0, 0.0, None, None), (10, 0.0, None, None),
                                             (1, 0.5, None, None),
                                             (2, 0.0, 12, 3), (3, 0.7, 9, 0), (4, 0.0, None, 7)])
def test_critical_overload_equals_brute_force(seed, wd, row, col):
    W, H = 8, 16
    net = generate_network(W, H, seed=seed, weight_disorder=wd)
    c = critical_overload(W, H, seed=seed, weight_disorder=wd, load_row=row, load_column=col)
    value, arg, row_min = ref.critical_overload_bruteforce(net, c.load_column, c.load_row)
    assert c.found == math.isfinite(value)
    if not c.found:         # no loaded bond is pushed toward tension (small networks)
        assert c.value == math.inf and not arg
        return
    if wd == 0.0:
        assert c.value == value                     # dyadic: bit for bit
    else:
        assert c.value == pytest.approx(value, rel=ROUNDING)
    assert (c.row, c.column, c.kind) in arg
    rows = np.arange(N_BOUNDARY_ROWS, c.load_row + 1)
    finite = np.isfinite(c.row_log10[rows])
    np.testing.assert_allclose(c.row_log10[rows][finite], np.log10(row_min[rows][finite]),
                               rtol=1e-12)
    # Where the pass finds no driven bond the subtraction may leave rounding-level
    # "responses" (random weights only): ratios beyond 1e12.
    assert np.all(row_min[rows][~finite] >= (1e12 if wd else np.inf))
    assert c.reaction == pytest.approx(net.total_weight(), rel=ROUNDING)


@pytest.mark.parametrize("seed", [1, 3, 9])
def test_critical_overload_is_where_a_loaded_bond_first_goes_tensile(seed):
    """The definition read literally: add Δw, re-solve with fixed configurations."""
    W, H = 8, 14
    net = generate_network(W, H, seed=seed, weight_disorder=0.5)
    c = critical_overload(W, H, seed=seed, weight_disorder=0.5)
    below = ref.tensile_bonds_after(net, c.load_column, c.load_row, c.value * (1 - STEP))
    above = ref.tensile_bonds_after(net, c.load_column, c.load_row, c.value * (1 + STEP))
    assert len(below) == 0
    assert [c.row, c.column, c.kind] in above.tolist()


@pytest.mark.parametrize("seed,row,col", [(0, None, None), (5, 10, 2), (11, None, 0)])
def test_rational_arithmetic_agrees_bit_for_bit(seed, row, col):
    W, H = 7, 13
    net = generate_network(W, H, seed=seed)
    c = critical_overload(W, H, seed=seed, load_row=row, load_column=col)
    forces, phi, best, arg = ref.critical_overload_exact(W, H, net.keys, c.load_column,
                                                         c.load_row)
    assert c.exact
    assert c.value == float(best)                   # correctly rounded exact rational
    assert (c.row, c.column, c.kind) in arg
    brute = ref.response_bruteforce(net, c.load_column, c.load_row)
    exact_phi = np.array([[[float(x) for x in s] for s in r] for r in phi])
    assert np.array_equal(brute, exact_phi)
    assert all(Fraction(brute[r, i, k]) == phi[r][i][k]
               for r in range(H) for i in range(W) for k in range(3))


def test_rescaling_is_exact():
    """Power-of-two rescaling of the response changes nothing but the exponent."""
    from isostat.lattice import _instability_kernels as ik
    from isostat.lattice.instability import _keys

    W, H = 10, 120
    k = _keys(4)
    out = []
    for rescale in (512, 1):
        rl = np.full(H, np.inf)
        bi, bf = np.zeros(4, dtype=np.int64), np.zeros(4)
        ik.critical_overload_stream(W, H, k[0], k[2], 0.5, 1.0, 0.0, H - 1, W // 2, rescale, rl,
                                    np.zeros(H, np.int64), np.zeros(H, np.int64), bi, bf)
        out.append((bi.copy(), math.ldexp(bf[0], -int(bf[1])), rl))
    assert out[1][0][3] > 0 and out[0][0][3] == 0
    assert np.array_equal(out[0][0][:3], out[1][0][:3])
    assert out[0][1] == out[1][1]
    np.testing.assert_allclose(out[0][2], out[1][2], rtol=1e-14)


def test_exact_flag_drops_when_values_outgrow_53_bits():
    c = critical_overload(200, 1500, seed=2)
    assert not c.exact
    assert c.log10 < -10


@pytest.mark.parametrize("seed,wd,dw", [(0, 0.0, 0.7), (1, 0.5, 3.0), (2, 0.0, 40.0),
                                        (6, 0.3, -0.5)])
def test_rearranged_network_is_compressive_and_balanced(seed, wd, dw):
    W, H = 10, 18
    cas = rearrangement_cascade(W, H, dw, seed=seed, weight_disorder=wd, store=True)
    net = cas.network
    assert cas.compressive and cas.min_force >= 0
    assert np.all(net.forces >= 0)
    assert np.abs(net.force_residual()).max() <= _balance_tol(net)
    assert cas.reaction == pytest.approx(net.total_weight(), rel=ROUNDING)
    base = generate_network(W, H, seed=seed, weight_disorder=wd)
    assert net.total_weight() == pytest.approx(base.total_weight() + dw, rel=ROUNDING)
    changed = (net.config != base.config)
    assert changed.sum() == cas.n_rearranged
    assert np.array_equal(changed.sum(axis=1), cas.row_rearranged)


@pytest.mark.parametrize("seed,dw", [(0, 0.5), (3, 5.0), (7, 100.0)])
def test_cascade_equals_plain_python_rule(seed, dw):
    W, H = 9, 15
    net = generate_network(W, H, seed=seed)
    cas = rearrangement_cascade(W, H, dw, seed=seed, store=True)
    cfg, f = ref.cascade_reference(net, W // 2, H - 1, dw)
    assert np.array_equal(cfg[N_BOUNDARY_ROWS:], cas.network.config[N_BOUNDARY_ROWS:])
    assert np.array_equal(f, cas.network.forces)


@pytest.mark.parametrize("seed", range(4))
def test_vanishing_overload_rearranges_nothing(seed):
    W, H = 12, 24
    for dw in (1e-300, 1e-12):
        assert rearrangement_cascade(W, H, dw, seed=seed, weight_disorder=0.5).n_rearranged == 0


@pytest.mark.parametrize("seed", range(4))
def test_unit_weights_below_critical_only_marginal_grains_change(seed):
    """With unit weights exact ties leave zero-force contacts; only those grains may
    change below the critical overload."""
    W, H = 12, 24
    c = critical_overload(W, H, seed=seed)
    base = generate_network(W, H, seed=seed)
    cas = rearrangement_cascade(W, H, 0.5 * c.value, seed=seed, store=True)
    changed = cas.network.config != base.config
    marginal = ((base.forces == 0) & base.has_bond()).any(axis=2)
    assert np.all(marginal[changed])
    assert cas.n_loaded == 0 and cas.loaded_depth_reach == -1


@pytest.mark.parametrize("seed", [1, 2, 5])
def test_cascade_starts_at_the_critical_bond(seed):
    W, H = 10, 20
    c = critical_overload(W, H, seed=seed, weight_disorder=0.5)
    lo = rearrangement_cascade(W, H, c.value * (1 - STEP), seed=seed, weight_disorder=0.5)
    hi = rearrangement_cascade(W, H, c.value * (1 + STEP), seed=seed, weight_disorder=0.5)
    assert lo.n_rearranged == 0
    assert hi.n_rearranged >= 1
    top = int(np.flatnonzero(hi.row_rearranged).max())
    assert top == c.row
    assert hi.n_loaded >= 1 and int(np.flatnonzero(hi.row_loaded).max()) == c.row
    assert hi.depth_reach >= c.depth


@pytest.mark.parametrize("seed,dw", [(0, 3.0), (4, 0.8), (9, 20.0)])
def test_elastic_active_set_equals_cascade_when_isostatic(seed, dw):
    W, H = 10, 12
    net = generate_network(W, H, seed=seed, weight_disorder=0.5)
    er = elastic_rearrangement(net, dw)
    cas = rearrangement_cascade(W, H, dw, seed=seed, weight_disorder=0.5, store=True)
    assert er.converged and er.n_stuck == 0
    assert np.array_equal(er.active, cas.network.has_bond())
    np.testing.assert_allclose(er.forces, cas.network.forces, atol=1e-9)
    assert er.n_rearranged == cas.n_rearranged
    assert er.n_loaded == cas.n_loaded and er.loaded_depth_reach == cas.loaded_depth_reach


@pytest.mark.parametrize("seed", [0, 3, 5, 7, 12])
def test_elastic_active_set_is_compression_only_and_balanced(seed):
    net = generate_network(12, 12, seed=seed, ov=0.15)
    er = elastic_rearrangement(net, 2.0)
    assert er.converged
    assert er.min_force >= -1e-9 * float(np.abs(er.forces).max())
    assert er.max_residual <= 1e-9
    assert er.n_rearranged >= 0


def test_bad_input_is_refused_by_name():
    with pytest.raises(ValueError, match="load_row"):
        critical_overload(6, 8, load_row=1)
    with pytest.raises(ValueError, match="load_column"):
        critical_overload(6, 8, load_column=6)
    with pytest.raises(ValueError, match="overload"):
        rearrangement_cascade(6, 8, -1.0)
    with pytest.raises(ValueError, match="overload"):
        InstabilityTask(6, 8, float("nan"))


def test_task_through_the_ensemble_engine_and_depth_fit():
    from isostat.ensemble.engine import run_ensemble

    task = InstabilityTask(16, 30, 1.0, profile=True)
    res = run_ensemble(task, 6, seed=3, options=EnsembleOptions(executor="serial"))
    lg = res.data["log10_critical"]
    assert lg.shape == (6,) and np.all(np.isfinite(lg))
    c = critical_overload(16, 30, seed=np.random.default_rng(
        np.random.SeedSequence(3, spawn_key=(2,))))
    assert lg[2] == c.log10
    fit = fit_depth_decay(res.data["row_log10_critical"], 29, depth_min=2)
    assert math.isfinite(fit.rate) and fit.samples == 6


# --------------------------------------------------------------------------- packings


@pytest.fixture(scope="module")
def small_packing():
    from isostat.packing.gravity import generate_packing

    return generate_packing(40, stiffness=1e5, seed=3)


@pytest.mark.parametrize("kind,size", [("weight", 1e-3), ("weight", 0.3), ("radius", 1e-3),
                                       ("radius", -2e-3)])
def test_packing_re_relaxation_meets_the_first_tolerance(small_packing, kind, size):
    from isostat.packing.gravity import packing_forces
    from isostat.packing.instability import perturb_packing

    r = perturb_packing(small_packing, kind, size)
    assert r.converged
    assert r.residual_after <= small_packing.force_tol
    assert r.force_tol == small_packing.force_tol
    # Independent check of the balance of the re-relaxed packing.
    assert np.abs(packing_forces(r.packing)).max() <= small_packing.force_tol
    assert r.perturbation_reach == max(r.opened_distance.max(initial=0.0),
                                       r.formed_distance.max(initial=0.0))
    assert r.contacts_opened == len(r.opened_distance)
    if kind == "weight":
        assert r.packing.weights[r.grain] == pytest.approx(small_packing.weights[r.grain] + size)


def test_small_packing_perturbation_is_linear(small_packing):
    """No contact change: displacements scale with the extra weight (linear response)."""
    from isostat.packing.instability import perturb_packing

    a = perturb_packing(small_packing, "weight", 1e-4)
    b = perturb_packing(small_packing, "weight", 2e-4)
    assert a.contacts_opened == a.contacts_formed == 0 == b.contacts_opened
    assert b.max_displacement == pytest.approx(2 * a.max_displacement, rel=1e-2)
    assert a.amplification == pytest.approx(b.amplification, rel=1e-2)
    assert a.null_changed == 0


def test_packing_perturbation_refuses_bad_input(small_packing):
    from isostat.packing.instability import PackingPerturbationTask, perturb_packing

    with pytest.raises(ValueError, match="kind"):
        perturb_packing(small_packing, "shear", 1e-3)
    with pytest.raises(ValueError, match="size"):
        perturb_packing(small_packing, "radius", 0.5)
    with pytest.raises(ValueError, match="size"):
        perturb_packing(small_packing, "weight", 0.0)
    with pytest.raises(ValueError, match="grain"):
        perturb_packing(small_packing, "weight", 1e-3, grain=40)
    with pytest.raises(ValueError, match="stiffness"):
        PackingPerturbationTask(20, -1.0, 1e-3)


# --------------------------------------------------------------------------- CLI


def test_instability_cli_json_contract(capsys):
    import json

    from isostat.cli import main

    assert main(["instability", "--width", "12", "--height", "20", "--overload", "0.5",
                 "--samples", "4", "--seed", "2", "--workers", "1", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("width", "height", "ov", "overload", "samples", "seed",
                "critical_overload_median", "critical_overload_log10_mean",
                "rearranged_sites_mean", "rearranged_depth_mean", "seconds"):
        assert key in rec
    lg = [critical_overload(12, 20, seed=np.random.default_rng(
        np.random.SeedSequence(2, spawn_key=(k,)))).log10 for k in range(4)]
    assert rec["critical_overload_log10_median"] == pytest.approx(float(np.median(lg)))
    sites = [rearrangement_cascade(12, 20, 0.5, seed=np.random.default_rng(
        np.random.SeedSequence(2, spawn_key=(k,)))).n_rearranged for k in range(4)]
    assert rec["rearranged_sites_mean"] == pytest.approx(float(np.mean(sites)))


def test_instability_cli_refuses_bad_input(capsys):
    from isostat.cli import main

    assert main(["instability", "--width", "8", "--height", "8", "--overload", "-2"]) == 2
    assert "overload" in capsys.readouterr().err
    assert main(["instability", "--width", "8", "--height", "8", "--overload", "1",
                 "--ov", "2"]) == 2


def test_packing_cli_perturb_weight(capsys):
    import json

    from isostat.cli import main

    main(["packing", "--grains", "30", "--stiffness", "1e5", "--seed", "1",
          "--perturb-weight", "0.01", "--json"])
    rec = json.loads(capsys.readouterr().out)
    for key in ("contacts_opened", "contacts_formed", "max_displacement", "perturbation_reach"):
        assert key in rec
    assert rec["perturbed_converged"] is True


@pytest.mark.slow
def test_task_on_a_process_pool_equals_serial_and_resumes(tmp_path):
    from isostat.ensemble.engine import run_ensemble

    task = InstabilityTask(20, 20, 0.5)
    a = run_ensemble(task, 6, 1, options=EnsembleOptions(executor="serial"))
    b = run_ensemble(task, 6, 1, resume_dir=tmp_path,
                     options=EnsembleOptions(executor="processes", workers=2, block_size=2))
    c = run_ensemble(task, 6, 1, resume_dir=tmp_path,
                     options=EnsembleOptions(executor="processes", workers=2, block_size=2))
    assert all(np.array_equal(a.data[k], b.data[k]) for k in task.per_sample)
    assert c.resumed_blocks == 3 and c.computed_blocks == 0
