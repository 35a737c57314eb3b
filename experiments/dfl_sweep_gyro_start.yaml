# Sweep of the gyroscope's start angle theta_g(0) (theta_g'(0) = -1 rad/s as in the paper)
# for the well-posed pair (docs/derivations.md 3e): the synchronisation target
# alpha (theta_g, theta_g') and so dfl_chaos's start transient depend on where the chaotic
# signal starts; dfl does not use it (flat lines). Poles -100 for both, alpha 0.01, the
# robot starting ON the reference, 10 s at 1e-3 s, every step recorded.
name: dfl_sweep_gyro_start
description: energy and tracking error against the gyroscope start angle, dfl vs dfl_chaos (poles -100, alpha 0.01), three curves.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.pole1: -100.0
  controller.pole2: -100.0
  controller.alpha: 0.01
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
  gyroscope.theta_start: [-1.0, -0.3, 0.3, 1.0]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
