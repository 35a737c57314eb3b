"""The third-order laws torque_dfl and torque_dfl_chaos (docs/derivations.md 3f) in the
Controller model and FMU.

References, none of them the model module: the inverse B^-1 (U - q) solved here with
numpy from p''' written out (the law); the closed loop written from 3f in
tests/monolithic.py (scipy DOP853 of the dynamic robot, the controller state a and the
gyroscope, theta'''' by sympy) against the analytic third-order decay of the designed
poles (matrix exponential), with the plant's mass nominal and off by 30 %; and the
4-FMU co-simulation (FMI 2.0 and 3.0) against that monolithic loop, converging at first
order in the communication step, on the circle, the sine and the sinc.
"""

import math
import random
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from fmus.controller import controller_model as model
from orchestrator import load_system, run_system
from tests.fmus.controller.conftest import EPS, I_, B, M, R, random_case
from tests.monolithic import curve, gyro_derivatives_function, start_on, torque_dfl_loop

SYSTEM = Path(__file__).resolve().parents[3] / "experiments" / "systems" / "paper_loop.yaml"
SHAPES = ("circle", "sine", "sinc")
LAWS = model.TORQUE_DFL_LAWS


# == the law ===================================================================================
def law_3f(a, inp, par, chaos):
    """(a', tau1, tau2) of 3f solved here: p''' = B (j, w') + q with B and q written out
    from p'' = a (c, s) + v w (-s, c), solved by numpy; torques by eq 9 inverted here."""
    al = par["alpha"] if chaos else 0.0
    g = [inp[n] for n in model.GYRO_INPUTS] + [inp["theta_g_ddddot"]]
    X = [inp[n] for n in ("x_r", "x_r_dot", "x_r_ddot", "x_r_dddot")]
    Y = [inp[n] for n in ("y_r", "y_r_dot", "y_r_ddot", "y_r_dddot")]
    xd = [X[k] - al * g[k] for k in range(4)]
    yd = [Y[k] - al * g[k + 1] for k in range(4)]
    th, v, w = inp["theta"], inp["v"], inp["omega"]
    c, s = math.cos(th), math.sin(th)
    p = np.array([inp["x"], inp["y"]])
    p1 = v * np.array([c, s])
    p2 = a * np.array([c, s]) + v * w * np.array([-s, c])
    k2, k1, k0 = par["k_2"], par["k_1"], par["k_0"]
    U = (np.array([xd[3], yd[3]]) + k2 * (np.array([xd[2], yd[2]]) - p2)
         + k1 * (np.array([xd[1], yd[1]]) - p1) + k0 * (np.array([xd[0], yd[0]]) - p))
    Bm = np.array([[c, -v * s], [s, v * c]])
    q = 2 * a * w * np.array([-s, c]) - v * w * w * np.array([c, s])
    j, wd = np.linalg.solve(Bm, U - q)
    # eq 9: v' = (tau1 + tau2) / (m r), w' = b (tau1 - tau2) / (2 I r), solved for tau
    A9 = np.array([[1, 1], [par["b"], -par["b"]]]) / np.array([[par["m"] * par["r"]],
                                                               [2 * par["I"] * par["r"]]])
    tau = np.linalg.solve(A9, [a, wd])
    return j, tau[0], tau[1]


def random_torque_case(rng, law):
    inp, ext, par = random_case(rng, law)
    inp["v"] = rng.choice((-1, 1)) * rng.uniform(0.3, 2.0)   # away from v = 0
    poles = (rng.uniform(-12, -0.5), rng.uniform(-12, -0.5), rng.uniform(-12, -0.5))
    par = model.law_parameters(poles[0], poles[1], par["alpha"], par["m"], par["I"],
                               par["b"], par["r"], EPS, pole3=poles[2])
    return inp, ext, par


