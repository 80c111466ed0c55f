"""isostat reproduce: every figure's compute/plot/report stages, and the report files."""

import json
import math

import pytest

from isostat.figures.runner import compare_reports, figure_modules, run_reproduce


def _finite_numbers(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _finite_numbers(v)


@pytest.fixture(scope="module")
def test_report(reproduce_test_run):
    out, by_number = reproduce_test_run
    return out, [by_number[n] for n in sorted(by_number)]


def _rows(rep):
    """(claim, measurement, verdict) of a figure's report."""
    return [(c.paper, c.measurement, c.verdict) for c in rep.claims]


def test_every_available_figure_has_all_presets():
    for number, mod in figure_modules().items():
        assert {"quick", "paper", "large", "test"} <= set(mod.PRESETS), mod.NAME
        assert mod.NUMBER == number


def test_every_figure_writes_data_png_and_rows(test_report):
    out, reports = test_report
    assert [r.number for r in reports] == sorted(figure_modules())
    for rep in reports:
        mod = figure_modules()[rep.number]
        d = out / f"fig{rep.number:02d}_{mod.NAME}"
        for f in ("data.npz", "data.json", "figure.png", "params.json"):
            assert (d / f).exists(), (mod.NAME, f)
        assert (d / "figure.png").stat().st_size > 5000
        assert _rows(rep) and rep.paragraph
        for row in _rows(rep):
            assert all(row), (mod.NAME, row)
        assert all(math.isfinite(x) for x in _finite_numbers(rep.numbers)), mod.NAME


def test_report_files(test_report):
    out, reports = test_report
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    summary = json.loads((out / "report.json").read_text())
    for rep in reports:
        assert f"## Figure {rep.number}:" in md
        assert f"Figure {rep.number}:" in page
        for claim, _, _ in _rows(rep):
            assert claim.replace("|", "\\|") in md
        assert str(rep.number) in summary
    assert page.count("data:image/png;base64,") == len(reports)


def test_resume_does_not_recompute(test_report, capsys):
    out, _ = test_report
    messages = []
    run_reproduce(out, figures=[2], preset="test", log=messages.append)
    assert any("not recomputed" in m for m in messages)


def test_unknown_figure_and_preset():
    with pytest.raises(ValueError, match="unknown figure"):
        run_reproduce("/tmp/never", figures=[99], preset="test")
    with pytest.raises(ValueError, match="preset"):
        run_reproduce("/tmp/never", preset="huge")


@pytest.mark.slow
def test_quick_preset_end_to_end(tmp_path):
    reports = run_reproduce(tmp_path, preset="quick")
    assert len(reports) == len(figure_modules())
    for rep in reports:
        assert all(math.isfinite(x) for x in _finite_numbers(rep.numbers))


def test_partial_run_keeps_the_other_figures_in_the_report(test_report):
    """`reproduce N --out DIR` used to rewrite the report with figure N alone."""
    out, reports = test_report
    run_reproduce(out, figures=[2], preset="test")
    md = (out / "report.md").read_text()
    summary = json.loads((out / "report.json").read_text())
    for rep in reports:
        assert f"## Figure {rep.number}:" in md
        assert str(rep.number) in summary


def test_force_recomputes_the_checkpointed_ensemble_blocks(test_report):
    """--force used to reuse every checkpointed block (0 of 348 recomputed)."""
    out, _ = test_report
    blocks = sorted(out.glob("fig04_*/runs/*/blocks/block_*.npz"))
    assert blocks, "figure 4 checkpoints its ensembles"
    before = {p.name + str(p.parent): p.stat().st_mtime_ns for p in blocks}
    run_reproduce(out, figures=[4], preset="test", force=True)
    after = sorted(out.glob("fig04_*/runs/*/blocks/block_*.npz"))
    assert len(after) == len(blocks)
    assert all(before.get(p.name + str(p.parent)) != p.stat().st_mtime_ns for p in after)


def test_a_package_version_change_recomputes_the_figure(test_report, monkeypatch):
    import isostat

    out, _ = test_report
    monkeypatch.setattr(isostat, "__version__", "999.0")
    from isostat.ensemble.checkpoint import CheckpointWarning

    messages = []
    # The figure's ensemble checkpoints were written by the other version too: they are
    # recomputed, and the engine says so.
    with pytest.warns(CheckpointWarning, match="every stored block is recomputed"):
        run_reproduce(out, figures=[2], preset="test", log=messages.append)
    assert any("computing" in m for m in messages)
    assert not any("not recomputed" in m for m in messages)


def test_corrupt_figure_data_is_a_clear_error(tmp_path):
    from isostat.figures.data import load_data

    (tmp_path / "data.npz").write_bytes(b"garbage")
    (tmp_path / "data.json").write_text("{}")
    with pytest.raises(ValueError, match=r"data\.npz: unreadable.*--force"):
        load_data(tmp_path)


def test_unwritable_out_is_refused_before_any_work():
    with pytest.raises(ValueError, match="not writable|not a directory"):
        run_reproduce("/proc/isostat-reproduce", figures=[2], preset="test")


@pytest.mark.slow
def test_one_worker_and_a_shared_pool_give_the_same_numbers(tmp_path, monkeypatch):
    """Issue 25 part 7: the whole preset with every ensemble, batch and stage on a started
    pool of 2 workers (plots overlapping the next figure) against 1 worker in this process:
    every number, claim row and paragraph of report.json identical."""
    import isostat.ensemble.engine as ens
    import isostat.figures.runner as rp

    run_reproduce(tmp_path / "one", preset="test", workers=1)
    started = []
    real = rp._start_pool_early

    def early(eng, preset, chosen):
        real(eng, preset, chosen)
        started.append(eng.started)

    monkeypatch.setattr(rp, "POOL_START_SECONDS", 0.0)      # start it even for tiny work
    monkeypatch.setattr(rp, "_start_pool_early", early)
    batches = []
    real_batch = ens._run_batch
    monkeypatch.setattr(ens, "_run_batch", lambda calls, route: (
        batches.append((len(calls), route[0])), real_batch(calls, route))[1])
    run_reproduce(tmp_path / "two", preset="test", workers=2)
    assert started == [True]
    assert len(batches) >= 10 and all(where == "pool" for _, where in batches)
    same, total, diffs = compare_reports(tmp_path / "one", tmp_path / "two")
    assert diffs == [] and same == total > 200


def test_compare_reports_finds_every_difference(test_report, tmp_path):
    out, _ = test_report
    summary = json.loads((out / "report.json").read_text())
    (tmp_path / "same").mkdir()
    (tmp_path / "same" / "report.json").write_text(json.dumps(summary))
    same, total, diffs = compare_reports(out, tmp_path / "same")
    assert diffs == [] and same == total == sum(len(f["numbers"]) for f in summary.values())
    fig = sorted(summary, key=int)[0]
    key = sorted(summary[fig]["numbers"])[0]
    x = summary[fig]["numbers"][key]
    summary[fig]["numbers"][key] = x + abs(x) * 2.3e-16 + 1e-300     # the last digit only
    summary[fig]["rows"][0]["verdict"] += "?"
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "report.json").write_text(json.dumps(summary))
    same, total, diffs = compare_reports(out, tmp_path / "other")
    assert same == total - 1
    assert len(diffs) == 2 and key in diffs[0] and "row" in diffs[1]


