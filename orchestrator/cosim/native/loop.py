"""The compiled stepping loop: the C plan of a :class:`~orchestrator.cosim.plan.Plan`
(:func:`compile_plan`) and its run (:func:`run_native`), the same steps as the reference
loop (:func:`orchestrator.cosim.loop.do_step`) bit for bit: the same calls in the same
order, the same times, the same rows; a failure is reported with the same instance,
call, time and message (``tests/cosim/native/test_loop.py``).

It runs a plan when every slave is an FMU -- FMI 2.0 or 3.0, mixed as they come -- whose
bound calls were not replaced after ``bind()``, the coupling needs no Gauss-Seidel
refresh before a slot, and the observers are at most one
:class:`~orchestrator.cosim.observers.Recorder` (recorded natively into its buffers);
:func:`compile_plan` returns None otherwise, and the reference loop runs.
"""

from __future__ import annotations

import ctypes

import numpy as np

from orchestrator.cosim import failures, where
from orchestrator.cosim.native.lib import Call, CPlan, Slot, Timers, load
from orchestrator.cosim.observers import Recorder

#: gyro_plan.fail_where -> (the call as the reference loop names it, time is t_k or
#: t_{k+1}); NONFINITE (a non-finite value in the store after the step) is reported by
#: the reference loop's own check, at the time that check gives
WHERE = {1: (failures.SET_INPUTS, 0), 2: (failures.DO_STEP, 0),
         3: (failures.GET_OUTPUTS, 1), 4: (failures.SET_REFRESH, 1),
         5: (failures.GET_REFRESH, 1), 6: (failures.GET_RECORDED, 1)}
NONFINITE = 7
STEP_FLAGS = 8  # fmi3DoStep set terminateSimulation or earlyReturn: the slave decides


class NativeLoop:
    """A compiled plan: :meth:`run` executes steps k0 .. k1-1; it keeps alive every array
    the C structures point to. ``timers`` (a :class:`~orchestrator.cosim.native.lib.Timers`)
    when compiled with ``timed=True``, else None."""

    def __init__(self, plan_struct, keep, recorder, timers=None):
        self.c = plan_struct
        self.recorder = recorder
        self.timers = timers
        self._keep = keep
        lib = load()
        self._fn = lib.gyro_run if timers is None else lib.gyro_run_timed

    def run(self, k0: int, k1: int) -> int:
        """Run steps k0 .. k1-1 in C.

        Parameters
        ----------
        k0, k1 : int
            The first step and one past the last (t_k = t0 + k h [s]).

        Returns
        -------
        int
            ``k1``, or -1 after a failure (described in ``self.c.fail_*``).
        """
        if self.timers is None:
            return self._fn(ctypes.byref(self.c), k0, k1)
        return self._fn(ctypes.byref(self.c), ctypes.byref(self.timers), k0, k1)


