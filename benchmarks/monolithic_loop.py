#!/usr/bin/env python3
"""The closed loop of experiments/closed_loop_circle.yaml stepped monolithically in Python.

One plain Python loop over the communication steps that calls the FMUs' OWN model
functions (``fmus/<name>/<name>_model.py``) in the order and with the values the master
would give each component: no FMI, no pythonfmu, no numpy, no slave classes. It is the
like-for-like baseline of ``benchmarks/bench_fmi_cost.py`` (the cost of FMI itself);
``tests/cosim/test_monolithic_equivalence.py`` checks that it reproduces the
4-FMU co-simulation bit for bit.

Semantics copied from the slave classes (``fmus/*/*_fmu.py``) and the master
(``orchestrator/cosim/loop.py``, Gauss-Seidel in the order reference, gyroscope, robot,
controller; step k from t = t0 + k h, inputs held over the step):

- initialisation (the master's fixed point, then exitInitializationMode in dependency
  order): reference outputs at t0; gyroscope state (theta_start, theta_dot_start), no
  inner step to try yet; robot state = the start parameters; the controller's extension
  state from ``initial_extension`` with the reference's v_r(t0), omega_r(t0), and its
  outputs ``evaluate(ext, inputs(t0))``, which the robot receives for step 0;
- reference: outputs ``reference(t + h)``;
- gyroscope: ``advance(t, state, h, ..., h_try)`` carrying the adaptive integrator's
  next inner step between communication steps, then ``outputs(t + h, state)``;
- robot: ``step(model, state, u1, u2, h, ...)`` with the controller's outputs read after
  the previous step (v_cmd, omega_cmd for the kinematic model, tau1, tau2 for the
  dynamic one);
- controller: its inputs are set from the robot, reference and gyroscope at t + h (they
  stepped before it); its step evaluates the law with (ext(t), inputs(t + h)), advances
  the extension state exactly (``advance_extension``) and counts a regularised
  evaluation in singular_steps; the master then reads its outputs, which the slave
  evaluates again with (ext(t + h), inputs(t + h)): those are recorded and held by the
  robot over the next step.

The finiteness checks of the slave base (the do_step wrapper, the controller's check of
its law's outputs) and the master's NaN check are not repeated here: they do not change a
value of a run that succeeds, and they are part of what the benchmark measures as the
cost of the FMU layer. The model functions' own domain checks (e.g. ``robot_model.step``)
run as in the FMUs. Usage::

    python benchmarks/monolithic_loop.py [--stop 10]
"""

from __future__ import annotations

import argparse
import operator
import time
from pathlib import Path

import yaml

from fmus.controller import controller_model as ctl
from fmus.gyroscope import gyroscope_model as gyro
from fmus.reference import reference_model as ref
from fmus.robot import robot_model as rob

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "experiments" / "closed_loop_circle.yaml"

#: the stepping order of the example (docs/system.md: Gauss-Seidel)
ORDER = ("reference", "gyroscope", "robot", "controller")
#: the example's wiring: every controller input from its source (robot, reference,
#: gyroscope), and the controller's commands into the robot
CONNECTIONS = (
    *((f"robot.{n}", f"controller.{n}") for n in ctl.ROBOT_INPUTS),
    *((f"reference.{n}", f"controller.{n}") for n in ctl.REFERENCE_INPUTS),
    ("gyroscope.theta", "controller.theta_g"),
    ("gyroscope.theta_dot", "controller.theta_g_dot"),
    ("gyroscope.theta_ddot", "controller.theta_g_ddot"),
    ("gyroscope.theta_dddot", "controller.theta_g_dddot"),
    *((f"controller.{n}", f"robot.{n}") for n in ("v_cmd", "omega_cmd", "tau1", "tau2")),
)
#: the columns this loop records (the example's record list: robot.*, the reference's
#: position and heading, controller.*, gyroscope.theta)
RECORDED = (
    *(f"robot.{n}" for n in ("x", "y", "theta", "v", "omega", "constraint_residual")),
    "reference.x_r", "reference.y_r", "reference.theta_r",
    *(f"controller.{n}" for n in ctl.OUTPUTS), "controller.singular_steps",
    "gyroscope.theta",
)