@pytest.mark.parametrize("law", LAWS)
def test_law_equals_3f_solved_here(law):
    rng = random.Random(f"3f-{law}")
    worst = 0.0
    for _ in range(200):
        inp, ext, par = random_torque_case(rng, law)
        out = model.evaluate(law, ext, inp, par)
        want = law_3f(ext, inp, par, law == "torque_dfl_chaos")
        got = (out["ext_dot"], out["tau1"], out["tau2"])
        for u, w in zip(got, want, strict=True):
            worst = max(worst, abs(u - w) / max(1.0, abs(w)))
        assert out["v_cmd"] == out["omega_cmd"] == 0.0 and not out["regularised"]
    print(f"{law}: worst relative deviation from B^-1 (U - q) {worst:.1e}")
    assert worst < 1e-10


@pytest.mark.parametrize("law", LAWS)
def test_declared_dependencies_are_the_inputs_that_move_the_torques(law):
    rng = random.Random(f"deps-{law}")
    inp, ext, par = random_torque_case(rng, law)
    base = model.evaluate(law, ext, inp, par)
    declared = set(model.DEPENDENCIES[law]["tau1"])
    assert declared == set(model.DEPENDENCIES[law]["tau2"])
    for n in model.INPUTS:
        moved = model.evaluate(law, ext, {**inp, n: inp[n] + 0.1}, par)
        changed = moved["tau1"] != base["tau1"] or moved["tau2"] != base["tau2"]
        assert changed == (n in declared), n
    assert ("theta_g_ddddot" in declared) == (law == "torque_dfl_chaos")
    # the alpha moves the chaos law only
    par2 = {**par, "alpha": par["alpha"] / 2}
    assert (model.evaluate(law, ext, inp, par2) == base) == (law == "torque_dfl")


def test_the_older_laws_ignore_the_third_order_inputs():
    rng = random.Random("older")
    for law in ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos", "dfl", "dfl_chaos"):
        inp, ext, par = random_case(rng, law)
        base = model.evaluate(law, ext, inp, par)
        for n in model.THIRD_ORDER_INPUTS:
            assert model.evaluate(law, ext, {**inp, n: 7.0}, par) == base, (law, n)
        # and they may be left out of the mapping (their start values, 0)
        short = {k: v for k, v in inp.items() if k not in model.THIRD_ORDER_INPUTS}
        assert model.evaluate(law, ext, short, par) == base


def test_regularised_at_v_zero_and_finite():
    rng = random.Random("v0")
    inp, ext, par = random_torque_case(rng, "torque_dfl_chaos")
    for v in (0.0, -0.0, 1e-9, -5e-4):
        out = model.evaluate("torque_dfl_chaos", ext, {**inp, "v": v}, par)
        assert out["regularised"] and math.isfinite(out["tau1"] + out["tau2"])
    assert not model.evaluate("torque_dfl_chaos", ext, {**inp, "v": 2e-3}, par)["regularised"]


def test_gains3_start_and_exact_step_of_a():
    assert model.gains3(-1.0, -2.0, -3.0) == (6.0, 11.0, 6.0)     # (s+1)(s+2)(s+3)
    assert model.gains3(-100.0, -100.0, -100.0) == (300.0, 3e4, 1e6)
    with pytest.raises(ValueError, match=r"pole3=0.5 is not allowed"):
        model.law_parameters(-1.0, -1.0, 0.01, M, I_, B, R, EPS, pole3=0.5)
    assert model.law_parameters(-1.0, -2.0, 0.01, M, I_, B, R, EPS)["k_2"] == \
        3.0 - model.DEFAULTS["pole3"]
    # start: a = v_r'(t0) (auto, may be 0), or a non-zero a_start as given
    assert model.initial_extension("torque_dfl", 1.0, 0.3, 0.0, 0.0, EPS, v_r_dot=-0.4) == -0.4
    assert model.initial_extension("torque_dfl_chaos", 1.0, 0.3, 0.0, 0.0, EPS) == 0.0
    assert model.initial_extension("torque_dfl", 1.0, 0.3, 0.0, 0.0, EPS, v_r_dot=-0.4,
                                   a_start=0.25) == 0.25
    with pytest.raises(ValueError, match="a_start=inf"):
        model.initial_extension("torque_dfl", 1.0, 0.3, 0.0, 0.0, EPS, a_start=math.inf)
    # a' = c - k_2 a under held inputs: the exact step against solve_ivp
    rng = random.Random("a-step")
    for law in LAWS:
        inp, ext, par = random_torque_case(rng, law)
        h = 0.05
        sol = solve_ivp(lambda t, z, law=law, inp=inp, par=par:
                        [model.evaluate(law, z[0], inp, par)["ext_dot"]],
                        (0.0, h), [ext], method="DOP853", rtol=1e-12, atol=1e-14)
        s_dot = model.evaluate(law, ext, inp, par)["ext_dot"]
        k = model.extension_gain(law, par)
        assert k == par["k_2"]
        assert model.advance_extension(ext, s_dot, k, h) == pytest.approx(
            sol.y[0, -1], rel=1e-10, abs=1e-12)
    assert model.extension_gain("dfl", par) == par["k_d"]


