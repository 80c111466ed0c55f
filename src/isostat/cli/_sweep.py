"""Parameter sweeps and CSV output for every sub-command (standard library only).

A sub-command makes a parameter sweepable by giving its option the type
:func:`isostat.cli._common.sweep_of`: ``--ov 0,0.01,0.02 --height 12,24,50``
then parses to lists.  :func:`dispatch` (called by ``main``) expands the lists
into their Cartesian grid and runs every point through the command's own
``run`` (with ``--json``, its stdout captured), so a point of a sweep is, by
construction, the same computation as the single run with those values: the
records are equal bit for bit (only timings differ).  A one-point grid is a
plain run.

* Ensemble commands (those with ``--workers``) run their points in turn
  inside one ``with isostat.ensemble.engine(options)``, so every point's samples
  share one process pool (started only if the work is worth it);
  ``--dask``/``--scheduler`` send every point to one cluster (one
  ``LocalCluster`` for the sweep, or one scheduler connection).  With
  ``--resume DIR`` point ``k`` checkpoints in ``DIR/<axis>=<value>,...`` (one
  resume directory for the study).
* Other commands (ladder, percolation, packing) become one ensemble whose
  samples are the points (:class:`PointsTask`), run by
  :func:`isostat.ensemble.engine.run_ensemble`: in this process, or on one local
  pool when the first point's time says the rest is worth it.
* Output: a table (axes + the command's headline columns), ``--json`` one
  document (``{"sweep": ..., "points": [record, ...]}``, see
  ``docs/cli-json.md``), or ``--csv`` (one row per point, or per point and
  height / probability for commands whose record holds a list of rows).
"""

from __future__ import annotations

import argparse
import copy
import csv
import io
import itertools
import json
import sys
from contextlib import redirect_stdout
from dataclasses import dataclass, field

from isostat import _progress, ensemble
from isostat.cli._common import (SCHEMA_VERSION, SweepValues, check_plot_path, check_size,
                                 current_context, ensemble_options, envelope, progress_wanted,
                                 run_context, say)

#: Columns of the sweep table per command (the axes come first).  A command
#: not listed shows every scalar field.
HEADLINE = {
    "susceptibility": ("log10_Dy_mean", "log10_Dy_mean_err", "log10_Dy_median", "zero_fraction",
                       "untrusted_samples"),
    "distribution": ("h", "zero_weight", "theta", "theta_err", "log10_cutoff",
                     "log10_cutoff_err"),
    "ladder": ("decay_length_mean", "decay_length_mean_uncertainty", "decay_length_typical",
               "decay_length_typical_uncertainty", "mean_field_decay_length"),
    "percolation": ("p", "spanning_probability", "spanning_probability_error", "mean_fraction",
                    "pc_estimate", "pc_error", "spanning_probability_at_reference"),
    "packing": ("contacts", "maxwell_count", "excess_contacts", "rattlers", "converged"),
    "instability": ("critical_overload_median", "critical_overload_mean_log10",
                    "critical_overload_none_fraction", "rearranged_fraction",
                    "rearranged_sites_mean"),
}

ENVELOPE_KEYS = ("schema_version", "command", "warnings", "null_reasons")


def sweep_axes(args: argparse.Namespace) -> dict[str, list]:
    """The sweepable options of ``args`` and their values, in the parser's order."""
    return {k: list(v) for k, v in vars(args).items() if isinstance(v, SweepValues)}


def grid(axes: dict[str, list]) -> list[dict]:
    """Cartesian product of the axes, the last axis varying fastest."""
    names = list(axes)
    return [dict(zip(names, values)) for values in itertools.product(*axes.values())]


def label(point: dict) -> str:
    """``ov=0.01,height=24``: a point's name (its resume sub-directory)."""
    return ",".join(f"{k}={v}" for k, v in point.items())


def dispatch(args: argparse.Namespace) -> int:
    """Run the parsed command: a plain run, a CSV run, or a sweep over its comma lists."""
    axes = sweep_axes(args)
    points = grid(axes)
    want_csv = bool(getattr(args, "csv", False))
    plot_to = getattr(args, "plot", None)
    check_plot_path(plot_to)            # a bad suffix or path is refused before any work
    draw = getattr(args, "plot_records", None)
    if len(points) == 1 and not want_csv:
        for key, value in points[0].items():
            setattr(args, key, value)
        check_resources(args, [{}])
        return int(args.func(args) or 0)
    if plot_to is not None and draw is None and len(points) > 1:
        raise ValueError(f"--plot draws one {args.command} run; give single values, not lists "
                         "(or plot each point separately)")
    if len(points) > 1 and getattr(args, "save", None):
        raise ValueError("--save writes one run's arrays; give single values, not lists, or "
                         "save each point separately")
    multi = {k: v for k, v in axes.items() if len(v) > 1}
    check = getattr(args, "check", None)
    if check is not None and len(points) > 1:     # bad input is refused before any work
        for point in points:
            ns = copy.copy(args)
            for key, value in point.items():
                setattr(ns, key, value)
            check(ns)
    check_resources(args, points)
    records, rc = _run_points(args, points, multi)
    if plot_to is not None:
        draw(records, plot_to)
    if want_csv:
        write_csv(records, sys.stdout)
    elif getattr(args, "json", False):
        print(json.dumps(sweep_document(args.command, multi, records)))
    else:
        print_table(args.command, multi, records)
    return rc


