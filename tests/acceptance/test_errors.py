"""Issue 8: bad input and faults, one test per case of the matrix in docs/errors.md.

Every case goes through the command line (``gyrobot run``, in-process through
``orchestrator.cli.main``, or a subprocess for the signals) and asserts three things:
the message (its content, no traceback), the exit code, and what is on disk afterwards
(nothing for an invalid input; the rows recorded so far and the status for a failed or
interrupted run; never a temporary file). A property-based test (hypothesis) feeds
random and mutated documents to the loaders: only gyrobot's documented error type
(:class:`orchestrator.errors.GyrobotError`) may come out.
"""

import contextlib
import errno
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator import ConfigError, load_experiment, load_system, read_parquet_metadata
from orchestrator.cli.main import main
from orchestrator.errors import FMUArchiveError, GyrobotError, OutputError
from orchestrator.system.fmufile import fmpy_problems, safe_extract
from tests.systems import loop_system as loop

# -- helpers -----------------------------------------------------------------------------------


def cli(capsys, *args):
    """``gyrobot ARGS`` in this process: (exit code, stderr)."""
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def files_under(folder: Path) -> list[str]:
    """The files under ``folder``, but for an output folder's manifest (what gyrobot
    wrote there: tests/robust/test_manifest.py)."""
    from orchestrator.results.manifest import MANIFEST

    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                  if p.is_file() and p.name != MANIFEST)


def assert_no_temp_files(folder: Path) -> None:
    assert [f for f in files_under(folder) if f.endswith(".tmp") or "/." in "/" + f] == []


