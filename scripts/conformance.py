#!/usr/bin/env python3
"""The Reference FMU conformance table of docs/interop.md, generated from the corpus.

Every Reference FMU of ``$GYROBOT_REFERENCE_FMUS`` (default
``../shared/thirdparty/reference-fmus`` beside the checkout, else
/work/shared/thirdparty/reference-fmus; never copied into the repository) runs alone
through a system, as ``gyrobot simulate`` builds it (:mod:`orchestrator.system.single`),
on the time grid of the reference CSV its archive carries (start, stop and step of that
CSV's rows), and is compared with that CSV and with ``fmpy.simulate_fmu`` run on the same
grid (Co-Simulation, ``step_size = output_interval`` = the grid's step). The agreement is
the largest absolute difference over the variables both hold, at the grid times both
hold (a reference row repeated at an event time: its last value).

Usage::

    python scripts/conformance.py            # print the table
    python scripts/conformance.py --write    # and replace it in docs/interop.md
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: where the table goes in docs/interop.md
BEGIN, END = "<!-- conformance:begin -->", "<!-- conformance:end -->"
#: agreement wanted with fmpy and the reference CSV [the variables' units]
TOLERANCE = 1e-12


def corpus() -> Path:
    """The Reference FMUs' folder (``fmi2/``, ``fmi3/``)."""
    if os.environ.get("GYROBOT_REFERENCE_FMUS"):
        return Path(os.environ["GYROBOT_REFERENCE_FMUS"])
    beside = ROOT.parent / "shared" / "thirdparty" / "reference-fmus"
    return beside if beside.is_dir() else Path("/work/shared/thirdparty/reference-fmus")


def fmus(folder: Path | None = None) -> list[Path]:
    """Every .fmu of the corpus, FMI 2.0 first, by name."""
    folder = folder or corpus()
    return sorted(folder.glob("fmi[23]/*.fmu"), key=lambda p: (p.parent.name, p.name))


def reference_csv(fmu: Path):
    """The reference result the archive carries (None if it has none); an array column
    (its cells the values separated by spaces, "1 2 3") as one column per element,
    ``y[1]`` ..., as gyrobot records it."""
    import pandas as pd

    with zipfile.ZipFile(fmu) as z:
        names = [n for n in z.namelist() if n.endswith("_out.csv")]
        if not names:
            return None
        frame = pd.read_csv(io.BytesIO(z.read(names[0])))
    for col in list(frame.columns):
        cells = frame[col].astype(str).str.split()
        if not pd.api.types.is_numeric_dtype(frame[col]) and (cells.str.len() > 1).all():
            try:
                values = np.array(cells.tolist(), dtype=float)
            except ValueError:
                continue  # text with spaces (a String column)
            at = list(frame.columns).index(col)
            frame = frame.drop(columns=col)
            for j in range(values.shape[1]):
                frame.insert(at + j, f"{col}[{j + 1}]", values[:, j])
    return frame


def as_columns(result):
    """fmpy.simulate_fmu's structured array as a DataFrame, an array field (shape (n,))
    as one column per element, ``y[1]`` ..."""
    import pandas as pd

    columns = {}
    for name in result.dtype.names:
        values = result[name]
        if values.ndim == 1:
            columns[name] = values
        else:
            for j in range(values.shape[1]):
                columns[f"{name}[{j + 1}]"] = values[:, j]
    return pd.DataFrame(columns)


def _last_per_time(frame):
    """One row per time (the last of a repeated time: the value after an event)."""
    return frame.groupby("time", sort=True).last().reset_index()


def max_difference(ours, theirs, prefix: str) -> tuple[float, int, list]:
    """The largest |ours - theirs| over the columns both hold (``prefix.name`` in ours)
    at the times both hold (to 1e-9 s; a String or Binary column: 0 if every value is
    equal, else inf), how many values were compared, and the columns of ``theirs`` that
    ours does not hold."""
    a, b = _last_per_time(ours), _last_per_time(theirs)
    ta, tb = a["time"].to_numpy(), b["time"].to_numpy()
    ia = np.searchsorted(ta, tb - 1e-9)
    ia = np.clip(ia, 0, len(ta) - 1)
    hit = np.abs(ta[ia] - tb) <= 1e-9
    worst, n, missing = 0.0, 0, []
    for col in b.columns:
        if col != "time" and f"{prefix}.{col}" not in a.columns:
            missing.append(col)
        if col == "time" or f"{prefix}.{col}" not in a.columns:
            continue
        x, y = a[f"{prefix}.{col}"].to_numpy()[ia[hit]], b[col].to_numpy()[hit]
        if x.dtype.kind not in "biuf" or y.dtype.kind not in "biuf":  # String, Binary
            same = [_text(p) == _text(q) for p, q in zip(x, y, strict=True)]
            worst = max(worst, 0.0 if all(same) else np.inf)
            n += len(same)
            continue
        x, y = x.astype(float), y.astype(float)
        if x.size:
            worst = max(worst, float(np.max(np.abs(x - y))))
            n += x.size
    return worst, n, missing


