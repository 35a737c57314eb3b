"""Cross-check with libcosim (the Open Simulation Platform's master, libcosimpy 0.0.6 =
libcosim 0.11.2): the exported SSP runs in libcosim and its trajectories equal gyrobot's
own run with the same coupling scheme (``jacobi-libcosim``) and step.

libcosim runs in a subprocess (experiments/analysis/run_in_libcosim.py, the script that
docs/interop.md gives to users): pythonfmu FMUs share one Python interpreter per process,
and libcosim steps its FMUs from a thread pool; a separate process keeps the two masters'
FMU instances and module imports apart (the six Table 1 cases run one after the other in
one such process).

References:
- every case of experiments/paper_table1.yaml, 1 s (1000 steps): libcosim vs gyrobot's
  jacobi-libcosim, to 1e-9 on the recorded robot, controller and reference signals;
- a ramp -> gain -> integrator chain (the orchestrator's pythonfmu fixtures) against the
  closed forms of both schemes, derived by hand below (libcosim's initialisation included);
- gyrobot's gauss-seidel and jacobi against libcosim: a first-order difference in h,
  measured at h = 1e-3 and 5e-4 s.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from orchestrator import load_system, run_system
from orchestrator.ssp.write import export_ssp
from orchestrator.sweep.cases import load_experiment

ROOT = Path(__file__).resolve().parents[2]
RUNNER = ROOT / "experiments" / "analysis" / "run_in_libcosim.py"
TABLE1 = ROOT / "experiments" / "paper_table1.yaml"
CASES = [c["name"] for c in yaml.safe_load(TABLE1.read_text())["cases"]]
SIGNALS = ["robot.x", "robot.y", "robot.theta", "robot.v", "robot.omega",
           "controller.v_cmd", "controller.omega_cmd", "controller.e_x", "controller.e_y",
           "controller.e_theta", "reference.x_r", "reference.y_r", "reference.theta_r",
           "gyroscope.theta"]


def libcosim(ssp: Path, *args: str) -> pd.DataFrame:
    """Run ``ssp`` in libcosim (a subprocess); every step, t0 included."""
    done = subprocess.run([sys.executable, str(RUNNER), str(ssp), *args], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return pd.read_csv(io.StringIO(done.stdout))


def test_libcosim_version():
    """docs/interop.md describes this version's fixed_step_algorithm (libcosim 0.11)."""
    import ctypes
    import importlib.metadata

    from libcosimpy._internal import libcosimc

    class Version(ctypes.Structure):
        _fields_ = [("major", ctypes.c_int), ("minor", ctypes.c_int), ("patch", ctypes.c_int)]

    fn = libcosimc().cosim_libcosim_version
    fn.restype = Version
    v = fn()
    assert importlib.metadata.version("libcosimpy") == "0.0.6"
    assert (v.major, v.minor) == (0, 11)


@pytest.fixture(scope="module")
def table1(fmu_dir):
    return load_experiment(TABLE1, fmu_dir=fmu_dir, overrides={
        "simulation.stop": 1.0, "simulation.algorithm": "jacobi-libcosim"})


#: run_in_libcosim.py's main() for each (archive, CSV) pair of argv[2], in one process
_MANY = """
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("run_in_libcosim", sys.argv[1])
runner = importlib.util.module_from_spec(spec)
spec.loader.exec_module(runner)
for ssp, csv in json.loads(sys.argv[2]):
    assert runner.main([ssp, "-o", csv]) == 0, ssp
"""


