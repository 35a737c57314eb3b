"""The figures docs/reproduction.md states about the mass Monte Carlo (section "Monte
Carlo over the plant mass"), from a finished run's summary.

Usage (after ``gyrobot run experiments/mass_montecarlo.yaml --out results/mass_montecarlo``)::

    python experiments/analysis/montecarlo_stats.py results/mass_montecarlo [--md OUT.md]

Prints: the quantiles over the samples of each law (min, 5 %, 25 %, median, 75 %, 95 %,
max) of the position errors, the torque and v^2 + w^2 integrals and the peak v; the
singular steps per law; per law and metric the Spearman rank correlation with the sampled
mass and where the metric is lowest; the paired comparison (same sample, same mass): the
share of samples where torque_fl_chaos has the smaller RMS error, the masses where
torque_fl is better, and the range and median of the torque-energy ratio
torque_fl / torque_fl_chaos.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from scipy.stats import spearmanr

MASS = "robot.m"
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
ROWS = {"rms_position_error": "RMS position error [m]",
        "max_position_error": "max position error [m]",
        "torque_energy_integral": "torque energy integral [N^2 m^2 s]",
        "energy_integral": "v^2 + w^2 integral", "peak_v": "peak v [m/s]"}
LAWS = ("torque_fl", "torque_fl_chaos")


def quantile_table(s: pd.DataFrame) -> list[str]:
    """The Markdown quantile table, one row per law and metric."""
    lines = ["| law | metric | min | 5 % | 25 % | median | 75 % | 95 % | max |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for law in LAWS:
        part = s[s["name"] == law]
        for col, label in ROWS.items():
            q = part[col].quantile(list(QUANTILES))
            lines.append(f"| {law} | {label} | " + " | ".join(f"{v:.4g}" for v in q) + " |")
    return lines


def statements(s: pd.DataFrame) -> list[str]:
    """The figures of the section's bullet points."""
    out = []
    for law in LAWS:
        part = s[s["name"] == law].sort_values(MASS)
        if part.empty:
            continue
        sing = part["singular_steps"]
        out.append(f"- {law}: {len(part)} runs, status ok: {(part['status'] == 'ok').sum()}; "
                   f"singular steps {sing.min():g}-{sing.max():g} (median {sing.median():g})")
        for col in ROWS:
            rho = spearmanr(part[MASS], part[col]).statistic
            low = part.loc[part[col].idxmin()]
            high = part.loc[part[col].idxmax()]
            out.append(f"  - {col}: Spearman {rho:+.3f}; lowest {low[col]:.4g} at "
                       f"{low[MASS]:.3f} kg, highest {high[col]:.4g} at {high[MASS]:.3f} kg")
    fl = s[s["name"] == LAWS[0]].set_index("sample")
    ch = s[s["name"] == LAWS[1]].set_index("sample")
    fl = fl.loc[fl.index.intersection(ch.index)]  # the samples both laws ran
    if fl.empty:
        return out
    assert (fl[MASS] == ch.loc[fl.index, MASS]).all(), "not the same masses per sample"
    better = ch.loc[fl.index, "rms_position_error"] < fl["rms_position_error"]
    fl_better = fl.loc[~better, MASS]
    ratio = fl["torque_energy_integral"] / ch.loc[fl.index, "torque_energy_integral"]
    out.append(f"- paired: torque_fl_chaos has the smaller RMS error in {100 * better.mean():.1f} "
               f"% of the samples; torque_fl better in {len(fl_better)} samples"
               + (f", masses {fl_better.min():.3f}-{fl_better.max():.3f} kg" if len(fl_better)
                  else ""))
    out.append(f"- torque energy ratio torque_fl / torque_fl_chaos: {ratio.min():.4g}-"
               f"{ratio.max():.4g} (median {ratio.median():.4g})")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="the run's output folder (summary.parquet)")
    ap.add_argument("--md", type=Path, help="also write the text to this file")
    args = ap.parse_args(argv)
    s = pd.read_parquet(args.dir / "summary.parquet").reset_index(drop=True)
    text = "\n".join(quantile_table(s) + [""] + statements(s))
    print(text)
    if args.md:
        args.md.write_text(text + "\n")


if __name__ == "__main__":
    main()
