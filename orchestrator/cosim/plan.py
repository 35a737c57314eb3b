"""The plan of a run: every buffer allocated and every value reference resolved once.

The master moves values through two *stores*, one float64 array of every output read
(connected or recorded) and one int32 array of the Integer and Boolean ones; each slave
reads its inputs from them (``np.take`` into its input buffer, which its raw ``fmi2Set*``
reads) and writes its outputs into its slice of them. The variables of every other type
(:data:`~orchestrator.system.modelinfo.VALUE_TYPES`: FMI 3.0 Float32, Int8 ... UInt64,
Enumeration, Binary, and String) go through a third, the *value store*, an object array
of Python values (float, int, str, bytes) that only the reference loop moves
(:meth:`~orchestrator.cosim.slave.Slave.bind_values`). Each fmi2Get*/fmi2Set* names its
variables in value-reference order, which lets an FMU that keeps consecutive variables
together -- gyrobot's do -- serve the call as one block.

:func:`plan` also decides which FMUs are refreshed (their inputs set and outputs read
again, without a step) at the end of each step (``refresh``) and, for Gauss-Seidel,
before a slot (``pre``); see :mod:`orchestrator.cosim.loop` and docs/system.md.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.loops import loop_solvers
from orchestrator.cosim.slave import Slave
from orchestrator.system.modelinfo import TRANSFERRED_TYPES, VALUE_TYPES


@dataclass
class SlavePlan:
    """One slave's part of the plan: its index, step multiple ``m``, input gathers (store
    indices and the buffers its ``push`` reads) and the arguments of its ``bind``."""

    index: int
    slave: Slave
    m: int
    in_real_idx: np.ndarray | None = None
    in_real_buf: np.ndarray | None = None
    in_int_idx: np.ndarray | None = None
    in_int_buf: np.ndarray | None = None
    bind_args: tuple = ()
    has_recorded: bool = False  # recorded-only outputs, read by slave.pull_recorded()
    in_val_idx: np.ndarray | None = None  # value-store inputs (VALUE_TYPES)
    in_val_buf: np.ndarray | None = None
    #: the arguments of its ``bind_values`` (None: it moves no value-store variable)
    value_args: tuple | None = None


@dataclass
class Plan:
    """Everything the loops touch, resolved once (by :func:`plan`)."""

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
    real_index: dict[tuple[str, str], int] = field(default_factory=dict)  # (inst, var) -> index
    int_index: dict[tuple[str, str], int] = field(default_factory=dict)
    slave_plans: list[SlavePlan] = field(default_factory=list)
    #: the value store (object array) of the other types' variables, its owners, positions
    value_store: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=object))
    value_owner: list[tuple[int, str]] = field(default_factory=list)
    value_index: dict[tuple[str, str], int] = field(default_factory=dict)
    loop: str | None = None  # the loop that stepped it: "native" or "python" (run_loop)
    ended: object = None  # an FMU-requested end (orchestrator.cosim.ending.Ended), if any
    loops: dict = field(default_factory=dict)  # slave index -> its algebraic loop's solver
    #: delayed / converted connections: (dst store, src store, source indices, slot
    #: indices) each, or None (``_held_slots``)
    delays: tuple | None = None
    conversions: tuple | None = None
    #: mapped connections (``map``): (int store, slot index, {source: target}) each, applied
    #: to their slots after the conversions' copies
    mappings: tuple = ()

    def hold_delayed(self) -> None:
        """Copy the sources of the delayed connections into the slots their inputs read
        (at the start of each step, and in the initialisation): such an input holds its
        source's value at t_k all through step k."""
        for dst_store, src_store, src, dst, _, _ in self.delays:
            dst_store[dst] = src_store[src]

    def convert(self) -> None:
        """Copy the sources of the converted connections (Integer/Boolean -> Real, and
        factor * source + offset) into the slots their inputs read, as floats (before each
        gather)."""
        for dst_store, src_store, src, dst, factor, offset in self.conversions:
            dst_store[dst] = src_store[src] * factor + offset
        for store, slot, table in self.mappings:
            value = int(store[slot])
            store[slot] = table.get(value, value)

    @functools.cached_property
    def sequence(self) -> list[SlavePlan]:
        """The slave plans in stepping order (``order``; computed once)."""
        return [self.slave_plans[i] for i in self.order]

    def time(self, n: int) -> float:
        """The grid time t_n = t0 + n h.

        Parameters
        ----------
        n : int
            A step count, 0 .. ``n_steps``.

        Returns
        -------
        float
            t_n [s]; ``stop`` exactly at n = ``n_steps``.
        """
        return self.stop if n == self.n_steps else self.t0 + n * self.h

    def gather(self, sp: SlavePlan) -> None:
        """Gather ``sp``'s inputs from the stores into its input buffers (no FMI call)."""
        if sp.in_real_idx is not None:
            np.take(self.real_store, sp.in_real_idx, out=sp.in_real_buf)
        if sp.in_int_idx is not None:
            np.take(self.int_store, sp.in_int_idx, out=sp.in_int_buf)
        if sp.in_val_idx is not None:
            sp.in_val_buf[:] = self.value_store[sp.in_val_idx]

    def transfer(self, sp: SlavePlan) -> int:
        """Gather ``sp``'s inputs from the stores and set them (its ``push``).

        Parameters
        ----------
        sp : SlavePlan
            One of :attr:`slave_plans`.

        Returns
        -------
        int
            The FMI status of the ``push``.
        """
        if self.conversions is not None:
            self.convert()
        self.gather(sp)
        return sp.slave.push()


