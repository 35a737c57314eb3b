#!/usr/bin/env python3
"""Every recorded column of the Table 1 job and of the torque laws, saved or compared bit
for bit (issue 19: a change to the slaves' glue or to the model functions' arithmetic
must leave every value as it was).

The six cases of experiments/paper_table1.yaml (fl and fl_chaos on the circle, the sine
and the sinc, 10 s at 1e-3 s, every step recorded) and experiments/closed_loop_circle.yaml
with the laws torque_fl and torque_fl_chaos on the dynamic robot (10 s), each run by the
master on the FMUs built from the current sources. ``--save FILE`` writes every column
(npz); ``--compare FILE`` runs again and reports each case whose columns are not all
``np.array_equal`` to the saved ones (exit status 1). Usage::

    python benchmarks/bitwise_check.py --save /tmp/before.npz
    python benchmarks/bitwise_check.py --compare /tmp/before.npz
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import yaml

from orchestrator import load_experiment, load_system, run_system

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "experiments" / "paper_table1.yaml"
EXAMPLE = ROOT / "experiments" / "closed_loop_circle.yaml"
TORQUE_LAWS = ("torque_fl", "torque_fl_chaos")


def runs():
    """Yield (case name, {column: array}) for every case checked."""
    for case in load_experiment(TABLE1).cases:
        res = run_system(case.system)
        assert res.ok, res.message
        yield case.name, {c: res.dataframe[c].to_numpy() for c in res.dataframe.columns}
    for law in TORQUE_LAWS:
        cfg = yaml.safe_load(EXAMPLE.read_text())
        cfg["components"]["controller"]["parameters"]["law"] = law
        cfg["components"]["robot"]["parameters"]["model"] = "dynamic"
        cwd = Path.cwd()
        try:  # the example's relative paths resolve against its folder
            os.chdir(EXAMPLE.parent)
            system = load_system(cfg)
        finally:
            os.chdir(cwd)
        res = run_system(system)
        assert res.ok, res.message
        yield law, {c: res.dataframe[c].to_numpy() for c in res.dataframe.columns}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path)
    group.add_argument("--compare", type=Path)
    args = ap.parse_args(argv)
    if args.save:
        arrays = {f"{name}|{col}": v for name, cols in runs() for col, v in cols.items()}
        np.savez(args.save, **arrays)
        print(f"saved {len(arrays)} columns to {args.save}")
        return 0
    saved = np.load(args.compare)
    bad, n = [], 0
    for name, cols in runs():
        keys = sorted(k for k in saved.files if k.startswith(name + "|"))
        if sorted(f"{name}|{c}" for c in cols) != keys:
            bad.append(f"{name}: other columns")
            continue
        for col, v in cols.items():
            n += 1
            if not np.array_equal(v, saved[f"{name}|{col}"]):
                bad.append(f"{name}: {col}")
    print(f"{n} columns compared, {len(bad)} differ" + "".join(f"\n  {b}" for b in bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
