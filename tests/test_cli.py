"""``gyrobot validate`` accepts what ``gyrobot run`` accepts: every experiment file of
experiments/, a broken copy of one refused with its problem named, warnings printed."""

import shutil
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
import yaml
from click.testing import CliRunner

from orchestrator.cli.main import cli, main
from tests.systems import loop_system

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.yaml"))


def gyrobot(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.out, out.err


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_every_experiment_file_validates(path, capsys):
    code, out, err = gyrobot(capsys, "validate", path)
    assert code == 0, err
    assert out.startswith(f"{path}: valid: ")


def test_a_broken_experiment_is_refused_with_its_problem(tmp_path, capsys):
    shutil.copytree(ROOT / "experiments" / "systems", tmp_path / "systems")
    text = (ROOT / "experiments" / "paper_table1.yaml").read_text()
    doc = yaml.safe_load(text)
    doc["cases"][0]["set"]["controller.law"] = "fll"
    broken = tmp_path / "broken.yaml"
    broken.write_text(yaml.safe_dump(doc, sort_keys=False))
    code, out, err = gyrobot(capsys, "validate", broken)
    assert code == 2 and out == ""
    assert f"  cases[0].set.controller.law: case '{doc['cases'][0]['name']}': law='fll' is " \
           f"not one of its allowed values 'fl', 'fl_chaos', 'torque_fl', " \
           f"'torque_fl_chaos'" in err, err


def test_unconnected_inputs_are_warnings(fixture_fmu, tmp_path, capsys):
    doc = loop_system(fixture_fmu)
    doc["connections"] = ["a.y -> g.u"]
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(doc))
    code, out, err = gyrobot(capsys, "validate", path)
    assert code == 0 and out.startswith(f"{path}: valid: 2 components, 1 connections")
    assert err == (f"warning: {path}: components.a.start.u: the input a.u is not connected "
                   f"and has no start value set: it keeps the FMU's start value 0\n")


def _command_paths(command, path=()):
    """The argument path of every command and subcommand of ``command`` (a click group)."""
    yield path
    for name, sub in getattr(command, "commands", {}).items():
        yield from _command_paths(sub, (*path, name))


@pytest.mark.parametrize("path", list(_command_paths(cli)),
                         ids=lambda p: " ".join(("gyrobot", *p)))
def test_help_names_no_internal_module(path):
    result = CliRunner().invoke(cli, [*path, "--help"], prog_name="gyrobot")
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"Usage: {' '.join(('gyrobot', *path))} ")
    for internal in ("orchestrator.", "fmus."):
        assert internal not in result.output, result.output


@pytest.mark.parametrize("option, version", [((), "2.0"), (("--fmi", "3"), "3.0")],
                         ids=["default FMI 2.0", "--fmi 3"])
def test_build_writes_the_fmi_version_asked_for(option, version, tmp_path, capsys):
    code, out, err = gyrobot(capsys, "build", "--only", "gyroscope", *option,
                             "--out", tmp_path)
    assert code == 0, err
    fmu = tmp_path / "Gyroscope.fmu"
    assert out == f"gyroscope: built {fmu} (FMI {version})\n"
    # the seconds of a build are announced as they start
    assert err == f"gyrobot: building {fmu} (FMI {version}; not built yet) ...\n"
    with zipfile.ZipFile(fmu) as zf:
        root = ElementTree.fromstring(zf.read("modelDescription.xml"))
    assert root.get("fmiVersion") == version


def test_build_refuses_another_fmi_version(tmp_path, capsys):
    code, out, err = gyrobot(capsys, "build", "--fmi", "1", "--out", tmp_path)
    assert code == 2 and out == ""
    assert "Invalid value for '--fmi': '1' is not one of '2', '3'." in err


def test_a_connection_typo_is_one_located_line(tmp_path, capsys):
    path = tmp_path / "typo.yaml"
    path.write_text("components:\n  g: {fmu: gyroscope}\n  c: {fmu: controller}\n"
                    "connections:\n  - g.theta -> c.theta_g\n  - g.theta_dot => c.theta_g_dot\n"
                    "simulation: {stop: 0.1, step: 0.01}\n")
    code, out, err = gyrobot(capsys, "validate", path)
    assert code == 2 and out == ""
    assert err.splitlines() == [
        f"error: {path}: 1 problem(s) in the system description:",
        "  connections[1]: 'g.theta_dot => c.theta_g_dot' is not a connection: expected "
        "'source.output -> target.input'"]


