"""Sweeps of the faulty FMU (orchestrator.sweep): a crashing or hanging case is recorded
as that case's failure, naming it, and the sweep goes on, on every executor; --resume
does not rerun it unless --retry-failed; the fingerprint covers the FMU's bytes; a Dask
task that raises comes back as its exception (it crashed the runner: 'tuple' object has
no attribute 'row')."""

from __future__ import annotations

import shutil
import textwrap

import pytest

from orchestrator import load_experiment, run_experiment
from orchestrator.cosim.isolated import Supervision
from orchestrator.sweep.store import fingerprint
from tests.robust.conftest import MODES

CASES = ("none", "segfault", "hang_step", "exit")
EXPECTED = {"none": ("ok", ""),
            "segfault": ("failed", "robot: fmi2DoStep at t=0.35 s: the process died (SIGSEGV)"),
            "hang_step": ("failed", "robot: fmi2DoStep at t=0.35 s: no return within the "
                                    "step timeout (2 s); the process was killed"),
            "exit": ("failed", "robot: fmi2DoStep at t=0.35 s: the process exited (status 0) "
                               "before the run ended")}


def _experiment(faulty_system, tmp_path):
    system = faulty_system("none", extra="")
    path = tmp_path / "exp.yaml"
    cases = "\n".join(f"  - name: {m}\n    set: {{robot.mode: {MODES[m]}}}" for m in CASES)
    path.write_text(textwrap.dedent(f"""\
        name: faulty_sweep
        system: {system}
        set: {{simulation.step_timeout: 2}}
        cases:
        """) + cases + "\n")
    return path


def _check(res):
    rows = {r.name: (r.status, r.message) for r in res.summary.itertuples()}
    assert rows == EXPECTED


@pytest.mark.parametrize("executor", ["serial", "processes",
                                      pytest.param("dask", marks=pytest.mark.dask_cluster)])
def test_a_crashing_case_is_recorded_and_the_sweep_goes_on(faulty_system, tmp_path, executor,
                                                           request):
    path = _experiment(faulty_system, tmp_path)
    kw = {"workers": 2}
    if executor == "dask":
        kw = {"scheduler": request.getfixturevalue("dask_cluster").scheduler_address}
    out = tmp_path / "out"
    res = run_experiment(load_experiment(path), out_dir=out, executor=executor, plots=False,
                         **kw)
    _check(res)
    assert sorted(res.ran) == sorted(c.id for c in res.experiment.cases)
    again = run_experiment(load_experiment(path), out_dir=out, executor=executor, plots=False,
                           resume=True, **kw)
    assert again.ran == [] and len(again.resumed) == 4  # nothing re-run, crashers included
    _check(again)
    if executor == "serial":
        retried = run_experiment(load_experiment(path), out_dir=out, executor=executor,
                                 plots=False, resume=True, retry_failed=True)
        assert len(retried.ran) == 3 and len(retried.resumed) == 1
        _check(retried)


def test_an_in_process_sweep_and_environment_failures(faulty_system, tmp_path):
    path = _experiment(faulty_system, tmp_path)
    exp = load_experiment(path)
    exp.cases[:] = [c for c in exp.cases if c.name == "none"]
    res = run_experiment(exp, out_dir=tmp_path / "o", plots=False,
                         supervision=Supervision(in_process=True))
    assert res.ok


def test_the_fingerprint_covers_the_fmus_content(faulty_system, faulty_fmu, tmp_path):
    copy = tmp_path / "copy.fmu"
    shutil.copy(faulty_fmu, copy)
    path = _experiment(faulty_system, tmp_path)
    path.write_text(path.read_text())
    text = (tmp_path / "faulty.yaml").read_text().replace(str(faulty_fmu), str(copy))
    (tmp_path / "faulty.yaml").write_text(text)
    exp = load_experiment(path)
    before = fingerprint(exp.cases[0], exp.metrics)
    with open(copy, "ab") as f:  # another FMU at the same path (a rebuilt one)
        f.write(b"\0")
    exp = load_experiment(path)
    assert fingerprint(exp.cases[0], exp.metrics) != before


def test_a_dask_task_that_raises_comes_back_as_its_exception(dask_cluster):
    from orchestrator.sweep.executors import DaskExecutor

    ex = DaskExecutor(scheduler=dask_cluster.scheduler_address)
    try:
        got = dict(ex.map_unordered(_fails_on_two, [(1,), (2,)]))
    finally:
        ex.close()
    assert got[0] == 1 and isinstance(got[1], ZeroDivisionError)


def _fails_on_two(x):
    return x if x != 2 else 1 / 0


def test_no_worker_or_child_outlives_a_sigkilled_sweep(faulty_system, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from tests.robust.test_isolation import _alive, _children

    path = _experiment(faulty_system, tmp_path)
    path.write_text(path.read_text().replace("simulation.step_timeout: 2",
                                             "simulation.step_timeout: 0")
                    .replace(f"robot.mode: {MODES['none']}", f"robot.mode: {MODES['hang_step']}"))
    exe = os.path.join(os.path.dirname(sys.executable), "gyrobot")
    proc = subprocess.Popen([exe, "run", str(path), "--out", str(tmp_path / "o"), "-q",
                             "--workers", "2"], stderr=subprocess.DEVNULL)

    def tree(pid):
        out = []
        for kid in _children(pid):
            out += [kid, *tree(kid)]
        return out

    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # two workers, each with a hanging case's child
            if len(tree(proc.pid)) >= 4:  # 2 workers (forked), their 2 children
                break
            time.sleep(0.2)
        time.sleep(0.5)
        found = tree(proc.pid)
        assert len(found) >= 4, found
    finally:  # also when the assertion fails: no hanging sweep left behind
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + 5
    while any(_alive(p) for p in found) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [p for p in found if _alive(p)] == []


def test_a_flooding_case_spills_beside_its_files(faulty_system, tmp_path):
    path = _experiment(faulty_system, tmp_path)
    path.write_text(path.read_text().replace(f"robot.mode: {MODES['none']}",
                                             f"robot.mode: {MODES['flood']}, robot.at: 0.9"))
    exp = load_experiment(path)
    exp.cases[:] = exp.cases[:1]
    res = run_experiment(exp, out_dir=tmp_path / "o", executor="serial", plots=False)
    assert res.ok
    log = tmp_path / "o" / "cases" / f"{exp.cases[0].id}.log"
    assert log.stat().st_size > 2**20  # the 1 MiB messages of t = 0.9 and 0.95
    assert not (tmp_path / "o" / "cases" / f"{exp.cases[0].id}.partial.arrows").exists()
