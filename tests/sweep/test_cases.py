"""Experiments (orchestrator.sweep.cases, .runner, .metrics, .summary) on real FMUs: the
schema's errors, every case identical to a full resolve of it, grid case ids, metrics
recomputed independently from the saved case files, closed forms, failed cases, the
``gyrobot run EXPERIMENT.yaml`` outputs and exit codes.

The gyrobot FMUs are built into the session's temporary folder (``built_fmu``); the
fixture experiments under ``fixtures/experiments/`` name them by their built-in names,
replaced here by those paths.
"""

import math
import shutil
import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.integrate import trapezoid

from fmus import COMPONENTS
from orchestrator import ConfigError, load_experiment, run_experiment
from orchestrator.cli.main import main
from orchestrator.sweep.cases import case_id
from orchestrator.system.fmufile import fmpy_problems
from tests.systems import loop_system

FIXTURES = Path(__file__).parents[1] / "fixtures" / "experiments"


@pytest.fixture(scope="module")
def gyro_fmus(built_fmu):
    paths = {}
    for name in COMPONENTS:
        path = built_fmu(name)
        assert fmpy_problems(path) == [], name
        paths[name] = str(path)
    return paths


def _localise(system: dict, fmus: dict) -> None:
    for comp in system["components"].values():
        comp["fmu"] = fmus.get(comp["fmu"], comp["fmu"])


@pytest.fixture
def exp_dir(tmp_path, gyro_fmus):
    """The fixture experiments copied to tmp_path, the built-in FMU names replaced."""
    out = tmp_path / "experiments"
    shutil.copytree(FIXTURES, out)
    for path in out.glob("*.yaml"):
        data = yaml.safe_load(path.read_text())
        system = data["system"] if isinstance(data.get("system"), dict) else data
        if "components" in system:
            _localise(system, gyro_fmus)
            path.write_text(yaml.safe_dump(data, sort_keys=False))
    return out



# -- the schema ---------------------------------------------------------------------------

SCHEMA_ERRORS = [
    ({"metrix": {}}, "metrix", "unknown key (a typo?)"),
    ({"metrics": {"velocty": ["robot.v", "robot.omega"]}}, "metrics.velocty", "unknown key"),
    ({"metrics": {"transient": -1.0}}, "metrics.transient", "greater than or equal to 0"),
    ({"grid": {"controller.alpha": 0.1}}, "grid.controller.alpha", "expected a list (got 0.1)"),
    ({"grid": {"controller.alpha": []}}, "grid.controller.alpha", "must have at least 1 item"),
    ({"cases": [{"name": "a"}, {"name": "a"}]}, "cases[1].name",
     "duplicate case name 'a' (also cases[0])"),
    ({"cases": [{"name": "a b"}]}, "cases[0].name", "must match the pattern"),
    ({"cases": [{"name": "a", "sett": {}}]}, "cases[0].sett", "unknown key"),
    ({"cases": [{"name": "a"}, {"name": "b", "set": {"robot.mass": 1.0}}]},
     "cases[1].set.robot.mass", "case 'b': robot (Robot) has no variable 'mass'"),
    ({"cases": [{"name": "b", "set": {"robt.m": 1.0}}]}, "cases[0].set.robt.m",
     "case 'b': unknown component or section 'robt'"),
    ({"cases": [{"name": "c", "set": {"simulation.stpe": 0.1}}]},
     "cases[0].set.simulation.stpe", "case 'c': unknown key (a typo?)"),
    ({"cases": [{"name": "a"}, {"name": "b"}], "set": {"robot.mass": 1.0}}, "set.robot.mass",
     "robot (Robot) has no variable 'mass'"),
    ({"grid": {"controller.law": ["fl", 1.5]}}, "grid.controller.law",
     "case 'x__law=1.5': 1.5 (float) is not a valid String value for law"),
    ({"grid": {"simulation.step": [0.007]}}, "grid.simulation.step",
     "case 'x__step=0.007': the step 0.007 does not divide the horizon"),
    ({"grid": {"simulation.step": [1e-3, 0.03]}}, "system.record.interval",
     "case(s) 'x__step=0.03': interval=0.01 is not a whole number of steps h=0.03"),
    ({"set": {"simulation.step": 0.03}}, "system.record.interval",  # every case: no label
     "interval=0.01 is not a whole number of steps h=0.03"),
    ({"cases": [{"name": "a", "set": {"controller.pole1": -1.0}}],
      "grid": {"controller.pole1": [-2.0]}}, "cases[0].set.controller.pole1",
     "also a grid key"),
    ({"cases": [{"name": "a", "paper": {"energy": 1}}]}, "cases[0].paper.energy",
     "unknown metric 'energy'"),
    ({"metrics": {"velocity": ["robot.v", "reference.v_r"]}}, "metrics.velocity[1]",
     "'reference.v_r' is not recorded by the system"),
    ({"metrics": {"velocity": ["robot.v"]}}, "metrics.velocity",
     "expected a list of 2 items (got ['robot.v'])"),
    ({"system": 5}, "system", "expected the path of a system file or an inline system"),
    ({"system": "nope.yaml"}, "system", "cannot read the file"),
    ({"system": {"components": {}, "simulation": {"stop": 1.0, "step": 0.1}}},
     "system.components", "must have at least 1 item"),
]


