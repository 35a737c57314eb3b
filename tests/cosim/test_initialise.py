"""The FMI initialisation (orchestrator/cosim/initialise.py): the order of the set-up
calls over the instances, gyrobot's initialisation to a fixed point against libcosim's,
and a failed set-up call. Checked by hand on mock slaves: ``src`` (explicit Euler, output
y = x0 = 3 from exitInitializationMode on, 0 before) feeding ``gain`` (y = 2 u, direct
feedthrough)."""

import math

import pytest

from orchestrator.cosim.slave import ERROR
from orchestrator.errors import SlaveError
from tests import mocks
from tests.mocks import run

SET_UP = ("instantiate", "setup_experiment", "enter_initialization_mode",
          "exit_initialization_mode")


def _logged(cls, log):
    """``cls`` with every set-up call noted in ``log`` as (call, instance)."""

    def note(call):
        def method(self, *args):
            log.append((call, self.name))
            return getattr(cls, call)(self, *args)

        return method

    return type("Logged" + cls.__name__, (cls,), {c: note(c) for c in SET_UP})


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
def test_set_up_calls_in_component_order_and_exits_in_dependency_order(algorithm):
    """The gain is the first component (and steps first with the order given), but depends
    on src: every phase runs over all instances in the components' order, except
    exitInitializationMode, in dependency order (src, then gain)."""
    log = []
    comps = {"gain": _logged(mocks.Gain, log)("gain"),
             "src": _logged(mocks.Euler, log)("src", x0=3.0)}
    order = ["gain", "src"] if algorithm == "gauss-seidel" else None
    _, res = run(comps, ["src.y -> gain.u"], algorithm, order, stop=0.2, step=0.1)
    assert res.ok, res.message
    first = ["gain", "src"]
    assert log == [("instantiate", n) for n in first] + \
        [("setup_experiment", n) for n in first] + \
        [("enter_initialization_mode", n) for n in first] + \
        [("exit_initialization_mode", "src"), ("exit_initialization_mode", "gain")]
    assert ("setup_experiment", 0.0, 0.2) in comps["gain"].calls


@pytest.mark.parametrize("algorithm, u0", [
    # gyrobot's: the gain's input is set from src right before the gain exits, after
    # src's own exit (y = 3), and the outputs are propagated once more
    ("gauss-seidel", 3.0),
    ("jacobi", 3.0),
    # libcosim's: every FMU exits with its sources' Initialization-Mode outputs (y = 0)
    ("jacobi-libcosim", 0.0),
])
def test_initial_values_gyrobot_against_libcosim(algorithm, u0):
    comps = {"src": mocks.Euler("src", x0=3.0), "gain": mocks.Gain("gain")}
    _, res = run(comps, ["src.y -> gain.u"], algorithm, stop=0.2, step=0.1,
                 record=["src.y", "gain.u", "gain.y"])
    assert res.ok, res.message
    df = res.dataframe
    assert df["src.y"].tolist() == [3.0, 3.0, 3.0]  # src's input u = 0: x stays at x0
    assert df["gain.u"].tolist() == [u0, 3.0, 3.0]
    assert df["gain.y"].tolist() == [2 * u0, 6.0, 6.0]


class _Refusing(mocks.Ramp):
    """A ramp whose enterInitializationMode fails with an error status."""

    def enter_initialization_mode(self):
        self.messages.append((ERROR, "logStatusError", "no licence for t0 = 0.5"))
        raise SlaveError(self.name, "fmi2EnterInitializationMode", ERROR, "refused")


def test_a_failed_set_up_call_fails_the_run_at_t0_with_no_rows():
    comps = {"ramp": mocks.Ramp("ramp"), "bad": _Refusing("bad")}
    _, res = run(comps, [], "jacobi", start=0.5, stop=1.0, step=0.1)
    assert res.status == "failed"
    f = res.failure
    assert (f.instance, f.call, f.time, f.status, f.message) == \
        ("bad", "fmi2EnterInitializationMode", 0.5, "error", "no licence for t0 = 0.5")
    assert res.message == \
        "bad: fmi2EnterInitializationMode at t=0.5 s returned error: no licence for t0 = 0.5"
    assert len(res.dataframe) == 0


class _NanAtStart(mocks.Ramp):
    def initialise(self):
        self.y = math.inf


def test_a_non_finite_initial_output_fails_the_nan_check_at_t0():
    _, res = run({"ramp": _NanAtStart("ramp")}, [], "gauss-seidel", stop=1.0, step=0.1)
    f = res.failure
    assert (f.instance, f.call, f.time, f.status, f.message) == \
        ("ramp", "NaN check", 0.0, "non-finite output", "y = inf")
    assert len(res.dataframe) == 0
