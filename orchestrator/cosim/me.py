"""Model Exchange FMUs (FMI 2.0 and 3.0) as co-simulation slaves: each driven by its own
integrator over every communication step.

:class:`ME2Slave` / :class:`ME3Slave` are the FMI 2.0 / 3.0 Co-Simulation slaves
(:class:`~orchestrator.cosim.fmi2.FMUSlave`, :class:`~orchestrator.cosim.fmi3.FMU3Slave`)
with the Model Exchange interface instantiated instead: the set-up calls, the variable
accessors bound by :meth:`bind` and the message sink are theirs (the functions are the
same in both interfaces); ``do_step(t, h)`` integrates instead of calling DoStep:

- inputs are held over the communication step (the master sets them before the step,
  as for a Co-Simulation FMU; nothing sets them in between);
- the integrator (``solver.method``): ``cvode`` -- CVODE (BDF, Newton with a dense
  linear solver) from the SUNDIALS fmpy bundles, driven by ``fmpy.sundials.CVodeSolver``
  as ``fmpy.simulation.simulateME`` drives it, with its relative tolerance and absolute
  tolerances ``rtol x`` the states' nominal values (``atol`` replaces those); or
  ``rk45`` / ``dop853`` -- scipy's explicit Runge-Kutta pairs (``solve_ivp``), with
  ``rtol`` and ``atol`` (default ``rtol x`` nominal);
- state events: the event indicators are root functions of the integrator (CVODE's
  root finding; scipy's event location by a bracketing root finder on the dense output),
  time events: the integration stops at the FMU's next event time; both go through event
  iteration (FMI 2.0 ``fmi2NewDiscreteStates``, FMI 3.0 ``fmi3UpdateDiscreteStates``,
  until no new discrete states are needed) in Event Mode, then the integrator restarts
  from the new state. ``completedIntegratorStep`` is called after each integration
  segment when the FMU needs it;
- a failure of the integrator, or ``terminateSimulation`` asked by the FMU, returns
  :data:`~orchestrator.cosim.slave.ERROR` with the message kept in :attr:`messages`.

The compiled loop does not step them (:meth:`native_calls` is None): a system with a
Model Exchange component runs in the reference loop.
"""

from __future__ import annotations

import ctypes
import math
import os

import numpy as np

from orchestrator.cosim import fmulog
from orchestrator.cosim.fmi2 import FMUSlave
from orchestrator.cosim.fmi3 import FMU3Slave
from orchestrator.cosim.slave import ERROR, FATAL, OK
from orchestrator.errors import SlaveError

#: two times closer than this (relative to their size) are one time point [1]
_TIME_EPS = 1e-12


def _close(a: float, b: float) -> bool:
    """Whether ``a`` and ``b`` [s] are one time point (never for an infinite time)."""
    return math.isfinite(b) and abs(a - b) <= _TIME_EPS * max(1.0, abs(a), abs(b))


def me_model(model):
    """``model`` seen through its Model Exchange interface: ``capabilities`` are the ME
    ones (so the Co-Simulation slaves' loading code applies unchanged)."""
    from dataclasses import replace

    return replace(model, capabilities=dict(model.model_exchange))


class _NoInput:
    """fmpy's CVodeSolver applies inputs in its root function; they are held here."""

    @staticmethod
    def apply(*_args, **_kwargs):
        return None


