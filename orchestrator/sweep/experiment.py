"""Experiments: a base system, its cases (a list and/or a grid), the metrics per run.

The file format is documented, with an annotated example, in ``docs/experiments.md``.

>>> from orchestrator.sweep.experiment import load_experiment, run_experiment
>>> exp = load_experiment("experiments/paper_table1.yaml", overrides={"simulation.stop": 1.0})
>>> [c.id for c in exp.cases]
>>> res = run_experiment(exp, out_dir="results/paper_table1")
>>> res.ok, res.summary, res.comparison, res.runs[exp.cases[0].id].dataframe

Overrides are applied to the base system in this order, a later one winning: the
experiment's ``set``, the case's ``set``, the grid point, the caller's ``overrides``
(``gyrobot run --set``). Every problem of the file and of every case is reported at once
in one :class:`~orchestrator.system.config.ConfigError`, each with its location in the
experiment file (``cases[1].set.robot.mass``, ``grid.controller.alpha``, ...).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import pandas as pd
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
)

from orchestrator import interrupt as _interrupt
from orchestrator.cosim.execution import RunResult
from orchestrator.results import metrics as _metrics
from orchestrator.results import summary as _summary
from orchestrator.sweep import montecarlo as _mc
from orchestrator.system.config import (
    ConfigError,
    Value,
    _pydantic_problems,
    apply_overrides,
    parse_config,
    read_yaml,
)
from orchestrator.system.resolve import ResolvedSystem, resolve

#: case and experiment names: used in file names
SafeName = Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")]
#: a case id longer than this is replaced by ``<name>__<hash>``
MAX_ID = 120


class ExperimentError(ConfigError):
    """Every problem found in an experiment file (a :class:`ConfigError`)."""

    def __init__(self, problems, source: str = "<dict>"):
        super().__init__(problems, source)
        lines = [f"{source}: {len(self.problems)} problem(s) in the experiment:"]
        lines += [f"  {loc or '<top>'}: {msg}" for loc, msg in self.problems]
        self.args = ("\n".join(lines),)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class CaseConfig(_Strict):
    name: SafeName
    description: str | None = None
    overrides: dict[str, Value] = Field(default_factory=dict, alias="set")
    paper: dict[str, StrictFloat | StrictInt] = Field(default_factory=dict)


class ExperimentConfig(_Strict):
    name: SafeName | None = None
    description: str | None = None
    system: StrictStr | dict[str, Any]
    overrides: dict[str, Value] = Field(default_factory=dict, alias="set")
    cases: list[CaseConfig] | None = Field(None, min_length=1)
    grid: dict[str, Annotated[list[Value], Field(min_length=1)]] | None = None
    metrics: _metrics.MetricSpec | None = None
    plots: list[str] = Field(default_factory=list)
    montecarlo: _mc.MonteCarloConfig | None = None  # orchestrator.sweep.montecarlo


@dataclass
class Case:
    """One run: ``id`` (stable, file-name safe), ``name`` (the case's, or the experiment's
    for a grid alone), ``overrides`` (the case's own: its ``set`` then its grid point),
    ``grid`` (the grid point alone), ``applied`` (every override applied to the base
    system, in order), ``paper`` (published values), ``system`` (resolved, checked)."""

    id: str
    name: str
    overrides: dict
    grid: dict
    applied: dict
    paper: dict
    system: ResolvedSystem
    description: str | None = None
    sample: int | None = None  # Monte Carlo: the sample's index (its values: in overrides)


@dataclass
class Experiment:
    name: str
    path: Path | None
    description: str
    cases: list[Case]
    metrics: _metrics.MetricSpec | None
    plots: list[str]
    overrides: dict  # the experiment's `set` then the caller's overrides
    config: ExperimentConfig | None = None


@dataclass
class ExperimentResult:
    """``summary``: one row per case (case id, name, the overridden parameters, every
    metric of :data:`orchestrator.results.metrics.METRICS`, status, message, wall_time_s);
    ``runs``: case id -> RunResult; ``comparison``: case, metric, paper, gyrobot, ratio;
    ``paths``: the files written; ``plot_errors``: plots that raised; ``ran``: the ids of
    the cases run now, ``resumed``: those found finished in the output folder (``resume``);
    ``executor``: where the cases ran (:meth:`orchestrator.sweep.executors.Executor.describe`).
    With an output folder, ``runs`` reads each run back from it on access."""

    experiment: Experiment
    summary: pd.DataFrame
    runs: Mapping[str, RunResult]
    comparison: pd.DataFrame
    paths: list[Path] = field(default_factory=list)
    plot_errors: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)
    executor: str = "serial"

    @property
    def ok(self) -> bool:
        return bool(len(self.summary)) and bool((self.summary["status"] == "ok").all())


# -- case ids ------------------------------------------------------------------------------

def _id_value(value) -> str:
    text = ("true" if value else "false") if isinstance(value, bool) else \
        repr(value) if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text)


def case_id(name: str, point: dict) -> str:
    """``name`` plus ``__k=v`` per grid key (k the parameter's name, or the whole dotted
    key when two grid keys share it); ``name__<sha1 of the sorted point>`` when longer
    than :data:`MAX_ID`."""
    if not point:
        return name
    short = [k.split(".", 1)[-1] for k in point]
    keys = [s if short.count(s) == 1 else k for s, k in zip(short, point, strict=True)]
    text = name + "".join(f"__{_id_value(k)}={_id_value(v)}"
                          for k, v in zip(keys, point.values(), strict=True))
    if len(text) <= MAX_ID:
        return text
    digest = hashlib.sha1(json.dumps(sorted(point.items()), default=str).encode()).hexdigest()
    return f"{name}__{digest[:12]}"


def grid_points(grid: dict | None) -> list[dict]:
    """The cartesian product of the grid, the last key varying fastest; ``[{}]`` for none."""
    points = [{}]
    for key, values in (grid or {}).items():
        points = [{**p, key: v} for p in points for v in values]
    return points


def _case_points(grid: dict | None, samples: list[dict] | None):
    """``(grid point, sample index or None, sample values)`` of one case: every grid point
    times every Monte Carlo sample (the same samples for every case and grid point)."""
    for point in grid_points(grid):
        if samples is None:
            yield point, None, {}
        else:
            for i, drawn in enumerate(samples):
                yield point, i, drawn


# -- loading -------------------------------------------------------------------------------

def is_experiment(data) -> bool:
    """An experiment file has a ``system:`` key (a system file with ``metrics:`` is run as
    a one-case experiment too)."""
    return isinstance(data, dict) and ("system" in data or "metrics" in data)


def _override_key(loc: str) -> str | None:
    """The override key a system problem location belongs to."""
    m = re.match(r"^components\.([^.]+)\.(?:parameters|start)\.(.+)$", loc)
    if m:
        return f"{m.group(1)}.{m.group(2)}"
    m = re.match(r"^((?:simulation|record)\.[A-Za-z_]+)", loc)
    return m.group(1) if m else None


def _apply_layers(raw: dict, layers) -> tuple[dict, list]:
    """Apply each layer ``(location, label, overrides)`` key by key; problems located in
    the experiment file."""
    problems = []
    for loc, label, values in layers:
        for key, value in values.items():
            try:
                raw = apply_overrides(raw, {key: value})
            except ConfigError as exc:
                problems += [(f"{loc}.{key}", label + m) for _, m in exc.problems]
    return raw, problems


def _relocate(exc: ConfigError, layers) -> tuple[list, list]:
    """Map each system problem to the override that caused it (the last layer setting
    its key); the others (``system.<location>``) are returned apart."""
    out, elsewhere = [], []
    for loc, msg in exc.problems:
        key = _override_key(loc)
        for lloc, label, values in reversed(layers):
            if key is not None and key in values:
                out.append((f"{lloc}.{key}", label + msg))
                break
        else:
            elsewhere.append((f"system.{loc}" if loc else "system", msg))
    return out, elsewhere


def _check_config(cfg: ExperimentConfig) -> list:
    problems = []
    seen = {}
    for i, c in enumerate(cfg.cases or ()):
        if c.name in seen:
            problems.append((f"cases[{i}].name", f"duplicate case name {c.name!r} (also "
                                                 f"cases[{seen[c.name]}])"))
        seen.setdefault(c.name, i)
        for key in c.paper:
            if key not in _metrics.METRICS:
                problems.append((f"cases[{i}].paper.{key}", f"unknown metric {key!r} "
                                 f"(metrics: {', '.join(_metrics.METRICS)})"))
        for key in c.overrides:
            if key in (cfg.grid or {}):
                problems.append((f"cases[{i}].set.{key}", f"{key!r} is also a grid key"))
            if cfg.montecarlo and key in cfg.montecarlo.parameters:
                problems.append((f"cases[{i}].set.{key}",
                                 f"{key!r} is also a Monte Carlo parameter"))
    for key in cfg.montecarlo.parameters if cfg.montecarlo else ():
        if key in (cfg.grid or {}):
            problems.append((f"montecarlo.parameters.{key}", f"{key!r} is also a grid key"))
    if cfg.plots:
        from orchestrator.results.plot_names import PLOT_NAMES

        for i, name in enumerate(cfg.plots):
            if name not in PLOT_NAMES:
                problems.append((f"plots[{i}]", f"unknown plot {name!r} (plots: "
                                                f"{', '.join(PLOT_NAMES)})"))
    return problems


def _parse(data, source: str) -> ExperimentConfig:
    if not isinstance(data, dict):
        raise ExperimentError([("", f"an experiment must be a mapping, got "
                                    f"{type(data).__name__}")], source)
    if "system" not in data:  # a system file with a `metrics:` key: one case
        system = {k: v for k, v in data.items() if k not in ("metrics", "plots")}
        data = {"name": data.get("name"), "system": system,
                **{k: data[k] for k in ("metrics", "plots") if k in data}}
        data = {k: v for k, v in data.items() if v is not None}
    try:
        cfg = ExperimentConfig.model_validate(data)
    except ValidationError as exc:
        problems = []
        for loc, msg in _pydantic_problems(exc, model=ExperimentConfig):
            loc = loc.removesuffix(".str").removesuffix(".dict[str,any]")
            if loc == "system" and "required" not in msg:
                msg = (f"expected the path of a system file or an inline system mapping "
                       f"(got {data['system']!r})")
            if loc not in (p[0] for p in problems):
                problems.append((loc, msg))
        raise ExperimentError(problems, source) from None
    problems = _check_config(cfg)
    if problems:
        raise ExperimentError(problems, source)
    return cfg


def _base_system(cfg: ExperimentConfig, base_dir: Path) -> tuple[dict, Path, str]:
    """(raw mapping, folder its relative paths resolve against, source name)."""
    if isinstance(cfg.system, dict):
        return cfg.system, base_dir, "system"
    path = Path(cfg.system).expanduser()
    path = path if path.is_absolute() else base_dir / path
    try:
        return read_yaml(path), path.resolve().parent, str(path)
    except ConfigError as exc:
        raise ExperimentError([("system", f"{path}: {m}") for _, m in exc.problems]) from None


def load_experiment(source, overrides: dict | None = None, validate_fmus: bool | None = None,
                    fmu_dir=None) -> Experiment:
    """Load and check an experiment (a YAML path or a mapping, whose relative paths then
    resolve against the current folder): every case resolved against its FMUs. Raises one
    ConfigError (an :class:`ExperimentError`) listing every problem."""
    if isinstance(source, dict):
        data, path, src, base_dir = source, None, "<dict>", Path.cwd()
    else:
        path = Path(source)
        data, src, base_dir = read_yaml(path), str(path), path.resolve().parent
    cfg = _parse(data, src)
    raw_base, sys_dir, sys_src = _base_system(cfg, base_dir)
    name = cfg.name or re.sub(r"[^A-Za-z0-9_.+-]", "_", path.stem if path else "experiment")
    overrides = dict(overrides or {})
    case_cfgs = cfg.cases or [CaseConfig(name=name)]
    problems, cases, ids = [], [], {}
    unplaced: dict[tuple, list] = {}  # system problems not due to one override -> case ids
    checked = validate_fmus
    samples = _mc.draw(cfg.montecarlo) if cfg.montecarlo else None
    for i, cc in enumerate(case_cfgs):
        cloc = f"cases[{i}]" if cfg.cases else "system"
        for point, sample, drawn in _case_points(cfg.grid, samples):
            cid = case_id(cc.name, point)
            if sample is not None:
                cid += "__" + _mc.sample_suffix(sample, drawn)
            label = f"case {cid!r}: "
            layers = [("set", "", cfg.overrides), (f"{cloc}.set", label, cc.overrides),
                      ("grid", label, point), ("montecarlo.parameters", label, drawn),
                      ("overrides", "", overrides)]
            raw, found = _apply_layers(raw_base, layers)
            try:
                system = resolve(parse_config(raw, sys_src), raw=raw, source=sys_src,
                                 base_dir=sys_dir, validate_fmus=checked, fmu_dir=fmu_dir)
            except ConfigError as exc:
                placed, elsewhere = _relocate(exc, layers)
                found += placed
                for p in elsewhere:
                    unplaced.setdefault(p, []).append(cid)
                system = None
            else:
                checked = False  # the FMUs are the same for every case: validated once
                recorded = {f"{a}.{b}" for a, b in system.record}
                for slot, var in (cfg.metrics.variables() if cfg.metrics else {}).items():
                    if var not in recorded:
                        found.append((f"metrics.{slot}", f"{var!r} is not recorded by the "
                                      f"system (add it to record.variables)"))
            if cid in ids:
                found.append((f"{cloc}", f"two cases have the id {cid!r} ({ids[cid]})"))
            ids.setdefault(cid, cloc)
            problems += [p for p in found if p not in problems]
            cases.append(Case(id=cid, name=cc.name,
                              overrides={**cc.overrides, **point, **drawn},
                              grid=point, applied={k: v for _, _, d in layers
                                                   for k, v in d.items()},
                              paper=dict(cc.paper), system=system,
                              description=cc.description, sample=sample))
    for (loc, msg), where in unplaced.items():  # named by case unless every case has it
        label = "" if len(where) == len(cases) else \
            "case(s) " + ", ".join(map(repr, where)) + ": "
        problems.append((loc, label + msg))
    if problems:
        raise ExperimentError(problems, src)
    return Experiment(name=name, path=path, description=cfg.description or "", cases=cases,
                      metrics=cfg.metrics, plots=list(cfg.plots),
                      overrides={**cfg.overrides, **overrides}, config=cfg)


# -- running -------------------------------------------------------------------------------

def summary_row(case: Case, res: RunResult, message: str, spec, wall: float) -> dict:
    s = case.system
    values = _metrics.compute(res.dataframe, spec, record_interval=s.h * s.record_every,
                              horizon=s.stop - s.t0)
    sample = {} if case.sample is None else {"sample": case.sample}
    return {"case": case.id, "name": case.name, **sample, **case.overrides, **values,
            "status": res.status, "message": message, "wall_time_s": wall}


def _summary_frame(rows: list[dict]) -> pd.DataFrame:
    params = []
    for r in rows:
        params += [k for k in r if k not in params]
    fixed = ["case", "name", *_metrics.METRICS, "status", "message", "wall_time_s"]
    columns = ["case", "name"] + [k for k in params if k not in fixed] + fixed[2:]
    return pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)


def _failed_run() -> RunResult:
    return RunResult(status="failed", dataframe=pd.DataFrame({"time": pd.Series(dtype=float)}),
                     failure=None)


def run_experiment(exp: Experiment, out_dir=None, progress: bool = False,
                   fmt: str = "parquet", plots: bool = True, executor="serial",
                   workers: int | None = None, scheduler: str | None = None,
                   resume: bool = False) -> ExperimentResult:
    """Run every case (a failed case is recorded and the others still run) on
    ``executor`` ("serial", "processes", "dask" or an
    :class:`orchestrator.sweep.executors.Executor`, which the caller then closes) with
    ``workers`` workers (default: the CPUs available) and, for dask, the cluster at
    ``scheduler`` (default: a local cluster). With ``out_dir`` (layout:
    :mod:`orchestrator.sweep.store`): each case's time series, ``cases/<id>.parquet`` (fmt
    csv|parquet|both) and its summary part, written as soon as the case finishes; then
    summary.csv/.parquet/.md, comparison.md/.csv (when cases carry ``paper:`` values)
    and, if ``plots``, the experiment's plots in ``plots/``. ``resume``: the cases already
    finished in ``out_dir`` (same id, same configuration) are not run again; their rows
    are read back. ``progress``: a tqdm bar (cases done, failed, time left) on stderr."""
    from tqdm import tqdm

    from orchestrator.sweep.executors import Executor, make_executor, run_case
    from orchestrator.sweep.store import ResultStore, StoredRuns, fingerprint, plain_row

    out = Path(out_dir) if out_dir is not None else None
    if resume and out is None:
        raise ValueError("resume needs the output folder of the interrupted run (out_dir)")
    store = ResultStore(out, fmt) if out is not None else None
    prints = {c.id: fingerprint(c, exp.metrics) for c in exp.cases} if store else {}
    rows = store.prepare(prints, resume) if store else {}
    resumed = [c.id for c in exp.cases if c.id in rows]
    pending = [c for c in exp.cases if c.id not in rows]
    memory, paths, ran = {}, [], []
    failed = sum(r.get("status") != "ok" for r in rows.values())
    own = not isinstance(executor, Executor)
    ex = make_executor(executor, workers, scheduler) if own and pending else executor
    bar = tqdm(total=len(exp.cases), initial=len(resumed), unit="case", file=sys.stderr,
               disable=not progress, dynamic_ncols=True, leave=False, desc=exp.name)
    try:
        bar.set_postfix(failed=failed)
        for i, outcome in (ex.map_unordered(run_case, [(c, exp.metrics) for c in pending])
                           if pending else ()):
            case = pending[i]
            if isinstance(outcome, BaseException):
                # the executor failed (a worker died), not the case: nothing is stored, so
                # --resume runs it again
                row = summary_row(case, _failed_run(), f"executor error: "
                                  f"{type(outcome).__name__}: {outcome}", exp.metrics, math.nan)
                memory[case.id] = _failed_run()
            else:
                row = plain_row(outcome.row)
                if store is not None:
                    paths += store.write(case.id, outcome.result, row, prints[case.id])
                else:
                    memory[case.id] = outcome.result
            rows[case.id] = row
            ran.append(case.id)
            failed += row["status"] != "ok"
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
            if _interrupt.requested() is not None:  # SIGINT/SIGTERM: no further case
                break
    finally:
        bar.close()
        described = ex.describe() if isinstance(ex, Executor) else f"{ex} (nothing to run)"
        if own and isinstance(ex, Executor):
            ex.close()
    summary = _summary_frame([rows[c.id] for c in exp.cases if c.id in rows])
    table = _summary.comparison(exp.cases, summary)
    runs = StoredRuns([c.id for c in exp.cases if c.id in rows], out, memory)
    result = ExperimentResult(exp, summary, runs, table, paths, ran=ran, resumed=resumed,
                              executor=described)
    if out is not None:
        paths += _summary.write_summary(out, summary, table, exp.name, exp.description)
        if plots and exp.plots:
            _plot(result, out / "plots")
    return result


def _plot(result: ExperimentResult, folder: Path) -> None:
    from orchestrator.results.plots import PLOTS

    folder.mkdir(parents=True, exist_ok=True)
    for name in result.experiment.plots:
        try:
            result.paths += [Path(p) for p in PLOTS[name](result, folder)]
        except Exception as exc:  # a broken plot must not lose the results written
            result.plot_errors.append(f"{name}: {type(exc).__name__}: {exc}")


__all__ = ["Case", "CaseConfig", "Experiment", "ExperimentConfig", "ExperimentError",
           "ExperimentResult", "case_id", "grid_points", "is_experiment", "load_experiment",
           "run_experiment", "summary_row"]
