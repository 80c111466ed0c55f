"""Never silently wrong: checkpoints, safe output, clean failures (issue 11).

Each test names the defect it guards against; every one of them fails on the
code before the fix (see the closing table of the issue's report).
"""

import contextlib
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile

import numpy as np
import pytest

import isostat
from isostat import packing
from isostat.cli import main
from isostat.ensemble.checkpoint import MANIFEST, CheckpointWarning, _ResumeLock
from isostat.lattice.observables import SusceptibilityTask
from isostat.ensemble.engine import EnsembleOptions, run_ensemble

TASK = SusceptibilityTask(16, 20)
# The checkpoint tests below run one sample a block (their samples are cheap: the default,
# isostat.ensemble.task.block_size_for, would put all of them in one block).


@pytest.fixture(autouse=True, scope="module")
def _one_numba_thread():
    """These tests run tiny lattices: a thread pool only adds overhead on a loaded machine."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


def _same(a, b):
    assert a.data.keys() == b.data.keys()
    for k in a.data:
        assert np.array_equal(a.data[k], b.data[k]), k


def _cli(argv):
    """Run the CLI in-process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:          # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def fresh10():
    return run_ensemble(TASK, 10, seed=3, options=EnsembleOptions(executor="serial", block_size=1))


def _blocks(root):
    return sorted((root / "blocks").glob("block_*.npz"))


# --------------------------------------------------------------------------- checkpoints


def test_second_run_on_a_locked_resume_dir_is_refused_naming_the_holder(tmp_path):
    """Two runs (different seeds) on one directory used to be both accepted and mixed."""
    (tmp_path).mkdir(exist_ok=True)
    holder = _ResumeLock(tmp_path)
    holder.acquire()
    try:
        with pytest.raises(ValueError, match=rf"in use by another run \(pid {os.getpid()} "):
            run_ensemble(TASK, 4, seed=1, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial", block_size=1))
    finally:
        holder.release()
    # released: the directory is usable again, and a finished run releases it too
    run_ensemble(TASK, 4, seed=1, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    run_ensemble(TASK, 4, seed=1, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))


def test_concurrent_cli_run_gets_one_clear_line(tmp_path):
    holder = _ResumeLock(tmp_path)
    holder.acquire()
    try:
        code, _, err = _cli(["susceptibility", "--width", "8", "--height", "8", "--samples", "2",
                             "--workers", "1", "--resume", str(tmp_path), "--json"])
    finally:
        holder.release()
    assert code == 2 and "in use by another run" in err and err.count("\n") == 1, err


def test_duplicated_foreign_truncated_and_garbage_blocks_are_recomputed(tmp_path, fresh10):
    """A copied block, a block of another seed and broken files used to be merged silently."""
    run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                 options=EnsembleOptions(executor="serial", block_size=2))
    other = tmp_path / "other"
    run_ensemble(TASK, 10, seed=4, resume_dir=other,
                 options=EnsembleOptions(executor="serial", block_size=2))
    b = _blocks(tmp_path)
    assert len(b) == 5
    shutil.copy(b[0], b[1])                                   # duplicated (copied over)
    shutil.copy(_blocks(other)[2], b[2])                      # foreign (other seed)
    b[3].write_bytes(b[3].read_bytes()[:100])                 # truncated
    b[4].write_bytes(b"garbage")                              # garbage
    with pytest.warns(CheckpointWarning) as rec:
        res = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=2))
    text = "\n".join(str(w.message) for w in rec)
    for path in b[1:]:
        assert path.name in text
    assert "not the ones its name says" in text and "foreign block: master seed 4" in text
    assert "pickled" not in text                              # no numpy unpickling advice
    assert res.resumed_blocks == 1 and res.computed_blocks == 4
    assert len(res.checkpoint_notes) == 4
    _same(res, fresh10)
    assert np.array_equal(res.data["index"], np.arange(10))
    assert len(list((tmp_path / "rejected").iterdir())) == 4
    again = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial", block_size=2))
    assert again.computed_blocks == 0 and not again.checkpoint_notes


