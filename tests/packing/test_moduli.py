"""The packing's moduli (issue 24): the full Hessian against the true energy.

Independent route, written here from the pair energy alone (no formula of
:mod:`isostat.packing.moduli`): the box and the grains are deformed affinely by ``F(±h)``, the
grains relaxed by Newton's method on the TRUE pair energy ``Σ k δ^α / α`` (minimum image, every
pair within reach; the Newton matrix is a central finite difference of the analytic gradient),
the contact set checked unchanged, and the moduli read off

* the energy curvature ``(U(h) + U(−h) − 2 U(0)) / (h² A)`` (second difference),
* the stress ``(1/A) dU/dγ`` (first difference of the analytic strain derivative at the relaxed
  state), and ``B = −A dP/dA`` from the virial pressure,

along the symmetric paths ``I + γ S`` (fixed-box curvatures) and the area-preserving shears
``diag(e^{γ/2}, e^{−γ/2})`` and Lees–Edwards ``[[1, γ], [0, 1]]`` (both senses): the shear
moduli directly.  Rattlers are found here again (fewer than 3 contacts, iteratively) and left
out, as the code documents.
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from isostat.elastic.framework import Framework
from isostat.packing.isotropic import (
    IsotropicNetwork,
    generate_isotropic_packing,
    isotropic_framework,
)
from isostat.packing.moduli import packing_hessian, packing_moduli

#: The issue's standard: moduli from the Hessian equal the true energy's to 1e-3 relative.
FD_RTOL = 1e-3
#: Pairs closer than ``σ + REACH`` are in the energy (contacts cannot form farther out under
#: strains of 1e-6).
REACH = 0.05
#: ``D = F − I`` of the undeformed box.
NO_STRAIN = np.zeros((2, 2))


class TrueEnergy:
    """The pair energy of a packing's non-rattler grains under a homogeneous deformation."""

    def __init__(self, pack):
        x = np.asarray(pack.positions, float)
        L = pack.box
        rad = 0.5 * np.asarray(pack.diameters, float)
        n = len(x)
        i, j = np.triu_indices(n, 1)
        d = x[j] - x[i]
        d -= L * np.round(d / L)
        sig = rad[i] + rad[j]
        near = np.hypot(*d.T) < sig + REACH
        i, j, d, sig = i[near], j[near], d[near], sig[near]
        # rattlers, found again: fewer than 3 touching neighbours, iteratively
        touching = np.hypot(*d.T) < sig
        alive = np.ones(n, bool)
        while True:
            t = touching & alive[i] & alive[j]
            deg = np.bincount(i[t], minlength=n) + np.bincount(j[t], minlength=n)
            drop = alive & (deg < 3)
            if not drop.any():
                break
            alive &= ~drop
        keep = alive[i] & alive[j]
        idx = -np.ones(n, int)
        idx[alive] = np.arange(alive.sum())
        self.i, self.j = idx[i[keep]], idx[j[keep]]
        self.r0, self.sig = d[keep], sig[keep]
        self.n = int(alive.sum())
        self.alpha = pack.alpha
        self.area = L * L

    def vectors(self, u, D):
        """Bar vectors at the deformation ``F = I + D`` (``D`` given exactly: the strain is
        then exactly as meant, ``1 + D`` would round it) and displacements ``u``."""
        u = u.reshape(-1, 2)
        return self.r0 + self.r0 @ D.T + u[self.j] - u[self.i]

    def overlaps(self, u, D):
        return self.sig - np.hypot(*self.vectors(u, D).T)

    def energy(self, u, D):
        ov = np.clip(self.overlaps(u, D), 0.0, None)
        return float(np.sum(ov**self.alpha) / self.alpha)

    def _pair_force(self, u, D):
        r = self.vectors(u, D)
        dist = np.hypot(*r.T)
        f = np.clip(self.sig - dist, 0.0, None) ** (self.alpha - 1.0)
        return r, dist, f

    def gradient(self, u, D):
        r, dist, f = self._pair_force(u, D)
        t = (f / dist)[:, None] * r          # dU/dr = -f n: pushes j away from i
        g = np.empty((self.n, 2))
        for c in range(2):
            g[:, c] = (np.bincount(self.i, t[:, c], minlength=self.n)
                       - np.bincount(self.j, t[:, c], minlength=self.n))
        return g.ravel()

    def second_difference(self, plus, minus, u0):
        """``U(+) + U(−) − 2 U(0)`` for states ``(u, D)``, summed bar by bar from the small
        length changes (no cancellation of the large energies: ``V(δ0 − d) − V(δ0)`` as
        ``V(δ0) expm1(α log1p(−d/δ0))``); only pairs in contact in all three states."""
        r0 = self.vectors(u0, np.zeros((2, 2)))
        l0 = np.hypot(*r0.T)
        d0 = self.sig - l0
        out = np.zeros(len(l0))
        touching = d0 > 0
        for u, D in (plus, minus):
            du = (u - u0).reshape(-1, 2)
            dr = self.r0 @ D.T + du[self.j] - du[self.i]
            dl = np.einsum("bi,bi->b", dr, 2 * r0 + dr) / (np.hypot(*(r0 + dr).T) + l0)
            touching &= d0 - dl > 0
            with np.errstate(invalid="ignore", divide="ignore"):
                out += d0**self.alpha / self.alpha * np.expm1(self.alpha * np.log1p(-dl / d0))
        return float(np.sum(out[touching]))

    def strain_derivative(self, u, D, dF):
        """``dU/dγ`` at fixed ``u`` for ``dF/dγ = dF``: ``Σ_b (dU/dr_b) · (dF r0_b)``."""
        r, dist, f = self._pair_force(u, D)
        return float(np.sum(-(f / dist) * np.einsum("bi,bi->b", r, self.r0 @ dF.T)))

    def pressure(self, u, D):
        r, dist, f = self._pair_force(u, D)
        return float(np.sum(f * dist) / (2.0 * self.area * abs(np.linalg.det(np.eye(2) + D))))

    def fd_hessian(self, u, D, eps=1e-7):
        m = 2 * self.n
        H = np.empty((m, m))
        for a in range(m):
            e = np.zeros(m)
            e[a] = eps
            H[:, a] = (self.gradient(u + e, D) - self.gradient(u - e, D)) / (2 * eps)
        return 0.5 * (H + H.T)

    def newton_matrix(self, u, D):
        """LU of the finite-difference Hessian, grain 0 pinned (the translations)."""
        from scipy.linalg import lu_factor

        return lu_factor(self.fd_hessian(u, D)[2:, 2:])

    def relax(self, D, lu, u=None, iterations=40):
        """Newton on the true energy (the matrix ``lu`` of :meth:`newton_matrix`, reused: the
        strains are tiny, so it stays an excellent approximation), to the rounding floor."""
        from scipy.linalg import lu_solve

        u = np.zeros(2 * self.n) if u is None else u.copy()
        history = []
        for _ in range(iterations):
            g = self.gradient(u, D)
            history.append(np.abs(g).max())
            # stop when the residual no longer falls (the rounding floor)
            if len(history) > 3 and history[-1] >= 0.5 * min(history[:-1]):
                break
            step = np.zeros_like(u)
            step[2:] = lu_solve(lu, -g[2:])
            u = u + step
        return u
    def contacts(self, u, D):
        return self.overlaps(u, D) > 0


