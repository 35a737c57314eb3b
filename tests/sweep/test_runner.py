"""The sweep runner (orchestrator.sweep.runner, issue 7): incremental results and --resume.

- a sweep killed (SIGKILL, the whole process group) after a few cases resumes without
  running a finished case again, and ends with the summary of an uninterrupted run;
- a failing case is recorded and the others complete; an executor's failure is recorded
  but not stored, so --resume retries it;
- the metrics see every communication step whatever the record interval (issue 18).
"""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from scipy.integrate import trapezoid

from orchestrator import load_experiment, run_experiment
from orchestrator.results.metrics import METRICS
from orchestrator.sweep.executors import SerialExecutor
from orchestrator.sweep.runner import run_case
from tests.sweep.conftest import dataset, mass_experiment, without_wall


def _parts(out: Path) -> dict:
    return {p.stem: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (out / "summary_parts").glob("*.parquet")}


def test_an_interrupted_sweep_resumes_without_redoing_finished_cases(loop_file, tmp_path):
    # 8 cases of 0.5 s (a case's CPU is mostly its fixed cost: each run of every case
    # costs about 0.1 s): the kill lands after 3 of them, with 5 left (about 2.5 cases'
    # time on the two workers) to keep it before the last
    data = mass_experiment(loop_file, samples=4, stop=0.5)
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
    assert 3 <= len(before) < 8, proc.stderr.read().decode()
    for p in out.rglob("*.parquet"):  # atomic writes: a file is whole or absent (a kill
        assert pq.read_metadata(p).num_rows >= 1  # may leave a hidden .tmp beside it)
    from orchestrator.results.manifest import MANIFEST, Manifest

    left = [p for p in out.rglob("*") if p.is_file() and p.name != MANIFEST]
    assert Manifest(out.absolute(), "check").foreign(left) == []  # the kill's manifest

    exp = load_experiment(path)
    res = run_experiment(exp, out_dir=out, executor="serial", resume=True)
    ids = [c.id for c in exp.cases]
    assert sorted(res.resumed) == sorted(before) and not set(res.ran) & set(before)
    assert sorted(res.ran + res.resumed) == sorted(ids) and res.ok
    assert [p.name for p in out.rglob("*") if p.name.startswith(".")] == [
        ".gyrobot-manifest.jsonl"]  # the killed run's leftovers (in the manifest) removed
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
    data = mass_experiment(loop_file, samples=2, stop=0.1)  # masses -1, 10 kg per law
    data["montecarlo"]["parameters"]["robot.m"] = {"dist": "choice", "values": [10.0, -1.0]}
    exp = load_experiment(data)
    bad = [c.id for c in exp.cases if c.applied["robot.m"] < 0]
    assert 0 < len(bad) < len(exp.cases)
    res = run_experiment(exp, out_dir=tmp_path, executor="processes", workers=2)
    s = res.summary.set_index("case")
    assert (s.loc[bad, "status"] == "failed").all()
    assert s.drop(index=bad)["status"].eq("ok").all()
    assert all("fmi2ExitInitializationMode" in m and "m=-1.0" in m for m in s.loc[bad, "message"])
    # the metrics' samples: every step of 0.1 s at 1e-3 s (issue 18), not the 11 rows stored
    assert (s.drop(index=bad)["n_samples"] == 101).all() and (s.loc[bad, "n_samples"] == 0).all()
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


def _gyrobot_meta(path):
    """(metadata JSON, {field: its b"unit"}) of a Parquet file."""
    import json

    schema = pq.read_schema(path)
    return (json.loads(schema.metadata[b"gyrobot"]),
            {f.name: f.metadata[b"unit"].decode() for f in schema})


