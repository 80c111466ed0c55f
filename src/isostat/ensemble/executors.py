"""Where blocks run: this process, a local pool of spawned workers, or a Dask cluster.

Parallelism is across samples: every worker runs the serial kernels (one numba
thread, one OpenBLAS/OpenMP/MKL thread unless the user's environment says
otherwise: :data:`WORKER_THREAD_VARIABLES`).  On Linux the workers are forked by a
fork server that has imported NumPy, numba and SciPy's linear algebra once
(:data:`WORKER_START_METHOD`), elsewhere spawned.  A pool is only worth its start-up
(:data:`POOL_START_SECONDS`) when the work is larger, so the ``"auto"`` executor
estimates the work first (:func:`_run_adaptive`); once a pool is started its
start-up is paid, and every later ensemble given it runs there.  Several
ensembles can share the pool at once (:func:`_run_many_on_pool`), their blocks
interleaved.  While the pool is still warming up (a worker that has not yet
returned a block is importing NumPy, numba and the task's modules, or loading
its kernels), this process takes the not-yet-dispatched blocks itself, the
shortest first (:func:`_steal`), so its core is not idle for the start-up.  A
lost Dask worker's blocks are recomputed (``retries``); results are stored by
block index, so nothing is lost or counted twice.
"""

from __future__ import annotations

import atexit
import math
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager

from isostat._validate import check_int
from isostat.ensemble.task import _run_block

__all__ = ["WorkerPool", "POOL_START_SECONDS", "POOL_DISPATCH_SECONDS",
           "WORKER_THREAD_VARIABLES", "STEAL_WHILE_WARMING", "STEAL_RETRY_SECONDS"]

#: Thread counts of the libraries a worker may load, set to 1 in the environment the pool's
#: workers are spawned with (where the user has not set them): one process per core, so
#: a worker's own threads would only oversubscribe the cores.  They must be in the
#: environment *before* the worker starts: NumPy loads OpenBLAS (and sizes its thread
#: pool) when the worker unpickles its first function, before any initializer runs.
WORKER_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                           "NUMBA_NUM_THREADS")

#: Serialises the temporary change of ``os.environ`` while workers are spawned.
_SPAWN_LOCK = threading.Lock()


@contextmanager
def _single_threaded_environment():
    """``os.environ`` with :data:`WORKER_THREAD_VARIABLES` defaulted to 1, restored after.

    The spawned interpreter inherits the environment at ``Process.start``; the
    parent's own libraries are already loaded and do not read it again.
    """
    with _SPAWN_LOCK:
        added = [k for k in WORKER_THREAD_VARIABLES if k not in os.environ]
        for k in added:
            os.environ[k] = "1"
        try:
            yield
        finally:
            for k in added:
                os.environ.pop(k, None)


#: How the pool's workers start: ``"forkserver"`` (on Linux, where a worker can die with the
#: server it was forked from, :func:`_die_with_parent`) or ``"spawn"``.  A spawned worker is a
#: fresh interpreter that imports NumPy, numba and SciPy's linear algebra (numba's CPU target
#: loads its registries, and with them ``scipy.linalg``, on the first kernel a process
#: loads): about 1.0 s of CPU per worker, measured on the 2-core development machine (load
#: 2-5: a worker's CPU up to its first block of figure 7 1.03-1.08 s spawned, 0.35-0.49 s
#: forked from a server that had imported :data:`FORK_SERVER_PRELOAD`; 6 blocks of
#: figure 7's ForceDistributionTask on 2 workers done 2.3-3.1 s after the pool started
#: against 1.3-1.7 s).  The fork server (multiprocessing's, one per process) pays those
#: imports once, before it forks any worker, and can start before the pool does
#: (:func:`start_fork_server`): every worker is then a fork of a warm, single-threaded
#: process.  Where the server cannot serve a pool exactly as a spawned start would (it was
#: started by other code, or with another environment: a forked worker has the server's
#: environment, not the parent's of now), the pool spawns its workers.
WORKER_START_METHOD = "forkserver" if sys.platform.startswith("linux") else "spawn"
#: Modules the fork server imports before it forks workers: third-party only (the server
#: finds modules on its own default ``sys.path``, which need not be this process's, so it
#: never imports isostat: a worker must import isostat as a spawned one would, from this
#: process's ``sys.path``); the numba modules are those numba's CPU target imports when
#: it first loads a kernel (``scipy.linalg`` among them, through ``numba.np.linalg``).
FORK_SERVER_PRELOAD = ("numpy", "numba", "scipy.linalg", "numba.np.linalg", "numba.np.arraymath",
                       "numba.np.arrayobj", "numba.np.npyimpl", "numba.np.npdatetime",
                       "numba.np.random.generator_methods",
                       "numba.np.polynomial.polynomial_functions", "numba.cpython.unicode",
                       "numba.typed.typeddict", "numba.typed.typedlist",
                       "numba.experimental.jitclass", "numba.core.typing.npydecl")
