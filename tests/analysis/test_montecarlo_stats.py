"""experiments/analysis/montecarlo_stats.py on a synthetic summary with hand-known
figures: monotone metrics (Spearman -1 and +1), the paired comparison and the ratio."""

import pandas as pd

from tests.analysis.test_converged import _script

stats = _script("montecarlo_stats")


def _summary():
    masses = [7.0, 9.0, 11.0, 13.0]
    rows = []
    for i, m in enumerate(masses):
        rows.append({"name": "torque_fl", "sample": i, "robot.m": m, "status": "ok",
                     "singular_steps": 3, "rms_position_error": 1.0 / m,
                     "max_position_error": 1.0 / m, "torque_energy_integral": 100.0 / m,
                     "energy_integral": 10.0 / m, "peak_v": 50.0 / m})
        rows.append({"name": "torque_fl_chaos", "sample": i, "robot.m": m, "status": "ok",
                     "singular_steps": 0, "rms_position_error": 0.1 + 0.001 * m,
                     "max_position_error": 0.1 + 0.001 * m,
                     "torque_energy_integral": m, "energy_integral": 1.0 + 0.01 * m,
                     "peak_v": 5.0 + 0.1 * m})
    return pd.DataFrame(rows)


def test_statements_by_hand():
    text = "\n".join(stats.statements(_summary()))
    assert "rms_position_error: Spearman -1.000; lowest 0.07692 at 13.000 kg" in text
    # chaos: 0.107 < 1/7 and 0.109 < 1/9, but 0.111 > 1/11 and 0.113 > 1/13
    assert "smaller RMS error in 50.0 % of the samples; torque_fl better in 2 samples, " \
           "masses 11.000-13.000 kg" in text
    # ratio (100 / m) / m = 100 / m^2: 100/169 .. 100/49, median of the four
    ratios = sorted(100 / m ** 2 for m in (7.0, 9.0, 11.0, 13.0))
    median = (ratios[1] + ratios[2]) / 2
    assert f"{ratios[0]:.4g}-{ratios[-1]:.4g} (median {median:.4g})" in text


def test_quantile_table_rows():
    lines = stats.quantile_table(_summary())
    assert len(lines) == 2 + 2 * len(stats.ROWS)
    assert lines[2].startswith("| torque_fl | RMS position error [m] | 0.07692 |")
