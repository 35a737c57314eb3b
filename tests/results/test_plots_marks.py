"""What the experiment plots show, read back from the figures they draw: robust limits
(a constant is a flat line, a spike is clipped and named), the feed-forward dashed, the
singular steps marked and counted, the reference above the robot's path, the sync
residual, units on the axes, the nominal mass, no repeated panel."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from orchestrator.results import plots, plots_summary
from orchestrator.results.figure import (
    CLIP_RATIO,
    MIN_REL_SPAN,
    clip_note,
    robust_limits,
)
from orchestrator.results.metrics import MetricSpec
from orchestrator.results.plot_data import singular_mask

N = 101  # samples: below any panel's pixel count, so no line is decimated


# -- robust limits -----------------------------------------------------------------------
def test_a_constant_with_rounding_noise_spans_a_tenth_of_its_value():
    y = 1.0 + 1e-15 * np.sin(np.arange(1000.0))
    lo, hi = robust_limits([y])
    span = MIN_REL_SPAN * 1.0 * 1.1  # the floor, padded by 5 % on each side
    assert (lo, hi) == pytest.approx((1.0 - span / 2, 1.0 + span / 2), abs=1e-12)


def test_a_spike_is_clipped_and_named_and_the_singular_samples_do_not_count():
    t = np.linspace(0.0, 10.0, 1001)
    clean = np.sin(t)
    spiky = clean.copy()
    spiky[500] = 2.7e3
    lo, hi = robust_limits([spiky])
    assert hi < 2.0
    assert clip_note([spiky], lo, hi, "m/s", t) == "clipped: max 2.7e+03 m/s at t = 5-5 s"
    regular = np.ones(len(t), bool)
    regular[500] = False
    # without the singular sample, the limits are exactly those of the clean signal
    assert robust_limits([spiky], [regular]) == robust_limits([clean])


def test_an_excursion_within_clip_ratio_is_not_clipped():
    y = np.sin(np.linspace(0.0, 10.0, 1001))
    y[10] = 0.5 * CLIP_RATIO  # whole range 1 + 2 = 3 < 4 x the inner range 2
    lo, hi = robust_limits([y])
    assert hi >= y[10] and clip_note([y], lo, hi, "m") == ""


def test_singular_mask_marks_the_samples_where_the_counter_goes_up():
    df = pd.DataFrame({"controller.singular_steps": [2, 2, 3, 3, 5, 5]})
    assert singular_mask(df).tolist() == [True, False, True, False, True, False]
    assert singular_mask(pd.DataFrame({"x": [1]})) is None


# -- a small result ----------------------------------------------------------------------
UNITS = {"controller.v_cmd": "m/s", "controller.omega_cmd": "rad/s", "robot.x": "m",
         "robot.y": "m", "controller.e_y": "m", "controller.e_theta": "rad",
         "reference.x_r": "m", "reference.y_r": "m",
         "gyroscope.theta": "rad", "gyroscope.theta_dot": "rad/s"}


def _frame(singular_at=(40, 70)):
    t = np.linspace(0.0, 1.0, N)
    count = np.zeros(N)
    for k in singular_at:
        count[k:] += 1
    v = 1.0 + 1e-15 * np.cos(7 * t)
    v[list(singular_at)] = 3.0e3
    return pd.DataFrame({
        "time": t, "controller.v_cmd": v, "controller.omega_cmd": np.cos(t),
        "reference.v_r": np.ones(N), "reference.omega_r": np.cos(t) + 0.01,
        "robot.x": np.cos(t) + 0.05, "robot.y": np.sin(t), "reference.x_r": np.cos(t),
        "reference.y_r": np.sin(t), "gyroscope.theta": np.sin(5 * t),
        "gyroscope.theta_dot": 5 * np.cos(5 * t),
        "controller.e_y": 0.01 * np.sin(5 * t) + 1e-7 * t,
        "controller.e_theta": 0.05 * np.cos(5 * t), "controller.singular_steps": count})


def _result(law="fl_chaos", alpha=0.01):
    case = SimpleNamespace(id="c1", name="c1", overrides={}, grid={}, applied={})
    meta = {"units": UNITS, "config": {"components": {
        "controller": {"parameters": {"law": law, "alpha": alpha, "m": 10.0}}}}}
    run = SimpleNamespace(dataframe=_frame(), metadata=meta, ok=True)
    spec = MetricSpec(velocity=("controller.v_cmd", "controller.omega_cmd"),
                      position=("robot.x", "robot.y"),
                      reference=("reference.x_r", "reference.y_r"))
    exp = SimpleNamespace(name="demo", cases=[case], metrics=spec,
                          config=SimpleNamespace(grid=None, montecarlo=None))
    return SimpleNamespace(experiment=exp, runs={"c1": run}, summary=None, comparison=None)


@pytest.fixture
def drawn(monkeypatch):
    """The figure each plot would save (nothing is written)."""
    figs = {}

    def grab(fig, folder, name, *args, **kwargs):
        figs[name] = fig
        return []

    monkeypatch.setattr(plots, "save_figure", grab)
    monkeypatch.setattr(plots_summary, "save_figure", grab)
    return figs


def _lines(ax):
    return [ln for ln in ax.get_lines() if len(ln.get_xdata())]


# -- controls, path, sync ----------------------------------------------------------------
def test_controls_are_linear_flat_at_one_with_the_feed_forward_dashed(drawn, tmp_path):
    plots.plot_controls(_result(), tmp_path)
    v_ax, w_ax = drawn["controls"].axes[:2]
    assert v_ax.get_yscale() == "linear"
    lo, hi = v_ax.get_ylim()
    assert lo < 1.0 < hi and hi - lo >= MIN_REL_SPAN  # not rounding noise filling it
    assert hi < 2.0  # the singular kicks (3e3) do not set the range ...
    assert "clipped: max 3e+03 m/s" in v_ax.texts[0].get_text()  # ... and are named
    dashed = [ln for ln in _lines(w_ax) if ln.get_linestyle() == "--"]
    np.testing.assert_array_equal(dashed[0].get_ydata(), np.cos(np.linspace(0, 1, N)) + 0.01)
    assert v_ax.get_ylabel() == "v_cmd [m/s]" and w_ax.get_ylabel() == "omega_cmd [rad/s]"
    assert "2 singular steps" in v_ax.get_title()
    marks = v_ax.collections[0].get_segments()  # one vertical line per singular sample
    t = np.linspace(0.0, 1.0, N)
    assert [s[0][0] for s in marks] == [t[40], t[70]]
    assert len(v_ax.get_yticks()) >= 3


def test_path_draws_the_reference_above_a_thinner_robot_and_marks_starts(drawn, tmp_path):
    plots.plot_path(_result(), tmp_path)
    ax = drawn["path"].axes[0]
    ref, ref_start, robot, robot_start, singular = _lines(ax)
    assert ref.get_zorder() > robot.get_zorder() and ref.get_linewidth() > robot.get_linewidth()
    assert ref.get_linestyle() == "--"
    assert (robot_start.get_xdata()[0], robot_start.get_ydata()[0]) == (1.05, 0.0)
    assert (ref_start.get_xdata()[0], ref_start.get_ydata()[0]) == (1.0, 0.0)
    np.testing.assert_array_equal(singular.get_xdata(), (np.cos(np.linspace(0, 1, N)) + 0.05)
                                  [[40, 70]])
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"


def test_sync_draws_the_residual_in_its_unit(drawn, tmp_path):
    plots.plot_sync(_result(alpha=0.02), tmp_path)
    ax_y, ax_theta = drawn["sync"].axes[:2]
    df = _frame()
    r = df["controller.e_y"] - 0.02 * df["gyroscope.theta"]
    (line,) = [ln for ln in _lines(ax_y) if ln.get_linestyle() == "-"]
    k = int(ax_y.get_ylabel().split("[1e")[1].split()[0]) if "[1e" in ax_y.get_ylabel() else 0
    np.testing.assert_allclose(line.get_ydata() * 10.0 ** k, r, rtol=1e-12, atol=0)
    assert re.fullmatch(r"residual \[(1e-?\d+ )?m\]", ax_y.get_ylabel())
    assert re.fullmatch(r"residual \[(1e-?\d+ )?rad\]", ax_theta.get_ylabel())
    assert "e_y - alpha theta_g" in ax_y.get_title()


@pytest.mark.parametrize("law", ["dfl_chaos", "torque_dfl_chaos"])
def test_sync_draws_the_world_frame_residual_of_the_dfl_chaos_laws(drawn, tmp_path, law):
    """The world-frame laws (derivations.md 3e, 3f) synchronise (x_r - x, y_r - y): both
    panels in m, labelled world frame, the residual computed here from the frame."""
    plots.plot_sync(_result(law=law, alpha=0.02), tmp_path)
    df = _frame()
    want = (df["reference.x_r"] - df["robot.x"] - 0.02 * df["gyroscope.theta"],
            df["reference.y_r"] - df["robot.y"] - 0.02 * df["gyroscope.theta_dot"])
    for ax, r, name in zip(drawn["sync"].axes[:2], want, ("(x_r - x) - alpha theta_g",
                                                          "(y_r - y) - alpha theta_g'"),
                           strict=True):
        (line,) = [ln for ln in _lines(ax) if ln.get_linestyle() == "-"]
        k = int(ax.get_ylabel().split("[1e")[1].split()[0]) if "[1e" in ax.get_ylabel() else 0
        np.testing.assert_allclose(line.get_ydata() * 10.0 ** k, r, rtol=1e-12, atol=0)
        assert re.fullmatch(r"residual \[(1e-?\d+ )?m\]", ax.get_ylabel())
        assert f"{name} (world frame, alpha = 0.02)" in ax.get_title()


def test_no_sync_plot_for_a_law_that_does_not_synchronise(drawn, tmp_path):
    assert plots.plot_sync(_result(law="fl"), tmp_path) == []
    assert plots.plot_sync(_result(law="torque_dfl"), tmp_path) == []


# -- summary plots -------------------------------------------------------------------------
def _mc_result():
    res = _result(law="torque_fl")
    m = np.linspace(7.0, 13.0, 6)
    res.summary = pd.DataFrame({
        "case": [f"s{i}" for i in range(6)], "name": ["torque_fl"] * 6, "robot.m": m,
        "rms_position_error": 1.0 / m, "max_position_error": 1.05 / m,
        "torque_energy_integral": m ** 2, "energy_integral": m, "status": ["ok"] * 6})
    res.experiment.config.montecarlo = SimpleNamespace(parameters={"robot.m": {}})
    return res


def test_montecarlo_marks_the_nominal_mass_and_drops_a_repeated_metric(drawn, tmp_path):
    plots_summary.plot_montecarlo(_mc_result(), tmp_path)
    fig = drawn["montecarlo"]
    assert "max_position_error within 10% of rms_position_error" in fig._suptitle.get_text()
    n = len(fig.axes) // 2
    assert n == 3  # rms, torque energy, energy: max_position_error left out
    bottom = fig.axes[n]
    nominal = [ln for ln in bottom.get_lines() if ln.get_linestyle() == ":"]
    assert nominal[0].get_xdata()[0] == 10.0 and "nominal m = 10" in nominal[0].get_label()
    assert fig.axes[0].get_ylabel() == "rms_position_error [m]"
    assert fig.axes[n + 1].get_ylabel() == "torque_energy_integral [(N.m)^2.s]"


def test_sweep_leaves_out_energy_integral_when_one_communication_step(drawn, tmp_path):
    """The metrics' step is horizon / (n_samples - 1) (issue 18: the metrics see every
    step; the record interval, 1e-2 here, no longer decides it)."""
    res = _result(law="fl")
    res.experiment.cases[0].overrides = {"controller.alpha": 0.1}
    res.summary = pd.DataFrame({"case": ["c1"], "name": ["c1"], "energy_sum": [2.0],
                                "energy_integral": [0.002], "max_position_error": [0.1],
                                "record_interval": [1e-2], "horizon": [1.0],
                                "n_samples": [1001], "status": ["ok"]})
    plots_summary.plot_sweep(res, tmp_path)
    fig = drawn["sweep"]
    assert [ax.get_title() for ax in fig.axes] == ["energy_sum", "max_position_error"]
    assert "energy_integral ~ energy_sum x 0.001 s" in fig._suptitle.get_text()
    assert fig.axes[0].get_ylabel() == "energy_sum [(m/s)^2+(rad/s)^2 summed per sample]"
    assert fig.axes[0].get_xlabel() == "case"  # one case: nothing varies


def test_sweep_axis_ignores_a_key_set_once_per_law():
    """sweep_initial_error: the poles differ between the laws but not within one; the
    start pose varies within each law, so the axis is the initial heading error."""
    res = _result()
    cases, runs = [], {}
    for law, pole in (("fl", -100.0), ("fl_chaos", -150.0)):
        for i, y0 in enumerate((0.0, -0.1)):
            cid = f"{law}_{i}"
            cases.append(SimpleNamespace(id=cid, name=cid, grid={},
                                         overrides={"controller.pole1": pole,
                                                    "robot.y_start": y0},
                                         applied={"controller.law": law}))
            runs[cid] = SimpleNamespace(dataframe=_frame().assign(
                **{"controller.e_theta": 0.1 * (i + 1)}), metadata={}, ok=True)
    res.experiment.cases, res.runs = cases, runs
    label, xs = plots_summary._sweep_axis(res)
    assert label == "initial heading error |e_theta(0)| [rad]"
    assert list(xs.values()) == pytest.approx([0.1, 0.2, 0.1, 0.2], rel=1e-15)