@pytest.mark.parametrize(("patch", "loc", "fragment"), SCHEMA_ERRORS)
def test_schema_error(exp_dir, patch, loc, fragment):
    data = {"name": "x", "system": str(exp_dir / "circle_system.yaml"), **patch}
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    problems = info.value.problems
    assert len(problems) == 1, problems
    assert problems[0][0] == loc and fragment in problems[0][1], problems
    assert "problem(s) in the experiment" in str(info.value)


def test_every_problem_at_once(exp_dir):
    path = exp_dir / "broken.yaml"
    path.write_text(yaml.safe_dump({
        "system": "circle_system.yaml",
        "cases": [{"name": "a", "set": {"robot.mass": 1.0}},
                  {"name": "b", "set": {"robt.m": 2.0}},
                  {"name": "c", "set": {"controller.pole1": "fast"}}],
        "metrics": {"position": ["robot.x", "robot.z"]},
    }))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    locs = [loc for loc, _ in info.value.problems]
    assert sorted(locs) == ["cases[0].set.robot.mass", "cases[1].set.robt.m",
                            "cases[2].set.controller.pole1", "metrics.position[1]"], locs
    assert str(path) in str(info.value)
    # the CLI reports the same and exits 2 (invalid description) before running anything
    assert main(["run", str(path), "--quiet", "--out", str(exp_dir / "out")]) == 2
    assert not (exp_dir / "out").exists()


# -- cases, ids, overrides ----------------------------------------------------------------

GRID_IDS = ["grid__pole1=-100.0__x_start=1.1", "grid__pole1=-100.0__x_start=1.05",
            "grid__pole1=-50.0__x_start=1.1", "grid__pole1=-50.0__x_start=1.05"]


def test_grid_cases_and_stable_ids(exp_dir):
    exp = load_experiment(exp_dir / "grid.yaml", overrides={"simulation.stop": 0.1})
    assert [c.id for c in exp.cases] == GRID_IDS
    assert [c.id for c in load_experiment(exp_dir / "grid.yaml").cases] == GRID_IDS
    for case, (pole, x0) in zip(exp.cases, [(-100.0, 1.1), (-100.0, 1.05), (-50.0, 1.1),
                                            (-50.0, 1.05)], strict=True):
        assert case.overrides == {"controller.pole1": pole, "robot.x_start": x0}
        comps = case.system.components
        assert comps["controller"].parameters["pole1"] == pole
        assert comps["robot"].parameters["x_start"] == x0
        assert comps["controller"].parameters["pole2"] == -100.0  # the base system's
        # the caller's override wins over the experiment's `set` (0.2 s)
        assert case.system.stop == 0.1 and case.system.n_steps == 100
    assert exp.name == "grid" and exp.metrics.transient == 0.05


