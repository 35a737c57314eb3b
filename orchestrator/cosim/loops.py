"""Algebraic loops solved at a communication point: fixed-point iteration on the loop's
inputs, with Aitken acceleration (docs/system.md, "Algebraic loops").

A loop (:func:`orchestrator.system.graph.algebraic_loops`) is a set of FMUs whose
direct-feedthrough outputs feed, through connections, inputs of each other in a cycle.
Its FMUs are taken in dependency order (the order of ``components`` within the loop);
its *tear inputs* are the inputs on its cycles whose source FMU is not before theirs.
At a communication point t the master looks for the tear inputs ``u`` with
``u = G(u)``: ``G`` takes the loop's FMUs one after the other (no step: a feedthrough
refresh), each with its inputs from the latest outputs except the tear inputs, set to
``u``, and its outputs read at once; then gathers the tear inputs from the outputs
again. Iteration::

    u_0 = the inputs gathered from the stores (the latest outputs)
    r_i = G(u_i) - u_i
    u_{i+1} = u_i + w_i r_i,   w_0 = 1,
    w_i = -w_{i-1} (r_{i-1} . (r_i - r_{i-1})) / |r_i - r_{i-1}|^2   (Aitken; "none": w_i = 1)

until ``|r_i| <= tolerance * (1 + |G(u_i)|)`` for every input, or the run fails after
``max_iterations`` with the loop's inputs and the residual named. On success the stores
hold ``G(u_i)`` and the FMUs the inputs ``u_i`` (within the tolerance of each other).
For a linear loop with one tear input, Aitken's step is the secant step: the third
evaluation of ``G`` confirms the fixed point.

``loops.method: redo-step`` (:meth:`LoopSolver.redo_step`) iterates the loop's *step*
instead, for FMUs whose outputs change only in doStep (a refresh cannot see their
feedthrough): the loop's FMUs save their state (fmi2GetFMUstate) at t_k; ``G(u)`` steps
them one after the other from t_k with the tear inputs held at ``u`` (the other inputs
gathered as in ``G`` above) and reads their outputs at t_{k+1}; between two evaluations
they are rolled back (fmi2SetFMUstate). The same iteration and test as above, from
``u_0`` = the tear inputs' sources at t_k; the step of the converged iterate is kept. So
the inputs held over step k equal their sources at t_{k+1} (an implicit coupling).
"""

from __future__ import annotations

import numpy as np

from orchestrator.cosim import where as _where
from orchestrator.cosim.failures import (
    GET_OUTPUTS,
    GET_REFRESH,
    SET_INPUTS,
    SET_REFRESH,
    check_status,
)
from orchestrator.errors import Failure, RunFailedError

#: Failure.call and .status of a loop that did not converge
LOOP_CALL, NOT_CONVERGED = "algebraic loop", "not converged"