def test_a_rerun_with_every_figures_data_present_starts_no_pool(test_report, monkeypatch):
    """The early pool start counts only the figures that will be computed (figure 11's test
    preset alone is estimated past the start-up of a 2-worker pool)."""
    from isostat.ensemble.executors import WorkerPool
    from isostat.figures.runner import estimated_resources

    out, _ = test_report
    assert estimated_resources("test", [11]).seconds > 2 * 1.5
    monkeypatch.setattr(WorkerPool, "executor", lambda self: (_ for _ in ()).throw(
        AssertionError("a pool was started for figures whose data are present")))
    messages = []
    run_reproduce(out, figures=[11], preset="test", workers=2, log=messages.append)
    assert any("not recomputed" in m for m in messages)


@pytest.mark.slow
def test_a_figure_can_keep_its_report_off_the_pool(tmp_path, monkeypatch):
    """Figure 7 (``REPORT_ON_POOL = False``) as the last figure of a run on a started pool:
    its report runs in this process after the plot (reusing the compute stage's memoised
    tail fits), not on a worker; figure 4, without the attribute, still reports on the pool."""
    import isostat.figures.runner as rp

    monkeypatch.setattr(rp, "POOL_START_SECONDS", 0.0)      # start it even for tiny work
    sent = []
    real = rp._report_on_pool
    monkeypatch.setattr(rp, "_report_on_pool", lambda mod, wd: (sent.append(mod.NUMBER),
                                                                 real(mod, wd))[1])
    (rep,) = run_reproduce(tmp_path / "seven", figures=[7], preset="test", workers=2)
    assert rep.number == 7 and sent == []
    run_reproduce(tmp_path / "four", figures=[4], preset="test", workers=2)
    assert sent == [4]


def test_the_figures_are_computed_in_compute_order_and_reported_in_figure_order(tmp_path,
                                                                                  monkeypatch):
    import isostat.figures.runner as rp
    from isostat.figures.claims import FigureReport

    assert sorted(rp.COMPUTE_ORDER) == sorted(rp.FIGURES)
    computed, written = [], []

    def compute_figure(out, mod, k, n, **kw):
        computed.append(mod.NUMBER)
        return lambda: FigureReport(mod.NUMBER, mod.TITLE, (), ())

    monkeypatch.setattr(rp, "_compute_figure", compute_figure)
    monkeypatch.setattr(rp, "write_report", lambda out, reps, preset: written.extend(
        r.number for r in reps))
    reports = rp.run_reproduce(tmp_path, figures=[4, 9, 1, 3], preset="test", workers=1)
    assert computed == [1, 3, 9, 4]
    assert [r.number for r in reports] == written == [1, 3, 4, 9]
    assert rp._compute_order([15, 4, 1]) == [1, 4, 15]     # unlisted numbers last


