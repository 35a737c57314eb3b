"""Signals components: outputs driven by a time table (a CSV file), no FMU.

A signals component (``components.<name>.signals: file.csv``, docs/system.md) has one
output per column of its table after ``time``. :func:`read_table` reads and checks the
file; :func:`signals_model` gives each column the type of the input it is connected to
(Real, Integer, Boolean, or any type of the value store: FMI 3.0 Float32, Int8 ...
UInt64, Enumeration, String, Binary as hexadecimal text) and decides how it is evaluated
between rows, as fmpy's ``fmpy.simulation.Input`` does: a Real column connected to a
continuous input is interpolated per ``interpolation``; every other column is held (the
value of the last row with time <= t). The slave that evaluates the table is
:class:`orchestrator.cosim.signals.SignalsSlave`."""

from __future__ import annotations

import contextlib
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrator.system.modelinfo import (
    NUMERIC_TYPES,
    VALUE_TYPES,
    ModelInfo,
    Variable,
    not_transferred,
)
from orchestrator.system.schema import CONNECTION
from orchestrator.system.values import check_value

#: the name of the first column of a signals table
TIME_COLUMN = "time"
#: the model name a signals component reports (gyrobot info, metadata, messages)
MODEL_NAME = "signals"
#: the range of an Integer column (the master's Integer channel is int32)
INT32 = (-2**31, 2**31 - 1)


@dataclass(frozen=True)
class SignalsTable:
    """A signals file as read: the path, the times [s] and each column's text cells."""

    path: Path
    time: np.ndarray
    cells: dict[str, list[str]]
    lines: list[int]  # the file's line number of each row


@dataclass
class Signals:
    """What a signals component evaluates: the times [s], each column's values (float64)
    and whether it is held (``hold``) or interpolated linearly."""

    path: Path
    time: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)
    held: dict[str, bool] = field(default_factory=dict)


def _header_problem(header, path) -> str | None:
    if not header or header[0] != TIME_COLUMN:
        first = header[0] if header else "nothing"
        return f"{path}: the first column must be {TIME_COLUMN!r} [s], found {first!r}"
    if len(header) < 2:
        return f"{path}: no signal columns after {TIME_COLUMN!r}"
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        return f"{path}: column(s) {', '.join(map(repr, dup))} given twice"
    return None


def _times(rows, lines, path) -> tuple[np.ndarray, list[str]]:
    """The time column as float64 and its problems (not a number, decreasing)."""
    problems, times = [], []
    for row, line in zip(rows, lines, strict=True):
        try:
            t = float(row[0])
        except ValueError:
            t = math.nan
        if not math.isfinite(t):
            problems.append(f"{path} line {line}: time {row[0]!r} is not a finite number "
                            f"of seconds")
        elif times and t < times[-1]:
            problems.append(f"{path} line {line}: time {t!r} is before the row above "
                            f"({times[-1]!r}): times must not decrease (a time given twice "
                            f"is an event: the values before and after it)")
        times.append(t)
    return np.array(times, dtype=np.float64), problems


def read_table(path: Path, loc: str) -> tuple[SignalsTable | None, list[tuple[str, str]]]:
    """Read and check a signals file (its columns' values are checked by their type later,
    :func:`signals_model`).

    Parameters
    ----------
    path : pathlib.Path
        The CSV file: a header ``time,<name>,...``, then one row per time [s].
    loc : str
        Where problems are reported (``components.<name>.signals``).

    Returns
    -------
    table : SignalsTable or None
        None after a problem.
    problems : list of (str, str)
        A missing or unreadable file, a first column other than ``time``, no or repeated
        column names, no rows, a row of the wrong length, a time that is not a finite
        number or decreases.
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:  # Excel's BOM too
            rows = [[c.strip() for c in r] for r in csv.reader(f)]
    except FileNotFoundError:
        return None, [(loc, f"signals file not found: {path} (a CSV file, relative to the "
                            f"system file)")]
    except (OSError, ValueError, csv.Error) as exc:  # ValueError: not UTF-8, a NUL byte
        return None, [(loc, f"cannot read the signals file {path}: {exc}")]
    numbered = [(i + 1, r) for i, r in enumerate(rows) if any(r)]
    header = numbered[0][1] if numbered else []
    problem = _header_problem(header, path)
    if problem is None and len(numbered) < 2:
        problem = f"{path}: no rows after the header"
    if problem:
        return None, [(loc, problem)]
    lines = [n for n, _ in numbered[1:]]
    body = [r for _, r in numbered[1:]]
    problems = [f"{path} line {n}: {len(r)} values, the header has {len(header)}"
                for n, r in zip(lines, body, strict=True) if len(r) != len(header)]
    if problems:
        return None, [(loc, p) for p in problems]
    time, problems = _times(body, lines, path)
    if problems:
        return None, [(loc, p) for p in problems]
    cells = {c: [r[j] for r in body] for j, c in enumerate(header) if j}
    return SignalsTable(path, time, cells, lines), []


def _column_values(table: SignalsTable, column: str, vtype: str) -> tuple[np.ndarray, list]:
    """One column's values as float64 (Integer / Boolean: whole numbers in range)."""
    values, problems = [], []
    for text, line in zip(table.cells[column], table.lines, strict=True):
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if not math.isfinite(x):
            problems.append(f"{table.path} line {line}, column {column!r}: {text!r} is not "
                            f"a finite number")
        elif vtype == "Integer" and (x != int(x) or not INT32[0] <= x <= INT32[1]):
            problems.append(f"{table.path} line {line}, column {column!r}: {text} is not an "
                            f"Integer in [{INT32[0]}, {INT32[1]}] (the input it drives is "
                            f"Integer)")
        elif vtype == "Boolean" and x not in (0.0, 1.0):
            problems.append(f"{table.path} line {line}, column {column!r}: {text} is not 0 "
                            f"or 1 (the input it drives is Boolean)")
        values.append(x)
    return np.array(values, dtype=np.float64), problems


