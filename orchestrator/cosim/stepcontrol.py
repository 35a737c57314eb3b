"""A variable, error-controlled communication step (``simulation.step_control``).

Step doubling (Richardson) on the coupled outputs, with rollback: from the state at t
(every slave's FMU state saved, and the master's stores), one coupled step of size H
gives the outputs y1 at t + H; the FMUs are set back to t and two steps of H/2 give
y2. With held inputs a coupled step is of order 1, so ``y2 - y1`` estimates the error
of y2 (Richardson: ``(y2 - y1) / (2^p - 1)``, p = 1). The error norm is

    err = max_i |y2_i - y1_i| / (tolerance * (1 + |y2_i|))

over the coupled outputs (those some input reads). err <= 1 accepts y2 (the FMUs are
already there); else the FMUs are set back and H shrinks. The next H is
``H * min(GROW, max(SHRINK, SAFETY / sqrt(err)))`` (exponent 1/(p+1)), kept within
``[min_step, max_step]``; a step that fails at ``min_step`` is accepted and counted.
Each coupled step is :func:`orchestrator.cosim.loop.do_step` on a view of the plan with
that step's t and H, so the coupling semantics (Jacobi, Gauss-Seidel, the feedthrough
refresh) are the fixed-step ones.

Limits: the reference loop only; every component steps every step (``step_multiple``
1) and none is a signals table (:func:`orchestrator.system.resolve.resolve` refuses
others, naming them). An FMU that cannot
roll back (no ``canGetAndSetFMUstate``) limits the method: the run then never repeats
a step, and the next H is chosen from the change of the coupled outputs over the last
step (the error of holding them, ``err = max |y(t+H) - y(t)| / (tol (1 + |y|))``,
order 0: ``H * SAFETY / err``); the result's metadata and a warning say so, naming the
FMUs.

Rows: one per accepted step (``output: steps``), or on the fixed grid of
``record.interval`` (``output: grid``: the steps are shortened to land on it).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from orchestrator.cosim.loop import do_step
from orchestrator.cosim.observers import Observer, Recorder

LOG = logging.getLogger("gyrobot.stepcontrol")

#: the defaults of ``step_control`` (docs/system.md): min_step = step x MIN_FRACTION,
#: max_step = (stop - start) x MAX_FRACTION, initial_step = simulation.step
MIN_FRACTION, MAX_FRACTION = 1e-3, 0.1
#: the step-size controller: safety factor, largest growth and shrink per step
SAFETY, GROW, SHRINK = 0.9, 5.0, 0.2
#: times closer than this (relative) are one point [1]
_EPS = 1e-12


class _StepView:
    """The plan as :func:`do_step` sees it for one step of size ``h`` from ``t``."""

    def __init__(self, p):
        self._p = p
        self.h, self._t = p.h, p.t0

    def __getattr__(self, name):
        return getattr(self._p, name)

    def at(self, t: float, h: float):
        self._t, self.h = t, h
        return self

    def time(self, n: int) -> float:
        return self._t if n == 0 else self._t + n * self.h


class _Every(Observer):
    """Makes do_step read the recorded-only outputs at every step (no-op otherwise)."""


class TimedRecorder(Recorder):
    """A :class:`~orchestrator.cosim.observers.Recorder` whose rows are taken at any time
    (``now`` [s], set before each ``observe``): its row arrays grow as needed (a variable
    step may take more steps than the fixed grid has points)."""

    def attach(self, p) -> None:
        super().attach(p)
        self._times = []
        self.now = p.t0

    def observe(self, n: int) -> None:
        if self.rows == len(self.real):  # full: double the rows
            self.real = np.concatenate([self.real, np.full_like(self.real, np.nan)])
            self.int = np.concatenate([self.int, np.zeros_like(self.int)])
            self.value = np.concatenate([self.value, np.empty_like(self.value)])
        super().observe(n)
        self._times.append(self.now)

    def times(self) -> np.ndarray:
        return np.array(self._times, dtype=np.float64)


def limits(control, system) -> tuple[float, float, float]:
    """``(initial_step, min_step, max_step)`` [s] of ``control`` for ``system`` (the
    defaults above for those not given)."""
    initial = control.initial_step or system.h
    low = control.min_step or system.h * MIN_FRACTION
    high = control.max_step or (system.stop - system.t0) * MAX_FRACTION
    return min(max(initial, low), high), low, high


class StepController:
    """Runs an initialised plan from t0 to stop with error-controlled steps (see the
    module docstring); ``stats`` is what the result's metadata gets."""

    def __init__(self, p, system, control, recorder: TimedRecorder, tick=None,
                 steps: TimedRecorder | None = None):
        self.p, self.control, self.rec, self.tick = p, control, recorder, tick
        self.steps = steps  # the metrics' variables: a row at every accepted step
        self.view, self.obs = _StepView(p), [_Every()]
        self.h0, self.low, self.high = limits(control, system)
        self.tol = float(control.tolerance)
        coupled = [sp.in_real_idx for sp in p.slave_plans if sp.in_real_idx is not None]
        self.idx = np.unique(np.concatenate(coupled)) if coupled else np.zeros(0, np.intp)
        cannot = [n for n, s in zip(p.names, p.slaves, strict=True)
                  if not getattr(s, "can_get_set_state", False)]
        self.rollback = not cannot
        self.stats = {"method": "step doubling" if self.rollback else "hold error",
                      "accepted": 0, "rejected": 0, "at_min_step": 0,
                      "min_h": math.inf, "max_h": 0.0, "limited_by": cannot}
        if cannot:
            msg = (f"step_control: {', '.join(cannot)} cannot roll back (no "
                   f"canGetAndSetFMUstate): no step is repeated; the step size follows the "
                   f"change of the coupled outputs over the last step only")
            self.stats["message"] = msg
            LOG.warning(msg)
        every = system.record_every * system.h
        self.grid = None if control.output != "grid" else every

    # -- one coupled step, and its error ----------------------------------------------------
    def _step(self, t: float, h: float) -> float:
        do_step(self.view.at(t, h), 0, self.obs)
        return t + h

    def _norm(self, a: np.ndarray, b: np.ndarray) -> float:
        if not a.size:
            return 0.0
        return float(np.max(np.abs(b - a) / (self.tol * (1.0 + np.abs(b)))))

    def _save(self):
        return ([s.get_state() for s in self.p.slaves], self.p.real_store.copy(),
                self.p.int_store.copy(), self.p.value_store.copy())

    def _restore(self, saved) -> None:
        states, real, ints, values = saved
        for s, st in zip(self.p.slaves, states, strict=True):
            s.set_state(st)
        self.p.real_store[:] = real
        self.p.int_store[:] = ints
        self.p.value_store[:] = values

    def _free(self, saved) -> None:
        for s, st in zip(self.p.slaves, saved[0], strict=True):
            s.free_state(st)

    def _doubling(self, t: float, h: float) -> tuple[float, float, float]:
        """Accepted (t_new, h_taken, err) of the step from t, trying ``h`` first."""
        saved = self._save()
        try:
            while True:
                self._step(t, h)
                y1 = self.p.real_store[self.idx].copy()
                self._restore(saved)
                t_new = self._step(self._step(t, h / 2), h / 2)
                err = self._norm(y1, self.p.real_store[self.idx])
                if err <= 1.0 or h <= self.low * (1 + _EPS):
                    self.stats["at_min_step"] += err > 1.0
                    return t_new, h, err
                self.stats["rejected"] += 1
                self._restore(saved)
                h = max(self.low, h * max(SHRINK, SAFETY / math.sqrt(err)))
        finally:
            self._free(saved)

    def _held(self, t: float, h: float) -> tuple[float, float, float]:
        before = self.p.real_store[self.idx].copy()
        t_new = self._step(t, h)
        return t_new, h, self._norm(before, self.p.real_store[self.idx])

    def _next_h(self, h: float, err: float) -> float:
        if self.rollback:
            factor = GROW if err == 0 else min(GROW, max(SHRINK, SAFETY / math.sqrt(err)))
        else:
            factor = GROW if err == 0 else min(GROW, max(SHRINK, SAFETY / err))
        return min(self.high, max(self.low, h * factor))

    # -- the run ----------------------------------------------------------------------------
    def run(self) -> None:
        """Step to ``stop``, recording (see the module docstring).

        Raises
        ------
        RunFailedError
            At the first failed call or non-finite value, as the fixed-step loops.
        """
        p, t, h = self.p, self.p.t0, self.h0
        next_row = p.t0 + self.grid if self.grid else None
        while p.stop - t > _EPS * max(1.0, abs(p.stop)):
            end = p.stop if next_row is None else min(p.stop, next_row)
            h_try = min(h, end - t)
            short = h_try < h  # clipped to land on a row or stop: not a growth signal
            t, taken, err = (self._doubling if self.rollback else self._held)(t, h_try)
            if abs(end - t) <= _EPS * max(1.0, abs(end)):
                t = end
            self._account(taken)
            if self.steps is not None:
                self.steps.now = t
                self.steps.observe(0)
            h = h if short and err <= 1.0 else self._next_h(taken, err)
            if next_row is None or t == end:
                self.rec.now = t
                self.rec.observe(0)
                if next_row is not None:
                    next_row = p.t0 + round((t - p.t0) / self.grid + 1) * self.grid
            if self.tick is not None:
                self.tick(min(p.n_steps - 1, int((t - p.t0) / p.h)))

    def _account(self, h: float) -> None:
        st = self.stats
        st["accepted"] += 1
        st["min_h"], st["max_h"] = min(st["min_h"], h), max(st["max_h"], h)