def test_case_id_rules():
    assert case_id("c", {}) == "c"
    assert case_id("c", {"robot.m": 10, "controller.law": "torque_fl"}) == \
        "c__m=10__law=torque_fl"
    # the same parameter name on two instances: the whole keys
    assert case_id("c", {"robot.m": 10.0, "controller.m": 12.5}) == \
        "c__robot.m=10.0__controller.m=12.5"
    assert case_id("c", {"x.alpha": 1e-05, "x.on": True, "x.s": "a/b c"}) == \
        "c__alpha=1e-05__on=true__s=a_b_c"
    long = {f"controller.p{i}": 0.123456789 for i in range(10)}
    short = case_id("c", long)
    assert short.startswith("c__") and len(short) == 3 + 12
    assert short == case_id("c", dict(reversed(long.items())))  # sorted before hashing


# -- metrics ------------------------------------------------------------------------------

def test_metrics_equal_a_recomputation_from_the_saved_cases(exp_dir, tmp_path):
    """The metrics of the grid (recorded every 0.01 s) recomputed from the saved cases of
    the same grid recorded every step (1e-3 s): the metrics see every step whatever the
    record interval (issue 18), so both summaries agree but for record_interval."""
    exp = load_experiment(exp_dir / "grid.yaml")
    res = run_experiment(exp, out_dir=tmp_path / "coarse")
    fine = run_experiment(load_experiment(exp_dir / "grid.yaml",
                                          overrides={"record.interval": 1e-3}),
                          out_dir=tmp_path / "out")
    assert res.ok and fine.ok and list(res.summary["case"]) == GRID_IDS
    pd.testing.assert_frame_equal(
        res.summary.drop(columns=["wall_time_s", "record_interval"]),
        fine.summary.drop(columns=["wall_time_s", "record_interval"]))
    saved = pd.read_parquet(tmp_path / "out" / "summary.parquet")
    csv = pd.read_csv(tmp_path / "out" / "summary.csv")
    for cid in GRID_IDS:
        df = pd.read_parquet(tmp_path / "out" / "cases" / f"{cid}.parquet")
        row = saved.set_index("case").loc[cid]
        t = df["time"].to_numpy()
        assert len(t) == 201 and t[-1] == pytest.approx(0.2, abs=1e-15)
        v, w = df["controller.v_cmd"].to_numpy(), df["controller.omega_cmd"].to_numpy()
        tau1, tau2 = df["controller.tau1"].to_numpy(), df["controller.tau2"].to_numpy()
        assert row["energy_sum"] == np.sum(v ** 2 + w ** 2)  # eq 30, exactly
        assert row["energy_integral"] == pytest.approx(trapezoid(v ** 2 + w ** 2, t),
                                                       rel=1e-13)
        assert row["torque_energy_sum"] == np.sum(tau1 ** 2 + tau2 ** 2)
        assert row["torque_energy_integral"] == pytest.approx(
            trapezoid(tau1 ** 2 + tau2 ** 2, t), rel=1e-13, abs=1e-300)
        late = t >= 0.05 - 1e-12  # transient 0.05 s
        assert late.sum() == 151
        dist = [math.hypot(x - math.cos(s), y - math.sin(s))  # the unit circle, by hand
                for s, x, y in zip(t[late], df["robot.x"][late], df["robot.y"][late],
                                   strict=True)]
        assert row["rms_position_error"] == pytest.approx(
            math.sqrt(sum(d * d for d in dist) / len(dist)), rel=1e-9)
        assert row["max_position_error"] == pytest.approx(max(dist), rel=1e-9)
        assert row["peak_v"] == np.abs(v).max() and row["peak_omega"] == np.abs(w).max()
        assert row["singular_steps"] == df["controller.singular_steps"].iloc[-1] == 0
        assert (row["n_samples"], row["record_interval"], row["horizon"]) == (201, 1e-3, 0.2)
        assert row["status"] == "ok" and row["message"] == ""
        for col in ("energy_sum", "energy_integral", "rms_position_error"):
            assert csv.set_index("case").loc[cid, col] == row[col]  # %.17g round trip
    # the physics: the faster poles end closer to the circle, and spend more energy
    rms = saved.set_index("case")["rms_position_error"]
    energy = saved.set_index("case")["energy_sum"]
    assert rms[GRID_IDS[0]] < rms[GRID_IDS[2]] and energy[GRID_IDS[0]] > energy[GRID_IDS[2]]


