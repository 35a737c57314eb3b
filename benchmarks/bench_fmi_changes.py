#!/usr/bin/env python3
"""Per-step CPU time of the 4-FMU loop and of the monolithic loop at several commits,
in alternating rounds (issue 19: each change's share of the step).

For each git revision given, its ``fmus/``, ``benchmarks/`` and ``experiments/`` are exported (``git
archive``) to a scratch folder and its four FMUs built there from them; then, round after
round (the order of the revisions rotated each round), one process per revision runs
experiments/closed_loop_circle.yaml (fl, circle, 10 000 steps of 1e-3 s) with the master's
compiled loop on that revision's FMUs, then that revision's
``benchmarks/monolithic_loop.py``, alternately ``--pairs`` times each, and reports the CPU
time per step (``time.process_time``, initialisation excluded) of each; the last
revision's process also measures the floor, ``bench_master.bench_accessor_floor`` (the
loop's FMI calls on do-nothing pythonfmu FMUs), in CPU time by the difference of a long
and a 10-step run. The medians over all rounds and pairs are printed with the load
average before and after. Usage::

    python benchmarks/bench_fmi_changes.py REV [REV ...] [--rounds 5] [--pairs 2]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMPONENTS = ("reference", "gyroscope", "robot", "controller")

#: run in a child process whose ``fmus`` and ``benchmarks`` are one revision's
CHILD = r"""
import json, sys, time, types
sys.path.insert(0, sys.argv[1])
import fmus
assert fmus.__file__.startswith(sys.argv[1].rsplit("/", 1)[0]), fmus.__file__
import bench_master
import monolithic_loop as ml
from orchestrator.cosim.execution import initialised
from orchestrator.cosim.loop import run_loop

stop, pairs = float(sys.argv[2]), int(sys.argv[3])
system = bench_master.load(stop)
ml.time = types.SimpleNamespace(perf_counter=time.process_time)  # its loop in CPU time
cosim, mono = [], []
for _ in range(pairs):
    with initialised(system) as p:
        t = time.process_time()
        assert run_loop(p) == "native"
        cosim.append((time.process_time() - t) / system.n_steps * 1e6)
    mono.append(ml.run(ml.EXAMPLE, stop)[1] / system.n_steps * 1e6)
floor = []
if sys.argv[4] == "1":  # the floor: the same calls on do-nothing FMUs, CPU time by difference
    for _ in range(pairs):  # of a long and a 10-step run (the null FMU's build cancels)
        cpu = []
        for s in (stop, 0.01):
            t = time.process_time()
            bench_master.bench_accessor_floor(s)
            cpu.append(time.process_time() - t)
        floor.append((cpu[0] - cpu[1]) / (system.n_steps - 10) * 1e6)
print(json.dumps({"cosim": cosim, "mono": mono, "floor": floor}))
"""


def export(rev, scratch):
    """``rev``'s fmus/ and benchmarks/ under ``scratch``/<sha>, its FMUs built there;
    returns (sha, folder)."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.strip()
    folder = Path(scratch) / sha
    if not (folder / "fmus").is_dir():
        tar = subprocess.run(["git", "archive", sha, "fmus", "benchmarks", "experiments"], cwd=ROOT,
                             check=True, capture_output=True).stdout
        with tarfile.open(fileobj=io.BytesIO(tar)) as t:
            t.extractall(folder, filter="data")
    subprocess.run([sys.executable, "-c",
                    "from fmus.builder.build import fmu_path\n"
                    f"for n in {COMPONENTS!r}: fmu_path(n)"],
                   env=_env(folder), check=True, cwd=folder)
    return sha, folder


def _env(folder):
    """The revision's packages first (the child runs in ``folder``: not this checkout's)."""
    return {**os.environ, "PYTHONPATH": str(folder), "GYROBOT_FMU_DIR": str(folder / "build")}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("revs", nargs="+")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--pairs", type=int, default=2, help="cosim/mono pairs per process")
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--scratch", default=os.path.join(tempfile.gettempdir(),
                                                     "gyrobot_bench_revs"))
    args = ap.parse_args(argv)
    versions = [export(rev, args.scratch) for rev in args.revs]
    load0 = os.getloadavg()
    got = {sha: {"cosim": [], "mono": [], "floor": []} for sha, _ in versions}
    for r in range(args.rounds):
        for sha, folder in versions[r % len(versions):] + versions[:r % len(versions)]:
            out = subprocess.run([sys.executable, "-c", CHILD, str(folder / "benchmarks"),
                                  str(args.stop), str(args.pairs),
                                  "1" if sha == versions[-1][0] else "0"], env=_env(folder),
                                 check=True, capture_output=True, text=True, cwd=folder)
            for key, values in json.loads(out.stdout.splitlines()[-1]).items():
                got[sha][key].extend(values)
    load1 = os.getloadavg()
    print(f"closed_loop_circle.yaml, {args.stop:g} s / 1e-3 s, CPU us/step, medians of "
          f"{args.rounds} rounds x {args.pairs} pairs; load average before "
          f"{load0[0]:.2f} / after {load1[0]:.2f}")
    for rev, (sha, _) in zip(args.revs, versions, strict=True):
        c, m = statistics.median(got[sha]["cosim"]), statistics.median(got[sha]["mono"])
        spread = f"{min(got[sha]['cosim']):.2f}-{max(got[sha]['cosim']):.2f}"
        print(f"  {rev:<12} {sha}: FMU loop {c:7.2f} (range {spread}), monolithic "
              f"{m:7.2f}, ratio {c / m:5.2f} x")
    sha = versions[-1][0]
    f, c = statistics.median(got[sha]["floor"]), statistics.median(got[sha]["cosim"])
    m = statistics.median(got[sha]["mono"])
    print(f"  floor (the same calls on benchmarks/null_fmu's do-nothing FMUs, compiled loop, "
          f"empty doSteps): {f:.2f} us/step; best possible ratio (monolithic + floor) / "
          f"monolithic {(m + f) / m:.2f} x; FMU loop - monolithic = {c - m:.2f} us/step = "
          f"{(c - m) / f:.2f} x the floor")


if __name__ == "__main__":
    main()
