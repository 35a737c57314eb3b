"""The benchmark scripts still run (short horizons, one repeat, no warm-up, one scenario
of each kind, the cheapest plots: the same code paths at the least CPU) and print every
figure they document. No timing is asserted here: the figures are read from their output by
people (docs/benchmarks.md), never checked against thresholds in tests.

Each script's ``main(argv)`` runs in this process (:func:`bench_main`: an interpreter's start
and gyrobot's imports, about 1.2 s of CPU, saved per script); only bench_startup.py and
bench_supervision.py run as their own processes (:func:`_run`): each makes itself the
subreaper of its descendants, which the test session must not become."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"


def _run(script, *args):
    """``python benchmarks/SCRIPT ARGS`` as its own process: its stdout."""
    proc = subprocess.run([sys.executable, str(BENCHMARKS / script), *args],
                          capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.fixture
def bench_module(monkeypatch):
    """``bench_module(NAME)``: the module benchmarks/NAME.py, imported as a script's folder
    allows: the benchmarks' folder is on ``sys.path`` meanwhile, and the benchmarks'
    modules imported while the test runs are forgotten afterwards."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # restored after
    before = set(sys.modules)
    yield importlib.import_module
    for name in set(sys.modules) - before:
        if str(getattr(sys.modules[name], "__file__", "") or "").startswith(str(BENCHMARKS)):
            del sys.modules[name]


@pytest.fixture
def bench_main(capsys, monkeypatch, bench_module):
    """``bench_main(SCRIPT, *ARGS)``: benchmarks/SCRIPT's ``main(ARGS)`` in this process, from
    the repository's folder (what ``python benchmarks/SCRIPT ARGS`` runs, but for its
    ``if __name__ == "__main__"`` line): its stdout. The benchmarks' folder is on
    ``sys.path`` meanwhile (as for a script), and its modules are forgotten afterwards
    (:func:`bench_module`)."""
    monkeypatch.chdir(REPO)

    def run(script, *args):
        spec = importlib.util.spec_from_file_location(f"_bench_{Path(script).stem}",
                                                      BENCHMARKS / script)
        module = importlib.util.module_from_spec(spec)
        capsys.readouterr()
        try:
            spec.loader.exec_module(module)
            code = module.main(list(args))
        except SystemExit as exc:
            pytest.fail(f"{script} {' '.join(args)} exited: {exc}")
        assert code in (None, 0), code
        return capsys.readouterr().out

    return run


@pytest.fixture(scope="module")
def table1_stored(tmp_path_factory):
    """paper_table1's stored result at 0.05 s, as ``gyrobot run EXP --set
    simulation.stop=0.05`` stores it (without its plots: the scripts draw them), run once
    for bench_plots.py and bench_plot_cpu.py (six cases, about 0.7 s of CPU)."""
    from orchestrator.sweep.cases import load_experiment
    from orchestrator.sweep.runner import run_experiment

    out = tmp_path_factory.mktemp("table1")
    stored = run_experiment(load_experiment(REPO / "experiments" / "paper_table1.yaml",
                                            overrides={"simulation.stop": 0.05}),
                            out_dir=out, executor="serial", plots=False)
    assert stored.ok
    return out


def test_bench_master_prints_every_figure(bench_main):
    out = bench_main("bench_master.py", "--stop", "0.2", "--repeat", "1")
    for line in ("master, compiled loop (default)", "master, Python loop (native=False)",
                 "plain fmpy loop", "inside the FMUs' fmi2DoStep", "outside doStep",
                 "in the FMUs' get/set calls", "the master's own code",
                 "outside-doStep ratio plain/this", "floor of the get/set time",
                 "between null doSteps of", "whole-step speed-up plain/compiled"):
        assert line in out, (line, out)
    assert "200 steps of 0.001 s" in out


@pytest.mark.slow
def test_bench_fmi_cost_prints_every_figure(bench_main):
    out = bench_main("bench_fmi_cost.py", "--stop", "0.2", "--repeat", "1", "--top", "3")
    for line in ("(a) co-simulation", "(b) plain monolithic loop", "(c) slave classes",
                 "(d) master's own code", "where a co-simulation step goes, compiled loop",
                 "where a co-simulation step goes, Python loop",
                 "final robot.x equal to (b): True", "cProfile, monolithic loop"):
        assert line in out, (line, out)


