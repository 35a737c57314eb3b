"""The command line's process pool (ProcessExecutor.warm_up): forked from gyrobot when it
runs one thread (its workers are its own children and start with gyrobot imported), the
forkserver otherwise; either way the workers run the same cases (tests/sweep/test_executors.py,
tests/robust/test_sweeps.py and test_signals.py run the command line's sweeps on it)."""

import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""\
    import os, sys, threading
    import orchestrator.sweep.runner  # what the workers run (the command line imports it)
    from orchestrator.sweep.executors import ProcessExecutor
    if sys.argv[1] == "thread":  # a second thread, e.g. a notebook's
        stop = threading.Event()
        threading.Thread(target=stop.wait, daemon=True).start()
    def imported():  # by reference: a forked worker has this __main__ too
        return "orchestrator.sweep.runner" in sys.modules
    ex = ProcessExecutor(2)
    ex.warm_up()
    method = ex._pool._mp_context.get_start_method()
    parents = {p for _, p in ex.map_unordered(os.getppid, [()] * 4)}
    ready = {m for _, m in ex.map_unordered(imported, [()] * 2)} if method == "fork" else {True}
    ex.close()
    print("POOL", method, parents == {os.getpid()}, ready == {True})
    """)


@pytest.mark.parametrize(("threads", "expected"), [("one", "POOL fork True True"),
                                                   ("thread", "POOL forkserver False True")])
def test_the_pool_is_forked_only_from_a_single_thread(threads, expected):
    done = subprocess.run([sys.executable, "-c", SCRIPT, threads], capture_output=True,
                          text=True, timeout=120)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("POOL")]
    assert lines == [expected], (done.stdout, done.stderr[-2000:])
