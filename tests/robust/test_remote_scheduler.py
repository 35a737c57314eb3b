"""No case outlives a SIGKILLed gyrobot on a remote Dask cluster (issue 14): with
``--executor dask --scheduler tcp://...`` the workers are not gyrobot's children, so
nothing of the operating system's stops a case running there. The scheduler releases a
lost client's keys; the worker-side case sees its task unwanted in its supervision poll
(orchestrator.sweep.executors._dask_task) and stops as for SIGTERM: its supervised child
(hanging in doStep) is killed after GRACE, and the worker stays up for the next task.

The cluster is a ``dask scheduler`` and a ``dask worker`` started here as separate
processes (their own sessions), as a user would start them."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from orchestrator import load_experiment, run_experiment
from tests.robust.conftest import MODES
from tests.robust.test_isolation import GYROBOT, _alive
from tests.robust.test_signals import fmu_process, tree

DASK = [os.path.join(os.path.dirname(sys.executable), "dask")]
#: seconds the case's child may outlive the SIGKILLed gyrobot ("a few seconds": the
#: scheduler notices the closed connection at once, then GRACE 0.5 s)
FEW = 5.0


def _start(cmd, log: Path):
    f = open(log, "w")  # noqa: SIM115 - closed by the fixture
    return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, start_new_session=True,
                            cwd=log.parent), f


def _stop(proc, f):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    f.close()


@pytest.fixture
def remote_cluster(tmp_path):
    """``(address, worker process, worker log)``: a scheduler and one worker (one
    thread), separate processes."""
    file = tmp_path / "scheduler.json"
    sched, fs = _start([*DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                        "--no-dashboard", "--scheduler-file", str(file)],
                       tmp_path / "scheduler.log")
    worker = fw = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline and sched.poll() is None:
            time.sleep(0.1)
        assert file.exists(), (tmp_path / "scheduler.log").read_text()
        import json

        address = json.loads(file.read_text())["address"]
        worker, fw = _start([*DASK, "worker", address, "--nworkers", "1", "--nthreads", "1",
                             "--no-dashboard", "--name", "w1"], tmp_path / "worker.log")
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        yield address, worker, tmp_path / "worker.log"
    finally:
        if worker is not None:
            _stop(worker, fw)
        _stop(sched, fs)


def _experiment(faulty_system, tmp_path, mode, name):
    system = faulty_system("none", stop=10.0)
    path = tmp_path / f"{name}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name}
        system: {system}
        set: {{simulation.step_timeout: 0}}
        cases:
          - name: c
            set: {{robot.mode: {MODES[mode]}, simulation.stop: {1.0 if mode == "none" else 10.0}}}
        """))
    return path


def test_a_case_on_a_remote_worker_stops_when_gyrobot_is_sigkilled(faulty_system, tmp_path,
                                                                   remote_cluster):
    address, worker, log = remote_cluster
    workers = tree(worker.pid)  # the nanny's worker process (and its helpers)
    assert workers, "the dask worker started no worker process"
    path = _experiment(faulty_system, tmp_path, "hang_step", "stuck")
    out = tmp_path / "out"
    proc = subprocess.Popen([*GYROBOT, "run", str(path), "--out", str(out), "-q",
                             "--executor", "dask", "--scheduler", address], cwd=tmp_path,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        end = time.monotonic() + 90
        while fmu_process(tree(worker.pid), busy=False) is None:  # its child hangs now
            assert proc.poll() is None and time.monotonic() < end, \
                f"no supervised child on the worker: {proc.stderr.read()}"
            time.sleep(0.02)
        case = [p for p in tree(worker.pid) if p not in workers]
        assert case, "no supervised child on the worker"
        proc.kill()
        proc.wait()
        t = time.monotonic()
        while any(_alive(p) for p in case) and time.monotonic() - t < FEW:
            time.sleep(0.05)
        assert [p for p in case if _alive(p)] == [], "the case's child outlived gyrobot"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert worker.poll() is None and all(_alive(p) for p in workers)  # the worker stays
    text = log.read_text()
    assert re.search(r"gyrobot: case c: its task is no longer wanted \(its client is gone, "
                     r"or cancelled it\): stopping the case as for SIGTERM", text), text

    # the next task runs (a sweep of this process's: the worker is what is checked; a
    # console script would add 0.7-1 s of start-up)
    path = _experiment(faulty_system, tmp_path, "none", "next")
    done = run_experiment(load_experiment(path), out_dir=tmp_path / "next", executor="dask",
                          scheduler=address, plots=False)
    assert done.ok, done.summary.to_dict("records")
    summary = pq.read_table(tmp_path / "next" / "summary.parquet").to_pylist()
    assert [(r["case"], r["status"]) for r in summary] == [("c", "ok")]
    rows = pq.read_table(tmp_path / "next" / "timeseries" / "case=c" / "part-0.parquet")
    np.testing.assert_allclose(rows.column("time").to_numpy(), 0.05 * np.arange(21),
                               rtol=0, atol=1e-12)
