"""The master algorithm: initialisation and the stepping loop (Gauss-Seidel or Jacobi).

Time is a step count: step ``k`` goes from ``t_k = t0 + k h`` to ``t_{k+1}``; ``t_k`` is
computed, never accumulated, and the last grid point is ``stop`` exactly. Inputs are held
(zero-order hold) over each step. What an input sees during step k:

- **Jacobi**: every input holds its source's value at ``t_k``. Outputs with direct
  feedthrough are first brought up to date at ``t_k`` (their FMU's inputs set, outputs
  read again, in the order of the feedthrough graph), so a feedthrough chain adds no
  delay; a state output reaches its targets one step late (``t_k``, not ``t_{k+1}``).
- **jacobi-libcosim**: libcosim's fixed-step algorithm: Jacobi without the feedthrough
  refresh (every output is the value read right after its FMU's step), and libcosim's
  initialisation (:func:`_initialise_libcosim`); docs/system.md, docs/interop.md.
- **Gauss-Seidel** (order given, or the topological order of the direct-feedthrough
  graph): the FMUs step one after the other; right before an FMU steps its inputs are
  set from the latest values, so an input whose source stepped earlier in the order sees
  ``t_{k+1}``, one whose source comes later sees ``t_k``. A feedthrough FMU placed before
  one of its feedthrough sources is refreshed at the end of the step.
- **Decimation**: an FMU with ``step_multiple = m`` steps at the k with ``k % m == 0``
  from ``t_k`` with step ``m h`` (its inputs set then, as above); its outputs are read
  when the base time reaches ``t_{k+m}`` and hold their previous values in between.
- **Recorded-only outputs** (recorded, connected to nothing) are read (``pull_recorded``)
  only at the end of a step whose row is recorded, after every other read of that step,
  i.e. when ``(k + 1) % record_every == 0``; an FMU with ``step_multiple = m`` has them
  read at the end of its own step if a recorded step falls before its next one. The rows
  hold the same values as if they were read every step; the NaN check sees them only
  when they are read (at most ``record_every - 1`` steps late, docs/system.md). The
  recorded-only Reals of an FMU with ``m = 1`` that is not refreshed within the step
  are read with its connected outputs, in one call (``pull_merged``): same values, as
  nothing changes them before the end of the step; the rest at the end of the step
  (``pull_recorded_rest``).

Before the loop every buffer is allocated and every value reference resolved
(:func:`plan`; each fmi2Get*/fmi2Set* names its variables in value-reference order,
which lets an FMU that keeps consecutive variables together -- gyrobot's do -- serve
the call as one block); the loop (:func:`run_loop`) only moves numbers between numpy arrays
(``np.take`` into each slave's input buffer, which its raw ``fmi2Set*`` reads) and makes
the slaves' bound FMI calls. It exists twice with the same steps: compiled
(:mod:`orchestrator.cosim.native`, used whenever every slave is an FMU, FMI 2.0 or 3.0) and in
Python (here: mock slaves, and Gauss-Seidel refreshes before a slot); docs/system.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.slave import FATAL, WARNING, Slave, SlaveError, status_name
from orchestrator.errors import GyrobotError

#: the stepping loop's FMI calls as a failure names them (FMI 2.0 names: _fail renames them
#: for an FMI 3.0 FMU); the compiled loop reports the same (orchestrator.cosim.native.WHERE)
SET_INPUTS, DO_STEP, GET_OUTPUTS = "fmi2Set* (inputs)", "fmi2DoStep", "fmi2Get* (outputs)"
SET_REFRESH = "fmi2Set* (feedthrough refresh)"
GET_REFRESH = "fmi2Get* (feedthrough refresh)"
GET_RECORDED = "fmi2Get* (recorded outputs)"


@dataclass
class Failure:
    """Why a run stopped: the instance, the FMI call (or ``"NaN check"``), the time, the
    status and the FMU's own message."""

    instance: str
    call: str
    time: float
    status: str
    message: str

    def __str__(self):
        if self.status == "interrupted":  # orchestrator.interrupt: call = the signal's name
            return (f"interrupted by {self.call} at t={self.time:.9g} s"
                    + (f": {self.message}" if self.message else ""))
        return (f"{self.instance}: {self.call} at t={self.time:.9g} s returned {self.status}"
                + (f": {self.message}" if self.message else ""))


