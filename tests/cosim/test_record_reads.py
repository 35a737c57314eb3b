"""Recorded-only outputs (recorded, connected to nothing) are read on recorded steps only.

A mock source counts every read of its outputs and notes the slave's time at each read.
The expected read times and recorded values are written from the documented semantics
(orchestrator/cosim/loop.py, docs/system.md): a connected output is read after every step
its FMU takes; a recorded-only output once per recorded row, at the end of the FMU's last
step before that row (so the row holds the value it held before the change: the value at
the FMU's latest step, t_P with P = floor(R / m) m for the row at step R).
"""

import math

import numpy as np
import pytest

from orchestrator import load_system, run_system
from orchestrator.cosim.mock import MockSlave
from tests import mocks

T0, H, N = 0.0, 0.1, 12


def _counted(name):
    def get(self):
        self.reads.append((name, round(self.time / H)))  # the step count of the read
        return self.__dict__["_" + name]

    def put(self, value):
        self.__dict__["_" + name] = value

    return property(get, put)


class Probe(MockSlave):
    """y = t (connected), z = 3 t and c = steps done (recorded only); z is NaN from
    ``nan_from`` on, y too if ``nan_y``. Every read of y, z, c is logged in ``reads``."""

    VARIABLES = (("y", "Real", "output", 0.0), ("z", "Real", "output", 0.0),
                 ("c", "Integer", "output", 0))
    y, z, c = _counted("y"), _counted("z"), _counted("c")

    def __init__(self, name, nan_from=math.inf, nan_y=False):
        self.reads = []
        self.time = T0
        super().__init__(name)
        self.nan_from, self.nan_y = nan_from, nan_y

    def step(self, t, h):
        bad = t + h >= self.nan_from - 1e-12
        self.y = math.nan if bad and self.nan_y else t + h
        self.z = math.nan if bad else 3 * (t + h)
        self.c = round((t + h) / H)


def run(algorithm, every, m=1, order=None, probe=None, chain=False):
    probe = probe or Probe("probe")
    comps = {"probe": probe, "delay": mocks.Delay("delay")}
    conns = ["probe.y -> delay.u"]
    if chain:  # a feedthrough FMU before its source: the general Gauss-Seidel loop
        comps = {"gain": mocks.Gain("gain"), **comps}
        conns = ["probe.y -> gain.u", "gain.y -> delay.u"]
    cfg = {
        "components": {n: {"fmu": "mock", **({"step_multiple": m} if n == "probe" else {})}
                       for n in comps},
        "connections": conns,
        "simulation": {"start": T0, "stop": N * H, "step": H, "algorithm": algorithm,
                       **({"order": order} if order else {})},
        "record": {"variables": ["probe.y", "probe.z", "probe.c", "delay.y"],
                   "interval": every * H},
    }
    system = load_system(cfg, models={n: s.model for n, s in comps.items()})
    assert system.record_every == every
    return probe, run_system(system, slaves=comps)


def loop_reads(probe, var):
    """Step counts q (time t_q) of the reads of ``var`` after initialisation."""
    return [q for v, q in probe.reads if v == var and q > 0]


CASES = [  # algorithm, record every, step_multiple of the probe, order, chain
    ("gauss-seidel", 1, 1, None, False),
    ("gauss-seidel", 3, 1, None, False),
    ("gauss-seidel", 4, 1, ["delay", "probe"], False),
    ("jacobi", 3, 1, None, False),
    ("jacobi-libcosim", 4, 1, None, False),
    ("gauss-seidel", 3, 2, None, False),
    ("jacobi", 4, 3, None, False),
    ("gauss-seidel", 6, 4, None, False),
    ("gauss-seidel", 3, 1, ["gain", "probe", "delay"], True),
]


@pytest.mark.parametrize("algorithm, every, m, order, chain", CASES)
def test_recorded_only_read_once_per_row(algorithm, every, m, order, chain):
    probe, res = run(algorithm, every, m, order, chain=chain)
    assert res.ok, res.message
    steps = range(m, N + 1, m)  # the probe's steps end at t_q, q = m, 2m, ...
    rows = list(range(0, N + 1, every))  # recorded steps R
    last = [R // m * m for R in rows[1:]]  # the probe's latest step at row R
    # connected: read once after each of the probe's steps
    assert loop_reads(probe, "y") == list(steps)
    # recorded-only: once per distinct latest step of a row (= once per row when m = 1)
    assert loop_reads(probe, "z") == sorted(set(last))
    assert loop_reads(probe, "c") == sorted(set(last))
    if m == 1:
        assert len(loop_reads(probe, "z")) == len(rows) - 1 == N // every
    df = res.dataframe
    np.testing.assert_allclose(df["time"], np.array(rows) * H, rtol=0, atol=1e-12)
    held = np.array([0] + last)  # values held since the probe's latest step
    np.testing.assert_allclose(df["probe.y"], held * H, rtol=0, atol=1e-12)
    np.testing.assert_allclose(df["probe.z"], 3 * held * H, rtol=0, atol=1e-12)
    assert df["probe.c"].tolist() == held.tolist()


NAN_CASES = [  # variable turning NaN, from t, record every, failure time, rows kept
    ("z", 0.5, 4, 0.8, [0.0, 0.4]),  # recorded-only: found at the next recorded step
    ("z", 0.8, 4, 0.8, [0.0, 0.4]),  # ... which may be the step itself
    ("z", 0.1, 3, 0.3, [0.0]),
    ("z", 0.5, 1, 0.5, [0.0, 0.1, 0.2, 0.3, 0.4]),
    ("y", 0.5, 4, 0.5, [0.0, 0.4]),  # connected: found at the step itself
]


@pytest.mark.parametrize("var, nan_from, every, t_fail, times", NAN_CASES)
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_nan_in_recorded_only_output(var, nan_from, every, t_fail, times, algorithm):
    probe = Probe("probe", nan_from=nan_from, nan_y=var == "y")
    _, res = run(algorithm, every, probe=probe)
    assert not res.ok and res.status == "failed"
    fail = res.failure
    assert (fail.instance, fail.call, fail.status) == ("probe", "NaN check",
                                                       "non-finite output")
    assert fail.message.startswith(f"{var} = nan")
    assert math.isclose(fail.time, t_fail, abs_tol=1e-12)
    df = res.dataframe
    assert df["time"].tolist() == pytest.approx(times)
    assert np.isfinite(df[["probe.y", "probe.z", "delay.y"]].to_numpy()).all()