#: The fork server this module started: ``{"pid": ..., "env": os.environ it was started
#: with}`` (only this module's server is used, and only with that environment).
_FORK_SERVER: dict = {}
_FORK_SERVER_LOCK = threading.Lock()


def start_fork_server() -> bool:
    """Start the pool's fork server now, in the background (:data:`WORKER_START_METHOD`), so
    that its imports run while this process works on (``isostat reproduce`` calls it before
    it imports the figures).  Returns whether a server this module can use is running.
    Call it from the thread that will start the pools (the main thread): the server dies
    with that thread (``PR_SET_PDEATHSIG``, :func:`_fork_server_context`)."""
    return _fork_server_context() is not None


def _fork_server_context():
    """The ``forkserver`` context if its server serves this process's pools exactly as a
    spawned start would (started now if none runs), else ``None`` (then spawn).

    Exactly: the server was started by this module with the environment a spawned worker
    would get now (:func:`_single_threaded_environment`).  The server is started with
    :data:`FORK_SERVER_PRELOAD`; it runs until this process and every worker forked from it
    have ended (its "alive" pipe).  Each worker closes its copy of that pipe
    (:func:`_worker_init`), so the server ends with this process, and the workers with the
    server (their parent death signal): a killed parent takes its workers with it, even
    inside a compiled kernel.
    """
    if WORKER_START_METHOD != "forkserver":
        return None
    import multiprocessing as mp
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    if server is None or not hasattr(server, "_forkserver_pid"):
        return None                       # another multiprocessing than CPython 3.11-3.14's
    with _FORK_SERVER_LOCK, _single_threaded_environment():
        env = dict(os.environ)
        running = server._forkserver_pid
        if running is None and not _FORK_SERVER:
            ctx = mp.get_context("forkserver")
            ctx.set_forkserver_preload(list(FORK_SERVER_PRELOAD))
            forkserver.ensure_running()
            _FORK_SERVER.update(pid=server._forkserver_pid, env=env)
            return ctx
        if (running is not None and running == _FORK_SERVER.get("pid")
                and env == _FORK_SERVER["env"]):
            forkserver.ensure_running()          # restarts it if it died (same preload)
            if server._forkserver_pid != _FORK_SERVER["pid"]:
                # a new server, started with today's environment (equal to the recorded one)
                _FORK_SERVER["pid"] = server._forkserver_pid
            return mp.get_context("forkserver")
        return None


def _worker_ready() -> int:
    """The warm-up call of a new worker: load NumPy and numba now, return the pid."""
    import numba  # noqa: F401  (the import every block needs, paid while the parent works)

    return os.getpid()


def _worker_init() -> None:
    # One process per core: numba's own threads would only oversubscribe the cores.
    os.environ["NUMBA_NUM_THREADS"] = "1"
    # A worker forked by the fork server holds the write end of the server's "alive" pipe
    # (to start servers' children of its own, which it never does): closed, so that the
    # server ends when the process that started it does, and the workers with the server.
    _release_fork_server()
    if mp_start_method() == "forkserver":
        _numba_without_process_lock()
    # The first exit handler registered runs last: every other one (coverage, a task's own)
    # still runs, and then the worker leaves without tearing down its modules.
    atexit.register(_leave_without_teardown)
    # Ctrl-C reaches the whole process group: the parent stops the workers
    # (WorkerPool.terminate); a worker's own KeyboardInterrupt would only print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()