class RunFailedError(GyrobotError):
    """The run stopped (an FMU failed, a non-finite value, or an interrupt); ``failure``."""

    def __init__(self, failure: Failure):
        super().__init__(str(failure))
        self.failure = failure


@dataclass
class _SlavePlan:
    index: int
    slave: Slave
    m: int
    in_real_idx: np.ndarray | None = None
    in_real_buf: np.ndarray | None = None
    in_int_idx: np.ndarray | None = None
    in_int_buf: np.ndarray | None = None
    bind_args: tuple = ()
    bind_kwargs: dict = field(default_factory=dict)
    has_recorded: bool = False  # recorded-only outputs, read by slave.pull_recorded()


@dataclass
class Plan:
    """Everything the loop touches, resolved once."""

    slaves: list[Slave]
    names: list[str]
    algorithm: str
    t0: float
    stop: float
    h: float
    n_steps: int
    order: list[int]  # indices of slaves, stepping order (GS) / any order (Jacobi)
    dep_order: list[int]  # topological order of the feedthrough graph
    refresh: list[int]  # feedthrough FMUs refreshed at the end of each step
    pre: dict[int, list[int]]  # GS: feedthrough FMUs refreshed before slave i's inputs are set
    real_store: np.ndarray
    int_store: np.ndarray
    real_owner: list[tuple[int, str]]  # store index -> (slave index, variable)
    int_owner: list[tuple[int, str]]
    slave_plans: list[_SlavePlan]
    record_every: int
    rec_real_idx: np.ndarray
    rec_int_idx: np.ndarray
    rec_real_names: list[str]
    rec_int_names: list[str]
    rec_real: np.ndarray = field(default=None)
    rec_int: np.ndarray = field(default=None)
    rows: int = 0  # rows recorded so far
    loop: str | None = None  # the loop that steps it: "native" or "python" (run_loop)


