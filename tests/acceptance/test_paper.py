"""The paper's experiments (experiments/paper_*.yaml, sweep_*.yaml) run on shortened
horizons, and what must hold in them: tracking where the law is well posed, the
chaos-synchronised errors following alpha times the gyroscope, energies equal to a
recomputation from the saved time series (and to the closed form where there is one),
every case's status reported, the Table 1 comparison with the paper's six values."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.cosim.isolated import Supervision
from orchestrator.results.plots import PLOTS
from orchestrator.sweep.cases import load_experiment
from orchestrator.sweep.runner import run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
HORIZON = 1.0  # s: the figures' experiments are run over 1 s here (10 s in the files)
#: s: Table 1's: its tests compare the energies with a recomputation from the same
#: samples and with the closed form 2 (N + 1), which hold at any horizon
TABLE1_HORIZON = 0.2
#: in this process: the supervised child (each case's default) is tested in
#: tests/sweep and tests/robust; Table 1 keeps it (the paper's job as a user runs it)
IN_PROCESS = Supervision(in_process=True)

#: Table 1 as printed (paper section 8.4)
PAPER_TABLE1 = {"fl_circle": 15683, "fl_sine": 31415, "fl_sinc": 30890,
                "fl_chaos_circle": 592.08, "fl_chaos_sine": 818.55, "fl_chaos_sinc": 565.29}


#: the plots each experiment draws here: every kind of its file once in the module, where
#: its branches are (fig7: the path's singular marks, the controls' torque pair, the sync
#: of e_x; fig6: the sync of e_y, the gyroscope); the path and controls of Table 1 and
#: Fig 6 drew the same kinds again, a quarter of the module's CPU
PLOTS_DRAWN = {"paper_table1": ["table1"], "paper_fig5": [],
               "paper_fig6": ["sync", "gyroscope"], "paper_fig7": ["path", "controls", "sync"]}


def _run(name, tmp_path_factory, stop=HORIZON, supervision=IN_PROCESS):
    out = tmp_path_factory.mktemp(name)
    exp = load_experiment(EXPERIMENTS / f"{name}.yaml", overrides={"simulation.stop": stop})
    assert set(PLOTS_DRAWN[name]) <= set(exp.plots)
    exp = dataclasses.replace(exp, plots=PLOTS_DRAWN[name])
    return run_experiment(exp, out_dir=out, supervision=supervision), out


@pytest.fixture(scope="module")
def table1(tmp_path_factory):
    return _run("paper_table1", tmp_path_factory, stop=TABLE1_HORIZON, supervision=None)


@pytest.fixture(scope="module")
def fig5(tmp_path_factory):
    return _run("paper_fig5", tmp_path_factory)


@pytest.fixture(scope="module")
def fig6(tmp_path_factory):
    # 2 s: fl_chaos_sinc's first singular step is at t = 1.6 s (docs/figures/paper_fig6_*)
    return _run("paper_fig6", tmp_path_factory, stop=2.0)


@pytest.fixture(scope="module")
def fig7(tmp_path_factory):
    return _run("paper_fig7", tmp_path_factory)


def _after(df, t0):
    return df[df["time"] >= t0 - 1e-12]


# -- Table 1 ---------------------------------------------------------------------------------
def test_table1_comparison_has_the_six_cases_with_the_papers_values(table1):
    res, out = table1
    cmp = res.comparison
    assert list(cmp["case"]) == list(PAPER_TABLE1)
    assert set(cmp["metric"]) == {"energy_sum"}
    assert dict(zip(cmp["case"], cmp["paper"], strict=True)) == PAPER_TABLE1
    ours = res.summary.set_index("case")["energy_sum"]
    for row in cmp.itertuples(index=False):
        assert row.gyrobot == ours[row.case]
        assert row.ratio == pytest.approx(row.gyrobot / row.paper, rel=1e-12)
    text = (out / "comparison.md").read_text()
    for case, value in PAPER_TABLE1.items():
        assert case in text and f"{value:g}" in text


@pytest.mark.parametrize("case", list(PAPER_TABLE1))
def test_energy_equals_a_recomputation_from_the_saved_case_data(table1, case):
    res, out = table1
    df = pd.read_parquet(out / "cases" / f"{case}.parquet")
    v, w = df["controller.v_cmd"].to_numpy(), df["controller.omega_cmd"].to_numpy()
    t = df["time"].to_numpy()
    row = res.summary.set_index("case").loc[case]
    assert len(df) == round(TABLE1_HORIZON / 1e-3) + 1   # record.interval = step
    assert row["energy_sum"] == pytest.approx(float(np.sum(v * v + w * w)), rel=1e-12)
    assert row["energy_integral"] == pytest.approx(
        float(np.trapezoid(v * v + w * w, t)), rel=1e-12)
    assert row["record_interval"] == pytest.approx(1e-3)
    assert row["horizon"] == pytest.approx(TABLE1_HORIZON)


def test_fl_on_the_circle_from_the_reference_costs_exactly_the_feed_forward(table1):
    # Started on the reference, fl's v and w are the circle's v_r = 1 m/s, w_r = 1 rad/s at
    # every sample, so eq 30 is 2 (N + 1) for N steps: the plain sum's floor for ANY law
    # that tracks the circle, 2e4 over 10 s at 1e-3 s (paper: 15683).
    res, _ = table1
    n = round(TABLE1_HORIZON / 1e-3)
    row = res.summary.set_index("case").loc["fl_circle"]
    assert row["energy_sum"] == pytest.approx(2.0 * (n + 1), rel=1e-9)
    assert row["energy_integral"] == pytest.approx(2.0 * TABLE1_HORIZON, rel=1e-9)


def test_every_case_status_is_reported(table1, fig5, fig6, fig7):
    for res, out in (table1, fig5, fig6, fig7):
        summary = pd.read_csv(out / "summary.csv")
        assert list(summary["case"]) == [c.id for c in res.experiment.cases]
        assert set(summary["status"]) <= {"ok", "failed"}
        assert summary["status"].notna().all()
        assert (summary["status"] == "ok").all(), summary[["case", "status", "message"]]


# -- tracking where the law is well posed ----------------------------------------------------
# Measured over t >= 0.5 s from the 0.1 m / 0.1 rad start: circle 4e-16 m, sine 1.4e-7 m
# (the held feed-forward's first-order error in h), sinc 2.5e-8 m.
@pytest.mark.parametrize("case,bound", [("fl_circle", 1e-12), ("fl_sine", 1e-6),
                                        ("fl_sinc", 1e-6)])
def test_fl_tracks_after_the_transient(fig5, case, bound):
    res, _ = fig5
    df = _after(res.runs[case].dataframe, 0.5)
    err = np.hypot(df["robot.x"] - df["reference.x_r"], df["robot.y"] - df["reference.y_r"])
    assert err.max() < bound
    assert res.summary.set_index("case").loc[case, "singular_steps"] == 0


def test_fl_start_error_decays_like_the_double_pole(fig5):
    # x - x_r obeys e'' + 200 e' + 1e4 e = 0 (poles -100, -100) up to the held-input error:
    # e(t) = (e0 + (e0' + 100 e0) t) exp(-100 t); at t = 0.05 s, exp(-5) ~ 7e-3.
    df = fig5[0].runs["fl_circle"].dataframe
    ex = (df["robot.x"] - df["reference.x_r"]).to_numpy()
    t = df["time"].to_numpy()
    i = int(np.searchsorted(t, 0.05))
    e0 = ex[0]
    de0 = (ex[1] - ex[0]) / (t[1] - t[0])
    expected = (e0 + (de0 + 100.0 * e0) * t[i]) * math.exp(-100.0 * t[i])
    assert abs(ex[i] - expected) < 0.05 * abs(e0)


# -- chaos synchronisation -----------------------------------------------------------------
# relative residual max|out - alpha g| / max|alpha g| for t >= 0.5 s; measured: fl_chaos
# circle 1.9e-6 (e_y), 1.3e-5 (e_theta); torque_fl_chaos 1.9e-6 (m = 10), 2.3e-4 (m = 13:
# the mass mismatch breaks the exact linearisation), 9e-6 (e_theta).
@pytest.mark.parametrize("fixture,case,first,bound1,bound2", [
    ("fig6", "fl_chaos_circle", "controller.e_y", 1e-4, 1e-3),
    ("fig7", "torque_fl_chaos_m10", "controller.e_x", 1e-4, 1e-3),
    ("fig7", "torque_fl_chaos_m13", "controller.e_x", 1e-2, 1e-3),
])
def test_chaos_error_follows_alpha_times_the_gyroscope(request, fixture, case, first,
                                                       bound1, bound2):
    res, _ = request.getfixturevalue(fixture)
    df = _after(res.runs[case].dataframe, 0.5)
    alpha = 0.01
    for col, gyro, bound in ((first, "gyroscope.theta", bound1),
                             ("controller.e_theta", "gyroscope.theta_dot", bound2)):
        target = alpha * df[gyro].to_numpy()
        rel = np.max(np.abs(df[col].to_numpy() - target)) / np.max(np.abs(target))
        assert rel < bound, (case, col, rel)


def test_fl_chaos_is_singular_where_omega_r_changes_sign(fig6):
    # sine and sinc: eta = omega must cross 0 where omega_r does (sine: omega_r(0) = 0),
    # the regularisation acts, the record stays finite; the circle never gets there.
    res, _ = fig6
    s = res.summary.set_index("case")
    assert s.loc["fl_chaos_circle", "singular_steps"] == 0
    for case in ("fl_chaos_sine", "fl_chaos_sinc"):
        assert s.loc[case, "singular_steps"] >= 1
        df = res.runs[case].dataframe
        assert np.isfinite(df.select_dtypes("number").to_numpy()).all()
        # 1/eps = 1000 times the numerator: the peak command is huge (measured ~3.8e4 m/s)
        assert s.loc[case, "peak_v"] > 1e3


def test_torque_fl_meets_cos_theta_zero_on_the_circle(fig7):
    res, _ = fig7
    s = res.summary.set_index("case")
    for case in ("torque_fl_m10", "torque_fl_m13"):
        assert s.loc[case, "singular_steps"] >= 1
        assert s.loc[case, "peak_v"] > 100.0                      # the 1/eps gain's kick
    for case in ("torque_fl_chaos_m10", "torque_fl_chaos_m13"):
        assert s.loc[case, "singular_steps"] == 0                  # no division in eq 29


# -- the other experiment files ------------------------------------------------------------
@pytest.mark.parametrize("name,n_cases", [("sweep_alpha", 16), ("sweep_initial_error", 8),
                                          ("sweep_poles", 8), ("sweep_step", 8),
                                          ("paper_fig5", 3), ("paper_fig6", 3),
                                          ("paper_fig7", 4), ("paper_table1", 6)])
def test_experiment_files_load_with_their_cases(name, n_cases):
    exp = load_experiment(EXPERIMENTS / f"{name}.yaml")
    assert len(exp.cases) == n_cases
    assert len({c.id for c in exp.cases}) == n_cases
    assert all(p in PLOTS for p in exp.plots)


@pytest.mark.parametrize("name", ["sweep_alpha", "sweep_initial_error", "sweep_poles",
                                  "sweep_step"])
def test_sweeps_run_and_report_every_case(name, tmp_path):
    exp = load_experiment(EXPERIMENTS / f"{name}.yaml", overrides={"simulation.stop": 0.02})
    res = run_experiment(exp, out_dir=tmp_path, supervision=IN_PROCESS)
    assert list(res.summary["case"]) == [c.id for c in exp.cases]
    assert (res.summary["status"] == "ok").all()
    assert not res.plot_errors
    assert (tmp_path / "plots" / "sweep.png").stat().st_size > 1000


def test_plots_are_written_for_the_paper_figures(fig6, fig7, table1):
    drawn = set()
    for (res, out), names in ((fig6, ("sync", "gyroscope")), (fig7, ("path", "controls", "sync")),
                              (table1, ("table1",))):
        assert not res.plot_errors
        assert res.experiment.plots == list(names)
        for n in names:  # PNG alone (issue 17: their SVG twins were half the plots' time)
            assert (out / "plots" / f"{n}.png").stat().st_size > 1000
            assert not (out / "plots" / f"{n}.svg").exists()
        drawn |= set(names)
    # every kind the paper's files ask for is drawn once here
    files = ("paper_table1", "paper_fig5", "paper_fig6", "paper_fig7")
    assert drawn == {p for f in files for p in load_experiment(EXPERIMENTS / f"{f}.yaml").plots}