def mp_start_method() -> str:
    """This process's multiprocessing start method (a worker's is its pool's)."""
    import multiprocessing as mp

    return mp.get_start_method(allow_none=True) or ""


def _numba_without_process_lock() -> None:
    """A forked worker's numba initialises its threading layer without a multiprocessing lock,
    as a spawned worker's does.

    numba guards that initialisation with a lock of the default context where the start
    method's name contains "fork" -- also ``"forkserver"``, where the lock is a named
    semaphore: a worker stopped by :meth:`WorkerPool.terminate` never unlinks it, and the
    resource tracker warns of a leaked semaphore at exit.  The lock guards state shared
    with a forking parent; a fork server's workers share none (the server never starts
    numba's threads), so, as under spawn, none is needed.
    """
    try:
        from numba.np.ufunc import parallel
    except ImportError:  # pragma: no cover - numba is a dependency
        return
    if getattr(parallel, "_backend_init_process_lock", 0) is None and hasattr(parallel, "_nop"):
        parallel._backend_init_process_lock = parallel._nop()


def _release_fork_server() -> None:
    """Close this (forked) worker's copy of the fork server's "alive" pipe, if it has one."""
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    fd = getattr(server, "_forkserver_alive_fd", None)
    if fd is None or getattr(server, "_forkserver_pid", None) is not None:
        return                  # no server inherited (a spawned worker), or this one started it
    try:
        os.close(fd)
    except OSError:
        pass
    server._forkserver_alive_fd = None


def _leave_without_teardown() -> None:
    """A pool worker's last exit handler: flush its streams, then ``os._exit(0)``.

    A worker reaches interpreter exit only when the pool shuts it down, its work
    done and its results sent (a worker that fails dies on its own, or is terminated).  The
    interpreter's teardown of numba's and LLVM's module state would then take 0.3-0.5 s
    per worker (measured on the 2-core development machine) that ``WorkerPool.close``
    waits for -- serial time at the end of every pooled command (the command itself
    leaves the same way, :func:`isostat.cli.console_main`).  Multiprocessing has
    already run its own clean-up (finalizers, queues) before the interpreter exits.
    Under ``coverage`` the normal exit is kept (its data are saved by a handler that
    registered before this one, so would run after it).
    """
    if "coverage" in sys.modules:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    os._exit(0)


#: Seconds between two looks of the portable parent watch.
PARENT_POLL_SECONDS = 0.25


def _die_with_parent() -> None:
    """Make this (worker) process exit as soon as its parent is gone, however it ended.

    A SIGKILLed or SIGTERMed parent runs no clean-up, so its pool workers would
    live on, holding memory and the parent's stdout (a pipeline reading it
    would wait forever).  Two guards: on Linux ``prctl(PR_SET_PDEATHSIG,
    SIGKILL)``, immediate even inside a compiled kernel that holds the GIL;
    everywhere a daemon thread that polls ``os.getppid()`` (a re-parented
    orphan sees another parent pid).  PDEATHSIG fires when the *thread* that
    started the worker ends, so pools must be created from a long-lived
    thread (the main thread here).
    """
    import threading

    parent = os.getppid()
    if parent <= 1:                       # already orphaned before we got here
        os._exit(1)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent:            # the parent died while we armed the guard
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="isostat-parent-watch", daemon=True).start()


#: Wall time to start the local pool: spawn interpreters that import NumPy, numba
#: and isostat and load the cached kernels (0.8-1.1 s measured on the 2-core
#: development machine, more while it is busy).
POOL_START_SECONDS = 1.5
#: Per-run cost of shipping blocks to a started pool and collecting them.
POOL_DISPATCH_SECONDS = 0.05
#: Whether the thread waiting for a batch takes blocks while the pool warms up
#: (:func:`_run_many_on_pool`); off (the default), every block goes to the pool.  Off by
#: default because it gained nothing measurable (figure 7 of the quick preset, 2 workers,
#: quiet: 9.9 s with it against 10.4 s without, paired ratio 0.995: while the pool starts
#: both cores are already busy with the workers' imports and the parent's own work) and
#: because the cancelled futures it leaves in a process pool make CPython 3.11's
#: ``terminate_broken`` raise ``InvalidStateError`` (a traceback on stderr) when an
#: interrupted run stops its pool.
STEAL_WHILE_WARMING = False
#: While another thread of this process computes a block taken from a warming pool, how
#: long a second thread waits for its own blocks before it looks again (only one thread
#: computes taken blocks at a time: a second one would only share the GIL with it).
STEAL_RETRY_SECONDS = 0.02


