# Sweep of the communication step h = 1e-4, 5e-4, 1e-3, 2e-3 s: fl (poles -100) against
# fl_chaos (poles -150, alpha 0.01), circle, the robot starting ON the reference, 10 s.
# record.interval is NOT set: the base system records every step, so eq 30's plain sum
# runs over 10 s / h samples and scales like 1/h, the integral does not.
name: sweep_step
description: energy and tracking error against the communication step, fl vs fl_chaos, circle.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  reference.shape: circle
  robot.x_start: 1.0
  robot.y_start: 0.0
  robot.theta_start: 1.5707963267948966
cases:
  - name: fl
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0}
  - name: fl_chaos
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0}
grid:
  simulation.step: [1.0e-4, 5.0e-4, 1.0e-3, 2.0e-3]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
