"""Figures 5, 6, 7 as claim records: the paragraph follows the table, also when the data
change a verdict; every ensemble number carries its realisation count (issue 12)."""

import importlib
import math

import numpy as np
import pytest
from matplotlib.transforms import Bbox

from isostat.ensemble.engine import EnsembleOptions
from isostat.figures import claims as C
from isostat.figures import response as R
from isostat.figures.data import load_data, save_data
from isostat.lattice.response import force_distribution

FIGURES = {5: "distributions", 6: "overconstraints", 7: "response"}


@pytest.fixture(scope="module")
def figure_dirs(reproduce_test_run):
    """The figures' ``test``-preset data of the session's reproduce run (tests/conftest.py)."""
    out_dir, _ = reproduce_test_run
    out = {}
    for number, name in FIGURES.items():
        mod = importlib.import_module(f"isostat.figures.{name}")
        out[number] = (mod, out_dir / f"fig{number:02d}_{mod.NAME}")
    return out


@pytest.mark.parametrize("number", sorted(FIGURES))
def test_report_is_claim_records_without_contradiction(figure_dirs, number):
    mod, d = figure_dirs[number]
    rep = mod.report(d)
    assert isinstance(rep, C.FigureReport) and rep.number == number
    assert C.contradictions(rep) == []
    assert rep.samples and all(int(v) > 0 for v in rep.samples.values()
                               if not isinstance(v, str))
    # A sentence for every claim, tied to it.
    assert {s.about for s in rep.sentences if s.about} == {c.claim_id for c in rep.claims}
    for c in rep.claims:
        assert c.verdict in C.VERDICTS and c.rule and c.reason


@pytest.mark.slow
@pytest.mark.parametrize("number", sorted(FIGURES))
def test_plot_writes_a_figure_from_the_data_alone(figure_dirs, number):
    mod, d = figure_dirs[number]
    assert mod.plot(d).stat().st_size > 10_000


def test_no_executor_in_presets_and_no_runner_import():
    import inspect

    for name in FIGURES.values():
        mod = importlib.import_module(f"isostat.figures.{name}")
        assert all("executor" not in p for p in mod.PRESETS.values())
        assert "isostat.figures.runner" not in inspect.getsource(mod)


def _flip(mod, d, edit, claim_id):
    a, m = load_data(d)
    a = dict(a)
    edit(a, m)
    rep = mod.build_report(a, m)
    assert C.contradictions(rep) == []
    c = rep.claim(claim_id)
    said = [s for s in rep.sentences if s.about == claim_id]
    assert len(said) == 1 and said[0].asserts == c.verdict
    return c, said[0].text


def test_figure5_zero_weight_text_follows_the_data(figure_dirs):
    mod, d = figure_dirs[5]

    def at(value, lower=None):
        def edit(a, m):
            zf = np.array(a["zero_fraction"], dtype=float)
            zf[:, :] = (value if lower is None else lower) + np.linspace(-0.01, 0.01,
                                                                         len(zf))[:, None]
            zf[:, -1] = value + np.linspace(-0.01, 0.01, len(zf))
            a["zero_fraction"] = zf
        return edit

    yes, ty = _flip(mod, d, at(0.47), "zero_weight")
    no, tn = _flip(mod, d, at(0.9), "zero_weight")
    assert (yes.verdict, no.verdict) == ("yes", "no")
    assert "within errors" in ty and "not the paper's 0.47" in tn
    # "at any height": 0.47 at the top but 0.7 below it is a "no"
    low, tl = _flip(mod, d, at(0.47, lower=0.7), "zero_weight")
    assert low.verdict == "no" and "h = " in low.reason


def test_figure5_theta_rule():
    from isostat.figures.distributions import theta_judgement

    # The quick preset's numbers: 10.8σ off statistically, 1.8σ with the window spread.
    assert theta_judgement(0.872, 0.010, 0.059).verdict == "partly"
    assert theta_judgement(0.975, 0.010, 0.059).verdict == "yes"
    assert theta_judgement(0.872, 0.010, 0.02).verdict == "no"
    assert theta_judgement(0.872, 0.010, math.nan).verdict == "no"


