"""Units on a YAML connection (docs/system.md, "Units on connections"): two units of one
dimension are converted (factor/offset from the FMUs' UnitDefinitions), other pairs are
refused naming both units. The arithmetic is the SSP import's
(orchestrator.ssp.read.unit_problem / unit_conversion)."""

from __future__ import annotations


def connection_units(text: str, ends, models) -> tuple[tuple[float, float], str | None]:
    """The conversion a Real connection needs between its ends' units.

    Parameters
    ----------
    text : str
        The connection (``"a.y -> b.u"``), for the message.
    ends : tuple of Variable
        The source and target variables (their ``unit``).
    models : tuple of ModelInfo
        The source's and the target's models (their ``units``: UnitDefinitions).

    Returns
    -------
    (factor, offset) : tuple of float
        ``target = factor * source + offset``; (1.0, 0.0) for one unit or a side
        without a unit.
    problem : str or None
        Units of different dimensions, or a unit without a UnitDefinition, named.
    """
    a, b = ends[0].unit, ends[1].unit
    if a == b or a is None or b is None:
        return (1.0, 0.0), None
    # only for two different units: ssp.read (xml.etree) stays off the start-up path
    from orchestrator.ssp.read import unit_conversion, unit_problem

    defs = {}
    for unit, model in ((a, models[0]), (b, models[1])):
        known = getattr(model, "units", None) or {}
        if unit in known:
            defs[unit] = known[unit]
    msg = unit_problem(a, b, defs, "the FMU's UnitDefinitions")
    if msg:
        return (1.0, 0.0), f"{text!r}: [{a}] -> [{b}]: {msg}"
    return unit_conversion(a, b, defs), None
