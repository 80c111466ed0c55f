"""Checkpoints that cannot lie: resume directories, verified blocks, one run per directory.


A resume directory holds ``manifest.json`` (task, parameters, master seed,
package version), ``lock`` (held with ``flock`` for the whole run: one run
per directory) and ``blocks/block_<start>-<stop>.npz``.  Every block carries
its own record (task, parameters, seed, sample range, version) and a SHA-256
of its arrays, and is verified on load.  Blocks are reused *by their sample
indices*, not by position in a block layout, so a run with more samples
reuses every stored block inside ``range(samples)`` and computes only the
missing indices; the exact merge makes that bit-identical to a fresh run.
A block that fails any check is reported by file name, moved to
``rejected/`` and its samples are recomputed: it is never merged.  Because of
that check a block is written atomically but not flushed to the disk
(``fsync``): a crash of the machine can leave a short block, which is then
rejected like any other damaged one.

"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import warnings
from pathlib import Path
from typing import Literal

import numpy as np

import isostat
from isostat.io import DirectoryLock, atomic_write_bytes

__all__ = ["CheckpointWarning", "VersionPolicy", "BLOCK_FORMAT", "MANIFEST"]

MANIFEST = "manifest.json"
VersionPolicy = Literal["recompute", "refuse"]
BLOCK_FORMAT = "isostat.block/2"
_BLOCK_NAME = re.compile(r"^block_(\d{10})-(\d{10})\.npz$")


class CheckpointWarning(UserWarning):
    """A stored block or manifest was rejected (and its samples recomputed)."""


def _manifest(task, samples: int, seed: int, block_size: int) -> dict:
    # ``samples`` and ``block_size`` are recorded for the reader but not compared:
    # blocks are reused by their sample indices, so either may change on resume.
    return {"format": "isostat.ensemble.engine-run/2", "task": task.name,
            "params": _jsonable(task.params()), "seed": seed, "samples": samples,
            "block_size": block_size, "isostat_version": isostat.__version__}


def _jsonable(obj):
    return json.loads(json.dumps(obj))


def _block_path(root: Path, start: int, stop: int) -> Path:
    return root / "blocks" / f"block_{start:010d}-{stop:010d}.npz"


def _checksum(state: dict) -> str:
    """SHA-256 over every array (name, dtype, shape, bytes) in name order."""
    h = hashlib.sha256()
    for key in sorted(state):
        a = np.ascontiguousarray(state[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _block_record(task, seed: int, state: dict) -> dict:
    index = state["index"]
    return {"format": BLOCK_FORMAT, "task": task.name, "params": _jsonable(task.params()),
            "seed": seed, "start": int(index[0]), "stop": int(index[-1]) + 1,
            "isostat_version": isostat.__version__, "sha256": _checksum(state)}


def _save_block(root: Path, state: dict, task=None, seed: int | None = None) -> None:
    """Write one block atomically, without ``fsync``: a block is verified when it is read
    (:func:`_load_block`), so one left short by a crash of the machine is rejected and its
    samples recomputed, never merged; a killed process leaves the whole block or none.
    (The fsync was most of the wall time of a block's checkpoint: 4-12 ms of 6-13 ms
    measured on the 2-core development machine, in the thread that collects the blocks.)"""
    record = _block_record(task, seed, state)
    buf = io.BytesIO()
    np.savez(buf, **state, _record=np.array(json.dumps(record)))
    atomic_write_bytes(_block_path(root, record["start"], record["stop"]), buf.getvalue(),
                       durable=False)


def _load_block(path: Path, task=None, seed: int | None = None) -> dict:
    """Read and verify one block; ``ValueError`` saying what is wrong with it.

    Checked: readable ``.npz`` without pickles, the record's format, task,
    parameters, seed and package version against this run, the SHA-256 of the
    arrays, the sample indices (consecutive, matching the record and the file
    name) and that every per-sample field has one entry per index.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            state = {k: data[k].copy() for k in data.files}
    except Exception as exc:  # zip, npy header, truncation: all mean "unreadable"
        what = "not an .npz archive" if "pickle" in str(exc) else f"{type(exc).__name__}: {exc}"
        raise ValueError(f"unreadable ({what})") from None
    try:
        record = json.loads(str(state.pop("_record")))
    except (KeyError, ValueError):
        raise ValueError("no block record (not written by this version of isostat)") from None
    if not isinstance(record, dict) or record.get("format") != BLOCK_FORMAT:
        raise ValueError(f"unknown block format {record.get('format')!r}"
                         if isinstance(record, dict) else "malformed block record")
    if task is not None:
        if record.get("task") != task.name or record.get("params") != _jsonable(task.params()):
            raise ValueError(f"foreign block: task {record.get('task')!r} with parameters "
                             f"{record.get('params')}")
        if record.get("seed") != seed:
            raise ValueError(f"foreign block: master seed {record.get('seed')}, this run {seed}")
    if record.get("isostat_version") != isostat.__version__:
        raise ValueError(f"written by isostat {record.get('isostat_version')}, this is "
                         f"{isostat.__version__}")
    if record.get("sha256") != _checksum(state):
        raise ValueError("checksum mismatch (corrupt or edited)")
    index = state.get("index")
    start, stop = record.get("start"), record.get("stop")
    if (index is None or index.ndim != 1 or not isinstance(start, int)
            or not isinstance(stop, int) or stop <= start
            or not np.array_equal(index, np.arange(start, stop))):
        raise ValueError("sample indices are not the recorded consecutive range")
    m = _BLOCK_NAME.match(path.name)
    if m is None or (int(m.group(1)), int(m.group(2))) != (start, stop):
        raise ValueError(f"holds samples {start}..{stop - 1}, not the ones its name says "
                         f"(a copied or renamed block)")
    if task is not None:
        for key in task.per_sample:
            if key not in state or len(state[key]) != stop - start:
                raise ValueError(f"field {key!r} missing or of the wrong length")
        for key in task.summed:
            if key not in state:
                raise ValueError(f"field {key!r} missing")
    return state


