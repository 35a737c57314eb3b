"""orchestrator.system.components: each component's FMU located and read (an unreadable
archive, fmpy's validation), its values checked against the model and a built-in
component's declared choices, and the ResolveCache shared by a sweep's cases."""

import pytest

from orchestrator import load_system


def test_unreadable_fmu(base, problems_of, tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_text("this is not a zip archive")
    base["components"]["a"]["fmu"] = str(bad)
    problems, _ = problems_of(base)
    assert problems == [("components.a.fmu", f"cannot read FMU {bad}: not a zip archive (an "
                                             f".fmu is a zip file with a modelDescription.xml)")]
    empty_zip = tmp_path / "empty.fmu"
    import zipfile

    with zipfile.ZipFile(empty_zip, "w") as z:
        z.writestr("readme.txt", "no model description")
    base["components"]["a"]["fmu"] = str(empty_zip)
    problems, _ = problems_of(base)
    assert problems[0][0] == "components.a.fmu"
    assert "cannot read FMU" in problems[0][1] and "modelDescription.xml" in problems[0][1]


def test_validation_on_by_default(base, problems_of):
    """pythonfmu's raw modelDescription fails fmpy validation: refused unless opted out."""
    del base["components"]["g"]["validate"]
    problems, _ = problems_of(base)
    assert problems[0][0] == "components.g.fmu"
    assert "fails fmpy validation" in problems[0][1] and "validate: false" in problems[0][1]


def test_a_built_in_string_parameter_is_checked_against_its_choices(problems_of):
    """fmus/controller/controller_fmu.py declares law among four values (choice()); the
    FMI 2.0 modelDescription cannot say so: the built-in component's INTERFACE does."""
    cfg = {"components": {"controller": {"fmu": "controller", "validate": False,
                                         "parameters": {"law": "fll"}}},
           "simulation": {"stop": 0.01, "step": 0.001}}
    problems, _ = problems_of(cfg)
    assert problems == [("components.controller.parameters.law",
                         "law='fll' is not one of its allowed values 'fl', 'fl_chaos', "
                         "'torque_fl', 'torque_fl_chaos', 'dfl', 'dfl_chaos', 'torque_dfl', "
                         "'torque_dfl_chaos'")]
    cfg["components"]["controller"]["parameters"]["law"] = "torque_fl"
    assert load_system(cfg).components["controller"].parameters["law"] == "torque_fl"


def test_a_shared_cache_reads_each_fmu_once_and_changes_nothing(base, monkeypatch):
    import dataclasses

    import orchestrator.system.components as components
    from orchestrator import parse_config, resolve
    from orchestrator.system.components import ResolveCache

    reads = []
    real = components.read_model
    monkeypatch.setattr(components, "read_model", lambda p: reads.append(p) or real(p))
    cache = ResolveCache()
    for y0 in (1.0, 2.0, 3.0):
        base["components"]["a"]["parameters"]["y0"] = y0
        shared = resolve(parse_config(base), raw=base, cache=cache)
        alone = resolve(parse_config(base), raw=base)
        for f in dataclasses.fields(shared):
            assert getattr(shared, f.name) == getattr(alone, f.name), f.name
        assert shared.components["a"].parameters["y0"] == y0
    assert len(reads) == 2 + 3 * 2  # the cache's two FMUs once; each lone resolve again


def test_a_shared_cache_still_finds_each_case_problems(base, problems_of):
    from orchestrator import ConfigError, parse_config, resolve
    from orchestrator.system.components import ResolveCache

    cache = ResolveCache()
    resolve(parse_config(base), cache=cache)
    base["components"]["a"]["parameters"]["y0"] = "one"
    base["simulation"]["step"] = 0.3
    with pytest.raises(ConfigError) as info:
        resolve(parse_config(base), cache=cache)
    assert [p[0] for p in info.value.problems] == ["components.a.parameters.y0",
                                                   "simulation.step"]
