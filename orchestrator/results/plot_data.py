"""What the plots read from an experiment's result, beside the time series: the cases
drawn, a case's parameter values and law, a recorded column's unit, the singular steps
(:mod:`orchestrator.results.plots`, :mod:`orchestrator.results.plots_summary`; the
metrics' units: :data:`orchestrator.results.metrics.UNITS`)."""

from __future__ import annotations

import numpy as np

#: the counter of regularised steps when the metric spec names none
SINGULAR_COLUMN = "controller.singular_steps"


def cases(result) -> list:
    """The experiment's cases that have a run with at least one recorded row.

    Parameters
    ----------
    result : ExperimentResult

    Returns
    -------
    list of Case
        In the experiment's order.
    """
    return [c for c in result.experiment.cases
            if c.id in result.runs and len(result.runs[c.id].dataframe)]


def param(result, case, instance: str, name: str, default=None):
    """A case's parameter value.

    Parameters
    ----------
    result : ExperimentResult
    case : Case
    instance, name : str
        The component instance and its parameter.
    default : object, optional
        When neither source has it.

    Returns
    -------
    object
        The resolved configuration in the run's metadata, then the overrides applied to
        the case, then ``default``.
    """
    run = result.runs.get(case.id)
    try:
        params = run.metadata["config"]["components"][instance].get("parameters", {})
        if name in params:
            return params[name]
    except (AttributeError, KeyError, TypeError):
        pass
    return (getattr(case, "applied", None) or {}).get(f"{instance}.{name}", default)


def law(result, case) -> str:
    """The case's control law (the controller's ``law`` parameter; default "fl")."""
    return str(param(result, case, "controller", "law", "fl"))


def status_note(result, case) -> str:
    """``" (FAILED)"`` for a case whose run failed, else ``""``."""
    return "" if result.runs[case.id].ok else " (FAILED)"


def unit(result, case, column: str) -> str:
    """The unit of a recorded column, or of a parameter ``instance.name``.

    Parameters
    ----------
    result : ExperimentResult
    case : Case or None
        The case whose run and system are asked (None: the first case).
    column : str
        ``instance.variable``.

    Returns
    -------
    str
        The run's metadata ``units`` entry, else the unit the component's model
        description declares, else ``""`` (dimensionless or unknown).
    """
    case = case if case is not None else result.experiment.cases[0]
    run = result.runs.get(case.id) if case.id in result.runs else None
    units = (getattr(run, "metadata", None) or {}).get("units") or {}
    if units.get(column):
        return str(units[column])
    instance, _, name = column.partition(".")
    try:
        var = case.system.components[instance].model.variables[name]
    except (AttributeError, KeyError, TypeError):
        return ""
    return var.unit or ""


def bracket(u: str) -> str:
    """``" [u]"``, or ``""`` for no unit."""
    return f" [{u}]" if u else ""


def singular_mask(df, column: str = SINGULAR_COLUMN) -> np.ndarray | None:
    """The samples at which the controller regularised a step (a singular step).

    Parameters
    ----------
    df : pandas.DataFrame
        A run's record.
    column : str, optional
        The controller's counter of regularised steps (an Integer output; the metric
        ``singular_steps`` is its last value, :mod:`orchestrator.results.metrics`).

    Returns
    -------
    numpy.ndarray of bool or None
        True where the counter went up since the previous sample (the first sample:
        where it is above 0); None when the column is not recorded.
    """
    if column not in df:
        return None
    n = df[column].to_numpy(float, na_value=np.nan)
    n = np.nan_to_num(n, nan=0.0)
    return np.diff(n, prepend=0.0) > 0


__all__ = ["SINGULAR_COLUMN", "bracket", "cases", "law", "param",
           "singular_mask", "status_note", "unit"]
