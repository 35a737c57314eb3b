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

Modules: :mod:`~orchestrator.config` (schema, YAML), :mod:`~orchestrator.validate`
(checks against the FMUs, the resolved system), :mod:`~orchestrator.slave` (one FMU
instance, or a mock), :mod:`~orchestrator.slave3` (one FMI 3.0 FMU instance),
:mod:`~orchestrator.algorithm` (initialisation, Gauss-Seidel and Jacobi loops),
:mod:`~orchestrator.recorder`, :mod:`~orchestrator.writers`,
:mod:`~orchestrator.execution` (one run), :mod:`~orchestrator.experiment` (cases,
grids, running them), :mod:`~orchestrator.montecarlo` (Monte Carlo samples),
:mod:`~orchestrator.executors` (serial, processes, dask), :mod:`~orchestrator.store`
(incremental results, resume), :mod:`~orchestrator.metrics` (per-run metrics),
:mod:`~orchestrator.summary` (summary and comparison tables), :mod:`~orchestrator.cli`
(``gyrobot``).
"""

from .algorithm import Failure
from .config import ConfigError, parse_config
from .errors import GyrobotError
from .execution import RunResult, run_system
from .experiment import Experiment, ExperimentResult, load_experiment, run_experiment
from .metrics import MetricSpec
from .slave import FMUSlave, MockSlave, Slave
from .validate import ResolvedSystem, load_system, resolve
from .writers import read_parquet_metadata, write_csv, write_parquet, write_result

__all__ = [
    "ConfigError", "Experiment", "ExperimentResult", "Failure", "FMUSlave", "GyrobotError",
    "MetricSpec",
    "MockSlave", "ResolvedSystem", "RunResult", "Slave",
    "load_experiment", "load_system", "parse_config", "read_parquet_metadata", "resolve",
    "run_experiment", "run_system", "write_csv", "write_parquet", "write_result",
]