class _ResumeLock(DirectoryLock):
    """An exclusive ``flock`` on ``root/lock``, held for one run (:class:`isostat.io.DirectoryLock`).

    The file records the holder (pid, host, command, start time) so that a
    second run can say who owns the directory.  Where ``fcntl`` is missing
    (Windows) the directory is not locked.
    """

    def __init__(self, root: Path) -> None:
        super().__init__(root, "resume directory", "lock")


def _reject(root: Path, path: Path, reason: str, notes: list) -> None:
    """Move a bad file to ``root/rejected/`` and report it."""
    dest = root / "rejected"
    dest.mkdir(exist_ok=True)
    try:
        os.replace(path, dest / path.name)
    except OSError:
        pass
    msg = f"{path}: {reason}; moved to rejected/, its samples are recomputed"
    notes.append(msg)
    warnings.warn(msg, CheckpointWarning, stacklevel=3)


def _open_resume_dir(resume_dir, manifest: dict, *, force: bool = False,
                     on_version_change: VersionPolicy = "recompute",
                     notes: list | None = None) -> Path:
    """Check (or write) the manifest of ``resume_dir``; the caller holds the lock.

    ``force`` discards every stored block.  A manifest from another package
    version either discards the blocks (``"recompute"``) or raises
    (``"refuse"``).  Different task, parameters or seed always raise.
    """
    notes = [] if notes is None else notes
    root = Path(resume_dir)
    blocks = root / "blocks"
    mpath = root / MANIFEST
    discard = force
    if mpath.exists() and not force:
        try:
            old = json.loads(mpath.read_text())
            if not isinstance(old, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"{mpath}: invalid manifest ({exc}); remove it or the directory, "
                             f"or run with --force to start afresh") from None
        keys = ("task", "params", "seed")
        if any(old.get(k) != manifest[k] for k in keys):
            raise ValueError(f"resume directory {root} holds a run with different parameters "
                             f"({old.get('task')} {old.get('params')}, seed={old.get('seed')}); "
                             f"use another directory, or --force to overwrite it")
        # An older checkpoint format is another version's too (its blocks carry no record).
        if old.get("isostat_version") != manifest["isostat_version"] or \
                old.get("format") != manifest["format"]:
            if on_version_change == "refuse":
                raise ValueError(f"resume directory {root} was written by isostat "
                                 f"{old.get('isostat_version')}, this is "
                                 f"{manifest['isostat_version']}; its blocks would be "
                                 f"recomputed (--on-version-change recompute) or use --force")
            msg = (f"{mpath}: written by isostat {old.get('isostat_version')} (format "
                   f"{old.get('format')}), this is {manifest['isostat_version']} (format "
                   f"{manifest['format']}): every stored block is recomputed")
            notes.append(msg)
            warnings.warn(msg, CheckpointWarning, stacklevel=3)
            discard = True
    if discard and blocks.is_dir():
        for p in blocks.iterdir():
            if _BLOCK_NAME.match(p.name) or p.name.startswith("block_"):
                p.unlink()
    blocks.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(mpath, json.dumps(manifest, indent=1).encode())
    return root


def _stored_blocks(root: Path, task, seed: int, samples: int, notes: list) -> dict[int, dict]:
    """Every verified block lying inside ``range(samples)``, keyed by start; no overlaps."""
    found = []
    for path in sorted((root / "blocks").iterdir()):
        if not path.name.startswith("block_"):
            continue                      # e.g. our own temporary files
        try:
            state = _load_block(path, task, seed)
        except ValueError as exc:
            _reject(root, path, str(exc), notes)
            continue
        found.append((int(state["index"][0]), int(state["index"][-1]) + 1, path, state))
    accepted: dict[int, dict] = {}
    covered_to = 0
    # Longest first at equal start; a block overlapping an accepted one is a duplicate.
    for start, stop, path, state in sorted(found, key=lambda b: (b[0], -b[1])):
        if stop > samples:
            continue                      # beyond this run: kept for a larger one
        if start < covered_to:
            _reject(root, path, f"duplicates samples {start}..{stop - 1} of another block", notes)
            continue
        accepted[start] = state
        covered_to = stop
    return accepted


def _missing_blocks(samples: int, block_size: int, stored: dict[int, dict]) -> list:
    """Blocks of at most ``block_size`` covering the indices no stored block holds."""
    spans = sorted((s, int(st["index"][-1]) + 1) for s, st in stored.items())
    out, pos = [], 0
    for start, stop in spans + [(samples, samples)]:
        out += [(s, min(start, s + block_size)) for s in range(pos, start, block_size)]
        pos = max(pos, stop)
    return out