def _pool_block(task, seed: int, start: int, stop: int, threads: int | None = None):
    """A block run on a pool worker: ``(the worker's pid, the block's state)``.

    The pid tells the parent which workers have run a block (so are warm: imports
    done, the task's kernels loaded), see :attr:`WorkerPool.warm`.
    """
    return os.getpid(), _run_block(task, seed, start, stop, threads)


class WorkerPool:
    """A local process pool, started on first use and shared by many ensembles.

    Workers are spawned interpreters (numba's thread pool is not fork-safe),
    each running the serial kernels with one numba thread.  Passed as
    ``run_ensemble(..., pool=pool)`` to many ensembles, it is started at most
    once; used as a context manager it is shut down on exit (it sets no
    default: ``with engine(...)`` is the one context that does).

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: all cores).

    Examples
    --------
    >>> from isostat.ensemble import run_ensemble          # doctest: +SKIP
    >>> from isostat.lattice import SusceptibilityTask     # doctest: +SKIP
    >>> with WorkerPool(workers=2) as pool:      # doctest: +SKIP
    ...     for H in (50, 100):
    ...         run_ensemble(SusceptibilityTask(H, H), 64, seed=1, pool=pool)
    """

    def __init__(self, workers: int | None = None):
        self.workers = (check_int("workers", workers, minimum=1) if workers is not None
                        else os.cpu_count() or 1)
        self._executor = None
        self._ready: list = []
        #: pids of the workers that have returned a block (see :attr:`warm`)
        self._warm_pids: set = set()
        #: held by the one thread of this process computing a block taken from the pool
        self._steal_lock = threading.Lock()
        #: blocks submitted and not yet finished (or cancelled), and its change's condition;
        #: the executor's generation (a stopped executor's late futures are not counted)
        self._outstanding = 0
        self._outstanding_changed = threading.Condition()
        self._generation = 0

    @property
    def started(self) -> bool:
        return self._executor is not None

    @property
    def warm(self) -> bool:
        """Whether every worker has returned a block since the pool started.

        Until then some worker is still spawning, importing NumPy, numba and the
        task's modules, or loading the task's compiled kernels (its first block
        takes that much longer), and this process takes not-yet-dispatched blocks
        itself (:func:`_run_many_on_pool`).
        """
        return self.started and len(self._warm_pids) >= self.workers

    @property
    def idle_workers(self) -> int:
        """Workers of a started pool that no submitted block is waiting for: the workers minus
        the blocks submitted by :func:`_run_many_on_pool` and not yet finished (0 when the
        pool is not started)."""
        if not self.started:
            return 0
        with self._outstanding_changed:
            return max(0, self.workers - self._outstanding)

    def wait_for_blocks(self, timeout: float) -> None:
        """Wait until a block is submitted or finishes, or ``timeout`` seconds."""
        with self._outstanding_changed:
            self._outstanding_changed.wait(timeout)

    def _count_block(self, delta: int, generation: int | None = None) -> None:
        with self._outstanding_changed:
            if generation is None or generation == self._generation:
                self._outstanding += delta
            self._outstanding_changed.notify_all()

    def _block_submitted(self, future) -> None:
        """Count ``future``'s block until it is finished, failed or cancelled."""
        with self._outstanding_changed:
            generation = self._generation
        self._count_block(+1, generation)
        future.add_done_callback(lambda _f: self._count_block(-1, generation))

    def _forget_blocks(self) -> None:
        """The executor is stopped: its blocks no longer count."""
        with self._outstanding_changed:
            self._generation += 1
            self._outstanding = 0
            self._outstanding_changed.notify_all()

    def executor(self):
        """The ``concurrent.futures`` executor, started now if it is not yet.

        All ``workers`` processes are spawned at once (each given a warm-up call
        that loads NumPy and numba), in an environment with one thread per
        library (:data:`WORKER_THREAD_VARIABLES`); this returns without waiting
        for them to be ready.
        """
        if self._executor is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            context = _fork_server_context() or mp.get_context("spawn")
            with _single_threaded_environment():
                executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                               initializer=_worker_init)
                # Every worker now, under the environment above.  Such a pool starts a
                # process per submit while none is idle: a forked worker is idle within
                # milliseconds, so the submits alone could start fewer (CPython's own
                # launch, for a pool none has been submitted to, starts them all).
                launch = getattr(executor, "_launch_processes", None)
                if launch is not None:
                    launch()
                self._ready = [executor.submit(_worker_ready) for _ in range(self.workers)]
            self._executor = executor
        return self._executor

    def start(self) -> WorkerPool:
        """Start the workers now (in the background) rather than on first use."""
        self.executor()
        return self

    def terminate(self) -> None:
        """Stop the workers now, running blocks included (an interrupt must not wait for them).

        ``shutdown(wait=True)`` waits for every running block, seconds at large
        sizes; the workers are SIGTERMed (SIGKILLed if still alive after a
        second) and the pool is started afresh on next use.
        """
        executor, self._executor = self._executor, None
        self._warm_pids = set()
        self._forget_blocks()               # the futures left are cancelled or broken
        if executor is None:
            return
        processes = list((getattr(executor, "_processes", None) or {}).values())
        for proc in processes:
            proc.terminate()
        deadline = time.monotonic() + 1.0
        for proc in processes:
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)
        # The executor's manager thread sees the dead workers and cleans up (it closes the
        # call queue's read end, which ends the queue's feeder thread); the queues'
        # semaphores are then released here, else the resource tracker warns of leaked
        # semaphores when the command leaves with os._exit.
        calls = getattr(executor, "_call_queue", None)       # shutdown() forgets them
        results = getattr(executor, "_result_queue", None)
        manager = getattr(executor, "_executor_manager_thread", None)
        executor.shutdown(wait=False, cancel_futures=True)
        if manager is not None:
            manager.join(1.0)
        feeder = getattr(calls, "_thread", None)
        if feeder is not None:
            feeder.join(1.0)
        _release_semaphores(calls, results)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
            self._warm_pids = set()
            self._forget_blocks()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()