def test_blocks_are_written_without_fsync_and_a_short_one_is_recomputed(tmp_path, fresh10,
                                                                         monkeypatch):
    """Blocks skip the fsync (their checksum guards them; the manifest and the result are
    still flushed): what a machine crash may leave under a block's name, an empty or a short
    file, is rejected and recomputed."""
    synced = []
    real_fsync = os.fsync

    def fsync(fd):
        synced.append(os.path.basename(os.readlink(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path / "r",
                 options=EnsembleOptions(executor="serial", block_size=2))
    monkeypatch.undo()
    assert synced and not [name for name in synced if "block_" in name]
    assert any(MANIFEST in name for name in synced)
    b = _blocks(tmp_path / "r")
    b[1].write_bytes(b"")
    b[2].write_bytes(b[2].read_bytes()[: len(b[2].read_bytes()) // 2])
    with pytest.warns(CheckpointWarning):
        res = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path / "r",
                           options=EnsembleOptions(executor="serial", block_size=2))
    assert res.resumed_blocks == 3 and res.computed_blocks == 2
    _same(res, fresh10)


def test_edited_block_fails_its_checksum(tmp_path, fresh10):
    run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                 options=EnsembleOptions(executor="serial", block_size=5))
    path = _blocks(tmp_path)[0]
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["log10_Dy"] = arrays["log10_Dy"] + 1.0             # a plausible but wrong value
    np.savez(path, **arrays)
    with pytest.warns(CheckpointWarning, match="checksum mismatch"):
        res = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=5))
    _same(res, fresh10)


@pytest.mark.parametrize("content", [b"{not json", b"[1, 2]", b"\xff\xfe"])
def test_corrupt_manifest_is_an_error_naming_the_file(tmp_path, content):
    run_ensemble(TASK, 2, seed=0, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    (tmp_path / "manifest.json").write_bytes(content)
    with pytest.raises(ValueError, match=r"manifest\.json: invalid manifest"):
        run_ensemble(TASK, 2, seed=0, resume_dir=tmp_path,
                     options=EnsembleOptions(executor="serial", block_size=1))
    code, _, err = _cli(["susceptibility", "--width", "16", "--height", "20", "--samples", "2",
                         "--workers", "1", "--resume", str(tmp_path), "--json"])
    assert code == 2 and "manifest.json" in err and err.count("\n") == 1 and "Traceback" not in err
    # --force starts afresh
    res = run_ensemble(TASK, 2, seed=0, resume_dir=tmp_path,
                       options=EnsembleOptions(executor="serial", block_size=1, force=True))
    assert res.computed_blocks == 2


def test_more_samples_compute_only_the_new_ones(tmp_path):
    """Growing --samples reuses the stored blocks by index, whatever the block layout."""
    first = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial", block_size=1))
    assert first.computed_blocks == 10                        # default_block_size(10) == 1
    grown = run_ensemble(TASK, 23, seed=3, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial", block_size=4))
    assert grown.resumed_blocks == 10
    assert grown.computed_blocks == 4                         # 13 new samples in blocks of 4
    _same(grown, run_ensemble(TASK, 23, seed=3,
                              options=EnsembleOptions(executor="serial", block_size=1)))
    fewer = run_ensemble(TASK, 5, seed=3, resume_dir=tmp_path,
                         options=EnsembleOptions(executor="serial", block_size=1))
    assert fewer.computed_blocks == 0
    _same(fewer, run_ensemble(TASK, 5, seed=3,
                              options=EnsembleOptions(executor="serial", block_size=1)))


def test_force_recomputes_everything(tmp_path):
    run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    res = run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path,
                       options=EnsembleOptions(executor="serial", block_size=1, force=True))
    assert res.computed_blocks == 4 and res.resumed_blocks == 0
    code, out, _ = _cli(["susceptibility", "--width", "16", "--height", "20", "--samples", "4",
                         "--workers", "1", "--block-size", "1", "--resume", str(tmp_path),
                         "--force", "--json"])
    assert code == 0 and json.loads(out)["computed_blocks"] == 4


def test_version_change_recomputes_or_refuses(tmp_path, monkeypatch, fresh10):
    """A code change used to be ignored: old blocks were merged into new results."""
    run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    monkeypatch.setattr(isostat, "__version__", "999.0")
    with pytest.raises(ValueError, match="written by isostat 0.1.0, this is 999.0"):
        run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                     options=EnsembleOptions(executor="serial", block_size=1,
                                             on_version_change="refuse"))
    with pytest.warns(CheckpointWarning, match="every stored block is recomputed"):
        res = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=1))
    assert res.computed_blocks == 10 and res.resumed_blocks == 0
    _same(res, fresh10)
    meta = json.loads((tmp_path / "manifest.json").read_text())
    assert meta["isostat_version"] == "999.0"


