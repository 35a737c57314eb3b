"""The components of a system: each one's FMU located (a path, or a built-in component
built on demand), its model read and checked once per :class:`ResolveCache`, and its
``parameters`` / ``start`` values checked against the model."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.system.builtin import builtin_choices, builtin_fmu, builtin_spec, suggest
from orchestrator.system.fmufile import fmpy_problems, read_model
from orchestrator.system.interface import chosen_interface
from orchestrator.system.resolved import ResolvedComponent
from orchestrator.system.schema import SignalsConfig, connection_text
from orchestrator.system.values import a, check_value


@dataclass
class ResolveCache:
    """What :func:`resolve` found for a structure, reused by the next system of the same
    structure: key -> (result, problems). One per experiment (never across file edits)."""

    entries: dict = field(default_factory=dict)

    def get(self, key, compute):
        """The cached entry of ``key``, computed on first use.

        Parameters
        ----------
        key : hashable
            What identifies the structure.
        compute : callable
            Called without arguments, once per ``key``; returns a ``(result, problems)``
            pair.

        Returns
        -------
        tuple
            The ``(result, problems)`` pair stored for ``key``.
        """
        if key not in self.entries:
            self.entries[key] = compute()
        return self.entries[key]


# -- the FMU of a component --------------------------------------------------------------------
def _locate(name: str, fmu: str, base_dir: Path, fmu_dir):
    """``((path, builtin name) or None, problems)`` of a component's ``fmu:``."""
    from fmus import COMPONENTS

    loc = f"components.{name}.fmu"
    try:
        spec = builtin_spec(fmu)
    except ValueError as exc:
        return None, [(loc, str(exc))]
    if spec is not None:
        try:
            return (builtin_fmu(*spec, fmu_dir), spec[0]), []
        except Exception as exc:  # BuildError, or a component still missing its sources
            return None, [(loc, f"cannot build the built-in component {fmu!r}: {exc}")]
    path = Path(fmu).expanduser()
    if not path.is_absolute():
        path = (base_dir / path).resolve()
    if path.exists() and not path.is_file():  # a directory, a FIFO, /dev/zero: never read
        what = "a directory" if path.is_dir() else "not a regular file (a FIFO, a device)"
        return None, [(loc, f"{path} is {what}: an FMU is a zip file")]
    if not path.is_file():
        return None, [(loc, f"FMU file not found: {path} (a path relative to the system "
                            f"file, or a built-in component: {', '.join(COMPONENTS)}; "
                            f"'<component>@fmi3' for its FMI 3.0 build)")]
    if not zipfile.is_zipfile(path):
        return None, [(loc, f"cannot read FMU {path}: not a zip archive (an .fmu is a zip "
                            f"file with a modelDescription.xml)")]
    return (path, None), []


def _validation_problem(path, found: list[str]) -> str:
    shown = "; ".join(found[:5]) + (" ..." if len(found) > 5 else "")
    return (f"{path} fails fmpy validation ({len(found)} problem(s)): {shown}; set "
            f"'validate: false' to use it anyway")


def component_model(name, cc, base_dir, fmu_dir, validate: bool, cache: ResolveCache):
    """The FMU of one component, read and (if ``validate``) checked with fmpy.

    Parameters
    ----------
    name : str
        The instance name.
    cc : ComponentConfig
        Its configuration (``fmu:`` is used).
    base_dir : pathlib.Path
        The folder relative FMU paths resolve against.
    fmu_dir : str or pathlib.Path or None
        Where built-in components are built (:func:`~orchestrator.system.builtin.builtin_fmu`).
    validate : bool
        Run fmpy's validation (once per FMU file and cache; not for a built-in
        component, which :func:`fmus.builder.build.build_fmu` validates when it builds it).
    cache : ResolveCache

    Returns
    -------
    found : (pathlib.Path, str or None, ModelInfo) or None
        The FMU path, the built-in component's name, the model; None after a problem.
    problems : list of (str, str)
    """
    loc = f"components.{name}.fmu"
    located, problems = cache.get(("fmu", name, cc.fmu, base_dir, fmu_dir),
                                  lambda: _locate(name, cc.fmu, base_dir, fmu_dir))
    if located is None:
        return None, list(problems)
    path, builtin = located
    info, problem = cache.get(("model", path), lambda: read_model(path))
    if info is None:
        return None, [(loc, problem)]
    problems = []
    if validate and builtin is None:  # a built-in FMU: fmus.builder validated it when built
        found = cache.get(("valid", path), lambda: fmpy_problems(path))
        if found:
            problems.append((loc, _validation_problem(path, found)))
    return (path, builtin, info), problems


# -- values ------------------------------------------------------------------------------------
def _setting_problem(name, key, var, allowed) -> str | None:
    if var.causality not in allowed:
        other = "start" if var.causality == "input" else "parameters"
        hint = f"; set it under '{other}'" if var.causality in ("input", "parameter") else ""
        return f"{name}.{key} is {a(var.causality)}, not {a(allowed[0])}{hint}"
    if var.variability == "constant":
        return f"{name}.{key} is a constant and cannot be set"
    return None


