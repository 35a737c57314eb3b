"""Which FMI interface a component runs through: Co-Simulation or Model Exchange.

``interface:`` on a component names one (:data:`~orchestrator.system.schema.INTERFACES`);
omitted, a component runs as Co-Simulation where its FMU has that interface and as Model
Exchange (with the integrator of its ``solver:``, orchestrator.cosim.me) otherwise.
"""

from __future__ import annotations

from orchestrator.system.modelinfo import ModelInfo

CO_SIMULATION, MODEL_EXCHANGE = "co-simulation", "model-exchange"


def chosen_interface(requested: str | None, model: ModelInfo) -> tuple[str | None, str | None]:
    """The interface a component runs through.

    Parameters
    ----------
    requested : str or None
        The component's ``interface:`` (None: omitted).
    model : ModelInfo
        Its FMU's model (``capabilities``: Co-Simulation, ``model_exchange``).

    Returns
    -------
    interface : str or None
        ``"co-simulation"`` or ``"model-exchange"``; None if the FMU lacks the one asked.
    problem : str or None
        Why not (naming the interface asked and those the FMU has).
    """
    has = {CO_SIMULATION: "modelIdentifier" in model.capabilities,
           MODEL_EXCHANGE: "modelIdentifier" in model.model_exchange}
    if requested is None:
        return (CO_SIMULATION if has[CO_SIMULATION] else MODEL_EXCHANGE), None
    if has[requested]:
        return requested, None
    offered = ", ".join(k for k, v in has.items() if v) or "none"
    return None, (f"the FMU has no {requested} interface (it has: {offered})")
