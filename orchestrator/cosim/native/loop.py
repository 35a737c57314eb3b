"""The compiled stepping loop: the C plan of a :class:`~orchestrator.cosim.plan.Plan`
(:func:`compile_plan`) and its run (:func:`run_native`), the same steps as the reference
loop (:func:`orchestrator.cosim.loop.do_step`) bit for bit: the same calls in the same
order, the same times, the same rows; a failure is reported with the same instance,
call, time and message (``tests/cosim/native/test_loop.py``).

It runs a plan when every slave is an FMU -- FMI 2.0 or 3.0, mixed as they come -- whose
bound calls were not replaced after ``bind()``, the coupling needs no Gauss-Seidel
refresh before a slot and has no algebraic loop, delayed or converted connection, no
variable of a type other than Real, Integer and Boolean is connected or recorded (the
value store: FMI 3.0 Float32, Int8 ... UInt64, Enumeration, Binary, String), and
the observers are at most one :class:`~orchestrator.cosim.observers.Recorder` and one
:class:`~orchestrator.cosim.observers.StepRecorder` (recorded natively into their buffers);
:func:`compile_plan` returns None otherwise, and the reference loop runs.
"""

from __future__ import annotations

import ctypes

import numpy as np

from orchestrator.cosim import ending, failures, where
from orchestrator.cosim.native.lib import Call, CPlan, Slot, Timers, load
from orchestrator.cosim.observers import Recorder, StepRecorder

#: gyro_plan.fail_where -> (the call as the reference loop names it, time is t_k or
#: t_{k+1}); NONFINITE (a non-finite value in the store after the step) is reported by
#: the reference loop's own check, at the time that check gives
WHERE = {1: (failures.SET_INPUTS, 0), 2: (failures.DO_STEP, 0),
         3: (failures.GET_OUTPUTS, 1), 4: (failures.SET_REFRESH, 1),
         5: (failures.GET_REFRESH, 1), 6: (failures.GET_RECORDED, 1)}
STEP, NONFINITE = 2, 7
STEP_FLAGS = 8  # fmi3DoStep set terminateSimulation or earlyReturn: the slave decides
NEVER = 1 << 62  # gyro_plan.every2 without a StepRecorder: no count is its multiple, and
# none falls within a step multiple of it (its recorded-only reads are never due)