def test_a_resume_dir_of_the_previous_format_is_recomputed(tmp_path, fresh10):
    """Directories written before block records existed: blocks without a record."""
    run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    meta = json.loads((tmp_path / "manifest.json").read_text())
    meta["format"] = "isostat.ensemble.engine-run/1"
    (tmp_path / "manifest.json").write_text(json.dumps(meta))
    with pytest.warns(CheckpointWarning, match="every stored block is recomputed"):
        res = run_ensemble(TASK, 10, seed=3, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=1))
    assert res.computed_blocks == 10
    _same(res, fresh10)


def test_a_block_of_another_version_is_not_merged(tmp_path, monkeypatch):
    run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path,
        options=EnsembleOptions(executor="serial", block_size=1))
    # a stale block slipped in under a current manifest (e.g. copied from elsewhere)
    monkeypatch.setattr(isostat, "__version__", "0.0.1")
    other = tmp_path / "old"
    run_ensemble(TASK, 4, seed=0, resume_dir=other,
        options=EnsembleOptions(executor="serial", block_size=1))
    monkeypatch.undo()
    shutil.copy(_blocks(other)[1], _blocks(tmp_path)[1])
    with pytest.warns(CheckpointWarning, match="written by isostat 0.0.1"):
        res = run_ensemble(TASK, 4, seed=0, resume_dir=tmp_path,
                           options=EnsembleOptions(executor="serial", block_size=1))
    assert res.computed_blocks == 1


def test_empty_resume_path_is_refused():
    with pytest.raises(ValueError, match="resume_dir"):
        run_ensemble(TASK, 2, resume_dir="",
            options=EnsembleOptions(executor="serial", block_size=1))
    code, _, err = _cli(["susceptibility", "--width", "8", "--height", "8", "--resume", ""])
    assert code == 2 and "--resume" in err and err.count("\n") == 1


# --------------------------------------------------------------------------- safe output


@pytest.mark.parametrize("path, text", [
    ("/dev/full", "not a regular file"),
    ("/dev/null", "not a regular file"),
    ("/proc/isostat-test.npz", "not writable"),
    ("/nonexistent-dir/x.npz", "does not exist"),
    ("/tmp", "is a directory"),
])
def test_unusable_output_paths_are_refused_before_any_work(path, text, monkeypatch):
    import isostat.lattice.network

    def boom(*a, **k):
        raise AssertionError("the network must not be generated")

    monkeypatch.setattr(isostat.lattice.network, "generate_network", boom)
    before = os.stat(path).st_mode if os.path.exists(path) else None
    code, _, err = _cli(["network", "--width", "6", "--height", "6", "--out", path])
    assert code == 2 and text in err and err.count("\n") == 1, err
    if before is not None:
        assert os.stat(path).st_mode == before                # a device stays a device


def test_read_only_directory_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK) and os.geteuid() == 0:
            # root may write anywhere: exercise a truly read-only place instead
            target = "/proc/isostat-ro.npz"
        else:
            target = str(ro / "x.npz")
        code, _, err = _cli(["network", "--width", "6", "--height", "6", "--out", target])
        assert code == 2 and "not writable" in err
    finally:
        ro.chmod(0o755)


