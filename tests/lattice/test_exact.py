import functools
import math

import numba
import numpy as np
import pytest

from tests.tolerances import ROUNDING
from isostat.lattice.rational import displacements_exact
from isostat.lattice.exact import displacements, stream_realisation
from isostat.lattice.geometry import Lattice
from isostat.lattice.network import SUPPORTS, generate_network
from isostat.lattice.perturbation import BondStretch, BoundaryShift


def _all_bonds(net):
    b = net.bond_arrays()
    for k in range(b.n_bonds):
        r, i = divmod(int(b.upper[k]), net.width)
        yield k, BondStretch(i, r, int(b.kind[k])), b.force[k]


@pytest.mark.parametrize("seed", range(4))
def test_three_routes_agree_bit_for_bit(seed):
    """numba == NumPy == exact rational, exactly: values are dyadic (model §4 note)."""
    net = generate_network(7, 16, seed=seed)
    for pert in (BoundaryShift(3), BoundaryShift(0, row=0), next(_all_bonds(net))[1]):
        a = displacements(net, pert)
        b = displacements(net, pert, method="numpy")
        Xq, Yq = displacements_exact(net.config, 7, 16, mode=0 if isinstance(pert, BoundaryShift) else 1,
                                     apex_i=getattr(pert, "i0", getattr(pert, "i", 0)),
                                     apex_row=getattr(pert, "row", getattr(pert, "r", 1)),
                                     bond_kind=getattr(pert, "kind", 0))
        assert np.array_equal(a.X, b.X) and np.array_equal(a.dy, b.dy)
        for r in range(16):
            for i in range(7):
                assert a.X[r, i] == Xq[r][i] and a.dy[r, i] == Yq[r][i]   # Fraction == float: exact


@pytest.mark.parametrize("seed", range(3))
def test_response_function_identity(seed):
    """f_b = Σ_i w_i δy_i^(b) on every bond (virtual work, paper eq. 'sum')."""
    net = generate_network(6, 10, seed=seed, weight_disorder=0.5)
    scale = net.total_weight()
    for _, pert, force in _all_bonds(net):
        field = displacements(net, pert)
        assert np.sum(net.weights * field.dy) == pytest.approx(force, abs=ROUNDING * scale)


def test_response_function_identity_exact_with_unit_weights():
    net = generate_network(5, 9, seed=11)
    for _, pert, force in _all_bonds(net):
        assert np.sum(displacements(net, pert).dy[2:]) == force        # dyadic: exact


def test_stretched_bond_changes_length_by_eps_and_others_not_at_all():
    net = generate_network(8, 12, seed=3)
    b = net.bond_arrays()
    k, pert, _ = list(_all_bonds(net))[17]
    field = displacements(net, BondStretch(pert.i, pert.r, pert.kind, eps=0.25))
    u = np.column_stack([field.dx.ravel(), field.dy.ravel()])
    dl = np.einsum("ij,ij->i", b.unit, u[b.lower] - u[b.upper])
    expected = np.zeros(b.n_bonds)
    expected[k] = 0.25
    np.testing.assert_allclose(dl, expected, atol=1e-12)


def test_boundary_shift_keeps_every_bond_length():
    net = generate_network(9, 14, seed=6)
    b = net.bond_arrays()
    field = displacements(net, BoundaryShift(4))
    u = np.column_stack([field.dx.ravel(), field.dy.ravel()])
    dl = np.einsum("ij,ij->i", b.unit, u[b.lower] - u[b.upper])
    scale = max(1.0, np.abs(u).max())
    np.testing.assert_allclose(dl, 0.0, atol=1e-13 * scale)


@pytest.mark.parametrize("seed", range(5))
def test_nothing_moves_outside_the_influence_cone(seed):
    net = generate_network(30, 25, seed=seed)
    field = displacements(net, BoundaryShift(11))
    outside = ~Lattice(30, 25).cone_mask(11, apex_row=1)
    outside[1, 11] = False
    assert np.all(field.dx[outside] == 0) and np.all(field.dy[outside] == 0)
    # and the cone is filled: somewhere near its edge something moves (for some seed)
    assert field.dy[1, 11] == 1.0


