"""Fixtures shared by the tests of orchestrator/cosim: the example closed loop on the
four gyrobot FMUs."""

from pathlib import Path

import pytest
import yaml

from orchestrator.system.fmufile import fmpy_problems

EXAMPLE = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop_circle.yaml"


@pytest.fixture(scope="module")
def circle_config(built_fmu):
    cfg = yaml.safe_load(EXAMPLE.read_text())
    for name, comp in cfg["components"].items():
        path = built_fmu(comp["fmu"])
        assert fmpy_problems(path) == [], name
        comp["fmu"] = str(path)
    cfg["simulation"]["stop"] = 2.0
    return cfg