def test_every_result_file_describes_itself(loop_file, tmp_path):
    """cases/ (Parquet and CSV + .meta.json), timeseries/, summary_parts/ and
    summary.parquet: units of every column (as JSON and as field metadata; parameters'
    from fmpy's read of the model description), the overrides by origin, the metric
    windows, the versions, the FMUs' sha256 and the start time."""
    import hashlib
    import importlib.metadata
    import json

    from fmpy import read_model_description

    from orchestrator.results.metrics import UNITS

    data = mass_experiment(loop_file, samples=1, stop=0.1)
    data["metrics"]["transient"] = 0.05
    exp = load_experiment(data, overrides={"record.interval": 0.02})
    res = run_experiment(exp, out_dir=tmp_path, fmt="both", plots=False)
    assert res.ok and res.warnings == []
    case = exp.cases[1]
    robot = read_model_description(str(case.system.components["robot"].fmu))
    (mass,) = [v for v in robot.modelVariables if v.name == "m"]
    files = {"cases": tmp_path / "cases" / f"{case.id}.parquet",
             "timeseries": tmp_path / "timeseries" / f"case={case.id}" / "part-0.parquet",
             "part": tmp_path / "summary_parts" / f"{case.id}.parquet",
             "summary": tmp_path / "summary.parquet"}
    metas = {k: _gyrobot_meta(p) for k, p in files.items()}
    for kind, (meta, fields) in metas.items():
        assert meta["units"] == fields, kind  # the JSON and the field metadata agree
        assert list(fields) == pq.read_schema(files[kind]).names, kind  # every column
        assert meta["versions"] == {"python": meta["versions"]["python"], **{
            n: importlib.metadata.version(n)
            for n in ("gyrobot", "fmpy", "pythonfmu", "numpy", "pandas", "pyarrow")}}
        assert meta["metric_windows"]["transient"] == {
            "from_s": 0.05, "to_s": 0.1, "metrics": ["rms_position_error",
                                                     "max_position_error"]}, kind
        assert meta["overrides"]["command_line"] == {"record.interval": 0.02}, kind
        assert meta["overrides"]["experiment"] == data["set"], kind
        assert meta["started_utc"].endswith("+00:00"), kind
    fmu = case.system.components["controller"].fmu
    assert metas["cases"][0]["fmus"]["controller"]["sha256"] == \
        metas["summary"][0]["fmus"]["controller"]["sha256"] == \
        hashlib.sha256(fmu.read_bytes()).hexdigest()
    for kind in ("cases", "timeseries", "part"):
        assert metas[kind][0]["overrides"]["case"] == case.overrides  # law and mass
        assert metas[kind][0]["case"] == case.id
    assert metas["cases"] == metas["timeseries"]  # the same file (a hard link)
    assert metas["cases"][1]["robot.x"] == "m" and metas["cases"][1]["time"] == "s"
    for kind in ("part", "summary"):
        units = metas[kind][1]
        assert units["robot.m"] == mass.unit == "kg"
        assert {m: units[m] for m in UNITS} == UNITS
        assert units["case"] == units["status"] == ""
    meta_json = json.loads((tmp_path / "cases" / f"{case.id}.meta.json").read_text())
    assert meta_json == metas["cases"][0]
    assert json.loads((tmp_path / "summary.meta.json").read_text()) == metas["summary"][0]
    assert pd.read_parquet(files["summary"]).attrs["gyrobot"] == metas["summary"][0]
    assert pd.read_parquet(files["cases"]).attrs["gyrobot"] == metas["cases"][0]


def test_a_transient_longer_than_the_horizon_is_warned(loop_file, tmp_path):
    data = mass_experiment(loop_file, samples=1, stop=0.05)
    data["metrics"]["transient"] = 0.1
    res = run_experiment(load_experiment(data), out_dir=tmp_path, plots=False)
    text = ("the metrics' transient (0.1 s) is not shorter than the horizon (0 to 0.05 s): "
            "rms_position_error and max_position_error are NaN (no sample left)")
    assert res.warnings == [text] and res.metadata["warnings"] == [text]
    assert res.summary["rms_position_error"].isna().all()
    assert f"Warning: {text}." in (tmp_path / "summary.md").read_text()
    assert _gyrobot_meta(tmp_path / "summary.parquet")[0]["warnings"] == [text]
    assert _gyrobot_meta(tmp_path / "cases" / f"{res.summary['case'][0]}.parquet")[0][
        "warnings"] == [text]


def test_every_metric_is_the_same_at_record_intervals_of_1_10_and_100_steps(loop_file):
    """Issue 18: the metrics see every communication step whatever the record interval.
    torque_fl at m = 10 kg (the controller's nominal mass) spikes near t = 0.026 s (its
    cos(theta) = 0 singularity): the summary rows at record intervals of 1, 10 and 100
    steps are equal, and equal to numpy/scipy sums over the every-step record; the
    coarse records' own samples miss the spike by orders of magnitude."""
    data = mass_experiment(loop_file, stop=0.2)
    del data["montecarlo"]
    data["cases"] = data["cases"][:1]
    data["set"]["robot.m"] = 10.0
    outcomes = {}
    for every in (1, 10, 100):
        data["set"]["record.interval"] = every * 1e-3
        exp = load_experiment(data)
        outcomes[every] = run_case(exp.cases[0], exp.metrics)
    rows = {e: {k: o.row[k] for k in METRICS if k != "record_interval"}
            for e, o in outcomes.items()}
    assert rows[1] == rows[10] == rows[100]  # bit for bit (no metric is NaN here)
    assert [o.row["record_interval"] for o in outcomes.values()] == [1e-3, 1e-2, 1e-1]
    df = outcomes[1].result.dataframe  # every step recorded: the reference
    t, v, w = (df[c].to_numpy() for c in ("time", "robot.v", "robot.omega"))
    tau = df["controller.tau1"].to_numpy() ** 2 + df["controller.tau2"].to_numpy() ** 2
    row = outcomes[100].row
    assert row["n_samples"] == len(t) == 201 and row["t_end"] == t[-1] == 0.2
    assert row["energy_sum"] == pytest.approx(math.fsum(v * v + w * w), rel=1e-13)
    assert row["energy_integral"] == pytest.approx(trapezoid(v * v + w * w, t), rel=1e-13)
    assert row["torque_energy_integral"] == pytest.approx(trapezoid(tau, t), rel=1e-13)
    assert row["peak_v"] == np.abs(v).max() > 1000  # the spike, m/s
    coarse = outcomes[100].result.dataframe
    assert len(coarse) == 3 and np.abs(coarse["robot.v"]).max() < 2.0  # missed by the record
    assert np.abs(outcomes[10].result.dataframe["robot.v"]).max() < 0.2 * row["peak_v"]
