"""Never trust a bad file (issue 23, rows 12-14): a private local Dask cluster, an empty
``--scheduler`` refused, and an interrupted pool run that stops its workers at once.

Real processes throughout: the ``isostat`` command in a subprocess, the listening sockets
of a real ``LocalCluster`` read from the kernel (psutil).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _default_sigint() -> None:
    """In the child before exec: SIGINT at its default and unblocked, whatever the test
    process inherited or an earlier test left behind (an ignored or blocked SIGINT is
    inherited across exec, and Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _signal_state() -> str:
    """This process's SigBlk and SigIgn lines (for a failure message)."""
    with open("/proc/self/status") as fh:
        return " ".join(line.strip() for line in fh if line.startswith(("SigBlk", "SigIgn")))


def _isostat(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "isostat.cli", *args], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint, **kw)


@pytest.mark.parametrize("extra", [[], ["--workers", "1"], ["--dask"]])
def test_empty_scheduler_is_refused_not_run_locally(extra):
    """Row 13: ``--scheduler ''`` must not silently fall back to a local run."""
    proc = _isostat("susceptibility", "--width", "20", "--height", "20", "--samples", "2",
                    "--scheduler", "", *extra)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, (out, err)
    assert "scheduler" in err and out == ""


def test_empty_scheduler_is_refused_by_reproduce(tmp_path):
    proc = _isostat("reproduce", "--scheduler", "", "--out", str(tmp_path / "out"))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, (out, err)
    assert "scheduler" in err


@pytest.mark.parametrize("extra", [[], ["--scheduler", "tcp://127.0.0.1:1"]])
def test_dashboard_needs_a_local_dask_cluster(extra):
    proc = _isostat("susceptibility", "--width", "20", "--height", "20", "--samples", "2",
                    "--dashboard", *extra)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, (out, err)
    assert "--dashboard" in err


def _listening(procs) -> set:
    ports = set()
    for p in procs:
        try:
            ports |= {c.laddr for c in p.net_connections("tcp") if c.status == psutil.CONN_LISTEN}
        except psutil.NoSuchProcess:
            pass
    return ports


def _answers_plain_http(host: str, port: int) -> bool:
    with socket.create_connection((host, port), timeout=3) as s:
        s.sendall(b"GET / HTTP/1.0\r\nHost: x\r\n\r\n")
        try:
            return s.recv(64).startswith(b"HTTP/")
        except OSError:                 # reset: a TLS listener refused the plain request
            return False


PORTS_PROBE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import psutil
from isostat.ensemble.executors import _close_cluster, _dask_client

def main():
    client, cluster = _dask_client(2, None, 10.0, dashboard=sys.argv[2] == "1")
    assert client.submit(sum, [40, 2]).result() == 42
    me = psutil.Process()
    pids = [me.pid] + [c.pid for c in me.children(recursive=True)]
    http = cluster.scheduler.http_server.port
    print(json.dumps({"scheduler": cluster.scheduler_address, "pids": pids, "http": http}),
          flush=True)
    sys.stdin.readline()                 # the test reads the sockets meanwhile
    client.close(); _close_cluster(cluster)

if __name__ == "__main__":
    main()
"""


@pytest.mark.slow
@pytest.mark.parametrize("dashboard", [False, True])
def test_local_dask_cluster_is_private(tmp_path, dashboard):
    """Row 12: every port of ``--dask``'s cluster speaks TLS; no dashboard unless asked."""
    pytest.importorskip("distributed")
    pytest.importorskip("cryptography")
    import json

    (tmp_path / "probe.py").write_text(PORTS_PROBE)
    proc = subprocess.Popen([sys.executable, str(tmp_path / "probe.py"), SRC,
                             "1" if dashboard else "0"], env=ENV, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line, proc.stderr.read()
        info = json.loads(line)
        assert info["scheduler"].startswith("tls://127.0.0.1:")
        ports = _listening([psutil.Process(pid) for pid in info["pids"]])
        assert len(ports) >= 3                # scheduler + at least its workers
        assert {host for host, _ in ports} == {"127.0.0.1"}
        plain = {port for host, port in ports if _answers_plain_http(host, port)}
        if dashboard:                     # the dashboard, asked for (8787 unless taken) only
            assert plain == {info["http"]}
        else:
            assert 8787 not in {port for _, port in ports}
            assert plain == set(), f"plain-text listeners: {sorted(plain)}"
        # A client without the cluster's temporary certificate cannot connect.
        from distributed import Client
        with pytest.raises(Exception):
            Client(info["scheduler"], timeout=3)
    finally:
        proc.communicate("\n", timeout=60)


def _workers(proc) -> list:
    """The pool's workers of ``proc``: spawned interpreters, or children of its fork server
    (a forked worker keeps the server's command line; the server is ``proc``'s own child)."""
    parent = psutil.Process(proc.pid)
    out = []
    for c in parent.children(recursive=True):
        try:
            cmd, ppid = " ".join(c.cmdline()), c.ppid()
        except psutil.Error:
            continue
        if "spawn_main" in cmd or ("multiprocessing.forkserver" in cmd and ppid != proc.pid):
            out.append(c)
    return out


@pytest.mark.parametrize("group", [False, True], ids=["kill-parent", "ctrl-c-group"])
def test_sigint_stops_the_pool_workers_within_two_seconds(group):
    """Row 14: SIGINT of a ``--workers 2`` pool run exits 130 within 2 s, no worker left.

    The run is large enough (1000 x 1000, 6400 samples, ~40 CPU s) for the cost estimate to
    start the pool and to be still running when the signal comes (640 samples, ~4 CPU s,
    once finished before it on a loaded machine); its blocks take seconds each, which
    ``shutdown(wait=True)`` used to wait for.
    ``ctrl-c-group``: the signal reaches the whole process group, as Ctrl-C in a terminal.
    """
    proc = _isostat("susceptibility", "--width", "1000", "--height", "1000", "--samples", "6400",
                    "--workers", "2", "--seed", "1", start_new_session=group)
    try:
        deadline = time.monotonic() + 60
        while len(_workers(proc)) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        workers = _workers(proc)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(workers) == 2, "the pool did not start"
        time.sleep(1.0)                   # blocks are running now
        t0 = time.monotonic()
        if group:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"still running 30 s after SIGINT; {_signal_state()}") from None
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (err, _signal_state())
    assert "interrupted" in err
    assert "Traceback" not in err and "leaked" not in err, err
    assert elapsed < 2.0, f"exited {elapsed:.2f} s after SIGINT"
    time.sleep(0.3)                        # the resource tracker sees its pipe close
    alive = [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert alive == [], f"child processes survived: {alive}"
