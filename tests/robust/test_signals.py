"""Ctrl-C and SIGTERM take effect within about 1 s whatever an FMU is doing (issue 14):
a single run and a sweep on each executor, with an FMU that hangs in doStep (a sleep
loop) or is busy in it (a loop burning the CPU); SIGINT goes to the process group (as a
terminal's Ctrl-C), SIGTERM to gyrobot alone (as ``kill``). Each asserts the exit code
(130 / 143), the message, the rows kept, that no process of gyrobot's survives, and that
gyrobot ended within :data:`BOUND` seconds of the signal (a functional bound on a loaded
machine, not a benchmark: benchmarks/bench_interrupt.py measures the latency; dask:
:data:`DASK_BOUND`). Also: no
worker or child of a dask sweep outlives a SIGKILLed gyrobot."""

from __future__ import annotations

import glob
import os
import signal
import subprocess
import textwrap
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.robust.conftest import MODES
from tests.robust.test_isolation import GYROBOT, _alive

#: seconds from the signal to gyrobot's end (GRACE 0.5 s, then the files are written;
#: bench_interrupt measured 0.6-1.0 s under load 3-4, docs/benchmarks.md): a functional
#: bound with room for a loaded CI machine
BOUND = 3.0
#: the same for dask: its local cluster's close adds 0.1-0.3 s, more on a loaded machine
DASK_BOUND = 5.0
CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _kids(pid: int) -> list[int]:
    """The children of every thread of ``pid`` (dask's nannies start their workers from
    a thread of their own)."""
    out = []
    for task in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            with open(task) as f:
                out += [int(x) for x in f.read().split()]
        except OSError:
            pass
    return out


def tree(pid: int) -> list[int]:
    """Every descendant of ``pid`` (depth first)."""
    out = []
    for kid in _kids(pid):
        out += [kid, *tree(kid)]
    return out


#: CPU seconds [s] of a busy FMU's process from which it is in the busy loop: from its
#: fork to the fault it takes about 0.01 s (measured 2026-12-17 with hang_step: 0.00-0.01
#: s in /proc/PID/stat at the fault), the rest is the loop
BUSY_CPU = 0.05
_TICK = os.sysconf("SC_CLK_TCK")


def _cpu(pid: int) -> float:
    """User + system CPU seconds of ``pid`` (0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / _TICK


def fmu_process(pids: list[int], busy: bool = True) -> int | None:
    """The process of ``pids`` that has the faulty FMU's library loaded (only a supervised
    child loads it) and is in its busy loop (:data:`BUSY_CPU`) or, not ``busy``, asleep
    (a hang_step FMU in its sleep loop, or about to be: it gets there within 0.01 s of
    CPU), if any. The cheap tests first (the caller polls every 0.02 s, and a Python
    process's maps are 100 kB, 0.6 ms to read): a process with children (gyrobot, a
    worker, a nanny) is not the supervised child, which starts none."""
    for pid in pids:
        if _kids(pid):
            continue
        try:
            with open(f"/proc/{pid}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
            if (_cpu(pid) < BUSY_CPU) if busy else state != "S":
                continue
            with open(f"/proc/{pid}/maps") as f:
                loaded = "/faulty.so" in f.read()
        except OSError:
            continue
        if loaded and (busy or _still_asleep(pid)):
            return pid
    return None


def _still_asleep(pid: int, after: float = 0.03) -> bool:
    """Whether ``pid`` is asleep again ``after`` seconds later (a hang_step FMU sleeps in
    a loop; a brief wait on the way to it, e.g. a full pipe, does not last)."""
    time.sleep(after)
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "S"
    except OSError:
        return False


def _faulty_child(proc, partial=None, mode: str | None = None,
                  deadline: float = 90.0) -> list[int]:
    """gyrobot's process tree once its supervised child runs the FMU's fault: with a
    ``partial`` file, once it is there (the rows before the fault, t < 0.35 s, reached
    within milliseconds; written from 1 s on); with the FMU's ``mode``, once the child is
    in its busy loop or asleep in its hang (:func:`fmu_process`); both when both are
    given. A sweep does not look at the partial file: it would come 1 s later, a busy FMU
    burning a core meanwhile."""
    end = time.monotonic() + deadline
    while time.monotonic() < end and proc.poll() is None:
        if partial is None or partial.exists():
            found = tree(proc.pid)
            if mode is None or fmu_process(found, busy=mode.startswith("busy")) is not None:
                return found
        time.sleep(0.02)
    raise AssertionError(f"gyrobot never wrote {partial} or never ran its FMU's {mode} "
                         f"(exit code {proc.poll()}): "
                         f"{proc.stderr.read()[-3000:] if proc.stderr else ''}")


def _signal_and_wait(cmd, cwd, signum, partial=None, mode=None):
    """Start ``cmd``, wait for its faulty child (:func:`_faulty_child`), send ``signum``:
    ``(code, seconds, stderr, the tree before the signal)``."""
    proc = subprocess.Popen(cmd, cwd=cwd, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        found = _faulty_child(proc, partial, mode)
        t = time.monotonic()
        if signum == signal.SIGINT:
            os.killpg(proc.pid, signum)  # Ctrl-C: the terminal signals the whole group
        else:
            proc.send_signal(signum)
        code = proc.wait(timeout=60)
        took = time.monotonic() - t
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    deadline = time.monotonic() + 3
    while any(_alive(p) for p in found) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [p for p in found if _alive(p)] == [], "a process of gyrobot's survived"
    return code, took, err, found


#: the fault of a single run's FMU: the partial file, whose removal it checks, is written
#: 1 s into the run, so its busy FMU sleeps 1 s in its faulty doStep before it loops
#: (busy_step_late) and is signalled once it loops: it burnt a core through that second
SINGLE = {"hang_step": "hang_step", "busy_step": "busy_step_late"}


@pytest.mark.parametrize("mode", ["hang_step", "busy_step"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_single_run_stops_within_the_bound(faulty_system, tmp_path, mode, signum):
    path = faulty_system(SINGLE[mode], stop=10.0)
    code, took, err, _ = _signal_and_wait(
        [*GYROBOT, "run", str(path), "--out", "out", "-q", "--step-timeout", "0"],
        tmp_path, signum, tmp_path / "out" / "faulty.partial.arrows",
        mode=SINGLE[mode] if mode == "busy_step" else None)
    assert code == CODES[signum], err
    assert took < BOUND, took
    name = signal.Signals(signum).name
    assert f"error: {path}: interrupted by {name} at t=0.35 s: robot: fmi2DoStep at " \
           f"t=0.35 s did not return within 0.5 s of the interrupt" in err, err
    table = pq.read_table(tmp_path / "out" / "faulty.parquet")
    np.testing.assert_allclose(table.column("time").to_numpy(), 0.05 * np.arange(8),
                               atol=1e-12)  # the rows before the fault, written
    assert not (tmp_path / "out" / "faulty.partial.arrows").exists()


def _sweep(faulty_system, tmp_path, mode):
    system = faulty_system("none", stop=10.0)
    path = tmp_path / "exp.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: stopped
        system: {system}
        set: {{simulation.step_timeout: 0}}
        cases:
          - name: stuck
            set: {{robot.mode: {MODES[mode]}}}
        """))
    return path


