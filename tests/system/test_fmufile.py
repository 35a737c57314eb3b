"""orchestrator.system.fmufile: an FMU archive checked before anything is extracted or
loaded, on archives written here with zipfile (the entries, and so the expected names and
messages, are known by construction). The CLI-level cases (exit 2, nothing written) and
the run-time guard safe_extract on a real FMU: tests/acceptance/test_errors.py
(test_bad_fmu_file, test_path_traversal_refused_before_extraction)."""

import stat
import sys
import zipfile

import pytest

from orchestrator.errors import FMUArchiveError
from orchestrator.system.fmufile import (
    check_archive,
    fmi_version,
    platform_problem,
    read_model,
    safe_extract,
    unsafe_entries,
)

MD = '<?xml version="1.0"?><fmiModelDescription fmiVersion="{}" modelName="M"/>'


def archive(path, entries, symlinks=()):
    """A zip archive of ``entries`` (name -> text) and of symbolic links ``symlinks``."""
    with zipfile.ZipFile(path, "w") as z:
        for name, text in entries.items():
            z.writestr(name, text)
        for name in symlinks:
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, "../../etc/passwd")
    return path


def test_unsafe_entries_are_the_ones_outside_the_folder(tmp_path):
    fmu = archive(tmp_path / "m.fmu", {
        "modelDescription.xml": MD.format("2.0"), "resources/a.txt": "", "resources/..b": "",
        "../x": "", "a/../../y": "", "/abs": "", "C:/d": "", "b\\c": "", "ok/./z": ""},
        symlinks=["resources/link"])
    assert unsafe_entries(fmu) == ["../x", "a/../../y", "/abs", "C:/d", "b\\c",
                                   "resources/link"]


def test_check_archive_names_up_to_five_entries(tmp_path):
    assert check_archive(archive(tmp_path / "ok.fmu", {"modelDescription.xml": ""})) is None
    one = archive(tmp_path / "one.fmu", {"../x": ""})
    with pytest.raises(FMUArchiveError) as info:
        check_archive(one)
    assert str(info.value) == (f"{one}: refused, 1 archive entry would be extracted outside "
                               f"the FMU's folder (path traversal): '../x'")
    six = archive(tmp_path / "six.fmu", {f"../{k}": "" for k in "abcdef"})
    with pytest.raises(FMUArchiveError) as info:
        check_archive(six)
    assert str(info.value) == (f"{six}: refused, 6 archive entries would be extracted "
                               f"outside the FMU's folder (path traversal): '../a', '../b', "
                               f"'../c', '../d', '../e' ...")


def test_fmi_version_read_without_extracting(tmp_path):
    assert fmi_version(archive(tmp_path / "3.fmu", {"modelDescription.xml":
                                                    MD.format("3.0")})) == "3.0"
    bare = '<fmiModelDescription modelName="M"/>'
    assert fmi_version(archive(tmp_path / "q.fmu", {"modelDescription.xml": bare})) == "?"
    nested = archive(tmp_path / "n.fmu", {"m/modelDescription.xml": MD.format("2.0")})
    with pytest.raises(FMUArchiveError) as info:
        fmi_version(nested)
    assert str(info.value) == (f"cannot read FMU {nested}: not an FMU, the archive has no "
                               f"modelDescription.xml at its top level")
    broken = archive(tmp_path / "x.fmu", {"modelDescription.xml": "<fmiModelDescription"})
    with pytest.raises(FMUArchiveError, match=r"modelDescription\.xml is not valid XML"):
        fmi_version(broken)


def test_read_model_refuses_fmi_1_before_parsing(tmp_path):
    fmu = archive(tmp_path / "old.fmu", {"modelDescription.xml": MD.format("1.0")})
    assert read_model(fmu) == (None, f"{fmu} is an FMI 1.0 FMU; FMI 2.0 and 3.0 are "
                                     f"supported")


