"""Checks that need the FMUs, each a small named function returning its problems, and
:func:`resolve`, which runs them all and builds the :class:`ResolvedSystem`.

:func:`resolve` takes a schema-valid :class:`~orchestrator.system.schema.SystemConfig`,
finds and reads every FMU (building gyrobot's built-in components on demand), and checks
what the schema cannot: unknown components and variables, a connection whose source is
not an output or whose target is not an input, type mismatches, arrays and Clocks, a
target connected twice, values of the wrong type, outside min/max or not among a String's
choices, a step that does not divide the horizon (a rational test), record patterns that
match nothing, the stepping order, algebraic loops of direct feedthrough. Every problem
is collected; one :class:`~orchestrator.errors.ConfigError` lists them all.

Resolve once: a :class:`ResolveCache` shared by several systems of one structure (the
cases of an experiment) keeps what depends on the structure alone (the FMU files, their
models and validation, the connections, the feedthrough graph, the recorded variables);
each system then re-checks only its own values and time grid. The result is the same as a
resolve without the cache."""

from __future__ import annotations

import math
from pathlib import Path

from orchestrator.errors import ConfigError
from orchestrator.ssp.names import NOTES_KEY
from orchestrator.system.builtin import suggest
from orchestrator.system.components import ResolveCache, resolve_components
from orchestrator.system.graph import (
    algebraic_loops,
    condensed_order,
    feedthrough_inputs,
    fmu_edges,
    variable_edges,
)
from orchestrator.system.interface import MODEL_EXCHANGE, chosen_interface
from orchestrator.system.modelinfo import CONVERTIBLE_TO_REAL, ModelInfo, not_transferred
from orchestrator.system.record import check_record, check_record_interval, record_size_problem
from orchestrator.system.resolved import Connection, ResolvedSystem
from orchestrator.system.schema import (
    CONNECTION,
    SignalsConfig,
    SystemConfig,
    connection_convert,
    connection_delay,
    connection_linear,
    connection_map,
    connection_text,
    parse_config,
)
from orchestrator.system.units import connection_units
from orchestrator.system.values import a, finite, whole_steps
from orchestrator.system.yamlio import read_yaml


# -- connections -------------------------------------------------------------------------------
def _connection_end(config, comps, text, role, inst, var, want):
    """``(variable or None, problems, ok)`` of one end of a connection."""
    if inst not in config.components:
        known = ", ".join(config.components)
        return None, [(f"{text!r}: unknown component {inst!r} (components: {known})"
                       f"{suggest(inst, config.components)}")], False
    if inst not in comps:
        return None, [], False  # its FMU already failed
    info = comps[inst].model
    v = info.variables.get(var)
    if v is None:
        return None, [(f"{text!r}: {inst} ({info.model_name}) has no variable {var!r}"
                       f"{suggest(var, info.variables)}")], False
    if v.causality != want:
        return v, [f"{text!r}: the {role} {inst}.{var} is {a(v.causality)}, not {a(want)}"], \
            False
    return v, [], True


def _types_problem(text, src, sv, dst, dv, ends, convert=None) -> str | None:
    """Why the ends' types cannot be connected (None when they can): an end the master
    does not transfer (an array, a Clock), a ``convert: Real`` on other types than it
    takes, or a type mismatch (with the key to use when ``convert: Real`` would do)."""
    x, y = ends
    for end, v in ((f"{src}.{sv}", x), (f"{dst}.{dv}", y)):
        why = not_transferred(v)
        if why:
            return f"{text!r}: {end}: {why}"
    if convert == "Real":
        if x.type in CONVERTIBLE_TO_REAL and y.type == "Real":
            return None
        return (f"{text!r}: convert: Real takes a source of type "
                f"{', '.join(CONVERTIBLE_TO_REAL)} to a Real target; {src}.{sv} is "
                f"{x.type}, {dst}.{dv} is {y.type}")
    if x.type != y.type:
        hint = (f"; to pass the {x.type} value as a float, give the connection "
                f"'convert: Real': {{connection: {text}, convert: Real}}"
                if x.type in CONVERTIBLE_TO_REAL and y.type == "Real" else
                "; only the same types connect (and convert: Real takes "
                + ", ".join(CONVERTIBLE_TO_REAL) + " to Real)")
        return f"{text!r}: type mismatch: {src}.{sv} is {x.type}, {dst}.{dv} is {y.type}" \
            + hint
    return None


