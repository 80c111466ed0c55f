import numpy as np
import pytest

from isostat.lattice.geometry import BOND_UNIT_VECTORS, SQRT3, Lattice


def test_bond_vectors_match_positions():
    """Unit vectors of model §1 equal (lower - upper) positions, minimum image."""
    lat = Lattice(5, 7)
    pos = lat.positions()
    low = lat.lower_neighbour_indices()
    for kind in range(3):
        upper = np.arange(2 * 5, 7 * 5)
        v = pos[low[:, :, kind].ravel()] - pos[upper]
        v[:, 0] -= lat.period_x * np.round(v[:, 0] / lat.period_x)
        np.testing.assert_allclose(v, np.broadcast_to(BOND_UNIT_VECTORS[kind], v.shape),
                                   atol=1e-12)


def test_neighbour_lookup_agrees_with_table():
    lat = Lattice(4, 6)
    low = lat.lower_neighbour_indices()
    for r in range(2, 6):
        for i in range(4):
            for kind in range(3):
                ii, rr = lat.lower_neighbour(i, r, kind)
                assert low[r - 2, i, kind] == rr * 4 + ii


def test_cone_is_120_degrees():
    lat = Lattice(40, 30)
    cone = lat.cone_mask(20, apex_row=1)
    assert not cone[0].any()
    for r in range(1, 30):
        h = r - 1
        # about h + 1 sites across at height h (half-width sqrt(3) h / 2, spacing sqrt(3))
        assert cone[r].sum() == min(40, h + 1)
    x = lat.positions().reshape(30, 40, 2)[:, :, 0]
    assert np.all(np.abs(x[cone] - SQRT3 * 20.5) <= SQRT3 * 14.5 + 1e-9)


@pytest.mark.parametrize("w,h", [(1, 5), (3, 2), (2.5, 5), (-3, 4)])
def test_bad_sizes_are_rejected(w, h):
    with pytest.raises(ValueError, match="width|height"):
        Lattice(w, h)
