"""fmpy's validation kept between runs (orchestrator/system/validation_cache.py): read
back per SHA-256 of the file and fmpy version, computed again for other bytes, another
fmpy, an unreadable entry; an exception never stored; ``GYROBOT_CACHE_DIR=off``; a
cache that cannot be written. Each "run" is a fresh per-process cache
(``fmufile._BY_CONTENT`` emptied)."""

import json
import shutil

import fmpy.validation
import pytest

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


def new_run(monkeypatch):
    """A new process, as far as the validation is concerned."""
    monkeypatch.setattr(fmufile, "_BY_CONTENT", {})


def refuse(monkeypatch):
    """fmpy's validation, if called, fails the test."""
    def called(path):
        raise AssertionError(f"validated again: {path}")

    monkeypatch.setattr(fmpy.validation, "validate_fmu", called)


def entry(cache, path):
    return cache / f"{fmu_sha256(path)}-fmpy-{fmpy.__version__}.json"


def test_a_valid_fmu_is_validated_once_and_read_back(cache, tmp_path, monkeypatch):
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")
    assert fmpy_problems(fmu) == [] == fmpy.validation.validate_fmu(str(fmu))
    stored = json.loads(entry(cache, fmu).read_text())
    assert stored == {"sha256": fmu_sha256(fmu), "fmpy": fmpy.__version__, "problems": []}
    new_run(monkeypatch)
    refuse(monkeypatch)
    assert fmpy_problems(fmu) == []


def test_problems_are_kept_as_fmpy_gave_them(cache, fixture_fmu, monkeypatch):
    """The fixture FMUs fail fmpy's validation (no InitialUnknowns, tests/conftest.py):
    their problems come back from the cache word for word."""
    fmu = fixture_fmu("gain.py")
    fresh = [str(p) for p in fmpy.validation.validate_fmu(str(fmu))]
    assert fresh and fmpy_problems(fmu) == fresh
    new_run(monkeypatch)
    refuse(monkeypatch)
    assert fmpy_problems(fmu) == fresh


def test_other_bytes_or_another_fmpy_are_validated_again(cache, tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(fmpy.validation, "validate_fmu",
                        lambda path: seen.append(path) or [f"problem {len(seen)}"])
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")
    assert fmpy_problems(fmu) == ["problem 1"]
    new_run(monkeypatch)
    assert fmpy_problems(fmu) == ["problem 1"] and len(seen) == 1  # read back
    with open(fmu, "ab") as f:  # other bytes (a zip with trailing data)
        f.write(b"\0")
    new_run(monkeypatch)
    assert fmpy_problems(fmu) == ["problem 2"]
    new_run(monkeypatch)
    monkeypatch.setattr(validation_cache, "_fmpy_version", lambda: "9.9.9")
    assert fmpy_problems(fmu) == ["problem 3"] and len(seen) == 3
    assert len(list(cache.glob("*.json"))) == 3


def test_an_unreadable_entry_is_validated_again_and_replaced(cache, tmp_path, monkeypatch):
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")
    cache.mkdir(parents=True)
    for text in ("{not json", '{"sha256": "x", "fmpy": "y", "problems": []}',
                 '{"problems": [1]}'):
        entry(cache, fmu).write_text(text)
        new_run(monkeypatch)
        monkeypatch.setattr(fmpy.validation, "validate_fmu", lambda path: ["fresh"])
        assert fmpy_problems(fmu) == ["fresh"], text
        assert json.loads(entry(cache, fmu).read_text())["problems"] == ["fresh"]


def test_an_exception_is_reported_and_not_kept(cache, tmp_path, monkeypatch):
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")

    def broken(path):
        raise RuntimeError("out of memory, say")

    monkeypatch.setattr(fmpy.validation, "validate_fmu", broken)
    assert fmpy_problems(fmu) == ["out of memory, say"]
    assert not entry(cache, fmu).exists()


def test_off_validates_every_time_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("GYROBOT_CACHE_DIR", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    seen = []
    monkeypatch.setattr(fmpy.validation, "validate_fmu", lambda path: seen.append(path) or [])
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")
    for _ in range(2):
        new_run(monkeypatch)
        assert fmpy_problems(fmu) == []
    assert len(seen) == 2
    assert not (tmp_path / "xdg").exists() and not (tmp_path / "home").exists()


def test_a_cache_that_cannot_be_written_is_not_an_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("GYROBOT_CACHE_DIR", str(blocker))
    new_run(monkeypatch)
    fmu = shutil.copy(BOUNCING_BALL, tmp_path / "bb.fmu")
    assert fmpy_problems(fmu) == []
    assert blocker.read_text() == "not a folder"