def _linear_problem(text, target, delay: int, linear) -> str | None:
    """Why ``factor``/``offset`` cannot apply to a connection (a non-Real target, a delay)."""
    if linear == (1.0, 0.0):
        return None
    if target.type != "Real":
        return f"{text!r}: factor/offset apply to a Real input; the target is {target.type}"
    if delay:
        return f"{text!r}: factor/offset and delay cannot be combined on one connection"
    return None


def _map_problem(text, ends, item) -> str | None:
    """Why ``map`` cannot apply to a connection: not between two Integer or two Boolean
    variables, a Boolean map of values other than 0/1, a 32-bit overflow, combined with
    ``delay``, ``convert`` or ``factor``/``offset``."""
    table = connection_map(item)
    if table is None:
        return None
    x, y = ends
    if not x.type == y.type in ("Integer", "Boolean"):
        return (f"{text!r}: map applies between two Integer or two Boolean variables; the "
                f"source is {x.type}, the target {y.type}")
    allowed = (0, 1) if y.type == "Boolean" else range(-2**31, 2**31)
    bad = [v for pair in table for v in pair if v not in allowed]
    if bad:
        return (f"{text!r}: map: {bad[0]} is not a {y.type} value"
                + (" (true, false, 1, 0)" if y.type == "Boolean" else " (32 bits)"))
    if connection_delay(item) or connection_convert(item) or \
            connection_linear(item) != (1.0, 0.0):
        return f"{text!r}: map cannot be combined with delay, convert or factor/offset"
    return None


def check_connections(config: SystemConfig, comps: dict) -> tuple[list, list]:
    """The connections, checked against the components' models.

    Parameters
    ----------
    config : SystemConfig
    comps : dict
        Instance -> ResolvedComponent (those whose FMU could be read).

    Returns
    -------
    connections : list of Connection
        The valid ones.
    problems : list of (str, str)
        At ``connections[i]``: an unknown component or variable, a source that is not an
        output, a target that is not an input, a type mismatch, an end the master does not
        transfer (an FMI 3.0 array or Clock), a target connected twice.
    """
    connections, problems, targets = [], [], {}
    for i, item in enumerate(config.connections):
        loc, text = f"connections[{i}]", connection_text(item)
        src, sv, dst, dv = CONNECTION.match(text).groups()
        ok, ends = True, []
        for role, inst, var, want in (("source", src, sv, "output"),
                                      ("target", dst, dv, "input")):
            v, found, fine = _connection_end(config, comps, text, role, inst, var, want)
            problems += [(loc, m) for m in found]
            ok = ok and fine
            if v is not None:
                ends.append(v)
        if ok and len(ends) == 2:
            msg = _types_problem(text, src, sv, dst, dv, ends, connection_convert(item)) or \
                _linear_problem(text, ends[1], connection_delay(item),
                                connection_linear(item)) or _map_problem(text, ends, item)
            linear = connection_linear(item)
            if not msg and linear == (1.0, 0.0) and ends[0].type == ends[1].type == "Real":
                linear, msg = connection_units(text, ends, (comps[src].model, comps[dst].model))
                msg = msg or _linear_problem(text, ends[1], connection_delay(item), linear)
            if msg:
                problems.append((loc, msg))
                ok = False
        if (dst, dv) in targets:
            j = targets[(dst, dv)]
            problems.append((loc, f"{text!r}: the target {dst}.{dv} is already connected by "
                                  f"connections[{j}] "
                                  f"({connection_text(config.connections[j])!r}); an input "
                                  f"takes one source"))
            ok = False
        else:
            targets[(dst, dv)] = i
        if ok:
            connections.append(Connection(src, sv, dst, dv, ends[1].type,
                                          connection_delay(item), connection_convert(item),
                                          *linear, connection_map(item)))
    return connections, problems