def plan(slaves: dict[str, Slave], system) -> Plan:
    """Resolve the store layout, bind every slave's buffers, allocate the record buffer.
    ``system`` is a :class:`~orchestrator.system.resolve.ResolvedSystem` (or any object with
    its attributes: connections, record, record_every, order, dependency_order,
    algorithm, t0, stop, h, n_steps, components[..].step_multiple, feedthrough)."""
    names = list(slaves)
    index = {n: i for i, n in enumerate(names)}
    # what each slave pulls: connected sources and recorded variables, Real / integer-like
    pulled: list[list[str]] = [[] for _ in names]

    def need(inst, var):
        if var not in pulled[index[inst]]:
            pulled[index[inst]].append(var)

    for c in system.connections:
        need(c.src, c.src_var)
    connected = [set(pulled[i]) for i in range(len(names))]  # read after every step
    for inst, var in system.record:
        need(inst, var)
    real_owner, int_owner = [], []
    real_pos, int_pos = {}, {}
    per_slave = []
    for i, n in enumerate(names):
        variables = slaves[n].model.variables
        groups = []  # (connected, recorded-only): each Real then Integer+Boolean, contiguous

        def of_type(names, vtype, variables=variables):  # in value-reference order
            return sorted((v for v in names if variables[v].type == vtype),
                          key=lambda v: variables[v].vr)

        for group in ([v for v in pulled[i] if v in connected[i]],
                      [v for v in pulled[i] if v not in connected[i]]):
            reals = of_type(group, "Real")
            ints = of_type(group, "Integer") + of_type(group, "Boolean")
            r0, i0 = len(real_owner), len(int_owner)
            for v in reals:
                real_pos[(n, v)] = len(real_owner)
                real_owner.append((i, v))
            for v in ints:
                int_pos[(n, v)] = len(int_owner)
                int_owner.append((i, v))
            groups.append((reals, r0, ints, i0))
        per_slave.append(groups)
    real_store = np.zeros(len(real_owner), dtype=np.float64)
    int_store = np.zeros(len(int_owner), dtype=np.int32)

    m = {n: system.components[n].step_multiple if hasattr(system, "components")
         and n in system.components else 1 for n in names}
    slave_plans = []
    for i, n in enumerate(names):
        (reals, r0, ints, i0), (rec_reals, q0, rec_ints, j0) = per_slave[i]
        dst_vr = slaves[n].model.variables
        ins = sorted((c for c in system.connections if c.dst == n),
                     key=lambda c, dst_vr=dst_vr: dst_vr[c.dst_var].vr)
        in_reals = [c for c in ins if c.type == "Real"]
        in_ints = [c for c in ins if c.type == "Integer"] + \
                  [c for c in ins if c.type == "Boolean"]
        sp = _SlavePlan(i, slaves[n], m[n])
        if in_reals:
            sp.in_real_idx = np.array([real_pos[(c.src, c.src_var)] for c in in_reals],
                                      dtype=np.intp)
            sp.in_real_buf = np.zeros(len(in_reals), dtype=np.float64)
        if in_ints:
            sp.in_int_idx = np.array([int_pos[(c.src, c.src_var)] for c in in_ints],
                                     dtype=np.intp)
            sp.in_int_buf = np.zeros(len(in_ints), dtype=np.int32)
        sp.bind_args = (reals, real_store[r0:r0 + len(reals)] if reals else None,
                        ints, int_store[i0:i0 + len(ints)] if ints else None,
                        [c.dst_var for c in in_reals], sp.in_real_buf,
                        [c.dst_var for c in in_ints], sp.in_int_buf,
                        rec_reals, real_store[q0:q0 + len(rec_reals)] if rec_reals else None,
                        rec_ints, int_store[j0:j0 + len(rec_ints)] if rec_ints else None)
        sp.has_recorded = bool(rec_reals or rec_ints)
        slave_plans.append(sp)

    order = [index[n] for n in system.order]
    dep_order = [index[n] for n in system.dependency_order]
    # feedthrough FMUs whose outputs may be stale after the step (see the module docstring)
    ft_src = {n: set() for n in names}  # n -> sources feeding its feedthrough inputs
    for c in system.connections:
        if c.dst_var in system.feedthrough.get(c.dst, ()):
            ft_src[c.dst].add(c.src)
    pos = {i: p for p, i in enumerate(order)}
    if system.algorithm == "jacobi":
        stale = {n for n in names if ft_src[n]}
    elif system.algorithm == "jacobi-libcosim":  # libcosim's fixed-step scheme: outputs held
        stale = set()
    else:
        stale = {n for n in names if any(pos[index[s]] >= pos[index[n]] for s in ft_src[n])}
    grew = True
    while grew:  # everything downstream of a refreshed FMU through feedthrough is refreshed
        grew = False
        for n in names:
            if n not in stale and ft_src[n] & stale:
                stale.add(n)
                grew = True
    refresh = [i for i in dep_order if names[i] in stale]
    # Gauss-Seidel: right before an FMU's inputs are set, refresh the stale feedthrough FMUs
    # upstream of it (through feedthrough), so that it reads outputs consistent with their
    # sources' latest values
    pre = {i: [] for i in range(len(names))}
    if system.algorithm == "gauss-seidel":
        for c_dst in names:
            up = {c.src for c in system.connections if c.dst == c_dst} & stale
            grew = True
            while grew:
                more = set().union(*(ft_src[u] for u in up)) & stale if up else set()
                grew = not more <= up
                up |= more
            pre[index[c_dst]] = [i for i in dep_order if names[i] in up and m[names[i]] == 1
                                 and i != index[c_dst]]

    # A recorded step reads an FMU's recorded-only Reals with its connected ones, right
    # after its step, where nothing can change them before the end of the step: it steps
    # every step (m = 1) and is not set again (refreshed) in the step. (The store holds
    # each FMU's connected Reals, then its recorded-only ones: merged_real_buf spans both.)
    for sp in slave_plans:
        (reals, r0, _, _), (rec_reals, q0, _, _) = per_slave[sp.index]
        if reals and rec_reals and sp.m == 1 and sp.index not in refresh \
                and not any(pre.values()):
            assert q0 == r0 + len(reals)  # adjacent in the store
            sp.bind_kwargs = {"merged_real": reals + rec_reals,
                              "merged_real_buf": real_store[r0:q0 + len(rec_reals)]}
    rec_real = [real_pos[r] for r in system.record if r in real_pos]
    rec_int = [int_pos[r] for r in system.record if r in int_pos]
    p = Plan(slaves=[slaves[n] for n in names], names=names, algorithm=system.algorithm,
             t0=system.t0, stop=system.stop, h=system.h, n_steps=system.n_steps, order=order,
             dep_order=dep_order, refresh=refresh, pre=pre, real_store=real_store,
             int_store=int_store,
             real_owner=real_owner, int_owner=int_owner, slave_plans=slave_plans,
             record_every=system.record_every,
             rec_real_idx=np.array(rec_real, dtype=np.intp),
             rec_int_idx=np.array(rec_int, dtype=np.intp),
             rec_real_names=[f"{names[real_owner[j][0]]}.{real_owner[j][1]}" for j in rec_real],
             rec_int_names=[f"{names[int_owner[j][0]]}.{int_owner[j][1]}" for j in rec_int])
    n_rows = system.n_steps // system.record_every + 1
    p.rec_real = np.full((n_rows, len(rec_real)), np.nan)
    p.rec_int = np.zeros((n_rows, len(rec_int)), dtype=np.int32)
    return p