def test_metrics_closed_form_reference_only(exp_dir):
    """Unit circle: v_r = omega_r = 1, so energy_sum = 2 N and the integral 2 T; x_r^2 +
    y_r^2 = 1 (N, T); |(cos t, sin t) - (-sin t, cos t)| = sqrt 2 at every t. N counts
    every step (0.01 s), not the rows recorded every 0.02 s (issue 18)."""
    res = run_experiment(load_experiment(exp_dir / "reference_only.yaml"))
    row = res.summary.iloc[0]
    n, T = 51, 0.5  # t = 0, 0.01, ..., 0.5
    assert res.ok and row["case"] == "reference_only" and row["n_samples"] == n
    assert row["energy_sum"] == pytest.approx(2 * n, rel=1e-14)
    assert row["energy_integral"] == pytest.approx(2 * T, rel=1e-14)
    assert row["torque_energy_sum"] == pytest.approx(n, rel=1e-14)
    assert row["torque_energy_integral"] == pytest.approx(T, rel=1e-14)
    assert row["rms_position_error"] == pytest.approx(math.sqrt(2), rel=1e-14)
    assert row["max_position_error"] == pytest.approx(math.sqrt(2), rel=1e-14)
    assert row["peak_v"] == pytest.approx(1.0, rel=1e-14)
    assert row["peak_omega"] == pytest.approx(1.0, rel=1e-14)
    assert math.isnan(row["singular_steps"])  # not recorded
    assert (row["record_interval"], row["horizon"], row["t_end"]) == (0.02, 0.5, 0.5)


def _geometric_energy(K, q=0.95 ** 2, h=0.05):
    """sum_{k=0..K} 2 q^k and its trapezoid integral with step h (y_k = 2 q^k)."""
    s = 2 * (1 - q ** (K + 1)) / (1 - q)
    return s, h * (s - (2 + 2 * q ** K) / 2)


def test_closed_form_and_partial_record_of_a_failed_case(fixture_fmu):
    """The loop x_k = 0.95^k: energy_sum of (a.y, g.y) is a geometric series; the case
    whose integrator refuses the step at t = 0.5 keeps the rows k = 0..10 and their
    metrics, and does not stop the case after it."""
    exp = load_experiment({
        "name": "loop", "system": loop_system(fixture_fmu),
        "cases": [{"name": "full"},
                  {"name": "broken", "set": {"a.fail_at": 0.5, "a.fail_mode": 1}},
                  {"name": "after"}],
        "metrics": {"velocity": ["a.y", "g.y"]},
    })
    res = run_experiment(exp)
    s = res.summary.set_index("case")
    assert list(s["status"]) == ["ok", "failed", "ok"] and not res.ok
    for cid, K in (("full", 20), ("broken", 10), ("after", 20)):
        energy, integral = _geometric_energy(K)
        assert s.loc[cid, "n_samples"] == K + 1
        assert s.loc[cid, "energy_sum"] == pytest.approx(energy, rel=1e-13)
        assert s.loc[cid, "energy_integral"] == pytest.approx(integral, rel=1e-13)
        assert s.loc[cid, "t_end"] == pytest.approx(0.05 * K, abs=1e-15)
        assert s.loc[cid, "peak_v"] == 1.0 and s.loc[cid, "peak_omega"] == 1.0
        assert math.isnan(s.loc[cid, "rms_position_error"])  # no position pair given
    assert "fixture refused the step at t=0.5" in s.loc["broken", "message"]
    assert s.loc["broken", "horizon"] == 1.0 and s.loc["broken", "a.fail_at"] == 0.5
    assert len(res.runs["broken"].dataframe) == 11


# -- failed cases, the command line --------------------------------------------------------

