"""Love–Weber stress, fabric and force chains (isostat.packing.stress)."""

import numpy as np
import pytest

from isostat.packing import (Packing, PackingContacts, force_chains, generate_isotropic_packing,
                             generate_packing, packing_stress)


@pytest.fixture(scope="module")
def box():
    return generate_isotropic_packing(256, 1e-2, seed=5)


@pytest.fixture(scope="module")
def pile():
    return generate_packing(120, stiffness=1e6, seed=2)


def _hand_packing(positions, diameters=None, width=20.0):
    pos = np.asarray(positions, dtype=float)
    d = np.ones(len(pos)) if diameters is None else np.asarray(diameters, dtype=float)
    return Packing(positions=pos, diameters=d, weights=d**2, width=width, stiffness=1.0,
                   polydispersity=0.0, seed=0, force_tol=1e-6, max_force_residual=0.0,
                   converged=True, steps=0, energy=0.0, uphill_rejections=0, stages=(1.0,),
                   stage_steps=(0,))


def _hand_contacts(i, j, force, normal):
    force = np.asarray(force, dtype=float)
    return PackingContacts(i=np.asarray(i, dtype=np.int64), j=np.asarray(j, dtype=np.int64),
                           force=force, overlap=force.copy(),
                           normal=np.asarray(normal, dtype=float).reshape(-1, 2))


