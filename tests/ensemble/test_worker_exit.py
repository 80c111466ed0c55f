"""A pool worker leaves without the interpreter's teardown (``_leave_without_teardown``)."""

import atexit
import os
import sys

import pytest

import isostat.ensemble.executors as ex


class _Marker:
    """Writes its file when destroyed: at a worker's module teardown, if it runs."""

    def __init__(self, path):
        self.path = path

    def __del__(self, _open=os.open, _close=os.close, _flags=os.O_CREAT | os.O_WRONLY):
        # bound now: at teardown the module globals may already be gone
        _close(_open(self.path, _flags))


def _leave_a_marker(path):
    """In a worker: a module global that writes ``path`` when the interpreter tears it down."""
    sys.modules[__name__]._kept = _Marker(path)
    return os.getpid()


def test_the_worker_init_registers_the_exit_without_teardown_first(monkeypatch):
    registered = []
    monkeypatch.setattr(atexit, "register", lambda fn, *a, **k: registered.append(fn))
    monkeypatch.setattr(ex, "_die_with_parent", lambda: None)
    monkeypatch.setattr(ex.signal, "signal", lambda *a: None)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "4")
    ex._worker_init()
    assert registered == [ex._leave_without_teardown]


def test_leaving_flushes_the_streams_then_exits_zero(monkeypatch):
    events = []

    class Stream:
        def __init__(self, name):
            self.name = name

        def flush(self):
            events.append(f"flush {self.name}")

    monkeypatch.setattr(sys, "stdout", Stream("stdout"))
    monkeypatch.setattr(sys, "stderr", Stream("stderr"))
    monkeypatch.delitem(sys.modules, "coverage", raising=False)
    monkeypatch.setattr(os, "_exit", lambda code: events.append(f"exit {code}"))
    ex._leave_without_teardown()
    assert events == ["flush stdout", "flush stderr", "exit 0"]


def test_under_coverage_the_normal_exit_is_kept(monkeypatch):
    monkeypatch.setitem(sys.modules, "coverage", object())
    monkeypatch.setattr(os, "_exit", lambda code: pytest.fail("left without teardown"))
    ex._leave_without_teardown()


@pytest.mark.slow
def test_a_closed_pool_s_workers_exit_zero_without_teardown(tmp_path):
    marker = tmp_path / "marker"
    pool = ex.WorkerPool(1)
    pid = pool.executor().submit(_leave_a_marker, str(marker)).result()
    processes = list(pool._executor._processes.values())
    assert [p.pid for p in processes] == [pid]
    pool.close()
    assert [p.exitcode for p in processes] == [0]
    assert not marker.exists()           # the worker's modules were not torn down
