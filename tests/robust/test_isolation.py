"""Every run in a supervised child process (orchestrator.cosim.isolated, supervise,
where): the faulty C FMU segfaults, aborts, exits, hangs; the run reports the instance,
the FMI call and the time, keeps every row received, and a crash in terminate / free
after a complete run keeps the complete result. The rows are checked against the FMU's
own definition: its output y is the time at the end of its last step (y(t_n) = t_n)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from orchestrator import load_system, run_system
from orchestrator.cosim.isolated import run_isolated

GYROBOT = [os.path.join(os.path.dirname(sys.executable), "gyrobot")]


def _check_rows(res, n):
    """``n`` rows at t_n = 0.05 n, and y = t (the faulty FMU's definition)."""
    t = res.columns["time"]
    assert res.rows == n
    np.testing.assert_allclose(t, 0.05 * np.arange(n), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.columns["robot.y"], t, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode, what", [
    ("segfault", "the process died (SIGSEGV)"),
    ("abort", "the process died (SIGABRT)"),
    ("exit", "the process exited (status 0) before the run ended"),
    ("hang_step", "no return within the step timeout (1 s); the process was killed"),
])
def test_a_fault_in_do_step_names_instance_call_and_time(faulty_system, mode, what):
    res = run_isolated(load_system(faulty_system(mode)), step_timeout=1)
    assert res.status == "failed"
    assert res.message == f"robot: fmi2DoStep at t=0.35 s: {what}"
    _check_rows(res, 8)  # t = 0 .. 0.35: every row before the failed step
    assert res.metadata["status"] == "failed" and res.metadata["failure"]["call"] == "fmi2DoStep"


@pytest.mark.parametrize("mode, call, what", [
    ("crash_free", "fmi2FreeInstance", "the process died (SIGSEGV)"),
    ("crash_terminate", "fmi2Terminate", "the process died (SIGSEGV)"),
    ("hang_terminate", "fmi2Terminate", "no return within the step timeout (1 s); "
                                        "the process was killed"),
])
def test_a_fault_after_the_run_keeps_the_complete_result(faulty_system, mode, call, what):
    res = run_isolated(load_system(faulty_system(mode)), step_timeout=1)
    assert res.status == "failed"
    assert res.message == (f"robot: {call} at t=1 s: {what} (after the run ended: the "
                           f"complete result is kept)")
    _check_rows(res, 21)


def test_a_hang_in_initialisation_and_the_case_timeout(faulty_system):
    res = run_isolated(load_system(faulty_system("hang_init")), step_timeout=1)
    assert res.message == ("robot: initialisation at t=0 s: no return within the step "
                           "timeout (1 s); the process was killed") and res.rows == 0
    t = time.monotonic()
    res = run_isolated(load_system(faulty_system("hang_step")), step_timeout=0,
                       case_timeout=0.6)
    assert 0.6 <= time.monotonic() - t < 3
    assert res.message == ("robot: fmi2DoStep at t=0.35 s: the case did not end within the "
                           "case timeout (0.6 s); the process was killed")


def test_supervised_and_in_process_results_are_equal(faulty_system):
    system = load_system(faulty_system("none"))
    a, b = run_isolated(system), run_system(system)
    assert a.ok and b.ok and a.metadata["loop"] == b.metadata["loop"] == "native"
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        assert a.columns[c].dtype == b.columns[c].dtype
        np.testing.assert_array_equal(a.columns[c], b.columns[c])
    _check_rows(a, 21)


def test_the_reference_loop_marks_its_calls_too(faulty_system):
    from orchestrator.cosim import isolated

    system = load_system(faulty_system("segfault"))
    res = isolated.run_isolated(system, native=False)
    assert res.message == "robot: fmi2DoStep at t=0.35 s: the process died (SIGSEGV)"
    _check_rows(res, 8)