def test_mirror_symmetry():
    """Mirroring the network mirrors the displacement field: δx -> -δx, δy -> δy."""
    W, H = 9, 13
    net = generate_network(W, H, seed=4)
    i0 = 2
    field = displacements(net, BoundaryShift(i0))
    mirror = displacements(net.mirrored(), BoundaryShift((-i0 - 1) % W))
    r = np.arange(H)[:, None]
    i = np.arange(W)[None, :]
    src = (-i - r % 2) % W
    rows = np.broadcast_to(r, (H, W))
    np.testing.assert_array_equal(mirror.dy, field.dy[rows, src])
    np.testing.assert_array_equal(mirror.dx, -field.dx[rows, src])


def test_same_seed_same_result():
    a = stream_realisation(40, 40, seed=9)
    b = stream_realisation(40, 40, seed=9)
    assert a.log10_Dy == b.log10_Dy and np.array_equal(a.row_zero, b.row_zero)


def _plain_row_stats(field, apex_i, apex_row):
    H, W = field.dy.shape
    cone = Lattice(W, H).cone_mask(apex_i, apex_row=apex_row)
    return cone, np.sum(field.dy ** 2, axis=1)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("rescale_log2", [4, 400])
def test_stream_equals_full_network_path(seed, rescale_log2):
    """Streaming (packed, rescaled, logarithms) == generate_network + displacements."""
    W, H = 24, 60
    s = stream_realisation(W, H, seed=seed, hist_heights=[10, 40], rescale_log2=rescale_log2)
    net = generate_network(W, H, seed=seed)
    field = displacements(net)
    Dy = field.susceptibility_y
    if Dy == 0:
        assert s.log10_Dy == -math.inf
    else:
        assert s.log10_Dy == pytest.approx(math.log10(Dy), abs=1e-12)
        assert s.log10_D == pytest.approx(math.log10(field.susceptibility), abs=1e-12)
    cone, row_sum = _plain_row_stats(field, W // 2, 1)
    with np.errstate(divide="ignore"):
        np.testing.assert_allclose(s.row_log10_sum_dy2[2:], np.log10(row_sum[2:]), atol=1e-12)
    np.testing.assert_array_equal(s.row_cone[2:], cone.sum(axis=1)[2:])
    np.testing.assert_array_equal(s.row_zero[2:], ((field.dy == 0) & cone).sum(axis=1)[2:])
    np.testing.assert_array_equal(s.row_positive[2:], ((field.dy > 0) & cone).sum(axis=1)[2:])
    np.testing.assert_array_equal(s.last_rows_dy, field.dy[-2:])
    assert s.boundary_reaction == net.boundary_reaction() == s.total_weight
    # histograms: zero counts and totals per row
    for k, row in enumerate(s.histograms.rows):
        dy = field.dy[row][cone[row]]
        assert s.histograms.zero[k] == np.sum(dy == 0)
        assert s.histograms.positive[k].sum() == np.sum(dy > 0)
        assert s.histograms.negative[k].sum() == np.sum(dy < 0)


def test_histogram_bins_match_numpy_histogram():
    W, H = 60, 120
    s = stream_realisation(W, H, seed=0, hist_heights=[100], bins_per_decade=3)
    field = displacements(generate_network(W, H, seed=0))
    cone = Lattice(W, H).cone_mask(W // 2, apex_row=1)
    dy = field.dy[101][cone[101]]
    e = s.histograms.edges
    pos = np.histogram(np.log10(dy[dy > 0]), bins=e)[0]
    np.testing.assert_array_equal(s.histograms.positive[0, 1:-1], pos)


def test_stream_bond_stretch_matches_full():
    W, H = 16, 40
    net = generate_network(W, H, seed=2)
    i, r = 5, 7
    kind = int(np.flatnonzero(SUPPORTS[net.config[r, i]])[0])
    pert = BondStretch(i, r, kind)
    s = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3)
    Dy = displacements(net, pert).susceptibility_y
    assert s.log10_Dy == pytest.approx(math.log10(Dy), abs=1e-12)
    missing = int(np.flatnonzero(~SUPPORTS[net.config[r, i]])[0])
    with pytest.raises(ValueError, match="does not exist"):
        stream_realisation(W, H, seed=2, perturbation=BondStretch(i, r, missing))
    with pytest.raises(ValueError, match="does not exist"):
        displacements(net, BondStretch(i, r, missing))


def test_previous_engine_thread_count_does_not_change_the_result(monkeypatch):
    import isostat.lattice.exact

    monkeypatch.setattr(isostat.lattice.exact, "PARALLEL_MIN_WIDTH", 0)   # row-parallel at W = 2500
    before = numba.get_num_threads()
    results = []
    # W = 2500: three 1024-site chunks per row; rescaling every few rows exercises the
    # parallel rescale loop too.
    for threads in sorted({None, 1, 2, numba.config.NUMBA_NUM_THREADS}, key=str):
        s = stream_realisation(2500, 120, seed=5, hist_heights=[100], rescale_log2=8,
                               threads=threads, engine="previous")
        results.append((s.log10_Dy, s.row_log10_sum_dy2.tobytes(),
                        s.histograms.positive.tobytes()))
    assert all(r == results[0] for r in results)
    assert numba.get_num_threads() == before          # the opt-in does not leak
    assert isostat.lattice.exact._row_threads(2500, None) == 1
    assert isostat.lattice.exact._row_threads(2500, 2) == min(2, numba.config.NUMBA_NUM_THREADS)


_STREAM_FIELDS = ("log10_Dy", "log10_D", "row_log10_sum_dy2", "row_log10_max_dy", "row_cone",
                  "row_zero", "row_positive", "boundary_reaction", "log2_scale", "last_rows_dy")


def _stream_differences(a, b) -> list[str]:
    """Fields of two StreamResults that differ in any bit (NaN-free: array_equal is bitwise
    up to the sign of zero, which these fields never carry)."""
    bad = [f for f in _STREAM_FIELDS
           if np.asarray(getattr(a, f)).tobytes() != np.asarray(getattr(b, f)).tobytes()]
    if (a.histograms is None) != (b.histograms is None):
        return bad + ["histograms"]
    if a.histograms is not None:
        bad += [f"histograms.{f}" for f in ("zero", "positive", "negative", "cone_sites")
                if not np.array_equal(getattr(a.histograms, f), getattr(b.histograms, f))]
    return bad


_ENGINE_CASES = [
    dict(width=24, height=60, seed=1, hist_heights=[10, 40], rescale_log2=4),
    dict(width=37, height=200, seed=2, hist_heights=[3, 100], rescale_log2=6,
         weight_disorder=0.3),
    dict(width=2500, height=60, seed=5, hist_heights=[50], rescale_log2=8),   # 3 chunks a row
    dict(width=50, height=300, seed=3, p_sym=0.3, rescale_log2=5),
    dict(width=5, height=400, seed=4, rescale_log2=3, hist_heights=[398]),   # cone wraps
    dict(width=16, height=40, seed=2, perturbation=BoundaryShift(0, row=0)),
    dict(width=16, height=40, seed=2, perturbation=BoundaryShift(15)),
    dict(width=9, height=30, seed=6, p_sym=1.0),
    dict(width=9, height=30, seed=6, p_sym=0.0),
]


@pytest.mark.parametrize("case", _ENGINE_CASES)
def test_segmented_engine_equals_previous_engine_bit_for_bit(case):
    """The vectorised, checkpointed engine computes the 0.1 engine's numbers, every bit:
    same draws, same operations, sums in the same order — whatever the segment length and
    thread count (checkpointed == full storage)."""
    ref = stream_realisation(**case, engine="previous")
    for checkpoint_rows in (None, 2, 7, 1000):
        for threads in (None, 2):
            new = stream_realisation(**case, checkpoint_rows=checkpoint_rows, threads=threads)
            assert _stream_differences(ref, new) == [], (checkpoint_rows, threads)


@pytest.mark.parametrize("case", _ENGINE_CASES)
def test_two_threads_column_halves_and_cone_windows_give_the_same_bits(case, monkeypatch):
    """Two threads (the top-down pass in two column halves on overlapping windows, blocks
    of a few rows; segments regenerated on the cone's columns only on the second thread)
    give the previous engine's numbers, every bit, on both the row-scaled and the
    per-value path and for every segment length: the result does not depend on the
    thread count."""
    from isostat.lattice import exact

    monkeypatch.setattr(exact, "WINDOW_MIN_WIDTH", 8)      # halves from W = 28 on
    monkeypatch.setattr(exact, "BLOCK_ROWS", 3)
    ref = stream_realisation(**case, engine="previous")
    for checkpoint_rows in (None, 3, 16):
        for threads in (1, 2):
            for per_value in (False, True):
                new = stream_realisation(**case, checkpoint_rows=checkpoint_rows,
                                         threads=threads, per_value=per_value)
                assert _stream_differences(ref, new) == [], (checkpoint_rows, threads,
                                                             per_value)


_CONE_CASES = [
    dict(width=1500, height=700, seed=11, hist_heights=[100, 690]),
    dict(width=999, height=1200, seed=12, weight_disorder=0.2, hist_heights=[1100]),
    dict(width=3000, height=500, seed=13, rescale_log2=30),
    dict(width=400, height=900, seed=14, perturbation=BoundaryShift(397, 0), rescale_log2=20),
]


def _narrow_cone(layout_fn, margin):
    def narrowed(*args):
        out = layout_fn(*args)
        for blk in out:
            if not blk["full"]:
                blk["L"], blk["R"] = blk["left"] - margin, blk["right"] + margin
        return out
    return narrowed


@pytest.mark.parametrize("case", _CONE_CASES)
def test_cone_first_top_down_pass_gives_the_same_bits(case, monkeypatch):
    """The cone first (both threads on the columns the bottom-up pass needs, the rest of
    every row later on the second thread, from saved strips): the previous engine's
    numbers, every bit (the boundary reaction included); and the check can fail: cone
    windows that keep less than the visited runs change the numbers."""
    from isostat.lattice import exact

    monkeypatch.setattr(exact, "WINDOW_MIN_WIDTH", 8)
    monkeypatch.setattr(exact, "BLOCK_ROWS", 8)
    monkeypatch.setattr(exact, "OUTSIDE_STEP_ROWS", 3)        # blocks in several steps
    monkeypatch.setattr(exact, "CONE_FIRST", True)
    ref = stream_realisation(**case, engine="previous")
    for checkpoint_rows in (40, 97):
        for per_value in (False, True):
            new = stream_realisation(**case, checkpoint_rows=checkpoint_rows, threads=2,
                                     per_value=per_value)
            assert _stream_differences(ref, new) == [], (checkpoint_rows, per_value)
    monkeypatch.setattr(exact, "_cone_layout", _narrow_cone(exact._cone_layout, -20))
    bad = stream_realisation(**case, checkpoint_rows=40, threads=2)
    assert _stream_differences(ref, bad) != []


_SPLIT_CASES = [
    dict(width=6000, height=3000, seed=1, hist_heights=[2500, 2990], rescale_log2=8),
    dict(width=5001, height=4000, seed=3, hist_heights=[3500], weight_disorder=0.2),
    dict(width=6000, height=3000, seed=2, perturbation=BoundaryShift(5999),   # cone wraps
         hist_heights=[2800]),
]


@pytest.mark.parametrize("case", _SPLIT_CASES)
def test_bottom_up_pass_on_two_threads_gives_the_same_bits(case, monkeypatch):
    """The per-value rows of the bottom-up pass split between two threads (blocks of rows,
    each thread's part of the runs on a window past the cut; the second thread also
    regenerating the next segment in steps; blocks whose rows would be rescaled redone on
    one thread): one thread's numbers, every bit, on segments and on full storage, with
    and without the cone first.  Both the split and the redone blocks are exercised, and
    the check can fail: windows that do not reach far enough past the cut change the
    numbers."""
    from isostat.lattice import exact

    monkeypatch.setattr(exact, "WINDOW_MIN_WIDTH", 8)
    monkeypatch.setattr(exact, "SPLIT_MIN_RUN", 2048)        # two chunks of the sums
    monkeypatch.setattr(exact, "SPLIT_BLOCK_ROWS", 16)
    monkeypatch.setattr(exact, "REGEN_STEP_ROWS", 5)
    ref = stream_realisation(**case, per_value=True, threads=1)
    redone = 0
    for checkpoint_rows, cone_first in ((40, True), (333, None), (None, None)):
        monkeypatch.setattr(exact, "CONE_FIRST", cone_first)
        new = stream_realisation(**case, per_value=True, threads=2,
                                 checkpoint_rows=checkpoint_rows, reaction=False)
        assert [f for f in _stream_differences(ref, new) if f != "boundary_reaction"] == [], (
            checkpoint_rows, cone_first)
        assert new.phase_seconds["split_blocks"] > 20
        redone += new.phase_seconds.get("split_redone_blocks", 0)
    if case.get("rescale_log2", 400) < 20:
        assert redone > 0
    monkeypatch.setattr(exact, "SPLIT_WINDOW_MARGIN", -12)
    bad = stream_realisation(**case, per_value=True, threads=2, checkpoint_rows=40,
                             reaction=False)
    assert [f for f in _stream_differences(ref, bad) if f != "boundary_reaction"] != []


@pytest.mark.parametrize("case", _CONE_CASES[:2])
def test_without_the_reaction_every_other_output_is_the_same(case, monkeypatch):
    """``reaction=False`` skips the rest of the rows on the cone-first layout (the
    ensembles' default): every output but the reaction (then nan) is the previous engine's,
    bit for bit, on both layouts; and the outside pass really is skipped."""
    from isostat.lattice import exact

    monkeypatch.setattr(exact, "WINDOW_MIN_WIDTH", 8)
    monkeypatch.setattr(exact, "BLOCK_ROWS", 8)
    monkeypatch.setattr(exact, "OUTSIDE_STEP_ROWS", 3)
    ref = stream_realisation(**case, engine="previous")
    skip = [f for f in _STREAM_FIELDS if f != "boundary_reaction"]
    for cone_first in (True, False):
        monkeypatch.setattr(exact, "CONE_FIRST", cone_first)
        for threads in (1, 2):
            new = stream_realisation(**case, checkpoint_rows=40, threads=threads,
                                     reaction=False)
            assert math.isnan(new.boundary_reaction)
            assert [f for f in _stream_differences(ref, new) if f in skip
                    or f.startswith("histograms")] == [], (cone_first, threads)
            if cone_first and threads == 2:
                assert "outside_cpu_s" not in new.phase_seconds
                with_reaction = stream_realisation(**case, checkpoint_rows=40, threads=2)
                assert with_reaction.phase_seconds["outside_cpu_s"] > 0.0
                assert with_reaction.boundary_reaction == ref.boundary_reaction


def test_default_threads_are_two_only_for_large_realisations(monkeypatch):
    from isostat.lattice import exact

    assert exact.stream_threads(2000, 2000) == 1
    assert exact.stream_threads(2000, 2000, 2) == 2 and exact.stream_threads(10, 10, 8) == 2
    monkeypatch.setattr(exact, "_available_threads", lambda: 2)
    assert exact.stream_threads(10**5, 10**5) == 2
    assert exact.stream_plan(10**5, 10**5).threads == 2
    monkeypatch.setattr(exact, "_available_threads", lambda: 1)     # a pool worker
    assert exact.stream_threads(10**5, 10**5) == 1
    # the automatic choice on a small realisation, forced to two threads: the same bits
    monkeypatch.setattr(exact, "_available_threads", lambda: 2)
    monkeypatch.setattr(exact, "AUTO_THREADS_MIN_SITES", 1000)
    monkeypatch.setattr(exact, "WINDOW_MIN_WIDTH", 8)
    monkeypatch.setattr(exact, "BLOCK_ROWS", 4)
    auto = stream_realisation(40, 300, seed=4, hist_heights=[100, 290], checkpoint_rows=20)
    assert exact.stream_plan(40, 300, checkpoint_rows=20).threads == 2
    one = stream_realisation(40, 300, seed=4, hist_heights=[100, 290], checkpoint_rows=20,
                             threads=1)
    assert _stream_differences(one, auto) == []


def test_cone_windows_need_their_margin(monkeypatch):
    """The check above can fail: cone windows narrower than the visited runs (a negative
    margin) regenerate wrong configurations inside the cone, and the numbers change."""
    from isostat.lattice import exact

    case = dict(width=64, height=300, seed=3, hist_heights=[5, 297])
    ref = stream_realisation(**case, engine="previous")
    monkeypatch.setattr(exact, "CONE_MARGIN", -4)
    bad = stream_realisation(**case, checkpoint_rows=7, threads=1)
    assert _stream_differences(ref, bad) != []


@pytest.mark.parametrize("case", _ENGINE_CASES)
def test_per_value_exponent_path_equals_previous_engine_bit_for_bit(case):
    """Rows on per-value exponents from the first row on: the same numbers, every bit."""
    ref = stream_realisation(**case, engine="previous")
    for checkpoint_rows in (None, 7):
        new = stream_realisation(**case, checkpoint_rows=checkpoint_rows, per_value=True)
        assert _stream_differences(ref, new) == [], checkpoint_rows


def test_per_value_exponent_path_bond_stretch_equals_previous_engine():
    W, H = 16, 90
    net = generate_network(W, H, seed=2)
    i, r = 5, 47
    kind = int(np.flatnonzero(SUPPORTS[net.config[r, i]])[0])
    pert = BondStretch(i, r, kind)
    ref = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3,
                             engine="previous")
    for k in (None, 5):
        new = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3,
                                 checkpoint_rows=k, per_value=True)
        assert _stream_differences(ref, new) == []