# -- time grid ---------------------------------------------------------------------------------
def check_horizon(config: SystemConfig) -> tuple[tuple[float, float, float, int], list]:
    """The time grid: start, stop, step and the number of steps.

    Parameters
    ----------
    config : SystemConfig

    Returns
    -------
    (t0, stop, h, n_steps) : (float, float, float, int)
        Seconds; ``n_steps`` is 0 when the grid is invalid.
    problems : list of (str, str)
        A time that is not finite, stop <= start, a step larger than or not dividing the
        horizon, a ``step_multiple`` not dividing the steps.
    """
    sim, problems = config.simulation, []
    t0, stop, h = (finite(v) for v in (sim.start, sim.stop, sim.step))
    bad = [(k, v) for k, v in (("start", sim.start), ("stop", sim.stop), ("step", sim.step),
                               ("interval", config.record.interval))
           if v is not None and not math.isfinite(finite(v))]
    for key, value in bad:
        problems.append((f"{'record' if key == 'interval' else 'simulation'}.{key}",
                         f"{key}={value!r} is not a finite number of seconds"))
    n_steps = 0
    if bad:
        stop = t0  # no time grid to check further
    elif not stop > t0:
        problems.append(("simulation.stop", f"stop={stop!r} must be greater than start={t0!r}"))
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
    for name, cc in config.components.items() if n_steps else ():
        if n_steps % getattr(cc, "step_multiple", 1):
            problems.append((f"components.{name}.step_multiple",
                             f"step_multiple={cc.step_multiple} does not divide the "
                             f"{n_steps} steps of the horizon"))
    return (t0, stop, h, n_steps), problems


# -- graph and order ---------------------------------------------------------------------------
def check_graph(config: SystemConfig, comps: dict, connections) -> tuple[tuple, list]:
    """Direct feedthrough: algebraic loops and the FMUs' dependency order.

    Parameters
    ----------
    config : SystemConfig
    comps : dict
        Instance -> ResolvedComponent.
    connections : list of Connection

    Returns
    -------
    (feedthrough, dependency_order, loops) : (dict, list, list)
        Instance -> the inputs fed through (none for a ``feedthrough: false``
        component); a topological order of the FMU graph with each algebraic loop as one
        node (ties in the order of ``components``); the loops
        (:func:`~orchestrator.system.graph.algebraic_loops`), solved by the master
        (docs/system.md, "Algebraic loops").
    problems : list of (str, str)
        At ``connections``: a loop through a non-Real connection, a decimated FMU or a
        signals component, or a loop at the FMU level (not between variables).
    """
    models = {n: c.model for n, c in comps.items()}
    prio = {n: i for i, n in enumerate(config.components)}.get
    none = {n for n, cc in config.components.items()
            if getattr(cc, "feedthrough", None) is False}
    feedthrough = feedthrough_inputs(models, none)
    loops = algebraic_loops(variable_edges(models, connections, none))
    problems = [("connections", p) for p in loop_problems(loops, comps, connections)]
    problems += [("loops.method", p) for p in loop_rollback_problems(loops, comps, config)]
    if not comps or problems:
        return (feedthrough, list(comps), loops), problems
    order, left = condensed_order(list(comps), fmu_edges(comps, connections, feedthrough),
                                  [insts for insts, _v in loops], prio)
    if left:
        return (feedthrough, list(comps), loops), [
            ("connections", "the FMUs " + ", ".join(left) + " form a loop of direct "
             "feedthrough at the FMU level (not between variables); give simulation.order "
             "explicitly")]
    return (feedthrough, order, loops), []