def plan(slaves: dict[str, Slave], system) -> Plan:
    """Resolve the store layout and every slave's buffers (bound by the initialisation).

    Parameters
    ----------
    slaves : dict of str to Slave
        The instances, by name.
    system : ResolvedSystem
        A :class:`~orchestrator.system.resolve.ResolvedSystem` (or any object with its
        attributes: connections, record, order, dependency_order, algorithm, t0, stop, h,
        n_steps, components[..].step_multiple, feedthrough). Its ``record`` list names
        the outputs read besides the connected ones (the recorded-only reads).

    Returns
    -------
    Plan
        What the loops touch; each slave's bind arguments in ``slave_plans``.
    """
    names = list(slaves)
    index = {n: i for i, n in enumerate(names)}
    per_slave, owners, positions = _store_layout(slaves, names, system)
    (real_owner, int_owner, val_owner), (real_pos, int_pos, val_pos) = owners, positions
    held = _held_slots(system, owners, positions, {n: slaves[n].model.variables for n in names})
    real_store = np.zeros(len(real_owner), dtype=np.float64)
    int_store = np.zeros(len(int_owner), dtype=np.int32)
    val_store = np.empty(len(val_owner), dtype=object)
    for j, (i, var) in enumerate(val_owner):  # each type's zero before the first read,
        # as the float64 / int32 stores start at 0
        val_store[j] = _ZERO.get(slaves[names[i]].model.variables[var].type, 0)
    m = {n: system.components[n].step_multiple if hasattr(system, "components")
         and n in system.components else 1 for n in names}
    stores = (real_store, int_store, val_store)
    slave_plans = [_slave_plan(i, n, slaves[n], m[n], per_slave[i], system, stores,
                               [{**pos, **more} for pos, more in zip(positions, held[:3],
                                                                     strict=True)])
                   for i, n in enumerate(names)]
    order = [index[n] for n in system.order]
    dep_order = [index[n] for n in system.dependency_order]
    refresh, pre = _refreshes(system, names, order, dep_order, m)
    p = Plan(slaves=[slaves[n] for n in names], names=names, algorithm=system.algorithm,
             t0=system.t0, stop=system.stop, h=system.h, n_steps=system.n_steps,
             order=order, dep_order=dep_order, refresh=refresh, pre=pre,
             real_store=real_store, int_store=int_store, real_owner=real_owner,
             int_owner=int_owner, real_index=real_pos, int_index=int_pos,
             slave_plans=slave_plans, value_store=val_store, value_owner=val_owner,
             value_index=val_pos)
    p.loops = loop_solvers(p, system)
    p.delays = _copies(held[3][0], stores)
    p.conversions = _copies(held[3][1], stores)
    p.mappings = tuple((dict(zip(("real", "int", "value"), stores, strict=True))[d], slot,
                        dict(table)) for d, slot, table in held[4])
    return p


