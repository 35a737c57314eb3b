"""experiments/analysis/dfl_ratio_map.py pairs each dfl_chaos case with its dfl case and
computes the energies, their ratios and the synchronisation residual: checked on a
synthetic result folder whose answers are written here in closed form."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "analysis" / "dfl_ratio_map.py"


@pytest.fixture(scope="module")
def ratio_map():
    spec = importlib.util.spec_from_file_location("dfl_ratio_map", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_case(folder, case, v, w, t, sync_offset=0.0, alpha=0.02):
    """A case whose world-frame error is alpha (theta_g, theta_g') + sync_offset in x."""
    g, gd = np.sin(t), np.cos(t)
    x_r, y_r = np.cos(t), np.sin(t)
    pd.DataFrame({
        "time": t, "controller.v_cmd": v, "controller.omega_cmd": w,
        "reference.x_r": x_r, "reference.y_r": y_r,
        "robot.x": x_r - alpha * g - sync_offset, "robot.y": y_r - alpha * gd,
        "gyroscope.theta": g, "gyroscope.theta_dot": gd,
    }).to_parquet(folder / "cases" / f"{case}.parquet")


def test_pairs_ratio_steady_part_and_residual(ratio_map, tmp_path):
    (tmp_path / "cases").mkdir()
    t = np.round(np.arange(0, 4001) * 1e-3, 12)          # 0 .. 4 s
    ones = np.ones_like(t)
    write_case(tmp_path, "dfl__alpha=0.02", ones, ones, t)                        # v^2+w^2 = 2
    write_case(tmp_path, "dfl_chaos__alpha=0.02", 2 * ones, np.where(t < 2, 3.0, 1.0), t,
               sync_offset=1e-4)
    pd.DataFrame({
        "case": ["dfl__alpha=0.02", "dfl_chaos__alpha=0.02"], "controller.law": ["dfl",
                                                                                 "dfl_chaos"],
        "controller.alpha": [0.02, 0.02], "controller.pole1": [-100.0, -100.0],
        "singular_steps": [0, 0], "status": ["ok", "ok"],
    }).to_parquet(tmp_path / "summary.parquet")
    table = ratio_map.pairs(tmp_path, "dfl_sweep_alpha")
    assert len(table) == 1
    row = table.iloc[0]
    n_early, n_late = int((t < 2).sum()), int((t >= 2).sum())           # 2000, 2001
    assert row["E dfl"] == 2.0 * len(t)
    assert row["E dfl_chaos"] == 13.0 * n_early + 5.0 * n_late
    assert row["ratio"] == pytest.approx((13.0 * n_early + 5.0 * n_late) / (2.0 * len(t)))
    assert row["ratio steady"] == pytest.approx(2.5)
    assert row["sync residual [m]"] == pytest.approx(1e-4, rel=1e-6)
    assert row["min v dfl_chaos [m/s]"] == 2.0 and row["alpha"] == 0.02


def test_a_case_without_its_partner_is_named(ratio_map, tmp_path):
    (tmp_path / "cases").mkdir()
    pd.DataFrame({"case": ["dfl_chaos_p10"], "controller.law": ["dfl_chaos"],
                  "controller.pole1": [-10.0], "singular_steps": [0],
                  "status": ["ok"]}).to_parquet(tmp_path / "summary.parquet")
    with pytest.raises(SystemExit, match="no dfl case 'dfl_p10' for 'dfl_chaos_p10'"):
        ratio_map.pairs(tmp_path, "dfl_sweep_poles")
