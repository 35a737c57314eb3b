"""Candidate readings of the paper's energy (eq 30) over the Table 1 runs.

Usage (after ``gyrobot run experiments/paper_table1.yaml --out results/paper_table1``)::

    python experiments/analysis/energy_readings.py results/paper_table1 [--md OUT.md]

The paper's eq 30, ``energy = sum (v^2 + w^2)``, does not say over which samples, which
horizon or which signals. This script takes each case's recorded time series
(``DIR/cases/<case>.parquet``, every step recorded) and evaluates the stated readings:

- ``sum_vw``: plain sum of v_cmd^2 + omega_cmd^2 over every recorded sample (our Table 1);
- ``sum_vw_1e-2``: the same on every 10th sample (a 1e-2 s sample spacing);
- ``int_vw``: the dt-weighted integral (trapezoid) [m^2/s + rad^2/s];
- ``sum_vw_2pi``: plain sum over one lap, t < 2 pi s;
- ``sum_vw_t>2``: plain sum over t >= 2 s (after the transient);
- ``sum_fb``: the feedback part alone, (v - v_r)^2 + (w - w_r)^2;
- ``sum_u``: the laws' auxiliary inputs (u1, u2) of eqs 23 and 27: fl (xi', w),
  fl_chaos (v, eta');
- ``sum_V``: the pole-placement signals (V1, V2) of eq 22.

u and V are recomputed from the recorded inputs with the controller's own model functions
(``fmus.controller.controller_model``) and the recorded extension state (xi = v_cmd for fl,
eta = omega_cmd for fl_chaos); the script checks that this re-evaluation reproduces the
recorded v_cmd, omega_cmd before it uses them. Output: one Markdown table, one row per case,
and the fl / fl_chaos ratio per reading beside the paper's ratio.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from fmus.controller import controller_model as cm
from orchestrator.results.writers import read_parquet_metadata

READINGS = ("sum_vw", "sum_vw_1e-2", "int_vw", "sum_vw_2pi", "sum_vw_t>2", "sum_fb",
            "sum_u", "sum_V")

#: input name of the controller -> recorded column of its source
SOURCES = {**{n: f"robot.{n}" for n in cm.ROBOT_INPUTS},
           **{n: f"reference.{n}" for n in cm.REFERENCE_INPUTS},
           "theta_g": "gyroscope.theta", "theta_g_dot": "gyroscope.theta_dot",
           "theta_g_ddot": "gyroscope.theta_ddot", "theta_g_dddot": "gyroscope.theta_dddot"}


def controller_parameters(meta: dict) -> dict:
    """The controller's parameters of a run (its metadata; DEFAULTS for those not set)."""
    given = meta["config"]["components"]["controller"].get("parameters", {})
    return {k: given.get(k, v) for k, v in cm.DEFAULTS.items()}


def inner_signals(df: pd.DataFrame, par: dict) -> dict[str, np.ndarray]:
    """Re-evaluate the law on every recorded row: returns arrays u1, u2, V1, V2 and the
    recomputed v, w (SI units: m/s, rad/s, and their rates)."""
    law = par["law"]
    lp = cm.law_parameters(par["pole1"], par["pole2"], par["alpha"], par["m"], par["I"],
                           par["b"], par["r"], par["eps"])
    k_d, k_p, alpha = lp["k_d"], lp["k_p"], lp["alpha"]
    cols = {n: df[c].to_numpy(float) for n, c in SOURCES.items()}
    ext = df["controller.v_cmd" if law == "fl" else "controller.omega_cmd"].to_numpy(float)
    n = len(df)
    out = {k: np.empty(n) for k in ("u1", "u2", "V1", "V2", "v", "w")}
    for i in range(n):
        inp = {k: float(a[i]) for k, a in cols.items()}
        res = cm.evaluate(law, float(ext[i]), inp, lp)
        c, s = math.cos(inp["theta"]), math.sin(inp["theta"])
        if law == "fl":
            V1 = cm.pole_placement(inp["x_r"], inp["x_r_dot"], inp["x_r_ddot"], inp["x"],
                                   ext[i] * c, k_d, k_p)
            V2 = cm.pole_placement(inp["y_r"], inp["y_r_dot"], inp["y_r_ddot"], inp["y"],
                                   ext[i] * s, k_d, k_p)
            u1, u2 = res["ext_dot"], res["omega_cmd"]
        elif law == "fl_chaos":
            ey_dot = -ext[i] * res["e_x"] + inp["v_r"] * math.sin(res["e_theta"])
            V1 = cm.pole_placement(alpha * inp["theta_g"], alpha * inp["theta_g_dot"],
                                   alpha * inp["theta_g_ddot"], res["e_y"], ey_dot, k_d, k_p)
            V2 = cm.pole_placement(alpha * inp["theta_g_dot"], alpha * inp["theta_g_ddot"],
                                   alpha * inp["theta_g_dddot"], res["e_theta"],
                                   inp["omega_r"] - ext[i], k_d, k_p)
            u1, u2 = res["v_cmd"], res["ext_dot"]
        else:
            raise ValueError(f"law {law!r}: only fl and fl_chaos (Table 1) are read here")
        for k, val in (("u1", u1), ("u2", u2), ("V1", V1), ("V2", V2),
                       ("v", res["v_cmd"]), ("w", res["omega_cmd"])):
            out[k][i] = val
    return out