#: the value store's types whose value before the first read is not the int 0
_ZERO = {"Float32": 0.0, "String": "", "Binary": b""}


def _store_of(v) -> str:
    """The store a variable lives in: "real", "int" or "value" (the types of
    :data:`~orchestrator.system.modelinfo.VALUE_TYPES`, and every element of an FMI 3.0
    array: its FMI call moves the whole array)."""
    if getattr(v, "element", None) is not None or v.type in VALUE_TYPES:
        return "value"
    return "real" if v.type == "Real" else "int"


def _held_slots(system, owners, positions, variables):
    """One more store slot per delayed or converted connection, holding its source's value
    for its input (appended to the owners). Returns the input's key -> slot per store
    (real, int, value) and the copies that fill the slots: at each step's start (delayed)
    and before each gather (converted, not delayed), each as ``{(dst store, src store):
    ([source indices], [slot indices], [factors], [offsets])}`` with the stores named
    "real" / "int" / "value". A connection between two stores (an array element and a
    scalar of its type) is copied like a converted one. Last, the (dst store's name, slot,
    map) of each mapped connection (its copy is a conversion's, then mapped)."""
    held = {"real": {}, "int": {}, "value": {}}
    copies = ({}, {})  # at the step's start, at each transfer
    mapped = []  # (dst store, slot, map) of the mapped connections
    owners = dict(zip(("real", "int", "value"), owners, strict=True))
    positions = dict(zip(("real", "int", "value"), positions, strict=True))
    for c in system.connections:
        delay, convert = getattr(c, "delay", 0), getattr(c, "convert", None)
        table = getattr(c, "map", None)
        dst, src = _store_of(variables[c.dst][c.dst_var]), _source_store(c, positions)
        if not (delay or convert or table or getattr(c, "scaled", False) or src != dst):
            continue
        i = positions[src][(c.src, c.src_var)]
        held[dst][(f"{c.dst}.{c.dst_var}", "held")] = len(owners[dst])
        pair = copies[0 if delay else 1].setdefault((dst, src), ([], [], [], []))
        pair[0].append(i)
        pair[1].append(len(owners[dst]))
        pair[2].append(getattr(c, "factor", 1.0))
        pair[3].append(getattr(c, "offset", 0.0))
        if table:  # a mapped connection: its slot, filled by the copy, then mapped
            mapped.append((dst, len(owners[dst]), table))
        owners[dst].append(owners[src][i])
    return held["real"], held["int"], held["value"], copies, mapped


def _source_store(c, positions) -> str:
    """The store of a connection's source."""
    return next(k for k in ("real", "int", "value") if (c.src, c.src_var) in positions[k])


def _copies(spec, stores):
    """The copies of :func:`_held_slots` on the stores (real, int, value): a tuple of (dst
    store, src store, source indices, slot indices, factors, offsets), or None. A copy
    from the value store into the Real one converts each Python number to a float."""
    stores = dict(zip(("real", "int", "value"), stores, strict=True))
    out = tuple((stores[d], stores[s], np.array(src, dtype=np.intp),
                 np.array(dst, dtype=np.intp), np.array(fac), np.array(off))
                for (d, s), (src, dst, fac, off) in spec.items())
    return out or None


def _store_layout(slaves, names, system):
    """Each slave's pulled variables (connected, then recorded-only; each Real then
    Integer+Boolean, in value-reference order, contiguous in the stores) and the stores'
    owners and positions."""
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
    real_owner, int_owner, val_owner = [], [], []
    real_pos, int_pos, val_pos = {}, {}, {}
    per_slave = []
    for i, n in enumerate(names):
        variables = slaves[n].model.variables
        groups = []  # (connected, recorded-only): each Real, Integer+Boolean, other types

        def of_type(names, vtypes, store, variables=variables):  # in value-reference order
            return sorted((v for v in names if variables[v].type in vtypes
                           and _store_of(variables[v]) == store),
                          key=lambda v: (variables[v].vr, variables[v].element or (0, 0)))

        every = tuple(TRANSFERRED_TYPES)
        for group in ([v for v in pulled[i] if v in connected[i]],
                      [v for v in pulled[i] if v not in connected[i]]):
            reals = of_type(group, ("Real",), "real")
            ints = of_type(group, ("Integer",), "int") + of_type(group, ("Boolean",), "int")
            vals = of_type(group, every, "value")
            r0, i0, v0 = len(real_owner), len(int_owner), len(val_owner)
            for names_, owner, pos in ((reals, real_owner, real_pos),
                                       (ints, int_owner, int_pos),
                                       (vals, val_owner, val_pos)):
                for v in names_:
                    pos[(n, v)] = len(owner)
                    owner.append((i, v))
            groups.append((reals, r0, ints, i0, vals, v0))
        per_slave.append(groups)
    return per_slave, (real_owner, int_owner, val_owner), (real_pos, int_pos, val_pos)