@pytest.mark.parametrize(("executor", "mode", "signum"), [
    ("serial", "hang_step", signal.SIGINT), ("serial", "busy_step", signal.SIGTERM),
    ("processes", "hang_step", signal.SIGTERM), ("processes", "busy_step", signal.SIGINT),
    ("dask", "hang_step", signal.SIGINT), ("dask", "busy_step", signal.SIGTERM),
])
def test_a_sweep_stops_within_the_bound(faulty_system, tmp_path, executor, mode, signum):
    path = _sweep(faulty_system, tmp_path, mode)
    code, took, err, found = _signal_and_wait(
        [*GYROBOT, "run", str(path), "--out", "out", "-q", "--executor", executor,
         "--workers", "1"], tmp_path, signum, mode=mode)
    assert code == CODES[signum], err
    assert took < (DASK_BOUND if executor == "dask" else BOUND), (took, err)
    name = signal.Signals(signum).name
    assert (f"error: {path}: interrupted: 1 of 1 case(s) recorded (case stuck: interrupted "
            f"by {name} at t=0.35 s: robot: fmi2DoStep at t=0.35 s did not return within "
            f"0.5 s of the interrupt; the process was killed; the rows recorded up to then "
            f"are kept), 0 not run; their summary and 6 files are in {tmp_path / 'out'} "
            f"(--resume runs the rest)") in err, err
    summary = pq.read_table(tmp_path / "out" / "summary.parquet").to_pylist()
    assert [(r["case"], r["status"]) for r in summary] == [("stuck", "interrupted")]
    rows = pq.read_table(tmp_path / "out" / "timeseries" / "case=stuck" / "part-0.parquet")
    np.testing.assert_allclose(rows.column("time").to_numpy(), 0.05 * np.arange(8),
                               atol=1e-12)
    if executor != "serial":  # the worker, its case's child (and dask's nanny) were there,
        assert len(found) >= (3 if executor == "dask" else 2), found  # and are gone


def test_no_dask_worker_or_child_outlives_a_sigkilled_sweep(faulty_system, tmp_path):
    path = _sweep(faulty_system, tmp_path, "hang_step")
    proc = subprocess.Popen([*GYROBOT, "run", str(path), "--out", "out", "-q", "--executor",
                             "dask", "--workers", "1"], cwd=tmp_path,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        found = _faulty_child(proc, mode="hang_step")
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 5
        while any(_alive(p) for p in found) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(found) >= 3 and [p for p in found if _alive(p)] == [], found
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