# == the continuous-time loop against the designed poles ========================================
def third_order(z0s, poles, t):
    """z(t) of z''' + k_2 z'' + k_1 z' + k_0 z = 0 from (z, z', z'')(0) (companion matrix
    exponential: repeated poles included), one row per start in ``z0s`` (the channels
    share the poles: one matrix exponential per time serves them all)."""
    p1, p2, p3 = poles
    k2, k1, k0 = -(p1 + p2 + p3), p1 * p2 + p1 * p3 + p2 * p3, -p1 * p2 * p3
    A = np.array([[0, 1, 0], [0, 0, 1], [-k0, -k1, -k2]], float)
    out = np.empty((len(z0s), len(t)))
    for j, u in enumerate(t):
        E = expm(A * u)
        for i, z0 in enumerate(z0s):
            out[i, j] = (E @ z0)[0]
    return out


def initial_error(shape, chaos, alpha, pose0, vw0, a0, gyro0=(1.0, -1.0)):
    """(z, z', z'')(0) per channel for z = p_r - alpha s - p (written here from 3f)."""
    tg, tgd = gyro0
    g = (tg, tgd, *gyro_derivatives_function()(0.0, tg, tgd))
    al = alpha if chaos else 0.0
    X, Y = curve(shape, 0.0)
    x, y, th = pose0
    v, w = vw0
    c, s = np.cos(th), np.sin(th)
    p = ((x, v * c, a0 * c - v * w * s), (y, v * s, a0 * s + v * w * c))
    return [np.array([D[k] - al * g[k + i] - p[i][k] for k in range(3)])
            for i, D in enumerate((X, Y))]


CASES = [  # law, shape, poles, horizon, start offset (dx, dy, dth), alpha
    ("torque_dfl", "circle", (-4.0, -5.0, -6.0), 3.0, (0.2, -0.1, 0.2), 0.01),
    ("torque_dfl", "sinc", (-4.0, -5.0, -6.0), 3.0, (0.2, -0.1, 0.2), 0.01),
    ("torque_dfl_chaos", "circle", (-5.0, -5.0, -5.0), 3.0, (0.2, -0.1, 0.2), 0.02),
    ("torque_dfl_chaos", "sine", (-4.0, -5.0, -6.0), 3.0, (0.2, -0.1, 0.2), 0.02),
    ("torque_dfl_chaos", "sinc", (-4.0, -5.0, -6.0), 3.0, (0.2, -0.1, 0.2), 0.02),
    # the paper's poles, started ON the reference (the chaos target must be created)
    ("torque_dfl_chaos", "sine", (-100.0, -100.0, -100.0), 0.15, (0.0, 0.0, 0.0), 0.01),
    ("torque_dfl_chaos", "sinc", (-150.0, -150.0, -150.0), 0.1, (0.0, 0.0, 0.0), 0.01),
]


