"""The output folder's manifest (issue 14): gyrobot deletes or replaces only files it
wrote itself (orchestrator.results.manifest). A run lists every file it writes; a file
it did not write, or one changed since, is never replaced or removed, and is named when
it is in the way; a folder without a manifest (an older gyrobot's) has nothing of
gyrobot's."""

from __future__ import annotations

import json
import shutil

import pyarrow.parquet as pq

from orchestrator import load_experiment, run_experiment
from orchestrator.cli.main import main
from orchestrator.results.manifest import MANIFEST, Manifest, open_manifest
from tests.robust.test_sweeps import _experiment


def _files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                  if p.is_file() and p.name != MANIFEST)


def _entries(folder):
    lines = (folder / MANIFEST).read_text().splitlines()
    assert json.loads(lines[0]) == {"gyrobot_manifest": 1}
    return [json.loads(line) for line in lines[1:]]


def _one_case(faulty_system, tmp_path):
    path = _experiment(faulty_system, tmp_path)
    exp = load_experiment(path)
    exp.cases[:] = exp.cases[:1]
    return path, exp


def test_a_run_lists_every_file_it_wrote(faulty_system, tmp_path):
    path, exp = _one_case(faulty_system, tmp_path)
    out = tmp_path / "out"
    run_experiment(exp, out_dir=out, executor="serial", fmt="both")
    written = _files(out)
    cid = exp.cases[0].id
    assert {f"timeseries/case={cid}/part-0.parquet", f"cases/{cid}.parquet",
            f"cases/{cid}.csv", f"cases/{cid}.meta.json", f"summary_parts/{cid}.parquet",
            "summary.csv", "summary.md", "summary.parquet"} <= set(written)
    m = Manifest(out.absolute(), "test")  # compacted: one entry per file there
    assert m.foreign(out / f for f in written) == []
    entries = {e["file"]: e for e in _entries(out)}
    assert sorted(entries) == written
    for rel, e in entries.items():
        assert e["size"] == (out / rel).stat().st_size and " pid " in e["run"]


def test_overwrite_refuses_a_file_in_the_way_and_keeps_the_users(faulty_system, tmp_path,
                                                                 capsys):
    src = faulty_system("none")
    out = tmp_path / "out"
    assert main(["run", str(src), "--out", str(out), "-q", "--format", "both"]) == 0
    first = pq.read_table(out / "faulty.parquet")
    (out / "faulty.csv").write_text("the user's own table\n")  # replaced by the user
    before = {p: (out / p).read_bytes() for p in _files(out)}
    assert main(["run", str(src), "--out", str(out), "-q", "--format", "both",
                 "--overwrite"]) == 2
    msg = capsys.readouterr().err
    assert msg == (f"error: refusing to replace 1 file(s) in {out} that gyrobot did not "
                   f"write (not in its manifest {MANIFEST}): {out / 'faulty.csv'}; move "
                   f"them away, or choose another --out\n")
    assert {p: (out / p).read_bytes() for p in _files(out)} == before  # nothing touched
    (out / "faulty.csv").unlink()
    assert main(["run", str(src), "--out", str(out), "-q", "--format", "both",
                 "--overwrite"]) == 0  # gyrobot's own files are replaced
    assert pq.read_table(out / "faulty.parquet").equals(first)
    assert (out / "faulty.csv").read_text().startswith("time,")