def _release_semaphores(*queues) -> None:
    """Unlink the named semaphores of ``queues`` now (their users are dead).

    They are released when the queues are garbage-collected, or at interpreter exit;
    the command leaves with ``os._exit`` while the interrupted frames may still hold
    them, and the resource tracker would warn of "leaked semaphore objects".
    """
    from multiprocessing import util

    locks = {id(lock) for q in queues if q is not None
             for lock in (getattr(q, "_rlock", None), getattr(q, "_wlock", None),
                          getattr(q, "_sem", None)) if lock is not None}
    for fin in list(getattr(util, "_finalizer_registry", {}).values()):
        ref = getattr(fin, "_weakref", None)
        obj = ref() if ref is not None else None
        if obj is not None and id(obj) in locks:
            try:
                fin()
            except Exception:  # pragma: no cover - already released
                pass


def _pool_pays(seconds_per_sample: float, samples_left: int, pool: WorkerPool) -> bool:
    """Whether ``samples_left`` samples should run on ``pool`` rather than in this process.

    A pool not yet started must win back its start-up; a started pool is
    always used (its start-up is paid, and while it computes this process is
    free for other work: the next figure stage, a plot).
    """
    if pool.workers <= 1 or samples_left < 1:
        return False
    if pool.started:
        return True
    if samples_left <= 1 or threading.current_thread() is not threading.main_thread():
        # Workers die with the thread that spawned them (PR_SET_PDEATHSIG): only the
        # main thread starts a pool; a thread of ``concurrently`` runs here instead.
        return False
    here = seconds_per_sample * samples_left
    return POOL_START_SECONDS + POOL_DISPATCH_SECONDS + here / min(pool.workers,
                                                                    samples_left) < here


