"""The slave of a signals component: a time table's columns as outputs (no FMU).

Each column is an output evaluated at the communication point the slave stands at (t0
after the initialisation, t_{k+1} after its step from t_k) as fmpy evaluates an input
table (``fmpy.simulation.Input.interpolate``, called here, with ``after_event=True``): a
held column takes the value of the last row with time <= t (at a time given twice, the
second row); a linear one interpolates between the rows around t (at a time given twice,
the second row's value); before the first row and after the last one, the end values are
held. The signals components step last in every step (orchestrator.system.resolve), so
an FMU's step from t_k sees their values at t_k, as fmpy sets its inputs.
"""

from __future__ import annotations

import numpy as np

from orchestrator.cosim.slave import ERROR, OK, Slave, ok
from orchestrator.errors import SlaveError


class SignalsSlave(Slave):
    """A signals component behind the :class:`~orchestrator.cosim.slave.Slave` protocol.

    Parameters
    ----------
    name : str
        The instance name.
    model : ModelInfo
        Its outputs (:func:`orchestrator.system.signals.signals_model`).
    signals : Signals
        The times [s], each column's values and whether it is held.
    """

    def __init__(self, name: str, model, signals):
        from fmpy.simulation import Input

        self.name, self.model, self.messages = name, model, []
        self.signals = signals
        self._interpolate = Input.interpolate
        columns = list(model.variables)
        self._groups = []  # (held, column names, table: one row per column)
        numeric = [c for c in columns if signals.values[c].dtype != object]
        #: the value store's columns: exact Python values, held (looked up by row)
        self._exact = [c for c in columns if c not in numeric]
        for held in (False, True):
            names = [c for c in numeric if signals.held[c] == held]
            if names:
                self._groups.append((held, names, np.stack([signals.values[c]
                                                            for c in names])))
        self._now = {}
        self.time = self._t0 = self._stop = 0.0
        self.bind([], None, [], None, [], None, [], None)

    def _evaluate(self, t: float) -> None:
        """Every column's value at ``t`` [s] into :attr:`_now`. fmpy's interpolation
        returns the first row at the first time, whatever follows: a table of one row,
        or an event at its first time (two rows of that time), take the last row of the
        first time there, as at any other event."""
        self.time = t
        times = self.signals.time
        first = int(np.searchsorted(times, times[0], side="right")) - 1
        for held, names, table in self._groups:
            if t <= times[0] or times.size < 2:  # the value after the first time's event
                values = table[:, first]
            else:
                values, _ = self._interpolate(time=t, t=times, table=table,
                                              discrete=held, after_event=True)
            self._now.update(zip(names, np.asarray(values).tolist(), strict=True))
        if self._exact:  # held: the last row with time <= t (the first time's last row)
            row = max(first, int(np.searchsorted(times, t, side="right")) - 1)
            self._now.update((c, self.signals.values[c][row]) for c in self._exact)

    def setup_experiment(self, start, stop):
        """Evaluate the table at ``start`` [s]; ``stop`` [s] is the last grid point."""
        self._t0, self._stop = start, stop
        self._evaluate(start)

    def set_value(self, name, value):
        """A signals component has nothing to set: always raises.

        Raises
        ------
        SlaveError
            Naming the variable.
        """
        raise SlaveError(self.name, "set", ERROR, f"{name!r}: a signals component's outputs "
                                               f"come from its table and cannot be set")

    def get_value(self, name):
        """The column ``name``'s value at the current time."""
        return self._now[name]

    def bind(self, pull_real, pull_real_buf, pull_int, pull_int_buf,
             push_real, push_real_buf, push_int, push_int_buf,
             rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None):
        """Set :meth:`pull` and :meth:`pull_recorded` to copy the columns' current values
        into the buffers (a signals component has no inputs: ``push`` moves nothing).
        Parameters: as :meth:`~orchestrator.cosim.slave.Slave.bind`."""
        def reader(reals, rbuf, ints, ibuf):
            if not (reals or ints):
                return ok
            reals, ints = list(reals or ()), list(ints or ())

            def pull():
                for i, c in enumerate(reals):
                    rbuf[i] = self._now[c]
                for i, c in enumerate(ints):
                    ibuf[i] = int(self._now[c])
                return OK

            return pull

        self.push = ok
        self.pull = reader(pull_real, pull_real_buf, pull_int, pull_int_buf)
        self.pull_recorded = reader(rec_real, rec_real_buf, rec_int, rec_int_buf)

    def do_step(self, t, h, no_set_prior=1):
        """Advance to the grid point after ``t`` [s], t0 + n h (``stop`` exactly at the
        last one, as :meth:`orchestrator.cosim.plan.Plan.time`): the columns take their
        values there; always OK."""
        n = round((t + h - self._t0) / h)
        last = round((self._stop - self._t0) / h)
        self._evaluate(self._stop if n == last else self._t0 + n * h)
        return OK
