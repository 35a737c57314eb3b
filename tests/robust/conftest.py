"""The faulty C FMU of the robustness tests, compiled once per session.

``faulty_fmu/faulty.c`` is an FMI 2.0 Co-Simulation FMU whose Integer parameter ``mode``
chooses a fault (segfault, abort, exit(0), a hang in doStep / terminate / freeInstance /
exitInitializationMode, a busy loop in doStep (at once or after a 1 s sleep), a segfault
in freeInstance after a complete run, a log flood; the source's header lists them) and
whose Real parameter ``at`` [s] the time from which a doStep fault fires. It is built
with the system C compiler against fmpy's FMI 2.0 headers, as tests/interop does; a
missing compiler fails, never skips.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import textwrap
import zipfile
from pathlib import Path

import fmpy
import pytest

HERE = Path(__file__).resolve().parent / "faulty_fmu"
FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"

#: the faults of faulty.c by name (its ``mode`` parameter)
MODES = {"none": 0, "segfault": 1, "abort": 2, "exit": 3, "hang_step": 4,
         "hang_terminate": 5, "hang_free": 6, "crash_free": 7, "flood": 8,
         "crash_terminate": 9, "hang_init": 10,
         "busy_step": 11, "busy_step_late": 12}


def build_faulty(folder: Path) -> Path:
    """Compile faulty.c and zip it with its modelDescription.xml into ``folder``."""
    cc = shlex.split(os.environ.get("CC", "")) or [shutil.which("cc") or shutil.which("gcc")]
    if cc[0] is None:
        pytest.fail("no C compiler ($CC, cc, gcc): the robustness tests need one")
    lib = folder / "faulty.so"
    cmd = [*cc, "-std=c99", "-D_DEFAULT_SOURCE", "-O1", "-Wall", "-Werror", "-shared",
           "-fPIC", "-I", str(FMI_HEADERS), "-o", str(lib), str(HERE / "faulty.c")]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.fail(f"compiling the faulty FMU failed:\n{' '.join(cmd)}\n{done.stderr}")
    fmu = folder / "faulty.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(HERE / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/faulty.so")
    return fmu


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    """The faulty FMU's path (built once per session)."""
    return build_faulty(tmp_path_factory.mktemp("faulty_fmu"))


@pytest.fixture
def faulty_system(faulty_fmu, tmp_path):
    """``faulty_system(mode, at=0.35, stop=1.0, step=0.05)`` -> a system YAML of the
    faulty FMU alone (instance ``robot``, its output recorded) in ``tmp_path``; ``fmu``:
    another build of it."""

    def make(mode: str, at: float = 0.35, stop: float = 1.0, step: float = 0.05,
             name: str = "faulty", extra: str = "", fmu: Path | None = None) -> Path:
        path = tmp_path / f"{name}.yaml"
        path.write_text(textwrap.dedent(f"""\
            name: {name}
            components:
              robot:
                fmu: {fmu or faulty_fmu}
                parameters: {{mode: {MODES[mode]}, at: {at}}}
            simulation: {{start: 0.0, stop: {stop}, step: {step}}}
            record: {{variables: ["robot.y"]}}
            """) + extra)
        return path

    return make
