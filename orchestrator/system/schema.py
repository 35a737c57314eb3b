"""The system description's schema (pydantic v2) and its problems, located.

The schema is documented, with an annotated example, in ``docs/system.md``.
:func:`parse_config` validates a raw mapping (as read by :mod:`orchestrator.system.yamlio`)
and raises one :class:`~orchestrator.errors.ConfigError` listing every problem, each with
its location (``components.robot.parameters.m``, ``connections[3]``, ...). Checks that
need the FMUs are in :mod:`orchestrator.system.resolve`.
"""

from __future__ import annotations

import difflib
import re
import typing
from typing import Annotated, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    Tag,
    ValidationError,
    field_validator,
)
from pydantic_core import PydanticCustomError

from orchestrator.errors import ConfigError
from orchestrator.interrupt import CASE_TIMEOUT, STEP_TIMEOUT

Value = StrictBool | StrictInt | StrictFloat | StrictStr
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]

#: ``source.variable -> target.variable`` (variable names may be FMI structured names)
CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")
#: the error type of a connection that does not match :data:`CONNECTION`
CONNECTION_SYNTAX = "connection_syntax"


def _connection_syntax(text: str) -> str:
    if not CONNECTION.match(text):
        raise PydanticCustomError(CONNECTION_SYNTAX, "{text} is not a connection: expected "
                                  "'source.output -> target.input'", {"text": repr(text)})
    return text


#: one connection, ``"source.output -> target.input"``
Connection = Annotated[str, AfterValidator(_connection_syntax)]


class ConnectionOptions(BaseModel):
    """A connection with options: ``{connection: "a.y -> b.u", delay: 1}`` (the input holds
    its source's value at t_k all through step k, so it breaks an algebraic loop),
    ``convert: Real`` (an Integer or Boolean source feeds a Real input)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    connection: Connection
    delay: Literal[0, 1] = Field(0, description="communication points of delay (0 or 1)")
    convert: Literal["Real"] | None = Field(None, description="Real: an Integer or Boolean "
                                            "source's value, as a float, to a Real input")
    factor: float = Field(1.0, description="the Real input gets factor * source + offset "
                          "(SSP's LinearTransformation, a unit conversion)")
    offset: float = Field(0.0, description="added after the factor [the input's unit]")
    map: tuple[tuple[int, int], ...] | None = Field(
        None, description="an Integer or Boolean input gets the target of its source's "
        "value, {source: target, ...} (a value not listed passes unchanged; Booleans as "
        "true/false or 1/0): SSP's Integer- and BooleanMappingTransformation")

    @field_validator("map", mode="before")
    @classmethod
    def _map_pairs(cls, value):
        """``{source: target}`` (YAML) as (source, target) pairs: the model stays
        hashable; a list of pairs is taken as it is."""
        return tuple(value.items()) if isinstance(value, dict) else value


def connection_text(item) -> str:
    """The ``"source.output -> target.input"`` of a connection entry (text or mapping)."""
    return item.connection if isinstance(item, ConnectionOptions) else item


def connection_delay(item) -> int:
    """The delay of a connection entry (0 for a plain one)."""
    return item.delay if isinstance(item, ConnectionOptions) else 0


def connection_convert(item) -> str | None:
    """The conversion a connection entry asks for (None for a plain one)."""
    return item.convert if isinstance(item, ConnectionOptions) else None


def connection_map(item) -> tuple[tuple[int, int], ...] | None:
    """The ``map`` of a connection entry as sorted (source, target) pairs, without the
    pairs that map a value to itself (None for none)."""
    table = item.map if isinstance(item, ConnectionOptions) else None
    pairs = tuple(sorted((int(s), int(t)) for s, t in dict(table or ()).items() if s != t))
    return pairs or None


def connection_linear(item) -> tuple[float, float]:
    """``(factor, offset)`` of a connection entry ((1.0, 0.0) for a plain one)."""
    return (item.factor, item.offset) if isinstance(item, ConnectionOptions) else (1.0, 0.0)


#: the tags of the two forms of a connection entry (left out of error locations)
CONNECTION_KINDS = ("connection-text", "connection-options")

#: one entry of ``connections``: the text, or a mapping with ``connection`` and options
ConnectionEntry = Annotated[
    Annotated[Connection, Tag(CONNECTION_KINDS[0])]
    | Annotated[ConnectionOptions, Tag(CONNECTION_KINDS[1])],
    Discriminator(lambda v: CONNECTION_KINDS[isinstance(v, dict | ConnectionOptions)])]


def _file_stem(text: str) -> str:
    """A system's ``name`` names its result files: a file stem, never a path."""
    if not text or text in (".", "..") or any(c in text for c in "/\\\0") or \
            (len(text) > 1 and text[1] == ":"):
        raise PydanticCustomError(
            "file_stem", "{text} is not a file name: the name of the result files must not "
            "hold a path separator, be '.' or '..', or be a path", {"text": repr(text[:80])})
    return text