def test_distribution_save_into_missing_directory_fails_before_the_run(tmp_path, monkeypatch):
    import isostat.ensemble.engine

    def boom(*a, **k):
        raise AssertionError("the ensemble must not run")

    monkeypatch.setattr(isostat.ensemble.engine, "run_ensemble", boom)
    code, _, err = _cli(["distribution", "--width", "8", "--height", "8", "--heights", "2",
                         "--save", str(tmp_path / "missing" / "run")])
    assert code == 2 and "does not exist" in err


def test_symlink_is_resolved_and_kept(tmp_path):
    from isostat.io import atomic_write_bytes

    target = tmp_path / "real.bin"
    target.write_bytes(b"old")
    link = tmp_path / "link.bin"
    link.symlink_to(target)
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"


def test_stale_temporary_files_are_cleaned(tmp_path):
    from isostat.io import atomic_write_bytes

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = [tmp_path / f".out.npz.isostat-tmp-{dead.pid}-abc", tmp_path / f"out.npz.tmp{dead.pid}"]
    live = tmp_path / f".out.npz.isostat-tmp-{os.getppid()}-xyz"   # a running process: kept
    for p in stale + [live]:
        p.write_bytes(b"partial")
    atomic_write_bytes(tmp_path / "out.npz", b"data")
    assert not any(p.exists() for p in stale) and live.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out.npz", live.name])


# --------------------------------------------------------------------------- workers


