"""A subset of an experiment's cases: ``gyrobot run EXP.yaml --case NAME --limit N
--samples N`` (docs/experiments.md, "Running a subset").

The selection is made on the loaded experiment (every case resolved and checked, so a
subset run refuses exactly what a full run refuses), in this order: ``samples`` keeps
the cases of the first N Monte Carlo samples, ``case`` the cases whose id or name
matches one of the patterns, ``limit`` the first N of what is left. The cases keep the
experiment's order, ids and values: a case of a subset is the same case (same id,
same fingerprint, same result) as in the full run, so ``--resume`` reuses it either way.
"""

from __future__ import annotations

import dataclasses
import difflib
import fnmatch

from orchestrator.sweep.cases import Experiment, ExperimentError

#: a selection error lists at most this many case names or ids
MAX_LISTED = 12


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:MAX_LISTED])
    return shown + (f" and {len(names) - MAX_LISTED} more" if len(names) > MAX_LISTED else "")


def _unknown(pattern: str, cases) -> str:
    names = list(dict.fromkeys(c.name for c in cases))
    ids = [c.id for c in cases]
    near = difflib.get_close_matches(pattern, list(dict.fromkeys(names + ids)), n=3,
                                     cutoff=0.6)
    hint = f" (did you mean {' or '.join(map(repr, near))}?)" if near else ""
    listed = f"case names: {_listing(names)}" if len(names) < len(ids) else \
        f"cases: {_listing(ids)}"
    return (f"no case matches {pattern!r}{hint}; {listed} ({len(ids)} case(s); a pattern "
            f"matches a case's id or name, wildcards * ? [] allowed)")


def _by_samples(exp: Experiment, samples: int) -> tuple[list, list]:
    mc = getattr(exp.config, "montecarlo", None)
    if mc is None:
        return exp.cases, [("--samples", "the experiment has no Monte Carlo block "
                                         "(montecarlo:); --samples is for Monte Carlo "
                                         "experiments (--limit takes the first N cases)")]
    if samples > mc.samples:
        return exp.cases, [("--samples", f"{samples} is more than the {mc.samples} samples "
                                         f"the experiment draws (montecarlo.samples): "
                                         f"--samples runs the first N of them")]
    return [c for c in exp.cases if c.sample is None or c.sample < samples], []


def select_cases(exp: Experiment, case=(), limit: int | None = None,
                 samples: int | None = None) -> Experiment:
    """The experiment reduced to a subset of its cases.

    Parameters
    ----------
    exp : Experiment
        A loaded experiment (:func:`orchestrator.sweep.cases.load_experiment`).
    case : sequence of str, optional
        Patterns (:func:`fnmatch.fnmatchcase`: an exact id or name, or ``* ? []``
        wildcards); a case matching any of them is kept. Empty: every case.
    limit : int, optional
        Keep the first ``limit`` cases (>= 1) of those selected.
    samples : int, optional
        Monte Carlo only: keep the cases of the first ``samples`` samples (1 to
        ``montecarlo.samples``): the same draws, ids and values as in the full run.

    Returns
    -------
    Experiment
        ``exp`` itself when nothing is asked; otherwise a copy with the selected
        ``cases`` (in the experiment's order), ``selection`` = ``{"of": all cases,
        "selected": n, "case": [...], "limit": ..., "samples": ...}`` and ``excluded``
        (the ids not selected).

    Raises
    ------
    ExperimentError
        A pattern that matches no case (the message suggests near names and lists the
        cases), ``samples`` for an experiment without Monte Carlo or above its sample
        count, or a selection that keeps no case; location ``--case`` / ``--samples``.
    """
    case = list(case or ())
    if not case and limit is None and samples is None:
        return exp
    problems = []
    chosen = exp.cases
    if samples is not None:
        chosen, problems = _by_samples(exp, samples)
    for pattern in case:
        if not any(fnmatch.fnmatchcase(c.id, pattern) or fnmatch.fnmatchcase(c.name, pattern)
                   for c in exp.cases):
            problems.append(("--case", _unknown(pattern, exp.cases)))
    if case:
        chosen = [c for c in chosen if any(fnmatch.fnmatchcase(c.id, p) or
                                           fnmatch.fnmatchcase(c.name, p) for p in case)]
    if not problems and not chosen:
        problems.append(("--case", f"the patterns {', '.join(map(repr, case))} match no "
                                   f"case of the first {samples} sample(s)"))
    if problems:
        raise ExperimentError(problems, str(exp.path or "<dict>"))
    chosen = chosen[:limit] if limit is not None else chosen
    kept = {c.id for c in chosen}
    selection = {"of": len(exp.cases), "selected": len(chosen), "case": case,
                 "limit": limit, "samples": samples}
    return dataclasses.replace(exp, cases=list(chosen), selection=selection,
                               excluded=[c.id for c in exp.cases if c.id not in kept])


def selection_text(exp: Experiment) -> str:
    """One line saying a run is a subset, for summary.md and the terminal.

    Parameters
    ----------
    exp : Experiment
        The experiment run (after :func:`select_cases`).

    Returns
    -------
    str
        ``"subset: 3 of 1000 cases (--case 'fl_*', --limit 3)"``; ``""`` for a full run.
    """
    sel = exp.selection
    if not sel:
        return ""
    how = [f"--case {p!r}" for p in sel.get("case") or ()]
    how += [f"--{k} {sel[k]}" for k in ("samples", "limit") if sel.get(k) is not None]
    return f"subset: {sel['selected']} of {sel['of']} cases ({', '.join(how)})"


__all__ = ["select_cases", "selection_text"]
