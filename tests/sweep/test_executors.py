"""The executors (orchestrator.sweep.executors, issue 7): the same seed gives the same
cases and the same results on ``serial``, ``processes`` and a real ``dask.distributed``
cluster started here on localhost, all equal to the same cases run one by one outside the
sweep machinery (``run_system``); each worker extracts an FMU once; the workers ignore
SIGINT; the CLI's executor options."""

from pathlib import Path

import pandas as pd
import pytest
import yaml

from orchestrator import load_experiment, load_system, run_experiment, run_system
from orchestrator.cli.main import main
from orchestrator.cosim import extracted
from orchestrator.sweep.executors import Executor, SerialExecutor
from tests.sweep.conftest import dataset, mass_experiment, without_wall


def test_same_seed_same_cases_and_results_on_every_executor(loop_file, tmp_path, dask_cluster):
    # 0.1 s (100 steps, 11 rows stored): the checks are equalities between executors and
    # with run_system, and four distinct torque energies (two masses, two laws: the mass
    # matters); two samples, four cases, still two at once on each pool's two workers
    # (a third sample ran 8 more cases: two per executor and two references)
    exp = load_experiment(mass_experiment(loop_file, samples=2, stop=0.1))
    serial = run_experiment(exp, out_dir=tmp_path / "serial", executor="serial")
    procs = run_experiment(load_experiment(mass_experiment(loop_file, samples=2, stop=0.1)),
                           out_dir=tmp_path / "processes", executor="processes", workers=2)
    dask = run_experiment(load_experiment(mass_experiment(loop_file, samples=2, stop=0.1)),
                          out_dir=tmp_path / "dask", executor="dask",
                          scheduler=dask_cluster.scheduler_address)
    assert dask.executor.startswith("dask (tcp://127.0.0.1:") and \
        f"{len(dask_cluster.workers)} worker(s)" in dask.executor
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
    # the reference: each case run on its own by run_system, outside the sweep machinery,
    # recording every step (the metrics see every step, issue 18); the sweep's rows
    # (every 10th step: record.interval 1e-2) are every 10th of its rows
    frames = dataset(tmp_path / "serial")
    s = serial.summary.set_index("case")
    for case in exp.cases:
        fine = run_system(load_system(loop_file, overrides={**case.applied,
                                                            "record.interval": 1e-3}))
        assert fine.ok and len(fine.dataframe) == 101
        mine = frames[frames["case"] == case.id].drop(columns="case").reset_index(drop=True)
        assert len(mine) == 11
        pd.testing.assert_frame_equal(
            mine, fine.dataframe[mine.columns].iloc[::10].reset_index(drop=True))
        tau = fine.dataframe[["controller.tau1", "controller.tau2"]].to_numpy()
        assert s.loc[case.id, "torque_energy_sum"] == pytest.approx((tau ** 2).sum(), rel=1e-12)
        assert s.loc[case.id, "robot.m"] == case.applied["robot.m"]
    # the mass matters: two masses, two torque energies per law
    assert len(exp.cases) == 4 and s["torque_energy_sum"].nunique() == 4


def test_fmus_are_extracted_once_per_worker(loop_file, monkeypatch):
    from orchestrator.system import fmufile

    # one sample: two cases, each loading the same four FMUs (three samples ran 4 more)
    exp = load_experiment(mass_experiment(loop_file, samples=1, stop=0.05))
    extracted.clear()
    calls = []
    real = fmufile.safe_extract
    monkeypatch.setattr(fmufile, "safe_extract",
                        lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    with SerialExecutor() as ex:
        res = run_experiment(exp, executor=ex)
        assert res.ok and len(res.runs) == 2
        fmus = {str(Path(c.fmu).resolve()) for c in exp.cases[0].system.components.values()}
        assert sorted(calls) == sorted(fmus)
    assert len(calls) == 4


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


def test_workers_of_both_parallel_executors_record_signals():
    """A terminal's Ctrl-C goes to the whole process group: the workers of `processes`
    and of dask's local cluster record SIGINT and SIGTERM (orchestrator.interrupt) instead
    of acting on them (a KeyboardInterrupt inside an FMU's Python would be fatal); the
    case running then stops at its next check. The end-to-end checks:
    tests/robust/test_signals.py, tests/acceptance/test_errors.py."""
    import signal

    from orchestrator.interrupt import _record
    from orchestrator.sweep.executors import DaskExecutor, ProcessExecutor

    both = [(signal.SIGINT,), (signal.SIGTERM,)]
    with ProcessExecutor(workers=1) as ex:
        handlers = dict(ex.map_unordered(signal.getsignal, both))
    assert handlers == {0: _record, 1: _record}
    with DaskExecutor(workers=1) as ex:
        handlers = ex._client.run(signal.getsignal, signal.SIGINT)
        in_task = dict(ex.map_unordered(signal.getsignal, both))
        callbacks = ex._client.run(_periodic_callbacks)
    assert list(handlers.values()) == [_record]
    assert in_task == {0: _record, 1: _record}
    # the local cluster's workers run without Dask's statistical profiler and tick every
    # second (executors.LOCAL_CLUSTER_CONFIG): no "profile" callbacks, the setting False
    # in them; their "tick" callback every 1000 ms (Dask's default: 20)
    [(names, enabled, tick_ms)] = callbacks.values()
    assert enabled is False and "tick" in names and not any("profile" in n for n in names)
    assert tick_ms == 1000


def _periodic_callbacks(dask_worker):
    import dask

    return sorted(dask_worker.periodic_callbacks), \
        dask.config.get("distributed.worker.profile.enabled"), \
        dask_worker.periodic_callbacks["tick"].callback_time


def test_a_warmed_up_pool_starts_its_workers_before_the_first_task():
    """ProcessExecutor.warm_up: the workers start from a background thread (while the CLI
    loads the experiment) and the cases then run on those same processes."""
    import os
    import time

    from orchestrator.sweep.executors import ProcessExecutor

    with ProcessExecutor(2) as ex:
        ex.warm_up()
        deadline = time.monotonic() + 60
        while len(ex._pool._processes) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        started = set(ex._pool._processes)
        assert len(started) == 2
        pids = {pid for _, pid in ex.map_unordered(os.getpid, [()] * 6)}
        assert pids <= started and os.getpid() not in pids


def test_workers_do_not_import_a_package_of_the_current_folder(loop_file, tmp_path):
    """Run from a folder holding another `orchestrator` package (another checkout, say):
    the processes' workers still import the installed gyrobot (the forkserver is started
    with `python -c`, which would put the current folder first on its path)."""
    import os
    import subprocess
    import sys

    shadow, marker = tmp_path / "orchestrator", tmp_path / "shadow_imported"
    shadow.mkdir()
    (shadow / "__init__.py").write_text(f"open({str(marker)!r}, 'a').write('x')\n"
                                        "raise ImportError('the shadow package')\n")
    path = tmp_path / "mc.yaml"
    path.write_text(yaml.safe_dump(mass_experiment(loop_file, samples=1, stop=0.02)))
    exe = Path(sys.executable).with_name("gyrobot")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONSAFEPATH"}  # gyrobot's own
    done = subprocess.run([str(exe), "run", str(path), "--out", str(tmp_path / "out"),
                           "--executor", "processes", "--workers", "2", "-q"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    summary = pd.read_parquet(tmp_path / "out" / "summary.parquet")
    assert list(summary["status"]) == ["ok", "ok"]
    assert not marker.exists()  # (it was imported, by the forkserver, before the fix)