def test_failing_case_is_recorded_and_the_others_complete(exp_dir, tmp_path):
    res = run_experiment(load_experiment(exp_dir / "cases.yaml"), out_dir=tmp_path)
    s = res.summary.set_index("case")
    assert list(s.index) == ["fl_fast", "bad_mass", "fl_slow"]
    assert list(s["status"]) == ["ok", "failed", "ok"] and not res.ok
    msg = s.loc["bad_mass", "message"]
    assert "fmi2ExitInitializationMode" in msg and "m=-1.0" in msg
    assert s.loc["bad_mass", "n_samples"] == 0 and math.isnan(s.loc["bad_mass", "energy_sum"])
    for cid in ("fl_fast", "fl_slow"):
        # every step of 0.2 s at 1e-3 s (issue 18), whatever the 0.01 s record
        assert s.loc[cid, "n_samples"] == 201 and np.isfinite(s.loc[cid, "energy_sum"])
    # poles -100 track better after 0.1 s than poles -50
    assert s.loc["fl_fast", "rms_position_error"] < 1e-4
    assert s.loc["fl_fast", "rms_position_error"] < s.loc["fl_slow", "rms_position_error"]
    cmp = res.comparison
    assert list(cmp.columns) == ["case", "metric", "paper", "gyrobot", "ratio"]
    assert list(zip(cmp["case"], cmp["metric"], strict=True)) == [
        ("fl_fast", "energy_sum"), ("fl_fast", "peak_v"), ("bad_mass", "energy_sum")]
    fast = cmp.iloc[0]
    assert fast["paper"] == 15683 and fast["gyrobot"] == s.loc["fl_fast", "energy_sum"]
    assert fast["ratio"] == fast["gyrobot"] / 15683
    assert math.isnan(cmp.iloc[2]["gyrobot"]) and math.isnan(cmp.iloc[2]["ratio"])


def test_cli_writes_every_output_and_exits_1_on_a_failed_case(exp_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(exp_dir / "cases.yaml"), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "error: case bad_mass failed" in err and "m=-1.0" in err
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert names == [".gyrobot-manifest.jsonl", "cases", "cases/bad_mass.parquet",
                     "cases/fl_fast.parquet",
                     "cases/fl_slow.parquet", "comparison.csv", "comparison.md",
                     "summary.csv", "summary.md", "summary.meta.json", "summary.parquet",
                     "summary_parts", "summary_parts/bad_mass.parquet",
                     "summary_parts/fl_fast.parquet", "summary_parts/fl_slow.parquet",
                     "timeseries", "timeseries/case=fl_fast",
                     "timeseries/case=fl_fast/part-0.parquet", "timeseries/case=fl_slow",
                     "timeseries/case=fl_slow/part-0.parquet"]  # no temporary files;
    # bad_mass recorded no row: no partition in the time series dataset (orchestrator.sweep.store)
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["status"]) == ["ok", "failed", "ok"]
    assert len(pd.read_parquet(out / "cases" / "bad_mass.parquet")) == 0
    cmp = pd.read_csv(out / "comparison.csv")
    energy = summary.set_index("case").loc["fl_fast", "energy_sum"]
    assert cmp.loc[0, "gyrobot"] == energy and cmp.loc[0, "ratio"] == energy / 15683
    md = (out / "comparison.md").read_text()
    assert md.count("\n| fl_fast ") == 2 and "| bad_mass " in md
    text = (out / "summary.md").read_text()
    assert "| fl_slow " in text and "- `bad_mass`: robot: fmi2ExitInitializationMode" in text


def test_cli_grid_prints_the_summary_and_exits_0(exp_dir, tmp_path, capsys):
    out = tmp_path / "grid"
    code = main(["run", str(exp_dir / "grid.yaml"), "--out", str(out), "--format", "both",
                 "--set", "simulation.stop=0.1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    lines = captured.out.splitlines()  # the compact table (orchestrator.results.terminal)
    head = next(i for i, ln in enumerate(lines) if ln.startswith("case "))
    assert "E_sum" in lines[head] and max(map(len, lines)) <= 100
    assert [ln.split()[0] for ln in lines[head + 2:head + 6]] == GRID_IDS
    for cid in GRID_IDS:
        assert len(pd.read_csv(out / "cases" / f"{cid}.csv")) == 11  # 0.1 s, every 0.01 s
        assert (out / "cases" / f"{cid}.parquet").is_file()
    assert not (out / "comparison.md").exists()  # no paper values
    assert (pd.read_parquet(out / "summary.parquet")["horizon"] == 0.1).all()


def test_system_file_with_metrics_is_a_one_case_experiment(fixture_fmu, tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump({**loop_system(fixture_fmu),
                                    "metrics": {"velocity": ["a.y", "g.y"]}}))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["case"]) == ["loop"]
    assert summary.loc[0, "energy_sum"] == pytest.approx(_geometric_energy(20)[0], rel=1e-13)
    assert (out / "cases" / "loop.parquet").is_file()
    # a plain system file still writes DIR/<name>.parquet, as before
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump(loop_system(fixture_fmu)))
    assert main(["run", str(plain), "--out", str(tmp_path / "plain"), "--quiet"]) == 0
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == [
        ".gyrobot-manifest.jsonl", "loop.parquet"]  # the result, and what gyrobot wrote


