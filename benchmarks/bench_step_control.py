#!/usr/bin/env python3
"""Work-precision of the fixed and the variable communication step on the paper's loop.

experiments/closed_loop_circle.yaml (law fl, poles -100, kinematic robot, 4 FMUs,
Gauss-Seidel) started 0.1 m and 0.1 rad off the circle (x = 1.1 m, y = 0, theta =
pi/2 - 0.1), over ``--stop`` seconds. Error: the largest pose error (x, y [m], theta
[rad]) on the 0.01 s grid against the monolithic closed loop of tests/monolithic.py
(scipy DOP853, rtol 1e-11, atol 1e-12; no code shared with the FMUs). Cost: the wall time
of ``run_system`` (initialisation and loop; FMU loading excluded: the FMUs are built
first), best of ``--repeat``.

- fixed step: h in ``--steps``, the compiled loop (the default for such a system);
- variable step: ``simulation.step_control`` with ``output: grid`` (rows on the same
  0.01 s grid), ``tolerance`` in ``--tolerances``, the reference loop (step doubling with
  rollback; the only loop it runs in).

Prints one line per run and writes ``--plot`` (error against wall time, log-log) and
``--csv``. Usage::

    python benchmarks/bench_step_control.py [--stop 2] [--repeat 1] [--plot FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))  # tests.monolithic: the independent reference

from fmus.builder.build import fmu_path  # noqa: E402
from orchestrator import load_system, run_system  # noqa: E402
from tests.monolithic import fl_circle  # noqa: E402

EXAMPLE = REPO / "experiments" / "closed_loop_circle.yaml"
X0, Y0, TH0 = 1.1, 0.0, math.pi / 2 - 0.1  # 0.1 m, 0.1 rad off the circle's start
POLE = -100.0  # both poles, as in the example (the paper's)
ROW = 0.01  # [s] the grid the error is taken on


def config(stop: float, h: float, tolerance: float | None) -> dict:
    cfg = yaml.safe_load(EXAMPLE.read_text())
    for comp in cfg["components"].values():
        comp["fmu"] = str(fmu_path(comp["fmu"]))
    cfg["components"]["robot"]["parameters"].update(x_start=X0, y_start=Y0, theta_start=TH0)
    assert cfg["components"]["controller"]["parameters"]["pole1"] == POLE
    cfg["simulation"].update(stop=stop, step=h)
    if tolerance is not None:
        cfg["simulation"]["step_control"] = {"tolerance": tolerance, "output": "grid"}
    cfg["record"] = {"variables": ["robot.x", "robot.y", "robot.theta"], "interval": ROW}
    return cfg


def measure(stop, h, tolerance, reference, repeat):
    """(best wall time [s], pose error, steps, loop) of one configuration."""
    system = load_system(config(stop, h, tolerance))
    best, res = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = run_system(system)
        best = min(best, time.perf_counter() - t0)
        assert res.ok, res.message
    t = res.columns["time"]
    assert np.allclose(t, np.arange(len(t)) * ROW, atol=1e-9), "rows off the 0.01 s grid"
    pose = np.stack([res.columns[f"robot.{v}"] for v in ("x", "y", "theta")])
    err = float(np.abs(pose - reference[:, : len(t)]).max())
    st = res.metadata.get("step_control")
    steps = st["accepted"] if st else res.metadata["n_steps"]
    return best, err, steps, res.metadata["loop"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--steps", type=float, nargs="+",
                    default=[5e-3 / 2**i for i in range(7)])  # divide the 0.01 s rows
    ap.add_argument("--tolerances", type=float, nargs="+",
                    default=[1e-1, 3e-2, 1e-2, 3e-3, 1e-3])
    ap.add_argument("--plot", type=Path, default=None)
    ap.add_argument("--csv", type=Path, default=None)
    args = ap.parse_args(argv)
    for name in ("reference", "gyroscope", "robot", "controller"):
        fmu_path(name)  # built before any timing
    grid = np.arange(round(args.stop / ROW) + 1) * ROW
    ref, _, _ = fl_circle(POLE, X0, Y0, TH0, 1.0, args.stop, grid)
    ref = ref[:3]
    rows = []
    runs = [("fixed", h, h, None) for h in args.steps]
    runs += [("variable", tol, 1e-3, tol) for tol in args.tolerances]
    for kind, value, h, tol in runs:
        rows.append((kind, value, *measure(args.stop, h, tol, ref, args.repeat)))
        _, _, wall, err, steps, loop = rows[-1]
        what = f"h={value:<9g}" if tol is None else f"tol={value:<7g}"
        print(f"{kind:8s} {what} wall {wall:8.3f} s  error {err:.3e}  steps {steps:7d}  "
              f"({loop} loop)", flush=True)
    if args.csv:
        lines = ["kind,parameter,wall_s,pose_error,steps,loop"]
        lines += [",".join(str(v) for v in r) for r in rows]
        args.csv.write_text("\n".join(lines) + "\n")
    if args.plot:
        plot(rows, args)


def plot(rows, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for kind, marker, label in (("fixed", "o-", "fixed step h (compiled loop)"),
                                ("variable", "s-", "variable step, tolerance (step "
                                                   "doubling, reference loop)")):
        sel = [r for r in rows if r[0] == kind]
        ax.loglog([r[2] for r in sel], [r[3] for r in sel], marker, label=label)
        for r in sel:
            ax.annotate(f"{r[1]:g}", (r[2], r[3]), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
    ax.set_xlabel("wall time of the run [s]")
    ax.set_ylabel("max pose error vs monolithic DOP853 [m, rad]")
    ax.set_title(f"fl law, poles {POLE:g}, 0.1 m / 0.1 rad start error, {args.stop:g} s",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)


if __name__ == "__main__":
    main()
