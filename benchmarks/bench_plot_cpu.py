#!/usr/bin/env python3
"""The CPU time of an experiment's plots, by group, each group drawn in a fresh process.

From an experiment's stored result (``gyrobot run EXPERIMENT --out DIR`` first), each
group of plots is drawn in a fresh process (matplotlib's import counted), ``--repeat``
times, alternating; the median CPU time (user + system, :func:`time.process_time`) of
each group is printed. ``gyrobot run`` draws an experiment's plots at once, each in a
child forked from it once matplotlib is imported (``orchestrator.sweep.drawing``): on two
free cores the plot phase takes about the largest plot's CPU time, or half their sum if
that is more, instead of their sum. CPU times, unlike wall times, stay comparable on a
loaded machine.

Usage::

    gyrobot run experiments/paper_table1.yaml --out /tmp/t1 --overwrite -q
    python benchmarks/bench_plot_cpu.py experiments/paper_table1.yaml /tmp/t1 \\
        --group table1,path,controls --group controls --group table1,path [--repeat 3]
        [--set KEY=VALUE ...: those the result was run with]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

#: the code each fresh process runs: ``argv``: experiment, folder, plot names, output
#: folder, the overrides the result was run with (JSON)
CHILD = r"""
import json, sys, time
from pathlib import Path
t = time.process_time()
from orchestrator.sweep.cases import load_experiment
from orchestrator.sweep.runner import _result, draw_plot
from orchestrator.sweep.store import ResultStore, fingerprint
exp = load_experiment(sys.argv[1], overrides=json.loads(sys.argv[5]))
out = Path(sys.argv[2])
prints = {c.id: fingerprint(c, exp.metrics) for c in exp.cases}
rows = ResultStore(out, "parquet").finished(prints, keep=exp.excluded)  # read only
if not rows:  # nothing to draw from: a figure of drawing nothing would be printed
    sys.exit(f"no finished case of {sys.argv[1]} in {out} (with the overrides "
             f"{sys.argv[5]}): run it there first, with the same --set values")
res = _result(exp, rows, out, {}, [], [], list(rows), "bench", "bench")
setup = time.process_time() - t
t = time.process_time()
files = [p for name in sys.argv[3].split(",") for p in draw_plot(name, res, sys.argv[4])]
print(json.dumps({"setup": setup, "plots": time.process_time() - t, "files": len(files)}))
"""


def draw(experiment: str, folder: str, names: str, overrides: dict) -> dict:
    """``{"setup", "plots", "files"}`` of one fresh process drawing ``names``."""
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run([sys.executable, "-c", CHILD, experiment, folder, names, tmp,
                               json.dumps(overrides)],
                              capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"drawing {names} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("experiment")
    parser.add_argument("folder", help="the experiment's stored result (gyrobot run --out)")
    parser.add_argument("--group", action="append", metavar="NAME,NAME",
                        help="plots drawn by one process (repeatable) [default: all of the "
                             "experiment's plots in one process]")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="an override the result was run with (gyrobot run --set; a "
                             "YAML value); without them the cases are not found finished")
    args = parser.parse_args(argv)
    import yaml

    overrides = {k: yaml.safe_load(v) for k, _, v in (s.partition("=") for s in args.set)}
    groups = args.group or [",".join(_plots(args.experiment))]
    print(f"load average {os.getloadavg()[0]:.2f} at start")
    cpu = {g: [] for g in groups}
    files = {}
    for _ in range(args.repeat):
        for g in groups:
            got = draw(args.experiment, args.folder, g, overrides)
            cpu[g].append(got["plots"])
            files[g] = got["files"]
    for g, runs in cpu.items():
        print(f"{g:30s} cpu {statistics.median(runs):6.2f} s  (min {min(runs):.2f}, "
              f"max {max(runs):.2f}; {files[g]} file(s); {args.repeat} runs, median; "
              f"matplotlib's import included)")
    print(f"load average {os.getloadavg()[0]:.2f} at end")


def _plots(experiment: str) -> list[str]:
    from orchestrator.sweep.cases import load_experiment

    return list(load_experiment(experiment).plots)


if __name__ == "__main__":
    main()