def readings(df: pd.DataFrame, par: dict) -> dict[str, float]:
    """Every reading of READINGS for one recorded case (see the module docstring)."""
    t = df["time"].to_numpy(float)
    v, w = df["controller.v_cmd"].to_numpy(float), df["controller.omega_cmd"].to_numpy(float)
    inner = inner_signals(df, par)
    scale = max(1.0, float(np.max(np.abs(v))), float(np.max(np.abs(w))))
    dev = max(float(np.max(np.abs(inner["v"] - v))), float(np.max(np.abs(inner["w"] - w))))
    if dev > 1e-9 * scale:
        raise RuntimeError(f"re-evaluated commands differ from the record by {dev:g}")
    e = v * v + w * w
    vr, wr = df["reference.v_r"].to_numpy(float), df["reference.omega_r"].to_numpy(float)
    return {
        "sum_vw": float(np.sum(e)),
        "sum_vw_1e-2": float(np.sum(e[::10])),
        "int_vw": float(np.sum(np.diff(t) * (e[1:] + e[:-1]) / 2.0)),
        "sum_vw_2pi": float(np.sum(e[t < 2.0 * math.pi])),
        "sum_vw_t>2": float(np.sum(e[t >= 2.0])),
        "sum_fb": float(np.sum((v - vr) ** 2 + (w - wr) ** 2)),
        "sum_u": float(np.sum(inner["u1"] ** 2 + inner["u2"] ** 2)),
        "sum_V": float(np.sum(inner["V1"] ** 2 + inner["V2"] ** 2)),
    }


def table(run_dir: Path) -> pd.DataFrame:
    """One row per case of ``run_dir/cases/*.parquet``: the case id, law and every reading."""
    rows = []
    for path in sorted((run_dir / "cases").glob("*.parquet")):
        par = controller_parameters(read_parquet_metadata(path))
        if par["law"] not in ("fl", "fl_chaos"):
            continue
        rows.append({"case": path.stem, "law": par["law"],
                     **readings(pd.read_parquet(path), par)})
    return pd.DataFrame(rows)


PAPER = {"circle": (15683, 592.08), "sine": (31415, 818.55), "sinc": (30890, 565.29)}


def ratios(tab: pd.DataFrame) -> pd.DataFrame:
    """fl / fl_chaos per reference and reading, beside the paper's ratio."""
    rows = []
    for shape, (p_fl, p_ch) in PAPER.items():
        fl, ch = tab[tab.case == f"fl_{shape}"], tab[tab.case == f"fl_chaos_{shape}"]
        if fl.empty or ch.empty:
            continue
        row = {"reference": shape, "paper": p_fl / p_ch}
        row.update({r: float(fl[r].iloc[0] / ch[r].iloc[0]) for r in READINGS})
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame, digits: int = 5) -> str:
    """A Markdown table of ``df`` (numbers to ``digits`` significant digits)."""
    def cell(x):
        return f"{x:.{digits}g}" if isinstance(x, float) else str(x)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |",
             "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |"
              for row in df.itertuples(index=False)]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--md", type=Path, default=None, help="write the tables as Markdown")
    args = ap.parse_args(argv)
    tab = table(args.run_dir)
    rat = ratios(tab)
    text = ("Energy readings (plain sums unless int_):\n\n"
            + markdown(tab)
            + "\n\nRatio fl / fl_chaos (paper: Table 1):\n\n"
            + markdown(rat, 4) + "\n")
    print(text)
    if args.md:
        args.md.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
