"""Sweeps at scale (issue 7): Monte Carlo samples, the executors, incremental results and
--resume.

- the distributions against scipy.stats (Kolmogorov-Smirnov / chi-square) and the
  documented sampling recipe; the schema's errors;
- the same seed gives the same cases and the same results on ``serial``, ``processes``
  and a real ``dask.distributed`` cluster started here on localhost, all equal to the
  same cases run one by one outside the sweep machinery (``run_system``);
- a sweep killed (SIGKILL, the whole process group) after a few cases resumes without
  running a finished case again, and ends with the summary of an uninterrupted run;
- a failing case is recorded and the others complete; an executor's failure is recorded
  but not stored, so --resume retries it.

The gyrobot FMUs are built into the session's temporary folder (``built_fmu``).
"""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest
import yaml
from scipy import stats

from fmus import COMPONENTS
from orchestrator import ConfigError, load_experiment, load_system, run_experiment, run_system
from orchestrator.cli import main
from orchestrator.sweep.executors import Executor, SerialExecutor, clear_fmu_cache
from orchestrator.sweep.montecarlo import MonteCarloConfig, draw

ROOT = Path(__file__).resolve().parents[2]
PAPER_LOOP = ROOT / "experiments" / "systems" / "paper_loop.yaml"


@pytest.fixture(scope="module")
def loop_file(built_fmu, tmp_path_factory):
    """experiments/systems/paper_loop.yaml with the session's built FMUs."""
    data = yaml.safe_load(PAPER_LOOP.read_text())
    for comp in data["components"].values():
        if comp["fmu"] in COMPONENTS:
            comp["fmu"] = str(built_fmu(comp["fmu"]))
    path = tmp_path_factory.mktemp("sweeps") / "paper_loop.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def mass_experiment(loop_file, samples=3, stop=0.2, seed=7, **extra) -> dict:
    """The torque laws on the circle, the plant mass uniform in [7, 13] kg
    (experiments/mass_montecarlo.yaml, shortened)."""
    return {
        "name": "mc",
        "system": str(loop_file),
        "set": {"simulation.stop": stop, "simulation.step": 1e-3, "record.interval": 1e-2,
                "robot.model": "dynamic", "robot.x_start": 1.1, "robot.y_start": -0.1,
                "robot.theta_start": 1.4707963267948966, "robot.v_start": 1.0,
                "robot.omega_start": 1.0, "controller.m": 10.0},
        "cases": [{"name": "torque_fl", "set": {"controller.law": "torque_fl"}},
                  {"name": "torque_fl_chaos", "set": {"controller.law": "torque_fl_chaos",
                                                      "controller.pole1": -150.0,
                                                      "controller.pole2": -150.0}}],
        "montecarlo": {"samples": samples, "seed": seed,
                       "parameters": {"robot.m": {"dist": "uniform", "low": 7.0,
                                                  "high": 13.0}}},
        "metrics": {"transient": 0.0, "velocity": ["robot.v", "robot.omega"],
                    "torque": ["controller.tau1", "controller.tau2"],
                    "position": ["robot.x", "robot.y"],
                    "reference": ["reference.x_r", "reference.y_r"]},
        **extra,
    }


def without_wall(summary: pd.DataFrame) -> pd.DataFrame:
    return summary.drop(columns=["wall_time_s"]).reset_index(drop=True)


def dataset(out: Path) -> pd.DataFrame:
    """The time series dataset as pyarrow reads it (Hive partitions), sorted."""
    table = ds.dataset(out / "timeseries", partitioning="hive").to_table().to_pandas()
    table["case"] = table["case"].astype(str)
    return table.sort_values(["case", "time"]).reset_index(drop=True)


# -- the samples -------------------------------------------------------------------------------

N = 4000
DISTRIBUTIONS = [
    ({"dist": "uniform", "low": 7.0, "high": 13.0}, stats.uniform(7.0, 6.0)),
    ({"dist": "normal", "mean": 10.0, "std": 1.5}, stats.norm(10.0, 1.5)),
    ({"dist": "normal", "mean": 10.0, "std": 2.0, "low": 9.0, "high": 16.0},
     stats.truncnorm(-0.5, 3.0, loc=10.0, scale=2.0)),
    ({"dist": "lognormal", "mu": -4.6, "sigma": 0.5}, stats.lognorm(0.5, scale=np.exp(-4.6))),
]


