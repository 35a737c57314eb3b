# Sweep of the initial error for the well-posed pair (docs/derivations.md 3e) on the
# circle: the robot starts at (1 + e0, 0, pi/2), e0 = x_start - 1 in
# {-0.1, -0.03, -0.01, 0, 0.01, 0.03, 0.1, 0.3} m (a world-frame x error, on the heading
# of the reference); dfl against dfl_chaos, both at poles -100, alpha 0.01, 10 s at
# 1e-3 s, every step recorded. e0 = -0.01 puts the robot exactly where dfl_chaos's target
# asks at t = 0 (x_r - x = alpha theta_g(0) = 0.01 m); its y target (alpha theta_g'(0) =
# -0.01 m) is not given.
name: dfl_sweep_initial_error
description: energy and tracking error against the initial x error, dfl vs dfl_chaos, circle.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  controller.pole1: -100.0
  controller.pole2: -100.0
  reference.shape: circle
  robot.y_start: 0.0
  robot.theta_start: 1.5707963267948966
cases:
  - name: dfl
    set: {controller.law: dfl}
  - name: dfl_chaos
    set: {controller.law: dfl_chaos}
grid:
  robot.x_start: [0.9, 0.97, 0.99, 1.0, 1.01, 1.03, 1.1, 1.3]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
