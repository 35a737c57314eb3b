"""orchestrator.results.terminal: 4 significant digits, short headers with units, only
the parameters that differ, and never a line wider than 100 columns."""

import math

import numpy as np
import pandas as pd

from orchestrator.results.terminal import (
    WIDTH,
    aggregate_lines,
    comparison_lines,
    header,
    number,
    summary_lines,
    text_table,
)


def test_number():
    assert [number(v) for v in (1234.5678, 20002.4, 3.0, 7, 1e20, 2.03e9 + 0.5, 0.123456,
                                 math.nan, None, "fl", True)] == \
        ["1235", "20002", "3", "7", "1e+20", "2.03e+09", "0.1235", "", "", "fl", "True"]
    assert number(818.55, 8) == "818.55"


def test_headers_and_table():
    assert header("rms_position_error") == "rms_err [m]"
    assert header("energy_sum") == "E_sum"  # a long unit goes into the legend
    assert text_table([("a", ["x", "yy"], False), ("n", ["1", "10"], True)]) == [
        "a    n", "--  --", "x    1", "yy  10"]


def _wide_summary(n=30):
    rng = np.random.default_rng(1)
    return pd.DataFrame({
        "case": [f"a_long_case_name_of_a_grid_point__alpha={i}" for i in range(n)],
        "name": ["x"] * n, "controller.alpha": rng.uniform(size=n),
        "controller.pole1": [-100.0] * n,  # the same in every case: not shown
        "robot.x_start": rng.uniform(size=n), "robot.y_start": rng.uniform(size=n),
        **{m: rng.lognormal(size=n) * 1e5 for m in (
            "energy_sum", "energy_integral", "torque_energy_sum", "torque_energy_integral",
            "rms_position_error", "max_position_error", "peak_v", "peak_omega")},
        "singular_steps": [0.0] * n, "status": ["ok"] * n, "message": [""] * n,
        "wall_time_s": [0.1] * n})


def test_summary_fits_the_width():
    s = _wide_summary()
    lines = summary_lines(s, {"controller.alpha": "1", "robot.x_start": "m"})
    assert max(map(len, lines)) <= WIDTH
    assert lines[0].split()[:2] == ["case", "alpha"]  # the most varied parameter first
    assert "pole1" not in " ".join(lines)  # equal in every case
    assert lines[2].startswith("a_long_case_name_of_a_grid_poin...")  # cut at 34
    assert any(ln.startswith("not shown here: ") for ln in lines)
    assert max(map(len, aggregate_lines(s))) <= WIDTH
    table = pd.DataFrame({"case": s["case"], "metric": "energy_sum", "paper": 592.08,
                          "gyrobot": s["energy_sum"], "ratio": s["energy_sum"] / 592.08})
    cmp = comparison_lines(table)
    assert max(map(len, cmp)) <= WIDTH and cmp[2].split()[2] == "592.08"