def _paths(h):
    """Deformations ``D(γ) = F(γ) − I`` and ``dF/dγ``: name -> function of γ."""
    S_pure = np.diag([0.5, -0.5])
    S_simple = np.array([[0.0, 0.5], [0.5, 0.0]])
    return {
        "bulk": lambda g: (g * np.eye(2), np.eye(2)),
        "pure_sym": lambda g: (g * S_pure, S_pure),
        "simple_sym": lambda g: (g * S_simple, S_simple),
        "pure_exp": lambda g: (np.diag([math.expm1(g / 2), math.expm1(-g / 2)]),
                               np.diag([0.5 * math.exp(g / 2), -0.5 * math.exp(-g / 2)])),
        "lees_edwards_x": lambda g: (np.array([[0.0, g], [0.0, 0.0]]),
                                     np.array([[0.0, 1.0], [0.0, 0.0]])),
        "lees_edwards_y": lambda g: (np.array([[0.0, 0.0], [g, 0.0]]),
                                     np.array([[0.0, 0.0], [1.0, 0.0]])),
    }


def finite_difference_moduli(pack, h):
    """Every modulus of the packing from the true energy (module docstring), and the relaxed
    reference state (the packing is balanced only to its force tolerance)."""
    te = TrueEnergy(pack)
    lu = te.newton_matrix(np.zeros(2 * te.n), NO_STRAIN)
    u0 = te.relax(NO_STRAIN, lu)
    c0 = te.contacts(u0, NO_STRAIN)
    curv, stress, P = {}, {}, {}
    for name, path in _paths(h).items():
        states, vals = {}, {}
        for sgn in (1, -1):
            D, dF = path(sgn * h)
            u = te.relax(D, lu, u0)
            assert np.array_equal(te.contacts(u, D), c0), f"{name}: contact set changed"
            states[sgn] = (u, D)
            vals[sgn] = (te.strain_derivative(u, D, dF), te.pressure(u, D))
        curv[name] = te.second_difference(states[1], states[-1], u0) / (h * h) / te.area
        stress[name] = (vals[1][0] - vals[-1][0]) / (2 * h) / te.area
        P[name] = (vals[1][1], vals[-1][1])
    # B = -A dP/dA along the isotropic path, A(γ) = A0 (1 + γ)^2
    dA = te.area * ((1 + h) ** 2 - (1 - h) ** 2)
    bulk_thermo = -te.area * (P["bulk"][0] - P["bulk"][1]) / dA
    net = isotropic_framework(pack)
    pos = np.array(pack.positions)
    pos[net.grain] += u0.reshape(-1, 2)
    return SimpleNamespace(curvature=curv, stress=stress, pressure=te.pressure(u0, NO_STRAIN),
                           bulk_thermo=bulk_thermo, energy=te,
                           relaxed=replace(pack, positions=pos))


