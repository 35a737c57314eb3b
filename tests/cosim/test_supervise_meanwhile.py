"""``run_child(meanwhile=...)`` (orchestrator/cosim/supervise.py): the parent's own work
while the child runs (``gyrobot run SYSTEM`` imports the result writers then): run in a
thread of the parent, started after the fork (the child never has it) and at the same time
as the child, finished when ``run_child`` returns (no thread is left for a later fork),
and what it raises leaves the child's result alone."""

import os
import threading
import time

from orchestrator.cosim import supervise


def test_it_runs_in_the_parent_while_the_child_runs_and_is_joined(tmp_path):
    flag = tmp_path / "from-the-parent"
    seen = {}

    def meanwhile():
        seen.update(pid=os.getpid(), thread=threading.current_thread())
        flag.write_text("here")

    def work(send):  # waits for the parent's meanwhile: it must run while we do
        deadline = time.monotonic() + 10
        while not flag.exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        send(("saw", flag.exists()))

    got = []
    before = threading.active_count()
    end = supervise.run_child(work, got.append, meanwhile=meanwhile)
    assert end.kind == "ok", end.text
    assert got == [("saw", True)]  # it ran while the child waited (after it: False, 10 s)
    assert seen["pid"] == os.getpid()
    assert seen["thread"] is not threading.main_thread()
    assert not seen["thread"].is_alive() and threading.active_count() == before


def test_what_it_raises_leaves_the_result_alone(monkeypatch):
    raised, unhandled = [], []

    def meanwhile():
        raised.append(True)
        raise RuntimeError("a failed import")

    monkeypatch.setattr(threading, "excepthook", unhandled.append)  # a thread's escape
    got = []
    end = supervise.run_child(lambda send: send(("result", 42)), got.append,
                              meanwhile=meanwhile)
    assert end.kind == "ok", end.text
    assert got == [("result", 42)]
    assert raised == [True] and unhandled == []  # it ran, and its error stayed inside