def _run(args, cwd, **kw):
    return subprocess.run([*GYROBOT, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=60, **kw)


def test_cli_a_segfault_exits_1_with_the_partial_result(faulty_system, tmp_path):
    done = _run(["run", str(faulty_system("segfault")), "--out", "out", "-q"], tmp_path)
    assert done.returncode == 1, done.stderr
    assert "error: " in done.stderr and \
        "the run failed: robot: fmi2DoStep at t=0.35 s: the process died (SIGSEGV)" \
        in done.stderr
    table = pq.read_table(tmp_path / "out" / "faulty.parquet")
    assert table.num_rows == 8
    from orchestrator.cli.main import main  # a healthy FMU: in this process, as it says

    assert main(["run", str(faulty_system("none")), "--out", str(tmp_path / "ok"), "-q",
                 "--in-process"]) == 0
    assert pq.read_table(tmp_path / "ok" / "faulty.parquet").num_rows == 21


def test_cli_sigterm_and_sigkill_during_a_hang(faulty_system, tmp_path):
    path = str(faulty_system("hang_step", stop=10.0))
    proc = subprocess.Popen([*GYROBOT, "run", path, "--out", "out", "-q", "--step-timeout",
                             "0"], cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    _wait_for_child(proc.pid)
    t = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=10) == 143
    assert time.monotonic() - t < 3  # GRACE 0.5 s, then the write (a loaded machine: slower)
    assert "interrupted by SIGTERM at t=0.35 s: robot: fmi2DoStep at t=0.35 s did not " \
           "return within 0.5 s of the interrupt" in proc.stderr.read()
    assert pq.read_table(tmp_path / "out" / "faulty.parquet").num_rows == 8
    proc = subprocess.Popen([*GYROBOT, "run", path, "--out", "out2", "-q", "--step-timeout",
                             "0"], cwd=tmp_path, stderr=subprocess.DEVNULL)
    child = _wait_for_child(proc.pid)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 3
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child), "the supervised child outlived its SIGKILLed parent"
    # the rows streamed before the kill are on disk, under a name that says partial
    from orchestrator.results.partial import read_partial

    table = read_partial(tmp_path / "out2" / "faulty.partial.arrows")
    np.testing.assert_allclose(table.column("time").to_numpy(), 0.05 * np.arange(8),
                               atol=1e-12)
    assert not (tmp_path / "out" / "faulty.partial.arrows").exists()  # written, removed


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(x) for x in f.read().split()]
    except OSError:
        return []


def _cmdline(pid: int) -> bytes:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read()
    except OSError:
        return b""


def _wait_for_child(pid: int) -> int:
    """The supervised child of gyrobot ``pid`` (a fork: the same command line; not a
    helper process a library starts), once it hangs in its doStep at t = 0.35 s."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        kids = [k for k in _children(pid) if _cmdline(k) == _cmdline(pid)]
        if kids:
            time.sleep(1.5)  # the hang, and the partial file (written from 1 s on)
            return kids[0]
        time.sleep(0.05)
    raise AssertionError("gyrobot never started its supervised child")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_the_rows_of_a_crashed_run_have_the_columns_of_a_whole_one(faulty_system, tmp_path):
    """The chunks are sent as the recorder's float and int blocks; rebuilt in the parent
    they give the columns, names, order and dtypes run_system gives."""
    extra = 'record: {variables: ["robot.y", "robot.mode"]}\n'
    whole = faulty_system("none", name="whole")
    whole.write_text(whole.read_text().replace('record: {variables: ["robot.y"]}\n', extra))
    crash = faulty_system("segfault", name="crash")
    crash.write_text(crash.read_text().replace('record: {variables: ["robot.y"]}\n', extra))
    ref = run_system(load_system(whole))
    res = run_isolated(load_system(crash))
    assert res.message == "robot: fmi2DoStep at t=0.35 s: the process died (SIGSEGV)"
    assert list(res.columns) == list(ref.columns) == ["time", "robot.y", "robot.mode"]
    for c in ref.columns:
        assert res.columns[c].dtype == ref.columns[c].dtype
        np.testing.assert_array_equal(res.columns[c], ref.columns[c][:8] if c != "robot.mode"
                                      else np.full(8, 1, dtype=np.int32))