#: a system's name: the stem of its result files
FileStem = Annotated[str, AfterValidator(_file_stem)]

#: the most characters of a given value a problem message repeats
MAX_SHOWN = 200


def shown(value) -> str:
    """``repr(value)``, cut to :data:`MAX_SHOWN` characters (a message never prints an
    unbounded input: a YAML alias bomb expands to megabytes)."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else \
        f"{text[:MAX_SHOWN]}... ({len(text)} characters)"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


#: the FMI interfaces a component may run through (``interface:``)
INTERFACES = ("co-simulation", "model-exchange")
#: the integrators of a Model Exchange component (``solver.method``): CVODE (BDF, fmpy's
#: SUNDIALS; stiff problems) and scipy's explicit Runge-Kutta pairs
ME_METHODS = ("cvode", "rk45", "dop853")


class SolverConfig(_Strict):
    """The integrator of a Model Exchange component (orchestrator.cosim.me)."""

    method: Literal[ME_METHODS] = Field(ME_METHODS[0], description="cvode (stiff), rk45, "
                                        "dop853 (explicit)")
    rtol: StrictFloat | StrictInt = Field(1e-6, gt=0, description="relative tolerance")
    atol: StrictFloat | StrictInt | None = Field(None, gt=0, description="absolute "
                                                 "tolerance; default rtol x each state's "
                                                 "nominal value")
    max_step: StrictFloat | StrictInt | None = Field(None, gt=0, description="largest "
                                                     "internal step [s]; default: none")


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
    interface: Literal[INTERFACES] | None = Field(None, description="co-simulation or "
                                                  "model-exchange; default: co-simulation "
                                                  "where the FMU has it, else model-exchange")
    solver: SolverConfig = Field(default_factory=SolverConfig, description="the integrator "
                                 "of a model-exchange component")
    feedthrough: bool | None = Field(None, description="false: assert that no output depends "
                                     "directly on an input (overrides the model description)")

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


#: the ways a signals component evaluates a Real column between two rows of its table
INTERPOLATIONS = ("linear", "hold")


class SignalsConfig(_Strict):
    """A signals component: outputs driven by a time table (CSV), no FMU."""

    signals: str = Field(description="CSV file (relative to the system file): first column "
                                     "'time' [s], not decreasing; one column per output")
    interpolation: Literal[INTERPOLATIONS] = Field(
        INTERPOLATIONS[0], description="Real columns connected to continuous inputs: linear "
                                       "between rows, or hold (zero-order hold); other "
                                       "columns are always held")


#: the tags of the two kinds of component, as pydantic inserts them into error locations
COMPONENT_KINDS = {"fmu-component": ComponentConfig, "signals-component": SignalsConfig}


def _component_kind(value) -> str:
    signals = isinstance(value, SignalsConfig) or isinstance(value, dict) and "signals" in value
    return "signals-component" if signals else "fmu-component"


#: one entry of ``components``: an FMU, or a signals component (it has a ``signals:`` key)
Component = Annotated[Annotated[ComponentConfig, Tag("fmu-component")]
                      | Annotated[SignalsConfig, Tag("signals-component")],
                      Discriminator(_component_kind)]


class StepControlConfig(_Strict):
    """An error-controlled communication step (orchestrator.cosim.stepcontrol): step
    doubling with rollback; defaults of the steps there."""

    tolerance: StrictFloat | StrictInt = Field(1e-4, gt=0, description="local error "
                                               "allowed per step, relative to 1 + |y|")
    min_step: StrictFloat | StrictInt | None = Field(None, gt=0, description="[s]; default "
                                                     "simulation.step / 1000")
    max_step: StrictFloat | StrictInt | None = Field(None, gt=0, description="[s]; default "
                                                     "(stop - start) / 10")
    initial_step: StrictFloat | StrictInt | None = Field(None, gt=0, description="[s]; "
                                                         "default simulation.step")
    output: Literal["steps", "grid"] = Field("steps", description="rows at the steps taken, "
                                             "or on the fixed grid of record.interval")


class SimulationConfig(_Strict):
    start: StrictFloat | StrictInt = 0.0
    stop: StrictFloat | StrictInt
    step: StrictFloat | StrictInt = Field(gt=0)
    algorithm: Literal["jacobi-libcosim", "gauss-seidel", "jacobi"] = "gauss-seidel"
    order: list[str] | None = Field(None, description="Gauss-Seidel stepping order "
                                                      "(default: from the connection graph)")
    step_timeout: StrictFloat | StrictInt = Field(
        STEP_TIMEOUT, ge=0, description="seconds one FMI call may take (0: no limit)")
    case_timeout: StrictFloat | StrictInt = Field(
        CASE_TIMEOUT, ge=0, description="seconds a whole run may take (0: no limit)")
    step_control: StepControlConfig | None = Field(None, description="a variable, "
                                                   "error-controlled step (default: fixed)")


class RecordConfig(_Strict):
    variables: list[str] | None = Field(None, description="instance.variable names or "
                                                          "patterns; default: every output")
    interval: StrictFloat | StrictInt | None = Field(None, gt=0, description="seconds, a "
                                                     "multiple of the step; default: the step")


#: the defaults of ``loops:`` (docs/system.md, "Algebraic loops")
LOOP_TOLERANCE, LOOP_MAX_ITERATIONS, LOOP_ACCELERATIONS = 1e-10, 100, ("aitken", "none")
#: how a loop is iterated: refreshes at a communication point, or its step redone
LOOP_METHODS = ("refresh", "redo-step")


class LoopsConfig(_Strict):
    """How algebraic loops are solved at each communication point."""

    tolerance: StrictFloat | StrictInt = Field(
        LOOP_TOLERANCE, gt=0, description="converged when every loop input changes by at "
                                          "most tolerance * (1 + |value|)")
    max_iterations: int = Field(LOOP_MAX_ITERATIONS, ge=1,
                                description="fixed-point iterations before the run fails")
    acceleration: Literal[LOOP_ACCELERATIONS] = Field(
        LOOP_ACCELERATIONS[0], description="aitken (dynamic relaxation) or none (plain "
                                           "fixed-point iteration)")
    method: Literal[LOOP_METHODS] = Field(
        LOOP_METHODS[0], description="refresh (the loop's FMUs' inputs set and outputs read "
                                     "again at each communication point, no step) or "
                                     "redo-step (the loop's FMUs stepped, rolled back and "
                                     "stepped again until the inputs held over the step equal "
                                     "their sources at its end; needs canGetAndSetFMUstate)")


class SystemConfig(_Strict):
    """A whole system: the schema's root."""

    name: FileStem | None = None
    description: str | None = None
    components: dict[Name, Component] = Field(min_length=1)
    connections: list[ConnectionEntry] = Field(default_factory=list)
    simulation: SimulationConfig
    record: RecordConfig = Field(default_factory=RecordConfig)
    loops: LoopsConfig = Field(default_factory=LoopsConfig)