def check_resources(args: argparse.Namespace, points: list[dict]) -> None:
    """The size policy (:func:`isostat.cli._common.check_size`) over every point, before any
    runs: memory the largest point's, time the sum.  A command opts in by setting the parser
    default ``estimate`` to a function of the namespace returning ``(ResourceEstimate, what,
    parameter)`` (or ``None`` where the namespace is not valid: its run then says why)."""
    estimate = getattr(args, "estimate", None)
    if estimate is None:
        return
    total, what, parameter = None, None, None
    for point in points:
        ns = copy.copy(args)
        for key, value in point.items():
            setattr(ns, key, value)
        got = estimate(ns)
        if got is None:
            continue
        est, what_k, parameter = got
        if total is None:
            total, what = est, what_k
        else:
            total = total + est
    if total is None:
        return
    if len(points) > 1:
        what = f"the sweep of {len(points)} points ({args.command})"
    check_size(total, what, parameter, args)


def _run_points(args, points, multi) -> tuple[list[dict], int]:
    if not hasattr(args, "workers"):
        return _run_points_as_ensemble(args, points, multi)
    # One engine for the whole sweep: every point's options are the sweep's (the
    # execution flags are not sweepable), so every point runs on the engine's one
    # local pool (started on first use), LocalCluster or scheduler connection.
    records, rc = [], 0
    with ensemble.engine.engine(ensemble_options(args)), \
            _progress.Progress(len(points), "points", label="sweep",
                               weights=_point_weights(args, points),
                               enabled=progress_wanted()) as bar:
        for point in points:
            tag = label({k: point[k] for k in multi})
            bar.note = tag
            rec, code = run_point(args, point, tag=tag)
            records.append(rec)
            rc = max(rc, code)
            bar.update()
    return records, rc


def _point_weights(args, points) -> list | None:
    """Each point's estimated seconds (the command's ``estimate``), so that the sweep's ETA
    weighs a 50-row point above a 12-row one; None where a point has no estimate."""
    estimate = getattr(args, "estimate", None)
    if estimate is None:
        return None
    out = []
    for point in points:
        ns = copy.copy(args)
        for key, value in point.items():
            setattr(ns, key, value)
        got = estimate(ns)
        if got is None or not got[0].seconds > 0:
            return None
        out.append(float(got[0].seconds))
    return out


def _run_points_as_ensemble(args, points, multi) -> tuple[list[dict], int]:
    """Commands without their own ensemble (ladder, percolation, packing): the points are
    the samples of one :class:`PointsTask`, run by :func:`isostat.ensemble.engine.run_ensemble`
    in this process or on one local pool, whichever its work estimate favours."""
    base = {k: v for k, v in vars(args).items()
            if not callable(v) and not isinstance(v, SweepValues)}
    if getattr(args, "plot_records", None) is not None:
        base["plot"] = None             # the sweep is drawn as a whole (dispatch)
    task = PointsTask(args.command, tuple(json.dumps({**base, **p}) for p in points))
    result = ensemble.run_ensemble(task, len(points), 0,
                                   options=ensemble.EnsembleOptions(block_size=1,
                                                                    progress=progress_wanted()))
    records, rc = [], 0
    outer = current_context()
    for point, text, code in zip(points, result.data["record"], result.data["status"]):
        rec = json.loads(str(text))
        tag = label({k: point[k] for k in multi})
        for w in rec.get("warnings", []):
            say(f"isostat {args.command} [{tag}]: warning: {w['message']}")
            outer.warnings.append({**w, "point": tag})
        records.append(rec)
        rc = max(rc, int(code))
    return records, rc


