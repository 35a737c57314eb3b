"""gyrobot's FMI 2.0 logger proxy (orchestrator/cosim/native/_logproxy.c via
orchestrator.cosim.native) and the FMUs' escaping of '%' in their messages (fmus/runtime/fmi2.py).

fmpy's proxy (fmpy.logging.addLoggerProxy) has one process-wide target, the logger
registered last by anyone: another fmpy user in the process re-targets gyrobot's FMU
messages at its own logger, and at freed memory once that logger is gone (a segmentation
fault, reproduced below in a subprocess). gyrobot's proxy is its own."""

import ctypes
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from orchestrator import load_system, run_system
from orchestrator.cosim.fmi2 import FMUSlave
from orchestrator.cosim.native import lib as native
from orchestrator.system.modelinfo import read_model_info

REPO = Path(__file__).resolve().parents[2]


def _failing_gyroscope(path):
    """A Gyroscope instance whose first step hits the wall (logs an error, Discard)."""
    s = FMUSlave("g", str(path), read_model_info(str(path)))
    s.instantiate()
    s.setup_experiment(0.0, 1.0)
    s.enter_initialization_mode()
    s.set_value("theta_start", 3.14)
    s.set_value("theta_dot_start", 3e4)
    s.exit_initialization_mode()
    s.bind([], None, [], None, [], None, [], None)
    return s


def test_gyrobot_fmus_log_through_gyrobots_proxy(built_fmu):
    path = built_fmu("gyroscope")
    s = _failing_gyroscope(path)
    try:
        proxy = ctypes.cast(s._callbacks.logger, ctypes.c_void_p).value
        assert proxy == ctypes.cast(native._LIB.gyro_log_proxy, ctypes.c_void_p).value
    finally:
        s.terminate()
        s.free()


#: loggers handed to fmpy's proxy by the tests: alive as long as the session, so that the
#: proxy never points at freed memory (tests/conftest.py re-targets it after each test)
_FOREIGN_LOGGERS = []


@pytest.mark.parametrize("own_proxy", [True, False])
def test_another_fmpy_user_does_not_take_gyrobots_messages(built_fmu, monkeypatch, own_proxy):
    """Another fmpy-based host in the process registers its logger with fmpy's proxy (as
    FMU2Slave.instantiate and simulate_fmu do): with gyrobot's own proxy the gyroscope's
    message still reaches its instance; with fmpy's (the extension missing) it goes to the
    other host's logger -- and to freed memory once that logger is gone
    (test_freed_foreign_logger_does_not_crash_the_host)."""
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    if not own_proxy:
        monkeypatch.setattr(native, "_LIB", None)
        monkeypatch.setattr(native, "_WHY_NOT", "disabled by the test")
    s = _failing_gyroscope(built_fmu("gyroscope"))
    other = []
    foreign = fmi2CallbackFunctions()
    foreign.logger = fmi2CallbackLoggerTYPE(lambda env, name, st, cat, msg: other.append(msg))
    _FOREIGN_LOGGERS.append((foreign, foreign.logger))
    try:
        addLoggerProxy(ctypes.byref(foreign))  # the other host's registration
        n = len(s.messages)
        assert s.do_step(0.0, 1e-3, 1) == 2  # Discard
        ours = s.messages[n:]
        if own_proxy:
            assert len(ours) == 1 and "reached the wall" in ours[0][2]
            assert other == []
        else:
            assert ours == []
            assert len(other) == 1 and b"reached the wall" in other[0]
    finally:
        s.terminate()
        s.free()


