"""Hostile input and the output folder (issue 14): names that are paths, unbounded
values in messages, problem lists, oversized or odd FMUs and YAML files, log floods, the
umask, --format both as a set, the folder's lock, temporary files gyrobot did not write,
export-ssp's target."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from orchestrator.cli.main import main
from orchestrator.errors import ConfigError, OutputError
from orchestrator.system import fmufile
from orchestrator.system.schema import parse_config
from orchestrator.system.structs import MAX_SHOWN
from orchestrator.system.yamlio import load_yaml_text, read_yaml

_SYSTEM = {"components": {"r": {"fmu": "robot"}}, "simulation": {"stop": 1.0, "step": 0.1}}


@pytest.mark.parametrize("name", ["../../x", "/abs/path", "a/b", "..", "a\\b", "C:x"])
def test_a_name_is_a_file_stem_only(name):
    with pytest.raises(ConfigError) as info:
        parse_config({**_SYSTEM, "name": name})
    assert info.value.problems == [("name", f"{name!r} is not a file name: the name of the "
                                            f"result files must not hold a path separator, "
                                            f"be '.' or '..', or be a path")]
    assert parse_config({**_SYSTEM, "name": "ok_name-2"}).name == "ok_name-2"


def test_an_alias_bomb_is_not_printed_whole():
    levels = ['a: &a ["xxxxxxxx", "xxxxxxxx", "xxxxxxxx", "xxxxxxxx", "xxxxxxxx", '
              '"xxxxxxxx", "xxxxxxxx", "xxxxxxxx"]']
    for i, k in enumerate("bcde"):
        prev = "abcd"[i]
        levels.append(f"{k}: &{k} [" + ", ".join([f"*{prev}"] * 8) + "]")
    text = "\n".join(levels) + ("\ncomponents: {r: {fmu: robot}}\n"
                                "simulation: {stop: *e, step: 0.1}\n")
    assert len(text) < 700
    with pytest.raises(ConfigError) as info:
        parse_config(load_yaml_text(text))
    (msg,) = [m for loc, m in info.value.problems if loc == "simulation.stop"]
    full = len(repr(load_yaml_text(text)["e"]))  # 8**5 strings: about 400 kB
    assert full > 300_000 and len(msg) < MAX_SHOWN + 200
    assert msg.endswith(f"... ({full} characters))")


def test_problem_lists_are_capped():
    exc = ConfigError([(f"k{i}", "bad") for i in range(3000)], "big.yaml")
    lines = str(exc).splitlines()
    assert lines[0] == "big.yaml: 3000 problem(s) in the system description:"
    assert len(lines) == 52 and lines[50] == "  k49: bad"
    assert lines[51] == "  ... and 2950 more problem(s)"


def test_non_regular_yaml_files_are_refused(tmp_path):
    fifo = tmp_path / "f.yaml"
    os.mkfifo(fifo)
    for path, what in [("/dev/zero", "not a regular file (a FIFO, a device, a socket)"),
                       (fifo, "not a regular file (a FIFO, a device, a socket)"),
                       (tmp_path, "a directory")]:
        with pytest.raises(ConfigError) as info:
            read_yaml(path)
        assert info.value.problems == [("", f"{what}: a system or experiment is a YAML file")]
    done = subprocess.run([os.path.join(os.path.dirname(sys.executable), "gyrobot"),
                           "validate", "/dev/zero"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and "not a regular file" in done.stderr


def _rezip(src, dst, md_edit=None, extra=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml" and md_edit:
                data = md_edit(data.decode()).encode()
            z.writestr(info.filename, data)
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return dst


def test_size_caps_each_with_its_own_error(faulty_fmu, tmp_path, monkeypatch):
    md_size = zipfile.ZipFile(faulty_fmu).getinfo("modelDescription.xml").file_size
    monkeypatch.setattr(fmufile, "MAX_MODEL_DESCRIPTION", md_size - 1)
    assert fmufile.size_problem(faulty_fmu) == (
        f"{faulty_fmu}: refused, its modelDescription.xml is {md_size} bytes uncompressed, "
        f"more than the 0 MiB gyrobot reads")
    monkeypatch.setattr(fmufile, "MAX_MODEL_DESCRIPTION", 64 * 2**20)
    bomb = _rezip(faulty_fmu, tmp_path / "bomb.fmu", extra={"resources/zeros": b"\0" * 2**21})
    monkeypatch.setattr(fmufile, "MAX_EXTRACTED", 2**20)
    total = sum(i.file_size for i in zipfile.ZipFile(bomb).infolist())
    assert os.path.getsize(bomb) < 2**16 < total  # a small file, a large extraction
    with pytest.raises(Exception) as info:
        fmufile.check_archive(bomb)
    assert str(info.value) == (f"{bomb}: refused, the archive would extract to {total} "
                               f"bytes, more than the 0 GiB gyrobot extracts")
    model, problem = fmufile.read_model(bomb)
    assert model is None and problem == str(info.value)


def test_a_model_identifier_holding_a_path_is_refused(faulty_fmu, tmp_path):
    evil = _rezip(faulty_fmu, tmp_path / "evil.fmu",
                  md_edit=lambda t: t.replace('modelIdentifier="faulty"',
                                              'modelIdentifier="../../tmp/faulty"'))
    model, problem = fmufile.read_model(evil)
    assert model is None and problem == (f"{evil}: refused, its modelIdentifier "
                                         f"'../../tmp/faulty' is not a file name (a path "
                                         f"would load a library from outside the FMU)")


def test_log_messages_are_capped_and_spill_to_a_file(tmp_path):
    from orchestrator.cosim import fmulog

    spill = tmp_path / "run.log"
    fmulog.spill_to(spill)
    try:
        sink = []
        key = fmulog.new_sink(sink)
        cap = fmulog.MAX_MESSAGE_CHARS
        fmulog.fmi2_message(key, b"r", 1, b"flood", b"y" * (3 * cap))
        for i in range(600):
            fmulog.fmi2_message(key, b"r", 0, b"info", f"m{i}".encode())
        fmulog.drop_sink(key)
    finally:
        fmulog.spill_to(None)
    assert len(sink) == fmulog.MAX_MESSAGES + 1
    assert sink[0][2] == "y" * cap + f"... (cut: {3 * cap} characters; all of it in {spill})"
    assert sink[-1] == (0, "gyrobot", f"more than 500 messages: the further ones are not "
                                      f"kept here; all of it in {spill}")
    lines = spill.read_text().splitlines()
    assert lines[0] == "[warning] flood: " + "y" * (3 * cap)
    assert lines[1:] == [f"[ok] info: m{i}" for i in range(499, 600)]


def test_a_flooding_fmu_keeps_memory_bounded(faulty_system, tmp_path):
    from orchestrator import load_system
    from orchestrator.cosim import fmulog
    from orchestrator.cosim.isolated import run_isolated

    spill = tmp_path / "flood.log"
    fmulog.spill_to(spill)
    try:
        res = run_isolated(load_system(faulty_system("flood", at=0.0, stop=0.2)))
    finally:
        fmulog.spill_to(None)
    assert res.ok and len(res.messages["robot"]) == 4  # a 1 MiB message per step
    assert all(len(text) < fmulog.MAX_MESSAGE_CHARS + 300  # + the note
               for _, _, text in res.messages["robot"])
    assert spill.stat().st_size > 4 * 2**20


def test_files_get_the_umask_and_both_formats_are_one_set(tmp_path, monkeypatch):
    import numpy as np

    from orchestrator.cosim.execution import RunResult
    from orchestrator.results import writers

    res = RunResult("ok", {"time": np.arange(3.0)}, None, {"status": "ok"})
    old = os.umask(0o027)
    try:
        paths = writers.write_result(res, tmp_path, "r", "both")
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.meta.json", "r.parquet"]
    assert {p.stat().st_mode & 0o777 for p in tmp_path.iterdir()} == {0o640}
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken(result, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writers, "write_parquet", broken)
    res2 = RunResult("ok", {"time": np.arange(5.0)}, None, {"status": "ok"})
    with pytest.raises(OSError):
        writers.write_result(res2, tmp_path, "r", "both")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # none replaced
    assert [p.name for p in paths] == ["r.csv", "r.parquet"]


def test_a_second_run_on_a_folder_is_refused(tmp_path):
    from orchestrator.results.output import lock

    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\n"
                               "from orchestrator.results.output import lock\n"
                               f"lock({str(tmp_path)!r}); print('locked', flush=True)\n"
                               "time.sleep(30)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError) as info:
            lock(tmp_path)
        assert str(info.value) == (f"another gyrobot run is writing to {tmp_path}: wait "
                                   f"for it to end, or choose another --out")
    finally:
        holder.kill()
        holder.wait()
    assert list(tmp_path.iterdir()) == []  # the lock leaves no file


def test_temporary_files_gyrobot_did_not_write_stay(tmp_path):
    from orchestrator.sweep.store import ResultStore

    (tmp_path / ".mine.tmp").write_text("the user's")
    (tmp_path / ".summary.csv.mine.tmp").write_text("the user's, named as gyrobot's")
    ResultStore(tmp_path).manifest.expect(tmp_path / ".summary.csv.abc.tmp", "tmp")
    (tmp_path / ".summary.csv.abc.tmp").write_text("a killed run's (in the manifest)")
    ResultStore(tmp_path).prepare({}, resume=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".gyrobot-manifest.jsonl", ".mine.tmp", ".summary.csv.mine.tmp"]


def test_export_ssp_refuses_its_inputs_and_existing_files(faulty_system, faulty_fmu, tmp_path,
                                                         capsys):
    src = faulty_system("none")
    assert main(["export-ssp", str(src), "-o", str(src)]) == 2
    assert "refused, it is an input of this export" in capsys.readouterr().err
    assert main(["export-ssp", str(src), "-o", str(faulty_fmu)]) == 2
    out = tmp_path / "x.ssp"
    assert main(["export-ssp", str(src), "-o", str(out)]) == 0
    first = out.read_bytes()
    assert main(["export-ssp", str(src), "-o", str(out)]) == 2
    assert f"-o {out} exists: pass --overwrite" in capsys.readouterr().err
    assert out.read_bytes() == first
    assert main(["export-ssp", str(src), "-o", str(out), "--overwrite"]) == 0
    shutil.copy(faulty_fmu, tmp_path / "keep.fmu")


def test_overwrite_removes_only_what_gyrobot_wrote(faulty_system, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from orchestrator import load_experiment, run_experiment
    from tests.robust.test_sweeps import _experiment

    path = _experiment(faulty_system, tmp_path)
    exp = load_experiment(path)
    exp.cases[:] = exp.cases[:1]
    out = tmp_path / "out"
    run_experiment(exp, out_dir=out, executor="serial", plots=False)
    cid = exp.cases[0].id
    assert (out / "timeseries" / f"case={cid}" / "part-0.parquet").is_file()
    (out / "timeseries" / "case=mine").mkdir()
    (out / "timeseries" / "case=mine" / "part-0.parquet").write_bytes(b"not gyrobot's")
    pq.write_table(pa.table({"x": [1]}), out / "summary_parts" / "mine.parquet")
    (out / "timeseries" / f"case={cid}" / "notes.txt").write_text("the user's")
    exp = load_experiment(path)
    exp.cases[:] = exp.cases[:1]
    run_experiment(exp, out_dir=out, executor="serial", plots=False)  # = --overwrite
    assert (out / "timeseries" / "case=mine" / "part-0.parquet").read_bytes() == b"not gyrobot's"
    assert (out / "summary_parts" / "mine.parquet").is_file()
    assert (out / "timeseries" / f"case={cid}" / "notes.txt").read_text() == "the user's"


def test_a_library_that_cannot_load_keeps_the_os_reason_and_the_cwd(faulty_system, tmp_path,
                                                                     monkeypatch):
    """The FMU's binary needs a library that is not there: the message carries the
    dynamic loader's reason; fmpy's chdir into the binaries folder is undone."""
    from orchestrator import load_system, run_system
    from tests.robust.conftest import FMI_HEADERS, HERE

    lib_dir = tmp_path / "lib"
    lib_dir.mkdir()
    (lib_dir / "m.c").write_text("int gyro_missing_fn(void) { return 1; }\n")
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(lib_dir / "libgyromissing.so"),
                    str(lib_dir / "m.c")], check=True)
    so = tmp_path / "faulty.so"
    subprocess.run(["cc", "-std=c99", "-D_DEFAULT_SOURCE", "-shared", "-fPIC", "-I",
                    str(FMI_HEADERS), "-o", str(so), str(HERE / "faulty.c"),
                    "-Wl,--no-as-needed", f"-L{lib_dir}", "-lgyromissing"], check=True)
    (lib_dir / "libgyromissing.so").unlink()
    fmu = tmp_path / "missing.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(HERE / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/faulty.so")
    from orchestrator.cosim.isolated import run_isolated

    path = faulty_system("none", fmu=fmu)
    monkeypatch.chdir(tmp_path)
    for run in (run_system, run_isolated):
        res = run(load_system(path))
        assert res.status == "failed" and res.message.startswith(
            "robot: load the FMU's shared library at t=0 s returned fatal: Exception: Failed "
            "to load shared library ")
        assert res.message.endswith("libgyromissing.so: cannot open shared object file: No "
                                    "such file or directory")
        assert os.getcwd() == str(tmp_path)


def test_an_environment_failure_is_run_again_by_resume(faulty_system, tmp_path, monkeypatch):
    import errno

    from orchestrator import load_experiment, run_experiment
    from orchestrator.cosim import isolated
    from tests.robust.test_sweeps import _experiment

    path = _experiment(faulty_system, tmp_path)

    def full_disk(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    def first():
        exp = load_experiment(path)
        exp.cases[:] = exp.cases[:2]
        return exp

    with monkeypatch.context() as m:
        m.setattr(isolated, "run_supervised", full_disk)
        res = run_experiment(first(), out_dir=tmp_path / "o", executor="serial", plots=False)
    assert list(res.summary["message"]) == [
        "environment error: OSError: [Errno 28] No space left on device"] * 2
    again = run_experiment(first(), out_dir=tmp_path / "o", executor="serial", plots=False,
                           resume=True)
    assert len(again.ran) == 2 and list(again.summary["status"]) == ["ok", "failed"]


def test_non_regular_files_named_as_fmu_are_refused(tmp_path):
    from orchestrator import load_system

    fifo = tmp_path / "f.fmu"
    os.mkfifo(fifo)
    for fmu, what in [("/dev/zero", "not a regular file (a FIFO, a device)"),
                      (str(fifo), "not a regular file (a FIFO, a device)"),
                      (str(tmp_path), "a directory")]:
        with pytest.raises(ConfigError) as info:
            load_system({**_SYSTEM, "components": {"r": {"fmu": fmu}}})
        assert info.value.problems == [("components.r.fmu",
                                        f"{fmu} is {what}: an FMU is a zip file")]


def test_malformed_ssp_numbers_exit_2_naming_the_attribute(faulty_system, tmp_path, capsys):
    out = tmp_path / "x.ssp"
    assert main(["export-ssp", str(faulty_system("none")), "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    ssd = entries["SystemStructure.ssd"].decode()
    assert 'stopTime="1.0"' in ssd
    entries["SystemStructure.ssd"] = ssd.replace('stopTime="1.0"', 'stopTime="1,0e"').encode()
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    capsys.readouterr()
    assert main(["validate", str(bad)]) == 2
    assert "ssd:DefaultExperiment@stopTime: '1,0e' is not a number" in capsys.readouterr().err
