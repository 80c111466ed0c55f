"""``isostat reproduce``: regenerate the paper's results, compare them with its claims, report.

Each figure is a module of :mod:`isostat.figures` (listed in :func:`figure_modules`,
an explicit registry) with

* ``NUMBER``, ``NAME``, ``TITLE`` and ``PRESETS`` (``quick`` / ``paper`` / ``large``
  and a tiny ``test`` preset: parameter dicts, no engine settings);
* ``compute(params, workdir, log)`` — the *compute* stage: ensemble tasks run
  with :func:`isostat.ensemble.engine.run_ensemble` (each with its own
  ``resume_dir=workdir / "runs" / <key>``), then
  :func:`isostat.figures.data.save_data` writes ``workdir/data.npz`` and
  ``workdir/data.json``;
* ``plot(workdir)`` — the *plot* stage: reads only those files, writes
  ``workdir/figure.png``;
* ``report(workdir)`` — reads the data and returns a
  :class:`isostat.figures.claims.FigureReport` (claim records with computed verdicts
  and a paragraph made from them).

The figures import :mod:`isostat.figures.claims`, :mod:`isostat.figures.data` and
:mod:`isostat.stats`, never this module.

Where the work runs is the runner's business: every figure runs inside one
:func:`isostat.ensemble.engine` (``--workers``, ``--dask``, ``--scheduler``),
which every default-executor ensemble follows.  A figure whose data already
exist for the same parameters is not recomputed; a killed run resumes every
figure's ensembles from their checkpoints under ``workdir/runs/`` (only
``--force`` discards them).  ``reproduce FIG`` updates that figure and keeps
the others already in the output directory.  The report is ``report.md``,
``report.html`` (verdict summary, contents, wide figures linked to their
full-size PNG, images also embedded) and ``report.json`` (every claim record).
"""

from __future__ import annotations

import base64
import html
import importlib
import json
import re
import time
from collections import deque
from collections.abc import Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import isostat
from isostat.ensemble.engine import EnsembleOptions, active_engine, engine
from isostat.ensemble.executors import POOL_START_SECONDS, start_fork_server

# Records and data I/O live below the runner, in modules the figures import too.
from isostat.figures import _style
from isostat.figures import claims as _claims
from isostat.figures._estimate import total
from isostat.figures.data import _json_default, figure_report, jsonable
from isostat.io import DirectoryLock, atomic_write_bytes, check_output_dir, provenance

__all__ = ["PRESETS", "list_figures", "run_reproduce", "estimated_resources", "figure_modules",
           "write_report", "check_report", "ReportContradiction", "paper_figure",
           "verdict_counts", "compare_reports"]

PRESETS = ("quick", "paper", "large")
#: The lock file of an output directory, flock-ed while a run writes there.
OUT_LOCK = ".isostat-reproduce.lock"
#: A tiny preset every figure also defines, for the unit tests (seconds in all).
TEST_PRESET = "test"


class ReportContradiction(RuntimeError):
    """A figure's paragraph contradicts its own table (:func:`isostat.figures.claims.contradictions`)."""


#: The figure modules of :mod:`isostat.figures`, by number, in report order (an explicit,
#: static registry; each module's ``NAME`` is its module name).
FIGURES = {1: "ladder", 2: "model", 3: "susceptibility", 4: "divergence", 5: "distributions",
           6: "overconstraints", 7: "response", 8: "pantographs", 9: "rigidity_backbone",
           10: "stiffness", 11: "instability", 12: "theta_scaling", 13: "crossover",
           14: "three_dimensions"}


#: The order in which a run computes the figures (the report keeps figure order).  With a
#: started pool each figure's plot and report run in a thread of this process while the next
#: figures compute, so what is left after the last compute is the plots still queued and the
#: last figure's own: figure 9 (the longest compute of the quick preset after figure 10, a
#: short plot) goes next to last, so the plots queued before it drain during its compute, and
#: figure 4 (a short compute, the shortest plot) last; everything else in figure order.
#: Quick preset, 2 workers (``benchmarks/bench_reproduce.py --trace``): the last figure's
#: plot was figure 14's, 1.4-2.3 s; figure 4's is 0.3-0.5 s.
COMPUTE_ORDER = (1, 2, 3, 5, 6, 7, 8, 10, 11, 12, 13, 14, 9, 4)