def test_checkpointed_bond_stretch_equals_full_storage():
    W, H = 16, 90
    net = generate_network(W, H, seed=2)
    i, r = 5, 47                       # in a segment regenerated from its checkpoint
    kind = int(np.flatnonzero(SUPPORTS[net.config[r, i]])[0])
    pert = BondStretch(i, r, kind)
    full = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3)
    ref = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3, engine="previous")
    assert _stream_differences(ref, full) == []
    for k in (2, 5, 30):
        seg = stream_realisation(W, H, seed=2, perturbation=pert, rescale_log2=3,
                                 checkpoint_rows=k, threads=2)
        assert _stream_differences(full, seg) == []
    assert full.log10_Dy == pytest.approx(math.log10(displacements(net, pert).susceptibility_y),
                                          abs=1e-12)
    missing = int(np.flatnonzero(~SUPPORTS[net.config[r, i]])[0])
    with pytest.raises(ValueError, match="does not exist"):
        stream_realisation(W, H, seed=2, perturbation=BondStretch(i, r, missing),
                           checkpoint_rows=5)


def test_stream_plan_memory_grows_like_width_times_sqrt_height():
    from isostat.lattice.exact import FULL_STORAGE_BYTES, stream_plan

    small = stream_plan(2000, 2000)
    assert not small.checkpointed and small.segment_rows == 1998
    big = stream_plan(10**5, 10**5)
    assert big.checkpointed and big.nbytes < 2**30           # issue 26: 10^5 x 10^5 in 1 GiB
    # O(W sqrt H): quadrupling H doubles the (checkpoint + buffer) memory, near enough
    a, b = stream_plan(10**5, 10**6).nbytes, stream_plan(10**5, 4 * 10**6).nbytes
    assert 1.8 < b / a < 2.3
    assert stream_plan(10**6, 10**6).nbytes < 16 * 2**30     # issue 26: 10^12 sites in 16 GiB
    assert stream_plan(10**6, 10**6, threads=2).nbytes < 16 * 2**30
    # all rows kept up to FULL_STORAGE_BYTES of packed configurations, checkpoints beyond
    assert not stream_plan(4096, FULL_STORAGE_BYTES // 1024).checkpointed
    assert stream_plan(4096, FULL_STORAGE_BYTES // 1024 + 3).checkpointed
    with pytest.raises(ValueError, match="checkpoint_rows"):
        stream_plan(10, 10, checkpoint_rows=1)


def test_stream_refuses_what_will_not_fit_before_any_work():
    with pytest.raises(ValueError, match="GiB of memory"):
        stream_realisation(10**7, 10**7)


def test_large_heights_beyond_float64_range():
    """log-scaled path survives |δy| far beyond 1e308 and agrees with a coarser rescale."""
    a = stream_realisation(64, 20000, seed=3)
    b = stream_realisation(64, 20000, seed=3, rescale_log2=50)
    assert a.log10_Dy == pytest.approx(b.log10_Dy, abs=1e-9)
    assert np.array_equal(a.row_zero, b.row_zero)


def test_exact_engine_refuses_overconstrained_network():
    net = generate_network(6, 8, seed=0, ov=0.5)
    with pytest.raises(ValueError, match="overconstrained"):
        displacements(net)


@pytest.mark.parametrize("pert, match", [
    (BoundaryShift(9), "i0"),
    (BondStretch(9, 3, 0), "column"),
    (BondStretch(2, 30, 0), "row"),
])
def test_bad_perturbations(pert, match):
    with pytest.raises(ValueError, match=match):
        displacements(generate_network(6, 8, seed=0), pert)


@pytest.mark.parametrize("kwargs, match", [
    (dict(i0=-1), "i0"), (dict(i0=0, row=2), "row"), (dict(i0=1.5), "i0"),
])
def test_boundary_shift_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BoundaryShift(**kwargs)


def test_stream_rejects_bad_heights():
    with pytest.raises(ValueError, match="hist_heights"):
        stream_realisation(10, 10, hist_heights=[20])


def test_default_path_never_starts_a_thread_pool():
    """The README's calls run the serial kernels: numba's threading layer is never started
    (a pool of spinning threads stalls whenever another process holds a core)."""
    import subprocess
    import sys

    code = (
        "import numba\n"
        "from isostat.lattice.exact import displacements, stream_realisation\n"
        "from isostat.lattice.network import generate_network\n"
        "stream_realisation(3000, 40, seed=3, hist_heights=[20])\n"
        "displacements(generate_network(60, 60, seed=3))\n"
        "try:\n"
        "    layer = numba.threading_layer()\n"
        "except ValueError:\n"
        "    layer = None\n"
        "print(numba.get_num_threads(), layer)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[1] == "None", f"threading layer {out[1]} started with {out[0]} threads allowed"


# A 4-wide network whose largest |δy| grows by ~0.35 bits per row while the site above the
# perturbed one, on a chain of D supports (L or R sites), keeps δy = 1 exactly: its rows span
# more than 2^1100 by row 3400, beyond what one float64 scale per row can hold.
_WIDE_SPREAD_PATTERN = np.array([[0, 1, 0, 1], [2, 0, 2, 2], [1, 1, 2, 0], [0, 0, 2, 0]],
                                dtype=np.uint8)


def _stream_given_config(config, rescale_log2, hist_rows, previous=False, segment_rows=None):
    """Both streaming kernels on a given (H, W) configuration (boundary shift at (W // 2, 1)),
    the new one in calls of ``segment_rows`` rows (the state carried from call to call)."""
    from isostat.lattice import _kernels
    from isostat.lattice.exact import _stream_outputs

    H, W = config.shape
    packed = np.zeros((H, (W + 3) // 4), dtype=np.uint8)
    for r in range(H):
        for i in range(W):
            packed[r, i >> 2] |= (int(config[r, i]) & 3) << (2 * (i & 3))
    rows = np.asarray(hist_rows, dtype=np.int64)
    nb = 2 + 400 * 4
    out = _stream_outputs(H, W, len(rows), nb)
    if previous:
        _kernels.displace_stream(packed, W, H, 0, W // 2, 1, 1.0, 0, 0.0, rescale_log2, rows,
                                 -4.0, 4, *out)
    else:
        X = np.zeros((3, W + 2))
        Y = np.zeros((3, W + 2))
        EX = np.full((3, W + 2), _kernels._NEG_EXP, dtype=np.int64)
        EY = EX.copy()
        Y[1, W // 2 + 1] = 1.0
        EY[1, W // 2 + 1] = 0
        state = (np.zeros(3, dtype=np.int64), np.zeros(W + 8, dtype=np.uint8),
                 np.zeros(2, dtype=np.int64))
        K = segment_rows or H
        for b in range(2, H, K):
            t = min(b + K, H) - 1
            _kernels.stream_displace(W, H, b, t, packed[b:t + 1], b, 0, W // 2, 1, 0, 0.0,
                                     rescale_log2, rows, -4.0, 4, X, Y, EX, EY, *state, *out,
                                     np.zeros(W), np.zeros(W))
        assert state[2][1] == 1                      # the rows did switch to per-value form
    return out


@functools.lru_cache(maxsize=1)
def _wide_spread_exact(W, H):
    config = np.full((H, W), 3, dtype=np.uint8)
    for r in range(2, H):
        config[r] = _WIDE_SPREAD_PATTERN[(r - 2) % 4]
    return displacements_exact(config, W, H, apex_i=W // 2, apex_row=1)[1]


def _log10_abs_fraction(q) -> float:
    return (math.log2(abs(q.numerator)) - math.log2(q.denominator)) * math.log10(2.0)


@pytest.mark.parametrize("rescale_log2", [2, 400])
def test_per_site_exponents_hold_rows_spanning_beyond_float64_against_rationals(rescale_log2):
    """Rows whose nonzero |δy| span > 2^1100: the engine's zero counts, signs, maxima and
    histograms equal exact rational arithmetic; one float64 scale per row (the previous
    engine) flushes the δy = 1 site to zero there (so this test can fail)."""
    W, H = 4, 3400
    config = np.full((H, W), 3, dtype=np.uint8)
    for r in range(2, H):
        config[r] = _WIDE_SPREAD_PATTERN[(r - 2) % 4]
    last = H - 1 if (H - 1) % 2 else H - 2          # odd row: holds the δy = 1 site
    hist_rows = [1001, last]
    new = _stream_given_config(config, rescale_log2, hist_rows)
    old = _stream_given_config(config, rescale_log2, hist_rows, previous=True)
    Yq = _wide_spread_exact(W, H)
    sy2, ymax, zero, pos = new[0], new[2], new[5], new[6]
    cone = Lattice(W, H).cone_mask(W // 2, apex_row=1)
    Yq = [[v for v, inside in zip(row, c) if inside] for row, c in zip(Yq, cone)]
    exact_zero = np.array([sum(1 for v in row if v == 0) for row in Yq])
    exact_pos = np.array([sum(1 for v in row if v > 0) for row in Yq])
    spread = max(_log10_abs_fraction(v) for v in Yq[last] if v) - min(
        _log10_abs_fraction(v) for v in Yq[last] if v)
    assert spread > 1100 * math.log10(2.0)               # beyond 2^1074: the case is real
    assert 1 in Yq[last]
    np.testing.assert_array_equal(zero[2:], exact_zero[2:])
    np.testing.assert_array_equal(pos[2:], exact_pos[2:])
    log10_max = np.array([max((_log10_abs_fraction(v) for v in row if v), default=-math.inf)
                          for row in Yq])
    np.testing.assert_allclose(ymax[2:] * math.log10(2.0), log10_max[2:], rtol=0, atol=1e-9)
    log10_sum = np.array([_log10_sum_sq(row) for row in Yq])
    np.testing.assert_allclose(sy2[2:] * math.log10(2.0), log10_sum[2:], rtol=0, atol=1e-9)
    for k, r in enumerate(hist_rows):
        lg = np.array([_log10_abs_fraction(v) for v in Yq[r] if v != 0])
        sign = np.array([v > 0 for v in Yq[r] if v != 0])
        edges = -4.0 + np.arange(new[8].shape[1] - 1) / 4.0
        d = np.abs(lg[:, None] - edges[None, :])
        assert np.all((d > 1e-6) | (d == 0))       # no value next to an edge (δy = 1: on it)
        np.testing.assert_array_equal(new[8][k, 1:-1], np.histogram(lg[sign], edges)[0])
        np.testing.assert_array_equal(new[9][k, 1:-1], np.histogram(lg[~sign], edges)[0])
        assert new[7][k] == sum(1 for v in Yq[r] if v == 0)
    # the previous engine's one scale per row loses the δy = 1 site at the top
    assert old[5][last] > exact_zero[last]
    # the switch to per-value exponents inside a segment and across calls: the same numbers
    for k in (7, 1000):
        seg = _stream_given_config(config, rescale_log2, hist_rows, segment_rows=k)
        assert all(np.asarray(a).tobytes() == np.asarray(b).tobytes() for a, b in zip(new, seg))


def _log10_sum_sq(row) -> float:
    nz = [v for v in row if v != 0]
    if not nz:
        return -math.inf
    s = sum(v * v for v in nz)
    return _log10_abs_fraction(s)
