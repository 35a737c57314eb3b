"""Where an experiment's cases run: ``serial``, ``processes`` (the command line's
default) or ``dask``, behind one interface.

>>> from orchestrator.sweep.executors import make_executor
>>> from orchestrator.sweep.runner import run_case
>>> with make_executor("processes", workers=2) as ex:
...     for index, outcome in ex.map_unordered(run_case, [(case, spec) for case in cases]):
...         ...  # outcome: a CaseOutcome, or the exception the executor raised for it

:meth:`Executor.map_unordered` yields ``(index into tasks, result)`` as each task
finishes, in completion order; ``result`` is what ``fn(*task)`` returned, or the
exception the *executor* raised for it (a worker process that died, a lost Dask
worker): :func:`orchestrator.sweep.runner.run_case` itself never raises, it returns a
failed outcome.

- ``serial``: in this process, one case after the other.
- ``processes``: a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers``
  processes (default: the CPUs this process may use), started with the ``forkserver``
  context where the platform has it (``spawn`` elsewhere), not ``fork``, which would
  copy a parent that may hold loaded FMUs, an embedded interpreter's state or another
  thread's locks; except from :meth:`ProcessExecutor.warm_up` in a process that has
  loaded nothing yet and runs one thread (the command line): then ``fork``. pythonfmu
  FMUs run inside the one Python interpreter of their process, so threads would not step
  two of them at once: processes do.
- ``dask``: a :class:`distributed.Client` of the cluster at ``scheduler``
  (``tcp://host:8786``), or of a :class:`distributed.LocalCluster` started here
  (``processes=True``, ``n_workers=workers``, ``threads_per_worker=1``) when none is
  given. Workers of a remote cluster need gyrobot installed and the FMU files at the same
  paths (a shared file system); the results come back to this process, which writes them.

FMUs are extracted once per worker process, not once per case
(:mod:`orchestrator.cosim.extracted`). A case still instantiates, initialises and frees
its own FMU instances.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator

#: the executor names of ``gyrobot run --executor``
EXECUTORS = ("serial", "processes", "dask")


# -- executors ---------------------------------------------------------------------------------
def default_workers() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


class Executor:
    """Runs tasks ``fn(*task)``; see the module docstring. A context manager: leaving it
    calls :meth:`close`."""

    name = "executor"
    workers = 1

    def map_unordered(self, fn: Callable, tasks: Iterable[tuple]) -> Iterator[tuple[int, object]]:
        """Run ``fn(*task)`` for every task, yielding each result as it finishes.

        Parameters
        ----------
        fn : callable
            The function to run (picklable for ``processes`` and ``dask``).
        tasks : iterable of tuple
            The positional arguments of each call.

        Yields
        ------
        tuple of (int, object)
            ``(index into tasks, result)`` in completion order; ``result`` is what
            ``fn(*task)`` returned, or the exception raised for that task (by ``fn`` or
            by the executor, e.g. a worker process that died). Leaving the loop early
            cancels the tasks not yet started.
        """
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (pending tasks are cancelled)."""

    def describe(self) -> str:
        return f"{self.name}, {self.workers} worker(s)"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SerialExecutor(Executor):
    name = "serial"

    def map_unordered(self, fn, tasks):
        """See :meth:`Executor.map_unordered` (parameters and results)."""
        for i, task in enumerate(tasks):
            try:
                yield i, fn(*task)
            except Exception as exc:
                yield i, exc

    def close(self):
        from orchestrator.cosim import extracted

        extracted.clear()


def _mp_context():
    import multiprocessing

    # The forkserver is started as `python -c ...`, which puts the current folder first on
    # its sys.path (CPython 3.11 ignores the parent's sys.path there): from a folder that
    # holds another checkout's orchestrator/ or fmus/, the workers would import that
    # code. PYTHONSAFEPATH (Python >= 3.11) keeps the current folder off the path.
    os.environ.setdefault("PYTHONSAFEPATH", "1")
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        # the server imports these once; each worker forked from it starts ready
        ctx.set_forkserver_preload(["orchestrator.sweep.executors",
                                    "orchestrator.sweep.runner"])
        return ctx
    return multiprocessing.get_context("spawn")


