"""Model Exchange FMUs in a system (orchestrator/cosim/me.py): the Reference FMUs VanDerPol,
BouncingBall, Dahlquist (FMI 2.0 and 3.0) and Roberts (FMI 3.0, stiff), each integrated by
gyrobot's master, against three independent references: ``fmpy.simulate_fmu(...,
fmi_type='ModelExchange')``, the FMUs' own reference CSVs, and closed forms (Dahlquist's
exp(-k t), BouncingBall's bounce times and parabolas) or scipy (Roberts by Radau).

Roberts' archive carries BouncingBall's CSV under the name Roberts_out.csv (same 25356
bytes, columns time,h,v): it is checked against fmpy and scipy instead."""

import io
import math
import zipfile

import numpy as np
import pandas as pd
import pytest
from fmpy import simulate_fmu
from scipy.integrate import solve_ivp

from orchestrator import ConfigError, load_system, run_system
from orchestrator.cosim.me import me_slave
from orchestrator.system.modelinfo import read_model_info
from tests.systems import REFERENCE_FMUS, model_exchange_only

REF = REFERENCE_FMUS  # tests/systems.py: $GYROBOT_REFERENCE_FMUS, or beside the checkout
G, E, V_MIN = 9.81, 0.7, 0.1  # BouncingBall's g [m/s2], restitution, V_MIN [m/s] (model.c)

pytestmark = pytest.mark.skipif(not REF.is_dir(), reason="the Reference FMUs are not here")


def system(fmu, stop, step, method="cvode", rtol=1e-8, atol=None, interface="model-exchange",
           max_step=None):
    comp = {"fmu": str(fmu), "solver": {"method": method, "rtol": rtol}}
    for key, value in (("atol", atol), ("max_step", max_step)):
        if value is not None:
            comp["solver"][key] = value
    if interface is not None:
        comp["interface"] = interface
    return load_system({"components": {"m": comp},
                        "simulation": {"stop": stop, "step": step}})


def run(fmu, stop, step, **kw):
    res = run_system(system(fmu, stop, step, **kw))
    assert res.ok, res.message
    if kw.get("interface", "model-exchange") == "model-exchange":  # the reference loop
        assert res.metadata["loop"] == "python"
    return res.dataframe


def reference_csv(fmu):
    with zipfile.ZipFile(fmu) as z:
        name = next(n for n in z.namelist() if n.endswith("_out.csv"))
        return pd.read_csv(io.BytesIO(z.read(name)))


def bounce_times(h0=1.0):
    """The analytic bounce times of BouncingBall (h0 [m], dropped at rest), until the
    rebound speed falls below V_MIN; and the rebound speeds."""
    t, v = [math.sqrt(2 * h0 / G)], [G * math.sqrt(2 * h0 / G) * E]
    while v[-1] >= V_MIN:
        t.append(t[-1] + 2 * v[-1] / G)
        v.append(v[-1] * E)
    return np.array(t), np.array(v[:-1])


def ball_height(t):
    times, speeds = bounce_times()
    if t < times[0]:
        return 1.0 - G * t * t / 2
    i = np.searchsorted(times, t, side="right") - 1
    if i >= len(speeds):
        return 0.0
    s = t - times[i]
    return speeds[i] * s - G * s * s / 2


CASES = [(2, "VanDerPol", 5.0, 0.01), (2, "BouncingBall", 3.0, 0.01), (2, "Dahlquist", 10.0, 0.1),
         (3, "VanDerPol", 5.0, 0.01), (3, "BouncingBall", 3.0, 0.01), (3, "Dahlquist", 10.0, 0.1)]


@pytest.mark.parametrize(("fmi", "name", "stop", "step"), CASES,
                         ids=[f"fmi{f}-{n}" for f, n, _, _ in CASES])
