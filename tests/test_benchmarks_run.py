"""The benchmark scripts still run (short horizons, one repeat) and print every figure
they document. No timing is asserted here: the figures are read from their output by
people (docs/benchmarks.md), never checked against thresholds in tests."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _run(script, *args):
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / script), *args],
                          capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_bench_master_prints_every_figure():
    out = _run("bench_master.py", "--stop", "0.2", "--repeat", "1")
    for line in ("master, compiled loop (default)", "master, Python loop (native=False)",
                 "plain fmpy loop", "inside the FMUs' fmi2DoStep", "outside doStep",
                 "in the FMUs' get/set calls", "the master's own code",
                 "outside-doStep ratio plain/this", "floor of the get/set time",
                 "between null doSteps of", "whole-step speed-up plain/compiled"):
        assert line in out, (line, out)
    assert "200 steps of 0.001 s" in out


@pytest.mark.slow
def test_bench_fmi_cost_prints_every_figure():
    out = _run("bench_fmi_cost.py", "--stop", "0.2", "--repeat", "1", "--top", "3")
    for line in ("(a) co-simulation", "(b) plain monolithic loop", "(c) slave classes",
                 "(d) master's own code", "where a co-simulation step goes, compiled loop",
                 "where a co-simulation step goes, Python loop",
                 "final robot.x equal to (b): True", "cProfile, monolithic loop"):
        assert line in out, (line, out)


@pytest.mark.slow
def test_bench_plots_prints_every_figure(tmp_path):
    out = _run("bench_plots.py", str(tmp_path / "table1"), "--stop", "0.2", "--repeat", "1",
               "--only", "table1")
    for line in ("paper_table1 plots, median of 1 [s]", "new wall", "new cpu",
                 "old (7fb99c0) wall", "old / new:"):
        assert line in out, (line, out)


@pytest.mark.slow
def test_bench_step_control_prints_every_figure(tmp_path):
    out = _run("bench_step_control.py", "--stop", "0.05", "--steps", "1e-3",
               "--tolerances", "0.1", "--plot", str(tmp_path / "wp.png"),
               "--csv", str(tmp_path / "wp.csv"))
    assert "fixed    h=0.001" in out and "(native loop)" in out, out
    assert "variable tol=0.1" in out and "(python loop)" in out, out
    assert (tmp_path / "wp.png").stat().st_size > 0
    assert (tmp_path / "wp.csv").read_text().startswith("kind,parameter,wall_s,pose_error")


@pytest.mark.slow
def test_bench_supervision_prints_every_figure():
    out = _run("bench_supervision.py", "--repeat", "1", "--job", "1-step")
    for line in ("1-step   supervised  wall", "1-step   in-process  wall",
                 "1-step   supervised / in-process: x", "load average"):
        assert line in out, (line, out)


@pytest.mark.slow
def test_bench_interrupt_prints_every_figure():
    out = _run("bench_interrupt.py", "--repeat", "1")
    for name in ("single/hang", "single/busy", "single/stepping", "serial/hang",
                 "processes/hang"):
        assert f"{name:16s} SIGTERM -> exit: median " in out, (name, out)