class _FigureModules(Mapping):
    """``{number: module}`` over :data:`FIGURES`, each module imported when first looked up.

    ``reproduce 7`` imports figure 7's module and what it uses, not all fourteen figures
    and their libraries (about a second of start-up on the development machine).
    """

    def __getitem__(self, number):
        name = FIGURES[number]
        mod = importlib.import_module(f"{__package__}.{name}")
        if mod.NUMBER != number or mod.NAME != name:
            raise RuntimeError(f"figure registry: {name} has NUMBER {mod.NUMBER} and NAME "
                               f"{mod.NAME!r}, registered as {number} and {name!r}")
        return mod

    def __contains__(self, number) -> bool:
        # the registry's, not Mapping's (which looks the item up, importing the module: a
        # check of the chosen numbers imported every chosen figure's module)
        return number in FIGURES

    def __iter__(self):
        return iter(FIGURES)

    def __len__(self) -> int:
        return len(FIGURES)


def figure_modules() -> Mapping:
    """The figure modules, by number, in report order (:data:`FIGURES`; a module is imported
    when it is first looked up)."""
    return _FigureModules()


def _chosen_figures(preset: str, figures) -> tuple[dict, list]:
    """``(figure modules, chosen numbers)``; ValueError for an unknown preset or figure."""
    if preset not in PRESETS + (TEST_PRESET,):
        raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}")
    mods = figure_modules()
    chosen = sorted(mods) if not figures else sorted(set(figures))
    unknown = [n for n in chosen if n not in mods]
    if unknown:
        raise ValueError(f"unknown figure number(s) {unknown}; available: {sorted(mods)} "
                         f"(isostat reproduce --list)")
    return mods, chosen


def list_figures() -> list[tuple[int, str, str]]:
    return [(n, m.NAME, m.TITLE) for n, m in figure_modules().items()]


def estimated_resources(preset: str = "quick", figures=None, *, per_figure: bool = False):
    """Memory and one-core seconds of computing the chosen figures (default: all) at
    ``preset``, before any work: the sum of every figure module's
    ``estimated_resources(params)`` (largest memory of one sample, summed seconds; plots and
    reports not counted).  With ``per_figure``, also ``{number: estimate}``.

    The command line announces the time and refuses only on memory (``isostat reproduce``
    is resumable, so a long run is expected, not refused).
    """
    mods, chosen = _chosen_figures(preset, figures)
    each = {n: mods[n].estimated_resources(mods[n].PRESETS[preset]) for n in chosen}
    est = total(each.values())
    return (est, each) if per_figure else est


def run_reproduce(out: str | Path, *, figures=None, preset: str = "quick", force: bool = False,
                  log=None, workers: int | None = None, dask: bool = False,
                  scheduler: str | None = None, scheduler_timeout: float = 10.0,
                  dashboard: bool = False) -> list:
    """Compute, plot and report the chosen figures (default: all) into ``out``.

    Parameters
    ----------
    out : path
        Output directory: ``figNN_<name>/`` per figure, ``report.md``,
        ``report.html``, ``report.json``.
    figures : iterable of int, optional
        Figure numbers (default: all).  The others already in ``out`` stay in
        the report.
    preset : {"quick", "paper", "large"}
        (and ``"test"``, the unit tests' tiny preset).
    force : bool
        Recompute even when a figure's data exist for the same parameters,
        its checkpointed ensemble blocks included.
    log : callable(str), optional
        Progress messages (the CLI prints them to stderr).
    workers : int, optional
        Local worker processes (default: all cores) or Dask ``LocalCluster``
        workers.
    dask : bool
        Run every ensemble on one Dask ``LocalCluster``, started once.
    scheduler : str, optional
        Address of a running Dask scheduler, connected once (excludes ``dask``).
    scheduler_timeout : float
        Seconds to wait for ``scheduler``.
    dashboard : bool
        With ``dask``: serve the private cluster's dashboard on
        http://127.0.0.1:8787 (see :class:`isostat.ensemble.EnsembleOptions`).

    Returns
    -------
    list
        The reports of the figures computed now, in figure order
        (:class:`isostat.figures.claims.FigureReport`; computed in :data:`COMPUTE_ORDER`).

    Raises
    ------
    ValueError
        Bad arguments, before any work.
    ReportContradiction
        A figure's paragraph asserts a verdict its table does not have.
    """
    if dask and scheduler is not None:
        raise ValueError("dask and scheduler are mutually exclusive: --dask starts a local "
                         "Dask cluster, --scheduler ADDR connects to a running one; give one")
    mods, chosen = _chosen_figures(preset, figures)

    out = check_output_dir(out, "reproduce --out")
    executor = "dask" if (dask or scheduler is not None) else "auto"
    options = EnsembleOptions(executor=executor, workers=workers, scheduler=scheduler,
                              scheduler_timeout=scheduler_timeout, dashboard=dashboard)
    out.mkdir(parents=True, exist_ok=True)
    # One run per output directory, as a whole (the checkpoint locks under runs/ guard
    # only the ensembles): a second run is refused at once, naming the holder.
    with DirectoryLock(out, "reproduce --out directory", OUT_LOCK):
        with engine(options) as eng:
            if eng.executor == "auto" and eng.pool is not None and eng.pool.workers > 1:
                start_fork_server()         # its imports run while the figures are estimated
            log = log or (lambda msg: None)
            log(f"ensembles run on: {eng.describe()}")
            # counted lazily, in compute order: the pool starts as soon as the figures counted
            # so far pay for it, and the other figures' modules (about two seconds for all
            # fourteen) are imported while its workers start, not before
            _start_pool_early(eng, preset, (n for n in _compute_order(chosen)
                                            if not _fresh(out, mods[n], preset, force)[0]))
            for n in chosen:
                mods[n]                         # imported now (a module per figure)
            return _run_reproduce(out, mods, chosen, preset=preset, force=force, log=log)


