"""User text that becomes a path (issue 14): every name that ends up in a file or folder
name is refused or made safe by its documented rule (docs/errors.md, "Names that become
paths"): a system's ``name`` is a file stem (tests/robust/test_bounds.py); an
experiment's and a case's ``name`` match ``[A-Za-z0-9_][A-Za-z0-9_.+-]*``; a grid value
in a case id has every other character replaced by ``_``; a Monte Carlo sample adds
``mc<index>-<hex>``; ``--case`` only selects existing ids; an instance name (YAML or an
SSD's component) is an identifier."""

from __future__ import annotations

import textwrap

import pytest

from orchestrator import load_system
from orchestrator.cli.main import main
from orchestrator.errors import ConfigError
from orchestrator.sweep.cases import case_id, load_experiment

HOSTILE = ["../x", "/abs/path", "a/b", "..", "a\\b", ".hidden", "a\0b"]
PATTERN = "must match the pattern '^[A-Za-z0-9_][A-Za-z0-9_.+-]*$'"


def _exp(tmp_path, system, name="e", case="c", grid="", file="exp.yaml"):
    path = tmp_path / file
    path.write_text(textwrap.dedent(f"""\
        name: {name!r}
        system: {system}
        cases:
          - name: {case!r}
        """) + grid)
    return path


@pytest.mark.parametrize("text", HOSTILE)
def test_an_experiment_or_case_name_that_is_a_path_is_refused(faulty_system, tmp_path, text):
    system = faulty_system("none")
    for key, path in (("name", _exp(tmp_path, system, name=text, file="a.yaml")),
                      ("cases[0].name", _exp(tmp_path, system, case=text, file="b.yaml"))):
        with pytest.raises(ConfigError) as info:
            load_experiment(path)
        (msg,) = [m for loc, m in info.value.problems if loc == key]
        assert msg.startswith(PATTERN), msg


@pytest.mark.parametrize("value", ["../../etc", "/abs", "a\\b", "..", "x/../../y"])
def test_grid_values_in_a_case_id_are_made_file_name_safe(faulty_system, tmp_path, value):
    cid = case_id("c", {"robot.label": value})
    assert "/" not in cid and "\\" not in cid and cid.startswith("c__label=")
    assert cid.removeprefix("c__label=") == value.replace("/", "_").replace("\\", "_")
    path = _exp(tmp_path, faulty_system("none"),
                grid="grid: {robot.at: [0.5]}\n")  # a real grid point: the same rule
    (case,) = load_experiment(path).cases
    assert case.id == "c__at=0.5"


def test_case_selects_only_and_writes_nothing_for_a_path(faulty_system, tmp_path, capsys):
    path = _exp(tmp_path, faulty_system("none"))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q", "--case", "../../x"]) == 2
    assert "no case matches '../../x'" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("text", ["../x", "a/b", "a.b", "1x"])
def test_an_instance_name_is_an_identifier(faulty_system, tmp_path, text):
    system = faulty_system("none").read_text().replace("  robot:", f"  {text!r}:")
    system = system.replace("robot.y", f"{text}.y")
    path = tmp_path / "s.yaml"
    path.write_text(system)
    with pytest.raises(ConfigError) as info:
        load_system(path)
    assert any("must match the pattern '^[A-Za-z_][A-Za-z0-9_]*$'" in m
               for _, m in info.value.problems), info.value.problems
