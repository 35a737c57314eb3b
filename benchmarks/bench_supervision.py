#!/usr/bin/env python3
"""What supervision costs the user: whole ``gyrobot run`` processes with every run in a
supervised child (the default) against ``--in-process`` (the FMUs stepped in the process
itself, or in the sweep's worker), alternating in one sitting.

Jobs (fresh processes, FMUs built by a warm-up run of each variant that is not counted):

- ``table1``: ``gyrobot run experiments/paper_table1.yaml --overwrite -q`` (six cases of
  10 s at 1e-3 s; the README's main job);
- ``1-step``: ``experiments/closed_loop_circle.yaml`` cut to one step (the fixed cost).

For each job and variant the median wall time, the median CPU time (user + system of
the process and the children it waited for) and the median tree CPU time (the whole
process tree: a sweep's forkserver and workers and their supervised children too; as
``bench_startup.py`` counts it) of ``--repeat`` runs are printed, with the ratios
supervised / in-process. The machine's load average is printed at the start and the end:
the figures are relative (the two variants alternate under the same load).

Usage::

    python benchmarks/bench_supervision.py [--repeat 5] [--job table1|1-step ...] [--no-warm-up]

(``--no-warm-up``: no warm-up runs, the first timed runs pay the builds and the caches; a
quick check of the script, as tests/test_benchmarks_run.py runs it, not a measurement.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_startup import become_subreaper, run_once  # noqa: E402 - the same timing

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / ".venv" / "bin" / "gyrobot"
JOBS = {
    "table1": ["run", str(ROOT / "experiments" / "paper_table1.yaml")],
    "1-step": ["run", str(ROOT / "experiments" / "closed_loop_circle.yaml"),
               "--set", "simulation.stop=0.001", "--set", "record.interval=0.001"],
}
#: the two variants: the command-line switch that selects each
VARIANTS = {"supervised": [], "in-process": ["--in-process"]}
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--job", action="append", choices=sorted(JOBS))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="passed to every run (e.g. simulation.stop=0.2 for a short "
                             "check of the script)")
    parser.add_argument("--no-warm-up", dest="warm_up", action="store_false",
                        help="no warm-up runs (a quick check of the script, not a measurement)")
    args = parser.parse_args(argv)
    extra = [a for s in args.set for a in ("--set", s)]
    reaper = become_subreaper()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"tree cpu: {'the whole process tree' if reaper else 'not available'}")
    with tempfile.TemporaryDirectory() as tmp:
        for job in args.job or list(JOBS):
            times = {v: [] for v in VARIANTS}
            if args.warm_up:  # builds, caches, page cache
                for v, switch in VARIANTS.items():
                    run_once(str(EXE), [*JOBS[job], *extra, *switch], Path(tmp) / v)
            for _ in range(args.repeat):
                for v, switch in VARIANTS.items():
                    times[v].append(run_once(str(EXE), [*JOBS[job], *extra, *switch],
                                             Path(tmp) / v))
            med = {v: [statistics.median(x[i] for x in r) for i in range(3)]
                   for v, r in times.items()}
            for v, (wall, cpu, tree) in med.items():
                print(f"{job:8s} {v:11s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  tree cpu "
                      f"{tree:6.2f} s  ({args.repeat} runs, median)")
            (ws, cs, ts), (wi, ci, ti) = med["supervised"], med["in-process"]
            print(f"{job:8s} supervised / in-process: x{ws / wi:.3f} wall, x{cs / ci:.3f} cpu, "
                  f"x{ts / ti:.3f} tree cpu")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
