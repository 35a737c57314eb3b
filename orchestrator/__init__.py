"""gyrobot's co-simulation master: FMI 2.0 Co-Simulation FMUs wired and stepped from a
YAML system description (see ``docs/system.md``).

Python API::

    from orchestrator import load_system, run_system, write_result
    system = load_system("experiments/closed_loop_circle.yaml", overrides={"robot.m": 12.0})
    result = run_system(system)          # RunResult: .ok, .status, .failure, .dataframe
    write_result(result, "results", "circle", fmt="both")

Modules: :mod:`~orchestrator.config` (schema, YAML), :mod:`~orchestrator.validate`
(checks against the FMUs, the resolved system), :mod:`~orchestrator.slave` (one FMU
instance, or a mock), :mod:`~orchestrator.algorithm` (initialisation, Gauss-Seidel and
Jacobi loops), :mod:`~orchestrator.recorder`, :mod:`~orchestrator.writers`,
:mod:`~orchestrator.execution` (one run), :mod:`~orchestrator.cli` (``gyrobot``).
"""

from .algorithm import Failure
from .config import ConfigError, parse_config
from .execution import RunResult, run_system
from .slave import FMUSlave, MockSlave, Slave
from .validate import ResolvedSystem, load_system, resolve
from .writers import read_parquet_metadata, write_csv, write_parquet, write_result

__all__ = [
    "ConfigError", "Failure", "FMUSlave", "MockSlave", "ResolvedSystem", "RunResult", "Slave",
    "load_system", "parse_config", "read_parquet_metadata", "resolve", "run_system",
    "write_csv", "write_parquet", "write_result",
]