class NativeLoop:
    """A compiled plan: :meth:`run` executes steps k0 .. k1-1; it keeps alive every array
    the C structures point to. ``timers`` (a :class:`~orchestrator.cosim.native.lib.Timers`)
    when compiled with ``timed=True``, else None."""

    def __init__(self, plan_struct, keep, recorder, timers=None, steps=None):
        self.c = plan_struct
        self.recorder = recorder
        self.steps = steps  # the StepRecorder, or None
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
        At most one :class:`~orchestrator.cosim.observers.Recorder` and one
        :class:`~orchestrator.cosim.observers.StepRecorder` (attached to ``p``).
    timed : bool
        Run ``gyro_run_timed`` (benchmarks): the time inside the DoStep and get/set calls
        in ``loop.timers``.

    Returns
    -------
    NativeLoop or None
        None if the compiled loop cannot run this plan (see the module docstring).
    """
    if load() is None or any(p.pre.get(i) for i in p.order) or p.loops or p.delays or \
            p.conversions or p.value_owner:  # value_owner: a type of the value store
        return None
    recs, steps = _split(observers)
    if recs is None:
        return None
    rec = recs[0] if recs else None
    step_rec = steps[0] if steps else None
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
        s.messages = p.slaves[i].messages  # its length before a step: fail_seen
        if nat.get("fmi3"):  # fmi3DoStep's output flags
            s.fmi3 = 1
            s.event, s.terminate, s.early, s.last = nat["flags"]
        s.n_real_in, s.real_in_idx = idx(sp.in_real_idx)
        s.real_in_buf = _ptr(sp.in_real_buf)
        s.n_int_in, s.int_in_idx = idx(sp.in_int_idx)
        s.int_in_buf = _ptr(sp.in_int_buf)
        s.n_push, s.push = call_array(nat["push"])
        s.n_pull, s.pull = call_array(nat["pull"])
        s.n_rec, s.rec = call_array(nat["pull_recorded"] if recs or steps else [])
        return s

    seq = (Slot * max(1, len(p.order)))(*[slot(i) for i in p.order])
    refresh = (Slot * max(1, len(p.refresh)))(*[slot(i) for i in p.refresh])
    keep += [seq, refresh]
    c = CPlan(n_seq=len(p.order), seq=seq, n_refresh=len(p.refresh), refresh=refresh,
              jacobi=int(p.algorithm in ("jacobi", "jacobi-libcosim")),
              t0=p.t0, h=p.h, rs=_ptr(p.real_store), n_rs=p.real_store.size,
              ints=_ptr(p.int_store), every=p.n_steps + 1, every2=NEVER,
              where=where.address())
    if rec is not None:
        c.every, c.rows = rec.every, rec.rows
        c.n_rec_real, c.rec_real_idx = idx(rec.real_idx)
        c.n_rec_int, c.rec_int_idx = idx(rec.int_idx)
        c.rec_real, c.rec_int = _ptr(rec.real), _ptr(rec.int)
    if step_rec is not None:
        c.every2, c.rows2 = step_rec.every, step_rec.rows
        c.n_rec2_real, c.rec2_real_idx = idx(step_rec.real_idx)
        c.n_rec2_int, c.rec2_int_idx = idx(step_rec.int_idx)
        c.rec2_real, c.rec2_int = _ptr(step_rec.real), _ptr(step_rec.int)
    keep.append(p)  # the numpy buffers the structure points into
    return NativeLoop(c, keep, rec, Timers() if timed else None, step_rec)


def _split(observers):
    """``(recorders, step_recorders)`` of ``observers``, at most one of each; ``(None,
    None)`` if there is another observer or more than one of either kind."""
    observers = list(observers)
    recs = [o for o in observers if type(o) is Recorder]
    steps = [o for o in observers if type(o) is StepRecorder]
    if len(recs) > 1 or len(steps) > 1 or len(recs) + len(steps) < len(observers):
        return None, None
    return recs, steps


def _ptr(a) -> int | None:
    return None if a is None else a.ctypes.data


def run_native(p, loop: NativeLoop, progress=None, chunk: int = 0) -> tuple | None:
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

    Returns
    -------
    tuple or None
        None after the last step; ``(k, j)`` when an FMU asked to end the run in step
        ``k`` after the slot ``p.sequence[j]`` stepped (``p.ended`` set): the caller
        finishes that step (:func:`orchestrator.cosim.loop.do_step` with ``after=j``).

    Raises
    ------
    RunFailedError
        The failure the reference loop raises; the rows recorded before it stay.
    EndNow
        An FMU ended the run inside its step (the rows up to t_k stay).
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
        if loop.steps is not None:
            loop.steps.rows = loop.c.rows2
        if reached < 0:
            return _stopped(p, loop.c)
        k = end
        if progress is not None:
            progress(k)
    return None


def _stopped(p, c) -> tuple:
    """Where the C loop stopped: an FMU-requested end (:func:`run_native`'s return value),
    else the failure the reference loop raises."""
    kf = c.fail_k
    if c.fail_where == NONFINITE:  # the reference loop's check: same time and message
        failures.check_finite(p, p.time(kf + 1))
        raise RuntimeError("native loop: a non-finite value that the Python check "
                           "does not find")
    t = p.time(kf)
    if c.fail_where in (STEP_FLAGS, STEP):
        sp = p.slave_plans[int(c.fail_slot)]
        st = int(c.fail_status)
        if c.fail_where == STEP_FLAGS:  # the status the slave's do_step would return
            st = sp.slave.step_flags_status(st, t, sp.m * p.h, int(c.fail_seen))
        ended = ending.end_request(p, sp.index, st, t, sp.m * p.h, p.time(kf + sp.m),
                                   int(c.fail_seen))
        if ended is None:
            raise failures.fail_at(p, sp.index, failures.DO_STEP, st, t)
        p.ended = ended
        if not ended.complete:
            raise ending.EndNow
        return kf, p.order.index(sp.index)
    call, later = WHERE[c.fail_where]
    raise failures.fail_at(p, int(c.fail_slot), call, int(c.fail_status),
                           t + p.h if later else t)
