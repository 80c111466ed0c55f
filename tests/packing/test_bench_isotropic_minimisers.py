"""The minimisers of ``benchmarks/bench_isotropic_minimisers.py`` (issue 24.2) against the
library's FIRE and an all-pairs NumPy enthalpy.

They are benchmark-only (not on the package's path); what is checked is what their counts rely
on: the enthalpy and gradient they descend are the true ones (finite differences of an
independent all-pairs energy, box strain included), L-BFGS and its preconditioned form reach the
library's tolerances from the final-stage state (judged by the NumPy forces, not by the
kernel), land where FIRE lands (pressure, enthalpy, contacts), and the compiled two-loop is the
textbook one.
"""

from __future__ import annotations

import numpy as np
import pytest

from isostat.packing import isotropic as iso
from tests.bench_helpers import load_benchmark

N = 64
SEED = 2


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_isotropic_minimisers")


@pytest.fixture(scope="module")
def start(bench):
    return bench.final_stage_start(N, SEED)


def _numpy_state(s, box, radii, p):
    """All pairs, minimum image: enthalpy, forces (n, 2), virial pressure, contacts."""
    x = box * np.asarray(s)
    d = x[None, :, :] - x[:, None, :]
    d -= box * np.round(d / box)
    r = np.hypot(d[..., 0], d[..., 1])
    sig = radii[:, None] + radii[None, :]
    iu = np.triu_indices(len(x), 1)
    ov = np.clip(sig - r, 0.0, None)
    np.fill_diagonal(ov, 0.0)
    energy = 0.5 * np.sum(ov[iu] ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(ov > 0, ov / r, 0.0)
    forces = -np.sum(g[..., None] * d, axis=1)
    virial = np.sum(ov[iu] * r[iu])
    return energy + p * box * box, forces, virial / (2 * box * box), int(np.sum(ov[iu] > 0))


def test_enthalpy_gradient_is_that_of_the_true_enthalpy(bench, start):
    s, box, radii, _, _ = start
    fun = bench.Enthalpy(s, box, radii)
    rng = np.random.default_rng(5)
    z = np.concatenate([(box * s).ravel(), [0.0]]) + 1e-4 * rng.standard_normal(2 * N + 1)
    H, g, _ = fun(z)

    def true_h(zz):
        ss, L = fun.state(zz)
        return _numpy_state(ss, L, radii, bench.PRESSURE)[0]

    assert H == pytest.approx(true_h(z), rel=1e-12)
    h = 1e-6
    for k in list(rng.choice(2 * N, 6, replace=False)) + [2 * N]:
        e = np.zeros_like(z)
        e[k] = h
        fd = (true_h(z + e) - true_h(z - e)) / (2 * h)
        assert g[k] == pytest.approx(fd, rel=1e-5, abs=1e-9 * bench.PRESSURE), k


@pytest.mark.slow
@pytest.mark.parametrize("precondition", [False, True])
def test_lbfgs_reaches_the_tolerances_where_fire_lands(bench, start, precondition):
    s, box, radii, masses, _ = start
    p = bench.PRESSURE
    fire = bench.fire(s.copy(), box, radii.copy(), masses.copy())
    r = bench.lbfgs(s.copy(), box, radii.copy(), memory=20, precondition=precondition)
    assert fire["conv"] and r["conv"]
    H_f, F_f, P_f, c_f = _numpy_state(fire["s"], fire["box"], fire["radii"], p)
    H_l, F_l, P_l, c_l = _numpy_state(r["s"], r["box"], r["radii"], p)
    # the library's tolerances, judged by the independent forces (a hair of rounding allowed)
    for F, P in ((F_f, P_f), (F_l, P_l)):
        assert np.max(np.hypot(F[:, 0], F[:, 1])) <= 1.01 * iso.DEFAULT_FORCE_TOL * p
        assert abs(P - p) <= 1.01 * iso.DEFAULT_PRESSURE_TOL * p
    # from one state both land in the same minimum, or a neighbour of it
    assert H_l == pytest.approx(H_f, rel=1e-4)
    assert abs(c_l - c_f) <= 2


@pytest.mark.parametrize("cnt", [5, 3, 1])
def test_two_loop_is_the_textbook_recursion(bench, cnt):
    rng = np.random.default_rng(3)
    m, nv = 5, 37
    S = rng.standard_normal((m, nv))
    Y = S + 0.3 * rng.standard_normal((m, nv))
    rho = 1.0 / np.einsum("ij,ij->i", S, Y)
    g = rng.standard_normal(nv)
    q, al = np.empty(nv), np.empty(m)
    bench.two_loop(g, S, Y, rho, cnt, 0.7, q, al)
    # reference: the BFGS inverse-Hessian updates of the pairs in rows 0 .. cnt-1 (oldest
    # first) applied to H0 = 0.7 I, as matrices
    Hm = 0.7 * np.eye(nv)
    for si, yi, ri in zip(S[:cnt], Y[:cnt], rho[:cnt]):
        V = np.eye(nv) - ri * np.outer(yi, si)
        Hm = V.T @ Hm @ V + ri * np.outer(si, si)
    assert np.allclose(q, -Hm @ g, rtol=1e-10, atol=1e-12 * np.abs(Hm @ g).max())
