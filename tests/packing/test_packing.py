"""Tests of isostat.packing: disk packings under gravity and their isostaticity."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.sparse as sp

from isostat import packing as pk
from isostat.packing import _kernels as kern
from isostat.packing import gravity as pr

#: Rounding allowance of a force sum: a few ulps of the largest term, times the terms.
FORCE_ROUNDING = 1e3 * np.finfo(float).eps


def reference_forces(pos, diameters, weights, k, width):
    """Plain NumPy all-pairs forces and energy (gravity + floor + one-sided harmonic)."""
    n = len(pos)
    r = 0.5 * diameters
    F = np.zeros((n, 2))
    F[:, 1] = -weights
    energy = float(np.sum(weights * pos[:, 1]))
    floor = np.clip(r - pos[:, 1], 0, None)
    F[:, 1] += k * floor
    energy += 0.5 * k * float(np.sum(floor**2))
    d = pos[None, :, :] - pos[:, None, :]          # d[i, j] = x_j - x_i
    d[..., 0] -= width * np.round(d[..., 0] / width)
    dist = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(dist, np.inf)
    ov = np.clip(r[:, None] + r[None, :] - dist, 0, None)
    fmag = k * ov / dist
    F -= np.einsum("ij,ijc->ic", fmag, d)          # j pushes i away from j
    energy += 0.25 * k * float(np.sum(ov**2))      # each pair counted twice
    return F, energy


@pytest.fixture(scope="module")
def soft():
    """A hyperstatic packing (excess contacts) at moderate stiffness."""
    return pk.generate_packing(40, stiffness=3e2, polydispersity=0.1, seed=5)


@pytest.fixture(scope="module")
def stiff():
    return pk.generate_packing(40, stiffness=1e7, polydispersity=0.1, seed=5)


# ----------------------------------------------------------------------------- kernels

def test_numba_forces_match_numpy_reference():
    rng = np.random.default_rng(0)
    n, width, k = 30, 6.0, 137.0
    pos = np.column_stack([rng.uniform(0, width, n), rng.uniform(0.2, 4.0, n)])
    pos[0] = [0.05, 1.0]
    pos[1] = [width - 0.1, 1.2]                   # overlapping across the periodic seam
    diam = rng.uniform(0.7, 1.3, n)
    w = rng.uniform(0.5, 1.5, n)
    pi, pj, npairs = kern.build_pairs(pos, width, diam.max() + 0.3)
    F = np.empty_like(pos)
    energy, _, fmax, _, _ = kern.compute_forces(pos, 0.5 * diam, w, k, pi, pj, npairs, width,
                                                kern.FIELD_GRAVITY, np.zeros(2), F,
                                                np.zeros_like(pos))
    F_ref, e_ref = reference_forces(pos, diam, w, k, width)
    scale = k * diam.max()
    np.testing.assert_allclose(F, F_ref, atol=FORCE_ROUNDING * scale, rtol=0)
    assert energy == pytest.approx(e_ref, rel=1e-12)
    assert fmax == pytest.approx(np.hypot(F_ref[:, 0], F_ref[:, 1]).max(), rel=1e-12)


def test_cell_list_finds_exactly_the_brute_force_pairs():
    rng = np.random.default_rng(1)
    for width in (3.0, 4.5, 11.0):                # 1, 2 and many cell columns
        pos = np.column_stack([rng.uniform(-width, 2 * width, 80), rng.uniform(0, 9, 80)])
        reach = 1.4
        pi, pj, m = kern.build_pairs(pos, width, reach)
        got = set(zip(pi[:m].tolist(), pj[:m].tolist()))
        d = pos[None] - pos[:, None]
        d[..., 0] -= width * np.round(d[..., 0] / width)
        close = np.hypot(d[..., 0], d[..., 1]) < reach
        want = {(i, j) for i, j in zip(*np.nonzero(np.triu(close, 1)))}
        assert got == want and len(got) == m
        # per-pair cutoff r_i + r_j + skin
        radii = rng.uniform(0.3, 0.6, len(pos))
        pi, pj, m = kern.build_pairs(pos, width, reach, radii, 0.2)
        got = set(zip(pi[:m].tolist(), pj[:m].tolist()))
        close = np.hypot(d[..., 0], d[..., 1]) < radii[:, None] + radii[None, :] + 0.2
        want = {(i, j) for i, j in zip(*np.nonzero(np.triu(close, 1)))}
        assert got == want and len(got) == m


def _reference_pair_list(pos, period, reach, radii=None, skin=0.0):
    """build_pairs' list by brute force: every pair i < j passing the kernel's distance test
    (the same IEEE operations, element-wise), in the documented order -- i ascending, the
    cell rows oy = -1, 0, 1, the x offsets, then j descending -- from the cells' formulas."""
    x, y = pos[:, 0], pos[:, 1]
    if period > 0:
        nx = max(int(period // reach), 1)
        xw = x - period * np.floor(x / period)
        col = np.minimum((xw / (period / nx)).astype(np.int64), nx - 1)
        offs = [-1, 0, 1] if nx >= 3 else [0, 1] if nx == 2 else [0]
    else:
        nx = int((x.max() - x.min()) // reach) + 1
        col = ((x - x.min()) / reach).astype(np.int64)
        offs = [-1, 0, 1]
    ny = int((y.max() - y.min()) // reach) + 1
    row = np.minimum(((y - y.min()) / reach).astype(np.int64), ny - 1)
    dx = x[None, :] - x[:, None]                      # dx[i, j] = x_j - x_i
    if period > 0:
        dx -= period * np.round(dx / period)
    dy = y[None, :] - y[:, None]
    if radii is None:
        cut2 = np.full(dx.shape, reach * reach)
    else:
        cut = radii[:, None] + radii[None, :] + skin
        cut2 = cut * cut
    keys = []
    for i, j in zip(*np.nonzero(np.triu(dx * dx + dy * dy < cut2, 1))):
        oy = row[j] - row[i]
        t = [t for t, o in enumerate(offs)
             if (((col[i] + o) % nx) if period > 0 else col[i] + o) == col[j]]
        assert abs(oy) <= 1 and len(t) == 1           # a kept pair lies in a neighbour cell
        keys.append((i, oy, t[0], -j))
    keys.sort()
    return (np.array([k[0] for k in keys], dtype=np.int64),
            np.array([-k[3] for k in keys], dtype=np.int64))


def test_cell_list_order_is_the_documented_one():
    # the force kernels sum in list order, so the builder's order is part of the results
    # (grav12c's counting-sorted cells must give 0.1's linked-list order): random states
    # across the seam and outside [0, period), a relaxed pile, periodic with 1, 2, 3 and
    # many cell columns, and open
    rng = np.random.default_rng(12)
    pile = pk.generate_packing(300, stiffness=1e5, seed=2)
    cases = [(pile.positions + [[0.3, 0.0]], pile.width, 0.5 * pile.diameters),
             (pile.positions, -1.0, 0.5 * pile.diameters)]
    for width in (2.0, 2.9, 4.5, 11.0):             # 1, 2, 3 and 7 columns at reach ~1.4
        pos = np.column_stack([rng.uniform(-width, 2 * width, 150), rng.uniform(0, 9, 150)])
        pos[:20, 0] = np.round(pos[:20, 0])           # equal x, separations exactly 0
        cases += [(pos, width, rng.uniform(0.3, 0.6, 150)),
                  (pos[:, ::-1].copy(), -1.0, rng.uniform(0.3, 0.6, 150))]
    columns = set()
    for pos, period, radii in cases:
        reach = 2 * radii.max() + 0.2
        if period > 0:
            columns.add(max(int(period // reach), 1))
        for args in ((pos, period, reach), (pos, period, reach, radii, 0.2)):
            pi, pj, m = kern.build_pairs(*args)
            ri, rj = _reference_pair_list(*args)
            assert m == len(ri) > 0
            assert np.array_equal(pi[:m], ri) and np.array_equal(pj[:m], rj)
    assert {1, 2, 3} <= columns and max(columns) > 3


def test_energy_decreases_monotonically_single_disk_on_floor():
    # known case: one disk dropped on the floor; minimum y* = r - w/k, E* = w r - w^2/(2k)
    k, r, w = 1e4, 0.5, 1.0
    pos = np.array([[0.5, 3.0]])
    steps, fmax, energy, _, _, trace, conv = pr._fire(pos, np.array([r]), np.array([w]), k, 4.0,
                                                      kern.FIELD_GRAVITY, 1e-10, 10**6,
                                                      trace_len=10**6)
    assert conv and fmax <= 1e-10
    assert len(trace) == steps > 10
    assert np.all(np.diff(trace) <= 64 * np.finfo(float).eps * abs(trace[:-1]) + 1e-300)
    assert pos[0, 1] == pytest.approx(r - w / k, abs=1e-12)
    assert energy == pytest.approx(w * r - w**2 / (2 * k), abs=1e-12)


def test_energy_decreases_monotonically_on_a_pile():
    rng = np.random.default_rng(2)
    d = pr._draw_diameters(25, 0.1, rng)
    w = d**2 / np.mean(d**2)
    pos = pr._initial_positions(d, 5.0, rng)
    steps, _, energy, _, uphill, trace, conv = pr._fire(pos, 0.5 * d, w, 1e3, 5.0,
                                                        kern.FIELD_GRAVITY, 1e-8, 10**6,
                                                        trace_len=10**6)
    assert conv
    floor = 64 * np.finfo(float).eps * np.abs(trace[:-1]) * 10
    assert np.all(np.diff(trace) <= floor)
    assert trace[-1] < trace[0] - 1.0              # it really fell
    F_ref, e_ref = reference_forces(pos, d, w, 1e3, 5.0)
    assert energy == pytest.approx(e_ref, rel=1e-12)


def test_saddle_detected_and_escaped():
    # two disks stacked exactly: balanced (no horizontal force by symmetry) but a
    # compressed mechanism, hence a saddle with curvature about -f / d = -w / d
    k, width = 1e5, 6.0
    pos = np.array([[2.0, 0.5], [2.0, 1.5]])
    radii = np.array([0.5, 0.5])
    w = np.ones(2)
    out = pr._fire(pos, radii, w, k, width, kern.FIELD_GRAVITY, 1e-9, 10**6)
    assert out[6] and pos[0, 0] == pos[1, 0]
    pairs = kern.build_pairs(pos, width, 1.3)
    lowest, mode = pr._lowest_mode(pos, radii, k, width, pairs)
    assert lowest < -0.1
    assert abs(mode[1, 0]) > abs(mode[1, 1])     # the top disk moves sideways
    p = pr._relax(pos, 2 * radii, w, width, [k], 0.0, 0, 1e-7, 10**6)
    assert p.converged and p.is_stable and p.saddle_escapes >= 1
    assert np.all(p.positions[:, 1] < 0.5)      # both end on the floor


# ----------------------------------------------------------------------------- packings

@pytest.mark.parametrize("name", ["soft", "stiff"])
def test_force_balance_of_every_grain_within_tolerance(name, request):
    p = request.getfixturevalue(name)
    assert p.converged
    F, _ = reference_forces(p.positions, p.diameters, p.weights, p.stiffness, p.width)
    resid = np.hypot(F[:, 0], F[:, 1])
    # independent NumPy forces; allowance for the rounding of k * overlap
    slack = FORCE_ROUNDING * p.stiffness * p.positions[:, 1].max()
    c = pk.count_contacts(p)
    assert resid[~c.rattlers].max() <= p.force_tol + slack
    assert p.max_force_residual <= p.force_tol
    # the floor carries the whole weight
    contacts = pk.find_contacts(p)
    assert contacts.force[contacts.is_floor].sum() == pytest.approx(
        p.weights.sum(), abs=p.n_grains * p.force_tol + slack)


@pytest.mark.parametrize("name", ["soft", "stiff"])
def test_no_tensile_contact(name, request):
    p = request.getfixturevalue(name)
    c = pk.find_contacts(p)
    assert c.n_contacts > 0
    assert np.all(c.force > 0) and np.all(c.overlap > 0)
    # every pair the kernel counts is one the all-pairs reference sees overlapping, and
    # forces reconstructed from the contact list alone balance the weights
    F = np.zeros((p.n_grains, 2))
    F[:, 1] = -p.weights
    gg = ~c.is_floor
    np.add.at(F, c.i[gg], -c.force[gg, None] * c.normal[gg])
    np.add.at(F, c.j[gg], c.force[gg, None] * c.normal[gg])
    np.add.at(F, c.i[~gg], -c.force[~gg, None] * c.normal[~gg])
    slack = FORCE_ROUNDING * p.stiffness * p.positions[:, 1].max()
    assert np.hypot(F[:, 0], F[:, 1]).max() <= p.force_tol + slack


def test_reproducible_by_seed():
    a = pk.generate_packing(15, stiffness=1e5, seed=11)
    b = pk.generate_packing(15, stiffness=1e5, seed=11)
    c = pk.generate_packing(15, stiffness=1e5, seed=12)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.diameters, b.diameters)
    assert not np.array_equal(a.diameters, c.diameters)


def test_units_mean_diameter_and_weight_are_one():
    p = pk.generate_packing(50, stiffness=1e4, polydispersity=0.2, seed=3)
    assert p.diameters.mean() == pytest.approx(1.0, rel=1e-14)
    assert p.weights.mean() == pytest.approx(1.0, rel=1e-14)
    assert np.std(p.diameters) == pytest.approx(0.2, rel=0.3)
    np.testing.assert_allclose(p.weights / p.diameters**2,
                               (p.weights / p.diameters**2)[0], rtol=1e-13)
    assert np.all((p.positions[:, 0] >= 0) & (p.positions[:, 0] < p.width))


def test_stiff_small_packing_is_isostatic(stiff):
    assert stiff.is_stable
    c = pk.count_contacts(stiff)
    assert c.excess_contacts == 0
    assert c.contacts == c.maxwell_count == 2 * (c.n_grains - c.n_rattlers) - 1
    cf = pk.contact_framework(stiff)
    # independent: no self-stress (numerical rank of the equilibrium matrix)
    assert pk.self_stress_count(cf) == 0


def test_soft_packing_excess_equals_self_stress_count(soft, stiff):
    c = pk.count_contacts(soft)
    assert c.excess_contacts > 0
    assert pk.self_stress_count(pk.contact_framework(soft)) == c.excess_contacts
    # more contacts than the stiff packing of the same grains
    assert c.contacts > pk.count_contacts(stiff).contacts


def test_contact_framework_layout(soft):
    cf = pk.contact_framework(soft)
    fw = cf.framework
    c = pk.count_contacts(soft)
    n = cf.n_grains
    assert n == c.n_grains - c.n_rattlers
    assert fw.n_bonds == c.contacts
    assert fw.fixed.sum() == c.floor_contacts and not fw.fixed[:n].any()
    floor = fw.bonds[cf.is_floor]
    # floor joints directly below their grain, on the floor
    np.testing.assert_array_equal(fw.positions[floor[:, 1], 0], fw.positions[floor[:, 0], 0])
    assert np.all(fw.positions[floor[:, 1], 1] == 0)
    # bar lengths = contact distance minus overlap = force / k below it
    length = np.hypot(*fw.bond_vectors().T)
    rad = 0.5 * soft.diameters[cf.grain]
    a, b = fw.bonds[:, 0], fw.bonds[:, 1]
    sigma = rad[a].copy()
    gg = ~cf.is_floor
    sigma[gg] += rad[b[gg]]
    np.testing.assert_allclose(sigma - length, cf.force / soft.stiffness, atol=1e-12)
    assert fw.period_x == soft.width


def test_rattler_rule_removes_lone_floor_grains():
    # two separate grains on the floor each have a single (floor) contact: both rattlers
    p = pk.generate_packing(2, stiffness=1e5, polydispersity=0.0, width=6.0, seed=0)
    c = pk.count_contacts(p)
    if pk.find_contacts(p).n_contacts == 2:   # they came to rest apart
        assert c.n_rattlers == 2 and c.contacts == 0 and c.maxwell_count == 0


def test_rigidity_toolkit_on_contact_networks(soft, stiff):
    rigidity = pytest.importorskip("isostat.rigidity.analysis", reason="rigidity toolkit not installed")
    for p in (soft, stiff):
        c = pk.count_contacts(p)
        fw = pk.contact_framework(p).framework
        assert fw.slides_x                      # the floor's sideways translation is declared
        num = rigidity.numerical_rigidity(fw)
        # actual positions: excess contacts are exactly the self-stresses, and the
        # horizontal translation is a declared zero mode, not a floppy mode
        assert num.n_redundant == c.excess_contacts and num.floppy_modes == 0
        res = pk.rigidity_of_packing(p)
        # the verdict comes from the exact rank: it agrees with the count
        assert res.n_redundant == c.excess_contacts and res.floppy_modes == 0
        assert res.isostatic == (c.excess_contacts == 0) and res.zero_modes == 1
        assert res.maxwell.degrees_of_freedom == c.maxwell_count
        # the pebble game is generic: it cannot see that all floor bars are
        # parallel, so it spends one excess contact on the translation
        peb = res.generic
        if c.excess_contacts == 0:
            assert peb.n_redundant == 0 and peb.floppy_modes == 1
        else:
            assert peb.n_redundant == c.excess_contacts - 1 and peb.floppy_modes == 0


# ----------------------------------------------------------------------------- superposition

def test_force_decomposition_self_stress_grows_with_stiffness(soft, stiff):
    d = pk.force_decomposition(soft, scales=[1.0, 10.0, 1e3, 1e6])
    assert d.load_residual < 1e-10
    assert d.self_stress_residual < 10 * soft.n_grains * soft.force_tol
    assert d.tensile[0] == 0                       # the real forces are compressive
    assert d.self_stress_fraction > 1e-3           # hyperstatic: a real self-stress
    np.testing.assert_allclose(d.self_norm / d.scales, d.self_norm[0])  # ∝ λ
    assert np.all(d.load_norm == d.load_norm[0])
    assert d.tensile[-1] > 0 and d.min_force[-1] < 0   # paper §2.1: large λ needs tension
    # isostatic packing: no self-stress (up to the force tolerance)
    ds = pk.force_decomposition(stiff, scales=[1.0])
    assert np.abs(ds.self_part).max() < 1e3 * stiff.force_tol


# ----------------------------------------------------------------------------- 7 disks

def test_degenerate_radius_monodisperse_and_ring_closure():
    assert pk.degenerate_outer_radius(0.5, [0.5] * 6, 2) == pytest.approx(0.5, rel=1e-13)
    radii = [0.52, 0.47, 0.55, 0.5, 0.45, 0.53]
    r = np.array(radii)
    r[1] = pk.degenerate_outer_radius(0.5, radii, 1)
    pos = pk.seven_disk_cluster(0.5, r)
    # the last outer disk touches the first: the ring closes exactly
    assert np.linalg.norm(pos[6] - pos[1]) == pytest.approx(r[5] + r[0], abs=1e-12)


def test_seven_disk_which_contact_opens():
    small, tuned, large = pk.seven_disk_example((-1e-3, 0.0, 1e-3), stiffness=1e6)
    for rec in (small, tuned, large):
        assert rec.converged and np.all(rec.forces >= 0)
    assert tuned.contacts == 12 and not tuned.open_central and not tuned.open_ring
    # outer disk too large: a central contact opens; too small: a ring contact opens
    assert large.contacts == 11 and len(large.open_central) == 1 and not large.open_ring
    assert small.contacts == 11 and len(small.open_ring) == 1 and not small.open_central


def test_seven_disk_soft_keeps_all_contacts():
    # self-stress k ε r below the load: the detuned cluster stays overconstrained
    (rec,) = pk.seven_disk_example((1e-3,), stiffness=10.0)
    assert rec.contacts == 12


# ----------------------------------------------------------------------------- susceptibility

def test_susceptibility_isostatic_response_keeps_bar_lengths(stiff, soft):
    s = pk.packing_susceptibility(stiff)
    assert s.susceptibility > 0 and s.susceptibility >= s.susceptibility_y
    cf = pk.contact_framework(stiff)
    fw = cf.framework
    e = fw.unit_vectors()
    n = cf.n_grains
    u = np.zeros((fw.n_joints, 2))
    u[:n] = s.displacements
    shifted = [b for b in range(fw.n_bonds) if cf.is_floor[b]
               and cf.grain[fw.bonds[b, 0]] == s.floor_grain]
    u[fw.bonds[shifted[0], 1]] = (0.0, 1.0)
    elong = np.einsum("bc,bc->b", e, u[fw.bonds[:, 1]] - u[fw.bonds[:, 0]])
    # isostatic: every bar keeps its length exactly (no redundancy to frustrate)
    assert np.abs(elong).max() < 1e-8 * np.sqrt(s.susceptibility)
    h = pk.packing_susceptibility(soft)
    assert h.excess_contacts > 0


def test_susceptibility_solvers_agree_with_the_dense_reference(soft):
    ref = pk.packing_susceptibility(soft, solver="dense")
    assert ref.solver == "dense" and ref.trusted
    scale = np.abs(ref.displacements).max()
    for solver in ("direct", "auto"):
        a = pk.packing_susceptibility(soft, solver=solver)
        assert a.trusted and a.residual <= 1e-10, solver
        np.testing.assert_allclose(a.displacements, ref.displacements, atol=1e-8 * scale, rtol=0)
    # plain CG converges in residual; its forward-error estimate decides trust, and bounds
    # the distance to the reference
    c = pk.packing_susceptibility(soft, solver="cg")
    assert c.residual <= 1e-10
    assert np.abs(c.displacements - ref.displacements).max() <= 10 * max(c.forward_error, 1e-8) * scale
    # the translation along the floor is projected out, not pinned by a fake bar
    assert abs(ref.displacements[:, 0].mean()) < 1e-12 * scale


def test_susceptibility_accepts_only_the_elastic_methods(soft):
    for old in ("scipy", "elasticity", "lu"):                # the old spellings are gone
        with pytest.raises(ValueError, match="'auto', 'direct'"):
            pk.packing_susceptibility(soft, solver=old)


# ----------------------------------------------------------------------------- sweep / fit

def test_sweep_excess_decreases_and_fit_recovers_a_known_exponent():
    sweep = pk.stiffness_sweep(30, [1e2, 1e4, 1e7], seeds=[1, 2], decompose=False)
    ex = sweep.column("excess_contacts").reshape(2, 3)
    assert np.all(ex[:, 0] >= ex[:, -1]) and np.all(ex[:, -1] == 0)
    assert np.all(sweep.column("converged")) and np.all(sweep.column("stable"))
    # at every stiffness of the sweep the exact-rank verdict agrees with the contact count
    assert np.array_equal(sweep.column("self_stresses"), sweep.column("excess_contacts"))
    assert np.array_equal(sweep.column("rigidity_isostatic"), ex.ravel() == 0)
    # the fit on synthetic points with a known exponent
    pts = tuple(pk.SweepPoint(seed=s, stiffness=k, load_ratio=1 / k, n_grains=100, rattlers=0,
                              contacts=0, maxwell_count=0, excess_contacts=10,
                              excess_coordination=3.0 * (1 / k) ** 0.5 * (1 + 0.01 * s),
                              weak_contacts=0, mean_overlap=0, max_overlap=0,
                              max_force_residual=0, converged=True, stable=True, steps=0,
                              self_stress_fraction=0, susceptibility=0)
                for s in range(4) for k in (1e1, 1e2, 1e3, 1e4))
    fit = pk.fit_excess_scaling(pk.StiffnessSweep(points=pts, fit=None))
    assert fit.exponent == pytest.approx(0.5, abs=1e-12)
    assert fit.exponent_err < 1e-6
    with pytest.raises(ValueError, match="control"):
        pk.fit_excess_scaling(pk.StiffnessSweep(points=pts, fit=None), control="pressure")


def test_rigidity_verdict_agrees_with_the_count_at_every_stiffness_up_to_1e8():
    sweep = pk.stiffness_sweep(40, [1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8], seeds=[3, 4],
                               decompose=False)
    assert np.all(sweep.column("converged"))
    ex = sweep.column("excess_contacts")
    assert ex.max() > 0 and ex.min() == 0           # both regimes are in the sweep
    assert np.array_equal(sweep.column("self_stresses"), ex)
    assert np.array_equal(sweep.column("rigidity_isostatic"), ex == 0)


def test_cli_rigidity_says_isostatic_at_1e8_when_the_count_does(capsys):
    """The issue's symptom: `isostat packing --rigidity` at k = 1e8 said isostatic: false
    for a packing its own count called isostatic (generic pebble game vs floor bars)."""
    from isostat.cli import main

    rc = main(["packing", "--grains", "30", "--stiffness", "1e8", "--seed", "0", "--rigidity",
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"]
    assert out["excess_contacts"] == 0                    # the count says isostatic ...
    rig = out["rigidity"]
    assert rig["isostatic"] is True and rig["rigid"] is True   # ... and so does the verdict
    assert rig["n_redundant"] == 0 and rig["floppy_modes"] == 0 and rig["zero_modes"] == 1
    assert rig["method"] == "exact-rank"


def test_relax_packing_softening_closes_contacts(stiff):
    soft = pk.relax_packing(stiff, 3e2)
    assert soft.converged and soft.stiffness == 3e2
    assert soft.stages == stiff.stages + (3e2,)
    assert np.array_equal(soft.diameters, stiff.diameters)
    assert pk.count_contacts(soft).contacts > pk.count_contacts(stiff).contacts


@pytest.mark.slow
def test_sweep_over_six_decades_reaches_isostaticity():
    # at k = 1e6 the mean excess is ~1 (0.3..1.3 over master seeds): fit from 0.5 on
    sweep = pk.stiffness_sweep(300, [1e2, 1e4, 1e6, 1e8], seeds=range(3), decompose=True,
                               min_excess=0.5)
    ex = sweep.column("excess_contacts").reshape(3, 4).mean(axis=0)
    assert ex[0] > ex[1] > ex[2] >= ex[3] and ex[3] == 0
    frac = sweep.column("self_stress_fraction").reshape(3, 4)
    assert np.all(frac[:, -1] < 1e-4) and np.all(frac[:, 0] > 0.1)
    assert sweep.fit is not None and 0 < sweep.fit.exponent < 1


# ----------------------------------------------------------------------------- input / CLI

@pytest.mark.parametrize("kwargs, word", [
    ({"n_grains": 1}, "n_grains"),
    ({"n_grains": 10, "stiffness": -1}, "stiffness"),
    ({"n_grains": 10, "polydispersity": 0.5}, "polydispersity"),
    ({"n_grains": 10, "width": 2.0}, "width"),
    ({"n_grains": 10, "force_tol": 0}, "force_tol"),
    ({"n_grains": 10, "seed": -3}, "seed"),
])
def test_bad_input_names_the_parameter(kwargs, word):
    with pytest.raises(ValueError, match=word):
        pk.generate_packing(**kwargs)


def test_cli_packing_json(capsys):
    from isostat.cli import main

    rc = main(["packing", "--grains", "12", "--stiffness", "1e6", "--polydispersity", "0.1",
               "--seed", "4", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for key in ("grains", "stiffness", "contacts", "maxwell_count", "rattlers",
                "excess_contacts", "max_force_residual", "seconds"):
        assert key in out
    assert out["grains"] == 12 and out["excess_contacts"] == out["contacts"] - out["maxwell_count"]
    assert out["max_force_residual"] <= 1e-6


def test_cli_bad_polydispersity_exits_2(capsys):
    from isostat.cli import main

    assert main(["packing", "--grains", "10", "--polydispersity", "0.9"]) == 2
    assert "polydispersity" in capsys.readouterr().err


def test_shifted_forces_are_bit_identical_to_minimum_image_forces():
    # the FIRE kernel stores each pair's periodic image offset at a list rebuild; after
    # moves below skin / 2 per grain its forces must be exactly those of the minimum image
    rng = np.random.default_rng(7)
    for width in (2.9, 4.5, 11.0):                # 1, 1-2 and many cell columns
        n = 60
        pos = np.column_stack([rng.uniform(0, width, n), rng.uniform(0.2, 6.0, n)])
        pos[0] = [0.02, 1.0]
        pos[1] = [width - 0.05, 1.3]              # in contact across the seam
        diam = rng.uniform(0.9, 1.1, n)
        w = rng.uniform(0.5, 1.5, n)
        r = 0.5 * diam
        pi, pj, m, shift = kern.pair_shifts(pos, width, 2 * r.max() + 0.2, r, 0.2)
        assert np.any(shift[:m] != 0.0)
        moved = pos + rng.uniform(-0.07, 0.07, pos.shape)   # |move| < skin / 2
        F1, F2 = np.empty_like(pos), np.empty_like(pos)
        v = rng.normal(size=pos.shape)
        a = kern.compute_forces(moved, r, w, 1e4, pi, pj, m, width, kern.FIELD_GRAVITY,
                                np.zeros(2), F1, v)
        b = kern.compute_forces_shifted(moved, r, w, 1e4, pi, pj, m, shift, kern.FIELD_GRAVITY,
                                        np.zeros(2), F2, v)
        assert a == b and np.array_equal(F1, F2)


def _random_layer(rng, n, width):
    pos = np.column_stack([rng.uniform(0, width, n), rng.uniform(0.2, 6.0, n)])
    pos[0] = [0.02, 1.0]
    pos[1] = [width - 0.05, 1.3]                  # in contact across the seam
    pos[2] = [1.0, 0.3]                           # pressed into the floor
    diam = rng.uniform(0.9, 1.1, n)
    return pos, 0.5 * diam, rng.uniform(0.5, 1.5, n)


def test_paired_forces_are_bit_identical_to_the_serial_kernel():
    # compute_forces_paired (gathers, a branch-free vector pass, then the serial kernel's
    # additions in list order plus +0 for non-contacts) must give the serial kernel's bits
    rng = np.random.default_rng(11)
    for width in (2.9, 4.5, 11.0):                # 1, 1-2 and many cell columns
        pos, r, w = _random_layer(rng, 80, width)
        pi, pj, m, pw = kern.pair_work(pos, width, 2 * r.max() + 0.2, r, 0.2)
        _, _, m2, shift = kern.pair_shifts(pos, width, 2 * r.max() + 0.2, r, 0.2)
        assert m == m2 and pw.shape == (kern.PAIR_ROWS, m)
        assert pw[kern.PW_SHIFT].tobytes() == shift[:m].tobytes()
        assert np.array_equal(pw[kern.PW_SIGMA], r[pi[:m]] + r[pj[:m]])
        moved = pos + rng.uniform(-0.07, 0.07, pos.shape)   # |move| < skin / 2
        v = rng.normal(size=pos.shape)
        F1, F2 = np.empty_like(pos), np.empty_like(pos)
        a = kern.compute_forces_shifted(moved, r, w, 1e4, pi, pj, m, shift, kern.FIELD_GRAVITY,
                                        np.zeros(2), F1, v)
        b = kern.compute_forces_paired(moved, r, w, 1e4, pi, pj, m, pw, kern.FIELD_GRAVITY,
                                       np.zeros(2), F2, v)
        touching = np.count_nonzero(pw[kern.PW_E])
        assert 0 < touching < m                   # contacts and listed non-contacts both
        assert np.array(a).tobytes() == np.array(b).tobytes()
        assert F1.tobytes() == F2.tobytes()
        # the trap: a grain exactly at the centre has F_x = -0 in the serial kernel, which a
        # listed non-contact may turn into +0 -- the only difference allowed
        centre = moved[5].copy()
        a = kern.compute_forces_shifted(moved, r, w, 1e4, pi, pj, m, shift, kern.FIELD_TRAP,
                                        centre, F1, v)
        b = kern.compute_forces_paired(moved, r, w, 1e4, pi, pj, m, pw, kern.FIELD_TRAP,
                                       centre, F2, v)
        assert a == b and np.array_equal(F1, F2)
        differ = F1.view(np.int64) != F2.view(np.int64)
        assert np.all(F1[differ] == 0.0)


def test_fire_forces_along_a_run_are_the_serial_kernels():
    # step by step through a FIRE run with list rebuilds, the state fire_advance carries
    # (forces, energy, its rounding floor, max|F|, power, |F|^2) must be the serial kernel's
    # bits at the same positions, list and velocities
    rng = np.random.default_rng(3)
    width = 6.0
    pos, r, w = _random_layer(rng, 120, width)
    pos[:, 1] = 0.5 + 0.8 * np.arange(120) // 6          # loose columns, about to settle
    pos[:, 0] = (np.arange(120) % 6 + 0.5 + rng.uniform(-0.1, 0.1, 120)) % width
    k, c = 1e3, np.zeros(2)
    root = np.sqrt(w.min() / k)
    v, F, pos_old, pos_ref, pi, pj, m, pw, trace, st, ist = kern.fire_begin(
        pos, r, w, k, width, kern.FIELD_GRAVITY, c, 0.0, pr.DT_START * root, pr.SKIN, 0)
    G = np.empty_like(pos)
    for step in range(1, 601):
        pi, pj, m, pw, _ = kern.fire_advance(
            pos, r, w, k, width, kern.FIELD_GRAVITY, c, 0.0, 10**6, 1, pr.DT_MAX * root,
            pr.DT_MIN * root, pr.SKIN, v, F, pos_old, pos_ref, pi, pj, m, pw, trace, st, ist)
        got = kern.compute_forces_shifted(pos, r, w, k, pi, pj, m, pw[kern.PW_SHIFT],
                                          kern.FIELD_GRAVITY, c, G, v)
        assert ist[0] == step
        assert G.tobytes() == F.tobytes(), step
        assert np.array(got).tobytes() == st[[3, 4, 5, 6, 7]].tobytes(), step
    assert ist[1] > 2                                     # the list was rebuilt on the way


def test_fire_kick_ahead_is_the_stepwise_kick_bit_for_bit():
    # fire_advance does each step's kick ahead, inside the previous force evaluation, on the
    # guess that the step keeps v (power > 0).  One step per call never uses the guess (a call
    # starts without one), so those 700 calls are the plain kick; one call of 700 steps uses
    # it wherever it holds and falls back at restarts (power < 0) and undone uphill steps.
    # Positions, velocities, forces and the carried state must agree in every bit.
    rng = np.random.default_rng(3)
    width = 6.0
    pos, r, w = _random_layer(rng, 120, width)
    pos[:, 1] = 0.5 + 0.8 * np.arange(120) // 6
    pos[:, 0] = (np.arange(120) % 6 + 0.5 + rng.uniform(-0.1, 0.1, 120)) % width
    k, c = 1e3, np.zeros(2)
    root = np.sqrt(w.min() / k)
    runs = []
    for chunk in (1, 700):
        p = pos.copy()
        v, F, pos_old, pos_ref, pi, pj, m, pw, trace, st, ist = kern.fire_begin(
            p, r, w, k, width, kern.FIELD_GRAVITY, c, 0.0, pr.DT_START * root, pr.SKIN, 700)
        restarts = 0
        while ist[0] < 700:
            pi, pj, m, pw, _ = kern.fire_advance(
                p, r, w, k, width, kern.FIELD_GRAVITY, c, 0.0, 700, chunk, pr.DT_MAX * root,
                pr.DT_MIN * root, pr.SKIN, v, F, pos_old, pos_ref, pi, pj, m, pw, trace, st,
                ist)
            restarts += st[6] < 0.0
        runs.append((p, v, F, st.copy(), ist.copy(), trace.copy(), restarts))
    (p1, v1, F1, st1, ist1, tr1, restarts), (p2, v2, F2, st2, ist2, tr2, _) = runs
    assert restarts > 0 and ist1[1] > 2           # the fallback ran; the list was rebuilt
    assert np.array_equal(ist1, ist2)
    for a, b in ((p1, p2), (v1, v2), (F1, F2), (st1, st2), (tr1, tr2)):
        assert a.tobytes() == b.tobytes()
    assert np.any(v1 != 0.0)


def _settling_columns(rng, n=120, width=6.0):
    # loose columns about to settle: list rebuilds, restarts and undone uphill steps
    pos, r, w = _random_layer(rng, n, width)
    pos[:, 1] = 0.5 + 0.8 * np.arange(n) // 6
    pos[:, 0] = (np.arange(n) % 6 + 0.5 + rng.uniform(-0.1, 0.1, n)) % width
    return pos, r, w


def test_fire_on_the_contact_shortlist_is_the_full_list_bit_for_bit():
    # fire_advance evaluates the forces on a shortlist of the Verlet list (the pairs within
    # r_i + r_j + short_reach, remade when a grain has moved SHORT_SLACK * short_reach).  A
    # reach beyond every listed pair is the whole list (never remade but with it); a reach
    # of 0 keeps only the pairs in contact and remakes the shortlist every step.  All three
    # must give the same run in every bit: positions, energy trace, steps, rebuilds, uphill
    # steps.  (With SHORT_SLACK set to 2 this fails: contacts are then missed.)
    rng = np.random.default_rng(3)
    width = 6.0
    pos, r, w = _settling_columns(rng, 120, width)
    k, c = 1e3, np.zeros(2)
    root = np.sqrt(w.min() / k)
    runs = []
    for reach in (kern.SHORT_REACH, 1e9, 0.0, 0.005):
        p = pos.copy()
        out = kern.fire_minimise(p, r, w, k, width, kern.FIELD_GRAVITY, c, 0.0, 3000,
                                 pr.DT_START * root, pr.DT_MAX * root, pr.DT_MIN * root,
                                 pr.SKIN, 3000, short_reach=reach)
        runs.append((p, out))
    p0, out0 = runs[0]
    steps, _, _, n_rebuilds, n_uphill, _, _ = out0
    assert steps == 3000 and n_rebuilds > 2 and n_uphill > 0
    for p, out in runs[1:]:
        assert p.tobytes() == p0.tobytes()
        assert out[5].tobytes() == out0[5].tobytes()
        assert out[:5] == out0[:5] and out[6] == out0[6]


def test_fire_refuses_a_negative_shortlist_reach():
    rng = np.random.default_rng(3)
    pos, r, w = _settling_columns(rng, 30, 6.0)
    with pytest.raises(ValueError, match="short_reach"):
        kern.fire_minimise(pos, r, w, 1e3, 6.0, kern.FIELD_GRAVITY, np.zeros(2), 0.0, 10,
                           1e-3, 1e-2, 1e-5, pr.SKIN, 0, short_reach=-0.01)


def test_the_contact_shortlist_holds_every_contact_within_its_slack():
    # every listed pair in contact after each grain has moved up to SHORT_SLACK * reach (in
    # any direction) is on the shortlist made before the move, and the shortlist is the
    # list's pairs in the list's order
    rng = np.random.default_rng(8)
    width = 6.0
    pos, r, w = _random_layer(rng, 200, width)
    pi, pj, m, pw = kern.pair_work(pos, width, 2 * r.max() + pr.SKIN, r, pr.SKIN)
    for reach in (0.02, 0.1):
        spi, spj, spw = np.empty(m, np.int64), np.empty(m, np.int64), np.empty((kern.PAIR_ROWS, m))
        ns = kern.shortlist(pos, pi, pj, m, pw, reach, spi, spj, spw)
        listed = list(zip(pi[:m].tolist(), pj[:m].tolist()))
        short = list(zip(spi[:ns].tolist(), spj[:ns].tolist()))
        assert 0 < ns < m
        rank = {q: t for t, q in enumerate(listed)}
        assert [rank[q] for q in short] == sorted(rank[q] for q in short)
        for q in range(ns):
            t = rank[short[q]]
            assert spw[kern.PW_SHIFT, q] == pw[kern.PW_SHIFT, t]
            assert spw[kern.PW_SIGMA, q] == pw[kern.PW_SIGMA, t]
        for _ in range(20):
            angle = rng.uniform(0, 2 * np.pi, len(pos))
            step = kern.SHORT_SLACK * reach * rng.uniform(0.9, 1.0, len(pos))
            moved = pos + step[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
            d = moved[pj[:m]] - moved[pi[:m]]
            d[:, 0] -= pw[kern.PW_SHIFT, :m]
            touching = np.hypot(d[:, 0], d[:, 1]) < pw[kern.PW_SIGMA, :m]
            on = set(short)
            assert all(listed[t] in on for t in np.flatnonzero(touching))


def test_kick_ahead_forces_are_the_paired_kernels_and_the_kick():
    rng = np.random.default_rng(12)
    pos, r, w = _random_layer(rng, 80, 4.5)
    pi, pj, m, pw = kern.pair_work(pos, 4.5, 2 * r.max() + 0.2, r, 0.2)
    v = rng.normal(size=pos.shape)
    F1, F2, vk = np.empty_like(pos), np.empty_like(pos), np.empty_like(pos)
    a = kern.compute_forces_paired(pos, r, w, 1e4, pi, pj, m, pw, kern.FIELD_GRAVITY,
                                   np.zeros(2), F1, v)
    b = kern.compute_forces_kick_ahead(pos, r, w, 1e4, pi, pj, m, pw, kern.FIELD_GRAVITY,
                                       np.zeros(2), F2, v, 0.013, vk)
    assert np.array(a).tobytes() == np.array(b[:5]).tobytes()
    assert F1.tobytes() == F2.tobytes()
    kicked = v.copy()
    vn2 = kern._kick(kicked, F1, w, 0.013)
    assert kicked.tobytes() == vk.tobytes() and vn2 == b[5]


def test_paired_forces_raise_like_the_serial_kernel_for_grains_at_one_point():
    rng = np.random.default_rng(5)
    pos, r, w = _random_layer(rng, 30, 6.0)
    pi, pj, m, pw = kern.pair_work(pos, 6.0, 2 * r.max() + 0.2, r, 0.2)
    _, _, _, shift = kern.pair_shifts(pos, 6.0, 2 * r.max() + 0.2, r, 0.2)
    q = int(np.flatnonzero(shift[:m] == 0.0)[0])
    at_one = pos.copy()
    at_one[pj[q]] = at_one[pi[q]]                 # a listed pair at zero distance
    F, v = np.empty_like(pos), np.zeros_like(pos)
    with pytest.raises(ZeroDivisionError):
        kern.compute_forces_shifted(at_one, r, w, 1e4, pi, pj, m, shift, kern.FIELD_GRAVITY,
                                    np.zeros(2), F, v)
    with pytest.raises(ZeroDivisionError):
        kern.compute_forces_paired(at_one, r, w, 1e4, pi, pj, m, pw, kern.FIELD_GRAVITY,
                                   np.zeros(2), F, v)


def test_two_wide_rows_are_the_scalar_additions_bit_for_bit():
    # packing._rows: one 16-byte add/subtract per (x, y) row must be the two scalar IEEE
    # operations, lane by lane, signed zeros, subnormals and infinities included
    from numba import njit
    from numba.core.errors import TypingError

    from isostat.packing import _rows

    @njit
    def scatter(out, idx, a, b):
        for q in range(idx.shape[0]):
            if q % 2:
                _rows.row_sub(out, np.uint64(idx[q]), a[q], b[q])
            else:
                _rows.row_add(out, idx[q], a[q], b[q])

    @njit
    def separations(pos, i, j, s, dx, dy):
        for q in range(i.shape[0]):
            dx[q], dy[q] = _rows.row_separation(pos, np.uint64(i[q]), np.uint64(j[q]), s[q])

    rng = np.random.default_rng(8)
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 1e308, -1e308, np.inf, 1.0, -1.0])
    n, m = 12, 400
    rows = rng.choice(np.concatenate([special, rng.normal(size=20)]), size=(n, 2))
    idx = rng.integers(0, n, m)
    a = rng.choice(np.concatenate([special, rng.normal(size=20)]), size=m)
    b = rng.choice(np.concatenate([special, rng.normal(size=20)]), size=m)
    want, got = rows.copy(), rows.copy()
    with np.errstate(invalid="ignore", over="ignore"):
        for q in range(m):
            if q % 2:
                want[idx[q], 0] -= a[q]
                want[idx[q], 1] -= b[q]
            else:
                want[idx[q], 0] += a[q]
                want[idx[q], 1] += b[q]
        scatter(got, idx, a, b)
        assert want.tobytes() == got.tobytes()
        j = rng.integers(0, n, m)
        rows[0, 1], rows[1, 1], idx[0], j[0] = -0.0, 0.0, 1, 0   # dy = -0 - (+0) = -0
        dx, dy = np.empty(m), np.empty(m)
        separations(rows, idx, j, a, dx, dy)
        assert dx.tobytes() == ((rows[j, 0] - rows[idx, 0]) - a).tobytes()
        assert dy.tobytes() == (rows[j, 1] - rows[idx, 1]).tobytes()   # y - (+0) is y
    assert dy[0] == 0.0 and np.signbit(dy[0])
    with pytest.raises(TypingError):              # only C-contiguous (n, 2) float64 rows
        scatter(np.asfortranarray(rows), idx, a, b)


def test_newton_solver_cholmod_where_positive_definite_superlu_where_not(stiff):
    # the polish's linear solver: CHOLMOD (the elastic extra) on a positive definite
    # Hessian, SuperLU with partial pivoting on an indefinite one; both against dense solves
    pytest.importorskip("cvxopt")
    from isostat.elastic.direct import _CholmodFactor

    pos = np.array(stiff.positions)
    radii = 0.5 * stiff.diameters
    pairs = kern.build_pairs(pos, stiff.width, 2.0 * radii.max() + pr.SKIN)
    H = pr._hessian(pos, radii, stiff.stiffness, stiff.width, pairs)
    keep = np.nonzero(pr._stiff_dofs(H))[0][1:]           # the translation pinned
    A = H[keep][:, keep]
    b = np.cos(np.arange(len(keep)))
    shift = 2.0 * abs(A).sum(axis=1).max()
    for M, chol in ((A + shift * sp.identity(len(keep)), True),
                    (A - shift * sp.identity(len(keep)) * 1e-3, False)):
        dense = M.toarray()
        solve = pr._symmetric_solver(M)
        assert isinstance(getattr(solve, "__self__", None), _CholmodFactor) is chol
        x = solve(b)
        ref = np.linalg.solve(dense, b)
        assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()


def test_newton_polish_reaches_the_same_state_with_either_solver(monkeypatch):
    # the polish with CHOLMOD and with SuperLU alone: the same balanced state within rounding
    pytest.importorskip("cvxopt")
    p = pk.generate_packing(60, stiffness=1e5, polydispersity=0.1, seed=3, force_tol=1e-3)
    radii = 0.5 * p.diameters
    runs = []
    for lu_only in (False, True):
        if lu_only:
            monkeypatch.setattr(pr, "_symmetric_solver",
                                lambda A: pr.spla.splu(sp.csc_matrix(A), permc_spec="COLAMD").solve)
        pos = np.array(p.positions)
        its, fmax, energy, ok = pr._newton_polish(pos, radii, p.weights, p.stiffness, p.width,
                                                  1e-9)
        runs.append((pos, fmax, energy, ok))
    (a, fa, ea, oka), (b, fb, eb, okb) = runs
    assert oka and okb and fa <= 1e-9 and fb <= 1e-9
    assert np.abs(a - b).max() <= 1e-9
    assert abs(ea - eb) <= 1e-12 * abs(ea)