def _check_against_true_energy(pack, h, rtol=FD_RTOL):
    fd = finite_difference_moduli(pack, h)
    # the moduli of the reference state the finite differences start from: near jamming the
    # smallest moduli move by ~1e-3 within the packing's force tolerance (Hertz, p = 1e-4)
    m = packing_moduli(fd.relaxed)
    assert m.trusted and m.unstable_modes == 0
    P = m.pressure
    assert P == pytest.approx(fd.pressure, rel=1e-9)
    for route in (fd.stress, fd.curvature):
        # fixed-box curvatures along I + γS
        assert route["bulk"] / 4 == pytest.approx(m.bulk_modulus_fixed_box, rel=rtol)
        assert route["pure_sym"] == pytest.approx(m.shear_pure + P / 2, rel=rtol)
        assert route["simple_sym"] == pytest.approx(m.shear_simple + P / 2, rel=rtol)
        # the stress-strain moduli from the area-preserving paths: no pressure term needed
        assert route["pure_exp"] == pytest.approx(m.shear_pure, rel=rtol)
        le = 0.5 * (route["lees_edwards_x"] + route["lees_edwards_y"])
        assert le == pytest.approx(m.shear_simple, rel=rtol)
    assert fd.bulk_thermo == pytest.approx(m.bulk_modulus, rel=rtol)
    return m, fd


