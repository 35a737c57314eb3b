"""The laws dfl and dfl_chaos (docs/derivations.md 3e) in the Controller model and FMU.

References, none of them the model module: the paper's fl (dfl must be it, bit for bit);
the law written here from 3e; the exact closed loop (scipy DOP853 of plant + xi +
gyroscope) against the analytic decay e(t) of the designed poles; and the 4-FMU
co-simulation (FMI 2.0 and 3.0) against an independent DOP853 integration of the
continuous-time dfl_chaos loop (tests/monolithic.py's circle and gyroscope), converging
at first order in the communication step (zero-order hold).
"""

import math
import random
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from fmus.controller import controller_model as model
from orchestrator import load_system, run_system
from tests.fmus.controller.conftest import (
    EPS,
    I_,
    B,
    M,
    R,
    assert_decays_as_analytic,
    random_case,
)
from tests.fmus.controller.test_controller_closed_loop import (
    gyro_equation,
    reference,
    second_order,
)
from tests.monolithic import circle, gyro_jerk, gyro_rhs

EXAMPLE = Path(__file__).resolve().parents[3] / "experiments" / "closed_loop_circle.yaml"
X0, Y0, TH0 = 1.1, -0.1, 1.4      # start pose [m, m, rad]; the circle starts at (1, 0, pi/2)


# == the law ===================================================================================
def law_3e(xi, inp, k_d, k_p, alpha, chaos):
    """(xi', omega) of 3e written here: p_d = p_r - alpha (theta_g, theta_g') if chaos."""
    a = alpha if chaos else 0.0
    g = [inp[n] for n in model.GYRO_INPUTS]
    xd = (inp["x_r"] - a * g[0], inp["x_r_dot"] - a * g[1], inp["x_r_ddot"] - a * g[2])
    yd = (inp["y_r"] - a * g[1], inp["y_r_dot"] - a * g[2], inp["y_r_ddot"] - a * g[3])
    c, s = math.cos(inp["theta"]), math.sin(inp["theta"])
    P1 = xd[2] + k_d * (xd[1] - xi * c) + k_p * (xd[0] - inp["x"])
    P2 = yd[2] + k_d * (yd[1] - xi * s) + k_p * (yd[0] - inp["y"])
    return P1 * c + P2 * s, (P2 * c - P1 * s) / xi


def test_dfl_is_fl_bit_for_bit():
    rng = random.Random("dfl-is-fl")
    for _ in range(200):
        inp, ext, par = random_case(rng, "fl")
        values = [inp[n] for n in model.INPUTS]
        assert model.evaluate_values("dfl", ext, values, par) == \
            model.evaluate_values("fl", ext, values, par)


@pytest.mark.parametrize("law", ["dfl", "dfl_chaos"])
def test_law_equals_3e_written_here(law):
    rng = random.Random(f"3e-{law}")
    worst = 0.0
    for _ in range(100):
        inp, ext, par = random_case(rng, law)
        out = model.evaluate(law, ext, inp, par)
        want = law_3e(ext, inp, par["k_d"], par["k_p"], par["alpha"], law == "dfl_chaos")
        got = (out["ext_dot"], out["omega_cmd"])
        for u, w in zip(got, want, strict=True):
            worst = max(worst, abs(u - w) / max(1.0, abs(w)))
        assert out["v_cmd"] == ext and not out["regularised"]
        assert out["tau1"] == out["tau2"] == 0.0
    assert worst < 1e-12


def test_dfl_chaos_reads_the_gyroscope_and_declares_it():
    """Each theta_g* input moves omega_cmd (declared), none moves v_cmd (= xi, the state);
    alpha moves dfl_chaos and not dfl."""
    rng = random.Random("deps")
    inp, ext, par = random_case(rng, "dfl_chaos")
    base = model.evaluate("dfl_chaos", ext, inp, par)
    for n in model.GYRO_INPUTS:
        moved = model.evaluate("dfl_chaos", ext, {**inp, n: inp[n] + 0.1}, par)
        assert moved["omega_cmd"] != base["omega_cmd"] and moved["v_cmd"] == base["v_cmd"], n
        assert n in model.DEPENDENCIES["dfl_chaos"]["omega_cmd"]
        assert n not in model.DEPENDENCIES["dfl"]["omega_cmd"]
    par2 = {**par, "alpha": par["alpha"] / 2}
    assert model.evaluate("dfl_chaos", ext, inp, par2)["omega_cmd"] != base["omega_cmd"]
    assert model.evaluate("dfl", ext, inp, par2) == model.evaluate("dfl", ext, inp, par)


