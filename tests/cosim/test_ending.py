"""FMU-requested ends of a run (orchestrator.cosim.ending), with mock slaves: the step of
the request is finished for every slave when the FMU completed it, the loop stops at once
when it did not, and a Discard that is no request (or comes with an error message) fails."""

import pytest

from orchestrator.cosim.ending import Ended
from tests import mocks


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_completed_request_finishes_its_step_and_ends_the_run(algorithm):
    """s asks to end in the step from t_3 = 0.3; g = 2 y (feedthrough) and d (delay) still
    take that step: the last row is t_4 = 0.4 with every value of a run stopped there."""
    def comps():
        return {"s": mocks.Stopper("s", stop_at=0.3), "g": mocks.Gain("g"),
                "d": mocks.Delay("d")}

    _, res = mocks.run(comps(), ["s.y -> g.u", "g.y -> d.u"], algorithm=algorithm)
    _, plain = mocks.run({"s": mocks.Ramp("s"), "g": mocks.Gain("g"), "d": mocks.Delay("d")},
                         ["s.y -> g.u", "g.y -> d.u"], algorithm=algorithm, stop=0.4)
    assert res.ok and res.failure is None
    assert res.ended == Ended("s", "fmi2DoStep", 4 * 0.1)
    assert res.metadata["ended_by"]["instance"] == "s" and res.rows == 5
    cols = [c for c in plain.columns if c != "time"]
    assert res.dataframe[cols].equals(plain.dataframe[cols])
    assert res.dataframe["g.y"].iloc[-1] == pytest.approx(0.8, abs=1e-15)


def test_a_request_inside_the_step_keeps_the_rows_up_to_its_start():
    """The FMU computed only up to 0.35 of the step 0.3 -> 0.4: the last row is t_3, the
    end is reported at 0.35."""
    _, res = mocks.run({"s": mocks.Stopper("s", stop_at=0.3, part=0.5), "g": mocks.Gain("g")},
                       ["s.y -> g.u"])
    assert res.ok
    assert res.ended == Ended("s", "fmi2DoStep", 3 * 0.1 + 0.5 * 0.1, complete=False)
    assert res.rows == 4 and res.columns["time"][-1] == pytest.approx(0.3, abs=1e-15)
    assert "ended by s at t=0.35 s" in res.message


def test_a_discard_with_an_error_message_is_a_failure():
    _, res = mocks.run({"s": mocks.Stopper("s", stop_at=0.3, error=True)}, [])
    assert not res.ok and res.ended is None and res.metadata["ended_by"] is None
    f = res.failure
    assert (f.instance, f.call, f.time, f.status) == ("s", "fmi2DoStep", 0.30000000000000004,
                                                      "discard")
    assert f.message == "rejected at t=0.3" and res.rows == 4


def test_a_discard_without_a_request_is_a_failure():
    _, res = mocks.run({"f": mocks.Faulty("f", "discard", 0.2)}, [])
    assert not res.ok and res.ended is None and res.failure.status == "discard"