def _start_pool_early(eng, preset: str, chosen) -> None:
    """Start the command's local pool now when the chosen figures' estimated work pays for it.

    The workers then start (importing NumPy and numba) while the first figure's serial
    stages run, and every ensemble and stage of every figure uses them: the pool's
    start-up is paid once, so no ensemble is left in this process for being below the
    break-even of a pool of its own.  ``chosen`` (the figures to compute) may be lazy: it
    is read only until the figures read so far pay for the pool (each figure's module is
    imported to estimate it), so the start of the pool need not wait for the import of
    every chosen figure's module (the whole quick preset: the workers started 2.5 s after
    the runner did, with one core idle meanwhile).  The sum only grows, so the pool starts
    exactly when the whole sum pays for it.
    """
    pool = eng.pool
    if eng.executor != "auto" or pool is None or pool.workers <= 1 or pool.started:
        return
    seconds = 0.0
    for number in chosen:
        seconds += estimated_resources(preset, [number]).seconds
        if seconds > POOL_START_SECONDS * pool.workers:
            pool.start()
            return


def _run_reproduce(out: Path, mods: dict, chosen: list, *, preset: str, force: bool,
                   log) -> list:
    out.mkdir(parents=True, exist_ok=True)
    eng = active_engine()
    overlap = eng is not None and eng.started
    # With a started pool the plot and report of one figure (this process's work) run in a
    # thread while the next figure's ensembles run on the pool; alone, one after another.
    # They only read the figure's saved files, so the numbers are the same either way.
    # A figure's compute stage may also hand the plot thread panels whose data are final
    # (_style.paint_early), painted while the pool computes the rest of the figure.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="isostat-plot") as plotter, \
            _style.plot_thread(plotter if overlap else None):
        pending = []
        if overlap:
            # matplotlib's import (about a second) is paid while the first figure computes
            plotter.submit(_style.pyplot)
        computes = [partial(_compute_figure, out, mods[number], k, len(chosen), preset=preset,
                            force=force, log=log,
                            report_on_pool=overlap and k == len(chosen)
                            and getattr(mods[number], "REPORT_ON_POOL", True))
                    for k, number in enumerate(_compute_order(chosen), 1)]
        try:
            if overlap:
                def plot_stage(stage):
                    for fut in pending:          # a failed plot or report stops the run now
                        if fut.done() and fut.exception() is not None:
                            raise fut.exception()
                    pending.append(plotter.submit(stage))

                pool = eng.pool                  # None with Dask
                if pool is not None and pool.started:
                    _pipelined(computes, pool, plot_stage)
                else:
                    for call in computes:
                        plot_stage(call())
            else:
                for call in computes:
                    pending.append(_done(call()()))
            reports = sorted((fut.result() for fut in pending), key=lambda r: r.number)
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise
    # A partial run updates its figures and keeps the others already in ``out``.
    kept = []
    for number in sorted(set(mods) - set(chosen)):
        workdir = out / f"fig{number:02d}_{FIGURES[number]}"
        if (workdir / "data.npz").exists() and _read_stamp(workdir / "params.json") is not None:
            mod = mods[number]
            try:
                rep = mod.report(workdir)
            except Exception as exc:  # data of another version: say so, keep going
                log(f"figure {number} ({mod.NAME}): existing data not readable ({exc}); "
                    f"left out of the report")
                continue
            check_report(rep)
            kept.append(rep)
    write_report(out, sorted(reports + kept, key=lambda r: r.number), preset)
    return reports


