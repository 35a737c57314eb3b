"""A do-nothing pythonfmu FMU (benchmarks/bench_master.py: the accessor floor)."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class NullSlave(Fmi2Slave):
    """After its initialisation its fmi2GetReal/fmi2SetReal cost only pythonfmu's C++
    dispatch and a trivial Python method (any value reference is accepted: get_real
    returns zeros, set_real ignores its values). benchmarks/bench_master.py uses it to
    measure the floor of the accessor time of a pythonfmu FMU. ``work`` (a parameter,
    default 0): the number of sine evaluations of each doStep, so that the steps between
    the calls can be made to take about as long as real ones (the floor then includes
    what they do to the caches)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.work = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("work", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self._table = {f"k{i}": float(i) for i in range(40)}

    def exit_initialization_mode(self):
        # from here on (parameters set by pythonfmu's own set_real) the accessors do nothing
        self.get_real = self._zeros
        self.set_real = self._ignore

    def _zeros(self, vrs):
        return [0.0] * len(vrs)

    def _ignore(self, vrs, values):
        pass

    def do_step(self, current_time, step_size):
        table, acc = self._table, 0.0
        for i in range(int(self.work)):
            acc += math.sin(table[f"k{i % 40}"] * current_time)
        self.y = acc
        return True
