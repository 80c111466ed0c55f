import numpy as np
import pytest

from tests.tolerances import ROUNDING
from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice.geometry import CONFIG_L, CONFIG_R, CONFIG_S
from isostat.lattice.network import generate_network, network_from_config


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("disorder", [0.0, 0.6])
def test_forces_compressive_and_balanced(seed, disorder):
    net = generate_network(12, 20, seed=seed, weight_disorder=disorder, ov=0.1)
    assert (net.forces >= 0).all()
    scale = net.total_weight()
    assert np.abs(net.force_residual()).max() <= ROUNDING * scale
    assert net.boundary_reaction() == pytest.approx(net.total_weight(), rel=ROUNDING * 10)


def test_bond_count_and_overconstraints():
    net = generate_network(10, 14, seed=1, ov=0.3)
    n_free = 10 * 12
    assert net.bond_arrays().n_bonds == 2 * n_free + net.n_overconstrained
    assert 0 < net.n_overconstrained < n_free
    # the third (redundant) bond of an overconstrained site carries no force
    has = net.has_bond()
    three = has.sum(axis=2) == 3
    assert np.array_equal(three, net.overconstrained)
    assert np.all((net.forces[three] == 0).sum(axis=1) >= 1)


def test_configuration_frequencies():
    """S with probability p_sym; L and R share the rest equally (mirror symmetry)."""
    n = 0
    counts = {"S": 0, "L": 0, "R": 0}
    for seed in range(4):
        c = generate_network(200, 102, seed=seed).configuration_counts()
        for k in counts:
            counts[k] += c[k]
        n += 200 * 100
    sigma = np.sqrt(n * 0.25)
    assert abs(counts["S"] - n / 2) < 5 * sigma
    assert abs(counts["L"] - counts["R"]) < 5 * np.sqrt(n / 2)
    c = generate_network(100, 50, seed=0, p_sym=0.2).configuration_counts()
    assert abs(c["S"] - 0.2 * 4800) < 5 * np.sqrt(4800 * 0.16)


@pytest.mark.parametrize("p_sym", [0.0, 1.0])
def test_extreme_p_sym(p_sym):
    net = generate_network(8, 10, seed=0, p_sym=p_sym)
    free = net.config[2:]
    if p_sym == 1.0:
        assert (free == CONFIG_S).all()
    else:
        assert not (free == CONFIG_S).any()
    assert (net.forces >= 0).all()


