"""A small fmpy host for the FMU tests: one instance of an FMI 2.0 or FMI 3.0 FMU by
variable name, and runs of it step by step."""

import math
from ctypes import byref

import numpy as np
from fmpy import extract, read_model_description

from fmus.builder.model_description import load_slave_class


class Instance:
    """One FMU instance through fmpy (FMU2Slave or FMU3Slave), by variable name."""

    def __init__(self, path, t0=0.0, strings=(), reals=(), name="inst"):
        md = read_model_description(str(path))
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.log = []
        unzipped = extract(str(path))
        common = dict(guid=md.guid, unzipDirectory=unzipped, instanceName=name,
                      modelIdentifier=md.coSimulation.modelIdentifier)
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            def logger(env, status, category, message):
                self.log.append((status, message.decode()))

            self.fmu = FMU3Slave(**common)
            self.fmu.instantiate(loggingOn=True, logMessage=logger)
            self.fmu.enterInitializationMode(startTime=t0)
        else:
            from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions
            from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger
            from fmpy.logging import addLoggerProxy

            def logger(component, instance, status, category, message):
                self.log.append((status, message.decode()))

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = Logger(logger)
            callbacks.allocateMemory = defaultCallbacks.allocateMemory
            callbacks.freeMemory = defaultCallbacks.freeMemory
            addLoggerProxy(byref(callbacks))
            self.fmu = FMU2Slave(**common)
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
            self.fmu._keep_callbacks = callbacks
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        for key, value in strings:
            self.fmu.setString([self.vr[key]], [value])
        self.set(dict(reals))

    def set(self, values):
        if values:
            refs = [self.vr[k] for k in values]
            (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, list(values.values()))

    def get(self, names):
        """Values of ``names`` (Real and Integer) as floats, in order."""
        real = [n for n in names if self.type[n] in ("Real", "Float64")]
        integer = [n for n in names if n not in real]
        get_real = self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal
        get_int = self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger
        got = dict(zip(real, get_real([self.vr[n] for n in real]), strict=True))
        if integer:
            got.update(zip(integer, get_int([self.vr[n] for n in integer]), strict=True))
        return [float(got[n]) for n in names]

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def outputs_of(name):
    return [v.name for v in load_slave_class(name).INTERFACE if v.causality == "output"]


def run(path, name, t0, h, n, strings=(), reals=(), inputs=None, tunes=None):
    """Rows (t, outputs...) at t0, t0 + h, ..., t0 + n h; ``inputs(t)`` -> input values
    set before each step (the outputs are also read right after setting them, before
    the step: direct feedthrough), ``tunes`` = {step index: values} set before that step."""
    inst = Instance(path, t0, strings, reals)
    if inputs is not None:
        inst.set(inputs(t0))
    inst.fmu.exitInitializationMode()
    outs = outputs_of(name)
    rows = [[t0, *inst.get(outs)]]
    for k in range(n):
        t = t0 + k * h
        if inputs is not None:
            inst.set(inputs(t))
            rows.append([t, *inst.get(outs)])
        inst.set((tunes or {}).get(k, {}))
        inst.step(t, h)
        rows.append([t + h, *inst.get(outs)])
    inst.close()
    return np.array(rows), inst.log


def controller_inputs(t):
    """Smooth, plausible inputs of the controller (robot near a circle reference)."""
    xr, yr = math.cos(t), math.sin(t)
    return {"x": xr - 0.1 + 0.05 * math.sin(3 * t), "y": yr + 0.2 * math.cos(2 * t),
            "theta": t + math.pi / 2 - 0.1 * math.sin(t), "v": 0.9 + 0.1 * math.cos(t),
            "omega": 1.0 + 0.2 * math.sin(2 * t),
            "x_r": xr, "y_r": yr, "theta_r": t + math.pi / 2, "v_r": 1.0, "omega_r": 1.0,
            "v_r_dot": 0.0, "omega_r_dot": 0.0, "x_r_dot": -yr, "y_r_dot": xr,
            "x_r_ddot": -xr, "y_r_ddot": -yr,
            "theta_g": 0.5 * math.sin(5 * t), "theta_g_dot": 2.5 * math.cos(5 * t),
            "theta_g_ddot": -12.5 * math.sin(5 * t), "theta_g_dddot": -62.5 * math.cos(5 * t)}
