"""Run an SSP 1.0 archive (e.g. from ``gyrobot export-ssp``) in libcosim (libcosimpy).

    python experiments/analysis/run_in_libcosim.py out.ssp [--stop 1.0] [-o result.csv]
        [--variables robot.x robot.y ...]

libcosim (the Open Simulation Platform's co-simulation master, through the ``libcosimpy``
wheel: ``pip install libcosimpy``) reads the SSD, the step from the ``com.opensimulationplatform``
annotation of its default experiment, runs its fixed-step (Jacobi) algorithm from the
default experiment's start time to ``--stop`` (default: its stop time) and records every
step with a time-series observer. The CSV has ``time`` then one ``instance.variable``
column per recorded variable (default: every output of every component), written with
``%.17g`` like gyrobot's own CSV. gyrobot reproduces this scheme with
``simulation.algorithm: jacobi-libcosim`` (docs/system.md, docs/interop.md).

The FMUs are pythonfmu FMUs: this interpreter's libpython is already loaded, so no
``gyrobot host-env`` setting is needed when libcosim runs inside Python.

Uses only the standard library, xml.etree and libcosimpy (no gyrobot import), so it also
works outside gyrobot's environment.
"""

from __future__ import annotations

import argparse
import ctypes
import fnmatch
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

SSD_NS = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
NS_PER_S = 1_000_000_000


def _default_experiment(ssd: Path) -> tuple[float, float | None, float | None]:
    """(startTime, stopTime, baseStepSize) of the SSD (None where absent)."""
    root = ET.parse(ssd).getroot()
    exp = root.find(f"{SSD_NS}DefaultExperiment")
    if exp is None:
        return 0.0, None, None
    step = None
    for el in exp.iter():
        if el.tag.endswith("}FixedStepAlgorithm"):
            step = float(el.get("baseStepSize"))
    stop = exp.get("stopTime")
    return float(exp.get("startTime", 0.0)), None if stop is None else float(stop), step


def _samples(observer, slave: int, vr: int, ctype, n: int):
    """All n samples (values, step numbers, times in ns) of one variable; called through
    the C API directly because libcosimpy 0.0.6's wrapper drops one sample (it counts the
    samples by the step numbers different from 0, and the first sample is step 0)."""
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimObserver import CosimObserver

    name = ("cosim_observer_slave_get_real_samples" if ctype is ctypes.c_double
            else "cosim_observer_slave_get_integer_samples")
    values, steps, times = (ctype * n)(), (ctypes.c_int64 * n)(), (ctypes.c_int64 * n)()
    fn = wrap_function(lib=libcosimc(), funcname=name, restype=ctypes.c_int64, argtypes=[
        ctypes.POINTER(CosimObserver), ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
        ctypes.c_size_t, ctype * n, ctypes.c_int64 * n, ctypes.c_int64 * n])
    got = fn(observer.ptr(), slave, vr, 0, n, values, steps, times)
    if got != n:
        raise RuntimeError(f"libcosim returned {got} of {n} samples (slave {slave}, vr {vr})")
    return list(values), list(steps), list(times)


def run(ssp, stop: float | None = None, variables: list[str] | None = None) -> dict:
    """Run ``ssp`` (an .ssp archive or a SystemStructure.ssd) in libcosim; returns
    ``{"time": [...], "instance.variable": [...], ...}`` at every step, t0 included.
    ``variables``: instance.variable names or patterns (default: every output)."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)  # libcosim logs FMI Library debug lines to stdout
    ssp = Path(ssp).resolve()
    with tempfile.TemporaryDirectory(prefix="libcosim_ssp_") as tmp:
        if ssp.suffix.lower() == ".ssp":
            with zipfile.ZipFile(ssp) as z:
                z.extractall(tmp)
            ssd = Path(tmp) / "SystemStructure.ssd"
        else:
            ssd = ssp
        t0, ssd_stop, h = _default_experiment(ssd)
        stop = ssd_stop if stop is None else stop
        if h is None or stop is None:
            raise SystemExit(f"{ssp}: no osp:FixedStepAlgorithm baseStepSize / stopTime in "
                             f"the default experiment (give --stop)")
        h_ns = round(h * NS_PER_S)
        n = round((stop - t0) * NS_PER_S) // h_ns
        execution = CosimExecution.from_ssp_file(str(ssd))
        observer = CosimObserver.create_time_series(buffer_size=n + 1)
        execution.add_observer(observer)
        wanted = []  # (column, slave index, value reference, ctype)
        for info in execution.slave_infos():
            inst = info.name.decode()
            for v in execution.slave_variables(info.index):
                col = f"{inst}.{v.name.decode()}"
                vtype = CosimVariableType(v.type)
                if vtype not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                    continue
                output = CosimVariableCausality(v.causality) == CosimVariableCausality.OUTPUT
                if variables is None:
                    keep = output
                else:  # like gyrobot's record: patterns match outputs, exact names anything
                    keep = any(p == col or (output and fnmatch.fnmatchcase(col, p))
                               for p in variables)
                if keep:
                    ctype = ctypes.c_double if vtype == CosimVariableType.REAL else ctypes.c_int
                    wanted.append((col, info.index, v.reference, ctype, vtype))
        for _col, idx, vr, _ctype, vtype in wanted:
            observer.start_time_series(idx, vr, vtype)
        if not execution.step(n):
            from libcosimpy.CosimLogging import get_last_error_message

            raise RuntimeError(f"libcosim failed: {get_last_error_message()}")
        out: dict = {}
        for col, idx, vr, ctype, _vtype in wanted:
            values, steps, times = _samples(observer, idx, vr, ctype, n + 1)
            if "time" not in out:
                out["time"] = [t / NS_PER_S for t in times]
                out["step"] = steps
            out[col] = values
        return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ssp", help="an .ssp archive or a SystemStructure.ssd")
    ap.add_argument("--stop", type=float, default=None, help="stop time [s] (default: the "
                                                             "SSD's stopTime)")
    ap.add_argument("--variables", nargs="*", default=None, metavar="INSTANCE.VARIABLE",
                    help="names or patterns to record (default: every output)")
    ap.add_argument("-o", "--out", default=None, help="CSV file (default: stdout)")
    args = ap.parse_args(argv)
    result = run(args.ssp, args.stop, args.variables)
    cols = [c for c in result if c != "step"]
    fh = open(args.out, "w", encoding="utf-8") if args.out else sys.stdout  # noqa: SIM115
    try:
        fh.write(",".join(cols) + "\n")
        for i in range(len(result["time"])):
            fh.write(",".join(f"{result[c][i]:.17g}" for c in cols) + "\n")
    finally:
        if args.out:
            fh.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
