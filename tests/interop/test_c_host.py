"""gyrobot's FMUs in a host that is not Python, with the environment of
``orchestrator.host_env`` (whose own tests are in tests/test_host_env.py).

``c_host/fmi2_host.c`` (a minimal FMI 2.0 Co-Simulation host) is compiled once per session
with the system C compiler and run, with the environment of ``host_environment()``, on
the built Gyroscope and Robot FMUs. Its CSV (every number printed with %.17g) must equal,
bit for bit, fmpy's ``FMU2Slave`` driven through the same call sequence; the robot's
trajectory is also checked against the exact arc of a unicycle with constant inputs, and
the gyroscope's against scipy's ``solve_ivp`` of eq 2 written out here.

Without ``LD_PRELOAD`` the host's ``dlopen`` of the FMU binary fails ("undefined symbol:
_Py_NoneStruct"; exit 3); with a wrong ``PYTHONHOME`` the embedded interpreter aborts its
start-up ("Fatal Python error"). No test here is skipped: a missing C compiler fails.
"""

from __future__ import annotations

import csv
import io
import math
import os
import shlex
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from scipy.integrate import solve_ivp

from orchestrator.host_env import host_environment
from orchestrator.system.fmufile import fmpy_problems

C_SOURCE = Path(__file__).resolve().parent / "c_host" / "fmi2_host.c"
FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
#: variables that must not leak from the test's own environment into the host's
_HOST_VARS = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")


# -- fixtures ------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """The C host, compiled once per session (fails loudly without a compiler)."""
    cc = shlex.split(os.environ.get("CC", "")) or [shutil.which("cc") or shutil.which("gcc")]
    if cc[0] is None:
        pytest.fail("no C compiler: neither $CC, cc nor gcc is available; the non-Python host "
                    "test needs one (Debian/Ubuntu: apt-get install gcc)")
    header = FMI_HEADERS / "fmi2FunctionTypes.h"
    assert header.is_file(), f"fmpy no longer ships the FMI 2.0 headers ({header} is missing)"
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    cmd = [*cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(FMI_HEADERS),
           "-o", str(exe), str(C_SOURCE), "-ldl"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        pytest.fail(f"cannot run the C compiler {cc[0]!r}: {exc}")
    if done.returncode != 0:
        pytest.fail(f"compiling the C host failed:\n{' '.join(cmd)}\n{done.stderr}")
    return exe


@pytest.fixture(scope="session")
def host_env() -> dict[str, str]:
    return host_environment()


class Extracted:
    """An FMU unzipped into a folder whose path contains a space (resource URI %20)."""

    def __init__(self, fmu: Path, folder: Path):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
        self.dir = folder
        self.md = read_model_description(str(folder / "modelDescription.xml"))
        self.model_id = self.md.coSimulation.modelIdentifier
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}


@pytest.fixture(scope="session")
def extracted(built_fmu, tmp_path_factory):
    cache = {}
    root = tmp_path_factory.mktemp("c host fmus")

    def get(name):
        if name not in cache:
            path = built_fmu(name)
            assert fmpy_problems(path) == []
            cache[name] = Extracted(path, root / name)
        return cache[name]

    return get


# -- running both hosts --------------------------------------------------------------------
def _environment(host_env, drop=(), venv_on_path=False):
    """The test's environment with ``host_env`` applied. Virtual environments' bin folders
    are taken off PATH (unless ``venv_on_path``): the embedded interpreter looks up its
    program name "python3" on PATH and, when that is a venv's python, adopts the venv's
    site-packages; without them it sees the base stdlib and the FMU's resources/ only,
    which is all gyrobot's FMUs need."""
    env = {k: v for k, v in os.environ.items() if k not in _HOST_VARS}
    dirs = [d for d in env.get("PATH", "").split(os.pathsep)
            if d and not (Path(d).parent / "pyvenv.cfg").is_file()]
    if venv_on_path:
        dirs.insert(0, str(Path(sys.prefix) / "bin"))
    env["PATH"] = os.pathsep.join(dirs)
    env.update(host_env)
    for key in drop:
        env.pop(key, None)
    return env


def run_c_host(exe, ex, case, env):
    args = [str(exe), str(ex.dir), ex.model_id, ex.md.guid, repr(case["h"]), str(case["n"]),
            "-t", repr(case["t0"])]
    for name in case["outputs"]:
        args += ["-o", f"{name}={ex.vr[name]}"]
    for name, value in case.get("strings", {}).items():
        args += ["-s", f"{ex.vr[name]}={value}"]
    for name, value in case.get("reals", {}).items():
        args += ["-r", f"{ex.vr[name]}={value!r}"]
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=120,
                          check=False)


def parse_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], [[float(x) for x in row] for row in rows[1:]]


