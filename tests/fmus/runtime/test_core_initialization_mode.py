"""Outputs are available in Initialization Mode (FMI 2.0: initial="calculated" outputs
are InitialUnknowns), computed from the parameters and inputs set so far -- masters such
as libcosim propagate them before exitInitializationMode -- and they equal what the FMU
reports after exit. Checked through fmpy against analytic values."""

import math

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

T0 = 0.7


def open_fmu(path, tmp_path):
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=_extract(path, tmp_path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="init")
    fmu.instantiate()
    fmu.setupExperiment(startTime=T0)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


def _extract(path, tmp_path):
    from fmpy import extract

    return extract(str(path), unzipdir=str(tmp_path / "fmu"))


def read(fmu, vr, names):
    return dict(zip(names, fmu.getReal([vr[n] for n in names]), strict=True))


# component, parameters set in Initialization Mode, inputs set there, expected outputs
CASES = [
    ("gyroscope", {"theta_start": 0.4, "theta_dot_start": 0.3}, {},
     {"theta": 0.4, "theta_dot": 0.3}),
    ("robot", {"x_start": 2.0, "y_start": -1.0, "theta_start": 0.25}, {},
     {"x": 2.0, "y": -1.0, "theta": 0.25}),
    ("reference", {}, {},  # the paper's circle at t0: (cos t0, sin t0), heading t0 + pi/2
     {"x_r": math.cos(T0), "y_r": math.sin(T0), "theta_r": T0 + math.pi / 2,
      "v_r": 1.0, "omega_r": 1.0}),
    ("controller", {}, {"x": 1.2, "y": 0.1, "theta": 0.3, "x_r": 1.0, "y_r": 0.0,
                        "theta_r": 0.5, "v_r": 2.0},
     # eq 7 in the robot frame; v_cmd = xi(t0) = v_r(t0) (fl's auto start)
     {"e_x": math.cos(0.3) * -0.2 + math.sin(0.3) * -0.1,
      "e_y": -math.sin(0.3) * -0.2 + math.cos(0.3) * -0.1,
      "e_theta": 0.2, "v_cmd": 2.0}),
]


@pytest.mark.parametrize(("name", "params", "inputs", "expected"), CASES,
                         ids=[c[0] for c in CASES])
def test_outputs_are_calculated_in_initialization_mode(built_fmu, tmp_path, name, params,
                                                       inputs, expected):
    fmu, vr = open_fmu(built_fmu(name), tmp_path)
    fmu.enterInitializationMode()
    values = {**params, **inputs}
    if values:
        fmu.setReal([vr[n] for n in values], list(values.values()))
    during = read(fmu, vr, list(expected))
    for n, want in expected.items():
        assert during[n] == pytest.approx(want, rel=1e-12, abs=1e-12), n
    fmu.exitInitializationMode()
    after = read(fmu, vr, list(expected))
    assert after == during
    fmu.terminate()
    fmu.freeInstance()


def test_a_later_set_in_initialization_mode_updates_the_outputs(built_fmu, tmp_path):
    fmu, vr = open_fmu(built_fmu("robot"), tmp_path)
    fmu.enterInitializationMode()
    fmu.setReal([vr["x_start"]], [3.0])
    assert fmu.getReal([vr["x"]]) == [3.0]
    fmu.setReal([vr["x_start"]], [-4.5])
    assert fmu.getReal([vr["x"]]) == [-4.5]
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["x"]]) == [-4.5]
    fmu.terminate()
    fmu.freeInstance()
