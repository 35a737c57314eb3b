"""One FMU as a system (``gyrobot simulate``): the mapping a YAML file would give, built
from the command line, then checked by :func:`orchestrator.system.resolve.resolve` like
any system.

:func:`single_fmu_system` reads the FMU (a path, or a built-in component name), sorts the
``--set`` values into parameters and input start values, takes the time grid from the
options, else from the FMU's DefaultExperiment, else from :data:`DEFAULT_STOP` and
:data:`DEFAULT_STEPS`, connects the columns of an ``--input`` table to the inputs of the
same name (a signals component, :mod:`orchestrator.system.signals`) and records the
outputs asked for. Every problem is reported against the option it came from.
"""

from __future__ import annotations

import re
from pathlib import Path

from orchestrator.errors import ConfigError
from orchestrator.system.builtin import builtin_spec, suggest
from orchestrator.system.components import ResolveCache, component_model
from orchestrator.system.schema import ComponentConfig, parse_config

#: the horizon [s] when neither the command line nor the FMU's DefaultExperiment gives one
DEFAULT_STOP = 1.0
#: the steps of the horizon when neither gives a step size
DEFAULT_STEPS = 500
#: the instance name of the ``--input`` table
SIGNALS_NAME = "signals"
#: the result formats of ``gyrobot simulate --out``, by the file's suffix
RESULT_FORMATS = {".parquet": "parquet", ".csv": "csv"}


def _instance_name(model_name: str) -> str:
    """A valid instance name for the model: its name, other characters as ``_``."""
    name = re.sub(r"\W", "_", model_name) or "fmu"
    name = name if re.match(r"[A-Za-z_]", name) else "_" + name
    return name if name != SIGNALS_NAME else name + "_fmu"


def _fmu_argument(fmu: str, fmi: int | None) -> str:
    """The ``fmu:`` of the component: a built-in name (``@fmi3`` added for ``--fmi 3``) or
    the path, made absolute."""
    spec = builtin_spec(fmu) if not Path(fmu).exists() else None
    if spec is not None:
        return f"{spec[0]}@fmi{fmi}" if fmi is not None and "@" not in fmu else fmu
    return str(Path(fmu).expanduser().resolve())


def read_fmu(fmu: str, fmi: int | None = None, validate: bool = True, fmu_dir=None,
             cache: ResolveCache | None = None):
    """Locate and read the FMU of ``gyrobot simulate``.

    Parameters
    ----------
    fmu : str
        An .fmu path, or a built-in component (``robot``, ``robot@fmi3``).
    fmi : int or None
        2 or 3: the FMI version of a built-in component; checked against a file's.
    validate : bool
        Run fmpy's validation on a file (a built-in component is validated when built).
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.
    cache : ResolveCache, optional
        Keeps the model and the validation for the :func:`resolve` that follows.

    Returns
    -------
    (str, ModelInfo)
        The component's ``fmu:`` value and its model.

    Raises
    ------
    ConfigError
        At ``FMU``: an unknown built-in name, a missing or unreadable file, a failed
        validation, an FMI version other than ``--fmi``.
    """
    from fmus import COMPONENTS

    try:
        value = _fmu_argument(fmu, fmi)
    except ValueError as exc:
        raise ConfigError([("FMU", str(exc))], fmu) from None
    if builtin_spec(value) is None and not Path(value).is_file():
        raise ConfigError([("FMU", f"no such FMU file: {value} (or a built-in component: "
                                   f"{', '.join(COMPONENTS)}; '<component>@fmi3' for its "
                                   f"FMI 3.0 build)")], fmu)
    cc = ComponentConfig(fmu=value)
    found, problems = component_model("fmu", cc, Path.cwd(), fmu_dir, validate,
                                      cache if cache is not None else ResolveCache())
    problems = [("FMU", msg) for _, msg in problems]
    if found is not None and fmi is not None and \
            not str(found[2].fmi_version).startswith(f"{fmi}."):
        problems.append(("--fmi", f"{fmu} is an FMI {found[2].fmi_version} FMU, not FMI "
                                  f"{fmi}"))
    if problems or found is None:
        raise ConfigError(problems, fmu)
    return value, found[2]


def _settings(sets: dict, info, inst: str) -> tuple[dict, dict, list]:
    """``--set`` values sorted into parameters and input start values."""
    parameters, start, problems = {}, {}, []
    for key, value in sets.items():
        var = info.variables.get(key)
        if var is None:
            problems.append((f"--set {key}", f"{info.model_name} has no variable {key!r}"
                                             f"{suggest(key, info.variables)}"))
        elif var.causality == "input":
            start[key] = value
        elif var.causality == "parameter":
            parameters[key] = value
        else:
            problems.append((f"--set {key}", f"{key} is {var.causality!r}: only parameters "
                                             f"and inputs can be set"))
    return parameters, start, problems


