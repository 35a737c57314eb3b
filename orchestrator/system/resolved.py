"""The resolved system: every component with its FMU and model, the checked connections,
the time grid, the stepping order and what is recorded (made by
:func:`orchestrator.system.resolve.resolve`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from orchestrator.system.modelinfo import ModelInfo
from orchestrator.system.schema import LoopsConfig, SolverConfig, SystemConfig


@dataclass(frozen=True)
class Connection:
    src: str
    src_var: str
    dst: str
    dst_var: str
    type: str
    delay: int = 0  # communication points: 1 = the source's value at t_k all through step k
    convert: str | None = None  # "Real": an Integer/Boolean source to a Real input (type)
    factor: float = 1.0  # the input gets factor * source + offset (a Real input)
    offset: float = 0.0
    #: an Integer/Boolean input gets the target of its source's value, (source, target)
    #: pairs sorted (a value not listed passes unchanged); None: no map
    map: tuple[tuple[int, int], ...] | None = None

    @property
    def scaled(self) -> bool:
        """The input gets factor * source + offset with a factor other than 1 or an offset
        other than 0."""
        return self.factor != 1.0 or self.offset != 0.0

    def __str__(self):
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass
class ResolvedComponent:
    name: str
    fmu: Path
    builtin: str | None
    model: ModelInfo
    parameters: dict
    start: dict
    step_multiple: int
    validated: bool
    #: a signals component's table (orchestrator.system.signals.Signals); None for an FMU
    signals: object = None


def step_control_of(system):
    """A system's ``simulation.step_control`` (a variable communication step), or None
    for a fixed step; also None for a stand-in without a ``config`` (the tests' plain
    namespaces)."""
    sim = getattr(getattr(system, "config", None), "simulation", None)
    return getattr(sim, "step_control", None)


@dataclass
class ResolvedSystem:
    """Everything the master needs, checked; ``config`` is the schema object, ``raw`` the
    mapping it came from (written into the result's metadata)."""

    config: SystemConfig
    raw: dict
    source: str
    base_dir: Path
    components: dict[str, ResolvedComponent]
    connections: list[Connection]
    t0: float
    stop: float
    h: float
    n_steps: int
    algorithm: str
    order: list[str]  # Gauss-Seidel order (also the initialisation order)
    dependency_order: list[str]  # topological order of the direct-feedthrough graph
    record: list[tuple[str, str]]  # (instance, variable)
    record_every: int
    feedthrough: dict[str, set[str]] = field(default_factory=dict)  # instance -> inputs
    #: the algebraic loops: (instances, "instance.variable" on its cycles) each
    loops: list[tuple[list[str], list[str]]] = field(default_factory=list)
    #: warnings of the description itself, ``[(location, message)]`` (an SSD's
    #: connectors that have no effect: orchestrator.ssp.flatten.unconnected)
    notes: list = field(default_factory=list)

    def resolved_dict(self) -> dict:
        """The configuration with defaults filled in and paths resolved (for metadata)."""
        d = msgspec.to_builtins(self.config)  # keys as written in YAML (validate)
        default_solver = msgspec.to_builtins(SolverConfig())
        for cd in d["components"].values():  # keys at their defaults stay out: a system
            if cd.get("interface", "") is None:  # without them keeps its fingerprint
                del cd["interface"]
            if cd.get("solver") == default_solver:
                del cd["solver"]
            if cd.get("feedthrough", True) is None:
                del cd["feedthrough"]
        if d["simulation"].get("step_control", "") is None:
            del d["simulation"]["step_control"]
        if self.config.loops == LoopsConfig():  # the issue-15 keys only when not defaults
            d.pop("loops", None)
        for c in d["connections"]:  # factor/offset only on a scaled connection
            if isinstance(c, dict) and (c.get("factor"), c.get("offset")) == (1.0, 0.0):
                del c["factor"], c["offset"]
            if isinstance(c, dict) and c.get("map", 0) is None:  # and map only when given
                del c["map"]
        for name, comp in self.components.items():
            d["components"][name]["signals_path" if comp.signals else "fmu_path"] = \
                str(comp.fmu)
        d["simulation"]["order"] = self.order
        d["simulation"]["n_steps"] = self.n_steps
        d["record"]["variables"] = [f"{i}.{v}" for i, v in self.record]
        d["record"]["every_steps"] = self.record_every
        return d
