"""The serial stages' fast paths give the general paths' bits (issue 27, part 1).

``ContactNetwork.framework()`` builds its bonds in one compiled pass
(:mod:`isostat.lattice._bond_kernels`) and ``assemble`` computes the 2D unit vectors and
``k d d^T`` in one (:func:`isostat.elastic.system._bond_terms_2d`); ``solve_elastic`` reuses
the refinement's residual.  Each is compared bit for bit with the general route written out
here, and ``K`` with an entry-by-entry sum in bond order, which a different order of the adds
fails (checked: the reversed order does).
"""

from __future__ import annotations

import numpy as np
import pytest

from isostat.elastic.framework import Framework
from isostat.elastic.linalg import free_numbering
from isostat.elastic.krylov import _norm
from isostat.elastic.system import _assemble_kernel, assemble, load_vector, solve_elastic
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import default_perturbation
from isostat.lattice.solve import perturbation_arrays

SIZES = [(2, 3, 0.5), (2, 6, 1.0), (3, 7, 0.3), (5, 9, 0.0), (17, 23, 0.05), (40, 30, 1.0)]


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _numpy_unit_vectors(fw: Framework) -> np.ndarray:
    """The general route: Framework.unit_vectors (minimum image, hypot, division)."""
    return fw.unit_vectors() if fw.n_bonds else np.zeros((0, 2))


def _general_csr(fw: Framework):
    """The CSR arrays by the general route (before the fused pass)."""
    free, dof = free_numbering(fw)
    unit = _numpy_unit_vectors(fw)
    k = fw.stiffness
    return _assemble_kernel(len(free), dof[fw.bonds[:, 0]], dof[fw.bonds[:, 1]],
                            k * unit[:, 0] * unit[:, 0], k * unit[:, 0] * unit[:, 1],
                            k * unit[:, 1] * unit[:, 1])


def _reference_K(fw: Framework, order) -> np.ndarray:
    """Dense K summed entry by entry, one bond at a time in ``order`` (a Python loop)."""
    free, dof = free_numbering(fw)
    unit = _numpy_unit_vectors(fw)
    k = fw.stiffness
    n = 2 * len(free)
    K = np.zeros((n, n))
    for e in order:
        a, b = dof[fw.bonds[e]]
        blk = np.array([[k[e] * unit[e, 0] * unit[e, 0], k[e] * unit[e, 0] * unit[e, 1]],
                        [k[e] * unit[e, 0] * unit[e, 1], k[e] * unit[e, 1] * unit[e, 1]]])
        for f in (a, b):
            if f >= 0:
                K[2 * f:2 * f + 2, 2 * f:2 * f + 2] += blk
        if a >= 0 and b >= 0:
            K[2 * a:2 * a + 2, 2 * b:2 * b + 2] -= blk
            K[2 * b:2 * b + 2, 2 * a:2 * a + 2] -= blk
    return K


@pytest.mark.parametrize("W,H,ov", SIZES)
def test_framework_bonds_are_bond_arrays_pairs(W, H, ov):
    for seed in range(3):
        net = generate_network(W, H, ov=ov, seed=seed)
        b = net.bond_arrays()
        fw = net.framework()
        assert fw.bonds.dtype == np.int64
        np.testing.assert_array_equal(fw.bonds, np.column_stack([b.upper, b.lower]))
        assert fw.n_bonds == b.n_bonds


@pytest.mark.parametrize("W,H,ov", SIZES)
def test_lattice_K_same_bits_as_a_sum_in_bond_order(W, H, ov):
    rng = np.random.default_rng(W * H)
    net = generate_network(W, H, ov=ov, seed=1)
    m = net.framework().n_bonds
    # random stiffnesses: a different order of the adds gives different bits
    fw = net.framework(stiffness=rng.uniform(0.3, 3.0, m))
    system = assemble(fw)
    np.testing.assert_array_equal(_bits(system.unit), _bits(_numpy_unit_vectors(fw)))
    ref = _reference_K(fw, range(m))
    dense = system.K.toarray()
    np.testing.assert_array_equal(_bits(dense), _bits(ref))
    # the CSR arrays themselves: those of the general route (NumPy's unit vectors and
    # products into the same kernel)
    ip, ix, data = _general_csr(fw)
    np.testing.assert_array_equal(system.K.indptr, ip)
    np.testing.assert_array_equal(system.K.indices, ix)
    np.testing.assert_array_equal(_bits(system.K.data), _bits(data))


def test_reference_sum_detects_a_changed_order():
    """The bond-order test can fail: the reversed order differs in some entry's bits."""
    rng = np.random.default_rng(5)
    net = generate_network(17, 23, ov=0.3, seed=2)
    fw = net.framework(stiffness=rng.uniform(0.3, 3.0, net.framework().n_bonds))
    forward = _reference_K(fw, range(fw.n_bonds))
    backward = _reference_K(fw, range(fw.n_bonds - 1, -1, -1))
    np.testing.assert_allclose(forward, backward, rtol=1e-13, atol=1e-13)
    assert np.any(_bits(forward) != _bits(backward))
    assert np.array_equal(_bits(assemble(fw).K.toarray()), _bits(forward))


@pytest.mark.parametrize("periods", [(None, None), (7.0, None), (None, 7.0), (7.0, 7.0)])
def test_unit_vectors_same_bits_on_random_frameworks(periods):
    rng = np.random.default_rng(11)
    for _ in range(5):
        pos = rng.uniform(0.0, 7.0, (40, 2))
        bonds = rng.integers(0, 40, (150, 2))
        bonds = bonds[bonds[:, 0] != bonds[:, 1]]
        fw = Framework(pos, bonds, fixed=rng.random(40) < 0.2, period_x=periods[0],
                       period_y=periods[1], stiffness=rng.uniform(0.1, 3.0, len(bonds)))
        system = assemble(fw)
        np.testing.assert_array_equal(_bits(system.unit), _bits(_numpy_unit_vectors(fw)))
        np.testing.assert_array_equal(_bits(system.K.toarray()),
                                      _bits(_reference_K(fw, range(fw.n_bonds))))


def test_a_bond_of_length_zero_is_refused():
    fw = Framework(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]), np.array([[0, 1], [1, 2]]),
                   fixed=np.array([True, False, False]))
    with pytest.raises(ValueError, match="same position"):
        assemble(fw)


def test_residual_reused_from_the_refinement_is_the_recomputed_one():
    net = generate_network(24, 24, ov=0.05, seed=3)
    fw = net.framework()
    ub, eps = perturbation_arrays(net, default_perturbation(24))
    sol = solve_elastic(fw, boundary_displacement=ub, rest_length_change=eps, method="direct")
    system = assemble(fw)
    free = system.free_joints
    b = load_vector(fw, ub, eps, system=system)
    r = system.K @ sol.displacements[free].reshape(-1) - b
    assert sol.residual == _norm(r) / _norm(b)
    assert sol.trusted
