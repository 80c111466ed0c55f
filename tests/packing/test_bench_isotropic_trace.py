"""The lowest-mode probe of ``benchmarks/bench_isotropic_trace.py`` (issue 24.2): shift-invert
Lanczos on the non-rattler enthalpy Hessian against dense ``eigvalsh`` of the same matrix."""

from __future__ import annotations

import numpy as np
import pytest

from isostat.packing import isotropic as iso
from tests.bench_helpers import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_isotropic_trace")


@pytest.mark.parametrize("seed", [1, 2])
def test_lowest_modes_are_the_dense_spectrum_bottom(bench, seed):
    p = 1e-4
    pk = iso.generate_isotropic_packing(64, p, seed=seed)
    s = np.ascontiguousarray(pk.positions / pk.box)
    radii = 0.5 * pk.diameters
    lam, _, n_ratt, part = bench.lowest_modes(s, pk.box, radii, p)
    K, n_ratt2 = bench._hessian(s, pk.box, radii, p)
    dense = np.linalg.eigvalsh(K.toarray())
    assert n_ratt == n_ratt2
    # the Hessian is symmetric and the two routes agree far below the spectrum's gaps
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()
    np.testing.assert_allclose(lam, dense[:2], rtol=1e-6, atol=1e-10)
    assert 0.0 < part <= 1.0
