"""Shared fixtures: FMUs built once per test session into a temporary folder.

Every test, and every gyrobot process a test starts, builds gyrobot's components into one
session folder (never the developer's build/): ``$GYROBOT_FMU_DIR`` is set to it for the
session (FMI 3.0 builds in its ``fmi3/``, ``$GYROBOT_FMU3_DIR``, where a system's
``fmu_dir=`` puts them too), so each component is built once per FMI version. gyrobot's
cache folder (fmpy's validation results: ``$GYROBOT_CACHE_DIR``) is a session folder too,
so that no test reads a result another session (or the developer) stored.

The master's own fixtures: small pythonfmu FMUs built once per session (``fixture_fmu``).

pythonfmu declares no output dependencies (an FMI 2.0 importer must then assume every
output depends on every input); :func:`_declare_dependencies` writes the true ones into
the fixture's modelDescription.xml so the master sees which outputs feed through. The
fixtures still fail fmpy validation (no InitialUnknowns), so tests load them with
``validate: false``.
"""

import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from fmus.builder.build import build_fmu

_SESSION_FOLDERS: list[Path] = []


def pytest_configure(config):
    if not os.environ.get("GYROBOT_FMU_DIR"):
        folder = Path(tempfile.mkdtemp(prefix="gyrobot_test_fmus_"))
        _SESSION_FOLDERS.append(folder)
        os.environ["GYROBOT_FMU_DIR"] = str(folder)
    os.environ.setdefault("GYROBOT_FMU3_DIR", str(Path(os.environ["GYROBOT_FMU_DIR"]) / "fmi3"))
    if not os.environ.get("GYROBOT_CACHE_DIR"):  # not the developer's, unless set
        cache = Path(tempfile.mkdtemp(prefix="gyrobot_test_cache_"))
        _SESSION_FOLDERS.append(cache)
        os.environ["GYROBOT_CACHE_DIR"] = str(cache)
    config.addinivalue_line("markers", f"{DASK_MARKER}: the test asks for the dask_cluster "
                                       "fixture at run time (it runs with its other users)")


def pytest_unconfigure(config):
    for folder in _SESSION_FOLDERS:
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="session")
def fmu_dir():
    """The session-wide folder of built FMUs (``$GYROBOT_FMU_DIR``; see the docstring)."""
    return Path(os.environ["GYROBOT_FMU_DIR"])


@pytest.fixture(scope="session")
def fmu3_dir():
    """The session-wide folder of FMI 3.0 builds (``$GYROBOT_FMU3_DIR``)."""
    return Path(os.environ["GYROBOT_FMU3_DIR"])


#: the Dask cluster of the tests that use ``dask_cluster`` (started by the first, closed
#: after the last: :func:`pytest_collection_modifyitems`, :func:`pytest_runtest_teardown`)
_DASK = {"cluster": None, "close_after": None}

#: the workers of ``dask_cluster``: two, so that the Dask Ctrl-C / --resume test
#: (acceptance/test_errors.py) stops two cases running at once, as the processes
#: executor's does. One would save 3.6 s of CPU (the four users alone, one run each,
#: 2026-12-17, load 3-4: 17.7 s with two, 14.1 s with one; helper procs9), but then no
#: test would run two Dask cases at the same time.
DASK_WORKERS = 2

#: the marker of a test that asks for ``dask_cluster`` at run time
#: (``request.getfixturevalue``, e.g. only for its parameter "dask")
DASK_MARKER = "dask_cluster"


def _uses_dask(item) -> bool:
    return DASK_MARKER in getattr(item, "fixturenames", ()) or \
        item.get_closest_marker(DASK_MARKER) is not None


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session, config, items):
    """Run the users of ``dask_cluster`` (they ask for it, or are marked ``dask_cluster``)
    last, one after the other in their collected order, so that one cluster serves them
    all and never idles: it is started by the first and closed after the last (a
    module's other tests and its module fixtures are set up again for its moved tests
    where they need them). Before, in the suite's order, one cluster served
    acceptance/test_errors.py and another robust/test_sweeps.py and
    sweep/test_executors.py, idling through the 135 tests between them
    (docs/benchmarks.md, issue 17, ninth sitting)."""
    users = [it for it in items if _uses_dask(it)]
    if users:
        keep = [it for it in items if not _uses_dask(it)]
        items[:] = keep + users
        _DASK["close_after"] = users[-1].nodeid