def _fork_is_safe() -> bool:
    """Whether this process may fork a pool's workers: the platform has ``fork`` and this
    thread is its only Python thread (a thread holding a lock at the fork would leave it
    held in the workers). :meth:`ProcessExecutor.warm_up` is called before any FMU is
    loaded (the command line calls it first), so no FMU's state is copied."""
    import multiprocessing
    import threading

    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def _record_signals() -> None:
    """Workers record SIGINT and SIGTERM (:mod:`orchestrator.interrupt`) instead of acting
    on them: a terminal's Ctrl-C reaches the whole process group, and a
    KeyboardInterrupt must not be raised inside an FMU's Python code; the case running
    stops at its next check (its supervised child is told, and killed if it does not
    return within ``GRACE``) and comes back "interrupted" with its rows. The parent
    forwards a signal it gets alone (``kill``) to the workers (:func:`_record_interrupt`).
    (Only the main thread may set a handler; elsewhere this does nothing.) On Linux a
    worker dies with its parent (``PR_SET_PDEATHSIG``), and its case's child with it."""
    import signal
    import threading

    from orchestrator import interrupt

    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, interrupt._record)
    _die_with_parent()


def _record_interrupt(signum: int) -> int:
    """In a worker: record ``signum`` as its handler would (the parent's forwarding of
    a signal to a dask worker); returns the worker's pid."""
    from orchestrator import interrupt

    interrupt._record(signum, None)
    return os.getpid()


def _clear_interrupt() -> None:
    """In a worker: forget a recorded signal (after the sweep it stopped)."""
    from orchestrator import interrupt

    interrupt.clear()


#: seconds between two looks at the interrupt while the sweep waits for its cases
WAIT = 0.1


