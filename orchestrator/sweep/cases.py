"""Experiments as cases: the experiment file's schema, its cases (a list and/or a grid,
times Monte Carlo samples), their ids, and :func:`load_experiment`, which resolves them.

The file format is documented, with an annotated example, in ``docs/experiments.md``.

>>> from orchestrator.sweep.cases import load_experiment
>>> exp = load_experiment("experiments/paper_table1.yaml", overrides={"simulation.stop": 1.0})
>>> [c.id for c in exp.cases]

Overrides are applied to the base system in this order, a later one winning: the
experiment's ``set``, the case's ``set``, the grid point, the Monte Carlo sample, the
caller's ``overrides`` (``gyrobot run --set``). The structure is resolved once for the
whole experiment (:class:`~orchestrator.system.components.ResolveCache`); each case
re-checks its own values. Every problem of the file and of every case is reported at
once in one :class:`ExperimentError`, each with its location in the experiment file
(``cases[1].set.robot.mass``, ``grid.controller.alpha``, ...).
"""

import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from msgspec import Meta
from msgspec import field as struct_field

from orchestrator.errors import ConfigError
from orchestrator.results import metrics as _metrics
from orchestrator.sweep import montecarlo as _mc
from orchestrator.system.components import ResolveCache
from orchestrator.system.overrides import apply_layers, relocate
from orchestrator.system.resolve import resolve
from orchestrator.system.resolved import ResolvedSystem
from orchestrator.system.schema import Number, Value, parse_config
from orchestrator.system.structs import Strict, check, shown
from orchestrator.system.yamlio import read_yaml

