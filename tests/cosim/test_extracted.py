"""orchestrator.cosim.extracted: one extracted copy per FMU file and content, per process."""

import os
import zipfile
from pathlib import Path

import pytest

from orchestrator.cosim import extracted


@pytest.fixture()
def archive(tmp_path):
    path = tmp_path / "x.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        z.writestr("resources/data.txt", "one")
    extracted.clear()
    yield path
    extracted.clear()


def test_extracted_once_per_content_and_removed_by_clear(archive):
    first = extracted.extracted_dir(archive)
    assert (Path(first) / "resources" / "data.txt").read_text() == "one"
    assert extracted.extracted_dir(str(archive)) == first  # the same file: no new copy
    with zipfile.ZipFile(archive, "w") as z:  # rebuilt at the same path: a new copy
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        z.writestr("resources/data.txt", "two!")
    os.utime(archive, ns=(1, 1))
    second = extracted.extracted_dir(archive)
    assert second != first and (Path(second) / "resources" / "data.txt").read_text() == "two!"
    extracted.clear()
    assert not Path(first).exists() and not Path(second).exists()


def test_repeated_runs_share_one_extraction(fixture_fmu, monkeypatch):
    """run_system twice on one system: safe_extract once per FMU file."""
    import yaml

    from orchestrator import load_system, run_system
    from orchestrator.system import fmufile
    from tests.systems import loop_system

    system = load_system(yaml.safe_load(yaml.safe_dump(loop_system(fixture_fmu, stop=0.1))))
    extracted.clear()
    calls = []
    real = fmufile.safe_extract
    monkeypatch.setattr(fmufile, "safe_extract",
                        lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    first, second = run_system(system), run_system(system)
    assert first.ok and second.ok and len(calls) == 2  # two FMU files, each once
    assert first.dataframe.equals(second.dataframe)


def _python(code: str) -> list[str]:
    """The words a fresh ``python -c code`` prints (it must exit 0)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def test_clean_up_registered_without_importing_multiprocessing(archive):
    """A run's process does not import multiprocessing to register the clean-up; a
    process that has it (every multiprocessing child does, and skips atexit) gets the
    finalizer too, and both remove the folder."""
    folder, imported = _python(
        "import sys, atexit; from orchestrator.cosim import extracted; "
        f"d = extracted.extracted_dir({str(archive)!r}); "
        "print(d, 'multiprocessing' in sys.modules)")
    assert imported == "False" and not Path(folder).exists()  # removed at exit
    folder, exists = _python(
        "import multiprocessing, os; from multiprocessing import util; "
        "from orchestrator.cosim import extracted; "
        f"d = extracted.extracted_dir({str(archive)!r}); print(d, flush=True); "
        "util._run_finalizers(0); print(os.path.exists(d)); os._exit(0)")
    assert exists == "False" and not Path(folder).exists()  # os._exit: atexit never ran