def _relative(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("which", ["box", "pile"])
def test_grain_moments_sum_to_the_contact_virial(request, which):
    s = packing_stress(request.getfixturevalue(which))
    assert _relative(s.moment.sum(axis=0), s.virial) < 1e-12
    # Σ A_i σ_i = A σ (the grain areas tile the packing's area)
    assert s.grain_area.sum() == pytest.approx(s.area, rel=1e-12)
    assert _relative((s.grain_area[:, None, None] * s.grain_stress).sum(0), s.area * s.stress) \
        < 1e-12
    assert abs(s.stress[0, 1] - s.stress[1, 0]) <= 1e-14 * np.abs(s.stress).max()
    assert np.all(np.abs(s.grain_stress[:, 0, 1] - s.grain_stress[:, 1, 0])
                  <= 1e-14 * np.abs(s.grain_stress).max())


def test_isotropic_pressure_is_the_packings_own(box):
    s = packing_stress(box)
    assert s.pressure > 0                                     # compressive positive
    assert s.stress[0, 0] < 0 and s.stress[1, 1] < 0          # tension positive
    assert s.pressure == pytest.approx(box.internal_pressure, rel=1e-12)
    assert abs(s.pressure - box.pressure) <= box.pressure_tol * box.pressure
    # a random isotropic packing: small fabric and stress anisotropy
    assert s.fabric_anisotropy < 0.1
    assert np.trace(s.fabric) == pytest.approx(1.0, rel=1e-14)


def test_pile_stress_obeys_the_virial_theorem_of_gravity(pile):
    s = packing_stress(pile)
    # in force balance, -W_yy = Σ w_i y_i (contacts, floor included, carry the weights)
    wy = np.sum(pile.weights * pile.positions[:, 1])
    bound = pile.max_force_residual * np.sum(pile.positions[:, 1]) + 1e-12 * wy
    assert abs(-s.virial[1, 1] - wy) <= bound
    assert s.stress[1, 1] < 0 and s.pressure > 0
    assert 0 <= s.fabric_angle < 180


def test_hand_built_fabric_is_exact():
    pos = [(2.0, 5.0), (3.0, 5.0), (2.0, 6.0), (7.0, 0.5), (7.6, 1.3)]
    p = _hand_packing(pos)
    c = _hand_contacts([0, 0, 3, 3], [1, 2, -1, 4], [1.0, 2.0, 3.0, 4.0],
                       [(1, 0), (0, 1), (0, -1), (0.6, 0.8)])
    s = packing_stress(p, c)
    expected = np.array([[1.36, 0.48], [0.48, 2.64]]) / 4
    np.testing.assert_allclose(s.fabric, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.grain_fabric[0], [[0.5, 0], [0, 0.5]], atol=1e-15)
    np.testing.assert_allclose(s.grain_fabric[1], [[1, 0], [0, 0]], atol=1e-15)
    lam = np.linalg.eigvalsh(expected)
    assert s.fabric_anisotropy == pytest.approx(2 * (lam[1] - lam[0]), rel=1e-14)
    v = np.linalg.eigh(expected)[1][:, 1]
    assert s.fabric_angle == pytest.approx(np.degrees(np.arctan2(v[1], v[0])) % 180, abs=1e-12)
    # floor contact of grain 3: the floor pushes up at the floor point below the centre
    assert s.moment[3, 1, 1] == pytest.approx(-3.0 * 0.5 + -4.0 * 0.8 * 0.8 * 0.5, rel=1e-14)


def _chain(forces, theta=np.radians(30.0), spacing=0.99, spectators=10):
    u = np.array([np.cos(theta), np.sin(theta)])
    chain = np.array([5.0, 8.0]) + np.arange(5)[:, None] * spacing * u
    others = np.column_stack([1.0 + 1.5 * np.arange(spectators), np.full(spectators, 15.0)])
    p = _hand_packing(np.vstack([chain, others]), width=30.0)
    c = _hand_contacts(np.arange(4), np.arange(1, 5), forces, np.tile(u, (4, 1)))
    return p, c, u


def test_a_straight_chain_of_five_disks_is_one_chain_of_length_five():
    p, c, u = _chain([1.0, 1.0, 1.0, 1.0])
    s = packing_stress(p, c)
    # interior grains: -f (2 (r - δ/2)) u ⊗ u per grain; ends half of it
    np.testing.assert_allclose(s.moment[2], -2 * (0.5 - 0.005) * np.outer(u, u), atol=1e-14)
    np.testing.assert_allclose(np.abs(s.principal_direction[:5] @ u), 1.0, atol=1e-12)
    ch = force_chains(p, c)
    assert ch.n_chains == 1 and ch.lengths.tolist() == [5]
    assert ch.contact_chain.tolist() == [0, 0, 0, 0]
    assert ch.grain_chain.tolist() == [0] * 5 + [-1] * 10
    assert ch.grains_in_chains == pytest.approx(5 / 15)
    assert ch.record() == {"chains": 1, "chain_length_mean": 5.0, "chain_length_max": 5,
                           "strong_contact_share": 0.0, "grains_in_chains": 5 / 15}


def test_a_tensile_contact_breaks_the_chain():
    p, c, _ = _chain([2.0, 1.0, -1.0, 1.0])
    ch = force_chains(p, c)
    assert ch.n_chains == 0 and ch.length_max == 0 and np.isnan(ch.length_mean)
    assert np.all(ch.contact_chain == -1)
    # the tensile contact is never strong either; mean over compressive contacts is 4/3
    assert ch.strong.tolist() == [True, False, False, False]
    assert force_chains(p, c, min_length=2).lengths.tolist() == [2]


def test_pile_force_chains_exist_and_are_deterministic(pile):
    a, b = force_chains(pile), force_chains(pile)
    assert a.n_chains > 0 and np.all(a.lengths >= 3)
    assert np.array_equal(a.contact_chain, b.contact_chain)
    assert np.array_equal(a.lengths, b.lengths)
    assert np.array_equal(np.bincount(a.grain_chain[a.grain_chain >= 0]), a.lengths)
    links = a.contact_chain >= 0
    c = packing_stress(pile).contacts
    assert np.all(c.j[links] >= 0) and np.all(c.force[links] > 0)
    assert 0 < a.strong_contact_share < 1 and 0 < a.grains_in_chains < 1
    assert a.grains_in_chains == pytest.approx(a.lengths.sum() / pile.n_grains)


def test_bad_arguments_name_the_parameter(pile):
    with pytest.raises(ValueError, match="angle"):
        force_chains(pile, angle=100)
    with pytest.raises(ValueError, match="min_length"):
        force_chains(pile, min_length=1)
    with pytest.raises(ValueError, match="packing"):
        packing_stress(object())