def check_values(name: str, comp: ResolvedComponent) -> list[tuple[str, str]]:
    """The problems of a component's ``parameters`` and ``start`` values.

    Parameters
    ----------
    name : str
        The instance name.
    comp : ResolvedComponent
        The component, its model and values.

    Returns
    -------
    list of (str, str)
        At ``components.<name>.parameters.<key>`` / ``.start.<key>``: an unknown variable,
        a wrong causality, a constant, a value of the wrong type, not finite, outside the
        FMU's min/max, or (built-in components) not among a String parameter's choices.
    """
    info = comp.model
    choices = builtin_choices(comp.builtin) if comp.builtin else {}
    problems = []
    for section, allowed in (("parameters", ("parameter",)), ("start", ("input",))):
        for key, value in getattr(comp, section).items():
            loc = f"components.{name}.{section}.{key}"
            var = info.variables.get(key)
            if var is None:
                problems.append((loc, f"{name} ({info.model_name}) has no variable "
                                      f"{key!r}{suggest(key, info.variables)}"))
                continue
            msg = _setting_problem(name, key, var, allowed) or \
                check_value(var, value, choices.get(key))
            if msg:
                problems.append((loc, msg))
    return problems


def resolve_components(config, base_dir, validate_fmus, fmu_dir, models, cache):
    """Every component of a system with its FMU and model, its values checked.

    Parameters
    ----------
    config : SystemConfig
    base_dir : pathlib.Path
        The folder relative FMU paths resolve against.
    validate_fmus : bool or None
        Overrides every component's ``validate`` flag when not None.
    fmu_dir : str or pathlib.Path or None
        Where built-in components are built.
    models : dict or None
        Instance -> ModelInfo standing in for the FMUs of mock slaves.
    cache : ResolveCache

    Returns
    -------
    comps : dict
        Instance -> ResolvedComponent, for those whose FMU could be read.
    problems : list of (str, str)
    """
    comps, problems = {}, []
    for name, cc in config.components.items():
        if isinstance(cc, SignalsConfig):
            continue  # below, once the inputs it drives are known
        if models and name in models:
            path, builtin, info, validated = Path(f"<mock {name}>"), None, models[name], False
        else:
            validated = cc.validate_fmu if validate_fmus is None else validate_fmus
            found, fmu_problems = component_model(name, cc, base_dir, fmu_dir, validated,
                                                  cache)
            problems += fmu_problems
            if found is None:
                continue
            path, builtin, info = found
        _interface, problem = chosen_interface(cc.interface, info)
        if problem:
            problems.append((f"components.{name}.interface", problem))
            continue
        comps[name] = ResolvedComponent(name, path, builtin, info, dict(cc.parameters),
                                        dict(cc.start), cc.step_multiple, validated)
        problems += check_values(name, comps[name])
    for name, cc in config.components.items():
        if isinstance(cc, SignalsConfig):
            found, signal_problems = signals_component(name, cc, config, base_dir, comps,
                                                       cache)
            problems += signal_problems
            if found is not None:
                comps[name] = found
    order = list(config.components)
    return dict(sorted(comps.items(), key=lambda item: order.index(item[0]))), problems


def signals_component(name, cc, config, base_dir, comps, cache):
    """A signals component: its table read (once per file and cache) and typed by the inputs
    it drives (:mod:`orchestrator.system.signals`).

    Parameters
    ----------
    name : str
        The instance name.
    cc : SignalsConfig
    config : SystemConfig
        Its connections give each column's type.
    base_dir : pathlib.Path
        The folder a relative ``signals:`` path resolves against.
    comps : dict
        Instance -> ResolvedComponent of the FMU components read.
    cache : ResolveCache

    Returns
    -------
    component : ResolvedComponent or None
        ``fmu`` is the CSV path, ``signals`` the evaluated table; None after a problem.
    problems : list of (str, str)
    """
    from orchestrator.system.signals import column_targets, read_table, signals_model

    loc = f"components.{name}.signals"
    try:
        path = Path(cc.signals).expanduser()
        path = path if path.is_absolute() else (base_dir / path).resolve()
    except (OSError, ValueError, RuntimeError) as exc:  # a NUL byte, an unknown ~user
        return None, [(loc, f"cannot use {cc.signals!r} as a file name: {exc}")]
    table, problems = cache.get(("signals", path), lambda: read_table(path, loc))
    if table is None:
        return None, [(loc, msg) for _, msg in problems]
    targets = column_targets(name, [connection_text(c) for c in config.connections],
                             {n: c.model for n, c in comps.items()})
    model, signals, problems = signals_model(name, table, cc.interpolation, targets, loc)
    if problems:
        return None, problems
    return ResolvedComponent(name, path, None, model, {}, {}, 1, False, signals), []
