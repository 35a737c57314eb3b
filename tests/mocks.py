"""Mock slaves (plain Python behind orchestrator.cosim.slave.Slave) with known closed forms."""

import math

from orchestrator import load_system, run_system
from orchestrator.cosim.mock import MockSlave
from orchestrator.cosim.slave import DISCARD, ERROR


class Ramp(MockSlave):
    """y(t) = t: a source whose value tells which time it belongs to."""

    VARIABLES = (("y", "Real", "output", 0.0),)

    def initialise(self):
        self.y = self.time

    def step(self, t, h):
        self.y = t + h


class Delay(MockSlave):
    """y(t_{k+1}) = u held over the step (no feedthrough)."""

    VARIABLES = (("u", "Real", "input", 0.0), ("y", "Real", "output", -1.0))

    def step(self, t, h):
        self.y = self.u


class Gain(MockSlave):
    """y = k u, direct feedthrough (recomputed whenever it is read)."""

    VARIABLES = (("k", "Real", "parameter", 2.0), ("u", "Real", "input", 0.0),
                 ("y", "Real", "output", 0.0))
    DEPENDENCIES = {"y": ("u",)}

    def compute(self):
        self.y = self.k * self.u

    def step(self, t, h):
        pass


class Euler(MockSlave):
    """x(t_{k+1}) = x(t_k) + h u (explicit Euler of x' = u); y = x."""

    VARIABLES = (("x0", "Real", "parameter", 0.0), ("u", "Real", "input", 0.0),
                 ("y", "Real", "output", 0.0))

    def initialise(self):
        self.y = self.x0

    def step(self, t, h):
        self.y = self.y + h * self.u


class Counter(MockSlave):
    """Integer output n = number of steps done; a Boolean output 'odd'."""

    VARIABLES = (("n", "Integer", "output", 0), ("odd", "Boolean", "output", False))

    def step(self, t, h):
        self.n += 1
        self.odd = bool(self.n % 2)


class IntSink(MockSlave):
    """Copies its Integer/Boolean inputs to outputs at each step."""

    VARIABLES = (("i", "Integer", "input", 0), ("b", "Boolean", "input", False),
                 ("i_seen", "Integer", "output", -1), ("b_seen", "Boolean", "output", False))

    def step(self, t, h):
        self.i_seen, self.b_seen = self.i, self.b


class Faulty(MockSlave):
    """Ramp that fails at the step starting at ``fail_at`` in the way ``mode`` says."""

    VARIABLES = (("y", "Real", "output", 0.0),)

    def __init__(self, name, mode, fail_at):
        super().__init__(name)
        self.mode, self.fail_at = mode, fail_at

    def step(self, t, h):
        if t >= self.fail_at - 1e-12:
            if self.mode == "discard":
                self.messages.append((ERROR, "logStatusError", f"out of domain at t={t:g}"))
                return DISCARD
            if self.mode == "raise":
                raise ZeroDivisionError(f"boom at t={t:g}")
            self.y = math.nan
            return None
        self.y = t + h
        return None


class Affine(MockSlave):
    """y = k u + c (1 + t), direct feedthrough (t the slave's time); two of them wired in a
    cycle are a linear algebraic loop with the fixed point of :func:`affine_loop`."""

    VARIABLES = (("k", "Real", "parameter", 0.5), ("c", "Real", "parameter", 1.0),
                 ("u", "Real", "input", 0.0), ("y", "Real", "output", 0.0))
    DEPENDENCIES = {"y": ("u",)}

    def compute(self):
        self.y = self.k * self.u + self.c * (1.0 + self.time)

    def step(self, t, h):
        pass


class SteppedAffine(MockSlave):
    """y = k u + c (1 + t) computed in doStep only (as a pythonfmu slave computes its
    outputs), with u the input held over the step and t its end: a refresh cannot see the
    feedthrough; it saves and restores its state, so ``loops.method: redo-step`` can."""

    VARIABLES = Affine.VARIABLES
    DEPENDENCIES = Affine.DEPENDENCIES
    CAN_GET_SET_STATE = True

    def step(self, t, h):
        self.y = self.k * self.u + self.c * (1.0 + t + h)


def affine_loop(ka, ca, kb, cb, t):
    """The fixed point of a.y = ka b.y + ca (1 + t), b.y = kb a.y + cb (1 + t)."""
    ya = (ka * cb + ca) * (1.0 + t) / (1.0 - ka * kb)
    return ya, kb * ya + cb * (1.0 + t)


class Stopper(MockSlave):
    """Ramp y = t that asks to end the run (FMI 2.0 style: Discard, then the terminated
    flag) in the step starting at ``stop_at``, having computed up to ``t + part * h``;
    ``error``: it also logs an error-level message (a rejected step, not a request)."""

    VARIABLES = (("y", "Real", "output", 0.0),)

    def __init__(self, name, stop_at, part=1.0, error=False):
        super().__init__(name)
        self.stop_at, self.part, self.error, self._asked = stop_at, part, error, None

    def step(self, t, h):
        self.y = t + self.part * h
        if t >= self.stop_at - 1e-12:
            self._asked = t + self.part * h
            if self.error:
                self.messages.append((ERROR, "logStatusError", f"rejected at t={t:g}"))
            return DISCARD
        self.y = t + h
        return None

    def end_requested(self, t, h):
        return self._asked


def run(components: dict, connections, algorithm="gauss-seidel", order=None, stop=1.0,
        step=0.1, start=0.0, record=None, interval=None, multiples=None, **extra):
    """Run mock slaves ``components`` (name -> MockSlave) wired by ``connections``."""
    multiples = multiples or {}
    cfg = {
        "components": {n: {"fmu": "mock", **({"step_multiple": multiples[n]}
                                             if n in multiples else {})}
                       for n in components},
        "connections": list(connections),
        "simulation": {"start": start, "stop": stop, "step": step, "algorithm": algorithm,
                       **({"order": order} if order else {})},
        "record": {**({"variables": record} if record else {}),
                   **({"interval": interval} if interval else {})},
        **extra,
    }
    system = load_system(cfg, models={n: s.model for n, s in components.items()})
    result = run_system(system, slaves=components)
    return system, result
