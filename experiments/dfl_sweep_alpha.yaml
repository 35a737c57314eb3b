# Sweep of alpha for the well-posed pair (docs/derivations.md 3e): dfl (does not use
# alpha: a flat line) against dfl_chaos, both at poles -100 (like for like), on the
# circle, the sine and the sinc, the robot starting ON the reference, 10 s at 1e-3 s,
# every step recorded (eq 30's plain sum), as experiments/dfl_table1.yaml.
# alpha = 0.028 is about where the target's velocity alpha (theta_g', theta_g'') can
# reach v_r = 1 m/s (|theta_g''| < 35 rad/s^2): above it dfl_chaos may be asked to stop.
name: dfl_sweep_alpha
description: energy and tracking error against alpha, dfl vs dfl_chaos (poles -100), three curves.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.pole1: -100.0
  controller.pole2: -100.0
cases:
  - name: dfl_circle
    set: {controller.law: dfl, reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: dfl_chaos_circle
    set: {controller.law: dfl_chaos, reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: dfl_sine
    set: {controller.law: dfl, reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
  - name: dfl_chaos_sine
    set: {controller.law: dfl_chaos, reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
  - name: dfl_sinc
    set: {controller.law: dfl, reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
  - name: dfl_chaos_sinc
    set: {controller.law: dfl_chaos, reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
grid:
  controller.alpha: [1.0e-4, 1.0e-3, 3.0e-3, 1.0e-2, 2.0e-2, 3.0e-2, 5.0e-2, 1.0e-1]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
