"""A figure's data on disk: ``data.npz`` (arrays) and ``data.json`` (parameters, scalars).

The compute stage of a figure writes them with :func:`save_data`; its plot and
report stages read them back with :func:`load_data`, and nothing else — so a
figure can be re-plotted and re-judged without recomputing.  Both the figure
modules and the runner (:mod:`isostat.figures.runner`) import this module; the
figures never import the runner.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib
import json
import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from isostat.io import atomic_write_bytes, provenance

__all__ = ["save_data", "load_data", "figure_report", "memoised_on_data", "data_digest",
           "jsonable"]


def save_data(workdir: Path, arrays: dict, meta: dict) -> None:
    """Write a compute stage's output: ``data.npz`` (arrays) and ``data.json`` (scalars)."""
    import io as _io

    buf = _io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(workdir / "data.npz", buf.getvalue())
    atomic_write_bytes(workdir / "data.json",
                       json.dumps({**meta, "provenance": provenance()}, indent=1,
                                  default=_json_default).encode())


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def jsonable(obj):
    """``obj`` as :func:`load_data` reads it back from ``data.json`` after :func:`save_data`
    (NumPy scalars and arrays as Python numbers and lists, tuples as lists)."""
    return json.loads(json.dumps(obj, default=_json_default))


def load_data(workdir: Path) -> tuple[dict, dict]:
    """A compute stage's output; ``ValueError`` naming the file when it is unreadable."""
    npz, meta_path = workdir / "data.npz", workdir / "data.json"
    try:
        with np.load(npz, allow_pickle=False) as d:
            arrays = {k: d[k] for k in d.files}
    except Exception as exc:  # zip/npy/pickle errors: all mean "corrupt"
        raise ValueError(f"{npz}: unreadable ({type(exc).__name__}); recompute it with "
                         f"isostat reproduce --force") from None
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{meta_path}: unreadable ({type(exc).__name__}); recompute it with "
                         f"isostat reproduce --force") from None
    return arrays, meta


def figure_report(module: str, workdir: str | Path):
    """The report stage of the figure module named ``module`` on the data in ``workdir``.

    A function of names, so that a pool worker can run it: the worker imports that one
    figure module (not the runner and every figure), reads the saved data and returns the
    :class:`isostat.figures.claims.FigureReport` -- the same report as in this process,
    since a report only reads the data.
    """
    return importlib.import_module(module).report(Path(workdir))


#: Results each :func:`memoised_on_data` function keeps (a figure analyses its data once per
#: stage; a few entries cover one figure's calls with different extra arguments).
MEMO_ENTRIES = 4


def data_digest(arrays: dict, meta: dict, *extra) -> str:
    """A digest of a figure's loaded data (every array's name, dtype, shape and bytes; the
    metadata as JSON) and of ``extra`` (by ``repr``): equal digests, equal inputs."""
    h = hashlib.blake2b(digest_size=20)
    for key in sorted(arrays):
        v = np.ascontiguousarray(arrays[key])
        h.update(f"{key}:{v.dtype.str}:{v.shape}".encode())
        h.update(v.tobytes())
    h.update(json.dumps(meta, sort_keys=True, default=_json_default).encode())
    h.update(repr(extra).encode())
    return h.hexdigest()


def memoised_on_data(fn):
    """``fn(arrays, meta, *extra)`` computed once per distinct data: the plot and the report
    of a figure analyse the same saved arrays, and the second gets a copy of the first's
    result.

    Keyed by :func:`data_digest` of the arguments, so a call on other data (another run,
    another preset) computes afresh; the last :data:`MEMO_ENTRIES` results are kept.  Each
    call returns a deep copy, so a caller that changes its result cannot change another's.
    The result is the one ``fn`` returns for those inputs (``fn`` must be deterministic:
    fixed bootstrap seeds, no state beyond its arguments).
    """
    memo: OrderedDict = OrderedDict()
    lock = threading.Lock()

    @functools.wraps(fn)
    def wrapper(arrays, meta, *extra):
        key = data_digest(arrays, meta, *extra)
        with lock:
            if key in memo:
                memo.move_to_end(key)
                return copy.deepcopy(memo[key])
        value = fn(arrays, meta, *extra)
        with lock:
            memo[key] = value
            while len(memo) > MEMO_ENTRIES:
                memo.popitem(last=False)
        return copy.deepcopy(value)

    wrapper.memo = memo
    return wrapper
