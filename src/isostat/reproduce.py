"""``isostat reproduce``: regenerate the paper's results, compare them with its claims, report.

Each figure is a module of :mod:`isostat.figures` with

* ``NUMBER``, ``NAME``, ``TITLE`` and ``PRESETS`` (``quick`` / ``paper`` / ``large``
  parameter dicts);
* ``compute(params, workdir, progress)`` — the *compute* stage: writes
  ``workdir/data.npz`` and ``workdir/data.json`` (nothing else);
* ``plot(workdir)`` — the *plot* stage: reads only those files, writes
  ``workdir/figure.png``;
* ``report(workdir)`` — reads the data and returns a :class:`FigureReport`:
  rows "paper's claim | our measurement | agreement" and a paragraph.

A figure whose data already exist for the same parameters is not recomputed
(resume); long ensembles inside a compute stage checkpoint under
``workdir/runs/``.  The report is ``report.md`` and a self-contained
``report.html`` (images embedded).
"""

from __future__ import annotations

import base64
import html
import importlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# Records and data I/O live below the runner, in modules the figures import too.
from isostat.claims import fmt_pm  # noqa: F401  (re-exported for figures not yet converted)
from isostat.figure_data import _json_default, load_data, save_data  # noqa: F401

__all__ = ["FIGURES", "PRESETS", "FigureReport", "ClaimRow", "list_figures", "run_reproduce",
           "load_data", "save_data"]

PRESETS = ("quick", "paper", "large")
#: A tiny preset every figure also defines, for the unit tests (seconds in all).
TEST_PRESET = "test"

#: Figure modules in report order (number -> module name under isostat.figures).
FIGURES = {
    1: "ladder",
    2: "model",
    3: "susceptibility",
    4: "divergence",
    5: "distributions",
    6: "overconstraints",
    7: "response",
    8: "pantographs",
    9: "rigidity_backbone",
    10: "stiffness",
    11: "instability",
}


@dataclass(frozen=True)
class ClaimRow:
    """One row of a figure's comparison table."""

    claim: str
    measurement: str
    agreement: str          # "yes", "no", "partly", "n/a" — with a short reason


@dataclass(frozen=True)
class FigureReport:
    number: int
    title: str
    rows: list
    paragraph: str
    numbers: dict = field(default_factory=dict)     # every measured number (all finite)


def _module(number: int):
    return importlib.import_module(f"isostat.figures.{FIGURES[number]}")


def available_figures() -> dict[int, object]:
    """The figure modules present in this installation."""
    out = {}
    for number, name in FIGURES.items():
        try:
            out[number] = _module(number)
        except ModuleNotFoundError as exc:
            if exc.name != f"isostat.figures.{name}":
                raise
    return out


def list_figures() -> list[tuple[int, str, str]]:
    return [(n, m.NAME, m.TITLE) for n, m in available_figures().items()]


def run_reproduce(out: str | Path, *, figures=None, preset: str = "quick", force: bool = False,
                  log=None, workers: int | None = None) -> list[FigureReport]:
    """Compute, plot and report the chosen figures (default: all available) into ``out``.

    Every figure's ensembles share one local process pool of ``workers``
    processes (default: all cores), started only when some ensemble's work is
    worth it (:class:`isostat.ensemble.WorkerPool`).
    """
    from isostat.ensemble import WorkerPool

    with WorkerPool(workers):
        return _run_reproduce(out, figures=figures, preset=preset, force=force, log=log)


