"""A run of pythonfmu FMUs in a process leaves that process's ``import pythonfmu`` on the
installed package, not on the copy an FMU ships in its resources/ (which has no builder
binaries): a pythonfmu.FmuBuilder used afterwards in the same process (a notebook that
runs a system, then exports its own FMU; benchmarks/bench_fmi_cost.py) builds FMUs with
their binaries (orchestrator.cosim.fmi2.import_host_exporter). In a fresh interpreter,
which has imported neither."""

import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import json, sys, zipfile
from orchestrator import load_system, run_system

assert "pythonfmu" not in sys.modules
system = load_system(sys.argv[1], overrides={"simulation.stop": 0.001,
                                             "record.interval": 0.001})
assert run_system(system).ok  # in this process: four pythonfmu instances
import pythonfmu
from pythonfmu import FmuBuilder

fmu = FmuBuilder.build_FMU(sys.argv[2], dest=sys.argv[3])
print(json.dumps({"pythonfmu": pythonfmu.__file__,
                  "binaries": sorted(n for n in zipfile.ZipFile(fmu).namelist()
                                     if n.startswith("binaries/"))}))
"""


def test_a_run_leaves_the_installed_pythonfmu_imported(built_fmu, tmp_path):
    for name in ("reference", "gyroscope", "robot", "controller"):
        built_fmu(name)  # the session's builds, which the built-in names resolve to
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(ROOT / "experiments" / "closed_loop_circle.yaml"),
         str(ROOT / "benchmarks" / "null_fmu" / "nullslave.py"), str(tmp_path)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    # the installed package's file (not this process's pythonfmu.__file__: the suite's
    # in-process runs may have imported an FMU's copy here)
    installed = importlib.metadata.distribution("pythonfmu").locate_file(
        "pythonfmu/__init__.py")
    assert Path(got["pythonfmu"]) == Path(installed)
    assert "binaries/linux64/NullSlave.so" in got["binaries"]