def _slave_plan(i, n, slave, m, groups, system, stores, positions):
    """Slave ``i``'s (instance ``n``) input gathers and bind arguments."""
    (reals, r0, ints, i0, vals, v0), (rec_reals, q0, rec_ints, j0, rec_vals, w0) = groups
    real_store, int_store, val_store = stores
    real_pos, int_pos, val_pos = positions
    dst_vr = slave.model.variables
    ins = sorted((c for c in system.connections if c.dst == n),
                 key=lambda c, dst_vr=dst_vr: dst_vr[c.dst_var].vr)
    def into(store, types=None):
        return [c for c in ins if _store_of(dst_vr[c.dst_var]) == store
                and (types is None or c.type in types)]

    in_reals = into("real")
    in_ints = into("int", ("Integer",)) + into("int", ("Boolean",))
    in_vals = into("value")
    sp = SlavePlan(i, slave, m)
    if in_reals:
        sp.in_real_idx = np.array([real_pos[_source_key(c, real_pos)] for c in in_reals],
                                  dtype=np.intp)
        sp.in_real_buf = np.zeros(len(in_reals), dtype=np.float64)
    if in_ints:
        sp.in_int_idx = np.array([int_pos[_source_key(c, int_pos)] for c in in_ints],
                                 dtype=np.intp)
        sp.in_int_buf = np.zeros(len(in_ints), dtype=np.int32)
    if in_vals:
        sp.in_val_idx = np.array([val_pos[_source_key(c, val_pos)] for c in in_vals],
                                 dtype=np.intp)
        sp.in_val_buf = np.empty(len(in_vals), dtype=object)
    sp.bind_args = (reals, real_store[r0:r0 + len(reals)] if reals else None,
                    ints, int_store[i0:i0 + len(ints)] if ints else None,
                    [c.dst_var for c in in_reals], sp.in_real_buf,
                    [c.dst_var for c in in_ints], sp.in_int_buf,
                    rec_reals, real_store[q0:q0 + len(rec_reals)] if rec_reals else None,
                    rec_ints, int_store[j0:j0 + len(rec_ints)] if rec_ints else None)
    if vals or in_vals or rec_vals:  # views of the value store (object slices are views)
        sp.value_args = (vals, val_store[v0:v0 + len(vals)], [c.dst_var for c in in_vals],
                         sp.in_val_buf, rec_vals, val_store[w0:w0 + len(rec_vals)])
    sp.has_recorded = bool(rec_reals or rec_ints or rec_vals)
    return sp


def _source_key(c, positions):
    """The store key an input gathers from: its held slot (delayed, converted, scaled or
    between two stores) if it has one in ``positions``, else its source."""
    held = (f"{c.dst}.{c.dst_var}", "held")
    return held if held in positions else (c.src, c.src_var)


def _refreshes(system, names, order, dep_order, m):
    """The feedthrough FMUs refreshed at the end of each step (``refresh``, in dependency
    order) and, for Gauss-Seidel, before each slot (``pre``)."""
    index = {n: i for i, n in enumerate(names)}
    # feedthrough FMUs whose outputs may be stale after the step (see the module docstring)
    ft_src = {n: set() for n in names}  # n -> sources feeding its feedthrough inputs
    held = {n for n, c in getattr(system, "components", {}).items()
            if getattr(c, "signals", None) is not None}  # signals: held over each step
    for c in system.connections:
        if c.dst_var in system.feedthrough.get(c.dst, ()) and c.src not in held and \
                not getattr(c, "delay", 0):  # a delayed input holds its value over the step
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
    return refresh, pre

