"""What a killed gyrobot leaves where no manifest records it (``gyrobot simulate -o FILE``,
``gyrobot plot -o FILE``: orchestrator/results/temporaries.py): the hidden temporary of an
atomic write, or a result set's staging folder, carries the host and pid of its writer;
the next write of the same target removes those whose process is gone, and leaves the
temporaries of a live process, of another machine and any other hidden file."""

from __future__ import annotations

import os
from types import SimpleNamespace

import pandas as pd

from orchestrator.results import manifest, temporaries, writers
from orchestrator.results.manifest import open_manifest


def _killed_writer(make) -> str:
    """``make()`` in a child that then dies without cleaning up (as a SIGKILL leaves it):
    the path it created."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            os.write(w, str(make()).encode())
        finally:
            os._exit(0)
    os.close(w)
    made = os.read(r, 4096).decode()
    os.close(r)
    os.waitpid(pid, 0)
    return made


def _others(folder, name):
    """A live process's temporary (this test's parent), one of another machine, a user's."""
    live = folder / f".{name}.{temporaries._host()}-{os.getppid()}-{'a' * 12}.tmp"
    other_host = "0" * 8 if temporaries._host() != "0" * 8 else "1" * 8
    foreign = folder / f".{name}.{other_host}-999999-{'b' * 12}.tmp"
    user = folder / f".{name}.mine.tmp"
    for p in (live, foreign, user):
        p.write_text("not to be removed")
    return {live, foreign, user}


def test_a_killed_writes_temporary_goes_at_the_next_write_of_its_file(tmp_path):
    target = tmp_path / "result.parquet"
    left = _killed_writer(lambda: writers._listed_temporary(target, manifest)[1])
    assert os.path.exists(left)
    assert os.path.basename(left).startswith(".result.parquet." + temporaries._host() + "-")
    others = _others(tmp_path, "result.parquet")
    with writers.atomic_file(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new"
    assert not os.path.exists(left)
    assert set(tmp_path.iterdir()) == others | {target}


def test_a_killed_sets_staging_folder_goes_at_the_next_set(tmp_path):
    def stage():
        folder = writers._listed_staging(tmp_path, manifest)
        (folder / "run.csv").write_text("time\n0\n")  # the set, half staged
        return folder

    left = _killed_writer(stage)
    assert os.path.isdir(left)
    result = SimpleNamespace(dataframe=pd.DataFrame({"time": [0.0, 0.5]}),
                             metadata={"units": {"time": "s"}})
    paths = writers.write_result(result, tmp_path, "run", "csv")
    assert [p.name for p in paths] == ["run.csv"]
    assert not os.path.exists(left)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.meta.json"]


def test_in_a_folder_with_a_manifest_the_manifest_decides(tmp_path):
    """There an unlisted hidden file stays (the manifest's rule: it is not gyrobot's)."""
    target = tmp_path / "result.parquet"
    left = _killed_writer(lambda: writers._listed_temporary(target, manifest)[1])
    open_manifest(tmp_path, "test")
    with writers.atomic_file(target) as f:
        f.write(b"new")
    assert os.path.exists(left)