@pytest.fixture(scope="module")
def table1_in_libcosim(table1, tmp_path_factory) -> dict:
    """case id -> libcosim's run of its exported SSP (every step, t0 included): the six
    archives run one after the other by run_in_libcosim.py's ``main`` in ONE subprocess
    (its CSVs are those of six runs of the script, value for value: checked 2026-12-17;
    an interpreter and libcosimpy's import saved five times, 0.56 s of CPU)."""
    out = tmp_path_factory.mktemp("table1_libcosim")
    pairs = [(str(export_ssp(c.system, out / f"{c.id}.ssp")), str(out / f"{c.id}.csv"))
             for c in table1.cases]
    done = subprocess.run([sys.executable, "-c", _MANY, str(RUNNER), json.dumps(pairs)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return {c.id: pd.read_csv(csv) for c, (_, csv) in zip(table1.cases, pairs, strict=True)}


@pytest.mark.parametrize("case", CASES)
def test_paper_table1_case_equals_libcosim(case, table1, table1_in_libcosim):
    (c,) = [c for c in table1.cases if c.id == case]
    theirs = table1_in_libcosim[case]
    ours = run_system(c.system)
    assert ours.ok, ours.message
    df = ours.dataframe
    assert len(df) == len(theirs) == 1001
    np.testing.assert_allclose(theirs["time"], df["time"], rtol=0, atol=1e-15)
    # 1e-9 absolute, relative to the signal's size where it exceeds 1 (the chaos laws'
    # v_cmd reaches 1.5e4 m/s on the sine and 5.8e4 m/s on the sinc in 1 s); measured
    # worst: 1.7e-12 (fl), 6.7e-9 m/s on robot.v of fl_chaos_sine (4.6e-13 relative)
    worst = {}
    for s in SIGNALS:
        scale = max(1.0, float(np.abs(theirs[s]).max()))
        worst[s] = float(np.abs(df[s].to_numpy() - theirs[s].to_numpy()).max()) / scale
    assert max(worst.values()) < 1e-9, worst
    # a real trajectory was compared: the robot moved and turned (on the circle, started on
    # the reference, the commands are constant: v = omega = 1 from t0 on, in both masters)
    assert np.ptp(df["robot.x"]) + np.ptp(df["robot.y"]) > 0.5
    assert np.ptp(df["robot.theta"]) > 0.2


# -- the scheme itself, against closed forms ---------------------------------------------------
@pytest.fixture(scope="module")
def chain(fixture_fmu):
    """ramp (RampIntegrator, u = 1, y0 = 5: y(t) = 5 + t) -> gain (k = 2, y = 2u, direct
    feedthrough) -> integ (RampIntegrator, y(t_{k+1}) = y(t_k) + h u). The session's
    builds of the two fixtures (tests/conftest.py ``fixture_fmu``: the same build, with
    their declared dependencies), not two more."""
    fmus = {script: str(fixture_fmu(script)) for script in ("ramp_integrator.py", "gain.py")}
    return {
        "components": {
            "ramp": {"fmu": fmus["ramp_integrator.py"], "validate": False,
                     "parameters": {"y0": 5.0}, "start": {"u": 1.0}},
            "gain": {"fmu": fmus["gain.py"], "validate": False, "parameters": {"k": 2.0}},
            "integ": {"fmu": fmus["ramp_integrator.py"], "validate": False},
        },
        "connections": ["ramp.y -> gain.u", "gain.y -> integ.u"],
        "simulation": {"start": 0.0, "stop": 0.02, "step": 1.0e-3},
        "record": {"variables": ["ramp.y", "gain.y", "integ.y"]},
    }


def closed_form(scheme: str, t: np.ndarray, h: float) -> dict:
    """Derived by hand from each scheme's rules (docs/system.md), n = t / h:

    - both: ramp.y(t_n) = 5 + t_n (u = 1 held, y0 = 5 applied at exitInitializationMode;
      in Initialization Mode the fixture's y is still 0);
    - jacobi-libcosim / libcosim: the gain exits Initialization Mode with the ramp's
      Initialization-Mode output 0, so gain.y(t0) = 0; after step k it shows 2 u held
      over the step = 2 ramp.y(t_k): gain.y(t_n) = 2 (5 + t_{n-1}); integ holds, over
      step k, gain.y read after step k-1: integ.y(t_n) = h * sum_{k=1}^{n-1} 2 (5 + t_{k-1})
      = t_{n-1} (10 + t_{n-2});
    - jacobi (gyrobot's, feedthrough refreshed): gain.y(t_n) = 2 (5 + t_n) from t0 on;
      integ.y(t_n) = h * sum_{k=0}^{n-1} 2 (5 + t_k) = 10 t_n + t_n t_{n-1}.
    """
    ramp = 5.0 + t
    if scheme == "libcosim":
        gain = np.where(t == 0, 0.0, 2.0 * (5.0 + t - h))
        integ = np.where(t == 0, 0.0, (t - h) * (10.0 + t - 2 * h))
    else:
        gain = 2.0 * (5.0 + t)
        integ = 10.0 * t + t * (t - h)
    return {"ramp.y": ramp, "gain.y": gain, "integ.y": integ}


@pytest.mark.parametrize("tool, algorithm, form", [
    ("libcosim", "jacobi-libcosim", "libcosim"),
    ("gyrobot", "jacobi-libcosim", "libcosim"),
    ("gyrobot", "jacobi", "jacobi"),
])
def test_chain_closed_form(tool, algorithm, form, chain, tmp_path):
    cfg = {**chain, "simulation": {**chain["simulation"], "algorithm": algorithm}}
    system = load_system(cfg)
    if tool == "libcosim":
        df = libcosim(export_ssp(system, tmp_path / "chain.ssp"), "--variables",
                      "ramp.y", "gain.y", "integ.y")
    else:
        result = run_system(system)
        assert result.ok, result.message
        df = result.dataframe
    t = df["time"].to_numpy()
    assert len(t) == 21
    expected = closed_form(form, t, 1.0e-3)
    for name, want in expected.items():
        np.testing.assert_allclose(df[name].to_numpy(), want, rtol=0, atol=1e-12,
                                   err_msg=f"{tool} {algorithm} {name}")


# -- gyrobot's other schemes vs libcosim: first order in h -------------------------------------
def _offset_overrides(h: float) -> dict:
    """fl_circle started 5 cm and 0.05 rad off the reference (a transient, so the commands
    vary; poles -10 so that h = 1e-3 is in the asymptotic range, |p| h << 1), 0.5 s at
    ``h``, sampled every 0.05 s."""
    return {"simulation.stop": 0.5, "simulation.step": h, "record.interval": 0.05,
            "robot.x_start": 1.05, "robot.theta_start": 1.6207963267948966,
            "controller.pole1": -10.0, "controller.pole2": -10.0}


@pytest.fixture(scope="module")
def libcosim_offset(fmu_dir, tmp_path_factory):
    """``libcosim_offset(h)`` -> libcosim's run of :func:`_offset_overrides` (jacobi-libcosim)
    sampled every 0.05 s; run once per step ``h`` for both schemes compared with it."""
    runs = {}

    def run(h: float) -> pd.DataFrame:
        if h not in runs:
            exp = load_experiment(TABLE1, fmu_dir=fmu_dir, overrides={
                **_offset_overrides(h), "simulation.algorithm": "jacobi-libcosim"})
            ssp = export_ssp(exp.cases[0].system, tmp_path_factory.mktemp("offset") / f"c{h}.ssp")
            runs[h] = libcosim(ssp).iloc[::round(0.05 / h)].reset_index(drop=True)
        return runs[h].copy()

    return run


def _difference(algorithm: str, h: float, theirs: pd.DataFrame, fmu_dir) -> dict:
    """max |gyrobot(algorithm) - libcosim| over the run of :func:`_offset_overrides`
    (``theirs``: libcosim's, :func:`libcosim_offset`)."""
    ov = _offset_overrides(h)
    exp = load_experiment(TABLE1, fmu_dir=fmu_dir, validate_fmus=False,
                          overrides={**ov, "simulation.algorithm": algorithm})
    ours = run_system(exp.cases[0].system).dataframe
    assert exp.cases[0].id == "fl_circle" and len(ours) == len(theirs) == 11
    return {s: float(np.abs(ours[s].to_numpy() - theirs[s].to_numpy()).max())
            for s in ("robot.x", "robot.theta")}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_other_schemes_differ_by_order_h(algorithm, libcosim_offset, fmu_dir):
    # fl_circle with an initial error: both masters initialise the controller alike (the
    # FMUs' outputs are available in Initialization Mode), so the difference is the
    # coupling alone: gyrobot's robot holds v_cmd(t_k) computed
    # from the inputs at t_k, libcosim's the controller's output read after its step
    # k-1, computed from the inputs at t_{k-1}: an O(h) difference in every command.
    coarse = _difference(algorithm, 1.0e-3, libcosim_offset(1.0e-3), fmu_dir)
    fine = _difference(algorithm, 5.0e-4, libcosim_offset(5.0e-4), fmu_dir)
    # measured: theta 1.69e-3 -> 8.33e-4 rad, x 1.54e-4 -> 7.65e-5 m (gauss-seidel),
    # theta 1.67e-3 -> 8.22e-4 rad, x 1.55e-4 -> 7.73e-5 m (jacobi): ratio 2.0
    assert 1e-3 < coarse["robot.theta"] < 3e-3
    assert 1e-4 < coarse["robot.x"] < 3e-4
    for s in coarse:
        assert 1.6 < coarse[s] / fine[s] < 2.4, (s, coarse[s], fine[s])
