"""The system description's schema (msgspec Structs) and its problems, located.

The schema is documented, with an annotated example, in ``docs/system.md``.
:func:`parse_config` checks a raw mapping (as read by :mod:`orchestrator.system.yamlio`)
with :func:`orchestrator.system.structs.check` and raises one
:class:`~orchestrator.errors.ConfigError` listing every problem, each with its location
(``components.robot.parameters.m``, ``connections[3]``, ...). Checks that need the FMUs
are in :mod:`orchestrator.system.resolve`.
"""

import re
from typing import Annotated, Literal

from msgspec import Meta, field

from orchestrator.errors import ConfigError
from orchestrator.interrupt import CASE_TIMEOUT, STEP_TIMEOUT
from orchestrator.system.structs import After, Choose, Strict, check, shown

#: a parameter's or a start value's value (strict: a string is never a number)
Value = bool | int | float | str
#: a number: an integer stays an integer
Number = int | float
#: a component's name: an identifier
Name = Annotated[str, Meta(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]


def positive(*, ge: bool = False):
    """A number > 0 (``ge``: >= 0), an integer staying an integer."""
    bound = {"ge": 0} if ge else {"gt": 0}
    return Annotated[int, Meta(**bound)] | Annotated[float, Meta(**bound)]


Positive = positive()
NonNegative = positive(ge=True)

#: ``source.variable -> target.variable`` (variable names may be FMI structured names)
CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")


def _connection_syntax(text: str) -> str:
    if not CONNECTION.match(text):
        raise ValueError(f"{shown(text)} is not a connection: expected "
                         f"'source.output -> target.input'")
    return text


#: one connection, ``"source.output -> target.input"``
Connection = Annotated[str, After(_connection_syntax)]


def _pairs(value):
    """``{source: target}`` (YAML) or a list of pairs as a tuple of (source, target)
    integer pairs (a Boolean as 0 or 1): the Struct stays hashable."""
    pairs = value.items() if isinstance(value, dict) else value
    return tuple((int(s), int(t)) for s, t in pairs)


#: a value of an Integer or Boolean mapping (true/false or 1/0 for a Boolean)
_Mapped = bool | int


class ConnectionOptions(Strict, kw_only=True):
    """A connection with options: ``{connection: "a.y -> b.u", delay: 1}`` (the input holds
    its source's value at t_k all through step k, so it breaks an algebraic loop),
    ``convert: Real`` (an Integer or Boolean source feeds a Real input)."""

    connection: Connection
    #: communication points of delay (0 or 1)
    delay: Literal[0, 1] = 0
    #: Real: an Integer or Boolean source's value, as a float, to a Real input
    convert: Literal["Real"] | None = None
    #: the Real input gets factor * source + offset (SSP's LinearTransformation, a unit
    #: conversion)
    factor: float = 1.0
    #: added after the factor [the input's unit]
    offset: float = 0.0
    #: an Integer or Boolean input gets the target of its source's value, {source: target,
    #: ...} (a value not listed passes unchanged; Booleans as true/false or 1/0): SSP's
    #: Integer- and BooleanMappingTransformation
    map: Annotated[dict[_Mapped, _Mapped] | list[tuple[_Mapped, _Mapped]],
                   After(_pairs)] | None = None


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


def _connection_kind(value):
    return ConnectionOptions if isinstance(value, dict) else Connection


#: one entry of ``connections``: the text, or a mapping with ``connection`` and options
ConnectionEntry = Annotated[str | ConnectionOptions, Choose(_connection_kind)]


def _file_stem(text: str) -> str:
    """A system's ``name`` names its result files: a file stem, never a path."""
    if not text or text in (".", "..") or any(c in text for c in "/\\\0") or \
            (len(text) > 1 and text[1] == ":"):
        raise ValueError(f"{shown(text[:80])} is not a file name: the name of the result "
                         f"files must not hold a path separator, be '.' or '..', or be a "
                         f"path")
    return text


#: a system's name: the stem of its result files
FileStem = Annotated[str, After(_file_stem)]

#: the FMI interfaces a component may run through (``interface:``)
INTERFACES = ("co-simulation", "model-exchange")
#: the integrators of a Model Exchange component (``solver.method``): CVODE (BDF, fmpy's
#: SUNDIALS; stiff problems) and scipy's explicit Runge-Kutta pairs
ME_METHODS = ("cvode", "rk45", "dop853")


class SolverConfig(Strict, kw_only=True):
    """The integrator of a Model Exchange component (orchestrator.cosim.me)."""

    #: cvode (stiff), rk45, dop853 (explicit)
    method: Literal[ME_METHODS] = ME_METHODS[0]
    #: relative tolerance
    rtol: Positive = 1e-6
    #: absolute tolerance; default rtol x each state's nominal value
    atol: Positive | None = None
    #: largest internal step [s]; default: none
    max_step: Positive | None = None


class ComponentConfig(Strict, kw_only=True):
    """One instance: an FMU and the values set on it before initialisation."""

    #: path of an .fmu (relative to the YAML file) or a built-in gyrobot component:
    #: gyroscope, reference, robot, controller (FMI 2.0; 'robot@fmi3' for the FMI 3.0
    #: build)
    fmu: str
    #: parameter name -> value
    parameters: dict[str, Value] = field(default_factory=dict)
    #: input name -> start value
    start: dict[str, Value] = field(default_factory=dict)
    #: the FMU steps every n base steps, with step n*h (decimation)
    step_multiple: Annotated[int, Meta(ge=1)] = 1
    #: check the FMU with fmpy.validation first (``validate:`` in YAML)
    validate_fmu: bool = field(default=True, name="validate")
    #: co-simulation or model-exchange; default: co-simulation where the FMU has it, else
    #: model-exchange
    interface: Literal[INTERFACES] | None = None
    #: the integrator of a model-exchange component
    solver: SolverConfig = field(default_factory=SolverConfig)
    #: false: assert that no output depends directly on an input (overrides the model
    #: description)
    feedthrough: bool | None = None


#: the ways a signals component evaluates a Real column between two rows of its table
INTERPOLATIONS = ("linear", "hold")


class SignalsConfig(Strict, kw_only=True):
    """A signals component: outputs driven by a time table (CSV), no FMU."""

    #: CSV file (relative to the system file): first column 'time' [s], not decreasing;
    #: one column per output
    signals: str
    #: Real columns connected to continuous inputs: linear between rows, or hold
    #: (zero-order hold); other columns are always held
    interpolation: Literal[INTERPOLATIONS] = INTERPOLATIONS[0]


def _component_kind(value):
    return SignalsConfig if isinstance(value, dict) and "signals" in value else ComponentConfig


#: one entry of ``components``: an FMU, or a signals component (it has a ``signals:`` key)
Component = Annotated[ComponentConfig | SignalsConfig, Choose(_component_kind)]


class StepControlConfig(Strict, kw_only=True):
    """An error-controlled communication step (orchestrator.cosim.stepcontrol): step
    doubling with rollback; defaults of the steps there."""

    #: local error allowed per step, relative to 1 + |y|
    tolerance: Positive = 1e-4
    #: [s]; default simulation.step / 1000
    min_step: Positive | None = None
    #: [s]; default (stop - start) / 10
    max_step: Positive | None = None
    #: [s]; default simulation.step
    initial_step: Positive | None = None
    #: rows at the steps taken, or on the fixed grid of record.interval
    output: Literal["steps", "grid"] = "steps"


class SimulationConfig(Strict, kw_only=True):
    """The time grid [s], the master algorithm and the supervision's time limits."""

    start: Number = 0.0
    stop: Number
    step: Positive
    algorithm: Literal["jacobi-libcosim", "gauss-seidel", "jacobi"] = "gauss-seidel"
    #: Gauss-Seidel stepping order (default: from the connection graph)
    order: list[str] | None = None
    #: seconds one FMI call may take (0: no limit)
    step_timeout: NonNegative = STEP_TIMEOUT
    #: seconds a whole run may take (0: no limit)
    case_timeout: NonNegative = CASE_TIMEOUT
    #: a variable, error-controlled step (default: fixed)
    step_control: StepControlConfig | None = None


class RecordConfig(Strict, kw_only=True):
    """What is recorded, and how often."""

    #: instance.variable names or patterns; default: every output
    variables: list[str] | None = None
    #: seconds, a multiple of the step; default: the step
    interval: Positive | None = None


#: the defaults of ``loops:`` (docs/system.md, "Algebraic loops")
LOOP_TOLERANCE, LOOP_MAX_ITERATIONS, LOOP_ACCELERATIONS = 1e-10, 100, ("aitken", "none")
#: how a loop is iterated: refreshes at a communication point, or its step redone
LOOP_METHODS = ("refresh", "redo-step")


class LoopsConfig(Strict, kw_only=True):
    """How algebraic loops are solved at each communication point."""

    #: converged when every loop input changes by at most tolerance * (1 + |value|)
    tolerance: Positive = LOOP_TOLERANCE
    #: fixed-point iterations before the run fails
    max_iterations: Annotated[int, Meta(ge=1)] = LOOP_MAX_ITERATIONS
    #: aitken (dynamic relaxation) or none (plain fixed-point iteration)
    acceleration: Literal[LOOP_ACCELERATIONS] = LOOP_ACCELERATIONS[0]
    #: refresh (the loop's FMUs' inputs set and outputs read again at each communication
    #: point, no step) or redo-step (the loop's FMUs stepped, rolled back and stepped again
    #: until the inputs held over the step equal their sources at its end; needs
    #: canGetAndSetFMUstate)
    method: Literal[LOOP_METHODS] = LOOP_METHODS[0]


class SystemConfig(Strict, kw_only=True):
    """A whole system: the schema's root."""

    name: FileStem | None = None
    description: str | None = None
    components: Annotated[dict[Name, Component], Meta(min_length=1)]
    connections: list[ConnectionEntry] = field(default_factory=list)
    simulation: SimulationConfig
    record: RecordConfig = field(default_factory=RecordConfig)
    loops: LoopsConfig = field(default_factory=LoopsConfig)


def parse_config(data, source: str = "<dict>") -> SystemConfig:
    """Check a raw system mapping against the schema.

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
    config, problems = check(data, SystemConfig)
    if problems:
        raise ConfigError(problems, source)
    return config
