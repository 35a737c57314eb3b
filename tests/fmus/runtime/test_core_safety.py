"""Regression test: a rejected initialisation must not corrupt the host's interpreter.

pythonfmu 0.7 turned a Python exception raised in a slave callback into fmi2Fatal without
releasing the GIL state, and a later garbage collection in the host segfaulted (seen under
pytest at random places, e.g. inside sympy); pythonfmu3 0.3.4 released objects twice in
fmi3FreeInstance after one. The slave bases therefore never raise (fmus/runtime/core.py).

The cases run in a Python process of their own (one per FMI version, the three
components one after the other), so that a crash fails the tests instead of killing
pytest: ROUNDS (8) rounds of instantiating a built FMU with a bad parameter, exiting initialisation
(must return OK, having logged the rejection at error level), one doStep (must be refused
with Discard), terminate, freeInstance, then gc.collect() and allocation-heavy work (sympy
and dict churn). The process must exit with code 0 and report every round. The objects
of the imports are frozen (gc.freeze) before the rounds, so each gc.collect() scans what
the rounds made (the FMUs' modules and instances among them), not sympy's and numpy's
import-time objects: that was 0.12 s a collection, 48 of them per process.

Measured with the OLD behaviour (the shipped <name>_slavecore.py patched to raise
ValueError after logging, as the base did before): this script's process died with
SIGSEGV (exit code -11) in round 1 to 4 for all six cases (so 8 rounds, twice the latest
crash, instead of the first 20); a host that only called fmi2FreeInstance/fmi3FreeInstance
after the fmi2Fatal/fmi3Fatal crashed the same way.
Measured again 2026-12-17 with the harness as it is now (gc.freeze, a 5,000-entry churn
instead of 50,000) and the old behaviour as above (the script also catching fmpy's
exception at exitInitializationMode and going on), one case per process: every case died
with SIGSEGV within rounds 1 to 5 (1-based) in each of 5 runs (30 of 30); the harness as
it was (50,000 entries, no gc.freeze) within rounds 1 to 6 in 2 runs, so the cheaper
harness provokes the crash at least as early. The CPU of the two processes fell from
14.4 s to 3.5 s.
"""

import json
import subprocess
import sys

import pytest

from fmus import COMPONENTS
from fmus.builder.build import build_fmu

ROUNDS = 8

SCRIPT = r"""
import gc, json, sys
from ctypes import byref

import sympy as sp
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

fmi, cases, rounds = int(sys.argv[1]), json.loads(sys.argv[2]), int(sys.argv[3])
errors = []


def logger2(env, instance, status, category, message):  # lives as long as the process
    if status == 3:
        errors.append(message.decode())


def logger3(env, status, category, message):
    if status == 3:
        errors.append(message.decode())


if fmi == 2:
    from fmpy.fmi2 import FMU2Slave as Slave, defaultCallbacks, fmi2CallbackFunctions
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger2)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))
else:
    from fmpy.fmi3 import FMU3Slave as Slave

gc.freeze()  # the imports' objects: every gc.collect() below scans only the rounds' own
x, y = sp.symbols("x y")
for path, variable, value in cases:  # one after the other in this one process
    md = read_model_description(path)
    unzipped = extract(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    errors.clear()
    for k in range(rounds):
        fmu = Slave(guid=md.guid, unzipDirectory=unzipped, instanceName=f"bad{k}",
                    modelIdentifier=md.coSimulation.modelIdentifier)
        if fmi == 2:
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        else:
            fmu.instantiate(loggingOn=True, logMessage=logger3)
            fmu.enterInitializationMode(startTime=0.0)
        if isinstance(value, str):
            fmu.setString([vr[variable]], [value])
        elif fmi == 2:
            fmu.setReal([vr[variable]], [value])
        else:
            fmu.setFloat64([vr[variable]], [value])
        fmu.exitInitializationMode()  # fmpy raises FMICallException for any status but OK
        try:
            fmu.doStep(0.0, 1e-3)
        except FMICallException as exc:
            refused = exc.status
        else:
            refused = 0
        fmu.terminate()
        fmu.freeInstance()
        del fmu
        gc.collect()
        churn = {i: (str(i) * 3, [i] * 4) for i in range(5_000)}  # allocation-heavy work
        del churn
        expr = sp.expand((x + (k + 2) * y + 1) ** 12)  # 91 terms, new every round
        gc.collect()
        print(f"round {k} refused {refused} errors {len(errors)} terms {len(expr.args)}",
              flush=True)
    print(json.dumps(errors[:2]), flush=True)
"""

#: (component, variable, bad value, the reason the rejection names)
CASES = [
    ("robot", "model", "bogus", "model='bogus' is not allowed (allowed: 'kinematic', 'dynamic')"),
    ("controller", "pole1", 1.0, "pole1=1.0 is not allowed: a pole must be real, finite and "
                                 "strictly negative [1/s]"),
    ("gyroscope", "tolerance", 1.0, "tolerance=1.0 is above its maximum 0.001"),
]


@pytest.fixture(scope="module")
def runs(built_fmu, fmu3_dir):
    """FMI version -> the stdout lines of each case (ROUNDS + 1 lines each), from ONE
    process per version running the three cases one after the other."""
    out = {}
    for fmi in (2, 3):
        cases = [[str(built_fmu(n) if fmi == 2 else build_fmu(n, fmu3_dir, fmi=3)), v, x]
                 for n, v, x, _ in CASES]
        run = subprocess.run([sys.executable, "-c", SCRIPT, str(fmi), json.dumps(cases),
                              str(ROUNDS)], capture_output=True, text=True, timeout=300)
        lines = run.stdout.splitlines()
        out[fmi] = (run, [lines[i:i + ROUNDS + 1] for i in range(0, len(lines), ROUNDS + 1)])
    return out


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("case", range(len(CASES)), ids=[c[0] for c in CASES])
def test_rejected_initialisation_leaves_the_host_interpreter_intact(runs, fmi, case):
    name, _, _, rejected = CASES[case]
    run, sections = runs[fmi]
    assert run.returncode == 0, (run.returncode, run.stderr[-3000:])
    lines = sections[case]
    rounds = [line.split() for line in lines[:-1]]
    assert len(rounds) == ROUNDS
    for k, words in enumerate(rounds):
        assert words[:4] == ["round", str(k), "refused", "2"], words  # Discard every round
        assert words[5] == str(2 * (k + 1)), words  # rejection + refused step logged, each
        assert words[7] == "91"  # the sympy work really ran
    first, again = json.loads(lines[-1])
    assert first == f"{COMPONENTS[name]} 'bad0' at t=0 s: initialisation rejected: {rejected}"
    assert again == first + " (no further step possible)"
