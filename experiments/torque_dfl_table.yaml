# Table 1's energy comparison with the torque-driven pair of docs/derivations.md 3f (beyond
# the paper, issue 18): torque_dfl (plain tracking of (x_r, y_r)) and torque_dfl_chaos
# (the world-frame error (x_r - x, y_r - y) follows alpha (theta_g, theta_g')), dynamic
# feedback linearisation of the DYNAMIC robot (eqs 3, 9) with the extension a = v';
# third-order error dynamics, singular only at v = 0, on the circle, the sine wave and the
# sinc wave.
#
# Everything as in experiments/dfl_table1.yaml (10 s at 1e-3 s, Gauss-Seidel, every step
# recorded, alpha = 0.01, eps = 1e-3, the robot starting ON the reference's start pose,
# the gyroscope at the paper's section 2 values), with the dynamic robot:
#   - the robot also starts at the reference's speeds: v_start = v_r(0), omega_start =
#     omega_r(0) (circle 1, 1; sine sqrt 2, 0; sinc 1, -1/3), and the controller's a at
#     v_r'(0) = 0 (its auto start), so plain tracking starts with zero error;
#   - the plant's mass equals the controller's nominal m = 10 kg (the paper's section 8.3
#     values m, I, b, r on both sides); the mass error:
#     experiments/torque_dfl_mass_montecarlo.yaml;
#   - poles: all three per channel at -100 (torque_dfl; the paper's fl value), and for
#     torque_dfl_chaos at -100 (like for like) and at -150 (the paper's anti-control
#     pairing, section 8.2).
# eq 30's pair is the robot's (v, omega) (states of the dynamic robot); the torque energy
# (tau1^2 + tau2^2) is reported beside it. docs/reproduction.md, "Beyond the paper".
name: torque_dfl_table
description: >
  Table 1 with torque_dfl (poles -100) and torque_dfl_chaos (poles -100 and -150, alpha
  0.01) on the dynamic robot (plant mass = nominal 10 kg) on the circle, the sine wave
  and the sinc wave; 10 s at 1e-3 s, every step recorded, the robot starting on the
  reference at its speeds.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  controller.alpha: 0.01
  controller.eps: 1.0e-3
  robot.model: dynamic
  robot.m: 10.0
  robot.I: 1.25
  robot.b: 1.0
  robot.r: 0.1
  controller.m: 10.0
  controller.I: 1.25
  controller.b: 1.0
  controller.r: 0.1
cases:
  - name: torque_dfl_circle
    set: {controller.law: torque_dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          controller.pole3: -100.0, reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966,
          robot.v_start: 1.0, robot.omega_start: 1.0}
  - name: torque_dfl_sine
    set: {controller.law: torque_dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          controller.pole3: -100.0, reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483,
          robot.v_start: 1.4142135623730951, robot.omega_start: 0.0}
  - name: torque_dfl_sinc
    set: {controller.law: torque_dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          controller.pole3: -100.0, reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0,
          robot.v_start: 1.0, robot.omega_start: -0.3333333333333333}
  - name: torque_dfl_chaos_circle
    set: {controller.law: torque_dfl_chaos, controller.pole1: -100.0,
          controller.pole2: -100.0, controller.pole3: -100.0, reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966,
          robot.v_start: 1.0, robot.omega_start: 1.0}
  - name: torque_dfl_chaos_sine
    set: {controller.law: torque_dfl_chaos, controller.pole1: -100.0,
          controller.pole2: -100.0, controller.pole3: -100.0, reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483,
          robot.v_start: 1.4142135623730951, robot.omega_start: 0.0}
  - name: torque_dfl_chaos_sinc
    set: {controller.law: torque_dfl_chaos, controller.pole1: -100.0,
          controller.pole2: -100.0, controller.pole3: -100.0, reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0,
          robot.v_start: 1.0, robot.omega_start: -0.3333333333333333}
  - name: torque_dfl_chaos_p150_circle
    set: {controller.law: torque_dfl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0, controller.pole3: -150.0, reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966,
          robot.v_start: 1.0, robot.omega_start: 1.0}
  - name: torque_dfl_chaos_p150_sine
    set: {controller.law: torque_dfl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0, controller.pole3: -150.0, reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483,
          robot.v_start: 1.4142135623730951, robot.omega_start: 0.0}
  - name: torque_dfl_chaos_p150_sinc
    set: {controller.law: torque_dfl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0, controller.pole3: -150.0, reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0,
          robot.v_start: 1.0, robot.omega_start: -0.3333333333333333}
metrics:
  transient: 2.0               # s: position errors over t >= 2 s
  velocity: [robot.v, robot.omega]        # the torque laws command torques; v, w are states
  torque: [controller.tau1, controller.tau2]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [path, controls, sync]