@pytest.mark.parametrize("n, pressure, contact, seed", [
    (64, 1e-2, "harmonic", 3), (64, 1e-3, "hertz", 5),
    (128, 1e-3, "harmonic", 1), (128, 1e-2, "hertz", 2),
])
def test_moduli_equal_the_curvature_of_the_true_energy(n, pressure, contact, seed):
    pack = generate_isotropic_packing(n, pressure, contact=contact, seed=seed)
    assert pack.converged
    m, _ = _check_against_true_energy(pack, h=1e-6)
    # the contact-force term softens (it is negative semidefinite for repulsive contacts, so
    # the relaxed minimum of the stressed form is the lower one): the unstressed network's G
    # is larger.  G itself may be negative: a packing relaxed at fixed box shape need not be
    # stable under shear (Dagois-Bohy et al. 2012); the default path's packing at N = 64,
    # p = 1e-2, seed 3 has G = -0.038, its finite-difference curvatures agreeing above.
    assert m.shear_modulus_unstressed > m.shear_modulus


@pytest.mark.slow
@pytest.mark.parametrize("n, pressure, contact, seed", [
    (256, 1e-4, "harmonic", 1), (256, 1e-3, "hertz", 1), (512, 1e-2, "harmonic", 2),
    (512, 1e-4, "hertz", 3), (1000, 1e-4, "harmonic", 1), (1000, 1e-3, "hertz", 4),
])
def test_moduli_equal_the_true_energy_at_large_n(n, pressure, contact, seed):
    pack = generate_isotropic_packing(n, pressure, contact=contact, seed=seed)
    assert pack.converged
    # 1e-7: near a shear instability (a packing relaxed at fixed box shape can have G < 0,
    # Dagois-Bohy et al. 2012; N = 1000 Hertz seed 4 has G_simple < 0) the O(h^2) terms are
    # large: 1e-6 misses by 1.7e-2, 1e-7 by 1.5e-4, 3e-8 by 1.3e-5
    _check_against_true_energy(pack, h=1e-7)


@pytest.fixture(scope="module")
def small():
    return generate_isotropic_packing(64, 1e-3, seed=1)


def test_hessian_is_the_finite_difference_of_the_true_gradient(small):
    te = TrueEnergy(small)
    net = isotropic_framework(small)
    assert te.n == net.framework.n_joints
    H = packing_hessian(small, network=net).toarray()
    Hfd = te.fd_hessian(np.zeros(2 * te.n), NO_STRAIN)
    assert np.abs(H - Hfd).max() <= 1e-6 * np.abs(H).max()


def test_hessian_is_positive_beyond_the_two_translations(small):
    H = packing_hessian(small).toarray()
    w = np.linalg.eigvalsh(H)
    scale = np.abs(w).max()
    assert np.all(np.abs(w[:2]) < 1e-12 * scale)
    lowest = w[2]
    assert lowest > 1e-8 * scale
    # the contact-force term lowers it: the unstressed network's is higher
    net = isotropic_framework(small)
    r = net.bond_vectors
    n = r / np.hypot(*r.T)[:, None]
    kb = net.framework.stiffness
    Hu = np.zeros_like(H)
    for b, (i, j) in enumerate(net.framework.bonds):
        blk = kb[b] * np.outer(n[b], n[b])
        for p, q, s in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
            Hu[2 * p:2 * p + 2, 2 * q:2 * q + 2] += s * blk
    assert np.linalg.eigvalsh(Hu)[2] > lowest
    m = packing_moduli(small)
    assert m.unstable_modes == 0
    assert packing_moduli(small, method="dense").bulk_modulus == pytest.approx(
        m.bulk_modulus, rel=1e-10)


# ----------------------------------------------------------------------------- crystals

