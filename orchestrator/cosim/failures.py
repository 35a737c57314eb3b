"""How the loops report a failure: the FMI calls' names and the
:class:`~orchestrator.errors.RunFailedError` of a failed call or a non-finite value.

Both loops (the reference loop, :mod:`orchestrator.cosim.loop`, and the compiled one,
:mod:`orchestrator.cosim.native.loop`) report through these, so a failure names the same
instance, call, time and message whichever ran.
"""

from __future__ import annotations

import numpy as np

from orchestrator.cosim.slave import FATAL, WARNING
from orchestrator.errors import Failure, RunFailedError, status_name

#: the stepping loop's FMI calls as a failure names them (FMI 2.0 names: :func:`fail_at`
#: renames them for an FMI 3.0 FMU)
SET_INPUTS, DO_STEP, GET_OUTPUTS = "fmi2Set* (inputs)", "fmi2DoStep", "fmi2Get* (outputs)"
SET_REFRESH = "fmi2Set* (feedthrough refresh)"
GET_REFRESH = "fmi2Get* (feedthrough refresh)"
GET_RECORDED = "fmi2Get* (recorded outputs)"
NAN_CHECK = "NaN check"


def fail_at(p, i: int, call: str, status: int, t: float) -> RunFailedError:
    """The error of slave ``i``'s ``call`` that returned ``status`` at ``t``.

    Parameters
    ----------
    p : Plan
        The run's :class:`~orchestrator.cosim.plan.Plan`.
    i : int
        The slave's index in ``p.slaves``.
    call : str
        The call's name (an FMI 2.0 ``fmi2...`` name is given as ``fmi3...`` for an FMI
        3.0 FMU).
    status : int
        The FMI status it returned; after ``fatal`` the slave is marked so that no further
        call is made to it.
    t : float
        The time [s] the failure is reported at.

    Returns
    -------
    RunFailedError
        With the FMU's own last error message.
    """
    s = p.slaves[i]
    if status == FATAL and hasattr(s, "mark_fatal"):
        s.mark_fatal()
    if call.startswith("fmi2") and str(s.model.fmi_version).startswith("3."):
        call = "fmi3" + call[4:]
    return RunFailedError(Failure(p.names[i], call, t, status_name(status), s.last_error()))


def check_status(p, i: int, call: str, status: int, t: float) -> None:
    """Raise :func:`fail_at`'s error if ``status`` is worse than warning.

    Parameters
    ----------
    p, i, call, status, t
        As :func:`fail_at`.

    Raises
    ------
    RunFailedError
        ``status`` is above warning.
    """
    if status > WARNING:
        raise fail_at(p, i, call, status, t)


def check_finite(p, t: float) -> None:
    """Check that every value in the Real store is finite.

    Parameters
    ----------
    p : Plan
        The run's :class:`~orchestrator.cosim.plan.Plan` (its ``real_store``).
    t : float
        The time [s] a failure is reported at.

    Raises
    ------
    RunFailedError
        Call :data:`NAN_CHECK`, naming the instance and variable of the first non-finite
        value, the value, and how many more there are.
    """
    bad = np.flatnonzero(~np.isfinite(p.real_store))
    if bad.size:
        i, var = p.real_owner[int(bad[0])]
        value = p.real_store[bad[0]]
        others = len(bad) - 1
        raise RunFailedError(Failure(p.names[i], NAN_CHECK, t, "non-finite output",
                                     f"{var} = {value}" + (f" (and {others} more)" if others
                                                           else "")))
