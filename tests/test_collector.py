"""orchestrator.cli.collector: the console script starts with the garbage collector's
first threshold raised, and nothing runs with it raised: a forked process (the
supervised child, a pool's worker) and an in-process run collect at the default
thresholds. Each case in a fresh interpreter (pause() changes the collector of the
process it runs in, and registers a fork hook for good)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def python(code: str, cwd=None) -> dict:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd=cwd or ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_pause_then_resume_freezes_what_was_built():
    found = python(
        "import gc, json; from orchestrator.cli import collector; t = gc.get_threshold(); "
        "collector.pause(); paused = gc.get_threshold(); kept = [[i] for i in range(5000)]; "
        "collector.resume(); back, frozen = gc.get_threshold(), gc.get_freeze_count(); "
        "collector.resume(); again = gc.get_threshold(), gc.get_freeze_count(); "
        "print(json.dumps([t, paused, back, frozen, again, collector.STARTUP_THRESHOLD]))")
    default, paused, back, frozen, again, startup = found
    assert paused == [startup, *default[1:]] and startup > default[0]
    assert back == default and frozen >= 5000
    assert again == [default, frozen]  # resume() twice: once


def test_pause_leaves_a_collector_turned_off_by_the_caller_alone():
    found = python("import gc, json; from orchestrator.cli import collector; gc.disable(); "
                   "t = gc.get_threshold(); collector.pause(); collector.resume(); "
                   "print(json.dumps([gc.isenabled(), gc.get_threshold() == t, "
                   "gc.get_freeze_count()]))")
    assert found == [False, True, 0]


def test_a_fork_resumes_first_in_parent_and_child():
    found = python(
        "import gc, json, os; from orchestrator.cli import collector; t = gc.get_threshold(); "
        "collector.pause(); r, w = os.pipe(); pid = os.fork()\n"
        "if pid == 0:\n"
        "    os.write(w, json.dumps(gc.get_threshold()).encode()); os._exit(0)\n"
        "os.waitpid(pid, 0); child = json.loads(os.read(r, 100))\n"
        "print(json.dumps([child == list(t), gc.get_threshold() == t]))")
    assert found == [True, True]


@pytest.mark.parametrize("in_process", [False, True], ids=["supervised", "in-process"])
def test_the_console_script_runs_a_system_at_the_default_thresholds(fixture_fmu, tmp_path,
                                                                    in_process):
    """``gyrobot run`` as the console script (main() without argv): the run (in its
    supervised child, or in this process) steps at the default thresholds, the start-up
    ran at the raised one; the result is written."""
    import yaml

    from tests.systems import loop_system

    system = tmp_path / "loop.yaml"
    system.write_text(yaml.safe_dump(loop_system(fixture_fmu, stop=0.1)))
    argv = ["gyrobot", "run", str(system), "--out", str(tmp_path / "out"), "-q",
            *(["--in-process"] if in_process else [])]
    report = tmp_path / "report.json"
    code = (
        "import gc, json, sys, os\n"
        f"sys.argv = {argv!r}\n"
        "from orchestrator.cli.main import main\n"
        "import orchestrator.cosim.execution as E, orchestrator.cosim.isolated as I\n"
        "real = E.run_system\n"
        "def spy(*a, **k):\n"
        f"    open({str(report)!r}, 'w').write(json.dumps(gc.get_threshold()[0]))\n"
        "    return real(*a, **k)\n"
        "E.run_system = I.run_system = spy\n"
        "import orchestrator.cli.collector as C\n"
        "pause = C.pause\n"
        "def watched():\n"
        "    t = gc.get_threshold()[0]; pause()\n"
        "    print(json.dumps([t, gc.get_threshold()[0]]), flush=True)\n"
        "C.pause = watched\n"
        "main()\n")
    from orchestrator.cli.collector import STARTUP_THRESHOLD

    default, at_start = python(code, cwd=tmp_path)
    assert at_start == STARTUP_THRESHOLD != default
    assert json.loads(report.read_text()) == default
    assert (tmp_path / "out" / "loop.parquet").is_file()
