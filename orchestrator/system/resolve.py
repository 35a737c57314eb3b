"""Checks that need the FMUs, and the resolved system the master runs.

:func:`resolve` takes a schema-valid :class:`~orchestrator.system.config.SystemConfig`, finds
and reads every FMU (building gyrobot's built-in components on demand), and checks
what the schema cannot: unknown components and variables, a connection whose source
is not an output or whose target is not an input, type mismatches, a target connected
twice, parameters of the wrong type, a step that does not divide the horizon (a
rational test), record patterns that match nothing, the stepping order, algebraic
loops of direct feedthrough. Every problem is collected; one
:class:`~orchestrator.system.config.ConfigError` lists them all.
"""

from __future__ import annotations

import difflib
import fnmatch
import math
import re
import zipfile
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from orchestrator.system.config import (
    CONNECTION,
    ConfigError,
    SystemConfig,
    parse_config,
    read_yaml,
)
from orchestrator.system.modelinfo import NUMERIC_TYPES, ModelInfo, read_model_info

#: relative tolerance of the "whole number of steps" test for values that are not short
#: decimals (e.g. computed in Python: 0.1 + 0.2)
STEP_RTOL = 1e-9
#: the largest record buffer (rows x variables x 8 bytes) a run may allocate
MAX_RECORD_BYTES = 4 * 2**30


@dataclass(frozen=True)
class Connection:
    src: str
    src_var: str
    dst: str
    dst_var: str
    type: str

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

    def resolved_dict(self) -> dict:
        """The configuration with defaults filled in and paths resolved (for metadata)."""
        d = self.config.model_dump(mode="json", by_alias=True)
        for name, comp in self.components.items():
            d["components"][name]["fmu_path"] = str(comp.fmu)
        d["simulation"]["order"] = self.order
        d["simulation"]["n_steps"] = self.n_steps
        d["record"]["variables"] = [f"{i}.{v}" for i, v in self.record]
        d["record"]["every_steps"] = self.record_every
        return d


def _a(word: str) -> str:
    """``word`` with its indefinite article ("an input", "a parameter")."""
    return ("an " if word[:1] in "aeiou" else "a ") + word


