"""A function run in a supervised child process: what the child sends comes back as it
runs; its death, a hang or a timeout is reported, never suffered.

:func:`run_child` forks this process (after every import: the child starts in
milliseconds with gyrobot, numpy and the loaded system already in memory) and runs
``work(send)`` in the child. ``send(obj)`` pickles ``obj`` onto a pipe; the parent hands
each object to ``on_message`` as it arrives. Meanwhile the parent watches:

- the child's end: a normal exit after its last message, a signal (``SIGSEGV``,
  ``SIGABRT``, ...) or an exit status of its own (an ``exit()`` inside an FMU);
- the supervision record (:mod:`orchestrator.cosim.where`, in memory shared with the
  child): a call that has not returned within ``step_timeout`` seconds, a child that has
  not finished within ``case_timeout``: the child is killed (SIGKILL);
- SIGINT / SIGTERM recorded by :mod:`orchestrator.interrupt`: forwarded to the child,
  which records it and acts on at its next check; if it starts no new FMI call for
  :data:`GRACE` seconds meanwhile (an FMU that does not return) it is killed.

The child records SIGINT and SIGTERM as :mod:`orchestrator.interrupt` does (it ignores
SIGINT where its parent does: a sweep's worker), dies with its parent (Linux
``PR_SET_PDEATHSIG``) and leaves by
``os._exit``: none of the parent's exit handlers (the extracted FMUs' clean-up) runs in
it.
"""

from __future__ import annotations

import contextlib
import ctypes
import mmap
import os
import pickle
import select
import signal
import struct
import sys
import threading
import time as _time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

from orchestrator import interrupt as _interrupt
from orchestrator.cosim import where as _where
from orchestrator.cosim.native.lib import Where

#: seconds a child may go without starting a new FMI call after a forwarded signal
#: before it is killed (a call that does not return; a child making calls reaches its
#: next check)
GRACE = 0.5
#: seconds between two looks at the child
POLL = 0.05
_HEADER = struct.Struct("<Q")
_DONE = ("__done__",)  # the child's last message: work returned
_PARENT = [0]  # the pid that forks (the child keeps the parent's objects frozen)


@dataclass
class ChildEnd:
    """How a supervised child ended.

    ``kind``: "ok" (exited 0 after ``work`` returned), "died" (a signal), "exited" (an
    exit status of its own before ``work`` returned), "step-timeout", "case-timeout",
    "interrupted" (killed after the grace period of a forwarded signal); ``text``: the
    words of a report; ``record``: a copy of the supervision record at the end;
    "error": ``work`` raised ``error`` (sent to the parent).
    """

    kind: str
    text: str
    record: Where
    error: BaseException | None = None  # kind "error": what work raised


def _die_with_parent(parent: int) -> None:
    """Linux: SIGKILL this process when its parent dies (and if it already did, exit)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)


#: the exit handler of :func:`_exit_at_once` (kept alive: libc holds only its address)
_ON_EXIT = []


def _exit_at_once() -> None:
    """glibc: an ``exit()`` called inside an FMU leaves at once, with its status.

    Without this, ``exit()`` runs every handler and library destructor registered before
    (numpy's BLAS threads, pyarrow's allocator, ...) in a process still in the middle of a
    call, and now and then one of them crashes: the same FMU was reported as "exited
    (status 0)" or as "died (SIGSEGV)" from run to run. ``on_exit`` handlers run in the
    reverse order of registration, so this one runs before everything loaded before it.
    """
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(Exception):
        handler = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.c_void_p)(
            lambda status, _arg: os._exit(status))
        if ctypes.CDLL(None).on_exit(handler, None) == 0:
            _ON_EXIT.append(handler)


def _child(work, write_fd: int, record: Where, parent: int) -> None:
    """The child's side: never returns."""
    code = 0
    try:
        _die_with_parent(parent)
        _exit_at_once()
        import faulthandler

        faulthandler.disable()  # the parent reports the crash, not a traceback dump
        if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:  # a sweep's worker's
            signal.signal(signal.SIGINT, _interrupt._record)        # child ignores it too
        signal.signal(signal.SIGTERM, _interrupt._record)
        _interrupt.clear()
        _where.use(record)
        def send(obj) -> None:
            data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(write_fd, _HEADER.pack(len(data)) + data)

        work(send)
        send(_DONE)
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, then exit
        code = 70
        with contextlib.suppress(Exception):
            try:
                send(("error", exc))
            except Exception:  # not picklable
                send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        os._exit(code)


def _write_all(fd: int, data: bytes) -> None:
    """Write all of ``data`` to ``fd``: a write to a pipe that a signal interrupts (the
    Ctrl-C a sweep's child records while it sends its result) may write part of it and
    return the count; the rest is written then. (Unchecked, the parent got a truncated
    frame, lost the result and reported the run "exited (status 0) before the run
    ended".)"""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _shared_record() -> tuple[mmap.mmap, Where]:
    buf = mmap.mmap(-1, max(mmap.PAGESIZE, ctypes.sizeof(Where)))  # MAP_SHARED|ANONYMOUS
    rec = Where.from_buffer(buf)
    rec.k, rec.slot = -1, -1
    return buf, rec


def _fork() -> int:
    import gc

    gc.freeze()  # the child's collector leaves the parent's objects alone: fewer pages
    try:        # copied on write (the parent's are not collected while it forks)
        with warnings.catch_warnings():  # a thread of the parent (a pool's feeder) is
            warnings.simplefilter("ignore", DeprecationWarning)  # not the child's concern
            return os.fork()
    finally:
        if os.getpid() == _PARENT[0]:
            gc.unfreeze()