class ModelExchange:
    """The integration of a Model Exchange instance (a mixin before the FMU slave class).

    Parameters (keyword, after the slave's own): ``solver``, the component's
    :class:`~orchestrator.system.schema.SolverConfig` (``method``, ``rtol``, ``atol``,
    ``max_step``).
    """

    FMI3 = False

    def __init__(self, name, path, model, unzip_dir=None, solver=None):
        if not model.model_exchange:
            raise SlaveError(name, "load", ERROR, "the FMU has no Model Exchange interface")
        super().__init__(name, path, me_model(model), unzip_dir)
        self.solver = solver
        self.nx = int(model.model_exchange["numberOfContinuousStates"])
        self.nz = int(model.model_exchange["numberOfEventIndicators"])
        self._integrator = None
        self._next_event = math.inf
        #: the times [s] of the state and time events handled, in order
        self.events = []
        self._now = 0.0  # the time the FMU stands at [s]
        self._state_times = {}  # FMU state address -> (its time, next event time)

    # -- life cycle ----------------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        """Leave Initialization Mode, iterate the initial event, enter Continuous-Time Mode
        and set up the integrator at the current time."""
        super().exit_initialization_mode()
        self._guard("the initial event iteration", self._event_iteration)
        self._integrator = self._guard("setting up the integrator", self._make_integrator)

    def _guard(self, what, fn):
        try:
            return fn()
        except SlaveError:
            raise
        except Exception as exc:
            raise SlaveError(self.name, what, ERROR,
                             self.last_error() or f"{type(exc).__name__}: {exc}") from None

    def _event_iteration(self) -> None:
        """Event Mode's fixed point: update the discrete states until none is needed, then
        Continuous-Time Mode (the FMU is in Event Mode, or Initialization's end)."""
        update = self._fmu.updateDiscreteStates if self.FMI3 else self._fmu.newDiscreteStates
        while True:
            needed, terminate, _nom, _val, defined, t_next = update()
            if terminate:
                raise SlaveError(self.name, "event iteration", ERROR,
                                 self.last_error() or "the FMU asked to terminate")
            if not needed:
                break
        self._next_event = float(t_next) if defined else math.inf
        self._fmu.enterContinuousTimeMode()

    def _make_integrator(self):
        if self.solver.method == "cvode":
            return _CVode(self)
        return _RungeKutta(self)

    # -- the stepping side ----------------------------------------------------------------
    def _make_do_step(self):
        return self._integrate

    def native_calls(self):
        """None: the compiled loop does not step a Model Exchange instance."""
        return None

    def _integrate(self, t: float, h: float, no_set_prior: int = 1) -> int:
        """The communication step from ``t`` to ``t + h`` [s], inputs held (see the module
        docstring); the FMI status."""
        end = t + h
        now = self._now = t
        try:
            while not _close(now, end) and now < end:
                target = min(end, self._next_event)
                state_event, now = self._integrator.advance(now, target)
                self._fmu.setTime(now)
                step_event = False
                if self.model.capabilities.get("needsCompletedIntegratorStep"):
                    step_event, terminate = self._fmu.completedIntegratorStep()
                    if terminate:
                        return self._fail(now, "the FMU asked to terminate")
                time_event = _close(now, self._next_event)
                if state_event or time_event:
                    self.events.append(now)
                if state_event or time_event or step_event:
                    self._fmu.enterEventMode()
                    self._event_iteration()
                    self._integrator.restart(now)
                self._now = now
        except SlaveError as exc:
            return self._fail(now, exc.message or str(exc))
        except Exception as exc:  # the integrator's or fmpy's words (the FMU's own are kept)
            return self._fail(now, f"{type(exc).__name__}: {exc}")
        return OK

    # -- rollback: the FMU's state, and the integrator restarted from it ------------------
    def get_state(self):
        """The FMU state (as the Co-Simulation slaves'), with the time and the next event
        time it was taken at (kept here, by the state's address)."""
        state = super().get_state()
        self._state_times[state.value] = (self._now, self._next_event)
        return state

    def set_state(self, state) -> None:
        """Restore the FMU state and restart the integrator from it (CVODE re-initialised
        at the state's time from the FMU's continuous states)."""
        super().set_state(state)
        self._now, self._next_event = self._state_times[state.value]
        self._fmu.setTime(self._now)
        self._integrator.restart(self._now)

    def free_state(self, state) -> None:
        self._state_times.pop(state.value, None)
        super().free_state(state)

    def _fail(self, t: float, text: str) -> int:
        self.messages.append((ERROR, "integrator", f"t={t:.9g} s: {text}"))
        return ERROR


class _Integrator:
    """What both integrators share: the FMU's continuous states through ctypes arrays."""

    def __init__(self, slave):
        self.s, self.fmu = slave, slave._fmu
        self.nx, self.nz = slave.nx, slave.nz
        self.x = np.zeros(max(self.nx, 1))
        self.dx = np.zeros(max(self.nx, 1))
        self.z = np.zeros(max(self.nz, 1))
        self._px = self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pz = self.z.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._get_dx = (self.fmu.getContinuousStateDerivatives if slave.FMI3
                        else self.fmu.getDerivatives)

    def nominals(self) -> np.ndarray:
        nominal = np.ones(self.nx)
        if self.nx:
            self.fmu.getNominalsOfContinuousStates(
                nominal.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), self.nx)
        return nominal

    def atol(self) -> np.ndarray:
        solver = self.s.solver
        if solver.atol is not None:
            return np.full(self.nx, float(solver.atol))
        return solver.rtol * self.nominals()