#: A run of the quick preset in a fresh interpreter that stops when the pool is started and
#: prints the figure modules imported by then.
_POOL_START_PROBE = """
import sys, tempfile
import isostat.figures.runner as rp
from isostat.ensemble.executors import WorkerPool

def start(self):
    print(sorted(m for m in sys.modules if m.startswith("isostat.figures.")))
    raise SystemExit(0)

WorkerPool.start = start
assert 13 in rp.figure_modules() and "isostat.figures.crossover" not in sys.modules
rp.run_reproduce(tempfile.mkdtemp(), preset="quick", workers=2)
raise SystemExit("the pool was not started")
"""


def test_the_pool_starts_before_the_modules_of_later_figures_are_imported():
    """Issue 25 part 7: the quick preset's pool is started once the figures counted so far (1,
    2 and 3, in compute order) pay for it, not after all fourteen modules are imported (2-3 s
    with one core idle; the check of the chosen numbers used to import every module)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _POOL_START_PROBE], capture_output=True,
                         text=True, check=True).stdout
    assert "isostat.figures.susceptibility'" in out           # figure 3: the start pays
    for later in ("stiffness", "crossover", "rigidity_backbone", "instability", "response"):
        assert f"isostat.figures.{later}'" not in out


class _FakePool:
    """A started pool for :func:`isostat.figures.runner._pipelined`: ``busy`` workers busy."""

    def __init__(self, workers=2):
        import threading

        self.workers, self.busy, self.terminated = workers, 0, False
        self.lock = threading.Lock()
        self.stopped = threading.Event()      # a compute's wait on its blocks ends with it

    @property
    def idle_workers(self):
        with self.lock:
            return max(0, self.workers - self.busy)

    def wait_for_blocks(self, timeout):
        import time

        time.sleep(timeout)

    def terminate(self):
        self.terminated = True
        self.stopped.set()


def test_pipelined_computes_start_the_next_figure_only_while_a_worker_idles():
    """Issue 25 part 7: a figure's compute starts beside the last one once a worker of the pool
    has had no block for a while (at most two at once); the plot stages are handed on in
    compute order, whichever compute ends first."""
    import threading
    import time

    import isostat.figures.runner as rp

    pool = _FakePool()
    events, lock = [], threading.Lock()
    release = {k: threading.Event() for k in range(4)}

    def compute(k, blocks):
        def call():
            with lock:
                events.append(("start", k))
                pool.busy += blocks                    # its blocks keep the workers busy ...
            time.sleep(0.2)
            with lock:
                pool.busy -= blocks                    # ... then its serial stage runs
            release[k].wait(5)
            with lock:
                events.append(("end", k))
            return k
        return call

    stages = []
    starter = threading.Thread(target=lambda: rp._pipelined(
        [compute(0, 2), compute(1, 2), compute(2, 2), compute(3, 2)], pool, stages.append))
    starter.start()
    time.sleep(0.1)
    assert events == [("start", 0)]                    # both workers busy: 1 waits
    time.sleep(0.3)
    assert events == [("start", 0), ("start", 1)]      # 0's serial stage: 1 started beside it
    time.sleep(0.4)
    assert ("start", 2) not in events                  # two in flight already
    release[1].set()                                   # 1 ends before 0: its stage waits for 0's
    time.sleep(0.2)
    assert stages == []
    release[0].set()
    for k in (2, 3):
        release[k].set()
    starter.join(5)
    assert stages == [0, 1, 2, 3] and not pool.terminated


def test_pipelined_computes_stop_the_run_at_the_first_error():
    import isostat.figures.runner as rp

    pool = _FakePool()
    started = []
    gate = pool.stopped

    def fails():
        started.append("fails")
        raise ValueError("figure failed")

    def slow():
        started.append("slow")
        gate.wait(5)
        return "slow"

    with pytest.raises(ValueError, match="figure failed"):
        rp._pipelined([fails, slow, lambda: started.append("never")], pool, lambda stage: None)
    assert started == ["fails"] and not pool.terminated
    # the second of two in flight fails while the first still runs: raised at once, and the
    # pool's workers stopped (the first's waits for its blocks then fail)
    started.clear()
    with pytest.raises(ValueError, match="figure failed"):
        rp._pipelined([slow, fails, lambda: started.append("never")], pool, lambda stage: None)
    assert started == ["slow", "fails"] and pool.terminated