@pytest.mark.parametrize(("spec", "reference"), DISTRIBUTIONS,
                         ids=["uniform", "normal", "truncated_normal", "lognormal"])
def test_samples_follow_the_named_distribution(spec, reference):
    mc = MonteCarloConfig.model_validate({"samples": N, "seed": 3, "parameters": {"a.p": spec}})
    x = np.array([s["a.p"] for s in draw(mc)])
    assert len(x) == N and np.isfinite(x).all()
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    assert x.mean() == pytest.approx(reference.mean(), abs=4 * reference.std() / np.sqrt(N))
    lo, hi = reference.support()
    assert lo <= x.min() and x.max() <= hi


def test_choice_frequencies_and_values():
    spec = {"dist": "choice", "values": ["circle", "sine", 3.5], "p": [0.5, 0.3, 0.2]}
    mc = MonteCarloConfig.model_validate({"samples": N, "seed": 1, "parameters": {"k.v": spec}})
    x = [s["k.v"] for s in draw(mc)]
    counts = [x.count(v) for v in spec["values"]]
    assert sum(counts) == N and isinstance(x[x.index(3.5)], float)
    assert stats.chisquare(counts, [N * p for p in spec["p"]]).pvalue > 1e-3


def test_sampling_recipe_seed_and_independent_streams():
    """The documented recipe: parameter k's values are one vectorised draw from
    default_rng([seed, crc32(k)]); a parameter added does not change the others."""
    one = {"robot.m": {"dist": "uniform", "low": 7.0, "high": 13.0}}
    two = {"controller.alpha": {"dist": "lognormal", "mu": -4.6, "sigma": 0.5}, **one}
    a = draw(MonteCarloConfig.model_validate({"samples": 5, "seed": 11, "parameters": one}))
    b = draw(MonteCarloConfig.model_validate({"samples": 5, "seed": 11, "parameters": two}))
    c = draw(MonteCarloConfig.model_validate({"samples": 5, "seed": 12, "parameters": one}))
    expected = np.random.default_rng([11, zlib.crc32(b"robot.m")]).uniform(7.0, 13.0, 5)
    assert [s["robot.m"] for s in a] == expected.tolist() == [s["robot.m"] for s in b]
    assert [s["robot.m"] for s in c] != expected.tolist()


MC_ERRORS = [
    ({"dist": "uniform", "low": 2.0, "high": 1.0}, "montecarlo.parameters.robot.m.uniform",
     "low (2.0) must be below high (1.0)"),
    ({"dist": "gamma", "k": 1.0}, "montecarlo.parameters.robot.m", "does not match any of the"),
    ({"dist": "normal", "mean": 10.0}, "montecarlo.parameters.robot.m.normal.std",
     "required key is missing"),
    ({"dist": "normal", "mean": 10.0, "std": 1.0, "low": 20.0},
     "montecarlo.parameters.robot.m.normal", "keeps only 0 of the normal's probability"),
    ({"dist": "choice", "values": [1.0, 2.0], "p": [1.0]},
     "montecarlo.parameters.robot.m.choice", "p has 1 entries, values 2"),
    ({"dist": "uniform", "low": 7.0, "high": 13.0, "hgh": 1.0},
     "montecarlo.parameters.robot.m.uniform.hgh", "unknown key"),
]


@pytest.mark.parametrize(("spec", "loc", "text"), MC_ERRORS,
                         ids=["order", "unknown", "missing", "truncation", "p", "typo"])
def test_montecarlo_schema_errors(loop_file, spec, loc, text):
    data = mass_experiment(loop_file)
    data["montecarlo"]["parameters"]["robot.m"] = spec
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    assert [p[0] for p in info.value.problems] == [loc], info.value.problems
    assert text in info.value.problems[0][1]