# -- helpers used outside the hot loop ----------------------------------------------------------
def _transfer(sp: _SlavePlan, p: Plan) -> int:
    if sp.in_real_idx is not None:
        np.take(p.real_store, sp.in_real_idx, out=sp.in_real_buf)
    if sp.in_int_idx is not None:
        np.take(p.int_store, sp.in_int_idx, out=sp.in_int_buf)
    return sp.slave.push()


def _pull_all(s: Slave) -> int:
    """Read every pulled output of ``s``: connected and recorded-only (initialisation)."""
    st = s.pull()
    st2 = s.pull_recorded()
    return st if st > st2 else st2


def _fail(p: Plan, i: int, call: str, status: int, t: float) -> RunFailedError:
    s = p.slaves[i]
    if status == FATAL and hasattr(s, "mark_fatal"):
        s.mark_fatal()
    if call.startswith("fmi2") and str(s.model.fmi_version).startswith("3."):
        call = "fmi3" + call[4:]  # the loop's call names are FMI 2.0's (fmi2DoStep ...)
    return RunFailedError(Failure(p.names[i], call, t, status_name(status), s.last_error()))


def _check_finite(p: Plan, t: float) -> None:
    bad = np.flatnonzero(~np.isfinite(p.real_store))
    if bad.size:
        i, var = p.real_owner[int(bad[0])]
        value = p.real_store[bad[0]]
        others = len(bad) - 1
        raise RunFailedError(Failure(p.names[i], "NaN check", t, "non-finite output",
                                  f"{var} = {value}" + (f" (and {others} more)" if others
                                                        else "")))


def _record(p: Plan) -> None:
    row = p.rows
    np.take(p.real_store, p.rec_real_idx, out=p.rec_real[row])
    if p.rec_int_idx.size:
        np.take(p.int_store, p.rec_int_idx, out=p.rec_int[row])
    p.rows = row + 1