@pytest.mark.slow
def test_bench_plots_prints_every_figure(bench_main, table1_stored):
    # the cheapest of the three plots, drawn once per side (no warm-up): the same code
    out = bench_main("bench_plots.py", str(table1_stored), "--stop", "0.05", "--repeat", "1",
                     "--only", "table1", "--no-warm-up")
    for line in ("paper_table1 plots, median of 1 [s]", "new wall", "new cpu",
                 "old (7fb99c0) wall", "old / new:"):
        assert line in out, (line, out)
    assert "were not stored" not in out, out  # read back: nothing ran


def test_bench_plots_bare_figure_draws_in_matplotlib_alone(bench_module):
    """bench_plots.py's figure of matplotlib alone (the controls plot's layout), one row of
    two panels drawn once: a time in seconds for each clock."""
    wall, cpu = bench_module("bench_plots").bare_figure(1, 2, 1)
    assert 0 < wall < 60 and 0 < cpu < 60, (wall, cpu)


@pytest.mark.slow
def test_bench_step_control_prints_every_figure(bench_main, tmp_path):
    out = bench_main("bench_step_control.py", "--stop", "0.05", "--steps", "1e-3",
               "--tolerances", "0.1", "--plot", str(tmp_path / "wp.png"),
               "--csv", str(tmp_path / "wp.csv"))
    assert "fixed    h=0.001" in out and "(native loop)" in out, out
    assert "variable tol=0.1" in out and "(python loop)" in out, out
    assert (tmp_path / "wp.png").stat().st_size > 0
    assert (tmp_path / "wp.csv").read_text().startswith("kind,parameter,wall_s,pose_error")


def test_bench_startup_tree_cpu_counts_a_descendant_left_behind():
    """bench_startup's ``tree cpu``: a grandchild that burns CPU after its parent exited
    (as a sweep's forkserver and workers outlive ``gyrobot``) is counted; ``cpu`` (the
    process and the children it waited for) does not see it."""
    code = (
        "import os, subprocess, sys, time\n"
        f"sys.path.insert(0, {str(REPO / 'benchmarks')!r})\n"
        "import bench_startup as b\n"
        "assert b.become_subreaper()\n"
        "burn = ('import time\\nt = time.process_time()\\n'\n"
        "        'while time.process_time() - t < 0.4: pass')\n"
        "before = os.times()\n"
        "subprocess.run(['sh', '-c', f'{sys.executable} -c \"{burn}\" & exit 0'])\n"
        "waited = os.times()\n"
        "b.reap_orphans()\n"
        "tree = os.times()\n"
        "print(f'{b._cpu(waited) - b._cpu(before):.3f} {b._cpu(tree) - b._cpu(before):.3f}')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    waited, tree = map(float, proc.stdout.split())
    assert waited < 0.2 and tree >= 0.38, (waited, tree)


@pytest.mark.slow
def test_bench_startup_prints_every_figure():
    out = _run("bench_startup.py", "--repeat", "1", "--job", "1-step", "--job",
               "simulate-file", "--no-warm-up")
    assert "tree cpu: the whole process tree" in out, out
    assert "1-step   now        wall" in out and "tree cpu" in out and "1 runs, median" in out
    assert "simulate-file now        wall" in out and "report shown" in out, out


@pytest.mark.slow
def test_bench_plot_cpu_prints_every_group(bench_main, table1_stored):
    exp = str(REPO / "experiments" / "paper_table1.yaml")
    # two groups (two fresh processes), of the cheapest plots: table1 (0.3 s), path
    out = bench_main("bench_plot_cpu.py", exp, str(table1_stored), "--group", "table1,path",
                     "--group", "table1", "--repeat", "1", "--set", "simulation.stop=0.05")
    assert "table1,path                    cpu" in out and "2 file(s); 1 runs" in out, out
    assert "table1                         cpu" in out and "1 file(s); 1 runs" in out, out


@pytest.mark.slow
def test_bench_supervision_prints_every_figure():
    out = _run("bench_supervision.py", "--repeat", "1", "--job", "1-step", "--no-warm-up")
    for line in ("1-step   supervised  wall", "1-step   in-process  wall", "tree cpu",
                 "1-step   supervised / in-process: x", "cpu, x", "load average"):
        assert line in out, (line, out)


@pytest.mark.slow
def test_bench_interrupt_prints_every_figure(bench_main):
    # one system run and one experiment (the other scenarios run the same code on another
    # fault or executor; each of the six is a gyrobot process of 1-2 s of CPU)
    out = bench_main("bench_interrupt.py", "--repeat", "1", "--scenario", "single/hang",
                     "--scenario", "serial/hang")
    for name in ("single/hang", "serial/hang"):
        assert f"{name:16s} SIGTERM -> exit: median " in out, (name, out)
    for name in ("single/busy", "single/stepping", "processes/hang"):
        assert name not in out, (name, out)  # not asked for


def test_bench_phases_figures_from_a_known_log(bench_module):
    """bench_phases.py's arithmetic on a log written by hand: a main process (pid 1), one
    worker (2) whose case child (3) steps 1.5 s of CPU in 2 s, and two plot children (4, 5);
    every figure is what the log says."""
    b = bench_module("bench_phases")
    log = [(100.0, 0.1, 1, "start"),
           (100.5, 0.6, 1, "> runner._run_pending"),
           (100.6, 0.0, 2, "> runner.run_case"),
           (100.7, 0.05, 3, "> execution.run_system"),
           (100.8, 0.1, 3, "> loop.run_loop"),
           (102.8, 1.6, 3, "< loop.run_loop"),
           (102.9, 1.7, 3, "< execution.run_system"),
           (103.0, 0.2, 2, "< runner.run_case"),
           (103.1, 1.0, 1, "< runner._run_pending"),
           (103.2, 0.0, 4, "> runner.draw_plot table1"),
           (103.2, 0.0, 5, "> runner.draw_plot controls"),
           (103.6, 0.3, 4, "< runner.draw_plot table1"),
           (104.2, 0.9, 5, "< runner.draw_plot controls"),
           (104.4, 1.3, 1, "exit")]
    got = b.phases(log)
    want = {"start": 0.6, "cases": 2.4, "loops cpu": 1.5, "case children's other cpu": 0.2,
            "gyrobot process cpu meanwhile": 0.4, "plots": 1.0, "plots cpu": 1.2,
            "total": 4.4, "gyrobot process cpu": 1.3, "  plot table1 cpu": 0.3,
            "  plot controls cpu": 0.9}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, abs=1e-9), key


