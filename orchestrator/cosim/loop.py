"""The stepping loop: the reference loop (:func:`do_step`, the specification of the
coupling semantics, docs/system.md) and :func:`run_loop`, which runs a plan by the
compiled loop (:mod:`orchestrator.cosim.native.loop`, the same steps bit for bit)
whenever it can, else by the reference loop.

Time is a step count: step ``k`` goes from ``t_k = t0 + k h`` to ``t_{k+1}``; ``t_k`` is
computed, never accumulated, and the last grid point is ``stop`` exactly. Inputs are held
(zero-order hold) over each step. What an input sees during step k:

- **Jacobi**: every input holds its source's value at ``t_k``. Outputs with direct
  feedthrough are brought up to date at the end of the step (the feedthrough refresh:
  their FMU's inputs set, outputs read again, in the order of the feedthrough graph),
  so a feedthrough chain adds no delay; a state output reaches its targets one step late.
- **jacobi-libcosim**: libcosim's fixed-step algorithm: Jacobi without the feedthrough
  refresh, and libcosim's initialisation (:mod:`orchestrator.cosim.initialise`).
- **Gauss-Seidel** (order given, or the topological order of the direct-feedthrough
  graph): the FMUs step one after the other; right before an FMU steps, the stale
  feedthrough FMUs upstream of it are refreshed (``pre``) and its inputs are set from
  the latest values. A feedthrough FMU placed before one of its feedthrough sources is
  refreshed at the end of the step.
- **Decimation**: an FMU with ``step_multiple = m`` steps at the k with ``k % m == 0``
  from ``t_k`` with step ``m h``; its outputs are read when the step count reaches a
  multiple of m and hold their previous values in between.
- **Recorded-only outputs** (recorded, connected to nothing) are read at the end of a
  step some observer observes, after every other read of that step (an FMU with
  ``m > 1``: at the end of its own step if an observed count falls before its next one).
  The NaN check sees them only when they are read.
"""

from __future__ import annotations

import math

from orchestrator.cosim import where as _where
from orchestrator.cosim.failures import (
    DO_STEP,
    GET_OUTPUTS,
    GET_RECORDED,
    GET_REFRESH,
    SET_INPUTS,
    SET_REFRESH,
    check_finite,
    check_status,
)
from orchestrator.cosim.native.lib import enabled, unavailable_reason
from orchestrator.cosim.native.loop import compile_plan, run_native

JACOBI = ("jacobi", "jacobi-libcosim")


# The steps of do_step, each one FMI phase of one slot (``sp``, a SlavePlan of ``p``); ``t``
# [s] is the time a failure is reported at; each raises RunFailedError on a status above
# warning (orchestrator.cosim.failures).
def set_inputs(p, sp, t: float, call: str = SET_INPUTS) -> None:
    """Set inputs: gather ``sp``'s inputs from the stores and set them."""
    _where.mark(sp.index, _where.CODE_OF[call], t)  # the supervision record
    check_status(p, sp.index, call, p.transfer(sp), t)


def step(p, sp, t: float) -> None:
    """Step: ``sp``'s doStep from ``t`` [s] over ``sp.m * p.h``."""
    _where.mark(sp.index, _where.STEP, t)
    check_status(p, sp.index, DO_STEP, sp.slave.do_step(t, sp.m * p.h, 1), t)


def get_outputs(p, sp, t: float, call: str = GET_OUTPUTS) -> None:
    """Get outputs: read ``sp``'s connected outputs into the stores."""
    _where.mark(sp.index, _where.CODE_OF[call], t)
    check_status(p, sp.index, call, sp.slave.pull(), t)


def refresh(p, sp, t: float) -> None:
    """Feedthrough refresh: ``sp``'s inputs set and its outputs read again, no step."""
    set_inputs(p, sp, t, SET_REFRESH)
    get_outputs(p, sp, t, GET_REFRESH)


def observed_within(observers, n: int, m: int) -> bool:
    """Whether some observer observes a step count in ``n .. n+m-1`` (each observes the
    multiples of its ``every``)."""
    return any(-n % o.every < m for o in observers)


