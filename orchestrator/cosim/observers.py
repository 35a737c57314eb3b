"""Observers of the stepping loop (libcosim's ``include/cosim/observer/observer.hpp``).

An observer is attached to the plan before the initialisation (``attach(p)``), then
observes the stores at step count 0 (t0) and after every step whose count ``n`` is a
multiple of its ``every`` (``observe(n)``: the stores hold the values at t_n). The
recorded-only outputs are read on the steps some observer observes (and, for an FMU
with a step multiple m, at the end of its own step if an observed count falls before
its next one), so an observer sees every output the plan reads.

:class:`Recorder` keeps rows of the recorded variables and gives the DataFrame;
:class:`StepRecorder` keeps rows of a few variables at EVERY communication step, whatever
the record interval (the experiment's metrics are computed from it: the record interval
decides only what is stored). The compiled loop records natively into the buffers of one
Recorder and one StepRecorder; with any other observer the run uses the reference loop
(:func:`orchestrator.cosim.loop.run_loop`).
"""

from __future__ import annotations

import numpy as np

from orchestrator.system.modelinfo import VALUE_TYPES

#: the dtype of a recorded column of the value store, by type (an array element of the
#: core types included: Real float64, Integer int32, Boolean bool)
COLUMN_DTYPES = {**VALUE_TYPES, "Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


class Observer:
    """The protocol of an observer of the loop (a no-op one)."""

    #: observes after the steps whose count is a multiple of this
    every: int = 1

    def attach(self, p) -> None:
        """Called once, before the initialisation.

        Parameters
        ----------
        p : Plan
            The :class:`~orchestrator.cosim.plan.Plan` (its stores allocated, not yet
            filled).
        """

    def observe(self, n: int) -> None:
        """Called when the stores hold the values at step count ``n``.

        Parameters
        ----------
        n : int
            The step count: 0 (t0), then the multiples of :attr:`every`; t_n = t0 + n h.
        """


class Recorder(Observer):
    """Rows of the recorded variables, every ``every``-th step count (and the first).

    Parameters
    ----------
    record : list of (str, str)
        The recorded ``(instance, variable)`` pairs, in the order of the columns.
    every : int
        Record every this many steps (``record_every``).

    Attributes
    ----------
    real, int, value : numpy.ndarray
        The rows (float64, int32, object: the value store's Python values), allocated at
        :meth:`attach`: one per recorded grid point, ``rows`` of them filled.
    """

    def __init__(self, record, every: int = 1):
        self.record = [tuple(r) for r in record]
        self.every = int(every)
        self.rows = 0
        self.real = self.int = self.value = None
        #: a :class:`~orchestrator.cosim.childrows.RowBuffer` to record into (a supervised
        #: child's rows, shared with its parent), or None: arrays of its own
        self.buffer = None

    @classmethod
    def of(cls, system) -> Recorder:
        """The recorder of a resolved system.

        Parameters
        ----------
        system : ResolvedSystem
            Gives ``record`` and ``record_every``.

        Returns
        -------
        Recorder
        """
        return cls(system.record, system.record_every)

    def attach(self, p) -> None:
        """Resolve the recorded variables' store indices and allocate the rows (one per
        recorded grid point). Parameters: as :meth:`Observer.attach`."""
        self.p = p
        real = [p.real_index[r] for r in self.record if r in p.real_index]
        ints = [p.int_index[r] for r in self.record if r in p.int_index]
        self.real_idx = np.array(real, dtype=np.intp)
        self.int_idx = np.array(ints, dtype=np.intp)
        self.real_names = [f"{i}.{v}" for i, v in self.record if (i, v) in p.real_index]
        self.int_names = [f"{i}.{v}" for i, v in self.record if (i, v) in p.int_index]
        index = getattr(p, "value_index", {})
        self.value_idx = np.array([index[r] for r in self.record if r in index],
                                  dtype=np.intp)
        self.value_names = [f"{i}.{v}" for i, v in self.record if (i, v) in index]
        n_rows = p.n_steps // self.every + 1
        buf = self.buffer
        if buf is not None and not self.value_idx.size and buf.n_rows == n_rows \
                and buf.n_cols >= len(real) + len(ints):
            self.real, self.int = buf.blocks(len(real), len(ints))
            self.real.fill(np.nan)
            self.int.fill(0)
        else:
            self.real = np.full((n_rows, len(real)), np.nan)
            self.int = np.zeros((n_rows, len(ints)), dtype=np.int32)
        self.value = np.empty((n_rows, len(self.value_idx)), dtype=object)
        self.rows = 0

    def observe(self, n: int) -> None:
        """Copy the recorded values of the stores into the next row (``n`` is not used:
        the rows follow the calls). Parameters: as :meth:`Observer.observe`."""
        np.take(self.p.real_store, self.real_idx, out=self.real[self.rows])
        if self.int_idx.size:
            np.take(self.p.int_store, self.int_idx, out=self.int[self.rows])
        if self.value_idx.size:
            self.value[self.rows] = self.p.value_store[self.value_idx]
        self.rows += 1

    def times(self) -> np.ndarray:
        """The recorded time grid [s]: t_n = t0 + n h at n = j * every (the same
        floating-point expression as the times passed to fmi2DoStep), the last point
        exactly ``stop``."""
        p = self.p
        n_rows = p.n_steps // self.every + 1
        t = p.t0 + (np.arange(n_rows, dtype=np.int64) * self.every).astype(np.float64) * p.h
        t[-1] = p.stop
        return t

    def columns(self, start: int = 0) -> dict[str, np.ndarray]:
        """The rows recorded so far (from row ``start`` on), by column: ``time`` [s] and
        one ``instance.variable`` array per recorded variable, in ``record`` order
        (Integer columns int32, Boolean ones bool, the value store's types of their
        :data:`~orchestrator.system.modelinfo.VALUE_TYPES` dtype: float32, int8 ...
        uint64, Enumeration int64, String ``str`` and Binary ``bytes`` objects).
        Precondition: attached."""
        n = self.rows
        columns = {"time": self.times()[start:n]}
        real_col = {name: j for j, name in enumerate(self.real_names)}
        int_col = {name: j for j, name in enumerate(self.int_names)}
        value_col = {name: j for j, name in enumerate(self.value_names)}
        for inst, var in self.record:
            key = f"{inst}.{var}"
            if key in value_col:
                vtype = self.p.slaves[self.p.names.index(inst)].model.variables[var].type
                cells = self.value[start:n, value_col[key]]
                dtype = COLUMN_DTYPES[vtype]
                columns[key] = np.array(cells.tolist(), dtype=dtype) \
                    if dtype is not object else cells.copy()
            elif key in real_col:
                columns[key] = self.real[start:n, real_col[key]].copy()
            elif key in int_col:
                values = self.int[start:n, int_col[key]].copy()
                vtype = self.p.slaves[self.p.names.index(inst)].model.variables[var].type
                columns[key] = values.astype(bool) if vtype == "Boolean" else values
        return columns

    def to_dataframe(self):
        """:meth:`columns` as a pandas.DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns())


class StepRecorder(Recorder):
    """Rows of a few variables at every communication step (``every`` = 1), t0 included.

    The variables of the experiment's metrics (:mod:`orchestrator.results.metrics`), so
    that the metrics see every step whatever the record interval. Those not in the plan's
    stores (neither connected nor recorded) are left out, as a Recorder does.

    Parameters
    ----------
    record : list of (str, str)
        The ``(instance, variable)`` pairs, in the order of the columns.
    """

    def __init__(self, record):
        super().__init__(record, every=1)

    @classmethod
    def of_names(cls, names) -> StepRecorder:
        """The step recorder of ``instance.variable`` names (split at the first dot).

        Parameters
        ----------
        names : iterable of str
            E.g. ``["robot.v", "robot.omega"]``; duplicates are kept once.

        Returns
        -------
        StepRecorder
        """
        pairs = [tuple(n.split(".", 1)) for n in dict.fromkeys(names) if "." in n]
        return cls(pairs)
