"""Controller slave and built FMU (fmus/controller/controller_fmu.py): the built FMU through
fmpy against the model module; the README table vs INTERFACE.
"""

import math
import random
import re
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fmus.controller import controller_model as model
from fmus.controller.controller_fmu import Controller
from tests.fmus.controller.conftest import DFL_LAWS, EPS, KINEMATIC, LAWS, random_case

README = Path(model.__file__).with_name("README.md")


def test_slave_lists_are_in_the_models_order():
    """The slave passes its input list to model.evaluate_values as it is and shows the
    outputs as they come: both lists must be in the model's order."""
    assert Controller.IN_NAMES == model.INPUTS
    assert Controller.OUT_NAMES == model.OUTPUTS


# == the built FMU ===========================================================================
@pytest.fixture(scope="module")
def fmu_file(built_fmu):
    return str(built_fmu("controller"))


@pytest.fixture(scope="module")
def fmu_unzipped(fmu_file, tmp_path_factory):
    """The FMU extracted once for the module (fmpy.simulate_fmu given the .fmu file
    extracts it again for every run: about 25 ms of CPU each, 2026-12-17)."""
    return extract(fmu_file, str(tmp_path_factory.mktemp("controller_fmu")))


class Fmu:
    """A Controller instance through fmpy's FMU2Slave, initialised with given values."""

    def __init__(self, fmu_file, unzipdir, law, values, name="ctrl"):
        md = read_model_description(fmu_file)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setString([self.vr["law"]], [law])
        self.set(values)

    def set(self, values):
        if values:
            self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, names=model.OUTPUTS):
        return dict(zip(names, self.fmu.getReal([self.vr[n] for n in names]), strict=True))

    def singular_steps(self):
        return self.fmu.getInteger([self.vr["singular_steps"]])[0]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_fmu_validates(fmu_file):
    assert validate_fmu(fmu_file) == []
    md = read_model_description(fmu_file)
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    for out in model.OUTPUTS:
        assert deps[out] == {n for d in model.DEPENDENCIES.values() for n in d.get(out, ())}
    assert deps["singular_steps"] == set()


@pytest.mark.parametrize("law", LAWS + DFL_LAWS)
def test_fmu_equals_model_with_direct_feedthrough(fmu_file, fmu_unzipped, law):
    rng = random.Random(f"fmu-{law}")
    inp, _, par = random_case(rng, law)
    params = {"pole1": -4.0, "pole2": -6.0, "alpha": 0.3, "m": 12.0, "I": 1.1, "b": 0.9,
              "r": 0.12, "eps": EPS}
    par = model.law_parameters(**params)
    c = Fmu(fmu_file, fmu_unzipped, law, {**params, **inp})
    try:
        c.fmu.exitInitializationMode()
        ext = model.initial_extension(law, inp["v_r"], inp["omega_r"], 0.0, 0.0, EPS)
        want = model.evaluate(law, ext, inp, par)
        got = c.get()
        for n in model.OUTPUTS:
            assert got[n] == pytest.approx(want[n], rel=1e-14, abs=1e-14), n
        # direct feedthrough: new inputs change the outputs without a step
        inp2 = {n: v + rng.uniform(-0.3, 0.3) for n, v in inp.items()}
        c.set(inp2)
        got2 = c.get()
        want2 = model.evaluate(law, ext, inp2, par)
        for n in model.OUTPUTS:
            assert got2[n] == pytest.approx(want2[n], rel=1e-14, abs=1e-14), n
        feedthrough = {"fl": ("omega_cmd",), "fl_chaos": ("v_cmd",),
                       "torque_fl": ("tau1", "tau2"), "torque_fl_chaos": ("tau1", "tau2"),
                       "dfl": ("omega_cmd",), "dfl_chaos": ("omega_cmd",)}[law]
        for n in ("e_x", "e_y", "e_theta", *feedthrough):
            assert got2[n] != got[n], n
        state_only = {"fl": "v_cmd", "fl_chaos": "omega_cmd", "dfl": "v_cmd",
                      "dfl_chaos": "v_cmd"}.get(law)
        if state_only:
            assert got2[state_only] == got[state_only] == ext
        # one step with the inputs held: the state by solve_ivp, the outputs for it
        h = 0.02
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        if law in KINEMATIC + DFL_LAWS:
            ext = solve_ivp(lambda t, s: [model.evaluate(law, s[0], inp2, par)["ext_dot"]],
                            (0.0, h), [ext], rtol=1e-12, atol=1e-14).y[0, -1]
        want3 = model.evaluate(law, ext, inp2, par)
        got3 = c.get()
        for n in model.OUTPUTS:
            assert got3[n] == pytest.approx(want3[n], rel=1e-9, abs=1e-12), n
        assert c.singular_steps() == 0
    finally:
        c.close()


