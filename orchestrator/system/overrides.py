"""Overrides: dotted keys set on a raw system mapping, and an experiment's layers of them.

A key ``instance.name`` sets a parameter (or, for an input, a start value) of a
component; ``simulation.step`` / ``record.interval`` set a setting. An experiment applies
layers of overrides in order (its ``set``, a case's ``set``, a grid point, a Monte Carlo
sample, the caller's ``--set``); a problem the resolved system shows is placed back on the
layer that set its key (:func:`relocate`).
"""

from __future__ import annotations

import copy
import re

from orchestrator.errors import ConfigError
from orchestrator.system.builtin import suggest

#: where the caller's overrides are located in problems: ``overrides.<key>`` (the CLI
#: shows it as ``--set <key>``)
OVERRIDES = "overrides"
#: the keys of a signals component an override may set (orchestrator.system.signals)
SIGNALS_KEYS = ("signals", "interpolation")
#: a system problem's location -> the override key that set it
_COMPONENT_KEY = re.compile(r"^components\.([^.]+)\.(?:parameters|start)\.(.+)$")
_SETTING_KEY = re.compile(r"^((?:simulation|record)\.[A-Za-z_]+)")
_SIGNALS_KEY = re.compile(r"^components\.([^.]+)\.(signals|interpolation)$")


def _set_one(data: dict, key, value) -> list[tuple[str, str]]:
    """Set the override ``key`` in the mapping ``data`` in place; its problems."""
    head, _, rest = str(key).partition(".")
    if not rest:
        return [(f"{OVERRIDES}.{key}", "expected 'instance.variable' or "
                                       "'simulation.key' / 'record.key'")]
    comps = data.get("components") or {}
    comps = comps if isinstance(comps, dict) else {}  # not a mapping: the schema says so
    if head in comps:
        comp = comps[head]
        if not isinstance(comp, dict):
            return []  # the schema reports the component's own type problem
        if "signals" in comp:  # a time table: its two keys, no parameters
            if rest not in SIGNALS_KEYS:
                return [(f"{OVERRIDES}.{key}", f"{head} is a signals component (a time "
                                               f"table): only {' and '.join(SIGNALS_KEYS)} "
                                               f"can be set")]
            comp[rest] = value
            return []
        starts = comp.get("start")
        section = "start" if isinstance(starts, dict) and rest in starts else "parameters"
        if isinstance(comp.setdefault(section, {}), dict):
            comp[section][rest] = value
    elif head in ("simulation", "record"):
        if isinstance(data.setdefault(head, {}), dict):
            data[head][rest] = value
    else:
        names = [str(c) for c in comps] + ["simulation", "record"]
        return [(f"{OVERRIDES}.{key}", f"unknown component or section {head!r}"
                                       f"{suggest(head, names)}; allowed: {', '.join(names)}")]
    return []


def apply_overrides(data: dict, overrides: dict | None, source: str = "<overrides>") -> dict:
    """A copy of a raw system mapping with overrides applied.

    Parameters
    ----------
    data : dict
        The raw system mapping (not changed).
    overrides : dict or None
        Dotted key -> value, e.g. ``{"robot.m": 12.0, "simulation.stop": 2.0}``.
    source : str, optional
        The file the overrides apply to, named in the error.

    Returns
    -------
    dict
        A deep copy of ``data`` with every override set (``data`` itself, copied, when
        it is not a mapping: :func:`~orchestrator.system.schema.parse_config` reports it).

    Raises
    ------
    ConfigError
        For a key that names no component nor section, located at ``overrides.<key>``
        (:data:`OVERRIDES`).
    """
    data = copy.deepcopy(data)
    if not isinstance(data, dict):
        return data
    problems = []
    for key, value in (overrides or {}).items():
        problems += _set_one(data, key, value)
    if problems:
        raise ConfigError(problems, source)
    return data


def apply_layers(raw: dict, layers) -> tuple[dict, list[tuple[str, str]]]:
    """A copy of a raw system mapping with layers of overrides applied, in order.

    Parameters
    ----------
    raw : dict
        The raw system mapping (not changed).
    layers : iterable of (str, str, dict)
        ``(location, label, overrides)``: where the layer is written in the experiment
        file (``cases[1].set``), the prefix of its messages (``"case 'a': "``), its keys.

    Returns
    -------
    raw : dict
        The copy, every valid key set (a later layer winning).
    problems : list of (str, str)
        The keys that could not be set, located in the experiment file
        (``cases[1].set.<key>``).
    """
    data = copy.deepcopy(raw)
    if not isinstance(data, dict):
        return data, []
    problems = []
    for loc, label, values in layers:
        for key, value in values.items():
            problems += [(f"{loc}.{key}", label + m) for _, m in _set_one(data, key, value)]
    return data, problems


def override_key(loc: str) -> str | None:
    """The override key that sets the value at a system problem's location.

    Parameters
    ----------
    loc : str
        A location in the system (``components.robot.parameters.m``, ``simulation.step``).

    Returns
    -------
    str or None
        ``robot.m``, ``simulation.step``; None for a location no override sets.
    """
    m = _COMPONENT_KEY.match(loc) or _SIGNALS_KEY.match(loc)
    if m:
        return f"{m.group(1)}.{m.group(2)}"
    m = _SETTING_KEY.match(loc)
    return m.group(1) if m else None


def relocate(exc: ConfigError, layers) -> tuple[list, list]:
    """Place each problem of a resolved system on the override layer that caused it.

    Parameters
    ----------
    exc : ConfigError
        The problems of the system (located in the system).
    layers : list of (str, str, dict)
        As in :func:`apply_layers`; the last layer setting a problem's key is blamed.

    Returns
    -------
    placed : list of (str, str)
        Problems located at ``<layer location>.<key>``, messages prefixed with the label.
    elsewhere : list of (str, str)
        The others, located at ``system.<location>``.
    """
    out, elsewhere = [], []
    for loc, msg in exc.problems:
        key = override_key(loc)
        for lloc, label, values in reversed(layers):
            if key is not None and key in values:
                out.append((f"{lloc}.{key}", label + msg))
                break
        else:
            elsewhere.append((f"system.{loc}" if loc else "system", msg))
    return out, elsewhere


def blame_overrides(exc: ConfigError, overrides: dict) -> ConfigError:
    """The problems of a system, those caused by an override located at it.

    Parameters
    ----------
    exc : ConfigError
        The problems of the system with its overrides applied (located in the system).
    overrides : dict
        The caller's overrides (dotted key -> value).

    Returns
    -------
    ConfigError
        The same problems and source; a problem at a location an override set is located
        at ``overrides.<key>`` (:data:`OVERRIDES`) instead.
    """
    problems = []
    for loc, msg in exc.problems:
        key = override_key(loc)
        problems.append((f"{OVERRIDES}.{key}", msg) if key in overrides else (loc, msg))
    return ConfigError(problems, exc.source)
