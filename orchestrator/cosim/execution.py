"""Run one resolved system (one case of an experiment) and return its result.

>>> from orchestrator import load_system, run_system
>>> system = load_system("experiments/closed_loop_circle.yaml",
...                      overrides={"simulation.step": 1e-4})
>>> result = run_system(system)
>>> result.ok, result.status, result.dataframe["robot.x"].iloc[-1]

``run_system`` never raises for a failure during the run: the result is marked failed
(``result.failure`` names the instance, the FMI call, the time and the FMU's message)
and keeps every row recorded before it. Mock slaves can be passed instead of FMUs
(``slaves={"name": MockSlave(...)}``) to test the algorithm itself.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time as _time
from dataclasses import dataclass, field

from fmus.version import gyrobot_version
from orchestrator import interrupt as _interrupt
from orchestrator.cosim import where as _where
from orchestrator.cosim.ending import Ended
from orchestrator.cosim.fmi2 import FMUSlave
from orchestrator.cosim.fmi3 import FMU3Slave
from orchestrator.cosim.initialise import initialise
from orchestrator.cosim.loop import run_loop
from orchestrator.cosim.observers import Recorder, StepRecorder
from orchestrator.cosim.plan import plan
from orchestrator.cosim.slave import Slave
from orchestrator.cosim.stepcontrol import StepController, TimedRecorder
from orchestrator.errors import Failure, RunFailedError, SlaveError
from orchestrator.system.interface import MODEL_EXCHANGE, chosen_interface


@dataclass
class RunResult:
    """A run's outcome: ``status`` is "ok", "failed" or "interrupted" (SIGINT/SIGTERM within
    :func:`orchestrator.interrupt.handle_signals`); ``columns`` holds the rows recorded
    (all of them, or those before the failure) as arrays by column (``time`` [s] first),
    ``dataframe`` the same as a pandas.DataFrame (made on first use: a run that only
    writes Parquet never imports pandas); ``metadata`` what the Parquet writer stores."""

    status: str
    columns: dict  # column name -> numpy array
    failure: Failure | None
    metadata: dict = field(default_factory=dict)
    wall_time: float = 0.0  # initialisation and loop, seconds
    loop_time: float = 0.0  # the stepping loop alone, seconds
    messages: dict = field(default_factory=dict)  # instance -> [(status, category, text)]
    steps: dict | None = None  # step_variables at every step, by column (run_system)
    ended: Ended | None = None  # an FMU-requested end (status "ok"): who, when

    @classmethod
    def of_frame(cls, frame, **fields) -> RunResult:
        """A result holding ``frame`` (a pandas.DataFrame, e.g. read back from a file) as
        its ``dataframe`` and its columns; ``fields``: the others."""
        res = cls(columns={c: frame[c].to_numpy() for c in frame.columns}, **fields)
        res.__dict__["dataframe"] = frame
        return res

    def __getstate__(self):  # a worker sends the arrays once, not the frame beside them
        return {k: v for k, v in self.__dict__.items() if k != "dataframe"}

    @functools.cached_property
    def dataframe(self):
        """The rows recorded, as a pandas.DataFrame (the columns in order)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    @property
    def rows(self) -> int:
        """The number of rows recorded."""
        return len(self.columns["time"]) if "time" in self.columns else 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def message(self) -> str:
        """The failure, or the FMU-requested end of an "ok" run, else ""."""
        return str(self.failure) if self.failure is not None else \
            str(self.ended) if self.ended is not None else ""