def test_plots_are_called_and_a_broken_plot_is_reported(fixture_fmu, tmp_path, monkeypatch):
    def good(res, folder):
        path = folder / "energy.txt"
        path.write_text(str(res.summary["energy_sum"].iloc[0]))
        return [path]

    def broken(res, folder):
        raise RuntimeError("no such column")

    fake = types.ModuleType("orchestrator.results.plots")
    fake.PLOTS = {"good": good, "broken": broken}
    monkeypatch.setitem(sys.modules, "orchestrator.results.plots", fake)
    from orchestrator.results import plot_names

    monkeypatch.setattr(plot_names, "PLOT_NAMES", ("good", "broken"))
    data = {"system": loop_system(fixture_fmu), "metrics": {"velocity": ["a.y", "g.y"]},
            "plots": ["good", "broken"]}
    res = run_experiment(load_experiment(data), out_dir=tmp_path)
    assert res.ok and tmp_path / "plots" / "energy.txt" in res.paths
    energy = float((tmp_path / "plots" / "energy.txt").read_text())
    assert energy == pytest.approx(_geometric_energy(20)[0], rel=1e-13)
    assert res.plot_errors == ["broken: RuntimeError: no such column"]
    with pytest.raises(ConfigError) as info:
        load_experiment({**data, "plots": ["good", "pth"]})
    assert info.value.problems == [("plots[1]", "unknown plot 'pth' (plots: good, broken)")]


def test_the_table_is_printed_before_the_plots_are_drawn(fixture_fmu, tmp_path, monkeypatch,
                                                        capsys):
    """``run_experiment(on_summary=...)`` is called with the summary on disk and no plot
    drawn yet; ``gyrobot run`` prints its table there, so the table comes before what the
    plot writes (one plot: drawn in this process, its print captured in order)."""
    seen = {}

    def slow(res, folder):
        print("<the plot is drawn>")
        path = folder / "slow.txt"
        path.write_text("drawn")
        return [path]

    fake = types.ModuleType("orchestrator.results.plots")
    fake.PLOTS = {"slow": slow}
    monkeypatch.setitem(sys.modules, "orchestrator.results.plots", fake)
    from orchestrator.results import plot_names

    monkeypatch.setattr(plot_names, "PLOT_NAMES", ("slow",))
    data = {"system": loop_system(fixture_fmu), "metrics": {"velocity": ["a.y", "g.y"]},
            "plots": ["slow"]}

    def on_summary(res):
        seen["summary"] = (tmp_path / "api" / "summary.md").is_file()
        seen["plot"] = (tmp_path / "api" / "plots" / "slow.txt").exists()
        seen["energy"] = float(res.summary["energy_sum"].iloc[0])

    res = run_experiment(load_experiment(data), out_dir=tmp_path / "api",
                         on_summary=on_summary)
    assert seen == {"summary": True, "plot": False,
                    "energy": pytest.approx(_geometric_energy(20)[0], rel=1e-13)}
    assert tmp_path / "api" / "plots" / "slow.txt" in res.paths
    capsys.readouterr()
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--executor",
                 "serial"]) == 0
    lines = capsys.readouterr().out.splitlines()
    table = next(i for i, ln in enumerate(lines) if ln.startswith("case "))
    drawn = lines.index("<the plot is drawn>")
    files = next(i for i, ln in enumerate(lines) if " files written to " in ln)
    assert table < drawn < files, lines