def initialise(p: Plan, parameters: dict[str, dict], start: dict[str, dict]) -> None:
    """FMI 2.0 initialisation of every slave (instantiate -> setupExperiment ->
    enterInitializationMode -> parameters and start values -> outputs propagated through
    the connections in dependency order, to a fixed point -> exitInitializationMode in
    dependency order, each FMU's inputs set from its sources right before it exits ->
    propagated once more), then records the first row (t0). Raises RunFailedError."""
    t0 = p.t0

    def guarded(i, call, fn, *args):
        try:
            return fn(*args)
        except SlaveError as exc:
            raise _fail(p, i, exc.call, exc.status, t0) from None

    for i, s in enumerate(p.slaves):
        guarded(i, "fmi2Instantiate", s.instantiate)
    for i, s in enumerate(p.slaves):  # the buffers of the loop, bound once
        s.bind(*p.slave_plans[i].bind_args, **p.slave_plans[i].bind_kwargs)
    for i, s in enumerate(p.slaves):
        guarded(i, "fmi2SetupExperiment", s.setup_experiment, t0, p.stop)
    for i, s in enumerate(p.slaves):
        guarded(i, "fmi2EnterInitializationMode", s.enter_initialization_mode)
    for i, s in enumerate(p.slaves):
        n = p.names[i]
        for key, value in {**parameters.get(n, {}), **start.get(n, {})}.items():
            guarded(i, f"set {key}", s.set_value, key, value)

    def propagate(mode):
        for i in p.dep_order:
            sp = p.slave_plans[i]
            st = _transfer(sp, p)
            if st > WARNING:
                raise _fail(p, i, f"fmi2Set* ({mode})", st, t0)
            st = _pull_all(sp.slave)
            if st > WARNING:
                raise _fail(p, i, f"fmi2Get* ({mode})", st, t0)

    if p.algorithm == "jacobi-libcosim":
        _initialise_libcosim(p, guarded)
        return
    for _ in range(len(p.slaves) + 1):  # to a fixed point (outputs may be placeholders now)
        before = (p.real_store.copy(), p.int_store.copy())
        propagate("initialisation mode")
        if np.array_equal(before[0], p.real_store, equal_nan=True) and \
                np.array_equal(before[1], p.int_store):
            break
    for i in p.dep_order:
        sp = p.slave_plans[i]
        st = _transfer(sp, p)
        if st > WARNING:
            raise _fail(p, i, "fmi2Set* (before exitInitializationMode)", st, t0)
        guarded(i, "fmi2ExitInitializationMode", sp.slave.exit_initialization_mode)
        st = _pull_all(sp.slave)
        if st > WARNING:
            raise _fail(p, i, "fmi2Get* (after exitInitializationMode)", st, t0)
    propagate("after initialisation")
    _check_finite(p, t0)
    _record(p)


def _initialise_libcosim(p: Plan, guarded) -> None:
    """The rest of the initialisation as libcosim 0.11 (fixed_step_algorithm::initialize)
    does it, in Initialization Mode: n Jacobi iterations (n = the number of FMUs): every
    FMU's outputs read, the inputs all set from the values read in the previous
    iteration (not in the first); then every FMU gets its inputs from the last iteration's
    values, exits Initialization Mode and has its outputs read; these are recorded at t0
    and set as the inputs of the first step. An FMU therefore exits with its sources'
    Initialization-Mode outputs, not with their values after their own exit."""
    t0 = p.t0

    def pull_all(mode):
        for i in p.dep_order:
            st = _pull_all(p.slave_plans[i].slave)
            if st > WARNING:
                raise _fail(p, i, f"fmi2Get* ({mode})", st, t0)

    def take_all():  # every input from the same snapshot of outputs (Jacobi)
        for sp in p.slave_plans:
            if sp.in_real_idx is not None:
                np.take(p.real_store, sp.in_real_idx, out=sp.in_real_buf)
            if sp.in_int_idx is not None:
                np.take(p.int_store, sp.in_int_idx, out=sp.in_int_buf)

    def push(i, mode):
        st = p.slave_plans[i].slave.push()
        if st > WARNING:
            raise _fail(p, i, f"fmi2Set* ({mode})", st, t0)

    pull_all("initialisation mode")
    for _ in range(len(p.slaves) - 1):
        take_all()
        for i in p.dep_order:
            push(i, "initialisation mode")
        pull_all("initialisation mode")
    take_all()
    for i in p.dep_order:
        push(i, "before exitInitializationMode")
        guarded(i, "fmi2ExitInitializationMode", p.slave_plans[i].slave.exit_initialization_mode)
    pull_all("after exitInitializationMode")
    _check_finite(p, t0)
    _record(p)