def run_fmpy(ex, case):
    """fmpy's FMU2Slave through the C host's call sequence (same t_k = t0 + k h)."""
    fmu = FMU2Slave(guid=ex.md.guid, unzipDirectory=str(ex.dir), modelIdentifier=ex.model_id,
                    instanceName=ex.model_id)
    out = [ex.vr[n] for n in case["outputs"]]
    t0, h = case["t0"], case["h"]
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=t0)
        strings, reals = case.get("strings", {}), case.get("reals", {})
        if strings:
            fmu.setString([ex.vr[n] for n in strings], list(strings.values()))
        if reals:
            fmu.setReal([ex.vr[n] for n in reals], list(reals.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rows = [[t0] + fmu.getReal(out)]
        t = t0
        for k in range(1, case["n"] + 1):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t = t0 + k * h
            rows.append([t] + fmu.getReal(out))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return rows


ROBOT_OUT = ("x", "y", "theta", "v", "omega", "constraint_residual")
GYRO_OUT = ("theta", "theta_dot", "theta_ddot", "theta_dddot")
CASES = {
    "robot-kinematic-arc": dict(
        fmu="robot", t0=0.0, h=0.05, n=200, outputs=ROBOT_OUT, strings={"model": "kinematic"},
        reals={"x_start": 1.0, "y_start": -2.0, "theta_start": 0.3, "v_cmd": 0.8,
               "omega_cmd": 0.4}),
    "robot-kinematic-straight-t0": dict(
        fmu="robot", t0=2.5, h=0.01, n=150, outputs=ROBOT_OUT, strings={"model": "kinematic"},
        reals={"theta_start": -2.0, "v_cmd": -0.3, "omega_cmd": 0.0}),
    "robot-dynamic-torques": dict(
        fmu="robot", t0=0.0, h=0.02, n=100, outputs=ROBOT_OUT, strings={"model": "dynamic"},
        reals={"tau1": 0.3, "tau2": 0.1, "v_start": 0.2, "m": 12.0}),
    "gyroscope-defaults": dict(fmu="gyroscope", t0=0.0, h=0.01, n=200, outputs=GYRO_OUT),
    "gyroscope-set-t0": dict(
        fmu="gyroscope", t0=0.25, h=0.005, n=200, outputs=GYRO_OUT,
        reals={"f": 10.0, "theta_start": 0.5, "theta_dot_start": 0.75}),
}


@pytest.fixture(scope="session")
def c_results(c_host, extracted, host_env):
    """case name -> (completed C host process, extracted FMU): each case runs once."""
    cache = {}

    def get(name):
        if name not in cache:
            case = CASES[name]
            ex = extracted(case["fmu"])
            cache[name] = (run_c_host(c_host, ex, case, _environment(host_env)), ex)
        return cache[name]

    return get


# -- the C host against fmpy and against independent references ---------------------------
@pytest.mark.parametrize("name", list(CASES))
def test_c_host_equals_fmpy(c_results, name):
    case = CASES[name]
    done, ex = c_results(name)
    assert done.returncode == 0, f"C host failed ({done.returncode}):\n{done.stderr}"
    header, rows = parse_csv(done.stdout)
    assert header == ["time", *case["outputs"]]
    assert len(rows) == case["n"] + 1
    reference = run_fmpy(ex, case)
    worst = max(abs(a - b) for r, s in zip(rows, reference, strict=True)
                for a, b in zip(r, s, strict=True))
    assert rows == reference, f"C host and fmpy differ by up to {worst:.3g}"
    assert all(math.isfinite(x) for row in rows for x in row)
    # the run moved: the outputs are not the start values throughout
    assert rows[-1][1:] != rows[0][1:]


@pytest.mark.parametrize("name", ["robot-kinematic-arc", "robot-kinematic-straight-t0"])
def test_c_host_robot_follows_exact_arc(c_results, name):
    """Constant (v, omega) from (x0, y0, theta0): theta = theta0 + omega s, and
    x = x0 + v/omega (sin theta - sin theta0), y = y0 - v/omega (cos theta - cos theta0)
    (the straight line x0 + v s cos theta0 ... for omega = 0), s = t - t0."""
    case = CASES[name]
    done, _ = c_results(name)
    assert done.returncode == 0, done.stderr
    _, rows = parse_csv(done.stdout)
    r = case["reals"]
    x0, y0, th0 = r.get("x_start", 0.0), r.get("y_start", 0.0), r["theta_start"]
    v, w = r["v_cmd"], r["omega_cmd"]
    for t, x, y, theta, v_out, w_out, residual in rows:
        s = t - case["t0"]
        th = th0 + w * s
        if w == 0.0:
            ex, ey = x0 + v * s * math.cos(th0), y0 + v * s * math.sin(th0)
        else:
            ex = x0 + v / w * (math.sin(th) - math.sin(th0))
            ey = y0 - v / w * (math.cos(th) - math.cos(th0))
        assert theta == pytest.approx(th, abs=1e-12)
        assert x == pytest.approx(ex, abs=1e-12)
        assert y == pytest.approx(ey, abs=1e-12)
        assert abs(residual) < 1e-12
        if s > 0:
            assert (v_out, w_out) == (v, w)


def _gyroscope_rhs(t, z, a2, b1, c1, c2, f, w):
    """Eq 2 written out: theta'' = -(a2 (1 - cos)^2 / sin^3 - b1 sin) - c1 theta'
    - c2 theta'^3 + f sin(w t) sin(theta)."""
    th, dth = z
    g = a2 * (1.0 - math.cos(th)) ** 2 / math.sin(th) ** 3 - b1 * math.sin(th)
    return [dth, -g - c1 * dth - c2 * dth**3 + f * math.sin(w * t) * math.sin(th)]


@pytest.mark.parametrize("name", ["gyroscope-defaults", "gyroscope-set-t0"])
def test_c_host_gyroscope_matches_solve_ivp(c_results, name):
    from fmus.gyroscope.gyroscope_model import DEFAULTS

    case = CASES[name]
    done, _ = c_results(name)
    assert done.returncode == 0, done.stderr
    _, rows = parse_csv(done.stdout)
    p = {**DEFAULTS, **case.get("reals", {})}
    args = tuple(p[k] for k in ("alpha1_sq", "beta1", "c1", "c2", "f", "omega"))
    times = [row[0] for row in rows]
    sol = solve_ivp(_gyroscope_rhs, (times[0], times[-1]), [p["theta_start"],
                    p["theta_dot_start"]], method="DOP853", t_eval=times, rtol=1e-12,
                    atol=1e-12, args=args)
    assert sol.success
    for k, row in enumerate(rows):
        # measured: <= 3.4e-11 (theta), 2.2e-10 (theta'), 1.7e-9 (theta'')
        assert row[1] == pytest.approx(sol.y[0][k], abs=1e-8)
        assert row[2] == pytest.approx(sol.y[1][k], abs=1e-8)
        theta_ddot = _gyroscope_rhs(row[0], [sol.y[0][k], sol.y[1][k]], *args)[1]
        assert row[3] == pytest.approx(theta_ddot, abs=1e-7)


def test_c_host_with_an_active_venv_on_path(c_host, extracted, host_env):
    """The same run with this test's venv first on PATH (as after `activate`): the
    embedded interpreter then also sees the venv's site-packages; the result is the same
    (the FMU's resources/ come first on sys.path)."""
    case = CASES["robot-kinematic-arc"]
    ex = extracted("robot")
    done = run_c_host(c_host, ex, case, _environment(host_env, venv_on_path=True))
    assert done.returncode == 0, done.stderr
    assert parse_csv(done.stdout)[1] == run_fmpy(ex, case)


def test_c_host_reports_non_ok_status(c_host, extracted, host_env):
    """An invalid String parameter: fmi2ExitInitializationMode returns fmi2OK after the FMU
    logged the rejection at error level (naming the variable and the allowed values), the
    first fmi2DoStep returns fmi2Discard -> exit 1 (fmpy sees the same statuses)."""
    ex = extracted("robot")
    case = dict(t0=0.0, h=0.1, n=3, outputs=("x",), strings={"model": "bogus"})
    done = run_c_host(c_host, ex, case, _environment(host_env))
    assert done.returncode == 1
    rejected = ("[fmi2Error] Robot logStatusError: Robot 'Robot' at t=0 s: initialisation "
                "rejected: model='bogus' is not allowed (allowed: 'kinematic', 'dynamic')")
    assert done.stderr.splitlines() == [rejected, rejected + " (no further step possible)",
                                        "fmi2_host: fmi2DoStep returned fmi2Discard at t=0"]
    assert parse_csv(done.stdout) == (["time", "x"], [[0.0, 0.0]])  # the start point only
    with pytest.raises(FMICallException, match=r"fmi2DoStep failed with status 2 \(discard\)"):
        run_fmpy(ex, case)


# -- the environment matters ---------------------------------------------------------------
def test_without_ld_preload_the_host_cannot_load_the_fmu(c_host, extracted, host_env):
    """No libpython in the process: dlopen fails on the first unresolved Python symbol,
    a data symbol (so even an RTLD_LAZY host fails at load time): exit 3, no crash."""
    case = dict(t0=0.0, h=0.1, n=3, outputs=("theta",))
    done = run_c_host(c_host, extracted("gyroscope"), case,
                      _environment(host_env, drop=("LD_PRELOAD",)))
    assert done.returncode == 3, done.stderr
    assert "undefined symbol: _Py" in done.stderr
    assert done.stdout == ""


def test_a_wrong_pythonhome_is_fatal(c_host, extracted, host_env, tmp_path):
    """The embedded interpreter honours PYTHONHOME: without a standard library there it
    cannot start ("Fatal Python error"), and the host process exits non-zero."""
    env = _environment(host_env)
    env["PYTHONHOME"] = str(tmp_path / "no stdlib here")
    done = run_c_host(c_host, extracted("gyroscope"),
                      dict(t0=0.0, h=0.1, n=1, outputs=("theta",)), env)
    assert done.returncode != 0
    assert "Fatal Python error" in done.stderr
