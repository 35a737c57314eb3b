#!/usr/bin/env python3
"""Where the Table 1 main job's time goes, process by process, and the floor it sets.

Runs ``gyrobot run experiments/paper_table1.yaml -q`` (as ``bench_startup.py``'s ``table1``
job: a fresh process from a temporary folder, the bytecode cache on) with the tracer of
``benchmarks/phases/`` on ``PYTHONPATH``: every process of the run (the ``gyrobot``
process, the pool's workers, each case's supervised child, each plot's child) logs the
entry and exit of a few functions with its wall and CPU clocks. From that log, per run:

- ``start``: from the interpreter's start (the tracer's import, before gyrobot's) to the
  first case's start [s wall];
- ``cases``: from the first case's start to the last case's end [s wall], with the CPU
  of the six stepping loops (``loop.run_loop`` in the case children), of the rest of the
  case children (loading, instantiating, initialising, sending the rows) and of the
  ``gyrobot`` process meanwhile (receiving and storing each case, the plots' imports);
- ``plots``: from the first plot's start to the last plot's end [s wall], with the CPU of
  each plot's drawing;
- ``total`` [s wall].

Then the **floor** of the job on this machine with its stepping and its plots as they
are: ``start + (loops CPU) / cores + (plots CPU) / cores``: what the job would take if
everything else (the per-case set-up, storing, the summary, the exit) cost nothing and the
cores were shared perfectly. Medians of ``--repeat`` runs (one warm-up run first, not
counted).

Usage::

    python benchmarks/bench_phases.py [--repeat 3] [--gyrobot .venv/bin/gyrobot]

(``--stop 0.05 --repeat 1 --no-warm-up``: a quick check of the script, as
tests/test_benchmarks_run.py runs it, not a measurement.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_startup import ENV, ROOT  # noqa: E402

TRACER = Path(__file__).resolve().parent / "phases"
EXPERIMENT = ROOT / "experiments" / "paper_table1.yaml"


def traced_run(exe: str, out: Path, stop: float | None = None) -> list[tuple]:
    """The events ``(wall, cpu, pid, event)`` of one traced run of the main job."""
    log = out.parent / f"{out.name}.phases"
    log.unlink(missing_ok=True)
    env = {**ENV, "GYROBOT_PHASES": str(log),
           "PYTHONPATH": os.pathsep.join(p for p in (str(TRACER), ENV.get("PYTHONPATH"))
                                         if p)}
    args = [exe, "run", str(EXPERIMENT), "--out", str(out), "--overwrite", "-q"]
    if stop is not None:
        args += ["--set", f"simulation.stop={stop}"]
    done = subprocess.run(args, capture_output=True, text=True, cwd=out.parent, env=env)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n"
                         f"{done.stderr[-2000:]}")
    events = []
    for line in log.read_text().splitlines():
        wall, cpu, pid, event = line.split(" ", 3)
        events.append((float(wall), float(cpu), int(pid), event))
    return events


def spans(events, name: str) -> list[tuple[float, float, float, int, float, str]]:
    """``(start, end, cpu, pid, process cpu at the end, argument)`` of each call of
    ``name`` (``module.function``), paired per process in order."""
    open_, out = defaultdict(list), []
    for wall, cpu, pid, event in events:
        kind, fn, arg = (event.split(" ", 2) + ["", ""])[:3]  # "start", "exit": no fn
        if fn != name:
            continue
        if kind == ">":
            open_[pid].append((wall, cpu))
        elif kind == "<" and open_[pid]:
            w0, c0 = open_[pid].pop()
            out.append((w0, wall, cpu - c0, pid, cpu, arg))
    return out


def phases(events) -> dict[str, float]:
    """The figures of one run (see the module docstring)."""
    t0 = events[0][0]
    main_pid = events[0][2]
    cases = spans(events, "runner.run_case")
    systems = spans(events, "execution.run_system")
    loops = spans(events, "loop.run_loop")
    plots = spans(events, "runner.draw_plot")
    first, last = min(s[0] for s in cases), max(s[1] for s in cases)
    pending = [s for s in spans(events, "runner._run_pending") if s[3] == main_pid]
    loop_cpu = sum(s[2] for s in loops)
    # a case child's CPU clock starts at its fork: its CPU until run_system returned
    child_cpu = sum(s[4] for s in systems) - loop_cpu
    out = {
        "start": first - t0,
        "cases": last - first,
        "loops cpu": loop_cpu,
        "case children's other cpu": child_cpu,
        "gyrobot process cpu meanwhile": sum(s[2] for s in pending),
        "plots": (max(s[1] for s in plots) - min(s[0] for s in plots)) if plots else 0.0,
        "plots cpu": sum(s[2] for s in plots),
        "total": max(w for w, *_ in events) - t0,
        "gyrobot process cpu": max(cpu for wall, cpu, pid, e in events if pid == main_pid),
    }
    for s in plots:
        out[f"  plot {s[5]} cpu"] = s[2]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--gyrobot", default=str(ROOT / ".venv" / "bin" / "gyrobot"))
    ap.add_argument("--stop", type=float, default=None,
                    help="a shorter horizon [s] (a quick check; default the experiment's)")
    ap.add_argument("--no-warm-up", dest="warm_up", action="store_false",
                    help="no warm-up run (a quick check of the script, not a measurement)")
    args = ap.parse_args(argv)
    exe = str(Path(args.gyrobot).absolute())
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {os.cpu_count()} CPUs ({cores} usable), load average "
          f"{os.getloadavg()[0]:.2f} at start")
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "paper_table1"
        if args.warm_up:
            traced_run(exe, out, args.stop)
        for _ in range(args.repeat):
            runs.append(phases(traced_run(exe, out, args.stop)))
    keys = [k for k in runs[0] if all(k in r for r in runs)]
    med = {k: statistics.median(r[k] for r in runs) for k in keys}
    unit = {k: "s cpu" if "cpu" in k else "s wall" for k in keys}
    print(f"paper_table1, median of {args.repeat} traced run(s):")
    for k in keys:
        print(f"  {k:34s} {med[k]:7.2f} {unit[k]}")
    floor = med["start"] + med["loops cpu"] / cores + med["plots cpu"] / cores
    print(f"  {'floor: start + (loops + plots cpu) / ' + str(cores) + ' cores':34s} "
          f"{floor:7.2f} s wall (the job with nothing but its stepping and its plots)")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