#: Figures whose compute stages run at once, at most (:func:`_pipelined`).
COMPUTES_IN_FLIGHT = 2
#: How long a worker of the pool must have had no block while the last figure started
#: computes, before the next figure's compute starts beside it (s).
IDLE_BEFORE_NEXT_S = 0.05


def _pipelined(computes: list, pool, plot_stage) -> None:
    """Run ``computes`` (each returns its figure's plot-and-report stage, handed to
    ``plot_stage`` in order) on threads of this process, the next one starting while the
    computes in flight leave a worker of ``pool`` without a block.

    A figure's compute stage runs its ensembles on the pool and its serial stages (fits,
    bootstraps, files) here; during those, and while its last blocks finish, workers have
    nothing to do (the quick preset: 1-2 s at several figure changes).  The next figure's
    compute then starts beside it (at most :data:`COMPUTES_IN_FLIGHT` at once) and gives
    them its blocks.  The computes share nothing but the pool, and every ensemble's result
    is independent of where and when its blocks run, so the numbers are those of computing
    the figures one after another.  An error (or Ctrl-C) in one stops the run: the blocks
    not started are cancelled, the pool's workers stopped, and it is raised.
    """
    with ThreadPoolExecutor(max_workers=COMPUTES_IN_FLIGHT,
                            thread_name_prefix="isostat-compute") as threads:
        inflight: deque = deque()

        def raise_failed() -> None:
            for fut in inflight:
                if fut.done() and fut.exception() is not None:
                    raise fut.exception()

        def finish_first() -> None:
            """Wait for the first compute in flight (an error in any is raised at once)."""
            while True:
                raise_failed()
                if inflight[0].done():
                    break
                wait([fut for fut in inflight if not fut.done()], return_when=FIRST_COMPLETED)
            plot_stage(inflight.popleft().result())

        try:
            for call in computes:
                idle_since = None
                while inflight:
                    raise_failed()
                    while inflight and inflight[0].done():
                        finish_first()
                    if not inflight or (len(inflight) < COMPUTES_IN_FLIGHT
                                        and idle_since is not None
                                        and time.perf_counter() - idle_since
                                        >= IDLE_BEFORE_NEXT_S):
                        break
                    if pool.idle_workers > 0:
                        idle_since = idle_since or time.perf_counter()
                    else:
                        idle_since = None
                    pool.wait_for_blocks(IDLE_BEFORE_NEXT_S / 2)
                inflight.append(threads.submit(call))
            while inflight:
                finish_first()
        except BaseException:
            for fut in inflight:
                fut.cancel()
            # the computes still running wait on the pool's blocks: stop the workers so that
            # they end now (their waits fail), rather than after every submitted block
            if any(not fut.done() for fut in inflight):
                pool.terminate()
            raise


def _compute_order(chosen) -> list:
    """``chosen`` in :data:`COMPUTE_ORDER` (numbers it does not list last, in figure order)."""
    rank = {n: k for k, n in enumerate(COMPUTE_ORDER)}
    return sorted(chosen, key=lambda n: (rank.get(n, len(rank)), n))


def _done(value):
    """``value`` as a finished future (the one-after-another path of :func:`_run_reproduce`)."""
    fut = Future()
    fut.set_result(value)
    return fut