def test_dfl_laws_start_xi_like_fl_and_step_it_exactly():
    assert model.initial_extension("dfl_chaos", 1.3, 0.0, 0.0, 0.0, EPS) == 1.3
    assert model.initial_extension("dfl", 0.0, 1.0, 0.0, 0.0, EPS) == model.EXT_FALLBACK
    assert model.initial_extension("dfl_chaos", 1.3, 0.0, 0.7, 0.0, EPS) == 0.7
    # xi' = c - k_d xi under held inputs: the exact step against solve_ivp
    rng = random.Random("xi-step")
    inp, ext, par = random_case(rng, "dfl_chaos")
    h = 0.05
    sol = solve_ivp(lambda t, z: [model.evaluate("dfl_chaos", z[0], inp, par)["ext_dot"]],
                    (0.0, h), [ext], method="DOP853", rtol=1e-12, atol=1e-14)
    s_dot = model.evaluate("dfl_chaos", ext, inp, par)["ext_dot"]
    assert model.advance_extension(ext, s_dot, par["k_d"], h) == pytest.approx(
        sol.y[0, -1], rel=1e-10, abs=1e-12)


# == exact closed loop: the world-frame error decays at the designed poles ====================
def exact_loop(law, curve, poles, horizon, offset, alpha):
    """DOP853 of (x, y, theta, xi, theta_g, theta_g') under the model's law; returns t,
    z = p_r - s - p (2, n) and the analytic second-order solution from z(0), z'(0)."""
    par = model.law_parameters(*poles, alpha, M, I_, B, R, EPS)
    ref, chaos = reference(curve), law == "dfl_chaos"
    r0 = ref(0.0)
    z0 = [r0["x_r"] + offset[0], r0["y_r"] + offset[1], r0["theta_r"] + offset[2],
          model.initial_extension(law, r0["v_r"], r0["omega_r"], 0.0, 0.0, EPS), 1.0, -1.0]
    acted = []

    def parts(t, z):
        r = ref(t)
        F, F3 = gyro_equation()(t, z[4], z[5])
        g = [z[4], z[5], F, F3]
        inp = {n: r[n] for n in model.REFERENCE_INPUTS}
        inp.update(zip(model.GYRO_INPUTS, g, strict=True))
        inp.update(x=z[0], y=z[1], theta=z[2], v=0.0, omega=0.0)
        return r, g, inp

    def rhs(t, z):
        _, g, inp = parts(t, z)
        out = model.evaluate(law, z[3], inp, par)
        acted.append(out["regularised"])
        v, w = out["v_cmd"], out["omega_cmd"]
        return [v * math.cos(z[2]), v * math.sin(z[2]), w, out["ext_dot"], g[1], g[2]]

    def error(t, z, dz):
        r, g, _ = parts(t, z)
        a = alpha if chaos else 0.0
        e = (r["x_r"] - a * g[0] - z[0], r["y_r"] - a * g[1] - z[1])
        de = (r["x_r_dot"] - a * g[1] - dz[0], r["y_r_dot"] - a * g[2] - dz[1])
        return e, de

    sol = solve_ivp(rhs, (0.0, horizon), z0, method="DOP853", rtol=1e-12, atol=1e-13,
                    t_eval=np.linspace(0.0, horizon, 201))
    assert sol.success, sol.message
    err = np.array([error(t, z, rhs(t, z))[0] for t, z in zip(sol.t, sol.y.T, strict=True)]).T
    e0, de0 = error(0.0, z0, rhs(0.0, z0))
    analytic = np.array([second_order(e0[i], de0[i], *poles, sol.t) for i in range(2)])
    return sol.t, err, analytic, any(acted)


@pytest.mark.parametrize("law, curve, poles, horizon, offset, alpha", [
    ("dfl", "sine", (-5.0, -3.0), 3.0, (0.3, -0.2, 0.25), 0.01),
    ("dfl_chaos", "circle", (-4.0, -4.0), 3.0, (0.3, -0.2, 0.25), 0.01),
    ("dfl_chaos", "sine", (-5.0, -3.0), 3.0, (0.3, -0.2, 0.25), 0.02),
    # the paper's fast poles, started ON the reference (the chaos target must be created)
    ("dfl_chaos", "circle", (-100.0, -100.0), 0.1, (0.0, 0.0, 0.0), 0.01),
    ("dfl_chaos", "sine", (-150.0, -150.0), 0.1, (0.0, 0.0, 0.0), 0.01),
])
def test_world_frame_error_decays_at_the_designed_poles(law, curve, poles, horizon, offset,
                                                         alpha):
    t, err, analytic, acted = exact_loop(law, curve, poles, horizon, offset, alpha)
    assert not acted, "xi stays away from 0: no regularisation"
    assert_decays_as_analytic(err, analytic, f"{law} {curve} {poles}")