def test_reference_fmus_agree_with_fmpy_and_their_csv(fmi, name, stop, step):
    fmu = REF / f"fmi{fmi}" / f"{name}.fmu"
    ours = run(fmu, stop, step, rtol=1e-8, max_step=stop / 50)  # fmpy's CVode max step
    theirs = simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=stop,
                          output_interval=step, relative_tolerance=1e-8, record_events=False)
    csv = reference_csv(fmu)
    columns = [c for c in csv.columns if c != "time"]
    t = ours["time"].to_numpy()
    assert np.allclose(theirs["time"][: len(t)], t, atol=1e-12)
    for c in columns:
        y = ours[f"m.{c}"].to_numpy()
        scale = max(1.0, np.abs(y).max())
        assert np.abs(y - theirs[c][: len(t)]).max() < 2e-5 * scale, c
        ref = np.interp(t, csv["time"], csv[c])  # the CSV's grid: every 0.01 s or coarser
        # the CSV comes from the FMU's own fixed-step Co-Simulation (Euler): its bounces
        # fall on its grid and drift from the exact ones: compared away from both, and
        # before the ball comes to rest (t < 2.3 s; the CSV keeps bouncing after)
        keep = np.ones(len(t), bool)
        if name == "BouncingBall":
            ups = csv["time"].to_numpy()[1:][np.diff(csv["v"].to_numpy()) > 0]
            bounces = np.concatenate([bounce_times()[0], ups])
            keep = (np.abs(t[:, None] - bounces[None, :]).min(axis=1) > 2 * step) & (t < 2.3)
        # (its v is off by up to 0.35 m/s there: a weak reference; fmpy's and the
        # analytic bounces below are the strong ones)
        assert np.abs(y - ref)[keep].max() < (0.1 if name == "BouncingBall" else 0.05) * scale, c
    if name == "Dahlquist":  # x' = -k x, x(0) = 1, k = 1
        assert np.abs(ours["m.x"] - np.exp(-t)).max() < 1e-6


@pytest.mark.parametrize(("fmi", "method"), [(2, "cvode"), (3, "cvode"), (3, "rk45"),
                                             (2, "dop853")])
def test_bouncing_ball_bounces_at_the_analytic_times(fmi, method):
    fmu = REF / f"fmi{fmi}" / "BouncingBall.fmu"
    s = system(fmu, 3.0, 0.01, method=method, rtol=1e-10, atol=1e-10)
    comp = s.components["m"]
    slave = me_slave("m", str(fmu), comp.model, solver=s.config.components["m"].solver)
    res = run_system(s, slaves={"m": slave})
    assert res.ok, res.message
    times, _ = bounce_times()
    events = np.array(slave.events)
    assert len(events) == len(times)  # the last bounce stops the ball (v < V_MIN)
    assert np.abs(events - times).max() < 1e-6
    h = res.dataframe["m.h"].to_numpy()
    exact = np.array([ball_height(t) for t in res.dataframe["time"]])
    assert np.abs(h - exact).max() < 1e-6


def test_roberts_stiff_agrees_with_fmpy_and_scipy_radau():
    fmu = REF / "fmi3" / "Roberts.fmu"
    stop, step = 40.0, 0.5
    ours = run(fmu, stop, step, rtol=1e-8, max_step=stop / 50)
    theirs = simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=stop,
                          output_interval=step, relative_tolerance=1e-8, record_events=False)

    def robertson(_t, y):
        return [-0.04 * y[0] + 1e4 * y[1] * y[2], 0.04 * y[0] - 1e4 * y[1] * y[2]
                - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2]

    t = ours["time"].to_numpy()
    exact = solve_ivp(robertson, (0, stop), [1, 0, 0], method="Radau", t_eval=t,
                      rtol=1e-11, atol=[1e-14, 1e-16, 1e-14]).y
    for i, c in enumerate(("y1", "y2", "y3")):
        y = ours[f"m.{c}"].to_numpy()
        scale = np.abs(exact[i]).max()
        assert np.abs(y - exact[i]).max() < 1e-4 * scale, c
        fmpy_y = np.interp(t, theirs["time"], theirs[c])
        # fmpy's own result is the less accurate one here (its y1 is off Radau's by
        # about 1e-3 at rtol 1e-8): agreement to 2e-3, and ours is the closer to Radau
        assert np.abs(y - fmpy_y).max() < 2e-3, c  # mass fractions: y1 + y2 + y3 = 1
        assert np.abs(y - exact[i]).max() <= np.abs(fmpy_y - exact[i]).max() + 1e-9, c
    assert ours["m.y1"].iloc[-1] == pytest.approx(0.7158, abs=2e-4)  # Hairer-Wanner, t=40


