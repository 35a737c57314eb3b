"""orchestrator.system.record: the record interval as whole steps, the record.variables
patterns matched against the models, the record buffer's size limit (expected values by
hand: the fixture loop a <-> g, h = 0.1 s, 10 steps; a's outputs y, count, g's y, echo)."""

import fmpy
import pytest

from orchestrator import load_system, parse_config
from orchestrator.system.record import check_record_interval, record_size_problem


@pytest.mark.parametrize("interval, expected", [
    (None, (1, [])),
    (0.2, (2, [])),
    (0.3, (1, [("record.interval", "interval=0.3 (3 steps) does not divide the 10 steps "
                                   "of the horizon")])),
    (0.25, (1, [("record.interval", "interval=0.25 is not a whole number of steps h=0.1 "
                                    "(2.5)")])),
])
def test_record_interval_in_whole_steps(base, interval, expected):
    if interval is not None:
        base["record"] = {"interval": interval}
    config = parse_config(base)
    assert check_record_interval(config, 0.1, 10) == expected
    assert check_record_interval(config, 0.1, 0) == (1, [])  # an invalid horizon: unchecked


def test_recorded_variables_in_pattern_order_each_once(base, fixture_fmu):
    # the default: every output, in component order, as the modelDescription lists them
    outputs = [(name, v.name) for name, fx in (("a", "ramp_integrator.py"), ("g", "gain.py"))
               for v in fmpy.read_model_description(str(fixture_fmu(fx))).modelVariables
               if v.causality == "output"]
    assert sorted(outputs) == [("a", "count"), ("a", "y"), ("g", "echo"), ("g", "y")]
    assert load_system(base).record == outputs
    # a wildcard matches outputs only, a name any variable; repeats are recorded once
    base["record"] = {"variables": ["g.*", "a.u", "g.y", "a.y", "?.count"]}
    assert load_system(base).record == [("g", "y"), ("g", "echo"), ("a", "u"), ("a", "y"),
                                        ("a", "count")]


def test_record_size_limit_at_four_gib():
    # 2**29 rows x 1 variable x 8 bytes = 4 GiB exactly: allowed; one row more is not
    assert record_size_problem(2**29 - 1, 1, [("a", "y")]) == []
    assert record_size_problem(2**29, 1, [("a", "y")]) == [
        ("record.interval", "the record would hold 536870913 rows x 1 variables (4 GiB, "
                            "more than 4 GiB): set a longer record.interval or fewer "
                            "record.variables")]
    # 10**10 steps every 10: 10**9 + 1 rows x 3 x 8 = 24000000024 bytes = 22.35 GiB
    (problem,) = record_size_problem(10**10, 10, [("a", "y"), ("a", "count"), ("g", "y")])
    assert problem[1].startswith("the record would hold 1000000001 rows x 3 variables "
                                 "(22.4 GiB, more than 4 GiB)")
    assert record_size_problem(0, 1, []) == []
