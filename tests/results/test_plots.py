"""orchestrator.results.plots on a small synthetic result: every plot writes a PNG (sweep
and montecarlo an SVG too), nothing when there is nothing to draw; the sweep plot's x
axis."""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from orchestrator.results.figure import DPI
from orchestrator.results.metrics import MetricSpec
from orchestrator.results.plot_names import PLOT_NAMES
from orchestrator.results.plots import PLOTS, TIME_FORMATS
from orchestrator.results.plots_summary import TABLE1_FORMATS, _sweep_axis
from orchestrator.results.summary import COMPARISON_COLUMNS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _frame(n=200, e_theta0=0.3):
    t = np.linspace(0.0, 2.0, n)
    return pd.DataFrame({
        "time": t, "controller.v_cmd": 1 + np.sin(t), "controller.omega_cmd": np.cos(t),
        "controller.tau1": 50 * np.exp(-t), "controller.tau2": -np.sin(3 * t),
        "robot.x": np.cos(t) + 0.1, "robot.y": np.sin(t), "reference.x_r": np.cos(t),
        "reference.y_r": np.sin(t), "gyroscope.theta": np.sin(5 * t),
        "gyroscope.theta_dot": 5 * np.cos(5 * t), "controller.e_x": 0.01 * np.sin(5 * t),
        "controller.e_y": 0.01 * np.sin(5 * t), "controller.e_theta": e_theta0 * np.cos(5 * t),
    })


def _meta(law, alpha):
    return {"config": {"components": {"controller": {"parameters": {"law": law,
                                                                    "alpha": alpha}},
                                      "gyroscope": {"parameters": {"f": 35.5}}}}}


def _result(montecarlo=True):
    """Two cases (laws fl and fl_chaos) with an override that varies, their summary, a
    comparison table, and a Monte Carlo parameter in the summary."""
    cases, runs = [], {}
    for i, (law, alpha) in enumerate((("fl", 0.01), ("fl_chaos", 0.02))):
        cid = f"{law}__alpha={alpha}"
        cases.append(SimpleNamespace(id=cid, name=law, overrides={"controller.alpha": alpha},
                                     grid={}, applied={"controller.alpha": alpha}))
        runs[cid] = SimpleNamespace(dataframe=_frame(e_theta0=0.1 * (i + 1)),
                                    metadata=_meta(law, alpha), ok=i == 0)
    summary = pd.DataFrame({
        "case": [c.id for c in cases], "name": ["fl", "fl_chaos"],
        "robot.mass": [4.0, 4.5], "energy_sum": [10.0, 20.0], "energy_integral": [1.0, 3.0],
        "torque_energy_integral": [5.0, 6.0], "rms_position_error": [0.1, 0.2],
        "max_position_error": [0.3, 0.4], "status": ["ok", "failed"],
    })
    comparison = pd.DataFrame([(cases[0].id, "energy_sum", 12.0, 10.0, 10 / 12)],
                              columns=COMPARISON_COLUMNS)
    mc = SimpleNamespace(parameters={"robot.mass": {"uniform": [4, 5]}}) if montecarlo else None
    spec = MetricSpec(velocity=("controller.v_cmd", "controller.omega_cmd"),
                      torque=("controller.tau1", "controller.tau2"),
                      position=("robot.x", "robot.y"),
                      reference=("reference.x_r", "reference.y_r"))
    experiment = SimpleNamespace(name="demo", cases=cases, metrics=spec,
                                 config=SimpleNamespace(grid=None, montecarlo=mc))
    return SimpleNamespace(experiment=experiment, runs=runs, summary=summary,
                           comparison=comparison)


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    return struct.unpack(">II", data[16:24])  # the IHDR chunk's width and height


def test_the_plot_names_are_the_plots_drawn():
    assert tuple(PLOTS) == PLOT_NAMES


@pytest.mark.parametrize("name", PLOT_NAMES)
def test_every_plot_writes_a_png_and_sweep_and_montecarlo_an_svg(name, tmp_path):
    """The time plots and table1 write a PNG alone (TIME_FORMATS, TABLE1_FORMATS); sweep
    and montecarlo a PNG and an SVG whose text is text."""
    paths = PLOTS[name](_result(), tmp_path / "plots")
    time_plot = name in ("path", "controls", "gyroscope", "sync", "table1")
    assert TIME_FORMATS == TABLE1_FORMATS == ("png",)
    assert paths == [tmp_path / "plots" / f"{name}.{ext}"
                     for ext in (TIME_FORMATS if time_plot else ("png", "svg"))]
    assert paths[0].stat().st_size > 1000
    w, h = _png_size(paths[0])
    assert w > 100 and h > 100
    if not time_plot:
        svg = paths[1].read_text()
        assert svg.lstrip().startswith("<?xml")
        assert "demo" in svg  # the title, as text (svg.fonttype none)


def test_the_path_plot_has_the_size_of_its_grid(tmp_path):
    """Two cases: one row of two panels of 3.6 x 3.2 in with fixed margins (left 0.85,
    between 0.7, right 0.25; bottom 0.5, top 0.75 in), at DPI (110) dots per inch."""
    assert DPI == 110
    png, = PLOTS["path"](_result(), tmp_path)
    assert _png_size(png) == (990, 489)  # 9.0 x 4.45 in


@pytest.mark.parametrize("name", PLOT_NAMES)
def test_nothing_to_draw_writes_nothing(name, tmp_path):
    res = _result(montecarlo=False)
    res.runs = {c.id: SimpleNamespace(dataframe=_frame().iloc[:0], metadata={}, ok=False)
                for c in res.experiment.cases}
    res.summary = res.summary.assign(status="failed")
    res.comparison = res.comparison.iloc[:0]
    assert PLOTS[name](res, tmp_path) == []
    assert list(tmp_path.iterdir()) == []


# -- the sweep plot's x axis ---------------------------------------------------------------
def test_sweep_axis_is_the_varying_numeric_override():
    label, xs = _sweep_axis(_result())
    assert label == "controller.alpha"
    assert xs == {"fl__alpha=0.01": 0.01, "fl_chaos__alpha=0.02": 0.02}


def test_sweep_axis_of_a_single_grid_key():
    res = _result()
    res.experiment.config.grid = {"controller.k": [1, 2]}
    for c, k in zip(res.experiment.cases, (1, 2), strict=True):
        c.grid = {"controller.k": k}
    assert _sweep_axis(res) == ("controller.k", {c.id: float(c.grid["controller.k"])
                                                 for c in res.experiment.cases})


def test_sweep_axis_of_start_poses_is_the_initial_heading_error():
    res = _result()
    for c, y0 in zip(res.experiment.cases, (0.5, -1.0), strict=True):
        c.overrides = {"robot.y_start": y0}
    label, xs = _sweep_axis(res)
    assert label == "initial heading error |e_theta(0)| [rad]"
    assert list(xs.values()) == pytest.approx([0.1, 0.2], rel=1e-15)  # |e_theta| at t0


def test_sweep_axis_without_a_varying_number_is_the_case_index():
    res = _result()
    for c in res.experiment.cases:
        c.overrides = {"controller.law": c.name}  # varies, but not a number
    assert _sweep_axis(res) == ("case", {c.id: float(i)
                                         for i, c in enumerate(res.experiment.cases)})
