"""The system description: its schema (pydantic v2), YAML loading and overrides.

The schema is documented, with an annotated example, in ``docs/system.md``. Checks that
need the FMUs (variables, causalities, types) are in :mod:`orchestrator.validate`; both
collect every problem and raise one :class:`ConfigError` listing them all, each with its
location (``components.robot.parameters.m``, ``connections[3]``, ...).
"""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
)

Value = StrictBool | StrictInt | StrictFloat | StrictStr
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]

#: ``source.variable -> target.variable`` (variable names may be FMI structured names)
CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")


class ConfigError(ValueError):
    """Every problem found in a system description; ``problems`` is a list of
    ``(location, message)`` pairs, ``source`` the file (or ``"<dict>"``)."""

    def __init__(self, problems, source: str = "<dict>"):
        self.problems = list(problems)
        self.source = source
        lines = [f"{source}: {len(self.problems)} problem(s) in the system description:"]
        lines += [f"  {loc or '<top>'}: {msg}" for loc, msg in self.problems]
        super().__init__("\n".join(lines))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ComponentConfig(_Strict):
    """One instance: an FMU and the values set on it before initialisation."""

    fmu: str = Field(description="path of an .fmu (relative to the YAML file) or a built-in "
                                 "gyrobot component: gyroscope, reference, robot, controller")
    parameters: dict[str, Value] = Field(default_factory=dict,
                                         description="parameter name -> value")
    start: dict[str, Value] = Field(default_factory=dict,
                                    description="input name -> start value")
    step_multiple: int = Field(1, ge=1, description="the FMU steps every n base steps, "
                                                    "with step n*h (decimation)")
    validate_fmu: bool = Field(True, alias="validate",
                               description="check the FMU with fmpy.validation first")

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class SimulationConfig(_Strict):
    start: StrictFloat | StrictInt = 0.0
    stop: StrictFloat | StrictInt
    step: StrictFloat | StrictInt = Field(gt=0)
    algorithm: Literal["jacobi-libcosim", "gauss-seidel", "jacobi"] = "gauss-seidel"
    order: list[str] | None = Field(None, description="Gauss-Seidel stepping order "
                                                      "(default: from the connection graph)")


class RecordConfig(_Strict):
    variables: list[str] | None = Field(None, description="instance.variable names or "
                                                          "patterns; default: every output")
    interval: StrictFloat | StrictInt | None = Field(None, gt=0, description="seconds, a "
                                                     "multiple of the step; default: the step")


class SystemConfig(_Strict):
    """A whole system: the schema's root."""

    name: str | None = None
    description: str | None = None
    components: dict[Name, ComponentConfig] = Field(min_length=1)
    connections: list[str] = Field(default_factory=list)
    simulation: SimulationConfig
    record: RecordConfig = Field(default_factory=RecordConfig)

    @field_validator("connections")
    @classmethod
    def _syntax(cls, value):
        bad = [f"connections[{i}]: {c!r}" for i, c in enumerate(value) if not CONNECTION.match(c)]
        if bad:
            raise ValueError("expected 'instance.variable -> instance.variable': "
                             + "; ".join(bad))
        return value


def _loc(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _pydantic_problems(exc: ValidationError, prefix: str = "") -> list[tuple[str, str]]:
    problems = []
    for err in exc.errors():
        loc = _loc(err["loc"])
        # drop pydantic's union-member tags (e.g. "...m.str") from the location
        for tag in (".bool", ".int", ".float", ".str"):
            if loc.endswith(tag) and err["type"].endswith("_type"):
                loc = loc[: -len(tag)]
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key (a typo?)"
        elif err["type"] == "missing":
            msg = "required key is missing"
        if "input" in err and err["type"] not in ("missing", "extra_forbidden"):
            msg += f" (got {err['input']!r})"
        problems.append((prefix + loc, msg))
    # a union of strict types reports one line per member: keep one per location
    seen, unique = set(), []
    for loc, msg in problems:
        if loc not in seen:
            seen.add(loc)
            unique.append((loc, msg))
    return unique


def parse_config(data, source: str = "<dict>") -> SystemConfig:
    """Validate the raw mapping ``data`` against the schema (every problem at once)."""
    if not isinstance(data, dict):
        raise ConfigError([("", f"the system description must be a mapping, "
                                f"got {type(data).__name__}")], source)
    try:
        return SystemConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_pydantic_problems(exc), source) from None


def read_yaml(path) -> dict:
    """``yaml.safe_load`` of ``path``; a ConfigError names the file and the YAML problem.
    An SSP 1.0 ``.ssp`` / ``.ssd`` path gives its system's mapping (orchestrator.ssp)."""
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        from .ssp import read_ssd

        return read_ssd(path)[0]
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError([("", f"cannot read the file: {exc.strerror or exc}")],
                          str(path)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError([(where, f"not valid YAML: {getattr(exc, 'problem', exc)}")],
                          str(path)) from None
    return {} if data is None else data


def apply_overrides(data: dict, overrides: dict | None) -> dict:
    """A copy of the raw mapping with ``overrides`` applied. Keys are dotted paths:
    ``instance.name`` sets a parameter (or, for an input, a start value) of a component,
    ``simulation.step`` / ``record.interval`` a setting, e.g.
    ``{"robot.m": 12.0, "simulation.stop": 2.0}``."""
    data = copy.deepcopy(data)
    problems = []
    for key, value in (overrides or {}).items():
        head, _, rest = str(key).partition(".")
        if not rest:
            problems.append((f"overrides.{key}", "expected 'instance.variable' or "
                                                 "'simulation.key' / 'record.key'"))
            continue
        comps = data.get("components") or {}
        if isinstance(comps, dict) and head in comps:
            comp = comps[head]
            section = "start" if rest in (comp.get("start") or {}) else "parameters"
            comp.setdefault(section, {})
            comp[section][rest] = value
        elif head in ("simulation", "record"):
            data.setdefault(head, {})[rest] = value
        else:
            allowed = ", ".join(list(comps) + ["simulation", "record"])
            problems.append((f"overrides.{key}", f"unknown component or section {head!r} "
                                                 f"(allowed: {allowed})"))
    if problems:
        raise ConfigError(problems, "<overrides>")
    return data
