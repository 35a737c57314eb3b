#!/usr/bin/env python3
"""Plot time of paper_table1's three plots (table1, path, controls), old against new.

Draws the plots of ``experiments/paper_table1.yaml`` from ONE stored result (its output
folder, read back with ``--resume``: nothing runs), in one process, ``--repeat`` times
each, and prints the median wall and CPU time [s] of each plot and of the three
together (the CPU time is the figure to read on a loaded machine):

- ``new``: :data:`orchestrator.results.plots.PLOTS`, as ``gyrobot run`` draws them now;
- ``old``: the plots module of commit ``--baseline`` (default 7fb99c0, main before the
  plotting work), read from git and imported under another name (it uses the figure
  helpers' old names, which are kept); skipped when git or the commit is not there;
- with the controls plot, ``matplotlib alone``: the same layout of panels drawn by
  matplotlib without gyrobot's plotting code (:func:`bare_figure`): what matplotlib
  itself costs for such a figure.

Each repetition writes into a fresh temporary folder. The first drawing of each path is a
warm-up (imports, font cache) and is not counted (none with ``--no-warm-up``).

Usage::

    gyrobot run experiments/paper_table1.yaml --out /tmp/plot_runs/table1 --overwrite
    python benchmarks/bench_plots.py /tmp/plot_runs/table1 [--repeat 5] [--baseline 7fb99c0]

(a folder without the stored cases gets them run first; ``--stop 0.05 --only table1
--repeat 1 --no-warm-up``: a quick check of the script, as tests/test_benchmarks_run.py
runs it, not a measurement).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "paper_table1.yaml"
BASELINE = "7fb99c0"


def stored_result(folder: Path, stop: float | None = None):
    """The experiment's result read back from ``folder``; the cases not stored there (with
    this configuration) are run into it first, without plots, and said so."""
    from orchestrator.sweep.cases import load_experiment
    from orchestrator.sweep.runner import run_experiment

    exp = load_experiment(EXPERIMENT, overrides={} if stop is None else
                          {"simulation.stop": stop})
    res = run_experiment(exp, out_dir=folder, plots=False, resume=True)
    if res.ran:
        print(f"({len(res.ran)} case(s) were not stored in {folder}: ran them now)")
    return res


def old_plots(commit: str):
    """``PLOTS`` of the plots module at ``commit`` (None when git cannot give it)."""
    try:
        src = subprocess.run(["git", "-C", str(ROOT), "show",
                              f"{commit}:orchestrator/results/plots.py"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    path = Path(tempfile.mkdtemp()) / f"plots_{commit}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(f"plots_{commit}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.PLOTS


def time_plots(plots, res, names, repeat: int, warm_up: bool = True) -> tuple[dict, dict]:
    """Median wall and CPU time [s] of each plot of ``names`` over ``repeat`` drawings
    (after one drawing not counted, unless not ``warm_up``)."""
    out, cpu = {}, {}
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            if warm_up:
                plots[name](res, Path(tmp) / "warm-up")
        times, cpus = [], []
        for i in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                t, c = time.perf_counter(), time.process_time()
                plots[name](res, Path(tmp) / str(i))
                times.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
        out[name], cpu[name] = statistics.median(times), statistics.median(cpus)
    return out, cpu


def bare_figure(rows: int, cols: int, repeat: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of matplotlib drawing the controls plot's layout
    without gyrobot's plotting code: ``rows x cols`` panels of
    :data:`~orchestrator.results.plots.CONTROLS_LAYOUT` (``figure.panel_figure``), each
    with two lines of two points per pixel column (as many as the plot's envelope
    draws), a title, a y label, the plot's tick intervals, a grid and small tick labels,
    one legend and a title for the figure, saved as a PNG at gyrobot's DPI into memory;
    no robust limits, notes, singular marks, units: what matplotlib costs for such a
    figure (one drawing first, not counted)."""
    import io

    import numpy as np
    from matplotlib.lines import Line2D

    from orchestrator.results.figure import DPI, panel_figure, pixels, ticks
    from orchestrator.results.plots import CONTROLS_LAYOUT

    def draw():
        fig, axes = panel_figure(rows, cols, **CONTROLS_LAYOUT)
        t = np.linspace(0.0, 10.0, 2 * pixels(axes[0]))
        for ax in axes:
            ax.plot(t, np.sin(t), color="C0", lw=0.9)
            ax.plot(t, np.cos(t), color="k", ls="--", lw=0.9)
            ax.set_title("fl_circle: v_cmd", fontsize=8)
            ax.set_ylabel("v_cmd [m/s]", fontsize=8)
            ax.tick_params(labelsize=7)
            ticks(ax)  # the plot's tick intervals (figure.TICK_BINS)
            ax.grid(alpha=0.3)
        fig.legend(handles=[Line2D([], [], color="C0"), Line2D([], [], color="k", ls="--")],
                   labels=["recorded signal", "feed-forward"], loc="upper right",
                   ncol=2, fontsize=8, frameon=False)
        fig.suptitle("control signals", x=0.01, ha="left", y=0.995, va="top", fontsize=10)
        fig.savefig(io.BytesIO(), format="png", dpi=DPI)

    draw()
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        draw()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="paper_table1's output folder")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", default=BASELINE, help="commit of the old plots")
    ap.add_argument("--stop", type=float, default=None,
                    help="a shorter horizon [s] (a quick check; default the experiment's)")
    ap.add_argument("--only", action="append", metavar="PLOT",
                    help="time only this plot (repeatable; a quick check) [default: all three]")
    ap.add_argument("--no-warm-up", dest="warm_up", action="store_false",
                    help="no warm-up drawing (a quick check of the script, not a measurement)")
    args = ap.parse_args(argv)
    from orchestrator.results.plots import PLOTS

    res = stored_result(args.folder, args.stop)
    names = [n for n in res.experiment.plots if not args.only or n in args.only]
    rows = {"new": time_plots(PLOTS, res, names, args.repeat, args.warm_up)}
    old = old_plots(args.baseline)
    if old is not None:
        rows[f"old ({args.baseline})"] = time_plots(old, res, names, args.repeat,
                                                    args.warm_up)
    else:
        print(f"(the plots of {args.baseline} are not reachable: git show failed)")
    print(f"paper_table1 plots, median of {args.repeat} [s] (load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs):")
    print(f"{'':20}" + "".join(f"{n:>10}" for n in [*names, "total"]))
    for label, (wall, cpu) in rows.items():
        for kind, t in (("wall", wall), ("cpu", cpu)):
            print(f"{label + ' ' + kind:20}" + "".join(f"{t[n]:10.3f}" for n in names)
                  + f"{sum(t.values()):10.3f}")
    if "controls" in names:
        n = len(res.runs)
        wall, cpu = bare_figure(n, 2, args.repeat)
        print(f"matplotlib alone, {n} x 2 panels like controls: wall {wall:.3f} s, "
              f"cpu {cpu:.3f} s (median of {args.repeat})")
    if len(rows) == 2:
        (new, new_cpu), (base, base_cpu) = ((sum(w.values()), sum(c.values()))
                                            for w, c in rows.values())
        print(f"old / new: {base / new:.1f}x wall, {base_cpu / new_cpu:.1f}x cpu")
    return 0


if __name__ == "__main__":
    sys.exit(main())