def _run_reproduce(out: str | Path, *, figures=None, preset: str = "quick", force: bool = False,
                   log=None) -> list[FigureReport]:
    """Compute, plot and report the chosen figures (default: all available) into ``out``.

    Parameters
    ----------
    out : path
        Output directory: ``figNN_<name>/`` per figure, ``report.md``, ``report.html``.
    figures : iterable of int, optional
    preset : {"quick", "paper", "large"}
    force : bool
        Recompute even when a figure's data exist for the same parameters.
    log : callable(str), optional
        Progress messages (the CLI prints them to stderr).
    """
    if preset not in PRESETS + (TEST_PRESET,):
        raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}")
    mods = available_figures()
    chosen = sorted(mods) if not figures else sorted(set(figures))
    unknown = [n for n in chosen if n not in mods]
    if unknown:
        raise ValueError(f"unknown figure number(s) {unknown}; available: {sorted(mods)} "
                         f"(isostat reproduce --list)")
    from isostat import __version__
    from isostat.io import atomic_write_bytes, check_output_dir

    out = check_output_dir(out, "reproduce --out")
    out.mkdir(parents=True, exist_ok=True)
    log = log or (lambda msg: None)
    reports = []
    for k, number in enumerate(chosen, 1):
        mod = mods[number]
        workdir = out / f"fig{number:02d}_{mod.NAME}"
        workdir.mkdir(exist_ok=True)
        params = mod.PRESETS[preset]
        stamp = workdir / "params.json"
        # The stamp names the package version: data from other code are recomputed.
        want = {"preset": preset, **_jsonable(params), "isostat_version": __version__}
        fresh = not force and (workdir / "data.npz").exists() and _read_stamp(stamp) == want
        t = time.perf_counter()
        if fresh:
            log(f"[{k}/{len(chosen)}] figure {number} ({mod.NAME}): data present, not recomputed")
        else:
            if force and (workdir / "runs").exists():
                # --force means the ensembles too, not just the figure's summary.
                import shutil

                shutil.rmtree(workdir / "runs")
            log(f"[{k}/{len(chosen)}] figure {number} ({mod.NAME}): computing ({preset})...")
            mod.compute(params, workdir, log=log)
            atomic_write_bytes(stamp, json.dumps(want, default=_json_default).encode())
        mod.plot(workdir)
        rep = mod.report(workdir)
        reports.append(rep)
        log(f"[{k}/{len(chosen)}] figure {number} ({mod.NAME}): done in "
            f"{time.perf_counter() - t:.1f} s")
    # A partial run updates its figures and keeps the others already in ``out``.
    kept = []
    for number in sorted(set(mods) - set(chosen)):
        mod = mods[number]
        workdir = out / f"fig{number:02d}_{mod.NAME}"
        if (workdir / "data.npz").exists() and _read_stamp(workdir / "params.json") is not None:
            try:
                kept.append(mod.report(workdir))
            except Exception as exc:  # data of another version: say so, keep going
                log(f"figure {number} ({mod.NAME}): existing data not readable ({exc}); "
                    f"left out of the report")
    write_report(out, sorted(reports + kept, key=lambda r: r.number), preset)
    return reports


def _jsonable(obj):
    return json.loads(json.dumps(obj, default=_json_default))


def _read_stamp(stamp: Path) -> dict | None:
    """A figure's ``params.json``, or None when missing or unreadable (then recomputed)."""
    try:
        value = json.loads(stamp.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return value if isinstance(value, dict) else None


def _fmt_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(out: Path, reports: list[FigureReport], preset: str) -> None:
    """``report.md`` and a self-contained ``report.html`` (PNG embedded as base64)."""
    from isostat.io import provenance

    prov = provenance()
    md = ["# isostat — reproduction of Moukarzel (1998)", "",
          f"Preset `{preset}`; isostat {prov['isostat_version']} (git {prov['git_revision']}), "
          f"{prov['time_utc']}, {prov['cpus']} CPUs.", "",
          "Each figure: the picture, a table *paper's claim | our measurement | agreement*, "
          "and an interpretation. Uncertainties are one standard error unless stated.", ""]
    body = []
    for rep in reports:
        mod = _module(rep.number)
        rel = f"fig{rep.number:02d}_{mod.NAME}/figure.png"
        md += [f"## Figure {rep.number}: {rep.title}", "", f"![{rep.title}]({rel})", "",
               "| paper's claim | our measurement | agreement |", "|---|---|---|"]
        md += [f"| {_fmt_cell(r.claim)} | {_fmt_cell(r.measurement)} | {_fmt_cell(r.agreement)} |"
               for r in rep.rows]
        md += ["", rep.paragraph, ""]
        png = out / rel
        img = base64.b64encode(png.read_bytes()).decode() if png.exists() else ""
        rows = "".join(f"<tr><td>{html.escape(r.claim)}</td><td>{html.escape(r.measurement)}"
                       f"</td><td>{html.escape(r.agreement)}</td></tr>" for r in rep.rows)
        body.append(f"<h2>Figure {rep.number}: {html.escape(rep.title)}</h2>"
                    f"<img alt='{html.escape(rep.title)}' src='data:image/png;base64,{img}'>"
                    f"<table><tr><th>paper's claim</th><th>our measurement</th>"
                    f"<th>agreement</th></tr>{rows}</table><p>{html.escape(rep.paragraph)}</p>")
    from isostat.io import atomic_write_bytes

    atomic_write_bytes(out / "report.md", "\n".join(md).encode())
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>isostat reproduction"
            "</title><style>body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}"
            "img{max-width:100%}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #999;padding:.3em .6em;vertical-align:top}"
            "th{background:#eee}</style></head><body>"
            f"<h1>isostat — reproduction of Moukarzel (1998)</h1><p>Preset <code>{preset}"
            f"</code>; isostat {html.escape(str(prov['isostat_version']))} (git "
            f"{html.escape(str(prov['git_revision']))}), {html.escape(prov['time_utc'])}.</p>"
            + "".join(body) + "</body></html>")
    atomic_write_bytes(out / "report.html", page.encode())
    summary = {rep.number: {"title": rep.title, "numbers": rep.numbers,
                            "rows": [r.__dict__ for r in rep.rows]} for rep in reports}
    atomic_write_bytes(out / "report.json",
                       json.dumps(summary, indent=1, default=_json_default).encode())
