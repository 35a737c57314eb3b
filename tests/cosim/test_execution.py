"""The run of one system (orchestrator/cosim/execution.py): ``run_system``, its
``RunResult`` (a failure keeps the rows recorded before it), the metadata and the
clean-up of the slaves.

The example system's four gyrobot FMUs run end to end: each passes fmpy validation
(tests/cosim/conftest.py); the reference the controller received is the analytic unit
circle at the recorded times (so time and wiring are right); the fl law with both poles at
-100 drives the robot onto the circle under both coupling schemes.
"""

import math

import numpy as np
import pytest

from orchestrator import load_system, run_system
from orchestrator.errors import SlaveError
from tests import mocks
from tests.mocks import run


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_circle_end_to_end(circle_config, algorithm):
    system = load_system(circle_config, overrides={"simulation.algorithm": algorithm})
    assert system.n_steps == 2000 and system.record_every == 10
    res = run_system(system)
    assert res.ok, res.message
    df = res.dataframe
    t = df["time"].to_numpy()
    assert len(t) == 201 and t[-1] == 2.0
    np.testing.assert_allclose(df["reference.x_r"], np.cos(t), atol=1e-12)
    np.testing.assert_allclose(df["reference.y_r"], np.sin(t), atol=1e-12)
    # initial offset 0.1 m in x and y, then convergence (closed-loop poles at -100)
    assert abs(df["robot.x"].iloc[0] - 1.1) < 1e-15 and abs(df["robot.y"].iloc[0] + 0.1) < 1e-15
    late = t >= 1.0
    err = np.hypot(df["robot.x"] - np.cos(t), df["robot.y"] - np.sin(t))[late]
    assert err.max() < 1e-6
    assert (df["controller.singular_steps"] == 0).all()
    assert np.isfinite(df.drop(columns="controller.singular_steps").to_numpy()).all()