def do_step(p, k: int, observers=()) -> None:
    """Step ``k`` of the plan ``p``, from t_k to t_{k+1} (see the module docstring).

    Parameters
    ----------
    p : Plan
        The initialised :class:`~orchestrator.cosim.plan.Plan`.
    k : int
        The step index, 0 .. ``p.n_steps - 1``: t_k = t0 + k h [s].
    observers : sequence of Observer
        Those whose ``every`` divides ``k + 1`` observe step count ``k + 1`` at the end.

    Raises
    ------
    RunFailedError
        At the first failed call or non-finite value (the instance, the call, the time
        and the FMU's message).
    """
    h, t, n = p.h, p.time(k), k + 1
    slots = p.sequence
    if p.algorithm in JACOBI:  # every input from t_k: all set, all step, all read
        starting = [sp for sp in slots if k % sp.m == 0]
        for sp in starting:
            set_inputs(p, sp, t)
        for sp in starting:
            step(p, sp, t)
        for sp in slots:
            if n % sp.m == 0:
                get_outputs(p, sp, t + h)
    else:  # Gauss-Seidel: one slot after the other
        for sp in slots:
            if k % sp.m == 0:
                for j in p.pre[sp.index]:
                    refresh(p, p.slave_plans[j], t)
                set_inputs(p, sp, t)
                step(p, sp, t)
            if n % sp.m == 0:
                get_outputs(p, sp, t + h)
    for i in p.refresh:  # feedthrough refresh at the end of the step
        sp = p.slave_plans[i]
        if n % sp.m == 0:
            refresh(p, sp, t + h)
    for sp in slots:  # recorded-only reads
        if sp.has_recorded and n % sp.m == 0 and observed_within(observers, n, sp.m):
            check_status(p, sp.index, GET_RECORDED, sp.slave.pull_recorded(), t + h)
    if not math.isfinite(p.real_store.sum()):  # NaN check
        check_finite(p, p.time(n))
    for o in observers:  # observe
        if n % o.every == 0:
            o.observe(n)


def run_reference(p, observers=(), progress=None, chunk: int = 0) -> None:
    """Steps 0 .. n_steps-1 by :func:`do_step` (the reference loop).

    Parameters
    ----------
    p, observers, progress, chunk
        As :func:`run_loop`: ``progress(n)`` after every ``chunk`` steps and at the end.

    Raises
    ------
    RunFailedError
        At the first failed call or non-finite value.
    """
    chunk = chunk or p.n_steps
    for k in range(p.n_steps):
        do_step(p, k, observers)
        n = k + 1
        if progress is not None and (n % chunk == 0 or n == p.n_steps):
            progress(n)


def run_loop(p, observers=(), progress=None, chunk: int = 0, native: bool | None = None) -> str:
    """Step the initialised plan ``p`` from t0 to stop.

    Parameters
    ----------
    p : Plan
        After :func:`orchestrator.cosim.initialise.initialise` (with the same observers).
    observers : sequence of Observer
        Called after the steps they observe (:mod:`orchestrator.cosim.observers`).
    progress : callable, optional
        ``progress(n)`` every ``chunk`` steps and at the end (``n`` the steps done); it
        may raise (an interrupt) to stop the run.
    chunk : int
        Steps between two progress calls (0: only at the end).
    native : bool or None
        None: the compiled loop whenever it can (built, not switched off by
        ``GYROBOT_NATIVE=0``, every slave an FMU, at most a Recorder observing, no
        refresh before a Gauss-Seidel slot), else the reference loop; True: the compiled
        loop; False: the reference loop.

    Returns
    -------
    str
        The loop that ran, ``"native"`` or ``"python"`` (also ``p.loop``).

    Raises
    ------
    RunFailedError
        At the first failure; the rows recorded so far stay.
    ValueError
        ``native=True`` and the compiled loop cannot run this plan.
    """
    if native is not False:
        loop = compile_plan(p, observers) if native or enabled() else None
        if loop is not None:
            p.loop = "native"
            run_native(p, loop, progress, chunk)
            return "native"
        if native:
            raise ValueError("the native loop cannot run this plan: "
                             + (unavailable_reason() or "not every slave is an FMU, an "
                                "observer other than a Recorder, or the coupling needs a "
                                "refresh before a slot"))
    p.loop = "python"
    run_reference(p, observers, progress, chunk)
    return "python"