@pytest.fixture
def dask_cluster(request):
    """A local Dask cluster (:data:`DASK_WORKERS` worker processes, 1 thread each) shared by the
    Dask tests, which run in a row at the end of the session
    (:func:`pytest_collection_modifyitems`): started by the first that asks for it, closed
    after the last. Its costs (2026-12-17): about 0.8 s of CPU to start per worker, about
    as much again once a worker imports gyrobot for its first case, and, idle, about
    0.12-0.2 s of CPU per second of wall time (scheduler, nannies and workers keep
    ticking; 0.05 s since their event loops tick every second, LOCAL_CLUSTER_CONFIG: the
    whole process tree, this process's scheduler and nannies included, 2026-12-17); a
    session-long one that idled from acceptance/test_errors.py to the end cost 75 s of
    CPU in a 17-minute loaded run (docs/benchmarks.md, issue 17)."""
    if not _uses_dask(request.node):
        pytest.fail(f"{request.node.nodeid} asks for dask_cluster at run time: mark it "
                    f"(or its parameter) with pytest.mark.{DASK_MARKER}, so that it runs "
                    f"with the cluster's other users")
    if _DASK["cluster"] is None:
        import dask
        from distributed import LocalCluster

        from orchestrator.sweep.executors import LOCAL_CLUSTER_CONFIG

        # as gyrobot's own local cluster: no statistical profiler in the workers (nothing
        # here reads it; the nannies pass the setting on to their workers)
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            _DASK["cluster"] = LocalCluster(n_workers=DASK_WORKERS, threads_per_worker=1,
                                            processes=True, dashboard_address=None)
    return _DASK["cluster"]


def _close_dask() -> None:
    cluster, _DASK["cluster"] = _DASK["cluster"], None
    if cluster is not None:
        cluster.close()


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item, nextitem):
    """Close the Dask cluster after its last user (after that test's own fixtures'
    tear-down: trylast)."""
    if item.nodeid == _DASK["close_after"]:
        _close_dask()


def pytest_sessionfinish(session, exitstatus):
    _close_dask()  # a run stopped early (-x, Ctrl-C)


@pytest.fixture(scope="session")
def built_fmu(fmu_dir):
    """``built_fmu("gyroscope")`` -> path of that component's FMU, built on first use."""

    def build(name):
        return build_fmu(name, fmu_dir)

    return build


# fmpy's native logger proxy keeps ONE global pointer to the Python logger registered
# last (fmpy.logging.addLoggerProxy). A test that passes its own logger (simulate_fmu(
# logger=...)) leaves that pointer to a callback that is freed after the test; a later FMU
# on fmpy's default callbacks would then call freed memory. After every test, point the
# proxy back at a logger that lives as long as the session.
def _immortal_callbacks():
    from ctypes import byref

    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
        printLogMessage,
    )
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(printLogMessage)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks, lambda: addLoggerProxy(byref(callbacks))


_CALLBACKS, _RESTORE_LOGGER_PROXY = _immortal_callbacks()


@pytest.fixture(autouse=True)
def _restore_fmpy_logger_proxy():
    yield
    _RESTORE_LOGGER_PROXY()


# -- the master's pythonfmu fixtures (tests/fixtures/) ------------------------------


FIXTURES = Path(__file__).parent / "fixtures"

#: fixture script -> {output: [inputs it depends on directly]}
DEPENDENCIES = {
    "ramp_integrator.py": {"y": [], "count": []},
    "gain.py": {"y": ["u"], "echo": []},
    "stepped_gain.py": {"y": ["u"]},
}
#: fixture script -> pythonfmu's model options it is built with
OPTIONS = {"stepped_gain.py": {"canGetAndSetFMUstate": True}}


def _declare_dependencies(fmu: Path, deps: dict) -> None:
    with zipfile.ZipFile(fmu) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = ET.fromstring(items["modelDescription.xml"])
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(variables)}
    for unknown in root.find("ModelStructure").find("Outputs"):
        name = variables[int(unknown.get("index")) - 1].get("name")
        unknown.set("dependencies", " ".join(index[d] for d in deps[name]))
    items["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in items.items():
            z.writestr(name, data)


@pytest.fixture(scope="session")
def fixture_fmu(tmp_path_factory):
    """``fixture_fmu("gain.py")`` -> path of that fixture's FMU, built on first use."""
    from pythonfmu.builder import FmuBuilder

    out = tmp_path_factory.mktemp("fixture_fmus")
    built = {}

    def build(script):
        if script not in built:
            path = Path(FmuBuilder.build_FMU(FIXTURES / script, dest=out / Path(script).stem,
                                             **OPTIONS.get(script, {})))
            _declare_dependencies(path, DEPENDENCIES[script])
            built[script] = path
        return built[script]

    return build
