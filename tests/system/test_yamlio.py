"""Strict YAML reading (orchestrator.system.yamlio)."""

import pytest

from orchestrator import ConfigError, load_system
from orchestrator.system.yamlio import load_yaml_text, read_yaml


def test_yaml_file_errors(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("components: [\n")
    with pytest.raises(ConfigError) as info:
        load_system(f)
    assert str(f) in str(info.value) and "not valid YAML" in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_system(tmp_path / "absent.yaml")
    assert "cannot read the file" in str(info.value)


def test_plain_values():
    assert load_yaml_text("a: 1.5e-3\nb: [1, true, x]\n") == {"a": 0.0015, "b": [1, True, "x"]}


def test_a_key_given_twice_names_both_lines():
    with pytest.raises(ConfigError) as info:
        load_yaml_text("a: 1\nb: 2\na: 3\n", "f.yaml")
    assert info.value.problems == [("line 3, column 1", "duplicate key 'a' (first at line 1); "
                                                        "YAML would keep only the last one")]


def test_empty_and_non_text_files(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="the file is empty"):
        read_yaml(empty)
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"a: \xff\n")
    with pytest.raises(ConfigError, match=r"not UTF-8: byte 3"):
        read_yaml(binary)