@pytest.mark.parametrize("seed", range(3))
def test_numba_numpy_exact_generation_identical(seed):
    """Three routes give the same network bit for bit (dyadic forces)."""
    a = generate_network(7, 15, seed=seed, ov=0.2)
    b = generate_network(7, 15, seed=seed, ov=0.2, method="numpy")
    c = generate_network(7, 15, seed=seed, ov=0.2, method="rational")
    for name in ("config", "overconstrained", "forces", "weights"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert np.array_equal(getattr(a, name), getattr(c, name)), name


def test_numba_numpy_with_weight_disorder():
    a = generate_network(9, 12, seed=4, weight_disorder=0.5)
    b = generate_network(9, 12, seed=4, weight_disorder=0.5, method="numpy")
    assert np.array_equal(a.config, b.config)
    np.testing.assert_allclose(a.forces, b.forces, rtol=0, atol=ROUNDING * a.total_weight())


def test_same_seed_same_network_and_generator_seeds():
    a = generate_network(10, 10, seed=123)
    b = generate_network(10, 10, seed=123)
    c = generate_network(10, 10, seed=124)
    assert np.array_equal(a.config, b.config)
    assert not np.array_equal(a.config, c.config)
    g1 = generate_network(10, 10, seed=np.random.default_rng(7))
    g2 = generate_network(10, 10, seed=np.random.SeedSequence(7))
    assert np.array_equal(g1.config, g2.config)


def test_network_from_config_reproduces_generated_stresses():
    net = generate_network(9, 13, seed=8, weight_disorder=0.3)
    again = network_from_config(net.config, weights=net.weights)
    np.testing.assert_array_equal(again.forces, net.forces)


def test_network_from_config_rejects_tension():
    config = np.full((5, 3), CONFIG_R)      # R under zero horizontal force: pure D support
    config[4, 0] = CONFIG_S                 # pushes (2, 3) leftwards through its LL bond...
    config[3, 2] = CONFIG_R                 # ...so R there needs a tensile LR bond
    with pytest.raises(ValueError, match="tensile"):
        network_from_config(config)


def test_framework_export():
    net = generate_network(6, 8, seed=0, ov=0.2)
    fw = net.framework()
    b = net.bond_arrays()
    assert fw.n_joints == 48 and fw.n_bonds == b.n_bonds
    assert fw.fixed.sum() == 12
    np.testing.assert_allclose(fw.unit_vectors(), b.unit, atol=1e-12)


def test_mirror_is_an_involution_and_swaps_l_r():
    net = generate_network(8, 10, seed=2)
    m = net.mirrored()
    assert np.array_equal(m.mirrored().config, net.config)
    c, cm = net.configuration_counts(), m.configuration_counts()
    assert (c["S"], c["L"], c["R"]) == (cm["S"], cm["R"], cm["L"])
    assert np.abs(m.force_residual()).max() <= ROUNDING * net.total_weight()


@pytest.mark.parametrize("kwargs, match", [
    (dict(width=1, height=5), "width"),
    (dict(width=5, height=2), "height"),
    (dict(width=5.5, height=5), "width"),
    (dict(width=5, height=5, ov=1.5), "ov"),
    (dict(width=5, height=5, ov=-0.1), "ov"),
    (dict(width=5, height=5, p_sym=2), "p_sym"),
    (dict(width=5, height=5, weight=0), "weight"),
    (dict(width=5, height=5, weight_disorder=1.0), "weight_disorder"),
    (dict(width=5, height=5, method="magic"), "method"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        generate_network(**kwargs)


def test_l_r_configs_lean_with_the_force():
    """Where L or R was chosen, it follows the sign of the horizontal force (model §3)."""
    net = generate_network(30, 30, seed=5)
    # Horizontal force on a site = horizontal component of its support reactions.
    fx = (-np.sqrt(3) / 2) * net.forces[..., 1] + (np.sqrt(3) / 2) * net.forces[..., 2]
    assert np.all(fx[net.config == CONFIG_R] >= 0)
    assert np.all(fx[net.config == CONFIG_L] <= 0)


from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=60, deadline=None)
@given(width=st.one_of(st.integers(-5, 40), st.floats(-3, 40), st.text(max_size=3)),
       height=st.integers(-5, 40), ov=st.one_of(st.floats(-2, 3), st.just(float("nan"))),
       p_sym=st.one_of(st.floats(-2, 3), st.just(float("nan"))))
def test_any_bad_input_is_refused_with_the_parameter_named(width, height, ov, p_sym):
    """Either the network is generated, or a ValueError names an offending parameter."""
    try:
        net = generate_network(width, height, ov=ov, p_sym=p_sym, seed=0)
    except ValueError as exc:
        msg = str(exc)
        bad = []
        if not (isinstance(width, int) or (isinstance(width, float) and width.is_integer())) \
                or (isinstance(width, (int, float)) and width < 2):
            bad.append("width")
        if height < 3:
            bad.append("height")
        if not 0 <= ov <= 1:
            bad.append("ov")
        if not 0 <= p_sym <= 1:
            bad.append("p_sym")
        assert bad and any(name in msg for name in bad), (msg, bad)
    else:
        assert 2 <= net.width and 3 <= net.height and 0 <= ov <= 1 and 0 <= p_sym <= 1


# --- added by issue-12-networks


def test_zero_force_bonds_are_the_oblique_supports_of_vertically_loaded_sites():
    """Every exactly-zero bond force: an L/R site whose incoming force is vertical."""
    from isostat.ensemble.engine import run_ensemble
    from isostat.lattice.network import NetworkStatisticsTask, incoming_forces
    from isostat._random import sample_seed

    task = NetworkStatisticsTask(16, 16)
    d = run_ensemble(task, 3, 2, options=EnsembleOptions(executor="serial")).data
    assert np.all(d["n_negative"] == 0) and np.all(d["n_rule_violations"] == 0)
    assert np.all(d["n_zero"] > 0) and np.array_equal(d["n_zero"], d["n_zero_vertical_load"])
    for k in range(3):
        net = generate_network(16, 16, seed=sample_seed(2, k))
        # independent route for the top row: the load there is the weight alone, so each
        # L or R site of it has a zero oblique bond
        top = net.config[-1]
        assert d["n_zero_top"][k] == int(np.sum((top == CONFIG_L) | (top == CONFIG_R)))
        F = incoming_forces(net)
        assert np.allclose(F[-1], [0.0, -1.0])
        assert d["n_S"][k] + d["n_L"][k] + d["n_R"][k] == 16 * 14