def _compressed_hexagonal(overlap, a=1.0, cells=4):
    """Triangular crystal of spacing ``a``, disks of diameter ``a + overlap``: every bar
    carries ``f = overlap`` (harmonic)."""
    pos, bonds = [], []
    w, h = cells, 2 * cells
    for r in range(h):
        for c in range(w):
            pos.append([a * (c + 0.5 * (r % 2)), a * r * math.sqrt(3) / 2])
    idx = lambda c, r: (r % h) * w + (c % w)  # noqa: E731
    for r in range(h):
        for c in range(w):
            par = r % 2
            bonds += [(idx(c, r), idx(c + 1, r)), (idx(c, r), idx(c - 1 + par, r + 1)),
                      (idx(c, r), idx(c + par, r + 1))]
    lx, ly = a * w, a * h * math.sqrt(3) / 2
    m = len(bonds)
    fw = Framework(np.array(pos), np.array(bonds), period_x=lx, period_y=ly,
                   stiffness=np.ones(m))
    net = IsotropicNetwork(framework=fw, grain=np.arange(len(pos)),
                           force=np.full(m, overlap), overlap=np.full(m, overlap),
                           bond_vectors=fw.bond_vectors())
    pack = SimpleNamespace(area=lx * ly, alpha=2.0)
    return pack, net, a + overlap


def test_compressed_hexagonal_crystal_bulk_modulus_is_minus_a_dp_da():
    f, a = 0.01, 1.0
    pack, net, sigma = _compressed_hexagonal(f, a)
    m = packing_moduli(pack, network=net)
    assert m.trusted and m.unstable_modes == 0
    # P(a) = sqrt(3) f(a) / a with f = σ - a, A ∝ a^2: B = -(a/2) dP/da (by hand)
    assert m.pressure == pytest.approx(math.sqrt(3) * f / a, rel=1e-12)
    assert m.bulk_modulus == pytest.approx(math.sqrt(3) * (a + f) / (2 * a), rel=1e-12)
    assert m.bulk_modulus_fixed_box == pytest.approx(m.bulk_modulus - m.pressure / 2, rel=1e-12)


def test_compressed_hexagonal_crystal_shear_equals_the_lattice_energy():
    """A Bravais lattice deforms affinely: G is the curvature of Σ V(|F r|) along an
    area-preserving shear, here by finite differences."""
    f, a = 0.02, 1.0
    pack, net, sigma = _compressed_hexagonal(f, a)
    m = packing_moduli(pack, network=net)
    r0 = net.bond_vectors

    def energy(F):
        ov = np.clip(sigma - np.hypot(*(r0 @ F.T).T), 0, None)
        return 0.5 * np.sum(ov**2)

    h = 1e-4
    for name, path in (("pure", lambda g: np.diag([math.exp(g / 2), math.exp(-g / 2)])),
                       ("simple", lambda g: np.array([[1.0, g], [0.0, 1.0]]))):
        c = (energy(path(h)) + energy(path(-h)) - 2 * energy(np.eye(2))) / h**2 / pack.area
        got = m.shear_pure if name == "pure" else m.shear_simple
        assert c == pytest.approx(got, rel=1e-6)
    # the prestress softens the crystal: G = sqrt(3)/4 (k - 3 f / a) (the expansion of the
    # same lattice sum by hand), below the unstressed sqrt(3) k / 4
    assert m.shear_modulus == pytest.approx(math.sqrt(3) / 4 * (1 - 3 * f / a), rel=1e-9)
    assert m.shear_modulus_unstressed == pytest.approx(math.sqrt(3) / 4, rel=1e-9)


def test_overcompressed_crystal_is_reported_unstable():
    # beyond f/a = k/3 the triangular crystal's shear modulus is negative and the fixed-box
    # Hessian has negative modes: counted (SuperLU inertia = dense eigenvalues), not trusted
    pack, net, _ = _compressed_hexagonal(0.5)
    m = packing_moduli(pack, network=net)
    H = packing_hessian(pack, network=net).toarray()
    neg = int(np.sum(np.linalg.eigvalsh(H[2:, 2:]) < 0))
    assert neg > 0 and m.unstable_modes == neg
    assert not m.trusted and math.isnan(m.shear_modulus) and "negative" in m.reason


def test_bad_method_is_refused(small):
    with pytest.raises(ValueError, match="method"):
        packing_moduli(small, method="cg")