def _grid(info, start, stop, step) -> dict:
    """The ``simulation`` mapping: the options, else the DefaultExperiment, else the
    defaults (:data:`DEFAULT_STOP` after the start, :data:`DEFAULT_STEPS` steps)."""
    de = {k: None if v is None else float(v) for k, v in info.default_experiment.items()}
    t0 = start if start is not None else de.get("startTime") or 0.0
    t1 = stop if stop is not None else de.get("stopTime")
    t1 = t1 if t1 is not None else t0 + DEFAULT_STOP
    h = step if step is not None else de.get("stepSize")
    h = h if h is not None else (t1 - t0) / DEFAULT_STEPS
    return {"start": float(t0), "stop": float(t1), "step": float(h)}


def _input_connections(path: Path, info, inst: str) -> tuple[list, list]:
    """The connections of an ``--input`` table's columns to the inputs of the same name."""
    from orchestrator.system.signals import read_table

    table, problems = read_table(path, "--input")
    if table is None:
        return [], problems
    inputs = [v.name for v in info.variables.values() if v.causality == "input"]
    unknown = [c for c in table.cells if c not in inputs]
    if unknown:
        hints = "".join(suggest(c, inputs) for c in unknown[:3])
        return [], [("--input", f"{path}: column(s) {', '.join(map(repr, unknown))} match no "
                                f"input of {info.model_name}{hints} (its inputs: "
                                f"{', '.join(inputs) or 'none'})")]
    return [f"{SIGNALS_NAME}.{c} -> {inst}.{c}" for c in table.cells], []


#: a location of the system's mapping -> the option it came from
_OPTIONS = ((r"components\.[^.]+\.(parameters|start)\.(.+)", r"--set \2"),
            (r"components\.signals\.signals|connections\[\d+\]", "--input"),
            (r"components\.[^.]+\.fmu", "FMU"),
            (r"simulation\.(start|stop|step)", r"--\1"),
            (r"record\.variables\[\d+\]", "--output-variables"))


def _as_option(loc: str) -> str:
    for pattern, option in _OPTIONS:
        if re.fullmatch(pattern, loc):
            return re.sub(pattern, option, loc)
    return loc


def single_fmu_system(fmu: str, sets: dict | None = None, start: float | None = None,
                      stop: float | None = None, step: float | None = None,
                      signals: str | Path | None = None, interpolation: str = "linear",
                      outputs: list[str] | None = None, fmi: int | None = None,
                      validate: bool = True, fmu_dir=None):
    """The resolved system of ``gyrobot simulate``: one FMU, optionally driven by a table.

    Parameters
    ----------
    fmu : str
        An .fmu path, or a built-in component (``robot``, ``robot@fmi3``).
    sets : dict, optional
        Variable name -> value: parameters and input start values.
    start, stop, step : float, optional
        The time grid [s]; default: the FMU's DefaultExperiment, else 0, start +
        :data:`DEFAULT_STOP` and (stop - start) / :data:`DEFAULT_STEPS`.
    signals : str or pathlib.Path, optional
        A CSV table whose columns drive the inputs of the same name.
    interpolation : str
        ``"linear"`` or ``"hold"`` (docs/system.md, Signals components).
    outputs : list of str, optional
        Variable names or patterns to record; default: every output (and the table's
        columns).
    fmi : int, optional
        2 or 3 (a built-in component's FMI version).
    validate : bool
        Run fmpy's validation on the FMU.
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.

    Returns
    -------
    ResolvedSystem
        Named for the model; ``raw`` is the mapping built (the result's metadata).

    Raises
    ------
    ConfigError
        Every problem, each located at the option it came from (``--set v_cmd``,
        ``--stop``, ``--input``, ``FMU``).
    """
    from orchestrator.system.resolve import resolve

    cache = ResolveCache()
    value, info = read_fmu(fmu, fmi, validate, fmu_dir, cache)
    inst = _instance_name(info.model_name)
    parameters, start_values, problems = _settings(sets or {}, info, inst)
    components = {inst: {"fmu": value, "parameters": parameters, "start": start_values,
                         "validate": validate}}
    connections = []
    if signals is not None:
        path = Path(signals).expanduser().resolve()
        connections, found = _input_connections(path, info, inst)
        problems += found
        components[SIGNALS_NAME] = {"signals": str(path), "interpolation": interpolation}
    if problems:
        raise ConfigError(problems, fmu)
    patterns = [f"{inst}.{o}" for o in outputs] if outputs else \
        [f"{inst}.*"] + ([f"{SIGNALS_NAME}.*"] if signals is not None else [])
    raw = {"name": inst, "description": f"gyrobot simulate {fmu}", "components": components,
           "connections": connections, "simulation": _grid(info, start, stop, step),
           "record": {"variables": patterns}}
    try:
        return resolve(parse_config(raw, fmu), raw=raw, source=fmu, base_dir=Path.cwd(),
                       validate_fmus=validate, fmu_dir=fmu_dir, cache=cache)
    except ConfigError as exc:
        raise ConfigError([(_as_option(loc), msg) for loc, msg in exc.problems],
                          fmu) from None