def test_figure6_stress_ordering_text_follows_the_data(figure_dirs):
    mod, d = figure_dirs[6]
    h = None

    def forces_decay(rate):
        def edit(a, m):
            u = np.asarray(a["stress_layer_displacement_ov"], dtype=float)
            nonlocal h
            h = np.arange(u.shape[1])
            a["stress_layer_displacement_ov"] = np.outer(np.linspace(1, 1.2, len(u)),
                                                         10.0 ** (-0.02 * h))
            a["stress_layer_force_change_ov"] = np.outer(np.linspace(1, 1.3, len(u)),
                                                         10.0 ** (-rate * h))
        return edit

    slow, ts = _flip(mod, d, forces_decay(0.001), "ov_stress_vs_displacement")
    fast, tf = _flip(mod, d, forces_decay(0.1), "ov_stress_vs_displacement")
    assert (slow.verdict, fast.verdict) == ("yes", "no")
    assert "opposite ordering" in tf and "opposite" not in ts


def test_figure6_exact_zero_forces_are_not_data(figure_dirs):
    mod, d = figure_dirs[6]
    a, m = load_data(d)
    s = mod._stress(a, "iso")
    assert s["exact_zero_force"] and np.all(s["max_other"] < mod.ROUNDING_FORCE)


def test_figure7_symmetry_text_follows_the_data(figure_dirs):
    mod, d = figure_dirs[7]
    top = None

    def edit_with(neg_scale):
        def edit(a, m):
            nonlocal top
            top = int(a["heights"][-1])
            pos = np.asarray(a[f"sg_npos_H{top}"], dtype=float) + 50
            a[f"sg_npos_H{top}"] = pos
            a[f"sg_nneg_H{top}"] = np.round(pos * neg_scale)
        return edit

    yes, ty = _flip(mod, d, edit_with(1.0), "symmetric")
    no, tn = _flip(mod, d, edit_with(0.2), "symmetric")
    assert (yes.verdict, no.verdict) == ("yes", "no")
    assert "imbalance exceeds" in tn and "within" in ty


@pytest.mark.slow
def test_theta_bootstrap_error_matches_the_scatter_of_independent_ensembles():
    """θ's error over realisations against the spread of θ over 16 independent ensembles
    (issue 12: 'bootstrap errors checked against the actual scatter of repeated runs')."""
    from isostat.ensemble.engine import run_ensemble
    from isostat.lattice.observables import DistributionTask
    from isostat.stats import bootstrap, histogram_power_law

    L, n, runs = 200, 60, 16
    task = DistributionTask(L, L, (L - 2,), sample_histograms=True)
    edges = task.edges()
    window = (1.0, 3.1)          # 0.3..0.9 of this size's mean log10 cutoff (~3.5)
    thetas, errs = [], []
    for s in range(runs):
        d = run_ensemble(task, n, 100 + s, options=EnsembleOptions(executor="serial")).data
        pos = d["sample_positive"][:, 0].astype(np.int64)
        cone = d["sample_cone_sites"][:, 0]

        def stat(p, c):
            return histogram_power_law(edges, p.sum(0), window, total=int(c.sum()))[0]

        thetas.append(stat(pos, cone))
        errs.append(float(bootstrap(stat, pos, cone, n_boot=200, seed=1).err))
    scatter = float(np.std(thetas, ddof=1))
    # 16 runs measure the scatter to ~18 %: allow a factor 1.7 either way.
    assert 1 / 1.7 < np.mean(errs) / scatter < 1.7


def test_figure7_compute_stage_tail_fits_are_those_of_the_saved_data(tmp_path):
    """The tail fits run in figure 7's compute stage (where they overlap the pool's work) on
    the arrays before saving; the plot and report must get exactly the fits of the data they
    load back, and those must equal a fresh fit of the loaded data."""
    p = R.PRESETS["test"]
    R._TAIL_FITS.clear()
    fd = R._forces_and_tails(p, None)
    assert len(R._TAIL_FITS) == 1
    (key, fits_compute), = R._TAIL_FITS.items()
    ref = force_distribution(p["force_size"], p["force_size"], p["depths"], p["force_samples"],
                             p["seed"], q_min=R.Q_MIN, bins=p["bins"], q_max=p["q_max"])
    assert all(np.array_equal(a, b) for a, b in zip(fd.q, ref.q))
    save_data(tmp_path, R._tail_arrays(fd), {})
    a, m = load_data(tmp_path)
    assert R._tail_fits(a, m) is fits_compute and list(R._TAIL_FITS) == [key]   # memo hit
    fresh = R._fit_tails(a)
    for f, g in zip(fits_compute, fresh):
        assert f["fit"] == g["fit"]
        assert [f[k] for k in ("beta_se", "scale_se", "var", "var_se", "n")] == \
            [g[k] for k in ("beta_se", "scale_se", "var", "var_se", "n")]