def once_per_process_problems(comps: dict) -> list[tuple[str, str]]:
    """Components sharing an FMU (its GUID) whose model says
    ``canBeInstantiatedOnlyOncePerProcess`` (the run instantiates every component in one
    process): one problem per extra one."""
    first, out = {}, []
    for name, c in comps.items():
        if c.signals is None and c.model.capabilities.get("canBeInstantiatedOnlyOncePerProcess"):
            key = c.model.guid
            if key in first:
                out.append((f"components.{name}.fmu",
                            f"{Path(str(c.fmu)).name} can be instantiated only once per process "
                            f"(canBeInstantiatedOnlyOncePerProcess) and {first[key]} already "
                            f"instantiates it"))
            else:
                first[key] = name
    return out


def loop_problems(loops, comps: dict, connections) -> list[str]:
    """What the master cannot iterate in the algebraic ``loops``: a connection of another
    type than Real (or of an FMI 3.0 array element) on a cycle, a decimated FMU
    (``step_multiple`` > 1) or a signals component in one."""
    out = []
    for insts, variables in loops:
        on = set(variables)
        def element(inst, var):  # an FMI 3.0 array element: moved by the value store
            return comps[inst].model.variables[var].element is not None

        on_loop = [c for c in connections
                   if f"{c.src}.{c.src_var}" in on and f"{c.dst}.{c.dst_var}" in on]
        bad = [str(c) for c in on_loop if c.type != "Real" or c.convert]
        elements = [str(c) for c in on_loop
                    if element(c.src, c.src_var) or element(c.dst, c.dst_var)]
        out += [f"the algebraic loop of {', '.join(variables)} goes through the scaled "
                f"connection {str(c)!r} (factor/offset), which is not iterated: break the "
                f"loop on another connection with 'delay: 1'" for c in connections
                if c.scaled and f"{c.src}.{c.src_var}" in on and f"{c.dst}.{c.dst_var}" in on]
        odd = [n for n in insts if comps[n].step_multiple != 1 or comps[n].signals is not None]
        cycle = ", ".join(variables)
        if bad:
            out.append(f"the algebraic loop of {cycle} goes through the connection {bad[0]!r}, "
                       f"which is not Real: only Real loops are iterated (break it with "
                       f"'delay: 1')")
        elif elements:
            out.append(f"the algebraic loop of {cycle} goes through the connection "
                       f"{elements[0]!r} of an array element: only scalar Real loops are "
                       f"iterated (break it with 'delay: 1')")
        if odd:
            out.append(f"the algebraic loop of {cycle} holds {odd[0]}, which is decimated or a "
                       f"signals component: only FMUs with step_multiple 1 are iterated")
    return out


def loop_rollback_problems(loops, comps: dict, config: SystemConfig) -> list[str]:
    """With ``loops.method: redo-step``: the FMUs of a loop that cannot roll a step back
    (no canGetAndSetFMUstate on the interface they run through)."""
    if config.loops.method != "redo-step":
        return []
    out = []
    for insts, variables in loops:
        for n in insts:
            model = comps[n].model
            interface, _ = chosen_interface(config.components[n].interface, model)
            me = interface == MODEL_EXCHANGE and model.model_exchange
            caps = model.model_exchange if me else model.capabilities
            if not caps.get("canGetAndSetFMUstate"):
                out.append(f"redo-step: {n}, on the algebraic loop of {', '.join(variables)}, "
                           f"cannot roll a step back (its FMU does not declare "
                           f"canGetAndSetFMUstate); use method: refresh, or break the loop "
                           f"with 'delay: 1'")
    return out


