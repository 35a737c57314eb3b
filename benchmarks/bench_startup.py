#!/usr/bin/env python3
"""What a user waits for: whole ``gyrobot`` processes, wall and CPU time, median of runs.

Two jobs, each a fresh process as a user starts it (imports, loading, validation,
stepping, writing, plots):

- ``1-step run``: ``gyrobot run experiments/closed_loop_circle.yaml`` cut to one step
  (``--set simulation.stop=0.001 --set record.interval=0.001``): the fixed cost of a run;
- ``table1``: the README's main job, ``gyrobot run experiments/paper_table1.yaml``
  (FMUs already built; one warm-up run first, not counted, builds them if needed);
- ``simulate-file``: ``gyrobot simulate Controller.fmu --stop 0.001`` of a copy of the
  controller FMU given by its path, as a user's own FMU (validated with fmpy, 44
  variables of structured names; the warm-up run stores the validation in the
  temporary cache folder the runs share, ``$GYROBOT_CACHE_DIR``).

Each job runs ``--repeat`` times per ``gyrobot`` executable, from a temporary folder (from
a checkout's folder, an older gyrobot's workers could import that checkout's code); the
median wall time and the
median CPU time (user + system) are printed: ``cpu``, of the process and the children it
waited for (not the forkserver of a sweep's pool, nor its workers), and ``tree cpu``, of
the whole process tree (this script makes itself the subreaper of the descendants a
process leaves behind, and waits for them); and ``report shown``, when the first line
reached stdout (the process runs as a user runs it, without ``-q``: its report, the
table, which gyrobot prints before it draws the plots). With
several ``--gyrobot LABEL=PATH`` (e.g. the executable of a checkout of an earlier commit),
the runs alternate between them in one sitting and each is given as a ratio to the first.

The processes run with Python's default bytecode cache: ``PYTHONDONTWRITEBYTECODE``
(which this project's sandbox sets, and a user's machine does not) is removed from their
environment, so after the warm-up run each imports gyrobot's compiled ``.pyc`` files as a
user's second run does, instead of compiling every module again (about 0.1 s a run).

Usage::

    python benchmarks/bench_startup.py [--repeat 5] [--job 1-step|table1 ...]
        [--gyrobot now=.venv/bin/gyrobot --gyrobot base=/path/to/other/.venv/bin/gyrobot]
        [--no-warm-up]

(``--no-warm-up``: no warm-up run, the first timed run pays the builds and the caches; a
quick check of the script, as tests/test_benchmarks_run.py runs it, not a measurement.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: each job's arguments, with ``{experiments}`` the experiments folder of the gyrobot run
JOBS = {
    "1-step": ["run", "{experiments}/closed_loop_circle.yaml",
               "--set", "simulation.stop=0.001", "--set", "record.interval=0.001"],
    "table1": ["run", "{experiments}/paper_table1.yaml"],
    "simulate-file": ["simulate", "{fmu}", "--stop", "0.001"],
}


def job_args(exe: str, job: str, fmu: str | None = None) -> list[str]:
    """The arguments of ``job`` for the executable ``exe``: the experiments of the checkout
    it belongs to (``<checkout>/.venv/bin/gyrobot``), so that an older gyrobot runs its own
    experiment files; else this checkout's; ``{fmu}``: the file ``fmu``."""
    own = Path(exe).absolute().parents[2] / "experiments"
    folder = own if own.is_dir() else ROOT / "experiments"
    return [a.replace("{experiments}", str(folder)).replace("{fmu}", str(fmu))
            for a in JOBS[job]]


def user_fmu(folder: Path) -> Path:
    """A copy in ``folder`` of this checkout's controller FMU (built if needed): an FMU
    file given by its path, as a user's own FMU is, which gyrobot validates with fmpy
    (44 variables of the ``structured`` naming convention: about 0.3 s of fmpy's
    validation), not a built-in component (validated when built)."""
    import shutil

    from fmus.builder.build import fmu_path

    return Path(shutil.copy(fmu_path("controller"), folder / "Controller.fmu"))