def _steps(span, h):
    """span / h as a whole number of steps (the decimal ratio, like the master's)."""
    from fractions import Fraction

    ratio = Fraction(repr(float(span))) / Fraction(repr(float(h)))
    if ratio.denominator != 1:
        raise ValueError(f"{span!r} s is not a whole number of steps of {h!r} s")
    return int(ratio)


def setup(config=EXAMPLE, stop=None):
    """Everything the loop needs, from a system YAML file (path) or its parsed dict:
    the parameters of each component (its model's DEFAULTS overridden by the file), the
    time grid (t0, h, n_steps, record_every, stop) and the wiring check. Raises
    ValueError when the file is not the example's system (other wiring or order)."""
    cfg = yaml.safe_load(Path(config).read_text()) if isinstance(config, (str, Path)) \
        else config
    comps = cfg["components"]
    if tuple(comps) != ORDER:
        raise ValueError(f"components {tuple(comps)} are not {ORDER}")
    wired = {tuple(s.replace(" ", "") for s in c.split("->")) for c in cfg["connections"]}
    if wired != set(CONNECTIONS):
        raise ValueError(f"the wiring is not the example's: {sorted(wired ^ set(CONNECTIONS))}")
    sim = cfg["simulation"]
    if sim.get("algorithm", "gauss-seidel") != "gauss-seidel" or \
            tuple(sim.get("order", ORDER)) != ORDER:
        raise ValueError("only Gauss-Seidel in the order reference, gyroscope, robot, "
                         "controller is implemented")
    t0, h = float(sim.get("start", 0.0)), float(sim["step"])
    stop = float(sim["stop"] if stop is None else stop)
    n_steps = _steps(stop - t0, h)
    interval = cfg.get("record", {}).get("interval")
    every = 1 if interval is None else _steps(interval, h)

    def params(name, defaults):
        given = comps[name].get("parameters") or {}
        unknown = set(given) - set(defaults)
        if unknown:
            raise ValueError(f"{name}: unknown parameters {sorted(unknown)}")
        return {k: (v if isinstance(v, str) else float(v)) for k, v in
                {**defaults, **given}.items()}

    return {
        "t0": t0, "h": h, "stop": stop, "n_steps": n_steps, "record_every": every,
        "reference": params("reference", ref.DEFAULTS),
        "gyroscope": params("gyroscope", gyro.DEFAULTS),
        "robot": params("robot", {k: v for k, v in rob.DEFAULTS.items()
                                  if k not in ("v_cmd", "omega_cmd", "tau1", "tau2")}),
        "controller": params("controller", {k: v for k, v in ctl.DEFAULTS.items()
                                            if k not in ctl.INPUTS}),
    }