def check_order(config: SystemConfig, dependency_order: list) -> tuple[list, list]:
    """The stepping (and initialisation) order.

    Parameters
    ----------
    config : SystemConfig
    dependency_order : list of str
        From :func:`check_graph`.

    Returns
    -------
    order : list of str
        ``simulation.order`` when given and valid, else ``dependency_order`` with the
        signals components moved to the end.
    problems : list of (str, str)
        At ``simulation.order``: a name unknown, missing or repeated; a signals component
        not at the end; an order given to an algorithm other than gauss-seidel.
    """
    sim, problems = config.simulation, []
    signals = [n for n, cc in config.components.items() if isinstance(cc, SignalsConfig)]
    # signals step last: every FMU's step from t_k sees their values at t_k (docs/system.md)
    order = [n for n in dependency_order if n not in signals] + \
        [n for n in dependency_order if n in signals]
    if sim.order is not None:
        unknown = [n for n in sim.order if n not in config.components]
        missing = [n for n in config.components if n not in sim.order]
        dup = sorted({n for n in sim.order if sim.order.count(n) > 1})
        parts = ([f"unknown {unknown}"] if unknown else []) + \
                ([f"missing {missing}"] if missing else []) + \
                ([f"repeated {dup}"] if dup else [])
        if parts:
            problems.append(("simulation.order", "must name every component once: "
                             + "; ".join(parts)))
        elif sim.order[len(sim.order) - len(signals):] != [n for n in sim.order
                                                             if n in signals]:
            problems.append(("simulation.order", f"the signals component(s) "
                             f"{', '.join(signals)} must come last (so that every FMU's "
                             f"step from t_k sees their values at t_k)"))
        else:
            order = list(sim.order)
        if sim.algorithm != "gauss-seidel":
            problems.append(("simulation.order", "an order is only used by gauss-seidel"))
    return order, problems


# -- the whole system --------------------------------------------------------------------------
def resolve(config: SystemConfig, raw: dict | None = None, source: str = "<dict>",
            base_dir: Path | str | None = None, validate_fmus: bool | None = None,
            fmu_dir=None, models: dict[str, ModelInfo] | None = None,
            cache: ResolveCache | None = None) -> ResolvedSystem:
    """Check a schema-valid system against its FMUs.

    Parameters
    ----------
    config : SystemConfig
        From :func:`~orchestrator.system.schema.parse_config`.
    raw : dict, optional
        The mapping ``config`` came from (kept for the result's metadata).
    source : str, optional
        The file name problems are reported against.
    base_dir : str or pathlib.Path, optional
        The folder relative FMU paths resolve against (default: the current folder).
    validate_fmus : bool, optional
        Overrides every component's ``validate`` flag when not None.
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.
    models : dict, optional
        Instance -> ModelInfo standing in for the FMUs of mock slaves.
    cache : ResolveCache, optional
        Shared by systems of one structure (an experiment's cases): the FMUs, models,
        validation, connections, graph and record patterns are resolved once for all.

    Returns
    -------
    ResolvedSystem

    Raises
    ------
    ConfigError
        One, listing every problem with its location.
    """
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    cache = cache if cache is not None else ResolveCache()
    comps, problems = resolve_components(config, base_dir, validate_fmus, fmu_dir,
                                           models, cache)
    problems += once_per_process_problems(comps)
    shape = (tuple(config.components), tuple((n, str(c.fmu), id(c.model))
                                             for n, c in comps.items()))
    connections, found = cache.get(("wiring", shape, tuple(config.connections)),
                                   lambda: check_connections(config, comps))
    problems += found
    (t0, stop, h, n_steps), found = check_horizon(config)
    problems += found
    record_every, found = check_record_interval(config, h, n_steps)
    problems += found
    patterns = config.record.variables
    record, found = cache.get(("record", shape, None if patterns is None else tuple(patterns)),
                              lambda: check_record(config, comps))
    problems += found + record_size_problem(n_steps, record_every, record)
    (feedthrough, dependency_order, loops), found = cache.get(
        ("graph", shape, tuple(config.connections),
         tuple(getattr(cc, "feedthrough", None) for cc in config.components.values())),
        lambda: check_graph(config, comps, connections))
    problems += found
    order, found = check_order(config, dependency_order)
    problems += found
    if config.simulation.step_control is not None:  # orchestrator.cosim.stepcontrol
        problems += [(f"components.{n}", "simulation.step_control needs every component to "
                      "step every step (step_multiple 1) and no signals table")
                     for n, c in comps.items() if c.signals is not None or c.step_multiple != 1]
    if problems:
        raise ConfigError(problems, source)
    return ResolvedSystem(config=config, raw=raw if raw is not None else {}, source=source,
                          base_dir=base_dir, components=comps, connections=list(connections),
                          t0=t0, stop=stop, h=h, n_steps=n_steps,
                          algorithm=config.simulation.algorithm, order=order,
                          dependency_order=list(dependency_order), record=list(record),
                          record_every=record_every,
                          feedthrough={n: set(s) for n, s in feedthrough.items()},
                          loops=list(loops))