def _run_adaptive(task, seed, pending, pool: WorkerPool, finished) -> None:
    """Run ``pending`` blocks here or on ``pool``, whichever the work estimate favours.

    The estimate is the task's ``estimated_sample_seconds()`` if it has one;
    otherwise the first block is run here and timed.  Where a block runs never
    changes the result (the merge is exact).
    """
    pending = list(pending)
    estimate = getattr(task, "estimated_sample_seconds", None)
    if pool.started and pool.workers > 1:
        per_sample = math.nan                # a started pool takes every block: no estimate
    elif estimate is not None:
        per_sample = float(estimate())
    elif pending:
        start, stop = pending.pop(0)
        t0 = time.perf_counter()
        finished(_run_block(task, seed, start, stop))
        per_sample = (time.perf_counter() - t0) / (stop - start)
    n_left = sum(stop - start for start, stop in pending)
    if not pending or not _pool_pays(per_sample, n_left, pool):
        for start, stop in pending:
            finished(_run_block(task, seed, start, stop))
        return
    _run_on_pool(task, seed, pending, pool, finished)


def _run_on_pool(task, seed, pending, pool: WorkerPool, finished) -> None:
    """Run one ensemble's pending blocks on ``pool``: the one-job case of
    :func:`_run_many_on_pool` (same submission, interruption and cancellation)."""
    _run_many_on_pool([(task, seed, pending, finished)], pool)


def _block_order(jobs) -> list:
    """``(job, start, stop)`` of every pending block, the longest expected first.

    ``jobs`` are ``(task, seed, pending, finished)``.  Longest first keeps the
    last blocks short, so the workers finish together (the order never changes a
    result: the merge is exact).  A block of a task without
    ``estimated_sample_seconds`` counts as longest; ties keep the given order.
    """
    blocks = []
    for j, (task, _, pending, _) in enumerate(jobs):
        est = getattr(task, "estimated_sample_seconds", None)
        per_sample = math.inf if est is None else float(est())
        blocks += [(j, start, stop, per_sample * (stop - start)) for start, stop in pending]
    blocks.sort(key=lambda b: -b[3])
    return [(j, start, stop) for j, start, stop, _ in blocks]