@pytest.mark.skipif(sys.platform != "linux", reason="the platform names are Linux's")
def test_platform_problem_names_the_binaries_found(tmp_path):
    import fmpy

    here = fmpy.platform  # linux64 on x86_64 Linux
    win = archive(tmp_path / "W.fmu", {"binaries/win64/M.dll": ""})
    assert platform_problem(win, "2.0", "M") == (
        f"W.fmu cannot run here: no binary for this platform ({here}) (binaries in the "
        f"FMU: win64)")
    other = archive(tmp_path / "O.fmu", {"binaries/win64/M.dll": "",
                                         f"binaries/{here}/Other.so": ""})
    assert platform_problem(other, "2.0", "M") == (
        f"O.fmu cannot run here: no binaries/{here}/M.so (binaries in the FMU: "
        f"{', '.join(sorted([here, 'win64']))})")
    ok = archive(tmp_path / "K.fmu", {f"binaries/{here}/M.so": ""})
    assert platform_problem(ok, "2.0", "M") is None
    empty = archive(tmp_path / "E.fmu", {"modelDescription.xml": ""})
    assert platform_problem(empty, "2.0", "M").endswith("(binaries in the FMU: none)")


def test_safe_extract_writes_what_a_run_reads(tmp_path):
    """modelDescription.xml, resources/ and this platform's binaries (FMI 2.0 and 3.0
    names), byte for byte; not the documentation, sources, icons, extra/ and other
    platforms' binaries (FMI 3.0 section 2.5)."""
    import fmpy

    here2, here3 = f"binaries/{fmpy.platform}", f"binaries/{fmpy.platform_tuple}"
    kept = {"modelDescription.xml": MD.format("2.0"), "resources/y.txt": "y",
            "resources/sub/deep.bin": "\x00\x01", f"{here2}/M.so": "elf2",
            f"{here2}/libdep.so": "dep", f"{here3}/M.so": "elf3"}
    dropped = {"binaries/win64/M.dll": "mz", "binaries/x86_64-windows/M.dll": "mz",
               "documentation/index.html": "<p/>", "sources/model.c": "int x;",
               "extra/org.x/file.csv": "1", "icons/icon.png": "png", "model.png": "png",
               "binariesX/M.so": "no", "resourcesY/a": "no"}
    fmu = archive(tmp_path / "m.fmu", {**kept, **dropped})
    out = tmp_path / "out"
    assert safe_extract(fmu, out) == str(out)
    written = {str(p.relative_to(out)): p.read_text() for p in out.rglob("*") if p.is_file()}
    assert written == kept


@pytest.mark.parametrize("entries", [{"resources/ok.txt": "", "../evil.txt": "x"},
                                     {"resources/ok.txt": "", "resources/link": None}])
def test_safe_extract_refuses_before_writing_anything(tmp_path, entries):
    links = [n for n, text in entries.items() if text is None]
    fmu = archive(tmp_path / "bad.fmu", {n: t for n, t in entries.items() if t is not None},
                  symlinks=links)
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(FMUArchiveError, match="path traversal"):
        safe_extract(fmu, out)
    assert list(out.iterdir()) == [] and not (tmp_path / "evil.txt").exists()


def test_fmpy_validation_runs_once_per_content_and_read_model_once_per_path(tmp_path,
                                                                           monkeypatch):
    """fmpy's problems are a function of the archive's bytes: the same FMU at another path
    (extracted again from an SSP archive at each load) is not validated again, and a file
    with other bytes is; read_model's result names its file, so it is read per path."""
    import fmpy.validation

    from orchestrator.system.fmufile import fmpy_problems

    monkeypatch.setenv("GYROBOT_CACHE_DIR", str(tmp_path / "cache"))  # its fake problems
    seen = []
    monkeypatch.setattr(fmpy.validation, "validate_fmu",
                        lambda path: seen.append(path) or [f"problem of {len(seen)}"])
    one = archive(tmp_path / "one.fmu", {"modelDescription.xml": MD.format("1.0")})
    (tmp_path / "copy").mkdir()
    copy = tmp_path / "copy" / "one.fmu"
    copy.write_bytes(one.read_bytes())
    other = archive(tmp_path / "other.fmu", {"modelDescription.xml": MD.format("1.0"),
                                             "resources/x.txt": "x"})
    assert fmpy_problems(one) == ["problem of 1"]
    assert fmpy_problems(copy) == ["problem of 1"]  # the same bytes: not validated again
    assert fmpy_problems(other) == ["problem of 2"]
    assert seen == [str(one), str(other)]
    # read_model: per path (its message names the file it read)
    assert str(one) in read_model(one)[1] and str(copy) in read_model(copy)[1]