def write(tmp_path, text: str, name="sys.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def dump(tmp_path, doc: dict, name="sys.yaml") -> Path:
    return write(tmp_path, yaml.safe_dump(doc, sort_keys=False), name)


def rewrite_fmu(src, dst, md_edit=None, drop=lambda n: False, extra=()) -> Path:
    """A copy of the FMU ``src`` with its modelDescription edited, entries dropped or
    extra entries added (zipfile keeps a name like ``../x`` as given)."""
    with zipfile.ZipFile(src) as z:
        items = [(i, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in items:
            if drop(info.filename):
                continue
            if info.filename == "modelDescription.xml" and md_edit:
                data = md_edit(data.decode()).encode()
            z.writestr(info, data)
        for name, data in extra:
            z.writestr(name, data)
    return Path(dst)


@pytest.fixture(scope="module")
def gyroscope_fmu(built_fmu):
    path = built_fmu("gyroscope")
    assert fmpy_problems(path) == []
    return path


# -- YAML: every invalid description exits 2, names file and location, writes nothing ---------

def _dup(fx):
    a = str(fx("ramp_integrator.py"))
    return (f"components:\n  a: {{fmu: {a}, validate: false}}\n"
            f"  a: {{fmu: {a}, validate: false, parameters: {{y0: 2.0}}}}\n"
            f"simulation: {{stop: 1.0, step: 0.1}}\n")


def _edit(**changes):
    def make(fx):
        doc = loop(fx)
        for key, value in changes.items():
            section, _, name = key.partition("__")
            target = doc[section] if name else doc
            target[name or section] = value
        return yaml.safe_dump(doc)
    return make


def _conn(*connections):
    def make(fx):
        doc = loop(fx)
        doc["connections"] = list(connections)
        return yaml.safe_dump(doc)
    return make


def _decimated_loop(fx):
    """An algebraic loop (solved since issue 15) through a decimated FMU: refused."""
    doc = loop(fx)
    doc["connections"] = ["g.y -> g.u"]
    doc["components"]["g"]["step_multiple"] = 2
    return yaml.safe_dump(doc)


YAML_CASES = [  # (case, document maker, location, message fragments)
    ("not YAML", lambda fx: "components: [\n  a: 1\n", "line 3, column 1",
     ["not valid YAML"]),
    ("empty file", lambda fx: "", "<top>", ["the file is empty"]),
    ("wrong type", _edit(simulation__stop="ten"), "simulation.stop",
     ["expected a number", "(got 'ten')"]),
    ("unknown key", _edit(simulation__stpe=0.1), "simulation.stpe",
     ["unknown key (a typo?); did you mean 'stop' or 'step'?"]),
    ("unknown key (top level)", _edit(conections=[]), "conections",
     ["did you mean 'connections' or 'components'?"]),
    ("duplicate instance name", _dup, "line 3, column 3",
     ["duplicate key 'a' (first at line 2); YAML would keep only the last one"]),
    ("connection to a missing variable", _conn("a.y -> g.uu", "g.y -> a.u"), "connections[0]",
     ["g (Gain) has no variable 'uu' (did you mean u?)"]),
    ("output connected to output", _conn("a.y -> g.echo", "g.y -> a.u"), "connections[0]",
     ["the target g.echo is an output, not an input"]),
    ("algebraic loop through a decimated FMU", _decimated_loop, "connections",
     ["the algebraic loop of g.u, g.y holds g, which is decimated or a signals component: "
      "only FMUs with step_multiple 1 are iterated"]),
    ("step larger than the horizon", _edit(simulation__step=2.0), "simulation.step",
     ["the step 2.0 is larger than the horizon stop - start = 1.0 s"]),
    ("step not dividing the horizon", _edit(simulation__step=0.3), "simulation.step",
     ["does not divide the horizon", "3.33333333333 steps"]),
    ("negative step", _edit(simulation__step=-0.1), "simulation.step",
     ["must be greater than 0 (got -0.1)"]),
    ("zero step", _edit(simulation__step=0), "simulation.step",
     ["must be greater than 0 (got 0)"]),
    ("non-finite time", lambda fx: yaml.safe_dump(loop(fx)).replace("stop: 1.0", "stop: .inf"),
     "simulation.stop", ["stop=inf is not a finite number of seconds"]),
    ("object-constructing YAML tag",
     lambda fx: "name: !!python/object/apply:os.system ['touch PWNED']\n", "line 1, column 7",
     ["the YAML tag '!!python/object/apply:os.system' is refused", "no tags that construct"]),
]


@pytest.mark.parametrize("case, make, loc, fragments", YAML_CASES,
                         ids=[c[0] for c in YAML_CASES])
def test_invalid_description(fixture_fmu, tmp_path, capsys, monkeypatch, case, make, loc,
                             fragments):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, make(fixture_fmu))
    out = tmp_path / "out"
    code, err = cli(capsys, "run", path, "--out", out, "--quiet")
    assert code == 2
    assert err.startswith(f"error: {path}: ") and f"  {loc}: " in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert not out.exists()  # nothing written
    assert not (tmp_path / "PWNED").exists()  # and no tag was constructed


def test_unknown_key_suggestion_in_an_experiment(fixture_fmu, tmp_path, capsys):
    doc = {"system": loop(fixture_fmu), "cases": [{"name": "c", "sett": {"a.y0": 2.0}}],
           "metrcs": {}}
    path = dump(tmp_path, doc, "exp.yaml")
    code, err = cli(capsys, "run", path, "--out", tmp_path / "out", "--quiet")
    assert code == 2 and not (tmp_path / "out").exists()
    assert "cases[0].sett: unknown key (a typo?); did you mean 'set'?" in err
    assert "metrcs: unknown key (a typo?); did you mean 'metrics'?" in err


@pytest.mark.parametrize("params, loc, fragment", [
    ({"law": "fl_chaos", "alpha": 2.0}, "components.c.parameters.alpha",
     "alpha=2.0 is outside its allowed range [1e-10, 1] (the FMU's min/max, unit 1)"),
    ({"law": "fl_chaos", "alpha": 0.0}, "components.c.parameters.alpha",
     "alpha=0.0 is outside its allowed range [1e-10, 1]"),
    ({"law": "fl", "pole1": math.nan}, "components.c.parameters.pole1",
     "pole1=nan is not a finite Real value"),
])
def test_parameter_outside_its_declared_range(built_fmu, tmp_path, capsys, params, loc,
                                              fragment):
    """min/max in the modelDescription (the builder writes them): refused at validation."""
    doc = {"components": {"c": {"fmu": str(built_fmu("controller")), "parameters": params}},
           "simulation": {"stop": 0.1, "step": 0.01}}
    path = dump(tmp_path, doc)
    code, err = cli(capsys, "run", path, "--out", tmp_path / "out", "--quiet")
    assert code == 2 and f"  {loc}: {fragment}" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("component, params, fragment", [
    ("controller", {"law": "fl", "pole1": 5.0},
     "Controller 'x' at t=0 s: initialisation rejected: pole1=5.0 is not allowed: a pole "
     "must be real, finite and strictly negative [1/s]"),
    ("robot", {"model": "dynamic", "m": 0.0},
     "Robot 'x' at t=0 s: initialisation rejected: parameter m=0.0 kg is not allowed (must "
     "be finite and > 0)"),
    ("robot", {"model": "dynamic", "m": -1.0}, "parameter m=-1.0 kg is not allowed"),
])
def test_strict_condition_rejected_by_the_fmu(built_fmu, tmp_path, capsys, component, params,
                                              fragment):
    """A pole >= 0, a mass <= 0 (no min/max can say 'strictly'): the FMU rejects its
    initialisation in its log; the master stops there and the message reaches the user."""
    doc = {"name": "strict", "components": {"x": {"fmu": str(built_fmu(component)),
                                                  "parameters": params}},
           "simulation": {"stop": 0.1, "step": 0.01}}
    path = dump(tmp_path, doc)
    out = tmp_path / "out"
    code, err = cli(capsys, "run", path, "--out", out, "--quiet")
    assert code == 1
    assert "the run failed: x: fmi2ExitInitializationMode at t=0 s returned error: " in err
    assert fragment in err, err
    assert files_under(out) == ["strict.parquet"]
    meta = read_parquet_metadata(out / "strict.parquet")
    assert meta["status"] == "failed" and fragment in meta["failure"]["message"]
    assert meta["failure"]["call"] == "fmi2ExitInitializationMode"
    assert len(pd.read_parquet(out / "strict.parquet")) == 0


# -- FMU files: refused at validation (exit 2), before anything is extracted -------------------

def _md(pattern, repl):
    return lambda t: re.sub(pattern, repl, t, flags=re.S)


FMU_CASES = [  # (case, how the FMU is made from the built Gyroscope.fmu, fragments)
    ("missing", None, ["FMU file not found: "]),
    ("not a zip", "text", ["not a zip archive (an .fmu is a zip file with a "
                           "modelDescription.xml)"]),
    ("zip without modelDescription.xml", {"drop": lambda n: n == "modelDescription.xml"},
     ["not an FMU, the archive has no modelDescription.xml at its top level"]),
    ("model description failing validation",  # 15: the gyroscope has 15 Reals with a unit
     {"md_edit": _md(r"<UnitDefinitions>.*?</UnitDefinitions>", "")},
     ["fails fmpy validation (15 problem(s)): The unit \"rad/s2\" of variable \"alpha1_sq\"",
      "set 'validate: false' to use it anyway"]),
    ("FMI 1.0", {"md_edit": lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="1.0"')},
     ["is an FMI 1.0 FMU; FMI 2.0 and 3.0 are supported"]),
    ("no interface", {"md_edit": _md(r"<CoSimulation [^>]*/>", "")},
     ["has neither a Co-Simulation nor a Model Exchange interface"]),
    ("binary for another platform", {"drop": lambda n: n.startswith("binaries/linux64/")},
     ["cannot run here: no binary for this platform (linux64) (binaries in the FMU: win64)"]),
    ("path traversal", {"extra": [("../evil.txt", b"x"), ("/abs_evil.txt", b"y"),
                                  ("resources/../../evil2.txt", b"z")]},
     ["refused, 3 archive entries would be extracted outside the FMU's folder (path "
      "traversal): '../evil.txt', '/abs_evil.txt', 'resources/../../evil2.txt'"]),
]


@pytest.mark.skipif(sys.platform != "linux", reason="the platform names are Linux's")
@pytest.mark.parametrize("case, how, fragments", FMU_CASES, ids=[c[0] for c in FMU_CASES])
def test_bad_fmu_file(gyroscope_fmu, tmp_path, capsys, monkeypatch, case, how, fragments):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    fmu = work / "G.fmu"
    if how == "text":
        fmu.write_text("not a zip")
    elif how is not None:
        rewrite_fmu(gyroscope_fmu, fmu, **how)
    doc = {"components": {"g": {"fmu": str(fmu)}}, "simulation": {"stop": 0.1, "step": 0.01}}
    path = dump(work, doc)
    before = files_under(tmp_path)
    out = tmp_path / "out"
    code, err = cli(capsys, "run", path, "--out", out, "--quiet")
    assert code == 2
    assert "  components.g.fmu: " in err and "G.fmu" in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert len(err.strip().splitlines()) == 2  # one problem: no follow-up noise
    assert files_under(tmp_path) == before  # nothing extracted, nothing written


def test_path_traversal_refused_before_extraction(gyroscope_fmu, tmp_path):
    """The run-time guard too (orchestrator.system.fmufile.safe_extract, used by the master):
    nothing is written into the target folder, nothing beside it."""
    fmu = rewrite_fmu(gyroscope_fmu, tmp_path / "G.fmu", extra=[("../../evil.txt", b"x")])
    target = tmp_path / "a" / "b"
    target.mkdir(parents=True)
    with pytest.raises(FMUArchiveError, match=r"'\.\./\.\./evil\.txt'"):
        safe_extract(fmu, target)
    assert list(target.iterdir()) == [] and files_under(tmp_path) == ["G.fmu"]


# -- runs: the rows so far, the status, exit 1 ------------------------------------------------

def _inject_error_status(monkeypatch, instance, at):
    """Make the real FMU instance's fmi2DoStep return fmi2Error from t >= ``at`` (pythonfmu
    0.7 cannot return fmi2Error from doStep itself)."""
    from orchestrator.cosim.fmi2 import FMUSlave
    from orchestrator.cosim.slave import ERROR

    original = FMUSlave.bind

    def bind(self, *args, **kwargs):
        original(self, *args, **kwargs)
        if self.name == instance:
            step = self.do_step

            def do_step(t, h, no_set_prior=1):
                if t >= at - 1e-12:
                    self.messages.append((ERROR, "logStatusError", f"injected at t={t:g}"))
                    return ERROR
                return step(t, h, no_set_prior)

            self.do_step = do_step

    monkeypatch.setattr(FMUSlave, "bind", bind)


RUN_CASES = [  # (case, a's parameters, g's parameters, status, failure time, rows, fragments)
    ("fmi2Discard mid-run", {"fail_at": 0.5, "fail_mode": 1}, {}, "discard", 0.5, 11,
     ["a: fmi2DoStep at t=0.5 s returned discard: fixture refused the step at t=0.5"]),
    ("fmi2Error mid-run", "inject", {}, "error", 0.5, 11,
     ["a: fmi2DoStep at t=0.5 s returned error: injected at t=0.5"]),
    ("exception raised in Python", {"fail_at": 0.5, "fail_mode": 2}, {}, "fatal", 0.5, 11,
     ["a: fmi2DoStep at t=0.5 s returned fatal", "RuntimeError('fixture raised at t=0.5')"]),
    ("NaN output", {"fail_at": 0.5, "fail_mode": 3}, {}, "non-finite output", 0.55, 11,
     ["a: NaN check at t=0.55 s returned non-finite output: y = nan"]),
    # g.y = 1e308 a.y, a.y += h * 1e308 * g.y: inf after the first step
    ("inf output", {"gain": 1e308}, {"k": 1e308}, "non-finite output", 0.05, 1,
     ["NaN check at t=0.05 s returned non-finite output", "= inf"]),
]


@pytest.mark.parametrize("case, a, g, status, t_fail, rows, fragments", RUN_CASES,
                         ids=[c[0] for c in RUN_CASES])
def test_run_failure(fixture_fmu, tmp_path, capsys, monkeypatch, case, a, g, status, t_fail,
                     rows, fragments):
    if a == "inject":
        _inject_error_status(monkeypatch, "a", 0.5)
        a = {}
    path = dump(tmp_path, loop(fixture_fmu, a=a, g=g))
    out = tmp_path / "out"
    code, err = cli(capsys, "run", path, "--out", out, "--format", "both", "--quiet")
    assert code == 1
    for fragment in fragments:
        assert fragment in err, err
    assert f"partial result ({rows} rows, up to t=" in err
    assert files_under(out) == ["loop.csv", "loop.meta.json", "loop.parquet"]
    df = pd.read_csv(out / "loop.csv")
    assert len(df) == rows and len(pd.read_parquet(out / "loop.parquet")) == rows
    assert np.isfinite(df.to_numpy()).all()  # never a NaN table
    if g == {}:  # the rows kept are the exact ones: a.y = 0.95^k
        np.testing.assert_allclose(df["a.y"], 0.95 ** np.arange(rows), rtol=1e-13)
    meta = read_parquet_metadata(out / "loop.parquet")
    assert meta["status"] == "failed" and meta["failure"]["status"] == status
    assert meta["failure"]["instance"] == "a" or status == "non-finite output"
    assert meta["failure"]["time"] == pytest.approx(t_fail)


def test_gyroscope_driven_to_its_wall(built_fmu, tmp_path, capsys):
    """theta(0) = 3.14, theta'(0) = 3e4 rad/s: the wall at pi - wall_margin within the first
    step (tests/fmus/gyroscope/test_gyroscope_model.py checks that instant against solve_ivp)."""
    doc = {"name": "wall", "components": {"gyroscope": {
        "fmu": str(built_fmu("gyroscope")),
        "parameters": {"theta_start": 3.14, "theta_dot_start": 3.0e4}}},
        "simulation": {"stop": 0.1, "step": 0.001}}
    out = tmp_path / "out"
    code, err = cli(capsys, "run", dump(tmp_path, doc), "--out", out, "--quiet")
    assert code == 1
    assert "gyroscope: fmi2DoStep at t=0 s returned discard: Gyroscope 'gyroscope' at t=0 s: " \
           "theta=3.1405" in err and "reached the wall" in err, err
    df = pd.read_parquet(out / "wall.parquet")
    assert len(df) == 1 and df["gyroscope.theta"].iloc[0] == 3.14  # t0 kept, finite
    meta = read_parquet_metadata(out / "wall.parquet")
    assert meta["failure"]["status"] == "discard" and meta["failure"]["time"] == 0.0


@pytest.mark.parametrize("params, code, rows, fragment", [
    # the default eps = 1e-3 bounds omega_cmd = y_r'' / xi to 1 / 1e-3: the run goes on,
    # and singular_steps counts the regularised steps
    ({"law": "fl", "xi_start": 1e-9}, 0, 11, None),
    # eps = 1e-320 no longer bounds it: 1 / 1e-320 overflows, the controller refuses
    ({"law": "fl", "xi_start": 1e-320, "eps": 1e-320}, 1, 0,
     "initialisation rejected: law 'fl' gives non-finite outputs ['omega_cmd'] (extension "
     "state 1e-320"),
])
def test_control_law_at_its_singularity(built_fmu, tmp_path, capsys, params, code, rows,
                                        fragment):
    doc = {"name": "sing", "components": {"controller": {
        "fmu": str(built_fmu("controller")), "parameters": params,
        "start": {"y_r_ddot": 1.0}}}, "simulation": {"stop": 0.1, "step": 0.01}}
    out = tmp_path / "out"
    got, err = cli(capsys, "run", dump(tmp_path, doc), "--out", out, "--quiet")
    assert got == code, err
    df = pd.read_parquet(out / "sing.parquet")
    assert len(df) == rows and np.isfinite(df.select_dtypes("number").to_numpy()).all()
    if fragment is None:
        # xi(t) = 1e-9 (xi' = 0 here): every step regularised, omega = 1 / eps = 1000 rad/s
        assert df["controller.singular_steps"].tolist() == list(range(11))
        assert (df["controller.omega_cmd"] == 1000.0).all()
    else:
        assert fragment in err and "controller: fmi2ExitInitializationMode" in err


# -- SIGINT / SIGTERM during a run and during a sweep (subprocesses) --------------------------

def _running_child_cpu(pid: int) -> float:
    """The most CPU [s] (user + system) used by a running (not exited) child of ``pid``."""
    most = 0.0
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            kids = [int(k) for k in f.read().split()]
    except OSError:
        return most
    for kid in kids:
        try:
            with open(f"/proc/{kid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":  # an exited child not reaped yet: a case that has ended
            most = max(most, (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"))
    return most


def _gyrobot_until(args, ready: str, cwd, delay=0.1, signum=signal.SIGINT, group=False,
                   child_cpu=None):
    """Start ``gyrobot ARGS``, wait until ``ready`` shows on its stderr (the progress bar),
    then ``delay`` s, and, with ``child_cpu``, until a running child of gyrobot's (a
    case's supervised child) has used that much CPU [s]; send ``signum`` (to its whole
    process group if ``group``, as a terminal's Ctrl-C does); returns (exit code, stderr,
    seconds to exit)."""
    exe = os.path.join(os.path.dirname(sys.executable), "gyrobot")
    proc = subprocess.Popen([exe, *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=group)
    chunks, seen = [], threading.Event()

    def reader():
        for block in iter(lambda: proc.stderr.read1(4096), b""):
            chunks.append(block)
            if ready.encode() in b"".join(chunks):
                seen.set()

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    try:
        assert seen.wait(90), b"".join(chunks).decode()
        time.sleep(delay)
        end = time.monotonic() + 60
        while child_cpu is not None and _running_child_cpu(proc.pid) < child_cpu:
            assert proc.poll() is None and time.monotonic() < end, b"".join(chunks).decode()
            time.sleep(0.02)
        sent = time.perf_counter()
        if group:
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        code = proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    thread.join(10)
    return code, b"".join(chunks).decode(), time.perf_counter() - sent


@pytest.mark.slow
@pytest.mark.parametrize("signum, expected", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_run(fixture_fmu, tmp_path, signum, expected):
    """A 2e6-step run (minutes) signalled once its progress bar shows (after 1 s of the
    run: tens of thousands of steps, more than the 50 rows of 100 steps checked), 0.1 s
    later: stops within the next 1000 steps, writes the rows so far, status
    "interrupted" with the time."""
    doc = loop(fixture_fmu, stop=2000.0, step=1e-3, record={"interval": 0.1})
    path = dump(tmp_path, doc)
    out = tmp_path / "out"
    code, err, latency = _gyrobot_until(["run", path, "--out", out, "--format", "both"],
                                        "step", tmp_path, signum=signum)
    name = signal.Signals(signum).name
    assert code == expected, err
    assert latency < 10
    assert f"interrupted by {name} at t=" in err and "partial result (" in err
    assert "Traceback" not in err
    assert files_under(out) == ["loop.csv", "loop.meta.json", "loop.parquet"]
    meta = read_parquet_metadata(out / "loop.parquet")
    assert meta["status"] == "interrupted" and meta["failure"]["call"] == name
    t_stop = meta["failure"]["time"]
    assert 0.0 < t_stop < 2000.0
    df = pd.read_parquet(out / "loop.parquet")
    # every 100 steps recorded up to the stop, which is on a 1000-step boundary
    assert len(df) == round(t_stop / 0.1) + 1 and df["time"].iloc[-1] == pytest.approx(t_stop)
    assert abs(t_stop / 1.0 - round(t_stop)) < 1e-9
    np.testing.assert_allclose(df["a.y"].iloc[:50], 0.999 ** (100 * np.arange(50)), rtol=1e-11)
    assert pd.read_csv(out / "loop.csv").shape == df.shape


@pytest.mark.slow
@pytest.mark.parametrize("signum, expected", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_sweep(fixture_fmu, tmp_path, signum, expected):
    """A serial sweep of a short case (10 s, 0.3 s of wall: long enough for the progress
    bar, redrawn at most every 0.1 s, to show "1/3"), a long one and a third: signalled
    during the long one, once its child has used 0.2 s of CPU after "1/3" (it is
    stepping: loading and initialising take less; 0.3 s of wall after "1/3", as before,
    came before its first step on a loaded machine); the short one is complete, the long
    one kept up to the stop, the third not run."""
    system = loop(fixture_fmu, stop=2000.0, step=1e-3, record={"interval": 0.1})
    doc = {"name": "sweep", "system": system,
           "cases": [{"name": "short", "set": {"simulation.stop": 10.0}}, {"name": "long"},
                     {"name": "third"}],
           "metrics": {"velocity": ["a.y", "g.y"]}}
    path = dump(tmp_path, doc, "sweep.yaml")
    out = tmp_path / "out"
    code, err, latency = _gyrobot_until(
        ["run", path, "--out", out, "--executor", "serial"], "1/3", tmp_path, delay=0.0,
        signum=signum, child_cpu=0.2)
    name = signal.Signals(signum).name
    assert code == expected, err
    assert latency < 10 and "Traceback" not in err
    assert f"interrupted: 2 of 3 case(s) recorded (case long: interrupted by {name} at t=" \
           in err and "1 not run" in err, err
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["case"]) == ["short", "long"]
    assert list(summary["status"]) == ["ok", "interrupted"]
    assert len(pd.read_parquet(out / "cases" / "short.parquet")) == 101  # 10 s, every 0.1 s
    long = pd.read_parquet(out / "cases" / "long.parquet")
    meta = read_parquet_metadata(out / "cases" / "long.parquet")
    assert meta["status"] == "interrupted" and 0 < meta["failure"]["time"] < 2000
    assert len(long) == round(meta["failure"]["time"] / 0.1) + 1
    assert not (out / "cases" / "third.parquet").exists()
    assert_no_temp_files(out)


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["processes",
                                      pytest.param("dask", marks=pytest.mark.dask_cluster)])
@pytest.mark.parametrize("signum, expected", [(signal.SIGINT, 130)])  # SIGTERM: serial test
def test_signal_during_a_parallel_sweep_then_resume(fixture_fmu, tmp_path, capsys, signum,
                                                    expected, executor, request):
    """The default executor (processes, 2 workers) and dask (the session's test cluster,
    ``--scheduler``; that gyrobot's own local cluster's workers ignore Ctrl-C:
    tests/sweep/test_executors.py), Ctrl-C as a terminal sends it (to the whole process
    group, workers included) once a case of 8 is done: gyrobot exits with 130 leaving only
    complete files; --resume then runs only the cases not finished, and the finished
    ones' files are not touched. A case is 10 s of the loop (10 000 steps, 0.3-0.8 s of
    wall in a supervised child): "1/8" shows (the bar is redrawn at most every 0.1 s)
    and the signal, 0.1 s after it, comes with three rounds of two cases still to run."""
    where = ["--workers", "2"] if executor == "processes" else \
        ["--scheduler", request.getfixturevalue("dask_cluster").scheduler_address]
    system = loop(fixture_fmu, stop=10.0, step=1e-3, record={"interval": 0.5})
    doc = {"name": "psweep", "system": system,
           "cases": [{"name": f"c{i}", "set": {"g.k": -1.0 - 0.01 * i}} for i in range(8)],
           "metrics": {"velocity": ["a.y", "g.y"]}}
    path = dump(tmp_path, doc, "psweep.yaml")
    out = tmp_path / "out"
    code, err, latency = _gyrobot_until(
        ["run", path, "--out", out, "--executor", executor, *where], "1/8",
        tmp_path, delay=0.1, signum=signum, group=True)
    assert code == expected, err
    assert latency < 30 and "Traceback" not in err
    assert_no_temp_files(out)
    parts = sorted((out / "summary_parts").glob("*.parquet"))
    done = {p.stem: p.stat().st_mtime_ns for p in parts
            if pd.read_parquet(p)["status"].iloc[0] == "ok"}
    assert 1 <= len(done) < 8, (sorted(done), err)
    for cid in done:  # a finished case's time series is complete: 10 s every 0.5 s
        assert len(pd.read_parquet(out / "cases" / f"{cid}.parquet")) == 21
    # the resume in this process (no signal, no process tree looked at: a console
    # script's start-up, 0.7-1 s of CPU, saved), on the same executor
    code, err = cli(capsys, "run", path, "--out", out, "--executor", executor, *where,
                    "--resume", "--quiet")
    assert code == 0, err
    summary = pd.read_parquet(out / "summary.parquet")
    assert sorted(summary["case"]) == [f"c{i}" for i in range(8)]
    assert (summary["status"] == "ok").all()
    for cid, mtime in done.items():  # not run again
        assert (out / "summary_parts" / f"{cid}.parquet").stat().st_mtime_ns == mtime
    assert_no_temp_files(out)


# -- output ------------------------------------------------------------------------------------

def test_output_folder_not_writable(fixture_fmu, tmp_path, capsys):
    """--out under a regular FILE (chmod does not stop root): refused before the run."""
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    path = dump(tmp_path, loop(fixture_fmu))
    code, err = cli(capsys, "run", path, "--out", blocker / "sub", "--quiet")
    assert code == 2
    assert f"error: cannot write to the output folder {blocker / 'sub'}: Not a directory" in err
    assert blocker.read_text() == "a full file, not a folder".replace("full ", "")
    assert files_under(tmp_path) == ["file", "sys.yaml"]


def test_permission_denied_when_writing(fixture_fmu, tmp_path, capsys, monkeypatch):
    """os.replace refused (a folder whose permissions changed during the run)."""
    import orchestrator.results.writers as writers

    def deny(src, dst):
        raise PermissionError(errno.EACCES, "Permission denied", str(dst))

    monkeypatch.setattr(writers.os, "replace", deny)
    out = tmp_path / "out"
    code, err = cli(capsys, "run", dump(tmp_path, loop(fixture_fmu)), "--out", out, "--quiet")
    assert code == 1
    assert f"error: cannot write the result to {out}: [Errno 13] Permission denied" in err
    # issue 14: the rows streamed during the run stay, under a name that says partial
    assert f"the run's 21 rows are not written; the rows streamed so far are in " \
           f"{out / 'loop.partial.arrows'}" in err
    assert files_under(out) == ["loop.partial.arrows"]
    from orchestrator.results.partial import read_partial

    assert read_partial(out / "loop.partial.arrows").num_rows == 21


def test_disk_full(fixture_fmu, tmp_path, capsys, monkeypatch):
    import orchestrator.results.writers as writers

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writers.os, "fsync", full)
    out = tmp_path / "out"
    code, err = cli(capsys, "run", dump(tmp_path, loop(fixture_fmu)), "--out", out,
                    "--format", "both", "--quiet")
    assert code == 1
    assert f"cannot write the result to {out}: [Errno 28] No space left on device" in err
    # the temporary file removed, no half file; the streamed rows kept (issue 14)
    assert files_under(out) == ["loop.partial.arrows"]


def test_existing_result_needs_overwrite(fixture_fmu, tmp_path, capsys):
    path = dump(tmp_path, loop(fixture_fmu))
    out = tmp_path / "out"
    assert cli(capsys, "run", path, "--out", out, "--quiet")[0] == 0
    before = (out / "loop.parquet").read_bytes()
    code, err = cli(capsys, "run", path, "--out", out, "--quiet", "--set", "a.y0=2.0")
    assert code == 2
    assert f"refusing to overwrite 1 existing result file(s): {out / 'loop.parquet'}; pass " \
           f"--overwrite to replace them" in err
    assert (out / "loop.parquet").read_bytes() == before
    # another format writes other files: allowed
    assert cli(capsys, "run", path, "--out", out, "--quiet", "--format", "csv")[0] == 0
    code, _ = cli(capsys, "run", path, "--out", out, "--quiet", "--set", "a.y0=2.0",
                  "--overwrite")
    assert code == 0
    assert pd.read_parquet(out / "loop.parquet")["a.y"].iloc[0] == 2.0
    assert files_under(out) == ["loop.csv", "loop.meta.json", "loop.parquet"]


def test_existing_experiment_results_need_overwrite(fixture_fmu, tmp_path, capsys):
    doc = {"name": "e", "system": loop(fixture_fmu), "metrics": {"velocity": ["a.y", "g.y"]}}
    path = dump(tmp_path, doc, "exp.yaml")
    out = tmp_path / "out"
    args = ["run", path, "--out", out, "--quiet", "--executor", "serial"]
    assert cli(capsys, *args)[0] == 0
    before = {f: (out / f).read_bytes() for f in files_under(out)}
    code, err = cli(capsys, *args)
    assert code == 2 and "refusing to overwrite" in err and "--overwrite (or --resume)" in err
    assert {f: (out / f).read_bytes() for f in files_under(out)} == before
    assert cli(capsys, *args, "--overwrite")[0] == 0


# -- the error hierarchy and the property-based loader test -----------------------------------

def test_error_hierarchy():
    from orchestrator.errors import RunFailedError, SlaveError
    from orchestrator.sweep.cases import ExperimentError

    for cls in (ConfigError, ExperimentError, FMUArchiveError, OutputError, SlaveError,
                RunFailedError):
        assert issubclass(cls, GyrobotError), cls
    assert issubclass(ConfigError, ValueError) and issubclass(OutputError, OSError)
    assert ConfigError.exit_code == 2 and OutputError.exit_code == 2


_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
_values = st.recursive(_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8)
_keys = st.sampled_from(["components", "connections", "simulation", "record", "start", "stop",
                         "step", "a", "g", "fmu", "parameters", "set", "cases", "grid",
                         "name", "system", "metrics", "velocity", "interval", "variables",
                         "a.y0", "g.k", "simulation.stop", "validate", "order", "algorithm"])


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


@st.composite
def _mutated(draw, base):
    import copy

    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        if not path:
            continue
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        op = draw(st.sampled_from(["replace", "delete", "insert", "rename"]))
        key = path[-1]
        if op == "replace":
            parent[key] = draw(_values)
        elif op == "delete":
            del parent[key]
        elif op == "insert" and isinstance(parent, dict):
            parent[draw(_keys)] = draw(_values)
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(_keys)] = parent.pop(key)
    return doc


def _only_gyrobot_errors(fn, *args, **kw):
    with contextlib.suppress(GyrobotError):  # the documented type: anything else fails
        fn(*args, **kw)


@pytest.fixture(scope="module")
def base_docs(fixture_fmu):
    system = loop(fixture_fmu, record={"variables": ["a.*", "g.y"], "interval": 0.1})
    experiment = {"name": "prop", "system": system, "set": {"simulation.stop": 0.5},
                  "cases": [{"name": "one", "set": {"a.y0": 2.0}, "paper": {"energy_sum": 1}},
                            {"name": "two"}],
                  "grid": {"g.k": [-1.0, -0.5]},
                  "metrics": {"velocity": ["a.y", "g.y"], "transient": 0.1}}
    return system, experiment


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_loaders_raise_only_gyrobot_errors(base_docs, data):
    """Random mutations of a valid system and a valid experiment (values replaced by any
    YAML value, keys deleted, inserted, renamed), parsed and validated without running."""
    system, experiment = base_docs
    _only_gyrobot_errors(load_system, data.draw(_mutated(system)), validate_fmus=False)
    _only_gyrobot_errors(load_experiment, data.draw(_mutated(experiment)), validate_fmus=False)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(text=st.one_of(st.text(max_size=200),
                      st.builds(lambda d: yaml.safe_dump(d), _values),
                      st.binary(max_size=100).map(lambda b: b.decode("latin-1"))))
def test_random_files_raise_only_gyrobot_errors(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "doc.yaml"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        _only_gyrobot_errors(load_system, path, validate_fmus=False)
        _only_gyrobot_errors(load_experiment, path, validate_fmus=False)