def _die_with_parent() -> None:
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _worker_init(main_pid: int) -> None:
    """A ``processes`` worker: :func:`_record_signals`, and a thread that ends the worker
    within a second of the process that started the sweep (its parent is the forkserver,
    which outlives a SIGKILLed sweep): the case's supervised child dies with it."""
    import threading
    import time

    _record_signals()

    def watch():
        while True:
            time.sleep(0.5)
            try:
                os.kill(main_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except OSError:  # not ours to signal: it exists
                pass

    threading.Thread(target=watch, daemon=True, name="gyrobot-parent-watch").start()


def _dask_signals_plugin():
    """A Dask worker plugin that makes every worker process of a local cluster -- also
    one restarted by its nanny -- record SIGINT and SIGTERM, as the ``processes`` workers
    do (:func:`_record_signals`): without it a terminal's Ctrl-C kills the workers
    mid-case (inside an FMU's Python) and the sweep waits for results that never come.
    It also makes the worker process leave at once when it ends (:func:`_leave_at_exit`)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class RecordSignals(WorkerPlugin):
        name = "gyrobot-record-signals"

        def setup(self, worker):
            _record_signals()
            _leave_at_exit()

    return RecordSignals()


def _leave_at_exit() -> None:
    """In a local cluster's worker process: once its worker has closed and Python
    exits, run the other exit handlers, then ``os._exit(0)``, skipping the
    interpreter's finalization (0.3-0.7 s with pandas and pyarrow loaded, which the
    cluster's close waits for: docs/benchmarks.md, "Ctrl-C and SIGTERM"). The worker
    has nothing left to write by then: its results went to the scheduler."""
    import atexit

    from orchestrator import interrupt

    def leave():
        atexit.unregister(leave)
        interrupt.leave(0)  # the handlers registered before this one, then os._exit

    atexit.register(leave)


class ProcessExecutor(Executor):
    name = "processes"

    def __init__(self, workers: int | None = None):
        self.workers = int(workers or default_workers())
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1 (got {workers})")
        self._pool = None

    def map_unordered(self, fn, tasks):
        """See :meth:`Executor.map_unordered` (parameters and results). While it waits it
        looks at :func:`orchestrator.interrupt.requested` every :data:`WAIT` seconds and
        forwards a signal this process got to the workers (once)."""
        from concurrent.futures import ProcessPoolExecutor

        tasks = list(tasks)
        if not tasks:
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=min(self.workers, len(tasks)),
                                             mp_context=_mp_context(),
                                             initializer=_worker_init,
                                             initargs=(os.getpid(),))
        from concurrent.futures import FIRST_COMPLETED, wait

        from orchestrator import interrupt

        futures = {self._pool.submit(fn, *task): i for i, task in enumerate(tasks)}
        pending, forwarded = set(futures), False
        try:
            while pending:
                done, pending = wait(pending, timeout=WAIT, return_when=FIRST_COMPLETED)
                for fut in done:
                    exc = fut.exception()
                    yield futures[fut], (fut.result() if exc is None else exc)
                if interrupt.requested() is not None and not forwarded:  # a kill of
                    forwarded = True  # the parent alone: the workers' cases stop too
                    for proc in list(getattr(self._pool, "_processes", {}).values()):
                        with contextlib.suppress(Exception):
                            os.kill(proc.pid, interrupt.requested())
        finally:
            for fut in futures:
                fut.cancel()

    def warm_up(self) -> None:
        """Start the ``workers`` processes now; :meth:`map_unordered` then runs on them.

        Call it before any FMU is loaded, after importing what the workers run
        (``orchestrator.sweep.runner``). From a process that runs no other thread (the
        command line, before it loads the experiment: :func:`_fork_is_safe`), the workers
        are forked from it at once: they start with gyrobot, numpy, pandas and pyarrow in
        memory, where the forkserver would import them all again (about a second of CPU,
        docs/benchmarks.md). Otherwise the forkserver starts them from a background thread
        while the caller loads the cases."""
        import threading
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is not None:
            return
        if _fork_is_safe():
            import multiprocessing
            import warnings

            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             mp_context=multiprocessing.get_context("fork"),
                                             initializer=_worker_init,
                                             initargs=(os.getpid(),))
            with warnings.catch_warnings():  # Python >= 3.12 warns of numpy's BLAS threads
                warnings.simplefilter("ignore", DeprecationWarning)
                self._pool.submit(os.getpid)  # a fork pool forks all its workers here
            return
        pool = self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                                mp_context=_mp_context(),
                                                initializer=_worker_init,
                                                initargs=(os.getpid(),))
        def start() -> None:
            with contextlib.suppress(RuntimeError):  # closed first (an invalid experiment)
                for _ in range(self.workers):
                    pool.submit(os.getpid)

        threading.Thread(target=start, daemon=True, name="gyrobot-pool-warm-up").start()

    def close(self):
        """Release the workers; after an interrupt, kill those still running a case
        (its child dies with its worker) instead of waiting for it."""
        from orchestrator import interrupt

        if self._pool is not None:
            if interrupt.requested() is not None:
                for proc in list(getattr(self._pool, "_processes", {}).values()):
                    with contextlib.suppress(Exception):
                        proc.kill()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _task_error(fut) -> BaseException:
    """The exception of a Dask future that did not finish (cancelled: a lost worker)."""
    try:
        exc = fut.exception()
    except BaseException as lost:  # noqa: BLE001 - CancelledError and the like
        exc = lost
    return exc if isinstance(exc, BaseException) else RuntimeError(f"task {fut.status}")


#: the states of a task on a Dask worker that no one wants any longer (its client is
#: gone -- the scheduler released its keys -- or cancelled it)
UNWANTED = ("cancelled", "released", "forgotten")


def _unwanted_check():
    """In a Dask task: ``check()``, true once the worker running it no longer wants it
    (:data:`UNWANTED`); None outside a Dask worker."""
    try:
        from distributed import get_worker
        from distributed.worker import thread_state

        worker, key = get_worker(), thread_state.key
    except (ImportError, ValueError, AttributeError):
        return None

    def check() -> bool:
        ts = worker.state.tasks.get(key)
        return ts is None or ts.state in UNWANTED

    return check


def _dask_task(fn, *task):
    """``fn(*task)`` on a Dask worker, stopped as for SIGTERM once its task is no longer
    wanted (:func:`_unwanted_check`; :func:`orchestrator.interrupt.stop_when`): a
    gyrobot killed with SIGKILL leaves no case running on a remote cluster's workers (the
    scheduler releases a lost client's keys; the case's supervision then kills its child
    within ``GRACE``) and the worker stays up for the next task. The worker logs it (a
    warning of ``distributed.worker.gyrobot``; a local cluster's are silenced)."""
    import logging
    import signal

    from orchestrator import interrupt

    check = _unwanted_check()
    if check is None:  # pragma: no cover - only run on Dask workers
        return fn(*task)

    def unwanted() -> bool:
        if not check():
            return False
        logging.getLogger("distributed.worker.gyrobot").warning(
            "gyrobot: case %s: its task is no longer wanted (its client is gone, or "
            "cancelled it): stopping the case as for SIGTERM",
            getattr(task[0], "id", "?") if task else "?")
        return True

    with interrupt.stop_when(unwanted, signal.SIGTERM):
        return fn(*task)


#: the Dask settings of the local cluster gyrobot starts (not of a ``--scheduler`` one):
#: no statistical profiler in its workers (by default each samples the stack of its running
#: task every 10 ms and folds the samples into a tree every second, for the dashboard,
#: which this cluster does not have); the event loops' "tick" every second instead of every
#: 20 ms (a diagnostic only: it times the loop's responsiveness for the dashboard and a
#: log line when a loop was blocked for over 3 s, which it still detects; at 50 Hz in the
#: scheduler, each nanny and each worker it cost 0.12 s of CPU per second of an idle
#: two-worker cluster, 0.05 s at 1 s; sweep_alpha on 2 workers: 39.1, 44.3, 30.0 ->
#: 31.8, 34.3, 24.7 s of CPU, 2026-12-17, load 3-7)
LOCAL_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                        "distributed.admin.tick.interval": "1s"}


