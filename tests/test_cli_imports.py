"""What the command line imports before it needs it: ``gyrobot --help`` and a command's
own ``--help`` start without numpy, msgspec, fmpy, pyarrow or pandas (together about
0.3 s of CPU per process here; ``results/terminal.py`` takes the metrics' units only
when it prints them)."""

import subprocess
import sys

import pytest

HEAVY = ("numpy", "msgspec", "fmpy", "pyarrow", "pandas", "matplotlib")


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["simulate", "--help"]])
def test_help_imports_none_of_the_heavy_packages(args):
    script = (f"import sys; from orchestrator.cli.main import main; code = main({args!r}); "
              f"print('IMPORTED', code, [m for m in {HEAVY!r} if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    last = done.stdout.strip().splitlines()[-1]
    assert last == "IMPORTED 0 []", (last, done.stderr[-2000:])
    assert "Usage: gyrobot" in done.stdout


def test_the_pool_is_forked_before_pandas_is_imported():
    """What the command line imports before it forks a sweep's workers (the runner:
    orchestrator/cli/run.py, ``_started_pool``) leaves pandas out: the workers never need
    it, and the parent imports it (about half a second) while the first cases run."""
    script = ("import sys; import orchestrator.cli.main, orchestrator.cli.run, "
              "orchestrator.sweep.runner, orchestrator.sweep.executors; "
              "print('IMPORTED', [m for m in ('pandas', 'matplotlib') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.strip().splitlines()[-1] == "IMPORTED []", done.stderr[-2000:]
