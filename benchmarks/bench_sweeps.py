#!/usr/bin/env python3
"""Sweep throughput of the executors, and gyrobot's master against libcosim per step.

1. Throughput: ``experiments/mass_montecarlo.yaml`` cut to ``--cases`` cases (half per
   law) and a ``--stop`` horizon, run by ``run_experiment`` into a temporary folder
   (every file written, as in real use) on ``serial``, then ``processes`` and ``dask``
   with 1 and 2 workers. Printed per run: the total wall time from creating the
   executor (pool / LocalCluster start-up included) to the last case written, cases/s
   over it, and the *steady* rate: cases/s between the end of the first wave (one case
   per worker: worker start-up and FMU extraction) and the last case. Parallel
   efficiency at 2 workers = steady rate(2) / (2 x steady rate(1)).
2. ``--libcosim``: the closed loop of ``experiments/closed_loop_circle.yaml`` (10 s at
   1e-3 s) exported as SSP (``orchestrator.ssp.export_ssp``) and run by libcosim
   (``experiments/analysis/run_in_libcosim.py``, libcosimpy) against gyrobot's master
   (``run_system``, algorithm ``jacobi-libcosim``: libcosim's scheme, and the default
   Gauss-Seidel), in the same process, best of ``--repeat``; us per step, ratio printed.

Usage::

    python benchmarks/bench_sweeps.py [--cases 40] [--stop 2.0] [--libcosim] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml

from orchestrator.sweep.executors import Executor

ROOT = Path(__file__).resolve().parents[1]
MC = ROOT / "experiments" / "mass_montecarlo.yaml"
LOOP = ROOT / "experiments" / "closed_loop_circle.yaml"


def mc_experiment(cases: int, stop: float):
    from orchestrator import load_experiment

    data = yaml.safe_load(MC.read_text())
    data["system"] = str((MC.parent / data["system"]).resolve())
    data["montecarlo"]["samples"] = max(1, cases // 2)
    data["set"]["simulation.stop"] = stop
    data["plots"] = []
    return load_experiment(data)


class Timed(Executor):
    """Wraps an executor: the time each result arrives."""

    def __init__(self, inner: Executor):
        self.inner, self.times = inner, []

    def map_unordered(self, fn, tasks):
        for item in self.inner.map_unordered(fn, tasks):
            self.times.append(time.perf_counter())
            yield item

    def describe(self):
        return self.inner.describe()

    def close(self):
        self.inner.close()


def throughput(exp, name: str, workers: int) -> dict:
    from orchestrator import run_experiment
    from orchestrator.sweep.executors import make_executor

    with tempfile.TemporaryDirectory(prefix="bench_sweeps_") as out:
        t0 = time.perf_counter()
        ex = Timed(make_executor(name, workers))
        try:
            res = run_experiment(exp, out_dir=out, executor=ex, plots=False)
        finally:
            ex.close()
    assert res.ok, res.summary[res.summary["status"] != "ok"]
    n, t = len(ex.times), ex.times
    steady = (n - workers) / (t[-1] - t[workers - 1]) if n > workers else float("nan")
    return {"executor": name, "workers": workers, "cases": n, "wall": t[-1] - t0,
            "rate": n / (t[-1] - t0), "steady": steady,
            "case_time": float(res.summary["wall_time_s"].mean())}


def bench_throughput(cases: int, stop: float) -> None:
    exp = mc_experiment(cases, stop)
    n_steps = exp.cases[0].system.n_steps
    print(f"sweep: {len(exp.cases)} cases of mass_montecarlo ({n_steps} steps of "
          f"{exp.cases[0].system.h:g} s each), every file written; "
          f"CPUs available: {len(os.sched_getaffinity(0))}, load average before: "
          f"{os.getloadavg()[0]:.2f}")
    rows = [throughput(exp, "serial", 1)]
    for name in ("processes", "dask"):
        for w in (1, 2):
            rows.append(throughput(exp, name, w))
    print(f"  {'executor':<10} {'workers':>7} {'wall [s]':>9} {'cases/s':>8} "
          f"{'steady cases/s':>15} {'case wall [s]':>14}")
    for r in rows:
        print(f"  {r['executor']:<10} {r['workers']:>7} {r['wall']:>9.2f} {r['rate']:>8.2f} "
              f"{r['steady']:>15.2f} {r['case_time']:>14.3f}")
    for name in ("processes", "dask"):
        one, two = [r for r in rows if r["executor"] == name]
        print(f"  parallel efficiency at 2 workers, {name:<9}: steady "
              f"{two['steady'] / (2 * one['steady']):6.1%}, overall "
              f"{two['rate'] / (2 * one['rate']):6.1%} (target >= 85 %)")
    print(f"  load average after: {os.getloadavg()[0]:.2f}")


def _libcosim_loop(ssp: Path, tmp: Path, observe: bool) -> tuple[float, int]:
    """Seconds of libcosim's ``execution.step(n)`` alone (loading excluded), and n."""
    import zipfile

    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    folder = tmp / f"ssp_{time.perf_counter_ns()}"
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    execution = CosimExecution.from_ssp_file(str(folder / "SystemStructure.ssd"))
    n = 10_000
    if observe:  # record every output at every step, like run_in_libcosim.py
        observer = CosimObserver.create_time_series(buffer_size=n + 1)
        execution.add_observer(observer)
        for info in execution.slave_infos():
            for v in execution.slave_variables(info.index):
                vtype = CosimVariableType(v.type)
                if CosimVariableCausality(v.causality) == CosimVariableCausality.OUTPUT and \
                        vtype in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                    observer.start_time_series(info.index, v.reference, vtype)
    t = time.perf_counter()
    ok = execution.step(n)
    elapsed = time.perf_counter() - t
    if not ok:
        raise RuntimeError("libcosim failed")
    return elapsed, n


def bench_libcosim(repeat: int) -> None:
    from orchestrator import load_system, run_system
    from orchestrator.ssp.write import export_ssp

    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_ssp_") as tmp:
        for algorithm in ("jacobi-libcosim", "gauss-seidel"):
            system = load_system(LOOP, overrides={"simulation.algorithm": algorithm})
            best = min(run_system(system).loop_time for _ in range(repeat))
            results[f"gyrobot master, {algorithm}"] = best / system.n_steps
        system = load_system(LOOP, overrides={"simulation.algorithm": "jacobi-libcosim"})
        ssp = export_ssp(system, Path(tmp) / "loop.ssp", name="closed_loop_circle")
        assert system.n_steps == 10_000
        for observe in (False, True):
            best = min(_libcosim_loop(ssp, Path(tmp), observe)[0] for _ in range(repeat))
            label = "libcosim, every output recorded" if observe else "libcosim, no observer"
            results[label] = best / system.n_steps
    print(f"closed loop {LOOP.name}: {system.n_steps} steps of {system.h:g} s, stepping "
          f"loop only (initialisation excluded), best of {repeat}, same process")
    for label, per_step in results.items():
        print(f"  {label:<36}: {per_step * 1e6:8.2f} us/step")
    base = results["gyrobot master, jacobi-libcosim"]
    for label in ("libcosim, no observer", "libcosim, every output recorded"):
        print(f"  {label} / gyrobot (jacobi-libcosim): {results[label] / base:.2f} x")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--stop", type=float, default=2.0)
    ap.add_argument("--libcosim", action="store_true", help="also the libcosim comparison")
    ap.add_argument("--only-libcosim", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    if not args.only_libcosim:
        bench_throughput(args.cases, args.stop)
    if args.libcosim or args.only_libcosim:
        bench_libcosim(args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