class DaskExecutor(Executor):
    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - the extra is not installed
            raise RuntimeError("the dask executor needs dask.distributed: "
                               "pip install 'gyrobot[dask]'") from exc
        self.scheduler = scheduler
        self._cluster = None
        if scheduler:
            self._client = Client(scheduler)
        else:
            import logging

            import dask

            n = int(workers or default_workers())
            with dask.config.set(LOCAL_CLUSTER_CONFIG):  # the nannies pass it to the workers
                self._cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                             processes=True, dashboard_address=None,
                                             silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
            self._client.register_plugin(_dask_signals_plugin())
        self.workers = len(self._client.scheduler_info(n_workers=-1)["workers"]) \
            if scheduler else n

    def describe(self) -> str:
        where = self.scheduler or "a local cluster"
        return f"dask ({where}), {self.workers} worker(s)"

    def map_unordered(self, fn, tasks):
        """See :meth:`Executor.map_unordered` (parameters and results). A signal this
        process got (:func:`orchestrator.interrupt.requested`, looked at every
        :data:`WAIT` seconds) is recorded in every worker (once): their cases stop."""
        import threading

        tasks = list(tasks)
        if not tasks:
            return
        from orchestrator import interrupt

        futures = [self._client.submit(_dask_task, fn, *task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        ended = threading.Event()  # set by each future's end: the loop wakes at once
        for fut in futures:
            fut.add_done_callback(lambda _fut: ended.set())
        left, forwarded = set(futures), False
        try:
            while left:
                ended.wait(WAIT)
                ended.clear()
                for fut in [f for f in futures if f in left and f.done()]:
                    left.discard(fut)
                    # a failed task (a lost worker, an exception): its exception, never
                    # the (type, exception, traceback) tuple as_completed(with_results) gives
                    if fut.status == "finished":
                        yield index[fut.key], fut.result()
                    else:
                        yield index[fut.key], _task_error(fut)
                if interrupt.requested() is not None and not forwarded:
                    forwarded = True  # every worker records it: its case stops
                    with contextlib.suppress(Exception):
                        self._client.run(_record_interrupt, interrupt.requested())
        finally:
            self._client.cancel([f for f in futures if not f.done()])
            if forwarded and self.scheduler:  # a cluster's workers outlive this sweep:
                with contextlib.suppress(Exception):  # the next sweep's cases must run
                    self._client.run(_clear_interrupt)

    def close(self):
        with contextlib.suppress(Exception):
            self._client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()


def make_executor(name: str = "processes", workers: int | None = None,
                  scheduler: str | None = None) -> Executor:
    """An executor by name.

    Parameters
    ----------
    name : str
        ``"serial"``, ``"processes"`` or ``"dask"`` (:data:`EXECUTORS`).
    workers : int or None
        Worker processes (``processes``) or workers of the local Dask cluster; None:
        :func:`default_workers`. Unused by ``serial`` and with a ``scheduler``.
    scheduler : str or None
        The address of a running Dask scheduler (``tcp://host:8786``); only for ``dask``.

    Returns
    -------
    Executor
        A :class:`SerialExecutor`, :class:`ProcessExecutor` or :class:`DaskExecutor`.

    Raises
    ------
    ValueError
        For an unknown name, a ``scheduler`` without ``dask``, or ``workers`` < 1
        (``processes``).
    RuntimeError
        If ``dask`` is asked for and dask.distributed is not installed.
    """
    if scheduler and name != "dask":
        raise ValueError(f"--scheduler is for the dask executor (got executor {name!r})")
    if name == "serial":
        return SerialExecutor()
    if name == "processes":
        return ProcessExecutor(workers)
    if name == "dask":
        return DaskExecutor(workers, scheduler)
    raise ValueError(f"unknown executor {name!r} (executors: {', '.join(EXECUTORS)})")


__all__ = ["EXECUTORS", "DaskExecutor", "Executor", "ProcessExecutor", "SerialExecutor",
           "default_workers", "make_executor"]