def run_child(work: Callable, on_message: Callable, step_timeout: float = 0.0,
              case_timeout: float = 0.0, on_poll: Callable | None = None,
              meanwhile: Callable | None = None) -> ChildEnd:
    """Run ``work(send)`` in a forked child and supervise it.

    Parameters
    ----------
    work : callable
        ``work(send)``, run in the child; ``send(obj)`` hands a picklable object to the
        parent.
    on_message : callable
        ``on_message(obj)``, called in the parent for each object, in order.
    step_timeout : float
        Seconds one marked call may take (:mod:`orchestrator.cosim.where`); 0: no limit.
    case_timeout : float
        Seconds the whole child may take; 0: no limit.
    on_poll : callable, optional
        ``on_poll()``, called in the parent every :data:`POLL` seconds while it waits.
    meanwhile : callable, optional
        ``meanwhile()``, run in a thread of the parent while the child runs (started once
        the child is forked, so that the child never inherits it; joined before this
        returns, so that no thread is left for a later fork): what the parent needs after
        the run, e.g. the writers' imports (:func:`orchestrator.results.writers.prepare`),
        done on a second core instead of after the run. What it raises is ignored (the
        caller meets it again when it needs the thing).

    Returns
    -------
    ChildEnd
        How the child ended (see there); every message sent before was delivered.
    """
    buf, shared = _shared_record()
    read_fd, write_fd = os.pipe()
    _PARENT[0] = os.getpid()
    pid = _fork()
    if pid == 0:  # pragma: no cover - the child (its outcome is what the tests check)
        os.close(read_fd)
        _child(work, write_fd, shared, os.getppid())
    os.close(write_fd)
    helper = _start(meanwhile)
    try:
        end = _watch(pid, read_fd, shared, on_message, step_timeout, case_timeout,
                     on_poll)
    finally:
        if helper is not None:
            helper.join()
        os.close(read_fd)
        with contextlib.suppress(ChildProcessError, ProcessLookupError):
            if os.waitpid(pid, os.WNOHANG) == (0, 0):  # still there (an exception here)
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
    end.record = Where.from_buffer_copy(shared)
    del shared
    buf.close()
    return end


def _start(meanwhile: Callable | None) -> threading.Thread | None:
    """``meanwhile()`` in a daemon thread of this process, started (or None)."""
    if meanwhile is None:
        return None

    def run() -> None:
        with contextlib.suppress(Exception):
            meanwhile()

    thread = threading.Thread(target=run, daemon=True, name="gyrobot-meanwhile")
    thread.start()
    return thread


def _watch(pid, fd, record, on_message, step_timeout, case_timeout, on_poll) -> ChildEnd:
    """The parent's side: deliver the messages, watch the clocks; return at the end."""
    pending = bytearray()
    start = last = _time.monotonic()
    seq = record.seq
    killed = None  # why the parent killed the child
    forwarded = None  # when a signal was forwarded
    got_error, done = None, False
    while True:
        ready, _, _ = select.select([fd], [], [], POLL)
        if ready:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            pending += chunk
            for obj in _frames(pending):
                if obj == _DONE:
                    done = True
                elif isinstance(obj, tuple) and obj and obj[0] == "error":
                    got_error = obj[1]
                else:
                    on_message(obj)
        if on_poll is not None:
            on_poll()
        now = _time.monotonic()
        if record.seq != seq:
            seq, last = record.seq, now
        if killed is not None:
            continue
        if _interrupt.requested() is not None and forwarded is None:
            forwarded = now
            _signal(pid, _interrupt.requested())  # the child stops at its next check
        if forwarded is not None and now - max(forwarded, last) > GRACE:  # no progress
            killed = ("interrupted", f"did not return within {GRACE:g} s of the interrupt; "
                                     f"the process was killed")
        elif step_timeout and now - last > step_timeout:
            killed = ("step-timeout", f"no return within the step timeout "
                                      f"({step_timeout:g} s); the process was killed")
        elif case_timeout and now - start > case_timeout:
            killed = ("case-timeout", f"the case did not end within the case timeout "
                                      f"({case_timeout:g} s); the process was killed")
        if killed is not None:
            _signal(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    empty = Where()
    if killed is not None:
        return ChildEnd(killed[0], killed[1], empty)
    if os.WIFSIGNALED(status):
        return ChildEnd("died", f"the process died ({_interrupt.signal_name(os.WTERMSIG(status))})",
                        empty)
    code = os.WEXITSTATUS(status)
    if got_error is not None:
        return ChildEnd("error", f"{type(got_error).__name__}: {got_error}", empty,
                        got_error)
    if code == 0 and done:
        return ChildEnd("ok", "", empty)
    return ChildEnd("exited", f"the process exited (status {code}) before the run ended",
                    empty)


def _signal(pid: int, signum: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signum)


def _frames(pending: bytearray):
    """The complete pickled objects at the front of ``pending`` (consumed)."""
    while len(pending) >= _HEADER.size:
        (n,) = _HEADER.unpack_from(pending)
        if len(pending) < _HEADER.size + n:
            return
        data = bytes(pending[_HEADER.size:_HEADER.size + n])
        del pending[:_HEADER.size + n]
        yield pickle.loads(data)


__all__ = ["GRACE", "ChildEnd", "run_child"]