@dataclass(frozen=True)
class PointsTask:
    """Ensemble task whose sample ``k`` is grid point ``k`` of a sweep (seed unused: each
    point carries its own ``--seed``).

    ``points`` holds each point's full option namespace as JSON.  Per-sample fields:
    ``record`` (the point's JSON document) and ``status`` (its exit status).
    """

    command: str
    points: tuple
    name: str = field(default="cli-sweep", init=False)

    per_sample = ("record", "status")
    summed = ()

    def params(self) -> dict:
        return {"command": self.command, "points": list(self.points)}

    def sample(self, seed) -> dict:
        import importlib

        if not _progress.configured():           # a pool worker: the main process reports
            _progress.configure(display=False)
        k = int(seed.spawn_key[-1])              # sample index = point index (sample_seed)
        ns = argparse.Namespace(**json.loads(self.points[k]))
        module = importlib.import_module(f"isostat.cli.{self.command}")
        ns.func = module.run
        rec, code = run_point(ns, {}, echo=False)
        return {"record": json.dumps(rec), "status": code}


def run_point(args: argparse.Namespace, point: dict, *, tag: str = "",
              echo: bool = True) -> tuple[dict, int]:
    """Run one grid point with ``--json`` and return its parsed record and exit status.

    ``echo``: print the point's warnings on stderr (naming the point) and add them to the
    enclosing run's warnings.
    """
    ns = copy.copy(args)
    for key, value in point.items():
        setattr(ns, key, value)
    ns.json, ns.csv = True, False
    if hasattr(ns, "quiet"):
        ns.quiet = True
    if getattr(args, "plot_records", None) is not None:
        ns.plot = None                  # the sweep is drawn as a whole (dispatch); a command
        #                                 without a sweep plot draws its one point itself
    if getattr(args, "resume", None) and tag:
        import os

        ns.resume = os.path.join(args.resume, tag)
    buf = io.StringIO()
    outer = current_context()
    # the point's warnings are echoed (and logged) below, naming the point
    with run_context(args.command, echo=False, log=False) as ctx, redirect_stdout(buf):
        code = int(ns.func(ns) or 0)
    for w in ctx.warnings if echo else ():   # echo on stderr, naming the point
        where = f" [{tag}]" if tag else ""
        say(f"isostat {args.command}{where}: warning: {w['message']}")
        outer.warnings.append({**w, "point": tag} if tag else w)
    lines = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
    if not lines:
        raise RuntimeError(f"isostat {args.command} printed no JSON record")
    return json.loads(lines[-1]), code


def sweep_document(command: str, axes: dict, records: list[dict]) -> dict:
    """One JSON document for a sweep (``docs/cli-json.md``, schema ``sweep``)."""
    doc = {"sweep": {"axes": axes, "points": len(records)}, "points": records}
    out = envelope(doc, command)
    out["schema_version"] = SCHEMA_VERSION
    return out


def flat_rows(record: dict) -> list[dict]:
    """A record as flat rows: scalars, ``name[i]`` for short lists, ``a.b`` for objects;
    a list of objects (``heights``, ``results``) gives one row per item."""
    base: dict = {}
    nested: list[tuple[str, list]] = []
    for key, value in record.items():
        if key in ENVELOPE_KEYS:
            continue
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            nested.append((key, value))
        else:
            _flatten_into(base, key, value)
    if not nested:
        return [base]
    key, items = nested[0]
    rows = []
    for item in items:
        row = dict(base)
        for k, v in item.items():
            _flatten_into(row, k if k not in base else f"{key}.{k}", v)
        rows.append(row)
    return rows


def _flatten_into(row: dict, key: str, value) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten_into(row, f"{key}.{k}", v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flatten_into(row, f"{key}[{i}]", v)
    else:
        row[key] = value


def write_csv(records: list[dict], stream) -> None:
    """CSV of the records' flat rows (header = union of the columns, in order; empty = null)."""
    rows = [row for rec in records for row in flat_rows(rec)]
    columns: list[str] = []
    for row in rows:
        columns += [c for c in row if c not in columns]
    writer = csv.DictWriter(stream, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: ("" if row.get(c) is None else row.get(c)) for c in columns})


def print_table(command: str, axes: dict, records: list[dict]) -> None:
    """Aligned text table: the swept axes, then the command's headline columns."""
    rows = []
    for rec in records:
        for row in flat_rows(rec):
            rows.append(row)
    wanted = [c for c in HEADLINE.get(command, ()) if any(c in r for r in rows)]
    if not wanted:      # a command (or mode) without headline columns: its numeric scalars
        wanted = [c for c in rows[0] if c not in axes and "[" not in c
                  and isinstance(rows[0][c], (int, float)) and not isinstance(rows[0][c], bool)]
    columns = list(axes) + [c for c in wanted if c not in axes]
    cells = [[_cell(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    print("  ".join(c.rjust(w) for c, w in zip(columns, widths)))
    for row in cells:
        print("  ".join(v.rjust(w) for v, w in zip(row, widths)))


def _cell(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