@pytest.mark.parametrize("mode, status, text", [
    ("discard", "discard", "out of domain at t=0.3"),
    ("raise", "error", "ZeroDivisionError: boom at t=0.3"),
    ("nan", "non-finite output", "y = nan"),
])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_failure_keeps_partial_result(mode, status, text, algorithm):
    comps = {"f": mocks.Faulty("f", mode, fail_at=0.3), "delay": mocks.Delay("delay")}
    _, res = run(comps, ["f.y -> delay.u"], algorithm, stop=1.0, step=0.1)
    assert not res.ok and res.status == "failed"
    fail = res.failure
    assert fail.instance == "f" and fail.status == status and text in fail.message
    # the failing step starts at t = 0.3 (NaN: found in the values at its end, 0.4)
    assert math.isclose(fail.time, 0.4 if mode == "nan" else 0.3)
    df = res.dataframe
    assert df["time"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert np.isfinite(df.to_numpy(dtype=float)).all()
    assert "f" in res.metadata["failure"]["instance"]


def test_run_result_and_metadata_of_a_mock_run():
    """ramp -> delay, Jacobi, h = 0.1 over 0.4 s, a row every 2 steps: the delay shows
    ramp(t_{k-1}) at t_k (-1 at t0), so 0.1 at 0.2 and 0.3 at 0.4."""
    import importlib.metadata

    comps = {"ramp": mocks.Ramp("ramp"), "delay": mocks.Delay("delay")}
    _, res = run(comps, ["ramp.y -> delay.u"], "jacobi", stop=0.4, step=0.1, interval=0.2)
    assert (res.ok, res.status, res.failure, res.message) == (True, "ok", None, "")
    np.testing.assert_allclose(res.dataframe["time"], [0.0, 0.2, 0.4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.dataframe["delay.y"], [-1.0, 0.1, 0.3], rtol=0,
                               atol=1e-12)
    assert res.messages == {"ramp": [], "delay": []}
    assert 0.0 <= res.loop_time <= res.wall_time == res.metadata["wall_time_s"]
    meta = res.metadata
    assert meta["gyrobot_version"] == importlib.metadata.version("gyrobot")
    assert {k: meta[k] for k in ("algorithm", "order", "start", "stop", "step", "n_steps",
                                 "record_every", "status", "message", "failure", "loop")} \
        == {"algorithm": "jacobi", "order": ["ramp", "delay"], "start": 0.0, "stop": 0.4,
            "step": 0.1, "n_steps": 4, "record_every": 2, "status": "ok", "message": "",
            "failure": None, "loop": "python"}
    assert meta["fmus"]["delay"] == {"model_name": "Mock", "guid": "mock-Delay",
                                     "generation_tool": "mock", "path": "<mock delay>",
                                     "sha256": ""}  # a mock has no FMU file
    assert meta["config"]["record"] == {"variables": ["ramp.y", "delay.y"], "interval": 0.2,
                                        "every_steps": 2}
    # slaves passed in are the caller's: not terminated nor freed
    assert "terminate" not in comps["ramp"].calls and "free" not in comps["ramp"].calls


def test_metadata_describes_the_run(circle_config):
    """units from the model descriptions (fmpy's own read), each FMU's sha256 (hashlib of
    the file), the versions (importlib.metadata), the start time (UTC, ISO 8601)."""
    import datetime
    import hashlib
    import importlib.metadata
    import platform

    from fmpy import read_model_description

    system = load_system(circle_config, overrides={"simulation.stop": 0.01})
    before = datetime.datetime.now(datetime.timezone.utc)
    res = run_system(system)
    after = datetime.datetime.now(datetime.timezone.utc)
    meta = res.metadata
    assert list(meta["units"]) == list(res.dataframe.columns)
    assert meta["units"]["time"] == "s"
    for column, unit in meta["units"].items():
        if column == "time":
            continue
        instance, name = column.split(".", 1)
        md = read_model_description(circle_config["components"][instance]["fmu"])
        (var,) = [v for v in md.modelVariables if v.name == name]
        assert unit == (var.unit or ""), column
    assert meta["units"]["robot.x"] == "m" and meta["units"]["robot.omega"] == "rad/s"
    for instance, comp in circle_config["components"].items():
        with open(comp["fmu"], "rb") as f:
            assert meta["fmus"][instance]["sha256"] == hashlib.sha256(f.read()).hexdigest()
    assert meta["versions"] == {"python": platform.python_version(), **{
        name: importlib.metadata.version(name)
        for name in ("gyrobot", "fmpy", "pythonfmu", "numpy", "pandas", "pyarrow")}}
    started = datetime.datetime.fromisoformat(meta["started_utc"])
    assert started.utcoffset() == datetime.timedelta(0)
    assert before - datetime.timedelta(seconds=1) <= started <= after


def test_the_fmu_digest_is_cached_by_path_size_and_mtime(tmp_path):
    import hashlib
    import os

    from orchestrator.system.provenance import fmu_sha256

    path = tmp_path / "x.fmu"
    path.write_bytes(b"one")
    assert fmu_sha256(path) == hashlib.sha256(b"one").hexdigest()
    os.utime(path, ns=(1, 1))
    path.write_bytes(b"two")  # a new content, size and mtime: read again
    assert fmu_sha256(path) == hashlib.sha256(b"two").hexdigest()
    st = path.stat()
    path.write_bytes(b"owt")  # same size, the old mtime restored: the cached digest
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert fmu_sha256(path) == hashlib.sha256(b"two").hexdigest()


class _Stubborn(mocks.Ramp):
    """terminate fails with an error status, free raises."""

    def terminate(self):
        super().terminate()
        raise SlaveError(self.name, "fmi2Terminate", 3, "busy")

    def free(self):
        super().free()
        raise RuntimeError("double free")


def test_cleanup_frees_everything_and_skips_terminate_after_fatal():
    from orchestrator.cosim.execution import cleanup

    dead, other, stubborn, fine = (mocks.Ramp("dead"), mocks.Ramp("other"),
                                    _Stubborn("stubborn"), mocks.Ramp("fine"))
    dead._state = "fatal"      # returned Fatal: no call but free
    other._state = "fatal"     # fatal too, but not the failed instance: terminated
    slaves = {"dead": dead, "stubborn": stubborn, "other": other, "fine": fine}
    cleanup(slaves, "dead")  # raises nothing
    assert dead.calls == ["free"]
    assert stubborn.calls == other.calls == fine.calls == ["terminate", "free"]


def test_a_result_pickles_its_rows_once():
    """A sweep worker sends a RunResult to the parent: the arrays, not also the DataFrame
    made from them (which the unpickled result makes again on first use)."""
    import pickle

    import numpy as np

    from orchestrator.cosim.execution import RunResult

    res = RunResult(status="ok", columns={"time": np.arange(1001.0), "x": np.ones(1001)},
                    failure=None)
    before = len(pickle.dumps(res))
    assert res.dataframe.shape == (1001, 2)
    assert len(pickle.dumps(res)) == before
    again = pickle.loads(pickle.dumps(res))
    assert again.rows == 1001 and again.dataframe["x"].sum() == 1001.0