def test_fmu_counts_regularised_steps(fmu_file, fmu_unzipped):
    # torque_fl at cos(theta) = 0
    c = Fmu(fmu_file, fmu_unzipped, "torque_fl", {"theta": math.pi / 2, "v": 1.0,
                                                   "x_r": 0.5, "x_r_ddot": 0.2})
    try:
        c.fmu.exitInitializationMode()
        for k in range(2):
            c.fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        assert c.singular_steps() == 2
        assert all(math.isfinite(v) for v in c.get().values())
        c.set({"theta": 0.3})
        c.fmu.doStep(currentCommunicationPoint=0.02, communicationStepSize=0.01)
        assert c.singular_steps() == 2
    finally:
        c.close()
    # fl with a (tiny) explicit xi start, and fl_chaos with eta = 1e-9
    for law, start in (("fl", "xi_start"), ("fl_chaos", "eta_start")):
        c = Fmu(fmu_file, fmu_unzipped, law, {start: 1e-9, "v_r": 1.0, "x_r": 0.4,
                                               "y_r_ddot": 0.3, "theta_r": 0.2})
        try:
            c.fmu.exitInitializationMode()
            out = c.get()
            assert all(math.isfinite(v) for v in out.values())
            c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
            assert c.singular_steps() == 1
        finally:
            c.close()


def test_fmu_refuses_a_non_finite_step_and_keeps_finite_outputs(fmu_file, fmu_unzipped):
    c = Fmu(fmu_file, fmu_unzipped, "fl", {"v_r": 1.0, "x_r": 0.4})
    try:
        c.fmu.exitInitializationMode()
        before = c.get()
        c.set({"x": math.inf})
        assert c.get() == before        # the last finite outputs, never inf/NaN
        with pytest.raises(FMICallException) as info:
            c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert info.value.status == 2   # fmi2Discard
        assert all(math.isfinite(v) for v in c.get().values())
    finally:
        c.close()


# A rejected initialisation never raises into pythonfmu (its C++ layer would return
# fmi2Fatal without releasing the GIL state, see fmus/runtime/core.py): exitInitializationMode
# returns fmi2OK after logging the rejection at error level, and every doStep is refused.
@pytest.mark.parametrize("law, values, refused", [
    ("fl", {}, None),                              # the defaults are accepted
    ("torque_fl_chaos", {"alpha": 1.0}, None),
    ("bogus", {}, "law='bogus' is not allowed (allowed: 'fl', 'fl_chaos', 'torque_fl', "
                  "'torque_fl_chaos', 'dfl', 'dfl_chaos', 'torque_dfl', "
                  "'torque_dfl_chaos')"),
    ("torque_dfl", {"pole3": 0.0}, "pole3=0.0 is not allowed: a pole must be real, finite "
                                   "and strictly negative [1/s]"),
    ("fl", {"pole1": 1.0}, "pole1=1.0 is not allowed: a pole must be real, finite and "
                           "strictly negative [1/s]"),
    ("fl", {"pole2": 0.0}, "pole2=0.0 is not allowed: a pole must be real, finite and "
                           "strictly negative [1/s]"),
    ("fl_chaos", {"alpha": 2.0}, "alpha=2.0 is above its maximum 1.0"),
    ("fl_chaos", {"alpha": 0.0}, "alpha=0.0 is below its minimum 1e-10"),
    ("torque_fl", {"m": 0.0}, "m=0.0 is not allowed: it must be finite and > 0"),
    ("torque_fl", {"r": -0.1}, "r=-0.1 is not allowed: it must be finite and > 0"),
    ("fl", {"eps": 0.0}, "eps=0.0 is not allowed: it must be finite and > 0"),
])
def test_fmu_initialisation_accepts_or_refuses(fmu_unzipped, law, values, refused):
    calls, messages = [], []

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    res = fmpy.simulate_fmu(fmu_unzipped, stop_time=0.005, output_interval=1e-3,
                            start_values={"law": law, **values}, output=list(model.OUTPUTS),
                            logger=logger, debug_logging=True, fmi_call_logger=calls.append)
    called = [c.split("(", 1)[0] + " -> " + c.rsplit(" -> ", 1)[1] for c in calls
              if c.startswith(("fmi2ExitInitializationMode", "fmi2DoStep"))]
    assert np.isfinite(np.array(res.tolist(), dtype=float)).all()
    if refused:
        assert called == ["fmi2ExitInitializationMode -> OK", "fmi2DoStep -> DISCARD"]
        rejected = f"Controller 'Controller' at t=0 s: initialisation rejected: {refused}"
        assert messages == [(3, rejected), (3, rejected + " (no further step possible)")]
        assert list(res["time"]) == [0.0, 0.0]  # no step completed
    else:
        assert called == ["fmi2ExitInitializationMode -> OK"] + ["fmi2DoStep -> OK"] * 5
        assert messages == []
        assert res["time"][-1] == pytest.approx(0.005, abs=1e-15)


# == README ===================================================================================
def test_readme_table_matches_interface():
    lines = README.read_text().splitlines()
    start = lines.index("| name | causality | variability | unit | default | meaning |")
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == 6 and re.fullmatch(r"`\w+`", cells[0]), line
        rows[cells[0].strip("`")] = cells
    assert set(rows) == {v.name for v in Controller.INTERFACE}
    for var in Controller.INTERFACE:
        _, causality, variability, unit, default, _ = rows[var.name]
        assert causality == var.causality, var.name
        assert variability == var.variability, var.name
        assert unit == (var.unit or "-"), var.name
        if var.start is None:
            assert default == "-", var.name
        elif isinstance(var.start, str):
            assert default == f"`{var.start}`", var.name
        else:
            assert float(default) == var.start, var.name
    # the errata are named
    text = README.read_text()
    assert "Erratum, eq 29" in text and "Erratum, eq 27" in text
