"""The one front door (orchestrator.load): a system or an experiment, from YAML or SSP."""

from pathlib import Path

import pytest
import yaml

from orchestrator import ConfigError
from orchestrator.load import load, load_for_export, load_warnings
from orchestrator.sweep.cases import Experiment
from orchestrator.system.resolved import ResolvedSystem
from tests.systems import loop_system

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def files(fixture_fmu, tmp_path):
    system = tmp_path / "loop.yaml"
    system.write_text(yaml.safe_dump(loop_system(fixture_fmu)))
    experiment = tmp_path / "exp.yaml"
    experiment.write_text(yaml.safe_dump({"system": "loop.yaml",
                                          "grid": {"a.y0": [1.0, 2.0]}}))
    return system, experiment


def test_a_system_file_gives_a_resolved_system(files):
    system = load(files[0], overrides={"simulation.stop": 2.0})
    assert isinstance(system, ResolvedSystem) and system.n_steps == 40  # 2.0 / 0.05


def test_an_experiment_file_gives_an_experiment(files):
    exp = load(files[1])
    assert isinstance(exp, Experiment)
    assert [c.system.components["a"].parameters["y0"] for c in exp.cases] == [1.0, 2.0]


def test_an_ssd_file_is_a_system(tmp_path):
    from orchestrator.ssp.write import export_ssp

    ssp = export_ssp(load(ROOT / "experiments" / "closed_loop_circle.yaml"), tmp_path / "c.ssp")
    system = load(ssp)
    assert isinstance(system, ResolvedSystem) and len(system.components) == 4


def test_load_for_export(files):
    system, name = load_for_export(files[1], case="exp__y0=2.0")
    assert name == "exp_exp__y0=2.0" and system.components["a"].parameters["y0"] == 2.0
    with pytest.raises(ConfigError, match="a system file has no cases"):
        load_for_export(files[0], case="x")
    with pytest.raises(ConfigError, match=r"no case 'x' \(cases: exp__y0=1.0, exp__y0=2.0\)"):
        load_for_export(files[1], case="x")


def test_warnings_of_every_case_once(files, fixture_fmu):
    doc = loop_system(fixture_fmu)
    doc["connections"] = ["a.y -> g.u"]
    files[0].write_text(yaml.safe_dump(doc))
    warned = load_warnings(load(files[1]))
    assert [loc for loc, _ in warned] == ["components.a.start.u"]  # two cases, once