def test_a_system_run_progress_bar_is_labelled_with_the_system_name(
        fixture_fmu, tmp_path, capsys, monkeypatch):
    from orchestrator.results import terminal

    bars = []

    class Bar:
        def __init__(self, **kwargs):
            bars.append(kwargs)

        def update(self, n):
            pass

        def close(self):
            pass

    monkeypatch.setattr(terminal, "progress_bar", Bar)  # gyrobot's tqdm bars
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(loop_system(fixture_fmu, stop=0.1)))
    code, out, err = gyrobot(capsys, "run", path, "--out", tmp_path / "out")
    assert code == 0, err
    assert [bar["desc"] for bar in bars] == ["loop"]


def test_info_shows_descriptions_and_allowed_values(capsys):
    code, out, err = gyrobot(capsys, "info", "controller")
    assert code == 0, err
    lines = out.splitlines()
    assert all(len(line) <= 100 for line in lines), max(lines, key=len)
    i = next(k for k, line in enumerate(lines) if line.startswith("  law "))
    assert lines[i].split() == ["law", "String", "parameter", "fixed", "fl"]
    assert lines[i + 1:i + 5] == [
        "      control law: fl, fl_chaos, dfl, dfl_chaos (kinematic: v_cmd, omega_cmd), "
        "torque_fl,",
        "      torque_fl_chaos, torque_dfl, torque_dfl_chaos (dynamic: tau1, tau2)",
        "      allowed values: 'fl', 'fl_chaos', 'torque_fl', 'torque_fl_chaos', 'dfl', "
        "'dfl_chaos',",
        "      'torque_dfl', 'torque_dfl_chaos'"]
    assert lines[i + 5].split()[:2] == ["pole1", "Real"]


@pytest.mark.parametrize("setting, expected", [
    ("a.y00=2", "  --set a.y00: a (RampIntegrator) has no variable 'y00' (did you mean y0?)"),
    ("aa.y0=2", "  --set aa.y0: unknown component or section 'aa' (did you mean a?); "
                "allowed: a, g, simulation, record"),
    ("simulation.stpo=2", "  --set simulation.stpo: unknown key (a typo?); did you mean "
                          "'stop' or 'step'?"),
])
def test_set_errors_name_the_option_and_suggest_near_names(setting, expected, fixture_fmu,
                                                            tmp_path, capsys):
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(loop_system(fixture_fmu, stop=0.1)))
    code, _, err = gyrobot(capsys, "run", path, "--set", setting, "--out", tmp_path / "o")
    assert code == 2
    assert err.splitlines() == [
        f"error: {path}: 1 problem(s) in the system description:", expected]
    assert not (tmp_path / "o").exists()


def test_a_system_run_to_parquet_never_imports_pandas(fixture_fmu, tmp_path):
    """The rows go from the recorder's arrays to Parquet through pyarrow alone (pandas'
    import is about half a second of a short run); the file still reads back in pandas
    with its attrs."""
    import subprocess
    import sys

    import pandas as pd

    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(loop_system(fixture_fmu, stop=0.1)))
    script = ("import sys; from orchestrator.cli.main import main; "
              f"code = main(['run', {str(path)!r}, '--out', {str(tmp_path / 'o')!r}, '-q']); "
              "print(code, 'pandas' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.stdout.split() == ["0", "False"], done.stderr
    df = pd.read_parquet(tmp_path / "o" / "loop.parquet")
    assert df["a.y"].tolist() == pytest.approx([0.95 ** k for k in range(3)], rel=1e-12)
    assert df.attrs["gyrobot"]["status"] == "ok"


def test_a_variable_step_run_says_how_it_stepped(fixture_fmu, tmp_path, capsys):
    """The ok line of a step-controlled run gives its accepted steps and their range, not
    the fixed grid's count: one row per accepted step, t0 included."""
    import re

    cfg = loop_system(fixture_fmu, stop=1.0, step=0.05)
    cfg["simulation"]["step_control"] = {"tolerance": 1e-2}
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(cfg))
    code, out, err = gyrobot(capsys, "run", path, "--out", tmp_path / "out", "--in-process")
    assert code == 0, err
    m = re.search(r"ok, (\d+) variable steps of (\S+) to (\S+) s \((\d+) rejected\).*; "
                  r"(\d+) rows", out)
    assert m, out
    accepted, low, high, rows = int(m[1]), float(m[2]), float(m[3]), int(m[5])
    assert rows == accepted + 1 and 0 < low <= high <= 1.0
    assert "20 steps of 0.05 s" not in out
