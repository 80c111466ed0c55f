"""The compiled L-BFGS of the final ladder stage (issue 24.2): the two-loop kernel
:func:`isostat.packing._isotropic_kernels.lbfgs_barostat` and the compact form the library runs,
:func:`~isostat.packing._isotropic_kernels.lbfgs_compact_barostat` (float32 or float64 history).

Checked against independent routes: the gradient against central finite differences of an
all-pairs NumPy enthalpy (box strain included, harmonic and Hertz); the two-loop against the
BFGS inverse-Hessian recursion written as matrices, the ring wrapped; the iterates against the
NumPy L-BFGS of ``benchmarks/bench_isotropic_minimisers.py`` from the same state; the compact
direction against the BFGS recursion, its dots against NumPy, the compact kernel against the
two-loop kernel (and its updated Gram matrices against those of its ring); the default
(L-BFGS) path against ``minimiser="fire"`` (the same tolerances, judged by the NumPy forces; the
pressure, enthalpy per grain and coordination alike over seeds); and ``minimiser="fire"``
against the FIRE default before 0.2.0's switch, bit for bit.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso
from isostat.packing.gravity import SKIN
from tests.bench_helpers import load_benchmark

P = 1e-5


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_isotropic_minimisers", "bench_isotropic_minimisers_lbfgs")


def _numpy_enthalpy(s, box, radii, p, alpha):
    """All pairs, minimum image: ``U + p L^2``, forces (n, 2), virial pressure, contacts."""
    x = box * np.asarray(s)
    d = x[None, :, :] - x[:, None, :]
    d -= box * np.round(d / box)
    r = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(r, np.inf)
    ov = np.clip(radii[:, None] + radii[None, :] - r, 0.0, None)
    iu = np.triu_indices(len(x), 1)
    f = ov ** (alpha - 1.0)
    forces = -np.sum((f / r)[..., None] * d, axis=1)
    virial = np.sum(f[iu] * r[iu])
    energy = np.sum(ov[iu] ** alpha) / alpha
    return energy + p * box * box, forces, virial / (2 * box * box), int(np.sum(ov[iu] > 0))


@pytest.mark.parametrize("alpha", [2.0, 2.5])
def test_gradient_is_that_of_the_true_enthalpy_in_the_lbfgs_variables(alpha):
    rng = np.random.default_rng(11)
    n, L0, p = 24, 4.3, 1e-3
    radii = 0.5 * np.where(np.arange(n) < n // 2, 1.0, 1.4)
    z = np.concatenate([L0 * rng.random(2 * n), [0.07]])
    s = np.empty((n, 2))
    pi, pj, npairs, _ = ik._rebuild_from(z, L0, radii, SKIN, s)
    F, g, d = np.empty((n, 2)), np.empty(2 * n + 1), rng.standard_normal(2 * n + 1)
    H, slope, fmax, virial = ik.enthalpy_gradient(z, L0, radii, 1.0, alpha, p, pi, pj, npairs,
                                                  F, g, d)

    def true_h(zz):
        L = L0 * math.exp(zz[2 * n] / L0)
        return _numpy_enthalpy(zz[:2 * n].reshape(n, 2) / L0, L, radii, p, alpha)

    Ht, Ft, Pt, contacts = true_h(z)
    assert contacts > n          # an overlapping state: the test has forces to check
    assert H == pytest.approx(Ht, rel=1e-12)
    assert np.allclose(F, Ft, rtol=0, atol=1e-12 * np.abs(Ft).max())
    assert fmax == pytest.approx(np.hypot(Ft[:, 0], Ft[:, 1]).max(), rel=1e-12)
    L = L0 * math.exp(z[2 * n] / L0)
    assert virial / (2 * L * L) == pytest.approx(Pt, rel=1e-12)
    assert slope == pytest.approx(float(g @ d), rel=1e-12)
    h = 1e-6
    fd = np.empty(2 * n + 1)
    for k in range(2 * n + 1):
        e = np.zeros_like(z)
        e[k] = h
        fd[k] = (true_h(z + e)[0] - true_h(z - e)[0]) / (2 * h)
    assert np.abs(fd - g).max() <= 1e-6 * np.abs(g).max()


@pytest.mark.parametrize("head, cnt", [(0, 5), (3, 5), (2, 3), (4, 1), (0, 0)])
def test_two_loop_is_the_bfgs_recursion_on_a_wrapped_ring(head, cnt):
    rng = np.random.default_rng(3)
    m, nv = 5, 37
    S = rng.standard_normal((m, nv))
    Y = S + 0.3 * rng.standard_normal((m, nv))
    rho = 1.0 / np.einsum("ij,ij->i", S, Y)
    g = rng.standard_normal(nv)
    q, al = np.empty(nv), np.empty(m)
    ik.two_loop(g, S, Y, rho, head, cnt, 0.7, q, al)
    # the pairs held, oldest first: rows head - cnt .. head - 1 modulo m
    rows = [(head - cnt + c) % m for c in range(cnt)]
    Hm = 0.7 * np.eye(nv)
    for r in rows:
        V = np.eye(nv) - rho[r] * np.outer(Y[r], S[r])
        Hm = V.T @ Hm @ V + rho[r] * np.outer(S[r], S[r])
    assert np.allclose(q, -Hm @ g, rtol=1e-10, atol=1e-12 * np.abs(Hm @ g).max())


def test_iterates_are_those_of_the_numpy_lbfgs_of_the_benchmark(bench):
    s, box, radii, _, _ = bench.final_stage_start(64, 2)
    n = len(s)
    tf, tp = bench._tols()
    for evals in (1, 2, 5, 12, 30):
        ref = bench.lbfgs(s.copy(), box, radii, memory=8, max_evals=evals)
        z = np.concatenate([(box * s).ravel(), [0.0]])
        S, Y = np.zeros((9, 2 * n + 1)), np.zeros((9, 2 * n + 1))
        out = ik.lbfgs_barostat(z, box, radii, 1.0, 2.0, P, tf, tp, evals, SKIN, 0.05, 1e-4, 0.9,
                                8, S, Y, np.zeros(9), np.array([0.0, 0.0, 0.1]))
        assert out[0] == ref["evals"] and out[1] == ref["iters"]
        step = np.abs(z[:2 * n].reshape(n, 2) / box - s).max() * box
        got = z[:2 * n].reshape(n, 2) / box
        # the same points up to rounding (the sums are in another order): far below a step
        assert np.abs(got - ref["s"]).max() * box <= 1e-9 * max(step, 1e-300) + 1e-13
        assert box * math.exp(z[2 * n] / box) == pytest.approx(ref["box"], rel=1e-13)
        assert out[4] == pytest.approx(ref["H"], rel=1e-13)


def _judged(pk):
    """Enthalpy, max|F| / (p d), |P/p - 1| and contacts from the independent NumPy forces."""
    H, F, Pint, contacts = _numpy_enthalpy(pk.positions / pk.box, pk.box, 0.5 * pk.diameters,
                                           pk.pressure, pk.alpha)
    return H, np.hypot(F[:, 0], F[:, 1]).max() / pk.pressure, abs(Pint / pk.pressure - 1), \
        contacts


def test_lbfgs_is_the_default_and_fire_is_asked_for():
    a = iso.generate_isotropic_packing(48, 1e-4, seed=3)
    b = iso.generate_isotropic_packing(48, 1e-4, seed=3, minimiser="fire")
    assert a.minimiser == "lbfgs" and a.lbfgs_iterations > 0
    assert b.minimiser == "fire" and b.lbfgs_iterations == 0 and b.force_evaluations == b.steps
    # the default is the L-BFGS path itself, not a third one
    c = iso.generate_isotropic_packing(48, 1e-4, seed=3, minimiser="lbfgs")
    assert np.array_equal(a.positions, c.positions) and a.force_evaluations == c.force_evaluations
    for pk in (a, b):
        assert pk.converged
        _, fmax, dp, _ = _judged(pk)
        assert fmax <= 1.01 * pk.force_tol and dp <= 1.01 * pk.pressure_tol
    with pytest.raises(ValueError, match="minimiser"):
        iso.generate_isotropic_packing(48, 1e-4, seed=3, minimiser="cg")


def test_lbfgs_and_fire_packings_are_alike_over_seeds():
    n, seeds = 64, range(1, 9)
    rows = {"lbfgs": [], "fire": []}
    for m in rows:
        for seed in seeds:
            pk = iso.generate_isotropic_packing(n, P, seed=seed, minimiser=m)
            assert pk.converged
            H, fmax, dp, contacts = _judged(pk)
            # the library's tolerances, judged by the independent forces (a hair of rounding)
            assert fmax <= 1.01 * pk.force_tol and dp <= 1.01 * pk.pressure_tol
            cnt = iso.count_isotropic_contacts(pk)
            rows[m].append((pk.packing_fraction, H / n, 2 * cnt.contacts / max(n - cnt.n_rattlers,
                                                                               1)))
    a, b = np.array(rows["lbfgs"]), np.array(rows["fire"])
    # from the same state before the final stage both land in the same minimum or a neighbour:
    # per seed φ within 1e-3 and z within 0.2; the means within three standard errors
    assert np.abs(a[:, 0] - b[:, 0]).max() < 1e-3
    assert np.abs(a[:, 2] - b[:, 2]).max() < 0.2
    for k in range(3):
        err = math.hypot(a[:, k].std(ddof=1), b[:, k].std(ddof=1)) / math.sqrt(len(a))
        assert abs(a[:, k].mean() - b[:, k].mean()) <= 3 * err + 1e-12


def _ring(rng, m, nv, dtype):
    S = rng.standard_normal((m, nv)).astype(dtype)
    Y = (S + 0.3 * rng.standard_normal((m, nv))).astype(dtype)
    return S, Y


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("head, cnt", [(0, 5), (3, 5), (2, 3), (5, 1), (0, 0)])
def test_compact_direction_is_the_bfgs_recursion_on_a_wrapped_ring(head, cnt, dtype):
    rng = np.random.default_rng(5)
    m, nv = 6, 530               # a block and a bit: the blocked passes meet their ends
    S, Y = _ring(rng, m, nv, dtype)
    S64, Y64 = S.astype(float), Y.astype(float)
    g = rng.standard_normal(nv)
    d = np.empty(nv)
    slope, big = ik.compact_direction(g, S, Y, head, cnt, 0.7, S64 @ Y64.T, Y64 @ Y64.T,
                                      S64 @ g, Y64 @ g, d)
    rows = [(head - cnt + c) % m for c in range(cnt)]

    def bfgs(k, v):
        """``H_k v`` by the BFGS recursion ``H_k = V^T H_{k-1} V + ρ s s^T``, ``V = I - ρ y
        s^T``, ``H_0 = 0.7 I`` (the definition, applied to a vector)."""
        if k == 0:
            return 0.7 * v
        s, y = S64[rows[k - 1]], Y64[rows[k - 1]]
        rho = 1.0 / (s @ y)
        w = bfgs(k - 1, v - rho * y * (s @ v))
        return w - rho * s * (y @ w) + rho * s * (s @ v)

    ref = -bfgs(cnt, g)
    assert np.allclose(d, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    assert slope == pytest.approx(float(g @ ref), rel=1e-10)
    assert big == pytest.approx(float(np.abs(ref).max()), rel=1e-10)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_history_dots_store_the_new_pair_and_dot_the_held_rows(dtype):
    rng = np.random.default_rng(7)
    m, nv, head, cnt = 5, 1100, 1, 4
    S, Y = _ring(rng, m, nv, dtype)
    g, gt, z, zt = (rng.standard_normal(nv) for _ in range(4))
    z0 = z.copy()
    held = [(head - cnt + c) % m for c in range(cnt)]
    at, bt = np.full(m, np.nan), np.full(m, np.nan)
    before = S.copy(), Y.copy()
    sy, ss, yy, sg, yg = ik.history_dots(S, Y, head, cnt, gt, g, zt, z, True, at, bt)
    # the free row holds the pair, rounded to the ring's dtype; the held rows are untouched
    assert np.array_equal(S[head], (zt - z0).astype(dtype))
    assert np.array_equal(Y[head], (gt - g).astype(dtype))
    assert np.array_equal(np.delete(S, head, 0), np.delete(before[0], head, 0))
    s, y = S[head].astype(float), Y[head].astype(float)
    for got, want in ((sy, s @ y), (ss, s @ s), (yy, y @ y), (sg, s @ gt), (yg, y @ gt)):
        assert got == pytest.approx(want, rel=1e-12)
    for r in held:
        assert at[r] == pytest.approx(S[r].astype(float) @ gt, rel=1e-12)
        assert bt[r] == pytest.approx(Y[r].astype(float) @ gt, rel=1e-12)
    assert np.isnan(at[head])      # the free row is no held row
    assert np.array_equal(z, zt)   # and the move is made


@pytest.mark.parametrize("dtype, rel", [(np.float64, 1e-9), (np.float32, 1e-6)])
def test_compact_kernel_follows_the_two_loop_kernel(bench, dtype, rel):
    s, box, radii, _, _ = bench.final_stage_start(64, 2)
    n, nv, m = len(s), 2 * len(s) + 1, 9
    tf, tp = bench._tols()
    for evals in (1, 2, 5, 12, 30):
        z1 = np.concatenate([(box * s).ravel(), [0.0]])
        z2 = z1.copy()
        a = ik.lbfgs_barostat(z1, box, radii, 1.0, 2.0, P, tf, tp, evals, SKIN, 0.05, 1e-4,
                              0.9, 8, np.zeros((m, nv)), np.zeros((m, nv)), np.zeros(m),
                              np.array([0.0, 0.0, 0.1]))
        S, Y = np.zeros((m, nv), dtype), np.zeros((m, nv), dtype)
        SY, YY = np.zeros((m, m)), np.zeros((m, m))
        state = np.array([0.0, 0.0, 0.1])
        b = ik.lbfgs_compact_barostat(z2, box, radii, 1.0, 2.0, P, tf, tp, evals, SKIN, 0.05,
                                      1e-4, 0.9, 8, S, Y, SY, YY, np.zeros(m), np.zeros(m),
                                      state)
        assert a[:2] == b[:2] and b[6] == 0
        step = np.abs(z1[:2 * n] - box * s.ravel()).max()
        # mathematically the same iterates: only rounding (the history's, with float32) apart
        assert np.abs(z1 - z2).max() <= rel * max(step, 1e-300) + 1e-13
        assert b[4] == pytest.approx(a[4], rel=1e-12)
        # the Gram matrices the kernel keeps by updates are those of the ring it holds
        head, cnt = int(state[0]), int(state[1])
        rows = [(head - cnt + c) % m for c in range(cnt)]
        S64, Y64 = S.astype(float)[rows], Y.astype(float)[rows]
        R = np.triu(S64 @ Y64.T)
        scale = np.abs(R).max() if cnt else 1.0
        assert np.allclose(np.triu(SY[np.ix_(rows, rows)]), R, rtol=0, atol=10 * rel * scale)
        assert np.allclose(YY[np.ix_(rows, rows)], Y64 @ Y64.T, rtol=0,
                           atol=10 * rel * (np.abs(Y64 @ Y64.T).max() if cnt else 1.0))


#: ``generate_isotropic_packing(256, p, seed=S)`` of the default path before L-BFGS became the
#: default (``main`` at dc9bbe3, FIRE): FIRE steps and the SHA-256 of ``positions.tobytes()``.
_OLD_FIRE_DEFAULT = {
    (1, 1e-4): (12753, "0d8d2bd1696b13608d4ce62e216b4790629f3f5e0effcea1ee91e6e2addbc958"),
    (1, 1e-5): (13601, "6d6d16fbe9f4266280088a0e6bf7f407ed748161e52ce1b9f5cfe25dde63ca7a"),
    (2, 1e-4): (6003, "3be1ae6d395681ad59e58902fd12d5991e63fb31303afa559f0655bfb9ba90ea"),
    (2, 1e-5): (7242, "5bf0fadeaee8077bf3cd2936d778b24e9dcbabaff326249eabc0046d8c333538"),
}


@pytest.mark.parametrize("seed, p", sorted(_OLD_FIRE_DEFAULT))
def test_minimiser_fire_is_the_old_default_bit_for_bit(seed, p):
    pk = iso.generate_isotropic_packing(256, p, seed=seed, minimiser="fire")
    steps, digest = _OLD_FIRE_DEFAULT[seed, p]
    assert pk.converged and pk.minimiser == "fire"
    assert pk.steps == pk.force_evaluations == steps
    assert hashlib.sha256(np.ascontiguousarray(pk.positions).tobytes()).hexdigest() == digest