def unconnected_inputs(system: ResolvedSystem) -> list[tuple[str, str]]:
    """Warnings for the inputs that nothing is connected to and no ``start`` sets, and for
    the signals columns that drive nothing.

    Parameters
    ----------
    system : ResolvedSystem

    Returns
    -------
    list of (str, str)
        ``(components.<name>.start.<input>, message)`` per such input: it keeps the
        FMU's own start value for the whole run; ``(components.<name>.signals, message)``
        per column of a signals component that drives nothing. Warnings, not problems.
    """
    targets = {(c.dst, c.dst_var) for c in system.connections}
    sources = {(c.src, c.src_var) for c in system.connections}
    out = []
    for name, comp in system.components.items():
        out += [(f"components.{name}.signals", f"column {column!r} of {comp.fmu} is "
                                                 f"connected to no input (it is only "
                                                 f"recorded)")
                for column in comp.model.variables if comp.signals is not None
                and (name, column) not in sources]
        for v in comp.model.variables.values():
            if v.causality == "input" and (name, v.name) not in targets \
                    and v.name not in comp.start and not v.elements:  # an array: its elements
                keeps = f"the FMU's start value {v.start}" if v.start is not None else \
                    "whatever the FMU starts with (it declares no start value)"
                out.append((f"components.{name}.start.{v.name}",
                            f"the input {name}.{v.name} is not connected and has no start "
                            f"value set: it keeps {keeps}"))
    return out


def load_system(source, overrides: dict | None = None, validate_fmus: bool | None = None,
                fmu_dir=None, models: dict[str, ModelInfo] | None = None) -> ResolvedSystem:
    """Load and check a system file or mapping.

    Parameters
    ----------
    source : str, pathlib.Path or dict
        A YAML file path, an SSP 1.0 ``.ssp`` archive or ``.ssd`` file
        (:mod:`orchestrator.ssp.read`), or an already-loaded mapping (relative FMU paths
        then resolve against the current folder).
    overrides : dict, optional
        As in :func:`orchestrator.system.overrides.apply_overrides`.
    validate_fmus : bool, optional
        Overrides every component's ``validate`` flag when not None.
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.
    models : dict, optional
        Instance -> ModelInfo standing in for the FMUs of mock slaves.

    Returns
    -------
    ResolvedSystem

    Raises
    ------
    ConfigError
        Every problem of the file, the overrides and the FMUs at once.
    """
    from orchestrator.system.overrides import apply_overrides, blame_overrides

    notes = []
    if isinstance(source, dict):
        raw, name, base = source, "<dict>", Path.cwd()
    elif Path(source).suffix.lower() in (".ssp", ".ssd"):  # SSP 1.0 (orchestrator.ssp)
        from orchestrator.ssp.read import read_ssd

        raw, base = read_ssd(source)
        notes = raw.pop(NOTES_KEY, [])  # what the SSD holds without effect: warnings
        name = str(source)
    else:
        path = Path(source)
        raw, name, base = read_yaml(path), str(path), path.resolve().parent
    raw = apply_overrides(raw, overrides, name) if overrides else raw
    try:
        config = parse_config(raw, name)
        system = resolve(config, raw=raw, source=name, base_dir=base,
                         validate_fmus=validate_fmus, fmu_dir=fmu_dir, models=models)
        system.notes = notes
        return system
    except ConfigError as exc:
        raise (blame_overrides(exc, overrides) if overrides else exc) from None
