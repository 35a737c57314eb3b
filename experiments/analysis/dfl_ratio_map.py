"""The energy ratio dfl_chaos / dfl over alpha, the initial error and the poles.

Usage (after running the five experiments into ``RESULTS/<experiment name>``)::

    gyrobot run experiments/dfl_table1.yaml --out RESULTS/dfl_table1
    gyrobot run experiments/dfl_sweep_alpha.yaml --out RESULTS/dfl_sweep_alpha
    gyrobot run experiments/dfl_sweep_initial_error.yaml --out RESULTS/dfl_sweep_initial_error
    gyrobot run experiments/dfl_sweep_poles.yaml --out RESULTS/dfl_sweep_poles
    gyrobot run experiments/dfl_sweep_gyro_start.yaml --out RESULTS/dfl_sweep_gyro_start
    python experiments/analysis/dfl_ratio_map.py RESULTS [--png docs/figures/dfl_ratio_map.png]

Each dfl_chaos case is paired with the dfl case of the same reference and swept value
(the same poles, start and horizon). Per pair it prints eq 30's plain sum of
v_cmd^2 + omega_cmd^2 over every recorded sample (``energy_sum``, as Table 1) and over
t >= 2 s (the steady state, after the start transient), their ratios dfl_chaos / dfl,
dfl_chaos's smallest speed command v_cmd = xi (the law's denominator), and its
synchronisation residual: max over t >= 0.5 s of
|(x_r - x, y_r - y) - alpha (theta_g, theta_g')| [m] (the world-frame error against its
target, docs/derivations.md 3e). Markdown tables on stdout; with ``--png`` the map
(one panel per sweep, ratio on a log axis, 1 = break-even, the paper's claimed
1/55 .. 1/26 band shaded).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.results.summary import markdown_table

STEADY = 2.0        # s: the steady-state part starts here (the experiments' transient)
SYNC_FROM = 0.5     # s: the synchronisation residual is taken from here on
PAPER_BAND = (1 / 54.6, 1 / 26.5)   # Table 1's anti-control / fl ratios (sinc, circle)

#: experiment -> (swept quantity's label, function of a summary row -> its value)
SWEEPS = {
    "dfl_table1": ("reference", lambda r: r["reference.shape"]),
    "dfl_sweep_alpha": ("alpha", lambda r: r["controller.alpha"]),
    "dfl_sweep_initial_error": ("e0 = x(0) - x_r(0) [m]", lambda r: r["robot.x_start"] - 1.0),
    "dfl_sweep_poles": ("|p| [1/s]", lambda r: -r["controller.pole1"]),
    "dfl_sweep_gyro_start": ("theta_g(0) [rad]", lambda r: r["gyroscope.theta_start"]),
}


def case_figures(folder: Path, case: str) -> dict:
    """Energies (all samples, t >= STEADY) and the synchronisation residual of one case."""
    df = pd.read_parquet(folder / "cases" / f"{case}.parquet")
    t = df["time"].to_numpy()
    e = df["controller.v_cmd"].to_numpy() ** 2 + df["controller.omega_cmd"].to_numpy() ** 2
    return {"E": float(e.sum()), "E_steady": float(e[t >= STEADY].sum()), "df": df,
            "min_v": float(df["controller.v_cmd"].min())}


def sync_residual(df: pd.DataFrame, alpha: float) -> float:
    """max over t >= SYNC_FROM of |(x_r - x, y_r - y) - alpha (theta_g, theta_g')| [m]."""
    late = df[df["time"] >= SYNC_FROM]
    rx = late["reference.x_r"] - late["robot.x"] - alpha * late["gyroscope.theta"]
    ry = late["reference.y_r"] - late["robot.y"] - alpha * late["gyroscope.theta_dot"]
    return float(np.sqrt(rx ** 2 + ry ** 2).max())


def pairs(folder: Path, experiment: str) -> pd.DataFrame:
    """One row per dfl_chaos case: its dfl partner's and its own energies, the ratios."""
    summary = pd.read_parquet(folder / "summary.parquet")
    label, value = SWEEPS[experiment]
    alpha_default = 0.01
    rows = []
    for _, r in summary.iterrows():
        if r["controller.law"] != "dfl_chaos":
            continue
        # the partner: the same case id with the law's name replaced (dfl_chaos -> dfl);
        # in dfl_table1 both dfl_chaos pole settings pair with dfl at -100
        partner = "dfl" + r["case"][len("dfl_chaos"):]
        if experiment == "dfl_table1":
            partner = partner.replace("_p150", "")
        base = summary[summary["case"] == partner]
        if base.empty:
            raise SystemExit(f"{experiment}: no dfl case {partner!r} for {r['case']!r}")
        b = base.iloc[0]
        chaos, plain = case_figures(folder, r["case"]), case_figures(folder, partner)
        alpha = float(r.get("controller.alpha", alpha_default)) \
            if "controller.alpha" in summary else alpha_default
        rows.append({
            "case": r["case"], label: value(r),
            "poles": -r["controller.pole1"] if "controller.pole1" in summary else math.nan,
            "E dfl": plain["E"], "E dfl_chaos": chaos["E"], "ratio": chaos["E"] / plain["E"],
            "E_steady dfl": plain["E_steady"], "E_steady dfl_chaos": chaos["E_steady"],
            "ratio steady": chaos["E_steady"] / plain["E_steady"],
            "sync residual [m]": sync_residual(chaos["df"], alpha),
            "min v dfl_chaos [m/s]": chaos["min_v"],
            "singular": int(r["singular_steps"]) + int(b["singular_steps"]),
            "status": f"{r['status']}/{b['status']}",
        })
    return pd.DataFrame(rows)


def draw(tables: dict, png: Path) -> None:
    """The ratio map: one panel per sweep (the table's references as points)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in ("dfl_sweep_alpha", "dfl_sweep_initial_error", "dfl_sweep_poles",
                         "dfl_sweep_gyro_start") if n in tables]
    ncols = 2 if len(names) == 4 else len(names)
    nrows = math.ceil(len(names) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        t = tables[name]
        label = SWEEPS[name][0]
        groups = t.groupby(t["case"].str.extract(r"_(circle|sine|sinc)", expand=False)
                           .fillna("circle"))
        for i, (ref, g) in enumerate(groups):
            g = g.sort_values(label)
            ax.plot(g[label], g["ratio"], "o-", color=f"C{i}", ms=4, label=f"{ref}: all t")
            ax.plot(g[label], g["ratio steady"], "s--", color=f"C{i}", ms=3, mfc="none",
                    label=f"{ref}: t >= {STEADY:g} s")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhspan(*PAPER_BAND, color="C3", alpha=0.15, lw=0, label="paper's claim")
        ax.set_yscale("log")
        if name == "dfl_sweep_alpha":
            ax.set_xscale("log")
            ax.axvline(1 / 35, color="0.4", ls=":", lw=0.9)
            ax.text(1 / 35, 0.03, " 1/35: |p_d'| > 0\n guaranteed below",
                    transform=ax.get_xaxis_transform(), fontsize=6.5, va="bottom",
                    color="0.3")
        if name == "dfl_sweep_initial_error":
            ax.axvline(-0.01, color="0.4", ls=":", lw=0.9)
            ax.text(-0.01, 0.03, " the target's\n x at t = 0", transform=ax.get_xaxis_transform(),
                    fontsize=6.5, va="bottom", color="0.3")
        if name == "dfl_sweep_poles":
            ax.set_xscale("log")
        ax.set_xlabel(label, fontsize=8)
        ax.set_ylabel("energy ratio dfl_chaos / dfl (eq 30 sum)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, which="both")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=6, loc="upper left" if name in ("dfl_sweep_alpha", "dfl_sweep_poles")
                  else "lower right")
    fig.suptitle("Anti-control with a well-posed law: energy of dfl_chaos relative to dfl "
                 "(below 1 = saves energy)", fontsize=9)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    """Print the tables; draw the map with ``--png``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="folder holding the five result folders")
    parser.add_argument("--png", type=Path, help="write the ratio map here")
    args = parser.parse_args(argv)
    tables = {}
    for name in SWEEPS:
        folder = args.results / name
        if not (folder / "summary.parquet").is_file():
            print(f"{name}: no results in {folder}, left out", file=sys.stderr)
            continue
        tables[name] = pairs(folder, name)
        print(f"\n### {name}\n")
        print(markdown_table(tables[name], floatfmt=".4g"))
    if args.png:
        draw(tables, args.png)
        print(f"\nwrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
