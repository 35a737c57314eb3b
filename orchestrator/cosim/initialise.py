"""The FMI initialisation of every slave of a plan: gyrobot's (to a fixed point) or
libcosim's (algorithm ``jacobi-libcosim``); docs/system.md."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from orchestrator.cosim import where as _where
from orchestrator.cosim.failures import check_finite, check_status, fail_at
from orchestrator.errors import RunFailedError, SlaveError


def _pull_all(s) -> int:
    """Read every pulled output of ``s``: connected and recorded-only."""
    return max(s.pull(), s.pull_recorded())


def initialise(p, parameters: dict[str, dict], start: dict[str, dict],
               observers=()) -> None:
    """Initialise every slave of ``p`` and hand the initial values to the observers.

    gyrobot's initialisation: instantiate -> bind -> setupExperiment ->
    enterInitializationMode -> parameters and start values -> outputs propagated through
    the connections in dependency order, to a fixed point -> exitInitializationMode in
    dependency order, each FMU's inputs set from its sources right before it exits ->
    propagated once more. With algorithm ``jacobi-libcosim``, libcosim's instead
    (:func:`initialise_libcosim`). Each observer is attached (``attach(p)``) first; after
    the NaN check at t0 each observes step count 0.

    Parameters
    ----------
    p : Plan
        From :func:`orchestrator.cosim.plan.plan`.
    parameters, start : dict of str to dict
        Per instance, the parameters and start values to set, by variable name.
    observers : sequence of Observer
        See :mod:`orchestrator.cosim.observers`.

    Raises
    ------
    RunFailedError
        A call failed (the instance, the call, t0 and the FMU's message), or a value is
        not finite.
    """
    t0 = p.t0
    for o in observers:
        o.attach(p)

    def guarded(i, fn, *args):
        _where.mark(i, _where.INITIALISE, t0)  # the supervision record
        try:
            return fn(*args)
        except SlaveError as exc:
            error = fail_at(p, i, exc.call, exc.status, t0)
            if not error.failure.message and exc.message:  # the FMU logged nothing: the
                # call's own reason (the OS's, when the shared library did not load)
                error = RunFailedError(replace(error.failure, message=exc.message))
            raise error from None

    for i, s in enumerate(p.slaves):
        guarded(i, s.instantiate)
    for i, s in enumerate(p.slaves):  # the buffers of the loop, bound once
        s.bind(*p.slave_plans[i].bind_args)
        if p.slave_plans[i].value_args is not None:  # the value store's types
            s.bind_values(*p.slave_plans[i].value_args)
    for i, s in enumerate(p.slaves):
        guarded(i, s.setup_experiment, t0, p.stop)
    for i, s in enumerate(p.slaves):
        guarded(i, s.enter_initialization_mode)
    for i, s in enumerate(p.slaves):
        n = p.names[i]
        for key, value in {**parameters.get(n, {}), **start.get(n, {})}.items():
            guarded(i, s.set_value, key, value)
    if p.algorithm == "jacobi-libcosim":
        initialise_libcosim(p, guarded)
    else:
        _initialise_to_fixed_point(p, guarded)
    if p.loops:  # algebraic loops solved at t0, then what they feed brought up to date
        _solve_loops(p)
    check_finite(p, t0)
    for o in observers:
        o.observe(0)


def _solve_loops(p) -> None:
    """After the initialisation: every algebraic loop solved at t0 and each other FMU's
    inputs set and outputs read again, in dependency order."""
    done = set()
    for i in p.dep_order:
        solver = p.loops.get(i)
        if solver is None:
            check_status(p, i, "fmi2Set* (after the loops)", p.transfer(p.slave_plans[i]),
                         p.t0)
            check_status(p, i, "fmi2Get* (after the loops)", _pull_all(p.slaves[i]), p.t0)
        elif id(solver) not in done:
            done.add(id(solver))
            solver.solve(p, p.t0)
            for sp in solver.members:  # the recorded-only outputs of the t0 row
                check_status(p, sp.index, "fmi2Get* (after the loops)",
                             sp.slave.pull_recorded(), p.t0)


def _initialise_to_fixed_point(p, guarded) -> None:
    t0 = p.t0

    def propagate(mode):
        if p.delays is not None:  # a delayed input sees its source's latest value at t0
            p.hold_delayed()
        for i in p.dep_order:
            check_status(p, i, f"fmi2Set* ({mode})", p.transfer(p.slave_plans[i]), t0)
            check_status(p, i, f"fmi2Get* ({mode})", _pull_all(p.slaves[i]), t0)

    for _ in range(len(p.slaves) + 1):  # to a fixed point (outputs may be placeholders now)
        before = (p.real_store.copy(), p.int_store.copy(), p.value_store.tolist())
        propagate("initialisation mode")
        if np.array_equal(before[0], p.real_store, equal_nan=True) and \
                np.array_equal(before[1], p.int_store) and before[2] == p.value_store.tolist():
            break
    if p.delays is not None:
        p.hold_delayed()
    for i in p.dep_order:
        check_status(p, i, "fmi2Set* (before exitInitializationMode)",
                     p.transfer(p.slave_plans[i]), t0)
        guarded(i, p.slaves[i].exit_initialization_mode)
        check_status(p, i, "fmi2Get* (after exitInitializationMode)",
                     _pull_all(p.slaves[i]), t0)
    propagate("after initialisation")


def initialise_libcosim(p, guarded) -> None:
    """The rest of the initialisation as libcosim 0.11 (fixed_step_algorithm::initialize)
    does it, in Initialization Mode: n Jacobi iterations (n = the number of FMUs): every
    FMU's outputs read, the inputs all set from the values read in the previous
    iteration (not in the first); then every FMU gets its inputs from the last
    iteration's values, exits Initialization Mode and has its outputs read; these are the
    values at t0 and the inputs of the first step. An FMU therefore exits with its
    sources' Initialization-Mode outputs, not with their values after their own exit.

    Parameters
    ----------
    p : Plan
        After the parameters and start values are set.
    guarded : callable
        ``guarded(i, fn, *args)`` calls a set-up call of slave ``i``, turning its
        :class:`~orchestrator.errors.SlaveError` into a RunFailedError.
    """
    t0 = p.t0

    def pull_all(mode):
        for i in p.dep_order:
            check_status(p, i, f"fmi2Get* ({mode})", _pull_all(p.slaves[i]), t0)

    def take_all():  # every input from the same snapshot of outputs (Jacobi)
        if p.delays is not None:
            p.hold_delayed()
        if p.conversions is not None:
            p.convert()
        for sp in p.slave_plans:
            p.gather(sp)

    def push(i, mode):
        check_status(p, i, f"fmi2Set* ({mode})", p.slaves[i].push(), t0)

    pull_all("initialisation mode")
    for _ in range(len(p.slaves) - 1):
        take_all()
        for i in p.dep_order:
            push(i, "initialisation mode")
        pull_all("initialisation mode")
    take_all()
    for i in p.dep_order:
        push(i, "before exitInitializationMode")
        guarded(i, p.slaves[i].exit_initialization_mode)
    pull_all("after exitInitializationMode")
