"""gyrobot's co-simulation master: FMI 2.0 and 3.0 Co-Simulation FMUs wired and stepped from a
YAML system description (see ``docs/system.md``).

Python API::

    from orchestrator import load_system, run_system, write_result
    system = load_system("experiments/closed_loop_circle.yaml", overrides={"robot.m": 12.0})
    result = run_system(system)          # RunResult: .ok, .status, .failure, .dataframe
    write_result(result, "results", "circle", fmt="both")

    from orchestrator import load_experiment, run_experiment   # docs/experiments.md
    exp = load_experiment("experiments/paper_table1.yaml", overrides={"simulation.stop": 1.0})
    res = run_experiment(exp, out_dir="results/paper_table1")  # .summary, .runs, .ok

Modules: :mod:`~orchestrator.system.config` (schema, YAML), :mod:`~orchestrator.system.resolve`
(checks against the FMUs, the resolved system), :mod:`~orchestrator.cosim.slave` (one FMU
instance, or a mock), :mod:`~orchestrator.cosim.fmi3` (one FMI 3.0 FMU instance),
:mod:`~orchestrator.cosim.algorithm` (initialisation, Gauss-Seidel and Jacobi loops),
:mod:`~orchestrator.cosim.recorder`, :mod:`~orchestrator.results.writers`,
:mod:`~orchestrator.cosim.execution` (one run), :mod:`~orchestrator.sweep.experiment` (cases,
grids, running them), :mod:`~orchestrator.sweep.montecarlo` (Monte Carlo samples),
:mod:`~orchestrator.sweep.executors` (serial, processes, dask), :mod:`~orchestrator.sweep.store`
(incremental results, resume), :mod:`~orchestrator.results.metrics` (per-run metrics),
:mod:`~orchestrator.results.summary` (summary and comparison tables), :mod:`~orchestrator.cli`
(``gyrobot``).
"""

from __future__ import annotations

import importlib

#: public name -> the module that defines it. Resolved on first use (PEP 562), so that
#: ``import orchestrator.errors`` (or any one layer) does not import every other layer.
_PUBLIC = {
    "ConfigError": "orchestrator.errors",
    "Experiment": "orchestrator.sweep.cases",
    "ExperimentResult": "orchestrator.sweep.runner",
    "FMUSlave": "orchestrator.cosim.fmi2",
    "Failure": "orchestrator.errors",
    "GyrobotError": "orchestrator.errors",
    "MetricSpec": "orchestrator.results.metrics",
    "MockSlave": "orchestrator.cosim.mock",
    "ResolvedSystem": "orchestrator.system.resolved",
    "RunResult": "orchestrator.cosim.execution",
    "Slave": "orchestrator.cosim.slave",
    "load_experiment": "orchestrator.sweep.cases",
    "load_system": "orchestrator.system.resolve",
    "parse_config": "orchestrator.system.schema",
    "read_parquet_metadata": "orchestrator.results.writers",
    "resolve": "orchestrator.system.resolve",
    "run_experiment": "orchestrator.sweep.runner",
    "run_system": "orchestrator.cosim.execution",
    "write_csv": "orchestrator.results.writers",
    "write_parquet": "orchestrator.results.writers",
    "write_result": "orchestrator.results.writers",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'orchestrator' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next lookup finds it directly
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})