class LoopSolver:
    """One algebraic loop of a plan.

    Parameters
    ----------
    p : Plan
        The plan (its slave plans bound by :func:`orchestrator.cosim.plan.plan`).
    members : list of int
        The loop's slave indices, in dependency order.
    inputs : list of (int, str, int)
        The loop's inputs (slave index, input name, the source's slave index), each a
        Real input of a member; those whose source is not before it in ``members`` are
        the tear inputs, iterated.
    tolerance : float
        The convergence test's tolerance (relative to ``1 + |value|``).
    max_iterations : int
        Iterations of ``G`` before the run fails.
    acceleration : str
        ``"aitken"`` or ``"none"``.
    """

    def __init__(self, p, members, inputs, tolerance, max_iterations, acceleration,
                 method="refresh"):
        self.members = [p.slave_plans[i] for i in members]
        self.tolerance, self.max_iterations = float(tolerance), int(max_iterations)
        self.aitken = acceleration == "aitken"
        self.redo = method == "redo-step"  # iterate the step (redo_step), not a refresh
        #: per member: (its positions in its in_real_buf, their slice of the vector u)
        self._where = []
        src, self.names = [], []  # u's entries: their sources' store indices, their names
        rank = {i: r for r, i in enumerate(members)}
        for sp in self.members:
            names = list(sp.bind_args[4])  # the Real inputs, in in_real_buf order
            mine = [v for i, v, src_i in inputs
                    if i == sp.index and rank[src_i] >= rank[sp.index]]
            pos = [names.index(v) for v in mine]
            self._where.append((np.array(pos, dtype=np.intp),
                                slice(len(src), len(src) + len(pos))))
            src += [int(sp.in_real_idx[q]) for q in pos]
            self.names += [f"{p.names[sp.index]}.{v}" for v in mine]
        self._src = np.array(src, dtype=np.intp)
        self.solves = self.iterations = self.most = 0

    def _gather(self, p, sp, pos, part, u) -> None:
        """``sp``'s inputs from the stores, its tear inputs from ``u``."""
        p.gather(sp)
        if sp.in_real_idx is not None:
            sp.in_real_buf[pos] = u[part]

    def _apply(self, p, u, t: float) -> np.ndarray:
        """``G(u)``: the loop's FMUs one after the other, each with its inputs from the
        stores (so from the FMUs before it in this pass) but the tear inputs, set to
        ``u``, and its outputs read at once; the tear inputs gathered again."""
        if p.conversions is not None:
            p.convert()
        for sp, (pos, part) in zip(self.members, self._where, strict=True):
            self._gather(p, sp, pos, part, u)
            check_status(p, sp.index, SET_REFRESH, sp.slave.push(), t)
            check_status(p, sp.index, GET_REFRESH, sp.slave.pull(), t)
        return p.real_store[self._src]

    def _stepped(self, p, u, t: float, k: int, step) -> np.ndarray:
        """``G(u)`` of ``redo-step``: the loop's FMUs stepped from ``t`` = t_k one after the
        other (``step(p, sp, t, k)``, :func:`orchestrator.cosim.loop.step`), each with its
        tear inputs held at ``u``, and their outputs at t_{k+1} read."""
        t1 = p.time(k + 1)
        if p.conversions is not None:
            p.convert()
        for sp, (pos, part) in zip(self.members, self._where, strict=True):
            self._gather(p, sp, pos, part, u)
            _where.mark(sp.index, _where.CODE_OF[SET_INPUTS], t)
            check_status(p, sp.index, SET_INPUTS, sp.slave.push(), t)
            step(p, sp, t, k)
            _where.mark(sp.index, _where.CODE_OF[GET_OUTPUTS], t1)
            check_status(p, sp.index, GET_OUTPUTS, sp.slave.pull(), t1)
        return p.real_store[self._src]

    def redo_step(self, p, k: int, step) -> int:
        """Step k of the loop's FMUs, redone until the loop converges (``redo-step``, see
        the module docstring); afterwards they are at t_{k+1} with the converged inputs and
        their outputs are in the stores.

        Parameters
        ----------
        p : Plan
            The plan, initialised.
        k : int
            The step index (from t_k = ``p.time(k)`` [s] to t_{k+1}).
        step : callable
            ``step(p, sp, t, k)``: one FMU's doStep (:func:`orchestrator.cosim.loop.step`).

        Returns
        -------
        int
            The iterations (steps of the loop) it took.

        Raises
        ------
        RunFailedError
            As :meth:`solve`, at t_k.
        """
        t = p.time(k)
        states = [sp.slave.get_state() for sp in self.members]

        def evaluate(u, it):  # rolled back before every evaluation but the first
            if it > 1:
                for sp, st in zip(self.members, states, strict=True):
                    sp.slave.set_state(st)
            return self._stepped(p, u, t, k, step)

        try:
            return self._iterate(p, evaluate, t)
        finally:
            for sp, st in zip(self.members, states, strict=True):
                sp.slave.free_state(st)

    def _iterate(self, p, evaluate, t: float) -> int:
        """The fixed-point iteration of the module docstring from the tear inputs'
        sources, ``G(u)`` being ``evaluate(u, it)`` (``it`` = 1, 2, ...): the iterations it
        took, or :class:`RunFailedError` at ``t`` [s] after ``max_iterations``."""
        u = p.real_store[self._src]
        w, r_prev = 1.0, None
        for it in range(1, self.max_iterations + 1):
            g = evaluate(u, it)
            r = g - u
            if not np.all(np.isfinite(r)):
                break
            if np.all(np.abs(r) <= self.tolerance * (1.0 + np.abs(g))):
                self.solves += 1
                self.iterations += it
                self.most = max(self.most, it)
                return it
            if self.aitken and r_prev is not None:  # Aitken's relaxation weight
                dr = r - r_prev
                den = float(dr @ dr)
                if den > 0.0:
                    w = -w * float(r_prev @ dr) / den
            u, r_prev = u + w * r, r
        worst = int(np.argmax(np.abs(r))) if np.all(np.isfinite(r)) else 0
        raise RunFailedError(Failure(
            "master", LOOP_CALL, t, NOT_CONVERGED,
            f"the loop of {', '.join(self.names)} did not converge in {it} iterations: "
            f"residual max |G(u) - u| = {float(np.max(np.abs(r))):.3g} at {self.names[worst]} "
            f"(tolerance {self.tolerance:g} x (1 + |u|); loops.tolerance, "
            f"loops.max_iterations)"))

    def solve(self, p, t: float) -> int:
        """Solve the loop at ``t`` [s] (see the module docstring).

        Parameters
        ----------
        p : Plan
            The plan, initialised.
        t : float
            The communication point [s] (reported on failure).

        Returns
        -------
        int
            The iterations it took.

        Raises
        ------
        RunFailedError
            Not converged after ``max_iterations`` (instance "master", call
            :data:`LOOP_CALL`, the loop's inputs and the residual), or a call failed.
        """
        return self._iterate(p, lambda u, _it: self._apply(p, u, t), t)

    def stats(self) -> dict:
        """The metadata entry of this loop: its method, its inputs, the solves, the
        iterations in all and the most of one solve."""
        return {"method": "redo-step" if self.redo else "refresh",
                "inputs": list(self.names), "solves": self.solves,
                "iterations": self.iterations, "max_iterations_used": self.most}


def loop_solvers(p, system) -> dict:
    """The solvers of the algebraic loops of ``system`` on the plan ``p``.

    Parameters
    ----------
    p : Plan
        Its slave plans made.
    system : ResolvedSystem
        Its ``loops`` (none: an empty dict) and ``config.loops`` settings.

    Returns
    -------
    dict of int to LoopSolver
        Slave index -> the solver of its loop (one solver per loop, shared by its FMUs).
    """
    loops = getattr(system, "loops", None) or []
    if not loops:
        return {}
    cfg = system.config.loops
    index = {n: i for i, n in enumerate(p.names)}
    out = {}
    for insts, variables in loops:
        members = [i for i in p.dep_order if p.names[i] in insts]
        on = set(variables)
        inputs = [(index[c.dst], c.dst_var, index[c.src]) for c in system.connections
                  if f"{c.dst}.{c.dst_var}" in on and f"{c.src}.{c.src_var}" in on]
        solver = LoopSolver(p, members, sorted(inputs), cfg.tolerance, cfg.max_iterations,
                            cfg.acceleration, cfg.method)
        for i in members:
            out[i] = solver
    return out