def _text(value) -> str:
    """A String / Binary cell as the reference CSVs write it (a Binary as hexadecimal)."""
    return value.hex() if isinstance(value, bytes) else str(value)


@dataclass
class Row:
    """One line of the table."""

    fmu: str  # "fmi2/Dahlquist.fmu"
    result: str  # "ok", "ok (ended by ...)", "failed: ...", "refused: ..."
    vs_csv: str  # "<= 1e-12 (202 values)" or "3.1e-05" or "-"
    vs_fmpy: str
    ok: bool  # ran and agrees with both to TOLERANCE

    def markdown(self) -> str:
        return f"| `{self.fmu}` | {self.result} | {self.vs_csv} | {self.vs_fmpy} |"


def _agreement(worst: float, n: int, missing: list) -> str:
    absent = f"; not in gyrobot's result: {', '.join(missing)}" if missing else ""
    if n == 0:
        return f"- (no common values{absent})"
    return (f"{worst:.1e} ({n} values{absent})" if worst > TOLERANCE else
            f"<= 1e-12 ({n} values, max {worst:.1e}{absent})")


def conform(fmu: Path) -> Row:
    """Run one Reference FMU alone and compare it (see the module docstring)."""
    import fmpy

    from orchestrator import run_system
    from orchestrator.errors import ConfigError
    from orchestrator.system.single import single_fmu_system

    name = f"{fmu.parent.name}/{fmu.name}"
    ref = reference_csv(fmu)
    grid = {}
    if ref is not None and len(ref) > 1:
        t = np.unique(ref["time"].to_numpy())
        grid = {"start": float(t[0]), "stop": float(t[-1]), "step": float(np.min(np.diff(t)))}
    try:
        system = single_fmu_system(str(fmu), {}, **grid)
    except ConfigError as exc:
        why = "; ".join(m for _loc, m in exc.problems)
        return Row(name, f"refused: {why.replace(str(fmu), fmu.name)}", "-", "-", False)
    res = run_system(system)
    prefix = next(iter(system.components))
    if not res.ok:
        return Row(name, f"failed: {res.message}", "-", "-", False)
    result = "ok" + (f" ({res.ended})" if res.ended is not None else "")
    csv = max_difference(res.dataframe, ref, prefix) if ref is not None else (0.0, 0, [])
    try:
        theirs = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation",
                                   start_time=grid.get("start"), stop_time=grid.get("stop"),
                                   step_size=grid.get("step"),
                                   output_interval=grid.get("step"))
        ours_fmpy = max_difference(res.dataframe, as_columns(theirs), prefix)
        fm = _agreement(*ours_fmpy)
    except Exception as exc:  # fmpy's own failure is part of the record
        ours_fmpy, fm = (np.inf, 0, []), f"fmpy failed: {type(exc).__name__}: {exc}"
    good = all(n > 0 and w <= TOLERANCE and not miss for w, n, miss in (csv, ours_fmpy))
    return Row(name, result, _agreement(*csv), fm, good)


def table(rows: list[Row]) -> str:
    """The markdown table."""
    head = ["| FMU | result (gyrobot, the CSV's grid) | max abs difference to the reference "
            "CSV | max abs difference to fmpy.simulate_fmu |", "|---|---|---|---|"]
    return "\n".join(head + [r.markdown() for r in rows])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="replace the table in docs/interop.md")
    args = ap.parse_args(argv)
    rows = [conform(f) for f in fmus()]
    text = table(rows)
    print(text)
    if args.write:
        doc = ROOT / "docs" / "interop.md"
        old = doc.read_text()
        if BEGIN not in old or END not in old:
            print(f"{doc} has no {BEGIN} ... {END} block", file=sys.stderr)
            return 1
        a, b = old.index(BEGIN) + len(BEGIN), old.index(END)
        doc.write_text(old[:a] + "\n" + text + "\n" + old[b:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
