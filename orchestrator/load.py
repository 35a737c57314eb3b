"""The one front door: a system or an experiment, from YAML or SSP."""

from __future__ import annotations

from pathlib import Path

from orchestrator.errors import ConfigError


def load_for_export(path, case: str | None = None, overrides: dict | None = None,
                    validate_fmus: bool | None = None):
    """``(resolved system, name)`` to export from ``path``: a system file (YAML, or an
    SSP), or an experiment file (orchestrator.sweep.experiment), whose case ``case`` (its id or
    name; default: the first case) is taken. Raises ConfigError."""
    from orchestrator.system.config import read_yaml
    from orchestrator.system.resolve import load_system

    path = Path(path)
    data = read_yaml(path) if path.suffix.lower() not in (".ssp", ".ssd") else None
    from orchestrator.sweep.experiment import is_experiment, load_experiment

    if data is None or not is_experiment(data):
        if case is not None:
            raise ConfigError([("--case", "a system file has no cases (an experiment file "
                                          "has)")], str(path))
        system = load_system(path, overrides=overrides, validate_fmus=validate_fmus)
        return system, system.config.name or path.stem
    exp = load_experiment(path, overrides=overrides, validate_fmus=validate_fmus)
    if case is None:
        chosen = exp.cases[0]
    else:
        found = [c for c in exp.cases if case in (c.id, c.name)]
        if not found:
            raise ConfigError([("--case", f"no case {case!r} (cases: "
                                          f"{', '.join(c.id for c in exp.cases)})")], str(path))
        chosen = found[0]
    return chosen.system, f"{exp.name}_{chosen.id}"


