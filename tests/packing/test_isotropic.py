"""Isotropic packings at a target pressure (issue 18): balance, counting, rigidity, moduli.

Independent routes: forces and the virial pressure recomputed in NumPy over all pairs; the
self-stress count from a dense SVD; moduli by finite differences of a nonlinear spring network
minimised by SciPy; crystals with known moduli.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from isostat.elastic.framework import Framework
from isostat.packing.isotropic import (count_isotropic_contacts, find_isotropic_contacts,
                                       generate_isotropic_packing, isotropic_framework,
                                       isotropic_rigidity, relax_isotropic)
from isostat.packing.moduli import isotropic_susceptibility, network_moduli, packing_moduli

#: Crystal moduli are exact up to rounding of sums over ~100 bars.
CRYSTAL_RTOL = 1e3 * np.finfo(float).eps


@pytest.fixture(scope="module")
def harmonic():
    return generate_isotropic_packing(64, 1e-3, seed=1)


@pytest.fixture(scope="module")
def lowest(harmonic):
    # decompressed towards jamming: few excess contacts
    return relax_isotropic(relax_isotropic(harmonic, 1e-5), 1e-6)


def _numpy_forces(pack):
    """All pairs, minimum image, contact law f = k δ^(α-1): forces (n, 2) and P."""
    x, L = np.asarray(pack.positions), pack.box
    r = 0.5 * pack.diameters
    d = x[None, :, :] - x[:, None, :]
    d -= L * np.round(d / L)
    dist = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(dist, np.inf)
    ov = np.clip(r[:, None] + r[None, :] - dist, 0.0, None)
    f = ov ** (pack.alpha - 1.0)
    F = -np.sum((f / dist)[..., None] * d, axis=1)
    virial = 0.5 * np.sum(f * np.where(np.isfinite(dist), dist, 0.0))
    return F, virial / (2 * L * L)


@pytest.mark.parametrize("contact", ["harmonic", "hertz"])
def test_force_and_pressure_balance_within_tolerance(contact, harmonic):
    pack = harmonic if contact == "harmonic" else generate_isotropic_packing(
        48, 1e-3, contact="hertz", seed=2)
    assert pack.converged
    F, P = _numpy_forces(pack)
    assert np.abs(F).max() <= pack.force_tol * pack.pressure * 1.0001
    assert abs(P - pack.pressure) <= pack.pressure_tol * pack.pressure * 1.0001
    assert P == pytest.approx(pack.internal_pressure, rel=1e-9)


def test_polydisperse_mixture_and_seed_sequence():
    a = generate_isotropic_packing(32, 1e-2, mixture="polydisperse", polydispersity=0.2,
                                   seed=np.random.SeedSequence(5, spawn_key=(0,)))
    b = generate_isotropic_packing(32, 1e-2, mixture="polydisperse", polydispersity=0.2,
                                   seed=np.random.SeedSequence(5, spawn_key=(0,)))
    assert a.converged and np.array_equal(a.positions, b.positions)
    assert len(np.unique(a.diameters)) == 32 and a.polydispersity == pytest.approx(0.2, rel=0.4)


def test_bidisperse_is_half_and_half_with_ratio():
    p = generate_isotropic_packing(20, 1e-2, seed=0)
    small, large = np.unique(p.diameters)
    assert large / small == pytest.approx(1.4) and np.sum(p.diameters == small) == 10
    assert p.diameters.mean() == pytest.approx(1.0)


def test_maxwell_count_and_rigidity_agree_at_the_lowest_pressure(lowest):
    assert lowest.converged and lowest.pressure == 1e-6
    cc = count_isotropic_contacts(lowest)
    n_nr = cc.n_grains - cc.n_rattlers
    assert cc.maxwell_count == 2 * n_nr - 2 + 1
    rig = isotropic_rigidity(lowest)
    assert rig.floppy_modes == 0
    assert rig.n_redundant == cc.excess_contacts
    assert rig.isostatic == (cc.excess_contacts == 0)
    # independent: dense SVD of the fixed-box compatibility matrix (translations its kernel)
    net = isotropic_framework(lowest)
    u = net.bond_vectors / np.hypot(*net.bond_vectors.T)[:, None]
    A = np.zeros((net.framework.n_bonds, 2 * net.framework.n_joints))
    for b, (i, j) in enumerate(net.framework.bonds):
        A[b, 2 * i:2 * i + 2] = -u[b]
        A[b, 2 * j:2 * j + 2] = u[b]
    s = np.linalg.svd(A, compute_uv=False)
    rank = int(np.sum(s > s.max() * max(A.shape) * 1e-12))
    assert rank == rig.rank
    # the contact forces are a self-stress of the fixed box (balanced without a load)
    assert np.abs(A.T @ net.force).max() <= 10 * lowest.force_tol * lowest.pressure


def test_rattlers_have_fewer_than_three_contacts(harmonic):
    c = find_isotropic_contacts(harmonic)
    cc = count_isotropic_contacts(harmonic, c)
    alive = ~cc.rattlers[c.i] & ~cc.rattlers[c.j]
    deg = np.bincount(c.i[alive], minlength=64) + np.bincount(c.j[alive], minlength=64)
    assert np.all(deg[~cc.rattlers] >= 3) and np.all(deg[cc.rattlers] == 0)


def _hexagonal(nx=6, ny=6, k=1.0):
    pos = np.array([[(i + 0.5 * (j % 2)), j * math.sqrt(3) / 2] for j in range(ny)
                    for i in range(nx)])
    idx = lambda i, j: (j % ny) * nx + (i % nx)  # noqa: E731
    bonds = []
    for j in range(ny):
        for i in range(nx):
            bonds.append((idx(i, j), idx(i + 1, j)))
            shift = 0 if j % 2 == 0 else 1
            bonds += [(idx(i, j), idx(i + shift, j + 1)), (idx(i, j), idx(i + shift - 1, j + 1))]
    lx, ly = float(nx), ny * math.sqrt(3) / 2
    return Framework(pos, np.array(bonds), period_x=lx, period_y=ly,
                     stiffness=np.full(len(bonds), k)), lx * ly


def test_hexagonal_crystal_has_its_known_moduli_exactly():
    fw, area = _hexagonal(k=2.0)
    m = network_moduli(fw, area)
    # triangular spring lattice: B = sqrt(3) k / 2, G = sqrt(3) k / 4 (any spacing)
    assert m.trusted
    assert m.bulk_modulus == pytest.approx(math.sqrt(3), rel=CRYSTAL_RTOL)
    assert m.shear_pure == pytest.approx(math.sqrt(3) / 2, rel=CRYSTAL_RTOL)
    assert m.shear_simple == pytest.approx(math.sqrt(3) / 2, rel=CRYSTAL_RTOL)


def test_square_lattice_with_diagonals_separates_the_two_shears():
    n, k, kd = 5, 1.0, 0.25
    pos = np.array([[i, j] for j in range(n) for i in range(n)], dtype=float)
    idx = lambda i, j: (j % n) * n + (i % n)  # noqa: E731
    bonds, stiff = [], []
    for j in range(n):
        for i in range(n):
            for (a, b), s in (((1, 0), k), ((0, 1), k), ((1, 1), kd), ((-1, 1), kd)):
                bonds.append((idx(i, j), idx(i + a, j + b)))
                stiff.append(s)
    fw = Framework(pos, np.array(bonds), period_x=n, period_y=n, stiffness=np.array(stiff))
    m = network_moduli(fw, n * n)
    # c11 = k + kd, c12 = c44 = kd: B = (k + 2 kd)/2, G_pure = k/2, G_simple = kd
    assert m.bulk_modulus == pytest.approx((k + 2 * kd) / 2, rel=CRYSTAL_RTOL)
    assert m.shear_pure == pytest.approx(k / 2, rel=CRYSTAL_RTOL)
    assert m.shear_simple == pytest.approx(kd, rel=CRYSTAL_RTOL)


def _fd_modulus(net, area, strain, h=1e-4):
    """Finite differences of the nonlinear spring network (rest lengths = present lengths,
    stiffness k_b), the box deformed by ±h·strain and the grains relaxed by SciPy."""
    from scipy.optimize import minimize

    fw = net.framework
    x0 = np.asarray(fw.positions)
    b0, b1 = fw.bonds[:, 0], fw.bonds[:, 1]
    r0 = net.bond_vectors
    l0 = np.hypot(*r0.T)
    k = fw.stiffness

    def energy(e):
        F = np.eye(2) + e * strain
        # bar vector under the affine map plus the relative displacement of its ends
        base = r0 @ F.T

        def fun(u):
            u = u.reshape(-1, 2)
            v = base + u[b1] - u[b0]
            length = np.hypot(*v.T)
            dl = length - l0
            g = np.zeros_like(u)
            t = (k * dl / length)[:, None] * v
            np.add.at(g, b1, t)
            np.add.at(g, b0, -t)
            return 0.5 * np.sum(k * dl**2), g.ravel()

        res = minimize(fun, np.zeros(x0.size), jac=True, method="L-BFGS-B",
                       options={"ftol": 1e-30, "gtol": 1e-15, "maxiter": 20000,
                                "maxcor": 50})
        return res.fun

    return (energy(h) + energy(-h)) / (h * h) / area  # = 2 E(h) / (h^2 A) = 2 × energy density / h^2


def test_unstressed_moduli_from_the_solver_equal_finite_differences():
    # the contact network at rest (stiffness term only: packing_moduli(...).unstressed); the
    # packing's own moduli, with the contact-force term, are tested in test_moduli.py
    pack = generate_isotropic_packing(24, 1e-2, seed=4)
    net = isotropic_framework(pack)
    m = packing_moduli(pack, network=net).unstressed
    assert m.trusted
    # energy density: 2 B h^2 (unit isotropic strain), G h^2 / 2 (simple shear)
    bulk = 0.25 * _fd_modulus(net, pack.area, np.eye(2))
    shear = 1.0 * _fd_modulus(net, pack.area, np.array([[0.0, 0.5], [0.5, 0.0]]))
    assert bulk == pytest.approx(m.bulk_modulus, rel=1e-4)
    assert shear == pytest.approx(m.shear_simple, rel=1e-3)
    assert m.affine_bulk >= m.bulk_modulus and m.affine_shear >= m.shear_modulus


def test_susceptibility_is_a_trusted_solve_and_grows_towards_jamming(harmonic, lowest):
    hi, lo = isotropic_susceptibility(harmonic), isotropic_susceptibility(lowest)
    assert hi.trusted and lo.trusted
    assert lo.susceptibility > hi.susceptibility > 0


@pytest.mark.parametrize("kwargs, match", [
    ({"pressure": 1.0}, "pressure"), ({"pressure": 0.0}, "pressure"),
    ({"contact": "linear"}, "contact"), ({"mixture": "mono"}, "mixture"),
    ({"force_tol": 0.0}, "force_tol"), ({"n_grains": 2}, "n_grains"),
    ({"size_ratio": 0.5}, "size_ratio"),
])
def test_bad_arguments_are_refused(kwargs, match):
    args = {"n_grains": 16, "pressure": 1e-3, **kwargs}
    with pytest.raises(ValueError, match=match):
        generate_isotropic_packing(**args)


def test_cli_isotropic_record_validates_against_its_schema(capsys):
    import json

    from isostat.cli import main, schemas

    assert main(["packing", "--protocol", "isotropic", "--grains", "24", "--pressure", "1e-3",
                 "--seed", "2", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert schemas.validate(rec, schemas.SCHEMAS["packing"]) == []
    assert schemas.unexplained_nulls(rec) == []
    for key in ("pressure", "packing_fraction", "bulk_modulus", "shear_modulus", "shear_pure",
                "shear_simple", "bulk_modulus_fixed_box", "shear_modulus_fixed_box",
                "bulk_modulus_unstressed", "shear_modulus_unstressed"):
        assert isinstance(rec[key], float)
    # the packing's moduli (full Hessian) and the fixed-box curvatures differ by P/2
    assert rec["bulk_modulus"] - rec["bulk_modulus_fixed_box"] == pytest.approx(
        rec["internal_pressure"] / 2, rel=1e-4)
    assert rec["unstable_modes"] == 0
    assert rec["maxwell_count"] == 2 * (rec["grains"] - rec["rattlers"]) - 1
    assert rec["excess_contacts"] == rec["contacts"] - rec["maxwell_count"]
    assert main(["packing", "--protocol", "isotropic", "--grains", "24", "--width", "5"]) != 0
    assert "--width applies to --protocol gravity only" in capsys.readouterr().err
    # the final stage's minimiser is recorded (the compiled L-BFGS by default, line-search
    # trials counted as evaluations); --minimiser fire asks for FIRE alone
    assert rec["minimiser"] == "lbfgs" and rec["force_evaluations"] >= rec["steps"] > 0
    assert main(["packing", "--protocol", "isotropic", "--grains", "24", "--pressure", "1e-3",
                 "--seed", "2", "--minimiser", "fire", "--json"]) == 0
    fi = json.loads(capsys.readouterr().out)
    assert fi["minimiser"] == "fire" and fi["force_evaluations"] == fi["steps"] > 0
    assert fi["converged"] and schemas.validate(fi, schemas.SCHEMAS["packing"]) == []
    assert main(["packing", "--grains", "24", "--minimiser", "fire"]) != 0
    assert "--minimiser applies to --protocol isotropic only" in capsys.readouterr().err


def test_jamming_fits_recover_known_exponents_and_offsets():
    """Synthetic packings with Δz = 2 p^0.5, φ = 0.84 + 3 p, z = 3.99 + 2 p^0.5,
    B = 0.35, G = 0.3 p^0.5 (and per-packing noise): the fits return those numbers."""
    from types import SimpleNamespace

    from isostat.packing.jamming import jamming_scaling

    rng = np.random.default_rng(0)
    p = 10.0 ** np.arange(-2, -6.01, -0.5)
    n = 12
    noise = 1 + 0.01 * rng.standard_normal((n, 1))
    dz = 2 * p**0.5 * noise
    data = {"converged": np.ones((n, len(p)), dtype=bool),
            "excess_coordination": dz, "excess_contacts": 1e3 * dz,
            "packing_fraction": 0.84 + 3 * p * noise, "coordination": 3.99 + 2 * p**0.5 * noise,
            "bulk_modulus": 0.35 * noise + 0 * p, "shear_modulus": 0.3 * p**0.5 * noise,
            "mean_overlap": 0.7 * p * noise}
    res = SimpleNamespace(task=SimpleNamespace(pressures=p, contact="harmonic"), data=data)
    js = jamming_scaling(res, n_boot=50)
    e = js.exponents
    assert e["excess_coordination"].exponent == pytest.approx(0.5, abs=1e-9)
    assert e["shear_modulus"].exponent == pytest.approx(0.5, abs=1e-9)
    assert e["bulk_modulus"].exponent == pytest.approx(0.0, abs=1e-9)
    assert e["ratio_vs_excess"].exponent == pytest.approx(1.0, abs=1e-9)
    assert e["excess_vs_overlap"].exponent == pytest.approx(0.5, abs=1e-9)
    assert js.phi_c == pytest.approx(0.84, abs=1e-4) and js.z_c == pytest.approx(3.99, abs=1e-3)
    assert e["packing_fraction"].exponent == pytest.approx(1.0, abs=0.02)
    assert 0 < js.phi_c_err < 1e-3 and e["excess_coordination"].samples == n


def test_phi_c_error_is_the_jackknife_over_packings():
    """Packings that differ only in their jamming density (φ_k(p) = φ_J,k + 3 p): the
    offset fit returns the mean of φ_J,k, a linear statistic of the packings, whose standard
    error is exactly SD(φ_J) / sqrt(n); the leave-one-packing-out jackknife gives that, the
    bootstrap (the error quoted before) sqrt((n-1)/n) of it on average."""
    from types import SimpleNamespace

    from isostat.packing.jamming import jamming_scaling

    rng = np.random.default_rng(3)
    p = 10.0 ** np.arange(-2, -6.01, -0.5)
    n = 8
    phi_j = 0.842 + 0.0026 * rng.standard_normal((n, 1))
    ones = np.ones((n, len(p)))
    data = {"converged": ones.astype(bool), "excess_coordination": 2 * p**0.5 * ones,
            "excess_contacts": 1e3 * p**0.5 * ones, "packing_fraction": phi_j + 3 * p,
            "coordination": 3.99 + 2 * p**0.5 + 0.01 * (phi_j - 0.842),
            "bulk_modulus": 0.35 * ones, "shear_modulus": 0.3 * p**0.5 * ones,
            "mean_overlap": 0.7 * p * ones}
    res = SimpleNamespace(task=SimpleNamespace(pressures=p, contact="harmonic"), data=data)
    js = jamming_scaling(res, n_boot=50)
    assert js.phi_c == pytest.approx(float(phi_j.mean()), abs=1e-9)
    assert js.phi_c_err == pytest.approx(float(phi_j.std(ddof=1)) / math.sqrt(n), rel=1e-5)


def _synthetic_scaling(p, data, n_boot):
    from types import SimpleNamespace

    from isostat.packing.jamming import jamming_scaling

    res = SimpleNamespace(task=SimpleNamespace(pressures=p, contact="harmonic"), data=data)
    return jamming_scaling(res, min_excess=4.0, n_boot=n_boot, seed=1)


def test_power_law_error_is_the_unbiased_standard_error_over_packings():
    """Packings whose bulk moduli differ only in their exponent (B_k = 0.35 p^{b_k}, b_k of SD
    1e-4): the fitted exponent is, to first order, the mean of the b_k, whose standard error
    is SD(b) / sqrt(n).  The plain bootstrap gives sqrt((n-1)/n) of it (18 % short at n = 3,
    the error quoted before issue 25); the quoted error must be the unbiased one (up to the
    600 replicates' Monte Carlo noise, ~3 %)."""
    rng = np.random.default_rng(5)
    p = 10.0 ** np.arange(-2, -6.01, -0.5)
    n = 3
    b = 1e-4 * rng.standard_normal((n, 1))
    ones = np.ones((n, len(p)))
    data = {"converged": ones.astype(bool), "excess_coordination": 2 * p**0.5 * ones,
            "excess_contacts": 1e3 * p**0.5 * ones, "packing_fraction": 0.84 + 3 * p * ones,
            "coordination": 3.99 + 2 * p**0.5 * ones, "bulk_modulus": 0.35 * p**b,
            "shear_modulus": 0.3 * p**0.5 * ones, "mean_overlap": 0.7 * p * ones}
    e = _synthetic_scaling(p, data, 600).exponents["bulk_modulus"]
    assert e.exponent == pytest.approx(float(b.mean()), abs=1e-7)
    assert e.exponent_err == pytest.approx(float(b.std(ddof=1)) / math.sqrt(n), rel=0.1)


def test_power_law_error_includes_the_choice_of_its_window():
    """Identical packings except for their excess contacts at one pressure (3 or 5, two
    each): the packing mean there is exactly ``min_excess`` = 4, so the data's window holds
    that pressure and a resample's holds it when at least 2 of its 4 draws are 5s, with
    probability q = P(Bin(4, 1/2) >= 2) = 11/16.  G/B bends (G/B = Δz (1 + 30 Δz)), so the
    two windows give slopes s_5 and s_4, and the estimator's SD is |s_5 - s_4| sqrt(q (1 - q))
    (times sqrt(n/(n-1)), the bootstrap's plug-in correction).  A window held fixed would
    quote 0; Δz, an exact power law, has the same slope on both windows and error 0.  (600
    replicates: the Monte Carlo noise of the error is ~2 %.)"""
    p = 10.0 ** np.arange(-2, -6.01, -0.5)
    n = 4
    ones = np.ones((n, len(p)))
    excess = np.where(np.arange(len(p)) < 4, 100.0, 0.0) * ones
    excess[:, 4] = [3, 5] * 2
    dz = 2 * p**0.5
    bulk = 0.35 * ones
    data = {"converged": ones.astype(bool), "excess_coordination": dz * ones,
            "excess_contacts": excess, "packing_fraction": 0.84 + 3 * p * ones,
            "coordination": 3.99 + dz * ones, "bulk_modulus": bulk,
            "shear_modulus": bulk * dz * (1 + 30 * dz), "mean_overlap": 0.7 * p * ones}
    js = _synthetic_scaling(p, data, 600)
    r = np.log(dz * (1 + 30 * dz))
    s4, s5 = (float(np.polyfit(np.log(dz[:k]), r[:k], 1)[0]) for k in (4, 5))
    q = 11 / 16
    e = js.exponents["ratio_vs_excess"]
    assert e.points == 5 and e.exponent == pytest.approx(s5, abs=1e-12)
    assert abs(s5 - s4) > 0.01
    assert e.exponent_err == pytest.approx(abs(s5 - s4) * math.sqrt(q * (1 - q) * n / (n - 1)),
                                           rel=0.06)
    assert js.exponents["excess_coordination"].exponent_err == pytest.approx(0.0, abs=1e-12)


def test_fit_is_untrusted_where_a_window_mean_is_not_positive():
    """Four identical packings except for G at one window pressure, where one packing has
    G = -2.5 g against +g for the others (as with the contact-force term near jamming): the
    data's mean is positive (0.5 g / 4), and a resample's is not when it draws that packing
    at least twice, with probability P(Bin(4, 1/4) >= 2) = 67/256 = 26 %.  Those resamples fit
    other pressures, so G's and G/B's fits are untrusted, with the share (up to the 600
    replicates' Monte Carlo noise, 1.8 %) in the reason; Δz and B stay trusted.  With two such
    packings the data's own mean is negative: that pressure drops out of the fit, said too."""
    import re

    p = 10.0 ** np.arange(-2, -6.01, -0.5)
    n = 4
    ones = np.ones((n, len(p)))
    dz = 2 * p**0.5
    shear = 0.3 * dz * ones
    shear[3, 2] *= -2.5
    data = {"converged": ones.astype(bool), "excess_coordination": dz * ones,
            "excess_contacts": 1e3 * dz * ones, "packing_fraction": 0.84 + 3 * p * ones,
            "coordination": 3.99 + dz * ones, "bulk_modulus": 0.35 * ones,
            "shear_modulus": shear, "mean_overlap": 0.7 * p * ones}
    e = _synthetic_scaling(p, data, 600).exponents
    for key in ("shear_modulus", "ratio_vs_excess"):
        assert not e[key].trusted and len(e[key].warnings) == 1
        share = float(re.match(r"(\d+) % of the bootstrap resamples", e[key].warnings[0])[1])
        assert share == pytest.approx(100 * 67 / 256, abs=5)
    assert e["excess_coordination"].trusted and e["bulk_modulus"].trusted
    assert e["excess_coordination"].warnings == ()
    shear[2, 2] *= -2.5
    e = _synthetic_scaling(p, data, 100).exponents["ratio_vs_excess"]
    assert not e.trusted and "left out of the fit" in e.warnings[0]
    assert np.isfinite(e.exponent)      # fitted on the other pressures
