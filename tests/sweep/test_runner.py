"""The sweep runner (orchestrator.sweep.runner, issue 7): incremental results and --resume.

- a sweep killed (SIGKILL, the whole process group) after a few cases resumes without
  running a finished case again, and ends with the summary of an uninterrupted run;
- a failing case is recorded and the others complete; an executor's failure is recorded
  but not stored, so --resume retries it.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from orchestrator import load_experiment, run_experiment
from orchestrator.sweep.executors import SerialExecutor
from tests.sweep.conftest import dataset, mass_experiment, without_wall


def _parts(out: Path) -> dict:
    return {p.stem: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (out / "summary_parts").glob("*.parquet")}


def test_an_interrupted_sweep_resumes_without_redoing_finished_cases(loop_file, tmp_path):
    data = mass_experiment(loop_file, samples=6, stop=0.5)
    path = tmp_path / "mc.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "run", str(path), "--out", str(out),
         "--quiet", "--executor", "processes", "--workers", "2"],
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(_parts(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its forkserver and its workers
        proc.wait()
    before = _parts(out)
    assert 3 <= len(before) < 12, proc.stderr.read().decode()
    for p in out.rglob("*.parquet"):  # atomic writes: a file is whole or absent (a kill
        assert pq.read_metadata(p).num_rows >= 1  # may leave a hidden .tmp beside it)

    exp = load_experiment(path)
    res = run_experiment(exp, out_dir=out, executor="serial", resume=True)
    ids = [c.id for c in exp.cases]
    assert sorted(res.resumed) == sorted(before) and not set(res.ran) & set(before)
    assert sorted(res.ran + res.resumed) == sorted(ids) and res.ok
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]  # leftovers removed
    after = _parts(out)
    assert {k: after[k] for k in before} == before  # no finished case written again
    full = run_experiment(load_experiment(path), out_dir=tmp_path / "full", executor="serial")
    pd.testing.assert_frame_equal(without_wall(res.summary), without_wall(full.summary))
    pd.testing.assert_frame_equal(without_wall(pd.read_parquet(out / "summary.parquet")),
                                  without_wall(pd.read_parquet(tmp_path / "full" /
                                                               "summary.parquet")))
    pd.testing.assert_frame_equal(dataset(out), dataset(tmp_path / "full"))
    # a finished sweep resumed runs nothing; a changed configuration runs everything again
    assert run_experiment(load_experiment(path), out_dir=out, resume=True).ran == []
    changed = run_experiment(load_experiment(path, overrides={"simulation.stop": 0.1}),
                             out_dir=out, resume=True)
    assert changed.resumed == [] and sorted(changed.ran) == sorted(ids)
    assert dataset(out)["time"].max() == pytest.approx(0.1, abs=1e-12)


class FlakyExecutor(SerialExecutor):
    """Serial, but the executor itself fails the task with index ``broken`` (a worker
    that died)."""

    def __init__(self, broken):
        self.broken = broken

    def map_unordered(self, fn, tasks):
        for i, result in super().map_unordered(fn, tasks):
            yield i, (RuntimeError("worker lost") if i == self.broken else result)


def test_a_failing_case_is_recorded_and_the_others_complete(loop_file, tmp_path):
    data = mass_experiment(loop_file, samples=4, stop=0.1)
    data["montecarlo"]["parameters"]["robot.m"] = {"dist": "choice", "values": [10.0, -1.0]}
    exp = load_experiment(data)
    bad = [c.id for c in exp.cases if c.applied["robot.m"] < 0]
    assert 0 < len(bad) < len(exp.cases)
    res = run_experiment(exp, out_dir=tmp_path, executor="processes", workers=2)
    s = res.summary.set_index("case")
    assert (s.loc[bad, "status"] == "failed").all()
    assert s.drop(index=bad)["status"].eq("ok").all()
    assert all("fmi2ExitInitializationMode" in m and "m=-1.0" in m for m in s.loc[bad, "message"])
    assert (s.drop(index=bad)["n_samples"] == 11).all() and (s.loc[bad, "n_samples"] == 0).all()
    assert sorted(dataset(tmp_path)["case"].unique()) == sorted(set(s.index) - set(bad))
    assert sorted(_parts(tmp_path)) == sorted(s.index)  # failed cases are finished too
    # an executor failure is recorded, not stored: --resume runs that case again
    with FlakyExecutor(broken=0) as ex:
        flaky = run_experiment(exp, out_dir=tmp_path / "flaky", executor=ex)
    lost = exp.cases[0].id
    assert flaky.summary.set_index("case").loc[lost, "message"] == \
        "executor error: RuntimeError: worker lost"
    assert lost not in _parts(tmp_path / "flaky")
    again = run_experiment(exp, out_dir=tmp_path / "flaky", executor="serial", resume=True)
    assert again.ran == [lost] and len(again.resumed) == len(exp.cases) - 1
    pd.testing.assert_frame_equal(without_wall(again.summary), without_wall(res.summary))