def _children(pid):
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                st = open(f"/proc/{d}/stat").read()
            except OSError:
                continue
            if int(st.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _descendants(pid):
    """``pid``'s children, theirs, and so on (a fork server's workers are its grandchildren)."""
    out, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        out += kids
        todo += kids
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_their_parent(sig):
    """SIGKILL/SIGTERM of a --workers 2 run used to leave the workers holding stdout."""
    import select

    cmd = [sys.executable, "-m", "isostat.cli", "susceptibility", "--width", "150", "--height",
           "150", "--samples", "100000", "--workers", "2", "--block-size", "1", "--quiet",
           "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        # the resource tracker and 2 workers (spawned), or with the fork server 2 forked workers
        while time.time() < deadline and len(_descendants(proc.pid)) < 3:
            time.sleep(0.05)
        kids = _descendants(proc.pid)
        assert len(kids) >= 3, "the pool must have started"
        time.sleep(0.5)
        proc.send_signal(sig)
        proc.wait()
        t0 = time.time()
        ready, _, _ = select.select([proc.stdout], [], [], 10)
        assert ready and proc.stdout.read() == b"", "the pipe reader must get EOF"
        while time.time() - t0 < 5 and any(_alive(k) for k in kids):
            time.sleep(0.05)
        assert not any(_alive(k) for k in kids), "workers outlived their parent"
    finally:
        for k in _descendants(proc.pid):
            with contextlib.suppress(OSError):
                os.kill(k, signal.SIGKILL)
        proc.kill()


# --------------------------------------------------------------------------- clean failures


def test_oversize_network_is_refused_with_estimate_and_limit():
    t0 = time.perf_counter()
    code, _, err = _cli(["network", "--width", "1000000", "--height", "1000000"])
    assert code == 2 and "GiB of memory, more than the" in err and err.count("\n") == 1
    assert time.perf_counter() - t0 < 5
    from isostat.lattice.network import generate_network

    with pytest.raises(ValueError, match="GiB"):
        generate_network(10**6, 10**6)


def _silent_server():
    """A TCP server on 127.0.0.1 that accepts connections and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)

    threading.Thread(target=serve, daemon=True).start()
    return srv, held


def test_scheduler_timeouts_non_dask_and_refused_addresses():
    pytest.importorskip("distributed", reason="Dask is an optional extra")
    srv, held = _silent_server()
    port = srv.getsockname()[1]
    try:
        t0 = time.perf_counter()
        with pytest.raises(ConnectionError, match="no Dask scheduler answered"):
            run_ensemble(TASK, 2,
                         options=EnsembleOptions(executor="dask", scheduler=f"tcp://127.0.0.1:{port}", scheduler_timeout=1.0))
        assert time.perf_counter() - t0 < 15, "a silent server must not hang the run"
    finally:
        srv.close()
        for c in held:
            c.close()
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    refused = free.getsockname()[1]
    free.close()
    code, _, err = _cli(["susceptibility", "--width", "8", "--height", "8", "--samples", "2",
                         "--scheduler", f"tcp://127.0.0.1:{refused}", "--scheduler-timeout",
                         "1", "--quiet"])
    assert code == 1 and "connection refused" in err and err.count("\n") == 1, err


def test_closed_stdout_is_one_line_not_a_traceback():
    """`isostat ... | head` used to end in a BrokenPipeError traceback."""
    cmd = [sys.executable, "-m", "isostat.cli", "network", "--width", "30", "--height", "30",
           "--json"]
    r, w = os.pipe()
    os.close(r)                                               # the reader is gone
    proc = subprocess.run(cmd, stdout=w, stderr=subprocess.PIPE, text=True)
    os.close(w)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "broken pipe" in proc.stderr, proc.stderr


def test_full_stdout_is_one_line_not_a_traceback():
    err = io.StringIO()
    with open("/dev/full", "w") as full, contextlib.redirect_stdout(full), \
            contextlib.redirect_stderr(err):
        code = main(["network", "--width", "30", "--height", "30", "--json"])
    assert code == 1 and err.getvalue().count("\n") == 1 and "No space left" in err.getvalue()


def test_debug_flag_shows_the_traceback():
    with pytest.raises(ValueError):
        main(["--debug", "network", "--width", "5", "--height", "5", "--i0", "9"])


@pytest.mark.parametrize("window, text", [
    ("nan,1", "finite"), ("3,1", "LO < HI"), ("1,1000", "histogram's range"), ("1", "two"),
])
def test_fit_window_validation(window, text):
    code, _, err = _cli(["distribution", "--width", "8", "--height", "8", "--heights", "2",
                         "--fit-window", window])
    assert code == 2 and "--fit-window" in err and text in err


def test_null_theta_comes_with_a_reason():
    code, out, _ = _cli(["distribution", "--width", "12", "--height", "12", "--heights", "3",
                         "--samples", "2", "--workers", "1", "--fit-window", "5,6", "--json"])
    row = json.loads(out)["heights"][0]
    assert code == 0 and row["theta"] is None and "non-empty histogram bins" in row["theta_reason"]


# --------------------------------------------------------------------------- packings


def test_packing_through_the_floor_is_refused_up_front():
    """--stiffness 1e-3 used to sink the grains to y ~ -1000 and report converged, exit 0."""
    code, _, err = _cli(["packing", "--grains", "20", "--stiffness", "1e-3", "--json"])
    assert code == 2 and "too soft for the load" in err and err.count("\n") == 1
    t0 = time.perf_counter()
    code, _, err = _cli(["packing", "--grains", "20", "--stiffness", "1e-12", "--json"])
    assert code == 2 and time.perf_counter() - t0 < 5       # used to be MemoryError after 59 s


def test_sunk_packing_is_not_converged(monkeypatch):
    """Without the up-front check, the relaxation result itself says what is wrong."""
    import isostat.packing as pk
    import isostat.packing.gravity as relaxation

    monkeypatch.setattr(relaxation, "_check_load", lambda *a, **k: None)
    pack = pk.generate_packing(12, stiffness=1e-3, seed=0)
    assert not pack.converged and "floor" in pack.reason
    assert float(np.min(pack.positions[:, 1])) < 0        # indeed below the floor
    ok = pk.generate_packing(12, stiffness=1e4, seed=0)
    assert ok.converged and ok.reason == ""


def test_force_tolerance_below_float_resolution_is_refused():
    import isostat.packing as pk

    with pytest.raises(ValueError, match="float64 resolution"):
        pk.generate_packing(20, stiffness=1e10, force_tol=1e-12)


# --------------------------------------------------------------------------- GraphML

GRAPHML = """<?xml version="1.0" encoding="UTF-8"?>
<graphml xmlns="http://graphml.graphdrawing.org/xmlns">
  <key id="x" for="node" attr.name="x" attr.type="double"/>
  <key id="y" for="node" attr.name="y" attr.type="double"/>
  <key id="f" for="node" attr.name="fixed" attr.type="{type}"/>
  <graph edgedefault="undirected">
    <node id="a"><data key="x">0</data><data key="y">0</data><data key="f">{a}</data></node>
    <node id="b"><data key="x">1</data><data key="y">0</data><data key="f">{b}</data></node>
    <node id="c"><data key="x">0.5</data><data key="y">1</data><data key="f">{c}</data></node>
    <edge source="a" target="c"/><edge source="b" target="c"/>
  </graph>
</graphml>
"""


@pytest.mark.parametrize("type_, values", [
    ("string", ("true", "TRUE", "false")), ("string", ("1", "1", "0")),
    ("string", ("True", "tRuE", "False")), ("boolean", ("true", "1", "false")),
    ("int", ("1", "1", "0")),
])
def test_graphml_booleans_are_parsed_by_type(tmp_path, type_, values):
    """fixed="false" (string-typed) used to read True: 2 spurious redundant bonds."""
    from isostat.rigidity.analysis import analyze_rigidity, read_graphml

    path = tmp_path / "g.graphml"
    path.write_text(GRAPHML.format(type=type_, a=values[0], b=values[1], c=values[2]))
    fw = read_graphml(path)
    assert fw.fixed.tolist() == [True, True, False]
    res = analyze_rigidity(fw)
    assert res.n_redundant == 0 and res.isostatic


@pytest.mark.parametrize("bad", ["yes", "", "2", "nan"])
def test_graphml_bad_boolean_names_the_attribute(tmp_path, bad):
    path = tmp_path / "g.graphml"
    path.write_text(GRAPHML.format(type="string", a="true", b="true", c=bad))
    code, _, err = _cli(["rigidity", "--graph", str(path)])
    assert code == 2 and "'fixed'" in err and "node 'c'" in err, err


# ------------------------------------------------------------------ issue 23: bad packing files

def _analyze_process(path, *extra):
    return subprocess.run([sys.executable, "-m", "isostat.cli", "analyze", str(path), *extra],
                          capture_output=True, text=True, timeout=120)


def test_bad_packing_files_exit_2_with_the_file_and_field_named(tmp_path):
    # a real process on real files: a %.6g dump of a stiff pile (overlaps below its digits),
    # coincident grains, a non-finite floor and a declared 3.2 GB array -- exit 2, one line each
    p = packing.generate_packing(20, seed=1)
    dump = tmp_path / "six.dump"
    with open(dump, "w") as fh:
        fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{p.n_grains}\n"
                 f"ITEM: BOX BOUNDS pp fm pp\n0 {p.width:.6g}\n0 30\n-0.5 0.5\n"
                 "ITEM: ATOMS id type x y radius\n")
        for g, ((x, y), d) in enumerate(zip(p.positions, p.diameters)):
            fh.write(f"{g + 1} 1 {x:.6g} {y:.6g} {d / 2:.6g}\n")
    plain = dict(positions=p.positions, radii=p.diameters / 2, box=[[0, p.width], [0, 30]],
                 floor=0.0)
    same = p.positions.copy()
    same[3] = same[4]
    np.savez(tmp_path / "same.npz", **{**plain, "positions": same})
    np.savez(tmp_path / "floor.npz", **{**plain, "floor": -np.inf})
    with zipfile.ZipFile(tmp_path / "bomb.npz", "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("positions.npy", "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (200_000_000, 2)})
            fh.write(bytes(1 << 24))
        for name, value in (("radii", np.ones(3)), ("box", np.eye(2)), ("floor", 0.0)):
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asarray(value))
    for name, field in (("six.dump", "x y radius"), ("same.npz", "x y"), ("floor.npz", "floor"),
                        ("bomb.npz", "positions")):
        proc = _analyze_process(tmp_path / name, "--json")
        assert proc.returncode == 2, (name, proc.stderr)
        assert f"{name}: field '{field}'" in proc.stderr and "Traceback" not in proc.stderr
        assert proc.stdout == ""
    assert "--contact-tol" in _analyze_process(dump).stderr
