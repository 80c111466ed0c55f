"""Never trust a bad file (issue 23): writers, output and input paths, the reproduce lock.

Real files and real processes: a full tmpfs, FIFOs, devices, directories, a
read-only mount, a second ``isostat reproduce`` racing the first.  Each test
names the row of the issue it guards; each fails on the code before the fix.
"""

import contextlib
import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import isostat
from isostat.figures import runner
from isostat.io import DirectoryLock, atomic_savefig, check_input_file

SRC = str(Path(isostat.__file__).resolve().parents[1])
#: A refusal before the work: process start and imports only (generous on a loaded machine).
AT_ONCE = 20.0

DUMP = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
2
ITEM: BOX BOUNDS pp fm pp
0 4
0 4
-0.5 0.5
ITEM: ATOMS id x y radius
1 1.0 0.5 0.5
2 2.0 0.5 0.5
"""


def _isostat(*argv, timeout=60.0):
    """Run ``isostat ARGV`` in a fresh process: (exit status, stdout, stderr, seconds)."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "isostat.cli", *map(str, argv)], env=env,
                          capture_output=True, text=True, timeout=timeout)
    return proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t


def _leftovers(directory):
    return sorted(p.name for p in Path(directory).iterdir() if ".isostat-tmp-" in p.name)


@contextlib.contextmanager
def _mounted_tmpfs(mnt, options: str, what: str):
    """A tmpfs mounted at ``mnt`` with ``options`` (root only); the test is skipped, with the
    reason, where mounting fails."""
    mnt.mkdir()
    try:
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mnt)],
                              capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"cannot mount {what} here: {exc}")
    if proc.returncode != 0:
        pytest.skip(f"cannot mount {what} here: {proc.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True, timeout=10)


@pytest.fixture
def tmpfs(tmp_path):
    """A mounted 64 KiB tmpfs."""
    with _mounted_tmpfs(tmp_path / "small", "size=64k", "a tmpfs") as mnt:
        yield mnt


def _fill(directory):
    """Fill the file system of ``directory`` to the last byte."""
    with open(Path(directory) / "filler", "wb", buffering=0) as fh:
        try:
            while True:
                fh.write(b"\0" * 512)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC


# ------------------------------------------------------------------ row 3: full disk


def test_row3_save_on_a_full_disk_leaves_the_old_packing_and_no_partial_file(tmpfs, tmp_path):
    """`packing --save` on a full disk left a truncated CSV that analyze read back."""
    target = tmpfs / "x.csv"
    code, _, err, _ = _isostat("packing", "--grains", 20, "--seed", 1, "--save", target)
    assert code == 0, err
    before = target.read_bytes()
    _fill(tmpfs)
    code, _, err, _ = _isostat("packing", "--grains", 20, "--seed", 2, "--save", target)
    assert code != 0 and "No space left" in err
    assert target.read_bytes() == before            # the old file, whole
    assert _leftovers(tmpfs) == []
    code, _, err, _ = _isostat("packing", "--grains", 20, "--save", tmpfs / "new.csv")
    assert code != 0 and not (tmpfs / "new.csv").exists() and _leftovers(tmpfs) == []


@pytest.fixture(scope="module")
def small_packing():
    from isostat import packing

    return packing.generate_packing(12, seed=0)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_row3_writer_that_fails_midway_leaves_no_file(small_packing, tmp_path, monkeypatch,
                                                      suffix):
    """In-process ENOSPC (runs without a mount): the writer leaves nothing at its target."""
    from isostat import packing

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    target = tmp_path / f"p{suffix}"
    with pytest.raises(OSError, match="No space"):
        packing.write_packing(target, small_packing)
    assert not target.exists() and _leftovers(tmp_path) == []
    with pytest.raises(OSError, match="No space"):
        packing.files.write_lammps_data(tmp_path / "p.data", small_packing)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ row 4: FIFOs and devices


def test_row4_save_to_a_fifo_is_refused_at_once(tmp_path):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    code, _, err, seconds = _isostat("packing", "--grains", 20, "--save", fifo, timeout=30)
    assert code == 2 and "--save" in err and "FIFO" in err
    assert seconds < AT_ONCE


@pytest.mark.parametrize("which", ["FILE", "--forces"])
def test_row4_analyze_refuses_a_fifo_or_device_input_at_once(tmp_path, which):
    """`analyze --forces FIFO` blocked forever waiting for a writer."""
    dump = tmp_path / "a.dump"
    dump.write_text(DUMP)
    code, _, err, _ = _isostat("analyze", dump, timeout=30)
    assert code == 0, err                            # the dump itself is fine
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for bad, kind in ((fifo, "FIFO"), ("/dev/zero", "device"), (tmp_path, "directory")):
        argv = [bad] if which == "FILE" else [dump, "--forces", bad]
        code, _, err, seconds = _isostat("analyze", *argv, timeout=30)
        assert code == 2 and which in err and kind in err, (bad, err)
        assert seconds < AT_ONCE


def test_check_input_file_names_the_option(tmp_path):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match=r"^--in: .* is a FIFO"):
        check_input_file(fifo, "--in")
    with pytest.raises(ValueError, match=r"^--in: .*: no such file"):
        check_input_file(tmp_path / "missing", "--in")
    (tmp_path / "ok").write_text("x")
    assert check_input_file(tmp_path / "ok", "--in") == tmp_path / "ok"