def make_slaves(system) -> dict[str, Slave]:
    """The slaves of a resolved system's components.

    Parameters
    ----------
    system : ResolvedSystem
        Its ``components`` (each with ``fmu`` and ``model``, or ``signals``).

    Returns
    -------
    dict of str to Slave
        One :class:`~orchestrator.cosim.fmi2.FMUSlave` (FMI 2.0),
        :class:`~orchestrator.cosim.fmi3.FMU3Slave` (FMI 3.0), a Model Exchange slave
        (:func:`orchestrator.cosim.me.me_slave`, for a ``model-exchange`` component) or
        :class:`~orchestrator.cosim.signals.SignalsSlave` per component, by name; the
        FMUs on this process's extracted copies
        (:func:`orchestrator.cosim.extracted.extracted_dir`: once per file and process).
    """
    from orchestrator.cosim.extracted import extracted_dir
    from orchestrator.cosim.signals import SignalsSlave

    slaves = {}
    for i, (name, comp) in enumerate(system.components.items()):
        _where.mark(i, _where.LOAD, system.t0)  # the supervision record
        if comp.signals is not None:  # a time table, no FMU
            slaves[name] = SignalsSlave(name, comp.model, comp.signals)
            continue
        cc = system.config.components.get(name)
        if chosen_interface(getattr(cc, "interface", None), comp.model)[0] == MODEL_EXCHANGE:
            from orchestrator.cosim.me import me_slave  # scipy/SUNDIALS only when needed

            slaves[name] = me_slave(name, str(comp.fmu), comp.model,
                                    unzip_dir=extracted_dir(comp.fmu), solver=cc.solver)
            continue
        cls = FMU3Slave if str(comp.model.fmi_version).startswith("3.") else FMUSlave
        slaves[name] = cls(name, str(comp.fmu), comp.model,
                           unzip_dir=extracted_dir(comp.fmu))
    return slaves


def cleanup(slaves: dict[str, Slave], failed: str | None, t: float = 0.0) -> None:
    """Terminate and free every slave; never raises (a supervised run reports a crash or
    a hang in these calls at ``t``).

    Parameters
    ----------
    slaves : dict of str to Slave
        The instances, by name (a :class:`~orchestrator.errors.SlaveError` of
        ``terminate`` and any exception of ``free`` are ignored).
    failed : str or None
        The instance that failed: not terminated if it is in the fatal state.
    t : float
        The time [s] the run ended at (the supervision record's).
    """
    for i, (name, s) in enumerate(slaves.items()):
        try:
            if name != failed or getattr(s, "_state", "") != "fatal":
                _where.mark(i, _where.TERMINATE, t)
                s.terminate()
        except SlaveError:
            pass
        with contextlib.suppress(Exception):  # nothing useful to do about it
            _where.mark(i, _where.FREE, t)
            s.free()


def _values(system) -> tuple[dict, dict]:
    """Each component's parameters and start values, by instance (for initialise)."""
    return ({n: c.parameters for n, c in system.components.items()},
            {n: c.start for n, c in system.components.items()})


@contextlib.contextmanager
def initialised(system, slaves: dict[str, Slave] | None = None, observers=()):
    """The :class:`~orchestrator.cosim.plan.Plan` of ``system`` after its FMI
    initialisation, for code that steps it itself (``run_loop``, ``run_native``:
    benchmarks, tests).

    Parameters
    ----------
    system : ResolvedSystem
        The system.
    slaves : dict of str to Slave, optional
        Its slaves; None: made here (:func:`make_slaves`), and terminated and freed on
        exit, except one that returned Fatal.
    observers : sequence of Observer
        Attached and given step count 0 by the initialisation (e.g. a
        :class:`~orchestrator.cosim.observers.Recorder`; pass the same to ``run_loop``).

    Raises
    ------
    RunFailedError
        The initialisation failed (``run_system`` reports it instead).
    """
    own = slaves is None
    slaves = make_slaves(system) if own else slaves
    try:
        p = plan(slaves, system)
        initialise(p, *_values(system), observers)
        yield p
    finally:
        if own:
            fatal = [n for n, s in slaves.items() if getattr(s, "_state", "") == "fatal"]
            cleanup(slaves, fatal[0] if fatal else None)