# == the FMU in the 4-FMU loop against the continuous-time loop ===============================
POLE, T_END, ALPHA = -10.0, 1.0, 0.02
STEPS = (4e-3, 2e-3, 1e-3)


def dfl_chaos_circle(pole, alpha, t_eval):
    """Continuous-time dfl_chaos on the kinematic robot, circle, written from 3e with
    numpy (tests/monolithic.py's circle and gyroscope). State (x, y, th, xi, tg, tg')."""
    kd, kp = -2 * pole, pole * pole

    def rhs(t, s):
        x, y, th, xi, tg, tgd = s
        xr, yr, xrd, yrd, xrdd, yrdd, _ = circle(t)
        tgdd, tgddd = gyro_rhs(t, tg, tgd), gyro_jerk(t, tg, tgd)
        V1 = xrdd - alpha * tgdd + kd * (xrd - alpha * tgd - xi * np.cos(th)) \
            + kp * (xr - alpha * tg - x)
        V2 = yrdd - alpha * tgddd + kd * (yrd - alpha * tgdd - xi * np.sin(th)) \
            + kp * (yr - alpha * tgd - y)
        w = (V2 * np.cos(th) - V1 * np.sin(th)) / xi
        return [xi * np.cos(th), xi * np.sin(th), w, V1 * np.cos(th) + V2 * np.sin(th),
                tgd, tgdd]

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [X0, Y0, TH0, 1.0, 1.0, -1.0], method="DOP853",
                    rtol=1e-11, atol=1e-12, t_eval=t_eval)
    assert sol.success, sol.message
    return sol.y[:3].T


@pytest.fixture(scope="module")
def cosim(fmu_dir, built_fmu):
    """``cosim(h, fmi3=False)`` -> the recorded frame of the 4-FMU dfl_chaos loop (each
    run once per module)."""
    for name in ("reference", "gyroscope", "robot", "controller"):
        built_fmu(name)
    base = yaml.safe_load(EXAMPLE.read_text())
    base["simulation"]["stop"] = T_END
    base["record"] = {"variables": ["robot.x", "robot.y", "robot.theta", "controller.v_cmd",
                                    "controller.singular_steps", "gyroscope.theta"],
                      "interval": 0.02}
    done = {}

    def run(h, fmi3=False):
        if (h, fmi3) not in done:
            cfg = yaml.safe_load(yaml.safe_dump(base))
            for comp in cfg["components"].values():
                comp["fmu"] = f"{comp['fmu']}@fmi3" if fmi3 else comp["fmu"]
            overrides = {"simulation.step": h, "controller.law": "dfl_chaos",
                         "controller.alpha": ALPHA, "controller.pole1": POLE,
                         "controller.pole2": POLE, "robot.x_start": X0, "robot.y_start": Y0,
                         "robot.theta_start": TH0}
            res = run_system(load_system(cfg, overrides=overrides, fmu_dir=fmu_dir))
            assert res.ok, res.message
            df = res.dataframe
            assert (df["controller.singular_steps"] == 0).all()
            assert (df["controller.v_cmd"] > 0.3).all()      # xi far from the singularity
            done[h, fmi3] = df
        return done[h, fmi3]

    return run


def test_fmu_converges_to_the_continuous_loop_at_first_order(cosim):
    errs = []
    # every step records on the same 0.02 s grid: one continuous-time loop serves all three
    t = cosim(STEPS[0])["time"].to_numpy()
    ref = dfl_chaos_circle(POLE, ALPHA, t)
    for h in STEPS:
        df = cosim(h)
        assert np.array_equal(df["time"].to_numpy(), t)
        pose = df[["robot.x", "robot.y", "robot.theta"]].to_numpy()
        errs.append(np.abs(pose - ref).max())
    orders = [np.log2(a / b) for a, b in zip(errs, errs[1:], strict=False)]
    print(f"dfl_chaos circle, pole {POLE}: max pose error {errs} at h = {STEPS}, "
          f"orders {orders}")
    assert errs[-1] < 5e-3
    assert all(0.8 < p < 1.2 for p in orders)


def test_fmi3_build_runs_dfl_chaos_like_fmi2(cosim):
    df2, df3 = cosim(STEPS[1]), cosim(STEPS[1], fmi3=True)
    assert list(df2.columns) == list(df3.columns) and len(df3) == round(T_END / 0.02) + 1
    assert np.array_equal(df2.to_numpy(), df3.to_numpy())
    assert np.ptp(df3["gyroscope.theta"]) > 0.1 and np.ptp(df3["robot.x"]) > 0.5
