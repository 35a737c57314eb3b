"""One run in a supervised child process (:mod:`orchestrator.cosim.supervise`): a
faulty FMU can kill or hang only that child, never the command or the sweep.

:func:`run_isolated` returns what :func:`~orchestrator.cosim.execution.run_system`
returns, bit for bit when the child ends normally: the child runs ``run_system`` and
sends the result **before** it terminates and frees the FMUs (a crash in
``fmi2Terminate`` / ``fmi2FreeInstance`` keeps the complete result, marked failed with
that call named). While it steps, its rows reach the parent after every chunk of
steps (at most :data:`orchestrator.interrupt.CHECK_EVERY`): a fixed-step run's recorder
writes them into memory shared with the parent, anything else is sent over the pipe
(:mod:`orchestrator.cosim.childrows`), with the FMUs' new log messages. When it dies
(``SIGSEGV``, ``abort()``, an ``exit()`` inside an FMU) or is killed (a step or case
timeout, an interrupt it did not answer within
:data:`~orchestrator.cosim.supervise.GRACE`), the result holds every row received, and
the failure names the instance, the FMI call and the time from the supervision record
(:mod:`orchestrator.cosim.where`), e.g. ``robot: fmi2DoStep at t=0.35 s: the process
died (SIGSEGV)``.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from types import SimpleNamespace

from orchestrator import interrupt as _interrupt
from orchestrator.cosim import where as _where
from orchestrator.cosim.childrows import ChildProgress, Received, RowBuffer, Stream
from orchestrator.cosim.execution import RunResult, cleanup, make_slaves, metadata, run_system
from orchestrator.cosim.supervise import run_child
from orchestrator.errors import Failure

#: Failure.status of a run whose process died or was killed
CRASHED, TIMEOUT = "crashed", "timeout"


@dataclass(frozen=True)
class Supervision:
    """How runs are supervised: ``in_process`` (no child: for debugging, ``gyrobot run
    --in-process``), and the timeouts [s] given on the command line (None: each
    system's ``simulation.step_timeout`` / ``case_timeout``; 0: no limit)."""

    in_process: bool = False
    step_timeout: float | None = None
    case_timeout: float | None = None

    def timeouts(self, system) -> tuple[float, float]:
        """The step and case timeouts [s] for ``system`` (the command line's first)."""
        sim = getattr(getattr(system, "config", None), "simulation", None)
        step = self.step_timeout if self.step_timeout is not None else \
            getattr(sim, "step_timeout", 0.0)
        case = self.case_timeout if self.case_timeout is not None else \
            getattr(sim, "case_timeout", 0.0)
        return float(step), float(case)


def run_supervised(system, supervision: Supervision | None = None, progress=None,
                   sink=None, step_variables=(), meanwhile=None) -> RunResult:
    """Run ``system`` as ``supervision`` says: :func:`run_isolated` with its timeouts, or
    :func:`~orchestrator.cosim.execution.run_system` in this process (``in_process``).

    Parameters
    ----------
    system : ResolvedSystem
        The system.
    supervision : Supervision, optional
        Default: isolated, the system's own timeouts.
    progress, sink, step_variables, meanwhile : optional
        As :func:`run_isolated` (``sink`` and ``meanwhile`` are not called in process).

    Returns
    -------
    RunResult
    """
    supervision = supervision or Supervision()
    if supervision.in_process:
        return run_system(system, progress=progress, step_variables=step_variables)
    step, case = supervision.timeouts(system)
    return run_isolated(system, progress=progress, step_timeout=step, case_timeout=case,
                        sink=sink, step_variables=step_variables, meanwhile=meanwhile)


def run_isolated(system, progress=None, native: bool | None = None,
                 step_timeout: float = 0.0, case_timeout: float = 0.0,
                 sink=None, step_variables=(), meanwhile=None) -> RunResult:
    """Run ``system`` in a supervised child process and return its result.

    Parameters
    ----------
    system : ResolvedSystem
        The system (one case of an experiment); its FMUs are extracted here first
        (:func:`orchestrator.cosim.extracted.extracted_dir`: the child inherits the cache).
    progress : object, optional
        As :func:`~orchestrator.cosim.execution.run_system` (updated in this process).
    native : bool or None
        As :func:`~orchestrator.cosim.execution.run_system`.
    step_timeout, case_timeout : float
        Seconds one FMI call, and the whole run, may take; 0: no limit.
    sink : callable, optional
        ``sink(columns)`` with every chunk of rows as it arrives (a partial file); its
        ``flush()``, if it has one, is called while the parent waits.
    step_variables : sequence of str
        As :func:`~orchestrator.cosim.execution.run_system` (they come back in the
        child's ``result.steps``).
    meanwhile : callable, optional
        ``meanwhile()``, run in a thread of this process while the child runs
        (:func:`~orchestrator.cosim.supervise.run_child`).

    Returns
    -------
    RunResult
        The child's own result; or, when the child died or was killed, status "failed"
        (or "interrupted") with the rows received, the failure naming the instance, the
        call and the time.

    Raises
    ------
    Exception
        What the child's ``make_slaves`` / ``run_system`` raised (an FMU that cannot
        be loaded), raised again here.
    """
    from orchestrator.cosim.extracted import extracted_dir

    for comp in system.components.values():
        if comp.signals is None:
            extracted_dir(comp.fmu)
    buffer = RowBuffer.of(system)
    got = Received(progress, sink, buffer)

    def work(send):
        slaves = make_slaves(system)
        stream = Stream(send, buffer)
        res = run_system(system, slaves=slaves, native=native, stream=stream,
                         step_variables=step_variables, row_buffer=buffer,
                         progress=None if progress is None else ChildProgress(send))
        if stream.shared:  # the parent has the rows
            res.columns = None
        send(("result", res))  # first written, then cleaned up
        cleanup(slaves, res.failure.instance if res.failure else None,
                res.failure.time if res.failure else system.stop)

    t = _time.perf_counter()
    try:
        end = run_child(work, got, step_timeout, case_timeout, on_poll=got.poll,
                        meanwhile=meanwhile)
        got.finish()
        if end.kind == "error" and got.result is None:
            raise end.error
        return _outcome(system, got, end, _time.perf_counter() - t)
    finally:
        if progress is not None:
            progress.close()
        if buffer is not None:
            buffer.close()


def _outcome(system, got: Received, end, wall: float) -> RunResult:
    """The result of a supervised run from what arrived and how the child ended."""
    names = list(system.components)
    fmi3 = [str(c.model.fmi_version).startswith("3.") for c in system.components.values()]
    instance, call, t = _where.describe(end.record, names, fmi3, system.t0, system.h,
                                        system.n_steps, system.stop)
    res = got.result
    if res is not None:
        if res.columns is None:  # the rows are in the shared buffer
            res.columns = got.columns()
        if end.kind != "ok" and res.ok:  # the run ended; terminate / free did not
            res.status = "failed"
            res.failure = Failure(instance, call, t, CRASHED if "timeout" not in end.kind
                                  else TIMEOUT, f"{end.text} (after the run ended: the "
                                  f"complete result is kept)")
            res.metadata.update(status="failed", message=str(res.failure))
        return res
    if end.kind == "interrupted":
        signum = _interrupt.requested()
        failure = Failure("master", _interrupt.signal_name(signum), t, "interrupted",
                          f"{instance}: {call} at t={t:.9g} s {end.text}; the rows "
                          f"recorded up to then are kept")
        status = "interrupted"
    else:
        failure = Failure(instance, call, t,
                          TIMEOUT if "timeout" in end.kind else CRASHED, end.text)
        status = "failed"
    models = {n: SimpleNamespace(model=c.model) for n, c in system.components.items()}
    meta = metadata(system, models, status, failure, wall)
    return RunResult(status=status, columns=got.columns(), failure=failure,
                     metadata=meta, wall_time=wall, loop_time=wall,
                     messages=got.messages)


__all__ = ["CRASHED", "TIMEOUT", "Supervision", "run_isolated", "run_supervised"]
