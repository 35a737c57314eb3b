"""FMU-requested ends of a run: an FMU that asks the master to stop the simulation (FMI
2.0: ``fmi2DoStep`` returns ``fmi2Discard`` and ``fmi2GetBooleanStatus(fmi2Terminated)``
is true; FMI 3.0: ``fmi3DoStep`` sets ``terminateSimulation``) ends the run normally.

Both loops (:mod:`orchestrator.cosim.loop`, :mod:`orchestrator.cosim.native.loop`) decide
through :func:`end_request`, so the same step ends the same run with the same rows:

- a request is a normal end only when the FMU logged nothing at level error or worse
  during that step and its status is at most discard (an FMU that rejects its step with
  an error message, such as gyrobot's gyroscope hitting the wall, still fails the run);
- when the FMU completed the step (FMI 3.0, and FMI 2.0 with ``fmi2LastSuccessfulTime``
  at the step's end), the step is finished for every FMU (the others step, outputs are
  read, the row at t_{k+1} is recorded as usual) and the loop stops after it;
- when an FMI 2.0 FMU stopped inside the step (``fmi2LastSuccessfulTime`` before its
  end), the loop stops at once: the last row is the one at t_k, and the end is reported
  at the FMU's last successful time.

The run's result then has status ``ok`` and its :class:`Ended` (``RunResult.ended``,
``metadata["ended_by"]``): the instance, the call and the time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from orchestrator.cosim.slave import DISCARD, ERROR


@dataclass(frozen=True)
class Ended:
    """An FMU-requested end: ``instance`` asked for it in ``call``; the run ended at
    ``time`` [s]; ``complete`` is False when the FMU stopped inside its step (the last row
    is then the step's start)."""

    instance: str
    call: str
    time: float
    complete: bool = True

    def __str__(self):
        return (f"ended by {self.instance} at t={self.time:.9g} s ({self.call} requested "
                f"the end of the simulation)")

    def as_dict(self) -> dict:
        """The metadata entry ``ended_by``."""
        return {"instance": self.instance, "call": self.call, "time": self.time,
                "complete": self.complete}


class EndNow(Exception):  # noqa: N818 (a control-flow signal, not an error)
    """Raised by a loop to stop inside a step (an :class:`Ended` with ``complete``
    False); :func:`orchestrator.cosim.loop.run_loop` catches it."""


def end_request(p, i: int, status: int, t: float, h: float, t_end: float,
                seen: int) -> Ended | None:
    """Whether slave ``i``'s step from ``t`` that returned ``status`` is an FMU-requested
    end (see the module docstring).

    Parameters
    ----------
    p : Plan
        The run's :class:`~orchestrator.cosim.plan.Plan`.
    i : int
        The slave's index in ``p.slaves``.
    status : int
        What its do_step returned (above warning).
    t, h : float
        The step's communication point and size [s].
    t_end : float
        The grid time the step ends at [s] (``p.time(k + m)``).
    seen : int
        The length of the slave's ``messages`` before the step.

    Returns
    -------
    Ended or None
        The end (its time: the step's end, or the FMU's last successful time); None when
        the status is a failure.
    """
    s = p.slaves[i]
    if status > DISCARD or any(st >= ERROR for st, _c, _t in s.messages[seen:]):
        return None
    at = s.end_requested(t, h)
    if at is None:
        return None
    complete = math.isclose(at, t_end, rel_tol=1e-12, abs_tol=1e-12 * max(1.0, abs(h)))
    call = "fmi3DoStep" if str(s.model.fmi_version).startswith("3.") else "fmi2DoStep"
    return Ended(p.names[i], call, t_end if complete else at, complete)


__all__ = ["EndNow", "Ended", "end_request"]