def run_system(system, slaves: dict[str, Slave] | None = None, progress=None,
               native: bool | None = None, step_variables=(), stream=None,
               row_buffer=None) -> RunResult:
    """Run ``system`` and return its result; a failure during the run does not raise.

    Parameters
    ----------
    system : ResolvedSystem
        The system (one case of an experiment).
    slaves : dict of str to Slave, optional
        Its slaves (e.g. mocks); None: its FMUs (:func:`make_slaves`), freed at the end.
    progress : object, optional
        With ``start(total)``, ``update(k)``, ``close()`` (see :mod:`orchestrator.cli`).
    native : bool or None
        The stepping loop, as :func:`orchestrator.cosim.loop.run_loop` (None: the
        compiled loop whenever it can run the system, False: the reference loop);
        ``result.metadata["loop"]`` says which one ran.
    step_variables : sequence of str
        ``instance.variable`` names recorded at EVERY step besides the record, whatever
        its interval (the metrics' variables, :func:`orchestrator.results.metrics.\
step_variables`): at each communication step (a
        :class:`~orchestrator.cosim.observers.StepRecorder`), or at each accepted step of
        a variable step; ``result.steps`` holds them (those before a failure included).
    stream : callable, optional
        ``stream(k, recorder, slaves)`` after every chunk of steps (``k`` the steps
        done): a supervised run's child sends the new rows and messages to its parent
        (:mod:`orchestrator.cosim.isolated`).
    row_buffer : RowBuffer, optional
        Memory shared with a supervising parent that a fixed-step run's recorder writes
        its rows into (:class:`orchestrator.cosim.childrows.RowBuffer`).

    Returns
    -------
    RunResult
        Status "ok", "failed" or "interrupted", the rows recorded, the failure.
    """
    from orchestrator.system.resolved import step_control_of  # imported when a run runs

    own = slaves is None
    slaves = make_slaves(system) if own else slaves
    p = plan(slaves, system)
    control = step_control_of(system)
    stepper = None
    recorder = Recorder.of(system) if control is None else TimedRecorder.of(system)
    if control is None:
        recorder.buffer = row_buffer
    steps = StepRecorder.of_names(step_variables) if step_variables else None
    if steps is not None and control is not None:  # a row at each accepted step
        steps = TimedRecorder(steps.record)
    observers = [recorder, *([steps] if steps is not None else [])]
    failure = None
    t_start = _time.perf_counter()
    t_loop = t_start

    def tick(k):  # between chunks of steps: progress, and SIGINT/SIGTERM (interrupt)
        if progress is not None:
            progress.update(k)
        if stream is not None:
            stream(k, recorder, slaves)
        signum = _interrupt.requested()
        if signum is not None and k < p.n_steps:  # a finished run is kept as finished
            t = p.time(k)
            raise RunFailedError(Failure(
                "master", _interrupt.signal_name(signum), t, "interrupted",
                f"stopped after {k} of {p.n_steps} steps; the rows recorded up to then "
                f"are kept"))

    cwd = os.getcwd()  # fmpy changes it while it loads a library, and not back on failure
    try:
        _where.mark(-1, _where.INITIALISE, system.t0)
        try:
            initialise(p, *_values(system), observers)
        finally:
            if os.getcwd() != cwd:
                os.chdir(cwd)
        t_loop = _time.perf_counter()
        if progress is not None:
            progress.start(p.n_steps)
        tick(0)
        chunk = max(1, min(p.n_steps // 200, _interrupt.CHECK_EVERY))
        if control is None:
            run_loop(p, observers, progress=tick, chunk=chunk, native=native)
        else:  # a variable step: the reference loop's steps, error-controlled
            p.loop = "python"
            stepper = StepController(p, system, control, recorder, tick, steps=steps)
            stepper.run()
    except RunFailedError as exc:
        failure = exc.failure
    finally:
        if progress is not None:
            progress.close()
        t_end = _time.perf_counter()
        wall, loop = t_end - t_start, t_end - t_loop
        if own:
            cleanup(slaves, failure.instance if failure else None,
                    failure.time if failure else system.stop)
    columns = recorder.columns()
    status = "ok" if failure is None else \
        "interrupted" if failure.status == "interrupted" else "failed"
    ended = p.ended if failure is None else None
    meta = metadata(system, slaves, status, failure, wall, loop=p.loop, ended=ended)
    if stepper is not None:
        meta["step_control"] = dict(stepper.stats)
    if p.loops:  # each algebraic loop's inputs, solves and iterations
        meta["loops"] = [s.stats() for s in {id(s): s for s in p.loops.values()}.values()]
    return RunResult(status=status, columns=columns, failure=failure, metadata=meta,
                     wall_time=wall, loop_time=loop,
                     messages={n: list(s.messages) for n, s in slaves.items()}, ended=ended,
                     steps=steps.columns() if steps is not None and steps.real is not None
                     else None)


def metadata(system, slaves, status, failure, wall, loop=None, ended=None) -> dict:
    """The run's metadata (the Parquet file's ``gyrobot`` key; docs/experiments.md, "What
    every result file carries").

    Parameters
    ----------
    system : ResolvedSystem
        The system run (its algorithm, order, times, ``record_every``, ``record``; its
        ``source``, ``resolved_dict()`` and ``components`` if it has them).
    slaves : dict of str to Slave
        Its instances (model name, GUID, generation tool of each).
    status : str
        "ok", "failed" or "interrupted".
    failure : Failure or None
        What failed, if anything.
    wall : float
        The run's wall-clock time [s] (initialisation and loop), which dates its start.
    loop : str or None
        The stepping loop that ran, "native" (compiled) or "python"; None if the run
        never got to it.
    ended : Ended, optional
        The FMU-requested end of an "ok" run (:mod:`orchestrator.cosim.ending`).

    Returns
    -------
    dict
        ``gyrobot_version``, ``source``, ``config``, ``fmus`` (each with its file's
        ``sha256``), the algorithm, order and time grid, ``status``, ``message``,
        ``failure``, ``ended_by`` (the instance, call and time of an FMU-requested end,
        else None), ``wall_time_s``, ``loop``, ``units`` (column -> unit of the record:
        ``time`` and every recorded variable), ``versions`` (Python and the packages of
        :data:`orchestrator.system.provenance.PACKAGES`), ``started_utc`` (ISO 8601) and
        ``overrides`` (empty here: the caller adds the values it changed).
    """
    from orchestrator.system import provenance

    digests = provenance.fmu_digests(system)
    fmus = {}
    for name, s in slaves.items():
        comp = system.components.get(name) if hasattr(system, "components") else None
        fmus[name] = {"model_name": s.model.model_name, "guid": s.model.guid,
                      "generation_tool": s.model.generation_tool,
                      "path": str(comp.fmu) if comp is not None else None,
                      "sha256": digests.get(name, "")}
    columns = ["time"] + [f"{i}.{v}" for i, v in getattr(system, "record", ())]
    return {
        "gyrobot_version": gyrobot_version(),
        "source": getattr(system, "source", None),
        "config": system.resolved_dict() if hasattr(system, "resolved_dict") else None,
        "overrides": {},
        "fmus": fmus,
        "algorithm": system.algorithm,
        "order": list(system.order),
        "start": system.t0, "stop": system.stop, "step": system.h,
        "n_steps": system.n_steps, "record_every": system.record_every,
        "status": status,
        "message": str(failure) if failure is not None else str(ended) if ended else "",
        "failure": None if failure is None else {
            "instance": failure.instance, "call": failure.call, "time": failure.time,
            "status": failure.status, "message": failure.message},
        "ended_by": None if ended is None else ended.as_dict(),
        "wall_time_s": wall,
        "loop": loop,
        "units": provenance.column_units(system, columns),
        "versions": provenance.package_versions(),
        "started_utc": provenance.utc_timestamp(wall),
    }
