"""Reference slave and built FMU (fmus/reference/reference_fmu.py): the README table vs the
slave's INTERFACE, the built FMU through fmpy against the model module."""

import math
import re
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmus.reference import reference_model as model
from fmus.reference.reference_fmu import Reference
from tests.fmus.reference.conftest import CASES, params, ref

README = Path(model.__file__).with_name("README.md")


def test_slave_orders_are_the_models():
    """The slave passes its parameters to model.reference_values positionally and shows
    its values as they come: both in the model's order."""
    import inspect

    assert Reference.OUT_NAMES == model.OUTPUTS
    signature = list(inspect.signature(model.reference_values).parameters)
    assert signature == ["t", *model.DEFAULTS]


# -- README table vs the slave's INTERFACE ----------------------------------------------------
def test_readme_variable_table_matches_interface():
    text = README.read_text()
    table = text[text.index("## Variables"):]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in table.splitlines() if line.startswith("| ")]
    header, rows = rows[0], rows[1:]
    assert header == ["name", "causality", "variability", "unit", "default", "meaning"]
    assert [r[0] for r in rows] == [v.name for v in Reference.INTERFACE]
    for (name, causality, variability, unit, default, _meaning), var in zip(
            rows, Reference.INTERFACE, strict=True):
        assert (causality, variability) == (var.causality, var.variability), name
        assert unit == (var.unit if var.unit is not None else "-"), name
        if var.start is None:
            assert default == "-", name
        elif var.type == "String":
            assert default == var.start, name
        else:
            assert float(default) == var.start, name
    # every contract output is declared, and the defaults are the model's DEFAULTS
    names = {v.name for v in Reference.INTERFACE}
    assert names >= {"shape", "x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot",
                     "omega_r_dot", "x_r_dot", "y_r_dot", "x_r_ddot", "y_r_ddot"}
    assert {v.name: v.start for v in Reference.INTERFACE if v.causality == "parameter"} \
        == model.DEFAULTS
    assert not [v for v in Reference.INTERFACE if v.causality == "input"]
    # the README quotes the series switch and term count used by the model
    assert re.search(r"\|z\| < 1\b", text) and model.SINC_SERIES_BELOW == 1.0
    assert "13 terms" in text and model._SINC_TERMS == 13


# -- the built FMU ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu(built_fmu):
    path = str(built_fmu("reference"))
    assert validate_fmu(path) == []
    return path


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    """The FMU extracted once for the module's fmpy.simulate_fmu runs (given a file, fmpy
    extracts it again for every run: about 25 ms of CPU each, 2026-12-17)."""
    return fmpy.extract(fmu, unzipdir=str(tmp_path_factory.mktemp("reference_fmu")))


def test_fmu_validates_and_declares_the_interface(fmu):
    md = fmpy.read_model_description(fmu)
    declared = {v.name: v for v in md.modelVariables}
    assert set(declared) == {v.name for v in Reference.INTERFACE}
    for var in Reference.INTERFACE:
        mv = declared[var.name]
        assert (mv.causality, mv.variability, mv.unit) == (var.causality, var.variability,
                                                           var.unit), var.name
    assert [u.variable.name for u in md.outputs] == list(model.OUTPUTS)
    assert all(u.dependencies == [] for u in md.outputs)
    assert float(md.defaultExperiment.stopTime) == 10.0
    assert md.description


OUTPUTS = list(model.OUTPUTS)


@pytest.mark.parametrize("shape,pname", CASES)
def test_fmu_equals_model_on_output_grid(unzipped, shape, pname):
    start = 3.0 if pname == "scaled" else 0.0
    res = fmpy.simulate_fmu(unzipped, start_time=start, stop_time=start + 20.0,
                            output_interval=0.05, start_values=params(pname, shape),
                            output=OUTPUTS)
    assert len(res) == 401 and res["time"][0] == start
    worst = 0.0
    for row in res:
        expected = ref(float(row["time"]), shape, pname)
        for name in OUTPUTS:
            err = abs(row[name] - expected[name]) / (1.0 + abs(expected[name]))
            worst = max(worst, err)
    # the FMU evaluates at t + h where fmpy records t0 + (k+1) h: equal up to rounding
    assert worst < 1e-12
    assert np.isfinite(np.array(res.tolist(), dtype=float)).all()
    # no 2 pi jump: consecutive headings differ by at most h max|omega_r|
    assert np.abs(np.diff(res["theta_r"])).max() <= 1.05 * np.abs(res["omega_r"]).max() * 0.05


def test_fmu_lemniscate_heading_continuous_over_50_s(unzipped):
    res = fmpy.simulate_fmu(unzipped, stop_time=50.0, output_interval=0.01,
                            start_values={"shape": "lemniscate"}, output=["theta_r", "omega_r"])
    jumps = np.abs(np.diff(res["theta_r"]))
    assert jumps.max() <= 1.05 * np.abs(res["omega_r"]).max() * 0.01
    assert res["theta_r"].min() < -math.pi  # crossed the atan2 cut without a jump


@pytest.mark.parametrize("start_values, named, allowed", [
    ({"shape": "spiral"}, "shape='spiral'",
     "(allowed: " + ", ".join(repr(shape) for shape in model.SHAPES) + ")"),
    ({"amplitude": 0.0}, "amplitude=0.0", "(must be finite and > 0)"),
])
def test_fmu_bad_parameter_is_rejected_at_initialisation(unzipped, start_values, named, allowed):
    """fmi2ExitInitializationMode returns fmi2OK after logging the rejection at error level;
    the first fmi2DoStep returns fmi2Discard, so fmpy stops there (start point only)."""
    calls, messages = [], []

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    res = fmpy.simulate_fmu(unzipped, stop_time=1.0, start_values=start_values, logger=logger,
                            debug_logging=True, fmi_call_logger=calls.append)
    called = [c.split("(", 1)[0] + " -> " + c.rsplit(" -> ", 1)[1] for c in calls
              if c.startswith(("fmi2ExitInitializationMode", "fmi2DoStep"))]
    assert called == ["fmi2ExitInitializationMode -> OK", "fmi2DoStep -> DISCARD"]
    rejected = f"Reference 'Reference' at t=0 s: initialisation rejected: {named} is not allowed"
    assert messages == [(3, f"{rejected} {allowed}"),
                        (3, f"{rejected} {allowed} (no further step possible)")]
    assert list(res["time"]) == [0.0, 0.0]  # no step completed
    assert np.isfinite(np.array(res.tolist(), dtype=float)).all()


def test_fmu_overflow_is_a_discarded_step_never_inf(unzipped):
    """line at speed 1e308: x_r overflows at t = 2 s; doStep returns fmi2Discard with a
    logged reason and the outputs keep their last finite values."""
    messages = []

    def logger(env, instance, status, category, message):
        messages.append(message.decode())

    res = fmpy.simulate_fmu(unzipped, stop_time=3.0, output_interval=1.0,
                            start_values={"shape": "line", "speed": 1e308},
                            logger=logger, debug_logging=True, output=["x_r", "v_r"])
    assert res["x_r"][1] == 1e308
    assert np.isfinite(res["x_r"]).all() and np.isfinite(res["v_r"]).all()
    assert res["time"][-1] < 2.0  # the step to t = 2 s was refused
    assert any("non-finite" in m and "t=1 s" in m for m in messages), messages
