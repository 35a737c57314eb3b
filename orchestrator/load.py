"""The one front door: a system or an experiment, from YAML or SSP.

:func:`load` is what ``gyrobot run`` and ``gyrobot validate`` call: a ``.yaml`` file is an
experiment when it has a ``system:`` key (or ``metrics:``, a one-case experiment) and a
system otherwise; an SSP 1.0 ``.ssp`` / ``.ssd`` file is a system.
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.errors import ConfigError


def is_experiment_file(path) -> bool:
    """Whether a file is an experiment (decided here, so that a system never imports the
    sweep layer).

    Parameters
    ----------
    path : str or pathlib.Path
        A YAML, ``.ssp`` or ``.ssd`` file.

    Returns
    -------
    bool
        True for a YAML mapping with a ``system:`` key, or with ``metrics:`` (a system file
        run as a one-case experiment).

    Raises
    ------
    ConfigError
        The file cannot be read as YAML.
    """
    from orchestrator.system.yamlio import read_yaml

    path = Path(path)

    if path.suffix.lower() in (".ssp", ".ssd"):
        return False
    data = read_yaml(path)
    return isinstance(data, dict) and ("system" in data or "metrics" in data)


def load(path, overrides: dict | None = None, validate_fmus: bool | None = None,
         fmu_dir=None):
    """Load and check a system or an experiment file.

    Parameters
    ----------
    path : str or pathlib.Path
        A system (YAML, SSP 1.0 ``.ssp`` / ``.ssd``) or an experiment (YAML with a
        ``system:`` key, docs/experiments.md).
    overrides : dict, optional
        Dotted key -> value (``gyrobot --set``), applied last.
    validate_fmus : bool, optional
        Overrides every component's ``validate`` flag when not None.
    fmu_dir : str or pathlib.Path, optional
        Where built-in components are built.

    Returns
    -------
    ResolvedSystem or Experiment
        :class:`~orchestrator.system.resolved.ResolvedSystem` for a system file,
        :class:`~orchestrator.sweep.cases.Experiment` for an experiment file.

    Raises
    ------
    ConfigError
        Every problem of the file (an
        :class:`~orchestrator.sweep.cases.ExperimentError` for an experiment).
    """
    path = Path(path)
    if is_experiment_file(path):
        from orchestrator.sweep.cases import load_experiment

        return load_experiment(path, overrides=overrides, validate_fmus=validate_fmus,
                               fmu_dir=fmu_dir)
    from orchestrator.system.resolve import load_system

    return load_system(path, overrides=overrides, validate_fmus=validate_fmus,
                       fmu_dir=fmu_dir)


def load_warnings(loaded) -> list[tuple[str, str]]:
    """What a loaded system or experiment may not mean, without being wrong.

    Parameters
    ----------
    loaded : ResolvedSystem or Experiment
        From :func:`load`.

    Returns
    -------
    list of (str, str)
        ``(location, message)``: the inputs nothing is connected to and no ``start``
        sets (:func:`orchestrator.system.resolve.unconnected_inputs`) and an SSD's notes
        (``ResolvedSystem.notes``: its connectors that have no effect), each once; for an
        experiment, from every case.
    """
    from orchestrator.system.resolve import unconnected_inputs

    systems = [c.system for c in loaded.cases] if hasattr(loaded, "cases") else [loaded]
    out = []
    for system in systems:
        out += [w for w in [*getattr(system, "notes", ()), *unconnected_inputs(system)]
                if w not in out]
    return out


def load_for_export(path, case: str | None = None, overrides: dict | None = None,
                    validate_fmus: bool | None = None):
    """The resolved system to export from a system or an experiment file.

    Parameters
    ----------
    path : str or pathlib.Path
        A system file (YAML, or an SSP) or an experiment file.
    case : str, optional
        For an experiment, the case's id or name (default: the first case).
    overrides : dict, optional
        Applied last, as in :func:`load`.
    validate_fmus : bool, optional
        Overrides every component's ``validate`` flag when not None.

    Returns
    -------
    (ResolvedSystem, str)
        The system and the name to export it under (``<experiment>_<case id>`` for a
        case).

    Raises
    ------
    ConfigError
        The file's problems; a ``case`` for a system file; an unknown case.
    """
    path = Path(path)
    loaded = load(path, overrides=overrides, validate_fmus=validate_fmus) \
        if case is None or is_experiment_file(path) else None
    if loaded is None or not hasattr(loaded, "cases"):
        if case is not None:
            raise ConfigError([("--case", "a system file has no cases (an experiment file "
                                          "has)")], str(path))
        return loaded, loaded.config.name or path.stem
    if case is None:
        chosen = loaded.cases[0]
    else:
        found = [c for c in loaded.cases if case in (c.id, c.name)]
        if not found:
            raise ConfigError([("--case", f"no case {case!r} (cases: "
                                          f"{', '.join(c.id for c in loaded.cases)})")],
                              str(path))
        chosen = found[0]
    return chosen.system, f"{loaded.name}_{chosen.id}"