def test_montecarlo_keys_clash_with_grid_and_case_keys(loop_file):
    data = mass_experiment(loop_file, grid={"robot.m": [8.0, 9.0]})
    data["cases"][0]["set"]["robot.m"] = 10.0
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    assert sorted(info.value.problems) == [
        ("cases[0].set.robot.m", "'robot.m' is also a Monte Carlo parameter"),
        ("cases[0].set.robot.m", "'robot.m' is also a grid key"),
        ("montecarlo.parameters.robot.m", "'robot.m' is also a grid key")]
    data = mass_experiment(loop_file)
    data["montecarlo"]["parameters"]["robot.m"] = {"dist": "choice", "values": ["heavy"]}
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    loc, msg = info.value.problems[0]
    assert loc == "montecarlo.parameters.robot.m" and "not a valid Real value" in msg


def test_cases_times_samples_with_stable_ids(loop_file):
    exp = load_experiment(mass_experiment(loop_file, samples=3), validate_fmus=False)
    masses = np.random.default_rng([7, zlib.crc32(b"robot.m")]).uniform(7.0, 13.0, 3)
    assert len(exp.cases) == 6
    for k, case in enumerate(exp.cases):
        law, i = ("torque_fl", "torque_fl_chaos")[k // 3], k % 3
        digest = hashlib.sha1(json.dumps([["robot.m", masses[i]]]).encode()).hexdigest()[:8]
        assert case.id == f"{law}__mc{i:04d}-{digest}" and case.sample == i
        assert case.system.components["robot"].parameters["m"] == masses[i]
        assert case.system.components["controller"].parameters["m"] == 10.0
    again = load_experiment(mass_experiment(loop_file, samples=3), validate_fmus=False)
    assert [c.id for c in again.cases] == [c.id for c in exp.cases]


# -- the executors -----------------------------------------------------------------------------

def test_same_seed_same_cases_and_results_on_every_executor(loop_file, tmp_path):
    from distributed import LocalCluster

    exp = load_experiment(mass_experiment(loop_file, samples=3))
    serial = run_experiment(exp, out_dir=tmp_path / "serial", executor="serial")
    procs = run_experiment(load_experiment(mass_experiment(loop_file, samples=3)),
                           out_dir=tmp_path / "processes", executor="processes", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        dask = run_experiment(load_experiment(mass_experiment(loop_file, samples=3)),
                              out_dir=tmp_path / "dask", executor="dask",
                              scheduler=cluster.scheduler_address)
    assert dask.executor.startswith("dask (tcp://127.0.0.1:") and "2 worker(s)" in dask.executor
    assert serial.ok and procs.ok and dask.ok
    ids = [c.id for c in exp.cases]
    for res in (serial, procs, dask):
        assert list(res.summary["case"]) == ids and sorted(res.ran) == sorted(ids)
        pd.testing.assert_frame_equal(without_wall(res.summary), without_wall(serial.summary))
    for name in ("processes", "dask"):
        pd.testing.assert_frame_equal(dataset(tmp_path / name), dataset(tmp_path / "serial"))
    # pandas and dask.dataframe read the same dataset
    import dask.dataframe as dd

    by_arrow = dataset(tmp_path / "serial")
    for frame in (pd.read_parquet(tmp_path / "serial" / "timeseries"),
                  dd.read_parquet(tmp_path / "serial" / "timeseries").compute()):
        frame["case"] = frame["case"].astype(str)
        frame = frame.sort_values(["case", "time"]).reset_index(drop=True)
        pd.testing.assert_frame_equal(frame[by_arrow.columns], by_arrow)
    # the reference: each case run on its own by run_system, outside the sweep machinery
    frames = dataset(tmp_path / "serial")
    s = serial.summary.set_index("case")
    for case in exp.cases:
        alone = run_system(load_system(loop_file, overrides=case.applied))
        assert alone.ok
        mine = frames[frames["case"] == case.id].drop(columns="case").reset_index(drop=True)
        pd.testing.assert_frame_equal(mine, alone.dataframe[mine.columns])
        tau = alone.dataframe[["controller.tau1", "controller.tau2"]].to_numpy()
        assert s.loc[case.id, "torque_energy_sum"] == pytest.approx((tau ** 2).sum(), rel=1e-12)
        assert s.loc[case.id, "robot.m"] == case.applied["robot.m"]
    # the mass matters: three masses, three torque energies per law
    assert s["torque_energy_sum"].nunique() == 6


def test_fmus_are_extracted_once_per_worker(loop_file, monkeypatch):
    import fmpy

    exp = load_experiment(mass_experiment(loop_file, samples=3, stop=0.05))
    clear_fmu_cache()
    calls = []
    real = fmpy.extract
    monkeypatch.setattr(fmpy, "extract", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    with SerialExecutor() as ex:
        res = run_experiment(exp, executor=ex)
        assert res.ok and len(res.runs) == 6
        fmus = {str(Path(c.fmu).resolve()) for c in exp.cases[0].system.components.values()}
        assert sorted(calls) == sorted(fmus)
    assert len(calls) == 4


# -- interruption, resume, failures ------------------------------------------------------------

def _parts(out: Path) -> dict:
    return {p.stem: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (out / "summary_parts").glob("*.parquet")}


def test_an_interrupted_sweep_resumes_without_redoing_finished_cases(loop_file, tmp_path):
    data = mass_experiment(loop_file, samples=8, stop=1.0)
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
    assert 3 <= len(before) < 16, proc.stderr.read().decode()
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


def test_cli_executor_options(loop_file, tmp_path, capsys):
    path = tmp_path / "mc.yaml"
    path.write_text(yaml.safe_dump(mass_experiment(loop_file, samples=1, stop=0.05)))
    assert main(["run", str(path), "--executor", "processes", "--scheduler", "tcp://x:1"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--executor", "serial"]) == 0
    assert "2 case(s): ran 2 on serial, 1 worker(s); 2 ok, 0 failed" in capsys.readouterr().out
    assert main(["run", str(path), "--out", str(out), "--resume", "--workers", "2"]) == 0
    assert "ran 0 on processes (nothing to run), 2 already finished (--resume)" in \
        capsys.readouterr().out
    assert issubclass(SerialExecutor, Executor)


@pytest.mark.parametrize(("status", "finished"), [("ok", True), ("failed", True),
                                                  ("interrupted", False)])
def test_resume_reruns_a_case_stopped_by_a_signal(tmp_path, status, finished):
    """A finished case (ok, or failed on its own) is kept by --resume; one that Ctrl-C or
    SIGTERM stopped part-way ("interrupted") is not finished and runs again."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from orchestrator.sweep.store import FINGERPRINT_KEY, ResultStore

    store = ResultStore(tmp_path)
    part = store.part_path("c1")
    part.parent.mkdir(parents=True)
    table = pa.table({"case": ["c1"], "status": [status]})
    pq.write_table(table.replace_schema_metadata({FINGERPRINT_KEY: b"fp"}), part)
    kept = store.prepare({"c1": "fp"}, resume=True)
    assert ("c1" in kept) is finished
    assert part.exists() is finished


def test_workers_of_both_parallel_executors_ignore_sigint():
    """A terminal's Ctrl-C goes to the whole process group: the workers of `processes`
    and of dask's local cluster must ignore it (the parent stops the sweep; a
    KeyboardInterrupt inside an FMU's Python would be fatal). The end-to-end check, Ctrl-C
    then --resume: tests/system/test_errors.py."""
    import signal

    from orchestrator.sweep.executors import DaskExecutor, ProcessExecutor

    with ProcessExecutor(workers=1) as ex:
        (_, handler), = ex.map_unordered(signal.getsignal, [(signal.SIGINT,)])
    assert handler == signal.SIG_IGN
    with DaskExecutor(workers=1) as ex:
        handlers = ex._client.run(signal.getsignal, signal.SIGINT)
        (_, in_task), = ex.map_unordered(signal.getsignal, [(signal.SIGINT,)])
    assert list(handlers.values()) == [signal.SIG_IGN]
    assert in_task == signal.SIG_IGN
