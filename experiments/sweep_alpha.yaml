# Sweep of the synchronisation ratio alpha (the paper: 1e-10 <= alpha <= 1, no value used
# given): fl (poles -100, does not use alpha: a flat reference line) against fl_chaos
# (poles -150) on the circle and the sine wave, the robot starting ON the reference,
# 10 s at 1e-3 s, every step recorded (record.interval = step: eq 30's plain sum).
name: sweep_alpha
description: energy and tracking error against alpha, fl vs fl_chaos, circle and sine.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0        # s: Table 1's horizon
  simulation.step: 1.0e-3      # s
  robot.model: kinematic
  controller.eps: 1.0e-3
cases:
  - name: fl_circle
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: fl_chaos_circle
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: fl_sine
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
  - name: fl_chaos_sine
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
grid:
  controller.alpha: [1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
