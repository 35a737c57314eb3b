"""SIGINT (Ctrl-C) and SIGTERM during a run or a sweep: stop cleanly, keep the rows.

A Python exception must never be raised inside an FMU's own Python code (pythonfmu turns
it into fmi2Fatal without releasing the GIL state; see docs/fmu-conventions.md), and the
default SIGINT handler raises KeyboardInterrupt wherever the main thread happens to be,
often inside an FMU's ``do_step``. So within :func:`handle_signals` the handlers only
*record* the signal; the master polls :func:`requested` between chunks of at most
:data:`CHECK_EVERY` steps (``run_system``) and between the cases of a sweep, stops there,
and the result is kept with ``status == "interrupted"`` and the time reached. The
command line (``gyrobot run``) installs the handlers, writes what was recorded and exits
with 128 + the signal's number (130 for SIGINT, 143 for SIGTERM).

From Python::


    with handle_signals():
        result = run_system(system)      # Ctrl-C: result.status == "interrupted"

Without :func:`handle_signals` Python's own handling applies (KeyboardInterrupt).

:func:`stop_when` makes one thread stop as for a signal when a condition comes true (a
Dask task whose client is gone); :func:`leave` ends the process at once once its work
is done and its files are written (the console script after every command).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

#: the master polls for a signal at least every this many steps
CHECK_EVERY = 1000
#: the defaults [s] of ``simulation.step_timeout`` / ``case_timeout`` and of ``gyrobot run
#: --step-timeout`` / ``--case-timeout`` (orchestrator.cosim.supervise): how long one FMI
#: call, and one run, may take before its process is killed; 0: no limit
STEP_TIMEOUT, CASE_TIMEOUT = 60.0, 0.0

_pending: int | None = None
_here = threading.local()  # .stop: this thread's stop_when check, if any


def requested() -> int | None:
    """The signal received within :func:`handle_signals`, if any.

    Returns
    -------
    int or None
        The number of the first signal recorded since the block was entered (or since
        :func:`clear`), kept after the block ends; else, in a thread within
        :func:`stop_when` whose check has come true, its signal; None otherwise.
    """
    if _pending is not None:
        return _pending
    stop = getattr(_here, "stop", None)
    return stop() if stop is not None else None


@contextlib.contextmanager
def stop_when(check, signum: int = signal.SIGTERM):
    """Within the block, in this thread only, stop as for ``signum`` once ``check()``
    is true: :func:`requested` returns ``signum`` from then on (a Dask task whose client
    is gone, :mod:`orchestrator.sweep.executors`; the supervision of its case then tells
    the case's child and kills it if it does not return, as for a signal).

    Parameters
    ----------
    check : callable
        ``check()`` -> bool, called by each :func:`requested` of this thread until it
        returns True (keep it cheap: the supervision asks every 0.05 s).
    signum : int, optional
        The signal it stands for.

    Yields
    ------
    None
    """
    hit = []

    def stop():
        if not hit and check():
            hit.append(signum)
        return hit[0] if hit else None

    previous = getattr(_here, "stop", None)
    _here.stop = stop
    try:
        yield
    finally:
        _here.stop = previous


def signal_name(signum: int) -> str:
    """The name of a signal, for messages.

    Parameters
    ----------
    signum : int
        A signal number.

    Returns
    -------
    str
        ``"SIGINT"``, ``"SIGTERM"``, ...; ``"signal <signum>"`` for a number that is not
        a known signal.
    """
    try:
        return signal.Signals(signum).name
    except ValueError:  # pragma: no cover - not a known signal number
        return f"signal {signum}"


def _record(signum, _frame):
    global _pending
    if _pending is None:
        _pending = signum


@contextlib.contextmanager
def handle_signals(signals=(signal.SIGINT, signal.SIGTERM)):
    """Record SIGINT / SIGTERM instead of acting on them, for the ``with`` block.

    Parameters
    ----------
    signals : tuple of int, optional
        The signals recorded; others keep their handlers.

    Yields
    ------
    None
        Within the block a signal of ``signals`` only sets :func:`requested` (the first
        one wins); no KeyboardInterrupt is raised. The pending signal is cleared on
        entry and kept on exit; the previous handlers are restored on exit. Outside the
        main thread (where Python allows no handler) the block runs with nothing
        changed.
    """
    global _pending
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _pending = None
    previous = {s: signal.signal(s, _record) for s in signals}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def clear() -> None:
    """Forget a recorded signal, and this thread's :func:`stop_when` check (a forked
    child's): :func:`requested` returns None until the next one."""
    global _pending
    _pending = None
    _here.stop = None


def leave(code: int) -> None:
    """End this process at once with ``code``, its work done and its files written (the
    console script's end, :func:`orchestrator.cli.main.main`; also after an interrupt):
    the exit handlers run (:mod:`atexit`: the extracted FMUs' folders removed, the logs
    flushed, a pool's processes joined), standard output and error are flushed, then
    ``os._exit``. What is skipped is the interpreter's finalization -- every module's
    objects torn down one by one -- which takes 0.2-0.7 s with pandas, pyarrow, matplotlib
    or dask loaded (docs/benchmarks.md): a third of what a user waits for after Ctrl-C,
    a quarter of a one-step run.

    Returns (and does nothing) while a thread that is not a daemon still runs: Python's
    own exit then waits for it as usual.

    Parameters
    ----------
    code : int
        The exit status.
    """
    main = threading.main_thread()
    if any(t is not main and not t.daemon and t.is_alive() for t in threading.enumerate()):
        return
    import atexit

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


__all__ = ["CASE_TIMEOUT", "CHECK_EVERY", "STEP_TIMEOUT", "clear", "handle_signals",
           "leave", "requested", "signal_name", "stop_when"]
