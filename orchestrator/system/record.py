"""What a run records: the record interval as whole steps, the ``record.variables``
patterns matched against the models, and the size of the record buffer."""

from __future__ import annotations

import fnmatch

from orchestrator.system.modelinfo import TRANSFERRED_TYPES, not_transferred
from orchestrator.system.schema import SystemConfig
from orchestrator.system.values import whole_steps

#: the largest record buffer (rows x variables x 8 bytes) a run may allocate
MAX_RECORD_BYTES = 4 * 2**30


def check_record_interval(config: SystemConfig, h: float, n_steps: int) -> tuple[int, list]:
    """The record decimation: ``record.interval`` as a whole number of steps.

    Parameters
    ----------
    config : SystemConfig
    h : float
        The step [s].
    n_steps : int
        The steps of the horizon (0: invalid, nothing is checked).

    Returns
    -------
    every : int
        Record every ``every`` steps (1 by default).
    problems : list of (str, str)
        An interval that is not a whole number of steps or does not divide the horizon.
    """
    interval = config.record.interval
    if interval is None or not n_steps:
        return 1, []
    n, ratio = whole_steps(float(interval), h)
    if n is None:
        return 1, [("record.interval", f"interval={interval!r} is not a whole number of "
                                       f"steps h={h!r} ({ratio:.12g})")]
    if n_steps % n:
        return 1, [("record.interval", f"interval={interval!r} ({n} steps) does not divide "
                                       f"the {n_steps} steps of the horizon")]
    return n, []


def _pattern_hits(i, pat, inst_pat, var_pat, comps):
    """``(hits, problems)`` of one record pattern."""
    wild = any(c in pat for c in "*?[")
    loc = f"record.variables[{i}]"
    hits, problems = [], []
    for name, comp in comps.items():
        if not fnmatch.fnmatchcase(name, inst_pat):
            continue
        for v in comp.model.variables.values():
            exact = v.name == var_pat  # also an array element's name, y[1] (no wildcard)
            if v.type not in TRANSFERRED_TYPES:
                if exact:
                    problems.append((loc, f"{pat!r}: {not_transferred(v)}"))
            elif v.causality == "independent":  # FMI 3.0 time: the result's time column
                if exact:
                    problems.append((loc, f"{pat!r} is the FMU's independent variable; the "
                                          f"time column holds it"))
            elif exact or ((not wild or v.causality == "output")
                           and fnmatch.fnmatchcase(v.name, var_pat)):
                hits.append((name, v.name))
    return hits, problems, wild


def check_record(config: SystemConfig, comps: dict) -> tuple[list, list]:
    """The recorded variables: ``record.variables`` patterns matched against the models.

    Parameters
    ----------
    config : SystemConfig
    comps : dict
        Instance -> ResolvedComponent (those whose FMU could be read).

    Returns
    -------
    record : list of (str, str)
        ``(instance, variable)`` in pattern order, each once (default: every output).
    problems : list of (str, str)
        At ``record.variables[i]``: not ``instance.variable``, an FMI 3.0 array or Clock
        or the independent variable named, a pattern that matches nothing (wildcards
        match outputs only).
    """
    record, problems = [], []
    patterns = config.record.variables if config.record.variables is not None else ["*"]
    for i, pat in enumerate(patterns):
        inst_pat, dot, var_pat = pat.partition(".")
        if not dot and pat != "*":
            problems.append((f"record.variables[{i}]", f"{pat!r}: expected "
                                                       f"'instance.variable' (patterns allowed)"))
            continue
        hits, found, wild = _pattern_hits(i, pat, inst_pat, "*" if pat == "*" else var_pat,
                                          comps)
        problems += found
        failed_fmu = (inst_pat in config.components and inst_pat not in comps) or \
            (wild and len(comps) < len(config.components))
        if not hits and not found and not failed_fmu:
            skipped = [f"{n}.{v.name} ({v.type})" for n, c in comps.items()
                       if fnmatch.fnmatchcase(n, inst_pat) for v in c.model.variables.values()
                       if v.causality == "output" and v.type not in TRANSFERRED_TYPES
                       and fnmatch.fnmatchcase(v.name, var_pat)]
            problems.append((f"record.variables[{i}]", f"{pat!r} matches no variable "
                                                       f"(wildcards match outputs only)"
                             + (f"; not recordable: {', '.join(skipped)}" if skipped else "")))
        record += [hit for hit in hits if hit not in record]
    return record, problems


def record_size_problem(n_steps, every, record) -> list:
    """Refuse a record too large to hold in memory (more than :data:`MAX_RECORD_BYTES`).

    Parameters
    ----------
    n_steps : int
        The steps of the horizon (0: invalid, nothing is checked).
    every : int
        Record every ``every`` steps (:func:`check_record_interval`).
    record : list of (str, str)
        The recorded variables (:func:`check_record`).

    Returns
    -------
    list of (str, str)
        ``[]``, or one problem at ``record.interval`` when (n_steps // every + 1) rows of
        max(1, len(record)) 8-byte values exceed the limit.
    """
    rows = n_steps // every + 1
    n_bytes = rows * max(1, len(record)) * 8 if n_steps else 0
    if n_bytes <= MAX_RECORD_BYTES:
        return []
    return [("record.interval", f"the record would hold {rows} rows x {len(record)} variables "
                                f"({n_bytes / 2**30:.3g} GiB, more than "
                                f"{MAX_RECORD_BYTES / 2**30:g} GiB): set a longer "
                                f"record.interval or fewer record.variables")]