@pytest.mark.slow
def test_figure7_fixed_layout_keeps_the_panels_apart_and_on_the_canvas(figure_dirs,
                                                                       monkeypatch):
    """Figure 7 is laid out by fixed subplot parameters (``R.LAYOUT``, found by tight_layout
    on the quick preset): on the test preset's data (other numbers, other label widths) no
    panel's drawn extent (labels, titles, legends, twin axes) reaches into another's, and
    everything lies on the canvas."""
    _, d = figure_dirs[7]
    seen = {}
    real = R.save_figure

    def capture(fig, workdir, **k):
        assert k.get("layout") is R.LAYOUT
        fig.subplots_adjust(**k["layout"])
        r = fig.canvas.get_renderer()
        panels: dict = {}
        for ax in fig.axes:           # a twin axes belongs to the panel at its position
            key = tuple(np.round(ax.get_position().bounds, 6))
            box = ax.get_tightbbox(r)
            panels[key] = box if key not in panels else Bbox.union([panels[key], box])
        seen["panels"] = list(panels.values())
        seen["canvas"] = fig.bbox
        return real(fig, workdir, **k)

    monkeypatch.setattr(R, "save_figure", capture)
    R.plot(d)
    boxes, canvas = seen["panels"], seen["canvas"]
    assert len(boxes) == 6
    for b in boxes:
        assert b.x0 >= canvas.x0 and b.y0 >= canvas.y0 and b.x1 <= canvas.x1 \
            and b.y1 <= canvas.y1
    for i, b in enumerate(boxes):
        for c in boxes[i + 1:]:
            assert not b.overlaps(c), (b, c)


@pytest.mark.slow
def test_figure7_panels_painted_during_the_compute_give_the_picture_of_the_plot_alone(
        tmp_path, monkeypatch):
    """With the runner's plot thread (``_style.plot_thread``), the compute hands panels (a)
    and (e)-(f) to it as soon as their data are final; the plot stage paints (b)-(d) onto
    that figure.  The picture is bit for bit the plot stage's alone from the saved data; an
    early figure of other data is dropped (the plot then paints every panel)."""
    from concurrent.futures import ThreadPoolExecutor

    from PIL import Image

    from isostat.figures import _style

    calls = []
    for name in ("_panel_identity", "_panels_forces"):
        real = getattr(R, name)

        def counted(*a, _real=real, _name=name, **k):
            calls.append(_name)
            return _real(*a, **k)

        monkeypatch.setattr(R, name, counted)
    with ThreadPoolExecutor(max_workers=1) as plotter, _style.plot_thread(plotter):
        R.compute(R.PRESETS["test"], tmp_path, log=lambda msg: None)
        early = plotter.submit(R.plot, tmp_path).result()
    assert sorted(calls) == ["_panel_identity", "_panels_forces"]     # once each, early
    assert R._EARLY == {}
    painted = np.asarray(Image.open(early)).copy()
    whole = np.asarray(Image.open(R.plot(tmp_path))).copy()
    assert len(calls) == 4 and painted.shape == whole.shape and np.array_equal(painted, whole)
    # an early figure of other data (one force changed): dropped, every panel painted anew
    a, m = load_data(tmp_path)
    fd = {k: v.copy() for k, v in a.items() if k.startswith("fd_")}
    fd["fd_q0"][0] *= 2.0
    run = object()
    R._paint_early(tmp_path, run, "forces", fd, {k: m[k] for k in ("force_size",
                                                                   "force_samples")})
    assert str(tmp_path) in R._EARLY
    again = np.asarray(Image.open(R.plot(tmp_path))).copy()
    assert calls.count("_panels_forces") == 4 and R._EARLY == {}
    assert np.array_equal(again, whole)
