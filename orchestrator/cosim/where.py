"""The supervision record: which instance is about to make which FMI call, at what time.

A supervised run (:mod:`orchestrator.cosim.supervise`) steps its FMUs in a child
process; when that process dies (a segfault, ``abort()``, ``exit()`` inside an FMU) or
stops answering (a hang), the parent names the instance, the call and the time from
this record, which lives in memory shared with the parent. The compiled loop writes it
before every call it makes (``GYRO_MARK`` in ``orchestrator/cosim/native/_loop.h``: four
stores, no system call), the reference loop before each of its calls, and the run's
Python code before each set-up and clean-up phase (:func:`mark`). Outside a supervised
child the record is a private structure nobody reads.

Each mark increments ``seq``: a parent that sees ``seq`` unchanged for longer than the
step timeout knows that one call has not returned.
"""

from __future__ import annotations

import ctypes

from orchestrator.cosim import failures
from orchestrator.cosim.native.lib import Where

#: the codes of the calls (1 .. 8: ``gyro_plan.fail_where`` of the compiled loop, whose
#: time is t_k (0) or t_{k+1} (1)); the Python phases from 20 on
PUSH, STEP, PULL, REFRESH_SET, REFRESH_GET, RECORDED = 1, 2, 3, 4, 5, 6
LOAD, INITIALISE, TERMINATE, FREE = 20, 21, 22, 23
CALLS = {PUSH: (failures.SET_INPUTS, 0), STEP: (failures.DO_STEP, 0),
         PULL: (failures.GET_OUTPUTS, 1), REFRESH_SET: (failures.SET_REFRESH, 1),
         REFRESH_GET: (failures.GET_REFRESH, 1), RECORDED: (failures.GET_RECORDED, 1),
         LOAD: ("loading the FMU (fmi2Instantiate)", 0),
         INITIALISE: ("initialisation", 0), TERMINATE: ("fmi2Terminate", 0),
         FREE: ("fmi2FreeInstance", 0)}
#: the reference loop's call names -> their codes
CODE_OF = {name: code for code, (name, _) in CALLS.items() if code < LOAD}

#: the record this process writes: private, or shared with a supervising parent
RECORD = Where(seq=0, k=-1, slot=-1, call=0, t=0.0)


def use(record: Where) -> None:
    """Write the marks of this process into ``record`` (a supervised child's shared one).

    Parameters
    ----------
    record : Where
        The structure, e.g. in an anonymous shared mmap.
    """
    global RECORD
    RECORD = record


def address() -> int:
    """The address of :data:`RECORD`, for the compiled loop's ``gyro_plan.where``."""
    return ctypes.addressof(RECORD)


def mark(slot: int, call: int, t: float) -> None:
    """Record that slave ``slot`` is about to make ``call`` at ``t``.

    Parameters
    ----------
    slot : int
        The slave's index in the plan (its component's position in the system), or -1
        for none in particular.
    call : int
        A code of :data:`CALLS`.
    t : float
        The time [s] the call is reported at.
    """
    r = RECORD
    r.k, r.slot, r.call, r.t = -1, slot, call, t
    r.seq += 1


def describe(record: Where, names: list[str], fmi3: list[bool], t0: float, h: float,
             n_steps: int, stop: float) -> tuple[str, str, float]:
    """What the record says: the instance, the call and its time.

    Parameters
    ----------
    record : Where
        The record read after the child stopped.
    names : list of str
        The instances, in plan order.
    fmi3 : list of bool
        Whether each is an FMI 3.0 FMU (its calls named ``fmi3...``).
    t0, h : float
        The start time and the step [s] (t_k = t0 + k h).
    n_steps : int
        The number of steps (t at n_steps is ``stop``).
    stop : float
        The stop time [s].

    Returns
    -------
    tuple of (str, str, float)
        The instance (``"master"`` before the first mark or for none in particular),
        the call, the time [s].
    """
    slot, call = int(record.slot), int(record.call)
    instance = names[slot] if 0 <= slot < len(names) else "master"
    name, later = CALLS.get(call, ("the run's set-up", 0))
    if 0 <= slot < len(fmi3) and fmi3[slot] and name.startswith("fmi2"):
        name = "fmi3" + name[4:]
    if record.k >= 0:  # the compiled loop marks the step, not the time
        n = int(record.k) + later
        t = stop if n >= n_steps else t0 + n * h
    else:
        t = float(record.t)
    return instance, name, t


__all__ = ["CALLS", "CODE_OF", "RECORD", "address", "describe", "mark", "use"]