@pytest.mark.parametrize("law, shape, poles, horizon, offset, alpha", CASES)
def test_world_frame_error_decays_at_the_designed_poles(law, shape, poles, horizon, offset,
                                                         alpha):
    chaos = law == "torque_dfl_chaos"
    pose, (v0, w0, a0) = start_on(shape)
    pose0 = tuple(np.add(pose, offset))
    t = np.linspace(0.0, horizon, 151)
    t, y, target, _, vmin = torque_dfl_loop(shape, poles, alpha, chaos, M, pose0, (v0, w0),
                                            a0, t)
    assert vmin > 0.3
    z0 = initial_error(shape, chaos, alpha, pose0, (v0, w0), a0)
    analytics = third_order(z0, poles, t)
    for i in range(2):
        err = target[i] - y[i]
        analytic = analytics[i]
        scale = np.max(np.abs(analytic))
        dev = np.max(np.abs(err - analytic)) / scale
        print(f"{law} {shape} {poles}: channel {i + 1} max|z| {scale:.3g}, deviation "
              f"{dev:.1e}, end {abs(err[-1]):.2e}")
        assert dev < 1e-6
        assert abs(err[-1]) < 0.05 * scale


@pytest.mark.parametrize("shape", SHAPES)
def test_a_mass_error_leaves_a_bounded_error(shape):
    """Plant m_t = 13 kg against the nominal 10: the residual (1 - m/m_t) [(k_2 a + a')
    (c, s) + 2 a w (-s, c)] (3f) forces the error equation; at the paper's poles -100 the
    world-frame error stays bounded and small (measured below), the loop stays regular."""
    pose, (v0, w0, a0) = start_on(shape)
    t = np.linspace(0.0, 3.0, 301)
    out = {}
    for m_t in (M, 13.0):
        t, y, target, _, vmin = torque_dfl_loop(shape, (-100.0,) * 3, 0.01, True, m_t, pose,
                                                (v0, w0), a0, t)
        late = t >= 1.0
        out[m_t] = np.max(np.hypot(*(target - y[:2]))[late])
        assert vmin > 0.5
    print(f"{shape}: max |p_d - p| over 1..3 s: nominal mass {out[M]:.2e} m, "
          f"m_t = 13 kg {out[13.0]:.2e} m")
    assert out[M] < 1e-8                 # nominal: synchronised to the integrator's noise
    assert out[13.0] < 1e-3              # bounded (measured: see the print)


# == the FMUs in the 4-FMU loop against the continuous-time loop ================================
# T_END 0.5 s: the largest errors are reached in the transient (over 1 s they were the
# same to the last digit, measured 2026-12-17)
POLES, T_END, ALPHA, OFFSET = (-8.0, -10.0, -12.0), 0.5, 0.02, (0.05, -0.05, 0.05)
STEPS = (2e-3, 1e-3, 5e-4)


def overrides(law, shape, h, poles, alpha, offset=(0.0, 0.0, 0.0), m_t=M, stop=T_END):
    """The paper_loop system as the dynamic robot under a torque_dfl law, started at the
    reference's start pose + offset and at its speeds (tests/monolithic.start_on)."""
    pose, (v0, w0, _) = start_on(shape)
    x0, y0, th0 = np.add(pose, offset)
    return {"simulation.step": h, "simulation.stop": stop, "robot.model": "dynamic",
            "reference.shape": shape, "controller.law": law, "controller.alpha": alpha,
            "controller.pole1": poles[0], "controller.pole2": poles[1],
            "controller.pole3": poles[2], "robot.x_start": float(x0),
            "robot.y_start": float(y0), "robot.theta_start": float(th0),
            "robot.v_start": float(v0), "robot.omega_start": float(w0), "robot.m": m_t,
            "controller.m": M}


@pytest.fixture(scope="module")
def cosim(fmu_dir, built_fmu):
    """``cosim(law, shape, h, fmi3=False, **kw)`` -> the recorded frame (each run once)."""
    for name in ("reference", "gyroscope", "robot", "controller"):
        built_fmu(name)
    done = {}

    def run(law, shape, h, fmi3=False, poles=POLES, alpha=ALPHA, offset=OFFSET, m_t=M,
            stop=T_END, interval=0.02):
        key = (law, shape, h, fmi3, poles, alpha, offset, m_t, stop, interval)
        if key not in done:
            cfg = yaml.safe_load(SYSTEM.read_text())
            for comp in cfg["components"].values():
                comp["fmu"] = f"{comp['fmu']}@fmi3" if fmi3 else comp["fmu"]
            cfg["record"] = {"variables": ["robot.*", "reference.x_r", "reference.y_r",
                                           "controller.*", "gyroscope.theta",
                                           "gyroscope.theta_dot"], "interval": interval}
            res = run_system(load_system(cfg, overrides=overrides(
                law, shape, h, poles, alpha, offset, m_t, stop), fmu_dir=fmu_dir))
            assert res.ok, res.message
            done[key] = res.dataframe
        return done[key]

    return run


