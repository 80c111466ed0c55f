"""Saving and loading results, atomically (NumPy ``.npz`` + JSON metadata).

Results saved by the command line (``--save PATH``) and by
:meth:`isostat.ensemble.engine.EnsembleResult.save` are a pair ``PATH.npz`` (arrays)
+ ``PATH.json`` (parameters, provenance; ``format`` names the kind); read
either kind, or a saved network, with :func:`load`.

A saved contact network (:func:`isostat.lattice.io.save_network`) is one ``.npz``
with its metadata inside; :func:`load` reads it too.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import isostat

__all__ = ["provenance", "atomic_write_bytes",
           "check_output_file", "check_output_dir", "check_input_file", "DirectoryLock", "atomic_savefig",
           "clean_stale_temporaries", "load", "SavedResult"]

@functools.lru_cache(maxsize=1)
def _git_revision() -> str | None:
    """Short git revision of the source tree, if it is a checkout (asked once per process)."""
    try:
        here = Path(__file__).resolve().parent
        return subprocess.run(["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def provenance() -> dict:
    """Package version, git revision (if any), Python, machine and time: for result files."""
    return {
        "isostat_version": isostat.__version__, "git_revision": _git_revision(),
        "python": sys.version.split()[0], "numpy": np.__version__,
        "machine": platform.machine(), "node": platform.node(), "cpus": os.cpu_count(),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


#: Our temporary files: ``.<name>.isostat-tmp-<pid>-<random>`` next to the target.
_TMP_INFIX = ".isostat-tmp-"


def check_output_file(path: str | os.PathLike, what: str = "output") -> Path:
    """Check that ``path`` can be written *before* any work starts; return it resolved.

    A symlink is resolved (the file it points to is written, the link is kept).
    Refused with ``ValueError`` naming ``what``: an empty path, a directory, a
    device, FIFO or socket, a read-only file, and a parent directory that is
    missing or not writable (tested by creating and removing a probe file,
    which also works for root on a read-only mount).
    """
    import stat
    import tempfile

    if str(path) == "":
        raise ValueError(f"{what} path must not be empty")
    target = Path(os.path.realpath(path))
    if target.exists():
        st = target.stat()
        if stat.S_ISDIR(st.st_mode):
            raise ValueError(f"{what} path {path} is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{what} path {path} is not a regular file (a device, FIFO or "
                             f"socket); only regular files are replaced")
        if not os.access(target, os.W_OK) or not st.st_mode & 0o222:
            raise ValueError(f"{what} file {path} is read-only")
    parent = target.parent
    if not parent.is_dir():
        raise ValueError(f"{what} path {path}: directory {parent} does not exist")
    try:
        fd, probe = tempfile.mkstemp(dir=parent,
                                     prefix=f".{target.name}{_TMP_INFIX}{os.getpid()}-probe-")
    except OSError as exc:
        raise ValueError(f"{what} path {path}: directory {parent} is not writable "
                         f"(cannot create a file there: {exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return target


def check_output_dir(path: str | os.PathLike, what: str = "output") -> Path:
    """Check that directory ``path`` exists and is writable, or can be created; return it.

    ``ValueError`` for an empty path, a path that is a file, device, FIFO or
    socket, and a nearest existing ancestor that is not a writable directory.
    """
    import tempfile

    if str(path) == "":
        raise ValueError(f"{what} directory must not be empty")
    target = Path(os.path.realpath(path))
    probe_dir = target
    while not probe_dir.exists():
        probe_dir = probe_dir.parent
    if not probe_dir.is_dir():
        raise ValueError(f"{what} directory {path}: {probe_dir} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=probe_dir, prefix=".isostat-probe-")
    except OSError as exc:
        raise ValueError(f"{what} directory {path}: {probe_dir} is not writable "
                         f"(cannot create a file there: {exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return target


def check_input_file(path: str | os.PathLike, what: str = "input") -> Path:
    """Check that ``path`` is a regular file that can be read, *before* opening it.

    Opening a FIFO blocks until a writer comes, a device may never end (``/dev/zero``)
    and a directory is no file: each is refused with ``ValueError`` naming ``what``
    (the option or parameter), as are an empty path, a missing file and an unreadable
    one.  A symlink is followed (the file it points to must be regular).  Returns the
    path as given, as a :class:`~pathlib.Path`.
    """
    import stat

    if str(path) == "":
        raise ValueError(f"{what} path must not be empty")
    try:
        st = os.stat(path)              # stat never blocks, not even on a FIFO
    except FileNotFoundError:
        raise ValueError(f"{what}: {path}: no such file") from None
    except OSError as exc:
        raise ValueError(f"{what}: {path}: cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{what}: {path} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket"
                if stat.S_ISSOCK(st.st_mode) else "a device")
        raise ValueError(f"{what}: {path} is {kind}, not a regular file; only regular files "
                         f"are read")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{what}: {path} is not readable (permission denied)")
    return Path(path)


class DirectoryLock:
    """An exclusive ``flock`` on ``root/<name>``, held while one run writes into ``root``.

    The file records the holder (pid, host, command, start time) so that a second
    run is refused at once with a message naming it (``ValueError``: "<what> ROOT is
    in use by another run (HOLDER); ...").  The lock is the ``flock``, not the file:
    the operating system releases it when the holder exits, however it ends, so a
    crashed run's file never blocks the next run.  Where ``fcntl`` is missing
    (Windows) the directory is not locked.  Also a context manager.
    """

    def __init__(self, root: str | os.PathLike, what: str = "directory",
                 name: str = "lock") -> None:
        self.path = Path(root) / name
        self.what = what
        self._fh = None

    def acquire(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return
        fh = open(self.path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise ValueError(f"{self.what} {self.path.parent} is in use by another run "
                             f"({holder}); wait for it or use another directory") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {platform.node()}, command {' '.join(sys.argv)!r}, "
                 f"since {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}")
        fh.flush()
        self._fh = fh

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()           # closing the file releases the flock
            self._fh = None

    def __enter__(self) -> "DirectoryLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


_CLEANED: set = set()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def clean_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove our temporary files for ``path`` left by processes that no longer run.

    Matches ``.<name>.isostat-tmp-<pid>-*`` (and the older ``<name>.tmp<pid>``);
    files of a live process are left alone; a ``path`` named ``*`` means every
    name in its directory.  Returns the removed paths.
    """
    import re

    path = Path(path)
    infix = re.escape(_TMP_INFIX)
    if path.name == "*":     # only our unmistakable infix, never a user's "x.tmp2"
        pattern = re.compile(rf"^\..+{infix}(\d+)-.*()$")
    else:
        name = re.escape(path.name)
        pattern = re.compile(rf"^(?:\.{name}{infix}(\d+)-.*|{name}\.tmp(\d+))$")
    removed = []
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None:
            continue
        pid = m.group(1) or m.group(2)
        if int(pid) == os.getpid() or _pid_alive(int(pid)):
            continue
        try:
            entry.unlink()
            removed.append(entry)
        except OSError:
            pass
    return removed


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: never half a file, never over a non-file.

    The bytes go to a temporary file in the same directory, which is then
    renamed over ``path``.  A symlink is resolved (its target is replaced);
    a directory, device, FIFO or socket at ``path`` raises ``ValueError``
    instead of being replaced.  Stale temporary files of dead processes are
    removed.

    ``durable`` (default): the bytes are flushed to the disk (``fsync``) before
    the rename, so the file survives a crash of the operating system or a power
    loss too.  Without it a killed *process* still leaves either the old file or
    the whole new one, but a crash of the machine may leave the new name with
    fewer bytes: for files that are verified when read (the ensemble engine's
    checkpoint blocks, each with its SHA-256, recomputed when they fail), where
    the fsync of every block was most of the cost of writing it.
    """
    import stat
    import tempfile

    # The checks of check_output_file without its probe: mkstemp below is the probe.
    target = Path(os.path.realpath(path))
    if target.exists() and not stat.S_ISREG(target.stat().st_mode):
        raise ValueError(f"{path} is not a regular file (a directory, device, FIFO or socket); "
                         f"only regular files are replaced")
    # Stale files are left by processes that died before this one wrote here: one sweep
    # per directory and process is enough (a resume directory holds many blocks).
    if target.parent not in _CLEANED:
        _CLEANED.add(target.parent)
        clean_stale_temporaries(target.parent / "*")
        clean_stale_temporaries(target)
    fd, tmp = tempfile.mkstemp(dir=target.parent,
                               prefix=f".{target.name}{_TMP_INFIX}{os.getpid()}-")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_savefig(fig, path: str | os.PathLike, *, format: str | None = None, **kwargs) -> None:
    """Save a matplotlib figure to exactly ``path``, atomically (see :func:`atomic_write_bytes`).

    The picture is rendered in memory, then renamed into place: never half a PNG.
    Its format is ``format``, else the suffix of ``path`` when matplotlib knows it,
    else PNG; no suffix is ever added (``fig.savefig("out")`` would write
    ``out.png``).  A directory, device or FIFO at ``path`` raises ``ValueError``.
    ``kwargs`` go to ``savefig`` (``bbox_inches="tight"`` by default).
    """
    import io

    suffix = os.path.splitext(str(path))[1].lower().lstrip(".")
    if format is None:
        format = suffix if suffix in fig.canvas.get_supported_filetypes() else "png"
    kwargs.setdefault("bbox_inches", "tight")
    buf = io.BytesIO()
    fig.savefig(buf, format=format, **kwargs)
    atomic_write_bytes(path, buf.getvalue())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@dataclass(frozen=True)
class SavedResult:
    """What :func:`load` returns: the arrays of a ``.npz`` and the metadata beside it.

    Attributes
    ----------
    arrays : dict of str -> ndarray
        Every array of the ``.npz`` (read-only copies), e.g. an ensemble's
        ``index``, per-sample fields and summed histograms.
    metadata : dict
        The JSON sidecar ``PATH.json`` (``format``, ``task``, ``params``,
        ``samples``, ``seed``, provenance), or a network file's embedded metadata.
    path : str
        The ``.npz`` read.
    """

    arrays: dict
    metadata: dict
    path: str

    @property
    def format(self) -> str | None:
        return self.metadata.get("format")

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]


def load(path: str | os.PathLike) -> SavedResult:
    """Load a saved result: ``PATH.npz`` + its JSON sidecar ``PATH.json``.

    Parameters
    ----------
    path : path
        ``PATH``, ``PATH.npz`` or ``PATH.json`` as given to ``--save PATH`` or
        :meth:`~isostat.ensemble.engine.EnsembleResult.save`; also a network ``.npz``
        from :func:`isostat.lattice.io.save_network` (its metadata is stored inside; use
        :func:`isostat.lattice.io.load_network` for the
        :class:`~isostat.lattice.network.ContactNetwork`).

    Returns
    -------
    SavedResult
        ``.arrays`` (dict of ndarray) and ``.metadata`` (dict).

    Raises
    ------
    ValueError
        When neither the ``.npz`` nor its sidecar can be found, naming both.

    Examples
    --------
    >>> res = load("run")                     # doctest: +SKIP
    >>> res.metadata["task"], res.arrays["log10_Dy"].shape   # doctest: +SKIP
    ('susceptibility', (100,))
    """
    p = Path(path)
    base = p.with_suffix("") if p.suffix in (".npz", ".json") else p
    npz, sidecar = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
    if not npz.exists():
        raise ValueError(f"path: no saved arrays at {npz} (looked for {npz} and {sidecar})")
    check_input_file(npz, "path")
    if sidecar.exists():
        check_input_file(sidecar, "path")
    with np.load(npz, allow_pickle=False) as data:
        arrays = {}
        for key in data.files:
            value = data[key].copy()
            value.setflags(write=False)
            arrays[key] = value
    if sidecar.exists():
        metadata = json.loads(sidecar.read_text())
    elif "metadata" in arrays and arrays["metadata"].dtype.kind == "U":
        metadata = json.loads(str(arrays.pop("metadata")))
    else:
        raise ValueError(f"path: {npz} has no JSON sidecar {sidecar} and no embedded metadata")
    return SavedResult(arrays, metadata, str(npz))