def test_an_me_only_fmu_is_accepted_and_runs_as_model_exchange(tmp_path):
    """VanDerPol with its Co-Simulation interface removed from the modelDescription:
    ``interface`` omitted picks Model Exchange; asking for co-simulation is refused."""
    src = REF / "fmi2" / "VanDerPol.fmu"
    dst = model_exchange_only(src, tmp_path / "VanDerPolME.fmu")
    caps = read_model_info(str(dst)).capabilities
    assert "modelIdentifier" not in caps and caps["interfaces"] == ("ModelExchange",)
    me_only = run(dst, 1.0, 0.01, interface=None)
    both = run(src, 1.0, 0.01)
    assert np.array_equal(me_only["m.x0"], both["m.x0"])
    cosim = run(src, 1.0, 0.01, interface=None)  # the CS interface where the FMU has it
    assert np.abs(cosim["m.x0"] - both["m.x0"]).max() < 1e-2
    with pytest.raises(ConfigError, match=r"components\.m\.interface.*no co-simulation "
                                          r"interface \(it has: model-exchange\)"):
        system(dst, 1.0, 0.01, interface="co-simulation")


@pytest.mark.parametrize("fmi", [2, 3])
def test_an_me_component_gets_its_inputs_as_a_co_simulation_one(fmi):
    """VanDerPol (Co-Simulation) -> Feedthrough (no states; Model Exchange or
    Co-Simulation): the inputs set before each step are held and read back through the
    ME interface exactly as through the CS one (same rows, bit for bit)."""
    def runs(interface):
        return run_system(load_system({
            "components": {
                "v": {"fmu": str(REF / f"fmi{fmi}" / "VanDerPol.fmu")},
                "f": {"fmu": str(REF / f"fmi{fmi}" / "Feedthrough.fmu"),
                      "interface": interface}},
            "connections": ["v.x0 -> f.Float64_continuous_input"],
            "simulation": {"stop": 1.0, "step": 0.01},
            "record": {"variables": ["v.x0", "f.Float64_continuous_output"]}}))

    me, cs = runs("model-exchange"), runs("co-simulation")
    assert me.ok and cs.ok, (me.message, cs.message)
    out = me.columns["f.Float64_continuous_output"]
    np.testing.assert_array_equal(out, cs.columns["f.Float64_continuous_output"])
    assert np.ptp(out) > 0.1  # it moves with x0


def test_an_integrator_failure_fails_the_run_and_keeps_the_rows(monkeypatch):
    """The integrator raising mid-run: doStep's status is error, the failure names the
    instance, the time and the integrator's message, the rows before it stay."""
    from orchestrator.cosim import me

    calls = {"n": 0}
    advance = me._RungeKutta.advance

    def failing(self, t, target):
        calls["n"] += 1
        if calls["n"] > 20:
            raise RuntimeError("step size too small (test)")
        return advance(self, t, target)

    monkeypatch.setattr(me._RungeKutta, "advance", failing)
    res = run_system(system(REF / "fmi2" / "Dahlquist.fmu", 10.0, 0.1, method="rk45"))
    assert res.status == "failed"
    assert res.failure.instance == "m" and res.failure.time == pytest.approx(2.0)
    assert "step size too small (test)" in res.message
    assert res.rows == 21 and np.abs(res.columns["m.x"] - np.exp(-res.columns["time"])).max() < 1e-5
