"""orchestrator.results.output: the output folder checked before a run, and what a run
would overwrite."""

from __future__ import annotations

import errno
import tempfile

import pytest

from orchestrator.errors import OutputError
from orchestrator.results.output import (
    EXPERIMENT_FILES,
    check_writable,
    existing,
    experiment_targets,
    refuse_existing,
    system_targets,
)


def test_check_writable_creates_the_folder_and_leaves_it_empty(tmp_path):
    out = tmp_path / "a" / "b"
    assert check_writable(out) == out
    assert out.is_dir() and list(out.iterdir()) == []


def test_a_folder_under_a_file_is_refused_naming_it(tmp_path):
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "out"
    with pytest.raises(OutputError) as info:
        check_writable(out)
    assert str(info.value) == f"cannot write to the output folder {out}: Not a directory"


def test_the_failing_file_is_named_when_it_is_not_the_folder(tmp_path, monkeypatch):
    def denied(prefix, dir):  # noqa: A002 - tempfile's own keyword
        raise PermissionError(errno.EACCES, "Permission denied", f"{dir}/{prefix}xyz")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(OutputError) as info:
        check_writable(tmp_path)
    assert str(info.value) == (f"cannot write to the output folder {tmp_path}: Permission "
                               f"denied ({tmp_path}/.gyrobot-write-test.xyz)")
    assert isinstance(info.value, OSError)


@pytest.mark.parametrize(("fmt", "names"), [
    ("csv", ["s.csv", "s.meta.json"]), ("parquet", ["s.parquet"]),
    ("both", ["s.csv", "s.meta.json", "s.parquet"]),
])
def test_system_targets(tmp_path, fmt, names):
    assert system_targets(tmp_path, "s", fmt) == [tmp_path / n for n in names]


def test_experiment_targets_and_existing(tmp_path):
    (tmp_path / "summary.md").write_text("x")
    (tmp_path / "plots").mkdir()
    (tmp_path / "plots" / "path.png").write_bytes(b"x")
    (tmp_path / "timeseries" / "case=a").mkdir(parents=True)
    (tmp_path / "timeseries" / "case=a" / "part-0.parquet").write_bytes(b"x")
    (tmp_path / "unrelated.txt").write_text("x")
    targets = experiment_targets(tmp_path)
    assert targets == ([tmp_path / n for n in EXPERIMENT_FILES]
                       + [tmp_path / "timeseries" / "case=a" / "part-0.parquet",
                          tmp_path / "plots" / "path.png"])
    assert existing(targets) == [tmp_path / "summary.md",
                                 tmp_path / "timeseries" / "case=a" / "part-0.parquet",
                                 tmp_path / "plots" / "path.png"]


def test_refuse_existing_names_the_paths_and_the_flag(tmp_path):
    refuse_existing([tmp_path / "none.csv"])  # nothing there: no error
    paths = [tmp_path / f"{i}.csv" for i in range(6)]
    for p in paths[:2]:
        p.write_text("x")
    with pytest.raises(OutputError) as info:
        refuse_existing(paths)
    assert str(info.value) == (f"refusing to overwrite 2 existing result file(s): "
                               f"{paths[0]}, {paths[1]}; pass --overwrite to replace them, "
                               f"or choose another --out")
    for p in paths:
        p.write_text("x")
    with pytest.raises(OutputError) as info:
        refuse_existing(paths, flag="--resume or --overwrite")
    assert str(info.value) == (f"refusing to overwrite 6 existing result file(s): "
                               f"{', '.join(map(str, paths[:4]))} and 2 more; pass --resume "
                               f"or --overwrite to replace them, or choose another --out")