def test_overwrite_of_an_experiment_leaves_copies_of_gyrobot_files(faulty_system, tmp_path):
    """A Parquet file with gyrobot's metadata that the user copied in is not gyrobot's
    (the metadata test of before removed it); a summary the user edited is refused."""
    path, exp = _one_case(faulty_system, tmp_path)
    out = tmp_path / "out"
    run_experiment(exp, out_dir=out, executor="serial", plots=False)
    cid = exp.cases[0].id
    shutil.copy(out / "summary_parts" / f"{cid}.parquet", out / "summary_parts" / "mine.parquet")
    (out / "timeseries" / "case=mine").mkdir()
    shutil.copy(out / "timeseries" / f"case={cid}" / "part-0.parquet",
                out / "timeseries" / "case=mine" / "part-0.parquet")
    _, exp = _one_case(faulty_system, tmp_path)
    run_experiment(exp, out_dir=out, executor="serial", plots=False)  # = --overwrite
    assert (out / "summary_parts" / "mine.parquet").is_file()
    assert (out / "timeseries" / "case=mine" / "part-0.parquet").is_file()
    with open(out / "summary.md", "a") as f:
        f.write("my notes\n")
    _, exp = _one_case(faulty_system, tmp_path)
    try:
        run_experiment(exp, out_dir=out, executor="serial", plots=False)
    except OSError as exc:
        assert "refusing to replace 1 file(s)" in str(exc) and str(out / "summary.md") in str(exc)
    else:
        raise AssertionError("an edited summary.md was replaced")
    assert (out / "summary.md").read_text().endswith("my notes\n")


def test_a_folder_without_a_manifest_has_nothing_of_gyrobots(faulty_system, tmp_path,
                                                            capsys):
    """An older gyrobot's folder: --overwrite and --resume refuse the files they would
    replace, naming them and saying why; nothing is removed. Removing them (or another
    --out) is the way on."""
    path, _ = _one_case(faulty_system, tmp_path)
    out = tmp_path / "old"
    assert main(["run", str(path), "--out", str(out), "-q", "--executor", "serial",
                 "--case", "none"]) == 0
    (out / MANIFEST).unlink()  # as an older gyrobot left it
    before = {p: (out / p).read_bytes() for p in _files(out)}
    for flag in ("--overwrite", "--resume"):
        assert main(["run", str(path), "--out", str(out), "-q", "--executor", "serial",
                     "--case", "none", flag]) == 2
        msg = capsys.readouterr().err
        assert msg.startswith("error: refusing to replace ") and (
            f"(not in its manifest {MANIFEST}) (the folder has no {MANIFEST}: it was "
            f"written by an older gyrobot or by hand, and gyrobot replaces none of its "
            f"files): ") in msg, msg
        assert str(out / "summary.csv") in msg
        assert {p: (out / p).read_bytes() for p in _files(out)} == before


def test_a_torn_last_line_and_files_that_are_gone(tmp_path):
    m = open_manifest(tmp_path, run="r1")
    (tmp_path / "a.txt").write_text("a")
    m.wrote(tmp_path / "a.txt")
    (tmp_path / "b.txt").write_text("b")
    m.wrote(tmp_path / "b.txt")
    (tmp_path / "b.txt").unlink()
    with open(tmp_path / MANIFEST, "a") as f:
        f.write('{"file": "c.txt", "si')  # a kill in the middle of an append
    (tmp_path / "c.txt").write_text("c")
    m = open_manifest(tmp_path, run="r2")
    assert m.owns(tmp_path / "a.txt") and not m.owns(tmp_path / "c.txt")
    assert [e["file"] for e in _entries(tmp_path)] == ["a.txt"]  # compacted
    assert _entries(tmp_path)[0]["run"] == "r1"
    assert m.remove(tmp_path / "c.txt") is False and (tmp_path / "c.txt").exists()
    assert m.remove(tmp_path / "a.txt") is True and not (tmp_path / "a.txt").exists()
    assert m.rel(tmp_path.parent / "x") is None and m.rel(tmp_path / MANIFEST) is None


def test_a_killed_runs_temporary_stays_a_leftover_through_several_compactions(tmp_path):
    """A temporary listed by a killed run is still a leftover after the folder's manifest
    is opened (compacted) twice more: compaction kept the file but dropped its kind, so a
    resume that opened the folder twice left the half-written file behind."""
    from orchestrator.results.manifest import open_manifest

    m = open_manifest(tmp_path, "killed")
    tmp = tmp_path / ".part-0.parquet.abc.tmp"
    m.expect(tmp, "tmp")
    tmp.write_bytes(b"half a file")
    done = tmp_path / "done.parquet"
    m.expect(done)
    done.write_bytes(b"whole")
    open_manifest(tmp_path, "second")
    third = open_manifest(tmp_path, "third")
    assert third.leftovers() == [tmp]
    assert third.owns(done) and third.remove(tmp) and not tmp.exists()
