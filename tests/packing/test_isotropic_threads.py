"""The chunked L-BFGS of large isotropic packings (issue 24.2, N = 16384):
:mod:`isostat.packing._isotropic_threads` and its use by :mod:`isostat.packing.isotropic`.

Checked: the chunked evaluation against the serial kernel's (an independent code path, itself
tested against finite differences of a NumPy enthalpy); one run cut into calls of any length on
one or two threads, or on the adaptive choice, gives the same packing bit for bit; the chunked
path's packings meet the tolerances by the independent forces and are alike the serial path's
over seeds; the thread choice settles on the faster count and probes the other ever more
rarely; below ``CHUNKED_MIN_GRAINS`` the default path is the serial one, bit for bit.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import _isotropic_threads as it
from isostat.packing import isotropic as iso
from isostat.packing.gravity import SKIN


def _sha(pk) -> str:
    return hashlib.sha256(pk.positions.tobytes()).hexdigest()


@pytest.mark.parametrize("alpha", [2.0, 2.5])
def test_chunked_evaluation_is_the_serial_one(alpha):
    rng = np.random.default_rng(5)
    n, L0, p = 40, 5.6, 1e-3
    radii = 0.5 * np.where(np.arange(n) < n // 2, 1.0, 1.4)
    z = np.concatenate([L0 * rng.random(2 * n), [0.05]])
    s = np.empty((n, 2))
    pi, pj, npairs, _ = ik._rebuild_from(z, L0, radii, SKIN, s)
    d = rng.standard_normal(2 * n + 1)
    g1, g2 = np.empty(2 * n + 1), np.empty(2 * n + 1)
    a = ik.enthalpy_gradient(z, L0, radii, 1.0, alpha, p, pi, pj, npairs, np.empty((n, 2)),
                             g1, d)
    b = it._enthalpy_gradient(z, L0, radii, 1.0, alpha, p, pi, pj, npairs,
                              np.empty((it.PAIR_CHUNKS, n, 2)), g2, d)
    assert npairs > n      # overlapping: forces to compare
    # the same sums in another order: rounding apart
    assert b[0] == pytest.approx(a[0], rel=1e-13)
    assert b[1] == pytest.approx(a[1], rel=1e-10)
    assert b[2] == pytest.approx(a[2], rel=1e-13) and b[3] == pytest.approx(a[3], rel=1e-13)
    assert np.allclose(g2, g1, rtol=0, atol=1e-13 * np.abs(g1).max())


def test_chunked_history_passes_are_the_serial_ones():
    rng = np.random.default_rng(2)
    m, nv = 9, 3 * it._BLOCK + 77
    S, Y = rng.standard_normal((m, nv)), rng.standard_normal((m, nv))
    head, cnt = 3, 6
    gt, g = rng.standard_normal(nv), rng.standard_normal(nv)
    zt, z = rng.standard_normal(nv), rng.standard_normal(nv)
    out = []
    for f in (ik.history_dots, it._history_dots):
        S_, Y_, z_ = S.copy(), Y.copy(), z.copy()
        at, bt = np.zeros(m), np.zeros(m)
        sc = f(S_, Y_, head, cnt, gt, g, zt, z_, True, at, bt)
        out.append((S_, Y_, z_, at, bt, np.array(sc)))
    (S1, Y1, z1, a1, b1, s1), (S2, Y2, z2, a2, b2, s2) = out
    assert np.array_equal(S1, S2) and np.array_equal(Y1, Y2) and np.array_equal(z1, z2)
    assert np.allclose(a2, a1, rtol=1e-12) and np.allclose(b2, b1, rtol=1e-12)
    assert np.allclose(s2, s1, rtol=1e-12)
    SY, YY = rng.standard_normal((m, m)), rng.standard_normal((m, m))
    SY[np.diag_indices(m)] = 5.0 + np.abs(SY[np.diag_indices(m)])
    av, bv = rng.standard_normal(m), rng.standard_normal(m)
    d1, d2 = np.empty(nv), np.empty(nv)
    r1 = ik.compact_direction(g, S, Y, head, cnt, 0.3, SY, YY, av, bv, d1)
    r2 = it._compact_direction(g, S, Y, head, cnt, 0.3, SY, YY, av, bv, d2)
    assert np.allclose(d2, d1, rtol=0, atol=1e-12 * np.abs(d1).max())
    assert r2[0] == pytest.approx(r1[0], rel=1e-12) and r2[1] == pytest.approx(r1[1], rel=1e-12)


@pytest.mark.parametrize("contact", ["harmonic", "hertz"])
def test_same_packing_for_any_threads_and_call_lengths(monkeypatch, contact):
    monkeypatch.setattr(iso, "CHUNKED_MIN_GRAINS", 0)
    runs = {}
    for key, threads, window, chunk in (("1", 1, 64, 5000), ("2", 2, 64, 5000),
                                        ("1 short calls", 1, 64, 7), ("auto", None, 5, 3)):
        monkeypatch.setattr(iso, "THREAD_WINDOW_EVALUATIONS", window)
        monkeypatch.setattr(iso, "THREAD_PROBE_EVALUATIONS", 2)
        monkeypatch.setattr(iso, "LBFGS_CHUNK_EVALUATIONS", chunk)
        pk = iso.generate_isotropic_packing(48, 1e-3, seed=4, contact=contact, threads=threads)
        assert pk.converged
        runs[key] = (_sha(pk), pk.force_evaluations, pk.steps, pk.box)
    assert len(set(runs.values())) == 1, runs


def test_chunked_path_meets_the_tolerances_and_is_alike_the_serial_one(monkeypatch):
    n, seeds, p = 64, range(1, 7), 1e-4
    rows = {}
    for chunked in (False, True):
        monkeypatch.setattr(iso, "CHUNKED_MIN_GRAINS", 0 if chunked else 10**9)
        rows[chunked] = []
        for seed in seeds:
            pk = iso.generate_isotropic_packing(n, p, seed=seed, threads=1)
            assert pk.converged
            forces, pint = iso.isotropic_forces(pk)
            # the tolerances by the forces evaluated afresh (a hair of rounding)
            assert np.hypot(*forces.T).max() <= 1.01 * pk.force_tol * p
            assert abs(pint / p - 1) <= 1.01 * pk.pressure_tol
            cnt = iso.count_isotropic_contacts(pk)
            rows[chunked].append((pk.packing_fraction, 2 * cnt.contacts
                                  / max(n - cnt.n_rattlers, 1)))
    a, b = np.array(rows[False]), np.array(rows[True])
    assert np.abs(a[:, 0] - b[:, 0]).max() < 2e-3
    for k in range(2):
        err = math.hypot(a[:, k].std(ddof=1), b[:, k].std(ddof=1)) / math.sqrt(len(a))
        assert abs(a[:, k].mean() - b[:, k].mean()) <= 3 * err + 1e-12


def test_thread_choice_settles_on_the_faster_count_and_probes_ever_more_rarely():
    # two threads twice as slow (a busy core): after the first probe, one thread; the probes
    # of two come at doubling intervals up to the cap
    ch = iso._ThreadChoice(2, adaptive=True)
    seen = []
    for _ in range(600):
        nt, ev = ch.next()
        seen.append((nt, ev))
        ch.record(nt, ev, ev * (2.0 if nt == 2 else 1.0))
    probes = [k for k, (nt, ev) in enumerate(seen) if nt == 2]
    assert seen[0] == (1, iso.THREAD_PROBE_EVALUATIONS)      # one thread measured first
    assert all(seen[k][1] == iso.THREAD_PROBE_EVALUATIONS for k in probes[1:])
    gaps = np.diff(probes)
    assert list(gaps[:5]) == [3, 5, 9, 17, 33]              # 2, 4, 8, 16, 32 calls between
    assert gaps.max() == iso.THREAD_PROBE_MAX_INTERVAL + 1
    assert sum(nt == 1 for nt, _ in seen) > 0.97 * len(seen)
    # two threads faster: they run, one thread is probed ever more rarely
    ch = iso._ThreadChoice(2, adaptive=True)
    seen = [ch.next() for _ in range(1)]
    ch.record(1, seen[0][1], seen[0][1] * 1.0)
    for _ in range(600):
        nt, ev = ch.next()
        seen.append((nt, ev))
        ch.record(nt, ev, ev * (0.6 if nt == 2 else 1.0))
    assert sum(nt == 2 for nt, _ in seen) > 0.97 * len(seen)
    # the load changes: two threads become slow, the choice follows at the next probe
    for _ in range(300):
        nt, ev = ch.next()
        ch.record(nt, ev, ev * (3.0 if nt == 2 else 1.0))
    assert ch.mode == 1
    # fixed: never adaptive
    ch = iso._ThreadChoice(2, adaptive=False)
    assert ch.next() == (2, iso.LBFGS_CHUNK_EVALUATIONS)


def test_lbfgs_threads():
    import numba

    top = numba.config.NUMBA_NUM_THREADS
    assert iso.lbfgs_threads(iso.CHUNKED_MIN_GRAINS - 1) == 1
    assert iso.lbfgs_threads(iso.CHUNKED_MIN_GRAINS - 1, 2) == 1
    assert iso.lbfgs_threads(iso.CHUNKED_MIN_GRAINS, 1) == 1
    assert iso.lbfgs_threads(iso.CHUNKED_MIN_GRAINS, 64) == top
    assert 1 <= iso.lbfgs_threads(iso.CHUNKED_MIN_GRAINS) <= min(2, top)
    with pytest.raises(ValueError, match="threads"):
        iso.generate_isotropic_packing(16, 1e-3, seed=1, threads=0)


#: ``generate_isotropic_packing(256, 1e-5, seed=S)`` of ``main`` at 5b8cb60 (before the
#: chunked kernel): force evaluations and the SHA-256 of ``positions.tobytes()``.
_SERIAL_DEFAULT = {
    1: (7783, "e4eb0ba294f6387b7ddb9e34b4d49c7c87d514e608fa5b9b56be8d9b073d1fc6"),
    2: (6351, "2f1dd17f3771e294499c6b199079a2ecf055b02af37f417cd11aa15eeb996b37"),
}


@pytest.mark.parametrize("seed", sorted(_SERIAL_DEFAULT))
def test_below_the_chunked_size_the_default_path_is_unchanged(seed):
    assert 256 < iso.CHUNKED_MIN_GRAINS
    pk = iso.generate_isotropic_packing(256, 1e-5, seed=seed)
    assert (pk.force_evaluations, _sha(pk)) == _SERIAL_DEFAULT[seed]