# ------------------------------------------------------------------ row 5: --png writes the path given


@pytest.fixture(scope="module")
def packing_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("pack") / "p.csv"
    code, _, err, _ = _isostat("packing", "--grains", 20, "--save", path)
    assert code == 0, err
    return path


def test_row5_png_to_a_directory_or_device_is_refused(packing_csv, tmp_path):
    """`analyze --png DIR` wrote DIR.png beside it, exit 0, and recorded "png": "DIR"."""
    d = tmp_path / "pictures"
    d.mkdir()
    for bad in (d, "/dev/null"):
        code, out, err, seconds = _isostat("analyze", packing_csv, "--png", bad)
        assert code == 2 and "--png" in err, err
        assert seconds < AT_ONCE
    assert not (tmp_path / "pictures.png").exists() and list(d.iterdir()) == []


def test_row5_png_writes_exactly_the_path_given(packing_csv, tmp_path):
    import json

    target = tmp_path / "picture"                     # no suffix: none is added
    code, out, err, _ = _isostat("analyze", packing_csv, "--png", target, "--json")
    assert code == 0, err
    assert json.loads(out)["png"] == str(target)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["picture"]


def test_atomic_savefig_refuses_a_directory_and_leaves_nothing(tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = plt.figure()
    try:
        with pytest.raises(ValueError, match="not a regular file"):
            atomic_savefig(fig, tmp_path)
        atomic_savefig(fig, tmp_path / "f.svg")
    finally:
        plt.close(fig)
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.svg"]


# ------------------------------------------------------------------ row 7: --save checked first


@pytest.fixture
def readonly_mount(tmp_path):
    with _mounted_tmpfs(tmp_path / "ro", "ro,size=16k", "a read-only tmpfs") as mnt:
        yield mnt


@pytest.mark.parametrize("case", ["missing dir", "directory", "device symlink", "read-only"])
def test_row7_bad_save_path_is_refused_before_the_packing_is_computed(tmp_path, case, request):
    """3000 grains take minutes: a refusal in seconds is one made before the work."""
    if case == "missing dir":
        target, says = tmp_path / "nowhere" / "x.csv", "does not exist"
    elif case == "directory":
        target, says = tmp_path / "d.csv", "is a directory"
        target.mkdir()
    elif case == "device symlink":
        target, says = tmp_path / "dev.csv", "not a regular file"
        target.symlink_to("/dev/null")
    else:
        target, says = request.getfixturevalue("readonly_mount") / "x.csv", "not writable"
    code, _, err, seconds = _isostat("packing", "--grains", 3000, "--save", target,
                                     timeout=120)
    assert code == 2 and "--save" in err and says in err, err
    assert seconds < AT_ONCE


# ------------------------------------------------------------------ row 15: --out is locked


def _holder(out):
    """A process that takes the --out lock the way reproduce does, then sleeps."""
    code = ("import sys, time; from isostat.io import DirectoryLock; "
            "from isostat.figures.runner import OUT_LOCK; "
            f"lock = DirectoryLock({str(out)!r}, 'reproduce --out directory', OUT_LOCK); "
            "lock.acquire(); "
            "print('locked', flush=True); time.sleep(120)")
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_row15_second_reproduce_into_a_locked_out_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = _holder(out)
    try:
        code, _, err, seconds = _isostat("reproduce", "2", "--out", out, "--workers", "1")
        assert code == 2 and f"pid {holder.pid}" in err and "in use by another run" in err, err
        assert seconds < AT_ONCE
        assert not (out / "fig02_model").exists()     # refused before any work
    finally:
        holder.kill()                                  # a crash: no clean release
        holder.wait()
    # The stale lock file stays behind; flock died with its holder, so it does not block.
    assert (out / runner.OUT_LOCK).exists()
    with DirectoryLock(out, "reproduce --out directory", runner.OUT_LOCK):
        pass


def test_row15_run_reproduce_holds_the_out_lock_for_the_whole_run(tmp_path, monkeypatch):
    """While run_reproduce works, another reproduce into the same --out is refused."""
    seen = {}

    def fake_run(out, mods, chosen, **kw):
        seen["second"] = _isostat("reproduce", "2", "--out", out, "--workers", "1")
        return []

    monkeypatch.setattr(runner, "_run_reproduce", fake_run)
    runner.run_reproduce(tmp_path / "out", figures=[2], preset="test", workers=1)
    code, _, err, _ = seen["second"]
    assert code == 2 and f"pid {os.getpid()}" in err and "reproduce --out" in err, err
    with DirectoryLock(tmp_path / "out", "x", runner.OUT_LOCK):   # released afterwards
        pass