#: the environment of the timed processes: this one's, with Python's bytecode cache on
#: (:func:`main` moves gyrobot's cache folder to a temporary one)
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def become_subreaper() -> bool:
    """Make this process the reaper of its orphaned descendants (Linux
    ``PR_SET_CHILD_SUBREAPER``), so that the CPU time of a ``gyrobot`` process's pool (the
    forkserver, which outlives the process by a moment, and the workers it reaped) is
    counted in ours once :func:`reap_orphans` waits for them. False where it cannot."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def reap_orphans(timeout: float = 10.0) -> None:
    """Wait for the descendants left to this process (see :func:`become_subreaper`), at
    most ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            time.sleep(0.01)


def _cpu(t) -> float:
    return t.children_user + t.children_system


def run_once(exe: str, args: list[str], out: Path,
             env: dict | None = None) -> tuple[float, float, float, float]:
    """``(wall, cpu, tree cpu, shown)`` [s] of one ``exe args --out out --overwrite``
    process, run as a user runs it (not ``-q``): its CPU time with that of the children it
    waited for, the CPU time of its whole tree (with the sweep's forkserver and workers,
    when this process is a subreaper), and ``shown``, when its first line reached stdout
    (the run's report: a gyrobot that prints it before drawing the plots shows it before
    it ends). ``env``: the process's environment (default :data:`ENV`); a ``simulate``
    job writes ``out/result.parquet``."""
    before = os.times()
    t = time.perf_counter()
    target = out / "result.parquet" if args[0] == "simulate" else out  # a file, there
    proc = subprocess.Popen([exe, *args, "--out", str(target), "--overwrite"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=out.parent, env=ENV if env is None else env)  # not a checkout
    errors = []  # the progress bar and the phase lines, read meanwhile (never blocks it)
    drain = threading.Thread(target=lambda: errors.append(proc.stderr.read()))
    drain.start()
    proc.stdout.readline()
    shown = time.perf_counter() - t
    proc.stdout.read()
    proc.wait()
    drain.join()
    wall = time.perf_counter() - t
    after = os.times()
    reap_orphans()
    tree = os.times()
    if proc.returncode != 0:
        raise SystemExit(f"{exe} {' '.join(args)} failed ({proc.returncode}):\n"
                         f"{errors[0][-2000:]}")
    return wall, _cpu(after) - _cpu(before), _cpu(tree) - _cpu(before), shown


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--job", action="append", choices=sorted(JOBS))
    parser.add_argument("--gyrobot", action="append", metavar="LABEL=PATH",
                        help="an executable to time (repeatable; the first is the baseline "
                             "of the ratios) [default: this checkout's .venv/bin/gyrobot]")
    parser.add_argument("--no-warm-up", dest="warm_up", action="store_false",
                        help="no warm-up run (a quick check of the script, not a measurement)")
    args = parser.parse_args(argv)
    exes = dict(g.split("=", 1) for g in (args.gyrobot or
                                         [f"now={ROOT / '.venv' / 'bin' / 'gyrobot'}"]))
    exes = {label: str(Path(exe).absolute()) for label, exe in exes.items()}  # cwd: a temp
    jobs = args.job or list(JOBS)
    reaper = become_subreaper()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"tree cpu: {'the whole process tree' if reaper else 'not available'}")
    with tempfile.TemporaryDirectory() as tmp:
        # fmpy's validation results of this sitting only (the warm-up run stores them)
        env = {**ENV, "GYROBOT_CACHE_DIR": str(Path(tmp) / "cache")}
        fmu = user_fmu(Path(tmp)) if "simulate-file" in jobs else None
        for job in jobs:
            times = {label: [] for label in exes}
            if args.warm_up:  # builds, caches, page cache
                for label, exe in exes.items():
                    run_once(exe, job_args(exe, job, fmu), Path(tmp) / label, env)
            for _ in range(args.repeat):
                for label, exe in exes.items():
                    times[label].append(run_once(exe, job_args(exe, job, fmu),
                                                 Path(tmp) / label, env))
            first = None
            for label, runs in times.items():
                wall, cpu, tree, shown = (statistics.median(r[k] for r in runs)
                                          for k in range(4))
                first = first or (wall, cpu, tree, shown)
                print(f"{job:8s} {label:10s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  "
                      f"tree cpu {tree:6.2f} s  report shown {shown:6.2f} s  "
                      f"(x{wall / first[0]:.2f} wall, x{cpu / first[1]:.2f} cpu, "
                      f"x{tree / first[2]:.2f} tree cpu, x{shown / first[3]:.2f} shown; "
                      f"{args.repeat} runs, median)")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
