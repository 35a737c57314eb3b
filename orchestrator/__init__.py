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

The package is in layers, each importing only those below it (docs/architecture.md):
:mod:`orchestrator.system` (a description to a checked, resolved system),
:mod:`orchestrator.cosim` (stepping it: slaves, plan, initialisation, the reference loop
and its compiled accelerator, observers), :mod:`orchestrator.results` (writers, metrics,
summaries, plots), :mod:`orchestrator.sweep` (experiments: cases, Monte Carlo, runner,
executors, store), :mod:`orchestrator.ssp` (SSP 1.0 read and write),
:mod:`orchestrator.load` (the one front door for files) and :mod:`orchestrator.cli`
(``gyrobot``); the error classes are in :mod:`orchestrator.errors`.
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