@pytest.mark.parametrize("law, shape", [("torque_dfl", "circle"), ("torque_dfl_chaos", "circle"),
                                        ("torque_dfl_chaos", "sine"),
                                        ("torque_dfl_chaos", "sinc")])
def test_fmus_converge_to_the_continuous_loop_at_first_order(cosim, law, shape):
    errs = []
    # every step records on the same 0.02 s grid: one continuous-time loop serves all three
    t = cosim(law, shape, STEPS[0])["time"].to_numpy()
    pose0, (v0, w0, a0) = start_on(shape)
    _, y, _, _, _ = torque_dfl_loop(shape, POLES, ALPHA, law == "torque_dfl_chaos", M,
                                    tuple(np.add(pose0, OFFSET)), (v0, w0), a0, t)
    for h in STEPS:
        df = cosim(law, shape, h)
        assert np.array_equal(df["time"].to_numpy(), t)
        pose = df[["robot.x", "robot.y", "robot.theta", "robot.v"]].to_numpy()
        errs.append(np.abs(pose - y[:4].T).max())
        assert (df["controller.singular_steps"] == 0).all()
    orders = [np.log2(a / b) for a, b in zip(errs, errs[1:], strict=False)]
    print(f"{law} {shape}, poles {POLES}: max (x, y, theta, v) error {errs} at h = {STEPS}, "
          f"orders {orders}")
    assert errs[-1] < 5e-3
    assert all(0.8 < p < 1.2 for p in orders)


def test_fmi3_build_runs_torque_dfl_chaos_like_fmi2(cosim):
    df2 = cosim("torque_dfl_chaos", "sine", STEPS[1], stop=1.0)
    df3 = cosim("torque_dfl_chaos", "sine", STEPS[1], fmi3=True, stop=1.0)
    assert list(df2.columns) == list(df3.columns) and len(df3) == round(1.0 / 0.02) + 1
    assert np.array_equal(df2.to_numpy(), df3.to_numpy())
    assert np.ptp(df3["controller.tau1"]) > 0.1 and np.ptp(df3["robot.x"]) > 0.5


@pytest.mark.parametrize("shape", SHAPES)
def test_paper_settings_synchronise_without_a_singular_step(cosim, shape):
    """Default poles (-100, three per channel), default alpha (0.01), h = 1e-3 s, 10 s,
    started on the reference at its speeds, plant mass = nominal: no regularised step,
    the world-frame sync residual e - s below 1e-6 m after 0.5 s, |v| far from 0."""
    D = model.DEFAULTS
    df = cosim("torque_dfl_chaos", shape, 1e-3, poles=(D["pole1"], D["pole2"], D["pole3"]),
               alpha=D["alpha"], offset=(0.0, 0.0, 0.0), stop=10.0, interval=0.01)
    late = df["time"].to_numpy() >= 0.5
    rx = df["reference.x_r"] - df["robot.x"] - D["alpha"] * df["gyroscope.theta"]
    ry = df["reference.y_r"] - df["robot.y"] - D["alpha"] * df["gyroscope.theta_dot"]
    res = max(np.abs(rx[late]).max(), np.abs(ry[late]).max())
    print(f"{shape}: sync residual {res:.2e} m, min |v| {df['robot.v'].abs().min():.3f} m/s")
    assert df["controller.singular_steps"].iloc[-1] == 0
    assert res < 1e-6
    assert df["robot.v"].abs().min() > 0.5
    assert np.abs(rx).max() > 5e-3          # the target is really tracked: e is not 0
