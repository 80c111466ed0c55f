"""The isotropic pair pass in three passes (issue 24, part 2): gathers, branch-free terms,
ordered scatter (:func:`isostat.packing._isotropic_kernels.forces_power_paired`,
:func:`~isostat.packing._isotropic_kernels.enthalpy_gradient_paired`).

Checked against the serial kernels kept as the reference (:func:`_forces_power`,
:func:`enthalpy_gradient`), bit for bit: harmonic and Hertz, relaxed packings and random
overlapping states with grains across the periodic seam and outside the unit cell, listed pairs
not in contact; that the comparison would catch another order of the additions (the reversed
list gives other bits); whole FIRE and L-BFGS runs with the serial evaluation
(``paired=False``) and the paired one, the same state after every step; and the default path
against ``main`` before the change (the SHA-256 of the positions).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from isostat.packing import _isotropic_kernels as ik
from isostat.packing import isotropic as iso

SKIN = iso.SKIN


def _bits(x):
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64)).view(np.int64)


def _same(a, b):
    """Every float of two results (scalars, tuples or arrays) the same bits."""
    return np.array_equal(_bits(np.ravel(np.asarray(a, dtype=np.float64))),
                          _bits(np.ravel(np.asarray(b, dtype=np.float64))))


def _relaxed(n, contact, seed):
    pk = iso.generate_isotropic_packing(n, 1e-3, contact=contact, seed=seed)
    s = pk.positions / pk.box
    perm = iso._cell_order(s)
    return (np.ascontiguousarray(s[perm]), pk.box, np.ascontiguousarray(0.5 * pk.diameters[perm]),
            np.ascontiguousarray(pk.masses[perm]))


def _random(n, seed):
    # overlapping random state (packing fraction ~0.95), grains shifted by whole periods
    # (positions outside [0, 1), as between two wraps of the FIRE kernel)
    rng = np.random.default_rng(seed)
    radii = 0.5 * np.where(rng.random(n) < 0.5, 1.0, 1.4)
    box = float(np.sqrt(np.pi * np.sum(radii ** 2) / 0.95))
    s = rng.random((n, 2)) + rng.integers(-1, 2, size=(n, 2))
    return np.ascontiguousarray(s), box, radii, np.pi * radii ** 2


STATES = [("relaxed", "harmonic"), ("relaxed", "hertz"), ("random", "harmonic"),
          ("random", "hertz")]


def _state(kind, contact):
    return _relaxed(256, contact, 3) if kind == "relaxed" else _random(300, 5)


@pytest.mark.parametrize("kind, contact", STATES)
def test_paired_pass_is_the_serial_kernels_bit_for_bit(kind, contact):
    s, box, radii, m = _state(kind, contact)
    n = len(s)
    alpha = iso._ALPHA[contact]
    pi, pj, npairs = ik.build_pairs_box(s, box, radii, SKIN)
    pw = ik.pair_work_box(radii, pi, pj, npairs)
    # the cases the bits depend on are all there: pairs apart, contacts across the seam
    ds = s[pj[:npairs]] - s[pi[:npairs]]
    dx = box * (ds - np.floor(ds + 0.5))
    touching = np.hypot(dx[:, 0], dx[:, 1]) < radii[pi[:npairs]] + radii[pj[:npairs]]
    assert 0 < touching.sum() < npairs
    assert np.any(touching & np.any(np.abs(ds) > 0.5, axis=1))
    rng = np.random.default_rng(1)
    v = rng.normal(size=(n, 2))
    inv_m = 1.0 / m
    F0, F1 = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
    r0 = ik._forces_power(s, box, radii, 1.0, alpha, pi, pj, npairs, F0, v, inv_m)
    r1 = ik.forces_power_paired(s, box, radii, 1.0, alpha, pi, pj, npairs, pw, F1, v, inv_m)
    assert _same(F0, F1) and _same(r0, r1)
    assert np.array_equal(pw[ik.IW_E, :npairs] > 0, touching)   # +0 for every pair apart
    # the L-BFGS variables: z = (L0 s, L0 ln(L / L0)), a box off L0
    L0 = 1.003 * box
    z = np.concatenate([(L0 * s).ravel(), [L0 * np.log(box / L0)]])
    d = rng.normal(size=2 * n + 1)
    g0, g1 = np.full(2 * n + 1, np.nan), np.full(2 * n + 1, np.nan)
    q0 = ik.enthalpy_gradient(z, L0, radii, 1.0, alpha, 1e-3, pi, pj, npairs, F0, g0, d)
    q1 = ik.enthalpy_gradient_paired(z, L0, radii, 1.0, alpha, 1e-3, pi, pj, npairs, pw, F1,
                                     g1, d)
    assert _same(F0, F1) and _same(g0, g1) and _same(q0, q1)


@pytest.mark.parametrize("contact", ["harmonic", "hertz"])
def test_another_order_of_the_additions_gives_other_bits(contact):
    # what makes the check above able to fail: the same pairs scattered in reverse order (the
    # same numbers added to each force row, the same energy terms) do not give the same bits
    s, box, radii, m = _relaxed(256, contact, 3)
    n = len(s)
    alpha = iso._ALPHA[contact]
    pi, pj, npairs = ik.build_pairs_box(s, box, radii, SKIN)
    ri, rj = pi[:npairs][::-1].copy(), pj[:npairs][::-1].copy()
    pw = ik.pair_work_box(radii, ri, rj, npairs)
    v = np.zeros((n, 2))
    F0, F1 = np.empty((n, 2)), np.empty((n, 2))
    r0 = ik._forces_power(s, box, radii, 1.0, alpha, pi, pj, npairs, F0, v, 1.0 / m)
    r1 = ik.forces_power_paired(s, box, radii, 1.0, alpha, ri, rj, npairs, pw, F1, v, 1.0 / m)
    # (the net forces of a relaxed packing are residuals: rounding on the scale of a contact
    # force, not of the net force)
    fc = np.abs(pw[ik.IW_FX:ik.IW_FY + 1, :npairs]).max()
    assert np.allclose(F0, F1, rtol=0, atol=64 * np.finfo(float).eps * fc)
    assert r1[0] == pytest.approx(r0[0], rel=1e-12)
    assert not _same(F0, F1)
    assert not _same(r0[:2], r1[:2])


def test_contact_at_zero_distance_raises_as_the_serial_kernel():
    s = np.array([[0.2, 0.2], [0.2, 0.2], [0.7, 0.7]])
    radii = np.full(3, 0.5)
    pi, pj, npairs = ik.build_pairs_box(s, 5.0, radii, SKIN)
    pw = ik.pair_work_box(radii, pi, pj, npairs)
    F, v, im = np.empty((3, 2)), np.zeros((3, 2)), np.ones(3)
    with pytest.raises(ZeroDivisionError):
        ik._forces_power(s, 5.0, radii, 1.0, 2.0, pi, pj, npairs, F, v, im)
    with pytest.raises(ZeroDivisionError):
        ik.forces_power_paired(s, 5.0, radii, 1.0, 2.0, pi, pj, npairs, pw, F, v, im)
    z = np.concatenate([5.0 * s.ravel(), [0.0]])
    g, d = np.empty(7), np.zeros(7)
    with pytest.raises(ZeroDivisionError):
        ik.enthalpy_gradient_paired(z, 5.0, radii, 1.0, 2.0, 1e-3, pi, pj, npairs, pw, F, g, d)


@pytest.mark.parametrize("alpha", [2.0, 2.5])
def test_a_nan_position_gives_the_serial_kernels_nans(alpha):
    # a nan separation is a contact to the serial test (``d2 >= sigma^2`` is false), and no
    # ZeroDivisionError: the paired pass gives the nans in the same places
    s, box, radii, m = _random(64, 3)
    pi, pj, npairs = ik.build_pairs_box(s, box, radii, SKIN)
    pw = ik.pair_work_box(radii, pi, pj, npairs)
    s[pi[0], 1] = np.nan
    v, F0, F1 = np.zeros((64, 2)), np.empty((64, 2)), np.empty((64, 2))
    r0 = ik._forces_power(s, box, radii, 1.0, alpha, pi, pj, npairs, F0, v, 1.0 / m)
    r1 = ik.forces_power_paired(s, box, radii, 1.0, alpha, pi, pj, npairs, pw, F1, v, 1.0 / m)
    assert np.isnan(F0).any() and np.isnan(r0[0])
    assert np.array_equal(F0, F1, equal_nan=True)
    assert np.array_equal(np.array(r0), np.array(r1), equal_nan=True)


def _fire(s, box, radii, m, alpha, p, steps, v, state, paired):
    root = np.sqrt(m.min())
    return ik.fire_barostat(s, box, radii, m, 1.0, alpha, p, 1e-12, 1e-12, steps,
                            iso.DT_MAX * root, iso.DT_MIN * root, SKIN, False, v, state,
                            iso.FIRE_N_MIN, iso.FIRE_F_INC, iso.FIRE_F_DEC, iso.FIRE_ALPHA0,
                            iso.FIRE_F_ALPHA, iso.FIRE_INERTIA_CORRECTION, paired)


@pytest.mark.parametrize("contact", ["harmonic", "hertz"])
def test_fire_runs_are_the_same_step_by_step(contact):
    # from a random overlapping state (the box expands, contacts open, the list is rebuilt)
    s0, box0, radii, m = _random(128, 2)
    alpha = iso._ALPHA[contact]
    runs = []
    for paired in (False, True):
        s, v = s0.copy(), np.zeros_like(s0)
        state = np.array([0.0, iso.DT_START * np.sqrt(m.min()), iso.FIRE_ALPHA0, 0.0])
        box, trail = box0, []
        for _ in range(300):          # one step a call: the whole state after every step
            out = _fire(s, box, radii, m, alpha, 1e-2, 1, v, state, paired)
            box = out[0]
            trail.append((s.copy(), v.copy(), state.copy(), np.array(out, dtype=float)))
        runs.append(trail)
    for a, b in zip(*runs):
        assert all(_same(x, y) for x, y in zip(a, b))
    # and one call of 400 steps (the rebuilds inside the kernel)
    ends = []
    for paired in (False, True):
        s, v = s0.copy(), np.zeros_like(s0)
        state = np.array([0.0, iso.DT_START * np.sqrt(m.min()), iso.FIRE_ALPHA0, 0.0])
        out = _fire(s, box0, radii, m, alpha, 1e-2, 400, v, state, paired)
        assert out[1] == 400 and out[5] > 1
        ends.append((s, v, state, np.array(out, dtype=float)))
    assert all(_same(x, y) for x, y in zip(*ends))


@pytest.mark.parametrize("contact", ["harmonic", "hertz"])
def test_lbfgs_runs_are_the_same_iteration_by_iteration(contact):
    s0, box, radii, _ = _random(128, 4)
    alpha = iso._ALPHA[contact]
    n, nv, rows = len(s0), 2 * len(s0) + 1, iso.LBFGS_MEMORY + 1
    c1, c2 = iso.LBFGS_WOLFE

    def start():
        z = np.concatenate([(box * s0).ravel(), [0.0]])
        return [z, np.zeros((rows, nv)), np.zeros((rows, nv)), np.zeros((rows, rows)),
                np.zeros((rows, rows)), np.zeros(rows), np.zeros(rows),
                np.array([0.0, 0.0, 0.1])]

    def call(st, evals, paired):
        return ik.lbfgs_compact_barostat(st[0], box, radii, 1.0, alpha, 1e-2, 1e-16, 1e-16,
                                         evals, SKIN, iso.LBFGS_MAX_STEP, c1, c2,
                                         iso.LBFGS_MEMORY, *st[1:], paired)

    trails = []
    for paired in (False, True):
        st, trail = start(), []
        for _ in range(150):          # one iteration a call (the memory carried over)
            out = call(st, 2, paired)
            trail.append([x.copy() for x in st] + [np.array(out, dtype=float)])
        trails.append(trail)
    for a, b in zip(*trails):
        assert all(_same(x, y) for x, y in zip(a, b))
    ends = []
    for paired in (False, True):
        st = start()
        out = call(st, 400, paired)
        assert out[0] >= 400 and out[5] > 1      # evaluations, rebuilds
        ends.append(st + [np.array(out, dtype=float)])
    assert all(_same(x, y) for x, y in zip(*ends))
    # the two-loop kernel (the compact form's reference) shares the line search
    ends = []
    for paired in (False, True):
        z = np.concatenate([(box * s0).ravel(), [0.0]])
        S, Y, rho = np.zeros((rows, nv)), np.zeros((rows, nv)), np.zeros(rows)
        state = np.array([0.0, 0.0, 0.1])
        out = ik.lbfgs_barostat(z, box, radii, 1.0, alpha, 1e-2, 1e-16, 1e-16, 300, SKIN,
                                iso.LBFGS_MAX_STEP, c1, c2, iso.LBFGS_MEMORY, S, Y, rho, state,
                                paired)
        ends.append((z, S, Y, rho, state, np.array(out, dtype=float)))
    assert all(_same(x, y) for x, y in zip(*ends))


#: ``generate_isotropic_packing(256, 1e-5, seed=S, contact=C)`` on ``main`` at af1e684 (the
#: serial pair pass): steps, force evaluations, L-BFGS iterations, SHA-256 of the positions.
_MAIN_AF1E684 = {
    (1, "harmonic"): (7572, 7783, 4469,
                      "e4eb0ba294f6387b7ddb9e34b4d49c7c87d514e608fa5b9b56be8d9b073d1fc6"),
    (2, "harmonic"): (6264, 6351, 2517,
                      "2f1dd17f3771e294499c6b199079a2ecf055b02af37f417cd11aa15eeb996b37"),
    (1, "hertz"): (4387, 4475, 2685,
                   "8a7040c9d39cf10b116ff38da1bd0d376c0eb2083cda80dbe61dde856e7a26c8"),
}


@pytest.mark.parametrize("seed, contact", sorted(_MAIN_AF1E684))
def test_default_path_is_main_bit_for_bit(seed, contact):
    pk = iso.generate_isotropic_packing(256, 1e-5, seed=seed, contact=contact)
    steps, evals, its, digest = _MAIN_AF1E684[seed, contact]
    assert pk.converged
    assert (pk.steps, pk.force_evaluations, pk.lbfgs_iterations) == (steps, evals, its)
    assert hashlib.sha256(np.ascontiguousarray(pk.positions).tobytes()).hexdigest() == digest
