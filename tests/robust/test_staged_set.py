"""``--format both`` is atomic as a set, also across a SIGKILL (issue 14): write_result
stages the set in ``DIR/.gyrobot-set-<random>.tmp`` (listed in the manifest before it is
created) and moves it in. A gyrobot SIGKILLed between the staging and the move leaves
that folder and the old set (or none); the next run -- fresh, ``--overwrite``, or an
experiment's ``--resume`` -- removes it, and never reads it as a result.

The kill: a child process runs gyrobot's command line with ``os.replace`` wrapped so
that the first move *out of* a staging folder SIGKILLs the process (every file of the
set is complete in the folder by then). The child is forked from this process (a real
process, SIGKILLed; without a new interpreter's start and gyrobot's imports, about 0.6 s
of CPU each)."""

from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
import traceback

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from orchestrator.cli.main import main
from orchestrator.results.manifest import MANIFEST, open_manifest
from orchestrator.results.temporaries import STAGING


def _killed_at_the_move(args, cwd):
    """``main(args)`` (gyrobot's command line) from ``cwd`` in a child forked from this
    process, whose ``os.replace`` SIGKILLs it at the first move of a file out of a staging
    folder; fails unless the child died of that SIGKILL."""
    with tempfile.TemporaryFile() as err:
        pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            try:
                for fd in (1, 2):
                    os.dup2(err.fileno(), fd)
                sys.stdout = sys.stderr = open(err.fileno(), "w", closefd=False)  # noqa: SIM115
                os.chdir(cwd)
                real = os.replace

                def replace(src, dst, *a, **kw):
                    here = os.path.dirname(os.fspath(src))
                    if os.path.basename(here).startswith(STAGING[0]) and \
                            here != os.path.dirname(os.fspath(dst)):
                        os.kill(os.getpid(), signal.SIGKILL)  # the set is staged, not moved in
                    return real(src, dst, *a, **kw)

                os.replace = replace
                code = main([str(a) for a in args])
                print(f"main returned {code}: never killed", file=sys.stderr)
            except BaseException:  # noqa: BLE001 - reported to the parent, then exit
                traceback.print_exc()
            finally:
                sys.stderr.flush()
                os._exit(70)
        _, status = os.waitpid(pid, 0)
        err.seek(0)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, \
            err.read().decode(errors="replace")[-3000:]


def _staged(out):
    return sorted(p for p in out.iterdir() if p.name.startswith(STAGING[0]))


def _entries(out):
    return [json.loads(line) for line in (out / MANIFEST).read_text().splitlines()[1:]]


def _hidden(out):
    return sorted(p.relative_to(out).as_posix() for p in out.rglob(".*"))


def _check_set(out, rows):
    """``faulty.parquet`` and ``faulty.csv`` hold the same ``rows`` rows, y = t."""
    table = pq.read_table(out / "faulty.parquet")
    t = table.column("time").to_numpy()
    np.testing.assert_allclose(t, 0.05 * np.arange(rows), rtol=0, atol=1e-12)
    np.testing.assert_allclose(table.column("robot.y").to_numpy(), t, rtol=0, atol=1e-12)
    csv = pd.read_csv(out / "faulty.csv", comment="#")
    np.testing.assert_allclose(csv["time"].to_numpy(), t, rtol=0, atol=1e-12)
    assert (out / "faulty.meta.json").is_file()


def _run(system, out, stop, *flags):
    return ["run", str(system), "--out", str(out), "--format", "both", "-q", "--set",
            f"simulation.stop={stop}", *flags]


def test_a_kill_between_staging_and_moving_leaves_a_listed_folder_and_no_set(
        faulty_system, tmp_path):
    system, out = faulty_system("none"), tmp_path / "out"
    _killed_at_the_move(_run(system, out, 0.5), tmp_path)
    (staged,) = _staged(out)
    assert sorted(p.name for p in staged.iterdir()) == [
        "faulty.csv", "faulty.meta.json", "faulty.parquet"]  # staged whole
    assert not any((out / n).exists() for n in ("faulty.csv", "faulty.parquet"))
    entries = _entries(out)
    first = [i for i, e in enumerate(entries) if staged.name in (e.get("name"), e.get("file"))
             or str(e.get("name", e.get("file", ""))).startswith(f"{staged.name}/")]
    assert entries[first[0]] == {"name": staged.name, "kind": "tmp",
                                 "run": entries[first[0]]["run"]}  # listed before created


@pytest.mark.parametrize("second", ["fresh", "overwrite"])
def test_the_next_run_removes_the_staged_folder(faulty_system, tmp_path, second):
    system, out = faulty_system("none"), tmp_path / "out"
    if second == "overwrite":  # a complete set first: the killed --overwrite keeps it
        assert main(_run(system, out, 1.0)) == 0
        _killed_at_the_move(_run(system, out, 0.5, "--overwrite"), tmp_path)
        assert len(_staged(out)) == 1
        _check_set(out, 21)  # the old set, whole: nothing of the killed run's moved in
    else:
        _killed_at_the_move(_run(system, out, 0.5), tmp_path)
        assert len(_staged(out)) == 1
    flags = ["--overwrite"] if second == "overwrite" else []
    assert main(_run(system, out, 0.75, *flags)) == 0
    assert _hidden(out) == [MANIFEST]  # the staged folder is gone
    _check_set(out, 16)  # this run's rows, not the staged 11
    open_manifest(out, "check")  # compacted: nothing of the staged folder is listed
    assert not [e for e in _entries(out) if STAGING[0] in json.dumps(e)]


def test_an_experiments_resume_removes_a_staged_folder(faulty_system, tmp_path):
    system, out = faulty_system("none"), tmp_path / "out"
    _killed_at_the_move(_run(system, out, 0.5), tmp_path)
    (staged,) = _staged(out)
    exp = tmp_path / "exp.yaml"
    exp.write_text(f"name: one\nsystem: {system}\ncases:\n  - name: c\n")
    assert main(["run", str(exp), "--out", str(out), "-q", "--executor", "serial", "--resume"]) == 0
    assert not staged.exists() and _hidden(out) == [MANIFEST]
    summary = pq.read_table(out / "summary.parquet").to_pylist()
    assert [(r["case"], r["status"]) for r in summary] == [("c", "ok")]


def test_a_staged_folder_goes_with_gyrobots_files_only(tmp_path):
    m = open_manifest(tmp_path, "killed")
    staged = tmp_path / ".gyrobot-set-abc.tmp"
    m.expect(staged, "tmp")
    staged.mkdir()
    m.expect(staged / ".a.csv.1.tmp", "tmp")
    (staged / ".a.csv.1.tmp").write_text("half")
    (staged / "a.parquet").write_text("whole")
    m.wrote(staged / "a.parquet")
    again = open_manifest(tmp_path, "next")
    assert again.leftovers() == [staged, staged / ".a.csv.1.tmp"]
    assert again.remove(staged) and not staged.exists()
    m = open_manifest(tmp_path, "killed again")  # now the user puts a file in it
    m.expect(staged, "tmp")
    staged.mkdir()
    (staged / "mine.txt").write_text("the user's")
    again = open_manifest(tmp_path, "next")
    assert again.leftovers() == [staged]
    assert again.remove(staged) is False  # not empty of files gyrobot did not write
    assert (staged / "mine.txt").read_text() == "the user's"
