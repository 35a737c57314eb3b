"""A plain-Python slave for tests of the master's algorithm (no FMU involved)."""

from __future__ import annotations

from orchestrator.cosim.slave import ERROR, OK, Slave, ok
from orchestrator.errors import SlaveError
from orchestrator.system.modelinfo import ModelInfo, Variable


class MockSlave(Slave):
    """A plain-Python slave behind the :class:`~orchestrator.cosim.slave.Slave` protocol
    (libcosim's mock_slave idea).

    Subclasses declare ``VARIABLES`` as ``(name, type, causality, start)`` tuples and
    ``DEPENDENCIES`` (output -> inputs it depends on directly) and implement
    ``step(t, h)`` on the attributes named like the variables; ``compute()`` may
    recompute outputs with direct feedthrough from the inputs (called on every pull).

    Parameters
    ----------
    name : str
        The instance name.
    **values
        Attributes set after the variables' start values (e.g. a parameter).
    """

    VARIABLES: tuple = ()
    DEPENDENCIES: dict = {}
    MODEL_NAME = "Mock"
    #: whether it saves and restores its state (:meth:`get_state`, the variables and time)
    CAN_GET_SET_STATE = False

    def __init__(self, name: str, **values):
        self.name = name
        self.messages = []
        variables = {}
        for vr, (vname, vtype, causality, start) in enumerate(self.VARIABLES):
            variability = {"parameter": "fixed"}.get(causality,
                                                      "discrete" if vtype != "Real" else
                                                      "continuous")
            variables[vname] = Variable(vname, vr, vtype, causality, variability, None, start)
            setattr(self, vname, start)
        deps = {n: tuple(self.DEPENDENCIES.get(n, ())) for n, v in variables.items()
                if v.causality == "output"}
        self.model = ModelInfo(self.MODEL_NAME, f"mock-{type(self).__name__}", "mock", "2.0",
                               variables, deps,
                               capabilities={"canGetAndSetFMUstate": self.CAN_GET_SET_STATE})
        for k, val in values.items():
            setattr(self, k, val)
        self.calls = []
        self.bind([], None, [], None, [], None, [], None)

    def instantiate(self):
        self.calls.append("instantiate")

    def setup_experiment(self, start, stop):
        """Record the call and set ``time`` to ``start``.

        Parameters
        ----------
        start, stop : float
            Start and stop time [s].
        """
        self.calls.append(("setup_experiment", start, stop))
        self.time = start

    def enter_initialization_mode(self):
        self.calls.append("enter_initialization_mode")

    def exit_initialization_mode(self):
        self.calls.append("exit_initialization_mode")
        self.initialise()

    def initialise(self):
        """Hook run at exit_initialization_mode."""

    def set_value(self, name, value):
        """Set the attribute ``name``.

        Parameters
        ----------
        name : str
            A variable of ``VARIABLES``.
        value : float, int, bool or str
            Its new value, stored as given.

        Raises
        ------
        SlaveError
            No variable ``name``.
        """
        if name not in self.model.variables:
            raise SlaveError(self.name, "set", ERROR, f"no variable {name!r}")
        setattr(self, name, value)

    def get_value(self, name):
        """The attribute ``name``, after :meth:`compute`.

        Parameters
        ----------
        name : str
            The attribute's name (not checked against ``VARIABLES``).

        Returns
        -------
        object
            Its value.

        Raises
        ------
        AttributeError
            No attribute ``name``.
        """
        self.compute()
        return getattr(self, name)

    @property
    def can_get_set_state(self) -> bool:
        """:data:`CAN_GET_SET_STATE`."""
        return self.CAN_GET_SET_STATE

    def get_state(self) -> dict:
        """The values of every variable and ``time`` (a new dict; as FMUState.get_state).

        Raises
        ------
        SlaveError
            The class does not declare :data:`CAN_GET_SET_STATE`.
        """
        if not self.CAN_GET_SET_STATE:
            raise SlaveError(self.name, "get the FMU state", ERROR, "no canGetAndSetFMUstate")
        self.calls.append("get_state")
        return {n: getattr(self, n) for n in (*self.model.variables, "time")
                if hasattr(self, n)}

    def set_state(self, state: dict) -> None:
        """Restore a state of :meth:`get_state` (any number of times)."""
        self.calls.append("set_state")
        for n, v in state.items():
            setattr(self, n, v)

    def free_state(self, state) -> None:
        """Release a state of :meth:`get_state` (nothing to release)."""
        self.calls.append("free_state")

    def terminate(self):
        self.calls.append("terminate")

    def free(self):
        self.calls.append("free")

    def compute(self):
        """Recompute direct-feedthrough outputs from the current inputs (default: none)."""

    def step(self, t, h):  # pragma: no cover - always overridden
        """Advance the attributes from ``t`` [s] by ``h`` [s]; return None (OK) or a
        status. An exception becomes an ERROR status in :meth:`do_step`."""
        raise NotImplementedError

    def bind(self, pull_real, pull_real_buf, pull_int, pull_int_buf,
             push_real, push_real_buf, push_int, push_int_buf,
             rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None):
        """Set :meth:`push`, :meth:`pull` and :meth:`pull_recorded` to copy the named
        attributes from / into the buffers (``pull`` and ``pull_recorded`` call
        :meth:`compute` first). Parameters: as
        :meth:`~orchestrator.cosim.slave.Slave.bind`."""
        def pairs(reals, rbuf, ints, ibuf):
            names = list(reals or ()) + list(ints or ())
            bufs = [(rbuf, i) for i in range(len(reals or ()))] + \
                   [(ibuf, i) for i in range(len(ints or ()))]
            return names, bufs

        pull, pull_bufs = pairs(pull_real, pull_real_buf, pull_int, pull_int_buf)
        rec, rec_bufs = pairs(rec_real, rec_real_buf, rec_int, rec_int_buf)
        push, push_bufs = pairs(push_real, push_real_buf, push_int, push_int_buf)

        def reader(names, bufs):
            def do_pull():
                self.compute()
                for n, (buf, i) in zip(names, bufs, strict=True):
                    buf[i] = getattr(self, n)
                return OK

            return do_pull

        def do_push():
            for n, (buf, i) in zip(push, push_bufs, strict=True):
                setattr(self, n, buf[i].item())
            return OK

        self.pull, self.push = reader(pull, pull_bufs), do_push
        self.pull_recorded = reader(rec, rec_bufs) if rec else ok

    def do_step(self, t, h, no_set_prior=1):
        """Run :meth:`step`; on success set ``time`` to ``t + h``.

        Parameters
        ----------
        t, h : float
            Communication point and step size [s].
        no_set_prior : int
            Ignored.

        Returns
        -------
        int
            OK, the status :meth:`step` returned, or ERROR if it raised (the exception
            is kept in :attr:`messages`, not raised).
        """
        try:
            status = self.step(t, h)
        except Exception as exc:  # like pythonfmu: an exception is reported, not raised
            self.messages.append((ERROR, "logStatusError", f"{type(exc).__name__}: {exc}"))
            return ERROR
        self.time = t + h
        return OK if status is None else int(status)