def _one_plot(monkeypatch, plot):
    """The experiment plots are ``{"only": plot}`` (one plot: drawn in this process)."""
    fake = types.ModuleType("orchestrator.results.plots")
    fake.PLOTS = {"only": plot}
    monkeypatch.setitem(sys.modules, "orchestrator.results.plots", fake)
    from orchestrator.results import plot_names

    monkeypatch.setattr(plot_names, "PLOT_NAMES", ("only",))


def test_the_plots_are_drawn_when_the_report_fails(fixture_fmu, tmp_path, monkeypatch):
    def plot(res, folder):
        (folder / "only.txt").write_text("drawn")
        return [folder / "only.txt"]

    _one_plot(monkeypatch, plot)
    data = {"system": loop_system(fixture_fmu), "metrics": {"velocity": ["a.y", "g.y"]},
            "plots": ["only"]}

    def broken_pipe(res):
        raise BrokenPipeError("stdout closed")

    with pytest.raises(BrokenPipeError):
        run_experiment(load_experiment(data), out_dir=tmp_path, on_summary=broken_pipe)
    assert (tmp_path / "plots" / "only.txt").read_text() == "drawn"
    assert (tmp_path / "summary.md").is_file()


def test_a_signal_after_the_report_says_nothing_is_left_to_resume(fixture_fmu, tmp_path,
                                                                  monkeypatch, capsys):
    """Ctrl-C while the plots are drawn (the table already printed): exit 130, and the
    message says the cases and the summary are complete, not "--resume runs the rest"."""
    import os
    import signal

    from orchestrator import interrupt

    monkeypatch.setattr(interrupt, "_pending", None)  # and back after, for the next tests

    def plot(res, folder):
        os.kill(os.getpid(), signal.SIGINT)  # recorded by gyrobot's handler, not raised
        (folder / "only.txt").write_text("drawn")
        return [folder / "only.txt"]

    _one_plot(monkeypatch, plot)
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump({"system": loop_system(fixture_fmu), "plots": ["only"],
                                    "metrics": {"velocity": ["a.y", "g.y"]}}))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--executor", "serial"]) == 130
    got = capsys.readouterr()
    assert any(ln.startswith("case ") for ln in got.out.splitlines()), got.out
    assert "interrupted after its report: every case and the summary are written" in got.err
    assert "--resume" not in got.err and (out / "plots" / "only.txt").is_file()


ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.yaml"))


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_each_case_is_what_a_full_resolve_of_it_gives(path):
    """The structure is resolved once per experiment: the first, middle and last cases
    compared field by field with a resolve of their own mapping, sharing nothing."""
    import dataclasses

    from orchestrator import parse_config, resolve

    exp = load_experiment(path)
    for case in {id(c): c for c in (exp.cases[0], exp.cases[len(exp.cases) // 2],
                                    exp.cases[-1])}.values():
        s = case.system
        alone = resolve(parse_config(s.raw, s.source), raw=s.raw, source=s.source,
                        base_dir=s.base_dir)
        for f in dataclasses.fields(s):
            assert getattr(s, f.name) == getattr(alone, f.name), (case.id, f.name)
        for key, value in case.applied.items():  # and the overrides did land
            inst, _, var = key.partition(".")
            if inst in s.components:
                comp = s.components[inst]
                assert {**comp.parameters, **comp.start}[var] == value, (case.id, key)


def test_a_problem_every_sample_shares_is_listed_once(tmp_path):
    doc = yaml.safe_load((ROOT / "experiments" / "mass_montecarlo.yaml").read_text())
    doc["system"] = str(ROOT / "experiments" / doc["system"])
    doc["montecarlo"]["samples"] = 5
    doc["cases"][1]["set"]["controller.law"] = "torque_fll"
    with pytest.raises(ConfigError) as info:
        load_experiment(doc)
    assert len(info.value.problems) == 1
    loc, msg = info.value.problems[0]
    assert loc == "cases[1].set.controller.law"
    assert msg.startswith("cases 'torque_fl_chaos__mc0") and " and 2 more: law='torque_fll' " \
        "is not one of its allowed values" in msg, msg
