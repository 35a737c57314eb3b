"""The system description: its schema (pydantic v2), YAML loading and overrides.

The schema is documented, with an annotated example, in ``docs/system.md``. Checks that
need the FMUs (variables, causalities, types) are in :mod:`orchestrator.system.resolve`; both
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

from orchestrator.errors import ConfigError  # a GyrobotError (orchestrator.errors); re-exported

Value = StrictBool | StrictInt | StrictFloat | StrictStr
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]

#: ``source.variable -> target.variable`` (variable names may be FMI structured names)
CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ComponentConfig(_Strict):
    """One instance: an FMU and the values set on it before initialisation."""

    fmu: str = Field(description="path of an .fmu (relative to the YAML file) or a built-in "
                                 "gyrobot component: gyroscope, reference, robot, controller "
                                 "(FMI 2.0; 'robot@fmi3' for the FMI 3.0 build)")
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


def _step_type(tp, part):
    """The type found at ``part`` (a key or an index) inside ``tp``, or None."""
    import typing

    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        return _step_type(args[0], part)
    if args and origin not in (dict, list, tuple):  # a union: the first member that fits
        for member in args:
            found = _step_type(member, part)
            if found is not None:
                return found
        return None
    if isinstance(tp, type) and issubclass(tp, BaseModel) and isinstance(part, str):
        for name, f in tp.model_fields.items():
            if part in (name, f.alias):
                return f.annotation
        return None
    if origin is dict and isinstance(part, str):
        return args[1] if len(args) == 2 else None
    if origin is list and isinstance(part, int):
        return args[0] if args else None
    return None


def allowed_keys(model, loc) -> list[str]:
    """The keys the schema ``model`` allows in the mapping that holds ``loc`` (a pydantic
    location tuple); [] when unknown. Aliases are given as written in YAML (``set``)."""
    import typing

    tp = model
    for part in loc[:-1]:
        tp = _step_type(tp, part)
        if tp is None:
            return []
    candidates = [tp, *typing.get_args(tp)]
    for c in candidates:
        if typing.get_origin(c) is typing.Annotated:
            c = typing.get_args(c)[0]
        if isinstance(c, type) and issubclass(c, BaseModel):
            return [f.alias or name for name, f in c.model_fields.items()]
    return []


def _pydantic_problems(exc: ValidationError, prefix: str = "",
                       model=None) -> list[tuple[str, str]]:
    """One ``(location, message)`` per problem; ``model`` (the schema class validated)
    lets an unknown key name its near matches (difflib)."""
    import difflib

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
            keys = allowed_keys(model, err["loc"]) if model is not None else []
            close = difflib.get_close_matches(str(err["loc"][-1]), keys, n=3)
            if close:
                msg += f"; did you mean {' or '.join(map(repr, close))}?"
            elif keys:
                msg += f"; allowed: {', '.join(keys)}"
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
        raise ConfigError(_pydantic_problems(exc, model=SystemConfig), source) from None


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key, mark, first):
        super().__init__(f"duplicate key {key!r} (first at line {first.line + 1}); YAML "
                         f"would keep only the last one")
        self.problem, self.problem_mark = str(self), mark


class StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (e.g. two
    instances of the same name: plain YAML silently keeps the last). Like SafeLoader it
    constructs no Python objects: a tag such as ``!!python/object`` is an error."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)  # resolve merge keys (<<) first, as SafeLoader does
            seen = {}
            for key_node, _value in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: SafeLoader reports it
                    break
                if first is not None:
                    raise _DuplicateKey(key, key_node.start_mark, first)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def _yaml_problem(exc: yaml.YAMLError) -> tuple[str, str]:
    """(location, message) of a YAML error: the line and column, and what is wrong."""
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = str(getattr(exc, "problem", None) or exc)
    if isinstance(exc, _DuplicateKey):
        return where, problem
    if "could not determine a constructor for the tag" in problem:
        found = re.search(r"for the tag '(.*)'", problem)
        tag = (found.group(1) if found else "?").replace("tag:yaml.org,2002:", "!!")
        return where, (f"the YAML tag {tag!r} is refused: gyrobot reads plain YAML data "
                       f"only (mappings, lists, strings, numbers, booleans), no tags that "
                       f"construct objects")
    return where, f"not valid YAML: {problem}"


def load_yaml_text(text: str, source: str = "<string>"):
    """Parse YAML ``text`` with :class:`StrictLoader`; a ConfigError names ``source``, the
    line and the problem (a duplicate key, a refused tag, a syntax error)."""
    try:
        return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError([_yaml_problem(exc)], source) from None
    except RecursionError:
        raise ConfigError([("", "not valid YAML: nested too deeply")], source) from None


def read_yaml(path) -> dict:
    """The YAML file ``path`` (:func:`load_yaml_text`); a ConfigError names the file and
    the problem: unreadable, not UTF-8 text, empty, not YAML, a key given twice, a tag.
    An SSP 1.0 ``.ssp`` / ``.ssd`` path gives its system's mapping (orchestrator.ssp)."""
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        from orchestrator.ssp.read import read_ssd

        return read_ssd(path)[0]
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError([("", f"cannot read the file: {exc.strerror or exc}")],
                          str(path)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError([("", f"not a YAML text file (not UTF-8: byte {exc.start})")],
                          str(path)) from None
    data = load_yaml_text(text, str(path))
    if data is None:
        raise ConfigError([("", "the file is empty (a system needs at least 'components' "
                                "and 'simulation'; docs/system.md)")], str(path))
    return data


def apply_overrides(data: dict, overrides: dict | None) -> dict:
    """A copy of the raw mapping with ``overrides`` applied. Keys are dotted paths:
    ``instance.name`` sets a parameter (or, for an input, a start value) of a component,
    ``simulation.step`` / ``record.interval`` a setting, e.g.
    ``{"robot.m": 12.0, "simulation.stop": 2.0}``."""
    data = copy.deepcopy(data)
    if not isinstance(data, dict):
        return data  # not a mapping: parse_config reports it
    problems = []
    for key, value in (overrides or {}).items():
        head, _, rest = str(key).partition(".")
        if not rest:
            problems.append((f"overrides.{key}", "expected 'instance.variable' or "
                                                 "'simulation.key' / 'record.key'"))
            continue
        comps = data.get("components") or {}
        comps = comps if isinstance(comps, dict) else {}  # not a mapping: the schema says so
        if head in comps:
            comp = comps[head]
            if not isinstance(comp, dict):
                continue  # the schema reports the component's own type problem
            starts = comp.get("start")
            section = "start" if isinstance(starts, dict) and rest in starts else "parameters"
            if not isinstance(comp.setdefault(section, {}), dict):
                continue
            comp[section][rest] = value
        elif head in ("simulation", "record"):
            if isinstance(data.setdefault(head, {}), dict):
                data[head][rest] = value
        else:
            allowed = ", ".join([str(c) for c in comps] + ["simulation", "record"])
            problems.append((f"overrides.{key}", f"unknown component or section {head!r} "
                                                 f"(allowed: {allowed})"))
    if problems:
        raise ConfigError(problems, "<overrides>")
    return data