@pytest.mark.slow
def test_bench_phases_prints_every_figure(bench_main):
    """A real traced run of the main job (0.05 s: 50 steps a case): the six cases'
    loops and the three plots are seen, the plots' CPU is the sum of theirs, and the
    floor is not above the total."""
    import re

    out = bench_main("bench_phases.py", "--stop", "0.05", "--repeat", "1", "--no-warm-up")
    figures = dict((m[1], float(m[2])) for m in
                   re.finditer(r"^ +(\S.*?) +(\d+\.\d+) s (?:wall|cpu)", out, re.M))
    for name in ("start", "cases", "loops cpu", "plots", "total", "plot table1 cpu",
                 "plot path cpu", "plot controls cpu"):
        assert name in figures, (name, out)
    floor = next(v for k, v in figures.items() if k.startswith("floor: start"))
    assert 0 < figures["start"] < figures["total"] and floor <= figures["total"], out
    assert figures["loops cpu"] > 0, out
    parts = sum(figures[f"plot {n} cpu"] for n in ("table1", "path", "controls"))
    assert figures["plots cpu"] == pytest.approx(parts, abs=0.02), out


@pytest.mark.slow
def test_bench_suite_prints_every_figure():
    """bench_suite.py on a part of the suite (its own process: it becomes a subreaper):
    the run's line, the median line, pytest's last line, and the per-file CPU of the one
    file run, not above the whole tree's CPU."""
    import re

    out = _run("bench_suite.py", "--per-file", "2", "--", "tests/test_cli.py", "-k",
               "help_names")
    assert "tree cpu: the whole process tree" in out, out
    assert re.search(r"run 1 now: +\d+\.\d s wall, +\d+\.\d s cpu: \d+ passed", out), out
    tree = float(re.search(r"suite now +wall +\S+ s +tree cpu +(\S+) s", out)[1])
    files = re.findall(r"^ +(\d+\.\d\d) s  (\S+)$", out, re.M)
    assert [name for _, name in files] == ["tests/test_cli.py"], out
    assert 0 <= float(files[0][0]) <= tree, out  # (9 tiny tests: may round to 0.00)
