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
- **Delayed connections** (``delay: 1``, reference loop only): at the start of step k the
  source's value at t_k is copied into a slot of the store the input gathers from, so the
  input holds it all through step k (refreshes included); it is no feedthrough edge.
- **Algebraic loops** (reference loop only): wherever the refresh would refresh an FMU
  of a loop (at the end of the step, Gauss-Seidel's ``pre``), the whole loop is solved
  instead (:mod:`orchestrator.cosim.loops`), once per refresh pass. A ``redo-step`` loop
  is instead stepped as one slot where its first FMU would step (Jacobi: after the other
  FMUs' inputs are set), redone until it converges; its FMUs are never refreshed.
- **Recorded-only outputs** (recorded, connected to nothing) are read at the end of a
  step some observer observes, after every other read of that step (an FMU with
  ``m > 1``: at the end of its own step if an observed count falls before its next one).
  The NaN check sees them only when they are read.
"""

from __future__ import annotations

import math

from orchestrator.cosim import where as _where
from orchestrator.cosim.ending import EndNow, end_request
from orchestrator.cosim.failures import (
    DO_STEP,
    GET_OUTPUTS,
    GET_RECORDED,
    GET_REFRESH,
    SET_INPUTS,
    SET_REFRESH,
    check_finite,
    check_status,
    fail_at,
)
from orchestrator.cosim.native.lib import enabled, unavailable_reason
from orchestrator.cosim.native.loop import compile_plan, run_native
from orchestrator.cosim.slave import WARNING

JACOBI = ("jacobi", "jacobi-libcosim")


# The steps of do_step, each one FMI phase of one slot (``sp``, a SlavePlan of ``p``); ``t``
# [s] is the time a failure is reported at; each raises RunFailedError on a status above
# warning (orchestrator.cosim.failures).
def set_inputs(p, sp, t: float, call: str = SET_INPUTS) -> None:
    """Set inputs: gather ``sp``'s inputs from the stores and set them."""
    _where.mark(sp.index, _where.CODE_OF[call], t)  # the supervision record
    check_status(p, sp.index, call, p.transfer(sp), t)


def step(p, sp, t: float, k: int) -> None:
    """Step: ``sp``'s doStep from ``t`` = t_k [s] over ``sp.m * p.h``; an FMU-requested
    end (:func:`orchestrator.cosim.ending.end_request`) is kept in ``p.ended`` (the first
    of the run), and one inside the step raises :class:`~orchestrator.cosim.ending.EndNow`."""
    seen = len(sp.slave.messages)
    h = sp.m * p.h
    _where.mark(sp.index, _where.STEP, t)
    st = sp.slave.do_step(t, h, 1)
    if st > WARNING:
        ended = end_request(p, sp.index, st, t, h, p.time(k + sp.m), seen)
        if ended is None:
            raise fail_at(p, sp.index, DO_STEP, st, t)
        if p.ended is None:
            p.ended = ended
        if not ended.complete:
            raise EndNow


def get_outputs(p, sp, t: float, call: str = GET_OUTPUTS) -> None:
    """Get outputs: read ``sp``'s connected outputs into the stores."""
    _where.mark(sp.index, _where.CODE_OF[call], t)
    check_status(p, sp.index, call, sp.slave.pull(), t)


def refresh(p, sp, t: float) -> None:
    """Feedthrough refresh: ``sp``'s inputs set and its outputs read again, no step."""
    set_inputs(p, sp, t, SET_REFRESH)
    get_outputs(p, sp, t, GET_REFRESH)


def refresh_all(p, indices, t: float) -> None:
    """Feedthrough refresh of the slaves ``indices`` in order, where the plan has
    algebraic loops: the first FMU of a loop met solves that loop
    (:meth:`~orchestrator.cosim.loops.LoopSolver.solve`), its other FMUs are skipped; the
    FMUs of a ``redo-step`` loop are skipped (their outputs are those of their converged
    step)."""
    done = set()
    for i in indices:
        solver = p.loops.get(i)
        if solver is None:
            refresh(p, p.slave_plans[i], t)
        elif id(solver) not in done and not solver.redo:
            done.add(id(solver))
            solver.solve(p, t)


def redo_loops(p, slots):
    """The ``redo-step`` loop solvers among ``slots`` (in order, each once) and the slave
    indices of their FMUs."""
    solvers = {}
    for sp in slots:
        solver = p.loops.get(sp.index)
        if solver is not None and solver.redo:
            solvers.setdefault(id(solver), solver)
    members = {m.index for s in solvers.values() for m in s.members}
    return list(solvers.values()), members


def step_redone(p, solver, k: int, t: float) -> None:
    """A ``redo-step`` loop's step k (Gauss-Seidel: the stale feedthrough FMUs upstream of
    its FMUs refreshed first), redone until it converges
    (:meth:`~orchestrator.cosim.loops.LoopSolver.redo_step`)."""
    own = {m.index for m in solver.members}
    upstream = [j for m in solver.members for j in p.pre[m.index] if j not in own]
    refresh_all(p, list(dict.fromkeys(upstream)), t)
    solver.redo_step(p, k, step)


def observed_within(observers, n: int, m: int) -> bool:
    """Whether some observer observes a step count in ``n .. n+m-1`` (each observes the
    multiples of its ``every``)."""
    return any(-n % o.every < m for o in observers)


def do_step(p, k: int, observers=(), after: int = -1) -> None:
    """Step ``k`` of the plan ``p``, from t_k to t_{k+1} (see the module docstring).

    Parameters
    ----------
    p : Plan
        The initialised :class:`~orchestrator.cosim.plan.Plan`.
    k : int
        The step index, 0 .. ``p.n_steps - 1``: t_k = t0 + k h [s].
    observers : sequence of Observer
        Those whose ``every`` divides ``k + 1`` observe step count ``k + 1`` at the end.
    after : int
        -1: the whole step; else the rest of a step in which ``p.sequence[after]`` has
        just stepped (the compiled loop stopped there for an FMU-requested end): the
        slots before it and its own inputs and step are not made again.

    Raises
    ------
    RunFailedError
        At the first failed call or non-finite value (the instance, the call, the time
        and the FMU's message).
    """
    h, t, n = p.h, p.time(k), k + 1
    slots = p.sequence
    if p.delays is not None and after < 0:  # delayed inputs: their sources at t_k
        p.hold_delayed()
    if p.algorithm in JACOBI:  # every input from t_k: all set, all step, all read
        starting = [sp for sp in slots[after + 1:] if k % sp.m == 0]
        redone, members = redo_loops(p, starting) if p.loops else ((), ())
        starting = [sp for sp in starting if sp.index not in members]
        for sp in starting if after < 0 else ():
            set_inputs(p, sp, t)
        for solver in redone:  # a redo-step loop: stepped until it converges, outputs read
            solver.redo_step(p, k, step)
        for sp in starting:
            step(p, sp, t, k)
        for sp in slots:
            if n % sp.m == 0 and sp.index not in members:
                get_outputs(p, sp, t + h)
    else:  # Gauss-Seidel: one slot after the other
        redone = set()
        for sp in slots[max(after, 0):]:
            solver = p.loops.get(sp.index) if p.loops else None
            if solver is not None and solver.redo:  # its loop stepped at its first FMU
                if id(solver) not in redone:
                    redone.add(id(solver))
                    step_redone(p, solver, k, t)
                continue
            if k % sp.m == 0 and after < 0:
                if p.loops:
                    refresh_all(p, p.pre[sp.index], t)
                else:
                    for j in p.pre[sp.index]:
                        refresh(p, p.slave_plans[j], t)
                set_inputs(p, sp, t)
                step(p, sp, t, k)
            after = -1
            if n % sp.m == 0:
                get_outputs(p, sp, t + h)
    if p.loops:  # feedthrough refresh at the end of the step, algebraic loops solved
        refresh_all(p, [i for i in p.refresh if n % p.slave_plans[i].m == 0], t + h)
    for i in p.refresh if not p.loops else ():  # feedthrough refresh at the end of the step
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
        if p.ended is not None:  # an FMU-requested end: this step was the last
            break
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
        ``GYROBOT_NATIVE=0``, every slave an FMU, at most a Recorder and a StepRecorder
        observing, no
        refresh before a Gauss-Seidel slot), else the reference loop; True: the compiled
        loop; False: the reference loop.

    Returns
    -------
    str
        The loop that ran, ``"native"`` or ``"python"`` (also ``p.loop``); after an
        FMU-requested end (:mod:`orchestrator.cosim.ending`) ``p.ended`` says which FMU
        ended the run and when.

    Raises
    ------
    RunFailedError
        At the first failure; the rows recorded so far stay.
    ValueError
        ``native=True`` and the compiled loop cannot run this plan.
    """
    try:
        return _run_loop(p, observers, progress, chunk, native)
    except EndNow:  # an FMU ended the run inside a step: the rows up to t_k stay
        return p.loop


def _run_loop(p, observers, progress, chunk, native) -> str:
    if native is not False:
        loop = compile_plan(p, observers) if native or enabled() else None
        if loop is not None:
            p.loop = "native"
            k = run_native(p, loop, progress, chunk)
            if k is not None:  # stopped after slot k[1] of step k[0] stepped: finish it
                do_step(p, k[0], observers, k[1])
            return "native"
        if native:
            raise ValueError("the native loop cannot run this plan: "
                             + (unavailable_reason() or "not every slave is an FMU, an "
                                "observer other than a Recorder and a StepRecorder, or the "
                                "coupling needs a "
                                "refresh before a slot"))
    p.loop = "python"
    run_reference(p, observers, progress, chunk)
    return "python"
