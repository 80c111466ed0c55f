"""The pool's workers forked by a warm fork server (``executors.WORKER_START_METHOD``).

A forked worker must be what a spawned one is -- the parent's environment, this process's
isostat, the same blocks -- and a server the pool cannot trust (another environment) must
leave the pool spawning its workers.  These tests start real processes (slow).
"""

import os
import sys

import numpy as np
import pytest

import isostat.ensemble.executors as ex
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.lattice.observables import SusceptibilityTask

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(ex.WORKER_START_METHOD != "forkserver",
                                 reason="workers are spawned on this platform")]


def _worker_state():
    """What a worker holds before it computes anything (this module imports no SciPy)."""
    import isostat

    return (os.getpid(), os.getppid(), "scipy.linalg" in sys.modules, isostat.__file__,
            os.environ.get("ISOSTAT_TEST_MARK"))


def test_workers_are_forked_warm_and_run_this_isostat():
    with ex.WorkerPool(2) as pool:
        states = [pool.executor().submit(_worker_state).result() for _ in range(4)]
        workers = set(pool.executor()._processes)
    server = ex._FORK_SERVER.get("pid")
    assert server is not None
    for pid, ppid, warm, isostat_file, _ in states:
        assert pid in workers and ppid == server      # forked by the fork server
        assert warm                  # the server imported SciPy's linear algebra (numba's)
        assert isostat_file == sys.modules["isostat"].__file__


def test_another_environment_spawns_and_the_blocks_are_the_same(monkeypatch):
    task = SusceptibilityTask(20, 24)
    here = run_ensemble(task, 6, seed=3, options=EnsembleOptions(executor="serial"))
    ex.start_fork_server()
    forked = run_ensemble(task, 6, seed=3, options=EnsembleOptions(executor="processes",
                                                                  workers=2, block_size=1))
    monkeypatch.setenv("ISOSTAT_TEST_MARK", "changed")    # the server has not seen it
    assert ex._fork_server_context() is None
    with ex.WorkerPool(2) as pool:
        pid, ppid, _, _, mark = pool.executor().submit(_worker_state).result()
        assert ppid == os.getpid() and mark == "changed"     # spawned, with today's environment
    spawned = run_ensemble(task, 6, seed=3, options=EnsembleOptions(executor="processes",
                                                                   workers=2, block_size=1))
    for k in here.data:
        assert np.array_equal(here.data[k], forked.data[k]), k
        assert np.array_equal(here.data[k], spawned.data[k]), k