class _CVode(_Integrator):
    """CVODE (BDF) through ``fmpy.sundials.CVodeSolver``."""

    def __init__(self, slave):
        super().__init__(slave)
        from fmpy.sundials import CVodeSolver
        from fmpy.sundials.cvode import CVodeSVtolerances

        solver = slave.solver
        self._tolerances = CVodeSVtolerances
        self.cv = CVodeSolver(
            nx=self.nx, nz=self.nz, get_x=self.fmu.getContinuousStates,
            set_x=self.fmu.setContinuousStates, get_dx=self._get_dx,
            get_z=self.fmu.getEventIndicators,
            get_nominals=self.fmu.getNominalsOfContinuousStates, set_time=self.fmu.setTime,
            input=_NoInput(), startTime=slave._start_time(),
            maxStep=math.inf if solver.max_step is None else float(solver.max_step),
            relativeTolerance=float(solver.rtol), maxNumSteps=100_000)
        self._set_atol()

    def _set_atol(self):
        if self.nx and self.s.solver.atol is not None:
            self.cv.npabstol[:] = float(self.s.solver.atol)
            self._tolerances(self.cv.cvode_mem, float(self.s.solver.rtol), self.cv.abstol)

    def advance(self, t: float, target: float) -> tuple[bool, float]:
        state_event, _roots, reached = self.cv.step(t, target)
        return bool(state_event), float(target if _close(reached, target) else reached)

    def restart(self, t: float) -> None:
        self.cv.reset(t)
        self._set_atol()