def run(config=EXAMPLE, stop=None):
    """Run the loop; returns ``(columns, loop_time)``: ``columns`` maps "time" and every
    name of :data:`RECORDED` to a list of the values at t0, every record_every-th step
    and the end (the master's recorded grid), ``loop_time`` the stepping loop's wall
    time [s] (the set-up and initialisation excluded, like ``RunResult.loop_time``)."""
    s = setup(config, stop)
    t0, h, n_steps, every = s["t0"], s["h"], s["n_steps"], s["record_every"]
    rp, gp_, rbp, cp = s["reference"], s["gyroscope"], s["robot"], s["controller"]

    # -- initialisation: the state after the master's initialise() --------------------------
    ref.check_parameters(rp["shape"], rp["amplitude"], rp["frequency"], rp["speed"])
    # the reference's values come in ref.OUTPUTS order (x_r, y_r, theta_r first); ref_in
    # picks the controller's REFERENCE_INPUTS (x_r, y_r, theta_r, v_r, omega_r, ...)
    reference, r_args = ref.reference_values, [rp[k] for k in ref.DEFAULTS]
    ref_in = operator.itemgetter(*(ref.OUTPUTS.index(n) for n in ctl.REFERENCE_INPUTS))
    rv = reference(t0, *r_args)
    p = gyro.params(**{k: gp_[k] for k in gyro.Params._fields})
    tol, margin = gp_["tolerance"], gp_["wall_margin"]
    th, thd, h_try = gp_["theta_start"], gp_["theta_dot_start"], None
    g = gyro.outputs(t0, th, thd, p)
    model = rbp["model"]
    m, inertia, b, r = rbp["m"], rbp["I"], rbp["b"], rbp["r"]
    rob.check_parameters(m, inertia, b, r)
    x, y, theta = rbp["x_start"], rbp["y_start"], rbp["theta_start"]
    v, omega, residual = rbp["v_start"], rbp["omega_start"], 0.0
    law = cp["law"]
    par = ctl.law_parameters(cp["pole1"], cp["pole2"], cp["alpha"], cp["m"], cp["I"],
                             cp["b"], cp["r"], cp["eps"])
    k_d = par["k_d"]
    # the controller's inputs in ctl.INPUTS order: robot, reference, gyroscope, and the
    # third-order laws' feed-forward, unconnected in the example (their start values)
    third = tuple(ctl.DEFAULTS[n] for n in ctl.THIRD_ORDER_INPUTS)
    inp = [x, y, theta, v, omega, *ref_in(rv), *g, *third]
    ext = ctl.initial_extension(law, *ref_in(rv)[3:5], cp["xi_start"],
                                cp["eta_start"], par["eps"])
    evaluate, advance_ext = ctl.evaluate_values, ctl.advance_extension
    out = evaluate(law, ext, inp, par)[0]               # in ctl.OUTPUTS order
    singular = 0
    u_at = (0, 1) if model == "kinematic" else (2, 3)   # (v_cmd, omega_cmd) or (tau1, tau2)
    u1, u2 = out[u_at[0]], out[u_at[1]]
    g_step, robot_step, t_g = gyro.step_outputs, rob.step, t0   # t_g: the time of g
    cols = {n: [] for n in ("time", *RECORDED)}
    rec = [cols[n].append for n in RECORDED]
    rec_time = cols["time"].append

    def record(t):
        rec_time(t)
        for fn, value in zip(rec, (x, y, theta, v, omega, residual, *rv[:3], *out, singular,
                                   th), strict=True):
            fn(value)

    record(t0)
    # -- the stepping loop ----------------------------------------------------------------------
    t_start = time.perf_counter()
    for k in range(n_steps):
        t = t0 + k * h
        t1 = t + h                                   # what each slave's step computes
        rv = reference(t1, *r_args)                  # Reference.step
        th, thd, h_try, g = g_step(t, th, thd, h, p, tol, margin, h_try,   # Gyroscope.step
                                   g[2] if t == t_g else None)
        t_g = t1
        x, y, theta, v, omega, residual = robot_step(model, x, y, theta, v, omega, u1, u2,
                                                     h, m, inertia, b, r)    # Robot.step
        inp = [x, y, theta, v, omega, *ref_in(rv), *g, *third]   # inputs at t + h
        now = evaluate(law, ext, inp, par)           # Controller.step
        ext = advance_ext(ext, now[1], k_d, h)
        singular += int(now[2])
        out = evaluate(law, ext, inp, par, now[3])[0]   # the outputs the master reads
        u1, u2 = out[u_at[0]], out[u_at[1]]
        if (k + 1) % every == 0:
            record(t0 + (k + 1) * h if k + 1 < n_steps else s["stop"])
    loop_time = time.perf_counter() - t_start
    return cols, loop_time


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=None)
    args = ap.parse_args(argv)
    cols, loop = run(EXAMPLE, args.stop)
    n = len(cols["time"])
    steps = setup(EXAMPLE, args.stop)["n_steps"]
    print(f"{steps} steps in {loop:.3f} s = {loop / steps * 1e6:.2f} us/step; {n} rows; "
          f"robot at t={cols['time'][-1]:g} s: x={cols['robot.x'][-1]:.12g}, "
          f"y={cols['robot.y'][-1]:.12g}")


if __name__ == "__main__":
    main()