def _suggest(name, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def _finite(value) -> float:
    """``float(value)``, inf for a number too large for a float."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def whole_steps(span: float, h: float) -> tuple[int | None, float]:
    """``(n, ratio)``: n = span/h when it is a whole number (exactly as decimals, e.g.
    Fraction('10') / Fraction('0.001'), or within STEP_RTOL), else ``None``."""
    ratio = Fraction(repr(float(span))) / Fraction(repr(float(h))) if span >= 0 else Fraction(-1)
    if ratio.denominator == 1:
        return int(ratio), float(ratio)
    r = float(span) / float(h)
    n = round(r)
    if n >= 1 and abs(r - n) <= STEP_RTOL * n:
        return n, r
    return None, r


def _check_value(var, value) -> str | None:
    """A message when ``value`` cannot be given to FMU variable ``var``."""
    ok = {
        "Real": isinstance(value, (int, float)) and not isinstance(value, bool),
        "Integer": isinstance(value, int) and not isinstance(value, bool),
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }.get(var.type, False)
    if not ok:
        return (f"{value!r} ({type(value).__name__}) is not a valid {var.type} value for "
                f"{var.name}")
    if var.type == "Real":
        try:
            finite = math.isfinite(float(value))
        except OverflowError:
            finite = False
        if not finite:
            return f"{var.name}={value!r} is not a finite Real value"
    if var.type == "Integer" and not -2**31 <= value < 2**31:
        return f"{var.name}={value!r} does not fit an FMI Integer (32 bits)"
    lo, hi = getattr(var, "min", None), getattr(var, "max", None)
    if var.type in ("Real", "Integer") and ((lo is not None and value < lo)
                                            or (hi is not None and value > hi)):
        allowed = (f"[{lo:g}, {hi:g}]" if lo is not None and hi is not None else
                   f">= {lo:g}" if lo is not None else f"<= {hi:g}")
        return (f"{var.name}={value!r} is outside its allowed range {allowed} (the FMU's "
                f"min/max{f', unit {var.unit}' if var.unit else ''})")
    return None


#: a built-in component in a given FMI version: ``gyroscope@fmi3`` (``@fmi2`` is the default)
BUILTIN_VERSION = re.compile(r"^([A-Za-z_]\w*)@fmi(\d+)$")


def builtin_spec(fmu: str) -> tuple[str, int] | None:
    """``(component, fmi)`` when ``fmu`` names a built-in component: ``"gyroscope"`` ->
    ``("gyroscope", 2)``, ``"gyroscope@fmi3"`` -> ``("gyroscope", 3)``; ``None`` for a
    path. Raises ValueError for an unknown component or FMI version before ``@fmi``."""
    from fmus import COMPONENTS

    if fmu in COMPONENTS:
        return fmu, 2
    m = BUILTIN_VERSION.match(fmu)
    if m is None:
        return None
    comp, fmi = m.group(1), int(m.group(2))
    if comp not in COMPONENTS:
        raise ValueError(f"{fmu!r}: unknown built-in component {comp!r} (built-in: "
                         f"{', '.join(COMPONENTS)}){_suggest(comp, COMPONENTS)}")
    if fmi not in (2, 3):
        raise ValueError(f"{fmu!r}: FMI {fmi} is not built (allowed: {comp}@fmi2, "
                         f"{comp}@fmi3)")
    return comp, fmi


def _resolve_fmu(name: str, fmu: str, base_dir: Path, problems, fmu_dir=None):
    """(path, builtin name) of the component's FMU, or (None, None) after a problem. A
    built-in FMI 3.0 FMU (``name@fmi3``) goes to ``fmu_dir/fmi3`` when ``fmu_dir`` is given
    (FMI 2.0 and 3.0 FMUs have the same file names), else to ``default_out_dir(3)``."""
    from fmus import COMPONENTS

    loc = f"components.{name}.fmu"
    try:
        spec = builtin_spec(fmu)
    except ValueError as exc:
        problems.append((loc, str(exc)))
        return None, None
    if spec is not None:
        comp, fmi = spec
        out = fmu_dir if fmu_dir is None or fmi == 2 else Path(fmu_dir) / "fmi3"
        try:
            from fmus.builder.build import fmu_path

            return Path(fmu_path(comp, out, fmi=fmi)), comp
        except Exception as exc:  # BuildError, or a component still missing its sources
            problems.append((loc, f"cannot build the built-in component {fmu!r}: {exc}"))
            return None, None
    path = Path(fmu).expanduser()
    if not path.is_absolute():
        path = (base_dir / path).resolve()
    if not path.is_file():
        problems.append((loc, f"FMU file not found: {path} (a path relative to the system "
                              f"file, or a built-in component: {', '.join(COMPONENTS)}; "
                              f"'<component>@fmi3' for its FMI 3.0 build)"))
        return None, None
    if not zipfile.is_zipfile(path):
        problems.append((loc, f"cannot read FMU {path}: not a zip archive (an .fmu is a zip "
                              f"file with a modelDescription.xml)"))
        return None, None
    return path, None


def _read_model(name, path, problems, cache):
    from orchestrator.errors import FMUArchiveError
    from orchestrator.system.fmufile import check_archive, fmi_version, platform_problem

    if path in cache:
        return cache[path]
    try:
        check_archive(path)  # path traversal: refused before anything is read or extracted
        version = fmi_version(path)
        if version not in ("2.0", "3.0"):  # before fmpy parses it as FMI 1.0 or else
            raise FMUArchiveError(f"{path} is an FMI {version} FMU; FMI 2.0 and 3.0 are "
                                  f"supported")
        info = read_model_info(path)
    except FMUArchiveError as exc:
        problems.append((f"components.{name}.fmu", str(exc)))
        info = None
    except Exception as exc:
        problems.append((f"components.{name}.fmu", f"cannot read FMU {path}: {exc}"))
        info = None
    else:
        if info.fmi_version not in ("2.0", "3.0"):
            problems.append((f"components.{name}.fmu", f"{path} is an FMI {info.fmi_version} "
                                                      f"FMU; FMI 2.0 and 3.0 are supported"))
            info = None
        elif "modelIdentifier" not in info.capabilities:
            problems.append((f"components.{name}.fmu", f"{path} has no Co-Simulation "
                                                      f"interface (a Model Exchange-only FMU?"
                                                      f" gyrobot runs Co-Simulation FMUs)"))
            info = None
        else:
            msg = platform_problem(path, info.fmi_version, info.capabilities["modelIdentifier"])
            if msg:
                problems.append((f"components.{name}.fmu", msg))
                info = None
    cache[path] = info
    return info


def _fmpy_validation(name, path, problems, cache):
    if ("valid", path) not in cache:
        from fmpy.validation import validate_fmu

        try:
            cache[("valid", path)] = list(validate_fmu(str(path)))
        except Exception as exc:  # pragma: no cover - fmpy reports problems as a list
            cache[("valid", path)] = [str(exc)]
    found = cache[("valid", path)]
    if found:
        shown = "; ".join(str(p) for p in found[:5]) + (" ..." if len(found) > 5 else "")
        problems.append((f"components.{name}.fmu", f"{path} fails fmpy validation "
                                                  f"({len(found)} problem(s)): {shown}; set "
                                                  f"'validate: false' to use it anyway"))


def _topological(nodes, edges, priority):
    """Kahn's algorithm, ties broken by ``priority``; returns (order, leftover nodes)."""
    indeg = {n: 0 for n in nodes}
    for bs in edges.values():
        for b in bs:
            indeg[b] += 1
    ready = sorted((n for n in nodes if indeg[n] == 0), key=priority)
    order = []
    while ready:
        n = ready.pop(0)
        order.append(n)
        for b in sorted(edges.get(n, ()), key=priority):
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
                ready.sort(key=priority)
    return order, [n for n in nodes if n not in order]


def _find_cycle(edges, nodes):
    """One cycle of the directed graph restricted to ``nodes`` (a list), or []."""
    nodes = set(nodes)
    colour = {}

    def dfs(n, stack):
        colour[n] = 1
        stack.append(n)
        for m in edges.get(n, ()):
            if m not in nodes:
                continue
            if colour.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in colour:
                found = dfs(m, stack)
                if found:
                    return found
        stack.pop()
        colour[n] = 2
        return []

    for n in sorted(nodes):
        if n not in colour:
            found = dfs(n, [])
            if found:
                return found
    return []


def resolve(config: SystemConfig, raw: dict | None = None, source: str = "<dict>",
            base_dir: Path | str | None = None, validate_fmus: bool | None = None,
            fmu_dir=None, models: dict[str, ModelInfo] | None = None) -> ResolvedSystem:
    """Check ``config`` against its FMUs; ``validate_fmus`` (if not None) overrides every
    component's ``validate`` flag; ``models`` (instance -> ModelInfo) stands in for the FMUs
    of mock slaves. Raises one ConfigError with every problem."""
    problems: list[tuple[str, str]] = []
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    cache: dict = {}
    comps: dict[str, ResolvedComponent] = {}

    for name, cc in config.components.items():
        if models and name in models:
            path, builtin, info, validated = Path(f"<mock {name}>"), None, models[name], False
        else:
            path, builtin = _resolve_fmu(name, cc.fmu, base_dir, problems, fmu_dir)
            if path is None:
                continue
            info = _read_model(name, path, problems, cache)
            if info is None:
                continue
            validated = cc.validate_fmu if validate_fmus is None else validate_fmus
        if validated:
            _fmpy_validation(name, path, problems, cache)
        comps[name] = ResolvedComponent(name, path, builtin, info, dict(cc.parameters),
                                        dict(cc.start), cc.step_multiple, validated)
        for section, allowed in (("parameters", ("parameter",)), ("start", ("input",))):
            for key, value in getattr(cc, section).items():
                loc = f"components.{name}.{section}.{key}"
                var = info.variables.get(key)
                if var is None:
                    problems.append((loc, f"{name} ({info.model_name}) has no variable "
                                          f"{key!r}{_suggest(key, info.variables)}"))
                    continue
                if var.causality not in allowed:
                    other = "start" if var.causality == "input" else "parameters"
                    hint = f"; set it under '{other}'" if var.causality in ("input",
                                                                             "parameter") else ""
                    problems.append((loc, f"{name}.{key} is {_a(var.causality)}, not "
                                          f"{_a(allowed[0])}{hint}"))
                    continue
                if var.variability == "constant":
                    problems.append((loc, f"{name}.{key} is a constant and cannot be set"))
                    continue
                msg = _check_value(var, value)
                if msg:
                    problems.append((loc, msg))

    # -- connections --------------------------------------------------------------------------
    connections: list[Connection] = []
    targets: dict[tuple[str, str], int] = {}
    for i, text in enumerate(config.connections):
        loc = f"connections[{i}]"
        m = CONNECTION.match(text)
        src, sv, dst, dv = m.groups()
        ok = True
        ends = []
        for role, inst, var, want in (("source", src, sv, "output"),
                                      ("target", dst, dv, "input")):
            if inst not in config.components:
                known = ", ".join(config.components)
                problems.append((loc, f"{text!r}: unknown component {inst!r} (components: "
                                      f"{known}){_suggest(inst, config.components)}"))
                ok = False
                continue
            if inst not in comps:
                ok = False  # its FMU already failed
                continue
            info = comps[inst].model
            v = info.variables.get(var)
            if v is None:
                problems.append((loc, f"{text!r}: {inst} ({info.model_name}) has no variable "
                                      f"{var!r}{_suggest(var, info.variables)}"))
                ok = False
                continue
            if v.causality != want:
                problems.append((loc, f"{text!r}: the {role} {inst}.{var} is "
                                      f"{_a(v.causality)}, not {_a(want)}"))
                ok = False
            ends.append(v)
        if ok and len(ends) == 2:
            a, b = ends
            if a.type != b.type:
                problems.append((loc, f"{text!r}: type mismatch: {src}.{sv} is {a.type}, "
                                      f"{dst}.{dv} is {b.type}"))
                ok = False
            elif a.type not in NUMERIC_TYPES:
                problems.append((loc, f"{text!r}: {a.type} variables cannot be connected "
                                      f"(Real, Integer and Boolean can)"))
                ok = False
        key = (dst, dv)
        if key in targets:
            problems.append((loc, f"{text!r}: the target {dst}.{dv} is already connected by "
                                  f"connections[{targets[key]}] "
                                  f"({config.connections[targets[key]]!r}); an input takes "
                                  f"one source"))
            ok = False
        else:
            targets[key] = i
        if ok:
            connections.append(Connection(src, sv, dst, dv, ends[0].type))

    # -- time grid ----------------------------------------------------------------------------
    sim = config.simulation
    t0, stop, h = (_finite(v) for v in (sim.start, sim.stop, sim.step))
    n_steps = 0
    bad_times = [(k, v) for k, v in (("start", sim.start), ("stop", sim.stop), ("step", sim.step),
                                     ("interval", config.record.interval))
                 if v is not None and not math.isfinite(_finite(v))]
    for key, value in bad_times:
        problems.append((f"{'record' if key == 'interval' else 'simulation'}.{key}",
                         f"{key}={value!r} is not a finite number of seconds"))
    if bad_times:
        stop = t0  # no time grid to check further
    if not stop > t0:
        if not bad_times:
            problems.append(("simulation.stop", f"stop={stop!r} must be greater than "
                                                f"start={t0!r}"))
    elif h > stop - t0:
        problems.append(("simulation.step", f"the step {h!r} is larger than the horizon "
                                            f"stop - start = {stop - t0!r} s"))
    else:
        n, ratio = whole_steps(stop - t0, h)
        if n is None:
            problems.append(("simulation.step", f"the step {h!r} does not divide the horizon: "
                                                f"(stop - start) / step = ({stop!r} - {t0!r}) / "
                                                f"{h!r} = {ratio:.12g} steps, not a whole "
                                                f"number"))
        else:
            n_steps = n
    if n_steps:
        for name, cc in config.components.items():
            if n_steps % cc.step_multiple:
                problems.append((f"components.{name}.step_multiple",
                                 f"step_multiple={cc.step_multiple} does not divide the "
                                 f"{n_steps} steps of the horizon"))
    record_every = 1
    rec = config.record
    if rec.interval is not None and n_steps:
        n, ratio = whole_steps(float(rec.interval), h)
        if n is None:
            problems.append(("record.interval", f"interval={rec.interval!r} is not a whole "
                                                f"number of steps h={h!r} ({ratio:.12g})"))
        elif n_steps % n:
            problems.append(("record.interval", f"interval={rec.interval!r} ({n} steps) does "
                                                f"not divide the {n_steps} steps of the "
                                                f"horizon"))
        else:
            record_every = n

    # -- recorded variables -------------------------------------------------------------------
    record: list[tuple[str, str]] = []
    patterns = rec.variables if rec.variables is not None else ["*"]
    for i, pat in enumerate(patterns):
        inst_pat, dot, var_pat = pat.partition(".")
        if not dot and pat != "*":
            problems.append((f"record.variables[{i}]", f"{pat!r}: expected "
                                                       f"'instance.variable' (patterns allowed)"))
            continue
        if pat == "*":
            var_pat = "*"
        wild = any(c in pat for c in "*?[")
        hits = []
        for name, comp in comps.items():
            if not fnmatch.fnmatchcase(name, inst_pat):
                continue
            for v in comp.model.variables.values():
                if v.type not in NUMERIC_TYPES:
                    if not wild and v.name == var_pat:
                        problems.append((f"record.variables[{i}]", f"{pat!r} is a {v.type}; "
                                                                   f"only Real, Integer and "
                                                                   f"Boolean are recorded"))
                    continue
                if v.causality == "independent":  # FMI 3.0 time: the result's time column
                    if not wild and v.name == var_pat:
                        problems.append((f"record.variables[{i}]", f"{pat!r} is the FMU's "
                                                                   f"independent variable; "
                                                                   f"the time column holds "
                                                                   f"it"))
                    continue
                if wild and v.causality != "output":
                    continue
                if fnmatch.fnmatchcase(v.name, var_pat):
                    hits.append((name, v.name))
        if not hits and not any(loc == f"record.variables[{i}]" for loc, _ in problems):
            if inst_pat in config.components and inst_pat not in comps:
                continue  # its FMU failed already
            if wild and len(comps) < len(config.components):
                continue  # a pattern that may match the outputs of an FMU that failed
            problems.append((f"record.variables[{i}]", f"{pat!r} matches no variable "
                                                       f"(wildcards match outputs only)"))
        for hit in hits:
            if hit not in record:
                record.append(hit)
    n_bytes = (n_steps // record_every + 1) * max(1, len(record)) * 8 if n_steps else 0
    if n_bytes > MAX_RECORD_BYTES:
        problems.append(("record.interval", f"the record would hold {n_steps // record_every + 1}"
                                            f" rows x {len(record)} variables "
                                            f"({n_bytes / 2**30:.3g} GiB, more than "
                                            f"{MAX_RECORD_BYTES / 2**30:g} GiB): set a longer "
                                            f"record.interval or fewer record.variables"))

    # -- direct feedthrough, ordering, algebraic loops ---------------------------------------
    names = list(config.components)
    prio = {n: i for i, n in enumerate(names)}.get
    feedthrough = {n: set() for n in comps}
    for n, comp in comps.items():
        for out in (v.name for v in comp.model.variables.values() if v.causality == "output"):
            feedthrough[n].update(comp.model.feedthrough_inputs(out))
    # variable graph: output -> input (connection), input -> output (feedthrough)
    var_edges: dict[str, set[str]] = {}
    for c in connections:
        var_edges.setdefault(f"{c.src}.{c.src_var}", set()).add(f"{c.dst}.{c.dst_var}")
    for n, comp in comps.items():
        for out in (v.name for v in comp.model.variables.values() if v.causality == "output"):
            for inp in comp.model.feedthrough_inputs(out):
                var_edges.setdefault(f"{n}.{inp}", set()).add(f"{n}.{out}")
    cycle = _find_cycle(var_edges, list(var_edges))
    fmu_edges: dict[str, set[str]] = {n: set() for n in comps}
    for c in connections:
        if c.dst_var in feedthrough.get(c.dst, ()) and c.src != c.dst:
            fmu_edges[c.src].add(c.dst)
    dependency_order = list(comps)
    if cycle:
        problems.append(("connections", "algebraic loop of direct feedthrough: "
                                        + " -> ".join(cycle)
                         + " (break it with an FMU without direct feedthrough)"))
    elif comps:
        order_, left = _topological(list(comps), fmu_edges, prio)
        if left:
            problems.append(("connections", "the FMUs " + ", ".join(left) + " form a loop of "
                             "direct feedthrough at the FMU level (not between variables); "
                             "give simulation.order explicitly"))
        else:
            dependency_order = order_

    order = dependency_order
    if sim.order is not None:
        unknown = [n for n in sim.order if n not in config.components]
        missing = [n for n in config.components if n not in sim.order]
        dup = sorted({n for n in sim.order if sim.order.count(n) > 1})
        if unknown or missing or dup:
            parts = ([f"unknown {unknown}"] if unknown else []) + \
                    ([f"missing {missing}"] if missing else []) + \
                    ([f"repeated {dup}"] if dup else [])
            problems.append(("simulation.order", "must name every component once: "
                             + "; ".join(parts)))
        else:
            order = list(sim.order)
    if sim.order is not None and sim.algorithm != "gauss-seidel":
        problems.append(("simulation.order", "an order is only used by gauss-seidel"))

    if problems:
        raise ConfigError(problems, source)
    return ResolvedSystem(config=config, raw=raw if raw is not None else {}, source=source,
                          base_dir=base_dir, components=comps, connections=connections, t0=t0,
                          stop=stop, h=h, n_steps=n_steps, algorithm=sim.algorithm, order=order,
                          dependency_order=dependency_order, record=record,
                          record_every=record_every, feedthrough=feedthrough)


def load_system(source, overrides: dict | None = None, validate_fmus: bool | None = None,
                fmu_dir=None, models: dict[str, ModelInfo] | None = None) -> ResolvedSystem:
    """Load and check a system: ``source`` is a YAML file path, an SSP 1.0 ``.ssp`` archive
    or ``.ssd`` file (:mod:`orchestrator.ssp`), or an already-loaded mapping (relative FMU
    paths then resolve against the current folder). ``overrides`` as in
    :func:`orchestrator.system.config.apply_overrides`. Raises ConfigError with every problem."""
    from orchestrator.system.config import apply_overrides

    if isinstance(source, dict):
        raw, name, base = source, "<dict>", Path.cwd()
    elif Path(source).suffix.lower() in (".ssp", ".ssd"):  # SSP 1.0 (orchestrator.ssp)
        from orchestrator.ssp.read import read_ssd

        raw, base = read_ssd(source)
        name = str(source)
    else:
        path = Path(source)
        raw, name, base = read_yaml(path), str(path), path.resolve().parent
    raw = apply_overrides(raw, overrides) if overrides else raw
    config = parse_config(raw, name)
    return resolve(config, raw=raw, source=name, base_dir=base, validate_fmus=validate_fmus,
                   fmu_dir=fmu_dir, models=models)
