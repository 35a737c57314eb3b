"""Every validation error of issue 4, provoked, with its message checked; all problems of
one description are reported at once in one ConfigError."""

import pytest

from orchestrator import ConfigError, load_system


@pytest.fixture()
def base(fixture_fmu):
    """A valid system of two fixture FMUs."""
    return {
        "components": {
            "a": {"fmu": str(fixture_fmu("ramp_integrator.py")), "validate": False,
                  "parameters": {"y0": 1.0}},
            "g": {"fmu": str(fixture_fmu("gain.py")), "validate": False,
                  "parameters": {"k": -1.0}},
        },
        "connections": ["a.y -> g.u", "g.y -> a.u"],
        "simulation": {"start": 0.0, "stop": 1.0, "step": 0.1},
    }


def problems_of(cfg, **kw):
    with pytest.raises(ConfigError) as info:
        load_system(cfg, **kw)
    return info.value.problems, str(info.value)


def test_base_is_valid(base):
    system = load_system(base)
    assert system.n_steps == 10 and system.order == ["a", "g"]


@pytest.mark.parametrize("edit, loc, words", [
    (lambda c: c["simulation"].update(stpe=0.1), "simulation.stpe", "unknown key"),
    (lambda c: c["components"]["a"].update(paramters={}), "components.a.paramters",
     "unknown key"),
    (lambda c: c.update(conections=[]), "conections", "unknown key"),
    (lambda c: c["simulation"].pop("stop"), "simulation.stop", "required key is missing"),
    (lambda c: c["simulation"].update(algorithm="newton"), "simulation.algorithm",
     "'gauss-seidel' or 'jacobi'"),
    (lambda c: c["connections"].append("a.y => g.u"), "connections",
     "expected 'instance.variable -> instance.variable'"),
    (lambda c: c["simulation"].update(step=-0.1), "simulation.step", "greater than 0"),
])
def test_schema_errors(base, edit, loc, words):
    edit(base)
    problems, text = problems_of(base)
    assert any(p[0] == loc and words in p[1] for p in problems), problems
    assert loc in text


@pytest.mark.parametrize("edit, loc, words", [
    (lambda c: c["connections"].append("b.y -> g.u"), "connections[2]",
     "unknown component 'b'"),
    (lambda c: c["connections"].append("a.z -> g.k"), "connections[2]",
     "a (RampIntegrator) has no variable 'z'"),
    (lambda c: c["connections"].__setitem__(0, "a.u -> g.u"), "connections[0]",
     "the source a.u is an input, not an output"),
    (lambda c: c["connections"].__setitem__(0, "a.y -> g.echo"), "connections[0]",
     "the target g.echo is an output, not an input"),
    (lambda c: c["connections"].__setitem__(0, "a.count -> g.u"), "connections[0]",
     "type mismatch: a.count is Integer, g.u is Real"),
    (lambda c: c["connections"].append("a.y -> g.u"), "connections[2]",
     "the target g.u is already connected by connections[0]"),
    (lambda c: c["components"]["a"].update(fmu="missing.fmu"), "components.a.fmu",
     "FMU file not found"),
    (lambda c: c["simulation"].update(step=0.3), "simulation.step",
     "does not divide the horizon"),
    (lambda c: c["components"]["a"]["parameters"].update(y0="one"),
     "components.a.parameters.y0", "'one' (str) is not a valid Real value for y0"),
    (lambda c: c["components"]["a"]["parameters"].update(fail_mode=1.5),
     "components.a.parameters.fail_mode", "1.5 (float) is not a valid Integer value"),
    (lambda c: c["components"]["a"]["parameters"].update(gian=2.0),
     "components.a.parameters.gian", "did you mean gain?"),
    (lambda c: c["components"]["a"]["parameters"].update(u=2.0),
     "components.a.parameters.u", "set it under 'start'"),
    (lambda c: c["simulation"].update(order=["a"]), "simulation.order", "missing ['g']"),
    (lambda c: c["components"]["g"].update(step_multiple=3), "components.g.step_multiple",
     "does not divide the 10 steps"),
    (lambda c: c.update(record={"variables": ["a.nothing*"]}), "record.variables[0]",
     "matches no variable"),
    (lambda c: c.update(record={"interval": 0.25}), "record.interval",
     "not a whole number of steps"),
])
def test_semantic_errors(base, edit, loc, words):
    edit(base)
    problems, text = problems_of(base)
    assert any(p[0] == loc and words in p[1] for p in problems), problems
    assert words in text


def test_unreadable_fmu(base, tmp_path):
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


def test_validation_on_by_default(base):
    """pythonfmu's raw modelDescription fails fmpy validation: refused unless opted out."""
    del base["components"]["g"]["validate"]
    problems, _ = problems_of(base)
    assert problems[0][0] == "components.g.fmu"
    assert "fails fmpy validation" in problems[0][1] and "validate: false" in problems[0][1]


def test_algebraic_loop(base):
    # g.y depends directly on g.u: g.y -> g.u is a loop of direct feedthrough
    base["connections"] = ["g.y -> g.u"]
    problems, _ = problems_of(base)
    assert problems == [("connections", "algebraic loop of direct feedthrough: g.u -> g.y "
                                        "-> g.u (break it with an FMU without direct "
                                        "feedthrough)")]


def test_step_rational_test():
    from orchestrator.system.values import whole_steps

    assert whole_steps(10.0, 1e-3) == (10000, 10000.0)
    assert whole_steps(0.7 - 0.1, 0.1)[0] == 6  # 0.6 - 1e-16: within the 1e-9 tolerance
    assert whole_steps(1.0, 0.3)[0] is None
    assert whole_steps(1.0, 1.0 / 3.0 + 1e-6)[0] is None


def test_all_problems_at_once(base):
    base["connections"] += ["b.y -> g.u", "a.z -> g.k", "a.y -> g.u"]
    base["simulation"]["step"] = 0.3
    base["components"]["a"]["parameters"]["y0"] = "one"
    problems, text = problems_of(base)
    locs = [p[0] for p in problems]
    # connections[2]: unknown component b, and g.u is already connected;
    # connections[3]: no variable a.z, and g.k is a parameter, not an input
    assert locs == ["components.a.parameters.y0", "connections[2]", "connections[2]",
                    "connections[3]", "connections[3]", "connections[4]", "simulation.step"]
    assert "the target g.k is a parameter, not an input" in problems[4][1]
    assert text.splitlines()[0] == "<dict>: 7 problem(s) in the system description:"


def test_all_schema_problems_at_once(base):
    base["simulation"]["stpe"] = 1
    base["components"]["a"]["validat"] = False
    base["record"] = {"interval": "often"}
    problems, _ = problems_of(base)
    assert {p[0] for p in problems} == {"simulation.stpe", "components.a.validat",
                                        "record.interval"}


def test_yaml_file_errors(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("components: [\n")
    with pytest.raises(ConfigError) as info:
        load_system(f)
    assert str(f) in str(info.value) and "not valid YAML" in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_system(tmp_path / "absent.yaml")
    assert "cannot read the file" in str(info.value)


def test_overrides(base):
    system = load_system(base, overrides={"a.y0": 3.0, "simulation.stop": 2.0})
    assert system.components["a"].parameters["y0"] == 3.0 and system.n_steps == 20
    with pytest.raises(ConfigError, match="unknown component or section 'zz'"):
        load_system(base, overrides={"zz.k": 1.0})
