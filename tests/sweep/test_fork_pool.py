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


def test_a_progress_bar_leaves_no_thread_behind():
    """gyrobot's bars (orchestrator.results.terminal.progress_bar) start no tqdm monitor
    thread, which a plain tqdm bar, even a disabled one, starts and keeps: after a sweep
    with its bar and a system run with its step bar, the process runs one thread, so that
    the next pool is forked and the next supervised child forked from one thread."""
    code = textwrap.dedent("""\
        import threading
        from orchestrator.cli.common import Progress
        from orchestrator.results.terminal import progress_bar
        bar = progress_bar(total=2, disable=True)
        bar.update(1)
        bar.close()
        shown = Progress("sys", delay=0.0)
        shown.start(3)
        shown.update(2)
        shown.close()
        print("THREADS", [t.name for t in threading.enumerate()])
        from tqdm import tqdm
        tqdm(total=1, disable=True).close()  # a plain one, for the contrast
        print("PLAIN", [t.name for t in threading.enumerate()])
        """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(("THREADS", "PLAIN"))]
    assert lines == ["THREADS ['MainThread']", "PLAIN ['MainThread', 'tqdm_monitor']"], \
        (done.stdout, done.stderr[-2000:])