class _RungeKutta(_Integrator):
    """scipy's explicit RK45 / DOP853 (``solve_ivp``) with the event indicators as
    terminal events."""

    def __init__(self, slave):
        super().__init__(slave)
        from scipy.integrate import solve_ivp

        self._solve_ivp = solve_ivp
        self._method = {"rk45": "RK45", "dop853": "DOP853"}[slave.solver.method]
        self._events = [self._indicator(i) for i in range(self.nz)]
        self._signs = None

    def _rhs(self, t, x):
        self.fmu.setTime(t)
        if self.nx:
            self.x[: self.nx] = x
            self.fmu.setContinuousStates(self._px, self.nx)
            self._get_dx(self._pdx, self.nx)
        return self.dx[: self.nx].copy()

    def _indicators(self, t, x) -> np.ndarray:
        self._rhs(t, x)
        self.fmu.getEventIndicators(self._pz, self.nz)
        return self.z[: self.nz].copy()

    def _indicator(self, i):
        def event(t, x):
            return self._indicators(t, x)[i]

        event.terminal = True
        return event

    def advance(self, t: float, target: float) -> tuple[bool, float]:
        x0 = np.zeros(self.nx)
        if self.nx:
            self.fmu.getContinuousStates(self._px, self.nx)
            x0 = self.x[: self.nx].copy()
        before = self._indicators(t, x0) if self.nz else None
        solver = self.s.solver
        kwargs = {} if solver.max_step is None else {"max_step": float(solver.max_step)}
        sol = self._solve_ivp(self._rhs, (t, target), x0, method=self._method,
                              rtol=float(solver.rtol), atol=self.atol() if self.nx else 1.0,
                              events=self._events or None, dense_output=bool(self.nz),
                              **kwargs)
        if sol.status < 0:
            raise RuntimeError(f"{self._method}: {sol.message}")
        if sol.status != 1:
            self._rhs(float(sol.t[-1]), sol.y[:, -1] if self.nx else x0)
            return False, target
        root = float(next(te[0] for te in sol.t_events if len(te)))
        return True, self._past(root, before, sol.sol, target)

    def _past(self, root: float, before: np.ndarray, dense, target: float) -> float:
        """The first time at or just after ``root`` where an indicator's sign differs
        from ``before`` (the root finder may stop a hair short of the crossing; CVODE
        returns a point past it): the FMU is left there, ready for its event."""
        step = _TIME_EPS * max(1.0, abs(root))
        t = root
        for _ in range(60):
            x = dense(t) if self.nx else np.zeros(0)
            after = self._indicators(t, x)
            if np.any(np.sign(after) != np.sign(before)) or t >= target:
                return t
            t = min(target, root + step)
            step *= 2
        return t

    def restart(self, t: float) -> None:
        """Nothing to reset: each communication step starts a fresh solve_ivp."""


class ME2Slave(ModelExchange, FMUSlave):
    """One instance of an FMI 2.0 Model Exchange FMU (parameters: :class:`ModelExchange`)."""

    FMPY_CLASS = "FMU2Model"  # FMUSlave.instantiate: fmi2Instantiate(fmi2ModelExchange)

    def setup_experiment(self, start: float, stop: float) -> None:
        self._t0 = float(start)
        super().setup_experiment(start, stop)

    def _start_time(self) -> float:
        return self._t0


class ME3Slave(ModelExchange, FMU3Slave):
    """One instance of an FMI 3.0 Model Exchange FMU (parameters: :class:`ModelExchange`)."""

    FMI3 = True

    def instantiate(self) -> None:
        from fmpy.fmi3 import FMU3Model

        self._fmu = FMU3Model(guid=self.model.guid, unzipDirectory=self.unzip_dir,
                              modelIdentifier=self.model.capabilities["modelIdentifier"],
                              instanceName=self.name)
        resources = os.path.join(self.unzip_dir, "resources") + os.path.sep
        self._logger = fmulog.fmi3_logger()
        inst = self._fmu.fmi3InstantiateModelExchange(
            self.name.encode("utf-8"), self.model.guid.encode("utf-8"),
            resources.encode("utf-8"), False, True, ctypes.c_void_p(self._key), self._logger)
        if not inst:
            self._state = "fatal"
            raise SlaveError(self.name, "fmi3InstantiateModelExchange", FATAL,
                             self.last_error() or "returned NULL")
        self._fmu.component = inst
        self._handle = ctypes.c_void_p(inst)
        self._state = "instantiated"
        self.bind([], None, [], None, [], None, [], None)

    def _start_time(self) -> float:
        return float(self._start)


def me_slave(name: str, path: str, model, unzip_dir=None, solver=None):
    """The Model Exchange slave of an FMU's version.

    Parameters
    ----------
    name, path, unzip_dir
        As :class:`~orchestrator.cosim.fmi2.FMUInstance`.
    model : ModelInfo
        The FMU's model, with a ``model_exchange`` interface.
    solver : SolverConfig
        The integrator and its tolerances.

    Returns
    -------
    ME2Slave or ME3Slave
    """
    cls = ME3Slave if str(model.fmi_version).startswith("3.") else ME2Slave
    return cls(name, path, model, unzip_dir, solver=solver)
