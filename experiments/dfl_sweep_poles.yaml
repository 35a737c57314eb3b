# Sweep of the poles for the well-posed pair (docs/derivations.md 3e): both poles of
# each channel at p = -10, -30, -50, -100, -150, -300 1/s, the SAME p for dfl and
# dfl_chaos, circle, the robot starting ON the reference (1, 0, pi/2), alpha 0.01,
# 10 s at 1e-3 s, every step recorded. |p| h = 0.3 at p = -300: the held inputs start
# to show (the step must stay small against 1/|p|).
name: dfl_sweep_poles
description: energy and tracking error against the poles, dfl vs dfl_chaos, circle.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  reference.shape: circle
  robot.x_start: 1.0
  robot.y_start: 0.0
  robot.theta_start: 1.5707963267948966
cases:
  - {name: dfl_p10, set: {controller.law: dfl, controller.pole1: -10.0, controller.pole2: -10.0}}
  - {name: dfl_p30, set: {controller.law: dfl, controller.pole1: -30.0, controller.pole2: -30.0}}
  - {name: dfl_p50, set: {controller.law: dfl, controller.pole1: -50.0, controller.pole2: -50.0}}
  - {name: dfl_p100, set: {controller.law: dfl, controller.pole1: -100.0, controller.pole2: -100.0}}
  - {name: dfl_p150, set: {controller.law: dfl, controller.pole1: -150.0, controller.pole2: -150.0}}
  - {name: dfl_p300, set: {controller.law: dfl, controller.pole1: -300.0, controller.pole2: -300.0}}
  - {name: dfl_chaos_p10, set: {controller.law: dfl_chaos, controller.pole1: -10.0, controller.pole2: -10.0}}
  - {name: dfl_chaos_p30, set: {controller.law: dfl_chaos, controller.pole1: -30.0, controller.pole2: -30.0}}
  - {name: dfl_chaos_p50, set: {controller.law: dfl_chaos, controller.pole1: -50.0, controller.pole2: -50.0}}
  - {name: dfl_chaos_p100, set: {controller.law: dfl_chaos, controller.pole1: -100.0, controller.pole2: -100.0}}
  - {name: dfl_chaos_p150, set: {controller.law: dfl_chaos, controller.pole1: -150.0, controller.pole2: -150.0}}
  - {name: dfl_chaos_p300, set: {controller.law: dfl_chaos, controller.pole1: -300.0, controller.pole2: -300.0}}
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
