"""fmpy's validation kept between runs when clean (orchestrator/system/validation_cache.py,
fmus/cache.py): read back per SHA-256 of the file and versions of the validating code;
validated again for other bytes, other versions, an unreadable entry, an FMU with
problems; nothing kept for an exception, for a file changed while it was validated, or
with ``GYROBOT_CACHE_DIR=off``; a cache that cannot be found or written is no error.
Each "run" is a fresh per-process cache (``fmufile._BY_CONTENT`` emptied)."""

import json
import shutil
from pathlib import Path

import fmpy.validation
import pytest

from fmus import cache as fmus_cache
from orchestrator.system import fmufile, validation_cache
from orchestrator.system.fmufile import fmpy_problems
from orchestrator.system.provenance import fmu_sha256
from tests.systems import REFERENCE_FMUS

BOUNCING_BALL = REFERENCE_FMUS / "fmi2" / "BouncingBall.fmu"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("GYROBOT_CACHE_DIR", str(folder))
    monkeypatch.setattr(fmufile, "_BY_CONTENT", {})
    return folder / validation_cache.FOLDER


@pytest.fixture
def fmu(tmp_path):
    return Path(shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu"))


def new_run(monkeypatch):
    """A new process, as far as the validation is concerned."""
    monkeypatch.setattr(fmufile, "_BY_CONTENT", {})


def counting(monkeypatch, result=()):
    """fmpy's validation replaced by one that returns ``result`` and records its calls."""
    seen = []
    monkeypatch.setattr(fmpy.validation, "validate_fmu",
                        lambda path: seen.append(path) or list(result))
    return seen


def test_a_valid_fmu_is_validated_once_and_read_back(cache, fmu, monkeypatch):
    assert fmpy.validation.validate_fmu(str(fmu)) == [] == fmpy_problems(fmu)
    files = list(cache.iterdir())
    assert files == [validation_cache.entry(fmu_sha256(fmu))]
    assert json.loads(files[0].read_text()) == {
        "sha256": fmu_sha256(fmu), "versions": validation_cache.versions(), "valid": True}
    assert f"fmpy {fmpy.__version__}" in validation_cache.versions()
    new_run(monkeypatch)
    seen = counting(monkeypatch)
    assert fmpy_problems(fmu) == [] and seen == []  # read back, not validated


def test_an_fmu_with_problems_is_validated_at_every_run(cache, fixture_fmu, monkeypatch):
    """The fixture FMUs fail fmpy's validation (no InitialUnknowns, tests/conftest.py):
    nothing is kept (fmpy reports a passing failure as a problem too)."""
    fmu = fixture_fmu("gain.py")
    fresh = [str(p) for p in fmpy.validation.validate_fmu(str(fmu))]
    assert fresh and fmpy_problems(fmu) == fresh
    new_run(monkeypatch)
    seen = counting(monkeypatch, ["again"])
    assert fmpy_problems(fmu) == ["again"] and len(seen) == 1
    assert not cache.exists() or list(cache.iterdir()) == []


def test_other_bytes_or_other_versions_are_validated_again(cache, fmu, monkeypatch):
    seen = counting(monkeypatch)
    assert fmpy_problems(fmu) == []
    new_run(monkeypatch)
    assert fmpy_problems(fmu) == [] and len(seen) == 1  # read back
    with open(fmu, "ab") as f:  # other bytes (a zip with trailing data)
        f.write(b"\0")
    new_run(monkeypatch)
    assert fmpy_problems(fmu) == [] and len(seen) == 2
    new_run(monkeypatch)
    monkeypatch.setattr(validation_cache, "versions", lambda: "format 1; fmpy 9.9.9")
    assert fmpy_problems(fmu) == [] and len(seen) == 3
    assert len(list(cache.glob("*.json"))) == 3


def test_an_unreadable_entry_is_validated_again_and_replaced(cache, fmu, monkeypatch):
    file = validation_cache.entry(fmu_sha256(fmu))
    file.parent.mkdir(parents=True)
    seen = counting(monkeypatch)
    good = {"sha256": fmu_sha256(fmu), "versions": validation_cache.versions(), "valid": True}
    for n, text in enumerate(("{not json", "[" * 100_000, json.dumps({**good, "valid": 1}),
                              json.dumps({**good, "sha256": "0" * 64}), "null"), 1):
        file.write_text(text)
        new_run(monkeypatch)
        assert fmpy_problems(fmu) == [] and len(seen) == n, text[:40]
        assert json.loads(file.read_text()) == good


def test_an_exception_is_reported_and_not_kept(cache, fmu, monkeypatch):
    def broken(path):
        raise RuntimeError("out of memory, say")

    monkeypatch.setattr(fmpy.validation, "validate_fmu", broken)
    assert fmpy_problems(fmu) == ["out of memory, say"]
    assert not cache.exists()


def test_a_file_changed_while_validated_is_not_kept(cache, fmu, monkeypatch):
    def replaced_meanwhile(path):
        with open(path, "ab") as f:
            f.write(b"\0")
        return []

    monkeypatch.setattr(fmpy.validation, "validate_fmu", replaced_meanwhile)
    assert fmpy_problems(fmu) == []
    assert not cache.exists() or list(cache.iterdir()) == []


def test_a_cache_that_cannot_be_found_is_no_problem(fmu, monkeypatch):
    """No home folder (HOME unset, no passwd entry): the FMU is validated as without a
    cache, and the home's error is not reported as the FMU's problem."""
    monkeypatch.delenv("GYROBOT_CACHE_DIR")
    new_run(monkeypatch)

    def no_home():
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(validation_cache, "cache_home", no_home)
    assert fmpy_problems(fmu) == []


def test_off_validates_every_time_and_writes_nothing(tmp_path, fmu, monkeypatch):
    monkeypatch.setenv("GYROBOT_CACHE_DIR", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    seen = counting(monkeypatch)
    for _ in range(2):
        new_run(monkeypatch)
        assert fmpy_problems(fmu) == []
    assert len(seen) == 2
    assert not (tmp_path / "xdg").exists() and not (tmp_path / "home").exists()


def test_a_cache_that_cannot_be_written_is_not_an_error(tmp_path, fmu, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("GYROBOT_CACHE_DIR", str(blocker))
    new_run(monkeypatch)
    assert fmpy_problems(fmu) == []
    assert blocker.read_text() == "not a folder"


def test_the_cache_folder_and_its_order(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("GYROBOT_CACHE_DIR", "~/mine")
    assert fmus_cache.cache_home() == tmp_path / "home" / "mine"
    monkeypatch.setenv("GYROBOT_CACHE_DIR", "off")  # off: the default folder, unused
    assert fmus_cache.cache_home() == tmp_path / "xdg" / "gyrobot" and fmus_cache.cache_off()
    monkeypatch.delenv("GYROBOT_CACHE_DIR")
    assert fmus_cache.cache_home() == tmp_path / "xdg" / "gyrobot"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # ignored (XDG base dirs)
    assert fmus_cache.cache_home() == tmp_path / "home" / ".cache" / "gyrobot"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert fmus_cache.cache_home() == tmp_path / "home" / ".cache" / "gyrobot"
    assert not fmus_cache.cache_off()
