"""A do-nothing pythonfmu FMU (benchmarks/bench_master.py: the accessor floor)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class NullSlave(Fmi2Slave):
    """Does nothing: its fmi2GetReal/fmi2SetReal cost only pythonfmu's C++ dispatch and
    a trivial Python method (any value reference is accepted: get_real returns zeros,
    set_real ignores its values). benchmarks/bench_master.py uses it to measure the
    floor of the accessor time of a pythonfmu FMU."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def get_real(self, vrs):
        return [0.0] * len(vrs)

    def set_real(self, vrs, values):
        pass

    def do_step(self, t, h):
        return True