def _exact_values(table: SignalsTable, column: str, target: Variable) -> tuple[np.ndarray,
                                                                             list]:
    """One column of a value-store type (FMI 3.0 Float32, Int8 ... UInt64, Enumeration,
    String, Binary) as an object array of exact Python values (an Int64 / UInt64 cell is
    read as a whole number, never through a float), each checked as a start value would
    be (:func:`orchestrator.system.values.check_value`)."""
    values, problems = [], []
    for text, line in zip(table.cells[column], table.lines, strict=True):
        value: object = text
        parse = float if target.type == "Float32" else None if target.type in (
            "String", "Binary") else int
        if parse is not None:
            with contextlib.suppress(ValueError):
                value = parse(text)
        why = check_value(target, value)
        if why:
            problems.append(f"{table.path} line {line}, column {column!r}: {why} (the input "
                            f"it drives is {target.type})")
        values.append(bytes.fromhex(value) if target.type == "Binary" and not why else value)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out, problems


def column_targets(name: str, connections, models: dict) -> dict[str, list[Variable]]:
    """The input variables each column of the signals component ``name`` drives.

    Parameters
    ----------
    name : str
        The signals component's instance name.
    connections : list of str
        The system's connections (``source.output -> target.input``).
    models : dict
        Instance -> ModelInfo of the components read so far (unknown targets are left
        to the connection checks).

    Returns
    -------
    dict of str to list of Variable
        Column -> the target variables, in the order of the connections.
    """
    out: dict[str, list[Variable]] = {}
    for text in connections:
        src, column, dst, var = CONNECTION.match(text).groups()
        target = models[dst].variables.get(var) if src == name and dst in models else None
        if target is not None:
            out.setdefault(column, []).append(target)
    return out


def _column_kind(column, targets, path) -> tuple[str, bool | None, str | None]:
    """A column's type and whether it must be held (None: as ``interpolation``)."""
    types = sorted({v.type for v in targets})
    if len(types) > 1:
        return "Real", None, f"{path}: column {column!r} drives inputs of different types " \
                             f"({', '.join(types)}); give each type its own column"
    vtype = types[0] if types else "Real"
    continuous = {v.type == "Real" and v.variability not in ("discrete", "tunable")
                  for v in targets}
    if len(continuous) > 1:
        return vtype, None, f"{path}: column {column!r} drives both continuous and " \
                            f"discrete Real inputs (interpolated for one, held for the " \
                            f"other); give each its own column"
    return vtype, (None if continuous != {False} else True), None


def signals_model(name: str, table: SignalsTable, interpolation: str,
                  targets: dict[str, list[Variable]], loc: str):
    """The model (outputs, types) and values of a signals component.

    Parameters
    ----------
    name : str
        The instance name.
    table : SignalsTable
        From :func:`read_table`.
    interpolation : str
        ``"linear"`` or ``"hold"``: how a Real column that drives a continuous input is
        evaluated between rows (every other column is held).
    targets : dict
        Column -> the inputs it drives (:func:`column_targets`).
    loc : str
        Where problems are reported.

    Returns
    -------
    model : ModelInfo
        One output per column, of the type of the inputs it drives (Real when none).
    signals : Signals
        The times and the columns' values (float64; an object array of exact Python
        values for the value store's types, always held), and which are held.
    problems : list of (str, str)
        A value that is not a finite number, not a whole number in range (Integer), not
        0 or 1 (Boolean); a column driving inputs of different types or kinds.
    """
    variables, problems = {}, []
    signals = Signals(table.path, table.time)
    for vr, column in enumerate(table.cells):
        vtype, held, problem = _column_kind(column, targets.get(column, ()), table.path)
        if problem:
            problems.append((loc, problem))
        if held is None:  # drives continuous Real inputs, or nothing
            held = interpolation == "hold" or vtype != "Real"
        units = {v.unit for v in targets.get(column, ())}
        if vtype in NUMERIC_TYPES:
            values, found = _column_values(table, column, vtype)
            problems += [(loc, p) for p in found]
            signals.values[column], signals.held[column] = values, held
        elif vtype in VALUE_TYPES:  # exact Python values, held
            values, found = _exact_values(table, column, targets[column][0])
            problems += [(loc, p) for p in found]
            signals.values[column], signals.held[column] = values, True
        else:  # an array or a Clock: refused by the connection check, not read here
            problems += [(loc, f"{table.path}: column {column!r} drives "
                               f"{not_transferred(targets[column][0])}")]
        variables[column] = Variable(
            name=column, vr=vr, type=vtype, causality="output",
            variability="discrete" if held else "continuous",
            unit=units.pop() if len(units) == 1 else None,
            description=f"column {column!r} of {table.path.name} "
                        f"({'held' if held else 'linear'} between rows)")
    model = ModelInfo(model_name=f"{MODEL_NAME} {table.path.name}",
                      guid=f"{MODEL_NAME}:{table.path}", generation_tool="gyrobot",
                      fmi_version="none", variables=variables,
                      dependencies={c: () for c in variables})
    return model, signals, problems