def _run_many_on_pool(jobs, pool: WorkerPool) -> None:
    """Run the pending blocks of several ensembles at once on ``pool``.

    ``jobs`` are ``(task, seed, pending, finished)``; every block is submitted
    now (:func:`_block_order`, longest first) and each finished block is handed
    to its own ensemble's ``finished`` as it arrives.  While the pool is not
    :attr:`~WorkerPool.warm`, this thread takes the shortest block not yet
    dispatched to a worker (its future cancelled) and computes it here
    (:func:`_steal`): the workers take the longest from the front of the queue,
    this process the shortest from its back, until every worker has returned a
    block.  Who computes a block never changes it (its samples' seeds are fixed
    by their indices, the merge is exact).  An error in a block, here or on a
    worker, cancels the blocks not yet started and is raised; the blocks
    already finished have been handed to ``finished`` (so checkpointed).
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    executor = pool.executor()
    futures = {}                          # future -> (job, start, stop), in submission order
    try:
        for j, start, stop in _block_order(jobs):
            task, seed = jobs[j][0], jobs[j][1]
            fut = executor.submit(_pool_block, task, seed, start, stop, 1)
            pool._block_submitted(fut)
            futures[fut] = (j, start, stop)
        queue = list(futures)             # the workers take from its front, _steal from its back
        waiting = set(futures)
        retry = 0.0
        while waiting:
            stealing = STEAL_WHILE_WARMING and bool(queue) and not pool.warm
            done, waiting = wait(waiting, timeout=retry if stealing else None,
                                 return_when=FIRST_COMPLETED)
            for fut in done:
                pid, state = fut.result()
                pool._warm_pids.add(pid)
                jobs[futures[fut][0]][3](state)
            if done or not stealing:
                continue
            taken = _steal(pool, queue, waiting)
            # None: nothing left to take, or another thread is computing a taken block
            retry = STEAL_RETRY_SECONDS if taken is None else 0.0
            if taken is None:
                continue
            fut, lock = taken
            j, start, stop = futures[fut]
            try:
                state = _run_block(jobs[j][0], jobs[j][1], start, stop)
            finally:
                lock.release()
            jobs[j][3](state)
    except (KeyboardInterrupt, SystemExit):
        pool.terminate()            # running blocks are abandoned, not waited for
        raise
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _steal(pool: WorkerPool, queue: list, waiting: set):
    """``(future, lock)``: the last block of ``queue`` no worker has been given, its future
    cancelled (so no worker will run it) and removed from ``waiting``, with the pool's steal
    lock held (the caller computes it, then releases the lock); or ``None``.

    ``queue`` is the batch's futures in submission order.  The executor hands them to its
    workers from the front (a future is marked running once it is queued for a worker,
    and can then no longer be cancelled), so once the last one cannot be cancelled every
    one has been dispatched: ``queue`` is emptied and nothing is left to take.  ``None``
    with ``queue`` not empty: another thread holds the lock.
    """
    if not pool._steal_lock.acquire(blocking=False):
        return None
    while queue:
        fut = queue.pop()
        if fut not in waiting:            # finished (or taken) already
            continue
        if fut.cancel():
            waiting.discard(fut)
            return fut, pool._steal_lock
        queue.clear()                     # dispatched: so is every block before it
    pool._steal_lock.release()
    return None


def _connect_dask(scheduler: str, timeout: float):
    """A ``Client`` of the scheduler at ``scheduler``, or ``ConnectionError`` in one line.

    A refused port, an unreachable host and a service that accepts the
    connection but never speaks the Dask protocol all end after ``timeout``
    seconds (the handshake is bounded by the same timeout).
    """
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    import dask
    from distributed import Client
    from distributed.comm import connect

    async def probe() -> None:
        # distributed bounds the TCP connect but not the handshake read that follows:
        # a silent service would hang Client() for ever, so the whole exchange is bounded.
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout)
        await comm.close()

    _refused_fast(scheduler, timeout)
    try:
        with ThreadPoolExecutor(1) as ex:       # a fresh event loop, even inside a running one
            ex.submit(asyncio.run, probe()).result()
        with dask.config.set({"distributed.comm.timeouts.connect": f"{timeout}s"}):
            return Client(scheduler, timeout=timeout)
    except Exception as exc:  # refused, unreachable, silent or not speaking the protocol
        what = " ".join(str(exc).split()) or type(exc).__name__
        raise ConnectionError(f"no Dask scheduler answered at {scheduler!r} within {timeout:g} s "
                              f"(refused, unreachable or not a Dask scheduler: {what}); "
                              f"check --scheduler, or raise --scheduler-timeout") from None


def _refused_fast(scheduler: str, timeout: float) -> None:
    """A refused TCP port fails at once (distributed would retry it until the timeout)."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    if url.scheme != "tcp":
        return
    try:
        host, port = url.hostname, url.port
    except ValueError:
        raise ConnectionError(f"not a scheduler address: {scheduler!r} (expected "
                              f"tcp://HOST:PORT)") from None
    if not host or port is None:
        raise ConnectionError(f"not a scheduler address: {scheduler!r} (expected tcp://HOST:PORT)")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        raise ConnectionError(f"no Dask scheduler at {scheduler!r}: connection refused; check "
                              f"--scheduler") from None
    except OSError:
        return          # unreachable, DNS, timeout: distributed reports it within the timeout


def _run_dask(task, seed, pending, workers, scheduler, finished, retries,
              timeout: float = 10.0, client=None, dashboard: bool = False) -> None:
    if client is not None:           # an engine's client: shared, closed by the engine
        _submit_dask(client, task, seed, pending, finished, retries)
        return
    client, cluster = _dask_client(workers, scheduler, timeout, dashboard)
    try:
        _submit_dask(client, task, seed, pending, finished, retries)
    finally:
        client.close()
        if cluster is not None:
            _close_cluster(cluster)


def _close_cluster(cluster) -> None:
    """Close a cluster of :func:`_dask_client` and remove its temporary key files."""
    import shutil

    try:
        cluster.close()
    finally:
        keys = getattr(cluster, "_isostat_keys", None)
        if keys is not None:
            shutil.rmtree(keys, ignore_errors=True)