def _fresh(out: Path, mod, preset: str, force: bool) -> tuple[bool, dict]:
    """``(data present for these parameters, the stamp they need)`` of one figure in ``out``."""
    workdir = out / f"fig{mod.NUMBER:02d}_{mod.NAME}"
    # The stamp names the package version: data from other code are recomputed.
    want = {"preset": preset, **jsonable(mod.PRESETS[preset]),
            "isostat_version": isostat.__version__}
    fresh = (not force and (workdir / "data.npz").exists()
             and _read_stamp(workdir / "params.json") == want)
    return fresh, want


def _compute_figure(out: Path, mod, k: int, n: int, *, preset: str, force: bool, log,
                    report_on_pool: bool = False):
    """Compute one figure (or find its data) here; return its plot-and-report stage.

    With ``report_on_pool`` (the last figure of a run whose pool is started: nothing is left
    for the pool to compute), the report stage runs on a pool worker while this process
    draws the plot -- unless the figure module sets ``REPORT_ON_POOL = False`` (a report
    that reuses what this process's compute stage memoised, cheaper here after the plot
    than afresh on a worker).
    """
    number = mod.NUMBER
    workdir = out / f"fig{number:02d}_{mod.NAME}"
    workdir.mkdir(exist_ok=True)
    params = mod.PRESETS[preset]
    stamp = workdir / "params.json"
    fresh, want = _fresh(out, mod, preset, force)
    t = time.perf_counter()
    if fresh:
        log(f"[{k}/{n}] figure {number} ({mod.NAME}): data present, not recomputed")
    else:
        if force and (workdir / "runs").exists():
            # --force means the ensembles too, not just the figure's summary.  Without
            # it the checkpoints under runs/ are kept: a killed run resumes them.
            import shutil

            shutil.rmtree(workdir / "runs")
        # The stamp goes first: a run killed during compute must not look finished.
        stamp.unlink(missing_ok=True)
        log(f"[{k}/{n}] figure {number} ({mod.NAME}): computing ({preset})...")
        mod.compute(params, workdir, log=log)
        atomic_write_bytes(stamp, json.dumps(want, default=_json_default).encode())

    def plot_and_report():
        remote = _report_on_pool(mod, workdir) if report_on_pool else None
        mod.plot(workdir)
        rep = remote.result() if remote is not None else mod.report(workdir)
        check_report(rep)
        log(f"[{k}/{n}] figure {number} ({mod.NAME}): done in "
            f"{time.perf_counter() - t:.1f} s")
        return rep

    return plot_and_report


def _report_on_pool(mod, workdir: Path):
    """A future of ``mod.report(workdir)`` on the active engine's started local pool, or
    ``None`` (no such pool).  The report only reads the saved data, so where it runs
    changes nothing in it."""
    eng = active_engine()
    pool = eng.pool if eng is not None else None
    if pool is None or not pool.started or pool.workers <= 1:
        return None
    return pool.executor().submit(figure_report, mod.__name__, str(workdir))


def compare_reports(first: str | Path, second: str | Path) -> tuple[int, int, list[str]]:
    """Diff two runs' ``report.json``: ``(identical numbers, numbers compared, differences)``.

    Every entry of every figure's ``numbers`` is compared exactly (the float's
    ``repr``), and so are the claim rows (claim, measurement, verdict, why) and
    the paragraph; ``differences`` has one line per mismatch (empty when the
    runs agree to the last digit, e.g. 1 worker against a pool of 2).
    """
    a = json.loads((Path(first) / "report.json").read_text())
    b = json.loads((Path(second) / "report.json").read_text())
    same = compared = 0
    diffs: list[str] = []
    for fig in sorted(set(a) | set(b), key=int):
        if fig not in a or fig not in b:
            diffs.append(f"figure {fig}: only in {'the first' if fig in a else 'the second'} run")
            continue
        na, nb = a[fig]["numbers"], b[fig]["numbers"]
        for key in sorted(set(na) | set(nb)):
            compared += 1
            va, vb = na.get(key), nb.get(key)
            if va is not None and vb is not None and repr(float(va)) == repr(float(vb)):
                same += 1
            else:
                diffs.append(f"figure {fig} number {key}: {va!r} != {vb!r}")
        rows = [[(r["claim"], r["measurement"], r["verdict"], r["agreement"]) for r in x[fig]["rows"]]
                for x in (a, b)]
        diffs += [f"figure {fig} row: {x} != {y}" for x, y in zip(*rows) if x != y]
        if len(rows[0]) != len(rows[1]):
            diffs.append(f"figure {fig}: {len(rows[0])} rows != {len(rows[1])} rows")
        if a[fig]["paragraph"] != b[fig]["paragraph"]:
            diffs.append(f"figure {fig}: the paragraphs differ")
    return same, compared, diffs