def test_freed_foreign_logger_does_not_crash_the_host(built_fmu):
    """The crash this proxy removes, in a fresh interpreter: a logger passed to fmpy and
    freed, then gyrobot's FMU logs. With fmpy's proxy this died with SIGSEGV (exit -11);
    with gyrobot's the message arrives."""
    script = textwrap.dedent(f"""
        import gc, sys
        sys.path.insert(0, {str(REPO)!r})
        import fmpy
        from tests.cosim.test_logproxy import _failing_gyroscope
        s = _failing_gyroscope({str(built_fmu("gyroscope"))!r})
        def mylogger(*args):
            pass
        fmpy.simulate_fmu({str(built_fmu("gyroscope"))!r}, stop_time=0.002,
                          output_interval=1e-3, logger=mylogger)
        del mylogger
        gc.collect()
        print(s.do_step(0.0, 1e-3, 1), s.messages[-1][2][:40])
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=REPO)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.strip() == "2 Gyroscope 'g' at t=0 s: theta=3.14059996"


LONG_LOG = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status


class LongLog(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.log("A" * 5000 + " end: 100 %% done", status=Fmi2Status.warning)
        return True
"""


def test_long_messages_arrive_whole(tmp_path):
    """fmpy's proxy cuts a message at 2048 characters; gyrobot's formats it in full. (The
    fixture's text is a printf format, as FMI 2.0 says: '%%' arrives as '%'.)"""
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / "longlog.py"
    script.write_text(LONG_LOG)
    path = Path(FmuBuilder.build_FMU(script, dest=tmp_path / "out"))
    s = FMUSlave("l", str(path), read_model_info(str(path)))
    try:
        s.instantiate()
        s.setup_experiment(0.0, 1.0)
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        s.bind([], None, [], None, [], None, [], None)
        assert s.do_step(0.0, 0.1, 1) == 0
        assert s.messages[-1] == (1, "logStatusWarning", "A" * 5000 + " end: 100 % done")
    finally:
        s.terminate()
        s.free()


#: the FMUs and the String values of test_percent_in_a_message_is_text_not_a_format
PERCENT_FMUS = ["reference", "reference@fmi3"]
PERCENT_VALUES = ["50%d", "%s%s%s%s%s%s%n", "100 %"]


@pytest.fixture(scope="module")
def percent_runs():
    """Every FMU of PERCENT_FMUS with every value of PERCENT_VALUES, run in ONE fresh
    interpreter (a regression that crashes the host cannot take the test session down;
    one interpreter's start instead of six): ``({(fmu, value): (status, message)} of the
    runs it finished, the finished process)``."""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(REPO)!r})
        from orchestrator import load_system, run_system
        for fmu in {PERCENT_FMUS!r}:
            for value in {PERCENT_VALUES!r}:
                cfg = {{"components": {{"reference": {{"fmu": fmu,
                                                     "parameters": {{"shape": "circle"}}}}}},
                       "simulation": {{"stop": 0.01, "step": 0.001}}}}
                system = load_system(cfg)
                system.components["reference"].parameters["shape"] = value
                r = run_system(system)
                print(json.dumps([fmu, value, r.status, r.failure.message]), flush=True)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=REPO)
    runs = {}
    for line in proc.stdout.splitlines():
        fmu, value, status, message = json.loads(line)
        runs[(fmu, value)] = (status, message)
    return runs, proc


@pytest.mark.parametrize("fmu", PERCENT_FMUS)
@pytest.mark.parametrize("value", PERCENT_VALUES)
def test_percent_in_a_message_is_text_not_a_format(fmu, value, percent_runs):
    """A String parameter value quoted in the FMU's rejection message: with '%' unescaped
    an FMI 2.0 host formats it as printf conversions ('50%d' arrived as '503'; '%s...%n'
    crashed the host with SIGSEGV). The value is set after loading, past the loader's
    check of String choices, so that the FMU itself rejects it. In a subprocess
    (:func:`percent_runs`), so that a regression cannot take the test session down."""
    runs, proc = percent_runs
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    status, message = runs[(fmu, value)]
    assert status == "failed"
    assert f"shape={value!r} is not allowed" in message, message


def test_gyrobot_proxy_has_one_target():
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE

    from orchestrator.cosim import fmulog

    assert native.log_proxy(fmulog.fmi2_logger()) is not None  # the one gyrobot registered
    with pytest.raises(ValueError, match="one target"):
        native.log_proxy(fmi2CallbackLoggerTYPE(lambda *a: None))


def test_run_system_is_unaffected(built_fmu):
    """A whole run logs through the proxy: the gyroscope's wall message reaches the
    result."""
    cfg = {"components": {"g": {"fmu": str(built_fmu("gyroscope")),
                                "parameters": {"theta_start": 3.14, "theta_dot_start": 3e4}}},
           "simulation": {"stop": 0.01, "step": 0.001}}
    r = run_system(load_system(cfg))
    assert r.status == "failed" and "reached the wall" in r.failure.message