def _dask_client(workers, scheduler, timeout, dashboard: bool = False):
    """``(client, cluster)``: a new private ``LocalCluster`` (scheduler None) or a connection."""
    from distributed import Client

    cluster = None
    if scheduler is None:
        cluster = _private_local_cluster(workers or os.cpu_count() or 1, dashboard)
        client = Client(cluster, security=cluster.security)
    else:
        client = _connect_dask(scheduler, timeout)
    return client, cluster


def _private_local_cluster(n_workers: int, dashboard: bool = False):
    """A ``LocalCluster`` only this process (and the workers it starts) can talk to.

    Every comm is mutual TLS with a temporary, in-memory certificate
    (``Security.temporary()``, ``require_encryption``): another local user who
    finds the port cannot connect, so cannot submit code.  The scheduler and the
    workers always start an HTTP server (``dashboard_address=None`` still binds
    8787); without ``dashboard`` it serves no routes and speaks TLS only, on a
    port chosen by the system.  With ``dashboard`` the scheduler's dashboard is
    on http://127.0.0.1:8787 (plain HTTP, readable by any local user).
    """
    import shutil
    import tempfile

    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    try:
        security = Security.temporary()
    except ImportError:
        raise ValueError("--dask needs the 'cryptography' package for its private (TLS) "
                         "local cluster: pip install 'isostat[dask]'") from None
    # The workers' HTTP servers (metrics only) always: TLS, no routes.  The scheduler's too,
    # unless the dashboard was asked for.  Key files live in a 0700 directory for the
    # cluster's life (a restarted worker loads them again); _close_cluster removes it.
    keys = tempfile.mkdtemp(prefix="isostat-dask-")
    cert, key = os.path.join(keys, "cert.pem"), os.path.join(keys, "key.pem")
    for path, text in ((cert, security.tls_scheduler_cert), (key, security.tls_scheduler_key)):
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
    private_http = {"distributed.scheduler.dashboard.tls.cert": cert,
                    "distributed.scheduler.dashboard.tls.key": key}
    worker_config = {**private_http, "distributed.worker.http.routes": []}
    scheduler_config = {} if dashboard else {**private_http,
                                             "distributed.scheduler.http.routes": []}
    try:
        with dask.config.set(scheduler_config):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   protocol="tls", host="127.0.0.1", security=security,
                                   dashboard_address="127.0.0.1:8787" if dashboard
                                   else "127.0.0.1:0",
                                   scheduler_kwargs={"dashboard": dashboard},
                                   config=worker_config,      # to every Nanny, for its worker
                                   env={"NUMBA_NUM_THREADS": "1"})
    except BaseException:
        shutil.rmtree(keys, ignore_errors=True)
        raise
    cluster._isostat_keys = keys
    return cluster


def _submit_dask(client, task, seed, pending, finished, retries) -> None:
    from distributed import as_completed

    futures = [client.submit(_run_block, task, seed, start, stop, 1, pure=False,
                             retries=retries, key=f"isostat-block-{seed}-{start}-{stop}-"
                                                  f"{os.getpid()}-{time.time_ns()}")
               for start, stop in pending]
    try:
        for fut in as_completed(futures):
            finished(fut.result())
    except BaseException:
        for fut in futures:          # a shared client outlives this ensemble: free its work
            fut.cancel()
        raise



def _run_many_dask(client, jobs, retries) -> None:
    """The pending blocks of several ensembles (``(task, seed, pending, finished)``) on one client."""
    from distributed import as_completed

    futures = {}
    for j, start, stop in _block_order(jobs):
        task, seed = jobs[j][0], jobs[j][1]
        fut = client.submit(_run_block, task, seed, start, stop, 1, pure=False, retries=retries,
                            key=f"isostat-block-{seed}-{start}-{stop}-{os.getpid()}-"
                                f"{time.time_ns()}-{j}")
        futures[fut] = j
    try:
        for fut in as_completed(list(futures)):
            jobs[futures[fut]][3](fut.result())
    except BaseException:
        for fut in futures:          # a shared client outlives this batch: free its work
            fut.cancel()
        raise