def check_report(rep) -> None:
    """``ReportContradiction`` when a figure's paragraph contradicts its table.

    A figure's ``report()`` must return a :class:`isostat.figures.claims.FigureReport`
    (``TypeError`` otherwise).
    """
    if not isinstance(rep, _claims.FigureReport):
        raise TypeError(f"a figure's report() returns isostat.figures.claims.FigureReport, got "
                        f"{type(rep).__name__}")
    bad = _claims.contradictions(rep)
    if bad:
        raise ReportContradiction(
            f"figure {rep.number}: the paragraph contradicts the table "
            f"({len(bad)} sentence(s)); no report written:\n  " + "\n  ".join(bad))


def _read_stamp(stamp: Path) -> dict | None:
    """A figure's ``params.json``, or None when missing or unreadable (then recomputed)."""
    try:
        value = json.loads(stamp.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return value if isinstance(value, dict) else None


# --------------------------------------------------------------------------- the report


@dataclass(frozen=True)
class _Row:
    """One table row: a claim record flattened to text."""

    claim_id: str
    kind: str               # one of claims.KINDS
    paper: str
    measurement: str
    verdict: str            # one of claims.VERDICTS
    why: str                # reason and rule
    samples: str            # realisation counts behind the numbers ("—" when none stated)


def _rows(rep) -> list[_Row]:
    return [_Row(c.claim_id, c.kind, c.paper, c.measurement, c.verdict,
                 f"{c.reason} (rule: {c.rule})",
                 ", ".join(str(n) for n in c.samples) or "—") for c in rep.claims]


def paper_figure(number: int) -> str:
    """Which figure of the paper figure ``number`` reproduces, in words (its module's
    ``PAPER_FIGURE``: e.g. "Fig. 8", "no figure of the paper (§4.2 text)", "beyond the
    paper")."""
    return str(getattr(figure_modules()[number], "PAPER_FIGURE", "—"))


def verdict_counts(reports) -> dict:
    """``{kind: {verdict: rows}}`` over every claim of ``reports`` (kinds and verdicts in
    their fixed order, zero counts kept)."""
    counts = {k: {v: 0 for v in _claims.VERDICTS} for k in _claims.KINDS}
    for rep in reports:
        for c in rep.claims:
            counts[c.kind][c.verdict] += 1
    return counts


def _counts_lines(reports) -> list[str]:
    """The summary's counts: paper claims first, then the other kinds of row."""
    counts = verdict_counts(reports)
    out = []
    for kind in _claims.KINDS:
        total = sum(counts[kind].values())
        if not total:
            continue
        split = ", ".join(f"{v} {n}" for v, n in counts[kind].items() if n)
        label = {"paper claim": "Paper claims", "method check": "Method checks",
                 "literature check": "Literature checks", "our check": "Our own checks"}[kind]
        out.append(f"{label}: {total} rows ({split}).")
    return out


def _samples_line(rep) -> str:
    samples = rep.samples
    return "; ".join(f"{k}: {v}" for k, v in samples.items())


def _fmt_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


_VERDICT_COLOURS = {"yes": "#c8e6c9", "partly": "#fff3b0", "inconclusive": "#bbdefb",
                    "no": "#ffcdd2", "not comparable": "#e0e0e0", "": "#ffffff"}

#: What the verdicts and the kinds of row mean, printed above the summary.
_LEGEND = ("Verdicts: *yes* — the numbers support the claim beyond the rule's threshold; "
           "*partly* — it holds at some of the measured cases (heights, curves, sizes) and is "
           "undecided at the others, or only within a stated systematic error; *inconclusive* "
           "— the errors admit both the claim and its negation; *no* — the numbers contradict "
           "it; *not comparable* — the claim lies outside what was measured (the reason says "
           "why). Rows: *paper claim* — a statement of Moukarzel (1998); *method check* — a "
           "check of our computation (solver accuracy, exactness); *literature check* — "
           "against another paper; *our check* — a test of our own that the paper does not "
           "make.")


def _anchor(number: int) -> str:
    return f"fig{number:02d}"


def write_report(out: Path, reports: list, preset: str) -> None:
    """``report.md``, ``report.html`` and ``report.json`` for ``reports`` (in order)."""
    prov = provenance()
    info = []
    for rep in reports:
        name = FIGURES[rep.number]
        rel = f"fig{rep.number:02d}_{name}/figure.png"
        stamp = _read_stamp(out / f"fig{rep.number:02d}_{name}" / "params.json") or {}
        info.append((rep, rel, _rows(rep), stamp.get("preset", preset)))
    atomic_write_bytes(out / "report.md", _markdown(info, preset, prov).encode())
    atomic_write_bytes(out / "report.html", _html(out, info, preset, prov).encode())
    summary = {}
    for rep, rel, rows, fig_preset in info:
        entry = {"title": rep.title, "paper_figure": paper_figure(rep.number),
                 "preset": fig_preset, "figure": rel,
                 "numbers": rep.numbers, "samples": dict(rep.samples),
                 "paragraph": rep.paragraph,
                 "rows": [{"kind": r.kind, "claim": r.paper, "measurement": r.measurement,
                           "agreement": f"{r.verdict}: {r.why}", "verdict": r.verdict,
                           "samples": r.samples} for r in rows]}
        d = rep.to_dict()
        entry["claims"] = d["claims"]
        entry["sentences"] = d["sentences"]
        summary[rep.number] = entry
    atomic_write_bytes(out / "report.json",
                       json.dumps(summary, indent=1, default=_json_default).encode())


def _markdown(info, preset, prov) -> str:
    md = ["# isostat — reproduction of Moukarzel (1998)", "",
          f"Preset `{preset}`; isostat {prov['isostat_version']} (git {prov['git_revision']}), "
          f"{prov['time_utc']}, {prov['cpus']} CPUs.", "",
          "Each figure: the picture (linked to its full-size PNG), a table *row | claim | our "
          "measurement | realisations | verdict | why*, and an interpretation. Uncertainties "
          "are one standard error unless stated; verdicts are computed from the numbers by the "
          "rule stated in each row.", "", _LEGEND, "", "## Verdicts", ""]
    md += _counts_lines([rep for rep, _, _, _ in info])
    md += ["", "| figure | paper's figure | row | claim | verdict |", "|---|---|---|---|---|"]
    for rep, _, rows, _ in info:
        for r in rows:
            md.append(f"| [{rep.number}](#{_anchor(rep.number)}) | "
                      f"{_fmt_cell(paper_figure(rep.number))} | {r.kind} | {_fmt_cell(r.paper)} | "
                      f"**{r.verdict or '—'}** |")
    md += ["", "## Contents", ""]
    md += [f"{k}. [Figure {rep.number}: {rep.title}](#{_anchor(rep.number)})"
           for k, (rep, _, _, _) in enumerate(info, 1)]
    md.append("")
    for rep, rel, rows, fig_preset in info:
        md += [f'<a id="{_anchor(rep.number)}"></a>', "",
               f"## Figure {rep.number}: {rep.title}", "",
               f"Paper's figure: {paper_figure(rep.number)}.", "",
               f"[![{rep.title}]({rel})]({rel})", "", f"Preset `{fig_preset}`."
               + (f" Samples: {_samples_line(rep)}." if _samples_line(rep) else ""), ""]
        md += ["| row | claim | our measurement | realisations | verdict | why |",
               "|---|---|---|---|---|---|"]
        md += [f"| {r.kind} | {_fmt_cell(r.paper)} | {_fmt_cell(r.measurement)} | {r.samples} | "
               f"**{r.verdict}** | {_fmt_cell(r.why)} |" for r in rows]
        md += ["", rep.paragraph, ""]
    return "\n".join(md)


_CSS = ("body{font-family:sans-serif;margin:0 auto;padding:1em 2em;max-width:none;"
        "line-height:1.4}"
        ".text,p,table,ol,h1,h2{max-width:72em}"
        "figure{margin:1em 0}figure img{display:block;width:auto;max-width:100%;height:auto;"
        "border:1px solid #ddd}"
        "figcaption{font-size:90%;color:#444}"
        "table{border-collapse:collapse;margin:1em 0}"
        "td,th{border:1px solid #999;padding:.3em .6em;vertical-align:top;text-align:left}"
        "th{background:#eee}td.v{font-weight:bold;white-space:nowrap}"
        "td[rowspan]{white-space:nowrap}"
        "td.why{font-size:88%;color:#333}")


def _legend_html() -> str:
    return re.sub(r"\*([^*]+)\*", r"<em>\1</em>", html.escape(_LEGEND))


def _html(out: Path, info, preset, prov) -> str:
    esc = html.escape
    summary = []
    for rep, _, rows, _ in info:
        for k, r in enumerate(rows):
            fig = (f"<td rowspan='{len(rows)}'><a href='#{_anchor(rep.number)}'>Figure "
                   f"{rep.number}</a></td><td rowspan='{len(rows)}'>"
                   f"{esc(paper_figure(rep.number))}</td>" if k == 0 else "")
            target = f"{_anchor(rep.number)}-{r.claim_id}"
            summary.append(f"<tr>{fig}<td>{esc(r.kind)}</td>"
                           f"<td><a href='#{esc(target)}'>{esc(r.paper)}</a>"
                           f"</td><td class='v' style='background:"
                           f"{_VERDICT_COLOURS.get(r.verdict, '#fff')}'>"
                           f"{esc(r.verdict or '—')}</td></tr>")
    contents = "".join(f"<li><a href='#{_anchor(rep.number)}'>Figure {rep.number}: "
                       f"{esc(rep.title)}</a></li>" for rep, _, _, _ in info)
    body = []
    for rep, rel, rows, fig_preset in info:
        png = out / rel
        img = base64.b64encode(png.read_bytes()).decode() if png.exists() else ""
        head = ("<tr><th>row</th><th>claim</th><th>our measurement</th><th>realisations</th>"
                "<th>verdict</th><th>why</th></tr>")
        trs = "".join(f"<tr id='{_anchor(rep.number)}-{esc(r.claim_id)}'>"
                      f"<td>{esc(r.kind)}</td>"
                      f"<td>{esc(r.paper)}</td><td>{esc(r.measurement)}</td>"
                      f"<td>{esc(r.samples)}</td><td class='v' style='background:"
                      f"{_VERDICT_COLOURS.get(r.verdict, '#fff')}'>{esc(r.verdict)}</td>"
                      f"<td class='why'>{esc(r.why)}</td></tr>" for r in rows)
        samples = _samples_line(rep)
        body.append(
            f"<section id='{_anchor(rep.number)}'><h2>Figure {rep.number}: {esc(rep.title)}</h2>"
            f"<p>Paper's figure: {esc(paper_figure(rep.number))}.</p><figure><a href='{esc(rel)}' title='open the full-size PNG'>"
            f"<img alt='{esc(rep.title)}' src='data:image/png;base64,{img}'></a>"
            f"<figcaption>Click the figure for the full-size PNG (<code>{esc(rel)}</code>). "
            f"Preset <code>{esc(str(fig_preset))}</code>."
            + (f" Samples: {esc(samples)}." if samples else "") + "</figcaption></figure>"
            f"<table>{head}{trs}</table><p>{esc(rep.paragraph)}</p>"
            f"<p><a href='#top'>back to the verdicts</a></p></section>")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>isostat reproduction"
            f"</title><style>{_CSS}</style></head><body id='top'>"
            f"<h1>isostat — reproduction of Moukarzel (1998)</h1><p>Preset <code>{esc(preset)}"
            f"</code>; isostat {esc(str(prov['isostat_version']))} (git "
            f"{esc(str(prov['git_revision']))}), {esc(prov['time_utc'])}, {prov['cpus']} CPUs. "
            "Verdicts are computed from the numbers by the rule stated in each row; "
            "uncertainties are one standard error unless stated.</p>"
            f"<p>{_legend_html()}</p>"
            "<h2>Verdicts</h2>"
            + "".join(f"<p>{esc(line)}</p>" for line in _counts_lines([i[0] for i in info]))
            + "<table><tr><th>figure</th><th>paper's figure</th><th>row</th><th>claim</th>"
            f"<th>verdict</th></tr>{''.join(summary)}</table><h2>Contents</h2><ol>{contents}</ol>"
            + "".join(body) + "</body></html>")