#: case and experiment names: used in file names
SafeName = Annotated[str, Meta(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")]
#: a case id longer than this is replaced by ``<name>__<hash>``
MAX_ID = 120


class ExperimentError(ConfigError):
    """Every problem found in an experiment file (a :class:`ConfigError`)."""

    def __init__(self, problems, source: str = "<dict>"):
        super().__init__(problems, source)
        lines = [f"{source}: {len(self.problems)} problem(s) in the experiment:"]
        lines += [f"  {loc or '<top>'}: {msg}" for loc, msg in self.problems]
        self.args = ("\n".join(lines),)


class CaseConfig(Strict, kw_only=True):
    name: SafeName
    description: str | None = None
    #: ``set:`` in the file
    overrides: dict[str, Value] = struct_field(default_factory=dict, name="set")
    paper: dict[str, Number] = struct_field(default_factory=dict)


class ExperimentConfig(Strict, kw_only=True):
    name: SafeName | None = None
    description: str | None = None
    #: the path of a system file, or an inline system mapping
    system: str | dict[str, Any]
    #: ``set:`` in the file
    overrides: dict[str, Value] = struct_field(default_factory=dict, name="set")
    cases: Annotated[list[CaseConfig], Meta(min_length=1)] | None = None
    grid: dict[str, Annotated[list[Value], Meta(min_length=1)]] | None = None
    metrics: _metrics.MetricSpec | None = None
    plots: list[str] = struct_field(default_factory=list)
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
    """A loaded experiment: its cases (each with its resolved system), the metric spec,
    the plots, and the overrides given to every case."""

    name: str
    path: Path | None
    description: str
    cases: list[Case]
    metrics: _metrics.MetricSpec | None
    plots: list[str]
    overrides: dict  # the experiment's `set` then the caller's overrides
    config: ExperimentConfig | None = None
    caller_overrides: dict = field(default_factory=dict)  # gyrobot run --set, apart
    #: the time grid and record interval as the file sets them (before the caller's
    #: overrides): simulation.start/stop/step, record.interval -> value (None: default)
    file_settings: dict = field(default_factory=dict)
    #: a subset run (:func:`select_cases`): {"of": all cases, "case": [...], "limit": N,
    #: "samples": N}; None: every case
    selection: dict | None = None
    excluded: list = field(default_factory=list)  # the ids of the cases not selected


# -- case ids ------------------------------------------------------------------------------

def _id_value(value) -> str:
    text = ("true" if value else "false") if isinstance(value, bool) else \
        repr(value) if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text)


def case_id(name: str, point: dict) -> str:
    """The stable, file-name safe id of a case at a grid point.

    Parameters
    ----------
    name : str
        The case's name.
    point : dict
        The grid point: dotted key -> value (``{}`` without a grid).

    Returns
    -------
    str
        ``name`` plus ``__k=v`` per grid key (k the parameter's name, or the whole dotted
        key when two grid keys share it); ``name__<sha1 of the sorted point>`` when longer
        than :data:`MAX_ID`.
    """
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
    """The points of a grid.

    Parameters
    ----------
    grid : dict or None
        Dotted key -> the list of its values.

    Returns
    -------
    list of dict
        The cartesian product, the last key varying fastest; ``[{}]`` for no grid.
    """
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
    cfg, problems = check(data, ExperimentConfig)
    if problems:
        problems = [(loc, f"expected the path of a system file or an inline system "
                          f"mapping (got {shown(data['system'])})")
                    if loc == "system" and "required" not in msg else (loc, msg)
                    for loc, msg in problems]
        raise ExperimentError(problems, source)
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


def _metric_problems(spec, system: ResolvedSystem) -> list:
    """The metric variables a resolved case does not record."""
    recorded = {f"{a}.{b}" for a, b in system.record}
    return [(f"metrics.{slot}", f"{var!r} is not recorded by the system (add it to "
                                f"record.variables)")
            for slot, var in (spec.variables() if spec else {}).items() if var not in recorded]


@dataclass
class _Base:
    """The base system of an experiment, shared by its cases."""

    raw: dict
    base_dir: Path
    source: str
    validate_fmus: bool | None
    fmu_dir: object
    cache: ResolveCache


def _resolve_case(base: _Base, layers, spec):
    """``(system or None, placed problems, problems at system.<loc>)`` of one case."""
    raw, found = apply_layers(base.raw, layers)
    try:
        system = resolve(parse_config(raw, base.source), raw=raw, source=base.source,
                         base_dir=base.base_dir, validate_fmus=base.validate_fmus,
                         fmu_dir=base.fmu_dir, cache=base.cache)
    except ConfigError as exc:
        placed, elsewhere = relocate(exc, layers)
        return None, found + placed, elsewhere
    return system, found + _metric_problems(spec, system), []


#: a problem shared by more cases than this names the first ones and counts the others
MAX_NAMED_CASES = 3


def _named(ids: list[str]) -> str:
    """``'a', 'b'`` or ``'a', 'b', 'c' and 997 more``."""
    shown = ", ".join(map(repr, ids[:MAX_NAMED_CASES]))
    return shown + (f" and {len(ids) - MAX_NAMED_CASES} more" if len(ids) > MAX_NAMED_CASES
                    else "")


class _Problems:
    """The problems of an experiment's cases, in the order found, each once: a problem of
    one case's layer that other cases share (a Monte Carlo sample's) is listed once."""

    def __init__(self):
        self.found: dict[tuple, list | None] = {}  # (loc, msg) -> case ids, None: plain

    def add(self, problems, cid: str) -> None:
        label = f"case {cid!r}: "
        for loc, msg in problems:
            if msg.startswith(label):
                self.found.setdefault((loc, msg[len(label):]), []).append(cid)
            else:
                self.found.setdefault((loc, msg), None)

    def listed(self) -> list[tuple[str, str]]:
        out = []
        for (loc, msg), ids in self.found.items():
            if ids is None:
                out.append((loc, msg))
            elif len(ids) <= MAX_NAMED_CASES:
                out += [(loc, f"case {cid!r}: {msg}") for cid in ids]
            else:
                out.append((loc, f"cases {_named(ids)}: {msg}"))
        return out


def _cases(cfg: ExperimentConfig, base: _Base, name: str, overrides: dict):
    """``(cases, problems)``: every case of the experiment, resolved."""
    problems, cases, ids = _Problems(), [], {}
    unplaced: dict[tuple, list] = {}  # system problems not due to one override -> case ids
    samples = _mc.draw(cfg.montecarlo) if cfg.montecarlo else None
    for i, cc in enumerate(cfg.cases or [CaseConfig(name=name)]):
        cloc = f"cases[{i}]" if cfg.cases else "system"
        for point, sample, drawn in _case_points(cfg.grid, samples):
            cid = case_id(cc.name, point)
            if sample is not None:
                cid += "__" + _mc.sample_suffix(sample, drawn)
            label = f"case {cid!r}: "
            layers = [("set", "", cfg.overrides), (f"{cloc}.set", label, cc.overrides),
                      ("grid", label, point), ("montecarlo.parameters", label, drawn),
                      ("overrides", "", overrides)]
            system, found, elsewhere = _resolve_case(base, layers, cfg.metrics)
            for p in elsewhere:
                unplaced.setdefault(p, []).append(cid)
            if cid in ids:
                found.append((f"{cloc}", f"two cases have the id {cid!r} ({ids[cid]})"))
            ids.setdefault(cid, cloc)
            problems.add(found, cid)
            cases.append(Case(id=cid, name=cc.name, overrides={**cc.overrides, **point, **drawn},
                              grid=point, applied={k: v for _, _, d in layers
                                                   for k, v in d.items()},
                              paper=dict(cc.paper), system=system,
                              description=cc.description, sample=sample))
    listed = problems.listed()
    for (loc, msg), where in unplaced.items():  # named by case unless every case has it
        label = "" if len(where) == len(cases) else f"case(s) {_named(where)}: "
        listed.append((loc, label + msg))
    return cases, listed


def load_experiment(source, overrides: dict | None = None, validate_fmus: bool | None = None,
                    fmu_dir=None) -> Experiment:
    """Load and check an experiment, every case resolved against its FMUs.

    The structure (FMU files, models, validation, connections, graph, record patterns) is
    resolved once for all cases; each case re-checks its own values.

    Parameters
    ----------
    source : str, pathlib.Path or dict
        An experiment YAML file, or a mapping (its relative paths then resolve against
        the current folder). A system file with a ``metrics:`` key is a one-case
        experiment.
    overrides : dict, optional
        Applied last to every case (``gyrobot run --set``), as in
        :func:`orchestrator.system.overrides.apply_overrides`.
    validate_fmus : bool, optional
        Overrides every component's ``validate`` flag when not None.
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.

    Returns
    -------
    Experiment

    Raises
    ------
    ExperimentError
        One (a :class:`~orchestrator.errors.ConfigError`) listing every problem of the
        file and of every case, located in the experiment file.
    """
    if isinstance(source, dict):
        data, path, src, base_dir = source, None, "<dict>", Path.cwd()
    else:
        path = Path(source)
        data, src, base_dir = read_yaml(path), str(path), path.resolve().parent
    cfg = _parse(data, src)
    raw, sys_dir, sys_src = _base_system(cfg, base_dir)
    base = _Base(raw, sys_dir, sys_src, validate_fmus, fmu_dir, ResolveCache())
    name = cfg.name or re.sub(r"[^A-Za-z0-9_.+-]", "_", path.stem if path else "experiment")
    overrides = dict(overrides or {})
    cases, problems = _cases(cfg, base, name, overrides)
    if problems:
        raise ExperimentError(problems, src)
    return Experiment(name=name, path=path, description=cfg.description or "", cases=cases,
                      metrics=cfg.metrics, plots=list(cfg.plots),
                      overrides={**cfg.overrides, **overrides}, config=cfg,
                      caller_overrides=overrides, file_settings=_file_settings(cfg, raw))


#: the settings whose file values an experiment keeps (the comparison's horizon note)
SETTINGS = ("simulation.start", "simulation.stop", "simulation.step", "record.interval")


def _file_settings(cfg: ExperimentConfig, raw: dict) -> dict:
    """:data:`SETTINGS` -> the value the experiment file gives (its `set`, else the base
    system's), None where neither does."""
    out = {}
    for key in SETTINGS:
        section, _, name = key.partition(".")
        base = raw.get(section) if isinstance(raw.get(section), dict) else {}
        out[key] = cfg.overrides.get(key, base.get(name))
    return out