def compile_plan(p, observers=(), timed: bool = False) -> NativeLoop | None:
    """The C plan of ``p`` (after the initialisation).

    Parameters
    ----------
    p : Plan
        The plan, initialised.
    observers : sequence of Observer
        At most one :class:`~orchestrator.cosim.observers.Recorder` (attached to ``p``).
    timed : bool
        Run ``gyro_run_timed`` (benchmarks): the time inside the DoStep and get/set calls
        in ``loop.timers``.

    Returns
    -------
    NativeLoop or None
        None if the compiled loop cannot run this plan (see the module docstring).
    """
    if load() is None or any(p.pre.get(i) for i in p.order):
        return None
    observers = list(observers)
    if len(observers) > 1 or any(type(o) is not Recorder for o in observers):
        return None
    rec = observers[0] if observers else None
    natives = [getattr(s, "native_calls", lambda: None)() for s in p.slaves]
    if any(n is None for n in natives):
        return None
    keep = []

    def idx(a):
        if a is None:
            return 0, None
        a = np.ascontiguousarray(a, dtype=np.int64)
        keep.append(a)
        return len(a), a.ctypes.data

    def call_array(specs):
        arr = (Call * max(1, len(specs)))(*[Call(*spec) for spec in specs])
        keep.append(arr)
        return len(specs), arr

    def slot(i):
        sp = p.slave_plans[i]
        nat = natives[i]
        s = Slot(index=i, m=sp.m, hm=sp.m * p.h, comp=nat["comp"], step=nat["do_step"])
        if nat.get("fmi3"):  # fmi3DoStep's output flags and the slave's messages
            s.fmi3 = 1
            s.event, s.terminate, s.early, s.last = nat["flags"]
            s.messages = nat["messages"]
        s.n_real_in, s.real_in_idx = idx(sp.in_real_idx)
        s.real_in_buf = _ptr(sp.in_real_buf)
        s.n_int_in, s.int_in_idx = idx(sp.in_int_idx)
        s.int_in_buf = _ptr(sp.in_int_buf)
        s.n_push, s.push = call_array(nat["push"])
        s.n_pull, s.pull = call_array(nat["pull"])
        s.n_rec, s.rec = call_array(nat["pull_recorded"] if rec is not None else [])
        return s

    seq = (Slot * max(1, len(p.order)))(*[slot(i) for i in p.order])
    refresh = (Slot * max(1, len(p.refresh)))(*[slot(i) for i in p.refresh])
    keep += [seq, refresh]
    c = CPlan(n_seq=len(p.order), seq=seq, n_refresh=len(p.refresh), refresh=refresh,
              jacobi=int(p.algorithm in ("jacobi", "jacobi-libcosim")),
              t0=p.t0, h=p.h, rs=_ptr(p.real_store), n_rs=p.real_store.size,
              ints=_ptr(p.int_store), every=p.n_steps + 1, where=where.address())
    if rec is not None:
        c.every, c.rows = rec.every, rec.rows
        c.n_rec_real, c.rec_real_idx = idx(rec.real_idx)
        c.n_rec_int, c.rec_int_idx = idx(rec.int_idx)
        c.rec_real, c.rec_int = _ptr(rec.real), _ptr(rec.int)
    keep.append(p)  # the numpy buffers the structure points into
    return NativeLoop(c, keep, rec, Timers() if timed else None)


def _ptr(a) -> int | None:
    return None if a is None else a.ctypes.data


def run_native(p, loop: NativeLoop, progress=None, chunk: int = 0) -> None:
    """The steps of the reference loop on ``p`` by its compiled ``loop``.

    Parameters
    ----------
    p : Plan
        The plan ``loop`` was compiled from.
    loop : NativeLoop
        From :func:`compile_plan`.
    progress : callable, optional
        ``progress(n)`` after every ``chunk`` steps (and at the end), ``n`` the steps
        done; it may raise (an interrupt) to stop the run.
    chunk : int
        Steps per call into C (0: all at once).

    Raises
    ------
    RunFailedError
        The failure the reference loop raises; the rows recorded before it stay.
    """
    N = p.n_steps
    chunk = chunk or N
    rec = loop.recorder
    k = 0
    while k < N:
        end = min(N, k + chunk)
        reached = loop.run(k, end)
        if rec is not None:
            rec.rows = loop.c.rows
        if reached < 0:
            _raise_failure(p, loop.c)
        k = end
        if progress is not None:
            progress(k)


def _raise_failure(p, c) -> None:
    kf = c.fail_k
    if c.fail_where == NONFINITE:  # the reference loop's check: same time and message
        failures.check_finite(p, p.time(kf + 1))
        raise RuntimeError("native loop: a non-finite value that the Python check "
                           "does not find")
    t = p.time(kf)
    if c.fail_where == STEP_FLAGS:  # the status the slave's do_step would return
        sp = p.slave_plans[int(c.fail_slot)]
        st = sp.slave.step_flags_status(int(c.fail_status), t, sp.m * p.h,
                                        int(c.fail_seen))
        raise failures.fail_at(p, sp.index, failures.DO_STEP, st, t)
    call, later = WHERE[c.fail_where]
    raise failures.fail_at(p, int(c.fail_slot), call, int(c.fail_status),
                           t + p.h if later else t)