def run_loop(p: Plan, progress=None, chunk: int = 0, native: bool | None = None) -> str:
    """Steps 0 .. n_steps-1 (see the module docstring); ``progress(k)`` is called every
    ``chunk`` steps. Raises RunFailedError at the first failure; rows recorded so far stay.

    ``native``: run the compiled loop (:mod:`orchestrator.cosim.native`, the same steps
    bit for bit) -- None: whenever it can (built, not switched off by ``GYROBOT_NATIVE=0``,
    every slave an FMI 2.0 or 3.0 FMU); False: the Python loop. Returns which loop ran,
    ``"native"`` or ``"python"``."""
    if native is not False:
        from orchestrator.cosim import native as _native

        loop = _native.compile_plan(p) if native or _native.enabled() else None
        if loop is not None:
            p.loop = "native"
            _native.run_native(p, loop, progress, chunk)
            return "native"
        if native:
            raise ValueError("the native loop cannot run this plan: "
                             + (_native.unavailable_reason() or "not every slave is an "
                                "FMU, or the coupling needs a refresh before a slot"))
    p.loop = "python"
    _run_loop_python(p, progress, chunk)
    return "python"


def _run_loop_python(p: Plan, progress=None, chunk: int = 0) -> None:
    """The Python loop of :func:`run_loop`."""
    N, t0, h = p.n_steps, p.t0, p.h
    rs, is_ = p.real_store, p.int_store
    take = np.take
    every = p.record_every
    rec_r, rec_i = p.rec_real, p.rec_int
    rec_ri, rec_ii = p.rec_real_idx, p.rec_int_idx
    has_int_rec = rec_ii.size > 0
    isfinite = math.isfinite
    rs_sum = rs.sum

    def entry(i, recorded=False):
        sp = p.slave_plans[i]
        s = sp.slave
        return (i, sp.m, sp.m * h, sp.in_real_idx, sp.in_real_buf, sp.in_int_idx,
                sp.in_int_buf, s.push, s.do_step, s.pull_merged if recorded else s.pull)

    seq = tuple(entry(i) for i in p.order)
    seq_rec = tuple(entry(i, True) for i in p.order)  # a recorded step's (merged reads)
    refresh = tuple(entry(i) for i in p.refresh)
    pre = {i: tuple(entry(j) for j in p.pre.get(i, ())) for i in p.order}
    # recorded-only outputs: (slave index, m, the read of those not merged), read at the
    # end of a step
    recs = tuple((sp.index, sp.m, sp.slave.pull_recorded_rest) for sp in
                 (p.slave_plans[i] for i in p.order) if sp.has_recorded)
    if any(pre.values()):  # GS with refreshes before some slots: a slower, general path
        return _run_loop_general(p, seq, refresh, pre, recs, progress, chunk)
    jacobi = p.algorithm in ("jacobi", "jacobi-libcosim")
    uniform = all(e[1] == 1 for e in seq)
    chunk = chunk or N
    k = 0
    while k < N:
        end = min(N, k + chunk)
        for k in range(k, end):  # noqa: B020 - k is carried to the next chunk on purpose
            t = t0 + k * h
            recorded = (k + 1) % every == 0  # this step's row is recorded
            slots = seq_rec if recorded else seq
            if jacobi:
                for (i, m, hm, ri, rb, ii, ib, push, step, pull) in slots:  # noqa: B007
                    if uniform or k % m == 0:
                        if ri is not None:
                            take(rs, ri, out=rb)
                        if ii is not None:
                            take(is_, ii, out=ib)
                        st = push()
                        if st > 1:
                            raise _fail(p, i, SET_INPUTS, st, t)
                for (i, m, hm, ri, rb, ii, ib, push, step, pull) in slots:  # noqa: B007
                    if uniform or k % m == 0:
                        st = step(t, hm, 1)
                        if st > 1:
                            raise _fail(p, i, DO_STEP, st, t)
                for (i, m, hm, ri, rb, ii, ib, push, step, pull) in slots:  # noqa: B007
                    if uniform or (k + 1) % m == 0:
                        st = pull()
                        if st > 1:
                            raise _fail(p, i, GET_OUTPUTS, st, t + h)
            else:
                for (i, m, hm, ri, rb, ii, ib, push, step, pull) in slots:  # noqa: B007
                    if uniform or k % m == 0:
                        if ri is not None:
                            take(rs, ri, out=rb)
                        if ii is not None:
                            take(is_, ii, out=ib)
                        st = push()
                        if st > 1:
                            raise _fail(p, i, SET_INPUTS, st, t)
                        st = step(t, hm, 1)
                        if st > 1:
                            raise _fail(p, i, DO_STEP, st, t)
                    if uniform or (k + 1) % m == 0:
                        st = pull()
                        if st > 1:
                            raise _fail(p, i, GET_OUTPUTS, st, t + h)
            for (i, m, hm, ri, rb, ii, ib, push, step, pull) in refresh:  # noqa: B007
                if uniform or (k + 1) % m == 0:
                    if ri is not None:
                        take(rs, ri, out=rb)
                    if ii is not None:
                        take(is_, ii, out=ib)
                    st = push()
                    if st > 1:
                        raise _fail(p, i, SET_REFRESH, st, t + h)
                    st = pull()
                    if st > 1:
                        raise _fail(p, i, GET_REFRESH, st, t + h)
            if recs:
                q = k + 1
                for (i, m, pull_rec) in recs:
                    if (recorded if uniform else (q % m == 0 and -q % every < m)):
                        st = pull_rec()
                        if st > 1:
                            raise _fail(p, i, GET_RECORDED, st, t + h)
            if not isfinite(rs_sum()):
                _check_finite(p, t0 + (k + 1) * h if k + 1 < N else p.stop)
            if recorded:
                row = p.rows
                take(rs, rec_ri, out=rec_r[row])
                if has_int_rec:
                    take(is_, rec_ii, out=rec_i[row])
                p.rows = row + 1
        k = end
        if progress is not None:
            progress(k)


