"""The master on real FMUs (pythonfmu fixtures): raw FMI calls, failures with partial
results on disk, writers and their metadata, and the ``gyrobot`` command line."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from orchestrator import load_system, read_parquet_metadata, run_system
from orchestrator.cli.main import main
from orchestrator.results.writers import atomic_file
from tests.systems import loop_system


def system_dict(fixture_fmu, algorithm="gauss-seidel", **a_params):
    return loop_system(fixture_fmu, algorithm=algorithm, a=a_params)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmu_loop_closed_form(fixture_fmu, algorithm):
    """x' = -x by an Euler-integrator FMU and a feedthrough-gain FMU: x_k = (1 - h)^k."""
    res = run_system(load_system(system_dict(fixture_fmu, algorithm)))
    assert res.ok, res.message
    df = res.dataframe
    k = np.arange(21)
    np.testing.assert_allclose(df["a.y"], 0.95 ** k, rtol=1e-13)
    np.testing.assert_allclose(df["g.y"], -(0.95 ** k), rtol=1e-13)
    assert df["a.count"].tolist() == list(k)
    assert df["time"].iloc[-1] == 1.0 and len(df) == 21


def write_yaml(tmp_path, cfg, name="sys.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize("mode, status, words", [
    (1, "discard", "fixture refused the step at t=0.5"),
    (2, "fatal", "RuntimeError('fixture raised at t=0.5')"),
    (3, "non-finite output", "y = nan"),
])
def test_failure_partial_result_on_disk(fixture_fmu, tmp_path, capsys, mode, status, words):
    cfg = system_dict(fixture_fmu, fail_at=0.5, fail_mode=mode)
    path = write_yaml(tmp_path, cfg)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--format", "both", "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert "the run failed: a:" in err and words in err and "Traceback" not in err
    df = pd.read_csv(out / "loop.csv")
    # the step from t=0.5 fails (NaN: found in the values at its end, 0.55); the rows up
    # to t=0.5 are kept
    last = 0.55 if mode == 3 else 0.5
    assert df["time"].iloc[-1] == pytest.approx(0.5) and len(df) == 11
    np.testing.assert_allclose(df["a.y"], 0.95 ** np.arange(len(df)), rtol=1e-13)
    meta = read_parquet_metadata(out / "loop.parquet")
    assert meta["status"] == "failed"
    assert meta["failure"]["instance"] == "a" and meta["failure"]["status"] == status
    assert meta["failure"]["time"] == pytest.approx(last)
    assert words in meta["failure"]["message"]
    assert len(pd.read_parquet(out / "loop.parquet")) == len(df)
    assert json.loads((out / "loop.meta.json").read_text())["status"] == "failed"


def test_parquet_metadata(fixture_fmu, tmp_path):
    path = write_yaml(tmp_path, system_dict(fixture_fmu))
    assert main(["run", str(path), "--out", str(tmp_path), "--quiet"]) == 0
    pfile = tmp_path / "loop.parquet"
    meta = read_parquet_metadata(pfile)
    import importlib.metadata

    assert meta["gyrobot_version"] == importlib.metadata.version("gyrobot")
    assert meta["algorithm"] == "gauss-seidel" and meta["step"] == 0.05
    assert meta["status"] == "ok" and meta["message"] == ""
    assert meta["fmus"]["a"]["model_name"] == "RampIntegrator"
    assert meta["fmus"]["g"]["generation_tool"].startswith("PythonFMU")
    assert b"gyrobot" in pq.read_schema(pfile).metadata
    from fmpy import read_model_description

    assert meta["fmus"]["a"]["guid"] == read_model_description(
        meta["fmus"]["a"]["path"], validate=False).guid
    assert meta["config"]["components"]["a"]["parameters"] == {"y0": 1.0}
    assert meta["config"]["simulation"]["n_steps"] == 20
    assert [f for f in os.listdir(tmp_path) if f.endswith(".tmp")] == []


def test_atomic_write_keeps_old_file(tmp_path):
    target = tmp_path / "r.csv"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_file(target, "w") as f:
        f.write("half a new fi")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old\n"
    assert os.listdir(tmp_path) == ["r.csv"]


def test_cli_validate_and_errors(fixture_fmu, tmp_path, capsys):
    good = write_yaml(tmp_path, system_dict(fixture_fmu))
    assert main(["validate", str(good)]) == 0
    assert "valid: 2 components, 2 connections, 20 steps" in capsys.readouterr().out
    cfg = system_dict(fixture_fmu)
    cfg["connections"].append("a.y -> g.nope")
    cfg["simulation"]["stpe"] = 1
    bad = write_yaml(tmp_path, cfg, "bad.yaml")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "simulation.stpe: unknown key" in err
    assert "Traceback" not in err
    assert main(["run", str(bad), "--quiet"]) == 2
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read the file" in capsys.readouterr().err
    assert main(["run", str(good), "--format", "xml"]) == 2
    assert main(["build", "--only", "nothing"]) == 2
    assert "unknown component (allowed: gyroscope" in capsys.readouterr().err


def test_cli_info(fixture_fmu, capsys):
    assert main(["info", str(fixture_fmu("gain.py"))]) == 0
    out = capsys.readouterr().out
    assert "model Gain, FMI 2.0" in out and "interfaces: Co-Simulation" in out
    flat = " ".join(out.split())  # issue 15: the flags in words, wrapped
    assert "no: interpolates inputs, runs asynchronously, can be instantiated only once per " \
           "process, gets and sets its FMU state" in flat
    line = next(s for s in out.splitlines() if s.split()[:1] == ["y"])
    assert line.split()[1:4] == ["Real", "output", "continuous"] and line.endswith("u")
    assert main(["info", "no_such.fmu"]) == 2


def test_console_script_exit_code(fixture_fmu, tmp_path):
    """The installed ``gyrobot`` entry point (a new process) exits non-zero on failure."""
    path = write_yaml(tmp_path, system_dict(fixture_fmu, fail_at=0.2, fail_mode=1))
    exe = os.path.join(os.path.dirname(sys.executable), "gyrobot")
    proc = subprocess.run([exe, "run", str(path), "--out", str(tmp_path), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "a: fmi2DoStep at t=0.2 s returned discard" in proc.stderr


def test_cli_run_names_the_loop_and_says_when_the_compiled_one_is_missing(
        fixture_fmu, tmp_path, capsys, monkeypatch):
    from orchestrator.cosim.native import lib as native

    monkeypatch.delenv("GYROBOT_NATIVE", raising=False)
    path = write_yaml(tmp_path, system_dict(fixture_fmu))
    assert main(["run", str(path), "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr()
    assert "(gauss-seidel, native loop)" in out.out and "note:" not in out.err
    (a_file,) = (tmp_path / "a").glob("*.parquet")
    assert read_parquet_metadata(a_file)["loop"] == "native"
    monkeypatch.setattr(native, "_LIB", None)  # as if built without a compiler
    monkeypatch.setattr(native, "_WHY_NOT", "orchestrator.cosim.native._native is not built (test)")
    assert main(["run", str(path), "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr()
    assert "(gauss-seidel, python loop)" in out.out
    assert "note: the compiled stepping loop is not available (orchestrator.cosim.native." \
           "_native is not built (test)); the Python loop ran (same results)" in out.err
    (b_file,) = (tmp_path / "b").glob("*.parquet")
    assert read_parquet_metadata(b_file)["loop"] == "python"
    pd.testing.assert_frame_equal(pd.read_parquet(a_file), pd.read_parquet(b_file),
                                  check_exact=True)
