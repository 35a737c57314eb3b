"""A supervised child's messages arrive whole while signals interrupt its writes
(orchestrator/cosim/supervise.py, ``_write_all``): a write to a full pipe that a signal
interrupts writes part of the frame and returns the count; the rest must follow, or the
parent loses the frame (a sweep's Ctrl-C then turned an interrupted case into "the process
exited (status 0) before the run ended")."""

import contextlib
import os
import signal

import numpy as np

from orchestrator import interrupt
from orchestrator.cosim import supervise


def test_a_large_message_arrives_whole_while_signals_interrupt_its_writes():
    big = np.arange(4_000_000, dtype=np.float64)  # 32 MB: hundreds of full pipes
    got, child = [], []

    def work(send):
        send(("pid", os.getpid()))
        send(("data", big))

    def on_message(obj):
        got.append(obj)
        if obj[0] == "pid":
            child.append(obj[1])

    def on_poll():  # every read: a signal the child records (its SIGTERM handler)
        if child:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child[0], signal.SIGTERM)

    try:
        end = supervise.run_child(work, on_message, on_poll=on_poll)
    finally:
        interrupt.clear()
    assert end.kind == "ok", end.text
    assert [o[0] for o in got] == ["pid", "data"]
    np.testing.assert_array_equal(got[1][1], big)


def test_write_all_writes_what_a_short_write_left(monkeypatch):
    calls = []
    real = os.write

    def short(fd, data):  # at most 1000 bytes per call, as an interrupted pipe write
        calls.append(len(data))
        return real(fd, bytes(data[:1000]))

    r, w = os.pipe()
    try:
        monkeypatch.setattr(supervise.os, "write", short)
        payload = bytes(range(256)) * 20  # 5120 bytes
        supervise._write_all(w, payload)
        monkeypatch.undo()
        assert os.read(r, 10_000) == payload
        assert calls == [5120, 4120, 3120, 2120, 1120, 120]
    finally:
        os.close(r)
        os.close(w)