def _refresh(p, entries, t):
    rs, is_ = p.real_store, p.int_store
    for (i, _m, _hm, ri, rb, ii, ib, push, _step, pull) in entries:  # noqa: B007
        if ri is not None:
            np.take(rs, ri, out=rb)
        if ii is not None:
            np.take(is_, ii, out=ib)
        st = push()
        if st > 1:
            raise _fail(p, i, SET_REFRESH, st, t)
        st = pull()
        if st > 1:
            raise _fail(p, i, GET_REFRESH, st, t)


def _run_loop_general(p, seq, refresh, pre, recs, progress, chunk):
    """Gauss-Seidel with feedthrough FMUs placed before one of their sources: like the
    fast loop, plus the refreshes of ``pre`` before each slot."""
    N, t0, h = p.n_steps, p.t0, p.h
    every = p.record_every
    chunk = chunk or N
    for k in range(N):
        t = t0 + k * h
        for e in seq:
            (i, m, hm, ri, rb, ii, ib, push, step, pull) = e
            if k % m == 0:
                _refresh(p, pre[i], t)
                if ri is not None:
                    np.take(p.real_store, ri, out=rb)
                if ii is not None:
                    np.take(p.int_store, ii, out=ib)
                st = push()
                if st > 1:
                    raise _fail(p, i, SET_INPUTS, st, t)
                st = step(t, hm, 1)
                if st > 1:
                    raise _fail(p, i, DO_STEP, st, t)
            if (k + 1) % m == 0:
                st = pull()
                if st > 1:
                    raise _fail(p, i, GET_OUTPUTS, st, t + h)
        t1 = t0 + (k + 1) * h if k + 1 < N else p.stop
        _refresh(p, [e for e in refresh if (k + 1) % e[1] == 0], t1)
        q = k + 1
        for (i, m, pull_rec) in recs:  # a recorded step before this FMU's next step
            if q % m == 0 and -q % every < m:
                st = pull_rec()
                if st > 1:
                    raise _fail(p, i, GET_RECORDED, st, t + h)
        if not math.isfinite(p.real_store.sum()):
            _check_finite(p, t1)
        if (k + 1) % every == 0:
            _record(p)
        if progress is not None and ((k + 1) % chunk == 0 or k + 1 == N):
            progress(k + 1)


def times(p: Plan) -> np.ndarray:
    """The recorded time grid: t_k = t0 + k h at k = j * every (the same floating-point
    expression as the times passed to fmi2DoStep), the last point exactly ``stop``."""
    n_rows = p.n_steps // p.record_every + 1
    t = p.t0 + (np.arange(n_rows, dtype=np.int64) * p.record_every).astype(np.float64) * p.h
    t[-1] = p.stop
    return t