def _loc(loc) -> str:
    out = ""
    for part in _untagged(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _untagged(loc) -> tuple:
    """``loc`` without the component-kind tags pydantic inserts (:data:`COMPONENT_KINDS`)."""
    return tuple(part for part in loc if part not in COMPONENT_KINDS
                 and part not in CONNECTION_KINDS)


def _step_type(tp, part):
    """The type found at ``part`` (a key or an index) inside ``tp``, or None."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        return _step_type(args[0], part)
    if args and origin not in (dict, list, tuple):  # a union: the member tagged ``part``,
        for member in args:                         # else the first member that fits
            if isinstance(member, type) and issubclass(member, BaseModel) and any(
                    typing.get_origin(f.annotation) is typing.Literal
                    and part in typing.get_args(f.annotation)
                    for f in member.model_fields.values()):
                return member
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
    """The keys a schema allows in the mapping that holds a location.

    Parameters
    ----------
    model : type
        A pydantic model class (the schema's root, e.g. :class:`SystemConfig`).
    loc : tuple
        A pydantic error location (keys and list indices).

    Returns
    -------
    list of str
        The keys allowed beside ``loc[-1]``, aliases as written in YAML (``set``);
        ``[]`` when unknown.
    """
    tagged = [i for i, part in enumerate(loc) if part in COMPONENT_KINDS]
    if tagged:  # inside one kind of component: that kind's keys
        model, loc = COMPONENT_KINDS[loc[tagged[-1]]], loc[tagged[-1] + 1:]
    tp = model
    for part in loc[:-1]:
        tp = _step_type(tp, part)
        if tp is None:
            return []
    candidates = [tp, *typing.get_args(tp)]
    while typing.get_origin(candidates[0]) is typing.Annotated:  # a union of kinds
        candidates = [*typing.get_args(candidates[0]), *candidates[1:]]
    candidates += [m for c in list(candidates) for m in typing.get_args(c)]
    for c in candidates:
        if typing.get_origin(c) is typing.Annotated:
            c = typing.get_args(c)[0]
        if isinstance(c, type) and issubclass(c, BaseModel):
            return [f.alias or name for name, f in c.model_fields.items()]
    return []


def _without_tags(loc: tuple, data) -> tuple:
    """``loc`` without the tags of tagged unions: a part that is not a key of the mapping
    it indexes but one of its values (``montecarlo.parameters.robot.m.uniform.low``: the
    mapping's ``dist: uniform``)."""
    out = []
    for part in loc:
        if isinstance(data, dict) and part not in data and part in data.values():
            continue
        out.append(part)
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            data = None
    return tuple(out)


def pydantic_problems(exc: ValidationError, prefix: str = "",
                      model=None, data=None) -> list[tuple[str, str]]:
    """The problems of a pydantic validation error, one per location.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The error raised by ``model.model_validate``.
    prefix : str, optional
        Prepended to every location.
    model : type, optional
        The schema class validated: lets an unknown key name its near matches (difflib)
        or the keys allowed.
    data : object, optional
        The data validated: lets a location drop the tags pydantic puts in it for a
        tagged union (``robot.m.uniform.low`` -> ``robot.m.low``).

    Returns
    -------
    list of (str, str)
        ``(location, message)`` pairs, one per location.
    """
    problems = []
    for err in exc.errors():
        given = err.get("input")
        loc = _loc(_without_tags(err["loc"], data) if data is not None else err["loc"])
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
        elif err["type"] == "value_error":  # a validator's own words, not "Value error, ..."
            msg = str(err.get("ctx", {}).get("error", msg))
        if "input" in err and err["type"] not in ("missing", "extra_forbidden",
                                                  CONNECTION_SYNTAX, "file_stem") \
                and not isinstance(given, dict):  # a mapping: the location names it
            msg += f" (got {shown(err['input'])})"
        problems.append((prefix + loc, msg))
    # a union of strict types reports one line per member: keep one per location
    seen, unique = set(), []
    for loc, msg in problems:
        if loc not in seen:
            seen.add(loc)
            unique.append((loc, msg))
    return unique


def parse_config(data, source: str = "<dict>") -> SystemConfig:
    """Validate a raw system mapping against the schema.

    Parameters
    ----------
    data : dict
        The system description as read from YAML or SSP.
    source : str, optional
        The file name the problems are reported against.

    Returns
    -------
    SystemConfig
        The frozen schema object.

    Raises
    ------
    ConfigError
        Every problem at once, each with its location.
    """
    if not isinstance(data, dict):
        raise ConfigError([("", f"the system description must be a mapping, "
                                f"got {type(data).__name__}")], source)
    try:
        return SystemConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(pydantic_problems(exc, model=SystemConfig, data=data),
                          source) from None
