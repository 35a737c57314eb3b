"""Shared by the sweep tests (test_montecarlo.py, test_executors.py, test_runner.py): the
paper loop with the session's built FMUs, the Monte Carlo experiment on it, and the
readers of a sweep's output.

The gyrobot FMUs are built into the session's temporary folder (``built_fmu``).
"""

from pathlib import Path

import pandas as pd
import pyarrow.dataset as ds
import pytest
import yaml

from fmus import COMPONENTS

ROOT = Path(__file__).resolve().parents[2]
PAPER_LOOP = ROOT / "experiments" / "systems" / "paper_loop.yaml"


@pytest.fixture(scope="module")
def loop_file(built_fmu, tmp_path_factory):
    """experiments/systems/paper_loop.yaml with the session's built FMUs: its built-in
    components by name, as in the experiment files, resolved to the session's builds
    (``$GYROBOT_FMU_DIR``, built here first). By path, every process that loads the loop
    (this one, each ``gyrobot`` process a test starts) would run fmpy's validation of the
    four FMUs, which fmus.builder ran when it built them: 0.2 s of CPU per FMU and
    process."""
    data = yaml.safe_load(PAPER_LOOP.read_text())
    for comp in data["components"].values():
        if comp["fmu"] in COMPONENTS:
            built_fmu(comp["fmu"])
    path = tmp_path_factory.mktemp("sweeps") / "paper_loop.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def mass_experiment(loop_file, samples=3, stop=0.2, seed=7, **extra) -> dict:
    """The torque laws on the circle, the plant mass uniform in [7, 13] kg
    (experiments/mass_montecarlo.yaml, shortened)."""
    return {
        "name": "mc",
        "system": str(loop_file),
        "set": {"simulation.stop": stop, "simulation.step": 1e-3, "record.interval": 1e-2,
                "robot.model": "dynamic", "robot.x_start": 1.1, "robot.y_start": -0.1,
                "robot.theta_start": 1.4707963267948966, "robot.v_start": 1.0,
                "robot.omega_start": 1.0, "controller.m": 10.0},
        "cases": [{"name": "torque_fl", "set": {"controller.law": "torque_fl"}},
                  {"name": "torque_fl_chaos", "set": {"controller.law": "torque_fl_chaos",
                                                      "controller.pole1": -150.0,
                                                      "controller.pole2": -150.0}}],
        "montecarlo": {"samples": samples, "seed": seed,
                       "parameters": {"robot.m": {"dist": "uniform", "low": 7.0,
                                                  "high": 13.0}}},
        "metrics": {"transient": 0.0, "velocity": ["robot.v", "robot.omega"],
                    "torque": ["controller.tau1", "controller.tau2"],
                    "position": ["robot.x", "robot.y"],
                    "reference": ["reference.x_r", "reference.y_r"]},
        **extra,
    }


def without_wall(summary: pd.DataFrame) -> pd.DataFrame:
    return summary.drop(columns=["wall_time_s"]).reset_index(drop=True)


def dataset(out: Path) -> pd.DataFrame:
    """The time series dataset as pyarrow reads it (Hive partitions), sorted."""
    table = ds.dataset(out / "timeseries", partitioning="hive").to_table().to_pandas()
    table["case"] = table["case"].astype(str)
    return table.sort_values(["case", "time"]).reset_index(drop=True)
